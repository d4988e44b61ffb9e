"""validate range's bookkeeping (validate.speed_range) and its figure (validate.range_figure),
on made-up documents."""

import pytest

from validate.range_figure import plot_validated_range
from validate.speed_range import contiguous_range, design_order


def _rows(pattern):
    return {f"{v:.2f}": {"validated": ok, "feasible": True} for v, ok in pattern}


def test_contiguous_range_is_the_longest_run():
    rows = _rows(((0.2, True), (0.25, False), (0.3, True), (0.35, True), (0.4, True),
                  (0.45, False), (0.5, True)))
    assert contiguous_range(rows) == [0.3, 0.4]
    assert contiguous_range(rows, "feasible") == [0.2, 0.5]
    assert contiguous_range({"0.20": {"validated": False}}) is None
    # A tie keeps the lower run.
    assert contiguous_range(_rows(((0.2, True), (0.25, False), (0.3, True)))) == [0.2, 0.2]


def test_the_figure_is_drawn_from_a_document(tmp_path):
    doc = {"profile": "walkable", "steps": 10, "gaits": {
        "1": {"speeds": _rows(((0.3, True), (0.35, True), (0.4, False))),
              "validated_range": [0.3, 0.35]},
        "2": {"speeds": _rows(((0.5, False),)), "validated_range": None}}}
    paper = {"gaits": {"1": {"speeds": {"0.30": {"feasible": True}}}}}
    path = plot_validated_range(doc, tmp_path / "range.png", paper=paper)
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and path.stat().st_size > 5000
    assert not [p for p in tmp_path.iterdir() if "tmp" in p.name]


def test_the_figure_names_a_robot_with_other_torque_limits():
    from validate.range_figure import figure_title

    doc = {"steps": 10, "gaits": {}}
    assert figure_title(doc) == ("Validated in MuJoCo (every check over 10 steps) against "
                                 "feasible; x: tried, not so")
    doc["torque_limits"] = {"knee": 12.5}
    assert figure_title(doc).endswith("\nrobot with knee 12.5 N·m instead of Table IV's")


def test_design_order_works_outward_from_the_anchor():
    grid = [0.2, 0.25, 0.3, 0.35, 0.4]
    assert design_order(grid) == [(0.3, 0), (0.35, 1), (0.4, 1), (0.25, -1), (0.2, -1)]
    assert design_order(grid, 0.2) == [(0.2, 0), (0.25, 1), (0.3, 1), (0.35, 1), (0.4, 1)]
    assert design_order(grid[:4]) == [(0.3, 0), (0.35, 1), (0.25, -1), (0.2, -1)]
    assert design_order([]) == []
    with pytest.raises(ValueError, match="the anchor 0.33 m/s is not one of the grid speeds"):
        design_order(grid, 0.33)


def test_the_commanded_torque_is_what_the_actuators_apply_below_their_limits(robust_gait1_path):
    import numpy as np

    from validate.gaitfile import load_gait_file
    from validate.replay import ReplayOptions, replay
    from validate.speed_range import AT_LIMIT_FRACTION, commanded_torque, torque_demand

    plan = load_gait_file(robust_gait1_path)
    # Planned torques sent at 1.6 times: some joints must reach their limits.
    options = ReplayOptions(steps=3, feedforward_scale=1.6)
    trace = replay(plan, options)
    asked = commanded_torque(trace)
    limit = trace.torque_limit
    free = np.abs(trace.torque) < limit * (1 - 1e-3)
    # Below the limits MuJoCo's actuators apply exactly the command (their own computation).
    np.testing.assert_allclose(asked[free], trace.torque[free], atol=1e-6)
    clamped = np.abs(trace.torque) >= limit * (1 - AT_LIMIT_FRACTION)
    assert clamped.any() and np.all(np.abs(asked[clamped]) >= limit[np.nonzero(clamped)[1]] - 1e-9)
    demand = torque_demand(trace)
    assert demand
    for name, d in demand.items():
        assert d["median_at_limit"] >= d["limit"] and d["peak"] >= d["median_at_limit"]
        assert d["ds_time"] + d["ss_time"] > 0


def _script_range(monkeypatch, *, feasible, validated, relieved=lambda v, start: False,
                  torque_limits=()):
    """run_range with the design loop and the judge scripted: ``feasible(speed, start)`` and
    ``validated(speed, start)`` decide, ``start`` being the warm start's file name (None: cold);
    with the relief margins allowed, ``relieved(speed, start)`` also makes a gait, with the
    first ``MARGIN_RELIEF`` margin lowered. Returns the list of (speed, start) of every design
    call, in order, (speed, start, "relief") for those that allowed the relief."""
    import json
    from pathlib import Path

    from validate import speed_range
    from validate.design import MARGIN_RELIEF, DesignResult, Raise

    calls = []
    expected_limits = torque_limits

    def design(gait, speed, *, profile, out, max_rounds, warm_start, relief, failed_runs, options,
               log):
        assert options.torque_limits == torque_limits
        start = None if warm_start is None else Path(warm_start).name
        calls.append((speed, start, "relief") if relief else (speed, start))
        ok = feasible(speed, start)
        lowered = ()
        if not ok and relief and relieved(speed, start):
            ok, (margin, floor) = True, MARGIN_RELIEF[0]
            lowered = (Raise(round=1, margin=margin, before=0.1, after=floor,
                             because=("no feasible gait",)),)
        if ok:
            Path(out).write_text(json.dumps({"solver": {"P": [speed], "grid": [11, 31]},
                                             "cost": 1.0, "start": start}))
        return DesignResult(gait=gait, speed=speed, profile=profile, rounds=1, feasible=ok,
                            path=Path(out) if ok else None, validation=None,
                            first_start="warm" if ok else None,
                            infeasible=None if ok else {"status": "infeasible", "binding": []},
                            lowered=lowered,
                            margins={r.margin: r.after for r in lowered})

    def judge(path, *, ensemble, clock="event", torque_limits=()):
        assert torque_limits == expected_limits
        doc = json.loads(Path(path).read_text())
        ok = validated(doc["solver"]["P"][0], doc["start"])
        return {"validated": ok, "checks_passed": 2 if ok else 1, "checks_total": 2,
                "failed": [] if ok else [{"check": "x", "measured": "", "tolerance": ""}],
                "strict": {"checks_passed": 1, "checks_total": 2}, "weak_plan_fails": True,
                "ensemble_pass_fraction": 0.0 if ok else None,
                "ensemble_stay_up_fraction": 0.5 if ok else None, "torque_demand": {}, "cost": 1.0}

    monkeypatch.setattr(speed_range, "design_speed", design)
    monkeypatch.setattr(speed_range, "judge_speed", judge)
    return calls


def test_the_range_designs_outward_and_takes_a_second_look(monkeypatch, tmp_path):
    import json

    from validate import speed_range

    # 0.30 (the anchor) has no gait from the seeds; from 0.25 it has one.
    calls = _script_range(monkeypatch, feasible=lambda v, start: not (v == 0.3 and start is None),
                          validated=lambda v, start: True)
    doc = speed_range.run_range([1], [0.2, 0.25, 0.3, 0.35], out=tmp_path / "range.json",
                                gait_dir=tmp_path, log=lambda line: None)
    # The anchor first (cold), then faster, then slower speeds; the anchor's failure leaves its
    # neighbours to start cold; then the anchor again from its first feasible neighbour.
    # Each design without a gait is tried again with the relief margins, and so is its second
    # look.
    assert calls == [(0.3, None), (0.3, None, "relief"), (0.35, None), (0.25, None),
                     (0.2, "gait1_v0.250.json"), (0.3, "gait1_v0.250.json", "relief")]
    rows = rows_of(doc)
    assert rows["0.30"]["feasible"] and rows["0.30"]["second_look"]
    assert rows["0.30"]["warm_start"] == 0.25 and rows["0.20"]["warm_start"] == 0.25
    assert doc["gaits"]["1"]["validated_range"] == [0.2, 0.35]
    assert json.loads((tmp_path / "range.json").read_text())["anchor"] == 0.3


def test_a_feasible_speed_that_did_not_validate_gets_a_second_look_kept_only_if_it_validates(
        monkeypatch, tmp_path):
    import json

    from validate import speed_range

    # The anchor (0.30) validates only from 0.35's gait; 0.20 validates from nowhere.
    calls = _script_range(monkeypatch, feasible=lambda v, start: True,
                          validated=lambda v, start: v != 0.2 and (
                              v != 0.3 or start == "gait1_v0.350.json"))
    doc = speed_range.run_range([1], [0.2, 0.25, 0.3, 0.35], out=tmp_path / "range.json",
                                gait_dir=tmp_path, log=lambda line: None)
    # 0.20 started from 0.25, did not validate, and is designed again through the stepping
    # stone 0.225 (no better: the first design kept), and gets no second look; the anchor gets
    # one from 0.25 (no gait that validates: not kept), then from 0.35 (kept).
    assert calls[4:6] == [(0.225, "gait1_v0.250.json"), (0.2, "gait1_v0.225.json")]
    assert calls[6:] == [(0.3, "gait1_v0.250.json"), (0.3, "gait1_v0.350.json")]
    assert json.loads((tmp_path / "gait1_v0.200.json").read_text())["start"] == "gait1_v0.250.json"
    rows = rows_of(doc)
    assert "stepping_stone" not in rows["0.20"]
    assert rows["0.30"]["validated"] and rows["0.30"]["second_look"]
    assert rows["0.30"]["warm_start"] == 0.35 and "second_look" not in rows["0.20"]
    kept = json.loads((tmp_path / "gait1_v0.300.json").read_text())
    assert kept["start"] == "gait1_v0.350.json"
    assert doc["gaits"]["1"]["validated_range"] == [0.25, 0.35]


def rows_of(doc):
    return doc["gaits"]["1"]["speeds"]


def test_the_stepping_stone_is_halfway_and_only_for_a_full_step():
    from validate.speed_range import MIN_CONTINUATION_STEP, stepping_stone

    assert stepping_stone(0.8, 0.75) == 0.775
    assert stepping_stone(0.2, 0.25) == 0.225
    assert stepping_stone(0.3, 0.3 + 2 * MIN_CONTINUATION_STEP) == 0.325
    assert stepping_stone(0.2, 0.2 + MIN_CONTINUATION_STEP) is None


def test_a_speed_that_validates_only_through_its_stepping_stone_keeps_that_design(
        monkeypatch, tmp_path):
    import json

    from validate import speed_range

    # 0.40 has no gait from 0.30's; 0.35 validates only from the stone 0.325's gait.
    calls = _script_range(
        monkeypatch, feasible=lambda v, start: not (v == 0.4 and start == "gait1_v0.300.json"),
        validated=lambda v, start: v != 0.35 or start == "gait1_v0.325.json")
    doc = speed_range.run_range([1], [0.3, 0.35, 0.4], out=tmp_path / "range.json",
                                gait_dir=tmp_path, anchor=0.3, log=lambda line: None)
    # 0.35 from 0.30 fails, then the stone 0.325 from 0.30, then 0.35 from the stone
    # (validated: kept); 0.40 starts from that design and needs no stone.
    assert calls == [(0.3, None), (0.35, "gait1_v0.300.json"), (0.325, "gait1_v0.300.json"),
                     (0.35, "gait1_v0.325.json"), (0.4, "gait1_v0.350.json")]
    row = rows_of(doc)["0.35"]
    assert row["validated"] and row["warm_start"] == 0.3
    assert row["stepping_stone"] == {"speed": 0.325, "validated": False, "checks_passed": None}
    kept = json.loads((tmp_path / "gait1_v0.350.json").read_text())
    assert kept["start"] == "gait1_v0.325.json"
    assert doc["gaits"]["1"]["validated_range"] == [0.3, 0.4]


def test_lowered_margins_are_the_last_resort_after_the_stepping_stone(monkeypatch, tmp_path):
    from validate import speed_range
    from validate.design import MARGIN_RELIEF

    # 0.40 has no gait from any start with the profile's margins; with the relief it has one.
    calls = _script_range(monkeypatch, feasible=lambda v, start: v != 0.4,
                          validated=lambda v, start: True, relieved=lambda v, start: True)
    doc = speed_range.run_range([1], [0.3, 0.35, 0.4], out=tmp_path / "range.json",
                                gait_dir=tmp_path, anchor=0.3, log=lambda line: None)
    assert calls[2:] == [(0.4, "gait1_v0.350.json"), (0.375, "gait1_v0.350.json"),
                         (0.4, "gait1_v0.375.json"), (0.4, "gait1_v0.350.json", "relief")]
    row = rows_of(doc)["0.40"]
    margin, floor = MARGIN_RELIEF[0]
    assert row["validated"] and row["margins"] == {margin: floor}
    assert row["lowered"] == [{"round": 1, "margin": margin, "from": 0.1, "to": floor,
                               "because": ["no feasible gait"]}]
    assert rows_of(doc)["0.35"]["lowered"] == [] and "lowered" not in rows_of(doc)["0.35"]["margins"]
    assert doc["gaits"]["1"]["validated_range"] == [0.3, 0.4]


def test_a_range_for_other_torque_limits_designs_and_judges_on_that_robot(monkeypatch, tmp_path):
    import json

    from validate import speed_range

    limits = (("knee", 12.5),)
    _script_range(monkeypatch, feasible=lambda v, start: True, validated=lambda v, start: True,
                  torque_limits=limits)
    doc = speed_range.run_range([1], [0.75, 0.8], out=tmp_path / "range.json", gait_dir=tmp_path,
                                torque_limits=limits, log=lambda line: None)
    assert doc["torque_limits"] == {"knee": 12.5}
    assert json.loads((tmp_path / "range.json").read_text())["torque_limits"] == {"knee": 12.5}
    # Table IV's robot: no such entry, as in the committed range.
    _script_range(monkeypatch, feasible=lambda v, start: True, validated=lambda v, start: True)
    doc = speed_range.run_range([1], [0.75], out=tmp_path / "plain.json", gait_dir=tmp_path,
                                log=lambda line: None)
    assert "torque_limits" not in doc
