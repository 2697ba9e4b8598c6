"""The per-plane fits on logs with outlying releases, one piece of the likelihood switched at a time
on the same replicates.

Each replicate of a study design (``config.yaml`` ``study: designs``) is simulated once and
analysed as the study does (``study.estimators.run_estimators``: the reported likelihood's
records), once per arm:

- ``one_sided``: every contaminated component one-sided (a stop point's offset only above the
  stopping curve), as the likelihood had it before stop points were given a two-sided one;
- ``two_sided``: the reported likelihood (a stop point's contaminated offset on either side of
  its curve, ``likelihood.contamination``);
- ``start_two_sided``: the start points' contaminated component two-sided too (a late trigger
  as likely as an early one), a trial: the trigger scatter's own heavy tails are symmetric;
- ``oracle_drop``: ``one_sided`` with the stop points of the bench's outlying releases left out
  of the likelihood (their start points kept; the bench's truth picks them): what those stop
  points alone do to the fits;
- ``no_mixture``: no contamination component at all;
- ``share_bound_0.2``: ``one_sided`` with the share bounded by 0.2 instead of 0.5;
- ``no_sigma_floor``: ``one_sided`` without the floor of sigma at the angle reading.

Prints, per arm, parameter and curve: bias with its standard error, the coverage of the
reported 95 % interval with its exact (Clopper-Pearson) interval, and the MSE ratio of the
``--reference`` arm to this one on the same estimates (this arm's efficiency relative to it).
Also, on the bench's truth: which side of the true stopping curve the outlying releases' stop
points lie (``--sides``, no fits).

Usage (from the repository root):
    .venv/bin/python benchmarks/outlier_stop_bias.py [--design small_outliers_cap]
        [--replicates 60] [--first 0] [--arms one_sided,two_sided] [--reference one_sided]
        [--out rows.csv] [--sides]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import pandas as pd

from fakirplane import analysis
from fakirplane.parallel import announce, progress_bar
from fakirplane.resources import safe_load
from fakirplane.science.law import theta_from_h
from fakirplane.science.likelihood import contamination as mix_mod
from fakirplane.science.likelihood import terms as likelihood_terms
from fakirplane.science.stats import Z95
from fakirplane.study import estimators
from fakirplane.study.designs import resolve_designs
from fakirplane.study.replicates import replicate_truth, simulate_replicate
from fakirplane.words import noun_for, plural

REPO = Path(__file__).resolve().parents[1]
ARMS = (
    "one_sided",
    "two_sided",
    "start_two_sided",
    "oracle_drop",
    "no_mixture",
    "share_bound_0.2",
    "no_sigma_floor",
)
PARAMETERS = ("theta1_deg", "theta2_deg", "lambda_mm", "theta1_fakir_deg", "collapse_slope")
REAL = {
    "two_sided": likelihood_terms.TWO_SIDED_TERMS,
    "series_planes": analysis.series_planes,
    "share_bounds": mix_mod.SHARE_BOUNDS,
    "simulate": estimators.simulate_replicate,
    "sigma_floor": likelihood_terms._resolution_floor_deg,
}
# Seconds of one arm on one replicate of a small design (measured on the wall clock: 60
# replicates of small_outliers_cap, 3 arms, about 4 min); tilt_limit's take about twice as long.
SECONDS_PER_FIT = 1.4
OUTLIERS: dict = {}  # the current replicate's outlying releases: dataset -> {(run, avalanche)}


def _remembering_simulate(truth):
    """``simulate_replicate`` that keeps the outlying releases of its truths (OUTLIERS)."""
    datasets, truths = REAL["simulate"](truth)
    OUTLIERS.clear()
    for did, t in truths.items():
        rows = t.get("contamination", {}).get("rows", [])
        OUTLIERS[did] = {(int(r), int(a)) for r, a, kind in rows if kind == "outlier"}
    return datasets, truths


def _without_outlier_stops(*args, **kwargs):
    """``analysis.series_planes`` whose planes' points leave out the stop points of the
    outlying releases (each study plane is one dataset)."""
    planes = REAL["series_planes"](*args, **kwargs)
    for p in planes:
        pts = p.points
        keys = zip(pts["run"].astype(int), pts["avalanche"].astype(int), strict=True)
        outlying = np.array([k in OUTLIERS.get(p.plane, ()) for k in keys], dtype=bool)
        p.points = pts[~(outlying & (pts["curve"] == "stop").to_numpy())]
    return planes


def _tiny_floor(*args):
    """The sigma floor at 1e-6 deg instead of the angle reading's (no floor in effect)."""
    return np.full_like(REAL["sigma_floor"](*args), 1e-6)


def _set_arm(arm: str) -> None:
    """The likelihood's pieces as ``arm`` has them (module doc)."""
    likelihood_terms.TWO_SIDED_TERMS = {
        "two_sided": REAL["two_sided"],
        "start_two_sided": (likelihood_terms.Term.START, *REAL["two_sided"]),
    }.get(arm, ())
    analysis.series_planes = (
        _without_outlier_stops if arm == "oracle_drop" else REAL["series_planes"]
    )
    mix_mod.SHARE_BOUNDS = (0.0, 0.2) if arm == "share_bound_0.2" else REAL["share_bounds"]
    likelihood_terms._resolution_floor_deg = (
        _tiny_floor if arm == "no_sigma_floor" else REAL["sigma_floor"]
    )


def _fit_arm(arm, calibration, design, replicate, seed) -> pd.DataFrame:
    _set_arm(arm)
    try:
        records = estimators.run_estimators(
            calibration, design, replicate, seed, contamination=arm != "no_mixture"
        )
    finally:
        _set_arm("two_sided")
    keep = (
        (records["estimator"] == estimators.REPORTED)
        & (records["setting"] == estimators.REPORTED_SETTING)
        & records["parameter"].isin(PARAMETERS)
    )
    return records[keep].assign(arm=arm)


def summary(rows: pd.DataFrame, reference: str) -> pd.DataFrame:
    """Per arm, parameter and curve: bias (its se), coverage (its exact interval), the MSE ratio
    of the reference arm to this one on the same estimates."""
    rows = rows.assign(error=rows["estimate"] - rows["truth"])
    key = ["replicate", "dataset", "parameter", "curve"]
    ref = rows[rows["arm"] == reference].set_index(key)["error"]
    out = []
    for (arm, parameter, curve), g in rows.groupby(["arm", "parameter", "curve"], sort=False):
        scored = estimators._score_group(g)
        error = g.set_index(key)["error"].dropna()
        same = ref.reindex(error.index).dropna()
        out.append(
            {
                "arm": arm,
                "parameter": parameter,
                "curve": curve,
                "n": scored["n_estimates"],
                "bias": scored["bias"],
                "bias_se": scored["bias_se"],
                "coverage95": scored["coverage95"],
                "coverage_lo": scored["coverage95_lo"],
                "coverage_hi": scored["coverage95_hi"],
                "sd_over_spread": scored["sd_over_spread"],
                "mse_ratio": float(np.mean(same**2) / np.mean(error.reindex(same.index) ** 2)),
            }
        )
    return pd.DataFrame(out)


def sides(calibration, design, replicates, seed) -> None:
    """Where the outlying releases' stop points lie against the true stopping curve, in units of
    the true stop scatter (model - data, the likelihood's orientation: > 0 below the curve)."""
    z_out, z_regular = [], []
    for r in replicates:
        _, truths = simulate_replicate(replicate_truth(calibration, r, seed, design=design))
        for t in truths.values():
            c, sd = t["curves"]["stop"], t["parameters"]["stop_sd_deg"]
            outlying = {(a, b) for a, b, k in t.get("contamination", {}).get("rows", [])}
            for run, avalanche, angle, _, _, h_after, *_ in t["avalanches"]["rows"]:
                if h_after > 0:
                    model = theta_from_h(
                        h_after, c["theta1_deg"], c["theta2_deg"], c["lambda_mm"], t["law"]
                    )
                    z = (model - angle) / sd
                    (z_out if (run, avalanche) in outlying else z_regular).append(z)
    z_out, z_regular = np.array(z_out), np.array(z_regular)
    print(f"outlying releases' stop points: {z_out.size}; regular: {z_regular.size}")
    print(f"  below the curve (z > 0): {np.mean(z_out > 0):.3f}; z > 3: {np.mean(z_out > 3):.3f}")
    print(f"  above the curve, z < -3 (the one-sided component's side): {np.mean(z_out < -3):.3f}")
    q = np.percentile(z_out, [5, 25, 50, 75, 95])
    print("  z quantiles 5/25/50/75/95 %: " + " ".join(f"{v:+.2f}" for v in q))
    print(f"regular: mean {z_regular.mean():+.3f}, sd {z_regular.std():.3f}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--design", default="small_outliers_cap")
    parser.add_argument("--replicates", type=int, default=60)
    parser.add_argument("--first", type=int, default=0, help="the first replicate's number")
    parser.add_argument("--arms", default="one_sided,two_sided")
    parser.add_argument("--reference", default="one_sided", help="the arm MSE ratios are of")
    parser.add_argument("--out", type=Path, default=None, help="write the rows here")
    parser.add_argument("--sides", action="store_true", help="the outliers' sides only; no fits")
    args = parser.parse_args()
    arms = args.arms.split(",")
    unknown = sorted(set(arms) - set(ARMS))
    if unknown:
        what = noun_for(len(unknown), "arm")
        parser.error(f"unknown {what} {', '.join(unknown)}; known: {', '.join(ARMS)}")
    config = safe_load((REPO / "config/config.yaml").read_text())
    calibration = safe_load((REPO / config["study"]["calibration"]).read_text())
    design = resolve_designs(config["study"]["designs"])[args.design]
    seed = config["study"]["seed"]
    replicates = range(args.first, args.first + args.replicates)
    if args.sides:
        sides(calibration, design, replicates, seed)
        return
    estimators.simulate_replicate = _remembering_simulate
    announce(args.replicates * len(arms), "fit", SECONDS_PER_FIT)
    frames = []
    with progress_bar(args.replicates, args.design, "replicate") as bar:
        for r in replicates:
            frames += [_fit_arm(arm, calibration, design, r, seed) for arm in arms]
            if args.out:  # written as each replicate ends: a long run can be read early
                pd.concat(frames).to_csv(args.out, index=False)
            bar.update()
    table = summary(pd.concat(frames, ignore_index=True), args.reference)
    print(table.to_string(index=False, float_format=lambda v: f"{v:+.4f}"))
    counted = plural(args.replicates, "replicate", in_words=False)
    print(f"{counted} from {args.first}; 95 % intervals (z = {Z95:.3f})")


if __name__ == "__main__":
    main()
