"""Deploying the workflow the Snakemake way, and the package's own metadata and checks.

snakedeploy (0.17.1) cannot deploy from a local clone: its local provider copies the folder
whatever --tag says (it checks nothing out) and writes a module directive whose snakefile is
"workflow/Snakefile" relative to the new project, i.e. the project's own Snakefile, not the
source. It still deploys the config/ and profiles/ templates, which is tested here. The module
directive itself, a project of one's own with its own validation file and the checkout only
read, is the README's module path (tests/test_first_try.py).
"""

from __future__ import annotations

import re
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest
import yaml
from conftest import REPO, file_digests, locked_pins, package_name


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
    assert file_digests(dest / "config") == file_digests(clone / "config")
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
