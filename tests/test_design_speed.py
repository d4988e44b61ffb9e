"""One speed's design (design.speed, design.margins, design.judge): the raise table, the judge's
verdict as the designer reads it, and the loop on scripted solves and verdicts: it raises the
margin of the first row that answers a failed check, builds on the best round, does not build on
a raise that made things worse, and stops once validated."""

from types import SimpleNamespace

import numpy as np
import pytest

from design import speed as design_speed
from design.judge import Verdict
from design.margins import LANDING_BAND, LANDING_DESCENT, RAISES, Margin, next_change
from optimise.parameters import DEFAULT_ROBOT
from optimise.problem import MARGIN_FIELDS, WALKABLE
from validate.checks import Check, CheckResult, CheckStatus, Validation


def _validation(failed=(), *, robustness=None):
    names = [c for c in Check if c is not Check.ROBUSTNESS]
    checks = [CheckResult(name=c.value, status=CheckStatus.FAIL if c in failed else CheckStatus.PASS,
                          measured="", planned="", tolerance="") for c in names]
    if robustness is not None:
        checks.append(CheckResult(name=Check.ROBUSTNESS.value, measured="", planned="", tolerance="",
                                  status=CheckStatus.PASS if robustness else CheckStatus.FAIL))
    return Validation(checks=tuple(checks), events=(), signals=None)


def _verdict(failed=(), *, ensemble_failed=(), passing=0, robots=16):
    ensemble = tuple(_validation() for _ in range(passing)) + tuple(
        _validation(ensemble_failed) for _ in range(robots - passing))
    return Verdict(nominal=_validation(failed, robustness=not failed and passing >= 12),
                   long_delay=_validation(), weak=(_validation([Check.TRACKING_RMS]),) * 2,
                   ensemble=ensemble)


def test_every_row_moves_a_margin_of_the_problem_towards_its_bound():
    assert {m.value for m in Margin} <= set(MARGIN_FIELDS)
    for row in RAISES:
        start = WALKABLE.margins()[row.margin.value]
        moved = row.next_value(start)
        if moved is None:
            continue
        assert (moved < start if row.scale else moved > start) or not np.isfinite(start)
        # Repeated, a raise reaches its bound and stops there.
        value, seen = moved, 0
        while value is not None and seen < 50:
            last, value, seen = value, row.next_value(value), seen + 1
        assert last == pytest.approx(row.bound)


def test_the_first_answering_row_is_raised_and_gait_2s_landing_is_its_heels():
    margins = WALKABLE.margins()
    change = next_change([(Check.TOUCHDOWN_TIME, 3)], margins, gait=1)
    assert change.margin is Margin.LANDING_DESCENT and change.new == 0.2 and change.replays == 3
    # The landing velocity limit (0.2 m/s in the profile) is lifted above the descent with it.
    assert change.options() == {"min_landing_descent": 0.2,
                                "max_landing_speed": round(0.2 + LANDING_BAND, 6)}
    raised = dict(margins, min_landing_descent=LANDING_DESCENT)
    assert next_change([(Check.TOUCHDOWN_TIME, 1)], raised, gait=1).margin is Margin.SWING_CLEARANCE
    assert next_change([(Check.LANDING_KIND, 1)], margins, gait=2).margin is Margin.HEEL_LANDING_SPEED
    # Gait 2's heel limit (0.4 m/s) already clears a 0.2 m/s descent: nothing follows.
    assert next_change([(Check.TOUCHDOWN_TIME, 1)], margins, gait=2).follows == ()
    tried = {(Margin.LANDING_DESCENT, 0.2), (Margin.LANDING_DESCENT, 0.3),
             (Margin.LANDING_DESCENT, 0.4)}
    assert next_change([(Check.TOUCHDOWN_TIME, 1)], margins, gait=1,
                       exclude=tried).margin is Margin.SWING_CLEARANCE
    assert next_change([(Check.ROBUSTNESS, 1)], margins, gait=1) is None  # no row answers it


def test_the_verdict_reads_the_nominal_robots_failures_first_then_the_ensembles():
    own = _verdict([Check.LIFTOFF, Check.TOUCHDOWN_TIME])
    assert own.failures() == [(Check.TOUCHDOWN_TIME, 1), (Check.LIFTOFF, 1)]  # the judge's order
    # The ensemble's follow, each check once: a nominal failure no row answers does not end
    # the search while the ensemble fails a check one does.
    both = _verdict([Check.LIFTOFF], ensemble_failed=[Check.LANDING_KIND, Check.LIFTOFF], passing=10)
    assert both.failures() == [(Check.LIFTOFF, 1), (Check.LANDING_KIND, 6)]
    robots = _verdict(ensemble_failed=[Check.LANDING_KIND], passing=10)
    assert robots.failures() == [(Check.LANDING_KIND, 6)]
    assert not robots.validated and robots.ensemble_passed == 10 and robots.ensemble_up == 16
    assert _verdict(passing=13).validated
    assert _verdict(passing=13).score() > _verdict(passing=11).score() > own.score()
    # Where the nominal robot falls, neither its checks nor its robots count: a verdict judged
    # in full and a triaged one compare alike (the design loop keeps the cheaper), and below
    # any whose nominal robot stays up.
    full = _verdict([Check.HIP_HEIGHT], passing=10)
    assert _verdict([Check.HIP_HEIGHT, Check.TRUNK_PITCH]).score() == full.score() < own.score()
    failing = {"ensemble_failed": [Check.LIFTOFF]}
    assert _verdict([Check.LIFTOFF], passing=10, **failing).score() > \
        _verdict([Check.LIFTOFF], passing=9, **failing).score()
    triaged = Verdict(nominal=full.nominal, long_delay=None, weak=(), ensemble=())
    assert full.score() == triaged.score() and not triaged.complete


#: The margins of the first landing-descent raise from the profile (the descent and the limit
#: it lifts), as the script keys them.
_DESCENT = (("max_landing_speed", 0.25), ("min_landing_descent", 0.2))


class _Script:
    """Scripted solves and verdicts: each solve of options with a given margin set returns the
    verdict the script gives it; ``same``: margin sets whose solve returns the profile's
    solution unchanged."""

    def __init__(self, verdicts, infeasible=(), same=()):
        self.verdicts, self.infeasible, self.same, self.solved = (verdicts, set(infeasible),
                                                                   set(same), [])
        self.judged = []

    def key(self, options):
        return tuple(sorted((k, v) for k, v in options.margins().items() if v != WALKABLE.margins()[k]))

    def solve(self, request, options, warm, knots=None):
        key = self.key(options)
        self.solved.append(key)
        ok = key not in self.infeasible
        # The profile's solve is the first: its solution is 1.0 everywhere.
        params = np.full(3, 1.0 if key in self.same else float(len(self.solved)))
        result = SimpleNamespace(feasible=ok, params=params, cost=100.0 + len(key),
                                 options=options, binding=(), solve_margins={},
                                 status=SimpleNamespace(value="feasible" if ok else "infeasible"))
        return SimpleNamespace(result=result)

    def judge(self, plan, options=None, triage=False):
        self.judged.append((plan, triage))
        verdict = self.verdicts[plan]
        if triage and verdict.nominal_fell:
            return Verdict(nominal=verdict.nominal, long_delay=None, weak=(), ensemble=())
        return verdict


@pytest.fixture
def scripted(monkeypatch):
    def run(verdicts, infeasible=(), rounds=3, same=(), extra_rounds=0):
        script = _Script(verdicts, infeasible, same)
        monkeypatch.setattr(design_speed, "_solve", script.solve)
        monkeypatch.setattr(design_speed, "_document", lambda request, sol, knots=None: {
            "margins": script.key(sol.result.options), "solver": {"n_ss": 4, "n_ds": 2}})
        monkeypatch.setattr(design_speed, "plan_of", lambda doc, name="": doc["margins"])
        monkeypatch.setattr(design_speed, "judge", script.judge)
        request = design_speed.SpeedRequest(robot=DEFAULT_ROBOT, gait=1, speed=0.5,
                                            profile=WALKABLE, profile_name="walkable",
                                            rounds=rounds, extra_rounds=extra_rounds,
                                            radii=False, held_out=False)
        return design_speed.design_speed(request), script
    return run


def test_a_failed_touchdown_raises_the_landing_descent_and_a_validated_round_ends_it(scripted):
    descent = _DESCENT
    design, script = scripted({(): _verdict([Check.TOUCHDOWN_TIME]), descent: _verdict(passing=14)})
    assert design.status is design_speed.DesignStatus.VALIDATED and script.solved == [(), descent]
    assert design.row["margins"] == dict(descent)
    assert design.row["raised"][0]["because"] == Check.TOUCHDOWN_TIME.value


def test_a_raise_that_made_things_worse_is_not_built_on(scripted):
    descent = _DESCENT
    clearance = (("swing_clearance", 0.015),)
    design, script = scripted({
        (): _verdict(ensemble_failed=[Check.TOUCHDOWN_TIME], passing=8),
        descent: _verdict(ensemble_failed=[Check.TOUCHDOWN_TIME], passing=5),
        clearance: _verdict(ensemble_failed=[Check.TOUCHDOWN_TIME], passing=9),
    }, rounds=2)
    # The descent made fewer robots pass: the next row was tried from the profile instead.
    assert script.solved == [(), descent, clearance]
    assert design.row["margins"] == {"swing_clearance": 0.015}
    assert design.row["ensemble"]["passed"] == 9 and design.row["round"] == 2
    assert design.row["rounds"][2]["from_round"] == 0


def test_a_search_still_improving_at_its_budgets_end_goes_on_while_it_improves(scripted):
    # One raise in the budget, two more while each makes a new best round.
    descent, steeper = _DESCENT, (("max_landing_speed", 0.35), ("min_landing_descent", 0.3))
    design, script = scripted({
        (): _verdict(ensemble_failed=[Check.TOUCHDOWN_TIME], passing=5),
        descent: _verdict(ensemble_failed=[Check.TOUCHDOWN_TIME], passing=7),
        steeper: _verdict(ensemble_failed=[Check.TOUCHDOWN_TIME], passing=6),
    }, rounds=1, extra_rounds=2)
    # The descent improved at the budget's end, so the next raise was judged; it did not
    # improve, so the search stopped there, one extra round short of its limit.
    assert script.solved == [(), descent, steeper]
    assert design.row["margins"] == dict(descent) and design.row["ensemble"]["passed"] == 7
    stalled, script = scripted({
        (): _verdict(ensemble_failed=[Check.TOUCHDOWN_TIME], passing=5),
        descent: _verdict(ensemble_failed=[Check.TOUCHDOWN_TIME], passing=4),
    }, rounds=1, extra_rounds=2)
    assert script.solved == [(), descent] and stalled.row["ensemble"]["passed"] == 5


def test_a_raise_that_leaves_no_gait_is_dropped_and_the_first_infeasible_round_is_the_verdict(scripted):
    descent = _DESCENT
    design, script = scripted({(): _verdict([Check.TOUCHDOWN_TIME])}, infeasible=[descent], rounds=1)
    assert design.feasible and design.row["margins"] == {}
    assert design.row["rounds"][1]["verdict"].startswith("no feasible gait")
    nothing, _ = scripted({}, infeasible=[()])
    assert nothing.status is design_speed.DesignStatus.INFEASIBLE and nothing.document is None


def test_a_raise_that_moves_nothing_is_neither_judged_nor_counted(scripted):
    clearance = (("swing_clearance", 0.015),)
    design, script = scripted({(): _verdict([Check.TOUCHDOWN_TIME]),
                               clearance: _verdict(passing=13)}, same=[_DESCENT], rounds=1)
    # The descent was not binding: its solve is the profile's, so the one judged raise left is
    # the clearance's, which validates.
    assert script.solved == [(), _DESCENT, clearance]
    assert design.status is design_speed.DesignStatus.VALIDATED
    assert [r["change"]["margin"] if r["change"] else None for r in design.row["rounds"]] == \
        [None, "swing_clearance"]


def test_rounds_are_triaged_at_a_fallen_nominal_robot_and_the_design_is_judged_in_full(scripted):
    descent = _DESCENT
    design, script = scripted({(): _verdict([Check.TOUCHDOWN_TIME, Check.HIP_HEIGHT], passing=3),
                               descent: _verdict([Check.TRACKING_PEAK, Check.TRUNK_PITCH], passing=2)},
                              rounds=1)
    # The nominal robot falls in both rounds: each is judged triaged, and the best of them (the
    # profile's, the cheaper) once more in full.
    assert script.judged == [((), True), (descent, True), ((), False)]
    assert design.row["margins"] == {} and design.row["ensemble"]["robots"] == 16
    assert design.row["rounds"][0]["ensemble_passed"] is None


def test_a_triaged_round_whose_own_failures_no_raise_answers_is_judged_in_full(scripted):
    clearance = (("swing_clearance", 0.015),)
    # No row answers the nominal robot's failures here (it falls); the robots fail the
    # touchdown time, which the descent answers.
    verdict = _verdict([Check.LANDING_IMPULSE, Check.HIP_HEIGHT], ensemble_failed=[Check.TOUCHDOWN_TIME],
                       passing=3)
    design, script = scripted({(): verdict, _DESCENT: _verdict(passing=13), clearance: verdict},
                              rounds=1)
    assert script.judged[:2] == [((), True), ((), False)]
    assert design.status is design_speed.DesignStatus.VALIDATED and script.solved == [(), _DESCENT]


def test_the_judge_triaged_stops_at_a_fallen_nominal_robot(walkable_gait1):
    from dataclasses import replace

    from design.judge import judge
    from validate.replay import ReplayOptions

    options = ReplayOptions(steps=4)
    # Without its feedforward the plan falls within four steps.
    weak = judge(walkable_gait1, options=replace(options, feedforward_scale=0.0), ensemble=2,
                 triage=True)
    assert not weak.complete and not weak.validated and weak.ensemble == () and weak.long_delay is None
    assert not weak.weak_plans_fail and weak.failures()
    walking = judge(walkable_gait1, options=options, ensemble=2, triage=True)
    assert walking.complete and len(walking.ensemble) == 2 and walking.long_delay is not None


def test_the_held_out_robots_are_others_than_the_judges(walkable_gait1):
    from design.judge import HELD_OUT_SEED, held_out
    from validate.model_errors import sample_model_errors
    from validate.replay import ReplayOptions

    assert set(sample_model_errors(16, seed=HELD_OUT_SEED)).isdisjoint(sample_model_errors(16))
    held = held_out(walkable_gait1, robots=2, options=ReplayOptions(steps=2))
    assert held.robots == 2 and 0 <= held.passed <= held.stay_up <= 2
    assert held.as_dict()["seed"] == HELD_OUT_SEED
