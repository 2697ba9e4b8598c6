"""Confidence intervals of one curve fit, four ways, all filling the same fields.

- ``covariance``: the least-squares covariance scaled by the residual variance, t quantile with
  n - p degrees of freedom.  Fast; assumes independent points.
- ``bootstrap``: whole runs are resampled with replacement and the fit is repeated.  Points of
  one run share the run's packing fraction and the chain of avalanches (the thickness after
  avalanche k is the thickness before k+1), so the run, not the point, is the independent unit.
  The interval is estimate +- t(R - 1) * bootstrap sd (R runs; log scale for lambda), which
  behaves better than percentiles when there are few runs.
- ``profile``: F-test profile of the sum of squares, the other free parameters refitted at
  every held value.
- ``emcee``: the posterior by emcee, the noise level a nuisance parameter, seeded;
  equal-tailed 2.5-97.5% posterior quantiles.

Every method works on a ``least_squares.CurveData``: its ``sigma_deg`` (the residual sd, floored at
the angle reading's resolution by the caller) scales the covariance and the profile's threshold,
and bounds the emcee noise level from below, so that data without scatter never give an
interval narrower than the reading allows.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
from scipy import optimize

from ...words import plural
from ..stats import CI_LEVEL, Z95, exp_or_nan, f_quantile, t_quantile
from . import batch_fit
from .least_squares import (
    INTERNAL,
    INVALID_RESIDUAL_DEG,
    PARAMS,
    CurveData,
    fit_curve,
    residual,
)


def _ci_from_center_sd(center: dict, sd: dict, q: float, free: list) -> dict:
    ci = {}
    for name in PARAMS:
        key = INTERNAL[name]
        if key not in free:
            ci[name] = (math.nan, math.nan)
            continue
        s = sd[key]
        c = center[key]
        if s is None or not np.isfinite(s):
            ci[name] = (math.nan, math.nan)
        elif name == "lambda":
            ci[name] = (exp_or_nan(c - q * s), exp_or_nan(c + q * s))
        else:
            ci[name] = (c - q * s, c + q * s)
    return ci


def ci_covariance(res, free, dof):
    q = t_quantile(dof)
    center = {k: res.params[k].value for k in INTERNAL.values()}
    sd = {k: res.params[k].se for k in free}
    reasons = []
    if any(s is None for s in sd.values()):
        reasons.append("singular covariance: no standard error, no error bar")
    if dof <= 0:
        reasons.append(f"no degrees of freedom left ({dof})")
    return _ci_from_center_sd(center, sd, q, free), reasons, {}


def _refit(data: CurveData, start_params):
    res = fit_curve(start_params.copy(), data)
    if not res.converged and res.n_evaluations == 0:
        return None
    return {k: res.params[k].value for k in INTERNAL.values()}


def ci_bootstrap(res, data: CurveData, runs, free, seed, n_boot):
    rng = np.random.default_rng(seed)
    reasons = []
    if runs is None:
        units = np.arange(data.h.size)
        reasons.append("no run labels: points resampled as if independent")
    else:
        units = runs
    labels, inverse = np.unique(units, return_inverse=True)
    groups = [np.flatnonzero(inverse == i) for i in range(labels.size)]
    n_units = len(groups)
    if n_units < 3:
        reasons.append(
            f"only {plural(n_units, 'run', in_words=False)}: "
            "a run bootstrap cannot estimate the spread"
        )
        nan = {k: math.nan for k in free}
        center = {k: res.params[k].value for k in INTERNAL.values()}
        return _ci_from_center_sd(center, nan, math.nan, free), reasons, {"n_boot": n_boot}
    # All refits at once (batch_fit): a resample of runs weights each point by its run's count.
    picks = np.array([rng.integers(0, n_units, n_units) for _ in range(n_boot)]).reshape(
        n_boot, n_units
    )
    x, ok = batch_fit.fit_weighted(res.params, data, batch_fit.run_weights(inverse, picks, n_units))
    draws = {k: [] for k in free}
    failed = 0
    for b in range(n_boot):
        if ok[b]:
            est = batch_fit.values_of(res.params, res.params.free(), x[b])
        else:  # the one refit the batch could not settle, alone as before
            idx = np.concatenate([groups[i] for i in picks[b]])
            est = _refit(data.subset(idx), res.params)
        if est is None or not all(np.isfinite(est[k]) for k in free):
            failed += 1
            continue
        for k in free:
            draws[k].append(est[k])
    if failed > 0.1 * n_boot:
        reasons.append(f"{failed} of {n_boot} bootstrap refits failed")
    sd = {k: (float(np.std(v, ddof=1)) if len(v) > 2 else math.nan) for k, v in draws.items()}
    q = t_quantile(n_units - 1)
    center = {k: res.params[k].value for k in INTERNAL.values()}
    return (
        _ci_from_center_sd(center, sd, q, free),
        reasons,
        {
            "n_boot": int(n_boot),
            "n_boot_failed": int(failed),
            "resampled_unit": "run" if runs is not None else "point",
        },
    )


def _profile_bounds(res, data: CurveData, key, free, dof):
    """F-test profile of one free parameter: where chi2, minimised over the other free
    parameters with this one held, exceeds its minimum by the 95% F(1, dof) threshold times the
    residual variance (sigma^2 of ``data`` when set, else chi2 / dof)."""
    scale = data.sigma_deg**2 if data.sigma_deg is not None else res.sum_of_squares / dof
    crit = f_quantile(CI_LEVEL, 1, dof)
    others = [k for k in free if k != key]
    best = res.params[key].value

    def chi2_at(value, start):
        start[key].value = float(value)
        start[key].fitted = False
        if not others:
            return float(np.sum(residual(start, data) ** 2)), start
        fit = fit_curve(start, data, xtol=1e-8)
        return fit.sum_of_squares, fit.params

    se = res.params[key].se
    step0 = se if (se is not None and np.isfinite(se) and se > 0) else 0.5
    bounds = []
    for sign in (-1, 1):
        lim = res.params[key].lower if sign < 0 else res.params[key].upper
        # Walk out from the optimum, each held fit started from the previous one.
        start = res.params.copy()
        edge, value, step = best, math.nan, step0
        for _ in range(60):
            trial = best + sign * step
            if (trial - lim) * sign >= 0:
                trial = lim
            chi2, start = chi2_at(trial, start.copy())
            if (chi2 - res.sum_of_squares) / scale > crit:
                held = start

                def excess(v, held=held):
                    return (chi2_at(v, held.copy())[0] - res.sum_of_squares) / scale - crit

                value = optimize.brentq(
                    excess, min(edge, trial), max(edge, trial), xtol=1e-8, rtol=1e-9
                )
                break
            if trial == lim:
                break
            edge, step = trial, step * 1.6
        bounds.append(value)
    return tuple(bounds)


def ci_profile(data: CurveData, res, free, dof):
    """Profile-likelihood (F-test) intervals of every free parameter."""
    reasons = []
    ci = {name: (math.nan, math.nan) for name in PARAMS}
    for name in PARAMS:
        key = INTERNAL[name]
        if key not in free:
            continue
        lo, hi = _profile_bounds(res, data, key, free, dof)
        if name == "lambda":
            lo, hi = exp_or_nan(lo), exp_or_nan(hi)
        ci[name] = (lo, hi)
    if any(math.isnan(v) for name in PARAMS if INTERNAL[name] in free for v in ci[name]):
        reasons.append("the profile likelihood does not reach the 95% level on both sides")
    return (
        ci,
        reasons,
        {"profile": f"F-test, {plural(len(free), 'free parameter', in_words=False)}"},
    )


def ci_emcee(data: CurveData, res, free, seed, steps, nwalkers, burn, sigma_floor=0.0):
    """Posterior quantiles from emcee, the noise level a nuisance parameter, uniform priors
    within the bounds (the noise never below ``sigma_floor``, the reading's own); equal-tailed
    2.5-97.5%."""
    import emcee

    reasons = []
    params = res.params.copy()
    sigma = max(float(np.std(res.residual_deg)), sigma_floor, 1e-6)
    ln_sigma_bounds = (math.log(max(sigma / 100, sigma_floor, 1e-300)), math.log(sigma * 100))
    lo = np.array([params[k].lower for k in free] + [ln_sigma_bounds[0]])
    hi = np.array([params[k].upper for k in free] + [ln_sigma_bounds[1]])
    n = data.h.size

    def log_probability(thetas):
        """Every walker's log-posterior at once (emcee's vectorize): the law over (walkers,
        points), the prior's bounds as -inf."""
        inside = np.all((thetas >= lo) & (thetas <= hi), axis=1)
        out = np.full(thetas.shape[0], -np.inf)
        if inside.any():
            x = thetas[inside]
            r = data.angle[None, :] - batch_fit.model(params, free, x[:, :-1], data)
            r = np.where(np.isfinite(r), r, INVALID_RESIDUAL_DEG)
            ln_s = x[:, -1]
            out[inside] = -0.5 * np.sum(r * r, axis=1) * np.exp(-2 * ln_s) - n * ln_s
        return out

    rng = np.random.default_rng(seed)
    ndim = len(free) + 1
    nwalkers = max(int(nwalkers), 2 * ndim + 2)
    # Start the walkers in a small ball around the optimum, inside the bounds.
    centre = np.array([res.params[k].value for k in free] + [math.log(sigma)])
    scale = []
    for k in free:
        s = res.params[k].se
        scale.append(s if (s is not None and np.isfinite(s) and s > 0) else 1e-2)
    scale.append(0.05)
    pos = np.clip(centre + 1e-2 * np.array(scale) * rng.standard_normal((nwalkers, ndim)), lo, hi)
    sampler = emcee.EnsembleSampler(nwalkers, ndim, log_probability, vectorize=True)
    sampler.random_state = np.random.RandomState(int(seed)).get_state()
    with warnings.catch_warnings(), np.errstate(all="ignore"):
        warnings.simplefilter("ignore")
        sampler.run_mcmc(pos, int(steps), progress=False)
    chain = sampler.get_chain(discard=int(burn), flat=True)
    ci = {name: (math.nan, math.nan) for name in PARAMS}
    tail = 100 * (1 - CI_LEVEL) / 2
    for name in PARAMS:
        key = INTERNAL[name]
        if key not in free:
            continue
        lo_q, hi_q = np.percentile(chain[:, free.index(key)], [tail, 100 - tail])
        if name == "lambda":
            lo_q, hi_q = math.exp(lo_q), math.exp(hi_q)
        ci[name] = (float(lo_q), float(hi_q))
    acc = float(np.mean(sampler.acceptance_fraction))
    if acc < 0.1:
        reasons.append(f"emcee acceptance fraction {acc:.2f} is low: chain may not have mixed")
    settings = {"steps": int(steps), "nwalkers": nwalkers, "burn": int(burn)}
    try:
        sampler.get_autocorr_time(discard=int(burn))
    except emcee.autocorr.AutocorrError:
        settings["note"] = "chain shorter than 50 autocorrelation times (quantiles approximate)"
    return ci, reasons, settings


def sd_from_ci(ci, values):
    z = Z95
    sd = {}
    for name, key in (("theta1", "theta1_deg"), ("theta2", "theta2_deg")):
        lo, hi = ci[name]
        sd[key] = (hi - lo) / (2 * z) if np.isfinite(lo) and np.isfinite(hi) else math.nan
    lo, hi = ci["lambda"]
    sd["log_lambda"] = (
        (math.log(hi) - math.log(lo)) / (2 * z)
        if np.isfinite(lo) and np.isfinite(hi) and lo > 0
        else math.nan
    )
    return sd
