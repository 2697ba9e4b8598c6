"""The speed/accuracy study figure: what each uncertainty method's intervals cost, against how
wide they are and how far their coverage misses 95 %.

Two panels sharing the time per dataset (log scale, vertical): (a) the mean width of the 95 %
intervals in units of the width the errors call for, 2 x 1.96 x RMSE (1: as wide as the
scatter of the estimates; the methods share their point estimates, so within a parameter this
compares the intervals alone); (b) |coverage - 95 %| in percentage points, with the exact
binomial 95 % interval of each coverage as its error bar.  One colour per method, one symbol
per parameter, each setting of a method that has several named beside its points.  The
parameters of one method and setting share its time; they are drawn spread about it by
factors of ``DODGE`` (in the order of the legend), so that none hides another, and the plotted
numbers keep the measured time.

Drawn from the scored study table (``contracts.SPEED_ACCURACY``, results/benchmarks/
speed_accuracy.csv): ``write_speed_accuracy_figure`` draws it from the table as written, so the
study's gather and a redraw from the committed table give the same bytes.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from ..science.stats import CI_LEVEL, Z95
from .style import (
    BLACK,
    BLUE,
    COLUMN_WIDTH_IN,
    GREEN,
    GREY,
    MARKER_SIZE,
    ORANGE,
    PURPLE,
    SKY,
    VERMILLION,
    data_frame,
    data_row,
    figure_style,
    no_data,
    panel_label,
    pin_ticks,
    require_columns,
)

STUDY_COLUMNS = (
    "method",
    "setting",
    "parameter",
    "seconds_per_dataset",
    "coverage95",
    "coverage95_lo",
    "coverage95_hi",
    "ci_width",
    "rmse",
)
PARAMETER_LABELS = {
    "theta1_deg": r"$\theta_1$, plane without nails",
    "theta1_fakir_deg": r"$\theta_1(\Delta)$, fakir planes",
    "theta2_deg": r"$\theta_2$",
    "lambda_mm": r"$\lambda$",
    "collapse_slope": r"collapse slope $\alpha h_s/d_g$",
}
METHOD_LABELS = {
    "covariance": "covariance matrix",
    "profile": "profile likelihood",
    "bootstrap": "bootstrap of whole runs",
    "emcee": "MCMC (emcee)",
}
SETTING_WORDS = {"n_boot": "resamples", "steps": "steps"}
PARAMETER_MARKERS = ("o", "v", "s", "^", "D", "p", "h")
METHOD_COLORS = (BLUE, VERMILLION, GREEN, PURPLE, ORANGE, SKY, BLACK)
DODGE = 1.12
WIDTH_LABEL = r"95% interval width / (2 $\times$ 1.96 $\times$ RMSE)"
COVERAGE_LABEL = "|coverage $-$ 95%| (points)\nbars: exact binomial 95% interval"


def setting_words(setting: str) -> str:
    """'n_boot=100' -> '100 resamples', 'steps=1000' -> '1000 steps', 'none' -> ''."""
    if "=" not in setting:
        return ""
    option, value = setting.split("=", 1)
    return f"{value} {SETTING_WORDS.get(option, option)}"


def fig_speed_accuracy(
    benchmark: pd.DataFrame, nominal: float = CI_LEVEL
) -> tuple[Figure, pd.DataFrame]:
    """Time per dataset against interval width (a) and against the coverage error (b)."""
    require_columns(
        benchmark,
        STUDY_COLUMNS,
        "benchmark table (results/benchmarks/speed_accuracy.csv)",
        "use the table written by the study (workflow rule study_gather)",
    )
    table = _scored(benchmark, nominal)
    methods = list(dict.fromkeys(table.sort_values("seconds", kind="mergesort")["method"]))
    parameters = sorted(table["parameter"].unique(), key=_parameter_order)
    colors = {m: METHOD_COLORS[i % len(METHOD_COLORS)] for i, m in enumerate(methods)}
    markers = {p: PARAMETER_MARKERS[i % len(PARAMETER_MARKERS)] for i, p in enumerate(parameters)}
    rows: list[dict] = []
    with figure_style():
        fig = Figure(figsize=(2 * COLUMN_WIDTH_IN, 3.4), layout="constrained")
        FigureCanvasAgg(fig)
        ax_w, ax_c = fig.subplots(1, 2, sharey=True)
        for ax, label in ((ax_w, "a"), (ax_c, "b")):
            pin_ticks(ax)
            panel_label(ax, label, x=0.97, ha="right")
        if table.empty:
            no_data(ax_w, "no benchmark results")
        else:
            ax_w.axvline(1.0, color=GREY, linewidth=0.6, zorder=1)
            ax_c.axvline(0.0, color=GREY, linewidth=0.6, zorder=1)
            for method in colors:
                for k, parameter in enumerate(parameters):
                    sub = table[(table["method"] == method) & (table["parameter"] == parameter)]
                    spread = DODGE ** (k - (len(parameters) - 1) / 2)
                    _draw(ax_w, ax_c, sub, colors[method], markers[parameter], spread, rows)
            _label_settings(ax_w, table, colors)
            ax_w.set_yscale("log")
            low, high = float(table["seconds"].min()), float(table["seconds"].max())
            ax_w.set_ylim(low / 2.0, high * 2.0)
            ax_c.set_xlim(left=-0.5)
            widths = table["width"][np.isfinite(table["width"])]
            if len(widths):  # room on the right for the settings' names
                span = float(widths.max() - widths.min()) or 0.1
                ax_w.set_xlim(float(widths.min()) - 0.05 * span, float(widths.max()) + 0.45 * span)
            _legends(fig, colors, markers)
        ax_w.set_ylabel("time per dataset (s)")
        ax_w.set_xlabel(WIDTH_LABEL)
        ax_c.set_xlabel(COVERAGE_LABEL)
    return fig, data_frame(rows)


def _scored(benchmark: pd.DataFrame, nominal: float) -> pd.DataFrame:
    """The drawable rows: time, relative width, |coverage error| and its interval, in points."""
    table = benchmark.copy()
    num = {c: pd.to_numeric(table[c], errors="coerce") for c in STUDY_COLUMNS[3:]}
    table["seconds"] = num["seconds_per_dataset"]
    table["width"] = num["ci_width"] / (2.0 * Z95 * num["rmse"])
    off = 100.0 * (num["coverage95"] - nominal)
    lo, hi = 100.0 * (num["coverage95_lo"] - nominal), 100.0 * (num["coverage95_hi"] - nominal)
    table["error"] = off.abs()
    # |c - 95%| over the interval [lo, hi] of c: from 0 when the interval holds 95 %.
    table["error_lo"] = np.where((lo <= 0) & (hi >= 0), 0.0, np.minimum(lo.abs(), hi.abs()))
    table["error_hi"] = np.maximum(lo.abs(), hi.abs())
    for column in ("method", "setting", "parameter"):
        table[column] = table[column].astype(str)
    keep = np.isfinite(table["seconds"]) & np.isfinite(table["error"]) & (table["seconds"] > 0)
    return table[keep]


def _parameter_order(parameter: str) -> tuple:
    """The parameters of PARAMETER_LABELS in its order, then any others by name."""
    known = list(PARAMETER_LABELS)
    return (known.index(parameter) if parameter in known else len(known), parameter)


def _draw(ax_w, ax_c, sub: pd.DataFrame, color, marker, spread, rows: list[dict]) -> None:
    """One (method, parameter): its settings, in both panels, drawn at time x ``spread``."""
    if sub.empty:
        return
    sub = sub.sort_values("seconds", kind="mergesort")
    style = {
        "marker": marker,
        "markersize": MARKER_SIZE,
        "markerfacecolor": "white",
        "markeredgecolor": color,
        "color": color,
    }
    y = sub["seconds"].to_numpy(dtype=float) * spread
    width = sub["width"].to_numpy(dtype=float)
    finite = np.isfinite(width)
    ax_w.plot(width[finite], y[finite], linestyle="none", zorder=3, **style)
    error = sub["error"].to_numpy(dtype=float)
    xerr = np.vstack(
        [error - sub["error_lo"].to_numpy(float), sub["error_hi"].to_numpy(float) - error]
    )
    ax_c.plot(error, y, linestyle="none", zorder=3, **style)
    has_bar = np.all(np.isfinite(xerr), axis=0)
    if has_bar.any():
        ax_c.errorbar(
            error[has_bar],
            y[has_bar],
            xerr=xerr[:, has_bar],
            linestyle="none",
            ecolor=color,
            elinewidth=0.6,
            capthick=0.6,
            zorder=2,
            marker="none",
        )
    for r, w, e in zip(sub.to_dict("records"), width, error, strict=True):
        common = dict(
            series=f"{r['method']} {r['parameter']}",
            kind="point",
            method=r["method"],
            setting=r["setting"],
            parameter=r["parameter"],
            y_quantity="seconds_per_dataset",
            y=r["seconds"],
        )
        rows.append(data_row(panel="a", x_quantity="ci_width_over_3.92_rmse", x=w, **common))
        rows.append(
            data_row(
                panel="b",
                x_quantity="abs_coverage_error_pct",
                x=e,
                x_lo=r["error_lo"],
                x_hi=r["error_hi"],
                **common,
            )
        )


def _label_settings(ax, table: pd.DataFrame, colors) -> None:
    """Name the settings of a method that has several, and any setting scored on fewer
    replicates than the others, right of its widest interval."""
    n = pd.to_numeric(table.get("n_replicates", pd.Series(dtype=float)), errors="coerce")
    most = float(n.max()) if n.notna().any() else None
    for method in colors:
        sub = table[table["method"] == method]
        settings = sub["setting"].unique()
        for setting in settings:
            part = sub[sub["setting"] == setting]
            words = [setting_words(setting)] if len(settings) > 1 else []
            fewer = n.loc[part.index].min() if most is not None else None
            if fewer is not None and fewer < most:
                words.append(f"{fewer:.0f} replicates")
            words = [w for w in words if w]
            if not words:
                continue
            ax.annotate(
                "\n".join(words),
                (float(part["width"].max()), float(part["seconds"].median())),
                xytext=(6, 0),
                textcoords="offset points",
                ha="left",
                va="center",
                fontsize=7,
                color=colors[method],
            )


def _legends(fig, colors, markers) -> None:
    """Methods (colours) above the panels, parameters (symbols) below."""
    fig.legend(
        [Line2D([], [], color=c, linewidth=2.0) for c in colors.values()],
        [METHOD_LABELS.get(m, m) for m in colors],
        loc="outside upper center",
        ncols=min(len(colors), 4),
        handlelength=1.4,
        columnspacing=1.2,
    )
    handles = [
        Line2D(
            [],
            [],
            linestyle="none",
            marker=marker,
            color=BLACK,
            markerfacecolor="white",
            markersize=MARKER_SIZE,
        )
        for marker in markers.values()
    ]
    fig.legend(
        handles,
        [PARAMETER_LABELS.get(p, p.replace("_", " ")) for p in markers],
        loc="outside lower center",
        ncols=min(len(handles), 3),
        handlelength=1.4,
        columnspacing=1.2,
    )


def write_speed_accuracy_figure(table_path, pdf_path, png_path, data_path) -> None:
    """Draw the figure from the study table as written (results/benchmarks/speed_accuracy.csv)
    and write its PDF, PNG and plotted numbers."""
    from ..contracts import FIGURE_DATA, SPEED_ACCURACY
    from ..io.files import read_table, save_figure, write_table
    from .style import STYLE

    fig, data = fig_speed_accuracy(read_table(table_path, SPEED_ACCURACY))
    save_figure(fig, pdf_path, png_path, rc=STYLE)
    write_table(data_path, data, FIGURE_DATA)


def detection_trade_figure(table: pd.DataFrame) -> Figure:
    """The trace detector's trade, one row per condition: (a) missed and false events, (b) the
    onset angle's error (bias, and its sd as a bar), (c) the share of masses within their 95 %
    interval, (d) the largest shift of the fits from the same runs' event tables, in units of
    their 95 % interval; the detector's cost per run is in the row's label."""
    y = np.arange(len(table))[::-1]
    labels = [
        f"{c}, {1000 * seconds:.1f} ms/run"
        for c, seconds in zip(table["condition"], table["detect_seconds_per_run"], strict=True)
    ]
    with figure_style():
        fig = Figure(figsize=(7.0, 0.18 * len(table) + 1.2), layout="constrained")
        FigureCanvasAgg(fig)
        axes = fig.subplots(1, 4, sharey=True)
        ax = axes[0]
        ax.barh(y, 100 * table["missed_false_fraction"], color=BLUE)
        ax.axvline(1.0, color=GREY, lw=0.6, ls="--")
        ax.set_xlabel("missed + false (%)")
        ax.set_yticks(y, labels, fontsize=5)
        ax = axes[1]
        ax.errorbar(
            table["angle_bias_deg"],
            y,
            xerr=table["angle_sd_deg"],
            fmt="o",
            ms=3,
            color=BLACK,
            lw=0.8,
        )
        ax.axvline(0.0, color=GREY, lw=0.6)
        ax.set_xlabel("onset error (deg):\nbias and sd")
        ax = axes[2]
        ax.plot(100 * table["mass_coverage95"], y, "s", ms=3, color=VERMILLION)
        ax.axvline(100 * CI_LEVEL, color=GREY, lw=0.6, ls="--")
        ax.set_xlabel("masses within\n95 % interval (%)")
        ax = axes[3]
        for column, marker, colour, name in (
            ("theta1_shift_max", "o", BLUE, "theta1"),
            ("theta2_shift_max", "^", VERMILLION, "theta2"),
            ("lambda_shift_max", "s", GREEN, "lambda"),
            ("slope_shift", "D", BLACK, "slope"),
        ):
            ax.plot(table[column], y, marker, ms=3, color=colour, label=name, mfc="none")
        ax.axvline(1 / 3, color=GREY, lw=0.6, ls="--")
        ax.set_xscale("log")
        ax.set_xlabel("largest shift of the fits\n(95 % interval widths)")
        ax.legend(fontsize=5, loc="lower right")
        for a in axes:
            pin_ticks(a)
            a.tick_params(labelsize=5)
            a.xaxis.label.set_fontsize(6)
    return fig
