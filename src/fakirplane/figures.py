"""The paper's figures as pure functions: tables in, (matplotlib Figure, plotted numbers) out.

Every figure function takes DataFrames / dicts and returns ``(fig, data)`` where ``data`` is a
DataFrame holding exactly the numbers drawn (points with their error-bar ends and the samples of
every fitted line), one row per plotted value, in the columns of :data:`DATA_COLUMNS`:

- ``panel`` ("a", "b" or "" for single-panel figures), ``series`` (a readable name of the drawn
  series) and ``kind`` ("point", "fit", "reference" or "geometry");
- identity: ``dataset, curve, grain_diameter_mm, nail_diameter_mm, nail_spacing_mm`` (and
  ``method, setting, parameter`` for the benchmark), ``identified`` (is the CI defined);
- values: ``x_quantity, x, x_lo, x_hi, y_quantity, y, y_lo, y_hi``; lo/hi are the 95% interval
  drawn as the error bar (NaN: no bar) or, for a fitted line, its confidence band.

Figures are built on the Agg canvas, never through pyplot, so nothing touches global state: the
style is applied with :func:`figure_style` (an ``rc_context``) and tick styles are pinned on each
axes so that drawing later, outside the context, gives the same picture.  :func:`save_figure`
writes PDF and PNG with fixed metadata and dpi, so the same figure gives the same bytes.

Symbols follow the paper: open symbols for the starting curve, filled for the stopping curve;
dashed fits for start, solid for stop; circle for the plane without nails, square and diamond
for the fakir planes (largest spacing first).
"""

from __future__ import annotations

import contextlib
import io
import math
import os
from collections.abc import Iterable, Iterator, Mapping, Sequence
from typing import Any

import matplotlib as mpl
import numpy as np
import pandas as pd
from matplotlib import patches
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.legend_handler import HandlerTuple
from matplotlib.lines import Line2D

from . import fits as fits_module
from . import law as law_module
from .errors import InputError, Problem
from .fileio import write_bytes

# One EPL column (8.6 cm).
COLUMN_WIDTH_IN = 8.6 / 2.54
DPI = 300
# Points are drawn with a 95% interval, as the fitted parameters are.
Z95 = 1.959963984540054

DATA_COLUMNS = (
    "panel",
    "series",
    "kind",
    "dataset",
    "curve",
    "grain_diameter_mm",
    "nail_diameter_mm",
    "nail_spacing_mm",
    "method",
    "setting",
    "parameter",
    "identified",
    "x_quantity",
    "x",
    "x_lo",
    "x_hi",
    "y_quantity",
    "y",
    "y_lo",
    "y_hi",
)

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
CURVES = ("start", "stop")
LINESTYLE = {"start": (0, (4.0, 2.0)), "stop": "-"}
MARKER_SIZE = 4.0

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

PDF_METADATA = {"Creator": None, "Producer": None, "CreationDate": None}
PNG_METADATA = {"Software": None}


# ----------------------------------------------------------------------------- style and saving


@contextlib.contextmanager
def figure_style() -> Iterator[None]:
    """The shared style, set for the duration of a ``with`` block only."""
    with mpl.rc_context(STYLE):
        yield


def _new_figure(height_in: float) -> Figure:
    fig = Figure(figsize=(COLUMN_WIDTH_IN, height_in), layout="constrained")
    FigureCanvasAgg(fig)
    fig.get_layout_engine().set(w_pad=0.02, h_pad=0.02, wspace=0.02, hspace=0.02)
    return fig


def _pin_ticks(ax) -> None:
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


def figure_bytes(fig: Figure, fmt: str, dpi: int = DPI) -> bytes:
    """The figure as PDF or PNG bytes with fixed metadata: the same figure gives the same bytes."""
    if fmt not in ("pdf", "png"):
        raise ValueError(f"format must be 'pdf' or 'png', not {fmt!r}")
    metadata = PDF_METADATA if fmt == "pdf" else PNG_METADATA
    buffer = io.BytesIO()
    with figure_style():
        fig.savefig(buffer, format=fmt, dpi=dpi, metadata=dict(metadata))
    return buffer.getvalue()


def save_figure(
    fig: Figure, pdf_path: str | os.PathLike, png_path: str | os.PathLike, dpi: int = DPI
) -> None:
    """Write the figure as a vector PDF and a PNG, byte-identical for identical figures."""
    write_bytes(pdf_path, figure_bytes(fig, "pdf", dpi))
    write_bytes(png_path, figure_bytes(fig, "png", dpi))


def figure_data_csv(data: pd.DataFrame) -> str:
    """CSV text of a figure's numbers, with a fixed float format and Unix line ends."""
    return data.to_csv(index=False, float_format="%.6g", lineterminator="\n")


def write_figure_data(data: pd.DataFrame, csv_path: str | os.PathLike) -> None:
    """Write the numbers behind a figure next to it (stable bytes)."""
    write_bytes(csv_path, figure_data_csv(data).encode("utf-8"))


# ----------------------------------------------------------------------------- small helpers


def _frame(rows: list[dict]) -> pd.DataFrame:
    data = pd.DataFrame(rows, columns=list(DATA_COLUMNS))
    for name in ("x", "x_lo", "x_hi", "y", "y_lo", "y_hi"):
        data[name] = data[name].astype(float)
    return data


def _row(**values) -> dict:
    row = dict.fromkeys(DATA_COLUMNS, np.nan)
    row.update(panel="", series="", kind="", dataset="", curve="")
    row.update(method="", setting="", parameter="", x_quantity="", y_quantity="")
    row["identified"] = None
    row.update(values)
    return row


def _num(value: Any) -> float:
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


def _finite(*values: float) -> bool:
    return all(math.isfinite(_num(v)) for v in values)


def _g(value: float, digits: int = 3) -> str:
    return f"{value:.{digits}g}"


def _require_columns(table: pd.DataFrame, columns: Iterable[str], what: str, fix: str) -> None:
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


def _panel_label(ax, label: str, x: float = 0.03, y: float = 0.97, ha: str = "left") -> None:
    ax.text(x, y, f"({label})", transform=ax.transAxes, ha=ha, va="top", style="italic")


def _no_data(ax, message: str) -> None:
    ax.text(0.5, 0.5, message, transform=ax.transAxes, ha="center", va="center", color=GREY)


def _curve_law(row: Mapping) -> str:
    value = row.get("law", "hyperbolic")
    if not isinstance(value, str) or value not in law_module.LAWS:
        return "hyperbolic"
    return value


def _identified(row: Mapping) -> bool:
    value = row.get("identified", True)
    if isinstance(value, str):
        return value.strip().lower() in ("true", "1", "yes")
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return True
    return bool(value)


def _spacing(value: Any) -> float:
    """Nail spacing in mm, +inf for a plane without nails (blank or None in the tables)."""
    s = _num(value)
    return math.inf if not math.isfinite(s) else s


def _same(a: float, b: float) -> bool:
    if math.isinf(a) or math.isinf(b):
        return a == b
    return math.isclose(a, b, rel_tol=0.02, abs_tol=1e-9)


def _plane_key(diameter: Any, spacing: Any) -> tuple[float, float]:
    s = _spacing(spacing)
    d = _num(diameter)
    if math.isinf(s) or not math.isfinite(d):
        return (0.0, math.inf)
    return (float(f"{d:.6g}"), float(f"{s:.6g}"))


def _plane_styles(keys: Iterable[tuple[float, float]]) -> dict[tuple[float, float], dict]:
    """Marker and colour per plane: circle for no nails, then square, diamond... by spacing."""
    keys = set(keys)
    fakir = sorted((k for k in keys if math.isfinite(k[1])), key=lambda k: (-k[1], k[0]))
    several_d = len({k[0] for k in fakir}) > 1
    styles: dict[tuple[float, float], dict] = {}
    if (0.0, math.inf) in keys:
        styles[(0.0, math.inf)] = {"marker": "o", "color": BLACK, "label": r"$\Delta=\infty$"}
    for i, key in enumerate(fakir):
        label = rf"$\Delta={_g(key[1])}$ mm"
        if several_d:
            label = rf"$D={_g(key[0])}$ mm, " + label
        styles[key] = {
            "marker": FAKIR_MARKERS[i % len(FAKIR_MARKERS)],
            "color": FAKIR_COLORS[i % len(FAKIR_COLORS)],
            "label": label,
        }
    return styles


def _marker_kw(marker: str, color: str, curve: str) -> dict:
    """Open symbols for start, filled for stop; diamonds drawn a little smaller (they look big)."""
    size = MARKER_SIZE * (0.85 if marker in ("D", "d") else 1.0)
    face = "white" if curve == "start" else color
    return {"marker": marker, "markersize": size, "markeredgecolor": color, "markerfacecolor": face}


def _errorbar(ax, x, y, lo, hi, marker_kw: dict, color: str, zorder: float = 3.0) -> None:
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
            **marker_kw,
        )
    if np.any(~has_bar):
        ax.plot(x[~has_bar], y[~has_bar], linestyle="none", zorder=zorder, **marker_kw)


def _legend_tuple_handles(marker: str, color: str) -> tuple[Line2D, Line2D]:
    return (
        Line2D([], [], linestyle="none", **_marker_kw(marker, color, "start")),
        Line2D([], [], linestyle="none", **_marker_kw(marker, color, "stop")),
    )


def _legend(ax, handles, labels, **kw):
    return ax.legend(
        handles, labels, handler_map={tuple: HandlerTuple(ndivide=None, pad=0.4)}, **kw
    )


def _points_frame(points: pd.DataFrame | Sequence[pd.DataFrame]) -> pd.DataFrame:
    if isinstance(points, pd.DataFrame):
        table = points
    else:
        tables = list(points)
        table = pd.concat(tables, ignore_index=True) if tables else pd.DataFrame()
    columns = ("dataset", "curve", "angle_deg", "h_over_d", "h_over_d_sd")
    if table.empty and not len(table.columns):
        table = pd.DataFrame(columns=list(columns))
    _require_columns(
        table,
        columns,
        "points table (results/data/<dataset>/points.csv)",
        "use the points table written by the data stage (fakirplane.data.thickness_points)",
    )
    return table


# The fits-table columns the figures read (the status columns are optional here).
FITS_COLUMNS = tuple(
    c for c in fits_module.FITS_COLUMNS if c not in ("fixed", "identified", "n_points")
)


def _check_fits(fits: pd.DataFrame) -> None:
    _require_columns(
        fits,
        FITS_COLUMNS,
        "fits table (results/tables/fits.csv)",
        "use the fits table written by the fit stage (fakirplane.fits.fits_table)",
    )


def _metadata_key(metadata: Mapping[str, Mapping], dataset: str) -> tuple[float, float, float]:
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
    grain = _num(meta.get("grain_diameter_mm"))
    d, s = _plane_key(meta.get("nail_diameter_mm"), meta.get("nail_spacing_mm"))
    return grain, d, s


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
        _num(row.get("theta1_deg")),
        _num(row.get("theta2_deg")),
        _num(row.get("lambda_mm")),
    )
    if not (_finite(t1, t2, lam) and lam >= 0 and math.isfinite(grain_mm) and grain_mm > 0):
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
    have = ", ".join(_g(g) for g in sorted(available)) or "none"
    for grain in wanted:
        close = [g for g in available if _same(g, _num(grain))]
        if close:
            chosen.append(min(close, key=lambda g: abs(g - _num(grain))))
            continue
        problems.append(
            Problem(
                "config/config.yaml",
                f"no dataset {planes} has grain_diameter_mm = {_g(_num(grain))} "
                f"(datasets {planes} have: {have})",
                f"set {config_key} to grain sizes present in the raw data",
                column=config_key,
            )
        )
    if problems:
        raise InputError(problems, title="cannot draw figure")
    return chosen


def _h_over_d_top(points: pd.DataFrame) -> float:
    values = pd.to_numeric(points["h_over_d"], errors="coerce").to_numpy(dtype=float)
    values = values[np.isfinite(values)]
    if values.size == 0:
        return 20.0
    return float(max(1.0, 1.08 * values.max()))


# ----------------------------------------------------------------------------- Fig. 1


def fig1(geometry: Mapping[str, Any]) -> tuple[Figure, pd.DataFrame]:
    """(a) side view of the tilted plane with the layer h, the nails H and the angle theta;
    (b) top view of the square nail lattice, diameter D and spacing Delta to scale.

    geometry: plane_length_mm, plane_width_mm, nail_diameter_mm, nail_spacing_mm,
    nail_height_mm (default 35), tilt_deg (default 25).
    """
    problems = []
    values = {}
    defaults = {"nail_height_mm": 35.0, "tilt_deg": 25.0}
    for key in (
        "plane_length_mm",
        "plane_width_mm",
        "nail_diameter_mm",
        "nail_spacing_mm",
        "nail_height_mm",
        "tilt_deg",
    ):
        value = _num(geometry.get(key, defaults.get(key)))
        if not math.isfinite(value) or value <= 0:
            problems.append(
                Problem(
                    "config/config.yaml",
                    f"figures.schematic.{key} must be a positive number, got {geometry.get(key)!r}",
                    "set it in mm (degrees for tilt_deg)",
                    column=f"figures.schematic.{key}",
                )
            )
        values[key] = value
    if not problems:
        if values["nail_spacing_mm"] <= values["nail_diameter_mm"]:
            problems.append(
                Problem(
                    "config/config.yaml",
                    "figures.schematic.nail_spacing_mm must exceed nail_diameter_mm",
                    "the spacing is centre to centre: Delta > D",
                    column="figures.schematic.nail_spacing_mm",
                )
            )
        if values["tilt_deg"] >= 90:
            problems.append(
                Problem(
                    "config/config.yaml",
                    "figures.schematic.tilt_deg must be < 90",
                    "use a tilt such as 25",
                    column="figures.schematic.tilt_deg",
                )
            )
    if problems:
        raise InputError(problems, title="cannot draw figure 1")

    length, width = values["plane_length_mm"], values["plane_width_mm"]
    diameter, spacing = values["nail_diameter_mm"], values["nail_spacing_mm"]
    height, tilt = values["nail_height_mm"], values["tilt_deg"]
    rows: list[dict] = []
    for key, value in values.items():
        rows.append(_row(panel="", series=key, kind="geometry", x_quantity=key, x=value))

    with figure_style():
        fig = _new_figure(1.7)
        grid = fig.add_gridspec(1, 2, width_ratios=(1.6, 1.0))
        ax_a = fig.add_subplot(grid[0, 0])
        ax_b = fig.add_subplot(grid[0, 1])
        _draw_side_view(ax_a, length, height, spacing, tilt, rows)
        _draw_lattice(ax_b, diameter, spacing, width, length, rows)
    return fig, _frame(rows)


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
    n_nails = 22

    ax.set_aspect("equal")
    ax.axis("off")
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

    # Table, hinge at the lower end, and the jack lifting the upper end.
    ax.plot([-0.04 * u, low[0]], [0, 0], color=BLACK, linewidth=0.6)
    ax.plot([0.03 * u] * 2, [0, top[1] - 0.03 * u * math.tan(t)], color="0.3", linewidth=1.0)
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
    # Collector on the balance, under the outflow edge.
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

    # Angle theta between the table and the plane, at the hinge.
    radius = 0.22 * u
    ax.add_patch(
        patches.Arc(
            low, 2 * radius, 2 * radius, theta1=180 - tilt, theta2=180, linewidth=0.6, color=BLACK
        )
    )
    mid = math.radians(180 - tilt / 2)
    ax.text(
        low[0] + 0.8 * radius * math.cos(mid),
        0.8 * radius * math.sin(mid),
        r"$\theta$",
        ha="center",
        va="center",
    )

    def dimension(s, size, side, label):
        """A dimension line normal to the plane, beside the plane's end at position s."""
        start = top + down * s
        end = start + normal * size
        ax.annotate(
            "",
            xy=end,
            xytext=start,
            arrowprops={
                "arrowstyle": "<|-|>",
                "linewidth": 0.5,
                "shrinkA": 0,
                "shrinkB": 0,
                "mutation_scale": 4,
                "color": BLACK,
            },
        )
        where = start + normal * size / 2 + side * down * 0.025 * u
        ax.text(*where, label, ha="right" if side < 0 else "left", va="center")

    dimension(-0.04 * u, nail, -1, r"$H$")
    dimension(length + 0.035 * u, layer, +1, r"$h$")
    # Plane length, along the plane and under it, clear of the angle.
    centre = top + down * (0.42 * length) - normal * 0.05 * u
    ax.text(
        *centre,
        rf"$L={_g(length)}$ mm",
        rotation=-tilt,
        rotation_mode="anchor",
        ha="center",
        va="top",
    )
    ax.set_xlim(-0.12 * u, bx + bw + 0.03 * u)
    ax.set_ylim(btop - bh - 0.1 * u, top[1] + (nail + 0.1 * u) * math.cos(t))
    _panel_label(ax, "a", x=0.0, y=1.0)
    rows.append(
        _row(
            panel="a",
            series="plane",
            kind="geometry",
            x_quantity="plane_length_mm",
            x=length,
            y_quantity="tilt_deg",
            y=tilt,
        )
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
                _row(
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
    dim = {
        "arrowstyle": "<|-|>",
        "linewidth": 0.5,
        "shrinkA": 0,
        "shrinkB": 0,
        "mutation_scale": 4,
        "color": BLACK,
    }
    # Delta, centre to centre, under the bottom row; D by a leader to the last nail.
    y_dim = -0.42 * spacing
    for x in (0.0, spacing):
        ax.plot(
            [x, x],
            [-0.5 * diameter - 0.06 * spacing, y_dim - 0.08 * spacing],
            color="0.4",
            linewidth=0.4,
        )
    ax.annotate("", xy=(spacing, y_dim), xytext=(0, y_dim), arrowprops=dim)
    ax.text(
        0.5 * spacing,
        y_dim - 0.1 * spacing,
        rf"$\Delta={_g(spacing)}$ mm",
        ha="center",
        va="top",
        fontsize=7,
    )
    ax.annotate(
        rf"$D={_g(diameter)}$ mm",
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
    ax.set_xlim(-0.5 * spacing, (n + 0.5) * spacing)
    ax.set_ylim(-1.2 * spacing, (n + 1.2) * spacing)
    _panel_label(ax, "b", x=0.0, y=1.0)
    rows.append(
        _row(
            panel="b",
            series="plane",
            kind="geometry",
            x_quantity="plane_length_mm",
            x=length,
            y_quantity="plane_width_mm",
            y=width,
        )
    )


# ----------------------------------------------------------------------------- Fig. 2 and 4


def _draw_stability_data(
    ax, rows, panel, dataset, points, curve, grain, plane, style, fit, h_top, series_name
) -> None:
    """Points of one (dataset, curve) with their 95% bars, and its fitted curve."""
    diameter, spacing = plane
    identity = {
        "panel": panel,
        "dataset": dataset,
        "curve": curve,
        "grain_diameter_mm": grain,
        "nail_diameter_mm": diameter if math.isfinite(spacing) else np.nan,
        "nail_spacing_mm": spacing if math.isfinite(spacing) else np.nan,
    }
    sub = points[(points["dataset"].astype(str) == dataset) & (points["curve"] == curve)]
    x = pd.to_numeric(sub["angle_deg"], errors="coerce").to_numpy(dtype=float)
    y = pd.to_numeric(sub["h_over_d"], errors="coerce").to_numpy(dtype=float)
    sd = pd.to_numeric(sub["h_over_d_sd"], errors="coerce").to_numpy(dtype=float)
    ok = np.isfinite(x) & np.isfinite(y)
    x, y, sd = x[ok], y[ok], sd[ok]
    lo, hi = y - Z95 * sd, y + Z95 * sd
    color = style["color"]
    _errorbar(ax, x, y, lo, hi, _marker_kw(style["marker"], color, curve), color)
    for xi, yi, loi, hii in zip(x, y, lo, hi, strict=True):
        rows.append(
            _row(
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
    identified = _identified(fit)
    ax.plot(
        *samples,
        color=color if identified else GREY,
        linestyle=LINESTYLE[curve],
        linewidth=0.9 if identified else 0.7,
        zorder=2,
    )
    for xi, yi in zip(*samples, strict=True):
        rows.append(
            _row(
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
    out = []
    for dataset in sorted(points["dataset"].astype(str).unique()):
        grain, d, s = _metadata_key(metadata, dataset)
        out.append((dataset, grain, (d, s)))
    return out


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
    _check_fits(fits)
    found = [(ds, g, p) for ds, g, p in _datasets_by_key(points, metadata) if math.isinf(p[1])]
    available = sorted({g for _, g, _ in found})
    chosen = _select_grains(
        available, grain_diameters_mm, "figures.fig2_grain_diameters_mm", "without nails"
    )
    chosen = sorted(set(chosen))
    selected = [(ds, g, p) for ds, g, p in found if g in chosen]
    shown = points[points["dataset"].astype(str).isin([ds for ds, _, _ in selected])]
    h_top = _h_over_d_top(shown)
    rows: list[dict] = []
    with figure_style():
        fig = _new_figure(2.7)
        ax = fig.add_subplot()
        _pin_ticks(ax)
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
                        f"d_g={_g(g)} mm",
                    )
            handles.append(_legend_tuple_handles(style["marker"], style["color"]))
            labels.append(rf"$d_g={_g(grain)}$ mm")
        handles += [
            Line2D([], [], color=BLACK, linestyle=LINESTYLE["start"]),
            Line2D([], [], color=BLACK, linestyle=LINESTYLE["stop"]),
        ]
        labels += ["fit, start", "fit, stop"]
        if any(r["kind"] == "fit" and r["identified"] is False for r in rows):
            handles.append(Line2D([], [], color=GREY, linewidth=0.7))
            labels.append("fit not identified")
        ax.set_xlabel(r"$\theta$ (°)")
        ax.set_ylabel(r"$h/d_g$")
        ax.set_ylim(0, h_top)
        ax.yaxis.set_major_locator(mpl.ticker.MaxNLocator(nbins=6, steps=[1, 2, 5, 10]))
        _legend(ax, handles, labels, loc="upper right", title="open: start, filled: stop")
    return fig, _frame(rows)


def fig4(
    points: pd.DataFrame | Sequence[pd.DataFrame],
    metadata: Mapping[str, Mapping],
    fits: pd.DataFrame,
    grain_diameter_mm: float = 0.75,
) -> tuple[Figure, pd.DataFrame]:
    """(a) start and (b) stop curves of one grain size on every plane, with their fits."""
    points = _points_frame(points)
    _check_fits(fits)
    found = _datasets_by_key(points, metadata)
    available = sorted({g for _, g, _ in found})
    (grain,) = _select_grains(
        available, [grain_diameter_mm], "figures.fig4_grain_diameter_mm", "on any plane"
    )
    selected = [(ds, g, p) for ds, g, p in found if g == grain]
    shown = points[points["dataset"].astype(str).isin([ds for ds, _, _ in selected])]
    h_top = _h_over_d_top(shown)
    styles = _plane_styles(p for _, _, p in selected)
    order = sorted(selected, key=lambda item: (-item[2][1], item[2][0], item[0]))
    rows: list[dict] = []
    with figure_style():
        fig = _new_figure(4.3)
        axes = fig.subplots(2, 1, sharex=True)
        for panel, curve, ax in zip("ab", CURVES, axes, strict=True):
            _pin_ticks(ax)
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
            ax.set_ylabel(r"$h/d_g$")
            ax.set_ylim(0, h_top)
            ax.yaxis.set_major_locator(mpl.ticker.MaxNLocator(nbins=6, steps=[1, 2, 5, 10]))
            # Above the axes: the fitted curves run into the top left corner.
            ax.set_title(f"({panel}) {curve}, $d_g={_g(grain)}$ mm", loc="left", pad=3)
            handles, labels = [], []
            for plane in sorted(styles, key=lambda k: (-k[1], k[0])):
                st = styles[plane]
                handles.append(
                    Line2D(
                        [],
                        [],
                        color=st["color"],
                        linestyle=LINESTYLE[curve],
                        linewidth=0.9,
                        **_marker_kw(st["marker"], st["color"], curve),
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
            _legend(ax, handles, labels, loc="upper right")
        axes[1].set_xlabel(r"$\theta$ (°)")
    return fig, _frame(rows)


# ----------------------------------------------------------------------------- Fig. 3


def fig3(fits: pd.DataFrame) -> tuple[Figure, pd.DataFrame]:
    """(a) tan(theta1) and tan(theta2), (b) lambda against d_g, planes without nails only.

    Error bars are the 95% CIs of the fits; a parameter whose CI is not defined is drawn as a
    hollow grey symbol with no bar. The line lambda = d_g is drawn in (b).
    """
    _check_fits(fits)
    bottom = fits[[math.isinf(_spacing(s)) for s in fits["nail_spacing_mm"]]]
    bottom = bottom.assign(_g=pd.to_numeric(bottom["grain_diameter_mm"], errors="coerce"))
    bottom = bottom.sort_values(["_g", "curve", "dataset"], kind="mergesort")
    grains = bottom["_g"].to_numpy(dtype=float)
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
        fig = _new_figure(4.0)
        axes = dict(zip("ab", fig.subplots(2, 1, sharex=True), strict=True))
        for panel, ax in axes.items():
            _pin_ticks(ax)
            handles, labels = [], []
            for name, marker, color, label in params[panel]:
                for curve in CURVES:
                    for row in bottom[bottom["curve"] == curve].to_dict("records"):
                        grain = _num(row["grain_diameter_mm"])
                        if name == "lambda":
                            value = _num(row["lambda_mm"])
                            lo, hi = _num(row["lambda_lo_mm"]), _num(row["lambda_hi_mm"])
                            quantity = "lambda_mm"
                        else:
                            value = math.tan(math.radians(_num(row[f"{name}_deg"])))
                            lo = math.tan(math.radians(_num(row[f"{name}_lo_deg"])))
                            hi = math.tan(math.radians(_num(row[f"{name}_hi_deg"])))
                            quantity = f"tan_{name}"
                        if not (math.isfinite(grain) and math.isfinite(value)):
                            continue
                        has_ci = math.isfinite(lo) and math.isfinite(hi)
                        x = grain + dodge[curve]
                        shade = color if has_ci else GREY
                        kw = _marker_kw(marker, shade, curve if has_ci else "start")
                        _errorbar(ax, [x], [value], [lo], [hi], kw, shade)
                        rows.append(
                            _row(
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
                handles.append(_legend_tuple_handles(marker, color))
                labels.append(label)
            if panel == "b":
                line_x = np.array([0.0, 1.1 * g_max])
                ax.plot(line_x, line_x, color=BLACK, linewidth=0.8, zorder=1)
                handles.append(Line2D([], [], color=BLACK, linewidth=0.8))
                labels.append(r"$\lambda=d_g$")
                for xi in line_x:
                    rows.append(
                        _row(
                            panel="b",
                            series="lambda = d_g",
                            kind="reference",
                            x_quantity="grain_diameter_mm",
                            x=xi,
                            y_quantity="lambda_mm",
                            y=xi,
                        )
                    )
                ax.set_ylabel(r"$\lambda$ (mm)")
                ax.set_xlabel(r"$d_g$ (mm)")
                ax.set_ylim(bottom=0)
            else:
                ax.set_ylabel(r"$\tan\theta_1$, $\tan\theta_2$")
                ax.set_ylim(bottom=0)
            if any(r["panel"] == panel and r["identified"] is False for r in rows):
                handles.append(Line2D([], [], linestyle="none", **_marker_kw("o", GREY, "start")))
                labels.append("CI not identified")
            if not any(r["panel"] == panel and r["kind"] == "point" for r in rows):
                _no_data(ax, "no fits on a plane without nails")
            # lambda rises to the upper right; its legend goes where the data are not.
            _legend(
                ax,
                handles,
                labels,
                loc="upper right" if panel == "a" else "lower right",
                title="open: start, filled: stop" if panel == "a" else None,
            )
            _panel_label(ax, panel)
        axes["a"].set_xlim(0, 1.12 * g_max)
    return fig, _frame(rows)


# ----------------------------------------------------------------------------- Fig. 5 and 6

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
    _require_columns(
        points,
        COLLAPSE_COLUMNS,
        "collapse points (fakirplane.collapse)",
        "use the table of fakirplane.collapse.collapse_points",
    )


def _collapse_points(ax, rows, panel, table, x_column, x_quantity, styles) -> None:
    for record in table.to_dict("records"):
        plane = _plane_key(record["nail_diameter_mm"], record["nail_spacing_mm"])
        curve = record["curve"]
        x = _num(record[x_column])
        y = _num(record["delta_tan_theta1"])
        sd = _num(record["delta_tan_theta1_sd"])
        if not (_finite(x, y) and plane in styles):
            continue
        lo, hi = y - Z95 * sd, y + Z95 * sd
        has_ci = _finite(lo, hi)
        color = styles[plane]["color"] if has_ci else GREY
        kw = _marker_kw(styles[plane]["marker"], color, curve if has_ci else "start")
        _errorbar(ax, [x], [y], [lo], [hi], kw, color)
        rows.append(
            _plane_point_row(
                panel,
                styles[plane],
                record,
                plane,
                has_ci,
                (x_quantity, x),
                ("delta_tan_theta1", y, lo, hi),
            )
        )


def _plane_point_row(panel, style, record, plane, has_ci, x_pair, y_quad) -> dict:
    """The data row of one plotted (grain size, plane, curve) point with its 95% error bar."""
    x_quantity, x = x_pair
    y_quantity, y, lo, hi = y_quad
    return _row(
        panel=panel,
        series=f"{style['label'].replace('$', '')} {record['curve']}",
        kind="point",
        dataset=record.get("dataset"),
        curve=record["curve"],
        grain_diameter_mm=_num(record["grain_diameter_mm"]),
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


def _ci_pair(value: Any) -> tuple[float, float]:
    if isinstance(value, (list, tuple, np.ndarray)) and len(value) == 2:
        return _num(value[0]), _num(value[1])
    return math.nan, math.nan


def fig5(collapse_points: pd.DataFrame, summary: Mapping[str, Any]) -> tuple[Figure, pd.DataFrame]:
    """Delta tan(theta1) against d_g per nail spacing, with the per-spacing lines through 0."""
    _check_collapse(collapse_points)
    table = collapse_points
    styles = _plane_styles(
        _plane_key(d, s)
        for d, s in zip(table["nail_diameter_mm"], table["nail_spacing_mm"], strict=True)
    )
    styles.pop((0.0, math.inf), None)
    rows: list[dict] = []
    grains = pd.to_numeric(table["grain_diameter_mm"], errors="coerce").to_numpy(dtype=float)
    g_max = float(np.nanmax(grains)) if np.isfinite(grains).any() else 1.0
    with figure_style():
        fig = _new_figure(2.6)
        ax = fig.add_subplot()
        _pin_ticks(ax)
        _collapse_points(ax, rows, "", table, "grain_diameter_mm", "grain_diameter_mm", styles)
        handles, labels = [], []
        line_x = np.array([0.0, 1.08 * g_max])
        for plane in sorted(styles, key=lambda k: (-k[1], k[0])):
            st = styles[plane]
            entry = next(
                (
                    e
                    for e in summary.get("per_spacing", [])
                    if _same(_spacing(e.get("nail_spacing_mm")), plane[1])
                    and (
                        not _finite(e.get("nail_diameter_mm"))
                        or _same(_num(e.get("nail_diameter_mm")), plane[0])
                    )
                ),
                None,
            )
            slope = _num(entry.get("slope_per_mm")) if entry else math.nan
            label = st["label"]
            if math.isfinite(slope):
                lo, hi = _ci_pair(entry.get("slope_ci95"))
                ax.plot(line_x, slope * line_x, color=st["color"], linewidth=0.9, zorder=2)
                label += f": slope {slope:.3f} mm$^{{-1}}$"
                for xi in line_x:
                    rows.append(
                        _row(
                            series=f"{st['label'].replace('$', '')} fit",
                            kind="fit",
                            nail_diameter_mm=plane[0],
                            nail_spacing_mm=plane[1],
                            identified=_finite(lo, hi),
                            x_quantity="grain_diameter_mm",
                            x=xi,
                            y_quantity="delta_tan_theta1",
                            y=slope * xi,
                            y_lo=lo * xi,
                            y_hi=hi * xi,
                        )
                    )
            handles.append(
                (
                    *_legend_tuple_handles(st["marker"], st["color"]),
                    Line2D([], [], color=st["color"], linewidth=0.9),
                )
            )
            labels.append(label)
        _collapse_legend_extras(ax, rows, handles, labels)
        if not rows:
            _no_data(ax, "no fakir-plane fits")
        ax.axhline(0.0, color="0.6", linewidth=0.4, zorder=0)
        ax.set_xlim(0, line_x[-1])
        ax.set_xlabel(r"$d_g$ (mm)")
        ax.set_ylabel(r"$\tan\theta_1-\tan\theta_1^\infty$")
        _legend(ax, handles, labels, loc="upper left", title="open: start, filled: stop")
    return fig, _frame(rows)


def _collapse_legend_extras(ax, rows, handles, labels) -> None:
    if any(r["kind"] == "point" and r["identified"] is False for r in rows):
        handles.append(Line2D([], [], linestyle="none", **_marker_kw("o", GREY, "start")))
        labels.append("CI not identified")


def fig6(collapse_points: pd.DataFrame, summary: Mapping[str, Any]) -> tuple[Figure, pd.DataFrame]:
    """Delta tan(theta1) against D d_g / Delta^2 with the collapse line and its 95% band."""
    _check_collapse(collapse_points)
    table = collapse_points
    styles = _plane_styles(
        _plane_key(d, s)
        for d, s in zip(table["nail_diameter_mm"], table["nail_spacing_mm"], strict=True)
    )
    styles.pop((0.0, math.inf), None)
    xs = pd.to_numeric(table["x_D_dg_over_spacing2"], errors="coerce").to_numpy(dtype=float)
    x_max = float(np.nanmax(xs)) if np.isfinite(xs).any() else 0.05
    rows: list[dict] = []
    with figure_style():
        fig = _new_figure(2.6)
        ax = fig.add_subplot()
        _pin_ticks(ax)
        _collapse_points(
            ax, rows, "", table, "x_D_dg_over_spacing2", "x_D_dg_over_spacing2", styles
        )
        handles, labels = [], []
        for plane in sorted(styles, key=lambda k: (-k[1], k[0])):
            st = styles[plane]
            handles.append(_legend_tuple_handles(st["marker"], st["color"]))
            labels.append(st["label"])
        _collapse_legend_extras(ax, rows, handles, labels)
        slope = _num(summary.get("slope"))
        lo, hi = _ci_pair(summary.get("slope_ci95"))
        line_x = np.linspace(0.0, 1.08 * x_max, 2)
        if math.isfinite(slope):
            if _finite(lo, hi):
                band = ax.fill_between(
                    line_x, lo * line_x, hi * line_x, color="0.8", linewidth=0, zorder=0
                )
                handles.append(band)
                labels.append(f"95% CI [{lo:.2f}, {hi:.2f}]")
            ax.plot(line_x, slope * line_x, color=BLACK, linewidth=0.9, zorder=1)
            handles.insert(len(styles), Line2D([], [], color=BLACK, linewidth=0.9))
            labels.insert(len(styles), f"fit: slope {slope:.2f}")
            for xi in line_x:
                rows.append(
                    _row(
                        series="collapse fit",
                        kind="fit",
                        identified=_finite(lo, hi),
                        x_quantity="x_D_dg_over_spacing2",
                        x=xi,
                        y_quantity="delta_tan_theta1",
                        y=slope * xi,
                        y_lo=lo * xi,
                        y_hi=hi * xi,
                    )
                )
        if not any(r["kind"] == "point" for r in rows):
            _no_data(ax, "no fakir-plane fits")
        ax.axhline(0.0, color="0.6", linewidth=0.4, zorder=0)
        ax.set_xlim(0, line_x[-1])
        ax.set_xlabel(r"$D\,d_g/\Delta^2$")
        ax.set_ylabel(r"$\tan\theta_1-\tan\theta_1^\infty$")
        _legend(ax, handles, labels, loc="upper left", title="open: start, filled: stop")
    return fig, _frame(rows)


# ----------------------------------------------------------------------------- critical height

HC_COLUMNS = (
    "grain_diameter_mm",
    "nail_spacing_mm",
    "nail_diameter_mm",
    "curve",
    "h_c_over_d",
)
# Delta^2 / (D d_g): either name is accepted (collapse.critical_height writes the second).
HC_X_COLUMNS = ("delta2_over_D_dg", "spacing2_over_D_dg")


def fig_hc(
    critical: pd.DataFrame,
    summary: Mapping[str, Any] | None = None,
    prediction_slope: float | None = None,
    h_over_d_max: float | None = 20.0,
) -> tuple[Figure, pd.DataFrame]:
    """Critical thickness h_c/d_g against Delta^2/(D d_g), log-log, with eq. (6).

    Eq. (6) reads h_c/d_g ~ k Delta^2/(D d_g) with k = (tan theta2 - tan theta1)/alpha, a
    constant in the paper's argument. prediction_slope is k; by default the median over the
    table of h_c_over_d / (Delta^2/(D d_g)), i.e. the typical k of the data. summary (the
    collapse summary) only adds its alpha to the legend. Optional columns h_c_over_d_lo / _hi
    give the error bars. h_over_d_max draws the thickest layer measured (None: not drawn).
    """
    what = "critical height table (results/tables/critical_height.csv)"
    fix = "use the table of fakirplane.collapse.critical_height"
    _require_columns(critical, HC_COLUMNS, what, fix)
    x_column = next((c for c in HC_X_COLUMNS if c in critical.columns), None)
    if x_column is None:
        _require_columns(critical, HC_X_COLUMNS[:1], what, fix)
    table = critical
    alpha = _num((summary or {}).get("alpha"))
    styles = _plane_styles(
        _plane_key(d, s)
        for d, s in zip(table["nail_diameter_mm"], table["nail_spacing_mm"], strict=True)
    )
    styles.pop((0.0, math.inf), None)
    x_all = pd.to_numeric(table[x_column], errors="coerce").to_numpy(dtype=float)
    y_all = pd.to_numeric(table["h_c_over_d"], errors="coerce").to_numpy(dtype=float)
    good = np.isfinite(x_all) & np.isfinite(y_all) & (x_all > 0) & (y_all > 0)
    if prediction_slope is None and good.any():
        prediction_slope = float(np.median(y_all[good] / x_all[good]))
    y_floor = float(y_all[good].min()) / 3.0 if good.any() else 1.0
    y_ceiling = float(y_all[good].max()) * 3.0 if good.any() else 10.0
    rows: list[dict] = []
    with figure_style():
        fig = _new_figure(2.6)
        ax = fig.add_subplot()
        _pin_ticks(ax)
        for record in table.to_dict("records"):
            plane = _plane_key(record["nail_diameter_mm"], record["nail_spacing_mm"])
            x, y = _num(record[x_column]), _num(record["h_c_over_d"])
            if not (_finite(x, y) and x > 0 and y > 0 and plane in styles):
                continue
            lo, hi = _num(record.get("h_c_over_d_lo")), _num(record.get("h_c_over_d_hi"))
            has_ci = _finite(lo, hi)
            st = styles[plane]
            curve = record["curve"]
            # On a log axis a lower end at or below 0 is drawn down to the bottom of the axes.
            _errorbar(
                ax,
                [x],
                [y],
                [max(lo, y_floor) if has_ci else lo],
                [hi],
                _marker_kw(st["marker"], st["color"], curve),
                st["color"],
            )
            rows.append(
                _plane_point_row(
                    "", st, record, plane, has_ci, (x_column, x), ("h_c_over_d", y, lo, hi)
                )
            )
        handles, labels = [], []
        for plane in sorted(styles, key=lambda k: (-k[1], k[0])):
            handles.append(_legend_tuple_handles(styles[plane]["marker"], styles[plane]["color"]))
            labels.append(styles[plane]["label"])
        if good.any():
            x_lo, x_hi = float(x_all[good].min()) / 1.5, float(x_all[good].max()) * 1.5
            line_x = np.geomspace(x_lo, x_hi, 2)
            if prediction_slope is not None and math.isfinite(prediction_slope):
                ax.plot(line_x, prediction_slope * line_x, color=BLACK, linewidth=0.9, zorder=1)
                handles.append(Line2D([], [], color=BLACK, linewidth=0.9))
                with_alpha = rf", $\alpha={_g(alpha)}$" if math.isfinite(alpha) else ""
                labels.append(
                    rf"eq. (6): $(\tan\theta_2-\tan\theta_1)/\alpha={prediction_slope:.3g}$"
                    + with_alpha
                )
                for xi in line_x:
                    rows.append(
                        _row(
                            series="eq. (6)",
                            kind="fit",
                            x_quantity=x_column,
                            x=xi,
                            y_quantity="h_c_over_d",
                            y=prediction_slope * xi,
                        )
                    )
            if h_over_d_max is not None:
                ax.axhline(h_over_d_max, color=GREY, linewidth=0.7, linestyle=":", zorder=0)
                handles.append(Line2D([], [], color=GREY, linewidth=0.7, linestyle=":"))
                labels.append(rf"$h/d_g={_g(h_over_d_max)}$, thickest layers measured")
                for xi in line_x:
                    rows.append(
                        _row(
                            series="largest measured h/d_g",
                            kind="reference",
                            x_quantity=x_column,
                            x=xi,
                            y_quantity="h_c_over_d",
                            y=h_over_d_max,
                        )
                    )
            ax.set_xscale("log")
            ax.set_yscale("log")
            ax.set_xlim(x_lo, x_hi)
            top = max(y_ceiling, 1.5 * (h_over_d_max or 0.0))
            ax.set_ylim(y_floor, top)
            for axis in (ax.xaxis, ax.yaxis):
                # Plain numbers at 1, 2, 5 x 10^k: the default labels every minor tick here.
                axis.set_major_locator(mpl.ticker.LogLocator(base=10, subs=(1.0, 2.0, 5.0)))
                axis.set_major_formatter(mpl.ticker.FuncFormatter(lambda v, _: f"{v:g}"))
                axis.set_minor_locator(mpl.ticker.LogLocator(base=10, subs=np.arange(2, 10)))
                axis.set_minor_formatter(mpl.ticker.NullFormatter())
        else:
            _no_data(ax, "no critical heights")
        ax.set_xlabel(r"$\Delta^2/(D\,d_g)$")
        ax.set_ylabel(r"$h_c/d_g$")
        # The data rise from lower left to upper right: the lower right corner is free.
        _legend(ax, handles, labels, loc="lower right", title="open: start, filled: stop")
    return fig, _frame(rows)


# ----------------------------------------------------------------------------- benchmark

BENCH_COLUMNS = ("method", "setting", "parameter", "seconds_per_dataset", "coverage95")
PARAMETER_LABELS = {
    "theta1_deg": r"$\theta_1$",
    "theta2_deg": r"$\theta_2$",
    "lambda_mm": r"$\lambda$",
    "slope": "collapse slope",
}
PARAMETER_MARKERS = ("o", "s", "^", "D", "v", "p", "h")
METHOD_COLORS = (BLUE, VERMILLION, GREEN, PURPLE, ORANGE, SKY, BLACK)


def fig_speed_accuracy(
    benchmark: pd.DataFrame, nominal: float = 0.95
) -> tuple[Figure, pd.DataFrame]:
    """Coverage error of the 95% CIs against the time each uncertainty method costs.

    benchmark: rows (method, setting, parameter) with seconds_per_dataset and coverage95 (a
    fraction); an optional n_replicates column draws the Monte-Carlo band of a perfect method.
    """
    _require_columns(
        benchmark,
        BENCH_COLUMNS,
        "benchmark table (results/benchmarks/speed_accuracy.csv)",
        "use the table written by the benchmark script",
    )
    table = benchmark.copy()
    table["_t"] = pd.to_numeric(table["seconds_per_dataset"], errors="coerce")
    table["_c"] = pd.to_numeric(table["coverage95"], errors="coerce")
    table["method"] = table["method"].astype(str)
    table["setting"] = table["setting"].astype(str)
    table["parameter"] = table["parameter"].astype(str)
    table = table[np.isfinite(table["_t"]) & np.isfinite(table["_c"]) & (table["_t"] > 0)]
    methods = list(dict.fromkeys(table.sort_values("_t", kind="mergesort")["method"]))
    parameters = sorted(
        table["parameter"].unique(),
        key=lambda p: (
            list(PARAMETER_LABELS).index(p) if p in PARAMETER_LABELS else len(PARAMETER_LABELS),
            p,
        ),
    )
    colors = {m: METHOD_COLORS[i % len(METHOD_COLORS)] for i, m in enumerate(methods)}
    markers = {p: PARAMETER_MARKERS[i % len(PARAMETER_MARKERS)] for i, p in enumerate(parameters)}
    rows: list[dict] = []
    with figure_style():
        fig = _new_figure(3.0)
        ax = fig.add_subplot()
        _pin_ticks(ax)
        if table.empty:
            _no_data(ax, "no benchmark results")
        else:
            t_lo, t_hi = float(table["_t"].min()) / 2.0, float(table["_t"].max()) * 2.0
            band = None
            if "n_replicates" in table.columns:
                n = pd.to_numeric(table["n_replicates"], errors="coerce").to_numpy(dtype=float)
                n = n[np.isfinite(n) & (n > 0)]
                if n.size:
                    # A method with exact coverage still scatters by this much (binomial, 95%).
                    half = 100 * Z95 * math.sqrt(nominal * (1 - nominal) / float(np.min(n)))
                    band = ax.axhspan(-half, half, color="0.88", linewidth=0, zorder=0)
                    band_label = f"scatter of exact 95% ({int(np.min(n))} replicates)"
                    for yi, q in ((-half, "lo"), (half, "hi")):
                        rows.append(
                            _row(
                                series=f"Monte-Carlo band {q}",
                                kind="reference",
                                x_quantity="seconds_per_dataset",
                                x=np.nan,
                                y_quantity="coverage_error_pct",
                                y=yi,
                            )
                        )
            ax.axhline(0.0, color=GREY, linewidth=0.6, zorder=1)
            for method in methods:
                for parameter in parameters:
                    sub = table[(table["method"] == method) & (table["parameter"] == parameter)]
                    sub = sub.sort_values("_t", kind="mergesort")
                    if sub.empty:
                        continue
                    x = sub["_t"].to_numpy(dtype=float)
                    y = 100.0 * (sub["_c"].to_numpy(dtype=float) - nominal)
                    ax.plot(
                        x,
                        y,
                        color=colors[method],
                        linewidth=0.5,
                        marker=markers[parameter],
                        markersize=MARKER_SIZE,
                        markerfacecolor="white",
                        markeredgecolor=colors[method],
                        zorder=3,
                    )
                    for xi, yi, setting in zip(x, y, sub["setting"], strict=True):
                        rows.append(
                            _row(
                                series=f"{method} {parameter}",
                                kind="point",
                                method=method,
                                setting=setting,
                                parameter=parameter,
                                x_quantity="seconds_per_dataset",
                                x=xi,
                                y_quantity="coverage_error_pct",
                                y=yi,
                            )
                        )
            # Label each method's settings once, under its lowest point at that setting.
            for method in methods:
                sub = table[table["method"] == method]
                settings = sub["setting"].unique()
                if len(settings) < 2:
                    continue
                for setting in settings:
                    part = sub[sub["setting"] == setting]
                    y_min = 100.0 * (float(part["_c"].min()) - nominal)
                    ax.annotate(
                        setting,
                        (float(part["_t"].median()), y_min),
                        xytext=(0, -5),
                        textcoords="offset points",
                        ha="center",
                        va="top",
                        fontsize=7,
                        color=colors[method],
                    )
            ax.set_xscale("log")
            ax.set_xlim(t_lo, t_hi)
            # Methods (colours) above the axes, parameters (symbols) below: one row each.
            fig.legend(
                [Line2D([], [], color=colors[m], linewidth=2.0) for m in methods],
                methods,
                loc="outside upper center",
                ncols=min(len(methods), 4),
                handlelength=1.4,
                columnspacing=1.2,
            )
            handles = [
                Line2D(
                    [],
                    [],
                    linestyle="none",
                    marker=markers[p],
                    color=BLACK,
                    markerfacecolor="white",
                    markersize=MARKER_SIZE,
                )
                for p in parameters
            ]
            labels = [PARAMETER_LABELS.get(p, p) for p in parameters]
            if band is not None:
                handles.append(band)
                labels.append(band_label)
            fig.legend(
                handles,
                labels,
                loc="outside lower center",
                ncols=min(len(handles), 3),
                handlelength=1.4,
                columnspacing=1.2,
            )
            y_all = 100.0 * (table["_c"].to_numpy(dtype=float) - nominal)
            span = float(np.ptp(y_all)) + 1.0
            ax.set_ylim(
                min(-5.0, float(y_all.min()) - 0.25 * span),
                max(5.0, float(y_all.max()) + 0.15 * span),
            )
        ax.set_xlabel("time per dataset (s)")
        ax.set_ylabel("95% CI coverage − 95% (points)")
    return fig, _frame(rows)


def fig_residuals(residuals: pd.DataFrame) -> tuple[Figure, pd.DataFrame]:
    """Angle residuals of both stability laws against h/lambda-free thickness h/d_g.

    residuals: results/tables/model_residuals.csv (dataset, curve, law, h_mm, angle_deg,
    residual_deg) plus grain_diameter_mm, or h_over_d directly.  One panel per law; a law that
    misdescribes the data shows a trend with h instead of scatter about zero.
    """
    needed = {"dataset", "curve", "law", "h_mm", "residual_deg"}
    missing = sorted(needed - set(residuals.columns))
    if missing:
        raise InputError([Problem("model residuals", f"missing columns: {', '.join(missing)}", "")])
    laws = sorted(residuals["law"].unique())
    datasets = sorted(residuals["dataset"].astype(str).unique())
    rows: list[dict] = []
    with figure_style():
        fig = _new_figure(1.6 * max(len(laws), 1) + 1.0)
        axes = fig.subplots(max(len(laws), 1), 1, sharex=True, sharey=True, squeeze=False)[:, 0]
        for ax, law in zip(axes, laws, strict=False):
            _pin_ticks(ax)
            for i, dataset in enumerate(datasets):
                sel = residuals[(residuals["law"] == law) & (residuals["dataset"] == dataset)]
                for curve in CURVES:
                    part = sel[sel["curve"] == curve]
                    if part.empty:
                        continue
                    x = part["h_mm"].to_numpy(float)
                    y = part["residual_deg"].to_numpy(float)
                    color = GRAIN_COLORS[i % len(GRAIN_COLORS)]
                    kw = _marker_kw(GRAIN_MARKERS[i % len(GRAIN_MARKERS)], color, curve)
                    label = (
                        dataset.removesuffix("_bottom")
                        if (ax is axes[0] and curve == "stop")
                        else None
                    )
                    ax.plot(x, y, linestyle="none", label=label, **{**kw, "markersize": 2.0})
                    for xi, yi in zip(x, y, strict=True):
                        rows.append(
                            _row(
                                panel=law,
                                series=f"{dataset} {curve}",
                                kind="point",
                                dataset=dataset,
                                curve=curve,
                                x_quantity="h_mm",
                                x=xi,
                                y_quantity="residual_deg",
                                y=yi,
                            )
                        )
            ax.axhline(0.0, color=BLACK, linewidth=0.6)
            ax.set_xscale("log")
            ax.set_ylabel(r"$\theta-\theta_{\rm fit}$ (°)")
            ax.set_title(law, loc="left")
        fig.legend(
            loc="outside lower center",
            ncol=4,
            fontsize=7,
            handletextpad=0.2,
            columnspacing=0.8,
            title="open: start, filled: stop",
            title_fontsize=7,
        )
        axes[-1].set_xlabel(r"$h$ (mm)")
    return fig, _frame(rows)
