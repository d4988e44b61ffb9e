"""Which design margin answers which failed check, and by how much (the designer's one table).

A margin is a field of ``optimise.problem.ProblemOptions`` (``Margin``); a raise (``Raise``) says
which check it answers, how it moves (added to, or scaled) and how far it may go. ``RAISES`` is
the table, in order of priority: the first row whose check failed and whose margin can still
move is the one raised. Each row's reason is beside it. The margins answer what the controller
cannot: a torque the actuators do not have, a contact that the plan loads too lightly or too
near an edge, a landing too slow for the touchdown to be on time when the robot is a few
millimetres off its plan.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

from gaitspec import landing_limit_field
from validate.checks import Check


class Margin(str, enum.Enum):
    """The margins the designer moves (``ProblemOptions`` field names)."""

    LANDING_DESCENT = "min_landing_descent"
    SWING_CLEARANCE = "swing_clearance"
    HEEL_LANDING_SPEED = "heel_landing_speed"
    ZMP = "zmp_margin"
    DS_TORQUE = "ds_torque_margin"
    TORQUE = "torque_margin"
    LIFTOFF_LOAD = "max_liftoff_load"
    FRICTION = "friction_margin"


@dataclass(frozen=True)
class Raise:
    """One row: where ``check`` failed, move ``margin`` by ``amount`` (``scale``: multiply,
    else add) up to ``bound`` (down to it, for a scaled margin)."""

    check: Check
    margin: Margin
    amount: float
    bound: float
    scale: bool = False
    #: The value a margin that is off (infinite or None; zero for an added one) starts from.
    start: float | None = None
    #: The gaits the row applies to.
    gaits: tuple[int, ...] = (1, 2)

    def next_value(self, value: float | None) -> float | None:
        """The margin after this raise from ``value``, or None if it is at its bound."""
        if self.scale:
            base = self.start if value is None or not math.isfinite(value) else value
            new = max(self.bound, base * self.amount) if base > self.bound else None
        else:
            base = 0.0 if value is None else value
            if base == 0.0 and self.start is not None:
                base = self.start
            new = min(self.bound, base + self.amount) if base < self.bound - 1e-12 else None
        return None if new is None else round(new, 6)


#: m/s: the fastest landing descent the designer asks for. A touchdown's time error is the
#: landing foot's height error over its descent speed: encoder offsets of a few mrad on the hips
#: and knees put the foot ~3 mm off its planned height, which at 0.4 m/s is 7.5 ms, inside the
#: judge's 10 ms; the plan's impact model (and the judge's impulse checks) carry the faster
#: landing.
LANDING_DESCENT = 0.4
#: m/s: a raised descent lifts the landing velocity limit to this much above it, so that the
#: optimiser keeps a band to place the landing's vertical speed in.
LANDING_BAND = 0.05


def _alike(checks: tuple[Check, ...], margin: Margin, amount: float, bound: float,
           **options) -> tuple[Raise, ...]:
    """One row for each of ``checks``, in that order, all raising ``margin`` the same way."""
    return tuple(Raise(check, margin, amount, bound, **options) for check in checks)


#: The rows, each kept because it improved a verdict somewhere on the grid in a full range run
#: (docs/walking.md, "The designer's knobs"); rows that never did were removed.
RAISES = (
    # A late or early touchdown: bring the landing foot down faster, so that its time depends
    # less on its height; then lift the swing foot higher, clear of the floor's last millimetres.
    Raise(Check.TOUCHDOWN_TIME, Margin.LANDING_DESCENT, 0.1, LANDING_DESCENT, start=0.1),
    Raise(Check.TOUCHDOWN_TIME, Margin.SWING_CLEARANCE, 0.005, 0.03),
    # A landing unlike the plan's: gait 1's flat foot a little off its planned pitch lands on
    # one end first, for the pitch error's height over the descent speed, so land faster;
    # gait 2's heel landing that the forefoot joins too early: bring the heel in more slowly.
    Raise(Check.LANDING_KIND, Margin.LANDING_DESCENT, 0.1, LANDING_DESCENT, start=0.1, gaits=(1,)),
    Raise(Check.LANDING_KIND, Margin.HEEL_LANDING_SPEED, 0.5, 0.05, scale=True, start=0.4,
          gaits=(2,)),
    # The landing foot rolling off its planned pitch: keep its centre of pressure further inside.
    Raise(Check.DS_FRONT_PITCH, Margin.ZMP, 0.01, 0.05),
    # No torque left for the feedback where the load changes feet: more reserve there.
    Raise(Check.TIME_AT_LIMIT, Margin.DS_TORQUE, 0.05, 0.1),
    # A slide: first of a rear foot pulled off the floor while still loaded (let it leave
    # nearly unloaded), then more friction reserve.
    Raise(Check.SWING_SLIP_SPEED, Margin.LIFTOFF_LOAD, 0.5, 0.02, scale=True, start=0.2),
    # A rear toe that leaves off its planned time still carried load there: let it leave nearly
    # unloaded, so that its lift-off is the plan's.
    Raise(Check.LIFTOFF, Margin.LIFTOFF_LOAD, 0.5, 0.02, scale=True, start=0.2),
    *_alike((Check.SWING_SLIP_SPEED, Check.STANCE_SLIP_SPEED), Margin.FRICTION, 0.1, 0.5),
    # Feedback doing the plan's work, or a plan tracked badly: more torque reserve.
    *_alike((Check.FEEDBACK_SHARE, Check.TRACKING_PEAK), Margin.TORQUE, 0.05, 0.3),
)


@dataclass(frozen=True)
class Change:
    """One raise the designer made: ``margin`` from ``old`` to ``new`` because ``because``
    failed in ``replays`` of the judged replays."""

    margin: Margin
    old: float | None
    new: float
    because: Check
    replays: int
    #: Other margins the raise moves with it ({field: value}): a landing descent lifts the
    #: landing velocity limit above it (``LANDING_BAND``).
    follows: tuple[tuple[str, float], ...] = ()

    def options(self) -> dict:
        """{field: value} of every margin this change sets."""
        return {self.margin.value: self.new, **dict(self.follows)}


def next_change(failed: list[tuple[Check, int]], margins: dict, *, gait: int,
                exclude=frozenset()) -> Change | None:
    """The first ``RAISES`` row whose check is among ``failed`` ((check, how many replays
    failed it), most frequent first) and whose margin can still move, as a change of
    ``margins`` ({field: value}); None if none can. ``exclude``: (margin, new value) pairs
    already tried from these margins, or margins not to move at all."""
    for check, count in failed:
        for row in RAISES:
            if row.check is not check or gait not in row.gaits:
                continue
            margin = row.margin
            new = row.next_value(margins.get(margin.value))
            if new is not None and margin not in exclude and (margin, new) not in exclude:
                return Change(margin=margin, old=margins.get(margin.value), new=new,
                              because=check, replays=count,
                              follows=_follows(margin, new, margins, gait))
    return None


def _follows(margin: Margin, new: float, margins: dict, gait: int) -> tuple:
    if margin is not Margin.LANDING_DESCENT:
        return ()
    limit = landing_limit_field(gait, margins)
    value = margins.get(limit)
    wanted = round(new + LANDING_BAND, 6)
    if value is not None and math.isfinite(value) and value >= wanted:
        return ()
    return ((limit, wanted),)


__all__ = ["Change", "LANDING_BAND", "LANDING_DESCENT", "Margin", "RAISES", "Raise", "next_change"]
