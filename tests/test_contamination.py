"""Contaminated logs: the bench's early triggers and outlying releases, and the likelihood's
two-component mixture per point that survives them (science.likelihood.contamination)."""

import math
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
import yaml

from fakirplane import bench
from fakirplane.errors import InputError
from fakirplane.io.events import parse_avalanches
from fakirplane.io.logs import Dataset
from fakirplane.io.metadata import parse_metadata
from fakirplane.science.law import theta_from_h
from fakirplane.science.likelihood import contamination as mix
from fakirplane.science.likelihood.censoring import run_ends
from fakirplane.science.likelihood.series import fit_series_ml, plane_data
from fakirplane.science.thickness.weighings import thickness_points

ROOT = Path(__file__).resolve().parents[1]
PLANE = dict(
    grain_diameter_mm=0.75,
    n_runs=16,
    start=dict(theta1_deg=25.4, theta2_deg=46.9, lambda_mm=0.71),
    stop=dict(theta1_deg=22.7, theta2_deg=46.3, lambda_mm=0.79),
)


def series(seed: int, **contamination):
    """The calibration's three planes of d_g = 0.75 mm, simulated with the given bench
    contamination: (PlaneData list, bench truths by dataset id)."""
    calibration = yaml.safe_load((ROOT / "config/bench/paper.yaml").read_text())
    planes, truths = [], {}
    for did, params, s in bench.params.expand_config(calibration):
        if params["grain_diameter_mm"] != 0.75:
            continue
        meta, events, truth = bench.simulate_dataset({**params, **contamination}, s + seed)
        md = parse_metadata(bench.format_metadata(meta), f"{did}/dataset.yaml")
        ev = parse_avalanches(bench.format_events(events, meta), f"{did}/avalanches.csv", md)
        ds = Dataset(id=did, folder=Path(did), metadata=md, events=ev)
        planes.append(plane_data(did, md, thickness_points(ds), run_ends(ds)))
        truths[did] = truth
    return planes, truths


# ------------------------------------------------------------------ the bench's switches


def _start_offsets(truth):
    """Each avalanche's true angle less the true starting curve at its true thickness."""
    c = truth["curves"]["start"]
    rows = truth["avalanches"]["rows"]
    angle = np.array([r[2] for r in rows])
    h = np.array([r[4] for r in rows])
    return angle - theta_from_h(h, c["theta1_deg"], c["theta2_deg"], c["lambda_mm"])


def test_contamination_left_at_its_default_draws_nothing_and_changes_no_byte():
    meta, events, truth = bench.simulate_dataset(PLANE, 11)
    off = dict(early_trigger_share=0.0, outlier_share=0.0, early_trigger_mean_deg=4.0)
    meta2, events2, truth2 = bench.simulate_dataset({**PLANE, **off}, 11)
    assert bench.format_events(events, meta) == bench.format_events(events2, meta2)
    assert "contamination" not in truth and "contamination" not in truth2
    assert "early_trigger_share" not in truth["parameters"]


def test_early_triggers_come_at_their_share_and_only_early():
    params = {**PLANE, "n_runs": 60, "early_trigger_share": 0.2, "early_trigger_mean_deg": 1.5}
    _, _, truth = bench.simulate_dataset(params, 12)
    rows = truth["avalanches"]["rows"]
    flagged = {(r[0], r[1]) for r in truth["contamination"]["rows"]}
    assert {r[2] for r in truth["contamination"]["rows"]} == {"early_trigger"}
    share = len(flagged) / len(rows)
    # A binomial share of about 600 avalanches: 0.2 within 4 of its sd (0.016).
    assert abs(share - 0.2) < 0.065
    offsets = _start_offsets(truth)
    early = np.array([(r[0], r[1]) in flagged for r in rows])
    # The clean ones scatter about the curve; the early ones lie below it (one-sided).
    assert abs(np.mean(offsets[~early])) < 0.1
    assert np.mean(offsets[early]) < np.mean(offsets[~early]) - 0.5


@pytest.mark.parametrize("kind", ["drained", "cap"])
def test_an_outlying_release_drains_the_layer_or_takes_its_cap_only(kind):
    params = {**PLANE, "outlier_share": 0.1, "outlier_kind": kind, "outlier_cap_fraction": 0.25}
    _, _, truth = bench.simulate_dataset(params, 13)
    rows = {(r[0], r[1]): r for r in truth["avalanches"]["rows"]}
    outliers = [(r[0], r[1]) for r in truth["contamination"]["rows"] if r[2] == "outlier"]
    assert len(outliers) >= 5
    for key in outliers:
        h_before, h_after = rows[key][4], rows[key][5]
        expected = 0.0 if kind == "drained" else 0.75 * h_before
        assert h_after == pytest.approx(expected, rel=1e-12, abs=1e-15)
        if kind == "drained":  # the run ends with it: nothing left to flow
            assert (key[0], key[1] + 1) not in rows


def test_contamination_settings_out_of_range_are_reported_together():
    bad = {**PLANE, "early_trigger_share": 0.9, "outlier_kind": "everything"}
    with pytest.raises(InputError) as info:
        bench.simulate_dataset(bad, 1)
    text = str(info.value)
    assert "early_trigger_share" in text and "outlier_kind" in text


# ------------------------------------------------------------------ the mixture


def test_a_clean_series_is_fitted_with_share_zero_as_without_the_mixture():
    planes, _ = series(7)
    with_mixture = fit_series_ml(planes)
    without = fit_series_ml(planes, contamination=False)
    assert with_mixture.success and without.success
    assert all(c["share"] == 0.0 for c in with_mixture.contamination.values())
    # The same optimum, to the solver's tolerance (its noise levels settle to 1e-3 relative,
    # one alternation later with the mixture): within a thousandth of every sd.
    n = without.design.n_fixed
    sd = without.fixed_sd()
    assert np.all(np.abs(with_mixture.values[:n] - without.values[:n]) < 1e-3 * sd)
    np.testing.assert_allclose(with_mixture.fixed_sd(), sd, rtol=1e-3)
    probability = with_mixture.outlier_probability(planes[0])
    assert np.all(probability == 0.0)
    assert np.all(np.isnan(without.outlier_probability(planes[0])))


def test_the_outlying_points_share_is_recovered_within_30_percent():
    planes, truths = series(3, outlier_share=0.08, outlier_kind="drained")
    fit = fit_series_ml(planes)
    n_outliers = sum(len(t["contamination"]["rows"]) for t in truths.values())
    n_avalanches = sum(len(t["avalanches"]["rows"]) for t in truths.values())
    true_share = n_outliers / n_avalanches
    assert n_outliers >= 20
    share = fit.contamination["stop"]["share"]
    assert abs(share - true_share) < 0.3 * true_share, (share, true_share)
    # Each drained outlier is flagged where its stop point is: a layer gone at a low angle.
    for plane in planes:
        points = plane.points
        p = fit.outlier_probability(plane)
        drained_low = (
            (points["curve"] == "stop")
            & (points["h_mm"] == 0)
            & (points["angle_deg"] < truths[plane.plane]["curves"]["stop"]["theta2_deg"] - 5)
        )
        assert np.all(p[drained_low.to_numpy()] > 0.9)


def test_a_single_drained_layer_is_flagged_and_leaves_its_curve_in_place():
    planes, truths = series(5)
    bottom = next(p for p in planes if p.x == 0)
    clean = fit_series_ml(planes).plane_results()[bottom.plane]["stop"]
    # One stop point read as a layer that drained completely at its own angle, some 20 deg
    # below theta2: one anomalous point.
    points = bottom.points.copy()
    low = (points["curve"] == "stop") & (points["h_mm"] > 0) & (points["angle_deg"] < 28.0)
    row = points.index[low][0]
    points.at[row, "h_mm"] = 0.0
    bottom.points = points
    fit = fit_series_ml(planes)
    result = fit.plane_results()[bottom.plane]["stop"]
    probability = fit.outlier_probability(bottom)
    assert probability[points.index.get_loc(row)] > 0.9
    others = np.delete(probability, points.index.get_loc(row))
    assert np.nanmax(others) < 0.9  # the only one flagged
    true_theta1 = truths[bottom.plane]["curves"]["stop"]["theta1_deg"]
    assert result["theta1_lo_deg"] < true_theta1 < result["theta1_hi_deg"]
    assert result["theta1_lo_deg"] < clean["theta1_deg"] < result["theta1_hi_deg"]
    assert abs(result["theta1_deg"] - clean["theta1_deg"]) < 0.25 * result["theta1_sd_deg"]
    # Without the mixture the same point moves the curve far beyond its interval.
    gaussian = fit_series_ml(planes, contamination=False).plane_results()[bottom.plane]["stop"]
    assert abs(gaussian["theta1_deg"] - clean["theta1_deg"]) > 3 * clean["theta1_sd_deg"]


def test_early_triggers_are_taken_out_of_the_starting_curve():
    """Four series with 15 % early triggers of mean 1.5 deg: the Gaussian terms alone pull
    every plane's starting theta1 down (-0.22 deg on average); the mixture takes out half of
    it (-0.11 deg: what reaches the log of these heavy contaminations is partly hidden in the
    curve's own scatter, docs/uncertainty.md)."""
    errors = {"mixture": [], "gaussian": []}
    for seed in (9, 10, 11, 12):
        planes, truths = series(seed, early_trigger_share=0.15, early_trigger_mean_deg=1.5)
        for label, mixture in (("mixture", True), ("gaussian", False)):
            results = fit_series_ml(planes, contamination=mixture).plane_results()
            errors[label] += [
                results[p.plane]["start"]["theta1_deg"]
                - truths[p.plane]["curves"]["start"]["theta1_deg"]
                for p in planes
            ]
    assert np.mean(errors["gaussian"]) < -0.15
    assert abs(np.mean(errors["mixture"])) < 0.6 * abs(np.mean(errors["gaussian"]))


def test_the_share_stays_bounded_and_finite_at_the_extremes():
    planes, _ = series(4, early_trigger_share=0.5, early_trigger_mean_deg=3.0)
    fit = fit_series_ml(planes)
    for curve in fit.contamination.values():
        assert mix.SHARE_BOUNDS[0] <= curve["share"] <= mix.SHARE_BOUNDS[1]
    assert np.all(np.isfinite(fit.values)) and np.all(np.isfinite(np.diag(fit.covariance)))
    probability = np.concatenate([fit.outlier_probability(p) for p in planes])
    finite = probability[np.isfinite(probability)]
    assert finite.size and np.all((finite >= 0) & (finite <= 1))


def _points(exact: bool = True, two_sided: bool = False) -> SimpleNamespace:
    """One point's terms as contaminated_log_density reads them: exact or censored, and its
    component one-sided (a start) or on both sides (a stop)."""
    return SimpleNamespace(exact=np.array([exact]), two_sided=np.array([two_sided]))


def test_the_contaminated_component_is_a_density_and_its_distribution_function():
    """g integrates to 1 and G is its integral (module doc), far into the early side too."""

    Exact, Censored = _points(exact=True), _points(exact=False)
    sigma, mean = 0.35, 1.5
    grid = np.linspace(-40.0, 4.0, 200001)
    g = np.exp(mix.contaminated_log_density(Exact, grid, sigma, mean))
    assert np.trapezoid(g, grid) == pytest.approx(1.0, abs=1e-6)
    integral = np.concatenate([[0.0], np.cumsum(0.5 * (g[1:] + g[:-1]) * np.diff(grid))])
    for d in (-30.0, -3.0, -0.5, 0.0, 1.0):
        cdf = math.exp(mix.contaminated_log_density(Censored, np.array([d]), sigma, mean)[0])
        assert cdf == pytest.approx(np.interp(d, grid, integral), abs=1e-6)


def test_a_stop_points_contaminated_component_is_a_density_on_both_sides():
    """g2 (a stop point's, module doc) integrates to 1, is symmetric and is half g mirrored in;
    a start point's g is one-sided: next to nothing beyond 4 sigma above its curve."""

    Stop, Start = _points(two_sided=True), _points()
    sigma, mean = 0.3, 1.5
    grid = np.linspace(-40.0, 40.0, 400001)
    g2 = np.exp(mix.contaminated_log_density(Stop, grid, sigma, mean))
    g = np.exp(mix.contaminated_log_density(Start, grid, sigma, mean))
    assert np.trapezoid(g2, grid) == pytest.approx(1.0, abs=1e-6)
    np.testing.assert_allclose(g2, g2[::-1], rtol=1e-9, atol=1e-300)
    np.testing.assert_allclose(g2, 0.5 * (g + g[::-1]), rtol=1e-9, atol=1e-300)
    above = grid > 4 * sigma
    assert np.trapezoid(g2[above], grid[above]) > 0.2  # half of exp(-1.2 / 1.5), about 0.22
    assert np.trapezoid(g[above], grid[above]) < 1e-4


def _thinned_stop_point(plane, truth, below_deg: float):
    """The index of a stop point of a thin layer of ``plane`` and its points with that point's
    thickness made thinner, so that it lies ``below_deg`` below the true stopping curve (a
    layer let out early that lost more than a stopping layer would)."""
    c = truth["curves"]["stop"]
    points = plane.points.copy()
    thin = (points["curve"] == "stop") & (points["h_mm"] > 0) & (points["angle_deg"] > 38.0)
    row = points.index[thin][0]
    from fakirplane.science.law import h_from_theta

    points.at[row, "h_mm"] = float(
        h_from_theta(
            points.at[row, "angle_deg"] + below_deg,
            c["theta1_deg"],
            c["theta2_deg"],
            c["lambda_mm"],
        )
    )
    return row, points


def test_a_stop_point_far_below_its_stopping_curve_is_flagged():
    """A stop point 2 deg (about 7 sigma) below the stopping curve, the side a layer let out
    early lies on when it left less than its curve would: the stop points' two-sided
    contaminated component flags it (outlier probability > 0.9, the only one) and its curve's
    theta1 stays within its interval; a one-sided component (offsets above the curve only)
    leaves it to the curve's own scatter."""
    from fakirplane.science.likelihood import terms as likelihood_terms

    planes, truths = series(5)
    bottom = next(p for p in planes if p.x == 0)
    row, bottom.points = _thinned_stop_point(bottom, truths[bottom.plane], 2.0)
    at = bottom.points.index.get_loc(row)
    fit = fit_series_ml(planes)
    probability = fit.outlier_probability(bottom)
    assert probability[at] > 0.9
    assert np.nanmax(np.delete(probability, at)) < 0.9
    result = fit.plane_results()[bottom.plane]["stop"]
    true_theta1 = truths[bottom.plane]["curves"]["stop"]["theta1_deg"]
    assert result["theta1_lo_deg"] < true_theta1 < result["theta1_hi_deg"]
    one_sided = likelihood_terms.TWO_SIDED_TERMS
    try:
        likelihood_terms.TWO_SIDED_TERMS = ()
        before = fit_series_ml(planes)
    finally:
        likelihood_terms.TWO_SIDED_TERMS = one_sided
    assert before.outlier_probability(bottom)[at] < 0.1


def _flagged_stop_points(datasets, truths) -> tuple[int, int]:
    """(the bench's outlying releases' stop points flagged, other stop points flagged): outlier
    probability > 0.5 in the likelihood of every series of a replicate."""
    from fakirplane.science.likelihood.series import fit_likelihood

    planes = [
        plane_data(d, ds.metadata, thickness_points(ds), run_ends(ds))
        for d, ds in sorted(datasets.items())
    ]
    hit = false = 0
    for fit in fit_likelihood(planes):
        for p in fit.design.planes:
            flagged = fit.outlier_probability(p) > 0.5
            outlying = {(r, a) for r, a, _ in truths[p.plane]["contamination"]["rows"]}
            keys = zip(p.points["run"].astype(int), p.points["avalanche"].astype(int), strict=True)
            true = np.array([k in outlying for k in keys])
            stop = (p.points["curve"] == "stop").to_numpy()
            hit += int(np.sum(stop & true & flagged))
            false += int(np.sum(stop & ~true & flagged))
    return hit, false


def test_cap_only_outliers_stop_points_are_flagged_on_both_sides_of_the_curve():
    """The study's design of cap-only outliers (``small_outliers_cap``: 5 % of the layers let
    out early, keeping four fifths of their thickness), two of its replicates: most of those
    stop points lie below the stopping curve (docs/uncertainty.md), so the two-sided component
    flags several times as many of them as a one-sided one would, and next to no other point."""
    from fakirplane.science.likelihood import terms as likelihood_terms
    from fakirplane.study.designs import resolve_designs
    from fakirplane.study.replicates import replicate_truth, simulate_replicate

    config = yaml.safe_load((ROOT / "config/config.yaml").read_text())
    calibration = yaml.safe_load((ROOT / config["study"]["calibration"]).read_text())
    design = resolve_designs(config["study"]["designs"])["small_outliers_cap"]
    counts = {"two_sided": [0, 0], "one_sided": [0, 0]}
    two_sided = likelihood_terms.TWO_SIDED_TERMS
    for replicate in (1, 2):
        truth = replicate_truth(calibration, replicate, config["study"]["seed"], design=design)
        datasets, truths = simulate_replicate(truth)
        for arm in counts:
            likelihood_terms.TWO_SIDED_TERMS = two_sided if arm == "two_sided" else ()
            try:
                hit, false = _flagged_stop_points(datasets, truths)
            finally:
                likelihood_terms.TWO_SIDED_TERMS = two_sided
            counts[arm][0] += hit
            counts[arm][1] += false
    (hit, false), (hit_one_sided, _) = counts["two_sided"], counts["one_sided"]
    assert hit >= 2 * hit_one_sided + 5, counts
    assert false <= 3, counts


def test_the_points_table_and_the_fits_carry_the_outlier_probability_and_the_share():
    from fakirplane import analysis
    from fakirplane.gather import fits_table

    calibration = yaml.safe_load((ROOT / "config/bench/paper.yaml").read_text())
    datasets, groups = {}, {}
    for did, params, s in bench.params.expand_config(calibration):
        if params["grain_diameter_mm"] != 0.75:
            continue
        meta, events, _ = bench.simulate_dataset({**params, "outlier_share": 0.08}, s + 3)
        md = parse_metadata(bench.format_metadata(meta), f"{did}/dataset.yaml")
        ev = parse_avalanches(bench.format_events(events, meta), f"{did}/avalanches.csv", md)
        datasets[did] = Dataset(id=did, folder=Path(did), metadata=md, events=ev)
        groups[did] = {"datasets": [did], "reference": None if "bottom" in did else "dg0.75_bottom"}
    groups = dict(sorted(groups.items(), key=lambda kv: kv[1]["reference"] is not None))
    points, _, result = analysis.fit_series(groups, datasets, 0.01, 0.05, method="covariance")
    probability = points["outlier_probability"].to_numpy(float)
    assert np.all((probability >= 0) & (probability <= 1))  # every point fitted: no NaN
    drained_low = (points["curve"] == "stop") & (points["h_mm"] == 0) & (points["angle_deg"] < 40)
    assert drained_low.sum() >= 5 and np.all(probability[drained_low.to_numpy()] > 0.9)
    table = fits_table(result["groups"].values())
    share = result["likelihood"]["contamination"]["stop"]["share"]
    assert share > 0.02
    assert np.all(table.loc[table["curve"] == "stop", "contamination_share"] == share)
