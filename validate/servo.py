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

The swing ankle (``SWING_ANKLE_KP``, ``SWING_ANKLE_KD``: a replay with ``ReplayOptions.swing_ankle``
gives them to the swing leg's ankle in single support, ``controller.phase_gains``; off by default,
for the reason given there). A loaded foot moves the whole robot, whose inertia
keeps the ankle's servo slow; a foot in the air has only its own, ``FOOT_PITCH_INERTIA``, and
with the base gains its servo rings at sqrt(400 / 0.0027) = 385 rad/s. A measurement delay d
takes Kp d of a servo's damping (``model_errors``): at the base gains 1 ms already takes more
than the ankle's 0.25. So the swing ankle's gains come from a delay budget ``DELAY_BUDGET`` and a
damping ratio ``SWING_ANKLE_DAMPING_RATIO`` zeta, by one rule: the servo of the free foot, of
inertia I, has the bandwidth w = zeta / d at which the budget's delay takes half its damping,

    Kp = I w^2,  Kd = 2 zeta I w,  so that Kp d = Kd / 2,

with zeta = 0.7 (the usual well-damped servo): w = 233 rad/s, Kp = 147 N*m/rad,
Kd = 0.88 N*m*s/rad. Hips and knees already satisfy Kp d <= Kd / 2 (400 x 0.003 = 1.2 against
8); the loaded ankles keep the base gains.
"""

from __future__ import annotations

import copy

import mujoco
import numpy as np

#: Proportional gains, N*m/rad, actuator order [ankle1, knee1, hip1, hip2, knee2, ankle2].
DEFAULT_KP = (400.0, 400.0, 400.0, 400.0, 400.0, 400.0)
#: Derivative gains, N*m*s/rad, same order (small at the ankles: see above).
DEFAULT_KD = (0.25, 8.0, 8.0, 8.0, 8.0, 0.25)

#: Pitch inertia of a foot about its ankle, kg*m^2: the model's foot (0.7 kg, centre 3.2 cm from
#: the ankle, 0.002 about its centre), as the controller knows the robot.
FOOT_PITCH_INERTIA = 0.0027
#: The measurement delay the servos are designed to tolerate: a bus cycle plus filtering on a
#: hobby-grade joint (the robustness ensemble draws delays up to this).
DELAY_BUDGET = 0.003  # s
#: Damping ratio of the swing ankle's servo about the free foot: a well-damped servo.
SWING_ANKLE_DAMPING_RATIO = 0.7
#: Bandwidth of the swing ankle's servo: the delay budget then takes half its damping.
SWING_ANKLE_BANDWIDTH = SWING_ANKLE_DAMPING_RATIO / DELAY_BUDGET  # rad/s
#: The swing ankle's gains, N*m/rad and N*m*s/rad (see the module docstring).
SWING_ANKLE_KP = FOOT_PITCH_INERTIA * SWING_ANKLE_BANDWIDTH**2
SWING_ANKLE_KD = 2 * SWING_ANKLE_DAMPING_RATIO * FOOT_PITCH_INERTIA * SWING_ANKLE_BANDWIDTH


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


__all__ = ["DEFAULT_KD", "DEFAULT_KP", "DELAY_BUDGET", "FOOT_PITCH_INERTIA", "SWING_ANKLE_BANDWIDTH",
           "SWING_ANKLE_DAMPING_RATIO", "SWING_ANKLE_KD", "SWING_ANKLE_KP", "with_pd"]
