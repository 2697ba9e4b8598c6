"""Fits of the stability law to the points of one curve: values, intervals, identifiability.

A bottom fit (plane without nails) fits theta1, theta2 and lambda; a fakir fit fits theta1 alone
with theta2 and lambda held at the bottom reference's fit, whose uncertainty is propagated into
theta1.  When the data cannot pin a parameter, the result says ``identified: False`` with
reasons and that parameter's bounds are NaN; no small error is ever invented.

What each fit does with the extremes of the data:

- Drained stop points (h = 0: the layer emptied completely) are not points of the curve and
  are left out of the fit; their number is ``n_drained``.  Fitted as exact points they are
  theta2 observations at the angles where layers drain, which lie above theta2 (the layer
  drains once theta + eps >= theta2): on a bench log with 10 of them, theta2 came out
  45.80 [45.56, 46.03] deg against a true 45.  Leaving them out is the right treatment for
  these fits, not an approximation: the residuals are in angle at the measured h (the angle is
  regressed on h), and given a thickness h > 0 the stop angle is theta_stop(h) plus noise
  whatever the drain threshold, so the exact points are not a truncated sample.  A drained point
  has no thickness to condition on; its censored term P(theta + eps >= theta2) belongs to the
  model with h as the outcome, where it sits beside the Jacobian of h_stop.  Adding it to these
  angle residuals mixes the two models and was measured to bias theta2 by -0.04 to -0.06 deg
  (60-100 replicates), against -0.01 +- 0.01 deg without it.
- sigma, the residual sd that scales every interval, is floored at angle_resolution / sqrt(12),
  the sd of the angle reading alone: data that happen to show no scatter (a noise-free log,
  angles on a coarse grid) still carry the reading's error.
- Fewer than ``identifiability.MIN_DOF`` degrees of freedom leave the residual variance, and so
  every interval, unknown: the fit is not identified.
- Layers that never reach the thick-layer regime (all h << lambda) only measure the thin-layer
  limit of the law, tan theta = tan theta2 - b h, a straight line: theta2 and the initial slope
  b = (tan theta2 - tan theta1) / lambda, not theta1 and lambda apart.  The test is on the
  curvature: when the points show a slope (the line fits significantly better than a constant
  angle) but the law fits them no better than the line (F-tests, 95 %), theta1 and lambda are
  not identified.  (Points with neither slope nor curvature sit on the plateau at theta1, which
  they do measure; theta2 is then the extrapolation, checked separately.)  It is a test of what
  the data show, not of the fitted lambda, which is exactly what such data cannot give: a range
  test on h_max / lambda_fit would trust the number it doubts.
- The packing fraction's error is shared by every point of a run (``h_rel_sd_run``): a run
  whose layer was denser than nominal has every h too small by the same factor, which shifts
  all its angle residuals together by g_i delta, g_i = d theta / d log h.  The least squares
  assume independent residuals; this run-level term adds
  r^2 (J^T J)^-1 (sum over runs of u_r u_r^T) (J^T J)^-1, u_r = sum_i J_i g_i, to the covariance
  (linearised), and its variance is added in quadrature to every interval but the run
  bootstrap's, which resamples whole runs and so contains it.  The part of it already in the
  residual variance (a few percent of sigma^2 here) is counted twice, which errs on the safe
  side.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    import pandas as pd

from ...contracts import FITS_DIAGNOSTICS
from ...errors import InputError, Problem
from .. import identifiability as ident
from .. import law as law_mod
from . import intervals
from .checks import check_identifiability, thin_layer_limit_chisqr
from .inputs import FitInput, fit_input, start_values
from .least_squares import (
    CurveData,
    fit_curve,
    information_criteria,
    law_parameters,
    optimum_sensitivity,
    point_values,
    with_covariance,
)
from .run_level import RunLevelError, add_run_level, run_level_error, widen

# Re-exported: the fits' inputs, start values and run-level term live in their own modules.
__all__ = [
    "METHODS",
    "CurveFit",
    "FitInput",
    "RunLevelError",
    "fit_bottom",
    "fit_fakir",
    "fit_input",
    "fit_points",
    "fit_points_or_reason",
    "run_level_error",
    "start_values",
    "thin_layer_limit_chisqr",
    "unfitted_curve",
]

METHODS = ("covariance", "bootstrap", "profile", "emcee")
# What each resampling method must be told (no silent defaults: the workflow's come from its
# config schema, the study's from its plan).
REQUIRED_OPTIONS = {"bootstrap": ("seed", "n_boot"), "emcee": ("seed", "steps")}


@dataclass
class CurveFit:
    """One fitted stability curve: values, 95% CIs, identifiability and goodness of fit."""

    curve: str
    law: str
    method: str
    values: dict  # theta1_deg, theta2_deg, lambda_mm
    ci: dict  # name -> (lo, hi) in the same units, NaN where unknown
    sd: dict  # theta1_deg, theta2_deg, log_lambda: 1-sigma equivalents (CI half-width / z)
    fixed: list
    identified: bool
    reasons: list
    n_points: int
    n_runs: int | None
    chisqr: float
    aic: float
    bic: float
    residual_sd_deg: float
    corr_theta2_log_lambda: float = math.nan
    corr_theta1_theta2: float = math.nan
    corr_theta1_log_lambda: float = math.nan
    # Fakir fits: theta1's sd from its own points only, and its sensitivity to the fixed
    # reference parameters (deg per deg, deg per unit of log lambda).
    theta1_fit_sd_deg: float = math.nan
    dtheta1_dtheta2: float = math.nan
    dtheta1_dlog_lambda: float = math.nan
    reference_uncertainty_included: bool = False
    n_drained: int = 0  # drained points (h = 0): left out of the fit, counted here
    bound_reason: str = ""  # every bound a value or sigma sits at ("": none)
    settings: dict = field(default_factory=dict)
    # The points and sigma the fit was made with (for the fakir fit's sensitivities); not written.
    data: CurveData | None = field(default=None, repr=False, compare=False)

    def to_dict(self) -> dict:
        v, ci = self.values, self.ci
        out = {"curve": self.curve, "law": self.law, "method": self.method}
        for name, unit in (("theta1", "deg"), ("theta2", "deg"), ("lambda", "mm")):
            out[f"{name}_{unit}"] = float(v[f"{name}_{unit}"])
            out[f"{name}_lo_{unit}"] = float(ci[name][0])
            out[f"{name}_hi_{unit}"] = float(ci[name][1])
        out.update(
            fixed=list(self.fixed),
            identified=bool(self.identified),
            reasons=list(self.reasons),
            n_points=int(self.n_points),
            n_drained=int(self.n_drained),
            n_runs=None if self.n_runs is None else int(self.n_runs),
            chisqr=float(self.chisqr),
            aic=float(self.aic),
            bic=float(self.bic),
            residual_sd_deg=float(self.residual_sd_deg),
            theta1_sd_deg=float(self.sd["theta1_deg"]),
            theta2_sd_deg=float(self.sd["theta2_deg"]),
            log_lambda_sd=float(self.sd["log_lambda"]),
            corr_theta2_log_lambda=float(self.corr_theta2_log_lambda),
            corr_theta1_theta2=float(self.corr_theta1_theta2),
            corr_theta1_log_lambda=float(self.corr_theta1_log_lambda),
            theta1_fit_sd_deg=float(self.theta1_fit_sd_deg),
            dtheta1_dtheta2=float(self.dtheta1_dtheta2),
            dtheta1_dlog_lambda=float(self.dtheta1_dlog_lambda),
            reference_uncertainty_included=bool(self.reference_uncertainty_included),
            at_bound=bool(self.bound_reason),
            bound_reason=self.bound_reason,
            settings=dict(self.settings),
        )
        return out


def _residual_sd(res, dof: int) -> float:
    return float(math.sqrt(res.sum_of_squares / dof)) if dof > 0 else math.nan


def _fit_with_sigma(params, pts: FitInput, law: str, dof: int, with_run_level: bool):
    """The optimum, the run-level term (if asked and known), and the points with sigma: the
    independent scatter (the residual variance less the run-level share of it), floored at the
    reading's own sd.  Returns (data, result, run-level term, whether the floor was used)."""
    res = fit_curve(params, CurveData(pts.h, pts.angle, law))
    raw = _residual_sd(res, dof)
    run = run_level_error(res, pts, law) if with_run_level else None
    independent = raw
    if run is not None:
        independent = math.sqrt(max(res.sum_of_squares - run.chisqr_share, 0.0) / dof)
    sigma = max(independent, pts.sigma_floor_deg)
    data = CurveData(pts.h, pts.angle, law, sigma)
    if sigma != raw:
        res = with_covariance(res, sigma)  # the same optimum, its covariance at sigma
    return data, res, run, independent < pts.sigma_floor_deg


def _at_least_floor_width(ci: dict, floor_ci: dict) -> dict:
    """Each interval widened to contain the covariance interval at the floor sigma."""
    out = dict(ci)
    for name, (lo, hi) in ci.items():
        flo, fhi = floor_ci.get(name, (math.nan, math.nan))
        if np.isfinite(lo) and np.isfinite(hi) and np.isfinite(flo) and np.isfinite(fhi):
            out[name] = (min(lo, flo), max(hi, fhi))
    return out


def _method_intervals(method, res, data, pts: FitInput, free, dof, seed, opts):
    """The 95 % intervals of ``method``: (intervals, reasons, settings)."""
    if method == "covariance":
        return intervals.ci_covariance(res, free, dof)
    if method == "bootstrap":
        return intervals.ci_bootstrap(res, data, pts.runs, free, seed, int(opts["n_boot"]))
    if method == "profile":
        return intervals.ci_profile(data, res, free, dof)
    return intervals.ci_emcee(
        data,
        res,
        free,
        seed,
        int(opts["steps"]),
        opts.get("nwalkers", 24),
        opts.get("burn", 150),
        sigma_floor=pts.sigma_floor_deg,
    )


def _correlations(res, cov) -> dict:
    """The correlations of a bottom fit's parameters from their covariance; theta2 and
    log(lambda)'s propagates a fixed reference into the fakir fits (they are strongly
    anticorrelated)."""
    corr = {}
    if cov is None:
        return corr
    names = list(res.free)
    for a_, b_ in (
        ("theta2_deg", "log_lambda_mm"),
        ("theta1_deg", "theta2_deg"),
        ("theta1_deg", "log_lambda_mm"),
    ):
        i, j = names.index(a_), names.index(b_)
        if cov[i, i] > 0 and cov[j, j] > 0:
            corr[(a_, b_)] = float(np.clip(cov[i, j] / math.sqrt(cov[i, i] * cov[j, j]), -1, 1))
    return corr


def _fit(pts: FitInput, curve, law, method, seed, start, vary_theta2, vary_lambda, opts):
    law_mod._check_law(law)
    if method not in METHODS:
        raise ValueError(f"unknown method {method!r}; expected one of {', '.join(METHODS)}")
    given = {**opts, "seed": seed}
    missing = [k for k in REQUIRED_OPTIONS.get(method, ()) if given.get(k) is None]
    if missing:
        raise ValueError(f"the {method} method needs {' and '.join(missing)}")
    n = pts.angle.size
    free = (
        ["theta1_deg"]
        + (["theta2_deg"] if vary_theta2 else [])
        + (["log_lambda_mm"] if vary_lambda else [])
    )
    fixed = [name for name, v in (("theta2", vary_theta2), ("lambda", vary_lambda)) if not v]
    too_few = ident.too_few_points(n, pts.n_drained, len(free), curve)
    if too_few:
        problem = Problem(
            pts.source,
            too_few,
            "log more avalanches for this curve, or exclude the dataset",
            column="h_mm",
        )
        raise InputError([problem], title="too few points to fit")
    params = law_parameters(
        start["theta1_deg"], start["theta2_deg"], start["lambda_mm"], vary_theta2, vary_lambda
    )
    dof = n - len(free)
    # The run bootstrap resamples whole runs: its spread holds the run-level term already.
    data, res, run, floored = _fit_with_sigma(params, pts, law, dof, method != "bootstrap")
    values = point_values(res)
    aic, bic = information_criteria(res)
    reasons = []
    ci, rs, settings = _method_intervals(method, res, data, pts, free, dof, seed, opts)
    reasons += rs
    if floored:
        # No scatter beyond the reading's: sigma is the reading's, whatever the method says.
        settings["sigma_floored_at_deg"] = pts.sigma_floor_deg
        if method != "covariance":
            ci = _at_least_floor_width(ci, intervals.ci_covariance(res, free, dof)[0])
    cov_total = res.covariance
    if run is not None:
        ci = add_run_level(ci, res, free, run.covariance)
        cov_total = run.covariance if res.covariance is None else res.covariance + run.covariance
        settings["run_level_h_error"] = "included (packing fraction shared by a run)"
    if pts.n_drained:
        settings["drained_points_left_out"] = pts.n_drained
    corr = _correlations(res, cov_total) if vary_theta2 and vary_lambda else {}
    ci, more = check_identifiability(ci, values, data, res, free, dof, vary_theta2, vary_lambda)
    reasons += more
    sd = intervals.sd_from_ci(ci, values)
    return CurveFit(
        curve=curve,
        law=law,
        method=method,
        values=values,
        ci=ci,
        sd=sd,
        fixed=fixed,
        identified=not reasons,
        reasons=reasons,
        n_points=n,
        n_runs=None if pts.runs is None else int(np.unique(pts.runs).size),
        chisqr=float(res.sum_of_squares),
        aic=float(aic),
        bic=float(bic),
        residual_sd_deg=_residual_sd(res, dof),
        corr_theta2_log_lambda=corr.get(("theta2_deg", "log_lambda_mm"), math.nan),
        corr_theta1_theta2=corr.get(("theta1_deg", "theta2_deg"), math.nan),
        corr_theta1_log_lambda=corr.get(("theta1_deg", "log_lambda_mm"), math.nan),
        n_drained=pts.n_drained,
        bound_reason=_bound_reason(res, free, floored, pts.sigma_floor_deg, curve),
        settings=settings,
        data=data,
    )


def _bound_reason(res, free, floored: bool, floor_deg: float, curve: str) -> str:
    """Every bound the fit's free parameters or its sigma sit at, in the likelihood's words
    (``science.identifiability``)."""
    reasons = []
    for name in free:
        p = res.params[name]
        label, unit, scale = (
            ("lambda", " mm", math.exp)
            if name == "log_lambda_mm"
            else (name.removesuffix("_deg"), " deg", float)
        )
        reasons += ident.parameter_bound_reasons(label, p.value, p.lower, p.upper, unit, scale)
    if floored:
        reasons.append(ident.sigma_floor_reason(curve, floor_deg))
    return "; ".join(reasons)


# --------------------------------------------------------------------------- public fits


def fit_bottom(
    angle_deg,
    h_mm,
    run=None,
    curve: str = "start",
    law: str = "hyperbolic",
    method: str = "covariance",
    seed: int | None = None,
    h_rel_sd_run=None,
    angle_resolution_deg: float | None = None,
    source: str = "points",
    **opts,
) -> CurveFit:
    """Fit theta1, theta2 (deg) and lambda (mm) of eq. (1) to one curve of a plane without nails.

    ``run`` labels the run of each point (the bootstrap's resampling unit, and the unit of the
    shared packing-fraction error ``h_rel_sd_run``, per point).  ``angle_resolution_deg`` floors
    the residual sd (module doc); ``source`` names the points in messages.  The bootstrap needs
    ``seed`` and ``n_boot``; emcee ``seed`` and ``steps`` (``nwalkers``, ``burn`` optional).
    """
    pts = fit_input(angle_deg, h_mm, run, h_rel_sd_run, angle_resolution_deg, curve, source)
    start = start_values(pts.angle, pts.h, law)
    return _fit(pts, curve, law, method, seed, start, True, True, opts)


def fakir_start(angle_deg, h_mm, theta2_deg: float, lambda_mm: float, law: str) -> float:
    """theta1 of a fakir plane with theta2 and lambda held: least squares in tan theta, where
    the law is linear in tan theta1 (a starting value)."""
    f = law_mod.bottom_fraction(np.asarray(h_mm, float), lambda_mm, law)
    y = np.tan(np.radians(np.asarray(angle_deg, float)))
    t2 = math.tan(math.radians(theta2_deg))
    w = 1.0 - f
    a = float(np.sum(w * (y - t2 * f)) / max(np.sum(w * w), 1e-300))
    return math.degrees(math.atan(max(a, 0.0)))


def fit_fakir(
    angle_deg,
    h_mm,
    theta2_deg: float,
    lambda_mm: float,
    run=None,
    curve: str = "start",
    law: str = "hyperbolic",
    method: str = "covariance",
    seed: int | None = None,
    reference: dict | None = None,
    h_rel_sd_run=None,
    angle_resolution_deg: float | None = None,
    source: str = "points",
    **opts,
) -> CurveFit:
    """Fit theta1 alone with theta2 and lambda held at the bottom fit of the same d_g and curve.

    If ``reference`` (the bottom fit's ``to_dict()``) is given, its uncertainty on theta2 and
    lambda (with their correlation) is propagated into theta1's CI by the linearised sensitivity
    d theta1 / d(theta2, log lambda) of the optimum (``least_squares.optimum_sensitivity``), and the
    reference CIs are carried into the result.  The
    other keywords are those of ``fit_bottom``.
    """
    pts = fit_input(angle_deg, h_mm, run, h_rel_sd_run, angle_resolution_deg, curve, source)
    start = {
        "theta1_deg": fakir_start(pts.angle, pts.h, theta2_deg, lambda_mm, law),
        "theta2_deg": theta2_deg,
        "lambda_mm": lambda_mm,
    }
    out = _fit(pts, curve, law, method, seed, start, False, False, opts)
    out.theta1_fit_sd_deg = out.sd["theta1_deg"]
    if reference is None:
        out.settings["reference_uncertainty"] = "not included"
        return out
    out.ci["theta2"] = (reference["theta2_lo_deg"], reference["theta2_hi_deg"])
    out.ci["lambda"] = (reference["lambda_lo_mm"], reference["lambda_hi_mm"])
    s2, sl = reference.get("theta2_sd_deg", math.nan), reference.get("log_lambda_sd", math.nan)
    rho = reference.get("corr_theta2_log_lambda", math.nan)
    if not (np.isfinite(s2) and np.isfinite(sl)):
        out.reasons.append("reference theta2/lambda uncertainty unknown: not propagated")
        out.identified = False
        out.sd.update(theta2_deg=s2, log_lambda=sl)
        return out
    rho = rho if np.isfinite(rho) else 0.0
    base = out.values["theta1_deg"]
    optimum = law_parameters(base, theta2_deg, lambda_mm, False, False)
    derivs = optimum_sensitivity(optimum, out.data, ["theta2_deg", "log_lambda_mm"])[0]
    out.dtheta1_dtheta2, out.dtheta1_dlog_lambda = (float(d) for d in derivs)
    g2, gl = derivs[0] * s2, derivs[1] * sl  # theta1 shift per one sd of each
    var_ref = g2 * g2 + gl * gl + 2 * rho * g2 * gl
    out.ci["theta1"] = widen(out.ci["theta1"], base, var_ref)
    out.sd = intervals.sd_from_ci(out.ci, out.values)
    out.sd["theta2_deg"], out.sd["log_lambda"] = s2, sl
    out.reference_uncertainty_included = True
    out.settings["reference_uncertainty"] = "included (linearised, with theta2-lambda correlation)"
    out.settings["theta1_sd_from_reference_deg"] = float(math.sqrt(max(var_ref, 0.0)))
    return out


def unfitted_curve(
    curve: str, law: str, method: str, reason: str, fakir: bool, n_drained: int = 0
) -> dict:
    """The result (``CurveFit.to_dict``'s keys) of a curve that cannot be fitted: every value
    unknown, not identified, with the reason, and its drained points counted."""
    nan = math.nan
    out = {"curve": curve, "law": law, "method": method}
    for name, unit in (("theta1", "deg"), ("theta2", "deg"), ("lambda", "mm")):
        out[f"{name}_{unit}"] = out[f"{name}_lo_{unit}"] = out[f"{name}_hi_{unit}"] = nan
    out.update(
        fixed=["theta2", "lambda"] if fakir else [],
        identified=False,
        reasons=[reason],
        n_points=0,
        n_drained=int(n_drained),
        n_runs=None,
        reference_uncertainty_included=False,
        settings={},
    )
    # Every other diagnostic column of fits.csv is unknown.
    unknown = set(FITS_DIAGNOSTICS) - set(out) - {"reference_dataset", "is_fakir"}
    out.update(dict.fromkeys(sorted(unknown), nan))
    return out


def fit_points_or_reason(
    points: pd.DataFrame, curve: str, reference: dict | None = None, **kwargs
) -> dict:
    """``fit_points(...).to_dict()``, or, for a curve its points cannot fit (or whose bottom
    reference could not be fitted), ``unfitted_curve`` with the reason: one plane that cannot
    be fitted is reported, never fatal to the others."""
    law = kwargs.get("law", "hyperbolic")
    method = kwargs.get("method", "covariance")
    fakir = reference is not None
    source = kwargs.get("source", "points")
    reference_source = kwargs.pop("reference_source", "its bottom")
    h = points.loc[points["curve"] == curve, "h_mm"].to_numpy(float)
    n_drained = int(ident.drained(h[np.isfinite(h)]).sum())  # as fit_input counts them
    if fakir and not all(
        np.isfinite(float(reference.get(k, math.nan))) for k in ("theta2_deg", "lambda_mm")
    ):
        why = ident.reference_unfitted(reference_source, curve)
        return unfitted_curve(curve, law, method, f"{source}: {why}", fakir, n_drained)
    try:
        return fit_points(points, curve, reference=reference, **kwargs).to_dict()
    except InputError as error:
        reason = "; ".join(f"{p.file}: {p.message}" for p in error.problems)
        return unfitted_curve(curve, law, method, reason, fakir, n_drained)


def fit_points(
    points: pd.DataFrame, curve: str, reference: dict | None = None, **kwargs
) -> CurveFit:
    """Fit one curve of a points table (columns curve, angle_deg, h_mm, run, and
    h_rel_sd_run when present).

    With ``reference`` (a bottom fit dict of the same curve) the fit is a fakir fit.
    """
    sel = points[points["curve"] == curve]
    run = sel["run"].to_numpy() if "run" in sel else None
    if "h_rel_sd_run" in sel:
        rel = sel["h_rel_sd_run"].to_numpy(float)
        # Unknown (a log that states no packing sd, and no estimate given): no run-level term.
        kwargs.setdefault("h_rel_sd_run", rel if np.all(np.isfinite(rel)) else None)
    if reference is None:
        return fit_bottom(sel["angle_deg"], sel["h_mm"], run=run, curve=curve, **kwargs)
    return fit_fakir(
        sel["angle_deg"],
        sel["h_mm"],
        reference["theta2_deg"],
        reference["lambda_mm"],
        run=run,
        curve=curve,
        reference=reference,
        **kwargs,
    )
