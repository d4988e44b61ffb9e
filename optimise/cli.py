"""Command line of the optimiser: ``optimise``.

Subcommands
-----------
``optimise robot [--json]``
    Print the robot the optimiser uses (Table I, the Table IV limits, mu) and its analytic model
    at the standing pose: total mass, centre-of-mass height, and the inertia the hip sees.

The gait optimisation itself (``optimise --gait G --speed V``, ``optimise sweep``) is issue 3.
"""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np

EXIT_OK, EXIT_FAIL, EXIT_BAD_INPUT = 0, 1, 2


class _Parser(argparse.ArgumentParser):
    """argparse with a one-line error message and exit status 2 on bad usage."""

    def error(self, message: str):  # noqa: D401 - argparse API
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {message} (see --help)\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="optimise", description="Optimal periodic gaits of the seven-link "
                     "planar biped (analytic model, no MuJoCo).",
                     epilog="Subcommand help: optimise robot --help")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True
    robot = sub.add_parser("robot", help="print the robot's parameters and its standing model",
                           description="Print Table I, Table IV and mu as the optimiser uses them, "
                           "and the analytic model evaluated at the standing pose.")
    robot.add_argument("--json", action="store_true", help="print the parameters as JSON")
    return parser


def _standing_pose(robot) -> np.ndarray:
    q = np.zeros(9)
    q[8] = robot.leg_reach + robot.ankle_height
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
    print(f"standing pose: hip height {q[8]:.3f} m, centre of mass at x = {com[0]:+.4f} m, "
          f"height {com[1]:.4f} m; trunk-pitch inertia about the hip {inertia[6, 6]:.4f} kg*m^2")
    return EXIT_OK


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    return {"robot": _run_robot}[args.command](args)


if __name__ == "__main__":
    sys.exit(main())
