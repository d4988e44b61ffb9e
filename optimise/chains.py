"""Chains of solves, run in this process or on a Dask cluster, journaled as they finish.

A chain is a generator that yields ``SolveRequest``s one at a time and is sent each one's
``SpeedSolution`` back (a continuation along speed needs the last solution to ask for the next
solve); what it returns is its result. Chains are independent of each other (gaits, directions,
robot parameters), so ``run_chains`` keeps every worker of the cluster busy with them, serving
the chains in the order given (the costliest first, where the caller knows it); inside a chain
the solves stay sequential. Each solve is a deterministic function of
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
    perturbation: object = None   # an ``optimise.rounding.Perturbation`` of every start


def solve_request(request):
    """The task run on a worker: the solve a ``SolveRequest`` asks for, or any other request's
    own ``run()`` (a chain may ask for work that is not one solve, as the designer's speeds
    are)."""
    if not isinstance(request, SolveRequest):
        return request.run()
    from . import sweep  # looked up at call time (the tests script the solver)

    return sweep.solve_speed(request.robot, request.gait, request.speed,
                             options=request.options, warm=request.warm, cold=request.cold,
                             previous=request.previous, warm_grid=request.warm_grid,
                             perturbation=request.perturbation)


class ReplayMismatch(ValueError):
    """The journal's solves are not the ones this run asks for."""


class _ChainRunner:
    """The chains' shared state: what the journal replays, how far each chain has come and what
    the finished ones returned."""

    def __init__(self, chains: dict[str, Chain], journal):
        self.chains = chains
        self.journal = journal
        self.replay = {name: list(journal.records.get(name, ())) if journal else []
                       for name in chains}
        self.steps = dict.fromkeys(chains, 0)
        self.results: dict[str, object] = {}

    def advance(self, name, sol):
        """Send ``sol`` to the chain; return its next (step, request) to solve, or None."""
        gen = self.chains[name]
        replay = self.replay[name]
        while True:
            try:
                request = gen.send(sol)
            except StopIteration as stop:
                self.results[name] = stop.value
                return None
            step = self.steps[name]
            self.steps[name] += 1
            if step >= len(replay):
                return step, request
            sol = replay[step]
            if (sol.gait, sol.speed) != (request.gait, request.speed):
                raise ReplayMismatch(f"the journal's chain {name!r} solved gait {sol.gait} at "
                                     f"{sol.speed:g} m/s where this run asks for gait "
                                     f"{request.gait} at {request.speed:g} m/s")

    def finished(self, name, step, sol):
        """Journal a solve, then send it to its chain: the chain's next (step, request), or None."""
        if self.journal is not None:
            self.journal.append(name, step, sol)
        return self.advance(name, sol)


def run_chains(chains: dict[str, Chain], *, client=None, journal=None) -> dict[str, object]:
    """Run every chain to its end: {name: what the chain returned}. ``chains`` in the order
    they are served when several have a solve ready (on a cluster).

    ``client``: a ``distributed.Client`` to submit the solves to, or None to solve them here,
    one chain after another. ``journal``: an ``optimise.journal.Journal``, or None.
    """
    runner = _ChainRunner(chains, journal)
    if client is None:
        _run_here(runner)
    else:
        _run_on_cluster(runner, client)
    return runner.results


def _run_here(runner: _ChainRunner) -> None:
    """Every chain in this process, one after another."""
    for name in runner.chains:
        todo = runner.advance(name, None)
        while todo is not None:
            step, request = todo
            todo = runner.finished(name, step, solve_request(request))


def _run_on_cluster(runner: _ChainRunner, client) -> None:
    """The chains' solves on the cluster, at most one per worker thread in flight: as a thread
    frees, the first chain (in the order given) with a request ready is served. So the chains
    given first run without waiting for the others' solves, and the long ones, given first,
    do not end the run alone on one worker while the other idles."""
    from distributed import as_completed

    pending, ready = {}, {}
    queue = as_completed()

    def fill():
        slots = max(1, sum(client.nthreads().values()))
        while ready and len(pending) < slots:
            name = next(n for n in runner.chains if n in ready)
            step, request = ready.pop(name)
            future = client.submit(solve_request, request, pure=False)
            pending[future] = (name, step)
            queue.add(future)

    for name in runner.chains:
        todo = runner.advance(name, None)
        if todo is not None:
            ready[name] = todo
    fill()
    for future in queue:
        name, step = pending.pop(future)
        sol = future.result()
        future.release()
        nxt = runner.finished(name, step, sol)
        if nxt is not None:
            ready[name] = nxt
        fill()
