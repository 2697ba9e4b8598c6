"""The planner's figure: the collapse slope's predicted sd against the runs per dataset, for the
design and the best candidate of each kind of addition, with the replicates' RMSE on it.

Drawn from a plan (``study.planning.plan``, or the JSON it is saved as), one column wide.
"""

from __future__ import annotations

import re

import pandas as pd
from matplotlib import ticker
from matplotlib.figure import Figure

from .style import (
    BLACK,
    BLUE,
    GREEN,
    GREY,
    MARKER_SIZE,
    ORANGE,
    PURPLE,
    VERMILLION,
    data_frame,
    data_row,
    errorbar,
    figure_style,
    new_figure,
    no_data,
    pin_ticks,
)

COLORS = (BLACK, BLUE, VERMILLION, GREEN, PURPLE)
# Plain-text names of the plan (its text output), drawn with the paper's symbols.
_PLAIN = re.compile(r"h0/d_g|d_g|Delta|\bD(?= =)")
_SYMBOL = {"h0/d_g": r"$h_0/d_g$", "d_g": r"$d_g$", "Delta": r"$\Delta$", "D": r"$D$"}


def with_symbols(text: str) -> str:
    """A name of the plan's text with the symbols of the paper (d_g, Delta, h0/d_g, D)."""
    return _PLAIN.sub(lambda m: _SYMBOL[m.group(0)], text)


def planning_figure(result: dict) -> tuple[Figure, pd.DataFrame]:
    """Predicted sd of the collapse slope against runs per dataset (log-log), with the floor the
    planes' scatter tau leaves, the target, and the checked answer's RMSE (95 % interval)."""
    curves = pd.DataFrame(
        result["sd_against_runs"], columns=["design", "runs_per_dataset", "slope_sd"]
    )
    rows: list[dict] = []
    with figure_style():
        fig = new_figure(3.9)
        ax = fig.add_subplot()
        pin_ticks(ax)
        if curves.empty:
            no_data(ax, "the design does not identify the collapse slope")
        else:
            _draw_curves(ax, curves, rows)
            _draw_reference_lines(ax, result, curves, rows)
            _draw_checked(ax, result, rows)
            ax.set_xscale("log")
            ax.set_yscale("log")
            for axis, subs in (
                (ax.xaxis, (1.0, 2.0, 5.0)),
                (ax.yaxis, (1.0, 1.5, 2.0, 3.0, 5.0, 7.0)),
            ):
                axis.set_major_locator(ticker.LogLocator(subs=subs))
                axis.set_major_formatter(ticker.FormatStrFormatter("%g"))
                axis.set_minor_formatter(ticker.NullFormatter())
            fig.legend(loc="outside lower center", ncols=1, handlelength=2.4)
        ax.set_xlabel(r"runs per dataset, $N$")
        ax.set_ylabel(r"sd of the collapse slope $\alpha h_s/d_g$")
    return fig, data_frame(rows)


def _draw_curves(ax, curves: pd.DataFrame, rows: list[dict]) -> None:
    for i, (name, sub) in enumerate(curves.groupby("design", sort=False)):
        color = COLORS[i % len(COLORS)]
        label = ("predicted from the Fisher information: " if i == 0 else "") + with_symbols(name)
        ax.plot(
            sub["runs_per_dataset"],
            sub["slope_sd"],
            color=color,
            linewidth=1.2 if i == 0 else 0.8,
            linestyle="-" if i == 0 else (0, (4, 2)),
            label=label,
            zorder=2,
        )
        for n, sd in zip(sub["runs_per_dataset"], sub["slope_sd"], strict=True):
            rows.append(
                data_row(
                    series=name,
                    kind="fit",
                    parameter="collapse_slope",
                    x_quantity="runs_per_dataset",
                    x=float(n),
                    y_quantity="predicted_slope_sd",
                    y=float(sd),
                )
            )


def _reference_line(ax, rows, y: float, series: str, label: str, **style) -> None:
    ax.axhline(y, zorder=1, label=label, **style)
    rows.append(
        data_row(
            series=series,
            kind="reference",
            y=float(y),
            y_quantity="predicted_slope_sd",
            parameter="collapse_slope",
        )
    )


def _draw_reference_lines(ax, result: dict, curves: pd.DataFrame, rows: list[dict]) -> None:
    slope = result["fast"]["slope"]
    floor = slope.get("floor_sd")
    if floor:
        label = rf"floor of this design: $\tau/|x|$, $\tau$ = {slope['tau']:.3g}"
        _reference_line(
            ax, rows, floor, "floor tau/|x|", label, color=GREY, linewidth=0.7, linestyle=":"
        )
    target = (result.get("targets") or {}).get("slope")
    if target:
        _reference_line(
            ax,
            rows,
            target["target_sd"],
            "target",
            f"target: sd {target['target_sd']:.3g}",
            color=ORANGE,
            linewidth=0.9,
            linestyle="-.",
        )


def _draw_checked(ax, result: dict, rows: list[dict]) -> None:
    checked = result.get("checked")
    if not checked or not checked["slope"]:
        return
    points = pd.DataFrame(checked["slope"])
    style = {
        "marker": "o",
        "markersize": MARKER_SIZE,
        "markeredgecolor": BLACK,
        "markerfacecolor": "white",
        "color": BLACK,
    }
    errorbar(
        ax,
        points["runs_per_dataset"],
        points["rmse"],
        points["rmse_lo"],
        points["rmse_hi"],
        style,
        BLACK,
        zorder=4,
    )
    ax.plot(
        [],
        [],
        linestyle="none",
        label=f"simulated RMSE, {checked['n_replicates']} replicates (95% interval)",
        **style,
    )
    for r in checked["slope"]:
        rows.append(
            data_row(
                series="simulated RMSE",
                kind="point",
                parameter="collapse_slope",
                x_quantity="runs_per_dataset",
                x=float(r["runs_per_dataset"]),
                y_quantity="slope_rmse",
                y=r["rmse"],
                y_lo=r["rmse_lo"],
                y_hi=r["rmse_hi"],
            )
        )
