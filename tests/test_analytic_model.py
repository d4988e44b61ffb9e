"""The analytic model against its own defining physics: finite differences, energy, impacts."""

import dataclasses

import numpy as np
import pytest
from scipy.linalg import null_space

from optimise import dynamics, kinematics
from optimise.impact import (IMPACT_CONTACTS, ImpactKind, flat_foot_zmp, impact,
                             point_force_moment, relabel, stance_origin_x)
from optimise.kinematics import ModelInputError
from optimise.parameters import DEFAULT_ROBOT, RobotParameters

ROBOT = DEFAULT_ROBOT
POINTS = ["hip", "knee1", "ankle1", "heel1", "toe1", "sole1", "knee2", "ankle2", "heel2",
          "toe2", "sole2"]
FD_STEP = 1e-6         # central difference step: truncation ~1e-12, rounding ~1e-10
FD_TOL = 1e-7          # agreement expected of a central first difference at that step
FD2_STEP = 1e-4        # second difference step: truncation ~1e-8, rounding ~1e-8
FD2_TOL = 1e-6


@pytest.fixture(scope="module")
def random_states():
    rng = np.random.default_rng(7)
    q = rng.uniform(-1, 1, (40, 9))
    q[:, 8] = rng.uniform(0.5, 1.0, 40)
    dq = rng.normal(0, 2, (40, 9))
    ddq = rng.normal(0, 5, (40, 9))
    return q, dq, ddq


def double_support_pose(rear_foot_angle=0.0):
    """Hip over two flat-footed legs 0.3 rad apart (front thigh forward), feet on the floor."""
    q = np.zeros(9)
    q[kinematics.Q2], q[kinematics.Q1] = 0.3, 0.25
    q[kinematics.Q3], q[kinematics.Q4] = -0.3, -0.25
    q[kinematics.QF2] = rear_foot_angle
    q[kinematics.Y] = ROBOT.thigh_length * np.cos(0.3) + ROBOT.shin_length * np.cos(0.25) \
        + ROBOT.ankle_height
    q[kinematics.X] = -kinematics.point_position(ROBOT, q, "sole1")[0] + q[kinematics.X]
    return q


def constrained_velocity(q, fixed, prescribed):
    """Min-norm qd with the contacts in ``fixed`` still and (row, value) pairs in ``prescribed``."""
    rows = [kinematics.stacked_contact_jacobian(ROBOT, q, fixed)]
    rhs = [np.zeros(rows[0].shape[0])]
    for row, value in prescribed:
        rows.append(np.atleast_2d(row))
        rhs.append(np.atleast_1d(value))
    a, b = np.vstack(rows), np.concatenate(rhs)
    return np.linalg.lstsq(a, b, rcond=None)[0]


# ---------------------------------------------------------------------------------------------
# Kinematics
# ---------------------------------------------------------------------------------------------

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


# ---------------------------------------------------------------------------------------------
# Dynamics
# ---------------------------------------------------------------------------------------------

def test_mass_matrix_symmetric_positive_definite(random_states):
    q, _, _ = random_states
    d = dynamics.mass_matrix(ROBOT, q)
    assert np.allclose(d, np.swapaxes(d, -1, -2), atol=1e-14)
    assert np.min(np.linalg.eigvalsh(d)) > 0
    # The x, y block is the total mass.
    assert np.allclose(d[:, 7:, 7:], ROBOT.total_mass * np.eye(2), atol=1e-12)


def test_d_and_n_do_not_depend_on_x(random_states):
    q, dq, _ = random_states
    shifted = q.copy()
    shifted[:, kinematics.X] += 3.7
    assert np.allclose(dynamics.mass_matrix(ROBOT, q), dynamics.mass_matrix(ROBOT, shifted), atol=1e-13)
    assert np.allclose(dynamics.velocity_terms(ROBOT, q, dq),
                       dynamics.velocity_terms(ROBOT, shifted, dq), atol=1e-12)
    assert np.allclose(dynamics.gravity_terms(ROBOT, q), dynamics.gravity_terms(ROBOT, shifted), atol=1e-12)


def test_gravity_is_gradient_of_potential(random_states):
    q, _, _ = random_states
    grad = np.empty_like(q)
    for j in range(9):
        step = np.zeros(9)
        step[j] = FD_STEP
        grad[:, j] = (dynamics.potential_energy(ROBOT, q + step)
                      - dynamics.potential_energy(ROBOT, q - step)) / (2 * FD_STEP)
    assert np.max(np.abs(grad - dynamics.gravity_terms(ROBOT, q))) < 1e-6


def test_velocity_terms_from_lagrange_equations(random_states):
    """N = Ddot qd - d/dq (1/2 qd^T D qd), computed by differences of D alone."""
    q, dq, _ = random_states
    d_dot = (dynamics.mass_matrix(ROBOT, q + FD_STEP * dq)
             - dynamics.mass_matrix(ROBOT, q - FD_STEP * dq)) / (2 * FD_STEP)
    grad_t = np.empty_like(q)
    for j in range(9):
        step = np.zeros(9)
        step[j] = FD_STEP
        grad_t[:, j] = (dynamics.kinetic_energy(ROBOT, q + step, dq)
                        - dynamics.kinetic_energy(ROBOT, q - step, dq)) / (2 * FD_STEP)
    expected = np.einsum("...ij,...j->...i", d_dot, dq) - grad_t
    assert np.max(np.abs(expected - dynamics.velocity_terms(ROBOT, q, dq))) < 1e-5


def test_power_balance_without_contact(random_states):
    """Unforced, unconstrained motion conserves energy: d/dt (T + V) = qd . B Gamma = 0."""
    q, dq, _ = random_states
    rhs = -(dynamics.velocity_terms(ROBOT, q, dq) + dynamics.gravity_terms(ROBOT, q))
    ddq = np.linalg.solve(dynamics.mass_matrix(ROBOT, q), rhs[..., None])[..., 0]
    energy = lambda t: (dynamics.kinetic_energy(ROBOT, q + t * dq + 0.5 * t**2 * ddq, dq + t * ddq)  # noqa: E731
                        + dynamics.potential_energy(ROBOT, q + t * dq + 0.5 * t**2 * ddq))
    power = (energy(FD_STEP) - energy(-FD_STEP)) / (2 * FD_STEP)
    assert np.max(np.abs(power)) < 1e-4


def test_vectorised_evaluation_equals_per_sample(random_states):
    q, dq, ddq = random_states
    batch = q.reshape(5, 8, 9), dq.reshape(5, 8, 9), ddq.reshape(5, 8, 9)
    rhs = dynamics.inverse_dynamics_rhs(ROBOT, *batch)
    assert rhs.shape == (5, 8, 9)
    for k in (0, 13, 39):
        one = dynamics.inverse_dynamics_rhs(ROBOT, q[k], dq[k], ddq[k])
        assert np.allclose(rhs.reshape(40, 9)[k], one, atol=1e-12)


# ---------------------------------------------------------------------------------------------
# Impacts and relabelling
# ---------------------------------------------------------------------------------------------

def landing_cases():
    """(kind, q, dq_minus, landing-foot velocity) for each impact, with physically meaningful
    pre-impact motion: the old contacts still, the landing part moving down and forward."""
    cases = []
    q = double_support_pose()
    # Gait 1: foot 2 flat (old stance), foot 1 arrives flat, moving down.
    e_x = np.eye(9)[kinematics.X]
    sole1 = kinematics.point_jacobian(ROBOT, q, "sole1")
    qf1_row = np.eye(9)[kinematics.QF1]
    dq = constrained_velocity(q, [(2, "flat")], [(sole1, [0.05, -0.25]), (qf1_row, 0.0), (e_x, 0.6)])
    cases.append((ImpactKind.FLAT, q, dq))
    # Gait 2: foot 1 arrives on its heel (toe up), foot 2 flat (old stance).
    q2 = q.copy()
    q2[kinematics.QF1] = 0.15
    q2[kinematics.X] -= kinematics.point_position(ROBOT, q2, "heel1")[0] \
        - kinematics.point_position(ROBOT, q, "heel1")[0]
    drop = kinematics.point_position(ROBOT, q2, "heel1")[1]
    q2[kinematics.QF2] = 0.0
    q2[kinematics.Y] -= drop  # heel on the floor; rear sole slightly below is irrelevant here
    heel1 = kinematics.point_jacobian(ROBOT, q2, "heel1")
    dq2 = constrained_velocity(q2, [(2, "toe")], [(heel1, [0.05, -0.25]), (e_x, 0.6)])
    cases.append((ImpactKind.HEEL, q2, dq2))
    # Gait 2, end of double support: foot 1 turning flat about its heel, toe coming down.
    dq3 = constrained_velocity(q, [(1, "heel"), (2, "toe")], [(qf1_row, -1.5), (e_x, 0.6)])
    cases.append((ImpactKind.FOREFOOT, q, dq3))
    return cases


@pytest.mark.parametrize("case", landing_cases(), ids=lambda c: c[0].value)
def test_impact_meets_its_defining_equations(case):
    kind, q, dq_minus = case
    result = impact(ROBOT, q, dq_minus, kind)
    contacts = IMPACT_CONTACTS[kind]
    jac = kinematics.stacked_contact_jacobian(ROBOT, q, contacts)
    impulse = np.concatenate([result.impulse1, result.impulse2])
    # Contacts after the impact are still.
    assert np.max(np.abs(jac @ result.dq_plus)) < 1e-12
    # Impulse balance D (qd+ - qd-) = J^T i.
    d = dynamics.mass_matrix(ROBOT, q)
    assert np.max(np.abs(d @ (result.dq_plus - dq_minus) - jac.T @ impulse)) < 1e-10
    # Energy does not grow.
    assert result.energy_loss >= -1e-12
    assert result.energy_after <= result.energy_before
    # Gauss's principle, an independent expression: qd+ is the D-orthogonal projection of qd- on
    # the null space of J.
    z = null_space(jac)
    projected = z @ np.linalg.solve(z.T @ d @ z, z.T @ d @ dq_minus)
    assert np.allclose(result.dq_plus, projected, atol=1e-10)
    # The landing foot arrives downwards, so the ground pushes it up.
    assert result.impulse1[1] > 0


def test_impact_without_approach_velocity_changes_nothing():
    q = double_support_pose()
    dq = constrained_velocity(q, [(1, "flat"), (2, "toe")], [(np.eye(9)[kinematics.X], 0.5)])
    result = impact(ROBOT, q, dq, "flat")
    assert np.allclose(result.dq_plus, dq, atol=1e-12)
    assert np.allclose(result.impulse1, 0, atol=1e-10) and np.allclose(result.impulse2, 0, atol=1e-10)


def test_relabel_twice_is_identity(random_states):
    q, dq, _ = random_states
    q = q.copy()
    q[:, kinematics.X] -= stance_origin_x(ROBOT, q)  # x measured from foot 1's stance origin
    q1, dq1 = relabel(ROBOT, q, dq)
    q2, dq2 = relabel(ROBOT, q1, dq1)
    assert np.allclose(q2, q, atol=1e-14) and np.allclose(dq2, dq, atol=0)


def test_relabel_swaps_legs_and_reorigins_x(random_states):
    q, dq, _ = random_states
    q_new, dq_new = relabel(ROBOT, q, dq)
    # The new foot 1 is the old foot 2, moved so its stance origin is at x = 0.
    shift = kinematics.point_position(ROBOT, q, "heel2")[:, 0] + ROBOT.heel_behind_ankle
    for new, old in [("heel1", "heel2"), ("toe1", "toe2"), ("heel2", "heel1"), ("knee1", "knee2")]:
        moved = kinematics.point_position(ROBOT, q, old) - np.stack([shift, 0 * shift], -1)
        assert np.allclose(kinematics.point_position(ROBOT, q_new, new), moved, atol=1e-13)
    assert np.allclose(stance_origin_x(ROBOT, q_new), 0, atol=1e-13)
    assert np.allclose(q_new[:, kinematics.Q5], q[:, kinematics.Q5])
    # The robot is symmetric, so energy and the CoM height are unchanged by the relabel.
    assert np.allclose(dynamics.kinetic_energy(ROBOT, q_new, dq_new),
                       dynamics.kinetic_energy(ROBOT, q, dq), rtol=1e-12)
    assert np.allclose(kinematics.com_position(ROBOT, q_new)[:, 1],
                       kinematics.com_position(ROBOT, q)[:, 1], atol=1e-13)


def test_flat_foot_zmp_and_point_force_moment():
    wrench = np.array([[3.0, 200.0, 200.0 * 0.05], [0.0, 100.0, -100.0 * 0.07], [1.0, 0.0, 5.0]])
    zmp = flat_foot_zmp(wrench)
    assert zmp[0] == pytest.approx(0.05) and zmp[1] == pytest.approx(-0.07)
    assert np.isnan(zmp[2])  # unloaded: no centre of pressure
    q = double_support_pose()
    # A vertical force at the heel of a flat foot has its CoP at the heel, l_f behind.
    moment = point_force_moment(ROBOT, q, 1, "heel", [0.0, 150.0])
    assert moment / 150.0 == pytest.approx(-ROBOT.heel_behind_ankle)
    moment = point_force_moment(ROBOT, q, 1, "toe", [0.0, 150.0])
    assert moment / 150.0 == pytest.approx(ROBOT.toe_ahead_of_ankle)


# ---------------------------------------------------------------------------------------------
# Bad input
# ---------------------------------------------------------------------------------------------

def test_nan_state_is_rejected_with_its_name():
    q = np.zeros(9)
    q[3] = np.nan
    with pytest.raises(ModelInputError, match="^q contains NaN or infinite entries$"):
        dynamics.mass_matrix(ROBOT, q)
    with pytest.raises(ModelInputError, match="^dq contains NaN"):
        dynamics.velocity_terms(ROBOT, np.zeros(9), np.full(9, np.inf))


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
    with pytest.raises(ModelInputError, match="impact kind must be one of"):
        impact(ROBOT, np.zeros(9), np.zeros(9), "knee")


def test_bad_parameters_are_rejected():
    with pytest.raises(ValueError, match="shin_mass must be non-negative"):
        RobotParameters(shin_mass=-1.0)
    with pytest.raises(ValueError, match="foot_inertia must be finite"):
        RobotParameters(foot_inertia=float("nan"))
    with pytest.raises(ValueError, match="heel_behind_ankle"):
        dataclasses.replace(ROBOT, heel_behind_ankle=0.3)


def test_inverse_dynamics_rhs_equals_d_qdd_plus_n_plus_q(random_states):
    q, dq, ddq = random_states
    expected = (np.einsum("...ij,...j->...i", dynamics.mass_matrix(ROBOT, q), ddq)
                + dynamics.velocity_terms(ROBOT, q, dq) + dynamics.gravity_terms(ROBOT, q))
    assert np.allclose(dynamics.inverse_dynamics_rhs(ROBOT, q, dq, ddq), expected, atol=1e-10)
