"""Editing a library module reruns exactly the jobs that run it: the rules' code inputs are
derived from the scripts' imports, and here checked against an independent reading of them
(the standard library's modulefinder) on a dry run of a built copy."""

from __future__ import annotations

import functools
import modulefinder
import re
from pathlib import Path

import pytest
import yaml
from conftest import copy_of_build, run_snakemake

from fakirplane.report.figures import MODULES as FIGURES

pytestmark = pytest.mark.e2e

# Third-party packages modulefinder need not read (only fakirplane modules are compared).
EXTERNAL = ["numpy", "pandas", "scipy", "matplotlib", "yaml", "jsonschema", "jinja2", "emcee"]


def rule_scripts(workdir: Path) -> dict[str, str]:
    """rule name -> the script it runs, read from the rule files."""
    scripts = {}
    for smk in (workdir / "workflow/rules").glob("*.smk"):
        for block in re.split(
            r"^(?=(?:local)?(?:rule|checkpoint) \w+:)", smk.read_text(), flags=re.MULTILINE
        ):
            name = re.match(r"(?:local)?(?:rule|checkpoint) (\w+):", block)
            script = re.search(r'script:\s*\n\s*"\.\./scripts/(\w+)\.py"', block)
            if name and script:
                scripts[name.group(1)] = script.group(1)
    return scripts


@functools.cache
def imported_files(workdir: Path, script: Path, *modules: str) -> frozenset[str]:
    """The package files a script (and the named modules) import, as modulefinder reads them
    (once per script and modules: the jobs of one rule share them)."""
    src = workdir / "src"
    finder = modulefinder.ModuleFinder(path=[str(src)], excludes=EXTERNAL)
    finder.run_script(str(script))
    for module in modules:
        finder.import_hook(module)
    return frozenset(
        str(Path(m.__file__).relative_to(workdir))
        for name, m in finder.modules.items()
        if name.split(".")[0] == "fakirplane" and m.__file__
    )


def jobs_of(stdout: str) -> list[dict]:
    """Every job a dry run prints: its rule, wildcards, input files and the reason it runs."""
    jobs = []
    for block in re.split(
        r"^\s*(?=(?:local)?(?:rule|checkpoint) \w+:)", stdout, flags=re.MULTILINE
    ):
        rule = re.match(r"(?:local)?(?:rule|checkpoint) (\w+):", block)
        if not rule:
            continue
        found = {
            key: (re.search(rf"^\s*{key}: (.*)$", block, flags=re.MULTILINE) or [None, ""])[1]
            for key in ("input", "output", "wildcards", "reason")
        }
        jobs.append(
            {
                "rule": rule.group(1),
                "wildcards": found["wildcards"],
                "inputs": {p.strip() for p in found["input"].split(",") if p.strip()},
                "outputs": {p.strip() for p in found["output"].split(",") if p.strip()},
                "reason": found["reason"],
            }
        )
    return jobs


def expected_code(work: Path, scripts: dict[str, str], job: dict) -> set[str]:
    script = work / "workflow/scripts" / f"{scripts[job['rule']]}.py"
    extra = ()
    if job["rule"] == "figure":
        figure = re.search(r"figure=(\w+)", job["wildcards"]).group(1)
        extra = (FIGURES[figure],)
    return imported_files(work, script, *extra)


def code_inputs(job: dict) -> set[str]:
    return {p for p in job["inputs"] if p.startswith("src/fakirplane/")}


def test_every_job_lists_exactly_the_modules_its_script_imports(tmp_path):
    """All jobs of the default build and of the study, each job's code inputs against an
    independent reading of its script's imports (lazy imports inside functions included)."""
    from conftest import copy_repo

    work = copy_repo(tmp_path / "w")
    # One dataset given as traces, so that the detect stage's jobs are planned too.
    from fakirplane import bench

    for name in ("avalanches.csv", "truth.json"):
        (work / "raw_data/dg0.75_bottom" / name).unlink()
    paper = work / "config/bench/paper.yaml"
    bench.generate(paper, work / "raw_data", ["dg0.75_bottom"], traces={})
    scripts = rule_scripts(work)
    checked = set()
    scenario = next(
        iter(yaml.safe_load((work / "config/config.yaml").read_text())["forest"]["scenarios"])
    )
    # the datasets' own planning scenario: its checkpoint, planned where no scenario is named
    derived = ["results/planning/scenarios/data.json"]
    for target in ([], ["study"], ["planning"], [f"results/forest/{scenario}.pdf"], derived):
        proc = run_snakemake(work, *target, "--dry-run", "--forceall")
        assert proc.returncode == 0, proc.stderr[-3000:]
        for job in jobs_of(proc.stdout):
            if job["rule"] not in scripts:  # target rules: "all", "study", "planning"
                continue
            expected = expected_code(work, scripts, job)
            assert code_inputs(job) == expected, (job["rule"], job["wildcards"])
            checked.add(job["rule"])
    assert checked == set(scripts), set(scripts) - checked  # every rule was looked at


# Modules edited one at a time on a built copy: a leaf figure module, a science module shared
# by several stages, the loader, and the macro registry.
EDITED = [
    "src/fakirplane/report/forest_figure.py",
    "src/fakirplane/science/law.py",
    "src/fakirplane/io/metadata.py",
    "src/fakirplane/report/macros.py",
]


def key(job: dict) -> tuple[str, str]:
    return job["rule"], job["wildcards"]


@pytest.fixture(scope="module")
def built_dag(built_repo, tmp_path_factory) -> list[dict]:
    """Every job of the default build, as a forced dry run of a copy of the build plans it (the
    same for each edited module: planned once)."""
    work = copy_of_build(built_repo, tmp_path_factory.mktemp("dag") / "w")
    everything = run_snakemake(work, "--dry-run", "--forceall")
    assert everything.returncode == 0, everything.stderr[-3000:]
    scripts = rule_scripts(work)
    return [j for j in jobs_of(everything.stdout) if j["rule"] in scripts]


@pytest.mark.parametrize("module", EDITED)
def test_editing_a_module_plans_exactly_the_jobs_that_import_it(
    built_repo, built_dag, tmp_path, module
):
    """Planned after the edit: the jobs importing the module, and the jobs downstream of them
    (their inputs are remade); nothing else."""
    work = copy_of_build(built_repo, tmp_path / "w")
    scripts = rule_scripts(work)
    dag = built_dag
    importers = {key(j) for j in dag if module in expected_code(work, scripts, j)}
    assert importers
    downstream, remade = set(), set()
    for job in dag:
        if key(job) in importers:
            remade |= job["outputs"]
    changed = True
    while changed:
        changed = False
        for job in dag:
            if key(job) not in importers | downstream and job["inputs"] & remade:
                downstream.add(key(job))
                remade |= job["outputs"]
                changed = True

    edited = work / module
    edited.write_text(edited.read_text(encoding="utf-8") + "\n# edited\n", encoding="utf-8")
    proc = run_snakemake(work, "--dry-run")
    assert proc.returncode == 0, proc.stderr[-3000:]
    planned = {key(j): j for j in jobs_of(proc.stdout) if j["rule"] in scripts}
    assert set(planned) == importers | downstream, sorted(set(planned) ^ (importers | downstream))
    for job_key, job in planned.items():
        if module in job["reason"]:
            assert job_key in importers, job
        else:  # its code change is hidden behind "an input is remade"; it is still planned
            assert job["reason"].startswith("Input files updated by another job"), job
