"""optimise.envelope: the starts each speed is solved from, the choice of the cheapest feasible
point, and the committed envelope (reports/envelope.json) against every other feasible point of
the paper's problem that the project holds."""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pytest

from optimise import envelope as E
from optimise.layout import GaitLayout
from optimise.multistart import SpeedSolution
from optimise.parameters import DEFAULT_ROBOT
from optimise.problem import PAPER
from optimise.reproduction import GOLDEN_TABLE, PAPER_SHAPES, STUDY_TABLE
from optimise.solver import (
    FEASIBILITY_TOL,
    RECHECK_FACTOR,
    RECHECK_TOL,
    WRITTEN_SAMPLE_TOL,
    SolveResult,
    SolveStatus,
    written_margins,
)

REPORTS = Path(__file__).resolve().parents[1] / "reports"
ENVELOPE = REPORTS / "envelope.json"
SWEEP = REPORTS / "feasibility.json"   # make sweep: Fig. 8's continuation on the 0.02 m/s grid
#: N^2*m*s: the document writes costs to 0.1.
COST_WRITTEN = 0.05 + 1e-9
#: The rows solved again from their own point: gait 2 at the paper's shape speed, where the
#: seeds' optimum is far above the envelope, and gait 1 in the middle of its range.
RESOLVED_ROWS = [(2, "0.90"), (1, "0.50")]


def _result(layout: GaitLayout, options, *, step_length=0.4, fraction=0.2, cost=100.0,
            status=SolveStatus.FEASIBLE, tag=0.0) -> SolveResult:
    params = np.full(layout.n_params, tag)
    params[layout.slices["step_length"]] = step_length
    params[layout.slices["ds_fraction"]] = fraction
    return SolveResult(status=status, params=params, cost=cost, iterations=1, evaluations=1,
                       wall_time=0.0, message="scripted", margins={}, solve_margins={"torque": 0.0},
                       binding=(), options=options)


def _drive(chain, answer):
    """Run a chain (``optimise.chains``) against ``answer(request) -> SolveResult``: its requests
    and what it returned."""
    requests = []
    try:
        request = chain.send(None)
        while True:
            requests.append(request)
            result = answer(request, len(requests) - 1)
            request = chain.send(SpeedSolution(gait=request.gait, speed=request.speed, result=result,
                                               start="scripted", wall_time=0.0, starts_tried=1))
    except StopIteration as stop:
        return requests, stop.value


def test_the_profile_walks_out_from_the_cold_points_double_support_each_from_the_last_that_held():
    layout = GaitLayout.for_gait(2)
    step_time = 0.4 / 0.6
    infeasible_at = 0.075   # this fraction's solve finds no point: the walk goes on from 0.11's

    def answer(request, k):
        if k == 0:   # the cold solve
            assert request.warm is None and request.cold
            return _result(layout, request.options, fraction=0.2, tag=-1.0)
        t = request.options.max_ds_duration
        fraction = t / step_time if math.isfinite(t) else 0.2
        bad = math.isclose(fraction, infeasible_at)
        return _result(layout, request.options, fraction=fraction, tag=float(k),
                       status=SolveStatus.INFEASIBLE if bad else SolveStatus.NOT_CONVERGED)

    requests, found = _drive(E.speed_chain(DEFAULT_ROBOT, 2, 0.6), answer)
    fixed = [r for r in requests[1:] if math.isfinite(r.options.max_ds_duration)]
    fractions = [round(r.options.max_ds_duration / step_time, 6) for r in fixed]
    assert fractions == [0.16, 0.11, 0.075, 0.05, 0.033, 0.022, 0.015, 0.01, 0.24, 0.36, 0.5]
    assert all(r.options.min_ds_duration == r.options.max_ds_duration and not r.cold for r in fixed)
    starts = [r.warm[1][-1] for r in fixed]   # the tag: which solve each started from
    assert starts[:4] == [-1.0, 1.0, 2.0, 2.0]   # 0.05 from 0.11's point, past the failed 0.075
    assert starts[8] == -1.0                     # the upward walk from the cold point again
    # No paper-shape candidate away from its speed; then the space-filling starts, free.
    free = requests[1 + len(fixed):]
    assert len(free) == E.SPACE_FILLING_STARTS
    assert all(r.options == PAPER and not r.cold for r in free)
    assert [c.label.split(" (")[0] for c in found][:2] == ["cold, scripted",
                                                            f"T_DS fixed at {0.16 * step_time:.4f} s"]


def test_the_papers_double_support_is_a_candidate_at_the_shapes_speed_solved_as_shapes_solves_it():
    layout = GaitLayout.for_gait(2)
    requests, found = _drive(E.speed_chain(DEFAULT_ROBOT, 2, E.SHAPES_SPEED),
                             lambda r, k: _result(layout, r.options, fraction=0.3))
    paper = [r for r in requests if r.options.max_ds_duration == E.PAPER_T_DS[2]]
    assert len(paper) == 1 and paper[0].cold and paper[0].warm_grid == (PAPER.n_ds_samples,
                                                                         PAPER.n_ss_samples)
    assert "the paper's T_DS, 0.04 s" in [c.label for c in found]


def test_space_filling_starts_are_seeded_inside_their_radius_and_the_bounds():
    layout = GaitLayout.for_gait(1)
    centre = 0.5 * (layout.lower + layout.upper)
    a, b = E.space_filling_starts(layout, centre), E.space_filling_starts(layout, centre)
    assert len(a) == E.SPACE_FILLING_STARTS and all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))
    for x in a:
        assert np.all(np.abs(x - centre) <= E.SPACE_FILLING_RADIUS * layout.scale + 1e-12)
        assert np.any(x != centre)
    edge = E.space_filling_starts(layout, layout.upper.copy())
    assert all(np.all(x <= layout.upper) for x in edge)


def _candidate(label, cost, status=SolveStatus.FEASIBLE, options=PAPER):
    layout = GaitLayout.for_gait(1)
    return E.Candidate(label, SpeedSolution(gait=1, speed=0.5, result=_result(
        layout, options, cost=cost, status=status), start=label, wall_time=0.0, starts_tried=1))


def test_the_cheapest_feasible_candidate_wins_and_an_unconverged_cheaper_one_does_not():
    cands = [_candidate("cold", 600.0), _candidate("stalled", 500.0, SolveStatus.NOT_CONVERGED),
             _candidate("fixed", 550.0), _candidate("same", 550.0)]
    assert E.best_candidate(cands).label == "fixed"
    assert E.best_candidate(cands[1:2]).label == "stalled"   # none feasible: the least violated


def test_the_passes_start_each_speed_from_the_best_so_far_of_the_neighbour_before_it():
    layout = GaitLayout.for_gait(1)
    speeds = [0.5, 0.55, 0.6]
    fixed = dataclasses.replace(PAPER, min_ds_duration=0.05, max_ds_duration=0.05)
    best = [_candidate("a", 600.0, options=fixed), _candidate("b", 0.0, SolveStatus.INFEASIBLE),
            _candidate("c", 700.0)]
    requests, out = _drive(E.pass_chain(DEFAULT_ROBOT, 1, speeds, best, "up"),
                           lambda r, k: _result(layout, r.options, cost=650.0))
    assert [r.speed for r in requests] == [0.55, 0.6]
    # The fixed double support moves with the step time (1 / speed); from 0.55 on, the new best.
    assert requests[0].options.max_ds_duration == pytest.approx(0.05 * 0.5 / 0.55)
    assert requests[1].options.max_ds_duration == pytest.approx(0.05 * 0.5 / 0.55 * 0.55 / 0.6)
    assert out[1][0].label == "the optimum at 0.50 m/s, upward pass"
    requests, out = _drive(E.pass_chain(DEFAULT_ROBOT, 1, speeds, best, "down"),
                           lambda r, k: _result(layout, r.options, status=SolveStatus.INFEASIBLE))
    assert [r.speed for r in requests] == [0.55] and not math.isfinite(requests[0].options.max_ds_duration)
    assert set(out) == {1}   # 0.55 stayed infeasible, so 0.50 has no neighbour to start from


@pytest.fixture(scope="module")
def envelope():
    return json.loads(ENVELOPE.read_text())


def test_the_envelope_covers_both_gaits_and_records_every_candidate(envelope):
    assert envelope["schema"] == E.SCHEMA and envelope["profile"] == "paper"
    for gait in ("1", "2"):
        rows = envelope["gaits"][gait]["speeds"]
        assert len(rows) >= 20
        for key, row in rows.items():
            labels = [c[0] for c in row["candidates"]]
            assert labels[0].startswith("cold, ") and row["start"] in labels, key
            assert row["cold_cost"] == row["candidates"][0][2]
            feasible = [c[2] for c in row["candidates"] if c[1] == "feasible"]
            assert row["feasible"] == bool(feasible)
            if feasible:   # the cheapest, to the written digit (a tie within rounding keeps the first)
                assert row["cost"] - min(feasible) <= 2 * COST_WRITTEN, key


def test_every_envelope_point_holds_on_the_papers_own_problem_at_its_cost(envelope):
    for gait, entry in envelope["gaits"].items():
        for key, row in entry["speeds"].items():
            if not row["feasible"]:
                continue
            problem = E.row_problem(int(gait), float(key), row)
            params = np.asarray(row["params"], float)
            solve = problem.evaluate(params)
            fine = problem.with_options(problem.options.refined(RECHECK_FACTOR)).evaluate(params)
            where = f"gait {gait} at {key} m/s"
            assert abs(float(solve.cost) - row["cost"]) <= COST_WRITTEN, where
            assert min(np.min(v) for v in solve.constraints.values() if v.size) >= -FEASIBILITY_TOL, where
            assert min(np.min(v) for v in fine.constraints.values() if v.size) >= -RECHECK_TOL, where
            assert min(written_margins(problem, params).values()) >= -WRITTEN_SAMPLE_TOL, where
            # The row's T_DS is the point's own: t_ds / T times the step time.
            slices = problem.layout.slices
            t_ds = params[slices["ds_fraction"]][0] * params[slices["step_length"]][0] / float(key)
            assert t_ds == pytest.approx(row["t_ds"], abs=1e-4), where


def _held_points():
    golden = json.loads((REPORTS / GOLDEN_TABLE).read_text())
    points = E.table_points("the golden table", golden)
    if SWEEP.is_file():
        points += E.table_points("the sweep", json.loads(SWEEP.read_text()))
    points += E.shape_points("the paper's shapes", json.loads((REPORTS / PAPER_SHAPES).read_text()))
    points += E.study_points("the study at Table IV", json.loads((REPORTS / STUDY_TABLE).read_text()))
    return points


def test_no_feasible_point_the_project_holds_is_cheaper_than_the_envelope(envelope):
    points = _held_points()
    sources = {p.source.split(",")[0] for p in points}
    assert sources == {"the golden table", "the sweep", "the paper's shapes", "the study at Table IV"}
    assert not E.cheaper_points(envelope, points)
    # Compared at the envelope's own speeds: every golden row, the sweep's every 0.1 m/s.
    compared = [p for p in points if E.speed_key(p.speed) in envelope["gaits"][str(p.gait)]["speeds"]]
    assert len(compared) >= 60


def test_the_comparison_fails_on_a_cheaper_point_and_on_a_feasible_one_the_envelope_lacks(envelope):
    row = envelope["gaits"]["2"]["speeds"]["0.90"]
    cheaper = E.HeldPoint("a doctored table", 2, 0.9, row["cost"] * (1 - 2 * E.ENVELOPE_TOLERANCE))
    within = E.HeldPoint("a doctored table", 2, 0.9, row["cost"] * (1 - 0.5 * E.ENVELOPE_TOLERANCE))
    lost_key = next(k for k, r in envelope["gaits"]["1"]["speeds"].items() if not r["feasible"])
    lost = E.HeldPoint("a doctored table", 1, float(lost_key), 1e4)
    messages = E.cheaper_points(envelope, [cheaper, within, lost])
    assert len(messages) == 2
    assert messages[0].startswith("gait 2 at 0.90 m/s: a doctored table holds C = ")
    assert "cheaper than the envelope's" in messages[0]
    assert messages[1].startswith(f"gait 1 at {lost_key} m/s: a doctored table holds a feasible point")


@pytest.mark.parametrize("gait, key", RESOLVED_ROWS, ids=[f"gait{g}-{k}" for g, k in RESOLVED_ROWS])
def test_a_rows_point_is_converged_on_the_problem_it_was_solved_with(envelope, gait, key):
    # tests/test_rounding.py checks the same solve against rounding.
    row = envelope["gaits"][str(gait)]["speeds"][key]
    sol = E.resolve_row(gait, float(key), row)
    assert sol.result.feasible, sol.result.status
    assert sol.result.cost == pytest.approx(row["cost"], abs=COST_WRITTEN)


def _scripted_solver(monkeypatch):
    """``solve_speed`` (as the chains look it up) replaced by a deterministic script whose cost
    depends on the speed, the fixed double support and the start; returns the solves' list."""
    import optimise.sweep as sweep_module

    solved = []

    def scripted(robot, gait, speed, *, options, warm=None, cold=True, layout=None,
                 previous=None, warm_grid=None, perturbation=None):
        solved.append(speed)
        lay = GaitLayout.for_gait(gait)
        fixed = options.max_ds_duration
        fraction = fixed * speed / 0.4 if math.isfinite(fixed) else 0.2
        start = 0.0 if warm is None else float(np.sum(warm[1]))
        cost = 100 * speed + (abs(fraction - 0.05) * 100 if math.isfinite(fixed) else 20.0) \
            + 1e-3 * (start % 1.0)
        status = SolveStatus.FEASIBLE if fraction > 0.012 else SolveStatus.INFEASIBLE
        result = _result(lay, options, fraction=fraction, cost=cost, status=status, tag=0.01 * speed)
        return SpeedSolution(gait=gait, speed=speed, result=result, start="scripted",
                             wall_time=0.0, starts_tried=1)

    monkeypatch.setattr(sweep_module, "solve_speed", scripted)
    return solved


def test_an_interrupted_envelope_resumes_from_its_journal_to_the_same_document(monkeypatch, tmp_path):
    from optimise.journal import Journal

    solved = _scripted_solver(monkeypatch)
    speeds = [0.5, 0.55]
    whole = E.envelope_document(E.envelope([1], speeds), speeds, (0.5, 0.55, 0.05))
    total = len(solved)
    assert whole["gaits"]["1"]["speeds"]["0.50"]["start"].startswith("T_DS fixed")
    journal = Journal(tmp_path / "e.journal.jsonl", "envelope", {}, resume=False)

    class Stop(Exception):
        pass

    original = journal.append

    def append_then_stop(chain, step, sol):
        original(chain, step, sol)
        if sum(len(v) for v in journal.finished.values()) == total - 3:
            raise Stop   # three solves before the end: a speed's last and both passes'
    journal.append = append_then_stop
    with pytest.raises(Stop):
        E.envelope([1], speeds, journal=journal)
    journal.close()
    solved.clear()
    resumed = Journal(tmp_path / "e.journal.jsonl", "envelope", {}, resume=True)
    again = E.envelope_document(E.envelope([1], speeds, journal=resumed), speeds, (0.5, 0.55, 0.05))
    assert len(solved) == 3
    assert json.dumps(again, sort_keys=True) == json.dumps(whole, sort_keys=True)
