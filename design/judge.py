"""The judge's verdict on a designed gait, as the designer asks for it: one typed call.

``judge(document)`` reads the gait document as the validator reads a gait file
(``validate.gaitfile``) and asks ``validate.pipeline.validate_plan`` for what "validated"
means (``docs/validation.md``): the nominal robot over ``STEPS`` steps with the servo's 1 ms
delay, and ``ENSEMBLE`` seeded robots with model errors (at least 15 in 16 stay up and 12 in 16
pass every check). It also replays the nominal robot with ``LONG_DELAY`` of delay, and the plan
with its torques at 60 % and at 0 (a plan too weak to walk must fail); a design is validated
when all of these hold. The verdict lists the failed checks by how many of the replays failed
each, the nominal robot's first.

``held_out(plan)`` replays the plan on as many robots drawn from the same ranges with another
seed (``HELD_OUT_SEED``): the designer raises margins against the judge's robots, so a design is
partly chosen on them; robots it never saw say how far its verdict carries. They are reported,
never used to design or to validate.

``judge(..., triage=True)`` stops at the nominal robot when it falls: such a plan cannot be
validated, and its robots fall with it (every design of the committed range whose nominal
robot fell had none of its 16 robots stay up), so the nineteen other replays would only order
it among other falling plans. Its verdict is
``complete`` False (no ensemble, longer delay or weak plans).
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, replace

from validate.checks import Check, CheckStatus, Validation, stays_up
from validate.gaitfile import GaitPlan, parse_gait_document
from validate.model_errors import sample_model_errors
from validate.pipeline import ENSEMBLE_SIZE, judge_robots, validate_plan
from validate.replay import ReplayOptions

#: Steps a design is judged over.
STEPS = 10
#: Robots of the ensemble a verdict asks for.
ENSEMBLE = ENSEMBLE_SIZE
#: s: the longer delay every validated speed must also walk with (the ensemble's longest).
LONG_DELAY = 0.003
#: The feedforward scales of the replays that must fail: the plan's torques at 60 % and none.
WEAK_SCALES = (0.6, 0.0)
#: The held-out robots' seed: any other than the judge's ``model_errors.ENSEMBLE_SEED``, fixed so
#: that the report reproduces.
HELD_OUT_SEED = 777


@dataclass(frozen=True)
class Verdict:
    """What the judge said of one plan: ``nominal`` (with the ensemble's robustness row when an
    ensemble ran), ``long_delay``, ``weak`` (per ``WEAK_SCALES``) and ``ensemble`` (the
    robots' validations)."""

    nominal: Validation
    long_delay: Validation | None
    weak: tuple[Validation, ...]
    ensemble: tuple[Validation, ...]

    @property
    def complete(self) -> bool:
        """Whether every replay ran (False: triaged at a fallen nominal robot)."""
        return self.long_delay is not None

    @property
    def validated(self) -> bool:
        """Every check of the nominal replay passes, the robustness row included; with the
        longer delay too; and the weak plans fail (a speed the table calls validated walks
        with the ensemble's longest delay, and walks on the plan's torques)."""
        return (self.complete and self.nominal.status is CheckStatus.PASS
                and self.long_delay.status is CheckStatus.PASS and self.weak_plans_fail)

    @property
    def weak_plans_fail(self) -> bool:
        return self.complete and all(v.status is CheckStatus.FAIL for v in self.weak)

    @property
    def ensemble_up(self) -> int:
        return sum(map(stays_up, self.ensemble))

    @property
    def ensemble_passed(self) -> int:
        return sum(v.status is CheckStatus.PASS for v in self.ensemble)

    @property
    def nominal_passed(self) -> int:
        """Checks of the nominal replay that pass, the robustness row left out."""
        return sum(c.passed for c in self.nominal.checks if c.name != Check.ROBUSTNESS.value)

    @property
    def nominal_fell(self) -> bool:
        """Whether the nominal robot fell (failed a fall check)."""
        return not stays_up(self.nominal)

    def score(self) -> tuple:
        """Orders verdicts: validated first, then a nominal robot that stays up, then its
        replay's passes, the ensemble's passes and the robots that stay up. Verdicts whose
        nominal robot fell rank alike, triaged or not: which checks a falling robot still
        passes depends on where it fell, which the replays' rounding moves (the design loop
        keeps the cheaper plan)."""
        if self.nominal_fell:
            return (False, False, 0, 0, 0)
        return (self.validated, True, self.nominal_passed, self.ensemble_passed, self.ensemble_up)

    def failures(self) -> list[tuple[Check, int]]:
        """Each failed check with how many replays failed it: the nominal robot's failures
        first (in the judge's order), then the others of the ensemble and of the longer delay,
        most frequent first."""
        own = [Check(c.name) for c in self.nominal.failed() if c.name != Check.ROBUSTNESS.value]
        others = (*self.ensemble, self.long_delay) if self.complete else ()
        counts = Counter(Check(c.name) for v in others for c in v.failed() if Check(c.name) not in own)
        return [(check, 1) for check in own] + sorted(
            counts.items(), key=lambda kv: (-kv[1], list(Check).index(kv[0])))


def plan_of(document: dict, name: str = "<design>") -> GaitPlan:
    """The validator's reading of a gait document."""
    return parse_gait_document(document, name)


def judge(plan: GaitPlan, *, ensemble: int = ENSEMBLE, workers: int = 1,
          options: ReplayOptions | None = None, triage: bool = False) -> Verdict:
    """The verdict on ``plan`` (the module docstring); the ensemble on ``workers`` processes;
    with ``triage``, only the nominal robot's when it falls."""
    options = options or ReplayOptions(steps=STEPS)
    nominal = validate_plan(plan, options, ensemble=ensemble, workers=workers, ensemble_if_up=triage)
    if triage and not stays_up(nominal.validation):
        return Verdict(nominal=nominal.validation, long_delay=None, weak=(), ensemble=())
    long_delay = validate_plan(plan, replace(options, delay=LONG_DELAY)).validation
    weak = tuple(validate_plan(plan, replace(options, feedforward_scale=s)).validation
                 for s in WEAK_SCALES)
    return Verdict(nominal=nominal.validation, long_delay=long_delay, weak=weak,
                   ensemble=tuple(v for _, v in nominal.ensemble))


@dataclass(frozen=True)
class HeldOut:
    """``robots`` robots of ``HELD_OUT_SEED``: how many stay up and how many pass every check."""

    robots: int
    stay_up: int
    passed: int

    def as_dict(self) -> dict:
        return {"robots": self.robots, "stay_up": self.stay_up, "passed": self.passed,
                "seed": HELD_OUT_SEED}


def held_out(plan: GaitPlan, *, robots: int = ENSEMBLE, workers: int = 1,
             options: ReplayOptions | None = None) -> HeldOut:
    """``plan`` on the held-out robots (the module docstring)."""
    options = options or ReplayOptions(steps=STEPS)
    members = judge_robots(plan, options, sample_model_errors(robots, seed=HELD_OUT_SEED),
                           workers=workers)
    return HeldOut(robots=len(members), stay_up=sum(stays_up(v) for _, v in members),
                   passed=sum(v.status is CheckStatus.PASS for _, v in members))


__all__ = ["ENSEMBLE", "HELD_OUT_SEED", "LONG_DELAY", "STEPS", "HeldOut", "Verdict", "WEAK_SCALES",
           "held_out", "judge", "plan_of"]
