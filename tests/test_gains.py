"""validate.gains: the controller's rows for a plan: Bryson's weights, the nominal, the periodic
LQR (its linearised closed loop contracts over a step), the fixed PD, the design kept per plan,
and the same gains bit for bit whichever BLAS kernels the machine's CPU selects."""

import os
import subprocess
import sys

import numpy as np
import pytest

from validate import gains
from validate.controller import LATE_LIMIT, SWAP_STATE
from validate.coordinates import ACTUATOR_QPOS
from validate.mujoco_model import DEFAULT_MODEL_PATH, motor_model, replay_model
from validate.servo import Servo


def test_the_weights_are_brysons_rule_in_physical_units():
    q, r = gains.weights(np.array([20.0, 10.0, 30.0, 30.0, 10.0, 20.0]))
    np.testing.assert_allclose(np.diag(q)[:9], 1 / 0.03 ** 2)   # 30 mrad (or mm) of error
    np.testing.assert_allclose(np.diag(q)[9:], 1.0)             # 1 rad/s (or m/s)
    np.testing.assert_allclose(np.diag(r), 1 / (0.1 * np.array([20, 10, 30, 30, 10, 20.0])) ** 2)
    assert not (q - np.diag(np.diag(q))).any() and not (r - np.diag(np.diag(r))).any()


@pytest.fixture(scope="module")
def lqr(walkable_gait1):
    return gains.design_controller(walkable_gait1, model_path=DEFAULT_MODEL_PATH)


def test_the_rows_cover_each_phase_and_its_late_limit(lqr, walkable_gait1):
    late = int(round(LATE_LIMIT / 0.001))
    assert lqr.ds.planned == round(walkable_gait1.t_ds / 0.001)
    assert lqr.ss.planned == round(walkable_gait1.t_ss / 0.001)
    for phase in (lqr.ds, lqr.ss):
        assert phase.rows >= phase.planned + late + 1
        assert phase.gain.shape == (phase.rows, 6, 18) and phase.a.shape == (phase.rows, 18, 18)
        assert np.all(np.isfinite(phase.gain))
    # The feedforward is the plan's own torque (its first sample).
    np.testing.assert_allclose(lqr.ds.feedforward[0], walkable_gait1.torque[0], atol=1e-9)


def test_the_linearised_closed_loop_contracts_over_a_step(lqr):
    n_ds, n_ss = lqr.settings["nominal_samples"]["ds"], lqr.settings["nominal_samples"]["ss"]
    rows = [(lqr.ds, i) for i in range(n_ds)] + [(lqr.ss, i) for i in range(n_ss)]
    monodromy = np.eye(18)
    for phase, i in rows:
        monodromy = (phase.a[i] - phase.b[i] @ phase.gain[i]) @ monodromy
    relabel = np.eye(18)[SWAP_STATE]
    assert np.max(np.abs(np.linalg.eigvals(relabel @ monodromy))) < 0.9
    open_loop = np.eye(18)
    for phase, i in rows:
        open_loop = phase.a[i] @ open_loop
    assert np.max(np.abs(np.linalg.eigvals(relabel @ open_loop))) > 1.0  # walking is unstable alone


def test_the_nominal_is_a_step_of_the_ideal_servos_replay(walkable_gait1):
    nominal = gains.nominal(walkable_gait1, motor_model(replay_model()), Servo())
    n = nominal.states.shape[0]
    assert nominal.n_ds == round(walkable_gait1.t_ds / 0.001)   # gait 1: at the plan's time
    assert abs(n * 0.001 - walkable_gait1.step_time) < 0.02     # one step, sensed to sensed
    assert abs(nominal.states[0, 1] - walkable_gait1.q[0, 8]) < 0.01  # the hip's height


def test_the_fixed_pd_is_kp_and_kd_on_the_joints(walkable_gait1):
    pd = gains.design_controller(walkable_gait1, kind="pd", model_path=DEFAULT_MODEL_PATH)
    gain = pd.ds.gain[0]
    for j, column in enumerate(ACTUATOR_QPOS):
        assert gain[j, column] == gains.PD_KP[j] and gain[j, 9 + column] == gains.PD_KD[j]
    assert np.count_nonzero(gain) == 12 and not pd.ds.predicts


def test_a_plans_design_is_kept_and_a_kind_is_checked(walkable_gait1, lqr):
    assert gains.design_controller(walkable_gait1, model_path=DEFAULT_MODEL_PATH) is lqr
    with pytest.raises(ValueError, match="controller must be one of lqr, pd, got 'mpc'"):
        gains.design_controller(walkable_gait1, kind="mpc", model_path=DEFAULT_MODEL_PATH)


_DIGEST = """
import hashlib, sys
import numpy as np
from validate.gaitfile import load_gait_file
from validate.gains import design_controller
from validate.mujoco_model import DEFAULT_MODEL_PATH
from validate.replay import ReplayOptions, replay
plan = load_gait_file(sys.argv[1])
t = design_controller(plan, model_path=DEFAULT_MODEL_PATH)
h = hashlib.sha256()
for phase in (t.ds, t.ss):
    for a in (phase.gain, phase.a, phase.b, phase.reference):
        h.update(np.ascontiguousarray(a).tobytes())
h.update(replay(plan, ReplayOptions(steps=1)).qpos.tobytes())
print(h.hexdigest())
"""


def test_the_gains_and_the_replay_are_the_same_bits_under_every_blas_kernel(walkable_gait1_path):
    digests = set()
    for kernel in ("Haswell", "SkylakeX", "Sandybridge"):
        env = dict(os.environ, OPENBLAS_CORETYPE=kernel)
        out = subprocess.run([sys.executable, "-c", _DIGEST, str(walkable_gait1_path)], env=env,
                             capture_output=True, text=True, timeout=300)
        assert out.returncode == 0, out.stderr[-2000:]
        digests.add(out.stdout.strip())
    assert len(digests) == 1
