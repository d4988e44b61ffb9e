"""Command line of the validator: ``validate``.

``validate --gait {1,2} --speed V [--profile P] [--gait-file FILE] [--steps N] [--clock C] [--rrd FILE]``
    Replay an optimised gait in MuJoCo for N steps (default 6) under PD + feedforward control on
    the event clock (or ``--clock plan``, the strict mode), detect the contact events from the
    simulation and check them against the plan. Without ``--gait-file`` the gait is the cached
    one of the profile (default walkable), ``.cache/gaits/gait{g}_v{V:.3f}_{profile}.json`` under
    the current directory, or else a fresh ``optimise`` run (a subprocess; the path is printed).
    With ``--gait-file``, ``--gait`` and ``--speed`` may be left out and must match the file when
    given. Prints a table of checks, the verdict and the verdict on the other clock, writes
    ``reports/validation/gait{g}_v{speed:.2f}_{profile}.json``, and with ``--rrd`` a Rerun
    recording (``--spawn`` opens the viewer); ``--ensemble N`` replays N robots with model errors.
    Exit 0 if every check passes, 1 if any fails.

``validate model [--model PATH]``
    Load the MuJoCo model, print its bodies, actuators and contact settings, and run the three
    plan-free model checks (standing, ankle torque steps, toe pivots). Exit 0 if all pass.

``validate table --feasibility F --gait-files DIR --out V``
    Replay every feasible row of a feasibility table (``make golden``) and write the verdicts.

``validate range [--gait 1 2] [--speeds START:STOP:STEP] [--rounds N]``
    The validated speed range: the design loop at every grid speed (``make range``).

``--torque-limit JOINT=NM`` (replay, ``model`` and ``range``): a robot whose hip, knee or ankle
actuators clamp at NM N*m instead of the model file's limits; a gait is replayed only on the
robot it was planned for (``optimise --torque-limit``).

Bad input (unknown gait, bad speed, a missing, corrupt, wrong-schema or infeasible gait file,
mismatched --gait/--speed, a gait planned for other torque limits) prints one line and exits 2;
Ctrl-C stops ``validate range`` with status 130, keeping the speeds it finished.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
from pathlib import Path

from gaitspec import MAX_SPEED  # noqa: F401  (part of the CLI's API)
from gaitspec import parse_speed_range, parse_torque_limit, torque_limit_suffix, torque_limits
from gaitspec import parse_speed as _speed

EXIT_OK, EXIT_FAIL, EXIT_BAD_INPUT, EXIT_INTERRUPTED = 0, 1, 2, 130
MAX_STEPS = 200   # a longer replay is a typo (200 steps is ~2 minutes of walking)


class _Parser(argparse.ArgumentParser):
    """argparse with a one-line error message and exit status 2 on bad usage."""

    def error(self, message: str):  # noqa: D401 - argparse API
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {message} (see --help)\n")


def _whole_number(name: str, low: int, high: int):
    """An argparse type: a whole number in [low, high], else a one-line error naming ``name``."""
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be a whole number, got {text!r}") from None
        if not low <= value <= high:
            raise argparse.ArgumentTypeError(f"{name} must be between {low} and {high}, got {value}")
        return value
    return parse


def _gains(text: str) -> tuple[float, ...]:
    """One non-negative number for all six joints, or six comma-separated ones."""
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"gains must be numbers, got {text!r}") from None
    if len(values) not in (1, 6) or not all(math.isfinite(v) and v >= 0 for v in values):
        raise argparse.ArgumentTypeError(
            f"gains must be one or six non-negative numbers (ankle1,knee1,hip1,hip2,knee2,ankle2),"
            f" got {text!r}")
    return values * 6 if len(values) == 1 else values


def _number(name: str, *, zero_allowed: bool):
    """An argparse type: a finite number, positive (or non-negative), else a one-line error."""
    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be a number, got {text!r}") from None
        if not math.isfinite(value) or value < 0 or (value == 0 and not zero_allowed):
            kind = "non-negative" if zero_allowed else "positive"
            raise argparse.ArgumentTypeError(f"{name} must be {kind}, got {text!r}")
        return value
    return parse


_friction = _number("friction", zero_allowed=False)
_scale = _number("scale", zero_allowed=True)


class _BadUsage(Exception):
    """Bad input found after parsing: one line, exit 2."""


def _add_torque_limit(parser: argparse.ArgumentParser, what: str) -> None:
    parser.add_argument("--torque-limit", type=parse_torque_limit, action="append", default=[],
                        metavar="JOINT=NM",
                        help=f"{what} a robot whose JOINT (hip, knee or ankle, both legs) "
                        "actuators clamp at NM N*m instead of the model file's Table IV limits "
                        "(repeatable), e.g. knee=12.5")


def _torque_limits(args) -> dict[str, float]:
    """``--torque-limit``'s limits, {joint: N*m}; a joint given twice is bad input."""
    try:
        return torque_limits(args.torque_limit)
    except ValueError as exc:
        raise _BadUsage(str(exc)) from None


def _model_parser() -> argparse.ArgumentParser:
    from .mujoco_model import DEFAULT_MODEL_PATH

    # prog "validate": bad usage reads "validate: error: ..." as for the replay command.
    model = _Parser(prog="validate", usage="validate model [--model PATH]",
                    description="Load the MJCF model, print a summary, and run the three plan-free "
                    "model checks: standing for 2 s (weight on the soles, no slip, no other "
                    "contact), ankle torque steps (no loaded sole lifts) and toe pivots (the "
                    "pressed toe neither lifts nor slides).")
    model.add_argument("--model", type=Path, default=DEFAULT_MODEL_PATH,
                       help="MJCF file (default: %(default)s)")
    _add_torque_limit(model, "describe")
    return model


def build_parser() -> argparse.ArgumentParser:
    """The replay command's parser (``validate model`` has its own, see ``main``)."""
    from .gait_source import PROFILES
    from .mujoco_model import DEFAULT_MODEL_PATH
    from .controller import CLOCKS
    from .replay import CONTACT_VARIANT_NAMES, DEFAULT_STEPS
    from .servo import DEFAULT_KD, DEFAULT_KP, SWING_ANKLE_KD, SWING_ANKLE_KP

    p = _Parser(prog="validate", formatter_class=argparse.RawDescriptionHelpFormatter,
                usage="validate [run] --gait {1,2} --speed V [--profile P] [--gait-file FILE] [--steps N] "
                      "[--rrd FILE] [--spawn] [options]\n       validate model [--model PATH]"
                      "\n       validate table --feasibility F --gait-files DIR --out V"
                      "\n       validate range [--gait 1 2] [--speeds START:STOP:STEP]",
                description="Replay an optimised gait in MuJoCo and check that the planned contact "
                "events happen (impacts, heel/toe rotations, liftoff, no slip, no fall, tracking).",
                epilog="Subcommands: 'validate model' describes the MuJoCo model and runs its "
                "plan-free checks; 'validate table' validates a feasibility table's rows; "
                "'validate range' maps the validated speeds (each has --help).\nExit status: 0 "
                "every check passes, 1 a check fails, 2 bad input, 130 interrupted.")
    p.add_argument("--gait", type=int, choices=(1, 2),
                   help="1: flat-foot landing; 2: heel landing then forefoot impact")
    p.add_argument("--speed", type=_speed, help="mean forward speed, m/s")
    p.add_argument("--gait-file", type=Path, metavar="FILE",
                   help="gait file to replay (default: the cached optimised gait, "
                   ".cache/gaits/gait{G}_v{V:.3f}.json here, made by the optimiser if missing)")
    p.add_argument("--profile", choices=PROFILES,
                   help="how the optimiser makes the gait when no --gait-file is given: walkable "
                   "(default: design margins for walking in physics, one value for every speed), "
                   "paper (the paper's constraints only, whose optimum does not walk) or robust "
                   "(margins fitted at 0.5-0.6 m/s); cached as "
                   ".cache/gaits/gait{G}_v{V:.3f}_PROFILE.json (no suffix for paper)")
    p.add_argument("--steps", type=_whole_number("steps", 1, MAX_STEPS), default=DEFAULT_STEPS,
                   help="steps to replay (default %(default)s)")
    p.add_argument("--rrd", type=Path, metavar="FILE", help="save a Rerun recording here")
    p.add_argument("--spawn", action="store_true", help="open the Rerun viewer on the replay")
    p.add_argument("--kp", type=_gains, default=DEFAULT_KP, metavar="KP",
                   help="proportional gains, N*m/rad: one value or six (ankle1,knee1,hip1,hip2,"
                   "knee2,ankle2); default %s" % ",".join(f"{v:g}" for v in DEFAULT_KP))
    p.add_argument("--kd", type=_gains, default=DEFAULT_KD, metavar="KD",
                   help="derivative gains, N*m*s/rad: one value or six; default %s"
                   % ",".join(f"{v:g}" for v in DEFAULT_KD))
    p.add_argument("--swing-ankle", action="store_true",
                   help="give the swing leg's ankle delay-tolerant gains in single support "
                   "(Kp %.0f, Kd %.2f) instead of the base gains" % (SWING_ANKLE_KP, SWING_ANKLE_KD))
    p.add_argument("--ensemble", type=_whole_number("ensemble", 0, 64), default=0, metavar="N",
                   help="also replay N robots with model errors (masses and inertias, friction, "
                   "joint offsets, torque gain and delay, drawn with a fixed seed: "
                   "validate.model_errors), check that every one stays up and report the fraction "
                   "that passes every check (default 0: off)")
    p.add_argument("--by-family", action="store_true",
                   help="with --ensemble N: also replay the same N robots with one family of model "
                   "errors at a time and report which family makes them fall")
    p.add_argument("--report", type=Path, metavar="FILE",
                   help="JSON report path (default reports/validation/gait{G}_v{V:.2f}.json)")
    p.add_argument("--model", type=Path, default=DEFAULT_MODEL_PATH,
                   help="MJCF file (default: %(default)s)")
    p.add_argument("--friction", type=_friction, metavar="MU",
                   help="experiment: replace the floor's and feet's friction by MU")
    p.add_argument("--no-feedforward", action="store_true",
                   help="experiment: PD feedback only, no planned torques")
    p.add_argument("--feedforward-scale", type=_scale, default=1.0, metavar="S",
                   help="experiment: send the planned torques scaled by S (0.6: a plan too weak "
                        "to walk, which must fail)")
    p.add_argument("--clock", choices=CLOCKS, default=None,
                   help="the reference's clock: event (each step restarts at the sensed "
                        "touchdown, gait 2's single support at the sensed forefoot impact) or "
                        "plan (strict: the plan's own clock, timing errors accumulate); default: "
                        "the clock the gait file's design entry was validated on, else event")
    p.add_argument("--contact", choices=CONTACT_VARIANT_NAMES, default="model",
                   help="experiment: replay under this contact variant (default: the model's own "
                        "settings; see --contact-sensitivity)")
    p.add_argument("--contact-sensitivity", action="store_true",
                   help="also judge the plan under every contact variant and print each verdict "
                        "(the exit status stays that of --contact)")
    _add_torque_limit(p, "replay on (and, without --gait-file, optimise for)")
    return p


def _describe(model) -> str:
    import mujoco

    lines = [f"model: {model.nbody - 1} bodies, {model.njnt} joints, {model.nu} actuators, "
             f"total mass {model.body_mass.sum():.3f} kg"]
    for b in range(1, model.nbody):
        lines.append(f"  body {model.body(b).name:<7} mass {model.body_mass[b]:6.3f} kg  "
                     f"I_pitch {model.body_inertia[b][1]:.4f} kg*m^2")
    for a in range(model.nu):
        lo, hi = model.actuator_forcerange[a]
        lines.append(f"  actuator {model.actuator(a).name:<6} torque limit {hi:5.1f} N*m")
    opt = model.opt
    lines.append(f"  timestep {opt.timestep * 1e3:.1f} ms, integrator "
                 f"{mujoco.mjtIntegrator(opt.integrator).name}, cone {mujoco.mjtCone(opt.cone).name}, "
                 f"impratio {opt.impratio:g}, floor friction {model.geom('floor').friction[0]:g}")
    return "\n".join(lines)


def _run_model(argv) -> int:
    args = _model_parser().parse_args(argv)
    from .model_check import standing_check, toe_pivot_check, torque_step_check
    from .status import CheckStatus
    from .mujoco_model import ModelFileError, load_model, with_torque_limits

    try:
        limits = _torque_limits(args)
        model = with_torque_limits(load_model(args.model), limits)
    except (ModelFileError, _BadUsage) as exc:
        print(f"validate: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    print(_describe(model))
    reports = []

    def show(report, summary: str) -> None:
        reports.append(report)
        print(summary)
        for message in report.messages:
            print(f"  FAIL: {message}")

    r = standing_check(model)
    show(r, f"standing check: floor force {r.mean_normal_force:.2f} N vs weight {r.weight:.2f} N, "
            f"sole slip {r.max_sole_slip * 1e3:.4f} mm, sink {r.max_sink * 1e3:.3f} mm, non-sole "
            f"contacts {r.non_sole_contacts}")
    r = torque_step_check(model)
    show(r, f"torque-step check: {len(r.cases)} ankle torque steps with the centre of pressure "
            f"inside the sole, {len(r.lifted)} lifted a sole; least sole force "
            f"{r.min_sole_force:.1f} N")
    r = toe_pivot_check(args.model, torque_limits=limits)
    show(r, f"toe-pivot check: {len(r.cases)} toe pivots pressed with 40-100 N, "
            f"{len(r.lifted)} lifted the toe and {len(r.slid)} slid it; least toe force "
            f"{r.min_toe_force:.1f} N, fastest toe {r.max_toe_speed * 1e3:.1f} mm/s")
    ok = all(r.status is CheckStatus.PASS for r in reports)
    print(f"verdict: {'PASS' if ok else 'FAIL'}")
    return EXIT_OK if ok else EXIT_FAIL


def _bad(message: str) -> int:
    print(f"validate: error: {message}", file=sys.stderr)
    return EXIT_BAD_INPUT


def _run_replay(argv) -> int:
    args = build_parser().parse_args(argv)
    if args.by_family and args.ensemble == 0:
        return _bad("--by-family replays the robustness ensemble by family: give --ensemble N")
    from .checks import CheckStatus
    from .gait_source import DEFAULT_PROFILE, GaitSourceError, resolve_gait
    from .mujoco_model import ModelFileError, RobotMismatchError
    from .pipeline import validate_plan
    from .replay import ReplayOptions
    from .servo import SWING_ANKLE_KD, SWING_ANKLE_KP
    from .report import dropout_summary, report_document, report_path, table, write_report

    try:
        limits = _torque_limits(args)
        source = resolve_gait(gait=args.gait, speed=args.speed, gait_file=args.gait_file,
                              profile=args.profile, torque_limits=limits)
    except (GaitSourceError, _BadUsage) as exc:
        return _bad(str(exc))
    plan = source.plan
    options = ReplayOptions(steps=args.steps, kp=args.kp, kd=args.kd,
                            feedforward=not args.no_feedforward,
                            feedforward_scale=args.feedforward_scale, friction=args.friction,
                            model_path=str(args.model), contact=args.contact,
                            clock=args.clock or plan.controller_clock or "event",
                            swing_ankle=args.swing_ankle, torque_limits=tuple(limits.items()))
    print(f"gait {plan.gait} at {plan.speed:.3f} m/s from {source.path} ({source.kind}): step "
          f"{plan.step_length:.4f} m in {plan.step_time:.4f} s, T_DS {plan.t_ds:.4f} s")
    print(f"replay: {args.steps} steps in {args.model}, torque = tau_ff"
          f"{'' if options.feedforward else ' (zeroed)'} + Kp (q_ref - q) + Kd (qd_ref - qd), "
          f"Kp {','.join(f'{v:g}' for v in args.kp)}, Kd {','.join(f'{v:g}' for v in args.kd)}"
          + (f" (swing ankle Kp {SWING_ANKLE_KP:.0f}, Kd {SWING_ANKLE_KD:.2f} in single support)"
             if options.swing_ankle else "")
          + (f", friction {args.friction:g}" if args.friction else "")
          + (f", contact variant {args.contact}" if args.contact != "model" else "")
          + ("".join(f", {joint} torque limit {limit:g} N*m" for joint, limit in limits.items()))
          + f", on the {options.clock} clock"
          + (" (the gait file's design clock)" if args.clock is None and plan.controller_clock
             else ""))
    try:
        outcome = validate_plan(plan, options, rrd=args.rrd, spawn=args.spawn,
                                ensemble=args.ensemble)
    except (ModelFileError, RobotMismatchError) as exc:
        return _bad(str(exc))
    validation = outcome.validation
    print(table(validation))
    print(dropout_summary(validation))
    failed = validation.failed()
    sim_time = args.steps * plan.step_time
    print(f"verdict: {validation.status.value.upper()} ({validation.passed_count}/"
          f"{len(validation.checks)} checks pass; {sim_time:.2f} s simulated in "
          f"{outcome.wall_time:.2f} s)")
    for check in failed:
        print(f"  FAIL {check.name}: {check.detail or check.measured}")
    if outcome.ensemble:
        ok = sum(v.status is CheckStatus.PASS for _, v in outcome.ensemble)
        print(f"ensemble: {ok}/{len(outcome.ensemble)} robots with model errors pass every check "
              f"(pass fraction {outcome.ensemble_pass_fraction:.2f})")
    # Both clocks are reported: the chosen one decides the exit status.
    from dataclasses import replace as _replace

    from .checks import validate_trace
    from .replay import replay

    other = "plan" if options.clock == "event" else "event"
    other_validation = validate_trace(plan, replay(plan, _replace(options, clock=other)))
    print(f"on the {other} clock{' (strict)' if other == 'plan' else ''}: "
          f"{other_validation.status.value.upper()} ({other_validation.passed_count}/"
          f"{len(other_validation.checks)} checks pass"
          + (f"; failed: {', '.join(c.name for c in other_validation.failed())}"
             if other_validation.failed() else "") + ")")
    families = ()
    if args.by_family:
        from .pipeline import ensemble_by_family
        from .report import family_table

        families = ensemble_by_family(plan, options, ensemble=args.ensemble)
        print(family_table(families))
    sensitivity = ()
    if args.contact_sensitivity:
        from .pipeline import contact_sensitivity
        from .report import sensitivity_table

        sensitivity = contact_sensitivity(plan, options)
        print(sensitivity_table(sensitivity))
    # A given gait file's profile is unknown: its report has no profile suffix.
    path = args.report or report_path(plan, profile=args.profile or (
        "paper" if args.gait_file is not None else DEFAULT_PROFILE), torque_limits=limits)
    write_report(path, report_document(plan, validation, options, source=str(source.path),
                                       wall_time=outcome.wall_time, sensitivity=sensitivity,
                                       other_clock=(other, other_validation),
                                       ensemble=outcome.ensemble, families=families))
    print(f"wrote {path}")
    # The last line is the verdict again, with where to look at the replay.
    print(f"{validation.status.value.upper()}: gait {plan.gait} at {plan.speed:.3f} m/s, "
          f"{validation.passed_count}/{len(validation.checks)} checks over {args.steps} steps"
          + (f"; recording in {args.rrd} (open it with: rerun {args.rrd})" if args.rrd else ""))
    return EXIT_OK if validation.status is CheckStatus.PASS else EXIT_FAIL


def _run_table(argv) -> int:
    from .table import DEFAULT_STEPS, run

    parser = _Parser(prog="validate table", description="Replay every feasible row of a "
                     "feasibility table in MuJoCo and write the verdicts to --out (make golden).")
    parser.add_argument("--feasibility", type=Path, default=Path("reports/golden_feasibility.json"))
    parser.add_argument("--out", type=Path, default=Path("reports/golden_validation.json"))
    parser.add_argument("--gait-files", type=Path, required=True,
                        help="directory of gait{G}_v{V:.3f}.json files (optimise table --gait-files)")
    parser.add_argument("--steps", type=int, default=DEFAULT_STEPS)
    parser.add_argument("--figure", type=Path, default=Path("reports/figures/cost_vs_speed_golden.png"))
    args = parser.parse_args(argv)
    if not args.feasibility.is_file():
        print(f"validate table: error: {args.feasibility} not found", file=sys.stderr)
        return EXIT_BAD_INPUT
    try:
        return run(args.feasibility, args.gait_files, out=args.out, steps=args.steps, figure=args.figure)
    except (OSError, ValueError) as exc:
        print(f"validate table: error: {str(exc).splitlines()[0]}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print(f"validate table: interrupted; {args.out} was not written (it is written whole at "
              "the end)", file=sys.stderr)
        return EXIT_INTERRUPTED


def _run_range(argv) -> int:
    from .gait_source import DEFAULT_PROFILE, PROFILES
    from .design import MARGIN_RELIEF, MAX_ROUNDS
    from .speed_range import ENSEMBLE_SIZE, run_range

    parser = _Parser(prog="validate range", description="The validated speed range: at every "
                     "grid speed, optimise with the profile, replay over 10 steps, raise the "
                     f"margin a failed check maps to and try again (at most {MAX_ROUNDS} rounds by "
                     "default; a raise that made things worse is undone; where no start has a "
                     "feasible gait, lower "
                     + ", ".join(f"{margin} to {floor:g}" for margin, floor in MARGIN_RELIEF)
                     + "); record "
                     "the verdicts, the strict-clock verdict, the weak-plan replays, the "
                     "model-error ensemble and the cost against the paper's optimum.")
    parser.add_argument("--gait", type=int, nargs="+", choices=(1, 2), default=[1, 2])
    parser.add_argument("--speeds", type=parse_speed_range, default=parse_speed_range("0.2:0.9:0.05"),
                        help="START:STOP:STEP in m/s (default 0.2:0.9:0.05)")
    parser.add_argument("--profile", choices=PROFILES, default=DEFAULT_PROFILE)
    parser.add_argument("--out", type=Path,
                        help="the range's table (default reports/validated_range.json; with "
                        "--torque-limit knee=12.5, reports/validated_range_knee12.5.json)")
    parser.add_argument("--gait-dir", type=Path,
                        help="where the final gait file of every speed is written (default "
                        "build/validated_gaits, with the torque limits' suffix as --out)")
    parser.add_argument("--paper-table", type=Path,
                        help="feasibility table of the paper profile, for the cost of the margins "
                        "(default reports/golden_feasibility.json; none with --torque-limit, "
                        "whose robot that table is not of)")
    parser.add_argument("--ensemble", type=_whole_number("ensemble", 0, 64), default=ENSEMBLE_SIZE)
    parser.add_argument("--rounds", type=_whole_number("rounds", 1, 10), default=MAX_ROUNDS,
                        help="optimise-validate rounds per speed (default %(default)s; 1: the "
                             "profile alone)")
    parser.add_argument("--anchor", type=_speed, metavar="V",
                        help="grid speed the design starts from and works outward of, each speed "
                             "warm-started from its neighbour towards V (default: the middle "
                             "grid speed)")
    parser.add_argument("--figure", type=Path,
                        help="the validated against the feasible range (default "
                        "reports/figures/validated_range.png, with the torque limits' suffix as "
                        "--out)")
    _add_torque_limit(parser, "design for and judge on")
    args = parser.parse_args(argv)
    if args.anchor is not None and not any(abs(v - args.anchor) < 1e-9 for v in args.speeds):
        parser.error(f"--anchor {args.anchor:g} is not one of the --speeds grid speeds")
    try:
        limits = _torque_limits(args)
    except _BadUsage as exc:
        parser.error(str(exc))
    suffix = torque_limit_suffix(limits)
    args.out = args.out or Path(f"reports/validated_range{suffix}.json")
    args.gait_dir = args.gait_dir or Path(f"build/validated_gaits{suffix}")
    args.figure = args.figure or Path(f"reports/figures/validated_range{suffix}.png")
    if args.paper_table is None and not limits:
        args.paper_table = Path("reports/golden_feasibility.json")
    try:
        doc = run_range(sorted(set(args.gait)), args.speeds, out=args.out, gait_dir=args.gait_dir,
                        profile=args.profile, paper_table=args.paper_table,
                        ensemble=args.ensemble, max_rounds=args.rounds, anchor=args.anchor,
                        torque_limits=tuple(limits.items()))
    except KeyboardInterrupt:
        print(f"validate range: interrupted; the speeds finished so far are in {args.out}",
              file=sys.stderr)
        return EXIT_INTERRUPTED
    from .range_figure import plot_from_files

    plot_from_files(args.out, args.figure, args.paper_table)
    for gait, entry in sorted(doc["gaits"].items()):
        print(f"gait {gait}: feasible {entry['feasible_range']}, validated "
              f"{entry['validated_range']} over {doc['steps']} steps")
    print(f"wrote {args.out} and {args.figure}")
    return EXIT_OK


def _show_progress() -> None:
    """The library logs its progress (logger "validate"); the command shows it on stdout."""
    import logging

    class Console(logging.Handler):
        def emit(self, record):  # the console of the moment (tests swap sys.stdout)
            print(self.format(record), file=sys.stdout, flush=True)

    log = logging.getLogger("validate")
    if not any(type(h).__name__ == "Console" for h in log.handlers):
        log.addHandler(Console())
        log.setLevel(logging.INFO)
        log.propagate = False


def _dispatch(argv: list[str]) -> int:
    if argv and argv[0] == "run":  # the replay, named; the plain form stays
        argv = argv[1:]
    if argv and argv[0] == "range":
        return _run_range(argv[1:])
    if argv and argv[0] == "model":
        return _run_model(argv[1:])
    if argv and argv[0] == "table":
        return _run_table(argv[1:])
    if not argv:
        print("validate: error: the following arguments are required: COMMAND (see --help): "
              "'model', or --gait G --speed V, or --gait-file FILE", file=sys.stderr)
        return EXIT_BAD_INPUT
    return _run_replay(argv)


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    _show_progress()
    try:
        status = _dispatch(argv)
        sys.stdout.flush()  # a pipe closed early fails here, inside the handler below
        return status
    except BrokenPipeError:  # output piped into e.g. head: stop quietly
        # What is still buffered goes nowhere, so that the exit's flush cannot fail again.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return EXIT_OK


if __name__ == "__main__":
    sys.exit(main())
