"""The continuation sweep: each speed warm-started from its converged neighbour, on the solve grid
that neighbour needed, reaches the optimum a cold solve from the shipped seeds reaches."""

import pytest

from optimise.parameters import DEFAULT_ROBOT
from optimise.problem import PAPER
from optimise.sweep import solve_speed, sweep, sweep_gait

SPEEDS = [0.40, 0.42, 0.44]   # gait 2: the seed at 0.45 converged on a refined grid
SAME_OPTIMUM = 0.01           # relative cost: the "same cost within 1 %"


@pytest.fixture(scope="module")
def continuation():
    return sweep_gait(DEFAULT_ROBOT, 2, SPEEDS, options=PAPER, progress=False)


def _grid(sol):
    return (sol.result.options.n_ds_samples, sol.result.options.n_ss_samples)


def test_every_speed_is_feasible_and_warm_started_from_a_neighbour(continuation):
    assert [s.speed for s in continuation] == SPEEDS
    assert all(s.result.feasible for s in continuation), [s.result.status for s in continuation]
    # 0.44 is nearest the seeds' centre and starts cold; the others continue from it, downward.
    assert continuation[2].start.startswith("shipped seed")
    assert continuation[1].start == "warm from 0.44 m/s"
    assert continuation[0].start in ("secant from 0.44, 0.42 m/s", "warm from 0.42 m/s")
    assert all(s.starts_tried == 1 for s in continuation[:2])


def test_warm_starts_begin_on_the_neighbours_grid(continuation):
    # A grid never gets coarser along the continuation: each solve starts on its neighbour's.
    assert _grid(continuation[1]) >= _grid(continuation[2])
    assert _grid(continuation[0]) >= _grid(continuation[1])
    assert _grid(continuation[2]) > (PAPER.n_ds_samples, PAPER.n_ss_samples)


def test_continuation_reaches_the_cold_solves_optimum(continuation):
    cold = solve_speed(DEFAULT_ROBOT, 2, SPEEDS[0], options=PAPER)
    assert cold.result.feasible
    warm = continuation[0].result
    assert warm.cost == pytest.approx(cold.result.cost, rel=SAME_OPTIMUM)


def test_parallel_directions_give_the_sequential_continuation():
    # Gait 1's seeds span 0.10-0.85 m/s, centre 0.475: 0.48 starts, one speed on each side, each
    # direction its own job in sweep().
    speeds = [0.46, 0.48, 0.50]
    sequential = sweep_gait(DEFAULT_ROBOT, 1, speeds, options=PAPER, progress=False)
    parallel = sweep(DEFAULT_ROBOT, [1], speeds, options=PAPER, processes=2, progress=False)[1]
    assert [s.start for s in parallel] == [s.start for s in sequential]
    assert [s.result.cost for s in parallel] == [s.result.cost for s in sequential]
    assert sequential[0].start == sequential[2].start == "warm from 0.48 m/s"


def test_a_secant_through_a_change_of_branch_is_dropped(continuation):
    """A secant predictor extrapolated from two unrelated points is not solved from."""
    here, before = continuation[1], continuation[2]   # 0.42 and 0.44 m/s, both feasible
    grid = _grid(here)
    # The same two points, but the earlier one moved far away, as across a branch switch.
    far = before.result.params + 40.0 * (before.result.params - here.result.params)
    kept = solve_speed(DEFAULT_ROBOT, 2, 0.40, options=PAPER, warm=(0.42, here.result.params),
                       previous=(0.44, before.result.params), warm_grid=grid)
    dropped = solve_speed(DEFAULT_ROBOT, 2, 0.40, options=PAPER, warm=(0.42, here.result.params),
                          previous=(0.44, far), warm_grid=grid)
    assert kept.start == "secant from 0.44, 0.42 m/s" and kept.result.feasible
    assert dropped.start == "warm from 0.42 m/s" and dropped.result.feasible
    assert dropped.starts_tried == 1
