"""Regression of the validated speed range (reports/validated_range.json, from validate range).

At the lowest, middle and highest speed of each gait's committed validated range, the gait is
optimised again with the walkable profile and the margins the design loop recorded there,
starting from the solution it recorded (the design loop reaches many speeds by continuation,
which a cold solve does not retrace), and replayed over the design steps: every check must still
pass, on the event clock or else on the plan clock as the design loop judges, or the range has
shrunk. Each validated row must also have had its weak-plan replays (60 % and no feedforward)
fail.
"""

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

from optimise.layout import GaitLayout
from optimise.problem import WALKABLE
from validate.design import DESIGN_STEPS, walking_verdict
from validate.gaitfile import load_gait_file
from validate.replay import ReplayOptions

from conftest import write_optimised

RANGE = Path(__file__).resolve().parents[1] / "reports" / "validated_range.json"


def _document():
    return json.loads(RANGE.read_text())


def _representative(doc, gait):
    entry = doc["gaits"].get(str(gait))
    if not entry or not entry["validated_range"]:
        return []
    low, high = entry["validated_range"]
    inside = sorted(float(v) for v, r in entry["speeds"].items()
                    if r.get("validated") and low - 1e-9 <= float(v) <= high + 1e-9)
    return sorted({inside[0], inside[len(inside) // 2], inside[-1]})


def test_the_document_is_complete():
    doc = _document()
    assert doc["profile"] == "walkable" and doc["steps"] == DESIGN_STEPS
    for gait in ("1", "2"):
        for speed, row in doc["gaits"][gait]["speeds"].items():
            assert {"feasible", "validated", "margins", "raised"} <= set(row), (gait, speed)
            if row["validated"]:
                assert len(row["solution"]["P"]) > 0 and len(row["solution"]["grid"]) == 2
            if row["validated"]:
                assert row["weak_plan_fails"], f"gait {gait} at {speed}: a weak plan walked"
                assert row["ensemble_pass_fraction"] is not None
                assert row["ensemble_stay_up_fraction"] >= row["ensemble_pass_fraction"]
            elif row["feasible"]:
                assert row["failed"], f"gait {gait} at {speed}: not validated, no cause given"


CASES = [(g, v) for g in (1, 2) for v in _representative(_document(), g)] if RANGE.is_file() else []


@pytest.mark.parametrize("gait,speed", CASES, ids=[f"gait{g}-{v:.2f}" for g, v in CASES])
def test_the_validated_range_still_validates(gait, speed, tmp_path):
    row = _document()["gaits"][str(gait)]["speeds"][f"{speed:.2f}"]
    options = dataclasses.replace(WALKABLE, split=row.get("split") or WALKABLE.split,
                                  **row["margins"])
    solution = row["solution"]
    n_ss, n_ds = solution.get("knots") or (None, None)
    path = write_optimised(tmp_path / f"gait{gait}_v{speed:.3f}.json", gait, speed, options,
                           feasible=True, warm=(speed, np.asarray(solution["P"])),
                           warm_grid=tuple(solution["grid"]),
                           layout=GaitLayout.for_gait(gait, n_ss=n_ss, n_ds=n_ds))
    # Judged by the design loop's own rule: the event clock, or where that fails the plan
    # clock. The re-solve is not the recorded gait to the last bit, so a gait at the edge of a
    # tolerance on one clock may pass on the other.
    replay_options = ReplayOptions(steps=DESIGN_STEPS, clock="event")
    validation, _ = walking_verdict(load_gait_file(path), replay_options)
    failed = validation.failed()
    assert not failed, (f"gait {gait} at {speed:.2f} m/s no longer validates: "
                        + "; ".join(f"{c.name}: {c.measured}" for c in failed))
