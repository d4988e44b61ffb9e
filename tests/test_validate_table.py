"""validate table: its own document of verdicts, the feasibility table only read."""

import copy
import json

from gaitspec import VALIDATION_TABLE_SCHEMA, gait_file_name
from gaitspec.atomic import read_json
from optimise.feasibility import with_validation
from validate.table import run, validation_table


def _feasibility():
    return {"schema": "biped-feasibility/1", "gaits": {"1": {"feasible_range": [0.5, 0.5], "speeds": {
        "0.40": {"feasible": False, "cost": 900.0},
        "0.50": {"feasible": True, "cost": 597.0}}}}}


def test_validation_table_covers_every_row_and_leaves_the_table_alone(gait1_path, tmp_path):
    (tmp_path / gait_file_name(1, 0.5)).write_text(json.dumps(read_json(gait1_path)))
    table = _feasibility()
    before = copy.deepcopy(table)
    doc = validation_table(table, tmp_path, steps=1, source="table.json")
    assert table == before
    assert doc["schema"] == VALIDATION_TABLE_SCHEMA and doc["validation_steps"] == 1
    assert doc["feasibility"] == "table.json"
    rows = doc["gaits"]["1"]["speeds"]
    assert rows["0.40"] == {"validated": False, "checks_passed": 0, "checks_total": 0, "failed_checks": []}
    row = rows["0.50"]
    assert row["checks_total"] >= 20 and row["validated"] == (not row["failed_checks"])
    assert row["checks_passed"] == row["checks_total"] - len(row["failed_checks"])
    assert doc["gaits"]["1"]["validated_range"] == ([0.5, 0.5] if row["validated"] else None)
    # The optimiser's figures and report read the two documents together.
    merged = with_validation(table, doc)
    assert merged["gaits"]["1"]["speeds"]["0.50"]["checks_passed"] == row["checks_passed"]
    assert merged["validation_steps"] == 1 and "validated" not in table["gaits"]["1"]["speeds"]["0.50"]


def test_run_writes_its_own_file(gait1_path, tmp_path):
    (tmp_path / gait_file_name(1, 0.5)).write_text(json.dumps(read_json(gait1_path)))
    table_path = tmp_path / "table.json"
    table_path.write_text(json.dumps(_feasibility()))
    before = table_path.read_text()
    out = tmp_path / "out" / "validation.json"
    assert run(table_path, tmp_path, out=out, steps=1, figure=None) == 0
    assert table_path.read_text() == before
    assert json.loads(out.read_text())["gaits"]["1"]["speeds"]["0.50"]["checks_total"] >= 20
