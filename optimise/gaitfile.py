"""The gait file (docs/conventions.md, "The gait file"): the optimiser's output, the validator's input.

``gait_document`` turns a solved problem into the JSON document; ``write_gait_file`` writes it.
Samples are taken on a grid at most ``optimise.problem.MAX_SAMPLE_SPACING`` apart
(``GaitProblem.on_written_grid``), both ends of each phase
included (so the DS/SS boundary appears twice: as the last DS sample and the first SS sample).

Per-sample ground reactions ``grf1``, ``grf2`` are ``[r_x, r_y, M]``: the ground's force on the
foot and its moment about the foot's sole point (for a heel or toe contact, the moment of the
point force), zeros for a foot off the ground. Impacts are listed in time order in the labels
of the step (before any relabelling): gait 2's forefoot impact at ``t = t_ds``, then the landing
at ``t = step_time``, whose landing foot is foot 2.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from gaitspec import COORDINATE_NAMES, JOINT_NAMES, SCHEMA, SWAP_COORDINATES
from gaitspec.atomic import write_json_atomic

from .impact import point_force_moment
from .problem import FAMILIES, GaitProblem
from .solver import SolveResult


def _wrench(robot, q, force, foot, point):
    """[r_x, r_y, M about the sole point] of a point force at a heel or toe, (..., 3)."""
    return np.concatenate([force, point_force_moment(robot, q, foot, point, force)[..., None]], -1)


def gait_document(problem: GaitProblem, result: SolveResult) -> dict:
    """The gait file's JSON document for a solved problem."""
    robot, gait = problem.robot, problem.gait
    fine = problem.on_written_grid(result.params)
    ev = fine.evaluate(result.params)
    tr = ev.trajectory
    worst = ev.worst()
    doc = _jsonable({
        "schema": SCHEMA,
        "gait": gait,
        "speed": problem.speed,
        "feasible": bool(result.feasible),
        "step_length": float(tr.step_length),
        "step_time": float(tr.step_time),
        "t_ss": float(tr.t_ss),
        "t_ds": float(tr.t_ds),
        "cost": float(ev.cost),
        "robot": robot.to_dict(),
        "coordinates": list(COORDINATE_NAMES),
        "joints": list(JOINT_NAMES),
        "samples": _samples(robot, gait, ev),
        "impacts": _impacts(robot, gait, tr),
        "constraints": {f: max(0.0, -worst[f]) for f in FAMILIES},
        "constraint_units": "scaled as in optimise/problem.py: actuator families as a fraction of "
                            "the limit, forces per robot weight, heights per cm",
        "solver": _solver_record(problem, result),
    })
    if math.isfinite(problem.options.max_ds_duration):
        # Not a design margin (it fixes a double support for a comparison, optimise.shapes), so
        # apart from them, and absent when off: every other gait file stays as it was.
        doc["solver"]["max_ds_duration"] = problem.options.max_ds_duration
    if problem.options.derivatives != "differences":
        # Likewise absent for the default: the derivatives the solver worked with.
        doc["solver"]["derivatives"] = problem.options.derivatives
    return doc


def _samples(robot, gait: int, ev) -> dict:
    """The step's samples, double support then single support, with each foot's reaction and
    contact."""
    tr = ev.trajectory
    ds, ss = tr.ds, tr.ss
    n_ds, n_ss = ds.q.shape[0], ss.q.shape[0]
    if gait == 1:
        grf1_ds = ev.grf1_ds
        contact1_ds = "flat"
    else:
        grf1_ds = _wrench(robot, ds.q, ev.grf1_ds, 1, "heel")
        contact1_ds = "heel"
    grf2_ds = _wrench(robot, ds.q, ev.grf2_ds, 2, "toe")
    return {
        "t": np.concatenate([tr.times_ds, tr.times_ss]),
        "phase": ["ds"] * n_ds + ["ss"] * n_ss,
        "q": np.concatenate([ds.q, ss.q]),
        "dq": np.concatenate([ds.dq, ss.dq]),
        "ddq": np.concatenate([ds.ddq, ss.ddq]),
        "torque": np.concatenate([ev.torques_ds, ev.torques_ss]),
        "grf1": np.concatenate([grf1_ds, ev.grf1_ss]),
        "grf2": np.concatenate([grf2_ds, np.zeros((n_ss, 3))]),
        "contact1": [contact1_ds] * n_ds + ["flat"] * n_ss,
        "contact2": ["toe"] * n_ds + ["none"] * n_ss,
    }


def _impacts(robot, gait: int, tr) -> list[dict]:
    """The step's impacts in time order: gait 2's forefoot impact, then the landing."""
    impacts = []
    if gait == 2:
        ff = tr.forefoot
        impacts.append({"t": float(tr.t_ds), "kind": "forefoot", "dq_minus": tr.ds.dq[-1],
                        "dq_plus": ff.dq_plus, "impulse1": ff.impulse1, "impulse2": np.zeros(3),
                        "energy_loss": float(ff.energy_loss)})
    land = tr.landing
    # In the step's own labels the landing foot is foot 2 and the old stance foot is foot 1;
    # the impact model was solved after the swap (landing foot = 1), so swap back.
    landing_foot_impulse = (land.impulse1 if gait == 1
                            else _wrench(robot, tr.start_q, land.impulse1, 1, "heel"))
    rear_toe_impulse = _wrench(robot, tr.start_q, land.impulse2, 2, "toe")
    impacts.append({"t": float(tr.step_time), "kind": "flat" if gait == 1 else "heel",
                    "dq_minus": tr.landing_dq_minus, "dq_plus": land.dq_plus[list(SWAP_COORDINATES)],
                    "impulse1": rear_toe_impulse, "impulse2": landing_foot_impulse,
                    "energy_loss": float(land.energy_loss)})
    return impacts


def _solver_record(problem: GaitProblem, result: SolveResult) -> dict:
    """The document's ``solver`` record: how the solve went and the problem it solved."""
    return {
        "status": result.status.value,
        "message": result.message,
        "iterations": result.iterations,
        "evaluations": result.evaluations,
        "wall_time": result.wall_time,
        "binding": list(result.binding),
        "margins": result.margins,
        "written_margins": result.written_margins,
        "backoff": result.backoff,
        "split": problem.options.split,
        "design_margins": problem.options.margins(),
        "grid": [result.options.n_ds_samples, result.options.n_ss_samples],
        "n_ss": problem.layout.n_ss,
        "n_ds": problem.layout.n_ds,
        "P_names": list(problem.layout.entry_names),
        "P": result.params,
    }


def _jsonable(obj):
    if isinstance(obj, dict):
        return {k: _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _jsonable(obj.tolist())
    if isinstance(obj, (np.floating, float)):
        value = float(obj)
        return value if math.isfinite(value) else None
    if isinstance(obj, np.integer):
        return int(obj)
    return obj


def write_gait_file(path: str | Path, document: dict) -> Path:
    return write_json_atomic(path, document)


