"""Replaying a gait file in MuJoCo: the robot, its servo, the controller, the closed loop, the trace.

``replay(plan, options)`` puts the pieces together:

- the robot: ``models/biped_planar.xml`` with the validator's sensors (``sensors``), its
  actuators as motors (``mujoco_model``), optionally another friction or contact variant, other
  torque limits, or a robot's model errors (``model_errors``);
- its servo (``servo``): sampled at 1 kHz, its measurements ``ReplayOptions.delay`` old (a
  model error's own delay for an ensemble's robot), torques saturated at the limits;
- the controller (``controller``), whose rows ``gains`` makes once per plan on the nominal
  robot: the time-varying LQR by default, or the fixed PD;
- the closed loop (``rollout``), from the plan's first sample with its planned contacts just
  touching the floor, until ``POST_LANDING_TIME`` after the last step's touchdown;
- the trace (``trace``) that the checks read.

Two replays of the same input are bit-identical, on any machine and any number of processes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from gaitspec import torque_limits as torque_limit_map

from .controller import ControllerTables, WalkingController, check_clock
from .coordinates import absolute_to_mujoco
from .gains import CONTROLLERS, DEFAULT_CONTROLLER, design_controller
from .gaitfile import GaitPlan
from .model_errors import NOMINAL, ModelError, perturbed_model
from .mujoco_model import (
    CONTACT_GEOMS,
    DEFAULT_MODEL_PATH,
    check_torque_limits,
    contact_variant,
    motor_model,
    replay_model,
    robot_weight,
)
from .rollout import run_closed_loop
from .sensors import SensorLayout
from .servo import DEFAULT_DELAY, Servo, encoder_offsets
from .trace import DEFAULT_STEPS, SimTrace, build_trace

#: Time simulated after the last step's landing, so that landing is seen and judged.
POST_LANDING_TIME = 0.05  # s: 10 contact time constants; the impact transient is over by then
#: Initial depth of the planned contact points: MuJoCo makes no contact at a distance of exactly
#: zero, and a sole without contact at t = 0 spins under the ankle torque before it lands.
INITIAL_PENETRATION = 1e-5  # m: 1 % of the solimp width, far below any check's resolution


@dataclass(frozen=True, kw_only=True)
class ReplayOptions:
    """How to replay: the servo's delay (s, whole samples), the controller (``gains.CONTROLLERS``)
    and its clock (``controller.CLOCKS``), the feedforward's scale (0.6 and 0: the weak plans
    that must fail), and the robot (friction override, contact variant, torque limits)."""

    steps: int = DEFAULT_STEPS
    delay: float = DEFAULT_DELAY
    controller: str = DEFAULT_CONTROLLER
    clock: str = "event"
    #: The planned torques are sent scaled by this (0.6: the "weak plan" case that must fail,
    #: 0: no feedforward at all).
    feedforward_scale: float = 1.0
    friction: float | None = None     # override mu on the floor and both feet (failure case)
    model_path: str = str(DEFAULT_MODEL_PATH)
    contact: str = "model"            # a mujoco_model.CONTACT_VARIANTS name
    #: ((joint, N*m), ...): a robot whose actuators of that kind (``gaitspec.TORQUE_LIMIT_JOINTS``,
    #: both legs) clamp there instead of at the model file's limits; the gait replayed must have
    #: been planned for the same limits. Empty: the file's (Table IV's).
    torque_limits: tuple[tuple[str, float], ...] = ()

    def __post_init__(self):
        contact_variant(self.contact)
        check_clock(self.clock)
        Servo(delay=self.delay)  # a delay that is not a whole number of samples
        if self.controller not in CONTROLLERS:
            raise ValueError(f"controller must be one of {', '.join(CONTROLLERS)}, got "
                             f"{self.controller!r}")
        if not (math.isfinite(self.feedforward_scale) and self.feedforward_scale >= 0):
            raise ValueError(f"feedforward scale must be a non-negative number, got "
                             f"{self.feedforward_scale!r}")
        torque_limit_map(self.torque_limits)  # an unknown joint, a bad limit, a joint twice

    @property
    def torque_limit_overrides(self) -> dict[str, float]:
        """``torque_limits`` as {joint: N*m}, in ``gaitspec.TORQUE_LIMIT_JOINTS`` order."""
        return torque_limit_map(self.torque_limits)

    def servo(self, error: ModelError = NOMINAL) -> Servo:
        """The robot's servo: this delay, or a model error's own."""
        return Servo(delay=self.delay if error.delay is None else error.delay)


def initial_state(model: mujoco.MjModel, plan: GaitPlan, *, data: mujoco.MjData | None = None
                  ) -> tuple[np.ndarray, np.ndarray, float]:
    """qpos, qvel (9,) of the first sample, with the planned contact points exactly on the floor
    (``data``: a MjData of ``model`` to compute in, reset first; default a new one).

    The hip height is shifted so that the lowest planned-loaded site (heel and/or toe of each
    foot per the file's contact labels) is at z = 0; the returned float is the largest height of
    any other planned-loaded site above the floor afterwards (the plan's kinematic mismatch).
    """
    qpos = absolute_to_mujoco(plan.q[0])
    qvel = absolute_to_mujoco(plan.dq[0])
    if data is None:
        data = mujoco.MjData(model)
    else:
        mujoco.mj_resetData(model, data)
    data.qpos[:] = qpos
    mujoco.mj_kinematics(model, data)
    heights = []
    for i, label in ((1, plan.contact1[0]), (2, plan.contact2[0])):
        points = {"flat": ("heel", "toe"), "heel": ("heel",), "toe": ("toe",), "none": ()}[label]
        heights += [data.site(f"{p}{i}").xpos[2] for p in points]
    lowest = min(heights)
    qpos[1] -= lowest + INITIAL_PENETRATION
    return qpos, qvel, float(max(heights) - lowest)


def controller_for(plan: GaitPlan, options: ReplayOptions) -> ControllerTables:
    """The controller ``options`` ask for, designed for ``plan`` on the nominal robot, on the
    options' clock."""
    tables = design_controller(plan, kind=options.controller, model_path=options.model_path,
                               torque_limits=options.torque_limit_overrides)
    return tables.on_clock(options.clock)


def _capacity(tables: ControllerTables, steps: int, tail: int) -> int:
    """Samples a replay may take: every phase to its latest end, and the tail."""
    return steps * (tables.ds.rows + tables.ss.rows) + tail + 1


def replay(plan: GaitPlan, options: ReplayOptions = ReplayOptions(), *,
           error: ModelError = NOMINAL) -> SimTrace:
    """Simulate ``options.steps`` steps of ``plan`` (plus ``POST_LANDING_TIME``) in MuJoCo, on
    the nominal robot or one with ``error``."""
    if options.steps < 1:
        raise ValueError(f"steps must be at least 1, got {options.steps}")
    tables = controller_for(plan, options)
    base = replay_model(model_path=options.model_path, friction=options.friction,
                        contact=options.contact, torque_limits=options.torque_limit_overrides)
    check_torque_limits(plan.torque_limits(), base)
    if error is not NOMINAL:
        base = perturbed_model(base, error, contact_geoms=CONTACT_GEOMS)
    model = motor_model(base, error.torque_gain)
    data = mujoco.MjData(model)
    qpos, qvel, sink = initial_state(model, plan, data=data)
    data.qpos[:], data.qvel[:] = qpos, qvel
    servo = options.servo(error)
    tail = int(round(POST_LANDING_TIME / servo.period))
    capacity = _capacity(tables, options.steps, tail)
    limits = model.actuator_forcerange[:, 1].copy()
    controller = WalkingController(tables, delay_samples=servo.delay_samples, steps=options.steps,
                                   torque_scale=options.feedforward_scale, limits=limits,
                                   capacity=capacity)
    run = run_closed_loop(model, data, controller, servo=servo,
                          offsets=encoder_offsets(error.joint_offset), capacity=capacity, tail=tail)
    return build_trace(plan, run, controller, SensorLayout.of(model), steps=options.steps,
                       clock=options.clock, torque_limit=limits, weight=robot_weight(base),
                       sink=sink, delay=servo.delay)


def _replay_one(job) -> SimTrace:
    plan, options, error = job
    return replay(plan, options, error=error)


def replay_batch(plan: GaitPlan, options: ReplayOptions, errors, *, workers: int = 1
                 ) -> list[SimTrace]:
    """One replay per ``ModelError`` of ``errors``, on ``workers`` processes (the results do not
    depend on how many). The controller is designed first, so that every process has it."""
    errors = list(errors)
    controller_for(plan, options)
    if workers <= 1 or len(errors) <= 1:
        return [replay(plan, options, error=e) for e in errors]
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    # Forked processes start with the parent's designs (``gains._DESIGNS``) and models.
    with ProcessPoolExecutor(max_workers=workers,
                             mp_context=multiprocessing.get_context("fork")) as pool:
        return list(pool.map(_replay_one, [(plan, options, e) for e in errors]))


__all__ = ["DEFAULT_STEPS", "INITIAL_PENETRATION", "POST_LANDING_TIME", "ReplayOptions", "SimTrace",
           "controller_for", "initial_state", "replay", "replay_batch"]
