"""validate.linear: MuJoCo's linearisation against finite differences of the step itself, and
the Riccati gains against the recursion written with numpy and against SciPy's algebraic
Riccati solution."""

import mujoco
import numpy as np
import pytest
import scipy.linalg

from validate.linear import linearise, riccati_gains, steady_gain
from validate.mujoco_model import load_model


def _step(model, state, ctrl):
    data = mujoco.MjData(model)
    data.qpos[:], data.qvel[:] = state[:model.nq], state[model.nq:]
    data.ctrl[:] = ctrl
    mujoco.mj_step(model, data)
    return np.concatenate([data.qpos, data.qvel])


@pytest.mark.parametrize("in_contact", [False, True])
def test_the_linearisation_is_the_steps_own_derivative(in_contact):
    model = load_model()
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.keyframe("stand").id)
    state = np.concatenate([data.qpos, data.qvel])
    state[1] += -1e-5 if in_contact else 0.05  # soles pressed into the floor, or in the air
    state[9:] = 0.01 * np.arange(9)
    ctrl = np.array([1.0, -0.5, 2.0, -2.0, 0.5, -1.0])
    a, b = linearise(model, state[None], ctrl[None])
    h = 1e-6
    for j in range(18):
        e = np.zeros(18)
        e[j] = h
        column = (_step(model, state + e, ctrl) - _step(model, state - e, ctrl)) / (2 * h)
        np.testing.assert_allclose(a[0][:, j], column, atol=1e-4, rtol=1e-4)
    for j in range(6):
        e = np.zeros(6)
        e[j] = h
        column = (_step(model, state, ctrl + e) - _step(model, state, ctrl - e)) / (2 * h)
        np.testing.assert_allclose(b[0][:, j], column, atol=1e-6, rtol=1e-4)


def _numpy_gains(a, b, q, r, sweeps, wrap):
    """The recursion in its textbook form, with numpy's solve and matrix products."""
    s = q.copy()
    out = np.zeros((a.shape[0], b.shape[2], a.shape[1]))
    for _ in range(sweeps):
        for k in range(a.shape[0] - 1, -1, -1):
            out[k] = np.linalg.solve(r + b[k].T @ s @ b[k], b[k].T @ s @ a[k])
            s = q + a[k].T @ s @ a[k] - a[k].T @ s @ b[k] @ out[k]
        if wrap is None:
            break
        s = s[np.ix_(wrap, wrap)]
    return out


def _system(n, seed):
    rng = np.random.default_rng(seed)
    a = np.eye(4)[None] + 0.05 * rng.standard_normal((n, 4, 4))
    b = 0.1 * rng.standard_normal((n, 4, 2))
    return a, b, np.diag([10.0, 1.0, 5.0, 2.0]), np.diag([0.5, 2.0])


def test_the_finite_horizon_gains_are_the_textbook_recursions():
    a, b, q, r = _system(30, 1)
    np.testing.assert_allclose(riccati_gains(a, b, q, r), _numpy_gains(a, b, q, r, 1, None),
                               rtol=1e-9, atol=1e-12)


def test_the_periodic_gains_are_the_recursion_swept_to_convergence_with_the_relabelling():
    a, b, q, r = _system(25, 2)
    wrap = np.array([1, 0, 3, 2])
    np.testing.assert_allclose(riccati_gains(a, b, q, r, wrap=wrap),
                               _numpy_gains(a, b, q, r, 60, wrap), rtol=1e-8, atol=1e-10)


def test_a_constant_systems_gain_is_the_algebraic_riccati_solution():
    a, b, q, r = _system(1, 3)
    s = scipy.linalg.solve_discrete_are(a[0], b[0], q, r)
    expected = np.linalg.solve(r + b[0].T @ s @ b[0], b[0].T @ s @ a[0])
    np.testing.assert_allclose(steady_gain(a[0], b[0], q, r), expected, rtol=1e-8, atol=1e-10)


def test_a_gain_that_ignores_the_system_is_caught():
    # The check is able to fail: the recursion on another system gives other gains.
    a, b, q, r = _system(30, 4)
    other = riccati_gains(a, 2 * b, q, r)
    assert not np.allclose(other, _numpy_gains(a, b, q, r, 1, None), rtol=1e-3)
