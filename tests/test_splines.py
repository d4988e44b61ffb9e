"""Clamped cubic spline bases against scipy, closed forms, continuity and finite differences."""

import dataclasses

import numpy as np
import pytest
from scipy.interpolate import CubicSpline

from optimise.splines import END_TOLERANCE, SplineBasis, evaluate, spline_basis, spline_basis_normalised

N_KNOTS = [2, 3, 4, 5, 6]
DURATIONS = [0.07, 0.45, 1.0, 3.2]
REL_TOL = 1e-10
FD_STEP = 1e-6        # relative step in T: truncation ~1e-12, rounding ~1e-10
FD_TOL = 1e-6


def random_params(rng, n_knots, m=None):
    shape = (n_knots + 2,) if m is None else (n_knots + 2, m)
    return rng.normal(0.0, 1.0, shape)


def sample_times(rng, n_knots, duration, count=200):
    """Random times plus both ends and every knot."""
    knots = np.linspace(0.0, duration, n_knots)
    return np.concatenate([rng.uniform(0.0, duration, count), knots])


def assert_close(actual, expected, rel=REL_TOL):
    """Agreement to ``rel`` of the reference's scale (entries may be near zero)."""
    scale = max(np.max(np.abs(expected)), 1.0)
    np.testing.assert_allclose(actual, expected, rtol=rel, atol=rel * scale)


# ---------------------------------------------------------------------------------------------
# Against independent expressions
# ---------------------------------------------------------------------------------------------

@pytest.mark.parametrize("n_knots", N_KNOTS)
@pytest.mark.parametrize("duration", DURATIONS)
def test_matches_scipy_clamped_cubic_spline(n_knots, duration):
    rng = np.random.default_rng(100 * n_knots + int(10 * duration))
    p = random_params(rng, n_knots)
    times = sample_times(rng, n_knots, duration)
    reference = CubicSpline(np.linspace(0.0, duration, n_knots), p[:n_knots],
                            bc_type=((1, p[n_knots]), (1, p[n_knots + 1])))

    value, rate, accel = evaluate(spline_basis(n_knots, duration, times), p)

    assert_close(value, reference(times))
    assert_close(rate, reference(times, 1))
    assert_close(accel, reference(times, 2))


@pytest.mark.parametrize("duration", DURATIONS)
def test_two_knots_is_the_cubic_hermite_segment(duration):
    rng = np.random.default_rng(2)
    y0, y1, v0, v1 = rng.normal(size=4)
    t = rng.uniform(0.0, duration, 50)
    s, T = t / duration, duration
    h00, h10, h01, h11 = 2*s**3 - 3*s**2 + 1, s**3 - 2*s**2 + s, -2*s**3 + 3*s**2, s**3 - s**2
    d_h00, d_h10, d_h01, d_h11 = 6*s**2 - 6*s, 3*s**2 - 4*s + 1, -6*s**2 + 6*s, 3*s**2 - 2*s
    dd_h00, dd_h10, dd_h01, dd_h11 = 12*s - 6, 6*s - 4, -12*s + 6, 6*s - 2
    expected_value = h00*y0 + h10*T*v0 + h01*y1 + h11*T*v1
    expected_rate = (d_h00*y0 + d_h10*T*v0 + d_h01*y1 + d_h11*T*v1) / T
    expected_accel = (dd_h00*y0 + dd_h10*T*v0 + dd_h01*y1 + dd_h11*T*v1) / T**2

    value, rate, accel = evaluate(spline_basis(2, duration, t), [y0, y1, v0, v1])

    assert_close(value, expected_value)
    assert_close(rate, expected_rate)
    assert_close(accel, expected_accel)


@pytest.mark.parametrize("n_knots", N_KNOTS)
def test_reproduces_a_global_cubic_exactly(n_knots):
    """A cubic is its own clamped spline: knot values and end slopes determine it."""
    T = 1.7
    def cubic(t):
        return 0.3 - 1.2 * t + 0.8 * t**2 - 0.45 * t**3
    def cubic_rate(t):
        return -1.2 + 1.6 * t - 1.35 * t**2
    def cubic_accel(t):
        return 1.6 - 2.7 * t
    knots = np.linspace(0.0, T, n_knots)
    p = np.concatenate([cubic(knots), [cubic_rate(0.0), cubic_rate(T)]])
    t = np.linspace(0.0, T, 97)

    value, rate, accel = evaluate(spline_basis(n_knots, T, t), p)

    assert_close(value, cubic(t))
    assert_close(rate, cubic_rate(t))
    assert_close(accel, cubic_accel(t))


# ---------------------------------------------------------------------------------------------
# Defining properties
# ---------------------------------------------------------------------------------------------

@pytest.mark.parametrize("n_knots", N_KNOTS)
@pytest.mark.parametrize("duration", DURATIONS)
def test_interpolates_knot_values_and_end_slopes(n_knots, duration):
    rng = np.random.default_rng(n_knots)
    p = random_params(rng, n_knots)
    knot_times = np.arange(n_knots) * duration / (n_knots - 1)

    value, rate, _ = evaluate(spline_basis(n_knots, duration, knot_times), p)

    assert_close(value, p[:n_knots])
    assert_close(rate[[0, -1]], p[[n_knots, n_knots + 1]])


@pytest.mark.parametrize("n_knots", N_KNOTS[1:])
@pytest.mark.parametrize("duration", DURATIONS)
def test_c2_continuous_at_interior_knots(n_knots, duration):
    rng = np.random.default_rng(n_knots + 50)
    p = random_params(rng, n_knots)
    interior = np.arange(1, n_knots - 1) * duration / (n_knots - 1)
    gap = 1e-9 * duration
    left = evaluate(spline_basis(n_knots, duration, interior - gap), p)
    right = evaluate(spline_basis(n_knots, duration, interior + gap), p)
    # Each derivative may change by ~ (next derivative) * 2 gap across the knot; a jump in any
    # of them would be of the order of the derivative itself.
    for order, (lhs, rhs) in enumerate(zip(left, right, strict=True)):
        scale = max(np.max(np.abs(lhs)), 1.0 / duration**order)
        np.testing.assert_allclose(lhs, rhs, rtol=0, atol=1e-6 * scale, err_msg=f"order {order}")


@pytest.mark.parametrize("n_knots", N_KNOTS[1:])
def test_third_derivative_jumps_at_interior_knots(n_knots):
    """Guards the continuity test: the spline is only piecewise cubic, so d3y/dt3 does jump."""
    rng = np.random.default_rng(3)
    p = random_params(rng, n_knots)
    T, gap = 1.0, 1e-4
    knot = 1.0 / (n_knots - 1)
    accel = evaluate(spline_basis(n_knots, T, knot + gap * np.array([-2, -1, 1, 2])), p)[2]
    assert abs((accel[1] - accel[0]) - (accel[3] - accel[2])) / gap > 1e-3


@pytest.mark.parametrize("n_knots", N_KNOTS)
@pytest.mark.parametrize("duration", DURATIONS)
def test_duration_derivatives_match_finite_differences(n_knots, duration):
    s = np.concatenate([np.random.default_rng(9).uniform(0.0, 1.0, 40), [0.0, 1.0]])
    basis = spline_basis_normalised(n_knots, duration, s)
    step = FD_STEP * duration
    plus = spline_basis_normalised(n_knots, duration + step, s)
    minus = spline_basis_normalised(n_knots, duration - step, s)
    for name in ("value", "rate", "accel"):
        finite_difference = (getattr(plus, name) - getattr(minus, name)) / (2.0 * step)
        analytic = getattr(basis, f"d{name}_dT")
        scale = max(np.max(np.abs(finite_difference)), 1e-300)
        np.testing.assert_allclose(analytic, finite_difference, rtol=FD_TOL, atol=FD_TOL * scale,
                                   err_msg=name)


def test_duration_derivative_of_value_is_nonzero_only_through_slopes():
    """At fixed s the knot values do not move with T; the slope terms scale with it."""
    basis = spline_basis_normalised(4, 0.8, np.linspace(0.0, 1.0, 11))
    assert np.all(basis.dvalue_dT[:, :4] == 0.0)
    assert np.any(basis.dvalue_dT[:, 4:] != 0.0)


# ---------------------------------------------------------------------------------------------
# API
# ---------------------------------------------------------------------------------------------

def test_shapes_and_several_coordinates():
    rng = np.random.default_rng(5)
    n_knots, times = 5, np.linspace(0.0, 0.6, 31)
    basis = spline_basis(n_knots, 0.6, times)
    for name in ("value", "rate", "accel", "dvalue_dT", "drate_dT", "daccel_dT"):
        assert getattr(basis, name).shape == (31, n_knots + 2)
    assert basis.s.shape == (31,)
    np.testing.assert_allclose(basis.times, times, rtol=1e-15, atol=0)

    stacked = random_params(rng, n_knots, m=3)
    together = evaluate(basis, stacked)
    for result in together:
        assert result.shape == (31, 3)
    for column in range(3):
        alone = evaluate(basis, stacked[:, column])
        for joint, single in zip(together, alone, strict=True):
            assert single.shape == (31,)
            np.testing.assert_allclose(joint[:, column], single, rtol=1e-14, atol=1e-14)


def test_times_and_normalised_entry_points_agree():
    T = 1.3
    times = np.linspace(0.0, T, 23)
    by_time = spline_basis(4, T, times)
    by_s = spline_basis_normalised(4, T, times / T)
    for field in dataclasses.fields(SplineBasis):
        np.testing.assert_allclose(getattr(by_time, field.name), getattr(by_s, field.name),
                                   rtol=1e-14, atol=1e-14, err_msg=field.name)


def test_end_overshoot_within_tolerance_is_clipped():
    T = 0.9
    times = np.array([-0.5 * END_TOLERANCE * T, T * (1.0 + 0.5 * END_TOLERANCE)])
    basis = spline_basis(3, T, times)
    assert basis.s[0] == 0.0 and basis.s[1] == 1.0
    value = evaluate(basis, [1.0, 2.0, 3.0, 0.5, -0.5])[0]
    np.testing.assert_array_equal(value, [1.0, 3.0])


def test_basis_is_immutable():
    basis = spline_basis(3, 1.0, np.linspace(0.0, 1.0, 5))
    with pytest.raises(dataclasses.FrozenInstanceError):
        basis.duration = 2.0
    with pytest.raises(ValueError, match="read-only"):
        basis.value[0, 0] = 1.0


def test_empty_times_give_empty_matrices():
    basis = spline_basis(4, 1.0, np.array([]))
    assert basis.value.shape == (0, 6)
    assert evaluate(basis, np.ones((6, 2)))[0].shape == (0, 2)


# ---------------------------------------------------------------------------------------------
# Bad input
# ---------------------------------------------------------------------------------------------

@pytest.mark.parametrize("n_knots", [1, 0, -3, 2.0, 3.5, True, "4", None])
def test_rejects_bad_n_knots(n_knots):
    with pytest.raises(ValueError, match=r"^n_knots must be an integer >= 2, got "):
        spline_basis(n_knots, 1.0, [0.5])


@pytest.mark.parametrize("duration", [0.0, -1.0, np.nan, np.inf, -np.inf, "x", None])
def test_rejects_bad_duration(duration):
    with pytest.raises(ValueError, match=r"^duration must be a finite number > 0, got "):
        spline_basis(3, duration, [0.0])
    with pytest.raises(ValueError, match=r"^duration must be a finite number > 0, got "):
        spline_basis_normalised(3, duration, [0.0])


@pytest.mark.parametrize("times", [[-1e-3], [0.5, 1.0 + 1e-10], [np.inf], [-np.inf, 0.2]])
def test_rejects_times_outside_the_phase(times):
    with pytest.raises(ValueError, match=r"^times must lie in \[0, duration=1\.0\], got values "):
        spline_basis(3, 1.0, times)


def test_rejects_s_outside_unit_interval():
    with pytest.raises(ValueError, match=r"^s must lie in \[0, 1\], got values in \[0\.0, 1\.5\]"):
        spline_basis_normalised(3, 2.0, [0.0, 1.5])


def test_rejects_nan_times():
    with pytest.raises(ValueError, match=r"^times contain NaN$"):
        spline_basis(3, 1.0, [0.1, np.nan])
    with pytest.raises(ValueError, match=r"^s contain NaN$"):
        spline_basis_normalised(3, 1.0, [np.nan])


@pytest.mark.parametrize("times", [0.5, [[0.1, 0.2]]])
def test_rejects_times_not_one_dimensional(times):
    with pytest.raises(ValueError, match=r"^times must be a 1-D array, got shape "):
        spline_basis(3, 1.0, times)


@pytest.mark.parametrize("shape", [(6,), (8,), (7, 2, 1), (2, 7), ()])
def test_evaluate_rejects_params_of_the_wrong_shape(shape):
    basis = spline_basis(5, 1.0, [0.5])
    with pytest.raises(ValueError, match=r"^params must have shape \(n_knots \+ 2,\) or "
                                         r"\(n_knots \+ 2, m\) with n_knots \+ 2 = 7, got shape"):
        evaluate(basis, np.zeros(shape))
