"""The walking controller: the plan's torques plus linear feedback about a nominal, on a clock.

This is the designer's (the servo it runs under, ``servo``, is the judge's). It is given as
tables (``ControllerTables``), one row per servo sample of each phase, made by ``gains`` (the
time-varying LQR, or the fixed PD for comparison), and run by ``WalkingController``.
``docs/controller.md`` states every rule below as a robot or another engine would implement it,
and the controller file (``save_controller``) holds the tables.

Law. At servo sample k, in phase p (double support "ds" or single support "ss") whose sample i
it is (i = k - k0, k0 the phase's start):

    u_k = clamp(s f_p[i] + K_p[i] (r_p[i] - x_hat_k), +- torque limit)

- f_p[i] (6): the plan's torques at the plan's time within the step, tau = i h in double
  support and t_ds + i h in single support (h the servo period); s the feedforward scale (1; the
  weak-plan replays that must fail send 0.6 and 0);
- r_p[i] (18): the reference state, its x measured from the stance sole's x at the step's start
  (the anchor a: r's x is r_p[i][0] + a);
- K_p[i] (6, 18): the feedback gains;
- x_hat_k: the state now, predicted from the measurement y_{k-D} (``servo``: D samples old;
  its leg angles corrected by the offset estimate, below) by the tables' own linearisation:
  d = y_{k-D} - r(k-D), then for j = k-D ... k-1
  d <- A(j) d + B(j) (u_j - v(j)), and x_hat_k = r(k) + d, where r(j), A(j), B(j) and v(j) (the
  nominal torques) are the rows sample j ran on. Tables without A and B (the fixed PD) feed the
  measurement back as it is.

Encoder offsets (``offset_estimate``). The encoders read each joint plus an unknown offset, but
the IMU's trunk pitch has none, and a sole flat on the floor has zero pitch: there the trunk
pitch plus the leg's three encoder angles, the sole's measured pitch, is exactly the sum of that
leg's three offsets. The controller estimates that sum per leg as the running mean of the
measured pitch minus the reference's (the soft contact tilts a loaded sole by a fraction of a
milliradian on the nominal too) over the samples at which the plan has the sole flat
(``PhaseTable.flat``) and the sole is sensed on the floor:

- the first sample, every sole the plan has flat there (the robot is placed in the plan's first
  pose);
- then the stance sole in single support, from ``FLAT_SETTLE`` after the phase began, while it
  carries more than the touchdown load.

A leg's sum says nothing of how it splits among the leg's joints, on which the swing foot's
height at the landing depends. In double support both soles are on the floor, so the height
of one sole's lowest corner above the other's, the *closure*, is zero; computed from the
measured angles (``LegGeometry``) it reads a weighted sum of all six offsets, with weights that
change with the pose. The controller averages the closure less the reference's over each double
support (from ``FLAT_SETTLE`` on, both soles carrying more than the touchdown load), and adds it
as one more reading.

The correction is the offsets' expectation given every reading so far: the posterior mean for
offsets independent with spread ``OFFSET_PRIOR``, each leg's sole reading with noise
``SOLE_PITCH_NOISE`` and each closure with ``CLOSURE_NOISE`` (information form, 6 x 6, solved by
MuJoCo's Cholesky routines: the same on every machine). With the soles alone it is a third of
each leg's sum (less the prior's shrinkage, 0.2 %). The posture directions that neither the soles
nor the closure see keep their prior mean, zero. Tables without ``flat`` (the fixed PD) make no
estimate.

A phase's rows cover its planned samples and ``LATE_LIMIT`` past them (the longest it can
last); a row past the last would hold the last. Odd steps swap the legs: their rows are the even
rows relabelled (``SWAP_STATE``, ``SWAP_TORQUE``), and so the tables hold one step in the step's
own labels.

Clocks (``CLOCKS``):

- ``event`` (the default). Each step starts when the controller senses the swing sole's
  touchdown (its load above ``TOUCHDOWN_LOAD_FRACTION`` of the weight, from ``EVENT_GUARD_FRACTION``
  of the planned single support on), dated back to the start of the load's rise
  (``TOUCHDOWN_ONSET_FRACTION``); gait 2's single support starts when it senses the forefoot
  impact (the front toe within ``FOREFOOT_TOE_HEIGHT`` of the floor, from the guard fraction of
  the planned double support on); gait 1's single support starts at the plan's time. The event
  signals are D samples old, like every measurement: a phase whose event is seen in the signals
  of sample m started at m (the robot's samples carry time stamps), and the samples since are
  re-dated to it. A phase whose event has not come ``LATE_LIMIT`` after its planned end is
  closed anyway. The anchor is the new stance sole's measured x.
- ``plan``: the plan's clock: each phase lasts its planned samples, whatever the simulation
  does, and the anchor advances one step length per step. The strict mode: timing errors
  accumulate.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field, replace
from pathlib import Path

import mujoco
import numpy as np

from .coordinates import MUJOCO_JOINTS
from .servo import EVENT_SIGNALS, STATE_SIZE

#: The reference's clock: restarted at sensed events, or the plan's.
CLOCKS = ("event", "plan")
#: The controller senses a touchdown when the swing sole carries this fraction of the weight
#: (22 N): a foot switch's threshold, five times the judge's 1 % load threshold so that a
#: grazing contact does not restart the step.
TOUCHDOWN_LOAD_FRACTION = 0.05
#: A sensed touchdown is dated back to the first sample of the load's rise: the last sample
#: before it at which the sole carried less than this fraction of the weight (4.4 N, a foot
#: switch's noise floor). The 5 % threshold is reached a few milliseconds into the impact, and a
#: step dated from there would start that much late, every step.
TOUCHDOWN_ONSET_FRACTION = 0.01
#: ... and the forefoot impact when the front foot's toe is this close to the floor: above the
#: soft contact's penetration (< 0.5 mm), and reached only in the last few milliradians of the
#: heel rotation (1 mm at the toe of a 0.21 m sole is 5 mrad).
FOREFOOT_TOE_HEIGHT = 0.001  # m
#: An event is accepted only from this fraction of its phase on: earlier contacts (a scuff just
#: after lift-off) are the swing foot's errors, judged by the checks, not a new step.
EVENT_GUARD_FRACTION = 0.5
#: A phase whose event has not come this long after its planned end is closed anyway: far
#: beyond the judge's 10 ms timing tolerance, so the replay is already failing by then.
LATE_LIMIT = 0.05  # s
#: s: the offset estimate reads the stance sole only from this long after single support began,
#: and the closure from this long after double support began: the transient of the landing, of
#: the forefoot impact (gait 2) or of the rear toe's lift-off (gait 1) is over by then (four of
#: the soft contact's 5 ms time constants).
FLAT_SETTLE = 0.02
#: rad: each encoder offset's spread before any reading (the estimate's prior standard
#: deviation): a joint zeroed by eye against a jig is off by a few milliradians.
OFFSET_PRIOR = 0.006
#: rad: the noise of a flat sole's pitch reading: a loaded sole's soft-contact tilt on another
#: robot differs from the nominal's by a fraction of a milliradian.
SOLE_PITCH_NOISE = 5e-4
#: m: the noise of a double support's closure reading: the two soles' soft-contact
#: penetrations differ from the nominal's by a fraction of a millimetre.
CLOSURE_NOISE = 5e-4

PHASES = ("ds", "ss")
#: The leg swap in MuJoCo's coordinates ([x, z, pitch, hip1, knee1, ankle1, hip2, knee2, ankle2]),
#: of the state (coordinates, then rates) and of the torques ([ankle1, knee1, hip1, hip2, knee2,
#: ankle2]): x_odd = x_even[SWAP_STATE].
_SWAP_JOINTS = np.array([MUJOCO_JOINTS.index(j.replace("1", "#").replace("2", "1").replace("#", "2"))
                         for j in MUJOCO_JOINTS])
SWAP_STATE = np.concatenate([_SWAP_JOINTS, len(MUJOCO_JOINTS) + _SWAP_JOINTS])
SWAP_TORQUE = np.arange(6)[::-1].copy()
#: Event signal indices (``servo.EVENT_SIGNALS``) per MuJoCo leg.
_LOAD = {leg: EVENT_SIGNALS.index(f"load{leg}") for leg in (1, 2)}
_TOE = {leg: EVENT_SIGNALS.index(f"toe_height{leg}") for leg in (1, 2)}
_SOLE_X = {leg: EVENT_SIGNALS.index(f"sole_x{leg}") for leg in (1, 2)}
#: State indices of each MuJoCo leg's hip, knee and ankle angles, and of the trunk pitch: a
#: sole's pitch is the trunk pitch plus its leg's three angles (docs/conventions.md). A leg's
#: angles are consecutive, so the correction writes them as a slice.
_LEG_ANGLES = {leg: tuple(MUJOCO_JOINTS.index(f"{j}{leg}") for j in ("hip", "knee", "ankle"))
               for leg in (1, 2)}
_PITCH = MUJOCO_JOINTS.index("root_pitch")
assert all(a == tuple(range(a[0], a[0] + 3)) for a in _LEG_ANGLES.values())
#: The six joint angles the offset estimate corrects, legs 1 then 2 (each hip, knee, ankle).
_JOINTS = slice(_LEG_ANGLES[1][0], _LEG_ANGLES[2][2] + 1)
assert _LEG_ANGLES[2][0] == _LEG_ANGLES[1][2] + 1
#: Their names, in that order.
OFFSET_JOINTS = tuple(MUJOCO_JOINTS[_JOINTS])


def _sole_pitch(state, leg: int):
    """rad: sole ``leg``'s pitch in ``state`` (18, ...): the trunk pitch plus the leg's hip,
    knee and ankle angles, added in that order (element by element: the same on every
    machine)."""
    hip, knee, ankle = _LEG_ANGLES[leg]
    return state[_PITCH] + ((state[hip] + state[knee]) + state[ankle])


@dataclass(frozen=True)
class LegGeometry:
    """Either leg's planar geometry (the two are alike), m: the thigh's (hip to knee) and the
    shank's (knee to ankle) lengths, and the heel's and the toe's (x, z) in the foot's frame (from
    the ankle; x forward and z up with the sole flat)."""

    thigh: float
    shank: float
    heel: tuple[float, float]
    toe: tuple[float, float]

    def _corners(self, state, leg: int):
        """Sole ``leg``'s pose in ``state`` (18,): a1, a2, cos a3, sin a3 and the heel's and the
        toe's heights above the hip, m.

        A joint angle turns the links below it forward (docs/conventions.md): with a1 the trunk
        pitch plus the hip angle, a2 = a1 + knee, a3 = a2 + ankle, a corner (px, pz) of the foot
        is at height -thigh cos a1 - shank cos a2 + px sin a3 + pz cos a3."""
        hip, knee, ankle = _LEG_ANGLES[leg]
        a1 = float(state[_PITCH]) + float(state[hip])
        a2 = a1 + float(state[knee])
        a3 = a2 + float(state[ankle])
        c3, s3 = math.cos(a3), math.sin(a3)
        leg_height = -self.thigh * math.cos(a1) - self.shank * math.cos(a2)
        return (a1, a2, c3, s3, leg_height + (self.heel[0] * s3 + self.heel[1] * c3),
                leg_height + (self.toe[0] * s3 + self.toe[1] * c3))

    def lowest_corner(self, state, leg: int) -> tuple[float, tuple[float, float, float]]:
        """m: the height above the hip of sole ``leg``'s lower corner (heel or toe, the heel
        when level) in ``state`` (18,), and its derivatives by the leg's hip, knee and ankle
        angles (``_corners``)."""
        a1, a2, c3, s3, heel, toe = self._corners(state, leg)
        px, pz = self.heel if heel <= toe else self.toe
        d_ankle = px * c3 - pz * s3
        d_knee = self.shank * math.sin(a2) + d_ankle
        d_hip = self.thigh * math.sin(a1) + d_knee
        return min(heel, toe), (d_hip, d_knee, d_ankle)

    def closure(self, state) -> float:
        """m: sole 1's lower corner's height above sole 2's in ``state`` (18,) (read every
        double-support sample: the heights alone)."""
        return min(self._corners(state, 1)[4:]) - min(self._corners(state, 2)[4:])

    def closure_gradient(self, state) -> np.ndarray:
        """(6,) m/rad: the closure's derivatives by [hip1, knee1, ankle1, hip2, knee2, ankle2]."""
        return np.array(self.lowest_corner(state, 1)[1] + tuple(-g for g in self.lowest_corner(state, 2)[1]))

    @classmethod
    def of(cls, model: mujoco.MjModel) -> "LegGeometry":
        """Leg 1's geometry in ``model`` (bodies thigh1, shin1, foot1; sites heel1, toe1)."""
        def down(body):  # a link's length: how far below its parent the body's origin sits
            return float(-model.body(body).pos[2])

        def corner(site):
            x, _, z = model.site(site).pos
            return (float(x), float(z))
        return cls(thigh=down("shin1"), shank=down("foot1"), heel=corner("heel1"), toe=corner("toe1"))

    def as_dict(self) -> dict:
        return {"thigh": self.thigh, "shank": self.shank, "heel": list(self.heel), "toe": list(self.toe)}

    @classmethod
    def from_dict(cls, document: dict | None) -> "LegGeometry | None":
        """The geometry ``as_dict`` wrote (None for None: no closure reading)."""
        if document is None:
            return None
        return cls(thigh=float(document["thigh"]), shank=float(document["shank"]),
                   heel=tuple(document["heel"]), toe=tuple(document["toe"]))


def check_clock(clock: str) -> None:
    if clock not in CLOCKS:
        raise ValueError(f"clock must be one of {', '.join(CLOCKS)}, got {clock!r}")


def stance_leg_of(step: int) -> int:
    """MuJoCo leg (1 or 2) that is the stance / front leg of step ``step``."""
    return 1 if step % 2 == 0 else 2


@dataclass(frozen=True)
class PhaseTable:
    """One phase's rows, one per servo sample i since the phase started, in the step's labels.

    reference (L, 18), feedforward (L, 6), gain (L, 6, 18); a (L, 18, 18), b (L, 18, 6) and
    u_nominal (L, 6), the prediction's linearisation (None: no prediction); flat (L, 2) bool,
    whether the plan has sole 1, 2 flat on the floor (None: no offset estimate); planned: the
    samples the plan gives the phase (L covers it and ``LATE_LIMIT`` past it).
    """

    reference: np.ndarray
    feedforward: np.ndarray
    gain: np.ndarray
    planned: int
    a: np.ndarray | None = field(default=None, repr=False)
    b: np.ndarray | None = field(default=None, repr=False)
    u_nominal: np.ndarray | None = field(default=None, repr=False)
    flat: np.ndarray | None = field(default=None, repr=False)

    @property
    def rows(self) -> int:
        return int(self.reference.shape[0])

    @property
    def predicts(self) -> bool:
        return self.a is not None

    @property
    def estimates_offsets(self) -> bool:
        return self.flat is not None


@dataclass(frozen=True)
class ControllerTables:
    """A controller for one plan: its two phases' rows and the clock's rules.

    kind: how the rows were made (``gains.CONTROLLERS``); gait: 1 or 2; clock: ``CLOCKS``;
    period: s; late: samples a phase may run past its planned end; touchdown_load and
    touchdown_onset: N (``TOUCHDOWN_LOAD_FRACTION``, ``TOUCHDOWN_ONSET_FRACTION`` of the
    weight); forefoot_height: m; guard: ``EVENT_GUARD_FRACTION``; step_length: m (the plan
    clock's anchor step); settle: samples (``FLAT_SETTLE``); legs: the geometry the closure is
    read with (None: no closure reading); settings: how the rows were made, for the controller
    file (JSON-able).
    """

    kind: str
    gait: int
    clock: str
    period: float
    ds: PhaseTable
    ss: PhaseTable
    late: int
    touchdown_load: float
    touchdown_onset: float
    forefoot_height: float
    guard: float
    step_length: float
    settle: int
    legs: LegGeometry | None = None
    settings: dict = field(default_factory=dict, compare=False)

    def on_clock(self, clock: str) -> "ControllerTables":
        check_clock(clock)
        return self if clock == self.clock else replace(self, clock=clock)


class WalkingController:
    """Runs ``tables`` for ``steps`` steps under a servo whose measurements are
    ``delay_samples`` old; ``control`` is called once per sample, in order.

    After the run: ``step_start`` (steps + 1,) and ``ss_start`` (steps,) sample indices, per
    sample ``step``, ``in_ds``, ``index`` (the phase sample) and ``feedforward`` (6) sent, and
    ``offset_estimate`` (2,), rad.
    """

    def __init__(self, tables: ControllerTables, *, delay_samples: int, steps: int,
                 torque_scale: float, limits: np.ndarray, capacity: int):
        self.t = tables
        self.delay = int(delay_samples)
        self.steps = int(steps)
        self.scale = float(torque_scale)
        self.low, self.high = -np.asarray(limits, float), np.asarray(limits, float)
        self._stack_rows(tables)
        self.planned = (tables.ds.planned, tables.ss.planned)
        self.estimates = tables.ds.estimates_offsets and tables.ss.estimates_offsets
        self._legs = tables.legs if self.estimates else None
        if self.estimates:
            self._offset_rows(tables)
        self._start_estimate(tables)
        self._allocate(capacity)
        self.step_start: list[int] = [0]
        self.ss_start: list[int] = []
        self._step, self._phase, self._k0, self._anchor = 0, 0, 0, math.nan
        self.finished: int | None = None  # the sample the last step's closing event dated to

    def _stack_rows(self, tables: ControllerTables) -> None:
        """The rows of both parities stacked, [ds even, ss even, ds odd, ss odd], the odd steps'
        legs relabelled; ``base`` and ``last``: each (parity, phase)'s first and last row."""
        phases = (tables.ds, tables.ss)
        self.base = {}
        at = 0
        for parity in (0, 1):
            for p, ph in enumerate(phases):
                self.base[(parity, p)] = at
                at += ph.rows
        self.last = {key: self.base[key] + phases[key[1]].rows - 1 for key in self.base}

        def stack(name, swap_rows, swap_cols=None):
            parts = []
            for parity in (0, 1):
                for ph in phases:
                    value = getattr(ph, name)
                    if parity:
                        value = value[:, swap_rows] if swap_cols is None else \
                            value[:, swap_rows][:, :, swap_cols]
                    parts.append(value)
            return np.ascontiguousarray(np.concatenate(parts))

        self.ref = stack("reference", SWAP_STATE)
        self.ff = stack("feedforward", SWAP_TORQUE)
        self.gain = stack("gain", SWAP_TORQUE, SWAP_STATE)
        self.predicts = tables.ds.predicts and tables.ss.predicts and self.delay > 0
        if self.predicts:
            self.a = stack("a", SWAP_STATE, SWAP_STATE)
            self.b = stack("b", SWAP_STATE, SWAP_TORQUE)
            self.u_nom = stack("u_nominal", SWAP_TORQUE)

    def _start_estimate(self, tables: ControllerTables) -> None:
        """The offset estimate before any reading: the prior alone."""
        self._touchdown_load = tables.touchdown_load
        self._pitch_sum = [0.0, 0.0]
        self._pitch_count = [0, 0]
        self._correction = np.zeros(STATE_SIZE)  # subtracted from every measurement
        # The posterior's information matrix and vector (closure part), its Cholesky factor,
        # and the double support's closure readings gathered so far (sum, state sum, count).
        self._information = np.eye(6) / OFFSET_PRIOR ** 2
        self._closure_information = np.zeros(6)
        self._factor = np.empty((6, 6))
        # The posterior mean is linear in the soles' mean readings, which change every sample,
        # while the information changes only at a leg's first reading or a closure: so each
        # refactoring solves for the closures' part and each leg's gain once, and a sample
        # adds the gains times the means.
        self._closure_part = np.zeros(6)
        self._sole_gain = np.zeros((2, 6))
        self._unit = np.zeros(6)
        self._refactor()
        self._joints = self._correction[_JOINTS]  # a view: the six angles' correction
        self._closure_readings: list | None = None
        self.closures_read = 0

    def _allocate(self, capacity: int) -> None:
        """Per sample of at most ``capacity``: the row it ran on, its anchor, the torque sent,
        its step, phase and index, the feedforward sent and the event signals seen; and the
        law's scratch rows."""
        self.row = np.zeros(capacity, dtype=np.int64)
        self.anchor = np.zeros(capacity)
        self.sent = np.zeros((capacity, 6))
        self.step = np.zeros(capacity, dtype=np.int64)
        self.in_ds = np.zeros(capacity, dtype=bool)
        self.index = np.zeros(capacity, dtype=np.int64)
        self.feedforward = np.zeros((capacity, 6))
        self.events = np.zeros((capacity, len(EVENT_SIGNALS)))
        # Scratch rows of the law: a replay makes no arrays per sample.
        self._corrected = np.empty(STATE_SIZE)
        self._delta = np.empty(STATE_SIZE)
        self._tmp = np.empty(STATE_SIZE)
        self._du = np.empty(6)
        self._fb = np.empty(6)
        self._err = np.empty(STATE_SIZE)

    def _offset_rows(self, tables: ControllerTables) -> None:
        """Per stacked row (as ``ref``): the legs whose soles the offset estimate reads at the
        first sample (flat there) and afterwards (single support, from the settle sample on),
        and the reference's pitch of each sole."""
        phases = (tables.ds, tables.ss)
        flat = np.concatenate([ph.flat[:, ::-1] if parity else ph.flat
                               for parity in (0, 1) for ph in phases])
        after = np.concatenate([np.arange(ph.rows) >= (tables.settle if p else ph.rows)
                                for _ in (0, 1) for p, ph in enumerate(phases)])
        self._read_first = [tuple(leg for leg in (1, 2) if f[leg - 1]) for f in flat]
        self._read_after = [tuple(leg for leg in (1, 2) if f[leg - 1] and a)
                            for f, a in zip(flat, after, strict=True)]
        self._ref_pitch = np.stack([_sole_pitch(self.ref.T, leg) for leg in (1, 2)],
                                   axis=1).tolist()
        # The reference's closure on the double support's rows (the closure is read there only).
        self._ref_closure = {}
        if tables.legs is not None:
            for parity in (0, 1):
                start = self.base[(parity, 0)]
                for row in range(start, self.last[(parity, 0)] + 1):
                    self._ref_closure[row] = tables.legs.closure(self.ref[row])

    # --- the clock ----------------------------------------------------------------------------
    def _row(self, step: int, phase: int, i: int) -> int:
        key = (step % 2, phase)
        return min(self.base[key] + i, self.last[key])

    def _start_phase(self, k: int, start: int, *, phase: int, step: int, anchor: float) -> None:
        """The phase ``phase`` of ``step`` starts at sample ``start`` (<= k): samples start ... k-1
        are re-dated to it."""
        self._phase, self._step, self._k0, self._anchor = phase, step, start, anchor
        for j in range(start, k):
            self._record(j, j - start)
        if phase == 0:
            self.step_start.append(start)
        else:
            self.ss_start.append(start)

    def _record(self, j: int, i: int) -> None:
        """Sample ``j`` as the current phase's sample ``i``."""
        self.row[j] = self._row(self._step, self._phase, i)
        self.anchor[j] = self._anchor
        self.step[j], self.in_ds[j], self.index[j] = self._step, self._phase == 0, i

    def _advance(self, k: int, events: np.ndarray) -> None:
        """Phase changes due at sample k, from the event signals of sample k - D."""
        t = self.t
        measured = k - self.delay          # the sample the signals are of
        i_now = k - self._k0
        i_seen = measured - self._k0
        planned = self.planned[self._phase]
        stance = stance_leg_of(self._step)
        late = i_now >= planned + t.late
        if self._phase == 0:  # double support
            if t.gait == 1 or t.clock == "plan":
                if i_now >= planned:
                    self._start_phase(k, k, phase=1, step=self._step, anchor=self._anchor)
                return
            seen = i_seen >= t.guard * planned and events[_TOE[stance]] <= t.forefoot_height
            if seen or late:
                self._start_phase(k, measured if seen else k, phase=1, step=self._step,
                                  anchor=self._anchor)
            return
        if t.clock == "plan":
            if i_now >= planned:
                self._new_step(k, k, self._anchor + t.step_length)
            return
        swing = 3 - stance
        seen = i_seen >= t.guard * planned and events[_LOAD[swing]] > t.touchdown_load
        if seen:
            onset = self._onset(measured, _LOAD[swing])
            self._new_step(k, onset, float(self.events[max(onset, 0), _SOLE_X[swing]]))
        elif late:
            self._new_step(k, k, self._anchor + t.step_length)

    def _onset(self, measured: int, column: int) -> int:
        """The sample the load in ``column`` began to rise at, looking back from ``measured``
        (``TOUCHDOWN_ONSET_FRACTION``), within the current phase."""
        j = measured
        while j > self._k0 and self.events[j - 1, column] >= self.t.touchdown_onset:
            j -= 1
        return j

    def _new_step(self, k: int, start: int, anchor: float) -> None:
        self._start_phase(k, start, phase=0, step=self._step + 1, anchor=anchor)
        if self._step == self.steps and self.finished is None:
            self.finished = start

    # --- the law ------------------------------------------------------------------------------
    def begin(self, events: np.ndarray) -> None:
        """Start step 0's double support at sample 0, its anchor the stance sole's x in
        ``events`` (the first measurement's signals)."""
        self._anchor = float(events[_SOLE_X[1]])
        self._step, self._phase, self._k0 = 0, 0, 0

    def control(self, k: int, state: np.ndarray, events: np.ndarray) -> np.ndarray:
        """u_k (6,) from the measurement of sample k - D: ``state`` (18,) and ``events`` (6,)."""
        self.events[max(k - self.delay, 0)] = events
        if self.finished is None:
            self._advance(k, events)
        self._record(k, k - self._k0)
        row = self.row.item(k)
        if self.estimates:
            state = self._correct(k, state, events)
        # In place, into preallocated rows: a replay makes no arrays per sample.
        ff = np.multiply(self.ff[row], self.scale, out=self.feedforward[k])
        u, fb = self.sent[k], self._fb  # u clamped in place: np.clip's overhead is twice these calls'
        if self.predicts:
            # x_hat = r(k) + d, so r(k) - x_hat = -d.
            mujoco.mju_mulMatVec(fb, self.gain[row], self._predict(k, state))
            np.subtract(ff, fb, out=u)
        else:
            err = np.subtract(self.ref[row], state, out=self._err)
            err[0] += self.anchor.item(k)
            mujoco.mju_mulMatVec(fb, self.gain[row], err)
            np.add(ff, fb, out=u)
        np.minimum(np.maximum(u, self.low, out=u), self.high, out=u)
        return u

    @property
    def offset_estimate(self) -> np.ndarray:
        """(2,) rad: each leg's encoder-offset sum as its flat sole reads it (0 before any read)."""
        return np.array([total / max(n, 1) for total, n in zip(self._pitch_sum, self._pitch_count,
                                                               strict=True)])

    @property
    def joint_offset_estimate(self) -> np.ndarray:
        """(6,) rad: the offsets the law corrects [hip1, knee1, ankle1, hip2, knee2, ankle2] by."""
        return self._correction[_JOINTS].copy()

    def _correct(self, k: int, state: np.ndarray, events: np.ndarray) -> np.ndarray:
        """``state`` (the measurement of sample m = k - D) with its leg angles corrected by the
        offset estimate, after adding m's readings to it (the module docstring)."""
        m = k - self.delay
        changed = False
        if k == 0:
            row = self.row.item(0)
            for leg in self._read_first[row]:
                changed |= self._read_sole(leg, state, row)
        elif m > 0:  # each measurement is read once
            row = self.row.item(m)
            for leg in self._read_after[row]:
                if events.item(_LOAD[leg]) > self._touchdown_load:
                    changed |= self._read_sole(leg, state, row)
            if self._legs is not None and (self._closure_readings is not None or self.in_ds.item(m)):
                changed |= self._read_closure(m, row, state, events)
        if changed:
            self._update_correction()
        return np.subtract(state, self._correction, out=self._corrected)

    def _read_sole(self, leg: int, state: np.ndarray, row: int) -> bool:
        """Add sole ``leg``'s measured pitch less the reference's (row ``row``) to its reading;
        a leg's first reading adds its row to the information. True: the estimate changed."""
        i = leg - 1
        self._pitch_sum[i] += float(_sole_pitch(state, leg)) - self._ref_pitch[row][i]
        self._pitch_count[i] += 1
        if self._pitch_count[i] == 1:
            block = slice(3 * i, 3 * i + 3)
            self._information[block, block] += SOLE_PITCH_NOISE ** -2
            self._refactor()
        return True

    def _read_closure(self, m: int, row: int, state: np.ndarray, events: np.ndarray) -> bool:
        """Gather measurement m's closure in double support; at the first measurement of the
        single support after it, add the double support's mean reading to the information.
        Whether the estimate changed."""
        if self.in_ds.item(m):
            i = self.index.item(m)
            if (self.t.settle <= i < self.planned[0] and events.item(_LOAD[1]) > self._touchdown_load
                    and events.item(_LOAD[2]) > self._touchdown_load):
                if self._closure_readings is None:
                    self._closure_readings = [0.0, np.zeros(STATE_SIZE), 0]
                readings = self._closure_readings
                readings[0] += self._legs.closure(state) - self._ref_closure[row]
                readings[1] += state
                readings[2] += 1
            return False
        if self._closure_readings is None:
            return False
        total, states, n = self._closure_readings
        self._closure_readings = None
        gradient = self._legs.closure_gradient(states / n)
        self._information += np.outer(gradient, gradient) * CLOSURE_NOISE ** -2
        self._closure_information += gradient * (total / n * CLOSURE_NOISE ** -2)
        self.closures_read += 1
        self._refactor()
        return True

    def _refactor(self) -> None:
        """Factor the information, and solve for the closures' part of the mean and each leg's
        sole gain (the mean per radian of that leg's mean sole reading)."""
        np.copyto(self._factor, self._information)
        mujoco.mju_cholFactor(self._factor, 0.0)
        mujoco.mju_cholSolve(self._closure_part, self._factor, self._closure_information)
        for i in (0, 1):
            self._unit[:] = 0.0
            self._unit[3 * i:3 * i + 3] = SOLE_PITCH_NOISE ** -2
            mujoco.mju_cholSolve(self._sole_gain[i], self._factor, self._unit)

    def _update_correction(self) -> None:
        """The posterior mean of the six offsets: information^-1 (closure part + sole part),
        as the closures' part plus each read leg's gain times its mean sole reading."""
        joints = self._joints
        np.copyto(joints, self._closure_part)
        for i in (0, 1):
            if self._pitch_count[i]:
                mujoco.mju_addToScl(joints, self._sole_gain[i], self._pitch_sum[i] / self._pitch_count[i])

    def _predict(self, k: int, state: np.ndarray) -> np.ndarray:
        """d (18,): the state at sample k less r(k), predicted from ``state`` (sample m's)."""
        m = max(k - self.delay, 0)
        d, tmp, du = self._delta, self._tmp, self._du
        np.subtract(state, self.ref[self.row.item(m)], out=d)
        d[0] -= self.anchor.item(m)  # r(m)'s x is its row's plus its anchor
        for j in range(m, k):
            row = self.row.item(j)
            mujoco.mju_mulMatVec(tmp, self.a[row], d)
            mujoco.mju_mulMatVec(d, self.b[row], np.subtract(self.sent[j], self.u_nom[row], out=du))
            d += tmp
        return d


# --- the controller file --------------------------------------------------------------------
CONTROLLER_SCHEMA = "biped-controller/1"
_PHASE_ARRAYS = ("reference", "feedforward", "gain", "a", "b", "u_nominal", "flat")


def save_controller(path: str | Path, tables: ControllerTables, *, delay: float,
                    limits: np.ndarray, weight: float) -> Path:
    """Write ``tables`` as a controller file (``docs/controller.md``): a NumPy ``.npz`` archive
    with one array per phase table and a JSON ``meta`` entry with the rules and thresholds."""
    path = Path(path)
    meta = {
        "schema": CONTROLLER_SCHEMA, "kind": tables.kind, "gait": tables.gait,
        "clock": tables.clock, "period": tables.period, "delay": delay,
        "delay_samples": int(round(delay / tables.period)),
        "torque_limits": [float(v) for v in limits], "weight": weight,
        "late_samples": tables.late, "touchdown_load": tables.touchdown_load,
        "touchdown_onset": tables.touchdown_onset,
        "forefoot_height": tables.forefoot_height, "guard_fraction": tables.guard,
        "step_length": tables.step_length, "settle_samples": tables.settle,
        "legs": tables.legs.as_dict() if tables.legs is not None else None,
        "offset_prior": OFFSET_PRIOR, "sole_pitch_noise": SOLE_PITCH_NOISE,
        "closure_noise": CLOSURE_NOISE,
        "planned_samples": {"ds": tables.ds.planned, "ss": tables.ss.planned},
        "predicts": tables.ds.predicts, "swap_state": SWAP_STATE.tolist(),
        "swap_torque": SWAP_TORQUE.tolist(), "event_signals": list(EVENT_SIGNALS),
        "state": [f"q_{j}" for j in MUJOCO_JOINTS] + [f"v_{j}" for j in MUJOCO_JOINTS],
        "settings": tables.settings,
    }
    arrays = {"meta": np.frombuffer(json.dumps(meta, sort_keys=True).encode(), dtype=np.uint8)}
    for name, ph in (("ds", tables.ds), ("ss", tables.ss)):
        for key in _PHASE_ARRAYS:
            value = getattr(ph, key)
            if value is not None:
                arrays[f"{name}_{key}"] = value
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "wb") as fh:
        np.savez(fh, **arrays)
    return path


def load_controller(path: str | Path) -> tuple[dict, ControllerTables]:
    """The ``meta`` document and tables of a controller file written by ``save_controller``."""
    with np.load(Path(path)) as archive:
        meta = json.loads(bytes(archive["meta"]).decode())
        if meta.get("schema") != CONTROLLER_SCHEMA:
            raise ValueError(f"{path} is not a {CONTROLLER_SCHEMA} file")
        phases = {}
        for name in PHASES:
            values = {key: archive.get(f"{name}_{key}") for key in _PHASE_ARRAYS}
            phases[name] = PhaseTable(planned=int(meta["planned_samples"][name]), **values)
    tables = ControllerTables(
        kind=meta["kind"], gait=int(meta["gait"]), clock=meta["clock"], period=float(meta["period"]),
        ds=phases["ds"], ss=phases["ss"], late=int(meta["late_samples"]),
        touchdown_load=float(meta["touchdown_load"]), touchdown_onset=float(meta["touchdown_onset"]),
        forefoot_height=float(meta["forefoot_height"]), guard=float(meta["guard_fraction"]),
        step_length=float(meta["step_length"]), settle=int(meta["settle_samples"]),
        legs=LegGeometry.from_dict(meta.get("legs")), settings=meta["settings"])
    return meta, tables


__all__ = ["CLOCKS", "CLOSURE_NOISE", "CONTROLLER_SCHEMA", "ControllerTables", "EVENT_GUARD_FRACTION",
           "FLAT_SETTLE", "FOREFOOT_TOE_HEIGHT", "LATE_LIMIT", "LegGeometry", "OFFSET_JOINTS", "OFFSET_PRIOR", "PHASES",
           "SOLE_PITCH_NOISE", "PhaseTable", "SWAP_STATE",
           "SWAP_TORQUE", "TOUCHDOWN_LOAD_FRACTION", "TOUCHDOWN_ONSET_FRACTION", "WalkingController", "check_clock",
           "load_controller", "save_controller", "stance_leg_of"]
