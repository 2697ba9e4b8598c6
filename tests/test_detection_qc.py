"""The detection QC carried into the fits (fits.csv's columns, the fits job's lines, the
manuscript's sentence), its thresholds from the config, and the balance lag estimated from the
traces."""

import math

import numpy as np
import pandas as pd
import pytest

from fakirplane.analysis import fits_messages, with_detection_qc
from fakirplane.bench.traces import resolve_trace_options, simulate_run_trace
from fakirplane.contracts import FITS_DETECTION_QC
from fakirplane.gather import fits_table
from fakirplane.science.detection.choice import detection_of, detection_problems
from fakirplane.science.detection.lag import detect_with_lag, pooled_lag
from fakirplane.science.detection.qc import group_detection_qc

PASSING = {
    "events": 100,
    "doubtful": 1,
    "worst_closure_fraction": 0.01,
    "balance_lag_s": 0.2,
    "lag_source": "declared",
    "passed": True,
    "reasons": [],
}
FAILING = {
    "events": 50,
    "doubtful": 9,
    "worst_closure_fraction": 0.07,
    "balance_lag_s": 0.1,
    "lag_source": "estimated",
    "passed": False,
    "reasons": ["18% of the events are flagged small or near_noise (more than 4.0%)"],
}


def _curve(theta1=20.0):
    return {
        "dataset": None,
        "curve": "start",
        "theta1_deg": theta1,
        "identified": True,
        "reasons": [],
        "fixed": [],
    }


def _results():
    """A series of two fit groups: one of an event table, one pooling two traces datasets."""
    ident = {
        "grain_diameter_mm": 0.5,
        "nail_diameter_mm": None,
        "nail_spacing_mm": None,
        "reference_dataset": None,
    }
    return {
        "groups": {
            "events_only": {**ident, "dataset": "events_only", "curves": {"start": _curve()}},
            "pooled": {**ident, "dataset": "pooled", "curves": {"start": _curve(22.0)}},
        },
        "likelihood": {},
    }


GROUPS = {"events_only": {"datasets": ["table_a"]}, "pooled": {"datasets": ["tr_a", "tr_b"]}}


def test_a_group_of_event_tables_says_not_applicable_not_blank():
    qc = group_detection_qc([])
    assert qc["detection_qc"] == "not applicable"
    assert qc["detection_lag_source"] == qc["detection_qc_reasons"] == "not applicable"
    assert set(qc) == set(FITS_DETECTION_QC)


def test_a_group_pools_its_datasets_and_fails_with_each_failing_ones_reasons():
    qc = group_detection_qc([{"dataset": "tr_a", **PASSING}, {"dataset": "tr_b", **FAILING}])
    assert qc["detection_qc"] == "fail"
    assert qc["detection_flagged_share"] == pytest.approx(10 / 150)
    assert qc["detection_worst_closure_fraction"] == 0.07
    assert qc["detection_lag_source"] == "declared;estimated"
    assert qc["detection_qc_reasons"].startswith("tr_b: 18% of the events")
    alone = group_detection_qc([{"dataset": "tr_a", **PASSING}])
    assert alone["detection_qc"] == "pass" and alone["detection_qc_reasons"] == ""


def test_fits_rows_carry_the_qc_and_the_fits_job_names_the_failing_group():
    result = with_detection_qc(_results(), GROUPS, {"tr_a": PASSING, "tr_b": FAILING})
    # as fits.json gives them back: keys sorted
    groups = [
        {**g, "detection_qc": dict(sorted(g["detection_qc"].items()))}
        for g in result["groups"].values()
    ]
    table = fits_table(groups).set_index("dataset")
    assert list(table.columns[-len(FITS_DETECTION_QC) :]) == list(FITS_DETECTION_QC)
    assert table.loc["events_only", "detection_qc"] == "not applicable"
    assert math.isnan(table.loc["events_only", "detection_flagged_share"])
    assert table.loc["pooled", "detection_qc"] == "fail"
    lines = fits_messages(result)
    named = [line for line in lines if "detection QC failed" in line]
    assert len(named) == 1 and named[0].startswith("dataset pooled:") and "tr_b" in named[0]
    passing = with_detection_qc(_results(), GROUPS, {"tr_a": PASSING, "tr_b": PASSING})
    assert not [line for line in fits_messages(passing) if "detection" in line]


def test_the_manuscript_sentence_names_failing_datasets_and_is_empty_otherwise():
    from fakirplane.report.macros import _detection_qc_note

    class R:
        pass

    r = R()
    result = with_detection_qc(_results(), GROUPS, {"tr_a": PASSING, "tr_b": FAILING})
    r.fits = fits_table(result["groups"].values())
    note = _detection_qc_note(r)
    assert "pooled (tr_b: 18% of the events" in note and "events_only" not in note
    r.fits = fits_table(with_detection_qc(_results(), GROUPS, {})["groups"].values())
    assert _detection_qc_note(r) == ""


def test_the_qc_thresholds_and_the_lag_switch_are_checked_config():
    assert detection_of({"qc": {"max_flagged_share": 0.2}}).qc == (
        ("max_closure_fraction", 0.05),
        ("max_flagged_share", 0.2),
    )
    problems = detection_problems(
        {"qc": {"max_share": 0.2, "max_closure_fraction": 2}, "estimate_lag": "yes"}, "config.yaml"
    )
    assert len(problems) == 3, problems


def test_the_pooled_lag_is_what_the_largest_avalanches_do_not_lose():
    # the tangent's start lies 0.3 s after every true start; a departure comes later the
    # smaller the avalanche (0.4 s / rate): the gap is 0.3 - that delay
    rates = np.geomspace(1, 100, 50)
    delays = 0.4 / rates
    lag, sd, n = pooled_lag([(0.3 - d, r) for d, r in zip(delays, rates, strict=True)])
    top = np.median((0.3 - delays)[rates >= np.quantile(rates, 0.8)])
    assert n == 50
    assert lag == pytest.approx(np.median(0.3 - delays) * -1 + top)
    assert 0 < lag < np.median(delays)  # it leaves out the largest ones' own delay
    assert sd > 0
    assert pooled_lag([(0.1, 1.0)] * 4) is None


def _dataset(options, n_runs=4, n_avalanches=5):
    avalanches = pd.DataFrame(
        {"angle_deg": [18.0, 21.0, 24.5, 27.0, 30.0], "collected_g": [40.0, 6.0, 80.0, 12.0, 25.0]}
    )
    avalanches = avalanches.iloc[:n_avalanches]
    o = resolve_trace_options(options)
    traces, truths, runs = {}, [], []
    for run in range(1, n_runs + 1):
        trace, truth = simulate_run_trace(
            avalanches, 32.0, o, np.random.default_rng(run), np.random.default_rng(run + 10)
        )
        traces[run] = trace
        truths.append(truth.assign(run=run))
        runs.append((run, 200.0, 32.0, 200.0 - float(avalanches["collected_g"].sum())))
    runs = pd.DataFrame(
        runs, columns=["run", "pour_mass_g", "residual_angle_deg", "residual_mass_g"]
    )
    return runs, traces, pd.concat(truths, ignore_index=True)


def test_the_lag_is_estimated_only_when_none_is_declared_and_for_the_episode_detector():
    runs, traces, truth = _dataset({"firmware_filter_s": 0.6})
    chosen = detection_of({"estimate_lag": True})
    kw = {"angle_resolution_deg": 0.01, "balance_resolution_g": 0.01}
    _, plain, _, none = detect_with_lag(runs, traces, chosen, None, False, **kw)
    _, found, _, est = detect_with_lag(runs, traces, chosen, None, True, **kw)
    assert none["lag_source"] == "none" and est["lag_source"] == "estimated"
    assert est["lag_episodes"] >= 5 and est["lag_s"] > 0 and est["lag_sd_s"] >= 0
    shift = plain["onset_time_s"].to_numpy() - found["onset_time_s"].to_numpy()
    assert np.allclose(shift, est["lag_s"])
    _, _, _, declared = detect_with_lag(runs, traces, detection_of({}, lag_s=0.3), 0.3, True, **kw)
    assert declared["lag_source"] == "declared" and declared["lag_s"] == 0.3
    rates = detection_of({"method": "rates", "estimate_lag": True})
    assert detect_with_lag(runs, traces, rates, None, True, **kw)[3]["lag_source"] == "none"


def test_too_few_clean_avalanches_give_no_estimate_and_no_lag():
    runs, traces, _ = _dataset({"firmware_filter_s": 0.6}, n_runs=1, n_avalanches=3)
    kw = {"angle_resolution_deg": 0.01, "balance_resolution_g": 0.01}
    chosen = detection_of({})
    _, plain, _, _ = detect_with_lag(runs, traces, chosen, None, False, **kw)
    _, found, _, record = detect_with_lag(runs, traces, chosen, None, True, **kw)
    assert record["lag_source"] == "none" and record["lag_episodes"] == 0
    pd.testing.assert_frame_equal(plain, found)
