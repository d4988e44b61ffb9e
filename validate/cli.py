"""Command line of the validator: ``validate``.

Subcommands
-----------
``validate model [--model PATH]``
    Load the MuJoCo model, print its bodies, actuators and contact settings, and check that it
    stands: held in its ``stand`` keyframe by PD servos for 2 s, the floor must carry its weight
    through the soles only, with no slip. Exit 0 if it stands, 1 if not, 2 on bad input.

The replay of an optimised gait (``validate --gait G --speed V``) arrives with the optimiser's
gait files (issues 3 and 4).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

EXIT_OK, EXIT_FAIL, EXIT_BAD_INPUT = 0, 1, 2


class _Parser(argparse.ArgumentParser):
    """argparse with a one-line error message and exit status 2 on bad usage."""

    def error(self, message: str):  # noqa: D401 - argparse API
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {message} (see --help)\n")


def build_parser() -> argparse.ArgumentParser:
    from .mujoco_model import DEFAULT_MODEL_PATH

    parser = _Parser(prog="validate", description="Check the planar biped in MuJoCo: the model "
                     "itself now, replays of optimised gaits once gait files exist.",
                     formatter_class=argparse.RawDescriptionHelpFormatter,
                     epilog="Subcommand help: validate model --help")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True
    model = sub.add_parser("model", help="describe the MuJoCo model and check that it stands",
                           description="Load the MJCF model, print a summary, and hold it standing "
                           "for 2 s: weight on the soles, no slip, no other contact.")
    model.add_argument("--model", type=Path, default=DEFAULT_MODEL_PATH,
                       help="MJCF file (default: %(default)s)")
    return parser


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


def _run_model(args) -> int:
    from .model_check import CheckStatus, standing_check
    from .mujoco_model import ModelFileError, load_model

    try:
        model = load_model(args.model)
    except ModelFileError as exc:
        print(f"validate: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    print(_describe(model))
    report = standing_check(model)
    print(f"standing check: floor force {report.mean_normal_force:.2f} N vs weight "
          f"{report.weight:.2f} N, sole slip {report.max_sole_slip * 1e3:.4f} mm, sink "
          f"{report.max_sink * 1e3:.3f} mm, non-sole contacts {report.non_sole_contacts}")
    for message in report.messages:
        print(f"  FAIL: {message}")
    print(f"verdict: {report.status.value.upper()}")
    return EXIT_OK if report.status is CheckStatus.PASS else EXIT_FAIL


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    return {"model": _run_model}[args.command](args)


if __name__ == "__main__":
    sys.exit(main())
