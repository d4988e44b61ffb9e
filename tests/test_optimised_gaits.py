"""The optimised gaits, checked against physics with expressions independent of the optimiser.

Both gaits at 0.5 and 0.8 m/s, with the paper's constraints, solved once per module from the
shipped seeds, then written to gait files; every check reads the gait file.
"""

import json

import numpy as np
import pytest

from optimise import dynamics, kinematics
from optimise.gaitfile import gait_document
from optimise.layout import GaitLayout
from optimise.parameters import DEFAULT_ROBOT
from optimise.problem import MAX_SAMPLE_SPACING, GaitProblem
from optimise.seeds import load_seeds
from optimise.solver import FEASIBILITY_TOL, WRITTEN_SAMPLE_TOL, solve
from optimise.sweep import solve_speed

ROBOT = DEFAULT_ROBOT
CASES = [(1, 0.5), (1, 0.8), (2, 0.5), (2, 0.8)]
EQ1_TOL = 1e-6          # N or N*m: Eq. (1) holds to rounding on the file's own samples
#: Every limit holds on every written sample to this fraction of its scale (a limit, the
#: weight, 0.1 m x the weight, 0.1 rad, 1 cm), between the solve samples as on them.
WRITTEN_REL = 1e-6
g = 9.81


@pytest.fixture(scope="module", params=CASES, ids=[f"gait{g}-{v}" for g, v in CASES])
def solved(request, tmp_path_factory):
    gait, speed = request.param
    sol = solve_speed(ROBOT, gait, speed, options=GaitProblem(ROBOT, gait, speed).options)
    assert sol.result.feasible, (sol.result.status, sol.result.binding)
    problem = GaitProblem(ROBOT, gait, speed, options=sol.result.options)
    doc = gait_document(problem, sol.result)
    path = tmp_path_factory.mktemp("gaits") / f"gait{gait}.json"
    path.write_text(json.dumps(doc))
    return problem, sol, json.loads(path.read_text())


def arrays(doc):
    s = doc["samples"]
    return {k: np.asarray(v) if k not in ("phase", "contact1", "contact2") else np.asarray(v)
            for k, v in s.items()}


def test_file_is_feasible_and_dense(solved):
    _, sol, doc = solved
    assert doc["schema"] == "biped-gait/1" and doc["feasible"] is True
    t = np.asarray(doc["samples"]["t"])
    assert np.max(np.diff(t)) <= MAX_SAMPLE_SPACING + 1e-12
    assert t[0] == 0.0 and doc["impacts"][-1]["t"] == pytest.approx(doc["step_time"])
    assert doc["t_ds"] + doc["t_ss"] == pytest.approx(doc["step_time"])
    assert max(doc["constraints"].values()) <= FEASIBILITY_TOL
    # The solver's own account of the written samples (None: a family without per-sample
    # constraints), and of the tightening it used.
    written = doc["solver"]["written_margins"]
    assert set(written) == set(doc["constraints"])
    assert all(v is None or v >= -WRITTEN_SAMPLE_TOL for v in written.values())
    assert all(v > 0 for v in doc["solver"]["backoff"].values())


def test_equation_of_motion_holds_on_the_samples(solved):
    _, _, doc = solved
    s = arrays(doc)
    q, dq, ddq, tau = s["q"], s["dq"], s["ddq"], s["torque"]
    lhs = dynamics.inverse_dynamics_rhs(ROBOT, q, dq, ddq)
    rhs = tau @ dynamics.input_matrix().T
    for foot, grf, contact in ((1, s["grf1"], s["contact1"]), (2, s["grf2"], s["contact2"])):
        for kind in ("flat", "heel", "toe"):
            sel = contact == kind
            if not sel.any():
                continue
            jac = kinematics.contact_jacobian(ROBOT, q[sel], foot, kind)
            r = grf[sel] if kind == "flat" else grf[sel, :2]
            rhs[sel] += np.einsum("nki,nk->ni", jac, r)
    assert np.max(np.abs(lhs - rhs)) < EQ1_TOL


def test_ground_reactions_equal_mass_times_com_acceleration_plus_g(solved):
    """Newton for the whole robot: sum of ground forces = m (a_G + g), with a_G from central
    differences of the CoM positions computed from q alone."""
    _, _, doc = solved
    s = arrays(doc)
    m = ROBOT.total_mass
    for phase in ("ds", "ss"):
        sel = np.where(s["phase"] == phase)[0]
        t = s["t"][sel]
        com = kinematics.com_position(ROBOT, s["q"][sel])
        h = t[1] - t[0]
        acc = (com[2:] - 2 * com[1:-1] + com[:-2]) / h**2
        force = (s["grf1"][sel, :2] + s["grf2"][sel, :2])[1:-1]
        expected = m * (acc + np.array([0.0, g]))
        # second differences of a smooth motion on a ~4 ms grid: error ~ h^2 * jerk rate
        assert np.max(np.abs(force - expected)) < 0.02 * m * g


def test_mean_hip_speed_is_the_requested_speed(solved):
    problem, _, doc = solved
    s = arrays(doc)
    x = s["q"][:, 7]
    assert (x[-1] - x[0]) / doc["step_time"] == pytest.approx(problem.speed, rel=1e-9)
    # and the time average of xdot, by the trapezoid rule over both phases, agrees
    mean = 0.0
    for phase in ("ds", "ss"):
        sel = s["phase"] == phase
        mean += np.trapezoid(s["dq"][sel, 7], s["t"][sel])
    assert mean / doc["step_time"] == pytest.approx(problem.speed, rel=1e-3)


def test_cost_is_a_quadrature_of_the_torques(solved):
    _, _, doc = solved
    s = arrays(doc)
    effort = sum(np.trapezoid(np.sum(s["torque"][s["phase"] == p] ** 2, 1), s["t"][s["phase"] == p])
                 for p in ("ds", "ss"))
    assert effort / doc["step_length"] == pytest.approx(doc["cost"], rel=1e-3)


def test_every_constraint_holds_when_re_evaluated(solved):
    """Table IV, Eqs. (29)-(32) and the knees, written out from the file's samples."""
    _, _, doc = solved
    s = arrays(doc)
    lim = doc["robot"]["limits"]
    kinds = ["ankle", "knee", "hip", "hip", "knee", "ankle"]
    tmax = np.array([lim[f"{k}_torque"] for k in kinds])
    wmax = np.array([lim[f"{k}_velocity"] for k in kinds])
    pmax = np.array([lim[f"{k}_power"] for k in kinds])
    q, dq, tau = s["q"], s["dq"], s["torque"]
    qf1, qf2, q1, q2, q3, q4, q5, x, y = q.T
    rel_rate = np.stack([dq[:, 0] - dq[:, 2], dq[:, 2] - dq[:, 3], dq[:, 3] - dq[:, 6],
                         dq[:, 4] - dq[:, 6], dq[:, 5] - dq[:, 4], dq[:, 1] - dq[:, 5]], 1)
    slack = 1.0 + WRITTEN_REL
    assert np.max(np.abs(tau) / tmax) <= slack
    assert np.max(np.abs(rel_rate) / wmax) <= slack
    assert np.max(np.abs(tau * rel_rate) / pmax) <= slack
    # No knee counterflexion: shin - thigh <= 0 on both legs.
    assert np.max(q1 - q2) <= WRITTEN_REL * 0.1 and np.max(q4 - q3) <= WRITTEN_REL * 0.1
    mu, lf, lt = doc["robot"]["friction"], 0.07, 0.14
    weight = ROBOT.total_mass * g
    for grf, contact in ((s["grf1"], s["contact1"]), (s["grf2"], s["contact2"])):
        on = contact != "none"
        rx, ry, mom = grf[on].T
        assert np.min(ry) >= 0.0
        assert np.max(np.abs(rx) - mu * ry) <= WRITTEN_REL * weight
        flat = contact[on] == "flat"
        if flat.any():
            # The centre of pressure mom / ry on the sole, -lf <= mom / ry <= lt, times ry >= 0.
            assert np.min(mom[flat] + lf * ry[flat]) >= -WRITTEN_REL * 0.1 * weight
            assert np.min(lt * ry[flat] - mom[flat]) >= -WRITTEN_REL * 0.1 * weight
    # Eq. (32): the swing foot's toe and heel stay above the ground in single support.
    ss = s["phase"] == "ss"
    l1, l2, hf = 0.4, 0.4, 0.07
    toe2 = y - l2 * np.cos(q3) - l1 * np.cos(q4) + lt * np.sin(qf2) - hf * np.cos(qf2)
    heel2 = y - l2 * np.cos(q3) - l1 * np.cos(q4) - lf * np.sin(qf2) - hf * np.cos(qf2)
    assert np.min(toe2[ss]) >= -WRITTEN_REL * 0.01 and np.min(heel2[ss]) >= -WRITTEN_REL * 0.01
    # Impulses: normal components non-negative within the stated tolerance, inside the cone.
    for imp in doc["impacts"]:
        for key in ("impulse1", "impulse2"):
            ix, iy, _ = imp[key]
            assert iy >= -2e-3 and abs(ix) <= mu * max(iy, 0.0) + 2e-3
        assert imp["energy_loss"] >= -1e-9


def test_perturbed_seed_reaches_the_same_cost(solved):
    problem, sol, _ = solved
    rng = np.random.default_rng(11)
    start = sol.result.params + 0.01 * problem.layout.scale * rng.normal(size=problem.layout.n_params)
    again = solve(problem, start)
    assert again.feasible
    assert again.cost == pytest.approx(sol.result.cost, rel=0.01)


def test_shipped_seeds_exist_for_both_gaits():
    for gait in (1, 2):
        seeds = load_seeds(GaitLayout.for_gait(gait))
        assert len(seeds) >= 3, f"gait {gait} has {len(seeds)} shipped seeds"


def test_a_bounded_double_support_is_recorded_beside_the_design_margins(solved):
    import dataclasses

    problem, sol, doc = solved
    # Off (the default): not in the file, and not among the design margins.
    assert "max_ds_duration" not in doc["solver"]
    assert "max_ds_duration" not in doc["solver"]["design_margins"]
    fixed = dataclasses.replace(problem.options, min_ds_duration=0.1, max_ds_duration=0.1)
    result = dataclasses.replace(sol.result, options=fixed)
    bounded = gait_document(problem.with_options(fixed), result)
    assert bounded["solver"]["max_ds_duration"] == 0.1
    assert bounded["solver"]["design_margins"] == {**doc["solver"]["design_margins"],
                                                   "min_ds_duration": 0.1}


def test_complex_step_derivatives_are_recorded_and_the_default_is_not(solved):
    import dataclasses

    problem, sol, doc = solved
    assert "derivatives" not in doc["solver"]
    exact = problem.with_options(dataclasses.replace(problem.options, derivatives="complex_step"))
    assert gait_document(exact, sol.result)["solver"]["derivatives"] == "complex_step"
