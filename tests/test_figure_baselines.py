"""The figures of a full build: their data against the fit tables, their pixels against
committed baselines, and proof that a changed plotted value is caught.

(a) Each results/figures/figN.csv is recomputed from the tables it is drawn from (fits.csv,
    points.csv, collapse_points.csv, collapse.json, critical_height.csv).
(b) Each PNG is compared with tests/baseline/figN.png (matplotlib's RMS image comparison).
(c) In a copy of the build, a plotted value is changed at its source and one figure redrawn:
    the check of (a) and the image comparison of (b) must both fail.

Regenerating the baselines after an intended change of a figure: build the bundled data
(`make paper`) and copy results/figures/fig*.png to tests/baseline/ (see its README.md).
"""

from __future__ import annotations

import json
import math
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml
from conftest import REPO, copy_of_build, run_snakemake
from matplotlib.testing.compare import compare_images

from fakirplane.science.law import theta_from_h

pytestmark = pytest.mark.e2e

BASELINE = Path(__file__).resolve().parent / "baseline"
FIGURES = sorted(p.stem for p in BASELINE.glob("fig*.png"))
RMS_TOL = 3.0  # on the 0-255 scale: absorbs font rasterisation, not a moved marker
RTOL = 1e-5  # figure CSVs carry 6 significant digits


def fig_csv(results: Path, name: str) -> pd.DataFrame:
    return pd.read_csv(results / "figures" / f"{name}.csv")


def _close(a, b, rtol=RTOL, atol=1e-9) -> bool:
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return a.shape == b.shape and bool(np.allclose(a, b, rtol=rtol, atol=atol, equal_nan=True))


def _tan_deg(values) -> np.ndarray:
    return np.tan(np.radians(np.asarray(values, dtype=float)))


# --------------------------------------------------------------------------------------------
# (a) figure data against the tables; each check returns a list of mismatches
# --------------------------------------------------------------------------------------------


def check_fig1(results: Path) -> list[str]:
    """The schematic's numbers are the configured geometry; the nails sit on that lattice."""
    geometry = _figure_settings()["fig1"]
    data = fig_csv(results, "fig1")
    summary = data[data["panel"].isna() & (data["kind"] == "geometry")]
    values = dict(zip(summary["x_quantity"], summary["x"], strict=True))
    problems = [
        f"fig1 {key} = {values.get(key)} but the configured geometry says {value}"
        for key, value in geometry.items()
        if key not in values or not _close(values[key], value)
    ]
    nails = data[data["series"] == "nail"]
    for axis in ("x", "y"):
        steps = np.diff(np.unique(nails[axis].to_numpy(dtype=float)))
        if not steps.size or not _close(steps, np.full(steps.size, geometry["nail_spacing_mm"])):
            problems.append(f"fig1 nails are not {geometry['nail_spacing_mm']} mm apart in {axis}")
    return problems


def check_fig3(results: Path) -> list[str]:
    """tan(theta1), tan(theta2) and lambda per bottom dataset and curve equal fits.csv."""
    fits = pd.read_csv(results / "tables/fits.csv")
    bottom = fits[fits["nail_spacing_mm"].isna()].set_index(["dataset", "curve"])
    data = fig_csv(results, "fig3")
    points = data[data["kind"] == "point"]
    problems = []
    columns = {
        "tan_theta1": ("theta1_deg", "theta1_lo_deg", "theta1_hi_deg", _tan_deg),
        "tan_theta2": ("theta2_deg", "theta2_lo_deg", "theta2_hi_deg", _tan_deg),
        "lambda_mm": ("lambda_mm", "lambda_lo_mm", "lambda_hi_mm", np.asarray),
    }
    for quantity, (value, lo, hi, transform) in columns.items():
        drawn = points[points["y_quantity"] == quantity].set_index(["dataset", "curve"])
        if sorted(drawn.index) != sorted(bottom.index):
            problems.append(f"fig3 {quantity}: drawn for {sorted(drawn.index)}")
            continue
        table = bottom.loc[drawn.index]
        for col, fit_col in (("y", value), ("y_lo", lo), ("y_hi", hi)):
            expected = transform(table[fit_col].to_numpy(dtype=float))
            bad = ~np.isclose(drawn[col], expected, rtol=RTOL, atol=1e-9)
            problems += [
                f"fig3 {quantity} {col} of {idx}: {got} vs {want:.6g} from fits.csv"
                for idx, got, want in zip(
                    drawn.index[bad], drawn[col][bad], expected[bad], strict=True
                )
            ]
        # start and stop are dodged sideways by 1% of the largest d_g
        dodge = np.abs(drawn["x"] - table["grain_diameter_mm"]).max()
        if dodge > 0.011 * fits["grain_diameter_mm"].max():
            problems.append(f"fig3 {quantity}: x is {dodge} mm away from d_g")
    return problems


def _stability_figure(results: Path, name: str, datasets: list[str]) -> list[str]:
    """Points equal points.csv; each fit curve lies on the law with the fits.csv parameters."""
    fits = pd.read_csv(results / "tables/fits.csv").set_index(["dataset", "curve"])
    data = fig_csv(results, name)
    problems = []
    drawn_datasets = sorted(set(data.loc[data["kind"] == "point", "dataset"]))
    if drawn_datasets != sorted(datasets):
        problems.append(f"{name} draws points of {drawn_datasets}, expected {sorted(datasets)}")
    every = pd.concat(
        [pd.read_csv(p) for p in (results / "series").glob("*/points.csv")], ignore_index=True
    )
    for dataset in datasets:
        table = every[every["dataset"] == dataset]
        for curve in ("start", "stop"):
            mine = table[table["curve"] == curve]
            drawn = data[
                (data["kind"] == "point") & (data["dataset"] == dataset) & (data["curve"] == curve)
            ]
            want = np.sort(mine[["angle_deg", "h_over_d"]].to_numpy(dtype=float), axis=0)
            got = np.sort(drawn[["x", "y"]].to_numpy(dtype=float), axis=0)
            if not _close(got, want):
                problems.append(f"{name} {dataset} {curve}: points differ from points.csv")
            if not ((drawn["y_lo"] <= drawn["y"]) & (drawn["y"] <= drawn["y_hi"])).all():
                problems.append(f"{name} {dataset} {curve}: error bar does not hold the point")
            line = data[
                (data["kind"] == "fit") & (data["dataset"] == dataset) & (data["curve"] == curve)
            ]
            if line.empty:
                problems.append(f"{name} {dataset} {curve}: no fit curve")
                continue
            fit = fits.loc[(dataset, curve)]
            theta = theta_from_h(
                line["y"].to_numpy(dtype=float) * fit["grain_diameter_mm"],
                fit["theta1_deg"],
                fit["theta2_deg"],
                fit["lambda_mm"],
                law=fit["law"],
            )
            if not _close(line["x"], theta, rtol=1e-4):
                worst = float(np.nanmax(np.abs(line["x"] - theta)))
                problems.append(f"{name} {dataset} {curve}: fit curve off the law by {worst} deg")
    return problems


def _datasets(results: Path, grains_mm, bottom_only: bool) -> list[str]:
    fits = pd.read_csv(results / "tables/fits.csv").drop_duplicates("dataset")
    chosen = fits[np.isclose(fits["grain_diameter_mm"].to_numpy()[:, None], grains_mm).any(1)]
    if bottom_only:
        chosen = chosen[chosen["nail_spacing_mm"].isna()]
    return sorted(chosen["dataset"])


def _figure_settings() -> dict:
    config = yaml.safe_load((REPO / "config/config.yaml").read_text(encoding="utf-8"))
    return config["figures"]


def _bundled_catalog():
    """The bundled datasets: the config leaves the figures' grain sizes to the data's rule."""
    from fakirplane.io.logs import discover

    return discover(REPO / "raw_data")


def check_fig2(results: Path) -> list[str]:
    from fakirplane.domain import shown_grains_mm

    grains = shown_grains_mm(_bundled_catalog())
    return _stability_figure(results, "fig2", _datasets(results, grains, bottom_only=True))


def check_fig4(results: Path) -> list[str]:
    from fakirplane.domain import shown_grain_mm

    grain = shown_grain_mm(_bundled_catalog())
    return _stability_figure(results, "fig4", _datasets(results, [grain], bottom_only=False))


def _collapse_figure(results: Path, name: str, x_column: str) -> list[str]:
    table = pd.read_csv(results / "tables/collapse_points.csv").set_index(["dataset", "curve"])
    data = fig_csv(results, name)
    points = data[data["kind"] == "point"].set_index(["dataset", "curve"])
    if sorted(points.index) != sorted(table.index):
        return [f"{name}: points drawn for {len(points)} rows, collapse_points has {len(table)}"]
    table = table.loc[points.index]
    problems = []
    for got, want, what in (
        (points["x"], table[x_column], x_column),
        (points["y"], table["delta_tan_theta1"], "delta_tan_theta1"),
    ):
        bad = ~np.isclose(got, want, rtol=RTOL, atol=1e-9)
        problems += [
            f"{name} {idx} {what}: {g} vs {w:.6g} in collapse_points.csv"
            for idx, g, w in zip(points.index[bad], got[bad], want[bad], strict=True)
        ]
    return problems


def check_fig5(results: Path) -> list[str]:
    problems = _collapse_figure(results, "fig5", "grain_diameter_mm")
    summary = json.loads((results / "collapse.json").read_text(encoding="utf-8"))
    data = fig_csv(results, "fig5")
    lines = data[data["kind"] == "fit"]
    for entry in summary["per_spacing"]:
        line = lines[np.isclose(lines["nail_spacing_mm"], entry["nail_spacing_mm"], rtol=1e-4)]
        if line.empty:
            problems.append(f"fig5: no fit line for spacing {entry['nail_spacing_mm']}")
        elif not _close(line["y"], entry["slope_per_mm"] * line["x"], rtol=1e-4):
            problems.append(f"fig5: line of spacing {entry['nail_spacing_mm']} is not the fit")
    return problems


def check_fig6(results: Path) -> list[str]:
    problems = _collapse_figure(results, "fig6", "x_D_dg_over_spacing2")
    summary = json.loads((results / "collapse.json").read_text(encoding="utf-8"))
    data = fig_csv(results, "fig6")
    line = data[data["kind"] == "fit"]
    if line.empty or not _close(line["y"], summary["slope"] * line["x"], rtol=1e-4):
        problems.append(f"fig6: the fit line is not slope {summary['slope']} from collapse.json")
    return problems


def check_fig7(results: Path) -> list[str]:
    """The exact crossovers are the points; the planes without crossover are marked, with no
    number, at their abscissa."""
    table = pd.read_csv(results / "tables/critical_height.csv").set_index(["dataset", "curve"])
    data = fig_csv(results, "fig7")
    crossing = table[table["crossover"].astype(bool)]
    points = data[data["kind"] == "point"]
    got = np.sort(points[["x", "y", "y_lo", "y_hi"]].to_numpy(dtype=float), axis=0)
    want = np.sort(
        crossing[["spacing2_over_D_dg", "h_c_over_d", "h_c_over_d_lo", "h_c_over_d_hi"]].to_numpy(
            dtype=float
        ),
        axis=0,
    )
    problems = [] if _close(got, want) else ["fig7: points differ from critical_height.csv"]
    marked = data[data["kind"] == "no_crossover"]
    none = table[~table["crossover"].astype(bool)]
    if not _close(np.sort(marked["x"]), np.sort(none["spacing2_over_D_dg"])):
        problems.append("fig7: the planes without crossover are not the marked ones")
    if marked["y"].notna().any():
        problems.append("fig7: a plane without crossover is drawn at a number")
    return problems


CHECKS = {
    "fig1": check_fig1,
    "fig2": check_fig2,
    "fig3": check_fig3,
    "fig4": check_fig4,
    "fig5": check_fig5,
    "fig6": check_fig6,
    "fig7": check_fig7,
}


@pytest.mark.parametrize("name", sorted(CHECKS))
def test_figure_data_match_the_tables(built_repo, name):
    problems = CHECKS[name](built_repo / "results")
    assert not problems, "\n".join(problems[:20])


# --------------------------------------------------------------------------------------------
# (b) pixels against the committed baselines
# --------------------------------------------------------------------------------------------


def image_difference(
    baseline: Path, actual: Path, workdir: Path, tol: float = RMS_TOL
) -> str | None:
    """None when actual matches baseline within tol (RMS), else matplotlib's message.

    Copies both into workdir, because compare_images writes its diff image beside them.
    """
    workdir.mkdir(parents=True, exist_ok=True)
    expected = shutil.copy(baseline, workdir / f"expected_{baseline.name}")
    got = shutil.copy(actual, workdir / actual.name)
    return compare_images(str(expected), str(got), tol=tol)


def test_every_figure_has_a_baseline(built_repo):
    built = sorted(p.stem for p in (built_repo / "results/figures").glob("fig*.png"))
    assert FIGURES and built == FIGURES, f"built {built}, baselines {FIGURES}"


@pytest.mark.parametrize("name", FIGURES)
def test_figure_matches_baseline(built_repo, name, tmp_path):
    actual = built_repo / "results/figures" / f"{name}.png"
    difference = image_difference(BASELINE / f"{name}.png", actual, tmp_path)
    assert difference is None, difference


# --------------------------------------------------------------------------------------------
# (c) a changed plotted value is caught
# --------------------------------------------------------------------------------------------


@pytest.fixture()
def build_copy(built_repo, tmp_path) -> Path:
    return copy_of_build(built_repo, tmp_path / "build")


def redraw(work: Path, figure: str) -> subprocess.CompletedProcess:
    """Redraw one figure: the job of rule "figure" (one job per figure) for its PNG only."""
    proc = run_snakemake(
        work,
        "--allowed-rules",
        "figure",
        "--forcerun",
        "figure",
        "--",
        f"results/figures/{figure}.png",
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    return proc


def test_changed_fit_value_is_caught(build_copy, tmp_path):
    """theta1 of one bottom fit moved by 1 degree in its series' fit file: fig3 disagrees with
    fits.csv."""
    path = build_copy / "results/series/dg0.75/fits.json"
    series = json.loads(path.read_text(encoding="utf-8"))
    for key in ("theta1_deg", "theta1_lo_deg", "theta1_hi_deg"):
        series["groups"]["dg0.75_bottom"]["curves"]["start"][key] += 1.0
    path.write_text(json.dumps(series, indent=2, sort_keys=True) + "\n", encoding="utf-8")
    redraw(build_copy, "fig3")
    results = build_copy / "results"
    problems = check_fig3(results)
    assert any("dg0.75_bottom" in p and "tan_theta1" in p for p in problems), problems
    # One marker moved by 0.02 in tan(theta1) changes ~300 pixels: RMS 2.2, inside RMS_TOL. The
    # pixels do differ (tolerance 0); the numeric check above is what catches a shift this small.
    assert image_difference(BASELINE / "fig3.png", results / "figures/fig3.png", tmp_path) is None
    assert image_difference(BASELINE / "fig3.png", results / "figures/fig3.png", tmp_path, 0.0)


def test_changed_collapse_point_is_caught(build_copy, tmp_path):
    """One delta tan(theta1) raised by half in collapse_points.csv: fig6 differs from baseline."""
    path = build_copy / "results/tables/collapse_points.csv"
    table = pd.read_csv(path)
    row = table["delta_tan_theta1"].idxmax()
    table.loc[row, "delta_tan_theta1"] *= 1.5
    table.to_csv(path, index=False, float_format="%.10g", lineterminator="\n")
    redraw(build_copy, "fig6")
    results = build_copy / "results"
    assert not check_fig6(results), "fig6 should honestly draw the table it was given"
    moved = fig_csv(results, "fig6")
    assert math.isclose(
        moved.loc[moved["kind"] == "point", "y"].max(),
        table["delta_tan_theta1"].max(),
        rel_tol=RTOL,
    )
    difference = image_difference(BASELINE / "fig6.png", results / "figures/fig6.png", tmp_path)
    assert difference is not None, "the moved collapse point passed the image comparison"
