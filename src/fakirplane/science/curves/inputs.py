"""The points of one least-squares curve fit (``science.curves.fits``), checked, and their starting
values: thicknesses that are not finite or negative and drained points (h = 0) left out, the
runs and the run-shared packing error carried along."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ...errors import InputError, Problem
from .. import identifiability as ident
from .. import law as law_mod
from .least_squares import ANGLE_MAX_DEG, as_arrays


def start_values(angle_deg, h_mm, law: str = "hyperbolic") -> dict:
    """Robust starting values, from the data alone.

    For a fixed lambda the law is linear in tan(theta1) and tan(theta2):
    tan(theta) = tan(theta1) (1 - f) + tan(theta2) f with f = f(h / lambda).  So scan lambda on a
    log grid spanning the measured thicknesses, solve the 2x2 linear least squares for each, and
    keep the lambda whose curve is closest in angle.  Drained points (h = 0) are left out: they
    are not points of the curve (module doc).
    """
    angle, h, _ = as_arrays(angle_deg, h_mm, None)
    angle, h = angle[h > 0], h[h > 0]
    y = np.tan(np.radians(angle))
    hpos = h[h > 0]
    lo = max(hpos.min() if hpos.size else 1e-3, 1e-6) / 30.0
    hi = max(h.max(), lo * 10) * 3.0
    tmax = math.tan(math.radians(ANGLE_MAX_DEG - 0.5))
    # Every lambda of the grid at once: f is (grid, points); the 2x2 normal equations of
    # y = t1 (1 - f) + t2 f are solved in closed form (Cramer), the solution clipped as a
    # least-squares solution of a singular system would not be.
    grid = np.geomspace(lo, hi, 80)
    f = law_mod.bottom_fraction(h[None, :], grid[:, None], law)
    g = 1.0 - f
    s11, s12, s22 = np.sum(g * g, axis=1), np.sum(g * f, axis=1), np.sum(f * f, axis=1)
    b1, b2 = np.sum(g * y, axis=1), np.sum(f * y, axis=1)
    det = s11 * s22 - s12 * s12
    with np.errstate(divide="ignore", invalid="ignore"):
        t1 = np.where(det > 0, (b1 * s22 - b2 * s12) / det, np.nan)
        t2 = np.where(det > 0, (b2 * s11 - b1 * s12) / det, np.nan)
    t1, t2 = np.clip(t1, 0.0, tmax), np.clip(t2, 0.0, tmax)
    pred = np.degrees(np.arctan(t1[:, None] * g + t2[:, None] * f))
    sse = np.where(np.isfinite(t1) & np.isfinite(t2), np.sum((angle - pred) ** 2, axis=1), np.inf)
    k = int(np.argmin(sse))
    t1, t2, lam = float(t1[k]), float(t2[k]), float(grid[k])
    return {
        "theta1_deg": float(np.degrees(np.arctan(t1))),
        "theta2_deg": float(np.degrees(np.arctan(t2))),
        "lambda_mm": float(lam),
    }


@dataclass(frozen=True, eq=False)
class FitInput:
    """The points of one curve fit, checked: angle (deg), h (mm, > 0), run labels and the
    run-shared relative sd of h (None where unknown), the angle reading's resolution (deg, 0:
    unknown), what the points are (a dataset, for the messages) and how many drained points
    (h = 0) were left out."""

    angle: np.ndarray
    h: np.ndarray
    runs: np.ndarray | None
    h_rel_sd_run: np.ndarray | None
    angle_resolution_deg: float
    source: str
    n_drained: int = 0

    @property
    def sigma_floor_deg(self) -> float:
        """The sd of the angle reading alone, below which no residual sd is believed."""
        return self.angle_resolution_deg / math.sqrt(12.0)


def fit_input(
    angle_deg,
    h_mm,
    run=None,
    h_rel_sd_run=None,
    angle_resolution_deg=None,
    curve: str = "start",
    source: str = "points",
) -> FitInput:
    """The points of one fit, without non-finite or negative thicknesses and without drained
    points (module doc).  Raises InputError when nothing is left to fit."""
    rel = None if h_rel_sd_run is None else np.asarray(h_rel_sd_run, dtype=float).ravel()
    angle, h, runs, *more = as_arrays(angle_deg, h_mm, run, *([rel] if rel is not None else []))
    rel = more[0] if more else None
    kept = ~ident.drained(h)
    if not kept.any():
        problem = Problem(
            source,
            ident.too_few_points(0, int(h.size), 1, curve),
            "check that the avalanches of this dataset were logged (a run without avalanche "
            "gives no point), or exclude the dataset",
            column="h_mm",
        )
        raise InputError([problem], title="nothing to fit")
    resolution = 0.0 if angle_resolution_deg is None else float(angle_resolution_deg)
    return FitInput(
        angle[kept],
        h[kept],
        None if runs is None else runs[kept],
        None if rel is None else rel[kept],
        resolution,
        source,
        int(h.size - kept.sum()),
    )
