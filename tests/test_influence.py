"""Influence, not silence: each fakir plane's leave-one-out change of the collapse slope, each
point's influence on its curve's theta1 (checked against refits without it), and the rows whose
values sit at a bound of their search, flagged with their reason."""

import dataclasses
import math
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest

from fakirplane import analysis, bench
from fakirplane.io.events import parse_avalanches
from fakirplane.io.logs import Dataset
from fakirplane.io.metadata import parse_metadata
from fakirplane.report import macros
from fakirplane.science import law
from fakirplane.science.collapse.gls import collapse_gls
from fakirplane.science.collapse.influence import (
    PLANE_INFLUENCE_THRESHOLD_SD,
    influential_planes,
    leave_one_plane_out,
)
from fakirplane.science.likelihood.bounds import bound_flags
from fakirplane.science.likelihood.censoring import run_ends
from fakirplane.science.likelihood.influence import (
    POINT_INFLUENCE_THRESHOLD_SD,
    curve_summary,
    noise_levels,
    points_influence,
    term_influence,
)
from fakirplane.science.likelihood.series import fit_series_ml, plane_data
from fakirplane.science.likelihood.solver import bounds, minimise
from fakirplane.science.thickness.weighings import thickness_points

START = dict(theta1_deg=25.4, theta2_deg=46.9, lambda_mm=0.71)
STOP = dict(theta1_deg=22.7, theta2_deg=46.3, lambda_mm=0.79)
PLANES = (
    ("bottom", {}),
    ("S14", {"nail_diameter_mm": 2.0, "nail_spacing_mm": 14.1421, "collapse_slope": 5.5}),
    ("S7", {"nail_diameter_mm": 2.0, "nail_spacing_mm": 7.0711, "collapse_slope": 5.5}),
)


def bench_dataset(params, seed):
    """A bench dataset passed through the raw text format, as the loader reads it."""
    meta, events, _ = bench.simulate_dataset(params, seed)
    md = parse_metadata(bench.format_metadata(meta), "x/dataset.yaml")
    ev = parse_avalanches(bench.format_events(events, meta), "x/avalanches.csv", md)
    return Dataset(id="x", folder=Path("x"), metadata=md, events=ev)


def series(seed=5, **params):
    """One series (a bottom and two fakir planes, 8 runs each) as the likelihood's planes."""
    planes = []
    for i, (label, geometry) in enumerate(PLANES):
        p = dict(grain_diameter_mm=0.75, n_runs=8, start=START, stop=STOP, **geometry)
        ds = bench_dataset({**p, **params}, seed + i)
        planes.append(plane_data(label, ds.metadata, thickness_points(ds), run_ends(ds)))
    return planes


def moved(planes, label, select, column, change):
    """The planes with one point of plane ``label`` changed (the first row ``select`` picks),
    and that point's row."""
    out, row = [], None
    for p in planes:
        if p.plane == label:
            pts = p.points.copy()
            row = pts.index[select(pts)][0]
            pts.loc[row, column] = change(pts.loc[row, column])
            p = dataclasses.replace(p, points=pts)
        out.append(p)
    return out, row


class Without:
    """A design with some rows of its residuals left out (zero, with no derivative): the exact
    likelihood without a point, at fixed noise levels."""

    def __init__(self, design, rows):
        self.design, self.rows = design, rows

    def __getattr__(self, name):
        return getattr(self.design, name)

    def structured(self, v, sigma, run_sd):
        r, cols, vals = self.design.structured(v, sigma, run_sd)
        r, vals = r.copy(), vals.copy()
        r[self.rows], vals[self.rows] = 0.0, 0.0
        return r, cols, vals

    def residuals(self, v, sigma, run_sd, differences=None):
        r = self.design.residuals(v, sigma, run_sd, differences).copy()
        r[self.rows] = 0.0
        return r


def exact_change_sd(fit, term):
    """(theta1 without the term - theta1) / sd(theta1), the likelihood refitted without it at
    the fit's noise levels."""
    d = fit.design
    rows = d.term_rows()[term]
    sigma, run_sd = noise_levels(fit)
    lo, hi = bounds(d)
    res = minimise(Without(d, rows[rows >= 0]), fit.values, sigma, run_sd, lo, hi)
    k = d.columns(np.array([term]))[0][0]
    return (res.x[k] - fit.values[k]) / math.sqrt(fit.covariance[k, k])


def term_of(fit, plane, row):
    """The design's term of a point (row index of its plane's points)."""
    design = fit.design
    p = next(q for q in design.planes if q.plane == plane)
    curve = p.points.loc[row, "curve"]
    chosen = (p.points["curve"] == curve).to_numpy()
    block = np.flatnonzero(
        (design.plane_of_term == plane) & (design.curve == design.curve_index[curve])
    )
    return int(block[list(p.points.index[chosen]).index(row)])


@pytest.fixture(scope="module")
def clean():
    planes = series()
    return planes, fit_series_ml(planes)


# ------------------------------------------------------------------ points


def test_the_one_step_influence_is_the_refit_without_the_point(clean):
    _, fit = clean
    influence = term_influence(fit)
    assert np.isfinite(influence).all()
    rng = np.random.default_rng(3)
    largest = np.argsort(-np.abs(influence))[:4]
    for term in [*largest, *rng.choice(influence.size, 6, replace=False)]:
        exact = exact_change_sd(fit, int(term))
        assert influence[term] == pytest.approx(exact, abs=0.01 + 0.05 * abs(exact))
    # On clean logs no point comes near the threshold.
    assert np.abs(influence).max() < 0.8 * POINT_INFLUENCE_THRESHOLD_SD


def first_start_of_a_run(pts):
    """The first start of run 3 (no earlier avalanche: never censored at a previous angle)."""
    starts = pts[(pts["curve"] == "start") & (pts["run"].astype(str) == "3")]
    return pts.index == starts.index[0]


def test_an_early_trigger_gets_a_large_influence_and_is_named(clean):
    planes, fit_clean = clean
    early, row = moved(planes, "S7", first_start_of_a_run, "angle_deg", lambda a: a - 3.0)
    # The reported likelihood takes the point for an early trigger: its outlier probability is
    # high and the fit does not lean on it.
    robust = fit_series_ml(early)
    s7_plane = next(p for p in robust.design.planes if p.plane == "S7")
    assert robust.outlier_probability(s7_plane)[s7_plane.points.index.get_loc(row)] > 0.9
    assert abs(points_influence(robust)["S7"].loc[row]) < POINT_INFLUENCE_THRESHOLD_SD
    # Without the mixture the same point is one the fit leans on.
    fit = fit_series_ml(early, contamination=False)
    influence = points_influence(fit)
    value = influence["S7"].loc[row]
    # Left out, theta1 of the plane's start curve rises back by more than its sd ...
    assert value > POINT_INFLUENCE_THRESHOLD_SD
    assert value == pytest.approx(exact_change_sd(fit, term_of(fit, "S7", row)), rel=0.05)
    # ... it is the point of its curve that moves it most, and its fits row names it.
    s7 = next(p for p in fit.design.planes if p.plane == "S7").points
    of_curve = influence["S7"][s7["curve"] == "start"]
    assert of_curve.abs().idxmax() == row
    top, names = curve_summary(fit, influence)[("S7", "start")]
    assert top == pytest.approx(value)
    assert names.startswith(f"run 3 avalanche {s7.loc[row, 'avalanche']} (+")
    # The clean series names none.
    assert curve_summary(fit_clean, points_influence(fit_clean))[("S7", "start")][1] == ""


def test_a_layer_drained_early_moves_theta1_and_the_full_refit_without_it_agrees(clean):
    """A stop of a layer that drained (h = 0) at an angle far below theta2: the anomaly that
    inflates the series' stop sigma.  The one-step holds the noise levels at the fit's, so it
    is the exact fixed-noise refit to the step's own accuracy and below the full refit, whose
    sigma falls back once the point is gone (measured: 3.04, 2.69 and 4.00 sd)."""
    planes, _ = clean

    def a_stop(pts):
        return pts.index == pts[(pts["curve"] == "stop") & (pts["h_mm"] > 0)].index[3]

    off, row = moved(planes, "S14", a_stop, "h_mm", lambda h: 0.0)
    # Without the mixture, which would take the point for an outlier (tests/test_contamination.py).
    fit = fit_series_ml(off, contamination=False)
    value = points_influence(fit)["S14"].loc[row]
    assert value == pytest.approx(exact_change_sd(fit, term_of(fit, "S14", row)), rel=0.2)
    theta1 = fit.plane_results()["S14"]["stop"]
    # The full refit without the point: its sigma and packing sd estimated again.
    without = [
        p if p.plane != "S14" else dataclasses.replace(p, points=p.points.drop(index=row))
        for p in off
    ]
    refit = fit_series_ml(without, contamination=False).plane_results()["S14"]["stop"]["theta1_deg"]
    full_change = (refit - theta1["theta1_deg"]) / theta1["theta1_sd_deg"]
    assert full_change > value > 2.0 * POINT_INFLUENCE_THRESHOLD_SD
    assert value > 0.6 * full_change


# ------------------------------------------------------------------ planes


def _collapse_case(offset):
    """Seven fakir planes of two curves each on the line y = 5 x, the one of largest x off it
    by ``offset``: x, y, cov, planes."""
    rng = np.random.default_rng(11)
    x_plane = np.linspace(0.005, 0.05, 7)
    x = np.repeat(x_plane, 2)
    planes = [f"p{i}" for i in range(7) for _ in range(2)]
    sd = 0.002
    y = 5.0 * x + rng.normal(0.0, sd, x.size)
    y[-2:] += offset
    return x, y, np.diag(np.full(x.size, sd**2)), planes


def _fit(x, y, cov, planes):
    return collapse_gls(x, y, cov, planes, structure="correlated", interval="hksj")


def test_a_plane_off_the_line_is_named_and_its_change_is_the_refit_without_it():
    x, y, cov, planes = _collapse_case(0.03)
    entries = leave_one_plane_out(_fit, x, y, cov, planes)
    by_plane = {e["dataset"]: e for e in entries}
    keep = np.array([p != "p6" for p in planes])
    refit = _fit(x[keep], y[keep], cov[np.ix_(keep, keep)], list(np.array(planes)[keep]))
    full = _fit(x, y, cov, planes)
    assert by_plane["p6"]["slope_without"] == pytest.approx(refit["slope"], rel=1e-12)
    # In the sd of the slope without the plane, which the plane cannot inflate.
    assert by_plane["p6"]["slope_change_sd"] == pytest.approx(
        (refit["slope"] - full["slope"]) / refit["slope_sd"], rel=1e-12
    )
    # Left out, the slope falls back towards 5 by many sds: named, alone.
    assert by_plane["p6"]["slope_change_sd"] < -3.0 * PLANE_INFLUENCE_THRESHOLD_SD
    assert [e["dataset"] for e in influential_planes(entries)] == ["p6"]
    summary = {"leave_one_plane_out": entries, "influential_planes": ["p6"]}
    (line,) = analysis.collapse_messages(summary)
    assert line.startswith("collapse: plane p6 moves the collapse slope by -")


def test_planes_on_the_line_name_none():
    x, y, cov, planes = _collapse_case(0.0)
    entries = leave_one_plane_out(_fit, x, y, cov, planes)
    assert len(entries) == 7 and influential_planes(entries) == []
    assert analysis.collapse_messages({"leave_one_plane_out": entries}) == []


# ------------------------------------------------------------------ bounds


def test_a_sigma_driven_to_its_floor_is_flagged_with_its_reason(clean):
    # Every start read exactly on its true curve: no scatter left for sigma to fit.
    planes, _ = clean
    exact = []
    for p in planes:
        pts = p.points.copy()
        start = pts["curve"] == "start"
        theta1 = math.degrees(math.atan(math.tan(math.radians(START["theta1_deg"])) + 5.5 * p.x))
        pts.loc[start, "angle_deg"] = law.theta_from_h(
            pts.loc[start, "h_mm"].to_numpy(float),
            theta1,
            START["theta2_deg"],
            START["lambda_mm"],
            "hyperbolic",
        )
        exact.append(dataclasses.replace(p, points=pts))
    fit = fit_series_ml(exact)
    floor = 0.1 / math.sqrt(12.0)  # the bench's readings to 0.1 deg
    assert fit.sigma_deg[("bottom", "start")][0] == pytest.approx(floor)
    flags = bound_flags(fit)
    for plane in ("bottom", "S14", "S7"):
        at_bound, reason = flags[(plane, "start")]
        assert at_bound and "sigma of the start curve at its floor 0.0289 deg" in reason
        assert flags[(plane, "stop")] == (False, "")


def test_a_clean_series_is_not_at_any_bound(clean):
    _, fit = clean
    assert set(bound_flags(fit).values()) == {(False, "")}


def test_a_packing_sd_at_its_bound_is_flagged_on_the_rows_that_estimate_it():
    # Logs that state no packing sd, whose runs' thicknesses scatter by a factor e^N(0, 1):
    # far beyond any packing, the estimate runs to its upper bound.
    planes = series(state_packing_fraction_sd=False)
    rng = np.random.default_rng(2)
    scattered = []
    for p in planes:
        pts = p.points.copy()
        factor = {run: math.exp(rng.normal()) for run in sorted(set(pts["run"]))}
        pts["h_mm"] = pts["h_mm"] * pts["run"].map(factor)
        scattered.append(dataclasses.replace(p, points=pts))
    fit = fit_series_ml(scattered)
    assert fit.packing["estimated"] and fit.packing["rel_sd"] == pytest.approx(0.5)
    flags = bound_flags(fit)
    assert len(flags) == 6
    for at_bound, reason in flags.values():
        assert at_bound and "packing-fraction relative sd at its bound 0.5" in reason


def test_the_fits_rows_and_messages_carry_the_flags_and_the_named_points():
    fitted = {"theta1_deg": 25.0, "reasons": []}
    result = {
        "likelihood": {
            "influential_points": [
                {
                    "dataset": "S7",
                    "run": 3,
                    "avalanche": 1,
                    "curve": "start",
                    "angle_deg": 24.1,
                    "h_mm": 9.8,
                    "theta1_influence_sd": 2.345,
                }
            ]
        },
        "groups": {
            "S7": {
                "curves": {
                    "start": {**fitted, "at_bound": True, "bound_reason": "sigma of the ..."}
                }
            },
            "S14": {"curves": {"start": {**fitted, "at_bound": False, "bound_reason": ""}}},
        },
    }
    assert analysis.fits_messages(result) == [
        "fits: point S7 run 3 avalanche 1 (start, 24.1 deg, h 9.8 mm) moves theta1 by +2.35 sd "
        "when left out",
        "fits: S7 start at a bound: sigma of the ...",
    ]
    table = pd.DataFrame(
        {"dataset": ["a", "a"], "curve": ["start", "stop"], "theta1_influence_sd": [0.1, -1.5]}
    )
    from fakirplane.science.likelihood.influence import influential_points

    assert influential_points(table, "theta1_influence_sd")["curve"].tolist() == ["stop"]


# ------------------------------------------------------------------ through the fits stage


def test_the_fits_stage_carries_an_early_trigger_into_points_fits_and_its_log():
    """Logs of one series in which the first avalanche of run 3 on the dense fakir plane was
    set off 3 deg early: the points table, the plane's fits row and the job's lines name it."""
    datasets = {}
    for label, geometry in PLANES:
        did = f"dg0.75_{label}"
        params = dict(grain_diameter_mm=0.75, n_runs=8, start=START, stop=STOP, **geometry)
        meta, events, _ = bench.simulate_dataset(params, 21)
        if label == "S7":
            first = events.index[(events["run"] == 3) & (events["event"] == "avalanche")][0]
            events.loc[first, "angle_deg"] -= 3.0
        md = parse_metadata(bench.format_metadata(meta), f"{did}/dataset.yaml")
        ev = parse_avalanches(bench.format_events(events, meta), f"{did}/avalanches.csv", md)
        datasets[did] = Dataset(id=did, folder=Path(did), metadata=md, events=ev)
    groups = {
        d: {"datasets": [d], "reference": None if d.endswith("bottom") else "dg0.75_bottom"}
        for d in datasets
    }
    # The reported likelihood takes the point for an early trigger ...
    robust, _, _ = analysis.fit_series(groups, datasets, 0.01, 0.05, method="covariance")
    early = robust[(robust["dataset"] == "dg0.75_S7") & (robust["curve"] == "start")]
    assert early.loc[early["outlier_probability"].idxmax(), "run"] == 3
    assert early["outlier_probability"].max() > 0.9
    # ... and without the mixture the fit leans on it, which the influence names.
    points, _, result = analysis.fit_series(
        groups, datasets, 0.01, 0.05, method="covariance", contamination=False
    )
    influence = points["theta1_influence_sd"]
    assert influence.notna().all()
    top = points.loc[influence.abs().idxmax()]
    assert (top["dataset"], top["curve"], top["run"]) == ("dg0.75_S7", "start", 3)
    assert top["theta1_influence_sd"] > POINT_INFLUENCE_THRESHOLD_SD
    row = result["groups"]["dg0.75_S7"]["curves"]["start"]
    assert row["influential_points"].startswith(f"run 3 avalanche {top['avalanche']} (+")
    assert row["point_influence_max_sd"] == pytest.approx(top["theta1_influence_sd"])
    assert row["at_bound"] is False and row["bound_reason"] == ""
    other = result["groups"]["dg0.75_S14"]["curves"]["start"]
    assert other["influential_points"] == "" and other["point_influence_max_sd"] < 1.0
    lines = analysis.fits_messages(result)
    assert lines and lines[0].startswith(
        f"fits: point dg0.75_S7 run 3 avalanche {top['avalanche']}"
    )
    table = analysis.fits_table(result["groups"].values())
    assert {"at_bound", "bound_reason", "influential_points"} <= set(table.columns)
    # The collapse of the series carries each plane's leave-one-out change onto its rows.
    inputs = analysis.collapse_inputs([{"series": "dg0.75", **result}])
    points, summary, _ = analysis.collapse(table, 5.0, 1.0, inputs=inputs)
    change = {e["dataset"]: e["slope_change_sd"] for e in summary["leave_one_plane_out"]}
    assert set(change) == {"dg0.75_S14", "dg0.75_S7"}
    for row in points.to_dict("records"):
        assert row["slope_change_sd_left_out"] == pytest.approx(change[row["dataset"]])
    # The study, which scores none of it, leaves it out.
    points, summary, _ = analysis.collapse(table, 5.0, 1.0, inputs=inputs, influence=False)
    assert summary["leave_one_plane_out"] == [] and points["slope_change_sd_left_out"].isna().all()


# ------------------------------------------------------------------ the manuscript


def test_the_manuscript_names_what_passes_a_threshold_and_says_nothing_otherwise():
    entries = [
        {"dataset": "dg0.75_D2_S7.07", "slope_change_sd": -3.14},
        {"dataset": "dg1_D2_S7.07", "slope_change_sd": 0.4},
    ]
    fits = pd.DataFrame(
        {
            "dataset": ["dg0.75_D2_S7.07", "dg1_bottom"],
            "curve": ["start", "stop"],
            "influential_points": ["run 3 avalanche 1 (+2.35 sd)", ""],
        }
    )
    quiet = SimpleNamespace(
        collapse={"leave_one_plane_out": entries, "influential_planes": []},
        fits=fits.assign(influential_points=""),
    )
    assert macros.MACROS["influence_note"].compute(quiet) == ""
    loud = SimpleNamespace(
        collapse={
            "leave_one_plane_out": entries,
            "influential_planes": ["dg0.75_D2_S7.07"],
            "plane_influence_threshold_sd": PLANE_INFLUENCE_THRESHOLD_SD,
        },
        fits=fits,
    )
    note = macros.MACROS["influence_note"].compute(loud)
    assert note == (
        "Left out of the collapse, one plane at a time, these planes move its slope by more than "
        "2.5 times its sd: plane dg0.75_D2_S7.07, by -3.14 sd. Left out of the likelihood, these "
        "points move their curve's theta1 by more than its sd: dg0.75_D2_S7.07 (start): run 3 "
        "avalanche 1 (+2.35 sd)."
    )
    only = {"influence_note": macros.MACROS["influence_note"]}
    rendered = macros.render_macros({"influence_note": ""}, only)
    assert "\\newcommand{\\InfluenceNote}{}" in rendered
    assert "dg0.75\\_D2\\_S7.07" in macros.MACROS["influence_note"].format.render(note)


def test_the_papers_fits_flag_a_sigma_at_its_floor_and_a_theta_at_its_bound():
    from fakirplane.science.curves.fits import fit_bottom

    h = np.linspace(0.5, 12.0, 30)
    exact = law.theta_from_h(h, 25.4, 46.9, 0.71, "hyperbolic")
    fit = fit_bottom(exact, h, angle_resolution_deg=0.1).to_dict()
    assert fit["at_bound"] and fit["bound_reason"].startswith(
        "sigma of the start curve at its floor 0.0289 deg"
    )
    noisy = exact + np.random.default_rng(4).normal(0.0, 0.3, h.size)
    assert fit_bottom(noisy, h, angle_resolution_deg=0.1).to_dict()["bound_reason"] == ""
    # A curve that rises to the law's 89.9 deg limit: theta2 held at its upper bound.
    steep = law.theta_from_h(h, 60.0, 89.9, 5.0, "hyperbolic") + (noisy - exact)
    reason = fit_bottom(steep, h).to_dict()["bound_reason"]
    assert "theta2 at its upper bound 89.9 deg" in reason
