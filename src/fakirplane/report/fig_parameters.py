"""Fig. 3, the fitted parameters of the plane without nails against the grain size.

(a) tan theta1 and tan theta2, (b) lambda, start and stop, with their 95% CIs and the line
lambda = d_g.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from ..domain import CURVES, bottom_rows
from .style import (
    BLACK,
    BLUE,
    CURVE_SYMBOLS,
    VERMILLION,
    add_unidentified_ci_entry,
    as_float,
    data_frame,
    data_row,
    figure_style,
    legend,
    line_rows,
    new_figure,
    no_data,
    panel_label,
    pin_ticks,
    point_with_ci,
    require_fits,
    start_stop_handles,
)


def _plotted_parameter(row: dict, name: str) -> tuple[str, float, float, float]:
    """(quantity, value, lo, hi) of one fitted parameter as drawn: lambda in mm, the angles as
    their tangents."""
    if name == "lambda":
        lam, lo, hi = (as_float(row[c]) for c in ("lambda_mm", "lambda_lo_mm", "lambda_hi_mm"))
        return "lambda_mm", lam, lo, hi
    tan, lo, hi = (
        math.tan(math.radians(as_float(row[c])))
        for c in (f"{name}_deg", f"{name}_lo_deg", f"{name}_hi_deg")
    )
    return f"tan_{name}", tan, lo, hi


def fig3(fits: pd.DataFrame) -> tuple[Figure, pd.DataFrame]:
    """(a) tan(theta1) and tan(theta2), (b) lambda against d_g, planes without nails only.

    Error bars are the 95% CIs of the fits; a parameter whose CI is not defined is drawn as a
    hollow grey symbol with no bar. The line lambda = d_g is drawn in (b).
    """
    require_fits(fits)
    bottom = bottom_rows(fits)
    bottom = bottom.assign(_grain=pd.to_numeric(bottom["grain_diameter_mm"], errors="coerce"))
    bottom = bottom.sort_values(["_grain", "curve", "dataset"], kind="mergesort")
    grains = bottom["_grain"].to_numpy(dtype=float)
    grains = grains[np.isfinite(grains)]
    g_max = float(grains.max()) if grains.size else 1.0
    # Start and stop at one d_g would hide each other: shift them apart by 1% of the axis.
    dodge = {"start": -0.01 * g_max, "stop": 0.01 * g_max}
    params = {
        "a": (
            ("theta1", "^", BLUE, r"$\tan\theta_1$"),
            ("theta2", "o", VERMILLION, r"$\tan\theta_2$"),
        ),
        "b": (("lambda", "o", BLACK, r"$\lambda$"),),
    }
    rows: list[dict] = []
    with figure_style():
        fig = new_figure(4.0)
        axes = dict(zip("ab", fig.subplots(2, 1, sharex=True), strict=True))
        for panel, ax in axes.items():
            pin_ticks(ax)
            handles, labels = [], []
            for name, marker, color, label in params[panel]:
                for curve in CURVES:
                    for row in bottom[bottom["curve"] == curve].to_dict("records"):
                        grain = as_float(row["grain_diameter_mm"])
                        quantity, value, lo, hi = _plotted_parameter(row, name)
                        if not (math.isfinite(grain) and math.isfinite(value)):
                            continue
                        x = grain + dodge[curve]
                        has_ci = point_with_ci(ax, x, value, lo, hi, marker, color, curve)
                        rows.append(
                            data_row(
                                panel=panel,
                                series=f"{quantity} {curve}",
                                kind="point",
                                dataset=str(row["dataset"]),
                                curve=curve,
                                grain_diameter_mm=grain,
                                identified=has_ci,
                                x_quantity="grain_diameter_mm",
                                x=x,
                                y_quantity=quantity,
                                y=value,
                                y_lo=lo,
                                y_hi=hi,
                            )
                        )
                handles.append(start_stop_handles(marker, color))
                labels.append(label)
            if panel == "b":
                line_x = np.array([0.0, 1.1 * g_max])
                ax.plot(line_x, line_x, color=BLACK, linewidth=0.8, zorder=1)
                handles.append(Line2D([], [], color=BLACK, linewidth=0.8))
                labels.append(r"$\lambda=d_g$")
                rows += line_rows(
                    line_x,
                    line_x,
                    panel="b",
                    series="lambda = d_g",
                    kind="reference",
                    x_quantity="grain_diameter_mm",
                    y_quantity="lambda_mm",
                )
                ax.set_ylabel(r"$\lambda$ (mm)")
                ax.set_xlabel(r"$d_g$ (mm)")
                ax.set_ylim(bottom=0)
            else:
                ax.set_ylabel(r"$\tan\theta_1$, $\tan\theta_2$")
                ax.set_ylim(bottom=0)
            if any(r["panel"] == panel and r["identified"] is False for r in rows):
                add_unidentified_ci_entry(handles, labels)
            if not any(r["panel"] == panel and r["kind"] == "point" for r in rows):
                no_data(ax, "no fits on a plane without nails")
            # lambda rises to the upper right; its legend goes where the data are not.
            legend(
                ax,
                handles,
                labels,
                loc="upper right" if panel == "a" else "lower right",
                title=CURVE_SYMBOLS if panel == "a" else None,
            )
            panel_label(ax, panel)
        axes["a"].set_xlim(0, 1.12 * g_max)
    return fig, data_frame(rows)
