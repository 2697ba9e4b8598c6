"""Datasets given as balance traces: the bench's traces, the detector against their truth and at
the edges, the check command, and a traces dataset in a build beside event tables."""

from __future__ import annotations

import hashlib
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
from fakirplane.science.detect import DetectorSettings, detect_run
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


def test_trace_options_are_checked():
    from fakirplane.errors import InputError

    with pytest.raises(InputError) as caught:
        resolve_trace_options({"sampling_hz": 0, "noise": 1, "balance_noise_g": -1})
    text = caught.value.render()
    assert "unknown trace option 'noise'" in text
    assert "'sampling_hz' must be a number > 0" in text
    assert "'balance_noise_g' must be a number >= 0" in text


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
    trace, _ = _one_run([], spikes_per_avalanche=3.0, drift_g_per_min=0.05, balance_noise_g=0.05)
    # spikes on a flat trace: add some by hand (the bench puts them in flows only)
    mass = trace["mass_g"].to_numpy().copy()
    mass[[500, 900, 1500]] += [0.8, 1.5, 0.6]
    trace = trace.assign(mass_g=mass)
    result = _detect(trace)
    assert result.events.empty
    assert abs(result.outflow_g) < 0.1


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
