"""Figures (fakirplane.report): each runs on small synthetic tables, returns what it draws,
saves stable bytes."""

from __future__ import annotations

import math
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import matplotlib as mpl
import numpy as np
import pandas as pd
import pytest

from fakirplane import contracts
from fakirplane.errors import InputError
from fakirplane.io import files
from fakirplane.report import (
    fig_collapse,
    fig_critical,
    fig_curves,
    fig_parameters,
    fig_setup,
    figures,
    study_figure,
    style,
)
from fakirplane.science import law
from fakirplane.science.stats import Z95

GEOMETRY = {
    "plane_length_mm": 300.0,
    "plane_width_mm": 180.0,
    "nail_diameter_mm": 2.0,
    "nail_spacing_mm": 7.0710678,
    "nail_height_mm": 35.0,
    "tilt_deg": 25.0,
}

# (grain_mm, curve) -> (theta1_deg, theta2_deg, lambda_mm), values of the paper's Fig. 2 caption.
BOTTOM = {
    (0.33, "start"): (27.6, 59.1, 0.31),
    (0.33, "stop"): (23.1, 58.8, 0.31),
    (0.75, "start"): (25.4, 46.9, 0.71),
    (0.75, "stop"): (22.7, 46.3, 0.79),
    (1.2, "start"): (19.1, 36.4, 1.1),
    (1.2, "stop"): (17.3, 35.5, 1.1),
}
SPACINGS_MM = (14.142136, 7.0710678)
NAIL_MM = 2.0


def _theta1_fakir(theta1_deg: float, grain_mm: float, spacing_mm: float) -> float:
    x = NAIL_MM * grain_mm / spacing_mm**2
    return math.degrees(math.atan(math.tan(math.radians(theta1_deg)) + 5.5 * x))


def make_datasets(seed: int = 1):
    """Points tables, metadata and the fits table of 3 grain sizes on 3 planes."""
    rng = np.random.default_rng(seed)
    points, metadata, fits = [], {}, []
    for grain in (0.33, 0.75, 1.2):
        for spacing in (None, *SPACINGS_MM):
            dataset = f"g{grain}_" + ("bottom" if spacing is None else f"s{spacing:.3g}")
            metadata[dataset] = {
                "grain_diameter_mm": grain,
                "nail_diameter_mm": None if spacing is None else NAIL_MM,
                "nail_spacing_mm": spacing,
            }
            for curve in ("start", "stop"):
                t1, t2, lam = BOTTOM[(grain, curve)]
                if spacing is not None:
                    t1 = _theta1_fakir(t1, grain, spacing)
                angles = np.sort(rng.uniform(t1 + 0.6, min(t2 - 1.0, 45.0), 12))
                h = law.h_from_theta(angles, t1, t2, lam) * (1 + 0.03 * rng.standard_normal(12))
                points.append(
                    pd.DataFrame(
                        {
                            "dataset": dataset,
                            "run": 1,
                            "avalanche": np.arange(1, 13),
                            "curve": curve,
                            "angle_deg": angles,
                            "h_mm": h,
                            "h_sd_mm": 0.03 * h,
                            "h_over_d": h / grain,
                            "h_over_d_sd": 0.03 * h / grain,
                        }
                    )
                )
                fits.append(
                    {
                        "dataset": dataset,
                        "curve": curve,
                        "grain_diameter_mm": grain,
                        "nail_diameter_mm": np.nan if spacing is None else NAIL_MM,
                        "nail_spacing_mm": np.nan if spacing is None else spacing,
                        "theta1_deg": t1,
                        "theta1_lo_deg": t1 - 0.3,
                        "theta1_hi_deg": t1 + 0.4,
                        "theta2_deg": t2,
                        "theta2_lo_deg": t2 - 1.5 if spacing is None else np.nan,
                        "theta2_hi_deg": t2 + 2.0 if spacing is None else np.nan,
                        "lambda_mm": lam,
                        "lambda_lo_mm": 0.8 * lam if spacing is None else np.nan,
                        "lambda_hi_mm": 1.25 * lam if spacing is None else np.nan,
                        "fixed": "" if spacing is None else "theta2_deg;lambda_mm",
                        "identified": True,
                        "n_points": 12,
                        "law": "hyperbolic",
                    }
                )
    return points, metadata, pd.DataFrame(fits)


def make_collapse():
    rows = []
    for grain in (0.33, 0.75, 1.2):
        for spacing in SPACINGS_MM:
            for curve, offset in (("start", 0.002), ("stop", -0.002)):
                x = NAIL_MM * grain / spacing**2
                row = {"grain_diameter_mm": grain, "nail_diameter_mm": NAIL_MM}
                row.update(nail_spacing_mm=spacing, curve=curve, tan_theta1=0.4 + 5.5 * x)
                row.update(tan_theta1_inf=0.4, delta_tan_theta1=5.5 * x + offset)
                rows.append({**row, "delta_tan_theta1_sd": 0.004, "x_D_dg_over_spacing2": x})
    summary = {
        "slope": 5.5,
        "slope_ci95": [5.1, 5.9],
        "n_points": len(rows),
        "per_spacing": [
            {
                "nail_spacing_mm": s,
                "nail_diameter_mm": NAIL_MM,
                "slope_per_mm": 5.5 * NAIL_MM / s**2,
                "slope_ci95": [5.0 * NAIL_MM / s**2, 6.0 * NAIL_MM / s**2],
            }
            for s in SPACINGS_MM
        ],
    }
    return pd.DataFrame(rows), summary


def make_critical():
    rows = []
    for grain in (0.33, 0.75, 1.2):
        for spacing in SPACINGS_MM:
            for curve, k in (("start", 0.12), ("stop", 0.11)):
                x = spacing**2 / (NAIL_MM * grain)
                plane = {"grain_diameter_mm": grain, "nail_spacing_mm": spacing}
                plane["nail_diameter_mm"] = NAIL_MM
                rows.append({**plane, "curve": curve, "h_c_over_d": k * x, "delta2_over_D_dg": x})
    return pd.DataFrame(rows)


def make_benchmark():
    rows = []
    methods = {
        "covariance": [("none", 0.02, -0.04)],
        "bootstrap": [("n_boot=100", 0.5, -0.03), ("n_boot=1000", 5.0, -0.01)],
        "profile": [("none", 0.4, 0.005)],
        "emcee": [("steps=2000", 12.0, -0.002)],
    }
    for method, settings in methods.items():
        for setting, seconds, shift in settings:
            for i, parameter in enumerate(
                ("theta1_deg", "theta2_deg", "lambda_mm", "collapse_slope")
            ):
                row = {"method": method, "setting": setting, "parameter": parameter}
                coverage = 0.95 + shift - 0.005 * i
                row.update(seconds_per_dataset=seconds, coverage95=coverage)
                row.update(coverage95_lo=coverage - 0.03, coverage95_hi=min(coverage + 0.02, 1.0))
                row.update(rmse=0.1 * (i + 1), ci_width=2 * 1.959963984540054 * 0.1 * (i + 1))
                rows.append({**row, "n_replicates": 200 if seconds < 5 else 6})
    return pd.DataFrame(rows)


def figure_bytes(fig, fmt: str) -> bytes:
    """The bytes the workflow writes: fixed metadata, the figures' style applied while saving."""
    return files.figure_bytes(fig, fmt, rc=style.STYLE)


def _axes(fig):
    return [ax for ax in fig.axes if ax.get_visible()]


def _plotted_points(fig) -> int:
    """How many point markers the axes hold (lines with a marker and no line style)."""
    # Error-bar caps are markers too ("_", "|"); they are not points.
    no_marker = (None, "", "None", "none", "_", "|")
    return sum(
        len(line.get_xdata())
        for ax in fig.axes
        for line in ax.get_lines()
        if line.get_marker() not in no_marker and line.get_linestyle() in ("None", "none", "")
    )


@pytest.fixture(scope="module")
def datasets():
    return make_datasets()


def test_fig1_draws_the_configured_lattice():
    fig, data = fig_setup.fig1(GEOMETRY)
    assert len(_axes(fig)) == 2
    nails = data[(data["panel"] == "b") & (data["series"] == "nail")]
    assert len(nails) == 16
    spacings = np.diff(np.sort(nails["x"].unique()))
    assert np.allclose(spacings, GEOMETRY["nail_spacing_mm"])
    circles = [p for p in fig.axes[1].patches if isinstance(p, mpl.patches.Circle)]
    assert len(circles) == 16
    assert circles[0].get_radius() == pytest.approx(GEOMETRY["nail_diameter_mm"] / 2)
    geometry = data[data["kind"] == "geometry"].set_index("series")
    assert geometry.loc["tilt_deg", "x"] == pytest.approx(25.0)
    fig14, data14 = fig_setup.fig1({**GEOMETRY, "nail_spacing_mm": 14.142136})
    nails14 = data14[(data14["panel"] == "b") & (data14["series"] == "nail")]
    assert nails14["x"].max() == pytest.approx(3 * 14.142136)


def test_fig1_rejects_a_spacing_smaller_than_the_nail():
    with pytest.raises(InputError, match="must exceed nail_diameter_mm"):
        fig_setup.fig1({**GEOMETRY, "nail_spacing_mm": 1.5})
    with pytest.raises(InputError) as caught:
        fig_setup.fig1({**GEOMETRY, "plane_length_mm": -1, "tilt_deg": "steep"})
    assert len(caught.value.problems) == 2


def test_fig2_plots_points_and_fits(datasets):
    points, metadata, fits = datasets
    fig, data = fig_curves.fig2(points, metadata, fits, grain_diameters_mm=[0.33, 0.75, 1.2])
    assert len(_axes(fig)) == 1
    pts = data[data["kind"] == "point"]
    # 3 grain sizes x 2 curves x 12 points, all from planes without nails.
    assert len(pts) == 72
    assert pts["nail_spacing_mm"].isna().all()
    assert _plotted_points(fig) == 72
    bottom = pd.concat(points)
    bottom = bottom[bottom["dataset"].str.endswith("bottom")]
    assert np.allclose(np.sort(pts["y"]), np.sort(bottom["h_over_d"]))
    # Error bars are the 95% interval of h/d_g.
    one = pts.iloc[0]
    src = bottom[(bottom["dataset"] == one["dataset"]) & np.isclose(bottom["angle_deg"], one["x"])]
    assert one["y_hi"] - one["y"] == pytest.approx(Z95 * src["h_over_d_sd"].iloc[0])
    # Fitted curve samples lie on the law with the fit table's parameters.
    for (grain, curve), (t1, t2, lam) in BOTTOM.items():
        curve_rows = data[
            (data["kind"] == "fit")
            & (data["curve"] == curve)
            & np.isclose(data["grain_diameter_mm"], grain)
        ]
        assert len(curve_rows) > 50
        expected = law.theta_from_h(curve_rows["y"].to_numpy() * grain, t1, t2, lam)
        assert np.allclose(curve_rows["x"], expected)
        assert curve_rows["y"].min() == 0.0
        assert curve_rows["x"].max() == pytest.approx(t2)
    dashed = [ln for ln in fig.axes[0].get_lines() if ln.get_linestyle() == "--"]
    solid = [ln for ln in fig.axes[0].get_lines() if ln.get_linestyle() == "-"]
    assert len(dashed) == 3 and len(solid) == 3


def test_fig2_selects_grain_sizes_and_names_a_missing_one(datasets):
    points, metadata, fits = datasets
    fig, data = fig_curves.fig2(points, metadata, fits, grain_diameters_mm=[0.75])
    assert set(data["grain_diameter_mm"]) == {0.75}
    with pytest.raises(
        InputError, match=r"grain_diameter_mm = 0\.5 .*0\.33, 0\.75, 1\.2"
    ) as caught:
        fig_curves.fig2(points, metadata, fits, grain_diameters_mm=[0.5, 0.75, 2.0])
    assert len(caught.value.problems) == 2  # every missing grain size at once
    with pytest.raises(InputError, match=r"figures\.fig4\.grain_diameter_mm"):
        fig_curves.fig4(points, metadata, fits, grain_diameter_mm=0.6)


def test_fig2_reports_missing_columns(datasets):
    points, metadata, fits = datasets
    with pytest.raises(InputError) as caught:
        fig_curves.fig2(points, metadata, fits.drop(columns=["theta1_deg", "lambda_mm"]))
    assert {p.column for p in caught.value.problems} == {"theta1_deg", "lambda_mm"}


def test_fig3_parameters_with_cis(datasets):
    _, _, fits = datasets
    fig, data = fig_parameters.fig3(fits)
    assert len(_axes(fig)) == 2
    a = data[(data["panel"] == "a") & (data["kind"] == "point")]
    b = data[(data["panel"] == "b") & (data["kind"] == "point")]
    assert len(a) == 12 and len(b) == 6  # bottom fits only: 3 grains x 2 curves
    row = a[
        (a["y_quantity"] == "tan_theta1")
        & (a["curve"] == "stop")
        & np.isclose(a["grain_diameter_mm"], 0.75)
    ].iloc[0]
    assert row["y"] == pytest.approx(math.tan(math.radians(22.7)))
    assert row["y_lo"] == pytest.approx(math.tan(math.radians(22.4)))
    assert row["y_hi"] == pytest.approx(math.tan(math.radians(23.1)))
    lam = b[(b["curve"] == "start") & np.isclose(b["grain_diameter_mm"], 1.2)].iloc[0]
    assert (lam["y"], lam["y_lo"], lam["y_hi"]) == pytest.approx((1.1, 0.88, 1.375))
    line = data[data["series"] == "lambda = d_g"]
    assert np.allclose(line["x"], line["y"])
    # Start and stop are shifted apart for legibility; the true d_g is kept in its own column.
    assert (a["x"] - a["grain_diameter_mm"]).abs().max() < 0.02


def test_fig3_with_unidentified_fits_still_renders(datasets):
    _, _, fits = datasets
    fits = fits.copy()
    bad = fits["dataset"].eq("g0.33_bottom")
    fits.loc[bad, ["theta2_lo_deg", "theta2_hi_deg", "lambda_lo_mm", "lambda_hi_mm"]] = np.nan
    fits.loc[bad, "identified"] = False
    fits.loc[fits["dataset"].eq("g1.2_bottom") & fits["curve"].eq("stop"), "theta1_deg"] = np.nan
    fig, data = fig_parameters.fig3(fits)
    pts = data[data["kind"] == "point"]
    flagged = pts[pts["identified"] == False]  # noqa: E712
    assert len(flagged) == 4  # tan theta2 and lambda, start and stop, of d_g = 0.33 mm
    assert flagged["y_lo"].isna().all()
    assert len(pts) == 17  # the NaN theta1 is not drawn
    png = figure_bytes(fig, "png")
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    labels = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert "CI not identified" in labels


def test_fig4_three_planes_with_fits(datasets):
    points, metadata, fits = datasets
    fig, data = fig_curves.fig4(points, metadata, fits, grain_diameter_mm=0.75)
    assert len(_axes(fig)) == 2
    assert set(data["grain_diameter_mm"]) == {0.75}
    assert set(data.loc[data["panel"] == "a", "curve"]) == {"start"}
    assert set(data.loc[data["panel"] == "b", "curve"]) == {"stop"}
    spacings = data.loc[data["kind"] == "fit", "nail_spacing_mm"]
    assert spacings.isna().any()
    assert np.allclose(sorted(spacings.dropna().unique()), sorted(SPACINGS_MM))
    assert (data["kind"] == "point").sum() == 3 * 2 * 12
    # The Delta = 7 mm stop fit uses its own theta1 and the bottom theta2 and lambda.
    t1 = _theta1_fakir(22.7, 0.75, SPACINGS_MM[1])
    fit = data[
        (data["kind"] == "fit")
        & (data["curve"] == "stop")
        & np.isclose(data["nail_spacing_mm"], SPACINGS_MM[1])
    ]
    assert np.allclose(fit["x"], law.theta_from_h(fit["y"] * 0.75, t1, 46.3, 0.79))
    markers = {ln.get_marker() for ln in fig.axes[0].get_lines()} - {"None", "", "_"}
    assert markers == {"o", "s", "D"}


def test_fig4_unidentified_fit_is_grey_and_missing_fit_is_skipped(datasets):
    points, metadata, fits = datasets
    fits = fits.copy()
    fits.loc[fits["dataset"].eq("g0.75_s7.07") & fits["curve"].eq("start"), "identified"] = False
    fits = fits[~(fits["dataset"].eq("g0.75_s14.1") & fits["curve"].eq("stop"))]
    fig, data = fig_curves.fig4(points, metadata, fits)
    grey = data[(data["kind"] == "fit") & (data["identified"] == False)]  # noqa: E712
    assert set(grey["dataset"]) == {"g0.75_s7.07"} and set(grey["curve"]) == {"start"}
    assert (
        data[(data["kind"] == "fit") & (data["dataset"] == "g0.75_s14.1")]["curve"]
        .eq("start")
        .all()
    )
    assert len(figure_bytes(fig, "pdf")) > 1000


def test_fig5_per_spacing_lines():
    points, summary = make_collapse()
    fig, data = fig_collapse.fig5(points, summary)
    assert len(_axes(fig)) == 1
    pts = data[data["kind"] == "point"]
    assert len(pts) == len(points)
    assert np.allclose(np.sort(pts["y"]), np.sort(points["delta_tan_theta1"]))
    for entry in summary["per_spacing"]:
        line = data[
            (data["kind"] == "fit") & np.isclose(data["nail_spacing_mm"], entry["nail_spacing_mm"])
        ]
        assert len(line) == 2
        assert np.allclose(line["y"], entry["slope_per_mm"] * line["x"])
    labels = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert any("0.055" in lab for lab in labels)  # 5.5 * 2 / 14.14^2 per mm


def test_fig6_collapse_line_and_band():
    points, summary = make_collapse()
    points.loc[0, "delta_tan_theta1_sd"] = np.nan
    fig, data = fig_collapse.fig6(points, summary)
    assert len(_axes(fig)) == 1
    pts = data[data["kind"] == "point"]
    assert np.allclose(np.sort(pts["x"]), np.sort(points["x_D_dg_over_spacing2"]))
    assert pts["identified"].tolist().count(False) == 1
    fit = data[data["kind"] == "fit"]
    assert np.allclose(fit["y"], 5.5 * fit["x"])
    assert np.allclose(fit["y_lo"], 5.1 * fit["x"]) and np.allclose(fit["y_hi"], 5.9 * fit["x"])
    assert len(fig.axes[0].collections) >= 1  # the CI band


def test_fig6_without_ci_draws_no_band():
    points, summary = make_collapse()
    fig, data = fig_collapse.fig6(points, {**summary, "slope_ci95": [None, None]})
    fit = data[data["kind"] == "fit"]
    assert fit["y_lo"].isna().all()
    assert not [c for c in fig.axes[0].collections if c.get_label().startswith("95%")]
    labels = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert not any(lab.startswith("95% CI") for lab in labels)


def test_fig_hc_prediction_line():
    table = make_critical()
    fig, data = fig_critical.fig_hc(table)
    assert len(_axes(fig)) == 1
    assert fig.axes[0].get_xscale() == "log"
    pts = data[data["kind"] == "point"]
    assert len(pts) == len(table)
    fit = data[data["kind"] == "fit"]
    k = float(np.median(table["h_c_over_d"] / table["delta2_over_D_dg"]))
    assert np.allclose(fit["y"], k * fit["x"])
    _, data = fig_critical.fig_hc(table, prediction_slope=0.2, h_over_d_max=None)
    fit = data[data["kind"] == "fit"]
    assert np.allclose(fit["y"], 0.2 * fit["x"])
    assert not (data["kind"] == "reference").any()


def test_fig_hc_reads_the_critical_height_table_layout():
    """collapse.critical_height names the abscissa spacing2_over_D_dg and gives normal CIs."""
    table = make_critical().rename(columns={"delta2_over_D_dg": "spacing2_over_D_dg"})
    table["h_c_over_d_lo"] = table["h_c_over_d"] * 0.6
    table["h_c_over_d_hi"] = table["h_c_over_d"] * 1.4
    table.loc[0, "h_c_over_d_lo"] = -1.0  # a normal CI can reach below zero
    fig, data = fig_critical.fig_hc(table, {"slope": 5.5, "alpha": 5.0})
    pts = data[data["kind"] == "point"]
    assert set(pts["x_quantity"]) == {"spacing2_over_D_dg"}
    assert np.allclose(np.sort(pts["y_hi"]), np.sort(table["h_c_over_d_hi"]))
    assert pts["y_lo"].min() == -1.0  # recorded as given, drawn down to the axis bottom
    bottom, top = fig.axes[0].get_ylim()
    assert bottom == pytest.approx(table["h_c_over_d"].min() / 3)
    labels = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert any(r"\alpha=5" in lab for lab in labels)
    with pytest.raises(InputError, match="delta2_over_D_dg"):
        fig_critical.fig_hc(table.drop(columns=["spacing2_over_D_dg"]))


def test_fig_hc_marks_no_crossover_without_a_number_and_unbounded_bars():
    table = make_critical().rename(columns={"delta2_over_D_dg": "spacing2_over_D_dg"})
    table["crossover"] = True
    table["h_c_over_d_lo"] = table["h_c_over_d"] * 0.6
    table["h_c_over_d_hi"] = table["h_c_over_d"] * 1.4
    table["h_c_scaling_over_d"] = 0.1 * table["spacing2_over_D_dg"]
    table.loc[0, ["h_c_over_d", "h_c_over_d_lo", "h_c_over_d_hi"]] = np.nan
    table.loc[0, "crossover"] = False
    table.loc[1, "h_c_over_d_hi"] = np.inf  # the forest term may be 0: no upper bound
    fig, data = fig_critical.fig_hc(table)
    marked = data[data["kind"] == "no_crossover"]
    assert len(marked) == 1 and marked["y"].isna().all()
    assert marked["x"].iloc[0] == pytest.approx(table.loc[0, "spacing2_over_D_dg"])
    pts = data[data["kind"] == "point"]
    assert len(pts) == len(table) - 1 and np.isinf(pts["y_hi"]).sum() == 1
    labels = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert fig_critical.NO_CROSSOVER_LABEL in labels and fig_critical.UNBOUNDED_LABEL in labels
    # eq. (6) is drawn from its own column, the paper's scaling
    fit = data[data["kind"] == "fit"]
    assert np.allclose(fit["y"], 0.1 * fit["x"])
    bottom, top = fig.axes[0].get_ylim()
    assert np.isfinite(top) and bottom > 0


def test_fig_speed_accuracy():
    """Time against relative interval width (a) and |coverage - 95 %| with binomial bars (b);
    labels in words and symbols, no column name, no band."""
    table = make_benchmark()
    fig, data = study_figure.fig_speed_accuracy(table)
    assert len(_axes(fig)) == 2
    pts = data[data["kind"] == "point"]
    assert len(pts) == 2 * len(table)
    row = pts[
        (pts["method"] == "bootstrap")
        & (pts["setting"] == "n_boot=1000")
        & (pts["parameter"] == "lambda_mm")
    ]
    width, coverage = row[row["panel"] == "a"].iloc[0], row[row["panel"] == "b"].iloc[0]
    assert width["y"] == pytest.approx(5.0) and width["x"] == pytest.approx(1.0)
    error = 100 * (0.95 - 0.01 - 0.01 - 0.95)  # -2 points
    assert coverage["x"] == pytest.approx(abs(error))
    # The interval [c - 3, c + 2] points holds 95 %: the bar of |c - 95 %| starts at 0.
    assert (coverage["x_lo"], coverage["x_hi"]) == pytest.approx((0.0, 5.0))
    assert not (data["kind"] == "reference").any()  # no Monte-Carlo band any more
    fig.canvas.draw()
    texts = [t.get_text() for t in fig.findobj(mpl.text.Text) if t.get_text()]
    shown = " ".join(texts)
    for column in ("theta1_deg", "lambda_mm", "collapse_slope", "n_boot=", "coverage95"):
        assert column not in shown, column
    for words in (
        r"$\lambda$",
        "profile likelihood",
        "1000 resamples",
        "6 replicates",
        "time per dataset (s)",
        "RMSE",
    ):
        assert words in shown, words


def test_empty_inputs_give_an_empty_panel_not_a_crash():
    points, summary = make_collapse()
    fig, data = fig_collapse.fig5(points.iloc[0:0], {"per_spacing": []})
    assert data.empty and len(_axes(fig)) == 1
    fig, data = fig_collapse.fig6(points.iloc[0:0], {"slope": None})
    assert data.empty
    fig, data = study_figure.fig_speed_accuracy(make_benchmark().iloc[0:0])
    assert data.empty
    assert figure_bytes(fig, "png")


def test_figures_are_one_column_wide_with_readable_fonts(datasets):
    points, metadata, fits = datasets
    fig, _ = fig_curves.fig4(points, metadata, fits)
    assert fig.get_figwidth() == pytest.approx(8.6 / 2.54)
    fig.canvas.draw()
    sizes = [t.get_fontsize() for t in fig.findobj(mpl.text.Text) if t.get_text()]
    assert sizes and min(sizes) >= 7.0


def test_saving_twice_gives_identical_bytes_and_no_dates(tmp_path, datasets):
    points, metadata, fits = datasets
    fig, data = fig_curves.fig2(points, metadata, fits)
    paths = []
    for i in range(2):
        pdf, png, csv = (tmp_path / f"f{i}.{ext}" for ext in ("pdf", "png", "csv"))
        files.save_figure(fig, pdf, png, rc=style.STYLE)
        files.write_table(csv, data, contracts.FIGURE_DATA)
        paths.append((pdf, png, csv))
    for a, b in zip(*paths, strict=True):
        assert a.read_bytes() == b.read_bytes()
    # A second figure built from the same inputs gives the same bytes too.
    fig2, _ = fig_curves.fig2(points, metadata, fits)
    assert figure_bytes(fig2, "pdf") == paths[0][0].read_bytes()
    pdf = paths[0][0].read_bytes()
    assert pdf.startswith(b"%PDF")
    for key in (b"CreationDate", b"Producer", b"Creator", b"ModDate"):
        assert key not in pdf
    png = paths[0][1].read_bytes()
    assert b"Software" not in png and b"matplotlib" not in png.lower()
    umask = os.umask(0)
    os.umask(umask)
    assert paths[0][0].stat().st_mode & 0o777 == 0o666 & ~umask  # not left private by mkstemp
    csv = paths[0][2].read_text()
    assert "\r" not in csv and csv.splitlines()[0] == ",".join(contracts.FIGURE_DATA.columns)


def test_png_resolution_is_fixed(tmp_path):
    fig, _ = fig_setup.fig1(GEOMETRY)
    png = figure_bytes(fig, "png")
    width = int.from_bytes(png[16:20], "big")
    assert width == int(8.6 / 2.54 * files.DPI)


def test_figures_leave_global_style_alone(datasets):
    points, metadata, fits = datasets
    before = dict(mpl.rcParams)
    fig, _ = fig_curves.fig2(points, metadata, fits)
    figure_bytes(fig, "png")
    assert dict(mpl.rcParams) == before
    # Ticks are pinned at build time: a figure drawn under another global style looks the same.
    with mpl.rc_context({"xtick.labelsize": 20, "xtick.direction": "out", "font.size": 20}):
        fig_other, _ = fig_curves.fig2(points, metadata, fits)
    assert figure_bytes(fig_other, "png") == figure_bytes(fig, "png")


def test_bytes_do_not_depend_on_the_process(tmp_path):
    """Hash randomisation differs between processes; the PDF must not."""
    script = textwrap.dedent(
        f"""
        import sys
        sys.path.insert(0, {os.path.dirname(__file__)!r})
        from test_figures import make_collapse
        from fakirplane.io import files
        from fakirplane.report import fig_collapse, style
        points, summary = make_collapse()
        fig, _ = fig_collapse.fig6(points, summary)
        sys.stdout.buffer.write(files.figure_bytes(fig, "pdf", rc=style.STYLE))
        """
    )
    outputs = []
    for seed in ("1", "2"):
        env = {**os.environ, "PYTHONHASHSEED": seed, "MPLBACKEND": "Agg"}
        done = subprocess.run(
            [sys.executable, "-c", script], capture_output=True, env=env, check=True, timeout=120
        )
        outputs.append(done.stdout)
    assert outputs[0] == outputs[1] and outputs[0].startswith(b"%PDF")


def test_fig_residuals_plots_every_residual_per_law():
    from fakirplane.report.fig_residuals import fig_residuals

    rng = np.random.default_rng(3)
    rows = []
    for law_name in ("hyperbolic", "exponential"):
        for dataset in ("dg0.5_bottom", "dg1_bottom"):
            for curve in ("start", "stop"):
                h = rng.uniform(0.3, 10.0, 5)
                rows.append(
                    pd.DataFrame(
                        {
                            "dataset": dataset,
                            "curve": curve,
                            "law": law_name,
                            "h_mm": h,
                            "residual_deg": rng.normal(0, 0.4, 5),
                        }
                    )
                )
    residuals = pd.concat(rows, ignore_index=True)
    fig, data = fig_residuals(residuals)
    assert len(fig.axes) == 2
    assert len(data) == len(residuals)
    for law_name, part in data.groupby("panel"):
        expected = residuals[residuals["law"] == law_name]["residual_deg"].sort_values().to_numpy()
        np.testing.assert_allclose(np.sort(part["y"].to_numpy()), expected)


def test_every_registered_figure_is_declared_lightly():
    """Every name resolves to its declaration (a caption, a draw function, a known CSV
    contract); reading all of them, as the workflow does while it builds its job graph, imports
    neither matplotlib nor the fits (scipy)."""
    script = """if True:
        import sys
        from fakirplane import contracts
        from fakirplane.report.figures import MODULES, figure
        for name in MODULES:
            spec = figure(name)
            assert spec.caption and callable(spec.draw), name
            assert hasattr(contracts, spec.data), name
        heavy = ("scipy", "matplotlib", "fakirplane.science.curves.fits", "fakirplane.analysis")
        print(sorted(m for m in sys.modules if m.split(".")[0] in heavy or m in heavy))
    """
    done = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, check=True, timeout=120
    )
    assert done.stdout.strip() == "[]"


def test_grain_sizes_are_matched_by_the_domain_rule(datasets):
    """The configured grain sizes match a dataset's to the domain's 1e-6, not within 2%."""
    points, metadata, fits = datasets
    _, data = fig_curves.fig2(points, metadata, fits, grain_diameters_mm=[0.75 * (1 + 1e-9)])
    assert set(data["grain_diameter_mm"]) == {0.75}
    with pytest.raises(InputError, match=r"grain_diameter_mm = 0\.76"):
        fig_curves.fig2(points, metadata, fits, grain_diameters_mm=[0.76])


THROWAWAY_FIGURE = '''\
"""A figure added by a test: theta1 of each plane of one grain size against its curve."""

from . import Figure, series_files


def draw(files, settings):
    import pandas as pd
    from matplotlib.figure import Figure as MplFigure

    from ...contracts import FIGURE_DATA
    from ._read import fits_and_metadata

    fits = fits_and_metadata(files)[0]
    fig = MplFigure(figsize=(3, 2))
    ax = fig.add_subplot()
    ax.plot(range(len(fits)), fits["theta1_deg"], "o")
    data = pd.DataFrame(columns=list(FIGURE_DATA.columns), index=range(len(fits)))
    data["panel"], data["dataset"] = settings["panel"], fits["dataset"].to_numpy()
    data["x"], data["y"] = range(len(fits)), fits["theta1_deg"].to_numpy()
    return fig, data


FIGURE = Figure(
    caption="A throwaway figure: theta1 of every curve of the configured Fig. 4 grain size.",
    draw=draw,
    inputs=lambda c: {
        "fits": series_files(
            c.series_with_grains([c.fig4_grain_mm()]), "fits.json"
        )
    },
    settings=lambda c: {"panel": c.options("throwaway")["panel"]},
    options={"panel": {"type": "string", "minLength": 1, "default": "theta1"}},
)
'''


def test_figure_options_take_the_declared_defaults_and_name_every_bad_key():
    given = {"fig2": {"grain_diameters_mm": [0.5]}, "fig1": {"tilt_deg": 30}}
    options = figures.figure_options(given)
    assert given == {"fig2": {"grain_diameters_mm": [0.5]}, "fig1": {"tilt_deg": 30}}  # a copy
    assert options["fig2"] == {"grain_diameters_mm": [0.5]}
    assert options["fig4"] == {"grain_diameter_mm": None}  # derived from the datasets
    assert options["fig1"]["tilt_deg"] == 30 and options["fig1"]["nail_height_mm"] == 35
    assert set(options) == set(figures.MODULES)
    with pytest.raises(InputError) as caught:
        figures.figure_options(
            {
                "fig9": {},
                "fig2": {"grain_diameters_mm": []},
                "fig4": {"grain_diameter_mm": "big", "grain_mm": 1},
                "fig1": {"tilt_deg": 95},
            }
        )
    text = caught.value.render()
    assert len(caught.value.problems) == 5, text  # every problem at once
    for piece in (
        "figures.fig9: no figure of that name",
        "figures.fig2.grain_diameters_mm",
        "figures.fig4.grain_diameter_mm: 'big'",
        "'grain_mm' was unexpected",
        "the options of fig4 are grain_diameter_mm",
        "figures.fig1.tilt_deg: 95",
    ):
        assert piece in text, text


@pytest.mark.e2e
def test_a_new_figure_is_one_module_and_one_registry_line(tmp_path):
    """In a copy: a new module under report/figures/ and one line in the registry; its target
    builds only what it needs (one series' fits, then the figure), and the provenance covers
    it. Nothing in workflow/ is edited."""
    from conftest import copy_repo, run_snakemake
    from test_workflow import planned_jobs

    work = copy_repo(tmp_path / "w")
    package = work / "src/fakirplane/report/figures"
    (package / "throwaway.py").write_text(THROWAWAY_FIGURE, encoding="utf-8")
    registry = (package / "__init__.py").read_text(encoding="utf-8")
    line = '    "model_residuals": "fakirplane.report.figures.model_residuals",\n'
    assert line in registry
    registry = registry.replace(
        line, line + '    "throwaway": "fakirplane.report.figures.throwaway",\n'
    )
    (package / "__init__.py").write_text(registry, encoding="utf-8")

    plan = run_snakemake(work, "results/figures/throwaway.pdf", "--dry-run", "--quiet", "rules")
    assert plan.returncode == 0, plan.stderr[-3000:]
    assert planned_jobs(plan.stdout) == {"fits": 1, "figure": 1}, plan.stdout
    built = run_snakemake(work, "results/figures/throwaway.pdf")
    assert built.returncode == 0, built.stderr[-3000:]
    for ext in ("pdf", "png", "csv"):
        assert (work / f"results/figures/throwaway.{ext}").stat().st_size > 0
    data = pd.read_csv(work / "results/figures/throwaway.csv")
    assert len(data) == 6 and set(data["panel"]) == {"theta1"}  # 3 planes x 2 curves
    # Its option is read from the config (the default above), checked like any other.
    named = run_snakemake(
        work,
        "results/figures/throwaway.pdf",
        "--config",
        "figures={'throwaway': {'panel': 'a'}}",
        "--dry-run",
    )
    assert named.returncode == 0, named.stderr[-3000:]
    assert planned_jobs(named.stdout) == {"figure": 1}, named.stdout  # its params changed
    wrong = run_snakemake(work, "--config", "figures={'throwaway': {'panl': 'a'}}", "--dry-run")
    assert wrong.returncode != 0
    assert "figures.throwaway" in wrong.stderr and "panel" in wrong.stderr
    assert "Traceback" not in wrong.stderr
    # The default build and the provenance pick it up from the registry alone.
    everything = run_snakemake(work, "results/provenance.json", "--dry-run")
    assert everything.returncode == 0, everything.stderr[-3000:]
    # the registry's other figures still to draw, and the new one among the provenance's inputs
    assert planned_jobs(everything.stdout)["figure"] == len(figures.MODULES)
    provenance = everything.stdout.split("rule provenance:")[1].split("jobid:")[0]
    assert "results/figures/throwaway.csv" in provenance


@pytest.mark.parametrize("draw", ["fig5", "fig6"])
def test_collapse_figures_say_when_the_planes_scatter_is_unknown(draw):
    points, summary = make_collapse()

    def notes(summary):
        fig, _ = getattr(fig_collapse, draw)(points, summary)
        return [t.get_text() for t in fig.axes[0].texts]

    assert not any("scatter" in t for t in notes(summary))
    few = notes({**summary, "n_planes": 2, "scatter_estimated": False})
    assert any("2 planes: scatter about the line unknown" in t and "tau = 0" in t for t in few)


def test_a_grain_size_the_config_names_must_be_one_of_the_datas():
    from fakirplane.domain import Entry, build_catalog
    from fakirplane.report.figures import Context

    catalog = build_catalog(
        [
            Entry("b", Path("raw/b"), {"grain_diameter_mm": 0.6, "nail_spacing_mm": None}),
            Entry(
                "f",
                Path("raw/f"),
                {"grain_diameter_mm": 0.6, "nail_diameter_mm": 2.0, "nail_spacing_mm": 10.0},
            ),
        ]
    )
    config = {"forest": {"reference_grain_diameter_mm": None}, "figures": {}}
    derived = Context(config, catalog)
    derived.check_options()
    assert derived.fig2_grains_mm() == [0.6] and derived.fig4_grain_mm() == 0.6
    assert derived.forest_reference_grain_mm() == 0.6
    named = {
        "forest": {"reference_grain_diameter_mm": 0.75},
        "figures": {"fig4": {"grain_diameter_mm": 0.75}, "fig2": {"grain_diameters_mm": [0.6]}},
    }
    with pytest.raises(InputError) as error:
        Context(named, catalog).check_options()
    text = error.value.render()
    for key in (
        "forest.reference_grain_diameter_mm = 0.75",
        "figures.fig4.grain_diameter_mm = 0.75",
    ):
        assert key in text, text
    assert "fig2" not in text and "name one of 0.6 (mm)" in text


def entries_of(design: dict[float, list[float | None]]):
    """Catalog entries of {grain size: [spacings, None for no nails]} (nails of D = 2 mm)."""
    from fakirplane.domain import Entry

    out = []
    for grain, spacings in design.items():
        for spacing in spacings:
            meta = {"grain_diameter_mm": grain, "nail_spacing_mm": spacing}
            if spacing is not None:
                meta["nail_diameter_mm"] = 2.0
            name = f"dg{grain:g}_{'bottom' if spacing is None else f'S{spacing:g}'}"
            out.append(Entry(name, Path(f"raw/{name}"), meta))
    return out


def test_captions_state_what_each_figure_draws_of_the_data():
    from fakirplane.domain import build_catalog
    from fakirplane.report.figures import Context, caption_of

    config = {"forest": {"reference_grain_diameter_mm": None}, "figures": {}}
    newcomer = Context(config, build_catalog(entries_of({0.6: [None, 10.0]})))
    assert "without nails for d_g = 0.6 mm. Open" in caption_of("fig2", newcomer)
    fig4 = caption_of("fig4", newcomer)
    assert (
        "for d_g = 0.6 mm on the plane without nails and on its fakir plane (Delta = 10.00 mm)."
        in fig4
    )
    assert "0.75" not in fig4
    fig5 = caption_of("fig5", newcomer)
    assert "for the spacing (Delta = 10.00 mm);" in fig5
    # one plane: the captions quoting the collapse say that its scatter is unknown
    for name in ("fig5", "fig6", "fig8"):
        assert "unknown (1 plane, fewer than 3)" in caption_of(name, newcomer), name
        assert "tau = 0" in caption_of(name, newcomer), name
    assert caption_of("fig8", newcomer).startswith("Fig. 8: Forest scenario (none configured):")
    paper = {g: [None, 14.1421, 7.0711] for g in (0.13, 0.2, 0.33, 0.5, 0.75, 1.0, 1.2)}
    bundled = Context(config, build_catalog(entries_of(paper)))
    assert "for d_g = 0.33, 0.75 and 1.2 mm. Open" in caption_of("fig2", bundled)
    assert "on the two fakir planes (Delta = 14.14 and 7.07 mm)." in caption_of("fig4", bundled)
    assert "for the two spacings (Delta = 14.14 and 7.07 mm);" in caption_of("fig5", bundled)
    for name in ("fig5", "fig6", "fig8"):
        assert "unknown" not in caption_of(name, bundled), name
    # a caption that draws nothing of the data stays as declared
    assert caption_of("fig3", newcomer) == caption_of("fig3", bundled)
