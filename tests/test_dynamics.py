"""optimise.dynamics: D, N and Q of Eq. (1) against the Lagrange equations, the potential and
energy conservation; vectorised evaluation; bad input."""

import analytic_cases
import numpy as np
import pytest
from analytic_cases import FD_STEP, ROBOT

from optimise import dynamics, kinematics
from optimise.kinematics import ModelInputError


@pytest.fixture(scope="module")
def random_states():
    return analytic_cases.random_states()


def test_mass_matrix_symmetric_positive_definite(random_states):
    q, _, _ = random_states
    d = dynamics.mass_matrix(ROBOT, q)
    assert np.allclose(d, np.swapaxes(d, -1, -2), atol=1e-14)
    assert np.min(np.linalg.eigvalsh(d)) > 0
    # The x, y block is the total mass.
    assert np.allclose(d[:, 7:, 7:], ROBOT.total_mass * np.eye(2), atol=1e-12)


def test_d_and_n_do_not_depend_on_x(random_states):
    q, dq, _ = random_states
    shifted = q.copy()
    shifted[:, kinematics.X] += 3.7
    assert np.allclose(dynamics.mass_matrix(ROBOT, q), dynamics.mass_matrix(ROBOT, shifted), atol=1e-13)
    assert np.allclose(dynamics.velocity_terms(ROBOT, q, dq),
                       dynamics.velocity_terms(ROBOT, shifted, dq), atol=1e-12)
    assert np.allclose(dynamics.gravity_terms(ROBOT, q), dynamics.gravity_terms(ROBOT, shifted), atol=1e-12)


def test_gravity_is_gradient_of_potential(random_states):
    q, _, _ = random_states
    grad = np.empty_like(q)
    for j in range(9):
        step = np.zeros(9)
        step[j] = FD_STEP
        grad[:, j] = (dynamics.potential_energy(ROBOT, q + step)
                      - dynamics.potential_energy(ROBOT, q - step)) / (2 * FD_STEP)
    assert np.max(np.abs(grad - dynamics.gravity_terms(ROBOT, q))) < 1e-6


def test_velocity_terms_from_lagrange_equations(random_states):
    """N = Ddot qd - d/dq (1/2 qd^T D qd), computed by differences of D alone."""
    q, dq, _ = random_states
    d_dot = (dynamics.mass_matrix(ROBOT, q + FD_STEP * dq)
             - dynamics.mass_matrix(ROBOT, q - FD_STEP * dq)) / (2 * FD_STEP)
    grad_t = np.empty_like(q)
    for j in range(9):
        step = np.zeros(9)
        step[j] = FD_STEP
        grad_t[:, j] = (dynamics.kinetic_energy(ROBOT, q + step, dq)
                        - dynamics.kinetic_energy(ROBOT, q - step, dq)) / (2 * FD_STEP)
    expected = np.einsum("...ij,...j->...i", d_dot, dq) - grad_t
    assert np.max(np.abs(expected - dynamics.velocity_terms(ROBOT, q, dq))) < 1e-5


def test_power_balance_without_contact(random_states):
    """Unforced, unconstrained motion conserves energy: d/dt (T + V) = qd . B Gamma = 0."""
    q, dq, _ = random_states
    rhs = -(dynamics.velocity_terms(ROBOT, q, dq) + dynamics.gravity_terms(ROBOT, q))
    ddq = np.linalg.solve(dynamics.mass_matrix(ROBOT, q), rhs[..., None])[..., 0]
    energy = lambda t: (dynamics.kinetic_energy(ROBOT, q + t * dq + 0.5 * t**2 * ddq, dq + t * ddq)  # noqa: E731
                        + dynamics.potential_energy(ROBOT, q + t * dq + 0.5 * t**2 * ddq))
    power = (energy(FD_STEP) - energy(-FD_STEP)) / (2 * FD_STEP)
    assert np.max(np.abs(power)) < 1e-4


def test_vectorised_evaluation_equals_per_sample(random_states):
    q, dq, ddq = random_states
    batch = q.reshape(5, 8, 9), dq.reshape(5, 8, 9), ddq.reshape(5, 8, 9)
    rhs = dynamics.inverse_dynamics_rhs(ROBOT, *batch)
    assert rhs.shape == (5, 8, 9)
    for k in (0, 13, 39):
        one = dynamics.inverse_dynamics_rhs(ROBOT, q[k], dq[k], ddq[k])
        assert np.allclose(rhs.reshape(40, 9)[k], one, atol=1e-12)


def test_inverse_dynamics_rhs_equals_d_qdd_plus_n_plus_q(random_states):
    q, dq, ddq = random_states
    expected = (np.einsum("...ij,...j->...i", dynamics.mass_matrix(ROBOT, q), ddq)
                + dynamics.velocity_terms(ROBOT, q, dq) + dynamics.gravity_terms(ROBOT, q))
    assert np.allclose(dynamics.inverse_dynamics_rhs(ROBOT, q, dq, ddq), expected, atol=1e-10)


def test_nan_state_is_rejected_with_its_name():
    q = np.zeros(9)
    q[3] = np.nan
    with pytest.raises(ModelInputError, match="^q contains NaN or infinite entries$"):
        dynamics.mass_matrix(ROBOT, q)
    with pytest.raises(ModelInputError, match="^dq contains NaN"):
        dynamics.velocity_terms(ROBOT, np.zeros(9), np.full(9, np.inf))
