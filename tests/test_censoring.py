"""The tilt limit a log does not declare, inferred from its runs (or not, where they drained),
and the drained points of a plane counted alike by every output that reports them."""

import math

import numpy as np
import pandas as pd
import pytest
from test_likelihood import CENSORED_PLANE, bench_dataset, draining_series

from fakirplane import analysis
from fakirplane.science.likelihood import censoring
from fakirplane.science.likelihood.censoring import (
    DECLARED,
    INFERRED,
    NONE,
    TILT_LIMIT,
    UNKNOWN,
    infer_tilt_limit,
    run_ends,
    tilt_limit,
    with_run_ends,
)
from fakirplane.science.thickness.weighings import mass_balance
from fakirplane.words import plural

# ------------------------------------------------------------------ the tilt limit


def _series(ds):
    return {"x": {"datasets": ["x"], "reference": None}}, {"x": ds}


def test_an_undeclared_tilt_limit_is_inferred_and_censors_as_the_declared_one():
    """The same logs with and without max_tilt_deg: the same limit, run ends and fit; only the
    source differs, in the QC table, the fits rows and the job's note."""
    declared = bench_dataset(CENSORED_PLANE, 1)
    undeclared = bench_dataset(CENSORED_PLANE, 1, drop_limit=True)
    assert "max_tilt_deg" not in undeclared.metadata or undeclared.metadata["max_tilt_deg"] is None
    found = tilt_limit(undeclared)
    assert (found.source, found.tilt_limit_deg) == (INFERRED, 31.0)
    assert found.n_runs_held >= censoring.MIN_RUNS_HELD and found.n_runs_ended == 40
    assert found.n_runs_held == found.n_runs_tilted_on
    assert tilt_limit(declared).source == DECLARED
    ends = {label: run_ends(ds) for label, ds in (("d", declared), ("u", undeclared))}
    columns = ["run", "h_residual_mm", "angle_reached_deg", "max_tilt_deg", "run_end"]
    pd.testing.assert_frame_equal(ends["d"][columns], ends["u"][columns])
    assert (ends["u"]["run_end"] == TILT_LIMIT).sum() >= found.n_runs_held
    assert set(ends["d"]["tilt_limit_source"]) == {DECLARED}
    assert set(ends["u"]["tilt_limit_source"]) == {INFERRED}
    rows = {}
    for label, ds in (("d", declared), ("u", undeclared)):
        _, qc, result = analysis.fit_series(*_series(ds), 0.01, 0.05, method="covariance")
        assert (qc["run_end"] != UNKNOWN).all() and (qc["status"] == "ok").all()
        rows[label] = result["groups"]["x"]["curves"]["start"]
        notes = analysis.fits_messages(result)
        assert result["likelihood"]["runs_at_tilt_limit"] == (qc["run_end"] == TILT_LIMIT).sum()
        if label == "u":
            (note,) = notes
            assert "inferred from the logs: 31 deg" in note and note.startswith("dataset x:")
        else:
            assert notes == []
    assert rows["d"]["tilt_limit_source"] == DECLARED and rows["u"]["tilt_limit_source"] == INFERRED
    assert rows["d"]["tilt_limit_deg"] == rows["u"]["tilt_limit_deg"] == 31.0
    # The censoring is the same, so is the fit.
    assert rows["u"]["theta2_deg"] == rows["d"]["theta2_deg"]
    assert rows["u"]["theta2_sd_deg"] == rows["d"]["theta2_sd_deg"]
    table = analysis.fits_table([result["groups"]["x"]])
    assert set(table["tilt_limit_source"]) == {INFERRED}


def test_logs_whose_runs_drained_show_no_tilt_limit():
    ds = bench_dataset({**CENSORED_PLANE, "max_angle_deg": 45.0}, 1, drop_limit=True)
    found = tilt_limit(ds)
    assert found.source == NONE and math.isnan(found.tilt_limit_deg)
    assert found.n_runs_held == found.n_runs_tilted_on == 0 and found.n_runs_ended == 40
    ends = run_ends(ds)
    assert set(ends["run_end"]) == {UNKNOWN} and set(ends["tilt_limit_source"]) == {NONE}
    qc = with_run_ends(mass_balance(ds), ends)
    assert set(qc["tilt_limit_source"]) == {NONE} and qc["max_tilt_deg"].isna().all()
    assert "no common tilt limit" in found.note("x")
    assert found.note("x").startswith("dataset x: no max_tilt_deg in dataset.yaml")


def _events(ends):
    """An event table: each run (last avalanche angle, end angle, residual g) poured 100 g."""
    rows = []
    for run, (last, end, left) in enumerate(ends, start=1):
        rows.append((run, "pour", 0.0, 100.0))
        if last is not None:
            rows.append((run, "avalanche", last, 100.0 - left))
        rows.append((run, "residual", end, left))
    return pd.DataFrame(rows, columns=["run", "event", "angle_deg", "mass_g"])


@pytest.mark.parametrize(
    "ends, expected",
    [
        # four runs tilted on past their last avalanche to one common angle: the limit
        ([(30.1, 40.0, 9.0), (33.0, 40.0, 8.0), (35.2, 40.0, 7.0), (None, 40.0, 50.0)], 40.0),
        # a run that ended within half a reading of the others held there too
        ([(30.1, 40.0, 9.0), (33.0, 39.96, 8.0), (35.2, 40.0, 7.0), (31.0, 38.0, 0.1)], 40.0),
        # two runs held, two drained at their last avalanche: fewer than three held
        ([(30.1, 40.0, 9.0), (33.0, 40.0, 8.0), (37.2, 37.2, 0.1), (38.0, 38.0, 0.1)], None),
        # three runs held, four drained at their last avalanche: the drained say nothing
        ([(30.0, 40.0, 9.0)] * 3 + [(a, a, 0.1) for a in (36.0, 37.0, 38.0, 39.0)], 40.0),
        # three held out of seven tilted on, four stopped lower with their layers: fewer than half
        ([(30.0, 40.0, 9.0)] * 3 + [(30.0, a, 9.0) for a in (36.0, 37.0, 38.0, 39.0)], None),
        # the highest end is a drained run's last avalanche: no layer held there
        ([(38.5, 38.5, 0.1), (30.0, 36.0, 9.0), (30.0, 36.0, 9.0), (30.0, 36.0, 9.0)], None),
        # nothing left on the plane at the end: no layer held
        ([(30.0, 40.0, 0.0)] * 4, None),
    ],
)
def test_the_tilt_limit_rule(ends, expected):
    found = infer_tilt_limit(_events(ends), 0.1)
    if expected is None:
        assert found.source == NONE and math.isnan(found.tilt_limit_deg)
    else:
        assert found.source == INFERRED and found.tilt_limit_deg == expected


def test_an_avalanche_above_every_end_refuses_the_limit():
    held = _events([(30.1, 40.0, 9.0)] * 4)
    assert infer_tilt_limit(held, 0.1).source == INFERRED
    # a run without a residual row whose avalanche went beyond the others' ends
    extra = pd.DataFrame(
        [(9, "pour", 0.0, 100.0), (9, "avalanche", 42.0, 60.0)], columns=held.columns
    )
    assert infer_tilt_limit(pd.concat([held, extra], ignore_index=True), 0.1).source == NONE


# ------------------------------------------------------------------ drained-plane bookkeeping


def test_a_drained_plane_is_counted_alike_everywhere():
    """A fakir plane whose layers all drain at their first avalanche: its stop row, its reason,
    the series' summary and the collapse count and name the same drained points."""
    groups, datasets = draining_series()
    points, _, result = analysis.fit_series(groups, datasets, 0.01, 0.05, method="covariance")
    stop = points[points["curve"] == "stop"]
    n_drained = stop.groupby("dataset")["h_mm"].apply(lambda h: int((h == 0).sum())).to_dict()
    assert n_drained["dg1_S3"] == len(stop[stop["dataset"] == "dg1_S3"]) > 0
    for fits in (result["groups"], result["two_stage"]):
        for plane, r in fits.items():
            assert r["curves"]["stop"]["n_drained"] == n_drained[plane], plane
            assert r["curves"]["start"]["n_drained"] == 0
        (reason,) = fits["dg1_S3"]["curves"]["stop"]["reasons"]
        assert f"only {plural(n_drained['dg1_S3'], 'drained point', in_words=False)}" in reason
    summary = result["likelihood"]
    assert summary["drained_stop_points"] == sum(n_drained.values())
    table = analysis.fits_table(result["groups"].values())
    assert table["n_drained"].sum() == summary["drained_stop_points"]
    # One terminal line for the curve left out of the fits, naming it and why.
    (line,) = [t for t in analysis.fits_messages(result) if "left out" in t]
    assert line.startswith("dataset dg1_S3, stop curve: left out of the fits: ") and reason in line
    # The collapse names the point it leaves out, with the same reason, in both collapses.
    points_c, gls, _ = analysis.collapse(
        table, 5.0, 1.0, inputs=analysis.collapse_inputs([{"series": "dg1", **result}])
    )
    two_stage = analysis.fits_table(result["two_stage"].values())
    _, paper, _ = analysis.collapse(two_stage, 5.0, 1.0)
    for summary_ in (gls, paper):
        (excluded,) = summary_["excluded"]
        assert summary_["n_excluded"] == 1
        assert (excluded["dataset"], excluded["curve"]) == ("dg1_S3", "stop")
        assert excluded["why"] == f"not identified: {reason}"
        assert summary_["n_points"] == len(points_c) - 1
    (note,) = [t for t in analysis.collapse_messages(gls) if "curve left out" in t]
    assert note == f"collapse: dataset dg1_S3, stop curve left out: not identified: {reason}"
    row = points_c[(points_c["dataset"] == "dg1_S3") & (points_c["curve"] == "stop")]
    assert row["reasons"].tolist() == [reason]
    assert (points_c.loc[points_c["identified"].astype(bool), "reasons"] == "").all()
    assert np.isfinite(gls["slope"])
