"""Avalanches from a balance trace: onsets, onset angles and settled mass increments.

One run's trace is the balance reading (cumulative mass) and the tilt angle against time.  An
avalanche is a jump of the outflow rate followed by its decay; between avalanches the reading
sits on a plateau, up to noise, a slow drift and straggling grains.  The detector, per run:

1. **Despike.** A running median of ``spike_window_samples`` samples removes the single-sample
   impacts of clumps (a median keeps ramps and steps where they are).
2. **Noise.** The balance's white-noise sd from the first differences of the raw reading,
   those within 4 robust sd of their median (within 4 digits of the balance when most are 0),
   so that steps and spikes do not count; the rate's noise is its sd where the trace is quiet.
3. **Avalanches seen in the rate.** The outflow rate is the centred difference of the despiked
   reading over ``rate_window_s``.  Every peak of the rate above ``rate_threshold_sd`` times its
   noise, and as prominent, is an avalanche.  **Two avalanches in quick succession** are split
   where the rate falls between its two peaks to at most ``split_ratio`` of the smaller peak
   (the first flow has nearly drained before the second starts); a second peak that does not
   fall so deep is merged into the first and the event is marked ``merged``.
4. **Small avalanches**, whose rate stays within the noise, are steps of the plateau level: the
   difference of the means over ``step_window_s`` after and before each sample, above
   ``step_threshold_sd`` times its own noise and above ``min_step_g``, away from the flows found
   in 3 (an avalanche's settling and stragglers are not a new avalanche).  Marked ``small``.
   A rate peak the rate climbs to more slowly than ``rise_window_s`` is no avalanche: an
   avalanche's front reaches the plane's edge at once, while the pan settling back after a
   large outflow, with stragglers on it, makes slow crests; and after a large outflow a new
   peak must also stand above ``tail_fraction`` of its peak rate, fading over ``settling_s``
   (a large avalanche's stragglers trickle at a rate a small restart cannot be told from).
5. **Onset.** The start of the mass step, not its end: a continuous two-segment line (the level
   or the previous flow's tail, then the rise) fitted to the despiked reading up to half a rate
   window past the rate peak (from the dip, for the second of two in quick succession; up to
   its middle, for a small step); the onset is its break.  The onset angle is the despiked
   tilt at that time.
6. **Masses.** The settled level before each onset is the mean of the raw reading over the last
   ``level_window_s`` of its plateau, the plateau beginning ``settling_s`` after the previous
   flow has ended; the last level is the trace's end.  A common linear drift is fitted within
   the plateaus and removed.  An avalanche's mass is the difference of the levels after and
   before it, so stragglers count to the avalanche they came from; its sd combines both levels'
   noise and the drift's uncertainty.  A plateau shorter than ``min_plateau_s`` (two avalanches
   in quick succession) is not settled: its level is the reading at the next onset, its sd
   widened by the outflow still under way, and both events are marked ``unsettled``.

Everything here is arrays in, a table out: no files.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np
import pandas as pd

from ...contracts import DETECTIONS, RAW_EVENTS, TRACE_RUNS
from ...errors import InputError, Problem

# One run's detected events: the detections' columns but the run.
EVENT_COLUMNS = DETECTIONS.columns[1:]
# Flags of an event whose detection is less sure, in the order they are listed.
FLAGS = ("small", "split", "merged", "short", "unsettled", "near_noise")
# A step within this many of its sd is near the balance's noise floor.
NEAR_NOISE_SD = 5.0
_MAD_TO_SD = 1.4826
# Settings that may be 0 (every other one must be > 0).
_MAY_BE_ZERO = {"min_step_g", "settling_s", "tail_fraction"}


@dataclass(frozen=True)
class DetectorSettings:
    """The detector's settings: the config's ``detection`` block; its defaults live here."""

    spike_window_samples: int = 5
    rate_window_s: float = 0.6
    rate_threshold_sd: float = 5.0
    split_ratio: float = 0.7
    step_window_s: float = 3.0
    step_threshold_sd: float = 8.0
    min_step_g: float = 0.05
    settling_s: float = 5.0
    level_window_s: float = 10.0
    min_plateau_s: float = 1.0
    onset_window_s: float = 2.0
    rise_window_s: float = 1.5
    tail_fraction: float = 0.005

    @classmethod
    def of(cls, options: dict | None, source: str = "detection settings") -> DetectorSettings:
        """The settings of a mapping, the others at their defaults; one InputError naming every
        unknown key and value out of range."""
        problems = cls.problems(options, source)
        if problems:
            raise InputError(problems, title="invalid detector settings")
        return cls(**dict(options or {}))

    @classmethod
    def problems(cls, options: dict | None, source: str) -> list[Problem]:
        """What is wrong with a mapping of settings (unknown keys, values out of range), as the
        config schema checks the workflow's ``detection`` block."""
        return settings_problems(cls, options, source, _MAY_BE_ZERO, "detector setting")


def settings_problems(cls, options: dict | None, source: str, may_be_zero, what: str) -> list:
    """The problems of a mapping of a detector's settings (a dataclass ``cls``): unknown keys,
    values that are no number in range (``may_be_zero``: the keys that may be 0)."""
    known = {f.name: f.default for f in fields(cls)}
    out = []
    for key, value in (options or {}).items():
        if key not in known:
            out.append(Problem(source, f"unknown {what} '{key}'", "known: " + ", ".join(known)))
            continue
        number = isinstance(value, (int, float)) and not isinstance(value, bool)
        ok = number and math.isfinite(value) and value >= (0 if key in may_be_zero else 1e-12)
        if key == "spike_window_samples":
            ok = ok and float(value).is_integer() and value >= 1
        if key in ("split_ratio", "tail_fraction", "restart_tail_ratio"):
            ok = ok and value <= 1
        if not ok:
            out.append(
                Problem(
                    source,
                    f"{what} '{key}' = {value!r} is out of range",
                    f"a number like its default, {known[key]}",
                    key=key,
                )
            )
    return out


@dataclass(frozen=True)
class RunDetection:
    """One run's events (``EVENT_COLUMNS``) and what the detector measured of its trace."""

    events: pd.DataFrame
    noise_sd_g: float
    drift_g_per_min: float
    sampling_hz: float


def _running_median(x: np.ndarray, width: int) -> np.ndarray:
    from scipy.ndimage import median_filter

    width = max(1, int(width) | 1)  # odd
    return median_filter(x, size=width, mode="nearest") if width > 1 else x.copy()


def noise_sd(mass_g: np.ndarray, resolution_g: float = 0.0) -> float:
    """The white-noise sd of a reading, from its first differences (robust to steps)."""
    d = np.diff(mass_g)
    if len(d) < 2:
        return 0.0
    centre = np.median(d)
    robust = _MAD_TO_SD * np.median(np.abs(d - centre))
    # The median of a quantised reading's differences is itself quantised; the sd of the
    # differences within 4 robust sd (steps and spikes left out) is not.  A reading that mostly
    # repeats its last digit has no robust spread: its differences within 4 digits count.
    spread = robust if robust > 0 else resolution_g
    quiet = d[np.abs(d - centre) <= 4 * spread] if spread > 0 else d
    return float(np.std(quiet) / math.sqrt(2.0)) if len(quiet) > 1 else float(robust)


def _centred_rate(m: np.ndarray, half: int, dt: float) -> np.ndarray:
    padded = np.concatenate([np.full(half, m[0]), m, np.full(half, m[-1])])
    return (padded[2 * half :] - padded[: -2 * half]) / (2 * half * dt)


def _step_statistic(m: np.ndarray, width: int) -> np.ndarray:
    """mean(m[i:i+w]) - mean(m[i-w:i]) at every i (NaN where a window leaves the trace)."""
    c = np.concatenate([[0.0], np.cumsum(m)])
    n = len(m)
    out = np.full(n, np.nan)
    i = np.arange(width, n - width + 1)
    out[i] = (c[i + width] - c[i]) / width - (c[i] - c[i - width]) / width
    return out


def _hinge(t: np.ndarray, m: np.ndarray) -> tuple[float, float, float]:
    """The continuous two-segment line best fitting (t, m): its break (the onset time), its
    value there and the slope before it."""
    n = len(t)
    if n < 4:
        return float(t[0]), float(m[0]), 0.0
    candidates = t[1:-1]
    # Columns 1, min(t - b, 0), max(t - b, 0) for every break b: batched normal equations.
    d = t[None, :] - candidates[:, None]
    x = np.stack([np.ones_like(d), np.minimum(d, 0.0), np.maximum(d, 0.0)], axis=2)
    xtx = np.einsum("cni,cnj->cij", x, x) + 1e-12 * np.eye(3)
    xty = np.einsum("cni,n->ci", x, m)
    beta = np.linalg.solve(xtx, xty[..., None])[..., 0]
    sse = ((np.einsum("cni,ci->cn", x, beta) - m[None, :]) ** 2).sum(axis=1)
    k = int(np.argmin(sse))
    onset = float(candidates[k])
    if 0 < k < len(candidates) - 1:
        # A parabola through the three sums of squares around the best break: between samples.
        s0, s1, s2 = sse[k - 1 : k + 2]
        denom = s0 - 2 * s1 + s2
        if denom > 0:
            onset += float(np.clip(0.5 * (s0 - s2) / denom, -0.5, 0.5)) * (t[1] - t[0])
    level, before, _ = beta[k]
    return onset, float(level + before * (onset - candidates[k])), float(before)


def _rise(rate: np.ndarray, peak: int, since: int) -> int:
    """Samples the rate took to climb to a peak: from the last sample (after ``since``) still
    below a fifth of the way up from the lowest rate before it."""
    before = rate[since : peak + 1]
    low = float(before.min())
    under = np.nonzero(before < low + 0.2 * (rate[peak] - low))[0]
    return len(before) - 1 - int(under[-1]) if len(under) else len(before) - 1


def _rate_events(
    rate: np.ndarray,
    threshold: float,
    split_ratio: float,
    rise_samples: int,
    tail: tuple[float, float],
    same_front: int,
):
    """The avalanches seen in the rate: per avalanche its peak index, whether a second peak was
    merged into it, the index where its flow ends and the dip index before it (None for the
    first of a flow).  A peak the rate climbs to in more than ``rise_samples`` is no avalanche
    front (an avalanche's outflow jumps up: its front reaches the plane's edge at once).
    ``tail``: (fraction, samples): a peak below that fraction of the previous peak, fading
    with that time constant, is part of the previous outflow's tail; a peak within
    ``same_front`` samples of the previous one is the same front."""
    from scipy.signal import find_peaks

    peaks, _ = find_peaks(rate, height=threshold, prominence=threshold)
    kept: list[dict] = []
    for p in peaks:
        p = int(p)
        if _rise(rate, p, kept[-1]["peak"] if kept else 0) > rise_samples:
            continue  # a slow crest (the pan settling back, stragglers): no avalanche front
        if kept:
            # Below the tail a large outflow trails (its stragglers, the pan settling): a
            # fraction of the previous peak, fading over the settling time.
            q = kept[-1]["peak"]
            if rate[p] < threshold + tail[0] * rate[q] * math.exp(-(p - q) / tail[1]):
                continue
        if kept and p - kept[-1]["peak"] <= same_front:
            # two crests of one front (noise on the rate's flat top): keep the higher
            if rate[p] > rate[kept[-1]["peak"]]:
                kept[-1]["peak"] = p
            continue
        if kept:
            q = kept[-1]["peak"]
            dip = q + int(np.argmin(rate[q : p + 1]))
            if rate[dip] >= threshold / 2:  # the first flow was still under way
                if rate[dip] <= split_ratio * min(rate[q], rate[p]):
                    kept.append({"peak": p, "merged": False, "dip": dip})
                else:
                    if rate[p] > rate[q]:  # a merged pair: the higher peak's flow
                        kept[-1]["peak"] = p
                    kept[-1]["merged"] = True
                continue
        kept.append({"peak": p, "merged": False, "dip": None})
    for i, e in enumerate(kept):
        stop = kept[i + 1]["peak"] if i + 1 < len(kept) else len(rate)
        below = np.nonzero(rate[e["peak"] : stop] < threshold / 2)[0]
        e["end"] = e["peak"] + int(below[0]) if len(below) else stop - 1
    return kept


def detect_run(
    time_s: np.ndarray,
    angle_deg: np.ndarray,
    mass_g: np.ndarray,
    settings: DetectorSettings | None = None,
    resolution_g: float | None = None,
) -> RunDetection:
    """The avalanches of one run's trace (time increasing, equal steps up to jitter);
    ``resolution_g``: the balance's last digit (None: the smallest change of the reading)."""
    s = settings or DetectorSettings()
    t = np.asarray(time_s, float)
    m_raw = np.asarray(mass_g, float)
    dt = float(np.median(np.diff(t))) if len(t) > 1 else 1.0
    per_s = 1.0 / dt
    m = _running_median(m_raw, s.spike_window_samples)
    angle = _running_median(np.asarray(angle_deg, float), s.spike_window_samples)
    sigma, half, rate, threshold = _noise_and_rate(m_raw, m, s, dt, resolution_g)
    window = round(s.rise_window_s * per_s)
    tail = (s.tail_fraction, max(1.0, s.settling_s * per_s))
    kept = _rate_events(
        rate, threshold, s.split_ratio, max(2 * half + 2, window), tail, same_front=2 * half
    )
    events = _rate_onsets(t, m, rate, kept, half, max(4, round(s.onset_window_s * per_s)))
    events += _small_steps(t, m, rate, events, sigma, s, per_s)
    events.sort(key=lambda e: e["onset"])
    # A step below min_step_g once the levels are known is no avalanche: drop the smallest and
    # measure the levels again (its plateaus join), until none is left.
    while True:
        trial = [{**e, "flags": set(e["flags"])} for e in events]
        result = _masses(t, m_raw, angle, trial, sigma, s, per_s, half)
        masses = result.events["mass_g"].to_numpy(float)
        if not len(masses) or masses.min() >= s.min_step_g:
            return result
        del events[int(np.argmin(masses))]


def _noise_and_rate(m_raw, m, s: DetectorSettings, dt: float, resolution_g):
    """(the reading's noise sd, the rate's half window in samples, the rate, its threshold)."""
    # A noiseless reading still has its last digit: its rounding error is the noise floor.
    if resolution_g:
        quantum = float(resolution_g)
    else:
        steps = np.abs(np.diff(m_raw))
        quantum = float(steps[steps > 0].min()) if (steps > 0).any() else 1e-6
    sigma = max(noise_sd(m_raw, quantum), quantum / math.sqrt(12.0))
    per_s = 1.0 / dt
    half = max(1, round(s.rate_window_s / 2 * per_s))
    rate = _centred_rate(m, half, dt)
    # The rate's noise: its sd where the trace is quiet (within 4 sd of the raw reading's rate
    # noise; flows are a small part of a trace). Not its median absolute deviation: a running
    # median holds the reading still for several samples, so most of its differences are 0.
    raw_rate_sd = sigma * math.sqrt(2.0) / (2 * half * dt)
    quiet = rate[np.abs(rate) <= 4 * raw_rate_sd]
    rate_sd = max(
        float(np.std(quiet)) if len(quiet) > 1 else raw_rate_sd,
        quantum / (2 * half * dt) / math.sqrt(6.0),
    )
    return sigma, half, rate, s.rate_threshold_sd * rate_sd


def _rate_onsets(t, m, rate, kept: list[dict], half: int, onset_window: int) -> list[dict]:
    """The avalanches seen in the rate with their onsets: the break of the reading before the
    rate peak, from the previous flow's dip when two follow each other."""
    n = len(t)
    events: list[dict] = []
    for e in kept:
        p = e["peak"]
        lo = max(0, p - onset_window) if e["dip"] is None else max(0, e["dip"])
        # The rate is centred: a fast jump's rise may lie up to half a window after its peak.
        hi = min(p + half + 1, n)
        onset, level, tail_rate = _hinge(t[lo:hi], m[lo:hi])
        flags = {"merged"} if e["merged"] else set()
        if e["dip"] is not None:
            flags.add("split")
            events[-1]["flags"].add("split")
        events.append(
            {
                "onset": onset,
                "peak": float(rate[p]),
                "end": e["end"],
                "flags": flags,
                "level": level,
                "tail_rate": max(tail_rate, 0.0),
                "since_previous": onset - events[-1]["onset"] if events else math.inf,
            }
        )
    return events


def _small_steps(t, m, rate, events, sigma: float, s: DetectorSettings, per_s: float):
    """The small avalanches: plateau steps away from the flows already found."""
    from scipy.signal import find_peaks

    n = len(t)
    width = max(2, round(s.step_window_s * per_s))
    step = _step_statistic(m, width)
    step_threshold = max(s.step_threshold_sd * sigma * math.sqrt(2.0 / width), s.min_step_g)
    busy = np.zeros(n, bool)
    settle = round(s.settling_s * per_s)
    for e in events:
        start = max(0, int(np.searchsorted(t, e["onset"])) - width)
        busy[start : min(n, e["end"] + settle + width)] = True
    candidates = np.where(busy | np.isnan(step), -np.inf, step)
    peaks, _ = find_peaks(candidates, height=step_threshold, distance=width)
    found = []
    for p in peaks:
        # up to the step's middle (the statistic's peak): the break is then its start
        lo, hi = max(0, p - width), min(n, p + 1)
        onset, level, _ = _hinge(t[lo:hi], m[lo:hi])
        found.append(
            {
                "onset": onset,
                "peak": float(rate[p]),
                "end": min(n - 1, p + width // 2),
                "flags": {"small"},
                "level": level,
                "tail_rate": 0.0,
                "since_previous": math.inf,
            }
        )
    return found


def _masses(t, m_raw, angle, events, sigma, s: DetectorSettings, per_s, half) -> RunDetection:
    """Settled levels between the onsets, the drift, and each event's mass and sd."""
    starts, stops, windows = _plateaus(t, events, s, per_s, half)
    slope, slope_sd = _drift(t, m_raw, windows, sigma)
    levels, level_sd, level_t = _levels(t, m_raw, events, windows, slope, sigma, half)
    rows = []
    for k, e in enumerate(events):
        mass = levels[k + 1] - levels[k]
        sd = math.sqrt(
            level_sd[k] ** 2
            + level_sd[k + 1] ** 2
            + (slope_sd * (level_t[k + 1] - level_t[k])) ** 2
        )
        if mass < NEAR_NOISE_SD * sd:
            e["flags"].add("near_noise")
        plateau = max(0, stops[k + 1] - starts[k + 1]) / per_s
        rows.append(
            (
                k + 1,
                e["onset"],
                float(np.interp(e["onset"], t, angle)),
                mass,
                sd,
                e["peak"],
                plateau,
                ";".join(f for f in FLAGS if f in e["flags"]),
            )
        )
    table = pd.DataFrame(rows, columns=list(EVENT_COLUMNS))
    # The tilt never goes back: an onset angle below the previous one is the inclinometer's
    # noise, so the angles are made non-decreasing.
    table["onset_angle_deg"] = np.maximum.accumulate(table["onset_angle_deg"].to_numpy(float))
    return RunDetection(
        events=table,
        noise_sd_g=sigma,
        drift_g_per_min=slope * 60.0,
        sampling_hz=per_s,
    )


def _plateaus(t, events, s: DetectorSettings, per_s: float, half: int):
    """Plateau k lies before event k (k = 0..K-1) and after the last event (k = K): its first
    settled and its last sample, and the window its level is read over, (lo, hi, settled)."""
    n = len(t)
    guard = half + 1
    settle = round(s.settling_s * per_s)
    level_n = max(2, round(s.level_window_s * per_s))
    onsets_idx = [int(np.searchsorted(t, e["onset"])) for e in events]
    starts, stops = [], []
    for k in range(len(events) + 1):
        starts.append(0 if k == 0 else events[k - 1]["end"] + settle)
        stops.append(onsets_idx[k] - guard if k < len(events) else n)
    windows = []
    min_n = max(2, round(s.min_plateau_s * per_s))
    for k, (begin, finish) in enumerate(zip(starts, stops, strict=True)):
        flow_end = 0 if k == 0 else events[k - 1]["end"] + guard
        if finish - begin >= min_n:
            windows.append((max(begin, finish - level_n), finish, True))
        elif finish - flow_end >= min_n:
            # The next avalanche came before settling_s had passed, but after the flow had
            # stopped: the reading just before it, marked "short".
            windows.append((finish - min_n, finish, True))
            if k > 0:
                events[k - 1]["flags"].add("short")
        else:
            lo = max(0, min(finish, n - 1))
            windows.append((lo, min(n, lo + 1), False))
    return starts, stops, windows


def _drift(t, m_raw, windows, sigma: float) -> tuple[float, float]:
    """One slope within every settled window (each with its own level), and its sd."""
    num = den = 0.0
    for lo, hi, settled in windows:
        if settled and hi - lo >= 3:
            tw, mw = t[lo:hi], m_raw[lo:hi]
            tc = tw - tw.mean()
            num += float(tc @ (mw - mw.mean()))
            den += float(tc @ tc)
    if den <= 0:
        return 0.0, 0.0
    return num / den, sigma / math.sqrt(den)


def _levels(t, m_raw, events, windows, slope: float, sigma: float, half: int):
    """Each plateau's level (drift removed), its sd and its time."""
    n = len(t)
    levels, level_sd, level_t = [], [], []
    for k, (lo, hi, settled) in enumerate(windows):
        if settled:
            tw = t[lo:hi]
            mw = m_raw[lo:hi] - slope * tw
            levels.append(float(np.mean(mw)))
            # Grains still straggling in make the plateau creep: the level's sd takes in the
            # creep across the window (its own slope beyond the noise), besides the noise.
            tc = tw - tw.mean()
            creep = float(tc @ (mw - mw.mean()) / (tc @ tc)) if hi - lo >= 3 else 0.0
            spread = creep * (tw[-1] - tw[0]) / 2
            level_sd.append(math.hypot(sigma / math.sqrt(hi - lo), spread))
            level_t.append(float(tw.mean()))
            continue
        # Not settled (the next avalanche started while this one still flowed): the level is
        # the reading at the next onset; the mass still under way there is at most the tail's
        # rate for as long as the first has flowed, half of it taken as the sd.
        e = events[k] if k < len(events) else None
        i = min(max(int(np.searchsorted(t, e["onset"])) if e is not None else n - 1, 0), n - 1)
        if e is not None and math.isfinite(e["since_previous"]):
            levels.append(e["level"] - slope * e["onset"])
            tail = e["tail_rate"] * e["since_previous"] / 2
        else:
            levels.append(float(np.median(m_raw[max(0, i - half) : i + half + 1])) - slope * t[i])
            tail = 0.0
        level_sd.append(math.hypot(sigma, tail))
        level_t.append(float(t[i]))
        if k > 0:
            events[k - 1]["flags"].add("unsettled")
        if e is not None:
            e["flags"].add("unsettled")
    return levels, level_sd, level_t


def event_table(
    runs: pd.DataFrame,
    avalanches: dict[int, tuple[np.ndarray, np.ndarray]],
    angle_resolution_deg: float,
    balance_resolution_g: float,
) -> pd.DataFrame:
    """The event table (the raw log's columns) of a dataset given as traces: per run of
    ``runs`` (runs.csv) its pour, its avalanches (``avalanches[run]``: onset angles and masses,
    read to the instruments' resolutions) and its residual."""
    rows = []
    for run in runs.itertuples(index=False):
        angles, masses = avalanches[int(run.run)]
        # The plane is tilted up from flat: a reading below 0 is the inclinometer's noise.
        angles = np.maximum(np.asarray(angles, float), 0.0)
        angles = np.round(angles / angle_resolution_deg) * angle_resolution_deg
        masses = np.round(np.asarray(masses, float) / balance_resolution_g) * balance_resolution_g
        rows.append((run.run, "pour", 0.0, run.pour_mass_g))
        rows += [
            (run.run, "avalanche", float(a), float(m)) for a, m in zip(angles, masses, strict=True)
        ]
        rows.append((run.run, "residual", run.residual_angle_deg, run.residual_mass_g))
    events = pd.DataFrame(rows, columns=list(RAW_EVENTS.columns))
    events["run"] = events["run"].astype(int)
    return events


def detect_dataset(
    runs: pd.DataFrame,
    traces: dict[int, pd.DataFrame],
    settings=None,
    angle_resolution_deg: float = 0.01,
    balance_resolution_g: float = 0.01,
    flagged: str = "keep",
) -> tuple[pd.DataFrame, pd.DataFrame, pd.DataFrame]:
    """Every run of a dataset given as traces: (event table, detections, run summary).

    The event table has the raw log's columns (run, event, angle_deg, mass_g): per run its
    pour, the detected avalanches (onset angle and settled mass, to the instruments'
    resolutions) and its residual, from runs.csv (``event_table``).  The detections hold every
    event's details (``contracts.DETECTIONS``); the summary, per run, the closure of the
    outflows and the residual against the pour, and what the detector measured of the trace
    (``contracts.TRACE_RUNS``).  ``settings``: this detector's (``DetectorSettings``) or the
    episode detector's (``science.detection.episodes.EpisodeSettings``); ``flagged``: what the
    event table does with the doubtful events (``science.detection.choice.apply_policy``; the
    detections keep every event)."""
    from .choice import apply_policy
    from .episodes import EpisodeSettings, detect_run_episodes

    detector = detect_run_episodes if isinstance(settings, EpisodeSettings) else detect_run
    avalanches, details, summary = {}, [], []
    for run in runs.itertuples(index=False):
        trace = traces[int(run.run)]
        found = detector(
            trace["time_s"].to_numpy(float),
            trace["angle_deg"].to_numpy(float),
            trace["mass_g"].to_numpy(float),
            settings,
            resolution_g=balance_resolution_g,
        )
        ev = found.events
        fitted, _ = apply_policy(ev, flagged)
        avalanches[int(run.run)] = (fitted["onset_angle_deg"], fitted["mass_g"])
        details.append(ev.assign(run=int(run.run)))
        outflow = float(fitted["mass_g"].sum())
        closure = outflow + run.residual_mass_g - run.pour_mass_g
        summary.append(
            (
                int(run.run),
                len(ev),
                int((ev["flags"] != "").sum()),
                run.pour_mass_g,
                outflow,
                run.residual_mass_g,
                closure,
                closure / run.pour_mass_g if run.pour_mass_g > 0 else math.nan,
                found.noise_sd_g,
                found.drift_g_per_min,
                found.sampling_hz,
            )
        )
    events = event_table(runs, avalanches, angle_resolution_deg, balance_resolution_g)
    detections = (
        pd.concat(details, ignore_index=True)[list(DETECTIONS.columns)]
        if details
        else pd.DataFrame(columns=list(DETECTIONS.columns))
    )
    return events, detections, pd.DataFrame(summary, columns=list(TRACE_RUNS.columns))
