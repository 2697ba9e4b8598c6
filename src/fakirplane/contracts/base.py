"""The form every table contract takes: its columns, its text and flag columns, its float format.

No pandas at import time: the workflow reads this while it builds its job graph.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

# Significant digits of the numbers written to files.
ANALYSIS_DIGITS = 10
PLOTTED_DIGITS = 6
JSON_DIGITS = 12
FLOAT_FORMAT = f"%.{ANALYSIS_DIGITS}g"
PLOTTED_FLOAT_FORMAT = f"%.{PLOTTED_DIGITS}g"


@dataclass(frozen=True)
class Table:
    """One table: its columns in order, which of them hold text, and its float format.

    ``open_ended`` tables may carry further columns after the contracted ones (the points table
    keeps the extra columns of a raw log; the fits table its diagnostics). ``flag_columns`` are
    yes/no columns: ``io.files.read_table`` reads them as booleans (pandas' nullable
    ``boolean``, an empty cell NA) with ``domain.parse_flag``, so that a table read from disk
    has booleans whatever words wrote them.
    """

    name: str
    columns: tuple[str, ...]
    text_columns: tuple[str, ...] = ()
    float_format: str = FLOAT_FORMAT
    open_ended: bool = False
    flag_columns: tuple[str, ...] = ()

    def missing(self, present: Iterable[str]) -> list[str]:
        present = set(present)
        return [c for c in self.columns if c not in present]

    def ordered(self, present: Iterable[str]) -> list[str]:
        """The columns to write: the contracted ones, then (open-ended tables) the others."""
        present = list(present)
        extra = [c for c in present if c not in self.columns] if self.open_ended else []
        return [*self.columns, *extra]
