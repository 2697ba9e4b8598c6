"""The README's commands, run.

Every command its first sections show (before "Read on"), in a code block or inline, is run here
on a copy of the repository: `make` targets expanded with `make -n` (the real `make test` is what
CI runs), Snakemake targets planned with `--dry-run` (the fig. 4 target's jobs checked against
what the README says it runs), `python -m fakirplane` run for real. The few that need the network
or a built project are run, in their local form, by the test named for them in ``ELSEWHERE``.
"""

from __future__ import annotations

import re
import subprocess
import sys

import pytest
import yaml
from conftest import REPO, copy_repo, readme_blocks, run_snakemake, workflow_env
from test_workflow import planned_jobs

COMMAND = re.compile(r"^(make |\.venv/bin/|snakemake |snakedeploy |python3? )")
# Lines of the shell blocks that set up the shell rather than run the project.
SETUP = re.compile(r"^(#|set |cd |mkdir |[A-Z]+=)")
# Commands run, in their local form, by another test (file::test).
LOCKED_INSTALL = "test_first_try.py::test_lock_installs_exactly_the_versions_it_pins"
FIRST_TRY = "test_first_try.py::test_readme_module_path_builds_a_design_of_its_own"
ELSEWHERE = {
    "python3 -m venv .venv": LOCKED_INSTALL,
    # uv's pin installed by pip, uv's pin out of the lock, and uv installing the lock: the
    # README's module path runs them as printed; the pip lines after them, uv's fall-back, are
    # the locked venv's where uv cannot be had.
    ".venv/bin/pip install --require-hashes -r .venv/uv.txt": FIRST_TRY,
    "sed -n '/^uv==/": FIRST_TRY,
    ".venv/bin/uv pip install": FIRST_TRY,
    ".venv/bin/pip install --require-hashes": LOCKED_INSTALL,
    ".venv/bin/pip install --no-deps --no-build-isolation": LOCKED_INSTALL,
    "snakedeploy deploy-workflow": (
        "test_deploy.py::test_snakedeploy_deploys_the_config_template_but_not_from_a_local_clone"
    ),
    "git clone": FIRST_TRY,
    "git -C fakirplane": FIRST_TRY,
    "git submodule": (
        "test_first_try.py::test_readme_submodule_line_checks_out_the_recorded_commit"
    ),
    "snakemake --report results/report.html": (
        "test_workflow.py::test_report_holds_every_figure_and_table"
    ),
}


def _shell_lines(text: str) -> list[str]:
    joined = re.sub(r"\\\n\s*", " ", text)
    lines = [re.sub(r"\s+#.*$", "", line).strip() for line in joined.splitlines()]
    return [line for line in lines if line and not SETUP.match(line)]


def readme_commands() -> list[str]:
    """Every command of the README before "Read on": the lines of its shell blocks and its
    inline code that starts like a command, in order, each once."""
    found = []
    for _, language, text in readme_blocks():
        if language in ("console", "bash", "sh"):
            found += _shell_lines(text)
    prose = (REPO / "README.md").read_text(encoding="utf-8").split("\n## Read on")[0]
    prose = re.sub(r"```.*?```", "", prose, flags=re.S).replace("\n", " ")
    found += [m for m in re.findall(r"`([^`]+)`", prose) if COMMAND.match(m)]
    return list(dict.fromkeys(re.sub(r"\s+", " ", c) for c in found))


def _elsewhere(command: str) -> str | None:
    return next((test for prefix, test in ELSEWHERE.items() if command.startswith(prefix)), None)


COMMANDS = readme_commands()


def test_the_readme_shows_its_commands():
    # The two commands, the per-figure target, the check and a run on one's own logs at least.
    for expected in (
        "make paper",
        "make test",
        ".venv/bin/snakemake results/figures/fig4.pdf",
        ".venv/bin/python -m fakirplane check raw_data",
    ):
        assert expected in COMMANDS, COMMANDS


@pytest.mark.parametrize("command", [c for c in COMMANDS if _elsewhere(c)])
def test_commands_run_elsewhere_have_their_test(command):
    file, name = _elsewhere(command).split("::")
    source = (REPO / "tests" / file).read_text(encoding="utf-8")
    assert re.search(rf"^def {name}\(", source, flags=re.M), f"{file} has no {name}"


@pytest.fixture(scope="module")
def clean_copy(tmp_path_factory):
    return copy_repo(tmp_path_factory.mktemp("readme"))


def _runnable(command: str, work) -> list[str]:
    scenario = next(
        iter(yaml.safe_load((REPO / "config/config.yaml").read_text())["forest"]["scenarios"])
    )
    command = command.replace("/path/to/logs", str(work / "raw_data"))
    command = command.replace("<scenario>", scenario)
    return command.split()


@pytest.mark.e2e
@pytest.mark.parametrize("command", [c for c in COMMANDS if not _elsewhere(c)])
def test_readme_command_runs(command, clean_copy):
    words = _runnable(command, clean_copy)
    if words[0] == "make":
        # Expanded, not run: `make paper` is the default target's build (test_workflow) and
        # `make test` this suite.
        proc = subprocess.run(
            ["make", "-n", *words[1:], f"VENV={sys.prefix}"],
            cwd=REPO,
            capture_output=True,
            text=True,
        )
        assert proc.returncode == 0, proc.stderr
        assert proc.stdout.strip(), f"make -n {words[1:]} printed nothing"
        return
    if words[0].endswith("snakemake"):
        proc = run_snakemake(clean_copy, *words[1:], "--dry-run", "--quiet", "rules")
        assert proc.returncode == 0, proc.stderr[-3000:]
        jobs = planned_jobs(proc.stdout)
        assert jobs, proc.stdout
        if words[1:] == ["results/figures/fig4.pdf"]:
            # The README: "one `fits` job, then the `figure` job".
            assert jobs == {"fits": 1, "figure": 1}, jobs
        return
    assert words[0] == ".venv/bin/python", command
    proc = subprocess.run(
        [sys.executable, *words[1:]],
        cwd=clean_copy,
        capture_output=True,
        text=True,
        env=workflow_env(clean_copy),
        timeout=300,
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr
