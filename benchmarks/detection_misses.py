"""What the episode detector misses and finds that is not there, on the bench's family: per
missed true avalanche and per false event, where it sits and what the trace shows around it.

Per condition of ``study.traces`` (``--conditions``) and dataset, the traces are simulated and
detected as the trade does (the lag the bench declares); every missed avalanche gets its mass,
the time since the true avalanche before it and that one's mass, whether it is a restart
(``delayed``), whether its onset lies inside one of the detector's flow episodes (merged with
a neighbour) or on a rest plateau (below the thresholds), its mass against the small-step
threshold of its run, and the nearest detected onset; every false event its mass, flags and
the time from the nearest true onset.  ``--set key=value`` changes an episode setting (to
switch a rule off and see what it causes).

Usage (from the repository root; one process):
    .venv/bin/python benchmarks/detection_misses.py --conditions family_noisy_s1 ...
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np
import pandas as pd

from fakirplane.bench.files import trace_metadata
from fakirplane.bench.traces import resolve_trace_options, simulate_traces
from fakirplane.resources import safe_load
from fakirplane.science.detection import episodes as ep
from fakirplane.science.detection.choice import detection_of
from fakirplane.science.detection.detector import _running_median, noise_sd
from fakirplane.science.detection.lag import detect_with_lag
from fakirplane.study.detection import (
    _member_options,
    bench_runs,
    detection_scores,
    matched_table,
    trace_conditions,
)

REPO = Path(__file__).resolve().parents[1]


def run_context(trace: pd.DataFrame, s: ep.EpisodeSettings, resolution_g: float) -> dict:
    """The detector's view of one run: its episodes and its small-step threshold (g)."""
    t = trace["time_s"].to_numpy(float)
    m_raw = trace["mass_g"].to_numpy(float)
    dt = float(np.median(np.diff(t)))
    per_s = 1.0 / dt
    sigma = max(noise_sd(m_raw, resolution_g), resolution_g / math.sqrt(12.0))
    m = _running_median(m_raw, s.spike_window_samples)
    rate = ep.smoothed_rate(m, dt, s.smooth_s)
    rate_sd = ep.rate_noise_sd(rate, resolution_g / max(s.smooth_s, dt) / math.sqrt(6.0))
    rest = max(1, round(s.rest_s * per_s))
    episodes = ep.flow_episodes(rate, s.enter_sd * rate_sd, s.leave_sd * rate_sd, rest)
    width = max(2, round(s.step_window_s * per_s))
    busy = np.zeros(len(t), bool)
    for lo, hi in episodes:
        busy[max(0, lo - width) : min(len(t), hi + round(s.settling_s * per_s) + width)] = True
    step_sd = ep.null_step_sd(m, busy, width, sigma)
    raw_episodes = [list(e) for e in episodes]
    steps = ep._small_steps(m, raw_episodes, sigma, s, per_s)
    return {
        "busy": busy,
        "steps": [t[(lo + hi) // 2] for lo, hi in steps],
        "t": t,
        "episodes": [(t[lo], t[min(hi, len(t) - 1)]) for lo, hi in episodes],
        "step_threshold_g": max(s.step_threshold_sd * step_sd, s.min_step_g),
        "rate_sd": rate_sd,
        "sigma": sigma,
    }


def describe(condition: dict, runs, overrides: dict) -> tuple[pd.DataFrame, pd.DataFrame, dict]:
    missed_rows, false_rows, matched_all = [], [], []
    for did, metadata, events, truth, seed in runs:
        options = resolve_trace_options(
            _member_options(condition["traces"], condition["family"], seed)
        )
        table, traces, trace_truth = simulate_traces(truth, events, options, seed)
        meta = trace_metadata(metadata, options)
        detection = dict(condition["detection"] or {})
        detection["episodes"] = {**dict(detection.get("episodes") or {}), **overrides}
        chosen = detection_of(detection, lag_s=meta.get("balance_lag_s"))
        _, detections, _, _ = detect_with_lag(
            table,
            traces,
            chosen,
            meta.get("balance_lag_s"),
            False,
            angle_resolution_deg=meta["angle_resolution_deg"],
            balance_resolution_g=meta["balance_resolution_g"],
        )
        matched = matched_table(detections, trace_truth).assign(dataset=did)
        matched_all.append(matched)
        for run, own in trace_truth.groupby("run"):
            ctx = run_context(traces[int(run)], chosen.settings, meta["balance_resolution_g"])
            own = own.reset_index(drop=True)
            det = detections[detections["run"] == run]
            mine = matched[matched["run"] == run]
            missed_t = set(mine.loc[mine["status"] == "missed", "true_time_s"])
            onsets = own["onset_time_s"].to_numpy(float)
            for j, row in own.iterrows():
                if row["onset_time_s"] not in missed_t:
                    continue
                t0 = row["onset_time_s"]
                inside = any(a <= t0 <= b for a, b in ctx["episodes"])
                near = det["onset_time_s"].to_numpy(float)
                missed_rows.append(
                    {
                        "dataset": did,
                        "run": int(run),
                        "k": j + 1,
                        "of": len(own),
                        "mass_g": row["mass_g"],
                        "since_prev_s": t0 - onsets[j - 1] if j else np.nan,
                        "prev_mass_g": own["mass_g"][j - 1] if j else np.nan,
                        "prev_missed": j > 0 and onsets[j - 1] in missed_t,
                        "to_next_s": onsets[j + 1] - t0 if j + 1 < len(own) else np.nan,
                        "restart": bool(row["delayed"]),
                        "in_episode": inside,
                        "in_busy": bool(ctx["busy"][np.searchsorted(ctx["t"], t0)]),
                        "step_candidate": any(abs(c - t0) < 3.0 for c in ctx["steps"]),
                        "mass_per_step_threshold": row["mass_g"] / ctx["step_threshold_g"],
                        "nearest_detected_s": float(np.min(np.abs(near - t0)))
                        if len(near)
                        else np.nan,
                        "to_end_s": ctx["t"][-1] - t0,
                    }
                )
            for f in mine[mine["status"] == "false"].itertuples():
                gap = f.time_s - onsets
                before = gap[gap >= 0]
                false_rows.append(
                    {
                        "dataset": did,
                        "run": int(run),
                        "mass_g": f.mass_g,
                        "flags": f.flags,
                        "after_true_s": float(before.min()) if len(before) else np.nan,
                        "nearest_true_s": float(np.min(np.abs(gap))) if len(gap) else np.nan,
                        "mass_of_true_before_g": float(
                            own["mass_g"][int(np.nonzero(gap >= 0)[0][-1])]
                        )
                        if len(before)
                        else np.nan,
                    }
                )
    scores = detection_scores(pd.concat(matched_all, ignore_index=True))
    return pd.DataFrame(missed_rows), pd.DataFrame(false_rows), scores


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--conditions", nargs="+", required=True)
    parser.add_argument("--datasets", nargs="+", default=None, help="default: all 21")
    parser.add_argument("--set", nargs="*", default=[], help="episode setting=value")
    parser.add_argument("--out", default=None, help="folder for the per-event CSVs")
    args = parser.parse_args()
    overrides = {k: float(v) for k, v in (x.split("=") for x in args.set)}
    config = safe_load((REPO / "config/config.yaml").read_text(encoding="utf-8"))
    conditions = trace_conditions(config["study"]["traces"])
    only = set(args.datasets) if args.datasets else None
    runs = bench_runs(REPO / "config/bench/paper.yaml", only=only)
    pd.set_option("display.width", 200)
    pd.set_option("display.max_columns", 30)
    for name in args.conditions:
        if sys.stderr.isatty():
            print(f"{name} ...", file=sys.stderr, flush=True)
        missed, false, s = describe(conditions[name], runs, overrides)
        print(
            f"== {name}: true {s['true_events']} missed {s['missed']} false {s['false']} "
            f"bias {s['angle_bias_deg']:+.4f} sd {s['angle_sd_deg']:.4f} "
            f"cov95 {s['mass_coverage95']:.3f} rmse {s['mass_rmse_g']:.3f}"
        )
        if args.out:
            Path(args.out).mkdir(parents=True, exist_ok=True)
            missed.to_csv(Path(args.out) / f"{name}_missed.csv", index=False)
            false.to_csv(Path(args.out) / f"{name}_false.csv", index=False)
        if len(missed):
            print(missed.drop(columns=["dataset"]).round(3).to_string(index=False))
        if len(false):
            print(false.drop(columns=["dataset"]).round(3).to_string(index=False))


if __name__ == "__main__":
    main()
