"""One speed's design: optimise, judge, raise the margin a failed check maps to, and again.

``SpeedRequest(...).run()`` designs one gait at one speed:

1. the optimiser (``optimise.multistart.solve_speed``) solves the profile's problem from the
   request's warm start (a neighbouring speed's design, as continuation does) and then the
   shipped seeds;
2. the judge (``judge``) replays the gait: the nominal robot, the ensemble, the longer delay and
   the weak plans; triaged, only the nominal robot where it falls (such a round cannot validate,
   and its robots fall with it). A triaged round is judged in full when no raise answers its
   nominal robot's failures, and the design's own round at the end, for the range's row;
3. where the gait is not validated, the margin of the first ``margins.RAISES`` row that answers
   a failed check of the best round so far (the nominal robot's first, then the ensemble's and
   the longer delay's, most frequent first) is raised once and the speed solved again from that
   round, for at most ``rounds`` raises (and ``extra_rounds`` more while each makes a new best
   round); a raise that made the verdict worse is not built on, and the next row is tried from
   the best round instead; a raise that moved nothing (its margin was not binding) is not
   judged and not counted. The round with the best verdict (``judge.Verdict.score``) is the
   design.

The design is a deterministic function of the request. Its gait document carries a ``design``
entry (the profile, the margins raised and why, the knots, the split, the controller and its
servo, the verdict), and the request's result (``SpeedDesign``) the figures of the range's row.
"""

from __future__ import annotations

import dataclasses
import enum
import math
import time
from dataclasses import dataclass, field

import numpy as np

from optimise.gaitfile import gait_document
from optimise.layout import GaitLayout
from optimise.multistart import solve_speed
from optimise.parameters import RobotParameters
from optimise.problem import GaitProblem, ProblemOptions
from validate.checks import Check
from validate.radii import radii

from .judge import LONG_DELAY, STEPS, Verdict, held_out, judge, plan_of
from .margins import Change, next_change

#: Where the profile's margins leave no feasible gait on the gait's own spline knots (a gait's top
#: speeds), the knot counts tried instead, as (single support, double support) knots added to
#: the paper's, in order, the first feasible kept: one or two knots more is the smallest step
#: that keeps every margin, and three solves are the whole budget.
KNOT_REFINEMENTS = ((1, 1), (2, 0), (2, 1))

#: Raises per speed: each is a solve and a verdict (a few seconds), and a gait that five raises
#: have not made walk is missing more than a margin ...
ROUNDS = 5
#: ... unless the last of them made a new best round: then up to this many more, for as long as
#: each one does (a search still improving when its budget ends has not found its best yet).
EXTRA_ROUNDS = 3


class DesignStatus(str, enum.Enum):
    VALIDATED = "validated"
    NOT_VALIDATED = "not validated"
    INFEASIBLE = "infeasible"


@dataclass(frozen=True)
class SpeedDesign:
    """The design of one gait at one speed.

    document: the gait file (with its ``design`` entry), None where no gait was feasible;
    row: the range table's figures (``row``); params, grid: the design's decision vector and
    solve grid and spline knots (the next speed's warm start); wall_time: s.
    """

    gait: int
    speed: float
    status: DesignStatus
    document: dict | None
    row: dict
    params: np.ndarray | None = field(default=None, repr=False)
    grid: tuple[int, int] | None = None
    wall_time: float = 0.0
    knots: tuple[int, int] | None = None

    @property
    def feasible(self) -> bool:
        return self.status is not DesignStatus.INFEASIBLE


def _failed_rows(validation) -> list[dict]:
    return [{"check": c.name, "measured": c.measured, "tolerance": c.tolerance}
            for c in validation.failed()]


def verdict_row(verdict: Verdict) -> dict:
    """The range table's figures of one verdict."""
    return {
        "validated": verdict.validated,
        "checks_passed": verdict.nominal_passed,
        "checks_total": sum(c.name != Check.ROBUSTNESS.value for c in verdict.nominal.checks),
        "failed": _failed_rows(verdict.nominal),
        "long_delay": {"delay": LONG_DELAY, "checks_passed": verdict.long_delay.passed_count,
                       "checks_total": len(verdict.long_delay.checks),
                       "failed": [c.name for c in verdict.long_delay.failed()]},
        "weak_plan_fails": verdict.weak_plans_fail,
        "ensemble": {"robots": len(verdict.ensemble), "stay_up": verdict.ensemble_up,
                     "passed": verdict.ensemble_passed,
                     "failed": {check.value: n for check, n in sorted(
                         _ensemble_counts(verdict).items(), key=lambda kv: -kv[1])}},
    }


def _ensemble_counts(verdict: Verdict) -> dict:
    counts: dict = {}
    for v in verdict.ensemble:
        for c in v.failed():
            counts[Check(c.name)] = counts.get(Check(c.name), 0) + 1
    return counts


@dataclass(frozen=True, kw_only=True)
class SpeedRequest:
    """Design ``gait`` at ``speed`` on ``robot`` with the ``profile``'s margins, first from
    ``warm`` = (speed, P, solve grid, knots) if given; at most ``rounds`` raises; ``radii``: also find
    the design's robustness radii where its nominal replay passes every check."""

    robot: RobotParameters
    gait: int
    speed: float
    profile: ProblemOptions
    profile_name: str
    #: (speed, P, solve grid, (n_ss, n_ds) knots) of the design to start from.
    warm: tuple[float, np.ndarray, tuple[int, int], tuple[int, int]] | None = None
    rounds: int = ROUNDS
    #: raises beyond ``rounds`` while each makes a new best round (``EXTRA_ROUNDS``).
    extra_rounds: int = EXTRA_ROUNDS
    radii: bool = True
    #: also replay the design on the held-out robots (``judge.held_out``), for the report.
    held_out: bool = True
    #: ((joint, N*m), ...): the robot's torque limits where they are not Table IV's (the
    #: ``robot`` plans for them, the judge's motors clamp there).
    torque_limits: tuple[tuple[str, float], ...] = ()

    def replay_options(self):
        from validate.replay import ReplayOptions

        return ReplayOptions(steps=STEPS, torque_limits=self.torque_limits)

    def run(self) -> SpeedDesign:
        return design_speed(self)


@dataclass
class _Round:
    options: ProblemOptions
    result: object
    document: dict
    verdict: Verdict
    parent: int | None     # the round (its index among the feasible ones) this one's raise was made from
    change: Change | None  # that raise
    attempt: int           # its number among every round tried


def _layout(gait: int, knots: tuple[int, int] | None) -> GaitLayout:
    return GaitLayout.for_gait(gait) if knots is None else GaitLayout.for_gait(gait, n_ss=knots[0],
                                                                               n_ds=knots[1])


def _solve(request: SpeedRequest, options: ProblemOptions, warm, knots=None):
    """The solve on ``knots`` (default the gait's own) from ``warm`` (moved onto those knots)."""
    from optimise.trajectory import reknot

    layout = _layout(request.gait, knots)
    warm_point, grid = None, None
    if warm is not None:
        speed, params, grid, warm_knots = warm[0], np.asarray(warm[1]), tuple(warm[2]), warm[3]
        own = _layout(request.gait, tuple(warm_knots))
        if (own.n_ss, own.n_ds) != (layout.n_ss, layout.n_ds):
            params = reknot(request.robot, own, params, speed, layout)
        warm_point = (speed, params)
    return solve_speed(request.robot, request.gait, request.speed, options=options,
                       warm=warm_point, warm_grid=grid, layout=layout)


def _first_solve(request: SpeedRequest, options: ProblemOptions):
    """The profile's first solve, on the knots of the warm start (the neighbour's design) or
    the gait's own, and where that finds no gait, on each ``KNOT_REFINEMENTS`` count: (solve,
    knots, every (knots, status) tried)."""
    own = _layout(request.gait, None)
    start = None if request.warm is None else tuple(request.warm[3])
    counts = [start or (own.n_ss, own.n_ds)]
    counts += [(own.n_ss + a, own.n_ds + b) for a, b in KNOT_REFINEMENTS]
    tried = []
    for knots in dict.fromkeys(counts):
        sol = _solve(request, options, request.warm, knots)
        tried.append((knots, sol.result.status.value))
        if sol.result.feasible:
            break
    return sol, knots, tried


def _document(request: SpeedRequest, sol, knots=None) -> dict:
    """The gait file of a solve on ``knots``, as it is written (``range.compact``): the judge
    replays what the file holds. The solve's wall time is left out: a designed gait file is a
    function of its request alone, so a second run writes the same bytes."""
    from .range import compact

    problem = GaitProblem(request.robot, request.gait, request.speed,
                          layout=_layout(request.gait, knots), options=sol.result.options)
    document = gait_document(problem, sol.result)
    document["solver"] = {k: v for k, v in document["solver"].items() if k != "wall_time"}
    return compact(document)


#: A raise whose solve moves no decision variable by more than this changed nothing (its margin
#: was not binding; 10 microradians is far below what a replay resolves): it is not judged, does
#: not count against the round budget, and that margin is not raised again from that round.
UNCHANGED = 1e-5


class _Search:
    """The rounds of one speed's design: every round tried, the best so far and the raises
    already tried from each round."""

    def __init__(self, request: SpeedRequest):
        self.request = request
        self.rounds: list[_Round] = []
        self.log: list[dict] = []
        self.tried: dict[int, set] = {}
        self.best: int | None = None

    def judge_round(self, sol, knots, parent: int | None, change: Change | None) -> bool:
        """Judge the feasible ``sol`` (a round); True if it validated."""
        request = self.request
        document = _document(request, sol, knots)
        verdict = judge(plan_of(document, _name(request)), options=request.replay_options(),
                        triage=True)
        self.rounds.append(_Round(sol.result.options, sol.result, document, verdict, parent,
                                  change, len(self.log)))
        ran = verdict.complete
        self.log.append(self._entry(parent, change) | {
            "checks_passed": verdict.nominal_passed,
            "ensemble_up": verdict.ensemble_up if ran else None,
            "ensemble_passed": verdict.ensemble_passed if ran else None,
            "cost": float(sol.result.cost)})
        here = len(self.rounds) - 1
        if self.best is None or _key(self.rounds[here]) > _key(self.rounds[self.best]):
            self.best = here
        return verdict.validated

    def complete(self, index: int) -> _Round:
        """Round ``index`` with every replay of its verdict run (a triaged one is judged again)."""
        r = self.rounds[index]
        if not r.verdict.complete:
            r.verdict = judge(plan_of(r.document, _name(self.request)),
                              options=self.request.replay_options())
        return r

    def _entry(self, parent: int | None, change: Change | None) -> dict:
        return {"round": len(self.log),
                "from_round": None if parent is None else self.rounds[parent].attempt,
                "change": None if change is None else _change_row(change)}

    def next_raise(self) -> Change | None:
        """The next raise, built on the best round so far (one that made things worse is not
        built on; from the best round the next row is tried instead)."""
        base = self.rounds[self.best]
        exclude = self.tried.setdefault(self.best, set())
        change = next_change(base.verdict.failures(), base.options.margins(),
                             gait=self.request.gait, exclude=exclude)
        if change is None and not base.verdict.complete:
            # No raise answers the nominal robot's failures: the other replays' may.
            self.complete(self.best)
            return self.next_raise()
        if change is not None:
            exclude.add((change.margin, change.new))
        return change

    def raise_round(self, change: Change, knots) -> str | None:
        """Solve the best round's problem with ``change`` and judge it: "validated", "no gait",
        "unchanged" (the raise moved nothing: not judged) or None."""
        parent = self.best
        base = self.rounds[parent]
        options = dataclasses.replace(base.options, **change.options())
        warm = (self.request.speed, base.result.params,
                (base.options.n_ds_samples, base.options.n_ss_samples), knots)
        sol = _solve(self.request, options, warm, knots)
        if not sol.result.feasible:
            self.log.append(self._entry(parent, change) | {
                "verdict": f"no feasible gait ({sol.result.status.value})"})
            return "no gait"
        if (np.shape(sol.result.params) == np.shape(base.result.params) and np.max(
                np.abs(np.asarray(sol.result.params) - base.result.params)) <= UNCHANGED):
            self.tried[parent].add(change.margin)
            return "unchanged"
        return "validated" if self.judge_round(sol, knots, parent, change) else None

    def chain(self) -> list[Change]:
        """The raises that led from the profile to the best round."""
        out, at = [], self.best
        while self.rounds[at].change is not None:
            out.append(self.rounds[at].change)
            at = self.rounds[at].parent
        return out[::-1]


def design_speed(request: SpeedRequest) -> SpeedDesign:
    """The design of one speed (the module docstring)."""
    t0 = time.perf_counter()
    sol, knots, knot_trials = _first_solve(request, request.profile)
    if not sol.result.feasible:
        stopped = (f"the optimiser found no gait on any knots tried "
                   f"({', '.join(f'{a},{b}: {s}' for (a, b), s in knot_trials)}; binding "
                   f"{', '.join(sol.result.binding) or '-'})")
        return _infeasible(request, sol, stopped, time.perf_counter() - t0)
    search = _Search(request)
    stopped = "validated" if search.judge_round(sol, knots, None, None) else "round budget spent"
    judged, improving = 0, False
    # Unchanged raises are not judged and do not count; each margin can be unchanged only a
    # few times before its bound, so the loop ends.
    while stopped != "validated" and (judged < request.rounds or (
            improving and judged < request.rounds + request.extra_rounds)):
        change = search.next_raise()
        if change is None:
            stopped = "no margin left to raise"
            break
        before = search.best
        outcome = search.raise_round(change, knots)
        if outcome != "unchanged":
            judged += 1
            improving = search.best != before
        stopped = "validated" if outcome == "validated" else stopped
    best = search.complete(search.best)  # the range reports every replay of the design
    return _designed(request, best, best.attempt, search.chain(), stopped, search.log,
                     time.perf_counter() - t0, knots, knot_trials)


def _name(request: SpeedRequest) -> str:
    return f"gait {request.gait} at {request.speed:.2f} m/s"


def _key(r: "_Round") -> tuple:
    return (r.verdict.score(), -r.result.cost)


def _change_row(change: Change) -> dict:
    row = {"margin": change.margin.value, "from": change.old, "to": change.new,
           "because": change.because.value, "replays": change.replays}
    if change.follows:
        row["follows"] = dict(change.follows)
    return row


def _designed(request: SpeedRequest, best: _Round, index: int, changes: list[Change], stopped: str,
              tried: list[dict], wall: float, knots: tuple[int, int],
              knot_trials: list) -> SpeedDesign:
    verdict = best.verdict
    row = verdict_row(verdict)
    raised = {k: v for c in changes for k, v in c.options().items()}
    found = ()
    if request.radii and row["checks_passed"] == row["checks_total"]:
        found = radii(plan_of(best.document), request.replay_options())
    if request.held_out:
        row["held_out"] = held_out(plan_of(best.document), options=request.replay_options()).as_dict()
    row.update({
        "feasible": True, "cost": float(best.result.cost), "round": index,
        "margins": raised, "raised": [_change_row(c) for c in changes], "stopped": stopped,
        "rounds": tried,
        "knots": {"used": list(knots), "tried": [{"knots": list(k), "status": v}
                                                 for k, v in knot_trials]},
        "radii": {r.family: {"size": r.size, "unit": r.unit, "at_least": r.at_least} for r in found},
        "solution": {"P": [float(v) for v in best.result.params],
                     "grid": [best.options.n_ds_samples, best.options.n_ss_samples]},
    })
    document = dict(best.document)
    document["design"] = {
        "profile": request.profile_name, "margins": raised, "raised": row["raised"],
        "knots": [document["solver"]["n_ss"], document["solver"]["n_ds"]],
        "split": best.options.split, "clock": "event",
        "controller": {"kind": "lqr", "delay": 0.001},
        "verdict": {k: row[k] for k in ("validated", "checks_passed", "checks_total", "ensemble",
                                        "weak_plan_fails")},
    }
    status = DesignStatus.VALIDATED if verdict.validated else DesignStatus.NOT_VALIDATED
    return SpeedDesign(gait=request.gait, speed=request.speed, status=status, document=document,
                       row=row, params=np.asarray(best.result.params),
                       grid=(best.options.n_ds_samples, best.options.n_ss_samples), wall_time=wall,
                       knots=tuple(knots))


def _infeasible(request: SpeedRequest, sol, stopped: str, wall: float) -> SpeedDesign:
    result = sol.result
    row = {"feasible": False, "validated": False, "stopped": stopped,
           "optimiser": {"status": result.status.value, "binding": list(result.binding),
                         "worst": {k: v for k, v in result.solve_margins.items() if math.isfinite(v)}}}
    return SpeedDesign(gait=request.gait, speed=request.speed, status=DesignStatus.INFEASIBLE,
                       document=None, row=row, params=np.asarray(result.params),
                       grid=(result.options.n_ds_samples, result.options.n_ss_samples), wall_time=wall)


__all__ = ["DesignStatus", "ROUNDS", "SpeedDesign", "SpeedRequest", "design_speed", "verdict_row"]
