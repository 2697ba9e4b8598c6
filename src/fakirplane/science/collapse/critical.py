"""The critical thickness above which a forest of pillars matters: eqs. (5) and (6) of the paper.

Eq. (5), exactly.  On a fakir plane the layer follows eq. (4),

    tan theta(h) = tan theta1(Delta) + (tan theta2 - tan theta1(Delta)) / (1 + h / lambda),

a bottom term that decays with h over lambda, above the pile angle theta1(Delta) of eq. (3),
tan theta1(Delta) = tan theta1_inf + alpha D h_s / Delta^2, which holds the forest term.  The
thickness h_c at which the two terms are equal, the paper's crossover (its eq. 5), solves

    (tan theta2 - tan theta1(Delta)) / (1 + h_c / lambda) = alpha D h_s / Delta^2.

Every quantity in it is fitted or measured.  The bottom term is that of eq. (4): theta2 and
lambda of the plane without nails (the fakir fit holds them there), and theta1(Delta) of the
fakir plane, not theta1_inf, since the amplitude of the bottom term is tan theta2 less the
pile's angle on this plane.  The forest term alpha D h_s / Delta^2 is tan theta1(Delta) -
tan theta1_inf by eq. (3): it is the measured Delta tan theta1 of this plane, and alpha, which
the collapse slope alpha h_s / d_g leaves undetermined, never enters.  So

    1 + h_c / lambda = (tan theta2 - tan theta1(Delta)) / Delta tan theta1 = R,
    h_c = lambda (R - 1).

R is the bottom term over the forest term at h = 0.  R <= 1 means there is no crossover: with
Delta tan theta1 > 0 the forest term is at least the bottom term already at h = 0 and wins at
every thickness (theta1(Delta) >= theta2 is the extreme case), and with Delta tan theta1 <= 0 the
forest does not stabilise at all.  R -> 1+ gives h_c -> 0+, and Delta tan theta1 -> 0+ gives
h_c -> infinity.  ``crossover_thickness`` is this rule, the one function that the table, Fig. 7,
the manuscript and the forest calculator use.

Eq. (6), the paper's scaling, h_c / d_g ~ (tan theta2 - tan theta1) / alpha * Delta^2 / (D d_g),
follows from eq. (5) by taking lambda = h_s = d_g and dropping the "1 +" (h_c >> lambda); it is
reported beside the exact value, without an interval, as an order of magnitude.

Interval of h_c.  The fitted tangents and lambda are close to normal, but h_c is a ratio whose
denominator, Delta tan theta1, is often known to 20-100 %: the delta method would give a
symmetric interval that can reach below zero, and misses that h_c is unbounded when Delta
tan theta1 is compatible with 0.  The interval is instead that of a monotone transform, built by
test inversion (Fieller's construction): at a trial thickness h the difference of the two terms,
F(h) = (tan theta2 - tan theta1(Delta)) lambda / (lambda + h) - Delta tan theta1, is linear in
the fitted tangents, and the 95 % interval holds every h where |F(h)| <= 1.96 sd(F(h)).  sd(F)
comes from the same error model as the collapse points (``weighted_line.FakirErrors``: the fakir
fit's own error, the bottom reference's covariance of theta1_inf, theta2 and log lambda, and the
fakir theta1's sensitivity to the held theta2 and lambda), now with the derivative in log lambda
as well.  The interval reaches 0 when the forest term is compatible with the bottom term at
h = 0, and infinity when Delta tan theta1 is compatible with 0; it is exact for normal tangents,
and equals the delta method's when the errors are small.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pandas as pd

from ...contracts import CRITICAL_HEIGHT
from ..stats import Z95
from .weighted_line import FakirErrors, fakir_errors, fakir_rows_with_reference

# What the two terms of eq. (5) do over all thicknesses.
CROSSOVER = "crossover"
FOREST_EVERYWHERE = "forest_everywhere"  # the forest term is at least the bottom term at h = 0
NO_FOREST_EFFECT = "no_forest_effect"  # Delta tan theta1 <= 0: the forest does not stabilise
UNDETERMINED = "undetermined"  # an input is not a finite number

# Grid over s = lambda / (lambda + h) in (0, 1] on which the interval's ends are bracketed.
_GRID = 400


@dataclass(frozen=True)
class Crossover:
    """The crossover of eq. (5): R = (tan theta2 - tan theta1(Delta)) / Delta tan theta1 (the
    bottom term over the forest term at h = 0), whether there is one, h_c in mm (NaN when not)
    and the regime that says why not."""

    ratio: float
    crossover: bool
    h_c_mm: float
    regime: str


def crossover_thickness(
    tan_theta1: float, tan_theta2: float, delta_tan_theta1: float, lambda_mm: float
) -> Crossover:
    """Eq. (5) solved exactly (module doc): h_c = lambda (R - 1) where R > 1, none otherwise.

    tan_theta1 is tan theta1(Delta) of the plane with the forest, tan_theta2 and lambda_mm those
    of the bottom, delta_tan_theta1 the forest term tan theta1(Delta) - tan theta1_inf.
    """
    values = (tan_theta1, tan_theta2, delta_tan_theta1, lambda_mm)
    if not all(math.isfinite(float(v)) for v in values) or lambda_mm < 0:
        return Crossover(math.nan, False, math.nan, UNDETERMINED)
    span, delta = tan_theta2 - tan_theta1, delta_tan_theta1
    if delta <= 0.0:
        ratio = math.copysign(math.inf, span) if delta == 0.0 else span / delta
        return Crossover(ratio, False, math.nan, NO_FOREST_EFFECT)
    ratio = span / delta
    if ratio <= 1.0:
        return Crossover(ratio, False, math.nan, FOREST_EVERYWHERE)
    # lambda (R - 1) = lambda (span - delta) / delta: no cancellation of R - 1 near R = 1.
    return Crossover(ratio, True, lambda_mm * (span - delta) / delta, CROSSOVER)


def _tan(theta_deg: float) -> float:
    return math.tan(math.radians(float(theta_deg)))


def crossover_interval_mm(
    errors: FakirErrors, lambda_mm: float, z: float = Z95
) -> tuple[float, float]:
    """95 % interval of h_c by test inversion (module doc): (lo, hi) in mm, lo = 0 when the
    forest term may win already at h = 0, hi = inf when Delta tan theta1 may be 0; (NaN, NaN)
    when the estimate has no crossover or an error is unknown."""
    t1, t2 = _tan(errors.theta1_deg), _tan(errors.theta2_deg)
    delta = t1 - _tan(errors.theta1_inf_deg)
    best = crossover_thickness(t1, t2, delta, lambda_mm)
    if not best.crossover:
        return math.nan, math.nan
    span = t2 - t1

    def excess(s: float) -> float:
        """F(h)^2 - z^2 var F(h) at s = lambda / (lambda + h): <= 0 inside the interval."""
        f = span * s - delta
        # dF/d(tan theta1(Delta), tan theta1_inf, tan theta2, log lambda) at this h
        sd = errors.tan_sd(-s - 1.0, 1.0, s, span * s * (1.0 - s))
        return f * f - (z * sd) ** 2

    s_best = delta / span  # 1 / R, in (0, 1)
    if not excess(s_best) < 0:
        return math.nan, math.nan

    def end(to: float) -> float:
        """The s where the interval ends between s_best and ``to`` (0 or 1), or ``to``."""
        grid = np.linspace(s_best, to, _GRID)
        f = span * grid - delta
        sd = errors.tan_sd_many(-grid - 1.0, 1.0, grid, span * grid * (1.0 - grid))
        inside = f * f - (z * sd) ** 2 < 0
        if inside.all():
            return to
        k = int(np.argmin(inside))  # the first point outside, walking away from the estimate
        from scipy import optimize

        a, b = sorted((grid[k - 1], grid[k]))
        return float(optimize.brentq(excess, a, b, xtol=1e-14, rtol=1e-12))

    s_hi, s_lo = end(1.0), end(0.0)
    h_lo = 0.0 if s_hi >= 1.0 else lambda_mm * (1.0 - s_hi) / s_hi
    h_hi = math.inf if s_lo <= 0.0 else lambda_mm * (1.0 - s_lo) / s_lo
    return h_lo, h_hi


def critical_thickness_eq6_mm(
    theta1_deg: float, theta2_deg: float, alpha: float, x: float, grain_diameter_mm: float
) -> float:
    """Eq. (6), the paper's scaling: h_c = d_g (tan theta2 - tan theta1) / (alpha x), x = D d_g n.
    0 where theta1 >= theta2, where the scaling has no meaning (the bottom term is not
    positive)."""
    span = math.tan(math.radians(theta2_deg)) - math.tan(math.radians(theta1_deg))
    return max(grain_diameter_mm * span / (alpha * x), 0.0)


def critical_height(fits: pd.DataFrame, alpha: float = 5.0) -> pd.DataFrame:
    """The critical thickness per fakir fit (``contracts.CRITICAL_HEIGHT``): the exact crossover
    of eq. (5) with its 95 % interval (module doc), and eq. (6) as the paper's scaling at this
    alpha.  Where there is no crossover, ``crossover`` is False and h_c and its interval are
    empty."""
    rows = []
    for r, ref in fakir_rows_with_reference(fits):
        t1, t0, t2 = _tan(r["theta1_deg"]), _tan(ref["theta1_deg"]), _tan(ref["theta2_deg"])
        d, dn, sp = (
            float(r["grain_diameter_mm"]),
            float(r["nail_diameter_mm"]),
            float(r["nail_spacing_mm"]),
        )
        lam = float(ref["lambda_mm"])
        geom = sp**2 / (dn * d)
        exact = crossover_thickness(t1, t2, t1 - t0, lam)
        errors, _ = fakir_errors(r, ref)
        lo, hi = crossover_interval_mm(errors, lam)
        x = dn * d / sp**2  # D d_g / Delta^2
        scaling = critical_thickness_eq6_mm(r["theta1_deg"], ref["theta2_deg"], alpha, x, d) / d
        rows.append(
            {
                "dataset": r["dataset"],
                "reference_dataset": ref["dataset"],
                "curve": r["curve"],
                "grain_diameter_mm": d,
                "nail_diameter_mm": dn,
                "nail_spacing_mm": sp,
                "tan_theta1": t1,
                "tan_theta2": t2,
                "spacing2_over_D_dg": geom,
                "alpha": alpha,
                "h_c_over_d": exact.h_c_mm / d,
                "h_c_over_d_lo": lo / d,
                "h_c_over_d_hi": hi / d,
                "h_c_mm": exact.h_c_mm,
                "delta_tan_theta1": t1 - t0,
                "lambda_mm": lam,
                "bottom_to_forest_ratio": exact.ratio,
                "crossover": exact.crossover,
                "h_c_lo_mm": lo,
                "h_c_hi_mm": hi,
                "h_c_scaling_over_d": scaling,
            }
        )
    out = pd.DataFrame(rows, columns=list(CRITICAL_HEIGHT.columns))
    if out.empty:
        return out
    return out.sort_values(["nail_spacing_mm", "grain_diameter_mm", "curve"], kind="mergesort")
