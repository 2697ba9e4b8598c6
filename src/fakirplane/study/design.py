"""An experiment design for the planner: what would be measured, and the priors of its truth.

A design is the set of datasets a laboratory would log: every grain size on the plane without
nails and on each fakir plane (nail diameter D, spacing Delta), with so many runs (pours) per
dataset, poured between h0/d_g = min and max, tilted up to a limit, read with the bench's angle
and balance resolutions and packing-fraction scatter.  The priors are the values the truth is
assumed to have: theta1, theta2 and lambda/d_g of both curves on the plane without nails
(interpolated in log d_g between the grain sizes they were fitted at), the collapse slope and
the scatter tau of the planes about the collapse line (in tan theta1).

``check_design`` turns a scenario (the config's ``planning.scenarios.<name>`` or the command
line's options, as one mapping) into a ``Design``, listing every problem at once under the name
the user typed it as; ``priors_from_fitted`` reads the priors from the likelihood of the
whole experiment (results/priors.json, as a dict).  ``design_datasets`` gives each dataset's
virtual-bench parameters.

Pure functions: no file I/O.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, replace

import numpy as np

from ..domain import CURVES, forest_abscissa, grain_key, same_grain, scatter_caveat
from ..errors import InputError, Problem
from ..science.forest.inputs import GRAIN_MM_BOUNDS, finite_number
from ..science.law import theta1_on_plane_deg

# The bench's settings a design may change (scenario key -> virtual-bench parameter).
SETUP_KEYS = {
    "max_tilt_deg": "max_angle_deg",
    "angle_resolution_deg": "angle_resolution_deg",
    "balance_resolution_g": "balance_resolution_g",
    "packing_fraction_sd": "packing_fraction_sd",
    # the angle scatter of a start and of a stop (the fits measure it: study.design_from_data)
    "trigger_sd_deg": "trigger_sd_deg",
    "stop_sd_deg": "stop_sd_deg",
}
# The bench's noise model, quoted in every answer (the predictions rest on it).
NOISE_KEYS = ("trigger_sd_deg", "stop_sd_deg", "packing_fraction_sd", "angle_resolution_deg")
PRIOR_KEYS = ("theta1_deg", "theta2_deg", "lambda_over_d")
SCENARIO_KEYS = (
    "description",
    "grain_diameters_mm",
    "planes",
    "runs_per_dataset",
    "runs_by_grain",
    "h0_over_d",
    *SETUP_KEYS,
    "priors",
    "target_slope_sd",
    "target_theta1_sd_deg",
    "check_replicates",
    "check_runs",
)
# A bench plane whose theta1(Delta) comes closer than this to theta2 leaves almost no curve to
# measure (the study's replicates redraw such a grain, study.replicates.MIN_THETA_GAP_DEG/4).
MIN_THETA_GAP_DEG = 1.0


@dataclass(frozen=True)
class Priors:
    """The assumed truth: bottom curves per grain size (interpolated in log d_g), slope, tau."""

    source: str
    grains_mm: tuple[float, ...]
    curves: Mapping  # curve -> {theta1_deg, theta2_deg, lambda_over_d: tuple per grain}
    collapse_slope: float
    tau: float
    slope_ci95: tuple[float, float] | None = None  # of the fit the priors come from
    tau_ci95: tuple[float, float] | None = None
    fitted: bool = False  # the curves were fitted on data (interpolated between grain sizes)
    # The range of each fitted quantity, "theta1_deg:start" etc., grain_diameter_mm, and the
    # 95 % intervals of collapse_slope and tau: what the priors are compared with.
    data_range: Mapping | None = None
    # Where tau is 0 because nothing could estimate it (a fitted collapse of fewer than three
    # planes, or no tau given): what the plan says its answer assumes.
    tau_caveat: str | None = None

    def curves_at(self, grain_diameter_mm: float) -> dict:
        """{curve: {theta1_deg, theta2_deg, lambda_mm}} at one grain size."""
        logd = np.log(self.grains_mm)
        at = math.log(grain_diameter_mm)
        out = {}
        for curve in CURVES:
            c = self.curves[curve]
            value = {k: float(np.interp(at, logd, np.asarray(c[k], float))) for k in PRIOR_KEYS}
            out[curve] = {
                "theta1_deg": value["theta1_deg"],
                "theta2_deg": value["theta2_deg"],
                "lambda_mm": value["lambda_over_d"] * grain_diameter_mm,
            }
        return out

    def describe(self) -> dict:
        return {
            "source": self.source,
            "grain_diameters_mm": list(self.grains_mm),
            "curves": {c: {k: list(v) for k, v in self.curves[c].items()} for c in CURVES},
            "collapse_slope": self.collapse_slope,
            "tau": self.tau,
            "collapse_slope_ci95": None if self.slope_ci95 is None else list(self.slope_ci95),
            "tau_ci95": None if self.tau_ci95 is None else list(self.tau_ci95),
            **({"tau_caveat": self.tau_caveat} if self.tau_caveat else {}),
        }


@dataclass(frozen=True)
class Design:
    """What would be measured (see module doc); planes are the fakir planes (D, Delta) in mm,
    the plane without nails is always part of the design."""

    grains_mm: tuple[float, ...]
    planes: tuple[tuple[float, float], ...]
    runs_per_dataset: int
    h0_over_d: tuple[float, float]
    setup: Mapping  # virtual-bench parameters shared by every dataset
    priors: Priors
    runs_by_grain: tuple[tuple[float, int], ...] = ()
    law: str = "hyperbolic"
    description: str = ""
    skipped: tuple[str, ...] = field(default=())  # datasets left out, and why
    source: str = ""  # where the scenario came from: a config key, the command line, the data

    def runs_of(self, grain_diameter_mm: float, runs_per_dataset: float | None = None) -> float:
        """Runs on each plane of one grain size, when the design has ``runs_per_dataset``
        (a grain with its own number keeps its ratio to the design's)."""
        n = self.runs_per_dataset if runs_per_dataset is None else runs_per_dataset
        for grain, runs in self.runs_by_grain:
            if same_grain(grain, grain_diameter_mm):
                return math.ceil(n * runs / self.runs_per_dataset - 1e-9)
        return n

    def with_runs(self, runs_per_dataset: int) -> Design:
        scale = {g: self.runs_of(g, runs_per_dataset) for g, _ in self.runs_by_grain}
        return replace(
            self, runs_per_dataset=int(runs_per_dataset), runs_by_grain=tuple(scale.items())
        )

    def describe(self) -> dict:
        return {
            "description": self.description,
            "grain_diameters_mm": list(self.grains_mm),
            "planes": [{"nail_diameter_mm": d, "nail_spacing_mm": s} for d, s in [*self.planes]],
            "runs_per_dataset": self.runs_per_dataset,
            "runs_by_grain": [{"grain_diameter_mm": g, "runs": r} for g, r in self.runs_by_grain],
            "h0_over_d": list(self.h0_over_d),
            **{key: self.setup[bench_key] for key, bench_key in SETUP_KEYS.items()},
            "noise_model": {k: self.setup[k] for k in NOISE_KEYS},
            "law": self.law,
            "skipped": list(self.skipped),
            "source": self.source,
        }


def plane_label(plane: tuple[float, float] | None) -> str:
    """'no nails' or 'D = 2 mm, Delta = 7.07 mm'."""
    if plane is None:
        return "no nails"
    return f"D = {plane[0]:g} mm, Delta = {plane[1]:.3g} mm"


def dataset_label(grain_diameter_mm: float, plane: tuple[float, float] | None) -> str:
    return f"d_g = {grain_diameter_mm:g} mm, {plane_label(plane)}"


def design_datasets(design: Design) -> list[dict]:
    """Every dataset of the design: {grain_diameter_mm, plane, label, runs, params}.

    ``params`` are virtual-bench parameters without ``n_runs``; a fakir plane's theta1 follows
    the collapse line exactly (the planes' scatter tau enters the predictions separately).
    """
    out = []
    p = design.priors
    for grain in design.grains_mm:
        curves = p.curves_at(grain)
        base = {
            **design.setup,
            "grain_diameter_mm": grain,
            "start": curves["start"],
            "stop": curves["stop"],
            "h0_over_d_min": design.h0_over_d[0],
            "h0_over_d_max": design.h0_over_d[1],
            "law": design.law,
        }
        for plane in (None, *design.planes):
            params = dict(base)
            if plane is not None:
                if not plane_measurable(grain, plane, curves, p.collapse_slope):
                    continue
                params.update(
                    nail_diameter_mm=plane[0],
                    nail_spacing_mm=plane[1],
                    collapse_slope=p.collapse_slope,
                )
            out.append(
                {
                    "grain_diameter_mm": grain,
                    "plane": plane,
                    "label": dataset_label(grain, plane),
                    "runs": design.runs_of(grain),
                    "params": params,
                }
            )
    return out


def plane_measurable(grain_mm: float, plane, curves: Mapping, slope: float) -> bool:
    """Whether the grains pass between the nails and the forest leaves theta1(Delta) below
    theta2 on both curves (the model and the bench hold only there)."""
    if grain_mm >= plane[1] - plane[0]:
        return False
    x = forest_abscissa(plane[0], plane[1], grain_mm)
    return all(
        theta1_on_plane_deg(c["theta1_deg"], slope * x) < c["theta2_deg"] - MIN_THETA_GAP_DEG
        for c in curves.values()
    )


def unmeasurable_planes(design: Design) -> list[str]:
    """The (grain size, plane) pairs of a design that ``plane_measurable`` rules out, in words."""
    out = []
    for grain in design.grains_mm:
        curves = design.priors.curves_at(grain)
        for plane in design.planes:
            if grain >= plane[1] - plane[0]:
                out.append(
                    f"{dataset_label(grain, plane)}: grains of {grain:g} mm do not pass the "
                    f"{plane[1] - plane[0]:.3g} mm gap between the nails"
                )
            elif not plane_measurable(grain, plane, curves, design.priors.collapse_slope):
                x = forest_abscissa(plane[0], plane[1], grain)
                lifted = {
                    c: theta1_on_plane_deg(v["theta1_deg"], design.priors.collapse_slope * x)
                    for c, v in curves.items()
                }
                c = max(lifted, key=lambda k: lifted[k] - curves[k]["theta2_deg"])
                out.append(
                    f"{dataset_label(grain, plane)}: the forest lifts theta1 ({c}) to "
                    f"{lifted[c]:.1f} deg, within {MIN_THETA_GAP_DEG:g} deg of theta2 = "
                    f"{curves[c]['theta2_deg']:.1f} deg or above it: no curve left to measure, "
                    "and neither the layer law nor the bench covers it"
                )
    return out


# ------------------------------------------------------------------------------------ priors


def priors_from_fitted(joint: Mapping, where: str = "joint fit") -> Priors:
    """The priors of the likelihood of the whole experiment (results/priors.json): its
    bottom curves per grain size, its collapse slope and tau."""
    problems = []
    groups = joint.get("groups") if isinstance(joint, Mapping) else None
    if not groups:
        problems.append(Problem(where, "no fitted groups", "rebuild it (make paper)"))
    slope = finite_number(joint.get("slope")) if isinstance(joint, Mapping) else None
    if slope is None:
        problems.append(
            Problem(where, "no collapse slope", "rebuild it (make paper)", None, "slope")
        )
    if problems:
        raise InputError(problems, title="cannot read the priors")
    grains = sorted({float(g["grain_diameter_mm"]) for g in groups})
    curves = {}
    for curve in CURVES:
        rows = {float(g["grain_diameter_mm"]): g for g in groups if g["curve"] == curve}
        if set(rows) != set(grains):
            raise InputError(
                [Problem(where, f"the {curve} curve is missing at some grain size", "rebuild it")],
                title="cannot read the priors",
            )
        curves[curve] = {
            "theta1_deg": tuple(float(rows[g]["theta1_inf_deg"]) for g in grains),
            "theta2_deg": tuple(float(rows[g]["theta2_deg"]) for g in grains),
            "lambda_over_d": tuple(float(rows[g]["lambda_mm"]) / g for g in grains),
        }
    tau = finite_number(joint.get("tau")) or 0.0

    def pair(key):
        value = joint.get(key)
        return tuple(float(v) for v in value) if value and None not in value else None

    data_range = {"grain_diameter_mm": (grains[0], grains[-1])}
    for curve in CURVES:
        for key, values in curves[curve].items():
            data_range[f"{key}:{curve}"] = (min(values), max(values))
    data_range["collapse_slope"] = pair("slope_ci95")
    data_range["tau"] = pair("tau_ci95")
    return Priors(
        source=where,
        grains_mm=tuple(grains),
        curves=curves,
        collapse_slope=slope,
        tau=tau,
        slope_ci95=pair("slope_ci95"),
        tau_ci95=pair("tau_ci95"),
        fitted=True,
        data_range=data_range,
        tau_caveat=scatter_caveat(joint),
    )


def fitted_of_calibration(calibration: Mapping, slope: float, tau: float) -> dict:
    """A bench calibration's true curves (config/bench/paper.yaml, as a dict) in the layout of
    results/priors.json, for ``priors_from_fitted`` where nothing was fitted yet."""
    groups = [
        {
            "grain_diameter_mm": g["grain_diameter_mm"],
            "curve": c,
            "theta1_inf_deg": g[c]["theta1_deg"],
            "theta2_deg": g[c]["theta2_deg"],
            "lambda_mm": g[c]["lambda_mm"],
        }
        for g in calibration["grains"]
        for c in CURVES
    ]
    return {"groups": groups, "slope": float(slope), "tau": float(tau)}


def _direct_priors(raw: Mapping, base: Priors | None, bad) -> Priors | None:
    """Priors given directly (each value overrides the fitted one it names)."""
    curves = {}
    for curve in CURVES:
        given = raw.get(curve) or {}
        if not isinstance(given, Mapping):
            bad(f"priors.{curve}", f"the {curve} priors must be a mapping", "see config/README.md")
            given = {}
        curves[curve] = {}
        for key in PRIOR_KEYS:
            value = given.get(key)
            if value is None:
                if base is None:
                    bad(
                        f"priors.{curve}.{key}",
                        f"the {curve} prior {key} is missing and there are no fitted results",
                        "give it, or build results/priors.json first (make paper)",
                    )
                    continue
                curves[curve][key] = base.curves[curve][key]
            elif finite_number(value) is None or float(value) <= 0:
                bad(f"priors.{curve}.{key}", f"{key} must be a positive number, got {value!r}", "")
            else:
                curves[curve][key] = (float(value),)
    for curve in CURVES:
        c = curves[curve]
        if len(c) == 3 and any(
            t1 >= t2 for t1, t2 in zip(*_broadcast(c["theta1_deg"], c["theta2_deg"]), strict=True)
        ):
            bad(
                f"priors.{curve}.theta1_deg",
                f"the {curve} theta1 must be below theta2 on the plane without nails",
                "check that theta1 (thick layers) and theta2 (thin layers) are not swapped",
            )
    slope = raw.get("collapse_slope", None if base is None else base.collapse_slope)
    tau = raw.get("tau", 0.0 if base is None else base.tau)
    if finite_number(slope) is None or float(slope) <= 0:
        bad("priors.collapse_slope", f"the collapse slope must be > 0, got {slope!r}", "e.g. 5.5")
    if finite_number(tau) is None or float(tau) < 0:
        bad("priors.tau", f"tau must be a number >= 0, got {tau!r}", "0 for planes on the line")
    if any(len(curves[c]) < 3 for c in CURVES) or finite_number(slope) is None:
        return None
    lengths = {len(v) for c in CURVES for v in curves[c].values()}
    if lengths == {1} or base is None:
        grains = (1.0,)
        curves = {c: {k: v[:1] for k, v in curves[c].items()} for c in CURVES}
    else:
        grains = base.grains_mm
        curves = {
            c: {k: v * len(grains) if len(v) == 1 else v for k, v in curves[c].items()}
            for c in CURVES
        }
    overridden = sorted(k for c in CURVES for k in (raw.get(c) or {})) + sorted(
        k for k in ("collapse_slope", "tau") if k in raw
    )
    source = (
        "given directly"
        if base is None
        else f"{base.source}, with {', '.join(overridden)} given directly"
    )
    return Priors(
        source=source if overridden or base is None else base.source,
        grains_mm=grains,
        curves=curves,
        collapse_slope=float(slope),
        tau=float(tau),
        slope_ci95=None if base is None else base.slope_ci95,
        tau_ci95=None if base is None else base.tau_ci95,
        fitted=base is not None and lengths != {1},
        data_range=None if base is None else base.data_range,
        tau_caveat=_tau_caveat(raw, base),
    )


def _tau_caveat(raw: Mapping, base: Priors | None) -> str | None:
    """A tau given directly is a stated prior; else the fitted one's caveat, or, with no fitted
    results, that tau = 0 is assumed."""
    if "tau" in raw:
        return None
    if base is None:
        return "no tau given: the answer assumes tau = 0, that the planes lie on the line"
    return base.tau_caveat


def _broadcast(a, b):
    n = max(len(a), len(b))
    return (a * n if len(a) == 1 else a), (b * n if len(b) == 1 else b)


# ------------------------------------------------------------------------------------ checks


def _positive(raw, key, bad, integer=False, minimum=0.0, strict=True):
    value = raw.get(key)
    number = finite_number(value)
    ok = number is not None and (number > minimum if strict else number >= minimum)
    if integer:
        ok = ok and isinstance(value, int) and not isinstance(value, bool)
    if not ok:
        kind = "an integer" if integer else "a number"
        bound = f"> {minimum:g}" if strict else f">= {minimum:g}"
        bad(key, f"{key} must be {kind} {bound}, got {value!r}", "")
        return None
    return int(value) if integer else number


def _design_grains(raw: Mapping, bad) -> tuple[float, ...]:
    grains = raw.get("grain_diameters_mm")
    values = [finite_number(g) for g in grains] if isinstance(grains, list | tuple) else None
    if not values or any(v is None or not GRAIN_MM_BOUNDS[0] <= v <= 20.0 for v in values):
        bad(
            "grain_diameters_mm",
            f"grain diameters must be a list of sizes in mm (0.001-20), got {grains!r}",
            "e.g. [0.33, 0.75, 1.2]",
        )
        values = []
    return tuple(sorted({grain_key(v) for v in values}))


def _design_planes(raw: Mapping, bad) -> tuple:
    planes = []
    for i, plane in enumerate(raw.get("planes") or []):
        d = finite_number(plane.get("nail_diameter_mm")) if isinstance(plane, Mapping) else None
        s = finite_number(plane.get("nail_spacing_mm")) if isinstance(plane, Mapping) else None
        if d is None or s is None or not 0 < d < s:
            bad(
                "planes",
                f"plane {i + 1}: need 0 < nail_diameter_mm < nail_spacing_mm, got {plane!r}",
                "give each plane as {nail_diameter_mm: 2, nail_spacing_mm: 7.07}",
            )
        else:
            planes.append((d, s))
    return tuple(sorted(set(planes), key=lambda p: (-p[1], p[0])))


def _runs_by_grain(raw: Mapping, grains_mm, bad) -> tuple:
    by_grain = []
    for entry in raw.get("runs_by_grain") or []:
        g = finite_number(entry.get("grain_diameter_mm")) if isinstance(entry, Mapping) else None
        r = entry.get("runs") if isinstance(entry, Mapping) else None
        if g is None or not any(same_grain(g, v) for v in grains_mm):
            bad("runs_by_grain", f"{entry!r} names no grain size of the design", "")
        elif not (isinstance(r, int) and not isinstance(r, bool) and r >= 1):
            bad("runs_by_grain", f"runs must be an integer >= 1, got {r!r}", "")
        else:
            by_grain.append((g, r))
    return tuple(by_grain)


def _design_setup(raw: Mapping, setup: Mapping, bad) -> tuple[dict, list]:
    """The bench parameters the scenario overrides, and its h0/d range."""
    h0 = raw.get("h0_over_d", [setup["h0_over_d_min"], setup["h0_over_d_max"]])
    h0v = [finite_number(v) for v in h0] if isinstance(h0, list | tuple) else []
    if len(h0v) != 2 or None in h0v or not 0 < h0v[0] <= h0v[1]:
        bad("h0_over_d", f"h0_over_d must be [min, max] with 0 < min <= max, got {h0!r}", "")
        h0v = [setup["h0_over_d_min"], setup["h0_over_d_max"]]
    setup = dict(setup)
    for key, bench_key in SETUP_KEYS.items():
        if key in raw:
            value = _positive(raw, key, bad, strict=key != "packing_fraction_sd")
            if value is not None:
                setup[bench_key] = value
    if not 1.0 <= setup["max_angle_deg"] <= 89.0:
        bad("max_tilt_deg", f"the tilt limit must be 1-89 deg, got {setup['max_angle_deg']}", "")
    return setup, h0v


def _check_questions(raw: Mapping, bad) -> None:
    """The targets and the checked answer's settings."""
    for key in ("target_slope_sd", "target_theta1_sd_deg"):
        if raw.get(key) is not None:
            _positive(raw, key, bad)
    if raw.get("check_replicates") is not None:
        _positive(raw, "check_replicates", bad, integer=True, strict=False)
    check_runs = raw.get("check_runs") or []
    if not isinstance(check_runs, list | tuple) or not all(
        isinstance(n, int) and not isinstance(n, bool) and n >= 1 for n in check_runs
    ):
        bad("check_runs", f"check_runs must be a list of integers >= 1, got {check_runs!r}", "")


def _design_priors(raw: Mapping, joint: Mapping | None, bad) -> Priors | None:
    base = None if joint is None else priors_from_fitted(joint, where="results/priors.json")
    given = raw.get("priors", "results")
    if given == "results":
        if base is None:
            bad(
                "priors",
                "the priors are to come from the fitted results, and there are none",
                "build results/priors.json first (make paper), or give the priors directly",
            )
        return base
    if isinstance(given, Mapping):
        return _direct_priors(given, base, bad)
    bad("priors", f"priors must be 'results' or a mapping, got {given!r}", "")
    return None


def check_design(
    raw: Mapping,
    setup: Mapping,
    joint: Mapping | None,
    where: str = "design",
    labels: Mapping | None = None,
) -> Design:
    """The ``Design`` of one scenario; raises one InputError naming every problem.

    raw: the scenario (see ``SCENARIO_KEYS``; config/README.md documents each key); setup: the
    virtual bench's parameters the design starts from (bench.DEFAULTS or a calibration's
    defaults); joint: results/priors.json as a dict (None when absent), the source of the
    priors when ``priors`` is ``results`` or leaves a value out.
    """
    labels = labels or {}
    problems: list[Problem] = []

    def bad(key, message, fix):
        problems.append(Problem(f"{where}: {labels.get(key, key)}", message, fix))

    for key in raw:
        if key not in SCENARIO_KEYS:
            bad(key, f"unknown key {key!r}", f"known keys: {', '.join(SCENARIO_KEYS)}")
    grains_mm = _design_grains(raw, bad)
    planes = _design_planes(raw, bad)
    runs = _positive(raw, "runs_per_dataset", bad, integer=True)
    by_grain = _runs_by_grain(raw, grains_mm, bad)
    setup, h0v = _design_setup(raw, setup, bad)
    _check_questions(raw, bad)
    priors = _design_priors(raw, joint, bad)
    if problems:
        raise InputError(problems, title="invalid design")
    design = Design(
        grains_mm=grains_mm,
        planes=planes,
        runs_per_dataset=runs,
        h0_over_d=(h0v[0], h0v[1]),
        setup=setup,
        priors=priors,
        runs_by_grain=by_grain,
        law=str(setup.get("law", "hyperbolic")),
        description=str(raw.get("description", "")),
        source=where,
    )
    return replace(design, skipped=tuple(unmeasurable_planes(design)))
