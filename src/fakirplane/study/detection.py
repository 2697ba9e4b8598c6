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


def matched_table(detected: pd.DataFrame, truth: pd.DataFrame) -> pd.DataFrame:
    """Every true and detected avalanche of a set of runs, side by side (``run`` in both):
    columns run, matched, missed, false, the true and detected onset angle and mass, the mass
    sd and the flags."""
    rows = []
    for run in sorted(set(truth["run"]) | set(detected["run"])):
        det = detected[detected["run"] == run].reset_index(drop=True)
        tru = truth[truth["run"] == run].reset_index(drop=True)
        pairs, extra, missed = match_events(det, tru)
        for i, j in pairs:
            rows.append(
                {
                    "run": run,
                    "status": "matched",
                    "true_angle_deg": tru["onset_angle_deg"][j],
                    "angle_deg": det["onset_angle_deg"][i],
                    "true_mass_g": tru["mass_g"][j],
                    "mass_g": det["mass_g"][i],
                    "mass_sd_g": det["mass_sd_g"][i],
                    "flags": det["flags"][i],
                }
            )
        for i in extra:
            rows.append(
                {
                    "run": run,
                    "status": "false",
                    "angle_deg": det["onset_angle_deg"][i],
                    "mass_g": det["mass_g"][i],
                    "flags": det["flags"][i],
                }
            )
        for j in missed:
            rows.append(
                {
                    "run": run,
                    "status": "missed",
                    "true_angle_deg": tru["onset_angle_deg"][j],
                    "true_mass_g": tru["mass_g"][j],
                }
            )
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
