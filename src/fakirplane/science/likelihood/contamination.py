"""Contaminated logs: a two-component mixture per point of a series' likelihood.

Real logs hold points the curves do not describe: an avalanche set off early by a motor jolt or
a vibration (its start point below the starting curve), a layer let out early that drained
completely at a low angle or lost only its top (its stop point off the stopping curve).  In the
terms' own orientation (``likelihood_terms.Design.differences``: data minus model for a start,
model minus data for a stop, angle minus theta2 for a drained layer) an early trigger and a
drained layer are always negative.  A stop point of a layer let out early that kept part of
itself is not: it lies at the early angle with whatever part of the layer stayed, a thickness
the stopping curve does not set, so above the curve or below it (positive: an angle lower than
the curve's at the thickness left); on the bench's cap-only outliers 70 % of their stop points
lie below the curve, 38 % by more than 3 sigma (docs/uncertainty.md).  So each point of a
curve is, with probability 1 - share, the curve's own (the series' terms: Gaussian angle scatter
sigma, the release's truncation, the drained layer's probability) and, with probability share,
contaminated: the curve's scatter less an exponential offset of mean ``mean_deg`` (a start
point, a drained layer), or plus or minus one, either side as likely (a stop point),

    g(d) = (1/mu) exp(d/mu + sigma^2 / (2 mu^2)) Phi(-d/sigma - sigma/mu)     (a start point)
    g2(d) = (g(d) + g(-d)) / 2                                                (a stop point)
    G(d) = Phi(d/sigma) + exp(d/mu + sigma^2 / (2 mu^2)) Phi(-d/sigma - sigma/mu)  (drained)

(the exponentially modified normal density of sigma Z - X, X ~ Exp(mu), its mirror image mixed
in, and its distribution function).  One share and one mean per curve of the series, shared by
its planes as sigma is.  The censored starts (at the previous avalanche's angle, at the tilt
limit) are the curve's own.

Fitted by expectation-maximisation on top of the series' solver: at fixed parameters, the
share and the mean maximise the mixture's log-likelihood (concave in the share: a share of
exactly 0 where the data hold no contamination, so a clean log is fitted as without the
mixture), each point's responsibility of the contaminated component is its outlier
probability, and the parameters are the maximum of the likelihood with every point's terms
weighted by 1 - that probability (the contaminated component's own dependence on the curve,
slight beside its width, left out).  The parameters' covariance is the weighted information less
the information the responsibilities leave missing (Louis' formula, with each point's score).

Pure functions: data in, results out.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import special

# The share is bounded: a curve half of whose points were outliers would be no curve.
SHARE_BOUNDS = (0.0, 0.5)
# The contaminated offsets' mean, in units of the curve's sigma (lower bound: broader than the
# curve's own scatter, else the two components are one) and in degrees (upper bound).
MEAN_MIN_OVER_SIGMA = 5.0
MEAN_MAX_DEG = 15.0
# The means tried (a log grid between the bounds), and the steps of the share.
_MEAN_GRID = 16
_NEWTON_STEPS = 30
_LOG_SQRT_2PI = 0.5 * math.log(2.0 * math.pi)


@dataclass
class Mixture:
    """The contamination of a series: per sigma group (curve) its share and offsets' mean, and
    per term its outlier probability (0 for a term that cannot be contaminated)."""

    share: np.ndarray
    mean_deg: np.ndarray
    outlier_probability: np.ndarray

    def weights(self) -> np.ndarray:
        """Each term's weight in the parameters' fit: 1 - its outlier probability."""
        return 1.0 - self.outlier_probability


def start_mixture(design, v, sigma: np.ndarray) -> Mixture:
    """The mixture at the starting values (fitted to the points with h > 0 only), so that the
    first parameter steps already weigh a drained layer far below theta2 as what it is (the
    design's weights set)."""
    nothing = Mixture(
        share=np.zeros(sigma.size),
        mean_deg=np.full(sigma.size, math.nan),
        outlier_probability=np.zeros(design.n_points),
    )
    return mixture_step(design, v, sigma, nothing)[0]


def _mean_bounds(sigma: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    lo = np.minimum(MEAN_MIN_OVER_SIGMA * sigma, 0.5 * MEAN_MAX_DEG)
    return lo, np.full(sigma.size, MEAN_MAX_DEG)


def clean_log_density(design, d, d_trunc, sigma_rows) -> np.ndarray:
    """Each term's log-likelihood under the curve's own model, up to the Jacobian it shares with
    the contaminated one: the normal density of a point, Phi of a drained layer, less the log
    probability of the release where the terms are conditioned on it."""
    z = d / sigma_rows
    out = np.where(
        design.exact, -0.5 * z * z - np.log(sigma_rows) - _LOG_SQRT_2PI, special.log_ndtr(z)
    )
    t = design.trunc_rows
    if t.any():
        out[t] -= special.log_ndtr(d_trunc / sigma_rows[t])
    return out


def contaminated_log_density(design, d, sigma_rows, mean_rows) -> np.ndarray:
    """Each term's log-likelihood under the contaminated component (module doc): g for a start
    point, g2 for a stop point, G for a drained layer or a censored start."""
    return _log_g(d, design.exact, sigma_rows, mean_rows, design.two_sided)


def _log_g(d, exact, sigma, mu, two_sided=False):
    """log g (exact terms; ``two_sided``: the symmetric g2) or log G (the others) at the
    differences d (module doc)."""

    def tail(x):
        return x / mu + 0.5 * (sigma / mu) ** 2 + special.log_ndtr(-x / sigma - sigma / mu)

    early = tail(d)
    point = np.where(two_sided, np.logaddexp(early, tail(-d)) - math.log(2.0), early)
    return np.where(exact, point - np.log(mu), np.logaddexp(special.log_ndtr(d / sigma), early))


def _best_share(log_ratio: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per column of ``log_ratio`` (log g - log f of each point, one column per mean): the share
    that maximises sum log(1 - share + share g/f), and that maximum.  The sum is concave in the
    share, so its derivative, sum t with t = (r - 1) / (1 - share + share r), decreases: 0 where
    it is <= 0 at share 0, the upper bound where it is >= 0 there, else its root by Newton's
    steps (the second derivative is -sum t^2) kept inside a shrinking bracket."""
    r = np.exp(np.minimum(log_ratio, 600.0))  # g/f, finite (the sums need no more)
    lo = np.full(r.shape[1], SHARE_BOUNDS[0])
    hi = np.full(r.shape[1], SHARE_BOUNDS[1])

    def slope(share):
        t = (r - 1.0) / (1.0 - share + share * r)
        return np.sum(t, axis=0), np.sum(t * t, axis=0)

    rises_at_0, rises_at_top = slope(lo)[0] > 0, slope(hi)[0] > 0
    share = 0.5 * (lo + hi)
    for _ in range(_NEWTON_STEPS if np.any(rises_at_0 & ~rises_at_top) else 0):
        first, second = slope(share)
        lo, hi = np.where(first > 0, share, lo), np.where(first > 0, hi, share)
        with np.errstate(divide="ignore", invalid="ignore"):
            step = share + first / second
        inside = np.isfinite(step) & (step > lo) & (step < hi)
        new = np.where(inside, step, 0.5 * (lo + hi))
        if np.all(np.abs(new - share) < 1e-12):
            share = new
            break
        share = new
    share = np.where(rises_at_top, SHARE_BOUNDS[1], np.where(rises_at_0, share, 0.0))
    value = np.sum(np.log1p(share * (r - 1.0)), axis=0)
    return share, value


def _group_fit(log_f, d, exact, two_sided, sigma, bounds):
    """The share and mean of one curve maximising its mixture log-likelihood at fixed
    parameters: the best share at each mean of a log grid between the bounds (steps of about
    18 %, finer than the likelihood can tell means apart), and the best of them."""
    grid = np.geomspace(bounds[0], bounds[1], _MEAN_GRID)
    log_g = _log_g(d[:, None], exact[:, None], sigma, grid[None, :], two_sided[:, None])
    log_ratio = log_g - log_f[:, None]
    share, value = _best_share(log_ratio)
    best = int(np.argmax(value)) if np.any(share > 0) else 0
    return float(share[best]), float(grid[best])


def update_mixture(design, v, sigma: np.ndarray, mixture: Mixture) -> Mixture:
    """The mixture at fixed parameters ``v`` and noise levels: per curve the share and the mean
    that maximise its log-likelihood, then every term's outlier probability."""
    d, d_trunc, _, _ = design.differences(v)
    sigma_rows = sigma[design.sigma_group]
    with np.errstate(all="ignore"):
        log_f = clean_log_density(design, d, d_trunc, sigma_rows)
    contaminable = design.contaminable & np.isfinite(log_f) & np.isfinite(d)
    share, mean = mixture.share.copy(), mixture.mean_deg.copy()
    lo, hi = _mean_bounds(sigma)
    for gi in range(sigma.size):
        rows = contaminable & (design.sigma_group == gi)
        if not rows.any():
            share[gi] = 0.0
            continue
        with np.errstate(all="ignore"):
            share[gi], mean[gi] = _group_fit(
                log_f[rows],
                d[rows],
                design.exact[rows],
                design.two_sided[rows],
                float(sigma[gi]),
                (float(lo[gi]), float(hi[gi])),
            )
    probability = np.zeros(design.n_points)
    with np.errstate(all="ignore"):
        log_g = contaminated_log_density(design, d, sigma_rows, mean[design.sigma_group])
        pi = share[design.sigma_group]
        logit = np.log(pi) - np.log1p(-pi) + log_g - log_f
        q = special.expit(logit)
    ok = contaminable & (pi > 0) & np.isfinite(q)
    probability[ok] = q[ok]
    return Mixture(share=share, mean_deg=mean, outlier_probability=probability)


def missing_information(design, opt, weights: np.ndarray) -> np.ndarray:
    """The information the responsibilities leave missing (Louis' formula):
    sum over points of w (1 - w) s s^T, s a point's score of the curve's own model, -r dr/dv,
    from the weighted residual rows of ``opt`` (r and its Jacobian each carry sqrt(w))."""
    n = design.n_points
    w = weights
    with np.errstate(divide="ignore", invalid="ignore"):
        factor = np.where(w > 0, np.sqrt(np.clip(1.0 - w, 0.0, 1.0) / w), 0.0)
    vals = opt.vals[:n] * (opt.fun[:n] * factor)[:, None]
    return design.normal_equations(opt.cols[:n], vals, np.zeros(n))[0]


def covariance(design, opt, information: np.ndarray, mixture: Mixture | None) -> np.ndarray:
    """The inverse of the likelihood's information: without a mixture (or with every share 0)
    the information's own, else the weighted information less its missing part, or the
    weighted information alone where that would not be positive definite."""
    if mixture is None or not np.any(mixture.share > 0):
        return np.linalg.inv(information)
    corrected = information - missing_information(design, opt, mixture.weights())
    try:
        np.linalg.cholesky(corrected)
        return np.linalg.inv(corrected)
    except np.linalg.LinAlgError:
        return np.linalg.inv(information)


def curve_summary(design, mixture: Mixture) -> dict:
    """Per curve of the series: its estimated share, the offsets' mean (deg; NaN at share 0) and
    how many of its points are more likely outliers than not."""
    out = {}
    for gi, (_, curve) in enumerate(design.sigma_keys):
        share = float(mixture.share[gi])
        rows = design.sigma_group == gi
        out[curve] = {
            "share": share,
            "early_mean_deg": float(mixture.mean_deg[gi]) if share > 0 else math.nan,
            "n_outliers": int(np.sum(mixture.outlier_probability[rows] > 0.5)),
        }
    return out


def mixture_step(design, v, sigma: np.ndarray, mixture: Mixture) -> tuple[Mixture, float]:
    """One expectation step of the series' fit: the mixture at the current parameters and noise
    levels, the design's weights set from it; returns it and the largest change of a share."""
    new = update_mixture(design, v, sigma, mixture)
    design.weight = new.weights()
    return new, float(np.max(np.abs(new.share - mixture.share), initial=0.0))


def point_probabilities(design, mixture: Mixture | None, plane: str, points) -> np.ndarray:
    """The outlier probability of every row of a plane's points table (NaN: a point of a curve
    not fitted, or no mixture fitted).  A curve's terms are its points in the table's order
    (``likelihood_terms``), then its run ends."""
    out = np.full(len(points), math.nan)
    if mixture is None:
        return out
    curves = points["curve"].to_numpy()
    for ci, curve in enumerate(design.curves):
        rows = np.flatnonzero(curves == curve)
        terms = np.flatnonzero((design.plane_of_term == plane) & (design.curve == ci))
        if terms.size >= rows.size and terms.size:
            out[rows] = mixture.outlier_probability[terms[: rows.size]]
    return out
