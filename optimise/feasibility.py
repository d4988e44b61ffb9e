"""``reports/feasibility.json``: the feasible-speed map of a sweep, with stable keys and rounding.

Layout::

    {"schema": "biped-feasibility/1",
     "grid": {"start": 0.1, "stop": 1.2, "step": 0.02},
     "gaits": {"1": {"feasible_range": [lo, hi] | null,
                     "speeds": {"0.10": {"feasible": false, "status": "infeasible",
                                         "cost": 1234.5, "step_length": 0.3512, "t_ds": 0.1021,
                                         "binding": ["torque", ...]}, ...}}, ...}}

Keys are sorted and numbers rounded (``COST_DECIMALS`` etc.) so that a change reads as a small
diff. ``binding`` lists the constraint families that are violated or active at the best point
found; at an infeasible speed these are the constraints that stop the gait.
"""

from __future__ import annotations

import json
from pathlib import Path

from gaitspec import VALIDATION_TABLE_SCHEMA
from gaitspec.atomic import write_json_atomic

from .layout import GaitLayout
from .sweep import SpeedSolution, feasible_range

SCHEMA = "biped-feasibility/1"
COST_DECIMALS = 1      # N^2*m*s: 0.1 is far below the 1 % regression tolerance
LENGTH_DECIMALS = 4    # m, 0.1 mm
TIME_DECIMALS = 4      # s, 0.1 ms
MARGIN_DECIMALS = 5    # scaled constraint margin: a hundred-thousandth of a limit


def rounded_margin(margin: float) -> float:
    """A scaled margin to ``MARGIN_DECIMALS``, a rounded -1e-7 written as 0.0 rather than -0.0."""
    return round(float(margin), MARGIN_DECIMALS) + 0.0


def speed_key(speed: float) -> str:
    return f"{speed:.2f}"


def speed_entry(sol: SpeedSolution) -> dict:
    """One speed's line of the table."""
    r = sol.result
    slices = GaitLayout.for_gait(sol.gait).slices
    step_length = float(r.params[slices["step_length"]][0])
    t_ds = float(r.params[slices["ds_fraction"]][0]) * step_length / sol.speed
    entry = {"feasible": r.feasible, "status": r.status.value, "cost": round(r.cost, COST_DECIMALS),
             "step_length": round(step_length, LENGTH_DECIMALS), "t_ds": round(t_ds, TIME_DECIMALS),
             # By name: at the optimum several families sit at zero to rounding, and their order
             # by margin would change with the machine's BLAS kernel.
             "binding": sorted(r.binding)}
    if sol.rounding is not None:
        entry["rounding"] = sol.rounding.to_json()
    return entry


def feasibility_document(results: dict[int, list[SpeedSolution]], grid: tuple[float, float, float],
                         extra: dict | None = None) -> dict:
    gaits = {}
    for gait, sols in sorted(results.items()):
        rng = feasible_range(sols)
        gaits[str(gait)] = {
            "feasible_range": [round(rng[0], 2), round(rng[1], 2)] if rng else None,
            "speeds": {speed_key(s.speed): speed_entry(s) for s in sols},
        }
    doc = {"schema": SCHEMA, "grid": {"start": grid[0], "stop": grid[1], "step": grid[2]},
           "gaits": gaits}
    if extra:
        doc.update(extra)
    return doc


def write_feasibility(path: str | Path, document: dict) -> Path:
    return write_json_atomic(path, document, sort_keys=True)


def read_feasibility(path: str | Path, validation: str | Path | None = None) -> dict:
    """A feasibility table; with ``validation`` (``validate table``'s output for it), each row and
    gait also carries the MuJoCo verdict (``validated``, ``checks_passed``, ``validated_range``...)
    and the document ``validation_steps``, for the figures and the report."""
    doc = json.loads(Path(path).read_text())
    if doc.get("schema") != SCHEMA:
        raise ValueError(f"{path} is not a {SCHEMA} document")
    if validation is not None:
        doc = with_validation(doc, json.loads(Path(validation).read_text()), str(validation))
    return doc


def with_validation(doc: dict, validation: dict, name: str = "the validation table") -> dict:
    """``doc`` with the verdicts of ``validation`` merged into its rows (``doc`` is not changed)."""
    if validation.get("schema") != VALIDATION_TABLE_SCHEMA:
        raise ValueError(f"{name} is not a {VALIDATION_TABLE_SCHEMA} document")
    merged = json.loads(json.dumps(doc))
    for gait_key, gait in merged["gaits"].items():
        checked = validation["gaits"].get(gait_key, {"speeds": {}, "validated_range": None})
        gait["validated_range"] = checked["validated_range"]
        for speed_key, row in gait["speeds"].items():
            row.update(checked["speeds"].get(speed_key, {}))
    merged["validation_steps"] = validation["validation_steps"]
    return merged
