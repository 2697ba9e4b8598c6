"""The run effects' Laplace approximation beyond their joint mode.

The series likelihood (``science.likelihood.series``) integrates each run's shared thickness
factor delta_r by its joint mode with the parameters: it minimises
F(theta, delta) = 1/2 sum r_i^2 over both.  The Laplace approximation of the integral over the
run effects is that mode *plus* half the sum over runs of log H_r, H_r the curvature of F in
delta_r (the second derivative of its share of the objective).  The joint mode
leaves that term out; where H_r depends on the curves' parameters (the slope of a curve at
its thin end grows with theta2) it shifts their estimate.  ``laplace_step`` moves the fixed
parameters by one Newton step from the joint mode towards the mode with the term.

Pure functions: a fitted design and its values in, values out.
"""

from __future__ import annotations

import numpy as np

# Central-difference steps: of the parameters (deg, log mm, log thickness factor), and of each
# run's effect in its curvature, as a share of the run's packing sd.
_STEP = 1e-3
_RUN_STEP = 0.02


def half_log_curvatures(design, v, sigma, run_sd) -> np.ndarray:
    """Half of log H_r of every run at ``v``: H_r the second derivative of the run's
    share of the objective, F_r = 1/2 sum of its rows' squared residuals, in its effect (a
    central difference; every row depends on one run's effect, so all are stepped at once).
    Not the Gauss-Newton curvature: a censored term's pseudo-residual is not linear in delta,
    and the integral follows the true curvature (``tests/test_laplace.py``)."""
    n = design.n_fixed
    _, cols, _ = design.structured(v, sigma, run_sd)
    run_of_row = cols.max(axis=1) - n  # the one run column of a row (the others are below n)
    step = _RUN_STEP * run_sd
    shares = []
    for sign in (1.0, 0.0, -1.0):
        w = np.array(v, dtype=float)
        w[n:] += sign * step
        half_squares = 0.5 * design.residuals(w, sigma, run_sd) ** 2
        shares.append(np.bincount(run_of_row, half_squares, design.n_runs))
    curvature = (shares[0] - 2.0 * shares[1] + shares[2]) / step**2
    return 0.5 * np.log(curvature)


def half_log_curvature(design, v, sigma, run_sd) -> float:
    """Half the sum over runs of log H_r at ``v`` (``half_log_curvatures``)."""
    return float(np.sum(half_log_curvatures(design, v, sigma, run_sd)))


def laplace_gradient(design, values, sigma, run_sd) -> np.ndarray:
    """The total derivative of ``half_log_curvature`` in the fixed parameters at ``values``
    (the joint mode), the run effects following them at their joint mode: d delta / d theta =
    -H_dd^-1 H_dt from the Gauss-Newton information.  By central differences; in the run
    effects all at once, each run's H_r depending on its own effect only."""
    values = np.asarray(values, dtype=float)
    n = design.n_fixed
    grad = np.zeros(n)
    for k in range(n):
        step = np.zeros(values.size)
        step[k] = _STEP
        up = half_log_curvature(design, values + step, sigma, run_sd)
        down = half_log_curvature(design, values - step, sigma, run_sd)
        grad[k] = (up - down) / (2.0 * _STEP)
    shift = np.zeros(values.size)
    shift[n:] = _STEP
    up = half_log_curvatures(design, values + shift, sigma, run_sd)
    down = half_log_curvatures(design, values - shift, sigma, run_sd)
    grad_delta = (up - down) / (2.0 * _STEP)
    jac = design.jacobian(values, sigma, run_sd)
    info = (jac.T @ jac).toarray()
    follow = -np.linalg.solve(info[n:, n:], info[n:, :n])
    return grad + follow.T @ grad_delta


def laplace_step(design, values, covariance, sigma, run_sd) -> np.ndarray:
    """The fixed parameters (``design.unpack``'s layout) one Newton step from the joint mode
    ``values`` towards the mode of the Laplace approximation: -covariance . g, g from
    ``laplace_gradient``.  ``covariance``: the fixed parameters' covariance at the joint mode
    (the Schur complement of the information, as the fit reports it)."""
    values = np.asarray(values, dtype=float)
    total = laplace_gradient(design, values, sigma, run_sd)
    return values[: design.n_fixed] - np.asarray(covariance) @ total


def noise_of(fit) -> tuple[np.ndarray, np.ndarray]:
    """A fitted series' (``series.SeriesML``) sigma per sigma group and relative packing sd per
    run, as its design's residuals take them."""
    design = fit.design
    sigma = np.empty(len(design.sigma_keys))
    for key, gi in design.sigma_of.items():
        sigma[gi] = fit.sigma_deg[key][0]
    rel_sd = fit.packing["rel_sd"] if fit.packing["estimated"] else 0.0
    return sigma, design.run_rel_sd(rel_sd)
