"""Shared fixtures: a throw-away copy of the repository in which the real workflow runs."""

from __future__ import annotations

import functools
import hashlib
import os
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest

from fakirplane.parallel import limit_blas_threads

# One BLAS thread per test process, as the command line and Snakemake's jobs have: two workers
# each starting a BLAS thread per core made a 400 x 400 collapse 30 times slower (13 s against
# 0.4 s, two processes at once on the 2-core machine). Before numpy is first imported.
limit_blas_threads()

# Python's bytecode cache on for every process the tests start, as on a default install (an
# environment may turn it off with PYTHONDONTWRITEBYTECODE): the jobs of a build in a copy then
# compile the copy's package once, not each job anew. __pycache__/ is ignored everywhere
# (.gitignore, the copies, and the watch of the workflow's clone by the README's module path,
# tests/test_first_try.py, which counts only the workflow's own writes).
os.environ.pop("PYTHONDONTWRITEBYTECODE", None)

import snakemake_process  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
COPIED = [
    "Snakefile",
    "workflow",
    "config",
    "raw_data",
    "manuscript",
    "profiles",
    "src",
    ".test",
    # The committed study tables: sources of the manuscript, as in a clone.
    "results/benchmarks",
]
# The small end-to-end run (.test/config/config.yaml: the three datasets of d_g = 0.75 mm); its
# outputs go under <copy>/.test/results.
SMALL_RUN = ["--directory", ".test"]


def copy_repo(dest: Path, raw_data: bool = True) -> Path:
    """Copy what the workflow needs (not results/, not .snakemake/) into dest."""
    dest.mkdir(parents=True, exist_ok=True)
    for name in COPIED:
        src = REPO / name
        if name == "raw_data" and not raw_data:
            continue
        if src.is_dir():
            (dest / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copytree(src, dest / name, ignore=shutil.ignore_patterns("__pycache__"))
        elif src.exists():
            shutil.copy2(src, dest / name)
    return dest


def snakemake_cmd() -> list[str]:
    return [str(Path(sys.executable).with_name("snakemake"))]


def workflow_env(workdir: Path) -> dict[str, str]:
    """The environment of a workflow run in a copy: the copy's own package is the one imported
    (and the one its rules list as code inputs), not the checkout's editable install."""
    env = dict(os.environ)
    env.setdefault("SOURCE_DATE_EPOCH", "0")
    if (Path(workdir) / "src" / "fakirplane").is_dir():
        env["PYTHONPATH"] = str(Path(workdir) / "src")
    return env


def snakemake(
    *args: str, cwd: Path, env: dict[str, str] | None = None, timeout: float = 900
) -> subprocess.CompletedProcess:
    """``snakemake *args`` run as a new process would run it (captured, text), forked from a
    server that has imported Snakemake already (tests/snakemake_process.py). Tests that kill a
    run or need its process id use snakemake_cmd() and subprocess instead."""
    return snakemake_process.run(list(args), cwd, env or dict(os.environ), timeout)


def run_snakemake(workdir: Path, *args: str, timeout: int = 900) -> subprocess.CompletedProcess:
    return snakemake("--cores", "2", *args, cwd=workdir, env=workflow_env(workdir), timeout=timeout)


def run_workflow_script(name: str, job) -> None:
    """workflow/scripts/<name>.py run in this process as Snakemake runs it, with ``job`` (a
    stand-in for the ``snakemake`` object: rule, input, output, params, log). The script's
    logging setup (io.script.run_script) is undone afterwards, so later tests log as before."""
    import logging
    import runpy

    handlers, level = logging.root.handlers[:], logging.root.level
    try:
        runpy.run_path(str(REPO / "workflow" / "scripts" / f"{name}.py"), {"snakemake": job})
    finally:
        for handler in logging.root.handlers:
            if handler not in handlers:
                handler.close()
        logging.root.handlers[:], logging.root.level = handlers, level


@functools.cache
def working_tree_commit() -> str:
    """A commit of the checkout's working tree as it is (tracked files and the untracked ones
    git does not ignore), made through a temporary index: the checkout's branch, index and
    files are left as they are."""
    with tempfile.TemporaryDirectory() as tmp:
        identity = {"GIT_AUTHOR_NAME": "tests", "GIT_AUTHOR_EMAIL": "tests@localhost"}
        identity |= {"GIT_COMMITTER_NAME": "tests", "GIT_COMMITTER_EMAIL": "tests@localhost"}
        env = {**os.environ, **identity, "GIT_INDEX_FILE": str(Path(tmp) / "index")}

        def git(*args: str) -> str:
            proc = subprocess.run(
                ["git", *args], cwd=REPO, env=env, capture_output=True, text=True, check=True
            )
            return proc.stdout.strip()

        git("read-tree", "HEAD")
        git("add", "--all")
        return git("commit-tree", git("write-tree"), "-p", "HEAD", "-m", "the working tree")


def fresh_clone(dest: Path) -> Path:
    """A `git clone` of the checkout as a new user gets it once the working tree is committed
    (working_tree_commit: on a clean checkout, HEAD's files)."""
    # --shared: the clone reads the checkout's objects, where the working tree's commit is.
    subprocess.run(
        ["git", "clone", "--quiet", "--shared", "--no-checkout", str(REPO), str(dest)], check=True
    )
    commit = working_tree_commit()
    subprocess.run(["git", "checkout", "--quiet", "--detach", commit], cwd=dest, check=True)
    return dest


BUILD_OUTPUT = "build_output.txt"
# The options `make paper` gives Snakemake besides --cores (Makefile, target paper).
PAPER_OPTIONS = ("--logger", "fakirplane")


@pytest.fixture(scope="session")
def built_repo(tmp_path_factory) -> Path:
    """One full build of the bundled data (manuscript included when TeX is present) in a fresh
    clone, by the command `make paper` runs; its output is kept beside it (BUILD_OUTPUT)."""
    work = fresh_clone(tmp_path_factory.mktemp("build") / "clone")
    proc = run_snakemake(work, *PAPER_OPTIONS)
    (work.parent / BUILD_OUTPUT).write_text(proc.stdout + proc.stderr, encoding="utf-8")
    assert proc.returncode == 0, proc.stderr[-5000:]
    return work


def copy_of_build(built: Path, dest: Path) -> Path:
    """A copy of a build whose outputs stay up to date (copy2 keeps their times), without the
    lock a run on the original may hold (the full build's, or the small one's under .test/)."""
    shutil.copytree(built, dest, symlinks=True)
    for workdir in (dest, dest / ".test"):
        shutil.rmtree(workdir / ".snakemake" / "locks", ignore_errors=True)
    return dest


@pytest.fixture(scope="session")
def small_build(tmp_path_factory) -> Path:
    """One build of the small configuration (.test/: outputs under <copy>/.test/results)."""
    work = copy_repo(tmp_path_factory.mktemp("small"))
    proc = run_snakemake(work, *SMALL_RUN)
    assert proc.returncode == 0, proc.stderr[-5000:]
    return work


def file_digests(folder: Path) -> dict[str, str]:
    """SHA-256 of every file under folder (none left out), by path relative to it."""
    return {
        str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(folder.rglob("*"))
        if p.is_file()
    }


def package_name(name: str) -> str:
    """A distribution's name as pip compares them (PEP 503)."""
    return re.sub(r"[-_.]+", "-", name).lower()


def locked_pins() -> dict[str, str]:
    """{name: version} of every pin of requirements.lock."""
    text = (REPO / "requirements.lock").read_text(encoding="utf-8")
    return {
        package_name(name): version
        for name, version in re.findall(r"^([A-Za-z0-9][A-Za-z0-9._-]*)==([^\s;]+)", text, re.M)
    }


# Session fixtures that run whole builds are built once per pytest-xdist worker: the tests that
# share one are sent to the same worker, so that `pytest -n 2` builds each of them once. Listed
# about longest first (their tests' times added up in a measured run; the README's project and
# the corpus come out close; docs/testing.md): a worker takes the next unit of
# work (a group, or one test outside any group) when it has two tests left, in the order the
# tests are collected, so with `--no-loadscope-reorder` (make test) the two longest start at
# once on the two workers and the short tests fill in at the end. Without that option xdist
# orders the units by their number of tests instead, and a one-test unit of a minute or more
# (the README's module path) could start last. The locked venv's tests use the README's
# venv (tests/test_first_try.py): they are the README's project's unit.
SHARED_BUILDS = (
    "built_repo",
    "slurm_cluster",
    "small_build",
    "corpus_runs",
    "newcomer",
)
# Shared builds whose tests go with another's unit: the SLURM run's workstation side starts from
# the small build, so both are made on one worker, once.
SAME_WORKER = {"small_build": "slurm_cluster"}


def _unit_rank(item) -> tuple[int, int]:
    """Where a test's unit of work comes in the order the workers take them: the shared builds
    in SHARED_BUILDS' order, then the other slow and end-to-end tests, then the rest."""
    groups = [mark.args[0] for mark in item.iter_markers("xdist_group") if mark.args]
    for rank, name in enumerate(SHARED_BUILDS):
        if name in groups:
            return rank, 0
    slow = any(item.get_closest_marker(m) for m in ("slow", "e2e"))
    return len(SHARED_BUILDS), 0 if slow else 1


def pytest_collection_modifyitems(config, items):
    for item in items:
        for name in SHARED_BUILDS:
            if name in getattr(item, "fixturenames", ()):
                item.add_marker(pytest.mark.xdist_group(SAME_WORKER.get(name, name)))
                break
    # sorted() is stable: within a unit, and among the tests of one rank, collection order stays.
    items.sort(key=_unit_rank)


def readme_blocks() -> list[tuple[str, str, str]]:
    """The fenced code blocks of the README before its "Read on" section, in order:
    (section heading, language, text)."""
    text = (REPO / "README.md").read_text(encoding="utf-8").split("\n## Read on")[0]
    blocks, heading, lines = [], "", iter(text.splitlines())
    for line in lines:
        if line.startswith("#"):
            heading = line.lstrip("#").strip()
        fence = re.match(r"\s*```(\w*)$", line)
        if fence:
            indent = len(line) - len(line.lstrip())
            body = []
            for inner in lines:
                if inner.strip() == "```":
                    break
                body.append(inner[indent:])
            blocks.append((heading, fence.group(1), "\n".join(body)))
    return blocks
