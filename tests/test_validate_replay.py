"""The replay (reference over N steps, initial state, the robot's servo and the controller in a
closed loop, the trace) and the verdicts on the committed gaits: the designed walkable gaits'
nominal robots pass every check over 6 steps; the paper's optima do not."""

import dataclasses

import mujoco
import numpy as np
import pytest

from validate.coordinates import ACTUATOR_QPOS, mujoco_to_absolute
from validate.gaitfile import load_gait_file
from validate.mujoco_model import motor_model, replay_model
from validate.pipeline import validate_plan
from validate.reference import SWAP_COORDINATES, reference
from validate.replay import INITIAL_PENETRATION, ReplayOptions, initial_state, replay


def test_reference_repeats_the_step_with_legs_swapped(gait1):
    T, L = gait1.step_time, gait1.step_length
    tau = np.array([0.0, 0.3 * gait1.t_ds, 0.5 * (gait1.t_ds + T), 0.9 * T])
    r0 = reference(gait1, tau)
    r1 = reference(gait1, tau + T)
    r2 = reference(gait1, tau + 2 * T)
    np.testing.assert_allclose(r1.q_abs[:, SWAP_COORDINATES][:, :7], r0.q_abs[:, :7], atol=1e-12)
    np.testing.assert_allclose(r1.q_abs[:, 7], r0.q_abs[:, 7] + L, atol=1e-12)
    np.testing.assert_allclose(r2.q_abs[:, :7], r0.q_abs[:, :7], atol=1e-12)
    np.testing.assert_allclose(r1.torque, r0.torque[:, ::-1], atol=1e-12)
    assert list(r1.step) == [1] * 4 and list(r0.step) == [0] * 4


def test_reference_is_exact_at_samples_and_continuous_across_steps(gait1):
    ds = gait1.ds_slice
    r = reference(gait1, gait1.t[ds][:-1])
    np.testing.assert_allclose(r.q_abs, gait1.q[ds][:-1], atol=1e-12)
    np.testing.assert_allclose(r.dq_abs, gait1.dq[ds][:-1], atol=1e-12)
    T = gait1.step_time
    around = reference(gait1, np.array([T - 1e-7, T + 1e-7]))
    # Positions are continuous through the landing (only the rates jump at an impact).
    np.testing.assert_allclose(around.qpos[0], around.qpos[1], atol=1e-4)


def test_initial_state_puts_the_planned_contacts_on_the_floor(gait1):
    model = replay_model()
    qpos, qvel, mismatch = initial_state(model, gait1)
    data = mujoco.MjData(model)
    data.qpos[:] = qpos
    mujoco.mj_kinematics(model, data)
    for site in ("heel1", "toe1", "toe2"):  # gait 1: front foot flat, rear foot on its toe
        assert data.site(site).xpos[2] == pytest.approx(-INITIAL_PENETRATION, abs=1e-6)
    assert mismatch < 1e-6
    np.testing.assert_allclose(mujoco_to_absolute(qvel), gait1.dq[0], atol=1e-12)


def test_the_replays_actuators_are_motors_with_no_feedback_inside_mujoco():
    model = motor_model(replay_model(), torque_gain=0.9)
    assert np.all(model.actuator_biastype == mujoco.mjtBias.mjBIAS_NONE)
    assert not model.actuator_biasprm.any() and np.all(model.actuator_gainprm[:, 0] == 0.9)
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.keyframe("stand").id)
    data.qvel[:] = 1.0  # moving joints: a hidden damping would show in the actuator force
    data.ctrl[:] = [30.0, 1.0, -2.0, 3.0, -50.0, 4.0]
    mujoco.mj_forward(model, data)
    limit = model.actuator_forcerange[:, 1]
    np.testing.assert_allclose(data.actuator_force, np.clip(0.9 * data.ctrl, -limit, limit), atol=1e-12)


def test_trace_starts_at_the_initial_state_and_replays_are_bit_identical(walkable_gait1):
    a = replay(walkable_gait1, ReplayOptions(steps=2))
    b = replay(walkable_gait1, ReplayOptions(steps=2))
    qpos0, _, _ = initial_state(replay_model(), walkable_gait1)
    np.testing.assert_allclose(a.qpos[0], qpos0, atol=1e-12)
    for field in ("qpos", "qvel", "torque", "foot_force", "foot_cop", "points", "point_vel", "ctrl"):
        assert np.array_equal(getattr(a, field), getattr(b, field)), field
    # The replay runs until the second step's sensed touchdown, then 50 ms on.
    assert a.step_start.shape == (3,) and a.step_start[0] == 0.0
    assert a.t[-1] == pytest.approx(a.end_time + 0.05, abs=0.002)
    strict = replay(walkable_gait1, ReplayOptions(steps=2, clock="plan"))
    assert strict.t[-1] == pytest.approx(2 * walkable_gait1.step_time + 0.05, abs=0.003)


@pytest.mark.parametrize("clock", ["event", "plan"])
def test_the_traces_reference_is_the_plan_at_each_samples_step_and_plan_time(walkable_gait1, clock):
    trace = replay(walkable_gait1, ReplayOptions(steps=3, clock=clock))
    ref = trace.ref
    again = reference(walkable_gait1, trace.t, step=ref.step, tau=ref.tau, ds=ref.ds)
    for field in ("qpos", "qvel", "q_abs", "dq_abs", "joint_q", "joint_qd", "torque", "grf",
                  "contact", "step", "tau", "ds"):
        assert np.array_equal(getattr(ref, field), getattr(again, field)), field
    for k, start in enumerate(trace.step_start[:3]):
        first = np.searchsorted(trace.t, start - 1e-9)
        assert ref.step[first] == k
    # The feedforward sent is the plan's torque at each sample's plan time, but for the samples a
    # sensed event re-dated after they were sent (its first few, before the event was seen).
    starts = np.concatenate([trace.step_start, trace.ss_start])
    redated = np.any((trace.t[:, None] >= starts - 1e-9) & (trace.t[:, None] < starts + 0.01), axis=1)
    np.testing.assert_allclose(trace.feedforward[~redated], ref.torque[~redated], atol=1e-12)


def test_the_servo_holds_each_torque_over_its_sample_and_clamps_it(walkable_gait1):
    trace = replay(walkable_gait1, ReplayOptions(steps=1))
    limit = trace.torque_limit
    assert np.all(np.abs(trace.ctrl) <= limit + 1e-12)
    # The motors apply the torque asked for over the sample (gain 1, within the limits).
    np.testing.assert_allclose(trace.torque, np.clip(trace.ctrl, -limit, limit), atol=1e-12)


def test_a_longer_delay_changes_the_replay_and_a_weak_plan_sends_less(walkable_gait1):
    base = replay(walkable_gait1, ReplayOptions(steps=1))
    late = replay(walkable_gait1, ReplayOptions(steps=1, delay=0.003))
    assert base.delay == 0.001 and late.delay == 0.003
    assert not np.array_equal(base.qpos[:200], late.qpos[:200])
    weak = replay(walkable_gait1, ReplayOptions(steps=1, feedforward_scale=0.6))
    n = min(weak.t.size, base.t.size)
    np.testing.assert_allclose(weak.feedforward[:50], 0.6 * base.feedforward[:50], atol=1e-12)
    assert weak.t.size > 0 and n > 0


def _assert_every_check_passes(plan):
    outcome = validate_plan(plan, ReplayOptions(steps=6))
    failed = outcome.validation.failed()
    assert not failed, "; ".join(f"{c.name}: {c.measured} (plan {c.planned}, tol {c.tolerance})"
                                 for c in failed)


def test_walkable_gait1_at_0p5_passes_every_check_over_6_steps(walkable_gait1):
    # The main job's gait (validate --gait 1 --speed 0.5, make demo), the nominal robot.
    _assert_every_check_passes(walkable_gait1)


def test_walkable_gait2_at_0p7_passes_every_check_over_6_steps(walkable_gait2):
    _assert_every_check_passes(walkable_gait2)


KNOWN_REPLAY_FAILURE = pytest.mark.xfail(strict=True, raises=AssertionError, reason=(
    "KNOWN FAILURE: the paper-profile optima sit exactly on their constraints (swing foot grazing "
    "the floor, rear toe at the friction limit, knees at the torque limit); in MuJoCo they fail "
    "their checks. The designed walkable gaits pass (test_walkable_gait1_at_0p5_..., "
    "test_walkable_gait2_at_0p7_...). strict: an unexpected pass fails the suite so this marker "
    "gets removed."))


@KNOWN_REPLAY_FAILURE
def test_gait1_at_0p5_passes_every_check_over_6_steps(gait1):
    _assert_every_check_passes(gait1)


@KNOWN_REPLAY_FAILURE
def test_gait2_at_0p8_passes_every_check_over_6_steps(gait2_path):
    _assert_every_check_passes(load_gait_file(gait2_path))


def test_actuator_order_matches_qpos():
    model = replay_model()
    joints = [model.joint(model.actuator_trnid[a, 0]).qposadr[0] for a in range(model.nu)]
    assert list(ACTUATOR_QPOS) == joints


#: rad: how far the controller's estimate of a leg's encoder-offset sum may be from the truth:
#: a loaded sole's soft-contact tilt on another robot differs from the nominal's by a fraction
#: of a milliradian, a twentieth of the offsets' spread.
OFFSET_ESTIMATE_TOLERANCE = 5e-4


def test_the_controller_estimates_each_legs_encoder_offsets_from_its_flat_sole(walkable_gait1):
    from validate.coordinates import ACTUATED_JOINTS
    from validate.model_errors import ModelError

    offsets = (0.006, -0.009, 0.004, 0.008, 0.003, -0.007)
    trace = replay(walkable_gait1, ReplayOptions(steps=4), error=ModelError(joint_offset=offsets))
    # Each leg's sum, from the actuator names (the joints whose names end in the leg's number).
    truth = [sum(o for o, name in zip(offsets, ACTUATED_JOINTS, strict=True) if name.endswith(str(leg)))
             for leg in (1, 2)]
    np.testing.assert_allclose(trace.offset_estimate, truth, atol=OFFSET_ESTIMATE_TOLERANCE)
    nominal = replay(walkable_gait1, ReplayOptions(steps=4))
    np.testing.assert_allclose(nominal.offset_estimate, 0.0, atol=OFFSET_ESTIMATE_TOLERANCE)
    # The fixed PD makes none.
    assert replay(walkable_gait1, ReplayOptions(steps=1, controller="pd")).offset_estimate is None


#: m: how far apart the pose the controller believes puts the two soles' lower corners in double
#: support, against the true pose: the closure reading's noise (the soft contact's penetrations).
CLOSURE_AGREEMENT = 5e-4


def _closure_errors(trace, offsets, correction) -> np.ndarray:
    """m: per double-support sample from step 2 on (both soles above 5 % of the weight), the
    lower corners' height difference in the pose the controller believes (the true pose plus
    the encoder offsets less ``correction``, both (9,) in MuJoCo's order) less the true pose's, by
    MuJoCo's kinematics."""
    import mujoco

    from validate.mujoco_model import replay_model

    model = replay_model()
    data = mujoco.MjData(model)

    def closure(qpos):
        data.qpos[:] = qpos
        mujoco.mj_kinematics(model, data)
        low = [min(data.site(f"heel{leg}").xpos[2], data.site(f"toe{leg}").xpos[2]) for leg in (1, 2)]
        return low[0] - low[1]
    both = (trace.foot_force[..., 2] > 0.05 * trace.weight).all(axis=1) & (trace.t > trace.step_start[2])
    return np.array([closure(trace.qpos[i] + offsets - correction) - closure(trace.qpos[i])
                     for i in np.flatnonzero(both)])


def test_the_offset_estimate_makes_the_believed_pose_close_on_the_floor(walkable_gait1):
    from validate.coordinates import ACTUATOR_QPOS
    from validate.model_errors import ModelError

    offsets = (0.006, -0.009, 0.004, 0.008, 0.003, -0.007)
    trace = replay(walkable_gait1, ReplayOptions(steps=4), error=ModelError(joint_offset=offsets))
    true = np.zeros(9)
    true[list(ACTUATOR_QPOS)] = offsets
    posterior = np.concatenate([np.zeros(3), trace.joint_offset_estimate])
    errors = _closure_errors(trace, true, posterior)
    assert errors.size > 50 and np.abs(errors).max() < CLOSURE_AGREEMENT
    # The soles' sums alone (a third each) leave the split, and the believed pose misses the floor.
    thirds = np.concatenate([np.zeros(3), np.repeat(trace.offset_estimate / 3, 3)])
    assert np.abs(_closure_errors(trace, true, thirds)).max() > 2 * CLOSURE_AGREEMENT


def test_the_ensemble_is_reproducible_and_independent_of_the_processes(walkable_gait1):
    from validate.model_errors import sample_model_errors
    from validate.replay import replay_batch

    errors = sample_model_errors(3)
    one = replay_batch(walkable_gait1, ReplayOptions(steps=1), errors, workers=1)
    two = replay_batch(walkable_gait1, ReplayOptions(steps=1), errors, workers=2)
    for a, b in zip(one, two, strict=True):
        assert np.array_equal(a.qpos, b.qpos)
    assert not np.array_equal(one[0].qpos, one[1].qpos)
    outcome = validate_plan(walkable_gait1, ReplayOptions(steps=1), ensemble=3)
    row = outcome.validation.checks[-1]
    assert row.name == "robustness: model-error ensemble" and row.target == 3.0
    assert len(outcome.ensemble) == 3 and 0.0 <= outcome.ensemble_pass_fraction <= 1.0
    assert outcome.ensemble_stay_up_fraction >= outcome.ensemble_pass_fraction


def test_a_robot_with_other_torque_limits_clamps_there(walkable_gait1_path, tmp_path):
    from gaitspec.atomic import read_json, write_json_atomic
    from validate.mujoco_model import RobotMismatchError

    base = replay_model()
    strong = replay_model(torque_limits={"knee": 12.5})
    knees = [base.actuator("knee1").id, base.actuator("knee2").id]
    others = [a for a in range(base.nu) if a not in knees]
    np.testing.assert_array_equal(strong.actuator_forcerange[knees], [[-12.5, 12.5]] * 2)
    np.testing.assert_array_equal(strong.actuator_forcerange[others], base.actuator_forcerange[others])
    np.testing.assert_array_equal(replay_model().actuator_forcerange, base.actuator_forcerange)
    # The same plan, recorded as planned for 12.5 N*m knees, with its torques sent 1.6 times over
    # so that the knees ask for more than 10 N*m: the weaker robot clamps them at 10, the
    # stronger at 12.5.
    doc = read_json(walkable_gait1_path)
    doc["robot"]["limits"]["knee_torque"] = 12.5
    planned_strong = write_json_atomic(tmp_path / "strong.json", doc)
    weak_trace = replay(load_gait_file(walkable_gait1_path), ReplayOptions(steps=1, feedforward_scale=1.6))
    strong_trace = replay(load_gait_file(planned_strong),
                          ReplayOptions(steps=1, feedforward_scale=1.6, torque_limits=(("knee", 12.5),)))
    weak_knee = np.abs(weak_trace.torque[:, [1, 4]]).max()
    strong_knee = np.abs(strong_trace.torque[:, [1, 4]]).max()
    assert weak_knee == pytest.approx(10.0) and 10.5 < strong_knee <= 12.5 + 1e-9
    assert list(strong_trace.torque_limit[[1, 4]]) == [12.5, 12.5]
    # Each plan replays only on the robot it was planned for.
    with pytest.raises(RobotMismatchError, match="planned for torque limits ankle 20, knee 12.5"):
        replay(load_gait_file(planned_strong), ReplayOptions(steps=1))


@pytest.mark.parametrize("kwargs, message", [
    (dict(torque_limits=(("elbow", 3.0),)), "torque limit joint must be one of hip, knee, ankle, got 'elbow'"),
    (dict(torque_limits=(("knee", -1.0),)), "the knee torque limit must be a positive number of N*m, got -1.0"),
    (dict(torque_limits=(("knee", 12.0), ("knee", 11.0))), "the knee torque limit is given twice"),
    (dict(delay=0.0015), "delay must be a whole number of 1 ms samples, got 1.5 ms"),
    (dict(delay=-0.001), "delay must be a non-negative time, got -0.001"),
    (dict(controller="mpc"), "controller must be one of lqr, pd, got 'mpc'"),
    (dict(clock="wall"), "clock must be one of event, plan, got 'wall'"),
    (dict(feedforward_scale=-1.0), "feedforward scale must be a non-negative number, got -1.0"),
])
def test_replay_options_reject_bad_settings(kwargs, message):
    with pytest.raises(ValueError) as err:
        ReplayOptions(**kwargs)
    assert str(err.value) == message


def test_a_columnar_trace_holds_the_same_numbers_and_the_checks_see_no_difference(walkable_gait1):
    from validate.checks import validate_trace

    trace = replay(walkable_gait1, ReplayOptions(steps=2))
    n = trace.t.size
    sampled = [f.name for f in dataclasses.fields(trace)
               if isinstance(getattr(trace, f.name), np.ndarray)
               and getattr(trace, f.name).ndim > 1 and getattr(trace, f.name).shape[0] == n]
    assert {"qpos", "torque", "points", "foot_cop"} <= set(sampled)
    assert any(getattr(trace, name).strides[0] != getattr(trace, name).itemsize
               for name in sampled), "the sensed arrays are row-major views of the sensor buffer"
    copy = trace.columnar()
    for name in sampled:
        value, column = getattr(trace, name), getattr(copy, name)
        assert np.array_equal(column, value), name
        flat = column.reshape(n, -1)
        assert flat.strides == (column.itemsize, n * column.itemsize), name
    assert copy.columnar() is copy
    assert ([(c.name, c.status, c.measured) for c in validate_trace(walkable_gait1, trace).checks]
            == [(c.name, c.status, c.measured) for c in validate_trace(walkable_gait1, copy).checks])
