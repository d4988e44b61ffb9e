"""Shared fixtures: the gait files the validator's tests replay. They are committed files, never
fresh solves, so that a test's verdict cannot tip on how a machine's BLAS rounds a solve:

- the paper profile's optima of gait 1 at 0.5 m/s and gait 2 at 0.8 m/s (``tests/data``, written
  by ``optimise --profile paper`` and compacted as the designer writes its gait files);
- the designed walkable gaits of the committed validated range (``reports/gaits``, written by
  ``design range``).
"""

from pathlib import Path

import pytest

import optimise  # noqa: F401  (first: it limits BLAS to one thread before numpy loads)
from gaitspec import gait_file_name
from validate.gaitfile import load_gait_file

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "tests" / "data"
DESIGNED = ROOT / "reports" / "gaits"
#: The paper-profile test speeds: gait 1 at 0.5 m/s (the main job's speed), gait 2 at 0.8 m/s.
VALIDATION_CASES = {1: 0.5, 2: 0.8}
#: The designed walkable gaits the validator's tests replay: gait 1 at the main job's speed, and
#: gait 2 at a speed its nominal robot walks.
WALKABLE_CASES = {1: 0.5, 2: 0.7}


def paper_gait_path(gait: int) -> Path:
    return DATA / (gait_file_name(gait, VALIDATION_CASES[gait]) + ".gz")


def designed_gait_path(gait: int, speed: float) -> Path:
    return DESIGNED / (gait_file_name(gait, speed, "walkable") + ".gz")


def _gait_file_fixtures(name: str, path: Path, what: str):
    """The session fixtures of one committed gait file (``what``): ``{name}_path``, its path,
    and ``{name}``, the file loaded by the validator (``GaitPlan`` is frozen: safe to share)."""
    def path_fixture():
        return path

    def plan_fixture():
        return load_gait_file(path)

    path_fixture.__doc__ = f"The {what}."
    plan_fixture.__doc__ = f"The {what}, loaded by the validator."
    return (pytest.fixture(scope="session", name=f"{name}_path")(path_fixture),
            pytest.fixture(scope="session", name=name)(plan_fixture))


gait1_path, gait1 = _gait_file_fixtures(
    "gait1", paper_gait_path(1), "paper-profile gait file of gait 1 at 0.5 m/s")
gait2_path, gait2 = _gait_file_fixtures(
    "gait2", paper_gait_path(2), "paper-profile gait file of gait 2 at 0.8 m/s")
walkable_gait1_path, walkable_gait1 = _gait_file_fixtures(
    "walkable_gait1", designed_gait_path(1, WALKABLE_CASES[1]),
    "designed walkable gait 1 at 0.5 m/s (``validate --gait 1 --speed 0.5``, make demo)")
walkable_gait2_path, walkable_gait2 = _gait_file_fixtures(
    "walkable_gait2", designed_gait_path(2, WALKABLE_CASES[2]), "designed walkable gait 2 at 0.7 m/s")


def _perfect_replay_fixture(gait: int):
    """The module fixture ``synthetic_gait{gait}``: (plan, trace), the designed walkable gait
    ``gait`` and its perfect replay (tests/synthetic_traces.py) of the requesting module's
    ``STEPS`` steps."""
    def replay_fixture(request):
        from synthetic_traces import synthetic_trace

        plan = load_gait_file(designed_gait_path(gait, WALKABLE_CASES[gait]))
        return plan, synthetic_trace(plan, request.module.STEPS)

    replay_fixture.__doc__ = (f"The designed walkable gait {gait} and its perfect replay of the "
                              "module's STEPS steps: (plan, trace).")
    return pytest.fixture(scope="module", name=f"synthetic_gait{gait}")(replay_fixture)


synthetic_gait1 = _perfect_replay_fixture(1)
synthetic_gait2 = _perfect_replay_fixture(2)


@pytest.fixture(scope="session")
def dask_client():
    """A Dask client on a 2-worker LocalCluster (optimise.cluster), shared by the tests that run
    chains on it (about 2 s to start)."""
    from optimise.cluster import dask_client as start

    with start(workers=2) as client:
        yield client
