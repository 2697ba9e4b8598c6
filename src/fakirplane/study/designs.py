"""The designs the estimators are scored on: each one a bench design plus noise options.

An interval is honest only if it holds on designs and noise the model did not assume, so the
estimator study runs a list of them (``study.designs`` in config).  A design says:

- ``grains``: {n, range_mm} (n grain sizes, log-uniform, one in each n-th of the range on a log
  scale) or a list of grain diameters (mm), or "calibration" (the calibration's own);
- ``planes``: the fakir planes [{nail_diameter_mm, nail_spacing_mm}], or "calibration";
- ``runs``: runs per dataset, or "calibration" (each grain's ``n_runs`` there, else 16);
- ``slope``: the range [lo, hi] the true collapse slope is drawn from, uniformly;
- ``tau``, ``scatter``, ``scatter_correlation``: the planes' scatter about the collapse line in
  tan theta1 and its structure (``bench.params.scatter_offsets``);
- ``bench``: virtual-bench parameters of every dataset (``bench.DEFAULTS``: trigger_noise,
  packing_fraction_sd, state_packing_fraction_sd, max_angle_deg, declare_max_tilt, ...);
- ``n_replicates`` and ``description``.

The truth of each replicate is drawn around the calibration (``replicates.replicate_truth``).

Pure functions: no file I/O.
"""

from __future__ import annotations

import copy

from ..bench.params import DEFAULTS as BENCH_DEFAULTS
from ..bench.params import check_scatter
from ..errors import InputError, Problem

CALIBRATION = "calibration"
# The design of the study's replicates when none is named (the speed/accuracy study's).
DEFAULT_DESIGN = {
    "description": "3 grain sizes in 0.3-1.2 mm on the calibration's planes, 16 runs",
    "grains": {"n": 3, "range_mm": [0.3, 1.2]},
    "planes": CALIBRATION,
    "runs": 16,
    "slope": [3.5, 7.5],
    "tau": 0.0,
    "scatter": "independent",
    "scatter_correlation": 0.0,
    "bench": {},
    "n_replicates": 200,
}
# Bench keys a design may not set: the truth sets them per grain and plane.
_TRUTH_KEYS = {
    "dataset_id",
    "description",
    "grain_diameter_mm",
    "grain_diameter_sd_mm",
    "start",
    "stop",
    "nail_diameter_mm",
    "nail_spacing_mm",
    "delta_tan_theta1",
    "collapse_slope",
    "n_runs",
}


def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def resolve_design(name: str, design: dict | None, source: str = "study.designs") -> dict:
    """A design with its defaults filled, checked: every problem at once."""
    where = f"{source}.{name}"
    design = {} if design is None else design
    problems: list[Problem] = []

    def bad(message, fix=""):
        problems.append(Problem(where, message, fix))

    if not isinstance(design, dict):
        raise InputError([Problem(where, "a design must be a mapping", "see config/README.md")])
    for key in sorted(set(design) - set(DEFAULT_DESIGN)):
        bad(f"unknown design key '{key}'", f"use {', '.join(DEFAULT_DESIGN)}")
    out = {**copy.deepcopy(DEFAULT_DESIGN), **copy.deepcopy(design), "name": name}
    grains = out["grains"]
    if grains != CALIBRATION:
        if isinstance(grains, dict):
            n, rng = grains.get("n"), grains.get("range_mm")
            if not (isinstance(n, int) and n >= 1):
                bad(f"grains.n must be an integer >= 1, got {n!r}")
            if not (
                isinstance(rng, list)
                and len(rng) == 2
                and all(_is_number(v) and v > 0 for v in rng)
                and rng[0] < rng[1]
            ):
                bad(f"grains.range_mm must be [lo, hi] in mm with 0 < lo < hi, got {rng!r}")
        elif not (
            isinstance(grains, list) and grains and all(_is_number(g) and g > 0 for g in grains)
        ):
            bad("grains must be {n, range_mm}, a list of grain diameters in mm, or calibration")
    planes = out["planes"]
    if planes != CALIBRATION:
        ok = isinstance(planes, list) and planes
        for plane in planes if ok else []:
            d, s = plane.get("nail_diameter_mm"), plane.get("nail_spacing_mm")
            if not (_is_number(d) and _is_number(s) and 0 < d < s):
                bad(f"a plane needs 0 < nail_diameter_mm < nail_spacing_mm, got {plane!r}")
        if not ok:
            bad("planes must be a non-empty list of {nail_diameter_mm, nail_spacing_mm}")
    runs = out["runs"]
    if runs != CALIBRATION and not (isinstance(runs, int) and runs >= 2):
        bad(f"runs must be an integer >= 2 or calibration, got {runs!r}")
    slope = out["slope"]
    if not (
        isinstance(slope, list)
        and len(slope) == 2
        and all(_is_number(v) and v > 0 for v in slope)
        and slope[0] <= slope[1]
    ):
        bad(f"slope must be [lo, hi] with 0 < lo <= hi, got {slope!r}")
    problems += check_scatter(
        {
            "tau": out["tau"],
            "structure": out["scatter"],
            "correlation": out["scatter_correlation"],
        },
        where,
    )
    bench = out["bench"]
    if not isinstance(bench, dict):
        bad("bench must be a mapping of virtual-bench parameters")
    else:
        for key in sorted(bench):
            if key not in BENCH_DEFAULTS:
                bad(f"unknown bench parameter '{key}'", "see fakirplane.bench.DEFAULTS")
            elif key in _TRUTH_KEYS:
                bad(f"bench parameter '{key}' is set by the design's truth", "remove it")
    n = out["n_replicates"]
    if not (isinstance(n, int) and n >= 1):
        bad(f"n_replicates must be an integer >= 1, got {n!r}")
    if problems:
        raise InputError(problems, title="invalid study design")
    return out


def resolve_designs(designs: dict | None, source: str = "study.designs") -> dict[str, dict]:
    """Every design of the config, resolved; every problem of every design at once."""
    problems, out = [], {}
    for name, design in (designs or {}).items():
        try:
            out[str(name)] = resolve_design(str(name), design, source)
        except InputError as error:
            problems += error.problems
    if problems:
        raise InputError(problems, title="invalid study design")
    return out
