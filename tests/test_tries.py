"""A release after failed tries (science.likelihood.tries): the probability of a start logged k
readings above its trigger against a brute-force simulation of the procedure it describes, and
the fit that adds it."""

import numpy as np
import pytest
from scipy import special
from test_held import (
    assert_at_the_mode_with,
    held_plane,  # noqa: F401  (a fixture: a plane whose releases often fail)
)

from fakirplane.science.likelihood.laplace import noise_of
from fakirplane.science.likelihood.series import fit_series_ml
from fakirplane.science.likelihood.tries import (
    log_logged_start,
    log_try_gains,
    tries_gradient,
    try_rows,
)


def simulated_logged_starts(mu_t, sd_t, mu_s, sd_s, a0, step, n, seed):
    """The logged angles (rounded to the reading) of n layers' releases: trigger T, tries from
    max(a0, T) on by one reading until a stop draw releases the layer (theta_stop < a + eps)."""
    rng = np.random.default_rng(seed)
    angle = np.maximum(a0, mu_t + sd_t * rng.standard_normal(n))
    logged = np.full(n, np.nan)
    alive = np.ones(n, bool)
    while alive.any():
        released = alive & (mu_s < angle + sd_s * rng.standard_normal(n))
        logged[released] = angle[released]
        alive &= ~released
        angle = angle + step
    return np.round(logged / step) * step


@pytest.mark.parametrize(
    "case",
    [
        # the stop curve 0.2 deg below the trigger's: a try at the trigger fails a quarter of
        # the time; the angle reached 2.5 sd below the trigger
        {"mu_t": 30.0, "sd_t": 0.4, "mu_s": 29.8, "sd_s": 0.3, "a0": 29.0},
        # the angle reached above the trigger's mean: most triggers clamped there, and the
        # stop curve above it, so that most tries there fail
        {"mu_t": 29.2, "sd_t": 0.4, "mu_s": 29.7, "sd_s": 0.3, "a0": 29.5},
    ],
)
def test_the_logged_start_is_the_simulated_share(case):
    """exp(log_logged_start), the probability that a layer's release is logged at A, is the
    simulated share of every logged angle from the angle reached to 2 deg above it within 4 of
    its standard errors on 4 million draws; the likelihood's own reading of the start (its
    density times the reading above P + 1.5 readings, the trigger read as at or below A within
    them), times the release's probability at A, misses it by more than 20 se somewhere."""
    step, n = 0.1, 4_000_000
    logged = simulated_logged_starts(**case, step=step, n=n, seed=11)
    angle = np.round(np.arange(case["a0"], case["a0"] + 2.01, step), 1)
    share = np.array([np.mean(np.isclose(logged, a)) for a in angle])
    full = np.ones(angle.size)
    mu_t, sd_t, mu_s, sd_s = (full * case[k] for k in ("mu_t", "sd_t", "mu_s", "sd_s"))
    computed = np.exp(
        log_logged_start(mu_t, sd_t, mu_s, sd_s, angle, full * case["a0"], full * step)
    )
    se = np.sqrt(share * (1 - share) / n)
    seen = share > 1e-4
    assert seen.sum() >= 10
    assert np.all(np.abs(computed - share)[seen] < 4 * se[seen])
    z = (angle - mu_t) / sd_t
    own = np.where(
        angle <= case["a0"] + 1.5 * step,
        special.ndtr(z),
        step * np.exp(-0.5 * z * z) / (sd_t * np.sqrt(2 * np.pi)),
    ) * special.ndtr((angle - mu_s) / sd_s)
    assert np.max(np.abs(own - share)[seen] / se[seen]) > 20


def test_the_fit_with_the_tries_term_is_its_mode(held_plane):  # noqa: F811
    """The fit with the term: its record says so; some starts' gains count; at the reported
    values the fixed parameters' gradient of the whole objective (F at the run effects' mode,
    the Laplace term, less the tries' gain) is under 5 % of the term's own gradient at the
    fit without it."""
    without = fit_series_ml([held_plane], contamination=False)
    fit = fit_series_ml([held_plane], contamination=False, release_tries=True)
    assert fit.success and fit.run_effects["releases_after_failed_tries"]
    design = fit.design
    sigma, _ = noise_of(fit)
    rows = try_rows(design)
    assert rows[0].size >= 20
    gains = log_try_gains(design, fit.values, sigma, rows)
    assert np.sum(np.abs(gains) > 1e-4) >= 5
    assert_at_the_mode_with(fit, without, tries_gradient)
