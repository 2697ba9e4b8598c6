"""What a least-squares curve fit (``science.curves.fits``) can and cannot pin down: the thin-layer
limit test (layers that never reach the thick-layer regime) and the reasons a parameter is
reported not identified, its interval then unknown."""

from __future__ import annotations

import math

import numpy as np

from .. import identifiability as ident
from ..stats import CI_LEVEL, Z95, f_quantile
from .least_squares import (
    ANGLE_MAX_DEG,
    INTERNAL,
    CurveData,
    FitParameter,
    FitParameters,
    least_squares,
)


def thin_layer_limit_chisqr(angle_deg, h_mm) -> float:
    """Sum of squares (deg^2) of the law's thin-layer limit, tan theta = a - b h, fitted to the
    points: the straight line every law of eq. (1) tends to when all h << lambda."""
    angle = np.asarray(angle_deg, dtype=float)
    h = np.asarray(h_mm, dtype=float)
    design = np.column_stack([np.ones_like(h), -h])
    (a0, b0), *_ = np.linalg.lstsq(design, np.tan(np.radians(angle)), rcond=None)
    line = FitParameters.of(FitParameter("a", float(a0)), FitParameter("b", float(b0)))

    def resid(p):
        v = p.values_by_name()
        return angle - np.degrees(np.arctan(v["a"] - v["b"] * h))

    return least_squares(resid, line).sum_of_squares


def _reaches_thick_layers(data: CurveData, res, dof: int) -> tuple[bool, str]:
    """False when the exact points show the decay of the bottom term but not its saturation
    (module doc): the thin-layer line fits them significantly better than a constant angle, and
    the law no better than the line (F-tests against F(1, dof) at 95 %).  Points that show
    neither, a plateau at theta1, do measure theta1 (theta2 is then the extrapolation)."""
    angle, h = data.angle, data.h
    chi2_law = res.sum_of_squares
    chi2_line = thin_layer_limit_chisqr(angle, h)
    chi2_flat = float(np.sum((angle - angle.mean()) ** 2))
    # Against the whole residual variance (run-level part included), floored at the reading's.
    variance = max(res.sum_of_squares / dof, data.sigma_deg**2, 1e-300)
    crit = f_quantile(CI_LEVEL, 1, dof)
    curvature = (chi2_line - chi2_law) / variance
    slope = (chi2_flat - chi2_line) / variance
    text = (
        "the layers do not reach the thick-layer regime: the law fits no better than its "
        f"thin-layer limit, a straight line tan theta = tan theta2 - b h (F = {curvature:.3g} "
        f"< {crit:.3g}, 95 %; thickest layer {h.max():.3g} mm), so theta1 and lambda are not "
        "separated (only theta2 and the initial slope b are measured)"
    )
    return not (slope >= crit and curvature < crit), text


def check_identifiability(ci, values, data: CurveData, res, free, dof, vary_theta2, vary_lambda):
    """The reasons a fit is not identified; the interval of each parameter they concern is
    made unknown (NaN), so that no table, figure or macro shows it as a measurement."""
    reasons = []
    unknown: set[str] = set()
    every = {name for name in ("theta1", "theta2", "lambda") if INTERNAL[name] in free}
    ci = dict(ci)
    angle, h = data.angle, data.h
    if not res.converged:
        reasons.append(f"least squares did not converge: {res.message}")
        unknown |= every
    too_few = ident.too_few_dof(dof, h.size, len(free))
    if too_few:
        reasons.append(too_few)
        unknown |= every
    # A bound beyond [0, 90) deg is not a measurement: it becomes unknown (NaN), and says so.
    lo, hi = ci["theta1"]
    if (np.isfinite(lo) and lo < 0.0) or (np.isfinite(hi) and hi >= ANGLE_MAX_DEG):
        reasons.append(f"theta1 interval [{lo:.3g}, {hi:.3g}] deg is absurd (outside 0-90 deg)")
        ci["theta1"] = (math.nan, math.nan)
    elif not np.all(np.isfinite(ci["theta1"])):
        reasons.append("theta1 has no finite confidence interval")
    if vary_theta2:
        lo, hi = ci["theta2"]
        if np.isfinite(lo) and lo < 0.0:
            lo = math.nan
        if np.isfinite(hi) and hi >= ANGLE_MAX_DEG:
            reasons.append(
                f"theta2 upper bound {hi:.3g} deg reaches 90 deg: at most a lower bound is known"
            )
            hi = math.nan
        elif not (np.isfinite(lo) and np.isfinite(hi)):
            reasons.append("theta2 has no finite confidence interval")
        ci["theta2"] = (lo, hi)
        # The thinnest point's bottom weight says how far theta2 is extrapolated.
        extrapolated = ident.theta2_extrapolated(
            float(h.min()), float(angle.max()), values["theta2_deg"], values["lambda_mm"], data.law
        )
        if extrapolated:
            reasons.append(extrapolated)
            unknown.add("theta2")
    if vary_lambda:
        lo, hi = ci["lambda"]
        if not (np.isfinite(lo) and np.isfinite(hi) and lo > 0):
            reasons.append("lambda has no finite confidence interval")
        else:
            # sd of log(lambda) is the relative error of lambda, whatever the CI's asymmetry.
            imprecise = ident.lambda_imprecise((math.log(hi) - math.log(lo)) / (2 * Z95))
            if imprecise:
                reasons.append(imprecise)
                unknown.add("lambda")
    if vary_theta2 and vary_lambda and dof >= 1:
        thick, text = _reaches_thick_layers(data, res, dof)
        if not thick:
            reasons.append(text)
            unknown |= {"theta1", "lambda"}
    for name in unknown:
        ci[name] = (math.nan, math.nan)
    return ci, reasons
