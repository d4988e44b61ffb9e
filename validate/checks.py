"""The validation checks: the simulation (``SimTrace`` + ``events``) against the plan (``GaitPlan``).

Every check gives one ``CheckResult``: its measured value (the worst over the replayed steps),
the planned value, the tolerance and a status. Every threshold is a named constant below with
the reason for its value. The checks are chosen so that a gait the soft-contact simulation
really reproduces passes, and each of these fails: low friction (slip), zeroed feedforward
(tracking, fall), a shifted planned liftoff (liftoff), gait 1 replayed as gait 2 (landing kind).

Groups: impacts (touchdown time, landing kind, forefoot impact, velocity jump, impulse, peak
force), contact parts and foot pitch in double support and stance, liftoff, slip, no fall
(non-sole contacts, hip height, trunk pitch, mean speed), joint tracking, torque limits.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

import numpy as np

from gaitspec import HIP

from .coordinates import ACTUATED_JOINTS, ACTUATOR_QPOS
from .events import (
    DEBOUNCE_TIME,
    FLAT,
    HEEL,
    IMPACT_WINDOW,
    PART_NAMES,
    PRE_IMPACT_TIME,
    TOE,
    ContactDropout,
    FootSignals,
    StepEvents,
    contact_dropouts,
    foot_signals,
    impact_mask,
    step_events,
)
from .gaitfile import GaitPlan
from .model_errors import DELAY_SAMPLES, FRICTION_RANGE, JOINT_OFFSET, MASS_SPREAD, TORQUE_GAIN_SPREAD
from .reference import stance_leg
from .servo import SERVO_PERIOD
from .status import CheckStatus
from .trace import SimTrace

# --- impacts ---------------------------------------------------------------------------------
#: Touchdown and forefoot-impact time: two contact time constants (2 x 5 ms). The plan's impact
#: is instantaneous; a soft contact needs about that long to take the load.
EVENT_TIME_TOLERANCE = 0.010  # s
#: Landing kind: one end of the sole carrying the load alone for this long (two 5 ms contact
#: time constants, long enough for that end to take the impact by itself) is a heel (or toe)
#: landing; a shorter lag before heel and toe are both loaded is a flat landing. Gait 1 must
#: land flat, gait 2 on its heel.
SINGLE_END_LANDING = 0.010  # s
#: Hip velocity jump over an impact window, simulated vs planned over the same window: the
#: planned jump is ~0.15-0.3 m/s, a soft contact spreads it over ~10 ms while the joints'
#: feedback acts; 0.1 m/s is a third of the largest planned jump.
VELOCITY_JUMP_TOLERANCE = 0.10  # m/s
#: Vertical ground impulse over the impact window (both feet's normal forces above the plan's
#: impulse-free forces) vs the planned impulse: +-50 %, since a soft contact delivers part of
#: it as extra force after the window while the joints' feedback acts.
IMPULSE_RELATIVE_TOLERANCE = 0.5
#: An impulse below this is "no impulse" for the relative tolerance (a 1 kg link at 0.1 m/s).
IMPULSE_FLOOR = 0.1  # N*s
#: Peak normal force of an impact, as a multiple of the robot's weight. The plan's impacts are
#: instantaneous, so it sets no peak; ten weights (three to five times a walking human's heel
#: strike) marks a foot slamming into the floor, where the soft contact is far from the plan's
#: rigid, inelastic impact.
PEAK_FORCE_LIMIT = 10.0  # x weight

# --- contact parts and foot pitch -------------------------------------------------------------
#: Fraction of a phase's judged samples in which the loaded part must be the planned one: the
#: rest covers the debounced chatter of a soft contact around phase changes.
PART_AGREEMENT = 0.90
#: Foot pitch against the plan: 0.05 rad (2.9 deg) lifts the end of a 0.21 m sole by 10 mm,
#: a hundred times the soft contact's ~0.1 mm penetration: the foot is then visibly rolling
#: on another part, or at another angle, than planned.
PITCH_TOLERANCE = 0.05  # rad

# --- liftoff ----------------------------------------------------------------------------------
#: Liftoff time: as for the impacts, two contact time constants.
LIFTOFF_TOLERANCE = 0.010  # s

# --- slip -------------------------------------------------------------------------------------
#: Tangential speed of a loaded contact point outside impact windows. MuJoCo's soft friction
#: creeps at ~1 mm/s under a steady load (model check: < 0.1 mm in 1.5 s standing); 20 mm/s is
#: a slide, not creep, and 4 % of the walking speed.
SLIP_SPEED_TOLERANCE = 0.020  # m/s
#: Accumulated tangential travel of a loaded point per step outside impact windows: 2 mm,
#: 1 % of the sole length, would move a foot off its planned place within a few steps.
SLIP_DISTANCE_TOLERANCE = 0.002  # m

# --- no fall ----------------------------------------------------------------------------------
#: Hip height against the plan: 30 mm is a crouch or stumble, far beyond the ~0.1 mm contact
#: penetration and the few-millimetre effect of joint tracking errors.
HIP_HEIGHT_TOLERANCE = 0.03  # m
#: Trunk pitch against the plan: 0.1 rad (5.7 deg); the trunk carries 65 % of the mass, so a
#: larger lean moves the centre of mass 20 mm off the planned path.
TRUNK_PITCH_TOLERANCE = 0.10  # rad
#: Mean forward speed over the replayed steps, relative to the planned speed.
SPEED_RELATIVE_TOLERANCE = 0.05

# --- tracking and torque ----------------------------------------------------------------------
#: RMS joint tracking error over all six joints and the whole replay: 0.03 rad (1.7 deg).
TRACKING_RMS_TOLERANCE = 0.03  # rad
#: Peak joint tracking error: 0.15 rad (8.6 deg) allows the impact transients.
TRACKING_PEAK_TOLERANCE = 0.15  # rad
#: A torque counts as at its limit within this fraction of the limit.
LIMIT_BAND = 0.01
#: Time with any actuator at its limit may exceed the planned time by 5 % of the replay: at the
#: limit the controller has no authority left, which the plan's margin must allow for.
TORQUE_LIMIT_EXTRA = 0.05
#: The plan, not the feedback, must walk: per joint, the RMS of the feedback torque (applied
#: minus the feedforward sent) over the replayed steps stays below this fraction of the RMS of
#: the planned torque. Model errors of a few per cent (masses, torque gains) and the soft
#: contact's impact transients ask the feedback for around a tenth of the planned torque; at
#: three times that, the feedback is carrying the gait rather than correcting it.
FEEDBACK_FRACTION = 0.30
#: The robustness rule: of an ensemble of robots with model errors (``model_errors``), at least
#: this fraction must stay up (15 of 16: one robot in sixteen may meet an error beyond what a
#: plan can be asked to survive) ...
ENSEMBLE_STAY_UP = 15 / 16
#: ... and at least this fraction pass every check (12 of 16: a robot a few per cent off its
#: model may miss a tolerance by a little, but most must not).
ENSEMBLE_PASS = 12 / 16
#: A slip sample this long after a contact dropout is reported as following it: two contact
#: time constants, the time a sole freed for a step takes to settle again.
DROPOUT_AFTERMATH = 0.010  # s


class Check(str, enum.Enum):
    """Every check, by the name its row carries (``CheckResult.name``). Gait 2 has the forefoot
    rows too; the robustness row is added where an ensemble is replayed."""

    TOUCHDOWN_TIME = "impact: touchdown time"
    LANDING_KIND = "impact: landing kind"
    FOREFOOT_TIME = "impact: forefoot time"
    LANDING_VELOCITY_JUMP = "impact: landing hip velocity jump"
    LANDING_IMPULSE = "impact: landing impulse"
    LANDING_PEAK_FORCE = "impact: landing peak force"
    FOREFOOT_VELOCITY_JUMP = "impact: forefoot hip velocity jump"
    FOREFOOT_IMPULSE = "impact: forefoot impulse"
    FOREFOOT_PEAK_FORCE = "impact: forefoot peak force"
    DS_FRONT_PART = "DS front foot: loaded part"
    DS_FRONT_PITCH = "DS front foot: pitch"
    DS_REAR_PART = "DS rear foot: loaded part"
    DS_REAR_PITCH = "DS rear foot: pitch"
    SS_STANCE_PART = "SS stance foot: loaded part"
    SS_STANCE_PITCH = "SS stance foot: pitch"
    LIFTOFF = "liftoff: rear toe leaves"
    STANCE_SLIP_SPEED = "slip: front/stance foot speed"
    STANCE_SLIP_DISTANCE = "slip: front/stance foot distance"
    SWING_SLIP_SPEED = "slip: rear/swing foot speed"
    SWING_SLIP_DISTANCE = "slip: rear/swing foot distance"
    SOLES_ONLY = "no fall: only soles touch"
    HIP_HEIGHT = "no fall: hip height"
    TRUNK_PITCH = "no fall: trunk pitch"
    MEAN_SPEED = "no fall: mean speed"
    TRACKING_RMS = "tracking: joint RMS error"
    TRACKING_PEAK = "tracking: joint peak error"
    TIME_AT_LIMIT = "torque: time at a limit"
    FEEDBACK_SHARE = "feedback: share of the torque"
    ROBUSTNESS = "robustness: model-error ensemble"


@dataclass(frozen=True)
class CheckResult:
    """One row of the validation table. ``value``/``target`` are numeric when meaningful."""

    name: str
    status: CheckStatus
    measured: str
    planned: str
    tolerance: str
    detail: str = ""
    value: float | None = None
    target: float | None = None
    worst_step: int | None = None

    @property
    def passed(self) -> bool:
        return self.status is CheckStatus.PASS


@dataclass(frozen=True)
class Validation:
    """All checks of one replay, with the detected events."""

    checks: tuple[CheckResult, ...]
    events: tuple[StepEvents, ...]
    signals: FootSignals
    #: Loaded soles that lost their ground force for a few ms (``events.contact_dropouts``):
    #: not a check (the soft-contact model's events, not the plan's), listed beside them.
    dropouts: tuple[ContactDropout, ...] = ()

    @property
    def status(self) -> CheckStatus:
        return CheckStatus.PASS if all(c.passed for c in self.checks) else CheckStatus.FAIL

    def failed(self) -> tuple[CheckResult, ...]:
        return tuple(c for c in self.checks if not c.passed)

    @property
    def passed_count(self) -> int:
        return sum(c.passed for c in self.checks)

    def check(self, name: str) -> CheckResult:
        for c in self.checks:
            if c.name == name:
                return c
        raise KeyError(name)


def _status(ok: bool) -> CheckStatus:
    return CheckStatus.PASS if ok else CheckStatus.FAIL


def _ms(x: float) -> str:
    return "not found" if not math.isfinite(x) else f"{x * 1e3:+.1f} ms"


def _worst(values: list[float]) -> tuple[int, float]:
    """Index and value of the largest |value|, NaN (event missing) counting as worst."""
    arr = np.array(values, dtype=float)
    if np.any(np.isnan(arr)):
        i = int(np.flatnonzero(np.isnan(arr))[0])
        return i, float("nan")
    i = int(np.argmax(np.abs(arr)))
    return i, float(arr[i])


def _timing_check(name: str, errors: list[float], tolerance: float, planned: str) -> CheckResult:
    k, worst = _worst(errors)
    ok = math.isfinite(worst) and abs(worst) <= tolerance
    per = ", ".join(_ms(e) for e in errors)
    return CheckResult(name=name, status=_status(ok), measured=f"{_ms(worst)} (step {k})",
                       planned=planned, tolerance=f"+-{tolerance * 1e3:.0f} ms",
                       detail=f"error per step: {per}", value=worst, target=0.0, worst_step=k)


def _impact_rows(label: str, impact, trace: SimTrace, sig: FootSignals,
                 times: list[tuple[float, float, int]]) -> list[CheckResult]:
    """Velocity jump, impulse and peak force of one kind of impact, over the replayed steps.

    ``times``: per step (detected time or NaN, planned time, index of the impacting foot).
    """
    dt, n = trace.timestep, trace.t.size
    i_of = lambda t: int(np.clip(round(t / dt), 0, n - 1))  # noqa: E731
    planned_jump_total = impact.dq_plus[HIP] - impact.dq_minus[HIP]
    # The ground's total vertical impulse on the robot (both feet, since a soft contact shares
    # an impact between them) above the plan's impulse-free forces in the window.
    p_plan = float(impact.impulse1[1] + impact.impulse2[1])
    jumps, impulses, peaks = [], [], []
    for detected, planned, foot in times:
        t0 = detected if math.isfinite(detected) else planned
        a, b = i_of(t0 - PRE_IMPACT_TIME), i_of(t0 + IMPACT_WINDOW)
        # The plan over a window of the same length around the planned impact time.
        pa = i_of(planned - PRE_IMPACT_TIME)
        pb = min(pa + (b - a), n - 1)
        sim_jump = trace.qvel[b, :2] - trace.qvel[a, :2]
        plan_jump = trace.ref.qvel[pb, :2] - trace.ref.qvel[pa, :2]
        jumps.append(float(np.linalg.norm(sim_jump - plan_jump)))
        planned_force = trace.ref.grf[pa:pb + 1, :, 1].sum(axis=1)
        impulses.append(float((sig.normal[a:b + 1].sum() - planned_force.sum()) * dt))
        peaks.append(float(np.max(sig.normal[a:b + 1, foot]) / trace.weight))
    rows = []
    k = int(np.argmax(jumps))
    rows.append(CheckResult(
        name=f"impact: {label} hip velocity jump", status=_status(max(jumps) <= VELOCITY_JUMP_TOLERANCE),
        measured=f"{max(jumps):.3f} m/s off (step {k})",
        planned=f"jump ({planned_jump_total[0]:+.3f}, {planned_jump_total[1]:+.3f}) m/s",
        tolerance=f"<= {VELOCITY_JUMP_TOLERANCE:.2f} m/s",
        detail="|sim - plan| of the hip velocity change over the impact window per step: "
               + ", ".join(f"{j:.3f}" for j in jumps), value=max(jumps), target=0.0, worst_step=k))
    rel = [abs(p - p_plan) / max(abs(p_plan), IMPULSE_FLOOR) for p in impulses]
    k = int(np.argmax(rel))
    rows.append(CheckResult(
        name=f"impact: {label} impulse", status=_status(max(rel) <= IMPULSE_RELATIVE_TOLERANCE),
        measured=f"{impulses[k]:.2f} N*s (step {k})", planned=f"{p_plan:.2f} N*s",
        tolerance=f"+-{IMPULSE_RELATIVE_TOLERANCE:.0%}",
        detail="vertical ground impulse above the planned forces in the impact window per step: "
               + ", ".join(f"{p:.2f}" for p in impulses), value=impulses[k], target=p_plan,
        worst_step=k))
    k = int(np.argmax(peaks))
    rows.append(CheckResult(
        name=f"impact: {label} peak force", status=_status(max(peaks) <= PEAK_FORCE_LIMIT),
        measured=f"{max(peaks):.1f} x weight (step {k})",
        planned=f"impulse {p_plan:.2f} N*s", tolerance=f"<= {PEAK_FORCE_LIMIT:.0f} x weight",
        detail="peak normal force of the impacting foot per step (x weight): "
               + ", ".join(f"{p:.1f}" for p in peaks), value=max(peaks) * trace.weight,
        worst_step=k))
    return rows


def _or(value: float, default: float) -> float:
    return value if math.isfinite(value) else default


def _impact_checks(plan: GaitPlan, trace: SimTrace, sig: FootSignals,
                   events: tuple[StepEvents, ...]) -> list[CheckResult]:
    """The landing closing every step and, for gait 2, the forefoot impact ending its DS."""
    by_kind = {i.kind: i for i in plan.impacts}
    landing = plan.impacts[-1]
    # The plan's side of each impact is read around the reference's own impact: where the
    # replay's reference starts the next step (or single support).
    rows = _impact_rows("landing", landing, trace, sig,
                        [(e.touchdown, _or(e.reference_touchdown, e.planned_touchdown),
                          e.swing_leg - 1) for e in events])
    if "forefoot" in by_kind:
        rows += _impact_rows("forefoot", by_kind["forefoot"], trace, sig,
                             [(e.forefoot, _or(e.reference_forefoot, e.planned_forefoot),
                               e.stance_leg - 1) for e in events])
    return rows


def _landing_kind_check(plan: GaitPlan, events: tuple[StepEvents, ...]) -> CheckResult:
    kinds = []
    for ev in events:
        if ev.landing_part == "none":
            kinds.append((False, "no touchdown"))
        elif plan.gait == 1:
            ok = ev.landing_part == "flat" or (math.isfinite(ev.flat_delay)
                                               and ev.flat_delay < SINGLE_END_LANDING)
            kinds.append((ok, f"{ev.landing_part}, flat after {_ms(ev.flat_delay)}"))
        else:
            heel_time = ev.flat_delay if math.isfinite(ev.flat_delay) else float("inf")
            ok = ev.landing_part == "heel" and heel_time >= SINGLE_END_LANDING
            kinds.append((ok, f"{ev.landing_part}, heel only for {_ms(heel_time)}"))
    bad = [i for i, (ok, _) in enumerate(kinds) if not ok]
    k = bad[0] if bad else 0
    planned = "flat (heel and toe together)" if plan.gait == 1 else "heel first"
    tol = (f"flat within {SINGLE_END_LANDING * 1e3:.0f} ms" if plan.gait == 1
           else f"heel alone >= {SINGLE_END_LANDING * 1e3:.0f} ms")
    return CheckResult(name="impact: landing kind", status=_status(not bad),
                       measured=f"{kinds[k][1]} (step {k})", planned=planned, tolerance=tol,
                       detail="per step: " + "; ".join(d for _, d in kinds), worst_step=k)


def _phase_masks(plan: GaitPlan, trace: SimTrace, impacts: np.ndarray):
    """(n,) masks of the judged DS and SS samples (inside the replayed steps, outside impacts)."""
    inside = trace.inside
    ds = inside & trace.ref.ds & ~impacts
    ss = inside & ~trace.ref.ds & ~impacts
    return ds, ss


def _part_checks(plan: GaitPlan, trace: SimTrace, sig: FootSignals,
                 impacts: np.ndarray) -> list[CheckResult]:
    ds, ss = _phase_masks(plan, trace, impacts)
    st = (stance_leg(trace.ref.step) - 1).astype(int)
    rows = np.arange(trace.t.size)
    planned_part = trace.ref.contact  # (n, 2) MuJoCo feet
    plan_pitch = trace.ref.q_abs[:, :2]
    results = []
    roles = (("DS front foot", ds, st), ("DS rear foot", ds, 1 - st), ("SS stance foot", ss, st))
    for role, mask, foot in roles:
        got = sig.part[rows, foot]
        want = planned_part[rows, foot]
        steps = trace.ref.step
        per_step = []
        for k in range(trace.steps):
            m = mask & (steps == k)
            per_step.append(float(np.mean(got[m] == want[m])) if np.any(m) else 1.0)
        k = int(np.argmin(per_step))
        wanted = sorted({PART_NAMES[int(w)] for w in want[mask]}) or ["-"]
        # The most common wrong part in the worst step says what happened instead.
        m = mask & (steps == k)
        wrong = got[m][got[m] != want[m]]
        instead = PART_NAMES[int(np.bincount(wrong).argmax())] if wrong.size else "-"
        results.append(CheckResult(
            name=f"{role}: loaded part", status=_status(min(per_step) >= PART_AGREEMENT),
            measured=f"{min(per_step):.0%} as planned (step {k}; else {instead})",
            planned="/".join(wanted), tolerance=f">= {PART_AGREEMENT:.0%} of the phase",
            detail="agreement per step: " + ", ".join(f"{p:.0%}" for p in per_step),
            value=min(per_step), target=1.0, worst_step=k))
        err = np.abs(sig.pitch[rows, foot] - plan_pitch[rows, foot])
        per_step = [float(np.max(err[mask & (steps == j)])) if np.any(mask & (steps == j)) else 0.0
                    for j in range(trace.steps)]
        k = int(np.argmax(per_step))
        results.append(CheckResult(
            name=f"{role}: pitch", status=_status(max(per_step) <= PITCH_TOLERANCE),
            measured=f"{max(per_step):.3f} rad off (step {k})",
            planned=(f"{np.min(plan_pitch[mask, foot[mask]]):+.3f}..{np.max(plan_pitch[mask, foot[mask]]):+.3f} rad"
                     if np.any(mask) else "no samples outside impact windows"),
            tolerance=f"<= {PITCH_TOLERANCE:.2f} rad",
            detail="max |pitch - plan| per step: " + ", ".join(f"{p:.3f}" for p in per_step),
            value=max(per_step), target=0.0, worst_step=k))
    return results


def dropout_before(dropouts: tuple[ContactDropout, ...], time: float) -> ContactDropout | None:
    """The latest dropout that began at most ``DROPOUT_AFTERMATH`` before ``time`` (s), if any."""
    near = [d for d in dropouts if 0.0 <= time - d.start <= DROPOUT_AFTERMATH]
    return near[-1] if near else None


def _slip_checks(plan: GaitPlan, trace: SimTrace, sig: FootSignals,
                 impacts: np.ndarray, dropouts: tuple[ContactDropout, ...] = ()) -> list[CheckResult]:
    """Tangential velocity of the loaded heel/toe points outside impact windows, per foot role.

    The front/stance foot is the step's stance leg (flat or on its heel); the rear/swing foot
    is the other one: on its toe in DS, and any ground contact it keeps after liftoff.
    """
    inside = trace.inside
    judged = inside & ~impacts
    speed = np.linalg.norm(trace.point_vel[..., :2], axis=-1)  # (n, 2 feet, 2 points) heel, toe
    part = sig.part
    loaded = np.stack([(part == HEEL) | (part == FLAT), (part == TOE) | (part == FLAT)], axis=-1)
    slip = np.where(loaded & judged[:, None, None], speed, 0.0)  # (n, 2, 2)
    # A slip is tangential motion that lasts: average over the debounce time, like the phases.
    w = max(1, int(round(DEBOUNCE_TIME / trace.timestep)))
    kernel = np.ones(w) / w
    slip_avg = np.apply_along_axis(lambda x: np.convolve(x, kernel, mode="same"), 0, slip)
    st = (stance_leg(trace.ref.step) - 1).astype(int)
    rows = np.arange(trace.t.size)
    results = []
    for role, foot in (("front/stance foot", st), ("rear/swing foot", 1 - st)):
        s_role = slip_avg[rows, foot]  # (n, 2 points), debounced speed
        d_role = slip[rows, foot]
        speeds, dists = [], []
        for k in range(trace.steps):
            m = trace.ref.step == k
            speeds.append(float(np.max(s_role[m])) if np.any(m) else 0.0)
            dists.append(float(np.max(np.sum(d_role[m], axis=0)) * trace.timestep) if np.any(m) else 0.0)
        k = int(np.argmax(speeds))
        i = int(np.argmax(np.max(s_role, axis=1)))
        point = ("heel", "toe")[int(np.argmax(s_role[i]))]
        cause = dropout_before(dropouts, float(trace.t[i]))
        after = (f"; the worst sample is {(trace.t[i] - cause.start) * 1e3:.0f} ms after foot "
                 f"{cause.foot}'s contact dropout at {cause.start:.3f} s" if cause else "")
        results.append(CheckResult(
            name=f"slip: {role} speed", status=_status(max(speeds) <= SLIP_SPEED_TOLERANCE),
            measured=f"{max(speeds) * 1e3:.1f} mm/s (step {k}, {point}{foot[i] + 1} at "
                     f"{trace.t[i]:.3f} s)",
            planned="0 (no slip)", tolerance=f"<= {SLIP_SPEED_TOLERANCE * 1e3:.0f} mm/s",
            detail="max per step (mm/s): " + ", ".join(f"{v * 1e3:.1f}" for v in speeds) + after,
            value=max(speeds), target=0.0, worst_step=k))
        k = int(np.argmax(dists))
        results.append(CheckResult(
            name=f"slip: {role} distance", status=_status(max(dists) <= SLIP_DISTANCE_TOLERANCE),
            measured=f"{max(dists) * 1e3:.2f} mm in step {k}", planned="0 (no slip)",
            tolerance=f"<= {SLIP_DISTANCE_TOLERANCE * 1e3:.0f} mm per step",
            detail="per step (mm): " + ", ".join(f"{d * 1e3:.2f}" for d in dists),
            value=max(dists), target=0.0, worst_step=k))
    return results


def _worst_offset_check(trace: SimTrace, coordinate: int, name: str, limit: float, *, offset,
                        span, tolerance: str) -> CheckResult:
    """The replay's largest offset of one MuJoCo coordinate from the reference, within
    +-``limit``; ``offset`` and ``span`` write the offset and the reference's range."""
    inside = trace.inside
    planned = trace.ref.qpos[inside, coordinate]
    off = trace.qpos[inside, coordinate] - planned
    i = int(np.argmax(np.abs(off)))
    return CheckResult(
        name=name, status=_status(abs(off[i]) <= limit),
        measured=f"{offset(off[i])} off at {trace.t[inside][i]:.3f} s",
        planned=span(planned.min(), planned.max()), tolerance=tolerance, value=float(off[i]),
        target=0.0)


def _fall_checks(plan: GaitPlan, trace: SimTrace) -> list[CheckResult]:
    inside = trace.inside
    other = trace.floor_contacts - trace.foot_contacts.sum(axis=1)
    bad = int(np.count_nonzero(other[inside] > 0))
    first = float(trace.t[np.argmax(other > 0)]) if bad else float("nan")
    rows = [CheckResult(
        name="no fall: only soles touch", status=_status(bad == 0),
        measured=f"{bad} samples" + (f" (first at {first:.3f} s)" if bad else ""),
        planned="0", tolerance="0", value=float(bad), target=0.0)]
    rows.append(_worst_offset_check(
        trace, 1, "no fall: hip height", HIP_HEIGHT_TOLERANCE,
        offset=lambda d: f"{d * 1e3:+.1f} mm", span=lambda lo, hi: f"{lo:.3f}..{hi:.3f} m",
        tolerance=f"+-{HIP_HEIGHT_TOLERANCE * 1e3:.0f} mm"))
    rows.append(_worst_offset_check(
        trace, 2, "no fall: trunk pitch", TRUNK_PITCH_TOLERANCE,
        offset=lambda d: f"{d:+.3f} rad", span=lambda lo, hi: f"{lo:+.3f}..{hi:+.3f} rad",
        tolerance=f"+-{TRUNK_PITCH_TOLERANCE:.2f} rad"))
    end = min(int(round(trace.end_time / trace.timestep)), trace.t.size - 1)
    speed = (trace.qpos[end, 0] - trace.qpos[0, 0]) / trace.t[end]
    rel = (speed - plan.speed) / plan.speed
    rows.append(CheckResult(
        name="no fall: mean speed", status=_status(abs(rel) <= SPEED_RELATIVE_TOLERANCE),
        measured=f"{speed:.3f} m/s ({rel:+.1%})", planned=f"{plan.speed:.3f} m/s",
        tolerance=f"+-{SPEED_RELATIVE_TOLERANCE:.0%}", value=float(speed), target=plan.speed))
    return rows


def _tracking_checks(plan: GaitPlan, trace: SimTrace) -> list[CheckResult]:
    inside = trace.inside
    err = trace.qpos[inside][:, ACTUATOR_QPOS] - trace.ref.joint_q[inside]
    rms_joint = np.sqrt(np.mean(err ** 2, axis=0))
    rms = float(np.sqrt(np.mean(err ** 2)))
    peak = np.max(np.abs(err), axis=0)
    j = int(np.argmax(peak))
    i = int(np.argmax(np.abs(err[:, j])))
    rows = [CheckResult(
        name="tracking: joint RMS error", status=_status(rms <= TRACKING_RMS_TOLERANCE),
        measured=f"{rms:.4f} rad (worst {ACTUATED_JOINTS[int(np.argmax(rms_joint))]} "
                 f"{rms_joint.max():.4f})",
        planned="0", tolerance=f"<= {TRACKING_RMS_TOLERANCE:.2f} rad",
        detail="RMS per joint (rad): " + ", ".join(
            f"{n} {v:.4f}" for n, v in zip(ACTUATED_JOINTS, rms_joint, strict=True)),
        value=rms, target=0.0),
        CheckResult(
        name="tracking: joint peak error", status=_status(peak.max() <= TRACKING_PEAK_TOLERANCE),
        measured=f"{peak.max():.3f} rad ({ACTUATED_JOINTS[j]} at {trace.t[inside][i]:.3f} s)",
        planned="0", tolerance=f"<= {TRACKING_PEAK_TOLERANCE:.2f} rad",
        detail="peak per joint (rad): " + ", ".join(f"{n} {v:.3f}" for n, v in zip(ACTUATED_JOINTS, peak, strict=True)),
        value=float(peak.max()), target=0.0)]
    limit = trace.torque_limit
    at_limit = np.abs(trace.torque[inside]) >= limit * (1 - 1e-9)
    planned_at = np.abs(trace.ref.torque[inside]) >= limit * (1 - LIMIT_BAND)
    frac = float(np.mean(np.any(at_limit, axis=1)))
    planned_frac = float(np.mean(np.any(planned_at, axis=1)))
    per = np.mean(at_limit, axis=0)
    rows.append(CheckResult(
        name="torque: time at a limit", status=_status(frac <= planned_frac + TORQUE_LIMIT_EXTRA),
        measured=f"{frac:.1%} (most: {ACTUATED_JOINTS[int(np.argmax(per))]} {per.max():.1%})",
        planned=f"{planned_frac:.1%}", tolerance=f"<= plan + {TORQUE_LIMIT_EXTRA:.0%}",
        detail="per joint: " + ", ".join(f"{n} {v:.1%}" for n, v in zip(ACTUATED_JOINTS, per, strict=True)),
        value=frac, target=planned_frac))
    return rows


def _feedback_check(trace: SimTrace) -> CheckResult:
    inside = trace.inside
    feedback = trace.torque[inside] - trace.feedforward[inside]
    fb_rms = np.sqrt(np.mean(feedback ** 2, axis=0))
    plan_rms = np.sqrt(np.mean(trace.ref.torque[inside] ** 2, axis=0))
    ratio = fb_rms / np.maximum(plan_rms, 1e-9)
    j = int(np.argmax(ratio))
    return CheckResult(
        name="feedback: share of the torque", status=_status(ratio.max() <= FEEDBACK_FRACTION),
        measured=f"{ratio.max():.0%} ({ACTUATED_JOINTS[j]}: RMS {fb_rms[j]:.2f} of "
                 f"{plan_rms[j]:.2f} N*m)",
        planned="the plan's torques", tolerance=f"RMS <= {FEEDBACK_FRACTION:.0%} of the plan's",
        detail="feedback RMS / planned RMS per joint: "
               + ", ".join(f"{n} {r:.0%}" for n, r in zip(ACTUATED_JOINTS, ratio, strict=True)),
        value=float(ratio.max()), target=0.0)


FALL_CHECKS = (Check.SOLES_ONLY.value, Check.HIP_HEIGHT.value, Check.TRUNK_PITCH.value)


def pass_fraction(validations) -> float | None:
    """Fraction of ``validations`` that pass every check (None if there are none)."""
    validations = list(validations)
    if not validations:
        return None
    return sum(v.status is CheckStatus.PASS for v in validations) / len(validations)


def first_fall(validation: Validation) -> CheckResult | None:
    """The first failed fall check (``FALL_CHECKS``) of a replay, None if it stays up."""
    return next((c for c in validation.checks if c.name in FALL_CHECKS and not c.passed), None)


def stays_up(validation: Validation) -> bool:
    """Whether a replay passes every fall check (``FALL_CHECKS``)."""
    return first_fall(validation) is None


def stay_up_fraction(validations) -> float | None:
    """Fraction of ``validations`` that stay up (None if there are none)."""
    validations = list(validations)
    if not validations:
        return None
    return sum(stays_up(v) for v in validations) / len(validations)


def ensemble_requirement(robots: int) -> tuple[int, int]:
    """(stay up, pass every check): how many of ``robots`` must, for the plan to count as robust
    (``ENSEMBLE_STAY_UP``, ``ENSEMBLE_PASS``, rounded up)."""
    return math.ceil(ENSEMBLE_STAY_UP * robots - 1e-9), math.ceil(ENSEMBLE_PASS * robots - 1e-9)


def robustness_check(members) -> CheckResult:
    """Whether enough of the plan's replays on robots with model errors stay up and pass every
    check (``ensemble_requirement``).

    ``members``: (ModelError, Validation) per robot.
    """
    fell, failed = [], []
    for i, (_, validation) in enumerate(members):
        first = first_fall(validation)
        if first is not None:
            fell.append(f"#{i}: {first.name} {first.measured}")
        elif validation.status is not CheckStatus.PASS:
            failed.append(f"#{i}: {', '.join(c.name for c in validation.failed())}")
    n = len(members)
    up = n - len(fell)
    passed = sum(v.status is CheckStatus.PASS for _, v in members)
    need_up, need_pass = ensemble_requirement(n)
    lo, hi = DELAY_SAMPLES
    detail = "; ".join(part for part in (("fell: " + "; ".join(fell)) if fell else "every robot stays up",
                                          ("failed a check: " + "; ".join(failed)) if failed else "")
                       if part)
    return CheckResult(
        name="robustness: model-error ensemble", status=_status(up >= need_up and passed >= need_pass),
        measured=f"{up}/{n} stay up, {passed}/{n} pass every check",
        planned=f"{n}/{n}",
        tolerance=f">= {need_up} up and >= {need_pass} pass (masses +-{MASS_SPREAD * 100:g} %, friction "
                  f"{FRICTION_RANGE[0]:g}-{FRICTION_RANGE[1]:g}, offsets +-{JOINT_OFFSET * 1e3:g} mrad, "
                  f"torque gain +-{TORQUE_GAIN_SPREAD * 100:g} %, delay {lo * SERVO_PERIOD * 1e3:g}-"
                  f"{hi * SERVO_PERIOD * 1e3:g} ms)",
        detail=detail, value=float(passed), target=float(n))


def validate_trace(plan: GaitPlan, trace: SimTrace) -> Validation:
    """Every check of one replay."""
    trace = trace.columnar()
    sig = foot_signals(trace, weight=trace.weight)
    events = step_events(plan, trace, sig)
    impacts = impact_mask(trace, events)
    checks = [
        _timing_check("impact: touchdown time", [e.touchdown - e.planned_touchdown for e in events],
                      EVENT_TIME_TOLERANCE, f"step_time {plan.step_time:.4f} s into each step"),
        _landing_kind_check(plan, events),
    ]
    if plan.gait == 2:
        checks.append(_timing_check("impact: forefoot time",
                                    [e.forefoot - e.planned_forefoot for e in events],
                                    EVENT_TIME_TOLERANCE, f"t_ds {plan.t_ds:.4f} s into each step"))
    checks += _impact_checks(plan, trace, sig, events)
    checks += _part_checks(plan, trace, sig, impacts)
    checks.append(_timing_check("liftoff: rear toe leaves", [e.liftoff - e.planned_liftoff for e in events],
                                LIFTOFF_TOLERANCE, f"t_ds {plan.t_ds:.4f} s into each step"))
    dropouts = contact_dropouts(trace, sig)
    checks += _slip_checks(plan, trace, sig, impacts, dropouts)
    checks += _fall_checks(plan, trace)
    checks += _tracking_checks(plan, trace)
    checks.append(_feedback_check(trace))
    return Validation(checks=tuple(checks), events=events, signals=sig, dropouts=dropouts)


__all__ = ["Check", "CheckResult", "CheckStatus", "ENSEMBLE_PASS", "ENSEMBLE_STAY_UP", "FALL_CHECKS",
           "Validation", "ensemble_requirement", "pass_fraction",
           "first_fall", "robustness_check", "stay_up_fraction", "stays_up", "validate_trace"]
