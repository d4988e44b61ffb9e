"""The replay's walking controller: PD + feedforward about the plan, on a clock, with phase gains.

Everything here is the controller's (the designer's side): how the reference advances, how stiff
each joint is in each phase, and what the controller senses to advance its reference. What the
simulation did is judged elsewhere (``events``, ``checks``), with the judge's own detection.

Torque law, per actuated joint j (actuator order [ankle1, knee1, hip1, hip2, knee2, ankle2]):

    torque_j = clamp(s tau_ff,j(tau) + Kp_j,phase (q_ref,j(tau) - q_j) + Kd_j,phase (qd_ref,j(tau) - qd_j))

with ``s`` the feedforward scale (1 for a replay; 0 and 0.6 for the cases that must fail) and
``tau`` the time within the step as the plan counts it.

Clocks (``CLOCKS``):

- ``event`` (the default): each step's reference restarts when the controller senses the swing
  foot's touchdown, and for gait 2 single support starts when it senses the forefoot impact,
  as walking controllers do with a phase variable. A phase whose closing event has not come by
  its planned end runs on past it (``reference._phase_eval`` continues the last sample), for
  at most ``LATE_LIMIT``. Timing errors then do not accumulate from step to step, and the
  checks judge each step's events from that step's own start.
- ``plan``: the plan's clock, step k on [k T, (k+1) T): the strict mode, in which any timing
  error of the simulation accumulates.

Phase gains. In double support the six joints close a chain through the floor that leaves four
(gait 1: front foot flat, rear toe pivoting) or five (gait 2: front heel pivoting too)
independent coordinates. The front leg's three joints place the trunk on the front foot and
the rear ankle sets the rear foot's pitch; the rear knee and hip then follow from the chain.
Stiff feedback on those two can fight the contacts: an error in the plan's closed-chain geometry
becomes an internal force on the lightly loaded rear toe. So in double support the rear leg's
knee and hip gains can be scaled by a compliance factor (``ReplayOptions.rear_compliance``);
every other joint keeps its gains in every phase. On the event clock a compliant rear leg did
not help: measured over the walkable plans (docs/decisions.md), 0.3 and 0.6 lost more checks
than they gained, so ``REAR_COMPLIANCE`` is 1 (no scaling) and the factor stays a designer's
option. The base gains are ``servo.DEFAULT_KP`` / ``DEFAULT_KD`` (their reasons are there).
"""

from __future__ import annotations

import numpy as np

#: The reference's clock: restarted at sensed events, or the plan's.
CLOCKS = ("event", "plan")
#: The rear leg's knee and hip gains in double support, as a fraction of their base gains (1: as
#: in every other phase; see the module docstring for why).
REAR_COMPLIANCE = 1.0

#: The controller senses a touchdown when the swing sole carries this fraction of the weight
#: (22 N): a foot switch's threshold, five times the judge's 1 % load threshold so that a
#: grazing contact does not restart the step.
TOUCHDOWN_LOAD_FRACTION = 0.05
#: ... and the forefoot impact when the front foot's toe is this close to the floor: above the
#: soft contact's penetration (< 0.5 mm), and reached only in the last few milliradians of the
#: heel rotation (1 mm at the toe of a 0.21 m sole is 5 mrad).
FOREFOOT_TOE_HEIGHT = 0.001  # m
#: An event is accepted only after this fraction of its phase: earlier contacts (a scuff just
#: after lift-off) are the swing foot's errors, judged by the checks, not a new step.
EVENT_GUARD_FRACTION = 0.5
#: A phase whose event has not come this long after its planned end is closed anyway: far
#: beyond the judge's 10 ms timing tolerance, so the replay is already failing by then.
LATE_LIMIT = 0.05  # s
#: The controller reacts to a sensed event this many samples later (a one-sample measurement).
REACTION_SAMPLES = 1

#: Actuator indices of each leg's (ankle, knee, hip), actuator order.
LEG_JOINTS = {1: (0, 1, 2), 2: (5, 4, 3)}


def check_clock(clock: str) -> None:
    if clock not in CLOCKS:
        raise ValueError(f"clock must be one of {', '.join(CLOCKS)}, got {clock!r}")


def phase_gains(kp: np.ndarray, kd: np.ndarray, *, double_support: bool, stance_leg: int,
                rear_compliance: float = REAR_COMPLIANCE) -> tuple[np.ndarray, np.ndarray]:
    """Kp, Kd (6,) of one phase: the base gains, with the rear leg's knee and hip scaled by
    ``rear_compliance`` in double support. ``stance_leg``: MuJoCo leg (1 or 2) that is the
    stance / front leg."""
    kp, kd = np.array(kp, dtype=float), np.array(kd, dtype=float)
    if double_support:
        rear = 3 - int(stance_leg)
        _, knee, hip = LEG_JOINTS[rear]
        kp[[knee, hip]] *= rear_compliance
        kd[[knee, hip]] *= rear_compliance
    return kp, kd


__all__ = ["CLOCKS", "EVENT_GUARD_FRACTION", "FOREFOOT_TOE_HEIGHT", "LATE_LIMIT", "LEG_JOINTS",
           "REACTION_SAMPLES", "REAR_COMPLIANCE", "TOUCHDOWN_LOAD_FRACTION", "check_clock",
           "phase_gains"]
