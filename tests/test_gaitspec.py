"""gaitspec: the contract both halves share, and that each half uses it rather than a copy."""

import argparse

import numpy as np
import pytest

import gaitspec
from gaitspec import (
    COORDINATE_NAMES,
    JOINT_NAMES,
    MAX_SPEED,
    SWAP_COORDINATES,
    SWAP_JOINTS,
    gait_file_name,
    parse_speed,
)


def test_named_indices_follow_the_coordinate_names():
    for name in COORDINATE_NAMES:
        assert COORDINATE_NAMES[getattr(gaitspec, name.upper())] == name
    assert [COORDINATE_NAMES[i] for i in range(9)[gaitspec.HIP]] == ["x", "y"]


def test_relabelling_swaps_the_legs_and_is_an_involution():
    swapped = [COORDINATE_NAMES[i] for i in SWAP_COORDINATES]
    assert swapped == ["qf2", "qf1", "q4", "q3", "q2", "q1", "q5", "x", "y"]
    assert [SWAP_COORDINATES[i] for i in SWAP_COORDINATES] == list(range(9))
    # A torque vector: each joint becomes the same joint of the other leg.
    other_leg = {"1": "2", "2": "1"}
    assert [JOINT_NAMES[i] for i in SWAP_JOINTS] == [n[:-1] + other_leg[n[-1]] for n in JOINT_NAMES]


def test_the_analytic_relabelling_uses_the_contract():
    from optimise.impact import relabel
    from optimise.parameters import DEFAULT_ROBOT

    rng = np.random.default_rng(3)
    q, dq = rng.normal(size=(5, 9)), rng.normal(size=(5, 9))
    q_new, dq_new = relabel(DEFAULT_ROBOT, q, dq)
    angles = list(range(7)) + [gaitspec.Y]  # x is re-measured from the new stance foot
    np.testing.assert_array_equal(q_new[:, angles], q[:, list(SWAP_COORDINATES)][:, angles])
    np.testing.assert_array_equal(dq_new, dq[:, list(SWAP_COORDINATES)])


def test_gait_file_names():
    assert gait_file_name(1, 0.5) == "gait1_v0.500.json"
    assert gait_file_name(2, 0.6, "walkable") == "gait2_v0.600_walkable.json"
    assert gait_file_name(1, 0.8, "walkable", {"knee": 12.5, "hip": 35.0}) == \
        "gait1_v0.800_walkable_hip35_knee12.5.json"
    assert gait_file_name(1, 0.8, "walkable", {}) == gait_file_name(1, 0.8, "walkable")
    # Two speeds that round alike at 3 decimals name one file.
    assert gait_file_name(1, 0.5004) == gait_file_name(1, 0.5)


def test_both_halves_name_gait_files_through_the_contract():
    import optimise.table
    import validate.gait_source
    import validate.table

    assert optimise.table.gait_file_name is gait_file_name
    assert validate.table.gait_file_name is gait_file_name
    assert validate.gait_source.cache_path(2, 0.6).name == "gait2_v0.600_walkable.json"


def test_both_commands_parse_speeds_through_the_contract():
    import optimise.cli
    import validate.cli

    assert optimise.cli.speed_value is parse_speed and validate.cli._speed is parse_speed
    assert optimise.cli.MAX_SPEED == validate.cli.MAX_SPEED == MAX_SPEED


@pytest.mark.parametrize("text", ["abc", "nan", "inf", "0", "-0.5", f"{MAX_SPEED * 1.01}"])
def test_bad_speeds_raise_a_one_line_argparse_error(text):
    with pytest.raises(argparse.ArgumentTypeError) as err:
        parse_speed(text)
    assert "\n" not in str(err.value) and "speed" in str(err.value)


def test_good_speeds_parse():
    assert parse_speed("0.5") == 0.5 and parse_speed(f"{MAX_SPEED}") == MAX_SPEED


def test_the_landing_limit_is_the_heels_for_gait_2_once_it_has_one():
    from gaitspec import landing_limit_field

    heel = {"max_landing_speed": 0.2, "heel_landing_speed": 0.4}
    assert landing_limit_field(1, heel) == "max_landing_speed"
    assert landing_limit_field(2, heel) == "heel_landing_speed"
    assert landing_limit_field(2, {"max_landing_speed": 0.2, "heel_landing_speed": None}) \
        == "max_landing_speed"
    assert landing_limit_field(2, {}) == "max_landing_speed"


def test_torque_limits_parse_through_the_contract():
    import optimise.cli
    import validate.cli

    assert optimise.cli.parse_torque_limit is gaitspec.parse_torque_limit
    assert validate.cli.parse_torque_limit is gaitspec.parse_torque_limit
    assert gaitspec.parse_torque_limit("knee=12.5") == ("knee", 12.5)
    assert gaitspec.parse_torque_limit(" hip =35") == ("hip", 35.0)
    # In the contract's order, whatever the order given; a joint given twice is an error.
    assert list(gaitspec.torque_limits([("knee", 12.5), ("ankle", 25)])) == ["knee", "ankle"]
    with pytest.raises(ValueError, match="^the knee torque limit is given twice$"):
        gaitspec.torque_limits([("knee", 12.5), ("knee", 11)])


@pytest.mark.parametrize("text, message", [
    ("knee", "torque limit must be JOINT=N*m, got 'knee'"),
    ("elbow=3", "torque limit joint must be one of hip, knee, ankle, got 'elbow'"),
    ("knee=abc", "torque limit must be a number of N*m, got 'abc'"),
    ("knee=0", "torque limit must be a positive number of N*m, got '0'"),
    ("knee=-1", "torque limit must be a positive number of N*m, got '-1'"),
    ("knee=inf", "torque limit must be a positive number of N*m, got 'inf'"),
])
def test_bad_torque_limits_raise_a_one_line_argparse_error(text, message):
    with pytest.raises(argparse.ArgumentTypeError) as err:
        gaitspec.parse_torque_limit(text)
    assert str(err.value) == message
