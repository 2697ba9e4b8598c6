"""The estimators of every number a reader sees, scored on bench replicates of several designs.

Each replicate of a design (``designs``; its truth drawn by ``replicates.replicate_truth``) is
simulated and analysed as the workflow analyses logs (``analysis.reported``, with the workflow
config's law, likelihood and mass-balance options: ``plan.reported_fit_options``): each series'
likelihood, with the paper's least-squares fits beside it, then the collapse.  Scored against
the truth, per design:

- ``likelihood`` (reported): the per-plane theta1, theta2, lambda and theta1(Delta) of
  results/tables/fits.csv, the collapse slope of results/collapse.json by the configured GLS
  (``setting``: its structure/interval), the scatter tau, and the packing sd where the logs do
  not state it; the collapse slope also by the other structures and intervals of
  ``science.collapse.gls`` on the same first stage (their ``setting``), which is how the
  reported one was chosen;
- ``two_stage`` (the paper's procedure): its per-plane fits (results/tables/fits_two_stage.csv)
  and its weighted collapse (results/collapse_two_stage.json).

``score_estimators`` gives, per (design, estimator, setting, parameter, curve): bias with its
standard error, RMSE, the coverage of the 95 % intervals with its exact (Clopper-Pearson)
interval, the reported sd over the spread of the estimates (root mean square of the reported sds
over the sd of the errors), the efficiency against the Cramer-Rao bound (collapse slope, designs
without scatter) and the seconds per replicate.

Pure functions: no file I/O.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping

import numpy as np
import pandas as pd

from ..contracts import COLLAPSE_ESTIMATORS, STUDY_RECORDS
from ..errors import InputError
from ..science.collapse.gls import (
    INTERVALS,
    REPORTED_INTERVAL,
    REPORTED_STRUCTURE,
    STRUCTURES,
    collapse_gls_intervals,
)
from ..science.stats import Z95, coverage_interval
from .crlb import slope_crlb_sd
from .replicates import _message, _record, replicate_truth, simulate_replicate, two_stage_records

ESTIMATORS = ("likelihood", "two_stage")
REPORTED = "likelihood"
# The collapse variants scored beside the reported one, on the same first stage (the profile
# interval costs seconds a replicate: scored for the reported structure only).
VARIANTS = tuple((s, i) for s in STRUCTURES for i in INTERVALS if i != "profile") + (
    (REPORTED_STRUCTURE, "profile"),
)
_FAILURES = (InputError, ValueError, RuntimeError, np.linalg.LinAlgError)


def variant_label(structure: str, interval: str) -> str:
    return f"{structure}/{interval}"


REPORTED_SETTING = variant_label(REPORTED_STRUCTURE, REPORTED_INTERVAL)


def _sd_from_bounds(row: dict) -> float:
    lo, hi = row.get("lo", math.nan), row.get("hi", math.nan)
    return (hi - lo) / (2 * Z95) if np.isfinite(lo) and np.isfinite(hi) else math.nan


def _packing_truth(truth: dict) -> float:
    d = truth["defaults"]
    return float(d.get("packing_fraction_sd", 0.01)) / float(d.get("packing_fraction", 0.6))


def _likelihood_rows(table, summary, bundles, truth, truths) -> list[dict]:
    rows = two_stage_records(table, summary, truths)
    sds = {
        (r["dataset"], r["curve"]): r for r in table.to_dict("records")
    }  # the reported sds, where the interval is normal
    for row in rows:
        if row["parameter"] in ("theta1_deg", "theta1_fakir_deg", "theta2_deg"):
            key = "theta2_sd_deg" if row["parameter"] == "theta2_deg" else "theta1_sd_deg"
            row["sd"] = float(sds[(row["dataset"], row["curve"])].get(key, math.nan))
        elif row["parameter"] == "collapse_slope":
            row["sd"] = summary["slope_sd"]
    rows.append(
        {
            "parameter": "tau",
            "dataset": "",
            "curve": "",
            "grain_diameter_mm": math.nan,
            "truth": float(truth.get("tau", 0.0)),
            "estimate": summary["tau"],
            "lo": summary["tau_ci95"][0],
            "hi": summary["tau_ci95"][1],
            "identified": bool(np.isfinite(summary["tau"])),
        }
    )
    for bundle in bundles:
        packing = bundle["likelihood"]["packing_fraction_rel_sd"]
        if not packing.get("estimated"):
            continue
        lo, hi = packing["rel_sd_ci95"]
        grain = table.loc[table["dataset"].isin(list(bundle["groups"])), "grain_diameter_mm"]
        rows.append(
            {
                "parameter": "packing_rel_sd",
                "dataset": bundle["series"],
                "curve": "",
                "grain_diameter_mm": float(grain.iloc[0]) if len(grain) else math.nan,
                "truth": _packing_truth(truth),
                "estimate": packing["rel_sd"],
                "lo": lo,
                "hi": hi,
                "identified": not packing.get("at_bound", False),
            }
        )
    return rows


def _variant_rows(bundles, truth) -> list[dict]:
    """The collapse slope by every structure and interval, on the reported first stage."""
    from ..analysis import collapse_inputs

    keys, x, y, cov = collapse_inputs(bundles)
    planes = [k[0] for k in keys]
    out = []
    for structure in STRUCTURES:
        asked = [
            i for s, i in VARIANTS if s == structure and variant_label(s, i) != REPORTED_SETTING
        ]
        if not asked:
            continue
        started = time.perf_counter()
        # one fit of the structure's scatter serves each of its intervals
        fits = collapse_gls_intervals(x, y, cov, planes, structure, asked)
        seconds = time.perf_counter() - started  # each interval is charged the whole fit
        out += [
            (variant_label(structure, interval), seconds, _variant_row(fits[interval], truth))
            for interval in asked
        ]
    return out


def _variant_row(fit: dict, truth: dict) -> dict:
    return {
        "parameter": "collapse_slope",
        "dataset": "",
        "curve": "",
        "grain_diameter_mm": math.nan,
        "truth": truth["collapse_slope"],
        "estimate": fit["slope"],
        "lo": fit["slope_ci95"][0],
        "hi": fit["slope_ci95"][1],
        "identified": bool(np.isfinite(fit["slope"])),
        "sd": fit["slope_sd"],
    }


def run_estimators(
    calibration: dict,
    design: dict,
    replicate: int,
    seed: int,
    method: str = "covariance",
    contamination: bool = True,
    fit: Mapping | None = None,
) -> pd.DataFrame:
    """Simulate one replicate of a design and analyse it as the workflow does: its records
    (``contracts.STUDY_RECORDS``); ``method``: the least-squares fits' interval method;
    ``contamination``: False, the likelihood without its mixture (how it was chosen); ``fit``:
    the reported fits' options of the workflow config (``plan.reported_fit_options``: law,
    packing sd, run effects, mass-balance limits), ``analysis.reported``'s defaults where
    absent."""
    from .. import analysis
    from ..domain import catalog_of
    from ..science.collapse.weighted_line import collapse_points, collapse_summary

    truth = replicate_truth(calibration, replicate, seed, design=design)
    datasets, truths = simulate_replicate(truth)
    crlb = slope_crlb_sd(truth, truths) if truth["tau"] == 0 else math.nan
    base = dict(
        replicate=int(replicate),
        design=design["name"],
        method=method,
        slope_crlb_sd=crlb,
        tau=float(truth["tau"]),
        n_datasets=len(datasets),
    )
    out = []

    def add(estimator, setting, seconds, rows):
        for row in rows:
            if row["parameter"] == "collapse_slope":
                row["truth"] = truth["collapse_slope"]
            row.setdefault("sd", _sd_from_bounds(row))
            out.append(
                _record(**base, estimator=estimator, setting=setting, seconds=seconds, **row)
            )

    started = time.perf_counter()
    try:
        catalog = catalog_of(datasets.values())
        table, summary, bundles = analysis.reported(
            catalog,
            datasets,
            method=method,
            seed=truth["seed"],
            compare_laws=False,
            influence=False,
            contamination=contamination,
            **dict(fit or {}),
        )
        seconds = time.perf_counter() - started
        add(
            REPORTED,
            REPORTED_SETTING,
            seconds,
            _likelihood_rows(table, summary, bundles, truth, truths),
        )
        for label, extra, row in _variant_rows(bundles, truth):
            add(REPORTED, label, seconds + extra, [row])
        two_stage = analysis.fits_table(r for b in bundles for r in b["two_stage"].values())
        paper = collapse_summary(collapse_points(two_stage))
        add("two_stage", "none", seconds, two_stage_records(two_stage, paper, truths))
    except _FAILURES as exc:
        for estimator in ESTIMATORS:
            out.append(_record(**base, estimator=estimator, setting="", error=_message(exc)))
    frame = pd.DataFrame(out, columns=list(STUDY_RECORDS.columns))
    frame["error"] = frame["error"].fillna("").astype(str)
    return frame


def run_estimator_chunk(calibration, design, replicates, seed, method, fit=None) -> pd.DataFrame:
    frames = [
        run_estimators(calibration, design, r, seed, method=method, fit=fit) for r in replicates
    ]
    if not frames:
        return pd.DataFrame(columns=list(STUDY_RECORDS.columns))
    return pd.concat(frames, ignore_index=True)


def _score_group(g: pd.DataFrame) -> dict:
    truth, est = g["truth"].to_numpy(float), g["estimate"].to_numpy(float)
    finite = np.isfinite(truth) & np.isfinite(est)
    err = est[finite] - truth[finite]
    lo, hi = g["lo"].to_numpy(float), g["hi"].to_numpy(float)
    with_ci = finite & np.isfinite(lo) & np.isfinite(hi)
    n_cov = int(((lo <= truth) & (truth <= hi))[with_ci].sum())
    n_ci = int(with_ci.sum())
    c_lo, c_hi = coverage_interval(n_cov, n_ci)
    mse = float(np.mean(err**2)) if err.size else math.nan
    spread = float(np.std(err, ddof=1)) if err.size > 1 else math.nan
    sd = g["sd"].to_numpy(float)[finite]
    sd = sd[np.isfinite(sd)]
    crlb = g["slope_crlb_sd"].to_numpy(float)[finite]
    slope = bool((g["parameter"] == "collapse_slope").all())
    return {
        "n_replicates": int(g["replicate"].nunique()),
        "n_estimates": int(err.size),
        "bias": float(err.mean()) if err.size else math.nan,
        "bias_se": spread / math.sqrt(err.size) if err.size > 1 else math.nan,
        "rmse": math.sqrt(mse) if err.size else math.nan,
        "coverage95": n_cov / n_ci if n_ci else math.nan,
        "coverage95_lo": c_lo,
        "coverage95_hi": c_hi,
        "sd_over_spread": float(math.sqrt(np.mean(sd**2)) / spread)
        if sd.size and spread > 0
        else math.nan,
        "efficiency_crlb_mse": float(np.mean(crlb**2) / mse)
        if slope and mse > 0 and np.all(np.isfinite(crlb))
        else math.nan,
        "seconds_per_replicate": float(g.drop_duplicates("replicate")["seconds"].median()),
    }


def score_estimators(records: pd.DataFrame, reported: str = REPORTED) -> pd.DataFrame:
    """One row per (design, estimator, setting, parameter, curve):
    ``contracts.COLLAPSE_ESTIMATORS``; curve is empty for the collapse slope, tau and the
    packing sd."""
    errors = records["error"].fillna("") != ""
    failed = records[errors].groupby(["design", "estimator"])["replicate"].nunique().to_dict()
    ok = records[~errors].copy()
    ok["curve"] = ok["curve"].fillna("").astype(str)
    rows = []
    keys = ["design", "estimator", "setting", "parameter", "curve"]
    for (design, estimator, setting, parameter, curve), g in ok.groupby(keys, sort=False):
        rows.append(
            {
                "design": design,
                "estimator": estimator,
                "setting": setting,
                "parameter": parameter,
                "curve": curve,
                "reported": estimator == reported and setting == REPORTED_SETTING,
                "tau": float(g["tau"].iloc[0]),
                "n_failed": failed.get((design, estimator), 0),
                **_score_group(g),
            }
        )
    table = pd.DataFrame(rows, columns=list(COLLAPSE_ESTIMATORS.columns))
    table = table.sort_values(
        ["design", "parameter", "curve", "estimator", "setting"], kind="stable"
    )
    return table.reset_index(drop=True)
