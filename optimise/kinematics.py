"""Kinematics of the planar biped in the paper's absolute coordinates.

Nomenclature (docs/conventions.md)
----------------------------------
Frame: x forward, y up, origin on the ground; angles counterclockwise positive (x right, y up).

``q = [qf1, qf2, q1, q2, q3, q4, q5, x, y]``

====== ============================================ ========== =====================
entry  meaning                                      zero       positive
====== ============================================ ========== =====================
qf1    sole of foot 1 against the horizontal        sole flat  toe up (heel down)
qf2    sole of foot 2 against the horizontal        sole flat  toe up
q1     shin 1 against the downward vertical         vertical   ankle ahead of knee
q2     thigh 1 against the downward vertical        vertical   knee ahead of hip
q3     thigh 2 against the downward vertical        vertical   knee ahead of hip
q4     shin 2 against the downward vertical         vertical   ankle ahead of knee
q5     trunk against the upward vertical            upright    leaning back
x, y   hip joint in the world frame, m
====== ============================================ ========== =====================

Leg 1 is (foot 1, shin 1 = q1, thigh 1 = q2); leg 2 is (foot 2, shin 2 = q4, thigh 2 = q3).
Foot frame: origin at the ankle, x along the sole towards the toe, y up from the sole; the
heel is at (-l_f, -H_f), the toe at (L_f - l_f, -H_f) and the ankle's projection on the sole
("sole point", the reference of the flat-foot moment and of l_ZMP) at (0, -H_f).

Every point of the robot is written as ``p = (x, y) + sum_k R(q_k) L_k`` over the seven
absolute angles, with R the planar rotation and ``L_k`` the point's lever in body k's frame at
zero angle (the "lever table", shape (7, 2)). Its Jacobian and J-dot-q-dot then follow in closed
form (R' = R S with S the 90-degree rotation, R'' = -R), so nothing here is differentiated
numerically.

Relative joint angles (trunk as root): ``hip_i = thigh_i - q5``, ``knee_i = shin_i - thigh_i``,
``ankle_i = qf_i - shin_i``; joint order ``[ankle1, knee1, hip1, hip2, knee2, ankle2]``.

All functions are vectorised over leading sample axes: ``q`` of shape (..., 9) gives results
of shape (..., ...). None loops in Python over samples.
"""

from __future__ import annotations

import functools

import numpy as np

# Indices into q (their home is gaitspec, the gait file's contract).
from gaitspec import Q1, Q2, Q3, Q4, Q5, QF1, QF2, X, Y  # noqa: F401  (re-exported)

from .complex_step import as_array, zeros
from .parameters import RobotParameters

N_COORDS = 9
N_ANGLES = 7
N_JOINTS = 6

#: Angle indices of (foot, shin, thigh) for leg 1 and leg 2.
LEG_ANGLES = {1: (QF1, Q1, Q2), 2: (QF2, Q4, Q3)}

#: The rigid bodies, in a fixed order, and the index of each body's absolute angle in q.
BODY_NAMES: tuple[str, ...] = ("foot1", "shin1", "thigh1", "thigh2", "shin2", "foot2", "trunk")
BODY_ANGLE = {"foot1": QF1, "shin1": Q1, "thigh1": Q2, "thigh2": Q3, "shin2": Q4, "foot2": QF2,
              "trunk": Q5}

#: Contact kinds and the number of constraint rows each imposes on its foot.
CONTACT_ROWS = {"heel": 2, "toe": 2, "flat": 3}


class ModelInputError(ValueError):
    """A state or argument handed to the analytic model is malformed (shape, NaN, name)."""


def as_state(value, name: str, size: int = N_COORDS) -> np.ndarray:
    """Return ``value`` as a float array whose last axis has ``size`` entries, all finite.

    Raises ModelInputError naming ``name`` and the problem otherwise.
    """
    try:
        arr = as_array(value)  # complex for a complex-step derivative
    except (TypeError, ValueError) as exc:
        raise ModelInputError(f"{name} must be numeric: {exc}") from None
    if arr.ndim == 0 or arr.shape[-1] != size:
        raise ModelInputError(f"{name} must have shape (..., {size}), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ModelInputError(f"{name} contains NaN or infinite entries")
    return arr


def _check_foot(foot: int) -> int:
    if foot not in (1, 2):
        raise ModelInputError(f"foot must be 1 or 2, got {foot!r}")
    return foot


# --------------------------------------------------------------------------------------------
# Lever tables
# --------------------------------------------------------------------------------------------

def _foot_point_lever(robot: RobotParameters, foot: int, local: tuple[float, float]) -> np.ndarray:
    """Lever table (7, 2) of a point fixed in foot ``foot`` at ``local`` (foot frame, from ankle)."""
    foot_k, shin_k, thigh_k = LEG_ANGLES[foot]
    lever = np.zeros((N_ANGLES, 2))
    lever[thigh_k] = (0.0, -robot.thigh_length)
    lever[shin_k] = (0.0, -robot.shin_length)
    lever[foot_k] = local
    return lever


def _named_point_lever(robot: RobotParameters, name: str) -> np.ndarray:
    """Lever table of a named point: hip, knee1/2, ankle1/2, heel1/2, toe1/2, sole1/2."""
    lever = np.zeros((N_ANGLES, 2))
    if name == "hip":
        return lever
    base, digit = name[:-1], name[-1:]
    if digit not in ("1", "2"):
        raise ModelInputError(f"unknown point {name!r}")
    foot = int(digit)
    foot_k, shin_k, thigh_k = LEG_ANGLES[foot]
    if base == "knee":
        lever[thigh_k] = (0.0, -robot.thigh_length)
        return lever
    locals_ = {
        "ankle": (0.0, 0.0),
        "heel": (-robot.heel_behind_ankle, -robot.ankle_height),
        "toe": (robot.toe_ahead_of_ankle, -robot.ankle_height),
        "sole": (0.0, -robot.ankle_height),
    }
    if base not in locals_:
        raise ModelInputError(f"unknown point {name!r}")
    return _foot_point_lever(robot, foot, locals_[base])


@functools.lru_cache(maxsize=64)
def _point_levers(robot: RobotParameters, names: tuple[str, ...]) -> np.ndarray:
    levers = np.stack([_named_point_lever(robot, n) for n in names])
    levers.setflags(write=False)
    return levers


@functools.lru_cache(maxsize=16)
def body_com_levers(robot: RobotParameters) -> np.ndarray:
    """Lever tables of the seven bodies' centres of mass, shape (7 bodies, 7 angles, 2)."""
    levers = np.zeros((len(BODY_NAMES), N_ANGLES, 2))
    for b, body in enumerate(BODY_NAMES):
        if body == "trunk":
            levers[b, Q5] = (0.0, robot.trunk_com_above_hip)
            continue
        foot = int(body[-1])
        foot_k, shin_k, thigh_k = LEG_ANGLES[foot]
        if body.startswith("thigh"):
            levers[b, thigh_k] = (0.0, -robot.thigh_com_below_hip)
        elif body.startswith("shin"):
            levers[b, thigh_k] = (0.0, -robot.thigh_length)
            levers[b, shin_k] = (0.0, -robot.shin_com_below_knee)
        else:
            levers[b] = _foot_point_lever(robot, foot, (robot.foot_com_forward, -robot.foot_com_below))
    levers.setflags(write=False)
    return levers


@functools.lru_cache(maxsize=16)
def body_masses(robot: RobotParameters) -> np.ndarray:
    """Masses of BODY_NAMES, shape (7,), kg."""
    per_body = {"foot": robot.foot_mass, "shin": robot.shin_mass, "thigh": robot.thigh_mass,
                "trunk": robot.trunk_mass}
    masses = np.array([per_body[b.rstrip("12")] for b in BODY_NAMES])
    masses.setflags(write=False)
    return masses


@functools.lru_cache(maxsize=16)
def body_inertias(robot: RobotParameters) -> np.ndarray:
    """Moments of inertia of BODY_NAMES about their CoMs, shape (7,), kg*m^2."""
    per_body = {"foot": robot.foot_inertia, "shin": robot.shin_inertia,
                "thigh": robot.thigh_inertia, "trunk": robot.trunk_inertia}
    inertias = np.array([per_body[b.rstrip("12")] for b in BODY_NAMES])
    inertias.setflags(write=False)
    return inertias


# --------------------------------------------------------------------------------------------
# Generic lever kinematics: levers of shape (P, 7, 2)
# --------------------------------------------------------------------------------------------

def lever_positions(levers: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Positions of P lever-defined points: (..., 9) -> (..., P, 2)."""
    c, s = np.cos(q[..., :N_ANGLES]), np.sin(q[..., :N_ANGLES])
    lx, ly = levers[..., 0], levers[..., 1]
    lxt, lyt = lx.T, ly.T   # (..., k) @ (k, p) -> (..., p)
    px = q[..., None, X] + c @ lxt - s @ lyt
    py = q[..., None, Y] + s @ lxt + c @ lyt
    return np.stack([px, py], axis=-1)


def lever_jacobians(levers: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Jacobians d p / d q of P lever-defined points: (..., 9) -> (..., P, 2, 9)."""
    c, s = np.cos(q[..., None, :N_ANGLES]), np.sin(q[..., None, :N_ANGLES])
    lx, ly = levers[..., 0], levers[..., 1]
    lead = q.shape[:-1]
    jac = zeros(lead + (levers.shape[0], 2, N_COORDS), q)
    jac[..., 0, :N_ANGLES] = -lx * s - ly * c
    jac[..., 1, :N_ANGLES] = lx * c - ly * s
    jac[..., 0, X] = 1.0
    jac[..., 1, Y] = 1.0
    return jac


def lever_jdot_qdot(levers: np.ndarray, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
    """J-dot times q-dot of P lever-defined points: (..., 9), (..., 9) -> (..., P, 2).

    Since d^2/dt^2 R(q_k) L = R(q_k) S L qdd_k - R(q_k) L qd_k^2, the velocity-product part of
    a point's acceleration is -sum_k R(q_k) L_k qd_k^2.
    """
    c, s = np.cos(q[..., :N_ANGLES]), np.sin(q[..., :N_ANGLES])
    w2 = dq[..., :N_ANGLES] ** 2
    lx, ly = levers[..., 0], levers[..., 1]
    cw, sw, lxt, lyt = c * w2, s * w2, lx.T, ly.T
    ax = -(cw @ lxt - sw @ lyt)
    ay = -(sw @ lxt + cw @ lyt)
    return np.stack([ax, ay], axis=-1)


# --------------------------------------------------------------------------------------------
# Named points and foot contacts
# --------------------------------------------------------------------------------------------

def point_position(robot: RobotParameters, q, point: str) -> np.ndarray:
    """World position of a named point (hip, knee1, ankle2, heel1, toe2, sole1, ...), (..., 2)."""
    q = as_state(q, "q")
    return lever_positions(_point_levers(robot, (point,)), q)[..., 0, :]


def point_jacobian(robot: RobotParameters, q, point: str) -> np.ndarray:
    """Jacobian of a named point's position with respect to q, shape (..., 2, 9)."""
    q = as_state(q, "q")
    return lever_jacobians(_point_levers(robot, (point,)), q)[..., 0, :, :]


def point_jdot_qdot(robot: RobotParameters, q, dq, point: str) -> np.ndarray:
    """J-dot q-dot of a named point, shape (..., 2): its acceleration when q-double-dot is 0."""
    q, dq = as_state(q, "q"), as_state(dq, "dq")
    return lever_jdot_qdot(_point_levers(robot, (point,)), q, dq)[..., 0, :]


def _check_kind(kind: str) -> str:
    if kind not in CONTACT_ROWS:
        raise ModelInputError(f"contact kind must be one of {sorted(CONTACT_ROWS)}, got {kind!r}")
    return kind


def _contact_point(foot: int, kind: str) -> str:
    """The named point a contact of ``kind`` on ``foot`` constrains: its heel, toe or sole point."""
    _check_foot(foot)
    _check_kind(kind)
    return {"heel": "heel", "toe": "toe", "flat": "sole"}[kind] + str(foot)


def contact_position(robot: RobotParameters, q, foot: int, kind: str) -> np.ndarray:
    """Constrained quantities of a contact, shape (..., 2) or (..., 3).

    heel / toe: that point's (x, y) (A1, A5). flat: the sole point's (x, y) and the foot angle
    qf (A9). A rigid contact holds them constant (y = 0 and qf = 0 on flat ground).
    """
    point = _contact_point(foot, kind)
    pos = point_position(robot, q, point)
    if kind != "flat":
        return pos
    q = as_array(q)
    return np.concatenate([pos, q[..., LEG_ANGLES[foot][0], None]], axis=-1)


def contact_jacobian(robot: RobotParameters, q, foot: int, kind: str) -> np.ndarray:
    """Contact Jacobian J_h, J_t (..., 2, 9) or J_f (..., 3, 9) of foot ``foot`` (A3, A7, A11).

    ``J^T r`` is the generalised force of the ground wrench ``r = [r_x, r_y(, M)]`` acting on the
    foot at the heel, the toe, or (flat) at the sole point with moment M about it.
    """
    point = _contact_point(foot, kind)
    jac = point_jacobian(robot, q, point)
    if kind != "flat":
        return jac
    angle_row = np.zeros(jac.shape[:-2] + (1, N_COORDS))
    angle_row[..., 0, LEG_ANGLES[foot][0]] = 1.0
    return np.concatenate([jac, angle_row], axis=-2)


def contact_jdot_qdot(robot: RobotParameters, q, dq, foot: int, kind: str) -> np.ndarray:
    """J-dot q-dot of a contact, shape (..., 2) or (..., 3) (A4, A8, A12)."""
    point = _contact_point(foot, kind)
    acc = point_jdot_qdot(robot, q, dq, point)
    if kind != "flat":
        return acc
    return np.concatenate([acc, np.zeros(acc.shape[:-1] + (1,))], axis=-1)


def stacked_contact_jacobian(robot: RobotParameters, q, contacts) -> np.ndarray:
    """Rows of several contacts stacked, e.g. contacts = [(1, "flat"), (2, "toe")] -> (..., 5, 9)."""
    return np.concatenate([contact_jacobian(robot, q, f, k) for f, k in contacts], axis=-2)


def stacked_contact_jdot_qdot(robot: RobotParameters, q, dq, contacts) -> np.ndarray:
    """J-dot q-dot of several contacts stacked, matching stacked_contact_jacobian's rows."""
    return np.concatenate([contact_jdot_qdot(robot, q, dq, f, k) for f, k in contacts], axis=-1)


# --------------------------------------------------------------------------------------------
# Centre of mass
# --------------------------------------------------------------------------------------------

def body_com_positions(robot: RobotParameters, q) -> np.ndarray:
    """CoM of each body of BODY_NAMES, shape (..., 7, 2)."""
    q = as_state(q, "q")
    return lever_positions(body_com_levers(robot), q)


def com_position(robot: RobotParameters, q) -> np.ndarray:
    """Whole-robot centre of mass (x_g, y_g), shape (..., 2)."""
    m = body_masses(robot)
    return np.einsum("b,...bi->...i", m, body_com_positions(robot, q)) / m.sum()


def com_jacobian(robot: RobotParameters, q) -> np.ndarray:
    """Jacobian of the centre of mass, shape (..., 2, 9)."""
    q = as_state(q, "q")
    m = body_masses(robot)
    return np.einsum("b,...bij->...ij", m, lever_jacobians(body_com_levers(robot), q)) / m.sum()


def com_velocity(robot: RobotParameters, q, dq) -> np.ndarray:
    """Velocity of the centre of mass, shape (..., 2)."""
    dq = as_state(dq, "dq")
    return np.einsum("...ij,...j->...i", com_jacobian(robot, q), dq)


def com_acceleration(robot: RobotParameters, q, dq, ddq) -> np.ndarray:
    """Acceleration of the centre of mass, shape (..., 2)."""
    q, dq, ddq = as_state(q, "q"), as_state(dq, "dq"), as_state(ddq, "ddq")
    m = body_masses(robot)
    levers = body_com_levers(robot)
    acc = (np.einsum("...bij,...j->...bi", lever_jacobians(levers, q), ddq)
           + lever_jdot_qdot(levers, q, dq))
    return np.einsum("b,...bi->...i", m, acc) / m.sum()


# --------------------------------------------------------------------------------------------
# Joints
# --------------------------------------------------------------------------------------------

def _input_matrix() -> np.ndarray:
    # Column j is d(relative angle j)/dq. By virtual work the generalised force of the joint
    # torques is B Gamma with this B (docs/paper.md, erratum 2: entries -1, 0, 1).
    b = np.zeros((N_COORDS, N_JOINTS))
    pairs = [(QF1, Q1), (Q1, Q2), (Q2, Q5), (Q3, Q5), (Q4, Q3), (QF2, Q4)]  # (distal, proximal)
    for j, (distal, proximal) in enumerate(pairs):
        b[distal, j] = 1.0
        b[proximal, j] = -1.0
    b.setflags(write=False)
    return b


#: B of Eq. (1), shape (9, 6): generalised force = B @ Gamma.
INPUT_MATRIX = _input_matrix()


def joint_angles(q) -> np.ndarray:
    """Relative joint angles [ankle1, knee1, hip1, hip2, knee2, ankle2], shape (..., 6), rad."""
    return as_state(q, "q") @ INPUT_MATRIX


def joint_rates(dq) -> np.ndarray:
    """Relative joint rates, shape (..., 6), rad/s (same map as joint_angles)."""
    return as_state(dq, "dq") @ INPUT_MATRIX
