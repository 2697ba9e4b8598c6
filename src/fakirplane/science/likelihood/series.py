"""Maximum likelihood of a series: every point of every plane of one grain size in one likelihood.

The model of a log, as the procedure makes it (raw_data/README.md):

- the thickness computed from a run's weighings is the true one times a factor shared by all
  points of that pour, h_obs = h e^(delta_r), delta_r ~ N(0, s^2) with s = sd_phi/phi: a random
  effect per run, integrated by the Laplace approximation (the mode of the parameters with half
  the sum of the runs' log curvatures, reached by Newton steps from their joint mode with the
  run effects: ``likelihood.laplace``; the parameters' covariance is the joint mode's Schur
  complement of the full information, so it carries the error all points of a pour share).
  s is dataset.yaml's packing_fraction_sd / packing_fraction where the log states it (taken
  as known), and is estimated otherwise, one s for the series' datasets that do not state it,
  by restricted maximum likelihood of the runs' shared shifts (``packing_reml``);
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
  own trigger lay below the angle already reached: Phi((angle - theta_start(h))/sigma);
- every one of these but the run ends is, with a share estimated per curve, contaminated
  instead (an early trigger, a layer let out early): a two-component mixture per point fitted
  by expectation-maximisation, each point's outlier probability its responsibility
  (``science.likelihood.contamination``; ``contamination=False`` leaves it out).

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
(``fit_series_ml``); ``fit_likelihood`` fits every series of a list of planes.

A curve the points cannot fit (fewer exact points than its parameters plus one, the rule of
``identifiability.too_few_points``) is left out with its reason, and so are the fakir curves of
a bottom curve left out; every other plane and curve is fitted.  The collapse of the fakir
planes' theta1 onto D d_g / Delta^2 is ``science.collapse.gls``.

The non-Gaussian terms (Jacobian, censoring) enter the least-squares solver as residuals
r = sqrt(2 (c - log L)) with a constant c that keeps them real: their gradient is exact.

Pure functions: data in, results out.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ...domain import CURVES, Catalog, Entry, build_catalog, same_grain
from ...errors import InputError, Problem
from .. import identifiability as ident
from .. import law as law_mod
from ..stats import Z95, exp_or_nan
from . import contamination as mix_mod
from .laplace import RUN_EFFECTS, apply_run_effects
from .solver import (
    STEPS_BETWEEN_NOISE,
    aitken,
    bounds,
    information,
    minimise,
    packing_record,
    packing_reml,
    starts,
    update_sigma,
)
from .terms import (
    MAX_ITERATIONS,
    PACKING_REL_SD_BOUNDS,
    PACKING_REL_SD_START,
    SETTLED,
    Design,
    PlaneData,
    Term,
    plane_data,
)

# The likelihood's data and terms (likelihood.terms) and its solver (likelihood.solver) live
# in their own modules; these are what callers use.
__all__ = [
    "METHOD",
    "PlaneData",
    "SeriesML",
    "Term",
    "canonical_order",
    "collapse_inputs",
    "fit_likelihood",
    "fit_series_ml",
    "plane_data",
    "planes_catalog",
    "series_planes",
]


@dataclass
class SeriesML:
    """The fitted likelihood of one series: values, covariance of the fixed parameters (theta1_inf,
    theta2, log lambda per curve; theta1 of each fakir curve) and bookkeeping."""

    law: str
    design: Design
    values: np.ndarray
    covariance: np.ndarray
    sigma_deg: dict  # (plane, curve) -> sigma
    packing: dict  # the relative packing sd: estimated or stated, value and interval
    success: bool
    message: str
    n_censored: dict
    # The contamination of the series per curve (share, offsets' mean; empty: no mixture) and
    # each term's outlier probability (science.likelihood.contamination).
    contamination: dict = field(default_factory=dict)
    mixture: mix_mod.Mixture | None = None
    # How the run effects were integrated ("laplace", "joint_mode"), the Newton steps to the
    # Laplace mode and how far theta2 of each curve moved from the joint mode (deg).
    run_effects: dict = field(default_factory=dict)

    def outlier_probability(self, plane: PlaneData) -> np.ndarray:
        """The outlier probability of every row of ``plane.points`` (NaN: no mixture)."""
        return mix_mod.point_probabilities(self.design, self.mixture, plane.plane, plane.points)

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
            for c, result in out[p.plane].items():
                if d.slots[(p.plane, c)].fitted and c in self.contamination:
                    result["contamination_share"] = self.contamination[c]["share"]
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
        result["n_drained"] = slot.n_drained  # a curve left out has its drained points too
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
            "lambda": tuple(exp_or_nan(v) for v in normal_interval(log_lam, sds["log_lambda"])),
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


def _first_sigma(design: Design, v: np.ndarray) -> np.ndarray:
    """Each noise level's first guess: its exact terms' rms difference at the starting values,
    not below the angle reading's floor."""
    d0 = design.differences(v)[0]
    return np.array(
        [
            max(
                float(np.sqrt(np.mean(d0[design.exact & (design.sigma_group == gi)] ** 2))),
                design.resolution_floor[gi],
            )
            for gi in range(len(design.sigma_keys))
        ]
    )


def fit_series_ml(
    planes: list[PlaneData],
    law: str = "hyperbolic",
    curves=CURVES,
    truncation: bool = True,
    clamp: bool = True,
    contamination: bool = True,
    run_effects: str = "laplace",
    held_releases: bool = False,
    release_tries: bool = False,
) -> SeriesML:
    """The maximum-likelihood fit of one series' planes (module doc); ``contamination``: each
    point a mixture of its curve's terms and a contaminated component
    (``science.likelihood.contamination``), False: the curve's terms alone; ``run_effects``:
    "laplace" reports the mode of the run effects' Laplace approximation, "joint_mode" their
    joint mode with the parameters (``science.likelihood.laplace``); ``held_releases``: a run
    held at the tilt limit may have been held by failed releases (``likelihood.held``);
    ``release_tries``: a release may have come after failed tries (``likelihood.tries``)."""
    law_mod._check_law(law)
    if run_effects not in RUN_EFFECTS:
        raise ValueError(f"run_effects is one of {RUN_EFFECTS}, not {run_effects!r}")
    _check_series(planes)
    planes = canonical_order(planes)
    design = Design(planes, curves, law, {"truncation": truncation, "clamp": clamp})
    if not design.curves:
        return _unfitted(design, law)
    v = starts(design, law)
    lo, hi = bounds(design)
    v = np.clip(v, lo + 1e-9, hi - 1e-9)
    sigma = _first_sigma(design, v)
    mixture = mix_mod.start_mixture(design, v, sigma) if contamination else None
    estimate_s = bool(design.estimated_runs.any())
    s_est, s_ci, s_at_bound = (PACKING_REL_SD_START, (math.nan, math.nan), False)
    # Alternate a few steps of the parameters at fixed noise levels with the noise levels at
    # fixed parameters, until the noise levels settle; then the parameters to their optimum.
    # The noise levels move towards their fixed point geometrically: every third update is
    # extrapolated to its limit (Aitken's delta-squared, on log sigma and log s).
    history: list[np.ndarray] = []
    for _ in range(MAX_ITERATIONS * 3):
        run_sd = design.run_rel_sd(s_est)
        res = minimise(design, v, sigma, run_sd, lo, hi, max_steps=STEPS_BETWEEN_NOISE)
        v = res.x
        new_sigma, _ = update_sigma(design, res, sigma)
        new_s = s_est
        if estimate_s:
            new_s, s_ci, s_at_bound = packing_reml(design, res, run_sd)
        change = max(
            float(np.max(np.abs(np.log(new_sigma / sigma)))),
            abs(math.log(new_s / s_est)) if estimate_s else 0.0,
        )
        history.append(np.log(np.append(new_sigma, new_s)))
        if len(history) == 3:
            jump = aitken(*history)
            new_sigma = np.maximum(np.exp(jump[:-1]), design.resolution_floor)
            if estimate_s:
                new_s = float(np.clip(np.exp(jump[-1]), *PACKING_REL_SD_BOUNDS))
            history = []
        sigma, s_est = new_sigma, new_s
        if mixture is not None:
            mixture, moved = mix_mod.mixture_step(design, v, sigma, mixture)
            change = max(change, moved)
        if change < SETTLED:
            break
    run_sd = design.run_rel_sd(s_est)
    res = minimise(design, v, sigma, run_sd, lo, hi)
    v = res.x
    try:
        cov = mix_mod.covariance(design, res, information(design, res), mixture)
        cov = cov[: design.n_fixed, : design.n_fixed]
    except np.linalg.LinAlgError:
        cov = np.full((design.n_fixed, design.n_fixed), np.nan)
    _, dof = update_sigma(design, res, sigma)
    # The covariance, the noise levels and the mixture stay the joint mode's.
    v, integrated = apply_run_effects(
        run_effects, design, v, cov, sigma, run_sd, (lo, hi), held_releases, release_tries
    )
    packing = packing_record(design, estimate_s, s_est, s_ci, s_at_bound)
    return SeriesML(
        law=law,
        design=design,
        values=v,
        covariance=cov,
        sigma_deg={key: (float(sigma[gi]), float(dof[gi])) for key, gi in design.sigma_of.items()},
        packing=packing,
        success=bool(res.success),
        message=str(res.message),
        n_censored=censored_counts(design),
        contamination={} if mixture is None else mix_mod.curve_summary(design, mixture),
        mixture=mixture,
        run_effects=integrated,
    )


def censored_counts(design: Design) -> dict:
    """The series' drained stop points and runs held at the tilt limit, those of the curves
    left out included: the sums of its fits rows' counts."""
    slots = design.slots.values()
    return {
        "drained_stop_points": sum(s.n_drained for s in slots),
        "runs_at_tilt_limit": sum(s.n_tilt_limit for s in slots),
    }


def _unfitted(design: Design, law: str) -> SeriesML:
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
        n_censored=censored_counts(design),
    )


def series_planes(planes: list[PlaneData], catalog: Catalog | None = None) -> list[list[PlaneData]]:
    """The planes of each series of the catalog (a bottom group and the fakir groups it is the
    reference of) that has planes here, in the order of their grain sizes, each series in the
    order ``fit_series_ml`` fits it.  A plane's ``plane`` is its group in ``catalog``; None: the
    catalog of the planes' own grain sizes and nails."""
    catalog = catalog or planes_catalog(planes)
    problems = _named_twice(planes) + [
        Problem(p.source, f"plane '{p.plane}' is no fit group of the catalog", _PLANES_FIX)
        for p in planes
        if p.plane not in catalog.groups
    ]
    if problems:
        raise InputError(problems, title="planes and catalog disagree")
    by_group = {p.plane: p for p in planes}
    out = []
    for series in catalog.series_by_grain():
        own = [by_group[g] for g in catalog.series[series] if g in by_group]
        if own:
            out.append(canonical_order(own))
    return out


def _named_twice(planes: list[PlaneData]) -> list[Problem]:
    """A problem for every plane whose name an earlier plane has."""
    seen: set[str] = set()
    problems = []
    for p in planes:
        if p.plane in seen:
            problems.append(Problem(p.source, f"plane '{p.plane}' given twice", _PLANES_FIX))
        seen.add(p.plane)
    return problems


_PLANES_FIX = (
    "give each plane once, named as its fit group (a dataset id, or pooled ids joined by '+')"
)


def planes_catalog(planes: list[PlaneData]) -> Catalog:
    """The catalog of planes given without one: each plane a group of its own, linked to the
    bottom of its grain size by the catalog's rule (``domain.build_catalog``); its refusals are
    reported in terms of the planes."""
    twice = _named_twice(planes)  # in terms of planes, not of the catalog's dataset ids
    if twice:
        raise InputError(twice, title="planes and catalog disagree")
    try:
        return build_catalog(
            Entry(
                p.plane,
                Path(p.plane),
                {
                    "grain_diameter_mm": p.grain_diameter_mm,
                    "nail_diameter_mm": p.nail_diameter_mm,
                    "nail_spacing_mm": p.nail_spacing_mm,
                },
            )
            for p in planes
        )
    except InputError as error:
        # The catalog's fixes speak of folders and the config's options: say it of planes.
        fixes = {
            "missing bottom reference": "give a plane without nails of each grain size that has "
            "fakir planes",
            "duplicate datasets": "give each grain size's plane once (fit the pooled points "
            "of a plane as one PlaneData)",
        }
        raise InputError(
            [Problem("planes", q.message, fixes.get(error.title, q.fix)) for q in error.problems],
            title=error.title,
        ) from None


def canonical_order(planes: list[PlaneData]) -> list[PlaneData]:
    """A series' planes as it is fitted: the plane without nails first, then the fakir planes by
    name, so that the same logs give the same fit whichever order they come in."""
    return sorted(planes, key=lambda p: (p.x > 0, p.plane))


def fit_likelihood(
    planes: list[PlaneData], law: str = "hyperbolic", catalog: Catalog | None = None, **options
) -> list[SeriesML]:
    """Every series of a list of planes fitted by its likelihood: one SeriesML per series of
    ``catalog`` (None: the planes' own, ``planes_catalog``), in the order of their grain sizes."""
    if not planes or all(len(p.points) == 0 for p in planes):
        raise InputError(
            [Problem("datasets", "no points to fit", "give at least one dataset with avalanches")],
            title="nothing to fit",
        )
    return [fit_series_ml(group, law=law, **options) for group in series_planes(planes, catalog)]


def collapse_inputs(fits: list[SeriesML]):
    """The collapse's inputs of several series: keys, x, y and the block-diagonal cov(y) (the
    series are independent)."""
    from ..collapse.gls import stack_inputs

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
        contamination_share=nan,
        dtheta1_dtheta2=nan,
        dtheta1_dlog_lambda=nan,
        reference_uncertainty_included=False,
        settings={},
    )
    return out
