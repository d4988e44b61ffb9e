"""Closed-chain kinematics of each phase: full q, qd, qdd from the phase's independent coordinates.

Within a step the stance foot (foot 1) keeps its heel at ``(-l_f, 0)`` and, when flat, its sole
point at the origin (x is measured from the stance origin, see ``optimise.impact``). Foot 2's
toe, in double support, stays where the step's landing left it.

======== ============================ =========================== ===========================
phase    contacts                     independent coordinates     dependent coordinates
======== ============================ =========================== ===========================
``ss``   foot 1 flat                  qf2, q1, q2, q3, q4, q5     qf1 = 0, x, y
``ds1``  foot 1 flat, foot 2 toe      qf2, q1, q2, q5             qf1 = 0, x, y, q3, q4
``ds2``  foot 1 heel, foot 2 toe      qf1, qf2, q1, q2, q5        x, y, q3, q4
======== ============================ =========================== ===========================

Positions come from forward kinematics of leg 1 (hip from the stance foot) and closed-form
inverse kinematics of leg 2 (``optimise.leg_ik``) where foot 2's toe is fixed. Rates and
accelerations of the dependent coordinates come from the contact constraints themselves,
``J qd = 0`` and ``J qdd + Jdot qd = 0`` (Appendix A), solved for the dependent columns.

Where an inverse-kinematics leg is out of reach, its angles are computed for an ankle pulled back
to ``REACH_FLOOR`` short of full extension so that every number stays finite, and the true
``reach_margin`` (negative: out of reach) is returned for the optimiser's constraints to reject.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .complex_step import as_array, maximum, norm, zeros
from .kinematics import (
    Q1,
    Q2,
    Q3,
    Q4,
    Q5,
    QF1,
    QF2,
    X,
    Y,
    contact_jacobian,
    contact_jdot_qdot,
    stacked_contact_jacobian,
    stacked_contact_jdot_qdot,
)
from .leg_ik import leg_angles
from .parameters import RobotParameters

#: m: an out-of-reach IK leg is evaluated this far short of straight (keeps numbers finite; the
#: reported reach margin stays the true, negative one).
REACH_FLOOR = 1e-5


@dataclass(frozen=True)
class PhaseSpec:
    """Contacts and coordinate split of one phase."""

    name: str
    contacts: tuple[tuple[int, str], ...]
    independent: tuple[int, ...]
    dependent: tuple[int, ...]


SINGLE_SUPPORT = PhaseSpec("ss", ((1, "flat"),), (QF2, Q1, Q2, Q3, Q4, Q5), (QF1, X, Y))
DOUBLE_SUPPORT_1 = PhaseSpec("ds1", ((1, "flat"), (2, "toe")), (QF2, Q1, Q2, Q5), (QF1, X, Y, Q3, Q4))
DOUBLE_SUPPORT_2 = PhaseSpec("ds2", ((1, "heel"), (2, "toe")), (QF1, QF2, Q1, Q2, Q5), (X, Y, Q3, Q4))
DOUBLE_SUPPORT = {1: DOUBLE_SUPPORT_1, 2: DOUBLE_SUPPORT_2}


@dataclass(frozen=True)
class PhaseMotion:
    """Full motion of a phase at its samples: q, dq, ddq (..., N, 9); reach_margin (..., N) of the
    inverse-kinematics leg (+inf where no leg is solved by inverse kinematics)."""

    q: np.ndarray
    dq: np.ndarray
    ddq: np.ndarray
    reach_margin: np.ndarray


def _rot(angle, local):
    c, s = np.cos(angle), np.sin(angle)
    return np.stack([local[0] * c - local[1] * s, local[0] * s + local[1] * c], -1)


def _leg_vector(robot: RobotParameters, thigh, shin):
    """Ankle minus hip for a leg with these absolute angles, (..., 2)."""
    return np.stack([robot.thigh_length * np.sin(thigh) + robot.shin_length * np.sin(shin),
                     -robot.thigh_length * np.cos(thigh) - robot.shin_length * np.cos(shin)], -1)


def solve_leg(robot: RobotParameters, hip, ankle):
    """Flexed-knee (thigh, shin, reach_margin) placing ``ankle`` from ``hip``; finite everywhere."""
    rel = np.asarray(ankle) - np.asarray(hip)
    dist = norm(rel, axis=-1)
    reach = robot.leg_reach
    margin = reach - dist
    limit = reach - REACH_FLOOR
    scale = np.where(np.real(dist) > limit, limit / maximum(dist, 1e-12), 1.0)
    ik = leg_angles(robot, np.zeros_like(rel), rel * scale[..., None])
    return ik.thigh, ik.shin, margin


def positions(robot: RobotParameters, phase: PhaseSpec, theta, toe2=None):
    """Full q (..., N, 9) and reach margin (..., N) from independent coordinates theta (..., N, k).

    toe2 (..., 2): foot 2's fixed toe position, required in double support.
    """
    lead = theta.shape[:-1]
    q = zeros(lead + (9,), theta, toe2)
    q[..., list(phase.independent)] = theta
    heel, toe, hf = robot.heel_behind_ankle, robot.toe_ahead_of_ankle, robot.ankle_height
    if phase.name == "ds2":
        ankle1 = np.array([-heel, 0.0]) - _rot(q[..., QF1], (-heel, -hf))
    else:
        ankle1 = np.broadcast_to(np.array([0.0, hf]), lead + (2,))
    hip = ankle1 - _leg_vector(robot, q[..., Q2], q[..., Q1])
    q[..., X], q[..., Y] = hip[..., 0], hip[..., 1]
    margin = np.full(lead, np.inf)
    if phase.name != "ss":
        toe2 = np.asarray(toe2)[..., None, :]
        ankle2 = toe2 - _rot(q[..., QF2], (toe, -hf))
        thigh, shin, margin = solve_leg(robot, hip, ankle2)
        q[..., Q3], q[..., Q4] = thigh, shin
    return q, margin


def complete_rates(robot: RobotParameters, phase: PhaseSpec, q, dtheta, jac=None):
    """Full qd (..., N, 9) from the independent rates, through J qd = 0.

    jac: the phase's stacked contact Jacobian at q, if already computed."""
    jac = stacked_contact_jacobian(robot, q, phase.contacts) if jac is None else jac
    dep, ind = list(phase.dependent), list(phase.independent)
    rhs = -np.einsum("...ij,...j->...i", jac[..., ind], dtheta)
    dq = zeros(q.shape, q, dtheta)
    dq[..., ind] = dtheta
    dq[..., dep] = np.linalg.solve(jac[..., dep], rhs[..., None])[..., 0]
    return dq


def complete_accelerations(robot: RobotParameters, phase: PhaseSpec, q, dq, ddtheta, jac=None):
    """Full qdd (..., N, 9) from the independent accelerations, through J qdd + Jdot qd = 0."""
    jac = stacked_contact_jacobian(robot, q, phase.contacts) if jac is None else jac
    dep, ind = list(phase.dependent), list(phase.independent)
    rhs = -(np.einsum("...ij,...j->...i", jac[..., ind], ddtheta)
            + stacked_contact_jdot_qdot(robot, q, dq, phase.contacts))
    ddq = zeros(q.shape, q, dq, ddtheta)
    ddq[..., ind] = ddtheta
    ddq[..., dep] = np.linalg.solve(jac[..., dep], rhs[..., None])[..., 0]
    return ddq


def phase_motion(robot: RobotParameters, phase: PhaseSpec, theta, dtheta, ddtheta, toe2=None):
    """The full motion of a phase from its independent coordinates and their derivatives."""
    q, margin = positions(robot, phase, theta, toe2)
    jac = stacked_contact_jacobian(robot, q, phase.contacts)
    dq = complete_rates(robot, phase, q, dtheta, jac)
    ddq = complete_accelerations(robot, phase, q, dq, ddtheta, jac)
    return PhaseMotion(q=q, dq=dq, ddq=ddq, reach_margin=margin)


def landing_configuration(robot: RobotParameters, gait: int, step_length, hip_x, hip_y, trunk,
                          swing_foot_angle=None):
    """The configuration at the swing foot's landing (labels before the swap), and reach margins.

    Foot 1 (stance) is flat with its sole point at the origin; foot 2 lands with its stance origin
    (heel x + l_f) at ``step_length``: flat for gait 1, on its heel at angle ``swing_foot_angle``
    (toe up, > 0) for gait 2. The hip is at (hip_x, hip_y), the trunk at ``trunk``.
    Returns q (..., 9) and the reach margins of leg 1 and leg 2, each (...).
    """
    heel, hf = robot.heel_behind_ankle, robot.ankle_height
    step_length = as_array(step_length)
    lead = step_length.shape
    q = zeros(lead + (9,), step_length, hip_x, hip_y, trunk, swing_foot_angle)
    q[..., X], q[..., Y], q[..., Q5] = hip_x, hip_y, trunk
    hip = q[..., [X, Y]]
    ankle1 = np.broadcast_to(np.array([0.0, hf]), lead + (2,))
    q[..., Q2], q[..., Q1], margin1 = solve_leg(robot, hip, ankle1)
    if gait == 1:
        ankle2 = np.stack([step_length, np.full(lead, hf)], -1)
    else:
        q[..., QF2] = swing_foot_angle
        heel2 = np.stack([step_length - heel, np.zeros(lead)], -1)
        ankle2 = heel2 - _rot(q[..., QF2], (-heel, -hf))
    q[..., Q3], q[..., Q4], margin2 = solve_leg(robot, hip, ankle2)
    return q, margin1, margin2


def contact_velocity(robot: RobotParameters, q, dq, foot: int, kind: str):
    """Velocity of a contact's constrained quantities, J qd, shape (..., 2) or (..., 3)."""
    return np.einsum("...ij,...j->...i", contact_jacobian(robot, q, foot, kind), dq)


def contact_acceleration(robot: RobotParameters, q, dq, ddq, foot: int, kind: str):
    """Acceleration of a contact's constrained quantities, J qdd + Jdot qd."""
    return (np.einsum("...ij,...j->...i", contact_jacobian(robot, q, foot, kind), ddq)
            + contact_jdot_qdot(robot, q, dq, foot, kind))
