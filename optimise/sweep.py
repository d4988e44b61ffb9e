"""Feasible-speed sweep by continuation (Section 5) over ``optimise.multistart``'s solves.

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
from dataclasses import dataclass, field

import numpy as np

from .layout import GaitLayout
from .multistart import SECANT_MAX_VIOLATION, SpeedSolution, better, solve_speed
from .parameters import RobotParameters
from .problem import ProblemOptions
from .seeds import load_seeds
from .solver import SolveStatus

#: ``solve_speed`` and ``SpeedSolution`` live in ``optimise.multistart``; the chains look
#: ``solve_speed`` up here at call time (so that tests can script it).
__all__ = ["DIRECTIONS", "SECANT_MAX_VIOLATION", "SpeedSolution", "continuation_chain",
           "feasible_range", "merge_directions", "solve_speed", "sweep", "sweep_chains", "sweep_gait"]

_log = logging.getLogger(__name__)  # progress lines; the optimise command shows them on stderr


def _progress(label: str, done: int, total: int, sol: SpeedSolution) -> None:
    width = 30
    filled = int(round(width * done / total))
    r = sol.result
    _log.info(f"{label} [{'#' * filled}{'.' * (width - filled)}] {done:3d}/{total} "
              f"v={sol.speed:.2f} {r.status.value:<14} C={r.cost:9.1f} {sol.wall_time:5.1f}s "
              f"({sol.starts_text})")


DIRECTIONS = ("up", "down")


@dataclass
class _ChainState:
    """The explicit state of one gait's continuation, shared by its passes (``_outward``,
    ``_inward``, ``_second_look``): the grid, the best solution per speed index, the solve grid
    each feasible speed ended on, and the progress counts."""

    robot: RobotParameters
    gait: int
    speeds: list[float]
    options: ProblemOptions
    progress: bool
    label: str
    mid: int
    total: int
    best: dict[int, SpeedSolution] = field(default_factory=dict)
    grids: dict[float, tuple[int, int]] = field(default_factory=dict)
    done: int = 0


def _solve(state: _ChainState, index: int, warm, cold: bool, previous=None, inward: bool = False):
    """One solve of the chain (a request yielded to ``optimise.chains``), recorded in ``state``.

    ``inward``: a second look at a solved speed, which keeps the better result and counts both
    looks' wall time and starts."""
    from .chains import SolveRequest

    sol = yield SolveRequest(robot=state.robot, gait=state.gait, speed=state.speeds[index],
                             options=state.options, warm=warm, cold=cold, previous=previous,
                             warm_grid=state.grids.get(warm[0]) if warm is not None else None)
    if sol.result.feasible:
        state.grids[sol.speed] = (sol.result.options.n_ds_samples, sol.result.options.n_ss_samples)
    if inward:
        state.total += 1
        old = state.best[index]
        keep = sol if better(old.result, sol.result) else old
        state.best[index] = dataclasses.replace(keep, wall_time=old.wall_time + sol.wall_time,
                                                starts_tried=old.starts_tried + sol.starts_tried)
    else:
        state.best[index] = sol
    state.done += 1
    if state.progress:
        _progress(state.label + (" inward" if inward else ""), state.done, state.total, sol)
    return sol


def _outward(state: _ChainState, order: list[int]):
    """From the start speed outwards along ``order``, each speed warm-started from the last one."""
    first = state.best[state.mid]
    warm = (first.speed, first.result.params) if first.result.feasible else None
    previous, previous_ok = None, first.result.feasible
    for index in order:
        # The secant predictor only through adjacent feasible points.
        sol = yield from _solve(state, index, warm, cold=previous_ok or warm is None,
                                previous=previous if previous_ok else None)
        previous = warm if sol.result.feasible and previous_ok else None
        # Past a failure the next speed starts from this one's least-violating point, the
        # nearest start there is (much quicker than the last feasible speed's solution, with
        # the same verdicts).
        warm = (sol.speed, sol.result.params)
        previous_ok = sol.result.feasible


def _inward(state: _ChainState, order: list[int]):
    """Failed speeds with a feasible one further out along ``order`` are walked back from it, as
    the paper walked inward from its highest speed (where the double support shortens quickly
    with speed, a solve can fail upwards and succeed downwards)."""
    best, speeds = state.best, state.speeds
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
            sol = yield from _solve(state, order[k], warm, cold=False, previous=previous,
                                    inward=True)
            if not sol.result.feasible:
                break
            previous, warm = warm, (sol.speed, sol.result.params)


def _second_look(state: _ChainState, order: list[int]):
    """A feasible speed costlier than both feasible neighbours sits on a costlier branch than
    one of them: it is solved again from the cheaper one (the better result is kept). Walking
    inward, an improvement is seen by the next speed in."""
    best, speeds = state.best, state.speeds
    cost = lambda i: best[i].result.cost if best[i].result.feasible else None  # noqa: E731
    chain = [state.mid] + order
    for k in range(len(chain) - 2, 0, -1):
        here, inner, outer = cost(chain[k]), cost(chain[k - 1]), cost(chain[k + 1])
        if None in (here, inner, outer) or here <= max(inner, outer):
            continue
        source = chain[k + 1] if outer <= inner else chain[k - 1]
        yield from _solve(state, chain[k], (speeds[source], best[source].result.params), cold=False,
                          inward=True)


def continuation_chain(robot: RobotParameters, gait: int, speeds: list[float], *,
                       options: ProblemOptions, progress: bool,
                       directions: tuple[str, ...] = DIRECTIONS, label: str | None = None):
    """The start speed, then the continuation in each of ``directions`` (outward, inward and
    second-look passes), as a chain (``optimise.chains``): it yields each solve's request and
    returns {index: solution}."""
    layout = GaitLayout.for_gait(gait)
    seeds = load_seeds(layout)
    centre = 0.5 * (min(seeds) + max(seeds)) if seeds else 0.5 * (speeds[0] + speeds[-1])
    mid = int(np.argmin([abs(v - centre) for v in speeds]))
    runs = {"up": list(range(mid + 1, len(speeds))), "down": list(range(mid - 1, -1, -1))}
    if label is None:
        label = f"gait {gait}" + ("" if len(directions) > 1 else f" {directions[0]}")
    state = _ChainState(robot=robot, gait=gait, speeds=speeds, options=options, progress=progress,
                        label=label, mid=mid, total=1 + sum(len(runs[d]) for d in directions))
    yield from _solve(state, mid, None, True)
    for direction in directions:
        yield from _outward(state, runs[direction])
        yield from _inward(state, runs[direction])
        yield from _second_look(state, runs[direction])
    return state.best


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
