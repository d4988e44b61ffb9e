"""Loading ``models/biped_planar.xml``, with one-line errors for a missing or malformed file."""

from __future__ import annotations

from pathlib import Path

import mujoco

from .coordinates import ACTUATED_JOINTS, MUJOCO_JOINTS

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
    differ = [abs(p - r) > 1e-9 * max(1.0, abs(r)) for p, r in zip(planned, replayed)]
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
    if not path.is_file():
        raise ModelFileError(f"model file not found: {path}")
    try:
        model = mujoco.MjModel.from_xml_path(str(path))
    except ValueError as exc:
        first_line = str(exc).strip().splitlines()[0] if str(exc).strip() else "unknown error"
        raise ModelFileError(f"model file {path} is not valid MJCF: {first_line}") from None
    check_model(model, source=str(path))
    return model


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
