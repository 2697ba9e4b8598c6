"""The results of every series gathered into the pipeline's tables: fits, model comparison, the
residuals of both laws, and the datasets.

Light (pandas and the law, no fitting), so that the figures of the fits can build their table
without importing the fitting code.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping

import pandas as pd

from .contracts import (
    FITS,
    FITS_DETECTION_QC,
    FITS_DIAGNOSTICS,
    MODEL_COMPARISON,
    MODEL_RESIDUALS,
)
from .domain import is_fakir
from .science import law as law_mod

GROUP_IDENTITY = ("dataset", "grain_diameter_mm", "nail_diameter_mm", "nail_spacing_mm")


_QC_NUMBERS = set(FITS_DETECTION_QC) - set(FITS.text_columns)


def _nan_if_none(x) -> float:
    return math.nan if x is None else float(x)


def fits_table(results: Iterable[dict]) -> pd.DataFrame:
    """results/tables/fits.csv from fit-group results: one row per (group, curve).

    The columns of ``contracts.FITS``, then its diagnostics, then the reasons a fit is not
    identified, then the group's detection QC where the results carry one
    (``contracts.FITS_DETECTION_QC``).  ``reference_dataset`` and ``is_fakir`` carry the
    catalog's link forward.
    """
    rows = []
    for result in results:
        for fit in result["curves"].values():
            d = {
                **fit,
                **{k: result[k] for k in (*GROUP_IDENTITY, "reference_dataset")},
                "is_fakir": is_fakir(result),
            }
            row = {k: d.get(k) for k in FITS.columns}
            row["nail_diameter_mm"] = _nan_if_none(d.get("nail_diameter_mm"))
            row["nail_spacing_mm"] = _nan_if_none(d.get("nail_spacing_mm"))
            row["fixed"] = ";".join(d.get("fixed", []))
            row["identified"] = bool(d["identified"])
            row.update({k: d[k] for k in FITS_DIAGNOSTICS if k in d})
            row["reasons"] = "; ".join(d.get("reasons", []))
            qc = result.get("detection_qc")
            if qc is not None:
                # in the contract's order (fits.json keeps its keys sorted)
                row.update(
                    {
                        k: _nan_if_none(qc[k]) if k in _QC_NUMBERS else qc[k]
                        for k in FITS_DETECTION_QC
                    }
                )
            rows.append(row)
    df = pd.DataFrame(rows)
    if df.empty:
        return pd.DataFrame(columns=list(FITS.columns))
    return df.sort_values(["dataset", "curve"], kind="mergesort").reset_index(drop=True)


def group_results(bundles: Iterable[Mapping]) -> list[dict]:
    """Every fit group's reported result (the likelihood's) of the given series bundles (their
    ``fits.json``)."""
    return [result for bundle in bundles for result in bundle["groups"].values()]


def two_stage_results(bundles: Iterable[Mapping]) -> list[dict]:
    """Every fit group's least-squares result (the paper's procedure) of the series bundles."""
    return [result for bundle in bundles for result in bundle["two_stage"].values()]


def group_points(points: pd.DataFrame, dataset_ids) -> pd.DataFrame:
    """The points of one fit group; runs of pooled datasets are kept apart as 'dataset:run', so a
    run bootstrap resamples them whole."""
    sel = points[points["dataset"].astype(str).isin(list(dataset_ids))].copy()
    if sel["dataset"].nunique() > 1:
        sel["run"] = sel["dataset"].astype(str) + ":" + sel["run"].astype(str)
    return sel


def group_run_ends(qc: pd.DataFrame, dataset_ids) -> pd.DataFrame:
    """The run ends (QC rows) of one fit group, runs named as ``group_points`` names them."""
    return group_points(qc, dataset_ids)


def model_comparison_tables(
    bundles: Iterable[Mapping], points: Mapping[str, pd.DataFrame]
) -> tuple[pd.DataFrame, pd.DataFrame]:
    """The model comparison of every bottom group (one row per group, curve and law), and the
    residual of every point under each law, from the series' fitted values of both laws.

    ``points``: the points table of each series, by series id.
    """
    tables, residuals = [], []
    for bundle in bundles:
        comparison = bundle["model_comparison"]
        for group in sorted(comparison):
            members = bundle["groups"][group]["datasets"]
            sel = group_points(points[bundle["series"]], members)
            rows = comparison[group]
            tables.append((group, pd.DataFrame(rows)[list(MODEL_COMPARISON.columns)]))
            part = []
            for row in rows:
                pts = sel[sel["curve"] == row["curve"]]
                h = pts["h_mm"].to_numpy(float)
                angle = pts["angle_deg"].to_numpy(float)
                model = law_mod.theta_from_h(
                    h, row["theta1_deg"], row["theta2_deg"], row["lambda_mm"], row["law"]
                )
                part.append(
                    pd.DataFrame(
                        {
                            "dataset": group,
                            "curve": row["curve"],
                            "law": row["law"],
                            "run": pts["run"].to_numpy(),
                            "h_mm": h,
                            "angle_deg": angle,
                            "residual_deg": angle - model,
                        }
                    )
                )
            residuals.append((group, pd.concat(part, ignore_index=True)))
    tables.sort(key=lambda item: item[0])
    residuals.sort(key=lambda item: item[0])
    if not tables:
        return (
            pd.DataFrame(columns=list(MODEL_COMPARISON.columns)),
            pd.DataFrame(columns=list(MODEL_RESIDUALS.columns)),
        )
    return (
        pd.concat([t for _, t in tables], ignore_index=True),
        pd.concat([r for _, r in residuals], ignore_index=True),
    )
