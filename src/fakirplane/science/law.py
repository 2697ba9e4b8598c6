"""The stability law of a granular layer on a rough incline, eq. (1) of Benito et al. (2012).

    tan(theta(h)) = tan(theta1) + (tan(theta2) - tan(theta1)) * f(h / lambda)

with ``f(x) = 1 / (1 + x)`` (the paper's "hyperbolic" law) or ``f(x) = exp(-x)`` (the
"exponential" law of Daerr & Douady, Pouliquen and others).

Numerics.  Differences of tangents are written with the exact identity
``tan a - tan b = sin(a - b) / (cos a cos b)``, so no difference of two nearly equal tangents is
ever formed: the inverse stays accurate as theta approaches theta1 (h -> infinity) or theta2
(h -> 0), near 90 degrees, and when theta1 > theta2 (a forest dense enough to lift theta1 above
theta2).  ``f`` is computed as ``lambda / (lambda + h)`` so that h / lambda up to 1e12,
h -> infinity
and lambda -> 0 never overflow.  lambda = infinity is the limit of a bottom that weighs at every
thickness: f = 1 at any finite h, so theta(h) = theta2 (its inverse is +inf between theta1 and
theta2, and undetermined, NaN, at theta2 itself).  Values outside the domain give NaN silently.
"""

from __future__ import annotations

import math

import numpy as np

LAWS = ("hyperbolic", "exponential")


def _check_law(law: str) -> None:
    if law not in LAWS:
        raise ValueError(f"unknown law {law!r}; expected one of {', '.join(LAWS)}")


def _valid_angle(theta_deg: np.ndarray) -> np.ndarray:
    return (theta_deg >= 0.0) & (theta_deg < 90.0)


def _scalar_or_array(value: np.ndarray, *inputs) -> np.ndarray | float:
    if all(np.ndim(x) == 0 for x in inputs):
        return float(value)
    return value


# Scalars (the bench's avalanche loop calls the law one thickness at a time): the same formulas
# with the math module, which gives the same bits as numpy's ufuncs on this arithmetic
# (tests/test_law.py checks both paths against each other, edge cases included); about 20 times
# faster than a numpy call on 0-d arrays.  Anything the math module refuses (an infinite angle)
# falls back to the array path.
_SCALAR_TYPES = (int, float, np.integer, np.floating)


def _all_scalars(*values) -> bool:
    return all(isinstance(v, _SCALAR_TYPES) and not isinstance(v, bool) for v in values)


def _divide(a: float, b: float) -> float:
    """a / b with IEEE semantics (numpy's): +-inf or NaN for b = 0 instead of an error."""
    if b != 0.0:
        return a / b
    if a == 0.0 or math.isnan(a):
        return math.nan
    return math.copysign(math.inf, a) * math.copysign(1.0, b)


def _bottom_fraction_scalar(h: float, lam: float, law: str) -> float:
    if law == "hyperbolic":
        f = _divide(lam, lam + h)
    else:
        try:
            f = math.exp(-_divide(h, lam))
        except OverflowError:
            f = math.inf
    # the overrides of bottom_fraction, in its order
    if h == 0.0:
        f = 1.0
    if math.isinf(h) and h > 0 and lam >= 0:
        f = 0.0
    if math.isinf(lam) and lam > 0 and math.isfinite(h):
        f = 1.0
    if math.isinf(lam) and lam > 0 and math.isinf(h) and h > 0:
        f = math.nan
    if h < 0 or lam < 0 or math.isnan(h) or math.isnan(lam):
        f = math.nan
    return f


def _valid_angle_scalar(theta_deg: float) -> bool:
    return 0.0 <= theta_deg < 90.0


def _theta_from_h_scalar(h, theta1_deg, theta2_deg, lambda_mm, law) -> float:
    h, a1, a2, lam = float(h), float(theta1_deg), float(theta2_deg), float(lambda_mm)
    t1, t2 = math.radians(a1), math.radians(a2)
    f = _bottom_fraction_scalar(h, lam, law)
    tan1 = math.tan(t1)
    excess = _divide(math.sin(t2 - t1), math.cos(t1) * math.cos(t2)) * f
    shift = math.atan2(excess, 1.0 + tan1 * (tan1 + excess))
    out = math.degrees(t1 + shift)
    if not math.isnan(out):
        out = min(max(out, min(a1, a2)), max(a1, a2))
    ok = _valid_angle_scalar(math.degrees(t1)) and _valid_angle_scalar(math.degrees(t2))
    return out if ok else math.nan


def _h_from_theta_scalar(theta_deg, theta1_deg, theta2_deg, lambda_mm, law) -> float:
    th, a1, a2, lam = float(theta_deg), float(theta1_deg), float(theta2_deg), float(lambda_mm)
    num = math.sin(math.radians(a2 - th)) * math.cos(math.radians(a1))
    den = math.sin(math.radians(th - a1)) * math.cos(math.radians(a2))
    x = _divide(num, den)
    if th == a1:
        x = math.inf
    lo, hi = min(a1, a2), max(a1, a2)
    inside = lo <= th <= hi and a1 != a2
    ok = inside and _valid_angle_scalar(th) and _valid_angle_scalar(a1)
    ok = ok and _valid_angle_scalar(a2)
    x = x if ok and x >= 0 else math.nan
    if law == "exponential":
        x = math.log1p(x)
    h = lam * x
    if lam == 0 and math.isinf(x) and x > 0:
        h = math.inf
    return h if lam >= 0 else math.nan


def bottom_fraction(h_mm, lambda_mm, law: str = "hyperbolic"):
    """Weight f(h/lambda) of the bottom term: 1 at h = 0, 0 as h -> infinity."""
    _check_law(law)
    h = np.asarray(h_mm, dtype=float)
    lam = np.asarray(lambda_mm, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        if law == "hyperbolic":
            f = lam / (lam + h)
        else:
            f = np.exp(-(h / lam))
        if np.all((h > 0.0) & (h < np.inf) & (lam >= 0.0) & (lam < np.inf)):
            return np.asarray(f)  # no limit to take (the fits' every call)
        # h = 0 is theta2 whatever lambda (0/0 when lambda = 0 too); h = inf is theta1.
        f = np.where(h == 0.0, 1.0, f)
        f = np.where((h == np.inf) & (lam >= 0), 0.0, f)
        # lambda = inf: the bottom weighs at every finite h (inf/inf would be NaN); h = inf
        # and lambda = inf together are undetermined.
        f = np.where((lam == np.inf) & np.isfinite(h), 1.0, f)
        f = np.where((lam == np.inf) & (h == np.inf), np.nan, f)
        f = np.where((h < 0) | (lam < 0) | np.isnan(h) | np.isnan(lam), np.nan, f)
    return f


def tan_theta_from_h(h_mm, theta1_deg, theta2_deg, lambda_mm, law: str = "hyperbolic"):
    """tan(theta) of the stability curve at thickness h (mm)."""
    t1 = np.radians(np.asarray(theta1_deg, dtype=float))
    t2 = np.radians(np.asarray(theta2_deg, dtype=float))
    f = bottom_fraction(h_mm, lambda_mm, law)
    with np.errstate(invalid="ignore"):
        span = np.sin(t2 - t1) / (np.cos(t1) * np.cos(t2))
        out = np.tan(t1) + span * f
        ok = _valid_angle(np.degrees(t1)) & _valid_angle(np.degrees(t2))
        out = np.where(ok, out, np.nan)
    return _scalar_or_array(out, h_mm, theta1_deg, theta2_deg, lambda_mm)


def theta_from_h(h_mm, theta1_deg, theta2_deg, lambda_mm, law: str = "hyperbolic"):
    """Angle (degrees) of the stability curve at thickness h (mm), vectorised.

    Written as theta1 + atan(tan(theta - theta1)) so that theta stays exact to the last bit
    as h / lambda -> infinity.
    """
    if _all_scalars(h_mm, theta1_deg, theta2_deg, lambda_mm) and law in LAWS:
        try:
            return _theta_from_h_scalar(h_mm, theta1_deg, theta2_deg, lambda_mm, law)
        except (ValueError, OverflowError):
            pass  # e.g. an infinite angle: the array path gives its NaN
    t1 = np.radians(np.asarray(theta1_deg, dtype=float))
    t2 = np.radians(np.asarray(theta2_deg, dtype=float))
    f = bottom_fraction(h_mm, lambda_mm, law)
    with np.errstate(invalid="ignore"):
        tan1 = np.tan(t1)
        excess = np.sin(t2 - t1) / (np.cos(t1) * np.cos(t2)) * f  # tan(theta) - tan(theta1)
        # tan(theta - theta1) = excess / (1 + tan1 * (tan1 + excess))
        shift = np.arctan2(excess, 1.0 + tan1 * (tan1 + excess))
        out = np.degrees(t1 + shift)
        # Rounding must never step outside [theta1, theta2]: the inverse would give NaN there.
        a1, a2 = np.asarray(theta1_deg, dtype=float), np.asarray(theta2_deg, dtype=float)
        out = np.clip(out, np.minimum(a1, a2), np.maximum(a1, a2))
        ok = _valid_angle(np.degrees(t1)) & _valid_angle(np.degrees(t2))
        out = np.where(ok, out, np.nan)
    return _scalar_or_array(out, h_mm, theta1_deg, theta2_deg, lambda_mm)


def theta1_on_plane_deg(theta1_inf_deg, delta_tan_theta1):
    """Eq. (3): theta1 (degrees) of a plane whose tan theta1 exceeds the bottom's, tan
    theta1_inf, by ``delta_tan_theta1`` (on the collapse line: slope x D d_g / Delta^2, with
    ``domain.forest_abscissa``).  Scalars through the math module, arrays through numpy."""
    if _all_scalars(theta1_inf_deg, delta_tan_theta1):
        return math.degrees(math.atan(math.tan(math.radians(theta1_inf_deg)) + delta_tan_theta1))
    tan_inf = np.tan(np.radians(np.asarray(theta1_inf_deg, dtype=float)))
    return np.degrees(np.arctan(tan_inf + delta_tan_theta1))


def reduced_thickness(theta_deg, theta1_deg, theta2_deg):
    """x = h/lambda of the hyperbolic law at angle theta, exactly:

        x = sin(theta2 - theta) cos(theta1) / (sin(theta - theta1) cos(theta2)).

    +inf at theta = theta1, 0 at theta = theta2, NaN outside the interval between them (either
    order) and when theta1 == theta2.
    """
    th = np.asarray(theta_deg, dtype=float)
    a1 = np.asarray(theta1_deg, dtype=float)
    a2 = np.asarray(theta2_deg, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        num = np.sin(np.radians(a2 - th)) * np.cos(np.radians(a1))
        den = np.sin(np.radians(th - a1)) * np.cos(np.radians(a2))
        x = num / den
        x = np.where(th == a1, np.inf, x)
        lo, hi = np.minimum(a1, a2), np.maximum(a1, a2)
        inside = (th >= lo) & (th <= hi) & (a1 != a2)
        ok = inside & _valid_angle(th) & _valid_angle(a1) & _valid_angle(a2)
        x = np.where(ok & (x >= 0), x, np.nan)
    return x


def h_from_theta(theta_deg, theta1_deg, theta2_deg, lambda_mm, law: str = "hyperbolic"):
    """Thickness (mm) on the stability curve at angle theta (degrees), vectorised.

    Goes cleanly to +inf as theta -> theta1 and to 0 at theta2; NaN outside the interval.
    """
    _check_law(law)
    if _all_scalars(theta_deg, theta1_deg, theta2_deg, lambda_mm):
        try:
            return _h_from_theta_scalar(theta_deg, theta1_deg, theta2_deg, lambda_mm, law)
        except (ValueError, OverflowError):
            pass
    x = reduced_thickness(theta_deg, theta1_deg, theta2_deg)
    lam = np.asarray(lambda_mm, dtype=float)
    with np.errstate(invalid="ignore", over="ignore"):
        if law == "exponential":
            # exp(-x_e) = 1/(1 + x_h)  =>  x_e = log1p(x_h), accurate at both ends.
            x = np.log1p(x)
        h = lam * x
        # lambda -> 0: a step at theta2; keep +inf at theta1 rather than 0 * inf = NaN.
        h = np.where((lam == 0) & np.isposinf(x), np.inf, h)
        h = np.where(lam >= 0, h, np.nan)
    return _scalar_or_array(h, theta_deg, theta1_deg, theta2_deg, lambda_mm)


def _curve_at(h_mm, theta1_deg, theta2_deg, lambda_mm, law):
    """What the derivatives share: h, lambda, theta1 and theta2 (radians), theta (degrees),
    f, cos^2 theta and tan theta2 - tan theta1 (as sin(t2 - t1) / (cos t1 cos t2))."""
    _check_law(law)
    h = np.asarray(h_mm, dtype=float)
    lam = np.asarray(lambda_mm, dtype=float)
    t1 = np.radians(np.asarray(theta1_deg, dtype=float))
    t2 = np.radians(np.asarray(theta2_deg, dtype=float))
    theta = np.asarray(theta_from_h(h, theta1_deg, theta2_deg, lambda_mm, law), dtype=float)
    f = bottom_fraction(h, lam, law)
    with np.errstate(all="ignore"):
        c2 = np.cos(np.radians(theta)) ** 2
        span = np.sin(t2 - t1) / (np.cos(t1) * np.cos(t2))
    return h, lam, t1, t2, theta, f, c2, span


def theta_gradient(h_mm, theta1_deg, theta2_deg, lambda_mm, law: str = "hyperbolic"):
    """The angle of the stability curve (degrees) at thickness h and its derivatives:
    (theta, d theta/d theta1, d theta/d theta2, d theta/d log lambda), angles in degrees.

    theta depends on h and lambda through h / lambda only, so d theta / d log h is minus the
    derivative in log lambda.  With tan theta = T1 + (T2 - T1) f: d theta = cos^2 theta dT,
    dT/d theta1 = sec^2 theta1 (1 - f), dT/d theta2 = sec^2 theta2 f, dT/d log lambda =
    (T2 - T1) df/d log lambda, with df/d log lambda = f (1 - f) (hyperbolic) or f h/lambda
    (exponential).
    """
    h, lam, t1, t2, theta, f, c2, span = _curve_at(h_mm, theta1_deg, theta2_deg, lambda_mm, law)
    with np.errstate(all="ignore"):
        dlog = f * (1.0 - f) if law == "hyperbolic" else f * (h / lam)
        d1 = c2 * (1.0 - f) / np.cos(t1) ** 2
        d2 = c2 * f / np.cos(t2) ** 2
        dl = np.degrees(c2 * span * dlog)
    return theta, d1, d2, dl


def dtheta_dh(h_mm, theta1_deg, theta2_deg, lambda_mm, law: str, theta_deg):
    """d theta / d h (degrees per mm) of the stability curve at thickness h, where theta_deg is
    the curve's angle there (``theta_from_h``): cos^2 theta (tan theta2 - tan theta1) df/dh."""
    t1, t2 = np.radians(theta1_deg), np.radians(theta2_deg)
    span = np.sin(t2 - t1) / (np.cos(t1) * np.cos(t2))  # tan theta2 - tan theta1
    if law == "hyperbolic":
        dfdh = -lambda_mm / (lambda_mm + h_mm) ** 2
    else:
        dfdh = -np.exp(-h_mm / lambda_mm) / lambda_mm
    return np.degrees(np.cos(np.radians(theta_deg)) ** 2 * span * dfdh)


def log_slope_gradient(h_mm, theta1_deg, theta2_deg, lambda_mm, law: str = "hyperbolic"):
    """log |d theta / dh| (theta in degrees, h in mm) of the stability curve at h, and its
    derivatives in theta1 and theta2 (per degree), log lambda and log h.

    d theta/dh = cos^2 theta (T2 - T1) df/dh (radians per mm), so its log is the sum of
    log cos^2 theta, log |T2 - T1| and log |df/dh|, each differentiated on its own.
    """
    h, lam, t1, t2, theta, f, c2, span = _curve_at(h_mm, theta1_deg, theta2_deg, lambda_mm, law)
    rad = np.pi / 180.0
    with np.errstate(all="ignore"):
        tan_m = np.tan(np.radians(theta))
        if law == "hyperbolic":
            dfdh = -lam / (lam + h) ** 2
            dlog = f * (1.0 - f)
            dlogdf_dloglam = 1.0 - 2.0 * f
            dlogdf_dlogh = -2.0 * (1.0 - f)
        else:
            dfdh = -np.exp(-h / lam) / lam
            dlog = f * (h / lam)
            dlogdf_dloglam = h / lam - 1.0
            dlogdf_dlogh = -h / lam
        log_slope = np.log(np.degrees(c2 * np.abs(span * dfdh)))
        # d log cos^2 theta = -2 tan theta cos^2 theta dT (theta in radians)
        k = -2.0 * tan_m * c2
        sec1, sec2 = 1.0 / np.cos(t1) ** 2, 1.0 / np.cos(t2) ** 2
        g1 = rad * (k * sec1 * (1.0 - f) - sec1 / span)
        g2 = rad * (k * sec2 * f + sec2 / span)
        gl = k * span * dlog + dlogdf_dloglam
        gh = -k * span * dlog + dlogdf_dlogh
    return log_slope, g1, g2, gl, gh
