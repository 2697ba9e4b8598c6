"""The fast answer of the planner: the expected Fisher information of a design, and the
precision it predicts for every parameter, the collapse slope and the critical thickness.

Expected information.  The runs of a dataset are independent pours, so the information of a
dataset is its number of runs times the expected information of one run.  That expectation is
taken over the bench's noise model by simulation: ``INFORMATION_RUNS`` runs of each dataset,
their initial thicknesses stratified over the design's h0 range as the bench pours them, each
point's information computed from its true thickness as in ``study.crlb`` (Gaussian angle
residuals, the packing-fraction error shared by the points of a run, censored points left
out), and divided by the number of runs.  The sd of a design with N runs per dataset is then
exactly sd(1 run) / sqrt(N) for every parameter of the curves.

Parameters: theta1_inf, theta2 and log lambda per (grain size, curve) on the plane without
nails, and theta1(Delta) per (fakir plane, grain size, curve), the parameters of the reported
estimator (``science.likelihood.series``).  The collapse slope is its second step: the generalised
least squares line through y = tan theta1(Delta) - tan theta1_inf against x = D d_g / Delta^2, with
the planes scattered about the line by tau, var(slope) = 1 / (x' (C_y + tau^2 I)^-1 x).  With
tau > 0 more runs cannot bring the slope's sd below tau / |x|: only more planes can.

Identified.  A quantity is reported with an sd only when the design can measure it: its
gradient must lie outside the null space of the information, each plane's curve must give at
least 2 degrees of freedom beyond its parameters (as the fits require), and the 95 % half-width
must stay below the scale the quantity is read on (the curve's span theta2 - theta1 for an
angle, a factor e for lambda, the value itself for the slope).  Otherwise it is ``identified:
false`` with the reason in words, never an infinite or invented sd.

Pure functions (the simulation is seeded): no file I/O.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from scipy import linalg

from ..domain import CURVES, forest_abscissa
from ..science import law as law_mod
from ..science.collapse.critical import crossover_thickness
from ..science.law import theta1_on_plane_deg
from ..science.stats import Z95
from ..words import plural
from .crlb import bench_points, run_information
from .design import Design, dataset_label, design_datasets

# Simulated runs per dataset behind the expected information of one run.
INFORMATION_RUNS = 32
# Degrees of freedom a plane's curve must leave beyond its own parameters (as in the fits).
MIN_DOF = 2
# Relative eigenvalue of the scaled information below which a direction is not measured.
NULL_TOL = 1e-10
LOCAL = ("theta1_deg", "theta2_deg", "log_lambda")  # per curve, in this order


@dataclass(frozen=True)
class RunInformation:
    """One dataset's expected information per run, and what a run of it yields."""

    info: np.ndarray  # 6 x 6: (theta1, theta2, log lambda) of start, then of stop
    points_per_run: Mapping  # curve -> expected exact points per run
    avalanches_per_run: float
    tilt_limit_fraction: float  # runs ending at the tilt limit with a layer at rest
    thinnest_h_over_lambda: Mapping  # curve -> the thinnest exact point's h / lambda (or nan)
    never_starts: bool  # the tilt limit lies below the plane's start theta1


def _angle_derivatives(h, curve: Mapping, law: str) -> tuple[np.ndarray, np.ndarray]:
    """d theta / d (theta1, theta2, log lambda) at thickness h (deg per deg, deg per unit log
    lambda; ``law.theta_gradient``) and h d theta/dh, which is -d theta/d log lambda: theta
    depends on h / lambda only."""
    _, *grads = law_mod.theta_gradient(
        h, curve["theta1_deg"], curve["theta2_deg"], curve["lambda_mm"], law
    )
    jac = np.column_stack([np.broadcast_to(g, np.shape(h)) for g in grads])
    return jac, -jac[:, 2]


def run_information_of(params: Mapping, seed: int, n_runs: int = INFORMATION_RUNS):
    """``RunInformation`` of one dataset (bench parameters without n_runs), by simulation."""
    from .. import bench

    p = {**params, "n_runs": int(n_runs)}
    _, _, truth = bench.simulate_dataset(p, bench.dataset_seed(seed, bench.dataset_id(p)))
    law = truth["law"]
    jac, g, var, runs = [], [], [], []
    counts, thinnest = {}, {}
    for ci, (curve, h, run, v) in enumerate(bench_points(truth)):
        c = truth["curves"][curve]
        j, gi = _angle_derivatives(h, c, law)
        block = np.zeros((h.size, 6))
        block[:, 3 * ci : 3 * ci + 3] = j
        jac.append(block)
        g.append(gi)
        var.append(v)
        runs.append(run)
        counts[curve] = h.size / n_runs
        thinnest[curve] = float(h.min() / c["lambda_mm"]) if h.size else math.nan
    rel_sd = float(p["packing_fraction_sd"]) / float(p["packing_fraction"])
    info = (
        run_information(
            np.vstack(jac), np.concatenate(g), np.concatenate(var), np.concatenate(runs), rel_sd
        )
        / n_runs
    )
    h_min = float(p["min_h_over_d"]) * float(p["grain_diameter_mm"])
    held = sum(r["h_residual_mm"] >= h_min for r in truth["runs"])
    return RunInformation(
        info=info,
        points_per_run=counts,
        avalanches_per_run=len(truth["avalanches"]["rows"]) / n_runs,
        tilt_limit_fraction=held / n_runs,
        thinnest_h_over_lambda=thinnest,
        never_starts=float(p["max_angle_deg"]) <= truth["curves"]["start"]["theta1_deg"],
    )


class InformationCache:
    """Each dataset's ``RunInformation``, simulated once per plan (candidates share datasets)."""

    def __init__(self, seed: int, n_runs: int = INFORMATION_RUNS):
        self.seed, self.n_runs, self._store = int(seed), int(n_runs), {}

    def get(self, params: Mapping) -> RunInformation:
        key = json.dumps(params, sort_keys=True, default=str)
        if key not in self._store:
            self._store[key] = run_information_of(params, self.seed, self.n_runs)
        return self._store[key]


# ------------------------------------------------------------------------- the design's matrix


@dataclass(frozen=True)
class DesignInformation:
    """The Fisher matrix of a design and the bookkeeping of its parameters and datasets."""

    design: Design
    fisher: np.ndarray
    keys: tuple  # (quantity, grain, plane or None, curve) per parameter
    datasets: tuple  # (dataset dict of design_datasets, RunInformation)

    def index(self, key) -> int:
        return self.keys.index(key)


def design_information(
    design: Design, cache: InformationCache, scale: float = 1.0
) -> DesignInformation:
    """The expected Fisher information of a design (``scale``: runs multiplied by it)."""
    return assemble(design, [(d, cache.get(d["params"])) for d in design_datasets(design)], scale)


def assemble(design: Design, datasets: list, scale: float = 1.0) -> DesignInformation:
    """The Fisher matrix of datasets [(design_datasets entry, RunInformation)]: each one's
    runs times its information per run, placed on the design's parameters."""
    keys = [
        (q, g, None, c)
        for g in design.grains_mm
        for c in CURVES
        for q in ("theta1_inf_deg", "theta2_deg", "log_lambda")
    ]
    keys += [
        ("theta1_deg", d["grain_diameter_mm"], d["plane"], c)
        for d, _ in datasets
        if d["plane"] is not None
        for c in CURVES
    ]
    index = {k: i for i, k in enumerate(keys)}
    fisher = np.zeros((len(keys), len(keys)))
    for d, ri in datasets:
        g, plane = d["grain_diameter_mm"], d["plane"]
        cols = []
        for c in CURVES:
            first = ("theta1_inf_deg", g, None, c) if plane is None else ("theta1_deg", g, plane, c)
            cols += [
                index[first],
                index[("theta2_deg", g, None, c)],
                index[("log_lambda", g, None, c)],
            ]
        fisher[np.ix_(cols, cols)] += d["runs"] * scale * ri.info
    return DesignInformation(design, fisher, tuple(keys), tuple(datasets))


class _Covariance:
    """The inverse information on the measured directions, and which gradients it can serve."""

    def __init__(self, fisher: np.ndarray):
        diag = np.diag(fisher).copy()
        self.scale = np.where(diag > 0, np.sqrt(np.maximum(diag, 0.0)), 0.0)
        safe = np.where(self.scale > 0, self.scale, 1.0)
        scaled = fisher / np.outer(safe, safe)
        self._safe = safe
        n = scaled.shape[0]
        if np.all(self.scale > 0):
            # Well conditioned (the usual design): the inverse from a Cholesky factor, with the
            # bounds lambda_min >= 1/|inv|_F and lambda_max <= |F|_F proving there is no null
            # direction; an eigendecomposition only where that proof fails.
            try:
                factor = linalg.cho_factor(scaled)
                inverse = linalg.cho_solve(factor, np.eye(n))
                if 1.0 / (np.linalg.norm(inverse) * np.linalg.norm(scaled)) > NULL_TOL:
                    self.null, self.pinv = np.zeros((n, 0)), inverse
                    return
            except linalg.LinAlgError:
                pass
        values, vectors = linalg.eigh(scaled)
        top = float(values.max()) if values.size else 0.0
        keep = values > NULL_TOL * max(top, 1e-300)
        self.null = vectors[:, ~keep]
        self.pinv = (vectors[:, keep] / values[keep]) @ vectors[:, keep].T

    def estimable(self, gradient: np.ndarray) -> bool:
        c = gradient / self._safe
        if np.any((self.scale == 0) & (gradient != 0)):
            return False
        norm = float(np.linalg.norm(c))
        return norm > 0 and float(np.linalg.norm(self.null.T @ c)) <= 1e-6 * norm

    def cov(self, gradients: np.ndarray) -> np.ndarray:
        """Covariance of the linear functions whose gradients are the rows."""
        c = gradients / self._safe
        return c @ self.pinv @ c.T


def _tan(deg):
    return math.tan(math.radians(deg))


def _dtan(deg):
    """d tan(theta) / d theta (theta in degrees)."""
    return math.radians(1.0) / math.cos(math.radians(deg)) ** 2


class _Rows:
    """The predicted sds of a design, row by row: each quantity's sd from the covariance of
    the parameters (by its gradient), or the reason it is not identified."""

    def __init__(self, cov, keys):
        self.cov, self.keys = cov, keys
        self.index = {k: i for i, k in enumerate(keys)}
        self.rows: list[dict] = []

    def unit(self, key) -> np.ndarray:
        v = np.zeros(len(self.keys))
        v[self.index[key]] = 1.0
        return v

    def add(self, quantity, g, plane, c, value, gradient, scale, problem, hint=""):
        """One quantity's row; ``scale`` = (the largest 95 % half-width that still says
        something, what that is), ``hint``: why it would be that loose, if known."""
        cov = self.cov
        ok = problem is None and cov.estimable(gradient)
        sd = math.sqrt(max(float(cov.cov(gradient[None, :])[0, 0]), 0.0)) if ok else None
        if problem is None and not ok:
            problem = hint or "the design's points carry no information on it"
        if sd is not None and not Z95 * sd < scale[0]:
            problem = f"{hint}its 95 % half-width {Z95 * sd:.3g} would exceed {scale[1]}"
            sd = None
        self.rows.append(
            {
                "quantity": quantity,
                "grain_diameter_mm": g,
                "nail_diameter_mm": None if plane is None else plane[0],
                "nail_spacing_mm": None if plane is None else plane[1],
                "curve": c,
                "prior": value,
                "sd": sd,
                "identified": sd is not None,
                "reason": problem or "",
            }
        )
        return sd


def _bottom_rows(out: _Rows, design, stats, plane_problem) -> None:
    """theta1, theta2 and lambda of each grain size's plane without nails."""
    for g in design.grains_mm:
        curves = design.priors.curves_at(g)
        for c in CURVES:
            p = curves[c]
            span = p["theta2_deg"] - p["theta1_deg"]
            angle_scale = (span, f"{span:.3g} deg, the curve's span theta2 - theta1")
            problem = plane_problem.get((g, None, c))
            thin = _thin_layer_hint(stats.get((g, None)), c)
            key = ("theta1_inf_deg", g, None, c)
            out.add("theta1_deg", g, None, c, p["theta1_deg"], out.unit(key), angle_scale, problem)
            key = ("theta2_deg", g, None, c)
            out.add(
                "theta2_deg", g, None, c, p["theta2_deg"], out.unit(key), angle_scale, problem, thin
            )
            sd_log = out.add(
                "lambda_mm",
                g,
                None,
                c,
                p["lambda_mm"],
                out.unit(("log_lambda", g, None, c)),
                (1.0, "1 in log lambda (lambda known only within a factor e)"),
                problem,
                thin,
            )
            if sd_log is not None:
                out.rows[-1]["sd"] = sd_log * p["lambda_mm"]  # read on log lambda, reported in mm


def _fakir_rows(out: _Rows, di: DesignInformation, plane_problem):
    """theta1(Delta), Delta tan theta1 and h_c of each fakir plane: also the collapse's
    abscissae, the gradients of its ordinates and their keys."""
    priors = di.design.priors
    x, y_grad, y_keys = [], [], []
    for d, _ri in di.datasets:
        g, plane = d["grain_diameter_mm"], d["plane"]
        if plane is None:
            continue
        curves = priors.curves_at(g)
        xv = forest_abscissa(plane[0], plane[1], g)
        for c in CURVES:
            p = curves[c]
            t1p = theta1_on_plane_deg(p["theta1_deg"], priors.collapse_slope * xv)
            problem = plane_problem.get((g, plane, c)) or plane_problem.get((g, None, c))
            k1, k0 = ("theta1_deg", g, plane, c), ("theta1_inf_deg", g, None, c)
            gap = p["theta2_deg"] - t1p
            gap_scale = (gap, f"{gap:.3g} deg, the gap theta2 - theta1(Delta)")
            out.add("theta1_deg", g, plane, c, t1p, out.unit(k1), gap_scale, problem)
            grad = _dtan(t1p) * out.unit(k1) - _dtan(p["theta1_deg"]) * out.unit(k0)
            dtan = _tan(t1p) - _tan(p["theta1_deg"])
            scale = (dtan, "Delta tan theta1 itself")
            if out.add("delta_tan_theta1", g, plane, c, dtan, grad, scale, problem) is not None:
                x.append(xv)
                y_grad.append(grad)
                y_keys.append((g, plane, c))
            _critical_row(out.rows, out.cov, out.index, out.keys, g, plane, c, p, t1p, xv, problem)
    return x, y_grad, y_keys


def precision(di: DesignInformation) -> dict:
    """Predicted sd of every parameter, of the collapse slope, of theta1(Delta) and h_c.

    Returns {parameters: [rows], slope: {...}, theta1_sd_max_deg, reasons: [...]} (module doc
    for the rows' ``identified`` and ``reason``).
    """
    design = di.design
    out = _Rows(_Covariance(di.fisher), di.keys)
    reasons = []
    stats = {(d["grain_diameter_mm"], d["plane"]): (d, ri) for d, ri in di.datasets}
    plane_problem = {}
    for (g, plane), (d, ri) in stats.items():
        for c in CURVES:
            plane_problem[(g, plane, c)] = _plane_problem(design, d, ri, c, plane is None)
    for (g, plane, c), reason in plane_problem.items():
        if reason:
            reasons.append(f"{dataset_label(g, plane)}, {c}: {reason}")
    _bottom_rows(out, design, stats, plane_problem)
    x, y_grad, y_keys = _fakir_rows(out, di, plane_problem)
    slope_out = _slope(out.cov, np.array(x), np.array(y_grad), design.priors, design)
    rows = out.rows
    rows.append(
        {
            "quantity": "collapse_slope",
            "grain_diameter_mm": None,
            "nail_diameter_mm": None,
            "nail_spacing_mm": None,
            "curve": "",
            "prior": design.priors.collapse_slope,
            "sd": slope_out["sd"],
            "identified": slope_out["identified"],
            "reason": slope_out["reason"],
        }
    )
    theta1 = [r for r in rows if r["quantity"] == "theta1_deg"]
    worst = max(theta1, key=lambda r: math.inf if r["sd"] is None else r["sd"], default=None)
    return {
        "parameters": rows,
        "slope": slope_out,
        "theta1_sd_max_deg": None if worst is None else worst["sd"],
        "theta1_worst": None if worst is None else _where(worst),
        "reasons": reasons,
        "collapse_planes": len(y_keys),
    }


def _where(row: Mapping) -> str:
    plane = (
        None
        if row["nail_spacing_mm"] is None
        else (row["nail_diameter_mm"], row["nail_spacing_mm"])
    )
    return f"{dataset_label(row['grain_diameter_mm'], plane)}, {row['curve']}"


# A plane whose thinnest expected layer is thicker than this many lambda has no thin layers.
THIN_H_OVER_LAMBDA = 5.0


def _thin_layer_hint(stat, curve) -> str:
    """'no thin layers ...: ' when a bottom plane's points all lie far above lambda."""
    if stat is None:
        return ""
    thinnest = stat[1].thinnest_h_over_lambda.get(curve, math.nan)
    if not thinnest > THIN_H_OVER_LAMBDA:
        return ""
    return (
        f"no thin layers (the thinnest {curve} point expected at h/lambda = {thinnest:.3g}; "
        "theta2 and lambda are set by layers a few lambda thick): "
    )


def _plane_problem(design, d, ri: RunInformation, curve, bottom) -> str | None:
    """Why one plane's curve cannot be fitted with this design, in words (None if it can)."""
    if ri.never_starts:
        theta1 = d["params"]["start"]["theta1_deg"]
        if d["plane"] is not None:
            x = forest_abscissa(d["plane"][0], d["plane"][1], d["grain_diameter_mm"])
            theta1 = theta1_on_plane_deg(theta1, design.priors.collapse_slope * x)
        return (
            f"the tilt limit {design.setup['max_angle_deg']:g} deg is below the start curve's "
            f"theta1 = {theta1:.1f} deg: no layer starts before the tilt stops"
        )
    n_params = 3 if bottom else 1
    points = ri.points_per_run[curve] * d["runs"]
    if points < n_params + MIN_DOF:
        return (
            f"about {points:.1f} {curve} points expected from "
            f"{plural(d['runs'], 'run', in_words=False)}, fewer than "
            f"the {plural(n_params, 'parameter', in_words=False)} + {MIN_DOF} degrees of "
            "freedom a fit needs: too few runs"
        )
    return None


def _critical_row(rows, cov, index, keys, g, plane, c, p, t1p, x, problem):
    """h_c of eq. (5) on one fakir plane and curve (science.collapse.critical), with its
    delta-method
    sd; ``crossover: false`` where the forest term dominates at every thickness."""

    def h_c(values):
        t1i, t2, log_lam, t1 = values
        lam = math.exp(log_lam)
        ratio = crossover_thickness(_tan(t1), _tan(t2), _tan(t1) - _tan(t1i), lam).ratio
        # lambda (R - 1), continued below R = 1 (no crossover) so that its derivative exists.
        return lam * (ratio - 1.0)

    base = np.array([p["theta1_deg"], p["theta2_deg"], math.log(p["lambda_mm"]), t1p])
    value = h_c(base)
    params = [
        ("theta1_inf_deg", g, None, c),
        ("theta2_deg", g, None, c),
        ("log_lambda", g, None, c),
        ("theta1_deg", g, plane, c),
    ]
    gradient = np.zeros(len(keys))
    for k, (key, step) in enumerate(zip(params, (1e-5, 1e-5, 1e-6, 1e-5), strict=True)):
        up, down = base.copy(), base.copy()
        up[k] += step
        down[k] -= step
        gradient[index[key]] = (h_c(up) - h_c(down)) / (2 * step)
    crossover = value > 0
    ok = crossover and problem is None and cov.estimable(gradient)
    sd = math.sqrt(max(float(cov.cov(gradient[None, :])[0, 0]), 0.0)) if ok else None
    reason = problem or (
        ""
        if crossover
        else "no crossover: the forest term exceeds the bottom "
        "term at every thickness ((tan theta2 - tan theta1(Delta)) / "
        "Delta tan theta1 <= 1)"
    )
    if crossover and sd is not None and not Z95 * sd < value:
        reason, sd = f"its 95 % half-width {Z95 * sd:.3g} mm would exceed h_c itself", None
    rows.append(
        {
            "quantity": "h_c_mm",
            "grain_diameter_mm": g,
            "nail_diameter_mm": plane[0],
            "nail_spacing_mm": plane[1],
            "curve": c,
            "prior": value if crossover else None,
            "sd": sd,
            "identified": sd is not None,
            "reason": reason,
            "crossover": bool(crossover),
        }
    )


def _slope(cov: _Covariance, x, y_grad, priors, design) -> dict:
    """The collapse slope's predicted sd (GLS with the planes' scatter tau), the sd it would
    have with the planes exactly on the line, and its floor as runs grow without end."""
    tau = priors.tau
    out = {
        "value": priors.collapse_slope,
        "tau": tau,
        "sd": None,
        "sd_tau0": None,
        "floor_sd": None,
        "identified": False,
        "reason": "",
        "x": list(map(float, x)),
    }
    if not design.planes:
        out["reason"] = "no plane with nails: the design has no collapse"
        return out
    if x.size == 0:
        out["reason"] = "no fakir plane's Delta tan theta1 is identified (see the planes)"
        return out
    c_y = cov.cov(y_grad)
    out["floor_sd"] = tau / float(np.linalg.norm(x)) if tau > 0 else 0.0
    out["sd_tau0"] = gls_slope_sd(x, c_y, 0.0)
    sd = gls_slope_sd(x, c_y, tau)
    if not Z95 * sd < priors.collapse_slope:
        out["reason"] = f"its 95 % half-width {Z95 * sd:.3g} would exceed the slope itself"
        return out
    out.update(sd=sd, identified=True, c_y=c_y)
    return out


def gls_slope_sd(x, c_y, tau: float) -> float:
    """sd of the GLS slope through the origin, var = 1 / (x' (C_y + tau^2 I)^-1 x)."""
    m = np.asarray(c_y, float) + tau**2 * np.eye(len(x))
    return math.sqrt(1.0 / float(x @ np.linalg.solve(m, x)))
