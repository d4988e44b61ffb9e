"""validate.radii: each family's robots at a size, the bisection to the boundary, and the radii
of a designed gait."""

import numpy as np
import pytest

from validate import radii
from validate.model_errors import NOMINAL, ROBOT_BODIES
from validate.replay import ReplayOptions


def test_the_robots_of_a_size_lie_on_the_size():
    for family in ("offsets", "masses", "torque gains"):
        robots = radii.robots(family, 0.02)
        assert len(robots) == radii.DIRECTIONS
        for e in robots:
            field = {"offsets": e.joint_offset, "masses": e.mass_scale, "torque gains": e.torque_gain}[family]
            deviation = np.asarray(field) - (0.0 if family == "offsets" else 1.0)
            assert np.max(np.abs(deviation)) == pytest.approx(0.02)  # the largest entry is the size
    assert len(radii.robots("masses", 0.1)[0].mass_scale) == len(ROBOT_BODIES)
    assert radii.robots("delay", 3)[0].delay == pytest.approx(0.003)
    assert radii.robots("friction", 0.4)[0].friction == 0.4
    assert radii.robots("offsets", 0.02) == radii.robots("offsets", 0.02)  # seeded


@pytest.mark.parametrize("family, boundary, expected", [
    ("offsets", 0.0037, 3.5), ("delay", 5.5, 5.0), ("masses", 0.123, 12.0)])
def test_bisection_finds_the_boundary_to_its_resolution(monkeypatch, family, boundary, expected):
    monkeypatch.setattr(radii, "_passes", lambda plan, options, f, size, known: size <= boundary)
    found = radii.family_radius(None, ReplayOptions(), family)
    assert found.size == pytest.approx(expected, abs=radii.RESOLUTION[family] * radii.UNITS[family][1])
    assert found.size <= boundary * radii.UNITS[family][1] and not found.at_least


def test_the_lowest_friction_is_found_from_the_models_down(monkeypatch):
    monkeypatch.setattr(radii, "_passes", lambda plan, options, f, size, known: size >= 0.42)
    found = radii.family_radius(None, ReplayOptions(), "friction")
    assert 0.42 <= found.size <= 0.42 + radii.RESOLUTION["friction"]
    assert found.evaluated[0] == (pytest.approx(0.7), True)  # the model's own friction first


def test_a_plan_that_fails_on_the_model_has_no_radius_and_one_that_never_fails_its_limit(monkeypatch):
    monkeypatch.setattr(radii, "_passes", lambda *a: False)
    assert radii.family_radius(None, ReplayOptions(), "offsets").size is None
    monkeypatch.setattr(radii, "_passes", lambda *a: True)
    found = radii.family_radius(None, ReplayOptions(), "offsets")
    assert found.at_least and found.size == pytest.approx(radii.SEARCH_LIMIT["offsets"] * 1e3)
    assert "fails on the model itself" in radii.Radius("delay", None, "ms", False, ()).describe()


def test_each_robot_is_replayed_once_across_the_families(monkeypatch):
    replayed = []

    def replay(plan, options, *, error):
        replayed.append(error)
        return error

    class Verdict:  # a robot passes unless it has encoder offsets beyond 5 mrad
        def __init__(self, error):
            self.status = radii.CheckStatus.FAIL if max(map(abs, error.joint_offset)) > 0.005 \
                else radii.CheckStatus.PASS

    monkeypatch.setattr(radii, "replay", replay)
    monkeypatch.setattr(radii, "validate_trace", lambda plan, trace: Verdict(trace))
    known = {}
    for family in ("offsets", "masses", "torque gains"):
        radii.family_radius(None, ReplayOptions(), family, known=known)
    # The model itself (every direction at size zero, in each family) is replayed once.
    assert replayed.count(NOMINAL) == 1
    assert len(replayed) == len(set(replayed))
    found = radii.family_radius(None, ReplayOptions(), "offsets", known=known)
    assert found.size == pytest.approx(5.0, abs=0.5) and len(replayed) == len(set(replayed))


def test_a_designed_gaits_delay_radius_covers_the_servos_delays(walkable_gait1):
    found = radii.family_radius(walkable_gait1, ReplayOptions(steps=10), "delay")
    assert found.size is not None and found.size >= 3.0   # it walks with 3 ms, as validated
    assert NOMINAL.delay is None
