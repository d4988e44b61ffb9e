"""The joint servos: the model's six actuators as PD + feedforward servos, and their base gains.

A servo applies g (ctrl - Kp q - Kd qd), clamped to the actuator's ``forcerange``: MuJoCo's
affine bias ``biasprm = [0, -g Kp, -g Kd]`` with gain ``g`` (1 for the nominal robot, an
actuator's torque-gain error otherwise). The controller (``controller``, ``replay``) puts the
feedforward and the reference into ``ctrl``; the model checks (``model_check``) hold the robot
with the same servos.

Base gains (``DEFAULT_KP``, ``DEFAULT_KD``, per joint in the actuator order
[ankle1, knee1, hip1, hip2, knee2, ankle2]) and why:

- Kp = 400 N*m/rad on every joint, the stiffness that holds the standing robot in the model
  checks: the feedforward carries the motion and the feedback rejects the drift that the soft
  contacts and impacts cause; at 400 an error of 25 mrad already asks for the knee's whole
  10 N*m, 50 mrad for the ankle's 20 N*m.
- Kd = 8 N*m*s/rad at hips and knees: damping ratio ~0.2 (hip, swing-leg inertia ~1.4 kg*m^2)
  to ~0.45 (knee, ~0.2 kg*m^2); larger values turn the planned velocity jump at each impact
  (up to 5 rad/s) into torque spikes that saturate the actuators.
- Kd = 0.25 N*m*s/rad at the ankles: the derivative term acts straight on the foot, whose
  inertia about the ankle is only 0.0027 kg*m^2; larger values make the swing foot's toe catch
  the floor early in the swing of the walkable plans (docs/decisions.md).
"""

from __future__ import annotations

import copy

import mujoco
import numpy as np

#: Proportional gains, N*m/rad, actuator order [ankle1, knee1, hip1, hip2, knee2, ankle2].
DEFAULT_KP = (400.0, 400.0, 400.0, 400.0, 400.0, 400.0)
#: Derivative gains, N*m*s/rad, same order (small at the ankles: see above).
DEFAULT_KD = (0.25, 8.0, 8.0, 8.0, 8.0, 0.25)


def with_pd(model: mujoco.MjModel, kp, kd, *, torque_gain=1.0) -> mujoco.MjModel:
    """A copy of ``model`` whose actuators apply g (ctrl - kp q - kd qd), clamped to forcerange.

    kp, kd, torque_gain: one number or (6,) in the actuator order. The caller's model keeps
    its own actuators.
    """
    kp = np.broadcast_to(np.asarray(kp, dtype=float), (model.nu,))
    kd = np.broadcast_to(np.asarray(kd, dtype=float), (model.nu,))
    g = np.broadcast_to(np.asarray(torque_gain, dtype=float), (model.nu,))
    servo = copy.deepcopy(model)
    servo.actuator_gaintype[:] = mujoco.mjtGain.mjGAIN_FIXED
    servo.actuator_gainprm[:, 0] = g
    servo.actuator_biastype[:] = mujoco.mjtBias.mjBIAS_AFFINE
    servo.actuator_biasprm[:, :3] = np.stack([np.zeros(model.nu), -g * kp, -g * kd], axis=1)
    return servo


__all__ = ["DEFAULT_KD", "DEFAULT_KP", "with_pd"]
