"""The bench's files: dataset.yaml, avalanches.csv and truth.json, with stable bytes."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from ..io.files import plain_json_value
from .params import EVENT_COLUMNS, load_config
from .simulate import decimals, simulate_dataset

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


def format_events(events: pd.DataFrame, metadata: dict) -> str:
    """avalanches.csv text; angles and masses printed to their instrument's decimals."""
    da = decimals(float(metadata.get("angle_resolution_deg", 0.1)))
    dm = decimals(float(metadata.get("balance_resolution_g", 0.1)))
    lines = [",".join(EVENT_COLUMNS)]
    for run, event, angle, mass in events[EVENT_COLUMNS].itertuples(index=False):
        lines.append(f"{int(run)},{event},{float(angle):.{da}f},{float(mass):.{dm}f}")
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


def _simulate_and_write(task: tuple) -> str:
    did, params, seed, out_dir = task
    write_dataset(Path(out_dir) / did, *simulate_dataset(params, seed))
    return did


def generate(
    path, out_dir, only: list[str] | None = None, jobs: int | None = 1, quiet: bool = True
) -> list[str]:
    """Simulate every dataset of a parameter file into out_dir/<dataset_id>/; returns the ids.

    On ``jobs`` processes (None or 0: every core), with a progress bar on a terminal unless
    ``quiet``; each dataset has its own seed, so the bytes do not depend on ``jobs``."""
    from ..parallel import run_tasks

    tasks = [
        (did, params, seed, str(out_dir))
        for did, params, seed in load_config(path)
        if not only or did in only
    ]
    return run_tasks(
        _simulate_and_write, tasks, jobs=jobs, description="datasets", unit="dataset", quiet=quiet
    )
