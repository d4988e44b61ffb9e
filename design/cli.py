"""Command line of the designer: ``design``.

``design range [--gait 1 2] [--speeds START:STOP:STEP] [--anchor V] [--rounds N] [--no-radii]``
    The validated-range map (``make range``): every grid speed designed and judged
    (``design.range``), the range document, the gait files and the figure written.

``design speed --gait G --speed V [--out FILE] [--rounds N]``
    One speed's design (``design.speed``): prints its verdict and writes its gait file.

``--torque-limit JOINT=NM``: design for a robot whose hip, knee or ankle actuators clamp at NM
N*m instead of Table IV's (the optimiser plans for it, the judge's motors clamp there).

Bad input prints one line and exits 2; Ctrl-C stops with status 130, the speeds finished kept.
"""

from __future__ import annotations

import dataclasses
import sys
from pathlib import Path

from gaitspec import cli as scaffold
from gaitspec import gait_file_name, parse_speed, parse_speed_range, torque_limit_suffix
from gaitspec.atomic import write_json_atomic

PROFILE = "walkable"


def _robot(limits: dict[str, float]):
    from optimise.parameters import DEFAULT_ROBOT

    if not limits:
        return DEFAULT_ROBOT
    return dataclasses.replace(DEFAULT_ROBOT, limits=dataclasses.replace(
        DEFAULT_ROBOT.limits, **{f"{joint}_torque": limit for joint, limit in limits.items()}))


def _settings(args, limits):
    from optimise.problem import PROFILES

    from .range import RangeSettings

    return RangeSettings(robot=_robot(limits), profile=PROFILES[PROFILE], profile_name=PROFILE,
                         rounds=args.rounds, radii=not args.no_radii,
                         torque_limits=tuple(limits.items()))


def _common(parser: scaffold.Parser) -> None:
    from .speed import ROUNDS

    parser.add_argument("--rounds", type=scaffold.whole_number("rounds", 0, 10), default=ROUNDS,
                        help="margin raises per speed at most (default %(default)s; 0: the "
                        "profile alone)")
    parser.add_argument("--no-radii", action="store_true",
                        help="skip the robustness radii of the designs whose nominal replay "
                        "passes every check")
    scaffold.add_torque_limit(parser, "design for and judge on")


def _run_range(argv) -> int:
    parser = scaffold.Parser(prog="design range", description="The validated-range map: every grid speed "
                    "of each gait designed by continuation from an anchor and judged (the "
                    "nominal robot, the model-error ensemble, a 3 ms delay, the weak plans), the "
                    "margin a failed check maps to raised where it fails.")
    parser.add_argument("--gait", type=int, nargs="+", choices=(1, 2), default=[1, 2])
    parser.add_argument("--speeds", type=parse_speed_range, default=parse_speed_range("0.2:0.9:0.05"),
                        help="START:STOP:STEP in m/s (default 0.2:0.9:0.05)")
    parser.add_argument("--anchor", type=parse_speed, metavar="V",
                        help="the grid speed the chains start from (default the middle one)")
    parser.add_argument("--out", type=Path, help="the range document (default "
                        "reports/validated_range.json, with the torque limits' suffix)")
    parser.add_argument("--gait-dir", type=Path, default=Path("reports/gaits"),
                        help="where every designed speed's gait file goes (default %(default)s)")
    parser.add_argument("--figure", type=Path, help="the validated against the feasible range "
                        "(default reports/figures/validated_range.png, with the suffix)")
    parser.add_argument("--paper-table", type=Path, default=Path("reports/golden_feasibility.json"),
                        help="the paper profile's feasibility table, for the margins' cost")
    parser.add_argument("--workers", type=scaffold.whole_number("workers", 0, 64), default=None,
                        help="local worker processes (default one per core; 0: in this process)")
    _common(parser)
    args = parser.parse_args(argv)
    limits = scaffold.torque_limit_args(args)
    suffix = torque_limit_suffix(limits)
    out = args.out or Path(f"reports/validated_range{suffix}.json")
    figure = args.figure or Path(f"reports/figures/validated_range{suffix}.png")
    from optimise.cluster import dask_client

    from .figure import plot_from_files
    from .range import run_range
    from .report import write_section

    settings = _settings(args, limits)
    kwargs = dict(out=out, gait_dir=args.gait_dir, anchor=args.anchor,
                  paper_table=None if limits else args.paper_table)
    try:
        gaits = sorted(set(args.gait))
        if args.workers == 0:
            doc = run_range(settings, gaits, args.speeds, **kwargs)
        else:
            with dask_client(workers=args.workers) as client:
                doc = run_range(settings, gaits, args.speeds, client=client, **kwargs)
    except ValueError as exc:
        parser.error(str(exc))
    plot_from_files(out, figure, None if limits else args.paper_table)
    write_section(out, base_path=Path("reports/validated_range.json") if limits else None)
    for gait, entry in sorted(doc["gaits"].items()):
        print(f"gait {gait}: feasible {entry.get('feasible_range')}, validated "
              f"{entry.get('validated_range')} over {doc['steps']} steps")
    print(f"wrote {out}, {out.with_suffix('.md')}, {figure} and the gait files in {args.gait_dir}")
    return scaffold.EXIT_OK


def _run_speed(argv) -> int:
    parser = scaffold.Parser(prog="design speed", description="One speed's design: optimise with the "
                    "walkable profile, judge, raise the margin a failed check maps to.")
    parser.add_argument("--gait", type=int, choices=(1, 2), required=True)
    parser.add_argument("--speed", type=parse_speed, required=True)
    parser.add_argument("--out", type=Path, help="the designed gait file (default "
                        "gait{G}_v{V:.3f}_walkable.json here)")
    _common(parser)
    args = parser.parse_args(argv)
    limits = scaffold.torque_limit_args(args)
    design = _settings(args, limits).request(args.gait, args.speed, None).run()
    row = design.row
    print(f"gait {args.gait} at {args.speed:.3f} m/s: {design.status.value}")
    if design.document is None:
        print(f"  {row['stopped']}")
        return scaffold.EXIT_FAIL
    ens = row["ensemble"]
    print(f"  nominal robot {row['checks_passed']}/{row['checks_total']} checks; ensemble "
          f"{ens['stay_up']}/{ens['robots']} stay up, {ens['passed']}/{ens['robots']} pass; "
          f"3 ms delay {row['long_delay']['checks_passed']}/{row['long_delay']['checks_total']}; "
          f"weak plans fail: {row['weak_plan_fails']}; cost {row['cost']:.1f}; margins "
          f"{row['margins'] or '-'}")
    for failed in row["failed"]:
        print(f"  FAIL {failed['check']}: {failed['measured']}")
    out = args.out or Path(gait_file_name(args.gait, args.speed, PROFILE, limits))
    write_json_atomic(out, design.document)
    print(f"  wrote {out}")
    return scaffold.EXIT_OK if design.row["validated"] else scaffold.EXIT_FAIL


COMMANDS = {"range": _run_range, "speed": _run_speed}


def _dispatch(argv: list[str]) -> int:
    if argv and argv[0] in ("-h", "--help"):
        print(__doc__)
        return scaffold.EXIT_OK
    if not argv or argv[0] not in COMMANDS:
        got = f", got {argv[0]!r}" if argv else ""
        raise scaffold.BadUsage(f"give a command: {' or '.join(sorted(COMMANDS))}{got} (see --help)")
    return COMMANDS[argv[0]](argv[1:])


def main(argv: list[str] | None = None) -> int:
    scaffold.show_progress("design")
    return scaffold.run_main("design", _dispatch, argv)


if __name__ == "__main__":
    sys.exit(main())
