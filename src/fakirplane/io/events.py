"""avalanches.csv: the weighings of each run, parsed and checked row by row.

The format is documented in raw_data/README.md. Every problem of a file is reported at once,
each with its line and column, what is wrong and how to fix it.
"""

from __future__ import annotations

import csv
import difflib
import io
import math
import re

import numpy as np
import pandas as pd

from ..contracts import RAW_EVENTS
from ..errors import InputError, Problem
from .plausibility import pour_problems
from .yamlsafe import in_file_order

REQUIRED_COLUMNS = RAW_EVENTS.columns
EVENTS = ("pour", "avalanche", "residual")
# Every avalanche angle below this, and the file is almost surely in radians (90 deg = 1.571 rad).
RADIANS_SUSPECT_BELOW = 1.6

_NUMBER = re.compile(r"^[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?$")
_THOUSANDS = re.compile(r"^[+-]?\d{1,3}(,\d{3})+(\.\d+)?$")
_DECIMAL_COMMA = re.compile(r"^[+-]?\d+,\d+$")
_NOT_FINITE = {"nan", "+nan", "-nan", "inf", "+inf", "-inf", "infinity", "+infinity", "-infinity"}


def _parse_number(raw: str) -> tuple[float | None, str | None, str | None]:
    """(value, what is wrong, fix) for one numeric cell."""
    s = raw.strip()
    if s == "":
        return None, "is empty", "write the value"
    if s.lower() in _NOT_FINITE:
        return (
            None,
            f"is '{s}', not a finite number",
            "write the measured value, or delete the row if the weighing is missing",
        )
    if _NUMBER.match(s):
        return float(s), None, None
    if _THOUSANDS.match(s):
        plain = s.replace(",", "")
        return (
            None,
            f"'{s}' has a thousands separator (or a decimal comma)",
            f"write it without separators, e.g. {plain}; use '.' as the decimal point",
        )
    if _DECIMAL_COMMA.match(s):
        return (
            None,
            f"'{s}' uses a decimal comma",
            f"use a decimal point: {s.replace(',', '.')}",
        )
    return None, f"'{s}' is not a number", "write a plain number such as 12.5 (decimal point '.')"


def _read_rows(text: str, filename: str, problems: list[Problem]):
    """Yield (line, fields) for every non-blank record, recording csv-level problems."""
    reader = csv.reader(io.StringIO(text, newline=""))
    start = 1
    while True:
        try:
            fields = next(reader)
        except StopIteration:
            return
        except csv.Error as error:
            problems.append(
                Problem(
                    filename,
                    f"cannot read the line: {error}",
                    "check quotes: a value with a comma must be in double quotes",
                    line=reader.line_num,
                )
            )
            return
        line, start = start, reader.line_num + 1
        if not fields or all(f.strip() == "" for f in fields):
            continue
        yield line, fields


def check_avalanches(text: str, filename: str, metadata: dict):
    problems: list[Problem] = []
    text = text.removeprefix("\ufeff")
    rows = list(_read_rows(text, filename, problems))
    layout_fix = "the first line names the columns: " + ",".join(REQUIRED_COLUMNS)
    if not rows:
        if not problems:
            problems.append(
                Problem(
                    filename, "file is empty", f"{layout_fix}; then one row per weighing", line=1
                )
            )
        return None, problems
    header_line, header = rows[0]
    header = [h.strip() for h in header]
    data_rows = rows[1:]
    if len(header) == 1 and (";" in header[0] or "\t" in header[0]):
        sep = "';'" if ";" in header[0] else "a tab"
        problems.append(
            Problem(
                filename,
                f"columns are separated by {sep}, not by commas",
                "save the file as comma-separated values (CSV with ',' and decimal '.')",
                line=header_line,
            )
        )
        return None, problems
    problems += _header_problems(header, header_line, data_rows, filename)
    if problems:
        return None, problems

    others = [h for h in header if h not in REQUIRED_COLUMNS]
    resolution_g = float(metadata.get("balance_resolution_g") or 0.1)
    last_line = data_rows[-1][0] if data_rows else None
    col = {name: header.index(name) for name in header}
    # (line, run, event, angle, mass, extras) with None for unusable cells
    records = []
    for line, fields in data_rows:
        record = _row_record(line, fields, header, col, others, last_line, filename, problems)
        if record is not None:
            records.append(record)
    problems += _structure_problems(records, filename, resolution_g)
    if "grain_diameter_mm" in metadata:  # a validated dataset.yaml, not the schema's defaults
        pours = [
            (r[0], r[1], r[4]) for r in records if r[2] == "pour" and r[4]
        ]  # 0: its own problem
        problems += pour_problems(pours, filename, metadata)
    if problems:
        return None, in_file_order(problems)
    frame = pd.DataFrame(
        {
            "run": pd.array([r[1] for r in records], dtype="int64"),
            "event": [r[2] for r in records],
            "angle_deg": np.array([r[3] for r in records], dtype=float),
            "mass_g": np.array([r[4] for r in records], dtype=float),
        }
    )
    # Extra columns keep the header's order; they are carried as text, never interpreted.
    for name in others:
        frame[name] = [r[5][name] for r in records]
    return frame, []


def _header_problems(header, header_line, data_rows, filename: str) -> list[Problem]:
    """Empty, repeated and missing column names, and a header without data rows."""
    problems: list[Problem] = []
    seen: dict[str, int] = {}
    for pos, name in enumerate(header, start=1):
        if name == "":
            problems.append(
                Problem(
                    filename,
                    f"column {pos} of the header has no name",
                    "name every column, or delete the empty one",
                    line=header_line,
                )
            )
        elif name in seen:
            problems.append(
                Problem(
                    filename,
                    f"column name '{name}' appears twice (columns {seen[name]} and {pos})",
                    "rename or delete one of them",
                    line=header_line,
                    column=name,
                )
            )
        else:
            seen[name] = pos
    others = [h for h in header if h not in REQUIRED_COLUMNS]
    for name in REQUIRED_COLUMNS:
        if name not in seen:
            close = difflib.get_close_matches(name, others, n=1, cutoff=0.5) or [
                h for h in others if h.lower() == name.lower()
            ]
            fix = f"rename column '{close[0]}' to '{name}'" if close else f"add a column '{name}'"
            problems.append(
                Problem(
                    filename,
                    f"required column '{name}' is missing",
                    fix,
                    line=header_line,
                    column=name,
                )
            )
    if not data_rows:
        problems.append(
            Problem(
                filename,
                "the file has a header but no data rows",
                "add one row per weighing: a pour, its avalanches and optionally a residual",
                line=header_line,
            )
        )
    return problems


def _row_record(line, fields, header, col, others, last_line, filename: str, problems: list):
    """One data row as (line, run, event, angle, mass, extras), None for a cell that cannot be
    used (its problem added to ``problems``); None for a row of the wrong length.  ``col``:
    each column's index in ``header``."""
    if len(fields) < len(header):
        if line == last_line:
            what = (
                f"the last line has {len(fields)} of {len(header)} fields: the file looks cut off"
            )
            fix = "complete the last line (or delete it) and check the file was fully saved"
        else:
            what = f"line has {len(fields)} fields, the header has {len(header)}"
            fix = "add the missing values; an empty cell still needs its comma"
        problems.append(Problem(filename, what, fix, line=line))
        return None
    if len(fields) > len(header):
        problems.append(
            Problem(
                filename,
                f"line has {len(fields)} fields, the header has {len(header)}; a comma inside "
                "a number (decimal comma '12,5' or thousands separator '1,234.5') splits it",
                "use '.' as the decimal point and no thousands separator, or quote text "
                "containing commas",
                line=line,
            )
        )
        return None
    run = None
    raw_run = fields[col["run"]].strip()
    value, what, fix = _parse_number(raw_run)
    if what is None and (value != int(value) or value < 0):
        what, fix = f"'{raw_run}' is not a non-negative whole number", "number runs 1, 2, 3..."
    if what is not None:
        problems.append(Problem(filename, f"run {what}", fix, line=line, column="run"))
    else:
        run = int(value)
    event = fields[col["event"]].strip()
    if event not in EVENTS:
        close = difflib.get_close_matches(event.lower(), EVENTS, n=1, cutoff=0.5)
        fix = f"did you mean '{close[0]}'?" if close else f"use one of {', '.join(EVENTS)}"
        problems.append(
            Problem(filename, f"unknown event '{event}'", fix, line=line, column="event")
        )
        event = None
    raw_angle = fields[col["angle_deg"]]
    angle = None
    if event == "residual" and raw_angle.strip() == "":
        angle = math.nan  # the plane angle at the final weighing is not needed
    else:
        value, what, fix = _parse_number(raw_angle)
        if what is None and not 0.0 <= value < 90.0:
            what = f"{value:g} is outside [0, 90) degrees"
            fix = "give the plane angle from the horizontal in degrees"
        if what is not None:
            problems.append(
                Problem(filename, f"angle_deg {what}", fix, line=line, column="angle_deg")
            )
        else:
            angle = value
    mass = None
    value, what, fix = _parse_number(fields[col["mass_g"]])
    if what is None and value < 0:
        what, fix = f"{value:g} is negative", "masses are weighed amounts in grams, >= 0"
    if what is None and event == "pour" and value == 0:
        what, fix = "is 0 for a pour", "give the mass poured on the plane in grams"
    if what is not None:
        problems.append(Problem(filename, f"mass_g {what}", fix, line=line, column="mass_g"))
    else:
        mass = value
    extras = {h: fields[col[h]] for h in others}
    return (line, run, event, angle, mass, extras)


def _runs_of(records, filename: str, problems: list) -> dict[int, list]:
    """The records by run, in file order; a run whose rows are not together is a problem."""
    runs: dict[int, list] = {}
    order: list[int] = []
    for rec in records:
        run = rec[1]
        if run is None:
            continue
        if run in runs and order[-1] != run:
            problems.append(
                Problem(
                    filename,
                    f"run {run} continues here after run {order[-1]} started",
                    "keep the rows of a run together, in the order they were weighed",
                    line=rec[0],
                    column="run",
                )
            )
        if run not in runs:
            runs[run] = []
        order.append(run)
        runs[run].append(rec)

    return runs


def _pour_problems(run, recs, pours, filename: str) -> list[Problem]:
    """One pour, first, on the horizontal plane."""
    problems: list[Problem] = []
    if not pours:
        problems.append(
            Problem(
                filename,
                f"run {run} has no pour row",
                f"add a row '{run},pour,0,<poured mass in g>' as the first row of run {run}",
                line=recs[0][0],
                column="event",
            )
        )
    else:
        if recs[0][2] != "pour" and recs[0][2] is not None:
            problems.append(
                Problem(
                    filename,
                    f"the pour of run {run} is not its first row (first row: line {recs[0][0]})",
                    "move the pour row to the top of the run",
                    line=pours[0][0],
                    column="event",
                )
            )
        for extra in pours[1:]:
            problems.append(
                Problem(
                    filename,
                    f"run {run} has a second pour (first on line {pours[0][0]})",
                    "give each pour its own run number, or delete the duplicate row",
                    line=extra[0],
                    column="event",
                )
            )
        for p in pours:
            if p[3] is not None and p[3] != 0.0:
                problems.append(
                    Problem(
                        filename,
                        f"pour at angle_deg {p[3]:g}: grains are poured on the horizontal plane",
                        "set angle_deg to 0 for pour rows",
                        line=p[0],
                        column="angle_deg",
                    )
                )
    return problems


def _order_problems(run, recs, filename: str) -> list[Problem]:
    """The residual last, and the avalanche angles never decreasing."""
    problems: list[Problem] = []
    residual_line = None
    for r in recs:
        if residual_line is not None:
            problems.append(
                Problem(
                    filename,
                    f"'{r[2]}' row after the residual of run {run} (line {residual_line})",
                    "the residual is the last weighing of a run: move it to the end, or "
                    "start a new run number",
                    line=r[0],
                    column="event",
                )
            )
        elif r[2] == "residual":
            residual_line = r[0]
    prev = None
    for r in recs:
        if r[2] != "avalanche" or r[3] is None:
            continue
        if prev is not None and r[3] < prev[3]:
            problems.append(
                Problem(
                    filename,
                    f"avalanche angle {r[3]:g} is below the previous avalanche's "
                    f"{prev[3]:g} (line {prev[0]}) in run {run}",
                    "angles never decrease within a run while the plane is tilted: "
                    "check the row order and the run number",
                    line=r[0],
                    column="angle_deg",
                )
            )
        prev = r
    return problems


def _mass_problems(run, recs, pours, filename: str, resolution_g: float) -> list[Problem]:
    """The cumulative outflow never above the pour by more than the balance explains."""
    problems: list[Problem] = []
    if len(pours) == 1 and pours[0][4] is not None:
        poured = pours[0][4]
        outflow, weighings = 0.0, 1
        for r in recs:
            if r[2] != "avalanche" or r[4] is None:
                continue
            outflow += r[4]
            weighings += 1
            tolerance = weighings * resolution_g
            if outflow > poured + tolerance:
                problems.append(
                    Problem(
                        filename,
                        f"run {run}: cumulative outflow {outflow:.6g} g exceeds "
                        f"the poured {poured:.6g} g by more than the balance explains "
                        f"({weighings} weighings x {resolution_g:g} g = "
                        f"{tolerance:.6g} g)",
                        "check the pour mass, this mass and the run numbers (a missing "
                        "pour row merges two runs)",
                        line=r[0],
                        column="mass_g",
                    )
                )
                break
    return problems


def _structure_problems(records, filename: str, resolution_g: float) -> list[Problem]:
    """Run-level rules: pour first and once, residual last, angles non-decreasing, mass bound."""
    problems: list[Problem] = []
    runs = _runs_of(records, filename, problems)
    for run, recs in runs.items():
        pours = [r for r in recs if r[2] == "pour"]
        problems += _pour_problems(run, recs, pours, filename)
        problems += _order_problems(run, recs, filename)
        problems += _mass_problems(run, recs, pours, filename, resolution_g)
    angles = [r for r in records if r[2] == "avalanche" and r[3] is not None]
    if angles and all(0.0 < r[3] < RADIANS_SUSPECT_BELOW for r in angles):
        problems.append(
            Problem(
                filename,
                f"every avalanche angle is below {RADIANS_SUSPECT_BELOW}: the angles "
                "look like radians",
                "convert to degrees (multiply by 180/pi = 57.2958)",
                line=angles[0][0],
                column="angle_deg",
            )
        )
    return problems


def parse_avalanches(text: str, filename: str, metadata: dict) -> pd.DataFrame:
    """Parse and check the text of an avalanches.csv.

    Returns the events (columns run, event, angle_deg, mass_g, then any extra columns as text),
    in file order. ``metadata`` supplies balance_resolution_g for the outflow bound. Raises
    InputError listing every problem of the file.
    """
    frame, problems = check_avalanches(text, filename, metadata)
    if problems:
        raise InputError(problems, title=f"invalid {filename}")
    return frame


def decimals(resolution: float) -> int:
    """The decimals an instrument of this resolution prints (0.1 -> 1, 0.01 -> 2, 1 -> 0)."""
    for n in range(10):
        scaled = resolution * 10**n
        if abs(scaled - round(scaled)) < 1e-9 * max(1.0, scaled):
            return n
    return 10


def format_avalanches(events: pd.DataFrame, metadata: dict) -> str:
    """avalanches.csv text; angles and masses printed to their instrument's decimals (the
    metadata's resolutions), so that a written log reads as the instruments showed it."""
    da = decimals(float(metadata.get("angle_resolution_deg") or 0.1))
    dm = decimals(float(metadata.get("balance_resolution_g") or 0.1))
    lines = [",".join(REQUIRED_COLUMNS)]
    for run, event, angle, mass in events[list(REQUIRED_COLUMNS)].itertuples(index=False):
        lines.append(f"{int(run)},{event},{float(angle):.{da}f},{float(mass):.{dm}f}")
    return "\n".join(lines) + "\n"
