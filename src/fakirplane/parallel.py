"""Independent tasks (replicates, datasets) on several processes, with progress on stderr.

The one home of how the project's long commands spread their work:

- processes, not threads: the fits are Python-bound, so threads would share one core;
- one BLAS thread per process: the matrices are small (a series' normal equations are at most a
  few hundred wide), and two processes each starting a BLAS thread per core made the likelihood
  3-5 times slower on the 2-core machine than one thread each (``limit_blas_threads``);
- results in the order of the tasks, whatever order they finish in, so that a table written
  from them does not depend on the number of processes;
- progress from tqdm on stderr (done/total, rate, ETA), shown only when stderr is a terminal and
  the command is not ``--quiet``, so that logs and pipes stay clean.
"""

from __future__ import annotations

import multiprocessing
import os
import sys
from collections.abc import Callable, Iterable
from concurrent.futures import ProcessPoolExecutor, as_completed

from .words import plural

BLAS_THREAD_VARIABLES = (
    "OPENBLAS_NUM_THREADS",
    "OMP_NUM_THREADS",
    "MKL_NUM_THREADS",
    "BLIS_NUM_THREADS",
    "VECLIB_MAXIMUM_THREADS",
)


def limit_blas_threads() -> None:
    """One BLAS thread per process unless the caller's environment says otherwise.

    Only takes effect before numpy is first imported: the command line calls it first thing."""
    for name in BLAS_THREAD_VARIABLES:
        os.environ.setdefault(name, "1")


def available_cores() -> int:
    """The cores this process may run on (its CPU affinity, as Snakemake's --cores all)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def resolve_jobs(jobs: int | None) -> int:
    """``jobs`` processes; None or 0: every available core."""
    if jobs is None or jobs == 0:
        return available_cores()
    if jobs < 0:
        raise ValueError(f"jobs must be positive or 0 (every core), not {jobs}")
    return int(jobs)


def progress_shown(quiet: bool = False, stream=None) -> bool:
    """Progress is drawn only on a terminal and only when not asked to be quiet."""
    stream = sys.stderr if stream is None else stream
    isatty = getattr(stream, "isatty", None)
    return not quiet and bool(isatty and isatty())


def progress_bar(
    total: int, description: str = "", unit: str = "task", *, quiet=False, stream=None
):
    """A tqdm bar on ``stream`` (default stderr): done/total, rate and ETA, drawn only where
    ``progress_shown``; run_tasks draws its progress with it."""
    from tqdm import tqdm

    stream = sys.stderr if stream is None else stream
    return tqdm(
        total=total,
        desc=description or None,
        unit=unit,
        file=stream,
        disable=not progress_shown(quiet, stream),
        dynamic_ncols=True,
        smoothing=0.1,
    )


def row_done(bar, row: str) -> None:
    """One result's row of a table printed on stdout above ``bar`` (tqdm.write keeps the bar
    below it on a terminal), flushed so that a pipe has it at once, and the bar one step on."""
    bar.write(row, file=sys.stdout)
    sys.stdout.flush()
    bar.update()


def _context():
    # fork starts a worker in milliseconds and shares the parent's imports; where it does not
    # exist (or is unsafe, macOS), spawn.
    if sys.platform.startswith("linux"):
        return multiprocessing.get_context("fork")
    return multiprocessing.get_context("spawn")


def run_tasks(
    function: Callable,
    tasks: Iterable,
    *,
    jobs: int | None = None,
    description: str = "",
    unit: str = "task",
    quiet: bool = False,
    stream=None,
) -> list:
    """``[function(task) for task in tasks]`` on ``jobs`` processes (None: every core), with a
    progress bar on ``stream`` (default stderr) when it is a terminal and not ``quiet``.

    ``function`` and the tasks must pickle (a module-level function, plain data).  An exception
    in a task is raised here, after the other running tasks are cancelled."""
    tasks = list(tasks)
    jobs = max(1, min(resolve_jobs(jobs), len(tasks)))
    bar = progress_bar(len(tasks), description, unit, quiet=quiet, stream=stream)
    try:
        if jobs == 1:
            results = []
            for task in tasks:
                results.append(function(task))
                bar.update()
            return results
        results = [None] * len(tasks)
        with ProcessPoolExecutor(max_workers=jobs, mp_context=_context()) as pool:
            futures = {pool.submit(function, task): i for i, task in enumerate(tasks)}
            try:
                for future in as_completed(futures):
                    results[futures[future]] = future.result()
                    bar.update()
            except BaseException:
                for future in futures:
                    future.cancel()
                raise
        return results
    finally:
        bar.close()


def announce(count: int, unit: str, seconds_each: float, *, quiet=False, stream=None) -> str:
    """Say on ``stream`` (default stderr), before a long loop starts, how long it will take:
    '40 replicates, about 3 min on one free core', from the CPU seconds one takes (measured
    once; a machine busy with other work takes longer).  Returns the line; prints nothing
    when ``quiet``."""
    stream = sys.stderr if stream is None else stream
    text = (
        f"{plural(count, unit, in_words=False)}, about "
        f"{duration_text(count * seconds_each)} on one free core"
    )
    if not quiet:
        print(text, file=stream, flush=True)
    return text


def duration_text(seconds: float) -> str:
    """A rough duration for an announcement: '40 s', '3 min', '1.5 h'."""
    if seconds < 90:
        return f"{max(1, round(seconds))} s"
    if seconds < 90 * 60:
        return f"{round(seconds / 60)} min"
    return f"{seconds / 3600:.1f} h"
