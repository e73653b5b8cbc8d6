"""The robot cell (``--flight cell``): seeded variation, release by contact, controller limits, camera, CLI."""

from __future__ import annotations

import json
import math
import os

import numpy as np
import pytest

os.environ.setdefault("MUJOCO_GL", "egl")

from dmpmanifold.cli import main
from dmpmanifold.errors import ValidationError
from dmpmanifold.robots.hp6 import DEFAULT_HP6, check_trajectory
from dmpmanifold.tasks.throw.cell.controller import controller_reference
from dmpmanifold.tasks.throw.cell.parameters import (
    DEFAULT_PARAMETERS,
    PARAMETER_TABLE,
    CellParameters,
    parameter_table_markdown,
)
from dmpmanifold.tasks.throw.cell.release import mount_tilt_for
from dmpmanifold.tasks.throw.cell.sim import (
    DEFAULT_MOUNT_TILT_DEG,
    calibrated_mount_tilt_deg,
    simulate_cell_throw,
    simulate_cell_throws,
)
from dmpmanifold.tasks.throw.executors import RobotCellExecutor, executor_for
from dmpmanifold.tasks.throw.holder import HOLDER_ORIENTATION
from dmpmanifold.tasks.throw.throw import default_task

TYPICAL = (0.6, 0.0, 0.9)  # the box centre: the throw the holder was set on


def _key(batch):
    """Everything a throw reports, as arrays, for an exact comparison."""
    return [batch.column("release_time_s"), batch.column("release_velocity_mps", 3), batch.column("r_m"),
            batch.column("alpha_rad"), batch.column("rest_position_m", 3)]


def test_same_seed_same_throws_bit_identical_and_another_seed_differs():
    R, beta, h = [0.6, 0.55], [0.0, math.radians(20)], [0.9, 1.0]
    a = simulate_cell_throws(R, beta, h, seed=7, camera=False)
    b = simulate_cell_throws(R, beta, h, seed=7, camera=False, n_jobs=2)  # same seed, other workers
    assert a.ok.all() and b.ok.all()
    for x, y in zip(_key(a), _key(b)):
        assert np.array_equal(x, y)
    assert [r.variation for r in a.results] == [r.variation for r in b.results]
    c = simulate_cell_throws(R[:1], beta[:1], h[:1], seed=8, camera=False)
    assert c.results[0].variation != a.results[0].variation
    assert c.results[0].r_m != a.results[0].r_m  # the variation changes the throw
    # the ball really varies within its tolerance
    var = a.results[0].variation
    assert abs(var.ball_mass_kg / DEFAULT_PARAMETERS.ball_mass_kg - 1) <= DEFAULT_PARAMETERS.ball_mass_tolerance
    assert abs(var.ball_radius_m - DEFAULT_PARAMETERS.ball_radius_m) <= DEFAULT_PARAMETERS.ball_radius_tolerance_m


def test_release_emerges_from_contact_and_follows_the_holder_orientation():
    tilt = calibrated_mount_tilt_deg(DEFAULT_PARAMETERS)  # the paper's procedure, on the typical throw
    assert tilt == pytest.approx(DEFAULT_MOUNT_TILT_DEG, abs=0.05)  # the stored default is what it finds
    quasi = math.degrees(mount_tilt_for(default_task(), math.radians(DEFAULT_PARAMETERS.rim_angle_deg)))
    assert 0.0 < tilt - quasi < 5.0  # the ball must be tipped a little further than "starts to tip at the peak"
    quiet = DEFAULT_PARAMETERS.without_variation()
    times = {}
    for dphi in (-1.0, 0.0, 1.0):
        res = simulate_cell_throw(*TYPICAL, params=quiet.with_(mount_tilt_deg=tilt + dphi), camera=False)
        times[dphi] = res.release_time_s
        if dphi == 0.0:
            base = res
    assert abs(base.release_delay_s) <= 0.002
    # a cup tilted further back tips the ball out earlier (the wrist pitches up through the swing)
    assert times[1.0] < times[0.0] < times[-1.0]
    # the ball leaves with its own velocity (it rolls over the rim), not the holder's
    assert np.linalg.norm(base.release_velocity_mps - base.holder_velocity_mps) > 0.05
    # elsewhere in the box the same holder lets go at another instant: near the peak, not at it
    high = simulate_cell_throw(0.6, 0.0, 1.2, params=quiet.with_(mount_tilt_deg=tilt), camera=False)
    assert 0.02 < abs(high.release_delay_s) < 0.6
    assert high.release_time_s < base.release_time_s  # higher endpoint, cup pitched up earlier: leaves earlier


def test_controller_reference_respects_its_limits():
    task = default_task()
    roll = task.motion([0.7], [math.radians(45)], [1.4])  # the box's fastest corner
    q = check_trajectory(roll.t, roll.position, HOLDER_ORIENTATION).trajectory.q[0]
    tight = DEFAULT_PARAMETERS.with_(speed_scale=0.3, accel_time_s=0.5, servo_noise_rad=0.0)
    ref = controller_reference(roll.t, q, tight, DEFAULT_HP6)
    assert ref.limited_fraction > 0  # the limits do act on this throw
    assert np.all(np.abs(ref.ip_qdot) <= ref.v_max * (1 + 1e-9))
    assert np.all(np.abs(ref.ip_qddot) <= ref.a_max * (1 + 1e-9))
    # it still arrives: the final pose is the plan's
    np.testing.assert_allclose(ref.q[-1], q[-1], atol=1e-6)
    # the typical throw within the default limits: the reference is the smoothed, delayed plan
    roll = task.motion(*([v] for v in (TYPICAL[0], TYPICAL[1], TYPICAL[2])))
    q = check_trajectory(roll.t, roll.position, HOLDER_ORIENTATION).trajectory.q[0]
    loose = controller_reference(roll.t, q, DEFAULT_PARAMETERS.with_(servo_noise_rad=0.0), DEFAULT_HP6)
    assert loose.limited_fraction == 0.0
    lag = DEFAULT_PARAMETERS.servo_delay_s + 0.5 * (DEFAULT_PARAMETERS.smoothing_s - DEFAULT_PARAMETERS.interpolation_period_s)
    k = np.searchsorted(loose.times, 2.5 + lag)
    np.testing.assert_allclose(loose.q[k], [np.interp(2.5, roll.t, q[:, j]) for j in range(6)], atol=2e-3)


def test_camera_reads_the_landing_close_to_the_true_one():
    res = simulate_cell_throw(0.65, math.radians(-15), 1.1, seed=3, camera=True)
    assert res.camera_read
    assert abs(res.r_m - res.r_true_m) < 0.005
    assert abs(math.degrees(res.alpha_rad - res.alpha_true_rad)) < 0.5
    assert res.r_m != res.r_true_m  # a reading, not the truth copied


def test_executor_for_cell_and_its_contract():
    ex = executor_for("cell", n_jobs=1, seed=4, camera=False)
    assert isinstance(ex, RobotCellExecutor) and ex.name == "cell" and ex.seed == 4
    with pytest.raises(ValidationError, match="unknown cell parameter"):
        DEFAULT_PARAMETERS.with_(nonsense=1)
    with pytest.raises(ValidationError, match="rim_angle_deg"):
        CellParameters(rim_angle_deg=90.0)
    table = parameter_table_markdown()
    for info in PARAMETER_TABLE:
        assert f"`{info.name}`" in table
        assert info.kind in ("source", "assumption")
        assert info.kind == "source" or info.low is not None


def test_cli_simulate_cell_trials_json(capsys):
    assert main(["simulate", "--flight", "cell", "--R-m", "0.6", "--beta-deg", "5", "--h-m", "0.9",
                 "--trials", "2", "--seed", "2", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["flight"] == "cell" and out["seed"] == 2 and len(out["trials"]) == 2
    assert out["plan"]["release"]["time_s"] == pytest.approx(default_task().release([0.6], [math.radians(5)], [0.9]).time_s[0])
    for t in out["trials"]:
        assert set(t["release"]) >= {"time_s", "velocity_mps", "speed_mps"}
        assert set(t["landing"]) >= {"r_m", "alpha_deg"}
        assert 0.3 < t["landing"]["r_m"] < 2.5
    assert out["trials"][0]["landing"]["r_m"] != out["trials"][1]["landing"]["r_m"]  # two different throws
