"""Avalanches from a balance trace as flow episodes: one avalanche is one episode of outflow
between two rest plateaus, however smoothly it starts and however long its tail trickles.

Per run:

1. **Despike and rate.** A running median of ``spike_window_samples`` removes the clumps'
   impacts; the outflow rate is the least-squares slope of the despiked reading over
   ``smooth_s`` (a Savitzky-Golay derivative), which averages out the pan's ringing and the
   vibration of the motor.
2. **Noise.** The reading's white-noise sd from its first differences (``detect.noise_sd``);
   the rate's noise is its sd where the trace is quiet (iterated within 4 sd).
3. **Episodes** by hysteresis: a flow episode starts where the rate rises above ``enter_sd``
   noise sd and lasts until the rate has stayed below ``leave_sd`` for ``rest_s``; its start is
   the last sample before the entry where the rate was still below ``leave_sd``.  A smooth
   start and a straggler tail are therefore parts of the episode, not events of their own.
4. **Two avalanches in one episode** (a layer set off again once the plane has drained): the
   episode is cut at a dip of the rate between two peaks when the dip falls to ``split_ratio``
   of the smaller peak and the second peak stands above ``enter_sd`` and ``tail_fraction`` of
   the first (the pan's ringing and the tail's noise stay below that); and where a second
   flow restarts in the first's tail, which no dip parts, at the rate's minimum once it has
   fallen to ``restart_tail_ratio`` of the first peak and risen again by ``restart_rise_sd``
   noise sd (a tail only decays).  Both are marked ``split``.
5. **Small avalanches** whose rate stays in the noise: steps of the rest level (the difference
   of the means over ``step_window_s`` after and before), above ``step_threshold_sd`` and
   ``min_step_g``, away from the episodes (and with half that window where the full one would
   overlap an episode); marked ``small``.  With ``settling_step_sd`` above 0 (off by default),
   also in an episode's settling, where neither window looks (``settling``).
6. **Masses.** Each rest plateau's reading, from ``settling_s`` after the previous episode to
   its next one (at most its last ``level_window_s``), is fitted with a line of its own (a
   nonlinear drift is locally straight); an avalanche's mass is the line after it, at its start,
   minus the line before it, at its end.  Its sd combines the read's own spread measured on
   the run's quiet trace (``null_read_sd``: the same two lines where no avalanche is, so white
   and 1/f noise and a curved drift count), scaled to each read's window lengths, the creep
   still under way on the plateau after (the tail not yet in) and, for two avalanches cut apart
   inside one episode, the flow across the cut (``cut_var``).  A plateau too short to fit
   (the next avalanche came before the flow had settled) is read at its middle and the events
   marked ``unsettled``.  An episode whose mass is below ``min_step_g`` or within
   ``min_mass_sd`` of its existence sd (the former plateau term, ``EXIST_WANDER_FACTOR``) is
   no avalanche (a bump that returned, a vibration burst): it is dropped; a part of a flow cut
   off from the avalanche just before or after it joins that one.
7. **Onset.** Where the reading leaves the line of the plateau before it by ``onset_sd`` of
   that plateau's scatter (looking back from the episode's peak), minus the balance's lag
   (``lag_s``: the firmware filter's and the pan's delay, declared by the lab, or estimated from
   the traces by ``lag``); its angle is the despiked tilt at that time.

Everything here is arrays in, a table out: no files.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pandas as pd

from ...errors import InputError, Problem
from .detector import (
    EVENT_COLUMNS,
    FLAGS,
    NEAR_NOISE_SD,
    RunDetection,
    _running_median,
    noise_sd,
    settings_problems,
)
from .settling import settling_steps

# A mass read from two plateau lines' end values (each 2 sigma / sqrt(n) for white noise)
# against the step of two windows' means (sigma sqrt(2 / n)): twice as wide.  Used only where
# a run has too little quiet trace to measure the read's own sd (``null_read_sd``).
WHITE_READ_PER_STEP = 2.0
# Whether an episode is an avalanche: its step net of the local slope must stand min_mass_sd
# above a plateau term of this many times the wander of a plateau's window mean
# (``null_step_sd``).  A detection threshold, set on the family's traces when it was also the
# masses' sd; the masses' sd itself is measured (``null_read_sd``).  With the measured sd in
# its place, a clump's impulse behind a firmware filter splits a small flow into a false event
# of its own (tests/test_episodes.py), and raising min_mass_sd instead missed 2-3 times as many.
EXIST_WANDER_FACTOR = 3.0
_MAY_BE_ZERO = {
    "min_step_g",
    "settling_s",
    "tail_fraction",
    "lag_s",
    "restart_rise_sd",
    "restart_tail_ratio",
    "settling_step_sd",
}
# A plateau with fewer samples than this is not read by a line of its own: a line and its
# residual sd (ddof 2) from fewer would be mostly noise.
MIN_PLATEAU_SAMPLES = 5


@dataclass(frozen=True)
class EpisodeSettings:
    """The episode detector's settings (the config's ``detection`` block with
    ``method: episodes``); its defaults live here."""

    spike_window_samples: int = 5
    smooth_s: float = 1.0
    enter_sd: float = 6.0
    leave_sd: float = 2.0
    rest_s: float = 1.0
    split_ratio: float = 0.7
    tail_fraction: float = 0.01
    restart_rise_sd: float = 6.0
    restart_tail_ratio: float = 0.3
    step_window_s: float = 3.0
    step_threshold_sd: float = 8.0
    settling_step_sd: float = 0.0
    min_step_g: float = 0.05
    min_mass_sd: float = 4.0
    settling_s: float = 3.0
    level_window_s: float = 10.0
    onset_sd: float = 3.0
    lag_s: float = 0.0

    @classmethod
    def problems(cls, options: dict | None, source: str) -> list[Problem]:
        """What is wrong with a mapping of settings (unknown keys, values out of range)."""
        return settings_problems(cls, options, source, _MAY_BE_ZERO, "episode setting")

    @classmethod
    def of(cls, options: dict | None, source: str = "detection settings") -> EpisodeSettings:
        problems = cls.problems(options, source)
        if problems:
            raise InputError(problems, title="invalid detector settings")
        return cls(**dict(options or {}))


def smoothed_rate(m: np.ndarray, dt: float, smooth_s: float) -> np.ndarray:
    """The least-squares slope of the reading over smooth_s, at every sample (g/s)."""
    from scipy.signal import savgol_filter

    width = max(5, round(smooth_s / dt) | 1)
    if len(m) <= width:
        return np.gradient(m, dt)
    return savgol_filter(m, width, 1, deriv=1, delta=dt, mode="interp")


def rate_noise_sd(rate: np.ndarray, floor: float) -> float:
    """The rate's sd where the trace is quiet: within 4 sd of the median, iterated."""
    centre = float(np.median(rate))
    sd = max(1.4826 * float(np.median(np.abs(rate - centre))), floor)
    for _ in range(5):
        quiet = rate[np.abs(rate - centre) <= 4 * sd]
        if len(quiet) < 10:
            break
        sd = max(float(np.std(quiet)), floor)
    return sd


def flow_episodes(rate: np.ndarray, enter: float, leave: float, rest: int) -> list[list[int]]:
    """[start, end) sample ranges of the flow episodes (hysteresis: above ``enter`` to begin, below
    ``leave`` for ``rest`` samples to end)."""
    n = len(rate)
    above = np.nonzero(rate > enter)[0]
    episodes: list[list[int]] = []
    i = 0
    for first in above:
        if first < i:
            continue
        below = np.nonzero(rate[:first] <= leave)[0]
        start = int(below[-1]) + 1 if len(below) else 0
        if episodes and start <= episodes[-1][1]:
            start = episodes[-1][0]
            episodes.pop()
        # the end: the first run of `rest` samples at or below `leave`
        quiet = np.concatenate([rate[first:] <= leave, [True] * rest])
        run = np.convolve(quiet.astype(int), np.ones(rest, int), mode="valid")
        stop = first + int(np.argmax(run >= rest))
        end = min(n, stop)
        episodes.append([start, max(end, first + 1)])
        i = end + rest
    return episodes


def _split(rate: np.ndarray, episode: list[int], s: EpisodeSettings, threshold: float, dt: float):
    """The avalanches of one episode: [start, end) ranges, cut at deep dips between fronts and
    where the rate rises again after it had fallen (a restart inside the tail)."""
    from scipy.signal import find_peaks

    lo, hi = episode
    rate_sd = threshold / s.enter_sd
    # a restart's own rise may be asked for with less prominence than an episode's entry
    low = min(threshold, s.restart_rise_sd * rate_sd) if s.restart_rise_sd > 0 else threshold
    peaks, _ = find_peaks(rate[lo:hi], height=threshold, prominence=low)
    peaks = [lo + int(p) for p in peaks]
    if len(peaks) < 2:
        return [episode]
    cuts, kept = [], [peaks[0]]
    for p in peaks[1:]:
        q = kept[-1]
        dip = q + int(np.argmin(rate[q : p + 1]))
        first = max(rate[k] for k in kept)
        front = rate[p] >= max(threshold, s.tail_fraction * first)
        deep = rate[dip] <= s.split_ratio * min(rate[q], rate[p])
        if front and (deep or _restarts(rate, dip, p, first, rate_sd, s)):
            cuts.append(dip)
            kept.append(p)
        elif rate[p] > rate[q]:
            kept[-1] = p
    bounds = [lo, *cuts, hi]
    return [[a, b] for a, b in zip(bounds[:-1], bounds[1:], strict=True)]


def _restarts(rate, dip: int, peak: int, first: float, rate_sd: float, s: EpisodeSettings) -> bool:
    """Whether the rate's rise from ``dip`` to ``peak`` is a second flow starting in the first's
    tail: a tail only decays, so once the rate has fallen to ``restart_tail_ratio`` of the first
    flow's peak, a rise again by ``restart_rise_sd`` rate-noise sd (the evidence an episode
    starts on) is a re-acceleration.  Higher up, on the flow's front and shoulder, an
    under-damped pan's ringing rises as much: there only a deep dip parts two avalanches."""
    if s.restart_rise_sd <= 0:
        return False
    rise = rate[peak] - rate[dip]
    return bool(rise >= s.restart_rise_sd * rate_sd and rate[dip] <= s.restart_tail_ratio * first)


def _small_steps(m, episodes, sigma: float, s: EpisodeSettings, per_s: float) -> list[list[int]]:
    """Steps of the rest level away from the episodes, as episodes of a window's length.

    The step statistic's two windows must both miss the episodes and their settling, so the
    ``step_window_s`` one is blind for a window's length on either side; there a window of
    half that length (its own threshold, from its own noise) looks again: small avalanches a few
    seconds after a flow are most of what a noisy balance missed (docs/detection.md)."""
    n = len(m)
    settle = round(s.settling_s * per_s)
    full = max(2, round(s.step_window_s * per_s))
    found: list[int] = []
    blind = np.zeros(n, bool)
    for width in (full, max(2, full // 2)):
        busy = np.zeros(n, bool)
        for lo, hi in episodes:
            busy[max(0, lo - width) : min(n, hi + settle + width)] = True
        peaks = _step_peaks(m, busy, blind, width, sigma, s)
        found += [p for p in peaks if all(abs(p - q) >= full for q in found)]
        blind = ~busy  # the next, shorter window looks only where this one could not
    steps = [[max(0, p - full // 2), min(n, p + full // 2)] for p in found]
    steps += [
        [max(end + MIN_PLATEAU_SAMPLES, p - full // 2), min(n, p + full // 2), "settling"]
        for p, end in settling_steps(m, episodes, sigma, s, per_s, MIN_PLATEAU_SAMPLES)
        if all(abs(p - q) >= full for q in found)
    ]
    return sorted(steps)


def _step_peaks(m, busy, seen, width: int, sigma: float, s: EpisodeSettings) -> list[int]:
    """Where the step statistic over ``width`` samples stands above its threshold, off the
    ``busy`` samples and those already ``seen`` by a longer window."""
    from scipy.signal import find_peaks

    from .detector import _step_statistic

    step = _step_statistic(m, width)
    # the step's noise as the trace shows it where nothing flows (1/f noise, a curved drift)
    threshold = max(s.step_threshold_sd * null_step_sd(m, busy, width, sigma), s.min_step_g)
    candidates = np.where(busy | seen | np.isnan(step), -np.inf, step)
    peaks, _ = find_peaks(candidates, height=threshold, distance=width)
    return [int(p) for p in peaks]


def _line(t: np.ndarray, y: np.ndarray):
    """(mean, slope, t mean, residual sd, n, sum of squared t deviations) of a least-squares
    line."""
    tm = float(t.mean())
    tc = t - tm
    den = float(tc @ tc)
    slope = float(tc @ (y - y.mean()) / den) if den > 0 else 0.0
    resid = y - y.mean() - slope * tc
    sd = float(np.std(resid, ddof=2)) if len(y) > 3 else 0.0
    return float(y.mean()), slope, tm, sd, len(y), den


def _at(line, t: float, sigma: float) -> tuple[float, float]:
    """A line's value at t and its prediction sd (its scatter, at least the white noise)."""
    level, slope, tm, sd, n, den = line
    sd = max(sd, sigma)
    var = sd**2 / n + (sd**2 / den * (t - tm) ** 2 if den > 0 else 0.0)
    return level + slope * (t - tm), math.sqrt(var)


def null_step_sd(m: np.ndarray, busy: np.ndarray, width: int, sigma: float) -> float:
    """The sd of the difference of the means over ``width`` samples after and before, where
    nothing flows: what a plateau's level wanders by (white, 1/f noise and drift together)."""
    from .detector import _step_statistic

    width = max(2, min(width, len(m) // 4))
    step = _step_statistic(m, width)
    quiet = step[~busy & np.isfinite(step)]
    white = sigma * math.sqrt(2.0 / width)
    if len(quiet) < 10:
        return white
    return max(1.4826 * float(np.median(np.abs(quiet - np.median(quiet)))), white)


def _window_fits(t: np.ndarray, m: np.ndarray, n: int):
    """The least-squares line of m over samples [a, a + n) for every start a that fits:
    (mean, slope, mean time) arrays, from running sums."""
    t = t - t[0]  # running sums of t * t lose less to rounding from 0
    c = [np.concatenate([[0.0], np.cumsum(x)]) for x in (t, m, t * t, t * m)]
    st, sm, stt, stm = (x[n:] - x[:-n] for x in c)
    den = stt - st * st / n
    ok = den > 0
    slope = np.where(ok, (stm - st * sm / n) / np.where(ok, den, 1.0), 0.0)
    return sm / n, slope, st / n


def null_read_sd(t, m, busy, n: int, gap: int, sigma: float) -> float | None:
    """The sd of a mass read where no avalanche is, measured on the trace: the plateau before a
    point read by its line over the ``n`` samples before it, at the point; the plateau after
    read by its line over ``n`` samples from ``gap`` samples on, at that window's end, as
    ``_masses`` reads an avalanche's.  Their difference over the trace's quiet stretches is what
    the plateaus' noise (white, 1/f, a curved drift, the creep of stragglers) makes of a mass:
    its robust sd, at least the white noise's part (2 sqrt(2 / n) sigma).  None when fewer than
    ``n`` positions are quiet over the whole span."""
    t = np.asarray(t, float)
    size, span = len(t), 2 * n + gap
    if size < span + 1:
        return None
    mean, slope, tm = _window_fits(t, np.asarray(m, float), n)
    rel = t - t[0]
    a = np.arange(0, size - span + 1)
    b = a + n + gap
    before = mean[a] + slope[a] * (rel[a + n] - tm[a])
    after = mean[b] + slope[b] * (rel[b + n - 1] - tm[b])
    busy_count = np.concatenate([[0], np.cumsum(np.asarray(busy, int))])
    quiet = busy_count[a + span] - busy_count[a] == 0
    if quiet.sum() < n:
        return None
    x = (after - before)[quiet]
    spread = 1.4826 * float(np.median(np.abs(x - np.median(x))))
    return max(spread, 2.0 * sigma * math.sqrt(2.0 / n))


def _baselines(t, m, rate, events, s: EpisodeSettings, per_s: float, sigma: float, settling=()):
    """Per event, the line of the reading just before it and whether that was a settled
    plateau: its last ``level_window_s``, from ``settling_s`` after the previous event's end;
    else (the event came before the previous flow had settled, as the second of a split
    episode) a line through the reading from the event's start up to where its rate has risen
    a fifth of the way to its peak."""
    n = len(t)
    settle = round(s.settling_s * per_s)
    level_n = max(3, round(s.level_window_s * per_s))
    out = []
    for k, (lo, hi) in enumerate(events):
        begin = 0 if k == 0 else min(n, events[k - 1][1] + settle)
        if lo - begin >= MIN_PLATEAU_SAMPLES:
            a = max(begin, lo - level_n)
            out.append((_line(t[a:lo], m[a:lo]), True))
            continue
        if k in settling and lo - events[k - 1][1] >= MIN_PLATEAU_SAMPLES:
            # a step in the settling: the reading from the flow's end up to it, as found
            a = events[k - 1][1]
            out.append((_line(t[a:lo], m[a:lo]), False))
            continue
        peak = lo + int(np.argmax(rate[lo:hi])) if hi > lo else lo
        rising = np.nonzero(rate[lo : peak + 1] > rate[lo] + 0.2 * (rate[peak] - rate[lo]))[0]
        b = max(lo + 4, lo + int(rising[0]) if len(rising) else peak)
        a = max(0, lo - 2)
        out.append((_line(t[a:b], m[a:b]), False))
    return out


def _onset(t, m, lo: int, peak: int, line, sigma: float, s: EpisodeSettings) -> float:
    """Where the reading leaves the line before it by onset_sd of that line's scatter, looking
    back from the event's peak (before the balance's lag is taken off)."""
    scatter = max(line[3], sigma)
    idx = np.arange(max(0, lo - 2), peak + 1)
    if len(idx) < 2:
        return float(t[lo])
    excess = m[idx] - (line[0] + line[1] * (t[idx] - line[2])) - s.onset_sd * scatter
    inside = np.nonzero(excess <= 0)[0]
    if not len(inside):
        return float(t[idx[0]])
    j = int(inside[-1])
    if j + 1 >= len(idx):
        return float(t[idx[j]])
    # between the last sample within and the first beyond: linear in the excess
    frac = float(np.clip(-excess[j] / (excess[j + 1] - excess[j]), 0, 1))
    return float(t[idx[j]] + frac * (t[idx[j + 1]] - t[idx[j]]))


def _masses(t, m, rate, events, onsets, baselines, sigma, level_sd, s, per_s, exist_sd=None):
    """Each event's mass, its sd, whether a level beside it was unsettled, and the mass and sd
    that decide whether it is an avalanche at all (net of the local slope, below).

    The level before event k is its baseline at its onset.  The level after it is the line of
    the plateau after it over its first ``level_window_s`` from ``settling_s`` past the
    episode's end, at that window's end (so that the tail is in); when that plateau is too
    short, the next event's level at its onset.  A mass is the difference.

    No drift is taken off between the two reads: the slopes of the plateaus around an event
    are mostly the stragglers still coming in, not the balance's drift, and taking them off
    lost 0.1 g per event and half the coverage with a long tail (docs/detection.md, "Why the
    masses under-covered"); the drift over one event (well under 0.01 g at the bench's 0.02
    g/min) is within ``level_sd``, which is measured over a window's length on the trace.
    Whether an event is an avalanche is still decided net of that slope: a step inside a big
    avalanche's tail is the tail's creep continued, and without the slope it would be kept as
    a false event of its own."""
    n = len(t)
    settle = round(s.settling_s * per_s)
    level_n = max(3, round(s.level_window_s * per_s))
    before = [_at(line, onset, sigma) for (line, _), onset in zip(baselines, onsets, strict=True)]
    slopes = np.array([line[1] if ok else np.nan for line, ok in baselines] + [np.nan])
    out = []
    for k, (a, b) in enumerate(read_windows(n, events, settle, level_n)):
        creep_slope = None
        if b - a >= MIN_PLATEAU_SAMPLES:
            line = _line(t[a:b], m[a:b])
            after, after_sd, settled_after = *_at(line, t[b - 1], sigma), True
            after_t = float(t[b - 1])
            after_sd = 0.0  # a settled level's wander is in level_sd
            creep_slope = line[1]
        elif k + 1 < len(events):
            (after, after_sd), after_t = before[k + 1], onsets[k + 1]
            settled_after = baselines[k + 1][1]
            after_sd = after_sd if not settled_after else 0.0
        else:
            after, after_sd, after_t, settled_after = float(np.median(m[-3:])), sigma, t[-1], False
        own_sd = before[k][1] if not baselines[k][1] else 0.0
        mass = after - before[k][0]
        # stragglers still coming in on the plateau after: its creep over half a window's
        # length is the tail not counted
        creep = max(0.0, creep_slope) * s.level_window_s / 2 if creep_slope else 0.0
        # level_sd is a read of two full windows; a plateau cut short (the next avalanche came
        # early) is read from fewer samples: each half's variance grows as 1 / its samples
        n_before = baselines[k][0][4] if baselines[k][1] else level_n  # _line's sample count
        n_after = b - a if b - a >= MIN_PLATEAU_SAMPLES else level_n
        read_sd = level_sd * math.sqrt((level_n / n_before + level_n / n_after) / 2)
        sd = math.sqrt(
            read_sd**2 + own_sd**2 + after_sd**2 + creep**2 + cut_var(rate, events, k, s, per_s)
        )
        # whether it is an avalanche at all: its step beyond the creep of the plateaus around
        # continued over it (a step within a big avalanche's tail is that tail, not an event)
        slope, slope_sd = local_slope(slopes, k)
        span = after_t - onsets[k]
        net_creep = max(0.0, creep_slope - slope) * s.level_window_s / 2 if creep_slope else 0.0
        # the existence test's own plateau term (``EXIST_WANDER_FACTOR``), not the mass's sd
        plateau = exist_sd if exist_sd is not None else read_sd
        net_sd = math.sqrt(
            plateau**2 + own_sd**2 + after_sd**2 + (slope_sd * span) ** 2 + net_creep**2
        )
        out.append((mass, sd, not (baselines[k][1] and settled_after), mass - slope * span, net_sd))
    return out


def cut_var(rate: np.ndarray, events, k: int, s: EpisodeSettings, per_s: float) -> float:
    """The variance a cut between two avalanches of one episode adds to event k's mass: the
    cut is placed to within the rate's smoothing window (uniform over it: sd smooth_s /
    sqrt(12)), and what flows across it meanwhile, at the rate there, goes to either side."""
    lo, hi = events[k]
    var = 0.0
    if k > 0 and events[k - 1][1] >= lo:
        var += (max(0.0, float(rate[lo])) * s.smooth_s / math.sqrt(12.0)) ** 2
    if k + 1 < len(events) and events[k + 1][0] <= hi and hi < len(rate):
        var += (max(0.0, float(rate[hi])) * s.smooth_s / math.sqrt(12.0)) ** 2
    return var


def read_windows(n: int, events, settle: int, level_n: int) -> list[tuple[int, int]]:
    """The samples [a, b) where the level after each event is read: from ``settle`` samples
    past the episode's end, over ``level_n`` samples, cut at the next event's start (a read
    shorter than 5 samples is too short, and the next event's baseline is used instead)."""
    out = []
    for k, (_, hi) in enumerate(events):
        a = min(n, hi + settle)
        b = min(n, a + level_n)
        if k + 1 < len(events):
            b = min(b, events[k + 1][0])
        out.append((a, b))
    return out


def local_slope(slopes: np.ndarray, k: int) -> tuple[float, float]:
    """The median slope (g/s) of the settled plateaus around event k and its sd."""
    near = slopes[max(0, k - 1) : k + 2]
    near = near[np.isfinite(near)]
    slope = float(np.median(near)) if len(near) else 0.0
    return slope, float(np.std(near) / math.sqrt(len(near))) if len(near) > 1 else 0.0


def detect_run_episodes(
    time_s: np.ndarray,
    angle_deg: np.ndarray,
    mass_g: np.ndarray,
    settings: EpisodeSettings | None = None,
    resolution_g: float | None = None,
) -> RunDetection:
    """The avalanches of one run's trace as flow episodes (time increasing, near-equal steps)."""
    s = settings or EpisodeSettings()
    t = np.asarray(time_s, float)
    m_raw = np.asarray(mass_g, float)
    dt = float(np.median(np.diff(t))) if len(t) > 1 else 1.0
    per_s = 1.0 / dt
    quantum = float(resolution_g) if resolution_g else 1e-6
    sigma = max(noise_sd(m_raw, quantum), quantum / math.sqrt(12.0))
    m = _running_median(m_raw, s.spike_window_samples)
    angle = _running_median(np.asarray(angle_deg, float), s.spike_window_samples)
    rate = smoothed_rate(m, dt, s.smooth_s)
    rate_sd = rate_noise_sd(rate, quantum / max(s.smooth_s, dt) / math.sqrt(6.0))
    enter = s.enter_sd * rate_sd
    episodes = flow_episodes(rate, enter, s.leave_sd * rate_sd, max(1, round(s.rest_s * per_s)))
    events, flags = [], []
    for episode in episodes:
        parts = _split(rate, episode, s, enter, dt)
        events += parts
        flags += [{"split"} if len(parts) > 1 else set() for _ in parts]
    for step in _small_steps(m, episodes, sigma, s, per_s):
        events.append(step[:2])
        # "settling" (not written): found in a flow's settling, read from that flow's end
        flags.append({"small", *step[2:]})
    order = np.argsort([e[0] for e in events], kind="stable")
    events = [events[i] for i in order]
    flags = [flags[i] for i in order]
    busy = np.zeros(len(t), bool)
    for lo, hi in episodes:
        busy[max(0, lo - round(s.step_window_s * per_s)) : hi + round(s.settling_s * per_s)] = True
    level_n = max(3, round(s.level_window_s * per_s))
    # the read spans the avalanche: its settling and, typically, an episode's length
    lengths = [hi - lo for lo, hi in episodes]
    gap = round(s.settling_s * per_s) + (int(np.median(lengths)) if lengths else 0)
    level_sd = null_read_sd(t, m, busy, level_n, gap, sigma)
    if level_sd is None:
        # too little quiet trace for the read itself: for white noise a line's end value
        # wanders twice as much as the step of two windows' means
        level_sd = WHITE_READ_PER_STEP * null_step_sd(m, busy, level_n, sigma)
    exist_sd = EXIST_WANDER_FACTOR * null_step_sd(m, busy, level_n, sigma)
    while True:
        peaks = [lo + int(np.argmax(rate[lo:hi])) if hi > lo else lo for lo, hi in events]
        settling = {k for k, f in enumerate(flags) if "settling" in f}
        baselines = _baselines(t, m, rate, events, s, per_s, sigma, settling)
        onsets = [
            _onset(t, m, lo, peak, line, sigma, s)
            for (lo, _), peak, (line, _) in zip(events, peaks, baselines, strict=True)
        ]
        masses = _masses(t, m, rate, events, onsets, baselines, sigma, level_sd, s, per_s, exist_sd)
        # a step found in a settling has passed a test against its own statistic's noise on
        # the trace (its read there, from a short line, is far noisier than the step test)
        weak = [
            k
            for k, (_, sd, _, net, net_sd) in enumerate(masses)
            if net < max(s.min_step_g, (2.0 * sd) if k in settling else s.min_mass_sd * net_sd)
        ]
        if not weak:
            break
        k = min(weak, key=lambda i: masses[i][3])
        # a part of a flow cut off (it touches the avalanche before or after it): its mass is
        # that flow's, which now reaches over it; anything apart (a bump, a vibration) just goes
        touch = round(s.rest_s * per_s)
        if k > 0 and events[k][0] <= events[k - 1][1] + touch:
            events[k - 1][1] = max(events[k - 1][1], events[k][1])
        elif k + 1 < len(events) and events[k + 1][0] <= events[k][1] + touch:
            events[k + 1][0] = min(events[k + 1][0], events[k][0])
        del events[k], flags[k]
    return _table(t, angle, rate, events, peaks, flags, onsets, masses, baselines, s, sigma, per_s)


def _table(t, angle, rate, events, peaks, flags, onsets, masses, baselines, s, sigma, per_s):
    rows = []
    for k, ((_lo, hi), own, onset, (mass, sd, unsettled, *_)) in enumerate(
        zip(events, flags, onsets, masses, strict=True)
    ):
        onset = onset - s.lag_s
        if unsettled:
            own = own | {"unsettled"}
        if mass < NEAR_NOISE_SD * sd:
            own = own | {"near_noise"}
        next_lo = events[k + 1][0] if k + 1 < len(events) else len(t)
        rows.append(
            (
                k + 1,
                onset,
                float(np.interp(onset, t, angle)),
                mass,
                sd,
                float(rate[peaks[k]]),
                max(0, next_lo - hi) / per_s,
                ";".join(f for f in FLAGS if f in own),
            )
        )
    table = pd.DataFrame(rows, columns=list(EVENT_COLUMNS))
    table["onset_angle_deg"] = np.maximum.accumulate(table["onset_angle_deg"].to_numpy(float))
    slopes = [line[1] for line, ok in baselines if ok]
    slope = float(np.median(slopes)) if slopes else 0.0
    return RunDetection(
        events=table, noise_sd_g=sigma, drift_g_per_min=slope * 60.0, sampling_hz=per_s
    )
