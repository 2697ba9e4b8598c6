"""The paper's least-squares fits and their profile intervals against lmfit, the reference.

The pipeline solves each curve's least squares itself (``science.curves.least_squares``: MINPACK
on the law's exact Jacobian) and profiles each parameter itself (``science.curves.intervals``,
the F-test profile): docs/speed.md says why it does not import lmfit when it runs. Here, on every
bundled curve with two or more free parameters (both curves of every plane without nails), the
same points are fitted by ``lmfit.minimize`` from the same start and profiled by
``lmfit.conf_interval``. The project's solver run to convergence finds lmfit's optimum to 1e-6
deg (log lambda to 1e-6); the optimum it reports, stopped by its tolerance on chi2, is within
1e-4 of a standard error of it; every profile interval end agrees to 1e-4 of the width.

The pipeline's profile compares the rise of chi2 with the scatter sigma it was given (the
independent scatter, floored at the reading: ``science.curves.fits``), lmfit's default with
chi2 / dof; both are checked, the first through ``conf_interval``'s ``prob_func`` (the same
F(1, dof) test at that sigma).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from conftest import REPO

from fakirplane.io.logs import load_dataset
from fakirplane.science import law as law_mod
from fakirplane.science.curves import fits, intervals
from fakirplane.science.curves.least_squares import CurveData, fit_curve, law_parameters
from fakirplane.science.thickness.weighings import thickness_points

lmfit = pytest.importorskip("lmfit")

LAW = "hyperbolic"  # config/config.yaml's law
CURVES = ("start", "stop")
THETA_TOL_DEG = 1e-6
STOPPING_TOL_OF_SE = 1e-4
END_TOL_OF_WIDTH = 1e-4
BOTTOMS = sorted(p.parent.name for p in (REPO / "raw_data").glob("*_bottom/dataset.yaml"))


def test_every_bottom_dataset_is_compared():
    assert len(BOTTOMS) == 7, BOTTOMS  # one plane without nails per bundled grain size


def residual_deg(params, data: CurveData) -> np.ndarray:
    """The angle residuals of eq. (1), written from the law alone (lmfit's parameters)."""
    v = params.valuesdict()
    model = law_mod.theta_from_h(
        data.h, v["theta1_deg"], v["theta2_deg"], math.exp(v["log_lambda_mm"]), data.law
    )
    return data.angle - model


def lmfit_parameters(start) -> lmfit.Parameters:
    params = lmfit.Parameters()
    for p in start.values():
        params.add(p.name, value=p.value, min=p.lower, max=p.upper, vary=p.fitted)
    return params


@pytest.fixture(scope="module", params=BOTTOMS)
def bottom_points(request):
    dataset = load_dataset(Path(REPO / "raw_data" / request.param))
    return request.param, dataset.metadata, thickness_points(dataset)


def project_fit(points, metadata, curve):
    """The pipeline's fit of one curve: its optimum, its points with the sigma it profiles at,
    and the degrees of freedom, with the reported values it makes."""
    sel = points[points["curve"] == curve]
    rel = sel["h_rel_sd_run"].to_numpy(float)
    pts = fits.fit_input(
        sel["angle_deg"],
        sel["h_mm"],
        sel["run"].to_numpy(),
        rel if np.all(np.isfinite(rel)) else None,
        float(metadata["angle_resolution_deg"]),
        curve,
        "points",
    )
    start = fits.start_values(pts.angle, pts.h, LAW)
    params = law_parameters(start["theta1_deg"], start["theta2_deg"], start["lambda_mm"])
    dof = pts.angle.size - len(params.free())
    data, res, _, _ = fits._fit_with_sigma(params, pts, LAW, dof, True)
    reported = fits.fit_bottom(
        sel["angle_deg"],
        sel["h_mm"],
        run=sel["run"].to_numpy(),
        curve=curve,
        law=LAW,
        method="profile",
        h_rel_sd_run=rel if np.all(np.isfinite(rel)) else None,
        angle_resolution_deg=float(metadata["angle_resolution_deg"]),
    )
    # The optimum compared is the one the pipeline reports.
    assert reported.values == {
        "theta1_deg": res.params["theta1_deg"].value,
        "theta2_deg": res.params["theta2_deg"].value,
        "lambda_mm": math.exp(res.params["log_lambda_mm"].value),
    }
    return params, data, res, dof


def jacobian(params, data: CurveData) -> np.ndarray:
    """d residual / d varying parameter, from the law's exact gradient (lmfit's ``Dfun``)."""
    v = params.valuesdict()
    _, *grads = law_mod.theta_gradient(
        data.h, v["theta1_deg"], v["theta2_deg"], math.exp(v["log_lambda_mm"]), data.law
    )
    column = dict(zip(("theta1_deg", "theta2_deg", "log_lambda_mm"), grads, strict=True))
    varying = [name for name, p in params.items() if p.vary]
    return -np.column_stack([np.broadcast_to(column[k], data.h.shape) for k in varying])


def lmfit_optimum(params, data: CurveData):
    """lmfit's optimum from the same start, converged to the last digits: MINPACK on the exact
    Jacobian (on finite differences, lmfit's own default, it stops 7e-6 deg away)."""
    tight = {"xtol": 1e-14, "ftol": 1e-14, "gtol": 1e-14}
    out = lmfit.minimize(
        residual_deg, lmfit_parameters(params), args=(data,), Dfun=jacobian, **tight
    )
    assert out.success, out.message
    return out


@pytest.mark.parametrize("curve", CURVES)
def test_the_solver_converged_finds_lmfits_optimum(bottom_points, curve):
    """The project's solver on its own residuals and Jacobian, run to convergence, and lmfit's
    optimum: the same to 1e-6 deg (and 1e-6 in log lambda)."""
    name, metadata, points = bottom_points
    params, data, _, _ = project_fit(points, metadata, curve)
    reference = lmfit_optimum(params, data)
    ours = fit_curve(params, data, xtol=1e-15, ftol=1e-15)
    for key in ("theta1_deg", "theta2_deg", "log_lambda_mm"):
        assert ours.params[key].value == pytest.approx(
            reference.params[key].value, abs=THETA_TOL_DEG
        ), (name, curve, key)


@pytest.mark.parametrize("curve", CURVES)
def test_the_reported_optimum_is_lmfits_within_its_stopping_rule(bottom_points, curve):
    """The optimum the pipeline reports stops when a step lowers chi2 by less than
    ``least_squares.FTOL`` of it: within 1e-4 of a standard error of lmfit's converged optimum
    (at most 3.6e-5 se, 1.7e-5 deg, measured on these curves), its chi2 the same to 1e-9."""
    name, metadata, points = bottom_points
    params, data, res, _ = project_fit(points, metadata, curve)
    reference = lmfit_optimum(params, data)
    for key in ("theta1_deg", "theta2_deg", "log_lambda_mm"):
        assert res.params[key].value == pytest.approx(
            reference.params[key].value, abs=STOPPING_TOL_OF_SE * res.params[key].se
        ), (name, curve, key)
    assert res.sum_of_squares == pytest.approx(reference.chisqr, rel=1e-9)


def lmfit_profile(params, data: CurveData, sigma_deg: float | None) -> dict:
    """lmfit's 95 % profile interval of each free parameter (the internal scale), its F(1, dof)
    test on chi2 / dof (lmfit's default) or, at a known sigma, on sigma^2."""
    from scipy import stats

    minimizer = lmfit.Minimizer(
        residual_deg, lmfit_parameters(params), fcn_args=(data,), xtol=1e-13, ftol=1e-13
    )
    best = minimizer.minimize(method="leastsq")

    def at_sigma(best_fit, held_fit):
        rise = (held_fit.chisqr - best_fit.chisqr) / sigma_deg**2
        return stats.f.cdf(rise, best_fit.nvarys - held_fit.nvarys, best_fit.nfree)

    found = lmfit.conf_interval(
        minimizer, best, sigmas=[0.95], prob_func=None if sigma_deg is None else at_sigma
    )
    return {key: (ends[0][1], ends[-1][1]) for key, ends in found.items()}


@pytest.mark.parametrize("known_sigma", [True, False], ids=["pipeline_sigma", "chi2_over_dof"])
@pytest.mark.parametrize("curve", CURVES)
def test_the_profile_intervals_are_lmfits(bottom_points, curve, known_sigma):
    name, metadata, points = bottom_points
    params, data, res, dof = project_fit(points, metadata, curve)
    if not known_sigma:
        data = CurveData(data.h, data.angle, data.law)  # sigma from the residuals
    ours, reasons, _ = intervals.ci_profile(data, res, res.free, dof)
    assert not reasons, (name, curve, reasons)
    reference = lmfit_profile(params, data, data.sigma_deg)
    for name_, key in (("theta1", "theta1_deg"), ("theta2", "theta2_deg")):
        lo, hi = ours[name_]
        width = hi - lo
        assert width > 0
        assert lo == pytest.approx(reference[key][0], abs=END_TOL_OF_WIDTH * width), (name, key)
        assert hi == pytest.approx(reference[key][1], abs=END_TOL_OF_WIDTH * width), (name, key)
    lo, hi = (math.log(v) for v in ours["lambda"])  # profiled on log lambda, reported in mm
    width = hi - lo
    assert lo == pytest.approx(reference["log_lambda_mm"][0], abs=END_TOL_OF_WIDTH * width)
    assert hi == pytest.approx(reference["log_lambda_mm"][1], abs=END_TOL_OF_WIDTH * width)
