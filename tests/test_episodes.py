"""The episode detector: one flow episode is one avalanche, however smooth its start and long its
tail; the policy for doubtful events; the declared balance lag."""

import numpy as np
import pandas as pd
import pytest

from fakirplane.bench.traces import resolve_trace_options, simulate_run_trace
from fakirplane.errors import InputError
from fakirplane.science.detection.choice import apply_policy, detection_of
from fakirplane.science.detection.episodes import EpisodeSettings, detect_run_episodes
from fakirplane.study.detection import match_events

AVALANCHES = pd.DataFrame(
    {"angle_deg": [18.0, 21.0, 24.5, 27.0, 30.0], "collected_g": [40.0, 3.0, 80.0, 0.8, 25.0]}
)
SMOOTH = {"front_shape": 3.0, "flow_time_s": 3.0, "straggler_fraction": 0.03}


def _detect(options, settings=None, seed=2):
    o = resolve_trace_options(options)
    trace, truth = simulate_run_trace(
        AVALANCHES, 32.0, o, np.random.default_rng(seed), np.random.default_rng(seed + 1)
    )
    found = detect_run_episodes(
        trace["time_s"].to_numpy(),
        trace["angle_deg"].to_numpy(),
        trace["mass_g"].to_numpy(),
        settings or EpisodeSettings(),
        resolution_g=0.01,
    )
    return found.events, truth


@pytest.mark.parametrize("seed", [2, 3, 4])
def test_smooth_fronts_and_long_tails_are_one_avalanche_each(seed):
    events, truth = _detect(SMOOTH, seed=seed)
    pairs, false, missed = match_events(events, truth)
    assert (len(false), len(missed)) == (0, 0), events
    for i, j in pairs:
        error = events["mass_g"][i] - truth["mass_g"][j]
        assert abs(error) <= 4 * events["mass_sd_g"][i] + 0.02, (i, error)


def test_a_bump_that_returns_is_no_avalanche():
    events, truth = _detect({**SMOOTH, "bump_rate_per_min": 3.0, "bump_mass_g": 0.5}, seed=5)
    _, false, missed = match_events(events, truth)
    assert not false and not missed


def test_the_declared_lag_comes_off_the_onsets():
    options = {**SMOOTH, "firmware_filter_s": 0.6}
    plain, truth = _detect(options)
    lagged, _ = _detect(options, EpisodeSettings(lag_s=0.3))
    shift = plain["onset_time_s"].to_numpy() - lagged["onset_time_s"].to_numpy()
    assert np.allclose(shift, 0.3)
    late = np.median(plain["onset_time_s"].to_numpy() - truth["onset_time_s"].to_numpy())
    assert late > 0.1  # the filter makes the balance late


def test_policies_for_doubtful_events():
    events = pd.DataFrame(
        {
            "avalanche": [1, 2, 3],
            "onset_time_s": [10.0, 20.0, 30.0],
            "onset_angle_deg": [10.0, 12.0, 14.0],
            "mass_g": [1.0, 0.1, 5.0],
            "mass_sd_g": [0.03, 0.04, 0.03],
            "peak_rate_g_s": [1.0, 0.1, 2.0],
            "plateau_s": [5.0, 5.0, 5.0],
            "flags": ["", "small;near_noise", "split"],
        }
    )
    kept, n = apply_policy(events, "keep")
    assert n == 1 and len(kept) == 3
    merged, _ = apply_policy(events, "merge")
    assert merged["mass_g"].tolist() == pytest.approx([1.1, 5.0])
    assert merged["mass_sd_g"][0] == pytest.approx(0.05)
    dropped, _ = apply_policy(events, "drop")
    assert dropped["mass_g"].tolist() == [1.0, 5.0] and dropped["avalanche"].tolist() == [1, 2]


def test_detection_block_is_checked_at_once():
    with pytest.raises(InputError) as error:
        detection_of({"method": "magic", "flagged": "hide", "episodes": {"smooth_s": -1}})
    text = error.value.render()
    assert "magic" in text and "hide" in text and "smooth_s" in text
    chosen = detection_of({"episodes": {"smooth_s": 0.8}}, lag_s=0.2)
    assert chosen.method == "episodes" and chosen.settings.smooth_s == 0.8
    assert chosen.settings.lag_s == 0.2


def test_detection_qc_names_what_fails():
    from fakirplane.science.detection.qc import detection_qc

    detections = pd.DataFrame({"flags": ["", "small", "", "near_noise;small", "split"]})
    runs = pd.DataFrame({"run": [1, 2], "closure_fraction": [0.001, -0.04]})
    runs = pd.DataFrame({"run": [1, 2], "closure_fraction": [0.001, -0.06]})
    lag = {"lag_s": 0.2, "lag_sd_s": None, "lag_source": "declared", "lag_episodes": 0}
    qc = detection_qc(detections, runs, lag, "keep")
    assert qc["doubtful"] == 2 and qc["doubtful_share"] == pytest.approx(0.4)
    assert not qc["passed"] and len(qc["reasons"]) == 2
    assert "run 2" in qc["reasons"][1] and "6.0%" in qc["reasons"][1]
    assert qc["lag_source"] == "declared" and qc["balance_lag_s"] == 0.2
    none = {**lag, "lag_s": 0.0, "lag_source": "none"}
    good = detection_qc(detections.iloc[[0, 2, 4]], runs.iloc[[0]], none, "keep")
    assert good["passed"] and good["reasons"] == []
    # the thresholds are the config's: a stricter closure fails the same run 1
    strict = detection_qc(
        detections.iloc[[0, 2, 4]], runs.iloc[[0]], none, "keep", {"max_closure_fraction": 0.0005}
    )
    assert not strict["passed"] and "run 1" in strict["reasons"][0]


# Avalanches close together (1.2 degrees, 12 s apart): a 4 s straggler tail is still coming in
# on the plateaus around the next ones.
CLOSE = pd.DataFrame(
    {"angle_deg": 18.0 + 1.2 * np.arange(10), "collected_g": np.tile([30.0, 6, 45, 12, 20], 2)}
)


def mass_errors(options):
    """Each detected mass's error against the matched true one, and its reported sd, over the
    runs of seeds 2-7 of the run CLOSE at 31 deg with these trace options."""
    o = resolve_trace_options(options)
    errors, sds = [], []
    for seed in range(2, 8):
        rngs = np.random.default_rng(seed), np.random.default_rng(seed + 1)
        trace, truth = simulate_run_trace(CLOSE, 31.0, o, *rngs)
        found = detect_run_episodes(
            *(trace[c].to_numpy() for c in ("time_s", "angle_deg", "mass_g")), resolution_g=0.01
        ).events
        for i, j in match_events(found, truth)[0]:
            errors.append(found["mass_g"][i] - truth["mass_g"][j])
            sds.append(found["mass_sd_g"][i])
    return np.array(errors), np.array(sds)


@pytest.mark.parametrize("tilt_hold_s", [None, 0.0])
def test_a_long_tail_does_not_pull_the_masses_low(tilt_hold_s):
    """The stragglers still coming in tilt the plateaus around an avalanche; read as the
    balance's drift and taken off, they made the masses 0.2 g low and half the intervals miss."""
    errors, sds = mass_errors({**SMOOTH, "straggler_time_s": 4.0, "tilt_hold_s": tilt_hold_s})
    assert len(errors) >= 55
    assert abs(np.mean(errors)) <= 0.05, np.mean(errors)
    covered = np.mean(np.abs(errors) <= 1.96 * sds)
    assert covered >= 0.85, covered


def test_the_read_sd_is_what_the_read_makes_of_noise():
    """The mass sd's plateau term is the read itself applied to quiet trace: for white noise
    two lines' end values, each 2 sigma / sqrt(n), so 2 sqrt(2 / n) sigma for their difference;
    1/f noise widens it; a trace with no quiet stretch long enough gives none."""
    from fakirplane.science.detection.episodes import null_read_sd

    rng = np.random.default_rng(7)
    t = np.arange(60000) * 0.1  # long: the statistic at neighbouring points is correlated
    white = 0.05 * rng.standard_normal(len(t))
    quiet = np.zeros(len(t), bool)
    expected = 2 * np.sqrt(2 / 100) * 0.05
    measured = null_read_sd(t, white, quiet, 100, 60, 0.05)
    assert abs(measured / expected - 1) <= 0.1, (measured, expected)
    wander = np.cumsum(0.004 * rng.standard_normal(len(t)))  # a slow walk of the level
    assert null_read_sd(t, white + wander, quiet, 100, 60, 0.05) >= 1.3 * measured
    busy = np.ones(len(t), bool)
    busy[:200] = False
    assert null_read_sd(t, white, busy, 100, 60, 0.05) is None


@pytest.mark.parametrize(
    "options", [{}, SMOOTH, {**SMOOTH, "flicker_noise_g": 0.05}], ids=["bench", "smooth", "1/f"]
)
def test_the_mass_intervals_are_not_too_wide(options):
    """The former sd (3 x the wander of a window's mean) put the median |error| / sd at
    0.28-0.42 on these runs (a normal error's is 0.67): intervals about twice too wide. The
    measured read sd brings it to 0.50-0.55 while 95 % of the masses stay within."""
    errors, sds = mass_errors(options)
    z = np.abs(errors) / sds
    assert len(z) >= 55
    assert np.median(z) >= 0.45, np.median(z)
    assert np.mean(z <= 1.96) >= 0.95, np.mean(z <= 1.96)


# Two layers come due 0.5 deg apart while the motor tilts on: the second waits for the first to
# drain and restarts in its tail, a tenth of its mass (the bench's restarts, marked delayed).
RESTARTS = pd.DataFrame(
    {"angle_deg": [18.0, 18.05, 24.0, 24.05, 28.0], "collected_g": [40.0, 4.0, 30.0, 3.0, 20.0]}
)


def test_a_restart_in_a_tail_is_cut_where_the_rate_rises_again():
    """No dip of the rate parts a restart from the tail it starts in; the rise after the rate
    had fallen does.  Without the rule (restart_rise_sd 0) nearly all of them are missed."""
    o = resolve_trace_options({**SMOOTH, "tilt_hold_s": 0.0})
    found, missed_without, restarts = [], 0, 0
    for seed in range(2, 8):
        rngs = np.random.default_rng(seed), np.random.default_rng(seed + 1)
        trace, truth = simulate_run_trace(RESTARTS, 31.0, o, *rngs)
        columns = [trace[c].to_numpy() for c in ("time_s", "angle_deg", "mass_g")]
        restarts += int(truth["delayed"].sum())
        events = detect_run_episodes(*columns, resolution_g=0.01).events
        _, false, missed = match_events(events, truth)
        assert not false, (seed, events)
        found.append(len(missed))
        off = detect_run_episodes(*columns, EpisodeSettings(restart_rise_sd=0), resolution_g=0.01)
        missed_without += len(match_events(off.events, truth)[2])
    assert restarts == 12
    assert sum(found) <= 3, found
    assert missed_without >= 10, missed_without


def _noisy_family_run(dataset: str, run: int):
    """One run of a bundled bench dataset recorded as traces on the family's noisy balance
    (the trade's condition ``family_noisy_s1``): (time, angle, mass, truth, resolution)."""
    from pathlib import Path

    import yaml

    from fakirplane.bench.files import trace_metadata
    from fakirplane.bench.traces import simulate_traces
    from fakirplane.study.detection import _member_options, bench_runs, trace_conditions

    repo = Path(__file__).resolve().parents[1]
    config = yaml.safe_load((repo / "config/config.yaml").read_text(encoding="utf-8"))
    condition = trace_conditions(config["study"]["traces"])["family_noisy_s1"]
    ((_, metadata, events, truth, seed),) = bench_runs(
        repo / "config/bench/paper.yaml", only={dataset}
    )
    options = resolve_trace_options(_member_options(condition["traces"], condition["family"], seed))
    _, traces, trace_truth = simulate_traces(truth, events, options, seed)
    meta = trace_metadata(metadata, options)
    trace = traces[run]
    columns = [trace[c].to_numpy() for c in ("time_s", "angle_deg", "mass_g")]
    own = trace_truth[trace_truth["run"] == run].reset_index(drop=True)
    return columns, own, meta


def test_an_avalanche_in_a_settling_is_found_with_the_settling_search():
    """A 0.68 g avalanche that starts 3.3 s after the flow before it has ended, on the noisy
    balance, where the step statistic's windows still reach into that flow's settling: missed
    without the settling search, found with it, and nothing else changes in that run."""
    columns, truth, meta = _noisy_family_run("dg0.2_bottom", 10)
    lag = meta["balance_lag_s"]
    res = meta["balance_resolution_g"]
    off = detect_run_episodes(*columns, EpisodeSettings(lag_s=lag), resolution_g=res).events
    s = EpisodeSettings(lag_s=lag, settling_step_sd=5)
    on = detect_run_episodes(*columns, s, resolution_g=res).events
    target = int(np.argmin(np.abs(truth["onset_time_s"].to_numpy() - 479.45)))
    _, false_off, missed_off = match_events(off, truth)
    pairs, false_on, missed_on = match_events(on, truth)
    assert target in missed_off and target not in missed_on
    assert set(missed_on) == set(missed_off) - {target}
    assert len(false_on) == len(false_off)
    assert len(on) == len(off) + 1


def _settling_trace(seed):
    """A 30 g flow at 100 s (a gamma front, 2 % stragglers creeping in after it) in a 200 s
    run, 0.08 g white noise: nothing begins in its settling."""
    from scipy.stats import gamma

    t = np.arange(0.0, 200.0, 0.1)
    m = 5.0 + 29.4 * gamma.cdf(t - 100.0, 3, scale=0.5)
    m += 0.6 * np.where(t > 103.0, 1.0 - np.exp(-(t - 103.0) / 1.5), 0.0)
    m = np.round(m + np.random.default_rng(seed).normal(0.0, 0.08, len(t)), 2)
    return t, np.linspace(10.0, 30.0, len(t)), m


@pytest.mark.parametrize("seed", range(6))
def test_the_settling_search_adds_nothing_where_nothing_starts(seed):
    """A flow's settling tail (its stragglers' creep, after a gamma front) with no avalanche
    in it: the settling search finds no step there and the run keeps its one avalanche."""
    from fakirplane.science.detection.detector import _running_median, noise_sd
    from fakirplane.science.detection.episodes import flow_episodes, rate_noise_sd, smoothed_rate
    from fakirplane.science.detection.settling import settling_steps

    s = EpisodeSettings(settling_step_sd=5)
    t, angle, m = _settling_trace(seed)
    despiked = _running_median(m, 5)
    rate = smoothed_rate(despiked, 0.1, s.smooth_s)
    rate_sd = rate_noise_sd(rate, 0.01 / np.sqrt(6.0))
    episodes = flow_episodes(rate, s.enter_sd * rate_sd, s.leave_sd * rate_sd, 10)
    assert len(episodes) == 1, episodes
    assert settling_steps(despiked, episodes, noise_sd(m, 0.01), s, 10.0, 5) == []
    events = detect_run_episodes(t, angle, m, s, resolution_g=0.01).events
    assert len(events) == 1, events
