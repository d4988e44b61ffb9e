"""The multi-start solve of one gait at one speed (``solve_speed``), and its result.

A speed is solved from its continuation starts when a sweep provides them (the secant predictor
through the two last feasible neighbours, the warm start from the nearest one, each first on the
solve grid that neighbour converged on), then from the cold start points of ``optimise.seeds``
(the shipped seeds nearest in speed, then the nominal walk), until one is feasible; the best
result is kept (``better``). ``optimise.sweep`` chains these solves into continuations.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from .layout import GaitLayout
from .parameters import RobotParameters
from .problem import GaitProblem, ProblemOptions
from .rounding import Perturbation, RoundingVerdict
from .seeds import rescale_to_speed, start_points
from .solver import SolveResult, solve


@dataclass(frozen=True)
class SpeedSolution:
    """The best solve found at one speed, and where it started from.

    wall_time: s, every start tried at this speed (``result.wall_time`` is the best one's only);
    starts_tried: how many start points were solved from.
    """

    gait: int
    speed: float
    result: SolveResult
    start: str
    wall_time: float
    starts_tried: int
    #: The same solve against its perturbed copies, where they were run (``optimise.rounding``).
    rounding: RoundingVerdict | None = None

    @property
    def starts_text(self) -> str:
        """How many starts were tried, in words ("1 start", "3 starts"), for progress lines."""
        return f"{self.starts_tried} start{'s' if self.starts_tried > 1 else ''}"


def better(a: SolveResult | None, b: SolveResult) -> bool:
    """Is b better than a: feasible beats not, then lower cost; among infeasible, least violated."""
    if a is None:
        return True
    if a.feasible != b.feasible:
        return b.feasible
    if b.feasible:
        return b.cost < a.cost
    worst = lambda r: min(r.solve_margins.values())  # noqa: E731
    return worst(b) > worst(a)


def _on_grid(problem: GaitProblem, grid: tuple[int, int] | None) -> GaitProblem:
    """``problem`` on the (N_ds, N_ss) solve grid ``grid`` if that is finer, else itself."""
    if grid is None or grid[1] <= problem.options.n_ss_samples:
        return problem
    return problem.with_options(dataclasses.replace(problem.options, n_ds_samples=grid[0],
                                                    n_ss_samples=grid[1]))


#: Scaled constraint units (1 = a whole limit). A secant predictor whose largest violation is
#: beyond this, and beyond the plain warm start's, extrapolated through a change of branch and is
#: dropped: across a branch change the secant lands far outside the feasible set, and its
#: feasibility phase then costs far more than the plain warm start (docs/decisions.md).
SECANT_MAX_VIOLATION = 1.0


def solve_speed(robot: RobotParameters, gait: int, speed: float, *, options: ProblemOptions,
                warm: tuple[float, np.ndarray] | None = None, cold: bool = True,
                layout: GaitLayout | None = None,
                previous: tuple[float, np.ndarray] | None = None,
                warm_grid: tuple[int, int] | None = None,
                perturbation: Perturbation | None = None) -> SpeedSolution:
    """Solve one speed: from ``warm`` = (speed, P) if given, then the cold start points.

    ``perturbation``: every start perturbed by it (``optimise.rounding``: is the verdict the
    problem's or the rounding's?).

    With ``previous`` (the feasible point before ``warm`` along a continuation), the first start
    is the secant predictor through the two, extrapolated to ``speed``, unless it violates a
    constraint by more than ``SECANT_MAX_VIOLATION`` and more than the warm start does.

    ``warm_grid``: the (N_ds, N_ss) solve grid ``warm`` converged on; the warm and secant starts
    begin on it when it is finer than ``options``' (the neighbour's re-check already found the
    coarser grid too coarse, and re-learning that costs a solve per grid: gait 2 at 0.36-0.42 m/s
    took 6-7 s per speed starting coarse, against 2 s on the neighbour's grid). If both fail
    there, they are tried again from ``options``' grid before the cold starts: the path through
    the coarse grids reaches other local optima (gait 2's collapsed double support from 0.66 m/s
    on).
    """
    problem = GaitProblem(robot, gait, speed, layout=layout, options=options)
    continued = []
    if warm is not None and previous is not None and previous[0] != warm[0]:
        slope = (warm[1] - previous[1]) / (warm[0] - previous[0])
        continued.append((f"secant from {previous[0]:.2f}, {warm[0]:.2f} m/s",
                          warm[1] + slope * (speed - warm[0])))
    if warm is not None:
        continued.append((f"warm from {warm[0]:.2f} m/s",
                          rescale_to_speed(problem.layout, warm[1], warm[0], speed)))
    warm_problem = _on_grid(problem, warm_grid)
    finer = warm_problem is not problem
    if len(continued) == 2:
        secant_worst, warm_worst = (float(np.min(warm_problem.evaluate(p).stacked()))
                                    for _, p in continued)
        if secant_worst < min(-SECANT_MAX_VIOLATION, warm_worst):
            continued = continued[1:]
    starts = [(name, p, warm_grid) for name, p in continued]
    if finer and cold:  # past a failure (cold=False) one start only, as for the cold points
        grid = f"{options.n_ds_samples}/{options.n_ss_samples}"
        starts += [(f"{name}, from the {grid} grid", p, None) for name, p in continued]
    if cold or warm is None:
        starts += start_points(robot, problem.layout, speed)
    best, label, wall, tried = None, "", 0.0, 0
    for index, (name, start, grid) in enumerate(starts):
        if perturbation is not None:
            start = perturbation.apply(start, index)
        # On the finer grid the seed converged on (refinement already found necessary).
        result = solve(_on_grid(problem, grid), start)
        wall, tried = wall + result.wall_time, tried + 1
        if better(best, result):
            best, label = result, name
        if result.feasible:
            break
    return SpeedSolution(gait=gait, speed=speed, result=best, start=label, wall_time=wall,
                         starts_tried=tried)
