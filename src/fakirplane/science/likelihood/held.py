"""A run held at the tilt limit by failed releases: its layer's trigger lay below the limit, and
every release the tilt tried from there up to the limit failed.

The series likelihood reads a run that ended at the tilt limit M with a layer h at rest as a
trigger above the limit, P(T > M) with T ~ N(theta_start(h), sigma_start)
(``likelihood.terms``).  The procedure (raw_data/README.md) holds a layer there in a second way:
the tilt, at a' = max(a0, T) (a0 the angle the run had reached, its last avalanche's), tries a
release; a stop draw that would leave the layer as thick as it was, theta_stop(h) >= a + eps
(eps of sd sigma_stop), releases nothing and the tilt goes on by one reading s; the layer is
held when the tilt passes M first.  So

    P(held) = P(T > M) + integral_{-inf}^{M} f_T(t) prod_{k=0}^{K(t)} q(a'(t) + k s) dt,
    q(a) = Phi((theta_stop(h) - a) / sigma_stop),  K(t) = floor((M - a'(t)) / s),

a term of both curves.  Below a0 the trigger is clamped (a' = a0: one product, times
P(T < a0)); between a0 and M the integral runs over each reading's interval of t, where K is
constant, by Gauss-Legendre.  ``log_held_gains`` is log P(held) - log P(T > M), what the term
adds to each run's log-likelihood; ``held_gradient`` its derivative in the fixed parameters, the
run effects following them at their joint mode as in ``likelihood.laplace``.

Pure functions: arrays in, arrays out.
"""

from __future__ import annotations

import numpy as np
from scipy import special

from .. import law as law_mod
from .solver import followed_gains_gradient
from .terms import Term

# Gauss-Legendre nodes in each reading's interval of the trigger (the product is smooth there);
# the trigger's density is followed down to this many sd below its mean.
_NODES = 6
_TAIL_SD = 8.0
# A held run whose gain is below this (in log-likelihood) at the joint mode is left out of the
# term's gradient: its part of a parameter's shift is below 1e-5 of the parameter's sd.
NEGLIGIBLE_GAIN = 1e-7


def log_failed_releases(mu_start, sd_start, mu_stop, sd_stop, a0, limit, step):
    """log of the integral term of P(held) (module doc) for each run, arrays alike in shape:
    the start curve's mean and sd at the layer, the stop curve's, the angle reached, the tilt
    limit and the reading (deg).  -inf where no trigger below the limit is possible."""
    args = np.broadcast_arrays(*(np.asarray(x, float) for x in (mu_start, sd_start, mu_stop)))
    mu_t, sd_t, mu_s = (a.ravel() for a in args)
    sd_s, a0, limit, step = (
        np.broadcast_to(np.asarray(x, float), mu_t.shape).ravel()
        for x in (sd_stop, a0, limit, step)
    )
    out = np.full(mu_t.size, -np.inf)
    nodes, weights = np.polynomial.legendre.leggauss(_NODES)
    for i in range(mu_t.size):
        out[i] = _log_failed_one(
            mu_t[i], sd_t[i], mu_s[i], sd_s[i], a0[i], limit[i], step[i], nodes, weights
        )
    return out.reshape(args[0].shape)


def _log_failed_one(mu_t, sd_t, mu_s, sd_s, a0, limit, step, nodes, weights) -> float:
    if a0 > limit:
        return -np.inf
    n_max = int(np.floor((limit - a0) / step))
    # the clamped trigger: every attempt from a0 on, on the angles a0 + k s <= limit
    tries = a0 + step * np.arange(n_max + 1)
    parts = [special.log_ndtr((a0 - mu_t) / sd_t) + np.sum(special.log_ndtr((mu_s - tries) / sd_s))]
    low = max(a0, mu_t - _TAIL_SD * sd_t)
    if low < limit:
        # t in (limit - (k + 1) s, limit - k s]: k + 1 attempts, at t, t + s, ..., t + k s
        k_top = int(np.floor((limit - low) / step))
        k = np.arange(k_top + 1)
        upper = limit - k * step
        lower = np.maximum(limit - (k + 1) * step, low)
        k, upper, lower = k[upper > lower], upper[upper > lower], lower[upper > lower]
        half = 0.5 * (upper - lower)
        t = 0.5 * (upper + lower)[:, None] + half[:, None] * nodes[None, :]
        attempts = t[:, :, None] + step * np.arange(k_top + 1)[None, None, :]
        used = np.arange(k_top + 1)[None, None, :] <= k[:, None, None]
        log_q = np.where(used, special.log_ndtr((mu_s - attempts) / sd_s), 0.0)
        log_density = -0.5 * ((t - mu_t) / sd_t) ** 2 - np.log(sd_t * np.sqrt(2.0 * np.pi))
        terms = log_density + log_q.sum(axis=2) + np.log(weights * half[:, None])
        parts.append(special.logsumexp(terms))
    return float(special.logsumexp(parts))


def held_rows(design):
    """The held runs whose plane has both curves fitted: their term indices, the index of the
    same plane's stop curve (-1 for the bottom's own theta1), the angle each run had reached
    (its last avalanche's start, 0 before any) and the plane's reading."""
    held = np.flatnonzero(design.kind == Term.TILT_LIMIT)
    reading = {p.plane: p.angle_resolution_deg for p in design.planes}
    rows, a0, step, stop_sigma = [], [], [], []
    starts = np.isin(design.kind, (Term.START, Term.START_CLAMPED))
    for i in held:
        plane = design.plane_of_term[i]
        slot = design.slots.get((plane, "stop"))
        if "stop" not in design.curve_index or slot is None or not slot.fitted:
            continue
        same_run = starts & (design.run == design.run[i])
        rows.append(i)
        a0.append(float(design.angle[same_run].max()) if same_run.any() else 0.0)
        step.append(float(reading[plane]))
        stop_sigma.append(design.sigma_of[(plane, "stop")])
    return np.asarray(rows, int), np.asarray(a0), np.asarray(step), np.asarray(stop_sigma, int)


def held_rows_that_count(design, v, sigma):
    """``held_rows`` less the runs whose gain at ``v`` is below NEGLIGIBLE_GAIN."""
    rows = held_rows(design)
    keep = log_held_gains(design, v, sigma, rows) >= NEGLIGIBLE_GAIN
    return tuple(part[keep] for part in rows)


def stop_angles(design, v, index, h_mm) -> np.ndarray:
    """The stop curve's angle at each term's layer ``h_mm`` (its true thickness), on the term's
    plane: theta1 its fakir plane's, or the bottom's (the held runs' and the tries' terms)."""
    g, f, _ = design.unpack(v)
    ci = design.curve_index["stop"]
    where = {k: i for i, k in enumerate(design.fakir_keys)}
    fakir = np.array([where.get((design.plane_of_term[i], "stop"), -1) for i in index], int)
    theta1 = np.where(fakir >= 0, f[np.maximum(fakir, 0)] if f.size else g[ci, 0], g[ci, 0])
    return law_mod.theta_from_h(h_mm, theta1, g[ci, 1], np.exp(g[ci, 2]), design.law)


def log_held_gains(design, v, sigma, rows=None) -> np.ndarray:
    """log P(held) - log P(T > M) of every held run of ``rows`` at ``v`` (module doc): what the
    failed releases add to the run's term.  ``rows``: ``held_rows(design)``, if known."""
    rows = held_rows(design) if rows is None else rows
    index, a0, step, stop_sigma = rows
    if index.size == 0:
        return np.zeros(0)
    theta1, theta2, lam, delta = design.point_curves(v)
    h = design.h[index] * np.exp(-delta[index])
    limit = design.angle[index]
    mu_t = law_mod.theta_from_h(h, theta1[index], theta2[index], lam[index], design.law)
    sd_t = sigma[design.sigma_group[index]]
    mu_s = stop_angles(design, v, index, h)
    log_above = special.log_ndtr((mu_t - limit) / sd_t)
    log_failed = log_failed_releases(mu_t, sd_t, mu_s, sigma[stop_sigma], a0, limit, step)
    return np.logaddexp(log_above, log_failed) - log_above


def held_gradient(design, values, sigma, info, rows=None) -> np.ndarray:
    """The total derivative of the summed ``log_held_gains`` in the fixed parameters at
    ``values``, the run effects following them at their joint mode (``info`` every parameter's
    Gauss-Newton information), by central differences; in the run effects all at once, each
    held run's gain depending on its own run's effect only (one held layer a run: its end;
    ``solver.followed_gains_gradient``)."""
    rows = held_rows(design) if rows is None else rows
    return followed_gains_gradient(
        design, values, info, rows, lambda v: log_held_gains(design, v, sigma, rows)
    )
