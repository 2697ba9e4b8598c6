"""The run effects' Laplace term (science.likelihood.laplace) against the integral over each
run's effect that it approximates, by quadrature."""

import math

import numpy as np
import pytest
from test_likelihood import CENSORED_PLANE, bench_dataset

from fakirplane.science.likelihood.censoring import run_ends
from fakirplane.science.likelihood.laplace import laplace_gradient, laplace_step, noise_of
from fakirplane.science.likelihood.series import fit_series_ml, plane_data
from fakirplane.science.thickness.weighings import thickness_points


@pytest.fixture(scope="module")
def fitted():
    """A censored plane whose runs' packing error is large (sd 0.03 of 0.6): its run effects
    are wide enough for their integral to differ from the joint mode."""
    params = {**CENSORED_PLANE, "n_runs": 12, "packing_fraction_sd": 0.03}
    ds = bench_dataset(params, 3)
    plane = plane_data("x", ds.metadata, thickness_points(ds), run_ends(ds))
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

    width = 12.0 * run_sd[r]
    grid = v[k] + np.linspace(-width, width, 1201)
    values = np.array([f(d) for d in grid])
    low = values.min()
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
