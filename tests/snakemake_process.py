"""Snakemake's command line run in a forked process that has imported Snakemake already.

A test starts Snakemake a hundred-odd times; a fresh interpreter spends about 1.4 s of CPU
importing Snakemake, its plugins and what they import, and collecting the plugins, before it
reads the Snakefile (a dry run of the bundled build: 1.8 s of CPU as a new process, 0.6 s
forked). ``run`` forks a child of a server process
(multiprocessing's forkserver) that has imported them once and collected the plugin registries
(tests/snakemake_preload.py), and in the child does what a new
``snakemake`` process would: its own session, working directory, environment and import path,
``sys.argv``, and stdout/stderr into files; then ``snakemake.cli.main``. The fakirplane package is
never imported by the server, so each run imports the copy's own sources (PYTHONPATH), as a
new process does. The jobs Snakemake starts are new processes as always.

This module is imported by the tests and the runs they fork: it imports nothing heavy itself.
"""

from __future__ import annotations

import multiprocessing
import multiprocessing.forkserver
import os
import signal
import subprocess
import sys
import tempfile
import threading
from pathlib import Path

_context = None
_starting = threading.Lock()  # the bad-input corpus starts its runs from two threads


def _server():
    global _context
    with _starting:
        if _context is None:
            _context = _start_server()
    return _context


def _start_server():
    context = multiprocessing.get_context("forkserver")
    context.set_forkserver_preload(["snakemake_preload"])
    # The server is a new interpreter, and Python 3.11's does not take this process's sys.path:
    # it finds snakemake_preload beside this file through PYTHONPATH, set for its start only.
    # (A preload module it cannot import is skipped without a word.)
    saved = os.environ.get("PYTHONPATH")
    here = str(Path(__file__).resolve().parent)
    os.environ["PYTHONPATH"] = os.pathsep.join(p for p in (here, saved) if p)
    try:
        multiprocessing.forkserver.ensure_running()
    finally:
        if saved is None:
            del os.environ["PYTHONPATH"]
        else:
            os.environ["PYTHONPATH"] = saved
    return context


def _child(args: list[str], cwd: str, env: dict[str, str], out: str, err: str) -> None:
    os.setsid()  # as start_new_session: the run and its jobs can be killed as one group
    os.chdir(cwd)
    os.environ.clear()
    os.environ.update(env)
    # What a new interpreter takes from its environment at start.
    extra = [p for p in env.get("PYTHONPATH", "").split(os.pathsep) if p]
    sys.path[:0] = extra
    sys.dont_write_bytecode = bool(env.get("PYTHONDONTWRITEBYTECODE"))
    sys.argv = ["snakemake", *args]
    for fd, path in ((1, out), (2, err)):
        handle = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC)
        os.dup2(handle, fd)
        os.close(handle)
    sys.stdout = open(1, "w", encoding="utf-8", buffering=1, closefd=False)  # noqa: SIM115
    sys.stderr = open(2, "w", encoding="utf-8", buffering=1, closefd=False)  # noqa: SIM115
    code = 0
    try:
        from snakemake.cli import main

        main(list(args))
    except SystemExit as exit_:
        code = exit_.code if isinstance(exit_.code, int) else (0 if exit_.code is None else 1)
    except BaseException:  # what the command line would print before exiting 1
        import traceback

        traceback.print_exc()
        code = 1
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)


def run(
    args: list[str], cwd: Path, env: dict[str, str], timeout: float
) -> subprocess.CompletedProcess:
    """``snakemake *args`` in ``cwd`` with ``env``, as subprocess.run(capture_output=True,
    text=True) would give it; past ``timeout`` s the run and its jobs are killed and
    subprocess.TimeoutExpired is raised."""
    if "forkserver" not in multiprocessing.get_all_start_methods():  # e.g. Windows
        command = [str(Path(sys.executable).with_name("snakemake")), *args]
        return subprocess.run(
            command, cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout
        )
    with tempfile.TemporaryDirectory(prefix="snakemake_run_") as tmp:
        out, err = os.path.join(tmp, "stdout"), os.path.join(tmp, "stderr")
        process = _server().Process(target=_child, args=(list(args), str(cwd), dict(env), out, err))
        process.start()
        process.join(timeout)
        if process.exitcode is None:
            try:
                os.killpg(process.pid, signal.SIGKILL)  # the run and the jobs it started
            except ProcessLookupError:
                process.kill()  # ended its session before it made one
            process.join()
            raise subprocess.TimeoutExpired(["snakemake", *args], timeout)
        # No files: the child failed before it ran Snakemake (multiprocessing printed why).
        texts = [
            Path(p).read_text(encoding="utf-8", errors="replace") if Path(p).exists() else ""
            for p in (out, err)
        ]
    return subprocess.CompletedProcess(["snakemake", *args], process.exitcode, *texts)
