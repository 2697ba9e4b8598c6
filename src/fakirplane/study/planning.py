"""The experiment planner: which grain sizes, spacings and how many runs buy a target precision.

For a design (``study.design``) the plan answers, from the fast answer (``study.information``,
the expected Fisher information under the bench's noise model):

- the predicted sd of every parameter, of the collapse slope, of theta1(Delta) and of h_c;
- the runs per dataset that reach a target sd of the slope or of theta1(Delta) (every plane's),
  or why no number of runs does (with tau > 0 the slope's sd has a floor, tau / |x|, that only
  more planes lower);
- which single addition gains the most slope precision per run added: one more run on each
  plane, one more grain size, one denser spacing, or thicker pours (these add avalanches, not
  runs: their cost is counted in the runs that would take as long, at the design's mean number
  of avalanches per run);
- the slope's predicted sd against the runs per dataset, for the design and the best candidate
  of each kind, with the checked answer's points;
- where the design or its priors leave the data's range (the forest calculator's check,
  ``science.forest.calculator.range_check``), and what it cannot identify, in words.

With replicate records (``study.design_check``), the checked answer stands beside the fast one:
RMSE and coverage per quantity, and how far the predicted sd lies from the RMSE.

Pure functions: no file I/O.  The result holds no wall times, so the same inputs give the same
bytes.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pandas as pd

from ..domain import CURVES
from ..science.forest.calculator import (
    PAPER_D_OVER_D_RANGE,
    PAPER_GAP_OVER_D_RANGE,
    PAPER_H_OVER_D_MAX,
    range_check,
)
from ..science.forest.inputs import GRAIN_MM_BOUNDS
from .design import Design, dataset_label, plane_label, unmeasurable_planes
from .design_check import KEY_COLUMNS, compare, quantity_key, score_check
from .information import (
    INFORMATION_RUNS,
    InformationCache,
    assemble,
    design_information,
    gls_slope_sd,
    precision,
)

# Runs per dataset of the figure's curves.
RUNS_GRID = (2, 3, 4, 6, 8, 12, 16, 24, 32, 48, 64, 96, 128)
MAX_RUNS = 100_000  # runs per dataset beyond which a target counts as out of reach
THICKER_POURS = 1.5  # h0_over_d max multiplied by this
DENSER_SPACING = math.sqrt(2.0)  # the densest spacing divided by this (the paper's step)
KINDS = {
    "run": "one more run",
    "grain": "one more grain size",
    "spacing": "a denser spacing",
    "pours": "thicker pours",
}


def basis(design: Design) -> str:
    """What every prediction rests on, in words."""
    s = design.setup
    return (
        "The predictions rest on the virtual bench's noise model: a trigger scatter of "
        f"{s['trigger_sd_deg']:g} deg (start) and {s['stop_sd_deg']:g} deg (stop), angles read "
        f"to {s['angle_resolution_deg']:g} deg, a packing-fraction sd of "
        f"{s['packing_fraction_sd']:g} shared by the points of a run, the bench's tilt and "
        "avalanche procedure, the layer law of eq. (1) and the collapse line of eq. (3) with "
        f"the planes scattered about it by tau = {design.priors.tau:.3g} in tan theta1.  A bench "
        "with other noise, or a material off these laws, will do differently."
    )


def _public_slope(slope: dict) -> dict:
    return {k: v for k, v in slope.items() if k != "c_y"}


def _totals(di) -> tuple[float, float]:
    """(runs, expected avalanches) of a design's datasets."""
    runs = sum(d["runs"] for d, _ in di.datasets)
    avalanches = sum(d["runs"] * ri.avalanches_per_run for d, ri in di.datasets)
    return float(runs), float(avalanches)


# ----------------------------------------------------------------------- runs for a target


def _slope_sd_scaled(slope: dict, factor: float) -> float:
    """The slope's sd with every dataset's runs multiplied by ``factor`` (information is
    linear in runs: C_y scales as 1/factor, tau stays)."""
    x = np.asarray(slope["x"], float)
    return gls_slope_sd(x, slope["c_y"] / factor, slope["tau"])


def runs_needed(design: Design, cache, base: dict, target_slope_sd=None, target_theta1_sd_deg=None):
    """Runs per dataset that reach each target given ({} when none is)."""
    out = {}
    n0 = design.runs_per_dataset
    if target_slope_sd is not None:
        out["slope"] = _slope_target(design, cache, base, float(target_slope_sd), n0)
    if target_theta1_sd_deg is not None:
        out["theta1"] = _theta1_target(design, cache, base, float(target_theta1_sd_deg), n0)
    return out


def _verified(design, cache, n, measure, target, limit=12):
    """The fewest runs per dataset, from a first guess ``n``, whose predicted ``measure`` (an
    sd, None while something is not identified) meets the target: (N, value, precision), N
    None when MAX_RUNS do not.  Each step scales N by (value / target)^2, as an sd of the
    curves does, or doubles it while something is not identified; then steps back while the
    target still holds."""

    def at(k):
        pr = precision(design_information(design.with_runs(k), cache))
        return measure(pr), pr

    value, pr = at(n)
    for _ in range(limit):
        if value is not None and value <= target:
            break
        grown = 2 * n if value is None else math.ceil(n * (value / target) ** 2 - 1e-9)
        n = min(max(grown, n + 1), MAX_RUNS)
        value, pr = at(n)
        if n == MAX_RUNS:
            break
    if value is None or value > target:
        return None, value, pr
    while n > 1:
        smaller, smaller_pr = at(n - 1)
        if smaller is None or smaller > target:
            break
        n, value, pr = n - 1, smaller, smaller_pr
    return n, value, pr


def _slope_target(design, cache, base, target, n0) -> dict:
    slope = base["slope"]
    out = {"target_sd": target, "runs_per_dataset": None, "reachable": False, "reason": ""}
    if not slope["identified"]:
        out["reason"] = f"the design does not identify the slope: {slope['reason']}"
        return out
    if target <= slope["floor_sd"]:
        out["reason"] = (
            f"the planes' scatter about the collapse line (tau = {slope['tau']:.3g}) keeps the "
            f"slope's sd above {slope['floor_sd']:.3g} however many runs: add planes (grain "
            "sizes or spacings, see the additions)"
        )
        return out
    lo, hi = 1e-6, 1e9
    if _slope_sd_scaled(slope, hi) > target:
        out["reason"] = "not reached within a billion times the runs"
        return out
    for _ in range(200):
        mid = math.sqrt(lo * hi)
        lo, hi = (mid, hi) if _slope_sd_scaled(slope, mid) > target else (lo, mid)
        if hi / lo < 1 + 1e-9:
            break
    n, sd, pr = _verified(
        design, cache, max(1, math.ceil(hi * n0 - 1e-9)), lambda p: p["slope"]["sd"], target
    )
    out.update(
        runs_per_dataset=n,
        reachable=n is not None,
        predicted_sd=sd,
        total_runs=None
        if n is None
        else _totals(design_information(design.with_runs(n), cache))[0],
    )
    return out


def _theta1_target(design, cache, base, target, n0) -> dict:
    out = {"target_sd_deg": target, "runs_per_dataset": None, "reachable": False, "reason": ""}
    rows = [r for r in base["parameters"] if r["quantity"] == "theta1_deg"]
    never = [r["reason"] for r in rows if "tilt limit" in r["reason"]]
    if never:
        out["reason"] = f"not with these planes: {never[0]}"
        return out
    sds = [r["sd"] for r in rows if r["sd"] is not None]
    # sd scales as 1/sqrt(runs); planes not identified yet (too few runs) join as runs grow.
    guess = n0 * (max(sds) / target) ** 2 if sds else 4.0 * n0
    n, sd, pr = _verified(
        design, cache, max(1, math.ceil(guess - 1e-9)), _theta1_max_if_all, target
    )
    out.update(runs_per_dataset=n, reachable=n is not None, predicted_sd_deg=sd)
    if n is None:
        reasons = {r["reason"] for r in pr["parameters"] if r["quantity"] == "theta1_deg"}
        out["reason"] = "; ".join(sorted(reasons - {""})) or (
            f"the largest sd is still {sd:.3g} deg at {MAX_RUNS} runs per dataset"
        )
    return out


def _theta1_max_if_all(pr) -> float | None:
    rows = [r for r in pr["parameters"] if r["quantity"] == "theta1_deg"]
    return None if any(r["sd"] is None for r in rows) else max(r["sd"] for r in rows)


# -------------------------------------------------------------------------- single additions


def _new_grains(design: Design) -> list[float]:
    """Candidate grain sizes: the log midpoint of each gap, and one step beyond each end."""
    g = list(design.grains_mm)
    ratios = [b / a for a, b in zip(g, g[1:], strict=False)]
    step = float(np.median(ratios)) if ratios else math.sqrt(2.0)
    out = [math.sqrt(a * b) for a, b in zip(g, g[1:], strict=False)]
    out += [g[0] / step, g[-1] * step]
    return sorted(round(v, 3) for v in out if GRAIN_MM_BOUNDS[0] <= v <= 20.0)


def _candidate_row(kind, text, pr, base, runs_added, extra_avalanches, mean_avalanches, notes):
    sd0, sd = base["slope"]["sd"], pr["slope"]["sd"]
    cost = (
        runs_added
        if runs_added > 0
        else extra_avalanches / mean_avalanches
        if mean_avalanches > 0
        else 0.0
    )
    gain = None if sd is None or sd0 is None else 100.0 * (1.0 - sd / sd0)
    return {
        "kind": kind,
        "addition": text,
        "runs_added": int(runs_added),
        "extra_avalanches": float(extra_avalanches),
        "cost_runs": float(cost),
        "slope_sd": sd,
        "slope_sd_gain_pct": gain,
        "gain_pct_per_run": None if gain is None or cost <= 0 else gain / cost,
        "theta1_sd_max_deg": pr["theta1_sd_max_deg"],
        "slope_identified": bool(pr["slope"]["identified"]),
        "notes": notes,
    }


def single_additions(design: Design, cache, di, base) -> tuple[list[dict], dict]:
    """Every single addition with its predicted slope sd, ranked by precision gained per run
    added; and the best candidate design of each kind but "run" (for the figure)."""
    runs0, avalanches0 = _totals(di)
    mean_av = avalanches0 / runs0 if runs0 else 1.0
    rows, best = [], {}
    for i, (d, ri) in enumerate(di.datasets):
        datasets = list(di.datasets)
        datasets[i] = ({**d, "runs": d["runs"] + 1}, ri)
        pr = precision(assemble(design, datasets))
        rows.append(
            _candidate_row(
                "run",
                f"one more run on {d['label']}",
                pr,
                base,
                1,
                ri.avalanches_per_run,
                mean_av,
                [],
            )
        )

    def candidate(kind, text, cand: Design, notes):
        cdi = design_information(cand, cache)
        pr = precision(cdi)
        runs, avalanches = _totals(cdi)
        skipped = [s for s in cand.skipped if s not in design.skipped]
        row = _candidate_row(
            kind, text, pr, base, runs - runs0, avalanches - avalanches0, mean_av, notes + skipped
        )
        rows.append(row)
        key = row["gain_pct_per_run"] if row["gain_pct_per_run"] is not None else -math.inf
        if kind not in best or key > best[kind][0]:
            best[kind] = (key, text, cand, pr)

    data = design.priors.data_range or {}
    for g in _new_grains(design):
        cand = _with(design, grains_mm=tuple(sorted((*design.grains_mm, g))))
        notes = _limit_notes(_grain_limits(cand, [g], data))
        candidate("grain", f"one more grain size, d_g = {g:g} mm", cand, notes)
    if design.planes:
        d_mm, s_mm = min(design.planes, key=lambda p: p[1])
        plane = (d_mm, round(s_mm / DENSER_SPACING, 4))
    else:
        plane = (2.0, 14.1421)  # the paper's sparser forest
    cand = _with(design, planes=tuple(sorted({*design.planes, plane}, key=lambda p: -p[1])))
    notes = _limit_notes(_plane_limits(cand, [plane]))
    candidate("spacing", f"a plane with nails at {plane_label(plane)}", cand, notes)
    h0 = (design.h0_over_d[0], round(design.h0_over_d[1] * THICKER_POURS, 3))
    cand = replace(design, h0_over_d=h0)
    notes = _limit_notes([_pour_limit(cand)])
    candidate("pours", f"thicker pours, h0/d_g up to {h0[1]:g}", cand, notes)
    rows.sort(key=lambda r: -math.inf if r["gain_pct_per_run"] is None else -r["gain_pct_per_run"])
    for rank, row in enumerate(rows, start=1):
        row["rank"] = rank
    return rows, {kind: (text, cand, pr) for kind, (_, text, cand, pr) in best.items()}


def _with(design: Design, **changes) -> Design:
    cand = replace(design, **changes)
    return replace(cand, skipped=tuple(unmeasurable_planes(cand)))


def _limit_notes(checks) -> list[str]:
    return [c["message"] for c in checks if not c["inside"]]


# ------------------------------------------------------------------------------------ limits


def _plane_limits(design: Design, planes) -> list[dict]:
    checks = []
    for grain in design.grains_mm:
        for d_mm, s_mm in planes:
            if grain >= s_mm - d_mm:
                continue
            where = dataset_label(grain, (d_mm, s_mm))
            checks.append(
                range_check("D_over_d", d_mm / grain, *PAPER_D_OVER_D_RANGE, f"D/d_g ({where})")
            )
            checks.append(
                range_check(
                    "gap_over_d",
                    (s_mm - d_mm) / grain,
                    *PAPER_GAP_OVER_D_RANGE,
                    f"(Delta - D)/d_g ({where})",
                )
            )
    return checks


def _pour_limit(design: Design) -> dict:
    return range_check(
        "h0_over_d",
        design.h0_over_d[1],
        None,
        PAPER_H_OVER_D_MAX,
        "the thickest pour h0/d_g",
        against="the data's range, the paper's",
    )


def _grain_limits(design: Design, grains, data) -> list[dict]:
    if "grain_diameter_mm" not in data:
        return []
    lo, hi = data["grain_diameter_mm"]
    return [
        range_check(
            "grain_diameter_mm",
            g,
            lo,
            hi,
            f"d_g (priors {'interpolated' if lo <= g <= hi else 'extrapolated'} in log d_g)",
            against="the fitted grain sizes",
        )
        for g in grains
    ]


def design_limits(design: Design) -> list[dict]:
    """Every check of the design and its priors against the ranges the data covered."""
    data = design.priors.data_range or {}
    checks = _plane_limits(design, design.planes) + [_pour_limit(design)]
    if design.priors.fitted:
        checks += _grain_limits(design, design.grains_mm, data)
    else:
        # Priors given directly: compared with what was fitted, where there are fits.
        for curve in CURVES:
            for key in ("theta1_deg", "theta2_deg", "lambda_over_d"):
                rng = data.get(f"{key}:{curve}")
                if rng is not None:
                    value = design.priors.curves[curve][key][0]
                    checks.append(
                        range_check(
                            f"{key}:{curve}",
                            value,
                            *rng,
                            f"the {curve} prior {key}",
                            against="the fitted values' range",
                        )
                    )
    for key, text in (("collapse_slope", "the collapse slope prior"), ("tau", "the prior tau")):
        rng = data.get(key)
        if rng is not None:
            value = getattr(design.priors, key)
            checks.append(range_check(key, value, *rng, text, against="the data's 95 % interval"))
    return checks


# ------------------------------------------------------------------------------------ the plan


def _predicted_map(pr) -> dict:
    return {quantity_key(r): r["sd"] for r in pr["parameters"]}


def checked_answer(design: Design, cache, records: pd.DataFrame) -> dict:
    """The replicates scored and set beside the fast answer at the same runs per dataset."""
    scored = score_check(records)
    rows = []
    for runs in sorted({int(r["runs_per_dataset"]) for r in scored}):
        pr = precision(design_information(design.with_runs(runs), cache))
        rows += compare(
            _predicted_map(pr), [r for r in scored if int(r["runs_per_dataset"]) == runs]
        )
    slope = [r for r in rows if r["quantity"] == "collapse_slope"]
    with_sd = [r for r in rows if r["predicted_sd"] is not None]
    ratios = np.array([r["predicted_over_rmse"] for r in with_sd], float)
    return {
        "estimator": "the likelihood of the whole experiment (science.likelihood.series), reported",
        "n_replicates": int(records["replicate"].nunique()),
        "n_failed": int(records.loc[records["error"] != "", "replicate"].nunique()),
        "quantities": rows,
        "slope": slope,
        "agreement": {
            "fraction_inside_rmse_interval": float(
                np.mean([r["predicted_inside_rmse_interval"] for r in with_sd])
            )
            if with_sd
            else None,
            "median_predicted_over_rmse": float(np.median(ratios)) if ratios.size else None,
            "range_predicted_over_rmse": [float(ratios.min()), float(ratios.max())]
            if ratios.size
            else None,
        },
    }


def plan(
    design: Design,
    seed: int,
    target_slope_sd=None,
    target_theta1_sd_deg=None,
    records: pd.DataFrame | None = None,
    information_runs: int = INFORMATION_RUNS,
    additions: bool = True,
) -> dict:
    """Everything the planner says about one design (module doc)."""
    cache = InformationCache(seed, information_runs)
    di = design_information(design, cache)
    fast = precision(di)
    ranked, best = single_additions(design, cache, di, fast) if additions else ([], {})
    curves = [("this design", fast["slope"])] + [
        (text, pr["slope"]) for _kind, (text, _cand, pr) in sorted(best.items())
    ]
    n0 = design.runs_per_dataset
    against_runs = [
        {"design": name, "runs_per_dataset": n, "slope_sd": _slope_sd_scaled(s, n / n0)}
        for name, s in curves
        if s["identified"]
        for n in RUNS_GRID
    ]
    limits = design_limits(design)
    outside = [c["message"] for c in limits if not c["inside"]]
    runs, avalanches = _totals(di)
    not_identified = [
        r for r in fast["parameters"] if not r["identified"] and r.get("crossover", True)
    ]
    return {
        "description": design.description,
        "basis": basis(design),
        "design": design.describe(),
        "priors": design.priors.describe(),
        "datasets": [
            {
                "dataset": d["label"],
                "runs": d["runs"],
                "avalanches_per_run": ri.avalanches_per_run,
                "points_per_run": dict(ri.points_per_run),
                "runs_ending_at_tilt_limit": ri.tilt_limit_fraction,
            }
            for d, ri in di.datasets
        ],
        "total_runs": runs,
        "expected_avalanches": avalanches,
        "information_runs": int(information_runs),
        "seed": int(seed),
        "fast": {**fast, "slope": _public_slope(fast["slope"])},
        "identified": not not_identified,
        "not_identified": [
            {"quantity": r["quantity"], "where": _where(r), "reason": r["reason"]}
            for r in not_identified
        ],
        "targets": runs_needed(design, cache, fast, target_slope_sd, target_theta1_sd_deg),
        "additions": ranked,
        "sd_against_runs": against_runs,
        "limits": limits,
        "extrapolation": bool(outside),
        "extrapolation_reasons": outside,
        "checked": None
        if records is None or records.empty
        else checked_answer(design, cache, records),
    }


def _where(row) -> str:
    if row["grain_diameter_mm"] is None:
        return "the collapse"
    plane = (
        None
        if row["nail_spacing_mm"] is None
        else (row["nail_diameter_mm"], row["nail_spacing_mm"])
    )
    return f"{dataset_label(row['grain_diameter_mm'], plane)}, {row['curve']}"


def precision_table(result: dict) -> pd.DataFrame:
    """The plan's precision table (``contracts.PLANNING_PRECISION``): the fast answer's sd of
    every quantity, beside the checked answer's RMSE at the design's runs per dataset."""
    from ..contracts import PLANNING_PRECISION

    n0 = result["design"]["runs_per_dataset"]
    checked = {}
    if result["checked"]:
        for r in result["checked"]["quantities"]:
            if int(r["runs_per_dataset"]) == n0:
                checked[quantity_key(r)] = r
    rows = []
    for r in result["fast"]["parameters"]:
        c = checked.get(quantity_key(r), {})
        rows.append(
            {
                **{k: r[k] for k in KEY_COLUMNS},
                "prior": r["prior"],
                "predicted_sd": r["sd"],
                "identified": r["identified"],
                "reason": r["reason"],
                "runs_per_dataset": n0,
                "n_replicates": c.get("n_replicates"),
                "rmse": c.get("rmse"),
                "rmse_lo": c.get("rmse_lo"),
                "rmse_hi": c.get("rmse_hi"),
                "bias": c.get("bias"),
                "coverage95": c.get("coverage95"),
                "coverage95_lo": c.get("coverage95_lo"),
                "coverage95_hi": c.get("coverage95_hi"),
                "mean_reported_sd": c.get("mean_sd"),
                "predicted_over_rmse": c.get("predicted_over_rmse"),
            }
        )
    return pd.DataFrame(rows, columns=list(PLANNING_PRECISION.columns))
