"""LaTeX tables and macros for the manuscript, rendered through jinja2.

Safety model.  The templates use LaTeX-safe delimiters (``\\VAR{...}``, ``\\BLOCK{...}``,
``\\#{...}`` comments, ``%%`` line statements) and ``StrictUndefined``, so a misspelt variable is an
error, not an empty cell.  Autoescaping is off because the output *is* TeX, but every ``\\VAR{}``
passes through :func:`_finalize`: a plain ``str`` (a dataset id, a description, a material name, a
quantity label: anything that comes from data or metadata) is escaped with :func:`tex_escape`;
only :class:`TexSafe` strings, which this module builds itself from numbers, go through
unchanged; a raw float is refused so that every number in a written file has an explicit, stable
format.  Escaping turns the backslash into ``\\textbackslash{}``, so ``\\input``, ``\\write18``
or ``\\catcode`` in a description print as text and are never executed.
"""

from __future__ import annotations

import math
import re
import unicodedata
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import jinja2
import numpy as np
import pandas as pd

__all__ = [
    "TexSafe",
    "TEMPLATE_DIR",
    "NOT_IDENTIFIED",
    "MISSING",
    "tex_escape",
    "fmt",
    "fmt_sig",
    "fmt_ci",
    "macro_name",
    "make_env",
    "render_string",
    "render_fits_table",
    "render_validation_table",
    "render_macros",
    "render_model_comparison_table",
    "render_datasets_table",
]

# The templates live with the workflow; the package finds them from its editable install.
TEMPLATE_DIR = Path(__file__).resolve().parents[2] / "workflow" / "templates"

NOT_IDENTIFIED = "n.i."  # a parameter the data cannot pin (see the table notes)
MISSING = "--"  # not applicable or not available


class TexSafe(str):
    """A string that is already valid TeX (built here from numbers); never escaped again."""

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


def _as_float(x: Any) -> float | None:
    """A float, or None for missing values (None, NaN, pd.NA, empty string)."""
    if x is None or x is pd.NA or (isinstance(x, str) and x.strip() == ""):
        return None
    try:
        value = float(x)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"not a number: {x!r}") from exc
    return None if math.isnan(value) else value


def _signed(body: str, negative: bool) -> TexSafe:
    # A typeset minus, not a hyphen; \ensuremath works in text and in math.
    return TexSafe(r"\ensuremath{-}" + body if negative else body)


def fmt(x: Any, digits: int = 1, missing: str = MISSING) -> TexSafe:
    """Fixed-point format with ``digits`` decimals.

    NaN/None give ``missing`` (TeX text chosen by the caller), infinity gives the symbol.
    """
    value = _as_float(x)
    if value is None:
        return TexSafe(missing)  # chosen by code (e.g. "--", an en dash), not by data
    if math.isinf(value):
        return _signed(r"\ensuremath{\infty}", value < 0)
    body = f"{abs(value):.{digits}f}"
    negative = value < 0 and body.strip("0.") != ""  # never print "-0.0"
    return _signed(body, negative)


def _decimals_for_sig(value: float, sig: int) -> int:
    if value == 0:
        return max(sig - 1, 0)
    exponent = math.floor(math.log10(abs(value)))
    return max(sig - 1 - exponent, 0)


def fmt_sig(x: Any, sig: int = 3, missing: str = MISSING) -> TexSafe:
    """Format with ``sig`` significant digits in fixed point (no exponent): 0.0712, 5.53, 25.4."""
    value = _as_float(x)
    if value is None or math.isinf(value):
        return fmt(x, 0, missing)
    decimals = _decimals_for_sig(value, sig)
    # Rounding can add a digit (9.996 -> 10.0): recompute from the rounded value.
    rounded = round(value, decimals)
    if rounded != 0:
        decimals = _decimals_for_sig(rounded, sig)
    return fmt(value, decimals, missing)


def _decimals_of(x: float) -> int:
    """Decimals of a number as a person typed it (0.07 -> 2, 25.4 -> 1, 5 -> 0)."""
    text = f"{abs(x):.6g}"
    if "e" in text:
        return max(-int(text.split("e")[1]), 0)
    return len(text.split(".")[1]) if "." in text else 0


def fmt_general(x: Any, missing: str = MISSING) -> TexSafe:
    """Format a number as given (up to 6 significant digits), e.g. a published value."""
    value = _as_float(x)
    if value is None or math.isinf(value):
        return fmt(x, 0, missing)
    return fmt(value, _decimals_of(value), missing)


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
    if _as_float(value) is None:
        return TexSafe(missing)
    head = fmt(value, digits)
    if _as_float(lo) is None or _as_float(hi) is None:
        return TexSafe(f"{head} [{missing}]")
    return TexSafe(f"{head} [{fmt(lo, digits)}, {fmt(hi, digits)}]")


def _as_bool(x: Any) -> bool | None:
    if isinstance(x, bool | np.bool_):
        return bool(x)
    if x is None or x is pd.NA or (isinstance(x, float) and math.isnan(x)):
        return None
    if isinstance(x, int | np.integer):
        return bool(x)
    text = str(x).strip().lower()
    if text in ("true", "yes", "1", "pass", "ok"):
        return True
    if text in ("false", "no", "0", "fail"):
        return False
    return None


# --------------------------------------------------------------------------------------------
# Macro names
# --------------------------------------------------------------------------------------------

_DIGIT_WORDS = "Zero One Two Three Four Five Six Seven Eight Nine".split()
# Capitalised names that LaTeX or the manuscript's packages already define; \newcommand would
# fail on them, so refuse them here with a clearer message.
_RESERVED = {
    "Alph",
    "Roman",
    "Huge",
    "Large",
    "LARGE",
    "LaTeX",
    "LaTeXe",
    "TeX",
    "Gamma",
    "Delta",
    "Theta",
    "Lambda",
    "Xi",
    "Pi",
    "Sigma",
    "Upsilon",
    "Phi",
    "Psi",
    "Omega",
    "Re",
    "Im",
    "Pr",
    "Vert",
    "Join",
    "Box",
    "Diamond",
    "Bbbk",
    "Arrowvert",
    "Ref",
    "Cite",
    "Url",
    "Hy",
    "H",
    "L",
    "O",
    "P",
    "S",
    "AA",
    "AE",
    "OE",
    "SS",
    "DH",
    "DJ",
    "NG",
    "TH",
    "Finv",
    "Game",
    "Longarrow",
}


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
        return _signed(str(abs(int(value))), int(value) < 0)
    if isinstance(value, float | np.floating):
        raise TypeError(
            f"unformatted float {value!r} in a template; "
            "format it with fmt(), fmt_sig() or fmt_ci()"
        )
    raise TypeError(f"cannot write {type(value).__name__} {value!r} into a TeX template")


def make_env(template_dir: str | Path | None = None) -> jinja2.Environment:
    """The jinja2 environment for TeX templates (LaTeX-safe delimiters, strict, escaping)."""
    loader = None
    if template_dir is not None or TEMPLATE_DIR.is_dir():
        folder = Path(template_dir) if template_dir is not None else TEMPLATE_DIR
        if not folder.is_dir():
            raise FileNotFoundError(f"template folder {folder} does not exist")
        loader = jinja2.FileSystemLoader(str(folder))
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
        loader=loader,
    )
    env.filters.update(
        tex=tex_escape, fmt=fmt, fmt_sig=fmt_sig, fmt_ci=fmt_ci, fmt_general=fmt_general
    )
    env.globals.update(fmt=fmt, fmt_sig=fmt_sig, fmt_ci=fmt_ci, fmt_general=fmt_general)
    return env


def render_string(source: str, **context: Any) -> str:
    """Render a template given as text (same environment as the file templates)."""
    return make_env().from_string(source).render(**context)


def _render(name: str, template_dir: str | Path | None, **context: Any) -> str:
    return make_env(template_dir).get_template(name).render(**context)


def _require_columns(df: pd.DataFrame, columns: Iterable[str], what: str) -> None:
    missing = [c for c in columns if c not in df.columns]
    if missing:
        raise ValueError(f"{what}: missing column(s) {', '.join(missing)}")


# --------------------------------------------------------------------------------------------
# (a) fitted parameters
# --------------------------------------------------------------------------------------------

FITS_COLUMNS = (
    "dataset", "curve", "grain_diameter_mm", "nail_diameter_mm", "nail_spacing_mm",
    "theta1_deg", "theta1_lo_deg", "theta1_hi_deg", "theta2_deg", "theta2_lo_deg",
    "theta2_hi_deg", "lambda_mm", "lambda_lo_mm", "lambda_hi_mm", "fixed", "identified",
    "n_points",
)  # fmt: skip

_PARAMS = (("theta1", "_deg", 1), ("theta2", "_deg", 1), ("lambda", "_mm", 2))


def _fixed_names(x: Any) -> set[str]:
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return set()
    items = x if isinstance(x, list | tuple | set) else re.split(r"[;,\s]+", str(x))
    # "theta2_deg" and "theta2" both name theta2.
    return {re.sub(r"_(deg|mm)$", "", str(i).strip()) for i in items if str(i).strip()}


def render_fits_table(fits: pd.DataFrame, template_dir: str | Path | None = None) -> str:
    """A longtable of every fitted parameter with its 95% CI, one row per (dataset, curve).

    Parameters held fixed are marked with a dagger; a value the data could not pin is "n.i."
    and the row's reasons (column ``reasons``, if present) are listed under the table.
    """
    _require_columns(fits, FITS_COLUMNS, "fits table")
    rows = []
    notes = []
    for rec in fits.to_dict("records"):
        fixed = _fixed_names(rec["fixed"])
        cells = {}
        for name, unit, digits in _PARAMS:
            v, lo, hi = rec[name + unit], rec[f"{name}_lo{unit}"], rec[f"{name}_hi{unit}"]
            if name in fixed and _as_float(v) is not None:
                cells[name] = TexSafe(fmt(v, digits) + r"\textsuperscript{$\dagger$}")
            else:
                cells[name] = fmt_ci(v, lo, hi, digits)
        identified = _as_bool(rec["identified"])
        mark = TexSafe("")
        if identified is False:
            notes.append(
                {"dataset": str(rec["dataset"]), "curve": str(rec["curve"]),
                 "reasons": _reason_text(rec.get("reasons"))}
            )  # fmt: skip
            mark = TexSafe(r"\textsuperscript{*}")
        n = _as_float(rec["n_points"])
        rows.append(
            {
                "dataset": str(rec["dataset"]),
                "mark": mark,
                "curve": str(rec["curve"]),
                "d_g": fmt(rec["grain_diameter_mm"], 2),
                "D": fmt(rec["nail_diameter_mm"], 1),
                "spacing": _fmt_spacing(rec["nail_spacing_mm"]),
                "theta1": cells["theta1"],
                "theta2": cells["theta2"],
                "lambda": cells["lambda"],
                "n_points": TexSafe(MISSING if n is None else str(int(n))),
            }
        )
    return _render("fits_table.tex.j2", template_dir, rows=rows, notes=notes)


def _reason_text(x: Any) -> str:
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "no reason recorded"
    if isinstance(x, list | tuple):
        return "; ".join(str(i) for i in x) or "no reason recorded"
    return str(x) or "no reason recorded"


def _fmt_spacing(x: Any) -> TexSafe:
    # No nails: the spacing is infinite, as in the paper's Delta = infinity.
    value = _as_float(x)
    return TexSafe(r"\ensuremath{\infty}") if value is None else fmt(value, 2)


# --------------------------------------------------------------------------------------------
# (b) published vs reproduced
# --------------------------------------------------------------------------------------------

VALIDATION_COLUMNS = (
    "quantity", "source", "published", "reproduced", "ci_lo", "ci_hi", "tolerance", "pass",
)  # fmt: skip


def _cell(x: Any) -> TexSafe:
    """A table cell from a value of unknown kind: numbers as typed, strings escaped."""
    if isinstance(x, str):
        try:
            return fmt_general(float(x))
        except ValueError:
            return tex_escape(x)
    return fmt_general(x)


def render_validation_table(
    validation: pd.DataFrame, template_dir: str | Path | None = None
) -> str:
    """Published against reproduced values, with the 95% CI, the tolerance and the verdict.

    The tolerance is an absolute difference in the quantity's unit (optional column ``unit``).

    The reproduced value is printed with one decimal more than the published one, so the reader
    sees both the agreement and the scale of the difference.
    """
    _require_columns(validation, VALIDATION_COLUMNS, "validation table")
    rows = []
    for rec in validation.to_dict("records"):
        published = _as_float(rec["published"])
        digits = (_decimals_of(published) + 1) if published is not None else 3
        verdict = _as_bool(rec["pass"])
        rows.append(
            {
                "quantity": str(rec["quantity"]),
                "source": str(rec["source"]),
                "unit": _unit(rec.get("unit")),
                "published": _cell(rec["published"]),
                "reproduced": fmt(rec["reproduced"], digits),
                "ci": (
                    TexSafe(f"[{fmt(rec['ci_lo'], digits)}, {fmt(rec['ci_hi'], digits)}]")
                    if _as_float(rec["ci_lo"]) is not None and _as_float(rec["ci_hi"]) is not None
                    else TexSafe(MISSING)
                ),
                "tolerance": _cell(rec["tolerance"]),
                "verdict": TexSafe(
                    "yes" if verdict else (r"\textbf{no}" if verdict is False else MISSING)
                ),
            }
        )
    n_pass = sum(1 for r in rows if r["verdict"] == "yes")
    return _render(
        "validation_table.tex.j2",
        template_dir,
        rows=rows,
        n_pass=n_pass,
        n_total=len(rows),
        has_unit="unit" in validation.columns,
    )


def _unit(x: Any) -> str:
    return "" if x is None or (isinstance(x, float) and math.isnan(x)) else str(x)


# --------------------------------------------------------------------------------------------
# (c) macros
# --------------------------------------------------------------------------------------------


def _macro_value(key: str, value: Any) -> TexSafe:
    """Text of one macro: strings escaped, (value, decimals) fixed-point, floats 3 sig. digits."""
    if isinstance(value, tuple):
        if len(value) != 2 or not isinstance(value[1], int):
            raise ValueError(f"macro {key!r}: a tuple must be (value, decimals), got {value!r}")
        return fmt(value[0], value[1], missing=NOT_IDENTIFIED)
    if value is None:
        return TexSafe(MISSING)
    if isinstance(value, TexSafe):
        return value
    if isinstance(value, str):
        return tex_escape(value)
    if isinstance(value, bool | np.bool_):
        return TexSafe("yes" if value else "no")
    if isinstance(value, int | np.integer):
        return _finalize(int(value))
    if isinstance(value, float | np.floating):
        return fmt_sig(value, 3, missing=NOT_IDENTIFIED)
    raise ValueError(f"macro {key!r}: cannot write a {type(value).__name__}")


def render_macros(
    values: Mapping[str, Any],
    required: Iterable[str] = (),
    template_dir: str | Path | None = None,
) -> str:
    """A file of ``\\newcommand`` definitions, one per key, sorted by macro name.

    Values: ``str`` (escaped), ``int``, ``bool`` (yes/no), ``float`` (3 significant digits),
    ``(value, decimals)`` for a fixed number of decimals, ``None`` ("--"), or a :class:`TexSafe`.
    NaN becomes "n.i.".  Keys listed in ``required`` but absent, and two keys that map to the same
    macro name, are errors.
    """
    missing = [k for k in required if k not in values]
    if missing:
        raise ValueError("macros missing for the manuscript: " + ", ".join(sorted(missing)))
    by_name: dict[str, tuple[str, TexSafe]] = {}
    for key, value in values.items():
        name = macro_name(key)
        if name in by_name:
            raise ValueError(
                f"macro keys {by_name[name][0]!r} and {key!r} both map to \\{name}; rename one"
            )
        by_name[name] = (key, _macro_value(key, value))
    macros = [
        {"name": TexSafe("\\" + name), "key": key, "value": text}
        for name, (key, text) in sorted(by_name.items())
    ]
    return _render("macros.tex.j2", template_dir, macros=macros)


# --------------------------------------------------------------------------------------------
# (d) model comparison
# --------------------------------------------------------------------------------------------

MODEL_COMPARISON_COLUMNS = ("dataset", "curve", "law", "aic", "bic", "preferred")


def render_model_comparison_table(
    comparison: pd.DataFrame, template_dir: str | Path | None = None
) -> str:
    """AIC and BIC of each law per (dataset, curve), the lowest in bold, and the preferred law.

    ``preferred`` may be a boolean per row (this law is preferred) or the name of the preferred
    law repeated on each row.
    """
    _require_columns(comparison, MODEL_COMPARISON_COLUMNS, "model comparison table")
    laws: list[str] = list(dict.fromkeys(str(x) for x in comparison["law"]))
    groups: dict[tuple[str, str], list[dict]] = {}
    for rec in comparison.to_dict("records"):
        groups.setdefault((str(rec["dataset"]), str(rec["curve"])), []).append(rec)
    rows = []
    for (dataset, curve), recs in groups.items():
        by_law = {str(r["law"]): r for r in recs}
        cells = {}
        for crit in ("aic", "bic"):
            vals = {law: _as_float(by_law[law][crit]) if law in by_law else None for law in laws}
            finite = [v for v in vals.values() if v is not None]
            best = min(finite) if finite else None
            cells[crit] = [
                TexSafe(r"\textbf{" + fmt(v, 1) + "}") if v is not None and v == best else fmt(v, 1)
                for v in vals.values()
            ]
        rows.append(
            {"dataset": dataset, "curve": curve, "aic": cells["aic"], "bic": cells["bic"],
             "preferred": _preferred(recs, laws)}
        )  # fmt: skip
    return _render("model_comparison_table.tex.j2", template_dir, rows=rows, laws=laws)


def _preferred(recs: list[dict], laws: list[str]) -> str:
    flags = [(_as_bool(r["preferred"]), str(r["law"])) for r in recs]
    chosen = [law for flag, law in flags if flag]
    if chosen:
        return ", ".join(chosen)
    names = {str(r["preferred"]) for r in recs if str(r["preferred"]) in laws}
    if len(names) == 1:
        return names.pop()
    return MISSING


# --------------------------------------------------------------------------------------------
# (e) datasets appendix
# --------------------------------------------------------------------------------------------

SHA_CHARS = 12


def _get(obj: Any, key: str, default: Any = None) -> Any:
    if isinstance(obj, Mapping):
        return obj.get(key, default)
    return getattr(obj, key, default)


def _dataset_record(obj: Any) -> dict:
    """Accept a loaded Dataset (id, metadata, sha256) or a flat mapping of the same fields."""
    meta = _get(obj, "metadata") or {}
    if not isinstance(meta, Mapping):
        meta = {}

    def field(key: str, default: Any = None) -> Any:
        value = _get(obj, key)
        return meta.get(key, default) if value is None else value

    dataset_id = _get(obj, "dataset")
    if dataset_id is None:
        dataset_id = _get(obj, "id")
    return {
        "dataset": dataset_id,
        "grain_diameter_mm": field("grain_diameter_mm"),
        "nail_diameter_mm": field("nail_diameter_mm"),
        "nail_spacing_mm": field("nail_spacing_mm"),
        "synthetic": field("synthetic", False),
        "material": field("material", ""),
        "description": field("description", ""),
        "sha256": _get(obj, "sha256") or {},
    }


def _short_sha(digest: Any) -> TexSafe:
    text = str(digest).strip().lower()
    if re.fullmatch(r"[0-9a-f]{64}", text):
        return TexSafe(r"\texttt{" + text[:SHA_CHARS] + "}")
    return TexSafe(r"\texttt{" + tex_escape(text[:SHA_CHARS]) + "} (not a SHA-256)")


def render_datasets_table(datasets: Iterable[Any], template_dir: str | Path | None = None) -> str:
    """The datasets appendix: id, grain size, plane, synthetic or not, checksums of the raw files.

    Each item is a loaded ``Dataset`` or a mapping with ``dataset``, ``grain_diameter_mm``,
    ``nail_diameter_mm``, ``nail_spacing_mm``, ``synthetic``, ``material``, ``description`` and
    ``sha256`` (file name -> hex digest, shortened here to 12 characters).
    """
    rows = []
    for obj in datasets:
        rec = _dataset_record(obj)
        if rec["dataset"] is None:
            raise ValueError(f"dataset record without an id: {obj!r}")
        spacing = _as_float(rec["nail_spacing_mm"])
        if spacing is None:
            plane = TexSafe("no nails")
        else:
            plane = TexSafe(
                rf"$D={fmt(rec['nail_diameter_mm'], 1)}$, $\Delta={fmt(spacing, 2)}$\,mm"
            )
        synthetic = _as_bool(rec["synthetic"])
        files = [
            {"name": str(name), "sha": _short_sha(digest)}
            for name, digest in sorted(dict(rec["sha256"]).items())
        ]
        rows.append(
            {
                "dataset": str(rec["dataset"]),
                "d_g": fmt(rec["grain_diameter_mm"], 2),
                "plane": plane,
                "synthetic": TexSafe("yes" if synthetic else "no"),
                "files": files,
                "material": str(rec["material"] or ""),
                "description": str(rec["description"] or ""),
            }
        )
    return _render("datasets_table.tex.j2", template_dir, rows=rows, sha_chars=SHA_CHARS)


# --------------------------------------------------------------------------- manuscript numbers


def _finite(values) -> list[float]:
    return [float(v) for v in values if v is not None and math.isfinite(float(v))]


def _ci(pair) -> tuple[float, float]:
    pair = pair or [None, None]
    return tuple(float("nan") if v is None else float(v) for v in pair)


def _spacing_entry(collapse: dict, which: str) -> dict:
    entries = sorted(collapse.get("per_spacing", []), key=lambda e: e["nail_spacing_mm"])
    if not entries:
        return {"nail_spacing_mm": float("nan"), "slope_per_mm": float("nan"), "slope_ci95": None}
    return entries[-1] if which == "wide" else entries[0]


def _published(published: dict, quantity: str) -> float:
    for entry in published.get("quantities", []):
        if entry["quantity"] == quantity:
            return float(entry["value"])
    return float("nan")


def manuscript_macros(
    *,
    fits: pd.DataFrame,
    collapse: dict,
    critical: pd.DataFrame,
    validation: pd.DataFrame,
    model_comparison: pd.DataFrame,
    joint: dict,
    datasets: pd.DataFrame,
    published: dict,
    forest_results: dict[str, dict],
    settings: dict,
    joint_rmse_ratio: float | None = None,
) -> dict[str, Any]:
    """Every number the manuscript quotes (the keys of manuscript.MACROS), from the results."""
    bottom = fits[fits["nail_spacing_mm"].isna()]
    tan1 = np.tan(np.radians(bottom["theta1_deg"].to_numpy(float)))
    tan2 = np.tan(np.radians(bottom["theta2_deg"].to_numpy(float)))

    def start_minus_stop(column: str) -> float:
        wide = bottom.pivot_table(index="grain_diameter_mm", columns="curve", values=column)
        return float((wide["start"] - wide["stop"]).mean())

    wide, dense = _spacing_entry(collapse, "wide"), _spacing_entry(collapse, "dense")
    power = collapse.get("power_law", {})
    preferred = model_comparison[model_comparison["preferred"].astype(bool)]
    scenario_name = sorted(forest_results)[0] if forest_results else ""
    scenario = forest_results.get(scenario_name, {})
    start = scenario.get("curves", {}).get("start", {})
    delta_ci = _ci(start.get("delta_theta1_ci95_deg"))
    reasons = scenario.get("extrapolation_reasons") or []
    caveat = (
        "; ".join(reasons)
        if reasons
        else "every ratio of this scenario lies within the ranges the experiments covered"
    )
    hc = critical["h_c_over_d"].to_numpy(float) if len(critical) else np.array([np.nan])
    slope_ci = _ci(collapse.get("slope_ci95"))
    hs_ci = _ci(collapse.get("h_s_over_d_ci95"))
    joint_ci = _ci(joint.get("slope_ci95"))
    beta_ci = _ci(power.get("beta_ci95"))
    wide_ci, dense_ci = _ci(wide.get("slope_ci95")), _ci(dense.get("slope_ci95"))
    grains = datasets["grain_diameter_mm"].to_numpy(float)
    curve_rows = fits[fits["curve"] == "start"]
    return {
        "software_version": settings["software_version"],
        "n_datasets": int(len(datasets)),
        "n_grain_sizes": int(len(np.unique(np.round(grains, 9)))),
        "grain_min_mm": (float(grains.min()), 2),
        "grain_max_mm": (float(grains.max()), 2),
        "n_runs": int(curve_rows["n_runs"].fillna(0).sum()),
        "n_points": int(fits["n_points"].sum()),
        "uncertainty_method": settings["uncertainty_method"],
        "tan_theta1_min": (float(np.nanmin(tan1)), 2),
        "tan_theta1_max": (float(np.nanmax(tan1)), 2),
        "tan_theta2_min": (float(np.nanmin(tan2)), 2),
        "tan_theta2_max": (float(np.nanmax(tan2)), 2),
        "theta1_start_minus_stop_deg": (start_minus_stop("theta1_deg"), 1),
        "theta2_start_minus_stop_deg": (start_minus_stop("theta2_deg"), 1),
        "lambda_over_dg_mean": (
            float((bottom["lambda_mm"] / bottom["grain_diameter_mm"]).mean()),
            2,
        ),
        "collapse_slope": (float(collapse["slope"]), 2),
        "collapse_slope_ci_lo": (slope_ci[0], 2),
        "collapse_slope_ci_hi": (slope_ci[1], 2),
        "published_collapse_slope": (_published(published, "collapse_slope"), 1),
        "spacing_wide_mm": (float(wide["nail_spacing_mm"]), 2),
        "slope_wide_per_mm": (float(wide["slope_per_mm"]), 3),
        "slope_wide_ci_lo": (wide_ci[0], 3),
        "slope_wide_ci_hi": (wide_ci[1], 3),
        "published_slope_wide_per_mm": (_published(published, "slope_vs_dg_spacing14"), 2),
        "spacing_dense_mm": (float(dense["nail_spacing_mm"]), 2),
        "slope_dense_per_mm": (float(dense["slope_per_mm"]), 3),
        "slope_dense_ci_lo": (dense_ci[0], 3),
        "slope_dense_ci_hi": (dense_ci[1], 3),
        "published_slope_dense_per_mm": (_published(published, "slope_vs_dg_spacing7"), 2),
        "alpha": (float(settings["alpha"]), 1),
        "alpha_sd": (float(settings["alpha_sd"]), 1),
        "hs_over_dg": (float(collapse["h_s_over_d"]), 2),
        "hs_over_dg_ci_lo": (hs_ci[0], 2),
        "hs_over_dg_ci_hi": (hs_ci[1], 2),
        "n_validated": int(len(validation)),
        "n_validated_pass": int(validation["pass"].astype(bool).sum()),
        "n_model_comparisons": int(len(preferred)),
        "n_prefer_hyperbolic": int((preferred["law"] == "hyperbolic").sum()),
        "n_prefer_exponential": int((preferred["law"] == "exponential").sum()),
        "joint_slope": (float(joint.get("slope", float("nan"))), 2),
        "joint_slope_ci_lo": (joint_ci[0], 2),
        "joint_slope_ci_hi": (joint_ci[1], 2),
        "joint_rmse_ratio": None if joint_rmse_ratio is None else (float(joint_rmse_ratio), 2),
        "beta": (float(power.get("beta", float("nan"))), 2),
        "beta_ci_lo": (beta_ci[0], 2),
        "beta_ci_hi": (beta_ci[1], 2),
        "hc_over_dg_min": float(np.nanmin(hc)),
        "hc_over_dg_max": float(np.nanmax(hc)),
        "forest_scenario": scenario_name.replace("_", " "),
        "forest_obstacle_diameter_mm": (float(scenario["inputs"]["obstacle_diameter_mm"]), 0),
        "forest_spacing_mm": (float(scenario["inputs"]["spacing_mm"]), 0),
        "forest_grain_diameter_mm": (float(scenario["inputs"]["grain_diameter_mm"]), 0),
        "forest_theta1_deg": (float(start.get("theta1_forest_deg", float("nan"))), 2),
        "forest_delta_theta1_deg": (float(start.get("delta_theta1_deg", float("nan"))), 2),
        "forest_delta_theta1_ci_lo": (delta_ci[0], 2),
        "forest_delta_theta1_ci_hi": (delta_ci[1], 2),
        "forest_h_c_mm": float(start.get("h_c_eq6_mm", float("nan"))),
        "forest_caveat": caveat,
    }


def dataset_records(datasets: pd.DataFrame) -> list[dict]:
    """Rows of results/tables/datasets.csv as render_datasets_table records (NaN -> None)."""
    records = []
    for row in datasets.to_dict("records"):
        clean = {k: (None if isinstance(v, float) and math.isnan(v) else v) for k, v in row.items()}
        clean["sha256"] = {
            "dataset.yaml": clean.pop("dataset_yaml_sha256"),
            "avalanches.csv": clean.pop("avalanches_csv_sha256"),
        }
        records.append(clean)
    return records
