"""The reproduction report: its comparison of the two double-support splits and its section on
the lower envelope (optimise.reproduction), and Fig. 8's marking of collapsed double supports
(optimise.report)."""

import json
from pathlib import Path

import pytest

from optimise.report import collapse_fraction, double_support_collapsed
from optimise.reproduction import split_comparison


def _table(rows: dict[str, tuple[bool, float]], feasible_range) -> dict:
    speeds = {v: {"feasible": f, "cost": c} for v, (f, c) in rows.items()}
    gait = {"feasible_range": feasible_range, "speeds": speeds}
    return {"gaits": {"1": gait, "2": gait}}


def test_split_comparison_names_speeds_that_differ_and_the_cost_change():
    closed = _table({"0.50": (True, 100.0), "0.55": (True, 200.0), "0.60": (False, 300.0)},
                    [0.5, 0.55])
    constrained = _table({"0.50": (True, 100.0), "0.55": (True, 190.0), "0.60": (True, 280.0)},
                         [0.5, 0.6])
    row = split_comparison(closed, constrained)[2]
    assert row.startswith("| 1 | 0.50–0.55 m/s (2 speeds) | 0.50–0.60 m/s (3 speeds) |")
    assert "0.60 (constrained only)" in row
    assert "equal (within 0.1 %) at 1 of 2 speeds; elsewhere -5.0 % to -5.0 %" in row


def test_split_comparison_of_a_table_with_itself_reports_no_difference():
    table = _table({"0.50": (True, 100.0), "0.60": (False, 300.0)}, [0.5, 0.5])
    row = split_comparison(table, table)[3]
    assert "| none | equal (within 0.1 %) at all 1 |" in row


def test_fig8_marks_a_collapsed_double_support_and_nothing_in_the_golden_table():
    golden = json.loads(Path("reports/golden_feasibility.json").read_text())
    for gait, table in golden["gaits"].items():
        for v, row in table["speeds"].items():
            if row["feasible"]:   # shortest: gait 1 at 0.80 m/s, 4.6 % of the step
                assert not double_support_collapsed(int(gait), float(v), row), (gait, v)
    # Gait 2's collapsed branch at 0.80 m/s: T_DS 4.9 ms of a 0.56 s step (0.9 %).
    collapsed = {"t_ds": 0.0049, "step_length": 0.4501, "feasible": True}
    assert double_support_collapsed(2, 0.80, collapsed)
    assert collapse_fraction(2) == pytest.approx(0.02)


def test_the_study_section_lists_each_limit_and_gait_with_its_grid():
    from optimise.reproduction import study_section

    def gait(rng, n):
        return {"feasible_range": rng, "feasible_speeds": n,
                "speeds": {f"{0.1 * k:.2f}": {} for k in range(1, 4)}}
    study = {"grid": {"start": 0.1, "stop": 0.3, "step": 0.1},
             "parameters": [{"name": "knee_torque", "values": [5.0, 10.0]}],
             "cells": [{"values": {"knee_torque": 5.0}, "gaits": {"1": gait(None, 0), "2": gait(None, 0)}},
                       {"values": {"knee_torque": 10.0},
                        "gaits": {"1": gait([0.1, 0.3], 2), "2": gait([0.2, 0.2], 1)}}]}
    lines = study_section(study)
    assert "speed grid 0.1:0.3:0.1 m/s (3 speeds)" in "\n".join(lines)
    assert "The paper's value (Table IV) is 10 N·m." in lines
    assert "![design study](figures/study_knee_torque.png)" in lines
    # One row per limit, in order, under the table's header.
    header = lines.index("| knee_torque | gait 1: feasible speeds | gait 2: feasible speeds |")
    assert lines[header + 2:header + 4] == ["| 5 | none (0 of 3) | none (0 of 3) |",
                                            "| 10 | 0.10–0.30 m/s (2 of 3) | 0.20–0.20 m/s (1 of 3) |"]


def test_a_regenerated_report_keeps_a_gait_file_whose_only_change_is_the_wall_time(tmp_path):
    import json as _json

    from optimise.reproduction import write_unless_only_timing_changed

    path = tmp_path / "gait1_v0.90.json"
    doc = {"speed": 0.9, "cost": 1.5, "solver": {"status": "converged", "wall_time": 1.0}}
    assert write_unless_only_timing_changed(path, doc)
    before = path.read_bytes()
    # Another run of the same solve: only its wall time differs, so the file stays as it was.
    assert not write_unless_only_timing_changed(path, {**doc, "solver": {**doc["solver"], "wall_time": 2.0}})
    assert path.read_bytes() == before
    # A different gait is written.
    assert write_unless_only_timing_changed(path, {**doc, "cost": 1.6})
    assert _json.loads(path.read_text())["cost"] == 1.6


def _shape(fixed_ds, slow_landing, **row):
    base = {"fixed_ds": fixed_ds, "slow_landing": slow_landing, "options": {},
            "status": "feasible", "feasible": True, "cost": 100.0, "t_ds": 0.02,
            "landing_velocity": [2.0, -0.05], "binding": ["torque"], "worst_margin": 0.0,
            "worst_family": "torque", "solve_worst_margin": 0.0,
            "start": "shipped seed at 0.90 m/s", "starts_tried": 1}
    return {**base, **row}


def test_the_shapes_section_sets_each_problem_beside_the_free_optimum():
    from optimise.reproduction import shapes_section

    gait1 = {"free": _shape(False, False),
             "free, slow landing": _shape(False, True, cost=120.0, landing_velocity=[0.1, -0.08]),
             "T_DS = 0.12 s": _shape(True, False, cost=110.0, t_ds=0.12, binding=["torque", "timing"]),
             "T_DS = 0.12 s, slow landing": _shape(True, True, status="infeasible", feasible=False,
                                                   cost=90.0, t_ds=0.118, worst_margin=-0.0123,
                                                   worst_family="friction", solve_worst_margin=-0.01,
                                                   binding=["friction", "timing"])}
    gait2 = {"free": _shape(False, False, status="not_converged", feasible=False, cost=900.0,
                            t_ds=0.15, worst_margin=-0.0021, worst_family="zmp"),
             "free, slow landing": _shape(False, True, status="infeasible", feasible=False,
                                          cost=950.0, worst_margin=-0.3, worst_family="power",
                                          solve_worst_margin=-0.28),
             "T_DS = 0.04 s": _shape(True, False, status="infeasible", feasible=False, cost=700.0,
                                     t_ds=0.041, worst_margin=-0.05, worst_family="timing",
                                     solve_worst_margin=-0.05, binding=["timing", "zmp"]),
             "T_DS = 0.04 s, slow landing": _shape(True, True, cost=720.0, t_ds=0.04)}
    doc = {"speed": 0.9, "landing_speed_limit": 0.1, "paper_t_ds": {"1": 0.12, "2": 0.04},
           "scales": {"friction": "W; impulses m x 0.1 m/s", "timing": "0.1 s", "power": "its limit"},
           "gaits": {"1": gait1, "2": gait2}}
    text = "\n".join(shapes_section(doc))
    assert "## The paper's shapes at 0.90 m/s" in text
    assert "no feasible point was found from the starts tried" in text
    # The table: each case, its cost against the free optimum only where both are feasible.
    assert "| 1 | free | feasible | 100.0 | 0.020 | (+2.00, -0.05) | +0.00000 | torque |" in text
    assert "| 1 | T_DS = 0.12 s | feasible | 110.0 (+10.0 %) | 0.120 |" in text
    assert "| 1 | T_DS = 0.12 s, slow landing | infeasible | 90.0 | 0.118 |" in text
    assert "| 2 | T_DS = 0.04 s, slow landing | feasible | 720.0 | 0.040 |" in text
    # The readings: the paper's shape against the free optimum, and what the slow landing costs.
    assert ("Gait 1 with the paper's double support (0.12 s) is feasible at 110.0, +10.0 % against "
            "the free optimum (100.0, T_DS 0.020 s): the free optimum is the cheaper one.") in text
    assert ("With the landing under 0.1 m/s, the paper's shape: no feasible point found from the "
            "starts tried: its best point misses by 0.0100 on the solve grid (within 0.0001 "
            "would hold) and, on the re-check grid, the friction constraints by 0.0123 "
            "(scaled by W; impulses m x 0.1 m/s); binding: friction, timing.") in text
    assert ("With the landing under 0.1 m/s, the free problem is feasible at 120.0, +20.0 % against "
            "it without the limit (landing velocity (+2.00, -0.05) -> (+0.10, -0.08) m/s).") in text
    assert ("Gait 2 with the paper's double support (0.04 s): no feasible point found from the "
            "starts tried: its best point misses by 0.0500 on the solve grid (within 0.0001 "
            "would hold) and, on the re-check grid, the timing constraints by 0.0500 "
            "(scaled by 0.1 s); binding: timing, zmp. Beside it, the free solve, which ends not "
            "converged (T_DS 0.150 s).") in text
    # No cost change against a case that is not feasible.
    assert "the paper's shape is feasible at 720.0 (landing velocity" in text
    assert ("With the landing under 0.1 m/s, the free problem: no feasible point found from the "
            "starts tried: its best point misses by 0.2800 on the solve grid") in text
    assert "the power constraints by 0.3000 (scaled by its limit)" in text
    # The fixed shape only adds constraints, so a feasible one is a point of the free problem.
    assert ("The paper's shape with the slow landing (720.0) is a feasible point of the free "
            "problem with the slow landing too (fixing the double support only adds "
            "constraints), which that problem's own starts do not reach.") in text
    assert "The paper's shape (700.0)" not in text


def test_the_shapes_section_tells_an_unconverged_solve_from_an_infeasible_one():
    from optimise.reproduction import shapes_section

    t_ds = "T_DS = 0.12 s"
    rows = {"free": _shape(False, False), "free, slow landing": _shape(False, True),
            t_ds: _shape(True, False, status="not_converged", feasible=False, cost=80.0,
                         worst_margin=-0.0021, worst_family="zmp", binding=["zmp"]),
            t_ds + ", slow landing": _shape(True, True, status="recheck_failed", feasible=False,
                                            worst_margin=-0.02, worst_family="torque")}
    doc = {"speed": 0.9, "landing_speed_limit": 0.1, "paper_t_ds": {"1": 0.12, "2": 0.04},
           "scales": {"zmp": "0.1 m x W", "torque": "its limit"}, "gaits": {"1": rows}}
    text = "\n".join(shapes_section(doc))
    assert "| 1 | T_DS = 0.12 s | not converged | 80.0 |" in text
    assert ("Gait 1 with the paper's double support (0.12 s): no converged solve from the starts "
            "tried: its last point holds on the solve grid but is no optimum, and between its "
            "samples it misses the zmp constraints by 0.0021 (scaled by 0.1 m x W); binding: "
            "zmp.") in text
    assert ("the paper's shape: converged on the solve grid, but between its samples it misses "
            "the torque constraints by 0.0200 (scaled by its limit)") in text
    assert "the sthenic cost counts torque alone" in text


def _envelope_row(cost, cold, start, t_ds=0.05, feasible=True):
    return {"feasible": feasible, "cost": cost, "t_ds": t_ds, "start": start,
            "candidates": [["cold, shipped seed", cold[0], cold[1]], [start, "feasible", cost]]}


def test_the_envelope_section_lists_where_the_envelope_is_cheaper_and_the_claims_it_moved():
    from optimise.reproduction import envelope_section

    envelope = {"starts": {"profile_fractions": [0.01, 0.5], "continuation_steps": [0.05, 0.02],
                           "space_filling": {"starts": 3, "radius": 0.1, "seed": 7}},
                "gaits": {"2": {"speeds": {
                    "0.85": _envelope_row(899.5, ("feasible", 900.0), "the optimum at 0.80 m/s"),
                    "0.90": _envelope_row(547.5, ("feasible", 986.5), "T_DS fixed at 0.0161 s"),
                    "0.95": _envelope_row(700.0, ("not_converged", 800.0), "the optimum at 0.90 m/s"),
                }}}}
    claims = [("Gait 2 cheaper than gait 1", "above about 0.55 m/s", "at 9 of 9", ""),
              ("Gait 2 feasible speeds", "0.5–0.94 m/s", "0.10–0.95 m/s", "")]
    cold_claims = [("Gait 2 cheaper than gait 1", "above about 0.55 m/s", "at 3 of 9", ""),
                   ("Gait 2 feasible speeds", "0.5–0.94 m/s", "0.10–0.95 m/s", "")]
    text = "\n".join(envelope_section(envelope, claims, cold_claims))
    assert "| 2 | 0.90 | 986.5 | 547.5 | -44.5 % | 0.0500 | T_DS fixed at 0.0161 s |" in text
    assert "| 2 | 0.95 | not converged | 700.0 | - |" in text
    assert "| 2 | 0.85 |" not in text   # within 0.1 % of its cold solve
    assert "- Gait 2 cheaper than gait 1: at 3 of 9 → at 9 of 9" in text
    assert "Gait 2 feasible speeds:" not in text
    assert "fractions 0.01, 0.5 of the step time" in text
    assert "continuations of both directions on the 0.05 and 0.02 m/s grids" in text
    unchanged = "\n".join(envelope_section(envelope, cold_claims, cold_claims))
    assert "No claim's figures moved from the golden table's." in unchanged
