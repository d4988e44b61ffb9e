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

Event correction (event clock only). When a phase starts at a sensed event, the robot is not
exactly where the plan's reference restarts: the step began a few milliseconds early or late,
and the soft contact's impact is not the plan's algebraic one. A reference that jumps to the
plan's start makes the feedback take up that error at once, in double support, where the plan
leaves the knees the least torque to spare. So, as the post-impact correction of hybrid-zero-
dynamics walking controllers does, the reference is shifted at the event to start from the
measured joint angles and returns to the plan smoothly, within a blend time B of plan time
(``ReplayOptions.event_blend``):

    q_ref,j(tau) + e_j h(s),  qd_ref,j(tau) + e_j h'(s) / B,
    s = (tau - tau_event) / B clipped to [0, 1],  h(s) = 2 s^3 - 3 s^2 + 1,

with e_j the measured angle less the reference's at the event (``event_correction``). It is off
by default (``EVENT_BLEND``, measured). Only angles are matched: across an impact the velocities
jump, and matching them would ask the robot to keep its pre-impact motion. Gait 1's single
support starts at the plan's time, not at an event, and carries on the step's correction; gait
2's starts at the sensed forefoot impact and gets its own. The plan clock (the strict mode) has
no correction.

Impact window. For ``IMPACT_WINDOW`` after each impact (each touchdown, and gait 2's forefoot
impact: sensed on the event clock, planned on the plan clock) the damping term is dropped:

    torque_j = clamp(s tau_ff,j(tau) + Kp_j (q_ref,j(tau) - q_j))

The plan's impact changes the joint rates at once and the reference with it, while the soft
contact takes up the impact over a few of its time constants; in between, the measured rates
lie between the pre- and post-impact ones, and Kd times their difference from the post-impact
reference (tens of N*m at a knee) is no tracking error, yet it saturates the joints just when
the landing loads them. Controllers that track through impacts do the same (the velocity error
in the directions an impact changes is not fed back during a window around it: Yang and Posa's
impact-invariant control). The window is one contact time constant (``solref``'s 5 ms), the time
in which the contact takes up most of the impact.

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
option. In single support the swing leg's ankle, which moves only its foot, can get the swing
ankle's gains (``servo.SWING_ANKLE_KP`` / ``SWING_ANKLE_KD``: sized so that a measurement delay
within the servos' budget cannot take away their damping; ``ReplayOptions.swing_ankle``). They
keep robots with a delay up on gait 1, but over the walkable plans they lost more validated
speeds than they gained (docs/decisions.md), so ``SWING_ANKLE_GAINS`` is off and they stay a
designer's option. The base gains are ``servo.DEFAULT_KP`` / ``DEFAULT_KD`` (their reasons are
there).
"""

from __future__ import annotations

import numpy as np

from .servo import SWING_ANKLE_KD, SWING_ANKLE_KP

#: The reference's clock: restarted at sensed events, or the plan's.
CLOCKS = ("event", "plan")
#: The rear leg's knee and hip gains in double support, as a fraction of their base gains (1: as
#: in every other phase; see the module docstring for why).
REAR_COMPLIANCE = 1.0

#: Whether the swing ankle gets its delay-tolerant gains in single support (see the module
#: docstring for why not by default).
SWING_ANKLE_GAINS = False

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

#: Plan time over which the event correction returns to the plan; 0: no correction. Measured over
#: the walkable plans (docs/decisions.md), blends of 0.05-0.2 s lost more checks than they gained
#: (the validated speeds' knees saturated more, not less), so the correction is off by default
#: and stays a designer's option (``ReplayOptions.event_blend``).
EVENT_BLEND = 0.0  # s

#: s after each impact during which the joints get no velocity feedback (see the module
#: docstring): one time constant of the model's contact, in which it takes up most of an impact.
IMPACT_WINDOW = 0.005  # s

#: Actuator indices of each leg's (ankle, knee, hip), actuator order.
LEG_JOINTS = {1: (0, 1, 2), 2: (5, 4, 3)}


def check_clock(clock: str) -> None:
    if clock not in CLOCKS:
        raise ValueError(f"clock must be one of {', '.join(CLOCKS)}, got {clock!r}")


def event_correction(tau: np.ndarray, tau_event: float, error: np.ndarray, *,
                     blend: float = EVENT_BLEND) -> tuple[np.ndarray, np.ndarray]:
    """The reference's shift (m, 6) in angle and in rate at plan times ``tau`` (m,) for a phase
    that started at ``tau_event`` with joint-angle ``error`` (6,) = measured less reference
    (see the module docstring); zero everywhere when ``blend`` is 0."""
    tau = np.asarray(tau, dtype=float)
    error = np.asarray(error, dtype=float)
    if blend <= 0:
        zero = np.zeros(tau.shape + error.shape)
        return zero, zero
    s = np.clip((tau - tau_event) / blend, 0.0, 1.0)[:, None]
    shape = 2 * s**3 - 3 * s**2 + 1
    rate = (6 * s**2 - 6 * s) / blend
    return shape * error, rate * error


def phase_gains(kp: np.ndarray, kd: np.ndarray, *, double_support: bool, stance_leg: int,
                rear_compliance: float = REAR_COMPLIANCE, swing_ankle: bool = SWING_ANKLE_GAINS
                ) -> tuple[np.ndarray, np.ndarray]:
    """Kp, Kd (6,) of one phase: the base gains, with the rear leg's knee and hip scaled by
    ``rear_compliance`` in double support, and with ``swing_ankle`` the swing leg's ankle in
    single support at ``servo.SWING_ANKLE_KP`` / ``SWING_ANKLE_KD``.
    ``stance_leg``: MuJoCo leg (1 or 2) that is the stance / front leg."""
    kp, kd = np.array(kp, dtype=float), np.array(kd, dtype=float)
    other = 3 - int(stance_leg)
    if double_support:
        _, knee, hip = LEG_JOINTS[other]
        kp[[knee, hip]] *= rear_compliance
        kd[[knee, hip]] *= rear_compliance
    elif swing_ankle:
        ankle = LEG_JOINTS[other][0]
        kp[ankle], kd[ankle] = SWING_ANKLE_KP, SWING_ANKLE_KD
    return kp, kd


__all__ = ["CLOCKS", "EVENT_BLEND", "EVENT_GUARD_FRACTION", "FOREFOOT_TOE_HEIGHT", "IMPACT_WINDOW",
           "LATE_LIMIT", "LEG_JOINTS",
           "REACTION_SAMPLES", "REAR_COMPLIANCE", "TOUCHDOWN_LOAD_FRACTION", "check_clock",
           "event_correction", "phase_gains"]
