"""The forest calculator's physics: how much a forest of trunks or piles stabilises a layer.

The model is eqs. (3)-(6) of Benito et al. (2012).  A forest of cylinders of diameter D, with
n obstacles per unit area, adds a friction term to the pile angle theta1 (eq. 3)

    tan theta1(forest) = tan theta1_inf + alpha h_s D n,

and the paper's collapse (its Fig. 6) measures alpha h_s = slope * d_g (slope ~ 5.5), so

    tan theta1(forest) = tan theta1_inf + slope * x,   x = D d_g n   (n = 1/Delta^2, square).

The layer law (eq. 4) keeps theta2 and lambda of the bare bottom and uses theta1(forest).  The
flowing thickness is h_s = (slope / alpha) d_g with alpha = 5 +- 1 (Albert et al. 1999).  The
critical thickness above which the forest matters (``science.collapse.critical``) is the crossover
of the bottom term of eq. (4) with the forest term of eq. (3), eq. (5) solved exactly, and its
scaling form, eq. (6).  In both, theta1 is theta1(forest): tan theta2 - tan theta1(forest) is the
amplitude of the bottom term of eq. (4), as for the fitted planes.  When the forest term is at
least the bottom term already at h = 0 (theta1(forest) >= theta2 is the extreme case), there is
no crossover: the forest wins at every thickness, and the result says so instead of giving h_c.

Lattices.  The paper's nails stand on a square lattice (n = 1/Delta^2 for nearest-neighbour
spacing Delta).  A triangular lattice with the same nearest-neighbour spacing holds
n = 2 / (sqrt(3) Delta^2), 15 % more obstacles; the drag-per-obstacle argument of eq. (2) then
gives the same formulas with Delta^2 replaced by 1/n.  That assumes the obstacles still act
independently, which the paper did not test, so a triangular forest is flagged as beyond it.

Pure: dictionaries, tables and numbers in, a result dictionary out (its text, JSON and figure
are in ``fakirplane.report``, its command line in ``fakirplane.cli.forest``).
"""

from __future__ import annotations

import math

from ...domain import (
    bottom_rows,
    fakir_rows,
    forest_abscissa,
    obstacles_per_mm2,
    parse_flag,
    same_grain,
    scatter_caveat,
)
from ...errors import InputError, Problem
from ..collapse.critical import CROSSOVER, critical_thickness_eq6_mm, crossover_thickness
from ..law import h_from_theta, theta1_on_plane_deg, theta_from_h
from ..stats import Z95
from .inputs import CURVES, DEFAULT_ALPHA, DEFAULT_ALPHA_SD, check_inputs, finite_number

# The paper's experiments (its set-up section): nails of D = 2 mm at Delta = 10 sqrt(2) and
# 5 sqrt(2) mm, glass beads of d_g = 0.13 to 1.2 mm. It states the ranges they cover as
# "1.5 <~ D/d_g <~ 15 and 4 <~ (Delta - D)/d_g <~ 100", rounded: its own finest beads give
# D/d_g = 15.4. A range here is the stated one widened to hold the paper's own design.
PAPER_NAIL_DIAMETER_MM = 2.0
PAPER_NAIL_SPACINGS_MM = (5.0 * math.sqrt(2.0), 10.0 * math.sqrt(2.0))
PAPER_GRAIN_DIAMETERS_MM = (0.13, 1.2)


def _paper_range(stated: tuple[float, float], values: list[float]) -> tuple[float, float]:
    return (min(stated[0], *values), max(stated[1], *values))


PAPER_D_OVER_D_RANGE = _paper_range(
    (1.5, 15.0), [PAPER_NAIL_DIAMETER_MM / g for g in PAPER_GRAIN_DIAMETERS_MM]
)
PAPER_GAP_OVER_D_RANGE = _paper_range(
    (4.0, 100.0),
    [
        (s - PAPER_NAIL_DIAMETER_MM) / g
        for s in PAPER_NAIL_SPACINGS_MM
        for g in PAPER_GRAIN_DIAMETERS_MM
    ],
)
# ...and by its thickness data.
PAPER_H_OVER_D_MAX = 20.0
# A value equal to a bound but for rounding (the same ratio computed two ways) is inside.
RANGE_TOLERANCE = 1e-9


# --------------------- Eq. (3) and what a curve holds (h_c, eqs. (5) and (6):
# science.collapse.critical)


def _crossover_at_slope(theta1_inf_deg, theta2_deg, lambda_mm, slope, x):
    """Eq. (5) with theta1(forest) taken at the same slope as the forest term."""
    theta1_deg = theta1_on_plane_deg(theta1_inf_deg, slope * x)
    tan = math.tan(math.radians(theta1_deg)), math.tan(math.radians(theta2_deg))
    return crossover_thickness(tan[0], tan[1], slope * x, lambda_mm)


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


# --------------------------------------------------------------------------------- The scenario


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


def readable_number(x: float | None, digits: int = 3) -> str:
    """A number in a result's messages and text: `digits` significant figures, without an
    exponent between 1e-3 and 1e7 (readable mm)."""
    if x is None or not math.isfinite(x):
        return "inf" if x is not None and x > 0 else "n/a"
    if x == 0 or not 1e-3 <= abs(x) < 1e7:
        return f"{x:.{digits}g}"
    decimals = digits - 1 - math.floor(math.log10(abs(x)))
    return f"{round(x, decimals):.{max(0, decimals)}f}"


def range_check(quantity, value, low, high, text, against: str = "the paper's range") -> dict:
    """Whether a value lies inside the range the data covered, said in words (``against``
    names that range); None for a missing bound."""
    slack = RANGE_TOLERANCE * abs(value)
    inside = (low is None or value >= low - slack) and (high is None or value <= high + slack)
    if low is not None and high is not None:
        lo_text, hi_text = f"{low:.3g}", f"{high:.3g}"
        rng = lo_text if lo_text == hi_text else f"{lo_text}-{hi_text}"
    else:
        rng = f">= {low:.3g}" if high is None else f"<= {high:.3g}"
    where = "inside" if inside else "OUTSIDE"
    return {
        "quantity": quantity,
        "value": value,
        "range": [low, high],
        "inside": inside,
        "message": f"{text} = {readable_number(value)} is {where} {against} {rng}",
    }


def _flowing_thickness(v: dict, collapse: dict) -> tuple[float, list[float], str]:
    """h_s / d_g = slope / alpha, its 95 % CI and where it comes from.

    The collapse summary's own value is used when it was made with the same alpha, so the
    pipeline quotes one number; otherwise the slope CI and alpha's sd are combined here in log
    space, which keeps the interval positive.
    """
    slope, (slope_lo, slope_hi) = v["slope"], v["slope_ci95"]
    alpha, alpha_sd = v["alpha"], v["alpha_sd"]
    slope_sd = (slope_hi - slope_lo) / (2 * Z95)
    same_alpha = math.isclose(
        alpha, finite_number(collapse.get("alpha", DEFAULT_ALPHA)) or math.nan
    ) and math.isclose(
        alpha_sd, finite_number(collapse.get("alpha_sd", DEFAULT_ALPHA_SD)) or math.nan
    )
    if (
        finite_number(collapse.get("h_s_over_d")) is not None
        and collapse.get("h_s_over_d_ci95") is not None
        and same_alpha
    ):
        h_s_ci = [float(c) for c in collapse["h_s_over_d_ci95"]]
        return float(collapse["h_s_over_d"]), h_s_ci, "collapse summary"
    h_s_over_d = slope / alpha
    rel = math.hypot(slope_sd / slope, alpha_sd / alpha) if slope > 0 else math.inf
    h_s_ci = [h_s_over_d * math.exp(-Z95 * rel), h_s_over_d * math.exp(Z95 * rel)]
    return h_s_over_d, h_s_ci, f"slope / alpha, alpha = {alpha:g} +- {alpha_sd:g}"


def _curve_result(curve, p, lambda_scale, v, x, notes, reasons) -> dict:
    """theta1 with the forest and h_c (eqs. 5, 6) of one curve; appends its notes and reasons."""
    slope, (slope_lo, slope_hi) = v["slope"], v["slope_ci95"]
    alpha, alpha_sd, grain_mm = v["alpha"], v["alpha_sd"], v["grain_diameter_mm"]
    t1, t2, lam = p["theta1_deg"], p["theta2_deg"], p["lambda_mm"] * lambda_scale
    t1f = theta1_on_plane_deg(t1, slope * x)
    t1f_lo, t1f_hi = (theta1_on_plane_deg(t1, s * x) for s in (slope_lo, slope_hi))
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

    # Eq. (6), the scaling, CI from alpha (log-normal, so it stays positive).
    a_lo, a_hi = (
        alpha * math.exp(-Z95 * alpha_sd / alpha),
        alpha * math.exp(Z95 * alpha_sd / alpha),
    )
    h6, h6_lo, h6_hi = (
        critical_thickness_eq6_mm(t1f, t2, a, x, grain_mm) for a in (alpha, a_hi, a_lo)
    )
    c["h_c_eq6_mm"] = h6
    c["h_c_eq6_over_d"] = h6 / grain_mm
    c["h_c_eq6_ci95_mm"] = [h6_lo, h6_hi]

    # Eq. (5), exactly; CI from the slope, which enters both theta1(forest) and the forest
    # term: h_c falls as the slope grows.  An end of the slope interval without a crossover
    # bounds h_c by 0 (the forest wins everywhere) or infinity (no forest effect).
    h5 = _crossover_at_slope(t1, t2, lam, slope, x)
    c["crossover"] = h5.crossover
    c["crossover_regime"] = h5.regime
    c["h_c_eq5_mm"] = h5.h_c_mm
    c["h_c_eq5_over_d"] = h5.h_c_mm / grain_mm
    c["h_c_eq5_ci95_mm"] = [math.nan, math.nan]
    if h5.crossover:
        ends = [_crossover_at_slope(t1, t2, lam, s, x) for s in (slope_hi, slope_lo)]
        lo = ends[0].h_c_mm if ends[0].regime == CROSSOVER else 0.0
        hi = ends[1].h_c_mm if ends[1].regime == CROSSOVER else math.inf
        c["h_c_eq5_ci95_mm"] = [lo, hi]
    # An h_c beyond the thickest layers measured is the model's answer where it was never
    # tested: an extrapolation, as a requested thickness there is (_thickness_rows).
    if h5.crossover and c["h_c_eq5_over_d"] > PAPER_H_OVER_D_MAX:
        reasons.append(
            f"{curve}: h_c (eq. 5) = {readable_number(c['h_c_eq5_over_d'])} d_g lies beyond "
            f"h/d_g = {PAPER_H_OVER_D_MAX:g}, the thickest layers measured: the forest's effect "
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
    return c


# The two planes compared, by the key of their theta1 in a curve's result.
WITHOUT_AND_WITH = (("no_forest", "theta1_inf_deg"), ("forest", "theta1_forest_deg"))


def _angle_table(angles, curves: dict, grain_mm: float) -> list[dict]:
    """h(theta) at each angle, with and without the forest, per curve."""
    table = []
    for a in angles:
        row = {"angle_deg": a}
        for curve, c in curves.items():
            row[curve] = {
                plane: _cell(a, c[theta1], c["theta2_deg"], c["lambda_mm"], grain_mm)
                for plane, theta1 in WITHOUT_AND_WITH
            }
        table.append(row)
    return table


def _thickness_rows(thicknesses, curves: dict, grain_mm: float, reasons: list) -> list[dict]:
    """theta(h) at each thickness, with and without the forest; flags h beyond the data."""
    rows = []
    for h in thicknesses:
        row = {"h_mm": h, "h_over_d": h / grain_mm}
        for curve, c in curves.items():
            row[curve] = {
                f"theta_{plane}_deg": float(
                    theta_from_h(h, c[theta1], c["theta2_deg"], c["lambda_mm"])
                )
                for plane, theta1 in WITHOUT_AND_WITH
            }
        row["beyond_data"] = row["h_over_d"] > PAPER_H_OVER_D_MAX
        if row["beyond_data"]:
            reasons.append(
                f"The requested thickness {h:g} mm is h/d_g = {readable_number(row['h_over_d'])}, "
                f"beyond the data's h/d_g <= {PAPER_H_OVER_D_MAX:g} (thicker layers develop a "
                "surface gradient, and eq. (4) is then untested)."
            )
        rows.append(row)
    return rows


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
    labels: input key -> the name the user typed it under (an option on the command line).

    Raises InputError listing every bad input.  Where the bottom was fitted on another grain
    size, lambda is scaled by d_g / d_g(reference), since lambda is proportional to d_g
    (the paper's Fig. 3b); theta1 and theta2 are taken as they are, which the notes say.
    """
    v = check_inputs(scenario, bottom, collapse, where, labels or {})
    d_mm, spacing_mm, grain_mm = v["obstacle_diameter_mm"], v["spacing_mm"], v["grain_diameter_mm"]
    lattice = v["lattice"]
    x = forest_abscissa(d_mm, spacing_mm, grain_mm, lattice)
    notes: list[str] = []
    reasons: list[str] = []

    ref_grain = finite_number(bottom.get("grain_diameter_mm"))
    lambda_scale = 1.0
    if ref_grain is not None and ref_grain > 0 and not same_grain(ref_grain, grain_mm):
        lambda_scale = grain_mm / ref_grain
        notes.append(
            f"The bottom parameters come from grains of {ref_grain:g} mm; for {grain_mm:g} mm "
            f"grains lambda is scaled by {lambda_scale:.4g} (lambda is proportional to d_g, "
            "Fig. 3b), while theta1 and theta2 are used unchanged: a real material on a real "
            "slope needs its own bottom parameters."
        )

    # Limits of the data, in words.
    limits = [
        range_check("D_over_d", d_mm / grain_mm, *PAPER_D_OVER_D_RANGE, "D/d_g"),
        range_check(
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

    caveat = scatter_caveat(collapse)
    h_s_over_d, h_s_ci, h_s_source = _flowing_thickness(v, collapse)
    curves = {
        curve: _curve_result(curve, v["curves"][curve], lambda_scale, v, x, notes, reasons)
        for curve in CURVES
    }
    table = _angle_table(v.get("angles_deg") or _default_angles(curves), curves, grain_mm)
    thickness_rows = _thickness_rows(v.get("thickness_mm", []), curves, grain_mm, reasons)

    return {
        "description": scenario.get("description", ""),
        "inputs": {
            "obstacle_diameter_mm": d_mm,
            "spacing_mm": spacing_mm,
            "lattice": lattice,
            "grain_diameter_mm": grain_mm,
            "bottom_source": bottom.get("source", "given directly"),
            "bottom_grain_diameter_mm": ref_grain,
            "collapse_slope": v["slope"],
            "collapse_slope_ci95": list(v["slope_ci95"]),
            # only where the collapse could not estimate its planes' scatter
            **({"collapse_scatter_caveat": caveat} if caveat else {}),
            "alpha": v["alpha"],
            "alpha_sd": v["alpha_sd"],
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


# --------------------------------------------------------- The bare bottom, from the fits table


def bottom_from_fits(fits, dataset_id: str, where: str = "fits table") -> dict:
    """The bottom parameters of one plane without obstacles, from a fits table (DataFrame).

    Raises InputError when the dataset is absent, has obstacles, or lacks a curve.
    """
    rows = fits[fits["dataset"].astype(str) == str(dataset_id)]
    available = ", ".join(sorted(set(bottom_rows(fits)["dataset"].astype(str)))) or "none"
    if rows.empty:
        fix = f"use one of: {available}"
        problem = Problem(where, f"no dataset {dataset_id!r}", fix, None, "dataset")
        raise InputError([problem], title="unknown dataset")
    fakir = fakir_rows(rows)
    if any(fakir):
        spacing = rows.get("nail_spacing_mm")
        spacing_mm = math.nan if spacing is None else float(spacing[fakir].iloc[0])
        which = f" (spacing {spacing_mm:g} mm)" if math.isfinite(spacing_mm) else ""
        message = (
            f"dataset {dataset_id!r} is a plane with nails{which}; the calculator needs the "
            "bare bottom"
        )
        problem = Problem(
            where, message, f"use a plane without nails: {available}", None, "dataset"
        )
        raise InputError([problem], title="not a bare-bottom dataset")
    out = {"source": f"dataset {dataset_id}", "grain_diameter_mm": None}
    problems = []
    for curve in CURVES:
        r = rows[rows["curve"] == curve]
        if r.empty:
            missing = f"dataset {dataset_id!r} has no {curve} row"
            problems.append(Problem(where, missing, "rerun the fits", None, "curve"))
            continue
        r = r.iloc[0]
        out["grain_diameter_mm"] = finite_number(r.get("grain_diameter_mm"))
        params = {
            k: finite_number(r.get(k))
            for k in ("theta1_deg", "theta2_deg", "lambda_mm", "theta1_lo_deg", "theta1_hi_deg")
        }
        ident = parse_flag(r.get("identified"), missing=None)
        if ident is not None:
            params["identified"] = ident
        out[curve] = params
    if problems:
        raise InputError(problems, title="incomplete fits")
    return out


def reference_dataset(fits, grain_diameter_mm: float, where: str = "fits table") -> str:
    """Id of the plane without nails fitted at this grain size (the first, sorted, if several).

    Raises InputError naming the grain sizes that do have a bare-bottom fit.
    """
    bare = bottom_rows(fits)
    grains = bare["grain_diameter_mm"].astype(float)
    match = bare[grains.map(lambda g: same_grain(g, grain_diameter_mm)).astype(bool)]
    if match.empty:
        have = ", ".join(f"{g:g}" for g in sorted(set(grains))) or "none"
        message = f"no plane without nails at grain diameter {grain_diameter_mm:g} mm"
        fix = f"choose a reference grain diameter among: {have} (mm)"
        problem = Problem(where, message, fix, None, "grain_diameter_mm")
        raise InputError([problem], title="missing bottom reference")
    return sorted(match["dataset"].astype(str))[0]
