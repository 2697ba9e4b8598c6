"""The forest figure (the paper's Fig. 8 scenario): h/d_g against theta with and without a forest.

Drawn from a result of ``science.forest.calculator.scenario_result`` (or the JSON it is saved as),
panel (a) the starting curve and (b) the stopping curve, 8.6 cm wide.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from ..science.forest.calculator import CURVES, PAPER_H_OVER_D_MAX
from ..science.law import theta_from_h


def figure_data(result: dict) -> pd.DataFrame:
    """The curves the forest figure draws: theta(h) with and without the forest, per curve.

    Log-spaced h/d_g: the forest acts at large h/d_g while the bottom acts at small h/d_g.
    """
    curves = result["curves"]
    grain_mm = result["inputs"]["grain_diameter_mm"]
    # A curve without crossover has no h_c (NaN): it does not set the range.
    h_c_max = np.nanmax([curves[c]["h_c_eq5_over_d"] for c in CURVES] + [0.0])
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


def _draw(result: dict, data: pd.DataFrame) -> Figure:
    """The figure of ``data`` (``figure_data(result)``), on a bare Figure with the Agg canvas,
    so no pyplot state is touched."""
    cm = 1 / 2.54
    fig = Figure(figsize=(8.6 * cm, 11.0 * cm), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(2, 1, sharex=True)
    curves = result["curves"]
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
        if c["crossover"] and y_min < h_c < y_max:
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
        elif not c["crossover"]:
            # No number to draw: say why instead.
            ax.text(
                theta_hi + 0.8,
                y_min * 1.3,
                "no crossover: forest term larger at every $h$",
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


def forest_figure(result: dict) -> Figure:
    """h/d_g against theta with and without the forest, (a) start and (b) stop; 8.6 cm wide."""
    return _draw(result, figure_data(result))


def fig8(result: dict) -> tuple[Figure, pd.DataFrame]:
    """Fig. 8 of the figure registry: the forest figure and the numbers it draws.

    The numbers keep their own columns (curve, h_over_d, theta_without_forest_deg,
    theta_with_forest_deg), not those of ``contracts.FIGURE_DATA``.
    """
    data = figure_data(result)
    return _draw(result, data), data
