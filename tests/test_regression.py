"""Feasibility regression against the committed golden table (reports/golden_feasibility.json)
and its MuJoCo verdicts (reports/golden_validation.json).

Every grid speed of both gaits is re-optimised from the shipped seeds (on a 2-worker Dask
cluster) and compared with the table: the same verdict, cost within 1 %, step length and T_DS
within the tolerances of optimise.table; the slowest, middle and fastest feasible speeds of each
gait are replayed in MuJoCo again and must give the golden verdict (and, where the golden replay
stayed up, its count of passed checks to one: a fallen replay's count follows the fall, which
rounding moves). A deliberately perturbed problem must be caught.
"""

import dataclasses
import json
from pathlib import Path

import pytest

from gaitspec import VALIDATION_TABLE_SCHEMA, gait_file_name
from optimise.feasibility import read_feasibility
from optimise.parameters import DEFAULT_ROBOT, ActuatorLimits
from optimise.table import compare_with_golden, marginal_rows, solve_grid, write_gait_files
from validate.table import validate_row

GOLDEN = Path(__file__).resolve().parents[1] / "reports" / "golden_feasibility.json"
GOLDEN_VALIDATION = GOLDEN.with_name("golden_validation.json")


@pytest.fixture(scope="module")
def golden():
    return read_feasibility(GOLDEN)


@pytest.fixture(scope="module")
def golden_validation():
    return json.loads(GOLDEN_VALIDATION.read_text())


@pytest.fixture(scope="module")
def fresh(golden, dask_client):
    speeds = [float(v) for v in golden["gaits"]["1"]["speeds"]]
    return solve_grid([1, 2], sorted(speeds), client=dask_client)


def test_golden_table_is_complete(golden, golden_validation):
    assert golden["method"] == "cold solve per speed from the shipped seeds"
    assert golden_validation["schema"] == VALIDATION_TABLE_SCHEMA
    assert golden_validation["feasibility"] == "reports/golden_feasibility.json"
    for gait in ("1", "2"):
        rows = golden["gaits"][gait]["speeds"]
        assert len(rows) >= 20 and min(map(float, rows)) <= 0.1 and max(map(float, rows)) >= 1.2
        assert any(r["feasible"] for r in rows.values()) and not all(r["feasible"] for r in rows.values())
        # The optimiser's table holds no verdict of the validator's, whose file covers every row.
        assert not any("validated" in r for r in rows.values())
        assert set(golden_validation["gaits"][gait]["speeds"]) == set(rows)


def test_every_grid_speed_reproduces_the_golden_table(golden, fresh):
    moved = compare_with_golden(golden, fresh)
    assert not moved, "\n".join(moved)


def representative(golden, gait):
    """The slowest, middle and fastest feasible speeds whose verdict does not tip on rounding."""
    marginal = marginal_rows(golden)[gait]
    ok = sorted(float(v) for v, r in golden["gaits"][str(gait)]["speeds"].items()
                if r["feasible"] and v not in marginal)
    return sorted({ok[0], ok[len(ok) // 2], ok[-1]})


def test_the_golden_table_lists_the_speeds_that_tip_on_rounding_and_does_not_rely_on_them(golden):
    # make golden solves each row again from five perturbed starts and records what they gave.
    for gait in ("1", "2"):
        rows = golden["gaits"][gait]["speeds"]
        assert all(r["rounding"]["draws"] == 5 for r in rows.values())
    marginal = marginal_rows(golden)
    for gait, rows in marginal.items():
        for key, row in rows.items():
            print(f"gait {gait} at {key} m/s is marginal: {', '.join(row['rounding']['statuses'])}; "
                  f"binding {', '.join(row['binding'])}")
    # A marginal row is not compared: a flip there is the rounding's, not a regression.
    doctored = json.loads(json.dumps(golden))
    row = next(iter(doctored["gaits"]["1"]["speeds"].values()))
    row["rounding"] = {"draws": 5, "agree": False, "statuses": ["feasible", "infeasible"],
                       "cost_spread": 0.0}
    assert next(iter(marginal_rows(doctored)[1])) == next(iter(doctored["gaits"]["1"]["speeds"]))


@pytest.mark.parametrize("gait", [1, 2])
def test_representative_speeds_revalidate_as_in_the_golden_table(golden, golden_validation, fresh, gait,
                                                                 tmp_path):
    write_gait_files({gait: fresh[gait]}, tmp_path)
    for speed in representative(golden, gait):
        old = golden_validation["gaits"][str(gait)]["speeds"][f"{speed:.2f}"]
        new = validate_row(tmp_path / gait_file_name(gait, speed), golden_validation["validation_steps"])
        assert new["validated"] == old["validated"], (
            f"gait {gait} at {speed:.2f} m/s: MuJoCo verdict moved {old['validated']} -> {new['validated']}")
        assert _fell(new) == _fell(old), f"gait {gait} at {speed:.2f} m/s: fell {_fell(old)} -> {_fell(new)}"
        if not _fell(old):   # after a fall the checks follow the fall's chaos, not the plan
            assert abs(new["checks_passed"] - old["checks_passed"]) <= 1, (
                f"gait {gait} at {speed:.2f} m/s: checks passed moved {old['checks_passed']} -> "
                f"{new['checks_passed']}")


def _fell(row) -> bool:
    """Whether a validation row's replay fell (failed a "no fall" check)."""
    return any(name.startswith("no fall:") for name in row.get("failed_checks", ()))


def test_the_net_catches_a_weaker_knee(golden, dask_client):
    """Table IV's knee limit lowered to 5 N*m must move gait 1's frontier, and be named."""
    weak = dataclasses.replace(DEFAULT_ROBOT, limits=ActuatorLimits(knee_torque=5.0))
    # Not the slowest: on the weaker knee its solve tips on rounding (tests/test_rounding.py).
    speeds = representative(golden, 1)[1:]
    results = solve_grid([1], speeds, robot=weak, client=dask_client)
    moved = compare_with_golden(golden, results)
    assert any(m.startswith("gait 1: feasible frontier moved") for m in moved), moved
    assert any(m.startswith(f"gait 1 at {speeds[-1]:.2f} m/s:") for m in moved), moved


def test_compare_names_gait_speed_and_old_and_new_values(golden, fresh):
    doctored = json.loads(json.dumps(golden))
    row = next(r for r in doctored["gaits"]["2"]["speeds"].values() if r["feasible"])
    key = next(k for k, r in doctored["gaits"]["2"]["speeds"].items() if r is row)
    row["cost"] *= 1.05
    moved = compare_with_golden(doctored, {2: fresh[2]})
    assert any(m.startswith(f"gait 2 at {key} m/s: cost moved {row['cost']:.1f} -> ") for m in moved), moved
