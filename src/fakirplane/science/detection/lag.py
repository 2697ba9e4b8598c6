"""The balance's lag, estimated from a dataset's own traces when ``dataset.yaml`` does not
declare it (``balance_lag_s``), for the episode detector to take off its onsets.

The episode detector's onset is where the reading first departs from the rest plateau's line
by ``onset_sd`` of its scatter.  Between the avalanche's start and that departure lies the part
of the rise the threshold cannot see: the balance's own response (the firmware's moving average
turns an abrupt front into a quadratic start, the pan adds its delay) and the front's shape.
The balance's part is the same for every episode of one balance, so it is estimated per
episode from the shape of the rise and pooled over the dataset:

1. For each clean avalanche (no flag, a rest plateau of at least ``settling_s`` +
   ``MIN_BASELINE_S`` before it), the plateau's line over its last ``level_window_s``, ending
   ``PRE_ONSET_S`` before the departure (before any part of the rise).
2. The reading's excess over that line, from ``PRE_ONSET_S`` before the departure up to
   ``EARLY_FRACTION`` of its value at the steepest rise (the peak of the smoothed rate), is
   fitted with a power-law start
   ``A (t - t0)^p`` (``p`` among ``POWERS``: 1 for an abrupt front, 2 for one behind a moving
   average or a gamma front of shape 2; ``t0`` on a grid of ``GRID_S``): the episode's start.
3. The episode's delay is the departure less that start; the dataset's lag is the median of
   the episodes' delays, its sd their robust sd (1.4826 MAD), from at least ``MIN_EPISODES``.

Arrays in, numbers out: no files.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pandas as pd

from .detector import _running_median

# Fitted start exponents: abrupt (1) to a gamma front behind a filter (4).
POWERS = (1.0, 1.5, 2.0, 3.0, 4.0)
# The rise is looked for up to this long before the departure (a smooth front's unseen part is
# under 2 s on the family, whose fronts last 1.5-4 s), and the plateau's line ends there.
PRE_ONSET_S = 2.0
GRID_S = 0.01
# The start's shape is fitted up to this fraction of the excess at the steepest rise (beyond,
# a filtered abrupt front is a straight ramp that would pull the start late).
EARLY_FRACTION = 0.25
# A plateau shorter than this (beyond the settling time) gives no line to measure a rise from.
MIN_BASELINE_S = 5.0
# Fewer clean episodes than this: no estimate (the lag stays at the detector's setting).
MIN_EPISODES = 5

# Where the lag taken off a dataset's onsets came from (the detection QC's ``lag_source``).
LAG_SOURCES = ("declared", "estimated", "configured", "none")


def rise_start(t: np.ndarray, excess: np.ndarray) -> tuple[float, float]:
    """(t0, p) of the least-squares ``A (t - t0)_+^p`` through the excess (t increasing)."""
    grid = np.arange(t[0], t[-1] - GRID_S, GRID_S)
    if not len(grid):
        return float(t[0]), 1.0
    lead = np.clip(t[None, :] - grid[:, None], 0.0, None)  # (grid, samples)
    best = (np.inf, float(t[0]), 1.0)
    ee = float(excess @ excess)
    for p in POWERS:
        x = lead**p
        xx = np.einsum("ij,ij->i", x, x)
        xe = x @ excess
        sse = ee - np.where(xx > 0, xe**2 / np.where(xx > 0, xx, 1.0), 0.0)
        sse = np.where(xe > 0, sse, np.inf)  # a rise, not a fall
        i = int(np.argmin(sse))
        if sse[i] < best[0]:
            best = (float(sse[i]), float(grid[i]), p)
    return best[1], best[2]


def episode_delays(time_s, mass_g, events: pd.DataFrame, settings) -> list[float]:
    """The delay of each clean avalanche's departure after its fitted start (s), of one run's
    events detected with no lag taken off (``detector.EVENT_COLUMNS``)."""
    from .episodes import smoothed_rate

    t = np.asarray(time_s, float)
    if len(t) < 10 or events.empty:
        return []
    m = _running_median(np.asarray(mass_g, float), settings.spike_window_samples)
    dt = float(np.median(np.diff(t)))
    rate = smoothed_rate(m, dt, settings.smooth_s)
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
        steep = t[ahead[int(np.argmax(rate[ahead]))]]
        slope, level = np.polyfit(t[base] - end, m[base], 1)
        rise = (t >= end) & (t <= steep)
        if rise.sum() < 4:
            continue
        excess = m[rise] - (level + slope * (t[rise] - end))
        # the start's shape only: up to a quarter of the excess at the steepest rise
        early = np.nonzero(excess > EARLY_FRACTION * excess[-1])[0]
        keep = int(early[0]) + 1 if len(early) else len(excess)
        if keep < 4:
            continue
        t0, _ = rise_start(t[rise][:keep], excess[:keep])
        out.append(float(onset - t0))
    return out


def pooled_lag(delays: list[float]) -> tuple[float, float, int] | None:
    """(lag, its robust sd, episodes) of a dataset's delays; None with too few."""
    d = np.asarray(delays, float)
    d = d[np.isfinite(d)]
    if len(d) < MIN_EPISODES:
        return None
    centre = float(np.median(d))
    return centre, 1.4826 * float(np.median(np.abs(d - centre))), int(len(d))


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
        record.update(lag_s=float(declared_lag_s), lag_source="declared")
    elif episodes and estimate:
        first = replace(settings, lag_s=0.0)
        _, found, _ = detect_dataset(runs, traces, first, flagged=chosen.flagged, **resolutions)
        delays = []
        for run, own in found.groupby("run", sort=True):
            trace = traces[int(run)]
            delays += episode_delays(trace["time_s"], trace["mass_g"], own, first)
        pooled = pooled_lag(delays)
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
