"""Torque and reaction splits against Eq. (1) and an independent minimum-norm formulation."""

import numpy as np
import pytest

from optimise import dynamics, kinematics, torques
from optimise.parameters import DEFAULT_ROBOT

ROBOT = DEFAULT_ROBOT
B = dynamics.input_matrix()


def states(seed, n=30):
    rng = np.random.default_rng(seed)
    q = rng.uniform(-0.6, 0.6, (n, 9))
    q[:, 8] = rng.uniform(0.7, 0.85, n)
    return q, rng.normal(0, 1, (n, 9)), rng.normal(0, 3, (n, 9))


def min_norm_reference(q, dq, ddq, contacts, metric=None):
    """min sum_j metric_j Gamma_j^2 s.t. B Gamma + sum J^T r = D qdd + N + Q, via a KKT system
    per sample."""
    metric = np.ones(6) if metric is None else metric
    rhs = dynamics.inverse_dynamics_rhs(ROBOT, q, dq, ddq)
    out = []
    for k in range(len(q)):
        jt = kinematics.stacked_contact_jacobian(ROBOT, q[k], contacts).T
        a = np.hstack([B, jt])
        nz = a.shape[1]
        w = np.zeros((nz, nz))
        w[:6, :6] = np.diag(metric)
        kkt = np.block([[w, a.T], [a, np.zeros((9, 9))]])
        sol = np.linalg.lstsq(kkt, np.concatenate([np.zeros(nz), rhs[k]]), rcond=None)[0]
        out.append(sol[:nz])
    return np.array(out)


def assert_eq_1_holds(q, dq, ddq, contacts, gamma, r1, r2):
    """D qdd + N + Q = B Gamma + sum J^T r, with the stacked Jacobian of ``contacts``."""
    lhs = dynamics.inverse_dynamics_rhs(ROBOT, q, dq, ddq)
    j = kinematics.stacked_contact_jacobian(ROBOT, q, contacts)
    rhs = gamma @ B.T + np.einsum("...ki,...k->...i", j, np.concatenate([r1, r2], -1))
    assert np.max(np.abs(lhs - rhs)) < 1e-9


def test_single_support_satisfies_eq_28():
    q, dq, ddq = states(1)
    gamma, r1 = torques.single_support(ROBOT, q, dq, ddq)
    lhs = dynamics.inverse_dynamics_rhs(ROBOT, q, dq, ddq)
    jt = np.swapaxes(kinematics.contact_jacobian(ROBOT, q, 1, "flat"), -1, -2)
    rhs = gamma @ B.T + np.einsum("...ij,...j->...i", jt, r1)
    assert np.max(np.abs(lhs - rhs)) < 1e-9


@pytest.mark.parametrize("gait,contacts", [(1, [(1, "flat"), (2, "toe")]), (2, [(1, "heel"), (2, "toe")])])
def test_closed_form_split_is_the_minimum_norm_solution(gait, contacts):
    q, dq, ddq = states(2)
    gamma, r1, r2 = torques.double_support(ROBOT, q, dq, ddq, gait=gait)
    reference = min_norm_reference(q, dq, ddq, contacts)
    assert np.allclose(gamma, reference[:, :6], atol=1e-7)
    assert np.allclose(np.concatenate([r1, r2], -1), reference[:, 6:], atol=1e-6)
    assert_eq_1_holds(q, dq, ddq, contacts, gamma, r1, r2)


@pytest.mark.parametrize("gait,contacts", [(1, [(1, "flat"), (2, "toe")]), (2, [(1, "heel"), (2, "toe")])])
def test_limit_weighted_split_minimises_the_torques_as_fractions_of_their_limits(gait, contacts):
    q, dq, ddq = states(3)
    gamma, r1, r2 = torques.double_support(ROBOT, q, dq, ddq, gait=gait, split="limit_weighted")
    limit = np.array([ROBOT.limits.ankle_torque, ROBOT.limits.knee_torque, ROBOT.limits.hip_torque,
                      ROBOT.limits.hip_torque, ROBOT.limits.knee_torque, ROBOT.limits.ankle_torque])
    reference = min_norm_reference(q, dq, ddq, contacts, metric=1.0 / limit**2)
    assert np.allclose(gamma, reference[:, :6], atol=1e-7)
    assert np.allclose(np.concatenate([r1, r2], -1), reference[:, 6:], atol=1e-6)
    assert_eq_1_holds(q, dq, ddq, contacts, gamma, r1, r2)
    # It is another split than the paper's: the knees, whose limit is a third of the hips',
    # carry less of the load.
    paper, _, _ = torques.double_support(ROBOT, q, dq, ddq, gait=gait)
    assert np.max(np.abs(gamma - paper)) > 1e-3
    ratio = lambda g: np.max(np.abs(g) / limit, axis=-1)  # noqa: E731
    assert np.sum((gamma / limit) ** 2) < np.sum((paper / limit) ** 2)
    assert np.median(ratio(gamma)) <= np.median(ratio(paper)) + 1e-12


def quasi_static_double_support(gait):
    """Standing between the feet, slowly moving: a case with a feasible constrained split."""
    q = np.zeros((1, 9))
    q[0, [3, 2]] = 0.25, 0.2
    q[0, [4, 5]] = -0.25, -0.3
    q[0, 1] = -0.05
    q[0, 0] = 0.1 if gait == 2 else 0.0
    q[0, 8] = 0.8
    rng = np.random.default_rng(5)
    return q, 0.1 * rng.normal(size=(1, 9)), 0.5 * rng.normal(size=(1, 9))


@pytest.mark.parametrize("gait", [1, 2])
def test_constrained_split_meets_contact_constraints_and_eq_1(gait):
    q, dq, ddq = states(3, n=200)
    contacts = [(1, "flat"), (2, "toe")] if gait == 1 else [(1, "heel"), (2, "toe")]
    free_g, free_r1, free_r2 = torques.double_support(ROBOT, q, dq, ddq, gait=gait)
    gamma, r1, r2 = torques.double_support(ROBOT, q, dq, ddq, gait=gait, split="constrained")
    lhs = dynamics.inverse_dynamics_rhs(ROBOT, q, dq, ddq)
    j = kinematics.stacked_contact_jacobian(ROBOT, q, contacts)
    rhs = gamma @ B.T + np.einsum("...ki,...k->...i", j, np.concatenate([r1, r2], -1))
    assert np.max(np.abs(lhs - rhs)) < 1e-8
    mu = ROBOT.friction
    ok = np.ones(len(q), bool)
    for r in (r1, r2):
        ok &= (r[:, 1] >= -1e-6) & (np.abs(r[:, 0]) <= mu * r[:, 1] + 1e-6)
    if gait == 1:
        ok &= (r1[:, 2] >= -ROBOT.heel_behind_ankle * r1[:, 1] - 1e-6)
        ok &= (r1[:, 2] <= ROBOT.toe_ahead_of_ankle * r1[:, 1] + 1e-6)
    cost_free = np.sum(free_g**2, -1)
    cost = np.sum(gamma**2, -1)
    # Where the free optimum was already feasible, nothing changes; where the constrained one is
    # feasible it costs at least as much as the free one.
    free_ok = np.ones(len(q), bool)
    for r in (free_r1, free_r2):
        free_ok &= (r[:, 1] >= 0) & (np.abs(r[:, 0]) <= mu * r[:, 1])
    if gait == 1:
        free_ok &= (free_r1[:, 2] >= -ROBOT.heel_behind_ankle * free_r1[:, 1])
        free_ok &= (free_r1[:, 2] <= ROBOT.toe_ahead_of_ankle * free_r1[:, 1])
    assert np.allclose(gamma[free_ok], free_g[free_ok], atol=1e-9)
    assert np.all(cost[ok] >= cost_free[ok] - 1e-9)
    assert ok.sum() > free_ok.sum()  # it does rescue samples the free split would reject


def feasible_reactions(r1, r2, gait, tol=0.0):
    """Unilateral, friction and (gait 1) ZMP conditions, each allowed ``tol`` N of violation."""
    mu = ROBOT.friction
    ok = True
    for r in (r1, r2):
        ok &= (r[..., 1] >= -tol) & (np.abs(r[..., 0]) <= mu * r[..., 1] + tol)
    if gait == 1:
        ok &= (r1[..., 2] >= -ROBOT.heel_behind_ankle * r1[..., 1] - tol)
        ok &= (r1[..., 2] <= ROBOT.toe_ahead_of_ankle * r1[..., 1] + tol)
    return ok


@pytest.mark.parametrize("gait", [1, 2])
def test_constrained_split_equals_brute_force_scan(gait):
    """Scan the free reactions on a fine grid, solving Eq. (1) for the rest at each point."""
    q, dq, ddq = quasi_static_double_support(gait)
    gamma, r1, r2 = torques.double_support(ROBOT, q, dq, ddq, gait=gait, split="constrained")
    rhs = dynamics.inverse_dynamics_rhs(ROBOT, q, dq, ddq)[0]
    j2 = kinematics.contact_jacobian(ROBOT, q[0], 2, "toe")
    if gait == 1:
        j1 = kinematics.contact_jacobian(ROBOT, q[0], 1, "flat")
        r2x, r2y = np.meshgrid(np.linspace(-200, 200, 401), np.linspace(0, 500, 501))
        free = np.stack([r2x.ravel(), r2y.ravel()], -1)
        a = np.hstack([B, j1.T])
        sol = np.linalg.solve(a, (rhs[None] - free @ j2).T).T
        g, rr1, rr2 = sol[:, :6], sol[:, 6:], free
    else:
        j1 = kinematics.contact_jacobian(ROBOT, q[0], 1, "heel")
        free = np.linspace(-300, 300, 60001)
        a = np.hstack([B, j1.T, j2[1:2].T])
        sol = np.linalg.solve(a, (rhs[None] - np.outer(free, j2[0])).T).T
        g, rr1, rr2 = sol[:, :6], sol[:, 6:8], np.stack([free, sol[:, 8]], -1)
    ok = feasible_reactions(rr1, rr2, gait)
    assert ok.any()
    best = np.min(np.sum(g[ok] ** 2, -1))
    found = np.sum(gamma[0] ** 2)
    assert feasible_reactions(r1[0], r2[0], gait, tol=1e-6)
    assert found <= best + 1e-9
    assert found >= best * (1 - 1e-2)  # the grid's resolution bounds how far below it can be


def test_bad_split_name():
    q, dq, ddq = states(4, n=2)
    with pytest.raises(ValueError, match="split must be one of"):
        torques.double_support(ROBOT, q, dq, ddq, gait=1, split="lp")
