"""Replaying a gait file in MuJoCo: model variant, initial state, controller, C rollouts.

Model. ``models/biped_planar.xml`` is loaded with ``mujoco.MjSpec`` and, at load time only (the
file is never edited), given the sensors the checks need (``_sensor_plan``), optionally a friction
override (for the failure cases) and the contact settings of a ``CONTACT_VARIANTS`` entry (for the
contact-sensitivity study). Its six actuators become PD servos about the plan:

    torque = clamp(s tau_ff(tau) + Kp (q_ref(tau) - q) + Kd (qd_ref(tau) - qd), +-Table IV limit)

implemented as MuJoCo actuators with unit gain and ``biasprm = [0, -Kp, -Kd]`` (force =
ctrl - Kp q - Kd qd, clamped by ``forcerange``) and ``ctrl = s tau_ff + Kp q_ref + Kd qd_ref``.
q_ref, qd_ref are the planned relative joint angles and rates (MuJoCo hinge coordinates) at the
time tau within the step that the controller's clock gives (``controller``: restarted at sensed
events, or the plan's own clock). The gains change by phase, so each phase is its own servo
model; within a phase the controls depend only on time, so the phase runs in C in one or a few
``mujoco.rollout.rollout`` calls, and the state after its last sample starts the next phase.
A phase that ends at an event is simulated a few milliseconds at a time near its planned end
(``DETECTION_CHUNK``) and cut at the sample where the controller has reacted. Every quantity
the checks use comes from sensors recorded by the rollouts. Two replays of the same input are
bit-identical, on any number of threads.

Gains: ``servo`` (the base gains and why), scheduled by phase in ``controller``. The replays are
sensitive to the gains and to model errors; ``validate --ensemble N`` measures the latter
(``model_errors``).

Time grid. Control ``u[k]`` holds over [k dt, (k+1) dt) and is the plan at ``k dt``. MuJoCo's
sensors in ``rollout`` are those computed inside ``mj_step`` number k, i.e. at the state at time
``k dt`` with control ``u[k]``; so every signal of ``SimTrace`` is on the grid ``t = k dt``.
"""

from __future__ import annotations

import copy
import dataclasses
import math
import threading
import weakref
from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import mujoco.rollout
import numpy as np

from gaitspec import torque_limits as torque_limit_map

from .coordinates import ACTUATED_JOINTS, MUJOCO_JOINTS, absolute_to_mujoco
from .gaitfile import GaitPlan
from .mujoco_model import (CONTACT_GEOMS, DEFAULT_MODEL_PATH, ModelFileError, check_model,
                           check_torque_limits, robot_weight, with_torque_limits)
from .controller import (EVENT_BLEND, EVENT_GUARD_FRACTION, FOREFOOT_TOE_HEIGHT, IMPACT_WINDOW,
                         LATE_LIMIT, REACTION_SAMPLES, REAR_COMPLIANCE, SWING_ANKLE_GAINS,
                         TOUCHDOWN_LOAD_FRACTION,
                         check_clock, event_correction, phase_gains)
from .model_errors import NOMINAL, ModelError, perturbed_model
from .reference import (ACTUATOR_QPOS, Reference, StepSamples, place, reference, stance_leg,
                        step_and_phase_time, step_samples)
from .servo import DEFAULT_KD, DEFAULT_KP, with_pd

DEFAULT_STEPS = 6
#: Time simulated after the last step's landing, so that landing is seen and judged.
POST_LANDING_TIME = 0.05  # s: 10 contact time constants; the impact transient is over by then
#: Initial depth of the planned contact points: MuJoCo makes no contact at a distance of exactly
#: zero, and a sole without contact at t = 0 spins under the ankle torque before it lands.
INITIAL_PENETRATION = 1e-5  # m: 1 % of the solimp width, far below any check's resolution

FEET = (1, 2)
FOOT_POINTS = ("heel", "toe", "sole")


def _sensor_plan() -> list[tuple]:
    """(name, type, objtype, objname, reftype, refname, intprm) of every added sensor."""
    S, O = mujoco.mjtSensor, mujoco.mjtObj
    # mjtConDataField values are bit positions in the data spec bitfield.
    found, force, torque, pos = (1 << int(f) for f in (
        mujoco.mjtConDataField.mjCONDATA_FOUND, mujoco.mjtConDataField.mjCONDATA_FORCE,
        mujoco.mjtConDataField.mjCONDATA_TORQUE, mujoco.mjtConDataField.mjCONDATA_POS))
    netforce, mindist = 3, 1  # mjtConReduce: none 0, mindist 1, maxforce 2, netforce 3
    sensors = []
    for j in MUJOCO_JOINTS:
        sensors.append((f"qpos_{j}", S.mjSENS_JOINTPOS, O.mjOBJ_JOINT, j, O.mjOBJ_UNKNOWN, None, None))
    for j in MUJOCO_JOINTS:
        sensors.append((f"qvel_{j}", S.mjSENS_JOINTVEL, O.mjOBJ_JOINT, j, O.mjOBJ_UNKNOWN, None, None))
    for a in ACTUATED_JOINTS:
        sensors.append((f"torque_{a}", S.mjSENS_ACTUATORFRC, O.mjOBJ_ACTUATOR, a, O.mjOBJ_UNKNOWN,
                        None, None))
    for i in FEET:
        # One synthetic contact per sole: the net force, at the force-weighted centroid of the
        # sole's contact points (its centre of pressure), in the world frame.
        sensors.append((f"contact_foot{i}", S.mjSENS_CONTACT, O.mjOBJ_GEOM, f"foot{i}_sole",
                        O.mjOBJ_GEOM, "floor", [found | force | torque | pos, netforce, 1]))
        for p in FOOT_POINTS:
            sensors.append((f"pos_{p}{i}", S.mjSENS_FRAMEPOS, O.mjOBJ_SITE, f"{p}{i}",
                            O.mjOBJ_UNKNOWN, None, None))
        for p in ("heel", "toe"):
            sensors.append((f"vel_{p}{i}", S.mjSENS_FRAMELINVEL, O.mjOBJ_SITE, f"{p}{i}",
                            O.mjOBJ_UNKNOWN, None, None))
    # Every contact with the floor: "found" counts them; minus the soles' gives a fall.
    sensors.append(("contact_floor_all", S.mjSENS_CONTACT, O.mjOBJ_GEOM, "floor", O.mjOBJ_UNKNOWN,
                    None, [found, mindist, 1]))
    return sensors




@dataclass(frozen=True)
class ContactVariant:
    """A variation of the model's contact settings, for the contact-sensitivity study.

    solimp: (dmin, dmax, width m, midpoint, power), set on the floor and both soles (MuJoCo
    mixes the two geoms' values, so both);
    timestep: s. None keeps the model's value.
    """

    name: str
    reason: str
    solimp: tuple[float, float, float, float, float] | None = None
    timestep: float | None = None


#: The contact models a verdict is re-judged under by ``--contact-sensitivity``. A plan's
#: verdict that changes between them depends on the soft-contact model's free choices, not only
#: on the plan.
CONTACT_VARIANTS = (
    ContactVariant("model", "the model file's own contact settings (the built model: solimp "
                   "0.5 0.95 0.001, 1 ms steps)"),
    ContactVariant("stiff-onset", "MuJoCo's default impedance, 0.9 at zero penetration (0.95 "
                   "from 1 mm): a loaded corner sits nearer zero penetration and can rise through "
                   "it between two steps (the model's former setting; standing sink "
                   "0.05 mm against 0.38 mm)", solimp=(0.9, 0.95, 0.001, 0.5, 2.0)),
    ContactVariant("half-step", "0.5 ms steps: a foot freed of a contact travels half as far "
                   "before the next contact solve", timestep=0.0005),
)
CONTACT_VARIANT_NAMES = tuple(v.name for v in CONTACT_VARIANTS)


def contact_variant(name: str) -> ContactVariant:
    """The CONTACT_VARIANTS entry called ``name``."""
    for v in CONTACT_VARIANTS:
        if v.name == name:
            return v
    raise ValueError(f"contact variant must be one of {CONTACT_VARIANT_NAMES}, got {name!r}")


@dataclass(frozen=True, kw_only=True)
class ReplayOptions:
    """How to replay. Base gains per joint in the actuator order (or one number for all six);
    the controller's phase schedule and clock are ``controller``'s."""

    steps: int = DEFAULT_STEPS
    kp: tuple[float, ...] = DEFAULT_KP
    kd: tuple[float, ...] = DEFAULT_KD
    feedforward: bool = True          # False: the "zeroed feedforward" failure case
    #: The planned torques are sent scaled by this (0.6: the "weak plan" case that must fail).
    feedforward_scale: float = 1.0
    friction: float | None = None     # override mu on the floor and both feet (failure case)
    model_path: str = str(DEFAULT_MODEL_PATH)
    contact: str = "model"            # a CONTACT_VARIANTS name
    clock: str = "event"              # a controller.CLOCKS name
    rear_compliance: float = REAR_COMPLIANCE
    #: The swing ankle at ``servo.SWING_ANKLE_KP`` / ``SWING_ANKLE_KD`` in single support
    #: (``controller.phase_gains``); False: at the base gains in every phase.
    swing_ankle: bool = SWING_ANKLE_GAINS
    #: s of plan time over which the event clock's reference returns from the measured angles
    #: to the plan after an event (``controller.event_correction``); 0: it jumps to the plan.
    event_blend: float = EVENT_BLEND
    #: s after each sensed (or, on the plan clock, planned) impact during which the joints get
    #: no velocity feedback (``controller.IMPACT_WINDOW``); 0: damping throughout.
    impact_window: float = IMPACT_WINDOW
    #: ((joint, N*m), ...): a robot whose actuators of that kind (``gaitspec.TORQUE_LIMIT_JOINTS``,
    #: both legs) clamp there instead of at the model file's limits; the gait replayed must have
    #: been planned for the same limits. Empty: the file's (Table IV's).
    torque_limits: tuple[tuple[str, float], ...] = ()

    def __post_init__(self):
        contact_variant(self.contact)
        check_clock(self.clock)
        if not (math.isfinite(self.feedforward_scale) and self.feedforward_scale >= 0):
            raise ValueError(f"feedforward scale must be a non-negative number, got "
                             f"{self.feedforward_scale!r}")
        if not (math.isfinite(self.rear_compliance) and self.rear_compliance >= 0):
            raise ValueError(f"rear compliance must be a non-negative number, got "
                             f"{self.rear_compliance!r}")
        if not (math.isfinite(self.event_blend) and self.event_blend >= 0):
            raise ValueError(f"event blend must be a non-negative time, got {self.event_blend!r}")
        if not (math.isfinite(self.impact_window) and self.impact_window >= 0):
            raise ValueError(f"impact window must be a non-negative time, got "
                             f"{self.impact_window!r}")
        torque_limit_map(self.torque_limits)  # an unknown joint, a bad limit, a joint twice

    def gains(self) -> tuple[np.ndarray, np.ndarray]:
        """The base gains (6,) each; ``controller.phase_gains`` schedules them by phase."""
        kp = np.broadcast_to(np.asarray(self.kp, dtype=float), (6,)).copy()
        kd = np.broadcast_to(np.asarray(self.kd, dtype=float), (6,)).copy()
        return kp, kd

    @property
    def torque_limit_overrides(self) -> dict[str, float]:
        """``torque_limits`` as {joint: N*m}, in ``gaitspec.TORQUE_LIMIT_JOINTS`` order."""
        return torque_limit_map(self.torque_limits)

    @property
    def torque_scale(self) -> float:
        """The factor on the planned torques actually sent."""
        return self.feedforward_scale if self.feedforward else 0.0


@dataclass(frozen=True)
class SimTrace:
    """What the simulation did, on the grid ``t = k dt`` (n samples). Arrays (n, ...):

    qpos, qvel (n, 9)        MuJoCo coordinates
    torque (n, 6)            applied actuator torques (after clamping), actuator order
    foot_force (n, 2, 3)     ground force on sole 1, 2 (world x, y, z), N
    foot_cop (n, 2, 3)       its point of application (centre of pressure), world, m; 0 if none
    foot_contacts (n, 2)     number of MuJoCo contact points of each sole with the floor
    floor_contacts (n,)      number of contacts of any geom with the floor
    points (n, 2, 3, 3)      world positions of heel, toe, sole sites of each foot
    point_vel (n, 2, 2, 3)   world linear velocity of heel, toe sites
    ctrl (n, 6)              the controls sent; ``ref`` the plan on the same grid, on the
                             replay's clock
    feedforward (n, 6)       the planned torques sent (scaled), N*m
    step_start (steps + 1,)  s: when each step's reference started (the last: the final
                             touchdown, after which the replay runs ``POST_LANDING_TIME`` on)
    ss_start (steps,)        s: when each step's single-support reference started
    kp, kd (n, 6)            the servo gains in force at each sample (the phase's, and no
                             damping in an impact window), actuator order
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
    kp: np.ndarray = field(default_factory=lambda: np.zeros((0, 6)), repr=False)
    kd: np.ndarray = field(default_factory=lambda: np.zeros((0, 6)), repr=False)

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


def load_replay_model(*, model_path: str | Path = DEFAULT_MODEL_PATH,
                      friction: float | None = None, contact: str = "model",
                      torque_limits: dict[str, float] | None = None) -> mujoco.MjModel:
    """The biped with the validator's sensors (and optionally friction mu on floor and feet, the
    contact settings of a ``CONTACT_VARIANTS`` entry, and other actuator torque limits:
    ``mujoco_model.with_torque_limits``). A fresh copy each call: the compiled model is kept per
    file (by its modification time) and settings, since replays load it often."""
    limits = dict(torque_limits or {})
    key = (*_file_key(model_path), friction, contact, tuple(limits.items()))
    if key not in _COMPILED:
        _COMPILED.clear()  # one model at a time: a changed file or other settings replace it
        _COMPILED[key] = with_torque_limits(
            _compile_replay_model(model_path=Path(model_path), friction=friction, contact=contact),
            limits)
    return copy.deepcopy(_COMPILED[key])


_COMPILED: dict = {}


def _file_key(model_path: str | Path) -> tuple:
    """A model file as the caches know it: its resolved path and modification time, so that an
    edited file is compiled again."""
    path = Path(model_path)
    return str(path.resolve()), path.stat().st_mtime_ns if path.is_file() else None


def _compile_replay_model(*, model_path: Path, friction: float | None,
                          contact: str) -> mujoco.MjModel:
    variant = contact_variant(contact)
    path = Path(model_path)
    if not path.is_file():
        raise ModelFileError(f"model file not found: {path}")
    try:
        spec = mujoco.MjSpec.from_file(str(path))
    except ValueError as exc:
        line = str(exc).strip().splitlines()[0] if str(exc).strip() else "unknown error"
        raise ModelFileError(f"model file {path} is not valid MJCF: {line}") from None
    for name, stype, otype, oname, rtype, rname, intprm in _sensor_plan():
        kwargs = dict(name=name, type=stype, objtype=otype, objname=oname)
        if rname is not None:
            kwargs.update(reftype=rtype, refname=rname)
        if intprm is not None:
            kwargs["intprm"] = intprm
        spec.add_sensor(**kwargs)
    # MuJoCo takes the larger friction and mixes solimp between the two geoms of a contact, so
    # an override is set on both the floor and the soles.
    for g in spec.geoms:
        if g.name in CONTACT_GEOMS:
            if friction is not None:
                g.friction = [friction, g.friction[1], g.friction[2]]
            if variant.solimp is not None:
                g.solimp = list(variant.solimp)
    if variant.timestep is not None:
        spec.option.timestep = variant.timestep
    try:
        model = spec.compile()
    except ValueError as exc:
        raise ModelFileError(f"model file {path} does not compile with the validator's sensors: "
                             f"{str(exc).strip().splitlines()[0]}") from None
    check_model(model, source=str(path))
    return model


def sensor_slices(model: mujoco.MjModel) -> dict[str, slice]:
    """Name -> slice of ``sensordata`` for every sensor of the model."""
    out = {}
    for i in range(model.nsensor):
        adr, dim = int(model.sensor_adr[i]), int(model.sensor_dim[i])
        out[model.sensor(i).name] = slice(adr, adr + dim)
    return out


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


def control_sequence(ref: Reference, kp: np.ndarray, kd: np.ndarray, *,
                     torque_scale: float = 1.0, joint_offset: np.ndarray | float = 0.0
                     ) -> np.ndarray:
    """ctrl (n, 6) = s tau_ff + Kp (q_ref - offset) + Kd qd_ref, actuator order.

    With the servo's bias -Kp q - Kd qd this is the PD + feedforward law about the reference;
    ``joint_offset`` is an encoder error (the controller sees q + offset). kp, kd: (6,) or (n, 6).
    """
    return torque_scale * ref.torque + kp * (ref.joint_q - joint_offset) + kd * ref.joint_qd


def _build_servo_models(options: ReplayOptions, error: ModelError):
    """The robot's model (with ``error``), and per phase its servo gains and servo model, keyed
    alike: (double support, stance leg), and with "impact" the same phase in an impact window."""
    base = load_replay_model(model_path=options.model_path, friction=options.friction,
                             contact=options.contact, torque_limits=options.torque_limit_overrides)
    if error is not NOMINAL:
        base = perturbed_model(base, error, contact_geoms=CONTACT_GEOMS)
    kp, kd = options.gains()
    models, gains = {}, {}
    for ds in (True, False):
        for leg in (1, 2):
            p, d = phase_gains(kp, kd, double_support=ds, stance_leg=leg,
                               rear_compliance=options.rear_compliance,
                               swing_ankle=options.swing_ankle)
            # The measurement delay's first-order effect: Kp * delay less damping.
            gains[(ds, leg)] = (p, d - p * error.delay)
            # In an impact window: no velocity feedback (the delay's term stays: it is the
            # position feedback's lag).
            gains[(ds, leg, "impact")] = (p, -p * error.delay)
            for key in ((ds, leg), (ds, leg, "impact")):
                models[key] = with_pd(base, *gains[key], torque_gain=error.torque_gain)
    return base, gains, models


def _servo_models(options: ReplayOptions, error: ModelError):
    """``_build_servo_models``, kept for the nominal robot (one set at a time), whose replays
    (the design loop's, a range's, a benchmark's) rebuild the same eight models otherwise. The
    models are only read by the rollouts, so replays on several threads may share them."""
    if error is not NOMINAL:
        return _build_servo_models(options, error)
    key = (*_file_key(options.model_path), options.friction, options.contact,
           options.torque_limits, options.kp, options.kd, options.rear_compliance,
           options.swing_ankle)
    with _SERVO_LOCK:
        if key not in _SERVO_MODELS:
            built = _build_servo_models(options, error)
            _SERVO_MODELS.clear()
            _SERVO_MODELS[key] = built
        return _SERVO_MODELS[key]


_SERVO_MODELS: dict = {}
_SERVO_LOCK = threading.Lock()


#: Rollout runners, one per thread (each runs in its caller's thread).
_RUNNERS = threading.local()


def _runner() -> mujoco.rollout.Rollout:
    if not hasattr(_RUNNERS, "rollout"):
        _RUNNERS.rollout = mujoco.rollout.Rollout(nthread=0)
    return _RUNNERS.rollout


def _thread_data(model: mujoco.MjModel) -> mujoco.MjData:
    """This thread's MjData for ``model``, kept while replays run on the same model (the
    nominal robot's servo models are kept, ``_servo_models``): creating one costs as much as
    dozens of simulated steps. Every use sets the whole state it reads first."""
    kept = getattr(_RUNNERS, "data", None)
    if kept is None or kept[0] is not model:
        kept = _RUNNERS.data = (model, mujoco.MjData(model))
    return kept[1]


class _PlanSamples:
    """The plan's samples (``StepSamples``, and what is made of them alone) at the controller's
    time grids, kept for the plan last replayed: its replays (both clocks, the weak plans', an
    ensemble's) evaluate the same grids, and evaluating the plan costs more than everything
    else a replay does in Python. A plan is immutable (read-only arrays), so its samples are
    too."""

    def __init__(self):
        self._plan = None
        self._grids: dict = {}
        self._lock = threading.Lock()

    def get(self, plan: GaitPlan, key: tuple, evaluate):
        """What ``evaluate()`` gives for grid ``key`` of ``plan``, evaluated once."""
        with self._lock:
            if self._plan is None or self._plan() is not plan:
                self._plan, self._grids = weakref.ref(plan), {}
            grids = self._grids
        if key not in grids:
            grids[key] = evaluate()
        return grids[key]

    def clear(self) -> None:
        with self._lock:
            self._plan, self._grids = None, {}


_PLAN_SAMPLES = _PlanSamples()


#: Samples simulated in one go while the controller waits for an event near a phase's planned
#: end: each rollout call costs about as much as a few simulated steps, and every sample past
#: the event is simulated in vain, so a few milliseconds balance the two.
DETECTION_CHUNK = 6
#: The first call of a phase with an event stops this many samples before its planned end.
DETECTION_LOOKAHEAD = 4


@dataclass(frozen=True)
class _Part:
    """The first ``count`` samples of one phase as replayed (their sensors are the replayer's
    ``sensordata`` rows after the parts before): the reference's step index, the plan's samples
    at its plan times (``StepSamples``, at least ``count``), controls and the feedforward sent
    (at least count, 6) each, and the servo gains in force: ``gains`` (Kp, Kd (6,)), the first
    ``n_window`` samples at ``window_gains`` (an impact window's)."""

    step: int
    samples: StepSamples
    ctrl: np.ndarray
    feedforward: np.ndarray
    count: int
    gains: tuple[np.ndarray, np.ndarray]
    window_gains: tuple[np.ndarray, np.ndarray]
    n_window: int


class _Replayer:
    """One replay of ``plan`` on ``options.clock`` for one robot (``error``), phase by phase.

    Each phase is one or a few ``mujoco.rollout`` calls on the servo model with that phase's
    gains; the state at a phase's last kept sample starts the next one, so the physics runs in C
    throughout and Python only cuts it at the controller's events. The rollouts write the
    sensors straight into one buffer for the whole replay (``sensordata``), each phase after the
    samples kept of the phase before.
    """

    def __init__(self, plan: GaitPlan, options: ReplayOptions, error: ModelError):
        self.plan, self.options = plan, options
        self.base, self.gains, self.models = _servo_models(options, error)
        check_torque_limits(plan.torque_limits(), self.base)
        self.dt = float(self.base.opt.timestep)
        self.weight = robot_weight(self.base)
        self.offset = np.asarray(error.joint_offset, dtype=float)
        self.n_window = int(round(options.impact_window / self.dt))
        model = self.models[(True, 1)]
        self.data = _thread_data(model)
        self.sl = sensor_slices(model)
        # Per event and stance leg: the sensordata column the controller watches, and its
        # threshold (``_event``).
        self.events = {}
        for st in (1, 2):
            self.events[("touchdown", st)] = (self.sl[f"contact_foot{3 - st}"].start + 3,
                                              TOUCHDOWN_LOAD_FRACTION * self.weight)
            self.events[("forefoot", st)] = (self.sl[f"pos_toe{st}"].start + 2,
                                             FOREFOOT_TOE_HEIGHT)
        self.reaction = REACTION_SAMPLES + int(round(error.delay / self.dt))
        self._control_cache: dict = {}
        self.nstate = mujoco.mj_stateSize(model, mujoco.mjtState.mjSTATE_FULLPHYSICS)
        self.n_ds = max(1, int(round(plan.t_ds / self.dt)))
        self.n_ss = max(1, int(round(plan.t_ss / self.dt)))
        self.n_late = int(round(LATE_LIMIT / self.dt))
        self.n_tail = int(round(POST_LANDING_TIME / self.dt))
        self.n_plan_clock = int(round((options.steps * plan.step_time + POST_LANDING_TIME)
                                      / self.dt))
        # Samples the replay may simulate: every phase to its latest end (or the plan clock's
        # grid), and the states of the longest rollout (a phase's, or the plan clock's piece).
        if options.clock == "plan":
            capacity = longest = self.n_plan_clock
        else:
            longest = max(self.n_ds, self.n_ss) + self.n_late
            capacity = options.steps * (self.n_ds + self.n_ss + 2 * self.n_late) + self.n_tail
        self.sensordata = np.empty((capacity, model.nsensordata))
        self.states = np.empty((longest, self.nstate))
        self.filled = 0  # samples of ``sensordata`` kept so far

    # --- one phase -------------------------------------------------------------------------
    def _controls(self, step: int, ds: bool, tau: np.ndarray):
        """ctrl and the feedforward sent (m, 6), the reference's damping term Kd qd_ref (m, 6) and
        the plan's samples (``StepSamples``) for ``tau`` (m,) of a phase of ``step``.

        A step's controls depend on the step only through its parity (which leg is which), so
        each (parity, phase, tau grid) is computed once per replay.
        """
        key = (step % 2, ds, float(tau[0]), tau.size)
        if key not in self._control_cache:
            p, d = self.gains[(ds, int(stance_leg(step)))]
            samples, ref = _PLAN_SAMPLES.get(
                self.plan, (step % 2, ds, float(tau[0]), tau.size, self.dt),
                lambda: self._phase_samples(step % 2, ds, tau))
            scale = self.options.torque_scale
            ctrl = control_sequence(ref, p, d, torque_scale=scale, joint_offset=self.offset)
            self._control_cache[key] = (ctrl, scale * ref.torque, d * ref.joint_qd, samples)
        return self._control_cache[key]

    def _phase_samples(self, parity: int, ds: bool, tau: np.ndarray):
        """The plan's samples at ``tau`` (m,) of a phase of steps of ``parity``, and those
        placed on a step of that parity (``Reference``, for the controls)."""
        steps = np.full(tau.size, parity)
        samples = step_samples(self.plan, tau, ds=np.full(tau.size, ds), odd=steps == 1)
        return samples, place(self.plan, tau, steps, samples)

    def _rollout(self, model, state: np.ndarray, ctrl: np.ndarray, states: np.ndarray,
                 sensordata: np.ndarray) -> None:
        """Roll ``ctrl`` (m, 6) out from ``state`` (nstate,) into ``states`` (m, nstate) and
        ``sensordata`` (m, nsensordata), C-contiguous views of the replay's buffers (``state``
        may be a row of ``self.states`` outside ``states``: it is read before any is written)."""
        # Shapes and types are right by construction, so MuJoCo's own checks are skipped.
        _runner().rollout([model], [self.data], state[None], ctrl[None], skip_checks=True,
                          nstep=ctrl.shape[0], state=states[None], sensordata=sensordata[None],
                          control_spec=mujoco.mjtState.mjSTATE_CTRL.value)

    def _event(self, step: int, detect: str, sensordata: np.ndarray) -> np.ndarray:
        """(m,) bool: samples at which the controller senses ``detect``."""
        column, limit = self.events[(detect, int(stance_leg(step)))]
        # Touchdown: the swing sole's load (the sensor's force is the sole's on the floor);
        # forefoot: the stance toe's height.
        return (-sensordata[:, column] > limit if detect == "touchdown"
                else sensordata[:, column] <= limit)

    def angle_error(self, state: np.ndarray, *, step: int, ds: bool, tau: float) -> np.ndarray:
        """(6,) the joint angles the controller measures in ``state`` less the reference's at
        plan time ``tau`` of ``step``'s phase, actuator order: an event correction's error."""
        mujoco.mj_setState(self.models[(True, 1)], self.data, state,
                           mujoco.mjtState.mjSTATE_FULLPHYSICS)
        ref = reference(self.plan, np.array([tau]), step=np.array([step % 2]),
                        tau=np.array([tau]), ds=np.array([ds]))
        return self.data.qpos[ACTUATOR_QPOS] + self.offset - ref.joint_q[0]

    def _roll_phase(self, key, n_window: int, state: np.ndarray, ctrl: np.ndarray) -> np.ndarray:
        """Samples 0..m of the phase in progress (``ctrl`` (m, 6)) from ``state`` on phase
        ``key``'s servo model, its first ``n_window`` on the same phase's impact-window model,
        into the buffers; returns the state after them."""
        m, at = ctrl.shape[0], self.filled
        first = min(n_window, m)
        if first:
            self._rollout(self.models[(*key, "impact")], state, ctrl[:first], self.states[:first],
                          self.sensordata[at:at + first])
            state = self.states[first - 1]
        if m > first:
            self._more(key, first, state, ctrl[first:])
        return self.states[m - 1]

    def _more(self, key, begin: int, state: np.ndarray, ctrl: np.ndarray) -> None:
        """Samples begin..begin+m of the phase in progress on phase ``key``'s servo model."""
        end, at = begin + ctrl.shape[0], self.filled
        self._rollout(self.models[key], state, ctrl, self.states[begin:end],
                      self.sensordata[at + begin:at + end])

    def phase(self, state: np.ndarray, *, step: int, ds: bool, tau0: float, n_planned: int,
              detect: str | None, correction: tuple[float, np.ndarray] | None = None,
              impact: bool = False) -> tuple[_Part, np.ndarray]:
        """Replay one phase from ``state``; returns its samples and the state after them.

        Without ``detect`` the phase lasts ``n_planned`` samples. With it, it lasts until the
        controller senses the event (from ``EVENT_GUARD_FRACTION`` of the phase on) and has
        reacted, or ``LATE_LIMIT`` past its planned end. ``correction``: (plan time of the
        event, angle error (6,)) of the event correction in force. ``impact``: the phase starts
        at an impact, so its first ``impact_window`` gets no velocity feedback.
        """
        dt = self.dt
        key = (ds, int(stance_leg(step)))
        n_max = n_planned + (self.n_late if detect else 0)
        tau = tau0 + np.arange(n_max) * dt
        ctrl, ff, damping_ref, samples = self._controls(step, ds, tau)
        if correction is not None:
            p, d = self.gains[key]
            shift, rate = event_correction(tau, correction[0], correction[1],
                                           blend=self.options.event_blend)
            ctrl = ctrl + p * shift + d * rate
        n_window = min(self.n_window if impact else 0, n_max)
        if n_window:
            ctrl = ctrl.copy()
            ctrl[:n_window] -= damping_ref[:n_window]
            if correction is not None:
                ctrl[:n_window] -= d * rate[:n_window]
        sd = self.sensordata[self.filled:self.filled + n_max]
        if detect is None:
            self._roll_phase(key, n_window, state, ctrl)
            end = n_max
        else:
            guard = int(EVENT_GUARD_FRACTION * n_planned)
            stop = min(n_max, max(guard + 1, n_planned - DETECTION_LOOKAHEAD, n_window))
            self._roll_phase(key, n_window, state, ctrl[:stop])
            found = None
            scanned, done = guard, stop
            while True:
                hits = np.flatnonzero(self._event(step, detect, sd[scanned:done]))
                if hits.size:
                    found = scanned + int(hits[0])
                    break
                scanned = done
                if scanned >= n_max:
                    break
                more = min(n_max, done + DETECTION_CHUNK)
                self._more(key, done, self.states[done - 1], ctrl[done:more])
                done = more
            end = n_max if found is None else min(found + 1 + self.reaction, n_max)
            if done < end:
                self._more(key, done, self.states[done - 1], ctrl[done:end])
        part = _Part(step=step, samples=samples, ctrl=ctrl, feedforward=ff, count=end,
                     gains=self.gains[key], window_gains=self.gains[(*key, "impact")],
                     n_window=min(n_window, end))
        self.filled += end
        return part, self.states[end - 1].copy()

    # --- the whole replay ------------------------------------------------------------------
    def _run_plan_clock(self, state: np.ndarray) -> list[_Part]:
        """Every phase on the plan's clock: the reference of the whole replay at once, cut where
        the step or the phase changes, each piece rolled out on its phase's servo model."""
        plan, dt, nstep = self.plan, self.dt, self.n_plan_clock
        t = np.arange(nstep) * dt
        k, tau = step_and_phase_time(plan, t)
        samples = _PLAN_SAMPLES.get(plan, ("plan clock", nstep, dt), lambda: step_samples(
            plan, tau, ds=tau < plan.t_ds, odd=(k % 2) == 1))
        ref = place(plan, t, k, samples)
        cut_key = ref.step * 2 + (~ref.ds)
        cuts = np.flatnonzero(np.diff(cut_key)) + 1
        scale = self.options.torque_scale
        parts = []
        for a, b in zip(np.concatenate([[0], cuts]), np.concatenate([cuts, [nstep]])):
            step, ds = int(ref.step[a]), bool(ref.ds[a])
            key = (ds, int(stance_leg(step)))
            p, d = self.gains[key]
            ff = scale * ref.torque[a:b]
            ctrl = ff + p * (ref.joint_q[a:b] - self.offset) + d * ref.joint_qd[a:b]
            # The planned impacts: each step's landing, and gait 2's forefoot impact.
            impact = a > 0 and (ds or plan.gait == 2)
            n_window = min(self.n_window if impact else 0, b - a)
            ctrl[:n_window] -= d * ref.joint_qd[a:a + n_window]
            state = self._roll_phase(key, n_window, state, ctrl).copy()
            parts.append(_Part(step=step, samples=samples.take(slice(a, b)), ctrl=ctrl,
                               feedforward=ff, count=b - a, gains=self.gains[key],
                               window_gains=self.gains[(*key, "impact")], n_window=n_window))
            self.filled = b
        return parts

    def _correction(self, state: np.ndarray, *, step: int, ds: bool, tau: float):
        if self.options.event_blend <= 0:
            return None
        return tau, self.angle_error(state, step=step, ds=ds, tau=tau)

    def run(self, state: np.ndarray) -> tuple[list[_Part], np.ndarray, np.ndarray]:
        plan, dt, steps = self.plan, self.dt, self.options.steps
        if self.options.clock == "plan":
            return (self._run_plan_clock(state), np.arange(steps + 1) * plan.step_time,
                    np.arange(steps) * plan.step_time + plan.t_ds)
        parts: list[_Part] = []
        step_start, ss_start = [], []
        for k in range(steps + 1):
            step_start.append(self.filled * dt)
            if k == steps:  # after the last touchdown: the next step's start, for the landing
                part, state = self.phase(state, step=k, ds=True, tau0=0.0,
                                         n_planned=self.n_tail, detect=None, impact=True)
                parts.append(part)
                break
            correction = self._correction(state, step=k, ds=True, tau=0.0)
            part, state = self.phase(state, step=k, ds=True, tau0=0.0, n_planned=self.n_ds,
                                     detect="forefoot" if plan.gait == 2 else None,
                                     correction=correction, impact=k > 0)
            parts.append(part)
            ss_start.append(self.filled * dt)
            if plan.gait == 2:  # single support starts at the sensed forefoot impact
                correction = self._correction(state, step=k, ds=False, tau=plan.t_ds)
            part, state = self.phase(state, step=k, ds=False, tau0=plan.t_ds,
                                     n_planned=self.n_ss, detect="touchdown",
                                     correction=correction, impact=plan.gait == 2)
            parts.append(part)
        return parts, np.array(step_start), np.array(ss_start)


def sensor_columns(sensordata: np.ndarray, index: np.ndarray) -> np.ndarray:
    """``sensordata[:, index]`` (n, *index.shape) for an int array ``index`` of any shape: a
    view where the columns are adjacent and in order (as ``_sensor_plan`` adds each foot's
    sensors and each kind's), else a gathered copy."""
    flat = np.asarray(index).ravel()
    if np.array_equal(flat, np.arange(flat[0], flat[0] + flat.size)):
        block = sensordata[:, flat[0]:flat[0] + flat.size]
        return block.reshape(sensordata.shape[0], *np.shape(index))
    return sensordata[:, index]


def _trace(replayer: _Replayer, parts: list[_Part], step_start: np.ndarray,
           ss_start: np.ndarray, sink: float) -> SimTrace:
    plan, options, dt = replayer.plan, replayer.options, replayer.dt
    n = replayer.filled
    sd = replayer.sensordata[:n]
    t = np.arange(n) * dt
    counts = [p.count for p in parts]
    step = np.repeat([p.step for p in parts], counts)
    # The plan's samples the controls were computed from, placed on their steps.
    ref = place(plan, t, step, StepSamples.concatenate([p.samples for p in parts], counts))
    kp, kd = np.empty((n, 6)), np.empty((n, 6))
    at = 0
    for p in parts:
        kp[at:at + p.count], kd[at:at + p.count] = p.gains
        kp[at:at + p.n_window], kd[at:at + p.n_window] = p.window_gains
        at += p.count
    sl = replayer.sl

    def columns(names):
        return np.concatenate([np.arange(sl[m].start, sl[m].stop) for m in names])

    def take(index):
        return sensor_columns(sd, index)

    # Per foot: its contact (found, force, torque, pos: 10), its points' positions (3 x 3) and
    # its heel's and toe's velocities (2 x 3).
    foot = take(np.stack([columns([f"contact_foot{i}", *(f"pos_{p}{i}" for p in FOOT_POINTS),
                                   *(f"vel_{p}{i}" for p in ("heel", "toe"))]) for i in FEET]))
    contact, n_points = foot[..., :10], 3 * len(FOOT_POINTS)
    return SimTrace(
        t=t,
        qpos=take(columns([f"qpos_{j}" for j in MUJOCO_JOINTS])),
        qvel=take(columns([f"qvel_{j}" for j in MUJOCO_JOINTS])),
        torque=take(columns([f"torque_{a}" for a in ACTUATED_JOINTS])),
        foot_force=-contact[..., 1:4],  # the sensor gives the sole's force on the floor
        foot_cop=contact[..., 7:10],
        foot_contacts=np.rint(contact[..., 0]).astype(int),
        floor_contacts=np.rint(sd[:, sl["contact_floor_all"].start]).astype(int),
        points=foot[..., 10:10 + n_points].reshape(n, len(FEET), len(FOOT_POINTS), 3),
        point_vel=foot[..., 10 + n_points:].reshape(n, len(FEET), 2, 3),
        ctrl=np.concatenate([p.ctrl[:p.count] for p in parts]), ref=ref, timestep=dt,
        steps=options.steps, torque_limit=replayer.base.actuator_forcerange[:, 1].copy(),
        initial_sink=sink, weight=replayer.weight,
        feedforward=np.concatenate([p.feedforward[:p.count] for p in parts]),
        step_start=step_start, ss_start=ss_start,
        clock=options.clock, kp=kp, kd=kd)


def replay(plan: GaitPlan, options: ReplayOptions = ReplayOptions(), *,
           error: ModelError = NOMINAL) -> SimTrace:
    """Simulate ``options.steps`` steps of ``plan`` (plus ``POST_LANDING_TIME``) in MuJoCo, on
    the nominal robot or one with ``error``."""
    if options.steps < 1:
        raise ValueError(f"steps must be at least 1, got {options.steps}")
    replayer = _Replayer(plan, options, error)
    model = replayer.models[(True, 1)]
    data = replayer.data
    qpos0, qvel0, sink = initial_state(model, plan, data=data)
    mujoco.mj_resetData(model, data)
    data.qpos[:], data.qvel[:] = qpos0, qvel0
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    state = np.empty(mujoco.mj_stateSize(model, spec))
    mujoco.mj_getState(model, data, state, spec)
    parts, step_start, ss_start = replayer.run(state)
    return _trace(replayer, parts, step_start, ss_start, sink)


def replay_batch(plan: GaitPlan, options: ReplayOptions, errors, *, threads: int = 1
                 ) -> list[SimTrace]:
    """One replay per ``ModelError`` of ``errors``, on ``threads`` threads (MuJoCo releases the
    interpreter while it simulates; the results do not depend on the thread count)."""
    errors = list(errors)
    if threads <= 1 or len(errors) <= 1:
        return [replay(plan, options, error=e) for e in errors]
    from concurrent.futures import ThreadPoolExecutor

    with ThreadPoolExecutor(max_workers=threads) as pool:
        return list(pool.map(lambda e: replay(plan, options, error=e), errors))


__all__ = ["CONTACT_VARIANTS", "CONTACT_VARIANT_NAMES", "ContactVariant", "DEFAULT_KD",
           "DEFAULT_KP", "DEFAULT_STEPS", "ReplayOptions", "SimTrace", "contact_variant",
           "load_replay_model", "replay", "replay_batch"]
