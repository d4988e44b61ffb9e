"""Command line of the optimiser: ``optimise``.

``optimise --gait {1,2} --speed V [--out FILE] [--split S] [--profile P] [--torque-limit JOINT=NM]``
(or ``optimise solve ...``)
    Find the periodic gait of minimum sthenic cost at speed V from the shipped seeds (no guess
    needed) and print a summary. Feasible: writes the gait file (default
    ``gait{g}_v{V:.3f}.json`` in the current directory) and exits 0. Infeasible: names the binding
    constraint families, writes the file (marked ``"feasible": false``) only if ``--out`` was
    given, and exits 1. ``--torque-limit knee=12.5`` plans for a robot with those actuator limits
    instead of Table IV's (recorded in the file; its default name ends ``_knee12.5``).

``optimise sweep [--gait 1 2] [--speeds START:STOP:STEP] [--out F] [--figure F] [RUN OPTIONS]``
    Map each gait's feasible speeds by continuation, with a progress line per solve; write
    ``reports/feasibility.json`` (the feasibility schema) and ``reports/figures/cost_vs_speed.png``
    (the paper's Fig. 8). The golden table of the regression tests is a separate file,
    ``reports/golden_feasibility.json``, made only by ``make golden``.

``optimise table [--gait 1 2] [--speeds START:STOP:STEP] [--out F] [--gait-files DIR] [RUN OPTIONS]``
    Solve every grid speed cold from the shipped seeds (reproducible row by row): the golden
    feasibility table of the regression tests (``make golden``).

``optimise envelope [--gait 1 2] [--speeds START:STOP:STEP] [--out F] [RUN OPTIONS]``
    The paper's problem at every grid speed from many starts (the shipped seeds, a profile of
    fixed double-support durations, space-filling starts, continuations, both neighbours'
    optima); writes the cheapest feasible point of each, with every candidate, to
    ``reports/envelope.json`` (``optimise.envelope``), the costs the report compares with the
    paper's.

``optimise study --param NAME=START:STOP:STEP [--param NAME=...] [--gait 1 2] [--speeds ...] [RUN OPTIONS]``
    Each gait's feasible speeds against one or two robot parameters (any field of the robot or
    of its actuator limits): writes ``reports/study_NAMES.json`` and the heat map
    ``reports/figures/study_NAMES.png`` (``optimise.study``).

``optimise figure [--feasibility F] [--validation V] [--out PNG]``
    Redraw Fig. 8 from a feasibility table (with validated points from ``validate table``'s V).

``optimise robot [--json]``
    Print the robot (Table I, Table IV, mu) and its analytic model at the standing pose.

RUN OPTIONS of sweep, table, envelope and study: their independent chains of solves run as tasks
on Dask distributed, by default on a local cluster of ``--workers`` processes (one per core), with
``--scheduler tcp://HOST:PORT`` on a running cluster, with ``--serial`` in this process; the
result is the same bit for bit. Each finished solve is appended to ``OUT.journal.jsonl`` beside
the output ``OUT.json``; Ctrl-C stops the run (exit 130) and ``--resume`` continues it from
there to the same result (docs/distributed.md).

Every solving command but envelope (which solves with the defaults) takes ``--derivatives
complex_step``: the solver then differentiates the cost and every constraint by the complex
step, exact to rounding (``optimise.complex_step``), instead of by finite differences (the
default, ``differences``).

Bad usage (unknown gait or parameter, a speed that is not a positive number, an empty or
reversed range, a scheduler that does not answer) prints one line and exits 2.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import signal
import sys
import time
from pathlib import Path

from gaitspec import MAX_SPEED, Y, gait_file_name, parse_number, parse_torque_limit  # noqa: F401  (MAX_SPEED: part of the CLI's API)
from gaitspec import parse_speed as speed_value
from gaitspec import parse_speed_range as speed_range
from gaitspec.atomic import read_json
from gaitspec.cli import (
    EXIT_FAIL,
    EXIT_INTERRUPTED,
    EXIT_OK,
    BadUsage,
    Parser,
    run_main,
    show_progress,
    torque_limit_args,
    whole_number,
)

EXIT_INFEASIBLE = EXIT_FAIL
SUBCOMMANDS = ("solve", "sweep", "table", "envelope", "study", "figure", "robot")


def _problem_options(args):
    import dataclasses

    from .problem import PROFILES

    profile = PROFILES[args.profile]
    return dataclasses.replace(profile, split=args.split or profile.split,
                               derivatives=getattr(args, "derivatives", None) or profile.derivatives,
                               **dict(getattr(args, "margin", None) or ()))


def margin_value(text: str) -> tuple[str, float]:
    """NAME=VALUE for one design margin of ``ProblemOptions`` (``problem.MARGIN_FIELDS``)."""
    from .problem import MARGIN_FIELDS

    name, sep, value = text.partition("=")
    if not sep or name not in MARGIN_FIELDS:
        raise argparse.ArgumentTypeError(
            f"margin must be NAME=VALUE with NAME one of {', '.join(MARGIN_FIELDS)}, got {text!r}")
    number = parse_number(value, f"margin {name} must be a number")
    if math.isnan(number) or number < 0:
        raise argparse.ArgumentTypeError(f"margin {name} must be non-negative, got {value!r}")
    return name, number


#: Knots per phase that ``--knots`` accepts: two are the phase's ends; beyond a dozen the
#: decision vector outgrows the solve grid's samples between knots.
KNOT_RANGE = (2, 12)


def knot_counts(text: str) -> tuple[int, int]:
    """SS,DS: the spline knots of single and double support (``GaitLayout``'s n_ss, n_ds)."""
    parts = text.split(",")
    try:
        n_ss, n_ds = (int(part) for part in parts)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"knots must be two whole numbers SS,DS (single, double support), got {text!r}") from None
    low, high = KNOT_RANGE
    if not (low <= n_ss <= high and low <= n_ds <= high):
        raise argparse.ArgumentTypeError(
            f"knots must be {low}-{high} per phase (both ends included), got {text!r}")
    return n_ss, n_ds


def _add_split(p: argparse.ArgumentParser) -> None:
    from .torques import SPLITS

    p.add_argument("--split", choices=SPLITS,
                   help="double-support torque split: closed_form (the paper's, Eqs. 19, 26: least "
                   "squares in Gamma), constrained (the same with the contact constraints, per "
                   "sample) or limit_weighted (least squares in each torque as a fraction of its "
                   "Table IV limit); default: the profile's (walkable: limit_weighted, paper: "
                   "closed_form)")


def _add_derivatives(p: argparse.ArgumentParser) -> None:
    from .problem import DERIVATIVES

    p.add_argument("--derivatives", choices=DERIVATIVES,
                   help="how the solver differentiates the cost and the constraints: "
                   "differences (default: forward; central with the constrained split) or "
                   "complex_step (exact to rounding; what each costs: docs/decisions.md)")


def _add_profile(p: argparse.ArgumentParser) -> None:
    from .problem import PROFILES

    p.add_argument("--profile", choices=tuple(PROFILES), default="walkable",
                   help="walkable (default): design margins for walking in physics, one value "
                   "for every speed (optimise.problem.WALKABLE); paper: the paper's constraints "
                   "only")
    p.add_argument("--margin", type=margin_value, action="append", metavar="NAME=VALUE",
                   help="override one design margin of the profile (repeatable), e.g. "
                        "torque_margin=0.1")


def _add_solve_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--gait", type=int, choices=(1, 2), required=True,
                   help="1: flat-foot landing, rear foot on its toe; 2: heel landing, both feet "
                   "rotating, then a forefoot impact")
    p.add_argument("--speed", type=speed_value, required=True, help="mean forward hip speed, m/s")
    p.add_argument("--out", type=Path, help="gait file to write (default gait{G}_v{V}.json here; "
                   "an infeasible gait is written only when --out is given)")
    _add_split(p)
    _add_derivatives(p)
    _add_profile(p)
    _add_warm_start(p)
    p.add_argument("--knots", type=knot_counts, metavar="SS,DS",
                   help="knots of each joint's spline in single and double support, both ends "
                   "included (default: the paper's, 4,2 for gait 1 and 3,3 for gait 2); more "
                   "knots give the trajectory more freedom, and the gait file records them")
    p.add_argument("--torque-limit", type=parse_torque_limit, action="append", default=[],
                   metavar="JOINT=NM",
                   help="plan for a robot whose JOINT (hip, knee or ankle, both legs) actuators "
                   "are limited to NM N*m instead of Table IV's (repeatable), e.g. knee=12.5; "
                   "the gait file records the limits, and validate --torque-limit replays it on "
                   "that robot")


def _robot(limits: dict[str, float]):
    """The robot to plan for: Table I and IV, with the torque ``limits`` in place."""
    import dataclasses

    from .parameters import DEFAULT_ROBOT

    if not limits:
        return DEFAULT_ROBOT
    return dataclasses.replace(DEFAULT_ROBOT, limits=dataclasses.replace(
        DEFAULT_ROBOT.limits, **{f"{joint}_torque": limit for joint, limit in limits.items()}))


def _add_warm_start(p: argparse.ArgumentParser) -> None:
    p.add_argument("--warm-start", type=Path, metavar="GAITFILE",
                   help="start from the solution in this gait file of the same gait (rescaled to "
                   "--speed, on the grid it converged on) before the shipped seeds")


def _add_grid_args(p: argparse.ArgumentParser, default_speeds: str) -> None:
    p.add_argument("--gait", type=int, nargs="+", choices=(1, 2), default=[1, 2])
    p.add_argument("--speeds", type=speed_range, default=speed_range(default_speeds),
                   help=f"START:STOP:STEP in m/s (default {default_speeds})")


def _add_run_args(p: argparse.ArgumentParser) -> None:
    _add_cluster_args(p)
    _add_split(p)
    _add_derivatives(p)
    _add_profile(p)


def _add_cluster_args(p: argparse.ArgumentParser) -> None:
    where = p.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int, help="size of the local Dask cluster (default: one "
                       "worker process per core)")
    where.add_argument("--scheduler", metavar="tcp://HOST:PORT",
                       help="run on this running Dask scheduler's cluster (docs/distributed.md)")
    where.add_argument("--serial", action="store_true",
                       help="no Dask: solve every chain in this process, one after another")
    p.add_argument("--resume", action="store_true",
                   help="continue an interrupted run from the journal beside the output file")


SOLVE_DESCRIPTION = ("Optimal periodic gaits of the seven-link planar biped with feet (the "
                     "paper's method, analytic model, no MuJoCo).")


def _solve_parser() -> argparse.ArgumentParser:
    """The plain form, ``optimise --gait G --speed V``."""
    p = Parser(prog="optimise", description=SOLVE_DESCRIPTION + " Other commands: "
                "optimise {sweep,table,envelope,study,figure,robot} --help.")
    _add_solve_args(p)
    return p


def build_parser() -> argparse.ArgumentParser:
    """``optimise COMMAND ...``: every subcommand."""
    top = Parser(prog="optimise", description=SOLVE_DESCRIPTION,
                  epilog="Without a command, 'optimise --gait G --speed V' is 'optimise solve'.")
    sub = top.add_subparsers(dest="command", metavar="COMMAND", parser_class=Parser,
                             required=True)
    p = sub.add_parser("solve", help="one gait at one speed", description=SOLVE_DESCRIPTION)
    _add_solve_args(p)
    _add_sweep_parser(sub)
    _add_table_parser(sub)
    _add_envelope_parser(sub)
    _add_study_parser(sub)
    _add_figure_parser(sub)
    _add_robot_parser(sub)
    return top


def _add_sweep_parser(sub) -> None:
    p = sub.add_parser("sweep", help="feasible speeds by continuation (Fig. 8)",
                       description="Map the feasible speeds of each gait by continuation and "
                       "draw the paper's Fig. 8.")
    _add_grid_args(p, "0.1:1.2:0.02")
    p.add_argument("--out", type=Path, default=Path("reports/feasibility.json"),
                   help="feasibility table to write (default %(default)s; the golden table of "
                   "make golden is reports/golden_feasibility.json)")
    p.add_argument("--figure", type=Path, default=Path("reports/figures/cost_vs_speed.png"),
                   help="Fig. 8 to draw (default %(default)s)")
    p.add_argument("--write-seeds", action="store_true",
                   help="also replace the shipped seeds (optimise/seeds/) by the feasible points")
    _add_run_args(p)


def _add_table_parser(sub) -> None:
    p = sub.add_parser("table", help="every grid speed solved cold (the golden table)",
                       description="Solve every grid speed cold from the shipped seeds "
                       "(reproducible, row by row) and write the feasibility table; the golden "
                       "table of the regression tests (make golden).")
    _add_grid_args(p, "0.1:1.2:0.05")
    p.add_argument("--out", type=Path, default=Path("reports/golden_feasibility.json"),
                   help="feasibility table to write (default %(default)s)")
    p.add_argument("--gait-files", type=Path, help="also write a gait file per feasible row here")
    p.add_argument("--write-seeds", action="store_true",
                   help="also replace the shipped seeds (optimise/seeds/) by the feasible rows")
    p.add_argument("--perturbations", type=whole_number("perturbations", 0, 20), default=0,
                   metavar="N", help="also solve each speed from its starts perturbed by a "
                   "relative 1e-9 in N seeded draws, and record whether the verdict and cost "
                   "agree (a speed where they do not is marginal: its verdict depends on the "
                   "machine's rounding; make golden uses 5)")
    _add_run_args(p)


def _add_envelope_parser(sub) -> None:
    p = sub.add_parser("envelope", help="the paper's problem from many starts: its lower envelope",
                       description="Solve every grid speed of the paper's problem from the shipped "
                       "seeds, a profile of fixed double-support durations, space-filling starts, "
                       "continuations and both neighbours' optima, and write the cheapest feasible "
                       "point of each (optimise.envelope).")
    _add_grid_args(p, "0.1:1.2:0.05")
    p.add_argument("--out", type=Path, default=Path("reports/envelope.json"),
                   help="envelope document to write (default %(default)s)")
    _add_cluster_args(p)


def _add_study_parser(sub) -> None:
    p = sub.add_parser("study", help="feasible speeds against robot parameters (heat map)",
                       description="Map each gait's feasible speeds (by continuation, as sweep) "
                       "against one or two robot parameters; write a JSON table and a heat map.")
    p.add_argument("--param", action="append", required=True, metavar="NAME=START:STOP:STEP",
                   help="a robot parameter and its values (or NAME=V1,V2,...): any field of "
                   "the robot (e.g. friction, trunk_mass) or of its actuator limits (e.g. "
                   "knee_torque, hip_power); once or twice")
    _add_grid_args(p, "0.1:1.2:0.05")
    p.add_argument("--out", type=Path,
                   help="study table to write (default reports/study_NAMES.json)")
    p.add_argument("--figure", type=Path,
                   help="heat map to draw (default reports/figures/study_NAMES.png)")
    _add_run_args(p)


def _add_figure_parser(sub) -> None:
    p = sub.add_parser("figure", help="redraw Fig. 8 from a feasibility table",
                       description="Draw Fig. 8 (cost against speed, feasible and validated "
                       "points) from a feasibility table.")
    p.add_argument("--feasibility", type=Path, default=Path("reports/golden_feasibility.json"))
    p.add_argument("--validation", type=Path, help="validate table's verdicts on it (validated points)")
    p.add_argument("--out", type=Path, default=Path("reports/figures/cost_vs_speed_golden.png"))


def _add_robot_parser(sub) -> None:
    p = sub.add_parser("robot", help="the robot's parameters and analytic model",
                       description="Print Table I, Table IV and mu as the optimiser uses them, "
                       "and the analytic model evaluated at the standing pose.")
    p.add_argument("--json", action="store_true", help="print the parameters as JSON")


def summary_lines(sol) -> list[str]:
    """Human summary of a SpeedSolution."""
    from .layout import GaitLayout

    r = sol.result
    sl = GaitLayout.for_gait(sol.gait).slices
    step_length = float(r.params[sl["step_length"]][0])
    step_time = step_length / sol.speed
    t_ds = float(r.params[sl["ds_fraction"]][0]) * step_time
    tight = sorted(r.margins.items(), key=lambda kv: kv[1])[:4]
    return [
        f"gait {sol.gait} at {sol.speed:.3f} m/s: {r.status.value.upper().replace('_', ' ')} "
        f"(from {sol.start}; {r.message})",
        f"  cost C_W {r.cost:.1f} N^2*m*s, step length {step_length:.4f} m, step time "
        f"{step_time:.4f} s, T_SS {step_time - t_ds:.4f} s, T_DS {t_ds:.4f} s",
        "  tightest margins (scaled, fine grid): " + ", ".join(f"{k} {v:+.4f}" for k, v in tight),
        f"  binding: {', '.join(r.binding) or 'none'}",
        f"  solve: {r.iterations} SLSQP iterations, {r.evaluations} batched evaluations, "
        f"{r.wall_time:.2f} s, grid {r.options.n_ds_samples}/{r.options.n_ss_samples} samples (DS/SS)"
        + (f"; {sol.starts_tried} starts tried, {sol.wall_time:.2f} s in all"
           if sol.starts_tried > 1 else ""),
    ]


def _run_solve(args) -> int:
    from .gaitfile import gait_document, write_gait_file
    from .layout import GaitLayout
    from .problem import GaitProblem
    from .sweep import solve_speed

    limits = torque_limit_args(args)
    robot = _robot(limits)
    n_ss, n_ds = args.knots or (None, None)
    layout = GaitLayout.for_gait(args.gait, n_ss=n_ss, n_ds=n_ds)
    warm, warm_grid = (None, None) if args.warm_start is None else _warm_start(args, robot, layout)
    sol = solve_speed(robot, args.gait, args.speed, options=_problem_options(args),
                      warm=warm, warm_grid=warm_grid, layout=layout)
    for line in summary_lines(sol):
        print(line)
    if sol.result.feasible or args.out is not None:
        out = args.out or Path(gait_file_name(args.gait, args.speed, torque_limits=limits))
        problem = GaitProblem(robot, args.gait, args.speed, layout=layout,
                              options=sol.result.options)
        write_gait_file(out, gait_document(problem, sol.result))
        print(f"  wrote {out}")
    if not sol.result.feasible:
        print(f"optimise: no feasible converged gait {args.gait} at {args.speed:g} m/s "
              f"({sol.result.status.value}): binding {', '.join(sol.result.binding) or 'unknown'}",
              file=sys.stderr)
        return EXIT_INFEASIBLE
    return EXIT_OK


def _warm_start(args, robot, layout):
    """((speed, P on ``layout``), (N_ds, N_ss)) of the gait file ``--warm-start`` names, or
    BadUsage. A solution on other knots is moved onto ``layout``'s (``trajectory.reknot``)."""

    import numpy as np

    from .layout import GaitLayout
    from .trajectory import reknot

    path = args.warm_start
    try:
        doc = read_json(path)   # a designed gait file may be gzip-compressed
        gait, speed = int(doc["gait"]), float(doc["speed"])
        solver = doc["solver"]
        params = np.asarray(solver["P"], dtype=float)
        grid = tuple(int(n) for n in solver["grid"])
        # Gait files record their knots; the paper's where they do not.
        n_ss, n_ds = (int(solver[k]) if k in solver else None for k in ("n_ss", "n_ds"))
    except (OSError, EOFError, ValueError, KeyError, TypeError) as exc:
        raise BadUsage(f"--warm-start {path}: not a readable gait file ({exc})") from None
    if gait != args.gait:
        raise BadUsage(f"--warm-start {path} is a gait {gait} file, not gait {args.gait}")
    try:
        own = GaitLayout.for_gait(gait, n_ss=n_ss, n_ds=n_ds)
    except ValueError as exc:
        raise BadUsage(f"--warm-start {path}: {exc}") from None
    if params.shape != (own.n_params,) or not np.all(np.isfinite(params)) or len(grid) != 2:
        raise BadUsage(f"--warm-start {path}: its solution is not a finite gait {gait} "
                        f"decision vector of {own.n_params} entries")
    if own != layout:
        params = reknot(robot, own, params, speed, layout)
    return (speed, params), grid


def _write_seeds(results) -> None:
    from .layout import GaitLayout
    from .seeds import write_seeds

    for gait, sols in results.items():
        ok = [s for s in sols if s.result.feasible]
        seeds = {s.speed: s.result.params for s in ok}
        grids = {s.speed: (s.result.options.n_ds_samples, s.result.options.n_ss_samples) for s in ok}
        print(f"  wrote {write_seeds(gait, GaitLayout.for_gait(gait), seeds, grids=grids)}")


def _grid(speeds) -> tuple[float, float, float]:
    step = round(speeds[1] - speeds[0], 6) if len(speeds) > 1 else 0.0
    return speeds[0], speeds[-1], step


def _run_identity(args, **more):
    """What a batch's result depends on, for the journal's header (a resumed run must match):
    a function, called once connected (it imports the solver's modules)."""
    def identity() -> dict:
        import dataclasses

        from .parameters import DEFAULT_ROBOT

        return {"gaits": sorted(set(args.gait)), "speeds": list(args.speeds),
                "options": dataclasses.asdict(_problem_options(args)),
                "robot": DEFAULT_ROBOT.to_dict(), **more}
    return identity


def _batch(args, command: str, identity, compute):
    """Run ``compute(client, journal)`` journaled beside ``args.out``, on the cluster the run
    options name; returns its result and the journal, or raises SystemExit with the exit status
    (130: interrupted, after saying what was finished and where it is) or BadUsage.

    The cluster is reached before anything slow is imported, so that a scheduler that does not
    answer is reported within seconds; a journal left by an interrupted run is noticed before.
    """
    from .cluster import ClusterError, dask_client, exit_now
    from .journal import Journal, JournalError, journal_path, refusal

    prog = f"optimise {command}"
    if args.workers is not None and args.workers < 1:
        raise BadUsage("--workers must be at least 1")
    path = journal_path(args.out)
    if path.exists() and not args.resume:
        raise BadUsage(refusal(path))
    where = (contextlib.nullcontext(None) if args.serial
             else dask_client(scheduler=args.scheduler, workers=args.workers))
    journal = None
    try:
        with where as client:
            journal = Journal(path, command, identity(), resume=args.resume)
            if args.resume:
                print(f"{prog}: resuming from {journal.path}: {journal.summary()}",
                      file=sys.stderr)
            result = compute(client, journal)
    except (ClusterError, JournalError) as exc:
        if journal is not None:
            journal.close()
        raise BadUsage(str(exc)) from None
    except KeyboardInterrupt:
        signal.signal(signal.SIGINT, signal.SIG_IGN)   # a second Ctrl-C: no traceback
        if journal is None:
            print(f"\n{prog}: interrupted before any solve", file=sys.stderr)
        else:
            journal.close()
            print(f"\n{prog}: interrupted: {journal.summary()} finished, journaled in "
                  f"{journal.path}; the same command with --resume continues from there",
                  file=sys.stderr)
        if not args.serial:
            exit_now(EXIT_INTERRUPTED)
        raise SystemExit(EXIT_INTERRUPTED) from None
    except Exception as exc:
        from .chains import ReplayMismatch

        if journal is not None:
            journal.close()
        if isinstance(exc, ReplayMismatch):
            raise BadUsage(f"{exc}: delete {journal.path} to start again") from None
        raise
    return result, journal


def _print_ranges(results) -> None:
    from .sweep import feasible_range

    for gait, sols in results.items():
        rng = feasible_range(sols)
        print(f"gait {gait}: feasible {f'{rng[0]:.2f}-{rng[1]:.2f} m/s' if rng else 'none'} "
              f"({sum(s.result.feasible for s in sols)}/{len(sols)} speeds)")
        marginal = [f"{s.speed:.2f}" for s in sols if s.rounding is not None and not s.rounding.agree]
        if any(s.rounding is not None for s in sols):
            print(f"  marginal to rounding: {', '.join(marginal) or 'none'}")


def _run_sweep(args) -> int:
    def compute(client, journal):
        from .parameters import DEFAULT_ROBOT
        from .sweep import sweep

        return sweep(DEFAULT_ROBOT, sorted(set(args.gait)), args.speeds,
                     options=_problem_options(args), client=client, journal=journal)

    t0 = time.perf_counter()
    results, journal = _batch(args, "sweep", _run_identity(args), compute)
    from .feasibility import feasibility_document, write_feasibility
    from .report import plot_cost_vs_speed  # matplotlib: after the batch, not before it

    doc = feasibility_document(results, _grid(args.speeds),
                               extra={"split": _problem_options(args).split, "profile": args.profile})
    write_feasibility(args.out, doc)
    plot_cost_vs_speed(doc, args.figure)
    journal.remove()
    _print_ranges(results)
    if args.write_seeds:
        _write_seeds(results)
    print(f"wrote {args.out} and {args.figure} in {time.perf_counter() - t0:.1f} s")
    return EXIT_OK


def _run_table(args) -> int:
    def compute(client, journal):
        from .table import solve_grid

        return solve_grid(sorted(set(args.gait)), args.speeds, options=_problem_options(args),
                          client=client, journal=journal, progress=True,
                          perturbations=args.perturbations)

    t0 = time.perf_counter()
    identity = _run_identity(args, perturbations=args.perturbations)
    results, journal = _batch(args, "table", identity, compute)
    from .feasibility import feasibility_document, write_feasibility
    from .table import write_gait_files

    doc = feasibility_document(results, _grid(args.speeds),
                               extra={"split": _problem_options(args).split, "profile": args.profile,
                                      "method": "cold solve per speed from the shipped seeds"})
    write_feasibility(args.out, doc)
    if args.gait_files:
        write_gait_files(results, args.gait_files)
    journal.remove()
    if args.write_seeds:
        _write_seeds(results)
    _print_ranges(results)
    print(f"wrote {args.out} in {time.perf_counter() - t0:.1f} s")
    return EXIT_OK


def _run_envelope(args) -> int:
    gaits = sorted(set(args.gait))

    def identity() -> dict:
        import dataclasses

        from .envelope import (
            CONTINUATION_STEPS,
            PROFILE_FRACTIONS,
            SPACE_FILLING_RADIUS,
            SPACE_FILLING_SEED,
            SPACE_FILLING_STARTS,
        )
        from .parameters import DEFAULT_ROBOT
        from .problem import PAPER

        return {"gaits": gaits, "speeds": list(args.speeds), "options": dataclasses.asdict(PAPER),
                "robot": DEFAULT_ROBOT.to_dict(), "profile_fractions": list(PROFILE_FRACTIONS),
                "continuation_steps": list(CONTINUATION_STEPS),
                "space_filling": [SPACE_FILLING_STARTS, SPACE_FILLING_RADIUS, SPACE_FILLING_SEED]}

    def compute(client, journal):
        from .envelope import envelope

        return envelope(gaits, args.speeds, client=client, journal=journal, progress=True)

    t0 = time.perf_counter()
    found, journal = _batch(args, "envelope", identity, compute)
    from gaitspec.atomic import write_json_atomic

    from .envelope import ENVELOPE_TOLERANCE, envelope_document

    doc = envelope_document(found, args.speeds, _grid(args.speeds))
    write_json_atomic(args.out, doc, sort_keys=True)
    journal.remove()
    for gait in gaits:
        rng = doc["gaits"][str(gait)]["feasible_range"]
        rows = doc["gaits"][str(gait)]["speeds"].values()
        lower = sum(r["feasible"] and r["cost"] < r["cold_cost"] * (1.0 - ENVELOPE_TOLERANCE)
                    for r in rows)
        print(f"gait {gait}: feasible {f'{rng[0]:.2f}-{rng[1]:.2f} m/s' if rng else 'none'}; "
              f"cheaper than the cold solve by more than {100 * ENVELOPE_TOLERANCE:g} % at "
              f"{lower} of {len(rows)} speeds")
    print(f"wrote {args.out} in {time.perf_counter() - t0:.1f} s")
    return EXIT_OK


def _run_study(args) -> int:
    from gaitspec.atomic import write_json_atomic

    from .parameters import DEFAULT_ROBOT
    from .study import (
        check_parameters,
        default_stem,
        parse_parameter,
        plot_study,
        run_study,
        study_document,  # plot_study imports matplotlib only when drawing
    )

    try:
        params = [parse_parameter(text) for text in args.param]
        check_parameters(DEFAULT_ROBOT, params)
    except ValueError as exc:
        raise BadUsage(str(exc)) from None
    stem = default_stem(params)
    args.out = args.out or Path("reports") / f"{stem}.json"
    args.figure = args.figure or Path("reports/figures") / f"{stem}.png"
    identity = _run_identity(args, parameters=[{"name": p.name, "values": list(p.values)}
                                               for p in params])
    t0 = time.perf_counter()
    result, journal = _batch(args, "study", identity, lambda client, journal: run_study(
        DEFAULT_ROBOT, sorted(set(args.gait)), args.speeds, params,
        options=_problem_options(args), client=client, journal=journal))
    doc = study_document(result, extra={"split": _problem_options(args).split, "profile": args.profile})
    write_json_atomic(args.out, doc, sort_keys=True)
    plot_study(doc, args.figure)
    journal.remove()
    fmt = lambda r: f"{r[0]:.2f}-{r[1]:.2f} m/s" if r else "none"  # noqa: E731
    for cell in doc["cells"]:
        ranges = ", ".join(f"gait {g} {fmt(e['feasible_range'])}"
                           for g, e in sorted(cell["gaits"].items()))
        print(" ".join(f"{k}={v:g}" for k, v in cell["values"].items()) + f": {ranges}")
    print(f"wrote {args.out} and {args.figure} in {time.perf_counter() - t0:.1f} s")
    return EXIT_OK


def _run_figure(args) -> int:
    from .feasibility import read_feasibility
    from .report import plot_cost_vs_speed

    try:
        doc = read_feasibility(args.feasibility, args.validation)
    except (OSError, ValueError) as exc:
        raise BadUsage(str(exc)) from None
    print(f"wrote {plot_cost_vs_speed(doc, args.out)}")
    return EXIT_OK


def _standing_pose(robot):
    import numpy as np

    q = np.zeros(9)
    q[Y] = robot.leg_reach + robot.ankle_height
    return q


def _run_robot(args) -> int:
    from .dynamics import mass_matrix
    from .kinematics import com_position
    from .parameters import DEFAULT_ROBOT

    robot = DEFAULT_ROBOT
    if args.json:
        print(json.dumps(robot.to_dict(), indent=2))
        return EXIT_OK
    q = _standing_pose(robot)
    com = com_position(robot, q)
    inertia = mass_matrix(robot, q)
    print(f"robot: total mass {robot.total_mass:.3f} kg, leg reach {robot.leg_reach:.3f} m, "
          f"sole {robot.sole_length:.3f} m (heel {robot.heel_behind_ankle:.3f} m behind the ankle, "
          f"ankle {robot.ankle_height:.3f} m high), friction {robot.friction:g}")
    lim = robot.limits
    print(f"limits (hip/knee/ankle): torque {lim.hip_torque:g}/{lim.knee_torque:g}/"
          f"{lim.ankle_torque:g} N*m, rate {lim.hip_velocity:g}/{lim.knee_velocity:g}/"
          f"{lim.ankle_velocity:g} rad/s, power {lim.hip_power:g}/{lim.knee_power:g}/"
          f"{lim.ankle_power:g} W")
    print(f"standing pose: hip height {q[Y]:.3f} m, centre of mass at x = {com[0]:+.4f} m, "
          f"height {com[1]:.4f} m; trunk-pitch inertia about the hip {inertia[6, 6]:.4f} kg*m^2")
    return EXIT_OK


RUNNERS = {"solve": _run_solve, "sweep": _run_sweep, "table": _run_table, "envelope": _run_envelope,
           "study": _run_study,
           "figure": _run_figure, "robot": _run_robot}


def _dispatch(argv: list[str]) -> int:
    if argv and (argv[0] in SUBCOMMANDS or argv[0] in ("-h", "--help")):
        args = build_parser().parse_args(argv)
        prog = "optimise" if args.command == "solve" else f"optimise {args.command}"
    else:
        args = _solve_parser().parse_args(argv)
        args.command, prog = "solve", "optimise"
    try:
        return RUNNERS[args.command](args)
    except BadUsage as exc:
        raise BadUsage(str(exc), prog=prog) from None
    except KeyboardInterrupt:
        print(f"\n{prog}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED


def main(argv: list[str] | None = None) -> int:
    # The progress goes to stderr: a solve's stdout is its summary.
    show_progress("optimise", stderr=True)
    return run_main("optimise", _dispatch, argv)


if __name__ == "__main__":
    sys.exit(main())
