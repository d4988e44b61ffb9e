"""Feasible-speed sweep by continuation (Section 5), and single-speed solves with restarts.

Continuation, per gait, over a speed grid (as the paper did, "adapting the initial conditions
for the current velocity from the previous velocity, starting from the lower or the higher
allowable speed"):

from the grid speed nearest the middle of the shipped seeds' range, up to the top of the grid and
down to the bottom, each speed warm-started from the last feasible neighbour, on the solve grid
that neighbour converged on (then, if that fails, from the default grid). Where the warm start
fails just past a feasible speed, the speed is retried from every cold start point
(``optimise.seeds``: the shipped seeds nearest in speed, then the nominal walk) before it is
called infeasible; further out, after a failure, only one start is tried, from the failed
neighbour's least-violating (minimax) point. The paper also walked inward from its highest
speed; here each run of failed speeds that has a feasible speed further out is walked back from
that speed, warm-started (secant where two feasible points allow), until one fails again; a
second look keeps the better result and counts both looks' starts. Last, each feasible speed
costlier than both feasible neighbours is solved again from the cheaper one, walking inward, so
that a chain stuck on a costlier branch can leave it. An inward pass from the
grid's ends themselves would start from the same cold points as the outward pass, so it would
repeat solves already made.

Each gait's upward and downward continuations are separate chains (``optimise.chains``), run in
this process or as tasks on a Dask cluster; the result does not depend on where or in which
order they run (each continuation is sequential and deterministic).
"""

from __future__ import annotations

import dataclasses
import logging
from dataclasses import dataclass

import numpy as np

from .layout import GaitLayout
from .parameters import RobotParameters
from .problem import GaitProblem, ProblemOptions
from .seeds import load_seeds, rescale_to_speed, start_points
from .solver import SolveResult, SolveStatus, solve

_log = logging.getLogger(__name__)  # progress lines; the optimise command shows them on stderr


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

    @property
    def starts_text(self) -> str:
        """How many starts were tried, in words ("1 start", "3 starts"), for progress lines."""
        return f"{self.starts_tried} start{'s' if self.starts_tried > 1 else ''}"


def _better(a: SolveResult | None, b: SolveResult) -> bool:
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
                warm_grid: tuple[int, int] | None = None) -> SpeedSolution:
    """Solve one speed: from ``warm`` = (speed, P) if given, then the cold start points.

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
    for name, start, grid in starts:
        # On the finer grid the seed converged on (refinement already found necessary).
        result = solve(_on_grid(problem, grid), start)
        wall, tried = wall + result.wall_time, tried + 1
        if _better(best, result):
            best, label = result, name
        if result.feasible:
            break
    return SpeedSolution(gait=gait, speed=speed, result=best, start=label, wall_time=wall,
                         starts_tried=tried)


def _progress(label: str, done: int, total: int, sol: SpeedSolution) -> None:
    width = 30
    filled = int(round(width * done / total))
    r = sol.result
    _log.info(f"{label} [{'#' * filled}{'.' * (width - filled)}] {done:3d}/{total} "
              f"v={sol.speed:.2f} {r.status.value:<14} C={r.cost:9.1f} {sol.wall_time:5.1f}s "
              f"({sol.starts_text})")


DIRECTIONS = ("up", "down")


def continuation_chain(robot: RobotParameters, gait: int, speeds: list[float], *,
                       options: ProblemOptions, progress: bool,
                       directions: tuple[str, ...] = DIRECTIONS, label: str | None = None):
    """The start speed, then the continuation in each of ``directions``, as a chain
    (``optimise.chains``): it yields each solve's request and returns {index: solution}."""
    from .chains import SolveRequest

    layout = GaitLayout.for_gait(gait)
    seeds = load_seeds(layout)
    centre = 0.5 * (min(seeds) + max(seeds)) if seeds else 0.5 * (speeds[0] + speeds[-1])
    mid = int(np.argmin([abs(v - centre) for v in speeds]))
    runs = {"up": range(mid + 1, len(speeds)), "down": range(mid - 1, -1, -1)}
    best: dict[int, SpeedSolution] = {}
    total = 1 + sum(len(runs[d]) for d in directions)
    if label is None:
        label = f"gait {gait}" + ("" if len(directions) > 1 else f" {directions[0]}")
    done = 0
    grids: dict[float, tuple[int, int]] = {}   # speed -> the grid its feasible solve ended on

    def run(index: int, warm, cold: bool, previous=None, inward: bool = False):
        nonlocal done, total
        sol = yield SolveRequest(robot=robot, gait=gait, speed=speeds[index], options=options,
                                 warm=warm, cold=cold, previous=previous,
                                 warm_grid=grids.get(warm[0]) if warm is not None else None)
        if sol.result.feasible:
            grids[sol.speed] = (sol.result.options.n_ds_samples, sol.result.options.n_ss_samples)
        if inward:  # a second look at a solved speed: keep the better, count both looks
            total += 1
            old = best[index]
            keep = sol if _better(old.result, sol.result) else old
            best[index] = dataclasses.replace(keep, wall_time=old.wall_time + sol.wall_time,
                                              starts_tried=old.starts_tried + sol.starts_tried)
        else:
            best[index] = sol
        done += 1
        if progress:
            _progress(label + (" inward" if inward else ""), done, total, sol)
        return sol

    first = yield from run(mid, None, True)
    for direction in directions:
        warm = (first.speed, first.result.params) if first.result.feasible else None
        previous, previous_ok = None, first.result.feasible
        for index in runs[direction]:
            # The secant predictor only through adjacent feasible points.
            sol = yield from run(index, warm, cold=previous_ok or warm is None,
                                 previous=previous if previous_ok else None)
            previous = warm if sol.result.feasible and previous_ok else None
            # Past a failure the next speed starts from this one's least-violating point, the
            # nearest start there is (much quicker than the last feasible speed's solution, with
            # the same verdicts).
            warm = (sol.speed, sol.result.params)
            previous_ok = sol.result.feasible
        # Inward pass: failed speeds with a feasible one further out are walked back from it,
        # as the paper walked inward from its highest speed (where the double support shortens
        # quickly with speed, a solve can fail upwards and succeed downwards).
        order = list(runs[direction])
        for gap_end in range(len(order) - 1, 0, -1):
            outer, inner = order[gap_end], order[gap_end - 1]
            if not (best[outer].result.feasible and not best[inner].result.feasible):
                continue
            warm, previous = (speeds[outer], best[outer].result.params), None
            beyond = order[gap_end + 1] if gap_end + 1 < len(order) else None
            if beyond is not None and best[beyond].result.feasible:
                previous = (speeds[beyond], best[beyond].result.params)
            for k in range(gap_end - 1, -1, -1):
                if best[order[k]].result.feasible:
                    break
                sol = yield from run(order[k], warm, cold=False, previous=previous, inward=True)
                if not sol.result.feasible:
                    break
                previous, warm = warm, (sol.speed, sol.result.params)
        # A feasible speed costlier than both feasible neighbours sits on a costlier branch than
        # one of them: it is solved again from the cheaper one (a second look: the better
        # result is kept). Walking inward, an improvement is seen by the next speed in.
        cost = lambda i: best[i].result.cost if best[i].result.feasible else None  # noqa: E731
        chain = [mid] + order
        for k in range(len(chain) - 2, 0, -1):
            here, inner, outer = cost(chain[k]), cost(chain[k - 1]), cost(chain[k + 1])
            if None in (here, inner, outer) or here <= max(inner, outer):
                continue
            source = chain[k + 1] if outer <= inner else chain[k - 1]
            yield from run(chain[k], (speeds[source], best[source].result.params), cold=False,
                           inward=True)
    return best


def sweep_gait(robot: RobotParameters, gait: int, speeds, *, options: ProblemOptions = ProblemOptions(),
               progress: bool = True) -> list[SpeedSolution]:
    """Continuation over ``speeds`` (ascending) for one gait, both directions in one chain, in
    this process; one SpeedSolution per speed."""
    from .chains import run_chains

    speeds = [float(v) for v in speeds]
    chain = continuation_chain(robot, gait, speeds, options=options, progress=progress)
    best = run_chains({"sweep": chain})["sweep"]
    return [best[i] for i in range(len(speeds))]


def sweep_chains(robot: RobotParameters, gaits, speeds, *, options: ProblemOptions,
                 progress: bool = True, prefix: str = "") -> dict[tuple[int, str], tuple[str, object]]:
    """The chains of a sweep: {(gait, direction): (chain name, chain)}.

    Each gait's two directions from its start speed are independent continuations, so they are
    separate chains (the start speed is solved in both, identically): four chains for two gaits
    keep two workers busy until near the end, where one per gait would leave one idle while the
    slower gait finishes.
    """
    speeds = [float(v) for v in speeds]
    out = {}
    for g in gaits:
        for d in DIRECTIONS:
            name = f"{prefix}gait {g} {d}"
            out[(g, d)] = (name, continuation_chain(robot, g, speeds, options=options,
                                                    progress=progress, directions=(d,),
                                                    label=name))
    return out


def merge_directions(parts: dict[str, dict[int, SpeedSolution]], n_speeds: int) -> list[SpeedSolution]:
    """One gait's per-direction results, {direction: {index: solution}}, as a list by speed."""
    merged: dict[int, SpeedSolution] = {}
    for d in DIRECTIONS:
        merged.update(parts[d])    # the start speed's two solves are identical
    return [merged[i] for i in range(n_speeds)]


def sweep(robot: RobotParameters, gaits, speeds, *, options: ProblemOptions = ProblemOptions(),
          client=None, journal=None, progress: bool = True) -> dict[int, list[SpeedSolution]]:
    """Sweep several gaits. Returns {gait: [SpeedSolution per speed]}.

    ``client``: a ``distributed.Client`` to run the chains on (``optimise.cluster``), or None to
    run them here one after another; ``journal``: an ``optimise.journal.Journal`` that records
    each finished solve and replays an interrupted run's. The result does not depend on either.
    """
    from .chains import run_chains

    gaits = list(gaits)
    speeds = [float(v) for v in speeds]
    chains = sweep_chains(robot, gaits, speeds, options=options, progress=progress)
    done = run_chains({name: chain for name, chain in chains.values()}, client=client,
                      journal=journal)
    return {g: merge_directions({d: done[chains[(g, d)][0]] for d in DIRECTIONS}, len(speeds))
            for g in gaits}


def feasible_range(solutions: list[SpeedSolution]) -> tuple[float, float] | None:
    """(lowest, highest) feasible speed, or None."""
    ok = [s.speed for s in solutions if s.result.status is SolveStatus.FEASIBLE]
    return (min(ok), max(ok)) if ok else None
