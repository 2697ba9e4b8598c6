"""Forest design calculator: how much a forest of trunks or piles stabilises a granular layer.

The model is eqs. (3)-(6) of Benito et al. (2012).  A forest of cylinders of diameter D, with
n obstacles per unit area, adds a friction term to the pile angle theta1 (eq. 3)

    tan theta1(forest) = tan theta1_inf + alpha h_s D n,

and the paper's collapse (its Fig. 6) measures alpha h_s = slope * d_g (slope ~ 5.5), so

    tan theta1(forest) = tan theta1_inf + slope * x,   x = D d_g n   (n = 1/Delta^2, square).

The layer law (eq. 4) keeps theta2 and lambda of the bare bottom and uses theta1(forest).  The
flowing thickness is h_s = (slope / alpha) d_g with alpha = 5 +- 1 (Albert et al. 1999).  The
critical thickness above which the forest matters is the crossover of the bottom term of eq. (4)
with the forest term of eq. (3): eq. (5), solved exactly,

    h_c = lambda * ((tan theta2 - tan theta1) / (slope x) - 1),

and its scaling form (h_s ~ lambda ~ d_g), eq. (6),

    h_c / d_g ~ (tan theta2 - tan theta1) / (alpha x) = (tan theta2 - tan theta1) / alpha
                * Delta^2 / (D d_g)   (square lattice).

In both, theta1 is theta1(forest): tan theta2 - tan theta1(forest) is the amplitude of the bottom
term of eq. (4), and the same choice is made for the fitted planes in fakirplane.collapse.  When
the forest lifts theta1 to theta2 or beyond, the forest term wins at every thickness and h_c is
reported as 0, with a flag.

Lattices.  The paper's nails stand on a square lattice (n = 1/Delta^2 for nearest-neighbour
spacing Delta).  A triangular lattice with the same nearest-neighbour spacing holds
n = 2 / (sqrt(3) Delta^2), 15 % more obstacles; the drag-per-obstacle argument of eq. (2) then
gives the same formulas with Delta^2 replaced by 1/n.  That assumes the obstacles still act
independently, which the paper did not test, so a triangular forest is flagged as beyond it.

Everything here is pure: dictionaries and numbers in, dictionaries, text and a matplotlib Figure
out.  The command line (``python -m fakirplane forest``) is the only part that reads files; it
lives at the end of this module, in ``main`` and the ``_read_*`` helpers.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import textwrap
from pathlib import Path

import numpy as np
import pandas as pd

from fakirplane.errors import InputError, Problem
from fakirplane.law import h_from_theta, theta_from_h

CURVES = ("start", "stop")
LATTICES = ("square", "triangular")

# Ranges covered by the paper's experiments (its set-up section), and by its thickness data.
PAPER_D_OVER_D_RANGE = (1.5, 15.0)
PAPER_GAP_OVER_D_RANGE = (4.0, 100.0)
PAPER_H_OVER_D_MAX = 20.0

DEFAULT_ALPHA = 5.0
DEFAULT_ALPHA_SD = 1.0
Z95 = 1.959963984540054  # two-sided 95 % normal quantile

# "Obviously wrong units" bounds, in mm: generous enough for glass beads to boulders and for
# nails to bridge piles, tight enough to catch metres typed where millimetres are expected.
GRAIN_MM_BOUNDS = (1e-3, 5e3)
OBSTACLE_MM_BOUNDS = (1e-2, 1e5)
SPACING_MM_BOUNDS = (1e-2, 1e6)


# --------------------------------------------------------------------------------------------
# Eqs. (3)-(6): the scalar physics
# --------------------------------------------------------------------------------------------


def obstacles_per_mm2(spacing_mm: float, lattice: str = "square") -> float:
    """Number of obstacles per unit area for nearest-neighbour spacing Delta (mm^-2)."""
    if lattice == "square":
        return 1.0 / spacing_mm**2
    if lattice == "triangular":
        return 2.0 / (math.sqrt(3.0) * spacing_mm**2)
    raise ValueError(f"unknown lattice {lattice!r}; expected one of {', '.join(LATTICES)}")


def forest_parameter(
    obstacle_diameter_mm: float, spacing_mm: float, grain_diameter_mm: float, lattice="square"
) -> float:
    """x = D d_g n, the abscissa of the paper's Fig. 6 (D d_g / Delta^2 on a square lattice)."""
    return obstacle_diameter_mm * grain_diameter_mm * obstacles_per_mm2(spacing_mm, lattice)


def theta1_with_forest_deg(theta1_inf_deg: float, slope: float, x: float) -> float:
    """Eq. (3) with alpha h_s = slope d_g: the pile angle theta1 in the forest (degrees)."""
    return math.degrees(math.atan(math.tan(math.radians(theta1_inf_deg)) + slope * x))


def critical_thickness_eq6_mm(
    theta1_deg: float, theta2_deg: float, alpha: float, x: float, grain_diameter_mm: float
) -> float:
    """Eq. (6): h_c = d_g (tan theta2 - tan theta1) / (alpha x), x = D d_g n."""
    span = math.tan(math.radians(theta2_deg)) - math.tan(math.radians(theta1_deg))
    return grain_diameter_mm * span / (alpha * x)


def critical_thickness_eq5_mm(
    theta1_deg: float, theta2_deg: float, lambda_mm: float, slope: float, x: float
) -> float:
    """Eq. (5) solved for h_c: lambda ((tan theta2 - tan theta1) / (slope x) - 1).

    Zero or negative means the forest term already exceeds the bottom term at h = 0; callers
    clip it to 0 and say so.
    """
    span = math.tan(math.radians(theta2_deg)) - math.tan(math.radians(theta1_deg))
    return lambda_mm * (span / (slope * x) - 1.0)


def _eq5_at_slope(theta1_inf_deg, theta2_deg, lambda_mm, slope, x) -> float:
    """Eq. (5) with theta1(forest) taken at the same slope as the forest term."""
    if slope <= 0:
        return math.inf
    theta1_deg = theta1_with_forest_deg(theta1_inf_deg, slope, x)
    return critical_thickness_eq5_mm(theta1_deg, theta2_deg, lambda_mm, slope, x)


def held_thickness(theta_deg: float, theta1_deg: float, theta2_deg: float, lambda_mm: float):
    """What a stability curve says at angle theta: (holds, h_mm).

    holds is "up_to" (layers up to h_mm; theta1 < theta2, the usual case), "at_least" (layers
    of at least h_mm; theta1 > theta2, where the curve rises with h), "any" (every thickness)
    or "none" (no layer); h_mm is None for the last two.
    """
    lo, hi = min(theta1_deg, theta2_deg), max(theta1_deg, theta2_deg)
    if theta_deg <= lo:
        return "any", None
    if theta_deg >= hi or theta1_deg == theta2_deg:
        return "none", None
    h = float(h_from_theta(theta_deg, theta1_deg, theta2_deg, lambda_mm))
    return ("up_to" if theta1_deg < theta2_deg else "at_least"), h


# --------------------------------------------------------------------------------------------
# Input checks
# --------------------------------------------------------------------------------------------


def _number(value) -> float | None:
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


def _check_inputs(scenario: dict, bottom: dict, collapse: dict, where: str, labels: dict):
    """All problems of the inputs at once, as Problem objects; also the cleaned values."""
    problems: list[Problem] = []
    lab = labels  # input key -> name the user typed (an option on the command line)

    def bad(key, message, fix):
        # "where: option-or-key" reads naturally for a command line and for a config entry.
        problems.append(Problem(file=f"{where}: {lab.get(key, key)}", message=message, fix=fix))

    sizes = {}
    bounds = {
        "obstacle_diameter_mm": ("obstacle diameter", OBSTACLE_MM_BOUNDS),
        "spacing_mm": ("spacing", SPACING_MM_BOUNDS),
        "grain_diameter_mm": ("grain diameter", GRAIN_MM_BOUNDS),
    }
    for key, (name, (low, high)) in bounds.items():
        raw = scenario.get(key, bottom.get(key) if key == "grain_diameter_mm" else None)
        value = _number(raw)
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

    alpha = _number(scenario.get("alpha", collapse.get("alpha", DEFAULT_ALPHA)))
    alpha_sd = _number(scenario.get("alpha_sd", collapse.get("alpha_sd", DEFAULT_ALPHA_SD)))
    if alpha is None or alpha <= 0:
        bad("alpha", f"alpha must be a positive number, got {alpha!r}", "the paper uses 5")
    if alpha_sd is None or alpha_sd < 0:
        bad("alpha_sd", f"alpha_sd must be >= 0, got {alpha_sd!r}", "the paper uses 1")

    slope = _number(collapse.get("slope"))
    ci = collapse.get("slope_ci95")
    slope_ci = None
    if slope is None or slope < 0:
        bad(
            "slope",
            f"the collapse slope must be a number >= 0, got {collapse.get('slope')!r}",
            "give the fitted slope of Fig. 6 (the paper's is 5.5)",
        )
    if not (
        isinstance(ci, list | tuple) and len(ci) == 2 and all(_number(c) is not None for c in ci)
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

    curves = {}
    for curve in CURVES:
        params = bottom.get(curve)
        if not isinstance(params, dict):
            bad(
                f"{curve}",
                f"no bottom parameters for the {curve} curve",
                "give theta1, theta2, lambda",
            )
            continue
        vals = {k: _number(params.get(k)) for k in ("theta1_deg", "theta2_deg", "lambda_mm")}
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

    queries = {}
    for key, low, high, unit in (
        ("angles_deg", 0.0, 90.0, "deg"),
        ("thickness_mm", 0.0, None, "mm"),
    ):
        raw = scenario.get(key)
        if raw is None:
            continue
        values = [_number(v) for v in (raw if isinstance(raw, list | tuple) else [raw])]
        wrong = [v for v in values if v is None or v < low or (high is not None and v >= high)]
        if wrong or not values:
            rng = f"[{low:g}, {high:g})" if high is not None else f">= {low:g}"
            bad(key, f"{key} must be numbers {rng} {unit}, got {raw!r}", "give a list of numbers")
        else:
            queries[key] = sorted(set(values))

    if problems:
        raise InputError(problems, title="invalid forest scenario")
    return {
        **sizes,
        "lattice": lattice,
        "alpha": alpha,
        "alpha_sd": alpha_sd,
        "slope": slope,
        "slope_ci95": slope_ci,
        "curves": curves,
        **queries,
    }


# --------------------------------------------------------------------------------------------
# The scenario
# --------------------------------------------------------------------------------------------


def _default_angles(curves: dict) -> list[float]:
    """A readable angle grid spanning every curve's theta1..theta2 (with and without forest)."""
    lows = [c[k] for c in curves.values() for k in ("theta1_inf_deg", "theta1_forest_deg")]
    highs = [c[k] for c in curves.values() for k in ("theta2_deg", "theta1_forest_deg")]
    lo, hi = math.floor(min(lows)), math.ceil(max(highs))
    step = 1 if hi - lo <= 30 else 2 if hi - lo <= 60 else 5
    return [float(a) for a in range(lo, hi + 1, step) if 0 < a < 90]


def _cell(theta_deg, theta1_deg, theta2_deg, lambda_mm, grain_mm) -> dict:
    holds, h = held_thickness(theta_deg, theta1_deg, theta2_deg, lambda_mm)
    h_over_d = None if h is None else h / grain_mm
    return {
        "holds": holds,
        "h_mm": h,
        "h_over_d": h_over_d,
        "beyond_data": h_over_d is not None and h_over_d > PAPER_H_OVER_D_MAX,
    }


def _limit(quantity, value, low, high, text) -> dict:
    inside = (low is None or value >= low) and (high is None or value <= high)
    rng = f"{low:g}-{high:g}" if low is not None else f"<= {high:g}"
    where = "inside" if inside else "OUTSIDE"
    return {
        "quantity": quantity,
        "value": value,
        "range": [low, high],
        "inside": inside,
        "message": f"{text} = {_num(value)} is {where} the paper's range {rng}",
    }


def scenario_result(
    scenario: dict, bottom: dict, collapse: dict, *, where: str = "scenario", labels=None
) -> dict:
    """Everything the calculator says about one forest, for both curves.

    scenario: obstacle_diameter_mm, spacing_mm, grain_diameter_mm (default: bottom's), lattice
        ("square" or "triangular"), optional alpha, alpha_sd, angles_deg (table rows),
        thickness_mm (thicknesses to evaluate), description.
    bottom: {"source": str, "grain_diameter_mm": reference d_g or None, "start": {...},
        "stop": {...}}, each curve {theta1_deg, theta2_deg, lambda_mm} of the bare bottom
        (optional theta1_lo_deg, theta1_hi_deg, identified) - see ``bottom_from_fits``.
    collapse: {"slope", "slope_ci95": [lo, hi]} of Fig. 6, as in results/collapse.json
        (optional "h_s_over_d", "h_s_over_d_ci95", "alpha", "alpha_sd").

    Raises InputError listing every bad input.  Where the bottom was fitted on another grain
    size, lambda is scaled by d_g / d_g(reference), since lambda is proportional to d_g
    (the paper's Fig. 3b); theta1 and theta2 are taken as they are, which the notes say.
    """
    labels = labels or {}
    v = _check_inputs(scenario, bottom, collapse, where, labels)
    d_mm, spacing_mm, grain_mm = v["obstacle_diameter_mm"], v["spacing_mm"], v["grain_diameter_mm"]
    lattice, slope, (slope_lo, slope_hi) = v["lattice"], v["slope"], v["slope_ci95"]
    alpha, alpha_sd = v["alpha"], v["alpha_sd"]
    x = forest_parameter(d_mm, spacing_mm, grain_mm, lattice)
    notes: list[str] = []
    reasons: list[str] = []

    ref_grain = _number(bottom.get("grain_diameter_mm"))
    lambda_scale = 1.0
    if ref_grain is not None and ref_grain > 0 and not math.isclose(ref_grain, grain_mm):
        lambda_scale = grain_mm / ref_grain
        notes.append(
            f"The bottom parameters come from grains of {ref_grain:g} mm; for {grain_mm:g} mm "
            f"grains lambda is scaled by {lambda_scale:.4g} (lambda is proportional to d_g, "
            "Fig. 3b), while theta1 and theta2 are used unchanged: a real material on a real "
            "slope needs its own bottom parameters."
        )

    # Limits of the data, in words.
    limits = [
        _limit("D_over_d", d_mm / grain_mm, *PAPER_D_OVER_D_RANGE, "D/d_g"),
        _limit(
            "gap_over_d", (spacing_mm - d_mm) / grain_mm, *PAPER_GAP_OVER_D_RANGE, "(Delta - D)/d_g"
        ),
    ]
    for lim in limits:
        if not lim["inside"]:
            reasons.append(lim["message"] + "; the collapse slope is extrapolated there.")
    if lattice != "square":
        reasons.append(
            f"The {lattice} lattice is beyond the paper (square nails only): its density "
            f"2/(sqrt(3) Delta^2) = {obstacles_per_mm2(spacing_mm, lattice) * 1e6:.4g} per m^2 "
            "is used in eq. (3), assuming the obstacles still act independently."
        )

    # h_s = (slope / alpha) d_g.  The collapse summary's own value is used when it was made
    # with the same alpha, so the pipeline quotes one number; otherwise the slope CI and
    # alpha's sd are combined here in log space, which keeps the interval positive.
    slope_sd = (slope_hi - slope_lo) / (2 * Z95)
    same_alpha = math.isclose(
        alpha, _number(collapse.get("alpha", DEFAULT_ALPHA)) or math.nan
    ) and math.isclose(alpha_sd, _number(collapse.get("alpha_sd", DEFAULT_ALPHA_SD)) or math.nan)
    from_collapse = (
        _number(collapse.get("h_s_over_d")) is not None
        and collapse.get("h_s_over_d_ci95") is not None
        and same_alpha
    )
    if from_collapse:
        h_s_over_d = float(collapse["h_s_over_d"])
        h_s_ci = [float(c) for c in collapse["h_s_over_d_ci95"]]
        h_s_source = "collapse summary"
    else:
        h_s_over_d = slope / alpha
        rel = math.hypot(slope_sd / slope, alpha_sd / alpha) if slope > 0 else math.inf
        h_s_ci = [h_s_over_d * math.exp(-Z95 * rel), h_s_over_d * math.exp(Z95 * rel)]
        h_s_source = f"slope / alpha, alpha = {alpha:g} +- {alpha_sd:g}"

    curves = {}
    for curve in CURVES:
        p = v["curves"][curve]
        t1, t2, lam = p["theta1_deg"], p["theta2_deg"], p["lambda_mm"] * lambda_scale
        t1f = theta1_with_forest_deg(t1, slope, x)
        t1f_lo, t1f_hi = (theta1_with_forest_deg(t1, s, x) for s in (slope_lo, slope_hi))
        c = {
            "theta1_inf_deg": t1,
            "theta2_deg": t2,
            "lambda_mm": lam,
            "delta_tan_theta1": slope * x,
            "delta_tan_theta1_ci95": [slope_lo * x, slope_hi * x],
            "theta1_forest_deg": t1f,
            "theta1_forest_ci95_deg": [t1f_lo, t1f_hi],
            "delta_theta1_deg": t1f - t1,
            "delta_theta1_ci95_deg": [t1f_lo - t1, t1f_hi - t1],
        }
        if p.get("theta1_lo_deg") is not None and p.get("theta1_hi_deg") is not None:
            # Bottom and slope errors are independent: add the two half-widths in quadrature.
            down = math.hypot(t1 - float(p["theta1_lo_deg"]), t1f - t1f_lo)
            up = math.hypot(float(p["theta1_hi_deg"]) - t1, t1f_hi - t1f)
            c["theta1_forest_ci95_with_bottom_deg"] = [t1f - down, t1f + up]
        if p.get("identified") is False:
            notes.append(f"The {curve} bottom fit is marked not identified; its h(theta) is loose.")

        # Eq. (6), CI from alpha (log-normal, so it stays positive); clipped at 0 when the
        # forest lifts theta1 to theta2 or beyond.
        a_lo, a_hi = (
            alpha * math.exp(-Z95 * alpha_sd / alpha),
            alpha * math.exp(Z95 * alpha_sd / alpha),
        )
        h6, h6_lo, h6_hi = (
            max(critical_thickness_eq6_mm(t1f, t2, a, x, grain_mm), 0.0)
            for a in (alpha, a_hi, a_lo)
        )
        c["h_c_eq6_mm"] = h6
        c["h_c_eq6_over_d"] = h6 / grain_mm
        c["h_c_eq6_ci95_mm"] = [h6_lo, h6_hi]

        # Eq. (5), CI from the slope, which enters both theta1(forest) and the forest term.
        h5 = _eq5_at_slope(t1, t2, lam, slope, x)
        h5_ci = [_eq5_at_slope(t1, t2, lam, s, x) for s in (slope_hi, slope_lo)]
        c["h_c_eq5_mm"] = max(h5, 0.0)
        c["h_c_eq5_over_d"] = max(h5, 0.0) / grain_mm
        c["h_c_eq5_ci95_mm"] = [max(h, 0.0) for h in h5_ci]
        c["forest_dominates_at_all_thickness"] = h5 <= 0.0
        if c["h_c_eq6_over_d"] > PAPER_H_OVER_D_MAX:
            notes.append(
                f"{curve}: h_c (eq. 6) = {_num(c['h_c_eq6_over_d'])} d_g lies beyond h/d_g = "
                f"{PAPER_H_OVER_D_MAX:g}, the thickest layers measured: the forest's effect "
                "sets in only where the model has not been tested."
            )
        exceeds = t1f > t2
        c["theta1_exceeds_theta2"] = exceeds
        c["message"] = None
        if exceeds:
            c["message"] = (
                f"With the forest, theta1 = {t1f:.2f} deg exceeds theta2 = {t2:.2f} deg, which "
                "the paper never observed.  The curve then rises with h: tan theta goes from "
                "tan theta2 at h = 0 to tan theta1 at large h, so thick layers are more stable "
                f"than thin ones.  Below {t2:.2f} deg the forest holds a layer of any thickness; "
                f"between {t2:.2f} and {t1f:.2f} deg it holds only layers thicker than h(theta) "
                "(the table gives that minimum, not a maximum); above it, none.  The model "
                "overestimates the forest term for h < h_s, so thin layers are uncertain."
            )
            reasons.append(f"{curve}: theta1 with the forest exceeds theta2 (never observed).")
        curves[curve] = c

    angles = v.get("angles_deg") or _default_angles(curves)
    table = []
    for a in angles:
        row = {"angle_deg": a}
        for curve, c in curves.items():
            row[curve] = {
                "no_forest": _cell(
                    a, c["theta1_inf_deg"], c["theta2_deg"], c["lambda_mm"], grain_mm
                ),
                "forest": _cell(
                    a, c["theta1_forest_deg"], c["theta2_deg"], c["lambda_mm"], grain_mm
                ),
            }
        table.append(row)

    thickness_rows = []
    for h in v.get("thickness_mm", []):
        row = {"h_mm": h, "h_over_d": h / grain_mm}
        for curve, c in curves.items():
            row[curve] = {
                "theta_no_forest_deg": float(
                    theta_from_h(h, c["theta1_inf_deg"], c["theta2_deg"], c["lambda_mm"])
                ),
                "theta_forest_deg": float(
                    theta_from_h(h, c["theta1_forest_deg"], c["theta2_deg"], c["lambda_mm"])
                ),
            }
        row["beyond_data"] = row["h_over_d"] > PAPER_H_OVER_D_MAX
        if row["beyond_data"]:
            reasons.append(
                f"The requested thickness {h:g} mm is h/d_g = {_num(row['h_over_d'])}, beyond the "
                f"data's h/d_g <= {PAPER_H_OVER_D_MAX:g} (thicker layers develop a surface "
                "gradient, and eq. (4) is then untested)."
            )
        thickness_rows.append(row)

    return {
        "description": scenario.get("description", ""),
        "inputs": {
            "obstacle_diameter_mm": d_mm,
            "spacing_mm": spacing_mm,
            "lattice": lattice,
            "grain_diameter_mm": grain_mm,
            "bottom_source": bottom.get("source", "given directly"),
            "bottom_grain_diameter_mm": ref_grain,
            "collapse_slope": slope,
            "collapse_slope_ci95": [slope_lo, slope_hi],
            "alpha": alpha,
            "alpha_sd": alpha_sd,
        },
        "forest": {
            "obstacles_per_m2": obstacles_per_mm2(spacing_mm, lattice) * 1e6,
            "x_D_dg_density": x,
            "D_over_d": d_mm / grain_mm,
            "gap_over_d": (spacing_mm - d_mm) / grain_mm,
        },
        "h_s_mm": h_s_over_d * grain_mm,
        "h_s_ci95_mm": [h_s_ci[0] * grain_mm, h_s_ci[1] * grain_mm],
        "h_s_over_d": h_s_over_d,
        "h_s_source": h_s_source,
        "curves": curves,
        "table": table,
        "thickness": thickness_rows,
        "limits": limits,
        "extrapolation": bool(reasons),
        "extrapolation_reasons": reasons,
        "notes": notes,
    }


def bottom_from_fits(fits, dataset_id: str, where: str = "fits table") -> dict:
    """The bottom parameters of one plane without obstacles, from a fits table (DataFrame).

    Raises InputError when the dataset is absent, has obstacles, or lacks a curve.
    """
    rows = fits[fits["dataset"].astype(str) == str(dataset_id)]
    bare = fits[fits["nail_spacing_mm"].isna()] if "nail_spacing_mm" in fits else fits
    available = ", ".join(sorted(set(bare["dataset"].astype(str)))) or "none"
    if rows.empty:
        raise InputError(
            [
                Problem(
                    where, f"no dataset {dataset_id!r}", f"use one of: {available}", None, "dataset"
                )
            ],
            title="unknown dataset",
        )
    spacing = rows.get("nail_spacing_mm")
    if spacing is not None and spacing.notna().any():
        raise InputError(
            [
                Problem(
                    where,
                    f"dataset {dataset_id!r} is a plane with nails "
                    f"(spacing {float(spacing.dropna().iloc[0]):g} mm); the calculator needs the "
                    "bare bottom",
                    f"use a plane without nails: {available}",
                    None,
                    "dataset",
                )
            ],
            title="not a bare-bottom dataset",
        )
    out = {"source": f"dataset {dataset_id}", "grain_diameter_mm": None}
    problems = []
    for curve in CURVES:
        r = rows[rows["curve"] == curve]
        if r.empty:
            problems.append(
                Problem(
                    where,
                    f"dataset {dataset_id!r} has no {curve} row",
                    "rerun the fits",
                    None,
                    "curve",
                )
            )
            continue
        r = r.iloc[0]
        out["grain_diameter_mm"] = _number(r.get("grain_diameter_mm"))
        params = {
            k: _number(r.get(k))
            for k in ("theta1_deg", "theta2_deg", "lambda_mm", "theta1_lo_deg", "theta1_hi_deg")
        }
        ident = r.get("identified")
        if ident is not None and not (isinstance(ident, float) and math.isnan(ident)):
            params["identified"] = str(ident).strip().lower() in ("true", "1", "yes")
        out[curve] = params
    if problems:
        raise InputError(problems, title="incomplete fits")
    return out


def reference_dataset(fits, grain_diameter_mm: float, where: str = "fits table") -> str:
    """Id of the plane without nails fitted at this grain size (the first, sorted, if several).

    Raises InputError naming the grain sizes that do have a bare-bottom fit.
    """
    bare = fits[fits["nail_spacing_mm"].isna()] if "nail_spacing_mm" in fits else fits
    grains = bare["grain_diameter_mm"].astype(float)
    match = bare[np.isclose(grains, float(grain_diameter_mm), rtol=1e-6, atol=0.0)]
    if match.empty:
        have = ", ".join(f"{g:g}" for g in sorted(set(grains))) or "none"
        raise InputError(
            [
                Problem(
                    where,
                    f"no plane without nails at grain diameter {grain_diameter_mm:g} mm",
                    f"choose a reference grain diameter among: {have} (mm)",
                    None,
                    "grain_diameter_mm",
                )
            ],
            title="missing bottom reference",
        )
    return sorted(match["dataset"].astype(str))[0]


# --------------------------------------------------------------------------------------------
# Output: JSON, text, figure
# --------------------------------------------------------------------------------------------


def _rounded(obj):
    """Six significant digits for stable bytes; non-finite numbers become null."""
    if isinstance(obj, bool) or obj is None or isinstance(obj, str):
        return obj
    if isinstance(obj, int | float | np.floating | np.integer):
        f = float(obj)
        return float(f"{f:.6g}") if math.isfinite(f) else None
    if isinstance(obj, dict):
        return {k: _rounded(val) for k, val in obj.items()}
    if isinstance(obj, list | tuple):
        return [_rounded(val) for val in obj]
    raise TypeError(f"cannot serialise {type(obj).__name__}")


def result_to_json(result: dict) -> str:
    """The result as JSON text with stable formatting (identical bytes for identical inputs)."""
    return json.dumps(_rounded(result), indent=2, allow_nan=False) + "\n"


def _num(x: float, digits: int = 3) -> str:
    """`digits` significant figures, without an exponent between 1e-3 and 1e7 (readable mm)."""
    if x is None or not math.isfinite(x):
        return "inf" if x is not None and x > 0 else "n/a"
    if x == 0 or not 1e-3 <= abs(x) < 1e7:
        return f"{x:.{digits}g}"
    decimals = digits - 1 - math.floor(math.log10(abs(x)))
    return f"{round(x, decimals):.{max(0, decimals)}f}"


def _fmt_ci(ci, fmt=None) -> str:
    text = (fmt.format(c) if fmt else _num(c) for c in ci)
    return "[" + ", ".join(text) + "]"


def _fmt_cell(cell: dict, mark: str) -> str:
    if cell["holds"] == "any":
        return "any"
    if cell["holds"] == "none":
        return "none"
    prefix = "<= " if cell["holds"] == "up_to" else ">= "
    star = mark if cell["beyond_data"] else ""
    return f"{prefix}{_num(cell['h_mm'])}{star}"


def _wrap(text: str, bullet: str) -> str:
    return textwrap.fill(
        text, width=96, initial_indent=bullet, subsequent_indent=" " * len(bullet) or "  "
    )


def format_text(result: dict) -> str:
    """A human-readable report of ``scenario_result``."""
    inp, forest, curves = result["inputs"], result["forest"], result["curves"]
    lines = []
    if result["description"]:
        lines.append(result["description"])
    lines += [
        f"Forest: {inp['lattice']} lattice, obstacle diameter D = "
        f"{inp['obstacle_diameter_mm']:g} mm, spacing Delta = {inp['spacing_mm']:g} mm; "
        f"grains d_g = {inp['grain_diameter_mm']:g} mm",
        f"  {_num(forest['obstacles_per_m2'])} obstacles per m^2; D d_g n = "
        f"{forest['x_D_dg_density']:.4g} (D d_g / Delta^2 on a square lattice)",
        f"Bottom: {inp['bottom_source']}",
        f"Collapse slope (alpha h_s / d_g) = {_num(inp['collapse_slope'])} "
        f"{_fmt_ci(inp['collapse_slope_ci95'])} (95% CI)",
        "",
        "Limits of the data:",
    ]
    lines += [f"  {lim['message']}" for lim in result["limits"]]
    if result["extrapolation"]:
        lines.append("  EXTRAPOLATION: yes")
        lines += [_wrap(r, "  - ") for r in result["extrapolation_reasons"]]
    else:
        lines.append("  extrapolation: no")
    lines += [
        "",
        f"h_s = {_num(result['h_s_mm'])} mm {_fmt_ci(result['h_s_ci95_mm'])} "
        f"(= {_num(result['h_s_over_d'])} d_g; {result['h_s_source']})",
        "",
        f"{'':30}{'start':>24}{'stop':>24}",
    ]

    def row(label, fn):
        lines.append(f"{label:30}" + "".join(f"{fn(curves[c]):>24}" for c in CURVES))

    row("theta1 without forest (deg)", lambda c: f"{c['theta1_inf_deg']:.2f}")
    row("theta1 with forest (deg)", lambda c: f"{c['theta1_forest_deg']:.2f}")
    row("  95% CI (collapse slope)", lambda c: _fmt_ci(c["theta1_forest_ci95_deg"], "{:.2f}"))
    if all("theta1_forest_ci95_with_bottom_deg" in curves[c] for c in CURVES):
        row(
            "  95% CI (+ bottom fit)",
            lambda c: _fmt_ci(c["theta1_forest_ci95_with_bottom_deg"], "{:.2f}"),
        )
    row("shift delta theta1 (deg)", lambda c: f"{_num(c['delta_theta1_deg'])}")
    row("  95% CI", lambda c: _fmt_ci(c["delta_theta1_ci95_deg"]))
    row("theta2 (deg)", lambda c: f"{c['theta2_deg']:.2f}")
    row("lambda (mm)", lambda c: f"{_num(c['lambda_mm'])}")
    row("h_c eq. (6) (mm)", lambda c: f"{_num(c['h_c_eq6_mm'])}")
    row("  95% CI (alpha)", lambda c: _fmt_ci(c["h_c_eq6_ci95_mm"]))
    row("  h_c / d_g", lambda c: f"{_num(c['h_c_eq6_over_d'])}")
    row("h_c eq. (5), exact (mm)", lambda c: f"{_num(c['h_c_eq5_mm'])}")
    row("  95% CI (collapse slope)", lambda c: _fmt_ci(c["h_c_eq5_ci95_mm"]))
    for c in CURVES:
        if curves[c]["forest_dominates_at_all_thickness"]:
            lines.append(f"{c}: the forest term exceeds the bottom term even at h = 0 (h_c = 0).")
        if curves[c].get("message"):
            lines += ["", _wrap(f"{c}: {curves[c]['message']}", "")]

    lines += [
        "",
        "h(theta), mm: the thickest layer that stays at rest (start curve: above it flow starts;",
        "stop curve: the thickness left when an avalanche stops). 'any' = every thickness,",
        "'none' = no layer, '>=' = only layers at least that thick (theta1 > theta2),",
        f"* = beyond the data (h/d_g > {PAPER_H_OVER_D_MAX:g}).",
        f"{'theta (deg)':>11}  {'start, bare':>14}{'start, forest':>15}"
        f"{'stop, bare':>14}{'stop, forest':>15}",
    ]
    for r in result["table"]:
        cells = [_fmt_cell(r[c][k], "*") for c in CURVES for k in ("no_forest", "forest")]
        lines.append(
            f"{r['angle_deg']:>11g}  {cells[0]:>14}{cells[1]:>15}{cells[2]:>14}{cells[3]:>15}"
        )
    if result["thickness"]:
        lines += [
            "",
            "theta(h), deg: the steepest slope at which a layer of thickness h stays at rest.",
            f"{'h (mm)':>10}{'h/d_g':>9}  {'start, bare':>12}{'start, forest':>14}"
            f"{'stop, bare':>12}{'stop, forest':>14}",
        ]
        for r in result["thickness"]:
            vals = [r[c][k] for c in CURVES for k in ("theta_no_forest_deg", "theta_forest_deg")]
            star = " *" if r["beyond_data"] else ""
            lines.append(
                f"{r['h_mm']:>10g}{r['h_over_d']:>9.3g}  {vals[0]:>12.2f}{vals[1]:>14.2f}"
                f"{vals[2]:>12.2f}{vals[3]:>14.2f}{star}"
            )
    if result["notes"]:
        lines += ["", "Notes:"] + [_wrap(n, "  - ") for n in result["notes"]]
    return "\n".join(lines) + "\n"


def figure_data(result: dict) -> pd.DataFrame:
    """The curves the forest figure draws: theta(h) with and without the forest, per curve.

    Log-spaced h/d_g: the forest acts at large h/d_g while the bottom acts at small h/d_g.
    """
    curves = result["curves"]
    grain_mm = result["inputs"]["grain_diameter_mm"]
    h_c_max = max(curves[c]["h_c_eq5_over_d"] for c in CURVES)
    y_max = float(np.clip(3.0 * h_c_max, 5.0 * PAPER_H_OVER_D_MAX, 1e4))
    h_over_d = np.geomspace(0.1, y_max, 400)
    frames = []
    for curve in CURVES:
        c = curves[curve]
        h_mm = h_over_d * grain_mm
        frames.append(
            pd.DataFrame(
                {
                    "curve": curve,
                    "h_over_d": h_over_d,
                    "theta_without_forest_deg": theta_from_h(
                        h_mm, c["theta1_inf_deg"], c["theta2_deg"], c["lambda_mm"]
                    ),
                    "theta_with_forest_deg": theta_from_h(
                        h_mm, c["theta1_forest_deg"], c["theta2_deg"], c["lambda_mm"]
                    ),
                }
            )
        )
    return pd.concat(frames, ignore_index=True)


def forest_figure(result: dict):
    """h/d_g against theta with and without the forest, (a) start and (b) stop; 8.6 cm wide.

    Built on a bare matplotlib Figure with the Agg canvas, so no pyplot state is touched.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    cm = 1 / 2.54
    fig = Figure(figsize=(8.6 * cm, 11.0 * cm), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(2, 1, sharex=True)
    curves = result["curves"]
    data = figure_data(result)
    y_min, y_max = float(data["h_over_d"].min()), float(data["h_over_d"].max())
    theta_lo = min(min(c["theta1_inf_deg"], c["theta1_forest_deg"]) for c in curves.values())
    theta_hi = max(max(c["theta2_deg"], c["theta1_forest_deg"]) for c in curves.values())
    for ax, curve, tag in zip(axes, CURVES, ("a", "b"), strict=True):
        c = curves[curve]
        sel = data[data["curve"] == curve]
        h_over_d = sel["h_over_d"].to_numpy()
        bare, forest = sel["theta_without_forest_deg"], sel["theta_with_forest_deg"]
        ls = "--" if curve == "start" else "-"
        ax.plot(bare, h_over_d, color="0.45", ls=ls, lw=1.0, label="without forest")
        ax.plot(forest, h_over_d, color="C0", ls=ls, lw=1.4, label="with forest")
        ax.axhspan(PAPER_H_OVER_D_MAX, y_max, color="0.9", lw=0, zorder=0)
        ax.text(
            theta_hi + 0.8,
            PAPER_H_OVER_D_MAX * 1.15,
            r"beyond data ($h/d_g>20$)",
            fontsize=6,
            ha="right",
            va="bottom",
            color="0.35",
        )
        for t, col in ((c["theta1_inf_deg"], "0.45"), (c["theta1_forest_deg"], "C0")):
            ax.axvline(t, color=col, ls=":", lw=0.7)
        h_c = c["h_c_eq5_over_d"]
        if y_min < h_c < y_max:
            ax.axhline(h_c, color="C3", ls="-.", lw=0.7)
            ax.text(
                theta_hi + 0.8,
                h_c * 1.15,
                r"$h_c$ (eq. 5)",
                fontsize=6,
                ha="right",
                va="bottom",
                color="C3",
            )
        ax.set_yscale("log")
        ax.set_ylim(y_min, y_max)
        ax.set_xlim(theta_lo - 1.0, theta_hi + 1.0)
        ax.set_ylabel(r"$h/d_g$", fontsize=8)
        ax.set_title(f"({tag}) {curve}", fontsize=8, loc="left")
        ax.tick_params(labelsize=7)
        ax.legend(fontsize=6, frameon=False, loc="center right")
    axes[-1].set_xlabel(r"$\theta$ (deg)", fontsize=8)
    return fig


# --------------------------------------------------------------------------------------------
# Command line: the I/O edge (reads files, prints, exits)
# --------------------------------------------------------------------------------------------

_CLI_LABELS = {
    "obstacle_diameter_mm": "--obstacle-diameter-mm",
    "spacing_mm": "--spacing-mm",
    "grain_diameter_mm": "--grain-diameter-mm",
    "lattice": "--lattice",
    "alpha": "--alpha",
    "alpha_sd": "--alpha-sd",
    "angles_deg": "--angles-deg",
    "thickness_mm": "--thickness-mm",
    "slope": "--collapse-slope",
    "slope_ci95": "--collapse-slope-ci",
    **{
        f"{k}:{c}": f"--{k.split('_')[0]}-{c}-{k.split('_')[1]}"
        for k in ("theta1_deg", "theta2_deg", "lambda_mm")
        for c in CURVES
    },
    "start": "--theta1-start-deg/--theta2-start-deg/--lambda-start-mm",
    "stop": "--theta1-stop-deg/--theta2-stop-deg/--lambda-stop-mm",
}

EPILOG = """\
All lengths are in millimetres (a 0.2 m trunk is --obstacle-diameter-mm 200), angles in degrees.

Bottom parameters: either --dataset ID (a plane without nails in --fits, default
results/tables/fits.csv) or all six of --theta1-start-deg --theta2-start-deg --lambda-start-mm
--theta1-stop-deg --theta2-stop-deg --lambda-stop-mm.  Collapse slope: either --collapse
(default results/collapse.json) or --collapse-slope with --collapse-slope-ci LO HI.
When --grain-diameter-mm differs from the dataset's grain size, lambda is scaled in
proportion (lambda ~ d_g, the paper's Fig. 3b) and theta1, theta2 are kept, as the output notes.

Limits: the paper covers 1.5 <= D/d_g <= 15, 4 <= (Delta-D)/d_g <= 100 and h/d_g <= 20 on a
square lattice; outside, the output says so and flags "extrapolation": true.

Exit codes: 0 success, 2 bad input (one message, no traceback).

Example:
  python -m fakirplane forest --obstacle-diameter-mm 200 --spacing-mm 4000 \\
      --grain-diameter-mm 50 --dataset dg0.75_bottom --thickness-mm 500 --figure forest.pdf
"""


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="python -m fakirplane forest",
        description="How much a forest of obstacles (trunks, piles, nails) stabilises a granular "
        "layer on a slope: eqs. (3)-(6) of Benito et al., EPL 100, 34004 (2012).",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    g = p.add_argument_group("forest and grains (mm)")
    g.add_argument(
        "--obstacle-diameter-mm",
        type=float,
        required=True,
        metavar="D",
        help="obstacle (trunk, pile, nail) diameter D",
    )
    g.add_argument(
        "--spacing-mm",
        type=float,
        required=True,
        metavar="DELTA",
        help="centre-to-centre distance of nearest neighbours",
    )
    g.add_argument(
        "--lattice",
        default="square",
        choices=LATTICES,
        help="obstacle lattice: square (the paper's) or triangular (density "
        "2/(sqrt(3) Delta^2), beyond the paper; flagged)",
    )
    g.add_argument(
        "--grain-diameter-mm",
        type=float,
        metavar="D_G",
        help="grain diameter (default: the dataset's)",
    )
    b = p.add_argument_group("bare-bottom parameters")
    b.add_argument(
        "--fits",
        type=Path,
        default=Path("results/tables/fits.csv"),
        metavar="CSV",
        help="fits table (default: %(default)s)",
    )
    b.add_argument("--dataset", metavar="ID", help="id of a plane without nails in the fits table")
    for curve in CURVES:
        b.add_argument(
            f"--theta1-{curve}-deg",
            type=float,
            metavar="DEG",
            help=f"theta1 (thick-layer angle) of the {curve} curve",
        )
        b.add_argument(
            f"--theta2-{curve}-deg",
            type=float,
            metavar="DEG",
            help=f"theta2 (thin-layer angle) of the {curve} curve",
        )
        b.add_argument(
            f"--lambda-{curve}-mm", type=float, metavar="MM", help=f"lambda of the {curve} curve"
        )
    c = p.add_argument_group("collapse (Fig. 6) and drag coefficient")
    c.add_argument(
        "--collapse",
        type=Path,
        default=Path("results/collapse.json"),
        metavar="JSON",
        help="collapse summary (default: %(default)s)",
    )
    c.add_argument("--collapse-slope", type=float, help="slope alpha h_s / d_g (paper: 5.5)")
    c.add_argument(
        "--collapse-slope-ci",
        type=float,
        nargs=2,
        metavar=("LO", "HI"),
        help="95%% CI of the slope",
    )
    c.add_argument("--alpha", type=float, help="drag coefficient alpha (default 5)")
    c.add_argument("--alpha-sd", type=float, help="its standard deviation (default 1)")
    o = p.add_argument_group("output")
    o.add_argument(
        "--angles-deg",
        type=float,
        nargs="+",
        metavar="THETA",
        help="angles of the h(theta) table (default: a grid over theta1..theta2)",
    )
    o.add_argument(
        "--thickness-mm",
        type=float,
        nargs="+",
        metavar="H",
        help="thicknesses at which to give theta(h) with and without the forest",
    )
    o.add_argument("--json", action="store_true", help="print JSON instead of text")
    o.add_argument("--figure", type=Path, metavar="PATH", help="write the figure (pdf, png, svg)")
    return p


def _read_collapse(path: Path) -> dict:
    where = str(path)
    if not path.is_file():
        raise InputError(
            [
                Problem(
                    where,
                    "file not found",
                    "build it (make paper) or give --collapse-slope and --collapse-slope-ci",
                )
            ],
            "missing input",
        )
    try:
        data = json.loads(path.read_text(encoding="utf-8-sig"))
    except (json.JSONDecodeError, UnicodeDecodeError) as err:
        raise InputError(
            [Problem(where, f"not valid JSON: {err}", "rebuild it")], "bad input"
        ) from None
    missing = [k for k in ("slope", "slope_ci95") if not isinstance(data, dict) or k not in data]
    if missing:
        raise InputError(
            [Problem(where, f"missing key {k!r}", "rebuild it", None, k) for k in missing],
            "bad input",
        )
    return data


def _read_bottom(path: Path, dataset_id: str) -> dict:
    import pandas as pd

    where = str(path)
    if not path.is_file():
        raise InputError(
            [
                Problem(
                    where,
                    "file not found",
                    "build it (make paper) or give the six bottom parameters directly",
                )
            ],
            "missing input",
        )
    try:
        fits = pd.read_csv(path, dtype={"dataset": str})
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as err:
        raise InputError(
            [Problem(where, f"cannot read the table: {err}", "rebuild it")], "bad input"
        ) from None
    need = {"dataset", "curve", "theta1_deg", "theta2_deg", "lambda_mm"}
    if not need <= set(fits.columns):
        missing = ", ".join(sorted(need - set(fits.columns)))
        raise InputError([Problem(where, f"missing columns: {missing}", "rebuild it")], "bad input")
    return bottom_from_fits(fits, dataset_id, where=where)


def _inputs_from_args(args) -> tuple[dict, dict, dict]:
    direct = {
        curve: {
            k: getattr(args, f"{k.split('_')[0]}_{curve}_{k.split('_')[1]}")
            for k in ("theta1_deg", "theta2_deg", "lambda_mm")
        }
        for curve in CURVES
    }
    given = [v for c in direct.values() for v in c.values() if v is not None]
    problems = []
    if args.dataset and given:
        problems.append(
            Problem(
                "command line: --dataset",
                "both --dataset and direct bottom parameters were given",
                "give one or the other",
            )
        )
    elif not args.dataset and len(given) != 6:
        problems.append(
            Problem(
                "command line: --dataset",
                f"the bare-bottom parameters are missing or incomplete ({len(given)} of 6 given)",
                "give --dataset ID, or "
                "all of --theta1-/--theta2-{start,stop}-deg and "
                "--lambda-{start,stop}-mm",
            )
        )
    if (args.collapse_slope is None) != (args.collapse_slope_ci is None):
        problems.append(
            Problem(
                "command line: --collapse-slope",
                "--collapse-slope and --collapse-slope-ci go together",
                "give both, or neither to read --collapse",
            )
        )
    if problems:
        raise InputError(problems, "invalid command line")

    if args.dataset:
        bottom = _read_bottom(args.fits, args.dataset)
    else:
        bottom = {"source": "given directly", "grain_diameter_mm": None, **direct}
    if args.collapse_slope is not None:
        collapse = {"slope": args.collapse_slope, "slope_ci95": list(args.collapse_slope_ci)}
    else:
        collapse = _read_collapse(args.collapse)
    scenario = {
        "obstacle_diameter_mm": args.obstacle_diameter_mm,
        "spacing_mm": args.spacing_mm,
        "lattice": args.lattice,
    }
    optional = {
        "grain_diameter_mm": args.grain_diameter_mm,
        "alpha": args.alpha,
        "alpha_sd": args.alpha_sd,
        "angles_deg": args.angles_deg,
        "thickness_mm": args.thickness_mm,
    }
    scenario.update({k: val for k, val in optional.items() if val is not None})
    return scenario, bottom, collapse


def save_figure(fig, path) -> None:
    """Save with fixed metadata so identical inputs give identical bytes."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    suffix = path.suffix.lower()
    metadata = {
        "pdf": {"CreationDate": None, "ModDate": None, "Producer": None},
        "png": {"Software": None},
        "svg": {"Date": None},
    }.get(suffix.lstrip("."), {})
    fig.savefig(path, metadata=metadata, dpi=300)


def main(argv=None) -> int:
    parser = _parser()
    args = parser.parse_args(argv)  # argparse itself exits 2 on a malformed command line
    try:
        scenario, bottom, collapse = _inputs_from_args(args)
        result = scenario_result(
            scenario, bottom, collapse, where="command line", labels=_CLI_LABELS
        )
        if args.figure is not None:
            if args.figure.suffix.lower() not in (".pdf", ".png", ".svg"):
                raise InputError(
                    [
                        Problem(
                            "command line: --figure",
                            f"unsupported figure type {args.figure.suffix!r}",
                            "use .pdf, .png or .svg",
                        )
                    ],
                    "invalid command line",
                )
            save_figure(forest_figure(result), args.figure)
    except InputError as err:
        print(err.render(), file=sys.stderr)
        return 2
    sys.stdout.write(result_to_json(result) if args.json else format_text(result))
    return 0
