"""optimise.kinematics against its own definitions: finite differences of positions, the
paper's Appendix A as printed, the joint conventions, virtual work."""

import analytic_cases
import numpy as np
import pytest
from analytic_cases import FD2_STEP, FD2_TOL, FD_STEP, FD_TOL, POINTS, ROBOT

from optimise import dynamics, kinematics
from optimise.kinematics import ModelInputError


@pytest.fixture(scope="module")
def random_states():
    return analytic_cases.random_states()


@pytest.mark.parametrize("point", POINTS)
def test_jacobian_equals_central_differences(random_states, point):
    q, _, _ = random_states
    jac = kinematics.point_jacobian(ROBOT, q, point)
    for j in range(9):
        step = np.zeros(9)
        step[j] = FD_STEP
        fd = (kinematics.point_position(ROBOT, q + step, point)
              - kinematics.point_position(ROBOT, q - step, point)) / (2 * FD_STEP)
        assert np.max(np.abs(fd - jac[..., j])) < FD_TOL


@pytest.mark.parametrize("point", POINTS)
def test_jdot_qdot_equals_second_difference(random_states, point):
    """Along q(t) = q + t qd (so qdd = 0) the point's acceleration is exactly Jdot qd."""
    q, dq, _ = random_states
    pos = lambda t: kinematics.point_position(ROBOT, q + t * dq, point)  # noqa: E731
    fd2 = (pos(FD2_STEP) - 2 * pos(0.0) + pos(-FD2_STEP)) / FD2_STEP**2
    assert np.max(np.abs(fd2 - kinematics.point_jdot_qdot(ROBOT, q, dq, point))) < FD2_TOL


@pytest.mark.parametrize("kind", ["heel", "toe", "flat"])
@pytest.mark.parametrize("foot", [1, 2])
def test_contact_jacobians_equal_differences_of_contact_positions(random_states, foot, kind):
    q, dq, _ = random_states
    jac = kinematics.contact_jacobian(ROBOT, q, foot, kind)
    assert jac.shape == (len(q), kinematics.CONTACT_ROWS[kind], 9)
    for j in range(9):
        step = np.zeros(9)
        step[j] = FD_STEP
        fd = (kinematics.contact_position(ROBOT, q + step, foot, kind)
              - kinematics.contact_position(ROBOT, q - step, foot, kind)) / (2 * FD_STEP)
        assert np.max(np.abs(fd - jac[..., j])) < FD_TOL
    pos = lambda t: kinematics.contact_position(ROBOT, q + t * dq, foot, kind)  # noqa: E731
    fd2 = (pos(FD2_STEP) - 2 * pos(0.0) + pos(-FD2_STEP)) / FD2_STEP**2
    assert np.max(np.abs(fd2 - kinematics.contact_jdot_qdot(ROBOT, q, dq, foot, kind))) < FD2_TOL


def test_paper_appendix_heel_and_toe_expressions(random_states):
    """Contact positions equal Eqs. (A1), (A5), (A9) written out as printed."""
    q, _, _ = random_states
    qf1, q1, q2, x, y = q[:, 0], q[:, 2], q[:, 3], q[:, 7], q[:, 8]
    l1, l2, lf, Lf, Hf = 0.4, 0.4, 0.07, 0.21, 0.07
    heel = np.stack([x + l2 * np.sin(q2) + l1 * np.sin(q1) - lf * np.cos(qf1) + Hf * np.sin(qf1),
                     y - l2 * np.cos(q2) - l1 * np.cos(q1) - lf * np.sin(qf1) - Hf * np.cos(qf1)], -1)
    toe = np.stack([x + l2 * np.sin(q2) + l1 * np.sin(q1) + (Lf - lf) * np.cos(qf1) + Hf * np.sin(qf1),
                    y - l2 * np.cos(q2) - l1 * np.cos(q1) + (Lf - lf) * np.sin(qf1) - Hf * np.cos(qf1)], -1)
    sole = np.stack([x + l2 * np.sin(q2) + l1 * np.sin(q1) + Hf * np.sin(qf1),
                     y - l2 * np.cos(q2) - l1 * np.cos(q1) - Hf * np.cos(qf1)], -1)
    assert np.allclose(kinematics.point_position(ROBOT, q, "heel1"), heel, atol=1e-14)
    assert np.allclose(kinematics.point_position(ROBOT, q, "toe1"), toe, atol=1e-14)
    assert np.allclose(kinematics.point_position(ROBOT, q, "sole1"), sole, atol=1e-14)
    # Eq. (32): altitudes of foot 2's toe and heel.
    qf2, q3, q4 = q[:, 1], q[:, 4], q[:, 5]
    toe2_y = y - l2 * np.cos(q3) - l1 * np.cos(q4) + (Lf - lf) * np.sin(qf2) - Hf * np.cos(qf2)
    heel2_y = y - l2 * np.cos(q3) - l1 * np.cos(q4) - lf * np.sin(qf2) - Hf * np.cos(qf2)
    assert np.allclose(kinematics.point_position(ROBOT, q, "toe2")[:, 1], toe2_y, atol=1e-14)
    assert np.allclose(kinematics.point_position(ROBOT, q, "heel2")[:, 1], heel2_y, atol=1e-14)


def test_com_velocity_and_acceleration_equal_differences(random_states):
    q, dq, ddq = random_states
    com = lambda t: kinematics.com_position(ROBOT, q + t * dq + 0.5 * t**2 * ddq)  # noqa: E731
    vel = (com(FD_STEP) - com(-FD_STEP)) / (2 * FD_STEP)
    acc = (com(FD2_STEP) - 2 * com(0.0) + com(-FD2_STEP)) / FD2_STEP**2
    assert np.max(np.abs(vel - kinematics.com_velocity(ROBOT, q, dq))) < FD_TOL
    assert np.max(np.abs(acc - kinematics.com_acceleration(ROBOT, q, dq, ddq))) < 1e-5


def test_relative_joint_angles_follow_conventions(random_states):
    q, dq, _ = random_states
    qf1, qf2, q1, q2, q3, q4, q5 = (q[:, i] for i in range(7))
    expected = np.stack([qf1 - q1, q1 - q2, q2 - q5, q3 - q5, q4 - q3, qf2 - q4], -1)
    assert np.allclose(kinematics.joint_angles(q), expected, atol=1e-15)
    assert np.allclose(kinematics.joint_rates(dq), kinematics.joint_angles(dq), atol=0)


def test_input_matrix_is_virtual_work_of_joint_torques(random_states):
    """Gamma . d(relative angles) = (B Gamma) . dq for every virtual displacement."""
    q, dq, _ = random_states
    b = dynamics.input_matrix()
    assert set(np.unique(b)) == {-1.0, 0.0, 1.0}
    gamma = np.arange(1.0, 7.0)
    lhs = (kinematics.joint_angles(q + 1e-3 * dq) - kinematics.joint_angles(q)) @ gamma
    rhs = 1e-3 * dq @ (b @ gamma)
    assert np.allclose(lhs, rhs, atol=1e-12)


def test_wrong_shape_is_rejected():
    with pytest.raises(ModelInputError, match=r"^q must have shape \(\.\.\., 9\), got \(7,\)$"):
        kinematics.point_position(ROBOT, np.zeros(7), "heel1")
    with pytest.raises(ModelInputError, match="shape"):
        dynamics.mass_matrix(ROBOT, 1.0)
    with pytest.raises(ModelInputError, match="must be numeric"):
        dynamics.mass_matrix(ROBOT, ["a"] * 9)


def test_unknown_names_are_rejected():
    with pytest.raises(ModelInputError, match="unknown point 'elbow1'"):
        kinematics.point_position(ROBOT, np.zeros(9), "elbow1")
    with pytest.raises(ModelInputError, match="foot must be 1 or 2"):
        kinematics.contact_jacobian(ROBOT, np.zeros(9), 3, "heel")
    with pytest.raises(ModelInputError, match="contact kind must be one of"):
        kinematics.contact_jacobian(ROBOT, np.zeros(9), 1, "ball")
