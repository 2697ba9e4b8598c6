"""Tasks on several processes (``fakirplane.parallel``): the same results in the same order
whatever the number of processes, errors raised, and progress on a terminal only."""

from __future__ import annotations

import io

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


def test_a_long_loop_announces_its_duration_from_its_cost_per_unit():
    stream = io.StringIO()
    line = parallel.announce(40, "replicate", 4.5, stream=stream)
    assert line == "40 replicates, about 3 min on one free core"
    assert stream.getvalue() == line + "\n"
    assert parallel.announce(1, "condition", 0.3, stream=stream) == (
        "1 condition, about 1 s on one free core"
    )
    quiet = io.StringIO()
    parallel.announce(5, "draw", 1.0, quiet=True, stream=quiet)
    assert quiet.getvalue() == ""


# The benchmarks that loop over replicates or conditions for more than a few seconds.
LONG_BENCHMARKS = (
    "contamination_choice", "detection_family", "detection_lag_qc", "few_planes_coverage",
    "influence_thresholds", "mass_error_sources", "outlier_stop_bias",
)  # fmt: skip


@pytest.mark.parametrize("name", LONG_BENCHMARKS)
def test_a_long_benchmark_draws_its_progress_with_the_one_bar_and_announces_its_time(name):
    """Progress is parallel.progress_bar's (a terminal only); none draws carriage-return lines
    of its own, and each says up front how long it will take."""
    import ast
    from pathlib import Path

    source = (Path(__file__).resolve().parents[1] / "benchmarks" / f"{name}.py").read_text()
    imported = {
        alias.name
        for node in ast.walk(ast.parse(source))
        if isinstance(node, ast.ImportFrom) and node.module == "fakirplane.parallel"
        for alias in node.names
    }
    assert {"announce", "progress_bar"} <= imported, imported
    for own_progress in ("isatty()", "\\r"):
        assert own_progress not in source, own_progress
    assert "announce(" in source and "progress_bar(" in source


def test_a_row_of_results_goes_to_stdout_and_moves_the_bar_on(capsys):
    shown = Terminal()
    with parallel.progress_bar(2, "rows", "condition", stream=shown) as bar:
        parallel.row_done(bar, "first row")
        assert bar.n == 1
    assert capsys.readouterr().out == "first row\n"
    assert "first row" not in shown.getvalue() and "1/2" in shown.getvalue()
