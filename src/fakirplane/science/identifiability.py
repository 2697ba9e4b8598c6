"""What the points of one curve can and cannot tell: the rules both fits (least squares and the
likelihood) apply, written once so that they say the same thing in the same words.

Pure: numbers in, reasons (text) out.
"""

from __future__ import annotations

import math

import numpy as np

from ..words import noun_for, plural
from . import law as law_mod

# Degrees of freedom (exact points minus free parameters) below which the residual variance is
# unknown: with one, its estimate is a single squared residual (t quantile 12.7).
MIN_DOF = 2
# A theta2 is an extrapolation when even the thinnest point has a bottom weight f below this:
# tan(theta2) - tan(theta1) is then the measured excess magnified by more than 1/F_MIN.
F_MIN_THETA2 = 0.1
# Relative error of lambda above which it is reported as not identified.
LAMBDA_REL_ERROR_MAX = 1.0


def drained(h_mm) -> np.ndarray:
    """Which stop points are drained layers (h = 0, the layer ran off the plane): a bound on
    the curve (theta2 reached), not a point of it.  Counted as ``n_drained`` wherever a fit or
    its summary reports them, fitted or not."""
    return ~(np.asarray(h_mm, dtype=float) > 0)


def too_few_points(n_points: int, n_drained: int, n_free: int, curve: str) -> str | None:
    """Why a curve cannot be fitted at all (None when it can): fewer exact points (h > 0) than
    its free parameters plus one.  The drained points (h = 0) are counted, not fitted."""
    if n_points >= n_free + 1:
        return None
    if n_points == 0:
        what = (
            "no points"
            if n_drained == 0
            else f"only {plural(n_drained, 'drained point', in_words=False)} (h = 0)"
        )
        return f"the {curve} curve has {what} to fit: no layer thickness with an angle"
    return (
        f"{plural(n_points, f'{curve} point', in_words=False)} cannot fit "
        f"{plural(n_free, 'parameter', in_words=False)} with any uncertainty: at "
        f"least {n_free + 1} are needed, {n_free + MIN_DOF} for an identified fit"
    )


def reference_unfitted(reference: str, curve: str) -> str:
    """Why a fakir curve is not fitted: its bottom reference's curve could not be."""
    return f"its bottom reference ({reference}) cannot fit the {curve} curve"


def too_few_dof(dof: float, n_points: int, n_free: float) -> str | None:
    """Why the residual scatter of a curve is unknown (None when it is known)."""
    if dof >= MIN_DOF:
        return None
    return (
        f"only {dof:.3g} {noun_for(dof, 'degree')} of freedom ({n_points} points, "
        f"{n_free:.3g} parameters): the "
        f"residual scatter, and so every interval, is unknown (at least {MIN_DOF} needed)"
    )


def theta2_extrapolated(
    h_min_mm: float, angle_max_deg: float, theta2_deg: float, lambda_mm: float, law: str
) -> str | None:
    """Why theta2 is an extrapolation (None when it is measured): even the thinnest point has a
    bottom weight below F_MIN_THETA2 and theta2 lies above every measured angle."""
    f = float(np.nanmax(law_mod.bottom_fraction(h_min_mm, lambda_mm, law)))
    if f < F_MIN_THETA2 and theta2_deg > angle_max_deg:
        return (
            f"theta2 = {theta2_deg:.1f} deg is far beyond the largest measured angle "
            f"({angle_max_deg:.1f} deg): the thinnest point has h/lambda = "
            f"{h_min_mm / lambda_mm:.3g}, so theta2 is an extrapolation"
        )
    return None


def lambda_imprecise(log_lambda_sd: float) -> str | None:
    """Why lambda is not identified from its sd on the log scale (its relative error)."""
    if not math.isfinite(log_lambda_sd):
        return "lambda has no finite confidence interval"
    if log_lambda_sd > LAMBDA_REL_ERROR_MAX:
        return f"lambda relative error {log_lambda_sd:.2f} exceeds {LAMBDA_REL_ERROR_MAX}"
    return None


# How close to a bound a value counts as on it (both fits): the solvers start 1e-9 inside and
# clip their steps to the bounds, so a free optimum lies far further inside than this.
_ON_BOUND_DEG = 1e-6


def parameter_bound_reasons(name: str, value: float, lo: float, hi: float, unit: str, scale):
    """The bound or bounds a parameter sits on, in words ("lambda at its upper bound 1e+06 mm");
    ``scale`` turns the internal value into the reported one (exp for log lambda)."""
    reasons = []
    for side, bound in (("lower", lo), ("upper", hi)):
        if math.isfinite(bound) and abs(value - bound) <= _ON_BOUND_DEG:
            reasons.append(f"{name} at its {side} bound {scale(bound):.6g}{unit}")
    return reasons


def sigma_floor_reason(curve: str, floor_deg: float) -> str:
    """Why a sigma at its floor matters, in words."""
    return (
        f"sigma of the {curve} curve at its floor {floor_deg:.3g} deg (the angle reading's "
        "resolution / sqrt(12)): the scatter is below what the readings resolve"
    )
