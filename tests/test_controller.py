"""The walking controller: the event clock restarts each step at the sensed touchdown, the
plan clock does not, and the double-support gains schedule the rear leg."""

import numpy as np
import pytest

from validate.controller import (EVENT_BLEND, IMPACT_WINDOW, LEG_JOINTS, REAR_COMPLIANCE,
                                 check_clock, event_correction, phase_gains)
from validate.mujoco_model import CONTACT_GEOMS
from validate.reference import ACTUATOR_QPOS
from validate.gaitfile import load_gait_file
from validate.replay import ReplayOptions, replay
from validate.servo import DEFAULT_KD, DEFAULT_KP


def test_phase_gains_soften_only_the_rear_knee_and_hip_in_double_support():
    kp, kd = np.array(DEFAULT_KP), np.array(DEFAULT_KD)
    factor = 0.3
    for leg in (1, 2):
        p, d = phase_gains(kp, kd, double_support=False, stance_leg=leg, rear_compliance=factor)
        assert np.array_equal(p, kp) and np.array_equal(d, kd)
        p, d = phase_gains(kp, kd, double_support=True, stance_leg=leg, rear_compliance=factor)
        ankle, knee, hip = LEG_JOINTS[3 - leg]
        soft = [knee, hip]
        assert np.allclose(p[soft], kp[soft] * factor)
        assert np.allclose(d[soft], kd[soft] * factor)
        rest = [j for j in range(6) if j not in soft]
        assert np.array_equal(p[rest], kp[rest]) and np.array_equal(d[rest], kd[rest])
    # The default leaves every phase at the base gains.
    p, d = phase_gains(kp, kd, double_support=True, stance_leg=1)
    assert REAR_COMPLIANCE == 1.0 and np.array_equal(p, kp) and np.array_equal(d, kd)


def test_unknown_clock_is_refused():
    with pytest.raises(ValueError, match="clock must be one of event, plan"):
        check_clock("wall")
    with pytest.raises(ValueError, match="clock must be one of"):
        ReplayOptions(clock="wall")


def test_event_clock_restarts_each_step_at_the_sensed_touchdown(robust_gait1_path):
    plan = load_gait_file(robust_gait1_path)
    trace = replay(plan, ReplayOptions(steps=4))
    starts = trace.step_start
    assert starts.shape == (5,)
    for k in range(1, 5):
        i = int(round(starts[k] / trace.timestep))
        # The reference's step index changes exactly there, and restarts at tau = 0.
        assert trace.ref.step[i] == k and trace.ref.step[i - 1] == k - 1
        assert trace.ref.tau[i] == pytest.approx(0.0)
        # ... shortly after the swing sole took load (the controller's 5 %-of-weight switch).
        swing = 1 if k % 2 == 0 else 0  # MuJoCo foot index of step k-1's swing leg
        loaded = trace.foot_force[:i + 1, swing, 2] > 0.05 * trace.weight
        assert loaded[i - 2: i + 1].any()
        # Each step is near the plan's duration, not exactly it.
        assert abs(starts[k] - starts[k - 1] - plan.step_time) < 0.03
    plan_clock = replay(plan, ReplayOptions(steps=4, clock="plan"))
    np.testing.assert_allclose(plan_clock.step_start, np.arange(5) * plan.step_time)


def test_single_support_reference_starts_where_the_clock_says(robust_gait1_path):
    plan = load_gait_file(robust_gait1_path)
    trace = replay(plan, ReplayOptions(steps=2))
    for k in range(2):
        i = int(round(trace.ss_start[k] / trace.timestep))
        assert trace.ref.ds[i - 1] and not trace.ref.ds[i]
        assert trace.ref.tau[i] == pytest.approx(plan.t_ds)


def test_event_correction_starts_at_the_error_and_returns_smoothly_to_the_plan():
    error = np.array([0.01, -0.02, 0.005, 0.0, 0.03, -0.001])
    tau_event, blend = 0.03, 0.1
    tau = tau_event + np.linspace(-0.01, 0.15, 1601)
    shift, rate = event_correction(tau, tau_event, error, blend=blend)
    assert shift.shape == rate.shape == (tau.size, 6)
    at = np.argmin(abs(tau - tau_event))
    np.testing.assert_allclose(shift[at], error, rtol=1e-12)
    np.testing.assert_allclose(rate[at], 0.0, atol=1e-12)
    done = tau >= tau_event + blend
    assert done.any() and np.all(shift[done] == 0) and np.all(rate[done] == 0)
    # The rate is the shift's time derivative (central differences, away from the kinks).
    h = tau[1] - tau[0]
    inside = slice(at + 1, int(np.argmax(done)) - 1)
    fd = (shift[2:] - shift[:-2]) / (2 * h)
    np.testing.assert_allclose(rate[inside], fd[inside.start - 1: inside.stop - 1], atol=1e-6)
    # Monotone: the shift never overshoots the plan.
    frac = shift[at:, 1] / error[1]
    assert np.all(np.diff(frac) <= 1e-12) and frac.min() >= 0
    zero, zero_rate = event_correction(tau, tau_event, error, blend=0.0)
    assert not zero.any() and not zero_rate.any()


def _angle_feedback_at_step_starts(trace, kp, kd):
    """Kp (q_ref + shift - q) at the first sample of each step after the first, (steps - 1, 6):
    what the controls sent ask of the angles, less Kp times the angles measured there."""
    out = []
    for k in range(1, trace.steps):
        i = int(round(trace.step_start[k] / trace.timestep))
        # (at a touchdown, inside the impact window, the controls carry no damping term)
        angle_part = trace.ctrl[i] - trace.feedforward[i]
        out.append(angle_part - kp * trace.qpos[i, ACTUATOR_QPOS])
    return np.array(out)


def test_the_event_correction_removes_the_angle_error_at_each_touchdown(robust_gait1_path):
    plan = load_gait_file(robust_gait1_path)
    kp, kd = ReplayOptions().gains()
    assert EVENT_BLEND == 0.0  # off by default (measured); the option is what is tested here
    corrected = _angle_feedback_at_step_starts(replay(plan, ReplayOptions(steps=4, event_blend=0.1)),
                                               kp, kd)
    jumped = _angle_feedback_at_step_starts(replay(plan, ReplayOptions(steps=4)), kp, kd)
    # With the correction the angle feedback starts from nothing; without it, from the
    # reference's jump to the plan's start (several N*m).
    assert np.abs(corrected).max() < 1e-6
    assert np.abs(jumped).max() > 1.0


def _torque_law(trace, kp, kd):
    """The applied torques (n, 6) the PD + feedforward law gives with and without its damping
    term, from the trace's own states and reference (the servo's clamp included)."""
    q, qd = trace.qpos[:, ACTUATOR_QPOS], trace.qvel[:, ACTUATOR_QPOS]
    lim = trace.torque_limit
    angle = trace.feedforward + kp * (trace.ref.joint_q - q)
    return (np.clip(angle + kd * (trace.ref.joint_qd - qd), -lim, lim),
            np.clip(angle, -lim, lim))


def _impact_samples(trace, gait, n_window):
    """(n,) bool: the n_window samples from each impact as the reference has it: each new
    step's first sample after the first step (its landing), and for gait 2 each single
    support's first sample (the forefoot impact)."""
    step, ds = trace.ref.step, trace.ref.ds
    starts = list(np.flatnonzero(np.diff(step) != 0) + 1)
    if gait == 2:
        starts += list(np.flatnonzero(ds[:-1] & ~ds[1:]) + 1)
    mask = np.zeros(trace.t.size, dtype=bool)
    for i in starts:
        mask[i:i + n_window] = True
    return mask


@pytest.mark.parametrize("clock", ["event", "plan"])
def test_no_velocity_feedback_in_the_impact_window_and_damping_everywhere_else(
        walkable_gait1_path, robust_gait2_path, clock):
    kp, kd = ReplayOptions().gains()
    n_window = int(round(IMPACT_WINDOW / 0.001))
    assert n_window >= 1
    for path in (walkable_gait1_path, robust_gait2_path):
        plan = load_gait_file(path)
        trace = replay(plan, ReplayOptions(steps=3, clock=clock))
        assert trace.timestep == 0.001
        damped, undamped = _torque_law(trace, kp, kd)
        window = _impact_samples(trace, plan.gait, n_window)
        assert window.sum() == n_window * (3 if plan.gait == 1 else 6)
        np.testing.assert_allclose(trace.torque[window], undamped[window], atol=1e-9)
        np.testing.assert_allclose(trace.torque[~window], damped[~window], atol=1e-9)
        # ... and the window matters: the damping term is large just after a touchdown.
        assert np.abs(damped[window] - undamped[window]).max() > 1.0


def test_the_impact_window_is_one_time_constant_of_the_models_contact():
    from validate.replay import load_replay_model
    model = load_replay_model()
    floor = model.geom(CONTACT_GEOMS[0]).id
    assert IMPACT_WINDOW == pytest.approx(model.geom_solref[floor][0])


def test_an_impact_window_of_zero_damps_throughout(walkable_gait1_path):
    plan = load_gait_file(walkable_gait1_path)
    kp, kd = ReplayOptions().gains()
    trace = replay(plan, ReplayOptions(steps=2, impact_window=0.0))
    damped, _ = _torque_law(trace, kp, kd)
    np.testing.assert_allclose(trace.torque, damped, atol=1e-9)


def test_a_negative_impact_window_is_refused():
    with pytest.raises(ValueError, match="impact window must be a non-negative time, got -0.001"):
        ReplayOptions(impact_window=-0.001)
