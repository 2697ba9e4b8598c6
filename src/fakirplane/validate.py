"""Reproduced against published: each number of config/published.yaml, its CI and tolerance."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd
import yaml

from .contracts import VALIDATION
from .domain import bottom_rows, is_fakir, same_grain
from .errors import InputError, Problem
from .io.yamlsafe import yaml_syntax_problem
from .resources import safe_load
from .science.stats import Z95

SPACING_RTOL = 0.01  # published spacings are rounded (10*sqrt(2) mm is quoted as 14 mm)


def _close(a: float, b: float, rtol: float) -> bool:
    return abs(a - b) <= rtol * max(abs(a), abs(b))


def _fit_row(fits: pd.DataFrame, sel: dict) -> pd.Series | None:
    for _, row in fits.iterrows():
        if row["curve"] != sel["curve"] or not same_grain(
            row["grain_diameter_mm"], sel["grain_diameter_mm"]
        ):
            continue
        fakir = is_fakir(row)
        if sel.get("plane") == "bottom":
            if not fakir:
                return row
        elif fakir and _close(
            float(row["nail_spacing_mm"]), float(sel["nail_spacing_mm"]), SPACING_RTOL
        ):
            return row
    return None


def _reproduce(entry: dict, fits: pd.DataFrame, collapse: dict) -> tuple[float, float, float]:
    sel = entry["from"]
    kind = sel["kind"]
    nan = float("nan")
    if kind == "fit":
        row = _fit_row(fits, sel)
        if row is None:
            return nan, nan, nan
        col = sel["column"]
        stem, unit = col.rsplit("_", 1)
        return (
            float(row[col]),
            float(row.get(f"{stem}_lo_{unit}", nan)),
            float(row.get(f"{stem}_hi_{unit}", nan)),
        )
    if kind in ("collapse", "joint"):
        # "joint" (the likelihood of the whole experiment): the reported collapse, which it is.
        key = sel["key"]
        ci = collapse.get(f"{key}_ci95") or [None, None]
        return _num(collapse.get(key)), _num(ci[0]), _num(ci[1])
    if kind == "per_spacing":
        for item in collapse.get("per_spacing", []):
            if _close(float(item["nail_spacing_mm"]), float(sel["nail_spacing_mm"]), SPACING_RTOL):
                ci = item.get(sel["key"].replace("_per_mm", "") + "_ci95") or item.get(
                    "slope_ci95", [None, None]
                )
                return _num(item[sel["key"]]), _num(ci[0]), _num(ci[1])
        return nan, nan, nan
    if kind == "mean_difference":
        bottom = bottom_rows(fits)
        col = sel["column"]
        wide = bottom.pivot_table(index="grain_diameter_mm", columns="curve", values=col)
        if not {"start", "stop"} <= set(wide.columns):
            return nan, nan, nan
        diff = (wide["start"] - wide["stop"]).dropna()
        if diff.empty:
            return nan, nan, nan
        half = Z95 * diff.std(ddof=1) / math.sqrt(len(diff)) if len(diff) > 1 else nan
        return float(diff.mean()), float(diff.mean() - half), float(diff.mean() + half)
    raise ValueError(f"unknown kind {kind!r}")


def _num(value) -> float:
    return float("nan") if value is None else float(value)


# What each kind of entry reads, and the keys it needs under `from`.
FROM_KEYS = {
    "fit": ("grain_diameter_mm", "curve", "column"),
    "collapse": ("key",),
    "joint": ("key",),
    "per_spacing": ("nail_spacing_mm", "key"),
    "mean_difference": ("column",),
}


def _is_number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def load_validation_file(path: str | Path) -> dict:
    """Read a validation file (the format of config/published.yaml), or say what is wrong."""
    path = Path(path)
    if not path.is_file():
        raise InputError(
            [Problem(str(path), "the validation file does not exist", VALIDATION_FILE_FIX)],
            title="invalid validation file",
        )
    fix = "fix the syntax (the format is that of config/published.yaml)"
    try:
        return safe_load(path.read_text(encoding="utf-8"))
    except yaml.YAMLError as error:
        problem = yaml_syntax_problem(str(path), error, fix, what="not readable as YAML")
    except UnicodeDecodeError as error:
        problem = Problem(str(path), f"not readable as YAML: {error}", fix)
    raise InputError([problem], title="invalid validation file") from None


VALIDATION_FILE_FIX = (
    "point the 'published' config key at a file in the format of config/published.yaml "
    "(path relative to the working directory), or leave it out for the paper's numbers"
)


def check_published(published: dict, source: str = "config/published.yaml") -> list[dict]:
    """Structural checks of a validation file (the paper's numbers or one's own), all at once."""
    entries = published.get("quantities") if isinstance(published, dict) else None
    if not isinstance(entries, list) or not entries:
        raise InputError(
            [Problem(source, "no 'quantities' list", "list the numbers to check there")],
            title="invalid validation file",
        )
    problems = []
    seen = set()
    for i, entry in enumerate(entries, start=1):
        where = f"entry {i}"
        if not isinstance(entry, dict):
            problems.append(Problem(source, f"{where} is not a mapping", "write {key: value, ...}"))
            continue
        for key in ("quantity", "source", "value", "tolerance", "from"):
            if key not in entry:
                problems.append(Problem(source, f"{where} has no '{key}'", f"add '{key}'"))
        name = entry.get("quantity")
        where = f"{where} ({name})" if name is not None else where
        if name is not None and name in seen:
            problems.append(Problem(source, f"{where}: quantity '{name}' repeated", "rename it"))
        seen.add(name)
        for key in ("value", "tolerance"):
            if key in entry and not _is_number(entry[key]):
                problems.append(
                    Problem(source, f"{where}: '{key}' is {entry[key]!r}", "write a number")
                )
        if _is_number(entry.get("tolerance")) and entry["tolerance"] < 0:
            problems.append(
                Problem(source, f"{where}: negative tolerance", "write the absolute tolerance")
            )
        sel = entry.get("from")
        if "from" in entry:
            kind = sel.get("kind") if isinstance(sel, dict) else None
            if kind not in FROM_KEYS:
                problems.append(
                    Problem(
                        source,
                        f"{where}: 'from' has kind {kind!r}",
                        "use one of " + ", ".join(FROM_KEYS),
                    )
                )
            else:
                missing = [key for key in FROM_KEYS[kind] if key not in sel]
                if kind == "fit" and "plane" not in sel and "nail_spacing_mm" not in sel:
                    missing.append("plane: bottom (or nail_spacing_mm)")
                if missing:
                    problems.append(
                        Problem(
                            source,
                            f"{where}: 'from' (kind {kind}) lacks " + ", ".join(missing),
                            "add them (see config/published.yaml for examples)",
                        )
                    )
    if problems:
        raise InputError(problems, title="invalid validation file")
    return entries


def validation_table(
    published: dict,
    fits: pd.DataFrame,
    collapse: dict,
    two_stage_fits: pd.DataFrame | None = None,
    two_stage_collapse: dict | None = None,
    source: str = "config/published.yaml",
) -> pd.DataFrame:
    """One row per quantity of the validation file (``source``): its value, the reproduced one
    (the reported fits and collapse, with the CI), the tolerance and whether they agree; and the
    same number by the paper's own procedure (its least-squares fits and weighted collapse),
    where given, with whether it agrees."""
    rows = []
    for entry in check_published(published, source):
        value, lo, hi = _reproduce(entry, fits, collapse)
        paper = math.nan
        if two_stage_fits is not None and two_stage_collapse is not None:
            paper = _reproduce(entry, two_stage_fits, two_stage_collapse)[0]
        rows.append(
            {
                "quantity": entry["quantity"],
                "source": entry["source"],
                "unit": entry.get("unit", ""),
                "published": float(entry["value"]),
                "reproduced": value,
                "ci_lo": lo,
                "ci_hi": hi,
                "tolerance": float(entry["tolerance"]),
                "pass": _agrees(value, entry),
                "paper_method": paper,
                "paper_method_pass": _agrees(paper, entry),
            }
        )
    return pd.DataFrame(rows, columns=list(VALIDATION.columns))


def _agrees(value: float, entry: dict) -> bool:
    return bool(np.isfinite(value) and abs(value - float(entry["value"])) <= entry["tolerance"])


def failures_message(table: pd.DataFrame, source: str = "config/published.yaml") -> str:
    """Which numbers of the validation file moved beyond their tolerance, and what to do."""
    bad = table[~table["pass"]]
    lines = [
        f"fakirplane: {len(bad)} of {len(table)} numbers of {source} not reproduced "
        "within their tolerance:"
    ]
    for row in bad.itertuples():
        got = "missing" if not np.isfinite(row.reproduced) else f"{row.reproduced:.4g}"
        lines.append(
            f"  - {row.quantity} ({row.source}): expected {row.published:g} +- "
            f"{row.tolerance:g} {row.unit}, reproduced {got}"
        )
    lines.append(
        f"    fix: if the change is intended, update 'value' (or 'tolerance') in {source}; "
        "'missing' means the data hold no such fit or spacing. To run without this check: "
        "--config validate=false"
    )
    return "\n".join(lines)
