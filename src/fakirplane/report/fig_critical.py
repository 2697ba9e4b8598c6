"""Fig. 7, the critical thickness: the exact crossover of eq. (5), h_c/d_g against
Delta^2/(D d_g), with the scaling of eq. (6).

Log-log: layers thinner than h_c are held mostly by the bottom, thicker ones by the forest.  A
(grain size, plane, curve) without crossover (``science.collapse.critical``: the forest term is
larger at every thickness) has no h_c to plot; it is marked on the bottom edge and said so in the
legend, never drawn at a number.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import matplotlib as mpl
import numpy as np
import pandas as pd
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from ..domain import parse_flag
from .style import (
    BLACK,
    CURVE_SYMBOLS,
    GREY,
    as_float,
    data_frame,
    data_row,
    errorbar,
    fakir_plane_styles,
    figure_style,
    legend,
    line_rows,
    marker_kw,
    new_figure,
    no_data,
    pin_ticks,
    plane_key,
    plane_legend_entries,
    plane_point_row,
    require_columns,
    short_number,
)

HC_COLUMNS = (
    "grain_diameter_mm",
    "nail_spacing_mm",
    "nail_diameter_mm",
    "curve",
    "h_c_over_d",
)
# Delta^2 / (D d_g): either name is accepted (science.collapse.critical.critical_height writes the
# second).
HC_X_COLUMNS = ("delta2_over_D_dg", "spacing2_over_D_dg")
NO_CROSSOVER_LABEL = "no crossover"
UNBOUNDED_LABEL = "bound not reached"


def _log_log_axes(ax, x_range: tuple[float, float], y_range: tuple[float, float]) -> None:
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlim(*x_range)
    ax.set_ylim(*y_range)
    for axis in (ax.xaxis, ax.yaxis):
        # Plain numbers at 1, 2, 5 x 10^k: the default labels every minor tick here.
        axis.set_major_locator(mpl.ticker.LogLocator(base=10, subs=(1.0, 2.0, 5.0)))
        axis.set_major_formatter(mpl.ticker.FuncFormatter(lambda v, _: f"{v:g}"))
        axis.set_minor_locator(mpl.ticker.LogLocator(base=10, subs=np.arange(2, 10)))
        axis.set_minor_formatter(mpl.ticker.NullFormatter())


def _crossover(record: Mapping) -> bool:
    """The table's crossover flag (a table without it: every finite h_c is a crossover)."""
    return parse_flag(record.get("crossover", True), missing=False)


def _plot_planes(ax, table, styles, x_column, y_floor, top) -> tuple[list[dict], bool]:
    """Each plane's h_c with its interval (a mark on the bottom edge where there is no
    crossover): the plotted rows, and whether an interval reaches 0 or infinity."""
    rows: list[dict] = []
    unbounded = False
    for record in table.to_dict("records"):
        plane = plane_key(record["nail_diameter_mm"], record["nail_spacing_mm"])
        x, y = as_float(record[x_column]), as_float(record["h_c_over_d"])
        if not (math.isfinite(x) and x > 0 and plane in styles):
            continue
        st = styles[plane]
        curve = record["curve"]
        if not _crossover(record):
            # No number: a mark on the bottom edge, at its Delta^2/(D d_g).
            ax.plot(
                [x], [y_floor], linestyle="none", clip_on=False, zorder=4,
                **marker_kw("v", st["color"], curve),
            )  # fmt: skip
            rows.append(
                data_row(
                    series=f"{st['label'].replace('$', '')} {curve}",
                    kind="no_crossover",
                    dataset=record.get("dataset"),
                    curve=curve,
                    grain_diameter_mm=as_float(record["grain_diameter_mm"]),
                    nail_diameter_mm=plane[0],
                    nail_spacing_mm=plane[1],
                    x_quantity=x_column,
                    x=x,
                    y_quantity="h_c_over_d",
                )
            )
            continue
        if not (math.isfinite(y) and y > 0):
            continue
        lo, hi = as_float(record.get("h_c_over_d_lo")), as_float(record.get("h_c_over_d_hi"))
        has_ci = not (math.isnan(lo) or math.isnan(hi))
        # On a log axis a bound at or below 0, or at infinity, is drawn to the edge.
        bar_lo, bar_hi = max(lo, y_floor), min(hi, top)
        unbounded |= has_ci and (hi == math.inf or lo <= 0)
        errorbar(
            ax,
            [x],
            [y],
            [bar_lo if has_ci else lo],
            [bar_hi if has_ci else hi],
            marker_kw(st["marker"], st["color"], curve),
            st["color"],
        )
        rows.append(
            plane_point_row("", st, record, plane, has_ci, (x_column, x), ("h_c_over_d", y, lo, hi))
        )
    return rows, unbounded


def _plot_references(ax, x_column, x_range, prediction_slope, alpha, h_over_d_max, legend_items):
    """Eq. (6) at slope k and the thickest layer measured, with their legend entries: the
    plotted rows.  ``legend_items``: the (handles, labels) lists they are appended to."""
    handles, labels = legend_items
    rows: list[dict] = []
    line_x = np.geomspace(*x_range, 2)
    if prediction_slope is not None and math.isfinite(prediction_slope):
        ax.plot(line_x, prediction_slope * line_x, color=BLACK, linewidth=0.9, zorder=1)
        handles.append(Line2D([], [], color=BLACK, linewidth=0.9))
        with_alpha = rf", $\alpha={short_number(alpha)}$" if math.isfinite(alpha) else ""
        labels.append(rf"eq. (6), $k={prediction_slope:.3g}${with_alpha}")
        rows += line_rows(
            line_x,
            [prediction_slope * xi for xi in line_x],
            series="eq. (6)",
            kind="fit",
            x_quantity=x_column,
            y_quantity="h_c_over_d",
        )
    if h_over_d_max is not None:
        ax.axhline(h_over_d_max, color=GREY, linewidth=0.7, linestyle=":", zorder=0)
        handles.append(Line2D([], [], color=GREY, linewidth=0.7, linestyle=":"))
        labels.append(rf"$h/d_g={short_number(h_over_d_max)}$, thickest measured")
        rows += line_rows(
            line_x,
            [h_over_d_max] * len(line_x),
            series="largest measured h/d_g",
            kind="reference",
            x_quantity=x_column,
            y_quantity="h_c_over_d",
        )
    return rows


def fig_hc(
    critical: pd.DataFrame,
    summary: Mapping[str, Any] | None = None,
    prediction_slope: float | None = None,
    h_over_d_max: float | None = 20.0,
) -> tuple[Figure, pd.DataFrame]:
    """Critical thickness h_c/d_g (eq. 5, exact) against Delta^2/(D d_g), log-log, with eq. (6).

    Eq. (6) reads h_c/d_g ~ k Delta^2/(D d_g) with k = (tan theta2 - tan theta1)/alpha, a
    constant in the paper's argument. prediction_slope is k; by default the median over the
    table of h_c_scaling_over_d / (Delta^2/(D d_g)) (h_c_over_d where the table has no scaling
    column), i.e. the typical k of the data. summary (the collapse summary) only adds its alpha
    to the legend. Optional columns h_c_over_d_lo / _hi give the error bars; a bound at 0 or
    infinity is drawn to the edge of the axes. Rows whose ``crossover`` is false are marked on
    the bottom edge. h_over_d_max draws the thickest layer measured (None: not drawn).
    """
    what = "critical height table (results/tables/critical_height.csv)"
    fix = "use the table of fakirplane.science.collapse.critical.critical_height"
    require_columns(critical, HC_COLUMNS, what, fix)
    x_column = next((c for c in HC_X_COLUMNS if c in critical.columns), None)
    if x_column is None:
        require_columns(critical, HC_X_COLUMNS[:1], what, fix)
    table = critical
    alpha = as_float((summary or {}).get("alpha"))
    styles = fakir_plane_styles(table)
    x_all = pd.to_numeric(table[x_column], errors="coerce").to_numpy(dtype=float)
    y_all = pd.to_numeric(table["h_c_over_d"], errors="coerce").to_numpy(dtype=float)
    crossing = np.array([_crossover(r) for r in table.to_dict("records")], dtype=bool)
    good = np.isfinite(x_all) & np.isfinite(y_all) & (x_all > 0) & (y_all > 0) & crossing
    scaling_column = "h_c_scaling_over_d" if "h_c_scaling_over_d" in table else "h_c_over_d"
    k_all = pd.to_numeric(table[scaling_column], errors="coerce").to_numpy(dtype=float) / x_all
    k_good = k_all[np.isfinite(k_all) & (k_all > 0)]
    if prediction_slope is None and k_good.size:
        prediction_slope = float(np.median(k_good))
    y_floor = float(y_all[good].min()) / 3.0 if good.any() else 1.0
    y_ceiling = float(y_all[good].max()) * 3.0 if good.any() else 10.0
    top = max(y_ceiling, 1.5 * (h_over_d_max or 0.0))
    placed = np.isfinite(x_all) & (x_all > 0)
    with figure_style():
        fig = new_figure(2.6)
        ax = fig.add_subplot()
        pin_ticks(ax)
        rows, unbounded = _plot_planes(ax, table, styles, x_column, y_floor, top)
        handles, labels = plane_legend_entries(styles)
        if (~crossing & placed).any():
            handles.append(Line2D([], [], linestyle="none", **marker_kw("v", GREY, "stop")))
            labels.append(NO_CROSSOVER_LABEL)
        if unbounded:
            handles.append(Line2D([], [], color=GREY, linewidth=0.6))
            labels.append(UNBOUNDED_LABEL)
        if placed.any():
            x_lo, x_hi = float(x_all[placed].min()) / 1.5, float(x_all[placed].max()) * 1.5
            rows += _plot_references(
                ax,
                x_column,
                (x_lo, x_hi),
                prediction_slope,
                alpha,
                h_over_d_max,
                (handles, labels),
            )
            _log_log_axes(ax, (x_lo, x_hi), (y_floor, top))
        else:
            no_data(ax, "no critical heights")
        ax.set_xlabel(r"$\Delta^2/(D\,d_g)$")
        ax.set_ylabel(r"$h_c/d_g$ (eq. 5)")
        # The data rise from lower left to upper right: the lower right corner is free.
        legend(ax, handles, labels, loc="lower right", title=CURVE_SYMBOLS)
    return fig, data_frame(rows)
