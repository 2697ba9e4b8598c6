"""What a lab's balance and motor add to the bench's traces: the trace model as a family.

Each feature is a switch with a physical parameter (``FEATURE_DEFAULTS``); at its default the
feature is off and the bench's trace is the one of ``bench.traces`` to the last bit (the
features draw from a random stream of their own, so that switching one on leaves every other
draw where it was).

- **Front** (``front_shape``): the outflow's flux is a gamma density of that shape, 95 % of the
  mass gone within ``flow_time_s``; shape 1 is the abrupt front of an exponential decay, a
  larger shape a flow that starts smoothly and peaks later.
- **Pan** (``pan_frequency_hz`` > 0, ``pan_damping``): the pan is an under-damped oscillator
  driven by the mass on it and the impact force of the falling grains (``impact_s`` times the
  flux); it replaces the first-order settling of ``settling_time_s``.
- **Firmware filter** (``firmware_filter_s``): the balance reports a moving average over that
  time of what its cell measures (spikes, bumps and vibration included; the white and 1/f noise
  are the balance's noise as read, after the filter).
- **1/f noise** (``flicker_noise_g``): its sd over a run, beside the white ``balance_noise_g``.
- **Vibration at restarts** (``restart_vibration_g``): a decaying oscillation of that amplitude
  at ``vibration_hz`` over ``vibration_s`` whenever the motor starts tilting again.
- **Nonlinear drift** (``drift_curve_g``): the balance warming up, an exponential creep of that
  amplitude (random sign) with time constant ``drift_curve_time_s``, beside the linear drift.
- **Bumps** (``bump_rate_per_min``): the pan knocked now and then: a rise of ``bump_mass_g`` that
  returns to the baseline over ``bump_time_s`` (no mass is added).
- **Sampling jitter** (``sampling_jitter_s``): each reading taken up to that far (uniform) from
  its nominal time, and time-stamped with the time it was taken.
- **Motor on a balance watch** (``watch_latency_s``): the motor holds the tilt only once a watch
  on the balance has seen the flow, that long after the onset (``tilt_hold_s`` = 0: it tilts on).

The clumps' impacts (``spikes_per_avalanche``), the stragglers (``straggler_fraction``,
``straggler_time_s``), the impact force and the quantisation are options of ``bench.traces``.
``draw_family_member`` draws a member of the family at random (seeded) per dataset.
"""

from __future__ import annotations

import math

import numpy as np

FEATURE_DEFAULTS = {
    "front_shape": 1.0,
    "pan_frequency_hz": 0.0,
    "pan_damping": 0.3,
    "firmware_filter_s": 0.0,
    "flicker_noise_g": 0.0,
    "restart_vibration_g": 0.0,
    "vibration_hz": 3.0,
    "vibration_s": 1.0,
    "drift_curve_g": 0.0,
    "drift_curve_time_s": 120.0,
    "bump_rate_per_min": 0.0,
    "bump_mass_g": 0.3,
    "bump_time_s": 2.0,
    "sampling_jitter_s": 0.0,
    "watch_latency_s": 0.0,
}
# Features that are off at 0 (every other option of this table must be > 0).
FEATURES_MAY_BE_ZERO = {
    "pan_frequency_hz",
    "firmware_filter_s",
    "flicker_noise_g",
    "restart_vibration_g",
    "drift_curve_g",
    "bump_rate_per_min",
    "sampling_jitter_s",
    "watch_latency_s",
}
# The features' own random stream: a tag beside the traces' own (bench.traces._STREAM_TAG).
FEATURE_STREAM_TAG = 0x6646  # "fF"


def declared_lag_s(o: dict) -> float:
    """The lag a lab declares of this balance (dataset.yaml's balance_lag_s): the firmware
    filter's half window and the pan's delay at low frequency, 2 z / (2 pi f)."""
    pan = o["pan_damping"] / (math.pi * o["pan_frequency_hz"]) if o["pan_frequency_hz"] > 0 else 0.0
    return o["firmware_filter_s"] / 2 + pan


def feature_problems(o: dict) -> list[str]:
    """What is out of range among the resolved options' features (beyond the sign checks)."""
    out = []
    if o["front_shape"] < 1:
        out.append("trace option 'front_shape' must be at least 1 (1: an abrupt front)")
    if o["pan_damping"] >= 1 and o["pan_frequency_hz"] > 0:
        out.append("trace option 'pan_damping' must be below 1 (an under-damped pan)")
    if o["sampling_jitter_s"] >= 0.5 / o["sampling_hz"]:
        out.append("trace option 'sampling_jitter_s' must be below half the sampling step")
    if o["pan_frequency_hz"] >= o["sampling_hz"] / 2:
        out.append("trace option 'pan_frequency_hz' must be below half the sampling rate")
    return out


def gamma_scale_s(o: dict) -> float:
    """The gamma flux's scale: 95 % of the mass gone within flow_time_s."""
    from scipy.stats import gamma

    return o["flow_time_s"] / float(gamma.ppf(0.95, o["front_shape"]))


def gamma_outflow(time, onsets, masses, o: dict) -> tuple[np.ndarray, np.ndarray]:
    """(collected mass, flux) of outflows with a gamma-shaped flux (``front_shape`` > 1)."""
    from scipy.stats import gamma

    scale = gamma_scale_s(o)
    collected = np.zeros_like(time)
    rate = np.zeros_like(time)
    for onset, m in zip(onsets, masses, strict=True):
        after = time >= onset
        since = time[after] - onset
        collected[after] += m * gamma.cdf(since, o["front_shape"], scale=scale)
        rate[after] += m * gamma.pdf(since, o["front_shape"], scale=scale)
    return collected, rate


def jittered(time: np.ndarray, o: dict, rng) -> np.ndarray:
    """The times the readings were taken: each up to sampling_jitter_s from its nominal one."""
    if o["sampling_jitter_s"] <= 0:
        return time
    return time + rng.uniform(-o["sampling_jitter_s"], o["sampling_jitter_s"], len(time))


def pan_response(load_g: np.ndarray, time: np.ndarray, o: dict) -> np.ndarray:
    """The reading of an under-damped pan (natural frequency, damping) driven by a load: the
    exact discretisation of the oscillator for a load held between samples."""
    from scipy.signal import cont2discrete, lfilter

    w = 2 * math.pi * o["pan_frequency_hz"]
    z = o["pan_damping"]
    dt = float(np.median(np.diff(time))) if len(time) > 1 else 1.0 / o["sampling_hz"]
    num, den, _ = cont2discrete(([w * w], [1.0, 2 * z * w, w * w]), dt, method="zoh")
    # start at rest under the first load, so that the pan does not ring at the trace's start
    shifted = load_g - load_g[0]
    return load_g[0] + lfilter(np.ravel(num), den, shifted)


def moving_average(reading: np.ndarray, o: dict) -> np.ndarray:
    """The firmware's moving average over firmware_filter_s (causal: what the balance reports
    at a time is the mean of the cell over the filter's window before it)."""
    width = max(1, round(o["firmware_filter_s"] * o["sampling_hz"]))
    if width <= 1:
        return reading
    c = np.concatenate([np.full(width, reading[0]), reading]).cumsum()
    return (c[width:] - c[:-width]) / width


def flicker(n: int, sd_g: float, rng) -> np.ndarray:
    """1/f noise of sd ``sd_g`` over n samples (white noise shaped in frequency)."""
    if sd_g <= 0 or n < 2:
        return np.zeros(n)
    spectrum = np.fft.rfft(rng.standard_normal(n))
    f = np.arange(len(spectrum), dtype=float)
    f[0] = 1.0
    shaped = np.fft.irfft(spectrum / np.sqrt(f), n)
    shaped[...] -= shaped.mean()
    return sd_g * shaped / max(float(np.std(shaped)), 1e-12)


def restart_times(knots: tuple[np.ndarray, np.ndarray]) -> np.ndarray:
    """The times the motor starts tilting again (the end of every pause or hold, and the start)."""
    times, angles = knots
    flat_then_moving = (np.diff(angles)[:-1] == 0) & (np.diff(angles)[1:] > 0)
    return times[1:-1][flat_then_moving]


def extras(time: np.ndarray, knots, o: dict, rng) -> np.ndarray:
    """What the cell measures beyond the load: vibration bursts at the motor's restarts and
    bumps that return to the baseline (g)."""
    out = np.zeros_like(time)
    if o["restart_vibration_g"] > 0:
        for start in restart_times(knots):
            after = (time >= start) & (time < start + o["vibration_s"])
            since = time[after] - start
            phase = rng.uniform(0, 2 * math.pi)
            out[after] += (
                o["restart_vibration_g"]
                * np.exp(-3 * since / o["vibration_s"])
                * np.sin(2 * math.pi * o["vibration_hz"] * since + phase)
            )
    if o["bump_rate_per_min"] > 0:
        span_min = (time[-1] - time[0]) / 60.0
        for at in time[0] + rng.random(rng.poisson(o["bump_rate_per_min"] * span_min)) * (
            time[-1] - time[0]
        ):
            since = time - at
            on = since >= 0
            # a quick rise, then back to the baseline over bump_time_s
            out[on] += (
                o["bump_mass_g"]
                * np.exp(-since[on] / (o["bump_time_s"] / 3))
                * (1 - np.exp(-since[on] / 0.1))
            )
    return out


def slow_drift(time: np.ndarray, o: dict, rng) -> np.ndarray:
    """The nonlinear drift (g): an exponential creep of random sign, plus the 1/f noise."""
    out = flicker(len(time), o["flicker_noise_g"], rng)
    if o["drift_curve_g"] > 0:
        sign = 1.0 if rng.random() < 0.5 else -1.0
        out += sign * o["drift_curve_g"] * (1 - np.exp(-time / o["drift_curve_time_s"]))
    return out


# ----------------------------------------------------------------------------- the family

# Each feature's physical range in the family, as lab balances and motors have them: (option,
# low, high) drawn uniformly when the feature is on.
FAMILY_RANGES = {
    "front": (("front_shape", 2.0, 4.0), ("flow_time_s", 1.5, 4.0)),
    "tail": (("straggler_fraction", 0.01, 0.03), ("straggler_time_s", 1.5, 4.0)),
    "impact": (("impact_s", 0.02, 0.08),),
    "pan": (("pan_frequency_hz", 1.5, 3.0), ("pan_damping", 0.1, 0.4)),
    "filter": (("firmware_filter_s", 0.2, 0.6),),
    "noise": (("balance_noise_g", 0.03, 0.08), ("flicker_noise_g", 0.03, 0.08)),
    "vibration": (("restart_vibration_g", 0.05, 0.3),),
    "clumps": (("spikes_per_avalanche", 1.0, 3.0), ("spike_mass_g", 0.2, 1.0)),
    "drift": (("drift_curve_g", 0.1, 0.5), ("drift_curve_time_s", 60.0, 300.0)),
    "bumps": (("bump_rate_per_min", 0.1, 0.5), ("bump_mass_g", 0.1, 0.5)),
    "jitter": (("sampling_jitter_s", 0.005, 0.02),),
    "watch": (("watch_latency_s", 0.2, 1.0),),
}
FAMILY_FEATURES = (*FAMILY_RANGES, "tilts_on")


def feature_options(features: dict[str, bool], rng) -> dict:
    """The trace options of the family member with these features on, their parameters drawn in
    their ranges (a feature absent or False stays at the bench's default)."""
    unknown = set(features) - set(FAMILY_FEATURES)
    if unknown:
        raise ValueError(f"unknown family features: {', '.join(sorted(unknown))}")
    options: dict = {}
    for name, ranges in FAMILY_RANGES.items():
        draws = [(key, float(rng.uniform(lo, hi))) for key, lo, hi in ranges]
        if features.get(name):
            options.update(draws)
    if features.get("tilts_on"):
        options["tilt_hold_s"] = 0.0
    return options


def draw_family_member(seed: int, share_on: float = 0.7) -> tuple[dict, dict]:
    """A member of the family at random: each feature on with probability ``share_on`` (the
    motor tilting on or holding on its watch, with equal chance), its parameters drawn in their
    ranges.  (features on, trace options); the same seed gives the same member."""
    rng = np.random.default_rng([int(seed), FEATURE_STREAM_TAG, 1])
    features = {name: bool(rng.random() < share_on) for name in FAMILY_RANGES}
    features["tilts_on"] = bool(rng.random() < 0.5)
    if features["tilts_on"]:
        features["watch"] = False
    return features, feature_options(features, rng)
