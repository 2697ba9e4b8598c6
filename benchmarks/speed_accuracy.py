"""Speed against accuracy of the uncertainty methods: run the study and print its tables.

    .venv/bin/python benchmarks/speed_accuracy.py            # the default size (config study:)
    .venv/bin/python benchmarks/speed_accuracy.py --replicates 20 --cores 4
    .venv/bin/python benchmarks/speed_accuracy.py --redraw   # the figure only, from the table

This is the workflow target `snakemake study`, forced to rerun (the committed
results/benchmarks/ files would otherwise be up to date); it rewrites
results/benchmarks/speed_accuracy.{csv,pdf,png} and results/benchmarks/joint_vs_two_stage.csv.
The seconds_per_dataset column is a measurement and changes from run to run; every other
number depends only on the configured seed and sizes.  --redraw draws
results/benchmarks/speed_accuracy.{pdf,png} and speed_accuracy_figure.csv again from the committed
speed_accuracy.csv without running the study, with the function the study's gather uses.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd

ROOT = Path(__file__).resolve().parent.parent
SHOWN = ["method", "setting", "default", "parameter", "seconds_per_dataset", "bias", "rmse"]
SHOWN += ["coverage95", "ci_width", "n_replicates"]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--cores", type=int, default=2, help="cores for Snakemake (default 2)")
    parser.add_argument(
        "--replicates", type=int, help="replicates of the fast methods (default: config)"
    )
    parser.add_argument(
        "--redraw", action="store_true", help="redraw the figure from the committed table only"
    )
    args = parser.parse_args(argv)
    if args.redraw:
        from fakirplane.report.study_figure import write_speed_accuracy_figure

        out = ROOT / "results/benchmarks"
        write_speed_accuracy_figure(
            out / "speed_accuracy.csv",
            out / "speed_accuracy.pdf",
            out / "speed_accuracy.png",
            out / "speed_accuracy_figure.csv",
        )
        print(f"redrew {out / 'speed_accuracy.pdf'}, .png and speed_accuracy_figure.csv")
        return 0
    command = [sys.executable, "-m", "snakemake", "study", "--cores", str(args.cores)]
    command += ["--forcerun", "study_chunk", "--quiet", "rules"]
    if args.replicates:
        command += ["--config", f"study={{n_replicates: {args.replicates}}}"]
    started = time.perf_counter()
    status = subprocess.run(command, cwd=ROOT).returncode
    wall = time.perf_counter() - started
    if status:
        return status
    table = pd.read_csv(ROOT / "results/benchmarks/speed_accuracy.csv")
    joint = pd.read_csv(ROOT / "results/benchmarks/joint_vs_two_stage.csv")
    with pd.option_context("display.width", 160, "display.max_columns", 20):
        print(table[SHOWN].to_string(index=False, float_format=lambda v: f"{v:.4g}"))
        print()
        slope = table[table["parameter"] == "collapse_slope"]
        print(
            slope[["method", "setting", "crlb_sd", "efficiency_crlb", "n_replicates"]].to_string(
                index=False, float_format=lambda v: f"{v:.3g}"
            )
        )
        print()
        print(joint.iloc[:, :5].to_string(index=False, float_format=lambda v: f"{v:.4g}"))
    print(f"\nwall time: {wall:.0f} s on {args.cores} cores")
    return 0


if __name__ == "__main__":
    sys.exit(main())
