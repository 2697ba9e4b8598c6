"""The detectors on the bench's family of traces, detection only (no fits): per condition of
``study.traces`` that draws a family member (``family:``), the missed and false events, the
onset error and the masses' coverage, on a few of the calibration's datasets.

The trade (``snakemake study``, rule ``detection_condition``) scores the same conditions on
all 21 datasets and fits them too; this is its quick look, one process.
Usage (from the repository root):
    .venv/bin/python benchmarks/detection_family.py [--datasets ...] [--conditions ...]
        [--set episode_setting=value ...]
"""

from __future__ import annotations

import argparse
from pathlib import Path

from fakirplane.parallel import announce, progress_bar, row_done
from fakirplane.resources import safe_load
from fakirplane.study.detection import (
    bench_runs,
    detection_scores,
    trace_conditions,
    traces_condition,
)

REPO = Path(__file__).resolve().parents[1]
# CPU seconds per condition and dataset, for the announcement: 1.0-1.8 s per condition on the
# two default datasets after the first (which takes up to 4 s), on the shared machine.
SECONDS_PER_CONDITION_DATASET = 0.8


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--datasets", nargs="+", default=["dg0.75_bottom", "dg0.2_D2_S14.14"])
    parser.add_argument("--conditions", nargs="+", default=None, help="names; default: all")
    parser.add_argument("--set", nargs="*", default=[], help="episode setting=value")
    args = parser.parse_args()
    overrides = {k: float(v) for k, v in (x.split("=") for x in args.set)}
    config = safe_load((REPO / "config/config.yaml").read_text(encoding="utf-8"))
    conditions = trace_conditions(config["study"]["traces"])
    runs = bench_runs(REPO / "config/bench/paper.yaml", only=set(args.datasets))
    print(
        f"{'condition':34} {'true':>5} {'missed':>6} {'false':>5} {'bias deg':>9} "
        f"{'sd deg':>7} {'cov95':>6} {'rmse g':>7}"
    )
    family = {
        k: c
        for k, c in conditions.items()
        if c.get("family") and (args.conditions is None or k in args.conditions)
    }
    announce(len(family), "condition", SECONDS_PER_CONDITION_DATASET * len(args.datasets))
    with progress_bar(len(family), "detection family", "condition") as bar:
        for name, c in family.items():
            detection = dict(c["detection"] or {})
            if overrides and detection.get("method", "episodes") == "episodes":
                detection["episodes"] = {**dict(detection.get("episodes") or {}), **overrides}
            _, matched, _, _ = traces_condition(runs, c["traces"], detection, family=c["family"])
            s = detection_scores(matched)
            row_done(
                bar,
                f"{name:34} {s['true_events']:5d} {s['missed']:6d} {s['false']:5d} "
                f"{s['angle_bias_deg']:+9.4f} {s['angle_sd_deg']:7.4f} "
                f"{s['mass_coverage95']:6.3f} {s['mass_rmse_g']:7.3f}",
            )


if __name__ == "__main__":
    main()
