"""A run held at the tilt limit by failed releases (science.likelihood.held): its probability
against a brute-force simulation of the procedure it describes, and the fit that adds it."""

import numpy as np
import pytest
from test_likelihood import CENSORED_PLANE, bench_dataset

from fakirplane.science.likelihood.censoring import run_ends
from fakirplane.science.likelihood.held import (
    NEGLIGIBLE_GAIN,
    held_gradient,
    held_rows,
    log_failed_releases,
    log_held_gains,
)
from fakirplane.science.likelihood.laplace import laplace_gradient, noise_of
from fakirplane.science.likelihood.series import fit_series_ml, plane_data
from fakirplane.science.likelihood.terms import Term
from fakirplane.science.thickness.weighings import thickness_points


def simulated_failed_releases(mu_t, sd_t, mu_s, sd_s, a0, limit, step, n, seed):
    """The share of n draws whose trigger lay at or below the limit and whose every release,
    from max(a0, trigger) on by one reading up to the limit, failed (theta_stop >= a + eps)."""
    rng = np.random.default_rng(seed)
    trigger = mu_t + sd_t * rng.standard_normal(n)
    angle = np.maximum(a0, trigger)
    held = trigger <= limit
    alive = held.copy()
    while True:
        trying = alive & (angle <= limit)
        if not trying.any():
            break
        released = mu_s < angle + sd_s * rng.standard_normal(n)
        alive &= ~(trying & released)
        angle = angle + step
    return float(np.mean(alive & held))


@pytest.mark.parametrize(
    "case",
    [
        # trigger near the limit, the stop curve a little below it: most of it above a0
        {"mu_t": 44.8, "sd_t": 0.4, "mu_s": 44.5, "sd_s": 0.3, "a0": 44.3},
        # the angle reached close to the limit, the trigger mostly below it (clamped)
        {"mu_t": 44.2, "sd_t": 0.4, "mu_s": 44.7, "sd_s": 0.3, "a0": 44.6},
        # a wide stop scatter, two degrees from the angle reached to the limit
        {"mu_t": 44.5, "sd_t": 0.5, "mu_s": 44.6, "sd_s": 0.6, "a0": 43.0},
    ],
)
def test_the_failed_releases_term_is_the_simulated_share(case):
    """exp(log_failed_releases) is the simulated share within 4 of its standard errors, on
    4 million draws of the procedure, and not nothing (the term matters in these cases)."""
    limit, step, n = 45.0, 0.1, 4_000_000
    share = simulated_failed_releases(**case, limit=limit, step=step, n=n, seed=7)
    means_and_sds = (case["mu_t"], case["sd_t"], case["mu_s"], case["sd_s"])
    computed = float(np.exp(log_failed_releases(*means_and_sds, case["a0"], limit, step)))
    se = np.sqrt(share * (1 - share) / n)
    assert share > 0.005
    assert computed == pytest.approx(share, abs=4 * se)


def test_no_trigger_below_the_limit_no_failed_releases():
    """The angle reached lies beyond the limit: no release is tried, the term is -inf."""
    value = log_failed_releases(44.0, 0.4, 44.0, 0.3, a0=45.2, limit=45.0, step=0.1)
    assert value == -np.inf


@pytest.fixture(scope="module")
def held_plane():
    """A plane whose starting curve lies beyond its tilt limit (theta2 39 deg, limit 31 deg) for
    the thinner layers, so that every run ends held at the limit, and whose stopping curve lies
    close below it with a wide scatter: a release near the limit fails often."""
    stop = {"theta1_deg": 24.0, "theta2_deg": 38.0, "lambda_mm": 0.75}
    params = {**CENSORED_PLANE, "n_runs": 24, "stop": stop, "stop_sd_deg": 0.5}
    ds = bench_dataset(params, 5)
    return plane_data("x", ds.metadata, thickness_points(ds), run_ends(ds))


def test_the_fit_with_the_held_term_is_its_mode(held_plane):
    """The fit with the term: its record says so; every held run's gain is >= 0 and some
    count; at the reported values the fixed parameters' gradient of the whole objective (F at
    the run effects' mode, the Laplace term, less the held runs' gain) is under 5 % of the held
    term's own gradient at the fit without it, where nothing balanced it."""
    without = fit_series_ml([held_plane], contamination=False)
    fit = fit_series_ml([held_plane], contamination=False, held_releases=True)
    assert fit.success and fit.run_effects["held_by_failed_releases"]
    design = fit.design
    sigma, _ = noise_of(fit)
    rows = held_rows(design)
    assert rows[0].size == int((design.kind == Term.TILT_LIMIT).sum()) >= 5
    gains = log_held_gains(design, fit.values, sigma, rows)
    assert np.all(gains >= 0) and np.sum(gains > NEGLIGIBLE_GAIN) >= 1
    assert_at_the_mode_with(fit, without, held_gradient)


def assert_at_the_mode_with(fit, without, term_gradient):
    """At ``fit``'s values the fixed parameters' gradient of the whole objective (F at the run
    effects' mode, the Laplace term, less the term's gain: ``term_gradient(design, values,
    sigma, info)``) is under 5 % of the term's own gradient at the fit ``without`` it."""
    design, n = fit.design, fit.design.n_fixed
    sigma, run_sd = noise_of(fit)
    r, cols, vals = design.structured(fit.values, sigma, run_sd)
    jtj, jtr = design.normal_equations(cols, vals, r)
    profile = jtr[:n] - jtj[:n, n:] @ np.linalg.solve(jtj[n:, n:], jtr[n:])
    total = (
        profile
        + laplace_gradient(design, fit.values, sigma, run_sd, jtj)
        - term_gradient(design, fit.values, sigma, jtj)
    )
    r0, c0, v0 = design.structured(without.values, sigma, run_sd)
    alone = term_gradient(design, without.values, sigma, design.normal_equations(c0, v0, r0)[0])
    assert np.linalg.norm(alone) > 0
    assert np.linalg.norm(total) < 0.05 * np.linalg.norm(alone)
