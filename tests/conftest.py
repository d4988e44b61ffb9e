"""Shared fixtures: the optimised gait files the validator's tests replay."""

import optimise  # noqa: F401  (first: it limits BLAS to one thread before numpy loads)
import pytest

from gaitspec import gait_file_name
from optimise.gaitfile import gait_document, write_gait_file
from optimise.parameters import DEFAULT_ROBOT
from optimise.problem import PAPER, ROBUST, WALKABLE, GaitProblem
from optimise.sweep import solve_speed
from validate.gaitfile import load_gait_file

#: The paper-profile test speeds: gait 1 at 0.5 m/s (the main job), gait 2 at 0.8 m/s.
VALIDATION_CASES = {1: 0.5, 2: 0.8}


def _write_optimised(out, gait: int, speed: float, options, *, feasible: bool = False,
                     warm=None, warm_grid=None, layout=None):
    """Optimise ``gait`` at ``speed`` with ``options`` (on ``layout``'s knots, default the
    paper's) from the shipped seeds (after ``warm`` = (speed, P) on ``warm_grid`` if given) and
    write the gait file ``out`` (asserting the result is feasible if ``feasible``)."""
    sol = solve_speed(DEFAULT_ROBOT, gait, speed, options=options, warm=warm, warm_grid=warm_grid,
                      layout=layout)
    if feasible:
        assert sol.result.feasible, sol.result.status
    problem = GaitProblem(DEFAULT_ROBOT, gait, speed, layout=layout, options=sol.result.options)
    write_gait_file(out, gait_document(problem, sol.result))
    return out


@pytest.fixture(scope="session")
def optimised_gaits(tmp_path_factory):
    """A directory with gait1_v0.500.json and gait2_v0.800.json, optimised from the shipped seeds."""
    out = tmp_path_factory.mktemp("optimised_gaits")
    for gait, speed in VALIDATION_CASES.items():
        _write_optimised(out / gait_file_name(gait, speed), gait, speed, PAPER)
    return out


@pytest.fixture(scope="session")
def gait1_path(optimised_gaits):
    """The paper-profile gait file of gait 1 at 0.5 m/s (the main job's gait)."""
    return optimised_gaits / gait_file_name(1, 0.5)


@pytest.fixture(scope="session")
def gait1(gait1_path):
    """That gait file, loaded by the validator (``GaitPlan`` is frozen: safe to share)."""
    return load_gait_file(gait1_path)


def _robust_gait(tmp_path_factory, gait: int, speed: float):
    out = tmp_path_factory.mktemp("robust_gaits") / gait_file_name(gait, speed, "robust")
    return _write_optimised(out, gait, speed, ROBUST, feasible=True)


#: The robust profile's test speeds: gait 1 at 0.5 m/s; gait 2 at 0.6 m/s, the nearest speed to
#: its paper-profile test speed, 0.8 m/s, at which it is feasible (not at 0.65-0.8 m/s).
ROBUST_CASES = {1: 0.5, 2: 0.6}


@pytest.fixture(scope="session")
def robust_gait1_path(tmp_path_factory):
    """Gait 1 at 0.5 m/s with the robust profile's design margins (``optimise --profile robust``),
    optimised from the shipped seeds: a replay that walks all 6 steps, so the base that the
    failure cases are compared with (seconds)."""
    return _robust_gait(tmp_path_factory, 1, ROBUST_CASES[1])


@pytest.fixture(scope="session")
def robust_gait2_path(tmp_path_factory):
    """Gait 2 at 0.6 m/s with the robust profile's design margins, from the shipped seeds."""
    return _robust_gait(tmp_path_factory, 2, ROBUST_CASES[2])


@pytest.fixture(scope="session")
def walkable_gait1_path(tmp_path_factory):
    """Gait 1 at 0.5 m/s with the walkable profile, the default one (the main job's gait)."""
    out = tmp_path_factory.mktemp("walkable_gaits") / "gait1_v0.500_walkable.json"
    return _write_optimised(out, 1, 0.5, WALKABLE, feasible=True)


def write_optimised(out, gait: int, speed: float, options, *, feasible: bool = False,
                    warm=None, warm_grid=None, layout=None):
    """``_write_optimised`` for the test modules (the validated-range regression)."""
    return _write_optimised(out, gait, speed, options, feasible=feasible, warm=warm,
                            warm_grid=warm_grid, layout=layout)


@pytest.fixture(scope="session")
def dask_client():
    """A Dask client on a 2-worker LocalCluster (optimise.cluster), shared by the tests that run
    chains on it (about 2 s to start)."""
    from optimise.cluster import dask_client as start

    with start(workers=2) as client:
        yield client
