"""A dataset given as traces: ``runs.csv`` (one row per pour) and ``traces/run_<n>.csv`` (the
balance and the tilt against time), parsed and checked.

The format is documented in raw_data/README.md.  Every problem of every file is reported at
once, each with its file, its rows and the fix; a problem repeated on many rows is one message
listing the first rows.
"""

from __future__ import annotations

import hashlib
import io
import re
from pathlib import Path

import numpy as np
import pandas as pd

from ..domain import RUNS_FILE, TRACES_DIR
from ..errors import Problem
from ..words import noun_for, plural
from .trace_masses import check_masses, check_range

RUNS_COLUMNS = ("run", "pour_mass_g", "residual_mass_g", "residual_angle_deg")
TRACE_COLUMNS = ("time_s", "angle_deg", "mass_g")
# A run may instead be given as the two instruments' own logs, on the same clock.
BALANCE_COLUMNS = ("time_s", "mass_g")
TILT_COLUMNS = ("time_s", "angle_deg")
ONE_FILE, BALANCE, TILT = "trace", "balance", "tilt"
TRACE_NAME = re.compile(r"^run_(\d+)(?:_(balance|tilt))?\.csv$")
# The run number as runs.csv writes it: no leading zeros (run_02.csv is not run 2's trace).
# A trace of 10 Hz over a quarter of an hour is ~300 kB; 50 MB is a day at 100 Hz.
MAX_TRACE_BYTES = 50_000_000
MIN_TRACE_ROWS = 10
# A time step this many times the trace's median step is a gap in the recording.
GAP_FACTOR = 5.0
# The tilt never goes back; an inclinometer's noise may, by less than this.
ANGLE_DROP_TOLERANCE_DEG = 0.1
# A trace ends this far below the angle runs.csv says the tilt reached: the recording stopped.
SHORT_TRACE_TOLERANCE_DEG = 0.5
SHOWN_ROWS = 5
MAX_RUN = 1_000_000


def _rows_text(lines: np.ndarray) -> str:
    shown = ", ".join(str(int(x)) for x in lines[:SHOWN_ROWS])
    more = f" and {len(lines) - SHOWN_ROWS} more" if len(lines) > SHOWN_ROWS else ""
    return f"{noun_for(len(lines), 'line')} {shown}{more}"


def _read_csv(path: Path, columns: tuple[str, ...], problems: list[Problem], limit: int):
    """The file's columns as floats and the file line of each row, the rows whose cells are all
    numbers (every other row reported, so that the rest is checked too); None when the file
    cannot be read at all."""
    if not path.is_file():
        return None, None
    size = path.stat().st_size
    if size > limit:
        problems.append(
            Problem(str(path), f"file is {size} bytes (limit {limit})", "check the file")
        )
        return None, None
    raw = path.read_bytes()
    try:
        text = raw.decode("utf-8").removeprefix("\ufeff")
    except UnicodeDecodeError:
        problems.append(Problem(str(path), "file is not UTF-8 text", "save it as UTF-8"))
        return None, None
    try:
        frame = pd.read_csv(
            io.StringIO(text),
            dtype=str,
            keep_default_na=False,
            skip_blank_lines=False,
            index_col=False,  # a trailing comma on every row is an empty column, not an index
        )
    except (pd.errors.ParserError, pd.errors.EmptyDataError) as error:
        problems.append(
            Problem(
                str(path),
                f"cannot read the file as CSV: {str(error).strip()}",
                "one header line, then comma-separated values with '.' as decimal point",
            )
        )
        return None, None
    frame.columns = [str(c).strip() for c in frame.columns]
    repeated = sorted({c for c in frame.columns if list(frame.columns).count(c) > 1})
    if repeated:
        problems.append(
            Problem(
                str(path),
                f"{noun_for(len(repeated), 'column')} named twice: {', '.join(repeated)}",
                "keep one column of each name",
                line=1,
            )
        )
        return None, None
    missing = [c for c in columns if c not in frame.columns]
    if missing:
        header = ",".join(frame.columns)
        fix = "the first line names the columns: " + ",".join(columns)
        if any(c.endswith("_kg") for c in frame.columns):
            fix += " (masses in grams, not kilograms)"
        elif len(frame.columns) == 1 and (";" in header or "\t" in header):
            fix = "save the file as comma-separated values (',' between columns, '.' decimals)"
        problems.append(
            Problem(
                str(path),
                f"missing {noun_for(len(missing), 'column')} {', '.join(missing)} "
                f"(header: {header})",
                fix,
                line=1,
            )
        )
        return None, None
    blank = (frame[list(columns)] == "").all(axis=1).to_numpy()
    frame = frame[~blank]
    lines = np.nonzero(~blank)[0] + 2  # the header is line 1
    values = {}
    for column in columns:
        cells = frame[column].str.strip()
        numbers = pd.to_numeric(cells, errors="coerce").to_numpy(float)
        bad = ~np.isfinite(numbers)
        if bad.any():
            first = cells[bad].iloc[0]
            what = "empty" if first == "" else f"'{first}'"
            problems.append(
                Problem(
                    str(path),
                    f"{plural(int(bad.sum()), 'cell', in_words=False)} not a finite number "
                    f"({_rows_text(lines[bad])}; "
                    f"the first is {what})",
                    "write a plain number with '.' as decimal point in every cell; delete the "
                    "rows of a missing reading",
                    column=column,
                )
            )
        values[column] = numbers
    finite = np.all([np.isfinite(v) for v in values.values()], axis=0)
    return {k: v[finite] for k, v in values.items()}, lines[finite]


def read_runs(path: Path, problems: list[Problem]) -> pd.DataFrame | None:
    """runs.csv checked: run numbers unique integers >= 1, masses >= 0, the residual not above
    the pour, angles in 0-90 degrees."""
    if not path.is_file():
        problems.append(
            Problem(
                str(path),
                "missing: a dataset given as traces needs runs.csv beside traces/",
                "add runs.csv (run, pour_mass_g, residual_mass_g, residual_angle_deg)",
            )
        )
        return None
    start = len(problems)
    values, lines = _read_csv(path, RUNS_COLUMNS, problems, 1_000_000)
    if values is None:
        return None
    runs = values["run"]
    bad = (runs < 1) | (runs != np.round(runs)) | (runs > MAX_RUN)
    if bad.any():
        problems.append(
            Problem(
                str(path),
                f"run numbers must be integers from 1 to {MAX_RUN} ({_rows_text(lines[bad])})",
                "number the runs 1, 2, 3, ...",
                column="run",
            )
        )
    seen, dupes = set(), []
    for run, line in zip(runs, lines, strict=True):
        if run in seen:
            dupes.append(line)
        seen.add(run)
    if dupes:
        problems.append(
            Problem(
                str(path),
                f"run numbers repeated ({_rows_text(np.array(dupes))})",
                "one row per run",
                column="run",
            )
        )
    for column in ("pour_mass_g", "residual_mass_g"):
        bad = values[column] < 0
        if bad.any():
            problems.append(
                Problem(
                    str(path),
                    f"negative mass ({_rows_text(lines[bad])})",
                    "masses are weighed in grams, >= 0",
                    column=column,
                )
            )
    bad = values["residual_mass_g"] > values["pour_mass_g"]
    if bad.any():
        problems.append(
            Problem(
                str(path),
                f"residual above the pour ({_rows_text(lines[bad])})",
                "check the two masses of these runs",
                column="residual_mass_g",
            )
        )
    bad = (values["residual_angle_deg"] < 0) | (values["residual_angle_deg"] > 90)
    if bad.any():
        problems.append(
            Problem(
                str(path),
                f"angle outside 0-90 degrees ({_rows_text(lines[bad])})",
                "the angle the tilt reached, in degrees",
                column="residual_angle_deg",
            )
        )
    if len(problems) > start:
        return None
    frame = pd.DataFrame(values)
    frame["run"] = frame["run"].astype(int)
    return frame


def check_trace(
    values: dict, lines: np.ndarray, run: pd.Series, path: str, range_g: float | None = None
) -> list[Problem]:
    """The problems of one parsed trace against its row of runs.csv (``range_g``: the
    balance's range, dataset.yaml's balance_range_g, when declared)."""
    t, angle, mass = values["time_s"], values["angle_deg"], values["mass_g"]
    if len(t) < MIN_TRACE_ROWS:
        return [_too_few(len(t), path, "a trace")]
    problems = _check_times(t, lines, path)
    problems += _check_angles(angle, lines, path)
    short = bool(_check_reach(angle, lines, run, path))
    problems += check_range(mass, lines, run, path, range_g)
    problems += check_masses(t, mass, lines, run, path, short)
    return problems + _check_reach(angle, lines, run, path)


def _too_few(n: int, path: str, what: str, why: str = "") -> Problem:
    return Problem(path, f"only {n} readings", f"{what} has at least {MIN_TRACE_ROWS} rows{why}")


def _sampling_step(t: np.ndarray) -> float:
    dt = np.diff(t)
    return float(np.median(dt[dt > 0])) if (dt > 0).any() else 0.0


def _check_times(t: np.ndarray, lines: np.ndarray, path: str) -> list[Problem]:
    """Time increasing, without gaps."""
    problems: list[Problem] = []
    dt = np.diff(t)
    back = np.nonzero(dt <= 0)[0]
    if len(back):
        problems.append(
            Problem(
                path,
                f"time does not increase ({_rows_text(lines[back + 1])})",
                "one row per reading in the order taken; remove repeated rows",
                column="time_s",
            )
        )
    step = _sampling_step(t)
    gaps = np.nonzero(dt > GAP_FACTOR * step)[0] if step > 0 else np.array([], int)
    if len(gaps):
        longest = float(dt[gaps].max())
        problems.append(
            Problem(
                path,
                f"gaps in the recording: {plural(len(gaps), 'step', in_words=False)} longer than "
                f"{GAP_FACTOR:g} x the "
                f"sampling step of {step:.3g} s, the longest {longest:.3g} s "
                f"({_rows_text(lines[gaps + 1])})",
                "record without interruption; an avalanche during a gap cannot be placed",
                column="time_s",
            )
        )
    return problems


def _check_angles(angle: np.ndarray, lines: np.ndarray, path: str) -> list[Problem]:
    """The tilt never goes back (beyond the inclinometer's noise)."""
    drop = np.maximum.accumulate(angle) - angle
    falling = np.nonzero(drop > ANGLE_DROP_TOLERANCE_DEG)[0]
    if not len(falling):
        return []
    return [
        Problem(
            path,
            f"the angle decreases, by up to {float(drop.max()):.3g} deg "
            f"({_rows_text(lines[falling])})",
            "the plane is only ever tilted up during a run; check the inclinometer's sign "
            "and that the trace holds one run",
            column="angle_deg",
        )
    ]


def _check_reach(angle: np.ndarray, lines: np.ndarray, run: pd.Series, path: str) -> list:
    """The recording lasts as long as the run: up to the angle runs.csv says it reached."""
    reached = float(run["residual_angle_deg"])
    if float(angle.max()) >= reached - SHORT_TRACE_TOLERANCE_DEG:
        return []
    return [
        Problem(
            path,
            f"the trace ends at {float(angle.max()):.4g} deg, but runs.csv says the tilt "
            f"reached {reached:.4g} deg: the recording stopped before the run did",
            "give the whole run's trace, or correct residual_angle_deg in runs.csv",
            line=int(lines[-1]),
        )
    ]


def joined_logs(paths: dict[str, Path], run: pd.Series, problems: list[Problem]):
    """A run given as two logs, the balance's (time_s, mass_g) and the inclinometer's (time_s,
    angle_deg) on the same clock, checked each and joined on the balance's times: the tilt at
    every weighing, interpolated linearly between the inclinometer's readings (it needs to
    cover the balance's whole span).  The trace frame, or None when there are problems."""
    balance_path, tilt_path = str(paths[BALANCE]), str(paths[TILT])
    start = len(problems)
    balance, balance_lines = _read_csv(paths[BALANCE], BALANCE_COLUMNS, problems, MAX_TRACE_BYTES)
    tilt, tilt_lines = _read_csv(paths[TILT], TILT_COLUMNS, problems, MAX_TRACE_BYTES)
    if balance is None or tilt is None:
        return None
    t, mass = balance["time_s"], balance["mass_g"]
    tilt_t, angle = tilt["time_s"], tilt["angle_deg"]
    if len(t) < MIN_TRACE_ROWS:
        problems.append(_too_few(len(t), balance_path, "a balance log"))
    else:
        problems += _check_times(t, balance_lines, balance_path)
        problems += check_range(mass, balance_lines, run, balance_path, None)
        problems += check_masses(t, mass, balance_lines, run, balance_path)
    if len(tilt_t) < MIN_TRACE_ROWS:
        why = ": the tilt between two readings is taken as straight"
        problems.append(_too_few(len(tilt_t), tilt_path, "a tilt log", why))
    else:
        problems += _check_times(tilt_t, tilt_lines, tilt_path)
        problems += _check_angles(angle, tilt_lines, tilt_path)
    if len(problems) > start:
        return None
    outside = np.nonzero((t < tilt_t[0]) | (t > tilt_t[-1]))[0]
    if len(outside):
        problems.append(
            Problem(
                balance_path,
                f"{plural(len(outside), 'weighing', in_words=False)} outside the span of "
                "the tilt log "
                f"{paths[TILT].name} ({tilt_t[0]:.6g}-{tilt_t[-1]:.6g} s): "
                f"{_rows_text(balance_lines[outside])}",
                "record the tilt over the whole run, on the same clock as the balance",
                column="time_s",
            )
        )
        return None
    joined = tilt_at(t, tilt_t, angle)
    # What the analysis sees is the joined trace: it must reach the angle the run reached (a
    # balance log that stopped early, beside a tilt log that went on, is a short trace).
    problems += _check_reach(joined, balance_lines, run, balance_path)
    if len(problems) > start:
        return None
    return pd.DataFrame({"time_s": t, "angle_deg": joined, "mass_g": mass})


def tilt_at(time_s: np.ndarray, tilt_time_s: np.ndarray, tilt_deg: np.ndarray) -> np.ndarray:
    """The tilt at each of the balance's times, from the tilt log's readings on the same clock:
    linear between the two readings around it (the one home of this join, the bench's too)."""
    return np.interp(time_s, tilt_time_s, tilt_deg)


def read_traces(
    folder: Path, range_g: float | None = None
) -> tuple[pd.DataFrame | None, dict, list[Problem]]:
    """runs.csv and the traces/ of a dataset folder, checked together.  A run's trace is one
    file, traces/run_<n>.csv (time_s, angle_deg, mass_g), or the two instruments' logs on one
    clock, traces/run_<n>_balance.csv (time_s, mass_g) and traces/run_<n>_tilt.csv (time_s,
    angle_deg), joined on the balance's times (``joined_logs``).

    Returns (runs, {run: trace frame}, problems); the frames are None or empty when there are
    problems.  ``traces_digest`` identifies the files."""
    problems: list[Problem] = []
    runs = read_runs(folder / RUNS_FILE, problems)
    trace_dir = folder / TRACES_DIR
    files: dict[int, dict[str, Path]] = {}
    if not trace_dir.is_dir():
        problems.append(
            Problem(
                str(trace_dir),
                "missing: a dataset given as traces needs a traces/ folder",
                "add traces/run_<n>.csv, one per row of runs.csv",
            )
        )
    else:
        files = _trace_files(trace_dir, problems)
    traces: dict[int, pd.DataFrame] = {}
    if runs is not None and trace_dir.is_dir():
        listed = set(runs["run"])
        for run in sorted(listed - set(files)):
            problems.append(
                Problem(
                    str(folder / RUNS_FILE),
                    f"run {run} has no trace (traces/run_{run}.csv, or run_{run}_balance.csv "
                    f"and run_{run}_tilt.csv)",
                    "add its trace, or remove the run from runs.csv",
                )
            )
        for run in sorted(set(files) - listed):
            problems.append(
                Problem(
                    ", ".join(str(p) for p in files[run].values()),
                    f"run {run} is not in runs.csv",
                    "add its pour and residual to runs.csv, or remove the trace",
                )
            )
        by_run = runs.set_index("run")
        for run in sorted(listed & set(files)):
            paths = files[run]
            if ONE_FILE not in paths:
                if BALANCE in paths and TILT in paths:
                    joined = joined_logs(paths, by_run.loc[run], problems)
                    if joined is not None:
                        traces[run] = joined
                continue
            path = paths[ONE_FILE]
            values, lines = _read_csv(path, TRACE_COLUMNS, problems, MAX_TRACE_BYTES)
            if values is None:
                continue
            problems += check_trace(values, lines, by_run.loc[run], str(path), range_g)
            traces[run] = pd.DataFrame(values)
    if problems:
        return None, {}, problems
    return runs, traces, []


def _trace_files(trace_dir: Path, problems: list[Problem]) -> dict[int, dict[str, Path]]:
    """{run: {kind: path}} of traces/: each run's one trace, or its balance and tilt logs (every
    misnamed, repeated, mixed or unpaired file reported)."""
    files: dict[int, dict[str, Path]] = {}
    for path in sorted(trace_dir.iterdir()):
        match = TRACE_NAME.match(path.name)
        if not match:
            problems.append(
                Problem(
                    str(path),
                    "not a trace file name",
                    "name each run's trace run_<n>.csv (n: its run in runs.csv), or its two "
                    "logs run_<n>_balance.csv and run_<n>_tilt.csv; or move the file out of "
                    "traces/",
                )
            )
            continue
        number = match.group(1)
        if number != str(int(number)):
            problems.append(
                Problem(
                    str(path),
                    f"not a trace file name: the run number {number} has a leading zero",
                    f"name it {path.name.replace('run_' + number, f'run_{int(number)}', 1)} "
                    "(run_<n>.csv, n as runs.csv writes it)",
                )
            )
            continue
        if not path.is_file():
            problems.append(
                Problem(
                    str(path),
                    "named as a trace but not a file",
                    "a run's trace is a CSV file; move the folder out of traces/",
                )
            )
            continue
        run, kind = int(match.group(1)), match.group(2) or ONE_FILE
        own = files.setdefault(run, {})
        if kind in own:
            problems.append(
                Problem(
                    str(path),
                    f"a second {'trace' if kind == ONE_FILE else kind + ' log'} of run {run} "
                    f"(beside {own[kind].name})",
                    "keep one trace per run",
                )
            )
            continue
        own[kind] = path
    for run, own in sorted(files.items()):
        if ONE_FILE in own and len(own) > 1:
            logs = ", ".join(own[k].name for k in (BALANCE, TILT) if k in own)
            problems.append(
                Problem(
                    str(own[ONE_FILE]),
                    f"run {run} is given both as one trace and as separate logs ({logs})",
                    "keep one form: the one trace, or the balance and tilt logs",
                )
            )
        elif ONE_FILE not in own:
            have, lack = (BALANCE, TILT) if BALANCE in own else (TILT, BALANCE)
            if lack not in own:
                problems.append(
                    Problem(
                        str(own[have]),
                        f"the {have} log of run {run} has no {lack} log beside it "
                        f"(traces/run_{run}_{lack}.csv)",
                        f"add the run's {lack} log, or give the run as one trace run_{run}.csv",
                    )
                )
    return files


def traces_digest(folder: Path) -> str:
    """One SHA-256 of a traces dataset's raw files (runs.csv and every traces/run_*.csv):
    of the lines '<name> <SHA-256 of its bytes>', in name order, so that it identifies exactly
    the traces analysed."""
    files = [folder / RUNS_FILE, *sorted((folder / TRACES_DIR).glob("run_*.csv"))]
    lines = [
        f"{p.relative_to(folder).as_posix()} {hashlib.sha256(p.read_bytes()).hexdigest()}"
        for p in files
        if p.is_file()
    ]
    return hashlib.sha256("\n".join(lines).encode("utf-8")).hexdigest()
