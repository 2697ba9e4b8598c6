"""Datasets given as balance traces: the bench's traces, the detector against their truth and at
the edges, the check command, and a traces dataset in a build beside event tables."""

from __future__ import annotations

import hashlib
import io
import json
import re
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest
from conftest import REPO, copy_of_build, run_snakemake

from fakirplane import bench
from fakirplane.bench.traces import resolve_trace_options, simulate_run_trace, simulate_traces
from fakirplane.io.traces import read_traces
from fakirplane.science.detection.detector import DetectorSettings, detect_run
from fakirplane.study.detection import detection_scores, matched_table

PAPER = REPO / "config/bench/paper.yaml"
IDEAL = {
    "balance_noise_g": 0.0,
    "drift_g_per_min": 0.0,
    "spikes_per_avalanche": 0.0,
    "straggler_fraction": 0.0,
    "angle_noise_deg": 0.0,
    "pause_rate_per_min": 0.0,
}


def tree_digest(root):
    return {
        str(p.relative_to(root)): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(root.rglob("*"))
        if p.is_file()
    }


def bench_dataset(dataset_id):
    for did, params, seed in bench.load_config(PAPER):
        if did == dataset_id:
            return bench.simulate_dataset(params, seed), seed
    raise KeyError(dataset_id)


def detect_all(traces, settings=None):
    found = []
    for run, trace in traces.items():
        result = detect_run(
            trace["time_s"].to_numpy(),
            trace["angle_deg"].to_numpy(),
            trace["mass_g"].to_numpy(),
            settings,
        )
        found.append(result.events.assign(run=run))
    return pd.concat(found, ignore_index=True)


# ------------------------------------------------------------------------------ the bench


def test_trace_bench_is_reproducible_and_leaves_event_tables_alone(tmp_path):
    only = ["dg0.75_bottom"]
    for out in ("a", "b"):
        bench.generate(PAPER, tmp_path / out, only, traces={})
    assert tree_digest(tmp_path / "a") == tree_digest(tmp_path / "b")
    folder = tmp_path / "a" / "dg0.75_bottom"
    assert sorted(p.name for p in folder.iterdir()) == [
        "dataset.yaml",
        "runs.csv",
        "traces",
        "truth.json",
        "truth_traces.csv",
    ]
    assert len(list((folder / "traces").glob("run_*.csv"))) == 16
    # The traces come from a random stream of their own: the event table is the committed one.
    bench.generate(PAPER, tmp_path / "events", only)
    committed = REPO / "raw_data" / "dg0.75_bottom" / "avalanches.csv"
    assert (tmp_path / "events/dg0.75_bottom/avalanches.csv").read_bytes() == committed.read_bytes()
    # runs.csv carries the event table's pours and residuals
    runs = pd.read_csv(folder / "runs.csv")
    events = pd.read_csv(committed)
    pours = events[events["event"] == "pour"]["mass_g"].to_numpy()
    np.testing.assert_allclose(runs["pour_mass_g"].to_numpy(), pours)


def test_two_logs_of_a_run_are_joined_on_the_balance_clock(tmp_path):
    """The bench's inclinometer writing its own log at 1 Hz beside the 10 Hz balance: two files
    per run, joined on the balance's times (the tilt interpolated between its readings), and the
    detector scores as it does on one file."""
    bench.generate(PAPER, tmp_path, ["dg0.75_bottom"], traces={"tilt_log_hz": 1})
    folder = tmp_path / "dg0.75_bottom"
    names = sorted(p.name for p in (folder / "traces").iterdir())
    assert len(names) == 32 and names[:2] == ["run_10_balance.csv", "run_10_tilt.csv"]
    balance = pd.read_csv(folder / "traces/run_1_balance.csv")
    tilt = pd.read_csv(folder / "traces/run_1_tilt.csv")
    assert list(balance.columns) == ["time_s", "mass_g"]
    assert list(tilt.columns) == ["time_s", "angle_deg"]
    assert 9.9 < len(balance) / len(tilt) <= 10
    assert tilt["time_s"].iloc[-1] == balance["time_s"].iloc[-1]
    runs, traces, problems = read_traces(folder)
    assert problems == [] and sorted(traces) == sorted(runs["run"])
    joined = traces[1]
    np.testing.assert_array_equal(joined["mass_g"], balance["mass_g"])
    at = np.searchsorted(joined["time_s"].to_numpy(), tilt["time_s"].to_numpy())
    np.testing.assert_allclose(joined["angle_deg"].to_numpy()[at], tilt["angle_deg"], atol=1e-9)
    truth = pd.read_csv(folder / "truth_traces.csv")
    scores = detection_scores(matched_table(detect_all(traces), truth))
    assert scores["true_events"] > 200
    assert scores["missed_false_fraction"] <= 0.025, scores
    # An onset is where the tilt stops for its hold, and the straight line between the 1 Hz
    # readings either side of that corner passes below it (0.1 deg/s x 1 s / 6 = 0.017 deg on
    # average): earlier than with the tilt at every weighing (docs/detection.md).
    assert -0.035 <= scores["angle_bias_deg"] <= -0.01, scores
    assert scores["angle_sd_deg"] <= 0.05, scores


def test_trace_options_are_checked():
    from fakirplane.errors import InputError

    with pytest.raises(InputError) as caught:
        resolve_trace_options({"sampling_hz": 0, "noise": 1, "balance_noise_g": -1})
    text = caught.value.render()
    assert "unknown trace option 'noise'" in text
    assert "'sampling_hz' must be a number > 0" in text
    assert "'balance_noise_g' must be a number >= 0" in text
    with pytest.raises(InputError, match="'tilt_log_hz' \\(3\\) must divide sampling_hz \\(10\\)"):
        resolve_trace_options({"tilt_log_hz": 3})


# ---------------------------------------------------------------------------- the detector


@pytest.mark.parametrize("dataset_id", ["dg0.75_bottom", "dg0.2_D2_S14.14"])
def test_detector_finds_the_bench_avalanches(dataset_id):
    """At the bench's default traces (10 Hz, 0.05 g noise, drift, spikes, stragglers, pauses,
    restarts) and the detector's defaults, scored against the traces' truth."""
    (_, events, truth), seed = bench_dataset(dataset_id)
    _, traces, trace_truth = simulate_traces(truth, events, None, seed)
    scores = detection_scores(matched_table(detect_all(traces), trace_truth))
    assert scores["true_events"] > 200
    # Measured at these defaults: 0.7-2.1 % missed and false, all of them small avalanches
    # restarting in the tail of a larger one (docs/detection.md).
    assert scores["missed_false_fraction"] <= 0.025, scores
    assert abs(scores["angle_bias_deg"]) <= 0.02, scores
    assert scores["angle_sd_deg"] <= 0.05, scores
    assert scores["mass_coverage95"] >= 0.9, scores


def test_the_trade_isolates_the_detectors_part_of_the_shift():
    """Trade rows on one grain size's three bench datasets: the detector's own part of the shift
    is measured against the fits of the traces' true events (zero for the perfect-detection
    control, which fits those very events), and is smaller than the shift from the bench's event
    tables, whose runs the traces record differently."""
    from fakirplane.study import detection as trade

    runs = trade.bench_runs(PAPER, only=["dg0.75_bottom", "dg0.75_D2_S14.14", "dg0.75_D2_S7.07"])
    reference = trade.reported_fits(trade.event_table_datasets(runs))
    own = ("theta1_shift_own_max", "theta2_shift_own_max", "lambda_shift_own_max")
    perfect = trade.condition_row("perfect", {"perfect": True}, runs, reference)
    assert [perfect[c] for c in own] == [0.0, 0.0, 0.0] and perfect["slope_shift_own"] == 0.0
    row = trade.condition_row("default", {}, runs, reference)
    own_shifts = [row[c] for c in own]
    shifts = [row[f"{p}_shift_max"] for p in ("theta1", "theta2", "lambda")]
    assert 0 < max(own_shifts) < 1 / 3, row
    assert sum(own_shifts) < sum(shifts), row


def _one_run(avalanches, final_deg=40.0, **options):
    o = resolve_trace_options({**IDEAL, **options})
    table = pd.DataFrame(avalanches, columns=["angle_deg", "collected_g"])
    return simulate_run_trace(table, final_deg, o, np.random.default_rng(1))


def _detect(trace, **settings):
    return detect_run(
        trace["time_s"].to_numpy(),
        trace["angle_deg"].to_numpy(),
        trace["mass_g"].to_numpy(),
        DetectorSettings.of(settings),
    )


def test_ideal_trace_gives_exact_events():
    trace, truth = _one_run([(25.0, 40.0), (30.0, 10.0), (36.0, 2.0)])
    found = _detect(trace).events
    assert len(found) == 3
    np.testing.assert_allclose(found["onset_angle_deg"], truth["onset_angle_deg"], atol=0.02)
    np.testing.assert_allclose(found["mass_g"], truth["mass_g"], atol=0.02)
    assert (found["flags"] == "").all()


def test_no_avalanche_spikes_and_drift_alone_give_no_event():
    trace, _ = _one_run([], drift_g_per_min=0.05, balance_noise_g=0.05)
    # impact spikes on a flat trace (the bench puts them in flows only): added by hand
    mass = trace["mass_g"].to_numpy().copy()
    mass[[500, 900, 1500]] += [0.8, 1.5, 0.6]
    result = _detect(trace.assign(mass_g=mass))
    assert result.events.empty
    assert result.noise_sd_g == pytest.approx(0.05, rel=0.1)


def _synthetic(steps, hz=10.0, noise=0.0, seconds=120.0, seed=3):
    """A trace by hand: tilt 0.1 deg/s after 10 s, exponential outflows (onset, mass, time
    constant; 0: a jump) read to 0.01 g."""
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, seconds, 1.0 / hz)
    mass = np.zeros_like(t)
    for onset, grams, tau in steps:
        after = t >= onset
        mass[after] += grams * (1 - np.exp(-(t[after] - onset) / tau)) if tau else grams
    mass = np.round((mass + noise * rng.standard_normal(len(t))) / 0.01) * 0.01
    angle = np.maximum(0.0, (t - 10.0) * 0.1)
    return detect_run(t, angle, mass, resolution_g=0.01).events


@pytest.mark.parametrize("hz", [2.0, 10.0])
def test_a_jump_between_two_samples_starts_where_it_jumps(hz):
    """A step faster than the rate window: its rise lies after the centred rate's peak."""
    found = _synthetic([(50.05, 5.0, 0), (100.05, 3.0, 0)], hz=hz)
    np.testing.assert_allclose(found["onset_time_s"], [50.05, 100.05], atol=0.25)
    np.testing.assert_allclose(found["mass_g"], [5.0, 3.0], atol=0.02)


def test_two_avalanches_a_second_apart_keep_their_own_masses():
    found = _synthetic([(40.0, 5.0, 0.2), (41.0, 3.0, 0.2)], noise=0.01)
    np.testing.assert_allclose(found["onset_time_s"], [40.0, 41.0], atol=0.2)
    np.testing.assert_allclose(found["mass_g"], [5.0, 3.0], atol=0.1)


def test_a_quiet_balance_repeating_its_last_digit_keeps_its_noise_level():
    """Most differences 0: the noise is not taken from the avalanches' jumps."""
    found = _synthetic([(30.0, 40.0, 0.3), (60.0, 10.0, 0.3), (90.0, 2.0, 0.3)], noise=0.004)
    np.testing.assert_allclose(found["mass_g"], [40.0, 10.0, 2.0], atol=0.02)
    assert (found["mass_sd_g"] < 0.01).all()
    assert (found["flags"] == "").all()


def test_one_clean_jump_is_not_marked_merged():
    found = _synthetic([(50.0, 40.0, 0)], noise=0.02)
    assert len(found) == 1 and found["flags"][0] == ""


def test_two_avalanches_in_quick_succession_are_split():
    """The second starts while the first still flows (the same angle: it restarts once the
    plane has drained, 0.5 s later): two events, both marked."""
    trace, truth = _one_run([(30.0, 20.0), (30.0, 8.0)], balance_noise_g=0.02)
    assert truth["delayed"].tolist() == [False, True]
    found = _detect(trace).events
    assert len(found) == 2
    np.testing.assert_allclose(found["onset_time_s"], truth["onset_time_s"], atol=0.2)
    np.testing.assert_allclose(found["mass_g"], truth["mass_g"], atol=0.5)
    assert all("split" in f for f in found["flags"])


def test_a_held_tilt_keeps_a_restart_at_its_angle_and_a_moving_one_records_it_later():
    """With the motor holding through the flow (the default), a restart at the angle the layer
    was set off at keeps that angle; tilting on, it comes a flow and a gap later, by the tilt
    rate times that time."""
    held_trace, held = _one_run([(30.0, 20.0), (30.0, 8.0)], pause_rate_per_min=0)
    _, moving = _one_run([(30.0, 20.0), (30.0, 8.0)], pause_rate_per_min=0, tilt_hold_s=0)
    o = resolve_trace_options(IDEAL)
    wait_s = o["flow_time_s"] + o["restart_gap_s"]
    for truth in (held, moving):
        assert truth["delayed"].tolist() == [False, True]
        assert truth["onset_time_s"][1] - truth["onset_time_s"][0] == pytest.approx(wait_s)
    np.testing.assert_allclose(held["onset_angle_deg"], [30.0, 30.0], atol=1e-9)
    assert moving["onset_angle_deg"][1] - moving["onset_angle_deg"][0] == pytest.approx(
        o["tilt_rate_deg_s"] * wait_s
    )
    # the trace's own tilt is flat over both holds (one an onset) and tilts on after them
    t, angle = held_trace["time_s"].to_numpy(), held_trace["angle_deg"].to_numpy()
    end = held["onset_time_s"][1] + o["tilt_hold_s"]
    hold = (t > held["onset_time_s"][0]) & (t < end)
    assert np.ptp(angle[hold]) == pytest.approx(0.0, abs=0.011)
    assert angle[np.searchsorted(t, end + 2.0)] == pytest.approx(30.2, abs=0.011)


def test_a_hold_keeps_the_tilt_still_for_its_time_and_a_pause_under_way_counts_to_it():
    from fakirplane.bench.traces import _held, _time_at

    # flat to 10 s, 0.1 deg/s to 20 s (1 deg), a pause to 25 s, then on to 2 deg at 35 s
    knots = (np.array([0.0, 10.0, 20.0, 25.0, 35.0]), np.array([0.0, 0.0, 1.0, 1.0, 2.0]))

    def still_s(k, at_s):  # how long the tilt stays at its angle from at_s
        return _time_at(np.interp(at_s, *k) + 1e-9, k) - at_s

    def check(k):
        assert (np.diff(k[0]) >= 0).all() and (np.diff(k[1]) >= 0).all()

    mid_ramp = _held(knots, 15.0, 2.5)  # moving: still for the hold, everything after 2.5 s on
    check(mid_ramp)
    assert still_s(mid_ramp, 15.0) == pytest.approx(2.5)
    assert _time_at(2.0, mid_ramp) == pytest.approx(37.5)
    in_pause = _held(knots, 21.0, 2.5)  # the pause covers it: nothing changes
    np.testing.assert_array_equal(in_pause[0], knots[0])
    late_in_pause = _held(knots, 24.0, 2.5)  # 1 s of pause left: 1.5 s of tilting lost
    check(late_in_pause)
    assert still_s(late_in_pause, 24.0) == pytest.approx(2.5)
    assert _time_at(2.0, late_in_pause) == pytest.approx(36.5)
    after_the_end = _held(knots, 40.0, 2.5)  # at the final angle: still, as it was
    assert np.interp([40.0, 42.5, 50.0], *after_the_end).tolist() == [2.0, 2.0, 2.0]
    assert _held(knots, 15.0, 0.0) is knots


def test_restarts_in_a_row_keep_their_angle_and_are_all_marked_delayed():
    _, truth = _one_run([(30.0, 20.0), (30.0, 8.0), (30.0, 3.0), (31.0, 5.0)])
    assert truth["delayed"].tolist() == [False, True, True, False]
    np.testing.assert_allclose(truth["onset_angle_deg"], [30.0, 30.0, 30.0, 31.0], atol=1e-9)
    np.testing.assert_allclose(np.diff(truth["onset_time_s"])[:2], [2.5, 2.5])


def test_a_shallow_second_peak_is_merged_and_marked():
    trace, _ = _one_run([(30.0, 20.0), (30.0, 8.0)], balance_noise_g=0.02)
    found = _detect(trace, split_ratio=0.01).events
    assert len(found) == 1
    assert "merged" in found["flags"][0]
    assert found["mass_g"][0] == pytest.approx(28.0, abs=0.1)


def test_onset_during_a_tilt_pause():
    trace, truth = _one_run([(20.0, 10.0)], pause_rate_per_min=30.0, pause_time_s=20.0)
    found = _detect(trace).events
    assert len(found) == 1
    assert found["onset_angle_deg"][0] == pytest.approx(truth["onset_angle_deg"][0], abs=0.02)


def test_check_reports_every_run(tmp_path):
    bench.generate(PAPER, tmp_path, ["dg0.75_bottom"], traces={})
    proc = subprocess.run(
        [sys.executable, "-m", "fakirplane", "check", str(tmp_path / "dg0.75_bottom")],
        capture_output=True,
        text=True,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr
    runs = re.findall(
        r"run (\d+): (\d+) events, closure ([-+][\d.]+) g \(([-+][\d.]+) %", proc.stdout
    )
    assert [int(r[0]) for r in runs] == list(range(1, 17))
    # the spill loss of the bench (0.3-0.8 % of each outflow) is what the closure shows
    assert all(-1.0 < float(r[3]) < 0.0 for r in runs), proc.stdout
    assert "unsure:" in proc.stdout


# ---------------------------------------------------------------------- a build with traces


def _planned(stdout: str) -> list[tuple[str, str]]:
    """(rule, wildcards) of every job of a dry run."""
    return re.findall(r"rule (\w+):\n(?:.*\n)*?\s+wildcards: ([^\n]+)", stdout)


@pytest.mark.e2e
def test_traces_dataset_in_a_build(built_repo, tmp_path):
    """dg0.75_bottom given as traces in a built project of event tables: only its series is
    refitted, its check figure is built, and its fits agree with the same runs' event table
    within a third of their 95 % interval."""
    work = copy_of_build(built_repo, tmp_path / "w")
    raw = work / "raw_data"
    for name in ("avalanches.csv", "truth.json"):
        (raw / "dg0.75_bottom" / name).unlink()
    bench.generate(PAPER, raw, ["dg0.75_bottom"], traces={})
    figure = "results/figures/traces/dg0.75/dg0.75_bottom.png"

    proc = run_snakemake(work, "traces", "--dry-run")
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert sorted(r for r, _ in _planned(proc.stdout)) == ["detect", "detect_figure"]

    targets = ("results/tables/fits.csv", "results/collapse.json", "traces")
    proc = run_snakemake(work, *targets, "--dry-run")
    assert proc.returncode == 0, proc.stderr[-3000:]
    fits_jobs = [w for r, w in _planned(proc.stdout) if r == "fits"]
    assert fits_jobs == ["series=dg0.75"]

    proc = run_snakemake(work, *targets)
    assert proc.returncode == 0, proc.stderr[-4000:]
    assert (work / figure).stat().st_size > 10_000
    runs = pd.read_csv(work / "results/series/dg0.75/detected/dg0.75_bottom/runs.csv")
    assert len(runs) == 16 and (runs["closure_fraction"].abs() < 0.01).all()
    # the detection QC carried onto the fits: passed for the traces, not applicable elsewhere
    qc = pd.read_csv(work / "results/tables/fits.csv").set_index("dataset")["detection_qc"]
    assert (qc.loc["dg0.75_bottom"] == "pass").all()
    assert (qc.drop(index="dg0.75_bottom") == "not applicable").all()
    assert "detection QC failed" not in proc.stderr

    before = pd.read_csv(built_repo / "results/tables/fits.csv").set_index(["dataset", "curve"])
    after = pd.read_csv(work / "results/tables/fits.csv").set_index(["dataset", "curve"])
    for key in [k for k in before.index if k[0].startswith("dg0.75")]:
        for stem, unit in (("theta1", "deg"), ("theta2", "deg"), ("lambda", "mm")):
            value = f"{stem}_{unit}"
            width = before.loc[key, f"{stem}_hi_{unit}"] - before.loc[key, f"{stem}_lo_{unit}"]
            shift = abs(after.loc[key, value] - before.loc[key, value])
            assert shift <= width / 3, (key, value, shift, width)
    slope = [json.loads((d / "results/collapse.json").read_text()) for d in (built_repo, work)]
    width = slope[0]["slope_ci95"][1] - slope[0]["slope_ci95"][0]
    assert abs(slope[1]["slope"] - slope[0]["slope"]) <= width / 3


# ------------------------------------------------------------------------- the trace files


def _trace_folder(root, runs="run,pour_mass_g,residual_mass_g,residual_angle_deg\n1,100,40,30\n"):
    """A dataset folder given as traces (runs.csv and traces/), from the corpus's valid trace."""
    source = REPO / "tests/bad_inputs/trace_gap/tr"
    folder = root / "tr"
    (folder / "traces").mkdir(parents=True)
    (folder / "dataset.yaml").write_bytes((source / "dataset.yaml").read_bytes())
    (folder / "runs.csv").write_text(runs)
    return folder


def _good_trace() -> str:
    t = np.arange(61) / 2.0
    a = np.minimum(t, 30.0)
    m = 20.0 * sum((a >= x).astype(float) for x in (22, 25, 28))
    rows = [f"{x:.1f},{y:.2f},{z:.2f}" for x, y, z in zip(t, a, m, strict=True)]
    return "time_s,angle_deg,mass_g\n" + "\n".join(rows) + "\n"


def _problems(folder) -> str:
    from fakirplane.io.traces import read_traces

    return "\n".join(p.render() for p in read_traces(folder)[2])


def test_trace_file_oddities_are_problems_not_crashes(tmp_path):
    from fakirplane.traces import load_traces_dataset

    # a column named twice
    folder = _trace_folder(tmp_path / "a")
    (folder / "traces/run_1.csv").write_text(
        _good_trace().replace("mass_g\n", "mass_g, mass_g\n", 1)
    )
    assert "column named twice: mass_g" in _problems(folder)
    # a folder named like a trace, and two traces of one run
    folder = _trace_folder(
        tmp_path / "b",
        "run,pour_mass_g,residual_mass_g,residual_angle_deg\n1,100,40,30\n2,100,40,30\n",
    )
    (folder / "traces/run_1.csv").write_text(_good_trace())
    (folder / "traces/run_01.csv").write_text(_good_trace())
    (folder / "traces/run_2.csv").mkdir()
    (folder / "traces/run_2.csv/x").write_text("")
    text = _problems(folder)
    assert "run_2.csv: named as a trace but not a file" in text
    assert "run_01.csv: not a trace file name: the run number 01 has a leading zero" in text
    assert "name it run_1.csv" in text
    with pytest.raises(Exception) as caught:
        load_traces_dataset(folder)
    assert type(caught.value).__name__ == "InputError"
    # runs.csv: every problem at once, and no overflow on a huge run number
    folder = _trace_folder(
        tmp_path / "c",
        "run,pour_mass_g,residual_mass_g,residual_angle_deg\n"
        "1.5,100,40,30\nx,100,40,30\n3,-5,0,30\n4,100,40,100\n4,100,40,30\n1e30,1,0,1\n",
    )
    text = _problems(folder)
    for fragment in (
        "not a finite number",
        "integers from 1 to",
        "negative mass",
        "outside 0-90",
        "run numbers repeated",
    ):
        assert fragment in text, text
    assert "-9223372036854775808" not in text


def test_two_logs_oddities_are_named_by_file(tmp_path):
    good = pd.read_csv(io.StringIO(_good_trace()))
    # a tilt log of three readings: a straight ramp between them is no tilt record
    folder = _trace_folder(tmp_path / "a")
    good[["time_s", "mass_g"]].to_csv(folder / "traces/run_1_balance.csv", index=False)
    good[["time_s", "angle_deg"]].iloc[[0, 30, 60]].to_csv(
        folder / "traces/run_1_tilt.csv", index=False
    )
    assert "run_1_tilt.csv: only 3 readings" in _problems(folder)
    # a run's logs, but run 2 is not in runs.csv: both files are named
    folder = _trace_folder(tmp_path / "b")
    for run in (1, 2):
        good[["time_s", "mass_g"]].to_csv(folder / f"traces/run_{run}_balance.csv", index=False)
        good[["time_s", "angle_deg"]].to_csv(folder / f"traces/run_{run}_tilt.csv", index=False)
    text = _problems(folder)
    assert "run_2_balance.csv" in text and "run_2_tilt.csv" in text, text
    assert "run 2 is not in runs.csv" in text
    assert "run 1 has no trace" in _problems(_trace_folder(tmp_path / "c"))


def test_a_trailing_comma_on_every_row_is_read_as_an_empty_column(tmp_path):
    from fakirplane.io.traces import read_traces

    folder = _trace_folder(tmp_path)
    body = _good_trace().replace("\n", ",\n")
    (folder / "traces/run_1.csv").write_text(body)
    runs, traces, problems = read_traces(folder)
    assert problems == []
    assert len(traces[1]) == 61 and traces[1]["mass_g"].max() == 60.0


def test_a_traces_dataset_is_identified_by_its_raw_files(tmp_path):
    from fakirplane.io.logs import dataset_row
    from fakirplane.io.traces import traces_digest
    from fakirplane.traces import load_traces_dataset

    bench.generate(PAPER, tmp_path, ["dg0.75_bottom"], traces={})
    folder = tmp_path / "dg0.75_bottom"
    row = dataset_row(load_traces_dataset(folder))
    assert row["avalanches_csv_sha256"] == traces_digest(folder)
    trace = folder / "traces/run_3.csv"
    before = traces_digest(folder)
    data = trace.read_bytes()  # the last reading's last digit, changed
    trace.write_bytes(data[:-2] + (b"1" if data[-2:-1] == b"0" else b"0") + b"\n")
    assert traces_digest(folder) != before


def test_check_refuses_unknown_detector_settings(tmp_path):
    config = tmp_path / "config.yaml"
    config.write_text("detection:\n  rate_threshold: 5\n  split_ratio: 2\n")
    proc = subprocess.run(
        [sys.executable, "-m", "fakirplane", "check", "--detection", str(config), str(tmp_path)],
        capture_output=True,
        text=True,
        check=False,
    )
    assert proc.returncode == 1
    assert "unknown detector setting 'rate_threshold'" in proc.stderr
    assert "'split_ratio' = 2 is out of range" in proc.stderr
    assert "Traceback" not in proc.stderr


def test_a_trade_condition_fits_with_the_reported_fit_options_it_is_given(monkeypatch):
    """detection_condition's params give the config's reported-fit options (law, likelihood,
    mass balance): both fits of a condition, of its detected events and of the traces' true
    events, take them; the detection and the fits themselves are left out (stand-ins)."""
    from fakirplane import analysis, domain
    from fakirplane.study import detection as trade

    detected, true_events = {"detected": None}, {"true": None}
    fitted = []

    def reported(catalog, datasets, **options):
        fitted.append((datasets, options))
        return "fits", "collapse", []

    monkeypatch.setattr(domain, "catalog_of", lambda datasets: None)
    monkeypatch.setattr(analysis, "reported", reported)
    monkeypatch.setattr(
        trade, "traces_condition", lambda *args: (detected, None, 0.001, true_events)
    )
    monkeypatch.setattr(trade, "detection_scores", lambda matched: {})
    shifts = ("theta1_shift_max", "theta2_shift_max", "lambda_shift_max", "slope_shift")
    monkeypatch.setattr(trade, "downstream_effect", lambda a, b: dict.fromkeys(shifts, 0.0))
    fit = {"law": "exponential", "run_effects": "joint_mode", "warn_fraction": 0.02}
    trade.condition_row("default", {}, [], ("fits", "collapse"), fit=fit)
    assert [datasets for datasets, _ in fitted] == [detected, true_events]
    for _, options in fitted:
        assert {k: options.get(k) for k in fit} == fit, options
        assert options["method"] == "covariance"
    # without options, analysis.reported's own defaults
    fitted.clear()
    trade.condition_row("default", {}, [], ("fits", "collapse"))
    assert all(not set(fit) & set(options) for _, options in fitted) and len(fitted) == 2
