"""Tasks on several processes (``fakirplane.parallel``): the same results in the same order
whatever the number of processes, errors raised, and progress on a terminal only."""

from __future__ import annotations

import fcntl
import io
import os
import pty
import struct
import subprocess
import sys
import termios

import pytest

from fakirplane import parallel


def square(x):
    return x * x


def fail_on_three(x):
    if x == 3:
        raise ValueError("three")
    return x


class Terminal(io.StringIO):
    def isatty(self):
        return True


@pytest.mark.parametrize("jobs", [1, 2, 0])
def test_results_come_in_task_order_whatever_the_processes(jobs):
    assert parallel.run_tasks(square, range(7), jobs=jobs, quiet=True) == [x * x for x in range(7)]


def test_a_failed_task_raises_its_error():
    with pytest.raises(ValueError, match="three"):
        parallel.run_tasks(fail_on_three, range(6), jobs=2, quiet=True)


def test_progress_is_drawn_on_a_terminal_and_not_when_quiet_or_piped():
    shown = Terminal()
    parallel.run_tasks(square, range(3), jobs=1, description="squares", stream=shown)
    assert "squares" in shown.getvalue() and "3/3" in shown.getvalue()
    for stream, quiet in ((Terminal(), True), (io.StringIO(), False)):
        parallel.run_tasks(square, range(3), jobs=1, stream=stream, quiet=quiet)
        assert stream.getvalue() == ""


def test_jobs_zero_is_every_core_and_negative_is_refused():
    assert parallel.resolve_jobs(0) == parallel.available_cores() >= 1
    assert parallel.resolve_jobs(3) == 3
    with pytest.raises(ValueError, match="positive"):
        parallel.resolve_jobs(-1)


def test_durations_read_as_people_say_them():
    assert [parallel.duration_text(s) for s in (0.2, 40, 200, 7200)] == [
        "1 s",
        "40 s",
        "3 min",
        "2.0 h",
    ]


# ------------------------------------------------------------------ the checked answer's bar

# The priors typed out (the planner's defaults come from results/collapse.json otherwise).
DIRECT = (
    "--theta1-start-deg 25.4 --theta2-start-deg 46.9 --lambda-start-over-d 0.947 "
    "--theta1-stop-deg 22.7 --theta2-stop-deg 46.3 --lambda-stop-over-d 1.053 "
    "--collapse-slope 5.5"
).split()
PLAN = [
    sys.executable,
    "-m",
    "fakirplane",
    "plan",
    "--grain-diameters-mm",
    "0.75",
    "--plane",
    "2",
    "7.0711",
    "--runs",
    "4",
    *DIRECT,
    "--check",
    "2",
    "--jobs",
    "2",
]


def _stderr_on_a_terminal(command, cwd) -> tuple[int, str, str]:
    """Run with stderr on a pseudo-terminal (stdout a pipe): exit code, stdout, stderr."""
    leader, follower = pty.openpty()
    # a terminal of 100 columns (a fresh pseudo-terminal has none)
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
    code, stdout, stderr = _stderr_on_a_terminal(PLAN, tmp_path)
    assert code == 0, stderr
    assert "2 checked replicates, about" in stderr and "--check 0" in stderr
    assert "2/2" in stderr and ("replicate/s" in stderr or "s/replicate" in stderr)
    assert "Checked answer (2 replicates" in stdout
    piped = subprocess.run(PLAN, capture_output=True, text=True, cwd=tmp_path, timeout=300)
    assert piped.returncode == 0, piped.stderr
    assert "2/2" not in piped.stderr and "\r" not in piped.stderr
    assert "2 checked replicates, about" in piped.stderr  # the announcement stays
    quiet = subprocess.run(
        [*PLAN, "--quiet"], capture_output=True, text=True, cwd=tmp_path, timeout=300
    )
    assert quiet.returncode == 0 and quiet.stderr == ""
    assert quiet.stdout.split("Wall time")[0] == piped.stdout.split("Wall time")[0]
