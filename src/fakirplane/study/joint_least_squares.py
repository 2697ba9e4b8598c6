"""One least-squares fit over every point of every dataset, the collapse slope a parameter."""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import NamedTuple

import numpy as np

from ..domain import Catalog, forest_abscissa
from ..errors import InputError, Problem
from ..science import law as law_mod
from ..science.curves.fits import fit_bottom, fit_fakir
from ..science.curves.least_squares import (
    ANGLE_MAX_DEG,
    INVALID_RESIDUAL_DEG,
    FitParameter,
    FitParameters,
    information_criteria,
    least_squares,
)
from ..science.stats import t_quantile


class Part(NamedTuple):
    """One plane's points of one curve: whether it is a fakir plane (the catalog's word), its
    forest abscissa x = D d_g / Delta^2, angles (deg) and thicknesses (mm)."""

    fakir: bool
    x: float
    angle_deg: np.ndarray
    h_mm: np.ndarray


def joint_fit(
    catalog: Catalog, points: Mapping, law: str = "hyperbolic", curves=("start", "stop")
) -> dict:
    """One least-squares fit over every point of every dataset.

    Parameters: theta1_inf, theta2 and lambda per (grain size, curve), shared by the planes of
    one series of the catalog (a bottom group and the fakir groups it is the reference of), and
    one slope: tan(theta1(Delta)) = tan(theta1_inf) + slope * D d_g / Delta^2.  ``points``:
    {dataset id: points table} of the catalog's datasets.  Starting values come from the
    two-stage procedure.  Returns the slope with its 95% CI (t, residual scale) and a per-group
    table.
    """
    law_mod._check_law(law)
    groups = _points_by_series_and_curve(catalog, points, curves)
    _require_bottom_planes(groups)
    keys = sorted(groups)
    params, slope0 = _two_stage_start(groups, keys, law)

    def resid(p):
        return _joint_residuals_deg(p.values_by_name(), groups, keys, law)

    res = least_squares(resid, params)
    n, k = res.n_points, res.n_free
    aic, bic = information_criteria(res)
    q = t_quantile(n - k)
    reasons = [] if res.converged else [f"least squares did not converge: {res.message}"]
    slope_ci, slope_sd = _t_interval(res, "slope", q)
    if not np.all(np.isfinite(slope_ci)):
        reasons.append("slope has no finite confidence interval")
    return {
        "law": law,
        "slope": float(res.params["slope"].value),
        "slope_ci95": [float(v) for v in slope_ci],
        "slope_sd": float(slope_sd),
        "slope_two_stage_start": slope0,
        "n_points": int(n),
        "n_params": int(k),
        "n_datasets": len(points),
        "chisqr": float(res.sum_of_squares),
        "aic": float(aic),
        "bic": float(bic),
        "residual_sd_deg": float(math.sqrt(res.sum_of_squares / (n - k))) if n > k else math.nan,
        "identified": not reasons,
        "reasons": reasons,
        "groups": _group_table(res, keys, q),
    }


def _points_by_series_and_curve(catalog: Catalog, points: Mapping, curves) -> dict:
    """The points of every plane, keyed by (grain size in mm, curve): a list of ``Part`` per
    dataset, in the order of the dataset ids.

    The planes of one series of the catalog share its key (its bottom group's grain size), so
    that they share its theta1_inf, theta2 and lambda.
    """
    unknown = sorted(set(points) - set(catalog.entries))
    if unknown:
        raise InputError(
            [
                Problem(
                    "points", f"dataset '{did}' is not in the catalog", "fit the catalog's datasets"
                )
                for did in unknown
            ],
            title="points and catalog disagree",
        )
    groups = {}  # (grain of the series, curve) -> [Part]
    for did in sorted(points):
        entry = catalog.entries[did]
        group = catalog.group_of(did)
        bottom = catalog.series[catalog.series_of(group)][0]
        key = catalog.group_entry(bottom).grain_diameter_mm
        meta = entry.metadata
        x = forest_abscissa(
            meta.get("nail_diameter_mm"), meta.get("nail_spacing_mm"), entry.grain_diameter_mm
        )
        pts = points[did]
        for curve in curves:
            sel = pts[pts["curve"] == curve]
            if len(sel):
                groups.setdefault((key, curve), []).append(
                    Part(
                        catalog.is_fakir_group(group),
                        x,
                        sel["angle_deg"].to_numpy(float),
                        sel["h_mm"].to_numpy(float),
                    )
                )
    return groups


def _require_bottom_planes(groups: dict) -> None:
    """Refuse a (grain size, curve) without a plane without nails: theta1_inf is measured there."""
    missing = [
        f"d_g = {k[0]:g} mm, {k[1]}" for k, parts in groups.items() if all(p.fakir for p in parts)
    ]
    if missing:
        raise InputError(
            [
                Problem(
                    file="datasets",
                    message="no plane without nails for " + "; ".join(missing),
                    fix="add the bottom dataset of each grain size",
                )
            ],
            title="missing bottom reference",
        )


def _two_stage_start(groups: dict, keys: list, law: str) -> tuple[FitParameters, float]:
    """The fit's parameters at the two-stage values, and the slope they start from.

    Each group's theta1_inf, theta2 and lambda start at its bottom fit; the slope starts at the
    least-squares line through the origin of the fakir planes' tan theta1 - tan theta1_inf
    against x, each fakir theta1 fitted with the bottom's theta2 and lambda held.  Without any
    fakir plane the slope is fixed at 0.
    """
    params = FitParameters()

    def add(name, value, lower=-math.inf, upper=math.inf, fitted=True):
        params[name] = FitParameter(name, float(value), float(lower), float(upper), bool(fitted))

    xs, ys = [], []
    for gi, key in enumerate(keys):
        parts = groups[key]
        bottom = [p for p in parts if not p.fakir]
        a = np.concatenate([p.angle_deg for p in bottom])
        h = np.concatenate([p.h_mm for p in bottom])
        b = fit_bottom(a, h, law=law)
        t1inf = math.tan(math.radians(b.values["theta1_deg"]))
        for fakir, x, ang, hh in parts:
            if fakir:
                fk = fit_fakir(ang, hh, b.values["theta2_deg"], b.values["lambda_mm"], law=law)
                xs.append(x)
                ys.append(math.tan(math.radians(fk.values["theta1_deg"])) - t1inf)
        add(f"t1_{gi}", b.values["theta1_deg"], 0.0, ANGLE_MAX_DEG)
        add(f"t2_{gi}", b.values["theta2_deg"], 0.0, ANGLE_MAX_DEG)
        # lambda is fitted through its log: positive, and as well scaled at 0.1 mm as at 10 mm
        add(f"ll_{gi}", math.log(b.values["lambda_mm"]), math.log(1e-6), math.log(1e6))
    xs, ys = np.asarray(xs), np.asarray(ys)
    slope0 = float(np.sum(xs * ys) / np.sum(xs * xs)) if xs.size else 0.0
    add("slope", slope0, fitted=bool(xs.size))
    return params, slope0


def _joint_residuals_deg(v: dict, groups: dict, keys: list, law: str) -> np.ndarray:
    """Data - model angles (deg) of every point at the parameter values v, plane after plane;
    a non-finite residual is replaced by INVALID_RESIDUAL_DEG so the solver backs away."""
    out = []
    for gi, key in enumerate(keys):
        for _, x, ang, hh in groups[key]:
            t1 = law_mod.theta1_on_plane_deg(v[f"t1_{gi}"], v["slope"] * x)
            model = law_mod.theta_from_h(hh, t1, v[f"t2_{gi}"], math.exp(v[f"ll_{gi}"]), law)
            out.append(ang - model)
    r = np.concatenate(out)
    return np.where(np.isfinite(r), r, INVALID_RESIDUAL_DEG)


def _t_interval(res, name: str, q: float, transform=lambda v: v) -> tuple[list, float]:
    """A parameter's interval value +- q sd (transformed, e.g. exp for a log lambda) and its sd;
    NaNs when the fit gives it no finite sd."""
    p = res.params[name]
    if p.se is None or not np.isfinite(p.se):
        return [math.nan, math.nan], math.nan
    return [transform(p.value - q * p.se), transform(p.value + q * p.se)], p.se


def _group_table(res, keys: list, q: float) -> list[dict]:
    """theta1_inf, theta2 and lambda of every (grain size, curve), with their 95% intervals."""
    table = []
    for gi, (d, curve) in enumerate(keys):
        row = {"grain_diameter_mm": d, "curve": curve}
        for pre, name, tr in (
            ("t1", "theta1_inf_deg", None),
            ("t2", "theta2_deg", None),
            ("ll", "lambda_mm", math.exp),
        ):
            tr = tr or (lambda v: v)
            c, _ = _t_interval(res, f"{pre}_{gi}", q, tr)
            row[name] = tr(res.params[f"{pre}_{gi}"].value)
            row[name.replace("_deg", "_lo_deg").replace("_mm", "_lo_mm")] = c[0]
            row[name.replace("_deg", "_hi_deg").replace("_mm", "_hi_mm")] = c[1]
        table.append(row)
    return table
