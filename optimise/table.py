"""The feasibility table: every grid speed solved cold from the shipped seeds, each its own chain.

Unlike the continuation sweep (``optimise.sweep``), each speed here is solved independently, from
the start points any user gets (``optimise.seeds``), so the table is exactly reproducible and a
regression test can re-derive any row on its own. ``make golden`` writes it to
``reports/golden_feasibility.json`` (``validate table`` writes the MuJoCo verdicts to
``reports/golden_validation.json``); the regression
tests re-solve every row and compare.
"""

from __future__ import annotations

import logging
from pathlib import Path

from gaitspec import gait_file_name

from .gaitfile import gait_document, write_gait_file
from .parameters import DEFAULT_ROBOT, RobotParameters
from .problem import GaitProblem, ProblemOptions
from .sweep import SpeedSolution

_log = logging.getLogger(__name__)  # progress lines; the optimise command shows them on stderr


def cold_chain(robot: RobotParameters, gait: int, speed: float, *, options: ProblemOptions,
               progress: bool, counter: list[int] | None = None, perturbations: int = 0):
    """One cold solve as a chain (``optimise.chains``): returns its SpeedSolution; with
    ``perturbations``, the same solve again from that many perturbed starts, and their verdict
    (``SpeedSolution.rounding``)."""
    import dataclasses

    from .chains import SolveRequest
    from .rounding import Perturbation, rounding_verdict

    request = SolveRequest(robot=robot, gait=gait, speed=speed, options=options)
    sol = yield request
    if perturbations:
        copies = []
        for seed in range(perturbations):
            copies.append((yield dataclasses.replace(request, perturbation=Perturbation(seed))))
        sol = dataclasses.replace(sol, rounding=rounding_verdict(sol, copies))
    if progress:
        counter[0] += 1
        _log.info(f"[{counter[0]:3d}/{counter[1]}] gait {sol.gait} v={sol.speed:.2f} "
                  f"{sol.result.status.value:<14} C={sol.result.cost:8.1f} "
                  f"{sol.wall_time:5.1f}s ({sol.starts_text})"
                  + (f"; {sol.rounding.describe()}" if sol.rounding else ""))
    return sol


def solve_grid(gaits, speeds, *, robot: RobotParameters = DEFAULT_ROBOT,
               options: ProblemOptions = ProblemOptions(), client=None, journal=None,
               progress: bool = False, perturbations: int = 0) -> dict[int, list[SpeedSolution]]:
    """Cold solves of every (gait, speed), each an independent chain, on ``client``'s cluster or
    here (None), journaled in ``journal`` if given; deterministic. ``perturbations``: each also
    from that many perturbed starts (``cold_chain``)."""
    from .chains import run_chains

    keys = [(g, float(v)) for g in gaits for v in speeds]
    counter = [0, len(keys)]
    chains = {f"gait {g} {v:.2f}": cold_chain(robot, g, v, options=options, progress=progress,
                                               counter=counter, perturbations=perturbations)
              for g, v in keys}
    done = run_chains(chains, client=client, journal=journal)
    out: dict[int, list[SpeedSolution]] = {g: [] for g in gaits}
    for g, v in keys:
        out[g].append(done[f"gait {g} {v:.2f}"])
    return out


def write_gait_files(results: dict[int, list[SpeedSolution]], directory: Path, *,
                     robot: RobotParameters = DEFAULT_ROBOT) -> list[Path]:
    """A gait file for every feasible row, named by ``gait_file_name``."""
    paths = []
    for gait, sols in results.items():
        for s in sols:
            if s.result.feasible:
                problem = GaitProblem(robot, gait, s.speed, options=s.result.options)
                paths.append(write_gait_file(Path(directory) / gait_file_name(gait, s.speed),
                                             gait_document(problem, s.result)))
    return paths


#: Regression tolerances against the golden table.
COST_RELATIVE_TOLERANCE = 0.01   # cost within 1 %
STEP_LENGTH_TOLERANCE = 0.002    # m: 2 mm, well above rounding (0.1 mm), far below a real change
T_DS_TOLERANCE = 0.002           # s: 2 ms, a quarter of the file's sample spacing


def marginal_rows(golden: dict) -> dict[int, dict[str, dict]]:
    """{gait: {speed key: row}} of the golden table's rows whose verdict changed under perturbed
    starts (``optimise.rounding``; ``make golden`` records it): a verdict that depends on the
    machine's rounding, which the regression lists instead of comparing."""
    return {int(g): {v: r for v, r in entry["speeds"].items()
                     if len(set(r.get("rounding", {}).get("statuses", [r["status"]]))) > 1}
            for g, entry in golden["gaits"].items()}


def compare_with_golden(golden: dict, results: dict[int, list[SpeedSolution]]) -> list[str]:
    """What moved between a golden feasibility table and fresh results, one message per change.

    Each message names the gait, the speed and what moved, old value and new; the feasible
    range of each gait over the compared speeds is compared too. Marginal rows
    (``marginal_rows``) are not compared.
    """
    from .feasibility import speed_entry, speed_key
    from .sweep import feasible_range

    messages = []
    marginal = marginal_rows(golden)
    for gait, sols in sorted(results.items()):
        rows = golden["gaits"][str(gait)]["speeds"]
        compared_old = []
        sols = [s for s in sols if speed_key(s.speed) not in marginal.get(gait, {})]
        for sol in sols:
            key = speed_key(sol.speed)
            if key not in rows:
                messages.append(f"gait {gait} at {key} m/s: not in the golden table")
                continue
            old, new = rows[key], speed_entry(sol)
            if old["feasible"]:
                compared_old.append(sol.speed)
            where = f"gait {gait} at {key} m/s"
            if old["feasible"] != new["feasible"]:
                verdict = lambda r: ("feasible" if r["feasible"]  # noqa: E731
                                     else f"{r['status']} (binding {', '.join(r['binding'])})")
                messages.append(f"{where}: verdict moved {verdict(old)} -> {verdict(new)}")
                continue
            if not new["feasible"]:
                continue
            if abs(new["cost"] - old["cost"]) > COST_RELATIVE_TOLERANCE * abs(old["cost"]):
                messages.append(f"{where}: cost moved {old['cost']:.1f} -> {new['cost']:.1f} "
                                f"({100 * (new['cost'] / old['cost'] - 1):+.1f} %)")
            if abs(new["step_length"] - old["step_length"]) > STEP_LENGTH_TOLERANCE:
                messages.append(f"{where}: step length moved {old['step_length']:.4f} -> "
                                f"{new['step_length']:.4f} m")
            if abs(new["t_ds"] - old["t_ds"]) > T_DS_TOLERANCE:
                messages.append(f"{where}: T_DS moved {old['t_ds']:.4f} -> {new['t_ds']:.4f} s")
        new_range = feasible_range(sols)
        old_range = (min(compared_old), max(compared_old)) if compared_old else None
        if new_range != old_range:
            fmt = lambda r: f"{r[0]:.2f}-{r[1]:.2f} m/s" if r else "none"  # noqa: E731
            messages.append(f"gait {gait}: feasible frontier moved {fmt(old_range)} -> {fmt(new_range)}")
    return messages
