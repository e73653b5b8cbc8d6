"""Lengths typed in mm are refused where they are given, with the unit hint (they used to be
accepted and fail far from the cause, or to run as a meaningless set-up)."""

import re

import numpy as np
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


@pytest.mark.parametrize("name, value, words", [
    # the HP6's DH table in mm built an arm 1000 times its size, every plan then out of reach
    ("a2", 570, "a2 = 570 m is outside its plausible range (0, 3] m; is it in mm? 570 mm is 0.57 m"),
    ("d4", -635, "d4 = -635 m is outside its plausible range [-3, 3] m; is it in mm? -635 mm is -0.635 m"),
    ("base_height", 450, "base_height = 450 m is outside its plausible range (0, 3] m; is it in mm? 450 mm is 0.45 m"),
    ("base_height", 0.0, "base_height = 0 m is outside its plausible range (0, 3] m"),
])
def test_the_arms_lengths_in_mm_are_refused_with_the_hint(name, value, words):
    with pytest.raises(ValidationError) as info:
        HP6(**{name: value})
    assert str(info.value) == words


def test_joint_ranges_in_radians_are_refused_and_a_narrow_arm_in_degrees_is_not():
    lo, hi = DEFAULT_HP6.lower_limits_deg, DEFAULT_HP6.upper_limits_deg
    # typed in radians: every joint within 12.6 "deg", every plan then failed its joint limits
    with pytest.raises(ValidationError, match=r"give every joint a range of at most 12.6 deg; are they in radians\? "
                                              r"In degrees they would be \[-170.0, -90.0, "):
        HP6(lower_limits_deg=tuple(np.radians(lo)), upper_limits_deg=tuple(np.radians(hi)))
    # a cautious arm in degrees (every joint +-10 deg) and the real one build
    assert HP6(lower_limits_deg=(-10.0,) * 6, upper_limits_deg=(10.0,) * 6).upper_limits_deg == (10.0,) * 6
    assert HP6(a1=0.16, a2=0.6, a3=0.14, d4=-0.6, d6=-0.1, base_height=0.5).a2 == 0.6
