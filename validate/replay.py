"""Replaying a gait file in MuJoCo: model variant, initial state, controller, one C rollout.

Model. ``models/biped_planar.xml`` is loaded with ``mujoco.MjSpec`` and, at load time only (the
file is never edited), given the sensors the checks need (``_sensor_plan``), optionally a friction
override (for the failure cases) and the contact settings of a ``CONTACT_VARIANTS`` entry (for the
contact-sensitivity study). Its six actuators become PD servos about the plan:

    torque = clamp(tau_ff(t) + Kp (q_ref(t) - q) + Kd (qd_ref(t) - qd), +-Table IV limit)

implemented as MuJoCo actuators with unit gain and ``biasprm = [0, -Kp, -Kd]`` (force =
ctrl - Kp q - Kd qd, clamped by ``forcerange``) and ``ctrl = tau_ff + Kp q_ref + Kd qd_ref``.
q_ref, qd_ref are the planned relative joint angles and rates (MuJoCo hinge coordinates). Since
the control sequence depends only on time, the whole replay is precomputed in numpy and run in C
by ``mujoco.rollout.rollout`` (mujoco 4.0.1: initial FULLPHYSICS states, an (nstep, nu) control
sequence, state and sensor trajectories out); every quantity the checks use comes from sensors
recorded by the rollout, so no Python ``mj_step`` loop is needed. Two replays of the same input
are bit-identical (and a batch gives the same trajectories on any number of threads).

Gains (``DEFAULT_KP``, ``DEFAULT_KD``, per joint in the actuator order) and why:

- Kp = 400 N*m/rad on every joint (the value ``model_check`` holds the standing robot with): the
  feedforward carries the motion and the feedback rejects the drift that the soft contacts and
  impacts cause; at 400 an error of 25 mrad already asks for the knee's whole 10 N*m, 50 mrad
  for the ankle's 20 N*m. Below ~350 the replays sag and fall within a few steps; above ~500 the
  feedback saturates the knees at every impact.
- Kd = 8 N*m*s/rad at hips and knees: damping ratio ~0.2 (hip, swing-leg inertia ~1.4 kg*m^2)
  to ~0.45 (knee, ~0.2 kg*m^2); larger values turn the planned velocity jump at each impact
  (up to 5 rad/s) into torque spikes that saturate the actuators.
- Kd = 0.25 N*m*s/rad at the ankles: the derivative term acts straight on the foot, whose
  inertia about the ankle is only 0.0027 kg*m^2; with Kd >= 1 the stance foot rocks between its
  heel and toe contacts on the 5 ms soft contact (measured with the former solimp 0.95/0.99: its
  load drops below 30 % of the plan during 25-70 % of the steps) and the replay falls.

Measured sensitivity (the optimiser's gait 1 at 0.5 m/s and gait 2 at 0.8 m/s, with the former
solimp 0.95/0.99): the replays are not robust. Of the nine combinations Kp x {0.9, 1, 1.1},
Kd x {0.75, 1, 1.25}, the 6-step gait-1
replay stays up in two and gait 2 in one (these defaults); initial joint angles off by 10 urad
can turn a replay that stays up into a fall. The plans sit on their constraints (swing foot
grazing the floor, rear toe at the friction limit, knees at their torque limit), where the
soft contact's events come early or late by chance. ``validate --ensemble N`` measures this.

Time grid. Control ``u[k]`` holds over [k dt, (k+1) dt) and is the plan at ``k dt``. MuJoCo's
sensors in ``rollout`` are those computed inside ``mj_step`` number k, i.e. at the state at time
``k dt`` with control ``u[k]``; so every signal of ``SimTrace`` is on the grid ``t = k dt``.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import mujoco.rollout
import numpy as np

from .coordinates import ACTUATED_JOINTS, absolute_to_mujoco
from .gaitfile import GaitPlan
from .mujoco_model import DEFAULT_MODEL_PATH, ModelFileError, check_model
from .reference import ACTUATOR_QPOS, Reference, reference

DEFAULT_STEPS = 6
#: Time simulated after the last step's landing, so that landing is seen and judged.
POST_LANDING_TIME = 0.05  # s: 10 contact time constants; the impact transient is over by then
#: Proportional gains, N*m/rad, actuator order [ankle1, knee1, hip1, hip2, knee2, ankle2].
DEFAULT_KP = (400.0, 400.0, 400.0, 400.0, 400.0, 400.0)
#: Derivative gains, N*m*s/rad, same order (small at the ankles: see the module docstring).
DEFAULT_KD = (0.25, 8.0, 8.0, 8.0, 8.0, 0.25)

#: Robustness ensemble (``validate --ensemble N``): initial joint angles offset by up to this,
#: a tenth of a milliradian - an encoder count of a typical joint, 1/300 of the tracking
#: tolerance - so that a replay that falls only for some of them is balanced on a knife edge.
ENSEMBLE_PERTURBATION = 1e-4  # rad
ENSEMBLE_SEED = 20240  # fixed: the ensemble, like every replay, is reproducible bit for bit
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
    for j in ("root_x", "root_z", "root_pitch", "hip1", "knee1", "ankle1", "hip2", "knee2", "ankle2"):
        sensors.append((f"qpos_{j}", S.mjSENS_JOINTPOS, O.mjOBJ_JOINT, j, O.mjOBJ_UNKNOWN, None, None))
    for j in ("root_x", "root_z", "root_pitch", "hip1", "knee1", "ankle1", "hip2", "knee2", "ankle2"):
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


#: The geoms of every intended contact: the floor and the two soles.
CONTACT_GEOMS = ("floor", "foot1_sole", "foot2_sole")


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
    """How to replay. Gains per joint in the actuator order (or one number for all six)."""

    steps: int = DEFAULT_STEPS
    kp: tuple[float, ...] = DEFAULT_KP
    kd: tuple[float, ...] = DEFAULT_KD
    feedforward: bool = True          # False: the "zeroed feedforward" failure case
    friction: float | None = None     # override mu on the floor and both feet (failure case)
    model_path: str = str(DEFAULT_MODEL_PATH)
    contact: str = "model"            # a CONTACT_VARIANTS name

    def __post_init__(self):
        contact_variant(self.contact)

    def gains(self) -> tuple[np.ndarray, np.ndarray]:
        kp = np.broadcast_to(np.asarray(self.kp, dtype=float), (6,)).copy()
        kd = np.broadcast_to(np.asarray(self.kd, dtype=float), (6,)).copy()
        return kp, kd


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
    ctrl (n, 6)              the controls sent; ``ref`` the plan on the same grid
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


def load_replay_model(*, model_path: str | Path = DEFAULT_MODEL_PATH,
                      friction: float | None = None, contact: str = "model") -> mujoco.MjModel:
    """The biped with the validator's sensors (and optionally friction mu on floor and feet, and
    the contact settings of a ``CONTACT_VARIANTS`` entry)."""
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


def with_pd(model: mujoco.MjModel, kp: np.ndarray, kd: np.ndarray) -> mujoco.MjModel:
    """A copy of ``model`` whose actuators apply ctrl - kp q - kd qd (clamped to forcerange)."""
    servo = copy.deepcopy(model)
    servo.actuator_gaintype[:] = mujoco.mjtGain.mjGAIN_FIXED
    servo.actuator_gainprm[:, 0] = 1.0
    servo.actuator_biastype[:] = mujoco.mjtBias.mjBIAS_AFFINE
    servo.actuator_biasprm[:, :3] = np.stack([np.zeros(6), -kp, -kd], axis=1)
    return servo


def sensor_slices(model: mujoco.MjModel) -> dict[str, slice]:
    """Name -> slice of ``sensordata`` for every sensor of the model."""
    out = {}
    for i in range(model.nsensor):
        adr, dim = int(model.sensor_adr[i]), int(model.sensor_dim[i])
        out[model.sensor(i).name] = slice(adr, adr + dim)
    return out


def initial_state(model: mujoco.MjModel, plan: GaitPlan) -> tuple[np.ndarray, np.ndarray, float]:
    """qpos, qvel (9,) of the first sample, with the planned contact points exactly on the floor.

    The hip height is shifted so that the lowest planned-loaded site (heel and/or toe of each
    foot per the file's contact labels) is at z = 0; the returned float is the largest height of
    any other planned-loaded site above the floor afterwards (the plan's kinematic mismatch).
    """
    qpos = absolute_to_mujoco(plan.q[0])
    qvel = absolute_to_mujoco(plan.dq[0])
    data = mujoco.MjData(model)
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
                     feedforward: bool = True) -> np.ndarray:
    """ctrl (n, 6) = tau_ff + Kp q_ref + Kd qd_ref, actuator order."""
    tau = ref.torque if feedforward else np.zeros_like(ref.torque)
    return tau + kp * ref.joint_q + kd * ref.joint_qd


def replay(plan: GaitPlan, options: ReplayOptions = ReplayOptions()) -> SimTrace:
    """Simulate ``options.steps`` steps of ``plan`` (plus ``POST_LANDING_TIME``) in MuJoCo."""
    return replay_batch(plan, options, np.zeros((1, 6)))[0]


def perturbations(count: int, *, size: float = ENSEMBLE_PERTURBATION, seed: int = ENSEMBLE_SEED
                  ) -> np.ndarray:
    """(count, 6) initial joint-angle offsets, actuator order, uniform in +-size (seeded)."""
    return np.random.default_rng(seed).uniform(-size, size, (count, 6))


def replay_batch(plan: GaitPlan, options: ReplayOptions, joint_offsets: np.ndarray,
                 *, threads: int = 1) -> list[SimTrace]:
    """One replay per row of ``joint_offsets`` (m, 6): the initial relative joint angles
    (actuator order) are offset by it. All rows run in one ``mujoco.rollout`` call, on
    ``threads`` threads (the results do not depend on the thread count)."""
    if options.steps < 1:
        raise ValueError(f"steps must be at least 1, got {options.steps}")
    base = load_replay_model(model_path=options.model_path, friction=options.friction,
                             contact=options.contact)
    kp, kd = options.gains()
    model = with_pd(base, kp, kd)
    dt = float(model.opt.timestep)
    nstep = int(round((options.steps * plan.step_time + POST_LANDING_TIME) / dt))
    t = np.arange(nstep) * dt
    ref = reference(plan, t)
    ctrl = control_sequence(ref, kp, kd, feedforward=options.feedforward)

    qpos0, qvel0, sink = initial_state(model, plan)
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    data = mujoco.MjData(model)
    states = []
    for offset in np.atleast_2d(joint_offsets):
        data.qpos[:] = qpos0
        data.qpos[ACTUATOR_QPOS] += offset
        data.qvel[:] = qvel0
        state = np.empty(mujoco.mj_stateSize(model, spec))
        mujoco.mj_getState(model, data, state, spec)
        states.append(state)
    datas = [mujoco.MjData(model) for _ in range(max(1, threads))]
    _, sensordata = mujoco.rollout.rollout(model, datas if threads > 1 else datas[0],
                                           np.array(states), ctrl[None])
    sl = sensor_slices(model)
    joints = ("root_x", "root_z", "root_pitch", "hip1", "knee1", "ankle1", "hip2", "knee2", "ankle2")
    traces = []
    for sd in sensordata:
        stack = lambda names: np.stack([sd[:, sl[n]] for n in names], axis=1)  # noqa: E731
        contact = stack([f"contact_foot{i}" for i in FEET])  # (n, 2, 10): found, force, torque, pos
        traces.append(SimTrace(
            t=t,
            qpos=stack([f"qpos_{j}" for j in joints])[..., 0],
            qvel=stack([f"qvel_{j}" for j in joints])[..., 0],
            torque=stack([f"torque_{a}" for a in ACTUATED_JOINTS])[..., 0],
            foot_force=-contact[..., 1:4],  # the sensor gives the sole's force on the floor
            foot_cop=contact[..., 7:10],
            foot_contacts=np.rint(contact[..., 0]).astype(int),
            floor_contacts=np.rint(sd[:, sl["contact_floor_all"]][:, 0]).astype(int),
            points=np.stack([stack([f"pos_{p}{i}" for p in FOOT_POINTS]) for i in FEET], axis=1),
            point_vel=np.stack([stack([f"vel_{p}{i}" for p in ("heel", "toe")]) for i in FEET], axis=1),
            ctrl=ctrl, ref=ref, timestep=dt, steps=options.steps,
            torque_limit=model.actuator_forcerange[:, 1].copy(), initial_sink=sink,
            weight=float(model.body_mass.sum() * -model.opt.gravity[2]),
        ))
    return traces


__all__ = ["CONTACT_VARIANTS", "CONTACT_VARIANT_NAMES", "ContactVariant", "DEFAULT_KD",
           "DEFAULT_KP", "DEFAULT_STEPS", "ReplayOptions", "SimTrace", "contact_variant",
           "load_replay_model", "perturbations", "replay", "replay_batch"]
