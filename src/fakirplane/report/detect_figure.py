"""The check figure of a dataset given as traces: one panel per run, its balance reading against
time, every detected avalanche's onset (a vertical line, labelled with its onset angle) and the
settled levels between them (the steps the masses are read from); unsure events in vermillion.
The tilt is drawn on a second axis."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from .style import BLACK, BLUE, GREY, VERMILLION, figure_style, pin_ticks

PANEL_WIDTH_IN = 3.2
PANEL_HEIGHT_IN = 2.2
COLUMNS = 3
# Seconds of trace shown before a run's first avalanche.
LEAD_S = 15.0


def fig_traces(
    dataset_id: str,
    traces: dict[int, pd.DataFrame],
    detections: pd.DataFrame,
    runs: pd.DataFrame,
    qc: dict | None = None,
) -> Figure:
    """Every run of one dataset: the trace, the onsets and the settled levels; ``qc``: the
    dataset's detection QC (``science.detection.qc``), its verdict in the title."""
    order = sorted(traces)
    rows = max(1, math.ceil(len(order) / COLUMNS))
    cols = min(COLUMNS, max(1, len(order)))
    with figure_style():
        fig = Figure(
            figsize=(PANEL_WIDTH_IN * cols, PANEL_HEIGHT_IN * rows + 0.4), layout="constrained"
        )
        FigureCanvasAgg(fig)
        axes = np.atleast_1d(fig.subplots(rows, cols, squeeze=False)).ravel()
        summary = runs.set_index("run")
        for ax, run in zip(axes, order, strict=False):
            _panel(ax, run, traces[run], detections[detections["run"] == run], summary.loc[run])
        for ax in axes[len(order) :]:
            ax.set_axis_off()
        verdict = ""
        if qc is not None:
            verdict = (
                f"\ndetection QC passed: {qc['doubtful']} of {qc['events']} events doubtful, "
                f"worst closure {qc['worst_closure_fraction']:.1%}, "
                f"lag {qc['balance_lag_s']:.3g} s ({qc.get('lag_source', 'declared')})"
                if qc["passed"]
                else "\ndetection QC FAILED: " + "; ".join(qc["reasons"])
            )
        fig.suptitle(
            f"{dataset_id}: detected avalanches, onset angles in deg (vermillion: unsure, its "
            "flags in detections.csv); dashed: the settled levels" + verdict,
            fontsize=8,
            color=VERMILLION if qc is not None and not qc["passed"] else BLACK,
        )
    return fig


def _panel(ax, run: int, trace: pd.DataFrame, events: pd.DataFrame, summary: pd.Series) -> None:
    t = trace["time_s"].to_numpy(float)
    starts = events["onset_time_s"].to_numpy(float)
    # From shortly before the first avalanche: the long flat start of the tilt shows nothing.
    first = starts[0] - LEAD_S if len(starts) else t[0]
    shown = t >= first
    ends = np.append(starts[1:], t[-1])
    level = 0.0
    ax.hlines(0.0, first, starts[0] if len(starts) else t[-1], color=BLACK, lw=0.6, ls="--")
    for (_, e), end in zip(events.iterrows(), ends, strict=True):
        unsure = isinstance(e["flags"], str) and e["flags"] != ""
        colour = VERMILLION if unsure else BLUE
        level += float(e["mass_g"])
        ax.axvline(e["onset_time_s"], color=colour, lw=0.5, alpha=0.8)
        ax.hlines(level, e["onset_time_s"], end, color=BLACK, lw=0.6, ls="--")
        ax.annotate(
            f"{e['onset_angle_deg']:.2f}",
            (e["onset_time_s"], 0.02),
            xycoords=("data", "axes fraction"),
            xytext=(1, 0),
            textcoords="offset points",
            fontsize=3.5,
            rotation=90,
            color=colour,
            va="bottom",
            annotation_clip=True,
        )
    ax.plot(t[shown], trace["mass_g"].to_numpy(float)[shown], color=GREY, lw=0.5)
    ax.set_xlim(first, t[-1])
    ax.set_xlabel("time (s)", fontsize=6)
    ax.set_ylabel("balance (g)", fontsize=6)
    n_unsure = int(summary["n_unsure"])
    ax.set_title(
        f"run {run}: {int(summary['n_events'])} events ({n_unsure} unsure), closure "
        f"{100 * float(summary['closure_fraction']):+.2f} %",
        fontsize=6,
    )
    pin_ticks(ax)
    tilt = ax.twinx()
    tilt.plot(t[shown], trace["angle_deg"].to_numpy(float)[shown], color=BLUE, lw=0.4, alpha=0.5)
    tilt.set_ylabel("tilt (deg)", fontsize=6, color=BLUE)
    tilt.tick_params(labelsize=5, colors=BLUE)
