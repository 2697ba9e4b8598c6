"""A release after failed tries, and the start's reading: the start logged at the reading of the
angle the layer released at, which may lie some readings above its trigger.

The series likelihood reads a start logged at A as the trigger, N(A; theta_start(h), sigma)
(a left-censored Phi((A - theta_start(h)) / sigma) within 1.5 readings of the run's previous
avalanche), and the avalanche's stop as the stop given its release at A, divided by the
probability of that release, 1 - q(A), q(a) = Phi((theta_stop(h) - a) / sigma_stop) the
probability that a stop draw at a leaves the layer as thick as it was (``likelihood.terms``).
The procedure (raw_data/README.md) tries a release at the trigger a' = max(a0, T), a0 the angle
the run had reached; a failed try releases nothing and the tilt goes on by one reading s; the
angle is logged rounded to the reading.  So the probability that a layer is released at an
angle logged A is

    P(A) = integral over x in (A - s/2, A + s/2) of
               sum_k f_T(x - k s) [x - k s > a0] prod_{j=1}^{k} q(x - j s) (1 - q(x)) dx
           + P(T <= a0) prod_{j=0}^{n-1} q(a0 + j s) (1 - q(A)),   A = a0 + n s,

the trigger read k readings below the release, or clamped at a0 and released after n failed
tries there and above; a0 is taken as the previous avalanche's logged angle (0 for a run's
first).  The avalanche's terms are then P(A) g / (1 - q(A)), g the stop's density at A, in
place of the start's own term times g / (1 - q(A)) (for a density of the trigger flat over a
few readings, sum_k q^k = 1 / (1 - q), and the two agree).  ``log_try_gains`` is what this
adds to the avalanche's log-likelihood, log P(A) less the log of the start's own term (its
density times the reading, or its Phi), for every start whose plane has both curves fitted;
``tries_gradient`` its derivative in the fixed parameters, the run effects following them at
their joint mode as in ``likelihood.laplace``.  The integral is by Gauss-Legendre over each
half of the reading (a trigger k readings below reaches a0 at its middle).

Pure functions: arrays in, arrays out.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import special

from .. import law as law_mod
from .held import stop_angles
from .solver import followed_gains_gradient
from .terms import Term, _previous_in_run

# Gauss-Legendre nodes over each half of the reading's interval of the release angle.
_NODES = 2
# Failed tries counted at most (a trigger this many readings below its release); each adds a
# factor q <= Phi(0) = 1/2 where the release is likelier than not, far less in practice.
MAX_TRIES = 40
# A start whose one-try factor q(A - s) is below this at the joint mode is left out of the
# term: the tries' part of its gain is below about 1e-10 in log-likelihood; the reading's part
# (the trigger's density curved over one reading, s^2 f''/(24 f), about 1e-3 at 2 sd for a
# reading of a quarter sd) is left out with it.
NEGLIGIBLE_Q = 1e-10


def log_logged_start(mu_start, sd_start, mu_stop, sd_stop, angle, previous, step):
    """log P(A) (module doc) of each start, arrays alike in shape: the start curve's mean and
    sd at the layer, the stop curve's, the logged angle, the run's previous avalanche's logged
    angle (NaN: the run's first, reached from 0) and the reading (deg)."""
    mu_t, sd_t, mu_s, sd_s, angle, step = (
        np.asarray(x, float)[:, None, None]
        for x in (mu_start, sd_start, mu_stop, sd_stop, angle, step)
    )
    prev = np.where(np.isnan(previous), 0.0, np.asarray(previous, float))[:, None, None]
    nodes, weights = _half_nodes()
    k = np.arange(MAX_TRIES + 1)[None, None, :]
    # the release's angle, over the reading's interval about the logged one
    x = angle + step * nodes[None, :, None]
    trigger = x - k * step
    z = (trigger - mu_t) / sd_t
    log_f = -0.5 * z * z - np.log(sd_t * math.sqrt(2.0 * math.pi))
    # the k failed tries below x, at x - s, ..., x - k s (the trigger): cumulated from the
    # release down, each k its own product
    log_fails = np.cumsum(
        np.where(k > 0, special.log_ndtr((mu_s - (x - step * k)) / sd_s), 0.0), axis=2
    )
    log_release = special.log_ndtr((x - mu_s) / sd_s)
    terms = np.where(trigger > prev, log_f + log_fails, -np.inf) + log_release
    log_w = np.log(step * weights[None, :, None])
    above = special.logsumexp(terms + log_w, axis=(1, 2))
    # a trigger below the angle reached is tried there first: a release k readings above it
    tries_from_prev = np.rint((angle - prev) / step)[:, 0, 0]
    clamped = _log_clamped(mu_t, sd_t, mu_s, sd_s, prev, step, tries_from_prev)
    return np.logaddexp(above, clamped)


def _half_nodes():
    """Gauss-Legendre nodes and weights over (-1/2, 1/2) in readings, each half on its own: a
    trigger k readings below the release reaches the angle already reached (a multiple of the
    reading from it) at the interval's middle, where the integrand steps."""
    nodes, weights = np.polynomial.legendre.leggauss(_NODES)
    half = 0.25 * nodes
    return np.concatenate([half - 0.25, half + 0.25]), np.concatenate([weights, weights]) / 4.0


def _log_clamped(mu_t, sd_t, mu_s, sd_s, prev, step, n_tries):
    """log of a trigger below the previous avalanche's angle P, the layer failing the tries
    at P, ..., P + (n - 1) s and released at P + n s (-inf where n < 0 or n > MAX_TRIES)."""
    mu_t, sd_t, mu_s, sd_s, prev, step = (a[:, 0, 0] for a in (mu_t, sd_t, mu_s, sd_s, prev, step))
    j = np.arange(MAX_TRIES + 1)[None, :]
    tried = prev[:, None] + step[:, None] * j
    log_q = special.log_ndtr((mu_s[:, None] - tried) / sd_s[:, None])
    n = n_tries.astype(int)
    fails = np.where(j < n[:, None], log_q, 0.0).sum(axis=1)
    released = special.log_ndtr((prev + step * n - mu_s) / sd_s)
    out = special.log_ndtr((prev - mu_t) / sd_t) + fails + released
    return np.where((n >= 0) & (n <= MAX_TRIES), out, -np.inf)


def try_rows(design):
    """The starts whose plane has both curves fitted and whose avalanche's stop carries the
    release term: their term indices, the index of their plane's stop sigma, the run's previous
    avalanche's logged angle (NaN: none) and the plane's reading."""
    starts = np.flatnonzero(np.isin(design.kind, (Term.START, Term.START_CLAMPED)))
    if "stop" not in design.curve_index or not design.trunc_rows.any() or starts.size == 0:
        return np.zeros(0, int), np.zeros(0, int), np.zeros(0), np.zeros(0)
    previous = _previous_in_run(design.run[starts], design.angle[starts])
    reading = {p.plane: p.angle_resolution_deg for p in design.planes}
    keep, stop_sigma = [], []
    for i in starts:
        key = (design.plane_of_term[i], "stop")
        slot = design.slots.get(key)
        keep.append(slot is not None and slot.fitted)
        stop_sigma.append(design.sigma_of.get(key, -1))
    keep = np.asarray(keep, bool)
    step = np.array([reading[design.plane_of_term[i]] for i in starts[keep]], float)
    return starts[keep], np.asarray(stop_sigma, int)[keep], previous[keep], step


def log_try_gains(design, v, sigma, rows=None) -> np.ndarray:
    """log P(A) less the log of the start's own term (its density times the reading, or
    Phi for a clamped start) of every start of ``rows`` at ``v`` (module doc): what the tries
    and the reading add to the avalanche's terms, each weighed by its start's weight in the
    fit.  ``rows``: ``try_rows(design)``, if known."""
    index, stop_sigma, previous, step = try_rows(design) if rows is None else rows
    if index.size == 0:
        return np.zeros(0)
    theta1, theta2, lam, delta = design.point_curves(v)
    h = design.h[index] * np.exp(-delta[index])
    mu_t = law_mod.theta_from_h(h, theta1[index], theta2[index], lam[index], design.law)
    mu_s = stop_angles(design, v, index, h)
    sd_t, sd_s = sigma[design.sigma_group[index]], sigma[stop_sigma]
    angle = design.angle[index]
    z = (angle - mu_t) / sd_t
    own = np.where(
        design.kind[index] == Term.START_CLAMPED,
        special.log_ndtr(z),
        -0.5 * z * z - np.log(sd_t * math.sqrt(2.0 * math.pi)) + np.log(step),
    )
    logged = log_logged_start(mu_t, sd_t, mu_s, sd_s, angle, previous, step)
    return design.weight[index] * (logged - own)


def try_rows_that_count(design, v, sigma):
    """``try_rows`` less the starts whose one-try factor q(A - s) is below NEGLIGIBLE_Q at
    ``v``."""
    rows = try_rows(design)
    index, stop_sigma, _, step = rows
    if index.size == 0:
        return rows
    delta = design.point_curves(v)[3]
    mu_s = stop_angles(design, v, index, design.h[index] * np.exp(-delta[index]))
    q = special.ndtr((mu_s - design.angle[index] + step) / sigma[stop_sigma])
    keep = q >= NEGLIGIBLE_Q
    return tuple(part[keep] for part in rows)


def tries_gradient(design, values, sigma, info, rows=None) -> np.ndarray:
    """The total derivative of the summed ``log_try_gains`` in the fixed parameters at
    ``values``, the run effects following them at their joint mode (``info`` every parameter's
    Gauss-Newton information), by central differences (``solver.followed_gains_gradient``)."""
    rows = try_rows(design) if rows is None else rows
    return followed_gains_gradient(
        design, values, info, rows, lambda v: log_try_gains(design, v, sigma, rows)
    )
