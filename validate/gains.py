"""How the controller's rows are made for a plan (the designer's): time-varying LQR, or the fixed PD.

``design_controller(plan, kind)`` gives the ``controller.ControllerTables`` of a plan, computed
once per plan and kept (``_DESIGNS``). Two kinds (``CONTROLLERS``):

- ``lqr`` (the default): time-varying LQR on MuJoCo's linearisation along the plan's nominal.

  1. *The nominal.* The plan replayed in MuJoCo for ``NOMINAL_STEPS`` steps on the event clock
     under an ideal servo: a stiff PD about the plan inside MuJoCo's actuators (``IDEAL_KP``,
     ``IDEAL_KD``), integrated implicitly, with no delay, which no robot has but which follows
     the plan closely through the soft contacts. Its step ``NOMINAL_STEP`` (the first two carry
     the start's transient) gives, at each servo sample, the state and the torques applied:
     a trajectory MuJoCo really runs, with the contacts made as they are made in a replay.
  2. *The linearisation*, at each of those samples with those torques held, on the robot's
     motors (``linear.linearise``).
  3. *The weights*, one setting for every plan and speed, by Bryson's rule in physical units:
     Q = diag(1 / e_q^2 on the nine coordinates, 1 / e_v^2 on their rates), R = diag(1 / e_u^2)
     with e_q = ``ACCEPTABLE_ERROR`` (the judge's tracking tolerance, in rad, and in m for the
     hip), e_v = ``ACCEPTABLE_RATE_ERROR`` and e_u = ``FEEDBACK_SHARE`` of each torque limit
     (the torque reserve the walkable profile leaves for feedback).
  4. *The gains*, from the periodic Riccati recursion over the nominal step (``linear``), the
     legs relabelled from one step to the next.

  The rows: the nominal's state as the reference, the plan's own torques as the feedforward,
  the gains, the linearisation with the nominal's torques for the prediction, and where the
  plan has each sole flat, for the encoder-offset estimate (``controller``).
- ``pd``: the fixed joint PD the validator used before, ``PD_KP`` and ``PD_KD`` about the plan's
  joint angles and rates, with no prediction, measured beside the LQR on the same servo.

Both kinds' rows cover each phase's planned samples and ``controller.LATE_LIMIT`` past them;
past the nominal's (or the plan's) end a row's positions go on at its last rates and
everything else holds.
"""

from __future__ import annotations

import copy
import hashlib
import threading
from dataclasses import dataclass

import mujoco
import numpy as np

from .controller import (
    EVENT_GUARD_FRACTION,
    FLAT_SETTLE,
    FOREFOOT_TOE_HEIGHT,
    LATE_LIMIT,
    SWAP_STATE,
    TOUCHDOWN_LOAD_FRACTION,
    TOUCHDOWN_ONSET_FRACTION,
    ControllerTables,
    LegGeometry,
    PhaseTable,
    WalkingController,
)
from .coordinates import ACTUATED_JOINTS, ACTUATOR_QPOS, MUJOCO_JOINTS, PAPER_COORDINATES
from .gaitfile import GaitPlan
from .linear import linearise, riccati_gains
from .mujoco_model import model_file_key, motor_model, replay_model, robot_weight
from .reference import CONTACT_CODES, step_samples
from .rollout import run_closed_loop
from .sensors import SensorLayout
from .servo import STATE_SIZE, Servo

CONTROLLERS = ("lqr", "pd")
DEFAULT_CONTROLLER = "lqr"

#: rad (and m for the hip's position): the error Bryson's rule weighs as one unit of cost, the
#: judge's RMS tracking tolerance.
ACCEPTABLE_ERROR = 0.03
#: rad/s (and m/s): likewise for the rates, a thirtieth of a second's worth of that error.
ACCEPTABLE_RATE_ERROR = 1.0
#: The feedback torque weighed as one unit of cost, as a fraction of each joint's limit: the
#: walkable profile's 10 % torque reserve, the torque a plan leaves the feedback.
FEEDBACK_SHARE = 0.10

#: Steps of the ideal servo's replay that gives the nominal, and the step used: the first two
#: carry the transient from the plan's first sample, which soft contact does not hold exactly.
NOMINAL_STEPS = 3
NOMINAL_STEP = 2
#: The ideal servo's gains (N*m/rad, N*m*s/rad, actuator order): stiff, damped implicitly by
#: MuJoCo; at the ankles little damping, since the foot's inertia about its ankle is tiny.
IDEAL_KP = (400.0,) * 6
IDEAL_KD = (0.25, 8.0, 8.0, 8.0, 8.0, 0.25)
#: The fixed PD measured beside the LQR: the same gains, sampled by the robot's servo.
PD_KP = IDEAL_KP
PD_KD = IDEAL_KD


def weights(limits: np.ndarray, *, coordinates: int = STATE_SIZE // 2) -> tuple[np.ndarray, np.ndarray]:
    """Q (2n, 2n), R (nu, nu) of the LQR (Bryson's rule, the module docstring), for a model of
    n ``coordinates`` and the torque ``limits`` (nu,)."""
    q = np.diag([ACCEPTABLE_ERROR ** -2.0] * coordinates + [ACCEPTABLE_RATE_ERROR ** -2.0] * coordinates)
    r = np.diag((FEEDBACK_SHARE * np.asarray(limits, float)) ** -2.0)
    return q, r


@dataclass(frozen=True)
class _Grid:
    """A phase's servo samples: ``planned`` of the plan, ``rows`` in all, the plan's time
    within the step at each (``tau``)."""

    planned: int
    rows: int
    tau: np.ndarray


def _grids(plan: GaitPlan, period: float, at_least: tuple[int, int] = (0, 0)) -> tuple[_Grid, _Grid]:
    late = int(round(LATE_LIMIT / period))
    out = []
    for p, (start, duration) in enumerate(((0.0, plan.t_ds), (plan.t_ds, plan.t_ss))):
        planned = max(1, int(round(duration / period)))
        rows = max(planned + late + 1, at_least[p])
        out.append(_Grid(planned=planned, rows=rows, tau=start + np.arange(rows) * period))
    return out[0], out[1]


def _plan_rows(plan: GaitPlan, grid: _Grid, ds: bool, model: mujoco.MjModel):
    """The plan at a phase's samples: its state (rows, 18), x from the stance sole's x at the
    step's start, and its torques (rows, 6), in the step's labels."""
    samples = step_samples(plan, grid.tau, ds=np.full(grid.rows, ds), odd=np.zeros(grid.rows, bool))
    state = np.concatenate([samples.qpos, samples.qvel], axis=1)
    state[:, 0] -= _plan_sole_x(plan, model)
    return state, samples.torque


#: rad: the plan holds a flat sole's pitch at zero exactly; a rolling one leaves it at once.
FLAT_PITCH = 1e-9


def _flat_rows(plan: GaitPlan, grid: _Grid, ds: bool) -> np.ndarray:
    """(rows, 2) bool: whether the plan has sole 1, 2 flat on the floor at a phase's samples,
    in the step's labels (``PhaseTable.flat``)."""
    samples = step_samples(plan, grid.tau, ds=np.full(grid.rows, ds), odd=np.zeros(grid.rows, bool))
    pitch = samples.q_abs[:, [PAPER_COORDINATES.index(f"qf{leg}") for leg in (1, 2)]]
    return (samples.contact != CONTACT_CODES["none"]) & (np.abs(pitch) < FLAT_PITCH)


def _plan_sole_x(plan: GaitPlan, model: mujoco.MjModel) -> float:
    """m: the stance sole's x at the plan's first sample, in the plan's x."""
    start = step_samples(plan, np.zeros(1), ds=np.ones(1, bool), odd=np.zeros(1, bool))
    data = mujoco.MjData(model)
    data.qpos[:] = start.qpos[0]
    mujoco.mj_kinematics(model, data)
    return float(data.site("sole1").xpos[0])


def _tables(plan: GaitPlan, kind: str, period: float, weight: float, phases, settings, *,
            legs: LegGeometry | None = None) -> ControllerTables:
    ds, ss = phases
    return ControllerTables(legs=legs,
        kind=kind, gait=plan.gait, clock="event", period=period, ds=ds, ss=ss,
        late=int(round(LATE_LIMIT / period)), touchdown_load=TOUCHDOWN_LOAD_FRACTION * weight,
        touchdown_onset=TOUCHDOWN_ONSET_FRACTION * weight,
        forefoot_height=FOREFOOT_TOE_HEIGHT, guard=EVENT_GUARD_FRACTION,
        step_length=plan.step_length, settle=int(round(FLAT_SETTLE / period)), settings=settings)


def _joint_gain(kp, kd) -> np.ndarray:
    """(6, 18) a joint PD as state feedback: Kp on each actuated joint's angle, Kd on its rate."""
    gain = np.zeros((6, STATE_SIZE))
    for j, column in enumerate(ACTUATOR_QPOS):
        gain[j, column] = kp[j]
        gain[j, STATE_SIZE // 2 + column] = kd[j]
    return gain


def pd_tables(plan: GaitPlan, model: mujoco.MjModel, period: float, *, kp=PD_KP, kd=PD_KD,
              ideal: bool = False) -> ControllerTables:
    """The fixed PD's rows: the plan's state and torques, Kp and Kd on the joints. ``ideal``:
    the ideal servo's rows instead (its PD is in the model's actuators: ``ideal_servo_model``),
    whose feedforward is the plan's torque plus Kp q_ref + Kd qd_ref and whose gains are zero."""
    phases = []
    gain = _joint_gain(kp, kd)
    for grid, ds in zip(_grids(plan, period), (True, False), strict=True):
        ref, torque = _plan_rows(plan, grid, ds, model)
        if ideal:  # element-wise, not a matrix product: no BLAS rounding in the rows
            half = STATE_SIZE // 2
            torque = (torque + np.asarray(kp, float) * ref[:, ACTUATOR_QPOS]
                      + np.asarray(kd, float) * ref[:, half + ACTUATOR_QPOS])
            rows_gain = np.zeros((grid.rows, 6, STATE_SIZE))
        else:
            rows_gain = np.broadcast_to(gain, (grid.rows, 6, STATE_SIZE)).copy()
        phases.append(PhaseTable(reference=ref, feedforward=torque, gain=rows_gain,
                                 planned=grid.planned))
    settings = {"rule": "ideal servo" if ideal else "fixed joint PD", "kp": list(kp), "kd": list(kd)}
    return _tables(plan, "ideal" if ideal else "pd", period, robot_weight(model), phases, settings)


def ideal_servo_model(model: mujoco.MjModel, kp=IDEAL_KP, kd=IDEAL_KD) -> mujoco.MjModel:
    """A copy of the motor model ``model`` whose actuators apply ctrl - Kp q - Kd qd, clamped
    at the limits: a PD inside MuJoCo, which ``implicitfast`` damps implicitly."""
    servo = copy.deepcopy(model)
    servo.actuator_biastype[:] = mujoco.mjtBias.mjBIAS_AFFINE
    servo.actuator_biasprm[:, :3] = np.stack([np.zeros(6), -np.asarray(kp, float),
                                              -np.asarray(kd, float)], axis=1)
    return servo


@dataclass(frozen=True)
class Nominal:
    """One step of the ideal servo's replay, sample by sample: states (n, 18) with x from the
    stance sole's x at the step's start, the torques applied (n, 6), and the double support's
    samples ``n_ds`` (the rest is single support)."""

    states: np.ndarray
    torques: np.ndarray
    n_ds: int


def nominal(plan: GaitPlan, model: mujoco.MjModel, servo: Servo) -> Nominal:
    """The nominal of ``plan`` on the motor model ``model`` (the module docstring, step 1)."""
    from .replay import initial_state

    tables = pd_tables(plan, model, servo.period, ideal=True)
    ideal = ideal_servo_model(model)
    data = mujoco.MjData(ideal)
    qpos, qvel, _ = initial_state(ideal, plan, data=data)
    data.qpos[:], data.qvel[:] = qpos, qvel
    capacity = NOMINAL_STEPS * (tables.ds.rows + tables.ss.rows) + 1
    # Its ctrl is the PD's set point, not a torque: the actuators' forcerange clamps the torque.
    ctl = WalkingController(tables, delay_samples=0, steps=NOMINAL_STEPS, torque_scale=1.0,
                            limits=np.full(6, np.inf), capacity=capacity)
    run = run_closed_loop(ideal, data, ctl, servo=Servo(delay=0.0, period=servo.period),
                          offsets=np.zeros(STATE_SIZE), capacity=capacity, tail=1)
    layout = SensorLayout.of(ideal)
    sd = run.sensordata
    states = np.concatenate([sd[:, layout.columns([f"qpos_{j}" for j in MUJOCO_JOINTS])],
                             sd[:, layout.columns([f"qvel_{j}" for j in MUJOCO_JOINTS])]], axis=1)
    torques = sd[:, layout.columns([f"torque_{a}" for a in ACTUATED_JOINTS])]
    a, b = ctl.step_start[NOMINAL_STEP], ctl.step_start[NOMINAL_STEP + 1]
    step = states[a:b].copy()
    step[:, 0] -= ctl.anchor[a]
    return Nominal(states=step, torques=torques[a:b].copy(), n_ds=ctl.ss_start[NOMINAL_STEP] - a)


def _extend(values: np.ndarray, rows: int, *, state: bool, period: float) -> np.ndarray:
    """``values`` (n, ...) to ``rows`` rows: held, and for a state its positions advanced at its
    last rates."""
    n = values.shape[0]
    if rows <= n:
        return values[:rows]
    extra = np.repeat(values[-1:], rows - n, axis=0)
    if state:
        half = STATE_SIZE // 2
        steps = np.arange(1, rows - n + 1)[:, None] * period
        extra[:, :half] = values[-1, :half] + steps * values[-1, half:]
    return np.concatenate([values, extra])


def lqr_tables(plan: GaitPlan, model: mujoco.MjModel, servo: Servo) -> ControllerTables:
    """The LQR's rows (the module docstring)."""
    nom = nominal(plan, model, servo)
    n_ss = nom.states.shape[0] - nom.n_ds
    a, b = linearise(model, nom.states, nom.torques)
    limits = model.actuator_forcerange[:, 1]
    q, r = weights(limits)
    gain = riccati_gains(a, b, q, r, wrap=SWAP_STATE)
    grids = _grids(plan, servo.period, at_least=(nom.n_ds, n_ss))
    phases = []
    for grid, ds, part in zip(grids, (True, False), (slice(0, nom.n_ds), slice(nom.n_ds, None)), strict=True):
        _, torque = _plan_rows(plan, grid, ds, model)
        ext = dict(rows=grid.rows, period=servo.period)
        phases.append(PhaseTable(
            reference=_extend(nom.states[part], state=True, **ext),
            feedforward=torque,
            gain=_extend(gain[part], state=False, **ext),
            planned=grid.planned,
            a=_extend(a[part], state=False, **ext), b=_extend(b[part], state=False, **ext),
            u_nominal=_extend(nom.torques[part], state=False, **ext),
            flat=_flat_rows(plan, grid, ds)))
    settings = {"rule": "time-varying LQR on MuJoCo's linearisation along the nominal",
                "nominal": f"step {NOMINAL_STEP} of {NOMINAL_STEPS} of the ideal servo's event-clock "
                           f"replay (Kp {IDEAL_KP[0]:g}, Kd {', '.join(f'{v:g}' for v in IDEAL_KD)})",
                "acceptable_error": ACCEPTABLE_ERROR, "acceptable_rate_error": ACCEPTABLE_RATE_ERROR,
                "feedback_share": FEEDBACK_SHARE, "nominal_samples": {"ds": nom.n_ds, "ss": n_ss}}
    return _tables(plan, "lqr", servo.period, robot_weight(model), phases, settings,
                   legs=LegGeometry.of(model))


def plan_digest(plan: GaitPlan) -> str:
    """A digest of everything in ``plan`` a replay reads (its arrays, timing and robot)."""
    h = hashlib.sha256()
    for value in (plan.t, plan.q, plan.dq, plan.ddq, plan.torque, plan.grf1, plan.grf2):
        h.update(np.ascontiguousarray(value).tobytes())
    h.update(repr((plan.gait, plan.speed, plan.step_length, plan.step_time, plan.t_ds, plan.t_ss,
                   plan.phase, plan.contact1, plan.contact2, sorted(plan.robot.items()))).encode())
    return h.hexdigest()


_DESIGNS: dict = {}
_LOCK = threading.Lock()
#: Designs kept at once: a range's replays of one plan reuse its design, and a few plans' are
#: enough for a design loop that compares two starts.
KEPT_DESIGNS = 8


def design_controller(plan: GaitPlan, *, kind: str = DEFAULT_CONTROLLER, model_path,
                      torque_limits: dict[str, float] | None = None,
                      servo: Servo = Servo()) -> ControllerTables:
    """The controller of ``kind`` for ``plan`` on the nominal robot of ``model_path`` (with
    ``torque_limits``), on the event clock; kept per plan and settings. The tables do not depend
    on the servo's delay (the prediction does, at run time)."""
    if kind not in CONTROLLERS:
        raise ValueError(f"controller must be one of {', '.join(CONTROLLERS)}, got {kind!r}")
    limits = dict(torque_limits or {})
    key = (plan_digest(plan), kind, *model_file_key(model_path), tuple(limits.items()), servo.period)
    with _LOCK:
        if key in _DESIGNS:
            return _DESIGNS[key]
    model = motor_model(replay_model(model_path=model_path, torque_limits=limits))
    tables = lqr_tables(plan, model, servo) if kind == "lqr" else pd_tables(plan, model, servo.period)
    with _LOCK:
        if len(_DESIGNS) >= KEPT_DESIGNS:
            _DESIGNS.pop(next(iter(_DESIGNS)))
        _DESIGNS[key] = tables
    return tables


__all__ = ["ACCEPTABLE_ERROR", "ACCEPTABLE_RATE_ERROR", "CONTROLLERS", "DEFAULT_CONTROLLER",
           "FEEDBACK_SHARE", "IDEAL_KD", "IDEAL_KP", "NOMINAL_STEP", "NOMINAL_STEPS", "Nominal",
           "PD_KD", "PD_KP", "design_controller", "ideal_servo_model", "lqr_tables", "nominal",
           "pd_tables", "plan_digest", "weights"]
