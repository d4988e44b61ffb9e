"""The paper's gait shapes at 0.9 m/s beside this project's free optimum.

The paper's gait 1 at 0.9 m/s ends its double support at 0.12 s, and its gait 2 has the front
foot flat (the forefoot impact, which ends gait 2's double support) at 0.04 s (``PAPER_T_DS``,
read from its Figs. 9 and 10); in both the landing foot arrives slowly. For each gait,
``solve_shapes`` solves four cases (``CASES``) of the paper's problem (``problem.PAPER``) at
``SPEED``:

- ``free``: the paper's problem as it is (the free optimum);
- ``free, slow landing``: with each velocity component of the landing contact limited to
  ``LANDING_SPEED``;
- ``T_DS = ...``: with the double support's duration fixed to the paper's
  (``min_ds_duration = max_ds_duration``);
- ``T_DS = ..., slow landing``: both.

Each case is solved by ``multistart.solve_speed``: first warm from the best point of the case it
adds one constraint to (the free optimum for ``free, slow landing`` and the fixed shape, the
fixed shape for its slow landing), on that point's solve grid, then from the cold start points
(the shipped seeds, the nominal walk), stopping at the first feasible result. "Infeasible"
therefore means that no feasible point was found from the starts tried, not that none exists.

The document (``python -m optimise.shapes`` writes it to ``reports/paper_shapes.json``
atomically; ``optimise.reproduction`` renders it as a section of reports/README.md)::

    {"speed": 0.9, "landing_speed_limit": 0.1, "paper_t_ds": {"1": 0.12, "2": 0.04},
     "scales": {family: what its scaled values are scaled by (problem.FAMILY_REGISTRY)},
     "gaits": {"1": {case name: row, ...}, "2": {...}}}

and each row, in ``CASES`` order::

    {"fixed_ds": bool, "slow_landing": bool,
     "options": {field: value} (the fields that differ from the paper's problem),
     "status": solver.SolveStatus value,
     "feasible": bool (converged, holding on the solve grid to solver.FEASIBILITY_TOL and on
                 the re-check grid four times finer to solver.RECHECK_TOL),
     "cost": N^2*m*s (of the best point, feasible or not), "t_ds": s,
     "landing_velocity": [v_x, v_y] m/s of the landing contact just before the impact,
     "binding": [families],
     "worst_margin": the smallest scaled margin on the re-check grid (negative: by how much the
                     best point misses), "worst_family": its family,
     "solve_worst_margin": the smallest on the solve grid,
     "start": which start the kept result came from, "starts_tried": int}

A row that is not feasible is one of: ``infeasible`` (no point holding on the solve grid was
found), ``not_converged`` (the last point holds on the solve grid, but SLSQP did not converge)
or ``recheck_failed`` (converged, but violated between the solve samples).

Wall times are not part of the document (they differ from run to run); the progress lines on
stderr show them. Ctrl-C stops the run without writing the document.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from gaitspec.atomic import write_json_atomic

from .feasibility import rounded_margin
from .multistart import SpeedSolution, solve_speed
from .parameters import DEFAULT_ROBOT, RobotParameters
from .problem import FAMILY_REGISTRY, PAPER, GaitProblem, ProblemOptions, landing_velocity

SPEED = 0.9   # m/s: the speed of the paper's Figs. 9-14
GAITS = (1, 2)
#: s: the paper's double support at 0.9 m/s (gait 1's end of double support, gait 2's front
#: foot flat), read from its Figs. 9 and 10.
PAPER_T_DS = {1: 0.12, 2: 0.04}
LANDING_SPEED = 0.1   # m/s, each component: "arrives slowly", half the walkable profile's limit
OUT = Path("reports") / "paper_shapes.json"
EXIT_INTERRUPTED = 130


@dataclass(frozen=True)
class Case:
    """One problem solved per gait: the paper's, with or without the fixed double support and
    the slow landing; ``parent``: the case it adds one constraint to (its warm start)."""

    fixed_ds: bool
    slow_landing: bool
    parent: tuple[bool, bool] | None

    def name(self, gait: int) -> str:
        base = f"T_DS = {PAPER_T_DS[gait]:.2f} s" if self.fixed_ds else "free"
        return base + (", slow landing" if self.slow_landing else "")

    def options(self, gait: int) -> ProblemOptions:
        changes = {}
        if self.fixed_ds:
            changes.update(min_ds_duration=PAPER_T_DS[gait], max_ds_duration=PAPER_T_DS[gait])
        if self.slow_landing:
            # PAPER leaves heel_landing_speed unset, so this bounds gait 2's heel landing too.
            changes.update(max_landing_speed=LANDING_SPEED)
        return dataclasses.replace(PAPER, **changes)


#: In solve order: each case after the one it is warm-started from.
CASES = (
    Case(fixed_ds=False, slow_landing=False, parent=None),
    Case(fixed_ds=False, slow_landing=True, parent=(False, False)),
    Case(fixed_ds=True, slow_landing=False, parent=(False, False)),
    Case(fixed_ds=True, slow_landing=True, parent=(True, False)),
)

#: ``progress(done, total, gait, case name, solution)``, called after each solve.
Progress = Callable[[int, int, int, str, SpeedSolution], None]


def _changed_options(options: ProblemOptions) -> dict:
    return {f.name: getattr(options, f.name) for f in dataclasses.fields(options)
            if getattr(options, f.name) != getattr(PAPER, f.name)}


def shape_row(robot: RobotParameters, gait: int, speed: float, case: Case,
              sol: SpeedSolution) -> dict:
    """One case's row of the document (module docstring) from its solution."""
    r = sol.result
    traj = GaitProblem(robot, gait, speed, options=r.options).evaluate(r.params).trajectory
    worst_family = min(r.margins, key=r.margins.get)
    return {"fixed_ds": case.fixed_ds, "slow_landing": case.slow_landing,
            "options": _changed_options(case.options(gait)),
            "status": r.status.value, "feasible": bool(r.feasible), "cost": round(float(r.cost), 1),
            "t_ds": round(float(traj.t_ds), 4),
            "landing_velocity": [round(float(v), 3) for v in
                                 landing_velocity(robot, gait, traj.landing_q, traj.landing_dq_minus)],
            "binding": list(r.binding), "worst_margin": rounded_margin(r.margins[worst_family]),
            "worst_family": worst_family, "solve_worst_margin": rounded_margin(min(r.solve_margins.values())),
            "start": sol.start, "starts_tried": sol.starts_tried}


def solve_shapes(robot: RobotParameters = DEFAULT_ROBOT, gaits=GAITS, speed: float = SPEED, *,
                 progress: Progress | None = None) -> dict:
    """Every case of every gait at ``speed``: the document of the module docstring."""
    doc = {"speed": speed, "landing_speed_limit": LANDING_SPEED,
           "paper_t_ds": {str(g): PAPER_T_DS[g] for g in gaits},
           "scales": {f.name: f.scale for f in FAMILY_REGISTRY}, "gaits": {}}
    total, done = len(gaits) * len(CASES), 0
    for gait in gaits:
        rows, best = {}, {}
        for case in CASES:
            warm = warm_grid = None
            if case.parent is not None:
                parent = best[case.parent]
                warm = (speed, parent.params)
                warm_grid = (parent.options.n_ds_samples, parent.options.n_ss_samples)
            sol = solve_speed(robot, gait, speed, options=case.options(gait), warm=warm,
                              warm_grid=warm_grid)
            best[(case.fixed_ds, case.slow_landing)] = sol.result
            rows[case.name(gait)] = shape_row(robot, gait, speed, case, sol)
            done += 1
            if progress is not None:
                progress(done, total, gait, case.name(gait), sol)
        doc["gaits"][str(gait)] = rows
    return doc


def _print_progress(done: int, total: int, gait: int, name: str, sol: SpeedSolution) -> None:
    r = sol.result
    print(f"shapes [{done}/{total}] gait {gait}, {name}: {r.status.value} C={r.cost:.1f} "
          f"binding {', '.join(r.binding) or '-'} {sol.wall_time:.1f}s ({sol.starts_text})",
          file=sys.stderr, flush=True)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m optimise.shapes",
                                     description="The paper's gait shapes at 0.9 m/s beside the "
                                                 "free optimum.")
    parser.add_argument("--out", type=Path, default=OUT,
                        help=f"the document to write (default {OUT})")
    args = parser.parse_args(argv)
    finished = []

    def progress(done, total, gait, name, sol):
        finished.append(done)
        _print_progress(done, total, gait, name, sol)

    try:
        doc = solve_shapes(gaits=GAITS, progress=progress)
    except KeyboardInterrupt:
        print(f"\nshapes: interrupted after {len(finished)} of {len(GAITS) * len(CASES)} "
              f"solves; {args.out} not written", file=sys.stderr)
        return EXIT_INTERRUPTED
    write_json_atomic(args.out, doc)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
