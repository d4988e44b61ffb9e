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
