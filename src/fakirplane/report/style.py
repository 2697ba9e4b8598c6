"""The look every figure shares, and the small helpers every figure module draws with.

Figures are built on the Agg canvas, never through pyplot, so nothing touches global state: the
style is applied with :func:`figure_style` (an ``rc_context``) and tick styles are pinned on each
axes, so that drawing later, outside the context, gives the same picture. ``io.files`` saves a
figure with ``rc=STYLE`` and fixed metadata, so the same figure gives the same bytes.

Every figure returns ``(fig, data)``: ``data`` holds exactly the numbers drawn, one row per
plotted value, in the columns of ``contracts.FIGURE_DATA`` (built with :func:`data_row` and
:func:`data_frame`):

- ``panel`` ("a", "b" or "" for single-panel figures), ``series`` (a readable name of the drawn
  series) and ``kind`` ("point", "fit", "reference" or "geometry");
- identity: ``dataset, curve, grain_diameter_mm, nail_diameter_mm, nail_spacing_mm`` (and
  ``method, setting, parameter`` for the study), ``identified`` (is the CI defined);
- values: ``x_quantity, x, x_lo, x_hi, y_quantity, y, y_lo, y_hi``; lo/hi are the 95% interval
  drawn as the error bar (NaN: no bar) or, for a fitted line, its confidence band.

Symbols follow the paper: open symbols for the starting curve, filled for the stopping curve;
dashed fits for start, solid for stop; circle for the plane without nails, square and diamond
for the fakir planes (largest spacing first).
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Iterable, Iterator, Mapping
from typing import Any

import matplotlib as mpl
import numpy as np
import pandas as pd
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.legend_handler import HandlerTuple
from matplotlib.lines import Line2D

from ..contracts import FIGURE_DATA, FITS
from ..domain import NO_NAILS_KEY, Plane, is_fakir_spacing, parse_flag
from ..errors import InputError, Problem
from ..io.files import DPI

# One EPL column (8.6 cm).
COLUMN_WIDTH_IN = 8.6 / 2.54

# Okabe-Ito colours: distinguishable with the common colour-vision deficiencies and in grey.
BLACK = "#000000"
BLUE = "#0072B2"
VERMILLION = "#D55E00"
GREEN = "#009E73"
PURPLE = "#CC79A7"
ORANGE = "#E69F00"
SKY = "#56B4E9"
GREY = "#8C8C8C"

GRAIN_MARKERS = ("v", "o", "^", "s", "D", "p", "h", "<", ">")
GRAIN_COLORS = (BLUE, BLACK, VERMILLION, GREEN, PURPLE, ORANGE, SKY)
FAKIR_MARKERS = ("s", "D", "p", "h", "X", "P")
FAKIR_COLORS = (BLUE, VERMILLION, GREEN, PURPLE, ORANGE, SKY)
LINESTYLE = {"start": (0, (4.0, 2.0)), "stop": "-"}
MARKER_SIZE = 4.0
# The legend title of every figure drawing both curves with the paper's symbols.
CURVE_SYMBOLS = "open: start, filled: stop"

STYLE: dict[str, Any] = {
    "font.family": "DejaVu Sans",
    "mathtext.fontset": "dejavusans",
    "font.size": 8.0,
    "axes.labelsize": 8.0,
    "axes.titlesize": 8.0,
    "xtick.labelsize": 7.0,
    "ytick.labelsize": 7.0,
    "legend.fontsize": 7.0,
    "legend.title_fontsize": 7.0,
    "legend.frameon": False,
    "legend.handlelength": 2.2,
    "legend.handletextpad": 0.5,
    "legend.borderaxespad": 0.4,
    "legend.labelspacing": 0.3,
    "axes.linewidth": 0.6,
    "lines.linewidth": 1.0,
    "lines.markersize": MARKER_SIZE,
    "lines.markeredgewidth": 0.7,
    "errorbar.capsize": 1.2,
    "xtick.direction": "in",
    "ytick.direction": "in",
    "xtick.top": True,
    "ytick.right": True,
    "xtick.major.size": 3.0,
    "ytick.major.size": 3.0,
    "xtick.minor.size": 1.6,
    "ytick.minor.size": 1.6,
    "xtick.major.width": 0.6,
    "ytick.major.width": 0.6,
    "xtick.minor.width": 0.5,
    "ytick.minor.width": 0.5,
    "figure.dpi": 100,
    "savefig.dpi": DPI,
    # TrueType fonts in the PDF keep text selectable and editable; the salt makes any SVG ids fixed.
    "pdf.fonttype": 42,
    "ps.fonttype": 42,
    "pdf.compression": 6,
    "svg.hashsalt": "fakirplane",
    "svg.fonttype": "none",
    "path.simplify": True,
    "axes.unicode_minus": True,
}


# ------------------------------------------------------------------------- figures and axes


@contextlib.contextmanager
def figure_style() -> Iterator[None]:
    """The shared style, set for the duration of a ``with`` block only."""
    with mpl.rc_context(STYLE):
        yield


def new_figure(height_in: float) -> Figure:
    """A one-column figure on its own Agg canvas, with a constrained layout."""
    fig = Figure(figsize=(COLUMN_WIDTH_IN, height_in), layout="constrained")
    FigureCanvasAgg(fig)
    fig.get_layout_engine().set(w_pad=0.02, h_pad=0.02, wspace=0.02, hspace=0.02)
    return fig


def pin_ticks(ax) -> None:
    """Store tick styles on the axes: ticks are created lazily at draw time, maybe outside STYLE."""
    for which in ("major", "minor"):
        ax.tick_params(
            which=which,
            direction=STYLE["xtick.direction"],
            top=True,
            right=True,
            labelsize=STYLE["xtick.labelsize"],
            length=STYLE[f"xtick.{which}.size"],
            width=STYLE[f"xtick.{which}.width"],
        )


def panel_label(ax, label: str, x: float = 0.03, y: float = 0.97, ha: str = "left") -> None:
    ax.text(x, y, f"({label})", transform=ax.transAxes, ha=ha, va="top", style="italic")


def no_data(ax, message: str) -> None:
    """Say in the empty axes why it is empty."""
    ax.text(0.5, 0.5, message, transform=ax.transAxes, ha="center", va="center", color=GREY)


# ------------------------------------------------------------------------- the plotted numbers


def data_row(**values) -> dict:
    """One plotted value: blank text, NaN numbers and an unknown ``identified`` unless given."""
    row = dict.fromkeys(FIGURE_DATA.columns, np.nan)
    row.update(panel="", series="", kind="", dataset="", curve="")
    row.update(method="", setting="", parameter="", x_quantity="", y_quantity="")
    row["identified"] = None
    row.update(values)
    return row


def line_rows(xs, ys, **values) -> list[dict]:
    """The plotted points of a drawn line (a fit or a reference), one ``data_row`` each."""
    return [data_row(x=x, y=y, **values) for x, y in zip(xs, ys, strict=True)]


def data_frame(rows: list[dict]) -> pd.DataFrame:
    """The plotted numbers of a figure, in the columns of ``contracts.FIGURE_DATA``."""
    data = pd.DataFrame(rows, columns=list(FIGURE_DATA.columns))
    for name in ("x", "x_lo", "x_hi", "y", "y_lo", "y_hi"):
        data[name] = data[name].astype(float)
    return data


# ------------------------------------------------------------------------- reading the inputs


def as_float(value: Any) -> float:
    """A float, with None, empty strings and other blanks read as NaN."""
    if value is None:
        return math.nan
    if isinstance(value, str):
        value = value.strip()
        if not value:
            return math.nan
    try:
        return float(value)
    except (TypeError, ValueError):
        return math.nan


def all_finite(*values: Any) -> bool:
    return all(math.isfinite(as_float(v)) for v in values)


def short_number(value: float, digits: int = 3) -> str:
    """A number for a label or a message: ``digits`` significant digits."""
    return f"{value:.{digits}g}"


def is_identified(row: Mapping) -> bool:
    """A fit's ``identified`` flag as written in a table (a missing flag means identified)."""
    return parse_flag(row.get("identified", True), missing=True)


def require_columns(table: pd.DataFrame, columns: Iterable[str], what: str, fix: str) -> None:
    """Raise one InputError naming every missing column of an input table."""
    if not isinstance(table, pd.DataFrame):
        raise InputError(
            [Problem(what, f"expected a table (DataFrame), got {type(table).__name__}", fix)],
            title="cannot draw figure",
        )
    missing = [c for c in columns if c not in table.columns]
    if missing:
        raise InputError(
            [Problem(what, f"missing column '{c}'", fix, column=c) for c in missing],
            title="cannot draw figure",
        )


# The fits-table columns the figures read (the status columns are optional here).
FITS_DRAWN = tuple(c for c in FITS.columns if c not in ("fixed", "identified", "n_points"))


def require_fits(fits: pd.DataFrame) -> None:
    require_columns(
        fits,
        FITS_DRAWN,
        "fits table (results/tables/fits.csv)",
        "use the fits table written by the fit stage (fakirplane.analysis.fits_table)",
    )


# ------------------------------------------------------------------------- planes and symbols


def plane_key(nail_diameter_mm: Any, nail_spacing_mm: Any) -> tuple[float, float]:
    """(D, Delta) of a plane, equal for equal planes (the domain's ``Plane.key``); NO_NAILS_KEY
    without nails, or when the nail diameter is not given."""
    spacing, diameter = as_float(nail_spacing_mm), as_float(nail_diameter_mm)
    if not (is_fakir_spacing(spacing) and math.isfinite(diameter)):
        return NO_NAILS_KEY
    return Plane(diameter, spacing).key


def plane_styles(keys: Iterable[tuple[float, float]]) -> dict[tuple[float, float], dict]:
    """Marker, colour and label per plane: circle for no nails, then square, diamond... by
    spacing."""
    keys = set(keys)
    fakir = sorted((k for k in keys if is_fakir_spacing(k[1])), key=lambda k: (-k[1], k[0]))
    several_diameters = len({k[0] for k in fakir}) > 1
    styles: dict[tuple[float, float], dict] = {}
    if NO_NAILS_KEY in keys:
        styles[NO_NAILS_KEY] = {"marker": "o", "color": BLACK, "label": r"$\Delta=\infty$"}
    for i, key in enumerate(fakir):
        label = rf"$\Delta={short_number(key[1])}$ mm"
        if several_diameters:
            label = rf"$D={short_number(key[0])}$ mm, " + label
        styles[key] = {
            "marker": FAKIR_MARKERS[i % len(FAKIR_MARKERS)],
            "color": FAKIR_COLORS[i % len(FAKIR_COLORS)],
            "label": label,
        }
    return styles


def fakir_plane_styles(table: pd.DataFrame) -> dict[tuple[float, float], dict]:
    """The styles of the fakir planes of a table with nail_diameter_mm and nail_spacing_mm."""
    styles = plane_styles(
        plane_key(d, s)
        for d, s in zip(table["nail_diameter_mm"], table["nail_spacing_mm"], strict=True)
    )
    styles.pop(NO_NAILS_KEY, None)
    return styles


def legend_order(styles: Mapping[tuple[float, float], dict]) -> list[tuple[float, float]]:
    """The planes in legend order: no nails first, then by decreasing spacing."""
    return sorted(styles, key=lambda k: (-k[1], k[0]))


def marker_kw(marker: str, color: str, curve: str) -> dict:
    """Open symbols for start, filled for stop; diamonds drawn a little smaller (they look big)."""
    size = MARKER_SIZE * (0.85 if marker in ("D", "d") else 1.0)
    face = "white" if curve == "start" else color
    return {"marker": marker, "markersize": size, "markeredgecolor": color, "markerfacecolor": face}


def errorbar(ax, x, y, lo, hi, marker_style: dict, color: str, zorder: float = 3.0) -> None:
    """Points with asymmetric error bars; points whose interval is not finite get no bar."""
    x, y, lo, hi = (np.asarray(v, dtype=float) for v in (x, y, lo, hi))
    if x.size == 0:
        return
    has_bar = np.isfinite(lo) & np.isfinite(hi)
    if np.any(has_bar):
        # A bar spans the interval; an estimate outside its own interval still gets a bar to it.
        below = np.maximum(y[has_bar] - lo[has_bar], 0.0)
        above = np.maximum(hi[has_bar] - y[has_bar], 0.0)
        ax.errorbar(
            x[has_bar],
            y[has_bar],
            yerr=np.vstack([below, above]),
            linestyle="none",
            ecolor=color,
            elinewidth=0.6,
            capthick=0.6,
            zorder=zorder,
            **marker_style,
        )
    if np.any(~has_bar):
        ax.plot(x[~has_bar], y[~has_bar], linestyle="none", zorder=zorder, **marker_style)


def point_with_ci(ax, x: float, y: float, lo: float, hi: float, marker, color, curve) -> bool:
    """One point with its 95% bar; hollow grey and without a bar when its CI is not defined.

    Returns whether the CI is defined.
    """
    has_ci = all_finite(lo, hi)
    shade = color if has_ci else GREY
    style = marker_kw(marker, shade, curve if has_ci else "start")
    errorbar(ax, [x], [y], [lo], [hi], style, shade)
    return has_ci


def plane_point_row(panel, style, record, plane, has_ci, x_pair, y_quad) -> dict:
    """The data row of one plotted (grain size, plane, curve) point with its 95% error bar."""
    x_quantity, x = x_pair
    y_quantity, y, lo, hi = y_quad
    return data_row(
        panel=panel,
        series=f"{style['label'].replace('$', '')} {record['curve']}",
        kind="point",
        dataset=record.get("dataset"),
        curve=record["curve"],
        grain_diameter_mm=as_float(record["grain_diameter_mm"]),
        nail_diameter_mm=plane[0],
        nail_spacing_mm=plane[1],
        identified=has_ci,
        x_quantity=x_quantity,
        x=x,
        y_quantity=y_quantity,
        y=y,
        y_lo=lo,
        y_hi=hi,
    )


# ------------------------------------------------------------------------- legends


def start_stop_handles(marker: str, color: str) -> tuple[Line2D, Line2D]:
    """The open (start) and filled (stop) symbol of one series, shown side by side."""
    return (
        Line2D([], [], linestyle="none", **marker_kw(marker, color, "start")),
        Line2D([], [], linestyle="none", **marker_kw(marker, color, "stop")),
    )


def plane_legend_entries(styles: Mapping[tuple[float, float], dict]) -> tuple[list, list]:
    """(handles, labels) of the planes in legend order, each with its start and stop symbol."""
    planes = legend_order(styles)
    handles = [start_stop_handles(styles[p]["marker"], styles[p]["color"]) for p in planes]
    return handles, [styles[p]["label"] for p in planes]


def add_unidentified_ci_entry(handles: list, labels: list) -> None:
    """The legend entry of the hollow grey symbol drawn for a point without a defined CI."""
    handles.append(Line2D([], [], linestyle="none", **marker_kw("o", GREY, "start")))
    labels.append("CI not identified")


def legend(ax, handles, labels, **kw):
    """A legend whose tuple handles (start, stop) are drawn side by side."""
    return ax.legend(
        handles, labels, handler_map={tuple: HandlerTuple(ndivide=None, pad=0.4)}, **kw
    )
