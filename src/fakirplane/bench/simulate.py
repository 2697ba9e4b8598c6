"""The simulated procedure: pour, slow tilt, avalanches and weighings, run by run."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from .. import __version__
from ..errors import InputError, Problem
from ..io.events import decimals
from ..science.law import h_from_theta, theta_from_h
from .params import (
    CONTAMINATION_COLUMNS,
    DEFAULT_DESCRIPTION,
    DEFAULTS,
    EVENT_COLUMNS,
    GENERATOR,
    LATER_OPTIONS,
    TRUTH_AVALANCHE_COLUMNS,
    dataset_id,
    plane_text,
    resolve_params,
)


def _quantise(value: float, resolution: float) -> float:
    """Reading of an instrument of the given resolution, rounded to its printed decimals."""
    return round(round(value / resolution) * resolution, decimals(resolution))


def _h_stop(theta_deg: float, curve: dict, law: str) -> float:
    """Thickness left at rest at angle theta: +inf below theta1 (nothing flows), 0 above theta2."""
    if theta_deg <= curve["theta1_deg"]:
        return math.inf
    if theta_deg >= curve["theta2_deg"]:
        return 0.0
    return float(
        h_from_theta(theta_deg, curve["theta1_deg"], curve["theta2_deg"], curve["lambda_mm"], law)
    )


def _theta_start(h_mm: float, curve: dict, law: str) -> float:
    return float(
        theta_from_h(h_mm, curve["theta1_deg"], curve["theta2_deg"], curve["lambda_mm"], law)
    )


def _trigger_noise(p: dict, rng):
    """A draw of the trigger scatter (deg): normal, or Student's t scaled to the same sd."""
    sd = p["trigger_sd_deg"]
    if p["trigger_noise"] == "normal":
        return lambda: sd * rng.standard_normal()
    dof = float(p["trigger_dof"])
    scale = sd * math.sqrt((dof - 2.0) / dof)
    return lambda: scale * rng.standard_t(dof)


def _stop_noise(p: dict, rng, stop: dict, law: str):
    """A draw of the stop scatter (deg) at an angle, for a layer of thickness h: normal, or
    ("conditioned" release) normal given that the layer is released, theta + eps above the stop
    curve at h (by the inverse normal CDF; impossible releases, beyond 8 sd, stay unreleased)."""
    sd = p["stop_sd_deg"]
    if p["release"] == "tilt_on":
        return lambda angle, h: sd * rng.standard_normal()
    from scipy import special

    def draw(angle, h):
        lo = (_theta_start(h, stop, law) - angle) / sd
        if lo > 8.0:
            return sd * lo  # exactly on the stop curve at h: not released
        u = float(rng.random())
        low = special.ndtr(lo)
        return sd * float(special.ndtri(low + u * (1.0 - low)))

    return draw


def _contamination(p: dict, rng):
    """A draw of one avalanche's contamination: (early offset in deg, the fraction of the layer
    an outlying release leaves on the plane, or None for a regular release).  An outlying
    point (share outlier_share) is let out early by an exponential amount of mean
    early_trigger_mean_deg and drains completely or loses only its cap; otherwise an early
    trigger (share early_trigger_share) moves the trigger down by such an amount.  Nothing is
    drawn for a share of 0, so that logs without contamination keep their bytes."""
    early, outlier = p["early_trigger_share"], p["outlier_share"]
    mean_deg = p["early_trigger_mean_deg"]
    kept = 0.0 if p["outlier_kind"] == "drained" else 1.0 - p["outlier_cap_fraction"]

    def draw():
        if outlier > 0 and rng.random() < outlier:
            return float(rng.exponential(mean_deg)), kept
        if early > 0 and rng.random() < early:
            return float(rng.exponential(mean_deg)), None
        return 0.0, None

    return draw


def simulate_dataset(params: dict, seed: int) -> tuple[dict, pd.DataFrame, dict]:
    """Simulate one dataset: returns (metadata, events, truth).

    metadata: the dataset.yaml content (ordered dict of plain values); events: the avalanches.csv
    rows (run, event, angle_deg, mass_g) as recorded, i.e. quantised; truth: the true curves, the
    true packing fraction of each run and the true thickness before/after every avalanche.
    """
    p = resolve_params(params)
    seed = _checked_seed(seed)
    # One generator for the whole dataset, drawn from in the order of the procedure: the bytes
    # written for a seed depend on that order.
    rng = np.random.default_rng(seed)
    trigger_noise = _trigger_noise(p, rng)
    stop_noise = _stop_noise(p, rng, p["curves"]["stop"], p["law"])
    noise = (trigger_noise, stop_noise, _contamination(p, rng))

    rows: list[tuple] = []
    runs_truth: list[dict] = []
    avalanches: list[list] = []  # one row per avalanche, columns TRUTH_AVALANCHE_COLUMNS
    contaminated: list[list] = []  # one row per contaminated avalanche, CONTAMINATION_COLUMNS
    for run in range(1, p["n_runs"] + 1):
        runs_truth.append(_simulate_run(run, p, rng, noise, rows, avalanches, contaminated))

    events = pd.DataFrame(rows, columns=EVENT_COLUMNS)
    events["run"] = events["run"].astype(int)
    metadata = _metadata(p, seed)
    truth = _truth(p, seed, runs_truth, avalanches)
    if p["early_trigger_share"] > 0 or p["outlier_share"] > 0:
        truth["contamination"] = {"columns": list(CONTAMINATION_COLUMNS), "rows": contaminated}
    return metadata, events, truth


def _checked_seed(seed) -> int:
    """The seed as a plain int; refused unless a non-negative integer (a bool is not one)."""
    if not (isinstance(seed, (int, np.integer)) and not isinstance(seed, bool) and seed >= 0):
        raise InputError([Problem("bench seed", f"seed must be an integer >= 0, got {seed!r}")])
    return int(seed)


def _simulate_run(run: int, p: dict, rng, noise, rows, avalanches, contaminated) -> dict:
    """One run: pour a layer, tilt until it drains or the tilt limit, weigh what flowed.

    ``noise``: the trigger, stop and contamination draws.  Appends the run's recorded events to
    ``rows``, its avalanches' true values to ``avalanches`` and its contaminated avalanches to
    ``contaminated``; returns the run's truth (packing fraction, poured mass, thicknesses).
    Draws, in order: the packing fraction, the initial thickness, then per avalanche the
    contamination (when a share is set), the trigger, the stop scatter or scatters and the spilled
    fraction.
    """
    law = p["law"]
    start, stop = p["curves"]["start"], p["curves"]["stop"]
    d_mm = p["grain_diameter_mm"]
    area_mm2 = p["plane_length_mm"] * p["plane_width_mm"]
    density_g_mm3 = p["grain_density_kg_m3"] * 1e-6
    res_a, res_m = p["angle_resolution_deg"], p["balance_resolution_g"]
    max_angle = p["max_angle_deg"]
    h_min = p["min_h_over_d"] * d_mm

    phi = float(p["packing_fraction"] + p["packing_fraction_sd"] * rng.standard_normal())
    g_per_mm = density_g_mm3 * phi * area_mm2  # mass of a 1 mm layer in this run
    # Stratified initial thicknesses: every run its own slice of [min, max], so the runs span
    # the whole range whatever the seed.
    u = (run - 1 + rng.random()) / p["n_runs"]
    h0_target = d_mm * (p["h0_over_d_min"] + u * (p["h0_over_d_max"] - p["h0_over_d_min"]))
    # The experimenter pours the mass a nominal packing would need; the true layer differs.
    poured_g = h0_target * density_g_mm3 * p["packing_fraction"] * area_mm2
    h = poured_g / g_per_mm
    rows.append((run, "pour", 0.0, _quantise(poured_g, res_m)))
    angle = 0.0
    n_avalanches = 0
    while h >= h_min:
        angle, h_after, kind = _tilt_to_avalanche(
            h, angle, start, stop, law, res_a, max_angle, noise
        )
        if h_after is None:
            break  # the layer held up to the tilt limit: a censored run
        flowed_g = (h - h_after) * g_per_mm
        spill = (
            p["spill_fraction_min"]
            + (p["spill_fraction_max"] - p["spill_fraction_min"]) * rng.random()
        )
        collected_g = flowed_g * (1.0 - spill)
        n_avalanches += 1
        recorded_angle = _quantise(angle, res_a)
        rows.append((run, "avalanche", recorded_angle, _quantise(collected_g, res_m)))
        avalanches.append(
            [
                run,
                n_avalanches,
                angle,
                recorded_angle,
                h,
                h_after,
                flowed_g,
                flowed_g - collected_g,
                collected_g,
            ]
        )
        if kind:
            contaminated.append([run, n_avalanches, kind])
        h = h_after
    residual_g = h * g_per_mm
    if p["weigh_residual"]:
        # Weighed once the tilt has ended: the row carries the angle the tilt reached, the
        # maximum tilt when the layer still held there (a censored run), the last avalanche's
        # angle when it had drained below min_h_over_d grains first.
        rows.append((run, "residual", _quantise(angle, res_a), _quantise(residual_g, res_m)))
    return {
        "run": run,
        "packing_fraction": phi,
        "poured_g": poured_g,
        "h0_mm": poured_g / g_per_mm,
        "residual_g": residual_g,
        "h_residual_mm": h,
    }


def _tilt_to_avalanche(
    h_mm, angle_deg, start, stop, law, step_deg, max_angle_deg, noise
) -> tuple[float, float | None, str]:
    """Tilt on from ``angle_deg`` until the layer of thickness ``h_mm`` avalanches.

    The layer starts at its scattered trigger angle, less an early trigger's offset (never
    below the angle already reached); a stop draw that would leave it as thick as before does
    not release it, and the tilt goes on by one reading; an outlying release leaves the
    contamination's fraction of the layer whatever the angle.  Returns (avalanche angle,
    thickness left, >= 0, the contamination: "", "early_trigger" or "outlier"), or
    (max_angle_deg, None, "") when the tilt limit is passed first.
    """
    trigger_noise, stop_noise, contamination = noise
    early_deg, kept = contamination()
    trigger = _theta_start(h_mm, start, law) + trigger_noise() - early_deg
    angle_deg = max(angle_deg, trigger)
    if kept is not None and angle_deg <= max_angle_deg:
        return angle_deg, kept * h_mm, "outlier"
    kind = "early_trigger" if early_deg > 0 else ""
    h_after = math.nan
    while angle_deg <= max_angle_deg:
        h_after = _h_stop(angle_deg + stop_noise(angle_deg, h_mm), stop, law)
        if h_after < h_mm:
            break
        angle_deg += step_deg  # not released by this perturbation: tilt on
    if angle_deg > max_angle_deg:
        return max_angle_deg, None, ""
    return angle_deg, max(h_after, 0.0), kind


def _truth(p: dict, seed: int, runs_truth: list[dict], avalanches: list[list]) -> dict:
    """The truth.json content: the true values the bench used, never read by the analysis."""
    return {
        "dataset_id": p["dataset_id"] or dataset_id(p),
        "note": "True values used by the virtual bench; the analysis never reads this file.",
        "generator": GENERATOR,
        "generator_version": __version__,
        "seed": seed,
        "law": p["law"],
        "curves": p["curves"],
        "packing_fraction_nominal": p["packing_fraction"],
        "parameters": {
            k: p[k]
            for k in DEFAULTS
            if k not in ("start", "stop", "description", "dataset_id")
            and (k not in LATER_OPTIONS or p[k] != DEFAULTS[k])
        },
        "runs": runs_truth,
        "avalanches": {"columns": list(TRUTH_AVALANCHE_COLUMNS), "rows": avalanches},
    }


def _metadata(p: dict, seed: int) -> dict:
    fields = dict(p)
    fields["plane"] = plane_text(p)
    template = p["description"] or DEFAULT_DESCRIPTION
    try:
        description = template.format(**fields)
    except (KeyError, IndexError, ValueError) as error:
        raise InputError(
            [Problem("bench parameters", f"bad description template: {error}", key="description")]
        ) from None
    if "synthetic" not in description.lower():
        description = "Synthetic data. " + description
    metadata = {
        "description": description,
        "material": p["material"],
        "grain_diameter_mm": p["grain_diameter_mm"],
        "grain_diameter_sd_mm": p["grain_diameter_sd_mm"],
        "grain_density_kg_m3": p["grain_density_kg_m3"],
        "packing_fraction": p["packing_fraction"],
        "packing_fraction_sd": p["packing_fraction_sd"],
        "plane_length_mm": p["plane_length_mm"],
        "plane_width_mm": p["plane_width_mm"],
        "nail_diameter_mm": p["nail_diameter_mm"],
        "nail_spacing_mm": p["nail_spacing_mm"],
        "balance_resolution_g": p["balance_resolution_g"],
        "angle_resolution_deg": p["angle_resolution_deg"],
        "max_tilt_deg": p["max_angle_deg"],
        "synthetic": True,
        "generator": GENERATOR,
        "generator_version": __version__,
        "seed": seed,
    }
    if not p["state_packing_fraction_sd"]:
        del metadata["packing_fraction_sd"]
    if not p["declare_max_tilt"]:
        del metadata["max_tilt_deg"]
    return metadata
