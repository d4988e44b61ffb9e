"""The design loop: optimise, validate, and where a check fails raise the margin that addresses it.

For one gait and speed, starting from a profile's margins (``optimise --profile``):

1. the optimiser makes the gait (a child process, as ``gait_source`` runs it, with each raised
   margin passed as ``--margin NAME=VALUE``). With ``warm_start`` (a neighbouring speed's
   designed gait, as continuation does) the first round solves twice, from it and from the
   shipped seeds, and keeps the one whose replay passes more checks: the two reach different
   local optima, and either may walk where the other does not. Each later round starts from
   the round before it (a raised margin moves the optimum a little, and a cold start could land
   on another branch of gaits) and again from the neighbour, and keeps the better replay: the
   raised margin's optimum near the round before may not walk where the one near the neighbour
   does;
2. the validator replays it over ``DESIGN_STEPS`` steps on the event clock, and where that
   fails, on the plan clock (``walking_verdict``): a gait that passes every check on either walks, and
   the gait file records the clock;
3. if a check fails, the margin of the first ``MARGIN_FOR_CHECK`` row that matches a failed
   check (the table is in order of priority) is raised once (``raise_margin``), and the loop goes
   back to 1, for at most ``MAX_ROUNDS`` rounds. One margin a round, so that each raise is seen
   to help or not; a raise that made the replay worse, or left no feasible gait, is undone and
   the next row's margin is raised instead; the round that passed, or else passed the most
   checks, is the result;
4. where the margins in force leave no feasible gait at all (a gait's top speeds), the same
   round first gives the trajectory more freedom: it solves again on each ``KNOT_REFINEMENTS``
   spline knot count, from the same starts, and keeps the best replay. Each later round is
   solved on the knots of the round it builds on, and where its raised margin leaves no gait
   there, on the other counts (and the paper's) the same way. Only where no count finds a gait
   is the next ``MARGIN_RELIEF`` margin lowered to its floor, one a round, and the loop goes on
   from there (unless ``relief`` is off: ``validate range`` first tries other starts); the
   judge then decides whether the leaner gait walks, on the same terms as any other;
5. if no round validated, steps 1-4 run again with the paper's double-support split
   (``FALLBACK_SPLITS``), and the better of the two results is kept.

The loop moves only the designer's margins. The judge - the model, its contact settings and every
check's tolerance - is never touched: a plan passes on the same terms as any other.

The result's gait file gets a ``design`` entry: the profile, every raise (round, margin, old and
new value, the failed checks that caused it), every margin lowered (the same, with the
optimiser's verdict that caused it), the knots it moved to if it did (``knots``: from, to, the
round, and the optimiser's verdict on the knots before), the round it comes from, its verdict and the controller's
clock it was reached on.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

from gaitspec import landing_limit_field
from gaitspec.atomic import write_json_atomic

from .checks import CheckStatus, Validation
from .gait_source import GaitSourceError, run_optimiser
from .gaitfile import GaitFileError, load_gait_file
from .pipeline import validate_plan
from .replay import ReplayOptions

#: Steps each round is judged over: the validated range's own length.
DESIGN_STEPS = 10
#: Rounds of optimise-validate per speed (the first is the profile as it is).
MAX_ROUNDS = 4

#: The double-support torque splits the loop runs with again, in order, where the profile's does
#: not validate: the paper's. The walkable profile's split leaves the knees headroom where the
#: load changes feet, but at some speeds its optimum lands with a harsh forefoot impact, or holds
#: a long double support with every joint near its reserve, where the paper's walks
#: (docs/decisions.md).
FALLBACK_SPLITS = ("closed_form",)

#: m/s: the landing descent the loop asks for when touchdowns come early or late: a 1.6 mm error
#: in the foot's height (2 mrad of joint tracking error over the 0.8 m leg) then moves the
#: touchdown by 9 ms, inside the judge's 10 ms tolerance, where a foot floating down just above
#: the floor lands when its height error says.
LANDING_DESCENT = 0.18

#: Which margin addresses which failed check, by check-name prefix (first match wins), and how:
#: (margin, "add" or "scale", amount, bound). One table, in the docs as it is here.
MARGIN_FOR_CHECK = (
    # A late or early touchdown: bring the landing foot down at least at LANDING_DESCENT, whose
    # time then depends less on its height; then, or for a foot scraping the floor, lift the
    # swing foot higher.
    ("impact: touchdown time", "min_landing_descent", "add", LANDING_DESCENT, LANDING_DESCENT),
    ("impact: touchdown time", "swing_clearance", "add", 0.005, 0.03),
    ("no fall: only soles touch", "swing_clearance", "add", 0.005, 0.03),
    # A landing unlike the plan's: bring the landing contact in more slowly (gait 2's is its
    # heel: ``acting_margin``).
    ("impact: landing", "max_landing_speed", "scale", 0.5, 0.05),
    ("impact: forefoot", "heel_landing_speed", "scale", 0.75, 0.1),
    # The rear toe lifting or leaving at the wrong time: keep more load on it.
    ("DS rear foot", "min_normal_load", "add", 0.02, 0.1),
    ("liftoff", "min_normal_load", "add", 0.02, 0.1),
    # A flat foot rolling onto an edge: keep its centre of pressure further inside.
    ("DS front foot", "zmp_margin", "add", 0.01, 0.05),
    ("SS stance foot", "zmp_margin", "add", 0.01, 0.05),
    # No authority left for the feedback: more torque reserve (on top of the torque reserve)
    # where the feedback transients saturate the joints, first in double support, where the
    # landing's does, then just after the rear foot leaves, where the leaving leg's does; in
    # half steps, each transient's first half before either's second (at a gait's top speeds
    # a full step leaves no feasible gait, and the two transients' feedback is alike in size);
    # then everywhere. Before the slips: a foot held by a joint at its limit slides for that
    # reason.
    ("torque: time at a limit", "ds_torque_margin", "add", 0.05, 0.05),
    ("torque: time at a limit", "liftoff_torque_margin", "add", 0.05, 0.05),
    ("torque: time at a limit", "ds_torque_margin", "add", 0.05, 0.1),
    ("torque: time at a limit", "liftoff_torque_margin", "add", 0.05, 0.1),
    ("torque: time at a limit", "torque_margin", "add", 0.05, 0.3),
    # A slide: first of a rear foot that the swing pulls off the floor while it still carries
    # load (gait 1's rear toe may leave with a fifth of the weight on it), so let it leave
    # nearly unloaded: a cap from a tenth of the weight, halved down to the load floor the
    # walkable profile keeps on every other contact; then more friction reserve.
    ("slip: rear/swing", "max_liftoff_load", "scale", 0.5, 0.02),
    ("slip:", "friction_margin", "add", 0.1, 0.5),
    ("feedback:", "torque_margin", "add", 0.05, 0.3),
    ("tracking:", "torque_margin", "add", 0.05, 0.3),
    ("no fall:", "torque_margin", "add", 0.05, 0.3),
)


#: Where the margins in force leave no feasible gait, the margins the loop lowers, in order, one a
#: round, each to a floor with a physical reason: (margin, floor).
MARGIN_RELIEF = (
    # The torque reserve down to the knees' feedback RMS at the low end of what the validator's
    # replays measure (5 % of their limit; the walkable profile's 10 % covers the high end). The
    # feedback check and the time-at-limit check judge whether that is enough.
    ("torque_margin", 0.05),
)


#: Where the paper's spline knots leave no feasible gait, the knot counts the loop solves on
#: instead, as (single support, double support) knots added to the gait's own, all tried and
#: the best replay kept. At a gait's top speeds the paper's few knots per phase (4 and 2 for
#: gait 1, 3 and 3 for gait 2) leave the margins' feasible set empty, where a richer trajectory
#: keeps every margin; one or two knots more is the smallest such step, and, as for the two
#: starts, each count reaches its own local optimum, so the replay chooses among them.
KNOT_REFINEMENTS = ((1, 1), (2, 0), (2, 1))


def margin_for(check_name: str):
    """The ``MARGIN_FOR_CHECK`` row for a check name, or None."""
    for row in MARGIN_FOR_CHECK:
        if check_name.startswith(row[0]):
            return row
    return None


def acting_margin(margin: str, gait: int, margins: dict) -> str:
    """The field that holds ``margin`` for ``gait`` with the design ``margins`` in force: the
    landing limit is the one the gait lands under (``gaitspec.landing_limit_field``, as the
    optimiser reads it)."""
    return landing_limit_field(gait, margins) if margin == "max_landing_speed" else margin


class FailedAttempts:
    """The optimiser runs that found no gait, by what they were run with, for loops that may run
    them again: ``validate range`` runs a speed's loop a second time with the relief on where
    the first ended without a gait, and that loop's first round is the first loop's. The
    optimiser is deterministic, so a repeat would write the same file and fail the same way;
    this replays the failure instead of solving it again.
    """

    def __init__(self):
        self._failed: dict[tuple, tuple[str, bytes | None]] = {}

    @staticmethod
    def key(gait: int, speed: float, *, profile: str, margins: dict, warm_start: Path | None,
            split: str | None, torque_limits: dict[str, float] | None = None,
            knots: tuple[int, int] | None = None) -> tuple:
        """What one optimiser run depends on; a warm start by its file's content."""
        warm = (hashlib.sha256(Path(warm_start).read_bytes()).hexdigest()
                if warm_start is not None else None)
        return (gait, float(speed), profile, tuple(sorted(margins.items())), warm, split,
                tuple(sorted((torque_limits or {}).items())), knots)

    def __len__(self) -> int:
        return len(self._failed)

    def remember(self, key: tuple, out: Path, message: str) -> None:
        """Record a failed run: its message and the gait file it wrote at ``out`` (if any)."""
        out = Path(out)
        self._failed[key] = (message, out.read_bytes() if out.is_file() else None)

    def replay(self, key: tuple, out: Path) -> None:
        """If ``key`` failed before: write its gait file to ``out`` again and raise its error."""
        if key not in self._failed:
            return
        message, content = self._failed[key]
        if content is not None:
            Path(out).write_bytes(content)
        raise GaitSourceError(message)


def raise_margin(value: float | None, how: str, amount: float, bound: float) -> float:
    """The raised value of one margin: ``add`` amount up to ``bound``, or ``scale`` a speed limit
    by amount down to ``bound`` (an unlimited speed starts at the bound's tenfold)."""
    # Rounded so that a margin reaching its bound equals it (0.18 + 0.02 is not 0.2 in binary),
    # and the next raise moves on to the next row instead of repeating this one; and so that a
    # gait file records the value a reader would write (0.4 x 0.75 is 0.30000000000000004).
    if how == "add":
        return min(bound, round((value or 0.0) + amount, 12))
    if value is None or not math.isfinite(value):
        value = 10 * bound
    return max(bound, round(value * amount, 12))


@dataclass(frozen=True)
class Raise:
    """One change of one margin before ``round``: raised for failed checks, or lowered
    (``MARGIN_RELIEF``) for an optimiser that found no feasible gait; ``because`` says which."""

    round: int
    margin: str
    before: float | None
    after: float
    because: tuple[str, ...]


@dataclass(frozen=True)
class DesignResult:
    """What the loop ended with: ``path`` the final gait file (None if none was feasible),
    ``validation`` its verdict, ``raises`` every margin raised and why, ``margins`` the
    overrides of the final round, ``feasible`` whether its optimisation converged."""

    gait: int
    speed: float
    profile: str
    rounds: int
    feasible: bool
    path: Path | None
    validation: Validation | None
    raises: tuple[Raise, ...] = ()
    margins: dict = field(default_factory=dict)
    #: Where the first round with a feasible gait started (round 1, or the first after a lowered
    #: margin): "warm" (from ``warm_start``) or "cold" (the shipped seeds), None if no round had
    #: a feasible gait.
    first_start: str | None = None
    #: The double-support split of the final gait (its gait file's), None if none was feasible.
    split: str | None = None
    #: Where no gait was feasible: the optimiser's verdict and the constraint families that
    #: bound at its best point (from the gait file it writes marked infeasible), if it wrote one.
    infeasible: dict | None = None
    #: The replay controller's clock of ``validation`` (``walking_verdict``), None if none was feasible.
    clock: str | None = None
    #: Every margin lowered because no gait was feasible (``MARGIN_RELIEF``), in order.
    lowered: tuple[Raise, ...] = ()
    #: Where the paper's knots left no feasible gait and the loop moved to others
    #: (``KNOT_REFINEMENTS``): {"round", "from", "to", "because"} (knots as [single, double
    #: support]); None where it kept the gait's own.
    knots: dict | None = None

    @property
    def validated(self) -> bool:
        return self.validation is not None and self.validation.status is CheckStatus.PASS


def design_speed(gait: int, speed: float, *, profile: str, out: Path,
                 max_rounds: int = MAX_ROUNDS, steps: int = DESIGN_STEPS,
                 options: ReplayOptions | None = None, warm_start: Path | None = None,
                 relief: bool = True, failed_runs: FailedAttempts | None = None,
                 log=lambda line: None) -> DesignResult:
    """Run the loop for one gait and speed; the final gait file is written to ``out``.
    ``warm_start``: a feasible gait file of the same gait the first round starts from.
    ``relief``: where no gait is feasible, lower the ``MARGIN_RELIEF`` margins (False: stop
    there, as ``validate range`` does before it tries a shorter continuation step).
    ``failed_runs``: optimiser runs known to find no gait (``FailedAttempts``), replayed instead of
    run again, and where this loop's own failures are recorded.

    The loop runs with the profile's double-support split; if that does not validate, it runs
    again with each ``FALLBACK_SPLITS`` split the profile does not already use, and the better
    result (validated, else more checks passed) is kept."""
    options = options or ReplayOptions(steps=steps)
    out = Path(out)
    best: DesignResult | None = None
    with tempfile.TemporaryDirectory() as tmp:
        for split in (None, *FALLBACK_SPLITS):
            if best is not None and (best.validated or best.split == split):
                continue
            attempt = Path(tmp) / f"{split or 'profile'}.json"
            result = _design_loop(gait, speed, profile=profile, out=attempt, split=split,
                                  max_rounds=max_rounds, options=options, warm_start=warm_start,
                                  relief=relief, failed_runs=failed_runs,
                                  log=lambda line, s=split: log(line if s is None
                                                                else f"{s} split: {line}"))
            if best is None or _score(result.validation) > _score(best.validation):
                best = result
        if best.path is not None:
            write_json_atomic(out, json.loads(best.path.read_text()))
            best = dataclasses.replace(best, path=out)
    return best


def _score(validation: Validation | None) -> tuple[bool, int]:
    """What the loop maximises: validated first, then checks passed (no gait: below any)."""
    if validation is None:
        return (False, -1)
    return (validation.status is CheckStatus.PASS, validation.passed_count)


@dataclass(frozen=True)
class _Round:
    """A round the loop may build on: its gait file, verdict, the margins raised for it and the
    raises behind them, and, from its gait file, the design margins in force and its split."""

    path: Path
    validation: Validation
    margins: dict
    raises: tuple[Raise, ...]
    design_margins: dict
    split: str | None
    clock: str
    #: The spline knots it was solved on (None: the optimiser's own, the paper's), and where
    #: they are not the paper's, the move that set them (``DesignResult.knots``).
    knots: tuple[int, int] | None = None
    knots_change: dict | None = None

    @property
    def score(self) -> tuple[bool, int]:
        return _score(self.validation)


def _design_loop(gait: int, speed: float, *, profile: str, out: Path, split: str | None,
                 max_rounds: int, options: ReplayOptions, warm_start: Path | None,
                 relief: bool, failed_runs: FailedAttempts | None, log) -> DesignResult:
    """The loop with one double-support ``split`` (None: the profile's).

    Each round's raise builds on the base: the latest round that did at least as well as every
    round before it. A raise that made the replay worse, or left no feasible gait, is undone:
    the next round goes back to the base and raises the next margin its failed checks map to.
    """
    overrides: dict[str, float] = {}
    chain: tuple[Raise, ...] = ()
    best: _Round | None = None
    base: _Round | None = None
    tried: set[tuple[str, float]] = set()   # raises tried from the current base
    lowered: tuple[Raise, ...] = ()
    rounds = 0
    infeasible = None
    in_force: dict = {}    # the design margins of the last infeasible attempt's gait file
    first_start = None
    paper_knots: tuple[int, int] | None = None   # the optimiser's own, from its gait files
    with tempfile.TemporaryDirectory() as tmp:
        for round_ in range(1, max_rounds + 1):
            attempt = Path(tmp) / f"round{round_}.json"
            # Round 1 from the neighbour and from the shipped seeds, the better replay kept;
            # each later round from its base and from the neighbour (the base first, so that a
            # tie keeps the base's branch).
            if base is None:
                starts = [warm_start, None] if warm_start is not None else [None]
            else:
                starts = [base.path] + ([warm_start] if warm_start is not None else [])
            knots = base.knots if base is not None else None
            entries, failures = _solve_round(
                gait, speed, attempt, starts, round_=round_, profile=profile, overrides=overrides,
                split=split, knots=knots, options=options, failed_runs=failed_runs,
                warm_start=warm_start, log=log)
            for verdict, margins, _ in failures:
                infeasible, in_force = verdict or infeasible, margins or in_force
            if knots is None:
                paper_knots = paper_knots or next((k for _, _, k in failures if k is not None), None)
            if not entries and paper_knots is not None:
                # No gait on these knots: the same margins on the other knot counts.
                for trial in _knot_counts(paper_knots, exclude=knots):
                    more, _ = _solve_round(
                        gait, speed, attempt, starts, round_=round_, profile=profile,
                        overrides=overrides, split=split, knots=trial, options=options,
                        failed_runs=failed_runs, warm_start=warm_start, log=log)
                    entries += more
                    if any(entry[0][0] for entry in more):
                        break  # a pass: no other count can do better
            rounds = round_
            if entries:
                _, chosen_path, validation, begin, clock, chosen_knots = max(
                    entries, key=lambda entry: entry[0])
                chosen_path.replace(attempt)
                if base is None:
                    first_start = "cold" if begin is None else "warm"
                doc = json.loads(attempt.read_text())
                solver = doc.get("solver", {})
                if chosen_knots is None:
                    paper_knots = paper_knots or _solver_knots(solver)
                if chosen_knots != knots:
                    log(f"round {round_}: knots {_knots_text(knots or paper_knots)} -> "
                        f"{_knots_text(chosen_knots or paper_knots)} (single, double support): "
                        f"{_no_gait(infeasible)}")
                if chosen_knots == knots:  # the base's knots, and how they were reached
                    change = base.knots_change if base is not None else None
                elif chosen_knots is None:
                    change = None
                else:
                    change = {"round": round_, "from": list(paper_knots), "to": list(chosen_knots),
                              "because": [_no_gait(infeasible)]}
                this = _Round(attempt, validation, dict(overrides), chain,
                              dict(solver.get("design_margins", {})), solver.get("split"), clock,
                              chosen_knots, change)
                log(f"round {round_}: {validation.status.value} {validation.passed_count}/"
                    f"{len(validation.checks)} with {overrides or 'the profile'}"
                    + (f" on the {clock} clock" if clock != options.clock else "")
                    + (f", from {_start_name(begin, warm_start)}" if len(starts) > 1 else ""))
                if best is None or this.score > best.score:
                    best = this
                    _write(out, doc, profile, list(chain), lowered, round_, validation, clock,
                           this.knots_change)
                if base is None or this.score >= base.score:
                    base, tried = this, set()
                if this.score[0]:
                    break
            elif base is None:  # no gait at all from these margins: lower one
                lower = _next_relief(in_force, round_, infeasible) if relief else None
                if lower is None or round_ == max_rounds:
                    break
                lowered += (lower,)
                overrides = {**overrides, lower.margin: lower.after}
                continue
            if round_ == max_rounds:
                break
            chosen = _next_raise(gait, base, tried, round_)
            if chosen is None:
                break
            tried.add((chosen.margin, chosen.after))
            overrides = {**base.margins, chosen.margin: chosen.after}
            chain = base.raises + (chosen,)
    if best is None:
        return DesignResult(gait=gait, speed=speed, profile=profile, rounds=rounds,
                            feasible=False, path=None, validation=None, raises=chain,
                            margins=dict(overrides), infeasible=infeasible, split=split,
                            lowered=lowered)
    return DesignResult(gait=gait, speed=speed, profile=profile, rounds=rounds, feasible=True,
                        path=out, validation=best.validation, raises=best.raises,
                        margins=best.margins, first_start=first_start, split=best.split,
                        clock=best.clock, lowered=lowered, knots=best.knots_change)


def _solve_round(gait: int, speed: float, attempt: Path, starts, *, round_: int, profile: str,
                 overrides: dict, split: str | None, knots: tuple[int, int] | None,
                 options: ReplayOptions, failed_runs: FailedAttempts | None,
                 warm_start: Path | None, log):
    """Optimise from each of ``starts`` in turn (a gait file, or None for the shipped seeds) and
    replay each gait found, until one passes.

    Returns (entries, failures): per gait found, (score, gait file, verdict, start, clock,
    knots); per start that found none, the optimiser's verdict, design margins and knots from
    the gait file it wrote (``_infeasible_attempt``)."""
    entries, failures = [], []
    seeds_tried = False
    tag = "" if knots is None else f"k{knots[0]}-{knots[1]}."
    for index, begin in enumerate(starts):
        if begin is None and seeds_tried:
            continue
        path = attempt.with_suffix(f".{tag}{index}.json")
        try:
            plan = _optimise(gait, speed, path, profile=profile, margins=overrides,
                             warm_start=begin, split=split, knots=knots,
                             torque_limits=options.torque_limit_overrides, failed_runs=failed_runs)
        except (GaitSourceError, GaitFileError) as exc:
            log(f"round {round_}: no feasible gait from {_start_name(begin, warm_start)}"
                + ("" if knots is None else f" on knots {knots[0]},{knots[1]}") + f" ({exc})")
            failures.append(_infeasible_attempt(path, overrides))
            # The optimiser tries the shipped seeds after a failed warm start itself.
            seeds_tried = True
            continue
        validation, clock = walking_verdict(plan, options)
        entries.append((_score(validation), path, validation, begin, clock, knots))
        if validation.status is CheckStatus.PASS:
            break  # no start can do better
    return entries, failures


def _knot_counts(paper: tuple[int, int], *, exclude: tuple[int, int] | None):
    """The knot counts a round without a gait tries next, in order: the ``KNOT_REFINEMENTS`` of
    the ``paper``'s, then (for a round that was on refined knots) the paper's own (None);
    never ``exclude``, the knots just tried."""
    counts = [(paper[0] + ss, paper[1] + ds) for ss, ds in KNOT_REFINEMENTS]
    if exclude is not None:
        counts = [c for c in counts if c != exclude] + [None]
    return counts


def _knots_text(knots: tuple[int, int] | None) -> str:
    return "the optimiser's own" if knots is None else f"{knots[0]},{knots[1]}"


def _solver_knots(solver: dict) -> tuple[int, int] | None:
    """(single, double support) spline knots a gait file's ``solver`` entry was solved on, None
    if it says not."""
    try:
        return int(solver["n_ss"]), int(solver["n_ds"])
    except (KeyError, TypeError, ValueError):
        return None


def _no_gait(infeasible: dict | None) -> str:
    """Why a margin was lowered or the knots moved: the optimiser's verdict, if known."""
    return "no feasible gait" + (f" ({infeasible['status']}; binding "
                                 f"{', '.join(infeasible['binding'])})" if infeasible else "")


def _optimise(gait: int, speed: float, path: Path, *, profile: str, margins: dict,
              warm_start: Path | None, split: str | None, torque_limits: dict[str, float],
              failed_runs: FailedAttempts | None, knots: tuple[int, int] | None = None):
    """Run the optimiser into ``path`` (for a robot with ``torque_limits``) and load its gait;
    a run ``failed_runs`` knows to find no gait is replayed from it, and a new failure is
    recorded there."""
    def run():
        run_optimiser(gait, speed, path, profile=profile, margins=margins, warm_start=warm_start,
                      split=split, torque_limits=torque_limits or None, knots=knots,
                      log=lambda line: None)
        return load_gait_file(path)

    if failed_runs is None:
        return run()
    key = FailedAttempts.key(gait, speed, profile=profile, margins=margins,
                             warm_start=warm_start, split=split, torque_limits=torque_limits,
                             knots=knots)
    failed_runs.replay(key, path)
    try:
        return run()
    except (GaitSourceError, GaitFileError) as exc:
        failed_runs.remember(key, path, str(exc))
        raise


def _start_name(begin: Path | None, warm_start: Path | None) -> str:
    if begin is None:
        return "the seeds"
    return "the neighbour" if begin == warm_start else "the round before"


def _next_raise(gait: int, base: _Round, tried: set, round_: int) -> Raise | None:
    """The first ``MARGIN_FOR_CHECK`` raise for ``base``'s failed checks that is not at its bound
    and was not tried from ``base`` already."""
    failed = [c.name for c in base.validation.failed()]
    current = base.design_margins
    for prefix, margin, how, amount, bound in MARGIN_FOR_CHECK:
        because = [name for name in failed if name.startswith(prefix)]
        if not because:
            continue
        margin = acting_margin(margin, gait, current)
        before = current.get(margin)
        after = raise_margin(before, how, amount, bound)
        if (before is not None and math.isfinite(before)
                and (after <= before if how == "add" else after >= before)):
            continue  # at or past its bound already: the next row's margin
        if (margin, after) in tried:
            continue  # made the replay worse from this base: the next row's margin
        return Raise(round=round_, margin=margin, before=before, after=after,
                     because=tuple(because))
    return None


def _next_relief(in_force: dict, round_: int, infeasible: dict | None) -> Raise | None:
    """The first ``MARGIN_RELIEF`` margin above its floor in the design margins ``in_force``
    (those of the infeasible attempt's gait file), lowered to the floor; None if there is none."""
    because = (_no_gait(infeasible),)
    for margin, floor in MARGIN_RELIEF:
        before = in_force.get(margin)
        if before is not None and before > floor:
            return Raise(round=round_, margin=margin, before=before, after=floor, because=because)
    return None


def _infeasible_attempt(attempt: Path, overrides: dict):
    """From an infeasible attempt's gait file, read once: the optimiser's status and binding
    families (with the ``overrides`` tried), the design margins it was solved with, and its
    spline knots (``_solver_knots``); None for what the file does not hold."""
    try:
        solver = json.loads(Path(attempt).read_text())["solver"]
    except (OSError, ValueError, KeyError, TypeError):
        return None, None, None
    try:
        verdict = {"status": str(solver["status"]), "binding": [str(b) for b in solver["binding"]],
                   "margins": dict(overrides)}
    except (KeyError, TypeError):
        verdict = None
    try:
        margins = {str(k): v for k, v in solver["design_margins"].items()}
    except (KeyError, TypeError, AttributeError):
        margins = None
    return verdict, margins, _solver_knots(solver)


def walking_verdict(plan, options: ReplayOptions) -> tuple[Validation, str]:
    """The replay's verdict and the controller's clock it was reached on: ``options``' clock,
    or, where the event clock's replay fails, the plan clock's if that replay passes. The plan
    clock (the strict mode) runs every step on the plan's own timing, so its errors accumulate
    where the event clock restarts each step; a gait that walks on it meets every check without
    the event clock's help, and the controller's clock is the designer's to choose."""
    validation = validate_plan(plan, options).validation
    if validation.status is CheckStatus.PASS or options.clock != "event":
        return validation, options.clock
    strict = validate_plan(plan, dataclasses.replace(options, clock="plan")).validation
    if strict.status is CheckStatus.PASS:
        return strict, "plan"
    return validation, options.clock


def _write(out: Path, doc: dict, profile: str, raises: list[Raise], lowered, round_: int,
           validation: Validation, clock: str, knots: dict | None = None) -> None:
    doc["design"] = {
        "profile": profile,
        "round": round_,
        "verdict": validation.status.value,
        "clock": clock,
        "raised": changes_document(raises),
        "lowered": changes_document(lowered),
    }
    if knots is not None:
        doc["design"]["knots"] = knots
    write_json_atomic(out, doc)


def changes_document(changes) -> list[dict]:
    """Margin changes (``Raise``) as gait files and reports record them."""
    return [{"round": r.round, "margin": r.margin, "from": _finite(r.before), "to": r.after,
             "because": list(r.because)} for r in changes]


def _finite(value):
    return value if value is None or math.isfinite(value) else None


__all__ = ["DESIGN_STEPS", "FALLBACK_SPLITS", "KNOT_REFINEMENTS", "LANDING_DESCENT", "DesignResult",
           "FailedAttempts", "MARGIN_FOR_CHECK", "MARGIN_RELIEF", "MAX_ROUNDS", "Raise",
           "acting_margin", "changes_document", "design_speed", "margin_for", "raise_margin",
           "walking_verdict"]
