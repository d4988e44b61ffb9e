"""``validate table``: the MuJoCo verdict of every feasible row of a feasibility table.

For each gait and speed that the optimiser's table marks feasible, the gait file written beside it
(``optimise table --gait-files DIR``, named by ``gaitspec.gait_file_name``) is replayed for
``steps`` steps. The verdicts go to a document of their own (the optimiser's table is only read;
``make golden`` writes ``reports/golden_validation.json``)::

    {"schema": "biped-validation-table/1", "feasibility": "reports/golden_feasibility.json",
     "validation_steps": 10,
     "gaits": {"1": {"validated_range": [lo, hi] | null,
                     "speeds": {"0.50": {"validated": false, "checks_passed": 3,
                                         "checks_total": 23, "failed_checks": [...]}, ...}}}}

Every row of the feasibility table has a row here (an infeasible one: not validated, no checks).
``validated_range`` is the lowest and highest speed whose replay passes every check. Fig. 8 is
redrawn by the optimiser's ``optimise figure --validation`` (validate does not import optimise).
"""

from __future__ import annotations

import json
import logging
import subprocess
import sys
from pathlib import Path

from gaitspec import VALIDATION_TABLE_SCHEMA, gait_file_name
from gaitspec.atomic import write_json_atomic

from .gaitfile import load_gait_file
from .pipeline import validate_plan
from .replay import ReplayOptions

DEFAULT_STEPS = 10  # the validated range's own length (design.DESIGN_STEPS)


def validate_row(path: Path, steps: int) -> dict:
    """The validation fields of one table row."""
    outcome = validate_plan(load_gait_file(path), ReplayOptions(steps=steps))
    validation = outcome.validation
    failed = [c.name for c in validation.failed()]
    return {"validated": not failed, "checks_passed": validation.passed_count,
            "checks_total": len(validation.checks), "failed_checks": failed}


def validation_table(feasibility: dict, gait_files: Path, *, steps: int = DEFAULT_STEPS,
                     source: str = "") -> dict:
    """The validation document of the feasibility table ``feasibility`` (which is not changed)."""
    gaits = {}
    for gait_key, gait in sorted(feasibility["gaits"].items()):
        rows = {}
        for speed_key, row in sorted(gait["speeds"].items()):
            if not row["feasible"]:
                rows[speed_key] = {"validated": False, "checks_passed": 0, "checks_total": 0,
                                   "failed_checks": []}
                continue
            path = Path(gait_files) / gait_file_name(int(gait_key), float(speed_key))
            rows[speed_key] = validate_row(path, steps)
        ok = [float(v) for v, r in rows.items() if r["validated"]]
        gaits[gait_key] = {"validated_range": [min(ok), max(ok)] if ok else None, "speeds": rows}
    return {"schema": VALIDATION_TABLE_SCHEMA, "feasibility": source, "validation_steps": steps,
            "gaits": gaits}


def run(feasibility: Path, gait_files: Path, *, out: Path, steps: int, figure: Path | None) -> int:
    doc = validation_table(json.loads(Path(feasibility).read_text()), gait_files, steps=steps,
                           source=str(feasibility))
    out = write_json_atomic(out, doc, sort_keys=True)
    log = logging.getLogger("validate")
    for gait_key, gait in sorted(doc["gaits"].items()):
        rng = gait["validated_range"]
        log.info(f"gait {gait_key}: validated {rng if rng else 'none'} over {steps} steps")
    log.info(f"wrote {out}")
    if figure is not None:
        subprocess.run([sys.executable, "-m", "optimise.cli", "figure", "--feasibility",
                        str(feasibility), "--validation", str(out), "--out", str(figure)], check=True)
    return 0
