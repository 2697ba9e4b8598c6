"""Figs. 2 and 4, the stability curves: h/d_g against theta with the fitted law.

Fig. 2 shows several grain sizes on the plane without nails, Fig. 4 one grain size on every
plane, start (a) and stop (b) apart. Points carry their 95% bars; a fit whose CI is not defined
is drawn grey.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence

import matplotlib as mpl
import numpy as np
import pandas as pd
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from ..domain import CURVES, is_fakir_spacing, same_grain
from ..errors import InputError, Problem
from ..science import law as law_module
from ..science.stats import Z95
from .style import (
    BLACK,
    CURVE_SYMBOLS,
    GRAIN_COLORS,
    GRAIN_MARKERS,
    GREY,
    LINESTYLE,
    all_finite,
    as_float,
    data_frame,
    data_row,
    errorbar,
    figure_style,
    is_identified,
    legend,
    legend_order,
    marker_kw,
    new_figure,
    pin_ticks,
    plane_key,
    plane_styles,
    require_columns,
    require_fits,
    short_number,
    start_stop_handles,
)

# The columns of the points tables the curves are drawn from.
POINTS_DRAWN = ("dataset", "curve", "angle_deg", "h_over_d", "h_over_d_sd")


def _curve_law(row: Mapping) -> str:
    """The law a fit row was fitted with (the hyperbolic law when the table does not say)."""
    value = row.get("law", "hyperbolic")
    if not isinstance(value, str) or value not in law_module.LAWS:
        return "hyperbolic"
    return value


def _points_frame(points: pd.DataFrame | Sequence[pd.DataFrame]) -> pd.DataFrame:
    """One points table from one or several, its columns checked."""
    if isinstance(points, pd.DataFrame):
        table = points
    else:
        tables = list(points)
        table = pd.concat(tables, ignore_index=True) if tables else pd.DataFrame()
    if table.empty and not len(table.columns):
        table = pd.DataFrame(columns=list(POINTS_DRAWN))
    require_columns(
        table,
        POINTS_DRAWN,
        "points table (results/series/<series>/points.csv)",
        "use the points table of the fits stage"
        " (fakirplane.science.thickness.weighings.thickness_points)",
    )
    return table


def _grain_and_plane(
    metadata: Mapping[str, Mapping], dataset: str
) -> tuple[float, tuple[float, float]]:
    """The grain diameter (mm) and plane key of a dataset, from its dataset.yaml."""
    meta = metadata.get(dataset)
    if meta is None:
        raise InputError(
            [
                Problem(
                    "dataset metadata",
                    f"no metadata for dataset '{dataset}' found in the points tables",
                    "pass the dataset.yaml metadata of every dataset whose points are drawn",
                )
            ],
            title="cannot draw figure",
        )
    grain = as_float(meta.get("grain_diameter_mm"))
    return grain, plane_key(meta.get("nail_diameter_mm"), meta.get("nail_spacing_mm"))


def _fit_row(fits: pd.DataFrame, dataset: str, curve: str) -> dict | None:
    match = fits[(fits["dataset"].astype(str) == str(dataset)) & (fits["curve"] == curve)]
    if match.empty:
        return None
    return match.iloc[0].to_dict()


def _fit_curve(
    row: Mapping, grain_mm: float, h_over_d_max: float, n: int = 161
) -> tuple[np.ndarray, np.ndarray] | None:
    """Samples (theta_deg, h/d_g) of a fitted stability curve, from h = 0 to h_over_d_max."""
    t1, t2, lam = (
        as_float(row.get("theta1_deg")),
        as_float(row.get("theta2_deg")),
        as_float(row.get("lambda_mm")),
    )
    if not (all_finite(t1, t2, lam) and lam >= 0 and math.isfinite(grain_mm) and grain_mm > 0):
        return None
    h_over_d = np.linspace(0.0, h_over_d_max, n)
    theta = np.asarray(
        law_module.theta_from_h(h_over_d * grain_mm, t1, t2, lam, law=_curve_law(row)), dtype=float
    )
    keep = np.isfinite(theta)
    if not np.any(keep):
        return None
    return theta[keep], h_over_d[keep]


def _select_grains(
    available: Sequence[float], wanted: Iterable[float], config_key: str, planes: str
) -> list[float]:
    """The available grain size matching each wanted one; every unmatched one is reported."""
    chosen, problems = [], []
    have = ", ".join(short_number(g) for g in sorted(available)) or "none"
    for grain in wanted:
        match = next((g for g in available if same_grain(g, as_float(grain))), None)
        if match is not None:
            chosen.append(match)
            continue
        problems.append(
            Problem(
                "config/config.yaml",
                f"no dataset {planes} has grain_diameter_mm = {short_number(as_float(grain))} "
                f"(datasets {planes} have: {have})",
                f"set {config_key} to grain sizes present in the raw data",
                key=config_key,
            )
        )
    if problems:
        raise InputError(problems, title="cannot draw figure")
    return chosen


def _h_over_d_top(points: pd.DataFrame) -> float:
    """The top of the h/d_g axis: a little above the thickest layer shown."""
    values = pd.to_numeric(points["h_over_d"], errors="coerce").to_numpy(dtype=float)
    values = values[np.isfinite(values)]
    if values.size == 0:
        return 20.0
    return float(max(1.0, 1.08 * values.max()))


def _h_over_d_axis(ax, h_top: float) -> None:
    ax.set_ylabel(r"$h/d_g$")
    ax.set_ylim(0, h_top)
    ax.yaxis.set_major_locator(mpl.ticker.MaxNLocator(nbins=6, steps=[1, 2, 5, 10]))


def _draw_stability_data(
    ax, rows, panel, dataset, points, curve, grain, plane, style, fit, h_top, series_name
) -> None:
    """Points of one (dataset, curve) with their 95% bars, and its fitted curve."""
    diameter, spacing = plane
    fakir = is_fakir_spacing(spacing)
    identity = {
        "panel": panel,
        "dataset": dataset,
        "curve": curve,
        "grain_diameter_mm": grain,
        "nail_diameter_mm": diameter if fakir else np.nan,
        "nail_spacing_mm": spacing if fakir else np.nan,
    }
    sub = points[(points["dataset"].astype(str) == dataset) & (points["curve"] == curve)]
    x = pd.to_numeric(sub["angle_deg"], errors="coerce").to_numpy(dtype=float)
    y = pd.to_numeric(sub["h_over_d"], errors="coerce").to_numpy(dtype=float)
    sd = pd.to_numeric(sub["h_over_d_sd"], errors="coerce").to_numpy(dtype=float)
    ok = np.isfinite(x) & np.isfinite(y)
    x, y, sd = x[ok], y[ok], sd[ok]
    lo, hi = y - Z95 * sd, y + Z95 * sd
    color = style["color"]
    errorbar(ax, x, y, lo, hi, marker_kw(style["marker"], color, curve), color)
    for xi, yi, loi, hii in zip(x, y, lo, hi, strict=True):
        rows.append(
            data_row(
                series=f"{series_name} {curve} points",
                kind="point",
                identified=bool(np.isfinite(loi) and np.isfinite(hii)),
                x_quantity="angle_deg",
                x=xi,
                y_quantity="h_over_d",
                y=yi,
                y_lo=loi,
                y_hi=hii,
                **identity,
            )
        )
    if fit is None:
        return
    samples = _fit_curve(fit, grain, h_top)
    if samples is None:
        return
    identified = is_identified(fit)
    ax.plot(
        *samples,
        color=color if identified else GREY,
        linestyle=LINESTYLE[curve],
        linewidth=0.9 if identified else 0.7,
        zorder=2,
    )
    for xi, yi in zip(*samples, strict=True):
        rows.append(
            data_row(
                series=f"{series_name} {curve} fit",
                kind="fit",
                identified=identified,
                x_quantity="angle_deg",
                x=xi,
                y_quantity="h_over_d",
                y=yi,
                **identity,
            )
        )


def _datasets_by_key(points: pd.DataFrame, metadata: Mapping[str, Mapping]):
    """(dataset id, grain_mm, plane key) for every dataset that has points, in a stable order."""
    return [
        (dataset, *_grain_and_plane(metadata, dataset))
        for dataset in sorted(points["dataset"].astype(str).unique())
    ]


def fig2(
    points: pd.DataFrame | Sequence[pd.DataFrame],
    metadata: Mapping[str, Mapping],
    fits: pd.DataFrame,
    grain_diameters_mm: Sequence[float] = (0.33, 0.75, 1.2),
) -> tuple[Figure, pd.DataFrame]:
    """h/d_g against theta on the plane without nails for the chosen grain sizes.

    points: the points tables (one DataFrame or a list); metadata: dataset id -> dataset.yaml
    dict; fits: the fits table. Open symbols start, filled stop; fits dashed (start), solid (stop).
    """
    points = _points_frame(points)
    require_fits(fits)
    found = [
        (ds, g, p) for ds, g, p in _datasets_by_key(points, metadata) if not is_fakir_spacing(p[1])
    ]
    available = sorted({g for _, g, _ in found})
    chosen = _select_grains(
        available, grain_diameters_mm, "figures.fig2.grain_diameters_mm", "without nails"
    )
    chosen = sorted(set(chosen))
    selected = [(ds, g, p) for ds, g, p in found if g in chosen]
    shown = points[points["dataset"].astype(str).isin([ds for ds, _, _ in selected])]
    h_top = _h_over_d_top(shown)
    rows: list[dict] = []
    with figure_style():
        fig = new_figure(2.7)
        ax = fig.add_subplot()
        pin_ticks(ax)
        handles, labels = [], []
        for i, grain in enumerate(chosen):
            style = {
                "marker": GRAIN_MARKERS[i % len(GRAIN_MARKERS)],
                "color": GRAIN_COLORS[i % len(GRAIN_COLORS)],
            }
            for dataset, g, plane in selected:
                if g != grain:
                    continue
                for curve in CURVES:
                    _draw_stability_data(
                        ax,
                        rows,
                        "",
                        dataset,
                        points,
                        curve,
                        g,
                        plane,
                        style,
                        _fit_row(fits, dataset, curve),
                        h_top,
                        f"d_g={short_number(g)} mm",
                    )
            handles.append(start_stop_handles(style["marker"], style["color"]))
            labels.append(rf"$d_g={short_number(grain)}$ mm")
        handles += [
            Line2D([], [], color=BLACK, linestyle=LINESTYLE["start"]),
            Line2D([], [], color=BLACK, linestyle=LINESTYLE["stop"]),
        ]
        labels += ["fit, start", "fit, stop"]
        if any(r["kind"] == "fit" and r["identified"] is False for r in rows):
            handles.append(Line2D([], [], color=GREY, linewidth=0.7))
            labels.append("fit not identified")
        ax.set_xlabel(r"$\theta$ (°)")
        _h_over_d_axis(ax, h_top)
        legend(ax, handles, labels, loc="upper right", title=CURVE_SYMBOLS)
    return fig, data_frame(rows)


def fig4(
    points: pd.DataFrame | Sequence[pd.DataFrame],
    metadata: Mapping[str, Mapping],
    fits: pd.DataFrame,
    grain_diameter_mm: float = 0.75,
) -> tuple[Figure, pd.DataFrame]:
    """(a) start and (b) stop curves of one grain size on every plane, with their fits."""
    points = _points_frame(points)
    require_fits(fits)
    found = _datasets_by_key(points, metadata)
    available = sorted({g for _, g, _ in found})
    (grain,) = _select_grains(
        available, [grain_diameter_mm], "figures.fig4.grain_diameter_mm", "on any plane"
    )
    selected = [(ds, g, p) for ds, g, p in found if same_grain(g, grain)]
    shown = points[points["dataset"].astype(str).isin([ds for ds, _, _ in selected])]
    h_top = _h_over_d_top(shown)
    styles = plane_styles(p for _, _, p in selected)
    order = sorted(selected, key=lambda item: (-item[2][1], item[2][0], item[0]))
    rows: list[dict] = []
    with figure_style():
        fig = new_figure(4.3)
        axes = fig.subplots(2, 1, sharex=True)
        for panel, curve, ax in zip("ab", CURVES, axes, strict=True):
            pin_ticks(ax)
            for dataset, g, plane in order:
                _draw_stability_data(
                    ax,
                    rows,
                    panel,
                    dataset,
                    points,
                    curve,
                    g,
                    plane,
                    styles[plane],
                    _fit_row(fits, dataset, curve),
                    h_top,
                    styles[plane]["label"].replace("$", ""),
                )
            _h_over_d_axis(ax, h_top)
            # Above the axes: the fitted curves run into the top left corner.
            ax.set_title(f"({panel}) {curve}, $d_g={short_number(grain)}$ mm", loc="left", pad=3)
            handles, labels = [], []
            for plane in legend_order(styles):
                st = styles[plane]
                handles.append(
                    Line2D(
                        [],
                        [],
                        color=st["color"],
                        linestyle=LINESTYLE[curve],
                        linewidth=0.9,
                        **marker_kw(st["marker"], st["color"], curve),
                    )
                )
                labels.append(st["label"])
            if any(
                r["kind"] == "fit" and r["identified"] is False and r["panel"] == panel
                for r in rows
            ):
                handles.append(
                    Line2D([], [], color=GREY, linewidth=0.7, linestyle=LINESTYLE[curve])
                )
                labels.append("fit not identified")
            legend(ax, handles, labels, loc="upper right")
        axes[1].set_xlabel(r"$\theta$ (°)")
    return fig, data_frame(rows)
