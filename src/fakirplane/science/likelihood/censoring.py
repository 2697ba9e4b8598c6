"""How each run ended: at the plane's tilt limit with a layer still at rest (censored), or below
it once the layer had drained; read from the residual row and dataset.yaml's ``max_tilt_deg``,
or, where dataset.yaml does not give it, from the logs (``infer_tilt_limit``)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import pandas as pd

from ...contracts import RUN_ENDS
from ...domain import mm_per_g

if TYPE_CHECKING:
    from ...io.logs import Dataset

# run_end values: the layer held at the limit; the tilt ended below it; not known from the log.
TILT_LIMIT, DRAINED, UNKNOWN = "tilt_limit", "drained", "unknown"
# Where the tilt limit came from (the ``tilt_limit_source`` of the QC and fits tables): stated
# in dataset.yaml, inferred from the logs, or neither (the run ends are then unknown).
DECLARED, INFERRED, NONE = "declared", "inferred", "none"
# The logs show a tilt limit when at least this many runs, and at least this share of the runs
# whose tilt went on past their last avalanche with a layer at rest, stopped at one common
# highest angle (``infer_tilt_limit``).  Three runs: two could share a stopping angle by chance
# of the reading; half: where most such tilts stopped elsewhere, the highest is no limit of the
# procedure.
MIN_RUNS_HELD = 3
MIN_SHARE_HELD = 0.5


@dataclass(frozen=True)
class TiltLimit:
    """A dataset's tilt limit (deg; NaN: none), where it came from (DECLARED, INFERRED, NONE),
    and the evidence of the logs (``infer_tilt_limit``): the runs held at the highest angle of
    the logs' tilts, out of the runs whose tilt went on past their last avalanche with a layer at
    rest, out of the runs with a residual angle."""

    tilt_limit_deg: float
    source: str
    n_runs_held: int = 0
    n_runs_tilted_on: int = 0
    n_runs_ended: int = 0

    def note(self, dataset: str) -> str:
        """One line for a limit not declared (empty for a declared one)."""
        if self.source == DECLARED:
            return ""
        evidence = (
            f"{self.n_runs_held} of the {self.n_runs_tilted_on} runs tilted on past their last "
            f"avalanche with a layer at rest stopped at the highest tilt; {self.n_runs_ended} "
            "runs ended"
        )
        if self.source == INFERRED:
            return (
                f"dataset {dataset}: no max_tilt_deg in dataset.yaml; tilt limit inferred from "
                f"the logs: {self.tilt_limit_deg:g} deg ({evidence}); the runs that ended there "
                "are censored"
            )
        return (
            f"dataset {dataset}: no max_tilt_deg in dataset.yaml, and the logs show no common "
            f"tilt limit ({evidence}; at least {MIN_RUNS_HELD}, and half of those tilted on, "
            "are needed): the run ends are unknown, no run is censored"
        )


def infer_tilt_limit(events: pd.DataFrame, angle_resolution_deg: float) -> TiltLimit:
    """The tilt limit the logs show, for a dataset whose dataset.yaml gives none.

    ``events``: the event table (run, event, angle_deg, mass_g).  A run's tilt ended at its
    residual row's angle.  A run that drained (or thinned below what the procedure tilts on)
    ends at its last avalanche's angle: it says nothing of a limit.  A run *tilted on* when its
    tilt ended more than half an angle reading past its last avalanche (or it had none) with a
    layer left (residual mass > 0): something else than the layer stopped the tilt.  The rule:
    the candidate is the highest angle any run's tilt reached, and no avalanche may lie above
    it (by more than half a reading); a run is *held* at it when it tilted on and ended within
    half a reading of it.  The limit is inferred when at least MIN_RUNS_HELD runs, and at least
    MIN_SHARE_HELD of the runs that tilted on, are held there; otherwise there is none (NONE).
    """
    half_reading = 0.5 * float(angle_resolution_deg)
    codes, _ = pd.factorize(events["run"], sort=False)
    angle = events["angle_deg"].to_numpy(float)
    kind = events["event"].to_numpy(object)
    residual = (kind == "residual") & np.isfinite(angle)
    if not residual.any():
        return TiltLimit(math.nan, NONE)
    # Each run's first residual row (as ``run_ends`` reads it) and its last avalanche's angle.
    first = pd.Series(np.flatnonzero(residual)).groupby(codes[residual], sort=True).first()
    end_rows = first.to_numpy()
    end_angle = angle[end_rows]
    left_g = events["mass_g"].to_numpy(float)[end_rows]
    avalanche = kind == "avalanche"
    last = pd.Series(angle[avalanche]).groupby(codes[avalanche]).max()
    last_angle = last.reindex(first.index).to_numpy(float)
    candidate = float(end_angle.max())
    highest_avalanche = float(angle[avalanche].max()) if avalanche.any() else -math.inf
    # NaN (no avalanche) compares False: a run without one tilted on.
    tilted_on = (left_g > 0) & ~(last_angle >= end_angle - half_reading)
    held = tilted_on & (end_angle >= candidate - half_reading)
    n_held, n_tilted_on = int(held.sum()), int(tilted_on.sum())
    evidence = (n_held, n_tilted_on, int(end_angle.size))
    supported = (
        highest_avalanche <= candidate + half_reading
        and n_held >= MIN_RUNS_HELD
        and n_held >= MIN_SHARE_HELD * n_tilted_on
    )
    if not supported:
        return TiltLimit(math.nan, NONE, *evidence)
    return TiltLimit(candidate, INFERRED, *evidence)


def tilt_limit(ds: Dataset) -> TiltLimit:
    """The dataset's tilt limit: dataset.yaml's ``max_tilt_deg``, else the one its logs show;
    with the logs' evidence either way (a declared limit is taken as declared)."""
    m = ds.metadata
    shown = infer_tilt_limit(ds.events, float(m["angle_resolution_deg"]))
    if m.get("max_tilt_deg") is not None:
        evidence = (shown.n_runs_held, shown.n_runs_tilted_on, shown.n_runs_ended)
        return TiltLimit(float(m["max_tilt_deg"]), DECLARED, *evidence)
    return shown


def run_ends(ds: Dataset, limit: TiltLimit | None = None) -> pd.DataFrame:
    """One row per run with a residual: its thickness, the angle reached and how the run ended.

    A run ended at the limit when its residual was weighed at the tilt limit (within half an
    angle reading): ``max_tilt_deg``, or where dataset.yaml gives none the limit the logs show
    (``tilt_limit``; ``limit``: that limit, found already).  Without either, or without the
    residual's angle, the end is ``unknown``: the fits then use no censoring term for that run.
    """
    m = ds.metadata
    per_g = mm_per_g(m)
    found = tilt_limit(ds) if limit is None else limit
    limit_deg = math.nan if found.source == NONE else found.tilt_limit_deg
    half_reading = 0.5 * float(m["angle_resolution_deg"])
    events = ds.events
    # Each run's first residual row, runs in file order of their first row.
    codes, _ = pd.factorize(events["run"], sort=False)
    residual = (events["event"] == "residual").to_numpy()
    first = pd.Series(np.flatnonzero(residual)).groupby(codes[residual], sort=True).first()
    rows = events.iloc[first.to_numpy()]
    angle = rows["angle_deg"].to_numpy(float)
    if math.isnan(limit_deg):
        end = np.full(angle.size, UNKNOWN, dtype=object)
    else:
        held = angle >= limit_deg - half_reading
        end = np.where(held, TILT_LIMIT, DRAINED).astype(object)
        end[~np.isfinite(angle)] = UNKNOWN
    return pd.DataFrame(
        {
            "run": rows["run"].to_numpy(),
            "h_residual_mm": rows["mass_g"].to_numpy(float) * per_g,
            "angle_reached_deg": angle,
            "max_tilt_deg": limit_deg,
            "run_end": end,
            "tilt_limit_source": found.source,
        }
    )[["run", *RUN_ENDS]]


# The text columns of the run ends, and their value for a run without a residual row.
_LABELS = {"run_end": UNKNOWN, "tilt_limit_source": NONE}


def with_run_ends(qc: pd.DataFrame, ends: pd.DataFrame) -> pd.DataFrame:
    """The QC table of one dataset with each run's end; a run whose end the log does not tell
    is a warning (its censoring cannot enter the fits)."""
    out = qc.drop(columns=[c for c in RUN_ENDS if c in qc.columns]).reset_index(drop=True)
    # A left join on the run (one row of ``ends`` per run), in arrays: this runs once per
    # dataset of every study replicate.
    row_of = {run: i for i, run in enumerate(ends["run"].to_numpy())}
    rows = np.array([row_of.get(run, -1) for run in out["run"].to_numpy()], dtype=int)
    found = rows >= 0
    for name in (c for c in RUN_ENDS if c not in _LABELS):  # the numbers; the labels below
        values = np.full(rows.size, math.nan)
        values[found] = ends[name].to_numpy(float)[rows[found]]
        out[name] = values
    for name, missing in _LABELS.items():
        label = np.full(rows.size, missing, dtype=object)
        if name in ends:
            label[found] = ends[name].to_numpy(object)[rows[found]]
        label[pd.isna(label)] = missing
        out[name] = label
    end = out["run_end"].to_numpy(object)
    unknown = end == UNKNOWN
    status = out["status"].to_numpy(object).copy()
    status[unknown & (status == "ok")] = "warning"
    message = out["message"].to_numpy(object).copy()
    message[unknown] = message[unknown] + (
        "; end of the run unknown (no max_tilt_deg in dataset.yaml and none the logs show, or "
        "no residual angle): a layer left at rest at the tilt limit is fitted as if it had "
        "never been tilted"
    )
    out["status"], out["message"] = status, message
    return out


# A fit group is as declared as its least declared dataset.
_SOURCE_ORDER = (NONE, INFERRED, DECLARED)


def group_tilt_limit(ends: pd.DataFrame) -> dict:
    """The tilt limit of a fit group's runs (their QC rows, ``with_run_ends``), as the fits
    table carries it: ``tilt_limit_source``, the least declared of its datasets' (NONE where any
    has none), and ``tilt_limit_deg``, the highest limit of its datasets (NaN: none)."""
    sources = set(ends["tilt_limit_source"].astype(str)) if len(ends) else {NONE}
    source = next(s for s in _SOURCE_ORDER if s in sources)
    limits = ends["max_tilt_deg"].to_numpy(float) if len(ends) else np.zeros(0)
    limits = limits[np.isfinite(limits)]
    return {
        "tilt_limit_source": source,
        "tilt_limit_deg": float(limits.max()) if limits.size else math.nan,
    }
