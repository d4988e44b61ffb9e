"""optimise.impact: the impacts meet their defining equations and Gauss's principle, the
relabelling, the flat foot's centre of pressure."""

import analytic_cases
import numpy as np
import pytest
from analytic_cases import ROBOT, constrained_velocity, double_support_pose
from scipy.linalg import null_space

from optimise import dynamics, kinematics
from optimise.impact import (
    IMPACT_CONTACTS,
    ImpactKind,
    flat_foot_zmp,
    impact,
    point_force_moment,
    relabel,
    stance_origin_x,
)
from optimise.kinematics import ModelInputError


@pytest.fixture(scope="module")
def random_states():
    return analytic_cases.random_states()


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


def test_unknown_impact_kind_is_rejected():
    with pytest.raises(ModelInputError, match="impact kind must be one of"):
        impact(ROBOT, np.zeros(9), np.zeros(9), "knee")
