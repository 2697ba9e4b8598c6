"""The collapse of the fakir planes' theta1 onto D d_g / Delta^2 (Fig. 6), by generalised least
squares with the planes' scatter about the line.

Model (eq. 3 of the paper, with the planes scattered about it): for plane p and curve c,

    y_pc = tan theta1_pc(Delta) - tan theta1_inf,c = slope x_p + u_pc + e_pc,

x_p = D d_g / Delta^2, e the first stage's error (covariance ``cov`` from the likelihood of each
series: start and stop of a plane correlated through the runs they share, the planes of a grain
size through their shared bottom), and u_p = (u_p,start, u_p,stop) the plane's offset from the
line, u_p ~ N(0, tau^2 [[1, rho], [rho, 1]]) independently between planes.  ``structure`` says
what is estimated:

- "independent": rho = 0, tau by REML (every curve its own offset);
- "shared": rho = 1, tau by REML (one offset per plane, shared by its curves: a forest lifts both
  curves of its plane together);
- "correlated": tau and rho by REML (rho on [-1, 1]).

The slope is the GLS estimate at the REML (tau, rho).  With fewer than MIN_PLANES_FOR_SCATTER
planes the scatter cannot be told from the line: tau is taken as 0 and the interval is normal,
and the result says so (``scatter_estimated``).  Its interval (``interval``):

- "wald": slope +- 1.96 sd, sd^2 = 1 / (x' M^-1 x), M = cov + Sigma_tau;
- "hksj": the Hartung-Knapp-Sidik-Jonkman adjustment of random-effects meta-regression, sd^2
  scaled by q = r' M^-1 r / (n - 1) and a t quantile with k - 1 degrees of freedom, k the number
  of planes (the independent units when curves share offsets);
- "profile": the slopes whose maximum-likelihood profile over (slope, tau), rho held at its REML
  value, lies within half the 95 % chi-square(1) quantile of its maximum.

Which structure and interval the pipeline reports, and why, is measured by the estimator study
(results/benchmarks/collapse_estimators.csv) on several designs.

Pure functions: data in, a dict out.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import optimize

from ...domain import MIN_PLANES_FOR_SCATTER
from ...words import plural
from ..stats import Z95, t_quantile

STRUCTURES = ("independent", "shared", "correlated")
# Below MIN_PLANES_FOR_SCATTER planes (domain.py) their scatter about the line is not
# estimated: tau is taken as 0 and the interval is normal (the results say so).
INTERVALS = ("wald", "hksj", "profile")
CHI2_1_95 = 3.841458820694124
# The grid of log tau^2 (about the median first-stage variance) on which REML is bracketed.
_LOG_TAU2_GRID = np.linspace(-12.0, 8.0, 41)
_RHO_GRID = np.linspace(-1.0, 1.0, 11)


def stack_inputs(parts) -> tuple:
    """The collapse's inputs of several independent series, (keys, x, y, cov) each, as one:
    the keys and values in order, cov block-diagonal."""
    parts = [p for p in parts if len(p[0])]
    if not parts:
        return [], np.zeros(0), np.zeros(0), np.zeros((0, 0))
    from scipy.linalg import block_diag

    keys = [tuple(k) for p in parts for k in p[0]]
    x = np.concatenate([np.asarray(p[1], float) for p in parts])
    y = np.concatenate([np.asarray(p[2], float) for p in parts])
    cov = block_diag(*[np.asarray(p[3], float).reshape(len(p[0]), len(p[0])) for p in parts])
    return keys, x, y, cov


def _same_plane(planes) -> np.ndarray:
    """B[i, j] = 1 where points i != j belong to one plane."""
    labels = np.asarray(planes, dtype=object)
    b = (labels[:, None] == labels[None, :]).astype(float)
    np.fill_diagonal(b, 0.0)
    return b


class _Model:
    """The GLS pieces as functions of (tau^2, rho), vectorised over tau^2.

    With cov = L L^T and, for each rho, L^-1 (I + rho B) L^-T = U diag(k) U^T, the matrix
    M = cov + tau^2 (I + rho B) is L U diag(1 + tau^2 k) U^T L^T: every quadratic form and
    log-determinant at any tau^2 is a sum over the n eigenvalues."""

    def __init__(self, x, y, cov, same):
        self.n, self.same = y.size, same
        jitter = 0.0
        for _ in range(6):
            try:
                chol = np.linalg.cholesky(cov + jitter * np.eye(self.n))
                break
            except np.linalg.LinAlgError:
                jitter = max(jitter * 100.0, 1e-12 * float(np.trace(cov)) / max(self.n, 1))
        else:
            raise np.linalg.LinAlgError("the first stage's covariance is not positive definite")
        self.chol = chol
        self.xw = np.linalg.solve(chol, x)
        self.yw = np.linalg.solve(chol, y)
        self.logdet_cov = 2.0 * float(np.sum(np.log(np.diag(chol))))
        self._basis: dict[float, tuple] = {}

    def basis(self, rho: float):
        rho = float(rho)
        if rho not in self._basis:
            a = np.eye(self.n) + rho * self.same
            li = np.linalg.solve(self.chol, a)
            k, u = np.linalg.eigh(np.linalg.solve(self.chol, li.T).T)
            self._basis[rho] = (np.clip(k, 0.0, None), u.T @ self.xw, u.T @ self.yw)
        return self._basis[rho]

    def sums(self, tau2, rho):
        """(x' M^-1 x, x' M^-1 y, y' M^-1 y, log|M|) at each tau^2."""
        k, xt, yt = self.basis(rho)
        t = np.asarray(tau2, float)[..., None]
        w = 1.0 / (1.0 + t * k)
        logdet = self.logdet_cov + np.sum(np.log1p(t * k), axis=-1)
        return (
            np.sum(w * xt * xt, axis=-1),
            np.sum(w * xt * yt, axis=-1),
            np.sum(w * yt * yt, axis=-1),
            logdet,
        )

    def gls(self, tau2, rho):
        """(slope, x' M^-1 x, r' M^-1 r, log|M|) at one tau^2."""
        xmx, xmy, ymy, logdet = (float(v) for v in self.sums(tau2, rho))
        slope = xmy / xmx
        return slope, xmx, ymy - xmy * slope, logdet

    def reml(self, tau2, rho):
        """-log L_REML up to a constant, at each tau^2."""
        xmx, xmy, ymy, logdet = self.sums(tau2, rho)
        return 0.5 * (logdet + np.log(xmx) + ymy - xmy * xmy / xmx)

    def ml_at(self, slope, tau2, rho):
        """-log L_ML at a given slope, up to a constant, at each tau^2."""
        xmx, xmy, ymy, logdet = self.sums(tau2, rho)
        return 0.5 * (logdet + ymy - 2.0 * slope * xmy + slope * slope * xmx)


def _refine(objective, grid: np.ndarray, levels: int = 3) -> tuple[float, float]:
    """(argument, value) of the minimum of a vectorised objective: its grid, then finer grids
    about the best point (each 20 times finer), the last step a parabola through three points."""
    values = np.asarray(objective(grid), float)
    for _ in range(levels):
        best = int(np.argmin(values))
        lo, hi = grid[max(best - 1, 0)], grid[min(best + 1, grid.size - 1)]
        grid = np.linspace(lo, hi, 41)
        values = np.asarray(objective(grid), float)
    best = int(np.argmin(values))
    if 0 < best < grid.size - 1:
        (x0, x1, _), (f0, f1, f2) = grid[best - 1 : best + 2], values[best - 1 : best + 2]
        den = f0 - 2.0 * f1 + f2
        if den > 0:
            x = x1 + 0.5 * (x1 - x0) * (f0 - f2) / den
            fx = float(np.asarray(objective(np.array([x])), float)[0])
            if fx < values[best]:
                return float(x), fx
    return float(grid[best]), float(values[best])


def _minimise_tau(objective, scale: float):
    """(tau^2, value) minimising objective(tau^2) over tau^2 >= 0, tau = 0 included; the
    objective takes an array of tau^2."""
    at_zero = float(objective(np.zeros(1))[0])
    log_t, value = _refine(lambda t: objective(np.exp(t)), math.log(scale) + _LOG_TAU2_GRID)
    if value < at_zero:
        return math.exp(log_t), value
    return 0.0, at_zero


def _fit_variance(objective2, structure: str, scale: float):
    """(tau^2, rho, value) minimising objective2(tau^2, rho) for the structure: rho fixed, or
    from the best point of a grid over rho in [-1, 1], refined jointly in (log tau^2, rho)."""
    if structure != "correlated":
        rho = 0.0 if structure == "independent" else 1.0
        tau2, value = _minimise_tau(lambda t2: objective2(t2, rho), scale)
        return tau2, rho, value
    at_zero = float(objective2(np.zeros(1), 0.0)[0])
    grid = math.log(scale) + _LOG_TAU2_GRID
    best = (math.inf, 0.0, 0.0)
    for rho in _RHO_GRID:
        values = np.asarray(objective2(np.exp(grid), float(rho)), float)
        i = int(np.argmin(values))
        if values[i] < best[0]:
            best = (float(values[i]), float(grid[i]), float(rho))
    if not best[0] < at_zero:
        return 0.0, 0.0, at_zero  # rho means nothing without scatter

    def f(v):
        return float(np.asarray(objective2(np.array([math.exp(v[0])]), float(v[1])), float)[0])

    opt = optimize.minimize(
        f,
        np.array(best[1:]),
        method="L-BFGS-B",
        bounds=[(grid[0], grid[-1]), (-1.0, 1.0)],
    )
    log_t, rho, value = float(opt.x[0]), float(opt.x[1]), float(opt.fun)
    if not value < best[0]:
        value, log_t, rho = best
    if not value < at_zero:
        return 0.0, 0.0, at_zero
    return math.exp(log_t), rho, value


def _profile_interval(model: _Model, slope: float, sd: float, rho: float, scale: float):
    """The slopes whose ML profile over (slope, tau), rho held at its REML value, lies within
    CHI2_1_95 / 2 of its minimum."""

    def profile(b):
        return _minimise_tau(lambda t2: model.ml_at(b, t2, rho), scale)[1]

    opt = optimize.minimize_scalar(profile, bracket=(slope - sd, slope + sd))
    ml_slope, ml_best = float(opt.x), float(opt.fun)

    def excess(b):
        return profile(b) - ml_best - 0.5 * CHI2_1_95

    ends = []
    for sign in (-1.0, 1.0):
        step, b = 2.0 * sd, ml_slope
        for _ in range(40):
            if excess(b + sign * step) > 0:
                break
            b += sign * step
            step *= 1.5
        else:
            ends.append(sign * math.inf)
            continue
        lo, hi = sorted((b, b + sign * step))
        ends.append(optimize.brentq(excess, lo, hi, xtol=1e-9 * max(1.0, abs(slope))))
    return ends[0], ends[1]


def collapse_gls(
    x, y, cov, planes=None, structure: str = "correlated", interval: str = "hksj"
) -> dict:
    """The collapse slope of y = slope x + u + e with the planes' scatter u (module doc).

    ``planes``: the plane of each point (its start and stop points share it); None: every point
    its own plane.  Returns the slope, its sd and 95 % interval, tau and rho with tau's REML
    profile interval, the reduced chi-square against the first stage's errors alone, and the
    counts.
    """
    return collapse_gls_intervals(x, y, cov, planes, structure, (interval,))[interval]


def collapse_gls_intervals(
    x, y, cov, planes=None, structure: str = "correlated", intervals=INTERVALS
) -> dict[str, dict]:
    """``collapse_gls`` for each of ``intervals`` on one fit of the structure's scatter (the
    slope, tau and rho do not depend on the interval): {interval: result}."""
    if structure not in STRUCTURES:
        raise ValueError(f"unknown structure {structure!r}; expected one of {STRUCTURES}")
    for interval in intervals:
        if interval not in INTERVALS:
            raise ValueError(f"unknown interval {interval!r}; expected one of {INTERVALS}")
    x, y, cov = np.asarray(x, float), np.asarray(y, float), np.asarray(cov, float)
    planes = list(range(y.size)) if planes is None else list(planes)
    n, k = y.size, len(set(planes))
    if n == 0:
        return {interval: _empty(structure, interval) for interval in intervals}
    model = _Model(x, y, cov, _same_plane(planes))
    scale = float(np.median(np.diag(cov))) if np.all(np.isfinite(np.diag(cov))) else 1.0
    scale = scale if scale > 0 else 1.0
    scatter_estimated = k >= MIN_PLANES_FOR_SCATTER
    if scatter_estimated:
        tau2, rho, best = _fit_variance(model.reml, structure, scale)
    else:
        tau2, rho = 0.0, 0.0
        best = float(model.reml(np.zeros(1), 0.0)[0])
    slope, xmx, rmr, _ = model.gls(tau2, rho)
    sd = math.sqrt(1.0 / xmx)
    q = rmr / (n - 1) if n > 1 else math.nan
    tau_ci = _tau_interval(model, tau2, rho, best, scale) if scatter_estimated else [0.0, math.nan]
    chi2 = model.gls(0.0, 0.0)[2]
    out = {}
    for asked in intervals:
        # Too few planes to tell their scatter from the line: none is assumed, and said.
        interval = asked if scatter_estimated else "wald"
        if interval == "wald":
            half = Z95 * sd
            ci = [slope - half, slope + half]
            reported_sd = sd
        elif interval == "hksj":
            reported_sd = sd * math.sqrt(q) if n > 1 else math.nan
            half = t_quantile(k - 1) * reported_sd if k > 1 else math.nan
            ci = [slope - half, slope + half]
        else:
            ci = list(_profile_interval(model, slope, sd, rho, scale))
            reported_sd = (ci[1] - ci[0]) / (2 * Z95) if all(map(math.isfinite, ci)) else math.nan
        out[asked] = {
            "slope": slope,
            "slope_sd": reported_sd,
            "slope_ci95": ci,
            "slope_sd_gls": sd,
            "hksj_scale": q,
            "tau": math.sqrt(tau2),
            "tau_ci95": list(tau_ci),
            "rho": rho,
            "chi2_reduced": chi2 / (n - 1) if n > 1 else math.nan,
            "n_points": int(n),
            "n_planes": int(k),
            "structure": structure,
            "interval": interval,
            "scatter_estimated": bool(scatter_estimated),
        }
    return out


def _tau_interval(model: _Model, tau2: float, rho: float, best: float, scale: float):
    """tau's 95 % REML profile interval at the fitted rho (0 as its lower end when tau = 0 lies
    within it)."""
    level = best + 0.5 * CHI2_1_95

    def excess(log_tau2):
        return float(model.reml(np.array([math.exp(log_tau2)]), rho)[0]) - level

    grid = math.log(scale) + _LOG_TAU2_GRID
    centre = math.log(tau2) if tau2 > 0 else grid[0]
    values = np.asarray(model.reml(np.exp(grid), rho), float) - level
    lo = 0.0
    if tau2 > 0 and float(model.reml(np.zeros(1), rho)[0]) > level:
        below = grid[(grid < centre) & (values > 0)]
        if below.size:
            lo = math.exp(optimize.brentq(excess, below[-1], centre, xtol=1e-10) / 2)
    above = grid[(grid > centre) & (values > 0)]
    hi = (
        math.exp(optimize.brentq(excess, centre, above[0], xtol=1e-10) / 2)
        if above.size
        else math.nan
    )
    return [lo, hi]


def _empty(structure: str, interval: str) -> dict:
    nan = math.nan
    return {
        "slope": nan,
        "slope_sd": nan,
        "slope_ci95": [nan, nan],
        "slope_sd_gls": nan,
        "hksj_scale": nan,
        "tau": nan,
        "tau_ci95": [nan, nan],
        "rho": nan,
        "chi2_reduced": nan,
        "n_points": 0,
        "n_planes": 0,
        "structure": structure,
        "interval": interval,
        "scatter_estimated": False,
    }


NOT_FINITE = (
    "its collapse input is not finite (delta tan theta1, its abscissa or its covariance with the "
    "series' other curves): the fit of its series did not converge to a finite optimum"
)


def _point_key(row) -> tuple[str, str]:
    """A collapse point's (dataset, curve), as its table row and the collapse inputs name it."""
    return str(row["dataset"]), str(row["curve"])


def finite_inputs(rows, x, y, cov):
    """The collapse rows (index into x, y, cov; row) whose abscissa, ordinate and covariance
    with every other row taken are finite: a series whose fit diverged gives NaN or infinite
    entries, which no GLS can take (its eigen-decomposition does not converge)."""
    kept = [(i, r) for i, r in rows if math.isfinite(x[i]) and math.isfinite(y[i])]
    while kept:
        m = np.array([i for i, _ in kept], dtype=int)
        bad = np.sum(~np.isfinite(cov[np.ix_(m, m)]), axis=1)
        if not bad.any():
            break
        # the row with the most non-finite entries first: a good row is not dropped for its
        # covariance with a bad one
        del kept[int(np.argmax(bad))]
    return kept


# The structure and interval the pipeline reports (chosen by the estimator study:
# docs/uncertainty.md).
REPORTED_STRUCTURE = "correlated"
REPORTED_INTERVAL = "hksj"


def collapse_summary_gls(
    keys,
    x,
    y,
    cov,
    points,
    alpha: float = 5.0,
    alpha_sd: float = 1.0,
    structure: str = REPORTED_STRUCTURE,
    interval: str = REPORTED_INTERVAL,
    influence: bool = True,
) -> dict:
    """The reported collapse (results/collapse.json): the slope of the likelihood's fakir planes
    against D d_g / Delta^2 by GLS with their scatter (``collapse_gls``), the per-spacing slopes
    against d_g and the per-curve slopes by the same model, and h_s / d_g = slope / alpha.

    ``keys``, ``x``, ``y``, ``cov``: the likelihood's collapse inputs (every fitted fakir curve);
    ``points``: the collapse points table (``contracts.COLLAPSE_POINTS``), whose ``identified``
    rows enter, joined on (dataset, curve), and whose spacings and grain sizes group them;
    ``influence``: each plane's leave-one-out change of the slope (``collapse.influence``), or
    none (the study, which does not score it).
    """
    from .weighted_line import excluded_points, h_s_columns, power_law_fit

    index = {(str(k[0]), str(k[1])): i for i, k in enumerate(keys)}
    use = points[points["identified"].astype(bool)] if "identified" in points else points
    rows = [(index[_point_key(r)], r) for r in use.to_dict("records") if _point_key(r) in index]
    x, y, cov = np.asarray(x, float), np.asarray(y, float), np.asarray(cov, float)
    offered = {_point_key(r) for _, r in rows}
    rows = finite_inputs(rows, x, y, cov)
    sel = np.array([i for i, _ in rows], dtype=int)
    taken = {_point_key(r) for _, r in rows}
    excluded = excluded_points(
        points,
        [_point_key(r) in taken for r in points.to_dict("records")],
        lambda r: (
            NOT_FINITE
            if _point_key(r) in offered
            else "the likelihood of its series gave no collapse input for it"
        ),
    )

    def fit(members, abscissa):
        m = np.array([i for i, _ in members], dtype=int)
        planes = [str(r["dataset"]) for _, r in members]
        return collapse_gls(
            abscissa,
            y[m],
            cov[np.ix_(m, m)],
            planes=planes,
            structure=structure,
            interval=interval,
        )

    main = fit(rows, x[sel])
    per_spacing = _per_spacing(rows, fit, main["slope"])
    by_curve = {}
    for curve in sorted({str(r["curve"]) for _, r in rows}):
        members = [(i, r) for i, r in rows if str(r["curve"]) == curve]
        f = fit(members, x[[i for i, _ in members]])
        by_curve[curve] = {
            "slope": f["slope"],
            "slope_ci95": f["slope_ci95"],
            "n_points": f["n_points"],
        }
    s, s_sd = main["slope"], main["slope_sd"]
    sd_points = np.sqrt(np.diag(cov))[sel] if sel.size else np.zeros(0)
    return {
        **main,
        "estimator": "likelihood",
        "n_excluded": len(excluded),
        "excluded": excluded,
        **_plane_influence(
            main,
            x[sel],
            y[sel],
            cov[np.ix_(sel, sel)],
            rows if influence else [],
            structure,
            interval,
        ),
        "ci_method": _ci_note(main),
        "per_spacing": per_spacing,
        "by_curve": by_curve,
        **h_s_columns(s, s_sd, main["slope_ci95"], alpha, alpha_sd),
        "power_law": power_law_fit(x[sel], y[sel], sd_points),
    }


def _per_spacing(rows, fit, collapse_slope: float) -> list[dict]:
    """The slope of Delta tan(theta1) against d_g for each lattice (Fig. 5), by the same model
    (``fit``: the collapse's GLS on a subset of its rows and an abscissa)."""
    out = []
    geometry = sorted(
        {(float(r["nail_spacing_mm"]), float(r["nail_diameter_mm"])) for _, r in rows}
    )
    for spacing, diameter in geometry:
        members = [
            (i, r)
            for i, r in rows
            if float(r["nail_spacing_mm"]) == spacing and float(r["nail_diameter_mm"]) == diameter
        ]
        f = fit(members, np.array([float(r["grain_diameter_mm"]) for _, r in members]))
        out.append(
            {
                "nail_spacing_mm": spacing,
                "nail_diameter_mm": diameter,
                "slope_per_mm": f["slope"],
                "slope_ci95": f["slope_ci95"],
                "slope_sd_per_mm": f["slope_sd"],
                "n_points": f["n_points"],
                "tau": f["tau"],
                # What the collapse slope predicts for this lattice: slope * D / Delta^2.
                "slope_from_collapse_per_mm": collapse_slope * diameter / spacing**2,
            }
        )
    return out


def _plane_influence(main, x, y, cov, rows, structure, interval) -> dict:
    """Each plane's leave-one-out change of the slope (``collapse.influence``), by the same
    structure and interval as the reported fit, and the planes above its threshold."""
    from .influence import (
        PLANE_INFLUENCE_THRESHOLD_SD,
        influential_planes,
        leave_one_plane_out,
    )

    def refit(x_, y_, cov_, planes):
        return collapse_gls(x_, y_, cov_, planes, structure=structure, interval=interval)

    planes = [str(r["dataset"]) for _, r in rows]
    entries = leave_one_plane_out(refit, x, y, cov, planes, full=main) if rows else []
    return {
        "plane_influence_threshold_sd": PLANE_INFLUENCE_THRESHOLD_SD,
        "leave_one_plane_out": entries,
        "influential_planes": [e["dataset"] for e in influential_planes(entries)],
    }


def _ci_note(fit: dict) -> str:
    if not fit.get("scatter_estimated", True):
        return (
            "GLS with the first stage's covariance alone: "
            f"{plural(fit['n_planes'], 'plane', in_words=False)}, fewer than "
            f"{MIN_PLANES_FOR_SCATTER}, cannot tell their scatter about the line, which is taken "
            "as 0 (the interval holds only if the planes lie on the line); normal"
        )
    what = {
        "independent": "each curve its own offset",
        "shared": "one offset per plane, shared by its curves",
        "correlated": f"offsets of a plane's curves correlated, rho = {fit['rho']:.3g}",
    }[fit["structure"]]
    if fit["interval"] == "hksj":
        return (
            f"GLS with the planes' scatter (tau = {fit['tau']:.3g}, {what}; REML); "
            f"Hartung-Knapp-Sidik-Jonkman: t({fit['n_planes'] - 1}) quantile, sd scaled by "
            f"sqrt(q) = {math.sqrt(fit['hksj_scale']):.3g}"
        )
    if fit["interval"] == "wald":
        return f"GLS with the planes' scatter (tau = {fit['tau']:.3g}, {what}; REML); normal"
    return f"GLS with the planes' scatter (tau = {fit['tau']:.3g}, {what}); ML profile"
