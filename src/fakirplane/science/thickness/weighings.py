"""Layer thickness from the weighings of each run, and the closure of each run's mass budget.

Mass balance
============

Per run with a residual, closure = (sum of avalanche masses + residual - poured) / poured;
negative means mass lost (spill), positive gained (a mis-weighing). ``mass_balance`` grades it
``ok`` (|closure| <= warn_fraction, default 0.01), ``warning`` (<= error_fraction, default 0.05)
or ``error``; a run without residual is ``no_residual``.

Thickness inference
===================

The layer thickness follows from the mass M on the plane, h = M / (rho phi L l) (M in g -> kg,
L l in mm^2 -> m^2, h in mm); for glass (2500 kg/m^3), phi = 0.6 and a 300 mm x 180 mm plane,
rho phi L l = 81 kg/m, so 81 g on the plane is a 1 mm layer. Avalanche k of a run gives a point
of the starting curve, (theta_k, h before it), and one of the stopping curve, (theta_k, h after
it).

Which end the masses are counted from matters, because grains spilled beside the collecting box
are missing from the recorded outflows:

* *Upward from the residual* (used when the run has a ``residual`` row): the mass on the plane
  after avalanche k is the residual plus the outflows of the later avalanches,
  M_k = R + sum_{j>k} m_j. Uncorrected, a spill fraction s of the outflow biases M_k by at most
  s * sum_{j>k} m_j: nothing for the last (thinnest) layer, most for the first (thickest), and
  never more than the fraction s of M_k. The relative error is smallest where h is smallest,
  which is where the bottom law is most sensitive to h.
* *Downward from the pour* (used only without a residual): M_k = P - sum_{j<=k} m_j. Every
  spill loss accumulates, so the error s * sum_{j<=k} m_j grows towards the thin end, where it is
  a large fraction of a small M_k.

Residual-upward inference therefore puts the unavoidable loss where it hurts least, and the
closure check (``mass_balance``) measures how much was lost: closure * poured is the mass missing
from the budget.

Spill correction.  With a residual, the missing mass is spread over the run's outflows in
proportion to their weighed masses, m_j' = c m_j with c = (poured - residual) / sum(m): the
corrected outflows and the residual then add up to the pour exactly.  A spill of a similar
fraction of every outflow (as beside a collecting box) is removed on average; what remains is
the spread of the spill fraction between avalanches, a fraction of its mean.  The mass on the
plane after avalanche k becomes M_k = R + c sum_{j>k} m_j = R (1 - w_k) + P w_k with
w_k = sum_{j>k} m_j / sum(m): it interpolates between the two weighings that are not touched by
the spill, the residual and the pour.  A run without residual cannot be corrected (its closure is
unknown) and is counted down from the pour as before.

Uncertainty ``h_sd_mm``: each weighing is quantised by the balance, an error of standard
deviation q = resolution / sqrt(12), and propagated linearly: counted down from the pour, the
pour and the earlier avalanches add in quadrature; with a residual (corrected as above),
var(M_k) = q^2 [(1 - w_k)^2 + w_k^2 + c^2 (n_later (1 - w_k)^2 + n_earlier w_k^2)], from the
residual, the pour, the n_later outflows after k and the n_earlier others.  The packing-fraction
uncertainty adds a relative error packing_fraction_sd / packing_fraction in quadrature, so
``h_sd_mm`` is the whole sd of one point.  The packing-fraction part is not independent between
points: it is a property of the poured layer, shared by every point of a run.  The column
``h_rel_sd_run`` carries it (the relative sd every h of the run shares), so that the covariance
of two points i, j of one run is h_rel_sd_run^2 h_i h_j, and points of different runs are
independent (the balance part, which also links points that share weighings, is a hundred times
smaller and is treated as independent); the fits use it for the run-level term of their
intervals (``science.curves.fits``).  ``h_over_d`` = h / d_g, and ``h_over_d_sd`` = h_sd_mm / d_g
(d_g is the scale, not a measured quantity with an error here).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
import pandas as pd

from ...contracts import POINTS, QC_MASS_BALANCE, RAW_EVENTS
from ...domain import EVENTS_FILE, mm_per_g
from ...errors import Problem

if TYPE_CHECKING:
    from ...io.logs import Dataset


def _run_rows(events: pd.DataFrame):
    """(run, row positions) of each run: runs in file order of their first row, rows in file
    order within a run."""
    codes, runs = pd.factorize(events["run"], sort=False)
    order = np.argsort(codes, kind="stable")
    bounds = np.searchsorted(codes[order], np.arange(len(runs) + 1))
    return [(run, order[bounds[r] : bounds[r + 1]]) for r, run in enumerate(runs)]


def mass_balance(ds: Dataset, warn_fraction: float = 0.01, error_fraction: float = 0.05):
    """Closure of each run's mass budget: the QC table (``contracts.QC``).

    closure_fraction = (outflow + residual - poured) / poured, where outflow is the sum of the
    avalanche masses. Status: ``ok`` if |closure| <= warn_fraction, ``warning`` up to
    error_fraction, ``error`` beyond, ``no_residual`` if the run has no residual row (closure
    NaN). Negative closure is mass lost (spill), positive is mass gained (a mis-weighing).
    """
    if not 0 <= warn_fraction <= error_fraction:
        raise ValueError("need 0 <= warn_fraction <= error_fraction")
    rows = []
    event = ds.events["event"].to_numpy()
    mass_g = ds.events["mass_g"].to_numpy(float)
    for run, idx in _run_rows(ds.events):
        kinds, masses = event[idx], mass_g[idx]
        poured = float(masses[kinds == "pour"][0])
        # pandas' sum of the avalanche masses (the same bits as before the arrays)
        outflow = float(pd.Series(masses[kinds == "avalanche"]).sum())
        res = masses[kinds == "residual"]
        if res.size == 0:
            residual, closure, status = math.nan, math.nan, "no_residual"
            message = (
                "no residual weighed: closure not checked; thickness counted down from "
                "the pour, so any spill loss biases the thin layers"
            )
        else:
            residual = float(res[0])
            closure = (outflow + residual - poured) / poured
            size = abs(closure)
            status = (
                "ok"
                if size <= warn_fraction
                else ("warning" if size <= error_fraction else "error")
            )
            sense = "lost" if closure < 0 else "gained"
            limit = {
                "ok": f"within {warn_fraction:.3g}",
                "warning": f"above the warning level {warn_fraction:.3g}",
                "error": f"above the error limit {error_fraction:.3g}",
            }[status]
            message = (
                f"outflow + residual = {outflow + residual:.6g} g vs {poured:.6g} g poured: "
                f"{100 * size:.3g}% {sense} ({limit}); thickness counted up from the "
                "residual"
            )
        rows.append((ds.id, run, poured, outflow, residual, closure, status, message))
    return pd.DataFrame(rows, columns=list(QC_MASS_BALANCE))


def mass_balance_problems(ds: Dataset, qc: pd.DataFrame) -> list[Problem]:
    """The ``error`` rows of a QC table as Problems (for a script to raise InputError)."""
    path = str(ds.events_path or ds.folder / EVENTS_FILE)
    return [
        Problem(
            path,
            f"run {row.run}: {row.message}",
            "check the weighings of this run, or exclude the dataset; raise the error "
            "limit in config only if the loss is understood",
            column="mass_g",
        )
        for row in qc.itertuples()
        if row.status == "error"
    ]


def _plane_mass_g(masses_g: np.ndarray, has_residual: bool, poured_g: float, residual_g: float):
    """Mass on the plane before and after each avalanche, and the variance of each in units of
    one weighing's variance (module doc: the spill correction and its propagation)."""
    n = len(masses_g)
    if not has_residual:
        cum = np.cumsum(masses_g)
        after = poured_g - cum
        before = after + masses_g
        n_before = 1 + np.arange(n)
        return before, after, n_before.astype(float), (n_before + 1).astype(float)
    total = float(masses_g.sum())
    # Corrected outflows close the budget; nothing to spread over when nothing was weighed out.
    c = (poured_g - residual_g) / total if total > 0 else 1.0
    # Outflows after avalanche k (reverse cumulative sum, excluding k itself).
    later = np.concatenate([np.cumsum(masses_g[::-1])[::-1][1:], [0.0]])

    def mass_and_weighings(later_g: np.ndarray, n_later: np.ndarray):
        w = later_g / total if total > 0 else np.zeros_like(later_g)
        mass = residual_g + c * later_g
        var = (1 - w) ** 2 + w**2 + c**2 * (n_later * (1 - w) ** 2 + (n - n_later) * w**2)
        return mass, var

    k = np.arange(1, n + 1)
    after, var_after = mass_and_weighings(later, (n - k).astype(float))
    before, var_before = mass_and_weighings(later + masses_g, (n - k + 1).astype(float))
    return before, after, var_before, var_after


def packing_rel_sd(metadata) -> float:
    """The relative sd of the packing fraction a dataset.yaml states, sd_phi / phi; NaN where it
    states none (the likelihood then estimates it)."""
    sd = metadata.get("packing_fraction_sd")
    return math.nan if sd is None else float(sd) / float(metadata["packing_fraction"])


def thickness_points(ds: Dataset, rel_sd_run: float | None = None) -> pd.DataFrame:
    """The points table: for each avalanche a ``start`` and a ``stop`` point (see module doc).

    Columns of ``contracts.POINTS``, then the extra columns of avalanches.csv, one start and one
    stop row per avalanche, ordered by run (file order), avalanche, start before stop.
    ``rel_sd_run``: the relative packing sd to use (an estimate), where the log states none;
    without either, ``h_rel_sd_run`` is NaN and ``h_sd_mm`` holds the balance's part alone.
    """
    m = ds.metadata
    per_g = mm_per_g(m)
    quantum_g = m["balance_resolution_g"] / math.sqrt(12.0)
    rel_phi = packing_rel_sd(m)
    if not math.isfinite(rel_phi) and rel_sd_run is not None:
        rel_phi = float(rel_sd_run)
    d_g = m["grain_diameter_mm"]
    events = ds.events
    extras = [c for c in events.columns if c not in RAW_EVENTS.columns]
    event = events["event"].to_numpy()
    mass_g = events["mass_g"].to_numpy(float)
    # Arrays, not a frame per run: the same arithmetic run by run (so the same bits), one
    # frame at the end.  Runs in file order of their first row, rows in file order within.
    rows, run_of, k_of, h_of, var_of = [], [], [], [], []
    for run, idx in _run_rows(events):
        kinds = event[idx]
        aval = idx[kinds == "avalanche"]
        if aval.size == 0:
            continue
        res = mass_g[idx[kinds == "residual"]]
        poured = float(mass_g[idx[kinds == "pour"]][0])
        before, after, var_before, var_after = _plane_mass_g(
            mass_g[aval], res.size > 0, poured, float(res[0]) if res.size else math.nan
        )
        # start and stop of each avalanche side by side: start before stop, by avalanche
        rows.append(np.repeat(aval, 2))
        run_of.append(np.full(2 * aval.size, run))
        k_of.append(np.repeat(np.arange(1, aval.size + 1), 2))
        h_of.append(np.column_stack([before, after]).ravel())
        var_of.append(np.column_stack([var_before, var_after]).ravel())
    if not rows:
        return pd.DataFrame(columns=[*POINTS.columns, *extras])
    rows = np.concatenate(rows)
    h = np.concatenate(h_of) * per_g
    h_sd = quantum_g * np.sqrt(np.concatenate(var_of)) * per_g
    if math.isfinite(rel_phi):
        h_sd = np.hypot(h_sd, rel_phi * h)
    points = pd.DataFrame(
        {
            "dataset": ds.id,
            "run": np.concatenate(run_of).astype("int64"),
            "avalanche": np.concatenate(k_of).astype("int64"),
            "curve": np.tile(np.array(["start", "stop"], dtype=object), rows.size // 2),
            "angle_deg": events["angle_deg"].to_numpy(float)[rows],
            "h_mm": h,
            "h_sd_mm": h_sd,
            "h_over_d": h / d_g,
            "h_over_d_sd": h_sd / d_g,
            "h_rel_sd_run": rel_phi,
            "outlier_probability": math.nan,  # the likelihood's, once fitted
        }
    )
    for name in extras:
        points[name] = events[name].to_numpy()[rows]
    return points[[*POINTS.columns, *extras]]
