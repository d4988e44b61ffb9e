"""The lower envelope of the paper's problem: at each grid speed, the cheapest feasible point
found from a stated, deterministic set of starts.

SLSQP finds a local optimum near its start. The golden table (``optimise.table``) starts each
speed from the shipped seeds only, so its cost is an upper bound on the problem's minimum and no
more. Here each speed of the grid is also solved from other starts, and the row reports the
cheapest point that is feasible (converged on the problem it was solved on, and holding every
constraint of the paper's problem on the solve, written and fine samples). Its candidates, in
the order they are solved:

1. **cold**: ``multistart.solve_speed`` from the shipped seeds, as in the golden table;
2. **double-support profile**: the double support fixed (``min_ds_duration = max_ds_duration``)
   at each of ``PROFILE_FRACTIONS`` of the cold point's step time, walked outward from the cold
   point's own fraction, down then up, each solve started from the last point of its walk that
   held on its solve grid. At a short double support the free problem is badly conditioned in
   the double support's duration (a change of 0.1 % of it moves constraints by whole limits), so
   SLSQP, started there with the duration free, stalls; fixed, the rest converges;
3. **the paper's double support** at the paper's shape speed, fixed, solved as
   ``optimise.shapes`` solves it (from the cold point, then the cold starts);
4. **space-filling starts**: ``SPACE_FILLING_STARTS`` points of a scrambled Halton design
   (seeded), each entry of the shipped seed's start moved by up to ``SPACE_FILLING_RADIUS`` of
   its block's typical magnitude;
5. **continuations**, both directions (``optimise.sweep``'s chains) on each grid of
   ``CONTINUATION_STEPS``: the study's 0.05 m/s (``make study``) and Fig. 8's sweep's 0.02 m/s
   (``make sweep``), over the same span; each of their points at a speed of this grid;
6. **neighbours' optima**, in both directions: after 1-5 at every speed, each gait's speeds
   are walked up and then, separately, down, each speed started from the best point so far of
   the neighbour before it (its step time rescaled by the speed ratio, its double support fixed
   where the neighbour's was, at the same fraction of the step).

A point found with its double support fixed is a feasible point of the paper's problem (fixing
the duration only adds a constraint), not a stationary point of it: where the cost still falls
as the double support shortens, the row's cost is the lowest found, an upper bound on the
problem's infimum. Each row says which start won (``start``) and on which problem
(``solved_with``), and lists every candidate.

The document (``optimise envelope``, ``make envelope``; ``reports/envelope.json``)::

    {"schema": "biped-envelope/1", "profile": "paper",
     "grid": {"start": .., "stop": .., "step": ..},
     "starts": {"profile_fractions": [...], "continuation_steps": [m/s, ...],
                "space_filling": {"starts": n, "radius": r, "seed": s}},
     "gaits": {"1": {"feasible_range": [lo, hi] | null,
                     "speeds": {"0.50": row, ...}}, ...}}

and each row: the feasibility table's fields (``optimise.feasibility.speed_entry``: feasible,
status, cost, step_length, t_ds, binding) of the winning point, and

    "start": the winning candidate's label, "solved_with": {option: value} the options it was
    solved with beyond the paper's (empty: the paper's problem itself),
    "grid": [n_ds_samples, n_ss_samples] it was judged on, "cold_cost": the cold candidate's
    cost (N^2*m*s), "params": P of the winning point (the optimiser's decision vector,
    ``optimise.layout``), "candidates": [[label, status, cost], ...] in solve order.
"""

from __future__ import annotations

import dataclasses
import logging
import math

import numpy as np

from .chains import SolveRequest, run_chains
from .feasibility import COST_DECIMALS, speed_entry, speed_key
from .feasibility import SCHEMA as FEASIBILITY_SCHEMA
from .layout import GaitLayout
from .multistart import SpeedSolution, better
from .parameters import DEFAULT_ROBOT, RobotParameters
from .problem import PAPER, GaitProblem, ProblemOptions
from .rounding import COST_AGREEMENT
from .seeds import start_points
from .shapes import PAPER_T_DS
from .shapes import SPEED as SHAPES_SPEED
from .solver import SolveStatus

SCHEMA = "biped-envelope/1"
#: Double-support durations of the profile, as fractions of the step time: about a factor 1.5
#: apart, from the layout's lower bound on the fraction (0.01) to most of its range.
PROFILE_FRACTIONS = (0.01, 0.015, 0.022, 0.033, 0.05, 0.075, 0.11, 0.16, 0.24, 0.36, 0.5)
SPACE_FILLING_STARTS = 3
#: Of each block's typical magnitude (``layout.Block.scale``): far enough to leave the seed's
#: basin along some directions, near enough that the feasibility phase starts close.
SPACE_FILLING_RADIUS = 0.1
SPACE_FILLING_SEED = 20240  # the Halton design's scrambling
#: m/s: the grids of the continuations among the candidates: the study's and the sweep's own
#: (``make study``, ``make sweep``), whose chains are the same and so reach the same points.
CONTINUATION_STEPS = (0.05, 0.02)

_log = logging.getLogger(__name__)  # progress lines; the optimise command shows them on stderr


@dataclasses.dataclass(frozen=True)
class Candidate:
    """One solve of a speed's envelope: what it started from (``label``) and what it gave."""

    label: str
    solution: SpeedSolution

    @property
    def result(self):
        return self.solution.result


def _fixed(options: ProblemOptions, t_ds: float) -> ProblemOptions:
    return dataclasses.replace(options, min_ds_duration=t_ds, max_ds_duration=t_ds)


def _step_time(layout: GaitLayout, params: np.ndarray, speed: float) -> float:
    """s: the step time of P at ``speed`` (step length over speed)."""
    return float(params[layout.slices["step_length"]][0]) / speed


def _ds_fraction(layout: GaitLayout, params: np.ndarray) -> float:
    return float(params[layout.slices["ds_fraction"]][0])


def _held(result) -> bool:
    """Holds on its solve grid (feasible, not converged or violated only between samples)."""
    return result.status is not SolveStatus.INFEASIBLE


def _request(robot, gait, speed, options, start, grid=None) -> SolveRequest:
    return SolveRequest(robot=robot, gait=gait, speed=speed, options=options,
                        warm=(speed, np.asarray(start, float)), cold=False, warm_grid=grid)


def _grid_of(result) -> tuple[int, int]:
    return (result.options.n_ds_samples, result.options.n_ss_samples)


def space_filling_starts(layout: GaitLayout, start: np.ndarray) -> list[np.ndarray]:
    """``SPACE_FILLING_STARTS`` points around ``start`` (n,): a scrambled Halton design, each
    entry within ``SPACE_FILLING_RADIUS`` of its block's scale, clipped to the layout's bounds."""
    from scipy.stats import qmc

    unit = qmc.Halton(d=layout.n_params, scramble=True,
                      seed=SPACE_FILLING_SEED).random(SPACE_FILLING_STARTS)
    step = SPACE_FILLING_RADIUS * layout.scale * (2.0 * unit - 1.0)
    return [np.clip(start + s, layout.lower, layout.upper) for s in step]


def speed_chain(robot: RobotParameters, gait: int, speed: float, *, options: ProblemOptions = PAPER,
                counter: list[int] | None = None):
    """Candidates 1-4 of one speed (module docstring) as a chain (``optimise.chains``); returns
    its list of ``Candidate``. ``counter``: [done, total] speeds, for a progress line."""
    layout = GaitLayout.for_gait(gait)
    cold = yield SolveRequest(robot=robot, gait=gait, speed=speed, options=options)
    found = [Candidate(f"cold, {cold.start}", cold)]
    base = cold.result
    step_time = _step_time(layout, base.params, speed)
    own = _ds_fraction(layout, base.params)
    walks = ([f for f in reversed(PROFILE_FRACTIONS) if f < own],
             [f for f in PROFILE_FRACTIONS if f > own])
    for walk in walks:
        point, grid = base.params, _grid_of(base)
        for fraction in walk:
            t_ds = fraction * step_time
            sol = yield _request(robot, gait, speed, _fixed(options, t_ds), point, grid)
            found.append(Candidate(f"T_DS fixed at {t_ds:.4f} s ({fraction:g} of the step)", sol))
            if _held(sol.result):
                point, grid = sol.result.params, _grid_of(sol.result)
    if gait in PAPER_T_DS and abs(speed - SHAPES_SPEED) < 1e-9:
        t_ds = PAPER_T_DS[gait]
        # As optimise.shapes solves it (the same request, so the same point): warm from the
        # cold point on its grid, then on the default grid, then from the cold starts.
        sol = yield SolveRequest(robot=robot, gait=gait, speed=speed, options=_fixed(options, t_ds),
                                 warm=(speed, base.params), warm_grid=_grid_of(base))
        found.append(Candidate(f"the paper's T_DS, {t_ds:.2f} s", sol))
    seed_label, seed_start, seed_grid = start_points(robot, layout, speed)[0]
    for k, start in enumerate(space_filling_starts(layout, seed_start)):
        sol = yield _request(robot, gait, speed, options, start, seed_grid)
        found.append(Candidate(f"space-filling start {k + 1} around the {seed_label}", sol))
    if counter is not None:
        counter[0] += 1
        win = best_candidate(found)
        _log.info(f"[{counter[0]:3d}/{counter[1]}] gait {gait} v={speed:.2f} own starts: "
                  f"{win.result.status.value:<14} C={win.result.cost:8.1f} ({win.label}; "
                  f"cold C={base.cost:.1f})")
    return found


def best_candidate(candidates: list[Candidate]) -> Candidate:
    """The cheapest feasible candidate; a later one displaces an earlier only if cheaper by more
    than ``rounding.COST_AGREEMENT`` (relative), so that two solves of one optimum, apart by
    rounding, do not trade places with the machine. Where none is feasible, the best by
    ``multistart.better`` (least violated)."""
    best = None
    for c in candidates:
        if best is None:
            best = c
        elif best.result.feasible and c.result.feasible:
            if c.result.cost < best.result.cost * (1.0 - COST_AGREEMENT):
                best = c
        elif better(best.result, c.result):
            best = c
    return best


def _neighbour_options(options: ProblemOptions, winner: Candidate, from_speed: float,
                       to_speed: float) -> ProblemOptions:
    """The neighbour's problem moved to ``to_speed``: its fixed double support, if any, at the
    same fraction of a step whose time scales as 1 / speed."""
    fixed = winner.result.options.max_ds_duration
    if not math.isfinite(fixed):
        return options
    return _fixed(options, fixed * from_speed / to_speed)


def pass_chain(robot: RobotParameters, gait: int, speeds: list[float], best: list[Candidate],
               direction: str, *, options: ProblemOptions = PAPER, progress: bool = False):
    """Candidate 6 in one ``direction`` ("up" or "down") over ``speeds`` (ascending), from the
    best candidates ``best`` of 1-5, as a chain; returns {index: [Candidate]} of its solves."""
    from .seeds import rescale_to_speed

    layout = GaitLayout.for_gait(gait)
    order = range(1, len(speeds)) if direction == "up" else range(len(speeds) - 2, -1, -1)
    step = -1 if direction == "up" else 1
    current = list(best)
    out: dict[int, list[Candidate]] = {}
    for index in order:
        source = current[index + step]
        if not source.result.feasible:
            continue
        v0, v = speeds[index + step], speeds[index]
        start = rescale_to_speed(layout, source.result.params, v0, v)
        sol = yield _request(robot, gait, v, _neighbour_options(options, source, v0, v), start,
                             _grid_of(source.result))
        word = "upward" if direction == "up" else "downward"
        cand = Candidate(f"the optimum at {v0:.2f} m/s, {word} pass", sol)
        out[index] = [cand]
        current[index] = best_candidate([current[index], cand])
        if progress:
            _log.info(f"gait {gait} {word} pass v={v:.2f}: {sol.result.status.value:<14} "
                      f"C={sol.result.cost:8.1f} (best {current[index].result.cost:.1f})")
    return out


def envelope(gaits, speeds, *, robot: RobotParameters = DEFAULT_ROBOT,
             options: ProblemOptions = PAPER, client=None, journal=None,
             progress: bool = False) -> dict[int, list[list[Candidate]]]:
    """Every candidate of every (gait, speed), {gait: [candidates per speed]} in ``speeds``
    order (ascending); on ``client``'s cluster or here, journaled in ``journal``; deterministic."""
    from gaitspec import parse_speed_range

    from .sweep import DIRECTIONS, sweep_chains

    gaits, speeds = list(gaits), sorted(float(v) for v in speeds)
    chains, continuations = {}, {}
    for step in CONTINUATION_STEPS:   # the long sequential chains first, so none ends alone
        grid = parse_speed_range(f"{speeds[0]:g}:{speeds[-1]:g}:{step:g}") if len(speeds) > 1 else speeds
        part = sweep_chains(robot, gaits, grid, options=options, progress=progress,
                            prefix=f"continuation {step:g} ")
        continuations[step] = (grid, part)
        chains.update({name: chain for name, chain in part.values()})
    names = {(g, i): f"gait {g} {v:.2f}" for g in gaits for i, v in enumerate(speeds)}
    counter = [0, len(names)] if progress else None
    chains.update({names[g, i]: speed_chain(robot, g, speeds[i], options=options, counter=counter)
                   for g, i in names})
    first = run_chains(chains, client=client, journal=journal)
    found = {g: [list(first[names[g, i]]) for i in range(len(speeds))] for g in gaits}
    for step, (grid, part) in continuations.items():
        for (g, direction), (name, _) in part.items():
            word = "upward" if direction == DIRECTIONS[0] else "downward"
            for j, sol in first[name].items():
                i = next((i for i, v in enumerate(speeds) if abs(v - grid[j]) < 1e-9), None)
                if i is not None:
                    found[g][i].append(Candidate(f"continuation {word} on the {step:g} m/s grid", sol))
    passes = {f"gait {g} {d} pass": pass_chain(robot, g, speeds, [best_candidate(c) for c in found[g]],
                                                d, options=options, progress=progress)
              for g in gaits for d in ("up", "down")}
    second = run_chains(passes, client=client, journal=journal)
    for g in gaits:
        for d in ("up", "down"):
            for index, cands in second[f"gait {g} {d} pass"].items():
                found[g][index] += cands
    if progress:
        for g in gaits:
            for v, cands in zip(speeds, found[g], strict=True):
                win = best_candidate(cands)
                _log.info(f"gait {g} v={v:.2f} {win.result.status.value:<14} "
                          f"C={win.result.cost:8.1f} ({win.label}; {len(cands)} candidates)")
    return found


def _solved_with(options: ProblemOptions, base: ProblemOptions) -> dict:
    return {f.name: getattr(options, f.name) for f in dataclasses.fields(options)
            if f.name not in ("n_ds_samples", "n_ss_samples")
            and getattr(options, f.name) != getattr(base, f.name)}


def envelope_row(gait: int, speed: float, candidates: list[Candidate], *,
                 options: ProblemOptions = PAPER) -> dict:
    """One speed's row of the document (module docstring)."""
    win = best_candidate(candidates)
    sol = dataclasses.replace(win.solution, gait=gait, speed=speed, rounding=None)
    row = speed_entry(sol)
    row.update(start=win.label, solved_with=_solved_with(win.result.options, options),
               grid=list(_grid_of(win.result)),
               cold_cost=round(candidates[0].result.cost, COST_DECIMALS),
               params=[float(x) for x in win.result.params],
               candidates=[[c.label, c.result.status.value, round(c.result.cost, COST_DECIMALS)]
                           for c in candidates])
    return row


def envelope_document(found: dict[int, list[list[Candidate]]], speeds,
                      grid: tuple[float, float, float], *, options: ProblemOptions = PAPER) -> dict:
    """The document of the module docstring."""
    speeds = sorted(float(v) for v in speeds)
    gaits = {}
    for gait, per_speed in sorted(found.items()):
        rows = {speed_key(v): envelope_row(gait, v, c, options=options)
                for v, c in zip(speeds, per_speed, strict=True)}
        ok = [float(k) for k, r in rows.items() if r["feasible"]]
        gaits[str(gait)] = {"feasible_range": [min(ok), max(ok)] if ok else None, "speeds": rows}
    return {"schema": SCHEMA, "profile": "paper",
            "grid": {"start": grid[0], "stop": grid[1], "step": grid[2]},
            "starts": {"profile_fractions": list(PROFILE_FRACTIONS),
                       "continuation_steps": list(CONTINUATION_STEPS),
                       "space_filling": {"starts": SPACE_FILLING_STARTS,
                                         "radius": SPACE_FILLING_RADIUS, "seed": SPACE_FILLING_SEED}},
            "gaits": gaits}


def as_feasibility(doc: dict) -> dict:
    """The envelope as a feasibility table (``optimise.feasibility``'s layout and schema), for
    the figures and the claims."""
    gaits = {g: {"feasible_range": e["feasible_range"],
                 "speeds": {k: {f: r[f] for f in ("feasible", "status", "cost", "step_length",
                                                  "t_ds", "binding")}
                            for k, r in e["speeds"].items()}}
             for g, e in doc["gaits"].items()}
    return {"schema": FEASIBILITY_SCHEMA, "grid": doc["grid"], "gaits": gaits}


def resolve_row(gait: int, speed: float, row: dict, *, robot: RobotParameters = DEFAULT_ROBOT,
                options: ProblemOptions = PAPER, perturbation=None) -> SpeedSolution:
    """A row's point solved again from itself on the problem it was found with (its
    ``solved_with`` options, on its grid): the solve that shows it converged there, and the
    report's gait file of it. ``perturbation``: as ``multistart.solve_speed``'s."""
    from .multistart import solve_speed

    return solve_speed(robot, gait, speed, options=dataclasses.replace(options, **row["solved_with"]),
                       warm=(speed, np.asarray(row["params"], float)), cold=False,
                       warm_grid=tuple(row["grid"]), perturbation=perturbation)


def row_problem(gait: int, speed: float, row: dict, *, robot: RobotParameters = DEFAULT_ROBOT,
                options: ProblemOptions = PAPER) -> GaitProblem:
    """The paper's problem at ``speed`` on the grid ``row`` was judged on (without the options
    it was solved with: its point must hold on the paper's problem itself)."""
    n_ds, n_ss = row["grid"]
    return GaitProblem(robot, gait, speed,
                       options=dataclasses.replace(options, n_ds_samples=n_ds, n_ss_samples=n_ss))


#: Relative: a point the project holds may be this much cheaper than the envelope's row before
#: the envelope is wrong (costs are written to 0.1 N^2*m*s; the solver's own tolerance is 1e-6).
ENVELOPE_TOLERANCE = 1e-3


@dataclasses.dataclass(frozen=True)
class HeldPoint:
    """A feasible point of the paper's problem recorded somewhere in the project."""

    source: str
    gait: int
    speed: float
    cost: float


def table_points(source: str, doc: dict) -> list[HeldPoint]:
    """The feasible rows of a feasibility table (``optimise.feasibility``'s layout)."""
    return [HeldPoint(source, int(g), float(v), float(r["cost"]))
            for g, e in doc["gaits"].items() for v, r in e["speeds"].items() if r["feasible"]]


def shape_points(source: str, doc: dict) -> list[HeldPoint]:
    """The feasible cases of ``optimise.shapes``' document."""
    return [HeldPoint(f"{source}, {name}", int(g), float(doc["speed"]), float(r["cost"]))
            for g, rows in doc["gaits"].items() for name, r in rows.items() if r["feasible"]]


def study_points(source: str, doc: dict, robot: RobotParameters = DEFAULT_ROBOT) -> list[HeldPoint]:
    """The feasible rows of the study's cell whose parameter values are ``robot``'s own (Table
    IV's row, for the default robot); none if the study has no such cell."""
    from .study import with_values

    for cell in doc["cells"]:
        if with_values(robot, cell["values"]) == robot:
            return table_points(source, cell)
    return []


def cheaper_points(doc: dict, points: list[HeldPoint], *,
                   tolerance: float = ENVELOPE_TOLERANCE) -> list[str]:
    """One message per held point at a speed of the envelope ``doc`` that is cheaper than its
    row by more than ``tolerance`` (relative), or feasible where the row is not."""
    out = []
    for p in points:
        row = doc["gaits"].get(str(p.gait), {}).get("speeds", {}).get(speed_key(p.speed))
        if row is None:
            continue
        where = f"gait {p.gait} at {speed_key(p.speed)} m/s"
        if not row["feasible"]:
            out.append(f"{where}: {p.source} holds a feasible point (C = {p.cost:.1f}); the "
                       f"envelope has none ({row['status']})")
        elif p.cost < row["cost"] * (1.0 - tolerance):
            out.append(f"{where}: {p.source} holds C = {p.cost:.1f}, cheaper than the envelope's "
                       f"{row['cost']:.1f} by {100 * (1 - p.cost / row['cost']):.2f} %")
    return out
