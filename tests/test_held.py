"""A run held at the tilt limit by failed releases (science.likelihood.held): its probability
against a brute-force simulation of the procedure it describes."""

import numpy as np
import pytest

from fakirplane.science.likelihood.held import log_failed_releases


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
