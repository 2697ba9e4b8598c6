"""The run effects' Laplace approximation beyond their joint mode.

The series likelihood (``science.likelihood.series``) integrates each run's shared thickness
factor delta_r by its joint mode with the parameters: it minimises
F(theta, delta) = 1/2 sum r_i^2 over both.  The Laplace approximation of the integral over the
run effects is that mode *plus* half the sum over runs of log H_r, H_r the curvature of F in
delta_r (the second derivative of its share of the objective).  The joint mode
leaves that term out; where H_r depends on the curves' parameters (the slope of a curve at
its thin end grows with theta2) it shifts their estimate, theta2 high.  ``laplace_mode`` moves
the fit from the joint mode to the mode with the term by Newton steps (the reported fit:
``apply_run_effects``, ``likelihood.run_effects`` in the config); ``laplace_step`` is the first
such step alone, by the fit's covariance.

Pure functions: a fitted design and its values in, values out.
"""

from __future__ import annotations

import numpy as np

from .held import held_gradient, held_rows_that_count
from .solver import followed_gradient
from .tries import tries_gradient, try_rows_that_count

# The central-difference step of each run's effect in its curvature, as a share of the run's
# packing sd (the parameters' is the solver's GRADIENT_STEP).
_RUN_STEP = 0.02


def _run_of_row(design) -> np.ndarray:
    """The run of every row of ``design.residuals``: a point's own, its Jacobian's and its
    truncation term's rows, then one penalty row per run (the rows' order there)."""
    run = design.run
    penalty = np.arange(design.n_runs)
    return np.concatenate([run, run[design.jac_rows], run[design.trunc_rows], penalty])


def _run_shifted(design, v, step) -> list[np.ndarray]:
    """``v`` with every run's effect moved up by ``step`` (each run's own), as it is, and down:
    the three points of the curvatures' central difference."""
    shifted = []
    for sign in (1.0, 0.0, -1.0):
        w = np.array(v, dtype=float)
        w[design.n_fixed :] += sign * step
        shifted.append(w)
    return shifted


def _half_log_second_difference(up, mid, down, step) -> np.ndarray:
    """Half of log H_r from each run's share of the objective at ``_run_shifted``'s three
    points (its effect up by ``step``, as it is, down): the central second difference."""
    return 0.5 * np.log((up - 2.0 * mid + down) / step**2)


def _curvatures_of(design, residual_sets, run_of_row, step) -> np.ndarray:
    """Half of log H_r of every run from the residuals at ``_run_shifted``'s three points."""
    shares = [np.bincount(run_of_row, 0.5 * r**2, design.n_runs) for r in residual_sets]
    return _half_log_second_difference(*shares, step)


def half_log_curvatures(design, v, sigma, run_sd) -> np.ndarray:
    """Half of log H_r of every run at ``v``: H_r the second derivative of the run's
    share of the objective, F_r = 1/2 sum of its rows' squared residuals, in its effect (a
    central difference; every row depends on one run's effect, so all are stepped at once).
    Not the Gauss-Newton curvature: a censored term's pseudo-residual is not linear in delta,
    and the integral follows the true curvature (``tests/test_laplace.py``)."""
    step = _RUN_STEP * run_sd
    residual_sets = [design.residuals(w, sigma, run_sd) for w in _run_shifted(design, v, step)]
    return _curvatures_of(design, residual_sets, _run_of_row(design), step)


def half_log_curvature(design, v, sigma, run_sd) -> float:
    """Half the sum over runs of log H_r at ``v`` (``half_log_curvatures``)."""
    return float(np.sum(half_log_curvatures(design, v, sigma, run_sd)))


class _NearCurvatures:
    """``half_log_curvatures`` at vectors near ``base``, cheaper: of each vector, only the rows
    of the terms that the parameters where it differs from the base enter (a curve's, or a fakir
    plane's theta1's; every term, and the runs' penalties, where its run effects differ) are
    computed again, every vector's at once (``many``), every other row's residual being the
    base's.  Each residual is a function of its own row alone, so the result is the whole
    computation's to the bit (``tests/test_laplace.py``)."""

    def __init__(self, design, base, sigma, run_sd):
        self.design, self.sigma, self.run_sd = design, sigma, run_sd
        self.base = np.array(base, dtype=float)
        self.step = _RUN_STEP * run_sd
        self.run_of_row = _run_of_row(design)
        # each term's fixed parameters (theta1, its curve's or fakir plane's; theta2; log
        # lambda) and its run's effect, as columns of the parameter vector
        self.term_columns = np.column_stack(design.columns(np.arange(design.n_points)))
        # where each term's Jacobian and truncation rows lie in ``residuals`` (where it has them)
        _, self.jac_row, self.trunc_row = design.term_rows().T
        # _residuals starts from the base's residuals; for the base itself every row is
        # recomputed (whole), so a placeholder of their shape stands in until then
        self.base_residuals = np.zeros((3, self.run_of_row.size))
        self.base_residuals = self._residuals(*self._points([self.base], whole=True))

    def __call__(self, v) -> np.ndarray:
        return self.many(np.asarray(v, dtype=float)[None, :])[0]

    def _points(self, vectors, whole=False):
        """Every vector at its three run-shifted points (``_run_shifted``) and the terms that
        each recomputes (``whole``: every one): (the points, each one's base point 0-2, the
        terms, each term's point, whether each point's run effects differ from the base's)."""
        design, n = self.design, self.design.n_fixed
        points, base_of_point, terms, point_of_term, moved = [], [], [], [], []
        for v in vectors:
            changed = np.flatnonzero(v != self.base)
            runs_moved = whole or bool(changed.size and changed[-1] >= n)
            chosen = np.flatnonzero(
                runs_moved | np.isin(self.term_columns[:, :3], changed).any(axis=1)
            )
            for j, w in enumerate(_run_shifted(design, v, self.step)):
                point_of_term.append(np.full(chosen.size, len(points)))
                points.append(w)
                base_of_point.append(j)
                terms.append(chosen)
                moved.append(runs_moved)  # its penalties differ from the base point's
        terms, point_of_term = np.concatenate(terms), np.concatenate(point_of_term)
        return np.array(points), base_of_point, terms, point_of_term, np.array(moved)

    def _residuals(self, points, base_of_point, terms, point_of, moved) -> np.ndarray:
        """``design.residuals`` at every point (rows), from ``_points``."""
        design = self.design
        sub = design.restricted(terms)
        cols = self.term_columns[terms]
        d = sub.differences_at(
            points[point_of, cols[:, 0]],
            points[point_of, cols[:, 1]],
            np.exp(points[point_of, cols[:, 2]]),
            points[point_of, cols[:, 3]],
        )
        recomputed = sub.residuals(self.base, self.sigma, self.run_sd, d)  # penalties apart
        jac, trunc = sub.jac_rows, sub.trunc_rows
        rows = np.concatenate([terms, self.jac_row[terms[jac]], self.trunc_row[terms[trunc]]])
        row_point = np.concatenate([point_of, point_of[jac], point_of[trunc]])
        residuals = self.base_residuals[base_of_point]
        residuals[row_point, rows] = recomputed[: rows.size]
        if np.any(moved):  # the penalties (weight 1), as ``design.residuals`` has them
            penalty = points[moved, design.n_fixed :] / self.run_sd
            residuals[moved, -design.n_runs :] = np.where(np.isfinite(penalty), penalty, 1e3)
        return residuals

    def many(self, vectors) -> np.ndarray:
        """``half_log_curvatures`` at each row of ``vectors`` (one row of runs each)."""
        residuals = self._residuals(*self._points(vectors))
        n_points, n_runs = residuals.shape[0], self.design.n_runs
        bins = (np.arange(n_points)[:, None] * n_runs + self.run_of_row).ravel()
        shares = np.bincount(bins, (0.5 * residuals**2).ravel(), n_points * n_runs)
        shares = shares.reshape(-1, 3, n_runs)
        return _half_log_second_difference(shares[:, 0], shares[:, 1], shares[:, 2], self.step)


def laplace_gradient(design, values, sigma, run_sd, info=None) -> np.ndarray:
    """The total derivative of ``half_log_curvature`` in the fixed parameters at ``values``
    (the joint mode), the run effects following them at their joint mode: d delta / d theta =
    -H_dd^-1 H_dt from the Gauss-Newton information (``info``, every parameter's J^T J; None:
    computed here).  By central differences (forward ones, at half the residuals, move the
    step by 1-2 % of itself on the bundled series); in the run effects all at once, each run's
    H_r depending on its own effect only (``solver.followed_gradient``); a fixed parameter's
    steps recompute only the rows of the terms it enters (``_NearCurvatures``)."""
    if info is None:
        jac = design.jacobian(values, sigma, run_sd)
        info = (jac.T @ jac).toarray()
    near = _NearCurvatures(design, values, sigma, run_sd)

    def totals(vectors):
        return [float(np.sum(each)) for each in near.many(vectors)]

    return followed_gradient(design, values, totals, near, info)


def laplace_step(design, values, covariance, sigma, run_sd) -> np.ndarray:
    """The fixed parameters (``design.unpack``'s layout) one Newton step from the joint mode
    ``values`` towards the mode of the Laplace approximation: -covariance . g, g from
    ``laplace_gradient``.  ``covariance``: the fixed parameters' covariance at the joint mode
    (the Schur complement of the information, as the fit reports it)."""
    values = np.asarray(values, dtype=float)
    total = laplace_gradient(design, values, sigma, run_sd)
    return values[: design.n_fixed] - np.asarray(covariance) @ total


def noise_of(fit) -> tuple[np.ndarray, np.ndarray]:
    """A fitted series' (``series.SeriesML``) sigma per sigma group and relative packing sd per
    run, as its design's residuals take them."""
    design = fit.design
    sigma = np.empty(len(design.sigma_keys))
    for key, gi in design.sigma_of.items():
        sigma[gi] = fit.sigma_deg[key][0]
    rel_sd = fit.packing["rel_sd"] if fit.packing["estimated"] else 0.0
    return sigma, design.run_rel_sd(rel_sd)


# Newton steps to the Laplace mode stop after one that moved no fixed parameter by more than
# this (deg, or log mm for log lambda).  The steps shrink some twentyfold each (on the bundled
# 0.13 mm series 0.040, 0.0018, 0.00016 deg), so what is then left is near 1e-4 deg, against a
# correction of 0.005-0.04 deg and sds of 0.3-0.6 deg; each step costs 2 n_fixed + 2
# evaluations of the runs' curvatures.  With the held runs' term (whose curvature the steps
# leave out) they shrink more slowly, some fivefold, and may take four.
_MODE_TOL = 2e-3
MODE_STEPS = 6
RUN_EFFECTS = ("laplace", "joint_mode")


def laplace_mode(
    design,
    values,
    sigma,
    run_sd,
    lo,
    hi,
    max_steps=MODE_STEPS,
    laplace=True,
    held=False,
    tries=False,
):
    """The mode of the Laplace approximation of the run effects' integral, started at the joint
    mode ``values``: the minimum over the fixed parameters of F at the run effects' own mode
    plus ``half_log_curvature`` there.  Newton steps on the joint system (the Gauss-Newton
    information of F, the term's total gradient added to the fixed parameters' part), so that
    the run effects follow the parameters to their mode given them; steps clipped to the bounds
    ``lo``, ``hi``.  ``held``: the held runs' failed releases' term (``likelihood.held``) added
    to the objective the same way, and ``tries``: the releases after failed tries' term
    (``likelihood.tries``); ``laplace`` False: those terms alone.  Returns (every value, the
    steps taken)."""
    v = np.asarray(values, dtype=float).copy()
    n = design.n_fixed
    steps, rows = 0, held_rows_that_count(design, v, sigma) if held else None
    tried = try_rows_that_count(design, v, sigma) if tries else None
    while steps < max_steps:
        steps += 1
        r, cols, vals = design.structured(v, sigma, run_sd)
        jtj, jtr = design.normal_equations(cols, vals, r)
        if laplace:
            jtr[:n] += laplace_gradient(design, v, sigma, run_sd, jtj)
        if held:  # a log-likelihood gained: the objective, F, loses it
            jtr[:n] -= held_gradient(design, v, sigma, jtj, rows)
        if tries:
            jtr[:n] -= tries_gradient(design, v, sigma, jtj, tried)
        moved = np.clip(v - np.linalg.solve(jtj, jtr), lo, hi)
        change = float(np.max(np.abs(moved[:n] - v[:n])))
        v = moved
        if change < _MODE_TOL:
            break
    return v, steps


def apply_run_effects(
    method, design, values, covariance, sigma, run_sd, bounds, held=False, tries=False
):
    """A series' values as ``method`` integrates its run effects: "joint_mode", as fitted;
    "laplace", moved to ``laplace_mode`` (not where the fit has no covariance: a singular
    information has no Newton step); ``held``: with the held runs' failed releases' term;
    ``tries``: with the releases after failed tries' term.
    Returns (values, a record of what was done: the method, the term, the Newton steps and each
    curve's theta2 less the joint mode's, deg)."""
    steps, moved = 0, np.asarray(values, dtype=float)
    laplace = method == "laplace"
    if (laplace or held or tries) and np.all(np.isfinite(covariance)):
        try:
            moved, steps = laplace_mode(
                design, values, sigma, run_sd, *bounds, laplace=laplace, held=held, tries=tries
            )
        except np.linalg.LinAlgError:  # no Newton step: the joint mode stands, and says so
            steps, moved = 0, np.asarray(values, dtype=float)
    shift = design.unpack(moved)[0][:, 1] - design.unpack(np.asarray(values))[0][:, 1]
    return moved, {
        "method": method if steps and laplace else "joint_mode",
        "held_by_failed_releases": bool(held and steps),
        # recorded where the term was asked for (the default fit's record as it was)
        **({"releases_after_failed_tries": bool(steps)} if tries else {}),
        "newton_steps": steps,
        "theta2_shift_deg": {c: float(shift[i]) for i, c in enumerate(design.curves)},
    }
