"""Small avalanches that begin while the flow before them settles, for the episode detector.

The step statistic of ``episodes`` keeps both its windows off an episode and the
``settling_s`` after it, since the pan's overshoot and the stragglers' creep are steps there;
so it is blind to an avalanche that starts in that settling.  Here the step at a sample of the
settling is the mean over ``step_window_s`` after it less the mean from the episode's end up
to it (at most a window), less what the line through that stretch carries on to the after
window's middle: a tail only slows, so that line's slope (at least 0) is at most the creep to
come.  Its noise is the same statistic's on the run's quiet trace, for each length of the
stretch before; a step above ``settling_step_sd`` of it and above ``tail_fraction`` of the
episode's own rise (a large flow's stragglers, a share of its mass, can creep faster than the
quiet trace's noise) is a candidate, the largest one per settling.  Off unless
``settling_step_sd`` is above 0 (docs/detection.md says what it found on the family).

Arrays in, sample indices out: no files.
"""

from __future__ import annotations

import math

import numpy as np


def settling_step(m: np.ndarray, at, before: int, after: int) -> np.ndarray:
    """At each sample of ``at``: the mean of ``m`` over ``after`` samples from it less the mean
    over the ``before`` samples up to it, less the creep the line through those carries on to
    the after window's middle (its slope clipped at 0: a settling tail only slows)."""
    at = np.asarray(at, int)
    c = np.concatenate([[0.0], np.cumsum(m)])
    mean_after = (c[at + after] - c[at]) / after
    mean_before = (c[at] - c[at - before]) / before
    centred = np.arange(before) - (before - 1) / 2.0
    stretch = m[at[:, None] - before + np.arange(before)[None, :]]
    slope = np.maximum(0.0, stretch @ centred / float(centred @ centred))
    return mean_after - mean_before - slope * (before + after) / 2.0


def _null_levels(m, busy, lengths, after: int, sigma: float):
    """Per length of the stretch before: the statistic's median and robust sd over the quiet
    trace (at least the white noise's part)."""
    n = len(m)
    busy_count = np.concatenate([[0], np.cumsum(busy)])
    centre, spread = [], []
    for before in lengths:
        at = np.arange(before, n - after + 1)
        x = settling_step(m, at, before, after) if len(at) else np.zeros(0)
        x = x[busy_count[at + after] - busy_count[at - before] == 0] if len(at) else x
        mid = float(np.median(x)) if len(x) >= 10 else 0.0
        sd = 1.4826 * float(np.median(np.abs(x - mid))) if len(x) >= 10 else 0.0
        centre.append(mid)
        spread.append(max(sd, sigma * math.sqrt(1.0 / before + 1.0 / after)))
    return np.array(centre), np.array(spread)


def settling_steps(m, episodes, sigma: float, s, per_s: float, min_before: int) -> list:
    """(sample, its episode's end) where a step begins in an episode's settling (at most one
    per episode):
    ``m`` the despiked reading, ``episodes`` [start, end) sample ranges, ``s`` the episode
    settings (``settling_step_sd``, ``step_window_s``, ``settling_s``, ``tail_fraction``)."""
    if s.settling_step_sd <= 0:
        return []
    n, full = len(m), max(2, round(s.step_window_s * per_s))
    settle = round(s.settling_s * per_s)
    busy = np.zeros(n, bool)
    for lo, hi in episodes:
        busy[max(0, lo - full) : min(n, hi + settle + full)] = True
    lengths = np.arange(min_before, full + 1)
    centre, spread = _null_levels(m, busy, lengths, full, sigma)
    out = []
    for k, (lo, hi) in enumerate(episodes):
        nxt = episodes[k + 1][0] if k + 1 < len(episodes) else n
        # up to where the half window of the plain step statistic starts to look
        at = np.arange(hi + min_before, min(hi + settle + full // 2, nxt - full) + 1)
        if not len(at):
            continue
        before = np.minimum(full, at - hi)
        j = before - min_before
        step = np.array(
            [settling_step(m, [a], int(b), full)[0] for a, b in zip(at, before, strict=True)]
        )
        z = (step - centre[j]) / spread[j]
        best = int(np.argmax(z))
        rise = float(m[min(n - 1, hi)] - m[max(0, lo)])
        if z[best] > s.settling_step_sd and step[best] >= s.tail_fraction * rise:
            out.append((int(at[best]), int(hi)))
    return out
