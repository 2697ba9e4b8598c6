"""Scoring the study: bias, RMSE, coverage and efficiency of each method and estimator."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from ..contracts import JOINT_VS_TWO_STAGE, SPEED_ACCURACY
from ..domain import grain_key
from ..science.stats import coverage_interval
from .plan import SETTING_OPTION, setting_label
from .replicates import EXTRA_PARAMETERS, SCORED_PARAMETERS


def score_estimates(truth, estimate, lo, hi) -> dict:
    """Bias, RMSE, relative RMSE, 95% coverage and mean CI width of a set of estimates.

    Estimates that are not finite are left out of bias/RMSE (n_estimates counts the rest);
    intervals with a missing bound are left out of coverage and width (n_with_ci counts the
    rest).  An interval covers when lo <= truth <= hi.
    """
    truth, estimate, lo, hi = (np.asarray(v, dtype=float) for v in (truth, estimate, lo, hi))
    ok = np.isfinite(truth) & np.isfinite(estimate)
    err = estimate[ok] - truth[ok]
    with_ci = np.isfinite(truth) & np.isfinite(lo) & np.isfinite(hi)
    covered = (lo[with_ci] <= truth[with_ci]) & (truth[with_ci] <= hi[with_ci])
    n_ci = int(with_ci.sum())
    c_lo, c_hi = coverage_interval(int(covered.sum()), n_ci)
    nonzero = ok & (truth != 0)
    return {
        "bias": float(err.mean()) if err.size else math.nan,
        "rmse": float(math.sqrt(np.mean(err**2))) if err.size else math.nan,
        "rel_rmse": (
            float(math.sqrt(np.mean((estimate[nonzero] / truth[nonzero] - 1) ** 2)))
            if nonzero.any()
            else math.nan
        ),
        "error_sd": float(np.std(err, ddof=1)) if err.size > 1 else math.nan,
        "coverage95": float(covered.mean()) if n_ci else math.nan,
        "coverage95_lo": c_lo,
        "coverage95_hi": c_hi,
        "ci_width": float(np.mean(hi[with_ci] - lo[with_ci])) if n_ci else math.nan,
        "n_estimates": int(ok.sum()),
        "n_with_ci": n_ci,
    }


def efficiency(crlb_sd, truth, estimate) -> float:
    """Mean Cramer-Rao variance over the replicates / observed variance of the errors."""
    crlb_sd, truth, estimate = (np.asarray(v, dtype=float) for v in (crlb_sd, truth, estimate))
    ok = np.isfinite(crlb_sd) & np.isfinite(truth) & np.isfinite(estimate)
    if ok.sum() < 2:
        return math.nan
    observed = float(np.var(estimate[ok] - truth[ok], ddof=1))
    return float(np.mean(crlb_sd[ok] ** 2) / observed) if observed > 0 else math.nan


def _seconds_per_dataset(frame: pd.DataFrame) -> float:
    per = frame.dropna(subset=["seconds"]).drop_duplicates("replicate")
    n = per["n_datasets"].sum()
    return float(per["seconds"].sum() / n) if n else math.nan


def _parameter_order(name: str) -> tuple:
    order = list(SCORED_PARAMETERS) + list(EXTRA_PARAMETERS)
    return (order.index(name) if name in order else len(order), name)


def _setting_order(label: str) -> tuple:
    value = label.split("=", 1)[1] if "=" in label else ""
    return (int(value) if value.isdigit() else -1, label)


def score(records: pd.DataFrame, default_method: str, default_setting=None) -> pd.DataFrame:
    """The speed_accuracy table: one row per (method, setting, parameter), two-stage estimator.

    ``default`` marks the configured method/setting.  ``crlb_sd`` (root-mean-square bound over
    the replicates) and ``efficiency_crlb`` are filled on the collapse_slope rows only.
    """
    two = records[records["estimator"] == "two_stage"]
    default_label = setting_label(default_method, default_setting)
    methods = [m for m in SETTING_OPTION if m in set(two["method"])]
    rows = []
    for method in methods:
        by_method = two[two["method"] == method]
        for label in sorted(by_method["setting"].unique(), key=_setting_order):
            group = by_method[by_method["setting"] == label]
            failed = group[group["error"].astype(str) != ""]
            ok = group[group["error"].astype(str) == ""]
            seconds = _seconds_per_dataset(ok)
            n_rep = int(group["replicate"].nunique())
            for parameter in sorted(ok["parameter"].dropna().unique(), key=_parameter_order):
                sub = ok[ok["parameter"] == parameter]
                s = score_estimates(sub["truth"], sub["estimate"], sub["lo"], sub["hi"])
                crlb, eff = math.nan, math.nan
                if parameter == "collapse_slope":
                    cr = sub["slope_crlb_sd"].to_numpy(float)
                    crlb = (
                        float(math.sqrt(np.nanmean(cr**2))) if np.isfinite(cr).any() else math.nan
                    )
                    eff = efficiency(cr, sub["truth"], sub["estimate"])
                rows.append(
                    {
                        "method": method,
                        "setting": label,
                        "default": bool(method == default_method and label == default_label),
                        "parameter": parameter,
                        "seconds_per_dataset": seconds,
                        **{k: s[k] for k in ("bias", "rmse", "coverage95", "ci_width")},
                        "n_replicates": n_rep,
                        "n_estimates": s["n_estimates"],
                        "n_with_ci": s["n_with_ci"],
                        "n_failed": int(failed["replicate"].nunique()),
                        "coverage95_lo": s["coverage95_lo"],
                        "coverage95_hi": s["coverage95_hi"],
                        "rel_rmse": s["rel_rmse"],
                        "crlb_sd": crlb,
                        "efficiency_crlb": eff,
                    }
                )
    return pd.DataFrame(rows, columns=list(SPEED_ACCURACY.columns))


def joint_vs_two_stage(records: pd.DataFrame) -> pd.DataFrame:
    """RMSE of the joint fit against the two-stage estimate, paired on the same replicates.

    The two-stage rows are those of the method/setting the joint fit ran with.  theta1 is
    theta1_inf (the plane without nails), matched per (replicate, grain size, curve).  The
    collapse slope comes first.
    """
    joint = records[(records["estimator"] == "joint") & (records["error"].astype(str) == "")]
    if joint.empty:
        return pd.DataFrame(columns=list(JOINT_VS_TWO_STAGE.columns))
    method, label = joint["method"].iloc[0], joint["setting"].iloc[0]
    two = records[
        (records["estimator"] == "two_stage")
        & (records["method"] == method)
        & (records["setting"] == label)
        & (records["error"].astype(str) == "")
    ]
    key = ["replicate", "parameter", "curve", "grain_diameter_mm"]
    cols = [*key, "truth", "estimate", "lo", "hi", "slope_crlb_sd"]
    j = joint[cols].copy()
    t = two[two["parameter"].isin(SCORED_PARAMETERS)][cols].copy()
    for frame in (j, t):
        frame["curve"] = frame["curve"].fillna("").astype(str)
        frame["grain_diameter_mm"] = grain_key(frame["grain_diameter_mm"]).fillna(-1)
    pairs = j.merge(t, on=key, suffixes=("_j", "_t"))
    rows = []
    for parameter in SCORED_PARAMETERS:
        sub = pairs[pairs["parameter"] == parameter]
        sub = sub[np.isfinite(sub["estimate_j"]) & np.isfinite(sub["estimate_t"])]
        sj = score_estimates(sub["truth_j"], sub["estimate_j"], sub["lo_j"], sub["hi_j"])
        st = score_estimates(sub["truth_j"], sub["estimate_t"], sub["lo_t"], sub["hi_t"])
        eff_j = eff_t = crlb = math.nan
        if parameter == "collapse_slope":
            cr = sub["slope_crlb_sd_j"].to_numpy(float)
            crlb = float(math.sqrt(np.nanmean(cr**2))) if np.isfinite(cr).any() else math.nan
            eff_j = efficiency(cr, sub["truth_j"], sub["estimate_j"])
            eff_t = efficiency(cr, sub["truth_j"], sub["estimate_t"])
        ratio = sj["rmse"] / st["rmse"] if st["rmse"] and np.isfinite(st["rmse"]) else math.nan
        rows.append(
            {
                "parameter": parameter,
                "rmse_joint": sj["rmse"],
                "rmse_two_stage": st["rmse"],
                "rmse_ratio_joint_over_two_stage": ratio,
                "n_replicates": int(sub["replicate"].nunique()),
                "n_estimates": int(len(sub)),
                "bias_joint": sj["bias"],
                "bias_two_stage": st["bias"],
                "coverage95_joint": sj["coverage95"],
                "coverage95_two_stage": st["coverage95"],
                "ci_width_joint": sj["ci_width"],
                "ci_width_two_stage": st["ci_width"],
                "efficiency_crlb_joint": eff_j,
                "efficiency_crlb_two_stage": eff_t,
                "crlb_sd": crlb,
                "seconds_per_dataset_joint": _seconds_per_dataset(
                    joint[joint["replicate"].isin(sub["replicate"])]
                ),
                "seconds_per_dataset_two_stage": _seconds_per_dataset(
                    two[two["replicate"].isin(sub["replicate"])]
                ),
                "two_stage_method": f"{method} ({label})" if label != "none" else method,
            }
        )
    order = ["collapse_slope", "theta1_deg", "theta2_deg", "lambda_mm"]
    out = pd.DataFrame(rows, columns=list(JOINT_VS_TWO_STAGE.columns))
    out["_o"] = out["parameter"].map(order.index)
    return out.sort_values("_o", kind="mergesort").drop(columns="_o").reset_index(drop=True)
