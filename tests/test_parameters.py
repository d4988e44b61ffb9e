"""optimise.parameters: Table I and Table IV as the model reads them, and rejected values."""

import dataclasses

import pytest

from optimise.parameters import DEFAULT_ROBOT as ROBOT
from optimise.parameters import RobotParameters


def test_bad_parameters_are_rejected():
    with pytest.raises(ValueError, match="shin_mass must be non-negative"):
        RobotParameters(shin_mass=-1.0)
    with pytest.raises(ValueError, match="foot_inertia must be finite"):
        RobotParameters(foot_inertia=float("nan"))
    with pytest.raises(ValueError, match="heel_behind_ankle"):
        dataclasses.replace(ROBOT, heel_behind_ankle=0.3)
