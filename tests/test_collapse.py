"""The collapse of Delta tan(theta1), h_s, the power law and the critical thickness."""

import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from fakirplane import analysis, bench
from fakirplane.domain import Entry, build_catalog
from fakirplane.errors import InputError
from fakirplane.io.events import parse_avalanches
from fakirplane.io.logs import Dataset
from fakirplane.io.metadata import parse_metadata
from fakirplane.science.collapse import critical
from fakirplane.science.collapse import weighted_line as collapse
from fakirplane.science.thickness.weighings import thickness_points
from fakirplane.study.joint_least_squares import joint_fit


def _row(
    dataset, d, curve, theta1, sd=0.2, spacing=None, nail=None, theta2=45.0, lam=None, ref=None
):
    """One row of a fits table; a fakir row names its bottom reference, as the catalog does."""
    half = 1.959963984540054 * sd
    return {
        "dataset": dataset,
        "curve": curve,
        "grain_diameter_mm": d,
        "nail_diameter_mm": math.nan if nail is None else nail,
        "nail_spacing_mm": math.nan if spacing is None else spacing,
        "theta1_deg": theta1,
        "theta1_lo_deg": theta1 - half,
        "theta1_hi_deg": theta1 + half,
        "theta2_deg": theta2,
        "theta2_lo_deg": theta2 - 2.0,
        "theta2_hi_deg": theta2 + 2.0,
        "lambda_mm": lam or d,
        "lambda_lo_mm": 0.8 * (lam or d),
        "lambda_hi_mm": 1.2 * (lam or d),
        "fixed": "" if spacing is None else "theta2;lambda",
        "identified": True,
        "n_points": 50,
        "reference_dataset": ref,
        "is_fakir": spacing is not None,
    }


def _exact_table(slope=7.0, nail=2.5, spacings=(10.0, 16.0), grains=(0.3, 0.5, 0.8), sd=0.2):
    """A fits table whose theta1 shifts follow the collapse exactly."""
    rows = []
    for d in grains:
        for curve, t1 in (("start", 24.0), ("stop", 21.5)):
            rows.append(_row(f"b{d}", d, curve, t1, sd=sd))
            for sp in spacings:
                x = nail * d / sp**2
                t = math.degrees(math.atan(math.tan(math.radians(t1)) + slope * x))
                rows.append(
                    _row(f"f{d}_{sp}", d, curve, t, sd=sd, spacing=sp, nail=nail, ref=f"b{d}")
                )
    return pd.DataFrame(rows)


def test_collapse_points_and_propagated_sd():
    table = pd.DataFrame(
        [
            _row("bot", 0.5, "start", 24.0, sd=0.3),
            _row("fak", 0.5, "start", 26.0, sd=0.4, spacing=10.0, nail=2.0, ref="bot"),
        ]
    )
    pts = collapse.collapse_points(table)
    assert len(pts) == 1
    p = pts.iloc[0]
    t, t0 = math.tan(math.radians(26.0)), math.tan(math.radians(24.0))
    assert p["delta_tan_theta1"] == pytest.approx(t - t0)
    sd = math.hypot(
        math.radians(0.4) / math.cos(math.radians(26.0)) ** 2,
        math.radians(0.3) / math.cos(math.radians(24.0)) ** 2,
    )
    assert p["delta_tan_theta1_sd"] == pytest.approx(sd, rel=1e-9)
    assert p["x_D_dg_over_spacing2"] == pytest.approx(2.0 * 0.5 / 100.0, rel=1e-6)
    assert p["reference_dataset"] == "bot"


def test_theta1_sd_column_takes_precedence_over_ci():
    bot = _row("bot", 0.5, "stop", 22.0)
    fak = _row("f", 0.5, "stop", 23.0, spacing=8, nail=2, ref="bot")
    fak["theta1_sd_deg"] = 1.0
    pts = collapse.collapse_points(pd.DataFrame([bot, fak]))
    expected = math.radians(1.0) / math.cos(math.radians(23.0)) ** 2
    assert pts.iloc[0]["tan_theta1_sd"] == pytest.approx(expected)


def test_missing_bottom_reference_names_the_dataset():
    table = pd.DataFrame(
        [
            _row("bot", 0.5, "start", 24.0),
            _row("lonely", 0.9, "start", 26.0, spacing=10.0, nail=2.0),
            _row("other", 0.5, "stop", 26.0, spacing=10.0, nail=2.0, ref="bot"),
        ]
    )
    with pytest.raises(InputError) as err:
        collapse.collapse_points(table)
    text = str(err.value)
    assert "'lonely'" in text and "'other'" in text and "2 problems" in text
    assert "'bot'" in text  # other's reference has no stop fit
    with pytest.raises(InputError, match="lonely"):
        critical.critical_height(table)


def test_slope_through_origin_exact_and_per_spacing():
    table = _exact_table(slope=7.0)
    pts = collapse.collapse_points(table)
    out = collapse.collapse_summary(pts, alpha=5.0, alpha_sd=1.0)
    assert out["slope"] == pytest.approx(7.0, rel=1e-9)
    assert out["n_points"] == 12 and not out["ci_scaled"]
    lo, hi = out["slope_ci95"]
    assert lo < 7.0 < hi
    for ps in out["per_spacing"]:
        assert ps["slope_per_mm"] == pytest.approx(7.0 * 2.5 / ps["nail_spacing_mm"] ** 2)
        assert ps["slope_per_mm"] == pytest.approx(ps["slope_from_collapse_per_mm"])
    assert [p["nail_spacing_mm"] for p in out["per_spacing"]] == [10.0, 16.0]
    assert out["by_curve"]["start"]["slope"] == pytest.approx(7.0)
    # h_s / d_g = slope / alpha; alpha's 20 % dominates its relative error.
    assert out["h_s_over_d"] == pytest.approx(1.4)
    assert out["h_s_over_d_sd"] / 1.4 == pytest.approx(
        math.hypot(out["slope_sd"] / 7.0, 0.2), rel=1e-9
    )
    assert out["h_s_over_d_ci95"][0] < 1.4 < out["h_s_over_d_ci95"][1]
    assert out["alpha_h_s_over_d"] == out["slope"]
    # Exact points: the power law is the line itself.
    assert out["power_law"]["beta"] == pytest.approx(1.0, abs=1e-6)


def test_weighted_slope_formula_and_chi2_scaling():
    x = np.array([0.01, 0.02, 0.03, 0.04])
    sd = np.array([0.01, 0.02, 0.01, 0.02])
    y = 5.0 * x + np.array([0.02, -0.03, 0.025, -0.01])  # scatter beyond the stated sds
    f = collapse.weighted_slope_through_origin(x, y, sd)
    w = 1 / sd**2
    s = np.sum(w * x * y) / np.sum(w * x * x)
    chi2 = np.sum(w * (y - s * x) ** 2) / 3
    assert f["slope"] == pytest.approx(s)
    assert f["ci_scaled"] and f["chi2_reduced"] == pytest.approx(chi2)
    assert f["slope_sd"] == pytest.approx(math.sqrt(chi2 / np.sum(w * x * x)))
    half = (f["slope_ci95"][1] - f["slope_ci95"][0]) / 2
    assert half == pytest.approx(3.182446305284263 * f["slope_sd"])  # t(3)
    small = collapse.weighted_slope_through_origin(x, 5.0 * x, sd)
    assert not small["ci_scaled"]
    assert small["slope_sd"] == pytest.approx(1 / math.sqrt(np.sum(w * x * x)))
    # NaN uncertainties are left out and counted.
    g = collapse.weighted_slope_through_origin(np.r_[x, 0.05], np.r_[y, 1.0], np.r_[sd, np.nan])
    assert g["n_excluded"] == 1 and g["slope"] == pytest.approx(s)


def test_power_law_recovers_a_sublinear_exponent():
    rng = np.random.default_rng(4)
    x = np.geomspace(0.002, 0.05, 16)
    sd = np.full_like(x, 0.002)
    y = 2.0 * x**0.8 + sd * rng.standard_normal(x.size)
    f = collapse.power_law_fit(x, y, sd)
    assert f["identified"]
    assert f["beta_ci95"][0] < 0.8 < f["beta_ci95"][1]
    assert f["beta_ci95"][1] < 1.0  # sublinear, and the data say so
    lin = collapse.power_law_fit(x, 6.0 * x + sd * rng.standard_normal(x.size), sd)
    assert lin["beta_ci95"][0] < 1.0 < lin["beta_ci95"][1]
    assert not collapse.power_law_fit(x[:2], y[:2], sd[:2])["identified"]


def test_critical_height_is_the_exact_crossover_by_hand():
    table = pd.DataFrame(
        [
            _row("bot", 0.5, "start", 24.0, theta2=48.0, lam=0.6),
            _row("fak", 0.5, "start", 27.0, spacing=8.0, nail=2.0, theta2=48.0, ref="bot"),
        ]
    )
    hc = critical.critical_height(table, alpha=5.0)
    r = hc.iloc[0]
    t0, t1, t2 = (math.tan(math.radians(a)) for a in (24.0, 27.0, 48.0))
    # 1 + h_c / lambda = (tan theta2 - tan theta1(Delta)) / (tan theta1(Delta) - tan theta1_inf),
    # with lambda the reference's (the fakir row's own lambda is not used)
    ratio = (t2 - t1) / (t1 - t0)
    assert r["bottom_to_forest_ratio"] == pytest.approx(ratio, rel=1e-12)
    assert r["crossover"]
    assert r["h_c_mm"] == pytest.approx(0.6 * (ratio - 1), rel=1e-12)
    assert r["h_c_over_d"] == pytest.approx(r["h_c_mm"] / 0.5, rel=1e-12)
    assert r["delta_tan_theta1"] == pytest.approx(t1 - t0) and r["lambda_mm"] == 0.6
    # eq. (6), the scaling: (tan theta2 - tan theta1) / alpha * Delta^2 / (D d_g), no interval
    assert r["h_c_scaling_over_d"] == pytest.approx((t2 - t1) / 5.0 * 64.0 / (2.0 * 0.5))
    assert r["spacing2_over_D_dg"] == pytest.approx(64.0)
    assert r["h_c_over_d_lo"] < r["h_c_over_d"] < r["h_c_over_d_hi"]
    assert r["h_c_lo_mm"] == pytest.approx(r["h_c_over_d_lo"] * 0.5)
    # A ratio: the interval is longer above the estimate than below it.
    assert r["h_c_over_d_hi"] - r["h_c_over_d"] > r["h_c_over_d"] - r["h_c_over_d_lo"]
    # alpha enters the scaling only.
    other = critical.critical_height(table, alpha=2.5).iloc[0]
    assert other["h_c_mm"] == r["h_c_mm"]
    assert other["h_c_scaling_over_d"] == pytest.approx(2 * r["h_c_scaling_over_d"])


def test_crossover_at_its_extremes():
    t2, lam = 1.0, 0.7
    # R -> 1+: h_c -> 0+, continuously, and exactly no crossover at R = 1
    for eps in (1e-3, 1e-6, 1e-9, 1e-12):
        delta = 0.2
        t1 = t2 - delta * (1 + eps)
        c = critical.crossover_thickness(t1, t2, delta, lam)
        assert c.crossover and 0 < c.h_c_mm == pytest.approx(lam * eps, rel=1e-3)
    at_one = critical.crossover_thickness(t2 - 0.2, t2, 0.2, lam)
    assert not at_one.crossover and math.isnan(at_one.h_c_mm)
    assert at_one.regime == critical.FOREST_EVERYWHERE
    # Delta tan theta1 -> 0+: h_c -> infinity, monotonically
    h = [critical.crossover_thickness(0.5, t2, d, lam).h_c_mm for d in (1e-2, 1e-4, 1e-8, 1e-300)]
    assert np.all(np.diff(h) > 0) and h[-1] > 1e299 and np.isfinite(h).all()
    assert h[1] == pytest.approx(lam * (0.5 / 1e-4 - 1))
    # the forest lifts theta1 above theta2: the forest term wins at every thickness
    above = critical.crossover_thickness(1.1, t2, 0.3, lam)
    assert not above.crossover and above.ratio < 0 and math.isnan(above.h_c_mm)
    assert above.regime == critical.FOREST_EVERYWHERE
    # no stabilisation at all, and inputs that are not numbers
    for delta in (0.0, -0.01):
        none = critical.crossover_thickness(0.5, t2, delta, lam)
        assert not none.crossover and none.regime == critical.NO_FOREST_EFFECT
    assert critical.crossover_thickness(math.nan, t2, 0.1, lam).regime == critical.UNDETERMINED


def _errors(theta1, theta1_inf, theta2, sd_fit, sd_ref, lam_sd=0.05):
    return collapse.FakirErrors(
        theta1, theta1_inf, theta2, sd_fit, 0.0, 0.0, np.diag([sd_ref, sd_ref, lam_sd]) ** 2
    )


def test_crossover_interval_reaches_zero_and_infinity():
    # Delta tan theta1 within its error of 0: the forest may not matter at any thickness.
    weak = _errors(24.3, 24.0, 48.0, 0.3, 0.3)
    lo, hi = critical.crossover_interval_mm(weak, 0.5)
    assert 0 < lo < hi == math.inf
    # The forest term within its error of the bottom term at h = 0: h_c may be 0.
    strong = _errors(36.5, 24.0, 48.0, 1.0, 1.0)
    best = critical.crossover_thickness(
        *(math.tan(math.radians(a)) for a in (36.5, 48.0)),
        math.tan(math.radians(36.5)) - math.tan(math.radians(24.0)),
        0.5,
    )
    assert best.crossover
    lo, hi = critical.crossover_interval_mm(strong, 0.5)
    assert lo == 0.0 < best.h_c_mm < hi < math.inf


def test_crossover_interval_covers_like_the_error_model_says():
    """The test-inversion interval equals the 2.5-97.5 % range of h_c over draws of the tangents
    and lambda from the same (linear) error model, where the delta method would not."""
    e = _errors(25.0, 24.0, 46.0, 0.15, 0.12, lam_sd=0.08)
    lam = 0.7
    lo, hi = critical.crossover_interval_mm(e, lam)
    rng = np.random.default_rng(1)
    n = 200_000
    ref = rng.multivariate_normal([24.0, 46.0, math.log(lam)], e.reference_cov, n)
    t1 = np.tan(np.radians(25.0 + e.fit_sd * rng.standard_normal(n)))
    t0, t2 = np.tan(np.radians(ref[:, 0])), np.tan(np.radians(ref[:, 1]))
    delta = t1 - t0
    h = np.where(delta > 0, np.exp(ref[:, 2]) * ((t2 - t1) / delta - 1), np.inf)
    q_lo, q_hi = np.percentile(h, [2.5, 97.5])
    assert lo == pytest.approx(q_lo, rel=0.03) and hi == pytest.approx(q_hi, rel=0.03)


# ------------------------------------------------------------------ recovery on the bench

GRAINS = {  # bottom truths unlike the paper's: lambda = 1.3 d_g, other angles
    0.3: ((23.5, 52.0), (21.0, 50.5)),
    0.5: ((24.5, 47.0), (22.0, 45.5)),
    0.8: ((22.5, 43.0), (20.0, 41.5)),
}
NAIL_MM, SPACINGS_MM, SLOPE = 2.5, (10.0, 16.0), 7.0


def _bench_study(seed):
    """Bottom and two fakir planes per grain size, fitted as the workflow does."""
    datasets, truths = [], {}
    metas = {}
    for i, (d, ((s1, s2), (r1, r2))) in enumerate(GRAINS.items()):
        base = {
            "grain_diameter_mm": d,
            "start": {"theta1_deg": s1, "theta2_deg": s2, "lambda_mm": 1.3 * d},
            "stop": {"theta1_deg": r1, "theta2_deg": r2, "lambda_mm": 1.3 * d},
            "n_runs": 14,
            "min_h_over_d": 0.5,
        }
        planes = [("bottom", {})] + [
            (
                f"S{sp:g}",
                {"nail_diameter_mm": NAIL_MM, "nail_spacing_mm": sp, "collapse_slope": SLOPE},
            )
            for sp in SPACINGS_MM
        ]
        for j, (label, extra) in enumerate(planes):
            meta, events, truth = bench.simulate_dataset({**base, **extra}, seed + 10 * i + j)
            md = parse_metadata(bench.format_metadata(meta), "dataset.yaml")
            ev = parse_avalanches(bench.format_events(events, meta), "avalanches.csv", md)
            ds_id = f"d{d}_{label}"
            pts = thickness_points(Dataset(ds_id, Path("."), md, ev))
            datasets.append((ds_id, md, pts))
            metas[ds_id] = md
            truths[ds_id] = truth
    catalog = build_catalog(Entry(i, Path(i), m) for i, m in metas.items())
    results = analysis.two_stage_fits(catalog, {i: pts for i, _, pts in datasets})
    return datasets, analysis.fits_table(list(results.values())), truths


@pytest.fixture(scope="module")
def study():
    return _bench_study(700)


def test_collapse_slope_recovered_on_the_bench(study):
    datasets, table, truths = study
    for _, row in table.iterrows():
        true = truths[row["dataset"]]["curves"][row["curve"]]
        assert abs(row["theta1_deg"] - true["theta1_deg"]) < 0.5, row["dataset"]
    pts = collapse.collapse_points(table)
    assert len(pts) == len(GRAINS) * len(SPACINGS_MM) * 2
    out = collapse.collapse_summary(pts)
    assert abs(out["slope"] / SLOPE - 1) < 0.05, out
    assert out["slope_ci95"][0] < SLOPE < out["slope_ci95"][1]
    for ps in out["per_spacing"]:
        assert ps["slope_per_mm"] == pytest.approx(
            SLOPE * NAIL_MM / ps["nail_spacing_mm"] ** 2, rel=0.1
        )
    hc = critical.critical_height(table)
    assert len(hc) == len(pts) and hc["crossover"].any()
    assert (hc.loc[hc["crossover"], "h_c_over_d"] > 0).all()
    assert hc.loc[~hc["crossover"], "h_c_mm"].isna().all()


def _catalog_and_points(datasets):
    catalog = build_catalog(Entry(i, Path(i), md) for i, md, _ in datasets)
    return catalog, {i: pts for i, _, pts in datasets}


def test_joint_fit_recovers_the_slope(study):
    datasets, _, _ = study
    joint = joint_fit(*_catalog_and_points(datasets))
    assert joint["identified"], joint["reasons"]
    assert abs(joint["slope"] / SLOPE - 1) < 0.05, joint
    lo, hi = joint["slope_ci95"]
    assert lo < joint["slope"] < hi and hi - lo < 0.2 * SLOPE
    assert len(joint["groups"]) == 2 * len(GRAINS)
    for g in joint["groups"]:
        (s1, _), (r1, _) = GRAINS[g["grain_diameter_mm"]]
        assert g["theta1_inf_deg"] == pytest.approx(s1 if g["curve"] == "start" else r1, abs=0.5)


def test_joint_fit_needs_a_bottom_plane(study):
    datasets, _, _ = study
    # Fakir planes alone have no reference: the catalog refuses them before any fit.
    fakir_only = [d for d in datasets if d[1].get("nail_spacing_mm") is not None]
    with pytest.raises(InputError, match="has no reference"):
        _catalog_and_points(fakir_only[:2])
    # A bottom plane without stop points leaves its series' stop curve without a reference.
    catalog, points = _catalog_and_points(datasets)
    bottom = next(i for i, md, _ in datasets if md.get("nail_spacing_mm") is None)
    points[bottom] = points[bottom][points[bottom]["curve"] == "start"]
    grain = catalog.entries[bottom].grain_diameter_mm
    with pytest.raises(InputError, match=f"no plane without nails for d_g = {grain:g} mm, stop"):
        joint_fit(catalog, points)
    # Points of a dataset the catalog does not hold: refused, not a KeyError.
    with pytest.raises(InputError, match="dataset 'ghost' is not in the catalog"):
        joint_fit(catalog, {**points, "ghost": points[bottom]})


def test_shared_reference_correlation_is_propagated(study):
    # The fakir theta1 and theta1_inf share the reference's theta2 and lambda; their errors
    # largely cancel in the difference, so the correlated sd is smaller than the quadrature
    # sum, and the scatter about the collapse line agrees with it (reduced chi2 near 1).
    _, table, _ = study
    pts = collapse.collapse_points(table)
    assert (pts["delta_sd_method"] == "correlated").all()
    naive = np.hypot(pts["tan_theta1_sd"], pts["tan_theta1_inf_sd"])
    assert (pts["delta_tan_theta1_sd"] < naive).all()
    out = collapse.collapse_summary(pts)
    assert 0.3 < out["chi2_reduced"] < 3.0
    # Without the sensitivity columns the sd falls back to the (larger) quadrature sum.
    bare = collapse.collapse_points(table.drop(columns=["dtheta1_dtheta2"]))
    assert (bare["delta_sd_method"] == "independent").all()
    assert np.allclose(bare["delta_tan_theta1_sd"], naive)
