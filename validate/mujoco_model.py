"""Loading ``models/biped_planar.xml``, with one-line errors for a missing or malformed file, and
the replay's model: the file with the validator's sensors, its actuators as the robot's motors,
optionally another friction, other torque limits or one of the contact variants.

Motors. The model file's six actuators apply ``ctrl`` as torque, clamped at the Table IV
limits (``forcerange``), with no bias: no feedback is hidden in MuJoCo's actuators. The servo
(``servo``) computes every torque outside MuJoCo and holds it over a sample. ``motor_model``
gives each motor a torque gain (a robot's motor constant, ``model_errors``).
"""

from __future__ import annotations

import copy
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from .coordinates import ACTUATED_JOINTS, MUJOCO_JOINTS
from .sensors import add_sensors

DEFAULT_MODEL_PATH = Path(__file__).resolve().parents[1] / "models" / "biped_planar.xml"
FOOT_SITES = ("heel1", "toe1", "sole1", "heel2", "toe2", "sole2")
#: The geoms of every intended contact: the floor and the two soles.
CONTACT_GEOMS = ("floor", "foot1_sole", "foot2_sole")


def robot_weight(model: mujoco.MjModel) -> float:
    """N: the whole robot's mass times g."""
    return float(model.body_mass.sum() * -model.opt.gravity[2])


class ModelFileError(ValueError):
    """The MuJoCo model file is missing, unreadable, not MJCF, or not the planar biped."""


class RobotMismatchError(ValueError):
    """A gait file was planned for other actuator torque limits than the robot replaying it."""


def with_torque_limits(model: mujoco.MjModel, limits: dict[str, float]) -> mujoco.MjModel:
    """``model`` (changed in place and returned) with both legs' ``joint`` actuators clamped at
    ``limits[joint]`` N*m (``gaitspec.TORQUE_LIMIT_JOINTS`` names) instead of the file's limits.

    Only the clamp moves: masses, geometry and contact are the file's, so the plan-free model
    checks (contact, at the model's own holding gains) hold for the variant as for the file.
    """
    for joint, limit in limits.items():
        for leg in (1, 2):
            a = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, f"{joint}{leg}")
            if a < 0:
                raise ModelFileError(f"model has no actuator {joint}{leg}")
            model.actuator_forcerange[a] = (-limit, limit)
    return model


def check_torque_limits(planned, model: mujoco.MjModel) -> None:
    """Raise ``RobotMismatchError`` unless the (6,) torque limits ``planned`` (actuator order, as
    a gait file records them) are the model's: a plan's torques, and the time-at-a-limit check,
    mean something only on the robot they were planned for."""
    replayed = [float(hi) for _, hi in model.actuator_forcerange]
    planned = [float(v) for v in planned]
    differ = [abs(p - r) > 1e-9 * max(1.0, abs(r)) for p, r in zip(planned, replayed, strict=True)]
    if not any(differ):
        return
    kinds = [(name[:-1], i) for i, name in enumerate(ACTUATED_JOINTS) if name.endswith("1")]
    def listed(values):
        return ", ".join(f"{kind} {values[i]:g}" for kind, i in kinds)
    fix = " ".join(f"--torque-limit {kind}={planned[i]:g}" for kind, i in kinds
                   if differ[i] or differ[ACTUATED_JOINTS.index(f"{kind}2")])
    raise RobotMismatchError(
        f"the gait file was planned for torque limits {listed(planned)} N*m, but the robot "
        f"replaying it has {listed(replayed)} (give {fix} to replay it on the robot it was "
        f"planned for)")


def load_model(path: str | Path = DEFAULT_MODEL_PATH) -> mujoco.MjModel:
    """Compile the biped's MJCF, checking that it has the joints, actuators and sites we rely on."""
    path = Path(path)
    model = _read_mjcf(path, mujoco.MjModel.from_xml_path)
    check_model(model, source=str(path))
    return model


def _read_mjcf(path: Path, read):
    """``read(path)`` of an MJCF file (compiled or as a spec), with a missing or invalid file a
    one-line ``ModelFileError``."""
    if not path.is_file():
        raise ModelFileError(f"model file not found: {path}")
    try:
        return read(str(path))
    except ValueError as exc:
        first_line = str(exc).strip().splitlines()[0] if str(exc).strip() else "unknown error"
        raise ModelFileError(f"model file {path} is not valid MJCF: {first_line}") from None


def check_model(model: mujoco.MjModel, *, source: str = "model") -> None:
    """Raise ModelFileError if ``model`` lacks the planar biped's structure."""
    joints = tuple(model.joint(i).name for i in range(model.njnt))
    if joints != MUJOCO_JOINTS:
        raise ModelFileError(f"{source} is not the planar biped: joints {joints}, "
                             f"expected {MUJOCO_JOINTS}")
    actuators = tuple(model.actuator(i).name for i in range(model.nu))
    if actuators != ACTUATED_JOINTS:
        raise ModelFileError(f"{source} has actuators {actuators}, expected {ACTUATED_JOINTS}")
    sites = {model.site(i).name for i in range(model.nsite)}
    missing = [s for s in FOOT_SITES if s not in sites]
    if missing:
        raise ModelFileError(f"{source} lacks the foot sites {missing}")


@dataclass(frozen=True)
class ContactVariant:
    """A variation of the model's contact settings, for the contact-sensitivity study.

    solimp: (dmin, dmax, width m, midpoint, power), set on the floor and both soles (MuJoCo
    mixes the two geoms' values, so both);
    timestep: s, the physics step (the servo keeps its own period, ``servo.SERVO_PERIOD``).
    None keeps the model's value.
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
                   "0.6 0.95 0.001, 1 ms steps)"),
    ContactVariant("stiff-onset", "MuJoCo's default impedance, 0.9 at zero penetration (0.95 "
                   "from 1 mm): a loaded corner sits nearer zero penetration and can rise through "
                   "it between two steps (standing sink 0.05 mm against 0.31 mm)",
                   solimp=(0.9, 0.95, 0.001, 0.5, 2.0)),
    ContactVariant("half-step", "0.5 ms physics steps, two per servo sample: a foot freed of a "
                   "contact travels half as far before the next contact solve", timestep=0.0005),
)
CONTACT_VARIANT_NAMES = tuple(v.name for v in CONTACT_VARIANTS)


def contact_variant(name: str) -> ContactVariant:
    """The CONTACT_VARIANTS entry called ``name``."""
    for v in CONTACT_VARIANTS:
        if v.name == name:
            return v
    raise ValueError(f"contact variant must be one of {CONTACT_VARIANT_NAMES}, got {name!r}")


def replay_model(*, model_path: str | Path = DEFAULT_MODEL_PATH, friction: float | None = None,
                 contact: str = "model", torque_limits: dict[str, float] | None = None
                 ) -> mujoco.MjModel:
    """The biped with the validator's sensors (``sensors``), and optionally friction mu on floor
    and feet, the contact settings of a ``CONTACT_VARIANTS`` entry and other actuator torque
    limits (``with_torque_limits``). A fresh copy each call: the compiled model is kept per file
    (by its modification time) and settings, since replays load it often."""
    limits = dict(torque_limits or {})
    key = (*model_file_key(model_path), friction, contact, tuple(limits.items()))
    if key not in _COMPILED:
        _COMPILED.clear()  # one model at a time: a changed file or other settings replace it
        _COMPILED[key] = with_torque_limits(
            _compile_replay_model(Path(model_path), friction=friction, contact=contact), limits)
    return copy.deepcopy(_COMPILED[key])


_COMPILED: dict = {}


def model_file_key(model_path: str | Path) -> tuple:
    """A model file as the caches know it: its resolved path and modification time, so that an
    edited file is compiled again."""
    path = Path(model_path)
    return str(path.resolve()), path.stat().st_mtime_ns if path.is_file() else None


def _compile_replay_model(path: Path, *, friction: float | None, contact: str) -> mujoco.MjModel:
    variant = contact_variant(contact)
    spec = _read_mjcf(path, mujoco.MjSpec.from_file)
    add_sensors(spec)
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


def motor_model(model: mujoco.MjModel, torque_gain=1.0) -> mujoco.MjModel:
    """A copy of ``model`` whose actuators are plain motors: torque = g ctrl, clamped to
    ``forcerange``, no bias. ``torque_gain`` g: one number or (6,) in the actuator order."""
    g = np.broadcast_to(np.asarray(torque_gain, dtype=float), (model.nu,))
    motors = copy.deepcopy(model)
    motors.actuator_gaintype[:] = mujoco.mjtGain.mjGAIN_FIXED
    motors.actuator_gainprm[:] = 0.0
    motors.actuator_gainprm[:, 0] = g
    motors.actuator_biastype[:] = mujoco.mjtBias.mjBIAS_NONE
    motors.actuator_biasprm[:] = 0.0
    return motors


__all__ = ["CONTACT_GEOMS", "CONTACT_VARIANTS", "CONTACT_VARIANT_NAMES", "ContactVariant",
           "DEFAULT_MODEL_PATH", "FOOT_SITES", "ModelFileError", "RobotMismatchError",
           "check_model", "check_torque_limits", "contact_variant", "load_model",
           "model_file_key", "motor_model", "replay_model", "robot_weight", "with_torque_limits"]
