"""models/biped_planar.xml: generated from Table I, loads, stands, and fails loudly when broken."""

import numpy as np
import pytest

from optimise.parameters import DEFAULT_ROBOT
from validate.model_check import (
    CHECK_DELAYS,
    PIVOT_SLIP_LIMIT,
    standing_check,
    toe_pivot_check,
    torque_step_cases,
    torque_step_check,
)
from validate.mujoco_model import DEFAULT_MODEL_PATH as MODEL_PATH
from validate.mujoco_model import ModelFileError, load_model
from validate.servo import Servo
from validate.status import CheckStatus


def test_model_matches_table_i_and_iv():
    model = load_model()
    assert model.nq == model.nv == 9 and model.nu == 6
    for body, mass, inertia in [("trunk", 29.0, 0.8), ("thigh1", 5.0, 0.07), ("shin2", 2.2, 0.03),
                                ("foot1", 0.7, 0.002)]:
        assert model.body(body).mass[0] == pytest.approx(mass)
        assert model.body(body).inertia[1] == pytest.approx(inertia)
    limits = dict(zip(("ankle1", "knee1", "hip1", "hip2", "knee2", "ankle2"), DEFAULT_ROBOT.limits.torque, strict=True))
    for name, limit in limits.items():
        assert tuple(model.actuator(name).forcerange) == (-limit, limit)
    assert model.geom("floor").friction[0] == pytest.approx(0.7)
    assert model.geom("foot1_sole").friction[0] == pytest.approx(0.7)
    assert not model.dof_armature.any() and not model.dof_damping.any()
    for axis in model.jnt_axis[2:]:
        assert tuple(axis) == (0.0, -1.0, 0.0)


@pytest.mark.parametrize("delay", CHECK_DELAYS)
def test_model_stands_on_its_soles_under_the_servo(delay):
    report = standing_check(load_model(), servo=Servo(delay=delay))
    assert report.status is CheckStatus.PASS, report.messages
    assert report.mean_normal_force == pytest.approx(report.weight, rel=1e-3)


def test_standing_check_fails_when_the_joints_go_limp():
    report = standing_check(load_model(), gain_scale=0.0)
    assert report.status is CheckStatus.FAIL
    assert report.non_sole_contacts > 0 or abs(report.mean_normal_force / report.weight - 1) > 0.01


@pytest.mark.parametrize("delay", CHECK_DELAYS)
def test_soles_stay_loaded_when_the_ankle_torques_step(delay):
    model = load_model()
    report = torque_step_check(model, servo=Servo(delay=delay))
    assert report.status is CheckStatus.PASS, report.messages
    assert len(report.cases) == 24 and report.lifted == ()
    weight = model.body_mass.sum() * 9.81
    # Each sole carries about half the weight; its least force is still a large part of that.
    assert report.min_sole_force > 0.25 * weight
    # Measured centres of pressure stay on the sole (heel 70 mm behind, toe 140 mm ahead).
    lo, hi = report.cop_range
    assert -0.0701 <= lo < 0.0 < hi <= 0.1401


def test_torque_step_check_fails_with_a_much_stiffer_impedance():
    # solimp (0.99, 0.999): a loaded corner sits so close to zero penetration that it rises
    # through it between two steps, and the whole sole loses its force for a step.
    model = load_model()
    for name in ("floor", "foot1_sole", "foot2_sole"):
        model.geom_solimp[model.geom(name).id, :2] = (0.99, 0.999)
    report = torque_step_check(model)
    assert report.status is CheckStatus.FAIL
    assert report.min_sole_force <= 0.01 * model.body_mass.sum() * 9.81
    assert report.messages[0].startswith("a sole lifted (")


@pytest.mark.parametrize("delay", CHECK_DELAYS)
def test_pressed_toe_pivots_neither_lift_nor_slide(delay):
    report = toe_pivot_check(MODEL_PATH, servo=Servo(delay=delay))
    assert report.status is CheckStatus.PASS, report.messages
    assert len(report.cases) == 18 and report.lifted == () and report.slid == ()
    # Pressed with at least 40 N, the toe keeps a good part of it and stays put.
    assert report.min_toe_force > 10.0 and report.max_toe_speed < PIVOT_SLIP_LIMIT


def test_toe_pivot_check_fails_with_mujocos_default_impedance():
    # solimp (0.9, 0.95): the toe corner rises through zero penetration while pressed and the
    # foot slides; the quickest pivots show it.
    report = toe_pivot_check(MODEL_PATH, solimp=(0.9, 0.95, 0.001),
                             cases=((40.0, -0.3, 0.15), (40.0, -0.5, 0.15)))
    assert report.status is CheckStatus.FAIL and len(report.lifted) == 2
    assert report.min_toe_force <= 0.01 * load_model().body_mass.sum() * 9.81
    assert report.messages[0].startswith("the toe lifted (")


def test_torque_step_cases_are_distinct_steps_and_the_hold_is_the_replays_rule():
    from validate.gains import weights
    from validate.model_check import standing_gains

    cases = torque_step_cases()
    assert all(abs(a - b) >= 10.0 for a, b in cases) and len(set(cases)) == len(cases)
    hold = standing_gains(load_model())
    # Linearised with the soles in the floor and the replay's weights: a stabilising hold, but
    # for the two neutral modes of a robot standing on a floor (its sliding, which no torque
    # moves, and its position along the floor).
    closed = np.sort(np.abs(np.linalg.eigvals(hold.a - hold.b @ hold.gain)))
    assert closed[-1] <= 1.0 + 1e-5 and closed[-3] < 1.0
    q, r = weights(load_model().actuator_forcerange[:, 1])
    assert q.shape == (18, 18) and r.shape == (6, 6)


def test_the_impedance_is_the_largest_with_which_every_check_passes():
    # The rule that chose solimp (design.model_builder.CONTACT_SOLIMP): 0.1 more at zero penetration
    # and a pressed toe lifts while its foot pivots, with the servo's default delay.
    report = toe_pivot_check(MODEL_PATH, solimp=(0.7, 0.95, 0.001))
    assert report.status is CheckStatus.FAIL and (report.lifted or report.slid)


def test_missing_model_file(tmp_path):
    with pytest.raises(ModelFileError, match=r"^model file not found: .*absent\.xml$"):
        load_model(tmp_path / "absent.xml")


def test_malformed_model_file(tmp_path):
    bad = tmp_path / "bad.xml"
    bad.write_text("<mujoco><worldbody><body name='a'>")
    with pytest.raises(ModelFileError, match=r"^model file .*bad\.xml is not valid MJCF: "):
        load_model(bad)


def test_wrong_model_file(tmp_path):
    other = tmp_path / "other.xml"
    other.write_text("<mujoco><worldbody><body><joint type='hinge'/><geom size='0.1'/></body>"
                     "</worldbody></mujoco>")
    with pytest.raises(ModelFileError, match="is not the planar biped: joints"):
        load_model(other)
