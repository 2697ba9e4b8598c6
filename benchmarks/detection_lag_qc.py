"""The episode detector's onsets with the balance lag declared, estimated from the traces, or
none, and the detection QC's two measures on the bench's family (detection only, no fits).

Per family condition of ``study.traces`` and lag: the onset error in time (s) and angle (deg)
against the traces' truth, and per dataset the lag taken off, the share of events flagged and
the worst run closure (what the QC's thresholds are set against).  One process.
Usage (from the repository root):
    .venv/bin/python benchmarks/detection_lag_qc.py [--datasets ...] [--conditions ...]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from fakirplane.parallel import announce, progress_bar, row_done
from fakirplane.resources import safe_load
from fakirplane.study.detection import bench_runs, trace_conditions, traces_condition

REPO = Path(__file__).resolve().parents[1]
LAGS = ("declared", "estimated", "none")
# CPU seconds per (condition, lag) and dataset, for the announcement: 1.3 s with the lag
# estimated, 0.9 s without, on the two default datasets (the shared machine).
SECONDS_PER_JOB_DATASET = 0.6


def _number(x) -> float:
    """None (no sd: the lag was not estimated) as NaN."""
    return float("nan") if x is None else float(x)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--datasets", nargs="+", default=["dg0.75_bottom", "dg0.2_D2_S14.14"])
    parser.add_argument("--conditions", nargs="+", default=None, help="names; default: all")
    parser.add_argument("--lags", nargs="+", default=list(LAGS), choices=LAGS)
    args = parser.parse_args()
    config = safe_load((REPO / "config/config.yaml").read_text(encoding="utf-8"))
    conditions = trace_conditions(config["study"]["traces"])
    runs = bench_runs(REPO / "config/bench/paper.yaml", only=set(args.datasets))
    family = {
        k: c
        for k, c in conditions.items()
        if c.get("family") and (args.conditions is None or k in args.conditions)
    }
    print(
        f"{'condition':30} {'lag':9} {'matched':>7} {'dt bias s':>9} {'dt sd s':>7} "
        f"{'bias deg':>9} {'sd deg':>7}  per dataset: lag s (sd), flagged share, worst closure"
    )
    jobs = [(name, c, lag) for name, c in family.items() for lag in args.lags]
    announce(len(jobs), "condition-lag pair", SECONDS_PER_JOB_DATASET * len(args.datasets))
    bar = progress_bar(len(jobs), "detection lag and QC", "condition")
    for name, c, lag in jobs:
        _, matched, _, _ = traces_condition(
            runs, c["traces"], c["detection"], family=c["family"], lag=lag
        )
        ok = matched[matched["status"] == "matched"]
        dt = (ok["time_s"] - ok["true_time_s"]).to_numpy(float)
        da = (ok["angle_deg"] - ok["true_angle_deg"]).to_numpy(float)
        own = matched.groupby("dataset", sort=False).first()
        per = "; ".join(
            f"{r.lag_s:.3f} ({_number(r.lag_sd_s):.3f}), "
            f"{r.qc_flagged_share:.3f}, {r.qc_worst_closure:.4f}"
            for r in own.itertuples()
        )
        row_done(
            bar,
            f"{name:30} {lag:9} {len(ok):7d} {np.mean(dt):+9.3f} {np.std(dt, ddof=1):7.3f} "
            f"{np.mean(da):+9.4f} {np.std(da, ddof=1):7.4f}  {per}",
        )
    bar.close()


if __name__ == "__main__":
    main()
