"""Fig. 1, the set-up: the tilted plane with its notations, and the nail lattice to scale.

Drawn from the configured geometry (``figures.fig1`` in config/config.yaml), not measured.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np
import pandas as pd
from matplotlib import patches
from matplotlib.figure import Figure

from ..errors import InputError, Problem
from .style import (
    BLACK,
    as_float,
    data_frame,
    data_row,
    figure_style,
    new_figure,
    panel_label,
    short_number,
)

# A double arrow marking a length (H, h, Delta).
DIMENSION_ARROW = {
    "arrowstyle": "<|-|>",
    "linewidth": 0.5,
    "shrinkA": 0,
    "shrinkB": 0,
    "mutation_scale": 4,
    "color": BLACK,
}


def fig1(geometry: Mapping[str, Any]) -> tuple[Figure, pd.DataFrame]:
    """(a) side view of the tilted plane with the layer h, the nails H and the angle theta;
    (b) top view of the square nail lattice, diameter D and spacing Delta to scale.

    geometry: plane_length_mm, plane_width_mm, nail_diameter_mm, nail_spacing_mm,
    nail_height_mm, tilt_deg (the options of figures.fig1, whose declaration holds the
    defaults).
    """
    problems = []
    values = {}
    for key in (
        "plane_length_mm",
        "plane_width_mm",
        "nail_diameter_mm",
        "nail_spacing_mm",
        "nail_height_mm",
        "tilt_deg",
    ):
        value = as_float(geometry.get(key))
        if not math.isfinite(value) or value <= 0:
            problems.append(
                Problem(
                    "config/config.yaml",
                    f"figures.fig1.{key} must be a positive number, got {geometry.get(key)!r}",
                    "set it in mm (degrees for tilt_deg)",
                    key=f"figures.fig1.{key}",
                )
            )
        values[key] = value
    if not problems:
        if values["nail_spacing_mm"] <= values["nail_diameter_mm"]:
            problems.append(
                Problem(
                    "config/config.yaml",
                    "figures.fig1.nail_spacing_mm must exceed nail_diameter_mm",
                    "the spacing is centre to centre: Delta > D",
                    key="figures.fig1.nail_spacing_mm",
                )
            )
        if values["tilt_deg"] >= 90:
            problems.append(
                Problem(
                    "config/config.yaml",
                    "figures.fig1.tilt_deg must be < 90",
                    "use a tilt such as 25",
                    key="figures.fig1.tilt_deg",
                )
            )
    if problems:
        raise InputError(problems, title="cannot draw figure 1")

    length, width = values["plane_length_mm"], values["plane_width_mm"]
    diameter, spacing = values["nail_diameter_mm"], values["nail_spacing_mm"]
    height, tilt = values["nail_height_mm"], values["tilt_deg"]
    rows: list[dict] = []
    for key, value in values.items():
        rows.append(data_row(panel="", series=key, kind="geometry", x_quantity=key, x=value))

    with figure_style():
        fig = new_figure(1.7)
        grid = fig.add_gridspec(1, 2, width_ratios=(1.6, 1.0))
        ax_a = fig.add_subplot(grid[0, 0])
        ax_b = fig.add_subplot(grid[0, 1])
        _draw_side_view(ax_a, length, height, spacing, tilt, rows)
        _draw_lattice(ax_b, diameter, spacing, width, length, rows)
    return fig, data_frame(rows)


def _draw_side_view(ax, length, height, spacing, tilt, rows) -> None:
    """A sketch: L and theta as configured, H and h enlarged so that they can be read."""
    t = math.radians(tilt)
    down = np.array([math.cos(t), -math.sin(t)])  # along the plane, downslope
    normal = np.array([math.sin(t), math.cos(t)])  # out of the plane surface
    top = np.array([0.0, length * math.sin(t)])
    low = np.array([length * math.cos(t), 0.0])
    u = length  # annotation offsets scale with the drawing
    # Drawn nail height: 35 mm on a 300 mm plane would be a hairline; the layer stays below the
    # nail tips, as in the paper (h < H).
    nail = 0.16 * u
    layer = 0.45 * nail

    ax.set_aspect("equal")
    ax.axis("off")
    _draw_nailed_plane(ax, top, low, down, normal, length, nail, layer)
    _draw_table_hinge_and_jack(ax, top, low, u, t)
    collector_box = _draw_collector_on_balance(ax, low, u)
    _draw_tilt_angle(ax, low, u, tilt)
    _draw_plane_dimensions(ax, top, down, normal, u, length, nail, layer, tilt)
    bx, bw, btop, bh = collector_box
    x_range = (-0.12 * u, bx + bw + 0.03 * u)
    y_range = (btop - bh - 0.1 * u, top[1] + (nail + 0.1 * u) * math.cos(t))
    _finish_panel(ax, "a", x_range, y_range, rows, length, ("tilt_deg", tilt))


def _draw_nailed_plane(ax, top, low, down, normal, length, nail, layer) -> None:
    """The plane from its upper end ``top`` to its hinge ``low``, its nails (drawn length
    ``nail``) and the grain layer (drawn thickness ``layer``) on it."""
    n_nails = 22  # nails drawn: enough to read as a row, not the lattice's count
    for s in (np.arange(n_nails) + 0.5) * (length / n_nails):
        base = top + down * s
        ax.plot(*np.transpose([base, base + normal * nail]), color="0.35", linewidth=0.5, zorder=2)
    grains = patches.Polygon(
        [top, low, low + normal * layer, top + normal * layer],
        closed=True,
        facecolor="#E8C98A",
        edgecolor="#A07A30",
        linewidth=0.5,
        zorder=3,
        alpha=0.8,
    )
    ax.add_patch(grains)
    ax.plot(*np.transpose([top, low]), color=BLACK, linewidth=1.6, solid_capstyle="butt", zorder=4)


def _draw_table_hinge_and_jack(ax, top, low, u, tilt_rad) -> None:
    """The table, the hinge at the plane's lower end, and the jack lifting its upper end
    (offsets in units of ``u``, the plane's length)."""
    ax.plot([-0.04 * u, low[0]], [0, 0], color=BLACK, linewidth=0.6)
    ax.plot([0.03 * u] * 2, [0, top[1] - 0.03 * u * math.tan(tilt_rad)], color="0.3", linewidth=1.0)
    ax.add_patch(
        patches.Polygon(
            [low, low + [-0.025 * u, -0.045 * u], low + [0.025 * u, -0.045 * u]],
            closed=True,
            facecolor="0.6",
            edgecolor=BLACK,
            linewidth=0.4,
            zorder=5,
        )
    )


def _draw_collector_on_balance(ax, low, u) -> tuple[float, float, float, float]:
    """The collector on the balance, under the outflow edge, and the grains' path into it
    (offsets in units of ``u``, the plane's length).

    Returns the collector's box (left x, width, top y, height), which frames the panel.
    """
    bx, bw, btop, bh = low[0] + 0.06 * u, 0.2 * u, -0.06 * u, 0.12 * u
    ax.add_patch(
        patches.Rectangle((bx, btop - bh), bw, bh, facecolor="none", edgecolor=BLACK, linewidth=0.6)
    )
    ax.add_patch(
        patches.Rectangle(
            (bx + 0.015 * u, btop - 0.85 * bh),
            bw - 0.03 * u,
            0.35 * bh,
            facecolor="#E8C98A",
            edgecolor="none",
        )
    )
    ax.plot([bx - 0.02 * u, bx + bw + 0.02 * u], [btop - bh] * 2, color=BLACK, linewidth=1.2)
    ax.text(bx + bw / 2, btop - bh - 0.025 * u, "balance", ha="center", va="top", fontsize=7)
    ax.annotate(
        "",
        xy=(bx + 0.05 * u, btop - 0.2 * bh),
        xytext=low + [0.01 * u, -0.01 * u],
        arrowprops={
            "arrowstyle": "-|>",
            "color": "#A07A30",
            "linewidth": 0.7,
            "mutation_scale": 6,
            "connectionstyle": "arc3,rad=-0.3",
            "shrinkA": 0,
            "shrinkB": 0,
        },
    )
    return bx, bw, btop, bh


def _draw_tilt_angle(ax, low, u, tilt_deg) -> None:
    """The angle theta between the table and the plane, at the hinge (arc radius in units of
    ``u``, the plane's length)."""
    radius = 0.22 * u
    ax.add_patch(
        patches.Arc(
            low,
            2 * radius,
            2 * radius,
            theta1=180 - tilt_deg,
            theta2=180,
            linewidth=0.6,
            color=BLACK,
        )
    )
    mid = math.radians(180 - tilt_deg / 2)
    ax.text(
        low[0] + 0.8 * radius * math.cos(mid),
        0.8 * radius * math.sin(mid),
        r"$\theta$",
        ha="center",
        va="center",
    )


def _draw_plane_dimensions(ax, top, down, normal, u, length, nail, layer, tilt_deg) -> None:
    """The nails' height H above the plane's upper end, the layer's thickness h beside its lower
    end, and the plane's length L along and under it."""

    def dimension(s, size, side, label):
        """A dimension line normal to the plane, beside the plane's end at position s."""
        start = top + down * s
        end = start + normal * size
        ax.annotate(
            "",
            xy=end,
            xytext=start,
            arrowprops=dict(DIMENSION_ARROW),
        )
        where = start + normal * size / 2 + side * down * 0.025 * u
        ax.text(*where, label, ha="right" if side < 0 else "left", va="center")

    dimension(-0.04 * u, nail, -1, r"$H$")
    dimension(length + 0.035 * u, layer, +1, r"$h$")
    # Plane length, along the plane and under it, clear of the angle.
    centre = top + down * (0.42 * length) - normal * 0.05 * u
    ax.text(
        *centre,
        rf"$L={short_number(length)}$ mm",
        rotation=-tilt_deg,
        rotation_mode="anchor",
        ha="center",
        va="top",
    )


def _draw_lattice(ax, diameter, spacing, width, length, rows) -> None:
    """Top view of a few cells of the square lattice, D and Delta to scale."""
    n = 3  # cells drawn: enough to show the square lattice, few enough to see D
    ax.set_aspect("equal")
    ax.axis("off")
    for i in range(n + 1):
        for j in range(n + 1):
            ax.add_patch(
                patches.Circle(
                    (i * spacing, j * spacing),
                    diameter / 2,
                    facecolor="0.3",
                    edgecolor=BLACK,
                    linewidth=0.4,
                )
            )
            rows.append(
                data_row(
                    panel="b",
                    series="nail",
                    kind="geometry",
                    x_quantity="x_mm",
                    x=i * spacing,
                    y_quantity="y_mm",
                    y=j * spacing,
                    nail_diameter_mm=diameter,
                    nail_spacing_mm=spacing,
                )
            )
    # Delta, centre to centre, under the bottom row; D by a leader to the last nail.
    y_dim = -0.42 * spacing
    for x in (0.0, spacing):
        ax.plot(
            [x, x],
            [-0.5 * diameter - 0.06 * spacing, y_dim - 0.08 * spacing],
            color="0.4",
            linewidth=0.4,
        )
    ax.annotate("", xy=(spacing, y_dim), xytext=(0, y_dim), arrowprops=dict(DIMENSION_ARROW))
    ax.text(
        0.5 * spacing,
        y_dim - 0.1 * spacing,
        rf"$\Delta={short_number(spacing)}$ mm",
        ha="center",
        va="top",
        fontsize=7,
    )
    ax.annotate(
        rf"$D={short_number(diameter)}$ mm",
        xy=(n * spacing, -0.5 * diameter),
        xytext=(n * spacing + 0.45 * spacing, -0.95 * spacing),
        ha="right",
        va="center",
        fontsize=7,
        arrowprops={
            "arrowstyle": "-",
            "linewidth": 0.5,
            "shrinkA": 2,
            "shrinkB": 0,
            "relpos": (0.8, 1.0),
        },
    )
    # Downslope direction, as in (a): left to right.
    y_arrow = (n + 0.5) * spacing
    ax.annotate(
        "",
        xy=(n * spacing, y_arrow),
        xytext=((n - 1) * spacing, y_arrow),
        arrowprops={
            "arrowstyle": "-|>",
            "linewidth": 0.6,
            "mutation_scale": 6,
            "shrinkA": 0,
            "shrinkB": 0,
            "color": BLACK,
        },
    )
    ax.text((n - 1.1) * spacing, y_arrow, "downslope", ha="right", va="center", fontsize=7)
    x_range = (-0.5 * spacing, (n + 0.5) * spacing)
    y_range = (-1.2 * spacing, (n + 1.2) * spacing)
    _finish_panel(ax, "b", x_range, y_range, rows, length, ("plane_width_mm", width))


def _finish_panel(ax, panel, x_range, y_range, rows, length, second_size) -> None:
    """Frame a sketch, label its panel, and record the plane's size it is drawn for (its length
    and, as ``second_size``, the (quantity, value) of the other size the panel shows)."""
    ax.set_xlim(*x_range)
    ax.set_ylim(*y_range)
    panel_label(ax, panel, x=0.0, y=1.0)
    quantity, value = second_size
    rows.append(
        data_row(
            panel=panel,
            series="plane",
            kind="geometry",
            x_quantity="plane_length_mm",
            x=length,
            y_quantity=quantity,
            y=value,
        )
    )
