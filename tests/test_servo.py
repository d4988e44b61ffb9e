"""The robot's servo (validate.servo): its period and whole-sample delay, what it measures, and
that the closed loop really hands the controller measurements D samples old."""

import numpy as np
import pytest

from validate import rollout
from validate.coordinates import ACTUATOR_QPOS
from validate.replay import ReplayOptions, replay
from validate.servo import DEFAULT_DELAY, EVENT_SIGNALS, SERVO_PERIOD, STATE_SIZE, Servo, encoder_offsets


def test_the_servo_samples_at_a_kilohertz_with_a_one_sample_delay_by_default():
    servo = Servo()
    assert SERVO_PERIOD == 0.001 and servo.delay == DEFAULT_DELAY == 0.001
    assert servo.delay_samples == 1 and Servo(delay=0.003).delay_samples == 3
    assert servo.physics_steps(0.001) == 1 and servo.physics_steps(0.0005) == 2


@pytest.mark.parametrize("kwargs, message", [
    (dict(delay=0.0025), "delay must be a whole number of 1 ms samples, got 2.5 ms"),
    (dict(delay=float("nan")), "delay must be a non-negative time, got nan"),
    (dict(period=0.0), "servo period must be a positive time, got 0.0"),
])
def test_bad_servos_are_one_line_errors(kwargs, message):
    with pytest.raises(ValueError) as err:
        Servo(**kwargs)
    assert str(err.value) == message


def test_a_physics_step_that_does_not_divide_the_period_is_refused():
    with pytest.raises(ValueError, match="not a whole number of the model's 0.3 ms steps"):
        Servo().physics_steps(0.0003)


def test_the_encoders_offset_the_joint_angles_only():
    offset = np.arange(1.0, 7.0) * 1e-3
    out = encoder_offsets(offset)
    assert out.shape == (STATE_SIZE,)
    np.testing.assert_array_equal(out[ACTUATOR_QPOS], offset)
    assert not np.delete(out, ACTUATOR_QPOS).any()  # base, pitch and every rate untouched
    assert EVENT_SIGNALS == ("load1", "load2", "toe_height1", "toe_height2", "sole_x1", "sole_x2")


@pytest.mark.parametrize("delay", [0.0, 0.001, 0.003])
def test_the_controller_is_handed_the_measurement_of_k_minus_d(walkable_gait1, monkeypatch, delay):
    seen = []

    def spy(run):
        def wrapped(model, data, controller, **kwargs):
            control = controller.control

            def recording(k, state, events):
                seen.append((k, state.copy()))
                return control(k, state, events)
            controller.control = recording
            return run(model, data, controller, **kwargs)
        return wrapped

    import validate.replay as replay_module
    monkeypatch.setattr(replay_module, "run_closed_loop", spy(rollout.run_closed_loop))
    trace = replay(walkable_gait1, ReplayOptions(steps=1, delay=delay))
    d = int(round(delay / SERVO_PERIOD))
    states = np.concatenate([trace.qpos, trace.qvel], axis=1)  # the state at each sample's start
    assert len(seen) == trace.t.size
    for k, state in seen:
        np.testing.assert_array_equal(state, states[max(k - d, 0)])
