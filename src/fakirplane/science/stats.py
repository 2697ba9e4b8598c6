"""Confidence levels, quantiles and the propagation of uncertainties, defined once.

Quantiles come from ``scipy.special`` (a third of the import cost of ``scipy.stats``, with the
same values to the last bit), imported when first needed.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

CI_LEVEL = 0.95
# Two-sided 95% normal quantile, Phi^-1(0.975) (equal to normal_quantile(0.975) to the last bit).
Z95 = 1.959963984540054


def exp_or_nan(v: float) -> float:
    """exp of a log-scale bound; a bound that over- or underflows is unknown, not 0 or inf."""
    return math.exp(v) if -700.0 < v < 700.0 else math.nan


def t_quantile(dof: float, level: float = CI_LEVEL) -> float:
    """Two-sided quantile of Student's t with ``dof`` degrees of freedom (NaN if dof <= 0)."""
    if not dof > 0:
        return math.nan
    from scipy import special

    return float(special.stdtrit(dof, 0.5 + level / 2))


def normal_quantile(p: float) -> float:
    from scipy import special

    return float(special.ndtri(p))


def f_quantile(p: float, dfn: float, dfd: float) -> float:
    from scipy import special

    return float(special.fdtri(dfn, dfd, p))


def coverage_interval(n_covered: int, n: int, level: float = CI_LEVEL) -> tuple[float, float]:
    """Clopper-Pearson interval of a coverage fraction (how far Monte-Carlo noise can move it)."""
    if n == 0:
        return math.nan, math.nan
    from scipy import special

    a = (1 - level) / 2
    lo = 0.0 if n_covered == 0 else float(special.betaincinv(n_covered, n - n_covered + 1, a))
    hi = 1.0 if n_covered == n else float(special.betaincinv(n_covered + 1, n - n_covered, 1 - a))
    return lo, hi


def rms_interval(rms: float, n: int, level: float = CI_LEVEL) -> tuple[float, float]:
    """Interval of the sd that a root-mean-square error of ``n`` unbiased normal errors
    estimates: n rms^2 / sd^2 follows chi-square(n), so sd lies in
    [rms sqrt(n / q_hi), rms sqrt(n / q_lo)] with q the chi-square quantiles."""
    if n <= 0 or not math.isfinite(rms):
        return math.nan, math.nan
    from scipy import special

    a = (1 - level) / 2
    q_lo, q_hi = float(special.chdtri(n, 1 - a)), float(special.chdtri(n, a))
    return rms * math.sqrt(n / q_hi), rms * math.sqrt(n / q_lo)


def sd_from_interval(lo: float, hi: float, z: float = Z95) -> float:
    """The standard deviation a symmetric 95% interval stands for (NaN if a bound is unknown)."""
    if math.isfinite(lo) and math.isfinite(hi):
        return (hi - lo) / (2 * z)
    return math.nan


def propagate_var(gradient: Sequence[float], covariance) -> float:
    """Linear (delta-method) propagation: variance of f given its gradient and the inputs'
    covariance matrix."""
    g = np.asarray(gradient, dtype=float)
    cov = np.asarray(covariance, dtype=float)
    return float(g @ cov @ g)


def covariance_from(sds: Sequence[float], correlation=None):
    """Covariance matrix from standard deviations and a correlation matrix (identity if None)."""
    s = np.asarray(sds, dtype=float)
    corr = np.eye(s.size) if correlation is None else np.asarray(correlation, dtype=float)
    return corr * np.outer(s, s)
