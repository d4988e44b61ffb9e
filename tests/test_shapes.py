"""optimise.shapes: which problems it solves, from which starts, and the document it writes.

The solves are scripted (``solve_speed`` replaced by a fake that returns a shipped seed at once,
with a verdict chosen per case), so these tests check what the module does with the solver's
answers, not the answers themselves (``python -m optimise.shapes`` gives those).
"""

import dataclasses
import json

import numpy as np
import pytest

import optimise.shapes as shapes
from optimise.layout import GaitLayout
from optimise.multistart import SpeedSolution
from optimise.parameters import DEFAULT_ROBOT
from optimise.problem import FAMILIES, PAPER, GaitProblem, landing_velocity
from optimise.seeds import load_seeds
from optimise.solver import SolveResult, SolveStatus

SEEDS = {g: load_seeds(GaitLayout.for_gait(g)) for g in (1, 2)}


def _seed(gait):
    """The shipped seed nearest 0.9 m/s: what the fake solves answer with."""
    seeds = SEEDS[gait]
    return seeds[min(seeds, key=lambda v: abs(v - 0.9))]


ROW_KEYS = {"fixed_ds", "slow_landing", "options", "status", "feasible", "cost", "t_ds",
            "landing_velocity", "binding", "worst_margin", "worst_family", "solve_worst_margin",
            "start", "starts_tried"}


class FakeSolves:
    """Stands in for ``multistart.solve_speed``: records each call and answers with the shipped
    seed nearest 0.9 m/s, feasible unless the double support is fixed (then 2 % short on
    torque on the re-check grid, 1 % on the solve grid), at a cost that counts the calls;
    ``interrupt_at``: the call that raises Ctrl-C."""

    def __init__(self, interrupt_at=None):
        self.calls, self.interrupt_at = [], interrupt_at

    def __call__(self, robot, gait, speed, *, options, warm=None, warm_grid=None, **more):
        self.calls.append({"gait": gait, "speed": speed, "options": options, "warm": warm,
                           "warm_grid": warm_grid})
        if len(self.calls) == self.interrupt_at:
            raise KeyboardInterrupt
        params = _seed(gait) + 1e-9 * len(self.calls)
        fixed = np.isfinite(options.max_ds_duration)
        margins = {f: 0.5 for f in FAMILIES}
        margins.update(torque=-0.02 if fixed else 0.0)
        result = SolveResult(status=SolveStatus.INFEASIBLE if fixed else SolveStatus.FEASIBLE,
                             params=params, cost=100.0 * len(self.calls), iterations=1,
                             evaluations=1, wall_time=0.01, message="scripted", margins=margins,
                             solve_margins={**margins, "torque": margins["torque"] / 2},
                             binding=("torque",),
                             options=dataclasses.replace(options, n_ss_samples=61))
        return SpeedSolution(gait=gait, speed=speed, result=result, start="scripted start",
                             wall_time=0.01, starts_tried=2)


@pytest.fixture
def fake(monkeypatch):
    solves = FakeSolves()
    monkeypatch.setattr(shapes, "solve_speed", solves)
    return solves


def test_each_gait_has_the_four_cases_of_the_paper_problem():
    for gait, t_ds in ((1, 0.12), (2, 0.04)):
        cases = {c.name(gait): c.options(gait) for c in shapes.CASES}
        assert cases == {
            "free": PAPER,
            "free, slow landing": dataclasses.replace(PAPER, max_landing_speed=0.1),
            f"T_DS = {t_ds:.2f} s": dataclasses.replace(PAPER, min_ds_duration=t_ds,
                                                        max_ds_duration=t_ds),
            f"T_DS = {t_ds:.2f} s, slow landing": dataclasses.replace(
                PAPER, min_ds_duration=t_ds, max_ds_duration=t_ds, max_landing_speed=0.1)}
        # The slow landing bounds the landing contact of either gait (gait 2's heel too).
        for c in shapes.CASES:
            assert c.options(gait).landing_limit(gait) == (0.1 if c.slow_landing else np.inf)
    assert shapes.SPEED == 0.9 and shapes.LANDING_SPEED == 0.1


def test_every_case_is_solved_at_0_9_m_s_warm_from_the_case_it_adds_to(fake):
    doc = shapes.solve_shapes()
    assert [(c["gait"], c["speed"]) for c in fake.calls] == [(1, 0.9)] * 4 + [(2, 0.9)] * 4
    for offset, gait in ((0, 1), (4, 2)):
        calls = fake.calls[offset:offset + 4]
        assert [c["options"] for c in calls] == [c.options(gait) for c in shapes.CASES]
        free, free_slow, fixed, fixed_slow = calls
        assert free["warm"] is None
        # The free optimum starts its slow landing and the fixed shape; the fixed shape its own.
        params = [_seed(gait) + 1e-9 * (offset + k + 1) for k in range(4)]
        for call, parent in ((free_slow, 0), (fixed, 0), (fixed_slow, 2)):
            assert call["warm"][0] == 0.9 and np.array_equal(call["warm"][1], params[parent])
            assert call["warm_grid"] == (PAPER.n_ds_samples, 61)
    assert set(doc["gaits"]) == {"1", "2"}


def test_the_document_is_complete_and_its_rows_read_the_solves(fake):
    doc = shapes.solve_shapes()
    assert doc["speed"] == 0.9 and doc["landing_speed_limit"] == 0.1
    assert doc["paper_t_ds"] == {"1": 0.12, "2": 0.04}
    assert list(doc["scales"]) == list(FAMILIES)
    for gait, rows in doc["gaits"].items():
        assert list(rows) == [c.name(int(gait)) for c in shapes.CASES]
        for k, (case, row) in enumerate(zip(shapes.CASES, rows.values(), strict=True)):
            assert set(row) == ROW_KEYS
            assert (row["fixed_ds"], row["slow_landing"]) == (case.fixed_ds, case.slow_landing)
            assert row["feasible"] is (not case.fixed_ds)
            assert row["status"] == ("infeasible" if case.fixed_ds else "feasible")
            assert row["worst_margin"] == (-0.02 if case.fixed_ds else 0.0)
            assert row["solve_worst_margin"] == (-0.01 if case.fixed_ds else 0.0)
            assert row["worst_family"] == "torque" and row["binding"] == ["torque"]
            assert row["cost"] == 100.0 * (4 * (int(gait) - 1) + k + 1)
            assert row["start"] == "scripted start" and row["starts_tried"] == 2
        # The double support and the landing velocity are the solved point's.
        problem = GaitProblem(DEFAULT_ROBOT, int(gait), 0.9)
        traj = problem.evaluate(_seed(int(gait)) + 1e-9 * (4 * (int(gait) - 1) + 1)).trajectory
        free = rows["free"]
        assert free["options"] == {}
        assert free["t_ds"] == pytest.approx(float(traj.t_ds), abs=1e-4)
        expected = landing_velocity(DEFAULT_ROBOT, int(gait), traj.landing_q, traj.landing_dq_minus)
        assert free["landing_velocity"] == pytest.approx(list(expected), abs=1e-3)
    t_ds = doc["paper_t_ds"]["2"]
    assert doc["gaits"]["2"][f"T_DS = {t_ds:.2f} s, slow landing"]["options"] == {
        "min_ds_duration": 0.04, "max_landing_speed": 0.1, "max_ds_duration": 0.04}
    json.dumps(doc, allow_nan=False)   # plain JSON: no infinite option leaks in


def test_the_command_writes_the_document_atomically_with_a_line_per_solve(fake, monkeypatch,
                                                                          tmp_path, capsys):
    written = []
    real = shapes.write_json_atomic
    monkeypatch.setattr(shapes, "write_json_atomic",
                        lambda path, doc: written.append(path) or real(path, doc))
    out = tmp_path / "reports" / "paper_shapes.json"
    assert shapes.main(["--out", str(out)]) == 0
    assert written == [out]
    doc = json.loads(out.read_text())
    assert set(doc["gaits"]) == {"1", "2"} and all(len(r) == 4 for r in doc["gaits"].values())
    assert list(tmp_path.joinpath("reports").iterdir()) == [out]   # no temporary file left
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 8
    assert err[0].startswith("shapes [1/8] gait 1, free: feasible C=100.0 binding torque")
    assert err[7].startswith("shapes [8/8] gait 2, T_DS = 0.04 s, slow landing: infeasible")


def test_ctrl_c_stops_the_command_and_leaves_the_old_document(monkeypatch, tmp_path, capsys):
    monkeypatch.setattr(shapes, "solve_speed", FakeSolves(interrupt_at=3))
    out = tmp_path / "paper_shapes.json"
    out.write_text('{"old": true}\n')
    assert shapes.main(["--out", str(out)]) == shapes.EXIT_INTERRUPTED == 130
    assert json.loads(out.read_text()) == {"old": True}
    assert list(tmp_path.iterdir()) == [out]
    err = capsys.readouterr().err
    assert "interrupted after 2 of 8 solves" in err and "not written" in err
    assert "Traceback" not in err
