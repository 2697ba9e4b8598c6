"""How each run ended: at the plane's tilt limit with a layer still at rest (censored), or below
it once the layer had drained; read from the residual row and dataset.yaml's ``max_tilt_deg``."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
import pandas as pd

from ...contracts import RUN_ENDS
from ..thickness.weighings import mm_per_g

if TYPE_CHECKING:
    from ...io.logs import Dataset

# run_end values: the layer held at the limit; the tilt ended below it; not known from the log.
TILT_LIMIT, DRAINED, UNKNOWN = "tilt_limit", "drained", "unknown"


def run_ends(ds: Dataset) -> pd.DataFrame:
    """One row per run with a residual: its thickness, the angle reached and how the run ended.

    A run ended at the limit when its residual was weighed at ``max_tilt_deg`` (within half an
    angle reading).  Without ``max_tilt_deg`` or without the residual's angle the end is
    ``unknown``: the fits then use no censoring term for that run.
    """
    m = ds.metadata
    per_g = mm_per_g(m)
    limit = m.get("max_tilt_deg")
    half_reading = 0.5 * float(m["angle_resolution_deg"])
    events = ds.events
    # Each run's first residual row, runs in file order of their first row.
    codes, _ = pd.factorize(events["run"], sort=False)
    residual = (events["event"] == "residual").to_numpy()
    first = pd.Series(np.flatnonzero(residual)).groupby(codes[residual], sort=True).first()
    rows = events.iloc[first.to_numpy()]
    angle = rows["angle_deg"].to_numpy(float)
    if limit is None:
        end = np.full(angle.size, UNKNOWN, dtype=object)
    else:
        held = angle >= float(limit) - half_reading
        end = np.where(held, TILT_LIMIT, DRAINED).astype(object)
        end[~np.isfinite(angle)] = UNKNOWN
    return pd.DataFrame(
        {
            "run": rows["run"].to_numpy(),
            "h_residual_mm": rows["mass_g"].to_numpy(float) * per_g,
            "angle_reached_deg": angle,
            "max_tilt_deg": math.nan if limit is None else float(limit),
            "run_end": end,
        }
    )[["run", *RUN_ENDS]]


def with_run_ends(qc: pd.DataFrame, ends: pd.DataFrame) -> pd.DataFrame:
    """The QC table of one dataset with each run's end; a run whose end the log does not tell
    is a warning (its censoring cannot enter the fits)."""
    out = qc.drop(columns=[c for c in RUN_ENDS if c in qc.columns]).reset_index(drop=True)
    # A left join on the run (one row of ``ends`` per run), in arrays: this runs once per
    # dataset of every study replicate.
    row_of = {run: i for i, run in enumerate(ends["run"].to_numpy())}
    rows = np.array([row_of.get(run, -1) for run in out["run"].to_numpy()], dtype=int)
    found = rows >= 0
    for name in (c for c in RUN_ENDS if c != "run_end"):  # the numbers; the label below
        values = np.full(rows.size, math.nan)
        values[found] = ends[name].to_numpy(float)[rows[found]]
        out[name] = values
    end = np.full(rows.size, UNKNOWN, dtype=object)
    end[found] = ends["run_end"].to_numpy(object)[rows[found]]
    end[pd.isna(end)] = UNKNOWN
    out["run_end"] = end
    unknown = end == UNKNOWN
    status = out["status"].to_numpy(object).copy()
    status[unknown & (status == "ok")] = "warning"
    message = out["message"].to_numpy(object).copy()
    message[unknown] = message[unknown] + (
        "; end of the run unknown (no max_tilt_deg in dataset.yaml, or no residual angle): "
        "a layer left at rest at the tilt limit is fitted as if it had never been tilted"
    )
    out["status"], out["message"] = status, message
    return out
