"""The walking controller: the event clock restarts each step at the sensed touchdown, the
plan clock does not, and the double-support gains schedule the rear leg."""

import numpy as np
import pytest

from validate.controller import (EVENT_BLEND, IMPACT_WINDOW, LEG_JOINTS, REAR_COMPLIANCE,
                                 SWING_ANKLE_GAINS, check_clock, event_correction, phase_gains)
from validate.mujoco_model import CONTACT_GEOMS
from validate.reference import ACTUATOR_QPOS
from validate.gaitfile import load_gait_file
from validate.replay import ReplayOptions, replay
from validate.checks import stays_up, validate_trace
from validate.model_errors import DELAY_RANGE, ERROR_FAMILIES, ModelError
from validate.pipeline import ensemble_by_family
from validate.replay import load_replay_model
from validate.servo import (DEFAULT_KD, DEFAULT_KP, DELAY_BUDGET, FOOT_PITCH_INERTIA,
                            SWING_ANKLE_DAMPING_RATIO, SWING_ANKLE_KD, SWING_ANKLE_KP)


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
    assert SWING_ANKLE_GAINS is False and ReplayOptions().swing_ankle is False


def test_single_support_gives_only_the_swing_ankle_its_own_gains():
    kp, kd = np.array(DEFAULT_KP), np.array(DEFAULT_KD)
    for stance, swing_ankle in ((1, 5), (2, 0)):  # actuator order [ankle1, ..., ankle2]
        p, d = phase_gains(kp, kd, double_support=False, stance_leg=stance, swing_ankle=True)
        assert (p[swing_ankle], d[swing_ankle]) == (SWING_ANKLE_KP, SWING_ANKLE_KD)
        rest = [j for j in range(6) if j != swing_ankle]
        assert np.array_equal(p[rest], kp[rest]) and np.array_equal(d[rest], kd[rest])
        # Double support keeps both ankles at the base gains.
        p, d = phase_gains(kp, kd, double_support=True, stance_leg=stance, swing_ankle=True)
        assert np.array_equal(p, kp) and np.array_equal(d, kd)


def test_swing_ankle_gains_keep_half_their_damping_through_the_delay_budget():
    # A servo I s^2 + Kd s + Kp of natural frequency w and damping ratio zeta, written out.
    w = np.sqrt(SWING_ANKLE_KP / FOOT_PITCH_INERTIA)
    zeta = SWING_ANKLE_KD / (2 * np.sqrt(SWING_ANKLE_KP * FOOT_PITCH_INERTIA))
    assert zeta == pytest.approx(SWING_ANKLE_DAMPING_RATIO)
    assert w * DELAY_BUDGET == pytest.approx(SWING_ANKLE_DAMPING_RATIO)
    # The delay's first-order damping loss Kp d (model_errors) is half the damping.
    assert SWING_ANKLE_KP * DELAY_BUDGET == pytest.approx(SWING_ANKLE_KD / 2)
    # Hips and knees meet the same budget at their base gains; the base ankle servo does not.
    kp, kd = np.array(DEFAULT_KP), np.array(DEFAULT_KD)
    assert np.all(kp[1:5] * DELAY_BUDGET <= kd[1:5] / 2)
    assert kp[0] * DELAY_BUDGET > kd[0]
    # The budget covers the delays the robustness ensemble draws.
    assert DELAY_BUDGET >= DELAY_RANGE[1]


def test_foot_pitch_inertia_is_the_model_foot_about_its_ankle():
    model = load_replay_model()
    for foot in ("foot1", "foot2"):
        body = model.body(foot).id
        joint = [j for j in range(model.njnt) if model.jnt_bodyid[j] == body][0]
        r = model.body_ipos[body] - model.jnt_pos[joint]
        # Pitch is about y: parallel-axis theorem over the x-z offset.
        inertia = model.body_inertia[body][1] + model.body_mass[body] * (r[0] ** 2 + r[2] ** 2)
        assert inertia == pytest.approx(FOOT_PITCH_INERTIA, rel=0.02)


def test_swing_ankle_gains_keep_a_delayed_robot_up(walkable_gait1_path):
    # The ensemble's longest delay, 3 ms, on the nominal robot: with the base gains at the swing
    # ankle its servo loses its damping and the robot falls; with the swing ankle's it stays up.
    plan = load_gait_file(walkable_gait1_path)
    delayed = ModelError(delay=DELAY_RANGE[1])
    up = validate_trace(plan, replay(plan, ReplayOptions(steps=6, swing_ankle=True),
                                     error=delayed))
    base = validate_trace(plan, replay(plan, ReplayOptions(steps=6), error=delayed))
    assert stays_up(up) and not stays_up(base)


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
    base_kp, base_kd = ReplayOptions().gains()
    n_window = int(round(IMPACT_WINDOW / 0.001))
    assert n_window >= 1
    for path in (walkable_gait1_path, robust_gait2_path):
        plan = load_gait_file(path)
        trace = replay(plan, ReplayOptions(steps=3, clock=clock, swing_ankle=True))
        assert trace.timestep == 0.001
        # Per sample: the base gains, but the swing ankle's in single support (the option on).
        swing = np.zeros(trace.kp.shape, dtype=bool)
        swing[:, [0, 5]] = ~trace.ref.ds[:, None]
        swing[:, [0, 5]] &= trace.kp[:, [0, 5]] == SWING_ANKLE_KP
        assert np.all(swing[~trace.ref.ds].sum(axis=1) == 1)  # one ankle of every SS sample
        kp = np.where(swing, SWING_ANKLE_KP, base_kp)
        kd = np.where(swing, SWING_ANKLE_KD, base_kd)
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


def test_by_family_names_the_delay_and_the_swing_ankle_gains_answer_it(walkable_gait1_path):
    # The ensemble's first four robots have delays of 1.1-2.9 ms: with the base gains the delay
    # family alone makes some of them fall, friction alone none; the swing ankle's gains keep
    # every delayed robot up.
    plan = load_gait_file(walkable_gait1_path)
    rows = {r.family: r for r in ensemble_by_family(plan, ReplayOptions(steps=6), ensemble=4)}
    assert list(rows) == list(ERROR_FAMILIES)
    assert rows["delay"].stay_up_fraction < 1.0 and rows["friction"].stay_up_fraction == 1.0
    tolerant = ensemble_by_family(plan, ReplayOptions(steps=6, swing_ankle=True), ensemble=4)
    assert {r.family: r for r in tolerant}["delay"].stay_up_fraction == 1.0
    with pytest.raises(ValueError, match="ensemble size must be positive, got 0"):
        ensemble_by_family(plan, ensemble=0)
