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


def _richardson_column(fun, z, j):
    """d fun / d z_j by (4 D(h/2) - D(h)) / 3, D(h) the central difference of step h."""
    e = np.zeros(len(z))
    e[j] = REFERENCE_STEP
    central = lambda step: (fun(z + step) - fun(z - step)) / (2 * np.max(step))  # noqa: E731
    return (4 * central(e / 2) - central(e)) / 3


@pytest.mark.parametrize("gait, speed", [(1, 0.5), (2, 0.8)])
def test_batched_cost_gradient_matches_a_richardson_reference(gait, speed):
    problem, z = _seeded_problem(gait, speed)
    cached = _Cached(problem, "cost", np.ones(1, bool))
    cost = lambda x: float(problem.evaluate(x * problem.layout.scale).cost) / COST_SCALE  # noqa: E731
    reference = np.array([_richardson_column(cost, z, j) for j in range(len(z))])
    np.testing.assert_allclose(cached.grad(z), reference, rtol=0, atol=GRADIENT_TOLERANCE)


@pytest.mark.parametrize("gait, speed", [(1, 0.5), (2, 0.8)])
def test_batched_constraint_jacobian_matches_one_point_differences(gait, speed):
    problem, z = _seeded_problem(gait, speed)
    g = lambda x: problem.evaluate(x * problem.layout.scale).stacked()  # noqa: E731
    cached = _Cached(problem, "cost", np.ones(g(z).shape, bool))  # every constraint
    jac = cached.cons_jac(z)
    for j in (0, len(z) // 2, len(z) - 1):  # first, middle and last parameter
        np.testing.assert_allclose(jac[:, j], _richardson_column(g, z, j), rtol=0,
                                   atol=GRADIENT_TOLERANCE, err_msg=f"column {j}")
