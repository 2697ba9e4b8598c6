"""The packing fraction's error shared by every point of a run, in a least-squares curve fit
(``science.curves.fits``, module doc): its linearised covariance, and the intervals widened by
it."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .. import law as law_mod
from ..stats import Z95
from .inputs import FitInput
from .least_squares import INTERNAL, point_values

# Relative step of log h for the angle's sensitivity to a run-level thickness error.
_LOG_H_STEP = 1e-6


def angle_sensitivity_to_log_h(values: dict, h, law) -> np.ndarray:
    """g_i = d theta / d log h at each point (degrees)."""
    args = (values["theta1_deg"], values["theta2_deg"], values["lambda_mm"], law)
    up = law_mod.theta_from_h(h * math.exp(_LOG_H_STEP), *args)
    down = law_mod.theta_from_h(h * math.exp(-_LOG_H_STEP), *args)
    g = (up - down) / (2 * _LOG_H_STEP)
    return np.where(np.isfinite(g), g, 0.0)


@dataclass(frozen=True)
class RunLevelError:
    """What the packing-fraction error shared by the points of a run does to a fit (module
    doc): the covariance it adds to the free parameters (internal units), and the share of the
    sum of squares it makes on average (deg^2), which is not independent scatter."""

    covariance: np.ndarray
    chisqr_share: float


def run_level_error(res, pts: FitInput, law: str) -> RunLevelError | None:
    """The run-level term of a fit at its optimum; None without h_rel_sd_run or a Jacobian."""
    if pts.h_rel_sd_run is None or res.jacobian is None or not res.free:
        return None
    jac = np.asarray(res.jacobian, dtype=float)
    jtj = jac.T @ jac
    if not np.all(np.isfinite(jtj)) or np.linalg.matrix_rank(jtj) < jtj.shape[0]:
        return None
    bread = np.linalg.inv(jtj)
    # s_i = g_i r: the angle shift of point i per one sd of its run's relative thickness error.
    shift = angle_sensitivity_to_log_h(point_values(res), pts.h, law) * pts.h_rel_sd_run
    units = pts.runs if pts.runs is not None else np.arange(pts.h.size)
    _, inverse = np.unique(units, return_inverse=True)
    n_units = int(inverse.max()) + 1
    # u_r = sum over the run of J_i s_i: the parameters' response to one run's shared error.
    u = np.zeros((n_units, jac.shape[1]))
    np.add.at(u, inverse, jac * shift[:, None])
    # E[chi2] from it: per run |s_r|^2 less the part the fitted parameters absorb.
    s2 = np.zeros(n_units)
    np.add.at(s2, inverse, shift**2)
    share = float(np.sum(s2) - np.einsum("ri,ij,rj->", u, bread, u))
    return RunLevelError(bread @ (u.T @ u) @ bread, max(share, 0.0))


def widen(ci: tuple, center: float, extra_var: float, z: float = Z95) -> tuple:
    """An interval with an independent error of variance extra_var added in quadrature to each
    half-width (unknown bounds stay unknown)."""
    lo, hi = ci
    if not (np.isfinite(lo) and np.isfinite(hi)) or not extra_var > 0:
        return ci
    extra = z * z * extra_var
    return (
        center - math.sqrt((center - lo) ** 2 + extra),
        center + math.sqrt((hi - center) ** 2 + extra),
    )


def add_run_level(ci: dict, res, free: list, cov_run: np.ndarray) -> dict:
    """Each free parameter's interval widened by its run-level variance (lambda on log scale)."""
    ci = dict(ci)
    for name in ("theta1", "theta2", "lambda"):
        key = INTERNAL[name]
        if key not in free:
            continue
        i = res.free.index(key)
        if name == "lambda":
            lo, hi = ci[name]
            if np.isfinite(lo) and np.isfinite(hi) and lo > 0:
                log_ci = widen((math.log(lo), math.log(hi)), res.params[key].value, cov_run[i, i])
                ci[name] = (math.exp(log_ci[0]), math.exp(log_ci[1]))
        else:
            ci[name] = widen(ci[name], res.params[key].value, cov_run[i, i])
    return ci
