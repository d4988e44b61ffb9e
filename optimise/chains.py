"""Chains of solves, run in this process or on a Dask cluster, journaled as they finish.

A chain is a generator that yields ``SolveRequest``s one at a time and is sent each one's
``SpeedSolution`` back (a continuation along speed needs the last solution to ask for the next
solve); what it returns is its result. Chains are independent of each other (gaits, directions,
robot parameters), so ``run_chains`` keeps one solve of every unfinished chain in flight on the
cluster; inside a chain the solves stay sequential. Each solve is a deterministic function of
its request, so where it runs does not change the result, bit for bit.

The client (this process) alone writes: each finished solve goes to the journal
(``optimise.journal``) before the chain sees it. With a journal from an interrupted run, each
chain's first solves are answered from it instead of being solved again.
"""

from __future__ import annotations

from collections.abc import Generator
from dataclasses import dataclass

import numpy as np

from .parameters import RobotParameters
from .problem import ProblemOptions

Chain = Generator["SolveRequest", object, object]


@dataclass(frozen=True, kw_only=True)
class SolveRequest:
    """One solve of ``solve_speed`` (``optimise.multistart``, looked up through ``optimise.sweep``):
    its arguments."""

    robot: RobotParameters
    gait: int
    speed: float
    options: ProblemOptions
    warm: tuple[float, np.ndarray] | None = None
    cold: bool = True
    previous: tuple[float, np.ndarray] | None = None
    warm_grid: tuple[int, int] | None = None


def solve_request(request: SolveRequest):
    """The task run on a worker: the solve the request asks for."""
    from . import sweep   # looked up at call time (the tests script the solver)

    return sweep.solve_speed(request.robot, request.gait, request.speed,
                             options=request.options, warm=request.warm, cold=request.cold,
                             previous=request.previous, warm_grid=request.warm_grid)


class ReplayMismatch(ValueError):
    """The journal's solves are not the ones this run asks for."""


def run_chains(chains: dict[str, Chain], *, client=None, journal=None) -> dict[str, object]:
    """Run every chain to its end: {name: what the chain returned}.

    ``client``: a ``distributed.Client`` to submit the solves to, or None to solve them here,
    one chain after another. ``journal``: an ``optimise.journal.Journal``, or None.
    """
    replay = {name: list(journal.records.get(name, ())) if journal else [] for name in chains}
    steps = dict.fromkeys(chains, 0)
    results: dict[str, object] = {}

    def advance(name, sol):
        """Send ``sol`` to the chain; return its next (step, request) to solve, or None."""
        gen = chains[name]
        while True:
            try:
                request = gen.send(sol)
            except StopIteration as stop:
                results[name] = stop.value
                return None
            step = steps[name]
            steps[name] += 1
            if step >= len(replay[name]):
                return step, request
            sol = replay[name][step]
            if (sol.gait, sol.speed) != (request.gait, request.speed):
                raise ReplayMismatch(f"the journal's chain {name!r} solved gait {sol.gait} at "
                                     f"{sol.speed:g} m/s where this run asks for gait "
                                     f"{request.gait} at {request.speed:g} m/s")

    def finished(name, step, sol):
        if journal is not None:
            journal.append(name, step, sol)
        return advance(name, sol)

    if client is None:
        for name in chains:
            todo = advance(name, None)
            while todo is not None:
                step, request = todo
                todo = finished(name, step, solve_request(request))
        return results

    from distributed import as_completed

    pending = {}

    def submit(name, todo):
        if todo is None:
            return None
        step, request = todo
        future = client.submit(solve_request, request, pure=False)
        pending[future] = (name, step)
        return future

    futures = [f for f in (submit(name, advance(name, None)) for name in chains) if f is not None]
    queue = as_completed(futures)
    for future in queue:
        name, step = pending.pop(future)
        sol = future.result()
        future.release()
        nxt = submit(name, finished(name, step, sol))
        if nxt is not None:
            queue.add(nxt)
    return results
