"""What lmfit would cost the pipeline: its import, one curve fit and one profile, against the
project's solver (``science.curves.least_squares``, ``science.curves.intervals.ci_profile``).

CPU time (``time.process_time``: on a shared machine, wall time measures the neighbours), as
medians: each import in --imports fresh interpreters (after numpy and scipy.optimize, which a
fits job imports anyway), each fit --fits times and each profile --profiles times, on both
curves of one bundled plane without nails, from the same start, lmfit with its defaults
(finite differences; the F-test profile at chi2 / dof, as the project's without a known sigma).
tests/test_lmfit_reference.py checks that the two agree.

Usage (from the repository root, with the dev extra installed):
    .venv/bin/python benchmarks/lmfit_cost.py [--dataset dg0.75_bottom]
"""

from __future__ import annotations

import argparse
import math
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
AFTER = "import numpy, scipy.optimize"


def import_cpu_s(module: str, repeats: int) -> float:
    code = f"import time; {AFTER}; t = time.process_time(); import {module}; "
    code += "print(time.process_time() - t)"
    runs = [
        float(subprocess.run([sys.executable, "-c", code], capture_output=True, text=True).stdout)
        for _ in range(repeats)
    ]
    return statistics.median(runs)


def median_cpu_s(call, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        start = time.process_time()
        call()
        times.append(time.process_time() - start)
    return statistics.median(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--dataset", default="dg0.75_bottom")
    parser.add_argument("--imports", type=int, default=9)
    parser.add_argument("--fits", type=int, default=41)
    parser.add_argument("--profiles", type=int, default=7)
    args = parser.parse_args()

    lmfit_s = import_cpu_s("lmfit", args.imports)
    ours_s = import_cpu_s("fakirplane.science.curves.least_squares", args.imports)
    print(f"import (CPU s, median of {args.imports}): lmfit {lmfit_s:.3f}, project {ours_s:.3f}")

    import lmfit

    from fakirplane.io.logs import load_dataset
    from fakirplane.science import law
    from fakirplane.science.curves import fits, intervals
    from fakirplane.science.curves.least_squares import CurveData, fit_curve, law_parameters
    from fakirplane.science.thickness.weighings import thickness_points

    points = thickness_points(load_dataset(ROOT / "raw_data" / args.dataset))
    for curve in ("start", "stop"):
        sel = points[points["curve"] == curve]
        data = CurveData(
            sel["h_mm"].to_numpy(float), sel["angle_deg"].to_numpy(float), "hyperbolic"
        )
        start = fits.start_values(data.angle, data.h, data.law)
        ours = law_parameters(start["theta1_deg"], start["theta2_deg"], start["lambda_mm"])
        theirs = lmfit.Parameters()
        for p in ours.values():
            theirs.add(p.name, value=p.value, min=p.lower, max=p.upper)

        def angle_residual(params, data=data):
            t1, t2, log_lam = (
                params[k].value for k in ("theta1_deg", "theta2_deg", "log_lambda_mm")
            )
            return data.angle - law.theta_from_h(data.h, t1, t2, math.exp(log_lam), data.law)

        optimum = fit_curve(ours, data)
        dof = data.h.size - optimum.n_free
        minimizer = lmfit.Minimizer(angle_residual, theirs)
        best = minimizer.minimize(method="leastsq")
        fit_ours = median_cpu_s(lambda: fit_curve(ours, data), args.fits)  # noqa: B023
        fit_theirs = median_cpu_s(lambda: lmfit.minimize(angle_residual, theirs), args.fits)  # noqa: B023
        prof_ours = median_cpu_s(
            lambda: intervals.ci_profile(data, optimum, optimum.free, dof),  # noqa: B023
            args.profiles,
        )
        prof_theirs = median_cpu_s(
            lambda: lmfit.conf_interval(minimizer, best, sigmas=[0.95]),  # noqa: B023
            args.profiles,
        )
        print(
            f"{args.dataset} {curve} ({data.h.size} points), CPU ms: fit {fit_ours * 1e3:.2f} "
            f"(project) / {fit_theirs * 1e3:.2f} (lmfit), profile of 3 parameters "
            f"{prof_ours * 1e3:.0f} / {prof_theirs * 1e3:.0f}"
        )


if __name__ == "__main__":
    main()
