"""The measurements behind the influence thresholds (docs/uncertainty.md, "Influence"):

- planes: the collapse drawn from its own fitted model (y = slope x + offsets + errors, with the
  first-stage covariance, x, tau and rho of a design), --draws times; for each draw the largest
  |leave-one-plane-out change| in sds of the refit, and the share of draws above each candidate
  threshold.  Two designs: the bundled build (its results/series/*/fits.json: build it first)
  and one replicate of three grain sizes drawn about config/bench/paper.yaml (6 fakir planes,
  tau 0.013, rho 0.5, slope 5.5);
- points: the largest |influence| of a point on its curve's theta1 in every series of
  --replicates bench replicates of three grain sizes, and of the bundled build's points tables.

Usage (from the repository root, after the bundled build):
    .venv/bin/python benchmarks/influence_thresholds.py [--draws 200] [--replicates 10]
"""

from __future__ import annotations

import argparse
import glob
import json
from pathlib import Path

import numpy as np
import pandas as pd

from fakirplane.parallel import announce, progress_bar
from fakirplane.resources import safe_load

ROOT = Path(__file__).resolve().parents[1]
CANDIDATES_SD = (1.5, 2.0, 2.5, 3.0)
# CPU seconds, for the announcement: a draw of the collapse with its leave-one-plane-out refits
# (0.76 s on the bundled design, 0.32 s on the small one) and a bench replicate of three grain
# sizes with its series' influence (0.55 s), 5 draws of each and one replicate, shared machine.
SECONDS_PER_DRAW = 0.55
SECONDS_PER_REPLICATE = 0.6


def null_maxima(keys, x, cov, slope, tau, rho, draws, seed, description) -> np.ndarray:
    """The largest |change| of each draw of the collapse from its model."""
    from fakirplane.science.collapse.gls import _same_plane, collapse_gls
    from fakirplane.science.collapse.influence import leave_one_plane_out

    planes = [str(k[0]) for k in keys]
    model = cov + tau**2 * (np.eye(len(x)) + rho * _same_plane(planes))
    chol = np.linalg.cholesky(model)
    rng = np.random.default_rng(seed)

    def fit(x_, y_, cov_, planes_):
        return collapse_gls(x_, y_, cov_, planes_, "correlated", "hksj")

    maxima = []
    with progress_bar(draws, description, "draw") as bar:
        for _ in range(draws):
            y = slope * x + chol @ rng.standard_normal(len(x))
            entries = leave_one_plane_out(fit, x, y, cov, planes)
            maxima.append(max(abs(e["slope_change_sd"]) for e in entries))
            bar.update()
    return np.array(maxima)


def replicate_planes(seed: int):
    from fakirplane.science.likelihood.censoring import run_ends
    from fakirplane.science.likelihood.series import plane_data
    from fakirplane.science.thickness.weighings import thickness_points
    from fakirplane.study import replicates

    calibration = safe_load((ROOT / "config/bench/paper.yaml").read_text())
    truth = replicates.replicate_truth(calibration, 3, seed)
    datasets, _ = replicates.simulate_replicate(truth)
    return [
        plane_data(d, ds.metadata, thickness_points(ds), run_ends(ds))
        for d, ds in sorted(datasets.items())
    ]


def planes_report(draws: int) -> None:
    from fakirplane import analysis
    from fakirplane.science.collapse.gls import collapse_gls
    from fakirplane.science.likelihood.series import collapse_inputs, fit_likelihood

    bundles = [
        json.loads(Path(p).read_text()) for p in sorted(glob.glob("results/series/*/fits.json"))
    ]
    keys, x, y, cov = analysis.collapse_inputs(bundles)
    fitted = collapse_gls(x, y, cov, [k[0] for k in keys], "correlated", "hksj")
    bundled = null_maxima(
        keys, x, cov, fitted["slope"], fitted["tau"], fitted["rho"], draws, 7, "bundled design"
    )
    keys, x, _, cov = collapse_inputs(fit_likelihood(replicate_planes(20121212)))
    small = null_maxima(keys, x, cov, 5.5, 0.013, 0.5, draws, 8, "small design")
    print(f"planes: share of {draws} draws with some plane above the threshold")
    print("| threshold | bundled design | small design |")
    for t in CANDIDATES_SD:
        print(f"| {t:g} sd | {np.mean(bundled > t):.3f} | {np.mean(small > t):.3f} |")


def points_report(replicates: int) -> None:
    from fakirplane.science.likelihood.influence import term_influence
    from fakirplane.science.likelihood.series import fit_likelihood

    maxima = []
    with progress_bar(replicates, "points", "replicate") as bar:
        for i in range(replicates):
            for fit in fit_likelihood(replicate_planes(1000 + i)):
                maxima.append(float(np.nanmax(np.abs(term_influence(fit)))))
            bar.update()
    bundled = [
        float(pd.read_csv(p)["theta1_influence_sd"].abs().max())
        for p in sorted(glob.glob("results/series/*/points.csv"))
    ]
    print(
        f"points: largest |influence| of a series, {len(maxima)} bench series: max "
        f"{max(maxima):.2f}, median {np.median(maxima):.2f}; {len(bundled)} bundled series: max "
        f"{max(bundled):.2f}"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--draws", type=int, default=200)
    parser.add_argument("--replicates", type=int, default=10)
    args = parser.parse_args()
    announce(2 * args.draws, "collapse draw", SECONDS_PER_DRAW)
    announce(args.replicates, "bench replicate", SECONDS_PER_REPLICATE)
    planes_report(args.draws)
    points_report(args.replicates)


if __name__ == "__main__":
    main()
