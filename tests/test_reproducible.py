"""Reproducible builds: identical inputs give identical bytes, whatever the core count, the
checkout folder, or a build killed half-way and resumed.

Builds are compared file by file over their results:
  A. the shared ``built_repo`` build of the bundled data (2 cores);
  B. a clean build of the same in another folder with 1 core (the order in which jobs run and
     gather their series differs), up to its tables (`--omit-from figure`), then two figures
     drawn: the figure jobs are one process each, whatever the core count, and write through
     one writer (io.files.save_figure), so two of them stand for the writer's bytes; the
     manuscript's bytes across folders are tests/test_manuscript.py's, and the provenance,
     which lists every figure, is not compared;
  C. a build of the small configuration (.test/) up to its tables, killed with SIGKILL once its
     series' fits are written, then restarted with the same command, against the shared
     ``small_build`` (what is killed and redone does not need every dataset, nor the figures:
     none of their jobs can run before the fits are written, and their bytes are B's).
Every copy is made from the same source tree, so the builds compared have the same inputs. The
list of differing files is printed (and is the assertion message), since it says where a
non-deterministic writer is.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import time
from pathlib import Path

import pytest
from conftest import COPIED, REPO, SMALL_RUN, file_digests, snakemake, snakemake_cmd, workflow_env

pytestmark = [pytest.mark.e2e, pytest.mark.slow]

EPOCH = os.environ.get("SOURCE_DATE_EPOCH", "0")  # what built_repo used
BUILD_TIMEOUT_S = 900


def _env(workdir: Path) -> dict[str, str]:
    env = workflow_env(workdir)
    env["SOURCE_DATE_EPOCH"] = EPOCH
    return env


def _popen(workdir: Path, *args: str) -> subprocess.Popen:
    # A session of its own, so that the whole job tree can be killed at once.
    return subprocess.Popen(
        [*snakemake_cmd(), *args],
        cwd=workdir,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        env=_env(workdir),
        start_new_session=True,
    )


def _finish(proc: subprocess.Popen, timeout: float = BUILD_TIMEOUT_S) -> str:
    try:
        out, _ = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.communicate()
        pytest.fail(f"build did not finish within {timeout} s")
    assert proc.returncode == 0, out[-5000:]
    return out


def snapshot(source: Path, dest: Path) -> Path:
    """Copy what the workflow needs from another build's folder (same inputs, no results)."""
    dest.mkdir(parents=True, exist_ok=True)
    for name in COPIED:
        if (source / name).is_dir():
            # .test/ holds the small configuration's own build: its outputs stay behind
            built = ("results", "logs", ".snakemake") if name == ".test" else ()
            shutil.copytree(
                source / name, dest / name, ignore=shutil.ignore_patterns("__pycache__", *built)
            )
        elif (source / name).exists():
            shutil.copy2(source / name, dest / name)
    return dest


def digests(root: Path, results: str = "results") -> dict[str, str]:
    """SHA-256 of every file under root/results (none left out), by relative path."""
    return file_digests(root / results)


def differences(a: dict[str, str], b: dict[str, str]) -> list[str]:
    only_a = [f"{k} (only in the first build)" for k in sorted(set(a) - set(b))]
    only_b = [f"{k} (only in the second build)" for k in sorted(set(b) - set(a))]
    changed = [k for k in sorted(set(a) & set(b)) if a[k] != b[k]]
    return changed + only_a + only_b


def _report(label: str, diff: list[str], n_files: int) -> str:
    text = f"{label}: {len(diff)} of {n_files} files differ"
    if diff:
        text += ":\n  " + "\n  ".join(diff)
    print(text)
    return text


# The figures the 1-core build draws: the curves of the planes without nails (Fig. 2, of the
# grain sizes it shows) and the collapse (Fig. 6, every series' fits gathered).
SINGLE_CORE_FIGURES = ("fig2", "fig6")


@pytest.fixture(scope="session")
def single_core_build(built_repo, tmp_path_factory) -> tuple[Path, float]:
    work = snapshot(built_repo, tmp_path_factory.mktemp("build_1core"))
    started = time.monotonic()
    _finish(_popen(work, "--cores", "1", "--omit-from", "figure"))
    figures = [f"results/figures/{name}.pdf" for name in SINGLE_CORE_FIGURES]
    _finish(_popen(work, "--cores", "1", *figures))
    return work, time.monotonic() - started


def drawn_only(name: str) -> bool:
    """Whether a file of the full build is one the 1-core build makes: not a figure it did not
    draw, nor what follows the figures (the manuscript, the provenance that lists them)."""
    if name.startswith("figures/"):
        return name.split("/")[1].split(".")[0] in SINGLE_CORE_FIGURES
    return not name.startswith("manuscript/") and name != "provenance.json"


SMALL_RESULTS = ".test/results"
# The killed build is the small build but its figures and what follows them (the provenance,
# which lists them): the rerun still redoes the killed series job and every job after it.
RESUMED_RUN = [*SMALL_RUN, "--omit-from", "figure"]


@pytest.fixture(scope="session")
def resumed_build(small_build, tmp_path_factory) -> dict:
    """A 2-core build of the small configuration up to its tables, killed (SIGKILL to the whole
    process group) once its series' fits are written, then rerun.

    Snakemake leaves its lock behind after a SIGKILL; the rerun then asks for ``--unlock``.
    That is what a user is told to do, so the test does it too, and records that it had to.
    """
    work = snapshot(small_build, tmp_path_factory.mktemp("build_resumed"))
    series = work / SMALL_RESULTS / "series"
    proc = _popen(work, *RESUMED_RUN, "--cores", "2")
    deadline = time.monotonic() + BUILD_TIMEOUT_S
    while not list(series.glob("*/fits.json")):
        if proc.poll() is not None:
            pytest.fail("the build ended before it could be interrupted:\n" + proc.stdout.read())
        if time.monotonic() > deadline:
            os.killpg(proc.pid, signal.SIGKILL)
            pytest.fail("no fit appeared before the deadline")
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.communicate()
    results = work / SMALL_RESULTS
    at_kill = sorted(str(p.relative_to(results)) for p in results.rglob("*") if p.is_file())
    rerun = _popen(work, *RESUMED_RUN, "--cores", "2")
    out, _ = rerun.communicate(timeout=BUILD_TIMEOUT_S)
    needed_unlock = rerun.returncode != 0 and "--unlock" in out
    if needed_unlock:
        _finish(_popen(work, *RESUMED_RUN, "--unlock"))
        out = _finish(_popen(work, *RESUMED_RUN, "--cores", "2"))
    else:
        assert rerun.returncode == 0, out[-5000:]
    return {"work": work, "files_at_kill": at_kill, "needed_unlock": needed_unlock, "output": out}


def test_two_clean_builds_1_and_2_cores_are_byte_identical(built_repo, single_core_build):
    work, seconds = single_core_build
    a = {name: digest for name, digest in digests(built_repo).items() if drawn_only(name)}
    b = digests(work)
    print(f"clean 1-core build: {seconds:.1f} s, {len(b)} files under results/")
    diff = differences(a, b)
    assert not diff, _report("2-core build vs 1-core build in another folder", diff, len(a))
    for kind in (".csv", ".json", ".tex", ".png", ".pdf"):
        assert any(name.endswith(kind) for name in b), f"no {kind} file was built"
    assert {n for n in b if n.startswith("figures/")} == {
        f"figures/{name}.{ext}" for name in SINGLE_CORE_FIGURES for ext in ("pdf", "png", "csv")
    }


def test_build_killed_and_resumed_is_byte_identical(small_build, resumed_build):
    work = resumed_build["work"]
    at_kill = resumed_build["files_at_kill"]
    print(
        f"{len(at_kill)} files existed when the build was killed "
        f"({sum(1 for f in at_kill if f.endswith('fits.json'))} series fitted); "
        f"rerun needed --unlock first: {resumed_build['needed_unlock']}"
    )
    assert at_kill, "the build was killed before writing anything"
    clean, resumed = digests(small_build, SMALL_RESULTS), digests(work, SMALL_RESULTS)
    # The small build's files but those the run was not asked for, the figures and provenance.
    clean = {
        name: digest
        for name, digest in clean.items()
        if not name.startswith("figures/") and name != "provenance.json"
    }
    assert any(name.startswith("tables/") for name in clean), sorted(clean)
    # killed before the end: the rerun had work left to do
    assert len(at_kill) < len(clean), at_kill
    diff = differences(clean, resumed)
    assert not diff, _report("clean build vs killed-and-resumed build", diff, len(resumed))
    # Nothing half-written survived: no temporaries from the atomic writers, no marker left.
    leftovers = [p for p in (work / SMALL_RESULTS).rglob(".*") if p.is_file()]
    assert not leftovers, leftovers
    proc = snakemake(
        *RESUMED_RUN, "--cores", "1", "--dry-run", cwd=work, env=_env(work), timeout=300
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "Nothing to be done" in proc.stdout + proc.stderr


def test_make_clean_leaves_only_the_committed_results(single_core_build, tmp_path):
    """After a whole build, `make clean` removes every file the build made and nothing else."""
    work = tmp_path / "built"
    shutil.copytree(single_core_build[0], work, symlinks=True)
    shutil.copy2(REPO / "Makefile", work / "Makefile")
    made = [p for p in (work / "results").rglob("*") if p.is_file()]
    assert len(made) > 50 and (work / "logs").is_dir() and (work / ".snakemake").is_dir()
    proc = subprocess.run(["make", "clean"], cwd=work, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    committed = subprocess.run(
        ["git", "ls-files", "results"], cwd=REPO, capture_output=True, text=True, check=True
    ).stdout.split()
    left = sorted(str(p.relative_to(work)) for p in (work / "results").rglob("*") if p.is_file())
    assert left == sorted(committed)
    assert not (work / "logs").exists() and not (work / ".snakemake").exists()
    assert (work / "raw_data").is_dir() and (work / "src").is_dir()
