"""validate.events: the contact signals and events, on synthetic traces whose answer is known.

The base is the perfect replay of tests/synthetic_traces.py; each threshold of the detector
(load, edge band of the centre of pressure, debounce, impact window, touchdown search) is
checked just inside and just outside. Contact dropouts have their own module
(test_validate_dropouts.py).
"""

import numpy as np
import pytest
from synthetic_traces import DT, WEIGHT, replace

from validate import events
from validate.events import FLAT, HEEL, NONE, TOE, debounce, foot_signals, impact_mask, step_events
from validate.reference import stance_leg

STEPS = 2  # of the synthetic replays (the synthetic_gait fixtures read it)


def _i(t):
    return int(round(t / DT))


def test_debounce_merges_runs_shorter_than_the_minimum():
    states = np.array([3, 3, 3, 1, 1, 3, 3, 3, 2, 2, 2, 2, 3])
    assert list(debounce(states, 3)) == [3, 3, 3, 3, 3, 3, 3, 3, 2, 2, 2, 2, 2]
    assert list(debounce(states, 1)) == list(states)
    assert list(debounce(np.array([1, 3, 3, 3]), 3)) == [1, 3, 3, 3]  # the first run is kept


def test_the_debounce_time_is_four_samples_of_a_millisecond():
    assert pytest.approx(0.004) == events.DEBOUNCE_TIME


def test_events_of_a_perfect_replay_are_the_plan_s(synthetic_gait1):
    plan, trace = synthetic_gait1
    sig = foot_signals(trace, weight=WEIGHT)
    for ev in step_events(plan, trace, sig):
        assert abs(ev.touchdown - ev.planned_touchdown) <= 2 * DT
        assert abs(ev.liftoff - ev.planned_liftoff) <= 2 * DT
        assert ev.landing_part == "flat" and ev.flat_delay == 0.0 and ev.early_contacts == 0
        assert np.isnan(ev.forefoot) and ev.swing_leg == 3 - ev.stance_leg == 3 - int(stance_leg(ev.step))


def test_gait_2_lands_on_its_heel_and_its_forefoot_comes_down(synthetic_gait2):
    plan, trace = synthetic_gait2
    for ev in step_events(plan, trace, foot_signals(trace, weight=WEIGHT)):
        # On its heel alone for the whole double support (until the record ends, after the last).
        assert ev.landing_part == "heel" and (ev.flat_delay > 0.1 or (ev.step == STEPS - 1 and np.isnan(ev.flat_delay)))
        assert abs(ev.touchdown - ev.planned_touchdown) <= 2 * DT
        assert 0 <= ev.forefoot - ev.planned_forefoot <= events.DEBOUNCE_TIME


@pytest.mark.parametrize("fraction, loaded", [(0.9, False), (1.1, True)])
def test_a_sole_is_loaded_above_one_percent_of_the_weight(synthetic_gait1, fraction, loaded):
    plan, trace = synthetic_gait1
    w = slice(_i(0.2), _i(0.3))  # single support of step 0: MuJoCo foot 1 stands flat
    force = trace.foot_force.copy()
    force[w, 0, 2] = fraction * events.LOAD_FRACTION * WEIGHT
    sig = foot_signals(replace(trace, foot_force=force), weight=WEIGHT)
    assert np.all(sig.part[w, 0] == FLAT) if loaded else np.all(sig.part[w, 0] == NONE)
    assert sig.load_threshold == pytest.approx(events.LOAD_FRACTION * WEIGHT)


@pytest.mark.parametrize("s, part", [(0.5 * events.EDGE_FRACTION, HEEL), (1.5 * events.EDGE_FRACTION, FLAT),
                                     (1 - 1.5 * events.EDGE_FRACTION, FLAT), (1 - 0.5 * events.EDGE_FRACTION, TOE)])
def test_the_loaded_part_is_where_the_centre_of_pressure_sits(synthetic_gait1, s, part):
    plan, trace = synthetic_gait1
    w = slice(_i(0.2), _i(0.3))
    heel, toe = trace.points[w, 0, 0], trace.points[w, 0, 1]
    cop = trace.foot_cop.copy()
    cop[w, 0] = heel + s * (toe - heel)
    sig = foot_signals(replace(trace, foot_cop=cop), weight=WEIGHT)
    assert np.all(sig.part[w, 0] == part)
    np.testing.assert_allclose(sig.cop_s[w, 0], s, atol=1e-9)


@pytest.mark.parametrize("samples, changes", [(3, False), (4, True)])
def test_a_change_of_part_must_last_the_debounce_time(synthetic_gait1, samples, changes):
    plan, trace = synthetic_gait1
    a = _i(0.25)
    cop = trace.foot_cop.copy()
    cop[a:a + samples, 0] = trace.points[a:a + samples, 0, 1]  # at the toe for a few samples
    sig = foot_signals(replace(trace, foot_cop=cop), weight=WEIGHT)
    assert np.all(sig.raw_part[a:a + samples, 0] == TOE)
    assert bool(np.all(sig.part[a:a + samples, 0] == TOE)) is changes
    if not changes:
        assert np.all(sig.part[a:a + samples, 0] == FLAT)


def test_the_foot_pitch_is_the_sole_against_the_horizontal(synthetic_gait1):
    plan, trace = synthetic_gait1
    sig = foot_signals(trace, weight=WEIGHT)
    np.testing.assert_allclose(sig.pitch, trace.ref.q_abs[:, :2], atol=1e-9)


def test_the_impact_window_follows_each_touchdown(synthetic_gait1):
    plan, trace = synthetic_gait1
    evs = step_events(plan, trace, foot_signals(trace, weight=WEIGHT))
    mask = impact_mask(trace, evs)
    td = evs[0].touchdown
    t = trace.t
    assert np.all(mask[t < events.IMPACT_WINDOW])                  # the replay starts on a landing
    inside = (t >= td) & (t <= td + events.IMPACT_WINDOW - DT)
    before = (t > events.IMPACT_WINDOW + DT) & (t < td - events.PRE_IMPACT_TIME - DT)
    assert np.all(mask[inside]) and not np.any(mask[before])
    assert not mask[_i(td + events.IMPACT_WINDOW + 2 * DT)]


def test_an_early_contact_of_the_swing_foot_is_counted(synthetic_gait1):
    plan, trace = synthetic_gait1
    swing = 2 - int(stance_leg(0))
    a = _i(plan.t_ds + events.TOUCHDOWN_SEARCH_DELAY + 0.1)
    force = trace.foot_force.copy()
    cop = trace.foot_cop.copy()
    force[a:a + 10, swing, 2] = 50.0   # the swing foot scuffs the floor for 10 ms mid-swing
    cop[a:a + 10, swing] = trace.points[a:a + 10, swing, 2]
    ev = step_events(plan, replace(trace, foot_force=force, foot_cop=cop),
                     foot_signals(replace(trace, foot_force=force, foot_cop=cop), weight=WEIGHT))[0]
    # The scuff is the first contact after lift-off, so it is taken as the touchdown.
    assert ev.touchdown == pytest.approx(a * DT) and ev.early_contacts == 10
