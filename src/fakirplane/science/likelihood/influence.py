"""Each point's influence on its curve's theta1: how far theta1 moves when the point is left out
of the series' likelihood, in units of theta1's sd.

The change is one Newton step from the fit, at its noise levels (sigma per curve, the packing
sd): with the fit's residuals r and Jacobian J, F = sum r^2 / 2, its information H = J^T J (the
points' and penalties' rows, as the covariance), and a point's rows i (its term, and a stop
point's Jacobian and truncation pseudo-residuals), the fit without the point lies at

    v_(-i) = v + (H - a_i a_i^T)^-1 g_i,   g_i = J_i^T r_i,

a_i the point's own row of J; the inverse is a rank-one update of H^-1 (Sherman-Morrison), so
every point's change costs a few products with the one H^-1 of the fit.  The step is exact for
a model linear in its parameters; ``tests/test_influence.py`` checks it against the refit
without the point at the same noise levels, and against the full refit, whose sigma falls back
where the point had inflated it: there the step is the smaller (docs/uncertainty.md).  A
point is named when |change| > POINT_INFLUENCE_THRESHOLD_SD (docs/uncertainty.md says why that
value).

Pure: a fitted series (``likelihood.series.SeriesML``) in, arrays and tables out.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

# A single point whose omission moves its curve's theta1 by more than its sd: the curve's
# result leans on it.  On clean bench logs no point of 37 series passed 0.72 sd
# (docs/uncertainty.md, "Influence").
POINT_INFLUENCE_THRESHOLD_SD = 1.0
# How many of a curve's points above the threshold its fits row names (the largest first).
NAMED_PER_CURVE = 3


def noise_levels(fit) -> tuple[np.ndarray, np.ndarray]:
    """The fit's sigma of each sigma group and the relative packing sd of each run."""
    design = fit.design
    sigma = np.full(len(design.sigma_keys), math.nan)
    for key, (value, _dof) in fit.sigma_deg.items():
        sigma[design.sigma_of[key]] = value
    estimated = fit.packing.get("rel_sd", math.nan) if fit.packing.get("estimated") else math.nan
    return sigma, design.run_rel_sd(estimated)


def term_influence(fit) -> np.ndarray:
    """Per term of the fit's design: (theta1 without the term - theta1) / sd(theta1), theta1 its
    curve's (the bottom's theta1_inf, or the fakir plane's own); NaN where the information is
    singular or the term alone pins a parameter."""
    design = fit.design
    n = design.n_points
    out = np.full(n, math.nan)
    if not n or not fit.values.size or not np.all(np.isfinite(fit.covariance)):
        return out
    sigma, run_sd = noise_levels(fit)
    r, cols, vals = design.structured(fit.values, sigma, run_sd)
    keep = np.ones(r.size, bool)
    keep[design.pseudo_rows()] = False
    info = design.normal_equations(cols, vals, r, keep)[0]
    try:
        inverse = np.linalg.inv(info)
    except np.linalg.LinAlgError:
        return out
    p = design.n_params
    rows = design.term_rows()
    # g_i = J_i^T r_i over the term's rows; a_i its own row of J (the one in the information).
    flat_g = np.zeros(n * p)
    for k in range(rows.shape[1]):
        valid = rows[:, k] >= 0
        j = rows[valid, k]
        index = np.flatnonzero(valid)[:, None] * p + cols[j]
        flat_g += np.bincount(index.ravel(), (vals[j] * r[j][:, None]).ravel(), n * p)
    g = flat_g.reshape(n, p)
    index = np.arange(n)[:, None] * p + cols[:n]
    a = np.bincount(index.ravel(), vals[:n].ravel(), n * p).reshape(n, p)
    # Only theta1's component of each step is wanted: (H^-1 g_i)[k] = g_i . H^-1[:, k], and
    # a_i^T H^-1 g_i = (a_i^T H^-1) . g_i (H^-1 is symmetric).
    ca = a @ inverse
    leverage = np.sum(a * ca, axis=1)
    acg = np.sum(ca * g, axis=1)
    theta1 = design.columns(np.arange(n))[0]
    cg = np.sum(g * inverse[:, theta1].T, axis=1)
    sd = np.sqrt(np.diag(fit.covariance))[theta1]
    with np.errstate(divide="ignore", invalid="ignore"):
        step = cg + ca[np.arange(n), theta1] * acg / (1.0 - leverage)
        out = np.where((1.0 - leverage > 1e-9) & (sd > 0), step / sd, math.nan)
    return out


def points_influence(fit, measured: bool = True) -> dict[str, pd.Series]:
    """``term_influence`` of every point the likelihood was given, by plane, each indexed as
    its points table (``PlaneData.points``): NaN for a point of a curve left out of the fit
    (and for every point when not ``measured``).  The run ends at the tilt limit are terms but
    no points, and are not in it."""
    design = fit.design
    values = term_influence(fit) if measured else np.full(design.n_points, math.nan)
    parts = {}
    for plane in design.planes:
        curves = plane.points["curve"].to_numpy()
        h_all = plane.points["h_mm"].to_numpy(float)
        column = np.full(curves.size, math.nan)
        of_plane = design.plane_of_term == plane.plane
        for curve, ci in design.curve_index.items():
            if not design.slots[(plane.plane, curve)].fitted:
                continue
            chosen = curves == curve
            block = np.flatnonzero(of_plane & (design.curve == ci))
            own = block[: int(chosen.sum())]  # the points first, then the run ends (start)
            h = h_all[chosen]
            if own.size != h.size or not np.array_equal(design.h[own], h, equal_nan=True):
                raise RuntimeError(f"{plane.source}: the {curve} terms do not match its points")
            column[chosen] = values[own]
        parts[plane.plane] = pd.Series(column, index=plane.points.index)
    return parts


def influential_points(
    points: pd.DataFrame, column: str, threshold_sd: float = POINT_INFLUENCE_THRESHOLD_SD
) -> pd.DataFrame:
    """The rows of a points table whose |influence| exceeds the threshold, largest first (ties
    by dataset and curve)."""
    size = np.abs(points[column].to_numpy(float))
    with np.errstate(invalid="ignore"):
        above = np.flatnonzero(size > threshold_sd)
    rows = points.iloc[above]
    order = sorted(
        range(above.size),
        key=lambda i: (-size[above[i]], str(rows["dataset"].iat[i]), str(rows["curve"].iat[i])),
    )
    return rows.iloc[order]


def point_label(row) -> str:
    """A point named as a reader finds it in the logs: run and avalanche."""
    return f"run {row['run']} avalanche {row['avalanche']}"


def point_message(row, column: str) -> str:
    """The line that names an influential point (the fits job's log)."""
    return (
        f"point {row['dataset']} {point_label(row)} ({row['curve']}, {row['angle_deg']:g} deg, "
        f"h {row['h_mm']:.3g} mm) moves theta1 by {row[column]:+.2f} sd when left out"
    )


def curve_summary(fit, influence: dict, threshold_sd=POINT_INFLUENCE_THRESHOLD_SD) -> dict:
    """Per fitted (plane, curve): the largest |influence| of its points and those above the
    threshold, named as the plane's points name them ("run 3 avalanche 7 (+1.42 sd)"; at most
    NAMED_PER_CURVE, the largest first): {(plane, curve): (max_abs, names)}."""
    out = {}
    for plane in fit.design.planes:
        pts = plane.points
        curves = pts["curve"].to_numpy()
        values = influence[plane.plane].to_numpy(float)
        for curve in fit.design.curve_index:
            own = values[curves == curve]
            size = np.abs(own)
            finite = np.isfinite(size)
            top = float(size[finite].max()) if finite.any() else math.nan
            rows = np.flatnonzero(curves == curve)
            above = [
                i
                for i in np.argsort(-np.where(finite, size, -1.0), kind="stable")
                if finite[i] and size[i] > threshold_sd
            ][:NAMED_PER_CURVE]
            names = "; ".join(f"{point_label(pts.iloc[rows[i]])} ({own[i]:+.2f} sd)" for i in above)
            out[(plane.plane, curve)] = (top, names)
    return out
