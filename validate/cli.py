"""Command line of the validator: ``validate``.

``validate --gait {1,2} --speed V [--gait-file FILE] [--steps N] [--delay MS] [--ensemble N] [--rrd FILE]``
    Replay a gait in MuJoCo under the robot's servo (1 kHz, ``--delay`` ms of measurement
    delay, torques clamped at the limits) and its controller (the plan's torques plus the
    time-varying LQR, or ``--controller pd``), detect the contact events from the simulation and
    check them against the plan. At a speed of the committed validated range the gait is the
    range's designed gait file, judged as the range judged it (its steps and its ensemble) and
    the range's verdict quoted; elsewhere (or with ``--fresh``) the cached optimised gait of the
    profile, ``.cache/gaits/gait{g}_v{V:.3f}_{profile}.json``, or else a fresh ``optimise`` run
    (a subprocess). With ``--gait-file``, ``--gait`` and ``--speed`` may be left out and must
    match the file when given. Prints a table of checks, the verdict and the verdict on the
    other clock, writes ``reports/validation/gait{g}_v{speed:.2f}_{profile}.json``, with
    ``--rrd`` a Rerun recording, with ``--controller-out`` the controller file, with ``--radii``
    the robustness radii. Exit 0 if every check passes, 1 if any fails.

``validate model [--model PATH]``
    Load the MuJoCo model, print its bodies, actuators and contact settings, and run the three
    plan-free model checks (standing, ankle torque steps, toe pivots) under the servo at each
    delay of ``model_check.CHECK_DELAYS``. Exit 0 if all pass.

``validate table --feasibility F --gait-files DIR --out V``
    Replay every feasible row of a feasibility table (``make golden``) and write the verdicts.

``--torque-limit JOINT=NM`` (replay and ``model``): a robot whose hip, knee or ankle
actuators clamp at NM N*m instead of the model file's limits; a gait is replayed only on the
robot it was planned for (``optimise --torque-limit``).

Bad input (unknown gait, bad speed, a missing, corrupt, wrong-schema or infeasible gait file,
mismatched --gait/--speed, a gait planned for other torque limits) prints one line and exits 2.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from gaitspec import MAX_SPEED, parse_number, parse_torque_limit  # noqa: F401  (re-exported: the CLI's API)
from gaitspec import parse_speed as _speed
from gaitspec.cli import (
    EXIT_BAD_INPUT,
    EXIT_FAIL,
    EXIT_INTERRUPTED,
    EXIT_OK,
    BadUsage,
    Parser,
    add_torque_limit,
    run_main,
    show_progress,
    torque_limit_args,
    whole_number,
)

MAX_STEPS = 200   # a longer replay is a typo (200 steps is ~2 minutes of walking)


def _number(name: str, *, zero_allowed: bool):
    """An argparse type: a finite number, positive (or non-negative), else a one-line error."""
    def parse(text: str) -> float:
        value = parse_number(text, f"{name} must be a number")
        if not math.isfinite(value) or value < 0 or (value == 0 and not zero_allowed):
            kind = "non-negative" if zero_allowed else "positive"
            raise argparse.ArgumentTypeError(f"{name} must be {kind}, got {text!r}")
        return value
    return parse


_friction = _number("friction", zero_allowed=False)
_scale = _number("scale", zero_allowed=True)
_delay_ms = _number("delay", zero_allowed=True)


def _delay(text: str) -> float:
    """--delay in ms, as s: a whole number of the servo's samples."""
    from .servo import Servo

    value = _delay_ms(text) / 1e3
    try:
        Servo(delay=value)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    return value


def _model_parser() -> argparse.ArgumentParser:
    from .mujoco_model import DEFAULT_MODEL_PATH

    # prog "validate": bad usage reads "validate: error: ..." as for the replay command.
    model = Parser(prog="validate", usage="validate model [--model PATH]",
                    description="Load the MJCF model, print a summary, and run the three plan-free "
                    "model checks: standing for 2 s (weight on the soles, no slip, no other "
                    "contact), ankle torque steps (no loaded sole lifts) and toe pivots (the "
                    "pressed toe neither lifts nor slides).")
    model.add_argument("--model", type=Path, default=DEFAULT_MODEL_PATH,
                       help="MJCF file (default: %(default)s)")
    add_torque_limit(model, "describe")
    return model


def build_parser() -> argparse.ArgumentParser:
    """The replay command's parser (``validate model`` has its own, see ``main``)."""
    from .mujoco_model import DEFAULT_MODEL_PATH

    p = Parser(prog="validate", formatter_class=argparse.RawDescriptionHelpFormatter,
                usage="validate [run] --gait {1,2} --speed V [--profile P] [--gait-file FILE] [--steps N] "
                      "[--rrd FILE] [--spawn] [options]\n       validate model [--model PATH]"
                      "\n       validate table --feasibility F --gait-files DIR --out V",
                description="Replay an optimised gait in MuJoCo and check that the planned contact "
                "events happen (impacts, heel/toe rotations, liftoff, no slip, no fall, tracking).",
                epilog="Subcommands: 'validate model' describes the MuJoCo model and runs its "
                "plan-free checks; 'validate table' validates a feasibility table's rows (each has "
                "--help); 'design range' maps the validated speeds.\nExit status: 0 "
                "every check passes, 1 a check fails, 2 bad input, 130 interrupted.")
    _add_gait_args(p)
    _add_replay_args(p)
    _add_robustness_args(p)
    p.add_argument("--report", type=Path, metavar="FILE",
                   help="JSON report path (default reports/validation/gait{G}_v{V:.2f}.json)")
    p.add_argument("--model", type=Path, default=DEFAULT_MODEL_PATH,
                   help="MJCF file (default: %(default)s)")
    _add_experiment_args(p)
    add_torque_limit(p, "replay on (and, without --gait-file, optimise for)")
    return p


def _add_gait_args(p: argparse.ArgumentParser) -> None:
    """Which gait to replay, and for how many steps."""
    from .gait_source import PROFILES
    from .trace import DEFAULT_STEPS

    p.add_argument("--gait", type=int, choices=(1, 2),
                   help="1: flat-foot landing; 2: heel landing then forefoot impact")
    p.add_argument("--speed", type=_speed, help="mean forward speed, m/s")
    p.add_argument("--gait-file", type=Path, metavar="FILE",
                   help="gait file to replay (default: the cached optimised gait, "
                   ".cache/gaits/gait{G}_v{V:.3f}.json here, made by the optimiser if missing)")
    p.add_argument("--profile", choices=PROFILES,
                   help="how the optimiser makes the gait when no --gait-file is given: walkable "
                   "(default: design margins for walking in physics, one value for every speed), "
                   "or paper (the paper's constraints only, whose optimum does not walk); cached "
                   "as .cache/gaits/gait{G}_v{V:.3f}_PROFILE.json (no suffix for paper)")
    p.add_argument("--steps", type=whole_number("steps", 1, MAX_STEPS), default=None,
                   help=f"steps to replay (default: a designed gait's range table's, else "
                   f"{DEFAULT_STEPS})")
    p.add_argument("--fresh", action="store_true",
                   help="optimise the gait afresh even where the committed validated range "
                   "designed that speed (default: replay the range's gait file)")


def _add_replay_args(p: argparse.ArgumentParser) -> None:
    """The recording, the servo's delay and the controller."""
    from .gains import CONTROLLERS, DEFAULT_CONTROLLER
    from .servo import DEFAULT_DELAY

    p.add_argument("--rrd", type=Path, metavar="FILE", help="save a Rerun recording here")
    p.add_argument("--spawn", action="store_true", help="open the Rerun viewer on the replay")
    p.add_argument("--delay", type=_delay, default=DEFAULT_DELAY, metavar="MS",
                   help="the servo's measurement delay, a whole number of 1 ms samples (default "
                   f"{DEFAULT_DELAY * 1e3:g})")
    p.add_argument("--controller", choices=CONTROLLERS, default=DEFAULT_CONTROLLER,
                   help="lqr: time-varying LQR about the plan's nominal, the plan's torques as "
                   "its feedforward (default); pd: the fixed joint PD, for comparison")
    p.add_argument("--controller-out", type=Path, metavar="FILE",
                   help="write the controller (reference, feedforward, gains, prediction and "
                   "clock rules) as a .npz file another engine or a robot can run "
                   "(docs/controller.md)")


def _add_robustness_args(p: argparse.ArgumentParser) -> None:
    """The replays of robots with model errors."""
    p.add_argument("--ensemble", type=whole_number("ensemble", 0, 64), default=None, metavar="N",
                   help="also replay N robots with model errors (masses and inertias, friction, "
                   "encoder offsets, torque gain and delay, drawn with a fixed seed: "
                   "validate.model_errors) and require that 15 in 16 stay up and 12 in 16 pass "
                   "every check (default: a designed gait's range table's ensemble, else 0)")
    p.add_argument("--radii", action="store_true",
                   help="also find each model-error family's robustness radius by bisection: "
                   "the largest delay, encoder offset, mass and torque-gain error and the lowest "
                   "friction at which the plan still passes every check")
    p.add_argument("--by-family", action="store_true",
                   help="with --ensemble N: also replay the same N robots with one family of model "
                   "errors at a time and report which family makes them fall")


def _add_experiment_args(p: argparse.ArgumentParser) -> None:
    """Replays under other conditions than the plan's: friction, feedforward, clock, contact."""
    from .controller import CLOCKS
    from .mujoco_model import CONTACT_VARIANT_NAMES

    p.add_argument("--friction", type=_friction, metavar="MU",
                   help="experiment: replace the floor's and feet's friction by MU")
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
    from .model_check import CHECK_DELAYS, standing_check, toe_pivot_check, torque_step_check
    from .mujoco_model import ModelFileError, load_model, with_torque_limits
    from .servo import Servo
    from .status import CheckStatus

    try:
        limits = torque_limit_args(args)
        model = with_torque_limits(load_model(args.model), limits)
    except (ModelFileError, BadUsage) as exc:
        print(f"validate: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    print(_describe(model))
    reports = []

    def show(report, summary: str) -> None:
        reports.append(report)
        print(summary)
        for message in report.messages:
            print(f"  FAIL: {message}")

    for delay in CHECK_DELAYS:
        servo = Servo(delay=delay)
        print(f"under the servo with a {delay * 1e3:g} ms measurement delay:")
        r = standing_check(model, servo=servo)
        show(r, f"  standing check: floor force {r.mean_normal_force:.2f} N vs weight {r.weight:.2f} "
                f"N, sole slip {r.max_sole_slip * 1e3:.4f} mm, sink {r.max_sink * 1e3:.3f} mm, "
                f"non-sole contacts {r.non_sole_contacts}")
        r = torque_step_check(model, servo=servo)
        show(r, f"  torque-step check: {len(r.cases)} ankle torque steps with the centre of "
                f"pressure inside the sole, {len(r.lifted)} lifted a sole; least sole force "
                f"{r.min_sole_force:.1f} N")
        r = toe_pivot_check(args.model, servo=servo, torque_limits=limits)
        show(r, f"  toe-pivot check: {len(r.cases)} toe pivots pressed with 40-100 N, "
                f"{len(r.lifted)} lifted the toe and {len(r.slid)} slid it; least toe force "
                f"{r.min_toe_force:.1f} N, fastest toe {r.max_toe_speed * 1e3:.1f} mm/s")
    ok = all(r.status is CheckStatus.PASS for r in reports)
    print(f"verdict: {'PASS' if ok else 'FAIL'}")
    return EXIT_OK if ok else EXIT_FAIL


def _bad(message: str) -> int:
    print(f"validate: error: {message}", file=sys.stderr)
    return EXIT_BAD_INPUT


def _table_defaults(args, source) -> None:
    """A designed gait is judged as its range table judged it, unless told otherwise."""
    from .trace import DEFAULT_STEPS

    designed = source.kind == "designed"
    table = source.table if designed else {}
    if args.steps is None:
        args.steps = int(table.get("steps", DEFAULT_STEPS)) if designed else DEFAULT_STEPS
    if args.ensemble is None:
        args.ensemble = int(table.get("ensemble_size", 0)) if designed else 0


def _table_verdict(source, args, validation) -> str | None:
    """The range table's verdict on a designed gait, and whether this run judged it alike."""
    if source.kind != "designed":
        return None
    row, table = source.row, source.table
    ens = row.get("ensemble", {})
    recorded = "VALIDATED" if row.get("validated") else "NOT VALIDATED"
    alike = (args.steps == table.get("steps") and args.ensemble == table.get("ensemble_size")
             and args.delay == table.get("servo", {}).get("delay") and args.controller == "lqr"
             and args.clock in (None, "event") and args.feedforward_scale == 1.0
             and args.friction is None and args.contact == "model")
    line = (f"the validated range records for this gait: {recorded} (nominal robot "
            f"{row.get('checks_passed')}/{row.get('checks_total')} checks, ensemble "
            f"{ens.get('stay_up')}/{ens.get('robots')} stay up and {ens.get('passed')}/"
            f"{ens.get('robots')} pass)")
    if alike:
        same = (validation.status.value == "pass") == bool(row.get("validated"))
        line += "; this run judged it alike and " + ("agrees" if same else "DISAGREES")
    return line


def _run_replay(argv) -> int:
    args = build_parser().parse_args(argv)
    if args.by_family and args.ensemble == 0:
        return _bad("--by-family replays the robustness ensemble by family: give --ensemble N")
    from .checks import CheckStatus
    from .gait_source import GaitSourceError, resolve_gait
    from .mujoco_model import ModelFileError, RobotMismatchError
    from .pipeline import validate_plan

    try:
        limits = torque_limit_args(args)
        source = resolve_gait(gait=args.gait, speed=args.speed, gait_file=args.gait_file,
                              profile=args.profile, torque_limits=limits, fresh=args.fresh)
    except (GaitSourceError, BadUsage) as exc:
        return _bad(str(exc))
    _table_defaults(args, source)
    if args.by_family and args.ensemble == 0:
        return _bad("--by-family replays the robustness ensemble by family: give --ensemble N")
    plan = source.plan
    options = _replay_options(args, plan, limits)
    print(f"gait {plan.gait} at {plan.speed:.3f} m/s from {source.path} ({source.kind}): step "
          f"{plan.step_length:.4f} m in {plan.step_time:.4f} s, T_DS {plan.t_ds:.4f} s")
    print(_replay_line(args, options, plan, limits))
    try:
        outcome = validate_plan(plan, options, rrd=args.rrd, spawn=args.spawn,
                                ensemble=args.ensemble)
    except (ModelFileError, RobotMismatchError) as exc:
        return _bad(str(exc))
    validation = outcome.validation
    _print_validation(args, plan, outcome)
    if args.controller_out is not None:
        _write_controller(args.controller_out, plan, options, outcome)
    other_clock = _judge_on_other_clock(plan, options)
    further = _further_judgements(args, plan, options)
    path = _write_replay_report(args, source, options, outcome, limits, other_clock, **further)
    print(f"wrote {path}")
    recorded = _table_verdict(source, args, validation)
    if recorded:
        print(recorded)
    # The last line is the verdict again, with where to look at the replay.
    print(f"{validation.status.value.upper()}: gait {plan.gait} at {plan.speed:.3f} m/s, "
          f"{validation.passed_count}/{len(validation.checks)} checks over {args.steps} steps"
          + (f"; recording in {args.rrd} (open it with: rerun {args.rrd})" if args.rrd else ""))
    return EXIT_OK if validation.status is CheckStatus.PASS else EXIT_FAIL


def _replay_options(args, plan, limits: dict[str, float]):
    """The replay the command asks for: the clock defaults to the gait file's design clock."""
    from .replay import ReplayOptions

    return ReplayOptions(steps=args.steps, delay=args.delay, controller=args.controller,
                         feedforward_scale=args.feedforward_scale, friction=args.friction,
                         model_path=str(args.model), contact=args.contact,
                         clock=args.clock or plan.controller_clock or "event",
                         torque_limits=tuple(limits.items()))


def _replay_line(args, options, plan, limits: dict[str, float]) -> str:
    """What the replay runs: its steps, model, servo, torque law and any experiment."""
    law = ("time-varying LQR about the nominal" if options.controller == "lqr"
           else "fixed joint PD about the plan")
    return (f"replay: {args.steps} steps in {args.model}, servo at 1 kHz with a "
            f"{options.delay * 1e3:g} ms measurement delay, torque = "
            f"{'' if options.feedforward_scale == 1 else f'{options.feedforward_scale:g} x '}tau_plan"
            f" + {law}"
            + (f", friction {args.friction:g}" if args.friction else "")
            + (f", contact variant {args.contact}" if args.contact != "model" else "")
            + ("".join(f", {joint} torque limit {limit:g} N*m" for joint, limit in limits.items()))
            + f", on the {options.clock} clock"
            + (" (the gait file's design clock)" if args.clock is None and plan.controller_clock
               else ""))


def _print_validation(args, plan, outcome) -> None:
    """The table of checks, the verdict, the failed checks and the ensemble's count."""
    from .checks import CheckStatus
    from .report import dropout_summary, table

    validation = outcome.validation
    print(table(validation))
    print(dropout_summary(validation))
    sim_time = args.steps * plan.step_time
    print(f"verdict: {validation.status.value.upper()} ({validation.passed_count}/"
          f"{len(validation.checks)} checks pass; {sim_time:.2f} s simulated in "
          f"{outcome.wall_time:.2f} s)")
    for check in validation.failed():
        print(f"  FAIL {check.name}: {check.detail or check.measured}")
    if outcome.trace.offset_estimate is not None:
        legs = ", ".join(f"leg {leg} {value * 1e3:+.2f} mrad"
                         for leg, value in enumerate(outcome.trace.offset_estimate, start=1))
        print(f"encoder offsets read from the flat soles (each leg's sum): {legs}")
        from .controller import OFFSET_JOINTS

        joints = ", ".join(f"{name} {value * 1e3:+.2f}" for name, value in
                           zip(OFFSET_JOINTS, outcome.trace.joint_offset_estimate, strict=True))
        print(f"encoder offsets corrected (soles and double-support closures), mrad: {joints}")
    if outcome.ensemble:
        ok = sum(v.status is CheckStatus.PASS for _, v in outcome.ensemble)
        print(f"ensemble: {ok}/{len(outcome.ensemble)} robots with model errors pass every check "
              f"(pass fraction {outcome.ensemble_pass_fraction:.2f})")


def _write_controller(path: Path, plan, options, outcome) -> None:
    """``--controller-out``: the controller of the replay as a file another engine can run."""
    from .controller import save_controller
    from .replay import controller_for

    save_controller(path, controller_for(plan, options), delay=options.delay,
                    limits=plan.torque_limits(), weight=outcome.trace.weight)
    print(f"wrote the controller to {path}")


def _judge_on_other_clock(plan, options):
    """(the other clock, the plan's validation on it), printed: both clocks are reported, the
    chosen one decides the exit status."""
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
    return other, other_validation


def _further_judgements(args, plan, options) -> dict:
    """What ``--radii``, ``--by-family`` and ``--contact-sensitivity`` ask for, printed, as the
    report's ``radii``, ``families`` and ``sensitivity`` (empty where not asked for)."""
    found = ()
    if args.radii:
        from .pipeline import ENSEMBLE_WORKERS
        from .radii import radii

        found = radii(plan, options, workers=ENSEMBLE_WORKERS)
        print("robustness radii (every check passes up to): "
              + "; ".join(r.describe() for r in found))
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
    return {"radii": found, "families": families, "sensitivity": sensitivity}


def _write_replay_report(args, source, options, outcome, limits, other_clock, *, radii, families,
                         sensitivity) -> Path:
    """The replay's JSON report, where ``--report`` says or at its default path."""
    from .gait_source import DEFAULT_PROFILE
    from .report import report_document, report_path, write_report

    plan = source.plan
    # A given gait file's profile is unknown: its report has no profile suffix.
    path = args.report or report_path(plan, profile=args.profile or (
        "paper" if args.gait_file is not None else DEFAULT_PROFILE), torque_limits=limits)
    write_report(path, report_document(plan, outcome.validation, options, source=str(source.path),
                                       wall_time=outcome.wall_time, sensitivity=sensitivity,
                                       other_clock=other_clock,
                                       ensemble=outcome.ensemble, families=families,
                                       radii=radii))
    return path


def _run_table(argv) -> int:
    from .table import DEFAULT_STEPS, run

    parser = Parser(prog="validate table", description="Replay every feasible row of a "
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


def _dispatch(argv: list[str]) -> int:
    if argv and argv[0] == "run":  # the replay, named; the plain form stays
        argv = argv[1:]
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
    show_progress("validate")
    return run_main("validate", _dispatch, argv)


if __name__ == "__main__":
    sys.exit(main())
