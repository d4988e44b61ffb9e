"""optimise.phases: each phase's closed chain keeps its contacts, in position, rate and
acceleration; out-of-reach legs stay finite and report a negative margin; landing poses."""

import numpy as np
import pytest

from gaitspec import Q1, Q2, Q3, Q4, Q5, QF1, QF2, X, Y
from optimise import phases
from optimise.kinematics import point_position
from optimise.parameters import DEFAULT_ROBOT as ROBOT
from optimise.phases import DOUBLE_SUPPORT_1, DOUBLE_SUPPORT_2, SINGLE_SUPPORT

PHASES = [SINGLE_SUPPORT, DOUBLE_SUPPORT_1, DOUBLE_SUPPORT_2]
TOE2 = np.array([-0.35, 0.0])   # rear toe on the floor, behind the stance foot
N = 25
STEP = 1e-6                     # central differences: truncation ~1e-12, rounding ~1e-10


def _nominal(phase):
    """Independent coordinates of a walking pose near the middle of the phase."""
    base = {QF1: 0.05, QF2: -0.1, Q1: 0.3, Q2: 0.5, Q3: 0.3, Q4: 0.2, Q5: 0.02}
    return np.array([base[i] for i in phase.independent])


def _samples(phase, seed=3):
    rng = np.random.default_rng(seed)
    k = len(phase.independent)
    theta = _nominal(phase) + rng.uniform(-0.02, 0.02, (N, k))
    return theta, rng.normal(0, 1, (N, k)), rng.normal(0, 3, (N, k))


@pytest.mark.parametrize("phase", PHASES, ids=lambda p: p.name)
def test_positions_keep_the_phase_contacts(phase):
    theta, _, _ = _samples(phase)
    q, margin = phases.positions(ROBOT, phase, theta, TOE2)
    np.testing.assert_array_equal(q[:, list(phase.independent)], theta)
    # Foot 1's heel at (-l_f, 0), and flat on the floor when its contact is flat.
    np.testing.assert_allclose(point_position(ROBOT, q, "heel1"), np.tile([-ROBOT.heel_behind_ankle, 0.0], (N, 1)),
                               atol=1e-12)
    if (1, "flat") in phase.contacts:
        np.testing.assert_array_equal(q[:, QF1], 0.0)
        np.testing.assert_allclose(point_position(ROBOT, q, "sole1"), np.zeros((N, 2)), atol=1e-12)
    if phase.name == "ss":
        assert np.all(np.isinf(margin))
    else:
        np.testing.assert_allclose(point_position(ROBOT, q, "toe2"), np.tile(TOE2, (N, 1)), atol=1e-12)
        reach = np.linalg.norm(point_position(ROBOT, q, "ankle2") - q[:, [X, Y]], axis=-1)
        np.testing.assert_allclose(margin, ROBOT.leg_reach - reach, atol=1e-12)
        assert np.all(margin > 0)


@pytest.mark.parametrize("phase", PHASES, ids=lambda p: p.name)
def test_rates_and_accelerations_keep_the_contacts_still(phase):
    theta, dtheta, ddtheta = _samples(phase)
    motion = phases.phase_motion(ROBOT, phase, theta, dtheta, ddtheta, TOE2)
    np.testing.assert_array_equal(motion.dq[:, list(phase.independent)], dtheta)
    np.testing.assert_array_equal(motion.ddq[:, list(phase.independent)], ddtheta)
    for foot, kind in phase.contacts:
        assert np.max(np.abs(phases.contact_velocity(ROBOT, motion.q, motion.dq, foot, kind))) < 1e-10
        assert np.max(np.abs(phases.contact_acceleration(ROBOT, motion.q, motion.dq, motion.ddq, foot, kind))) < 1e-8


@pytest.mark.parametrize("phase", PHASES, ids=lambda p: p.name)
def test_rates_are_derivatives_of_the_positions(phase):
    theta, dtheta, _ = _samples(phase)
    q_plus, _ = phases.positions(ROBOT, phase, theta + STEP * dtheta, TOE2)
    q_minus, _ = phases.positions(ROBOT, phase, theta - STEP * dtheta, TOE2)
    motion = phases.phase_motion(ROBOT, phase, theta, dtheta, np.zeros_like(dtheta), TOE2)
    np.testing.assert_allclose((q_plus - q_minus) / (2 * STEP), motion.dq, atol=1e-7)


def test_an_out_of_reach_leg_is_finite_with_a_negative_margin():
    theta, _, _ = _samples(DOUBLE_SUPPORT_1)
    far_toe = np.array([-2.0, 0.0])  # two metres behind: no leg reaches it
    q, margin = phases.positions(ROBOT, DOUBLE_SUPPORT_1, theta, far_toe)
    assert np.all(np.isfinite(q)) and np.all(margin < -0.5)


@pytest.mark.parametrize("gait", [1, 2])
def test_landing_configuration_places_the_landing_foot(gait):
    step = 0.4
    q, margin1, margin2 = phases.landing_configuration(ROBOT, gait, step, 0.15, 0.82, 0.05,
                                                       swing_foot_angle=0.2 if gait == 2 else None)
    assert q[Q5] == 0.05 and q[X] == 0.15 and q[Y] == 0.82
    np.testing.assert_allclose(point_position(ROBOT, q, "sole1"), [0.0, 0.0], atol=1e-12)
    heel2 = point_position(ROBOT, q, "heel2")
    # The landing foot's stance origin (heel x + l_f) is one step length ahead, its heel down.
    assert heel2[0] + ROBOT.heel_behind_ankle == pytest.approx(step, abs=1e-12)
    assert heel2[1] == pytest.approx(0.0, abs=1e-12)
    if gait == 1:
        assert q[QF2] == 0.0
    else:
        assert q[QF2] == 0.2 and point_position(ROBOT, q, "toe2")[1] > 0
    assert margin1 > 0 and margin2 > 0
