"""The likelihood of each series, the run ends it reads, the packing sd it estimates, the planes it
cannot fit, and its collapse with the planes' scatter."""

import dataclasses
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml

from fakirplane import analysis, bench
from fakirplane.errors import InputError
from fakirplane.io.events import parse_avalanches
from fakirplane.io.logs import Dataset
from fakirplane.io.metadata import parse_metadata
from fakirplane.science.collapse.gls import NOT_FINITE, collapse_gls, collapse_summary_gls
from fakirplane.science.likelihood.censoring import (
    DRAINED,
    TILT_LIMIT,
    UNKNOWN,
    run_ends,
    with_run_ends,
)
from fakirplane.science.likelihood.series import (
    collapse_inputs,
    fit_likelihood,
    fit_series_ml,
    plane_data,
    planes_catalog,
    series_planes,
)
from fakirplane.science.thickness.weighings import mass_balance, thickness_points
from fakirplane.study import replicates
from fakirplane.study.crlb import slope_crlb_sd

ROOT = Path(__file__).resolve().parents[1]

# A plane whose thin layers cannot start below the tilt limit: most runs end there, censored.
CENSORED_PLANE = dict(
    grain_diameter_mm=1.0,
    n_runs=40,
    max_angle_deg=31.0,
    start=dict(theta1_deg=25.0, theta2_deg=39.0, lambda_mm=0.8),
    stop=dict(theta1_deg=23.0, theta2_deg=37.0, lambda_mm=0.7),
)


def bench_dataset(params, seed, drop_limit=False):
    """A bench dataset passed through the raw text format, as the loader reads it."""
    meta, events, _ = bench.simulate_dataset(params, seed)
    if drop_limit:
        meta = {k: v for k, v in meta.items() if k != "max_tilt_deg"}
    md = parse_metadata(bench.format_metadata(meta), "x/dataset.yaml")
    ev = parse_avalanches(bench.format_events(events, meta), "x/avalanches.csv", md)
    return Dataset(id="x", folder=Path("x"), metadata=md, events=ev)


# ------------------------------------------------------------------ run ends


def test_the_bench_writes_the_angle_reached_and_the_tilt_limit():
    meta, events, truth = bench.simulate_dataset(CENSORED_PLANE, 1)
    assert meta["max_tilt_deg"] == 31.0
    residual = events[events["event"] == "residual"].set_index("run")["angle_deg"]
    last = events[events["event"] == "avalanche"].groupby("run")["angle_deg"].max()
    # Every run either held at the limit or drained first, at its last avalanche's angle.
    for run, angle in residual.items():
        assert angle == 31.0 or angle == last.get(run)
    drained = bench.simulate_dataset({**CENSORED_PLANE, "max_angle_deg": 45.0}, 1)[1]
    res = drained[drained["event"] == "residual"].set_index("run")["angle_deg"]
    last = drained[drained["event"] == "avalanche"].groupby("run")["angle_deg"].max()
    assert (res == last.reindex(res.index)).all() and (res < 45.0).all()


def test_run_ends_tell_censored_from_drained_runs():
    ends = run_ends(bench_dataset(CENSORED_PLANE, 1))
    assert set(ends["run_end"]) == {TILT_LIMIT}
    assert (ends["h_residual_mm"] > 0.5).all()  # a layer was left at rest
    ends = run_ends(bench_dataset({**CENSORED_PLANE, "max_angle_deg": 45.0}, 1))
    assert set(ends["run_end"]) == {DRAINED}


def test_logs_without_the_tilt_limit_stay_valid_and_warn_in_the_qc_table():
    # Runs that drained below 45 deg: the logs show no limit either (tests/test_censoring.py).
    ds = bench_dataset({**CENSORED_PLANE, "max_angle_deg": 45.0}, 1, drop_limit=True)
    ends = run_ends(ds)
    assert set(ends["run_end"]) == {UNKNOWN}
    qc = with_run_ends(mass_balance(ds), ends)
    assert (qc["run_end"] == UNKNOWN).all()
    assert set(qc["status"]) <= {"warning", "error"}
    assert qc["message"].str.contains("max_tilt_deg").all()


# ------------------------------------------------------------------ the likelihood


def test_the_censoring_term_removes_the_bias_of_theta2_at_a_low_tilt_limit():
    errors = {"with": [], "without": []}
    for seed in (1, 2, 3):
        ds = bench_dataset(CENSORED_PLANE, seed)
        pts = thickness_points(ds)
        for label, ends in (("with", run_ends(ds)), ("without", None)):
            (fit,) = fit_likelihood([plane_data("x", ds.metadata, pts, ends)])
            start = fit.group_table()[0]
            assert start["curve"] == "start"
            errors[label].append(start["theta2_deg"] - 39.0)
    # Fitted as if never tilted further, the held layers pull theta2 down by about 2 sd.
    assert np.mean(errors["without"]) < -1.2
    assert abs(np.mean(errors["with"])) < 0.8


@pytest.fixture(scope="module")
def replicate():
    calibration = yaml.safe_load((ROOT / "config/bench/paper.yaml").read_text())
    truth = replicates.replicate_truth(calibration, 3, 20121212)
    datasets, truths = replicates.simulate_replicate(truth)
    planes = [
        plane_data(d, ds.metadata, thickness_points(ds), run_ends(ds))
        for d, ds in sorted(datasets.items())
    ]
    return truth, truths, planes


def test_the_series_likelihood_recovers_the_slope_at_the_cramer_rao_bound(replicate):
    truth, truths, planes = replicate
    fits = fit_likelihood(planes)
    assert len(fits) == 3 and all(f.success for f in fits)
    keys, x, y, cov = collapse_inputs(fits)
    assert len(keys) == 12  # 3 grain sizes x 2 fakir planes x 2 curves
    # The planes of this truth lie on the line: GLS without scatter, normal interval.
    result = collapse_gls(x, y, cov, [k[0] for k in keys], "independent", "wald")
    crlb = slope_crlb_sd(truth, truths)
    assert abs(result["slope"] - truth["collapse_slope"]) < 4 * result["slope_sd"]
    # The reported sd carries the run-level packing error: close to the bound, not below it.
    assert 0.9 < result["slope_sd"] / crlb < 1.2
    assert result["tau"] < 0.01
    for fit in fits:
        for g in fit.group_table():
            grain = min(
                truth["grains"],
                key=lambda t: abs(t["grain_diameter_mm"] - g["grain_diameter_mm"]),
            )
            true = grain[g["curve"]]
            assert abs(g["theta1_inf_deg"] - true["theta1_deg"]) < 5 * g["theta1_inf_sd_deg"]
        # The bench's trigger and stop scatter (0.4 and 0.3 deg) with the 0.1 deg reading.
        sigma = {c: v for (_, c), (v, _) in fit.sigma_deg.items()}
        assert sigma["start"] == pytest.approx(math.hypot(0.4, 0.1 / math.sqrt(12)), rel=0.15)
        assert sigma["stop"] == pytest.approx(math.hypot(0.3, 0.1 / math.sqrt(12)), rel=0.15)


def test_the_per_plane_results_carry_intervals_and_the_reference_decomposition(replicate):
    _, truths, planes = replicate
    fit = fit_likelihood(planes)[0]
    results = fit.plane_results()
    bottom = next(p.plane for p in fit.design.planes if p.x == 0)
    for plane, curves in results.items():
        for curve, r in curves.items():
            assert r["identified"], r["reasons"]
            assert r["method"] == "likelihood"
            assert r["theta1_lo_deg"] < r["theta1_deg"] < r["theta1_hi_deg"]
            true = truths[plane]["curves"][curve]["theta1_deg"]
            assert abs(r["theta1_deg"] - true) < 5 * r["theta1_sd_deg"]
            # theta2 and lambda of every plane are the series' (shared, eq. 4).
            assert r["theta2_deg"] == results[bottom][curve]["theta2_deg"]
            if plane != bottom:
                # Own error and sensitivities rebuild the likelihood's theta1 variance.
                ref = results[bottom][curve]
                s2, sl = ref["theta2_sd_deg"], ref["log_lambda_sd"]
                g2, gl = r["dtheta1_dtheta2"] * s2, r["dtheta1_dlog_lambda"] * sl
                var = r["theta1_fit_sd_deg"] ** 2 + g2 * g2 + gl * gl
                var += 2 * ref["corr_theta2_log_lambda"] * g2 * gl
                assert math.sqrt(var) == pytest.approx(r["theta1_sd_deg"], rel=1e-6)
                assert r["fixed"] == ["theta2", "lambda"]


def test_the_packing_sd_a_log_does_not_state_is_estimated_within_30_percent():
    """One series (a bottom and two fakir planes, 80 runs each) whose dataset.yaml states no
    packing-fraction sd (the bench's true one is 0.006 over phi = 0.6)."""
    planes = []
    for label, geometry in (
        ("bottom", {}),
        ("S14", {"nail_diameter_mm": 2.0, "nail_spacing_mm": 14.1421, "collapse_slope": 5.5}),
        ("S7", {"nail_diameter_mm": 2.0, "nail_spacing_mm": 7.0711, "collapse_slope": 5.5}),
    ):
        params = dict(
            grain_diameter_mm=0.75,
            n_runs=80,
            packing_fraction_sd=0.006,
            state_packing_fraction_sd=False,
            start=dict(theta1_deg=25.4, theta2_deg=46.9, lambda_mm=0.71),
            stop=dict(theta1_deg=22.7, theta2_deg=46.3, lambda_mm=0.79),
            **geometry,
        )
        ds = bench_dataset(params, 17 + len(planes))
        assert (
            "packing_fraction_sd" not in ds.metadata or ds.metadata["packing_fraction_sd"] is None
        )
        pts = thickness_points(ds)
        assert pts["h_rel_sd_run"].isna().all()  # not stated: unknown until estimated
        planes.append(plane_data(label, ds.metadata, pts, run_ends(ds)))
    fit = fit_series_ml(planes)
    packing = fit.packing
    assert packing["estimated"]
    assert packing["rel_sd"] == pytest.approx(0.01, rel=0.3)
    assert packing["rel_sd_ci95"][0] < 0.01 < packing["rel_sd_ci95"][1]
    # Stated, the same value is taken as known and not estimated.
    stated = [dataclasses.replace(p, packing_rel_sd=0.01) for p in planes]
    assert not fit_series_ml(stated).packing["estimated"]


def test_nothing_to_fit_is_a_clear_error():
    empty = pd.DataFrame(columns=["run", "avalanche", "curve", "angle_deg", "h_mm"])
    meta = {
        "grain_diameter_mm": 1.0,
        "angle_resolution_deg": 0.1,
        "packing_fraction_sd": 0.01,
        "packing_fraction": 0.6,
    }
    with pytest.raises(InputError, match="no points"):
        fit_likelihood([plane_data("x", meta, empty)])
    with pytest.raises(InputError, match="no points"):
        fit_likelihood([])


def test_the_planes_of_a_series_are_the_catalogs(replicate):
    """Planes are grouped by the catalog's series (a bottom group and the fakir groups linked to
    it), bottom first, series in grain order, whether the catalog is given or made of the planes;
    planes the catalog does not know, or named twice, are refused."""
    _, _, planes = replicate
    own = series_planes(planes)
    assert [s[0].grain_diameter_mm for s in own] == sorted({p.grain_diameter_mm for p in planes})
    assert all(s[0].x == 0 and all(p.x > 0 for p in s[1:]) for s in own)
    catalog = planes_catalog(planes)
    assert series_planes(planes, catalog) == own
    # A catalog holding more series than the planes given: only those with planes.
    assert series_planes([p for s in own[:1] for p in s], catalog) == own[:1]
    renamed = [dataclasses.replace(planes[0], plane="elsewhere"), *planes[1:]]
    with pytest.raises(InputError, match="plane 'elsewhere' is no fit group of the catalog"):
        series_planes(renamed, catalog)
    with pytest.raises(InputError, match=f"plane '{planes[0].plane}' given twice"):
        series_planes([planes[0], *planes], catalog)
    with pytest.raises(InputError, match=f"plane '{planes[0].plane}' given twice"):
        series_planes([planes[0], *planes])
    bottom = next(p for p in planes if p.x == 0)
    with pytest.raises(InputError, match="share grain_diameter_mm") as caught:
        series_planes([*planes, dataclasses.replace(bottom, plane="second_bottom")])
    assert all(q.file == "planes" and "pool_duplicates" not in q.fix for q in caught.value.problems)


def test_a_fakir_plane_without_its_bottom_is_a_clear_error(replicate):
    _, _, planes = replicate
    fakir_only = [p for p in planes if p.x > 0]
    with pytest.raises(InputError, match="has no reference") as caught:
        fit_likelihood(fakir_only)
    assert caught.value.title == "missing bottom reference"


# A fakir plane whose forest lifts the start curve above the stop curve's theta2: nearly every
# layer that starts drains at its first avalanche.
DRAINING = dict(
    grain_diameter_mm=1.0,
    n_runs=16,
    start=dict(theta1_deg=21.4, theta2_deg=44.0, lambda_mm=1.04),
    stop=dict(theta1_deg=19.2, theta2_deg=40.0, lambda_mm=0.97),
)


def draining_series():
    datasets = {}
    for did, geometry, dtt in (
        ("dg1_bottom", {}, None),
        ("dg1_S14", {"nail_diameter_mm": 2.0, "nail_spacing_mm": 14.1421}, 0.07),
        # tan(42 deg) - tan(21.4 deg) = 0.508 for the start, the stop's 39.5 deg just below
        # its theta2: every layer starts above 42 deg, where the stop curve has no thickness.
        (
            "dg1_S3",
            {"nail_diameter_mm": 2.0, "nail_spacing_mm": 3.0},
            {"start": 0.508, "stop": 0.477},
        ),
    ):
        params = {**DRAINING, **geometry}
        if dtt is not None:
            params["delta_tan_theta1"] = dtt
        meta, events, _ = bench.simulate_dataset(params, 5)
        md = parse_metadata(bench.format_metadata(meta), f"{did}/dataset.yaml")
        ev = parse_avalanches(bench.format_events(events, meta), f"{did}/avalanches.csv", md)
        datasets[did] = Dataset(id=did, folder=Path(did), metadata=md, events=ev)
    groups = {
        "dg1_bottom": {"datasets": ["dg1_bottom"], "reference": None},
        "dg1_S14": {"datasets": ["dg1_S14"], "reference": "dg1_bottom"},
        "dg1_S3": {"datasets": ["dg1_S3"], "reference": "dg1_bottom"},
    }
    return groups, datasets


def test_a_plane_that_drains_at_the_first_avalanche_is_reported_not_fatal():
    groups, datasets = draining_series()
    points, _, result = analysis.fit_series(groups, datasets, 0.01, 0.05, method="covariance")
    drained = points[(points["dataset"] == "dg1_S3") & (points["curve"] == "stop")]
    assert (drained["h_mm"] == 0).mean() > 0.9
    for fits in (result["groups"], result["two_stage"]):
        stop = fits["dg1_S3"]["curves"]["stop"]
        assert not stop["identified"] and math.isnan(stop["theta1_deg"])
        (reason,) = stop["reasons"]
        assert reason.startswith("dataset dg1_S3: ") and "stop curve" in reason
        # Every other plane and curve is fitted.
        for plane, curve in (("dg1_bottom", "start"), ("dg1_bottom", "stop"), ("dg1_S14", "stop")):
            assert fits[plane]["curves"][curve]["identified"], (plane, curve)
    # Both fits say it in the same words.
    assert (
        result["groups"]["dg1_S3"]["curves"]["stop"]["reasons"]
        == result["two_stage"]["dg1_S3"]["curves"]["stop"]["reasons"]
    )
    # The collapse goes on without that curve.
    keys = result["likelihood"]["collapse_inputs"]["keys"]
    assert ["dg1_S3", "stop"] not in keys and ["dg1_S14", "stop"] in keys
    table = analysis.fits_table(result["groups"].values())
    _, summary, _ = analysis.collapse(
        table, 5.0, 1.0, inputs=analysis.collapse_inputs([{"series": "dg1", **result}])
    )
    assert math.isfinite(summary["slope"]) and summary["n_points"] == len(keys)


# ------------------------------------------------------------------ the collapse with tau


def test_collapse_gls_is_weighted_least_squares_when_the_points_lie_on_the_line():
    rng = np.random.default_rng(1)
    x = np.linspace(0.01, 0.05, 12)
    sd = np.full(12, 0.004)
    y = 5.5 * x + sd * rng.standard_normal(12)
    w = 1 / sd**2
    for structure in ("independent", "shared", "correlated"):
        out = collapse_gls(x, y, np.diag(sd**2), structure=structure, interval="wald")
        assert out["slope"] == pytest.approx(np.sum(w * x * y) / np.sum(w * x * x), rel=1e-9)
        assert out["slope_sd"] == pytest.approx(1 / math.sqrt(np.sum(w * x * x)), rel=1e-9)
        assert out["tau"] == 0.0 and out["tau_ci95"][0] == 0.0


def _seven_planes():
    """Seven fakir planes, each a start and a stop point on y = 5 x: the collapse inputs (keys,
    x, y, cov) and the collapse points table they join."""
    rng = np.random.default_rng(11)
    x = np.repeat(np.linspace(0.005, 0.05, 7), 2)
    y = 5.0 * x + rng.normal(0.0, 0.002, x.size)
    keys = [(f"p{i}", curve) for i in range(7) for curve in ("start", "stop")]
    points = pd.DataFrame(
        {
            "dataset": [k[0] for k in keys],
            "curve": [k[1] for k in keys],
            "identified": True,
            "grain_diameter_mm": np.repeat(np.linspace(0.2, 1.2, 7), 2),
            "nail_diameter_mm": 2.0,
            "nail_spacing_mm": 10.0,
        }
    )
    return keys, x, y, np.diag(np.full(x.size, 0.002**2)), points


def test_a_diverged_fits_non_finite_collapse_input_is_left_out_and_named():
    """A series whose fit diverged gives NaN in its collapse input: the GLS cannot take it (its
    eigen-decomposition does not converge), so the reported collapse leaves that point out,
    names it with why, and fits the others as it would without it."""
    keys, x, y, cov, points = _seven_planes()
    planes = [k[0] for k in keys]
    broken = cov.copy()
    broken[4, 5] = broken[5, 4] = math.nan  # p2's start and stop curves' covariance
    with pytest.raises(np.linalg.LinAlgError):
        collapse_gls(x, y, broken, planes)
    summary = collapse_summary_gls(keys, x, y, broken, points, influence=False)
    (excluded,) = summary["excluded"]
    assert (excluded["dataset"], excluded["curve"]) == ("p2", "start")
    assert excluded["why"] == NOT_FINITE
    keep = np.arange(x.size) != 4
    alone = collapse_gls(x[keep], y[keep], cov[np.ix_(keep, keep)], list(np.array(planes)[keep]))
    assert summary["slope"] == pytest.approx(alone["slope"], rel=1e-12)
    assert summary["n_points"] == 13 and summary["n_excluded"] == 1
    (line,) = analysis.collapse_messages(summary)
    assert line == f"collapse: dataset p2, start curve left out: {NOT_FINITE}"
    # A non-finite ordinate (a delta tan theta1 of NaN) alike, where the GLS would give NaN.
    y_nan = y.copy()
    y_nan[9] = math.nan
    summary = collapse_summary_gls(keys, x, y_nan, cov, points, influence=False)
    assert [(e["dataset"], e["curve"]) for e in summary["excluded"]] == [("p4", "stop")]
    assert math.isfinite(summary["slope"]) and summary["n_points"] == 13


def test_collapse_gls_recovers_the_scatter_about_the_line():
    rng = np.random.default_rng(2)
    n, tau = 400, 0.02
    x = rng.uniform(0.01, 0.05, n)
    sd = np.full(n, 0.005)
    y = 5.5 * x + tau * rng.standard_normal(n) + sd * rng.standard_normal(n)
    out = collapse_gls(x, y, np.diag(sd**2), structure="independent", interval="wald")
    assert out["tau"] == pytest.approx(tau, rel=0.15)
    assert out["tau_ci95"][0] < tau < out["tau_ci95"][1]
    # The slope's sd now includes tau: wider than the measurement errors alone would give.
    assert out["slope_sd"] > 1.5 / math.sqrt(np.sum(x * x / sd**2))


def test_collapse_gls_tells_offsets_shared_by_a_planes_curves_from_independent_ones():
    rng = np.random.default_rng(3)
    k, tau = 200, 0.02
    x = np.repeat(rng.uniform(0.01, 0.05, k), 2)
    planes = np.repeat(np.arange(k), 2)
    sd = np.full(2 * k, 0.004)
    shared = np.repeat(tau * rng.standard_normal(k), 2)
    own = tau * rng.standard_normal(2 * k)
    for offsets, rho in ((shared, 1.0), (own, 0.0)):
        y = 5.5 * x + offsets + sd * rng.standard_normal(2 * k)
        out = collapse_gls(x, y, np.diag(sd**2), planes=planes, structure="correlated")
        assert out["rho"] == pytest.approx(rho, abs=0.2)
        assert out["tau"] == pytest.approx(tau, rel=0.15)
        assert out["n_planes"] == k


def test_hksj_scales_the_gls_sd_and_uses_t_with_planes_minus_one_dof():
    rng = np.random.default_rng(4)
    x = np.repeat(np.linspace(0.01, 0.05, 6), 2)
    planes = np.repeat(np.arange(6), 2)
    sd = np.full(12, 0.004)
    y = 5.5 * x + np.repeat(0.01 * rng.standard_normal(6), 2) + sd * rng.standard_normal(12)
    out = collapse_gls(x, y, np.diag(sd**2), planes=planes, structure="shared", interval="hksj")
    assert out["slope_sd"] == pytest.approx(out["slope_sd_gls"] * math.sqrt(out["hksj_scale"]))
    half = (out["slope_ci95"][1] - out["slope_ci95"][0]) / 2
    from scipy import stats

    assert half == pytest.approx(stats.t.ppf(0.975, 5) * out["slope_sd"], rel=1e-9)


@pytest.mark.slow
def test_the_reported_interval_covers_when_a_planes_curves_share_their_offset():
    """The design the bench once never simulated: three grain sizes, two sparse fakir planes,
    7 runs a dataset, each plane off the collapse line by one offset shared by its start and
    stop curves (tau = 0.01), 60 replicates, each truth drawn anew. The reported collapse (the
    series' likelihood, then GLS with correlated offsets and the HKSJ interval) covers the true
    slope at least 90 % of the time (the committed study's 200 replicates give the exact
    interval, results/benchmarks/collapse_estimators.csv). A guard, not the measurement: the
    estimator this design was written against covered 0.767, which 60 replicates tell from 0.90
    (it would reach the 54 of 60 asked with probability 0.007); the reported one covers 55 of
    60 (92 of the first 100)."""
    from fakirplane.science.collapse.gls import REPORTED_INTERVAL, REPORTED_STRUCTURE
    from fakirplane.study.designs import resolve_design

    config = yaml.safe_load((ROOT / "config/config.yaml").read_text())
    calibration = yaml.safe_load((ROOT / "config/bench/paper.yaml").read_text())
    design = resolve_design("small_shared", config["study"]["designs"]["small_shared"])
    assert design["scatter"] == "shared" and design["tau"] == 0.01 and design["runs"] == 7
    covered, n = 0, 60
    for r in range(n):
        truth = replicates.replicate_truth(calibration, r, 20261217, design=design)
        datasets, _ = replicates.simulate_replicate(truth)
        planes = [
            plane_data(d, ds.metadata, thickness_points(ds), run_ends(ds))
            for d, ds in sorted(datasets.items())
        ]
        keys, x, y, cov = collapse_inputs(fit_likelihood(planes))
        out = collapse_gls(x, y, cov, [k[0] for k in keys], REPORTED_STRUCTURE, REPORTED_INTERVAL)
        lo, hi = out["slope_ci95"]
        covered += lo <= truth["collapse_slope"] <= hi
    assert covered / n >= 0.90


# ------------------------------------------------------------------ the exact Jacobian

JACOBIAN_PLANES = (
    ("bottom", {}, None),
    ("S14", {"nail_diameter_mm": 2.0, "nail_spacing_mm": 14.1421}, 0.05),
    ("S7", {"nail_diameter_mm": 2.0, "nail_spacing_mm": 7.0711}, 0.2),
)


def _design_of(params, seed):
    from fakirplane.science.likelihood import terms as likelihood_terms

    planes = []
    for i, (label, geometry, dtt) in enumerate(JACOBIAN_PLANES):
        p = {**params, **geometry}
        if dtt is not None:
            p["delta_tan_theta1"] = dtt
        ds = bench_dataset(p, seed + i)
        planes.append(plane_data(f"d_{label}", ds.metadata, thickness_points(ds), run_ends(ds)))
    return likelihood_terms.Design(
        planes, ("start", "stop"), "hyperbolic", {"truncation": True, "clamp": True}
    )


JACOBIAN_CASES = {
    # a low tilt limit: layers still at rest there (censored runs)
    "tilt-limit": {**CENSORED_PLANE, "n_runs": 12},
    # fine grains poured thick on a steep plane: drained layers, and starts at the angle the
    # tilt had already reached (left-censored)
    "drained-and-clamped": dict(
        grain_diameter_mm=0.2,
        n_runs=10,
        max_angle_deg=60.0,
        h0_over_d_max=30.0,
        min_h_over_d=0.0,
        start=dict(theta1_deg=26.0, theta2_deg=44.0, lambda_mm=0.2),
        stop=dict(theta1_deg=24.0, theta2_deg=43.0, lambda_mm=0.22),
    ),
}


@pytest.mark.parametrize("case", sorted(JACOBIAN_CASES))
def test_the_jacobian_is_the_derivative_of_every_kind_of_term(case):
    """Every row kind: the points' terms (Term), the stop densities' Jacobian and the release
    truncation pseudo-residuals, and the runs' random-effect penalties."""
    from scipy.optimize._numdiff import approx_derivative

    from fakirplane.science.likelihood import solver as likelihood_solver

    design = _design_of(JACOBIAN_CASES[case], 11)
    v = likelihood_solver.starts(design, "hyperbolic")
    v[design.n_fixed :] = np.random.default_rng(1).normal(0.0, 0.01, design.n_runs)
    sigma, run_sd = np.array([0.4, 0.3]), design.run_rel_sd(0.0167)
    exact = design.jacobian(v, sigma, run_sd).toarray()
    numeric = approx_derivative(
        lambda x: design.residuals(x, sigma, run_sd), v, method="3-point", rel_step=1e-5
    )
    n_jac, n_trunc = int(design.jac_rows.sum()), int(design.trunc_rows.sum())
    kind = np.concatenate(
        [design.kind, np.full(n_jac, 10), np.full(n_trunc, 11), np.full(design.n_runs, 12)]
    )
    assert exact.shape == numeric.shape == (kind.size, v.size)
    assert n_jac > 0 and n_trunc > 0
    for k in np.unique(kind):
        rows = kind == k
        error = np.abs(exact[rows] - numeric[rows]) / (1.0 + np.abs(numeric[rows]))
        assert error.max() < 1e-4, (int(k), float(error.max()))


def test_the_jacobian_cases_between_them_hold_every_kind_of_term():
    from fakirplane.science.likelihood.series import Term

    seen = set()
    for params in JACOBIAN_CASES.values():
        seen |= set(np.unique(_design_of(params, 11).kind).tolist())
    assert seen == set(Term)


def test_a_start_is_clamped_against_the_previous_start_of_its_own_run():
    """The previous avalanche of a start is the run's, wherever the run's rows lie in the table
    (interleaved runs, a run's first start has none)."""
    from fakirplane.science.likelihood.terms import _previous_in_run

    runs = np.array(["1", "2", "1", "3", "2", "1"])
    angle = np.array([20.0, 21.0, 22.0, 23.0, 24.0, 25.0])
    np.testing.assert_array_equal(
        _previous_in_run(runs, angle), [np.nan, np.nan, 20.0, np.nan, 21.0, 22.0]
    )
    assert _previous_in_run(runs[:0], angle[:0]).size == 0
