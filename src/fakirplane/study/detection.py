"""Detected avalanches against the bench's truth: matching, missed and false events, onset-angle
and mass errors."""

from __future__ import annotations

import numpy as np
import pandas as pd

from ..science.stats import Z95

# A detected onset within this time of a true onset is that avalanche (1.5 samples at 1 Hz; the
# onsets of two distinct avalanches are at least a flow time apart).
MATCH_TOLERANCE_S = 1.5


def match_events(
    detected: pd.DataFrame, truth: pd.DataFrame, tolerance_s: float = MATCH_TOLERANCE_S
):
    """Pairs of (detected row, true row) of one run, nearest onsets first, each used once.

    ``detected``: ``onset_time_s``; ``truth``: ``onset_time_s`` (the bench's trace truth).
    Returns (pairs as a list of (i, j) positions, unmatched detected, unmatched true)."""
    d = detected["onset_time_s"].to_numpy(float)
    u = truth["onset_time_s"].to_numpy(float)
    if len(d) == 0 or len(u) == 0:
        return [], list(range(len(d))), list(range(len(u)))
    gap = np.abs(d[:, None] - u[None, :])
    order = np.argsort(gap, axis=None, kind="stable")
    used_d, used_u, pairs = set(), set(), []
    for flat in order:
        i, j = divmod(int(flat), len(u))
        if gap[i, j] > tolerance_s:
            break
        if i in used_d or j in used_u:
            continue
        used_d.add(i)
        used_u.add(j)
        pairs.append((i, j))
    pairs.sort()
    return (
        pairs,
        [i for i in range(len(d)) if i not in used_d],
        [j for j in range(len(u)) if j not in used_u],
    )


def _true(truth: pd.DataFrame, k: int) -> dict:
    return {
        "true_angle_deg": truth["onset_angle_deg"][k],
        "true_mass_g": truth["mass_g"][k],
        "true_time_s": truth["onset_time_s"][k],
    }


def _found(detected: pd.DataFrame, k: int) -> dict:
    return {c: detected[c][k] for c in ("mass_g", "mass_sd_g", "flags")} | {
        "angle_deg": detected["onset_angle_deg"][k],
        "time_s": detected["onset_time_s"][k],
    }


def matched_table(detected: pd.DataFrame, truth: pd.DataFrame) -> pd.DataFrame:
    """Every true and detected avalanche of a set of runs, side by side (``run`` in both):
    columns run, matched, missed, false, the true and detected onset angle and mass, the mass
    sd and the flags."""
    rows = []
    for run in sorted(set(truth["run"]) | set(detected["run"])):
        det = detected[detected["run"] == run].reset_index(drop=True)
        tru = truth[truth["run"] == run].reset_index(drop=True)
        pairs, extra, missed = match_events(det, tru)

        rows += [
            {"run": run, "status": "matched", **_true(tru, j), **_found(det, i)} for i, j in pairs
        ]
        rows += [{"run": run, "status": "false", **_found(det, i)} for i in extra]
        rows += [{"run": run, "status": "missed", **_true(tru, j)} for j in missed]
    return pd.DataFrame(rows)


def detection_scores(table: pd.DataFrame) -> dict:
    """Missed and false events (fractions of the true ones), the onset-angle error's bias and
    sd, and the fraction of matched masses whose 95 % interval (detected mass +- 1.96 sd) holds
    the true mass."""
    n_true = int((table["status"] != "false").sum())
    matched = table[table["status"] == "matched"]
    angle_error = (matched["angle_deg"] - matched["true_angle_deg"]).to_numpy(float)
    mass_error = (matched["mass_g"] - matched["true_mass_g"]).to_numpy(float)
    sd = matched["mass_sd_g"].to_numpy(float)
    return {
        "true_events": n_true,
        "missed": int((table["status"] == "missed").sum()),
        "false": int((table["status"] == "false").sum()),
        "missed_false_fraction": float(
            ((table["status"] == "missed").sum() + (table["status"] == "false").sum())
            / max(n_true, 1)
        ),
        "angle_bias_deg": float(np.mean(angle_error)) if len(angle_error) else np.nan,
        "angle_sd_deg": float(np.std(angle_error, ddof=1)) if len(angle_error) > 1 else np.nan,
        "mass_bias_g": float(np.mean(mass_error)) if len(mass_error) else np.nan,
        "mass_rmse_g": float(np.sqrt(np.mean(mass_error**2))) if len(mass_error) else np.nan,
        "mass_coverage95": float(np.mean(np.abs(mass_error) <= Z95 * sd)) if len(sd) else np.nan,
    }


# ----------------------------------------------------------------------------- the trade

# The fitted parameters compared between a build from traces and one from the same runs'
# event tables: (column stem, unit) of the fits table.
COMPARED = (("theta1", "deg"), ("theta2", "deg"), ("lambda", "mm"))


def bench_runs(calibration_path, only=None) -> list[tuple]:
    """The calibration's datasets simulated once: [(dataset id, metadata, events, truth, seed)]
    (the same runs serve the event tables and every traces condition)."""
    from .. import bench

    out = []
    for did, params, seed in bench.load_config(calibration_path):
        if only and did not in only:
            continue
        metadata, events, truth = bench.simulate_dataset(params, seed)
        out.append((did, metadata, events, truth, seed))
    return out


def reported_fits(
    datasets: dict, seed: int = 2012, fit: dict | None = None
) -> tuple[pd.DataFrame, dict]:
    """The reported analysis (the likelihood's fits and the collapse) of in-memory datasets:
    (fits table, collapse summary); ``fit``: the workflow config's options of the reported fits
    (``plan.reported_fit_options``), ``analysis.reported``'s defaults where absent."""
    from .. import analysis
    from ..domain import catalog_of

    catalog = catalog_of(datasets.values())
    table, summary, _ = analysis.reported(
        catalog,
        datasets,
        method="covariance",
        seed=seed,
        compare_laws=False,
        influence=False,
        **dict(fit or {}),
    )
    return table, summary


def event_table_datasets(runs: list[tuple]) -> dict:
    """The simulated runs as their event tables (the bench's own avalanches.csv)."""
    from .. import bench
    from .replicates import dataset_from_texts

    return {
        did: dataset_from_texts(did, metadata, bench.format_events(events, metadata))
        for did, metadata, events, _, _ in runs
    }


def truth_events(runs: pd.DataFrame, trace_truth: pd.DataFrame, meta: dict) -> pd.DataFrame:
    """The event table a perfect detector would write: the traces' true onset angles and masses,
    to the traces' resolutions (the perfect-detection control, and the reference of the
    detector's own effect)."""
    from ..science.detection.detector import event_table

    avalanches = {
        int(run): (own["onset_angle_deg"], own["mass_g"]) for run, own in trace_truth.groupby("run")
    }
    for run in runs["run"]:
        avalanches.setdefault(int(run), ((), ()))
    return event_table(runs, avalanches, meta["angle_resolution_deg"], meta["balance_resolution_g"])


def _member_options(trace_options: dict | None, family: dict | None, seed: int) -> dict:
    """The trace options of one dataset: ``trace_options``, and with ``family`` ({"features":
    [names], "seed": n}) those features drawn at random for this dataset (seeded by the
    condition's seed and the dataset's)."""
    from ..bench.trace_features import feature_options

    options = dict(trace_options or {})
    if family:
        rng = np.random.default_rng([int(family.get("seed", 0)), int(seed)])
        wanted = {name: True for name in family.get("features", [])}
        options.update(feature_options(wanted, rng))
    return options


def traces_condition(
    runs: list[tuple],
    trace_options: dict | None,
    detection: dict | None,
    perfect: bool = False,
    family: dict | None = None,
    lag: str = "declared",
) -> tuple[dict, pd.DataFrame, float, dict]:
    """The same runs recorded as traces under ``trace_options`` and detected with the
    ``detection`` settings: (datasets from the detected event tables, the detections matched
    to the traces' truth, the detector's median seconds per run, datasets of the traces' true
    events with the same metadata: what a detector without error would give, the reference of
    the detector's own effect).  ``perfect``: the datasets hold the traces' true events instead
    (the detector still runs, for its scores).  ``lag``: the balance lag the episode detector
    takes off, ``declared`` (the bench's dataset.yaml, else as the workflow does: estimated when
    the detection's ``estimate_lag`` says so), ``estimated`` from the traces, or ``none``; the
    matched table carries it (lag_s, lag_sd_s) and each dataset's QC measures (qc_flagged_share,
    qc_worst_closure)."""
    import time

    from ..bench.files import trace_metadata
    from ..bench.traces import resolve_trace_options, simulate_traces
    from ..io.events import format_avalanches
    from ..science.detection.choice import detection_of
    from ..science.detection.lag import detect_with_lag
    from ..science.detection.qc import detection_qc
    from .replicates import dataset_from_texts

    datasets, matched, seconds, own = {}, [], [], {}
    for did, metadata, events, truth, seed in runs:
        options = resolve_trace_options(_member_options(trace_options, family, seed))
        table, traces, trace_truth = simulate_traces(truth, events, options, seed)
        meta = trace_metadata(metadata, options)
        declared = meta.get("balance_lag_s") if lag == "declared" else None
        chosen = detection_of(detection, lag_s=declared)
        started = time.perf_counter()
        detected, detections, summary, record = detect_with_lag(
            table,
            traces,
            chosen,
            declared,
            lag == "estimated" or (lag == "declared" and chosen.estimate_lag),
            angle_resolution_deg=meta["angle_resolution_deg"],
            balance_resolution_g=meta["balance_resolution_g"],
        )
        seconds.append((time.perf_counter() - started) / max(1, len(traces)))
        true_events = truth_events(table, trace_truth, meta)
        own[did] = dataset_from_texts(did, meta, format_avalanches(true_events, meta))
        datasets[did] = (
            own[did]
            if perfect
            else dataset_from_texts(did, meta, format_avalanches(detected, meta))
        )
        qc = detection_qc(detections, summary, record, chosen.flagged, dict(chosen.qc))
        matched.append(
            matched_table(detections, trace_truth).assign(
                dataset=did,
                lag_s=record["lag_s"],
                lag_sd_s=record["lag_sd_s"],
                qc_flagged_share=qc["doubtful_share"],
                qc_worst_closure=qc["worst_closure_fraction"],
            )
        )
    return datasets, pd.concat(matched, ignore_index=True), float(np.median(seconds)), own


def downstream_effect(reference: tuple, traces: tuple) -> dict:
    """How far the fits from traces fall from the reference's fits (the same runs' event tables,
    or the traces' true events), in units of the reference's 95 % interval width: the median and
    largest |shift| / width over the fit groups and curves of theta1, theta2 and lambda, and the
    collapse slope's."""
    ref_fits, ref_summary = reference
    fits, summary = traces
    keys = ["dataset", "curve"]
    a = ref_fits.set_index(keys)
    b = fits.set_index(keys).reindex(a.index)
    out = {}
    for stem, unit in COMPARED:
        width = (a[f"{stem}_hi_{unit}"] - a[f"{stem}_lo_{unit}"]).to_numpy(float)
        shift = np.abs(b[f"{stem}_{unit}"] - a[f"{stem}_{unit}"]).to_numpy(float) / width
        shift = shift[np.isfinite(shift)]
        out[f"{stem}_shift_median"] = float(np.median(shift)) if len(shift) else np.nan
        out[f"{stem}_shift_max"] = float(np.max(shift)) if len(shift) else np.nan
    lo, hi = ref_summary["slope_ci95"]
    out["slope_shift"] = abs(summary["slope"] - ref_summary["slope"]) / (hi - lo)
    out["slope_events"] = float(ref_summary["slope"])
    out["slope_traces"] = float(summary["slope"])
    return out


def condition_row(
    name: str, condition: dict, runs: list[tuple], reference: tuple, fit: dict | None = None
) -> dict:
    """One condition of the trade: its detection scores, cost and downstream effect (its fits
    with the reported fits' options ``fit``, as ``reported_fits``)."""
    datasets, matched, seconds, own = traces_condition(
        runs,
        condition.get("traces"),
        condition.get("detection"),
        condition.get("perfect", False),
        condition.get("family"),
    )
    scores = detection_scores(matched)
    fits = reported_fits(datasets, fit=fit)
    effect = downstream_effect(reference, fits)
    # The perfect-detection control's datasets are its own reference: fitted once.
    against_own = downstream_effect(
        fits if condition.get("perfect") else reported_fits(own, fit=fit), fits
    )
    own_columns = {
        "theta1_shift_own_max": against_own["theta1_shift_max"],
        "theta2_shift_own_max": against_own["theta2_shift_max"],
        "lambda_shift_own_max": against_own["lambda_shift_max"],
        "slope_shift_own": against_own["slope_shift"],
    }
    options = {**(condition.get("traces") or {}), **(condition.get("detection") or {})}
    family = condition.get("family") or {}
    return {
        "condition": name,
        "changed": "; ".join(
            [
                f"{k}={v:g}" if isinstance(v, (int, float)) else f"{k}={v}"
                for k, v in sorted(options.items())
            ]
            + (
                [f"family {'+'.join(family['features'])} (seed {family.get('seed', 0)})"]
                if family
                else []
            )
            + (["fits of the traces' true events"] if condition.get("perfect") else [])
        )
        or "defaults",
        **scores,
        "detect_seconds_per_run": seconds,
        **effect,
        **own_columns,
    }


def trace_conditions(conditions, source: str = "config.yaml (study.traces)") -> dict:
    """The trade's conditions checked: {name: {"traces": options, "detection": settings}};
    every problem at once."""
    from ..bench.trace_features import FAMILY_FEATURES
    from ..bench.traces import resolve_trace_options
    from ..errors import InputError, Problem
    from ..science.detection.choice import detection_problems

    problems, out = [], {}
    if not isinstance(conditions, dict) or not conditions:
        raise InputError(
            [Problem(source, "must map condition names to conditions", "e.g. default: {}")]
        )
    for name, condition in conditions.items():
        where = f"{source}.{name}"
        condition = condition or {}
        allowed = {"traces", "detection", "perfect", "family"}
        if not isinstance(condition, dict) or set(condition) - allowed:
            problems.append(
                Problem(
                    where,
                    "a condition holds 'traces' and 'detection' mappings and 'perfect' (true: "
                    "fit the traces' true events) only",
                    "e.g. {traces: {sampling_hz: 5}, detection: {rate_threshold_sd: 4}}",
                )
            )
            continue
        try:
            resolve_trace_options(condition.get("traces"), where)
        except InputError as error:
            problems += error.problems
        problems += detection_problems(condition.get("detection"), where)
        family = condition.get("family") or {}
        unknown = (
            set(family.get("features", [])) - set(FAMILY_FEATURES)
            if isinstance(family, dict)
            else {"?"}
        )
        if unknown:
            problems.append(
                Problem(
                    where,
                    f"'family' holds features (of {', '.join(FAMILY_FEATURES)}) and a seed",
                    "e.g. {features: [front, tail], seed: 1}",
                )
            )
        out[str(name)] = {
            "traces": dict(condition.get("traces") or {}),
            "detection": dict(condition.get("detection") or {}),
            "perfect": bool(condition.get("perfect", False)),
            **({"family": dict(family)} if family else {}),
        }
    if problems:
        raise InputError(problems, title="invalid trace-study conditions")
    return out


def trade_table(rows: list[dict]) -> pd.DataFrame:
    """The trade's table (``contracts.DETECTION_TRADE``), in the conditions' order."""
    from ..contracts import DETECTION_TRADE

    return pd.DataFrame(rows)[list(DETECTION_TRADE.columns)]
