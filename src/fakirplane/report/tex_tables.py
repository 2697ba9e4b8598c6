"""The manuscript's LaTeX tables: fits, published against reproduced, models, the datasets.

Each renderer takes a results table (columns as in :mod:`fakirplane.contracts`), formats every
number itself (:mod:`fakirplane.report.latex`) and fills one packaged template; strings from data
are escaped by the template environment.
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterable, Mapping
from typing import Any

import pandas as pd

from ..contracts import FITS, VALIDATION
from ..domain import EVENTS_FILE, METADATA_FILE
from ..words import noun_for
from .latex import (
    MISSING,
    TexSafe,
    as_bool,
    as_float,
    decimals_of,
    fmt,
    fmt_ci,
    fmt_general,
    fmt_sig,
    render_template,
    tex_escape,
)

__all__ = [
    "render_fits_table",
    "render_validation_table",
    "render_model_comparison_table",
    "render_datasets_table",
    "dataset_records",
    "render_estimators_table",
    "render_plane_coverage_table",
]


def _require_columns(frame: pd.DataFrame, columns: Iterable[str], what: str) -> None:
    missing = [c for c in columns if c not in frame.columns]
    if missing:
        raise ValueError(f"{what}: missing {noun_for(len(missing), 'column')} {', '.join(missing)}")


def _is_blank(x: Any) -> bool:
    return x is None or (isinstance(x, float) and math.isnan(x))


# --------------------------------------------------------------------------------------------
# (a) fitted parameters
# --------------------------------------------------------------------------------------------

# Each fitted parameter: its column stem, the unit suffix of its columns, its decimals.
_PARAMS = (("theta1", "_deg", 1), ("theta2", "_deg", 1), ("lambda", "_mm", 2))


def _fixed_names(x: Any) -> set[str]:
    if _is_blank(x):
        return set()
    items = x if isinstance(x, list | tuple | set) else re.split(r"[;,\s]+", str(x))
    # "theta2_deg" and "theta2" both name theta2.
    return {re.sub(r"_(deg|mm)$", "", str(i).strip()) for i in items if str(i).strip()}


def _reason_text(x: Any) -> str:
    if _is_blank(x):
        return "no reason recorded"
    if isinstance(x, list | tuple):
        return "; ".join(str(i) for i in x) or "no reason recorded"
    return str(x) or "no reason recorded"


def _fmt_spacing(x: Any) -> TexSafe:
    # No nails: the spacing is infinite, as in the paper's Delta = infinity.
    value = as_float(x)
    return TexSafe(r"\ensuremath{\infty}") if value is None else fmt(value, 2)


def render_fits_table(fits: pd.DataFrame) -> str:
    """A longtable of every fitted parameter with its 95% CI, one row per (dataset, curve).

    Parameters held fixed are marked with a dagger; a value the data could not pin is "n.i."
    and the row's reasons (column ``reasons``, if present) are listed under the table.
    """
    _require_columns(fits, FITS.columns, "fits table")
    rows = []
    notes = []
    for rec in fits.to_dict("records"):
        fixed = _fixed_names(rec["fixed"])
        cells = {}
        for name, unit, digits in _PARAMS:
            v, lo, hi = rec[name + unit], rec[f"{name}_lo{unit}"], rec[f"{name}_hi{unit}"]
            if name in fixed and as_float(v) is not None:
                cells[name] = TexSafe(fmt(v, digits) + r"\textsuperscript{$\dagger$}")
            else:
                cells[name] = fmt_ci(v, lo, hi, digits)
        mark = TexSafe("")
        if as_bool(rec["identified"]) is False:
            notes.append(
                {"dataset": str(rec["dataset"]), "curve": str(rec["curve"]),
                 "reasons": _reason_text(rec.get("reasons"))}
            )  # fmt: skip
            mark = TexSafe(r"\textsuperscript{*}")
        n = as_float(rec["n_points"])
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
    return render_template("fits_table.tex.j2", rows=rows, notes=notes)


# --------------------------------------------------------------------------------------------
# (b) published vs reproduced
# --------------------------------------------------------------------------------------------

# The unit column is optional: without it the table has no unit column.
_VALIDATION_REQUIRED = tuple(c for c in VALIDATION.columns if c != "unit")


def _cell(x: Any) -> TexSafe:
    """A table cell from a value of unknown kind: numbers as typed, strings escaped."""
    if isinstance(x, str):
        try:
            return fmt_general(float(x))
        except ValueError:
            return tex_escape(x)
    return fmt_general(x)


def render_validation_table(
    validation: pd.DataFrame,
    compared: bool = True,
    own_file: str | None = None,
    own_cite: str | None = None,
) -> str:
    """Published against reproduced values, with the 95% CI, the tolerance and the verdict;
    ``compared`` false: nothing was compared (domain.compares_with_paper), and the table says
    why in place of its rows. ``own_file``: the values are those of the project's own
    validation file (as the config names it; ``own_cite``, its ``cite``), not the paper's, and
    the caption and the header say so.

    The tolerance is an absolute difference in the quantity's unit (optional column ``unit``).

    The reproduced value is printed with one decimal more than the published one, so the reader
    sees both the agreement and the scale of the difference.
    """
    _require_columns(validation, _VALIDATION_REQUIRED, "validation table")
    rows = []
    for rec in validation.to_dict("records"):
        published = as_float(rec["published"])
        digits = (decimals_of(published) + 1) if published is not None else 3
        verdict = as_bool(rec["pass"])
        has_ci = as_float(rec["ci_lo"]) is not None and as_float(rec["ci_hi"]) is not None
        rows.append(
            {
                "quantity": str(rec["quantity"]),
                "source": str(rec["source"]),
                "unit": "" if _is_blank(rec.get("unit")) else str(rec["unit"]),
                "published": _cell(rec["published"]),
                "reproduced": fmt(rec["reproduced"], digits),
                "ci": (
                    TexSafe(f"[{fmt(rec['ci_lo'], digits)}, {fmt(rec['ci_hi'], digits)}]")
                    if has_ci
                    else TexSafe(MISSING)
                ),
                "tolerance": _cell(rec["tolerance"]),
                "verdict": TexSafe(
                    "yes" if verdict else (r"\textbf{no}" if verdict is False else MISSING)
                ),
                "paper": fmt(rec.get("paper_method"), digits),
                "paper_pass": as_bool(rec.get("paper_method_pass")),
            }
        )
    return render_template(
        "validation_table.tex.j2",
        rows=rows,
        n_pass=sum(1 for r in rows if r["verdict"] == "yes"),
        n_paper_pass=sum(1 for r in rows if r["paper_pass"]),
        n_total=len(rows),
        has_unit="unit" in validation.columns,
        compared=compared,
        own_file=tex_escape(own_file) if own_file else None,
        own_cite=tex_escape(own_cite) if own_cite else None,
    )


# --------------------------------------------------------------------------------------------
# (c) model comparison
# --------------------------------------------------------------------------------------------

# The columns of contracts.MODEL_COMPARISON this table shows (the others need not be present).
_MODEL_COMPARISON_SHOWN = ("dataset", "curve", "law", "aic", "bic", "preferred")


def render_model_comparison_table(comparison: pd.DataFrame) -> str:
    """AIC and BIC of each law per (dataset, curve), the lowest in bold, and the preferred law.

    ``preferred`` may be a boolean per row (this law is preferred) or the name of the preferred
    law repeated on each row.
    """
    _require_columns(comparison, _MODEL_COMPARISON_SHOWN, "model comparison table")
    laws: list[str] = list(dict.fromkeys(str(x) for x in comparison["law"]))
    groups: dict[tuple[str, str], list[dict]] = {}
    for rec in comparison.to_dict("records"):
        groups.setdefault((str(rec["dataset"]), str(rec["curve"])), []).append(rec)
    rows = []
    for (dataset, curve), recs in groups.items():
        by_law = {str(r["law"]): r for r in recs}
        cells = {}
        for crit in ("aic", "bic"):
            vals = {law: as_float(by_law[law][crit]) if law in by_law else None for law in laws}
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
    return render_template("model_comparison_table.tex.j2", rows=rows, laws=laws)


def _preferred(recs: list[dict], laws: list[str]) -> str:
    flags = [(as_bool(r["preferred"]), str(r["law"])) for r in recs]
    chosen = [law for flag, law in flags if flag]
    if chosen:
        return ", ".join(chosen)
    names = {str(r["preferred"]) for r in recs if str(r["preferred"]) in laws}
    if len(names) == 1:
        return names.pop()
    return MISSING


# --------------------------------------------------------------------------------------------
# (d) datasets appendix
# --------------------------------------------------------------------------------------------

SHA_CHARS = 12

# The column of contracts.DATASETS holding the checksum of each raw file of a dataset.
_SHA_COLUMNS = {METADATA_FILE: "dataset_yaml_sha256", EVENTS_FILE: "avalanches_csv_sha256"}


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


def render_datasets_table(datasets: Iterable[Any]) -> str:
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
        spacing = as_float(rec["nail_spacing_mm"])
        if spacing is None:
            plane = TexSafe("no nails")
        else:
            plane = TexSafe(
                rf"$D={fmt(rec['nail_diameter_mm'], 1)}$, $\Delta={fmt(spacing, 2)}$\,mm"
            )
        files = [
            {"name": str(name), "sha": _short_sha(digest)}
            for name, digest in sorted(dict(rec["sha256"]).items())
        ]
        rows.append(
            {
                "dataset": str(rec["dataset"]),
                "d_g": fmt(rec["grain_diameter_mm"], 2),
                "plane": plane,
                "synthetic": TexSafe("yes" if as_bool(rec["synthetic"]) else "no"),
                "files": files,
                "material": str(rec["material"] or ""),
                "description": str(rec["description"] or ""),
            }
        )
    return render_template("datasets_table.tex.j2", rows=rows, sha_chars=SHA_CHARS)


def dataset_records(datasets: pd.DataFrame) -> list[dict]:
    """Rows of results/tables/datasets.csv as render_datasets_table records (NaN -> None)."""
    records = []
    for row in datasets.to_dict("records"):
        clean = {k: (None if isinstance(v, float) and math.isnan(v) else v) for k, v in row.items()}
        clean["sha256"] = {name: clean.pop(column) for name, column in _SHA_COLUMNS.items()}
        records.append(clean)
    return records


# --------------------------------------------------------------------------------------------
# (e) the estimator study (results/benchmarks/collapse_estimators.csv, its rows as dicts)
# --------------------------------------------------------------------------------------------

# The collapse slope's estimators the table shows, in order: (estimator, setting or None for
# the reported one, label).
_SLOPE_ESTIMATORS = (
    ("likelihood", None, "reported"),
    ("likelihood", "independent/wald", "independent, normal"),
    ("two_stage", "none", "two-stage"),
)
# The per-plane parameters' columns: (parameter, TeX header).
_PLANE_COLUMNS = (
    ("theta1_deg", r"$\tone$"),
    ("theta2_deg", r"$\ttwo$"),
    ("lambda_mm", r"$\lambda$"),
    ("theta1_fakir_deg", r"$\tone(\Delta)$"),
)


def _design_label(name: str) -> str:
    return name.replace("_", " ")


def _coverage_cell(rec: Mapping, with_interval: bool = True) -> TexSafe:
    cov, lo, hi = (as_float(rec.get(k)) for k in ("coverage95", "coverage95_lo", "coverage95_hi"))
    if cov is None:
        return TexSafe(MISSING)
    star = "" if lo is None or hi is None or lo <= 0.95 <= hi else "$^*$"
    if with_interval and lo is not None and hi is not None:
        return TexSafe(f"{fmt(cov, 3)} [{fmt(lo, 3)}, {fmt(hi, 3)}]{star}")
    return TexSafe(f"{fmt(cov, 3)}{star}")


def _designs(rows: list[Mapping]) -> list[str]:
    return list(dict.fromkeys(str(r["design"]) for r in rows))


def render_estimators_table(rows: list[Mapping]) -> str:
    """The collapse slope per design and estimator: bias +- se, RMSE, coverage [exact],
    reported sd over spread, seconds per replicate."""
    out = []
    for design in _designs(rows):
        for estimator, setting, label in _SLOPE_ESTIMATORS:
            rec = next(
                (
                    r
                    for r in rows
                    if r["design"] == design
                    and r["estimator"] == estimator
                    and r["parameter"] == "collapse_slope"
                    and (as_bool(r["reported"]) if setting is None else r["setting"] == setting)
                ),
                None,
            )
            if rec is None:
                continue
            out.append(
                {
                    "design": _design_label(design),
                    "estimator": label,
                    "bias": TexSafe(f"{fmt_sig(rec['bias'], 2)} $\\pm$ "
                                    f"{fmt_sig(rec['bias_se'], 1)}"),
                    "rmse": fmt_sig(rec["rmse"], 3),
                    "coverage": _coverage_cell(rec),
                    "sd_ratio": fmt(rec["sd_over_spread"], 2),
                    "seconds": fmt(rec["seconds_per_replicate"], 1),
                }
            )  # fmt: skip
    return render_template("estimators_table.tex.j2", rows=out)


def _study_row(rows, design, estimator, parameter, curve) -> Mapping | None:
    return next(
        (
            r
            for r in rows
            if (r["design"], r["estimator"], r["parameter"], r["curve"])
            == (design, estimator, parameter, curve)
        ),
        None,
    )


def render_plane_coverage_table(rows: list[Mapping]) -> str:
    """Coverage of the reported per-plane parameters per design and curve, and of the
    two-stage theta2."""
    out = []
    for design in _designs(rows):
        for curve in ("start", "stop"):
            cells = []
            for parameter, _ in _PLANE_COLUMNS:
                rec = _study_row(rows, design, "likelihood", parameter, curve)
                cells.append(_coverage_cell(rec, False) if rec else TexSafe(MISSING))
            two = _study_row(rows, design, "two_stage", "theta2_deg", curve)
            out.append(
                {
                    "design": _design_label(design),
                    "curve": curve,
                    "cells": cells,
                    "two_stage": _coverage_cell(two, False) if two else TexSafe(MISSING),
                }
            )
    return render_template(
        "plane_coverage_table.tex.j2",
        rows=out,
        parameters=[TexSafe(h) for _, h in _PLANE_COLUMNS],
    )
