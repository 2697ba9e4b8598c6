"""The pipeline's file edge: stable CSV/JSON writing and the wrapper every workflow script runs in.

Only this module and the loaders touch files; the science modules take and return data.
"""

from __future__ import annotations

import json
import logging
import math
import os
import sys
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from .errors import InputError

FLOAT_FORMAT = "%.10g"


def write_bytes(path: str | os.PathLike, data: bytes) -> None:
    """Write through a temporary file and rename, so a killed job never leaves half a file."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as handle:
            handle.write(data)
        # mkstemp creates the file private (0600); give it the usual permissions instead.
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def write_text(path: str | os.PathLike, text: str) -> None:
    write_bytes(path, text.encode("utf-8"))


def csv_text(frame: pd.DataFrame) -> str:
    """CSV with a fixed float format and Unix line ends: identical data give identical bytes."""
    return frame.to_csv(index=False, float_format=FLOAT_FORMAT, lineterminator="\n")


def write_csv(path: str | os.PathLike, frame: pd.DataFrame) -> None:
    write_text(path, csv_text(frame))


def read_csv(path: str | os.PathLike) -> pd.DataFrame:
    return pd.read_csv(path, keep_default_na=True)


def _plain(value: Any) -> Any:
    """Turn numpy scalars, tuples and non-finite floats into JSON-safe, stably printed values."""
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, np.ndarray):
        return [_plain(v) for v in value.tolist()]
    if isinstance(value, (np.bool_, bool)):
        return bool(value)
    if isinstance(value, (np.integer,)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        value = float(value)
        if not math.isfinite(value):
            return None  # JSON has no NaN; null means "not available"
        return float(f"{value:.12g}")
    if isinstance(value, Path):
        return str(value)
    return value


def json_text(data: Any) -> str:
    return json.dumps(_plain(data), indent=2, sort_keys=True, allow_nan=False) + "\n"


def write_json(path: str | os.PathLike, data: Any) -> None:
    write_text(path, json_text(data))


def read_json(path: str | os.PathLike) -> Any:
    with open(path, encoding="utf-8") as handle:
        return json.load(handle)


def nan_if_none(value: Any) -> float:
    return float("nan") if value is None else float(value)


def run_script(snakemake: Any, main: Callable[[Any], None]) -> None:
    """Run a workflow script: log to snakemake.log[0], and turn bad input into one clean message.

    An InputError is printed in full (to the log and to the terminal) and the job exits with
    status 1 and no traceback; Snakemake then removes the job's outputs.
    """
    log_path = snakemake.log[0] if len(snakemake.log) else None
    handlers: list[logging.Handler] = [logging.StreamHandler(sys.stderr)]
    if log_path:
        Path(log_path).parent.mkdir(parents=True, exist_ok=True)
        handlers.append(logging.FileHandler(log_path, mode="w", encoding="utf-8"))
    logging.basicConfig(level=logging.INFO, format="%(message)s", handlers=handlers, force=True)
    # Quiet third-party chatter (matplotlib font cache, PIL) in job logs.
    for noisy in ("matplotlib", "PIL", "fontTools"):
        logging.getLogger(noisy).setLevel(logging.WARNING)
    try:
        main(snakemake)
    except InputError as error:
        logging.getLogger("fakirplane").error("%s", error.render())
        sys.exit(1)
