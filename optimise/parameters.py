"""Physical parameters of the seven-link planar biped: the one home of Table I and Table IV.

Everything else reads the robot from here: the analytic model in this package, and the MJCF
generator (`design.model_builder`) that writes `models/biped_planar.xml`.

Reading of Table I (docs/paper.md, errata 7 and 8; the paper's Fig. 5 is missing)
---------------------------------------------------------------------------------
- Shin CoM ``s1 = s4 = 0.17`` m below the knee, along the shin.
- Thigh CoM ``s2 = s3 = 0.17`` m below the hip, along the thigh.
- Trunk CoM ``s5 = 0.2`` m above the hip, along the trunk.
- Foot CoM ``s_fx = 0.01`` m forward of and ``s_fy = 0.03`` m below the ankle, in the foot frame.
- Sole: ``L_f = 0.21`` m is the whole sole length; the heel is ``l_f = 0.07`` m behind the
  ankle's projection on the sole, the toe ``L_f - l_f = 0.14`` m ahead of it; the ankle is
  ``H_f = 0.07`` m above the sole.
- Moments of inertia are about each body's own centre of mass, about the axis normal to the
  sagittal plane.
Total mass: 2 * 0.7 + 2 * 2.2 + 2 * 5.0 + 29.0 = 44.8 kg.

Table IV limits apply to the relative joint torques, rates and powers, in the joint order
``[ankle1, knee1, hip1, hip2, knee2, ankle2]`` (see docs/conventions.md).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

# The six actuated joints in the order of the torque vector Gamma, and the nine generalised
# coordinates (paper order, absolute angles): the gait file's names, whose home is gaitspec.
from gaitspec import COORDINATE_NAMES, JOINT_NAMES  # noqa: F401  (re-exported)

#: Joint type of each entry of JOINT_NAMES, used to pick a Table IV column.
JOINT_TYPES: tuple[str, ...] = ("ankle", "knee", "hip", "hip", "knee", "ankle")


@dataclass(frozen=True)
class ActuatorLimits:
    """Table IV: actuator limits per joint type (hip, knee, ankle). All values positive.

    torque: N*m, velocity: rad/s (relative joint rate), power: W (|torque * rate|).
    """

    hip_torque: float = 30.0
    knee_torque: float = 10.0
    ankle_torque: float = 20.0
    hip_velocity: float = 6.0
    knee_velocity: float = 10.0
    ankle_velocity: float = 20.0
    hip_power: float = 180.0
    knee_power: float = 100.0
    ankle_power: float = 300.0

    def _per_joint(self, quantity: str) -> np.ndarray:
        return np.array([getattr(self, f"{kind}_{quantity}") for kind in JOINT_TYPES])

    @property
    def torque(self) -> np.ndarray:
        """Torque limit per joint, shape (6,), N*m, joint order of JOINT_NAMES."""
        return self._per_joint("torque")

    @property
    def velocity(self) -> np.ndarray:
        """Relative-rate limit per joint, shape (6,), rad/s."""
        return self._per_joint("velocity")

    @property
    def power(self) -> np.ndarray:
        """Power limit per joint, shape (6,), W."""
        return self._per_joint("power")


@dataclass(frozen=True)
class RobotParameters:
    """Table I of the paper (SI units), the Table IV limits and the friction coefficient.

    Every field is configurable (``dataclasses.replace``); the defaults are the paper's.
    """

    # Foot (one of two)
    foot_mass: float = 0.7
    foot_inertia: float = 0.002
    sole_length: float = 0.21          # L_f: heel to toe
    heel_behind_ankle: float = 0.07    # l_f: heel behind the ankle's projection on the sole
    ankle_height: float = 0.07         # H_f: ankle above the sole
    foot_com_forward: float = 0.01     # s_fx: foot CoM forward of the ankle, foot frame
    foot_com_below: float = 0.03       # s_fy: foot CoM below the ankle, foot frame
    # Shin (one of two)
    shin_mass: float = 2.2
    shin_length: float = 0.4           # l_1
    shin_inertia: float = 0.03
    shin_com_below_knee: float = 0.17  # s_1 = s_4
    # Thigh (one of two)
    thigh_mass: float = 5.0
    thigh_length: float = 0.4          # l_2
    thigh_inertia: float = 0.07
    thigh_com_below_hip: float = 0.17  # s_2 = s_3
    # Trunk
    trunk_mass: float = 29.0
    trunk_length: float = 0.4          # l_t (drawing only: no joint above the hip)
    trunk_inertia: float = 0.8
    trunk_com_above_hip: float = 0.2   # s_5
    # Environment and limits
    gravity: float = 9.81
    friction: float = 0.7              # mu_f of Eqs. (29), (30)
    limits: ActuatorLimits = field(default_factory=ActuatorLimits)

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            if f.name == "limits":
                continue
            value = getattr(self, f.name)
            if not np.isfinite(value):
                raise ValueError(f"robot parameter {f.name} must be finite, got {value!r}")
            if value < 0:
                raise ValueError(f"robot parameter {f.name} must be non-negative, got {value!r}")
        if not 0 < self.heel_behind_ankle < self.sole_length:
            raise ValueError("heel_behind_ankle (l_f) must lie strictly between 0 and sole_length (L_f)")

    @property
    def toe_ahead_of_ankle(self) -> float:
        """L_f - l_f: the toe's distance ahead of the ankle's projection on the sole, m."""
        return self.sole_length - self.heel_behind_ankle

    @property
    def total_mass(self) -> float:
        """Total mass of the robot, kg (44.8 for Table I)."""
        return 2 * (self.foot_mass + self.shin_mass + self.thigh_mass) + self.trunk_mass

    @property
    def leg_reach(self) -> float:
        """l_1 + l_2: hip-to-ankle distance of a straight leg, m."""
        return self.shin_length + self.thigh_length

    def to_dict(self) -> dict:
        """Plain-data copy (the gait file's ``robot`` block): Table I, Table IV and mu."""
        data = dataclasses.asdict(self)
        data["total_mass"] = self.total_mass
        return data


DEFAULT_ROBOT = RobotParameters()
