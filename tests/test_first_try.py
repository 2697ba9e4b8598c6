"""The README's "Analysing your own logs", run as printed, on a design that is not the paper's.

A newcomer's logs: one grain size that is not bundled (d_g = 0.6 mm), written by the virtual
bench into a temporary folder, on the plane without nails and on one fakir plane at a spacing
that is not bundled (D = 2 mm, 10 mm). The README's shell blocks run literally in bash, with
``FAKIRPLANE`` (the one variable the README asks to set) pointing at this repository, so the
project clones it at its current commit, installs the lock and the package from that clone, and
builds through to the manuscript. Only what the README writes is used: its Snakefile and its
config.yaml, extracted from it.

The project then follows the README's "CI for your own figures": a validation file of its own
(the numbers its design was written with, at the paper's tolerances) passes, and fails readably
once one tolerance is tightened; through all of it the workflow's clone is only read.

The venv those commands make is also the locked environment the installed package is checked in
(the lock installs what it pins; the package, not editable, runs its checks and command line):
one install serves both.
"""

from __future__ import annotations

import json
import math
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest
import yaml
from conftest import REPO, file_digests, locked_pins, package_name, readme_blocks

from fakirplane.report.figures import MODULES as FIGURES

pytestmark = [pytest.mark.slow, pytest.mark.e2e]

SECTION = "In a project of your own, the workflow as a Snakemake module"
GRAIN_MM = 0.6
DATASETS = ["dg0.6_D2_S10.00", "dg0.6_bottom"]

# The newcomer's bench design: values in the range of the paper's Fig. 3 trends, at a grain
# size and a spacing the bundled logs do not have.
DESIGN = {
    "seed": 2024,
    "defaults": {
        **yaml.safe_load((REPO / "config/bench/paper.yaml").read_text(encoding="utf-8"))[
            "defaults"
        ],
        "description": "Synthetic test logs (virtual bench): {material}, d_g = "
        "{grain_diameter_mm:g} mm, {plane}.",
    },
    "planes": {
        "bottom": {"nail_diameter_mm": None, "nail_spacing_mm": None},
        "D2_S10": {"nail_diameter_mm": 2.0, "nail_spacing_mm": 10.0},
    },
    "grains": [
        {
            "grain_diameter_mm": GRAIN_MM,
            "start": {"theta1_deg": 24.4, "theta2_deg": 51.0, "lambda_mm": 0.6},
            "stop": {"theta1_deg": 22.0, "theta2_deg": 50.0, "lambda_mm": 0.62},
            # 5.5 D d_g / Delta^2: on the paper's collapse line
            "fakir": {"D2_S10": {"delta_tan_theta1": {"start": 0.066, "stop": 0.066}}},
        }
    ],
}


def fakir_theta1_deg(curve: str) -> float:
    """theta1 of the design's fakir plane: tan(theta1) raised by its delta_tan_theta1."""
    (grain,) = DESIGN["grains"]
    raised = grain["fakir"]["D2_S10"]["delta_tan_theta1"][curve]
    return math.degrees(math.atan(math.tan(math.radians(grain[curve]["theta1_deg"])) + raised))


def own_validation_file() -> dict:
    """The newcomer's own validation file (the README's format): the numbers the design was
    written with, at the paper's tolerances (config/published.yaml: 0.7 deg for theta1, 4 deg
    for theta2, 0.08 mm for lambda)."""
    (grain,) = DESIGN["grains"]
    where = {"kind": "fit", "grain_diameter_mm": GRAIN_MM}
    quantities = []
    for curve in ("start", "stop"):
        for column, unit, tolerance in (
            ("theta1_deg", "deg", 0.7),
            ("theta2_deg", "deg", 4.0),
            ("lambda_mm", "mm", 0.08),
        ):
            quantities.append(
                {"quantity": f"{column}_{curve}_bottom", "source": "design",
                 "value": grain[curve][column], "tolerance": tolerance, "unit": unit,
                 "from": {**where, "plane": "bottom", "curve": curve, "column": column}}
            )  # fmt: skip
        quantities.append(
            {"quantity": f"theta1_deg_{curve}_spacing10", "source": "design",
             "value": round(fakir_theta1_deg(curve), 3), "tolerance": 0.7, "unit": "deg",
             "from": {**where, "nail_spacing_mm": 10.0, "curve": curve, "column": "theta1_deg"}}
        )  # fmt: skip
    return {"cite": "the newcomer's design", "quantities": quantities}


# Not the workflow's: git's own, and Python's bytecode caches of the modules the runs import.
NOT_WATCHED = {".git", "__pycache__"}


def checkout_state(folder: Path) -> tuple[str, dict[str, tuple[int, int]]]:
    """git status of a checkout (ignored files too), and every file's (mtime, size)."""
    status = subprocess.run(
        ["git", "status", "--porcelain", "--untracked-files=all", "--ignored"],
        cwd=folder,
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    status = "\n".join(
        line for line in status.splitlines() if not set(Path(line[3:]).parts) & NOT_WATCHED
    )
    files = {}
    for root, subfolders, names in os.walk(folder):
        subfolders[:] = [d for d in subfolders if d not in NOT_WATCHED]
        for name in names:
            stat = (Path(root) / name).lstat()
            files[str((Path(root) / name).relative_to(folder))] = (stat.st_mtime_ns, stat.st_size)
    return status, files


def follow_ci_section(project: Path) -> dict:
    """The README's "CI for your own figures" in the built project: its config keys added to
    config.yaml, a validation file of the project's own, the build run again by the last line
    of its CI script; then one tolerance tightened to 1e-6 in a file of its own, and only the
    validation asked for."""
    blocks = section_blocks("CI for your own figures")
    keys = next(t for lang, t in blocks if lang == "yaml" and "validate: true" in t)
    ci_script = next(t for lang, t in blocks if lang == "bash")
    build_line = ci_script.strip().splitlines()[-1]
    assert build_line.startswith(".venv/bin/snakemake"), build_line
    config = project / "config/config.yaml"
    config.write_text(config.read_text(encoding="utf-8") + keys + "\n", encoding="utf-8")
    own = own_validation_file()
    (project / "config/validation.yaml").write_text(yaml.safe_dump(own), encoding="utf-8")
    strict = yaml.safe_load(yaml.safe_dump(own))
    strict["quantities"][0]["tolerance"] = 1e-6
    (project / "config/strict.yaml").write_text(yaml.safe_dump(strict), encoding="utf-8")
    built = shell(build_line, project)
    validation = project / "results/validation.csv"
    passed = pd.read_csv(validation) if validation.is_file() else None
    tightened = shell(
        f"{build_line} results/validation.csv --config published=config/strict.yaml", project
    )
    return {"own": own, "strict": strict, "build": built, "validation": passed,
            "tightened": tightened}  # fmt: skip


def git_head(folder: Path) -> str:
    return subprocess.run(
        ["git", "-C", str(folder), "rev-parse", "HEAD"], capture_output=True, text=True, check=True
    ).stdout.strip()


def shell(script: str, cwd: Path) -> subprocess.CompletedProcess:
    """A README block run by bash, stopping at the first failing line, with FAKIRPLANE set
    and nothing of the test's environment leaking in (no PYTHONPATH, no active venv)."""
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    env["FAKIRPLANE"] = str(REPO)
    return subprocess.run(
        ["bash", "-euo", "pipefail", "-c", script],
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
        timeout=3600,
    )


def section_blocks(heading: str) -> list[tuple[str, str]]:
    """(language, text) of every fenced block of one "###" section of the README."""
    return [(lang, text) for head, lang, text in readme_blocks() if head == heading and lang]


@pytest.fixture(scope="session")
def newcomer(tmp_path_factory) -> dict:
    root = tmp_path_factory.mktemp("newcomer")
    blocks = section_blocks(SECTION)
    setup, snakefile, config, run = (
        next(t for lang, t in blocks if lang == want and key in t)
        for want, key in (
            ("bash", "git clone"),
            ("python", "module fakirplane:"),
            ("yaml", "raw_data:"),
            ("bash", "fakirplane check raw_data"),
        )
    )
    head = git_head(REPO)  # before the clone: a commit made meanwhile is not the one cloned
    made = shell(setup, root)
    project = root / "my-project"
    if made.returncode == 0:
        (project / "Snakefile").write_text(snakefile + "\n", encoding="utf-8")
        (project / "config").mkdir()
        (project / "config/config.yaml").write_text(config + "\n", encoding="utf-8")
        design = root / "design.yaml"
        design.write_text(yaml.safe_dump(DESIGN, sort_keys=False), encoding="utf-8")
        bench = subprocess.run(
            [sys.executable, "-m", "fakirplane", "bench", str(design), "--out", "raw_data"],
            cwd=project,
            capture_output=True,
            text=True,
            check=True,
        )
        assert "wrote 2 datasets" in bench.stdout, bench.stdout + bench.stderr
    built, ci, first, checkout, raw = None, None, None, None, None
    if made.returncode == 0:
        clone = project / "fakirplane"
        before, raw_before = checkout_state(clone), file_digests(project / "raw_data")
        built = shell(run, project)
        # what the README's run made, kept before the CI section's runs change it
        first = root / "first_build"
        if (project / "results").is_dir():
            shutil.copytree(project / "results", first)
        if built.returncode == 0:
            ci = follow_ci_section(project)
        checkout = (before, checkout_state(clone))
        raw = (raw_before, file_digests(project / "raw_data"))
    return {
        "project": project,
        "setup": made,
        "run": built,
        "results": first,
        "ci": ci,
        "checkout": checkout,
        "raw": raw,
        "config": yaml.safe_load(config),
        "head": head,
    }


def test_readme_module_path_builds_a_design_of_its_own(newcomer):
    setup, run, project = newcomer["setup"], newcomer["run"], newcomer["project"]
    assert setup.returncode == 0, setup.stderr[-4000:]
    # The workflow is the repository's own, at its commit.
    assert git_head(project / "fakirplane") == newcomer["head"]
    assert run.returncode == 0, run.stderr[-4000:]
    for name in DATASETS:
        assert f"ok: {name}: 16 runs" in run.stdout, run.stdout
    # The config names nothing of the design: raw_data only.
    assert newcomer["config"] == {"raw_data": "raw_data"}
    results = newcomer["results"]
    fits = pd.read_csv(results / "tables/fits.csv")
    assert sorted(fits["dataset"]) == sorted(DATASETS * 2)
    assert fits["identified"].astype(str).str.lower().eq("true").all(), fits.to_string()
    fakir = fits.set_index("dataset").loc["dg0.6_D2_S10.00", "reference_dataset"]
    assert fakir.eq("dg0.6_bottom").all()
    # Every figure of the registry drawn from one grain size on two planes; the figures and the
    # forest show the data's own grain size.
    made = {p.name for p in (results / "figures").iterdir()}
    assert made == {f"{name}.{ext}" for name in FIGURES for ext in ("pdf", "png", "csv")}
    fig4 = pd.read_csv(results / "figures/fig4.csv")
    assert set(fig4["dataset"]) == set(DATASETS)
    fig2 = pd.read_csv(results / "figures/fig2.csv")
    assert set(fig2["dataset"]) == {"dg0.6_bottom"}
    forest = json.loads((results / "forest/trunks_rocks.json").read_text())
    assert json.dumps(forest).count("dg0.6_bottom") >= 1
    # Outputs and logs in the project; its raw data untouched.
    assert (project / "logs/collapse.log").is_file() and (project / ".snakemake").is_dir()
    raw_before, raw_after = newcomer["raw"]
    assert raw_after == raw_before
    # Nothing compared with the paper: the logs are not of its design and none was asked.
    assert not (results / "validation.csv").exists()
    tex = (results / "tex/validation_table.tex").read_text(encoding="utf-8")
    assert "No comparison with the values published" in tex
    pdf = results / "manuscript/manuscript.pdf"
    assert pdf.stat().st_size > 10_000
    # The text claims of the design only what it has: no paper's comparison, its own plane.
    printed = subprocess.run(["pdftotext", str(pdf), "-"], capture_output=True, text=True)
    if printed.returncode == 0:
        words = " ".join(printed.stdout.split())
        for paper_only in ("published values", "in the original work", "On the bundled logs"):
            assert paper_only not in words, paper_only
        assert "a design that is not the paper" in words
        assert "the fakir plane has a spacing of 10.00" in words
        assert "unknown (1 plane, fewer than 3)" in words


def test_readme_ci_section_passes_the_projects_own_validation_file(newcomer):
    ci = newcomer["ci"]
    assert ci is not None, "the README's module path did not build (see the test above)"
    assert ci["build"].returncode == 0, ci["build"].stderr[-4000:]
    validation = ci["validation"]
    wanted = [entry["quantity"] for entry in ci["own"]["quantities"]]
    assert len(wanted) == 8 and list(validation["quantity"]) == wanted
    assert validation["pass"].all(), validation.to_string()
    # the project's own numbers, named as its own, not as the paper's
    project = newcomer["project"]
    tex = (project / "results/tex/validation_table.tex").read_text(encoding="utf-8")
    assert "No comparison with the values published" not in tex
    assert "benito2012" not in tex and "Values published" not in tex
    assert r"\texttt{config/validation.yaml} (the newcomer's design)" in tex.replace(
        r"\textquotesingle{}", "'"
    )
    printed = subprocess.run(
        ["pdftotext", str(project / "results/manuscript/manuscript.pdf"), "-"],
        capture_output=True,
        text=True,
    )
    if printed.returncode == 0:
        words = " ".join(printed.stdout.replace("\u2019", "'").split())  # TeX's apostrophe
        assert "of the project's own validation file (config/validation.yaml)" in words
        assert "8 lie within their tolerance" in words
        for paper_only in ("published values", "in the original work", "published collapse"):
            assert paper_only not in words, paper_only


def test_readme_ci_section_fails_when_a_number_moves_beyond_its_tolerance(newcomer):
    ci = newcomer["ci"]
    assert ci is not None, "the README's module path did not build (see the test above)"
    proc = ci["tightened"]
    assert proc.returncode != 0
    text = proc.stdout + proc.stderr
    entry = ci["strict"]["quantities"][0]
    assert "1 of" in text and "numbers of config/strict.yaml not reproduced" in text, text[-3000:]
    assert re.search(
        rf"- {re.escape(entry['quantity'])} \(.*\): expected {entry['value']:g} \+- 1e-06 deg, "
        r"reproduced \d",
        text,
    ), text[-3000:]
    assert "fix: if the change is intended, update 'value'" in text
    assert "Traceback" not in text
    assert not (newcomer["project"] / "results/validation.csv").exists()


def test_the_workflows_clone_is_only_read(newcomer):
    """Every run in the project (the build, its validation, the failed one) wrote nothing in
    the clone the module is read from: results, logs and .snakemake/ are the project's."""
    assert newcomer["checkout"] is not None, newcomer["setup"].stderr[-4000:]
    (status_before, files_before), (status_after, files_after) = newcomer["checkout"]
    assert status_after == status_before
    changed = sorted(
        name
        for name in files_before.keys() | files_after.keys()
        if files_before.get(name) != files_after.get(name)
    )
    assert changed == []


def test_readme_submodule_line_checks_out_the_recorded_commit(tmp_path):
    """The README's CI script gets the workflow with `git submodule update --init fakirplane`:
    a project that added it as a submodule (the README's step 1 for a project kept in git)
    gets the same commit back in a fresh clone of itself."""
    ci = next(t for lang, t in section_blocks("CI for your own figures") if lang == "bash")
    line = next(x for x in ci.splitlines() if x.startswith("git submodule update"))
    project = tmp_path / "project"
    project.mkdir()
    git = ["git", "-c", "user.name=t", "-c", "user.email=t@t", "-c", "protocol.file.allow=always"]
    for args in (
        ["init", "--quiet"],
        ["submodule", "--quiet", "add", str(REPO), "fakirplane"],
        ["commit", "--quiet", "-m", "the workflow as a submodule"],
    ):
        subprocess.run([*git, *args], cwd=project, check=True, capture_output=True)
    fresh = tmp_path / "fresh"
    subprocess.run(["git", "clone", "--quiet", str(project), str(fresh)], check=True)
    env = {**os.environ, "GIT_CONFIG_COUNT": "1"}
    env["GIT_CONFIG_KEY_0"], env["GIT_CONFIG_VALUE_0"] = "protocol.file.allow", "always"
    proc = subprocess.run(
        ["bash", "-euo", "pipefail", "-c", line.split("#")[0]],
        cwd=fresh,
        env=env,
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 0, proc.stderr
    assert git_head(fresh / "fakirplane") == git_head(project / "fakirplane")
    assert (fresh / "fakirplane/workflow/Snakefile").is_file()


# --------------------------------------------------------------------------------------------
# the locked environment: the lock installs what it pins, and the package runs installed
# --------------------------------------------------------------------------------------------


def lock_entry(name: str) -> str:
    """One pin of requirements.lock with its hashes, as a requirements file of its own."""
    text = (REPO / "requirements.lock").read_text(encoding="utf-8")
    match = re.search(rf"^{re.escape(name)}==[^\n]*\n(?:[ \t]+[^\n]*\n)*", text, re.M)
    assert match, f"{name} is not pinned in requirements.lock"
    return match.group(0)


def venv_from_the_lock(root: Path) -> Path:
    """A fresh venv holding the locked versions (hashes checked; the installers' caches are
    reused) and the package, built from a copy of its sources and installed not editable, as the
    Makefile installs it: uv, the lock's own pin installed by pip, installs the lock; pip where
    uv cannot be had."""
    venv = root / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    package = root / "package"
    shutil.copytree(
        REPO / "src",
        package / "src",
        ignore=shutil.ignore_patterns("__pycache__", "*.egg-info"),
    )
    for name in ("pyproject.toml", "LICENSE"):
        shutil.copy2(REPO / name, package / name)
    pip = [str(venv / "bin/pip"), "install", "--quiet", "--no-compile"]
    (root / "uv.txt").write_text(lock_entry("uv"), encoding="utf-8")
    has_uv = subprocess.run(
        [*pip, "--require-hashes", "-r", str(root / "uv.txt")], cwd=root, env=env,
        capture_output=True,
    ).returncode == 0  # fmt: skip
    uv = [str(venv / "bin/uv"), "pip", "install", "--quiet", "--python", str(venv / "bin/python")]
    for args in (
        ["--require-hashes", "-r", str(REPO / "requirements.lock")],
        # the locked setuptools builds it: nothing unpinned is fetched
        ["--no-deps", "--no-build-isolation", str(package)],
    ):
        command = [*(uv if has_uv else pip), *args]
        proc = subprocess.run(command, cwd=root, env=env, capture_output=True, text=True)
        assert proc.returncode == 0, proc.stderr[-3000:]
    return venv


@pytest.fixture(scope="session")
def locked_venv(newcomer, tmp_path_factory) -> Path:
    """A fresh venv outside the checkout with the locked versions and the package, not editable:
    the README's own (its step 1: pip installs uv's pin, uv the lock, hashes checked, and the
    package from the project's clone of this repository), in which its module path built.
    Installing the lock takes most of the README's setup, so it is not made twice. Where that
    setup failed (no uv to be had, for one), a venv of its own (venv_from_the_lock)."""
    if newcomer["setup"].returncode == 0:
        return newcomer["project"] / ".venv"
    return venv_from_the_lock(tmp_path_factory.mktemp("locked"))


def run_in(venv: Path, *args: str, cwd: Path) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    return subprocess.run(
        [str(venv / "bin/python"), *args], cwd=cwd, env=env, capture_output=True, text=True,
        timeout=300,
    )  # fmt: skip


def test_installed_package_runs_the_checks_and_the_command_line(locked_venv, tmp_path):
    where = run_in(locked_venv, "-c", "import fakirplane; print(fakirplane.__file__)", cwd=tmp_path)
    assert str(locked_venv) in where.stdout and str(REPO) not in where.stdout, where
    check = run_in(
        locked_venv, "-m", "fakirplane", "check", str(REPO / "raw_data/dg0.75_bottom"), cwd=tmp_path
    )
    assert check.returncode == 0, check.stderr
    assert "ok: dg0.75_bottom: 16 runs" in check.stdout
    bad = run_in(
        locked_venv, "-m", "fakirplane", "check", str(REPO / "tests/bad_inputs/unknown_key"),
        cwd=tmp_path,
    )  # fmt: skip
    assert bad.returncode == 1 and "did you mean 'grain_diameter_mm'?" in bad.stderr
    assert "Traceback" not in bad.stderr
    forest = run_in(locked_venv, "-m", "fakirplane", "forest", "--help", cwd=tmp_path)
    assert forest.returncode == 0 and "--obstacle-diameter-mm" in forest.stdout, forest.stderr


def test_lock_installs_exactly_the_versions_it_pins(locked_venv, tmp_path):
    pins = locked_pins()
    freeze = run_in(locked_venv, "-m", "pip", "freeze", "--all", cwd=tmp_path)
    assert freeze.returncode == 0, freeze.stderr
    installed = {
        package_name(name): version
        for name, version in re.findall(r"^([^=\s@]+)==(\S+)$", freeze.stdout, re.M)
    }
    for name in ("snakemake", "pandas", "matplotlib", "numpy", "scipy", "pip", "setuptools"):
        assert installed.get(name) == pins[name], (name, installed.get(name), pins[name])
    # Every pin, and nothing beyond the pins but the package itself (installed from its folder).
    assert installed == pins
    assert re.search(r"^fakirplane @ file://", freeze.stdout, re.M), freeze.stdout
    check = run_in(locked_venv, "-m", "pip", "check", cwd=tmp_path)
    assert check.returncode == 0, check.stdout + check.stderr
