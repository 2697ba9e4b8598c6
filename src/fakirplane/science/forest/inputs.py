"""The forest calculator's input checks: every problem of a scenario at once, named as typed.

A scenario comes from the command line or from the config; each problem names the option or key
the user typed (``labels``), says what is wrong and how to fix it, and catches the usual unit
slips (metres or micrometres typed where millimetres are expected).
"""

from __future__ import annotations

import math

from ...domain import CURVES, LATTICES
from ...errors import InputError, Problem

DEFAULT_ALPHA = 5.0
DEFAULT_ALPHA_SD = 1.0

# "Obviously wrong units" bounds, in mm: generous enough for glass beads to boulders and for
# nails to bridge piles, tight enough to catch metres typed where millimetres are expected.
GRAIN_MM_BOUNDS = (1e-3, 5e3)
OBSTACLE_MM_BOUNDS = (1e-2, 1e5)
SPACING_MM_BOUNDS = (1e-2, 1e6)


def finite_number(value) -> float | None:
    """The value as a finite float, or None (for booleans, text, None, NaN and infinities)."""
    if isinstance(value, bool):
        return None
    try:
        out = float(value)
    except (TypeError, ValueError):
        return None
    return out if math.isfinite(out) else None


def _units_hint(value_mm: float, low_mm: float, high_mm: float) -> str:
    if value_mm < low_mm and low_mm <= value_mm * 1000.0 <= high_mm:
        return f" It looks like metres: {value_mm:g} m = {value_mm * 1000:g} mm."
    if value_mm > high_mm and low_mm <= value_mm / 1000.0 <= high_mm:
        return f" It looks like micrometres: {value_mm:g} um = {value_mm / 1000:g} mm."
    return ""


def _check_sizes(scenario: dict, bottom: dict, bad) -> dict:
    """The three lengths (mm), each positive and of plausible units, and the lattice."""
    sizes = {}
    bounds = {
        "obstacle_diameter_mm": ("obstacle diameter", OBSTACLE_MM_BOUNDS),
        "spacing_mm": ("spacing", SPACING_MM_BOUNDS),
        "grain_diameter_mm": ("grain diameter", GRAIN_MM_BOUNDS),
    }
    for key, (name, (low, high)) in bounds.items():
        raw = scenario.get(key, bottom.get(key) if key == "grain_diameter_mm" else None)
        value = finite_number(raw)
        if raw is None:
            bad(key, f"the {name} is missing", f"give the {name} in millimetres")
        elif value is None:
            bad(key, f"the {name} {raw!r} is not a finite number", "give a number in millimetres")
        elif value <= 0:
            bad(key, f"the {name} must be positive, got {value:g} mm", "give a size > 0 in mm")
        elif not low <= value <= high:
            bad(
                key,
                f"the {name} {value:g} mm is outside {low:g}-{high:g} mm, "
                f"so the unit is probably wrong.{_units_hint(value, low, high)}",
                f"give the {name} in millimetres",
            )
        else:
            sizes[key] = value

    lattice = scenario.get("lattice", "square") or "square"
    if lattice not in LATTICES:
        bad(
            "lattice",
            f"unknown lattice {lattice!r}",
            "use 'square' (the paper's) or 'triangular' (density 2/(sqrt(3) Delta^2))",
        )

    d_mm, spacing_mm = sizes.get("obstacle_diameter_mm"), sizes.get("spacing_mm")
    grain_mm = sizes.get("grain_diameter_mm")
    if d_mm is not None and spacing_mm is not None and spacing_mm <= d_mm:
        hint = ""
        if spacing_mm * 1000.0 > d_mm:
            hint = f" If the spacing was in metres, {spacing_mm:g} m = {spacing_mm * 1000:g} mm."
        bad(
            "spacing_mm",
            f"the spacing {spacing_mm:g} mm is not larger than the obstacle diameter "
            f"{d_mm:g} mm: the obstacles would overlap.{hint}",
            "give the centre-to-centre distance of nearest neighbours, in mm, larger than D",
        )
    elif d_mm is not None and spacing_mm is not None and grain_mm is not None:
        if grain_mm >= spacing_mm - d_mm:
            bad(
                "grain_diameter_mm",
                f"grains of {grain_mm:g} mm do not fit through the {spacing_mm - d_mm:g} mm gap "
                "between obstacles: the layer would rest on the obstacles and the drag model "
                "of the paper does not apply (or a unit is wrong)",
                "check the units of the grain diameter, obstacle diameter and spacing (all mm)",
            )
    return {**sizes, "lattice": lattice}


def _check_drag(scenario: dict, collapse: dict, bad) -> dict:
    """alpha and its sd, and the collapse slope with its 95 % CI."""
    alpha = finite_number(scenario.get("alpha", collapse.get("alpha", DEFAULT_ALPHA)))
    alpha_sd = finite_number(scenario.get("alpha_sd", collapse.get("alpha_sd", DEFAULT_ALPHA_SD)))
    if alpha is None or alpha <= 0:
        bad("alpha", f"alpha must be a positive number, got {alpha!r}", "the paper uses 5")
    if alpha_sd is None or alpha_sd < 0:
        bad("alpha_sd", f"alpha_sd must be >= 0, got {alpha_sd!r}", "the paper uses 1")

    slope = finite_number(collapse.get("slope"))
    ci = collapse.get("slope_ci95")
    slope_ci = None
    if slope is None or slope < 0:
        bad(
            "slope",
            f"the collapse slope must be a number >= 0, got {collapse.get('slope')!r}",
            "give the fitted slope of Fig. 6 (the paper's is 5.5)",
        )
    if not (
        isinstance(ci, list | tuple)
        and len(ci) == 2
        and all(finite_number(c) is not None for c in ci)
    ):
        bad("slope_ci95", f"the slope CI must be two numbers [lo, hi], got {ci!r}", "e.g. 5.2 5.8")
    else:
        slope_ci = (float(ci[0]), float(ci[1]))
        if slope is not None and not slope_ci[0] <= slope <= slope_ci[1]:
            bad(
                "slope_ci95",
                f"the slope {slope:g} is not inside its CI [{slope_ci[0]:g}, {slope_ci[1]:g}]",
                "give the CI as lo hi around the slope",
            )
    return {"alpha": alpha, "alpha_sd": alpha_sd, "slope": slope, "slope_ci95": slope_ci}


def _check_bottom(bottom: dict, bad) -> dict:
    """theta1 < theta2 in (0, 90) degrees and lambda > 0 for each curve of the bare bottom."""
    curves = {}
    for curve in CURVES:
        params = bottom.get(curve)
        if not isinstance(params, dict):
            bad(curve, f"no bottom parameters for the {curve} curve", "give theta1, theta2, lambda")
            continue
        vals = {k: finite_number(params.get(k)) for k in ("theta1_deg", "theta2_deg", "lambda_mm")}
        ok = True
        for k in ("theta1_deg", "theta2_deg"):
            if vals[k] is None or not 0.0 < vals[k] < 90.0:
                bad(
                    f"{k}:{curve}",
                    f"{curve} {k} must be an angle in (0, 90) degrees, got {params.get(k)!r}",
                    "give the bare-bottom fit value in degrees",
                )
                ok = False
        if vals["lambda_mm"] is None or vals["lambda_mm"] <= 0:
            bad(
                f"lambda_mm:{curve}",
                f"{curve} lambda_mm must be > 0, got {params.get('lambda_mm')!r}",
                "give the bare-bottom fit value in mm",
            )
            ok = False
        if ok and vals["theta1_deg"] >= vals["theta2_deg"]:
            bad(
                f"theta1_deg:{curve}",
                f"on a plane without obstacles theta1 ({vals['theta1_deg']:g} deg) must be "
                f"below theta2 ({vals['theta2_deg']:g} deg) for the {curve} curve",
                "check that theta1 (thick layers) and theta2 (thin layers) are not swapped",
            )
            ok = False
        if ok:
            for k in ("theta1_lo_deg", "theta1_hi_deg", "identified"):
                if params.get(k) is not None:
                    vals[k] = params[k]
            curves[curve] = vals
    return {"curves": curves}


def _check_queries(scenario: dict, bad) -> dict:
    """The angles (deg) and thicknesses (mm) asked for, sorted and without repeats."""
    queries = {}
    for key, low, high, unit in (
        ("angles_deg", 0.0, 90.0, "deg"),
        ("thickness_mm", 0.0, None, "mm"),
    ):
        raw = scenario.get(key)
        if raw is None:
            continue
        values = [finite_number(v) for v in (raw if isinstance(raw, list | tuple) else [raw])]
        wrong = [v for v in values if v is None or v < low or (high is not None and v >= high)]
        if wrong or not values:
            rng = f"[{low:g}, {high:g})" if high is not None else f">= {low:g}"
            bad(key, f"{key} must be numbers {rng} {unit}, got {raw!r}", "give a list of numbers")
        else:
            queries[key] = sorted(set(values))
    return queries


def check_inputs(scenario: dict, bottom: dict, collapse: dict, where: str, labels: dict):
    """The cleaned inputs; raises one InputError listing every problem."""
    problems: list[Problem] = []

    def bad(key, message, fix):
        # "where: option-or-key" reads naturally for a command line and for a config entry.
        problems.append(Problem(file=f"{where}: {labels.get(key, key)}", message=message, fix=fix))

    cleaned = {
        **_check_sizes(scenario, bottom, bad),
        **_check_drag(scenario, collapse, bad),
        **_check_bottom(bottom, bad),
        **_check_queries(scenario, bad),
    }
    if problems:
        raise InputError(problems, title="invalid forest scenario")
    return cleaned
