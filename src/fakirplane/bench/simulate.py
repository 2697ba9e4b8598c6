"""The simulated procedure: pour, slow tilt, avalanches and weighings, run by run."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from .. import __version__
from ..errors import InputError, Problem
from ..science.law import h_from_theta, theta_from_h
from .params import (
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


def decimals(resolution: float) -> int:
    for n in range(10):
        scaled = resolution * 10**n
        if abs(scaled - round(scaled)) < 1e-9 * max(1.0, scaled):
            return n
    return 10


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


def simulate_dataset(params: dict, seed: int) -> tuple[dict, pd.DataFrame, dict]:
    """Simulate one dataset: returns (metadata, events, truth).

    metadata: the dataset.yaml content (ordered dict of plain values); events: the avalanches.csv
    rows (run, event, angle_deg, mass_g) as recorded, i.e. quantised; truth: the true curves, the
    true packing fraction of each run and the true thickness before/after every avalanche.
    """
    p = resolve_params(params)
    if not (isinstance(seed, (int, np.integer)) and not isinstance(seed, bool) and seed >= 0):
        raise InputError([Problem("bench seed", f"seed must be an integer >= 0, got {seed!r}")])
    seed = int(seed)
    rng = np.random.default_rng(seed)
    law = p["law"]
    start, stop = p["curves"]["start"], p["curves"]["stop"]
    d_mm = p["grain_diameter_mm"]
    area_mm2 = p["plane_length_mm"] * p["plane_width_mm"]
    density_g_mm3 = p["grain_density_kg_m3"] * 1e-6
    res_a, res_m = p["angle_resolution_deg"], p["balance_resolution_g"]
    max_angle = p["max_angle_deg"]
    h_min = p["min_h_over_d"] * d_mm
    trigger_noise = _trigger_noise(p, rng)
    stop_noise = _stop_noise(p, rng, stop, law)

    rows: list[tuple] = []
    runs_truth: list[dict] = []
    avalanches: list[list] = []  # one row per avalanche, columns TRUTH_AVALANCHE_COLUMNS
    for run in range(1, p["n_runs"] + 1):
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
            trigger = _theta_start(h, start, law) + trigger_noise()
            angle = max(angle, trigger)
            h_after = math.nan
            while angle <= max_angle:
                h_after = _h_stop(angle + stop_noise(angle, h), stop, law)
                if h_after < h:
                    break
                angle += res_a  # not released by this perturbation: tilt on
            if angle > max_angle:
                angle = max_angle
                break
            h_after = max(h_after, 0.0)
            flowed_g = (h - h_after) * g_per_mm
            spill = (
                p["spill_fraction_min"]
                + (p["spill_fraction_max"] - p["spill_fraction_min"]) * rng.random()
            )
            collected_g = flowed_g * (1.0 - spill)
            n_avalanches += 1
            k = n_avalanches
            recorded_angle = _quantise(angle, res_a)
            rows.append((run, "avalanche", recorded_angle, _quantise(collected_g, res_m)))
            avalanches.append(
                [
                    run,
                    k,
                    angle,
                    recorded_angle,
                    h,
                    h_after,
                    flowed_g,
                    flowed_g - collected_g,
                    collected_g,
                ]
            )
            h = h_after
        residual_g = h * g_per_mm
        if p["weigh_residual"]:
            # Weighed once the tilt has ended: the row carries the angle the tilt reached, the
            # maximum tilt when the layer still held there (a censored run), the last avalanche's
            # angle when it had drained below min_h_over_d grains first.
            rows.append((run, "residual", _quantise(angle, res_a), _quantise(residual_g, res_m)))
        runs_truth.append(
            {
                "run": run,
                "packing_fraction": phi,
                "poured_g": poured_g,
                "h0_mm": poured_g / g_per_mm,
                "residual_g": residual_g,
                "h_residual_mm": h,
            }
        )

    events = pd.DataFrame(rows, columns=EVENT_COLUMNS)
    events["run"] = events["run"].astype(int)
    metadata = _metadata(p, seed)
    truth = {
        "dataset_id": p["dataset_id"] or dataset_id(p),
        "note": "True values used by the virtual bench; the analysis never reads this file.",
        "generator": GENERATOR,
        "generator_version": __version__,
        "seed": seed,
        "law": law,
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
    return metadata, events, truth


def _metadata(p: dict, seed: int) -> dict:
    fields = dict(p)
    fields["plane"] = plane_text(p)
    template = p["description"] or DEFAULT_DESCRIPTION
    try:
        description = template.format(**fields)
    except (KeyError, IndexError, ValueError) as error:
        raise InputError(
            [
                Problem(
                    "bench parameters", f"bad description template: {error}", column="description"
                )
            ]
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
