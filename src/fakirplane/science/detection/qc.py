"""A traces dataset's detection, checked as a whole: how many events the detector doubts, how
well the detected outflows close against the pours and residuals of runs.csv, and the balance
lag taken off the onsets.  A dataset that fails is named by the detect job and its reasons
written beside its events (``detection_qc.json``), so that flagged events never reach the fits
unnoticed.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from .choice import DOUBTFUL

# Beyond these a dataset's detection is not to be trusted without a look at its check figure:
# more than a tenth of its events doubtful, or a run whose detected outflow plus residual
# misses its pour by more than 2 % (the mass balance's own warning level is 1 %).
MAX_DOUBTFUL_SHARE = 0.10
MAX_CLOSURE_FRACTION = 0.02


def detection_qc(detections: pd.DataFrame, runs: pd.DataFrame, lag_s: float, policy: str) -> dict:
    """The QC of one dataset: ``detections`` (contracts.DETECTIONS), ``runs`` (the run summary,
    contracts.TRACE_RUNS), the lag taken off the onsets and the flagged-event policy."""
    flags = detections["flags"].fillna("").astype(str)
    doubtful = flags.apply(lambda f: any(x in DOUBTFUL for x in f.split(";")))
    share = float(doubtful.mean()) if len(flags) else 0.0
    closure = runs["closure_fraction"].to_numpy(float)
    worst = float(np.nanmax(np.abs(closure))) if len(closure) else 0.0
    reasons = []
    if share > MAX_DOUBTFUL_SHARE:
        reasons.append(
            f"{share:.0%} of the events are flagged small or near_noise "
            f"(more than {MAX_DOUBTFUL_SHARE:.0%})"
        )
    if worst > MAX_CLOSURE_FRACTION:
        run = int(runs["run"].to_numpy()[int(np.nanargmax(np.abs(closure)))])
        reasons.append(
            f"run {run}'s outflows and residual miss its pour by {worst:.1%} "
            f"(more than {MAX_CLOSURE_FRACTION:.0%})"
        )
    return {
        "events": int(len(detections)),
        "doubtful": int(doubtful.sum()),
        "doubtful_share": share,
        "worst_closure_fraction": worst,
        "median_closure_fraction": float(np.nanmedian(closure)) if len(closure) else 0.0,
        "balance_lag_s": float(lag_s),
        "flagged_policy": policy,
        "passed": not reasons,
        "reasons": reasons,
    }
