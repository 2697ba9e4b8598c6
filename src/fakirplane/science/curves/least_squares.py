"""The least-squares problem of one stability curve: residuals in angle, bounded parameters.

Residuals are in angle (degrees): the scatter of the procedure is in the angle at which an
avalanche triggers or stops, not in the weighed thickness.  lambda is fitted through
``log_lambda_mm`` so it is positive by construction and its interval is naturally asymmetric.
"""

from __future__ import annotations

import copy
import dataclasses
import math
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from .. import law as law_mod

PARAMS = ("theta1", "theta2", "lambda")
# Angles are kept inside [0, 90) by bounds; the law is undefined at 90 degrees.
ANGLE_MAX_DEG = 89.9
# The name of each parameter inside the fit (lambda is fitted on a log scale).
INTERNAL = {"theta1": "theta1_deg", "theta2": "theta2_deg", "lambda": "log_lambda_mm"}
# Residual of a point where the law is undefined: very bad, but finite for the optimiser.
INVALID_RESIDUAL_DEG = 1e3
# The solver stops when a step lowers the sum of squares by less than this share (scipy's
# default): on the bundled curves the optimum is then within 4e-5 of a standard error (2e-5 deg)
# of the converged one (tests/test_lmfit_reference.py), far inside any interval.
FTOL = 1e-8


@dataclass
class FitParameter:
    """One parameter of a fit, on the fit's own scale (lambda as log_lambda_mm): its value, its
    bounds, whether it is fitted or held, and its standard error once fitted (None: unknown)."""

    name: str
    value: float
    lower: float = -math.inf
    upper: float = math.inf
    fitted: bool = True
    se: float | None = None


class FitParameters(dict[str, FitParameter]):
    """The parameters of one fit by name, in the order of the Jacobian's columns."""

    @classmethod
    def of(cls, *parameters: FitParameter) -> FitParameters:
        return cls((p.name, p) for p in parameters)

    def copy(self) -> FitParameters:
        """An independent copy (the fits and the profile change values and ``fitted`` in place)."""
        return copy.deepcopy(self)

    def values_by_name(self) -> dict[str, float]:
        return {name: p.value for name, p in self.items()}

    def free(self) -> list[str]:
        """The names of the fitted parameters, in order."""
        return [name for name, p in self.items() if p.fitted]


@dataclass
class Optimum:
    """The optimum of one least-squares fit: the parameters there, the residuals (deg), whether
    the solver converged, and the free parameters' covariance (None: unknown) and Jacobian."""

    params: FitParameters
    residual_deg: np.ndarray
    converged: bool
    message: str
    n_evaluations: int
    free: list[str] = field(default_factory=list)
    covariance: np.ndarray | None = None
    jacobian: np.ndarray | None = None  # d residual / d free parameter at the optimum

    @property
    def n_points(self) -> int:
        return int(self.residual_deg.size)

    @property
    def n_free(self) -> int:
        return len(self.free)

    @property
    def sum_of_squares(self) -> float:
        return float(np.sum(self.residual_deg**2))


def information_criteria(optimum: Optimum) -> tuple[float, float]:
    """(AIC, BIC) of the optimum, its residuals Gaussian with a common variance profiled out:
    -2 log L = n log(chi2 / n), plus 2 k or k log n for the k free parameters."""
    n = optimum.n_points
    neg2_log_likelihood = n * math.log(max(optimum.sum_of_squares, 1e-250) / n)
    aic = neg2_log_likelihood + 2 * optimum.n_free
    bic = neg2_log_likelihood + math.log(n) * optimum.n_free
    return aic, bic


@dataclass(frozen=True, eq=False)
class CurveData:
    """The points of one curve fit: thickness (mm), angle (deg), the law, and sigma_deg, the
    angle scatter (deg) that scales the covariance and the profile when the caller knows it
    (floored, ``science.curves.fits``); None: estimated from the residuals, chi2 / dof."""

    h: np.ndarray
    angle: np.ndarray
    law: str
    sigma_deg: float | None = None

    def subset(self, index) -> CurveData:
        return CurveData(self.h[index], self.angle[index], self.law, self.sigma_deg)


def as_arrays(angle_deg, h_mm, run, *others):
    """Flat float arrays of angle and h (and the run labels and any other per-point arrays),
    without the points whose angle or h is not finite or whose h is negative."""
    angle = np.asarray(angle_deg, dtype=float).ravel()
    h = np.asarray(h_mm, dtype=float).ravel()
    if angle.shape != h.shape:
        raise ValueError(f"angle_deg ({angle.size}) and h_mm ({h.size}) differ in length")
    runs = None if run is None else np.asarray(run).ravel()
    if runs is not None and runs.shape != angle.shape:
        raise ValueError(f"run ({runs.size}) and angle_deg ({angle.size}) differ in length")
    more = [np.asarray(x).ravel() for x in others]
    if any(x.shape != angle.shape for x in more):
        raise ValueError("every per-point array must have the length of angle_deg")
    ok = np.isfinite(angle) & np.isfinite(h) & (h >= 0)
    if not ok.all():
        angle, h = angle[ok], h[ok]
        runs = None if runs is None else runs[ok]
        more = [x[ok] for x in more]
    return (angle, h, runs, *more)


def residual(params: FitParameters, data: CurveData):
    """Angle residuals (deg) of the points of ``data``."""
    p = params.values_by_name()
    with np.errstate(over="ignore"):  # a step far out in log lambda: an invalid region
        lam = float(np.exp(p["log_lambda_mm"]))
    model = law_mod.theta_from_h(data.h, p["theta1_deg"], p["theta2_deg"], lam, data.law)
    r = np.asarray(data.angle - model, dtype=float)
    # A NaN would stop the optimiser; an invalid region is just very bad.
    return np.where(np.isfinite(r), r, INVALID_RESIDUAL_DEG)


def residual_jacobian(params: FitParameters, data: CurveData) -> np.ndarray:
    """d residual / d free parameter (columns in ``params.free()`` order), from the law's exact
    gradient; zero where the residual is the constant of an invalid region."""
    p = params.values_by_name()
    theta, *grads = law_mod.theta_gradient(
        data.h, p["theta1_deg"], p["theta2_deg"], math.exp(p["log_lambda_mm"]), data.law
    )
    column = dict(zip(INTERNAL.values(), grads, strict=True))
    jac = -np.column_stack([np.broadcast_to(column[k], data.h.shape) for k in params.free()])
    valid = np.isfinite(data.angle - theta)[:, None] & np.isfinite(jac)
    return np.where(valid, jac, 0.0)


def law_parameters(theta1, theta2, lam, fit_theta2=True, fit_lambda=True) -> FitParameters:
    """The law's parameters at a start (angles in deg, lambda in mm), within their bounds;
    theta2 and lambda held where not fitted."""
    angle_start = np.clip([theta1, theta2], 0.01, ANGLE_MAX_DEG - 0.01)
    return FitParameters.of(
        FitParameter("theta1_deg", float(angle_start[0]), 0.0, ANGLE_MAX_DEG),
        FitParameter("theta2_deg", float(angle_start[1]), 0.0, ANGLE_MAX_DEG, bool(fit_theta2)),
        # Wide bounds only keep emcee's prior proper; they never bind on real data.
        FitParameter(
            "log_lambda_mm", math.log(lam), math.log(1e-6), math.log(1e6), bool(fit_lambda)
        ),
    )


def least_squares(
    fun: Callable[[FitParameters], np.ndarray],
    params: FitParameters,
    xtol: float = 1e-10,
    sigma: float | None = None,
    jac: Callable[[FitParameters], np.ndarray] | None = None,
    ftol: float = FTOL,
) -> Optimum:
    """Minimise the sum of squares of ``fun(params)`` over the free parameters, within bounds.

    With ``jac`` (d fun / d free parameter, ``residual_jacobian``'s layout) MINPACK's
    Levenberg-Marquardt solves it first, and its optimum stands when it converged inside the
    bounds; otherwise (and without ``jac``, by finite differences) the bounded trust-region
    reflective method does.  The free parameters' covariance is (J^T J)^-1 times the residual
    variance, chi2 / (n - p) or sigma^2 when the caller knows it, from the Jacobian at the
    optimum (kept as ``jacobian``); singular, or no degree of freedom left: no covariance (and no
    standard errors).
    """
    from scipy import optimize

    params = params.copy()
    free = params.free()
    lo = np.array([params[k].lower for k in free])
    hi = np.array([params[k].upper for k in free])
    x0 = np.clip([params[k].value for k in free], lo, hi)

    def at(x):
        for name, value in zip(free, x, strict=True):
            params[name].value = float(value)
        return params

    def evaluate(x):
        return fun(at(x))

    derivative = "2-point" if jac is None else (lambda x: jac(at(x)))
    if not free:
        r = fun(params)
        return Optimum(params, r, True, "nothing to fit", 1)
    with warnings.catch_warnings(), np.errstate(all="ignore"):
        warnings.simplefilter("ignore")
        out = None
        if jac is not None:
            # Unbounded and in compiled code: several times cheaper per fit than trf on
            # these 1-3 parameter problems; the bounds only bind on degenerate curves.
            out = optimize.least_squares(
                evaluate, x0, jac=derivative, method="lm", x_scale="jac", xtol=xtol, ftol=ftol
            )
            if not (out.success and np.all((out.x >= lo) & (out.x <= hi))):
                out = None
        if out is None:
            out = optimize.least_squares(
                evaluate,
                x0,
                jac=derivative,
                bounds=(lo, hi),
                method="trf",
                x_scale="jac",
                xtol=xtol,
                ftol=ftol,
            )
    r = evaluate(out.x)
    result = Optimum(params, r, bool(out.success), str(out.message), int(out.nfev), list(free))
    result.jacobian = np.asarray(out.jac, dtype=float)
    _set_covariance(result, sigma)  # its own result: no copy needed
    return result


def with_covariance(result: Optimum, sigma: float | None = None) -> Optimum:
    """A copy of ``result`` with the covariance of its free parameters at ``sigma``
    (``least_squares``'s rule): the optimum is the same whatever sigma, so a known sigma needs no
    refit."""
    out = dataclasses.replace(result, params=result.params.copy(), covariance=None)
    _set_covariance(out, sigma)
    return out


def _set_covariance(result: Optimum, sigma: float | None) -> None:
    """The covariance of the free parameters, (J^T J)^-1 times the residual variance
    (chi2 / (n - p), or sigma^2 when given), from the Jacobian at the optimum, with their
    standard errors; none when J^T J is singular or no degree of freedom is left."""
    free = result.free
    for name in free:
        result.params[name].se = None
    result.covariance = None
    dof = result.n_points - len(free)
    jac = result.jacobian
    if jac is None or dof <= 0 or not np.all(np.isfinite(jac)):
        return
    jtj = jac.T @ jac
    if np.linalg.matrix_rank(jtj) == len(free):
        variance = result.sum_of_squares / dof if sigma is None else sigma**2
        covar = np.linalg.inv(jtj) * variance
        if np.all(np.isfinite(covar)) and np.all(np.diag(covar) > 0):
            result.covariance = covar
            for i, name in enumerate(free):
                result.params[name].se = float(math.sqrt(covar[i, i]))


def optimum_sensitivity(params: FitParameters, data: CurveData, held: list[str]) -> np.ndarray:
    """d (free parameters at the optimum ``params``) / d (held parameters), rows in
    ``params.free()`` order, columns in ``held``'s: the implicit derivative of the normal
    equations J^T r = 0, linearised as the covariance is (Gauss-Newton:
    -(J_f^T J_f)^-1 J_f^T J_h, from the law's exact gradient).  NaN where J_f^T J_f is
    singular."""
    free = params.free()
    every = params.copy()
    for name in held:
        every[name].fitted = True
    columns = every.free()
    jac = residual_jacobian(every, data)
    jf = jac[:, [columns.index(k) for k in free]]
    jh = jac[:, [columns.index(k) for k in held]]
    jtj = jf.T @ jf
    if np.linalg.matrix_rank(jtj) < len(free):
        return np.full((len(free), len(held)), math.nan)
    return -np.linalg.solve(jtj, jf.T @ jh)


def fit_curve(
    params: FitParameters, data: CurveData, xtol: float = 1e-10, ftol: float = FTOL
) -> Optimum:
    """Fit the law to the points of ``data``: the optimum (its covariance scaled by sigma^2 when
    ``data.sigma_deg`` is set)."""
    return least_squares(
        lambda p: residual(p, data),
        params,
        xtol=xtol,
        sigma=data.sigma_deg,
        jac=lambda p: residual_jacobian(p, data),
        ftol=ftol,
    )


def point_values(res: Optimum) -> dict:
    p = res.params
    return {
        "theta1_deg": p["theta1_deg"].value,
        "theta2_deg": p["theta2_deg"].value,
        "lambda_mm": math.exp(p["log_lambda_mm"].value),
    }
