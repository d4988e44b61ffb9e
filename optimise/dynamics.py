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

from .kinematics import (
    BODY_ANGLE,
    BODY_NAMES,
    INPUT_MATRIX,
    N_COORDS,
    as_state,
    body_com_levers,
    body_inertias,
    body_masses,
    lever_jacobians,
    lever_jdot_qdot,
    lever_positions,
)
from .parameters import RobotParameters

_ANGLE_OF_BODY = np.array([BODY_ANGLE[b] for b in BODY_NAMES])


def _stacked_com_jacobians(robot: RobotParameters, q) -> np.ndarray:
    """CoM Jacobians of the seven bodies stacked as rows, (..., 14, 9) (matmul-friendly)."""
    jac = lever_jacobians(body_com_levers(robot), q)  # (..., 7, 2, 9)
    return jac.reshape(jac.shape[:-3] + (2 * len(BODY_NAMES), N_COORDS))


def mass_matrix(robot: RobotParameters, q) -> np.ndarray:
    """Inertia matrix D(q), shape (..., 9, 9), symmetric positive definite."""
    q = as_state(q, "q")
    weighted = _stacked_com_jacobians(robot, q) * np.repeat(np.sqrt(body_masses(robot)), 2)[:, None]
    d = np.swapaxes(weighted, -1, -2) @ weighted
    d[..., _ANGLE_OF_BODY, _ANGLE_OF_BODY] += body_inertias(robot)
    return d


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
    that the torques and the ground reactions must supply.

    Computed without forming D, by d'Alembert: ``sum_b Jv_b^T m_b (a_b + g e_y) + I_b qdd_b``
    with ``a_b = Jv_b qdd + Jdot_b qd`` each body's CoM acceleration (tests check it against
    ``D qdd + N + Q`` term by term).
    """
    q, dq, ddq = as_state(q, "q"), as_state(dq, "dq"), as_state(ddq, "ddq")
    levers = body_com_levers(robot)
    jac = _stacked_com_jacobians(robot, q)                                 # (..., 14, 9)
    acc = (jac @ ddq[..., None])[..., 0] + lever_jdot_qdot(levers, q, dq).reshape(
        q.shape[:-1] + (2 * len(BODY_NAMES),))
    acc[..., 1::2] += robot.gravity
    force = acc * np.repeat(body_masses(robot), 2)
    rhs = (np.swapaxes(jac, -1, -2) @ force[..., None])[..., 0]
    rhs[..., _ANGLE_OF_BODY] += body_inertias(robot) * ddq[..., _ANGLE_OF_BODY]
    return rhs


def input_matrix() -> np.ndarray:
    """B of Eq. (1), shape (9, 6), entries -1, 0, 1 (docs/paper.md, erratum 2)."""
    return INPUT_MATRIX.copy()
