"""The workflow on a real one-node SLURM cluster through snakemake-executor-plugin-slurm.

The cluster (munged, slurmctld, slurmd on 127.0.0.1) is installed and started by the scripts in
.ci/slurm/ and stopped by PID when the module ends. The run goes through the project's profile,
profiles/slurm; the only extra flags are the ones a cluster without slurmdbd needs.
"""

from __future__ import annotations

import os
import re
import signal
import subprocess
import threading
import time
from pathlib import Path

import pytest
import yaml
from conftest import REPO, SMALL_RUN, copy_of_build, copy_repo, run_snakemake, snakemake_cmd

pytestmark = [pytest.mark.e2e, pytest.mark.slow]

CI_SLURM = REPO / ".ci" / "slurm"
# The small end-to-end run (.test/): the three datasets of d_g = 0.75 mm, no validation, no
# manuscript. Its outputs are under <copy>/.test/results.
SMALL_CONFIG = Path(".test") / "config" / "config.yaml"
DATASETS = yaml.safe_load((REPO / SMALL_CONFIG).read_text())["include"]
TARGET = "results/tables/fits.csv"
# A small speed/accuracy study: 4 replicates of the fast method in one job (each job on the
# cluster is a Snakemake of its own, about as costly as the work here). It is written into the
# copies' config (copy_with_fast_study): a nested --config value would be merged into the
# configured study, and could not drop its methods.
FAST_STUDY = {
    "n_replicates": 4,
    "chunk_size": 4,
    "methods": {"covariance": [None]},
    # ...and the estimator study: 2 replicates of one small design, in one job.
    "estimators": {"chunk_size": 2, "method": "covariance"},
    "designs": {
        "tiny": {
            "grains": [0.75],
            "planes": [{"nail_diameter_mm": 2.0, "nail_spacing_mm": 7.0711}],
            "runs": 4,
            "n_replicates": 2,
        }
    },
    # ...and the trace detector's trade at its default condition only.
    "traces": {"default": {}},
    # Every replicate and the trade are drawn from this calibration (copy_with_fast_study): two of
    # the bundled grain sizes on the three planes, 6 datasets instead of 21. Which data the jobs
    # compute on does not change what is compared: the same jobs on SLURM and the workstation.
    "calibration": "../config/bench/two_grains.yaml",
}
# The grain sizes of config/bench/paper.yaml the calibration above keeps.
FAST_STUDY_GRAINS_MM = (0.75, 1.2)
CONFIG = SMALL_RUN
# This cluster has no slurmdbd, so sacct cannot report job states: poll squeue (slurm.conf keeps
# finished jobs for MinJobAge=300 s), and poll early, since these jobs last seconds.
LOCAL_CLUSTER_FLAGS = [
    "--slurm-status-command",
    "squeue",
    "--slurm-init-seconds-before-status-checks",
    "2",
    # The single node has 2 CPUs: a group job wider than that would pend forever.
    "--cores",
    "2",
]
RUN_LIMIT_S = 600  # a hung run is killed (SIGKILL) and fails the test instead of blocking CI


@pytest.fixture(scope="module")
def slurm_cluster(tmp_path_factory):
    if os.name != "posix" or not Path("/proc").is_dir():
        pytest.skip("a local SLURM cluster needs Linux")
    install = subprocess.run(
        ["bash", str(CI_SLURM / "install.sh")], capture_output=True, text=True, timeout=1200
    )
    if install.returncode == 3:
        pytest.skip(f"cannot install slurm-wlm and munge here: {install.stderr.strip()}")
    assert install.returncode == 0, install.stderr
    env = {**os.environ, "STATE": str(tmp_path_factory.mktemp("slurm_state"))}
    start = subprocess.run(
        ["bash", str(CI_SLURM / "start.sh")], capture_output=True, text=True, timeout=120, env=env
    )
    pids = {}
    try:
        assert start.returncode == 0, start.stderr
        pids = recorded_pids(Path(env["STATE"]))
        yield pids
    finally:
        subprocess.run(["bash", str(CI_SLURM / "stop.sh")], env=env, timeout=120, check=False)
    # stop.sh must really end what start.sh began (a zombie awaiting its reaper is ended too).
    still_running = [name for name, pid in pids.items() if process_name(pid) == name]
    assert still_running == [], f"daemons left running after stop.sh: {still_running}"


def recorded_pids(state: Path) -> dict[str, int]:
    """name -> PID of the daemons start.sh launched (munged is absent when one was running)."""
    lines = (state / "pids").read_text().splitlines()
    return {name: int(pid) for name, pid in (line.split() for line in lines)}


def process_name(pid: int) -> str | None:
    """The command name of a live (not zombie) process, else None."""
    try:
        status = Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return None
    fields = dict(line.split(":", 1) for line in status.splitlines() if ":" in line)
    if fields.get("State", "").strip().startswith("Z"):
        return None
    return fields["Name"].strip()


def start_on_slurm(workdir: Path, *args: str, limit_s: int = RUN_LIMIT_S):
    """snakemake through the SLURM profile, started and not waited on, killed outright past
    limit_s; its output goes to files beside workdir (a pipe nobody reads would fill and stall
    it).  Returns (process, its start time)."""
    command = [
        "timeout",
        "-s",
        "KILL",
        str(limit_s),
        *snakemake_cmd(),
        "--executor",
        "slurm",
        # As a workflow profile it replaces profiles/default (whose workstation settings would
        # otherwise override it key by key).
        "--workflow-profile",
        "profiles/slurm",
        *LOCAL_CLUSTER_FLAGS,
        *args,
    ]
    env = {**os.environ, "SOURCE_DATE_EPOCH": "0"}
    started = time.monotonic()
    with open(workdir.parent / f"{workdir.name}.out", "w") as out:
        with open(workdir.parent / f"{workdir.name}.err", "w") as err:
            proc = subprocess.Popen(
                command, cwd=workdir, stdout=out, stderr=err, text=True, env=env
            )
    proc.workdir = workdir
    # When it ended, whenever it is waited on (a run may be waited on long after it ended).
    proc.ended = []
    proc.waiter = threading.Thread(
        target=lambda: proc.ended.append((proc.wait(), time.monotonic())[1]), daemon=True
    )
    proc.waiter.start()
    return proc, started


def finish_on_slurm(proc: subprocess.Popen, started: float):
    """Wait for a run of start_on_slurm: (completed process, seconds from its start to its
    end)."""
    proc.waiter.join()  # it records the end once the process has ended
    workdir = proc.workdir
    stdout = (workdir.parent / f"{workdir.name}.out").read_text()
    stderr = (workdir.parent / f"{workdir.name}.err").read_text()
    done = subprocess.CompletedProcess(proc.args, proc.returncode, stdout, stderr)
    return done, proc.ended[0] - started


def stop_on_slurm(proc: subprocess.Popen) -> None:
    """End a run of start_on_slurm early: SIGTERM (timeout passes it on to Snakemake, which
    cancels its SLURM jobs), SIGKILL if it does not stop."""
    proc.terminate()
    try:
        proc.wait(timeout=60)
    except subprocess.TimeoutExpired:
        # timeout leads its own process group (it was not run --foreground): SIGKILL cannot be
        # passed on, so it goes to the whole group, Snakemake included.
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()


def copy_with_fast_study(dest: Path, built: Path | None = None) -> Path:
    """A copy of the repository, or of a finished build of it, with FAST_STUDY in its config."""
    work = copy_of_build(built, dest) if built else copy_repo(dest)
    config_file = work / SMALL_CONFIG
    config = yaml.safe_load(config_file.read_text())
    config["study"] = {**config.get("study", {}), **FAST_STUDY}
    config_file.write_text(yaml.safe_dump(config, sort_keys=False))
    bench = work / "config" / "bench"
    calibration = yaml.safe_load((bench / "paper.yaml").read_text())
    calibration["grains"] = [
        g for g in calibration["grains"] if g["grain_diameter_mm"] in FAST_STUDY_GRAINS_MM
    ]
    assert len(calibration["grains"]) == len(FAST_STUDY_GRAINS_MM)
    (bench / "two_grains.yaml").write_text(yaml.safe_dump(calibration, sort_keys=False))
    return work


def planned_outputs(workdir: Path, *targets: str) -> list[str]:
    """Every file the targets' jobs write under results/, as a run from nothing would write them
    (a dry run of all their jobs), relative to results/."""
    proc = run_snakemake(workdir, *targets, *CONFIG, "--dry-run", "--forceall")
    assert proc.returncode == 0, proc.stderr[-3000:]
    lines = [line.strip() for line in proc.stdout.splitlines()]
    files = {
        name.strip().removeprefix("results/")
        for line in lines
        if line.startswith("output:")
        for name in line.removeprefix("output:").split(",")
    }
    return sorted(files)


def result_files(workdir: Path) -> dict[str, bytes]:
    root = workdir / ".test" / "results"
    files = sorted(p for p in root.rglob("*") if p.is_file())
    return {str(p.relative_to(root)): p.read_bytes() for p in files}


def comparable(name: str, content: bytes) -> bytes | None:
    """What must match between two runs: all bytes, except where the study records wall times.

    The study's tables time each analysis (columns seconds*): every other column must still be
    identical. Its figure and the figure's data plot those times against the coverage error (the
    coverage itself is compared in the tables).
    """
    timed = name.startswith(("study/", "benchmarks/"))
    if not timed:
        return content
    if not name.endswith(".csv") or "figure" in name:
        return None
    rows = [line.split(",") for line in content.decode().splitlines()]
    keep = [i for i, column in enumerate(rows[0]) if "seconds" not in column]
    return "\n".join(",".join(row[i] for i in keep) for row in rows).encode()


def submitted_lines(log: str) -> list[str]:
    """The plugin's line per sbatch submission (it names the job's SLURM log folder)."""
    return [line for line in log.splitlines() if "has been submitted with SLURM jobid" in line]


def test_daemons_run_under_their_recorded_pids(slurm_cluster):
    assert {"slurmctld", "slurmd"} <= set(slurm_cluster)
    for name, pid in slurm_cluster.items():
        assert process_name(pid) == name
    nodes = subprocess.run(
        ["sinfo", "-h", "-N", "-o", "%N %t"], capture_output=True, text=True, timeout=30
    )
    assert nodes.stdout.split() == ["localhost", "idle"], nodes.stdout + nodes.stderr


FAILING_TARGET = "results/series/dg0.75/points.csv"
FAILING_LIMIT_S = 300


@pytest.fixture(scope="module")
def failing_run(slurm_cluster, tmp_path_factory):
    """A run through SLURM whose only job fails (a mass that is not a number, caught by the
    series job, not at parse time), started and not waited on: its waits on the plugin's status
    polls overlap the next test's runs instead of idling a core on their own.  Yields
    (process, start time); ended early if a test stops before it is waited on."""
    work = copy_repo(tmp_path_factory.mktemp("failing") / "broken")
    events = work / "raw_data" / DATASETS[0] / "avalanches.csv"
    lines = events.read_text().splitlines()
    run, event, angle, _mass = lines[2].split(",")[:4]
    lines[2] = f"{run},{event},{angle},not-a-mass"
    events.write_text("\n".join(lines) + "\n")
    started = start_on_slurm(work, FAILING_TARGET, *CONFIG, limit_s=FAILING_LIMIT_S)
    yield started
    if started[0].poll() is None:
        stop_on_slurm(started[0])


def test_slurm_run_equals_local_run(slurm_cluster, failing_run, small_build, tmp_path):
    """The targets built through SLURM from nothing against the same targets on the
    workstation: there, the fits come from the shared small build (made on the workstation from
    the same inputs; the study's settings do not enter them) and the run makes the study's jobs
    only."""
    local = copy_with_fast_study(tmp_path / "local", small_build)
    cluster = copy_with_fast_study(tmp_path / "cluster")
    targets = [TARGET, "study"]
    # The local run goes while the cluster run waits on SLURM's queue and its status polls.
    on_cluster = start_on_slurm(cluster, *targets, *CONFIG)
    try:
        expected = planned_outputs(local, *targets)
        proc = run_snakemake(local, *targets, *CONFIG)
    except BaseException:
        stop_on_slurm(on_cluster[0])
        raise
    if proc.returncode != 0:
        stop_on_slurm(on_cluster[0])
    assert proc.returncode == 0, proc.stderr[-3000:]
    ran = set(re.findall(r"^(?:local)?rule (\w+):", proc.stdout + proc.stderr, re.MULTILINE))
    assert not ran & {"fits", "collapse"}, ran  # the fits were the small build's
    proc, seconds = finish_on_slurm(*on_cluster)
    assert proc.returncode == 0, (
        f"exit {proc.returncode} after {seconds:.0f} s\n{proc.stderr[-5000:]}"
    )
    log = proc.stdout + proc.stderr
    # Really through SLURM: the series of the three datasets as one job (of the group "series"),
    # the collapse and the rest as jobs of their own.
    submitted = submitted_lines(log)
    series_jobs = [s for s in submitted if "/group_series" in s or "/rule_fits/" in s]
    assert len(series_jobs) == 1, log[-3000:]
    assert sum("/rule_study_chunk/" in line for line in submitted) == 1, log[-3000:]
    assert sum("/rule_estimators_chunk/" in line for line in submitted) == 1, log[-3000:]

    local_files, cluster_files = result_files(local), result_files(cluster)
    assert TARGET.removeprefix("results/") in cluster_files
    # The cluster made exactly the files of the targets' jobs; the local copy holds the rest of
    # the small build besides.
    assert sorted(cluster_files) == expected
    assert set(expected) <= set(local_files)
    assert "benchmarks/speed_accuracy.csv" in cluster_files
    differing = [
        name
        for name in expected
        if comparable(name, local_files[name]) != comparable(name, cluster_files[name])
    ]
    assert differing == [], f"SLURM outputs differ from the local run: {differing}"


def test_failing_job_is_reported_not_waited_on(failing_run):
    proc, seconds = finish_on_slurm(*failing_run)
    work = failing_run[0].workdir
    log = proc.stdout + proc.stderr
    assert proc.returncode not in (0, 124, 137, -9), f"exit {proc.returncode}\n{log[-3000:]}"
    assert seconds < FAILING_LIMIT_S - 10
    assert len(submitted_lines(log)) == 1, log[-3000:]
    assert "Error in group series" in log or "Error in rule fits" in log, log[-3000:]
    # The loader's readable message reaches the user through the failed job's log.
    assert "not-a-mass" in log or "mass_g" in log, log[-3000:]
    assert not (work / ".test" / FAILING_TARGET).exists()
