"""The robustness ensemble's robots (validate.model_errors): seeded, within their ranges, and
applied to the model as physics says (masses and inertias scale, friction is set on every
contact geom)."""

import dataclasses

import numpy as np
import pytest

from validate.model_errors import (
    DELAY_SAMPLES,
    ERROR_FAMILIES,
    FRICTION_RANGE,
    JOINT_OFFSET,
    MASS_SPREAD,
    NOMINAL,
    ROBOT_BODIES,
    TORQUE_GAIN_SPREAD,
    ModelError,
    one_family,
    perturbed_model,
    sample_model_errors,
)
from validate.mujoco_model import CONTACT_GEOMS, replay_model
from validate.servo import SERVO_PERIOD


def test_the_ensemble_is_seeded_and_nested():
    a, b = sample_model_errors(6), sample_model_errors(6)
    assert a == b
    assert sample_model_errors(16)[:6] == a  # robot i is the same in any larger ensemble
    assert sample_model_errors(3) != sample_model_errors(3, seed=1)
    with pytest.raises(ValueError, match="non-negative"):
        sample_model_errors(-1)


def test_every_robot_is_inside_the_stated_ranges():
    for e in sample_model_errors(32):
        assert np.all(np.abs(np.array(e.mass_scale) - 1) <= MASS_SPREAD)
        assert FRICTION_RANGE[0] <= e.friction <= FRICTION_RANGE[1]
        assert np.all(np.abs(e.joint_offset) <= JOINT_OFFSET)
        assert np.all(np.abs(np.array(e.torque_gain) - 1) <= TORQUE_GAIN_SPREAD)
        samples = e.delay / SERVO_PERIOD
        assert samples == round(samples) and DELAY_SAMPLES[0] <= samples <= DELAY_SAMPLES[1]
    # Every whole-sample delay of the range is drawn.
    assert {round(e.delay / SERVO_PERIOD) for e in sample_model_errors(32)} == {0, 1, 2, 3}
    assert NOMINAL.delay is None  # the nominal robot has the replay's own delay


def test_perturbed_model_scales_each_body_and_sets_friction():
    model = replay_model()
    scale = tuple(1.0 + 0.01 * (i + 1) for i in range(len(ROBOT_BODIES)))
    out = perturbed_model(model, ModelError(mass_scale=scale, friction=0.55),
                          contact_geoms=CONTACT_GEOMS)
    for name, s in zip(ROBOT_BODIES, scale, strict=True):
        b = model.body(name).id
        assert out.body_mass[b] == pytest.approx(model.body_mass[b] * s)
        np.testing.assert_allclose(out.body_inertia[b], model.body_inertia[b] * s)
    for name in CONTACT_GEOMS:
        assert out.geom_friction[out.geom(name).id, 0] == pytest.approx(0.55)
    # The source model is untouched, and the nominal robot changes nothing.
    assert model.geom_friction[model.geom("floor").id, 0] != pytest.approx(0.55)
    same = perturbed_model(model, NOMINAL, contact_geoms=CONTACT_GEOMS)
    assert np.array_equal(same.body_mass, model.body_mass)


def test_one_family_keeps_only_that_familys_errors():
    # The families cover every field of a robot, each once.
    fields = [f for names in ERROR_FAMILIES.values() for f in names]
    assert sorted(fields) == sorted(f.name for f in dataclasses.fields(ModelError))
    robot = sample_model_errors(1)[0]
    for family, names in ERROR_FAMILIES.items():
        alone = one_family(robot, family)
        for field in dataclasses.fields(ModelError):
            expected = robot if field.name in names else NOMINAL
            assert getattr(alone, field.name) == getattr(expected, field.name), (family, field)
    with pytest.raises(ValueError, match="unknown model-error family 'wind': one of masses, "
                                         "friction, offsets, torque gains, delay"):
        one_family(robot, "wind")
