"""The Cramer-Rao bound of the collapse slope: the Fisher information of a replicate's points
under the bench's noise model (see the package docstring for its approximations)."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from ..domain import forest_abscissa


def _fakir_x(params: dict) -> float:
    return forest_abscissa(
        params.get("nail_diameter_mm"), params.get("nail_spacing_mm"), params["grain_diameter_mm"]
    )


def _model_angle(h, theta1_inf_deg, theta2_deg, log_lambda, slope, x, law_name):
    from ..science import law

    # an array, so that numpy computes it as it always has (the bound's last bits)
    theta1 = law.theta1_on_plane_deg(np.asarray(theta1_inf_deg, dtype=float), slope * x)
    return law.theta_from_h(h, theta1, theta2_deg, math.exp(log_lambda), law_name)


# Central-difference steps: degrees, log lambda, slope; thickness steps are relative.
_STEPS = (1e-4, 1e-5, 1e-5)
_H_REL_STEP = 1e-6


def slope_fisher_information(truth: dict, bench_truths: dict) -> tuple[np.ndarray, list[str]]:
    """Fisher matrix of one replicate's angles under the bench's noise model (module doc).

    Parameters (in order of the returned names): theta1_inf_deg, theta2_deg, log_lambda_mm per
    (grain size, curve), then collapse_slope.  Computed numerically from the true curves and
    the true thickness of every point (``bench_truths``: truth dicts of bench.simulate_dataset).
    """
    from .. import bench

    slope = float(truth["collapse_slope"])
    keys = sorted(
        {
            (float(t["parameters"]["grain_diameter_mm"]), curve)
            for t in bench_truths.values()
            for curve in bench.CURVES
        }
    )
    index = {k: i for i, k in enumerate(keys)}
    n_par = 3 * len(keys) + 1
    names = [
        f"{name}[d_g={d:g},{curve}]"
        for d, curve in keys
        for name in ("theta1_inf_deg", "theta2_deg", "log_lambda_mm")
    ] + ["collapse_slope"]
    fisher = np.zeros((n_par, n_par))
    for did in sorted(bench_truths):
        bt = bench_truths[did]
        p = bt["parameters"]
        law_name = bt["law"]
        x = _fakir_x(p)
        jac_parts, g_parts, var_parts, run_parts = [], [], [], []
        for curve, h, runs, var in bench_points(bt):
            c = bt["curves"][curve]
            base = [c["theta1_inf_deg"], c["theta2_deg"], math.log(c["lambda_mm"]), slope]
            jac = np.zeros((h.size, n_par))
            gi = index[(float(p["grain_diameter_mm"]), curve)]
            columns = [3 * gi, 3 * gi + 1, 3 * gi + 2, n_par - 1]
            steps = (_STEPS[0], _STEPS[0], _STEPS[1], _STEPS[2])
            for k, (col, step) in enumerate(zip(columns, steps, strict=True)):
                if col == n_par - 1 and x == 0.0:
                    continue  # the slope does not enter a plane without nails
                up, down = list(base), list(base)
                up[k] += step
                down[k] -= step
                jac[:, col] = (
                    _model_angle(h, *up, x, law_name) - _model_angle(h, *down, x, law_name)
                ) / (2 * step)
            dh = _H_REL_STEP * h
            dtheta_dh = (
                _model_angle(h + dh, *base, x, law_name) - _model_angle(h - dh, *base, x, law_name)
            ) / (2 * dh)
            jac_parts.append(jac)
            g_parts.append(dtheta_dh * h)  # angle shift per unit relative thickness error
            var_parts.append(var)
            run_parts.append(runs)
        fisher += run_information(
            np.vstack(jac_parts),
            np.concatenate(g_parts),
            np.concatenate(var_parts),
            np.concatenate(run_parts),
            float(p["packing_fraction_sd"]) / float(p["packing_fraction"]),
        )
    return fisher, names


def bench_points(bench_truth: dict) -> list[tuple[str, np.ndarray, np.ndarray, np.ndarray]]:
    """The exactly observed points of one simulated dataset, per curve: (curve, true thickness
    in mm, run, variance of the angle residual in deg^2).

    Start points are the thickness before each avalanche, stop points the thickness after it; a
    drained layer (h = 0) is a censored point and is left out.  The residual's variance is the
    curve's scatter (trigger_sd_deg or stop_sd_deg) squared plus the angle reading's
    angle_resolution_deg^2 / 12.
    """
    p = bench_truth["parameters"]
    reading = float(p["angle_resolution_deg"]) ** 2 / 12.0
    sd2 = {
        "start": float(p["trigger_sd_deg"]) ** 2 + reading,
        "stop": float(p["stop_sd_deg"]) ** 2 + reading,
    }
    av = bench_truth["avalanches"]
    table = pd.DataFrame(av["rows"], columns=av["columns"])
    out = []
    for curve, column in (("start", "h_before_mm"), ("stop", "h_after_mm")):
        h = table[column].to_numpy(float)
        keep = np.isfinite(h) & (h > 0)
        out.append((curve, h[keep], table["run"].to_numpy()[keep], np.full(keep.sum(), sd2[curve])))
    return out


def run_information(jac, g, var, runs, rel_sd: float) -> np.ndarray:
    """Fisher information of points whose runs each share one packing-fraction error.

    jac: d(model angle)/d(parameters) per point; g: the angle shift per unit relative thickness
    error, h d(theta)/dh; var: each point's own residual variance; runs: each point's run;
    rel_sd: packing_fraction_sd / packing_fraction.  A run's covariance is D + rel_sd^2 g g^T
    (D diagonal), inverted by Sherman-Morrison:
    J^T C^-1 J = J^T D^-1 J - r^2 (J^T D^-1 g)(J^T D^-1 g)^T / (1 + r^2 g^T D^-1 g).
    """
    jac, g, var, runs = (np.asarray(a) for a in (jac, g, var, runs))
    fisher = np.zeros((jac.shape[1], jac.shape[1]))
    for run in np.unique(runs):
        sel = runs == run
        j, gr, w = jac[sel], g[sel], 1.0 / var[sel]
        jw = j.T * w
        u = jw @ gr
        fisher += jw @ j - rel_sd**2 * np.outer(u, u) / (1.0 + rel_sd**2 * float(gr @ (w * gr)))
    return fisher


def slope_crlb_sd(truth: dict, bench_truths: dict) -> float:
    """Cramer-Rao bound (as an sd) of the collapse slope of one replicate; NaN if singular."""
    fisher, _ = slope_fisher_information(truth, bench_truths)
    unit = np.zeros(fisher.shape[0])
    unit[-1] = 1.0
    try:
        var = float(np.linalg.solve(fisher, unit)[-1])
    except np.linalg.LinAlgError:
        return math.nan
    return math.sqrt(var) if var > 0 else math.nan
