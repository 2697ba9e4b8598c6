"""Fits of the stability law: recovery on the virtual bench, CIs, identifiability, methods."""

import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml

from fakirplane import analysis, bench
from fakirplane.contracts import FITS
from fakirplane.errors import InputError
from fakirplane.io.events import parse_avalanches
from fakirplane.io.logs import Dataset
from fakirplane.io.metadata import parse_metadata
from fakirplane.science import law
from fakirplane.science.curves import fits
from fakirplane.science.curves.least_squares import PARAMS, CurveData, fit_curve
from fakirplane.science.curves.model_comparison import compare_laws
from fakirplane.science.thickness.weighings import thickness_points

# Truth deliberately unlike the paper: lambda/d_g = 1.5, another grain size and other angles.
BOTTOM = {
    "grain_diameter_mm": 0.6,
    "start": {"theta1_deg": 23.0, "theta2_deg": 44.0, "lambda_mm": 0.9},
    "stop": {"theta1_deg": 20.5, "theta2_deg": 42.0, "lambda_mm": 0.8},
    "n_runs": 12,
    "min_h_over_d": 0.5,
}


def bench_points(params, seed):
    """Simulate a dataset on the virtual bench and infer its points, all in memory."""
    meta, events, truth = bench.simulate_dataset(params, seed)
    md = parse_metadata(bench.format_metadata(meta), "dataset.yaml")
    ev = parse_avalanches(bench.format_events(events, meta), "avalanches.csv", md)
    ds = Dataset(id=truth["dataset_id"], folder=Path("."), metadata=md, events=ev)
    return md, thickness_points(ds), truth


def scattered_points(
    seed,
    theta1=21.0,
    theta2=41.0,
    lam=0.5,
    d=0.5,
    sd=0.4,
    n_runs=8,
    per_run=10,
    which="hyperbolic",
    run_offset_sd=0.0,
    h_over_d=(1.0, 20.0),
):
    """Points scattered in angle around the law (independent, or with a shared offset per run)."""
    rng = np.random.default_rng(seed)
    angle, h, run = [], [], []
    for r in range(n_runs):
        hd = rng.uniform(*h_over_d, per_run)
        offset = run_offset_sd * rng.standard_normal()
        th = law.theta_from_h(hd * d, theta1, theta2, lam, which)
        th = th + offset + sd * rng.standard_normal(per_run)
        keep = th <= 45.0
        angle += list(th[keep])
        h += list(hd[keep] * d)
        run += [r] * int(keep.sum())
    return np.array(angle), np.array(h), np.array(run)


# ------------------------------------------------------------------ starting values and recovery


def test_start_values_come_from_the_data():
    a, h, _ = scattered_points(3, theta1=19.0, theta2=38.0, lam=1.3, d=1.0)
    s = fits.start_values(a, h)
    assert s["theta1_deg"] == pytest.approx(19.0, abs=1.0)
    assert s["lambda_mm"] == pytest.approx(1.3, rel=0.5)


@pytest.mark.parametrize("seed", [11, 12])
def test_bottom_fit_recovers_bench_truth(seed):
    _, pts, truth = bench_points(BOTTOM, seed)
    for curve in ("start", "stop"):
        fit = fits.fit_points(pts, curve).to_dict()
        true = truth["curves"][curve]
        assert fit["identified"], fit["reasons"]
        assert abs(fit["theta1_deg"] - true["theta1_deg"]) < 0.5
        assert abs(fit["lambda_mm"] / true["lambda_mm"] - 1) < 0.15
        assert fit["theta1_lo_deg"] < fit["theta1_deg"] < fit["theta1_hi_deg"]
        assert 0 < fit["lambda_lo_mm"] < fit["lambda_mm"] < fit["lambda_hi_mm"]
        assert fit["n_runs"] == 12 and fit["n_points"] == (pts["curve"] == curve).sum()


def test_fakir_fit_recovers_theta1_with_fixed_bottom_parameters():
    _, bottom_pts, _ = bench_points(BOTTOM, 21)
    fakir = {**BOTTOM, "nail_diameter_mm": 3.0, "nail_spacing_mm": 11.0, "collapse_slope": 8.0}
    _, pts, truth = bench_points(fakir, 22)
    for curve in ("start", "stop"):
        ref = fits.fit_points(bottom_pts, curve).to_dict()
        plain = fits.fit_fakir(
            pts.loc[pts.curve == curve, "angle_deg"],
            pts.loc[pts.curve == curve, "h_mm"],
            ref["theta2_deg"],
            ref["lambda_mm"],
            curve=curve,
        ).to_dict()
        full = fits.fit_points(pts, curve, reference=ref).to_dict()
        assert full["fixed"] == ["theta2", "lambda"]
        assert full["theta2_deg"] == ref["theta2_deg"] and full["lambda_mm"] == ref["lambda_mm"]
        assert abs(full["theta1_deg"] - truth["curves"][curve]["theta1_deg"]) < 0.5
        # Same estimate; the reference's uncertainty only widens the interval.
        assert full["theta1_deg"] == pytest.approx(plain["theta1_deg"])
        assert (
            full["reference_uncertainty_included"] and not plain["reference_uncertainty_included"]
        )
        w_full = full["theta1_hi_deg"] - full["theta1_lo_deg"]
        w_plain = plain["theta1_hi_deg"] - plain["theta1_lo_deg"]
        assert w_full > w_plain
        # The reference CIs are carried for the fixed parameters; unknown without a reference.
        assert full["theta2_lo_deg"] == ref["theta2_lo_deg"]
        assert math.isnan(plain["theta2_lo_deg"])


# ------------------------------------------------------------------ methods


@pytest.mark.parametrize("method", fits.METHODS)
def test_every_method_fills_the_same_fields(method):
    a, h, r = scattered_points(5)
    fit = fits.fit_bottom(a, h, run=r, method=method, seed=1, n_boot=60, steps=300, burn=100)
    d = fit.to_dict()
    # Every column of the fits table that a fit itself fills (the others describe the dataset).
    dataset_columns = {"dataset", "grain_diameter_mm", "nail_diameter_mm", "nail_spacing_mm"}
    own_columns = [c for c in FITS.columns if c not in dataset_columns]
    assert set(own_columns) >= {"curve", "theta1_deg", "lambda_hi_mm", "identified", "n_points"}
    for key in [*own_columns, "law", "method", "reasons", "n_runs", "chisqr", "aic", "bic"]:
        assert key in d, key
    assert d["method"] == method and d["fixed"] == []
    for name, unit in (("theta1", "deg"), ("theta2", "deg"), ("lambda", "mm")):
        assert d[f"{name}_lo_{unit}"] < d[f"{name}_{unit}"] < d[f"{name}_hi_{unit}"]
    # All methods agree with the covariance interval on a well-posed problem, within a factor 2.
    cov = fits.fit_bottom(a, h, run=r).to_dict()
    width = d["theta1_hi_deg"] - d["theta1_lo_deg"]
    assert 0.5 < width / (cov["theta1_hi_deg"] - cov["theta1_lo_deg"]) < 2.0
    assert d["residual_sd_deg"] == pytest.approx(0.4, rel=0.3)


@pytest.mark.parametrize("method", ["bootstrap", "emcee"])
def test_random_methods_are_reproducible_from_the_seed(method):
    a, h, r = scattered_points(6)
    kw = {"n_boot": 40, "steps": 200, "burn": 50}
    one = fits.fit_bottom(a, h, run=r, method=method, seed=7, **kw).to_dict()
    two = fits.fit_bottom(a, h, run=r, method=method, seed=7, **kw).to_dict()
    other = fits.fit_bottom(a, h, run=r, method=method, seed=8, **kw).to_dict()
    assert one == two
    assert one["theta1_lo_deg"] != other["theta1_lo_deg"]


def test_run_bootstrap_sees_correlation_within_runs():
    # A shared angle offset per run makes the points of a run correlated: the covariance
    # interval (independent points) is too narrow, the run bootstrap is not.
    # With 40 points per run the true sd of theta1 is ~2x the covariance sd (measured over 30
    # replicates: 0.18 vs 0.09 deg; run bootstrap 0.18 deg).
    a, h, r = scattered_points(8, sd=0.1, run_offset_sd=0.6, n_runs=10, per_run=40)
    cov = fits.fit_bottom(a, h, run=r).to_dict()
    boot = fits.fit_bottom(a, h, run=r, method="bootstrap", seed=2, n_boot=100).to_dict()
    assert boot["settings"]["resampled_unit"] == "run"
    w_cov = cov["theta1_hi_deg"] - cov["theta1_lo_deg"]
    w_boot = boot["theta1_hi_deg"] - boot["theta1_lo_deg"]
    assert w_boot > 1.5 * w_cov


def test_bootstrap_with_too_few_runs_reports_no_interval():
    a, h, r = scattered_points(9, n_runs=2, per_run=20)
    fit = fits.fit_bottom(a, h, run=r, method="bootstrap", seed=0, n_boot=20).to_dict()
    assert not fit["identified"]
    assert math.isnan(fit["theta1_lo_deg"]) and math.isnan(fit["theta1_hi_deg"])
    assert any("2 run" in s for s in fit["reasons"])


def test_bootstrap_of_no_resamples_reports_no_interval():
    """The library takes any n_boot (the config's schema asks for 10 or more): none gives no
    spread, as a NaN interval, not an error."""
    from fakirplane.science.curves import intervals
    from fakirplane.science.curves.least_squares import law_parameters

    a, h, r = scattered_points(9, n_runs=6, per_run=8)
    data = CurveData(h, a, "hyperbolic")
    res = fit_curve(law_parameters(21.0, 41.0, 0.5), data)
    ci, _, settings = intervals.ci_bootstrap(res, data, r, res.params.free(), 0, 0)
    assert settings["n_boot"] == 0
    assert all(math.isnan(v) for pair in ci.values() for v in pair)


def test_profile_for_a_single_parameter():
    a, h, r = scattered_points(10, theta1=24.0)
    prof = fits.fit_fakir(a, h, 41.0, 0.5, run=r, method="profile").to_dict()
    cov = fits.fit_fakir(a, h, 41.0, 0.5, run=r).to_dict()
    assert prof["identified"]
    assert prof["theta1_lo_deg"] == pytest.approx(cov["theta1_lo_deg"], abs=0.05)
    assert prof["theta1_hi_deg"] == pytest.approx(cov["theta1_hi_deg"], abs=0.05)


# ------------------------------------------------------------------ identifiability


def test_lambda_stays_positive_by_construction():
    # Truth with a tiny lambda: the data barely feel the bottom.
    a, h, r = scattered_points(12, lam=0.02, d=0.5)
    fit = fits.fit_bottom(a, h, run=r).to_dict()
    assert fit["lambda_mm"] > 0
    assert np.isnan(fit["lambda_lo_mm"]) or fit["lambda_lo_mm"] > 0


def test_theta2_far_beyond_the_data_is_not_identified():
    # Only thick layers (h / lambda from 40 to 400): the curve is almost flat at theta1, so
    # theta2 is an extrapolation and only bounded below.
    a, h, r = scattered_points(13, lam=0.05, d=0.5, h_over_d=(4.0, 40.0))
    fit = fits.fit_bottom(a, h, run=r).to_dict()
    assert not fit["identified"]
    assert any("extrapolation" in s for s in fit["reasons"])
    # Not identified: no bound of theta2 is printed as if it were measured.
    assert np.isnan(fit["theta2_hi_deg"]) and np.isnan(fit["theta2_lo_deg"])
    # theta1 is still well measured.
    assert fit["theta1_deg"] == pytest.approx(21.0, abs=0.5)
    assert np.isfinite(fit["theta1_lo_deg"])


def test_singular_covariance_gives_nan_not_a_small_error():
    # Every point at the same thickness: theta1, theta2 and lambda cannot be separated.
    rng = np.random.default_rng(0)
    h = np.full(30, 2.0)
    a = law.theta_from_h(h, 21.0, 41.0, 0.5) + 0.3 * rng.standard_normal(30)
    fit = fits.fit_bottom(a, h).to_dict()
    assert not fit["identified"]
    assert fit["reasons"]
    # The covariance is singular (or its errors astronomical): unknown bounds, not numbers.
    for key in ("theta1_lo_deg", "theta1_hi_deg", "theta2_hi_deg", "lambda_hi_mm"):
        assert np.isnan(fit[key]), key
    assert any("absurd" in s or "singular covariance" in s for s in fit["reasons"])


def test_bad_arguments():
    a, h, _ = scattered_points(1)
    with pytest.raises(ValueError, match="unknown method"):
        fits.fit_bottom(a, h, method="jackknife")
    with pytest.raises(ValueError, match="unknown law"):
        fits.fit_bottom(a, h, law="linear")
    with pytest.raises(InputError, match="3 start points cannot fit 3 parameters"):
        fits.fit_bottom(a[:3], h[:3])


def test_empty_fit_input_says_what_is_empty_and_what_to_do():
    with pytest.raises(InputError) as err:
        fits.fit_bottom([], [], curve="stop", source="dataset dg9_bottom")
    text = str(err.value)
    assert "dataset dg9_bottom" in text and "stop curve has no points" in text
    assert "fix:" in text and "exclude the dataset" in text and "Traceback" not in text
    # A points table without the curve's rows, and a curve of drained points only.
    a, h, r = scattered_points(14)
    table = pd.DataFrame({"curve": "start", "angle_deg": a, "h_mm": h, "run": r})
    with pytest.raises(InputError, match="stop curve has no points"):
        fits.fit_points(table, "stop")
    with pytest.raises(InputError, match="only 3 drained point"):
        fits.fit_bottom([40.0, 41.0, 42.0], [0.0, 0.0, 0.0])
    # Through the analysis, the curve is reported, not fatal, with the reason naming the group.
    metadata = {"lonely": {"grain_diameter_mm": 0.5, "angle_resolution_deg": 0.1}}
    result = analysis.fit_group("lonely", metadata, table.assign(dataset="lonely"))
    stop = result["curves"]["stop"]
    assert not stop["identified"] and math.isnan(stop["theta1_deg"])
    assert stop["reasons"] == [
        "dataset lonely: the stop curve has no points to fit: no layer thickness with an angle"
    ]
    assert result["curves"]["start"]["identified"]


# Drained layers: tilting goes on to 60 deg, so each of the 10 runs ends with an avalanche that
# empties the plane (a stop point at h = 0); the true theta2 of the stop curve is 45 deg.
DRAINING = {
    "grain_diameter_mm": 0.6,
    "start": {"theta1_deg": 23.0, "theta2_deg": 47.0, "lambda_mm": 0.9},
    "stop": {"theta1_deg": 20.5, "theta2_deg": 45.0, "lambda_mm": 0.8},
    "n_runs": 10,
    "min_h_over_d": 0.0,
    "max_angle_deg": 60.0,
}


def test_drained_stop_points_are_not_exact_theta2_observations():
    md, pts, truth = bench_points(DRAINING, 2)
    stops = pts[pts.curve == "stop"]
    assert (stops.h_mm == 0).sum() == 10
    fit = fits.fit_points(pts, "stop", angle_resolution_deg=md["angle_resolution_deg"]).to_dict()
    true = truth["curves"]["stop"]["theta2_deg"]
    # Fitted as exact theta2 points they gave 45.80 [45.56, 46.03]: the angles at which the
    # layers drained lie above theta2.
    assert fit["theta2_lo_deg"] < true < fit["theta2_hi_deg"]
    assert abs(fit["theta2_deg"] - true) < 0.15
    assert fit["n_drained"] == 10 and fit["n_points"] == len(stops) - 10
    assert fit["settings"]["drained_points_left_out"] == 10
    assert fit["identified"], fit["reasons"]


def test_noise_free_data_keep_the_angle_reading_error():
    """Angles exactly on the law: the residual sd is ~0, and an interval from it would have no
    width.  The reading's own sd (resolution / sqrt(12)) is the floor, so the intervals are as
    wide as those of the same points read to that resolution, and still cover the truth."""
    a, h, r = scattered_points(15, sd=0.0)
    read = np.round(a, 1)  # the same angles read to 0.1 deg
    for method in ("covariance", "profile"):
        exact = fits.fit_bottom(a, h, run=r, method=method, angle_resolution_deg=0.1).to_dict()
        rounded = fits.fit_bottom(read, h, run=r, method=method, angle_resolution_deg=0.1)
        assert exact["residual_sd_deg"] < 1e-6
        assert exact["settings"]["sigma_floored_at_deg"] == pytest.approx(0.1 / math.sqrt(12))
        for name, unit, truth in (("theta1", "deg", 21.0), ("theta2", "deg", 41.0)):
            lo, hi = exact[f"{name}_lo_{unit}"], exact[f"{name}_hi_{unit}"]
            width = rounded.ci[name][1] - rounded.ci[name][0]
            assert 0.5 * width < hi - lo < 2.0 * width, (method, name)
            assert lo < truth < hi
        assert exact["identified"], exact["reasons"]


def test_one_degree_of_freedom_is_not_identified():
    a, h, _ = scattered_points(16)
    order = np.argsort(h)
    pick = order[np.linspace(0, h.size - 1, 5).astype(int)]
    four = fits.fit_bottom(a[pick[:4]], h[pick[:4]]).to_dict()
    assert not four["identified"]
    assert any("only 1 degree of freedom" in s for s in four["reasons"])
    for key in ("theta1_lo_deg", "theta2_hi_deg", "lambda_lo_mm"):
        assert math.isnan(four[key]), key
    five = fits.fit_bottom(a[pick], h[pick]).to_dict()
    assert not any("degree of freedom" in s for s in five["reasons"])


# Layers thinner than 1.5 grains on a bottom whose lambda is ten grains: the data only see the
# thin-layer limit of the law.
THIN_ONLY = {
    "grain_diameter_mm": 0.75,
    "start": {"theta1_deg": 22.0, "theta2_deg": 46.9, "lambda_mm": 7.0},
    "stop": {"theta1_deg": 20.0, "theta2_deg": 46.3, "lambda_mm": 7.0},
    "n_runs": 12,
    "h0_over_d_min": 0.5,
    "h0_over_d_max": 1.5,
    "min_h_over_d": 0.05,
    "max_angle_deg": 60.0,
}


def test_thin_layers_only_do_not_identify_theta1():
    md, pts, truth = bench_points(THIN_ONLY, 3)
    for curve in ("start", "stop"):
        fit = fits.fit_points(pts, curve, angle_resolution_deg=0.1).to_dict()
        # Without the check the stop fit printed theta1 = 40.0 [32.7, 47.4], identified, for a
        # true 20 deg.
        assert not fit["identified"]
        assert any("thick-layer regime" in s for s in fit["reasons"]), fit["reasons"]
        for key in ("theta1_lo_deg", "theta1_hi_deg", "lambda_lo_mm", "lambda_hi_mm"):
            assert math.isnan(fit[key]), (curve, key)
        # theta2, the intercept of the thin-layer line, is still measured.
        true = truth["curves"][curve]["theta2_deg"]
        assert fit["theta2_lo_deg"] < true < fit["theta2_hi_deg"]


def test_thick_layers_alone_still_measure_theta1():
    """The curvature test does not mistake the plateau at theta1 for a thin-layer line."""
    a, h, r = scattered_points(13, lam=0.05, d=0.5, h_over_d=(4.0, 40.0))
    fit = fits.fit_bottom(a, h, run=r).to_dict()
    assert not any("thick-layer regime" in s for s in fit["reasons"])
    assert fit["theta1_lo_deg"] < 21.0 < fit["theta1_hi_deg"]


def test_run_level_term_is_the_refit_response_to_each_run_thickness_error():
    """The covariance the shared packing-fraction error adds is sum over runs of dp dp^T, dp the
    change of the fitted parameters when every h of that run is off by one sd.  (On points
    without scatter, where the Gauss-Newton curvature is the whole curvature.)"""
    a, h, r = scattered_points(17, n_runs=6, per_run=15, sd=0.0)
    rel = 1e-3  # small enough for the refits to respond linearly
    pts = fits.fit_input(a, h, r, np.full(a.size, rel))
    start = fits.start_values(a, h)
    params = fits.law_parameters(start["theta1_deg"], start["theta2_deg"], start["lambda_mm"])
    res = fit_curve(params, CurveData(pts.h, pts.angle, "hyperbolic"))
    term = fits.run_level_error(res, pts, "hyperbolic")
    base = np.array([res.params[k].value for k in res.free])
    brute = np.zeros((3, 3))
    for run in np.unique(r):
        scaled = np.where(r == run, h * math.exp(rel), h)
        moved = fit_curve(res.params, CurveData(scaled, a, "hyperbolic"))
        dp = np.array([moved.params[k].value for k in res.free]) - base
        brute += np.outer(dp, dp)
    assert term.covariance == pytest.approx(brute, rel=0.03)
    assert term.chisqr_share > 0


def test_run_level_thickness_error_enters_the_intervals():
    """Every h of a run off by a common factor (sd 5 %): over 200 replicates the sd the fit
    reports for theta2 and log lambda, the parameters the thin layers set, comes within 15 % of
    their spread when h_rel_sd_run is given (the rest is the long tail of a nonlinear fit);
    treating the points as independent reports 23-25 % too little."""
    rel = 0.05
    spread, reported, independent = ({"theta2_deg": [], "log_lambda": []} for _ in range(3))
    for seed in range(200):
        rng = np.random.default_rng(seed)
        a, h, r = scattered_points(seed, sd=0.2, n_runs=10, per_run=10, h_over_d=(0.5, 15.0))
        h = h * np.exp(rel * rng.standard_normal(10))[r]
        with_term = fits.fit_bottom(a, h, run=r, h_rel_sd_run=np.full(h.size, rel))
        without = fits.fit_bottom(a, h, run=r)
        values = {**with_term.values, "log_lambda": math.log(with_term.values["lambda_mm"])}
        for key in spread:
            spread[key].append(values[key])
            reported[key].append(with_term.sd[key])
            independent[key].append(without.sd[key])
    for key in spread:
        observed = np.std(spread[key])
        assert 0.85 < np.mean(reported[key]) / observed < 1.15, key
        assert np.mean(independent[key]) / observed < 0.8, key
    assert with_term.settings["run_level_h_error"].startswith("included")


# ------------------------------------------------------------------ model comparison


@pytest.mark.parametrize("which", law.LAWS)
def test_model_comparison_prefers_the_generating_law(which):
    params = {**BOTTOM, "law": which, "n_runs": 16}
    _, pts, _ = bench_points(params, 31)
    sel = pts[pts.curve == "start"]
    table = compare_laws(sel["angle_deg"], sel["h_mm"], run=sel["run"])
    assert list(table["law"]) == list(law.LAWS)
    assert table.loc[table["preferred"], "law"].tolist() == [which]
    assert table["akaike_weight"].sum() == pytest.approx(1.0)


# ------------------------------------------------------------------ references and the table


@pytest.mark.parametrize(
    "method, options, missing",
    [("bootstrap", {"seed": 1}, "n_boot"), ("bootstrap", {"n_boot": 50}, "seed"),
     ("emcee", {"seed": 1}, "steps")],
)  # fmt: skip
def test_resampling_methods_take_no_silent_defaults(method, options, missing):
    """The number of resamples and the seed come from the caller (the workflow: its config
    schema), never from a default of the library that could contradict it."""
    a, h, r = scattered_points(3)
    with pytest.raises(ValueError, match=missing):
        fits.fit_bottom(a, h, run=r, method=method, **options)


def test_workflow_fit_options_come_from_the_config_schema():
    from conftest import REPO
    from snakemake.utils import validate

    config = yaml.safe_load((REPO / "config/config.yaml").read_text())
    config["uncertainty"] = {"method": "bootstrap"}  # everything else left to the schema
    validate(config, str(REPO / "workflow/schemas/config.schema.yaml"))
    options = analysis.fit_options(config["uncertainty"])
    assert options == {"method": "bootstrap", "seed": 20121212, "n_boot": 1000, "steps": 2000}


def test_fits_table_columns():
    a, h, r = scattered_points(2)
    b = fits.fit_bottom(a, h, run=r, curve="stop").to_dict()
    f = fits.fit_fakir(
        a, h, b["theta2_deg"], b["lambda_mm"], run=r, curve="stop", reference=b
    ).to_dict()
    identity = {"grain_diameter_mm": 0.5}
    results = [
        {
            **identity,
            "dataset": "z_fakir",
            "nail_diameter_mm": 2.0,
            "nail_spacing_mm": 7.07,
            "reference_dataset": "a_bottom",
            "curves": {"stop": f},
        },
        {
            **identity,
            "dataset": "a_bottom",
            "nail_diameter_mm": None,
            "nail_spacing_mm": None,
            "reference_dataset": None,
            "curves": {"stop": b},
        },
    ]
    table = analysis.fits_table(results)
    assert tuple(table.columns[: len(FITS.columns)]) == FITS.columns
    assert list(table["dataset"]) == ["a_bottom", "z_fakir"]
    assert table.loc[1, "fixed"] == "theta2;lambda" and table.loc[0, "fixed"] == ""
    assert np.isnan(table.loc[0, "nail_spacing_mm"]) and table.loc[1, "nail_spacing_mm"] == 7.07
    assert table["identified"].dtype == bool
    # The catalog's link travels as columns: later stages join on them.
    assert list(table["is_fakir"]) == [False, True]
    assert table.loc[1, "reference_dataset"] == "a_bottom"


# ------------------------------------------------------------------ coverage


@pytest.mark.slow
def test_covariance_intervals_cover_the_bench_truth():
    """>= 100 bench replicates (per-run packing scatter, trigger and stop scatter, censoring by
    the tilt, resolutions): the default covariance CI of theta1 covers the truth 90-98%."""
    n = 120
    hits = {(c, p): 0 for c in ("start", "stop") for p in PARAMS}
    for i in range(n):
        _, pts, truth = bench_points(BOTTOM, 5000 + i)
        for curve in ("start", "stop"):
            fit = fits.fit_points(pts, curve).to_dict()
            true = truth["curves"][curve]
            for p, unit in (("theta1", "deg"), ("theta2", "deg"), ("lambda", "mm")):
                lo, hi = fit[f"{p}_lo_{unit}"], fit[f"{p}_hi_{unit}"]
                hits[(curve, p)] += bool(lo <= true[f"{p}_{unit}"] <= hi)
    cover = {k: v / n for k, v in hits.items()}
    print("coverage95:", cover)
    for curve in ("start", "stop"):
        assert 0.90 <= cover[(curve, "theta1")] <= 0.98, cover
        # theta2 and lambda: reported above, held to a looser band.
        assert 0.85 <= cover[(curve, "theta2")] <= 0.99, cover
        assert 0.85 <= cover[(curve, "lambda")] <= 0.99, cover


def test_points_table_fit_ignores_other_curve():
    a, h, r = scattered_points(4)
    pts = pd.DataFrame({"curve": "start", "angle_deg": a, "h_mm": h, "run": r})
    other = pts.assign(curve="stop", angle_deg=pts["angle_deg"] - 3.0)
    both = pd.concat([pts, other], ignore_index=True)
    fs = fits.fit_points(both, "start").to_dict()
    ft = fits.fit_points(both, "stop").to_dict()
    assert fs["n_points"] == len(pts) and ft["theta1_deg"] < fs["theta1_deg"] - 1.0


@pytest.mark.parametrize("curve_law", law.LAWS)
@pytest.mark.parametrize(
    "free", [("theta1_deg", "theta2_deg", "log_lambda_mm"), ("theta1_deg",), ("theta2_deg",)]
)
def test_residual_jacobian_matches_central_differences(curve_law, free):
    from fakirplane.science.curves.least_squares import law_parameters, residual, residual_jacobian

    rng = np.random.default_rng(3)
    h = np.concatenate([[0.0], rng.uniform(0.05, 8.0, 30), [40.0]])
    data = CurveData(h, 25.0 + rng.normal(0, 0.3, h.size), curve_law)
    params = law_parameters(22.0, 31.0, 0.7)
    for name in params:
        params[name].fitted = name in free
    jac = residual_jacobian(params, data)
    assert jac.shape == (h.size, len(free))
    for j, name in enumerate(free):
        step = 1e-6
        up, down = params.copy(), params.copy()
        up[name].value += step
        down[name].value -= step
        numeric = (residual(up, data) - residual(down, data)) / (2 * step)
        np.testing.assert_allclose(jac[:, j], numeric, rtol=1e-6, atol=1e-8)


def test_residual_jacobian_is_zero_where_the_law_is_undefined():
    from fakirplane.science.curves.least_squares import (
        INVALID_RESIDUAL_DEG,
        law_parameters,
        residual,
        residual_jacobian,
    )

    data = CurveData(np.array([0.5, 1.0]), np.array([25.0, 24.0]), "hyperbolic")
    params = law_parameters(22.0, 31.0, 0.7)
    params["theta2_deg"].value = 95.0  # outside the law's domain: every residual invalid
    assert np.all(residual(params, data) == INVALID_RESIDUAL_DEG)
    assert np.all(residual_jacobian(params, data) == 0.0)


def test_exact_jacobian_reaches_the_finite_difference_optimum():
    """Levenberg-Marquardt on the exact Jacobian and trf on finite differences find the same
    optimum of a bench curve (within the tolerance of the fits, 1e-7 relative)."""
    from fakirplane.science.curves.least_squares import law_parameters, least_squares, residual

    _, pts, _ = bench_points(BOTTOM, 11)
    sel = pts[pts["curve"] == "start"]
    data = CurveData(sel["h_mm"].to_numpy(float), sel["angle_deg"].to_numpy(float), "hyperbolic")
    start = fits.start_values(data.angle, data.h, "hyperbolic")
    params = law_parameters(start["theta1_deg"], start["theta2_deg"], start["lambda_mm"])
    exact = fit_curve(params, data)
    numeric = least_squares(lambda p: residual(p, data), params)
    for name in params:
        assert exact.params[name].value == pytest.approx(numeric.params[name].value, rel=1e-7)
    assert exact.sum_of_squares == pytest.approx(numeric.sum_of_squares, rel=1e-9)


def _fakir_curve(seed, noise_deg):
    """theta1 fitted alone on points of a fakir-like curve, theta2 and lambda held: (params at
    the optimum, the data)."""
    from fakirplane.science.curves.least_squares import law_parameters

    rng = np.random.default_rng(seed)
    h = rng.uniform(0.3, 9.0, 40)
    angle = law.theta_from_h(h, 27.0, 44.0, 0.8) + noise_deg * rng.standard_normal(h.size)
    data = CurveData(h, angle, "hyperbolic")
    res = fit_curve(law_parameters(26.0, 44.0, 0.8, False, False), data)
    return res.params, data


def _refit_derivative(params, data, name, step):
    """d theta1 / d (held parameter) by central differences of two refits."""
    est = []
    for sign in (1, -1):
        moved = params.copy()
        moved[name].value += sign * step
        est.append(fit_curve(moved, data).params["theta1_deg"].value)
    return (est[0] - est[1]) / (2 * step)


@pytest.mark.parametrize(("noise_deg", "rel"), [(0.0, 1e-6), (0.4, 0.03)])
def test_optimum_sensitivity_is_the_derivative_of_the_refit(noise_deg, rel):
    """The linearised sensitivity of the fitted theta1 to the held theta2 and log lambda is the
    derivative of the refitted optimum: exact on points on the curve (Gauss-Newton drops only
    the residuals' curvature term), within 3 % at 0.4 deg of scatter."""
    from fakirplane.science.curves.least_squares import optimum_sensitivity

    params, data = _fakir_curve(5, noise_deg)
    held = ["theta2_deg", "log_lambda_mm"]
    derivs = optimum_sensitivity(params, data, held)
    assert derivs.shape == (1, 2)
    for j, name in enumerate(held):
        numeric = _refit_derivative(params, data, name, 1e-4)
        assert derivs[0, j] == pytest.approx(numeric, rel=rel)
        assert derivs[0, j] < 0  # a higher theta2 or a longer lambda leaves less for theta1


def test_optimum_sensitivity_of_an_unidentified_optimum_is_nan():
    from fakirplane.science.curves.least_squares import law_parameters, optimum_sensitivity

    # theta1 weighs nothing at h = 0 (the curve is at theta2 whatever theta1)
    data = CurveData(np.zeros(5), np.full(5, 40.0), "hyperbolic")
    params = law_parameters(25.0, 40.0, 0.8, False, False)
    assert np.isnan(optimum_sensitivity(params, data, ["theta2_deg"])).all()


def test_a_known_sigma_rescales_the_covariance_without_moving_the_optimum():
    from fakirplane.science.curves.least_squares import law_parameters, with_covariance

    a, h, _ = scattered_points(7)
    data = CurveData(h, a, "hyperbolic")
    start = fits.start_values(a, h)
    res = fit_curve(
        law_parameters(start["theta1_deg"], start["theta2_deg"], start["lambda_mm"]), data
    )
    known = CurveData(h, a, "hyperbolic", sigma_deg=0.25)
    refit = fit_curve(res.params, known)
    scaled = with_covariance(res, 0.25)
    # the refit stops within its tolerance of the optimum: its Jacobian differs by ~1e-6
    np.testing.assert_allclose(scaled.covariance, refit.covariance, rtol=1e-5)
    variance = res.sum_of_squares / (a.size - 3)
    np.testing.assert_allclose(scaled.covariance, res.covariance * 0.25**2 / variance, rtol=1e-12)
    assert scaled.params.values_by_name() == res.params.values_by_name()
    assert res.params["theta1_deg"].se != scaled.params["theta1_deg"].se  # a copy


@pytest.mark.parametrize(("curve", "free_shape"), [("start", 3), ("stop", 3), ("start", 1)])
def test_batched_refits_find_the_one_at_a_time_optima(curve, free_shape):
    """The run bootstrap's refits all at once (batch_fit) and one at a time (least_squares.fit_curve
    on the resampled points) reach the same optima: within 1e-3 of the spread of the
    resamples, which is where MINPACK's own tolerance (ftol 1e-8) leaves a flat direction;
    and the same bootstrap sd within 1e-4 relative."""
    from fakirplane.science.curves import batch_fit, intervals
    from fakirplane.science.curves.least_squares import law_parameters

    _, pts, _ = bench_points(BOTTOM, 5)
    sel = pts[pts["curve"] == curve]
    data = CurveData(
        sel["h_mm"].to_numpy(float), sel["angle_deg"].to_numpy(float), "hyperbolic", 0.1
    )
    truth = BOTTOM[curve]
    params = law_parameters(
        truth["theta1_deg"] + 1,
        truth["theta2_deg"] - 1,
        truth["lambda_mm"] * 1.2,
        fit_theta2=free_shape == 3,
        fit_lambda=free_shape == 3,
    )
    res = fit_curve(params, data)
    labels, inverse = np.unique(sel["run"].to_numpy(), return_inverse=True)
    rng = np.random.default_rng(3)
    picks = rng.integers(0, labels.size, (60, labels.size))
    x, ok = batch_fit.fit_weighted(
        res.params, data, batch_fit.run_weights(inverse, picks, labels.size)
    )
    assert ok.all()
    free = res.params.free()
    one_at_a_time = []
    for pick in picks:
        idx = np.concatenate([np.flatnonzero(inverse == i) for i in pick])
        est = intervals._refit(data.subset(idx), res.params)
        one_at_a_time.append([est[k] for k in free])
    one_at_a_time = np.array(one_at_a_time)
    spread = one_at_a_time.std(axis=0, ddof=1)
    assert np.max(np.abs(x - one_at_a_time) / spread) < 1e-3
    np.testing.assert_allclose(x.std(axis=0, ddof=1), spread, rtol=1e-4)
    # all weights one: the fit itself
    x1, ok1 = batch_fit.fit_weighted(res.params, data, np.ones((1, data.h.size)))
    assert ok1.all()
    for value, k in zip(x1[0], free, strict=True):
        assert value == pytest.approx(res.params[k].value, abs=1e-4 * res.params[k].se)


def test_batched_refits_flag_what_they_cannot_settle():
    """A refit whose optimum lies beyond the bounds, or whose weights leave too few points
    for its free parameters, is flagged for the one-at-a-time fit, not returned as settled."""
    from fakirplane.science.curves import batch_fit
    from fakirplane.science.curves.least_squares import law_parameters

    h = np.array([0.5, 1.0, 2.0, 4.0, 8.0, 16.0])
    angle = law.theta_from_h(h, 22.0, 40.0, 0.7, "hyperbolic")
    data = CurveData(h, angle, "hyperbolic")
    params = law_parameters(22.0, 40.0, 0.7)
    params["theta2_deg"].upper = 30.0  # the optimum (40 deg) beyond the bound
    weights = np.vstack([np.ones(6), [1, 1, 0, 0, 0, 0]])  # the second: 2 points, 3 parameters
    _, ok = batch_fit.fit_weighted(params, data, weights)
    assert not ok[0]
    assert not ok[1]
    # each row on its own: a settled refit beside an unsettled one stays settled
    params["theta2_deg"].upper = 89.9
    x, ok = batch_fit.fit_weighted(params, data, np.vstack([weights[1], np.ones(6)]))
    assert ok.tolist() == [False, True]
    assert x[1] == pytest.approx([22.0, 40.0, math.log(0.7)], abs=1e-6)


def test_a_step_far_out_in_log_lambda_is_an_invalid_region_not_a_crash():
    """The optimiser may try log(lambda) = 1000 mm: exp overflows; the residual stays finite."""
    from fakirplane.science.curves.least_squares import law_parameters, residual

    data = CurveData(
        angle=np.array([30.0, 28.0, 26.0]), h=np.array([1.0, 2.0, 4.0]), law="hyperbolic"
    )
    params = law_parameters(25.0, 45.0, 1.0)
    params["log_lambda_mm"].value = 1000.0
    assert np.all(np.isfinite(residual(params, data)))
