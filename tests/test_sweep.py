"""The continuation sweep: each speed warm-started from its converged neighbour, on the solve grid
that neighbour needed, reaches the optimum a cold solve from the shipped seeds reaches."""

import pytest

from optimise.parameters import DEFAULT_ROBOT
from optimise.problem import PAPER
from optimise.sweep import solve_speed, sweep, sweep_gait

SPEEDS = [0.40, 0.42, 0.44]   # gait 2: the seed at 0.45 converged on a refined grid
SAME_OPTIMUM = 0.01           # relative cost: the same optimum means the same cost within 1 %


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


def test_separate_direction_chains_give_the_sequential_continuation():
    # Gait 1's seeds span 0.10-0.85 m/s, centre 0.475: 0.48 starts, one speed on each side, each
    # direction its own chain in sweep().
    speeds = [0.46, 0.48, 0.50]
    sequential = sweep_gait(DEFAULT_ROBOT, 1, speeds, options=PAPER, progress=False)
    chains = sweep(DEFAULT_ROBOT, [1], speeds, options=PAPER, progress=False)[1]
    assert [s.start for s in chains] == [s.start for s in sequential]
    assert [s.result.cost for s in chains] == [s.result.cost for s in sequential]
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


# --- The continuation's control flow past a failure, on a scripted solver -------------------

def _scripted_solution(gait, speed, feasible, params, cost=1.0):
    import numpy as np

    from optimise.solver import SolveResult, SolveStatus
    from optimise.sweep import SpeedSolution
    status = SolveStatus.FEASIBLE if feasible else SolveStatus.INFEASIBLE
    result = SolveResult(status=status, params=np.full(3, params), cost=cost, iterations=1,
                         evaluations=1, wall_time=0.0, message="", margins={"torque": 0.0},
                         solve_margins={"torque": 0.0 if feasible else -0.5}, binding=(),
                         options=PAPER)
    return SpeedSolution(gait=gait, speed=speed, result=result, start="scripted", wall_time=0.0,
                         starts_tried=1)


def _scripted_sweep(monkeypatch, speeds, feasible_when, cost_of=lambda v, w: 1.0):
    """sweep_gait with solve_speed replaced: ``feasible_when(speed, warm_speed)`` decides, and
    ``cost_of(speed, warm_speed)`` gives the cost."""
    import optimise.sweep as sweep_module
    calls = []

    def scripted(robot, gait, speed, *, options, warm=None, cold=True, layout=None,
                 previous=None, warm_grid=None, perturbation=None):
        warm_speed = None if warm is None else warm[0]
        calls.append((speed, warm_speed, cold))
        return _scripted_solution(gait, speed, feasible_when(speed, warm_speed), speed,
                                  cost_of(speed, warm_speed))

    monkeypatch.setattr(sweep_module, "solve_speed", scripted)
    monkeypatch.setattr(sweep_module, "load_seeds", lambda layout: {speeds[0]: None, speeds[-1]: None})
    return sweep_gait(DEFAULT_ROBOT, 2, speeds, options=PAPER, progress=False), calls


def test_past_a_failure_each_speed_starts_from_the_failed_neighbour(monkeypatch):
    speeds = [0.5, 0.6, 0.7, 0.8, 0.9]   # starts at 0.7 (the seeds' centre)
    out, calls = _scripted_sweep(monkeypatch, speeds, lambda v, w: v < 0.75)
    assert [s.result.feasible for s in out] == [True, True, True, False, False]
    # 0.8 fails from the feasible 0.7 with every cold start; 0.9 is tried once, from 0.8's point.
    assert (0.8, 0.7, True) in calls and (0.9, 0.8, False) in calls
    assert not any(c[0] == 0.9 and c[1] == 0.7 for c in calls)


def test_the_inward_pass_fills_a_gap_from_its_far_side(monkeypatch):
    speeds = [0.5, 0.6, 0.7, 0.8, 0.9, 1.0]   # starts at 0.7 or 0.8 (centre 0.75)
    # 0.8 and 0.9 fail when approached from below and succeed from above, as gait 2's 0.68-0.72
    # m/s do; 1.0 succeeds from any start.
    def feasible(v, w):
        return v < 0.75 or v > 0.95 or (w is not None and w > v)
    out, calls = _scripted_sweep(monkeypatch, speeds, feasible)
    assert all(s.result.feasible for s in out), [(s.speed, s.result.feasible) for s in out]
    inward = [c for c in calls if c[1] is not None and c[1] > c[0] > 0.75]
    assert inward == [(0.9, 1.0, False), (0.8, 0.9, False)]
    # A solution replaced by the inward pass counts the starts of both looks.
    assert out[3].starts_tried == 2 and out[4].starts_tried == 2


def test_without_the_inward_pass_the_gap_would_stay(monkeypatch):
    # The same script with the inward pass unable to help (failing from either side).
    speeds = [0.5, 0.6, 0.7, 0.8, 0.9, 1.0]
    out, _ = _scripted_sweep(monkeypatch, speeds, lambda v, w: v < 0.75 or v > 0.95)
    assert [s.result.feasible for s in out] == [True, True, True, False, False, True]


def test_a_costlier_branch_between_cheaper_neighbours_is_left_from_the_cheaper_side(monkeypatch):
    # Upward from 0.8, 0.9 and 1.0 land on costlier branches (costs 3 and 5) unless started from
    # above, on the cheap one (cost 1); the second look walks the cheap branch back inward: 1.0
    # is costlier than both neighbours, and once it is cheap, so is 0.9.
    speeds = [0.5, 0.6, 0.7, 0.8, 0.9, 1.0, 1.1]   # starts at 0.8 (centre of the seeds 0.5-1.1)
    def cost(v, w):
        if w is not None and w > v:
            return 1.0
        return {0.9: 3.0, 1.0: 5.0}.get(v, 1.0)
    out, calls = _scripted_sweep(monkeypatch, speeds, lambda v, w: True, cost)
    assert [s.result.cost for s in out] == [1.0] * 7
    assert (1.0, 1.1, False) in calls and (0.9, 1.0, False) in calls
    assert out[5].starts_tried == 2


def test_a_cost_bump_without_a_cheaper_branch_stays(monkeypatch):
    speeds = [0.5, 0.6, 0.7, 0.8, 0.9, 1.0, 1.1]
    out, _ = _scripted_sweep(monkeypatch, speeds, lambda v, w: True,
                             lambda v, w: 5.0 if v == 1.0 else 1.0)
    assert [s.result.cost for s in out] == [1.0, 1.0, 1.0, 1.0, 1.0, 5.0, 1.0]
    assert out[5].starts_tried == 2   # looked at again, from 1.1, and kept
