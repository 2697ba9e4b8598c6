"""The speed of every layer of the likelihood, against the plain one-process script of the same
run (medians of --repeats, default 5):

- the likelihood of the 21 bundled datasets (every series, from their points, in one process);
- one checked replicate of the bundled design (simulate through the raw format, then fit and
  collapse, as ``plan --check`` does);
- ``python -m fakirplane plan --scenario paper --check 10`` as a process (wall);
- the plain one-process script (``pipeline_speed.ONE_PROCESS_SCRIPT``: read the 21 logs, fit
  every curve by least squares, collapse), its work after the imports;
- with --full, once: ``plan --scenario paper`` as configured (200 checked replicates).

Each figure is printed with its ratio to the plain script and the target.

Usage (from the repository root):
    .venv/bin/python benchmarks/likelihood_speed.py [--repeats 5] [--full]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))

from pipeline_speed import one_process  # noqa: E402

# (what, target as a ratio to the plain script's work, or seconds for the configured plan)
RATIO_TARGETS = {"likelihood of the bundled data": 0.5, "plan --check 10": 8.0}
CONFIGURED_PLAN_TARGET_S = 180.0


def fitted_priors(tmp: Path) -> Path:
    """results/priors.json where built, else the bench calibration's values as one."""
    built = ROOT / "results/priors.json"
    if built.is_file():
        return built
    from fakirplane.resources import safe_load
    from fakirplane.study.design import fitted_of_calibration

    calibration = safe_load((ROOT / "config/bench/paper.yaml").read_text())
    path = tmp / "priors.json"
    path.write_text(json.dumps(fitted_of_calibration(calibration, 5.5, 0.013)))
    return path


def bundled_planes():
    """The likelihood's inputs of every bundled series, read as the workflow reads them."""
    from fakirplane import analysis
    from fakirplane.io.logs import discover, load_dataset
    from fakirplane.resources import safe_load
    from fakirplane.science.likelihood.censoring import run_ends, with_run_ends
    from fakirplane.science.thickness.weighings import mass_balance, thickness_points

    config = safe_load((ROOT / "config/config.yaml").read_text())
    catalog = discover(str(ROOT / config["raw_data"]))
    out = []
    for series in catalog.series:
        groups = catalog.series_groups(series)
        ids = [d for g in groups.values() for d in g["datasets"]]
        datasets = {d: load_dataset(catalog.entries[d].folder) for d in ids}
        qc = [with_run_ends(mass_balance(datasets[d]), run_ends(datasets[d])) for d in ids]
        import pandas as pd

        points = pd.concat([thickness_points(datasets[d]) for d in ids], ignore_index=True)
        metadata = {d: datasets[d].metadata for d in ids}
        qc_all = pd.concat(qc, ignore_index=True)
        out.append(analysis.series_planes(groups, metadata, points, qc_all, "stated"))
    return out, config["law"]


def time_likelihood(repeats: int) -> tuple[list[float], float]:
    from fakirplane.science.likelihood.series import collapse_inputs, fit_series_ml

    planes, law = bundled_planes()
    times, slope = [], None
    for _ in range(repeats):
        started = time.perf_counter()
        fits = [fit_series_ml(p, law=law) for p in planes]
        times.append(time.perf_counter() - started)
        slope = collapse_inputs(fits)
    return times, len(slope[0])


def time_replicate(repeats: int, priors: Path) -> list[float]:
    from fakirplane import bench
    from fakirplane.resources import safe_load
    from fakirplane.study.design import check_design
    from fakirplane.study.design_check import check_replicate

    config = safe_load((ROOT / "config/config.yaml").read_text())
    scenario = dict(config["planning"]["scenarios"]["paper"])
    design = check_design(scenario, bench.DEFAULTS, json.loads(priors.read_text()))
    check_replicate(design, 0, 1)  # imports and caches out of the timing
    times = []
    for replicate in range(1, repeats + 1):
        started = time.perf_counter()
        check_replicate(design, replicate, 1)
        times.append(time.perf_counter() - started)
    return times


def time_plan(priors: Path, *extra: str) -> float:
    command = [sys.executable, "-m", "fakirplane", "plan", "--scenario", "paper"]
    command += ["--fitted", str(priors), "--quiet", *extra]
    started = time.perf_counter()
    subprocess.run(command, cwd=ROOT, check=True, capture_output=True)
    return time.perf_counter() - started


def line(name: str, values: list[float], plain: float, target: float | None) -> str:
    med = statistics.median(values)
    ratio = med / plain
    text = f"{name:<34}{med:8.2f} s {min(values):7.2f}-{max(values):<7.2f}{ratio:8.2f}x"
    if target is not None:
        text += f"   <= {target:g}x: {'met' if ratio <= target else 'MISSED'}"
    return text


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--full", action="store_true", help="also the configured plan (minutes)")
    args = parser.parse_args(argv)
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # as the command line and Snakemake

    print(
        f"{platform.node()}: {os.cpu_count()} cores, load average "
        f"{', '.join(f'{x:.1f}' for x in os.getloadavg())}; Python {platform.python_version()}; "
        f"medians of {args.repeats}",
        flush=True,
    )
    with tempfile.TemporaryDirectory() as tmp:
        priors = fitted_priors(Path(tmp))
        plain = [one_process(ROOT)[1] for _ in range(args.repeats)]
        like, n_points = time_likelihood(args.repeats)
        replicate = time_replicate(args.repeats, priors)
        plan10 = [time_plan(priors, "--check", "10") for _ in range(args.repeats)]
        configured = [time_plan(priors)] if args.full else []
    base = statistics.median(plain)
    print(f"\n{'what':<34}{'median':>10} {'range':<15}{'ratio':>9}")
    print(line("plain one-process script (work)", plain, base, None))
    name = "likelihood of the bundled data"
    print(line(name, like, base, RATIO_TARGETS[name]))
    print(line("one checked replicate", replicate, base, None))
    print(line("plan --check 10 (process)", plan10, base, RATIO_TARGETS["plan --check 10"]))
    if configured:
        met = configured[0] <= CONFIGURED_PLAN_TARGET_S
        print(
            f"{'plan --scenario paper (200 checked)':<34}{configured[0]:8.1f} s"
            f"   <= {CONFIGURED_PLAN_TARGET_S:g} s: {'met' if met else 'MISSED'}"
        )
    print(f"\n({n_points} collapse points from the likelihood)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
