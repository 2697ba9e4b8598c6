"""TeX safety and formatting: escaped data strings, stable numbers, macro names, the templates.

Every LaTeX file the pipeline writes is rendered through the jinja2 environment made here.

Safety model.  The templates use LaTeX-safe delimiters (``\\VAR{...}``, ``\\BLOCK{...}``,
``\\#{...}`` comments, ``%%`` line statements) and ``StrictUndefined``, so a misspelt variable is an
error, not an empty cell.  Autoescaping is off because the output *is* TeX, but every ``\\VAR{}``
passes through :func:`_finalize`: a plain ``str`` (a dataset id, a description, a material name, a
quantity label: anything that comes from data or metadata) is escaped with :func:`tex_escape`;
only :class:`TexSafe` strings, which the report layer builds itself from numbers, go through
unchanged; a raw float is refused so that every number in a written file has an explicit, stable
format.  Escaping turns the backslash into ``\\textbackslash{}``, so ``\\input``, ``\\write18``
or ``\\catcode`` in a description print as text and are never executed.

Templates are read from the installed package (:mod:`fakirplane.resources`), never from a path
relative to the source tree.
"""

from __future__ import annotations

import math
import re
import unicodedata
from typing import Any

import jinja2
import numpy as np
import pandas as pd

from .. import resources
from ..domain import parse_flag

__all__ = [
    "TexSafe",
    "NOT_IDENTIFIED",
    "MISSING",
    "tex_escape",
    "as_float",
    "as_bool",
    "decimals_of",
    "fmt",
    "fmt_int",
    "fmt_sig",
    "fmt_general",
    "fmt_ci",
    "macro_name",
    "make_env",
    "render_string",
    "render_template",
]

NOT_IDENTIFIED = "n.i."  # a parameter the data cannot pin (see the table notes)
MISSING = "--"  # not applicable or not available


class TexSafe(str):
    """A string that is already valid TeX (built from numbers by the report layer); never escaped
    again."""

    __slots__ = ()


# --------------------------------------------------------------------------------------------
# Escaping
# --------------------------------------------------------------------------------------------

_SPECIALS = {
    "\\": r"\textbackslash{}",
    "{": r"\{",
    "}": r"\}",
    "$": r"\$",
    "&": r"\&",
    "#": r"\#",
    "%": r"\%",
    "_": r"\_",
    "^": r"\textasciicircum{}",
    "~": r"\textasciitilde{}",
    # Not special to TeX, but misprinted (or made into ligatures) by text fonts.
    "<": r"\textless{}",
    ">": r"\textgreater{}",
    "|": r"\textbar{}",
    # Quotes would become typographic (or ligatures); print them as typed.
    "`": r"\`{}",  # the grave glyph of the text font (\textasciigrave needs extra fonts)
    "'": r"\textquotesingle{}",
}

# Characters outside Latin-1 that data plausibly contain; written as commands so that pdflatex
# needs no extra Unicode set-up.
_UNICODE = {
    "\u2013": "--",
    "\u2014": "---",
    "\u2018": "`",
    "\u2019": "'",
    "\u201c": "``",
    "\u201d": "''",
    "\u2026": r"\dots{}",
    "\u2212": r"\ensuremath{-}",
    "\u221a": r"\ensuremath{\surd}",
    "\u221e": r"\ensuremath{\infty}",
    "\u2248": r"\ensuremath{\approx}",
    "\u2264": r"\ensuremath{\leq}",
    "\u2265": r"\ensuremath{\geq}",
    "\u00b5": r"\ensuremath{\mu}",
    "\u03bc": r"\ensuremath{\mu}",
}
_GREEK = (
    "alpha beta gamma delta epsilon zeta eta theta iota kappa lambda mu nu xi omicron pi rho "
    "varsigma sigma tau upsilon phi chi psi omega"
).split()
for _i, _name in enumerate(_GREEK):
    _lower = chr(0x03B1 + _i)
    _UNICODE.setdefault(
        _lower, r"\ensuremath{o}" if _name == "omicron" else "\\ensuremath{\\" + _name + "}"
    )
for _upper, _name in zip(
    "\u0393\u0394\u0398\u039b\u039e\u03a0\u03a3\u03a6\u03a8\u03a9",
    "Gamma Delta Theta Lambda Xi Pi Sigma Phi Psi Omega".split(),
    strict=True,
):
    _UNICODE[_upper] = "\\ensuremath{\\" + _name + "}"

# Latin Extended-A letters that LaTeX's T1/utf8 set-up does not declare.
_UNDECLARED = set("\u0138\u013f\u0140\u0149\u017f")
# Characters that form ligatures in T1 fonts (--, ,,): split them with {} so that data print exactly
# as typed (quotes, which form the others, are already commands).
_LIGATURE_FIRST = set("-,")
_LIGATURE_SECOND = set("-,")


def _escape_char(ch: str) -> str:
    if ch in _SPECIALS:
        return _SPECIALS[ch]
    if ch < "\x80":
        return ch
    if ch in _UNICODE:
        return _UNICODE[ch]
    if "\u00a0" <= ch <= "\u017f" and ch not in _UNDECLARED:
        return ch
    # Anything else (CJK, emoji, rare symbols) would stop pdflatex: name its code point.
    return f"[U+{ord(ch):04X}]"


def tex_escape(text: Any) -> TexSafe:
    """Escape a string from data or metadata so that TeX prints it literally.

    Every TeX special character is escaped, whitespace runs (newlines included, which would end
    a table row or a paragraph) become one space, control characters are dropped, ligatures are
    split and characters that pdflatex cannot typeset are shown as their code point.
    """
    if isinstance(text, TexSafe):
        return text
    if not isinstance(text, str):
        return _finalize(text)
    text = unicodedata.normalize("NFC", text)
    text = "".join(
        ch for ch in text if unicodedata.category(ch) not in ("Cc", "Cf") or ch.isspace()
    )
    text = re.sub(r"\s+", " ", text).strip()
    out: list[str] = []
    for i, ch in enumerate(text):
        out.append(_escape_char(ch))
        if ch in _LIGATURE_FIRST and i + 1 < len(text) and text[i + 1] in _LIGATURE_SECOND:
            out.append("{}")
    return TexSafe("".join(out))


# --------------------------------------------------------------------------------------------
# Numbers
# --------------------------------------------------------------------------------------------


def as_float(x: Any) -> float | None:
    """A float, or None for missing values (None, NaN, pd.NA, empty string)."""
    if x is None or x is pd.NA or (isinstance(x, str) and x.strip() == ""):
        return None
    try:
        value = float(x)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"not a number: {x!r}") from exc
    return None if math.isnan(value) else value


def as_bool(x: Any) -> bool | None:
    """A truth value from a table cell (bool, 0/1, "yes", "pass", ...), None when unknown."""
    return parse_flag(x, missing=None)


def _signed(body: str, negative: bool) -> TexSafe:
    # A typeset minus, not a hyphen; \ensuremath works in text and in math.
    return TexSafe(r"\ensuremath{-}" + body if negative else body)


def fmt(x: Any, digits: int = 1, missing: str = MISSING) -> TexSafe:
    """Fixed-point format with ``digits`` decimals.

    NaN/None give ``missing`` (TeX text chosen by the caller), infinity gives the symbol.
    """
    value = as_float(x)
    if value is None:
        return TexSafe(missing)  # chosen by code (e.g. "--", an en dash), not by data
    if math.isinf(value):
        return _signed(r"\ensuremath{\infty}", value < 0)
    body = f"{abs(value):.{digits}f}"
    negative = value < 0 and body.strip("0.") != ""  # never print "-0.0"
    return _signed(body, negative)


def fmt_int(x: Any) -> TexSafe:
    """An integer, exactly (no float round trip), with a typeset minus."""
    value = int(x)
    return _signed(str(abs(value)), value < 0)


def _decimals_for_sig(value: float, sig: int) -> int:
    if value == 0:
        return max(sig - 1, 0)
    exponent = math.floor(math.log10(abs(value)))
    return max(sig - 1 - exponent, 0)


def fmt_sig(x: Any, sig: int = 3, missing: str = MISSING) -> TexSafe:
    """Format with ``sig`` significant digits in fixed point (no exponent): 0.0712, 5.53, 25.4."""
    value = as_float(x)
    if value is None or math.isinf(value):
        return fmt(x, 0, missing)
    decimals = _decimals_for_sig(value, sig)
    # Rounding can add a digit (9.996 -> 10.0): recompute from the rounded value.
    rounded = round(value, decimals)
    if rounded != 0:
        decimals = _decimals_for_sig(rounded, sig)
    return fmt(value, decimals, missing)


def decimals_of(x: float) -> int:
    """Decimals of a number as a person typed it (0.07 -> 2, 25.4 -> 1, 5 -> 0)."""
    text = f"{abs(x):.6g}"
    if "e" in text:
        return max(-int(text.split("e")[1]), 0)
    return len(text.split(".")[1]) if "." in text else 0


def fmt_general(x: Any, missing: str = MISSING) -> TexSafe:
    """Format a number as given (up to 6 significant digits), e.g. a published value."""
    value = as_float(x)
    if value is None or math.isinf(value):
        return fmt(x, 0, missing)
    return fmt(value, decimals_of(value), missing)


def fmt_ci(
    value: Any,
    lo: Any,
    hi: Any,
    digits: int = 1,
    missing: str = NOT_IDENTIFIED,
) -> TexSafe:
    """A value with its interval, ``25.4 [25.1, 25.7]``.

    A missing value gives ``missing`` (by default "n.i.", not identified); a value whose interval
    is missing gives ``25.4 [n.i.]``, so a fit that could not bound a parameter never looks exact.
    """
    if as_float(value) is None:
        return TexSafe(missing)
    head = fmt(value, digits)
    if as_float(lo) is None or as_float(hi) is None:
        return TexSafe(f"{head} [{missing}]")
    return TexSafe(f"{head} [{fmt(lo, digits)}, {fmt(hi, digits)}]")


# --------------------------------------------------------------------------------------------
# Macro names
# --------------------------------------------------------------------------------------------

_DIGIT_WORDS = "Zero One Two Three Four Five Six Seven Eight Nine".split()
# Capitalised names that LaTeX or the manuscript's packages already define; \newcommand would
# fail on them, so refuse them here with a clearer message.
_RESERVED = set(
    "Alph Roman Huge Large LARGE LaTeX LaTeXe TeX "
    "Gamma Delta Theta Lambda Xi Pi Sigma Upsilon Phi Psi Omega "
    "Re Im Pr Vert Join Box Diamond Bbbk Arrowvert Ref Cite Url Hy "
    "H L O P S AA AE OE SS DH DJ NG TH Finv Game Longarrow".split()
)


def macro_name(key: str) -> str:
    """The TeX macro name (letters only, no backslash) for a flat key.

    Words split at ``_``, ``-``, spaces and dots are capitalised (``slope_ci_lo`` -> ``SlopeCiLo``),
    and digits are spelt out, with a decimal point as ``Point`` (``dg0.75`` ->
    ``DgZeroPointSevenFive``), because TeX control words cannot contain digits.  The mapping is
    stable and one-to-one on keys of lowercase words and numbers.
    """
    if not isinstance(key, str) or not key:
        raise ValueError(f"macro key must be a non-empty string, got {key!r}")
    parts: list[str] = []
    for match in re.finditer(r"[A-Za-z]+|[0-9]+(?:\.[0-9]+)*|[_\-. ]+|.", key):
        token = match.group(0)
        if token[0].isalpha():
            parts.append(token[0].upper() + token[1:])
        elif token[0].isdigit():
            parts.append("".join("Point" if c == "." else _DIGIT_WORDS[int(c)] for c in token))
        elif token[0] in "_-. ":
            continue
        else:
            raise ValueError(
                f"macro key {key!r} contains {token!r}; use letters, digits, '_', '-', '.' only"
            )
    name = "".join(parts)
    if not re.fullmatch(r"[A-Za-z]+", name):
        raise ValueError(f"macro key {key!r} gives no usable macro name")
    if name in _RESERVED:
        raise ValueError(f"macro key {key!r} gives \\{name}, which LaTeX already defines")
    return name


# --------------------------------------------------------------------------------------------
# Environment
# --------------------------------------------------------------------------------------------


def _finalize(value: Any) -> TexSafe:
    """Applied to every \\VAR{}: escape data strings, refuse unformatted floats."""
    if isinstance(value, TexSafe):
        return value
    if isinstance(value, jinja2.Undefined):
        return TexSafe(str(value))  # StrictUndefined raises here, naming the variable
    if isinstance(value, str):
        return tex_escape(value)
    if isinstance(value, bool | np.bool_):
        return TexSafe("yes" if value else "no")
    if isinstance(value, int | np.integer):
        return fmt_int(value)
    if isinstance(value, float | np.floating):
        raise TypeError(
            f"unformatted float {value!r} in a template; "
            "format it with fmt(), fmt_sig() or fmt_ci()"
        )
    raise TypeError(f"cannot write {type(value).__name__} {value!r} into a TeX template")


def _packaged_template(name: str) -> str | None:
    """A template's source from the installed package; None makes jinja2 report it missing."""
    try:
        return resources.read_text("templates", name)
    except FileNotFoundError:
        return None


def make_env() -> jinja2.Environment:
    """The jinja2 environment for TeX templates (LaTeX-safe delimiters, strict, escaping)."""
    env = jinja2.Environment(
        block_start_string=r"\BLOCK{",
        block_end_string="}",
        variable_start_string=r"\VAR{",
        variable_end_string="}",
        comment_start_string=r"\#{",
        comment_end_string="}",
        line_statement_prefix="%%",
        line_comment_prefix="%#",
        trim_blocks=True,
        lstrip_blocks=True,
        keep_trailing_newline=True,
        autoescape=False,
        undefined=jinja2.StrictUndefined,
        finalize=_finalize,
        loader=jinja2.FunctionLoader(_packaged_template),
    )
    formats = {"fmt": fmt, "fmt_sig": fmt_sig, "fmt_ci": fmt_ci, "fmt_general": fmt_general}
    env.filters.update(tex=tex_escape, **formats)
    env.globals.update(formats)
    return env


def render_string(source: str, **context: Any) -> str:
    """Render a template given as text (same environment as the packaged templates)."""
    return make_env().from_string(source).render(**context)


def render_template(name: str, **context: Any) -> str:
    """Render one of the package's templates (``assets/templates/<name>``)."""
    return make_env().get_template(name).render(**context)
