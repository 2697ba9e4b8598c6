"""Figs. 5 and 6, the collapse: how much the nails raise tan theta1, per spacing and together.

Fig. 5 draws tan theta1 - tan theta1(inf) against d_g with one line through the origin per
nail spacing; Fig. 6 against D d_g / Delta^2, where all planes fall on one line (the collapse),
drawn with its 95% band. Both read the collapse points table and the collapse summary
(results/collapse.json).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np
import pandas as pd
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from ..domain import scatter_caveat
from ..science.stats import Z95
from ..words import plural
from .style import (
    BLACK,
    CURVE_SYMBOLS,
    add_unidentified_ci_entry,
    all_finite,
    as_float,
    data_frame,
    data_row,
    fakir_plane_styles,
    figure_style,
    legend,
    legend_order,
    new_figure,
    no_data,
    pin_ticks,
    plane_key,
    plane_legend_entries,
    plane_point_row,
    point_with_ci,
    require_columns,
    start_stop_handles,
)

COLLAPSE_COLUMNS = (
    "grain_diameter_mm",
    "nail_diameter_mm",
    "nail_spacing_mm",
    "curve",
    "delta_tan_theta1",
    "delta_tan_theta1_sd",
    "x_D_dg_over_spacing2",
)


def _check_collapse(points: pd.DataFrame) -> None:
    require_columns(
        points,
        COLLAPSE_COLUMNS,
        "collapse points (results/tables/collapse_points.csv)",
        "use the table of fakirplane.science.collapse.weighted_line.collapse_points",
    )


def _collapse_points(ax, rows, panel, table, x_column, x_quantity, styles) -> None:
    """The points of the collapse table against ``x_column``, with their 95% bars."""
    for record in table.to_dict("records"):
        plane = plane_key(record["nail_diameter_mm"], record["nail_spacing_mm"])
        curve = record["curve"]
        x = as_float(record[x_column])
        y = as_float(record["delta_tan_theta1"])
        sd = as_float(record["delta_tan_theta1_sd"])
        if not (all_finite(x, y) and plane in styles):
            continue
        lo, hi = y - Z95 * sd, y + Z95 * sd
        style = styles[plane]
        has_ci = point_with_ci(ax, x, y, lo, hi, style["marker"], style["color"], curve)
        rows.append(
            plane_point_row(
                panel,
                style,
                record,
                plane,
                has_ci,
                (x_quantity, x),
                ("delta_tan_theta1", y, lo, hi),
            )
        )


def _ci_pair(value: Any) -> tuple[float, float]:
    """A [lo, hi] interval of the collapse summary (NaN, NaN when it is not given)."""
    if isinstance(value, (list, tuple, np.ndarray)) and len(value) == 2:
        return as_float(value[0]), as_float(value[1])
    return math.nan, math.nan


def _line_rows(line_x, slope: float, ci: tuple[float, float], x_quantity: str, **identity):
    """The data rows of a fitted line through the origin, with the band of its slope's CI."""
    lo, hi = ci
    return [
        data_row(
            kind="fit",
            identified=all_finite(lo, hi),
            x_quantity=x_quantity,
            x=x,
            y_quantity="delta_tan_theta1",
            y=slope * x,
            y_lo=lo * x,
            y_hi=hi * x,
            **identity,
        )
        for x in line_x
    ]


def fig5(collapse_points: pd.DataFrame, summary: Mapping[str, Any]) -> tuple[Figure, pd.DataFrame]:
    """Delta tan(theta1) against d_g per nail spacing, with the per-spacing lines through 0."""
    _check_collapse(collapse_points)
    table = collapse_points
    styles = fakir_plane_styles(table)
    rows: list[dict] = []
    grains = pd.to_numeric(table["grain_diameter_mm"], errors="coerce").to_numpy(dtype=float)
    g_max = float(np.nanmax(grains)) if np.isfinite(grains).any() else 1.0
    with figure_style():
        fig = new_figure(2.6)
        ax = fig.add_subplot()
        pin_ticks(ax)
        _collapse_points(ax, rows, "", table, "grain_diameter_mm", "grain_diameter_mm", styles)
        handles, labels = [], []
        line_x = np.array([0.0, 1.08 * g_max])
        for plane in legend_order(styles):
            st = styles[plane]
            entry = _spacing_entry(summary, plane)
            slope = as_float(entry.get("slope_per_mm")) if entry else math.nan
            label = st["label"]
            if math.isfinite(slope):
                lo, hi = _ci_pair(entry.get("slope_ci95"))
                ax.plot(line_x, slope * line_x, color=st["color"], linewidth=0.9, zorder=2)
                label += f": slope {slope:.3f} mm$^{{-1}}$"
                rows += _line_rows(
                    line_x,
                    slope,
                    (lo, hi),
                    "grain_diameter_mm",
                    series=f"{st['label'].replace('$', '')} fit",
                    nail_diameter_mm=plane[0],
                    nail_spacing_mm=plane[1],
                )
            handles.append(
                (
                    *start_stop_handles(st["marker"], st["color"]),
                    Line2D([], [], color=st["color"], linewidth=0.9),
                )
            )
            labels.append(label)
        _add_unidentified_points_entry(rows, handles, labels)
        _finish_axes(ax, handles, labels, line_x[-1], r"$d_g$ (mm)", not rows, summary)
    return fig, data_frame(rows)


def _spacing_entry(summary: Mapping[str, Any], plane: tuple[float, float]) -> dict | None:
    """The per-spacing line of one plane in the collapse summary (an entry that gives no nail
    diameter stands for every diameter)."""
    for entry in summary.get("per_spacing", []):
        diameter = entry.get("nail_diameter_mm")
        if not all_finite(diameter):
            diameter = plane[0]
        if plane_key(diameter, entry.get("nail_spacing_mm")) == plane:
            return entry
    return None


def _finish_axes(ax, handles, labels, x_right, x_label, empty: bool, summary=None) -> None:
    """The legend, the zero line and the labels both collapse figures share; where the planes
    could not tell their scatter about the line, a note that the slopes' intervals assume it
    is 0."""
    if empty:
        no_data(ax, "no fakir-plane fits")
    elif summary is not None and scatter_caveat(summary):
        n = summary.get("n_planes")
        ax.text(
            0.98,
            0.03,
            f"{plural(n, 'plane', in_words=False)}: scatter about the line unknown;\n"
            r"intervals assume $\tau = 0$",
            transform=ax.transAxes,
            ha="right",
            va="bottom",
            fontsize="x-small",
            color="0.3",
        )
    ax.axhline(0.0, color="0.6", linewidth=0.4, zorder=0)
    ax.set_xlim(0, x_right)
    ax.set_xlabel(x_label)
    ax.set_ylabel(r"$\tan\theta_1-\tan\theta_1^\infty$")
    legend(ax, handles, labels, loc="upper left", title=CURVE_SYMBOLS)


def _add_unidentified_points_entry(rows, handles, labels) -> None:
    if any(r["kind"] == "point" and r["identified"] is False for r in rows):
        add_unidentified_ci_entry(handles, labels)


def fig6(collapse_points: pd.DataFrame, summary: Mapping[str, Any]) -> tuple[Figure, pd.DataFrame]:
    """Delta tan(theta1) against D d_g / Delta^2 with the collapse line and its 95% band."""
    _check_collapse(collapse_points)
    table = collapse_points
    styles = fakir_plane_styles(table)
    xs = pd.to_numeric(table["x_D_dg_over_spacing2"], errors="coerce").to_numpy(dtype=float)
    x_max = float(np.nanmax(xs)) if np.isfinite(xs).any() else 0.05
    rows: list[dict] = []
    with figure_style():
        fig = new_figure(2.6)
        ax = fig.add_subplot()
        pin_ticks(ax)
        _collapse_points(
            ax, rows, "", table, "x_D_dg_over_spacing2", "x_D_dg_over_spacing2", styles
        )
        handles, labels = plane_legend_entries(styles)
        _add_unidentified_points_entry(rows, handles, labels)
        slope = as_float(summary.get("slope"))
        lo, hi = _ci_pair(summary.get("slope_ci95"))
        line_x = np.linspace(0.0, 1.08 * x_max, 2)
        if math.isfinite(slope):
            if all_finite(lo, hi):
                band = ax.fill_between(
                    line_x, lo * line_x, hi * line_x, color="0.8", linewidth=0, zorder=0
                )
                handles.append(band)
                labels.append(f"95% CI [{lo:.2f}, {hi:.2f}]")
            ax.plot(line_x, slope * line_x, color=BLACK, linewidth=0.9, zorder=1)
            handles.insert(len(styles), Line2D([], [], color=BLACK, linewidth=0.9))
            labels.insert(len(styles), f"fit: slope {slope:.2f}")
            rows += _line_rows(
                line_x, slope, (lo, hi), "x_D_dg_over_spacing2", series="collapse fit"
            )
        empty = not any(r["kind"] == "point" for r in rows)
        _finish_axes(ax, handles, labels, line_x[-1], r"$D\,d_g/\Delta^2$", empty, summary)
    return fig, data_frame(rows)
