"""Lengths typed in mm are refused where they are given, with the unit hint (they used to be
accepted and fail far from the cause, or to run as a meaningless set-up)."""

import pytest

from dmpmanifold.errors import ValidationError
from dmpmanifold.robots.hp6 import DEFAULT_HP6, HP6


def test_a_tool_offset_in_mm_is_refused_with_the_hint():
    # 100 for the 0.10 m striker: accepted, every IK sample of the task then failed out of reach
    with pytest.raises(ValidationError) as info:
        HP6(tool_offset=100)
    assert str(info.value) == ("tool_offset = 100 m is outside its plausible range [0, 0.5] m; "
                               "is it in mm? 100 mm is 0.1 m")


@pytest.mark.parametrize("value", [-0.01, 0.51, 60.0])
def test_a_tool_offset_outside_its_range_is_refused_by_name(value):
    with pytest.raises(ValidationError, match=r"^tool_offset = .* m is outside its plausible range \[0, 0\.5\] m"):
        HP6(tool_offset=value)


def test_the_shipped_tools_lie_in_the_range():
    from dmpmanifold.tasks.strike.task import STRIKER_LENGTH_M, StrikeTask

    # the throw's ball holder (the default), the strike's striker, a bare flange and the bounds
    for value in (DEFAULT_HP6.tool_offset, STRIKER_LENGTH_M, 0.0, 0.5):
        assert HP6(tool_offset=value).tool_offset == value
    assert StrikeTask().arm.tool_offset == STRIKER_LENGTH_M


def test_a_puck_placement_sd_in_mm_is_refused_with_the_hint():
    from dmpmanifold.tasks.strike.cell import MujocoStrikeCell

    # 0.9 for 0.9 mm: accepted below the old 1 m bound, the puck placed anywhere on the table
    with pytest.raises(ValidationError) as info:
        MujocoStrikeCell(puck_placement_sd_m=0.9)
    assert str(info.value) == ("puck_placement_sd_m = 0.9 m is outside its plausible range [0, 0.1] m; "
                               "is it in mm? 0.9 mm is 0.0009 m")


@pytest.mark.parametrize("value", [-0.001, 0.11, 3.0])
def test_a_puck_placement_sd_outside_its_range_is_refused_by_name(value):
    from dmpmanifold.tasks.strike.cell import MujocoStrikeCell

    with pytest.raises(ValidationError,
                       match=r"^puck_placement_sd_m = .* m is outside its plausible range \[0, 0\.1\] m"):
        MujocoStrikeCell(puck_placement_sd_m=value)


def test_the_default_and_the_tested_placement_sds_are_accepted():
    from dmpmanifold.tasks.strike.cell import MujocoStrikeCell

    assert MujocoStrikeCell().puck_placement_sd_m == 0.0
    for value in (0.003, 0.1):  # the cell tests' 3 mm, the bound
        assert MujocoStrikeCell(puck_placement_sd_m=value).puck_placement_sd_m == value
