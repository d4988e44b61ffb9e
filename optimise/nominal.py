"""A nominal walk built by inverse kinematics, and the decision vector that interpolates it.

The nominal motion (a first guess built by inverse kinematics, docs/design.md), in the step's frame
(stance origin at x = 0, foot 1 the new stance foot, foot 2 behind at -step_length):

- the hip moves forward at the target speed at a constant height, as high as a 2 cm reach margin
  allows with both feet down at the landing, the trunk upright;
- double support: foot 1 flat (gait 1) or turning flat about its heel from ``LANDING_TOE_UP``
  (gait 2); foot 2 rolls about its toe from flat to the angle at which its leg is just short of
  straight (``PUSH_OFF_REACH``), at most ``MAX_ROLL``;
- single support: foot 1 flat; the swing ankle travels from its toe-off position to the next
  landing along a smooth step with a ``SWING_CLEARANCE`` bump, its sole angle blending from the
  toe-off angle to the landing angle.

``nominal_parameters`` samples this motion at the knots (and differences it for the end rates)
to give P: a kinematically consistent start that meets most geometric constraints. It is not
dynamically consistent (its rates at the impacts are not those of the impact model), which the
solver's feasibility phase then repairs.
"""

from __future__ import annotations

import numpy as np

from .impact import relabel
from .kinematics import Q1, Q2, Q3, Q4, QF1, QF2, X, Y, point_position
from .layout import GaitLayout
from .parameters import RobotParameters
from .phases import DOUBLE_SUPPORT, SINGLE_SUPPORT, _rot, landing_configuration, solve_leg

LANDING_REACH_MARGIN = 0.02   # m: both legs 2 cm short of straight at the landing
PUSH_OFF_REACH = 0.01         # m: the rear leg 1 cm short of straight at toe-off
MAX_ROLL = 0.5                # rad: largest nominal rear-foot roll at toe-off
LANDING_TOE_UP = 0.12         # rad: gait 2's front foot angle at heel strike
SWING_CLEARANCE = 0.04        # m: height of the nominal swing ankle's bump
MAX_HIP_HEIGHT = 0.84         # m: keeps the stance knee bent at mid-stance
FD_TIME = 1e-5                # s: step of the one-sided differences that give the end rates


def nominal_step_length(speed: float) -> float:
    """A human-like step length for the speed (m), in the range this robot can reach."""
    return float(np.clip(0.22 + 0.30 * speed, 0.25, 0.60))


def nominal_ds_fraction(gait: int) -> float:
    """Fraction of the step spent in double support in the nominal walk."""
    return 0.2 if gait == 1 else 0.15


class NominalWalk:
    """The nominal motion of one gait at one speed; ``q(t)`` for t in [0, step_time]."""

    def __init__(self, robot: RobotParameters, gait: int, speed: float, *,
                 step_length: float | None = None, ds_fraction: float | None = None):
        self.robot, self.gait, self.speed = robot, gait, speed
        self.step_length = nominal_step_length(speed) if step_length is None else step_length
        self.step_time = self.step_length / speed
        self.t_ds = self.step_time * (nominal_ds_fraction(gait) if ds_fraction is None else ds_fraction)
        self.t_ss = self.step_time - self.t_ds
        half = 0.5 * self.step_length
        reach = robot.leg_reach - LANDING_REACH_MARGIN
        self.hip_height = min(MAX_HIP_HEIGHT, robot.ankle_height + np.sqrt(max(reach**2 - half**2, 0.0)))
        self.hip_x_at_landing = half  # old labels: midway between the feet
        self.landing_foot_angle = 0.0 if gait == 1 else LANDING_TOE_UP
        q_land, _, _ = landing_configuration(robot, gait, self.step_length, self.hip_x_at_landing,
                                             self.hip_height, 0.0, self.landing_foot_angle)
        self.landing_q = q_land
        self.start_q, _ = relabel(robot, q_land, np.zeros(9))
        self.toe2 = point_position(robot, self.start_q, "toe2")
        self.push_off_angle = self._push_off_angle()
        self.toe_off_ankle2 = self.toe2 - _rot(self.push_off_angle, (robot.toe_ahead_of_ankle,
                                                                      -robot.ankle_height))

    def hip(self, t: float) -> np.ndarray:
        return np.array([self.start_q[X] + self.speed * t, self.hip_height])

    def _push_off_angle(self) -> float:
        hip = self.hip(self.t_ds)
        angles = np.linspace(0.0, -MAX_ROLL, 501)
        ankles = self.toe2 - _rot(angles, (self.robot.toe_ahead_of_ankle, -self.robot.ankle_height))
        dist = np.linalg.norm(ankles - hip, axis=-1)
        ok = dist <= self.robot.leg_reach - PUSH_OFF_REACH
        return float(angles[np.argmax(ok)]) if ok.any() else -MAX_ROLL

    def q(self, t: float) -> np.ndarray:
        """Full configuration at time t of the step (0 = just after the landing)."""
        r = self.robot
        q = np.zeros(9)
        hip = self.hip(t)
        q[X], q[Y] = hip
        if t <= self.t_ds:
            s = t / self.t_ds
            blend = 0.5 - 0.5 * np.cos(np.pi * s)
            q[QF1] = self.landing_foot_angle * (1 - blend)
            q[QF2] = self.push_off_angle * blend
            ankle2 = self.toe2 - _rot(q[QF2], (r.toe_ahead_of_ankle, -r.ankle_height))
        else:
            s = (t - self.t_ds) / self.t_ss
            blend = s * s * (3 - 2 * s)
            q[QF2] = self.push_off_angle * (1 - blend) + self.landing_foot_angle * blend
            land = self.landing_ankle2()
            ankle2 = self.toe_off_ankle2 + (land - self.toe_off_ankle2) * blend
            ankle2 = ankle2 + np.array([0.0, SWING_CLEARANCE * np.sin(np.pi * s)])
        heel1 = np.array([-r.heel_behind_ankle, 0.0])
        ankle1 = heel1 - _rot(q[QF1], (-r.heel_behind_ankle, -r.ankle_height))
        q[Q2], q[Q1], _ = solve_leg(r, hip, ankle1)
        q[Q3], q[Q4], _ = solve_leg(r, hip, ankle2)
        return q

    def landing_ankle2(self) -> np.ndarray:
        """Swing ankle at the next landing, in this step's frame."""
        r = self.robot
        if self.gait == 1:
            return np.array([self.step_length, r.ankle_height])
        heel = np.array([self.step_length - r.heel_behind_ankle, 0.0])
        return heel - _rot(self.landing_foot_angle, (-r.heel_behind_ankle, -r.ankle_height))

    def rates(self, t: float, side: int) -> np.ndarray:
        """One-sided difference of q at t: side -1 backward, +1 forward."""
        h = FD_TIME * side
        return (self.q(t + h) - self.q(t)) / h


def nominal_parameters(robot: RobotParameters, layout: GaitLayout, speed: float, **walk_options) -> np.ndarray:
    """P that interpolates the nominal walk at the layout's knots."""
    walk = NominalWalk(robot, layout.gait, speed, **walk_options)
    ds_ind = list(DOUBLE_SUPPORT[layout.gait].independent)
    ss_ind = list(SINGLE_SUPPORT.independent)
    q_ds_end = walk.q(walk.t_ds)
    ds_knot_times = [walk.t_ds * k / (layout.n_ds - 1) for k in range(1, layout.n_ds - 1)]
    ss_knot_times = [walk.t_ds + walk.t_ss * k / (layout.n_ss - 1) for k in range(1, layout.n_ss - 1)]
    blocks = {
        "step_length": [walk.step_length],
        "ds_fraction": [walk.t_ds / walk.step_time],
        "landing_hip": [walk.hip_x_at_landing, walk.hip_height],
        "landing_trunk": [0.0],
        "ds_end_config": q_ds_end[[QF2, Q1, Q2, 6]],
        "ds_end_rates": walk.rates(walk.t_ds, -1)[ds_ind],
        "ds_knots": np.concatenate([walk.q(t)[ds_ind] for t in ds_knot_times]) if ds_knot_times else [],
        "ss_knots": np.concatenate([walk.q(t)[ss_ind] for t in ss_knot_times]) if ss_knot_times else [],
        "ss_end_rates": walk.rates(walk.step_time, -1)[ss_ind],
    }
    if layout.gait == 2:
        blocks["landing_swing_foot"] = [walk.landing_foot_angle]
    present = {b.name for b in layout.blocks}
    return layout.pack({k: np.asarray(v, dtype=float) for k, v in blocks.items() if k in present})
