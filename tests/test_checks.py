"""validate.checks: each threshold on synthetic traces.

The base trace is a perfect replay made from the plan itself (tests/synthetic_traces.py), on
which every check passes. Each case pushes one quantity to 0.9 and to 1.1 times its tolerance:
at 0.9 the check passes (and, for a clean case, every other check too), at 1.1 it fails.
"""

import numpy as np
import pytest
from synthetic_traces import DT, IMPULSE_SAMPLES, WEIGHT, replace, synthetic_trace

from validate import checks
from validate.checks import validate_trace
from validate.gaitfile import load_gait_file
from validate.reference import ACTUATOR_QPOS, stance_leg

STEPS = 2  # of the synthetic replays (the synthetic_gait fixtures read it)


def _index(t):
    return int(round(t / DT))


def _ss_window(plan, step=0, start=0.05, length=0.02):
    """Sample indices well inside step ``step``'s single support (no impact window)."""
    a = _index(step * plan.step_time + plan.t_ds + start)
    return slice(a, a + int(round(length / DT)))


def _stance(step=0):
    return int(stance_leg(step)) - 1


# Each case: (check name, clean, perturb(plan, trace, factor) -> trace); factor is the fraction of
# the tolerance the perturbation reaches.

def _hip_height(plan, tr, f):
    qpos = tr.qpos.copy()
    qpos[:, 1] += f * checks.HIP_HEIGHT_TOLERANCE
    return replace(tr, qpos=qpos)


def _trunk_pitch(plan, tr, f):
    qpos = tr.qpos.copy()
    qpos[:, 2] += f * checks.TRUNK_PITCH_TOLERANCE
    return replace(tr, qpos=qpos)


def _mean_speed(plan, tr, f):
    qpos = tr.qpos.copy()
    qpos[:, 0] = qpos[0, 0] + (qpos[:, 0] - qpos[0, 0]) * (1 + f * checks.SPEED_RELATIVE_TOLERANCE)
    return replace(tr, qpos=qpos)


def _tracking_rms(plan, tr, f):
    qpos = tr.qpos.copy()
    qpos[:, ACTUATOR_QPOS] += f * checks.TRACKING_RMS_TOLERANCE
    return replace(tr, qpos=qpos)


def _tracking_peak(plan, tr, f):
    qpos = tr.qpos.copy()
    qpos[_index(0.3), ACTUATOR_QPOS[1]] += f * checks.TRACKING_PEAK_TOLERANCE
    return replace(tr, qpos=qpos)


def _torque_limit(plan, tr, f):
    torque = tr.torque.copy()
    inside = int(np.count_nonzero(tr.t < tr.steps * plan.step_time))
    m = int(round(f * checks.TORQUE_LIMIT_EXTRA * inside))
    torque[:m, 0] = tr.torque_limit[0]
    feedforward = tr.feedforward.copy()  # the saturation is the command's, not the feedback's
    feedforward[:m, 0] = tr.torque_limit[0]
    return replace(tr, torque=torque, feedforward=feedforward)


def _feedback_share(plan, tr, f):
    # A feedback torque of RMS f x the tolerance's share of the knee's planned RMS torque.
    inside = tr.inside
    share = f * checks.FEEDBACK_FRACTION * np.sqrt(np.mean(tr.ref.torque[inside, 1] ** 2))
    torque = tr.torque.copy()
    torque[:, 1] = tr.feedforward[:, 1] + np.where(np.arange(tr.t.size) % 2 == 0, share, -share)
    return replace(tr, torque=torque)


def _slip_speed(plan, tr, f):
    vel = tr.point_vel.copy()
    vel[_ss_window(plan), _stance(), 0, 0] += f * checks.SLIP_SPEED_TOLERANCE  # the stance heel
    return replace(tr, point_vel=vel)


def _slip_distance(plan, tr, f):
    speed = 0.5 * checks.SLIP_SPEED_TOLERANCE  # a slow slide, long enough to travel
    duration = f * checks.SLIP_DISTANCE_TOLERANCE / speed
    vel = tr.point_vel.copy()
    vel[_ss_window(plan, start=0.02, length=duration), _stance(), 0, 0] += speed
    return replace(tr, point_vel=vel)


def _stance_pitch(plan, tr, f):
    points = tr.points.copy()
    w, foot = _ss_window(plan), _stance()
    heel = points[w, foot, 0]
    length = np.linalg.norm(points[w, foot, 1] - heel, axis=-1)
    angle = f * checks.PITCH_TOLERANCE
    points[w, foot, 1] = heel + length[:, None] * np.array([np.cos(angle), 0.0, np.sin(angle)])
    return replace(tr, points=points)


def _stance_part(plan, tr, f):
    # The stance foot's centre of pressure at its toe for a share of the judged samples.
    judged = (tr.ref.step == 0) & ~tr.ref.ds & (tr.t > plan.t_ds + 0.03) & (tr.t < plan.step_time - 0.03)
    total = int(np.count_nonzero((tr.ref.step == 0) & ~tr.ref.ds & ~checks.impact_mask(
        tr, checks.step_events(plan, tr, checks.foot_signals(tr, weight=WEIGHT)))))
    wrong = int(round(f * (1 - checks.PART_AGREEMENT) * total))
    first = int(np.flatnonzero(judged)[0])
    cop = tr.foot_cop.copy()
    cop[first:first + wrong, _stance()] = tr.points[first:first + wrong, _stance(), 1]
    return replace(tr, foot_cop=cop)


def _landing_kind(plan, tr, f):
    # Gait 1 lands flat: its heel alone first, for a while, is a heel landing.
    i = _index(plan.step_time)
    d = int(round(f * checks.SINGLE_END_LANDING / DT))
    cop = tr.foot_cop.copy()
    swing = 1 - _stance(0)
    cop[i:i + d, swing] = tr.points[i:i + d, swing, 0]
    return replace(tr, foot_cop=cop)


def _touchdown_time(plan, tr, f):
    # The landing foot's whole force record from its planned touchdown on, later by d.
    i, d = _index(plan.step_time), int(round(f * checks.EVENT_TIME_TOLERANCE / DT))
    swing = 1 - _stance(0)
    force = tr.foot_force.copy()
    force[i + d:, swing] = tr.foot_force[i:force.shape[0] - d, swing]
    force[i:i + d, swing] = 0.0
    return replace(tr, foot_force=force)


def _velocity_jump(plan, tr, f):
    qvel = tr.qvel.copy()
    qvel[_index(plan.step_time + 0.01):, 0] += f * checks.VELOCITY_JUMP_TOLERANCE
    return replace(tr, qvel=qvel)


def _impulse(plan, tr, f):
    # The landing impulse of step 0 (on both feet) larger by f x the tolerance.
    a = _index(plan.step_time)
    w = slice(a, a + IMPULSE_SAMPLES)
    force = tr.foot_force.copy()
    planned = tr.ref.grf[w, :, 1]
    force[w, :, 2] = planned + (force[w, :, 2] - planned) * (1 + f * checks.IMPULSE_RELATIVE_TOLERANCE)
    return replace(tr, foot_force=force)


def _peak_force(plan, tr, f):
    i = _index(plan.step_time) + 5
    swing = 1 - _stance(0)
    force = tr.foot_force.copy()
    force[i, swing, 2] = f * checks.PEAK_FORCE_LIMIT * WEIGHT
    return replace(tr, foot_force=force)


CASES = [
    ("no fall: hip height", True, _hip_height),
    ("no fall: trunk pitch", True, _trunk_pitch),
    ("no fall: mean speed", True, _mean_speed),
    ("tracking: joint RMS error", True, _tracking_rms),
    ("tracking: joint peak error", True, _tracking_peak),
    ("torque: time at a limit", True, _torque_limit),
    ("feedback: share of the torque", False, _feedback_share),
    ("slip: front/stance foot speed", True, _slip_speed),
    ("slip: front/stance foot distance", True, _slip_distance),
    ("SS stance foot: pitch", True, _stance_pitch),
    ("SS stance foot: loaded part", True, _stance_part),
    ("impact: landing kind", True, _landing_kind),
    ("impact: touchdown time", False, _touchdown_time),
    ("impact: landing hip velocity jump", True, _velocity_jump),
    ("impact: landing impulse", True, _impulse),
    ("impact: landing peak force", False, _peak_force),
]


def test_the_perfect_replay_passes_every_check(synthetic_gait1):
    plan, trace = synthetic_gait1
    validation = validate_trace(plan, trace)
    assert not validation.failed(), [c.name for c in validation.failed()]


def test_the_perfect_replay_of_gait_2_passes_every_check(walkable_gait2_path):
    # Gait 2's events (heel landing, forefoot impact, both feet rotating) on the designed gait.
    plan = load_gait_file(walkable_gait2_path)
    validation = validate_trace(plan, synthetic_trace(plan, STEPS))
    assert not validation.failed(), [c.name for c in validation.failed()]


@pytest.mark.parametrize("name, clean, perturb", CASES, ids=[c[0] for c in CASES])
def test_each_threshold(synthetic_gait1, name, clean, perturb):
    plan, trace = synthetic_gait1
    inside = validate_trace(plan, perturb(plan, trace, 0.9))
    assert inside.check(name).passed, inside.check(name).measured
    if clean:
        assert not inside.failed(), [c.name for c in inside.failed()]
    beyond = validate_trace(plan, perturb(plan, trace, 1.1))
    assert not beyond.check(name).passed, beyond.check(name).measured


def test_only_soles_may_touch(synthetic_gait1):
    plan, trace = synthetic_gait1
    floor = trace.floor_contacts.copy()
    floor[_index(0.3)] += 1
    validation = validate_trace(plan, replace(trace, floor_contacts=floor))
    assert [c.name for c in validation.failed()] == ["no fall: only soles touch"]


def test_a_missing_touchdown_fails_its_timing(synthetic_gait1):
    plan, trace = synthetic_gait1
    force = trace.foot_force.copy()
    force[_index(plan.step_time):, 1 - _stance(0)] = 0.0  # the swing foot never lands
    check = validate_trace(plan, replace(trace, foot_force=force)).check("impact: touchdown time")
    assert not check.passed and check.measured.startswith("not found")


def _member(fell=False, failed=False):
    """A made-up robot's validation: it falls, or fails a check it stays up with, or passes."""
    names = [(checks.FALL_CHECKS[0], fell), ("tracking: joint RMS error", failed and not fell)]
    rows = tuple(checks.CheckResult(name=n, status=checks.CheckStatus.FAIL if bad else
                                    checks.CheckStatus.PASS, measured="x", planned="", tolerance="")
                 for n, bad in names)
    return (None, checks.Validation(checks=rows, events=(), signals=None))


@pytest.mark.parametrize("fell, failed, ok", [
    (0, 4, True),     # 16 up, 12 pass: the rule's edge
    (1, 3, True),     # 15 up, 12 pass
    (2, 0, False),    # 14 up
    (0, 5, False),    # 11 pass
])
def test_the_ensemble_rule_is_15_up_and_12_passing_in_16(fell, failed, ok):
    members = ([_member(fell=True)] * fell + [_member(failed=True)] * failed
               + [_member()] * (16 - fell - failed))
    row = checks.robustness_check(members)
    assert row.passed is ok and row.name == "robustness: model-error ensemble"
    assert row.measured == f"{16 - fell}/16 stay up, {16 - fell - failed}/16 pass every check"
    assert row.tolerance.startswith(">= 15 up and >= 12 pass")
    assert checks.ensemble_requirement(8) == (8, 6) and checks.ensemble_requirement(16) == (15, 12)
