"""The robot's servo: what a robot's joint loop does between its controller and its motors.

This is the judge's. It was chosen with no plan in view, as a robot's joint loop is built, and
every replay and model check runs under it; the controller (``controller``, the designer's) only
decides which torque to ask for.

- **Sampled.** The servo runs at ``SERVO_PERIOD`` (1 ms, 1 kHz, the model's time step). It
  takes one torque per sample from the controller and holds it over the sample (zero-order
  hold), however many physics steps the sample takes.
- **Delayed.** The torque of sample k is computed from the measurements of sample k - D: a
  measurement delay of D samples (``Servo.delay``, 1 ms by default: a bus cycle from the
  encoders to the controller and back). The delay is a whole number of samples.
- **Saturated.** The torque asked for is clamped at the Table IV limits (the model's
  ``forcerange``); the motor applies its torque gain times that, clamped again at the limit.
- **Motors, not servos inside MuJoCo.** The model's actuators are plain motors
  (``mujoco_model.motor_model``): no feedback is hidden in MuJoCo's actuator bias, whose
  damping ``implicitfast`` would integrate implicitly, more stably than any sampled loop.

What the controller may read, sample by sample (``measured_state``, ``event_signals``):

- the **state** (18, MuJoCo's coordinate order ``[x, z, pitch, hip1, knee1, ankle1, hip2, knee2,
  ankle2]`` then their rates), at the start of the sample:
  - joint encoders: the six actuated joints' angles, with the robot's encoder offsets
    (``model_errors``), and their rates;
  - an IMU on the trunk: its pitch and pitch rate;
  - the base (the hip) position and velocity, x and z. A robot obtains them from the stance
    foot's kinematics (the encoders and the IMU place the hip relative to the sole on the
    floor) or from a state estimator; the validator idealises that estimate and gives the true
    values;
- the **event signals** (6): each sole's load on the floor (a load cell or foot switch, N), each
  toe's height above the floor and each sole point's x (from the same kinematics, m), as the
  physics reported them for the sample before: a contact force is known only once the sample
  that produced it has run.

Both reach the controller D samples late. Before the first sample the controller holds the
first measurement (the robot starts at rest in a known state).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .coordinates import ACTUATOR_QPOS, MUJOCO_JOINTS
from .sensors import FEET, SensorLayout

#: s: the servo's sample period, the model's 1 ms step: a 1 kHz joint loop.
SERVO_PERIOD = 0.001
#: s: the measurement delay by default: one sample, a bus cycle from the encoders to the
#: controller and back.
DEFAULT_DELAY = 0.001
#: s: a delay within this of a whole number of samples is that number (command-line input).
DELAY_ROUNDING = 1e-9
#: Length of the state the controller reads: MuJoCo's nine coordinates and their rates.
STATE_SIZE = 2 * len(MUJOCO_JOINTS)
#: The event signals, in order: load of sole 1, 2 (N); height of toe 1, 2 (m); x of sole 1, 2 (m).
EVENT_SIGNALS = ("load1", "load2", "toe_height1", "toe_height2", "sole_x1", "sole_x2")


@dataclass(frozen=True, kw_only=True)
class Servo:
    """The robot's joint loop. ``delay``: s, a whole number of ``period``s; ``period``: s."""

    delay: float = DEFAULT_DELAY
    period: float = SERVO_PERIOD

    def __post_init__(self):
        if not (math.isfinite(self.period) and self.period > 0):
            raise ValueError(f"servo period must be a positive time, got {self.period!r}")
        if not (math.isfinite(self.delay) and self.delay >= 0):
            raise ValueError(f"delay must be a non-negative time, got {self.delay!r}")
        samples = self.delay / self.period
        if abs(samples - round(samples)) > DELAY_ROUNDING / self.period:
            raise ValueError(f"delay must be a whole number of {self.period * 1e3:g} ms samples, "
                             f"got {self.delay * 1e3:g} ms")

    @property
    def delay_samples(self) -> int:
        """D: how many samples old the controller's measurements are."""
        return int(round(self.delay / self.period))

    def physics_steps(self, timestep: float) -> int:
        """Physics steps of ``timestep`` s per servo sample (a whole number)."""
        steps = self.period / timestep
        if abs(steps - round(steps)) > 1e-9 or round(steps) < 1:
            raise ValueError(f"the servo's {self.period * 1e3:g} ms period is not a whole number "
                             f"of the model's {timestep * 1e3:g} ms steps")
        return int(round(steps))


def encoder_offsets(joint_offset) -> np.ndarray:
    """(18,) what the encoders add to the state: each actuated joint's offset (6, actuator
    order) on its angle, nothing elsewhere."""
    out = np.zeros(STATE_SIZE)
    out[ACTUATOR_QPOS] = np.asarray(joint_offset, dtype=float)
    return out


def event_columns(layout: SensorLayout) -> np.ndarray:
    """(6,) the sensordata columns of ``EVENT_SIGNALS`` (loads as the soles' forces on the floor,
    so negated: ``event_signals``)."""
    return np.array([layout.foot_load(i) for i in FEET]
                    + [layout.point_height("toe", i) for i in FEET]
                    + [layout.point_x("sole", i) for i in FEET])


#: Sign of each event column: the contact sensor gives the sole's force on the floor.
EVENT_SIGNS = np.array([-1.0, -1.0, 1.0, 1.0, 1.0, 1.0])


def event_signals(sensordata_row: np.ndarray, columns: np.ndarray) -> np.ndarray:
    """(6,) ``EVENT_SIGNALS`` from one sensordata row."""
    return EVENT_SIGNS * sensordata_row[columns]


__all__ = ["DEFAULT_DELAY", "EVENT_SIGNALS", "SERVO_PERIOD", "STATE_SIZE", "Servo",
           "encoder_offsets", "event_columns", "event_signals"]
