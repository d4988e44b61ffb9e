"""``validate range``: the validated speed range of each gait, speed by speed.

For every gait and grid speed the design loop (``design.design_speed``) optimises the gait with
the walkable profile, replays it over ``design.DESIGN_STEPS`` steps on the event clock and raises
margins where checks fail. Each row records:

- ``feasible``: the optimiser converged to a gait that holds its constraints;
- ``validated``: its replay passes every check over the design steps;
- ``checks_passed`` / ``checks_total`` and ``failed`` (each failed check with what it measured:
  the cause of a feasible speed that does not validate);
- ``strict``: checks passed on the plan's clock (the strict mode);
- ``weak_plan_fails``: the replays with the planned torques at 60 % and with none both fail;
- ``ensemble_pass_fraction``: of ``ENSEMBLE_SIZE`` robots with model errors, the fraction whose
  replay passes every check (validated speeds only);
- ``margins``: the margins the loop raised above the profile, and ``raised`` why;
- ``cost``, and ``paper_cost`` / ``cost_ratio`` against the paper profile's optimum at that speed
  (from the golden feasibility table): what the margins cost.

Each gait gets ``validated_range``: the longest run of contiguous validated grid speeds. The
document is rewritten (atomically) after every speed, so an interrupted run keeps what it did.
"""

from __future__ import annotations

import json
import logging
import math
from dataclasses import replace
from pathlib import Path

from gaitspec import gait_file_name
from gaitspec.atomic import write_json_atomic

from .checks import CheckStatus, validate_trace
from .design import DESIGN_STEPS, MAX_ROUNDS, design_speed
from .gait_source import DEFAULT_PROFILE
from .gaitfile import load_gait_file
from .pipeline import validate_plan
from .replay import ReplayOptions, replay

SCHEMA = "biped-validated-range/1"
#: Robots with model errors per validated speed.
ENSEMBLE_SIZE = 8
#: The planned torques are sent at this fraction in the weak-plan replay that must fail.
WEAK_FEEDFORWARD = 0.6


def contiguous_range(rows: dict[str, dict], key: str = "validated") -> list[float] | None:
    """[low, high] of the longest run of consecutive grid speeds whose row has ``key`` true
    (the lower run on a tie), or None."""
    speeds = sorted(float(v) for v in rows)
    best, run = [], []
    for v in speeds:
        if rows[f"{v:.2f}"].get(key):
            run.append(v)
            if len(run) > len(best):
                best = list(run)
        else:
            run = []
    return [best[0], best[-1]] if best else None


def _paper_costs(path: Path | None) -> dict[tuple[int, str], float]:
    if path is None or not Path(path).is_file():
        return {}
    doc = json.loads(Path(path).read_text())
    out = {}
    for g, gait in doc.get("gaits", {}).items():
        for v, row in gait.get("speeds", {}).items():
            if row.get("feasible") and row.get("cost") is not None:
                out[(int(g), f"{float(v):.2f}")] = float(row["cost"])
    return out


def judge_speed(plan_path: Path, *, steps: int = DESIGN_STEPS, ensemble: int = ENSEMBLE_SIZE
                ) -> dict:
    """The validation fields of one row for the gait file at ``plan_path``."""
    plan = load_gait_file(plan_path)
    options = ReplayOptions(steps=steps)
    outcome = validate_plan(plan, options, ensemble=ensemble)
    # The ensemble adds its own check row; the verdict of the nominal robot is the rest.
    nominal = [c for c in outcome.validation.checks if not c.name.startswith("robustness:")]
    failed = [c for c in nominal if c.status is not CheckStatus.PASS]
    strict = validate_trace(plan, replay(plan, replace(options, clock="plan")))
    weak = validate_trace(plan, replay(plan, replace(options, feedforward_scale=WEAK_FEEDFORWARD)))
    none = validate_trace(plan, replay(plan, replace(options, feedforward=False)))
    return {
        "validated": not failed,
        "checks_passed": len(nominal) - len(failed),
        "checks_total": len(nominal),
        "failed": [{"check": c.name, "measured": c.measured, "tolerance": c.tolerance}
                   for c in failed],
        "strict": {"checks_passed": strict.passed_count, "checks_total": len(strict.checks)},
        "weak_plan_fails": (weak.status is CheckStatus.FAIL and none.status is CheckStatus.FAIL),
        "ensemble_pass_fraction": outcome.ensemble_pass_fraction,
        "cost": float(json.loads(Path(plan_path).read_text()).get("cost", math.nan)),
    }


def run_range(gaits, speeds, *, out: Path, gait_dir: Path, profile: str = DEFAULT_PROFILE,
              paper_table: Path | None = None, ensemble: int = ENSEMBLE_SIZE,
              max_rounds: int = MAX_ROUNDS, log=None) -> dict:
    """Design and judge every (gait, speed); writes ``out`` after each speed and returns it."""
    log = log or logging.getLogger("validate").info
    costs = _paper_costs(paper_table)
    doc = {"schema": SCHEMA, "profile": profile, "steps": DESIGN_STEPS, "clock": "event",
           "ensemble_size": ensemble, "max_rounds": max_rounds, "gaits": {}}
    for gait in gaits:
        rows: dict[str, dict] = {}
        doc["gaits"][str(gait)] = {"speeds": rows, "validated_range": None,
                                   "feasible_range": None}
        for speed in speeds:
            key = f"{speed:.2f}"
            path = Path(gait_dir) / gait_file_name(gait, speed)
            result = design_speed(gait, speed, profile=profile, out=path, max_rounds=max_rounds)
            row = {"feasible": result.feasible, "validated": False, "rounds": result.rounds,
                   "margins": result.margins,
                   "raised": [{"round": r.round, "margin": r.margin, "to": r.after,
                               "because": list(r.because)} for r in result.raises]}
            if result.feasible and result.path is not None:
                row.update(judge_speed(result.path, ensemble=ensemble))
                paper = costs.get((gait, key))
                row["paper_cost"] = paper
                row["cost_ratio"] = (row["cost"] / paper) if paper else None
                if not row["validated"]:
                    row["ensemble_pass_fraction"] = None
            rows[key] = row
            doc["gaits"][str(gait)]["validated_range"] = contiguous_range(rows)
            doc["gaits"][str(gait)]["feasible_range"] = contiguous_range(rows, "feasible")
            _write(out, doc)
            log(f"gait {gait} at {key} m/s: " + _summary(row))
    return doc


def _summary(row: dict) -> str:
    if not row["feasible"]:
        return "not feasible"
    text = (f"{'VALIDATED' if row['validated'] else 'not validated'} "
            f"{row['checks_passed']}/{row['checks_total']}, strict {row['strict']['checks_passed']}/"
            f"{row['strict']['checks_total']}, cost {row['cost']:.0f}")
    if row["margins"]:
        text += f", margins raised {row['margins']}"
    if row["validated"]:
        text += f", ensemble {row['ensemble_pass_fraction']:.2f}"
    else:
        text += "; failed: " + "; ".join(f"{f['check']} {f['measured']}" for f in row["failed"])
    return text


def _write(path: Path, doc: dict) -> None:
    write_json_atomic(path, doc, sort_keys=True)


__all__ = ["ENSEMBLE_SIZE", "SCHEMA", "WEAK_FEEDFORWARD", "contiguous_range", "judge_speed",
           "run_range"]
