"""Sweeps, tables and studies as batches of chains: the journal and --resume, Dask distributed
against the serial run, Ctrl-C, a scheduler that does not answer, and the design study."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from optimise.chains import SolveRequest, run_chains
from optimise.journal import Journal, JournalError, journal_path, solution_from_json, solution_to_json
from optimise.parameters import DEFAULT_ROBOT
from optimise.problem import PAPER
from optimise.solver import SolveResult, SolveStatus
from optimise.sweep import SpeedSolution, sweep

#: Gait 1 around the centre of its seeds: 0.48 m/s starts both chains, one speed up, one down.
SPEEDS = [0.46, 0.48, 0.50]


@pytest.fixture(scope="module")
def serial_gait1():
    """The uninterrupted serial sweep of gait 1 over SPEEDS, in this process."""
    return sweep(DEFAULT_ROBOT, [1], SPEEDS, options=PAPER, progress=False)


def _solution(speed, feasible=True, cost=1.0, gait=2):
    status = SolveStatus.FEASIBLE if feasible else SolveStatus.INFEASIBLE
    rng = np.random.default_rng(int(speed * 100))
    result = SolveResult(status=status, params=rng.normal(size=5) / 3, cost=cost + np.pi,
                         iterations=3, evaluations=7, wall_time=0.1, message="scripted",
                         margins={"torque": 1 / 3}, solve_margins={"torque": -1 / 7},
                         binding=("torque",), options=PAPER,
                         written_margins={"torque": -1 / 9, "timing": float("inf")},
                         backoff={"torque": 1 / 11})
    return SpeedSolution(gait=gait, speed=speed, result=result, start="scripted", wall_time=0.2,
                         starts_tried=2)


def test_a_journaled_solution_reads_back_bit_for_bit():
    sol = _solution(0.37)
    back = solution_from_json(json.loads(json.dumps(solution_to_json(sol))))
    assert back.result.params.tobytes() == sol.result.params.tobytes()
    assert back.result.cost == sol.result.cost and back.result.options == sol.result.options
    assert back.result.status is SolveStatus.FEASIBLE
    assert dict(back.result.margins) == dict(sol.result.margins)
    assert back.result.written_margins == sol.result.written_margins
    assert back.result.backoff == sol.result.backoff
    assert (back.speed, back.start, back.starts_tried) == (sol.speed, sol.start, sol.starts_tried)


def test_the_journal_keeps_complete_lines_and_refuses_another_run(tmp_path):
    path = journal_path(tmp_path / "out.json")
    assert path.name == "out.journal.jsonl"
    journal = Journal(path, "sweep", {"speeds": [0.5, 0.6]}, resume=False)
    journal.append("a", 0, _solution(0.5))
    journal.append("a", 1, _solution(0.6))
    journal.close()
    with open(path, "a") as f:     # a line cut short by the interruption
        f.write('{"chain": "a", "step": 2, "solu')
    with pytest.raises(JournalError, match="holds an interrupted run: add --resume"):
        Journal(path, "sweep", {"speeds": [0.5, 0.6]}, resume=False)
    with pytest.raises(JournalError, match="different run"):
        Journal(path, "sweep", {"speeds": [0.5, 0.7]}, resume=True)
    resumed = Journal(path, "sweep", {"speeds": [0.5, 0.6]}, resume=True)
    assert [s.speed for s in resumed.records["a"]] == [0.5, 0.6]
    assert path.read_text().endswith("\n")          # the cut line is gone
    resumed.append("a", 2, _solution(0.7))
    resumed.remove()
    assert not path.exists()


def _scripted(monkeypatch):
    """solve_speed replaced by a deterministic script; returns the list of solved speeds."""
    import optimise.sweep as sweep_module
    solved = []

    def scripted(robot, gait, speed, *, options, warm=None, cold=True, layout=None,
                 previous=None, warm_grid=None, perturbation=None):
        solved.append(speed)
        return _solution(speed, feasible=speed < 0.85, cost=speed * (1 if warm is None else 2),
                         gait=gait)

    monkeypatch.setattr(sweep_module, "solve_speed", scripted)
    monkeypatch.setattr(sweep_module, "load_seeds", lambda layout: {0.5: None, 0.9: None})
    return solved


def test_a_resumed_run_solves_only_what_the_journal_lacks_and_ends_the_same(monkeypatch, tmp_path):
    solved = _scripted(monkeypatch)
    speeds = [0.5, 0.6, 0.7, 0.8, 0.9]
    whole = sweep(DEFAULT_ROBOT, [2], speeds, options=PAPER, progress=False)
    count = len(solved)
    path = tmp_path / "j.jsonl"
    journal = Journal(path, "sweep", {}, resume=False)

    class Stop(Exception):
        pass

    original = journal.append

    def append_then_stop(chain, step, sol):
        original(chain, step, sol)
        if sum(len(v) for v in journal.finished.values()) == 3:
            raise Stop   # as an interruption after three finished solves
    journal.append = append_then_stop
    with pytest.raises(Stop):
        sweep(DEFAULT_ROBOT, [2], speeds, options=PAPER, journal=journal, progress=False)
    journal.close()
    solved.clear()
    resumed = Journal(path, "sweep", {}, resume=True)
    again = sweep(DEFAULT_ROBOT, [2], speeds, options=PAPER, journal=resumed, progress=False)
    assert len(solved) == count - 3
    assert [(s.speed, s.result.cost, s.start) for s in again[2]] == \
        [(s.speed, s.result.cost, s.start) for s in whole[2]]


def test_chains_run_on_a_2_worker_local_cluster_equal_the_serial_run(dask_client, serial_gait1):
    serial = serial_gait1[1]
    dask = sweep(DEFAULT_ROBOT, [1], SPEEDS, options=PAPER, client=dask_client,
                 progress=False)[1]
    assert len(dask_client.scheduler_info()["workers"]) == 2
    for a, b in zip(serial, dask, strict=True):
        assert (a.speed, a.start, a.result.status, a.result.cost) == \
            (b.speed, b.start, b.result.status, b.result.cost)
        assert a.result.params.tobytes() == b.result.params.tobytes()
        assert a.result.options == b.result.options


def test_a_chain_sees_each_solution_before_asking_for_the_next(dask_client):
    """run_chains on a cluster: a chain's next request depends on its last solution."""
    def chain():
        first = yield SolveRequest(robot=DEFAULT_ROBOT, gait=1, speed=0.48, options=PAPER)
        second = yield SolveRequest(robot=DEFAULT_ROBOT, gait=1, speed=0.50, options=PAPER,
                                    warm=(first.speed, first.result.params), cold=False)
        return first, second
    first, second = run_chains({"c": chain()}, client=dask_client)["c"]
    assert first.result.feasible and second.start == "warm from 0.48 m/s"


# --- The command line: Ctrl-C, --resume, a dead scheduler -----------------------------------

#: ``optimise`` with Python's own SIGINT handler, even when the tests were started with SIGINT
#: ignored (a shell without job control ignores it in background jobs, and children inherit that).
_OPTIMISE = ("import signal, sys; signal.signal(signal.SIGINT, signal.default_int_handler); "
             "from optimise.cli import main; sys.exit(main(sys.argv[1:]))")


def _optimise(*args, **kw):
    return subprocess.Popen([sys.executable, "-c", _OPTIMISE, *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, **kw)


def _solution_lines(path: Path) -> int:
    if not path.exists():
        return 0
    return sum(1 for line in path.read_text().split("\n")[1:] if line.endswith("}"))


def test_ctrl_c_stops_a_sweep_keeps_its_journal_and_resume_gives_the_uninterrupted_file(
        tmp_path, serial_gait1):
    out, figure = tmp_path / "f.json", tmp_path / "f.png"
    args = ["sweep", "--gait", "1", "--speeds", "0.46:0.50:0.02", "--profile", "paper", "--out", str(out),
            "--figure", str(figure)]
    journal = journal_path(out)
    proc = _optimise(*args, "--workers", "2", start_new_session=True)
    deadline = time.monotonic() + 300
    while _solution_lines(journal) < 1 and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.05)
    assert proc.poll() is None, proc.communicate()
    sent = time.monotonic()
    os.killpg(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=30)
    stopped = time.monotonic() - sent
    assert proc.returncode == 130, err
    assert stopped < 2.0, stopped
    assert "Traceback" not in err, err
    assert "interrupted: " in err and str(journal) in err and "--resume" in err
    finished = _solution_lines(journal)
    assert finished >= 1 and not out.exists()

    resume = _optimise(*args, "--resume", "--serial")   # where it runs changes nothing
    _, err = resume.communicate(timeout=600)
    assert resume.returncode == 0, err
    assert f"resuming from {journal}: {finished} solve" in err
    assert not journal.exists()

    # The uninterrupted run, in this process, through the same writer.
    from optimise.feasibility import feasibility_document, write_feasibility
    write_feasibility(tmp_path / "whole.json", feasibility_document(
        serial_gait1, (0.46, 0.50, 0.02), extra={"split": "closed_form", "profile": "paper"}))
    assert out.read_text() == (tmp_path / "whole.json").read_text()


def test_a_scheduler_that_does_not_answer_is_one_line_and_exit_2(tmp_path):
    proc = _optimise("sweep", "--gait", "1", "--speeds", "0.5:0.5:0.1", "--scheduler",
                     "tcp://127.0.0.1:9", "--out", str(tmp_path / "f.json"))
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(
        "optimise sweep: error: no Dask scheduler answers at tcp://127.0.0.1:9"), err
    assert os.listdir(tmp_path) == []     # no journal left behind


# --- The design study ------------------------------------------------------------------------

def test_study_parameters_name_any_robot_or_limit_field():
    from optimise.study import parse_parameter, with_values
    knee = parse_parameter("knee_torque=5:30:5")
    assert knee.values == (5.0, 10.0, 15.0, 20.0, 25.0, 30.0)
    assert parse_parameter("friction=0.5:0.9:0.1").values == (0.5, 0.6, 0.7, 0.8, 0.9)
    assert parse_parameter("limits.hip_power=100,150").values == (100.0, 150.0)
    robot = with_values(DEFAULT_ROBOT, {"knee_torque": 12.0, "friction": 0.6})
    assert robot.limits.knee_torque == 12.0 and robot.friction == 0.6
    assert robot.limits.hip_torque == DEFAULT_ROBOT.limits.hip_torque
    for bad, message in [("knee=5:30:5", "unknown robot parameter 'knee'"),
                         ("knee_torque=30:5:5", "values must be START:STOP:STEP"),
                         ("knee_torque", "parameter must be NAME=")]:
        with pytest.raises(ValueError, match=message):
            parse_parameter(bad)


def test_optimise_study_writes_its_table_and_heat_map(monkeypatch, tmp_path, capsys):
    from optimise.cli import main
    solved = _scripted(monkeypatch)
    out, figure = tmp_path / "s.json", tmp_path / "s.png"
    status = main(["study", "--param", "knee_torque=10,20", "--param", "friction=0.6,0.7",
                   "--gait", "2", "--speeds", "0.7:0.9:0.1", "--serial", "--out", str(out),
                   "--figure", str(figure)])
    assert status == 0, capsys.readouterr().err
    doc = json.loads(out.read_text())
    assert doc["schema"] == "biped-study/1" and len(doc["cells"]) == 4
    assert doc["cells"][1]["values"] == {"knee_torque": 10.0, "friction": 0.7}
    assert doc["cells"][0]["gaits"]["2"]["feasible_range"] == [0.7, 0.8]
    assert "validated_range" not in doc["cells"][0]["gaits"]["2"]
    assert figure.stat().st_size > 0 and not journal_path(out).exists()
    assert len(solved) == 4 * 2 * 2      # 4 cells, 2 directions, 2 speeds each (start included)


def test_the_validated_range_hook_adds_a_range_per_cell_and_gait(monkeypatch):
    from optimise.study import parse_parameter, run_study, study_document
    _scripted(monkeypatch)
    result = run_study(DEFAULT_ROBOT, [2], [0.7, 0.8, 0.9], [parse_parameter("knee_torque=10,20")],
                       options=PAPER, progress=False)
    seen = []

    def validated(robot, gait, solutions):
        seen.append((robot.limits.knee_torque, gait, len(solutions)))
        return (0.7, 0.7)
    doc = study_document(result, validated_range=validated)
    assert seen == [(10.0, 2, 3), (20.0, 2, 3)]
    assert doc["cells"][0]["gaits"]["2"]["validated_range"] == [0.7, 0.7]


#: Dask's own connect timeout (``distributed.comm.timeouts.connect``), which a client not given
#: ``cluster.CONNECT_TIMEOUT`` would wait out: the bound that tells the two apart.
DASK_DEFAULT_CONNECT_TIMEOUT = 30.0  # s


def test_a_scheduler_that_does_not_answer_is_given_up_on_after_the_connect_timeout():
    import distributed  # noqa: F401 - imported before the clock starts: only the connecting counts

    from optimise.cluster import CONNECT_TIMEOUT, ClusterError, dask_client

    t0 = time.monotonic()
    with pytest.raises(ClusterError, match=f"within {CONNECT_TIMEOUT:g} s"), \
            dask_client(scheduler="tcp://127.0.0.1:9"):
        pass
    assert time.monotonic() - t0 < DASK_DEFAULT_CONNECT_TIMEOUT / 2
