"""Contact phases and events, detected from the simulation alone (``SimTrace``), step by step.

Nothing here reads the plan's contact labels: the plan enters only through the step timing
(to know which leg is which and where to look) - the comparison is ``checks.py``'s job.

Signals (per foot, on the trace's 1 ms grid):

- *loaded*: the sole's normal force exceeds ``LOAD_THRESHOLD``;
- *part*: which part carries the load, from the centre of pressure (CoP) along the sole,
  ``s = (cop - heel) . (toe - heel) / |toe - heel|^2`` in [0, 1]: heel for s < ``EDGE_FRACTION``,
  toe for s > 1 - ``EDGE_FRACTION``, flat between (MuJoCo's box-plane contacts sit at the sole's
  corners, so a heel-only or toe-only contact puts the CoP exactly at that end);
- both debounced: a state counts only once it has lasted ``DEBOUNCE_TIME``, and shorter runs are
  merged into the state around them (the soft contact chatters for a millisecond or two).

Events per step k (MuJoCo leg labels: the stance leg is leg 1 on even steps, leg 2 on odd):
liftoff of the rear (swing) foot, its touchdown closing the step, how it lands (first loaded part,
time until heel and toe are both loaded), for gait 2 the front foot's forefoot impact (heel-only
to flat), and the impact windows within which slip is not judged.

Contact dropouts (``contact_dropouts``): a loaded sole whose ground force vanishes for a few
milliseconds and returns - the soft-contact model's event, listed beside the checks, not judged.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .gaitfile import GaitPlan
from .reference import CONTACT_CODES, stance_leg
from .trace import SimTrace

NONE, HEEL, TOE, FLAT = (CONTACT_CODES[k] for k in ("none", "heel", "toe", "flat"))
PART_NAMES = {NONE: "none", HEEL: "heel", TOE: "toe", FLAT: "flat"}

#: A sole is loaded above this normal force: 1 % of the robot's weight (4.4 N), well above the
#: soft contact's grazing forces (< 1 N) and below the lightest planned support (gait 1's rear
#: toe carries ~3 % of the weight late in double support).
LOAD_FRACTION = 0.01
#: CoP within this fraction of the sole length (21 mm of 210 mm) of an end = that end carries
#: the load: a flat foot's CoP stays well inside (the plan's ZMP margin), a rocking foot's sits
#: at the corner contacts.
EDGE_FRACTION = 0.1
#: Minimum duration of a contact state: the soft contacts (5 ms time constant) chatter for 1-2 ms
#: when a foot rocks, which is not a change of phase.
DEBOUNCE_TIME = 0.004  # s
#: After a touchdown, the impact transient lasts this long (four 5 ms contact time constants):
#: slip and contact-part checks are not judged inside it, the impact checks are.
IMPACT_WINDOW = 0.02  # s
#: The velocity jump is measured from this long before touchdown.
PRE_IMPACT_TIME = 0.002  # s
#: A foot that has lifted off is searched for touchdown from this long after the planned liftoff.
TOUCHDOWN_SEARCH_DELAY = 0.01  # s
#: A sole whose load vanishes for at most this long and then returns has lost its contact to the
#: soft-contact model, not lifted off: no planned phase is that short, and a rigid contact that
#: carries load cannot vanish and come back within one contact time constant (5 ms).
DROPOUT_MAX_TIME = 0.005  # s
#: ... counted only when the sole carried at least this fraction of the weight (44 N) at the
#: sample before: a planned liftoff or a grazing landing unloads from less.
DROPOUT_LOAD_FRACTION = 0.10


def debounce(states: np.ndarray, min_samples: int) -> np.ndarray:
    """Integer states (n,) with runs shorter than ``min_samples`` merged into the previous run.

    The first run is kept whatever its length (it is the initial condition). Returns (n,).
    """
    states = np.asarray(states)
    if states.size == 0 or min_samples <= 1:
        return states.copy()
    change = np.flatnonzero(np.diff(states)) + 1
    starts = np.concatenate([[0], change])
    ends = np.concatenate([change, [states.size]])
    out = states.copy()
    current = states[0]
    for s, e in zip(starts, ends, strict=True):
        if s == 0:
            continue
        if e - s >= min_samples:
            current = states[s]
        out[s:e] = current
    return out


@dataclass(frozen=True)
class FootSignals:
    """Per-foot contact signals on the trace's grid; arrays (n, 2) for MuJoCo feet 1, 2.

    normal: normal force, N; cop_s: CoP position along the sole (0 heel, 1 toe; NaN unloaded);
    raw_part / part: the loaded part (NONE, HEEL, TOE, FLAT), raw and debounced;
    pitch: foot pitch qf (toe up positive), rad.
    """

    normal: np.ndarray
    cop_s: np.ndarray
    raw_part: np.ndarray
    part: np.ndarray
    pitch: np.ndarray
    load_threshold: float


def foot_signals(trace: SimTrace, *, weight: float) -> FootSignals:
    """Loaded part of each sole from its normal force and CoP; debounced."""
    threshold = LOAD_FRACTION * weight
    normal = trace.foot_force[..., 2]
    heel, toe = trace.points[:, :, 0, :], trace.points[:, :, 1, :]
    axis = toe - heel
    s = np.einsum("nfk,nfk->nf", trace.foot_cop - heel, axis) / np.einsum("nfk,nfk->nf", axis, axis)
    loaded = normal > threshold
    raw = np.where(s < EDGE_FRACTION, HEEL, np.where(s > 1 - EDGE_FRACTION, TOE, FLAT))
    raw = np.where(loaded, raw, NONE)
    n = max(1, int(round(DEBOUNCE_TIME / trace.timestep)))
    part = np.stack([debounce(raw[:, f], n) for f in range(2)], axis=1)
    pitch = np.arctan2(axis[..., 2], axis[..., 0])
    return FootSignals(normal=normal, cop_s=np.where(loaded, s, np.nan), raw_part=raw, part=part,
                       pitch=pitch, load_threshold=threshold)


@dataclass(frozen=True)
class StepEvents:
    """What happened in step k, from the simulation; times in s from the replay start.

    NaN means the event was not found. Legs are MuJoCo's (1 or 2).
    """

    step: int
    stance_leg: int
    swing_leg: int
    planned_liftoff: float
    liftoff: float                 # last loaded sample of the rear foot before it is unloaded
    planned_touchdown: float
    touchdown: float               # first loaded sample of the swing foot after its liftoff
    landing_part: str              # part first loaded at touchdown: heel / toe / flat / none
    flat_delay: float              # touchdown -> heel and toe both loaded (flat), s; NaN if never
    planned_forefoot: float        # gait 2: planned heel -> flat of the front foot; NaN for gait 1
    forefoot: float                # gait 2: detected heel -> flat of the front foot
    early_contacts: int            # samples the swing foot was loaded in SS before its touchdown
    reference_touchdown: float = np.nan  # when the replay's reference started the next step
    reference_forefoot: float = np.nan   # gait 2: when it started single support


def _first(mask: np.ndarray, start: int, stop: int) -> int | None:
    idx = np.flatnonzero(mask[start:stop])
    return int(start + idx[0]) if idx.size else None


def step_events(plan: GaitPlan, trace: SimTrace, signals: FootSignals) -> tuple[StepEvents, ...]:
    """Liftoff, touchdown, landing kind and (gait 2) forefoot impact of every replayed step.

    Each step's planned times are counted from that step's own start on the replay's clock
    (``trace.step_start``; on the plan's clock k T): liftoff at the start of its single-support
    reference, touchdown t_ss after that, gait 2's forefoot impact t_ds after the step start.
    """
    dt = trace.timestep
    n = trace.t.size
    idx = lambda t: int(np.clip(round(t / dt), 0, n))  # noqa: E731 - time -> sample index
    part = signals.part
    out = []
    for k in range(trace.steps):
        st = int(stance_leg(k)) - 1
        sw = 1 - st
        start, next_start = float(trace.step_start[k]), float(trace.step_start[k + 1])
        t_lo_plan = float(trace.ss_start[k])
        t_td_plan = t_lo_plan + plan.t_ss
        # Search windows end at the later of the planned touchdown and the replay's next step.
        stop = max(t_td_plan, next_start)
        # Liftoff: the rear foot's first unloaded sample after the step start, back one sample.
        lo_i = _first(part[:, sw] == NONE, idx(start), idx(stop))
        liftoff = trace.t[lo_i] - dt if lo_i is not None else np.nan
        # Touchdown: first loaded sample of that foot after it lifted off.
        td_i = None
        early = 0
        if lo_i is not None:
            td_i = _first(part[:, sw] != NONE, lo_i, n)
            search = idx(t_lo_plan + TOUCHDOWN_SEARCH_DELAY)
            early = int(np.count_nonzero(part[search:idx(t_td_plan - IMPACT_WINDOW), sw] != NONE))
        touchdown = trace.t[td_i] if td_i is not None else np.nan
        landing_part, flat_delay = "none", np.nan
        if td_i is not None:
            landing_part = PART_NAMES[int(part[td_i, sw])]
            f_i = _first(part[:, sw] == FLAT, td_i, n)
            flat_delay = (trace.t[f_i] - touchdown) if f_i is not None else np.nan
        planned_ff, forefoot = np.nan, np.nan
        if plan.gait == 2:
            planned_ff = start + plan.t_ds
            # The front (stance) foot's first flat sample after being on its heel in this step.
            heel_i = _first(part[:, st] == HEEL, idx(start), idx(stop))
            if heel_i is not None:
                ff_i = _first(part[:, st] == FLAT, heel_i, idx(stop))
                forefoot = trace.t[ff_i] if ff_i is not None else np.nan
        out.append(StepEvents(step=k, stance_leg=st + 1, swing_leg=sw + 1,
                              planned_liftoff=t_lo_plan, liftoff=float(liftoff),
                              planned_touchdown=t_td_plan, touchdown=float(touchdown),
                              landing_part=landing_part, flat_delay=float(flat_delay),
                              planned_forefoot=float(planned_ff), forefoot=float(forefoot),
                              early_contacts=early, reference_touchdown=next_start,
                              reference_forefoot=t_lo_plan))
    return tuple(out)


@dataclass(frozen=True)
class ContactDropout:
    """A loaded sole's ground force vanishing for a few milliseconds and returning.

    Such an event is the soft-contact model's, not the plan's: MuJoCo makes a box corner's
    contact only while it penetrates, and a corner that carries load at ~0.1 mm penetration can
    rise through zero between two steps; the sole is then free for a step and lands again. What
    follows it (a foot turning under its ankle torque, a slip) is judged like anything else; the
    dropouts are listed so that a reader can tell such failures from the plan's own.
    """

    foot: int            # MuJoCo foot, 1 or 2
    step: int            # replay step k at its first unloaded sample
    start: float         # s: first unloaded sample
    duration: float      # s: unloaded samples times the time step
    load_before: float   # N: the sole's normal force at the sample before


def dropouts_from_normal(normal: np.ndarray, *, timestep: float, load_threshold: float,
                         dropout_load: float, max_samples: int, step: np.ndarray
                         ) -> tuple[ContactDropout, ...]:
    """Dropouts in a normal-force record ``normal`` (n, 2) on a grid of ``timestep``.

    A dropout is a run of at most ``max_samples`` samples at or below ``load_threshold``, with
    at least ``dropout_load`` at the sample before and more than ``load_threshold`` at the
    sample after (a run touching either end of the record is not one). ``step`` (n,) is the
    replay step of each sample. Sorted by start time.
    """
    normal = np.asarray(normal, dtype=float)
    n = normal.shape[0]
    out = []
    for f in range(normal.shape[1]):
        unloaded = normal[:, f] <= load_threshold
        edges = np.diff(unloaded.astype(np.int8))
        starts = np.flatnonzero(edges == 1) + 1   # first unloaded sample of a run
        ends = np.flatnonzero(edges == -1) + 1    # first loaded sample after a run
        for i in starts:
            after = ends[ends > i]
            if after.size == 0:
                continue  # still unloaded at the end of the record
            j = int(after[0])
            if j - i <= max_samples and normal[i - 1, f] >= dropout_load and j < n:
                out.append(ContactDropout(foot=f + 1, step=int(step[i]), start=float(i * timestep),
                                          duration=float((j - i) * timestep),
                                          load_before=float(normal[i - 1, f])))
    return tuple(sorted(out, key=lambda d: (d.start, d.foot)))


def contact_dropouts(trace: SimTrace, signals: FootSignals) -> tuple[ContactDropout, ...]:
    """Every ``ContactDropout`` of both soles in the replay (``signals`` gives the normal force
    and the loaded threshold)."""
    return dropouts_from_normal(
        signals.normal, timestep=trace.timestep, load_threshold=signals.load_threshold,
        dropout_load=DROPOUT_LOAD_FRACTION * trace.weight,
        max_samples=max(1, int(round(DROPOUT_MAX_TIME / trace.timestep))), step=trace.ref.step)


def impact_mask(trace: SimTrace, events: tuple[StepEvents, ...]) -> np.ndarray:
    """(n,) True inside an impact window: after each detected (or else planned) touchdown and,
    for gait 2, forefoot impact; and at the start of the replay (the initial state is the
    plan's post-impact state, so its first milliseconds are still the landing transient)."""
    t = trace.t
    mask = t < IMPACT_WINDOW
    for ev in events:
        for detected, planned in ((ev.touchdown, ev.planned_touchdown),
                                  (ev.forefoot, ev.planned_forefoot)):
            if np.isnan(planned):
                continue
            start = planned if np.isnan(detected) else min(detected, planned)
            mask |= (t >= start - PRE_IMPACT_TIME) & (t <= max(start, planned) + IMPACT_WINDOW)
    return mask
