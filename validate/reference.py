"""The plan of one step, repeated over N steps, evaluated at any time in MuJoCo's coordinates.

A gait file holds one step in the step's own labels (foot 1 = stance/front foot). Step k of a
replay (t in [k T, (k+1) T), T = step_time) reuses it with

- time offset k T, forward offset k * step_length (x is measured from the stance foot's stance
  origin, which advances one step length per step);
- the legs swapped on odd steps: MuJoCo's leg 1 is the paper's foot 1 on even steps and its
  foot 2 on odd steps (``gaitspec.SWAP_COORDINATES``: qf1<->qf2, q1<->q4, q2<->q3; the torques
  [ankle1, knee1, hip1, hip2, knee2, ankle2] reverse their order).

Interpolation is per phase (DS samples for tau < t_ds, SS samples from t_ds on), because the
boundary time appears twice and the torques, accelerations and contact forces jump there.
Positions use cubic Hermite interpolation on (q, dq), rates on (dq, ddq) - both C1 and exact at
the samples - and torques and ground reactions are linear.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

import gaitspec

from .coordinates import ACTUATOR_QPOS, MUJOCO_JOINTS, absolute_to_mujoco
from .gaitfile import GaitPlan

#: Relabelling permutation of the paper's coordinates and of the torque order (gaitspec).
SWAP_COORDINATES = np.array(gaitspec.SWAP_COORDINATES)
SWAP_JOINTS = np.array(gaitspec.SWAP_JOINTS)
#: Index in MuJoCo's qpos of the trunk's x.
ROOT_X = MUJOCO_JOINTS.index("root_x")
CONTACT_CODES = {"none": 0, "heel": 1, "toe": 2, "flat": 3}
#: A time that rounding puts a hair before a step boundary still belongs to the new step.
BOUNDARY_EPS = 1e-9  # s


@dataclass(frozen=True)
class Reference:
    """The planned trajectory at times ``t`` (m,), in MuJoCo's leg labels.

    qpos, qvel (m, 9)          MuJoCo coordinates (x already advanced by k * step_length)
    q_abs, dq_abs (m, 9)       paper order and absolute angles, but in MuJoCo's leg labels
    joint_q, joint_qd (m, 6)   the actuated joints' planned relative angles / rates, actuator order
    torque (m, 6)              planned torques, actuator order, N*m
    grf (m, 2, 3)              planned [r_x, r_y, M] on MuJoCo's foot 1 and foot 2
    contact (m, 2)             planned contact of MuJoCo's foot 1, 2 (CONTACT_CODES)
    step (m,)                  step index k; tau (m,) time within the step; ds (m,) in DS
    """

    t: np.ndarray
    qpos: np.ndarray
    qvel: np.ndarray
    q_abs: np.ndarray
    dq_abs: np.ndarray
    joint_q: np.ndarray
    joint_qd: np.ndarray
    torque: np.ndarray
    grf: np.ndarray
    contact: np.ndarray
    step: np.ndarray
    tau: np.ndarray
    ds: np.ndarray


def _hermite(t, t0, t1, y0, y1, d0, d1):
    """Cubic Hermite between (t0, y0, d0) and (t1, y1, d1); arrays broadcast as (m, k)."""
    h = (t1 - t0)[:, None]
    s = ((t - t0) / (t1 - t0))[:, None]
    h00 = 2 * s**3 - 3 * s**2 + 1
    h10 = s**3 - 2 * s**2 + s
    h01 = -2 * s**3 + 3 * s**2
    h11 = s**3 - s**2
    return h00 * y0 + h10 * h * d0 + h01 * y1 + h11 * h * d1


def _segment_index(times: np.ndarray, tau: np.ndarray) -> np.ndarray:
    """For each tau, the index i of the interval [times[i], times[i+1]] holding it (clipped)."""
    return np.clip(np.searchsorted(times, tau, side="right") - 1, 0, len(times) - 2)


def _phase_eval(plan: GaitPlan, sl: slice, tau: np.ndarray) -> dict:
    """Interpolate the samples of one phase block at tau (m,).

    A tau past the block's last sample (a phase the replay's event clock holds open until its
    closing event is sensed) continues the last sample at its rate: positions advance linearly,
    rates, torques and reactions hold. A tau before the first sample holds the first.
    """
    t = plan.t[sl]
    i = _segment_index(t, tau)
    t0, t1 = t[i], t[i + 1]
    tt = np.clip(tau, t[0], t[-1])
    q, dq, ddq = plan.q[sl], plan.dq[sl], plan.ddq[sl]
    w = ((tt - t0) / (t1 - t0))[:, None]
    lin = lambda a: (1 - w) * a[i] + w * a[i + 1]  # noqa: E731 - local shorthand
    c1 = np.array([CONTACT_CODES[c] for c in plan.contact1[sl]])
    c2 = np.array([CONTACT_CODES[c] for c in plan.contact2[sl]])
    nearest = np.where(w[:, 0] < 0.5, i, i + 1)  # labels are piecewise constant within a phase
    beyond = np.maximum(tau - t[-1], 0.0)[:, None]
    return {
        "q": _hermite(tt, t0, t1, q[i], q[i + 1], dq[i], dq[i + 1]) + beyond * dq[-1],
        "dq": _hermite(tt, t0, t1, dq[i], dq[i + 1], ddq[i], ddq[i + 1]),
        "torque": lin(plan.torque[sl]),
        "grf1": lin(plan.grf1[sl]),
        "grf2": lin(plan.grf2[sl]),
        "c1": c1[nearest],
        "c2": c2[nearest],
    }


def step_and_phase_time(plan: GaitPlan, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Step index k (m,) and time within the step tau (m,) for replay times t (m,)."""
    t = np.asarray(t, dtype=float)
    k = np.floor((t + BOUNDARY_EPS) / plan.step_time).astype(int)
    return k, np.maximum(t - k * plan.step_time, 0.0)


def reference(plan: GaitPlan, t, *, step=None, tau=None, ds=None) -> Reference:
    """The plan at replay times ``t`` (m,), s from the start of the first step.

    By default on the plan's clock: step k covers [k T, (k+1) T) and tau = t - k T. A replay on
    another clock gives, per sample, the step index ``step`` (m,), the time within the step as
    the plan counts it ``tau`` (m,; DS for tau in [0, t_ds], SS from t_ds) and the phase ``ds``
    (m,) bool; a phase may then run past its planned end (see ``_phase_eval``).
    """
    t = np.atleast_1d(np.asarray(t, dtype=float))
    if step is None:
        k, tau = step_and_phase_time(plan, t)
        ds = tau < plan.t_ds
    else:
        k = np.asarray(step, dtype=int)
        tau = np.asarray(tau, dtype=float)
        ds = np.asarray(ds, dtype=bool)
    return place(plan, t, k, step_samples(plan, tau, ds=ds, odd=(k % 2) == 1))


@dataclass(frozen=True)
class StepSamples:
    """The plan at times ``tau`` (m,) within steps, in MuJoCo's leg labels, before the steps
    are placed one after another (``place``): x from each step's own origin.

    tau (m,), ds (m,) bool; q_abs, dq_abs (m, 9); torque (m, 6); grf (m, 2, 3); contact (m, 2):
    as in ``Reference``; qpos, qvel (m, 9): q_abs, dq_abs in MuJoCo's coordinates. A step's
    samples depend on the step only through its parity, so a replay evaluates them once per
    parity and phase and places them on every step.
    """

    tau: np.ndarray
    ds: np.ndarray
    q_abs: np.ndarray
    dq_abs: np.ndarray
    torque: np.ndarray
    grf: np.ndarray
    contact: np.ndarray
    qpos: np.ndarray
    qvel: np.ndarray

    def take(self, samples: slice) -> "StepSamples":
        """The ``samples`` (a slice) of these."""
        return StepSamples(*(getattr(self, f.name)[samples] for f in fields(self)))

    @staticmethod
    def concatenate(parts, counts=None) -> "StepSamples":
        """The samples of ``parts`` one after another (with ``counts``: the first
        ``counts[i]`` of part i)."""
        ends = [None] * len(parts) if counts is None else counts
        return StepSamples(*(np.concatenate([getattr(p, f.name)[:m] for p, m in zip(parts, ends, strict=True)])
                             for f in fields(StepSamples)))


def step_samples(plan: GaitPlan, tau, *, ds, odd) -> StepSamples:
    """The plan at times ``tau`` (m,) within a step, in phase ``ds`` (m,) bool, of steps of
    parity ``odd`` (m,) bool (odd steps swap the legs, ``SWAP_COORDINATES``)."""
    tau = np.asarray(tau, dtype=float)
    ds = np.asarray(ds, dtype=bool)
    odd = np.broadcast_to(np.asarray(odd, dtype=bool), tau.shape)
    m = tau.shape[0]
    out = {"q": np.empty((m, 9)), "dq": np.empty((m, 9)), "torque": np.empty((m, 6)),
           "grf1": np.empty((m, 3)), "grf2": np.empty((m, 3)), "c1": np.empty(m, int),
           "c2": np.empty(m, int)}
    for mask, sl in ((ds, plan.ds_slice), (~ds, plan.ss_slice)):
        if np.any(mask):
            part = _phase_eval(plan, sl, tau[mask])
            for key, value in part.items():
                out[key][mask] = value

    q, dq, torque = out["q"], out["dq"], out["torque"]
    q[odd] = q[odd][:, SWAP_COORDINATES]
    dq[odd] = dq[odd][:, SWAP_COORDINATES]
    torque[odd] = torque[odd][:, SWAP_JOINTS]
    grf = np.stack([out["grf1"], out["grf2"]], axis=1)
    contact = np.stack([out["c1"], out["c2"]], axis=1)
    grf[odd] = grf[odd][:, ::-1]
    contact[odd] = contact[odd][:, ::-1]
    return StepSamples(tau=tau, ds=ds, q_abs=q, dq_abs=dq, torque=torque, grf=grf,
                       contact=contact, qpos=absolute_to_mujoco(q), qvel=absolute_to_mujoco(dq))


def place(plan: GaitPlan, t, step, samples: StepSamples) -> Reference:
    """``samples`` on the steps ``step`` (m,) at replay times ``t`` (m,): x advanced by k step
    lengths on step k, and MuJoCo's coordinates. ``samples`` must be of each step's parity."""
    k = np.asarray(step, dtype=int)
    q = samples.q_abs.copy()
    q[:, gaitspec.X] += k * plan.step_length
    # MuJoCo's x is the paper's x alone (``coordinates``), so the step's advance moves it only.
    qpos = samples.qpos.copy()
    qpos[:, ROOT_X] = q[:, gaitspec.X]
    return Reference(t=np.asarray(t, dtype=float), qpos=qpos, qvel=samples.qvel, q_abs=q,
                     dq_abs=samples.dq_abs, joint_q=qpos[:, ACTUATOR_QPOS],
                     joint_qd=samples.qvel[:, ACTUATOR_QPOS], torque=samples.torque,
                     grf=samples.grf, contact=samples.contact, step=k, tau=samples.tau,
                     ds=samples.ds)


def stance_leg(step: np.ndarray | int) -> np.ndarray | int:
    """MuJoCo leg (1 or 2) that is the paper's foot 1 (stance / front foot) in step k: an int
    for an int step (the replay asks it per phase), an array for an array."""
    if isinstance(step, (int, np.integer)):
        return 1 if step % 2 == 0 else 2
    return np.where(np.asarray(step) % 2 == 0, 1, 2)
