"""Shared cases of the analytic-model tests: seeded random states and hand-built poses."""

import numpy as np

from gaitspec import Q1, Q2, Q3, Q4, QF2, X, Y
from optimise import kinematics
from optimise.parameters import DEFAULT_ROBOT

ROBOT = DEFAULT_ROBOT
POINTS = ["hip", "knee1", "ankle1", "heel1", "toe1", "sole1", "knee2", "ankle2", "heel2",
          "toe2", "sole2"]
FD_STEP = 1e-6         # central difference step: truncation ~1e-12, rounding ~1e-10
FD_TOL = 1e-7          # agreement expected of a central first difference at that step
FD2_STEP = 1e-4        # second difference step: truncation ~1e-8, rounding ~1e-8
FD2_TOL = 1e-6


def random_states(n: int = 40, seed: int = 7):
    """n seeded random (q, dq, ddq), each (n, 9), with the hip 0.5-1 m up."""
    rng = np.random.default_rng(seed)
    q = rng.uniform(-1, 1, (n, 9))
    q[:, Y] = rng.uniform(0.5, 1.0, n)
    dq = rng.normal(0, 2, (n, 9))
    ddq = rng.normal(0, 5, (n, 9))
    return q, dq, ddq


def double_support_pose(rear_foot_angle=0.0):
    """Hip over two flat-footed legs 0.3 rad apart (front thigh forward), feet on the floor."""
    q = np.zeros(9)
    q[Q2], q[Q1] = 0.3, 0.25
    q[Q3], q[Q4] = -0.3, -0.25
    q[QF2] = rear_foot_angle
    q[Y] = ROBOT.thigh_length * np.cos(0.3) + ROBOT.shin_length * np.cos(0.25) + ROBOT.ankle_height
    q[X] = -kinematics.point_position(ROBOT, q, "sole1")[0] + q[X]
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
