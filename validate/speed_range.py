"""``validate range``: the validated speed range of each gait, speed by speed.

For every gait and grid speed the design loop (``design.design_speed``) optimises the gait with
the walkable profile, replays it over ``design.DESIGN_STEPS`` steps on the event clock and raises
margins where checks fail. Each row records:

- ``feasible``: the optimiser converged to a gait that holds its constraints;
- ``validated``: its replay passes every check over the design steps;
- ``checks_passed`` / ``checks_total`` and ``failed`` (each failed check with what it measured:
  the cause of a feasible speed that does not validate);
- ``clock``: the replay controller's clock of the verdict: the event clock, or the plan clock
  where the design loop's event-clock replay failed and the plan clock's passed
  (``design.walking_verdict``); then ``event_clock`` gives the event clock's checks passed and
  failures;
- ``strict``: checks passed on the plan's clock (the strict mode);
- ``weak_plan_fails``: the replays with the planned torques at 60 % and with none both fail;
- ``torque_demand``: per joint that reached its limit, the torque the controller asked of it
  before the clamp (peak, and median while clamped) and how long it was clamped in each phase
  (``torque_demand``): the cause behind a failed time-at-a-limit check, such as "knee1 11.2 N*m
  (median while clamped) against 10";
- ``ensemble_pass_fraction``: of ``ENSEMBLE_SIZE`` robots with model errors, the fraction whose
  replay passes every check, and ``ensemble_stay_up_fraction`` the fraction that stay up (every
  fall check passes: what the robustness check asks of them all); validated speeds only;
- ``solution``: the designed gait's decision vector ``P``, its solve ``grid`` and its spline
  ``knots`` (single, double support), from which the regression test optimises it again;
- ``optimiser``: where no gait is feasible, the optimiser's verdict and the constraint
  families that bound at its best point;
- ``warm_start``: the neighbouring speed whose designed gait the first round also started
  from (None: none), and ``first_start`` which start it kept ("warm" or "cold");
- ``stepping_stone``: where the kept design started from the speed halfway to that neighbour,
  that speed and its own verdict (``validated``, ``checks_passed``);
- ``split``: the double-support torque split of the designed gait (the profile's, or the
  paper's where the loop with the profile's did not validate and the paper's did better);
- ``margins``: the margins the loop set apart from the profile's; ``raised`` those it raised for
  failed checks, and ``lowered`` those it lowered where the profile left no feasible gait
  (``design.MARGIN_RELIEF``), each with why; ``knots``, where the paper's spline knots left no
  feasible gait, the knots the loop moved to instead (``design.KNOT_REFINEMENTS``) and why;
- ``cost``, and ``paper_cost`` / ``cost_ratio`` against the paper profile's optimum at that speed
  (from the golden feasibility table): what the margins cost.

The speeds are designed outward from an anchor (the middle of the grid unless given): the
anchor first, then each faster speed, then each slower one, every speed's first round starting
from the designed gait of the nearest feasible speed between it and the anchor, as a
continuation sweep does (``design_order``). A cold start at each speed on its own misses
feasible speeds that continuation reaches, and lands neighbouring speeds on unrelated branches.
Where a speed's design from its neighbour does not validate, the continuation step is halved
once: the speed halfway between them (``stepping_stone``) is designed from the neighbour, and the
speed again from that design; the better of its two designs is kept (``stepping_stone`` in its
row). A gait's optimum moves with speed, and a 0.05 m/s step can leave the branch that walks.
Where neither start reaches a feasible gait, the speed is designed once more from its neighbour
with the ``design.MARGIN_RELIEF`` margins lowered where the profile's leave no gait (``lowered``
in its row): lowered margins are the last resort, after every start.
A speed left without a feasible gait then gets a second look from a feasible neighbour that was
not its start, and a speed left feasible but not validated one from a validated neighbour that
was not its start (``second_look`` in its row; kept only if it found a gait, or a validated
one): the anchor itself, and any speed whose inner neighbour failed, were only solved from one
side.

Each gait gets ``validated_range``: the longest run of contiguous validated grid speeds. The
document is rewritten (atomically) after every speed, so an interrupted run keeps what it did.
"""

from __future__ import annotations

import dataclasses
import json
import logging
import math
import shutil
import tempfile
from dataclasses import replace
from pathlib import Path

import numpy as np

from gaitspec import gait_file_name
from gaitspec import torque_limits as torque_limit_map
from gaitspec.atomic import write_json_atomic

from .checks import CheckStatus, validate_trace
from .coordinates import ACTUATED_JOINTS
from .reference import ACTUATOR_QPOS
from .design import DESIGN_STEPS, MAX_ROUNDS, FailedAttempts, changes_document, design_speed
from .gait_source import DEFAULT_PROFILE
from .gaitfile import load_gait_file
from .pipeline import validate_plan
from .replay import ReplayOptions, replay

SCHEMA = "biped-validated-range/1"
#: Robots with model errors per validated speed.
ENSEMBLE_SIZE = 8
#: The planned torques are sent at this fraction in the weak-plan replay that must fail.
WEAK_FEEDFORWARD = 0.6
#: m/s: the shortest continuation step a stepping stone makes (half of a grid step of 0.05).
MIN_CONTINUATION_STEP = 0.025
#: A torque within this fraction of its limit counts as at the limit (the clamp's own rounding).
AT_LIMIT_FRACTION = 1e-6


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


def design_order(speeds, anchor: float | None = None) -> list[tuple[float, int]]:
    """The speeds in design order, each with the direction it is reached from: (anchor, 0),
    then (faster speed, +1) in increasing order, then (slower speed, -1) in decreasing order.
    ``anchor`` defaults to the middle grid speed (the upper middle of an even count); a given
    anchor must be one of ``speeds``."""
    grid = sorted(float(v) for v in speeds)
    if not grid:
        return []
    if anchor is None:
        anchor = grid[len(grid) // 2]
    matches = [v for v in grid if abs(v - anchor) < 1e-9]
    if not matches:
        raise ValueError(f"the anchor {anchor:g} m/s is not one of the grid speeds")
    i = grid.index(matches[0])
    return ([(grid[i], 0)] + [(v, +1) for v in grid[i + 1:]]
            + [(v, -1) for v in reversed(grid[:i])])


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


def commanded_torque(trace) -> np.ndarray:
    """(n, 6) N*m: what the controller asked of each actuator before the clamp - the controls
    sent less the PD bias of the gains in force at the measured state, actuator order."""
    return trace.ctrl - trace.kp * trace.qpos[:, ACTUATOR_QPOS] - trace.kd * trace.qvel[:, ACTUATOR_QPOS]


def torque_demand(trace) -> dict[str, dict]:
    """Per actuated joint that reached its limit over the replayed steps: what the controller
    asked of it (``commanded_torque``) - ``peak`` and ``median_at_limit`` (the median over the
    samples it was clamped, N*m: the peaks are the damping's impact spikes) against ``limit``,
    and ``ds_time`` / ``ss_time`` (s) at the limit in double and in single support. The cause
    behind a failed ``torque: time at a limit``, in the judge's own terms."""
    demand = commanded_torque(trace)
    inside = trace.inside
    limit = trace.torque_limit
    at_limit = np.abs(trace.torque) >= limit * (1 - AT_LIMIT_FRACTION)
    out = {}
    for j, name in enumerate(ACTUATED_JOINTS):
        hit = at_limit[:, j] & inside
        if not hit.any():
            continue
        out[name] = {"peak": float(np.max(np.abs(demand[inside, j]))),
                     "median_at_limit": float(np.median(np.abs(demand[hit, j]))),
                     "limit": float(limit[j]),
                     "ds_time": float(np.sum(hit & trace.ref.ds) * trace.timestep),
                     "ss_time": float(np.sum(hit & ~trace.ref.ds) * trace.timestep)}
    return out


def judge_speed(plan_path: Path, *, steps: int = DESIGN_STEPS, ensemble: int = ENSEMBLE_SIZE,
                clock: str = "event", torque_limits: tuple[tuple[str, float], ...] = ()) -> dict:
    """The validation fields of one row for the gait file at ``plan_path``, its replays (the
    nominal one, the weak plans' and the ensemble's) on the controller's ``clock``, on a robot
    with ``torque_limits`` (``ReplayOptions.torque_limits``)."""
    plan = load_gait_file(plan_path)
    options = ReplayOptions(steps=steps, clock=clock, torque_limits=torque_limits)
    outcome = validate_plan(plan, options, ensemble=ensemble)
    # The ensemble adds its own check row; the verdict of the nominal robot is the rest.
    nominal = [c for c in outcome.validation.checks if not c.name.startswith("robustness:")]
    failed = [c for c in nominal if c.status is not CheckStatus.PASS]
    # The same replay on the other clock: the strict mode's count, or on the plan clock the
    # event clock's own verdict (the nominal replay is then the strict one).
    other = validate_trace(plan, replay(plan, replace(
        options, clock="plan" if clock == "event" else "event")))
    strict = (len(nominal) - len(failed), len(nominal)) if clock == "plan" else (
        other.passed_count, len(other.checks))
    demand = torque_demand(outcome.trace)
    weak = validate_trace(plan, replay(plan, replace(options, feedforward_scale=WEAK_FEEDFORWARD)))
    none = validate_trace(plan, replay(plan, replace(options, feedforward=False)))
    return {
        "validated": not failed,
        "clock": clock,
        "checks_passed": len(nominal) - len(failed),
        "checks_total": len(nominal),
        "failed": _failures(failed),
        "strict": {"checks_passed": strict[0], "checks_total": strict[1]},
        **({"event_clock": {"checks_passed": other.passed_count, "checks_total": len(other.checks),
                            "failed": _failures(other.failed())}}
           if clock == "plan" else {}),
        "weak_plan_fails": (weak.status is CheckStatus.FAIL and none.status is CheckStatus.FAIL),
        "ensemble_pass_fraction": outcome.ensemble_pass_fraction,
        "ensemble_stay_up_fraction": outcome.ensemble_stay_up_fraction,
        "torque_demand": demand,
        "cost": float(json.loads(Path(plan_path).read_text()).get("cost", math.nan)),
    }


def _failures(checks) -> list[dict]:
    """Failed checks as a row records them: name, what was measured, the tolerance."""
    return [{"check": c.name, "measured": c.measured, "tolerance": c.tolerance} for c in checks]


def run_range(gaits, speeds, *, out: Path, gait_dir: Path, profile: str = DEFAULT_PROFILE,
              paper_table: Path | None = None, ensemble: int = ENSEMBLE_SIZE,
              max_rounds: int = MAX_ROUNDS, anchor: float | None = None,
              torque_limits: tuple[tuple[str, float], ...] = (), log=None) -> dict:
    """Design and judge every (gait, speed) in ``design_order``, for a robot with
    ``torque_limits`` (``ReplayOptions.torque_limits``; the optimiser plans for the same);
    writes ``out`` after each speed and returns it."""
    log = log or logging.getLogger("validate").info
    costs = _paper_costs(paper_table)
    doc = {"schema": SCHEMA, "profile": profile, "steps": DESIGN_STEPS, "clock": "event",
           "ensemble_size": ensemble, "max_rounds": max_rounds, "gaits": {}}
    if torque_limits:
        doc["torque_limits"] = torque_limit_map(torque_limits)
    order = design_order(speeds, anchor)
    if order:
        doc["anchor"] = order[0][0]
    for gait in gaits:
        rows: dict[str, dict] = {}
        doc["gaits"][str(gait)] = {"speeds": rows, "validated_range": None,
                                   "feasible_range": None}
        # The nearest feasible designed gait on each side of the anchor (the anchor's own on both).
        inner: dict[int, tuple[float, Path] | None] = {+1: None, -1: None}
        # The speed's loop with the relief on starts with the runs of the loop before it.
        failed_runs = FailedAttempts()
        for speed, side in order:
            warm = inner[side] if side else None
            result, row = _design_row(gait, speed, warm, gait_dir=gait_dir, profile=profile,
                                      max_rounds=max_rounds, ensemble=ensemble, costs=costs,
                                      failed_runs=failed_runs, torque_limits=torque_limits,
                                      log=log)
            if warm is not None and not row["validated"]:
                result, row = _through_stepping_stone(gait, speed, warm, (result, row),
                                                      gait_dir=gait_dir, profile=profile,
                                                      max_rounds=max_rounds, ensemble=ensemble,
                                                      costs=costs, failed_runs=failed_runs,
                                                      torque_limits=torque_limits, log=log)
            if not result.feasible:
                # Lowered margins are the last resort, where no start reaches a gait with the
                # profile's: the same design, the MARGIN_RELIEF margins lowered.
                result, row = _design_row(gait, speed, warm, gait_dir=gait_dir, profile=profile,
                                          max_rounds=max_rounds, ensemble=ensemble, costs=costs,
                                          relief=True, failed_runs=failed_runs,
                                          torque_limits=torque_limits, log=log)
            if result.feasible:
                if side:
                    inner[side] = (speed, result.path)
                else:
                    inner = {+1: (speed, result.path), -1: (speed, result.path)}
            _record(doc, gait, rows, f"{speed:.2f}", row, out, log)
        # A second look at each speed left without a gait beside one that has a gait, or left
        # without a validated gait beside one that validated, and that neighbour was not its
        # start: continuation from the other side reaches what the first pass did not.
        grid = sorted(float(v) for v in speeds)
        for i, speed in enumerate(grid):
            current = rows[f"{speed:.2f}"]
            if current["validated"]:
                continue
            need = "validated" if current["feasible"] else "feasible"
            for j in (i - 1, i + 1):
                if not 0 <= j < len(grid) or not rows[f"{grid[j]:.2f}"][need]:
                    continue
                if current.get("warm_start") == grid[j]:
                    continue
                neighbour = (grid[j], Path(gait_dir) / gait_file_name(gait, grid[j]))
                with tempfile.TemporaryDirectory() as tmp:
                    result, row = _design_row(gait, speed, neighbour, gait_dir=Path(tmp),
                                              profile=profile, max_rounds=max_rounds,
                                              ensemble=ensemble, costs=costs, log=log,
                                              relief=not current["feasible"],
                                              failed_runs=failed_runs, torque_limits=torque_limits)
                    if not (row["validated"] if current["feasible"] else result.feasible):
                        continue
                    shutil.copyfile(result.path, Path(gait_dir) / gait_file_name(gait, speed))
                row["second_look"] = True
                _record(doc, gait, rows, f"{speed:.2f}", row, out, log)
                break
    return doc


def _design_row(gait: int, speed: float, warm: tuple[float, Path] | None, *, gait_dir: Path,
                profile: str, max_rounds: int, ensemble: int, costs: dict, log,
                relief: bool = False, failed_runs: FailedAttempts | None = None,
                torque_limits: tuple[tuple[str, float], ...] = ()):
    """The design loop at one speed (first round also from ``warm`` = (speed, gait file)), with
    the ``design.MARGIN_RELIEF`` margins lowered where no gait is feasible if ``relief``, and
    its row; returns (DesignResult, row). ``failed_runs``: as ``design_speed`` takes it."""
    key = f"{speed:.2f}"
    path = Path(gait_dir) / gait_file_name(gait, speed)
    result = design_speed(gait, speed, profile=profile, out=path, max_rounds=max_rounds,
                          options=ReplayOptions(steps=DESIGN_STEPS, torque_limits=torque_limits),
                          warm_start=warm[1] if warm else None, relief=relief,
                          failed_runs=failed_runs,
                          log=lambda line: log(f"  gait {gait} at {key}: {line}"))
    row = {"feasible": result.feasible, "validated": False, "rounds": result.rounds,
           "warm_start": warm[0] if warm else None, "first_start": result.first_start,
           "split": result.split,
           "margins": result.margins,
           "raised": changes_document(result.raises),
           "lowered": changes_document(result.lowered)}
    if result.knots is not None:
        row["knots"] = result.knots
    if result.feasible and result.path is not None:
        row["solution"] = _solution(result.path)
        row.update(judge_speed(result.path, ensemble=ensemble, clock=result.clock or "event",
                               torque_limits=torque_limits))
        paper = costs.get((gait, key))
        row["paper_cost"] = paper
        row["cost_ratio"] = (row["cost"] / paper) if paper else None
        if not row["validated"]:
            row["ensemble_pass_fraction"] = row["ensemble_stay_up_fraction"] = None
    else:
        row["optimiser"] = result.infeasible
    return result, row


def stepping_stone(speed: float, warm_speed: float) -> float | None:
    """The speed halfway between ``speed`` and its start ``warm_speed``, rounded to the
    millimetre per second, or None where they are closer than ``2 * MIN_CONTINUATION_STEP``."""
    if abs(speed - warm_speed) < 2 * MIN_CONTINUATION_STEP - 1e-9:
        return None
    return round((speed + warm_speed) / 2, 3)


def _row_score(row: dict) -> tuple[bool, bool, int]:
    """Validated first, then feasible, then checks passed."""
    return (bool(row["validated"]), bool(row["feasible"]), int(row.get("checks_passed", -1)))


def _through_stepping_stone(gait: int, speed: float, warm: tuple[float, Path], first, *,
                            gait_dir: Path, profile: str, max_rounds: int, ensemble: int,
                            costs: dict, log, failed_runs: FailedAttempts | None = None,
                            torque_limits: tuple[tuple[str, float], ...] = ()):
    """``first`` = (DesignResult, row) of ``speed`` designed from ``warm``, which did not
    validate. Design the ``stepping_stone`` speed from ``warm`` with the same loop, then
    ``speed`` again from the stone's gait; return whichever of the two designs of ``speed``
    scores higher (``_row_score``; the first on a tie), its row recording the stone."""
    stone = stepping_stone(speed, warm[0])
    if stone is None:
        return first
    with tempfile.TemporaryDirectory() as tmp:
        stone_path = Path(tmp) / gait_file_name(gait, stone)
        stone_result = design_speed(gait, stone, profile=profile, out=stone_path,
                                    max_rounds=max_rounds, warm_start=warm[1], relief=False,
                                    failed_runs=failed_runs,
                                    options=ReplayOptions(steps=DESIGN_STEPS,
                                                          torque_limits=torque_limits),
                                    log=lambda line: log(f"  gait {gait} at {stone:.3f} "
                                                         f"(stepping stone): {line}"))
        if not stone_result.feasible:
            log(f"  gait {gait} at {stone:.3f} (stepping stone): no feasible gait")
            return first
        again_dir = Path(tmp) / "again"
        again_dir.mkdir()
        result, row = _design_row(gait, speed, (stone, stone_result.path), gait_dir=again_dir,
                                  profile=profile, max_rounds=max_rounds, ensemble=ensemble,
                                  costs=costs, failed_runs=failed_runs,
                                  torque_limits=torque_limits, log=log)
        if _row_score(row) <= _row_score(first[1]):
            log(f"  gait {gait} at {speed:.2f}: from the stepping stone {_row_score(row)}, "
                f"kept the design from {warm[0]:.2f}")
            return first
        target = Path(gait_dir) / gait_file_name(gait, speed)
        shutil.copyfile(result.path, target)
    row["warm_start"] = warm[0]
    row["stepping_stone"] = {"speed": stone, "validated": stone_result.validated,
                             "checks_passed": (stone_result.validation.passed_count
                                               if stone_result.validation else None)}
    return dataclasses.replace(result, path=target), row


def _record(doc: dict, gait: int, rows: dict, key: str, row: dict, out: Path, log) -> None:
    rows[key] = row
    doc["gaits"][str(gait)]["validated_range"] = contiguous_range(rows)
    doc["gaits"][str(gait)]["feasible_range"] = contiguous_range(rows, "feasible")
    _write(out, doc)
    log(f"gait {gait} at {key} m/s: " + _summary(row))


def _solution(path: Path) -> dict:
    """The designed gait's decision vector, the solve grid it converged on and its spline knots
    [single, double support] (from its gait file): what the regression test re-optimises from."""
    solver = json.loads(Path(path).read_text())["solver"]
    out = {"P": [float(x) for x in solver["P"]], "grid": [int(n) for n in solver["grid"]]}
    if "n_ss" in solver and "n_ds" in solver:  # else the paper's
        out["knots"] = [int(solver["n_ss"]), int(solver["n_ds"])]
    return out


def _summary(row: dict) -> str:
    if not row["feasible"]:
        verdict = row.get("optimiser")
        return "not feasible" + (f" ({verdict['status']}; binding {', '.join(verdict['binding'])})"
                                 if verdict else "")
    text = (f"{'VALIDATED' if row['validated'] else 'not validated'} "
            f"{row['checks_passed']}/{row['checks_total']}, strict {row['strict']['checks_passed']}/"
            f"{row['strict']['checks_total']}, cost {row['cost']:.0f}, {row['split']} split")
    if row.get("clock") == "plan":
        event = row["event_clock"]
        text += (f", on the plan clock (event clock {event['checks_passed']}/"
                 f"{event['checks_total']})")
    if row.get("knots"):
        text += f", knots {row['knots']['to'][0]},{row['knots']['to'][1]}"
    if row["margins"]:
        text += f", margins {row['margins']}"
        if row.get("lowered"):
            text += " (lowered: " + ", ".join(r["margin"] for r in row["lowered"]) + ")"
    if row["validated"]:
        if row.get("ensemble_pass_fraction") is not None:
            text += (f", ensemble: {row['ensemble_pass_fraction']:.2f} pass, "
                     f"{row['ensemble_stay_up_fraction']:.2f} stay up")
    else:
        text += "; failed: " + "; ".join(f"{f['check']} {f['measured']}" for f in row["failed"])
        names = [f["check"] for f in row["failed"]]
        if any(n.startswith("torque:") for n in names) and not any(
                n.startswith("no fall:") for n in names):
            text += "; asked of the joints at their limit: " + ", ".join(
                f"{name} {d['median_at_limit']:.1f} N*m (median while clamped; peak "
                f"{d['peak']:.1f}) against {d['limit']:g}, clamped {d['ds_time'] * 1e3:.0f} ms in "
                f"double and {d['ss_time'] * 1e3:.0f} ms in single support"
                for name, d in row.get("torque_demand", {}).items())
    return text


def _write(path: Path, doc: dict) -> None:
    write_json_atomic(path, doc, sort_keys=True)


__all__ = ["AT_LIMIT_FRACTION", "ENSEMBLE_SIZE", "MIN_CONTINUATION_STEP", "SCHEMA",
           "WEAK_FEEDFORWARD", "commanded_torque", "contiguous_range", "design_order",
           "judge_speed", "run_range", "stepping_stone", "torque_demand"]
