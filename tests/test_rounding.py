"""optimise.rounding: every solve this suite performs is a property of its problem, not of the
machine's rounding.

Each solve below is one the suite runs elsewhere (the test that runs it is named beside it). It
is run again from its starts perturbed by a relative 1e-9 in five seeded draws
(``optimise.rounding.Perturbation``), and must keep its verdict, and its cost to 1e-6. A solve
that fails this tips on another CPU's BLAS kernel, and is not fit to be a fixture: its tests
would pass or fail with the machine.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from gaitspec.atomic import read_json
from optimise import sweep as sweep_module
from optimise.envelope import resolve_row
from optimise.layout import GaitLayout
from optimise.multistart import solve_speed
from optimise.parameters import DEFAULT_ROBOT, ActuatorLimits
from optimise.problem import PAPER
from optimise.rounding import COST_AGREEMENT, DRAWS, Perturbation, RoundingVerdict, rounding_verdict

ENVELOPE = Path(__file__).resolve().parents[1] / "reports" / "envelope.json"
WEAK_KNEE = dataclasses.replace(DEFAULT_ROBOT, limits=ActuatorLimits(knee_torque=5.0))

#: (id, robot, gait, speed, options): the cold solves of the suite.
COLD_SOLVES = [
    # test_optimised_gaits (its CASES), test_complex_step and test_cli's optimise run
    ("paper-g1-0.50", DEFAULT_ROBOT, 1, 0.50, PAPER),
    ("paper-g1-0.80", DEFAULT_ROBOT, 1, 0.80, PAPER),
    ("paper-g2-0.50", DEFAULT_ROBOT, 2, 0.50, PAPER),
    ("paper-g2-0.80", DEFAULT_ROBOT, 2, 0.80, PAPER),
    # test_regression: the golden table's representative speeds, and the weaker knee
    ("paper-g1-0.10", DEFAULT_ROBOT, 1, 0.10, PAPER),
    ("paper-g1-0.85", DEFAULT_ROBOT, 1, 0.85, PAPER),
    ("paper-g2-0.10", DEFAULT_ROBOT, 2, 0.10, PAPER),
    ("paper-g2-0.55", DEFAULT_ROBOT, 2, 0.55, PAPER),
    ("paper-g2-0.95", DEFAULT_ROBOT, 2, 0.95, PAPER),
    ("weak-knee-g1-0.50", WEAK_KNEE, 1, 0.50, PAPER),
    ("weak-knee-g1-0.85", WEAK_KNEE, 1, 0.85, PAPER),
    # test_sweep (the cold solve its continuation is compared with)
    ("paper-g2-0.40", DEFAULT_ROBOT, 2, 0.40, PAPER),
]


def _check(solve_once) -> RoundingVerdict:
    """``solve_once(perturbation or None)`` against its perturbed copies."""
    base = solve_once(None)
    return rounding_verdict(base, [solve_once(Perturbation(seed)) for seed in range(DRAWS)])


@pytest.mark.parametrize("name, robot, gait, speed, options", COLD_SOLVES,
                         ids=[c[0] for c in COLD_SOLVES])
def test_the_suites_cold_solves_do_not_tip_on_rounding(name, robot, gait, speed, options):
    verdict = _check(lambda p: solve_speed(robot, gait, speed, options=options, perturbation=p))
    assert verdict.agree, (name, verdict.describe(), verdict.statuses, verdict.costs)


@pytest.mark.parametrize("knots", [None, (6, 3)], ids=["paper-knots", "knots-6-3"])
def test_the_cli_s_warm_starts_do_not_tip_on_rounding(gait1_path, knots):
    # test_cli: optimise solve --gait 1 --speed 0.52 --profile paper --warm-start (gait1_path)
    solver = read_json(gait1_path)["solver"]
    layout = None if knots is None else GaitLayout.for_gait(1, n_ss=knots[0], n_ds=knots[1])
    params = np.asarray(solver["P"], float)
    if layout is not None:
        from optimise.trajectory import reknot

        params = reknot(DEFAULT_ROBOT, GaitLayout.for_gait(1), params, 0.5, layout)
    verdict = _check(lambda p: solve_speed(
        DEFAULT_ROBOT, 1, 0.52, options=PAPER, warm=(0.5, params), layout=layout,
        warm_grid=None if layout is not None else tuple(solver["grid"]), perturbation=p))
    assert verdict.agree, (verdict.describe(), verdict.statuses, verdict.costs)


#: (gait, speeds): the continuation sweeps of test_batches and test_sweep (test_batches' other
#: sweeps run a scripted solver, which has no rounding to tip on).
SWEEPS = [(1, [0.46, 0.48, 0.50]), (2, [0.40, 0.42, 0.44])]


@pytest.mark.parametrize("gait, speeds", SWEEPS, ids=[f"gait{g}-{s[0]}-{s[-1]}" for g, s in SWEEPS])
def test_the_suites_sweeps_do_not_tip_on_rounding(monkeypatch, gait, speeds):
    plain = sweep_module.solve_speed
    draws = []
    for seed in [None, *range(DRAWS)]:
        perturbation = None if seed is None else Perturbation(seed)
        monkeypatch.setattr(sweep_module, "solve_speed",
                            lambda *a, _p=perturbation, perturbation=None, **k:
                            plain(*a, **k, perturbation=_p))
        draws.append(sweep_module.sweep(DEFAULT_ROBOT, [gait], speeds, options=PAPER,
                                        progress=False)[gait])
    for i, speed in enumerate(speeds):
        verdict = rounding_verdict(draws[0][i], [d[i] for d in draws[1:]])
        assert verdict.agree, (speed, verdict.describe(), verdict.statuses, verdict.costs)


#: (gait, speed key): the envelope rows test_envelope solves again from their own point.
ENVELOPE_ROWS = [(2, "0.90"), (1, "0.50")]


@pytest.mark.parametrize("gait, key", ENVELOPE_ROWS, ids=[f"gait{g}-{k}" for g, k in ENVELOPE_ROWS])
def test_the_envelope_rows_solves_do_not_tip_on_rounding(gait, key):
    row = read_json(ENVELOPE)["gaits"][str(gait)]["speeds"][key]
    verdict = _check(lambda p: resolve_row(gait, float(key), row, perturbation=p))
    assert verdict.agree, (gait, key, verdict.describe(), verdict.statuses, verdict.costs)


def test_the_check_fails_on_a_solve_known_to_be_marginal():
    # The paper profile's gait 2 at 0.20 m/s: its five perturbed solves end 2.5e-5 apart in cost
    # under each of the Haswell, SkylakeX and Sandybridge kernels (the golden table's row records
    # it; 0.85 m/s, marginal on the first two, agrees on Sandybridge); the check must say so.
    verdict = _check(lambda p: solve_speed(DEFAULT_ROBOT, 2, 0.20, options=PAPER, perturbation=p))
    assert not verdict.agree, verdict.costs
    assert verdict.describe().startswith("marginal")


def test_a_perturbation_is_seeded_relative_and_per_start():
    p = np.array([1.0, -2.0, 0.0, 3e3])
    a, b = Perturbation(0).apply(p, 0), Perturbation(0).apply(p, 0)
    assert np.array_equal(a, b)                      # seeded: the same draw twice
    assert not np.array_equal(a, Perturbation(0).apply(p, 1))   # each start its own draw
    assert not np.array_equal(a, Perturbation(1).apply(p, 0))
    assert a[2] == 0.0 and np.all(np.abs(a / np.where(p, p, 1) - 1)[p != 0] < 1e-8)


def test_the_verdict_tells_a_marginal_solve_from_a_robust_one():
    robust = RoundingVerdict(statuses=("feasible",) * 3, costs=(100.0, 100.0 + 1e-5, 100.0))
    assert robust.agree and robust.describe().startswith("robust")
    drifted = RoundingVerdict(statuses=("feasible",) * 3, costs=(100.0, 100.0, 100.0 * (1 + 3 * COST_AGREEMENT)))
    assert not drifted.agree and "cost differs by 3.0e-06" in drifted.describe()
    flipped = RoundingVerdict(statuses=("feasible", "not_converged"), costs=(100.0, 100.0))
    assert not flipped.agree and flipped.describe() == "marginal: statuses feasible, not_converged"
    # Infeasible solves agree on their verdict alone: their cost is where a failed search stopped.
    lost = RoundingVerdict(statuses=("infeasible",) * 2, costs=(100.0, 140.0))
    assert lost.agree
    assert flipped.to_json() == {"draws": 1, "agree": False,
                                 "statuses": ["feasible", "not_converged"], "cost_spread": 0.0}
