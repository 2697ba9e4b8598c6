"""End-to-end: the real snakemake command on the bundled data and on modified copies."""

from __future__ import annotations

import json
import re
import shutil

import numpy as np
import pandas as pd
import pytest
import yaml
from conftest import REPO, SMALL_RUN, copy_of_build, copy_repo, run_snakemake

pytestmark = pytest.mark.e2e


def planned_jobs(stdout: str) -> dict[str, int]:
    """Job counts from the table a dry run prints ("job  count" rows)."""
    counts = {}
    in_table = False
    for line in stdout.splitlines():
        if re.match(r"^job\s+count", line.strip()):
            in_table = True
            continue
        if in_table:
            match = re.match(r"^(\S+)\s+(\d+)$", line.strip())
            if match and match.group(1) != "total":
                counts[match.group(1)] = int(match.group(2))
            elif line.strip().startswith("total"):
                break
    return counts


def test_figure_target_runs_only_what_it_needs(tmp_path):
    work = copy_repo(tmp_path / "w")
    proc = run_snakemake(work, "results/figures/fig4.pdf", "--dry-run", "--quiet", "rules")
    assert proc.returncode == 0, proc.stderr
    jobs = planned_jobs(proc.stdout)
    n_075 = sum(1 for d in (work / "raw_data").iterdir() if d.name.startswith("dg0.75"))
    assert n_075 == 3
    # The three datasets of one grain size are one series: one job, then the figure.
    assert jobs == {"fits": 1, "figure": 1}, proc.stdout


def test_full_build_validates_and_rerun_is_noop(built_repo):
    validation = pd.read_csv(built_repo / "results/validation.csv")
    failed = validation[~validation["pass"]]
    assert failed.empty, failed.to_string()
    assert len(validation) >= 25
    fits = pd.read_csv(built_repo / "results/tables/fits.csv")
    assert len(fits) == 2 * len(list((built_repo / "raw_data").glob("*/dataset.yaml")))
    collapse = json.loads((built_repo / "results/collapse.json").read_text())
    assert 4.9 <= collapse["slope"] <= 6.1
    for ext in ("pdf", "png", "csv"):
        for n in range(1, 7):
            assert (built_repo / f"results/figures/fig{n}.{ext}").stat().st_size > 0
    proc = run_snakemake(built_repo, "--dry-run")
    assert proc.returncode == 0, proc.stderr
    assert "Nothing to be done" in proc.stdout + proc.stderr


def test_bad_config_key_is_one_clear_message(tmp_path):
    work = copy_repo(tmp_path / "w")
    proc = run_snakemake(work, "--dry-run", "--config", "law=parabolic")
    assert proc.returncode != 0
    text = proc.stdout + proc.stderr
    assert "'parabolic' is not one of ['hyperbolic', 'exponential']" in text
    assert "Traceback" not in text


def test_misspelt_config_keys_are_named_with_the_closest_valid_ones(tmp_path):
    """A misspelt key, at the top or nested, is a few lines naming it and the key meant, not the
    validator's dump of the schema; nothing is built."""
    work = copy_repo(tmp_path / "w")
    config = work / "config/config.yaml"
    text = config.read_text(encoding="utf-8")
    config.write_text(text.replace("\nlaw:", "\nlaww:", 1), encoding="utf-8")
    proc = run_snakemake(work, "--dry-run")
    output = (proc.stdout + proc.stderr).strip()
    assert proc.returncode == 1
    assert len(output.splitlines()) <= 5, output
    assert "unknown config key 'laww'" in output and "did you mean 'law'?" in output
    assert "Traceback" not in output and "Building DAG" not in output
    config.write_text(text, encoding="utf-8")
    proc = run_snakemake(work, "--dry-run", "--config", "forest={reference_grain_diametr_mm: 0.75}")
    output = proc.stdout + proc.stderr
    assert proc.returncode == 1 and len(output.strip().splitlines()) <= 5, output
    assert "'forest.reference_grain_diametr_mm'" in output
    assert "did you mean 'forest.reference_grain_diameter_mm'?" in output
    assert not (work / "results/series").exists()


def planned_series(work, *targets: str) -> set[str]:
    """The series whose fits job a dry run of the targets plans."""
    proc = run_snakemake(work, *targets, "--dry-run")
    assert proc.returncode == 0, proc.stderr[-3000:]
    return set(re.findall(r"wildcards: series=(\S+)", proc.stdout))


def test_perturbed_dataset_fails_validation(built_repo, tmp_path):
    """A perturbed log of a built project: only its series is refitted, and validation fails
    naming the quantity (no validation table left); with validate=false the table says so."""
    work = copy_of_build(built_repo, tmp_path / "w")
    events = work / "raw_data" / "dg0.75_bottom" / "avalanches.csv"
    table = pd.read_csv(events)
    avalanche = table["event"] == "avalanche"
    # Tilt every avalanche 3 degrees later: theta1 at d_g = 0.75 mm moves far out of tolerance.
    table.loc[avalanche, "angle_deg"] = (table.loc[avalanche, "angle_deg"] + 3.0).round(1)
    table.to_csv(events, index=False, lineterminator="\n")
    assert planned_series(work, "results/validation.csv") == {"dg0.75"}
    proc = run_snakemake(work, "results/validation.csv")
    assert proc.returncode != 0
    assert "theta1_start_dg0.75" in proc.stdout + proc.stderr
    assert not (work / "results/validation.csv").exists()
    proc = run_snakemake(work, "results/validation.csv", "--config", "validate=false")
    assert proc.returncode == 0, proc.stderr
    validation = pd.read_csv(work / "results/validation.csv")
    assert not validation.set_index("quantity").loc["theta1_start_dg0.75", "pass"]


def test_new_datasets_are_picked_up_without_edit(built_repo, tmp_path):
    """Four logs of a new grain size (one on a new nail spacing) dropped into a built project:
    the build fits that series alone and the collapse and Fig. 6 take it in."""
    from fakirplane import bench

    work = copy_of_build(built_repo, tmp_path / "w")
    paper = yaml.safe_load((work / "config/bench/paper.yaml").read_text())
    planes = dict(paper["planes"])
    planes["D2_S10"] = {"nail_diameter_mm": 2.0, "nail_spacing_mm": 10.0}
    new_grain = {
        "grain_diameter_mm": 0.6,
        "start": {"theta1_deg": 24.0, "theta2_deg": 50.0, "lambda_mm": 0.6},
        "stop": {"theta1_deg": 22.0, "theta2_deg": 49.0, "lambda_mm": 0.6},
        "fakir": {
            label: {
                "delta_tan_theta1": {
                    "start": 5.5 * 2.0 * 0.6 / g["nail_spacing_mm"] ** 2,
                    "stop": 5.5 * 2.0 * 0.6 / g["nail_spacing_mm"] ** 2,
                }
            }
            for label, g in planes.items()
            if g.get("nail_spacing_mm")
        },
    }
    config = {"seed": 7, "defaults": paper["defaults"], "planes": planes, "grains": [new_grain]}
    added = []
    for dataset_id, params, seed in bench.expand_config(config):
        metadata, events, truth = bench.simulate_dataset(params, seed)
        bench.write_dataset(work / "raw_data" / dataset_id, metadata, events, truth)
        added.append(dataset_id)
    assert len(added) == 4
    targets = ("results/collapse.json", "results/figures/fig6.pdf", "--config", "validate=false")
    assert planned_series(work, *targets) == {"dg0.6"}
    proc = run_snakemake(work, *targets)
    assert proc.returncode == 0, proc.stderr[-4000:]
    fits = pd.read_csv(work / "results/tables/fits.csv")
    assert set(added) <= set(fits["dataset"])
    collapse = json.loads((work / "results/collapse.json").read_text())
    spacings = {round(s["nail_spacing_mm"], 3) for s in collapse["per_spacing"]}
    assert len(spacings) == 3
    fig6 = pd.read_csv(work / "results/figures/fig6.csv")
    assert fig6["dataset"].isin(added).any()
    shutil.rmtree(work)


def test_report_holds_every_figure_and_table(built_repo, tmp_path):
    # Written outside the shared build, whose results other tests compare file by file.
    report = tmp_path / "report.html"
    proc = run_snakemake(built_repo, "--report", str(report))
    assert proc.returncode == 0, proc.stderr[-3000:]
    html = report.read_text(encoding="utf-8", errors="replace")
    for name in [f"fig{n}.pdf" for n in range(1, 9)] + [
        "fits.csv",
        "collapse.json",
        "validation.csv",
        "model_comparison.csv",
        "manuscript.pdf",
    ]:
        assert name in html, name
    for category in ("Figures", "Tables", "Validation", "Model"):
        assert category in html, category


def test_duplicates_are_pooled_only_when_asked(tmp_path):
    work = copy_repo(tmp_path / "w")
    shutil.copytree(work / "raw_data/dg0.75_bottom", work / "raw_data/dg0.75_bottom_repeat")
    selection = "include=[dg0.75_bottom,dg0.75_bottom_repeat]"
    proc = run_snakemake(work, "results/tables/fits.csv", "--config", selection)
    assert proc.returncode != 0
    text = proc.stdout + proc.stderr
    assert "2 datasets share grain_diameter_mm=0.75" in text and "pool_duplicates" in text
    proc = run_snakemake(
        work, "results/tables/fits.csv", "--config", selection, "pool_duplicates=true"
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    fits = pd.read_csv(work / "results/tables/fits.csv")
    assert list(fits["dataset"].unique()) == ["dg0.75_bottom+dg0.75_bottom_repeat"]
    from fakirplane.io.logs import load_dataset
    from fakirplane.science.thickness.weighings import thickness_points

    single = thickness_points(load_dataset(work / "raw_data/dg0.75_bottom"))
    for curve in ("start", "stop"):
        row = fits[fits["curve"] == curve].iloc[0]
        assert row["n_points"] == 2 * int((single["curve"] == curve).sum())
        assert row["n_runs"] == 2 * single["run"].nunique()


def test_manuscript_has_its_pages_figures_tables_and_numbers(built_repo):
    import subprocess

    pdf = built_repo / "results/manuscript/manuscript.pdf"
    if shutil.which("pdftotext") is None or shutil.which("pdfinfo") is None:
        pytest.skip("poppler-utils (pdftotext, pdfinfo) not installed; .ci/run installs them")
    assert pdf.exists(), "the manuscript was not built: is TeX installed? (.ci/run installs it)"
    info = subprocess.run(["pdfinfo", str(pdf)], capture_output=True, text=True, check=True)
    pages = int(re.search(r"^Pages:\s+(\d+)", info.stdout, flags=re.MULTILINE).group(1))
    assert 8 <= pages <= 20, pages
    text = subprocess.run(
        ["pdftotext", "-layout", str(pdf), "-"], capture_output=True, text=True, check=True
    ).stdout
    captions = set(re.findall(r"^\s*(Figure \d+|Table \d+):", text, flags=re.MULTILINE))
    assert {f"Figure {n}" for n in range(1, 9)} <= captions, sorted(captions)
    assert {f"Table {n}" for n in range(1, 5)} <= captions, sorted(captions)
    # The numbers in the text are the generated ones, not typed: the collapse slope and its CI.
    collapse = json.loads((built_repo / "results/collapse.json").read_text())
    lo, hi = collapse["slope_ci95"]
    assert f"{collapse['slope']:.2f} [{lo:.2f}, {hi:.2f}]" in text
    paper = json.loads((built_repo / "results/collapse_two_stage.json").read_text())
    lo, hi = paper["slope_ci95"]
    assert f"{paper['slope']:.2f} [{lo:.2f}, {hi:.2f}]" in text  # the paper's procedure
    assert "synthetic" in text.lower()
    assert "??" not in text, "an unresolved reference"


def test_the_manuscript_quotes_the_committed_estimator_study(built_repo):
    """The study's numbers come from the committed table, read as it is (never "--")."""
    table = pd.read_csv(REPO / "results/benchmarks/collapse_estimators.csv")
    row = table[
        (table["design"] == "small_shared")
        & (table["parameter"] == "collapse_slope")
        & table["reported"]
    ].iloc[0]
    macros = (built_repo / "results/tex/macros.tex").read_text()
    coverage = f"{row['coverage95']:.2f}"
    counts = table.loc[table["parameter"] == "collapse_slope", "n_replicates"]
    n, n_max = f"{counts.min():.0f}", f"{counts.max():.0f}"
    assert (
        "\\newcommand{\\LikelihoodCollapseSlopeCoverageNineFiveSmallShared}{" + coverage + "}"
        in macros
    )
    replicates = n if n == n_max else f"{n} to {n_max}"
    assert "\\newcommand{\\EstimatorsReplicates}{" + replicates + "}" in macros
    # The generated tables of the study, from the same committed rows.
    assert (
        "small shared & reported &" in (built_repo / "results/tex/estimators_table.tex").read_text()
    )


def test_provenance_maps_each_result_to_its_raw_inputs(built_repo):
    import hashlib

    record = json.loads((built_repo / "results/provenance.json").read_text())
    assert len(record["code"]["source_sha256"]) == 64
    assert record["config"]["law"] == "hyperbolic"
    outputs = record["outputs"]
    for name, entry in outputs.items():
        own = hashlib.sha256((built_repo / name).read_bytes()).hexdigest()
        assert entry["sha256"] == own, name
        for path, digest in entry["inputs"].items():
            assert hashlib.sha256((built_repo / path).read_bytes()).hexdigest() == digest, path
    fig4_inputs = set(outputs["results/figures/fig4.csv"]["inputs"])
    assert fig4_inputs and all("/dg0.75_" in p for p in fig4_inputs)
    every_raw = {
        str(p.relative_to(built_repo))
        for p in (built_repo / "raw_data").glob("*/*.*")
        if p.name in ("dataset.yaml", "avalanches.csv")
    }
    assert set(outputs["results/collapse.json"]["inputs"]) == every_raw


def test_default_target_of_a_fresh_clone_never_runs_the_study(tmp_path):
    from conftest import fresh_clone, snakemake, workflow_env

    clone = fresh_clone(tmp_path / "clone")
    proc = snakemake(
        "--cores", "2", "--dry-run", "--quiet", "rules", cwd=clone, env=workflow_env(clone)
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    jobs = planned_jobs(proc.stdout)
    assert "fits_table" in jobs or "fits" in jobs, proc.stdout
    assert not {"study_chunk", "study_gather", "study"} & set(jobs), jobs


@pytest.mark.slow
def test_paper_build_of_a_fresh_clone_leaves_the_repository_untouched(built_repo):
    """The shared build is `make paper`'s command in a fresh clone: it writes only what git
    ignores, and never runs the study."""
    import subprocess

    from conftest import BUILD_OUTPUT

    status = subprocess.run(
        ["git", "status", "--porcelain", "--untracked-files=all"],
        cwd=built_repo,
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    assert status == "", status
    assert (built_repo / "results/tables/fits.csv").is_file()
    output = (built_repo.parent / BUILD_OUTPUT).read_text(encoding="utf-8")
    assert "steps (100%) done" in output and "study_chunk" not in output


def test_make_paper_prints_the_step_counter_and_one_line_per_job(built_repo):
    """`make paper` (its Snakemake options, PAPER_OPTIONS, are the Makefile's) prints at most 60
    lines: no job's list of inputs, and "N of M steps" for every step, with the job's rule."""
    from conftest import BUILD_OUTPUT, PAPER_OPTIONS

    makefile = (REPO / "Makefile").read_text(encoding="utf-8")
    assert re.search(r"^paper:.*\n\t\$\(SNAKE\) " + " ".join(PAPER_OPTIONS) + "$", makefile, re.M)
    # Snakemake loads profiles/default by itself, as the workflow profile: named again with
    # --profile it is loaded, and announced, twice
    snake = re.search(r"^SNAKE\s*:=(.*)$", makefile, re.M).group(1)
    assert "--profile" not in snake, snake
    output = (built_repo.parent / BUILD_OUTPUT).read_text(encoding="utf-8")
    lines = output.splitlines()
    announced = [line for line in lines if "profile" in line]
    assert len(announced) == 1 and "workflow specific profile profiles/default" in announced[0]
    assert len(lines) <= 60 - 1, output  # make prints its command line too
    assert not [line for line in lines if "input:" in line or "src/fakirplane/" in line]
    steps = re.findall(r"^(\d+) of (\d+) steps \(\d+%\) done: (\w+)", output, re.M)
    total = int(steps[-1][1])
    assert [int(done) for done, _, _ in steps] == list(range(1, total + 1)), output
    assert {"fits", "collapse", "figure", "validate"} <= {rule for _, _, rule in steps}
    assert re.search(rf"^{total} jobs: figure \d+, fits \d+", output, re.M), output


def test_make_paper_builds_with_the_bytecode_cache_on(tmp_path):
    """`make paper` runs Snakemake with Python's bytecode cache on where the environment turns it
    off (PYTHONDONTWRITEBYTECODE): uv installs no bytecode, so every job would compile numpy,
    scipy, pandas and the package from source again (docs/speed.md). The Makefile's own paper
    recipe is run, its Snakemake replaced by a Python that reports what its jobs would see."""
    import os
    import subprocess
    import sys

    shutil.copy2(REPO / "Makefile", tmp_path / "Makefile")
    probe = f"{sys.executable} -c 'import sys; print(sys.dont_write_bytecode)'"
    env = {**os.environ, "PYTHONDONTWRITEBYTECODE": "1"}
    args = ["make", "-s", "-C", str(tmp_path), "-o", ".venv/.installed", "paper"]
    proc = subprocess.run(
        [*args, f"SNAKE={probe}"], capture_output=True, text=True, env=env, check=True
    )
    assert proc.stdout.split() == ["False"], proc.stdout + proc.stderr
    # the probe itself sees the variable when it is not run by the paper target
    direct = subprocess.run(probe, shell=True, capture_output=True, text=True, env=env)
    assert direct.stdout.split() == ["True"], direct.stdout + direct.stderr


# A stand-in for python3 and for what the environment's recipe runs (the environment's python, uv,
# pip): it logs its command line and makes what the real one would leave behind.
FAKE_INSTALLER = r"""#!/bin/sh
echo "$(basename "$0") $*" >> "$FAKE_LOG"
case "$(basename "$0") $1 $2" in
  "python3 -m venv") eval "venv=\${$#}"; mkdir -p "$venv/bin"; cp "$0" "$venv/bin/python" ;;
  "python3 -m pip") [ -z "$FAKE_NO_PIP" ] || exit 1; cp "$0" "$(dirname "$4")/uv" ;;
  "python -m ensurepip") cp "$0" "$(dirname "$0")/pip" ;;
  "pip install --quiet") case "$*" in *uv-requirement*) cp "$0" "$(dirname "$0")/uv" ;; esac ;;
  "uv pip install") [ -z "$FAKE_NO_UV" ] || exit 1 ;;
esac
"""


def make_environment(tmp_path, **env_extra):
    """Run the Makefile's environment recipe with every installer replaced by FAKE_INSTALLER;
    the commands it ran, one a line."""
    import os
    import subprocess

    work, fake_bin = tmp_path / "w", tmp_path / "bin"
    work.mkdir()
    fake_bin.mkdir()
    shutil.copy2(REPO / "Makefile", work / "Makefile")
    lock = "six==1.0 \\\n    --hash=sha256:aa\nuv==0.1 \\\n    --hash=sha256:bb\n"
    (work / "requirements.lock").write_text(lock)
    (work / "pyproject.toml").write_text("")
    (fake_bin / "python3").write_text(FAKE_INSTALLER)
    (fake_bin / "python3").chmod(0o755)
    log = tmp_path / "commands.log"
    env = {**os.environ, "PATH": f"{fake_bin}:{os.environ['PATH']}", "FAKE_LOG": str(log)}
    proc = subprocess.run(
        ["make", "-s", "-C", str(work), ".venv/.installed"],
        capture_output=True,
        text=True,
        env={**env, **env_extra},
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert (work / ".venv/uv-requirement.txt").read_text().startswith("uv==0.1 \\\n    --hash=")
    return log.read_text().splitlines()


def test_environment_is_made_without_a_pip_of_its_own_and_uv_installs_the_lock(tmp_path):
    """The environment is made without ensurepip's pip (4.5 of the 6.9 s that making it and
    installing uv took, docs/speed.md): uv, its pin with hashes, is installed by the pip of
    python3, and uv installs the lock and the project."""
    commands = make_environment(tmp_path)
    assert commands[0] == "python3 -m venv --without-pip .venv", commands
    assert commands[1] == (
        "python3 -m pip --python .venv/bin/python install --quiet --require-hashes "
        "-r .venv/uv-requirement.txt"
    )
    assert [c.split()[:3] for c in commands[2:]] == [["uv", "pip", "install"]] * 2, commands
    assert "-r requirements.lock" in commands[2] and "--require-hashes" in commands[2]
    assert commands[3].endswith("--no-deps --no-build-isolation -e ."), commands
    assert not [c for c in commands if "ensurepip" in c]


def test_environment_gets_a_pip_where_python3_has_none(tmp_path):
    """Where python3 has no pip to install uv with, ensurepip gives the environment its pip, which
    installs uv; uv installs the lock and the project."""
    commands = make_environment(tmp_path, FAKE_NO_PIP="1")
    assert commands[0] == "python3 -m venv --without-pip .venv", commands
    assert commands[2] == "python -m ensurepip --default-pip", commands
    assert commands[3] == "pip install --quiet --require-hashes -r .venv/uv-requirement.txt"
    assert [c.split()[:3] for c in commands[4:]] == [["uv", "pip", "install"]] * 2, commands


def test_environment_is_installed_by_pip_where_uv_fails(tmp_path):
    """Where uv cannot install the lock, the environment's pip (from ensurepip) installs it, then
    the project."""
    commands = make_environment(tmp_path, FAKE_NO_UV="1")
    assert commands[-3:] == [
        "python -m ensurepip --default-pip",
        "pip install --quiet --require-hashes -r requirements.lock",
        "pip install --quiet --no-deps --no-build-isolation -e .",
    ], commands
    assert commands[2].startswith("uv pip install"), commands


def test_configured_alpha_reaches_the_scaling_and_alpha_sd_the_flowing_depth(small_build, tmp_path):
    """collapse.alpha of the config sets the eq. (6) scaling of the critical-height table and
    collapse.alpha_sd the interval of h_s (they once stopped at the script and the library's
    defaults were used instead); the exact crossover needs neither."""
    from fakirplane.science.collapse.critical import critical_height
    from fakirplane.science.collapse.weighted_line import collapse_points, collapse_summary

    work = copy_of_build(small_build, tmp_path / "w")
    extra = work / "alpha.yaml"
    extra.write_text(yaml.safe_dump({"collapse": {"alpha": 4.0, "alpha_sd": 2.5}}))
    target = ("results/tables/critical_height.csv", "--configfile", str(extra))
    # From the finished small build, the new settings rerun the collapse alone, not the fits.
    plan = run_snakemake(work, *SMALL_RUN, *target, "--dry-run", "--quiet", "rules")
    assert plan.returncode == 0, plan.stderr[-3000:]
    assert planned_jobs(plan.stdout) == {"collapse": 1}, plan.stdout
    proc = run_snakemake(work, *SMALL_RUN, *target)
    assert proc.returncode == 0, proc.stderr[-3000:]
    written = pd.read_csv(work / ".test/results/tables/critical_height.csv")
    fits = pd.read_csv(work / ".test/results/tables/fits.csv")
    expected = critical_height(fits, alpha=4.0)
    pd.testing.assert_frame_equal(
        written.reset_index(drop=True), expected.reset_index(drop=True), check_dtype=False
    )
    default = critical_height(fits, alpha=5.0)
    assert written["h_c_scaling_over_d"].to_numpy() == pytest.approx(
        1.25 * default["h_c_scaling_over_d"].to_numpy()
    )
    assert written["h_c_mm"].to_numpy() == pytest.approx(default["h_c_mm"].to_numpy())
    summary = json.loads((work / ".test/results/collapse.json").read_text())
    narrow = collapse_summary(collapse_points(fits), alpha=4.0, alpha_sd=1.0)
    wide, tight = np.diff(summary["h_s_over_d_ci95"])[0], np.diff(narrow["h_s_over_d_ci95"])[0]
    assert summary["alpha_sd"] == 2.5 and wide > 1.5 * tight


def test_critical_height_is_the_eq5_crossover_of_the_fits(built_repo):
    """critical_height.csv against the crossover of eq. (5) computed here from fits.csv alone:
    1 + h_c/lambda = (tan theta2 - tan theta1(Delta)) / (tan theta1(Delta) - tan theta1_inf),
    theta2 and lambda from the bottom reference; none where that ratio is <= 1."""
    fits = pd.read_csv(built_repo / "results/tables/fits.csv")
    table = pd.read_csv(built_repo / "results/tables/critical_height.csv")
    bottom = fits[~fits["is_fakir"].astype(bool)].set_index(["dataset", "curve"])
    checked = 0
    for f in fits[fits["is_fakir"].astype(bool)].itertuples():
        ref = bottom.loc[(f.reference_dataset, f.curve)]
        t1, t0, t2 = np.tan(np.radians([f.theta1_deg, ref.theta1_deg, ref.theta2_deg]))
        ratio = (t2 - t1) / (t1 - t0)
        row = table[(table["dataset"] == f.dataset) & (table["curve"] == f.curve)].iloc[0]
        assert bool(row["crossover"]) == (t1 > t0 and ratio > 1), (f.dataset, f.curve)
        if row["crossover"]:
            h_c = ref.lambda_mm * (ratio - 1)
            assert row["h_c_mm"] == pytest.approx(h_c, rel=0.01)
            assert row["h_c_over_d"] == pytest.approx(h_c / f.grain_diameter_mm, rel=0.01)
            assert row["h_c_over_d_lo"] <= row["h_c_over_d"] <= row["h_c_over_d_hi"]
        else:
            assert np.isnan([row["h_c_mm"], row["h_c_over_d"], row["h_c_over_d_lo"]]).all()
        checked += 1
    assert checked == len(table) > 0
    # d_g = 1.2 mm on the dense lattice: the forest term exceeds the bottom term at h = 0.
    dense = table[(table["grain_diameter_mm"] == 1.2) & (table["nail_spacing_mm"] < 8)]
    assert len(dense) == 2 and not dense["crossover"].any()
    assert (dense["bottom_to_forest_ratio"] < 1).all()


def test_small_test_config_differs_from_the_main_one_only_where_it_must():
    """.test/config/config.yaml is a full copy (Snakemake reads one config file per working
    directory): every key other than the data selection, the paper checks and the paths, which
    are relative to .test/, must stay as in config/config.yaml."""
    main = yaml.safe_load((REPO / "config" / "config.yaml").read_text())
    small = yaml.safe_load((REPO / ".test" / "config" / "config.yaml").read_text())
    assert small["raw_data"] == "../" + main["raw_data"]
    assert small["published"] == "../" + main["published"]
    assert small["study"]["calibration"] == "../" + main["study"]["calibration"]
    assert small["validate"] is False and small["manuscript"] is False
    assert 2 <= len(small["include"]) <= 3
    assert all((REPO / "raw_data" / name).is_dir() for name in small["include"])
    # The figures' grain sizes are derived from the datasets included (domain.py), in both.
    allowed = {"raw_data", "published", "validate", "manuscript", "include"}
    differing = {key for key in main.keys() | small.keys() if main.get(key) != small.get(key)}
    assert differing - allowed == {"study"}
    assert {k for k in main["study"] if main["study"][k] != small["study"][k]} == {"calibration"}


def test_small_test_run_builds_its_figures(small_build):
    work = small_build
    results = work / ".test" / "results"
    assert (results / "tables" / "fits.csv").is_file()
    built = sorted(p.name for p in (results / "figures").glob("*.pdf"))
    assert {"fig4.pdf", "fig6.pdf"} <= set(built), built
    fits = pd.read_csv(results / "tables" / "fits.csv")
    assert set(fits["dataset"]) <= set(
        yaml.safe_load((work / ".test/config/config.yaml").read_text())["include"]
    )


def test_a_copy_of_the_small_build_plans_nothing(small_build, tmp_path):
    """The rules name their code relative to the working directory wherever both lie in the
    checkout (under .test/: ../src/...), so a copy of a finished build in another folder, laid
    out the same, is up to date: the tests that change one setting start from one."""
    work = copy_of_build(small_build, tmp_path / "w")
    proc = run_snakemake(work, *SMALL_RUN, "--dry-run", "--forceall")
    assert proc.returncode == 0, proc.stderr[-3000:]
    code = {
        path.strip()
        for line in proc.stdout.splitlines()
        if line.strip().startswith("input:")
        for path in line.split(":", 1)[1].split(",")
        if "fakirplane" in path
    }
    assert code and all(path.startswith("../src/fakirplane/") for path in code), sorted(code)
    proc = run_snakemake(work, *SMALL_RUN, "--dry-run")
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "Nothing to be done" in proc.stdout + proc.stderr, proc.stdout[-3000:]
