"""``validate table``: add the MuJoCo verdict to every feasible row of a feasibility table.

For each gait and speed that the table marks feasible, the gait file written beside it
(``optimise table --gait-files DIR``, named ``gait{g}_v{speed:.3f}.json``) is replayed for
``steps`` steps; the row gets ``validated`` (every check passed), ``checks_passed`` /
``checks_total`` and ``failed_checks`` (names). Each gait gets ``validated_range``: the lowest and
highest speeds whose replay passes every check (null if none). Fig. 8 is redrawn by the
optimiser's ``optimise figure`` (validate does not import optimise).
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

from gaitspec import gait_file_name

from .gaitfile import load_gait_file
from .pipeline import validate_plan
from .replay import ReplayOptions

DEFAULT_STEPS = 6


def validate_row(path: Path, steps: int) -> dict:
    """The validation fields of one table row."""
    outcome = validate_plan(load_gait_file(path), ReplayOptions(steps=steps))
    validation = outcome.validation
    failed = [c.name for c in validation.failed()]
    return {"validated": not failed, "checks_passed": validation.passed_count,
            "checks_total": len(validation.checks), "failed_checks": failed}


def add_validation(doc: dict, gait_files: Path, *, steps: int = DEFAULT_STEPS,
                   only: set[tuple[int, str]] | None = None) -> dict:
    """Validate the feasible rows of ``doc`` (in place) and return it.

    only: restrict to these (gait, speed key) rows; the others keep what they had.
    """
    for gait_key, gait in sorted(doc["gaits"].items()):
        for speed_key, row in sorted(gait["speeds"].items()):
            if only is not None and (int(gait_key), speed_key) not in only:
                continue
            if not row["feasible"]:
                row.update(validated=False, checks_passed=0, checks_total=0, failed_checks=[])
                continue
            path = Path(gait_files) / gait_file_name(int(gait_key), float(speed_key))
            row.update(validate_row(path, steps))
        ok = [float(v) for v, r in gait["speeds"].items() if r.get("validated")]
        gait["validated_range"] = [min(ok), max(ok)] if ok else None
    doc["validation_steps"] = steps
    return doc


def run(feasibility: Path, gait_files: Path, *, steps: int, figure: Path | None) -> int:
    doc = json.loads(Path(feasibility).read_text())
    add_validation(doc, gait_files, steps=steps)
    Path(feasibility).write_text(json.dumps(doc, indent=1, sort_keys=True) + "\n")
    for gait_key, gait in sorted(doc["gaits"].items()):
        rng = gait["validated_range"]
        print(f"gait {gait_key}: feasible {gait['feasible_range']}, validated "
              f"{rng if rng else 'none'} over {steps} steps")
    if figure is not None:
        subprocess.run([sys.executable, "-m", "optimise.cli", "figure", "--feasibility",
                        str(feasibility), "--out", str(figure)], check=True)
    return 0
