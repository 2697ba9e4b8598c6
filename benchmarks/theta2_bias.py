"""theta2's bias of the series likelihood, one piece switched at a time on the same replicates.

Arms on the same simulated logs (paired with the reported fit): the reported likelihood (the run
effects' Laplace mode); its joint mode (``run_effects="joint_mode"``, the fit before the term was
applied) and one Newton step from it towards the Laplace mode (``laplace_step``); with the held
runs' failed releases' term (``held_releases``, ``science.likelihood.held``); without
the release truncation term (``truncation=False``); without the left-censored starts
(``clamp=False``); started from the true values; without the contamination mixture.  Arms whose
logs differ in one bench piece (the same truths and seeds): no run-shared packing error (sd 1e-4,
stated); an angle reading of 1e-4 deg (no quantisation, the sigma floor near 0); stops drawn
given the release (``release: conditioned``); the tilt limit at 50, 55 or 75 deg; 64 runs a
dataset instead of the design's (a bias of the estimator's finite sample shrinks as 1/runs, a
misspecified term's does not); and ``model*``, the bench writing logs from the likelihood's own
model (MODEL), at the design's limit, at 50 and 55 deg and with 64 runs.

The ``paired_*`` arms draw their logs by one release procedure on the same draws (PAIRED): the
bench's (a failed release tilts on by a reading, a layer that fails up to the limit is held
there), the stop drawn given the release (the likelihood's model), and the bench's released at
the last reading below the limit (no layer held by failed releases); on the design's logs, on
exact ones (EXACT), or with one of the reading, the run effect and the spill switched off; and
the reading's three pieces one at a time (``paired_no_step``: a release whose first draw failed
released where it failed; ``paired_clamp_known``: the likelihood told which starts' triggers lay
below the angle already reached; ``paired_angle_unrounded``: the angle logged unrounded, the
tilt's step and the stated reading kept).  Their differences from ``--reference
paired_tilt_on`` are what the procedure's piece does to the fit; ``paired_tilt_on_tries`` fits
the reference's logs with the releases after failed tries modelled (``likelihood.tries``), as
``release_tries`` (and ``tries_and_held``, with the held runs' term too) does the reported
arm's.

One process; prints, per arm and curve, theta2's bias with its standard error, the coverage of
its 95 % interval with its exact (Clopper-Pearson) interval, and its mean difference from the
reported fit on the same replicates; ``--theta1`` adds theta1 of every plane (parameter
``theta1``) and each arm's MSE against the reference's (``mse_ratio``: reference / arm, the
arm's efficiency relative to it).

Usage (from the repository root):
    .venv/bin/python benchmarks/theta2_bias.py [--design tilt_limit] [--replicates 60]
        [--arms reported,no_censoring] [--first 0] [--reference reported] [--out rows.csv]
"""

from __future__ import annotations

import argparse
import collections
import math
from pathlib import Path

import numpy as np
import pandas as pd
from scipy import special

from fakirplane.bench import simulate
from fakirplane.parallel import progress_bar
from fakirplane.resources import safe_load
from fakirplane.science.likelihood import series as likelihood_series
from fakirplane.science.likelihood import terms as likelihood_terms
from fakirplane.science.likelihood.censoring import run_ends
from fakirplane.science.likelihood.laplace import laplace_step, noise_of
from fakirplane.science.likelihood.series import fit_likelihood, plane_data
from fakirplane.science.likelihood.terms import Term
from fakirplane.science.stats import Z95, coverage_interval
from fakirplane.science.thickness.weighings import thickness_points
from fakirplane.study.designs import resolve_designs
from fakirplane.study.replicates import replicate_truth, simulate_replicate
from fakirplane.words import noun_for

REPO = Path(__file__).resolve().parents[1]
# Arms fitted on the reported arm's logs: the likelihood's options.
SAME_LOGS = {
    "reported": {},
    "no_truncation": {"truncation": False},
    "no_clamp": {"clamp": False},
    "truth_starts": {},
    "no_mixture": {"contamination": False},
    "joint_mode": {"run_effects": "joint_mode"},
    "laplace_step": {"run_effects": "joint_mode"},
    "held_releases": {"held_releases": True},
    "release_tries": {"release_tries": True},
    "tries_and_held": {"release_tries": True, "held_releases": True},
}
# The bench made to write logs from the likelihood's own model: the stop drawn given the release
# (no failed release, no layer held at the limit by one), the angle read to 1e-4 deg, no
# run-shared packing error and no spill; only the tilt limit and the runs then vary.
MODEL = {
    "release": "conditioned",
    "angle_resolution_deg": 1e-4,
    "packing_fraction_sd": 1e-4,
    "spill_fraction_min": 0.0,
    "spill_fraction_max": 0.0,
}
# Arms whose logs the bench writes with one parameter changed.
BENCH = {
    "no_run_effect": {"packing_fraction_sd": 1e-4},
    "fine_reading": {"angle_resolution_deg": 1e-4},
    "release_conditioned": {"release": "conditioned"},
    "no_censoring": {"max_angle_deg": 75.0},
    "runs_64": {"n_runs": 64},
    "model": MODEL,
    "model_limit_50": {**MODEL, "max_angle_deg": 50.0},
    "model_limit_55": {**MODEL, "max_angle_deg": 55.0},
    "model_runs_64": {**MODEL, "n_runs": 64},
    "limit_50": {"max_angle_deg": 50.0},
    "limit_55": {"max_angle_deg": 55.0},
}
# Arms whose logs come from one procedure at the release, the same draws in each (paired), and
# bench parameters: the bench's procedure (a failed release tilts on by one reading, a layer
# that fails up to the limit is held there), the stop drawn given the release at the
# avalanche's angle (the likelihood's model, no failed release), and the bench's but released
# at the last reading below the limit (no layer held by failed releases); each on the design's
# logs or on exact ones (EXACT: no quantisation, run-shared packing error or spill).
EXACT = {k: v for k, v in MODEL.items() if k != "release"}
PAIRED = {
    "paired_tilt_on": ("tilt_on", {}),
    "paired_conditioned": ("conditioned", {}),
    "paired_not_held": ("not_held", {}),
    "paired_tilt_on_exact": ("tilt_on", EXACT),
    "paired_model": ("conditioned", EXACT),
    "paired_fine_reading": ("tilt_on", {"angle_resolution_deg": 1e-4}),
    "paired_no_run_effect": ("tilt_on", {"packing_fraction_sd": 1e-4}),
    "paired_no_spill": ("tilt_on", {"spill_fraction_min": 0.0, "spill_fraction_max": 0.0}),
    # The reading's pieces, one at a time on the bench's procedure and the same draws: (a) a
    # release whose first draw failed is released at the angle it failed at (its stop drawn
    # given the release there), unless the bench's tilt would have held it at the limit;
    # (b) the likelihood told which starts' triggers lay below the angle already reached (the
    # clamp window replaced by the truth); (c) the angle logged unrounded (1e-4 deg) while the
    # tilt still steps by the design's reading and the logs still state it.
    "paired_no_step": ("no_step", {}),
    "paired_clamp_known": ("tilt_on", {}),
    "paired_angle_unrounded": ("tilt_on", {"angle_resolution_deg": 1e-4}),
    # the bench's procedure, fitted with the releases after failed tries modelled
    "paired_tilt_on_tries": ("tilt_on", {}),
}
# The likelihood's options of a paired arm (the default fit elsewhere).
PAIRED_FIT = {"paired_tilt_on_tries": {"release_tries": True}}
# (c): the reading the tilt steps by and the logs state while the angle is logged unrounded.
STEP_DEG = {"paired_angle_unrounded": 0.1}
REAL_STARTS = likelihood_series.starts
REAL_BENCH = (simulate._stop_noise, simulate._tilt_to_avalanche)
REAL_CURVE_TERMS = likelihood_terms._curve_terms


def _paired_bench(mode: str, fixed_step_deg: float | None = None, clamped: dict | None = None):
    """The bench's stop draw and tilt with the release done by ``mode`` (PAIRED): every mode
    takes the trigger, the first release draw (a uniform) and the spill from the bench's stream,
    the later release draws of a failed release from a stream of their own, so that the logs of
    the modes differ only where a release failed.  ``fixed_step_deg``: the tilt's step after a
    failed release whatever the reading; ``clamped``: filled with whether each layer's trigger
    lay below the angle already reached, keyed by its thickness."""

    def stop_noise(p, rng, stop, law):
        side = np.random.default_rng(int(rng.integers(2**32)))
        sd = p["stop_sd_deg"]

        def draw(angle, h, first=True, conditioned=False):
            u = float(rng.random() if first else side.random())
            if not conditioned:
                return sd * float(special.ndtri(u))
            lo = (simulate._theta_start(h, stop, law) - angle) / sd
            if lo > 8.0:
                return sd * lo  # on the stop curve at h: not released (as the bench)
            low = special.ndtr(lo)
            return sd * float(special.ndtri(low + u * (1.0 - low)))

        return draw

    def tilt(h_mm, angle_deg, start, stop, law, step_deg, max_angle_deg, noise):
        trigger_noise, stop_draw, contamination = noise
        contamination()  # no share in these designs: draws nothing
        step_deg = fixed_step_deg or step_deg
        trigger = simulate._theta_start(h_mm, start, law) + trigger_noise()
        if clamped is not None:
            clamped[h_mm] = trigger < angle_deg  # keyed by the layer: h_before_mm in the truth
        angle_deg = first_angle = max(angle_deg, trigger)
        first = True
        while angle_deg <= max_angle_deg:
            last = angle_deg + step_deg > max_angle_deg
            conditioned = mode == "conditioned" or (mode == "not_held" and last and not first)
            h_after = simulate._h_stop(
                angle_deg + stop_draw(angle_deg, h_mm, first, conditioned), stop, law
            )
            if h_after >= h_mm and mode == "not_held" and last and first:
                h_after = simulate._h_stop(
                    angle_deg + stop_draw(angle_deg, h_mm, False, True), stop, law
                )
            first = False
            if h_after < h_mm:
                if mode == "no_step" and angle_deg > first_angle:
                    # released where its first draw failed, its stop drawn given the release
                    h_after = simulate._h_stop(
                        first_angle + stop_draw(first_angle, h_mm, False, True), stop, law
                    )
                    return first_angle, max(h_after, 0.0), ""
                return angle_deg, max(h_after, 0.0), ""
            angle_deg += step_deg
        return max_angle_deg, None, ""

    return stop_noise, tilt


def _clamp_flags(clamped: dict, truths: dict) -> dict:
    """{(dataset, run, avalanche): the trigger lay below the angle already reached}."""
    flags = {}
    for did, t in truths.items():
        columns = t["avalanches"]["columns"]
        i_run, i_n, i_h = (columns.index(c) for c in ("run", "avalanche", "h_before_mm"))
        for row in t["avalanches"]["rows"]:
            flags[(did, int(row[i_run]), int(row[i_n]))] = bool(clamped[row[i_h]])
    return flags


def _known_clamp(flags: dict):
    """``terms._curve_terms`` with each start's kind from the bench's truth (``flags``): left-
    censored where its trigger lay below the angle already reached, exact elsewhere."""

    def curve_terms(p, curve, clamp):
        t = REAL_CURVE_TERMS(p, curve, clamp)
        if curve != "start":
            return t
        pts = p.points[p.points["curve"] == "start"]
        keys = zip(pts["run"], pts["avalanche"], strict=True)
        known = np.array([flags[(p.plane, int(r), int(k))] for r, k in keys], dtype=bool)
        n = known.size
        t["kind"][:n] = np.where(known, Term.START_CLAMPED, Term.START)
        return t

    return curve_terms


def _counting_tilt(counts: collections.Counter):
    """The bench's ``_tilt_to_avalanche`` (its draws in its order, no contamination) counting
    what happens at the release: held runs, held ones whose trigger lay at or below the limit
    (held by failed releases), avalanches after k failed releases, triggers below the angle
    already reached (clamped) and those logged two or more readings above it."""

    def tilt(h_mm, angle_deg, start, stop, law, step_deg, max_angle_deg, noise):
        trigger_noise, stop_noise, contamination = noise
        contamination()  # no share in these designs: draws nothing
        trigger = simulate._theta_start(h_mm, start, law) + trigger_noise()
        clamped, angle, failed = trigger < angle_deg, max(angle_deg, trigger), 0
        while angle <= max_angle_deg:
            h_after = simulate._h_stop(angle + stop_noise(angle, h_mm), stop, law)
            if h_after < h_mm:
                counts.update(
                    avalanches=1,
                    after_failed_releases=failed > 0,
                    clamped=clamped,
                    clamped_logged_2_readings_above=clamped and failed >= 2,
                )
                counts[f"failed_releases_{failed}"] += 1
                return angle, max(h_after, 0.0), ""
            angle, failed = angle + step_deg, failed + 1
        counts.update(held=1, held_by_failed_releases=trigger <= max_angle_deg)
        return max_angle_deg, None, ""

    return tilt


def tally(truths: list[dict]) -> collections.Counter:
    """What happens at the release in the bench's own procedure on these replicates' truths."""
    counts: collections.Counter = collections.Counter()
    simulate._tilt_to_avalanche = _counting_tilt(counts)
    try:
        for truth in truths:
            simulate_replicate(truth)
    finally:
        simulate._tilt_to_avalanche = REAL_BENCH[1]
    return counts


def _planes(datasets):
    return [
        plane_data(d, ds.metadata, thickness_points(ds), run_ends(ds))
        for d, ds in sorted(datasets.items())
    ]


def _truth_starts(truths):
    """``likelihood_solver.starts`` with every curve parameter at its true value."""

    def starts(design, law):
        v = REAL_STARTS(design, law)
        bottom = next(p for p in design.planes if p.x == 0)
        for ci, curve in enumerate(design.curves):
            t = truths[bottom.plane]["curves"][curve]
            v[3 * ci : 3 * ci + 3] = (t["theta1_deg"], t["theta2_deg"], math.log(t["lambda_mm"]))
        for fi, (plane, curve) in enumerate(design.fakir_keys):
            v[3 * design.n_curves + fi] = truths[plane]["curves"][curve]["theta1_deg"]
        return v

    return starts


def _laplace_step(fit) -> np.ndarray:
    """The fit's fixed parameters one step towards the run effects' Laplace mode."""
    return laplace_step(fit.design, fit.values, fit.covariance, *noise_of(fit))


THETA1 = {"on": False}  # --theta1: rows of every plane's theta1 too


def _rows(arm, replicate, fits, truths):
    out = []
    for fit in fits:
        design = fit.design
        bottom = next(p.plane for p in design.planes if p.x == 0)
        values = fit.values[: design.n_fixed].copy()
        if arm == "laplace_step":
            values = _laplace_step(fit)
        sd = fit.fixed_sd()
        keys = [(bottom, c, 3 * ci + 1, "theta2") for ci, c in enumerate(design.curves)]
        if THETA1["on"]:
            keys += [(bottom, c, 3 * ci, "theta1") for ci, c in enumerate(design.curves)]
            keys += [
                (plane, c, 3 * design.n_curves + fi, "theta1")
                for fi, (plane, c) in enumerate(design.fakir_keys)
            ]
        for plane, curve, k, parameter in keys:
            true = truths[plane]["curves"][curve][f"{parameter}_deg"]
            out.append(
                {
                    "arm": arm,
                    "replicate": replicate,
                    "grain_diameter_mm": design.grain,
                    "plane": plane,
                    "curve": curve,
                    "parameter": parameter,
                    "error_deg": float(values[k]) - true,
                    "sd_deg": float(sd[k]),
                    "success": fit.success,
                }
            )
    return out


def _fit_arm(arm, replicate, truth, datasets, truths):
    if arm in SAME_LOGS:
        likelihood_series.starts = _truth_starts(truths) if arm == "truth_starts" else REAL_STARTS
        try:
            return _rows(
                arm, replicate, fit_likelihood(_planes(datasets), **SAME_LOGS[arm]), truths
            )
        finally:
            likelihood_series.starts = REAL_STARTS
    if arm in PAIRED:
        mode, changed = PAIRED[arm]
        clamped = {} if arm == "paired_clamp_known" else None
        simulate._stop_noise, simulate._tilt_to_avalanche = _paired_bench(
            mode, STEP_DEG.get(arm), clamped
        )
        try:
            logs, logs_truths = simulate_replicate(
                {**truth, "defaults": {**truth["defaults"], **changed}}
            )
        finally:
            simulate._stop_noise, simulate._tilt_to_avalanche = REAL_BENCH
        if arm in STEP_DEG:  # the logs state the reading the tilt stepped by
            for ds in logs.values():
                ds.metadata["angle_resolution_deg"] = STEP_DEG[arm]
        if clamped is None:
            fits = fit_likelihood(_planes(logs), **PAIRED_FIT.get(arm, {}))
            return _rows(arm, replicate, fits, logs_truths)
        likelihood_terms._curve_terms = _known_clamp(_clamp_flags(clamped, logs_truths))
        try:
            return _rows(arm, replicate, fit_likelihood(_planes(logs)), logs_truths)
        finally:
            likelihood_terms._curve_terms = REAL_CURVE_TERMS
    changed = {**truth, "defaults": {**truth["defaults"], **BENCH[arm]}}
    logs, logs_truths = simulate_replicate(changed)
    return _rows(arm, replicate, fit_likelihood(_planes(logs)), logs_truths)


def summary(rows: pd.DataFrame, reference: str = "reported") -> pd.DataFrame:
    """Per arm, parameter and curve: bias, its se, coverage with its exact interval, the MSE
    ratio of the ``reference`` arm to this one (its efficiency relative to it) and the mean
    paired difference from the ``reference`` arm (with its se)."""
    rows = rows.assign(parameter=rows.get("parameter", "theta2"), plane=rows.get("plane", ""))
    key = ["replicate", "grain_diameter_mm", "plane", "parameter", "curve"]
    reported = rows[rows["arm"] == reference].set_index(key)["error_deg"]
    out = []
    for (arm, parameter, curve), g in rows.groupby(["arm", "parameter", "curve"], sort=False):
        error = g.set_index(key)["error_deg"]
        diff = (error - reported.reindex(error.index)).dropna()
        n = len(error)
        covered = int((g["error_deg"].abs() <= Z95 * g["sd_deg"]).sum())
        lo, hi = coverage_interval(covered, n)
        same = reported.reindex(error.index).dropna()
        out.append(
            {
                "arm": arm,
                "parameter": parameter,
                "curve": curve,
                "n": n,
                "bias_deg": error.mean(),
                "bias_se_deg": error.std(ddof=1) / math.sqrt(n),
                "coverage95": covered / n,
                "coverage_lo": lo,
                "coverage_hi": hi,
                "mse_ratio": float(np.mean(same**2) / np.mean(error.reindex(same.index) ** 2)),
                "minus_reported_deg": diff.mean() if len(diff) else math.nan,
                "minus_reported_se_deg": diff.std(ddof=1) / math.sqrt(len(diff))
                if len(diff) > 1
                else math.nan,
                "failed": int((~g["success"].astype(bool)).sum()),
            }
        )
    return pd.DataFrame(out)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--design", default="tilt_limit")
    parser.add_argument("--replicates", type=int, default=60)
    parser.add_argument("--first", type=int, default=0, help="the first replicate's number")
    parser.add_argument("--arms", default=",".join([*SAME_LOGS, *BENCH]))
    parser.add_argument("--reference", default="reported", help="the arm differences are from")
    parser.add_argument("--out", type=Path, default=None, help="write the rows here")
    parser.add_argument(
        "--tally", action="store_true", help="count what the bench does at the release; no fits"
    )
    parser.add_argument("--theta1", action="store_true", help="score every plane's theta1 too")
    args = parser.parse_args()
    THETA1["on"] = args.theta1
    arms = args.arms.split(",")
    unknown = sorted(set(arms) - set(SAME_LOGS) - set(BENCH) - set(PAIRED))
    if unknown:
        parser.error(
            f"unknown {noun_for(len(unknown), 'arm')} {', '.join(unknown)}; known: "
            f"{', '.join([*SAME_LOGS, *BENCH, *PAIRED])}"
        )
    config = safe_load((REPO / "config/config.yaml").read_text())
    calibration = safe_load((REPO / config["study"]["calibration"]).read_text())
    design = resolve_designs(config["study"]["designs"])[args.design]
    seed = config["study"]["seed"]
    if args.tally:
        replicates = range(args.first, args.first + args.replicates)
        counts = tally([replicate_truth(calibration, r, seed, design=design) for r in replicates])
        for key, value in sorted(counts.items()):
            print(f"{key}: {value}")
        return
    rows = []
    with progress_bar(args.replicates, args.design, "replicate") as bar:
        for r in range(args.first, args.first + args.replicates):
            truth = replicate_truth(calibration, r, seed, design=design)
            datasets, truths = simulate_replicate(truth)
            for arm in arms:
                rows += _fit_arm(arm, r, truth, datasets, truths)
            if args.out:  # every replicate's rows written as it ends: a long run can be read early
                pd.DataFrame(rows).to_csv(args.out, index=False)
            bar.update()
    frame = pd.DataFrame(rows)
    print(summary(frame, args.reference).to_string(index=False, float_format=lambda v: f"{v:+.4f}"))


if __name__ == "__main__":
    main()
