"""Lengths typed in mm are refused where they are given, with the unit hint (they used to be
accepted and fail far from the cause, or to run as a meaningless set-up)."""

import re

import pytest

from dmpmanifold.errors import ValidationError
from dmpmanifold.robots.hp6 import DEFAULT_HP6, HP6
from dmpmanifold.tasks.strike.cell import MujocoStrikeCell

# (constructor, its length argument, the range's text)
LENGTHS = {
    # 100 for the 0.10 m striker: accepted, every IK sample of the task then failed out of reach
    "tool_offset": (HP6, "[0, 0.5] m"),
    # 0.9 for 0.9 mm: accepted below the old 1 m bound, the puck placed anywhere on or off the table
    "puck_placement_sd_m": (MujocoStrikeCell, "[0, 0.1] m"),
}


@pytest.mark.parametrize("name, value, words", [
    ("tool_offset", 100, "tool_offset = 100 m is outside its plausible range [0, 0.5] m; is it in mm? 100 mm is 0.1 m"),
    ("puck_placement_sd_m", 0.9, "puck_placement_sd_m = 0.9 m is outside its plausible range [0, 0.1] m; "
                                 "is it in mm? 0.9 mm is 0.0009 m"),
])
def test_a_length_in_mm_is_refused_with_the_hint(name, value, words):
    make, _ = LENGTHS[name]
    with pytest.raises(ValidationError) as info:
        make(**{name: value})
    assert str(info.value) == words


@pytest.mark.parametrize("name, value", [("tool_offset", v) for v in (-0.01, 0.51, 60.0)]
                         + [("puck_placement_sd_m", v) for v in (-0.001, 0.11, 3.0)])
def test_a_length_outside_its_range_is_refused_by_name(name, value):
    make, shown = LENGTHS[name]
    with pytest.raises(ValidationError, match=rf"^{name} = .* m is outside its plausible range {re.escape(shown)}"):
        make(**{name: value})


def test_the_shipped_tools_lie_in_the_range():
    from dmpmanifold.tasks.strike.task import STRIKER_LENGTH_M, StrikeTask

    # the throw's ball holder (the default), the strike's striker, a bare flange and the bounds
    for value in (DEFAULT_HP6.tool_offset, STRIKER_LENGTH_M, 0.0, 0.5):
        assert HP6(tool_offset=value).tool_offset == value
    assert StrikeTask().arm.tool_offset == STRIKER_LENGTH_M


def test_the_default_and_the_tested_placement_sds_are_accepted():
    assert MujocoStrikeCell().puck_placement_sd_m == 0.0
    for value in (0.003, 0.1):  # the cell tests' 3 mm, the bound
        assert MujocoStrikeCell(puck_placement_sd_m=value).puck_placement_sd_m == value
