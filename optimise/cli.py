"""Command line of the optimiser: ``optimise``.

``optimise --gait {1,2} --speed V [--out FILE] [--split S] [--n-ss N] [--n-ds N]``
    Find the periodic gait of minimum sthenic cost at speed V from the shipped seeds (no guess
    needed) and print a summary. Feasible: writes the gait file (default
    ``gait{g}_v{V:.3f}.json`` in the current directory) and exits 0. Infeasible: names the binding
    constraint families, writes the file (marked ``"feasible": false``) only if ``--out`` was
    given, and exits 1.

``optimise sweep --gait 1 2 --speeds START:STOP:STEP [--out F] [--figure F] [--processes N]``
    Map each gait's feasible speeds by continuation, in parallel, with a progress bar; write
    ``reports/feasibility.json`` (the feasibility schema) and ``reports/figures/cost_vs_speed.png``
    (the paper's Fig. 8). The golden table of the regression tests is a separate file,
    ``reports/golden_feasibility.json``, made only by ``make golden``.

``optimise table [--speeds START:STOP:STEP] [--out F] [--gait-files DIR]``
    Solve every grid speed cold from the shipped seeds (reproducible row by row): the golden
    feasibility table of the regression tests (``make golden``).

``optimise figure [--feasibility F] [--validation V] [--out PNG]``
    Redraw Fig. 8 from a feasibility table (with validated points from ``validate table``'s V).

``optimise robot [--json]``
    Print the robot (Table I, Table IV, mu) and its analytic model at the standing pose.

Bad usage (unknown gait, a speed that is not a positive number, an empty or reversed range)
prints one line and exits 2.
"""

from __future__ import annotations

import argparse
import json
import logging
import math
import sys
from pathlib import Path

import numpy as np

from gaitspec import MAX_SPEED, Y, gait_file_name  # noqa: F401  (MAX_SPEED: part of the CLI's API)
from gaitspec import parse_speed as speed_value

EXIT_OK, EXIT_INFEASIBLE, EXIT_BAD_INPUT = 0, 1, 2
SUBCOMMANDS = ("sweep", "table", "figure", "robot")


class _Parser(argparse.ArgumentParser):
    """argparse with a one-line error message and exit status 2 on bad usage."""

    def error(self, message: str):  # noqa: D401 - argparse API
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {message} (see --help)\n")


def speed_range(text: str) -> list[float]:
    """START:STOP:STEP, inclusive of STOP (to rounding), ascending, non-empty."""
    parts = text.split(":")
    if len(parts) != 3:
        raise argparse.ArgumentTypeError(f"speed range must be START:STOP:STEP, got {text!r}")
    start, stop = (speed_value(p) for p in parts[:2])
    try:
        step = float(parts[2])
    except ValueError:
        raise argparse.ArgumentTypeError(f"range step must be a number, got {parts[2]!r}") from None
    if not math.isfinite(step) or step <= 0:
        raise argparse.ArgumentTypeError(f"range step must be positive, got {parts[2]!r}")
    if stop < start:
        raise argparse.ArgumentTypeError(f"speed range {text!r} is reversed (STOP < START)")
    count = int(math.floor((stop - start) / step + 1e-9)) + 1
    return [round(start + k * step, 6) for k in range(count)]


def _problem_options(args):
    import dataclasses

    from .problem import PROFILES

    return dataclasses.replace(PROFILES[args.profile], split=args.split,
                               **dict(getattr(args, "margin", None) or ()))


def margin_value(text: str) -> tuple[str, float]:
    """NAME=VALUE for one design margin of ``ProblemOptions`` (``problem.MARGIN_FIELDS``)."""
    from .problem import MARGIN_FIELDS

    name, sep, value = text.partition("=")
    if not sep or name not in MARGIN_FIELDS:
        raise argparse.ArgumentTypeError(
            f"margin must be NAME=VALUE with NAME one of {', '.join(MARGIN_FIELDS)}, got {text!r}")
    try:
        number = float(value)
    except ValueError:
        raise argparse.ArgumentTypeError(f"margin {name} must be a number, got {value!r}") from None
    if math.isnan(number) or number < 0:
        raise argparse.ArgumentTypeError(f"margin {name} must be non-negative, got {value!r}")
    return name, number


def _add_split(p: argparse.ArgumentParser) -> None:
    from .torques import SPLITS

    p.add_argument("--split", choices=SPLITS, default="closed_form",
                   help="double-support torque split: the paper's closed form (Eqs. 19, 26) or "
                   "per-sample least squares with the contact constraints (default %(default)s)")


def _add_profile(p: argparse.ArgumentParser) -> None:
    from .problem import PROFILES, ROBUST

    # Said from ROBUST itself, so the help cannot drift from the profile.
    p.add_argument("--profile", choices=tuple(PROFILES), default="walkable",
                   help="walkable (default): design margins for walking in physics, one value "
                   "for every speed (optimise.problem.WALKABLE); paper: the paper's constraints "
                   "only; robust: plus design "
                   f"margins for running the plan on a robot (min T_DS "
                   f"{ROBUST.min_ds_duration * 1e3:g} ms, {ROBUST.swing_clearance * 1e2:g} cm "
                   f"swing clearance, landing contact under {ROBUST.max_landing_speed:g} m/s "
                   f"({ROBUST.heel_landing_speed:g} m/s for gait 2's heel), "
                   f"{ROBUST.friction_margin * 100:g} %% friction reserve, friction held with "
                   f"{ROBUST.friction_load_reserve * 100:g} %% of the weight less normal force, "
                   f"{ROBUST.torque_margin * 100:g} %% torque reserve; optimise.problem.ROBUST)")
    p.add_argument("--margin", type=margin_value, action="append", metavar="NAME=VALUE",
                   help="override one design margin of the profile (repeatable), e.g. "
                        "torque_margin=0.1")


def _solve_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="optimise", description="Optimal periodic gaits of the seven-link planar "
                "biped with feet (the paper's method, analytic model, no MuJoCo).",
                epilog="Other commands: 'optimise sweep --help', 'optimise table --help', "
                "'optimise figure --help', 'optimise robot --help'.")
    p.add_argument("--gait", type=int, choices=(1, 2), required=True,
                   help="1: flat-foot landing, rear foot on its toe; 2: heel landing, both feet "
                   "rotating, then a forefoot impact")
    p.add_argument("--speed", type=speed_value, required=True, help="mean forward hip speed, m/s")
    p.add_argument("--out", type=Path, help="gait file to write (default gait{G}_v{V}.json here; "
                   "an infeasible gait is written only when --out is given)")
    _add_split(p)
    _add_profile(p)
    return p


def _sweep_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="optimise sweep", description="Map the feasible speeds of each gait by "
                "continuation and draw the paper's Fig. 8.")
    p.add_argument("--gait", type=int, nargs="+", choices=(1, 2), default=[1, 2])
    p.add_argument("--speeds", type=speed_range, default=speed_range("0.1:1.2:0.02"),
                   help="START:STOP:STEP in m/s (default 0.1:1.2:0.02)")
    p.add_argument("--out", type=Path, default=Path("reports/feasibility.json"),
                   help="feasibility table to write (default %(default)s; the golden table of "
                   "make golden is reports/golden_feasibility.json)")
    p.add_argument("--figure", type=Path, default=Path("reports/figures/cost_vs_speed.png"))
    p.add_argument("--processes", type=int, default=2, help="worker processes (default 2)")
    _add_split(p)
    p.add_argument("--write-seeds", action="store_true",
                   help="also replace the shipped seeds (optimise/seeds/) by the feasible points")
    _add_profile(p)
    return p


def _table_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="optimise table", description="Solve every grid speed cold from the shipped "
                "seeds (reproducible, row by row) and write the feasibility table; the golden "
                "table of the regression tests (make golden).")
    p.add_argument("--gait", type=int, nargs="+", choices=(1, 2), default=[1, 2])
    p.add_argument("--speeds", type=speed_range, default=speed_range("0.1:1.2:0.05"),
                   help="START:STOP:STEP in m/s (default 0.1:1.2:0.05)")
    p.add_argument("--out", type=Path, default=Path("reports/golden_feasibility.json"))
    p.add_argument("--gait-files", type=Path, help="also write a gait file per feasible row here")
    p.add_argument("--write-seeds", action="store_true",
                   help="also replace the shipped seeds (optimise/seeds/) by the feasible rows")
    p.add_argument("--processes", type=int, default=2)
    _add_split(p)
    _add_profile(p)
    return p


def _figure_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="optimise figure", description="Draw Fig. 8 (cost against speed, feasible "
                "and validated points) from a feasibility table.")
    p.add_argument("--feasibility", type=Path, default=Path("reports/golden_feasibility.json"))
    p.add_argument("--validation", type=Path, help="validate table's verdicts on it (validated points)")
    p.add_argument("--out", type=Path, default=Path("reports/figures/cost_vs_speed_golden.png"))
    return p


def _robot_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="optimise robot", description="Print Table I, Table IV and mu as the "
                "optimiser uses them, and the analytic model evaluated at the standing pose.")
    p.add_argument("--json", action="store_true", help="print the parameters as JSON")
    return p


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


def _run_solve(argv) -> int:
    args = _solve_parser().parse_args(argv)
    from .gaitfile import gait_document, write_gait_file
    from .parameters import DEFAULT_ROBOT
    from .problem import GaitProblem
    from .sweep import solve_speed

    sol = solve_speed(DEFAULT_ROBOT, args.gait, args.speed, options=_problem_options(args))
    for line in summary_lines(sol):
        print(line)
    if sol.result.feasible or args.out is not None:
        out = args.out or Path(gait_file_name(args.gait, args.speed))
        problem = GaitProblem(DEFAULT_ROBOT, args.gait, args.speed, options=sol.result.options)
        write_gait_file(out, gait_document(problem, sol.result))
        print(f"  wrote {out}")
    if not sol.result.feasible:
        print(f"optimise: no feasible converged gait {args.gait} at {args.speed:g} m/s "
              f"({sol.result.status.value}): binding {', '.join(sol.result.binding) or 'unknown'}",
              file=sys.stderr)
        return EXIT_INFEASIBLE
    return EXIT_OK


def _write_seeds(results) -> None:
    from .layout import GaitLayout
    from .seeds import write_seeds

    for gait, sols in results.items():
        ok = [s for s in sols if s.result.feasible]
        seeds = {s.speed: s.result.params for s in ok}
        grids = {s.speed: (s.result.options.n_ds_samples, s.result.options.n_ss_samples) for s in ok}
        print(f"  wrote {write_seeds(gait, GaitLayout.for_gait(gait), seeds, grids=grids)}")


def _run_sweep(argv) -> int:
    args = _sweep_parser().parse_args(argv)
    from .feasibility import feasibility_document, write_feasibility
    from .parameters import DEFAULT_ROBOT
    from .report import plot_cost_vs_speed
    from .sweep import feasible_range, sweep
    import time

    if args.processes < 1:
        print("optimise sweep: error: --processes must be at least 1", file=sys.stderr)
        return EXIT_BAD_INPUT
    t0 = time.perf_counter()
    results = sweep(DEFAULT_ROBOT, sorted(set(args.gait)), args.speeds,
                    options=_problem_options(args), processes=args.processes)
    wall = time.perf_counter() - t0
    speeds = args.speeds
    step = round(speeds[1] - speeds[0], 6) if len(speeds) > 1 else 0.0
    doc = feasibility_document(results, (speeds[0], speeds[-1], step),
                               extra={"split": args.split, "profile": args.profile})
    write_feasibility(args.out, doc)
    plot_cost_vs_speed(doc, args.figure)
    for gait, sols in results.items():
        rng = feasible_range(sols)
        text = f"{rng[0]:.2f}-{rng[1]:.2f} m/s" if rng else "none"
        print(f"gait {gait}: feasible {text} ({sum(s.result.feasible for s in sols)}/{len(sols)} speeds)")
    if args.write_seeds:
        _write_seeds(results)
    print(f"wrote {args.out} and {args.figure} in {wall:.1f} s")
    return EXIT_OK


def _run_table(argv) -> int:
    args = _table_parser().parse_args(argv)
    from .feasibility import feasibility_document, write_feasibility
    from .sweep import feasible_range
    from .table import solve_grid, write_gait_files
    import time

    if args.processes < 1:
        print("optimise table: error: --processes must be at least 1", file=sys.stderr)
        return EXIT_BAD_INPUT
    t0 = time.perf_counter()
    results = solve_grid(sorted(set(args.gait)), args.speeds, options=_problem_options(args),
                         processes=args.processes, progress=True)
    speeds = args.speeds
    step = round(speeds[1] - speeds[0], 6) if len(speeds) > 1 else 0.0
    doc = feasibility_document(results, (speeds[0], speeds[-1], step),
                               extra={"split": args.split, "profile": args.profile,
                                      "method": "cold solve per speed from the shipped seeds"})
    write_feasibility(args.out, doc)
    if args.gait_files:
        write_gait_files(results, args.gait_files)
    if args.write_seeds:
        _write_seeds(results)
    for gait, sols in results.items():
        rng = feasible_range(sols)
        print(f"gait {gait}: feasible {f'{rng[0]:.2f}-{rng[1]:.2f} m/s' if rng else 'none'} "
              f"({sum(s.result.feasible for s in sols)}/{len(sols)} speeds)")
    print(f"wrote {args.out} in {time.perf_counter() - t0:.1f} s")
    return EXIT_OK


def _run_figure(argv) -> int:
    args = _figure_parser().parse_args(argv)
    from .feasibility import read_feasibility
    from .report import plot_cost_vs_speed

    try:
        doc = read_feasibility(args.feasibility, args.validation)
    except (OSError, ValueError) as exc:
        print(f"optimise figure: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    print(f"wrote {plot_cost_vs_speed(doc, args.out)}")
    return EXIT_OK


def _standing_pose(robot) -> np.ndarray:
    q = np.zeros(9)
    q[Y] = robot.leg_reach + robot.ankle_height
    return q


def _run_robot(argv) -> int:
    args = _robot_parser().parse_args(argv)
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


def _show_progress() -> None:
    """The library logs its progress (logger "optimise"); the command shows it, bare, on stderr."""
    log = logging.getLogger("optimise")
    if not log.handlers:
        handler = logging.StreamHandler(sys.stderr)
        handler.setFormatter(logging.Formatter("%(message)s"))
        log.addHandler(handler)
        log.setLevel(logging.INFO)


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    _show_progress()
    if argv and argv[0] in SUBCOMMANDS:
        return {"sweep": _run_sweep, "table": _run_table, "figure": _run_figure,
                "robot": _run_robot}[argv[0]](argv[1:])
    return _run_solve(argv)


if __name__ == "__main__":
    sys.exit(main())
