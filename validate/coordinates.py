"""The map between the paper's absolute coordinates and MuJoCo's, written from docs/conventions.md.

Paper (gait file) order, absolute angles: ``q = [qf1, qf2, q1, q2, q3, q4, q5, x, y]``.
MuJoCo order (``models/biped_planar.xml``), relative joint angles:
``qpos = [x, y, q5, hip1, knee1, ankle1, hip2, knee2, ankle2]`` with (trunk as the root)

    hip_i = thigh_i - q5,   knee_i = shin_i - thigh_i,   ankle_i = qf_i - shin_i,

where leg 1 is (qf1, shin q1, thigh q2) and leg 2 is (qf2, shin q4, thigh q3). MuJoCo's z is the
paper's y. The map is linear and constant, ``q = ABS_FROM_MUJOCO @ qpos``, so it maps rates and
accelerations too, and generalised forces by the transpose:
``force_mujoco = ABS_FROM_MUJOCO.T @ force_absolute``.

The names come from ``gaitspec`` (the gait file's contract); the map is written independently of
``optimise`` on purpose: the cross-check tests compare the
analytic model with MuJoCo through it.
"""

from __future__ import annotations

import numpy as np

from gaitspec import COORDINATE_NAMES, JOINT_NAMES

PAPER_COORDINATES = COORDINATE_NAMES
MUJOCO_JOINTS = ("root_x", "root_z", "root_pitch", "hip1", "knee1", "ankle1", "hip2", "knee2",
                 "ankle2")
#: Actuator (torque) order, equal to the gait file's ``joints``.
ACTUATED_JOINTS = JOINT_NAMES
#: Index in MuJoCo's qpos of each actuated joint, in the actuator order.
ACTUATOR_QPOS = np.array([MUJOCO_JOINTS.index(j) for j in ACTUATED_JOINTS])
ACTUATOR_QPOS.setflags(write=False)


def _absolute_from_mujoco() -> np.ndarray:
    # Each absolute angle is the sum of the relative angles on the path from the trunk.
    rows = {
        "x": {"root_x": 1},
        "y": {"root_z": 1},
        "q5": {"root_pitch": 1},
        "q2": {"root_pitch": 1, "hip1": 1},
        "q1": {"root_pitch": 1, "hip1": 1, "knee1": 1},
        "qf1": {"root_pitch": 1, "hip1": 1, "knee1": 1, "ankle1": 1},
        "q3": {"root_pitch": 1, "hip2": 1},
        "q4": {"root_pitch": 1, "hip2": 1, "knee2": 1},
        "qf2": {"root_pitch": 1, "hip2": 1, "knee2": 1, "ankle2": 1},
    }
    t = np.zeros((9, 9))
    for i, name in enumerate(PAPER_COORDINATES):
        for joint, coef in rows[name].items():
            t[i, MUJOCO_JOINTS.index(joint)] = coef
    t.setflags(write=False)
    return t


#: q_absolute = ABS_FROM_MUJOCO @ q_mujoco, shape (9, 9).
ABS_FROM_MUJOCO = _absolute_from_mujoco()
#: q_mujoco = MUJOCO_FROM_ABS @ q_absolute (integer entries, exact).
MUJOCO_FROM_ABS = np.rint(np.linalg.inv(ABS_FROM_MUJOCO))
MUJOCO_FROM_ABS.setflags(write=False)


def _check(vec, name: str) -> np.ndarray:
    arr = np.asarray(vec, dtype=float)
    if arr.ndim == 0 or arr.shape[-1] != 9:
        raise ValueError(f"{name} must have shape (..., 9), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} contains NaN or infinite entries")
    return arr


def absolute_to_mujoco(q) -> np.ndarray:
    """Paper coordinates (or rates) (..., 9) -> MuJoCo qpos (or qvel) (..., 9)."""
    return _check(q, "absolute coordinates") @ MUJOCO_FROM_ABS.T


def mujoco_to_absolute(qpos) -> np.ndarray:
    """MuJoCo qpos (or qvel) (..., 9) -> paper coordinates (or rates) (..., 9)."""
    return _check(qpos, "MuJoCo coordinates") @ ABS_FROM_MUJOCO.T


def force_to_mujoco(force_absolute) -> np.ndarray:
    """Generalised force in paper coordinates (..., 9) -> in MuJoCo's (..., 9)."""
    return _check(force_absolute, "generalised force") @ ABS_FROM_MUJOCO


def inertia_to_mujoco(inertia_absolute) -> np.ndarray:
    """An inertia matrix in paper coordinates (..., 9, 9) -> MuJoCo's: T^T D T."""
    d = np.asarray(inertia_absolute, dtype=float)
    return ABS_FROM_MUJOCO.T @ d @ ABS_FROM_MUJOCO
