"""What a replay did (``SimTrace``), from its rollout's sensors and its controller's clock."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from .controller import WalkingController
from .coordinates import ACTUATED_JOINTS, MUJOCO_JOINTS
from .gaitfile import GaitPlan
from .reference import Reference, place, step_samples
from .rollout import Rollout
from .sensors import CONTACT_FIELDS, FEET, FOOT_POINTS, SensorLayout, sensor_columns

DEFAULT_STEPS = 6


@dataclass(frozen=True)
class SimTrace:
    """What the simulation did, on the servo's grid ``t = k h`` (n samples). Arrays (n, ...):

    qpos, qvel (n, 9)        MuJoCo coordinates
    torque (n, 6)            applied actuator torques (after gain and clamp), actuator order
    foot_force (n, 2, 3)     ground force on sole 1, 2 (world x, y, z), N
    foot_cop (n, 2, 3)       its point of application (centre of pressure), world, m; 0 if none
    foot_contacts (n, 2)     number of MuJoCo contact points of each sole with the floor
    floor_contacts (n,)      number of contacts of any geom with the floor
    points (n, 2, 3, 3)      world positions of heel, toe, sole sites of each foot
    point_vel (n, 2, 2, 3)   world linear velocity of heel, toe sites
    ctrl (n, 6)              the torques the controller asked for; ``ref`` the plan on the same
                             grid, on the controller's clock
    feedforward (n, 6)       the planned torques sent (scaled), N*m
    step_start (steps + 1,)  s: when each step's reference started (the last: the final
                             touchdown, after which the replay runs ``POST_LANDING_TIME`` on)
    ss_start (steps,)        s: when each step's single-support reference started
    controller, delay        the controller's kind and the servo's delay (s)
    offset_estimate (2,)     rad: each leg's encoder-offset sum as its flat sole read it at
                             the end (None: the controller makes no estimate, as the fixed PD)
    joint_offset_estimate (6,) rad: the offsets the controller corrected the encoders by at the
                             end, [hip1, knee1, ankle1, hip2, knee2, ankle2] (None: as above)
    """

    t: np.ndarray
    qpos: np.ndarray
    qvel: np.ndarray
    torque: np.ndarray
    foot_force: np.ndarray
    foot_cop: np.ndarray
    foot_contacts: np.ndarray
    floor_contacts: np.ndarray
    points: np.ndarray
    point_vel: np.ndarray
    ctrl: np.ndarray
    ref: Reference = field(repr=False)
    timestep: float = 0.001
    steps: int = DEFAULT_STEPS
    torque_limit: np.ndarray = field(default_factory=lambda: np.zeros(6))
    initial_sink: float = 0.0         # m: planned-contact sites' mismatch at t = 0 (diagnostic)
    weight: float = 0.0               # N: the model's total mass times g
    feedforward: np.ndarray = field(default_factory=lambda: np.zeros((0, 6)), repr=False)
    step_start: np.ndarray = field(default_factory=lambda: np.zeros(0))
    ss_start: np.ndarray = field(default_factory=lambda: np.zeros(0))
    clock: str = "event"
    controller: str = "lqr"
    delay: float = 0.0
    offset_estimate: np.ndarray | None = None
    joint_offset_estimate: np.ndarray | None = None

    @property
    def end_time(self) -> float:
        """s: the end of the replayed steps (the last step's touchdown, sensed or planned)."""
        return float(self.step_start[-1])

    @property
    def inside(self) -> np.ndarray:
        """(n,) bool: the samples of the replayed steps (before the final touchdown)."""
        return self.t < self.end_time - 1e-9

    def columnar(self) -> "SimTrace":
        """This trace with each sampled array (n, ...) stored column by column: each
        quantity's n samples adjacent in memory (the transpose of a C-contiguous (..., n)
        array). The sensed arrays are strided views of the replay's sensor buffer, one row per
        sample; the checks read whole time series of single columns, many times over, and run
        faster on one columnar copy."""
        n = self.t.shape[0]
        copies = {f.name: _columnar(value) for f in dataclasses.fields(self)
                  if isinstance(value := getattr(self, f.name), np.ndarray)
                  and value.ndim > 1 and value.shape[0] == n and not _is_columnar(value)}
        return dataclasses.replace(self, **copies) if copies else self


def _columnar(array: np.ndarray) -> np.ndarray:
    """``array`` (n, ...) copied so that its first axis is the fastest in memory."""
    return np.moveaxis(np.ascontiguousarray(np.moveaxis(array, 0, -1)), -1, 0)


def _is_columnar(array: np.ndarray) -> bool:
    return np.moveaxis(array, 0, -1).flags.c_contiguous


def plan_on_clock(plan: GaitPlan, t: np.ndarray, controller: WalkingController) -> Reference:
    """The plan at each sample as the controller's clock gave it: its step, phase and the plan's
    time within the step (double support from 0, single support from t_ds)."""
    n = t.shape[0]
    step = controller.step[:n]
    ds = controller.in_ds[:n]
    tau = controller.index[:n] * controller.t.period + np.where(ds, 0.0, plan.t_ds)
    return place(plan, t, step, step_samples(plan, tau, ds=ds, odd=(step % 2) == 1))


def build_trace(plan: GaitPlan, run: Rollout, controller: WalkingController, layout: SensorLayout, *,
                steps: int, clock: str, torque_limit: np.ndarray, weight: float, sink: float,
                delay: float) -> SimTrace:
    """The ``SimTrace`` of a finished closed-loop run of ``plan``."""
    n = run.samples
    sd = run.sensordata
    period = controller.t.period
    t = np.arange(n) * period

    def take(names):
        return sensor_columns(sd, layout.columns(names))

    # Per foot: its contact (found, force, torque, pos), its points' positions (3 x 3) and
    # its heel's and toe's velocities (2 x 3).
    foot = sensor_columns(sd, np.stack([layout.columns(
        [f"contact_foot{i}", *(f"pos_{p}{i}" for p in FOOT_POINTS), *(f"vel_{p}{i}" for p in ("heel", "toe"))])
        for i in FEET]))
    contact, n_points = foot[..., :CONTACT_FIELDS], 3 * len(FOOT_POINTS)
    return SimTrace(
        t=t,
        qpos=take([f"qpos_{j}" for j in MUJOCO_JOINTS]),
        qvel=take([f"qvel_{j}" for j in MUJOCO_JOINTS]),
        torque=take([f"torque_{a}" for a in ACTUATED_JOINTS]),
        foot_force=-contact[..., 1:4],  # the sensor gives the sole's force on the floor
        foot_cop=contact[..., 7:10],
        foot_contacts=np.rint(contact[..., 0]).astype(int),
        floor_contacts=np.rint(sd[:, layout.column("contact_floor_all")]).astype(int),
        points=foot[..., CONTACT_FIELDS:CONTACT_FIELDS + n_points].reshape(n, len(FEET), len(FOOT_POINTS), 3),
        point_vel=foot[..., CONTACT_FIELDS + n_points:].reshape(n, len(FEET), 2, 3),
        ctrl=run.ctrl, ref=plan_on_clock(plan, t, controller), timestep=period, steps=steps,
        torque_limit=np.asarray(torque_limit, float).copy(), initial_sink=sink, weight=weight,
        feedforward=controller.feedforward[:n].copy(),
        step_start=np.asarray(controller.step_start[:steps + 1], float) * period,
        ss_start=np.asarray(controller.ss_start[:steps], float) * period,
        clock=clock, controller=controller.t.kind, delay=delay,
        offset_estimate=controller.offset_estimate if controller.estimates else None,
        joint_offset_estimate=controller.joint_offset_estimate if controller.estimates else None)


__all__ = ["DEFAULT_STEPS", "SimTrace", "build_trace", "plan_on_clock"]
