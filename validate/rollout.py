"""The closed loop: the robot's servo (``servo``) running a controller on MuJoCo's physics.

One Python loop over the servo's samples. At sample k the servo records the state (with the
encoders' offsets) and the event signals of the sample before, hands the controller those of
sample k - D, holds the torque it returns over the sample (its physics steps), and keeps the
sensors of the sample (``sensors``: computed at the state at the start of the sample, with the
torque held over it). Everything is in MuJoCo's own arithmetic or numpy's element-wise
operations, so two runs of the same input are bit-identical on any machine.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import mujoco
import numpy as np

from .controller import WalkingController
from .sensors import SensorLayout
from .servo import STATE_SIZE, Servo, event_columns, event_signals

_log = logging.getLogger("validate")


def _mujoco_warning(message: str) -> None:
    # A robot that has fallen may flail until MuJoCo calls its state unstable; the checks judge
    # the fall, so MuJoCo's own line goes to the log, not the console.
    _log.debug("MuJoCo: %s", message.strip())


mujoco.set_mju_user_warning(_mujoco_warning)


@dataclass(frozen=True)
class Rollout:
    """What one closed-loop run recorded, over its n samples.

    sensordata (n, nsensordata): each sample's sensors; ctrl (n, 6): the torques asked for.
    """

    sensordata: np.ndarray
    ctrl: np.ndarray

    @property
    def samples(self) -> int:
        return int(self.sensordata.shape[0])


def run_closed_loop(model: mujoco.MjModel, data: mujoco.MjData, controller: WalkingController, *,
                    servo: Servo, offsets: np.ndarray, capacity: int, tail: int) -> Rollout:
    """Run ``controller`` from the state in ``data`` until ``tail`` samples after the sample its
    last step's closing event is dated to, or ``capacity`` samples. ``offsets`` (18,): what the
    encoders add to the measured state (``servo.encoder_offsets``)."""
    layout = SensorLayout.of(model)
    columns = event_columns(layout)
    substeps = servo.physics_steps(float(model.opt.timestep))
    delay = servo.delay_samples
    measured = np.empty((capacity + 1, STATE_SIZE))
    events = np.empty((capacity + 1, len(columns)))
    sensordata = np.empty((capacity, layout.width))
    mujoco.mj_forward(model, data)
    events[0] = event_signals(data.sensordata, columns)
    controller.begin(events[0])
    nq = model.nq
    qpos, qvel, ctrl = data.qpos, data.qvel, data.ctrl
    end = capacity
    for k in range(capacity):
        row = measured[k]
        row[:nq] = qpos
        row[nq:] = qvel
        row += offsets
        m = k - delay if k >= delay else 0
        ctrl[:] = controller.control(k, measured[m], events[m])
        mujoco.mj_step(model, data)
        sensordata[k] = data.sensordata  # the sample's sensors, at its starting state
        for _ in range(substeps - 1):
            mujoco.mj_step(model, data)
        events[k + 1] = event_signals(data.sensordata, columns)
        if controller.finished is not None and k + 1 >= controller.finished + tail:
            end = k + 1
            break
    return Rollout(sensordata=sensordata[:end], ctrl=controller.sent[:end].copy())


__all__ = ["Rollout", "run_closed_loop"]
