"""The run effects' Laplace term (science.likelihood.laplace) against the integral over each
run's effect that it approximates, by quadrature; and the series fit that reports its mode."""

import json
import math

import numpy as np
import pytest
from scipy.optimize import minimize_scalar
from test_likelihood import CENSORED_PLANE, JACOBIAN_CASES, _design_of, bench_dataset

from fakirplane.science.likelihood.censoring import run_ends
from fakirplane.science.likelihood.laplace import (
    _NearCurvatures,
    half_log_curvature,
    half_log_curvatures,
    laplace_gradient,
    laplace_step,
    noise_of,
)
from fakirplane.science.likelihood.series import fit_series_ml, plane_data
from fakirplane.science.likelihood.solver import (
    GRADIENT_STEP,
    bounds,
    followed_gradient,
    starts,
)
from fakirplane.science.thickness.weighings import thickness_points


@pytest.fixture(scope="module")
def plane():
    """A censored plane whose runs' packing error is large (sd 0.03 of 0.6): its run effects
    are wide enough for their integral to differ from the joint mode."""
    params = {**CENSORED_PLANE, "n_runs": 12, "packing_fraction_sd": 0.03}
    ds = bench_dataset(params, 3)
    return plane_data("x", ds.metadata, thickness_points(ds), run_ends(ds))


@pytest.fixture(scope="module")
def fitted(plane):
    """The plane's fit at the joint mode of the run effects and the parameters."""
    fit = fit_series_ml([plane], contamination=False, run_effects="joint_mode")
    assert fit.success
    assert fit.run_effects["method"] == "joint_mode" and fit.run_effects["newton_steps"] == 0
    return fit


@pytest.fixture(scope="module")
def reported(plane):
    """The plane's fit as the pipeline reports it (the default: the Laplace mode)."""
    fit = fit_series_ml([plane], contamination=False)
    assert fit.success
    return fit


def _run_rows(design, v, sigma, run_sd):
    """Each run's residual rows (its points, pseudo-residuals and penalty)."""
    _, cols, _ = design.structured(v, sigma, run_sd)
    return [np.any(cols == design.n_fixed + r, axis=1) for r in range(design.n_runs)]


def _log_integral_correction(design, v, sigma, run_sd, rows, r):
    """-log of the integral over run r's effect of exp(-(F - min F)), F = 1/2 sum of the run's
    squared residuals, by the trapezoid rule on a wide grid about its minimum; and where that
    minimum lies."""
    k = design.n_fixed + r

    def f(delta):
        w = v.copy()
        w[k] = delta
        return 0.5 * float(np.sum(design.residuals(w, sigma, run_sd)[rows] ** 2))

    # The integrand is smooth and negligible beyond 12 sd, so the trapezoid rule on 241 points
    # has converged; the minimum of F, which the result is taken relative to, is found to 1e-9
    # of the grid's width between the grid's lowest point's neighbours, so that it does not
    # depend on where the grid's points fall (with the grid's own minimum the derivative below
    # moves by 0.1 % at this spacing).
    width = 12.0 * run_sd[r]
    grid = v[k] + np.linspace(-width, width, 241)
    values = np.array([f(d) for d in grid])
    i = int(np.clip(values.argmin(), 1, grid.size - 2))
    lowest = minimize_scalar(
        f, bounds=(grid[i - 1], grid[i + 1]), method="bounded", options={"xatol": 1e-9 * width}
    )
    low = min(float(lowest.fun), float(values.min()))
    return -math.log(np.trapezoid(np.exp(-(values - low)), grid)), grid[values.argmin()]


def test_the_laplace_gradient_is_the_quadratures_over_the_run_effects(fitted):
    """The derivative in theta2 of -log of the run effects' integral (quadrature, run by run,
    the runs being independent given the parameters) less its joint-mode part is the Laplace
    term's, within 10 %; and it is not nothing (the joint mode leaves it out)."""
    design, v = fitted.design, fitted.values.copy()
    sigma, run_sd = noise_of(fitted)
    theta2 = 3 * design.curve_index["start"] + 1
    step = 0.05
    correction = []
    for sign in (1.0, -1.0):
        w = v.copy()
        w[theta2] += sign * step
        rows = _run_rows(design, w, sigma, run_sd)
        correction.append(
            sum(
                _log_integral_correction(design, w, sigma, run_sd, rows[r], r)[0]
                for r in range(design.n_runs)
            )
        )
    by_quadrature = (correction[0] - correction[1]) / (2 * step)
    by_laplace = laplace_gradient(design, v, sigma, run_sd)[theta2]
    # the shift it makes in theta2, var(theta2) times it, is a visible share of theta2's sd
    sd_theta2 = fitted.fixed_sd()[theta2]
    assert abs(by_quadrature) * sd_theta2 > 0.01
    assert by_laplace == pytest.approx(by_quadrature, rel=0.10)


def test_the_laplace_step_is_small_against_the_sd_and_moves_theta2_down(fitted):
    """The step is a fraction of each parameter's sd (a correction, not a new fit), and on this
    plane, whose thin layers are steep in h, lowers the starting curve's theta2."""
    design = fitted.design
    sigma, run_sd = noise_of(fitted)
    moved = laplace_step(design, fitted.values, fitted.covariance, sigma, run_sd)
    change = moved - fitted.values[: design.n_fixed]
    sd = fitted.fixed_sd()
    assert np.all(np.abs(change) < 0.5 * sd)
    assert change[3 * design.curve_index["start"] + 1] < 0


def test_the_reported_fit_is_the_laplace_mode_one_step_nearly_reaches(fitted, reported):
    """The default fit applies the term: its theta2 of both curves lies below the joint mode's by
    the one Newton step's amount within 10 % of it (the mode is a few steps on), by several
    hundredths of a degree on this plane; its record says so; the covariance, and with it every
    sd, is the joint mode's."""
    design = fitted.design
    assert reported.run_effects["method"] == "laplace"
    assert 1 <= reported.run_effects["newton_steps"] <= 4
    stepped = laplace_step(design, fitted.values, fitted.covariance, *noise_of(fitted))
    for curve in design.curves:
        k = 3 * design.curve_index[curve] + 1
        by_step = stepped[k] - fitted.values[k]
        shift = reported.values[k] - fitted.values[k]
        assert by_step < -0.01  # lowered, by more than the tolerance of theta2's fits
        assert shift == pytest.approx(by_step, rel=0.10)
        assert reported.run_effects["theta2_shift_deg"][curve] == pytest.approx(shift, abs=1e-12)
    np.testing.assert_array_equal(reported.covariance, fitted.covariance)


def test_at_the_laplace_mode_the_corrected_objective_is_flat(fitted, reported):
    """At the reported values the fixed parameters' gradient of F at the run effects' own mode
    (J^T r, the run effects' part projected out) cancels the Laplace term's: what is left is
    under 5 % of the term's own gradient, which at the joint mode stood alone."""
    design, n = reported.design, reported.design.n_fixed
    sigma, run_sd = noise_of(reported)
    lo, hi = bounds(design)
    assert np.all((reported.values > lo) & (reported.values < hi))
    r, cols, vals = design.structured(reported.values, sigma, run_sd)
    jtj, jtr = design.normal_equations(cols, vals, r)
    profile = jtr[:n] - jtj[:n, n:] @ np.linalg.solve(jtj[n:, n:], jtr[n:])
    term = laplace_gradient(design, reported.values, sigma, run_sd)
    at_joint = laplace_gradient(design, fitted.values, sigma, run_sd)
    assert np.linalg.norm(profile + term) < 0.05 * np.linalg.norm(at_joint)


@pytest.fixture(scope="module", params=sorted(JACOBIAN_CASES))
def weighted_series(request):
    """A bottom and two fakir planes holding every kind of term, at their starting values with
    scattered run effects, and terms weighted unevenly (as a contamination mixture weighs them):
    (design, values, sigma, run_sd)."""
    design = _design_of(JACOBIAN_CASES[request.param], 5)
    rng = np.random.default_rng(11)
    design.weight = rng.uniform(0.3, 1.0, design.kind.size)
    v = starts(design, "hyperbolic")
    run_sd = np.full(design.n_runs, 0.03)
    v[design.n_fixed :] = rng.normal(0.0, 0.03, design.n_runs)
    return design, v, np.full(len(design.sigma_keys), 0.4), run_sd


def test_the_near_curvatures_are_the_whole_computations_to_the_bit(weighted_series):
    """Recomputing only the terms a shifted parameter enters (a curve's, a fakir plane's theta1)
    gives every run's curvature term exactly as computing every row does: each fixed parameter
    stepped either way, two stepped together, and a vector with its run effects moved too."""
    design, v, sigma, run_sd = weighted_series
    near = _NearCurvatures(design, v, sigma, run_sd)
    vectors = []
    for k in range(design.n_fixed):
        for sign in (1.0, -1.0):
            w = v.copy()
            w[k] += sign * GRADIENT_STEP
            vectors.append(w)
    both = v.copy()
    both[[1, design.n_fixed - 1]] += 0.01
    vectors.append(both)
    whole = np.array([half_log_curvatures(design, w, sigma, run_sd) for w in vectors])
    assert np.isfinite(whole).all() and np.ptp(whole, axis=0).max() > 0
    np.testing.assert_array_equal(near.many(np.array(vectors)), whole)
    moved = vectors[0].copy()
    moved[design.n_fixed :] += 0.001
    np.testing.assert_array_equal(
        near.many(np.array([moved, v])),
        [half_log_curvatures(design, w, sigma, run_sd) for w in (moved, v)],
    )


def test_the_laplace_gradient_is_its_central_differences_of_the_whole_term(weighted_series):
    """``laplace_gradient`` is, to the bit, ``followed_gradient`` of the curvature term computed
    row by row at every shifted vector."""
    design, v, sigma, run_sd = weighted_series
    jac = design.jacobian(v, sigma, run_sd)
    info = (jac.T @ jac).toarray()
    whole = followed_gradient(
        design,
        v,
        lambda vectors: [half_log_curvature(design, w, sigma, run_sd) for w in vectors],
        lambda w: half_log_curvatures(design, w, sigma, run_sd),
        info,
        GRADIENT_STEP,
    )
    gradient = laplace_gradient(design, v, sigma, run_sd, info)
    assert np.all(np.abs(gradient) > 0)
    np.testing.assert_array_equal(gradient, whole)


def test_a_singular_newton_system_keeps_the_joint_mode_and_the_fits_log_says_so(
    tmp_path, monkeypatch
):
    from types import SimpleNamespace

    from conftest import REPO, run_workflow_script

    from fakirplane.science.likelihood import laplace

    def singular(*args, **kwargs):
        raise np.linalg.LinAlgError("Singular matrix")

    # the Newton system of the Laplace mode made singular; the rest of the fit as it is
    monkeypatch.setattr(laplace, "laplace_mode", singular)
    dataset = REPO / "raw_data" / "dg0.75_bottom"
    out, log = tmp_path / "series", tmp_path / "series.log"
    job = SimpleNamespace(
        rule="fits",
        input=SimpleNamespace(
            metadata=[str(dataset / "dataset.yaml")],
            events=[str(dataset / "avalanches.csv")],
            detection_qc=[],
        ),
        output=SimpleNamespace(
            points=str(out / "points.csv"), qc=str(out / "qc.csv"), fits=str(out / "fits.json")
        ),
        params=SimpleNamespace(
            series="dg0.75",
            groups={"dg0.75_bottom": {"datasets": ["dg0.75_bottom"], "reference": None}},
            law="hyperbolic",
            packing_sd="stated",
            run_effects="laplace",
            uncertainty={"method": "covariance", "seed": 1, "n_boot": 10, "emcee_steps": 10},
            warn_fraction=0.01,
            error_fraction=0.05,
        ),
        log=[str(log)],
    )
    run_workflow_script("fits", job)
    record = json.loads((out / "fits.json").read_text(encoding="utf-8"))["likelihood"]
    assert record["run_effects"]["method"] == "joint_mode"
    assert record["run_effects"]["newton_steps"] == 0
    (line,) = [t for t in log.read_text(encoding="utf-8").splitlines() if "Laplace" in t]
    assert line.startswith("series dg0.75: no Newton step to the run effects' Laplace mode")
    assert "the fits are the joint mode's" in line


def test_the_fits_log_names_the_laplace_fallback_only_where_laplace_was_asked_for():
    from fakirplane.analysis import fits_messages

    def result(method):
        return {"series": "dg1", "groups": {}, "likelihood": {"run_effects": {"method": method}}}

    (line,) = fits_messages(result("joint_mode"), "laplace")
    assert line.startswith("series dg1: no Newton step")
    assert fits_messages(result("laplace"), "laplace") == []
    assert fits_messages(result("joint_mode"), "joint_mode") == []
    assert fits_messages(result("joint_mode")) == []
