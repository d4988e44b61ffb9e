"""The solver's batched central-difference gradient against an independent reference.

The reference is a Richardson-extrapolated central difference, (4 D(h/2) - D(h)) / 3 with
truncation error O(h^4), taken one point at a time (not the solver's batched code path).
"""

import numpy as np
import pytest

from optimise.layout import GaitLayout
from optimise.parameters import DEFAULT_ROBOT
from optimise.problem import COST_SCALE, GaitProblem
from optimise.seeds import load_seeds
from optimise.solver import _Cached

REFERENCE_STEP = 1e-4  # scaled variables: Richardson truncation ~1e-12, rounding ~1e-12
#: The scaled gradients have entries of order 1 to 10; the solver's central difference at
#: FD_STEP agrees with the reference to ~1e-6 (truncation h^2 f'''/6, f''' up to ~1e6).
GRADIENT_TOLERANCE = 1e-5


def _seeded_problem(gait, speed):
    problem = GaitProblem(DEFAULT_ROBOT, gait, speed, layout=GaitLayout.for_gait(gait))
    seeds = load_seeds(problem.layout)
    return problem, seeds[min(seeds, key=lambda v: abs(v - speed))] / problem.layout.scale


def _reference_gradient(problem, z):
    def cost(x):
        return float(problem.evaluate(x * problem.layout.scale).cost) / COST_SCALE

    def central(h):
        steps = h * np.eye(len(z))
        return np.array([(cost(z + e) - cost(z - e)) / (2 * h) for e in steps])

    return (4 * central(REFERENCE_STEP / 2) - central(REFERENCE_STEP)) / 3


@pytest.mark.parametrize("gait, speed", [(1, 0.5), (2, 0.8)])
def test_batched_cost_gradient_matches_a_richardson_reference(gait, speed):
    problem, z = _seeded_problem(gait, speed)
    cached = _Cached(problem, "cost", np.ones(1, bool))
    np.testing.assert_allclose(cached.grad(z), _reference_gradient(problem, z),
                               rtol=0, atol=GRADIENT_TOLERANCE)


@pytest.mark.parametrize("gait, speed", [(1, 0.5), (2, 0.8)])
def test_batched_constraint_jacobian_matches_one_point_differences(gait, speed):
    problem, z = _seeded_problem(gait, speed)
    g0 = problem.evaluate(z * problem.layout.scale).stacked()
    cached = _Cached(problem, "cost", np.ones(g0.shape, bool))  # every constraint
    jac = cached.cons_jac(z)
    g = lambda x: problem.evaluate(x * problem.layout.scale).stacked()  # noqa: E731
    h = REFERENCE_STEP
    for j in (0, len(z) // 2, len(z) - 1):  # first, middle and last parameter
        e = np.zeros(len(z))
        e[j] = h
        reference = (4 * (g(z + e / 2) - g(z - e / 2)) / h - (g(z + e) - g(z - e)) / (2 * h)) / 3
        np.testing.assert_allclose(jac[:, j], reference, rtol=0, atol=GRADIENT_TOLERANCE,
                                   err_msg=f"column {j}")
