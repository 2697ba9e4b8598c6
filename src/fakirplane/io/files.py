"""The only writers of results (atomic, byte-stable CSV, JSON and figures) and their readers.

Every file is written through a temporary file and a rename, so a killed job never leaves half a
file; tables follow their contract (``fakirplane.contracts``), so identical data give identical
bytes.
"""

from __future__ import annotations

import json
import math
import os
import sys
import tempfile
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..contracts import JSON_DIGITS, Table
from ..domain import parse_flag
from ..words import noun_for

if TYPE_CHECKING:
    import pandas as pd

# Fixed metadata: no dates or software versions, so the same figure gives the same bytes.
METADATA = {
    "pdf": {"Creator": None, "Producer": None, "CreationDate": None},
    "png": {"Software": None},
    "svg": {"Date": None},
}
DPI = 300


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


# ------------------------------------------------------------------------------------- tables


def table_text(frame: pd.DataFrame, table: Table) -> str:
    """CSV text of a table in its contracted column order and float format, Unix line ends."""
    missing = table.missing(frame.columns)
    if missing:
        raise ValueError(
            f"{table.name} table: missing {noun_for(len(missing), 'column')} {', '.join(missing)}"
        )
    frame = frame[table.ordered(frame.columns)]
    return frame.to_csv(index=False, float_format=table.float_format, lineterminator="\n")


def write_table(path: str | os.PathLike, frame: pd.DataFrame, table: Table) -> None:
    write_text(path, table_text(frame, table))


def read_table(path: str | os.PathLike, table: Table | None = None) -> pd.DataFrame:
    """Read a table written by ``write_table`` (empty cells are NaN); checks its columns."""
    import pandas as pd

    # Text columns stay text: a dataset id "007" keeps its zeros.
    text = {c: str for c in table.text_columns} if table is not None else None
    frame = pd.read_csv(path, keep_default_na=True, dtype=text)
    if table is not None:
        missing = table.missing(frame.columns)
        if missing and len(frame.columns):
            raise ValueError(f"{path}: not a {table.name} table, missing {', '.join(missing)}")
        for column in table.flag_columns:
            if column in frame.columns:
                flags = [parse_flag(v, missing=None) for v in frame[column]]
                frame[column] = pd.array(flags, dtype="boolean")
    return frame


# --------------------------------------------------------------------------------------- JSON


def plain_json_value(value: Any, digits: int) -> Any:
    """Numpy scalars, tuples and non-finite floats as JSON values, floats to ``digits`` digits."""
    if isinstance(value, dict):
        return {str(k): plain_json_value(v, digits) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [plain_json_value(v, digits) for v in value]
    # A numpy value exists only where numpy is loaded: a job writing plain values (the
    # provenance) does not import it for this (0.17 s of CPU).
    np = sys.modules.get("numpy")
    if np is not None and isinstance(value, np.ndarray):
        return [plain_json_value(v, digits) for v in value.tolist()]
    if isinstance(value, bool) or (np is not None and isinstance(value, np.bool_)):
        return bool(value)
    if np is not None and isinstance(value, np.integer):
        return int(value)
    if isinstance(value, float) or (np is not None and isinstance(value, np.floating)):
        value = float(value)
        if not math.isfinite(value):
            return None  # JSON has no NaN; null means "not available"
        return float(f"{value:.{digits}g}")
    if isinstance(value, Path):
        return str(value)
    return value


def json_text(data: Any, digits: int = JSON_DIGITS, sort_keys: bool = True) -> str:
    """Stable JSON text: fixed significant digits, null for non-finite numbers, and sorted keys
    unless their order is part of the document."""
    return (
        json.dumps(plain_json_value(data, digits), indent=2, sort_keys=sort_keys, allow_nan=False)
        + "\n"
    )


def write_json(
    path: str | os.PathLike, data: Any, digits: int = JSON_DIGITS, sort_keys: bool = True
) -> None:
    write_text(path, json_text(data, digits, sort_keys))


def read_json(path: str | os.PathLike) -> Any:
    with open(path, encoding="utf-8-sig") as handle:  # a byte-order mark is accepted
        return json.load(handle)


def nan_if_none(value: Any) -> float:
    return float("nan") if value is None else float(value)


# ------------------------------------------------------------------------------------ figures


def figure_bytes(fig, fmt: str, dpi: int = DPI, rc: Mapping | None = None) -> bytes:
    """A matplotlib figure as PDF, PNG or SVG bytes with fixed metadata (same figure, same bytes).

    ``rc``: the style the figure was drawn in, applied while saving too.
    """
    import io

    import matplotlib as mpl

    if fmt not in METADATA:
        raise ValueError(f"format must be one of {', '.join(METADATA)}, not {fmt!r}")
    metadata = METADATA[fmt]
    buffer = io.BytesIO()
    with mpl.rc_context(dict(rc or {})):
        fig.savefig(buffer, format=fmt, dpi=dpi, metadata=dict(metadata))
    return buffer.getvalue()


def save_figure_as(fig, path: str | os.PathLike, dpi: int = DPI, rc: Mapping | None = None):
    """Write a figure in the format its file name says (.pdf, .png or .svg)."""
    fmt = Path(path).suffix.lower().lstrip(".")
    write_bytes(path, figure_bytes(fig, fmt, dpi, rc))


def save_figure(
    fig,
    pdf_path: str | os.PathLike | None = None,
    png_path: str | os.PathLike | None = None,
    dpi: int = DPI,
    rc: Mapping | None = None,
) -> None:
    """Write a figure as a vector PDF and/or a PNG, atomically and byte-stable."""
    if pdf_path is not None:
        write_bytes(pdf_path, figure_bytes(fig, "pdf", dpi, rc))
    if png_path is not None:
        write_bytes(png_path, figure_bytes(fig, "png", dpi, rc))
