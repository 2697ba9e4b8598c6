"""The likelihood of a series (``science.likelihood.series``, whose docstring describes the model):
its
data per plane, the kinds of its terms, and the design that evaluates every term's residual and
its exact Jacobian at a parameter vector."""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass, field
from enum import IntEnum

import numpy as np
from scipy import sparse, special

from ...domain import forest_abscissa
from .. import identifiability as ident
from .. import law as law_mod
from ..thickness.weighings import packing_rel_sd

# Offset that keeps the Jacobian pseudo-residuals real (log |dtheta/dh| in deg/mm stays far
# below it for any physical curve).
_LOG_OFFSET = 30.0
LOG_LAMBDA_BOUNDS = (math.log(1e-6), math.log(1e6))
# Alternations of the parameters with sigma and s, and when they have settled.
MAX_ITERATIONS = 12
SETTLED = 1e-3
# Bounds of the estimated relative packing sd s (a log scale search between them).
PACKING_REL_SD_BOUNDS = (1e-5, 0.5)
# s's first guess where it is estimated (the schema's old default sd 0.02 over phi 0.6 is 0.033).
PACKING_REL_SD_START = 0.015


class Term(IntEnum):
    """The kinds of likelihood terms (module doc)."""

    START = 0  # a start point: Gaussian in angle
    STOP = 1  # a stop point with h > 0: density in h (Gaussian x Jacobian), given its release
    DRAINED = 2  # a stop point with h = 0: P(theta + eps >= theta2)
    TILT_LIMIT = 3  # a run that held at the tilt limit: P(start above the limit)
    START_CLAMPED = 4  # a start at the previous avalanche's angle: left-censored


EXACT_TERMS = (Term.START, Term.STOP)
# The terms a contaminated log can hold off their curve (science.likelihood.contamination): an
# early trigger below the angle already reached is a start censored there.
CONTAMINABLE_TERMS = (Term.START, Term.STOP, Term.DRAINED, Term.START_CLAMPED)
# The terms whose contaminated offset may lie on either side of the curve: a stop point of a
# layer let out early lies at the early angle with whatever part of the layer stayed, above or
# below the stopping curve; an early trigger is always early and a drained layer always below
# theta2 (science.likelihood.contamination).
TWO_SIDED_TERMS = (Term.STOP,)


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


def log_phi(z):
    return special.log_ndtr(z)


def _mills(z):
    """phi(z) / Phi(z), without overflow for z far below 0."""
    return np.exp(-0.5 * z * z - 0.5 * math.log(2.0 * math.pi) - special.log_ndtr(z))


def _curve_terms(p: PlaneData, curve: str, clamp: bool) -> dict:
    """The likelihood terms of one curve of one plane: angle, h, the thickness that flowed
    (stop points: the layer before the avalanche), run label and kind."""
    pts = p.points
    curves = pts["curve"].to_numpy()
    every_run = pts["run"].astype(str).to_numpy()
    chosen = curves == curve
    h = pts["h_mm"].to_numpy(float)[chosen]
    angle = pts["angle_deg"].to_numpy(float)[chosen]
    runs = every_run[chosen]
    if curve == "start":
        # A start at (or one reading above) the previous avalanche's angle: the layer's own
        # trigger lay below the angle already reached (left-censored).
        prev = _previous_in_run(runs, angle)
        clamped = ~np.isnan(prev) & (angle <= prev + 1.5 * p.angle_resolution_deg)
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
        kind = np.where(ident.drained(h), Term.DRAINED, Term.STOP).astype(int)
        avalanche = pts["avalanche"].to_numpy()
        started = curves == "start"
        before = dict(
            zip(
                zip(every_run[started], avalanche[started], strict=True),
                pts["h_mm"].to_numpy(float)[started],
                strict=True,
            )
        )
        keys = zip(runs, avalanche[chosen], strict=True)
        # the thickness that flowed: the layer before the same run's avalanche
        other = np.array([before.get(k, np.nan) for k in keys], dtype=float)
    return {"angle": angle, "h": h, "run": runs, "kind": kind, "other": other}


def _previous_in_run(runs: np.ndarray, values: np.ndarray) -> np.ndarray:
    """Each value's predecessor among the earlier rows of the same run (NaN for a run's first)."""
    codes = np.unique(runs, return_inverse=True)[1].ravel()
    order = np.argsort(codes, kind="stable")
    shifted = np.full(values.size, np.nan)
    if values.size:
        same = codes[order][1:] == codes[order][:-1]
        shifted[1:] = np.where(same, values[order][:-1], np.nan)
    out = np.empty(values.size)
    out[order] = shifted
    return out


def _n_exact(terms: dict) -> int:
    return int(np.isin(terms["kind"], EXACT_TERMS).sum())


@dataclass(frozen=True)
class CurveSlot:
    """One (plane, curve) of a series: whether it is fitted, and why not; and its drained stop
    points and runs held at the tilt limit, counted whether it is fitted or not (the fits row,
    its reason and the series' summary count the same ones)."""

    plane: str
    curve: str
    fitted: bool
    reason: str = ""
    n_drained: int = 0
    n_tilt_limit: int = 0


def _slot(plane: str, curve: str, terms: dict, reason: str) -> CurveSlot:
    kind = terms["kind"]
    return CurveSlot(
        plane,
        curve,
        not reason,
        reason,
        int((kind == Term.DRAINED).sum()),
        int((kind == Term.TILT_LIMIT).sum()),
    )


def _curve_slots(planes: list[PlaneData], bottom: PlaneData, terms: dict, curves) -> dict:
    """Which curves can be fitted: the bottom curve with its three parameters, then each fakir
    curve with its theta1 (ident.too_few_points, the rule both fits share); a fakir curve whose
    reference is unfitted is not fitted either.  {(plane, curve): CurveSlot}, curve by curve,
    the bottom plane first."""
    slots = {}
    for c in curves:
        t = terms[(bottom.plane, c)]
        n_drained = int((t["kind"] == Term.DRAINED).sum())
        why = ident.too_few_points(_n_exact(t), n_drained, 3, c)
        if why:
            why = f"{bottom.source}: {why}"
        slots[(bottom.plane, c)] = _slot(bottom.plane, c, t, why or "")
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
            slots[(p.plane, c)] = _slot(p.plane, c, tp, reason)
    return slots


def _resolution_floor_deg(planes: list[PlaneData], slots: dict, sigma_keys: list) -> np.ndarray:
    """The lowest sigma (deg) of each sigma group: the quantisation sd, resolution / sqrt(12),
    of the coarsest angle reading among the planes fitted in it."""
    return np.array(
        [
            max(
                p.angle_resolution_deg
                for p in planes
                if key[0] in ("*", p.plane) and slots[(p.plane, key[1])].fitted
            )
            / math.sqrt(12.0)
            for key in sigma_keys
        ]
    )


# The Design's arrays with one entry per term, in the order of its terms (``Design.restricted``).
_PER_TERM = (
    "curve",
    "fakir",
    "run",
    "angle",
    "h",
    "other",
    "kind",
    "sigma_group",
    "plane_of_term",
    "exact",
    "jac_rows",
    "trunc_rows",
    "contaminable",
    "weight",
)


class Design:
    """The index arrays of every likelihood term of one series, built once per fit."""

    def __init__(self, planes: list[PlaneData], curves, law, options):
        self.law = law
        self.options = options
        self.planes = planes
        self.grain = planes[0].grain_diameter_mm
        bottom = next(p for p in planes if p.x == 0)
        terms = {(p.plane, c): _curve_terms(p, c, options["clamp"]) for p in planes for c in curves}
        self.slots = _curve_slots(planes, bottom, terms, curves)
        self.curves = tuple(c for c in curves if self.slots[(bottom.plane, c)].fitted)
        self.curve_index = {c: i for i, c in enumerate(self.curves)}
        fakir_index = self._index_fakir_curves(planes)
        # One sigma per curve of the series, shared by its planes (module doc).
        self.sigma_keys = [("*", c) for c in self.curves]
        self.sigma_of = {
            (plane, c): self.curve_index[c]
            for (plane, c), slot in self.slots.items()
            if slot.fitted
        }
        self._stack_terms(planes, terms, fakir_index)
        self._count_parameters()
        self._mark_term_rows(options["truncation"])
        self.resolution_floor = _resolution_floor_deg(planes, self.slots, self.sigma_keys)

    def _index_fakir_curves(self, planes: list[PlaneData]) -> dict:
        """The fitted fakir curves, each with its own theta1, and their forest abscissas x;
        returns each one's index among them."""
        self.fakir_keys = [
            (p.plane, c)
            for p in planes
            if p.x > 0
            for c in self.curves
            if self.slots[(p.plane, c)].fitted
        ]
        fakir_index = {k: i for i, k in enumerate(self.fakir_keys)}
        self.fakir_x = np.array(
            [next(p.x for p in planes if p.plane == k[0]) for k in self.fakir_keys]
        )
        return fakir_index

    def _stack_terms(self, planes: list[PlaneData], terms: dict, fakir_index: dict) -> None:
        """Every fitted curve's terms in one set of arrays, plane by plane: each term's curve,
        fakir curve (-1: none), run, data, kind and sigma group; and the series' runs, with
        the relative packing sd each one's logs state (NaN: estimated)."""
        run_index: dict[tuple[str, str], int] = {}
        run_rel_sd = []
        cols = {k: [] for k in ("curve", "fakir", "run", "angle", "h", "other", "kind", "sigma")}
        self.plane_of_term = []
        for p in planes:
            for c in self.curves:
                if not self.slots[(p.plane, c)].fitted:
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

    def _count_parameters(self) -> None:
        """The parameter vector's layout: theta1_inf, theta2, log lambda per curve, theta1 per
        fakir curve (the fixed parameters), then one delta per run."""
        self.n_curves = len(self.curves)
        self.n_fakir = len(self.fakir_keys)
        self.n_runs = len(self.run_keys)
        self.n_fixed = 3 * self.n_curves + self.n_fakir
        self.n_params = self.n_fixed + self.n_runs

    def _mark_term_rows(self, truncation: bool) -> None:
        """Which terms are exact (Gaussian in angle), carry a Jacobian term, or a truncation
        term (``truncation`` False: none does)."""
        self.exact = np.isin(self.kind, EXACT_TERMS)
        self.jac_rows = self.kind == Term.STOP  # stop points also carry a Jacobian term
        # ... and, conditioned on the layer's release, the probability of that release
        self.trunc_rows = np.isin(self.kind, (Term.STOP, Term.DRAINED))
        if not truncation:
            self.trunc_rows[:] = False
        self.contaminable = np.isin(self.kind, CONTAMINABLE_TERMS)
        self.two_sided = np.isin(self.kind, TWO_SIDED_TERMS)
        # Each term's weight in the fit: 1 - its outlier probability (all 1 without a mixture).
        self.weight = np.ones(self.kind.size)

    def row_weights(self) -> np.ndarray | None:
        """The square roots of the terms' weights on every residual row (the point, its
        Jacobian and truncation pseudo-residuals; the runs' penalties 1); None when all are 1."""
        if np.all(self.weight == 1.0):
            return None
        w = np.sqrt(self.weight)
        return np.concatenate([w, w[self.jac_rows], w[self.trunc_rows], np.ones(self.n_runs)])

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
        return self.differences_at(*self.point_curves(v))

    def differences_at(self, theta1, theta2, lam, delta):
        """``differences`` from every term's own parameters (``point_curves``' four arrays):
        each term's are its own function of its row alone."""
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
            out[censored] = np.sqrt(2.0 * np.maximum(-log_phi(out[censored]), 0.0))
            jac = np.sqrt(2.0 * np.maximum(_LOG_OFFSET - log_slope + delta_jac, 0.0))
            zt = d_trunc / s[self.trunc_rows]
            trunc = np.sqrt(2.0 * np.maximum(_LOG_OFFSET + log_phi(zt), 0.0))
        penalty = self.unpack(v)[2] / run_sd
        r = np.concatenate([out, jac, trunc, penalty])
        r = np.where(np.isfinite(r), r, 1e3)
        w = self.row_weights()
        return r if w is None else r * w

    def restricted(self, terms: np.ndarray) -> Design:
        """The design of some of its terms (a mask over them), every parameter kept: its
        ``residuals`` are those terms' rows (point, Jacobian, truncation), each
        as the whole design computes it, then every run's penalty.  The terms' weights are
        copied as they are now: a design made once per use."""
        sub = copy.copy(self)
        for name in _PER_TERM:
            setattr(sub, name, getattr(self, name)[terms])
        return sub

    def term_rows(self) -> np.ndarray:
        """The rows of ``residuals`` that belong to each term (n_terms x 3, -1: none): its own,
        its Jacobian pseudo-residual (a stop point) and its truncation term (a stop or drained
        point)."""
        n = self.n_points
        n_jac = int(self.jac_rows.sum())
        jac = np.full(n, -1)
        jac[self.jac_rows] = n + np.arange(n_jac)
        trunc = np.full(n, -1)
        trunc[self.trunc_rows] = n + n_jac + np.arange(int(self.trunc_rows.sum()))
        return np.stack([np.arange(n), jac, trunc], axis=1)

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
        w = self.row_weights()
        r = self.residuals(v, sigma, run_sd, diffs)
        if w is not None:
            r = r / np.where(w > 0, w, 1.0)  # the terms' own residuals: weighted at the end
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
        if w is not None:
            r, vals = r * w, vals * w[:, None]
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
