"""The analytic model (optimise) against MuJoCo on models/biped_planar.xml.

The two share nothing but Table I: MuJoCo builds its dynamics from the MJCF body tree, the analytic
model from lever tables in absolute coordinates, and the map between the coordinate sets is
validate.coordinates, written from docs/conventions.md.
"""

import mujoco
import numpy as np
import pytest

from optimise import dynamics, kinematics
from optimise.parameters import DEFAULT_ROBOT
from validate.coordinates import (
    ABS_FROM_MUJOCO,
    absolute_to_mujoco,
    force_to_mujoco,
    inertia_to_mujoco,
    mujoco_to_absolute,
)
from validate.mujoco_model import load_model

N_STATES = 60
REL_TOL = 1e-8  # both sides are exact closed forms, so only rounding remains
ROBOT = DEFAULT_ROBOT


def rel_err(a, b):
    return np.max(np.abs(a - b)) / max(np.max(np.abs(b)), 1e-300)


@pytest.fixture(scope="module")
def model():
    return load_model()


@pytest.fixture(scope="module")
def states():
    """Seeded random configurations (angles up to ~1 rad, hip anywhere) and velocities."""
    rng = np.random.default_rng(20261212)
    q = np.empty((N_STATES, 9))
    q[:, :7] = rng.uniform(-1.0, 1.0, (N_STATES, 7))
    q[:, 7] = rng.uniform(-2.0, 2.0, N_STATES)
    q[:, 8] = rng.uniform(0.3, 1.2, N_STATES)
    dq = rng.normal(0.0, 2.0, (N_STATES, 9))
    return q, dq


def mujoco_eval(model, q, dq):
    """Run MuJoCo's kinematics and inertia on one absolute state; return its data."""
    data = mujoco.MjData(model)
    data.qpos[:] = absolute_to_mujoco(q)
    data.qvel[:] = absolute_to_mujoco(dq)
    mujoco.mj_forward(model, data)
    return data


def test_total_mass(model):
    assert ROBOT.total_mass == pytest.approx(44.8, abs=1e-12)
    assert model.body_mass.sum() == pytest.approx(44.8, abs=1e-12)
    assert kinematics.body_masses(ROBOT).sum() == pytest.approx(44.8, abs=1e-12)


def test_coordinate_map_round_trip(states):
    q, _ = states
    assert np.allclose(mujoco_to_absolute(absolute_to_mujoco(q)), q, rtol=0, atol=1e-14)


def test_mass_matrix_matches_mj_fullM(model, states):
    q, dq = states
    d_analytic = dynamics.mass_matrix(ROBOT, q)
    worst = 0.0
    for k in range(N_STATES):
        data = mujoco_eval(model, q[k], dq[k])
        full = np.zeros((model.nv, model.nv))
        mujoco.mj_fullM(model, data, full)
        worst = max(worst, rel_err(inertia_to_mujoco(d_analytic[k]), full))
    assert worst < REL_TOL


def test_bias_forces_match_qfrc_bias(model, states):
    """qfrc_bias = C(q, qd) qd + g(q), which is N + Q carried into MuJoCo's coordinates."""
    q, dq = states
    bias = dynamics.velocity_terms(ROBOT, q, dq) + dynamics.gravity_terms(ROBOT, q)
    worst_total, worst_gravity = 0.0, 0.0
    for k in range(N_STATES):
        data = mujoco_eval(model, q[k], dq[k])
        worst_total = max(worst_total, rel_err(force_to_mujoco(bias[k]), data.qfrc_bias))
        still = mujoco_eval(model, q[k], np.zeros(9))
        worst_gravity = max(worst_gravity, rel_err(force_to_mujoco(dynamics.gravity_terms(ROBOT, q[k])),
                                                   still.qfrc_bias))
    assert worst_total < REL_TOL
    assert worst_gravity < REL_TOL


def test_kinetic_energy_matches_mujoco(model, states):
    q, dq = states
    ke = dynamics.kinetic_energy(ROBOT, q, dq)
    for k in range(N_STATES):
        data = mujoco_eval(model, q[k], dq[k])
        full = np.zeros((model.nv, model.nv))
        mujoco.mj_fullM(model, data, full)
        ke_mj = 0.5 * data.qvel @ full @ data.qvel
        assert ke[k] == pytest.approx(ke_mj, rel=REL_TOL)


@pytest.mark.parametrize("site", ["heel1", "toe1", "sole1", "heel2", "toe2", "sole2"])
def test_contact_points_and_jacobians_match_sites(model, states, site):
    q, dq = states
    pos = kinematics.point_position(ROBOT, q, site)
    jac = kinematics.point_jacobian(ROBOT, q, site)
    site_id = model.site(site).id
    worst_pos, worst_jac = 0.0, 0.0
    for k in range(N_STATES):
        data = mujoco_eval(model, q[k], dq[k])
        mj_pos = data.site_xpos[site_id][[0, 2]]
        jacp = np.zeros((3, model.nv))
        mujoco.mj_jacSite(model, data, jacp, None, site_id)
        mj_jac = jacp[[0, 2]]  # x and z rows; z is the paper's y
        worst_pos = max(worst_pos, rel_err(pos[k], mj_pos))
        # Analytic Jacobian is d p / d q_abs; MuJoCo's is d p / d q_mj = (d p / d q_abs) T.
        worst_jac = max(worst_jac, rel_err(jac[k] @ ABS_FROM_MUJOCO, mj_jac))
    assert worst_pos < REL_TOL
    assert worst_jac < REL_TOL


def test_centre_of_mass_matches_subtree_com(model, states):
    q, dq = states
    com = kinematics.com_position(ROBOT, q)
    vel = kinematics.com_velocity(ROBOT, q, dq)
    for k in range(N_STATES):
        data = mujoco_eval(model, q[k], dq[k])
        root = model.body("trunk").id
        assert rel_err(com[k], data.subtree_com[root][[0, 2]]) < REL_TOL
        jac = np.zeros((3, model.nv))
        mujoco.mj_jacSubtreeCom(model, data, jac, root)
        assert rel_err(vel[k], (jac @ data.qvel)[[0, 2]]) < REL_TOL


def test_joint_torques_enter_as_B_gamma(model, states):
    """MuJoCo applies actuator torque to its hinge; B Gamma carried to MuJoCo must equal that."""
    q, dq = states
    rng = np.random.default_rng(3)
    for k in range(5):
        data = mujoco_eval(model, q[k], dq[k])
        gamma = rng.uniform(-5, 5, 6)
        data.ctrl[:] = gamma
        mujoco.mj_forward(model, data)
        expected = force_to_mujoco(dynamics.input_matrix() @ gamma)
        assert np.allclose(data.qfrc_actuator, expected, rtol=0, atol=1e-12)


def test_forward_acceleration_matches(model, states):
    """Eq. (1) with no contact: qdd = D^-1 (B Gamma - N - Q) equals MuJoCo's qacc (mapped)."""
    q, dq = states
    rng = np.random.default_rng(4)
    for k in range(10):
        data = mujoco.MjData(model)
        data.qpos[:] = absolute_to_mujoco(q[k])
        data.qpos[1] += 5.0  # lift it well clear of the floor: no contact
        qk = mujoco_to_absolute(data.qpos)
        data.qvel[:] = absolute_to_mujoco(dq[k])
        gamma = rng.uniform(-5, 5, 6)
        data.ctrl[:] = gamma
        mujoco.mj_forward(model, data)
        assert data.ncon == 0
        rhs = dynamics.input_matrix() @ gamma - dynamics.velocity_terms(ROBOT, qk, dq[k]) \
            - dynamics.gravity_terms(ROBOT, qk)
        ddq = np.linalg.solve(dynamics.mass_matrix(ROBOT, qk), rhs)
        assert rel_err(absolute_to_mujoco(ddq), data.qacc) < 1e-7


def test_positive_hip_angle_puts_foot_ahead(model):
    """Sign test: thigh swung forward (hip1 > 0) puts foot 1 ahead of the hip in both models."""
    q = np.zeros(9)
    q[8] = 0.87
    q[3] = 0.3  # thigh 1, with trunk upright this is hip1 = +0.3
    q[2] = 0.3  # shin in line with thigh
    q[0] = 0.3  # foot in line: ankle angle 0
    analytic = kinematics.point_position(ROBOT, q, "ankle1")[0]
    data = mujoco_eval(model, q, np.zeros(9))
    assert data.qpos[3] == pytest.approx(0.3)  # hip1 in MuJoCo's own coordinates
    mj_ankle = data.xpos[model.body("foot1").id][0]
    assert analytic > q[7] + 0.1
    assert mj_ankle > data.qpos[0] + 0.1
    assert analytic == pytest.approx(mj_ankle, abs=1e-12)


def test_stand_keyframe_puts_soles_on_floor(model):
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.keyframe("stand").id)
    mujoco.mj_forward(model, data)
    for site in ("heel1", "toe1", "heel2", "toe2"):
        assert data.site_xpos[model.site(site).id][2] == pytest.approx(0.0, abs=1e-12)
    q = mujoco_to_absolute(data.qpos)
    for site in ("heel1", "toe1", "heel2", "toe2"):
        assert kinematics.point_position(ROBOT, q, site)[1] == pytest.approx(0.0, abs=1e-12)
