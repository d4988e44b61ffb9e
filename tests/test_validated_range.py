"""Regression of the validated speed range (reports/validated_range.json and its gait files,
reports/gaits/, from design range): every designed speed's committed gait file, judged again as
the designer judged it (design.judge), gives the table's figures exactly. The judge is
deterministic and its arithmetic MuJoCo's, so this holds bit for bit on any machine: a table
that no longer matches its files is a changed judge, or a changed file."""

from pathlib import Path

import pytest

from design.judge import ENSEMBLE, HELD_OUT_SEED, STEPS, judge, plan_of
from design.speed import verdict_row
from gaitspec import RANGE_SCHEMA
from gaitspec.atomic import read_json
from validate.gait_source import PROJECT_ROOT, range_table

RANGE = range_table()


def _document():
    return read_json(RANGE)


def test_the_document_is_complete():
    doc = _document()
    assert doc["schema"] == RANGE_SCHEMA and doc["profile"] == "walkable"
    assert doc["steps"] == STEPS and doc["ensemble_size"] == ENSEMBLE
    for gait in ("1", "2"):
        rows = doc["gaits"][gait]["speeds"]
        assert len(rows) == 15, gait   # 0.20-0.90 m/s every 0.05
        for speed, row in rows.items():
            assert {"feasible", "validated"} <= set(row), (gait, speed)
            if not row["feasible"]:
                assert not row["validated"] and row["optimiser"]["status"], (gait, speed)
                continue
            assert (PROJECT_ROOT / row["gait_file"]).is_file(), (gait, speed)
            assert {"margins", "raised", "rounds", "ensemble", "long_delay", "radii", "held_out"} <= set(row)
            assert row["held_out"]["robots"] == ENSEMBLE and row["held_out"]["seed"] == HELD_OUT_SEED
            assert "wall_time" not in row, "a machine's timing in the committed document"
            if row["validated"]:
                assert row["weak_plan_fails"], f"gait {gait} at {speed}: a weak plan walked"
                assert row["long_delay"]["checks_passed"] == row["long_delay"]["checks_total"]
            else:
                assert row["failed"], f"gait {gait} at {speed}: not validated, no cause given"


def _designed():
    if not RANGE.is_file():
        return []
    doc = _document()
    return [(int(g), float(v)) for g, entry in doc["gaits"].items()
            for v, row in entry["speeds"].items() if row["feasible"]]


CASES = _designed()


@pytest.mark.parametrize("gait,speed", CASES, ids=[f"gait{g}-{v:.2f}" for g, v in CASES])
def test_each_designed_gait_file_gives_the_tables_verdict(gait, speed):
    row = _document()["gaits"][str(gait)]["speeds"][f"{speed:.2f}"]
    path = Path(row["gait_file"])
    plan = plan_of(read_json(PROJECT_ROOT / path), str(path))
    assert "wall_time" not in read_json(PROJECT_ROOT / path)["solver"], "a machine's timing in the file"
    again = verdict_row(judge(plan, workers=2))
    for key in ("validated", "checks_passed", "checks_total", "failed", "long_delay",
                "weak_plan_fails", "ensemble"):
        assert again[key] == row[key], f"gait {gait} at {speed:.2f} m/s: {key} moved"


def test_the_held_out_figures_reproduce_at_the_demos_speed():
    from design.judge import held_out

    row = _document()["gaits"]["1"]["speeds"]["0.50"]
    plan = plan_of(read_json(PROJECT_ROOT / row["gait_file"]), row["gait_file"])
    assert held_out(plan, workers=2).as_dict() == row["held_out"]
