"""The kinds of entry of the manuscript's macros: how a value is written (:class:`Format`) and
one macro's registration (:class:`Macro`, :func:`registry`).  report.macros holds the registry
itself; the modules that compute the words of a design (report.design_macros) declare theirs
with these too."""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from typing import Any

from .latex import MISSING, NOT_IDENTIFIED, TexSafe, fmt, fmt_int, fmt_sig, macro_name, tex_escape

# --------------------------------------------------------------------------------------------
# Formats and entries
# --------------------------------------------------------------------------------------------

_KINDS = ("fixed", "significant", "text", "integer")


@dataclass(frozen=True)
class Format:
    """How a value is written: ``digits`` decimals (fixed), ``digits`` significant digits, text
    (escaped; a bool as yes/no) or an exact integer."""

    kind: str
    digits: int = 0

    def __post_init__(self) -> None:
        if self.kind not in _KINDS:
            raise ValueError(f"format kind must be one of {', '.join(_KINDS)}, not {self.kind!r}")

    def render(self, value: Any) -> TexSafe:
        if value is None:
            return TexSafe(MISSING)
        if self.kind == "fixed":
            return fmt(value, self.digits, missing=NOT_IDENTIFIED)
        if self.kind == "significant":
            return fmt_sig(value, self.digits, missing=NOT_IDENTIFIED)
        if self.kind == "integer":
            return fmt_int(value)
        return tex_escape(value)  # as in a template: strings escaped, bools yes/no


def fixed(digits: int) -> Format:
    return Format("fixed", digits)


def significant(digits: int) -> Format:
    return Format("significant", digits)


TEXT = Format("text")
INTEGER = Format("integer")


@dataclass(frozen=True)
class Macro:
    """One number (or phrase) of the text: ``\\<name>`` defined from ``compute(results)``."""

    key: str
    description: str
    format: Format
    compute: Callable[[Any], Any] = field(repr=False)  # of report.macros.Results
    name: str = field(init=False)  # the TeX name, without the backslash

    def __post_init__(self) -> None:
        object.__setattr__(self, "name", macro_name(self.key))


def registry(macros: Iterable[Macro]) -> dict[str, Macro]:
    """The macros by key; two entries with the same key or the same TeX name are an error."""
    by_key: dict[str, Macro] = {}
    by_name: dict[str, str] = {}
    for macro in macros:
        if macro.key in by_key:
            raise ValueError(f"macro key {macro.key!r} is registered twice")
        if macro.name in by_name:
            raise ValueError(
                f"macro keys {by_name[macro.name]!r} and {macro.key!r} both map to "
                f"\\{macro.name}; rename one"
            )
        by_key[macro.key] = macro
        by_name[macro.name] = macro.key
    return by_key
