"""How far a robot may differ from the model before a plan fails on it: one radius per family.

For each family of model error (``RADIUS_FAMILIES``) a size s gives a set of robots:

- ``delay``: the servo's measurement delay, s samples of 1 ms (the radius in ms);
- ``offsets``: encoder offsets s d (rad; the radius in mrad), d one of ``DIRECTIONS`` seeded
  directions in [-1, 1]^6 whose largest entry is 1, so that s is the largest joint's offset;
- ``masses``: each body's mass and inertia scaled by 1 + s d (the radius in %), d in [-1, 1]^7;
- ``torque gains``: each motor's torque gain 1 + s d (%), d in [-1, 1]^6;
- ``friction``: the floor's and soles' friction coefficient s itself (the radius is the lowest
  friction at which the plan passes).

A size passes when every robot of that size passes every check. The radius is found by
bisection between a passing size (the model itself) and a failing one, to ``RESOLUTION``; if
the plan passes at ``SEARCH_LIMIT``, the radius is reported as at least that. Bisection
assumes that a plan that passes at a size passes at every smaller one: it reports the first
boundary it meets. The directions are drawn from ``numpy.random.default_rng((RADIUS_SEED, f,
j))`` for family f and direction j, so the radii are reproducible bit for bit. A replay is a
deterministic function of its robot, so each robot is replayed once however many directions
name it (at size zero every direction's robot is the model itself), and, when the families run
in one process, however many families do.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from .checks import CheckStatus, validate_trace
from .gaitfile import GaitPlan
from .model_errors import NOMINAL, ROBOT_BODIES, ModelError
from .replay import ReplayOptions, controller_for, replay
from .servo import SERVO_PERIOD

RADIUS_FAMILIES = ("delay", "offsets", "masses", "torque gains", "friction")
#: Seeded directions per size: a plan must survive each (four corners of an error's space).
DIRECTIONS = 4
RADIUS_SEED = 31415
#: The largest size searched, per family (beyond the ranges a robot is built to).
SEARCH_LIMIT = {"delay": 16, "offsets": 0.04, "masses": 0.4, "torque gains": 0.4, "friction": 0.05}
#: Bisection stops within this of the boundary (the delay moves in whole samples).
RESOLUTION = {"delay": 1, "offsets": 0.0005, "masses": 0.005, "torque gains": 0.005,
              "friction": 0.01}
#: How each family's radius is shown: (unit, scale from the size).
UNITS = {"delay": ("ms", SERVO_PERIOD * 1e3), "offsets": ("mrad", 1e3), "masses": ("%", 100.0),
         "torque gains": ("%", 100.0), "friction": ("", 1.0)}


@dataclass(frozen=True)
class Radius:
    """One family's radius: ``size`` in the family's units (``UNITS``), None if the model
    itself fails; ``at_least``: the plan passed at the search limit; ``evaluated``: the sizes
    tried, in order, with their verdicts."""

    family: str
    size: float | None
    unit: str
    at_least: bool
    evaluated: tuple[tuple[float, bool], ...]

    def describe(self) -> str:
        if self.size is None:
            return f"{self.family}: fails on the model itself"
        bound = ">= " if self.at_least else ""
        if self.family == "friction":
            return f"friction: passes down to {bound.replace('>=', '<=')}{self.size:.2f}"
        return f"{self.family}: {bound}{self.size:g} {self.unit}"


def _directions(family: str, width: int) -> list[np.ndarray]:
    index = RADIUS_FAMILIES.index(family)
    out = []
    for j in range(DIRECTIONS):
        d = np.random.default_rng((RADIUS_SEED, index, j)).uniform(-1.0, 1.0, width)
        out.append(d / np.max(np.abs(d)))
    return out


def robots(family: str, size: float) -> list[ModelError]:
    """The robots of ``family`` at ``size`` (the module docstring)."""
    if family == "delay":
        return [dataclasses.replace(NOMINAL, delay=int(size) * SERVO_PERIOD)]
    if family == "friction":
        return [dataclasses.replace(NOMINAL, friction=float(size))]
    if family == "offsets":
        return [dataclasses.replace(NOMINAL, joint_offset=tuple(size * d)) for d in _directions(family, 6)]
    if family == "masses":
        return [dataclasses.replace(NOMINAL, mass_scale=tuple(1 + size * d))
                for d in _directions(family, len(ROBOT_BODIES))]
    if family == "torque gains":
        return [dataclasses.replace(NOMINAL, torque_gain=tuple(1 + size * d)) for d in _directions(family, 6)]
    raise ValueError(f"unknown family {family!r}: one of {', '.join(RADIUS_FAMILIES)}")


def _passes(plan: GaitPlan, options: ReplayOptions, family: str, size: float,
            known: dict[ModelError, bool]) -> bool:
    """Whether every robot of ``family`` at ``size`` passes every check; ``known``: the verdicts
    of robots already replayed (a replay is a deterministic function of its robot, and a size of
    zero makes every direction's robot the model itself)."""
    for error in dict.fromkeys(robots(family, size)):
        if error not in known:
            known[error] = validate_trace(plan, replay(plan, options, error=error)).status \
                is CheckStatus.PASS
        if not known[error]:
            return False
    return True


def family_radius(plan: GaitPlan, options: ReplayOptions, family: str, *,
                  known: dict[ModelError, bool] | None = None) -> Radius:
    """The radius of ``family`` for ``plan`` replayed with ``options``; ``known``: verdicts of
    robots already replayed with them, added to as robots are replayed."""
    known = {} if known is None else known
    unit, scale = UNITS[family]
    friction = family == "friction"
    # Sizes run from the model (0, or the model's friction) towards the limit.
    model_size = _model_friction(options) if friction else 0.0
    limit, step = SEARCH_LIMIT[family], RESOLUTION[family]
    evaluated = []

    def ok(size):
        verdict = _passes(plan, options, family, size, known)
        evaluated.append((size * scale, verdict))
        return verdict

    if not ok(model_size):
        return Radius(family, None, unit, False, tuple(evaluated))
    if ok(limit):
        return Radius(family, limit * scale, unit, True, tuple(evaluated))
    good, bad = model_size, limit
    while abs(bad - good) > step + 1e-12:
        middle = (good + bad) / 2
        if family == "delay":
            middle = math.floor(middle)
        if ok(middle):
            good = middle
        else:
            bad = middle
    return Radius(family, good * scale, unit, False, tuple(evaluated))


def _model_friction(options: ReplayOptions) -> float:
    from .mujoco_model import replay_model

    model = replay_model(model_path=options.model_path, friction=options.friction,
                         contact=options.contact, torque_limits=options.torque_limit_overrides)
    return float(model.geom("floor").friction[0])


def _radius_job(job) -> Radius:
    plan, options, family = job
    return family_radius(plan, options, family)


def radii(plan: GaitPlan, options: ReplayOptions, *, workers: int = 1) -> tuple[Radius, ...]:
    """Every family's radius (``RADIUS_FAMILIES`` order), the families on ``workers``
    processes (the results do not depend on how many)."""
    controller_for(plan, options)  # designed once, before the processes fork
    jobs = [(plan, options, f) for f in RADIUS_FAMILIES]
    if workers <= 1:
        known: dict[ModelError, bool] = {}
        return tuple(family_radius(plan, options, f, known=known) for f in RADIUS_FAMILIES)
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    with ProcessPoolExecutor(max_workers=workers,
                             mp_context=multiprocessing.get_context("fork")) as pool:
        return tuple(pool.map(_radius_job, jobs))


__all__ = ["DIRECTIONS", "RADIUS_FAMILIES", "RADIUS_SEED", "RESOLUTION", "Radius", "SEARCH_LIMIT",
           "UNITS", "family_radius", "radii", "robots"]
