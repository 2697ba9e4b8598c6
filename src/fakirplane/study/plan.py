"""The study's plan: its configuration, the (method, setting) entries and their chunks of
replicates, the scheduler runtimes, and the committed results the manuscript reads."""

from __future__ import annotations

import math
from pathlib import Path

import yaml

from ..errors import InputError, Problem
from ..resources import safe_load
from ..words import noun_for

SETTING_OPTION = {"covariance": None, "profile": None, "bootstrap": "n_boot", "emcee": "steps"}


def setting_label(method: str, setting) -> str:
    """Readable label of one method setting: 'none', 'n_boot=100', 'steps=1000'."""
    option = SETTING_OPTION[method]
    if option is None or setting is None:
        return "none"
    return f"{option}={int(setting)}"


def method_options(method: str, setting) -> dict:
    """Keyword options of fits.fit_points for one method setting."""
    if method not in SETTING_OPTION:
        raise ValueError(f"unknown method {method!r}; expected one of {', '.join(SETTING_OPTION)}")
    option = SETTING_OPTION[method]
    if option is None or setting is None:
        return {}
    return {option: int(setting)}


def chunks(n_replicates: int, chunk_size: int) -> list[range]:
    """Replicate indices 0..n-1 split into consecutive chunks of at most chunk_size."""
    if chunk_size < 1:
        raise ValueError("chunk_size must be >= 1")
    return [range(i, min(i + chunk_size, n_replicates)) for i in range(0, n_replicates, chunk_size)]


# ------------------------------------------------------------------------ committed results

# The study's committed tables are sources of the manuscript: the default build reads them as they
# are, and only the explicit `study` target rewrites them.
COMMITTED_ESTIMATORS_TABLE = "results/benchmarks/collapse_estimators.csv"
# The estimator study's numbers the text quotes, each (design, estimator, setting, parameter,
# curve, measure): "reported" stands for the reported setting of the likelihood's collapse.
ESTIMATOR_MEASURES = (
    ("small_shared", "likelihood", "reported", "collapse_slope", "", "coverage95"),
    ("small_shared", "likelihood", "independent/wald", "collapse_slope", "", "coverage95"),
    ("small_shared", "likelihood", "correlated/wald", "collapse_slope", "", "coverage95"),
    ("small_shared", "two_stage", "none", "collapse_slope", "", "coverage95"),
    ("small", "likelihood", "reported", "collapse_slope", "", "efficiency_crlb_mse"),
    ("small", "two_stage", "none", "collapse_slope", "", "efficiency_crlb_mse"),
    ("small_unstated_sd", "likelihood", "reported", "packing_rel_sd", "", "bias"),
    ("small_unstated_sd", "likelihood", "reported", "packing_rel_sd", "", "coverage95"),
    ("tilt_limit", "likelihood", "reported", "theta2_deg", "start", "bias"),
    ("tilt_limit", "likelihood", "reported", "theta2_deg", "stop", "bias"),
    ("bundled", "two_stage", "none", "theta2_deg", "stop", "coverage95"),
    ("bundled", "likelihood", "reported", "theta2_deg", "stop", "coverage95"),
    ("bundled_independent", "likelihood", "reported", "theta1_deg", "start", "coverage95"),
    (
        "bundled_independent_conditioned",
        "likelihood",
        "reported",
        "theta1_deg",
        "start",
        "coverage95",
    ),
    ("bundled_independent", "likelihood", "reported", "collapse_slope", "", "coverage95"),
    (
        "bundled_independent_conditioned",
        "likelihood",
        "reported",
        "collapse_slope",
        "",
        "coverage95",
    ),
    ("small_heavy_tails", "likelihood", "reported", "collapse_slope", "", "coverage95"),
    ("small_4runs", "likelihood", "reported", "collapse_slope", "", "coverage95"),
)
# The per-plane parameters whose pooled coverage the text's second table gives.
PLANE_PARAMETERS = ("theta1_deg", "theta2_deg", "lambda_mm", "theta1_fakir_deg")


def estimator_key(design, estimator, setting, parameter, curve, measure) -> str:
    what = "_".join(p for p in (estimator, parameter, curve, measure, design) if p)
    return what if setting in ("reported", "none") else f"{what}_{setting.replace('/', '_')}"


def _rows(path: Path) -> list[dict]:
    import csv

    if not path.is_file():
        return []
    with open(path, encoding="utf-8", newline="") as handle:
        return list(csv.DictReader(handle))


def _number(text) -> float | None:
    return float(text) if text not in (None, "") else None


def manuscript_values(estimators_table: str | Path = COMMITTED_ESTIMATORS_TABLE) -> dict:
    """The study numbers the text quotes and the rows of its two tables, read from the
    committed table (no rule makes it in a default build): {"values": {key: number or None},
    "rows": [the table's rows as dicts]}.  A missing table gives None values and no rows: the
    text then says "not measured"."""
    # A table of another layout (an older release's) gives nothing rather than wrong numbers.
    rows = [r for r in _rows(Path(estimators_table)) if {"design", "setting"} <= set(r)]
    reported = {r["setting"] for r in rows if r.get("reported") == "True"}
    values: dict = {estimator_key(*m): None for m in ESTIMATOR_MEASURES}
    values["estimators_n_designs"] = len({r["design"] for r in rows}) or None
    values["estimators_n_replicates"] = values["estimators_n_replicates_max"] = None
    for design, estimator, setting, parameter, curve, measure in ESTIMATOR_MEASURES:
        for r in rows:
            wanted = reported if setting == "reported" else {setting}
            if (r["design"], r["estimator"], r["parameter"], r["curve"]) == (
                design,
                estimator,
                parameter,
                curve,
            ) and r["setting"] in wanted:
                values[estimator_key(design, estimator, setting, parameter, curve, measure)] = (
                    _number(r.get(measure))
                )
    counts = [_number(r["n_replicates"]) for r in rows if r["parameter"] == "collapse_slope"]
    values["estimators_n_replicates"] = min(counts) if counts else None
    values["estimators_n_replicates_max"] = max(counts) if counts else None
    return {"values": values, "rows": rows}


# ---------------------------------------------------------------------------------- the plan

# The study's configuration (config.yaml key "study"), with its defaults.
DEFAULT_CONFIG = {
    "n_replicates": 100,
    "chunk_size": 10,
    "max_chunks": 100,
    "seed": 20120314,
    "calibration": "config/bench/paper.yaml",
    "joint_method": "covariance",
    "methods": {
        "covariance": [None],
        "profile": [None],
        "bootstrap": [
            {"setting": 100, "n_replicates": 100},
            {"setting": 1000, "n_replicates": 6, "chunk_size": 2},
        ],
        "emcee": [{"setting": 1000, "n_replicates": 6, "chunk_size": 2}],
    },
    # The estimators of every reported number (study.estimators): replicates per chunk job and
    # the least-squares fits' interval method; scored on each design of study.designs
    # (study.designs: a bench design plus noise options, with its replicate count).
    "estimators": {
        "chunk_size": 20,
        "method": "covariance",
    },
    "designs": {"default": {}},
    # The trace detector's trade (study.detection): conditions by name.
    "traces": {"default": {}},
}


def _coerce(value):
    """Numbers and nulls given on Snakemake's command line (--config study='{...}') arrive as
    text: read such scalars back as YAML."""
    if isinstance(value, dict):
        return {k: _coerce(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_coerce(v) for v in value]
    if isinstance(value, str):
        try:
            parsed = safe_load(value)
        except yaml.YAMLError:
            return value
        if parsed is None or isinstance(parsed, (int, float, bool)):
            return parsed
    return value


def study_config(config: dict | None) -> dict:
    """The study configuration with defaults filled (a missing key takes DEFAULT_CONFIG's)."""
    out = dict(DEFAULT_CONFIG)
    out.update({k: v for k, v in _coerce(dict(config or {})).items() if v is not None})
    return out


def estimator_plan(config: dict | None, source: str = "config.yaml (study)") -> dict:
    """{"method": the least-squares fits' method, "cases": {design name: {"design": resolved
    design, "chunks": [range]}}} of the estimator study; every problem reported at once."""
    from .designs import resolve_designs

    study = study_config(config)
    cfg = {**DEFAULT_CONFIG["estimators"], **(study.get("estimators") or {})}
    problems = []
    unknown = sorted(set(cfg) - set(DEFAULT_CONFIG["estimators"]))
    for key in unknown:
        problems.append(
            Problem(
                f"{source}.estimators",
                f"unknown key '{key}'",
                "use chunk_size and method (replicates are set per design, study.designs)",
                key=key,
            )
        )
    if not _positive_int(cfg["chunk_size"]):
        problems.append(
            Problem(
                f"{source}.estimators",
                f"'chunk_size' must be an integer >= 1, got {cfg['chunk_size']!r}",
                key="chunk_size",
            )
        )
    if cfg["method"] not in SETTING_OPTION:
        problems.append(
            Problem(
                f"{source}.estimators",
                f"unknown method {cfg['method']!r}",
                f"one of {', '.join(SETTING_OPTION)}",
            )
        )
    try:
        designs = resolve_designs(study.get("designs"), f"{source}.designs")
    except InputError as error:
        problems += error.problems
        designs = {}
    if not designs and not problems:
        problems.append(
            Problem(f"{source}.designs", "no design to score", "list at least one design")
        )
    if problems:
        raise InputError(problems, title="bad estimator study configuration")
    size = cfg["chunk_size"]
    cases = {
        name: {"design": design, "chunks": chunks(design["n_replicates"], size)}
        for name, design in designs.items()
    }
    return {"method": cfg["method"], "cases": cases}


def _positive_int(value) -> bool:
    return isinstance(value, int) and not isinstance(value, bool) and value >= 1


def study_plan(config: dict | None, source: str = "config.yaml (study)") -> list[dict]:
    """One entry per (method, setting): its wildcards, replicate count and chunks.

    A setting is a number (or null where the method has none) or a mapping {setting,
    n_replicates, chunk_size} that runs a slow setting on the first n_replicates replicates
    only.  Chunks hold max(chunk_size, ceil(n / max_chunks)) replicates, so a 10,000-replicate
    study makes at most max_chunks jobs per setting.  Every problem is reported at once.
    """
    cfg = study_config(config)
    problems = []

    def bad(key, message, fix=""):
        problems.append(Problem(source, message, fix, key=key))

    for key in ("n_replicates", "chunk_size", "max_chunks"):
        if not _positive_int(cfg[key]):
            bad(key, f"'{key}' must be an integer >= 1, got {cfg[key]!r}", "e.g. 100")
    if not (
        isinstance(cfg["seed"], int) and not isinstance(cfg["seed"], bool) and cfg["seed"] >= 0
    ):
        bad("seed", f"'seed' must be an integer >= 0, got {cfg['seed']!r}", "e.g. 20120314")
    methods = cfg["methods"]
    if not isinstance(methods, dict) or not methods:
        bad(
            "methods", "'methods' must map a method to its list of settings", "see config/README.md"
        )
        methods = {}
    if cfg["joint_method"] not in methods:
        bad("joint_method", f"joint_method {cfg['joint_method']!r} is not among the methods run")
    plan = []
    for method, settings in methods.items():
        if method not in SETTING_OPTION:
            bad("methods", f"unknown method {method!r}", f"use {', '.join(SETTING_OPTION)}")
            continue
        if not isinstance(settings, list) or not settings:
            bad("methods", f"settings of {method!r} must be a non-empty list", "e.g. [null]")
            continue
        for entry in settings:
            spec = entry if isinstance(entry, dict) else {"setting": entry}
            unknown = set(spec) - {"setting", "n_replicates", "chunk_size"}
            if unknown:
                bad(
                    "methods",
                    f"{method}: unknown {noun_for(len(unknown), 'key')} {sorted(unknown)}",
                    "use setting, n_replicates, chunk_size",
                )
                continue
            setting = spec.get("setting")
            option = SETTING_OPTION[method]
            if option is None and setting is not None:
                bad("methods", f"{method} has no setting, got {setting!r}", "write [null]")
                continue
            if option is not None and not _positive_int(setting):
                bad("methods", f"{method} needs an integer {option} >= 1, got {setting!r}", "")
                continue
            n = spec.get("n_replicates") or cfg["n_replicates"]
            size = spec.get("chunk_size") or cfg["chunk_size"]
            if not (_positive_int(n) and _positive_int(size)):
                bad("methods", f"{method} {setting}: n_replicates and chunk_size must be >= 1")
                continue
            n = min(n, cfg["n_replicates"]) if _positive_int(cfg["n_replicates"]) else n
            if _positive_int(cfg["max_chunks"]):
                size = max(size, math.ceil(n / cfg["max_chunks"]))
            plan.append(
                {
                    "method": method,
                    "setting": setting,
                    "setting_wildcard": "none" if setting is None else str(int(setting)),
                    "label": setting_label(method, setting),
                    "n_replicates": n,
                    "chunks": chunks(n, size),
                    # The joint fit runs once, with the first setting of joint_method.
                    "joint": method == cfg["joint_method"] and entry is settings[0],
                }
            )
    if problems:
        raise InputError(problems, title="invalid study configuration")
    return plan


# Rough cost of one replicate (9 datasets) in seconds on one core, per method; bootstrap and
# emcee cost about this much per resample or step.
_SECONDS_PER_REPLICATE = {"covariance": 2.0, "profile": 4.0}
_SECONDS_PER_UNIT = 0.07


def chunk_path(entry: dict, index: int) -> str:
    """The workflow file of one chunk (gitignored: results/study/...)."""
    return f"results/study/{entry['method']}/{entry['setting_wildcard']}/chunk{index:04d}.csv"


def chunk_paths(plan: list[dict]) -> list[str]:
    return [chunk_path(e, i) for e in plan for i in range(len(e["chunks"]))]


def chunk_runtime_minutes(entry: dict, index: int) -> int:
    """Runtime to ask a scheduler for: three times the expected cost, plus five minutes."""
    per = _SECONDS_PER_REPLICATE.get(entry["method"], _SECONDS_PER_UNIT * (entry["setting"] or 1))
    return 5 + math.ceil(3 * per * len(entry["chunks"][index]) / 60)


def default_method(uncertainty: dict | None) -> tuple[str, int | None]:
    """The pipeline's configured method and setting (config key uncertainty): the default row."""
    u = uncertainty or {}
    method = u.get("method", "covariance")
    return method, {"bootstrap": u.get("n_boot"), "emcee": u.get("emcee_steps")}.get(method)


def reported_fit_options(config: dict) -> dict:
    """The options the build's reported fits take from the workflow config (validated, defaults
    filled by its schema), as ``analysis.reported`` takes them: the law, the likelihood's
    packing sd and run effects, and the mass-balance limits (workflow/rules/fits.smk's params).
    The least-squares fits' interval method is the study's own (study.estimators.method)."""
    likelihood, balance = config["likelihood"], config["mass_balance"]
    return {
        "law": config["law"],
        "packing_sd": likelihood["packing_fraction_sd"],
        "run_effects": likelihood["run_effects"],
        "warn_fraction": balance["warn_fraction"],
        "error_fraction": balance["error_fraction"],
    }
