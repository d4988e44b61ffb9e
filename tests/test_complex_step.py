"""Complex-step derivatives (optimise.complex_step) against independent references.

The helpers are checked against numpy's real functions on real input and against their
derivatives written out by hand; the whole problem's Jacobian (cost and every constraint)
against a Richardson-extrapolated central difference taken one point at a time in real
arithmetic, (4 D(h/2) - D(h)) / 3, whose truncation error is O(h^4).
"""

import dataclasses
import warnings

import numpy as np
import pytest

from optimise import complex_step as cs
from optimise.parameters import DEFAULT_ROBOT
from optimise.problem import DERIVATIVES, WALKABLE, GaitProblem, ProblemOptions
from optimise.seeds import load_seeds
from optimise.solver import solve

REFERENCE_STEP = 1e-4  # scaled variables: Richardson truncation and rounding ~1e-10 of a column
#: Agreement asked of the complex-step Jacobian, relative to each column's largest entry (the
#: reference's own error is ~1e-8 of it at most, measured).
JACOBIAN_TOLERANCE = 1e-6
#: The real part of a complex-step evaluation is the value itself, but for rounding in complex
#: arithmetic (scaled constraint units, ~1).
VALUE_TOLERANCE = 1e-10

rng = np.random.default_rng(20261221)


# --- helpers ------------------------------------------------------------------------------

def test_helpers_are_numpys_functions_on_real_input():
    x, y = rng.normal(size=50), rng.normal(size=50)
    assert np.array_equal(cs.atan2(y, x), np.arctan2(y, x))
    assert np.array_equal(cs.hypot(x, y), np.hypot(x, y))
    assert np.array_equal(cs.maximum(x, y), np.maximum(x, y))
    v = rng.normal(size=(10, 3))
    assert np.array_equal(cs.norm(v), np.linalg.norm(v, axis=-1))
    assert cs.as_array([1, 2]).dtype == float
    assert cs.zeros((2,), np.ones(2)).dtype == float


def test_complex_input_stays_complex():
    z = np.array([1.0 + 1e-30j])
    assert np.iscomplexobj(cs.as_array(z))
    assert cs.zeros((3,), np.ones(2), z).dtype == complex
    assert cs.dtype_of(1.0, z) is complex and cs.dtype_of(1.0, 2.0) is float


def _d(fun, x):
    """d fun / dx at real x by the complex step."""
    return cs.derivative(fun(x + 1j * cs.STEP))


def test_helper_derivatives_match_their_formulas():
    x, y = rng.uniform(-2, 2, 40), rng.uniform(-2, 2, 40)
    r2 = x**2 + y**2
    np.testing.assert_allclose(_d(lambda t: cs.atan2(y, t), x), -y / r2, rtol=1e-13)
    np.testing.assert_allclose(_d(lambda t: cs.atan2(t, x), y), x / r2, rtol=1e-13)
    np.testing.assert_allclose(_d(lambda t: cs.hypot(t, y), x), x / np.sqrt(r2), rtol=1e-13)
    v = np.stack([x, y], -1)
    np.testing.assert_allclose(_d(lambda t: cs.norm(np.stack([t, y], -1)), x),
                               x / np.linalg.norm(v, axis=-1), rtol=1e-13)
    assert np.array_equal(_d(lambda t: cs.maximum(t, y), x), (x >= y).astype(float))


def test_angles_across_the_branch_cut_keep_their_derivative():
    # atan2 jumps by 2 pi across the negative x axis; its derivative does not.
    y = np.array([1e-9, -1e-9])
    np.testing.assert_allclose(_d(lambda t: cs.atan2(t, -1.0), y), [-1.0, -1.0], rtol=1e-12)


# --- the whole problem ------------------------------------------------------------------------

def _problem(gait, speed, options):
    problem = GaitProblem(DEFAULT_ROBOT, gait, speed, options=options)
    seeds = load_seeds(problem.layout)
    return problem, seeds[min(seeds, key=lambda v: abs(v - speed))] / problem.layout.scale


def _values(problem, z):
    ev = problem.evaluate(z * problem.layout.scale)
    return np.concatenate([np.asarray(ev.cost)[..., None], ev.stacked()], -1)


def _richardson(problem, z):
    """(n, 1 + m): d [cost, constraints] / d z_j, row j, one real point at a time."""
    rows = []
    for j in range(len(z)):
        e = np.zeros(len(z))
        e[j] = REFERENCE_STEP
        central = lambda s, j=j: (_values(problem, z + s) - _values(problem, z - s)) / (2 * s[j])  # noqa: E731
        rows.append((4 * central(e / 2) - central(e)) / 3)
    return np.array(rows)


# The constrained split is only piecewise smooth (its active set changes between points), so a
# difference stencil across a change has no derivative to agree with; it is left out here.
@pytest.mark.parametrize("split", ["closed_form", "limit_weighted"])
@pytest.mark.parametrize("base", [
    pytest.param(ProblemOptions(), id="paper"), pytest.param(WALKABLE, id="walkable"),
    # the torque reserves the design loop raises: in double support and just after lift-off
    pytest.param(dataclasses.replace(WALKABLE, ds_torque_margin=0.05, liftoff_torque_margin=0.05),
                 id="raised")])
@pytest.mark.parametrize("gait, speed", [(1, 0.5), (2, 0.8)])
def test_jacobian_matches_a_richardson_reference(gait, speed, base, split):
    problem, z = _problem(gait, speed, dataclasses.replace(base, split=split))
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a complex value cast to real would drop its step
        batch = _values(problem, cs.directions(z))
    exact = cs.derivative(batch)
    reference = _richardson(problem, z)
    scale = np.max(np.abs(reference), axis=1, keepdims=True)
    assert np.max(np.abs(exact - reference) / scale) <= JACOBIAN_TOLERANCE
    np.testing.assert_allclose(np.real(batch), np.broadcast_to(_values(problem, z), batch.shape),
                               rtol=0, atol=VALUE_TOLERANCE)


def test_a_jacobian_with_one_step_dropped_is_caught():
    # The check above can fail: a batch whose step is lost in one column (as a cast to real
    # would lose it) disagrees with the reference there.
    problem, z = _problem(1, 0.5, ProblemOptions())
    exact = cs.derivative(_values(problem, cs.directions(z)))
    exact[3] = 0.0
    reference = _richardson(problem, z)
    scale = np.max(np.abs(reference), axis=1, keepdims=True)
    assert np.max(np.abs(exact - reference) / scale) > JACOBIAN_TOLERANCE


def test_derivatives_option_is_checked():
    assert DERIVATIVES == ("differences", "complex_step")
    with pytest.raises(ValueError, match=r"derivatives must be one of \('differences', "
                                         r"'complex_step'\), got 'exact'"):
        ProblemOptions(derivatives="exact")


@pytest.mark.parametrize("gait, speed", [(1, 0.5), (2, 0.8)])
def test_solver_reaches_the_same_optimum_with_either_derivative(gait, speed):
    costs = {}
    for how in DERIVATIVES:
        problem, z = _problem(gait, speed, ProblemOptions(derivatives=how))
        result = solve(problem, z * problem.layout.scale)
        assert result.feasible, (how, result.message)
        costs[how] = result.cost
    assert costs["complex_step"] == pytest.approx(costs["differences"], rel=1e-4)
