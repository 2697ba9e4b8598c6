"""The solver of a series' likelihood (``science.likelihood.series``): closed-form starts,
Levenberg-Marquardt on the structured normal equations, the angle scatter per curve and the
packing sd by their own likelihoods, alternated with the parameters (Aitken steps)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import optimize

from .terms import LOG_LAMBDA_BOUNDS, PACKING_REL_SD_BOUNDS, Design, log_phi


def starts(design: Design, law):
    """Starting values: the bottom curves from ``fits.start_values`` (a grid over lambda with
    tan theta1 and tan theta2 linear at each), each fakir theta1 by least squares in tan theta
    with the bottom's theta2 and lambda held (linear too), every delta 0."""
    from ..curves.fits import fakir_start, start_values

    v = np.zeros(design.n_params)
    bottom = next(p for p in design.planes if p.x == 0)
    references = {}
    for ci, curve in enumerate(design.curves):
        q = bottom.points[(bottom.points["curve"] == curve) & (bottom.points["h_mm"] > 0)]
        values = start_values(q["angle_deg"].to_numpy(float), q["h_mm"].to_numpy(float), law)
        references[curve] = values
        v[3 * ci : 3 * ci + 3] = (
            values["theta1_deg"],
            values["theta2_deg"],
            math.log(values["lambda_mm"]),
        )
    by_plane = {p.plane: p for p in design.planes}
    for fi, (plane, curve) in enumerate(design.fakir_keys):
        q = by_plane[plane].points
        q = q[(q["curve"] == curve) & (q["h_mm"] > 0)]
        ref = references[curve]
        v[3 * design.n_curves + fi] = fakir_start(
            q["angle_deg"].to_numpy(float),
            q["h_mm"].to_numpy(float),
            ref["theta2_deg"],
            ref["lambda_mm"],
            law,
        )
    return v


@dataclass
class Optimum:
    """Where ``minimise`` stopped: the parameters, residuals and structured Jacobian there."""

    x: np.ndarray
    fun: np.ndarray
    cols: np.ndarray
    vals: np.ndarray
    success: bool
    message: str
    nfev: int


# Levenberg-Marquardt: relative decrease of the cost, and step, below which it has converged.
_FTOL, _XTOL, _MAX_STEPS = 1e-10, 1e-9, 200
# Parameter steps between two updates of the noise levels.
STEPS_BETWEEN_NOISE = 2


def minimise(design: Design, v, sigma, run_sd, lo, hi, max_steps=_MAX_STEPS) -> Optimum:
    """The minimum of the sum of squared residuals at fixed noise levels, by Levenberg-Marquardt
    on the normal equations of the structured Jacobian (a dense system of the few fixed
    parameters and one delta per run), steps clipped to the bounds."""
    x = np.clip(v, lo, hi)
    r, cols, vals = design.structured(x, sigma, run_sd)
    cost = 0.5 * float(r @ r)
    mu, nfev = 1e-3, 1
    for _ in range(max_steps):
        jtj, jtr = design.normal_equations(cols, vals, r)
        diag = np.maximum(np.diag(jtj), 1e-12)
        while True:
            try:
                step = -np.linalg.solve(jtj + mu * np.diag(diag), jtr)
            except np.linalg.LinAlgError:
                step = np.full(x.size, np.nan)
            trial = np.clip(x + step, lo, hi)
            if not np.all(np.isfinite(trial)):
                mu *= 10.0
                if mu > 1e12:
                    return Optimum(x, r, cols, vals, False, "singular normal equations", nfev)
                continue
            r_new = design.residuals(trial, sigma, run_sd)
            nfev += 1
            cost_new = 0.5 * float(r_new @ r_new)
            if cost_new <= cost:
                break
            mu *= 4.0
            if mu > 1e12:
                return Optimum(x, r, cols, vals, True, "no step lowers the cost", nfev)
        moved = float(np.max(np.abs(trial - x) / (np.abs(x) + 1.0)))
        decrease = cost - cost_new
        x = trial
        r, cols, vals = design.structured(x, sigma, run_sd)
        cost = 0.5 * float(r @ r)
        mu = max(mu / 3.0, 1e-12)
        if decrease <= _FTOL * max(cost, 1.0) or moved <= _XTOL:
            return Optimum(x, r, cols, vals, True, "converged", nfev)
    return Optimum(x, r, cols, vals, False, "too many steps", nfev)


def aitken(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    """The limit of a geometrically converging sequence a, b, c, componentwise (Aitken's
    delta-squared), where its steps shrink by a factor in (0, 0.95); the last term elsewhere."""
    d1, d2 = b - a, c - b
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = d2 / d1
        jump = c + d2 * ratio / (1.0 - ratio)
    ok = np.isfinite(jump) & (ratio > 0.0) & (ratio < 0.95)
    return np.where(ok, jump, c)


def bounds(design: Design):
    lo = np.full(design.n_params, -np.inf)
    hi = np.full(design.n_params, np.inf)
    for ci in range(design.n_curves):
        lo[3 * ci : 3 * ci + 3] = (0.0, 0.0, LOG_LAMBDA_BOUNDS[0])
        hi[3 * ci : 3 * ci + 3] = (89.9, 89.9, LOG_LAMBDA_BOUNDS[1])
    lo[3 * design.n_curves : design.n_fixed] = 0.0
    hi[3 * design.n_curves : design.n_fixed] = 89.9
    return lo, hi


def information(design: Design, opt: Optimum) -> np.ndarray:
    """The information matrix of every parameter: J^T J over the points and the penalties (the
    pseudo-residuals' Gauss-Newton square is not their curvature, which is small beside the
    points')."""
    keep = np.ones(opt.fun.size, bool)
    keep[design.pseudo_rows()] = False
    return design.normal_equations(opt.cols, opt.vals, opt.fun, keep)[0]


def update_sigma(design: Design, opt: Optimum, sigma):
    """sigma per group at fixed parameters: the maximum of the group's log-likelihood in sigma
    (its exact terms' normal densities, the censored terms' probabilities and the truncations'
    divisors), with each exact point's degree of freedom counted as one less its leverage in the
    fit, and floored at the angle reading's own sd.  (Its residuals' mean square alone is the
    maximum only without the censored and truncation terms; with them it let the stop curve of a
    series run off to a wide sigma fitted by the far tail of the release-conditioned density.)"""
    info = information(design, opt)
    try:
        inv = np.linalg.inv(info)
    except np.linalg.LinAlgError:
        inv = np.linalg.pinv(info)
    n = design.n_points
    c, w = opt.cols[:n], opt.vals[:n]
    # leverage_i = J_i inv J_i^T over the (at most four) parameters of row i
    leverage = np.einsum("ia,iab,ib->i", w, inv[c[:, :, None], c[:, None, :]], w)
    d, d_trunc, _, _ = design.differences(opt.x)
    trunc_group = design.sigma_group[design.trunc_rows]
    new = sigma.copy()
    dof = np.zeros(sigma.size)
    # Each term counts by its weight (1 - its outlier probability under a mixture; else 1).
    weight, trunc_weight = design.weight, design.weight[design.trunc_rows]
    for gi in range(sigma.size):
        group = design.sigma_group == gi
        exact = design.exact & group
        dof[gi] = max(float(weight[exact].sum() - leverage[exact].sum()), 1.0)
        ss = float(np.sum(weight[exact] * d[exact] ** 2))
        censored = d[~design.exact & group]
        w_censored = weight[~design.exact & group]
        truncated = d_trunc[trunc_group == gi]
        w_truncated = trunc_weight[trunc_group == gi]

        def minus_log_l(
            log_s,
            ss=ss,
            n=dof[gi],
            censored=censored,
            truncated=truncated,
            wc=w_censored,
            wt=w_truncated,
        ):
            s_ = math.exp(log_s)
            return (
                n * log_s
                + 0.5 * ss / s_**2
                - float(np.sum(wc * log_phi(censored / s_)))
                + float(np.sum(wt * log_phi(truncated / s_)))
            )

        floor = math.log(design.resolution_floor[gi])
        start = math.log(max(math.sqrt(ss / dof[gi]), design.resolution_floor[gi]))
        opt = optimize.minimize_scalar(
            minus_log_l, bounds=(floor, max(start + 3.0, floor + 1e-6)), method="bounded"
        )
        new[gi] = math.exp(float(opt.x)) if opt.fun <= minus_log_l(floor) else math.exp(floor)
    return new, dof


def packing_reml(design: Design, opt: Optimum, run_sd):
    """The relative packing sd s of the runs that do not state it, by restricted maximum
    likelihood of the model linearised at the current fit.

    With the exact and censored terms' whitened residuals r = X theta + Z delta - y (X the fixed
    parameters' columns, Z the runs', one per row), y ~ N(X theta, V), V = I + Z S Z^T, S the
    runs' variances: per run V_r^-1 = I - k_r z_r z_r^T with k_r = s_r^2 / (1 + s_r^2 |z_r|^2),
    so the REML criterion log|V| + log|X^T V^-1 X| + y^T P y needs only per-run sums.  Returns
    (s, (lo, hi) of its 95 % profile interval, whether it hit a bound).
    """
    n = design.n_points
    v, r = opt.x, opt.fun
    x = np.zeros((n, design.n_fixed))
    for a in range(3):
        np.add.at(x, (np.arange(n), opt.cols[:n, a]), opt.vals[:n, a])
    run = design.run
    z = opt.vals[:n, 3]
    _, _, delta = design.unpack(v)
    # Working response: y = X theta_hat + Z delta_hat - r_hat.
    theta = v[: design.n_fixed]
    y = x @ theta + z * delta[run] - r[:n]
    a = np.bincount(run, z * z, design.n_runs)
    b = np.zeros((design.n_runs, design.n_fixed))
    np.add.at(b, run, x * z[:, None])
    c = np.bincount(run, z * y, design.n_runs)
    xtx, xty, yty = x.T @ x, x.T @ y, float(y @ y)
    est = design.estimated_runs

    def criterion(log_s):
        s2 = np.where(est, math.exp(2 * log_s), run_sd**2)
        k = s2 / (1.0 + s2 * a)
        m = xtx - (b * k[:, None]).T @ b
        mv = xty - b.T @ (k * c)
        q = yty - float(np.sum(k * c * c))
        sign, logdet = np.linalg.slogdet(m)
        if sign <= 0:
            return np.inf
        return float(np.sum(np.log1p(s2 * a)) + logdet + q - mv @ np.linalg.solve(m, mv))

    lo_b, hi_b = (math.log(v) for v in PACKING_REL_SD_BOUNDS)
    grid = np.linspace(lo_b, hi_b, 41)
    values = np.array([criterion(t) for t in grid])
    best = int(np.argmin(values))
    a_, b_ = grid[max(best - 1, 0)], grid[min(best + 1, grid.size - 1)]
    opt = optimize.minimize_scalar(criterion, bounds=(a_, b_), method="bounded")
    log_s, f_min = float(opt.x), float(opt.fun)
    if values[best] < f_min:
        log_s, f_min = float(grid[best]), float(values[best])
    level = f_min + 3.841458820694124  # the criterion is -2 log L_R: a rise of chi2(1, 95 %)

    def excess(t):
        return criterion(t) - level

    lo = math.exp(lo_b)
    if excess(lo_b) > 0:
        lo = math.exp(optimize.brentq(excess, lo_b, log_s, xtol=1e-8))
    hi = math.inf
    if excess(hi_b) > 0:
        hi = math.exp(optimize.brentq(excess, log_s, hi_b, xtol=1e-8))
    at_bound = log_s <= lo_b + 1e-6 or log_s >= hi_b - 1e-6
    return math.exp(log_s), (lo, hi), at_bound


def packing_record(design: Design, estimated: bool, rel_sd, ci, at_bound) -> dict:
    """The relative packing sd a series' fit used: estimated (with its interval) or stated."""
    return {
        "estimated": estimated,
        "rel_sd": float(rel_sd) if estimated else math.nan,
        "rel_sd_ci95": [float(ci[0]), float(ci[1])] if estimated else [math.nan, math.nan],
        "at_bound": bool(at_bound),
        "stated_rel_sd": sorted(
            {float(s) for s in design.run_rel_sd_stated[~design.estimated_runs]}
        ),
    }


# The central-difference step of the fixed parameters (deg, log mm) and of the run effects (log
# thickness factor) in the derivatives of the terms the run effects follow.
GRADIENT_STEP = 1e-3


def followed_gradient(design, values, totals, per_run, info, step=GRADIENT_STEP) -> np.ndarray:
    """The total derivative in the fixed parameters at ``values`` of a term that depends on the
    run effects too, the run effects following the parameters at their joint mode: d delta /
    d theta = -H_dd^-1 H_dt from ``info`` (every parameter's Gauss-Newton information).
    ``totals(vectors)``: the term at each row of ``vectors`` (all the central differences'
    points at once, so that a term can share their work); ``per_run(v)``: its part of each run,
    which depends on that run's effect only, so that the run effects are stepped all at once.
    Central differences."""
    values = np.asarray(values, dtype=float)
    n = design.n_fixed
    vectors = []
    for k in range(n):
        shift = np.zeros(values.size)
        shift[k] = step
        vectors += [values + shift, values - shift]
    terms = np.asarray(totals(np.array(vectors).reshape(2 * n, values.size)), dtype=float)
    grad = (terms[0::2] - terms[1::2]) / (2.0 * step)
    shift = np.zeros(values.size)
    shift[n:] = step
    grad_delta = (per_run(values + shift) - per_run(values - shift)) / (2.0 * step)
    follow = -np.linalg.solve(info[n:, n:], info[n:, :n])
    return grad + follow.T @ grad_delta


def followed_gains_gradient(design, values, info, rows, gains) -> np.ndarray:
    """``followed_gradient`` of a term that is a sum of gains over rows of the design, each in
    one run: ``gains(v)`` the gains of the rows ``rows[0]`` at ``v`` (the held runs' or the
    releases' after failed tries); zero where there are no such rows."""
    index = rows[0]
    if index.size == 0:
        return np.zeros(design.n_fixed)
    runs = design.run[index]
    return followed_gradient(
        design,
        values,
        lambda vectors: [float(np.sum(gains(v))) for v in vectors],
        lambda v: np.bincount(runs, gains(v), design.n_runs),
        info,
    )
