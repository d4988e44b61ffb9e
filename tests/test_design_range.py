"""The validated-range map (design.range) on scripted designs: the chains' order and warm starts,
the document and the gait files it writes (the same bytes for the same designs), the contiguous
ranges, and the figure (design.figure)."""

import json

import numpy as np
import pytest

from design import range as design_range
from design.figure import figure_title, plot_validated_range
from design.speed import DesignStatus, SpeedDesign
from gaitspec.atomic import read_json
from optimise.parameters import DEFAULT_ROBOT
from optimise.problem import WALKABLE


def test_the_chains_start_at_the_anchor_and_walk_out():
    assert design_range.chain_order([0.2, 0.25, 0.3, 0.35], None) == (0.3, [0.35], [0.25, 0.2])
    assert design_range.chain_order([0.2, 0.25, 0.3], 0.2) == (0.2, [0.25, 0.3], [])
    with pytest.raises(ValueError, match="the anchor 0.22 m/s is not one of the grid speeds"):
        design_range.chain_order([0.2, 0.25], 0.22)


def test_the_contiguous_range_is_the_longest_run():
    rows = {f"{v:.2f}": {"validated": ok} for v, ok in
            [(0.2, True), (0.25, False), (0.3, True), (0.35, True), (0.4, False)]}
    assert design_range.contiguous_range(rows) == [0.3, 0.35]
    assert design_range.contiguous_range({"0.20": {"validated": False}}) is None


def test_compact_rounds_every_float_to_its_significant_digits():
    doc = {"a": [0.1234567890123456, 1e-17], "b": {"c": 3}, "d": float("inf")}
    out = design_range.compact(doc)
    assert out["a"] == [0.123456789, 1e-17] and out["b"] == {"c": 3} and out["d"] == float("inf")


def _design(gait, speed, *, feasible=True, validated=False):
    row = ({"feasible": True, "validated": validated, "checks_passed": 24, "checks_total": 24,
            "cost": 500.0 + speed, "margins": {}, "ensemble": {"robots": 16, "stay_up": 16,
                                                              "passed": 12 if validated else 3}}
           if feasible else {"feasible": False, "validated": False, "stopped": "no gait"})
    return SpeedDesign(gait=gait, speed=speed,
                       status=(DesignStatus.VALIDATED if validated else DesignStatus.NOT_VALIDATED)
                       if feasible else DesignStatus.INFEASIBLE,
                       document={"gait": gait, "speed": speed} if feasible else None, row=row,
                       params=np.full(3, speed), grid=(11, 31))


def test_the_range_designs_each_speed_from_its_chains_last_feasible_one(monkeypatch, tmp_path):
    asked = []

    def fake_run(request):
        asked.append((request.gait, request.speed, None if request.warm is None else request.warm[0]))
        return _design(request.gait, request.speed, feasible=request.speed != 0.25,
                       validated=request.speed >= 0.3)

    monkeypatch.setattr(design_range.SpeedRequest, "run", fake_run)
    settings = design_range.RangeSettings(robot=DEFAULT_ROBOT, profile=WALKABLE, profile_name="walkable")
    out = tmp_path / "range.json"
    stale = tmp_path / "gaits" / "gait1_v0.250_walkable.json.gz"   # an earlier run's design
    stale.parent.mkdir()
    stale.write_bytes(b"")
    doc = design_range.run_range(settings, [1], [0.2, 0.25, 0.3, 0.35], out=out,
                                 gait_dir=tmp_path / "gaits", progress=False)
    # The anchor 0.3 once, then up and down from its design: 0.2 starts from 0.3's design, past
    # the infeasible 0.25.
    assert asked == [(1, 0.3, None), (1, 0.35, 0.3), (1, 0.25, 0.3), (1, 0.2, 0.3)]
    entry = doc["gaits"]["1"]
    assert entry["validated_range"] == [0.3, 0.35] and entry["feasible_range"] == [0.3, 0.35]
    assert list(entry["speeds"]) == ["0.20", "0.25", "0.30", "0.35"]
    assert read_json(out) == json.loads(json.dumps(doc))
    written = sorted(p.name for p in (tmp_path / "gaits").iterdir())
    assert written == ["gait1_v0.200_walkable.json.gz", "gait1_v0.300_walkable.json.gz",
                       "gait1_v0.350_walkable.json.gz"]   # not the stale one of the infeasible 0.25
    assert read_json(tmp_path / "gaits" / written[0]) == {"gait": 1, "speed": 0.2}
    assert entry["speeds"]["0.30"]["gait_file"] == str(tmp_path / "gaits" / written[1])
    # The same designs write the same bytes.
    first = {p.name: p.read_bytes() for p in (tmp_path / "gaits").iterdir()}
    design_range.run_range(settings, [1], [0.2, 0.25, 0.3, 0.35], out=out,
                           gait_dir=tmp_path / "gaits", progress=False)
    assert {p.name: p.read_bytes() for p in (tmp_path / "gaits").iterdir()} == first


def test_the_figure_draws_every_row_and_names_another_robot(tmp_path):
    doc = {"profile": "walkable", "steps": 10, "ensemble_size": 16, "gaits": {"1": {
        "validated_range": None, "speeds": {
            "0.30": {"feasible": True, "validated": False, "checks_passed": 24, "checks_total": 24},
            "0.35": {"feasible": False, "validated": False}}}}}
    path = plot_validated_range(doc, tmp_path / "f.png")
    assert path.stat().st_size > 1000
    assert "16 robots with model errors" in figure_title(doc)
    assert "knee 12.5 N·m" in figure_title(dict(doc, torque_limits={"knee": 12.5}))
