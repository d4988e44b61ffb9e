"""Closed-form leg inverse kinematics against forward kinematics, geometry and differences."""

import dataclasses
import warnings

import numpy as np
import pytest
from numpy.polynomial import Polynomial

from optimise import kinematics
from optimise.kinematics import ModelInputError
from optimise.leg_ik import LegIK, LegReachError, leg_accels, leg_angles, leg_angles_strict, leg_rates
from optimise.parameters import DEFAULT_ROBOT

#: Unequal segments catch a swapped l1 / l2 and exercise the folded limit |l1 - l2| > 0.
UNEQUAL_ROBOT = dataclasses.replace(DEFAULT_ROBOT, shin_length=0.45, thigh_length=0.38)
ROBOTS = pytest.mark.parametrize("robot", [DEFAULT_ROBOT, UNEQUAL_ROBOT], ids=["paper", "unequal"])

ROUND_TRIP_TOL = 1e-10     # rad: required of the inverse kinematics; closed form is ~1e-15 away from singularity
FK_TOL = 1e-14             # m: forward kinematics of recovered angles, a few ulps of ~1 m
CLOSURE_TOL = 1e-13        # m: as FK_TOL, but nearly folded legs amplify rounding ~1/|sin knee|
NEAR_STRAIGHT_TOL = 1e-10  # rad: 1-ulp ankle noise / |sin knee| ~ 1e-16 / 4e-3, with margin
VECTOR_TOL = 1e-14         # rad: vector and scalar ufunc loops (SIMD vs libm) may differ by ulps
RATE_FD_STEP = 1e-5        # s: truncation ~1e-11, rounding ~1e-11 for O(1) angles
RATE_FD_TOL = 1e-8         # rad/s: agreement of a central first difference at that step
ACCEL_FD_STEP = 3e-4       # s: truncation ~3e-7, rounding ~1e-8 for a second difference
ACCEL_FD_TOL = 3e-6        # rad/s^2: agreement of a central second difference at that step


def down_unit(angle):
    """(sin a, -cos a): the unit vector at ``angle`` from the downward vertical, (..., 2)."""
    return np.stack([np.sin(angle), -np.cos(angle)], axis=-1)


def forward_ankle(robot, hip, thigh, shin):
    """Ankle of a leg written out from the convention (independent of the code under test)."""
    return hip + robot.thigh_length * down_unit(thigh) + robot.shin_length * down_unit(shin)


def random_flexed_legs(rng, n):
    """Hips, thighs in [-0.8, 0.8] and knee angles in [-1.5, -0.01] (flexed, never straight)."""
    hip = np.stack([rng.uniform(-1, 1, n), rng.uniform(0.5, 1.2, n)], axis=-1)
    thigh = rng.uniform(-0.8, 0.8, n)
    shin = thigh + rng.uniform(-1.5, -0.01, n)
    return hip, thigh, shin


# ---------------------------------------------------------------------------------------------
# Positions
# ---------------------------------------------------------------------------------------------

@ROBOTS
def test_round_trip_recovers_flexed_legs(robot):
    hip, thigh, shin = random_flexed_legs(np.random.default_rng(1), 500)
    ankle = forward_ankle(robot, hip, thigh, shin)
    solution = leg_angles(robot, hip, ankle)
    assert isinstance(solution, LegIK)
    assert solution.thigh.shape == solution.shin.shape == solution.reach_margin.shape == (500,)
    assert np.max(np.abs(solution.thigh - thigh)) < ROUND_TRIP_TOL
    assert np.max(np.abs(solution.shin - shin)) < ROUND_TRIP_TOL
    # Law of cosines: |ankle - hip|^2 = l1^2 + l2^2 + 2 l1 l2 cos(knee).
    l1, l2 = robot.shin_length, robot.thigh_length
    expected_margin = l1 + l2 - np.sqrt(l1**2 + l2**2 + 2 * l1 * l2 * np.cos(shin - thigh))
    assert np.all(solution.reach_margin > 0)
    assert np.max(np.abs(solution.reach_margin - expected_margin)) < FK_TOL


@ROBOTS
@pytest.mark.parametrize("leg", [1, 2])
def test_round_trip_through_model_kinematics(robot, leg):
    """Legs posed in a full q vector; ankle and hip from optimise.kinematics.point_position."""
    rng = np.random.default_rng(2 + leg)
    hip, thigh, shin = random_flexed_legs(rng, 200)
    q = rng.uniform(-1, 1, (200, kinematics.N_COORDS))  # other legs, feet, trunk: arbitrary
    _, shin_index, thigh_index = kinematics.LEG_ANGLES[leg]
    assert (shin_index, thigh_index) == ((2, 3) if leg == 1 else (5, 4))  # [.., q1, q2, q3, q4, ..]
    q[:, shin_index], q[:, thigh_index] = shin, thigh
    q[:, kinematics.X], q[:, kinematics.Y] = hip[:, 0], hip[:, 1]

    model_ankle = kinematics.point_position(robot, q, f"ankle{leg}")
    model_hip = kinematics.point_position(robot, q, "hip")
    assert np.max(np.abs(model_ankle - forward_ankle(robot, hip, thigh, shin))) < FK_TOL
    solution = leg_angles(robot, model_hip, model_ankle)
    assert np.max(np.abs(solution.thigh - q[:, thigh_index])) < ROUND_TRIP_TOL
    assert np.max(np.abs(solution.shin - q[:, shin_index])) < ROUND_TRIP_TOL
    knee = model_hip + robot.thigh_length * down_unit(solution.thigh)
    assert np.max(np.abs(knee - kinematics.point_position(robot, q, f"knee{leg}"))) < FK_TOL


@ROBOTS
def test_solution_is_the_flexed_branch_for_any_reachable_ankle(robot):
    """Any direction (ankle above the hip too) and distance in [|l1 - l2|, l1 + l2]."""
    rng = np.random.default_rng(4)
    folded, reach = abs(robot.shin_length - robot.thigh_length), robot.leg_reach
    distance = np.concatenate([rng.uniform(folded, reach, 2000), [reach, max(folded, 1e-3)]])
    direction = rng.uniform(-np.pi, np.pi, distance.size)
    hip = rng.uniform(-1, 1, (distance.size, 2))
    ankle = hip + distance[:, None] * down_unit(direction)
    solution = leg_angles(robot, hip, ankle)

    assert np.all(np.isfinite(solution.thigh)) and np.all(np.isfinite(solution.shin))
    assert np.all(solution.shin - solution.thigh <= 0)
    assert np.all(solution.knee >= -np.pi)
    # It closes the chain ...
    closure = forward_ankle(robot, hip, solution.thigh, solution.shin) - ankle
    assert np.max(np.abs(closure)) < CLOSURE_TOL
    # ... with the knee on the front side of the hip->ankle line (left of it, looking along it).
    knee = robot.thigh_length * down_unit(solution.thigh)
    rel = ankle - hip
    assert np.all(rel[:, 0] * knee[:, 1] - rel[:, 1] * knee[:, 0] >= -CLOSURE_TOL)


def test_straight_leg_at_exactly_full_reach():
    robot = DEFAULT_ROBOT
    hip = np.array([[0.3, 0.8], [0.0, 0.0]])
    ankle = np.array([[0.3, 0.0], [0.48, -0.64]])  # straight down; and a 3-4-5 incline
    rel = ankle - hip
    assert np.all(np.hypot(rel[:, 0], rel[:, 1]) == robot.leg_reach)  # premise: exact in floats
    solution = leg_angles_strict(robot, hip, ankle)
    assert np.all(solution.reach_margin == 0.0)
    expected = np.array([0.0, np.arctan2(0.48, 0.64)])
    assert np.max(np.abs(solution.thigh - expected)) < ROUND_TRIP_TOL
    assert np.max(np.abs(solution.shin - expected)) < ROUND_TRIP_TOL
    assert np.all(solution.knee == 0.0)


@ROBOTS
@pytest.mark.parametrize("margin", [1e-6, 1e-9])
def test_nearly_straight_leg_is_finite_and_accurate(robot, margin):
    """Legs ``margin`` short of full reach, posed from angles so the answer is known exactly."""
    l1, l2, reach = robot.shin_length, robot.thigh_length, robot.leg_reach
    # Knee angle k with reach - |d| = margin:  |d|^2 = (l1 + l2)^2 - 4 l1 l2 sin^2(k / 2).
    distance = reach - margin
    knee = -2 * np.arcsin(np.sqrt((reach - distance) * (reach + distance) / (4 * l1 * l2)))
    # Thigh offset from the leg direction: the hip's interior angle, here tiny.
    hip_interior = np.arctan2(l1 * np.sin(-knee), l2 + l1 * np.cos(knee))
    leg_direction = np.array([-0.4, 0.0, 0.25])
    thigh = leg_direction + hip_interior
    shin = thigh + knee
    hip = np.zeros((3, 2))
    ankle = forward_ankle(robot, hip, thigh, shin)

    solution = leg_angles_strict(robot, hip, ankle)
    tolerance = NEAR_STRAIGHT_TOL * np.sqrt(1e-6 / margin)  # conditioning ~ 1/sqrt(margin)
    assert np.max(np.abs(solution.thigh - thigh)) < tolerance
    assert np.max(np.abs(solution.shin - shin)) < tolerance
    assert np.all(solution.knee < 0)
    assert np.max(np.abs(solution.reach_margin - margin)) < FK_TOL


def test_just_beyond_reach_is_nan_with_negative_margin_and_strict_raises():
    robot = DEFAULT_ROBOT
    hip = np.zeros(2)
    ankle = np.array([0.0, -(robot.leg_reach + 1e-9)])
    solution = leg_angles(robot, hip, ankle)
    assert solution.thigh.shape == solution.shin.shape == solution.reach_margin.shape == ()
    assert np.isnan(solution.thigh) and np.isnan(solution.shin)
    assert -1.1e-9 < solution.reach_margin < -0.9e-9
    with pytest.raises(LegReachError) as error:
        leg_angles_strict(robot, hip, ankle)
    assert isinstance(error.value, ValueError)
    assert str(error.value) == ("ankle out of reach: hip-to-ankle distance 0.800000001 m "
                                "exceeds the leg reach l1 + l2 = 0.8 m by 1e-09 m")


def test_out_of_reach_samples_do_not_affect_the_others():
    robot = DEFAULT_ROBOT
    hip = np.zeros((3, 2))
    ankle = np.array([[0.1, -0.5], [0.0, -0.9], [0.2, -0.6]])
    solution = leg_angles(robot, hip, ankle)
    assert np.isnan(solution.thigh[1]) and np.isnan(solution.shin[1])
    assert solution.reach_margin[1] == pytest.approx(-0.1, abs=1e-15)
    for i in (0, 2):
        alone = leg_angles(robot, hip[i], ankle[i])
        assert solution.thigh[i] == alone.thigh and solution.shin[i] == alone.shin
    with pytest.raises(LegReachError) as error:
        leg_angles_strict(robot, hip, ankle)
    assert str(error.value) == ("ankle out of reach at sample (1,): hip-to-ankle distance 0.9 m "
                                "exceeds the leg reach l1 + l2 = 0.8 m by 0.1 m (1 of 3 samples)")


def test_folded_limit_and_coincident_points():
    robot = UNEQUAL_ROBOT
    folded = abs(robot.shin_length - robot.thigh_length)
    at_fold = leg_angles_strict(robot, np.zeros(2), np.array([0.0, -folded]))
    assert at_fold.knee == -np.pi  # fully folded, still the flexed branch
    inside = np.array([0.0, -0.5 * folded])
    assert np.isnan(leg_angles(robot, np.zeros(2), inside).thigh)
    with pytest.raises(LegReachError) as error:
        leg_angles_strict(robot, np.zeros(2), inside)
    assert str(error.value) == ("ankle out of reach: hip-to-ankle distance 0.035 m is below the "
                                "folded-leg reach |l1 - l2| = 0.07 m")
    # Equal segments: the hip on the ankle leaves the leg direction undefined.
    coincident = leg_angles(DEFAULT_ROBOT, np.ones(2), np.ones(2))
    assert np.isnan(coincident.thigh) and coincident.reach_margin == DEFAULT_ROBOT.leg_reach
    with pytest.raises(LegReachError, match="hip and ankle coincide"):
        leg_angles_strict(DEFAULT_ROBOT, np.ones(2), np.ones(2))


def test_min_reach_margin_rejects_nearly_straight_legs():
    robot = DEFAULT_ROBOT
    hip = np.zeros((2, 2))
    ankle = np.array([[0.0, -0.7], [0.0, -0.795]])
    solution = leg_angles(robot, hip, ankle, min_reach_margin=0.01)
    assert np.isfinite(solution.thigh[0]) and np.isnan(solution.thigh[1])
    assert solution.reach_margin[1] == pytest.approx(0.005, abs=1e-15)
    assert np.isfinite(leg_angles(robot, hip, ankle).thigh[1])  # default 0 accepts it
    with pytest.raises(LegReachError) as error:
        leg_angles_strict(robot, hip, ankle, min_reach_margin=0.01)
    assert str(error.value) == (
        "ankle out of reach at sample (1,): hip-to-ankle distance 0.795 m leaves a reach margin "
        "of 0.005 m, below min_reach_margin = 0.01 m (leg reach l1 + l2 = 0.8 m) "
        "(1 of 2 samples)")


# ---------------------------------------------------------------------------------------------
# Rates and accelerations
# ---------------------------------------------------------------------------------------------

HIP_PATH = (Polynomial([0.2, 0.3, -0.05]), Polynomial([0.72, 0.0, 0.03, -0.02]))
ANKLE_PATH = (Polynomial([0.35, -0.4, 0.0, 0.1]), Polynomial([0.02, 0.0, 0.05]))


def path_rel(t, order=0):
    """d^order/dt^order (ankle - hip) along the polynomial test path, (len(t), 2)."""
    return np.stack([(a.deriv(order) if order else a)(t) - (h.deriv(order) if order else h)(t)
                     for a, h in zip(ANKLE_PATH, HIP_PATH, strict=True)], axis=-1)


def path_angles(robot, t):
    hip = np.stack([p(t) for p in HIP_PATH], axis=-1)
    ankle = np.stack([p(t) for p in ANKLE_PATH], axis=-1)
    solution = leg_angles_strict(robot, hip, ankle)
    return np.stack([solution.thigh, solution.shin], axis=-1), solution.reach_margin


@ROBOTS
def test_rates_and_accels_equal_differences_of_leg_angles(robot):
    t = np.linspace(0.0, 1.0, 41)
    angles, margin = path_angles(robot, t)
    assert np.min(margin) > 0.02 and np.all(np.sin(angles[:, 1] - angles[:, 0]) < -0.1)  # premise
    thigh, shin = angles[:, 0], angles[:, 1]

    rates = leg_rates(robot, thigh, shin, path_rel(t, 1))
    fd_rates = (path_angles(robot, t + RATE_FD_STEP)[0]
                - path_angles(robot, t - RATE_FD_STEP)[0]) / (2 * RATE_FD_STEP)
    assert np.max(np.abs(fd_rates - np.stack(rates, axis=-1))) < RATE_FD_TOL

    accels = leg_accels(robot, thigh, shin, rates.thigh, rates.shin, path_rel(t, 2))
    fd_accels = (path_angles(robot, t + ACCEL_FD_STEP)[0] - 2 * angles
                 + path_angles(robot, t - ACCEL_FD_STEP)[0]) / ACCEL_FD_STEP**2
    assert np.max(np.abs(fd_accels - np.stack(accels, axis=-1))) < ACCEL_FD_TOL


@ROBOTS
def test_rates_reproduce_the_ankle_velocity(robot):
    """Chain velocity written out: l2 w_thigh (cos, sin)(thigh) + l1 w_shin (cos, sin)(shin)."""
    rng = np.random.default_rng(5)
    _, thigh, shin = random_flexed_legs(rng, 300)
    rel_vel = rng.normal(0, 1, (300, 2))
    w_thigh, w_shin = leg_rates(robot, thigh, shin, rel_vel)
    velocity = (robot.thigh_length * w_thigh[:, None] * np.stack([np.cos(thigh), np.sin(thigh)], -1)
                + robot.shin_length * w_shin[:, None] * np.stack([np.cos(shin), np.sin(shin)], -1))
    assert np.allclose(velocity, rel_vel, rtol=1e-10, atol=1e-12)


def test_singular_leg_gives_non_finite_rates_without_warnings():
    robot = DEFAULT_ROBOT
    straight = np.full(2, 0.3)
    along_leg = -down_unit(straight)             # stretching a straight leg: infeasible
    across_leg = np.stack([np.cos(straight), np.sin(straight)], -1)  # feasible, split undefined
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)  # divide / invalid / overflow would fail
        rates = leg_rates(robot, straight, straight, np.stack([along_leg[0], across_leg[1]]))
        assert np.all(np.isinf(rates.thigh[:1])) and np.all(np.isinf(rates.shin[:1]))
        assert not np.any(np.isfinite(rates.thigh)) and not np.any(np.isfinite(rates.shin))
        accels = leg_accels(robot, straight, straight, rates.thigh, rates.shin, np.zeros((2, 2)))
        assert not np.any(np.isfinite(accels.thigh)) and not np.any(np.isfinite(accels.shin))
        out_of_reach = leg_angles(robot, np.zeros(2), np.array([0.0, -1.0]))
        nan_rates = leg_rates(robot, out_of_reach.thigh, out_of_reach.shin, np.ones(2))
        assert np.isnan(nan_rates.thigh) and np.isnan(nan_rates.shin)


# ---------------------------------------------------------------------------------------------
# Vectorisation and input checks
# ---------------------------------------------------------------------------------------------

def test_vectorised_calls_equal_per_sample_calls():
    robot = UNEQUAL_ROBOT
    rng = np.random.default_rng(6)
    hip, thigh, shin = random_flexed_legs(rng, 12)
    hip, thigh, shin = hip.reshape(3, 4, 2), thigh.reshape(3, 4), shin.reshape(3, 4)
    ankle = forward_ankle(robot, hip, thigh, shin)
    ankle[1, 2] = hip[1, 2] + [0.0, -1.0]  # one sample out of reach
    rel_vel, rel_acc = rng.normal(0, 1, (3, 4, 2)), rng.normal(0, 5, (3, 4, 2))

    solution = leg_angles(robot, hip, ankle)
    rates = leg_rates(robot, solution.thigh, solution.shin, rel_vel)
    accels = leg_accels(robot, solution.thigh, solution.shin, rates.thigh, rates.shin, rel_acc)
    for field in (solution.thigh, solution.shin, solution.reach_margin, *rates, *accels):
        assert field.shape == (3, 4)
    for index in np.ndindex(3, 4):
        one = leg_angles(robot, hip[index], ankle[index])
        one_rates = leg_rates(robot, one.thigh, one.shin, rel_vel[index])
        one_accels = leg_accels(robot, one.thigh, one.shin, *one_rates, rel_acc[index])
        pairs = [(solution.thigh, one.thigh), (solution.shin, one.shin),
                 (solution.reach_margin, one.reach_margin), (rates.thigh, one_rates.thigh),
                 (rates.shin, one_rates.shin), (accels.thigh, one_accels.thigh),
                 (accels.shin, one_accels.shin)]
        for vectorised, single in pairs:
            np.testing.assert_allclose(vectorised[index], single, rtol=VECTOR_TOL, atol=VECTOR_TOL)
    assert np.isnan(solution.thigh[1, 2]) and np.isnan(rates.shin[1, 2])
    # A single hip broadcasts against many ankles.
    broadcast = leg_angles(robot, hip[0, 0], ankle[0])
    np.testing.assert_allclose(broadcast.thigh, leg_angles(robot, hip[0, :1], ankle[0]).thigh,
                               rtol=0, atol=VECTOR_TOL)


@pytest.mark.parametrize("hip, ankle, message", [
    ([0.0, np.nan], [0.0, -0.5], "hip contains NaN"),
    ([0.0, 0.0], [0.0, np.inf], "ankle contains NaN or infinite"),
    ([0.0, 0.0, 0.0], [0.0, -0.5], r"hip must have shape \(\.\.\., 2\), got \(3,\)"),
    ([0.0, 0.0], 0.5, r"ankle must have shape \(\.\.\., 2\), got \(\)"),
    (np.zeros((4, 2)), np.zeros((3, 2)), "do not broadcast"),
    ([0.0, 0.0], ["a", "b"], "ankle must be numeric"),
])
def test_malformed_positions_raise(hip, ankle, message):
    for solve in (leg_angles, leg_angles_strict):
        with pytest.raises(ModelInputError, match=message):
            solve(DEFAULT_ROBOT, hip, ankle)
    assert issubclass(ModelInputError, ValueError)


def test_malformed_min_reach_margin_raises():
    for bad in (-0.01, np.nan, "x"):
        with pytest.raises(ModelInputError, match="min_reach_margin"):
            leg_angles(DEFAULT_ROBOT, [0.0, 0.0], [0.0, -0.5], min_reach_margin=bad)


def test_malformed_rate_inputs_raise():
    robot = DEFAULT_ROBOT
    thigh, shin = np.array([0.2, 0.3]), np.array([-0.1, -0.2])
    with pytest.raises(ModelInputError, match="rel_vel contains NaN"):
        leg_rates(robot, thigh, shin, [[0.0, np.nan], [0.0, 0.0]])
    with pytest.raises(ModelInputError, match=r"rel_vel must have shape \(\.\.\., 2\)"):
        leg_rates(robot, thigh, shin, np.zeros((2, 3)))
    with pytest.raises(ModelInputError, match=r"shin must have the sample shape \(2,\)"):
        leg_rates(robot, thigh, shin[:1], np.zeros((2, 2)))
    with pytest.raises(ModelInputError, match=r"thigh_rate must have the sample shape \(2,\)"):
        leg_accels(robot, thigh, shin, 0.0, np.zeros(2), np.zeros((2, 2)))
    with pytest.raises(ModelInputError, match="rel_acc contains NaN or infinite"):
        leg_accels(robot, thigh, shin, np.zeros(2), np.zeros(2), [[np.inf, 0.0], [0.0, 0.0]])
    with pytest.raises(ModelInputError, match="positive segment lengths"):
        leg_rates(dataclasses.replace(robot, shin_length=0.0), thigh, shin, np.zeros((2, 2)))
