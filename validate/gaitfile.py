"""Reading a gait file (docs/conventions.md, "The gait file") into a ``GaitPlan``, strictly.

The validator learns everything about the plan from this file (and the MuJoCo model): the step's
timing, the sampled motion and torques, the planned contact state of each foot and the impacts.
Any document that is not a well-formed ``biped-gait/1`` file raises ``GaitFileError`` with a
one-line message naming the problem; a well-formed file marked ``"feasible": false`` raises
``InfeasibleGaitError`` (a subclass) unless the caller asks for it anyway.

Sample layout (one step, starting just after the landing impact)::

    t        (n,)      s, non-decreasing, t[0] = 0, t[-1] = step_time
    phase    (n,)      "ds" for t in [0, t_ds], then "ss" for t in [t_ds, step_time];
                       the boundary time t_ds appears twice (last DS, first SS sample)
    q, dq, ddq (n, 9)  paper order [qf1, qf2, q1, q2, q3, q4, q5, x, y], absolute angles
    torque   (n, 6)    [ankle1, knee1, hip1, hip2, knee2, ankle2], N*m
    grf1, grf2 (n, 3)  [r_x, r_y, M about the sole point]
    contact1, contact2 (n,)  "flat" | "heel" | "toe" | "none"
"""

from __future__ import annotations

import gzip
import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from gaitspec import SCHEMA
from gaitspec.atomic import read_json

from .controller import CLOCKS
from .coordinates import ACTUATED_JOINTS, PAPER_COORDINATES

GAITS = (1, 2)
CONTACT_KINDS = ("flat", "heel", "toe", "none")
IMPACT_KINDS = ("flat", "heel", "forefoot")
#: The impacts each gait's step must contain, in time order (the paper's two walking motions).
EXPECTED_IMPACTS = {1: ("flat",), 2: ("forefoot", "heel")}
MAX_SAMPLE_SPACING = 0.005 + 1e-9  # s: docs/conventions.md's bound for a faithful interpolation
TIME_TOLERANCE = 1e-9              # s: float round-off allowed between the keys and the samples
REQUIRED_KEYS = ("schema", "gait", "speed", "feasible", "step_length", "step_time", "t_ss", "t_ds",
                 "robot", "coordinates", "joints", "samples", "impacts")
SAMPLE_KEYS = ("t", "phase", "q", "dq", "ddq", "torque", "grf1", "grf2", "contact1", "contact2")


class GaitFileError(ValueError):
    """The gait file is missing, unreadable, not JSON, or not a well-formed biped-gait/1 file."""


class InfeasibleGaitError(GaitFileError):
    """The gait file is well formed but marked ``"feasible": false``."""


@dataclass(frozen=True)
class Impact:
    """One planned impact, in the step's labels (before any relabelling)."""

    t: float                 # s from the start of the step
    kind: str                # "flat" | "heel" | "forefoot"
    dq_minus: np.ndarray     # (9,) absolute rates just before
    dq_plus: np.ndarray      # (9,) absolute rates just after
    impulse1: np.ndarray     # (3,) [p_x, p_y, angular] on foot 1, N*s
    impulse2: np.ndarray     # (3,) on foot 2, N*s


@dataclass(frozen=True)
class GaitPlan:
    """One optimised step, as read from a gait file. Arrays are read-only; shapes as above."""

    path: str
    gait: int
    speed: float
    feasible: bool
    step_length: float
    step_time: float
    t_ds: float
    t_ss: float
    t: np.ndarray            # (n,)
    phase: tuple[str, ...]   # (n,)
    q: np.ndarray            # (n, 9)
    dq: np.ndarray           # (n, 9)
    ddq: np.ndarray          # (n, 9)
    torque: np.ndarray       # (n, 6)
    grf1: np.ndarray         # (n, 3)
    grf2: np.ndarray         # (n, 3)
    contact1: tuple[str, ...]
    contact2: tuple[str, ...]
    impacts: tuple[Impact, ...]
    robot: dict
    #: The replay controller's clock the design loop validated the gait on (the file's
    #: ``design.clock``), None if the file has no design entry.
    controller_clock: str | None = None

    @property
    def n_samples(self) -> int:
        return int(self.t.shape[0])

    @property
    def ds_slice(self) -> slice:
        """The DS samples (t in [0, t_ds])."""
        return slice(0, self.phase.index("ss"))

    @property
    def ss_slice(self) -> slice:
        """The SS samples (t in [t_ds, step_time])."""
        return slice(self.phase.index("ss"), self.n_samples)

    def torque_limits(self) -> np.ndarray:
        """(6,) Table IV torque limits in the joint order, from the file's robot block, N*m."""
        lim = self.robot["limits"]
        per = {"ankle": lim["ankle_torque"], "knee": lim["knee_torque"], "hip": lim["hip_torque"]}
        return np.array([float(per[name[:-1]]) for name in ACTUATED_JOINTS])


def _fail(path, message: str):
    raise GaitFileError(f"gait file {path}: {message}")


def _number(doc: dict, key: str, path, *, positive: bool = True) -> float:
    value = doc[key]
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        _fail(path, f"'{key}' must be a finite number, got {value!r}")
    if positive and value <= 0:
        _fail(path, f"'{key}' must be positive, got {value!r}")
    return float(value)


def _array(samples: dict, key: str, n: int, width: int | None, path) -> np.ndarray:
    raw = samples[key]
    expected = f"{n} numbers" if width is None else f"{n} rows of {width} numbers"
    if not isinstance(raw, list) or len(raw) != n:
        _fail(path, f"samples.{key} must be a list of {expected}")
    if width is not None:
        bad = [i for i, row in enumerate(raw) if not isinstance(row, list) or len(row) != width]
        if bad:
            _fail(path, f"samples.{key}[{bad[0]}] must be a list of {width} numbers")
    try:
        arr = np.array(raw, dtype=float)
    except (TypeError, ValueError):
        _fail(path, f"samples.{key} is not numeric")
    shape = (n,) if width is None else (n, width)
    if arr.shape != shape:
        _fail(path, f"samples.{key} has shape {arr.shape}, expected {shape}")
    if not np.all(np.isfinite(arr)):
        _fail(path, f"samples.{key} contains NaN or infinite values")
    arr.setflags(write=False)
    return arr


def _labels(samples: dict, key: str, n: int, allowed, path) -> tuple[str, ...]:
    values = samples[key]
    if not isinstance(values, list) or len(values) != n:
        _fail(path, f"samples.{key} must be a list of {n} labels")
    bad = sorted({str(v) for v in values if v not in allowed})
    if bad:
        _fail(path, f"samples.{key} has unknown labels {bad}, allowed {list(allowed)}")
    return tuple(values)


def _vector(obj: dict, key: str, width: int, path, where: str) -> np.ndarray:
    try:
        arr = np.array(obj[key], dtype=float)
    except (KeyError, TypeError, ValueError):
        _fail(path, f"{where}.{key} is missing or not numeric")
    if arr.shape != (width,) or not np.all(np.isfinite(arr)):
        _fail(path, f"{where}.{key} must be {width} finite numbers")
    arr.setflags(write=False)
    return arr


def _impacts(doc: dict, gait: int, step_time: float, t_ds: float, path) -> tuple[Impact, ...]:
    raw = doc["impacts"]
    if not isinstance(raw, list):
        _fail(path, "'impacts' must be a list")
    impacts = []
    for i, item in enumerate(raw):
        where = f"impacts[{i}]"
        if not isinstance(item, dict) or item.get("kind") not in IMPACT_KINDS:
            _fail(path, f"{where}.kind must be one of {list(IMPACT_KINDS)}")
        t = item.get("t")
        if isinstance(t, bool) or not isinstance(t, (int, float)) or not math.isfinite(t):
            _fail(path, f"{where}.t must be a finite number")
        impacts.append(Impact(t=float(t), kind=item["kind"],
                              dq_minus=_vector(item, "dq_minus", 9, path, where),
                              dq_plus=_vector(item, "dq_plus", 9, path, where),
                              impulse1=_vector(item, "impulse1", 3, path, where),
                              impulse2=_vector(item, "impulse2", 3, path, where)))
    kinds = tuple(imp.kind for imp in impacts)
    if kinds != EXPECTED_IMPACTS[gait]:
        _fail(path, f"gait {gait} must have impacts {list(EXPECTED_IMPACTS[gait])}, got {list(kinds)}")
    expected_t = {"flat": step_time, "heel": step_time, "forefoot": t_ds}
    for imp in impacts:
        if abs(imp.t - expected_t[imp.kind]) > TIME_TOLERANCE:
            _fail(path, f"the {imp.kind} impact is at t = {imp.t:.6f} s, expected "
                  f"{expected_t[imp.kind]:.6f} s")
    return tuple(impacts)


def parse_gait_document(doc, path: str = "<document>", *, allow_infeasible: bool = False) -> GaitPlan:
    """A ``GaitPlan`` from a decoded JSON document; raises ``GaitFileError`` (one line)."""
    gait = _check_header(doc, path)
    speed, step_length, step_time, t_ds, t_ss = _step_timing(doc, path)
    robot = _robot_limits(doc, path)
    t, arrays, phase, contact1, contact2 = _samples(doc, path)
    k = _check_sample_times(t, phase, step_time, t_ds, path)
    _check_contacts(contact1, contact2, k, path)
    impacts = _impacts(doc, gait, step_time, t_ds, path)
    controller_clock = _controller_clock(doc, path)
    if not doc["feasible"] and not allow_infeasible:
        raise InfeasibleGaitError(f"gait file {path} is marked infeasible (\"feasible\": false): "
                                  "the optimiser found no gait meeting every constraint")
    return GaitPlan(path=str(path), gait=int(gait), speed=speed, feasible=doc["feasible"],
                    step_length=step_length, step_time=step_time, t_ds=t_ds, t_ss=t_ss, t=t,
                    phase=phase, contact1=contact1, contact2=contact2, impacts=impacts,
                    robot=robot, controller_clock=controller_clock, **arrays)


def _check_header(doc, path) -> int:
    """The document's gait, once its schema, keys, verdict, coordinates and joints are checked."""
    if not isinstance(doc, dict):
        _fail(path, "the document is not a JSON object")
    if doc.get("schema") != SCHEMA:
        _fail(path, f"schema is {doc.get('schema')!r}, expected {SCHEMA!r}")
    missing = [k for k in REQUIRED_KEYS if k not in doc]
    if missing:
        _fail(path, f"missing keys {missing}")
    gait = doc["gait"]
    if gait not in GAITS or isinstance(gait, bool):
        _fail(path, f"'gait' must be 1 or 2, got {gait!r}")
    if not isinstance(doc["feasible"], bool):
        _fail(path, f"'feasible' must be true or false, got {doc['feasible']!r}")
    if tuple(doc["coordinates"]) != PAPER_COORDINATES:
        _fail(path, f"coordinates are {doc['coordinates']}, expected {list(PAPER_COORDINATES)}")
    if tuple(doc["joints"]) != ACTUATED_JOINTS:
        _fail(path, f"joints are {doc['joints']}, expected {list(ACTUATED_JOINTS)}")
    return gait


def _step_timing(doc: dict, path) -> tuple[float, float, float, float, float]:
    """(speed, step_length, step_time, t_ds, t_ss), each positive and consistent with the others."""
    speed, step_length, step_time, t_ds, t_ss = (
        _number(doc, k, path) for k in ("speed", "step_length", "step_time", "t_ds", "t_ss"))
    if abs(t_ds + t_ss - step_time) > 1e-6 * step_time:
        _fail(path, f"t_ds + t_ss = {t_ds + t_ss:.6f} s differs from step_time {step_time:.6f} s")
    if abs(step_length / step_time - speed) > 1e-6 * speed:
        _fail(path, f"step_length / step_time = {step_length / step_time:.6f} m/s differs from "
              f"speed {speed:.6f} m/s")
    return speed, step_length, step_time, t_ds, t_ss


def _robot_limits(doc: dict, path) -> dict:
    """The document's robot block, once it holds Table IV's torque limits."""
    robot = doc["robot"]
    if not isinstance(robot, dict) or not isinstance(robot.get("limits"), dict) or not all(
            isinstance(robot["limits"].get(f"{j}_torque"), (int, float))
            for j in ("hip", "knee", "ankle")):
        _fail(path, "'robot' must hold the Table IV limits (hip/knee/ankle_torque)")
    return robot


def _samples(doc: dict, path):
    """(t, {q, dq, ddq, torque, grf1, grf2}, phase, contact1, contact2), each of one length."""
    samples = doc["samples"]
    if not isinstance(samples, dict):
        _fail(path, "'samples' is not an object")
    missing = [k for k in SAMPLE_KEYS if k not in samples]
    if missing:
        _fail(path, f"samples lack {missing}")
    if not isinstance(samples["t"], list) or len(samples["t"]) < 4:
        _fail(path, "samples.t must be a list of at least 4 times")
    n = len(samples["t"])
    t = _array(samples, "t", n, None, path)
    arrays = {k: _array(samples, k, n, 9, path) for k in ("q", "dq", "ddq")}
    arrays["torque"] = _array(samples, "torque", n, 6, path)
    for k in ("grf1", "grf2"):
        arrays[k] = _array(samples, k, n, 3, path)
    phase = _labels(samples, "phase", n, ("ds", "ss"), path)
    contact1 = _labels(samples, "contact1", n, CONTACT_KINDS, path)
    contact2 = _labels(samples, "contact2", n, CONTACT_KINDS, path)
    return t, arrays, phase, contact1, contact2


def _check_sample_times(t: np.ndarray, phase: tuple[str, ...], step_time: float, t_ds: float,
                        path) -> int:
    """The index of the first SS sample, once the samples are one DS block then one SS block,
    sharing the boundary time t_ds, at most ``MAX_SAMPLE_SPACING`` apart."""
    if np.any(np.diff(t) < 0):
        _fail(path, "samples.t is not non-decreasing")
    if np.max(np.diff(t)) > MAX_SAMPLE_SPACING:
        _fail(path, f"samples are up to {np.max(np.diff(t)) * 1e3:.2f} ms apart (at most 5 ms)")
    if abs(t[0]) > TIME_TOLERANCE or abs(t[-1] - step_time) > 1e-6 * step_time:
        _fail(path, f"samples.t spans [{t[0]:.6f}, {t[-1]:.6f}] s, expected [0, {step_time:.6f}]")
    if "ss" not in phase or "ds" not in phase:
        _fail(path, "samples.phase must contain a DS and an SS block")
    k = phase.index("ss")
    if any(p != "ds" for p in phase[:k]) or any(p != "ss" for p in phase[k:]):
        _fail(path, "samples.phase must be one DS block followed by one SS block")
    if abs(t[k - 1] - t_ds) > 1e-6 * step_time or abs(t[k] - t_ds) > 1e-6 * step_time:
        _fail(path, f"the DS/SS boundary in samples.t ({t[k - 1]:.6f}/{t[k]:.6f} s) is not "
              f"t_ds = {t_ds:.6f} s")
    if np.any(np.diff(t[:k]) <= 0) or np.any(np.diff(t[k:]) <= 0):
        _fail(path, "samples.t repeats a time inside a phase")
    return k


def _check_contacts(contact1: tuple[str, ...], contact2: tuple[str, ...], k: int, path) -> None:
    """Both feet on the ground in double support (samples before ``k``), only foot 1 after."""
    for i, c in enumerate((contact1, contact2), start=1):
        if "none" in c[:k]:
            _fail(path, f"samples.contact{i} says 'none' during double support")
    if any(c == "none" for c in contact1[k:]) or any(c != "none" for c in contact2[k:]):
        _fail(path, "in single support foot 1 must be on the ground and foot 2 in the air")


def _controller_clock(doc: dict, path) -> str | None:
    """The clock the design loop validated the gait on (``design.clock``), None without one."""
    design = doc.get("design")
    if not (isinstance(design, dict) and "clock" in design):
        return None
    if design["clock"] not in CLOCKS:
        _fail(path, f"design.clock must be one of {', '.join(CLOCKS)}, got {design['clock']!r}")
    return design["clock"]


def load_gait_file(path: str | Path, *, allow_infeasible: bool = False) -> GaitPlan:
    """Read and check a gait file; raises ``GaitFileError`` with a one-line message."""
    path = Path(path)
    if not path.is_file():
        raise GaitFileError(f"gait file not found: {path}")
    try:
        doc = read_json(path)
    except (UnicodeDecodeError, EOFError, gzip.BadGzipFile):
        raise GaitFileError(f"gait file {path} is not text") from None
    except json.JSONDecodeError as exc:
        raise GaitFileError(f"gait file {path} is not valid JSON: {exc.msg} at line {exc.lineno} "
                            f"column {exc.colno}") from None
    except OSError as exc:
        raise GaitFileError(f"gait file {path} cannot be read: {exc.strerror}") from None
    return parse_gait_document(doc, str(path), allow_infeasible=allow_infeasible)
