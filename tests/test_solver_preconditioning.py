"""The solver's Gauss-Newton preconditioning (``optimise.solver.gauss_newton_map``) and its stall
monitor (``optimise.solver._StallMonitor``, on scripted iterates).

Three things about the preconditioning are checked, each by an expression the solver does not use:
- the cost residuals square and sum to the cost that ``evaluate`` integrates (Eq. 8);
- the map M whitens the Gauss-Newton Hessian 2 J^T J built here from one-point Richardson
  differences of the residuals (not the solver's batched forward differences);
- a solve in the mapped variables ends at the same optimum as one in the plain scaled variables,
  in fewer SQP iterations (deterministic counts, not timings).
"""

import numpy as np
import pytest

from optimise.layout import GaitLayout
from optimise.parameters import DEFAULT_ROBOT
from optimise.problem import COST_SCALE, GaitProblem
from optimise.seeds import load_seeds, rescale_to_speed
from optimise.solver import FEASIBILITY_TOL, GAUSS_NEWTON_REGULARISATION, gauss_newton_map, solve

REFERENCE_STEP = 1e-4  # scaled variables: Richardson truncation and rounding both ~1e-12
#: The Hessian the map encodes, M^-T M^-1, against the reference, relative to its largest entry:
#: the solver's forward-difference Jacobian (step 1e-6) carries a truncation error h r''/2
#: (measured 2.3e-5 of the largest entry, gait 1 at 0.5 m/s). M^T H M itself is compared more
#: loosely: the map stretches the flat directions by up to 1/sqrt(1e-6) (the regularisation),
#: which magnifies those errors (measured 1.1e-3).
ENCODED_HESSIAN_RTOL = 1e-4
WHITENING_TOLERANCE = 1e-2
#: Same optimum: both solves stop at FTOL 1e-6 on the scaled cost, i.e. ~0.001 N^2*m*s.
SAME_COST_RTOL = 1e-4


def _seeded(gait, speed):
    problem = GaitProblem(DEFAULT_ROBOT, gait, speed, layout=GaitLayout.for_gait(gait))
    seeds = load_seeds(problem.layout)
    nearest = min(seeds, key=lambda v: abs(v - speed))
    return problem, rescale_to_speed(problem.layout, seeds[nearest], nearest, speed)


@pytest.mark.parametrize("gait, speed", [(1, 0.5), (2, 0.8)])
def test_cost_residuals_square_to_the_cost(gait, speed):
    problem, params = _seeded(gait, speed)
    rng = np.random.default_rng(4)
    batch = params[None, :] * (1.0 + 0.01 * rng.standard_normal((3, len(params))))
    batch = np.clip(batch, problem.layout.lower, problem.layout.upper)
    ev = problem.evaluate(batch)
    residuals = problem.cost_residuals(ev)
    assert residuals.shape == (3, 6 * (problem.options.n_ds_samples + problem.options.n_ss_samples))
    np.testing.assert_allclose(np.sum(residuals**2, -1), ev.cost, rtol=1e-12)


@pytest.mark.parametrize("gait, speed", [(1, 0.5), (2, 0.8)])
def test_gauss_newton_map_whitens_the_gauss_newton_hessian(gait, speed):
    problem, params = _seeded(gait, speed)
    z = params / problem.layout.scale
    residual = lambda x: problem.cost_residuals(problem.evaluate(x * problem.layout.scale))  # noqa: E731
    columns = []
    for j in range(len(z)):
        e = np.zeros(len(z))
        e[j] = REFERENCE_STEP
        central = lambda step: (residual(z + step) - residual(z - step)) / (2 * np.max(step))  # noqa: E731
        columns.append((4 * central(e / 2) - central(e)) / 3)
    jac = np.array(columns)                                  # (n, m_r)
    hess = 2.0 * jac @ jac.T / COST_SCALE
    hess += GAUSS_NEWTON_REGULARISATION * np.trace(hess) / len(z) * np.eye(len(z))
    mapping = gauss_newton_map(problem, z)
    inverse = np.linalg.inv(mapping)
    np.testing.assert_allclose(inverse.T @ inverse, hess, rtol=0,
                               atol=ENCODED_HESSIAN_RTOL * np.max(np.abs(hess)))
    whitened = mapping.T @ hess @ mapping
    np.testing.assert_allclose(whitened, np.eye(len(z)), rtol=0, atol=WHITENING_TOLERANCE)
    # The map is not a mere rescaling: the Hessian it whitens is far from diagonal.
    scale = np.sqrt(np.diag(hess))
    assert np.max(np.abs(hess / np.outer(scale, scale) - np.eye(len(z)))) > 0.5


def test_a_non_finite_residual_falls_back_to_the_plain_variables(monkeypatch):
    # Torques can be non-finite inside the bounds (outside the model's domain): then no map,
    # and the solve runs in the scaled variables as without preconditioning.
    problem, params = _seeded(1, 0.5)
    z = params / problem.layout.scale
    real = GaitProblem.cost_residuals  # on the class: the solve's tightened problems are others
    monkeypatch.setattr(GaitProblem, "cost_residuals", lambda self, ev: real(self, ev) * np.nan)
    assert gauss_newton_map(problem, z) is None
    fallback = solve(problem, params)
    monkeypatch.undo()
    plain = solve(problem, params, precondition=False)
    assert fallback.cost == plain.cost and fallback.iterations == plain.iterations


def test_preconditioned_continuation_step_reaches_the_same_optimum_in_fewer_iterations():
    # Gait 2, 0.52 -> 0.54 m/s, as the sweep's continuation does it (measured when the
    # preconditioning was added: 49 SQP iterations in the plain variables, 21 preconditioned).
    problem, params = _seeded(2, 0.52)
    base = solve(problem, params)
    assert base.feasible
    step = GaitProblem(DEFAULT_ROBOT, 2, 0.54, layout=problem.layout, options=base.options)
    start = rescale_to_speed(step.layout, base.params, 0.52, 0.54)
    # Without the written-sample tightening, whose amounts follow each path's own shortfalls.
    plain = solve(step, start, precondition=False, backoff_rounds=0)
    mapped = solve(step, start, precondition=True, backoff_rounds=0)
    assert plain.status is mapped.status and plain.options == mapped.options
    assert min(mapped.solve_margins.values()) >= -FEASIBILITY_TOL
    assert min(plain.solve_margins.values()) >= -FEASIBILITY_TOL
    assert mapped.cost == pytest.approx(plain.cost, rel=SAME_COST_RTOL)
    assert mapped.iterations < plain.iterations


# --- The stall monitor, on scripted iterates ---------------------------------------------

class _Iterates:
    """Stands in for the solver's evaluation cache: the monitor reads mode, working, _f, _g."""

    def __init__(self, mode="cost"):
        self.mode = mode
        self.working = np.array([True, True, False])
        self._f, self._g = 1.0, np.zeros(3)


def _feed(monitor, cached, points):
    """Feed (cost, constraints) iterates; the iteration at which the run is ended, or None."""
    from types import SimpleNamespace
    for k, (f, g) in enumerate(points, start=1):
        cached._f, cached._g = f, np.asarray(g, float)
        try:
            monitor(SimpleNamespace(x=np.array([0.0, max(0.0, -min(g))])))
        except StopIteration:
            return k
    return None


def test_the_stall_monitor_ends_a_run_without_progress_and_spares_one_with_it():
    from optimise.solver import STALL_ITERATIONS, _StallMonitor
    cached = _Iterates()
    flat = [(1.0, [0.0, 0.0, 0.0])] * (STALL_ITERATIONS + 5)
    assert _feed(_StallMonitor(cached), cached, flat) == STALL_ITERATIONS + 1
    descending = [(1.0 - 0.01 * k, [0.0, 0.0, 0.0]) for k in range(3 * STALL_ITERATIONS)]
    assert _feed(_StallMonitor(cached), cached, descending) is None
    # Zigzagging violations that never beat their best for STALL_ITERATIONS steps: ended.
    zigzag = [(1.0, [-0.1 - 0.05 * (k % 2), 0.0, 0.0]) for k in range(3 * STALL_ITERATIONS)]
    assert _feed(_StallMonitor(cached), cached, zigzag) is not None


def test_the_stall_monitor_judges_the_working_set_only():
    # Iterates meeting the working set at falling cost while an outside constraint (index 2) is
    # violated are progress: SLSQP is converging on the problem it was given.
    from optimise.solver import STALL_ITERATIONS, _StallMonitor
    cached = _Iterates()
    points = [(1.0 - 0.01 * k, [0.0, 0.0, -0.5]) for k in range(3 * STALL_ITERATIONS)]
    assert _feed(_StallMonitor(cached), cached, points) is None


def test_the_stall_monitor_reads_the_slack_in_the_feasibility_phase():
    from optimise.solver import STALL_ITERATIONS, _StallMonitor
    cached = _Iterates("feasibility")
    shrinking = [(0.0, [-0.5 * 0.9**k, 0.0, 0.0]) for k in range(3 * STALL_ITERATIONS)]
    assert _feed(_StallMonitor(cached), cached, shrinking) is None
    stuck = [(0.0, [-0.5, 0.0, 0.0])] * (2 * STALL_ITERATIONS)
    assert _feed(_StallMonitor(cached), cached, stuck) == STALL_ITERATIONS + 1
