"""The pillar effect: Delta tan(theta1) against D d_g / Delta^2, its slope, and h_s.

Model (eq. 3): tan(theta1(Delta)) = tan(theta1_inf) + alpha D h_s / Delta^2, and with h_s
proportional to d_g the shift is a line through the origin in x = D d_g / Delta^2 whose slope is
alpha h_s / d_g.  Inputs are the fits table (``contracts.FITS``); outputs are DataFrames and
dicts.  No file I/O.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pandas as pd

from ...contracts import COLLAPSE_POINTS
from ...domain import forest_abscissa, is_fakir
from ...errors import InputError, Problem
from ..stats import Z95, covariance_from, propagate_var, sd_from_interval, t_quantile


def theta_sd_deg(row, prefix="theta1"):
    """1-sigma of a fitted angle: the fit's sd column if present, else from its 95% interval."""
    sd = row.get(f"{prefix}_sd_deg", math.nan)
    if sd is not None and np.isfinite(sd):
        return float(sd)
    lo, hi = row.get(f"{prefix}_lo_deg", math.nan), row.get(f"{prefix}_hi_deg", math.nan)
    return float(sd_from_interval(float(lo), float(hi)))


def tan_and_sd(theta_deg, sd_deg):
    """tan(theta) and its sd, from theta and its sd in degrees."""
    t = math.radians(theta_deg)
    return math.tan(t), math.radians(sd_deg) / math.cos(t) ** 2


def _reference_rows(fits: pd.DataFrame) -> dict[tuple[str, str], dict]:
    """Rows of the planes without nails, by (dataset, curve): what reference_dataset names."""
    return {
        (str(r["dataset"]), str(r["curve"])): r for r in fits.to_dict("records") if not is_fakir(r)
    }


def _finite(row, keys):
    vals = [row.get(k) for k in keys]
    ok = all(v is not None and np.isfinite(float(v)) for v in vals)
    return [float(v) for v in vals] if ok else None


@dataclass(frozen=True)
class FakirErrors:
    """The errors behind a fakir plane's theta1 and its bottom reference, in degrees.

    theta1(Delta) of the fakir fit moves with its own points (``fit_sd``) and with the held
    reference theta2 and log lambda (sensitivities ``g_theta2``, ``g_log_lambda``); the
    reference's (theta1_inf, theta2, log lambda) have the covariance ``reference_cov``.  Every
    quantity built from the two fits propagates through this one model.
    """

    theta1_deg: float
    theta1_inf_deg: float
    theta2_deg: float
    fit_sd: float
    g_theta2: float
    g_log_lambda: float
    reference_cov: np.ndarray

    @classmethod
    def of(cls, fakir: dict, ref: dict) -> FakirErrors | None:
        """From a fakir row and its reference row of the fits table; None when a column is
        missing (a table without the diagnostics, or a parameter not identified)."""
        f = _finite(
            fakir, ("theta1_deg", "theta1_fit_sd_deg", "dtheta1_dtheta2", "dtheta1_dlog_lambda")
        )
        b = _finite(
            ref,
            (
                "theta1_deg",
                "theta2_deg",
                "theta1_sd_deg",
                "theta2_sd_deg",
                "log_lambda_sd",
                "corr_theta1_theta2",
                "corr_theta1_log_lambda",
                "corr_theta2_log_lambda",
            ),
        )
        if f is None or b is None:
            return None
        th_f, sd_fit, g2, gl = f
        th_b, th_2, s1, s2, sl, r12, r1l, r2l = b
        corr = np.array([[1.0, r12, r1l], [r12, 1.0, r2l], [r1l, r2l, 1.0]])
        return cls(th_f, th_b, th_2, sd_fit, g2, gl, covariance_from([s1, s2, sl], corr))

    @classmethod
    def independent(cls, fakir: dict, ref: dict) -> FakirErrors:
        """The same model from the 95 % intervals alone, every error independent and the fakir
        theta1's taken as its own (it then already holds the reference's part, so quantities
        built from both are overstated): for tables without the diagnostics."""
        lo, hi = ref.get("lambda_lo_mm", math.nan), ref.get("lambda_hi_mm", math.nan)
        log_lambda_sd = (
            sd_from_interval(math.log(lo), math.log(hi))
            if np.isfinite(lo) and np.isfinite(hi) and lo > 0
            else math.nan
        )
        sds = [theta_sd_deg(ref), theta_sd_deg(ref, "theta2"), log_lambda_sd]
        return cls(
            float(fakir["theta1_deg"]),
            float(ref["theta1_deg"]),
            float(ref["theta2_deg"]),
            theta_sd_deg(fakir),
            0.0,
            0.0,
            covariance_from(sds),
        )

    def tan_sd(
        self,
        d_tan_theta1: float,
        d_tan_theta1_inf: float,
        d_tan_theta2: float,
        d_log_lambda: float = 0.0,
    ) -> float:
        """sd of a quantity with these derivatives with respect to tan theta1(Delta),
        tan theta1_inf, tan theta2 and the reference's log lambda (the fakir theta1 carries the
        reference's errors)."""
        rad = math.pi / 180.0
        sec2_f = rad / math.cos(math.radians(self.theta1_deg)) ** 2
        sec2_b = rad / math.cos(math.radians(self.theta1_inf_deg)) ** 2
        sec2_2 = rad / math.cos(math.radians(self.theta2_deg)) ** 2
        own = d_tan_theta1 * sec2_f
        # d quantity / d(theta1_inf, theta2, log lambda) of the reference
        jac = np.array(
            [
                d_tan_theta1_inf * sec2_b,
                own * self.g_theta2 + d_tan_theta2 * sec2_2,
                own * self.g_log_lambda + d_log_lambda,
            ]
        )
        # Only the terms the quantity depends on: an unknown error it does not use stays out.
        used = jac != 0.0
        var = propagate_var(jac[used], self.reference_cov[np.ix_(used, used)])
        if own != 0.0:
            var += (own * self.fit_sd) ** 2
        return math.sqrt(max(var, 0.0))

    def tan_sd_many(self, d_tan_theta1, d_tan_theta1_inf, d_tan_theta2, d_log_lambda):
        """``tan_sd`` of many quantities at once (arrays of derivatives, one quantity each):
        the same propagation, a term whose derivative is 0 left out as there."""
        rad = math.pi / 180.0
        sec2_f = rad / math.cos(math.radians(self.theta1_deg)) ** 2
        sec2_b = rad / math.cos(math.radians(self.theta1_inf_deg)) ** 2
        sec2_2 = rad / math.cos(math.radians(self.theta2_deg)) ** 2
        d1, dinf, d2, dll = np.broadcast_arrays(
            *(
                np.asarray(v, float)
                for v in (d_tan_theta1, d_tan_theta1_inf, d_tan_theta2, d_log_lambda)
            )
        )
        own = d1 * sec2_f
        jac = np.stack(
            [dinf * sec2_b, own * self.g_theta2 + d2 * sec2_2, own * self.g_log_lambda + dll],
            axis=-1,
        )
        pair = jac[..., :, None] * jac[..., None, :]
        with np.errstate(invalid="ignore"):
            terms = np.where(pair != 0.0, pair * self.reference_cov, 0.0)
        var = terms.sum(axis=(-2, -1)) + np.where(own != 0.0, (own * self.fit_sd) ** 2, 0.0)
        return np.sqrt(np.maximum(var, 0.0))


def fakir_errors(fakir: dict, ref: dict) -> tuple[FakirErrors, str]:
    """The error model of a fakir fit and its reference, and how it was made: "correlated"
    (the fits' diagnostics: the shared reference's covariance, which largely cancels in a
    difference such as Delta tan theta1, since an error in lambda moves both theta1 the same
    way) or "independent" (from the intervals alone, overstated)."""
    errors = FakirErrors.of(fakir, ref)
    if errors is not None:
        return errors, "correlated"
    return FakirErrors.independent(fakir, ref), "independent"


def fakir_rows_with_reference(fits: pd.DataFrame) -> list[tuple[dict, dict]]:
    """Each fakir fit row with the row of its bottom reference, joined on ``reference_dataset``
    (resolved once, by the catalog); every missing reference at once."""
    references = _reference_rows(fits)
    pairs, problems = [], []
    for r in fits.to_dict("records"):
        if not is_fakir(r):
            continue
        named = r.get("reference_dataset")
        ref = references.get((str(named), str(r["curve"])))
        if not isinstance(named, str) or not named:
            problems.append(
                Problem(
                    file="results/tables/fits.csv",
                    column="reference_dataset",
                    message=(
                        f"fakir dataset {r['dataset']!r} ({r['curve']} curve, grain_diameter_mm = "
                        f"{float(r['grain_diameter_mm']):g}) has no bottom reference: no plane "
                        "without nails of its grain size was fitted"
                    ),
                    fix=(
                        "add a dataset without nails of the same grain size, or exclude "
                        f"{r['dataset']!r}"
                    ),
                )
            )
        elif ref is None:
            problems.append(
                Problem(
                    file="results/tables/fits.csv",
                    column="reference_dataset",
                    message=(
                        f"fakir dataset {r['dataset']!r} ({r['curve']} curve) names the bottom "
                        f"reference {r.get('reference_dataset')!r}, whose {r['curve']} fit is not "
                        "in the table"
                    ),
                    fix=(
                        "fit the bottom reference too (it is a dataset without nails of the same "
                        f"grain size), or exclude {r['dataset']!r}"
                    ),
                )
            )
        else:
            pairs.append((r, ref))
    if problems:
        raise InputError(problems, title="missing bottom reference")
    return pairs


def collapse_points(fits: pd.DataFrame) -> pd.DataFrame:
    """One row per fakir fit: Delta tan(theta1) against its bottom reference, with sd.

    The sd propagates the fakir fit's own theta1 uncertainty and the reference's (theta1_inf,
    theta2, lambda) covariance through the fakir theta1's sensitivity to the fixed parameters
    (``delta_sd_method`` = "correlated").  Where the table lacks those columns, both fits'
    theta1 sds are added in quadrature ("independent"), which overstates the sd.

    Columns: dataset, reference_dataset, grain_diameter_mm, nail_diameter_mm, nail_spacing_mm,
    curve, tan_theta1, tan_theta1_sd, tan_theta1_inf, tan_theta1_inf_sd, delta_tan_theta1,
    delta_tan_theta1_sd, delta_sd_method, x_D_dg_over_spacing2, identified, reasons (why not
    identified: ``not_identified_reasons``).
    """
    rows = []
    for r, ref in fakir_rows_with_reference(fits):
        t, t_sd = tan_and_sd(r["theta1_deg"], theta_sd_deg(r))
        t0, t0_sd = tan_and_sd(ref["theta1_deg"], theta_sd_deg(ref))
        errors, how = fakir_errors(r, ref)
        delta_sd = errors.tan_sd(1.0, -1.0, 0.0)
        d, dn, sp = r["grain_diameter_mm"], r["nail_diameter_mm"], r["nail_spacing_mm"]
        rows.append(
            {
                "dataset": r["dataset"],
                "reference_dataset": ref["dataset"],
                "grain_diameter_mm": float(d),
                "nail_diameter_mm": float(dn),
                "nail_spacing_mm": float(sp),
                "curve": r["curve"],
                "tan_theta1": t,
                "tan_theta1_sd": t_sd,
                "tan_theta1_inf": t0,
                "tan_theta1_inf_sd": t0_sd,
                "delta_tan_theta1": t - t0,
                "delta_tan_theta1_sd": delta_sd,
                "delta_sd_method": how,
                "x_D_dg_over_spacing2": forest_abscissa(dn, sp, d),
                "identified": bool(r.get("identified", True)) and bool(ref.get("identified", True)),
                "reasons": not_identified_reasons(r, ref),
            }
        )
    out = pd.DataFrame(rows, columns=list(COLLAPSE_POINTS.columns))
    return out.sort_values(["nail_spacing_mm", "grain_diameter_mm", "curve"], kind="mergesort")


def _reasons_text(row: dict) -> str:
    reasons = row.get("reasons")
    return reasons.strip() if isinstance(reasons, str) else ""


def not_identified_reasons(fakir: dict, ref: dict) -> str:
    """Why a collapse point is not identified (empty when it is): its fakir fit's reasons, and
    its bottom reference's when that is not identified."""
    why = []
    if not bool(fakir.get("identified", True)):
        why.append(_reasons_text(fakir) or "its fit is not identified")
    if not bool(ref.get("identified", True)):
        own = _reasons_text(ref)
        detail = f" ({own})" if own else ""
        why.append(f"its bottom reference {ref['dataset']} is not identified{detail}")
    return "; ".join(why)


def excluded_points(points: pd.DataFrame, entered, why_not=None) -> list[dict]:
    """The collapse points left out of a collapse fit, each named with why: {dataset, curve,
    why}.  ``entered``: a yes/no per row of ``points``, the points the fit took; ``why_not``:
    why an identified point was not taken (a function of its row; default
    ``why_line_left_out``)."""
    why_not = why_line_left_out if why_not is None else why_not
    out = []
    for r, ok in zip(points.to_dict("records"), entered, strict=True):
        if ok:
            continue
        if bool(r.get("identified", True)):
            why = why_not(r)
        else:
            why = f"not identified: {_reasons_text(r) or 'no reason given'}"
        out.append({"dataset": str(r["dataset"]), "curve": str(r["curve"]), "why": why})
    return out


def why_line_left_out(row: dict) -> str:
    """Why an identified collapse point cannot enter the paper's weighted line."""
    sd = float(row.get("delta_tan_theta1_sd", math.nan))
    if not (math.isfinite(sd) and sd > 0):
        return "its delta tan theta1 has no finite positive sd"
    return "its delta tan theta1 or its abscissa is not finite"


def weighted_slope_through_origin(x, y, sd) -> dict:
    """Weighted least squares y = s x with weights 1/sd^2 and a t-based 95% CI.

    The propagated sds are taken at face value unless the scatter says they are too small:
    when the reduced chi2 exceeds 1 the slope sd is scaled by sqrt(chi2_red) (``ci_scaled``).
    The t quantile has n - 1 degrees of freedom.  Points with a non-finite or non-positive sd
    are left out and counted.
    """
    x, y, sd = (np.asarray(v, dtype=float) for v in (x, y, sd))
    ok = np.isfinite(x) & np.isfinite(y) & np.isfinite(sd) & (sd > 0)
    x, y, sd = x[ok], y[ok], sd[ok]
    n = int(x.size)
    out = {"n_points": n, "n_excluded": int((~ok).sum())}
    if n == 0 or not np.any(x != 0):
        return {
            **out,
            "slope": math.nan,
            "slope_sd": math.nan,
            "slope_ci95": [math.nan] * 2,
            "chi2_reduced": math.nan,
            "ci_scaled": False,
        }
    w = 1.0 / sd**2
    sxx = float(np.sum(w * x * x))
    s = float(np.sum(w * x * y) / sxx)
    var = 1.0 / sxx
    chi2_red = float(np.sum(w * (y - s * x) ** 2) / (n - 1)) if n > 1 else math.nan
    scaled = bool(np.isfinite(chi2_red) and chi2_red > 1.0)
    if scaled:
        var *= chi2_red
    se = math.sqrt(var)
    q = t_quantile(n - 1)
    return {
        **out,
        "slope": s,
        "slope_sd": se,
        "slope_ci95": [s - q * se, s + q * se],
        "chi2_reduced": chi2_red,
        "ci_scaled": scaled,
    }


def h_s_columns(slope, slope_sd, slope_ci95, alpha, alpha_sd) -> dict:
    """The collapse slope read as alpha * h_s / d_g, and h_s / d_g = slope / alpha.

    Relative variances add (delta method); the interval is normal because alpha's uncertainty
    is quoted as a plain +- sd."""
    hs = slope / alpha
    hs_sd = (
        abs(hs) * math.sqrt((slope_sd / slope) ** 2 + (alpha_sd / alpha) ** 2)
        if slope
        else math.nan
    )
    return {
        "alpha": alpha,
        "alpha_sd": alpha_sd,
        "alpha_h_s_over_d": slope,
        "alpha_h_s_over_d_ci95": slope_ci95,
        "h_s_over_d": hs,
        "h_s_over_d_sd": hs_sd,
        "h_s_over_d_ci95": [hs - Z95 * hs_sd, hs + Z95 * hs_sd],
    }


def power_law_fit(x, y, sd) -> dict:
    """Fit y = k x^beta (weights 1/sd^2): beta = 1 is the linear collapse, beta < 1 sublinear.

    Non-linear least squares in y (not in log y, so that points with y <= 0 are kept);
    started from a log-log line through the positive points.  The covariance is scaled by the
    reduced chi2 when it exceeds 1; t quantile with n - 2 degrees of freedom.
    """
    x, y, sd = (np.asarray(v, dtype=float) for v in (x, y, sd))
    ok = np.isfinite(x) & np.isfinite(y) & np.isfinite(sd) & (sd > 0) & (x > 0)
    x, y, sd = x[ok], y[ok], sd[ok]
    n = int(x.size)
    nan = {
        "k": math.nan,
        "k_ci95": [math.nan] * 2,
        "beta": math.nan,
        "beta_ci95": [math.nan] * 2,
        "n_points": n,
        "identified": False,
    }
    if n < 3:
        return {**nan, "reasons": [f"{n} points cannot fit k and beta with an uncertainty"]}
    pos = y > 0
    if pos.sum() >= 2 and np.ptp(np.log(x[pos])) > 0:
        b0, lk0 = np.polyfit(np.log(x[pos]), np.log(y[pos]), 1)
        k0 = math.exp(lk0)
    else:
        b0, k0 = 1.0, float(np.sum(x * y) / np.sum(x * x))

    from scipy import optimize  # only this fit needs it

    # Fit log k so that k stays positive and the model never takes a root of a negative value.
    def model(xx, logk, beta):
        return np.exp(logk + beta * np.log(xx))

    try:
        popt, pcov = optimize.curve_fit(
            model,
            x,
            y,
            p0=[math.log(max(k0, 1e-12)), b0],
            sigma=sd,
            absolute_sigma=True,
            maxfev=20000,
        )
    except (RuntimeError, ValueError) as exc:
        return {**nan, "reasons": [f"power-law fit failed: {exc}"]}
    chi2_red = float(np.sum(((y - model(x, *popt)) / sd) ** 2) / (n - 2))
    scaled = chi2_red > 1
    if scaled:
        pcov = pcov * chi2_red
    q = t_quantile(n - 2)
    se = np.sqrt(np.diag(pcov))
    reasons = []
    if not np.all(np.isfinite(se)):
        reasons.append("singular covariance for (k, beta)")
    logk, beta = popt
    return {
        "k": math.exp(logk),
        "k_ci95": [math.exp(logk - q * se[0]), math.exp(logk + q * se[0])],
        "beta": float(beta),
        "beta_sd": float(se[1]),
        "beta_ci95": [float(beta - q * se[1]), float(beta + q * se[1])],
        "n_points": n,
        "chi2_reduced": chi2_red,
        "ci_scaled": bool(scaled),
        "identified": not reasons,
        "reasons": reasons,
    }


def collapse_summary(points: pd.DataFrame, alpha: float = 5.0, alpha_sd: float = 1.0) -> dict:
    """The collapse (results/collapse.json): the slope against D d_g / Delta^2 with its 95% CI,
    the per-spacing slopes against d_g (mm^-1), alpha h_s / d_g = slope and h_s / d_g =
    slope / alpha with alpha = 5 +- 1 (Albert et al. 1999), plus per-curve slopes and the
    power-law (sublinearity) fit.  Only identified points enter the fits.
    """
    use = points[points["identified"].astype(bool)] if "identified" in points else points
    x = use["x_D_dg_over_spacing2"].to_numpy(float)
    y = use["delta_tan_theta1"].to_numpy(float)
    sd = use["delta_tan_theta1_sd"].to_numpy(float)
    main = weighted_slope_through_origin(x, y, sd)
    # The points the line took: identified, with finite values and a positive sd (as
    # weighted_slope_through_origin keeps them).
    entered = points.index.isin(use.index[np.isfinite(x) & np.isfinite(y) & (sd > 0)])
    excluded = excluded_points(points, entered)
    s, s_sd = main["slope"], main["slope_sd"]

    per_spacing = []
    keys = use[["nail_spacing_mm", "nail_diameter_mm"]].drop_duplicates()
    for sp, dn in sorted(keys.itertuples(index=False, name=None)):
        sel = use[(use["nail_spacing_mm"] == sp) & (use["nail_diameter_mm"] == dn)]
        f = weighted_slope_through_origin(
            sel["grain_diameter_mm"], sel["delta_tan_theta1"], sel["delta_tan_theta1_sd"]
        )
        per_spacing.append(
            {
                "nail_spacing_mm": float(sp),
                "nail_diameter_mm": float(dn),
                "slope_per_mm": f["slope"],
                "slope_ci95": f["slope_ci95"],
                "slope_sd_per_mm": f["slope_sd"],
                "n_points": f["n_points"],
                "chi2_reduced": f["chi2_reduced"],
                "ci_scaled": f["ci_scaled"],
                # What the collapse slope predicts for this lattice: slope * D / Delta^2.
                "slope_from_collapse_per_mm": s * float(dn) / float(sp) ** 2,
            }
        )

    by_curve = {}
    for curve in sorted(use["curve"].unique()):
        sel = use[use["curve"] == curve]
        f = weighted_slope_through_origin(
            sel["x_D_dg_over_spacing2"], sel["delta_tan_theta1"], sel["delta_tan_theta1_sd"]
        )
        by_curve[curve] = {
            "slope": f["slope"],
            "slope_ci95": f["slope_ci95"],
            "n_points": f["n_points"],
        }

    if main["ci_scaled"]:
        ci_note = (
            f"t({main['n_points'] - 1}) quantile; slope sd scaled by sqrt(reduced chi2) = "
            f"{math.sqrt(main['chi2_reduced']):.3g}"
        )
    else:
        ci_note = f"t({main['n_points'] - 1}) quantile; propagated sds (reduced chi2 <= 1)"
    return {
        "slope": s,
        "slope_ci95": main["slope_ci95"],
        "slope_sd": s_sd,
        "n_points": main["n_points"],
        "n_excluded": len(excluded),
        "excluded": excluded,
        "chi2_reduced": main["chi2_reduced"],
        "ci_scaled": main["ci_scaled"],
        "ci_method": ci_note,
        "per_spacing": per_spacing,
        "by_curve": by_curve,
        **h_s_columns(s, s_sd, main["slope_ci95"], alpha, alpha_sd),
        "power_law": power_law_fit(x, y, sd),
    }
