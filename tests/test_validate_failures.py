"""Each check family fails on a case made to fail, and does so because of the failure cause:
every test compares the failure case with the nominal replay of the same gait (the designed
walkable gait 1 at 0.5 m/s, whose nominal robot passes every check)."""

import pytest

from gaitspec.atomic import read_json
from validate.checks import (
    FEEDBACK_FRACTION,
    LIFTOFF_TOLERANCE,
    SINGLE_END_LANDING,
    SLIP_DISTANCE_TOLERANCE,
    TRACKING_RMS_TOLERANCE,
)
from validate.gaitfile import parse_gait_document
from validate.pipeline import validate_plan
from validate.replay import ReplayOptions
from validate.variants import relabel_gait, shift_liftoff

#: Below the friction ratio the plan asks of its front/stance foot, which carries 360-460 N: up
#: to 0.17 in double and 0.16 in single support (at mu = 0.2 it holds; the rear toe asks 0.595
#: but on only 17-50 N, and slides 1.6 mm in a step).
LOW_FRICTION = 0.1
LIFTOFF_SHIFT = 0.03  # s: three times the liftoff tolerance


@pytest.fixture(scope="module")
def gait1_doc(walkable_gait1_path):
    # The designed plan's nominal robot passes every check, so each failure case below is
    # compared with a replay that stays up.
    return read_json(walkable_gait1_path)


def _run(doc, steps=6, **options):
    plan = parse_gait_document(doc)
    return validate_plan(plan, ReplayOptions(steps=steps, **options)).validation


@pytest.fixture(scope="module")
def nominal(gait1_doc):
    return _run(gait1_doc)


def test_low_friction_fails_the_slip_checks(gait1_doc, nominal):
    low = _run(gait1_doc, friction=LOW_FRICTION)
    names = ("slip: front/stance foot distance", "slip: rear/swing foot distance")
    slid = [n for n in names if not low.check(n).passed]
    assert slid, [low.check(n).measured for n in names]
    for n in slid:
        assert low.check(n).value > max(2 * nominal.check(n).value, SLIP_DISTANCE_TOLERANCE)


def test_zeroed_feedforward_fails_tracking_and_falls(gait1_doc, nominal):
    no_ff = _run(gait1_doc, feedforward_scale=0.0)
    rms = no_ff.check("tracking: joint RMS error")
    assert not rms.passed and rms.value > max(2 * nominal.check(rms.name).value,
                                              TRACKING_RMS_TOLERANCE)
    assert not no_ff.check("no fall: hip height").passed


#: A plan too weak to walk: its torques sent at 60 %.
WEAK_FEEDFORWARD = 0.6


def test_weak_feedforward_fails_the_feedback_share(gait1_doc, nominal):
    weak = _run(gait1_doc, feedforward_scale=WEAK_FEEDFORWARD)
    share = weak.check("feedback: share of the torque")
    assert nominal.check(share.name).passed
    # The feedback must make up the missing 40 %: well over the tolerance.
    assert not share.passed and share.value > FEEDBACK_FRACTION
    assert share.value > 2 * nominal.check(share.name).value


def test_shifted_planned_liftoff_fails_the_liftoff_check(gait1_doc):
    name = "liftoff: rear toe leaves"
    nominal = _run(gait1_doc, steps=1).check(name)
    # Shift away from the nominal error, so that the shift cannot cancel it.
    shift = -LIFTOFF_SHIFT if nominal.value > 0 else LIFTOFF_SHIFT
    doc = shift_liftoff(gait1_doc, shift)
    actual_shift = doc["t_ds"] - gait1_doc["t_ds"]  # snapped to a sample
    shifted = _run(doc, steps=1).check(name)
    assert not shifted.passed, shifted.measured
    # The simulated liftoff did not move; the planned one did.
    assert shifted.value == pytest.approx(nominal.value - actual_shift, abs=LIFTOFF_TOLERANCE / 2)


def test_gait1_replayed_as_gait2_fails_the_landing_kind(gait1_doc):
    nominal = _run(gait1_doc, steps=2)
    as_gait2 = _run(relabel_gait(gait1_doc, 2), steps=2)
    # The simulated gait-1 robot lands flat (heel and toe together) ...
    first = nominal.events[0]
    assert first.landing_part == "flat" or first.flat_delay < SINGLE_END_LANDING, first
    # ... which is not gait 2's heel landing.
    kind = as_gait2.check("impact: landing kind")
    assert not kind.passed and kind.planned == "heel first"
    # Gait 2's forefoot impact never happens either: the front foot is flat from the start.
    assert not as_gait2.check("impact: forefoot time").passed
