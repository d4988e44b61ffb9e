"""Dynamic model of Eq. (1) in absolute coordinates.

    D(q) qdd + N(q, qd) + Q(q) = B Gamma + J1(q)^T r1 + J2(q)^T r2

- ``D`` (9, 9): inertia matrix, ``sum_b m_b Jv_b^T Jv_b + I_b e_b e_b^T`` over the seven bodies,
  with Jv_b the Jacobian of body b's CoM and e_b the unit vector of its absolute angle (planar:
  a body's angular velocity is the rate of its own absolute angle).
- ``N`` (9,): Coriolis and centrifugal terms, ``sum_b m_b Jv_b^T (Jdot_b qd)`` by d'Alembert's
  principle (planar bodies have no gyroscopic term).
- ``Q`` (9,): gravity, the gradient of the potential ``g sum_b m_b y_b``.
- ``B`` (9, 6): ``kinematics.INPUT_MATRIX``; Gamma is the relative joint torques
  ``[ankle1, knee1, hip1, hip2, knee2, ankle2]``, each acting on the distal body from the
  proximal one, counterclockwise positive.

Everything is vectorised over leading sample axes.
"""

from __future__ import annotations

import numpy as np

from .kinematics import (BODY_ANGLE, BODY_NAMES, INPUT_MATRIX, N_COORDS, as_state, body_com_levers,
                         body_inertias, body_masses, lever_jacobians, lever_jdot_qdot,
                         lever_positions)
from .parameters import RobotParameters

_ANGLE_OF_BODY = np.array([BODY_ANGLE[b] for b in BODY_NAMES])


def mass_matrix(robot: RobotParameters, q) -> np.ndarray:
    """Inertia matrix D(q), shape (..., 9, 9), symmetric positive definite."""
    q = as_state(q, "q")
    jac = lever_jacobians(body_com_levers(robot), q)  # (..., 7, 2, 9)
    d = np.einsum("b,...bki,...bkj->...ij", body_masses(robot), jac, jac)
    rot = np.zeros((N_COORDS, N_COORDS))
    rot[_ANGLE_OF_BODY, _ANGLE_OF_BODY] = body_inertias(robot)
    return d + rot


def velocity_terms(robot: RobotParameters, q, dq) -> np.ndarray:
    """Coriolis and centrifugal vector N(q, qd), shape (..., 9)."""
    q, dq = as_state(q, "q"), as_state(dq, "dq")
    levers = body_com_levers(robot)
    jac = lever_jacobians(levers, q)
    acc = lever_jdot_qdot(levers, q, dq)  # (..., 7, 2)
    return np.einsum("b,...bki,...bk->...i", body_masses(robot), jac, acc)


def gravity_terms(robot: RobotParameters, q) -> np.ndarray:
    """Gravity vector Q(q), shape (..., 9): d(potential)/dq."""
    q = as_state(q, "q")
    jac = lever_jacobians(body_com_levers(robot), q)
    return robot.gravity * np.einsum("b,...bi->...i", body_masses(robot), jac[..., 1, :])


def kinetic_energy(robot: RobotParameters, q, dq) -> np.ndarray:
    """1/2 qd^T D(q) qd, shape (...), J."""
    dq = as_state(dq, "dq")
    return 0.5 * np.einsum("...i,...ij,...j->...", dq, mass_matrix(robot, q), dq)


def potential_energy(robot: RobotParameters, q) -> np.ndarray:
    """g * sum of m_b y_b, shape (...), J (zero at ground level)."""
    q = as_state(q, "q")
    y = lever_positions(body_com_levers(robot), q)[..., 1]
    return robot.gravity * np.einsum("b,...b->...", body_masses(robot), y)


def inverse_dynamics_rhs(robot: RobotParameters, q, dq, ddq) -> np.ndarray:
    """Left-hand side of Eq. (1), ``D qdd + N + Q``, shape (..., 9): the generalised force
    that the torques and the ground reactions must supply."""
    ddq = as_state(ddq, "ddq")
    return (np.einsum("...ij,...j->...i", mass_matrix(robot, q), ddq)
            + velocity_terms(robot, q, dq) + gravity_terms(robot, q))


def input_matrix() -> np.ndarray:
    """B of Eq. (1), shape (9, 6), entries -1, 0, 1 (errata item 2)."""
    return INPUT_MATRIX.copy()
