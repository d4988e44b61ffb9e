"""From a decision vector P to the whole step: q, qd, qdd at every sample, and the impacts.

The data flow, for P of shape (..., n_params) (every leading axis is carried through, which is how
the solver evaluates all finite-difference perturbations in one call):

1. landing configuration (labels before the swap) from ``step_length``, ``landing_hip``,
   ``landing_trunk`` (and ``landing_swing_foot`` for gait 2), by inverse kinematics of both legs;
   pre-impact rates from ``ss_end_rates`` through the stance foot's constraint;
2. relabel (Eq. 7) and the landing impact (Eq. 4 for gait 1, Eq. 5 for gait 2) -> the state just
   after the landing, the start of double support;
3. double support: splines of its independent coordinates from that state to ``ds_end_config`` /
   ``ds_end_rates`` through ``ds_knots``; closed-chain completion (``optimise.phases``);
4. gait 2 only: the forefoot impact (Eq. 6) at the end of double support;
5. single support: splines from the end of double support to the landing configuration /
   ``ss_end_rates`` through ``ss_knots``.

Sample grids are normalised times in [0, 1] within each phase, both ends included.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .impact import ImpactKind, ImpactResult, impact, relabel
from .kinematics import point_position
from .layout import GaitLayout
from .parameters import RobotParameters
from .phases import DOUBLE_SUPPORT, SINGLE_SUPPORT, PhaseMotion, complete_rates, landing_configuration, phase_motion
from .splines import spline_basis_normalised


@dataclass(frozen=True)
class StepTrajectory:
    """One step of a gait. Leading axes (...) are those of P.

    step_length, step_time, t_ds, t_ss: (...). ds, ss: PhaseMotion with N_ds, N_ss samples.
    times_ds, times_ss: (..., N) absolute times from the start of the step (after the landing).
    landing_q, landing_dq_minus: (..., 9) at the landing, labels before the swap.
    start_q: (..., 9) the relabelled landing configuration (= ds.q[..., 0, :]).
    landing: ImpactResult in the new labels (its dq_plus is ds.dq[..., 0, :]).
    forefoot: ImpactResult at the end of double support (gait 2), else None.
    landing_reach: (..., 2) reach margins of legs 1 and 2 at the landing configuration.
    """

    gait: int
    speed: float
    step_length: np.ndarray
    step_time: np.ndarray
    t_ds: np.ndarray
    t_ss: np.ndarray
    times_ds: np.ndarray
    times_ss: np.ndarray
    ds: PhaseMotion
    ss: PhaseMotion
    landing_q: np.ndarray
    landing_dq_minus: np.ndarray
    start_q: np.ndarray
    landing: ImpactResult
    forefoot: ImpactResult | None
    landing_reach: np.ndarray


def _spline_samples(n_knots: int, s: np.ndarray, knots, slopes, duration):
    """Values, rates, accelerations (..., N, m) of clamped splines with per-batch durations.

    knots: (..., n_knots, m) values at the knots; slopes: (..., 2, m) start and end rates;
    duration: (...). The normalised basis is built once for duration 1; a duration T rescales
    slope columns by T and time derivatives by 1/T (optimise.splines module docstring).
    """
    basis = spline_basis_normalised(n_knots, 1.0, s)
    t = np.asarray(duration)[..., None, None]
    n = n_knots

    def apply(mat, y, yd):
        return mat[:, :n] @ y, mat[:, n:] @ yd   # (N, k) @ (..., k, m) -> (..., N, m)

    v_y, v_d = apply(basis.value, knots, slopes)
    r_y, r_d = apply(basis.rate, knots, slopes)
    a_y, a_d = apply(basis.accel, knots, slopes)
    return v_y + t * v_d, r_y / t + r_d, a_y / t**2 + a_d / t


def build_trajectory(robot: RobotParameters, layout: GaitLayout, params, speed: float,
                     s_ds: np.ndarray, s_ss: np.ndarray) -> StepTrajectory:
    """Evaluate the step that P describes at the normalised sample times s_ds and s_ss."""
    gait = layout.gait
    blocks = layout.unpack(params)
    lead = blocks["step_length"].shape[:-1]
    step_length = blocks["step_length"][..., 0]
    step_time = step_length / speed
    t_ds = blocks["ds_fraction"][..., 0] * step_time
    t_ss = step_time - t_ds
    ds_phase, ss_phase = DOUBLE_SUPPORT[gait], SINGLE_SUPPORT
    ss_ind, ds_ind = list(ss_phase.independent), list(ds_phase.independent)

    # 1. Landing configuration and pre-impact rates (old labels).
    swing = blocks["landing_swing_foot"][..., 0] if gait == 2 else None
    landing_q, reach1, reach2 = landing_configuration(
        robot, gait, step_length, blocks["landing_hip"][..., 0], blocks["landing_hip"][..., 1],
        blocks["landing_trunk"][..., 0], swing)
    landing_dq = complete_rates(robot, ss_phase, landing_q[..., None, :],
                                blocks["ss_end_rates"][..., None, :])[..., 0, :]

    # 2. Relabel and landing impact.
    start_q, dq_minus_new = relabel(robot, landing_q, landing_dq)
    landing = impact(robot, start_q, dq_minus_new, ImpactKind.FLAT if gait == 1 else ImpactKind.HEEL)
    toe2 = point_position(robot, start_q, "toe2")

    # 3. Double support.
    ds_end = blocks["ds_end_config"]
    if gait == 2:  # the front foot is flat when its toe strikes: qf1 = 0 at the end of DS
        ds_end = np.concatenate([np.zeros(lead + (1,)), ds_end], -1)
    n_ds_inner = layout.n_ds - 2
    ds_inner = blocks["ds_knots"].reshape(lead + (n_ds_inner, len(ds_ind))) if n_ds_inner else \
        np.zeros(lead + (0, len(ds_ind)))
    ds_knots = np.concatenate([start_q[..., None, ds_ind], ds_inner, ds_end[..., None, :]], -2)
    ds_slopes = np.stack([landing.dq_plus[..., ds_ind], blocks["ds_end_rates"]], -2)
    theta, dtheta, ddtheta = _spline_samples(layout.n_ds, s_ds, ds_knots, ds_slopes, t_ds)
    ds = phase_motion(robot, ds_phase, theta, dtheta, ddtheta, toe2)

    # 4. Forefoot impact (gait 2).
    ds_end_q, ds_end_dq = ds.q[..., -1, :], ds.dq[..., -1, :]
    forefoot = None
    if gait == 2:
        forefoot = impact(robot, ds_end_q, ds_end_dq, ImpactKind.FOREFOOT)
        ds_end_dq = forefoot.dq_plus

    # 5. Single support.
    n_ss_inner = layout.n_ss - 2
    ss_inner = blocks["ss_knots"].reshape(lead + (n_ss_inner, 6)) if n_ss_inner else \
        np.zeros(lead + (0, 6))
    ss_knots = np.concatenate([ds_end_q[..., None, ss_ind], ss_inner, landing_q[..., None, ss_ind]], -2)
    ss_slopes = np.stack([ds_end_dq[..., ss_ind], blocks["ss_end_rates"]], -2)
    theta, dtheta, ddtheta = _spline_samples(layout.n_ss, s_ss, ss_knots, ss_slopes, t_ss)
    ss = phase_motion(robot, ss_phase, theta, dtheta, ddtheta)

    return StepTrajectory(
        gait=gait, speed=speed, step_length=step_length, step_time=step_time, t_ds=t_ds, t_ss=t_ss,
        times_ds=np.asarray(s_ds) * t_ds[..., None],
        times_ss=t_ds[..., None] + np.asarray(s_ss) * t_ss[..., None],
        ds=ds, ss=ss, landing_q=landing_q, landing_dq_minus=landing_dq, start_q=start_q,
        landing=landing, forefoot=forefoot, landing_reach=np.stack([reach1, reach2], -1))



def reknot(robot: RobotParameters, layout: GaitLayout, params, speed: float,
           to: GaitLayout) -> np.ndarray:
    """P of the step that ``params`` describes on ``layout``, on the knots of ``to`` (same gait).

    Every block but the interior knots is the same quantity on either layout (the landing, the
    end of double support, the end rates); the interior knots of ``to`` are the step's
    independent coordinates sampled at their times, so the new splines pass through the old
    trajectory there and keep its ends and end slopes. Between knots they differ by the
    interpolation error only (nothing is lost going to more knots but that error; going to fewer,
    the detail between the new knots). ``params``: (n_params of ``layout``,); returns
    (n_params of ``to``,).
    """
    if to.gait != layout.gait:
        raise ValueError(f"cannot move a gait {layout.gait} P onto a gait {to.gait} layout")
    step = build_trajectory(robot, layout, params, speed,
                            np.linspace(0.0, 1.0, to.n_ds), np.linspace(0.0, 1.0, to.n_ss))
    blocks = {name: np.asarray(value) for name, value in layout.unpack(params).items()}
    blocks["ds_knots"] = step.ds.q[1:-1][:, list(DOUBLE_SUPPORT[layout.gait].independent)].ravel()
    blocks["ss_knots"] = step.ss.q[1:-1][:, list(SINGLE_SUPPORT.independent)].ravel()
    return to.pack({b.name: blocks[b.name] for b in to.blocks})
