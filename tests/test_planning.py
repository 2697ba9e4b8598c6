"""The experiment planner: its fast answer (Fisher information) against its checked answer
(replicates through the reported estimator), the scaling with runs, what it refuses to
identify, the runs for a target, the ranked additions, the flags and the command line.

``study.design``, ``study.information``, ``study.design_check``, ``study.planning``,
``report.planning_text``, ``report.planning_figure`` and ``python -m fakirplane plan``.
"""

from __future__ import annotations

import fcntl
import json
import math
import os
import pty
import struct
import subprocess
import sys
import termios
from pathlib import Path

import numpy as np
import pytest
import yaml

from fakirplane import bench
from fakirplane.contracts import PLANNING_PRECISION
from fakirplane.errors import InputError
from fakirplane.study import crlb, design_check, information, planning
from fakirplane.study.design import check_design, fitted_of_calibration, priors_from_fitted

CALIBRATION = yaml.safe_load(
    (Path(__file__).resolve().parent.parent / "config/bench/paper.yaml").read_text()
)
# The Fig. 2 caption's 0.75 mm beads (lambda / d_g = 0.71 / 0.75 and 0.79 / 0.75).
BEADS = {
    "start": {"theta1_deg": 25.4, "theta2_deg": 46.9, "lambda_over_d": 0.71 / 0.75},
    "stop": {"theta1_deg": 22.7, "theta2_deg": 46.3, "lambda_over_d": 0.79 / 0.75},
    "collapse_slope": 5.5,
    "tau": 0.0,
}
# The smallest design with a collapse: one grain size, the plane without nails and the paper's
# denser fakir plane, 8 runs each.
SMALL = {
    "grain_diameters_mm": [0.75],
    "planes": [{"nail_diameter_mm": 2.0, "nail_spacing_mm": 7.0711}],
    "runs_per_dataset": 8,
    "priors": BEADS,
}


def calibration_priors(grain_mm):
    """The bench calibration's curves of one grain size, as priors given directly."""
    g = next(g for g in CALIBRATION["grains"] if g["grain_diameter_mm"] == grain_mm)
    curves = {
        c: {
            "theta1_deg": g[c]["theta1_deg"],
            "theta2_deg": g[c]["theta2_deg"],
            "lambda_over_d": g[c]["lambda_mm"] / grain_mm,
        }
        for c in ("start", "stop")
    }
    return {**curves, "collapse_slope": 5.5, "tau": 0.0}


def design(**changes):
    raw = {**SMALL, **changes}
    return check_design(raw, bench.DEFAULTS, None)


def fast(d, seed=3):
    return information.precision(
        information.design_information(d, information.InformationCache(seed))
    )


def rows_by_key(pr):
    return {design_check.quantity_key(r): r for r in pr["parameters"]}


# ------------------------------------------------------------------------- the information


def test_run_information_is_the_inverse_of_each_runs_covariance():
    """Sherman-Morrison against the dense inverse of D + r^2 g g^T, run by run."""
    rng = np.random.default_rng(1)
    jac, g = rng.normal(size=(12, 3)), rng.normal(size=12)
    var, runs, r = rng.uniform(0.1, 0.3, 12), np.repeat([1, 2, 3], 4), 0.05
    want = np.zeros((3, 3))
    for run in (1, 2, 3):
        s = runs == run
        c = np.diag(var[s]) + r**2 * np.outer(g[s], g[s])
        want += jac[s].T @ np.linalg.solve(c, jac[s])
    assert np.allclose(crlb.run_information(jac, g, var, runs, r), want, rtol=1e-12)


def test_doubling_the_runs_divides_every_predicted_sd_by_sqrt2():
    """Within 2 % for every parameter and the slope with the planes on the line (tau = 0)."""
    base, doubled = fast(design()), fast(design(runs_per_dataset=16))
    a, b = rows_by_key(base), rows_by_key(doubled)
    ratios = [a[k]["sd"] / b[k]["sd"] for k in a if a[k]["sd"] is not None]
    # theta1, theta2, lambda (x2 curves); theta1(Delta), Delta tan theta1, h_c (x2); the slope
    assert len(ratios) == 13
    assert all(abs(q / math.sqrt(2) - 1) < 0.02 for q in ratios), ratios
    assert base["slope"]["sd"] / doubled["slope"]["sd"] == pytest.approx(math.sqrt(2), rel=0.02)


def test_with_scatter_about_the_line_more_runs_approach_the_floor_tau_over_x():
    d = design(priors={**BEADS, "tau": 0.013})
    pr = fast(d)
    x = np.array(pr["slope"]["x"])
    assert pr["slope"]["floor_sd"] == pytest.approx(0.013 / np.linalg.norm(x))
    many = fast(d.with_runs(4096))["slope"]["sd"]
    assert pr["slope"]["floor_sd"] < many < 1.01 * pr["slope"]["floor_sd"]
    assert pr["slope"]["sd"] > pr["slope"]["sd_tau0"]


def test_bundled_design_predicts_the_fitted_slope_sd_of_the_bundled_logs():
    """The bundled design with the bench calibration's curves and the bundled logs' tau: the
    predicted slope sd is that the likelihood reports on the bundled logs (0.127)."""
    joint = fitted_of_calibration(CALIBRATION, 5.61, 0.0133)
    raw = {
        "grain_diameters_mm": [0.13, 0.2, 0.33, 0.5, 0.75, 1.0, 1.2],
        "planes": [{"nail_diameter_mm": 2.0, "nail_spacing_mm": s} for s in (14.1421, 7.0711)],
        "runs_per_dataset": 16,
        "runs_by_grain": [{"grain_diameter_mm": g, "runs": 24} for g in (0.13, 0.2)],
    }
    pr = fast(check_design(raw, bench.DEFAULTS, joint))
    assert pr["slope"]["sd"] == pytest.approx(0.127, rel=0.05)


# ------------------------------------------------------------------- fast against checked


def test_checked_replicate_is_the_reported_estimator():
    """A replicate's slope is the one the workflow reports on the same simulated logs
    (analysis.reported: every series' likelihood, then the collapse GLS)."""
    from fakirplane import analysis
    from fakirplane.domain import Entry, build_catalog
    from fakirplane.study.replicates import simulate_replicate

    d = design(runs_per_dataset=4)
    records = design_check.check_replicate(d, 0, 11)
    truth = next(iter(design_check.replicate_truth_of(d, 0, 11).values()))
    datasets = simulate_replicate(truth)[0]
    catalog = build_catalog(Entry(v.id, v.folder, v.metadata) for v in datasets.values())
    _, summary, _ = analysis.reported(catalog, datasets, method="covariance", seed=1)
    slope = records.loc[records["quantity"] == "collapse_slope", "estimate"].iloc[0]
    assert slope == pytest.approx(summary["slope"], rel=1e-12)
    assert set(records["quantity"]) == {"collapse_slope", "theta1_deg", "theta2_deg", "lambda_mm"}


@pytest.mark.slow
def test_fast_answer_agrees_with_200_replicates_of_the_reported_estimator():
    """The predicted slope sd lies in the simulated RMSE's 95 % interval, or within 10 %."""
    d = design()
    records = design_check.check_chunk(d, range(200), 20140110)
    assert (records["error"] == "").all()
    scored = {design_check.quantity_key(r): r for r in design_check.score_check(records)}
    predicted = rows_by_key(fast(d))
    slope = scored[("collapse_slope", None, None, None, "")]
    sd = predicted[("collapse_slope", None, None, None, "")]["sd"]
    assert slope["n_replicates"] == 200
    assert slope["rmse_lo"] <= sd <= slope["rmse_hi"] or abs(sd / slope["rmse"] - 1) < 0.10
    # theta1(Delta) of the fakir plane, both curves: the bound within 25 % of the RMSE.
    for curve in ("start", "stop"):
        key = ("theta1_deg", 0.75, 2.0, 7.0711, curve)
        assert predicted[key]["sd"] / scored[key]["rmse"] == pytest.approx(1.0, abs=0.25)


# -------------------------------------------------------------------- what is not identified


def test_a_tilt_limit_below_theta1_identifies_nothing_and_says_why():
    pr = fast(design(max_tilt_deg=20.0))
    assert not pr["slope"]["identified"] and pr["slope"]["sd"] is None
    for row in pr["parameters"]:
        assert row["sd"] is None and not row["identified"]
        assert row["quantity"] == "collapse_slope" or "tilt limit 20 deg" in row["reason"]


def test_too_few_runs_is_reported_not_given_a_number():
    """0.13 mm beads tilted to 35 deg avalanche about twice a pour: one run leaves too few
    points for the curve's parameters; more runs identify them."""
    one = fast(
        design(
            priors=calibration_priors(0.13),
            grain_diameters_mm=[0.13],
            runs_per_dataset=1,
            max_tilt_deg=35.0,
            planes=[{"nail_diameter_mm": 2.0, "nail_spacing_mm": 14.1421}],
        )
    )
    assert not one["slope"]["identified"]
    bottom = [r for r in one["parameters"] if r["quantity"] == "theta2_deg"]
    assert bottom and all(r["sd"] is None and "too few runs" in r["reason"] for r in bottom)


def test_no_thin_layers_leaves_theta2_and_lambda_unidentified():
    pr = fast(design(h0_over_d=[60, 80], max_tilt_deg=27.0))
    rows = [r for r in pr["parameters"] if r["nail_spacing_mm"] is None and r["grain_diameter_mm"]]
    assert len(rows) == 6
    for r in rows:
        if r["quantity"] in ("theta2_deg", "lambda_mm"):
            assert r["sd"] is None and r["reason"].startswith("no thin layers"), r
        else:
            assert r["sd"] is not None and math.isfinite(r["sd"])


def test_a_design_without_nails_has_no_collapse():
    pr = fast(design(planes=[]))
    assert not pr["slope"]["identified"] and "no plane with nails" in pr["slope"]["reason"]


# ---------------------------------------------------------------------- the plan's answers


def test_runs_for_a_target_are_the_fewest_that_reach_it():
    d = design()
    result = planning.plan(d, 3, target_slope_sd=0.05, target_theta1_sd_deg=0.08, additions=False)
    n = result["targets"]["slope"]["runs_per_dataset"]
    assert result["targets"]["slope"]["reachable"]
    assert fast(d.with_runs(n))["slope"]["sd"] <= 0.05 < fast(d.with_runs(n - 1))["slope"]["sd"]
    n1 = result["targets"]["theta1"]["runs_per_dataset"]
    worst = [fast(d.with_runs(k))["theta1_sd_max_deg"] for k in (n1 - 1, n1)]
    assert worst[1] <= 0.08 < worst[0]


def test_a_slope_target_below_the_floor_is_unreachable_by_runs():
    d = design(priors={**BEADS, "tau": 0.013})
    result = planning.plan(d, 3, target_slope_sd=0.05, additions=False)
    target = result["targets"]["slope"]
    assert not target["reachable"] and target["runs_per_dataset"] is None
    assert "however many runs" in target["reason"]


def test_additions_are_ranked_by_precision_gained_per_run():
    result = planning.plan(design(), 3)
    rows = result["additions"]
    assert {r["kind"] for r in rows} == {"run", "grain", "spacing", "pours"}
    gains = [r["gain_pct_per_run"] for r in rows if r["gain_pct_per_run"] is not None]
    assert gains == sorted(gains, reverse=True)
    run = next(r for r in rows if r["kind"] == "run")
    assert run["runs_added"] == 1 and run["slope_sd"] < result["fast"]["slope"]["sd"]
    pours = next(r for r in rows if r["kind"] == "pours")
    assert pours["runs_added"] == 0 and pours["cost_runs"] > 0  # avalanches, counted as runs
    assert any("OUTSIDE" in n for n in pours["notes"])  # h0/d_g 30 > 20
    names = {r["design"] for r in result["sd_against_runs"]}
    assert "this design" in names and len(names) == 4


def test_priors_far_from_the_data_are_flagged_as_the_forest_calculator_does():
    joint = {
        "groups": [
            {
                "grain_diameter_mm": g,
                "curve": c,
                "theta1_inf_deg": BEADS[c]["theta1_deg"],
                "theta2_deg": BEADS[c]["theta2_deg"],
                "lambda_mm": BEADS[c]["lambda_over_d"] * g,
            }
            for g in (0.5, 0.75)
            for c in ("start", "stop")
        ],
        "slope": 5.5,
        "slope_ci95": [5.2, 5.8],
        "tau": 0.01,
        "tau_ci95": [0.005, 0.02],
    }
    raw = {**SMALL, "grain_diameters_mm": [0.75, 2.0], "priors": "results"}
    result = planning.plan(check_design(raw, bench.DEFAULTS, joint), 3, additions=False)
    assert result["extrapolation"]
    assert (
        "d_g (priors extrapolated in log d_g) = 2.00 is OUTSIDE the fitted grain sizes 0.5-0.75"
        in result["extrapolation_reasons"]
    )
    raw = {**SMALL, "priors": {"collapse_slope": 8.0}}
    result = planning.plan(check_design(raw, bench.DEFAULTS, joint), 3, additions=False)
    assert any(
        "collapse slope prior = 8.00 is OUTSIDE the data's 95 % interval 5.2-5.8" in m
        for m in result["extrapolation_reasons"]
    )
    assert "the predictions rest on the virtual bench's noise model" in result["basis"].lower()


def fitted_joint(grains_mm):
    """A joint fit's summary with the 0.75 mm beads' curves at every grain size."""
    curves = ("start", "stop")
    groups = [
        {
            "grain_diameter_mm": g,
            "curve": c,
            "theta1_inf_deg": BEADS[c]["theta1_deg"],
            "theta2_deg": BEADS[c]["theta2_deg"],
            "lambda_mm": BEADS[c]["lambda_over_d"] * g,
        }
        for g in grains_mm
        for c in curves
    ]
    return {"groups": groups, "slope": 5.5, "slope_ci95": [5.2, 5.8], "tau": 0.01,
            "tau_ci95": [0.005, 0.02]}  # fmt: skip


def test_the_paper_design_is_inside_the_paper_ranges():
    """The bundled design (scenario paper) against the ranges: its 0.13 mm beads on 2 mm nails
    are D/d_g = 15.4, which the paper's rounded "<~ 15" covers; nothing is an extrapolation."""
    config = yaml.safe_load(
        (Path(__file__).resolve().parents[1] / "config/config.yaml").read_text()
    )
    paper = config["planning"]["scenarios"]["paper"]
    fitted = fitted_joint(paper["grain_diameters_mm"])
    limits = planning.design_limits(check_design(paper, bench.DEFAULTS, fitted))
    assert [c["message"] for c in limits if not c["inside"]] == []
    messages = [c["message"] for c in limits]
    finest = "D/d_g (d_g = 0.13 mm, D = 2 mm, Delta = 7.07 mm) = 15.4"
    assert f"{finest} is inside the paper's range 1.5-15.4" in messages
    assert not any("extrapolated" in m for m in messages)


def test_a_grain_size_beyond_the_one_fitted_is_called_extrapolated():
    raw = {**SMALL, "grain_diameters_mm": [0.6, 1.2], "priors": "results"}
    limits = planning.design_limits(check_design(raw, bench.DEFAULTS, fitted_joint([0.6])))
    grains = {c["value"]: c["message"] for c in limits if c["quantity"] == "grain_diameter_mm"}
    assert grains == {
        0.6: "d_g (priors interpolated in log d_g) = 0.600 is inside the fitted grain sizes 0.6",
        1.2: "d_g (priors extrapolated in log d_g) = 1.20 is OUTSIDE the fitted grain sizes 0.6",
    }


def test_priors_are_interpolated_in_log_grain_size():
    joint = {
        "groups": [
            {
                "grain_diameter_mm": g,
                "curve": c,
                "theta1_inf_deg": t,
                "theta2_deg": 50.0,
                "lambda_mm": g,
            }
            for g, t in ((0.5, 20.0), (2.0, 30.0))
            for c in ("start", "stop")
        ],
        "slope": 5.5,
    }
    priors = priors_from_fitted(joint)
    assert priors.curves_at(1.0)["start"]["theta1_deg"] == pytest.approx(25.0)
    assert priors.curves_at(1.0)["stop"]["lambda_mm"] == pytest.approx(1.0)


def test_bad_designs_name_every_problem():
    with pytest.raises(InputError) as err:
        check_design(
            {
                "grain_diameters_mm": [0],
                "runs_per_dataset": 0,
                "planes": [{"nail_diameter_mm": 3, "nail_spacing_mm": 2}],
                "colour": 1,
            },
            bench.DEFAULTS,
            None,
        )
    text = err.value.render()
    for words in (
        "grain diameters",
        "runs_per_dataset",
        "plane 1",
        "unknown key 'colour'",
        "and there are none",
    ):
        assert words in text


def test_the_plan_is_the_same_bytes_twice():
    from fakirplane.report.planning_text import result_to_json

    a = result_to_json(planning.plan(design(), 5))
    assert a == result_to_json(planning.plan(design(), 5))
    assert '"seconds' not in a


# ----------------------------------------------------------------------------- command line

DIRECT = (
    "--theta1-start-deg 25.4 --theta2-start-deg 46.9 --lambda-start-over-d 0.947 "
    "--theta1-stop-deg 22.7 --theta2-stop-deg 46.3 --lambda-stop-over-d 1.053 "
    "--collapse-slope 5.5"
).split()


def cli(*args, cwd):
    return subprocess.run(
        [sys.executable, "-m", "fakirplane", "plan", *args],
        capture_output=True,
        text=True,
        cwd=cwd,
        timeout=300,
    )


# One grain size on the plane without nails and one fakir plane, 4 runs, the priors typed out.
ONE_GRAIN = ["--grain-diameters-mm", "0.75", "--plane", "2", "7.0711", "--runs", "4", *DIRECT]


def test_cli_plans_checks_and_writes_its_figure_and_table(tmp_path):
    args = [
        *ONE_GRAIN,
        "--target-slope-sd",
        "0.1",
        "--check",
        "2",
        "--figure",
        str(tmp_path / "p.png"),
        "--csv",
        str(tmp_path / "p.csv"),
    ]
    out = cli(*args, cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    for words in (
        "Fast answer",
        "Checked answer (2 replicates",
        "runs per dataset",
        "Single additions, ranked",
        "rest on the virtual bench's noise model",
    ):
        assert words in out.stdout
    assert (tmp_path / "p.png").read_bytes()[:4] == b"\x89PNG"
    assert "predicted_sd" in (tmp_path / "p.csv").read_text().splitlines()[0]
    data = json.loads(cli(*args[:-4], "--json", cwd=tmp_path).stdout)
    assert data["checked"]["n_replicates"] == 2 and data["fast"]["slope"]["identified"]


def _stderr_on_a_terminal(command, cwd) -> tuple[int, str, str]:
    """Run with stderr on a pseudo-terminal of 100 columns (stdout a pipe): exit code, stdout,
    stderr."""
    leader, follower = pty.openpty()
    fcntl.ioctl(follower, termios.TIOCSWINSZ, struct.pack("HHHH", 30, 100, 0, 0))
    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=follower, cwd=cwd)
    os.close(follower)
    chunks = []
    while True:
        try:
            data = os.read(leader, 4096)
        except OSError:  # the follower side closed: the process is done writing
            break
        if not data:
            break
        chunks.append(data)
    stdout = process.stdout.read().decode()
    process.wait(timeout=300)
    os.close(leader)
    return process.returncode, stdout, b"".join(chunks).decode(errors="replace")


def test_plan_check_shows_progress_on_a_terminal_and_none_on_a_pipe(tmp_path):
    command = [sys.executable, "-m", "fakirplane", "plan", *ONE_GRAIN, "--check", "2"]
    command += ["--jobs", "2"]
    code, stdout, stderr = _stderr_on_a_terminal(command, tmp_path)
    assert code == 0, stderr
    assert "2 checked replicates, about" in stderr and "--check 0" in stderr
    assert "2/2" in stderr and ("replicate/s" in stderr or "s/replicate" in stderr)
    assert "Checked answer (2 replicates" in stdout
    piped = subprocess.run(command, capture_output=True, text=True, cwd=tmp_path, timeout=300)
    assert piped.returncode == 0, piped.stderr
    assert "2/2" not in piped.stderr and "\r" not in piped.stderr
    assert "2 checked replicates, about" in piped.stderr  # the announcement stays
    quiet = subprocess.run(
        [*command, "--quiet"], capture_output=True, text=True, cwd=tmp_path, timeout=300
    )
    assert quiet.returncode == 0 and quiet.stderr == ""
    assert quiet.stdout.split("Wall time")[0] == piped.stdout.split("Wall time")[0]


def test_cli_reads_a_scenario_of_the_config_and_its_seed(tmp_path):
    config = {"planning": {"seed": 7, "scenarios": {"small": {**SMALL, "check_replicates": 0}}}}
    (tmp_path / "c.yaml").write_text(yaml.safe_dump(config))
    out = cli("--scenario", "small", "--config", "c.yaml", "--json", cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    assert data["seed"] == 7 and data["design"]["runs_per_dataset"] == 8
    assert data["design"]["source"] == "c.yaml (planning.scenarios.small)"
    assert data["fast"]["slope"]["sd"] == pytest.approx(fast(design(), seed=7)["slope"]["sd"])
    more = cli("--scenario", "small", "--config", "c.yaml", "--runs", "9", cwd=tmp_path)
    assert "Scenario: c.yaml (planning.scenarios.small), with the command line's options" in (
        more.stdout
    )
    missing = cli("--scenario", "large", "--config", "c.yaml", cwd=tmp_path)
    assert missing.returncode == 2 and "use one of: small" in missing.stderr


@pytest.mark.parametrize(
    ("args", "words"),
    [
        (["--grain-diameters-mm", "0.75", "--runs", "8"], "and there are none"),
        (["--runs", "8", *DIRECT], "--grain-diameters-mm"),
        (["--grain-diameters-mm", "0.75", "--runs", "8", "--plane", "7", "2", *DIRECT], "--plane"),
        (["--grain-diameters-mm", "0.75", "--runs", "8", "--tau", "-1", *DIRECT], "--tau"),
    ],
)
def test_cli_bad_input_exits_2_without_traceback(tmp_path, args, words):
    out = cli(*args, cwd=tmp_path)
    assert out.returncode == 2
    assert words in out.stderr and "Traceback" not in out.stderr and out.stdout == ""


# ------------------------------------------------------------------------------- workflow

QUICK = {
    "planning": {
        "scenarios": {
            "quick": {
                "description": "one grain size, the plane without nails and one fakir plane",
                "grain_diameters_mm": [0.75],
                "planes": [{"nail_diameter_mm": 2.0, "nail_spacing_mm": 7.0711}],
                "runs_per_dataset": 4,
                "priors": {"tau": 0.0},
                "target_slope_sd": 0.1,
                "check_replicates": 2,
            }
        }
    }
}


@pytest.mark.e2e
def test_workflow_writes_a_scenarios_plan_with_its_checked_replicates(small_build, tmp_path):
    """The small configuration's fits give the priors; one chunk job checks 2 replicates; the
    plan job writes the JSON, the precision table and the figure. From the finished small
    build, those two jobs are all that runs."""
    from conftest import SMALL_RUN, copy_of_build, run_snakemake
    from test_workflow import planned_jobs

    work = copy_of_build(small_build, tmp_path / "w")
    extra = tmp_path / "quick.yaml"
    extra.write_text(yaml.safe_dump(QUICK))
    target = "results/planning/quick.json"
    plan = run_snakemake(
        work, *SMALL_RUN, target, "--configfile", str(extra), "--dry-run", "--quiet", "rules"
    )
    assert plan.returncode == 0, plan.stderr[-3000:]
    assert planned_jobs(plan.stdout) == {"planning_check": 1, "plan": 1}, plan.stdout
    proc = run_snakemake(work, *SMALL_RUN, target, "--configfile", str(extra))
    assert proc.returncode == 0, proc.stderr[-3000:]
    out = work / ".test/results/planning"
    result = json.loads((out / "quick.json").read_text())
    assert result["checked"]["n_replicates"] == 2
    assert result["priors"]["source"].startswith("results/priors.json")
    assert result["targets"]["slope"]["reachable"]
    header = (out / "quick.csv").read_text().splitlines()[0].split(",")
    assert header == list(PLANNING_PRECISION.columns)
    assert (out / "quick.pdf").read_bytes()[:4] == b"%PDF"
    again = run_snakemake(work, *SMALL_RUN, target, "--configfile", str(extra), "--dry-run")
    assert "Nothing to be done" in again.stdout + again.stderr


def test_the_plan_says_when_its_answer_assumes_tau_zero():
    groups = [
        {
            "grain_diameter_mm": 0.6,
            "curve": c,
            "theta1_inf_deg": 24.0,
            "theta2_deg": 50.0,
            "lambda_mm": 0.6,
        }
        for c in ("start", "stop")
    ]
    one_plane = {"groups": groups, "slope": 5.5, "tau": 0.0}
    one_plane.update(n_planes=1, scatter_estimated=False)
    fitted = priors_from_fitted(one_plane)
    assert "unknown (1 plane, fewer than 3)" in fitted.describe()["tau_caveat"]
    enough = priors_from_fitted({**one_plane, "n_planes": 14, "scatter_estimated": True})
    assert "tau_caveat" not in enough.describe()
    # A tau given directly is a stated prior; priors given without one assume tau = 0.
    stated = design(priors={**BEADS, "tau": 0.01}).priors
    assert stated.tau_caveat is None
    unstated = design(priors={k: v for k, v in BEADS.items() if k != "tau"}).priors
    assert "assumes tau = 0" in unstated.tau_caveat
    over_fit = check_design({**SMALL, "priors": {"collapse_slope": 5.0}}, bench.DEFAULTS, one_plane)
    assert over_fit.priors.tau_caveat == fitted.tau_caveat


# ---------------------------------------------------------------- the datasets' own design


def newcomer_tables(sd_start=0.45, sd_stop=0.35):
    """The fits and points of a design that is not the paper's: d_g = 0.6 mm (16 runs) and
    1.1 mm (8 runs), each on the plane without nails and on D = 2 mm nails at 10 mm."""
    import pandas as pd

    fits, points = [], []
    for grain, runs in ((0.6, 16), (1.1, 8)):
        for plane, (d, s) in (("bottom", (None, None)), ("D2_S10", (2.0, 10.0))):
            dataset = f"dg{grain:g}_{plane}"
            for curve, sd in (("start", sd_start), ("stop", sd_stop)):
                fits.append(
                    {"dataset": dataset, "curve": curve, "grain_diameter_mm": grain,
                     "nail_diameter_mm": d, "nail_spacing_mm": s, "n_runs": runs,
                     "residual_sd_deg": sd, "tilt_limit_deg": 42.0}
                )  # fmt: skip
            for run in range(1, runs + 1):
                poured = 5.0 + run  # h0/d_g 6 ... 5 + runs
                for k, h in enumerate((poured, poured / 2, poured / 4)):
                    points.append({"dataset": dataset, "run": run, "avalanche": k + 1,
                                   "curve": "start", "h_over_d": h})  # fmt: skip
                    points.append({"dataset": dataset, "run": run, "avalanche": k + 1,
                                   "curve": "stop", "h_over_d": h / 2})  # fmt: skip
    return pd.DataFrame(fits), pd.DataFrame(points)


def test_the_scenario_derived_from_the_data_is_the_datasets_own_design():
    from fakirplane.report.planning_text import format_text
    from fakirplane.study.design_from_data import DERIVED_SOURCE, scenario_from_data

    fits, points = newcomer_tables()
    scenario = scenario_from_data(fits, points, angle_resolution_deg=0.1)
    assert scenario["grain_diameters_mm"] == [0.6, 1.1]
    assert scenario["planes"] == [{"nail_diameter_mm": 2.0, "nail_spacing_mm": 10.0}]
    # 16 and 8 runs: as many datasets of each, the larger is the design's, the other a grain's
    assert scenario["runs_per_dataset"] == 16
    assert scenario["runs_by_grain"] == [{"grain_diameter_mm": 1.1, "runs": 8}]
    # the pours are the runs' thickest start points: 6 ... 21 grains
    assert scenario["h0_over_d"] == [6.0, 21.0]
    assert scenario["max_tilt_deg"] == 42.0
    # the fits' angle scatter, the reading's 0.1^2/12 taken out
    assert scenario["trigger_sd_deg"] == pytest.approx(math.sqrt(0.45**2 - 0.01 / 12), abs=1e-3)
    assert scenario["stop_sd_deg"] == pytest.approx(math.sqrt(0.35**2 - 0.01 / 12), abs=1e-3)
    d = check_design(scenario, bench.DEFAULTS, fitted_joint([0.6, 1.1]), DERIVED_SOURCE)
    assert d.setup["trigger_sd_deg"] == scenario["trigger_sd_deg"]
    assert d.runs_of(1.1) == 8 and d.runs_of(0.6) == 16
    result = planning.plan(d, 3, None, None, None)
    assert result["design"]["source"] == DERIVED_SOURCE
    assert [x["dataset"] for x in result["datasets"]] == [
        "d_g = 0.6 mm, no nails",
        "d_g = 0.6 mm, D = 2 mm, Delta = 10 mm",
        "d_g = 1.1 mm, no nails",
        "d_g = 1.1 mm, D = 2 mm, Delta = 10 mm",
    ]
    text = format_text(result)
    assert f"Scenario: {DERIVED_SOURCE}" in text
    assert "a trigger scatter of 0.449 deg (start)" in text
    assert "2 grain sizes, d_g = 0.6, 1.1 mm" in text


def test_fits_without_runs_give_no_derived_scenario_and_say_why():
    from fakirplane.study.design_from_data import scenario_from_data

    fits, points = newcomer_tables()
    with pytest.raises(InputError) as error:
        scenario_from_data(fits.assign(n_runs=np.nan), points, angle_resolution_deg=0.1)
    text = error.value.render()
    assert "results/tables/fits.csv" in text and "no dataset has its number of runs" in text


def test_a_noisier_bench_in_the_fits_predicts_a_less_precise_slope():
    """The measured scatter is used: the same design with twice the angle scatter in its fits
    predicts a larger sd of the collapse slope."""
    from fakirplane.study.design_from_data import scenario_from_data

    sds = []
    for factor in (1.0, 2.0):
        fits, points = newcomer_tables(0.4 * factor, 0.3 * factor)
        scenario = scenario_from_data(fits, points, angle_resolution_deg=0.1)
        # the planes on the line (tau = 0): the slope's sd is the fits' own
        joint = {**fitted_joint([0.6, 1.1]), "tau": 0.0}
        d = check_design(scenario, bench.DEFAULTS, joint)
        sds.append(fast(d)["slope"]["sd"])
    assert sds[1] > 1.5 * sds[0], sds


@pytest.mark.slow
def test_the_derived_designs_fast_answer_agrees_with_its_checked_replicates():
    """The datasets' own design (d_g = 0.6 mm with 16 runs and 1.1 mm with 8, each without
    nails and on one fakir plane, the fits' angle scatter) checked as the workflow checks it:
    the predicted slope sd inside the RMSE's 95 % interval of 60 replicates of the reported
    estimator, or within 15 % of it, and the plan sets the two side by side."""
    from fakirplane.study.design_from_data import DERIVED_SOURCE, scenario_from_data

    fits, points = newcomer_tables()
    scenario = scenario_from_data(fits, points, angle_resolution_deg=0.1)
    joint = {**fitted_joint([0.6, 1.1]), "tau": 0.0}  # the planes on the line: a fit's own sd
    d = check_design(scenario, bench.DEFAULTS, joint, DERIVED_SOURCE)
    records = design_check.check_chunk(d, range(60), 20140110)
    assert (records["error"] == "").all()
    result = planning.plan(d, 20140110, None, None, records, additions=False)
    (slope,) = result["checked"]["slope"]
    assert slope["n_replicates"] == 60 and slope["runs_per_dataset"] == 16
    sd = result["fast"]["slope"]["sd"]
    assert slope["predicted_sd"] == pytest.approx(sd, rel=1e-12)
    inside = slope["rmse_lo"] <= sd <= slope["rmse_hi"]
    assert inside or abs(sd / slope["rmse"] - 1) < 0.15, slope
    assert slope["coverage95_lo"] <= 0.95 <= slope["coverage95_hi"], slope


@pytest.mark.e2e
def test_workflow_plans_and_checks_the_datasets_own_design_where_the_config_names_no_scenario(
    small_build, tmp_path
):
    """The small configuration without planning.scenarios: one plan, "data", whose design is
    the three datasets' own (one grain size, two fakir planes, 16 runs), read from the fits and
    points by a checkpoint, which says so; its fast answer checked by 4 replicates in two chunk
    jobs at the derived runs per dataset. From the finished small build, the checkpoint and
    what follows it are all that is planned."""
    from conftest import SMALL_RUN, copy_of_build, run_snakemake
    from test_workflow import planned_jobs

    from fakirplane.study.design_from_data import DERIVED_SOURCE

    work = copy_of_build(small_build, tmp_path / "w")
    config_file = work / ".test/config/config.yaml"
    config = yaml.safe_load(config_file.read_text())
    del config["planning"]["scenarios"]
    config["planning"].update(data_check_replicates=4, chunk_size=2)
    config_file.write_text(yaml.safe_dump(config, sort_keys=False))
    plan = run_snakemake(work, *SMALL_RUN, "planning", "--dry-run", "--quiet", "rules")
    assert plan.returncode == 0, plan.stderr[-3000:]
    # the chunk jobs join the plan once the checkpoint has derived the design
    assert planned_jobs(plan.stdout) == {"planning_scenario": 1, "plan": 1, "planning": 1}, (
        plan.stdout
    )
    proc = run_snakemake(work, *SMALL_RUN, "planning")
    assert proc.returncode == 0, proc.stderr[-3000:]
    out = work / ".test/results/planning"
    assert sorted(p.name for p in out.iterdir()) == [
        "checks", "data.csv", "data.json", "data.pdf", "scenarios",
    ]  # fmt: skip
    chunks = sorted(p.relative_to(out).as_posix() for p in (out / "checks").rglob("*.csv"))
    assert chunks == ["checks/data/runs16/chunk0.csv", "checks/data/runs16/chunk1.csv"]
    scenario = json.loads((out / "scenarios/data.json").read_text())
    assert scenario["check_replicates"] == 4 and scenario["runs_per_dataset"] == 16
    result = json.loads((out / "data.json").read_text())
    d = result["design"]
    assert d["source"] == DERIVED_SOURCE
    assert d["grain_diameters_mm"] == [0.75]
    assert [p["nail_spacing_mm"] for p in d["planes"]] == [14.1421, 7.0711]
    assert d["runs_per_dataset"] == 16 and d["runs_by_grain"] == []
    # the bench poured h0/d_g between 4 and 20: the thickest start points of the runs
    lo, hi = d["h0_over_d"]
    assert 4.0 <= lo < 5.0 and 19.0 < hi <= 20.0, d["h0_over_d"]
    # the bench that wrote the logs scatters starts by 0.4 deg and stops by 0.3 deg
    assert d["trigger_sd_deg"] == pytest.approx(0.4, abs=0.05)
    assert d["stop_sd_deg"] == pytest.approx(0.3, abs=0.05)
    # the checked answer beside the fast one, at the design's 16 runs per dataset
    checked = result["checked"]
    assert checked["n_replicates"] == 4 and checked["n_failed"] == 0
    (slope,) = checked["slope"]
    assert slope["runs_per_dataset"] == 16 and slope["n_replicates"] == 4
    assert slope["predicted_sd"] == pytest.approx(result["fast"]["slope"]["sd"], rel=1e-9)
    assert slope["rmse"] > 0
    again = run_snakemake(work, *SMALL_RUN, "planning", "--dry-run")
    assert "Nothing to be done" in again.stdout + again.stderr
