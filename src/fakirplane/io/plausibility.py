"""Physical plausibility of a dataset, before any fit: unit slips that pass every format check.

A log written in kilograms, or a plane measured in metres, parses cleanly and fits to nothing
(every curve unidentified): its numbers are valid, their units are not. The checks here compare
the quantities of a dataset with each other, where a wrong unit shows by a factor of 10 to
1000: the plane's dimensions with the grain size, and the layer each pour makes (h/d_g, from
its mass, the plane and the packing) with the range of a granular layer. Each problem names
the file, the line, the key and the likely unit. The ranges are domain rules (domain.py).
"""

from __future__ import annotations

import math

from ..domain import (
    PLANE_MIN_GRAINS,
    PLANE_MIN_MM,
    POUR_H_OVER_D_RANGE,
    POUR_H_OVER_D_TYPICAL,
    mm_per_g,
)
from ..errors import Problem
from ..words import noun_for

PLANE_KEYS = ("plane_length_mm", "plane_width_mm")

# Unit slips that move h/d_g of a pour, with the factor that undoes each (applied to h/d_g).
SLIPS = (
    ("mass_g is in kilograms (multiply the masses by 1000)", 1e3),
    ("mass_g is in milligrams (divide the masses by 1000)", 1e-3),
    ("plane_length_mm and plane_width_mm are in centimetres (multiply both by 10)", 1e-2),
    ("plane_length_mm or plane_width_mm is in centimetres (multiply it by 10)", 1e-1),
    ("grain_diameter_mm is in centimetres (multiply it by 10)", 1e-1),
)


def _number(value) -> float | None:
    ok = isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)
    return float(value) if ok and value > 0 else None


def plane_problems(data: dict, filename: str, lines: dict[str, int]) -> list[Problem]:
    """The plane's dimensions against metres and against the grain size (dataset.yaml)."""
    problems = []
    grain = _number(data.get("grain_diameter_mm"))
    for key in PLANE_KEYS:
        value = _number(data.get(key))
        if value is None:
            continue
        if value < PLANE_MIN_MM:
            problems.append(
                Problem(
                    filename,
                    f"'{key}' = {value:g} mm is not a plane: below {PLANE_MIN_MM:g} mm, the "
                    f"length looks like metres ({value:g} m = {value * 1e3:g} mm)",
                    f"give {key} in millimetres, e.g. {key}: {value * 1e3:g}",
                    line=lines.get(key),
                    key=key,
                )
            )
        elif grain is not None and value < PLANE_MIN_GRAINS * grain:
            problems.append(
                Problem(
                    filename,
                    f"'{key}' = {value:g} mm holds only {value / grain:.3g} grains of "
                    f"grain_diameter_mm = {grain:g}: a layer needs at least {PLANE_MIN_GRAINS}",
                    f"check both units: {key} and grain_diameter_mm are in millimetres",
                    line=lines.get(key),
                    key=key,
                )
            )
    return problems


def pour_h_over_d(mass_g: float, metadata: dict) -> float:
    """h/d_g of the layer a pour of ``mass_g`` spreads over the plane at the nominal packing."""
    return mass_g * mm_per_g(metadata) / metadata["grain_diameter_mm"]


def likely_slips(h_over_d: list[float]) -> list[str]:
    """The unit slips whose correction lands the median of these h/d_g among real pours."""
    ordered = sorted(h_over_d)
    median = ordered[len(ordered) // 2]
    low, high = POUR_H_OVER_D_TYPICAL
    return [what for what, factor in SLIPS if low <= median * factor <= high]


def _runs_text(runs: list[int]) -> str:
    return f"{noun_for(len(runs), 'run')} {', '.join(map(str, runs))}"


def pour_problems(pours: list[tuple[int, int, float]], filename: str, metadata: dict):
    """The layer of every pour, (line, run, mass_g), against the range of a granular layer:
    one problem for the pours below it and one for those above, each with the likely slip.
    ``metadata`` must be a validated dataset.yaml (with its grain size and plane)."""
    low, high = POUR_H_OVER_D_RANGE
    layers = [(line, run, pour_h_over_d(mass, metadata)) for line, run, mass in pours]
    problems = []
    for side, outside in (
        ("thinner than", [p for p in layers if p[2] < low]),
        ("thicker than", [p for p in layers if p[2] > high]),
    ):
        if not outside:
            continue
        values = [p[2] for p in outside]
        bound = low if side == "thinner than" else high
        slips = likely_slips(values)
        fix = (
            "likely: " + "; or ".join(slips)
            if slips
            else "check the poured mass_g and the units of grain_diameter_mm, plane_length_mm "
            "and plane_width_mm in dataset.yaml"
        )
        low_txt, high_txt = f"{min(values):.3g}", f"{max(values):.3g}"
        span = low_txt if low_txt == high_txt else f"{low_txt} to {high_txt}"
        problems.append(
            Problem(
                filename,
                f"the pour of {_runs_text([p[1] for p in outside])} ({len(outside)} of "
                f"{len(layers)}) makes a layer of h/d_g = {span}, {side} {bound:g} d_g "
                f"(a granular layer is {low:g} to {high:g} grains thick; h = mass / (grain "
                "density x packing fraction x plane area))",
                fix,
                line=outside[0][0],
                column="mass_g",
            )
        )
    return problems
