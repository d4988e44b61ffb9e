"""The range sections of the report (design/report.py)."""

from __future__ import annotations

from design.report import actuator_section, range_section, write_section
from gaitspec.atomic import write_json_atomic


def _row(validated=False, passed=24, cost=600.0, failed=(), ensemble=None, radii=None, margins=None):
    return {"feasible": True, "validated": validated, "checks_passed": passed, "checks_total": 24,
            "failed": [{"check": c, "measured": m} for c, m in failed],
            "long_delay": {"delay": 0.003, "checks_passed": 24, "checks_total": 24, "failed": []},
            "weak_plan_fails": True, "cost": cost, "cost_ratio": cost / 500.0,
            "ensemble": {"robots": 16, "stay_up": 16, "passed": 13 if validated else 6,
                         "failed": ensemble or {}},
            "radii": radii or {}, "margins": margins or {},
            "held_out": {"robots": 16, "stay_up": 15, "passed": 9, "seed": 777}}


def _doc(speeds, validated_range=None):
    return {"profile": "walkable", "rounds": 5, "steps": 10, "ensemble_size": 16,
            "servo": {"delay": 0.001, "long_delay": 0.003},
            "gaits": {"1": {"feasible_range": [0.5, 0.55], "validated_range": validated_range,
                            "speeds": speeds}}}


def test_a_speed_row_gives_every_figure_and_the_most_frequent_ensemble_failures_first():
    row = _row(failed=[("robustness: model-error ensemble", "16/16 stay up, 6/16 pass")],
               ensemble={"a: first by name": 1, "impact: touchdown time": 7, "feedback: share": 4,
                         "z: last by name": 2},
               radii={"delay": {"size": 6.0, "unit": "ms", "at_least": False},
                      "offsets": {"size": 4.0625, "unit": "mrad", "at_least": False},
                      "friction": {"size": 0.2632, "unit": "", "at_least": False},
                      "masses": {"size": 20.0, "unit": "%", "at_least": True}},
               margins={"min_landing_descent": 0.2})
    infeasible = {"feasible": False, "validated": False,
                  "optimiser": {"status": "not_converged", "binding": ["torque", "clearance"]}}
    lines = range_section(_doc({"0.50": row, "0.55": infeasible}))
    line = next(x for x in lines if x.startswith("| 0.50 |"))
    assert "| not validated | 24/24 | 24/24 | yes | 16/16 / 6/16 | 15/16 / 9/16 |" in line
    # The radii at two significant digits, a bound the bisection never left marked as such.
    assert "| delay 6 ms, offsets 4.1 mrad, masses ≥20 %, μ down to 0.26 |" in line
    assert "| min_landing_descent 0.2 | 600 (1.20x) |" in line
    # The ensemble's failures by how many robots failed each; the robustness row itself is not
    # repeated as a failure.
    assert line.endswith("| ensemble: impact: touchdown time 7, feedback: share 4, z: last by name 2 |")
    line = next(x for x in lines if x.startswith("| 0.55 |"))
    assert "not feasible" in line and "optimiser: not converged, binding torque, clearance" in line
    assert any("validated none (contiguous); the nominal robot passes every check at 1 of 2" in x
               for x in lines)


def test_a_validated_speed_is_marked_and_its_range_given():
    lines = range_section(_doc({"0.50": _row(validated=True)}, validated_range=[0.5, 0.5]))
    assert any("validated 0.50–0.50 m/s" in x for x in lines)
    assert "| **validated** |" in next(x for x in lines if x.startswith("| 0.50 |"))


def test_the_actuator_section_sets_the_other_robots_range_beside_table_ivs(tmp_path):
    base = _doc({"0.50": _row(), "0.55": _row()})
    variant = dict(_doc({"0.50": _row(validated=True)}, validated_range=[0.5, 0.5]),
                   torque_limits={"knee": 12.5})
    lines = actuator_section(base, variant, table="validated_range_knee12.5.json",
                             figure="figures/validated_range_knee12.5.png")
    assert lines[0] == "## What other actuators buy: knee 12.5 N·m"
    assert "`design range --torque-limit knee=12.5`" in lines[2]
    assert "| 1 | 0.50–0.55 m/s | none | 0.50–0.55 m/s | 0.50–0.50 m/s |" in lines
    # Written beside its document, set against Table IV's where that exists.
    write_json_atomic(tmp_path / "validated_range.json", base)
    write_json_atomic(tmp_path / "validated_range_knee12.5.json", variant)
    out = write_section(tmp_path / "validated_range_knee12.5.json",
                        base_path=tmp_path / "validated_range.json")
    assert out.read_text().startswith("## What other actuators buy")
    alone = write_section(tmp_path / "validated_range_knee12.5.json", base_path=tmp_path / "none.json")
    assert alone.read_text().startswith("## Validated speeds")
