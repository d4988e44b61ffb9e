"""optimise.readings: each reading flips only its own parameter, the continuation it is solved
by, the frontier read off it, and the report's section on it."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np

from optimise import readings as R
from optimise.layout import GaitLayout
from optimise.multistart import SpeedSolution
from optimise.parameters import DEFAULT_ROBOT
from optimise.problem import PAPER
from optimise.solver import SolveResult, SolveStatus

READINGS_DOC = Path(__file__).resolve().parents[1] / "reports" / "readings.json"


def _changed(a, b) -> set[str]:
    return {f.name for f in dataclasses.fields(a) if getattr(a, f.name) != getattr(b, f.name)}


def test_each_reading_changes_only_its_own_parameters():
    robot, options = R.AS_READ.apply(DEFAULT_ROBOT, PAPER)
    assert robot == DEFAULT_ROBOT and options == PAPER
    for reading in R.READINGS:
        robot, options = reading.apply(DEFAULT_ROBOT, PAPER)
        assert _changed(options, PAPER) == set(reading.options), reading.name
        changed = (_changed(robot, DEFAULT_ROBOT) - {"limits"}) | _changed(robot.limits, DEFAULT_ROBOT.limits)
        assert changed == set(reading.robot), reading.name
        assert reading.options or reading.robot


def _sol(request, feasible: bool, tag: float) -> SpeedSolution:
    layout = GaitLayout.for_gait(1)
    result = SolveResult(status=SolveStatus.FEASIBLE if feasible else SolveStatus.INFEASIBLE,
                         params=np.full(layout.n_params, tag), cost=100.0, iterations=1,
                         evaluations=1, wall_time=0.0, message="scripted", margins={"torque": 0.0},
                         solve_margins={"torque": 0.0}, binding=(), options=request.options)
    return SpeedSolution(gait=1, speed=request.speed, result=result, start="scripted",
                         wall_time=0.0, starts_tried=1)


def test_the_continuation_starts_each_speed_from_the_last_feasible_one():
    start = np.full(GaitLayout.for_gait(1).n_params, -1.0)
    chain = R.reading_chain(R.READINGS[0], start, start_grid=(21, 61))
    feasible = {0.85: True, 0.90: False, 0.95: True, 1.0: True}
    requests = [chain.send(None)]
    try:
        while True:
            r = requests[-1]
            requests.append(chain.send(_sol(r, feasible[r.speed], r.speed)))
    except StopIteration as stop:
        out = stop.value
    assert [r.speed for r in requests] == [0.85, 0.90, 0.95, 1.0]
    assert requests[0].warm[0] == 0.85 and requests[0].warm[1][0] == -1.0
    assert requests[0].warm_grid == (21, 61) and requests[0].robot.friction == 1.0
    # 0.90 failed: 0.95 starts from 0.85 without a secant; 1.0 from 0.95 with the secant
    # through 0.85 and 0.95.
    assert requests[2].warm[0] == 0.85 and requests[2].previous is None
    assert requests[3].warm[0] == 0.95 and requests[3].previous[0] == 0.85
    assert set(out) == {0.85, 0.90, 0.95, 1.0}


def _doc_row(feasible, status="feasible", margin=0.0, family="torque", cost=1600.0):
    return {"feasible": feasible, "status": status, "cost": cost, "t_ds": 0.01, "binding": [],
            "worst_margin": margin, "worst_family": family, "start": "scripted"}


def _doc(rows_by_reading):
    return {"schema": R.SCHEMA, "gait": 1, "start_speed": 0.85, "speeds": [0.9, 0.95, 1.0],
            "readings": [{"name": name, "paper": "p", "ours": "o", "flipped": "f", "rows": rows}
                         for name, rows in rows_by_reading.items()]}


def test_the_frontier_is_the_last_speed_of_an_unbroken_feasible_run():
    rows = {"0.85": _doc_row(True), "0.90": _doc_row(True), "0.95": _doc_row(False, "infeasible"),
            "1.00": _doc_row(True)}
    assert R.frontier({"rows": rows}) == 0.90
    assert R.frontier({"rows": {"0.85": _doc_row(False, "infeasible")}}) is None


def test_the_report_section_says_which_reading_restores_the_papers_frontier():
    from optimise.reproduction import readings_section

    short = _doc_row(False, "not_converged", margin=-0.00004)
    feasible = {k: _doc_row(True) for k in ("0.85", "0.90", "0.95", "1.00")}
    stuck = {"0.85": _doc_row(True), "0.90": short, "0.95": short, "1.00": _doc_row(False, "infeasible")}
    text = "\n".join(readings_section(_doc({"as read": stuck, "power": feasible})))
    assert "| as read | p | o | f | not converged (torque short by 0.00004) |" in text
    assert "| power | p | o | f | feasible, 1600.0 | feasible, 1600.0 | feasible, 1600.0 | 1.00 m/s |" in text
    assert "Flipped alone, power restores the paper's 1.0 m/s." in text
    study = {"parameters": [{"name": "knee_torque", "values": [10.0, 15.0, 20.0]}],
             "cells": [{"values": {"knee_torque": k}, "gaits": {"1": {"feasible_range": [0.1, top]}}}
                       for k, top in ((10.0, 0.85), (15.0, 1.0), (20.0, 1.15))]}
    none = "\n".join(readings_section(_doc({"as read": stuck, "power": stuck}), study))
    assert "No reading flipped alone restores the paper's 1.0 m/s" in none
    assert "reaches 1.0 m/s for gait 1 from knee torque 15 on (Table IV: 10)." in none


def test_the_committed_readings_cover_every_reading_at_every_speed():
    doc = json.loads(READINGS_DOC.read_text())
    assert doc["schema"] == R.SCHEMA and doc["gait"] == R.GAIT
    assert [r["name"] for r in doc["readings"]] == ["as read", *(r.name for r in R.READINGS)]
    keys = {f"{v:.2f}" for v in (R.START_SPEED, *R.SPEEDS)}
    for r in doc["readings"]:
        assert set(r["rows"]) == keys, r["name"]
        assert all(row["feasible"] == (row["status"] == "feasible") for row in r["rows"].values())
