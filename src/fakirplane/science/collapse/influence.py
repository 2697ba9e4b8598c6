"""How much each fakir plane moves the reported collapse slope: the slope refitted without the
plane (both of its curves), the planes' scatter re-estimated, and the change in units of the
slope's sd as that refit reports it.

The refit is exact (the whole fit again, tau and rho by REML on the remaining planes), not the
GLS deletion formula: the formula holds tau and rho fixed, and a plane far off the line is just
the one whose absence changes tau.  The yardstick is the refit's sd, not the full fit's, for the
reason DFBETAS scales by the deleted residual sd: a plane far off the line inflates tau and the
HKSJ scale of the full fit, so measured in the full fit's sd its change saturates (seven planes
on a line, the one of largest x lifted by 5 to 50 times the points' sd: -1.8 to -1.85 full-fit
sds, -3.8 to -37 refit sds).  The refits cost k fits of an n-point GLS (k planes), about 0.5 s
in all on the bundled build.

A plane is named when |change| > PLANE_INFLUENCE_THRESHOLD_SD (docs/uncertainty.md says why
that value).  Pure: numbers in, dicts out; the fit itself is passed in, so that this module
knows nothing of how the slope is estimated.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np

# A plane whose omission alone moves the slope by more than 2.5 sds of the slope refitted
# without it.  Drawn from the collapse's own fitted model (200 draws each), some plane passes
# 2.5 sd in 2.5 % of the draws of a small design (6 planes; 7.5 % at 2 sd) and in none of the
# bundled design (14 planes; 0.5 % at 2 sd): docs/uncertainty.md, "Influence".
PLANE_INFLUENCE_THRESHOLD_SD = 2.5


def leave_one_plane_out(
    fit: Callable[..., dict], x, y, cov, planes: Sequence[str], full: dict | None = None
) -> list[dict]:
    """Each plane's effect on the slope: ``fit(x, y, cov, planes)`` (the collapse GLS, returning
    ``slope`` and ``slope_sd``) refitted without the plane's points.

    Returns one entry per plane, by name: ``dataset``, ``n_points`` (its points left out),
    ``slope_without`` and its reported sd ``slope_sd_without``, ``slope_change`` (without -
    with) and ``slope_change_sd`` (that change over ``slope_sd_without``; NaN when the rest
    cannot be fitted).
    """
    x, y, cov = np.asarray(x, float), np.asarray(y, float), np.asarray(cov, float)
    labels = np.asarray([str(p) for p in planes], dtype=object)
    full = full if full is not None else fit(x, y, cov, list(labels))
    slope = float(full["slope"])
    out = []
    for plane in sorted(set(labels)):
        keep = labels != plane
        without, sd = math.nan, math.nan
        if keep.sum() >= 2:
            refit = fit(x[keep], y[keep], cov[np.ix_(keep, keep)], list(labels[keep]))
            without, sd = float(refit["slope"]), float(refit["slope_sd"])
        change = without - slope
        out.append(
            {
                "dataset": str(plane),
                "n_points": int((~keep).sum()),
                "slope_without": without,
                "slope_sd_without": sd,
                "slope_change": change,
                "slope_change_sd": change / sd if sd > 0 else math.nan,
            }
        )
    return out


def influential_planes(
    entries: Sequence[dict], threshold_sd: float = PLANE_INFLUENCE_THRESHOLD_SD
) -> list[dict]:
    """The entries of ``leave_one_plane_out`` above the threshold, the largest |change| first."""
    above = [e for e in entries if abs(e["slope_change_sd"]) > threshold_sd]
    return sorted(above, key=lambda e: (-abs(e["slope_change_sd"]), e["dataset"]))


def plane_message(entry: dict) -> str:
    """The line that names an influential plane (the collapse job's log, the manuscript)."""
    return (
        f"plane {entry['dataset']} moves the collapse slope by {entry['slope_change_sd']:+.2f} sd "
        f"when left out (to {entry['slope_without']:.4g})"
    )
