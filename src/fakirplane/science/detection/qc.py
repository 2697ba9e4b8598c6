"""A traces dataset's detection, checked as a whole: how many events the detector doubts, how
well the detected outflows close against the pours and residuals of runs.csv, and the balance
lag taken off the onsets (and where it came from).  A dataset that fails is named by the detect
and fits jobs and in the manuscript, its reasons written beside its events
(``detection_qc.json``) and carried into fits.csv, so that flagged events never reach the fits
unnoticed.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from ...errors import Problem

# The thresholds (the config's ``detection.qc``; these defaults their one home).  Beyond them a
# dataset's detection is not to be trusted without a look at its check figure.  Set on the
# bench's family (docs/detection.md, "The detection QC's thresholds"; 40 members detected by
# the episode detector): the clean members reach 1.8 % flagged and a worst closure of 4.1 %;
# the rates detector on the all-features members flags 5-20 %, and a pour mis-weighed by 10 %
# misses by at least 5.4 %.
QC_DEFAULTS = {"max_flagged_share": 0.04, "max_closure_fraction": 0.05}

# The QC's verdicts, as fits.csv carries them (an event-table dataset has no detection).
PASSED, FAILED, NOT_APPLICABLE = "pass", "fail", "not applicable"


def qc_problems(options: dict | None, source: str) -> list[Problem]:
    """What is wrong with a ``qc`` block: unknown keys, values not in (0, 1]."""
    if options is None:
        return []
    if not isinstance(options, dict):
        return [
            Problem(source, "'qc' must map thresholds to values", "e.g. {max_flagged_share: 0.1}")
        ]
    problems = []
    for key, value in options.items():
        if key not in QC_DEFAULTS:
            problems.append(
                Problem(source, f"unknown QC threshold {key!r}", "one of " + ", ".join(QC_DEFAULTS))
            )
        elif isinstance(value, bool) or not isinstance(value, int | float) or not 0 < value <= 1:
            problems.append(
                Problem(
                    source,
                    f"QC threshold {key} = {value!r} is not a fraction",
                    "a number in (0, 1]",
                )
            )
    return problems


def qc_thresholds(options: dict | None) -> dict[str, float]:
    """The thresholds a (checked) ``qc`` block asks for, the others at their defaults."""
    return {**QC_DEFAULTS, **{k: float(v) for k, v in (options or {}).items()}}


def detection_qc(
    detections: pd.DataFrame,
    runs: pd.DataFrame,
    lag: dict,
    policy: str,
    thresholds: dict | None = None,
) -> dict:
    """The QC of one dataset: ``detections`` (contracts.DETECTIONS), ``runs`` (the run summary,
    contracts.TRACE_RUNS), the lag record (``lag.detect_with_lag``: lag_s, lag_sd_s,
    lag_source, lag_episodes), the flagged-event policy and the thresholds (None: defaults)."""
    from .choice import DOUBTFUL

    limits = qc_thresholds(thresholds)
    flags = detections["flags"].fillna("").astype(str)
    doubtful = flags.apply(lambda f: any(x in DOUBTFUL for x in f.split(";")))
    share = float(doubtful.mean()) if len(flags) else 0.0
    closure = runs["closure_fraction"].to_numpy(float)
    worst = float(np.nanmax(np.abs(closure))) if len(closure) else 0.0
    reasons = []
    if share > limits["max_flagged_share"]:
        reasons.append(
            f"{share:.0%} of the events are flagged small or near_noise "
            f"(more than {limits['max_flagged_share']:.1%})"
        )
    if worst > limits["max_closure_fraction"]:
        run = int(runs["run"].to_numpy()[int(np.nanargmax(np.abs(closure)))])
        reasons.append(
            f"the outflows and residual of run {run} miss its pour by {worst:.1%} "
            f"(more than {limits['max_closure_fraction']:.1%})"
        )
    return {
        "events": int(len(detections)),
        "doubtful": int(doubtful.sum()),
        "doubtful_share": share,
        "worst_closure_fraction": worst,
        "median_closure_fraction": float(np.nanmedian(closure)) if len(closure) else 0.0,
        "balance_lag_s": float(lag["lag_s"]),
        "lag_sd_s": lag.get("lag_sd_s"),
        "lag_source": lag["lag_source"],
        "lag_episodes": int(lag.get("lag_episodes", 0)),
        "flagged_policy": policy,
        "thresholds": limits,
        "passed": not reasons,
        "reasons": reasons,
    }


def group_detection_qc(qcs: list[dict]) -> dict:
    """The detection QC of one fit group, as fits.csv carries it, from its datasets' QCs (empty:
    every dataset an event table): the verdict, the share flagged over all its events, the worst
    closure, the lag (the largest, and its sources), the reasons of each failing dataset."""
    if not qcs:
        return {
            "detection_qc": NOT_APPLICABLE,
            "detection_flagged_share": None,
            "detection_worst_closure_fraction": None,
            "detection_lag_s": None,
            "detection_lag_source": NOT_APPLICABLE,
            "detection_qc_reasons": NOT_APPLICABLE,
        }
    events = sum(q["events"] for q in qcs)
    failing = [q for q in qcs if not q["passed"]]
    return {
        "detection_qc": FAILED if failing else PASSED,
        "detection_flagged_share": sum(q["doubtful"] for q in qcs) / events if events else 0.0,
        "detection_worst_closure_fraction": max(q["worst_closure_fraction"] for q in qcs),
        "detection_lag_s": max(q["balance_lag_s"] for q in qcs),
        "detection_lag_source": ";".join(sorted({q["lag_source"] for q in qcs})),
        "detection_qc_reasons": "; ".join(
            f"{q['dataset']}: {r}" if len(qcs) > 1 else r for q in failing for r in q["reasons"]
        ),
    }
