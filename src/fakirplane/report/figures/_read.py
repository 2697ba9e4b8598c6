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


def curve_tables(files) -> tuple[pd.DataFrame, dict, pd.DataFrame]:
    """(points, dataset metadata, fits) of the series files given: what the curves figures
    draw."""
    fits, metadata = fits_and_metadata(files)
    return points(files), metadata, fits


def collapse_tables(files) -> tuple[pd.DataFrame, dict]:
    """(collapse points, collapse summary) of the files given as ``points`` and ``summary``."""
    return read_table(files["points"]), read_json(files["summary"])
