"""A perfect replay, made without MuJoCo: the plan itself as a ``SimTrace``.

Positions, rates and torques are the plan's; each foot's ground force is the planned reaction,
applied at the planned centre of pressure (a flat foot at ``M / r_y`` from its sole point, a heel
or toe contact at that point); each impact adds its planned impulse, spread over 5 ms from the
planned time. Contact sites come from the analytic kinematics. Every check should pass on it,
and a test can push one quantity just past one threshold and see that check, and only it, fail.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from gaitspec import Q5, X, Y
from optimise.kinematics import point_jacobian, point_position
from optimise.parameters import DEFAULT_ROBOT
from validate.events import FLAT, HEEL, NONE, TOE
from validate.gaitfile import GaitPlan
from validate.reference import reference
from validate.replay import POST_LANDING_TIME, SimTrace

DT = 0.001
ROBOT = DEFAULT_ROBOT
WEIGHT = ROBOT.total_mass * ROBOT.gravity
IMPULSE_SAMPLES = 5  # ms over which an impact's impulse is delivered


def _world(planar):
    """(..., 2) planar (x, y) -> (..., 3) MuJoCo world (x, 0, z)."""
    planar = np.asarray(planar)
    return np.stack([planar[..., 0], np.zeros(planar.shape[:-1]), planar[..., 1]], -1)


def synthetic_trace(plan: GaitPlan, steps: int = 2) -> SimTrace:
    n = int(round((steps * plan.step_time + POST_LANDING_TIME) / DT))
    t = np.arange(n) * DT
    ref = reference(plan, t)
    q, dq = ref.q_abs, ref.dq_abs
    points = np.stack([np.stack([_world(point_position(ROBOT, q, f"{p}{foot}")) for p in ("heel", "toe", "sole")],
                                axis=1) for foot in (1, 2)], axis=1)           # (n, 2, 3, 3)
    vel = np.stack([np.stack([_world(np.einsum("nij,nj->ni", point_jacobian(ROBOT, q, f"{p}{foot}"), dq))
                              for p in ("heel", "toe")], axis=1) for foot in (1, 2)], axis=1)  # (n, 2, 2, 3)
    force = np.zeros((n, 2, 3))
    cop = np.zeros((n, 2, 3))
    for f in range(2):
        r = ref.grf[:, f]
        force[:, f, 0], force[:, f, 2] = r[:, 0], r[:, 1]
        sole = points[:, f, 2]
        axis = points[:, f, 1] - points[:, f, 0]
        axis = axis / np.linalg.norm(axis, axis=-1, keepdims=True)
        lever = np.where(r[:, 1] > 0, r[:, 2] / np.where(r[:, 1] > 0, r[:, 1], 1.0), 0.0)
        cop[:, f] = np.where((ref.contact[:, f] == HEEL)[:, None], points[:, f, 0],
                             np.where((ref.contact[:, f] == TOE)[:, None], points[:, f, 1],
                                      sole + lever[:, None] * axis))
    # The planned impulses, at the planned impact times, on the feet that take them (MuJoCo's
    # legs swap every step, and the landing foot is foot 2 in the step's own labels).
    for k in range(steps):
        odd = k % 2
        for imp in plan.impacts:
            i = int(round((k * plan.step_time + imp.t) / DT))
            if i + IMPULSE_SAMPLES > n:
                continue
            for step_foot, impulse in ((1, imp.impulse1), (2, imp.impulse2)):
                foot = (step_foot - 1 + odd) % 2
                force[i:i + IMPULSE_SAMPLES, foot, 2] += impulse[1] / (IMPULSE_SAMPLES * DT)
    loaded = force[..., 2] > 0
    contacts = loaded.astype(int) * np.where(ref.contact == FLAT, 2, 1)
    trace = SimTrace(t=t, qpos=ref.qpos.copy(), qvel=ref.qvel.copy(), torque=ref.torque.copy(),
                     foot_force=force, foot_cop=cop, foot_contacts=contacts,
                     floor_contacts=contacts.sum(axis=1), points=points, point_vel=vel,
                     ctrl=ref.torque.copy(), ref=ref, timestep=DT, steps=steps,
                     torque_limit=np.asarray(ROBOT.limits.torque, float), weight=WEIGHT,
                     feedforward=ref.torque.copy(),
                     step_start=np.arange(steps + 1) * plan.step_time,
                     ss_start=np.arange(steps) * plan.step_time + plan.t_ds, clock="plan")
    assert NONE == 0 and (Q5, X, Y) == (6, 7, 8)
    return trace


def replace(trace: SimTrace, **changes) -> SimTrace:
    return dataclasses.replace(trace, **changes)
