"""The sensors a replay records: what the judge reads of the simulation, and where in a row.

The model file carries no sensors; ``mujoco_model.replay_model`` adds these at load time
(``add_sensors``). Each rollout sample writes MuJoCo's ``sensordata`` row, computed inside
``mj_step`` at the state at the start of the sample with the torque held over it, so a row is
the simulation at ``t = k h``:

- ``qpos_<joint>``, ``qvel_<joint>``: every MuJoCo coordinate and its rate;
- ``torque_<actuator>``: the torque each actuator applied (after its gain and clamp);
- ``contact_foot<i>``: the sole's net contact with the floor (found, force, torque, position:
  the force-weighted centroid of its contact points, its centre of pressure), world frame;
- ``pos_<heel|toe|sole><i>``, ``vel_<heel|toe><i>``: the sole's marked points and their
  velocities, world frame;
- ``contact_floor_all``: how many contacts any geom makes with the floor (minus the soles':
  a fall).

``SensorLayout`` gives the columns of each name, and the column groups the trace and the
controller's event signals read.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from .coordinates import ACTUATED_JOINTS, MUJOCO_JOINTS

FEET = (1, 2)
FOOT_POINTS = ("heel", "toe", "sole")
#: Fields of a contact sensor's block: found (1), force (3), torque (3), position (3).
CONTACT_FIELDS = 10


def sensor_plan() -> list[tuple]:
    """(name, type, objtype, objname, reftype, refname, intprm) of every added sensor."""
    S, O = mujoco.mjtSensor, mujoco.mjtObj
    # mjtConDataField values are bit positions in the data spec bitfield.
    found, force, torque, pos = (1 << int(f) for f in (
        mujoco.mjtConDataField.mjCONDATA_FOUND, mujoco.mjtConDataField.mjCONDATA_FORCE,
        mujoco.mjtConDataField.mjCONDATA_TORQUE, mujoco.mjtConDataField.mjCONDATA_POS))
    netforce, mindist = 3, 1  # mjtConReduce: none 0, mindist 1, maxforce 2, netforce 3
    none = (O.mjOBJ_UNKNOWN, None, None)
    sensors = [(f"qpos_{j}", S.mjSENS_JOINTPOS, O.mjOBJ_JOINT, j, *none) for j in MUJOCO_JOINTS]
    sensors += [(f"qvel_{j}", S.mjSENS_JOINTVEL, O.mjOBJ_JOINT, j, *none) for j in MUJOCO_JOINTS]
    sensors += [(f"torque_{a}", S.mjSENS_ACTUATORFRC, O.mjOBJ_ACTUATOR, a, *none)
                for a in ACTUATED_JOINTS]
    for i in FEET:
        # One synthetic contact per sole: the net force, at the force-weighted centroid of the
        # sole's contact points (its centre of pressure), in the world frame.
        sensors.append((f"contact_foot{i}", S.mjSENS_CONTACT, O.mjOBJ_GEOM, f"foot{i}_sole",
                        O.mjOBJ_GEOM, "floor", [found | force | torque | pos, netforce, 1]))
        sensors += [(f"pos_{p}{i}", S.mjSENS_FRAMEPOS, O.mjOBJ_SITE, f"{p}{i}", *none)
                    for p in FOOT_POINTS]
        sensors += [(f"vel_{p}{i}", S.mjSENS_FRAMELINVEL, O.mjOBJ_SITE, f"{p}{i}", *none)
                    for p in ("heel", "toe")]
    # Every contact with the floor: "found" counts them; minus the soles' gives a fall.
    sensors.append(("contact_floor_all", S.mjSENS_CONTACT, O.mjOBJ_GEOM, "floor", O.mjOBJ_UNKNOWN,
                    None, [found, mindist, 1]))
    return sensors


def add_sensors(spec: mujoco.MjSpec) -> None:
    """Add ``sensor_plan``'s sensors to ``spec``."""
    for name, stype, otype, oname, rtype, rname, intprm in sensor_plan():
        kwargs = dict(name=name, type=stype, objtype=otype, objname=oname)
        if rname is not None:
            kwargs.update(reftype=rtype, refname=rname)
        if intprm is not None:
            kwargs["intprm"] = intprm
        spec.add_sensor(**kwargs)


@dataclass(frozen=True)
class SensorLayout:
    """Where each sensor sits in a ``sensordata`` row of a model with ``sensor_plan``'s sensors.

    slices: name -> slice; width: the row's length (``model.nsensordata``).
    """

    slices: dict
    width: int

    @classmethod
    def of(cls, model: mujoco.MjModel) -> "SensorLayout":
        out = {}
        for i in range(model.nsensor):
            adr, dim = int(model.sensor_adr[i]), int(model.sensor_dim[i])
            out[model.sensor(i).name] = slice(adr, adr + dim)
        return cls(slices=out, width=int(model.nsensordata))

    def columns(self, names) -> np.ndarray:
        """The columns of ``names``, one after another (int array)."""
        return np.concatenate([np.arange(self.slices[n].start, self.slices[n].stop) for n in names])

    def column(self, name: str, offset: int = 0) -> int:
        """The column ``offset`` into sensor ``name``'s block."""
        return self.slices[name].start + offset

    def foot_load(self, foot: int) -> int:
        """The column of the z force of sole ``foot`` on the floor, N: the sole's load is its
        negative (the sensor gives the sole's force on the floor, not the floor's on it)."""
        return self.column(f"contact_foot{foot}", 3)

    def point_height(self, point: str, foot: int) -> int:
        """The column of site ``point``+``foot``'s world z."""
        return self.column(f"pos_{point}{foot}", 2)

    def point_x(self, point: str, foot: int) -> int:
        """The column of site ``point``+``foot``'s world x."""
        return self.column(f"pos_{point}{foot}", 0)


def sensor_columns(sensordata: np.ndarray, index: np.ndarray) -> np.ndarray:
    """``sensordata[:, index]`` (n, *index.shape) for an int array ``index`` of any shape: a
    view where the columns are adjacent and in order (as ``sensor_plan`` adds each foot's
    sensors and each kind's), else a gathered copy."""
    flat = np.asarray(index).ravel()
    if np.array_equal(flat, np.arange(flat[0], flat[0] + flat.size)):
        block = sensordata[:, flat[0]:flat[0] + flat.size]
        return block.reshape(sensordata.shape[0], *np.shape(index))
    return sensordata[:, index]


__all__ = ["CONTACT_FIELDS", "FEET", "FOOT_POINTS", "SensorLayout", "add_sensors", "sensor_columns",
           "sensor_plan"]
