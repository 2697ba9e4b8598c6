"""Which detector finds the avalanches of a traces dataset, and what becomes of the events it is
unsure of: the config's ``detection`` block, checked.

``method``: ``episodes`` (an avalanche is one flow episode, ``science.detection.episodes``) or
``rates`` (rate peaks and plateau steps, ``science.detection.detector``); the method's own
settings are the block's other keys (``episodes``: under ``episodes:``).  ``flagged``: what the
event table the fits read does with an event whose existence the detector doubts (flagged
``small`` or ``near_noise``): ``keep`` it, ``merge`` its mass into the run's avalanche before it
(the first into the one after), or ``drop`` it.  ``estimate_lag``: estimate the balance's lag from
the traces when dataset.yaml does not declare it (``science.detection.lag``).  ``qc``: the
detection QC's thresholds (``science.detection.qc``).  The defaults are the ones that score best
on the bench's family of traces (docs/detection.md).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from ...errors import InputError, Problem
from .detector import DetectorSettings
from .episodes import EpisodeSettings
from .qc import qc_problems, qc_thresholds

METHODS = ("episodes", "rates")
POLICIES = ("keep", "merge", "drop")
DEFAULT_METHOD = "episodes"
DEFAULT_POLICY = "keep"
# The flags of an event that may not be an avalanche at all (the others say its mass or onset
# is less precise).
DOUBTFUL = ("small", "near_noise")
DEFAULT_ESTIMATE_LAG = False
_OWN_KEYS = ("method", "flagged", "episodes", "estimate_lag", "qc")


@dataclass(frozen=True)
class Detection:
    """A detector and its settings, and the policy for doubtful events."""

    method: str
    settings: DetectorSettings | EpisodeSettings
    flagged: str
    estimate_lag: bool = DEFAULT_ESTIMATE_LAG
    qc: tuple[tuple[str, float], ...] = ()


def detection_problems(options: dict | None, source: str) -> list[Problem]:
    """Everything wrong with a ``detection`` block, at once."""
    options = dict(options or {})
    problems = []
    method = options.get("method", DEFAULT_METHOD)
    if method not in METHODS:
        problems.append(
            Problem(
                source, f"detection method {method!r} is not known", "one of " + ", ".join(METHODS)
            )
        )
    policy = options.get("flagged", DEFAULT_POLICY)
    if policy not in POLICIES:
        problems.append(
            Problem(
                source,
                f"flagged-event policy {policy!r} is not known",
                "one of " + ", ".join(POLICIES),
            )
        )
    estimate = options.get("estimate_lag", DEFAULT_ESTIMATE_LAG)
    if not isinstance(estimate, bool):
        problems.append(
            Problem(source, f"estimate_lag {estimate!r} is not true or false", "true or false")
        )
    problems += qc_problems(options.get("qc"), f"{source} (qc)")
    episodes = options.get("episodes") or {}
    if not isinstance(episodes, dict):
        problems.append(
            Problem(source, "'episodes' must map settings to values", "e.g. {smooth_s: 1}")
        )
        episodes = {}
    rates = {k: v for k, v in options.items() if k not in _OWN_KEYS}
    problems += DetectorSettings.problems(rates, source)
    problems += EpisodeSettings.problems(episodes, f"{source} (episodes)")
    return problems


def detection_of(
    options: dict | None, source: str = "detection settings", lag_s: float | None = None
) -> Detection:
    """The detection a ``detection`` block asks for; ``lag_s``: the balance's lag dataset.yaml
    declares (the episode detector takes it off the onsets)."""
    problems = detection_problems(options, source)
    if problems:
        raise InputError(problems, title="invalid detector settings")
    options = dict(options or {})
    method = options.get("method", DEFAULT_METHOD)
    if method == "episodes":
        episodes = dict(options.get("episodes") or {})
        if lag_s is not None:
            episodes["lag_s"] = float(lag_s)
        settings = EpisodeSettings(**episodes)
    else:
        settings = DetectorSettings(**{k: v for k, v in options.items() if k not in _OWN_KEYS})
    return Detection(
        method,
        settings,
        options.get("flagged", DEFAULT_POLICY),
        options.get("estimate_lag", DEFAULT_ESTIMATE_LAG),
        tuple(sorted(qc_thresholds(options.get("qc")).items())),
    )


def apply_policy(events: pd.DataFrame, policy: str) -> tuple[pd.DataFrame, int]:
    """One run's detected events (``detect.EVENT_COLUMNS``) as the fits are to read them: the
    doubtful ones kept, merged into the avalanche before (the first into the one after) or
    dropped.  Returns (events, how many were doubtful)."""
    flags = events["flags"].fillna("").astype(str).str.split(";")
    doubtful = flags.apply(lambda f: any(x in DOUBTFUL for x in f)).to_numpy(bool)
    n = int(doubtful.sum())
    if policy == "keep" or n == 0:
        return events, n
    out = events.copy()
    if policy == "merge" and not doubtful.all():
        masses = out["mass_g"].to_numpy(float).copy()
        sds = out["mass_sd_g"].to_numpy(float).copy()
        sure = np.nonzero(~doubtful)[0]
        for i in np.nonzero(doubtful)[0]:
            before = sure[sure < i]
            j = int(before[-1]) if len(before) else int(sure[sure > i][0])
            masses[j] += masses[i]
            sds[j] = float(np.hypot(sds[j], sds[i]))
        out["mass_g"], out["mass_sd_g"] = masses, sds
    out = out[~doubtful].reset_index(drop=True)
    out["avalanche"] = np.arange(1, len(out) + 1)
    return out, n
