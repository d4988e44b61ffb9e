"""The contract between the optimiser (which writes gait files) and the validator (which reads them).

Everything both halves must agree on, and nothing else, lives here, so that each has one home:

- the gait file's schema name and the names and order of its coordinates and joints, with named
  indices for the coordinates;
- the relabelling of the legs at a landing (``SWAP_COORDINATES``, ``SWAP_JOINTS``);
- the name of a gait file in a directory of gait files (``gait_file_name``);
- which of a gait file's design margins bounds its landing contact's speed
  (``landing_limit_field``): the optimiser reads it, the validator's design loop raises it;
- the speeds a user may ask either command for (``parse_speed``, ``MAX_SPEED``), and the one
  line a number argument that is not a number gets (``parse_number``);
- the actuator torque limits a user may give the robot in place of Table IV's, which the
  optimiser plans with and the validator's model clamps at (``parse_torque_limit``,
  ``torque_limit_suffix``);
- the schema of the validator's verdicts on a feasibility table, which the optimiser's figures
  and report read (``VALIDATION_TABLE_SCHEMA``), and of the designer's validated-range document,
  which the validator and the report read (``RANGE_SCHEMA``).

It imports only the standard library: ``validate`` uses it without importing ``optimise``, and
``optimise`` without pulling in MuJoCo. docs/conventions.md describes the file itself.
"""

from __future__ import annotations

import argparse
import math

#: The ``schema`` value of every gait file this contract describes.
SCHEMA = "biped-gait/1"

#: The ``schema`` of ``validate table``'s output (validate/table.py describes its layout).
VALIDATION_TABLE_SCHEMA = "biped-validation-table/1"

#: The ``schema`` of the designer's validated-range document (design/range.py describes it),
#: which ``validate --gait G --speed V`` reads to replay a designed gait file and quote its
#: verdict.
RANGE_SCHEMA = "biped-validated-range/2"

#: Generalised coordinates, paper order, absolute angles (docs/conventions.md).
COORDINATE_NAMES: tuple[str, ...] = ("qf1", "qf2", "q1", "q2", "q3", "q4", "q5", "x", "y")
#: Named indices into a state vector ``q`` or ``dq`` of shape (..., 9).
QF1, QF2, Q1, Q2, Q3, Q4, Q5, X, Y = range(9)
#: The planar position of the hip within a state vector: ``q[..., HIP]`` is (x, y).
HIP = slice(X, Y + 1)
#: Actuated joints, in the order of every torque vector.
JOINT_NAMES: tuple[str, ...] = ("ankle1", "knee1", "hip1", "hip2", "knee2", "ankle2")

#: Relabelling at a landing (the paper's Eq. 7 as intended, docs/paper.md): the new state is
#: ``q[..., SWAP_COORDINATES]``, i.e. qf1<->qf2, q1<->q4, q2<->q3, with q5, x and y kept (x is then
#: re-measured from the new stance foot, which only the optimiser's model can do). An involution.
SWAP_COORDINATES: tuple[int, ...] = (QF2, QF1, Q4, Q3, Q2, Q1, Q5, X, Y)
#: The same relabelling of a torque vector [ankle1, knee1, hip1, hip2, knee2, ankle2]: a reversal.
SWAP_JOINTS: tuple[int, ...] = (5, 4, 3, 2, 1, 0)

#: m/s: far beyond any walking speed of this robot; a larger requested speed is a typo.
MAX_SPEED = 5.0


#: The joints whose actuator torque limit (N·m, Table IV's ``{joint}_torque``) a robot may be
#: given in place of the paper's: both legs' joints of that kind alike.
TORQUE_LIMIT_JOINTS: tuple[str, ...] = ("hip", "knee", "ankle")


def gait_file_name(gait: int, speed: float, profile: str = "paper",
                   torque_limits: dict[str, float] | None = None) -> str:
    """The file name of gait ``gait`` at ``speed`` m/s in a directory of gait files.

    Speeds are written to 3 decimals (two speeds that round alike are the same gait); a design
    profile other than the paper's adds its name, and torque limits other than Table IV's
    theirs (``torque_limit_suffix``): ``gait1_v0.500.json``, ``gait2_v0.600_walkable.json``,
    ``gait1_v0.800_walkable_knee12.5.json``.
    """
    suffix = "" if profile == "paper" else f"_{profile}"
    return f"gait{gait}_v{speed:.3f}{suffix}{torque_limit_suffix(torque_limits)}.json"


def parse_number(text: str, must_be: str) -> float:
    """``text`` as a number, for an ``argparse`` type: else ``argparse.ArgumentTypeError`` with
    the one-line message ``"{must_be}, got {text!r}"``."""
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{must_be}, got {text!r}") from None


def _positive_quantity(text: str, what: str, unit: str) -> float:
    """``text`` as a finite positive number of ``unit``, else a one-line error naming ``what``."""
    value = parse_number(text, f"{what} must be a number of {unit}")
    if not math.isfinite(value) or value <= 0:
        raise argparse.ArgumentTypeError(f"{what} must be a positive number of {unit}, got {text!r}")
    return value


def parse_torque_limit(text: str) -> tuple[str, float]:
    """JOINT=N·m, JOINT one of ``TORQUE_LIMIT_JOINTS`` and a finite positive limit in N·m.

    An ``argparse`` type, like ``parse_speed``: ``"knee=12.5"`` gives ``("knee", 12.5)``.
    """
    joint, sep, value = text.partition("=")
    if not sep:
        raise argparse.ArgumentTypeError(f"torque limit must be JOINT=N*m, got {text!r}")
    joint = joint.strip()
    if joint not in TORQUE_LIMIT_JOINTS:
        raise argparse.ArgumentTypeError(
            f"torque limit joint must be one of {', '.join(TORQUE_LIMIT_JOINTS)}, got {joint!r}")
    return joint, _positive_quantity(value, "torque limit", "N*m")


def torque_limits(pairs) -> dict[str, float]:
    """(joint, N·m) pairs, as ``parse_torque_limit`` gives them, as one mapping in
    ``TORQUE_LIMIT_JOINTS`` order. An unknown joint, a limit that is not a positive number, or a
    joint given twice raises ``ValueError`` with a one-line message."""
    limits: dict[str, float] = {}
    for joint, limit in pairs or ():
        if joint not in TORQUE_LIMIT_JOINTS:
            raise ValueError(f"torque limit joint must be one of {', '.join(TORQUE_LIMIT_JOINTS)}, "
                             f"got {joint!r}")
        if not (math.isfinite(limit) and limit > 0):
            raise ValueError(f"the {joint} torque limit must be a positive number of N*m, "
                             f"got {limit!r}")
        if joint in limits:
            raise ValueError(f"the {joint} torque limit is given twice")
        limits[joint] = float(limit)
    return {j: limits[j] for j in TORQUE_LIMIT_JOINTS if j in limits}


def torque_limit_suffix(limits: dict[str, float] | None) -> str:
    """``""`` for Table IV's limits, else ``"_knee12.5"`` (``"_hip35_knee12.5"``, in
    ``TORQUE_LIMIT_JOINTS`` order): what names a file made or judged with those limits."""
    return "".join(f"_{j}{limits[j]:g}" for j in TORQUE_LIMIT_JOINTS if j in (limits or {}))


def landing_limit_field(gait: int, margins: dict) -> str:
    """The design margin (a key of a gait file's ``solver.design_margins``) that bounds each
    velocity component of ``gait``'s landing contact: gait 2 lands on its heel, whose own limit
    ``heel_landing_speed``, once ``margins`` give one, replaces ``max_landing_speed``."""
    if gait == 2 and margins.get("heel_landing_speed") is not None:
        return "heel_landing_speed"
    return "max_landing_speed"


def parse_speed(text: str) -> float:
    """A requested walking speed in m/s: a finite positive number, at most ``MAX_SPEED``.

    An ``argparse`` type: bad input raises ``argparse.ArgumentTypeError`` with a one-line message.
    """
    value = _positive_quantity(text, "speed", "m/s")
    if value > MAX_SPEED:
        raise argparse.ArgumentTypeError(f"speed {value:g} m/s exceeds {MAX_SPEED:g} m/s")
    return value


def parse_speed_range(text: str) -> list[float]:
    """START:STOP:STEP in m/s, inclusive of STOP (to rounding), ascending, non-empty.

    An ``argparse`` type, like ``parse_speed``.
    """
    parts = text.split(":")
    if len(parts) != 3:
        raise argparse.ArgumentTypeError(f"speed range must be START:STOP:STEP, got {text!r}")
    start, stop = (parse_speed(p) for p in parts[:2])
    step = parse_number(parts[2], "range step must be a number")
    if not math.isfinite(step) or step <= 0:
        raise argparse.ArgumentTypeError(f"range step must be positive, got {parts[2]!r}")
    if stop < start:
        raise argparse.ArgumentTypeError(f"speed range {text!r} is reversed (STOP < START)")
    count = int(math.floor((stop - start) / step + 1e-9)) + 1
    return [round(start + k * step, 6) for k in range(count)]
