"""One validation run: replay the plan, judge it, optionally record it. The API entry point.

    from validate.gaitfile import load_gait_file
    from validate.pipeline import validate_plan
    from validate.replay import ReplayOptions

    outcome = validate_plan(load_gait_file("gait1_v0.500.json"), ReplayOptions(steps=6))
    outcome.validation.status        # CheckStatus.PASS / FAIL
    outcome.validation.checks        # tuple of CheckResult
    validate_plan(plan, ensemble=8)  # + robustness: 8 robots with model errors
    outcome.ensemble                 # their Validations (pass fraction: ensemble_pass_fraction)
    ensemble_by_family(plan, ensemble=8)  # the same robots, one family of errors at a time
    judge_robots(plan, options, errors)   # (error, Validation) of any robots, no nominal replay
    contact_sensitivity(plan)        # the verdict under each of replay.CONTACT_VARIANTS
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace
from pathlib import Path

from .checks import CheckStatus, Validation, pass_fraction, robustness_check, stay_up_fraction, stays_up, validate_trace
from .gaitfile import GaitPlan
from .model_errors import ENSEMBLE_SEED, ERROR_FAMILIES, ModelError, one_family, sample_model_errors
from .mujoco_model import CONTACT_VARIANTS
from .replay import ReplayOptions, SimTrace, replay, replay_batch

#: Processes for the robustness ensemble and the radii: the machine's two cores.
ENSEMBLE_WORKERS = 2
#: The ensemble a verdict of ``validate range`` asks for (``checks.ensemble_requirement``).
ENSEMBLE_SIZE = 16


@dataclass(frozen=True)
class Outcome:
    """A replay, its checks and the wall times of each stage (s)."""

    trace: SimTrace
    validation: Validation
    replay_time: float
    check_time: float
    record_time: float
    #: The robustness ensemble: each robot with model errors and the verdict of its replay.
    ensemble: tuple[tuple[ModelError, Validation], ...] = ()

    @property
    def ensemble_pass_fraction(self) -> float | None:
        """Fraction of the ensemble's robots whose replay passes every check (None: no ensemble)."""
        return pass_fraction(v for _, v in self.ensemble)

    @property
    def ensemble_stay_up_fraction(self) -> float | None:
        """Fraction of the ensemble's robots that stay up (None: no ensemble)."""
        return stay_up_fraction(v for _, v in self.ensemble)

    @property
    def wall_time(self) -> float:
        return self.replay_time + self.check_time + self.record_time


def judge_robots(plan: GaitPlan, options: ReplayOptions, errors, *,
                 workers: int = ENSEMBLE_WORKERS) -> tuple[tuple[ModelError, Validation], ...]:
    """``plan`` replayed on one robot per ``ModelError`` of ``errors`` (on ``workers``
    processes), each judged with every check: (error, validation) pairs, in order."""
    errors = list(errors)
    traces = replay_batch(plan, options, errors, workers=workers)
    return tuple((e, validate_trace(plan, tr)) for e, tr in zip(errors, traces, strict=True))


def validate_plan(plan: GaitPlan, options: ReplayOptions = ReplayOptions(), *,
                  rrd: str | Path | None = None, spawn: bool = False, ensemble: int = 0,
                  workers: int = ENSEMBLE_WORKERS, ensemble_if_up: bool = False,
                  ensemble_seed: int = ENSEMBLE_SEED) -> Outcome:
    """Replay ``plan`` with ``options``, run every check, and record to ``rrd`` / a viewer.

    ``ensemble`` > 0 replays the plan on that many robots with model errors
    (``model_errors.sample_model_errors``), judges each with every check, and adds the
    robustness check (``checks.robustness_check``: enough of them stay up and pass), on
    ``workers`` processes; with ``ensemble_if_up``, only when the nominal replay stays up
    (``checks.stays_up``; the outcome's ``ensemble`` is empty otherwise). ``ensemble_seed``: the
    robots' draw (the judge's by default).
    """
    t0 = time.perf_counter()
    trace = replay(plan, options)
    t1 = time.perf_counter()
    validation = validate_trace(plan, trace)
    members: tuple[tuple[ModelError, Validation], ...] = ()
    if ensemble > 0 and (not ensemble_if_up or stays_up(validation)):
        members = judge_robots(plan, options, sample_model_errors(ensemble, seed=ensemble_seed),
                               workers=workers)
        row = robustness_check(members)
        validation = replace(validation, checks=validation.checks + (row,))
    t2 = time.perf_counter()
    if rrd is not None or spawn:
        from .recording import record  # Rerun is imported only when a recording is wanted

        record(plan, trace, validation, rrd=rrd, spawn=spawn)
    t3 = time.perf_counter()
    return Outcome(trace=trace, validation=validation, replay_time=t1 - t0, check_time=t2 - t1,
                   record_time=t3 - t2, ensemble=members)


@dataclass(frozen=True)
class FamilyRow:
    """The ensemble's ``robots`` with the errors of one ``family`` alone
    (``model_errors.one_family``): how many stay up and how many pass every check."""

    family: str
    robots: int
    stay_up: int
    passed: int

    @property
    def stay_up_fraction(self) -> float:
        return self.stay_up / self.robots

    @property
    def pass_fraction(self) -> float:
        return self.passed / self.robots


def ensemble_by_family(plan: GaitPlan, options: ReplayOptions = ReplayOptions(), *,
                       ensemble: int) -> tuple[FamilyRow, ...]:
    """Which model errors the plan is sensitive to: the ``ensemble`` robots of
    ``validate_plan``'s robustness ensemble (same seed), replayed once per error family with that
    family's errors alone. One row per ``model_errors.ERROR_FAMILIES`` entry, in its order."""
    if ensemble <= 0:
        raise ValueError(f"ensemble size must be positive, got {ensemble}")
    errors = sample_model_errors(ensemble)
    rows = []
    for family in ERROR_FAMILIES:
        validations = [v for _, v in judge_robots(plan, options, [one_family(e, family) for e in errors])]
        rows.append(FamilyRow(family=family, robots=len(validations),
                              stay_up=sum(map(stays_up, validations)),
                              passed=sum(v.status is CheckStatus.PASS for v in validations)))
    return tuple(rows)


@dataclass(frozen=True)
class SensitivityRow:
    """The verdict of one contact variant: ``validation`` of the same plan and options."""

    variant: str
    reason: str
    validation: Validation


def contact_sensitivity(plan: GaitPlan, options: ReplayOptions = ReplayOptions()
                        ) -> tuple[SensitivityRow, ...]:
    """Judge ``plan`` again under every ``CONTACT_VARIANTS`` entry (``options.contact`` ignored).

    A check whose result differs between rows depends on the soft-contact model's free choices;
    one that fails in every row does not.
    """
    rows = []
    for variant in CONTACT_VARIANTS:
        trace = replay(plan, replace(options, contact=variant.name))
        rows.append(SensitivityRow(variant=variant.name, reason=variant.reason,
                                   validation=validate_trace(plan, trace)))
    return tuple(rows)
