"""A physics sanity check of ``models/biped_planar.xml`` on its own: the robot standing.

The robot starts in the ``stand`` keyframe (both soles flat on the floor, every link vertical)
and its six joints hold that pose through the model's actuators turned into PD servos
(``ctrl = Kp q_ref``, bias ``-Kp q - Kd qd``, torque clamped to Table IV). After the settling
time the floor must carry the robot's weight through the soles only, without the feet sliding.
"""

from __future__ import annotations

import copy
import enum
from dataclasses import dataclass

import mujoco
import numpy as np

STAND_DURATION = 2.0      # s: long enough for the 5 ms contacts and the PD loop to settle
SETTLE_TIME = 0.5         # s: transients before this are not judged
HOLD_KP = 400.0           # N*m/rad: stiff enough to hold a straight-legged stance
HOLD_KD = 20.0            # N*m*s/rad: well damped at that stiffness
WEIGHT_TOLERANCE = 0.01   # relative: static normal force must equal m g to 1 %
SLIP_TOLERANCE = 1e-4     # m: sole drift allowed over the hold (0.1 mm)
SINK_TOLERANCE = 0.003    # m: soft-contact penetration allowed (solimp width is 1 mm)


class CheckStatus(enum.Enum):
    PASS = "pass"
    FAIL = "fail"


@dataclass(frozen=True)
class StandingReport:
    """Outcome of ``standing_check``. Forces in N, lengths in m."""

    status: CheckStatus
    weight: float                 # m g
    mean_normal_force: float      # total floor normal force, mean after settling
    max_sole_slip: float          # largest horizontal drift of a sole site after settling
    max_sink: float               # deepest sole site below the floor
    non_sole_contacts: int        # contacts of any robot geom other than the soles
    messages: tuple[str, ...]


def floor_normal_force(model: mujoco.MjModel, data: mujoco.MjData) -> float:
    """Sum of the normal forces of all active contacts, N."""
    total = 0.0
    force = np.zeros(6)
    for i in range(data.ncon):
        mujoco.mj_contactForce(model, data, i, force)
        total += force[0]
    return total


def standing_check(model: mujoco.MjModel, *, duration: float = STAND_DURATION,
                   kp: float = HOLD_KP, kd: float = HOLD_KD) -> StandingReport:
    """Hold the stand keyframe under PD control and check weight, slip and contacts."""
    model = _copy_with_pd(model, kp, kd)
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.keyframe("stand").id)
    mujoco.mj_forward(model, data)
    data.ctrl[:] = kp * data.qpos[model.actuator_trnid[:, 0]]
    sole_sites = [model.site(f"sole{i}").id for i in (1, 2)]
    sole_geoms = {model.geom(f"foot{i}_sole").id for i in (1, 2)}
    floor = model.geom("floor").id
    start_x = None
    forces, slips, sinks, bad = [], [], [], 0
    for _ in range(int(round(duration / model.opt.timestep))):
        mujoco.mj_step(model, data)
        if data.time < SETTLE_TIME:
            continue
        xs = data.site_xpos[sole_sites, 0].copy()
        start_x = xs if start_x is None else start_x
        slips.append(np.max(np.abs(xs - start_x)))
        sinks.append(max(0.0, -np.min(data.site_xpos[sole_sites, 2])))
        forces.append(floor_normal_force(model, data))
        for c in data.contact[: data.ncon]:
            other = c.geom2 if c.geom1 == floor else c.geom1
            bad += other not in sole_geoms
    weight = float(model.body_mass.sum() * -model.opt.gravity[2])
    report = dict(weight=weight, mean_normal_force=float(np.mean(forces)),
                  max_sole_slip=float(np.max(slips)), max_sink=float(np.max(sinks)),
                  non_sole_contacts=int(bad))
    messages = []
    if abs(report["mean_normal_force"] / weight - 1) > WEIGHT_TOLERANCE:
        messages.append(f"floor carries {report['mean_normal_force']:.2f} N, weight is {weight:.2f} N")
    if report["max_sole_slip"] > SLIP_TOLERANCE:
        messages.append(f"soles slid {report['max_sole_slip'] * 1e3:.3f} mm")
    if report["max_sink"] > SINK_TOLERANCE:
        messages.append(f"soles sank {report['max_sink'] * 1e3:.2f} mm into the floor")
    if bad:
        messages.append(f"{bad} contact samples involve geoms other than the soles")
    status = CheckStatus.FAIL if messages else CheckStatus.PASS
    return StandingReport(status=status, messages=tuple(messages), **report)


def _copy_with_pd(model: mujoco.MjModel, kp: float, kd: float) -> mujoco.MjModel:
    """A copy of ``model`` whose actuators are PD servos: torque = ctrl - kp q - kd qd."""
    servo = copy.deepcopy(model)  # the caller's model keeps its pure-torque actuators
    servo.actuator_biastype[:] = mujoco.mjtBias.mjBIAS_AFFINE
    servo.actuator_biasprm[:, :3] = [0.0, -kp, -kd]
    return servo
