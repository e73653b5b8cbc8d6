"""Unit slips in the robot cell's parameters: refused where they are built, named.

A value typed in the wrong unit (mm for m, ms for s, degrees for rad) ran the cell and failed
later in other words ("the ball never sat in the cup"), threw "ok" with a meaningless motion
(``link_period_s=25``, ``smoothing_s=50``), or (a 20000 x 20 image) was blamed on the rendering
backend. Each is now refused where the parameters are built, with the parameter, the value and
its unit, the range and, for a value in a smaller unit, what it would be in that unit.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

os.environ.setdefault("MUJOCO_GL", "egl")

from conftest import assert_refused
from dmpmanifold.tasks.throw.cell.parameters import DEFAULT_PARAMETERS, CellParameters, assumed_parameters

DOCS = Path(__file__).resolve().parents[1] / "docs" / "robot_cell.md"


# ----------------------------------------------------------------------------- the cell's parameters

@pytest.mark.parametrize("kwargs, message", [
    (dict(link_period_s=25), "CellParameters.link_period_s = 25 s is outside its plausible range [0.001, 0.5] s; "
                             "is it in ms? 25 ms is 0.025 s"),
    (dict(interpolation_period_s=4), "CellParameters.interpolation_period_s = 4 s is outside its plausible range "
                                     "[0.001, 0.1] s; is it in ms? 4 ms is 0.004 s"),
    (dict(smoothing_s=50), "CellParameters.smoothing_s = 50 s is outside its plausible range [0, 0.5] s; "
                           "is it in ms? 50 ms is 0.05 s"),
    (dict(accel_time_s=250), "CellParameters.accel_time_s = 250 s is outside its plausible range [0.01, 2] s; "
                             "is it in ms? 250 ms is 0.25 s"),
    (dict(accel_time_s=1e-3), "CellParameters.accel_time_s = 0.001 s is outside its plausible range [0.01, 2] s"),
    (dict(link_period_s=0.9), "CellParameters.link_period_s = 0.9 s is outside its plausible range [0.001, 0.5] s"),
], ids=["link-ms", "interpolation-ms", "smoothing-ms", "accel-ms", "accel-too-short", "link-too-long"])
def test_a_time_in_ms_is_refused_with_the_hint(kwargs, message):
    # link_period_s=25 and smoothing_s=50 threw "ok" with a meaningless motion
    assert_refused(lambda: CellParameters(**kwargs), message)


@pytest.mark.parametrize("kwargs, message", [
    (dict(ball_radius_m=26), "CellParameters.ball_radius_m = 26 m is outside its plausible range [0.005, 0.2] m; "
                             "is it in mm? 26 mm is 0.026 m"),
    (dict(ball_mass_kg=90), "CellParameters.ball_mass_kg = 90 kg is outside its plausible range [0.001, 6] kg; "
                            "is it in g? 90 g is 0.09 kg"),
    (dict(ball_radius_tolerance_m=0.5), "CellParameters.ball_radius_tolerance_m = 0.5 m is outside its plausible "
                                        "range [0, 0.0065) m; is it in mm? 0.5 mm is 0.0005 m"),
    (dict(ball_radius_m=0.001), "CellParameters.ball_radius_m = 0.001 m is outside its plausible range "
                                "[0.005, 0.2] m"),
], ids=["radius-mm", "mass-g", "radius-tolerance-mm", "radius-too-small"])
def test_a_length_in_mm_or_a_mass_in_g_is_refused_with_the_hint(kwargs, message):
    # ball_radius_m=26 failed in the throw as "the ball never sat in the cup"
    assert_refused(lambda: CellParameters(**kwargs), message)


@pytest.mark.parametrize("kwargs, message", [
    (dict(servo_noise_rad=10), "CellParameters.servo_noise_rad = 10 rad is outside its plausible range "
                               "[0, 3.14159] rad; is it in degrees? 10 deg is 0.1745 rad"),
    (dict(servo_noise_rad=1e9), "CellParameters.servo_noise_rad = 1e+09 rad is outside its plausible range "
                                "[0, 3.14159] rad"),
    (dict(rim_angle_deg=0.6), "CellParameters.rim_angle_deg = 0.6 deg is outside its plausible range [5, 80] deg; "
                              "is it in radians? 0.6 rad is 34.38 deg"),
    (dict(rim_angle_deg=90.0), "CellParameters.rim_angle_deg = 90 deg is outside its plausible range [5, 80] deg"),
    (dict(mount_tilt_deg=1000), "CellParameters.mount_tilt_deg = 1000 deg is outside its plausible range "
                                "[-360, 360] deg"),
], ids=["noise-deg", "noise-absurd", "rim-rad", "rim-too-wide", "tilt"])
def test_an_angle_in_the_other_unit_is_refused_with_the_hint(kwargs, message):
    # servo_noise_rad=1e9 failed in the throw as "the ball never sat in the cup"
    assert_refused(lambda: CellParameters(**kwargs), message)


@pytest.mark.parametrize("kwargs, message", [
    (dict(speed_scale=100), "CellParameters.speed_scale = 100 is outside its plausible range [0.0001, 2]; "
                            "is it a percentage? 100 % is 1"),
    (dict(ball_mass_tolerance=5), "CellParameters.ball_mass_tolerance = 5 is outside its plausible range [0, 0.5); "
                                  "is it a percentage? 5 % is 0.05"),
    (dict(holder_friction=80), "CellParameters.holder_friction = 80 is outside its plausible range [0, 3]; "
                               "is it a percentage? 80 % is 0.8"),
    (dict(holder_friction_sd=500), "CellParameters.holder_friction_sd = 500 is outside its plausible range [0, 1]"),
    (dict(holder_restitution=1.0), "CellParameters.holder_restitution = 1 is outside its plausible range [0, 1)"),
    (dict(servo_frequency_hz=1000), "CellParameters.servo_frequency_hz = 1000 Hz is outside its plausible range "
                                    "[1, 100] Hz"),
], ids=["speed-percent", "mass-tolerance-percent", "friction-percent", "friction-sd", "restitution", "servo-hz"])
def test_a_fraction_in_percent_or_an_absurd_coefficient_isassert_refused(kwargs, message):
    assert_refused(lambda: CellParameters(**kwargs), message)


@pytest.mark.parametrize("kwargs, message", [
    (dict(joint_friction_nm=(20000, 20, 10, 2, 2, 1)),
     "CellParameters.joint_friction_nm[0] = 20000 N m is outside its plausible range [0, 1000] N m; "
     "is it in N mm? 20000 N mm is 20 N m"),
    (dict(joint_damping_nms=(10, 10, 5, 0.5, 0.5, 5000)),
     "CellParameters.joint_damping_nms[5] = 5000 N m s/rad is outside its plausible range [0, 1000] N m s/rad; "
     "is it in N mm s/rad? 5000 N mm s/rad is 5 N m s/rad"),
], ids=["friction-nmm", "damping-nmm"])
def test_a_joint_vector_names_the_joint_out_of_range(kwargs, message):
    assert_refused(lambda: CellParameters(**kwargs), message)


def test_with_checks_the_ranges_too():
    assert_refused(lambda: DEFAULT_PARAMETERS.with_(ball_radius_m=26),
             "CellParameters.ball_radius_m = 26 m is outside its plausible range [0.005, 0.2] m; "
             "is it in mm? 26 mm is 0.026 m")


def test_every_value_the_repository_uses_still_passes():
    # the defaults, the sensitivity sweep's ends (benchmarks/check_robot_cell.py), the tests'
    # edge cases (test_robot_cell, test_cell_probe) and docs/robot_cell.md's example
    assert CellParameters() == DEFAULT_PARAMETERS
    for info in assumed_parameters():
        for end in (info.low, info.high):
            v0 = getattr(DEFAULT_PARAMETERS, info.name)
            value = tuple(end * x for x in v0) if isinstance(v0, tuple) else end
            DEFAULT_PARAMETERS.with_(**{info.name: value})
    for kwargs in (dict(speed_scale=1e-3), dict(servo_noise_rad=1.0), dict(ball_radius_m=0.03),
                   dict(servo_delay_s=0.5), dict(speed_scale=0.3, accel_time_s=0.5, servo_noise_rad=0.0),
                   dict(servo_noise_rad=5e-5), dict(mount_tilt_deg=142.40748057481323), dict(smoothing_s=0)):
        CellParameters(**kwargs)


def test_docs_list_the_accepted_ranges_as_the_code_has_them():
    from dmpmanifold.tasks.throw.cell.parameters import PLAUSIBLE_RANGES, plausible_ranges_markdown

    assert set(PLAUSIBLE_RANGES) == set(DEFAULT_PARAMETERS.to_dict())
    assert plausible_ranges_markdown() in DOCS.read_text(encoding="utf-8")
