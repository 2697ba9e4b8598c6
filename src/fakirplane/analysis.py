"""The analysis, stage by stage: the one entry point of the workflow's scripts and of the study.

Two-stage (the paper's method): fit each fit group's curves, bottom groups first, then every
fakir group with theta2 and lambda held at its bottom reference's fit (the link the catalog
resolved); gather the fits into one table; collapse the fakir planes' theta1 onto D d_g/Delta^2.
The workflow does the first part one series (one grain size) at a time: its datasets'
thickness, mass balance and fits, and the comparison of both laws on its bottom group.  The
joint fit works on the same groups.  Pure: data in, tables out.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np
import pandas as pd

from .contracts import POINT_INFLUENCE
from .domain import CURVES, Catalog, is_fakir
from .errors import InputError
from .gather import fits_table, group_points, group_run_ends
from .science.likelihood.censoring import group_tilt_limit, run_ends, tilt_limit, with_run_ends
from .science.thickness.weighings import (
    mass_balance,
    mass_balance_problems,
    packing_rel_sd,
    thickness_points,
)

# The fitting modules (scipy) are imported by the functions that fit, so that the light
# stages using this module (the forest scenario, the figures) never pay for them.


def fit_options(uncertainty: Mapping) -> dict:
    """The fit keywords of the workflow's ``uncertainty`` config (validated, defaults filled by
    its schema: the defaults live there and nowhere else)."""
    return {
        "method": uncertainty["method"],
        "seed": uncertainty["seed"],
        "n_boot": uncertainty["n_boot"],
        "steps": uncertainty["emcee_steps"],
    }


def _identity(metadata: Mapping[str, dict]) -> dict:
    first = next(iter(metadata.values()))
    return {
        "grain_diameter_mm": float(first["grain_diameter_mm"]),
        "nail_diameter_mm": first.get("nail_diameter_mm"),
        "nail_spacing_mm": first.get("nail_spacing_mm"),
    }


def angle_resolution_deg(metadata: Mapping[str, dict]) -> float:
    """The angle reading's resolution of a fit group: the coarsest of its datasets'."""
    return max(float(m["angle_resolution_deg"]) for m in metadata.values())


def fit_group(
    group: str,
    metadata: Mapping[str, dict],
    points: pd.DataFrame,
    reference: dict | None = None,
    curves=CURVES,
    **kwargs,
) -> dict:
    """The paper's least-squares fit of every curve of one fit group (one dataset, or several
    pooled ones).

    ``reference`` is the bottom group's result (this function's output) for a fakir plane.
    The angle resolution of the datasets' metadata floors the fits' residual sd.  A curve its
    points cannot fit is reported with its reason (``fits.fit_points_or_reason``).
    """
    from .science.curves.fits import fit_points_or_reason

    points = group_points(points, metadata)
    kwargs.setdefault("angle_resolution_deg", angle_resolution_deg(metadata))
    kwargs.setdefault("source", f"dataset {group}")
    result = _group_identity(group, metadata, points, reference)
    for curve in curves:
        ref_curve = None if reference is None else reference["curves"][curve]
        if reference is not None:
            kwargs["reference_source"] = f"dataset {reference['dataset']}"
        result["curves"][curve] = fit_points_or_reason(points, curve, reference=ref_curve, **kwargs)
    return result


def _group_identity(group, metadata, points, reference) -> dict:
    return {
        "dataset": group,
        "datasets": sorted(points["dataset"].astype(str).unique().tolist()),
        **_identity(metadata),
        "metadata": dict(metadata),
        "reference_dataset": None if reference is None else reference["dataset"],
        "curves": {},
    }


def group_packing_rel_sd(metadata: Mapping[str, dict]) -> float | None:
    """The relative packing sd a fit group's logs state: the largest, where every dataset of the
    group states one; None (estimated) where any does not."""
    from .science.thickness.weighings import packing_rel_sd

    values = [packing_rel_sd(m) for m in metadata.values()]
    return max(values) if all(math.isfinite(v) for v in values) else None


def series_planes(
    series_groups: Mapping[str, Mapping],
    metadata: Mapping[str, dict],
    points: pd.DataFrame,
    qc: pd.DataFrame | None,
    packing_sd: str = "stated",
) -> list:
    """The likelihood's planes of one series: one per fit group (pooled datasets as one plane,
    their runs named apart), with its run ends and the packing sd its logs state."""
    from .science.likelihood.series import PlaneData

    planes = []
    for group, members in series_groups.items():
        md = {d: metadata[d] for d in members["datasets"]}
        first = md[members["datasets"][0]]
        ends = None if qc is None else group_run_ends(qc, md)
        stated = group_packing_rel_sd(md)
        planes.append(
            PlaneData(
                plane=group,
                grain_diameter_mm=float(first["grain_diameter_mm"]),
                nail_diameter_mm=first.get("nail_diameter_mm"),
                nail_spacing_mm=first.get("nail_spacing_mm"),
                angle_resolution_deg=angle_resolution_deg(md),
                packing_rel_sd=stated if packing_sd == "stated" else None,
                points=group_points(points, md),
                run_ends=ends,
                source=f"dataset {group}",
            )
        )
    return planes


def likelihood_summary(fit) -> dict:
    """What fits.json keeps of a series' likelihood beside its per-plane results: the noise
    levels, convergence, censored terms, and the collapse's inputs (every fitted fakir curve:
    x, y = Delta tan theta1, cov(y))."""
    keys, x, y, cov = fit.collapse_inputs()
    return {
        "sigma_deg": {c: v for (_, c), (v, _) in sorted(fit.sigma_deg.items())},
        "packing_fraction_rel_sd": dict(fit.packing),
        "success": fit.success,
        "message": fit.message,
        **fit.n_censored,
        "contamination": dict(fit.contamination),
        "run_effects": dict(fit.run_effects),
        "collapse_inputs": {
            "keys": [list(k) for k in keys],
            "x": [float(v) for v in x],
            "y": [float(v) for v in y],
            "cov": [[float(v) for v in row] for row in cov],
        },
    }


def with_diagnostics(per_plane: dict, fit, influence) -> dict:
    """The likelihood's per-plane results with, on every fitted curve, the bounds its values
    touch (``at_bound``, ``bound_reason``: ``science.likelihood.bounds``) and its points'
    influence on its theta1 (``point_influence_max_sd``, ``influential_points``)."""
    from .science.likelihood.bounds import bound_flags
    from .science.likelihood.influence import curve_summary

    flags, summary = bound_flags(fit), curve_summary(fit, influence)
    for plane, curves in per_plane.items():
        for curve, result in curves.items():
            at_bound, reason = flags.get((plane, curve), (False, ""))
            top, names = summary.get((plane, curve), (math.nan, ""))
            result.update(
                at_bound=at_bound,
                bound_reason=reason,
                point_influence_max_sd=top,
                influential_points=names,
            )
    return per_plane


def with_point_influence(points: pd.DataFrame, given: pd.DataFrame, influence) -> pd.DataFrame:
    """The points table with each point's influence on its curve's theta1
    (``contracts.POINT_INFLUENCE``); ``given``: the table the likelihood was given, in the same
    row order (its thickness sds may differ), whose index ``influence`` (by plane) carries."""
    same = ["dataset", "run", "avalanche", "curve"]
    if (
        len(points) != len(given)
        or not all(np.array_equal(points[c].to_numpy(), given[c].to_numpy()) for c in same)
        or not np.array_equal(points["h_mm"], given["h_mm"], equal_nan=True)
    ):
        raise RuntimeError("the points table and the likelihood's points are not the same rows")
    column = pd.concat(list(influence.values())).reindex(given.index).to_numpy(float)
    return points.assign(**{POINT_INFLUENCE: column})


def influential_point_rows(points: pd.DataFrame) -> list[dict]:
    """The points above the threshold of ``science.likelihood.influence``, largest first."""
    from .science.likelihood.influence import influential_points

    keep = ["dataset", "run", "avalanche", "curve", "angle_deg", "h_mm", POINT_INFLUENCE]
    return influential_points(points, POINT_INFLUENCE)[keep].to_dict("records")


def with_detection_qc(result: dict, series_groups: Mapping[str, Mapping], qcs: Mapping) -> dict:
    """The series' results with each fit group's detection QC (``qcs``: the QC of each dataset
    given as traces, by id; ``science.detection.qc.group_detection_qc``), carried into
    fits.json and fits.csv."""
    from .science.detection.qc import group_detection_qc

    groups = {
        group: {
            **entry,
            "detection_qc": group_detection_qc(
                [{"dataset": d, **qcs[d]} for d in series_groups[group]["datasets"] if d in qcs]
            ),
        }
        for group, entry in result["groups"].items()
    }
    return {**result, "groups": groups}


def fits_messages(result: Mapping, run_effects: str | None = None) -> list[str]:
    """The lines the fits job writes for a series (terminal and log): the Laplace approximation
    of the run effects asked for (``run_effects``, the config's) but not taken, each fit group
    whose detection QC failed, each dataset's tilt limit that dataset.yaml does not declare, each
    reported curve left out of the fit with why, every point above the influence threshold and
    every row at a bound."""
    from .science.detection.qc import FAILED
    from .science.likelihood.influence import point_message

    lines = []
    integrated = result["likelihood"].get("run_effects", {}).get("method")
    if run_effects == "laplace" and integrated == "joint_mode":
        # science.likelihood.laplace.apply_run_effects keeps the joint mode where the Newton
        # system has no solution; fits.json says so only by its method, which a reader may miss
        lines.append(
            f"series {result.get('series', '')}: no Newton step to the run effects' Laplace mode "
            "(the system is singular): the fits are the joint mode's "
            "(fits.json: likelihood.run_effects.method joint_mode)"
        )
    lines += [
        f"dataset {group}: its detection QC failed "
        f"({entry['detection_qc']['detection_qc_reasons']}); its fits use these events: look at "
        "its check figure (results/figures/traces/)"
        for group, entry in sorted(result["groups"].items())
        if entry.get("detection_qc", {}).get("detection_qc") == FAILED
    ]
    lines += [t["note"] for t in result["likelihood"].get("tilt_limits", {}).values() if t["note"]]
    for group, entry in sorted(result["groups"].items()):
        for curve, fit in sorted(entry["curves"].items()):
            if not math.isfinite(float(fit["theta1_deg"])):
                why = "; ".join(fit["reasons"]) or "not fitted"
                lines.append(f"dataset {group}, {curve} curve: left out of the fits: {why}")
    lines += [
        "fits: " + point_message(row, POINT_INFLUENCE)
        for row in result["likelihood"].get("influential_points", [])
    ]
    for group, entry in sorted(result["groups"].items()):
        for curve, fit in sorted(entry["curves"].items()):
            if fit.get("at_bound"):
                lines.append(f"fits: {group} {curve} at a bound: {fit['bound_reason']}")
    return lines


def compare_group_laws(
    group: str, points: pd.DataFrame, resolution_deg: float | None = None
) -> list[dict]:
    """Both laws on each curve of one bottom group: the model-comparison rows, with each law's
    fitted values."""
    from .science.curves.model_comparison import compare_laws

    rows = []
    for curve in CURVES:
        pts = points[points["curve"] == curve]
        run = pts["run"].to_numpy()
        table = compare_laws(
            pts["angle_deg"],
            pts["h_mm"],
            run=run,
            curve=curve,
            angle_resolution_deg=resolution_deg,
            source=f"dataset {group}",
        )
        rows += [{"dataset": group, **row} for row in table.to_dict("records")]
    return rows


def fit_series(
    series_groups: Mapping[str, Mapping],
    datasets: Mapping,
    warn_fraction: float,
    error_fraction: float,
    law: str = "hyperbolic",
    packing_sd: str = "stated",
    compare_laws: bool = True,
    influence: bool = True,
    contamination: bool = True,
    run_effects: str = "laplace",
    **kwargs,
) -> tuple[pd.DataFrame, pd.DataFrame, dict]:
    """One series (a grain size): the points and mass-balance tables of its datasets, the
    likelihood of all its planes (the reported fits), and the paper's least-squares fits beside
    it, with the comparison of both laws on the bottom group.

    ``series_groups``: {group: {"datasets": [ids], "reference": bottom group or None}} in the
    catalog's order (the bottom group first); ``datasets``: the loaded datasets by id;
    ``packing_sd``: "stated" or "estimate" (``science.likelihood.series.plane_data``);
    ``kwargs``: the least-squares fits' options; ``compare_laws``: False leaves out the comparison
    of the two laws (the study, which does not score it); ``contamination``: False fits each point
    by its curve's terms alone, without the mixture (``science.likelihood.contamination``);
    ``run_effects``: "laplace" or "joint_mode" (``science.likelihood.laplace``).  Where
    the likelihood estimated the packing sd,
    the points of the datasets that state none carry the estimate (``h_rel_sd_run``), and the
    least-squares fits use it.  ``influence``: False leaves each point's influence on theta1
    unmeasured (NaN; the study, which does not score it).  Returns (points, qc, the series'
    results).
    """
    from .science.likelihood.influence import points_influence
    from .science.likelihood.series import fit_series_ml

    problems, qc_tables, point_tables, limits = [], [], {}, {}
    for members in series_groups.values():
        for dataset_id in members["datasets"]:
            dataset = datasets[dataset_id]
            qc = mass_balance(dataset, warn_fraction=warn_fraction, error_fraction=error_fraction)
            problems += mass_balance_problems(dataset, qc)
            limits[dataset_id] = tilt_limit(dataset)
            qc_tables.append(with_run_ends(qc, run_ends(dataset, limits[dataset_id])))
            point_tables[dataset_id] = thickness_points(dataset)
    if problems:
        raise InputError(problems, title="mass balance does not close")
    metadata = {d: datasets[d].metadata for d in point_tables}
    qc_all = pd.concat(qc_tables, ignore_index=True)
    points_all = pd.concat(list(point_tables.values()), ignore_index=True)
    planes = series_planes(series_groups, metadata, points_all, qc_all, packing_sd)
    fit = fit_series_ml(planes, law=law, contamination=contamination, run_effects=run_effects)
    point_influence = points_influence(fit, measured=influence)
    estimate = fit.packing.get("rel_sd") if fit.packing.get("estimated") else None
    if estimate is not None:
        for dataset_id in point_tables:
            if packing_sd == "estimate" or not math.isfinite(
                packing_rel_sd(datasets[dataset_id].metadata)
            ):
                point_tables[dataset_id] = thickness_points(datasets[dataset_id], estimate)
    _with_outlier_probability(point_tables, planes, fit)
    per_plane = with_diagnostics(fit.plane_results(), fit, point_influence)
    results, two_stage, comparison = {}, {}, {}
    for group, members in series_groups.items():
        md = {d: metadata[d] for d in members["datasets"]}
        points = pd.concat([point_tables[d] for d in members["datasets"]], ignore_index=True)
        reference = results[members["reference"]] if members["reference"] else None
        # The censoring the likelihood used: where each fit group's tilt limit came from.
        limit = group_tilt_limit(group_run_ends(qc_all, md))
        results[group] = {
            **_group_identity(group, md, group_points(points, md), reference),
            "curves": {c: {**r, **limit} for c, r in per_plane[group].items()},
        }
        ref_two_stage = two_stage[members["reference"]] if members["reference"] else None
        two_stage[group] = fit_group(group, md, points, reference=ref_two_stage, law=law, **kwargs)
        if reference is None and compare_laws:
            comparison[group] = compare_group_laws(
                group, group_points(points, md), angle_resolution_deg(md)
            )
    points_out = with_point_influence(
        pd.concat(list(point_tables.values()), ignore_index=True), points_all, point_influence
    )
    return (
        points_out,
        qc_all,
        {
            "groups": results,
            "two_stage": two_stage,
            "likelihood": {
                **likelihood_summary(fit),
                "influential_points": influential_point_rows(points_out),
                "tilt_limits": _tilt_limits(limits),
            },
            "model_comparison": comparison,
        },
    )


def _tilt_limits(limits: Mapping) -> dict:
    """Each dataset's tilt limit and the evidence for it (``censoring.TiltLimit``)."""
    return {
        d: {
            "tilt_limit_source": t.source,
            "tilt_limit_deg": t.tilt_limit_deg,
            "n_runs_held": t.n_runs_held,
            "n_runs_tilted_on": t.n_runs_tilted_on,
            "n_runs_ended": t.n_runs_ended,
            "note": t.note(d),
        }
        for d, t in sorted(limits.items())
    }


def _with_outlier_probability(point_tables: dict, planes: list, fit) -> None:
    """Each dataset's points with the likelihood's outlier probability of each point.  The
    planes' points are rows of the datasets' tables concatenated in their order (``fit_series``),
    so a plane's index locates its rows there."""
    n = sum(len(t) for t in point_tables.values())
    probability = np.full(n, math.nan)
    for plane in planes:
        probability[plane.points.index.to_numpy()] = fit.outlier_probability(plane)
    start = 0
    for table in point_tables.values():
        table["outlier_probability"] = probability[start : start + len(table)]
        start += len(table)


def two_stage_fits(
    catalog: Catalog, points: Mapping[str, pd.DataFrame], **kwargs
) -> dict[str, dict]:
    """Every group's fit result, bottom groups first so that each fakir group gets its reference.

    ``points``: the points table of each dataset; ``kwargs``: the fit options.
    """
    results: dict[str, dict] = {}
    order = catalog.bottom_groups() + catalog.fakir_groups()
    for group in order:
        members = catalog.group_metadata(group)
        table = pd.concat([points[d] for d in members], ignore_index=True)
        reference = results[catalog.reference[group]] if group in catalog.reference else None
        results[group] = fit_group(group, members, table, reference=reference, **kwargs)
    return {g: results[g] for g in sorted(results)}


def collapse(
    fits: pd.DataFrame, alpha: float, alpha_sd: float, inputs=None, **gls
) -> tuple[pd.DataFrame, dict, pd.DataFrame]:
    """The collapse stage: (collapse points, collapse summary, critical height table).

    With ``inputs``, the likelihood's collapse inputs (``collapse_inputs``), the summary is the
    reported GLS with the planes' scatter (``science.collapse.gls``); without, the paper's
    weighted line through the fits' points (``science.collapse.weighted_line``).  ``gls``: its
    structure and interval (``gls.collapse_summary_gls``)."""
    from .science.collapse.critical import critical_height
    from .science.collapse.weighted_line import collapse_points, collapse_summary

    points = collapse_points(fits)
    if inputs is None:
        summary = collapse_summary(points, alpha=alpha, alpha_sd=alpha_sd)
    else:
        from .science.collapse.gls import collapse_summary_gls

        summary = collapse_summary_gls(*inputs, points, alpha=alpha, alpha_sd=alpha_sd, **gls)
        # Each plane's leave-one-out change of the slope, carried onto its rows.
        change = {e["dataset"]: e["slope_change_sd"] for e in summary["leave_one_plane_out"]}
        moved = points["dataset"].astype(str).map(change).astype(float)
        points = points.assign(
            slope_change_sd_left_out=moved.where(points["identified"].astype(bool))
        )
    return points, summary, critical_height(fits, alpha=alpha)


def collapse_messages(summary: Mapping) -> list[str]:
    """The lines the collapse job writes (terminal and log): each point the reported collapse
    left out, with why, then every plane above the influence threshold."""
    from .science.collapse.influence import plane_message

    lines = [
        f"collapse: dataset {e['dataset']}, {e['curve']} curve left out: {e['why']}"
        for e in summary.get("excluded", [])
    ]
    named = set(summary.get("influential_planes", []))
    entries = sorted(
        (e for e in summary.get("leave_one_plane_out", []) if e["dataset"] in named),
        key=lambda e: (-abs(e["slope_change_sd"]), e["dataset"]),
    )
    return lines + ["collapse: " + plane_message(e) for e in entries]


# What the planner takes from the reported collapse, beside every grain size's bottom curves.
PRIOR_KEYS = ("slope", "slope_ci95", "tau", "tau_ci95", "n_planes", "scatter_estimated")


def planner_priors(fits: pd.DataFrame, summary: Mapping) -> dict:
    """The planner's priors (results/priors.json): the bottom curves of every grain size and
    the reported collapse's slope and scatter.  A file of their own, so that a grain size
    without nails, which changes the bottom curves but not the collapse, leaves
    results/collapse.json and the figures drawn from it as they were."""
    return {"groups": bottom_groups(fits), **{k: summary.get(k) for k in PRIOR_KEYS}}


def collapse_inputs(bundles) -> tuple:
    """The likelihood's collapse inputs of every series (their fits.json): keys (fakir group,
    curve), x, y and the block-diagonal cov(y) (the series are independent)."""
    from .science.collapse.gls import stack_inputs

    return stack_inputs(
        tuple(b["likelihood"]["collapse_inputs"][k] for k in ("keys", "x", "y", "cov"))
        for b in bundles
    )


def bottom_groups(fits: pd.DataFrame) -> list[dict]:
    """theta1_inf, theta2 and lambda of every bottom curve, with their sds (the planner's
    priors), from the fits table."""
    rows = []
    for r in fits.to_dict("records"):
        if is_fakir(r):
            continue
        rows.append(
            {
                "grain_diameter_mm": float(r["grain_diameter_mm"]),
                "curve": str(r["curve"]),
                "theta1_inf_deg": float(r["theta1_deg"]),
                "theta1_inf_sd_deg": float(r.get("theta1_sd_deg", math.nan)),
                "theta2_deg": float(r["theta2_deg"]),
                "theta2_sd_deg": float(r.get("theta2_sd_deg", math.nan)),
                "lambda_mm": float(r["lambda_mm"]),
                "log_lambda_sd": float(r.get("log_lambda_sd", math.nan)),
            }
        )
    return sorted(rows, key=lambda g: (g["grain_diameter_mm"], g["curve"]))


def reported(
    catalog: Catalog,
    datasets: Mapping,
    alpha: float = 5.0,
    alpha_sd: float = 1.0,
    warn_fraction: float = 0.01,
    error_fraction: float = 0.05,
    gls: Mapping | None = None,
    influence: bool = True,
    **kwargs,
) -> tuple[pd.DataFrame, dict, list[dict]]:
    """The analysis the workflow reports, in one process: every series' likelihood (and the
    paper's fits beside it), then the collapse GLS: (fits table, collapse summary, the series'
    bundles).  ``gls``: the collapse's structure and interval; ``influence``: False leaves the
    points' and planes' influence unmeasured (the study); ``kwargs``: fit_series' law,
    packing_sd and least-squares options."""
    bundles = []
    for series in catalog.series:
        groups = catalog.series_groups(series)
        ids = [d for g in groups.values() for d in g["datasets"]]
        _, _, result = fit_series(
            groups,
            {d: datasets[d] for d in ids},
            warn_fraction,
            error_fraction,
            influence=influence,
            **kwargs,
        )
        bundles.append({"series": series, **result})
    table = fits_table(result for b in bundles for result in b["groups"].values())
    gls = {**dict(gls or {}), "influence": influence}
    _, summary, _ = collapse(table, alpha, alpha_sd, inputs=collapse_inputs(bundles), **gls)
    return table, summary, bundles


def two_stage(
    catalog: Catalog,
    points: Mapping[str, pd.DataFrame],
    alpha: float = 5.0,
    alpha_sd: float = 1.0,
    **kwargs,
) -> tuple[pd.DataFrame, dict]:
    """The whole two-stage analysis: (fits table, collapse summary), as the workflow makes them."""
    table = fits_table(two_stage_fits(catalog, points, **kwargs).values())
    _, summary, _ = collapse(table, alpha, alpha_sd)
    return table, summary


def forest_scenario(
    scenario: Mapping,
    bundles,
    collapse_summary_: Mapping,
    reference_grain_mm: float,
    alpha: float,
    alpha_sd: float,
    where: str = "scenario",
) -> dict:
    """One forest design scenario from the fitted results: the bottom of the reference grain size
    (its series' fits) and the collapse slope."""
    from .science.forest.calculator import bottom_from_fits, reference_dataset, scenario_result

    fits = fits_table(result for bundle in bundles for result in bundle["groups"].values())
    reference = reference_dataset(fits, reference_grain_mm)
    bottom = bottom_from_fits(fits, reference, where=f"series of {reference_grain_mm:g} mm")
    inputs = {**scenario, "alpha": alpha, "alpha_sd": alpha_sd}
    return scenario_result(inputs, bottom, collapse_summary_, where=where)
