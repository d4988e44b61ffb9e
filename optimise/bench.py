"""``make bench``: wall times of the optimiser on this machine (medians; the machine is shared).

- warm solve: from the converged neighbour 0.02 m/s away (the sweep's continuation step), on
  the solve grid the neighbour converged on (as the sweep starts it);
  also in the plain scaled variables, without the solver's Gauss-Newton preconditioning, for
  the ratio it gains;
- cold solve: from the shipped seeds alone, at speeds between two seeds;
- full sweep: both gaits over 0.1:1.2:0.02 m/s on a 2-worker LocalCluster, as ``optimise
  sweep`` runs it, the median of ``--sweep-repeats`` runs (``--no-sweep`` skips it);
- gradient: one batched forward-difference Jacobian (the closed-form split's) against the
  batched central one (the constrained split's), against 2n + 1 single evaluations, and against
  the exact one by the complex step (``optimise.complex_step``); the warm solve is timed with
  complex-step derivatives too;
- study: the design study of ``reports/`` (both gaits against the knee torque limit; a smaller
  one with ``--study-param``/``--study-speeds``) as the plain serial loop over its chains, then on
  a 1-worker and a 2-worker Dask LocalCluster: the wall times, the 1-to-2-worker ratio, and the
  Dask overhead (the 1-worker run against the serial loop, per solve, and the cluster's start
  apart). ``--only-study`` skips the rest.
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import time
from contextlib import nullcontext

import numpy as np

from .cluster import dask_client
from .parameters import DEFAULT_ROBOT
from .problem import GaitProblem, ProblemOptions
from .seeds import rescale_to_speed
from .solver import _Cached, solve
from .sweep import solve_speed, sweep

CASES = {1: (0.50, 0.52), 2: (0.80, 0.82)}   # (converged speed, neighbour speed)
COLD_SPEEDS = {1: (0.52, 0.63, 0.77), 2: (0.62, 0.73, 0.87)}


def _median_time(fn, repeats: int) -> tuple[float, list]:
    times, outs = [], []
    for _ in range(repeats):
        t0 = time.perf_counter()
        outs.append(fn())
        times.append(time.perf_counter() - t0)
    return statistics.median(times), outs


#: The study of reports/study_knee_torque.json (make study).
STUDY_PARAM, STUDY_SPEEDS = "knee_torque=5:30:5", "0.1:1.2:0.05"


class _Counter:
    """Stands in for a journal: counts the finished solves (the tasks a cluster ran)."""

    def __init__(self):
        self.records, self.count = {}, 0

    def append(self, chain, step, sol):
        self.count += 1


def _study_runs(params_text: list[str], speeds_text: str) -> None:
    from .cli import speed_range
    from .study import parse_parameter, run_study

    params = [parse_parameter(p) for p in params_text]
    speeds = speed_range(speeds_text)
    label = f"study {' '.join(params_text)} over {speeds_text} m/s, both gaits"
    walls, params_of = {}, {}
    for name, workers in (("serial loop", None), ("1 worker", 1), ("2 workers", 2)):
        counter = _Counter()
        t0 = time.perf_counter()
        with (nullcontext(None) if workers is None else dask_client(workers=workers)) as client:
            started = time.perf_counter()
            result = run_study(DEFAULT_ROBOT, (1, 2), speeds, params, client=client,
                               journal=counter, progress=False)
            walls[name] = time.perf_counter() - started
        params_of[name] = [s.result.params.tobytes() for c in result.cells
                           for sols in c.solutions.values() for s in sols]
        print(f"{label}: {name}: {walls[name]:.0f} s for {counter.count} solves"
              + (f" (the cluster's start, {started - t0:.1f} s, apart)" if workers else ""),
              flush=True)
    same = all(v == params_of["serial loop"] for v in params_of.values())
    overhead = walls["1 worker"] - walls["serial loop"]
    print(f"{label}: 2 workers {walls['1 worker'] / walls['2 workers']:.2f}x as fast as 1; Dask "
          f"on 1 worker against the serial loop: {overhead:+.1f} s ({1e3 * overhead / counter.count:+.0f} "
          f"ms per solve task, {100 * overhead / walls['serial loop']:+.1f} %); results "
          f"{'identical' if same else 'DIFFERENT'} bit for bit")


def _gait_runs(gait: int, v0: float, v1: float, options: ProblemOptions, repeats: int) -> None:
    """One gait's solve, derivative and Jacobian timings (a warm solve from v0 to v1 m/s)."""
    base = solve_speed(DEFAULT_ROBOT, gait, v0, options=options)
    problem = GaitProblem(DEFAULT_ROBOT, gait, v1, options=base.result.options)
    start = rescale_to_speed(problem.layout, base.result.params, v0, v1)
    warm, outs = _median_time(lambda: solve(problem, start), repeats)
    grid = f"{problem.options.n_ds_samples}/{problem.options.n_ss_samples}"
    print(f"gait {gait}: warm solve {v0:.2f} -> {v1:.2f} m/s on the {grid} grid: median "
          f"{warm:.2f} s (target 0.1 s), {outs[0].iterations} iterations, {outs[0].status.value}")
    exact_problem = problem.with_options(
        dataclasses.replace(problem.options, derivatives="complex_step"))
    exact, exact_outs = _median_time(lambda: solve(exact_problem, start), repeats)
    print(f"gait {gait}: the same warm solve with complex-step derivatives: median "
          f"{exact:.2f} s, {exact_outs[0].iterations} iterations, "
          f"{exact_outs[0].status.value}, cost {exact_outs[0].cost:.2f} against "
          f"{outs[0].cost:.2f} ({exact / warm:.2f}x the differences' time)")
    plain, plain_outs = _median_time(lambda: solve(problem, start, precondition=False),
                                     repeats)
    print(f"gait {gait}: the same warm solve in the plain scaled variables (no Gauss-Newton "
          f"preconditioning): median {plain:.2f} s, {plain_outs[0].iterations} iterations, "
          f"{plain_outs[0].status.value} ({plain / warm:.1f}x the preconditioned time)")
    cold_times = []
    for v in COLD_SPEEDS[gait]:
        t, outs = _median_time(lambda v=v: solve_speed(DEFAULT_ROBOT, gait, v, options=options), 1)
        cold_times.append(t)
        print(f"gait {gait}: cold solve at {v:.2f} m/s: {t:.2f} s, {outs[0].result.status.value} "
              f"(from {outs[0].start})")
    print(f"gait {gait}: cold solve median {statistics.median(cold_times):.2f} s (target 10 s)")
    n = problem.layout.n_params
    z = start / problem.layout.scale
    t_one, _ = _median_time(lambda: problem.evaluate(start), 20)
    cached = {central: _Cached(problem, "cost", np.ones(1, bool), central=central)
              for central in (False, True)}
    times = {}
    for central, c in cached.items():
        # A fresh point each call, so the cache never answers.
        points = iter(z + 1e-3 * k for k in range(1, 100))
        times[central], _ = _median_time(lambda c=c, points=points: c._jacobian(next(points)), 5)
    exact_cached = _Cached(exact_problem, "cost", np.ones(1, bool))
    points = iter(z + 1e-3 * k for k in range(1, 100))
    t_exact, _ = _median_time(lambda: exact_cached._jacobian(next(points)), 5)
    print(f"gait {gait}: Jacobian (cost and every constraint): forward, batched "
          f"{times[False] * 1e3:.1f} ms (the closed-form split's); central, batched "
          f"{times[True] * 1e3:.1f} ms ({times[True] / times[False]:.1f}x the forward); "
          f"central as {2 * n + 1} single evaluations {(2 * n + 1) * t_one * 1e3:.1f} ms "
          f"({(2 * n + 1) * t_one / times[True]:.1f}x the batched); exact by the complex "
          f"step, batched {t_exact * 1e3:.1f} ms ({t_exact / times[False]:.2f}x the forward; "
          f"target 2 ms)")


def _sweep_runs(options: ProblemOptions, repeats: int) -> None:
    """The full sweep of both gaits, as ``optimise sweep`` runs it, ``repeats`` times."""
    speeds = [round(0.1 + 0.02 * k, 2) for k in range(56)]
    walls = []
    for run in range(repeats):
        t0 = time.perf_counter()
        # As ``optimise sweep`` runs it: each gait's two directions as chains on two workers.
        with dask_client(workers=2) as client:
            results = sweep(DEFAULT_ROBOT, (1, 2), speeds, options=options, client=client,
                            progress=False)
        walls.append(time.perf_counter() - t0)
        solves = ", ".join(f"gait {g} {sum(s.result.feasible for s in sols)}/{len(speeds)} "
                           f"feasible in {sum(s.wall_time for s in sols):.0f} s of solves"
                           for g, sols in results.items())
        print(f"full sweep run {run + 1}: {walls[-1]:.0f} s ({solves})")
    print(f"full sweep, both gaits, 0.1:1.2:0.02 m/s on 2 workers: median "
          f"{statistics.median(walls):.0f} s of {len(walls)} runs (target 15 s)")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m optimise.bench")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--no-sweep", action="store_true", help="skip the full-sweep benchmark")
    parser.add_argument("--sweep-repeats", type=int, default=3,
                        help="full sweeps to take the median of (default 3; about 2 min each)")
    parser.add_argument("--no-study", action="store_true", help="skip the study benchmark")
    parser.add_argument("--only-study", action="store_true", help="the study benchmark alone")
    parser.add_argument("--study-param", action="append",
                        help=f"the study's parameter (default {STUDY_PARAM}; repeatable)")
    parser.add_argument("--study-speeds", default=STUDY_SPEEDS,
                        help=f"the study's speed grid (default {STUDY_SPEEDS})")
    args = parser.parse_args(argv)
    if args.only_study:
        _study_runs(args.study_param or [STUDY_PARAM], args.study_speeds)
        return 0
    options = ProblemOptions()
    for gait, (v0, v1) in CASES.items():
        _gait_runs(gait, v0, v1, options, args.repeats)
    if not args.no_sweep:
        _sweep_runs(options, args.sweep_repeats)
    if not args.no_study:
        _study_runs(args.study_param or [STUDY_PARAM], args.study_speeds)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
