"""Maximum likelihood of a series: every point of every plane of one grain size in one likelihood.

The model of a log, as the procedure makes it (raw_data/README.md):

- the thickness computed from a run's weighings is the true one times a factor shared by all
  points of that pour, h_obs = h e^(delta_r), delta_r ~ N(0, s^2) with s = sd_phi/phi: a random
  effect per run, integrated by the Laplace approximation (its joint mode with the parameters;
  the parameters' covariance is the Schur complement of the full information, so it carries the
  error all points of a pour share).  s is dataset.yaml's packing_fraction_sd / packing_fraction
  where the log states it (taken as known), and is estimated otherwise, one s for the series'
  datasets that do not state it, by restricted maximum likelihood of the runs' shared shifts
  (``_packing_reml``);
- a start point is the angle at which a layer of (true) thickness h starts: Gaussian about
  theta_start(h), sd sigma;
- a stop point is the thickness left at rest at the avalanche's angle: the random outcome is h,
  h = h_stop(theta + eps), eps of sd sigma, so its density in h_obs is
  N(theta_stop(h) - theta; sigma) |d theta_stop/dh| e^(-delta_r) (the Jacobian of the change of
  variable, which a fit of angle residuals at fixed h leaves out), and, given that the layer was
  released, divided by the probability of that release;
- a stop point with h = 0 (the layer drained) says only theta + eps >= theta2: the term is
  Phi((theta - theta2)/sigma);
- a run that ended at the plane's tilt limit with a layer h_res still at rest says that layer
  would have started above the limit: Phi((theta_start(h_res) - theta_max)/sigma);
- a start at (or one reading above) the previous avalanche's angle says only that the layer's
  own trigger lay below the angle already reached: Phi((angle - theta_start(h))/sigma).

Parameters of a series (eq. 4 of the paper): theta1_inf, theta2 and log lambda per curve, shared
by every plane of the grain size; theta1 of each (fakir plane, curve); sigma per curve of the
series, the trigger (start) or stop scatter, from the exact terms' residuals with the degrees of
freedom the fit takes from them (the leverages), floored at the angle reading's
angle_resolution/sqrt(12).  (A sigma of each plane's own was tried: a fakir plane whose stop
curve lies close to its start curve then fits its stops as the far tail of a wide normal, the
release-conditioned density turning into an exponential one, and its sigma runs away; shared by
the planes of a series it cannot.)  Nothing is shared between grain sizes, so the likelihood of
the whole
experiment is the product of its series' and each series is fitted on its own
(``fit_series_ml``); ``fit_joint_ml`` fits every series of a list of planes.

A curve the points cannot fit (fewer exact points than its parameters plus one, the rule of
``identifiability.too_few_points``) is left out with its reason, and so are the fakir curves of
a bottom curve left out; every other plane and curve is fitted.  The collapse of the fakir
planes' theta1 onto D d_g / Delta^2 is ``science.collapse_gls``.

The non-Gaussian terms (Jacobian, censoring) enter the least-squares solver as residuals
r = sqrt(2 (c - log L)) with a constant c that keeps them real: their gradient is exact.

Pure functions: data in, results out.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import IntEnum

import numpy as np
from scipy import optimize, sparse, special

from ..domain import CURVES, forest_abscissa, same_grain
from ..errors import InputError, Problem
from . import identifiability as ident
from . import law as law_mod
from .stats import Z95
from .thickness import packing_rel_sd

# Offset that keeps the Jacobian pseudo-residuals real (log |dtheta/dh| in deg/mm stays far
# below it for any physical curve).
_LOG_OFFSET = 30.0
_LOG_LAMBDA_BOUNDS = (math.log(1e-6), math.log(1e6))
# Alternations of the parameters with sigma and s, and when they have settled.
_MAX_ITERATIONS = 12
_SETTLED = 1e-3
# Bounds of the estimated relative packing sd s (a log scale search between them).
PACKING_REL_SD_BOUNDS = (1e-5, 0.5)
# s's first guess where it is estimated (the schema's old default sd 0.02 over phi 0.6 is 0.033).
_PACKING_REL_SD_START = 0.015


class Term(IntEnum):
    """The kinds of likelihood terms (module doc)."""

    START = 0  # a start point: Gaussian in angle
    STOP = 1  # a stop point with h > 0: density in h (Gaussian x Jacobian), given its release
    DRAINED = 2  # a stop point with h = 0: P(theta + eps >= theta2)
    TILT_LIMIT = 3  # a run that held at the tilt limit: P(start above the limit)
    START_CLAMPED = 4  # a start at the previous avalanche's angle: left-censored


EXACT_TERMS = (Term.START, Term.STOP)


@dataclass
class PlaneData:
    """The logs of one plane (a fit group): its identity and its points and run ends.

    ``packing_rel_sd`` is the relative sd of the packing fraction, sd_phi / phi, stated by its
    logs; None when they do not state it (it is then estimated).
    """

    plane: str
    grain_diameter_mm: float
    nail_diameter_mm: float | None
    nail_spacing_mm: float | None
    angle_resolution_deg: float
    packing_rel_sd: float | None
    points: object  # DataFrame: run, avalanche, curve, angle_deg, h_mm
    run_ends: object = None  # DataFrame: run, h_residual_mm, run_end, max_tilt_deg (or None)
    source: str = ""  # what the plane is, for messages ("dataset dg0.75_bottom")
    x: float = field(init=False)

    def __post_init__(self):
        self.x = forest_abscissa(
            self.nail_diameter_mm, self.nail_spacing_mm, self.grain_diameter_mm
        )
        if not self.source:
            self.source = f"dataset {self.plane}"


def plane_data(
    plane: str, metadata: dict, points, run_ends=None, packing_sd: str = "stated"
) -> PlaneData:
    """A PlaneData from a dataset's metadata (dataset.yaml, defaults filled) and tables.

    ``packing_sd``: "stated" takes a stated packing-fraction sd as known (estimated where the log
    states none), "estimate" estimates it whatever the log states.
    """
    if packing_sd not in ("stated", "estimate"):
        raise ValueError(f"packing_sd must be 'stated' or 'estimate', got {packing_sd!r}")
    stated = packing_rel_sd(metadata)
    return PlaneData(
        plane=plane,
        grain_diameter_mm=float(metadata["grain_diameter_mm"]),
        nail_diameter_mm=metadata.get("nail_diameter_mm"),
        nail_spacing_mm=metadata.get("nail_spacing_mm"),
        angle_resolution_deg=float(metadata["angle_resolution_deg"]),
        packing_rel_sd=stated if packing_sd == "stated" and math.isfinite(stated) else None,
        points=points,
        run_ends=run_ends,
        source=f"dataset {plane}",
    )


def _log_phi(z):
    return special.log_ndtr(z)


def _mills(z):
    """phi(z) / Phi(z), without overflow for z far below 0."""
    return np.exp(-0.5 * z * z - 0.5 * math.log(2.0 * math.pi) - special.log_ndtr(z))


def _curve_terms(p: PlaneData, curve: str, clamp: bool) -> dict:
    """The likelihood terms of one curve of one plane: angle, h, the thickness that flowed
    (stop points: the layer before the avalanche), run label and kind."""
    pts = p.points
    sel = pts[pts["curve"] == curve]
    h = sel["h_mm"].to_numpy(float)
    angle = sel["angle_deg"].to_numpy(float)
    runs = sel["run"].astype(str).to_numpy()
    if curve == "start":
        # A start at (or one reading above) the previous avalanche's angle: the layer's own
        # trigger lay below the angle already reached (left-censored).
        prev = sel.groupby(sel["run"].astype(str), sort=False)["angle_deg"].shift(1)
        clamped = prev.notna().to_numpy() & (
            angle <= prev.to_numpy(float) + 1.5 * p.angle_resolution_deg
        )
        kind = np.where(clamped & clamp, Term.START_CLAMPED, Term.START).astype(int)
        other = np.full(h.size, np.nan)
        if p.run_ends is not None and len(p.run_ends):
            ends = p.run_ends[p.run_ends["run_end"] == "tilt_limit"]
            angle = np.concatenate([angle, ends["max_tilt_deg"].to_numpy(float)])
            h = np.concatenate([h, ends["h_residual_mm"].to_numpy(float)])
            runs = np.concatenate([runs, ends["run"].astype(str).to_numpy()])
            kind = np.concatenate([kind, np.full(len(ends), Term.TILT_LIMIT, int)])
            other = np.concatenate([other, np.full(len(ends), np.nan)])
    else:
        kind = np.where(h > 0, Term.STOP, Term.DRAINED).astype(int)
        starts = pts[pts["curve"] == "start"]
        before = starts.set_index([starts["run"].astype(str), "avalanche"])["h_mm"]
        keys = list(zip(sel["run"].astype(str), sel["avalanche"], strict=True))
        other = before.reindex(keys).to_numpy(float)  # the thickness that flowed
    return {"angle": angle, "h": h, "run": runs, "kind": kind, "other": other}


def _n_exact(terms: dict) -> int:
    return int(np.isin(terms["kind"], EXACT_TERMS).sum())


@dataclass(frozen=True)
class CurveSlot:
    """One (plane, curve) of a series: whether it is fitted, and why not."""

    plane: str
    curve: str
    fitted: bool
    reason: str = ""


class _Design:
    """The index arrays of every likelihood term of one series, built once per fit."""

    def __init__(self, planes: list[PlaneData], curves, law, options):
        self.law = law
        self.options = options
        self.planes = planes
        self.grain = planes[0].grain_diameter_mm
        bottom = next(p for p in planes if p.x == 0)
        terms = {(p.plane, c): _curve_terms(p, c, options["clamp"]) for p in planes for c in curves}
        # Which curves can be fitted: the bottom curve with its three parameters, then each fakir
        # curve with its theta1 (ident.too_few_points, the rule both fits share).
        slots = {}
        for c in curves:
            t = terms[(bottom.plane, c)]
            n_drained = int((t["kind"] == Term.DRAINED).sum())
            why = ident.too_few_points(_n_exact(t), n_drained, 3, c)
            if why:
                why = f"{bottom.source}: {why}"
            slots[(bottom.plane, c)] = CurveSlot(bottom.plane, c, why is None, why or "")
            for p in planes:
                if p is bottom:
                    continue
                tp = terms[(p.plane, c)]
                if why is not None:
                    reason = f"{p.source}: " + ident.reference_unfitted(bottom.source, c)
                else:
                    n_dr = int((tp["kind"] == Term.DRAINED).sum())
                    reason = ident.too_few_points(_n_exact(tp), n_dr, 1, c) or ""
                    reason = f"{p.source}: {reason}" if reason else ""
                slots[(p.plane, c)] = CurveSlot(p.plane, c, not reason, reason)
        self.slots = slots
        self.curves = tuple(c for c in curves if slots[(bottom.plane, c)].fitted)
        self.curve_index = {c: i for i, c in enumerate(self.curves)}
        self.fakir_keys = [
            (p.plane, c)
            for p in planes
            if p.x > 0
            for c in self.curves
            if slots[(p.plane, c)].fitted
        ]
        fakir_index = {k: i for i, k in enumerate(self.fakir_keys)}
        self.fakir_x = np.array(
            [next(p.x for p in planes if p.plane == k[0]) for k in self.fakir_keys]
        )
        # One sigma per curve of the series, shared by its planes (module doc).
        self.sigma_keys = [("*", c) for c in self.curves]
        self.sigma_of = {
            (plane, c): self.curve_index[c] for (plane, c), slot in slots.items() if slot.fitted
        }
        # Runs, with the relative packing sd each one's logs state (NaN: estimated).
        run_index: dict[tuple[str, str], int] = {}
        run_rel_sd = []
        cols = {k: [] for k in ("curve", "fakir", "run", "angle", "h", "other", "kind", "sigma")}
        self.plane_of_term = []
        for p in planes:
            for c in self.curves:
                if not slots[(p.plane, c)].fitted:
                    continue
                t = terms[(p.plane, c)]
                for r in t["run"]:
                    if (p.plane, r) not in run_index:
                        run_index[(p.plane, r)] = len(run_index)
                        run_rel_sd.append(
                            math.nan if p.packing_rel_sd is None else float(p.packing_rel_sd)
                        )
                n = t["h"].size
                cols["curve"].append(np.full(n, self.curve_index[c]))
                cols["fakir"].append(np.full(n, fakir_index.get((p.plane, c), -1)))
                cols["run"].append(np.array([run_index[(p.plane, r)] for r in t["run"]], int))
                for k in ("angle", "h", "other", "kind"):
                    cols[k].append(t[k])
                cols["sigma"].append(np.full(n, self.sigma_of[(p.plane, c)]))
                self.plane_of_term += [p.plane] * n
        for k in cols:
            cols[k] = np.concatenate(cols[k]) if cols[k] else np.zeros(0)
        self.curve = cols["curve"].astype(int)
        self.fakir = cols["fakir"].astype(int)
        self.run = cols["run"].astype(int)
        self.angle = cols["angle"].astype(float)
        self.h = cols["h"].astype(float)
        self.other = cols["other"].astype(float)
        self.kind = cols["kind"].astype(int)
        self.sigma_group = cols["sigma"].astype(int)
        self.plane_of_term = np.asarray(self.plane_of_term, dtype=object)
        self.run_keys = list(run_index)
        self.run_rel_sd_stated = np.asarray(run_rel_sd, float)
        self.estimated_runs = ~np.isfinite(self.run_rel_sd_stated)
        self.n_curves = len(self.curves)
        self.n_fakir = len(self.fakir_keys)
        self.n_runs = len(self.run_keys)
        self.n_fixed = 3 * self.n_curves + self.n_fakir
        self.n_params = self.n_fixed + self.n_runs
        self.exact = np.isin(self.kind, EXACT_TERMS)
        self.jac_rows = self.kind == Term.STOP  # stop points also carry a Jacobian term
        # ... and, conditioned on the layer's release, the probability of that release
        self.trunc_rows = np.isin(self.kind, (Term.STOP, Term.DRAINED))
        if not options["truncation"]:
            self.trunc_rows[:] = False
        self.resolution_floor = np.array(
            [
                max(
                    p.angle_resolution_deg
                    for p in planes
                    if key[0] in ("*", p.plane) and slots[(p.plane, key[1])].fitted
                )
                / math.sqrt(12.0)
                for key in self.sigma_keys
            ]
        )

    def run_rel_sd(self, packing_rel_sd: float) -> np.ndarray:
        """The relative packing sd of every run: stated, or the estimate where not."""
        return np.where(self.estimated_runs, packing_rel_sd, self.run_rel_sd_stated)

    def unpack(self, v):
        g = v[: 3 * self.n_curves].reshape(-1, 3)
        f = v[3 * self.n_curves : self.n_fixed]
        d = v[self.n_fixed :]
        return g, f, d

    def point_curves(self, v):
        g, f, d = self.unpack(v)
        theta1 = g[self.curve, 0].copy()
        is_fakir = self.fakir >= 0
        theta1[is_fakir] = f[self.fakir[is_fakir]]
        return theta1, g[self.curve, 1], np.exp(g[self.curve, 2]), d[self.run]

    def differences(self, v):
        """The terms' angle differences (deg) at v, each the numerator of its z = d / sigma:
        the points' (data - model for starts, model - data for stops; the censored terms'
        argument of Phi), the truncation terms', and the stop points' log |d theta / dh| and
        delta (their Jacobian)."""
        theta1, theta2, lam, delta = self.point_curves(v)
        h_true = self.h * np.exp(-delta)
        kind = self.kind
        with np.errstate(all="ignore"):
            model = law_mod.theta_from_h(h_true, theta1, theta2, lam, self.law)
            d = self.angle - model
            d = np.where(np.isin(kind, (Term.STOP, Term.TILT_LIMIT)), -d, d)
            d = np.where(kind == Term.DRAINED, self.angle - theta2, d)
            j = self.jac_rows
            slope = np.abs(
                law_mod.dtheta_dh(h_true[j], theta1[j], theta2[j], lam[j], self.law, model[j])
            )
            t = self.trunc_rows
            released = law_mod.theta_from_h(
                self.other[t] * np.exp(-delta[t]), theta1[t], theta2[t], lam[t], self.law
            )
        return d, self.angle[t] - released, np.log(slope), delta[j]

    def residuals(self, v, sigma, run_sd, differences=None):
        d, d_trunc, log_slope, delta_jac = differences or self.differences(v)
        s = sigma[self.sigma_group]
        with np.errstate(all="ignore"):
            out = d / s
            censored = ~self.exact
            out[censored] = np.sqrt(2.0 * np.maximum(-_log_phi(out[censored]), 0.0))
            jac = np.sqrt(2.0 * np.maximum(_LOG_OFFSET - log_slope + delta_jac, 0.0))
            zt = d_trunc / s[self.trunc_rows]
            trunc = np.sqrt(2.0 * np.maximum(_LOG_OFFSET + _log_phi(zt), 0.0))
        penalty = self.unpack(v)[2] / run_sd
        r = np.concatenate([out, jac, trunc, penalty])
        return np.where(np.isfinite(r), r, 1e3)

    def columns(self, rows):
        """The parameter columns of the given terms: theta1 (the curve's, or the fakir
        plane's), theta2, log lambda and the run's delta."""
        c1 = np.where(
            self.fakir[rows] >= 0, 3 * self.n_curves + self.fakir[rows], 3 * self.curve[rows]
        )
        return c1, 3 * self.curve[rows] + 1, 3 * self.curve[rows] + 2, self.n_fixed + self.run[rows]

    def structured(self, v, sigma, run_sd):
        """The residuals and their exact Jacobian in the layout of the problem: every row
        depends on at most four parameters (its theta1, theta2, log lambda and run delta), so
        the Jacobian is (cols, vals), each of shape (rows, 4).  Each term's derivative comes
        from the law's (``law.theta_gradient``, ``law.log_slope_gradient``) through its normal
        or Phi form (module doc); a residual replaced by its stand-in for a non-finite value has
        no derivative (0)."""
        theta1, theta2, lam, delta = self.point_curves(v)
        h_true = self.h * np.exp(-delta)
        s = sigma[self.sigma_group]
        kind = self.kind
        diffs = self.differences(v)
        r = self.residuals(v, sigma, run_sd, diffs)
        n, n_jac, n_tr = self.n_points, int(self.jac_rows.sum()), int(self.trunc_rows.sum())
        cols = np.zeros((r.size, 4), dtype=int)
        vals = np.zeros((r.size, 4))
        cols[:n] = np.column_stack(self.columns(np.arange(n)))
        with np.errstate(all="ignore"):
            _, m1, m2, ml = law_mod.theta_gradient(h_true, theta1, theta2, lam, self.law)
            # d model / d delta = d model / d log lambda: the law sees h / lambda only.
            sign = np.where(np.isin(kind, (Term.STOP, Term.TILT_LIMIT)), 1.0, -1.0) / s
            # The censored terms, r = sqrt(-2 log Phi(z)), z = d / sigma: dr/dz = -(phi/Phi)(z)/r.
            point_r = r[:n]
            z = diffs[0] / s
            chain = np.where(self.exact, 1.0, -_mills(z) / np.where(point_r > 0, point_r, np.inf))
            drained = kind == Term.DRAINED
            g = sign * chain
            vals[:n, 0] = np.where(drained, 0.0, g * m1)
            vals[:n, 1] = np.where(drained, -chain / s, g * m2)
            vals[:n, 2] = np.where(drained, 0.0, g * ml)
            vals[:n, 3] = vals[:n, 2]
            j = self.jac_rows
            if n_jac:
                _, g1, g2, gl, gh = law_mod.log_slope_gradient(
                    h_true[j], theta1[j], theta2[j], lam[j], self.law
                )
                rj = r[n : n + n_jac]
                inv = np.where(rj > 0, 1.0 / rj, 0.0)
                rows = slice(n, n + n_jac)
                cols[rows] = np.column_stack(self.columns(np.flatnonzero(j)))
                # r = sqrt(2 (C - log|slope| + delta)); d delta: 1 - d log|slope|/d log h (-1)
                vals[rows] = np.column_stack([-g1 * inv, -g2 * inv, -gl * inv, (1.0 + gh) * inv])
            t = self.trunc_rows
            if n_tr:
                other = self.other[t] * np.exp(-delta[t])
                _, t1g, t2g, tlg = law_mod.theta_gradient(
                    other, theta1[t], theta2[t], lam[t], self.law
                )
                st = s[t]
                zt = diffs[1] / st
                rows = slice(n + n_jac, n + n_jac + n_tr)
                rt = r[rows]
                # r = sqrt(2 (C + log Phi(zt))), zt = (angle - released) / sigma
                k = _mills(zt) * (-1.0 / st) / np.where(rt > 0, rt, np.inf)
                cols[rows] = np.column_stack(self.columns(np.flatnonzero(t)))
                vals[rows] = np.column_stack([k * t1g, k * t2g, k * tlg, k * tlg])
        penalty = slice(n + n_jac + n_tr, r.size)
        cols[penalty] = (self.n_fixed + np.arange(self.n_runs))[:, None]
        vals[penalty, 0] = 1.0 / run_sd
        bad = ~np.isfinite(vals) | ~np.isfinite(r)[:, None] | (r >= 1e3)[:, None]
        vals[bad] = 0.0
        return r, cols, vals

    def jacobian(self, v, sigma, run_sd):
        """``structured``'s Jacobian as a sparse matrix (rows as ``residuals``)."""
        r, cols, vals = self.structured(v, sigma, run_sd)
        rows = np.repeat(np.arange(r.size), 4)
        shape = (r.size, self.n_params)
        return sparse.csr_matrix((vals.ravel(), (rows, cols.ravel())), shape=shape)

    def normal_equations(self, cols, vals, r, rows=None):
        """J^T J and J^T r of a structured Jacobian (``rows``: a mask of the rows to use)."""
        p = self.n_params
        if rows is not None:
            cols, vals, r = cols[rows], vals[rows], r[rows]
        index = (cols[:, :, None] * p + cols[:, None, :]).ravel()
        weight = (vals[:, :, None] * vals[:, None, :]).ravel()
        jtj = np.bincount(index, weight, p * p).reshape(p, p)
        jtr = np.bincount(cols.ravel(), (vals * r[:, None]).ravel(), p)
        return jtj, jtr

    @property
    def n_points(self) -> int:
        return self.angle.size

    def pseudo_rows(self) -> slice:
        """The rows of the Jacobian and truncation pseudo-residuals."""
        n = self.n_points
        return slice(n, n + int(self.jac_rows.sum()) + int(self.trunc_rows.sum()))


def _starts(design: _Design, law):
    """Starting values: the bottom curves from ``fits.start_values`` (a grid over lambda with
    tan theta1 and tan theta2 linear at each), each fakir theta1 by least squares in tan theta
    with the bottom's theta2 and lambda held (linear too), every delta 0."""
    from .fits import fakir_start, start_values

    v = np.zeros(design.n_params)
    bottom = next(p for p in design.planes if p.x == 0)
    references = {}
    for ci, curve in enumerate(design.curves):
        q = bottom.points[(bottom.points["curve"] == curve) & (bottom.points["h_mm"] > 0)]
        values = start_values(q["angle_deg"].to_numpy(float), q["h_mm"].to_numpy(float), law)
        references[curve] = values
        v[3 * ci : 3 * ci + 3] = (
            values["theta1_deg"],
            values["theta2_deg"],
            math.log(values["lambda_mm"]),
        )
    by_plane = {p.plane: p for p in design.planes}
    for fi, (plane, curve) in enumerate(design.fakir_keys):
        q = by_plane[plane].points
        q = q[(q["curve"] == curve) & (q["h_mm"] > 0)]
        ref = references[curve]
        v[3 * design.n_curves + fi] = fakir_start(
            q["angle_deg"].to_numpy(float),
            q["h_mm"].to_numpy(float),
            ref["theta2_deg"],
            ref["lambda_mm"],
            law,
        )
    return v


@dataclass
class _Optimum:
    """Where ``_minimise`` stopped: the parameters, residuals and structured Jacobian there."""

    x: np.ndarray
    fun: np.ndarray
    cols: np.ndarray
    vals: np.ndarray
    success: bool
    message: str
    nfev: int


# Levenberg-Marquardt: relative decrease of the cost, and step, below which it has converged.
_FTOL, _XTOL, _MAX_STEPS = 1e-10, 1e-9, 200
# Parameter steps between two updates of the noise levels.
_STEPS_BETWEEN_NOISE = 2


def _minimise(design: _Design, v, sigma, run_sd, lo, hi, max_steps=_MAX_STEPS) -> _Optimum:
    """The minimum of the sum of squared residuals at fixed noise levels, by Levenberg-Marquardt
    on the normal equations of the structured Jacobian (a dense system of the few fixed
    parameters and one delta per run), steps clipped to the bounds."""
    x = np.clip(v, lo, hi)
    r, cols, vals = design.structured(x, sigma, run_sd)
    cost = 0.5 * float(r @ r)
    mu, nfev = 1e-3, 1
    for _ in range(max_steps):
        jtj, jtr = design.normal_equations(cols, vals, r)
        diag = np.maximum(np.diag(jtj), 1e-12)
        while True:
            try:
                step = -np.linalg.solve(jtj + mu * np.diag(diag), jtr)
            except np.linalg.LinAlgError:
                step = np.full(x.size, np.nan)
            trial = np.clip(x + step, lo, hi)
            if not np.all(np.isfinite(trial)):
                mu *= 10.0
                if mu > 1e12:
                    return _Optimum(x, r, cols, vals, False, "singular normal equations", nfev)
                continue
            r_new = design.residuals(trial, sigma, run_sd)
            nfev += 1
            cost_new = 0.5 * float(r_new @ r_new)
            if cost_new <= cost:
                break
            mu *= 4.0
            if mu > 1e12:
                return _Optimum(x, r, cols, vals, True, "no step lowers the cost", nfev)
        moved = float(np.max(np.abs(trial - x) / (np.abs(x) + 1.0)))
        decrease = cost - cost_new
        x = trial
        r, cols, vals = design.structured(x, sigma, run_sd)
        cost = 0.5 * float(r @ r)
        mu = max(mu / 3.0, 1e-12)
        if decrease <= _FTOL * max(cost, 1.0) or moved <= _XTOL:
            return _Optimum(x, r, cols, vals, True, "converged", nfev)
    return _Optimum(x, r, cols, vals, False, "too many steps", nfev)


def _aitken(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    """The limit of a geometrically converging sequence a, b, c, componentwise (Aitken's
    delta-squared), where its steps shrink by a factor in (0, 0.95); the last term elsewhere."""
    d1, d2 = b - a, c - b
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = d2 / d1
        jump = c + d2 * ratio / (1.0 - ratio)
    ok = np.isfinite(jump) & (ratio > 0.0) & (ratio < 0.95)
    return np.where(ok, jump, c)


def _bounds(design: _Design):
    lo = np.full(design.n_params, -np.inf)
    hi = np.full(design.n_params, np.inf)
    for ci in range(design.n_curves):
        lo[3 * ci : 3 * ci + 3] = (0.0, 0.0, _LOG_LAMBDA_BOUNDS[0])
        hi[3 * ci : 3 * ci + 3] = (89.9, 89.9, _LOG_LAMBDA_BOUNDS[1])
    lo[3 * design.n_curves : design.n_fixed] = 0.0
    hi[3 * design.n_curves : design.n_fixed] = 89.9
    return lo, hi


def _information(design: _Design, opt: _Optimum) -> np.ndarray:
    """The information matrix of every parameter: J^T J over the points and the penalties (the
    pseudo-residuals' Gauss-Newton square is not their curvature, which is small beside the
    points')."""
    keep = np.ones(opt.fun.size, bool)
    keep[design.pseudo_rows()] = False
    return design.normal_equations(opt.cols, opt.vals, opt.fun, keep)[0]


def _update_sigma(design: _Design, opt: _Optimum, sigma):
    """sigma per group at fixed parameters: the maximum of the group's log-likelihood in sigma
    (its exact terms' normal densities, the censored terms' probabilities and the truncations'
    divisors), with each exact point's degree of freedom counted as one less its leverage in the
    fit, and floored at the angle reading's own sd.  (Its residuals' mean square alone is the
    maximum only without the censored and truncation terms; with them it let the stop curve of a
    series run off to a wide sigma fitted by the far tail of the release-conditioned density.)"""
    info = _information(design, opt)
    try:
        inv = np.linalg.inv(info)
    except np.linalg.LinAlgError:
        inv = np.linalg.pinv(info)
    n = design.n_points
    c, w = opt.cols[:n], opt.vals[:n]
    # leverage_i = J_i inv J_i^T over the (at most four) parameters of row i
    leverage = np.einsum("ia,iab,ib->i", w, inv[c[:, :, None], c[:, None, :]], w)
    d, d_trunc, _, _ = design.differences(opt.x)
    trunc_group = design.sigma_group[design.trunc_rows]
    new = sigma.copy()
    dof = np.zeros(sigma.size)
    for gi in range(sigma.size):
        group = design.sigma_group == gi
        exact = design.exact & group
        dof[gi] = max(float(exact.sum() - leverage[exact].sum()), 1.0)
        ss = float(np.sum(d[exact] ** 2))
        censored = d[~design.exact & group]
        truncated = d_trunc[trunc_group == gi]

        def minus_log_l(log_s, ss=ss, n=dof[gi], censored=censored, truncated=truncated):
            s_ = math.exp(log_s)
            return (
                n * log_s
                + 0.5 * ss / s_**2
                - float(np.sum(_log_phi(censored / s_)))
                + float(np.sum(_log_phi(truncated / s_)))
            )

        floor = math.log(design.resolution_floor[gi])
        start = math.log(max(math.sqrt(ss / dof[gi]), design.resolution_floor[gi]))
        opt = optimize.minimize_scalar(
            minus_log_l, bounds=(floor, max(start + 3.0, floor + 1e-6)), method="bounded"
        )
        new[gi] = math.exp(float(opt.x)) if opt.fun <= minus_log_l(floor) else math.exp(floor)
    return new, dof


def _packing_reml(design: _Design, opt: _Optimum, run_sd):
    """The relative packing sd s of the runs that do not state it, by restricted maximum
    likelihood of the model linearised at the current fit.

    With the exact and censored terms' whitened residuals r = X theta + Z delta - y (X the fixed
    parameters' columns, Z the runs', one per row), y ~ N(X theta, V), V = I + Z S Z^T, S the
    runs' variances: per run V_r^-1 = I - k_r z_r z_r^T with k_r = s_r^2 / (1 + s_r^2 |z_r|^2),
    so the REML criterion log|V| + log|X^T V^-1 X| + y^T P y needs only per-run sums.  Returns
    (s, (lo, hi) of its 95 % profile interval, whether it hit a bound).
    """
    n = design.n_points
    v, r = opt.x, opt.fun
    x = np.zeros((n, design.n_fixed))
    for a in range(3):
        np.add.at(x, (np.arange(n), opt.cols[:n, a]), opt.vals[:n, a])
    run = design.run
    z = opt.vals[:n, 3]
    _, _, delta = design.unpack(v)
    # Working response: y = X theta_hat + Z delta_hat - r_hat.
    theta = v[: design.n_fixed]
    y = x @ theta + z * delta[run] - r[:n]
    a = np.bincount(run, z * z, design.n_runs)
    b = np.zeros((design.n_runs, design.n_fixed))
    np.add.at(b, run, x * z[:, None])
    c = np.bincount(run, z * y, design.n_runs)
    xtx, xty, yty = x.T @ x, x.T @ y, float(y @ y)
    est = design.estimated_runs

    def criterion(log_s):
        s2 = np.where(est, math.exp(2 * log_s), run_sd**2)
        k = s2 / (1.0 + s2 * a)
        m = xtx - (b * k[:, None]).T @ b
        mv = xty - b.T @ (k * c)
        q = yty - float(np.sum(k * c * c))
        sign, logdet = np.linalg.slogdet(m)
        if sign <= 0:
            return np.inf
        return float(np.sum(np.log1p(s2 * a)) + logdet + q - mv @ np.linalg.solve(m, mv))

    lo_b, hi_b = (math.log(v) for v in PACKING_REL_SD_BOUNDS)
    grid = np.linspace(lo_b, hi_b, 41)
    values = np.array([criterion(t) for t in grid])
    best = int(np.argmin(values))
    a_, b_ = grid[max(best - 1, 0)], grid[min(best + 1, grid.size - 1)]
    opt = optimize.minimize_scalar(criterion, bounds=(a_, b_), method="bounded")
    log_s, f_min = float(opt.x), float(opt.fun)
    if values[best] < f_min:
        log_s, f_min = float(grid[best]), float(values[best])
    level = f_min + 3.841458820694124  # the criterion is -2 log L_R: a rise of chi2(1, 95 %)

    def excess(t):
        return criterion(t) - level

    lo = math.exp(lo_b)
    if excess(lo_b) > 0:
        lo = math.exp(optimize.brentq(excess, lo_b, log_s, xtol=1e-8))
    hi = math.inf
    if excess(hi_b) > 0:
        hi = math.exp(optimize.brentq(excess, log_s, hi_b, xtol=1e-8))
    at_bound = log_s <= lo_b + 1e-6 or log_s >= hi_b - 1e-6
    return math.exp(log_s), (lo, hi), at_bound


@dataclass
class SeriesML:
    """The fitted likelihood of one series: values, covariance of the fixed parameters (theta1_inf,
    theta2, log lambda per curve; theta1 of each fakir curve) and bookkeeping."""

    law: str
    design: _Design
    values: np.ndarray
    covariance: np.ndarray
    sigma_deg: dict  # (plane, curve) -> sigma
    packing: dict  # the relative packing sd: estimated or stated, value and interval
    success: bool
    message: str
    n_censored: dict

    @property
    def grain_diameter_mm(self) -> float:
        return self.design.grain

    def fixed_sd(self) -> np.ndarray:
        with np.errstate(invalid="ignore"):
            return np.sqrt(np.diag(self.covariance))

    def group_table(self) -> list[dict]:
        """theta1_inf, theta2 and lambda of every fitted curve of the series, with sds."""
        g, _, _ = self.design.unpack(self.values)
        sd = self.fixed_sd()
        return [
            {
                "grain_diameter_mm": self.design.grain,
                "curve": curve,
                "theta1_inf_deg": float(g[ci, 0]),
                "theta1_inf_sd_deg": float(sd[3 * ci]),
                "theta2_deg": float(g[ci, 1]),
                "theta2_sd_deg": float(sd[3 * ci + 1]),
                "lambda_mm": float(math.exp(g[ci, 2])),
                "log_lambda_sd": float(sd[3 * ci + 2]),
            }
            for ci, curve in enumerate(self.design.curves)
        ]

    def plane_results(self) -> dict[str, dict]:
        """Every plane's curves as fit results (``fits.CurveFit.to_dict``'s keys): the table
        rows the reader sees (results/tables/fits.csv), module doc."""
        d = self.design
        out = {}
        for p in d.planes:
            out[p.plane] = {c: self._curve_result(p, c) for c in self.requested_curves}
        return out

    @property
    def requested_curves(self) -> tuple:
        return tuple(dict.fromkeys(c for _, c in self.design.slots))

    def _curve_result(self, p: PlaneData, curve: str) -> dict:
        d = self.design
        slot = d.slots[(p.plane, curve)]
        result = _empty_curve(curve, self.law, p.x > 0)
        terms = (d.plane_of_term == p.plane) & (d.curve == d.curve_index.get(curve, -1))
        exact = terms & d.exact
        result["n_drained"] = int((terms & (d.kind == Term.DRAINED)).sum())
        # The curve's points: its exact ones and the starts censored at the previous angle (the
        # run ends at the tilt limit and the drained layers are not points of the curve).
        result["n_points"] = int((terms & (d.exact | (d.kind == Term.START_CLAMPED))).sum())
        result["n_runs"] = int(np.unique(d.run[terms]).size)
        if not slot.fitted:
            result["reasons"] = [slot.reason]
            return result
        ci_ = d.curve_index[curve]
        g, f, _ = d.unpack(self.values)
        cov = self.covariance
        sd = self.fixed_sd()
        bottom = slice(3 * ci_, 3 * ci_ + 3)
        theta1_inf, theta2, log_lam = (float(v) for v in g[ci_])
        sigma, dof = self.sigma_deg[(p.plane, curve)]
        reasons = []
        if not self.success:
            reasons.append(f"the likelihood did not converge: {self.message}")
        n_curve = int((d.exact & (d.curve == ci_)).sum())
        why = ident.too_few_dof(dof, n_curve, n_curve - dof)
        if why:
            reasons.append(why)
        own = 3 * ci_
        if p.x > 0:
            own = 3 * d.n_curves + d.fakir_keys.index((p.plane, curve))
        theta1 = float(self.values[own])
        values = {"theta1_deg": theta1, "theta2_deg": theta2, "lambda_mm": math.exp(log_lam)}
        sds = {"theta1_deg": sd[own], "theta2_deg": sd[3 * ci_ + 1], "log_lambda": sd[3 * ci_ + 2]}
        if not all(math.isfinite(v) and v > 0 for v in sds.values()):
            reasons.append("the likelihood's information matrix is singular: no interval")
        unknown = set()
        if p.x == 0:
            why = ident.lambda_imprecise(sds["log_lambda"])
            if why:
                reasons.append(why)
                unknown.add("lambda")
            pts_h, pts_a = d.h[exact], d.angle[exact]
            if pts_h.size:
                why = ident.theta2_extrapolated(
                    float(pts_h.min()), float(pts_a.max()), theta2, values["lambda_mm"], self.law
                )
                if why:
                    reasons.append(why)
                    unknown.add("theta2")
            c3 = cov[bottom, bottom]
            corr = c3 / np.sqrt(np.outer(np.diag(c3), np.diag(c3)))
            result.update(
                corr_theta1_theta2=float(corr[0, 1]),
                corr_theta1_log_lambda=float(corr[0, 2]),
                corr_theta2_log_lambda=float(corr[1, 2]),
            )
        else:
            # theta1(Delta) given the shared theta2 and log lambda: its own error and its
            # sensitivity to them (exact: the plane and the bottom meet only through them).
            shared = [3 * ci_ + 1, 3 * ci_ + 2]
            c_ss = cov[np.ix_(shared, shared)]
            c_fs = cov[own, shared]
            beta = np.linalg.solve(c_ss, c_fs)
            own_var = float(cov[own, own] - c_fs @ beta)
            result.update(
                theta1_fit_sd_deg=math.sqrt(max(own_var, 0.0)),
                dtheta1_dtheta2=float(beta[0]),
                dtheta1_dlog_lambda=float(beta[1]),
                reference_uncertainty_included=True,
                fixed=["theta2", "lambda"],
            )
        ci = {
            "theta1": normal_interval(theta1, sds["theta1_deg"]),
            "theta2": normal_interval(theta2, sds["theta2_deg"]),
            "lambda": tuple(math.exp(v) for v in normal_interval(log_lam, sds["log_lambda"])),
        }
        if any("singular" in r or "converge" in r or "freedom" in r for r in reasons):
            unknown |= {"theta1", "theta2", "lambda"}
        for name in unknown:
            ci[name] = (math.nan, math.nan)
        residual = self._angle_residuals(exact)
        result.update(
            {
                "theta1_deg": theta1,
                "theta2_deg": theta2,
                "lambda_mm": values["lambda_mm"],
                "identified": not reasons,
                "reasons": reasons,
                "residual_sd_deg": sigma,
                "chisqr": float(np.sum(residual**2)),
                "theta1_sd_deg": float(sds["theta1_deg"]),
                "theta2_sd_deg": float(sds["theta2_deg"]),
                "log_lambda_sd": float(sds["log_lambda"]),
                "settings": {"packing_fraction": dict(self.packing)},
            }
        )
        for name, unit in (("theta1", "deg"), ("theta2", "deg"), ("lambda", "mm")):
            result[f"{name}_lo_{unit}"], result[f"{name}_hi_{unit}"] = (float(v) for v in ci[name])
        return result

    def _angle_residuals(self, rows) -> np.ndarray:
        """Angle residuals (deg, data - model) of the given terms at the fit."""
        d = self.design
        theta1, theta2, lam, delta = d.point_curves(self.values)
        model = law_mod.theta_from_h(
            d.h[rows] * np.exp(-delta[rows]), theta1[rows], theta2[rows], lam[rows], d.law
        )
        return d.angle[rows] - model

    def collapse_inputs(self):
        """Per fitted fakir curve: its (plane, curve) key, x = D d_g / Delta^2, y = tan
        theta1(Delta) - tan theta1_inf, and cov(y) (start and stop of a plane correlated through
        the runs they share, fakir planes through the bottom they share)."""
        d = self.design
        g, f, _ = d.unpack(self.values)
        n = d.n_fakir
        y = np.zeros(n)
        grad = np.zeros((n, d.n_fixed))
        for fi, (_plane, curve) in enumerate(d.fakir_keys):
            ci = d.curve_index[curve]
            t_p, t_b = math.radians(f[fi]), math.radians(g[ci, 0])
            y[fi] = math.tan(t_p) - math.tan(t_b)
            grad[fi, 3 * d.n_curves + fi] = math.radians(1.0) / math.cos(t_p) ** 2
            grad[fi, 3 * ci] = -math.radians(1.0) / math.cos(t_b) ** 2
        return list(d.fakir_keys), d.fakir_x.copy(), y, grad @ self.covariance @ grad.T


def _check_series(planes: list[PlaneData]) -> None:
    if not planes or all(len(p.points) == 0 for p in planes):
        raise InputError(
            [Problem("datasets", "no points to fit", "give at least one dataset with avalanches")],
            title="nothing to fit",
        )
    grain = planes[0].grain_diameter_mm
    if not all(same_grain(p.grain_diameter_mm, grain) for p in planes):
        raise ValueError("a series holds the planes of one grain size")
    bottoms = [p for p in planes if p.x == 0]
    if len(bottoms) != 1:
        what = "no plane" if not bottoms else f"{len(bottoms)} planes"
        raise InputError(
            [
                Problem(
                    "datasets",
                    f"{what} without nails for d_g = {grain:g} mm",
                    "give exactly one bottom dataset (or one pooled group) of each grain size",
                )
            ],
            title="missing bottom reference",
        )


def fit_series_ml(
    planes: list[PlaneData],
    law: str = "hyperbolic",
    curves=CURVES,
    truncation: bool = True,
    clamp: bool = True,
) -> SeriesML:
    """The maximum-likelihood fit of one series' planes (module doc)."""
    law_mod._check_law(law)
    _check_series(planes)
    planes = canonical_order(planes)
    design = _Design(planes, curves, law, {"truncation": truncation, "clamp": clamp})
    if not design.curves:
        return _unfitted(design, law)
    v = _starts(design, law)
    lo, hi = _bounds(design)
    v = np.clip(v, lo + 1e-9, hi - 1e-9)
    # sigma's first guess: the exact terms' rms difference at the starting values.
    d0 = design.differences(v)[0]
    sigma = np.array(
        [
            max(
                float(np.sqrt(np.mean(d0[design.exact & (design.sigma_group == gi)] ** 2))),
                design.resolution_floor[gi],
            )
            for gi in range(len(design.sigma_keys))
        ]
    )
    estimate_s = bool(design.estimated_runs.any())
    s_est, s_ci, s_at_bound = (_PACKING_REL_SD_START, (math.nan, math.nan), False)
    # Alternate a few steps of the parameters at fixed noise levels with the noise levels at
    # fixed parameters, until the noise levels settle; then the parameters to their optimum.
    # The noise levels move towards their fixed point geometrically: every third update is
    # extrapolated to its limit (Aitken's delta-squared, on log sigma and log s).
    history: list[np.ndarray] = []
    for _ in range(_MAX_ITERATIONS * 3):
        run_sd = design.run_rel_sd(s_est)
        res = _minimise(design, v, sigma, run_sd, lo, hi, max_steps=_STEPS_BETWEEN_NOISE)
        v = res.x
        new_sigma, _ = _update_sigma(design, res, sigma)
        new_s = s_est
        if estimate_s:
            new_s, s_ci, s_at_bound = _packing_reml(design, res, run_sd)
        change = max(
            float(np.max(np.abs(np.log(new_sigma / sigma)))),
            abs(math.log(new_s / s_est)) if estimate_s else 0.0,
        )
        history.append(np.log(np.append(new_sigma, new_s)))
        if len(history) == 3:
            jump = _aitken(*history)
            new_sigma = np.maximum(np.exp(jump[:-1]), design.resolution_floor)
            if estimate_s:
                new_s = float(np.clip(np.exp(jump[-1]), *PACKING_REL_SD_BOUNDS))
            history = []
        sigma, s_est = new_sigma, new_s
        if change < _SETTLED:
            break
    run_sd = design.run_rel_sd(s_est)
    res = _minimise(design, v, sigma, run_sd, lo, hi)
    v = res.x
    try:
        cov = np.linalg.inv(_information(design, res))[: design.n_fixed, : design.n_fixed]
    except np.linalg.LinAlgError:
        cov = np.full((design.n_fixed, design.n_fixed), np.nan)
    _, dof = _update_sigma(design, res, sigma)
    packing = {
        "estimated": estimate_s,
        "rel_sd": float(s_est) if estimate_s else math.nan,
        "rel_sd_ci95": [float(s_ci[0]), float(s_ci[1])] if estimate_s else [math.nan, math.nan],
        "at_bound": bool(s_at_bound),
        "stated_rel_sd": sorted(
            {float(s) for s in design.run_rel_sd_stated[~design.estimated_runs]}
        ),
    }
    return SeriesML(
        law=law,
        design=design,
        values=v,
        covariance=cov,
        sigma_deg={key: (float(sigma[gi]), float(dof[gi])) for key, gi in design.sigma_of.items()},
        packing=packing,
        success=bool(res.success),
        message=str(res.message),
        n_censored={
            "drained_stop_points": int((design.kind == Term.DRAINED).sum()),
            "runs_at_tilt_limit": int((design.kind == Term.TILT_LIMIT).sum()),
        },
    )


def _unfitted(design: _Design, law: str) -> SeriesML:
    """A series none of whose curves can be fitted: every slot carries its reason."""
    return SeriesML(
        law=law,
        design=design,
        values=np.zeros(0),
        covariance=np.zeros((0, 0)),
        sigma_deg={},
        packing={"estimated": False, "rel_sd": math.nan, "rel_sd_ci95": [math.nan, math.nan]},
        success=False,
        message="no curve of the series can be fitted",
        n_censored={"drained_stop_points": 0, "runs_at_tilt_limit": 0},
    )


def series_planes(planes: list[PlaneData]) -> list[list[PlaneData]]:
    """The planes grouped by grain size (each a series), in the order of their grain sizes, each
    series in the order ``fit_series_ml`` fits it."""
    grains: list[float] = []
    for p in planes:
        if not any(same_grain(g, p.grain_diameter_mm) for g in grains):
            grains.append(p.grain_diameter_mm)
    return [
        canonical_order([p for p in planes if same_grain(p.grain_diameter_mm, g)])
        for g in sorted(grains)
    ]


def canonical_order(planes: list[PlaneData]) -> list[PlaneData]:
    """A series' planes as it is fitted: the plane without nails first, then the fakir planes by
    name, so that the same logs give the same fit whichever order they come in."""
    return sorted(planes, key=lambda p: (p.x > 0, p.plane))


def fit_joint_ml(planes: list[PlaneData], law: str = "hyperbolic", **options) -> list[SeriesML]:
    """Every series of a list of planes fitted by its likelihood: one SeriesML per grain size."""
    _check_series_list(planes)
    return [fit_series_ml(group, law=law, **options) for group in series_planes(planes)]


def _check_series_list(planes: list[PlaneData]) -> None:
    if not planes or all(len(p.points) == 0 for p in planes):
        raise InputError(
            [Problem("datasets", "no points to fit", "give at least one dataset with avalanches")],
            title="nothing to fit",
        )
    missing = [
        f"d_g = {group[0].grain_diameter_mm:g} mm"
        for group in series_planes(planes)
        if not any(p.x == 0 for p in group)
    ]
    if missing:
        raise InputError(
            [
                Problem(
                    "datasets",
                    "no plane without nails for " + "; ".join(missing),
                    "add the bottom dataset of each grain size",
                )
            ],
            title="missing bottom reference",
        )


def collapse_inputs(fits: list[SeriesML]):
    """The collapse's inputs of several series: keys, x, y and the block-diagonal cov(y) (the
    series are independent)."""
    from .collapse_gls import stack_inputs

    return stack_inputs(fit.collapse_inputs() for fit in fits if fit.design.n_fakir)


def normal_interval(value: float, sd: float) -> tuple[float, float]:
    return value - Z95 * sd, value + Z95 * sd


METHOD = "likelihood"


def _empty_curve(curve: str, law: str, fakir: bool) -> dict:
    """A curve result with nothing known yet (the keys of ``fits.CurveFit.to_dict``)."""
    nan = math.nan
    out = {"curve": curve, "law": law, "method": METHOD}
    for name, unit in (("theta1", "deg"), ("theta2", "deg"), ("lambda", "mm")):
        out[f"{name}_{unit}"] = nan
        out[f"{name}_lo_{unit}"] = nan
        out[f"{name}_hi_{unit}"] = nan
    out.update(
        fixed=["theta2", "lambda"] if fakir else [],
        identified=False,
        reasons=[],
        n_points=0,
        n_drained=0,
        n_runs=0,
        chisqr=nan,
        aic=nan,
        bic=nan,
        residual_sd_deg=nan,
        theta1_sd_deg=nan,
        theta2_sd_deg=nan,
        log_lambda_sd=nan,
        corr_theta2_log_lambda=nan,
        corr_theta1_theta2=nan,
        corr_theta1_log_lambda=nan,
        theta1_fit_sd_deg=nan,
        dtheta1_dtheta2=nan,
        dtheta1_dlog_lambda=nan,
        reference_uncertainty_included=False,
        settings={},
    )
    return out
