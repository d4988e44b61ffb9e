"""The multi-start solve's own contracts: which result is better, and on which grid a start runs.

The solves themselves (warm, secant and cold starts along a continuation) are exercised through
``optimise.sweep`` in test_sweep.py.
"""

from types import SimpleNamespace

from optimise.multistart import SpeedSolution, _on_grid, better
from optimise.parameters import DEFAULT_ROBOT
from optimise.problem import PAPER, GaitProblem


def _result(feasible, cost=0.0, worst=0.0):
    return SimpleNamespace(feasible=feasible, cost=cost, solve_margins={"torque": worst, "zmp": 1.0})


def test_feasible_beats_infeasible_then_lower_cost_then_least_violated():
    assert better(None, _result(False, worst=-5.0))
    assert better(_result(False), _result(True, cost=900.0))
    assert not better(_result(True, cost=900.0), _result(False))
    assert better(_result(True, cost=900.0), _result(True, cost=899.0))
    assert not better(_result(True, cost=900.0), _result(True, cost=900.0))  # a tie keeps the first
    assert better(_result(False, worst=-0.2), _result(False, worst=-0.1))
    assert not better(_result(False, worst=-0.1), _result(False, worst=-0.2))


def test_a_start_runs_on_its_neighbours_grid_only_when_that_is_finer():
    problem = GaitProblem(DEFAULT_ROBOT, 1, 0.5, options=PAPER)
    n_ds, n_ss = PAPER.n_ds_samples, PAPER.n_ss_samples
    assert _on_grid(problem, None) is problem
    assert _on_grid(problem, (n_ds, n_ss)) is problem
    assert _on_grid(problem, (n_ds // 2 + 1, n_ss // 2 + 1)) is problem
    finer = _on_grid(problem, (2 * n_ds - 1, 2 * n_ss - 1))
    assert (finer.options.n_ds_samples, finer.options.n_ss_samples) == (2 * n_ds - 1, 2 * n_ss - 1)
    assert finer.speed == problem.speed and finer.gait == problem.gait


def test_the_starts_are_counted_in_words():
    solution = lambda n: SpeedSolution(gait=1, speed=0.5, result=None, start="cold",  # noqa: E731
                                       wall_time=0.0, starts_tried=n)
    assert solution(1).starts_text == "1 start" and solution(3).starts_text == "3 starts"
