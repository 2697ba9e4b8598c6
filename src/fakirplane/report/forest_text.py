"""The forest calculator's result in words and as JSON: what ``python -m fakirplane forest`` prints.

``format_text`` is the report a person reads; ``result_to_json`` the same result as stable JSON
(six significant digits, keys in the order of the result), the format of results/forest/*.json.
"""

from __future__ import annotations

import textwrap

from ..io.files import json_text
from ..science.collapse.critical import FOREST_EVERYWHERE, NO_FOREST_EFFECT, UNDETERMINED
from ..science.forest.calculator import CURVES, PAPER_H_OVER_D_MAX, readable_number


def result_to_json(result: dict) -> str:
    """The result as JSON text with stable formatting (identical bytes for identical inputs)."""
    return json_text(result, digits=6, sort_keys=False)


def _fmt_ci(ci, fmt=None) -> str:
    text = (fmt.format(c) if fmt else readable_number(c) for c in ci)
    return "[" + ", ".join(text) + "]"


def _fmt_cell(cell: dict, mark: str) -> str:
    if cell["holds"] == "any":
        return "any"
    if cell["holds"] == "none":
        return "none"
    prefix = "<= " if cell["holds"] == "up_to" else ">= "
    star = mark if cell["beyond_data"] else ""
    return f"{prefix}{readable_number(cell['h_mm'])}{star}"


# Why a curve has no critical thickness, by the regime of science.collapse.critical.
_NO_CROSSOVER = {
    FOREST_EVERYWHERE: "no crossover: the forest term is at least the bottom term already at "
    "h = 0, so the forest dominates at every thickness",
    NO_FOREST_EFFECT: "no crossover: the forest does not raise theta1, so it never dominates",
    UNDETERMINED: "no crossover could be computed (an input is not a number)",
}


def _hc_text(curve: dict, text: str) -> str:
    """h_c or its interval, or "none" where eq. (5) has no crossover."""
    return text if curve["crossover"] else "none"


def _wrap(text: str, bullet: str) -> str:
    return textwrap.fill(
        text, width=96, initial_indent=bullet, subsequent_indent=" " * len(bullet) or "  "
    )


def _curve_rows(curves: dict) -> list[str]:
    """theta1 with and without the forest, theta2, lambda and h_c side by side, start and stop."""
    lines = [f"{'':30}{'start':>24}{'stop':>24}"]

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
    row("shift delta theta1 (deg)", lambda c: f"{readable_number(c['delta_theta1_deg'])}")
    row("  95% CI", lambda c: _fmt_ci(c["delta_theta1_ci95_deg"]))
    row("theta2 (deg)", lambda c: f"{c['theta2_deg']:.2f}")
    row("lambda (mm)", lambda c: f"{readable_number(c['lambda_mm'])}")
    row("h_c eq. (6), scaling (mm)", lambda c: f"{readable_number(c['h_c_eq6_mm'])}")
    row("  95% CI (alpha)", lambda c: _fmt_ci(c["h_c_eq6_ci95_mm"]))
    row("  h_c / d_g", lambda c: f"{readable_number(c['h_c_eq6_over_d'])}")
    row("h_c eq. (5), exact (mm)", lambda c: _hc_text(c, readable_number(c["h_c_eq5_mm"])))
    row("  95% CI (collapse slope)", lambda c: _hc_text(c, _fmt_ci(c["h_c_eq5_ci95_mm"])))
    for c in CURVES:
        if not curves[c]["crossover"]:
            lines.append(_wrap(f"{c}: {_NO_CROSSOVER[curves[c]['crossover_regime']]}.", ""))
        if curves[c].get("message"):
            lines += ["", _wrap(f"{c}: {curves[c]['message']}", "")]
    return lines


def _tables(result: dict) -> list[str]:
    """The h(theta) table, and the theta(h) table when thicknesses were asked for."""
    lines = [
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
    return lines


def format_text(result: dict) -> str:
    """A human-readable report of ``science.forest.calculator.scenario_result``."""
    inp, forest = result["inputs"], result["forest"]
    lines = []
    if result["description"]:
        lines.append(result["description"])
    lines += [
        f"Forest: {inp['lattice']} lattice, obstacle diameter D = "
        f"{inp['obstacle_diameter_mm']:g} mm, spacing Delta = {inp['spacing_mm']:g} mm; "
        f"grains d_g = {inp['grain_diameter_mm']:g} mm",
        f"  {readable_number(forest['obstacles_per_m2'])} obstacles per m^2; D d_g n = "
        f"{forest['x_D_dg_density']:.4g} (D d_g / Delta^2 on a square lattice)",
        f"Bottom: {inp['bottom_source']}",
        f"Collapse slope (alpha h_s / d_g) = {readable_number(inp['collapse_slope'])} "
        f"{_fmt_ci(inp['collapse_slope_ci95'])} (95% CI)",
        *(
            [_wrap(inp["collapse_scatter_caveat"], "  ")]
            if "collapse_scatter_caveat" in inp
            else []
        ),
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
        f"h_s = {readable_number(result['h_s_mm'])} mm {_fmt_ci(result['h_s_ci95_mm'])} "
        f"(= {readable_number(result['h_s_over_d'])} d_g; {result['h_s_source']})",
        "",
        *_curve_rows(result["curves"]),
        "",
        *_tables(result),
    ]
    if result["notes"]:
        lines += ["", "Notes:"] + [_wrap(n, "  - ") for n in result["notes"]]
    return "\n".join(lines) + "\n"
