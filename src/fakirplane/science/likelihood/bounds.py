"""Which results of a series' likelihood sit at a bound of their search, and why that matters.

A value held at a bound is not a maximum of the likelihood: its interval (a normal one about
it, from the curvature) means nothing on the side of the bound, and a noise level at its bound
says the model does not describe the points (a sigma at the angle reading's floor: the scatter
is below what the readings resolve; the packing sd at its upper bound: the thicknesses of a
series' runs disagree by far more than a packing can).  Each fits row then carries
``at_bound`` and ``bound_reason``, which names every bound it touches.

The bounds (``likelihood.solver.bounds``, ``likelihood.terms``): theta1, theta2 and every fakir
theta1 in [0, 89.9] deg, log lambda in LOG_LAMBDA_BOUNDS, sigma of each curve floored at
resolution / sqrt(12), the estimated relative packing sd in PACKING_REL_SD_BOUNDS.

Pure: a fitted series in, flags out.
"""

from __future__ import annotations

import math

from ..identifiability import parameter_bound_reasons, sigma_floor_reason
from .solver import bounds
from .terms import PACKING_REL_SD_BOUNDS

# How close to its floor a sigma counts as on it.
_ON_FLOOR_REL = 1e-9


def bound_flags(fit) -> dict:
    """{(plane, curve): (at_bound, reason)} for every fitted (plane, curve) of the series: a
    flag and the bounds it touches ("" when none), module doc."""
    design = fit.design
    if not fit.values.size:
        return {}
    lo, hi = bounds(design)
    v = fit.values
    estimated_planes = {
        plane
        for (plane, _run), est in zip(design.run_keys, design.estimated_runs, strict=True)
        if est
    }
    s = fit.packing.get("rel_sd", math.nan)
    packing_at_bound = bool(fit.packing.get("estimated")) and (
        bool(fit.packing.get("at_bound"))
        or any(abs(math.log(s / b)) <= 1e-6 for b in PACKING_REL_SD_BOUNDS)
    )
    out = {}
    for (plane, curve), gi in design.sigma_of.items():
        ci = design.curve_index[curve]
        own = 3 * ci
        if (plane, curve) in design.fakir_keys:
            own = 3 * design.n_curves + design.fakir_keys.index((plane, curve))
        reasons = []
        for name, index, unit, scale in (
            ("theta1", own, " deg", float),
            ("theta2", 3 * ci + 1, " deg", float),
            ("lambda", 3 * ci + 2, " mm", math.exp),
        ):
            reasons += parameter_bound_reasons(name, v[index], lo[index], hi[index], unit, scale)
        sigma, floor = fit.sigma_deg[(plane, curve)][0], float(design.resolution_floor[gi])
        if sigma <= floor * (1.0 + _ON_FLOOR_REL):
            reasons.append(sigma_floor_reason(curve, floor))
        if packing_at_bound and plane in estimated_planes:
            reasons.append(
                f"the estimated packing-fraction relative sd at its bound {s:.3g} (searched in "
                f"{PACKING_REL_SD_BOUNDS[0]:g}-{PACKING_REL_SD_BOUNDS[1]:g})"
            )
        out[(plane, curve)] = (bool(reasons), "; ".join(reasons))
    return out


def named_bounds(flags: dict) -> list[str]:
    """The lines that name each (plane, curve) at a bound (the fits job's log)."""
    return [
        f"fits: {plane} {curve}: {reason}"
        for (plane, curve), (at_bound, reason) in sorted(flags.items())
        if at_bound
    ]
