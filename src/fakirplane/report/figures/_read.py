"""Reading a figure's input files into the tables its drawing function takes (in the figure
job only)."""

from __future__ import annotations

import pandas as pd

from ...gather import fits_table, group_results
from ...io.files import read_json, read_table


def fits_and_metadata(files) -> tuple[pd.DataFrame, dict]:
    """The fits table and the dataset metadata of the series files given as ``fits``."""
    results = group_results(read_json(p) for p in files["fits"])
    metadata = {d: meta for r in results for d, meta in r["metadata"].items()}
    return fits_table(results), metadata


def points(files) -> pd.DataFrame:
    """The points tables of the series files given as ``points``, stacked."""
    return pd.concat([read_table(p) for p in files["points"]], ignore_index=True)
