"""The balance's lag, estimated from a dataset's own traces when ``dataset.yaml`` does not
declare it (``balance_lag_s``), for the episode detector to take off its onsets.

The episode detector's onset is where the reading first departs from the rest plateau's line
by ``onset_sd`` of its scatter.  Between the avalanche's start and that departure lies the part
of the rise the threshold cannot see: the balance's response (its firmware's moving average and
its pan round an abrupt front off) and the front's own shape.  That rise has the same shape for
every avalanche of one balance, scaled by its size; so the start marked by the tangent at the
steepest rise (where the tangent meets the plateau's line) is the same time after the true
start for all of them, while the departure comes later the smaller the avalanche.  Per dataset:

1. For each clean avalanche (no flag, a rest plateau of at least ``settling_s`` +
   ``MIN_BASELINE_S`` before it), the plateau's line over its last ``level_window_s``, ending
   ``PRE_ONSET_S`` before the departure; the steepest rise (the peak of the smoothed rate,
   ``smooth_s``) and the tangent's start there: the steepest time less the reading's excess
   over the line divided by the rate.
2. The gap of each avalanche: its tangent's start less its departure.  The largest avalanches
   (the ``TOP_FRACTION`` of highest peak rate) depart almost at their start, so their median gap
   is the tangent's delay after the start; an avalanche's lag is that less its own gap.
3. The dataset's lag is the median of the avalanches' lags, its sd their robust sd (1.4826
   MAD), from at least ``MIN_EPISODES``.  It leaves out what the largest avalanches' departures
   themselves lose (measured on the family: docs/detection.md).

Arrays in, numbers out: no files.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pandas as pd

from .detector import _running_median

# The plateau's line ends this long before the departure (before any part of the rise: a
# smooth front's unseen part is under 2 s on the family, whose fronts last 1.5-4 s).
PRE_ONSET_S = 2.0
# The share of the clean avalanches, by peak rate, whose median gap is the tangent's delay.
TOP_FRACTION = 0.2
# A plateau shorter than this (beyond the settling time) gives no line to measure a rise from.
MIN_BASELINE_S = 5.0
# Fewer clean episodes than this: no estimate (the lag stays at the detector's setting).
MIN_EPISODES = 5

# Where the lag taken off a dataset's onsets came from (the detection QC's ``lag_source``).
LAG_SOURCES = ("declared", "estimated", "configured", "none")


def episode_gaps(time_s, mass_g, events: pd.DataFrame, settings) -> list[tuple[float, float]]:
    """(gap, peak rate) of each clean avalanche of one run: the tangent's start at the steepest
    rise less the departure (s), of the run's events detected with no lag taken off
    (``detector.EVENT_COLUMNS``)."""
    from .episodes import smoothed_rate

    t = np.asarray(time_s, float)
    if len(t) < 10 or events.empty:
        return []
    m = _running_median(np.asarray(mass_g, float), settings.spike_window_samples)
    rate = smoothed_rate(m, float(np.median(np.diff(t))), settings.smooth_s)
    onsets = events["onset_time_s"].to_numpy(float)
    flags = events["flags"].fillna("").astype(str).to_numpy()
    plateau = events["plateau_s"].to_numpy(float)
    need = settings.settling_s + MIN_BASELINE_S + PRE_ONSET_S
    out = []
    for k, onset in enumerate(onsets):
        before = onset - t[0] if k == 0 else plateau[k - 1]
        if flags[k] or before < need:
            continue
        end = onset - PRE_ONSET_S
        start = max(end - settings.level_window_s, end - (before - settings.settling_s))
        base = (t >= start) & (t < end)
        stop = onsets[k + 1] if k + 1 < len(onsets) else t[-1]
        ahead = np.nonzero((t >= onset) & (t < min(stop, onset + 10.0)))[0]
        if base.sum() < 10 or len(ahead) < 2:
            continue
        i = int(ahead[int(np.argmax(rate[ahead]))])
        if rate[i] <= 0:
            continue
        slope, level = np.polyfit(t[base] - end, m[base], 1)
        excess = m[i] - (level + slope * (t[i] - end))
        out.append((float(t[i] - excess / (rate[i] - slope) - onset), float(rate[i])))
    return out


def pooled_lag(gaps: list[tuple[float, float]]) -> tuple[float, float, int] | None:
    """(lag, its robust sd, avalanches) of a dataset's (gap, peak rate) pairs; None with too
    few."""
    g = np.array([x for x in gaps if np.isfinite(x[0])], float).reshape(-1, 2)
    if len(g) < MIN_EPISODES:
        return None
    top = g[g[:, 1] >= np.quantile(g[:, 1], 1 - TOP_FRACTION), 0]
    lags = float(np.median(top)) - g[:, 0]
    centre = float(np.median(lags))
    return centre, 1.4826 * float(np.median(np.abs(lags - centre))), int(len(g))


def detect_with_lag(runs, traces, chosen, declared_lag_s, estimate: bool, **resolutions):
    """A dataset's detection (``detector.detect_dataset``) with the lag its onsets lose:
    declared (``declared_lag_s``, dataset.yaml), else estimated from its traces when
    ``estimate`` (the episode detector only; a first pass with no lag gives the episodes),
    else the detector's setting.  Returns (events, detections, summary, lag record: lag_s,
    lag_sd_s, lag_source, lag_episodes)."""
    from .detector import detect_dataset
    from .episodes import EpisodeSettings

    settings = chosen.settings
    episodes = isinstance(settings, EpisodeSettings)
    record = {"lag_s": 0.0, "lag_sd_s": None, "lag_source": "none", "lag_episodes": 0}
    if episodes and declared_lag_s is not None:
        settings = replace(settings, lag_s=float(declared_lag_s))
        record.update(lag_s=float(declared_lag_s), lag_source="declared")
    elif episodes and estimate:
        first = replace(settings, lag_s=0.0)
        passed = detect_dataset(runs, traces, first, flagged=chosen.flagged, **resolutions)
        found = passed[1]
        gaps = []
        for run, own in found.groupby("run", sort=True):
            trace = traces[int(run)]
            gaps += episode_gaps(trace["time_s"], trace["mass_g"], own, first)
        pooled = pooled_lag(gaps)
        if pooled is None and settings.lag_s == 0:  # nothing to change: the first pass stands
            return (*passed, record)
        if pooled is not None:
            lag, sd, n = pooled
            settings = replace(settings, lag_s=lag)
            record.update(lag_s=lag, lag_sd_s=sd, lag_source="estimated", lag_episodes=n)
    if record["lag_source"] == "none" and episodes and settings.lag_s > 0:
        record.update(lag_s=float(settings.lag_s), lag_source="configured")
    events, detections, summary = detect_dataset(
        runs, traces, settings, flagged=chosen.flagged, **resolutions
    )
    return events, detections, summary, record
