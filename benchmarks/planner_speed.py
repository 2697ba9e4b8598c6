"""Speed of the planner's fast answer: the expected Fisher information of a design and the
precision it predicts (every parameter, the slope, h_c), per design, from nothing cached.

    .venv/bin/python benchmarks/planner_speed.py              # 7 repeats per design
    .venv/bin/python benchmarks/planner_speed.py --repeats 15

Designs: the bundled one (7 grain sizes x 3 planes, 16 runs, 24 for the two finest), the study's
replicate (3 grain sizes x 3 planes, 16 runs) and the tests' smallest (one grain size, the plane
without nails and one fakir plane, 8 runs).  Priors: results/priors.json where it was built,
else the bench calibration's curves (config/bench/paper.yaml) with slope 5.5 and tau 0.013.
Prints the median wall and CPU time of one fast answer per design (target: 1 s), and the time of
a whole plan (the fast answer of every candidate design it ranks).
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

from fakirplane.resources import safe_load

ROOT = Path(__file__).resolve().parent.parent
PLANES = [{"nail_diameter_mm": 2.0, "nail_spacing_mm": s} for s in (14.1421, 7.0711)]
DESIGNS = {
    "bundled (21 datasets)": {
        "grain_diameters_mm": [0.13, 0.2, 0.33, 0.5, 0.75, 1.0, 1.2],
        "planes": PLANES,
        "runs_per_dataset": 16,
        "runs_by_grain": [{"grain_diameter_mm": g, "runs": 24} for g in (0.13, 0.2)],
    },
    "study replicate (9 datasets)": {
        "grain_diameters_mm": [0.36, 0.6, 0.95],
        "planes": PLANES,
        "runs_per_dataset": 16,
    },
    "smallest (2 datasets)": {
        "grain_diameters_mm": [0.75],
        "planes": PLANES[1:],
        "runs_per_dataset": 8,
    },
}


def joint_fit() -> tuple[dict, str]:
    """The priors' source: the built results/priors.json, or one made of the bench
    calibration."""
    path = ROOT / "results/priors.json"
    if path.is_file():
        return json.loads(path.read_text()), str(path.relative_to(ROOT))
    from fakirplane.study.design import fitted_of_calibration

    calibration = safe_load((ROOT / "config/bench/paper.yaml").read_text())
    return fitted_of_calibration(calibration, 5.5, 0.013), "config/bench/paper.yaml"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--repeats", type=int, default=7, help="fast answers per design")
    args = parser.parse_args(argv)

    from fakirplane import bench
    from fakirplane.study.design import check_design
    from fakirplane.study.information import InformationCache, design_information, precision
    from fakirplane.study.planning import plan

    joint, source = joint_fit()
    print(f"priors: {source}; {args.repeats} repeats per design, nothing cached between them\n")
    print(f"{'design':<30}{'wall median':>12}{'range':>16}{'CPU median':>12}{'whole plan':>12}")
    worst = 0.0
    for name, raw in DESIGNS.items():
        design = check_design(raw, bench.DEFAULTS, joint)
        walls, cpus = [], []
        for _ in range(args.repeats):
            wall, cpu = time.perf_counter(), time.process_time()
            precision(design_information(design, InformationCache(20140110)))
            walls.append(time.perf_counter() - wall)
            cpus.append(time.process_time() - cpu)
        started = time.perf_counter()
        plan(design, 20140110)
        whole = time.perf_counter() - started
        median = statistics.median(walls)
        worst = max(worst, median)
        print(
            f"{name:<30}{median:>11.2f}s{min(walls):>8.2f}-{max(walls):.2f} s"
            f"{statistics.median(cpus):>11.2f}s{whole:>11.1f}s"
        )
    verdict = "met" if worst <= 1.0 else "MISSED"
    print(f"\nfast answer <= 1 s per design: {verdict} (slowest median {worst:.2f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
