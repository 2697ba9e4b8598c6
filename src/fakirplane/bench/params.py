"""Virtual-bench parameters: one dataset's settings with their defaults and checks, and the
parameter files that expand into many datasets (config/bench/paper.yaml)."""

from __future__ import annotations

import copy
import difflib
import math
import zlib
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from ..contracts import RAW_EVENTS
from ..domain import CURVES
from ..errors import InputError, Problem
from ..io.yamlsafe import yaml_syntax_problem
from ..resources import safe_load
from ..science.law import LAWS, theta1_on_plane_deg

GENERATOR = "fakirplane.bench"
CURVE_KEYS = ("theta1_deg", "theta2_deg", "lambda_mm")
EVENT_COLUMNS = list(RAW_EVENTS.columns)  # the raw log's own columns, in its order
# truth.json "avalanches" table: true angle, recorded angle, true thickness before and after,
# mass that flowed off, that was spilled, that reached the balance (before its rounding).
TRUTH_AVALANCHE_COLUMNS = (
    "run",
    "avalanche",
    "angle_deg",
    "angle_recorded_deg",
    "h_before_mm",
    "h_after_mm",
    "flowed_g",
    "spilled_g",
    "collected_g",
)

# truth.json "contamination" table (contaminated logs only): each contaminated avalanche and its
# kind, "early_trigger" or "outlier".
CONTAMINATION_COLUMNS = ("run", "avalanche", "kind")

# Parameters of one simulated dataset, with their defaults (None: required).  The defaults are
# the paper's set-up (glass beads on a 300 x 180 mm plane, tilt up to 45 degrees).
DEFAULTS: dict[str, Any] = {
    "dataset_id": None,  # folder name; only used in texts and truth.json
    "description": None,  # str.format template; fields: the keys below and {plane}
    "material": "glass beads",
    "grain_diameter_mm": None,
    "grain_diameter_sd_mm": None,  # default: grain_diameter_rel_sd * grain_diameter_mm
    "grain_diameter_rel_sd": 0.1,  # sieved beads, relative dispersion ~0.1 (paper)
    "grain_density_kg_m3": 2500.0,
    "packing_fraction": 0.6,  # nominal value written to dataset.yaml and used by the analysis
    "packing_fraction_sd": 0.01,  # true run-to-run scatter, also written as the stated sd
    "plane_length_mm": 300.0,
    "plane_width_mm": 180.0,
    "nail_diameter_mm": None,  # None: plane without nails
    "nail_spacing_mm": None,
    "law": "hyperbolic",
    "start": None,  # {theta1_deg, theta2_deg, lambda_mm} on the plane without nails
    "stop": None,
    "delta_tan_theta1": None,  # fakir only: number (both curves) or {start: x, stop: y}
    "collapse_slope": None,  # fakir only, if delta_tan_theta1 is absent: slope of eq. (3)
    "n_runs": 8,
    "h0_over_d_min": 4.0,  # initial thickness h0/d_g, stratified over [min, max]
    "h0_over_d_max": 20.0,
    "min_h_over_d": 0.5,
    "max_angle_deg": 45.0,
    "trigger_sd_deg": 0.4,
    # The trigger scatter's distribution: "normal", or "student_t" (heavy tails) with
    # trigger_dof degrees of freedom, scaled to the same sd.
    "trigger_noise": "normal",
    "trigger_dof": 3.0,
    "stop_sd_deg": 0.3,
    # A perturbation that would leave the layer as thick as before: "tilt_on" (it did not
    # release the layer: the tilt goes on by one reading and the stop is drawn again), or
    # "conditioned" (the stop is drawn given the release, at the avalanche's angle).
    "release": "tilt_on",
    "spill_fraction_min": 0.003,
    "spill_fraction_max": 0.008,
    "angle_resolution_deg": 0.1,
    "balance_resolution_g": 0.1,
    "weigh_residual": True,
    # What dataset.yaml says of the procedure: the packing-fraction sd and the tilt limit can be
    # left out, as logs that do not record them leave them out.
    "state_packing_fraction_sd": True,
    "declare_max_tilt": True,
    # Contamination of the log (off by default). Early triggers: a share of the avalanches is
    # set off early by a motor jolt or a vibration, by an exponential amount of the given mean
    # below the layer's own trigger angle (one-sided). Outlying points: a share of the layers is
    # let out early the same way and then either drains completely ("drained") or loses only its
    # top ("cap": the outlier_cap_fraction of the layer flows), off the stop curve.
    "early_trigger_share": 0.0,
    "early_trigger_mean_deg": 1.5,
    "outlier_share": 0.0,
    "outlier_kind": "drained",
    "outlier_cap_fraction": 0.2,
}

# Options added after the bundled logs were written: truth.json records them only where they
# differ from their default, so that the bundled logs' files stay as they were.
LATER_OPTIONS = (
    "trigger_noise",
    "trigger_dof",
    "release",
    "state_packing_fraction_sd",
    "declare_max_tilt",
    "early_trigger_share",
    "early_trigger_mean_deg",
    "outlier_share",
    "outlier_kind",
    "outlier_cap_fraction",
)

# The planes' scatter about the collapse line (eq. 3), in tan theta1: independent between the
# start and the stop curve of a plane, one offset shared by both, or correlated.
SCATTER_STRUCTURES = ("independent", "shared", "correlated")
TRIGGER_NOISES = ("normal", "student_t")
RELEASES = ("tilt_on", "conditioned")
OUTLIER_KINDS = ("drained", "cap")

DEFAULT_DESCRIPTION = (
    "Synthetic avalanche log from the fakirplane virtual bench (not laboratory data): "
    "{material}, d_g = {grain_diameter_mm:g} mm, {plane}."
)

_NUMERIC_RANGES: dict[str, tuple[float, float]] = {
    "grain_diameter_mm": (0.01, 20.0),
    "grain_diameter_rel_sd": (0.0, 1.0),
    "grain_density_kg_m3": (100.0, 25000.0),
    "packing_fraction": (0.4, 0.74),
    "packing_fraction_sd": (0.0, 0.1),
    "plane_length_mm": (1.0, 1e5),
    "plane_width_mm": (1.0, 1e5),
    "h0_over_d_min": (0.0, 1e4),
    "h0_over_d_max": (0.0, 1e4),
    "min_h_over_d": (0.0, 1e4),
    "max_angle_deg": (1.0, 89.0),
    "trigger_sd_deg": (0.0, 10.0),
    "stop_sd_deg": (0.0, 10.0),
    "spill_fraction_min": (0.0, 0.5),
    "spill_fraction_max": (0.0, 0.5),
    "angle_resolution_deg": (1e-6, 5.0),
    "balance_resolution_g": (1e-6, 100.0),
    "early_trigger_share": (0.0, 0.5),
    "early_trigger_mean_deg": (0.01, 20.0),
    "outlier_share": (0.0, 0.5),
    "outlier_cap_fraction": (0.01, 0.99),
}


# ----------------------------------------------------------------------------------------------
# Parameters


def _did_you_mean(key: str, known) -> str:
    close = difflib.get_close_matches(key, list(known), n=1)
    return f"did you mean '{close[0]}'?" if close else f"known keys: {', '.join(sorted(known))}"


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def _value_problems(p: dict, bad) -> None:
    """Each scalar parameter's type and range, and the ranges' order."""
    for key, (lo, hi) in _NUMERIC_RANGES.items():
        value = p[key]
        if value is None and key != "grain_diameter_mm":
            continue
        if not _is_number(value):
            bad(
                key,
                f"'{key}' must be a finite number, got {value!r}",
                f"give a number in [{lo}, {hi}]",
            )
        elif not lo <= value <= hi:
            bad(key, f"'{key}' = {value} is outside [{lo}, {hi}]", "give a physical value")
    if p["grain_diameter_sd_mm"] is not None and not (
        _is_number(p["grain_diameter_sd_mm"]) and p["grain_diameter_sd_mm"] >= 0
    ):
        bad("grain_diameter_sd_mm", "'grain_diameter_sd_mm' must be a number >= 0", "e.g. 0.075")
    if not (
        isinstance(p["n_runs"], int) and not isinstance(p["n_runs"], bool) and p["n_runs"] >= 1
    ):
        bad("n_runs", f"'n_runs' must be an integer >= 1, got {p['n_runs']!r}", "e.g. 8")
    if p["law"] not in LAWS:
        bad("law", f"unknown law {p['law']!r}", f"use one of {', '.join(LAWS)}")
    for key in ("material",):
        if not isinstance(p[key], str) or not p[key].strip():
            bad(key, f"'{key}' must be a non-empty text", "e.g. glass beads")
    if p["description"] is not None and not isinstance(p["description"], str):
        bad("description", "'description' must be a text", "quote it")
    if p["dataset_id"] is not None and not isinstance(p["dataset_id"], str):
        bad("dataset_id", "'dataset_id' must be a text", "e.g. dg0.75_bottom")
    for key in ("weigh_residual", "state_packing_fraction_sd", "declare_max_tilt"):
        if not isinstance(p[key], bool):
            bad(key, f"'{key}' must be true or false", "")
    if p["trigger_noise"] not in TRIGGER_NOISES:
        bad(
            "trigger_noise",
            f"unknown trigger_noise {p['trigger_noise']!r}",
            f"use one of {', '.join(TRIGGER_NOISES)}",
        )
    if p["outlier_kind"] not in OUTLIER_KINDS:
        bad(
            "outlier_kind",
            f"unknown outlier_kind {p['outlier_kind']!r}",
            f"use one of {', '.join(OUTLIER_KINDS)}",
        )
    if p["release"] not in RELEASES:
        bad("release", f"unknown release {p['release']!r}", f"use one of {', '.join(RELEASES)}")
    if not (_is_number(p["trigger_dof"]) and p["trigger_dof"] > 2):
        bad(
            "trigger_dof",
            f"'trigger_dof' must be a number > 2 (a finite sd), got {p['trigger_dof']!r}",
            "e.g. 3",
        )
    if (
        _all_numbers(p, "h0_over_d_min", "h0_over_d_max")
        and p["h0_over_d_min"] > p["h0_over_d_max"]
    ):
        bad("h0_over_d_min", "h0_over_d_min is larger than h0_over_d_max", "swap them")
    if (
        _all_numbers(p, "spill_fraction_min", "spill_fraction_max")
        and p["spill_fraction_min"] > p["spill_fraction_max"]
    ):
        bad(
            "spill_fraction_min",
            "spill_fraction_min is larger than spill_fraction_max",
            "swap them",
        )


def _curve_problems(p: dict, bad) -> None:
    """The true bottom curves: their keys, numbers and 0 < theta1 < theta2 < 90."""
    for curve in CURVES:
        c = p[curve]
        if not isinstance(c, dict):
            bad(curve, f"'{curve}' curve missing", f"give {curve}: {{{', '.join(CURVE_KEYS)}}}")
            continue
        for key in c:
            if key not in CURVE_KEYS:
                bad(curve, f"unknown key '{key}' in '{curve}'", _did_you_mean(str(key), CURVE_KEYS))
        for key in CURVE_KEYS:
            if not _is_number(c.get(key)):
                bad(curve, f"'{curve}.{key}' must be a finite number, got {c.get(key)!r}", "")
        if all(_is_number(c.get(k)) for k in CURVE_KEYS):
            if not 0 < c["theta1_deg"] < c["theta2_deg"] < 90:
                bad(curve, f"'{curve}' needs 0 < theta1_deg < theta2_deg < 90", "")
            if c["lambda_mm"] <= 0:
                bad(curve, f"'{curve}.lambda_mm' must be > 0", "")


def _plane_problems(p: dict, bad) -> None:
    """The plane's geometry and its forest term."""
    nd, ns = p["nail_diameter_mm"], p["nail_spacing_mm"]
    fakir = ns is not None
    if (nd is None) != (ns is None):
        bad("nail_spacing_mm", "give both nail_diameter_mm and nail_spacing_mm, or neither", "")
    elif fakir:
        if not (_is_number(nd) and _is_number(ns) and 0 < nd < ns):
            bad("nail_spacing_mm", "need 0 < nail_diameter_mm < nail_spacing_mm", "")
    dtt = p["delta_tan_theta1"]
    if not fakir:
        if dtt not in (None, 0, 0.0) or p["collapse_slope"] is not None:
            bad("delta_tan_theta1", "a plane without nails has no forest term", "remove it")
    elif dtt is None and not _is_number(p["collapse_slope"]):
        bad(
            "delta_tan_theta1",
            "a fakir plane needs delta_tan_theta1 or collapse_slope",
            "give delta_tan_theta1: {start: x, stop: y} or collapse_slope: 5.5",
        )
    elif dtt is not None and not (
        _is_number(dtt)
        or (
            isinstance(dtt, dict) and set(dtt) == set(CURVES) and all(map(_is_number, dtt.values()))
        )
    ):
        bad("delta_tan_theta1", f"bad delta_tan_theta1 {dtt!r}", "a number or {start: x, stop: y}")


def resolve_params(params: dict, source: str = "bench parameters") -> dict:
    """Fill the defaults of one dataset's parameters and check them.

    Raises InputError listing every problem at once.  Returns a new dict holding every key of
    DEFAULTS plus ``curves``: the true start/stop curves on this plane (theta1 shifted on a fakir
    plane) with theta1_inf_deg and delta_tan_theta1.
    """
    problems: list[Problem] = []

    def bad(key: str, message: str, fix: str = "") -> None:
        problems.append(Problem(source, message, fix, key=key))

    if not isinstance(params, dict):
        raise InputError([Problem(source, "parameters must be a mapping", "give key: value pairs")])
    for key in params:
        if key not in DEFAULTS:
            bad(key, f"unknown parameter '{key}'", _did_you_mean(str(key), DEFAULTS))
    p = {k: copy.deepcopy(params.get(k, v)) for k, v in DEFAULTS.items()}

    _value_problems(p, bad)
    _curve_problems(p, bad)
    _plane_problems(p, bad)

    if problems:
        raise InputError(problems, title="invalid virtual-bench parameters")

    if p["grain_diameter_sd_mm"] is None:
        p["grain_diameter_sd_mm"] = round(p["grain_diameter_rel_sd"] * p["grain_diameter_mm"], 6)
    p["curves"] = _true_curves(p)
    for curve in CURVES:
        c = p["curves"][curve]
        if not c["theta1_deg"] < c["theta2_deg"]:
            bad(
                "delta_tan_theta1",
                f"the forest term lifts {curve} theta1 to {c['theta1_deg']:.2f} deg, not below "
                f"theta2 = {c['theta2_deg']:.2f} deg",
                "the bench simulates theta1 < theta2 only; use a smaller forest term",
            )
    if problems:
        raise InputError(problems, title="invalid virtual-bench parameters")
    return p


def _all_numbers(p: dict, *keys: str) -> bool:
    return all(_is_number(p[k]) for k in keys)


def _true_curves(p: dict) -> dict:
    out = {}
    for curve in CURVES:
        bottom = p[curve]
        if p["nail_spacing_mm"] is None:
            dtt = 0.0
        elif p["delta_tan_theta1"] is None:
            x = p["nail_diameter_mm"] * p["grain_diameter_mm"] / p["nail_spacing_mm"] ** 2
            dtt = p["collapse_slope"] * x
        elif isinstance(p["delta_tan_theta1"], dict):
            dtt = float(p["delta_tan_theta1"][curve])
        else:
            dtt = float(p["delta_tan_theta1"])
        theta1 = float(bottom["theta1_deg"])
        if dtt != 0.0:  # keep the given value exact on a plane without nails
            theta1 = theta1_on_plane_deg(theta1, dtt)
        out[curve] = {
            "theta1_deg": theta1,
            "theta2_deg": float(bottom["theta2_deg"]),
            "lambda_mm": float(bottom["lambda_mm"]),
            "theta1_inf_deg": float(bottom["theta1_deg"]),
            "delta_tan_theta1": float(dtt),
        }
    return out


def scatter_offsets(rng, tau: float, structure: str = "independent", correlation: float = 0.0):
    """One plane's offsets {start, stop} from the collapse line, in tan theta1: two standard
    normal draws (start, then stop) scaled by tau, the stop's mixed with the start's by the
    correlation (0: independent, 1: one offset shared by both curves)."""
    rho = {"independent": 0.0, "shared": 1.0}.get(structure, correlation)
    z_start, z_stop = float(rng.standard_normal()), float(rng.standard_normal())
    stop = rho * z_start + math.sqrt(max(1.0 - rho * rho, 0.0)) * z_stop
    return {"start": tau * z_start, "stop": tau * stop}


def check_scatter(scatter, source: str) -> list[Problem]:
    """The problems of a scatter setting {tau, structure, correlation} (all at once)."""
    if not isinstance(scatter, dict):
        return [
            Problem(source, "'scatter' must be a mapping", "e.g. {tau: 0.01, structure: shared}")
        ]
    problems = []
    unknown = set(scatter) - {"tau", "structure", "correlation"}
    for key in sorted(unknown):
        problems.append(
            Problem(source, f"unknown key '{key}' in 'scatter'", "use tau, structure, correlation")
        )
    tau = scatter.get("tau", 0.0)
    if not (_is_number(tau) and tau >= 0):
        problems.append(Problem(source, f"scatter tau must be a number >= 0, got {tau!r}", ""))
    structure = scatter.get("structure", "independent")
    if structure not in SCATTER_STRUCTURES:
        problems.append(
            Problem(
                source,
                f"unknown scatter structure {structure!r}",
                f"use one of {', '.join(SCATTER_STRUCTURES)}",
            )
        )
    rho = scatter.get("correlation", 0.0)
    if not (_is_number(rho) and -1.0 <= rho <= 1.0):
        problems.append(Problem(source, f"scatter correlation must be in [-1, 1], got {rho!r}", ""))
    return problems


def plane_label(params: dict) -> str:
    """Short id of the plane: 'bottom' or e.g. 'D2_S14.14' (nail diameter, spacing in mm)."""
    if params.get("nail_spacing_mm") is None:
        return "bottom"
    return f"D{params['nail_diameter_mm']:g}_S{params['nail_spacing_mm']:.2f}"


def dataset_id(params: dict) -> str:
    """Default id: dg<d_g>_<plane>, e.g. dg0.75_bottom, dg0.75_D2_S7.07."""
    return f"dg{params['grain_diameter_mm']:g}_{plane_label(params)}"


def plane_text(p: dict) -> str:
    if p["nail_spacing_mm"] is None:
        return "plane without nails"
    return (
        f"fakir plane, nails D = {p['nail_diameter_mm']:g} mm on a square lattice of spacing "
        f"{p['nail_spacing_mm']:.4g} mm"
    )


_FILE_KEYS = ("seed", "defaults", "planes", "grains", "scatter")
_GRAIN_EXTRA = ("fakir",)


def dataset_seed(base_seed: int, dataset_id_: str) -> int:
    """Seed of one dataset: the file's seed plus a checksum of the id, so that adding or removing a
    dataset leaves every other dataset's bytes unchanged."""
    return (int(base_seed) + zlib.crc32(dataset_id_.encode("utf-8"))) % 2**31


def expand_config(
    config: dict, source: str = "bench parameter file"
) -> list[tuple[str, dict, int]]:
    """Expand a parameter file into [(dataset_id, params, seed)], one per grain size and plane.

    File layout (see config/bench/paper.yaml):
        seed: int
        defaults: {any single-dataset parameter}
        planes: {label: {nail_diameter_mm, nail_spacing_mm}}     # {} or nulls: no nails
        grains: [{grain_diameter_mm, start, stop, fakir: {label: {delta_tan_theta1: ...}},
                  any other single-dataset parameter (overrides defaults)}]
    """
    problems: list[Problem] = []
    if not isinstance(config, dict):
        raise InputError(
            [Problem(source, "the file must hold a mapping", "see config/bench/paper.yaml")]
        )
    for key in config:
        if key not in _FILE_KEYS:
            problems.append(
                Problem(source, f"unknown key '{key}'", _did_you_mean(str(key), _FILE_KEYS))
            )
    seed = config.get("seed")
    if not (isinstance(seed, int) and not isinstance(seed, bool) and seed >= 0):
        problems.append(
            Problem(source, f"'seed' must be an integer >= 0, got {seed!r}", "e.g. seed: 2012")
        )
    defaults = config.get("defaults") or {}
    planes = config.get("planes") or {"bottom": {}}
    grains = config.get("grains")
    if not isinstance(defaults, dict):
        problems.append(Problem(source, "'defaults' must be a mapping", ""))
    if not isinstance(planes, dict):
        problems.append(Problem(source, "'planes' must be a mapping label -> geometry", ""))
    if not isinstance(grains, list) or not grains:
        problems.append(Problem(source, "'grains' must be a non-empty list", ""))
    scatter = config.get("scatter")
    if scatter is not None:
        problems += check_scatter(scatter, source)
    if problems:
        raise InputError(problems, title="invalid virtual-bench parameter file")

    out: list[tuple[str, dict, int]] = []
    seen: set[str] = set()
    for i, grain in enumerate(grains):
        where = f"{source} (grains[{i}])"
        if not isinstance(grain, dict):
            problems.append(Problem(where, "each grain entry must be a mapping", ""))
            continue
        fakir = grain.get("fakir") or {}
        for label in fakir:
            if label not in planes:
                problems.append(
                    Problem(
                        where,
                        f"fakir entry for unknown plane '{label}'",
                        _did_you_mean(str(label), planes),
                    )
                )
        for label, geometry in planes.items():
            params = dict(defaults)
            params.update({k: v for k, v in grain.items() if k not in _GRAIN_EXTRA})
            params.update(geometry or {})
            if params.get("nail_spacing_mm") is not None:
                params.update(fakir.get(label) or {})
            if not _is_number(params.get("grain_diameter_mm")):
                problems.append(Problem(where, "'grain_diameter_mm' missing or not a number", ""))
                break
            did = params.get("dataset_id") or dataset_id({**DEFAULTS, **params})
            params["dataset_id"] = did
            if (
                scatter
                and params.get("collapse_slope") is not None
                and "delta_tan_theta1" not in params
            ):
                params = _scattered(params, scatter, seed, did)
            if did in seen:
                problems.append(Problem(where, f"duplicate dataset id '{did}'", "make ids unique"))
            seen.add(did)
            try:
                resolve_params(params, source=f"{where}, plane '{label}'")
            except InputError as error:
                problems.extend(error.problems)
                continue
            out.append((did, params, dataset_seed(seed, did)))
    if problems:
        raise InputError(problems, title="invalid virtual-bench parameter file")
    return out


def fakir_plane(params: dict) -> bool:
    return params.get("nail_spacing_mm") is not None


def _scattered(params: dict, scatter: dict, seed: int, did: str) -> dict:
    """A fakir dataset given by a collapse slope, with its plane's offsets from the line (drawn
    from a stream of its own: the file's seed and the dataset's id)."""
    rng = np.random.default_rng([int(seed), zlib.crc32(did.encode("utf-8"))])
    offsets = scatter_offsets(
        rng,
        float(scatter.get("tau", 0.0)),
        scatter.get("structure", "independent"),
        float(scatter.get("correlation", 0.0)),
    )
    x = params["nail_diameter_mm"] * params["grain_diameter_mm"] / params["nail_spacing_mm"] ** 2
    out = {k: v for k, v in params.items() if k != "collapse_slope"}
    out["delta_tan_theta1"] = {c: params["collapse_slope"] * x + offsets[c] for c in CURVES}
    return out


def load_config(path) -> list[tuple[str, dict, int]]:
    path = Path(path)
    try:
        config = safe_load(path.read_text(encoding="utf-8"))
    except OSError as error:
        raise InputError(
            [Problem(str(path), f"cannot read: {error.strerror}", "check the path")]
        ) from None
    except yaml.YAMLError as error:
        raise InputError([yaml_syntax_problem(str(path), error)]) from None
    return expand_config(config, source=str(path))
