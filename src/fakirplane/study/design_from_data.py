"""The planner's scenario of the datasets themselves, for a config that names none.

A laboratory that logged its own design wants the plan of that design first: its grain sizes on
the plane without nails and its fakir planes, as many runs per dataset as it poured, its pours'
thicknesses, its tilt limit and the angle scatter its fits measured.  ``scenario_from_data``
reads them from the reported fits (results/tables/fits.csv) and the points of every series
(results/series/<series>/points.csv) and returns a scenario with the keys of a config scenario
(``study.design.SCENARIO_KEYS``), which ``study.design.check_design`` then checks as any other.
The workflow derives it in a checkpoint (rule planning_scenario), from the tables the build
made, not when it builds its job graph: the runs per dataset, which name the chunks of its
checked replicates, are not known before the logs are read.

What the data cannot tell keeps the virtual bench's value (the balance resolution, the
packing-fraction sd), and the scenario's description says which values were measured.

Pure: no file I/O.
"""

from __future__ import annotations

import math
from collections import Counter

import pandas as pd

from ..domain import fakir_rows, grain_key
from ..errors import InputError, Problem
from ..words import plural

# The name of the plan of the datasets' own design (results/planning/<name>.*), made when the
# config names no scenario of its own (planning.scenarios).
DERIVED_SCENARIO = "data"
# Where the plan says its scenario came from.
DERIVED_SOURCE = (
    "derived from the data (results/tables/fits.csv and each series' points.csv), since the "
    "config names no scenario (planning.scenarios)"
)
# The fits' angle scatter per curve -> the bench's trigger scatter of that curve.
NOISE_OF_CURVE = {"start": "trigger_sd_deg", "stop": "stop_sd_deg"}


def _runs(fits: pd.DataFrame) -> tuple[int, list[dict]]:
    """The runs most datasets have (the larger of two as common), and each grain size whose
    datasets have another number (their median, rounded up)."""
    per_dataset = fits.drop_duplicates("dataset")[["dataset", "grain_diameter_mm", "n_runs"]]
    per_dataset = per_dataset.dropna(subset=["n_runs"])
    counts = Counter(int(n) for n in per_dataset["n_runs"])
    if not counts:
        raise InputError(
            [Problem("results/tables/fits.csv", "no dataset has its number of runs (n_runs)",
                     "rebuild the fits (make paper)", None, "n_runs")],
            title="cannot derive the planner's scenario",
        )  # fmt: skip
    common = max(counts, key=lambda n: (counts[n], n))
    by_grain = []
    grains = grain_key(per_dataset["grain_diameter_mm"])
    for grain, rows in per_dataset.groupby(grains, sort=True):
        runs = math.ceil(float(rows["n_runs"].median()))
        if runs != common:
            by_grain.append({"grain_diameter_mm": float(grain), "runs": int(runs)})
    return common, by_grain


def _pours_h0_over_d(points: pd.DataFrame) -> list[float] | None:
    """[min, max] of the runs' poured h/d_g: the thickness before a run's first avalanche, its
    thickest start point."""
    starts = points[points["curve"] == "start"]
    if starts.empty:
        return None
    pours = starts.groupby(["dataset", "run"])["h_over_d"].max()
    return [round(float(pours.min()), 1), round(float(pours.max()), 1)]


def _angle_scatter(fits: pd.DataFrame, bottom: pd.DataFrame, resolution_deg: float) -> dict:
    """The bench's trigger and stop scatter from the fits' angle scatter of each curve (the
    median over grain sizes without nails), the reading's share (resolution^2 / 12) taken out."""
    out = {}
    if "residual_sd_deg" not in fits:
        return out
    for curve, key in NOISE_OF_CURVE.items():
        sd = bottom.loc[bottom["curve"] == curve, "residual_sd_deg"].astype(float).dropna()
        if len(sd):
            value = math.sqrt(max(float(sd.median()) ** 2 - resolution_deg**2 / 12.0, 0.0))
            out[key] = round(value, 3)
    return out


def _tilt_limit(fits: pd.DataFrame) -> float | None:
    """The largest tilt limit of the datasets (declared or inferred from the logs), or None."""
    if "tilt_limit_deg" not in fits:
        return None
    limits = fits["tilt_limit_deg"].astype(float).dropna()
    return round(float(limits.max()), 2) if len(limits) else None


def scenario_from_data(
    fits: pd.DataFrame, points: pd.DataFrame, angle_resolution_deg: float
) -> dict:
    """The scenario of the datasets' own design (module doc), with ``priors: results``.

    fits: the reported fits table; points: the points of every series (concatenated);
    angle_resolution_deg: the angle reading the design assumes (the bench's), whose share is
    taken out of the measured scatter.
    """
    fakir = fakir_rows(fits)
    bottom = fits.iloc[[i for i, f in enumerate(fakir) if not f]]
    grains = sorted({float(g) for g in grain_key(bottom["grain_diameter_mm"])})
    planes = sorted(
        {
            (float(row["nail_diameter_mm"]), float(row["nail_spacing_mm"]))
            for row, f in zip(fits.to_dict("records"), fakir, strict=True)
            if f
        },
        key=lambda p: (-p[1], p[0]),
    )
    runs, by_grain = _runs(fits)
    scenario: dict = {
        "grain_diameters_mm": grains,
        "planes": [{"nail_diameter_mm": d, "nail_spacing_mm": s} for d, s in planes],
        "runs_per_dataset": runs,
        "runs_by_grain": by_grain,
        "priors": "results",
    }
    measured = ["grain sizes", "planes", "runs per dataset"]
    pours = _pours_h0_over_d(points)
    if pours is not None:
        scenario["h0_over_d"] = pours
        measured.append("pours")
    tilt = _tilt_limit(fits)
    if tilt is not None:
        scenario["max_tilt_deg"] = tilt
        measured.append("tilt limit")
    noise = _angle_scatter(fits, bottom, angle_resolution_deg)
    scenario.update(noise)
    if noise:
        measured.append("angle scatter")
    n_planes = len(planes)
    scenario["description"] = (
        f"the datasets' own design: {plural(len(grains), 'grain size', in_words=False)} "
        f"on the plane without nails and {plural(n_planes, 'fakir plane', in_words=False)} "
        f"({', '.join(measured)} as logged and fitted)"
    )
    return scenario
