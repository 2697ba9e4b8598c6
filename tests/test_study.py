"""The speed/accuracy study: its scoring on known numbers, its truths, plan and replicates."""

import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml
from scipy import stats

from fakirplane.contracts import SPEED_ACCURACY, STUDY_RECORDS
from fakirplane.errors import InputError
from fakirplane.science.stats import coverage_interval
from fakirplane.study import crlb, replicates
from fakirplane.study import plan as study_plan_module
from fakirplane.study import score as scoring

CALIBRATION = yaml.safe_load(
    (Path(__file__).resolve().parent.parent / "config/bench/paper.yaml").read_text()
)


# ------------------------------------------------------------------------- scoring


def test_score_estimates_known_errors_and_intervals():
    truth = [1.0, 2.0, 3.0, 4.0]
    estimate = [2.0, 1.0, 5.0, 2.0]  # errors +1, -1, +2, -2
    lo = [0.5, 1.5, 3.5, 3.0]  # covers 1, covers 2, misses 3 (lo above), covers 4
    hi = [1.5, 2.5, 6.5, 6.0]
    s = scoring.score_estimates(truth, estimate, lo, hi)
    assert s["bias"] == pytest.approx(0.0)
    assert s["rmse"] == pytest.approx(math.sqrt(10 / 4))
    assert s["coverage95"] == pytest.approx(0.75)
    assert s["ci_width"] == pytest.approx((1 + 1 + 3 + 3) / 4)
    assert s["rel_rmse"] == pytest.approx(math.sqrt((1 + 0.25 + (2 / 3) ** 2 + 0.25) / 4))
    assert (s["n_estimates"], s["n_with_ci"]) == (4, 4)


def test_score_estimates_leaves_out_missing_values_and_bounds():
    s = scoring.score_estimates(
        [0.0, 0.0, 0.0], [1.0, np.nan, -1.0], [-2.0, -1.0, np.nan], [2.0, 1.0, 0.5]
    )
    assert (s["n_estimates"], s["n_with_ci"]) == (2, 2)
    assert s["rmse"] == pytest.approx(1.0)
    assert s["coverage95"] == pytest.approx(1.0)  # the interval with a NaN bound is not counted
    assert s["ci_width"] == pytest.approx(3.0)


def test_interval_bounds_are_inclusive():
    s = scoring.score_estimates([1.0, 2.0], [1.0, 2.0], [1.0, 0.0], [3.0, 2.0])
    assert s["coverage95"] == 1.0


def test_coverage_interval_is_clopper_pearson():
    lo, hi = coverage_interval(19, 20)
    ref = stats.binomtest(19, 20).proportion_ci(0.95, method="exact")
    assert (lo, hi) == pytest.approx((ref.low, ref.high))
    assert coverage_interval(20, 20)[1] == 1.0
    assert coverage_interval(0, 20)[0] == 0.0
    assert all(math.isnan(v) for v in coverage_interval(0, 0))


def test_efficiency_is_bound_over_observed_variance():
    truth = np.full(4, 5.0)
    estimate = truth + np.array([2.0, -2.0, 2.0, -2.0])  # variance (ddof 1) 16/3
    assert scoring.efficiency(np.ones(4), truth, estimate) == pytest.approx(3 / 16)
    # A bias does not count against efficiency (the bound is for the variance).
    assert scoring.efficiency(np.ones(4), truth, estimate + 10.0) == pytest.approx(3 / 16)
    assert math.isnan(scoring.efficiency([1.0], [0.0], [1.0]))


def _records(method, setting, replicate, errors, seconds, n_datasets=9, width=1.0, error=""):
    rows = []
    for parameter, err in errors.items():
        truth = 5.0
        rows.append(
            dict.fromkeys(list(STUDY_RECORDS.columns), math.nan)
            | {
                "replicate": replicate,
                "estimator": "two_stage",
                "method": method,
                "setting": setting,
                "parameter": parameter,
                "curve": "start" if parameter != "collapse_slope" else "",
                "grain_diameter_mm": 0.5 if parameter != "collapse_slope" else math.nan,
                "truth": truth,
                "estimate": truth + err,
                "lo": truth + err - width,
                "hi": truth + err + width,
                "seconds": seconds,
                "n_datasets": n_datasets,
                "slope_crlb_sd": 0.1,
                "error": error,
            }
        )
    return rows


def test_score_table_marks_default_counts_failures_and_times():
    rows = []
    rows += _records("covariance", "none", 0, {"theta1_deg": 0.5, "collapse_slope": 0.2}, 0.9)
    rows += _records("covariance", "none", 1, {"theta1_deg": -1.5, "collapse_slope": -0.2}, 1.8)
    rows += _records("bootstrap", "n_boot=100", 0, {"theta1_deg": 0.5}, 9.0)
    failed = dict.fromkeys(list(STUDY_RECORDS.columns), math.nan) | {
        "replicate": 1,
        "estimator": "two_stage",
        "method": "bootstrap",
        "setting": "n_boot=100",
        "n_datasets": 9,
        "error": "ValueError: too few points",
    }
    records = pd.DataFrame([*rows, failed], columns=list(STUDY_RECORDS.columns))
    records["error"] = records["error"].fillna("")
    table = scoring.score(records, "bootstrap", 100)
    assert list(table.columns) == list(SPEED_ACCURACY.columns)
    cov = table[table["method"] == "covariance"].set_index("parameter")
    assert not cov["default"].any()
    assert cov.loc["theta1_deg", "seconds_per_dataset"] == pytest.approx(2.7 / 18)
    assert cov.loc["theta1_deg", "coverage95"] == pytest.approx(0.5)  # the -1.5 error is missed
    assert cov.loc["theta1_deg", "rmse"] == pytest.approx(math.sqrt((0.25 + 2.25) / 2))
    assert cov.loc["theta1_deg", "bias"] == pytest.approx(-0.5)
    assert cov.loc["collapse_slope", "efficiency_crlb"] == pytest.approx(0.01 / 0.08)
    assert math.isnan(cov.loc["theta1_deg", "efficiency_crlb"])
    boot = table[table["method"] == "bootstrap"].iloc[0]
    assert bool(boot["default"])
    assert (boot["n_replicates"], boot["n_failed"], boot["n_estimates"]) == (2, 1, 1)
    assert boot["seconds_per_dataset"] == pytest.approx(1.0)


def test_joint_vs_two_stage_ratio_with_slope_first():
    rows = []
    for replicate, err in enumerate([0.4, -0.4, 0.2]):
        for estimator, scale in (("two_stage", 1.0), ("joint", 0.5)):
            for r in _records(
                "covariance",
                "none",
                replicate,
                {"theta1_deg": 2 * scale * err, "collapse_slope": scale * err},
                1.0,
            ):
                rows.append(r | {"estimator": estimator})
    out = scoring.joint_vs_two_stage(pd.DataFrame(rows, columns=list(STUDY_RECORDS.columns)))
    assert out["parameter"].iloc[0] == "collapse_slope"
    first = out.iloc[0]
    assert first["rmse_ratio_joint_over_two_stage"] == pytest.approx(0.5)
    assert first["rmse_two_stage"] == pytest.approx(math.sqrt((0.16 + 0.16 + 0.04) / 3))
    assert first["n_replicates"] == 3
    theta1 = out.set_index("parameter").loc["theta1_deg"]
    assert theta1["rmse_ratio_joint_over_two_stage"] == pytest.approx(0.5)


# ------------------------------------------------------------------------- truths and plan


def test_replicate_truths_are_seeded_and_vary_around_the_calibration():
    a = replicates.replicate_truth(CALIBRATION, 3, 11)
    assert a == replicates.replicate_truth(CALIBRATION, 3, 11)
    b = replicates.replicate_truth(CALIBRATION, 4, 11)
    assert a["collapse_slope"] != b["collapse_slope"]
    slopes = [replicates.replicate_truth(CALIBRATION, r, 11)["collapse_slope"] for r in range(20)]
    assert min(slopes) >= replicates.SLOPE_RANGE[0] and max(slopes) <= replicates.SLOPE_RANGE[1]
    assert np.std(slopes) > 0.5
    for grain in a["grains"]:
        d = grain["grain_diameter_mm"]
        assert replicates.GRAIN_RANGE_MM[0] <= d <= replicates.GRAIN_RANGE_MM[1]
        assert 0.5 < grain["start"]["lambda_mm"] / d < 2.5
        assert grain["stop"]["theta1_deg"] < grain["start"]["theta1_deg"]
        for curve in ("start", "stop"):
            c = grain[curve]
            x = 2.0 * d / 7.0711**2  # the denser fakir plane
            t1 = math.degrees(
                math.atan(math.tan(math.radians(c["theta1_deg"])) + a["collapse_slope"] * x)
            )
            assert t1 < c["theta2_deg"] - replicates.MIN_THETA_GAP_DEG
    ids = [did for did, _, _ in replicates.replicate_datasets(a)]
    assert len(ids) == 9 and sum(i.endswith("_bottom") for i in ids) == 3


def test_plan_defaults_and_large_runs_stay_few_jobs():
    plan = study_plan_module.study_plan({})
    by = {(e["method"], e["setting_wildcard"]): e for e in plan}
    assert by[("covariance", "none")]["n_replicates"] == 100
    assert by[("covariance", "none")]["joint"]
    assert sum(e["joint"] for e in plan) == 1
    big = study_plan_module.study_plan({"n_replicates": 10000})
    cov = next(e for e in big if e["method"] == "covariance")
    assert len(cov["chunks"]) == 100
    assert sorted(r for c in cov["chunks"] for r in c) == list(range(10000))
    # Numbers given on the command line arrive as text.
    small = study_plan_module.study_plan({"n_replicates": "4", "methods": {"covariance": ["null"]}})
    assert small[0]["n_replicates"] == 4 and small[0]["setting"] is None


def test_plan_reports_every_problem():
    with pytest.raises(InputError) as error:
        study_plan_module.study_plan(
            {
                "n_replicates": 0,
                "methods": {"covariance": [10], "bootstrap": [-1], "jackknife": [None]},
            }
        )
    text = error.value.render()
    assert "n_replicates" in text and "covariance has no setting" in text
    assert "n_boot" in text and "unknown method 'jackknife'" in text


# ------------------------------------------------------------------------- replicates


@pytest.fixture(scope="module")
def replicate_records():
    return replicates.run_chunk(CALIBRATION, [0, 1], 5, "covariance", joint=True)


def test_replicate_records_score_the_bench_truth(replicate_records):
    rec = replicate_records
    assert (rec["error"] == "").all()
    two = rec[rec["estimator"] == "two_stage"]
    counts = two.groupby("replicate")["parameter"].value_counts().unstack()
    assert (counts["theta1_deg"] == 6).all() and (counts["collapse_slope"] == 1).all()
    assert (counts["theta1_fakir_deg"] == 12).all()
    truth = replicates.replicate_truth(CALIBRATION, 1, 5)
    slope = two[(two["replicate"] == 1) & (two["parameter"] == "collapse_slope")].iloc[0]
    assert slope["truth"] == truth["collapse_slope"]
    assert abs(slope["estimate"] - slope["truth"]) < 0.1 * slope["truth"]
    bottom = two[two["parameter"] == "theta1_deg"]
    assert (bottom["estimate"] - bottom["truth"]).abs().max() < 1.5
    joint = rec[(rec["estimator"] == "joint") & (rec["parameter"] == "collapse_slope")]
    assert len(joint) == 2 and joint["estimate"].notna().all()
    assert (rec["slope_crlb_sd"] > 0).all()


def test_replicates_do_not_depend_on_chunking(replicate_records):
    alone = replicates.run_replicate(CALIBRATION, 1, 5, "covariance", joint=True)
    together = replicate_records[replicate_records["replicate"] == 1].reset_index(drop=True)
    columns = [c for c in list(STUDY_RECORDS.columns) if c != "seconds"]
    pd.testing.assert_frame_equal(alone[columns], together[columns])


def test_cramer_rao_bound_scales_with_the_noise():
    truth = replicates.replicate_truth(CALIBRATION, 2, 9)
    _, bench_truths = replicates.simulate_replicate(truth)

    def with_noise(scale, phi_sd=None):
        out = {}
        for did, bt in bench_truths.items():
            p = dict(bt["parameters"])
            p["trigger_sd_deg"] *= scale
            p["stop_sd_deg"] *= scale
            p["angle_resolution_deg"] = 1e-9
            if phi_sd is not None:
                p["packing_fraction_sd"] = phi_sd
            out[did] = bt | {"parameters": p}
        return out

    base = crlb.slope_crlb_sd(truth, with_noise(1.0, 0.0))
    # Without the packing-fraction term the information is J^T J / sigma^2: sd scales with sigma.
    assert crlb.slope_crlb_sd(truth, with_noise(2.0, 0.0)) == pytest.approx(2 * base, rel=1e-6)
    # The per-run thickness error can only lose information.
    assert crlb.slope_crlb_sd(truth, with_noise(1.0, 0.02)) > base
    fisher, names = crlb.slope_fisher_information(truth, bench_truths)
    assert names[-1] == "collapse_slope" and fisher.shape == (19, 19)
    assert np.allclose(fisher, fisher.T)
    assert np.all(np.linalg.eigvalsh(fisher) > 0)


def test_default_row_follows_the_pipeline_config_and_chunk_files_are_unique():
    assert study_plan_module.default_method({"method": "bootstrap", "n_boot": 1000}) == (
        "bootstrap",
        1000,
    )
    assert study_plan_module.default_method({"method": "profile", "n_boot": 1000}) == (
        "profile",
        None,
    )
    assert study_plan_module.default_method(None) == ("covariance", None)
    plan = study_plan_module.study_plan({})
    paths = study_plan_module.chunk_paths(plan)
    assert len(paths) == len(set(paths)) == sum(len(e["chunks"]) for e in plan)
    assert all(p.startswith("results/study/") for p in paths)  # not the committed folder
    slow = next(e for e in plan if e["method"] == "emcee")
    assert study_plan_module.chunk_runtime_minutes(
        slow, 0
    ) > study_plan_module.chunk_runtime_minutes(plan[0], 0)


# ------------------------------------------------------------------ the estimator comparison


def _estimator_records():
    from fakirplane.study.estimators import ESTIMATORS, REPORTED_SETTING

    rows = []
    for rep, (err, half) in enumerate([(0.01, 0.05), (-0.03, 0.02), (0.02, 0.04), (0.02, 0.01)]):
        for est in ESTIMATORS:
            row = dict.fromkeys(STUDY_RECORDS.columns, math.nan)
            row.update(
                replicate=rep, estimator=est, parameter="collapse_slope", truth=5.0,
                estimate=5.0 + err, lo=5.0 + err - half, hi=5.0 + err + half, sd=half / 1.96,
                slope_crlb_sd=0.02, seconds=0.5 + rep, tau=0.0, error="", design="small",
                setting=REPORTED_SETTING if est == "likelihood" else "none", curve="",
            )  # fmt: skip
            rows.append(row)
    failed = dict.fromkeys(STUDY_RECORDS.columns, math.nan)
    failed.update(
        replicate=9, estimator="likelihood", tau=0.0, error="ValueError: no points", design="small"
    )
    return pd.DataFrame([*rows, failed], columns=list(STUDY_RECORDS.columns))


def test_the_estimators_are_scored_by_mse_with_exact_coverage_intervals():
    from fakirplane.contracts import COLLAPSE_ESTIMATORS
    from fakirplane.study.estimators import REPORTED, score_estimators

    table = score_estimators(_estimator_records())
    assert list(table.columns) == list(COLLAPSE_ESTIMATORS.columns)
    row = table[table["estimator"] == REPORTED].iloc[0]
    errors = np.array([0.01, -0.03, 0.02, 0.02])
    assert row["reported"] and row["n_replicates"] == 4  # the failed replicate is left out
    assert row["n_failed"] == 1 and row["design"] == "small"
    assert row["bias"] == pytest.approx(errors.mean())
    assert row["bias_se"] == pytest.approx(errors.std(ddof=1) / 2)
    assert row["rmse"] == pytest.approx(math.sqrt(np.mean(errors**2)))
    # MSE-based: a bias lowers the efficiency as the variance does.
    assert row["efficiency_crlb_mse"] == pytest.approx(0.02**2 / np.mean(errors**2))
    # replicates 1 (-0.03 +- 0.02) and 3 (0.02 +- 0.01) miss
    assert row["coverage95"] == pytest.approx(0.5)
    lo, hi = coverage_interval(2, 4)
    assert (row["coverage95_lo"], row["coverage95_hi"]) == pytest.approx((lo, hi))
    # The reported sds' root mean square over the spread of the errors.
    sds = np.array([0.05, 0.02, 0.04, 0.01]) / 1.96
    assert row["sd_over_spread"] == pytest.approx(math.sqrt(np.mean(sds**2)) / errors.std(ddof=1))
    assert row["seconds_per_replicate"] == pytest.approx(2.0)
    assert table["reported"].sum() == 1


def test_a_bad_estimator_study_configuration_is_reported_whole():
    from fakirplane.study.plan import estimator_plan

    with pytest.raises(InputError) as caught:
        estimator_plan(
            {
                "estimators": {"chunk_size": 0, "method": "guess", "taus": [0]},
                "designs": {"odd": {"runs": 1, "scatter": "sideways", "bench": {"n_runs": 3}}},
            }
        )
    text = caught.value.render()
    for word in ("chunk_size", "guess", "taus", "runs", "sideways", "n_runs"):
        assert word in text
    plan = estimator_plan(
        {"estimators": {"chunk_size": 20}, "designs": {"a": {"n_replicates": 45}, "b": {}}}
    )
    assert sorted(plan["cases"]) == ["a", "b"]
    assert [len(c) for c in plan["cases"]["a"]["chunks"]] == [20, 20, 5]
    assert plan["cases"]["b"]["design"]["n_replicates"] == 200


def test_committed_trade_figure_is_drawn_from_the_committed_table(tmp_path):
    """results/benchmarks/speed_accuracy.{png,pdf} and its plotted numbers are what the study's
    gather draws from the committed speed_accuracy.csv (redrawn by benchmarks/speed_accuracy.py
    --redraw, without rerunning the study)."""
    from matplotlib.testing.compare import compare_images

    from fakirplane.report.study_figure import write_speed_accuracy_figure

    committed = Path(__file__).resolve().parent.parent / "results/benchmarks"
    out = {ext: tmp_path / f"speed_accuracy.{ext}" for ext in ("pdf", "png")}
    data = tmp_path / "speed_accuracy_figure.csv"
    write_speed_accuracy_figure(committed / "speed_accuracy.csv", out["pdf"], out["png"], data)
    assert data.read_text() == (committed / "speed_accuracy_figure.csv").read_text()
    assert compare_images(str(committed / "speed_accuracy.png"), str(out["png"]), tol=2) is None
    assert out["pdf"].read_bytes()[:4] == b"%PDF"


def test_study_settings_given_as_snakemake_annotated_strings_are_read_back_as_yaml():
    """A project importing the workflow as a module passes some settings as Snakemake's
    AnnotatedString (the paths of workflow.source_path), a subclass of str that libyaml's parser
    refuses: they are read as the plain text they hold."""
    from snakemake.io import AnnotatedString

    from fakirplane.study.plan import study_config

    path = AnnotatedString("/somewhere/config/bench/paper.yaml")
    settings = study_config({"estimators": {"chunk_size": AnnotatedString("7")}, "bench": path})
    assert settings["estimators"]["chunk_size"] == 7
    assert settings["bench"] == "/somewhere/config/bench/paper.yaml"


def test_an_estimator_chunk_scores_the_configured_run_effects():
    # The study scores what the build reports: the config's likelihood options reach the chunk.
    from fakirplane.study.designs import resolve_design
    from fakirplane.study.estimators import REPORTED, run_estimator_chunk
    from fakirplane.study.plan import reported_fit_options

    config = yaml.safe_load(
        (Path(__file__).resolve().parent.parent / "config/config.yaml").read_text()
    )
    joint_config = {**config, "likelihood": {**config["likelihood"], "run_effects": "joint_mode"}}
    laplace, joint = reported_fit_options(config), reported_fit_options(joint_config)
    assert laplace["run_effects"] == "laplace" and joint["run_effects"] == "joint_mode"
    assert {k: v for k, v in joint.items() if k != "run_effects"} == {
        k: v for k, v in laplace.items() if k != "run_effects"
    }
    design = resolve_design("small", config["study"]["designs"]["small"])
    columns = [c for c in STUDY_RECORDS.columns if c != "seconds"]

    def chunk(fit):
        return run_estimator_chunk(CALIBRATION, design, [0], 20120314, "covariance", fit=fit)

    by_config, by_default, by_joint = chunk(laplace), chunk(None), chunk(joint)
    # the config's default is the study's former analysis, to the last digit
    pd.testing.assert_frame_equal(by_config[columns], by_default[columns])
    assert (by_joint["error"] == "").all() and len(by_joint) == len(by_config)
    reported = by_config["estimator"] == REPORTED
    # the likelihood's numbers move with the run effects; the paper's two-stage fits do not
    moved = (by_joint["estimate"] - by_config["estimate"]).abs()
    assert moved[reported].max() > 1e-6
    assert moved[~reported].max() == 0.0


def test_the_study_takes_every_config_option_the_reported_fits_take():
    # workflow/rules/fits.smk's params read from config, each to a path of keys; the study's
    # chunks must take each of them to the same keyword (the least-squares interval method aside:
    # the study sets its own, study.estimators.method)
    import re

    from fakirplane.study.plan import reported_fit_options

    rules = (Path(__file__).resolve().parent.parent / "workflow/rules/fits.smk").read_text()
    params = {
        name: re.findall(r'\["(\w+)"\]', path)
        for name, path in re.findall(r"^\s+(\w+)=config((?:\[\"\w+\"\])+),\s*$", rules, re.M)
    }
    assert {"law", "run_effects", "packing_sd"} <= set(params)
    config = {}
    for name, path in params.items():  # a value of its own at each path: no two can be mixed up
        node = config
        for key in path[:-1]:
            node = node.setdefault(key, {})
        node[path[-1]] = f"value of {name}"
    options = {name: f"value of {name}" for name in params if name != "uncertainty"}
    assert reported_fit_options(config) == options
