"""The bench's balance and tilt traces: the time series an automated bench records, written from
the avalanches the bench has already simulated.

What is simulated, per run (one pour), on one time axis sampled at ``sampling_hz``:

- **Tilt.** The motor holds the plane flat for ``lead_s``, then tilts it at ``tilt_rate_deg_s``,
  pausing now and then (pauses of mean ``pause_time_s`` at ``pause_rate_per_min`` per minute of
  tilting), up to the angle the run reached; the inclinometer adds white noise
  (``angle_noise_deg``) and reads to ``angle_resolution_deg``.  With ``tilt_log_hz`` > 0 the
  inclinometer writes a log of its own at that rate, on the balance's clock (the trace's angle
  is then the one interpolated from it, as the reader of the two logs has it).
- **Avalanches.** Avalanche k starts when the tilt reaches its angle, but never before the
  previous one has flowed off and ``restart_gap_s`` has passed (a layer set off again at the
  same angle restarts once the plane has drained).  The motor keeps the tilt still for
  ``tilt_hold_s`` from each onset (a pause under way counts to it), by default
  ``flow_time_s + restart_gap_s``, until such a restart could come, so that a
  restart keeps the angle the event table gives it; with a shorter hold the tilt goes on and
  the restart's true onset angle is the tilt at that later time.  The trace's truth records
  it.  Its outflow rate jumps at onset and decays exponentially, 95 % of its mass gone within
  ``flow_time_s``.
- **Balance.** The pan reads the mass collected so far (the mass in free fall is compensated by
  the momentum of the stream), plus an impact overshoot (``impact_s`` times the outflow rate)
  that settles with the time constant ``settling_time_s``, single-sample impact spikes of clumps
  (``spikes_per_avalanche``, mean height ``spike_mass_g``), stragglers (a fraction
  ``straggler_fraction`` of each avalanche's mass arrives as grains of ``straggler_mass_g`` a
  random time, mean ``straggler_time_s``, after its flow, always before the next onset), a slow
  drift (a linear rate per run, sd ``drift_g_per_min``), white noise ``balance_noise_g``, read
  to ``balance_resolution_g``.
- **After the tilt** the plane is held for ``tail_s``; the residual mass left on the plane is
  weighed separately (``runs.csv``).

The mass each avalanche brings to the balance is its collected mass of the event table's
simulation (before the event table rounds it), so the same runs exist both as an event table and
as traces, and a detector's events can be scored against the truth.  The draws come from a
stream of their own (the dataset's seed and a fixed tag), so the event table's bytes do not
depend on whether traces are written.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from ..errors import InputError, Problem
from ..io.traces import MIN_TRACE_ROWS, RUNS_COLUMNS, tilt_at
from . import trace_features as features

TRACE_DEFAULTS = {
    "sampling_hz": 10.0,
    "balance_noise_g": 0.05,
    "balance_resolution_g": 0.01,
    "drift_g_per_min": 0.02,
    "settling_time_s": 1.0,
    "impact_s": 0.05,
    "flow_time_s": 2.0,
    "restart_gap_s": 0.5,
    # The motor holds the tilt this long from an outflow's onset (0: it tilts on while the plane
    # flows); None: flow_time_s + restart_gap_s, until a restart could come, so restarts keep
    # their angle.
    "tilt_hold_s": None,
    "spikes_per_avalanche": 1.0,
    "spike_mass_g": 0.5,
    "straggler_fraction": 0.01,
    "straggler_mass_g": 0.005,
    "straggler_time_s": 2.0,
    "tilt_rate_deg_s": 0.1,
    "pause_rate_per_min": 0.5,
    "pause_time_s": 5.0,
    "angle_noise_deg": 0.005,
    "angle_resolution_deg": 0.01,
    "lead_s": 10.0,
    "tail_s": 15.0,
    # 0: one file per run; else the inclinometer writes its own log at this rate (on the
    # balance's clock, every sampling_hz / tilt_log_hz-th reading), beside the balance's.
    "tilt_log_hz": 0.0,
    # A lab's balance and motor (bench.trace_features), every one off at its default.
    **features.FEATURE_DEFAULTS,
}
# Options that may be zero (an ideal instrument); every other one must be > 0.
_MAY_BE_ZERO = {
    "balance_noise_g",
    "drift_g_per_min",
    "impact_s",
    "restart_gap_s",
    "tilt_hold_s",
    "spikes_per_avalanche",
    "spike_mass_g",
    "straggler_fraction",
    "pause_rate_per_min",
    "pause_time_s",
    "angle_noise_deg",
    "lead_s",
    "tail_s",
    "tilt_log_hz",
    *features.FEATURES_MAY_BE_ZERO,
}
TRACE_TRUTH_COLUMNS = (
    "run",
    "avalanche",
    "onset_time_s",
    "onset_angle_deg",
    "event_table_angle_deg",
    "mass_g",
    "delayed",
)
# The slowest tilt log the bench writes: a run of the bench lasts minutes, so 10 readings or more.
MIN_TILT_LOG_HZ = 0.1
# A tag of the traces' random stream, so that it never coincides with the event table's.
_STREAM_TAG = 0x7452  # "tR"


def resolve_trace_options(options: dict | None, source: str = "bench traces") -> dict:
    """The trace options with defaults filled; one InputError naming every bad key."""
    options = dict(options or {})
    problems = []
    for key in options:
        if key not in TRACE_DEFAULTS:
            known = ", ".join(TRACE_DEFAULTS)
            problems.append(Problem(source, f"unknown trace option '{key}'", f"known: {known}"))
    resolved = {**TRACE_DEFAULTS, **{k: v for k, v in options.items() if k in TRACE_DEFAULTS}}
    for key, value in resolved.items():
        if value is None and TRACE_DEFAULTS[key] is None:
            continue  # a default worked out from the other options, below
        ok = (
            isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
        )
        if not ok or value < 0 or (value == 0 and key not in _MAY_BE_ZERO):
            bound = ">= 0" if key in _MAY_BE_ZERO else "> 0"
            problems.append(
                Problem(source, f"trace option '{key}' must be a number {bound}, got {value!r}")
            )
    if not problems and resolved["straggler_fraction"] >= 0.5:
        problems.append(
            Problem(source, "trace option 'straggler_fraction' must be below 0.5", "e.g. 0.01")
        )
    if not problems:
        problems += [Problem(source, text) for text in features.feature_problems(resolved)]
    log_hz = resolved["tilt_log_hz"]
    if 0 < log_hz < MIN_TILT_LOG_HZ:
        problems.append(
            Problem(
                source,
                f"trace option 'tilt_log_hz' ({log_hz:g}) must be 0 or at least "
                f"{MIN_TILT_LOG_HZ:g}: a reader needs {MIN_TRACE_ROWS} tilt readings per run",
                "e.g. tilt_log_hz: 1",
            )
        )
    every = resolved["sampling_hz"] / log_hz if not problems and log_hz > 0 else 1.0
    if every < 1 or abs(every - round(every)) > 1e-9:
        problems.append(
            Problem(
                source,
                f"trace option 'tilt_log_hz' ({resolved['tilt_log_hz']:g}) must divide "
                f"sampling_hz ({resolved['sampling_hz']:g})",
                "e.g. tilt_log_hz: 1 or 2 for a balance sampled at 10 Hz",
            )
        )
    if problems:
        raise InputError(problems, title="invalid trace options")
    if resolved["tilt_hold_s"] is None:
        resolved["tilt_hold_s"] = resolved["flow_time_s"] + resolved["restart_gap_s"]
    return {k: float(v) for k, v in resolved.items()}


def tilt_log_rows(n_readings: int, options: dict) -> np.ndarray:
    """The readings of a trace the inclinometer's own log holds (``tilt_log_hz``): every
    sampling_hz / tilt_log_hz-th one, and the last, so that the log spans the balance's."""
    every = round(options["sampling_hz"] / options["tilt_log_hz"])
    return np.unique(np.r_[np.arange(0, n_readings, every), n_readings - 1])


def _quantised(values: np.ndarray, resolution: float) -> np.ndarray:
    return np.round(values / resolution) * resolution


def _tilt_knots(final_angle_deg: float, o: dict, rng) -> tuple[np.ndarray, np.ndarray]:
    """(time, angle) knots of the true tilt: flat for lead_s, then ramps and pauses up to the
    final angle.  Piecewise linear between knots."""
    rate = o["tilt_rate_deg_s"]
    times, angles = [0.0, o["lead_s"]], [0.0, 0.0]
    t, angle = o["lead_s"], 0.0
    pause_rate_per_s = o["pause_rate_per_min"] / 60.0
    while angle < final_angle_deg:
        move = (
            rng.exponential(1.0 / pause_rate_per_s) if pause_rate_per_s > 0 else math.inf
        )  # seconds of tilting before the next pause
        step = min(move * rate, final_angle_deg - angle)
        t, angle = t + step / rate, angle + step
        times.append(t)
        angles.append(angle)
        if angle < final_angle_deg and o["pause_time_s"] > 0:
            t += rng.exponential(o["pause_time_s"])
            times.append(t)
            angles.append(angle)
    return np.array(times), np.array(angles)


def _held(
    knots: tuple[np.ndarray, np.ndarray], at_s: float, hold_s: float, angle_deg: float | None = None
):
    """The tilt knots with the tilt still from ``at_s`` to ``at_s + hold_s`` at least.  A pause
    already under way counts to the hold: the tilt resumes where the old schedule would have
    moved on, later by the tilting time the hold took, and everything after moves on by that
    much.  ``angle_deg``: the tilt at ``at_s`` when it is known exactly (an onset reached at its
    angle), so that the held knots carry that angle, not its interpolation to the last bit."""
    times, angles = knots
    if hold_s <= 0:
        return knots
    angle = float(np.interp(at_s, times, angles)) if angle_deg is None else float(angle_deg)
    # the end of the flat stretch the tilt is on at at_s (at_s itself when it is moving)
    flat = (times >= at_s) & (angles == angle)
    resume_s = float(times[flat].max()) if flat.any() else at_s
    lost_s = at_s + hold_s - resume_s
    if lost_s <= 0:
        return knots
    before = times <= resume_s
    return (
        np.concatenate([times[before], [resume_s, resume_s + lost_s], times[~before] + lost_s]),
        np.concatenate([angles[before], [angle, angle], angles[~before]]),
    )


def _time_at(angle_deg: float, knots: tuple[np.ndarray, np.ndarray]) -> float:
    """The first time the tilt reaches an angle (the start of a pause at that angle)."""
    times, angles = knots
    i = int(np.searchsorted(angles, angle_deg, side="left"))
    i = min(max(i, 1), len(angles) - 1)
    a0, a1 = angles[i - 1], angles[i]
    if a1 <= a0:
        return float(times[i - 1])
    return float(times[i - 1] + (angle_deg - a0) / (a1 - a0) * (times[i] - times[i - 1]))


def _first_order(signal: np.ndarray, dt: float, tau: float) -> np.ndarray:
    """A first-order lag of time constant tau (the pan's settling), sample by sample."""
    from scipy.signal import lfilter

    a = math.exp(-dt / tau)
    return lfilter([1.0 - a], [1.0, -a], signal)


def _onsets(angles: np.ndarray, knots, o: dict):
    """Each avalanche's onset (never before the previous has drained and restart_gap_s has
    passed), whether it was delayed so, and the tilt knots with the motor's holds."""
    onsets, delayed = [], []
    ready = 0.0
    for angle in angles:
        t = _time_at(angle, knots)
        delayed.append(t < ready)
        onsets.append(max(t, ready))
        ready = onsets[-1] + o["flow_time_s"] + o["restart_gap_s"]
        if o["watch_latency_s"] > 0:
            # The motor holds once its watch on the balance has seen the flow: the tilt goes
            # on for the latency, so the held angle is the tilt then.
            knots = _held(knots, onsets[-1] + o["watch_latency_s"], o["tilt_hold_s"])
            continue
        # Held at the onset's own angle when the tilt reached it then, so that a restart at
        # that angle finds the hold's knot exactly.
        knots = _held(knots, onsets[-1], o["tilt_hold_s"], None if delayed[-1] else angle)
    return np.array(onsets), delayed, knots, ready


def _outflow(time: np.ndarray, onsets: np.ndarray, main: np.ndarray, o: dict):
    """(collected mass, flux) of the avalanches' main outflows: the flux jumps at onset and
    decays exponentially (95 % gone within flow_time_s), or with ``front_shape`` > 1 starts
    smoothly as a gamma density."""
    if o["front_shape"] > 1:
        return features.gamma_outflow(time, onsets, main, o)
    tau_flow = o["flow_time_s"] / 3.0  # exp(-3) = 5 % left after flow_time_s
    collected = np.zeros_like(time)
    rate = np.zeros_like(time)
    for onset, m in zip(onsets, main, strict=True):
        after = time >= onset
        decay = np.exp(-(time[after] - onset) / tau_flow)
        collected[after] += m * (1.0 - decay)
        rate[after] += m / tau_flow * decay
    return collected, rate


def _stragglers(time, onsets, masses, collected, main, o: dict, rng) -> np.ndarray:
    """Stragglers added to ``collected`` (in place): grains of an avalanche that trickle off
    later (within 5 mean delays).  One that arrives after the next onset is, on the balance,
    part of that next avalanche: the truth counts each grain to the avalanche whose onset it
    follows.  Returns each avalanche's true mass."""
    true_mass = main.copy()
    for onset, m in zip(onsets, masses, strict=True):
        n = int(math.ceil(m * o["straggler_fraction"] / o["straggler_mass_g"]))
        if n == 0:
            continue
        # exponential delays truncated at 5 mean delays (drawn within, not piled up at the cap)
        u = rng.random(n)
        delay = -o["straggler_time_s"] * np.log1p(-u * (1.0 - math.exp(-5.0)))
        arrive = np.sort(onset + o["flow_time_s"] + delay)
        grain = m * o["straggler_fraction"] / n
        collected += grain * np.searchsorted(arrive, time, side="right")
        np.add.at(true_mass, np.searchsorted(onsets, arrive, side="right") - 1, grain)
    return true_mass


def _reading(time, collected, rate, onsets, knots, o: dict, rng, feature_rng) -> np.ndarray:
    """The balance's reading (before quantisation): the load through the pan, the clumps'
    impacts, the lab's features (bench.trace_features), the drift and the noise."""
    dt = 1.0 / o["sampling_hz"]
    if o["pan_frequency_hz"] > 0:
        reading = features.pan_response(collected + o["impact_s"] * rate, time, o)
    else:
        reading = collected + _first_order(o["impact_s"] * rate, dt, o["settling_time_s"])
    for onset in onsets:
        n = rng.poisson(o["spikes_per_avalanche"])
        at = onset + rng.random(n) * o["flow_time_s"]
        idx = np.minimum(np.searchsorted(time, at), len(time) - 1)
        reading[idx] += rng.exponential(o["spike_mass_g"], n) if o["spike_mass_g"] > 0 else 0.0
    if o["restart_vibration_g"] > 0 or o["bump_rate_per_min"] > 0:
        reading = reading + features.extras(time, knots, o, feature_rng)
    if o["firmware_filter_s"] > 0:
        reading = features.moving_average(reading, o)
    drift_per_s = o["drift_g_per_min"] / 60.0 * rng.standard_normal()
    reading += drift_per_s * time + o["balance_noise_g"] * rng.standard_normal(len(time))
    if o["flicker_noise_g"] > 0 or o["drift_curve_g"] > 0:
        reading += features.slow_drift(time, o, feature_rng)
    return reading


def simulate_run_trace(
    avalanches: pd.DataFrame, final_angle_deg: float, o: dict, rng, feature_rng=None
) -> tuple[pd.DataFrame, pd.DataFrame]:
    """One run's trace and its truth.

    ``avalanches``: the run's avalanches in order, columns ``angle_deg`` (true) and
    ``collected_g``; ``final_angle_deg``: the angle the tilt reached.  ``feature_rng``: the
    random stream of the lab's features (None: one of a fixed seed).  Returns the trace
    (``TRACE_COLUMNS``) and one truth row per avalanche (``TRACE_TRUTH_COLUMNS`` but ``run``).
    """
    if feature_rng is None:
        feature_rng = np.random.default_rng(features.FEATURE_STREAM_TAG)
    dt = 1.0 / o["sampling_hz"]
    angles = avalanches["angle_deg"].to_numpy(float)
    masses = avalanches["collected_g"].to_numpy(float)
    final = max(final_angle_deg, float(angles.max()) if len(angles) else 0.0)
    knots = _tilt_knots(final, o, rng)
    onsets, delayed, knots, ready = _onsets(angles, knots, o)
    end = (
        max(knots[0][-1], ready)
        + max(5 * o["settling_time_s"], 5 * o["straggler_time_s"])
        + o["tail_s"]
    )
    time = features.jittered(np.arange(0.0, end + dt / 2, dt), o, feature_rng)
    tilt = np.interp(time, *knots)
    main = masses * (1.0 - o["straggler_fraction"])
    collected, rate = _outflow(time, onsets, main, o)
    true_mass = _stragglers(time, onsets, masses, collected, main, o, rng)
    reading = _reading(time, collected, rate, onsets, knots, o, rng, feature_rng)
    angle_read = tilt + o["angle_noise_deg"] * rng.standard_normal(len(time))
    trace = pd.DataFrame(
        {
            "time_s": np.round(time, 6),
            "angle_deg": _quantised(angle_read, o["angle_resolution_deg"]),
            "mass_g": _quantised(reading, o["balance_resolution_g"]),
        }
    )
    truth = pd.DataFrame(
        {
            "avalanche": np.arange(1, len(onsets) + 1),
            "onset_time_s": onsets,
            "onset_angle_deg": np.interp(onsets, *knots),
            "event_table_angle_deg": angles,
            "mass_g": true_mass,
            "delayed": delayed,
        }
    )
    return trace, truth


def simulate_traces(
    truth: dict, events: pd.DataFrame, options: dict | None, seed: int
) -> tuple[pd.DataFrame, dict[int, pd.DataFrame], pd.DataFrame]:
    """Every run of a simulated dataset as traces: (runs table, {run: trace}, trace truth).

    ``truth`` and ``events``: what ``simulate_dataset`` returned for the dataset; the runs
    table holds the pour, the residual and the angle the tilt reached (``RUNS_COLUMNS``), as the
    event table recorded them."""
    o = resolve_trace_options(options)
    rng = np.random.default_rng([int(seed), _STREAM_TAG])
    feature_rng = np.random.default_rng([int(seed), features.FEATURE_STREAM_TAG])
    table = pd.DataFrame(truth["avalanches"]["rows"], columns=truth["avalanches"]["columns"])
    runs, traces, truths = [], {}, []
    for run in sorted(events["run"].unique()):
        recorded = events[events["run"] == run]
        pour = recorded[recorded["event"] == "pour"]["mass_g"].iloc[0]
        residual = recorded[recorded["event"] == "residual"]
        if residual.empty:
            raise InputError(
                [Problem("bench traces", f"run {run} has no residual weighing", "weigh_residual")]
            )
        final_angle = float(residual["angle_deg"].iloc[0])
        runs.append((int(run), pour, float(residual["mass_g"].iloc[0]), final_angle))
        trace, run_truth = simulate_run_trace(
            table[table["run"] == run], final_angle, o, rng, feature_rng
        )
        if o["tilt_log_hz"] > 0:
            # The tilt at each weighing as a reader of the two logs has it: interpolated.
            rows = tilt_log_rows(len(trace), o)
            time = trace["time_s"].to_numpy(float)
            at_rows = trace["angle_deg"].to_numpy(float)[rows]
            trace["angle_deg"] = tilt_at(time, time[rows], at_rows)
        traces[int(run)] = trace
        truths.append(run_truth.assign(run=int(run)))
    runs_table = pd.DataFrame(runs, columns=list(RUNS_COLUMNS))
    trace_truth = pd.concat(truths, ignore_index=True)[list(TRACE_TRUTH_COLUMNS)]
    return runs_table, traces, trace_truth
