"""Using the workflow the Snakemake way, on logs of one's own: a project folder outside the
checkout imports workflow/Snakefile as a module (a local path in place of github(...)), with its
own config, data and validation file; the checkout is only read.

snakedeploy (0.17.1) cannot deploy from a local clone: its local provider copies the folder
whatever --tag says (it checks nothing out) and writes a module directive whose snakefile is
"workflow/Snakefile" relative to the new project, i.e. the project's own Snakefile, not the
source. It still deploys the config/ and profiles/ templates, which is tested here, while the
module directive is tested with a Snakefile written as snakedeploy writes it for github(...).
"""

from __future__ import annotations

import hashlib
import os
import re
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import pandas as pd
import pytest
import yaml
from conftest import REPO, locked_pins, package_name, readme_blocks, snakemake

from fakirplane.report.figures import MODULES as FIGURES

# Two datasets of one grain size: a plane without nails and the fakir plane it references.
DATASETS = ["dg0.75_bottom", "dg0.75_D2_S14.14"]
EXTENSIONS = ("pdf", "png", "csv")


def _readme_block(language: str, contains: str) -> str:
    return next(t for _, lang, t in readme_blocks() if lang == language and contains in t)


# A project of one's own, as the README writes it: its Snakefile (the module read from this
# checkout in place of the README's clone inside the project) and its config (the README's
# config.yaml with the keys of its "CI for your own figures" section).
PROJECT_SNAKEFILE = _readme_block("python", "module fakirplane:").replace(
    '"fakirplane/workflow/Snakefile"', '"{snakefile}"'
)
assert "{snakefile}" in PROJECT_SNAKEFILE
PROJECT_CONFIG = {
    **yaml.safe_load(_readme_block("yaml", "raw_data:")),
    **yaml.safe_load(_readme_block("yaml", "validate: true")),
}
# The README's config names no grain size: the figures' are derived from the datasets.
assert "figures" not in PROJECT_CONFIG

# Neither the workflow's nor Python's: written by the test runner itself, by concurrent tests'
# imports (bytecode) or by the environment the tests run in.
NOT_WATCHED = {".git", ".venv", "__pycache__", ".pytest_cache", ".hypothesis", ".ruff_cache"}


def checkout_state() -> tuple[str, dict[str, tuple[int, int]]]:
    """git status of the checkout, and every file's (mtime, size), .snakemake/ and results/
    included."""
    status = subprocess.run(
        ["git", "status", "--porcelain", "--untracked-files=all", "--ignored"],
        cwd=REPO,
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    status = "\n".join(
        line for line in status.splitlines() if not set(Path(line[3:]).parts) & NOT_WATCHED
    )
    files = {}
    for folder, subfolders, names in os.walk(REPO):
        subfolders[:] = [d for d in subfolders if d not in NOT_WATCHED]
        for name in names:
            path = Path(folder) / name
            stat = path.lstat()
            files[str(path.relative_to(REPO))] = (stat.st_mtime_ns, stat.st_size)
    return status, files


def digest(folder: Path) -> dict[str, str]:
    return {
        str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(folder.rglob("*"))
        if p.is_file()
    }


def own_validation_file() -> dict:
    """A validation file of the project's own, in the format of config/published.yaml: the
    paper's numbers that these two datasets give (the fits of d_g = 0.75 mm without nails and
    at the 14 mm spacing), with the paper's tolerances."""
    paper = yaml.safe_load((REPO / "config/published.yaml").read_text(encoding="utf-8"))
    chosen = [
        entry
        for entry in paper["quantities"]
        if entry["from"]["kind"] == "fit"
        and entry["from"]["grain_diameter_mm"] == 0.75
        and (
            entry["from"].get("plane") == "bottom"
            or round(entry["from"].get("nail_spacing_mm", 0)) == 14
        )
    ]
    return {"cite": "our own expectations", "quantities": chosen}


def run_in_project(project: Path, *args: str) -> subprocess.CompletedProcess:
    # The package imported is the environment's (the checkout's editable install): bytecode
    # caches are Python's own, kept off so that the checkout is only read.
    env = {**os.environ, "SOURCE_DATE_EPOCH": "0", "PYTHONDONTWRITEBYTECODE": "1"}
    env.pop("PYTHONPATH", None)
    return snakemake("--cores", "2", *args, cwd=project, env=env)


@pytest.fixture(scope="session")
def module_project(tmp_path_factory) -> dict:
    """The project built once (default target), then its validation run against a file whose
    tolerance was tightened; the checkout's state around both."""
    project = tmp_path_factory.mktemp("project")
    (project / "Snakefile").write_text(
        PROJECT_SNAKEFILE.format(snakefile=REPO / "workflow" / "Snakefile"), encoding="utf-8"
    )
    (project / "config").mkdir()
    (project / "config/config.yaml").write_text(yaml.safe_dump(PROJECT_CONFIG), encoding="utf-8")
    own = own_validation_file()
    (project / "config/validation.yaml").write_text(yaml.safe_dump(own), encoding="utf-8")
    strict = yaml.safe_load(yaml.safe_dump(own))
    strict["quantities"][0]["tolerance"] = 1e-6
    (project / "config/strict.yaml").write_text(yaml.safe_dump(strict), encoding="utf-8")
    for name in DATASETS:
        shutil.copytree(REPO / "raw_data" / name, project / "raw_data" / name)
    raw_before = digest(project / "raw_data")

    before = checkout_state()
    # The README's step 4: the logs checked without Snakemake, then the build.
    check = subprocess.run(
        [sys.executable, "-m", "fakirplane", "check", "raw_data"],
        cwd=project,
        capture_output=True,
        text=True,
        timeout=300,
        env={k: v for k, v in os.environ.items() if k != "PYTHONPATH"},
    )
    build = run_in_project(project)
    validation = project / "results/validation.csv"
    passed = pd.read_csv(validation) if validation.is_file() else None
    tightened = run_in_project(
        project, "results/validation.csv", "--config", "published=config/strict.yaml"
    )
    after = checkout_state()
    return {
        "project": project,
        "check": check,
        "build": build,
        "validation": passed,  # before the tightened run (whose failure removes the file)
        "tightened": tightened,
        "strict": strict,
        "own": own,
        "checkout": (before, after),
        "raw": (raw_before, digest(project / "raw_data")),
    }


@pytest.mark.e2e
def test_module_project_builds_its_tables_and_figures(module_project):
    project, build = module_project["project"], module_project["build"]
    check = module_project["check"]
    assert check.returncode == 0, check.stdout + check.stderr
    assert build.returncode == 0, build.stderr[-4000:]
    fits = pd.read_csv(project / "results/tables/fits.csv")
    assert sorted(fits["dataset"].unique()) == sorted(DATASETS)
    assert len(fits) == 2 * len(DATASETS)  # a start and a stop curve each
    assert (
        fits.set_index("dataset")
        .loc["dg0.75_D2_S14.14", "reference_dataset"]
        .eq("dg0.75_bottom")
        .all()
    )
    # Every figure of the registry can be drawn from one grain size on two planes.
    made = {p.name for p in (project / "results/figures").iterdir()}
    assert made == {f"{name}.{ext}" for name in FIGURES for ext in EXTENSIONS}
    fig4 = pd.read_csv(project / "results/figures/fig4.csv")
    assert set(fig4["dataset"]) == set(DATASETS)
    # Outputs and logs in the project; its raw data untouched.
    assert (project / "logs/collapse.log").is_file() and (project / ".snakemake").is_dir()
    before, after = module_project["raw"]
    assert before == after


@pytest.mark.e2e
def test_module_project_passes_its_own_validation_file(module_project):
    assert module_project["build"].returncode == 0, module_project["build"].stderr[-4000:]
    validation = module_project["validation"]
    wanted = [entry["quantity"] for entry in module_project["own"]["quantities"]]
    assert len(wanted) >= 6 and list(validation["quantity"]) == wanted
    assert validation["pass"].all(), validation.to_string()


@pytest.mark.e2e
def test_module_project_fails_when_a_number_moves_beyond_its_tolerance(module_project):
    proc = module_project["tightened"]
    assert proc.returncode != 0
    text = proc.stdout + proc.stderr
    entry = module_project["strict"]["quantities"][0]
    assert "1 of" in text and "numbers of config/strict.yaml not reproduced" in text, text[-3000:]
    assert re.search(
        rf"- {re.escape(entry['quantity'])} \(.*\): expected {entry['value']:g} \+- 1e-06 deg, "
        r"reproduced \d",
        text,
    ), text[-3000:]
    assert "fix: if the change is intended, update 'value'" in text
    assert "Traceback" not in text
    assert not (module_project["project"] / "results/validation.csv").exists()


@pytest.mark.e2e
def test_module_project_writes_nothing_inside_the_checkout(module_project):
    assert module_project["build"].returncode == 0, module_project["build"].stderr[-4000:]
    (status_before, files_before), (status_after, files_after) = module_project["checkout"]
    assert status_after == status_before
    changed = sorted(
        name
        for name in files_before.keys() | files_after.keys()
        if files_before.get(name) != files_after.get(name)
    )
    assert changed == []


def test_snakedeploy_deploys_the_config_template_but_not_from_a_local_clone(tmp_path):
    """See the module docstring: the config/ and profiles/ templates arrive, the module directive
    does not point at a local source, and --tag is not checked out."""
    clone = tmp_path / "fakirplane"
    subprocess.run(["git", "clone", "--quiet", str(REPO), str(clone)], check=True)
    subprocess.run(["git", "-C", str(clone), "tag", "v0.0.0-test"], check=True)
    dest = tmp_path / "project"
    proc = subprocess.run(
        [
            str(Path(sys.executable).with_name("snakedeploy")),
            "deploy-workflow",
            str(clone),
            str(dest),
            "--tag",
            "v0.0.0-test",
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert digest(dest / "config") == digest(clone / "config")
    assert (dest / "config/README.md").is_file() and (dest / "profiles/default").is_dir()
    deployed = (dest / "workflow/Snakefile").read_text(encoding="utf-8")
    assert "module fakirplane:" in deployed and "use rule * from fakirplane" in deployed
    # The limitation: the declared snakefile is the project's own path, not the clone's.
    declared = re.search(r"snakefile:\s*\n\s*(\S.*)", deployed).group(1).strip()
    assert declared == '"workflow/Snakefile"', deployed


def test_every_schema_default_is_the_value_config_yaml_spells_out():
    """A project's config names only what differs: the schema fills the rest with the values of
    config/config.yaml, except validate (off unless asked) and the paper's own file paths."""
    from snakemake.utils import validate

    filled: dict = {}
    validate(filled, str(REPO / "workflow/schemas/config.schema.yaml"), set_default=True)
    main = yaml.safe_load((REPO / "config/config.yaml").read_text(encoding="utf-8"))
    assert filled["validate"] is False and main["validate"] is True
    assert "published" not in filled  # the workflow's own config/published.yaml
    # The study's and the planner's sizes and scenarios describe the bundled data: a project
    # names its own (the study reads its keys with defaults, so a project may leave it out).
    skipped = ("validate", "published", "study", "planning", "figures", "detection")
    assert {k: v for k, v in main.items() if k not in skipped} == {
        k: v for k, v in filled.items() if k not in ("validate", "planning", "figures", "detection")
    }
    # The detector's settings: science.detection.detector declares their defaults, config.yaml's
    # values.
    from dataclasses import asdict

    from fakirplane.science.detection.detector import DetectorSettings

    assert filled["detection"] == {}
    defaults = asdict(DetectorSettings())
    from fakirplane.science.detection import choice
    from fakirplane.science.detection.qc import QC_DEFAULTS

    defaults |= {
        "method": choice.DEFAULT_METHOD,
        "flagged": choice.DEFAULT_POLICY,
        "estimate_lag": choice.DEFAULT_ESTIMATE_LAG,
        "qc": QC_DEFAULTS,
    }
    assert main["detection"] and all(defaults[k] == v for k, v in main["detection"].items())
    # The figures' options: each figure's module declares their defaults, config.yaml's values.
    from fakirplane.report.figures import figure_options

    assert filled["figures"] == {}
    declared = figure_options({})
    # Options whose default is derived from the datasets (null) are left out of config.yaml too.
    stated = {k: {o: x for o, x in v.items() if x is not None} for k, v in declared.items()}
    assert {k: v for k, v in stated.items() if v} == main["figures"]
    # The planner's seed, chunk size and checked replicates of the datasets' own design default
    # to config.yaml's; its scenarios are the data's.
    sizes = ("seed", "chunk_size", "data_check_replicates")
    assert filled["planning"] == {k: main["planning"][k] for k in sizes}


def test_lock_satisfies_every_requirement_of_pyproject():
    """requirements.lock is regenerated (make lock) whenever pyproject.toml's ranges change."""
    from packaging.requirements import Requirement

    project = tomllib.loads((REPO / "pyproject.toml").read_text(encoding="utf-8"))["project"]
    wanted = [*project["dependencies"]]
    for extra in ("workflow", "cluster", "dev"):
        wanted += project["optional-dependencies"][extra]
    pins = locked_pins()
    for text in wanted:
        requirement = Requirement(text)
        name = package_name(requirement.name)
        assert name in pins, f"{name} is not in requirements.lock: run make lock"
        assert requirement.specifier.contains(pins[name], prereleases=True), (text, pins[name])
    # Every pin carries its hashes, so that pip --require-hashes installs exactly these files.
    lock = (REPO / "requirements.lock").read_text(encoding="utf-8")
    blocks = re.split(r"\n(?=[A-Za-z0-9])", lock.split("\n#\n", 1)[1])
    for block in blocks:
        if "==" in block.split("\n", 1)[0]:
            assert "--hash=sha256:" in block, block.split("\n", 1)[0]


CORPUS = REPO / "tests" / "bad_inputs"


@pytest.mark.parametrize(
    "case",
    sorted(
        p.parent.name
        for p in CORPUS.glob("*/expect.yaml")
        if "config" not in yaml.safe_load(p.read_text(encoding="utf-8"))
    ),
)
def test_check_command_refuses_every_bad_input_as_the_workflow_does(case, capsys):
    """`python -m fakirplane check <folder>` (no Snakemake) on the bad-input corpus: exit 1 and the
    workflow's own message fragments (the cases that need a config selection are the workflow's)."""
    from fakirplane.cli import main as cli_main

    expect = yaml.safe_load((CORPUS / case / "expect.yaml").read_text(encoding="utf-8"))
    assert cli_main(["check", str(CORPUS / case)]) == 1
    text = capsys.readouterr().err
    for fragment in expect["fragments"]:
        assert fragment in text, f"{case}: {fragment!r} not in\n{text}"
    assert "Traceback" not in text


def test_github_actions_workflow_is_a_thin_wrapper_of_ci_run():
    """.github/workflows/ci.yml runs .ci/run (which runs make test) on the Python of the lock."""
    workflow = yaml.safe_load((REPO / ".github/workflows/ci.yml").read_text(encoding="utf-8"))
    (job,) = workflow["jobs"].values()
    runs = [step["run"] for step in job["steps"] if "run" in step]
    assert len(runs) == 1 and runs[0].endswith("bash .ci/run"), runs
    python = next(
        s["with"]["python-version"] for s in job["steps"] if "setup-python" in s.get("uses", "")
    )
    lock = (REPO / "requirements.lock").read_text(encoding="utf-8")
    assert f"autogenerated by pip-compile with Python {python}\n" in lock
    assert "make test" in (REPO / ".ci/run").read_text(encoding="utf-8")
    catalog = yaml.safe_load((REPO / ".snakemake-workflow-catalog.yml").read_text(encoding="utf-8"))
    assert catalog["usage"]["software-stack-deployment"]["report"] is True
    assert (REPO / "workflow/Snakefile").is_file() and (REPO / "config/README.md").is_file()
