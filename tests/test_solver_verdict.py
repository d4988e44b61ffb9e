"""optimise.solver's verdict on the written samples, and the tightening that earns it.

Gait 1 at 0.5 m/s with the paper's constraints, from its shipped seed: its optimum on the solve
grid takes a joint torque past its limit between solve samples, so the untightened solve must
not be called feasible, and the tightened one must hold every per-sample constraint on the
written and fine samples.
"""

import numpy as np
import pytest

from optimise import solver
from optimise.layout import GaitLayout
from optimise.parameters import DEFAULT_ROBOT
from optimise.problem import PAPER, GaitProblem
from optimise.seeds import load_seeds
from optimise.solver import BACKOFF_BUFFER, WRITTEN_SAMPLE_TOL, SolveStatus, solve, tightening, written_margins

SPEED = 0.5
COST_CHANGE = 0.01  # the tightening costs less than 1 % here


@pytest.fixture(scope="module")
def problem():
    return GaitProblem(DEFAULT_ROBOT, 1, SPEED, options=PAPER)


@pytest.fixture(scope="module")
def start():
    seeds = load_seeds(GaitLayout.for_gait(1))
    return seeds[min(seeds, key=lambda v: abs(v - SPEED))]


@pytest.fixture(scope="module")
def untightened(problem, start):
    return solve(problem, start, backoff_rounds=0)


def test_a_limit_exceeded_between_solve_samples_is_not_feasible(untightened):
    assert untightened.status is SolveStatus.RECHECK_FAILED and not untightened.feasible
    assert untightened.written_margins["torque"] < -solver.FEASIBILITY_TOL
    assert "torque" in untightened.binding and untightened.backoff == {}
    # On the solve samples themselves it holds.
    assert min(untightened.solve_margins.values()) >= -solver.FEASIBILITY_TOL


def test_the_tightening_covers_each_shortfall_on_the_solve_samples_around_it(problem, untightened):
    grid = problem.with_options(untightened.options)
    params = untightened.params
    offsets = tightening(grid, params)
    assert ("torque", "ss") in offsets or ("torque", "ds") in offsets
    solve_blocks = grid.sampled(params)
    limits = grid.with_options(grid.options.without_margins())
    covered = np.zeros(0, bool)
    for checked in (limits.on_written_grid(params), limits.with_options(limits.options.refined(4))):
        for key, block in checked.sampled(params).items():
            short = -block.values > WRITTEN_SAMPLE_TOL
            if not short.any():
                continue
            s_solve, offset = solve_blocks[key].s, offsets[key]
            for row, col in zip(*np.nonzero(short), strict=True):
                s = block.s[row]
                # The solve samples on both sides of the short sample (or on it).
                left = s_solve[s_solve <= s + 1e-12]
                right = s_solve[s_solve >= s - 1e-12]
                sides = (np.argmax(s_solve == left[-1]) if left.size else 0,
                         np.argmax(s_solve == right[0]) if right.size else len(s_solve) - 1)
                need = -block.values[row, col] + BACKOFF_BUFFER
                covered = np.append(covered, all(offset[i, col] >= need - 1e-15 for i in sides))
    assert covered.size and covered.all()
    # Nothing is tightened where nothing falls short: far fewer entries than the block's.
    for key, offset in offsets.items():
        assert np.count_nonzero(offset) < offset.size / 2, key


def test_the_tightened_solve_holds_on_every_written_sample(problem, start, untightened):
    result = solve(problem, start)
    assert result.status is SolveStatus.FEASIBLE
    held = written_margins(problem.with_options(result.options), result.params)
    assert min(held.values()) >= -WRITTEN_SAMPLE_TOL and held == result.written_margins
    assert result.backoff["torque"] > 1e-3
    assert result.cost == pytest.approx(untightened.cost, rel=COST_CHANGE)


def test_a_tightening_that_loses_the_solve_leaves_the_point_before_it(problem, start, untightened,
                                                                        monkeypatch):
    real = solver.tightening
    monkeypatch.setattr(solver, "tightening",  # asks more than any torque can give
                        lambda p, x: {k: v * 0 + 50.0 for k, v in real(p, x).items()})
    result = solve(problem, start, backoff_rounds=1)
    assert result.status is SolveStatus.RECHECK_FAILED
    assert result.cost == pytest.approx(untightened.cost, rel=1e-9)
