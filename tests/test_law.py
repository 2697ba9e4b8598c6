"""The stability law, eq. (1): round trips and every numerical extreme."""

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from fakirplane.science import law

EPS = np.finfo(float).eps
# Absolute rounding of an angle in radians near 90 degrees: what the forward map can be off by.
DELTA_RAD = 8 * EPS * math.pi / 2

angles = st.floats(min_value=0.5, max_value=89.5)
lambdas = st.floats(min_value=1e-3, max_value=1e3)
log_x = st.floats(min_value=-6.0, max_value=8.0)


def _round_trip_tolerance(theta, theta1, theta2):
    """Relative error of h expected from an angle that is exact to rounding.

    h is proportional to sin(theta2 - theta) / sin(theta - theta1), whose relative sensitivity to
    theta is 1/|theta - theta1| + 1/|theta2 - theta| (radians): the error grows like
    eps * theta / (theta - theta1) near the thick end and like eps * theta / (theta2 - theta)
    near the thin end.
    """
    gap1, gap2 = math.radians(abs(theta - theta1)), math.radians(abs(theta2 - theta))
    return 16 * DELTA_RAD * (1 / gap1 + 1 / gap2) + 64 * EPS


@settings(max_examples=300, deadline=None)
@given(theta1=angles, theta2=angles, lam=lambdas, lx=log_x, which=st.sampled_from(law.LAWS))
def test_round_trip_h_theta_h(theta1, theta2, lam, lx, which):
    assume(abs(theta2 - theta1) > 1e-3)
    h = lam * 10.0**lx
    theta = law.theta_from_h(h, theta1, theta2, lam, which)
    lo, hi = min(theta1, theta2), max(theta1, theta2)
    # The forward map may land a few ulps past theta1 when it is within rounding of it.
    slack = 4 * EPS * hi
    assert lo - slack <= theta <= hi + slack
    # Where the forward map is within rounding of an end point, h is not recoverable by design.
    assume(lo < theta < hi and theta != theta1 and theta != theta2)
    back = law.h_from_theta(theta, theta1, theta2, lam, which)
    tol = _round_trip_tolerance(theta, theta1, theta2)
    assert back == pytest.approx(h, rel=tol)


@settings(max_examples=200, deadline=None)
@given(theta1=angles, theta2=angles, lam=lambdas, which=st.sampled_from(law.LAWS))
def test_h_zero_gives_theta2_and_tan_matches(theta1, theta2, lam, which):
    assert law.theta_from_h(0.0, theta1, theta2, lam, which) == pytest.approx(theta2, abs=1e-10)
    tan = law.tan_theta_from_h(0.0, theta1, theta2, lam, which)
    assert tan == pytest.approx(math.tan(math.radians(theta2)), rel=1e-12)


@pytest.mark.parametrize("which", law.LAWS)
def test_huge_h_over_lambda_gives_theta1_without_overflow(which):
    x = np.array([1e3, 1e6, 1e9, 1e12, 1e300, np.inf])
    with np.errstate(over="raise", divide="raise", invalid="raise"):
        theta = law.theta_from_h(x * 0.7, 22.0, 47.0, 0.7, which)
        tan = law.tan_theta_from_h(x * 0.7, 22.0, 47.0, 0.7, which)
    assert np.all(np.isfinite(theta))
    # Hyperbolic: theta - theta1 ~ (theta2 - theta1 term) / x, so 1e12 is theta1 to ~1e-10 deg.
    assert theta[3] == pytest.approx(22.0, abs=1e-9)
    assert theta[-1] == 22.0 and theta[-2] == pytest.approx(22.0, abs=1e-12)
    assert np.all(np.diff(theta) <= 0)  # monotone towards theta1, no cancellation wiggle
    assert tan[-1] == pytest.approx(math.tan(math.radians(22.0)), rel=1e-15)


def test_hyperbolic_tail_is_exact_not_cancelled():
    # theta - theta1 at h/lambda = 1e12 must be the analytic 1e-12 * d theta / d tan * span,
    # not zero or noise from tan(theta) - tan(theta1).
    t1, t2 = 22.0, 47.0
    theta = law.theta_from_h(1e12, t1, t2, 1.0)
    span = math.tan(math.radians(t2)) - math.tan(math.radians(t1))
    expected = math.degrees(span * 1e-12 * math.cos(math.radians(t1)) ** 2)
    assert theta - t1 == pytest.approx(expected, rel=1e-3)


@pytest.mark.parametrize("which", law.LAWS)
def test_lambda_to_zero(which):
    with np.errstate(over="raise", divide="raise", invalid="raise"):
        thick = law.theta_from_h(1.0, 20.0, 40.0, np.array([1e-300, 0.0]), which)
        at_zero = law.theta_from_h(0.0, 20.0, 40.0, 0.0, which)
    assert thick == pytest.approx([20.0, 20.0], abs=1e-12)
    assert at_zero == pytest.approx(40.0)
    # Inverse with lambda = 0: every angle inside the interval is reached at h = 0 (a step),
    # theta1 itself still at +inf.
    h = law.h_from_theta(np.array([25.0, 39.0, 20.0]), 20.0, 40.0, 0.0, which)
    assert h[0] == 0.0 and h[1] == 0.0 and np.isposinf(h[2])


@pytest.mark.parametrize("which", law.LAWS)
def test_lambda_infinite_is_theta2_at_every_finite_thickness(which):
    # The bottom weighs everywhere: theta2 at any finite h, not NaN (inf / inf).
    h = np.array([0.0, 1e-6, 1.0, 1e6, 1e300])
    with np.errstate(over="raise", divide="raise", invalid="raise"):
        theta = law.theta_from_h(h, 20.0, 40.0, np.inf, which)
        tan = law.tan_theta_from_h(h, 20.0, 40.0, np.inf, which)
    assert theta == pytest.approx(np.full(h.size, 40.0), abs=1e-12)
    assert tan == pytest.approx(np.full(h.size, math.tan(math.radians(40.0))), rel=1e-15)
    assert law.theta_from_h(3.0, 40.0, 20.0, np.inf, which) == pytest.approx(20.0)
    # h = lambda = inf is undetermined; the inverse needs an infinite layer below theta2 and
    # is undetermined at theta2 itself (every finite h sits there).
    assert np.isnan(law.theta_from_h(np.inf, 20.0, 40.0, np.inf, which))
    inverse = law.h_from_theta(np.array([25.0, 39.9, 40.0]), 20.0, 40.0, np.inf, which)
    assert np.isposinf(inverse[:2]).all() and np.isnan(inverse[2])


@pytest.mark.parametrize("which", law.LAWS)
def test_inverse_goes_cleanly_to_infinity_at_theta1(which):
    gaps = np.array([1e-2, 1e-4, 1e-6, 1e-9, 1e-12])
    h = law.h_from_theta(20.0 + gaps, 20.0, 40.0, 0.5, which)
    assert np.all(np.isfinite(h)) and np.all(np.diff(h) > 0)
    if which == "hyperbolic":
        # h ~ lambda * (theta2 - theta1 term) / gap: one decade of gap is one decade of h.
        assert h[1] / h[0] == pytest.approx(100, rel=1e-3)
    assert np.isposinf(law.h_from_theta(20.0, 20.0, 40.0, 0.5, which))
    assert law.h_from_theta(40.0, 20.0, 40.0, 0.5, which) == 0.0


@pytest.mark.filterwarnings("error")
@pytest.mark.parametrize("which", law.LAWS)
def test_outside_interval_is_nan_without_warnings(which):
    theta = np.array([10.0, 19.999, 40.001, 60.0, -5.0, 90.0, 120.0, np.nan])
    h = law.h_from_theta(theta, 20.0, 40.0, 0.5, which)
    assert np.all(np.isnan(h))
    # Degenerate law, invalid angles and negative lambda or h are NaN too, quietly.
    assert np.isnan(law.h_from_theta(30.0, 30.0, 30.0, 0.5, which))
    assert np.isnan(law.h_from_theta(30.0, 20.0, 40.0, -1.0, which))
    assert np.isnan(law.theta_from_h(-1.0, 20.0, 40.0, 0.5, which))
    assert np.isnan(law.theta_from_h(1.0, 20.0, 95.0, 0.5, which))


@pytest.mark.parametrize("which", law.LAWS)
def test_theta1_above_theta2_is_allowed(which):
    # A dense forest may lift theta1 above theta2: the curve then rises with h.
    h = np.array([0.0, 0.1, 1.0, 10.0, 1e6])
    theta = law.theta_from_h(h, 50.0, 40.0, 1.0, which)
    assert theta[0] == pytest.approx(40.0) and theta[-1] == pytest.approx(50.0, abs=1e-4)
    assert np.all(np.diff(theta) > 0)
    back = law.h_from_theta(theta[1:4], 50.0, 40.0, 1.0, which)
    assert back == pytest.approx(h[1:4], rel=1e-10)
    assert np.isnan(law.h_from_theta(55.0, 50.0, 40.0, 1.0, which))


@pytest.mark.parametrize("which", law.LAWS)
def test_angles_near_90_degrees(which):
    t1, t2 = 89.9, 89.99
    h = np.array([0.01, 0.5, 3.0, 8.0])
    with np.errstate(over="raise", divide="raise", invalid="raise"):
        theta = law.theta_from_h(h, t1, t2, 0.5, which)
        back = law.h_from_theta(theta, t1, t2, 0.5, which)
    assert np.all((theta > t1) & (theta < t2))
    tol = max(_round_trip_tolerance(t, t1, t2) for t in theta)
    assert back == pytest.approx(h, rel=tol)


def test_vectorised_and_scalar_shapes():
    h = np.linspace(0, 10, 7)
    theta = law.theta_from_h(h, 20.0, 40.0, 0.5)
    assert theta.shape == (7,)
    assert isinstance(law.theta_from_h(1.0, 20.0, 40.0, 0.5), float)
    grid = law.h_from_theta(theta[:, None], 20.0, np.array([40.0, 45.0]), 0.5)
    assert grid.shape == (7, 2)


def test_laws_coincide_at_small_h_and_differ_in_the_tail():
    t1, t2, lam = 20.0, 40.0, 1.0
    hyp = law.tan_theta_from_h(1e-4, t1, t2, lam, "hyperbolic")
    exp = law.tan_theta_from_h(1e-4, t1, t2, lam, "exponential")
    assert hyp - exp == pytest.approx(0.0, abs=1e-8)  # both 1 - x + O(x^2)
    far_h = law.theta_from_h(10.0, t1, t2, lam, "hyperbolic") - t1
    far_e = law.theta_from_h(10.0, t1, t2, lam, "exponential") - t1
    assert far_h > 100 * far_e  # 1/(1+x) relaxes algebraically, exp(-x) exponentially


def test_unknown_law_is_rejected():
    with pytest.raises(ValueError, match="unknown law"):
        law.theta_from_h(1.0, 20.0, 40.0, 0.5, "linear")


def test_the_scalar_path_gives_the_array_paths_bits_edge_cases_included():
    """theta_from_h and h_from_theta on scalars (the bench's loop) take a math-module path; it
    must give exactly the numbers of the array path, NaNs and infinities in the same places."""
    import itertools

    rng = np.random.default_rng(3)
    thicknesses = [0.0, 1e-12, 0.3, 2.0, 1e6, math.inf, -1.0, math.nan]
    lambdas = [0.0, 1e-9, 0.7, 1e9, math.inf, -0.5, math.nan]
    angle_pairs = [(21.0, 32.0), (32.0, 21.0), (25.0, 25.0), (0.0, 89.9), (-1.0, 30.0)]
    angle_pairs += [(20.0, 90.0)]
    for name in law.LAWS:
        cases = list(itertools.product(thicknesses, lambdas, angle_pairs))
        cases += [
            (float(h), float(lam), (float(a), float(a + d)))
            for h, lam, a, d in zip(
                rng.exponential(2.0, 400),
                rng.uniform(0.01, 3.0, 400),
                rng.uniform(5.0, 60.0, 400),
                rng.uniform(-10.0, 25.0, 400),
                strict=True,
            )
        ]
        for h, lam, (a1, a2) in cases:
            scalar = law.theta_from_h(h, a1, a2, lam, name)
            array = float(law.theta_from_h(np.array([h]), a1, a2, lam, name)[0])
            assert isinstance(scalar, float)
            assert scalar == array or (math.isnan(scalar) and math.isnan(array)), (h, lam, a1, a2)
            theta = a1 + (a2 - a1) * (h % 1.0 if math.isfinite(h) else 0.5)
            for th in (theta, a1, a2, a1 - 1.0, 95.0):
                scalar = law.h_from_theta(th, a1, a2, lam, name)
                array = float(law.h_from_theta(np.array([th]), a1, a2, lam, name)[0])
                same = scalar == array or (math.isnan(scalar) and math.isnan(array))
                assert same, (th, a1, a2, lam, name, scalar, array)


def test_eq3_on_scalars_and_arrays_is_the_same_number():
    """theta1_on_plane_deg: tan theta1(Delta) = tan theta1_inf + delta, bit for bit the same
    through the math module (scalars) and numpy (arrays)."""
    rng = np.random.default_rng(5)
    inf = rng.uniform(10.0, 40.0, 200)
    delta = rng.uniform(0.0, 0.3, 200)
    arrays = law.theta1_on_plane_deg(inf, delta)
    pairs = zip(inf, delta, strict=True)
    scalars = np.array([law.theta1_on_plane_deg(float(a), float(b)) for a, b in pairs])
    assert np.array_equal(arrays, scalars)
    np.testing.assert_allclose(np.tan(np.radians(arrays)), np.tan(np.radians(inf)) + delta)
    assert law.theta1_on_plane_deg(25.0, 0.0) == 25.0
