"""The design loop's table and rules (validate.design)."""

import math

import pytest

from validate.checks import validate_trace
from validate.design import MARGIN_FOR_CHECK, margin_for, raise_margin

#: Every check a replay of either gait reports (gait 2's names include gait 1's).
MARGIN_FIELDS = ("min_ds_duration", "swing_clearance", "max_landing_speed", "heel_landing_speed",
                 "friction_margin", "friction_load_reserve", "torque_margin", "zmp_margin",
                 "min_normal_load")


def test_every_row_names_an_optimiser_margin_and_a_sane_rule():
    from optimise.problem import MARGIN_FIELDS as OPTIMISER_FIELDS

    assert set(MARGIN_FIELDS) == set(OPTIMISER_FIELDS)
    for prefix, margin, how, amount, bound in MARGIN_FOR_CHECK:
        assert margin in OPTIMISER_FIELDS, margin
        assert how in ("add", "scale")
        assert (0 < amount < 1) if how == "scale" else (0 < amount <= bound)


def test_every_check_of_a_real_replay_maps_to_a_margin(robust_gait1_path):
    from validate.gaitfile import load_gait_file
    from validate.replay import ReplayOptions, replay

    plan = load_gait_file(robust_gait1_path)
    validation = validate_trace(plan, replay(plan, ReplayOptions(steps=1)))
    unmapped = [c.name for c in validation.checks if margin_for(c.name) is None]
    assert not unmapped, unmapped


def test_raising_adds_up_to_the_bound_and_scales_down_to_it():
    assert raise_margin(0.1, "add", 0.05, 0.3) == pytest.approx(0.15)
    assert raise_margin(0.28, "add", 0.05, 0.3) == pytest.approx(0.3)
    assert raise_margin(None, "add", 0.01, 0.05) == pytest.approx(0.01)
    assert raise_margin(0.2, "scale", 0.5, 0.05) == pytest.approx(0.1)
    assert raise_margin(0.06, "scale", 0.5, 0.05) == pytest.approx(0.05)
    assert raise_margin(math.inf, "scale", 0.5, 0.05) == pytest.approx(0.25)
