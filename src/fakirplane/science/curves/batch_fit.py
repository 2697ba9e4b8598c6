"""Many fits of one curve's law at once: the same points under different weights.

A run bootstrap refits a curve to hundreds of resamples of its runs. Resampling runs with
replacement is weighting each point by how often its run was drawn, so every refit is a
weighted least-squares problem on the same points, with 1-3 free parameters. Solved one at a
time, each refit costs a few milliseconds of Python overhead around a few microseconds of
arithmetic; here all of them take Levenberg-Marquardt steps together, as arrays over the
refits, with the law's exact gradient (``law.theta_gradient``).

The optimum is the one ``least_squares.fit_curve`` finds from the same start, within the stated
tolerance (tests/test_fits.py compares both); a refit that does not converge, steps outside the
bounds or meets the law's invalid region is flagged, and the caller refits it alone.
"""

from __future__ import annotations

import numpy as np

from .. import law as law_mod
from .least_squares import INTERNAL, CurveData, FitParameters

# When a refit has converged: MINPACK's three tests with least_squares.fit_curve's tolerances
# (scipy's defaults but xtol): a relative step below XTOL, a relative decrease of the sum of squares
# (actual and predicted) below FTOL, or every column of the Jacobian within GTOL of orthogonal
# to the residuals.
XTOL = 1e-10
FTOL = 1e-8
GTOL = 1e-8
MAX_ITERATIONS = 200


def _columns(params: FitParameters, free: list[str], x: np.ndarray) -> list[np.ndarray]:
    """theta1, theta2 (deg) and lambda (mm) of each row of x (the free parameters, in ``free``'s
    order; the held ones from ``params``), as (B, 1) columns."""
    columns = {}
    for key in INTERNAL.values():
        if key in free:
            columns[key] = x[:, free.index(key)][:, None]
        else:
            columns[key] = np.full((x.shape[0], 1), params[key].value)
    with np.errstate(all="ignore"):
        lam = np.exp(columns["log_lambda_mm"])
    return [columns["theta1_deg"], columns["theta2_deg"], lam]


def model(params: FitParameters, free: list[str], x: np.ndarray, data: CurveData) -> np.ndarray:
    """The law's angle (deg) at the points for each row of x: (B, n)."""
    with np.errstate(all="ignore"):
        return law_mod.theta_from_h(data.h[None, :], *_columns(params, free, x), data.law)


def _model_and_gradient(params: FitParameters, free: list[str], x: np.ndarray, data: CurveData):
    """The law at the points for each row of x (the free parameters of each refit): angles
    (B, n) and d angle / d free parameter (B, n, p)."""
    with np.errstate(all="ignore"):
        theta, d1, d2, dl = law_mod.theta_gradient(
            data.h[None, :], *_columns(params, free, x), data.law
        )
    grads = dict(zip(INTERNAL.values(), (d1, d2, dl), strict=True))
    shape = theta.shape
    jac = np.stack([np.broadcast_to(grads[k], shape) for k in free], axis=-1)
    return theta, jac


def _cost(theta: np.ndarray, data: CurveData, weights: np.ndarray) -> np.ndarray:
    r = data.angle[None, :] - theta
    return np.sum(weights * r * r, axis=1)


def _solve_each(matrices: np.ndarray, vectors: np.ndarray) -> np.ndarray:
    """Solve every system of a batch; a singular one (a parameter the weighted points do not
    determine) gives NaN for its own row only."""
    with np.errstate(all="ignore"):
        try:
            return np.linalg.solve(matrices, vectors[:, :, None])[:, :, 0]
        except np.linalg.LinAlgError:
            out = np.full_like(vectors, np.nan)
            for i, (matrix, vector) in enumerate(zip(matrices, vectors, strict=True)):
                try:
                    out[i] = np.linalg.solve(matrix, vector)
                except np.linalg.LinAlgError:
                    pass
            return out


def fit_weighted(
    params: FitParameters,
    data: CurveData,
    weights: np.ndarray,
    xtol: float = XTOL,
    max_iterations: int = MAX_ITERATIONS,
) -> tuple[np.ndarray, np.ndarray]:
    """Minimise sum_i w_bi (angle_i - law(h_i; x_b))^2 for every row b of ``weights`` (B, n),
    each from the values of ``params`` over its free parameters.

    Returns (x, ok): the free parameters of each refit (B, p, in ``params.free()`` order) and
    whether it converged inside the bounds, with every point in the law's valid region and more
    distinct points than free parameters. Rows not ok are to be refitted one at a time.
    """
    free = params.free()
    weights = np.asarray(weights, dtype=float)
    n_fits = weights.shape[0]
    lo = np.array([params[k].lower for k in free])
    hi = np.array([params[k].upper for k in free])
    x = np.tile(np.clip([params[k].value for k in free], lo, hi), (n_fits, 1))
    if not free:
        return x, np.ones(n_fits, dtype=bool)
    theta, jac = _model_and_gradient(params, free, x, data)
    cost = _cost(theta, data, weights)
    damping = np.full(n_fits, 1e-3)
    active = np.isfinite(cost)
    converged = np.zeros(n_fits, dtype=bool)
    eye = np.eye(len(free))
    for _ in range(max_iterations):
        if not active.any():
            break
        rows = np.flatnonzero(active)
        w, j = weights[rows], jac[rows]
        r = data.angle[None, :] - theta[rows]
        jtw = np.swapaxes(j * w[:, :, None], 1, 2)  # (b, p, n)
        normal = jtw @ j  # J^T W J
        gradient = np.einsum("bpn,bn->bp", jtw, r)  # J^T W r: the model's pull toward the data
        diagonal = np.einsum("bpp->bp", normal)
        scaled = normal + damping[rows, None, None] * diagonal[:, :, None] * eye
        step = _solve_each(scaled, gradient)
        trial = x[rows] + step
        theta_t, jac_t = _model_and_gradient(params, free, trial, data)
        cost_t = _cost(theta_t, data, w)
        better = np.isfinite(cost_t) & (cost_t <= cost[rows])
        # MINPACK's ftol test, on the step just taken or refused: the decrease it gave and
        # the one the linear model predicted, relative to the cost.
        with np.errstate(all="ignore"):
            predicted = (
                np.einsum("bp,bp->b", step, gradient)
                + damping[rows] * np.einsum("bp,bp,bp->b", step, diagonal, step)
            ) / cost[rows]
            actual = 1.0 - cost_t / cost[rows]
            flat = (np.abs(actual) <= FTOL) & (predicted <= FTOL) & (actual <= 2.0 * predicted)
            norms = np.sqrt(diagonal) * np.sqrt(cost[rows])[:, None]
            orthogonal = np.max(np.abs(gradient) / norms, axis=1) <= GTOL
        took = rows[better]
        x[took], theta[took], jac[took], cost[took] = (
            trial[better],
            theta_t[better],
            jac_t[better],
            cost_t[better],
        )
        damping[took] = np.maximum(damping[took] / 10.0, 1e-12)
        refused = rows[~better]
        damping[refused] *= 10.0
        # Converged: the near-Gauss-Newton step (damping at most 1, so at least half of it) is
        # below the tolerance; a tiny step under heavy damping says nothing.
        small = np.all(np.abs(step) <= xtol * (np.abs(x[rows]) + xtol), axis=1)
        gauss_newton = damping[rows] <= 1.0
        finite = np.isfinite(step).all(axis=1)
        done = rows[((small & gauss_newton) | flat | orthogonal) & finite]
        converged[done] = True
        active[done] = False
        active[rows[~finite]] = False
        active[damping > 1e12] = False  # no step lowers the cost: a flat or degenerate refit
    inside = np.all((x >= lo) & (x <= hi), axis=1)
    valid = np.all(np.isfinite(theta), axis=1) & np.all(np.isfinite(jac), axis=(1, 2))
    # No more distinct points than free parameters: the optimum is not unique (any point of a
    # line through them), so which one is reported is the one-at-a-time fit's business.
    determined = np.count_nonzero(weights > 0, axis=1) > len(free)
    return x, converged & inside & valid & determined


def run_weights(inverse: np.ndarray, picks: np.ndarray, n_units: int) -> np.ndarray:
    """Per-point weights (B, n) of resamples of units: each point counted as often as its unit
    (``inverse``: the unit of each point) was picked in each row of ``picks``."""
    picks = np.asarray(picks, dtype=int)
    counts = np.zeros((picks.shape[0], n_units))
    np.add.at(counts, (np.arange(picks.shape[0])[:, None], picks), 1.0)
    return counts[:, inverse]


def values_of(params: FitParameters, free: list[str], x_row: np.ndarray) -> dict[str, float]:
    """Every internal parameter's value: the refit's free ones, the held ones of ``params``."""
    out = {k: params[k].value for k in INTERNAL.values()}
    out.update({k: float(v) for k, v in zip(free, x_row, strict=True)})
    return out
