"""Pipeline speed, measured: clean build (no PDF), no-op rerun, rerun after one added dataset.

Prints the median and range over several runs, and which jobs the added dataset triggered.
Run from the repository root:  .venv/bin/python benchmarks/pipeline_speed.py [--repeats 3]
"""

from __future__ import annotations

import argparse
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
COPIED = ["Snakefile", "workflow", "config", "raw_data", "manuscript", "profiles", "src"]
SNAKEMAKE = str(Path(sys.executable).with_name("snakemake"))


def snakemake(work: Path, *args: str) -> tuple[float, str]:
    start = time.perf_counter()
    proc = subprocess.run(
        [SNAKEMAKE, "--cores", "2", "--config", "manuscript=false", *args],
        cwd=work,
        capture_output=True,
        text=True,
    )
    elapsed = time.perf_counter() - start
    if proc.returncode != 0:
        sys.exit(f"snakemake failed in {work}:\n{proc.stderr[-3000:]}")
    return elapsed, proc.stdout + proc.stderr


def job_counts(log: str) -> dict[str, int]:
    counts, in_table = {}, False
    for line in log.splitlines():
        if re.match(r"^job\s+count", line.strip()):
            in_table = True
            continue
        match = re.match(r"^(\S+)\s+(\d+)$", line.strip())
        if in_table and match:
            if match.group(1) == "total":
                break
            counts[match.group(1)] = int(match.group(2))
    return counts


def add_dataset(work: Path) -> str:
    """Write one new bench dataset (a grain size not in the bundled set, no nails)."""
    sys.path.insert(0, str(REPO / "src"))
    import yaml

    from fakirplane import bench

    paper = yaml.safe_load((work / "config/bench/paper.yaml").read_text())
    grain = {
        "grain_diameter_mm": 0.6,
        "start": {"theta1_deg": 24.0, "theta2_deg": 50.0, "lambda_mm": 0.6},
        "stop": {"theta1_deg": 22.0, "theta2_deg": 49.0, "lambda_mm": 0.6},
    }
    config = {
        "seed": 11,
        "defaults": paper["defaults"],
        "planes": {"bottom": {"nail_diameter_mm": None, "nail_spacing_mm": None}},
        "grains": [grain],
    }
    ((dataset_id, params, seed),) = bench.expand_config(config)
    metadata, events, truth = bench.simulate_dataset(params, seed)
    bench.write_dataset(work / "raw_data" / dataset_id, metadata, events, truth)
    return dataset_id


def summary(name: str, values: list[float], target: float) -> str:
    med = statistics.median(values)
    verdict = "meets" if med <= target else "misses"
    return (
        f"{name:<28} median {med:6.2f} s  (min {min(values):6.2f}, max {max(values):6.2f}, "
        f"n={len(values)})  target <= {target:g} s: {verdict}"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    clean, noop, added = [], [], []
    jobs = {}
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp) / "w"
        work.mkdir()
        for name in COPIED:
            src = REPO / name
            if src.is_dir():
                shutil.copytree(src, work / name, ignore=shutil.ignore_patterns("__pycache__"))
            else:
                shutil.copy2(src, work / name)
        for _ in range(args.repeats):
            for leftover in ("results", ".snakemake", "logs"):
                shutil.rmtree(work / leftover, ignore_errors=True)
            shutil.rmtree(work / "raw_data" / "dg0.6_bottom", ignore_errors=True)
            seconds, _ = snakemake(work)
            clean.append(seconds)
            seconds, _ = snakemake(work)
            noop.append(seconds)
            new_id = add_dataset(work)
            seconds, log = snakemake(work)
            added.append(seconds)
            jobs = job_counts(log)
    print(summary("clean build (no PDF)", clean, 15))
    print(summary("no-op rerun", noop, 2))
    print(summary(f"one dataset added ({new_id})", added, 6))
    print("jobs run after adding it:", ", ".join(f"{k} {v}" for k, v in sorted(jobs.items())))


if __name__ == "__main__":
    main()
