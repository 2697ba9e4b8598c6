"""The bench's files: dataset.yaml, avalanches.csv and truth.json, with stable bytes."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from ..domain import RUNS_FILE, TRACES_DIR
from ..io.events import decimals
from ..io.events import format_avalanches as format_events
from ..io.files import plain_json_value
from ..io.traces import BALANCE_COLUMNS, RUNS_COLUMNS, TILT_COLUMNS, TRACE_COLUMNS
from .params import load_config
from .simulate import simulate_dataset
from .trace_features import declared_lag_s
from .traces import resolve_trace_options, simulate_traces, tilt_log_rows

# truth.json: fixed precision, stable text.
TRUTH_DIGITS = 10


def _yaml_scalar(value: Any) -> str:
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    if isinstance(value, (float, np.floating)):
        text = f"{float(value):.10g}"
        if "e" in text and "." not in text.split("e")[0]:
            mantissa, exponent = text.split("e")
            text = f"{mantissa}.0e{exponent}"  # YAML 1.1 reads "1e-05" as a string
        return text
    return json.dumps(str(value), ensure_ascii=False)  # a double-quoted YAML string


def format_metadata(metadata: dict) -> str:
    """dataset.yaml text: one `key: value` line per key, in the given order."""
    lines = [
        "# Synthetic dataset written by the fakirplane virtual bench (see raw_data/README.md).",
    ]
    lines += [f"{key}: {_yaml_scalar(value)}" for key, value in metadata.items()]
    return "\n".join(lines) + "\n"


def format_truth(truth: dict) -> str:
    """truth.json text: indented, with the avalanche table one row per line (diff-friendly)."""
    plain = plain_json_value(truth, TRUTH_DIGITS)
    table = plain.pop("avalanches", None)
    text = json.dumps(plain, indent=1, allow_nan=False)
    if table is not None:
        rows = ",\n".join("   " + json.dumps(row, allow_nan=False) for row in table["rows"])
        text = (
            text[: text.rindex("}")].rstrip()
            + ',\n "avalanches": {\n  "columns": '
            + json.dumps(table["columns"])
            + ',\n  "rows": [\n'
            + rows
            + "\n  ]\n }\n}"
        )
    return text + "\n"


def truth_points(truth: dict) -> pd.DataFrame:
    """The true (angle, h) of every start and stop point, in the points-table order and naming:
    run, avalanche, curve, angle_deg (true, unrounded), angle_recorded_deg, h_mm."""
    table = pd.DataFrame(truth["avalanches"]["rows"], columns=truth["avalanches"]["columns"])
    keep = ["run", "avalanche", "angle_deg", "angle_recorded_deg"]
    start = table[keep].assign(curve="start", h_mm=table["h_before_mm"])
    stop = table[keep].assign(curve="stop", h_mm=table["h_after_mm"])
    out = pd.concat([start, stop], ignore_index=True)
    out = out.sort_values(["run", "avalanche", "curve"], kind="stable").reset_index(drop=True)
    return out[["run", "avalanche", "curve", "angle_deg", "angle_recorded_deg", "h_mm"]]


def write_dataset(folder, metadata: dict, events: pd.DataFrame, truth: dict) -> None:
    """Write dataset.yaml, avalanches.csv and truth.json into folder (created if needed)."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    texts = {
        "dataset.yaml": format_metadata(metadata),
        "avalanches.csv": format_events(events, metadata),
        "truth.json": format_truth(truth),
    }
    for name, text in texts.items():
        (folder / name).write_bytes(text.encode("utf-8"))


def format_trace(trace: pd.DataFrame, options: dict, columns=TRACE_COLUMNS) -> str:
    """traces/run_<n>.csv text (or a log of some of its ``columns``): time to the sampling's
    decimals, angle and mass to the instruments' (a reading of -0 prints as 0)."""
    dt = decimals(1.0 / options["sampling_hz"])
    places = {
        # a jittered clock is time-stamped to the millisecond
        "time_s": 3 if options.get("sampling_jitter_s", 0) > 0 else min(max(dt, 1), 4),
        "angle_deg": decimals(options["angle_resolution_deg"]),
        "mass_g": decimals(options["balance_resolution_g"]),
    }
    cells = []
    for c in columns:
        values = trace[c].to_numpy(float)
        if c != "time_s":  # the time as sampled; the readings to their instruments' digits
            values = np.round(values, places[c]) + 0.0
        cells.append([f"{v:.{places[c]}f}" for v in values])
    lines = [",".join(columns)] + [",".join(row) for row in zip(*cells, strict=True)]
    return "\n".join(lines) + "\n"


def format_trace_files(run: int, trace: pd.DataFrame, options: dict) -> dict[str, str]:
    """{path under the dataset: text} of one run's trace: traces/run_<n>.csv, or with
    ``tilt_log_hz`` the balance's and the inclinometer's logs (run_<n>_balance.csv and
    run_<n>_tilt.csv)."""
    if not options["tilt_log_hz"]:
        return {f"{TRACES_DIR}/run_{run}.csv": format_trace(trace, options)}
    tilt = trace.iloc[tilt_log_rows(len(trace), options)]
    return {
        f"{TRACES_DIR}/run_{run}_balance.csv": format_trace(trace, options, BALANCE_COLUMNS),
        f"{TRACES_DIR}/run_{run}_tilt.csv": format_trace(tilt, options, TILT_COLUMNS),
    }


def trace_metadata(metadata: dict, options: dict) -> dict:
    """dataset.yaml of the same dataset given as traces: the trace instruments' resolutions, and
    the description saying so."""
    out = dict(metadata)
    out["description"] = metadata["description"] + " Given as balance and tilt traces."
    out["balance_resolution_g"] = options["balance_resolution_g"]
    out["angle_resolution_deg"] = options["angle_resolution_deg"]
    lag_s = declared_lag_s(options) if "firmware_filter_s" in options else 0.0
    if lag_s > 0:  # what the lab knows of its balance (its manual), declared
        out["balance_lag_s"] = round(lag_s, 3)
    return out


def write_trace_dataset(
    folder,
    metadata: dict,
    events: pd.DataFrame,
    truth: dict,
    seed: int,
    options: dict | None = None,
) -> None:
    """Write a simulated dataset as traces: dataset.yaml, runs.csv, traces/run_<n>.csv,
    truth.json and truth_traces.csv (the true onset and mass of every avalanche of the traces;
    the analysis never reads it)."""
    options = resolve_trace_options(options)
    runs, traces, trace_truth = simulate_traces(truth, events, options, seed)
    folder = Path(folder)
    (folder / TRACES_DIR).mkdir(parents=True, exist_ok=True)
    meta = trace_metadata(metadata, options)
    dm = decimals(options["balance_resolution_g"])
    run_lines = [",".join(RUNS_COLUMNS)] + [
        f"{int(r.run)},{r.pour_mass_g:.{dm}f},{r.residual_mass_g:.{dm}f},{r.residual_angle_deg:g}"
        for r in runs.itertuples(index=False)
    ]
    texts = {
        "dataset.yaml": format_metadata(meta),
        RUNS_FILE: "\n".join(run_lines) + "\n",
        "truth.json": format_truth({**truth, "trace_options": options}),
        "truth_traces.csv": trace_truth.to_csv(index=False, float_format="%.10g"),
    }
    for run, trace in traces.items():
        texts.update(format_trace_files(run, trace, options))
    for name, text in texts.items():
        (folder / name).write_bytes(text.encode("utf-8"))


def _simulate_and_write(task: tuple) -> str:
    did, params, seed, out_dir, trace_options = task
    metadata, events, truth = simulate_dataset(params, seed)
    if trace_options is None:
        write_dataset(Path(out_dir) / did, metadata, events, truth)
    else:
        write_trace_dataset(Path(out_dir) / did, metadata, events, truth, seed, trace_options)
    return did


def generate(
    path,
    out_dir,
    only: list[str] | None = None,
    jobs: int | None = 1,
    quiet: bool = True,
    traces: dict | None = None,
) -> list[str]:
    """Simulate every dataset of a parameter file into out_dir/<dataset_id>/; returns the ids.

    On ``jobs`` processes (None or 0: every core), with a progress bar on a terminal unless
    ``quiet``; each dataset has its own seed, so the bytes do not depend on ``jobs``.
    ``traces``: write the datasets as balance traces with these trace options (``{}``: the
    defaults) instead of event tables."""
    from ..parallel import run_tasks

    if traces is not None:
        traces = resolve_trace_options(traces)
    tasks = [
        (did, params, seed, str(out_dir), traces)
        for did, params, seed in load_config(path)
        if not only or did in only
    ]
    return run_tasks(
        _simulate_and_write, tasks, jobs=jobs, description="datasets", unit="dataset", quiet=quiet
    )
