"""The cost of the likelihood's mixture on the bundled logs, in one process, the mixture per
point against the curves' terms alone, interleaved repeat by repeat so that both meet the same
machine load:

- the likelihood alone: every series of the 21 bundled datasets, from their points;
- the fits stage: what the workflow's fits jobs do for every series (``analysis.fit_series``
  with the configured options: thickness, mass balance, the likelihood, the paper's
  least-squares fits with their profile intervals beside it, both laws compared).

Prints the medians of the wall and CPU seconds of each and their ratios (CPU: the figure that a
loaded machine leaves comparable).

Usage (from the repository root):
    .venv/bin/python benchmarks/contamination_speed.py [--repeats 3]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

from fakirplane.resources import safe_load

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))
sys.path.insert(0, str(ROOT / "benchmarks"))

from likelihood_speed import bundled_planes  # noqa: E402


def fits_stage():
    """A function running the fits jobs' work of every bundled series, mixture on or off."""
    from fakirplane.analysis import fit_series
    from fakirplane.io.logs import discover, load_dataset

    config = safe_load((ROOT / "config/config.yaml").read_text())
    catalog = discover(str(ROOT / config["raw_data"]))
    u = config["uncertainty"]
    options = dict(method=u["method"], seed=u["seed"], n_boot=u["n_boot"], steps=u["emcee_steps"])
    jobs = []
    for series in catalog.series:
        groups = catalog.series_groups(series)
        ids = [d for g in groups.values() for d in g["datasets"]]
        jobs.append((groups, {d: load_dataset(catalog.entries[d].folder) for d in ids}))
    balance = config["mass_balance"]

    def run(mixture: bool) -> None:
        for groups, datasets in jobs:
            fit_series(
                groups,
                datasets,
                balance["warn_fraction"],
                balance["error_fraction"],
                law=config["law"],
                contamination=mixture,
                **options,
            )

    return run


def likelihood_alone():
    from fakirplane.science.likelihood.series import fit_series_ml

    planes, law = bundled_planes()

    def run(mixture: bool) -> None:
        for series in planes:
            fit_series_ml(series, law=law, contamination=mixture)

    return run


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    for name, make in (("likelihood alone", likelihood_alone), ("fits stage", fits_stage)):
        run = make()
        seconds = {m: {"wall": [], "cpu": []} for m in (False, True)}
        for _ in range(args.repeats):
            for mixture in (False, True):
                wall, cpu = time.perf_counter(), time.process_time()
                run(mixture)
                seconds[mixture]["wall"].append(time.perf_counter() - wall)
                seconds[mixture]["cpu"].append(time.process_time() - cpu)
        for clock in ("wall", "cpu"):
            without = statistics.median(seconds[False][clock])
            with_ = statistics.median(seconds[True][clock])
            print(
                f"{name}, {clock}: curves' terms alone {without:.2f} s, with the mixture "
                f"{with_:.2f} s (x{with_ / without:.2f}; medians of {args.repeats})"
            )


if __name__ == "__main__":
    main()
