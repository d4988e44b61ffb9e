"""The design loop's table and rules (validate.design)."""

import math
from pathlib import Path

import pytest

from validate.checks import validate_trace
from validate.design import LANDING_DESCENT, MARGIN_FOR_CHECK, acting_margin, margin_for, raise_margin

#: Every check a replay of either gait reports (gait 2's names include gait 1's).
MARGIN_FIELDS = ("min_ds_duration", "swing_clearance", "max_landing_speed", "heel_landing_speed",
                 "min_landing_descent", "friction_margin", "friction_load_reserve", "torque_margin", "zmp_margin",
                 "min_normal_load", "ds_torque_margin", "liftoff_torque_margin", "max_liftoff_load")


def test_every_row_names_an_optimiser_margin_and_a_sane_rule():
    from optimise.problem import MARGIN_FIELDS as OPTIMISER_FIELDS

    assert set(MARGIN_FIELDS) == set(OPTIMISER_FIELDS)
    for prefix, margin, how, amount, bound in MARGIN_FOR_CHECK:
        assert margin in OPTIMISER_FIELDS, margin
        assert how in ("add", "scale")
        assert (0 < amount < 1) if how == "scale" else (0 < amount <= bound)


def test_every_check_of_a_real_replay_maps_to_a_margin(robust_gait1_path):
    from validate.gaitfile import load_gait_file
    from validate.replay import ReplayOptions, replay

    plan = load_gait_file(robust_gait1_path)
    validation = validate_trace(plan, replay(plan, ReplayOptions(steps=1)))
    unmapped = [c.name for c in validation.checks if margin_for(c.name) is None]
    assert not unmapped, unmapped


def test_raising_adds_up_to_the_bound_and_scales_down_to_it():
    assert raise_margin(0.1, "add", 0.05, 0.3) == pytest.approx(0.15)
    assert raise_margin(0.28, "add", 0.05, 0.3) == pytest.approx(0.3)
    assert raise_margin(0.18, "add", 0.02, 0.2) == 0.2  # exactly: at its bound
    assert raise_margin(None, "add", 0.01, 0.05) == pytest.approx(0.01)
    assert raise_margin(0.2, "scale", 0.5, 0.05) == pytest.approx(0.1)
    assert raise_margin(0.06, "scale", 0.5, 0.05) == pytest.approx(0.05)
    assert raise_margin(math.inf, "scale", 0.5, 0.05) == pytest.approx(0.25)
    assert raise_margin(0.4, "scale", 0.75, 0.1) == 0.3  # exactly, as a reader writes it


def test_gait_2_lands_on_its_heel_so_its_landing_limit_is_the_heels():
    from optimise.problem import WALKABLE, ProblemOptions

    walkable = WALKABLE.margins()
    assert acting_margin("max_landing_speed", 2, walkable) == "heel_landing_speed"
    assert acting_margin("max_landing_speed", 1, walkable) == "max_landing_speed"
    assert acting_margin("torque_margin", 2, walkable) == "torque_margin"
    # Without a heel limit of its own, gait 2 lands under the common one.
    assert acting_margin("max_landing_speed", 2, ProblemOptions().margins()) == "max_landing_speed"
    # The field the loop raises is the one the optimiser reads for that gait.
    for gait in (1, 2):
        field = acting_margin("max_landing_speed", gait, walkable)
        raised = ProblemOptions(**{**walkable, field: 0.05})
        assert raised.landing_limit(gait) == 0.05


def _fake_loop(monkeypatch, robust_gait1_path, verdicts):
    """design_speed with the optimiser copying a real gait file (noting its start, margins,
    split and knots; the profile's split is "limit_weighted") and the judge replaced by
    ``verdicts``: (start, margins, split) -> names of the failed checks."""
    import json
    from types import SimpleNamespace

    from optimise.problem import WALKABLE
    from validate import design
    from validate.checks import CheckResult, CheckStatus, Validation

    calls = []

    def optimiser(gait, speed, out, *, profile, margins, warm_start, split, torque_limits, log,
                  knots=None):
        assert torque_limits is None  # the robot of Table IV unless the options say otherwise
        split = split or WALKABLE.split
        calls.append((None if warm_start is None else Path(warm_start).name, dict(margins), split,
                      knots))
        doc = json.loads(Path(robust_gait1_path).read_text())
        doc["solver"]["design_margins"] = {**WALKABLE.margins(), **margins}
        doc["solver"]["split"] = split
        if knots is not None:
            doc["solver"]["n_ss"], doc["solver"]["n_ds"] = knots
        doc["start"] = calls[-1][0]
        Path(out).write_text(json.dumps(doc))

    def judge(plan, options):
        failed = verdicts(*calls[-1][:3])
        names = ("impact: touchdown time", "slip: rear/swing foot speed", "no fall: hip height",
                 "torque: time at a limit")
        checks = tuple(CheckResult(name=n, status=CheckStatus.FAIL if n in failed else
                                   CheckStatus.PASS, measured="", planned="", tolerance="")
                       for n in names)
        return SimpleNamespace(validation=Validation(checks=checks, events=(), signals=None))

    monkeypatch.setattr(design, "run_optimiser", optimiser)
    monkeypatch.setattr(design, "validate_plan", judge)
    return calls


def test_the_loop_keeps_the_better_first_start_and_raises_one_margin_a_round(
        monkeypatch, tmp_path, robust_gait1_path):
    from validate.design import design_speed

    neighbour = tmp_path / "neighbour.json"
    neighbour.write_text(Path(robust_gait1_path).read_text())

    def verdicts(start, margins, split):
        if start == "neighbour.json" or split == "closed_form":
            return {"impact: touchdown time", "slip: rear/swing foot speed"}
        # The seeds' gait, and what follows it: only the touchdown fails, until the descent is up.
        return set() if margins.get("min_landing_descent", 0) > 0 else {"impact: touchdown time"}

    calls = _fake_loop(monkeypatch, robust_gait1_path, verdicts)
    result = design_speed(1, 0.5, profile="walkable", out=tmp_path / "out.json",
                          warm_start=neighbour)
    # Round 1 solved from the neighbour and from the seeds, and kept the seeds' gait ...
    assert calls[:2] == [("neighbour.json", {}, "limit_weighted", None),
                         (None, {}, "limit_weighted", None)]
    assert result.first_start == "cold" and result.split == "limit_weighted"
    # ... then round 2 started from round 1's gait, with the touchdown's first margin raised; it
    # validated, so the paper's split was not tried.
    assert calls[2] == ("round1.json", {"min_landing_descent": LANDING_DESCENT}, "limit_weighted",
                        None)
    assert result.validated and result.rounds == 2 and len(calls) == 3
    assert [(r.round, r.margin) for r in result.raises] == [(1, "min_landing_descent")]
    doc = __import__("json").loads((tmp_path / "out.json").read_text())
    assert doc["design"]["round"] == 2 and doc["design"]["verdict"] == "pass"
    assert doc["design"]["raised"][0]["because"] == ["impact: touchdown time"]


def test_a_later_round_also_starts_from_the_neighbour_and_keeps_the_better_replay(
        monkeypatch, tmp_path, robust_gait1_path):
    import json

    from validate.design import design_speed

    neighbour = tmp_path / "neighbour.json"
    neighbour.write_text(Path(robust_gait1_path).read_text())

    def verdicts(start, margins, split):
        if start == "neighbour.json":
            return set() if margins else {"impact: touchdown time", "slip: rear/swing foot speed"}
        return {"impact: touchdown time"}

    calls = _fake_loop(monkeypatch, robust_gait1_path, verdicts)
    result = design_speed(1, 0.5, profile="walkable", out=tmp_path / "out.json",
                          warm_start=neighbour)
    # Round 1 kept the seeds' gait; round 2 solved from it, then from the neighbour, whose
    # gait validated and was kept.
    assert [c[:3] for c in calls] == [
        ("neighbour.json", {}, "limit_weighted"), (None, {}, "limit_weighted"),
        ("round1.json", {"min_landing_descent": LANDING_DESCENT}, "limit_weighted"),
        ("neighbour.json", {"min_landing_descent": LANDING_DESCENT}, "limit_weighted")]
    assert result.validated and result.rounds == 2 and result.first_start == "cold"
    assert json.loads((tmp_path / "out.json").read_text())["start"] == "neighbour.json"


def test_a_gait_that_fails_on_the_event_clock_and_passes_on_the_plan_clock_walks_on_it(
        monkeypatch, tmp_path, robust_gait1_path):
    import json
    from types import SimpleNamespace

    from validate import design
    from validate.checks import CheckResult, CheckStatus, Validation

    calls = _fake_loop(monkeypatch, robust_gait1_path, lambda *call: set())
    clocks = []

    def judge(plan, options):
        clocks.append(options.clock)
        status = CheckStatus.PASS if options.clock == "plan" else CheckStatus.FAIL
        check = CheckResult(name="impact: landing impulse", status=status, measured="",
                            planned="", tolerance="")
        return SimpleNamespace(validation=Validation(checks=(check,), events=(), signals=None))

    monkeypatch.setattr(design, "validate_plan", judge)
    result = design.design_speed(1, 0.5, profile="walkable", out=tmp_path / "out.json")
    # One solve, judged on the event clock and then on the plan clock, which passed: no raise.
    assert len(calls) == 1 and clocks == ["event", "plan"]
    assert result.validated and result.clock == "plan" and result.raises == ()
    assert json.loads((tmp_path / "out.json").read_text())["design"]["clock"] == "plan"


def test_a_gait_that_passes_on_the_event_clock_is_not_replayed_on_the_plan_clock(
        monkeypatch, tmp_path, robust_gait1_path):
    import json

    from validate import design

    _fake_loop(monkeypatch, robust_gait1_path, lambda *call: set())
    result = design.design_speed(1, 0.5, profile="walkable", out=tmp_path / "out.json")
    assert result.validated and result.clock == "event"
    assert json.loads((tmp_path / "out.json").read_text())["design"]["clock"] == "event"


def test_a_margin_at_its_bound_gives_way_to_the_next_row(monkeypatch, tmp_path,
                                                          robust_gait1_path):
    from validate.design import design_speed

    def verdicts(start, margins, split):
        # The paper's split walks worse here: the slip fails too.
        return {"impact: touchdown time"} | ({"slip: rear/swing foot speed"}
                                             if split == "closed_form" else set())

    calls = _fake_loop(monkeypatch, robust_gait1_path, verdicts)
    result = design_speed(1, 0.5, profile="walkable", out=tmp_path / "out.json", max_rounds=3)
    # No neighbour: one cold solve a round. The descent goes to its value (its bound), then the
    # clearance is raised; nothing validated, so the loop ran again with the paper's split.
    assert [c[0] for c in calls] == [None, "round1.json", "round2.json"] * 2
    assert [c[2] for c in calls] == ["limit_weighted"] * 3 + ["closed_form"] * 3
    assert calls[1][1] == {"min_landing_descent": LANDING_DESCENT}
    assert calls[2][1] == {"min_landing_descent": LANDING_DESCENT,
                           "swing_clearance": pytest.approx(0.015)}
    assert result.split == "limit_weighted"
    # No round did better than the first, so the first is the result, with nothing raised.
    assert not result.validated and result.first_start == "cold" and result.raises == ()


def test_joints_at_their_limit_raise_both_transients_reserves_in_half_steps_then_the_reserve(
        monkeypatch, tmp_path, robust_gait1_path):
    from optimise.problem import WALKABLE
    from validate.design import design_speed

    def verdicts(start, margins, split):
        return {"torque: time at a limit"}

    calls = _fake_loop(monkeypatch, robust_gait1_path, verdicts)
    design_speed(1, 0.5, profile="walkable", out=tmp_path / "out.json", max_rounds=6)
    raised = [c[1] for c in calls[:6]]
    assert raised[0] == {}
    # The first half step in double support, then just after lift-off; then the second halves
    # in the same order; then the reserve everywhere.
    assert raised[1] == {"ds_torque_margin": pytest.approx(0.05)}
    assert raised[2] == {"ds_torque_margin": pytest.approx(0.05),
                         "liftoff_torque_margin": pytest.approx(0.05)}
    assert raised[3] == {"ds_torque_margin": pytest.approx(0.1),
                         "liftoff_torque_margin": pytest.approx(0.05)}
    assert raised[4] == {"ds_torque_margin": pytest.approx(0.1),
                         "liftoff_torque_margin": pytest.approx(0.1)}
    assert raised[5] == {"ds_torque_margin": pytest.approx(0.1),
                         "liftoff_torque_margin": pytest.approx(0.1),
                         "torque_margin": pytest.approx(WALKABLE.torque_margin + 0.05)}


def test_where_the_profiles_split_does_not_validate_the_papers_may(monkeypatch, tmp_path,
                                                                   robust_gait1_path):
    import json

    from validate.design import design_speed

    calls = _fake_loop(monkeypatch, robust_gait1_path,
                       lambda start, margins, split: set() if split == "closed_form"
                       else {"impact: touchdown time"})
    out = tmp_path / "out.json"
    result = design_speed(1, 0.5, profile="walkable", out=out, max_rounds=2)
    assert [c[2] for c in calls] == ["limit_weighted", "limit_weighted", "closed_form"]
    assert calls[2][1] == {}  # the paper's split starts from the profile's margins again
    assert result.validated and result.split == "closed_form" and result.path == out
    assert result.raises == () and result.rounds == 1
    written = json.loads(out.read_text())
    assert written["solver"]["split"] == "closed_form" and written["design"]["verdict"] == "pass"


def test_a_raise_that_makes_the_replay_worse_is_undone_and_the_next_row_tried(
        monkeypatch, tmp_path, robust_gait1_path):
    from validate.design import design_speed

    def verdicts(start, margins, split):
        if "swing_clearance" in margins and "min_landing_descent" not in margins:
            return set()
        if "min_landing_descent" in margins:  # the descent makes it worse
            return {"impact: touchdown time", "slip: rear/swing foot speed"}
        return {"impact: touchdown time"}

    calls = _fake_loop(monkeypatch, robust_gait1_path, verdicts)
    result = design_speed(1, 0.5, profile="walkable", out=tmp_path / "out.json", max_rounds=4)
    # Round 2 raised the descent and did worse; round 3 went back to round 1's gait and margins
    # and raised the clearance instead, which passed.
    assert [c[:2] for c in calls] == [(None, {}), ("round1.json", {"min_landing_descent": LANDING_DESCENT}),
                                      ("round1.json", {"swing_clearance": pytest.approx(0.015)})]
    assert result.validated and result.rounds == 3
    assert result.margins == {"swing_clearance": pytest.approx(0.015)}
    assert [(r.round, r.margin) for r in result.raises] == [(2, "swing_clearance")]


def test_a_raise_that_leaves_no_feasible_gait_is_undone_too(monkeypatch, tmp_path,
                                                            robust_gait1_path):
    from validate import design
    from validate.design import design_speed
    from validate.gait_source import GaitSourceError

    calls = _fake_loop(monkeypatch, robust_gait1_path,
                       lambda start, margins, split: set() if "swing_clearance" in margins
                       else {"impact: touchdown time"})
    copying = design.run_optimiser

    def optimiser(gait, speed, out, *, margins, **kwargs):
        if "min_landing_descent" in margins:
            calls.append(("infeasible", dict(margins), None))
            raise GaitSourceError("no feasible gait")
        copying(gait, speed, out, margins=margins, **kwargs)

    monkeypatch.setattr(design, "run_optimiser", optimiser)
    result = design_speed(1, 0.5, profile="walkable", out=tmp_path / "out.json", max_rounds=4)
    # The raise leaves no gait on the paper's knots nor on any other count: it is undone.
    assert [c[0] for c in calls] == [None] + ["infeasible"] * 4 + ["round1.json"]
    assert result.validated and result.margins == {"swing_clearance": pytest.approx(0.015)}


def test_every_relief_row_lowers_an_optimiser_margin_to_a_floor_below_the_walkable_profile():
    from optimise.problem import MARGIN_FIELDS as OPTIMISER_FIELDS
    from optimise.problem import WALKABLE
    from validate.design import MARGIN_RELIEF

    for margin, floor in MARGIN_RELIEF:
        assert margin in OPTIMISER_FIELDS, margin
        assert 0 <= floor < getattr(WALKABLE, margin), margin


def _infeasible_below(monkeypatch, robust_gait1_path, calls, feasible, knots_help=False,
                      feasible_on=None):
    """Make the faked optimiser write an infeasible gait file (as the real one does, with its
    design margins and knots) and fail, unless ``feasible(margins)``, or, with ``knots_help``,
    unless it is run on knots other than the paper's, or unless ``feasible_on(margins, knots)``
    if that is given."""
    import json

    from optimise.problem import WALKABLE
    from validate import design
    from validate.gait_source import GaitSourceError

    copying = design.run_optimiser

    def optimiser(gait, speed, out, *, margins, **kwargs):
        if feasible_on is not None:
            found = feasible_on(margins, kwargs.get("knots"))
        else:
            found = feasible(margins) or (knots_help and kwargs.get("knots") is not None)
        if found:
            return copying(gait, speed, out, margins=margins, **kwargs)
        calls.append(("infeasible", dict(margins), None, kwargs.get("knots")))
        doc = json.loads(Path(robust_gait1_path).read_text())
        doc["solver"].update(status="infeasible", binding=["torque", "clearance"],
                             design_margins={**WALKABLE.margins(), **margins})
        Path(out).write_text(json.dumps(doc))
        raise GaitSourceError("no feasible gait")

    monkeypatch.setattr(design, "run_optimiser", optimiser)


def test_where_no_gait_is_feasible_the_relief_margin_is_lowered_and_recorded(
        monkeypatch, tmp_path, robust_gait1_path):
    import json

    from optimise.problem import WALKABLE
    from validate.design import MARGIN_RELIEF, design_speed

    margin, floor = MARGIN_RELIEF[0]
    calls = _fake_loop(monkeypatch, robust_gait1_path, lambda start, margins, split: set())
    _infeasible_below(monkeypatch, robust_gait1_path, calls,
                      lambda margins: margins.get(margin) == floor)
    result = design_speed(1, 0.8, profile="walkable", out=tmp_path / "out.json")
    # The paper's knots (the gait file's 4 and 2), then each refinement, then the relief.
    assert [c[:2] for c in calls] == [("infeasible", {})] * 4 + [(None, {margin: floor})]
    assert [c[3] for c in calls] == [None, (5, 3), (6, 2), (6, 3), None]
    assert result.validated and result.rounds == 2 and result.margins == {margin: floor}
    assert result.knots is None
    assert result.raises == () and result.first_start == "cold"
    (lowered,) = result.lowered
    assert (lowered.round, lowered.margin, lowered.before, lowered.after) == \
        (1, margin, getattr(WALKABLE, margin), floor)
    assert lowered.because == ("no feasible gait (infeasible; binding torque, clearance)",)
    design_entry = json.loads((tmp_path / "out.json").read_text())["design"]
    assert design_entry["lowered"] == [{"round": 1, "margin": margin, "from": getattr(WALKABLE, margin),
                                        "to": floor, "because": list(lowered.because)}]
    assert design_entry["raised"] == []


def test_a_relief_that_leaves_no_feasible_gait_either_ends_the_loop(monkeypatch, tmp_path,
                                                                    robust_gait1_path):
    from validate.design import MARGIN_RELIEF, design_speed

    margin, floor = MARGIN_RELIEF[0]
    calls = _fake_loop(monkeypatch, robust_gait1_path, lambda start, margins, split: set())
    _infeasible_below(monkeypatch, robust_gait1_path, calls, lambda margins: False)
    result = design_speed(1, 0.9, profile="walkable", out=tmp_path / "out.json")
    # Each split: the profile's margins, then the relief, each on the paper's knots and on every
    # refinement; then nothing is left to lower.
    assert [c[1] for c in calls] == ([{}] * 4 + [{margin: floor}] * 4) * 2
    assert not result.feasible and result.path is None
    assert [(r.margin, r.after) for r in result.lowered] == [(margin, floor)]
    assert result.infeasible["status"] == "infeasible"


def test_a_loop_run_again_with_the_relief_replays_the_runs_that_found_no_gait(
        monkeypatch, tmp_path, robust_gait1_path):
    from validate.design import MARGIN_RELIEF, FailedAttempts, design_speed

    margin, floor = MARGIN_RELIEF[0]
    calls = _fake_loop(monkeypatch, robust_gait1_path, lambda start, margins, split: set())
    _infeasible_below(monkeypatch, robust_gait1_path, calls,
                      lambda margins: margins.get(margin) == floor)
    fresh = design_speed(1, 0.8, profile="walkable", out=tmp_path / "fresh.json")
    calls.clear()
    failed_runs = FailedAttempts()
    first = design_speed(1, 0.8, profile="walkable", out=tmp_path / "first.json", relief=False,
                         failed_runs=failed_runs)
    # One run per split and knot count, each recorded.
    assert not first.feasible and len(failed_runs) == 8
    assert [c[1] for c in calls] == [{}] * 8
    calls.clear()
    again = design_speed(1, 0.8, profile="walkable", out=tmp_path / "again.json",
                         failed_runs=failed_runs)
    # Only the relief's run is solved; the profile's is replayed, with the same outcome.
    assert [c[:2] for c in calls] == [(None, {margin: floor})]
    assert (again.validated, again.rounds, again.margins, again.lowered) == \
        (fresh.validated, fresh.rounds, fresh.margins, fresh.lowered)
    assert (tmp_path / "again.json").read_text() == (tmp_path / "fresh.json").read_text()


def test_a_failed_run_is_known_by_everything_it_was_run_with(tmp_path):
    from validate.design import FailedAttempts
    from validate.gait_source import GaitSourceError

    warm = tmp_path / "warm.json"
    warm.write_text("{}")
    key = dict(profile="walkable", margins={"torque_margin": 0.05}, warm_start=warm, split=None)
    failed_runs = FailedAttempts()
    out = tmp_path / "attempt.json"
    out.write_text('{"feasible": false}')
    failed_runs.remember(FailedAttempts.key(1, 0.8, **key), out, "no feasible gait")
    out.unlink()
    with pytest.raises(GaitSourceError, match="^no feasible gait$"):
        failed_runs.replay(FailedAttempts.key(1, 0.8, **key), out)
    assert out.read_text() == '{"feasible": false}'
    # Any other input is another run: nothing replayed.
    others = [FailedAttempts.key(2, 0.8, **key), FailedAttempts.key(1, 0.85, **key),
              FailedAttempts.key(1, 0.8, **{**key, "margins": {}}),
              FailedAttempts.key(1, 0.8, **{**key, "split": "closed_form"}),
              FailedAttempts.key(1, 0.8, **{**key, "warm_start": None})]
    warm.write_text('{"other": 1}')
    others.append(FailedAttempts.key(1, 0.8, **key))
    for other in others:
        failed_runs.replay(other, tmp_path / "nothing.json")
    assert not (tmp_path / "nothing.json").exists()


def test_where_the_papers_knots_leave_no_gait_the_loop_tries_more_and_keeps_the_best(
        monkeypatch, tmp_path, robust_gait1_path):
    import json

    from validate.design import KNOT_REFINEMENTS, design_speed

    def verdicts(start, margins, split):
        knots = calls[-1][3]
        if knots == (6, 2):  # the best of the refinements; it walks once the descent is up
            return set() if margins else {"impact: touchdown time"}
        return {"impact: touchdown time", "slip: rear/swing foot speed"}

    calls = _fake_loop(monkeypatch, robust_gait1_path, verdicts)
    _infeasible_below(monkeypatch, robust_gait1_path, calls, lambda margins: False,
                      knots_help=True)
    result = design_speed(1, 0.8, profile="walkable", out=tmp_path / "out.json")
    # Round 1: the paper's knots (none feasible), then every refinement of its 4 and 2 knots
    # (none passed); round 2 raises a margin on the knots kept, from round 1's gait.
    refinements = [(4 + ss, 2 + ds) for ss, ds in KNOT_REFINEMENTS]
    assert [c[3] for c in calls] == [None, *refinements, (6, 2)]
    assert calls[-1][:2] == ("round1.json", {"min_landing_descent": LANDING_DESCENT})
    assert result.validated and result.rounds == 2 and result.lowered == ()
    assert result.knots == {"round": 1, "from": [4, 2], "to": [6, 2],
                            "because": ["no feasible gait (infeasible; binding torque, clearance)"]}
    doc = json.loads((tmp_path / "out.json").read_text())
    assert doc["design"]["knots"] == result.knots
    assert (doc["solver"]["n_ss"], doc["solver"]["n_ds"]) == (6, 2)


def test_a_refinement_that_passes_ends_the_search(monkeypatch, tmp_path, robust_gait1_path):
    from validate.design import KNOT_REFINEMENTS, design_speed

    calls = _fake_loop(monkeypatch, robust_gait1_path, lambda start, margins, split: set())
    _infeasible_below(monkeypatch, robust_gait1_path, calls, lambda margins: False,
                      knots_help=True)
    result = design_speed(1, 0.8, profile="walkable", out=tmp_path / "out.json")
    first = (4 + KNOT_REFINEMENTS[0][0], 2 + KNOT_REFINEMENTS[0][1])
    assert [c[3] for c in calls] == [None, first]
    assert result.validated and result.rounds == 1 and result.knots["to"] == list(first)


def test_a_raise_that_leaves_no_gait_on_the_rounds_knots_is_solved_on_the_other_counts(
        monkeypatch, tmp_path, robust_gait1_path):
    import json

    from validate.design import design_speed

    def verdicts(start, margins, split):
        knots = calls[-1][3]
        if knots == (6, 2):
            return set() if margins else {"impact: touchdown time", "slip: rear/swing foot speed"}
        return {"impact: touchdown time"}

    calls = _fake_loop(monkeypatch, robust_gait1_path, verdicts)
    # The paper's knots: no gait; 5,3 only without a raise; 6,2 always (6,3 never).
    _infeasible_below(monkeypatch, robust_gait1_path, calls, None,
                      feasible_on=lambda margins, knots: knots == (6, 2)
                      or (knots == (5, 3) and not margins))
    result = design_speed(1, 0.8, profile="walkable", out=tmp_path / "out.json")
    knots = [c[3] for c in calls]
    # Round 1 keeps 5,3 (one check failed, against two on 6,2); round 2's raise has no gait on
    # 5,3, and on the other counts walks on 6,2.
    assert knots == [None, (5, 3), (6, 2), (6, 3), (5, 3), (6, 2)]
    assert calls[-1][:2] == ("round1.json", {"min_landing_descent": LANDING_DESCENT})
    assert result.validated and result.rounds == 2
    assert result.knots == {"round": 2, "from": [4, 2], "to": [6, 2],
                            "because": ["no feasible gait (infeasible; binding torque, clearance)"]}
    assert json.loads((tmp_path / "out.json").read_text())["design"]["knots"] == result.knots
