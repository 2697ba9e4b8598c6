"""The checked answer of the planner: replicates of a design simulated by the virtual bench and
analysed by the reported estimator, the likelihood of the whole experiment.

A replicate is the design's datasets simulated with the priors as the truth, each fakir plane
(and curve) off the collapse line by its own draw u ~ N(0, tau^2) in tan theta1 (as the
reported estimator models it); each replicate has its own seed (``replicates.replicate_seed``),
so a replicate is the same whichever chunk of the study runs it.  Its logs go through the raw
file format (``replicates.simulate_replicate``), the thickness inference, the run ends that carry
the censoring at the tilt limit, then ``science.likelihood.series``: the likelihood of every series
(``fit_likelihood``), and the collapse of ``science.collapse.gls`` with the structure and interval
the pipeline reports, so that theta1(Delta) of every plane is scored too.

``score_check`` compares the replicates' errors with the fast answer: the RMSE with its 95 %
interval (chi-square, for normal errors), the coverage of the reported 95 % intervals with its
exact binomial interval, and the ratio of the predicted sd to the RMSE.

Pure functions: no file I/O.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping

import numpy as np
import pandas as pd

from ..contracts import PLANNING_RECORDS
from ..domain import CURVES, forest_abscissa, grain_key, same_grain
from ..errors import InputError
from ..science.law import theta1_on_plane_deg
from ..science.stats import Z95, coverage_interval, rms_interval
from .design import Design, plane_measurable
from .replicates import replicate_seed

_FAILURES = (InputError, ValueError, RuntimeError, np.linalg.LinAlgError)
# What names one scored quantity (the precision rows of study.information carry the same).
KEY_COLUMNS = ("quantity", "grain_diameter_mm", "nail_diameter_mm", "nail_spacing_mm", "curve")
# The quantities scored, per group (bottom curves) and per fakir plane, and the slope.
GROUP_QUANTITIES = (
    ("theta1_deg", "theta1_inf_deg", "theta1_inf_sd_deg"),
    ("theta2_deg", "theta2_deg", "theta2_sd_deg"),
    ("lambda_mm", "lambda_mm", "log_lambda_sd"),
)


def replicate_truth_of(design: Design, replicate: int, seed: int) -> dict:
    """The truth of one replicate in the layout of ``replicates.replicate_truth``, per grain:
    {grain: truth} holding only the planes measurable at that grain size."""
    from .. import bench

    rseed = replicate_seed(seed, replicate)
    priors = design.priors
    labels = {
        bench.plane_label({"nail_diameter_mm": d, "nail_spacing_mm": s}): (d, s)
        for d, s in design.planes
    }
    # The planes' scatter about the line from a stream of its own (as the study draws it).
    scatter_rng = np.random.default_rng([rseed, 1])
    defaults = {
        **design.setup,
        "h0_over_d_min": design.h0_over_d[0],
        "h0_over_d_max": design.h0_over_d[1],
        "law": design.law,
    }
    out = {}
    for grain in design.grains_mm:
        curves = priors.curves_at(grain)
        scatter = {
            label: {c: float(priors.tau * scatter_rng.standard_normal()) for c in CURVES}
            for label in sorted(labels)
        }
        planes = {
            label: {"nail_diameter_mm": p[0], "nail_spacing_mm": p[1]}
            for label, p in labels.items()
            if plane_measurable(grain, p, curves, priors.collapse_slope)
        }
        out[grain] = {
            "replicate": int(replicate),
            "seed": rseed,
            "tau": priors.tau,
            "collapse_slope": priors.collapse_slope,
            "planes": planes,
            "defaults": {**defaults, "n_runs": design.runs_of(grain)},
            "grains": [
                {
                    "grain_diameter_mm": grain,
                    "start": curves["start"],
                    "stop": curves["stop"],
                    "scatter": {k: v for k, v in scatter.items() if k in planes},
                }
            ],
        }
    return out


def _truth_theta1(design: Design, grain, plane, curve, scatter) -> float:
    p = design.priors.curves_at(grain)[curve]
    x = forest_abscissa(plane[0], plane[1], grain)
    t1 = theta1_on_plane_deg(p["theta1_deg"], design.priors.collapse_slope * x)
    return theta1_on_plane_deg(t1, scatter)


def check_replicate(design: Design, replicate: int, seed: int) -> pd.DataFrame:
    """Simulate and analyse one replicate: its records (``contracts.PLANNING_RECORDS``)."""
    from ..domain import catalog_of
    from ..science.collapse.gls import REPORTED_INTERVAL, REPORTED_STRUCTURE, collapse_gls
    from ..science.likelihood.censoring import run_ends
    from ..science.likelihood.series import collapse_inputs, fit_likelihood, plane_data
    from ..science.thickness.weighings import thickness_points
    from .replicates import simulate_replicate

    truths = replicate_truth_of(design, replicate, seed)
    base = {"replicate": int(replicate), "runs_per_dataset": design.runs_per_dataset}
    datasets = {}
    try:
        for truth in truths.values():
            datasets.update(simulate_replicate(truth)[0])
        started = time.perf_counter()
        ids = sorted(datasets)
        planes = [
            plane_data(
                d, datasets[d].metadata, thickness_points(datasets[d]), run_ends(datasets[d])
            )
            for d in ids
        ]
        fits = fit_likelihood(planes, law=design.law, catalog=catalog_of(datasets.values()))
        keys, x, y, cov = collapse_inputs(fits)
        collapse = collapse_gls(
            x,
            y,
            cov,
            planes=[k[0] for k in keys],
            structure=REPORTED_STRUCTURE,
            interval=REPORTED_INTERVAL,
        )
        seconds = time.perf_counter() - started
    except _FAILURES as exc:
        text = exc.render() if isinstance(exc, InputError) else f"{type(exc).__name__}: {exc}"
        return _frame([{**base, "quantity": "collapse_slope", "error": " ".join(text.split())}])
    rows = [
        {
            **base,
            "quantity": "collapse_slope",
            "truth": design.priors.collapse_slope,
            "estimate": collapse["slope"],
            "sd": collapse["slope_sd"],
            "seconds": seconds,
        }
    ]
    for g in (g for fit in fits for g in fit.group_table()):
        grain = next(d for d in design.grains_mm if same_grain(d, g["grain_diameter_mm"]))
        truth = design.priors.curves_at(grain)[g["curve"]]
        for quantity, key, sd_key in GROUP_QUANTITIES:
            sd = g[sd_key] * (g["lambda_mm"] if quantity == "lambda_mm" else 1.0)
            rows.append(
                {
                    **base,
                    "quantity": quantity,
                    "grain_diameter_mm": grain,
                    "curve": g["curve"],
                    "truth": truth[quantity],
                    "estimate": g[key],
                    "sd": sd,
                    "seconds": seconds,
                }
            )
    fakir = [(fit, fi, key) for fit in fits for fi, key in enumerate(fit.design.fakir_keys)]
    for fit, fi, (plane_id, curve) in fakir:
        meta = datasets[plane_id].metadata
        grain = next(v for v in design.grains_mm if same_grain(v, meta["grain_diameter_mm"]))
        plane = (float(meta["nail_diameter_mm"]), float(meta["nail_spacing_mm"]))
        plane = next(p for p in design.planes if np.allclose(p, plane))
        label = next(
            k
            for k, v in truths[grain]["planes"].items()
            if np.allclose((v["nail_diameter_mm"], v["nail_spacing_mm"]), plane)
        )
        u = truths[grain]["grains"][0]["scatter"][label][curve]
        k = 3 * fit.design.n_curves + fi
        rows.append(
            {
                **base,
                "quantity": "theta1_deg",
                "grain_diameter_mm": grain,
                "nail_diameter_mm": plane[0],
                "nail_spacing_mm": plane[1],
                "curve": curve,
                "truth": _truth_theta1(design, grain, plane, curve, u),
                "estimate": float(fit.values[k]),
                "sd": math.sqrt(max(float(fit.covariance[k, k]), 0.0)),
                "seconds": seconds,
            }
        )
    return _frame(rows)


def _frame(rows: list[dict]) -> pd.DataFrame:
    frame = pd.DataFrame(rows, columns=list(PLANNING_RECORDS.columns))
    frame["error"] = frame["error"].fillna("").astype(str)
    frame["curve"] = frame["curve"].fillna("").astype(str)
    return frame


def _check_task(task: tuple) -> pd.DataFrame:
    design, replicate, seed = task
    return check_replicate(design, replicate, seed)


def check_chunk(
    design: Design, replicates, seed: int, jobs: int = 1, quiet: bool = True
) -> pd.DataFrame:
    """The records of several replicates (one workflow job, or the command line's checked
    answer): on ``jobs`` processes (``parallel.run_tasks``; None: every core), with a progress
    bar on a terminal unless ``quiet``.  The records do not depend on ``jobs``."""
    from ..parallel import run_tasks

    frames = run_tasks(
        _check_task,
        [(design, int(r), seed) for r in replicates],
        jobs=jobs,
        description=f"checked replicates, {design.runs_per_dataset} runs a dataset",
        unit="replicate",
        quiet=quiet,
    )
    if not frames:
        return _frame([])
    return pd.concat(frames, ignore_index=True)


def score_check(records: pd.DataFrame) -> list[dict]:
    """One row per (runs per dataset, quantity, grain, plane, curve): the replicates' bias, RMSE
    with its 95 % interval, the coverage of the reported 95 % intervals and the mean sd."""
    ok = records[records["error"].fillna("") == ""].copy()
    keys = ["runs_per_dataset", *KEY_COLUMNS]
    for k in keys[2:5]:
        ok[k] = ok[k].astype(float).fillna(-1.0)  # groupby keeps the slope's empty cells
    out = []
    for key, g in ok.groupby(keys, sort=True):
        err = g["estimate"].to_numpy(float) - g["truth"].to_numpy(float)
        sd = g["sd"].to_numpy(float)
        finite = np.isfinite(err)
        err, sd = err[finite], sd[finite]
        n = int(err.size)
        if n == 0:
            continue
        rmse = math.sqrt(float(np.mean(err**2)))
        lo, hi = rms_interval(rmse, n)
        with_sd = np.isfinite(sd)
        covered = int(np.sum(np.abs(err[with_sd]) <= Z95 * sd[with_sd]))
        c_lo, c_hi = coverage_interval(covered, int(with_sd.sum()))
        row = dict(zip(keys, key, strict=True))
        for k in keys[2:5]:
            row[k] = None if row[k] == -1.0 else row[k]
        failed = records[(records["runs_per_dataset"] == key[0]) & (records["error"] != "")]
        row.update(
            n_replicates=n,
            bias=float(err.mean()),
            rmse=rmse,
            rmse_lo=lo,
            rmse_hi=hi,
            coverage95=covered / with_sd.sum() if with_sd.any() else None,
            coverage95_lo=c_lo,
            coverage95_hi=c_hi,
            mean_sd=float(np.mean(sd[with_sd])) if with_sd.any() else None,
            seconds_per_replicate=float(g.drop_duplicates("replicate")["seconds"].median()),
            n_failed=int(failed["replicate"].nunique()),
        )
        out.append(row)
    return out


def quantity_key(row: Mapping) -> tuple:
    """(quantity, grain, nail diameter, nail spacing, curve), lengths rounded as grain sizes
    are (``domain.grain_key``), so that a row read back from a table finds its prediction."""

    def mm(value):
        if value is None or (isinstance(value, float) and math.isnan(value)):
            return None
        return grain_key(value)

    return (
        row["quantity"],
        mm(row["grain_diameter_mm"]),
        mm(row["nail_diameter_mm"]),
        mm(row["nail_spacing_mm"]),
        row["curve"] or "",
    )


def compare(predicted: Mapping, scored: list[dict]) -> list[dict]:
    """The fast answer's sd beside the replicates' RMSE, per quantity (``predicted``: the
    predicted sd by ``quantity_key``)."""
    out = []
    for row in scored:
        sd = predicted.get(quantity_key(row))
        inside = sd is not None and row["rmse_lo"] <= sd <= row["rmse_hi"]
        out.append(
            {
                **row,
                "predicted_sd": sd,
                "predicted_over_rmse": None if sd is None else sd / row["rmse"],
                "predicted_inside_rmse_interval": bool(inside),
            }
        )
    return out
