"""SQP solution of one gait at one speed (scipy's SLSQP), with an honest verdict.

Variables are scaled, ``z = P / layout.scale``, so that every entry is of order one; the cost is
divided by ``problem.COST_SCALE``; constraints are already scaled (``optimise.problem``).

Gradients are finite differences in z, with all points evaluated in **one** vectorised call of
``GaitProblem.evaluate`` (P with a leading batch axis), which costs a few single evaluations
instead of one per point. Every quantity inside an evaluation is exact to rounding (closed forms
throughout, no nested differences), so small steps give clean derivatives.

- Closed-form split: **forward** differences, n + 1 points, step ``FD_STEP_FORWARD``. The cost's
  gradient is taken through its torques (``GaitProblem.cost_gradient``): a forward difference of
  the cost itself errs by ~6e-4 (its curvature reaches ~1e5 in scaled variables), through the
  torques by ~2e-6, as central differences do. Constraint columns err by up to ~5e-5.
- Constrained split: **central** differences, 2n + 1 points, step ``FD_STEP``. That split is only
  piecewise smooth (its active set changes between samples), and forward differences lost five of
  gait 1's feasible speeds with it.
- ``ProblemOptions(derivatives="complex_step")``: exact derivatives of the cost, every
  constraint and the Gauss-Newton residuals by the complex step (``optimise.complex_step``),
  n complex points in one call, with either split.

Strategy (feasibility first, then the cost):

1. feasibility: from the start point, minimise the largest constraint violation s (SLSQP on the
   variables (z, s): minimise s subject to ``g(z) + s >= 0``, ``s >= 0``), which ends on a point
   that meets every constraint exactly when one exists nearby;
2. optimality: SLSQP on the sthenic cost subject to every constraint, from that point;
3. verdict: converged; every constraint holds on the solve grid within ``FEASIBILITY_TOL``; the
   paper's constraints (design margins off) hold within ``WRITTEN_SAMPLE_TOL`` on every sample
   the gait file will contain and on the grid ``RECHECK_FACTOR`` times finer; the design margins
   hold there within ``RECHECK_TOL``. Otherwise "infeasible", "not converged" or "recheck
   failed", naming the families that bind.

Between solve samples a spline can take a limit past its bound (a torque by up to 1 %). Once the
design margins hold on the fine grid (refining the solve grid where they do not), wherever the
written or fine samples fall short the per-sample constraints at the solve samples on both sides
are tightened by the shortfall (a back-off, ``GaitProblem(backoff=...)``) and the solve repeated
from its point, up to ``MAX_BACKOFF_ROUNDS`` times. A design margin is a reserve inside a limit,
for the replay's feedback, and is held on the solve grid: held between samples as well, the swing
clearance profile leaves no walkable gait (docs/decisions.md).
"""

from __future__ import annotations

import dataclasses
import enum
import time
from dataclasses import dataclass

import numpy as np
from scipy.linalg import solve_triangular
from scipy.optimize import Bounds, minimize

from . import complex_step
from .problem import COST_SCALE, FAMILIES, GaitProblem, ProblemOptions

FD_STEP = 1e-6            # in scaled variables: central-difference error ~1e-12, rounding ~1e-10
FD_STEP_FORWARD = 1e-8    # truncation h g''/2 and rounding eps g/h balance here (larger and
                          # smaller steps both give larger errors)
FEASIBILITY_TOL = 1e-4    # scaled constraint units: what "holds" means (e.g. 0.01 % of a limit)
RECHECK_FACTOR = 4        # re-check on a grid four times finer than the solve grid
RECHECK_TOL = 1e-2        # scaled: between solve samples a design margin may be eaten by 1 %
WRITTEN_SAMPLE_TOL = 1e-6  # scaled: the paper's constraints on written samples (1e-6 of a limit)
BACKOFF_BUFFER = 1e-5     # scaled: added to each shortfall, so that the next solve clears it
#: scaled: each tightening is rounded up to a whole number of these. Two paths to one optimum
#: leave shortfalls that differ in their last digits; unrounded, each tightens its own problem
#: and ends at its own optimum, a relative 1e-6 apart in cost, so that the verdict's figures
#: depend on the machine's rounding. Rounded, both tighten the same problem; 1e-4 of a limit is
#: far below anything physical.
BACKOFF_QUANTUM = 1e-4
MAX_BACKOFF_ROUNDS = 4    # tightened solves tried on one grid before it is refined
MAX_ITER = 400
FEASIBILITY_MAX_ITER = 150  # a start this far from feasible after 150 SQP steps is abandoned
FTOL = 1e-6               # on the scaled cost (~1): 1e-6 of a typical 1000 N^2*m*s is 0.001
#: A converged solve is polished: SLSQP again from its point with this much tighter a goal,
#: for at most POLISH_MAX_ITER steps, and its best feasible point kept if no costlier. At FTOL
#: the last digits of the cost (about 1e-6 relative) depend on the path the iterates took, and
#: so on the machine's rounding; polished, two paths to one optimum agree far below that.
POLISH_FTOL = 1e-11
POLISH_MAX_ITER = 100
MAX_RESTARTS = 3          # SLSQP restarts from the best feasible point after a failed run
RESTART_MIN_GAIN = 1e-4   # relative cost gain that makes another restart worth it
MAX_REFINEMENTS = 2       # solve-grid doublings allowed when the fine re-check fails
WORKING_SET_MARGIN = 0.5  # scaled: constraints this far from their bound join the working set
MAX_WORKING_SET_ROUNDS = 5
STALL_ITERATIONS = 30     # SQP steps without progress that end a run (_StallMonitor); a longer
                          # wait gave the same verdicts, only later (docs/decisions.md)
STALL_VIOLATION_GAIN = 0.01  # relative drop of the largest violation that counts as progress
GAUSS_NEWTON_STEP = 1e-6  # scaled: forward step of the residual Jacobian (a preconditioner
                          # needs ~1e-3 relative accuracy, not the gradient's)
GAUSS_NEWTON_REGULARISATION = 1e-6  # of the Gauss-Newton Hessian's mean eigenvalue, added to it
                          # so that its Cholesky factor exists; small enough not to distort the
                          # model (larger values were slower, docs/decisions.md)


class SolveStatus(str, enum.Enum):
    FEASIBLE = "feasible"              # converged, and holds on the written and fine samples
    INFEASIBLE = "infeasible"          # no point satisfying every constraint was found
    NOT_CONVERGED = "not_converged"    # feasible point, but SLSQP did not report convergence
    RECHECK_FAILED = "recheck_failed"  # converged on the solve grid, violated between samples


@dataclass(frozen=True)
class SolveResult:
    """Outcome of ``solve``. params: P (n,); cost: C_W (N^2*m*s); margins: smallest scaled
    margin per constraint family on the fine re-check grid (negative: violated); written_margins:
    the same for the paper's per-sample constraints on the written and fine samples
    (``written_margins``); binding: the families violated or within ``FEASIBILITY_TOL`` of their
    bound; backoff: the largest tightening per family the solve used (scaled)."""

    status: SolveStatus
    params: np.ndarray
    cost: float
    iterations: int
    evaluations: int
    wall_time: float
    message: str
    margins: dict[str, float]
    solve_margins: dict[str, float]
    binding: tuple[str, ...]
    options: ProblemOptions
    written_margins: dict[str, float] = dataclasses.field(default_factory=dict)
    backoff: dict[str, float] = dataclasses.field(default_factory=dict)

    @property
    def feasible(self) -> bool:
        return self.status is SolveStatus.FEASIBLE


class _Cached:
    """Evaluations of the problem in scaled variables, shared between SLSQP's callbacks.

    mode "cost": variables z, objective cost / COST_SCALE, constraints g(z).
    mode "feasibility": variables (z, s), objective s, constraints g(z) + s.
    """

    def __init__(self, problem: GaitProblem, mode: str, working: np.ndarray, *,
                 central: bool | None = None):
        self.problem, self.mode, self.working = problem, mode, working
        # Central differences where the problem is only piecewise smooth (module docstring).
        self.central = problem.options.split == "constrained" if central is None else central
        self.scale = problem.layout.scale
        self.n = problem.layout.n_params
        self._x = None
        self._jx = None
        self.evaluations = 0
        self.best_z, self.best_f = None, np.inf  # lowest-cost point meeting every constraint

    def _values(self, ev):
        return ev.cost / COST_SCALE, ev.stacked()

    def _remember(self, z, f, g):
        if np.min(g) >= -FEASIBILITY_TOL and f < self.best_f:
            self.best_z, self.best_f = z.copy(), float(f)

    def _point(self, x):
        z = x[: self.n]
        if self._x is None or not np.array_equal(z, self._x):
            ev = self.problem.evaluate(z * self.scale)
            self.evaluations += 1
            self._x, (self._f, self._g) = z.copy(), self._values(ev)
            self._remember(z, self._f, self._g)
        return self._f, self._g

    def _jacobian(self, x):
        z = x[: self.n]
        if self._jx is None or not np.array_equal(z, self._jx):
            exact = self.problem.options.derivatives == "complex_step"
            f, g, self._df, self._dg = (self._complex_step if exact else self._differences)(z)
            self._x, self._f, self._g = z.copy(), f[0], g[0]
            self._remember(z, self._f, self._g)
            self._jx = z.copy()
        return self._df, self._dg

    def _complex_step(self, z):
        """(f, g) of the batch (row 0 the value at z) and the exact df (n,), dg (m, n)."""
        ev = self.problem.evaluate(complex_step.directions(z) * self.scale)
        self.evaluations += 1
        f, g = self._values(ev)
        return (np.real(f), np.real(g), complex_step.derivative(f),
                complex_step.derivative(g).T)

    def _differences(self, z):
        """(f, g) of the batch (row 0 at z) and the finite-difference df (n,), dg (m, n)."""
        n = self.n
        step = FD_STEP if self.central else FD_STEP_FORWARD
        eye = step * np.eye(n)
        rows = [np.zeros(n), eye, -eye] if self.central else [np.zeros(n), eye]
        ev = self.problem.evaluate((z[None, :] + np.vstack(rows)) * self.scale)
        self.evaluations += 1
        f, g = self._values(ev)
        if self.central:
            return (f, g, (f[1:n + 1] - f[n + 1:]) / (2 * step),
                    ((g[1:n + 1] - g[n + 1:]) / (2 * step)).T)
        return f, g, self.problem.cost_gradient(ev, step) / COST_SCALE, ((g[1:] - g[0]) / step).T

    def fun(self, x):
        if self.mode == "feasibility":
            return float(x[-1])
        return float(self._point(x)[0])

    def grad(self, x):
        if self.mode == "feasibility":
            out = np.zeros(len(x))
            out[-1] = 1.0
            return out
        return self._jacobian(x)[0]

    def all_constraints(self, x):
        """Every constraint (not only the working set) at x, (m,)."""
        return self._point(x)[1]

    def cons(self, x):
        g = self._point(x)[1][self.working]
        return g + x[-1] if self.mode == "feasibility" else g

    def cons_jac(self, x):
        dg = self._jacobian(x)[1][self.working]
        if self.mode == "feasibility":
            return np.hstack([dg, np.ones((dg.shape[0], 1))])
        return dg


def gauss_newton_map(problem: GaitProblem, z0: np.ndarray) -> np.ndarray | None:
    """M (n, n) with M^T H M = I, H the regularised Gauss-Newton Hessian of the scaled cost at z0.

    The cost is a sum of squares, C = sum(r**2) (``GaitProblem.cost_residuals``), so with
    J = dr/dz, H = 2 J^T J / COST_SCALE approximates its Hessian from first derivatives alone.
    In the variables y of z = z0 + M y that model is |y|^2 / 2 + linear, which is exactly SLSQP's
    initial quasi-Newton matrix (the identity): its first steps are Gauss-Newton steps instead
    of gradient steps, and it has far less curvature left to learn. None where a residual is not
    finite (outside the model's domain): the solve then runs in z.
    """
    n, scale = problem.layout.n_params, problem.layout.scale
    if problem.options.derivatives == "complex_step":
        residuals = problem.cost_residuals(problem.evaluate(complex_step.directions(z0) * scale))
        jac = complex_step.derivative(residuals)                     # (n, m_r)
    else:
        rows = np.vstack([np.zeros(n), GAUSS_NEWTON_STEP * np.eye(n)])
        residuals = problem.cost_residuals(problem.evaluate((z0[None, :] + rows) * scale))
        jac = (residuals[1:] - residuals[0]) / GAUSS_NEWTON_STEP    # (n, m_r)
    hess = 2.0 * jac @ jac.T / COST_SCALE
    if not np.all(np.isfinite(hess)):
        return None
    hess += GAUSS_NEWTON_REGULARISATION * max(np.trace(hess) / n, 1e-12) * np.eye(n)
    chol = np.linalg.cholesky(hess)
    return solve_triangular(chol, np.eye(n), lower=True).T


class _StallMonitor:
    """SLSQP callback that ends a run making no progress (``StopIteration``).

    Progress is judged on the problem SLSQP is solving, the working set: an iterate meeting it
    (within FEASIBILITY_TOL) at a cost lower by RESTART_MIN_GAIN relative than any before, or an
    iterate whose largest working-set violation is lower by STALL_VIOLATION_GAIN relative than
    any before (in mode "feasibility": the slack s, which is that violation). A run without
    progress for STALL_ITERATIONS iterations is ended and counts as unconverged. (Judged on
    every constraint instead, it ended solves whose first round converges on the working set
    while outside constraints are still violated.)
    """

    def __init__(self, cached: "_Cached"):
        self.cached, self.iteration, self.last_progress = cached, 0, 0
        self.best_f, self.least_violation = np.inf, np.inf
        self.stalled = False

    def __call__(self, intermediate_result):
        self.iteration += 1
        c = self.cached
        if c.mode == "feasibility":
            violation, cost = float(intermediate_result.x[-1]), np.inf
        else:  # the last point evaluated with its Jacobian: the iterate SLSQP just accepted
            g = c._g[c.working]
            violation = max(0.0, -float(np.min(g))) if g.size else 0.0
            cost = float(c._f)
        if violation <= FEASIBILITY_TOL and cost < self.best_f - RESTART_MIN_GAIN * abs(cost):
            self.best_f, self.last_progress = cost, self.iteration
        elif FEASIBILITY_TOL < violation < (1.0 - STALL_VIOLATION_GAIN) * self.least_violation:
            self.least_violation, self.last_progress = violation, self.iteration
        if self.iteration - self.last_progress >= STALL_ITERATIONS:
            self.stalled = True
            raise StopIteration


class _Mapped:
    """SLSQP's view of ``_Cached`` (mode "cost") in the variables y of z = z0 + M y.

    The simple bounds on z are general linear constraints on y, (z - lower, upper - z) >= 0 on
    the finite ones; SLSQP keeps linear constraints to rounding once they hold, and z is clipped
    to its bounds before any evaluation in case a relaxed QP step leaves them.
    """

    def __init__(self, cached: _Cached, z0: np.ndarray, mapping: np.ndarray, lower, upper):
        self.cached, self.z0, self.mapping = cached, z0, mapping
        self.lower, self.upper = lower, upper
        self.has_lower, self.has_upper = np.isfinite(lower), np.isfinite(upper)
        self.bounds_jac = np.vstack([mapping[self.has_lower], -mapping[self.has_upper]])

    def z(self, y):
        return np.clip(self.z0 + self.mapping @ y, self.lower, self.upper)

    def fun(self, y):
        return self.cached.fun(self.z(y))

    def grad(self, y):
        return self.mapping.T @ self.cached.grad(self.z(y))

    def cons(self, y):
        return self.cached.cons(self.z(y))

    def cons_jac(self, y):
        return self.cached.cons_jac(self.z(y)) @ self.mapping

    def bounds(self, y):
        z = self.z0 + self.mapping @ y
        return np.concatenate([(z - self.lower)[self.has_lower], (self.upper - z)[self.has_upper]])

    def constraints(self) -> list[dict]:
        return [{"type": "ineq", "fun": self.cons, "jac": self.cons_jac},
                {"type": "ineq", "fun": self.bounds, "jac": lambda y: self.bounds_jac}]


def _run(problem: GaitProblem, x0: np.ndarray, mode: str, max_iter: int, *,
         precondition: bool = True, ftol: float = FTOL):
    """One SLSQP solve on a working set of constraints, grown until no other one is violated.

    SLSQP's own work grows with the number of constraints (it is most of a solve's time with
    all ~2000), yet at any point only a tenth of them are within WORKING_SET_MARGIN of their
    bound. The working set starts as those, is solved, and is grown by every constraint near or
    past its bound at the result until none outside it is violated.

    Mode "cost" runs (with ``precondition``) in the Gauss-Newton variables of
    ``gauss_newton_map`` at each round's start point: gait 2's 0.52-0.66 m/s continuation took
    half the SQP iterations and 2.8x less time, to the same costs.
    """
    layout = problem.layout
    lower, upper = layout.lower / layout.scale, layout.upper / layout.scale
    g0 = problem.evaluate(x0 * layout.scale).stacked()
    working = g0 < WORKING_SET_MARGIN
    if mode == "feasibility":
        slack0 = max(0.0, -float(np.min(g0)))
        x0 = np.append(x0, slack0)
        lower, upper = np.append(lower, 0.0), np.append(upper, max(1.0, 2 * slack0))
    best = None
    for _ in range(MAX_WORKING_SET_ROUNDS):
        cached = _Cached(problem, mode, working)
        if best is not None:  # every round judges points on all constraints: keep the best
            cached.best_z, cached.best_f = best.best_z, best.best_f
        mapping = gauss_newton_map(problem, x0) if mode == "cost" and precondition else None
        monitor = _StallMonitor(cached)
        if mapping is None:
            constraints = [{"type": "ineq", "fun": cached.cons, "jac": cached.cons_jac}]
            res = minimize(cached.fun, x0, jac=cached.grad, method="SLSQP",
                           bounds=Bounds(lower, upper), constraints=constraints,
                           options={"maxiter": max_iter, "ftol": ftol},
                           callback=monitor)
        else:
            mapped = _Mapped(cached, x0, mapping, lower, upper)
            res = minimize(mapped.fun, np.zeros_like(x0), jac=mapped.grad, method="SLSQP",
                           constraints=mapped.constraints(),
                           options={"maxiter": max_iter, "ftol": ftol},
                           callback=monitor)
            res.x = mapped.z(res.x)
        g = cached.all_constraints(res.x)
        slack = res.x[-1] if mode == "feasibility" else 0.0
        outside = ~working & (g + slack < -FEASIBILITY_TOL)
        if not outside.any() or monitor.stalled:
            break
        working |= g < WORKING_SET_MARGIN
        best = cached
        # A cost run that ended unconverged may have wandered off: go on from its best point.
        x0 = cached.best_z if mode == "cost" and not res.success and cached.best_z is not None else res.x
    if mode == "feasibility":
        res.x = res.x[:-1]
    return res, cached


def margins_on(problem: GaitProblem, params) -> dict[str, float]:
    return problem.evaluate(params).worst()


def solve(problem: GaitProblem, start_params, *, max_iter: int = MAX_ITER,
          skip_feasibility: bool = False, precondition: bool = True,
          backoff_rounds: int = MAX_BACKOFF_ROUNDS) -> SolveResult:
    """Minimise the cost of ``problem`` from ``start_params`` (P, not scaled).

    If the solution holds on the solve grid but its design margins do not hold on the grid
    RECHECK_FACTOR times finer, the solve is repeated from it on a grid twice as fine, up to
    MAX_REFINEMENTS times. If then the paper's constraints fall short on the written or fine
    samples, they are tightened at the solve samples around each shortfall and the solve repeated
    from the point, up to ``backoff_rounds`` times (module docstring); a tightening that loses
    the solve leaves the point before it. The grid that was finally used is in
    ``SolveResult.options``.
    """
    t0 = time.perf_counter()
    iterations = evaluations = 0
    for refinement in range(MAX_REFINEMENTS + 1):
        result = _solve_on_grid(problem, start_params, max_iter=max_iter,
                                skip_feasibility=skip_feasibility, precondition=precondition)
        iterations += result.iterations
        evaluations += result.evaluations
        if result.status is not SolveStatus.RECHECK_FAILED or _margins_hold(result) \
                or refinement == MAX_REFINEMENTS:
            break
        problem = problem.with_options(problem.options.refined(2))
        start_params, skip_feasibility = result.params, True
    # Tightening last, on the grid the margins settled: tightened on coarser grids, the path
    # through the refinements reaches other local optima.
    backoff, used = {}, {}
    for _ in range(backoff_rounds if _margins_hold(result) else 0):
        more = tightening(problem, result.params) \
            if result.status is SolveStatus.RECHECK_FAILED else {}
        if not more:
            break
        backoff = _add_backoff(backoff, more)
        # From the point, which misses the tightening by its shortfalls; if the cost phase
        # cannot recover from that, the feasibility phase first.
        for skip in (True, False):
            attempt = _solve_on_grid(problem, result.params, max_iter=max_iter, backoff=backoff,
                                     skip_feasibility=skip, precondition=precondition)
            iterations += attempt.iterations
            evaluations += attempt.evaluations
            kept = attempt.status in (SolveStatus.FEASIBLE, SolveStatus.RECHECK_FAILED)
            if kept:
                break
        if not kept:
            break
        result, used = attempt, backoff
    summary: dict[str, float] = {}
    for (family, _), offset in used.items():
        summary[family] = max(summary.get(family, 0.0), float(np.max(offset)))
    summary = {f: summary[f] for f in FAMILIES if f in summary}
    return dataclasses.replace(result, iterations=iterations, evaluations=evaluations,
                               wall_time=time.perf_counter() - t0, backoff=summary)


def _margins_hold(result: SolveResult) -> bool:
    """Whether every constraint, design margins included, holds on the fine grid within
    RECHECK_TOL (what a refinement of the solve grid is for)."""
    return all(v >= -RECHECK_TOL for v in result.margins.values())


def _checked_grids(problem: GaitProblem, params) -> tuple[GaitProblem, GaitProblem]:
    """The paper's constraints on the gait file's samples and on the grid RECHECK_FACTOR times
    finer than the solve grid."""
    limits = problem.with_options(problem.options.without_margins())
    return (limits.on_written_grid(params),
            limits.with_options(limits.options.refined(RECHECK_FACTOR)))


def written_margins(problem: GaitProblem, params) -> dict[str, float]:
    """Smallest scaled margin per family of the paper's per-sample constraints on the written
    and fine samples (``inf`` for a family without per-sample constraints)."""
    worst = dict.fromkeys(FAMILIES, float("inf"))
    for checked in _checked_grids(problem, params):
        for (family, _), block in checked.sampled(params).items():
            worst[family] = min(worst[family], float(np.min(block.values)))
    return worst


def tightening(problem: GaitProblem, params) -> dict[tuple[str, str], np.ndarray]:
    """Back-off (``GaitProblem(backoff=...)``) that would clear each shortfall of the paper's
    per-sample constraints on the written and fine samples at P: each short sample's shortfall
    plus BACKOFF_BUFFER, rounded up to BACKOFF_QUANTUM, on the same component of the solve
    samples on both sides of it (on the solve sample itself where they coincide). Empty when
    nothing falls short."""
    solve_blocks = problem.sampled(params)
    out: dict[tuple[str, str], np.ndarray] = {}
    for checked in _checked_grids(problem, params):
        for key, block in checked.sampled(params).items():
            target = solve_blocks.get(key)
            short = -block.values
            if target is None or not np.any(short > WRITTEN_SAMPLE_TOL):
                continue
            amount = np.where(short > WRITTEN_SAMPLE_TOL,
                              np.ceil((short + BACKOFF_BUFFER) / BACKOFF_QUANTUM) * BACKOFF_QUANTUM,
                              0.0)
            grid, last = target.s, len(target.s) - 1
            before = np.clip(np.searchsorted(grid, block.s, side="right") - 1, 0, last)
            after = np.minimum(before + 1, last)
            on_sample = np.isclose(block.s, grid[before], rtol=0.0, atol=1e-12) | (block.s < grid[0])
            after = np.where(on_sample, before, after)
            offset = out.setdefault(key, np.zeros(target.values.shape[-2:]))
            np.maximum.at(offset, before, amount)
            np.maximum.at(offset, after, amount)
    return out


def _add_backoff(backoff, more):
    keys = set(backoff) | set(more)
    return {k: backoff.get(k, 0.0) + more.get(k, 0.0) for k in keys}


def _solve_on_grid(problem: GaitProblem, start_params, *, max_iter: int,
                   skip_feasibility: bool, precondition: bool,
                   backoff: dict | None = None) -> SolveResult:
    """One solve on ``problem``'s grid, tightened by ``backoff``, judged on ``problem`` itself."""
    t0 = time.perf_counter()
    layout = problem.layout
    solving = problem.with_backoff(backoff) if backoff else problem
    x = np.clip(np.asarray(start_params, float), layout.lower, layout.upper) / layout.scale
    iterations = evaluations = 0
    if not skip_feasibility:
        worst = float(np.min(solving.evaluate(x * layout.scale).stacked()))
        if worst < 0.0:
            res, cached = _run(solving, x, "feasibility", min(max_iter, FEASIBILITY_MAX_ITER))
            x, iterations, evaluations = res.x, iterations + res.nit, evaluations + cached.evaluations
            if float(np.min(cached.all_constraints(res.x))) < -FEASIBILITY_TOL:
                # No feasible point near this start: the minimax point is the answer, and the
                # families at its largest violation are what stops the gait.
                return _verdict(problem, x, converged=False, message="no feasible point found "
                                "(largest violation minimised: " + str(res.message) + ")",
                                iterations=iterations, evaluations=evaluations, t0=t0)
    # SLSQP may end a run on a line-search failure; restart it from the best feasible point seen,
    # which is the answer if no run converges.
    best_z, best_f, converged = None, np.inf, False
    for _ in range(MAX_RESTARTS + 1):
        res, cached = _run(solving, x, "cost", max_iter, precondition=precondition)
        iterations, evaluations = iterations + res.nit, evaluations + cached.evaluations
        converged = bool(res.success) and float(np.min(cached.all_constraints(res.x))) >= -FEASIBILITY_TOL
        improved = cached.best_f < best_f - RESTART_MIN_GAIN * abs(cached.best_f)
        if improved:
            best_z, best_f = cached.best_z, cached.best_f
        # A run whose best point is its start would only repeat itself from there.
        if converged or best_z is None or not improved or np.array_equal(best_z, x):
            break
        x = best_z
    z = res.x if converged or best_z is None else best_z
    return _verdict(problem, z, converged=converged, message=str(res.message),
                    iterations=iterations, evaluations=evaluations, t0=t0)


def _polish(problem: GaitProblem, z: np.ndarray, *, precondition: bool):
    """(point, iterations, evaluations): the converged point ``z`` polished (``POLISH_FTOL``),
    or ``z`` itself where the polished point is costlier or violates a constraint by more than
    ``z`` does (the tolerance of "holds" is not a budget for cheaper, less feasible points)."""
    def judged(point):
        ev = problem.evaluate(point * problem.layout.scale)
        return float(ev.cost), float(np.min(ev.stacked()))

    res, cached = _run(problem, z, "cost", POLISH_MAX_ITER, precondition=precondition,
                       ftol=POLISH_FTOL)
    (cost, worst), (new_cost, new_worst) = judged(z), judged(res.x)
    if new_cost <= cost and new_worst >= min(worst, 0.0):
        return res.x, res.nit, cached.evaluations
    return z, res.nit, cached.evaluations


def _verdict(problem: GaitProblem, z, *, converged: bool, message: str, iterations: int,
             evaluations: int, t0: float) -> SolveResult:
    """Re-check the point z on the solve grid and on the fine grid, and classify it."""
    params = z * problem.layout.scale
    solve_ev = problem.evaluate(params)
    solve_margins = solve_ev.worst()
    fine = problem.with_options(problem.options.refined(RECHECK_FACTOR)).evaluate(params)
    margins = fine.worst()
    written = written_margins(problem, params)
    solve_ok = all(v >= -FEASIBILITY_TOL for v in solve_margins.values())
    fine_ok = all(v >= -RECHECK_TOL for v in margins.values()) \
        and all(v >= -WRITTEN_SAMPLE_TOL for v in written.values())
    if not solve_ok:
        status = SolveStatus.INFEASIBLE
    elif not converged:
        status = SolveStatus.NOT_CONVERGED
    elif not fine_ok:
        status = SolveStatus.RECHECK_FAILED
    else:
        status = SolveStatus.FEASIBLE
    # Most violated (or tightest) first.
    binding = tuple(sorted((f for f in FAMILIES
                            if solve_margins[f] < FEASIBILITY_TOL or margins[f] < -RECHECK_TOL
                            or written[f] < -WRITTEN_SAMPLE_TOL),
                           key=lambda f: min(solve_margins[f], margins[f], written[f])))
    return SolveResult(status=status, params=params, cost=float(solve_ev.cost),
                       iterations=int(iterations), evaluations=int(evaluations),
                       wall_time=time.perf_counter() - t0, message=message,
                       margins=margins, solve_margins=solve_margins, binding=binding,
                       options=problem.options, written_margins=written)
