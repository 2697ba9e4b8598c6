"""One replicate of the study: a random truth near the calibration, its simulated logs, the
pipeline's analysis of them and the estimates scored against the truth."""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np
import pandas as pd

from ..bench.params import scatter_offsets
from ..contracts import STUDY_RECORDS
from ..domain import forest_abscissa
from ..errors import InputError
from ..science.law import theta1_on_plane_deg
from .crlb import slope_crlb_sd
from .designs import CALIBRATION, DEFAULT_DESIGN
from .joint_least_squares import joint_fit
from .plan import method_options, setting_label

SCORED_PARAMETERS = ("theta1_deg", "theta2_deg", "lambda_mm", "collapse_slope")
# Extra row: theta1 of the fakir planes, whose interval carries the bottom reference's error.
EXTRA_PARAMETERS = ("theta1_fakir_deg",)

N_GRAINS = 3
GRAIN_RANGE_MM = (0.3, 1.2)
N_RUNS = 16
SLOPE_RANGE = (3.5, 7.5)
THETA1_SHIFT_DEG = 2.0
TAN_THETA2_FACTOR = (0.92, 1.08)
LAMBDA_FACTOR = (0.75, 1.33)
GAP_FACTOR = (0.75, 1.25)
LAMBDA_STOP_FACTOR = (0.9, 1.1)
# A fakir theta1 closer than this to theta2 leaves almost no measurable curve: redraw the grain.
MIN_THETA_GAP_DEG = 4.0
MAX_DRAWS = 1000


def replicate_seed(seed: int, replicate: int) -> int:
    """Seed of one replicate: independent of how replicates are split into chunks."""
    state = np.random.SeedSequence([int(seed), int(replicate)]).generate_state(1)[0]
    return int(state) % 2**31


def _trend(calibration: dict):
    """Interpolators (in log d_g) of the calibration's curves against grain size."""
    grains = sorted(calibration["grains"], key=lambda g: g["grain_diameter_mm"])
    logd = np.log([g["grain_diameter_mm"] for g in grains])

    def col(fn):
        values = np.array([fn(g) for g in grains], dtype=float)
        return lambda d: float(np.interp(math.log(d), logd, values))

    def tan(a):
        return math.tan(math.radians(a))

    return {
        "theta1_start": col(lambda g: g["start"]["theta1_deg"]),
        "theta1_gap": col(lambda g: g["start"]["theta1_deg"] - g["stop"]["theta1_deg"]),
        "tan_theta2_start": col(lambda g: tan(g["start"]["theta2_deg"])),
        "theta2_gap": col(lambda g: g["start"]["theta2_deg"] - g["stop"]["theta2_deg"]),
        "lambda_over_d": col(lambda g: g["start"]["lambda_mm"] / g["grain_diameter_mm"]),
        "lambda_stop_ratio": col(lambda g: g["stop"]["lambda_mm"] / g["start"]["lambda_mm"]),
    }


def _grain_ranges(design: dict, calibration: dict):
    """Per grain of a replicate: (lo, hi) to draw d_g from log-uniformly (lo == hi: fixed)."""
    grains = design["grains"]
    if grains == CALIBRATION:
        fixed = sorted(float(g["grain_diameter_mm"]) for g in calibration["grains"])
        return [(d, d) for d in fixed]
    if isinstance(grains, list):
        return [(float(d), float(d)) for d in sorted(grains)]
    edges = np.geomspace(grains["range_mm"][0], grains["range_mm"][1], grains["n"] + 1)
    return list(zip(edges[:-1], edges[1:], strict=True))


def _design_planes(design: dict, calibration: dict) -> dict:
    if design["planes"] == CALIBRATION:
        return {
            label: dict(geometry or {})
            for label, geometry in calibration["planes"].items()
            if (geometry or {}).get("nail_spacing_mm") is not None
        }
    return {
        f"D{p['nail_diameter_mm']:g}_S{p['nail_spacing_mm']:.2f}": {
            "nail_diameter_mm": float(p["nail_diameter_mm"]),
            "nail_spacing_mm": float(p["nail_spacing_mm"]),
        }
        for p in design["planes"]
    }


def _calibration_runs(calibration: dict, d: float) -> int:
    """The runs the calibration gives the grain size nearest d (its defaults' otherwise)."""
    default = int((calibration.get("defaults") or {}).get("n_runs", N_RUNS))
    grain = min(calibration["grains"], key=lambda g: abs(g["grain_diameter_mm"] - d))
    return int(grain.get("n_runs", default))


def replicate_truth(
    calibration: dict, replicate: int, seed: int, tau: float = 0.0, design: dict | None = None
) -> dict:
    """The true curves of one replicate, drawn around the calibration (see module doc).

    ``calibration`` is a bench parameter file as a dict (config/bench/paper.yaml); ``design`` a
    resolved study design (``designs.resolve_design``; None: the default design with scatter
    ``tau``).  Returns {replicate, seed, collapse_slope, planes, defaults, grains:
    [{grain_diameter_mm, start, stop, n_runs, scatter}]}; ``seed`` is this replicate's own seed
    (simulation and resampling derive from it).
    """
    if design is None:
        design = {**DEFAULT_DESIGN, "tau": float(tau)}
    rseed = replicate_seed(seed, replicate)
    rng = np.random.default_rng(rseed)
    trend = _trend(calibration)
    planes = _design_planes(design, calibration)
    x_max = max(
        p["nail_diameter_mm"] / p["nail_spacing_mm"] ** 2 for p in planes.values()
    )  # per mm of d_g
    slope = float(rng.uniform(*design["slope"]))
    grains = []
    for lo, hi in _grain_ranges(design, calibration):
        for _ in range(MAX_DRAWS):
            d = float(math.exp(rng.uniform(math.log(lo), math.log(hi)))) if lo < hi else lo
            t1s = trend["theta1_start"](d) + rng.uniform(-THETA1_SHIFT_DEG, THETA1_SHIFT_DEG)
            t1p = t1s - trend["theta1_gap"](d) * rng.uniform(*GAP_FACTOR)
            tan2 = trend["tan_theta2_start"](d) * rng.uniform(*TAN_THETA2_FACTOR)
            t2s = math.degrees(math.atan(tan2))
            t2p = t2s - trend["theta2_gap"](d) * rng.uniform(*GAP_FACTOR)
            lam_s = d * trend["lambda_over_d"](d) * rng.uniform(*LAMBDA_FACTOR)
            lam_p = lam_s * trend["lambda_stop_ratio"](d) * rng.uniform(*LAMBDA_STOP_FACTOR)
            ok = all(
                theta1_on_plane_deg(t1, slope * (x_max * d)) < t2 - MIN_THETA_GAP_DEG
                for t1, t2 in ((t1s, t2s), (t1p, t2p))
            )
            if ok:
                break
        else:  # pragma: no cover - the ranges above always leave room
            raise RuntimeError(f"no admissible truth for replicate {replicate} near d_g = {d:g}")
        grain = {
            "grain_diameter_mm": round(d, 4),
            "start": {"theta1_deg": t1s, "theta2_deg": t2s, "lambda_mm": lam_s},
            "stop": {"theta1_deg": t1p, "theta2_deg": t2p, "lambda_mm": lam_p},
        }
        if design["runs"] == CALIBRATION:
            grain["n_runs"] = _calibration_runs(calibration, d)
        grains.append(grain)
    # Scatter of the planes about the collapse line (tan theta1 per fakir plane and curve), from
    # a stream of its own, so that tau = 0 and tau > 0 share every other part of the truth.
    scatter_rng = np.random.default_rng([rseed, 1])
    for grain in grains:
        grain["scatter"] = {
            label: scatter_offsets(
                scatter_rng, design["tau"], design["scatter"], design["scatter_correlation"]
            )
            for label in sorted(planes)
        }
    defaults = {k: v for k, v in (calibration.get("defaults") or {}).items() if k != "description"}
    defaults["n_runs"] = N_RUNS if design["runs"] == CALIBRATION else int(design["runs"])
    defaults.update(design["bench"])
    return {
        "replicate": int(replicate),
        "seed": rseed,
        "tau": float(design["tau"]),
        "design": design.get("name", ""),
        "collapse_slope": slope,
        "planes": planes,
        "defaults": defaults,
        "grains": grains,
    }


def replicate_datasets(truth: dict) -> list[tuple[str, dict, int]]:
    """[(dataset_id, bench params, seed)] of one replicate: every grain on every plane."""
    from .. import bench

    out = []
    for grain in truth["grains"]:
        scatter = grain.get("scatter", {})
        base = {**truth["defaults"], **{k: v for k, v in grain.items() if k != "scatter"}}
        geometries = [("bottom", {})] + sorted(truth["planes"].items())
        for label, geometry in geometries:
            params = {**base, **geometry}
            if geometry and truth.get("tau", 0.0) > 0:
                x = forest_abscissa(
                    geometry["nail_diameter_mm"],
                    geometry["nail_spacing_mm"],
                    grain["grain_diameter_mm"],
                )
                params["delta_tan_theta1"] = {
                    curve: truth["collapse_slope"] * x + scatter[label][curve]
                    for curve in ("start", "stop")
                }
            elif geometry:
                params["collapse_slope"] = truth["collapse_slope"]
            did = bench.dataset_id({**bench.DEFAULTS, **params})
            params["dataset_id"] = did
            out.append((did, params, bench.dataset_seed(truth["seed"], did)))
    return out


def simulate_replicate(truth: dict) -> tuple[dict, dict]:
    """Simulate a replicate: (datasets, bench truths), dicts keyed by dataset id.

    The logs go through the raw-file text format and its parser, so each ``Dataset`` is
    what the loader would make of the same files on disk.
    """
    from .. import bench

    datasets, truths = {}, {}
    for did, params, seed in replicate_datasets(truth):
        meta, events, btruth = bench.simulate_dataset(params, seed)
        datasets[did] = dataset_from_texts(did, meta, bench.format_events(events, meta))
        truths[did] = btruth
    return datasets, truths


def dataset_from_texts(did: str, metadata: dict, events_text: str):
    """A ``Dataset`` of simulated metadata and an event table's text, through the raw-file
    formats and their parsers: what the loader would make of the same files on disk."""
    from .. import bench
    from ..io.events import parse_avalanches
    from ..io.logs import Dataset
    from ..io.metadata import parse_metadata

    md = parse_metadata(bench.format_metadata(metadata), f"{did}/dataset.yaml")
    events = parse_avalanches(events_text, f"{did}/avalanches.csv", md)
    return Dataset(id=did, folder=Path(did), metadata=md, events=events)


def _record(**values) -> dict:
    row = dict.fromkeys(list(STUDY_RECORDS.columns), math.nan)
    row.update(values)
    return row


def _bounds(lo, hi):
    lo = math.nan if lo is None else float(lo)
    hi = math.nan if hi is None else float(hi)
    return lo, hi


def _score_row(
    parameter, truth, estimate, bounds, identified, dataset="", curve="", grain=math.nan
):
    """One estimate against its truth, with its 95% interval (None bounds: unknown)."""
    lo, hi = _bounds(*bounds)
    return dict(
        parameter=parameter,
        dataset=dataset,
        curve=curve,
        grain_diameter_mm=float(grain),
        truth=float(truth),
        estimate=float(estimate),
        lo=lo,
        hi=hi,
        identified=bool(identified),
    )


def two_stage_records(table: pd.DataFrame, summary: dict, truths: dict) -> list[dict]:
    """Score rows (parameter, truth, estimate, lo, hi) of one two-stage analysis."""
    rows = []
    for r in table.to_dict("records"):
        tc = truths[r["dataset"]]["curves"][r["curve"]]
        fakir = np.isfinite(float(r["nail_spacing_mm"]))
        keys = (
            [("theta1_fakir_deg", "theta1_deg", "theta1_deg")]
            if fakir
            else [
                ("theta1_deg", "theta1_deg", "theta1_deg"),
                ("theta2_deg", "theta2_deg", "theta2_deg"),
                ("lambda_mm", "lambda_mm", "lambda_mm"),
            ]
        )
        for parameter, column, truth_key in keys:
            unit = column.rsplit("_", 1)[1]
            stem = column.rsplit("_", 1)[0]
            rows.append(
                _score_row(
                    parameter,
                    tc[truth_key],
                    r[column],
                    (r[f"{stem}_lo_{unit}"], r[f"{stem}_hi_{unit}"]),
                    r["identified"],
                    dataset=r["dataset"],
                    curve=r["curve"],
                    grain=r["grain_diameter_mm"],
                )
            )
    # The truth is filled by the caller, which knows the replicate's slope.
    slope = float(summary["slope"])
    rows.append(
        _score_row("collapse_slope", math.nan, slope, summary["slope_ci95"], np.isfinite(slope))
    )
    return rows


def joint_records(joint: dict, truth: dict) -> list[dict]:
    """Score rows of one joint fit: the slope and theta1_inf, theta2, lambda per group."""
    rows = []
    by_grain = {g["grain_diameter_mm"]: g for g in truth["grains"]}
    for g in joint["groups"]:
        d = min(by_grain, key=lambda k: abs(k - g["grain_diameter_mm"]))
        tc = by_grain[d][g["curve"]]
        for parameter, key, truth_key in (
            ("theta1_deg", "theta1_inf_deg", "theta1_deg"),
            ("theta2_deg", "theta2_deg", "theta2_deg"),
            ("lambda_mm", "lambda_mm", "lambda_mm"),
        ):
            lo_key = key.replace("_deg", "_lo_deg").replace("_mm", "_lo_mm")
            hi_key = key.replace("_deg", "_hi_deg").replace("_mm", "_hi_mm")
            rows.append(
                _score_row(
                    parameter,
                    tc[truth_key],
                    g[key],
                    (g[lo_key], g[hi_key]),
                    joint["identified"],
                    curve=g["curve"],
                    grain=g["grain_diameter_mm"],
                )
            )
    rows.append(
        _score_row(
            "collapse_slope",
            truth["collapse_slope"],
            joint["slope"],
            joint["slope_ci95"],
            joint["identified"],
        )
    )
    return rows


def run_replicate(
    calibration: dict,
    replicate: int,
    seed: int,
    method: str = "covariance",
    setting=None,
    joint: bool = False,
) -> pd.DataFrame:
    """Simulate, analyse and score one replicate: its records (``contracts.STUDY_RECORDS``).

    ``joint``: also run the joint fit (estimator "joint"); the two-stage rows are estimator
    "two_stage".  ``seconds`` is the wall time of the analysis (thickness inference, fits and
    collapse; or the joint fit), without the simulation.  A replicate the analysis cannot
    handle is one record with the error message, counted as failed by ``score``.
    """
    from .. import analysis
    from ..domain import catalog_of
    from ..science.thickness.weighings import thickness_points

    truth = replicate_truth(calibration, replicate, seed)
    opts = method_options(method, setting)
    label = setting_label(method, setting)
    datasets, truths = simulate_replicate(truth)
    metas = {did: ds.metadata for did, ds in datasets.items()}
    crlb = slope_crlb_sd(truth, truths)
    base = dict(replicate=int(replicate), method=method, setting=label, slope_crlb_sd=crlb)
    n = len(metas)
    out = []
    started = time.perf_counter()
    try:
        # The thickness inference is part of the analysis' cost, so it is inside the timing.
        points = {did: thickness_points(ds) for did, ds in datasets.items()}
        catalog = catalog_of(datasets.values())
        table, summary = analysis.two_stage(
            catalog, points, method=method, seed=truth["seed"], **opts
        )
        seconds = time.perf_counter() - started
        for row in two_stage_records(table, summary, truths):
            if row["parameter"] == "collapse_slope":
                row["truth"] = truth["collapse_slope"]
            out.append(_record(**base, estimator="two_stage", seconds=seconds, n_datasets=n, **row))
    except (InputError, ValueError, RuntimeError, np.linalg.LinAlgError) as exc:
        out.append(_record(**base, estimator="two_stage", n_datasets=n, error=_message(exc)))
    if joint:
        started = time.perf_counter()
        try:
            points = {did: thickness_points(ds) for did, ds in datasets.items()}
            result = joint_fit(catalog_of(datasets.values()), points)
            seconds = time.perf_counter() - started
            for row in joint_records(result, truth):
                out.append(_record(**base, estimator="joint", seconds=seconds, n_datasets=n, **row))
        except (InputError, ValueError, RuntimeError, np.linalg.LinAlgError) as exc:
            out.append(_record(**base, estimator="joint", n_datasets=n, error=_message(exc)))
    frame = pd.DataFrame(out, columns=list(STUDY_RECORDS.columns))
    frame["error"] = frame["error"].fillna("").astype(str)
    return frame


def _message(exc: Exception) -> str:
    text = exc.render() if isinstance(exc, InputError) else f"{type(exc).__name__}: {exc}"
    return " ".join(text.split())[:500]


def run_chunk(
    calibration: dict, replicates, seed: int, method: str, setting=None, joint: bool = False
) -> pd.DataFrame:
    """The estimate records of several replicates (one workflow job)."""
    frames = [
        run_replicate(calibration, r, seed, method=method, setting=setting, joint=joint)
        for r in replicates
    ]
    if not frames:
        return pd.DataFrame(columns=list(STUDY_RECORDS.columns))
    return pd.concat(frames, ignore_index=True)
