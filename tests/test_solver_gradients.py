"""The solver's batched finite-difference gradients against an independent reference.

Both of the solver's modes are checked: forward differences with the cost's gradient through
its torques (the closed-form split's default) and central differences (the constrained
split's). The reference is a Richardson-extrapolated central difference, (4 D(h/2) - D(h)) / 3
with truncation error O(h^4), of the cost and constraints as ``evaluate`` returns them, taken one
point at a time (not the solver's batched code path, nor ``GaitProblem.cost_gradient``).
"""

import dataclasses

import numpy as np
import pytest

from optimise.layout import GaitLayout
from optimise.parameters import DEFAULT_ROBOT
from optimise.problem import COST_SCALE, GaitProblem
from optimise.seeds import load_seeds
from optimise.solver import FD_STEP_FORWARD, _Cached

REFERENCE_STEP = 1e-4  # scaled variables: Richardson truncation ~1e-12, rounding ~1e-12
#: The scaled gradients have entries of order 1 to 10; the solver's central difference at
#: FD_STEP agrees with the reference to ~1e-6 (truncation h^2 f'''/6, f''' up to ~1e6).
GRADIENT_TOLERANCE = 1e-5
#: Forward constraint columns: truncation h g''/2 at h = 1e-8 with g'' up to ~1e4 (measured
#: 4.7e-5 for gait 1 at 0.5 m/s, 1.4e-5 for gait 2 at 0.8 m/s).
FORWARD_JACOBIAN_TOLERANCE = 1e-4
MODES = [pytest.param(False, id="forward"), pytest.param(True, id="central")]


def _seeded_problem(gait, speed):
    problem = GaitProblem(DEFAULT_ROBOT, gait, speed, layout=GaitLayout.for_gait(gait))
    seeds = load_seeds(problem.layout)
    return problem, seeds[min(seeds, key=lambda v: abs(v - speed))] / problem.layout.scale


def _richardson_column(fun, z, j):
    """d fun / d z_j by (4 D(h/2) - D(h)) / 3, D(h) the central difference of step h."""
    e = np.zeros(len(z))
    e[j] = REFERENCE_STEP
    central = lambda step: (fun(z + step) - fun(z - step)) / (2 * np.max(step))  # noqa: E731
    return (4 * central(e / 2) - central(e)) / 3


@pytest.mark.parametrize("central", MODES)
@pytest.mark.parametrize("gait, speed", [(1, 0.5), (2, 0.8)])
def test_batched_cost_gradient_matches_a_richardson_reference(gait, speed, central):
    problem, z = _seeded_problem(gait, speed)
    cached = _Cached(problem, "cost", np.ones(1, bool), central=central)
    cost = lambda x: float(problem.evaluate(x * problem.layout.scale).cost) / COST_SCALE  # noqa: E731
    reference = np.array([_richardson_column(cost, z, j) for j in range(len(z))])
    np.testing.assert_allclose(cached.grad(z), reference, rtol=0, atol=GRADIENT_TOLERANCE)


@pytest.mark.parametrize("central", MODES)
@pytest.mark.parametrize("gait, speed", [(1, 0.5), (2, 0.8)])
def test_batched_constraint_jacobian_matches_one_point_differences(gait, speed, central):
    problem, z = _seeded_problem(gait, speed)
    g = lambda x: problem.evaluate(x * problem.layout.scale).stacked()  # noqa: E731
    cached = _Cached(problem, "cost", np.ones(g(z).shape, bool), central=central)  # every one
    jac = cached.cons_jac(z)
    tolerance = GRADIENT_TOLERANCE if central else FORWARD_JACOBIAN_TOLERANCE
    for j in (0, len(z) // 2, len(z) - 1):  # first, middle and last parameter
        np.testing.assert_allclose(jac[:, j], _richardson_column(g, z, j), rtol=0,
                                   atol=tolerance, err_msg=f"column {j}")


def test_the_split_chooses_the_difference_scheme():
    closed, _ = _seeded_problem(1, 0.5)
    constrained = closed.with_options(dataclasses.replace(closed.options, split="constrained"))
    assert not _Cached(closed, "cost", np.ones(1, bool)).central
    assert _Cached(constrained, "cost", np.ones(1, bool)).central


def test_a_plain_forward_difference_of_the_cost_would_fail_the_tolerance():
    """Why the cost goes through its torques: differencing C itself at the same step is
    ~100x less accurate (its curvature), so the reference test above can tell them apart."""
    problem, z = _seeded_problem(1, 0.5)
    n, step = len(z), FD_STEP_FORWARD
    batch = problem.evaluate((z[None] + np.vstack([np.zeros(n), step * np.eye(n)]))
                             * problem.layout.scale)
    cost = lambda x: float(problem.evaluate(x * problem.layout.scale).cost) / COST_SCALE  # noqa: E731
    reference = np.array([_richardson_column(cost, z, j) for j in range(n)])
    plain = (batch.cost[1:] - batch.cost[0]) / step / COST_SCALE
    through_torques = problem.cost_gradient(batch, step) / COST_SCALE
    assert np.max(np.abs(plain - reference)) > 10 * GRADIENT_TOLERANCE
    assert np.max(np.abs(through_torques - reference)) < GRADIENT_TOLERANCE
