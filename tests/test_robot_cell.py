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


# ----------------------------------------------------------------------------- the Python API's rough edges

def test_the_cell_package_exports_its_public_names_without_loading_mujoco():
    # docs/robot_cell.md names them; `from dmpmanifold.tasks.throw.cell import CellParameters` failed
    import subprocess
    import sys

    import dmpmanifold.tasks.throw.cell as cell
    from dmpmanifold.tasks.throw.cell import sim
    from dmpmanifold.tasks.throw import executors

    assert cell.CellParameters is CellParameters and cell.simulate_cell_throws is simulate_cell_throws
    assert cell.simulate_cell_throw is simulate_cell_throw and cell.CellBatchResult is sim.CellBatchResult
    assert cell.RobotCellExecutor is executors.RobotCellExecutor and cell.DEFAULT_PARAMETERS is DEFAULT_PARAMETERS
    assert set(cell.__all__) <= set(dir(cell))
    code = ("import sys; from dmpmanifold.tasks.throw.cell import CellParameters; CellParameters(); "
            "print(sorted(m for m in ('mujoco', 'cv2') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"  # importing the package still loads neither


def test_cell_parameters_take_numpy_reals_and_refuse_what_is_no_number():
    p = CellParameters(servo_noise_rad=np.float32(1e-5), link_period_s=np.float64(0.02), smoothing_s=np.int64(0),
                       joint_friction_nm=np.array([20, 20, 10, 2, 2, 1]), mount_tilt_deg=np.float32(140.0))
    assert p.servo_noise_rad == float(np.float32(1e-5)) and type(p.servo_noise_rad) is float
    assert p.link_period_s == 0.02 and p.smoothing_s == 0.0 and p.mount_tilt_deg == 140.0
    assert p.joint_friction_nm == (20.0, 20.0, 10.0, 2.0, 2.0, 1.0) and hash(p)  # tuples: still hashable
    assert CellParameters() == DEFAULT_PARAMETERS  # the defaults unchanged
    cases = [
        (dict(servo_noise_rad=True), "CellParameters.servo_noise_rad must be a real number (>= 0), got True"),
        (dict(servo_noise_rad="1e-5"), "CellParameters.servo_noise_rad must be a real number (>= 0), got '1e-5'"),
        (dict(servo_noise_rad=-1e-5), "CellParameters.servo_noise_rad must be >= 0, got -1e-05"),
        (dict(link_period_s=np.float32(0)), "CellParameters.link_period_s must be > 0, got np.float32(0.0)"),
        (dict(ball_mass_kg=float("nan")), "CellParameters.ball_mass_kg must be a finite number, got nan"),
        (dict(joint_friction_nm=(1, 2, 3)),
         "CellParameters.joint_friction_nm must hold 6 finite numbers >= 0 (joints S..T), got (1, 2, 3)"),
        (dict(joint_damping_nms=(1, 1, 1, 1, 1, True)),
         "CellParameters.joint_damping_nms must be real numbers, got a bool (True) at [5]: (1, 1, 1, 1, 1, True)"),
        (dict(mount_tilt_deg="140"), "CellParameters.mount_tilt_deg must be a real number (finite), got '140'"),
    ]
    for kwargs, message in cases:
        with pytest.raises(ValidationError) as exc:
            CellParameters(**kwargs)
        assert str(exc.value) == message


@pytest.mark.parametrize("kwargs, message", [
    (dict(settle_s=float("nan")), "settle_s must be a finite number, got nan"),
    (dict(settle_s=-1), "settle_s must be > 0, got -1"),
    (dict(settle_s=0.0), "settle_s must be > 0, got 0.0"),
    (dict(camera="no"), "camera must be True or False, got 'no'"),
    (dict(enforce_box="no"), "enforce_box must be True or False, got 'no'"),
    (dict(params={"servo_noise_rad": 0}), "params must be CellParameters, got dict"),
], ids=["settle-nan", "settle-negative", "settle-zero", "camera", "enforce_box", "params"])
def test_cell_throw_arguments_are_checked_before_any_throw(monkeypatch, kwargs, message):
    # settle_s=nan ran ~1 s and failed in int() ("cannot convert float NaN to integer"); -1 passed
    from dmpmanifold.tasks.throw.cell import sim

    def no_throw(*args, **kw):
        raise AssertionError("a throw ran before the arguments were checked")

    monkeypatch.setattr(sim, "_run_chunk", no_throw)
    monkeypatch.setattr(sim, "_execute", no_throw)
    monkeypatch.setattr(sim, "calibrated_mount_tilt_deg", no_throw)
    with pytest.raises(ValidationError) as exc:
        sim.simulate_cell_throws([0.6], [0.0], [0.9], **kwargs)
    assert str(exc.value) == message
    if "enforce_box" not in kwargs:
        with pytest.raises(ValidationError) as exc:
            sim.simulate_cell_throw(0.6, 0.0, 0.9, **kwargs)
        assert str(exc.value) == message
    with pytest.raises(ValidationError, match="index must be an integer >= 0, got -1"):
        sim.simulate_cell_throw(0.6, 0.0, 0.9, index=-1)


@pytest.mark.parametrize("kwargs, message", [
    (dict(image_size_px=(640.7, 480)), "image_size_px[0] must be an integer >= 1, got 640.7"),
    (dict(image_size_px=("640", 480)), "image_size_px[0] must be an integer >= 1, got '640'"),
    (dict(image_size_px=(True, 480)), "image_size_px[0] must be an integer >= 1, got True"),
    (dict(image_size_px=(640, 0)), "image_size_px[1] must be an integer >= 1, got 0"),
    (dict(image_size_px=(640, 480, 3)), "image_size_px must be (width, height) in pixels, got (640, 480, 3)"),
    (dict(task="default"), "task must be a ThrowingTask or None, got str"),
], ids=["float", "str", "bool", "zero", "three", "task"])
def test_cell_is_checked_as_the_engine_before_mujoco_is_loaded(monkeypatch, kwargs, message):
    # int() took 640.7 and "640" as 640 and True as 1 px, (640, 480, 3) failed in an unpacking,
    # and a non-task failed in mount_tilt_for ("'str' object has no attribute 'config'")
    from dmpmanifold.tasks.throw.cell import sim

    def no_mujoco(*args, **kw):
        raise AssertionError("MuJoCo was loaded before the arguments were checked")

    monkeypatch.setattr(sim, "_import_mujoco", no_mujoco)
    with pytest.raises(ValidationError) as exc:
        sim.CellThrow(**kwargs)
    assert str(exc.value) == message
    if "task" in kwargs:
        for run in (lambda: sim.simulate_cell_throw(*TYPICAL, kwargs["task"]),
                    lambda: sim.simulate_cell_throws([0.6], [0.0], [0.9], kwargs["task"])):
            with pytest.raises(ValidationError) as exc:
                run()
            assert str(exc.value) == message


@pytest.mark.parametrize("kwargs, message", [
    (dict(settle_s=float("nan")), "settle_s must be a finite number, got nan"),
    (dict(settle_s=-1.0), "settle_s must be > 0, got -1.0"),
    (dict(max_flight_s=float("nan")), "max_flight_s must be a finite number, got nan"),
    (dict(camera="no"), "camera must be True or False, got 'no'"),
], ids=["settle-nan", "settle-negative", "flight-nan", "camera"])
def test_a_cell_throw_checks_its_options_before_it_runs(monkeypatch, kwargs, message):
    # as EngineThrow.run: settle_s=nan ran the throw and failed in int() ("cannot convert float
    # NaN to integer"), -1 ran with no settling, camera="no" rendered and read the landing
    from dmpmanifold.tasks.throw.cell import sim
    from dmpmanifold.tasks.throw.cell.variation import draw_variation, throw_rng

    params = sim._resolved(DEFAULT_PARAMETERS, DEFAULT_HP6)
    cell = sim._cell(params, DEFAULT_HP6, sim.OVERHEAD_SIZE_PX)
    rng = throw_rng(0, 0)
    var = draw_variation(params, rng)

    def no_throw(*args, **kw):
        raise AssertionError("the throw ran before its options were checked")

    monkeypatch.setattr(sim, "controller_reference", no_throw)
    t = np.linspace(0.0, 1.0, 11)
    with pytest.raises(ValidationError) as exc:
        cell.throw(t, np.zeros((11, 6)), var, rng, **kwargs)
    assert str(exc.value) == message


def test_cli_dataset_cell_seed_draws_other_noise_and_is_recorded(tmp_path, monkeypatch, capsys):
    # the cell's noise was always seed 0: two data sets of one design were the same throws
    import pandas as pd

    from dmpmanifold.data.tables import read_table

    monkeypatch.chdir(tmp_path)
    design = ["dataset", "--flight", "cell", "--design", "uniform", "--n", "2", "--seed", "4"]
    assert main([*design, "--out", "default.csv"]) == 0
    assert main([*design, "--cell-seed", "0", "--out", "zero.csv"]) == 0
    assert main([*design, "--cell-seed", "3", "--out", "three.csv"]) == 0
    out = capsys.readouterr().out
    assert "(uniform, cell seed 3) to three.csv" in out and "(uniform, cell seed 0) to default.csv" in out
    (d0, m0), (z, mz), (d3, m3) = (read_table(f) for f in ("default.csv", "zero.csv", "three.csv"))
    assert (m0["cell_seed"], mz["cell_seed"], m3["cell_seed"]) == (0, 0, 3)
    assert m0["seed"] == m3["seed"] == 4  # --seed stays the design's
    pd.testing.assert_frame_equal(d0, z)  # the default is seed 0: existing data keep their numbers
    design_cols = ["R_m", "beta_deg", "h_m"]
    pd.testing.assert_frame_equal(d0[design_cols], d3[design_cols])  # the same endpoints
    assert not np.array_equal(d0["r_m"].to_numpy(), d3["r_m"].to_numpy())  # thrown with other noise


@pytest.mark.parametrize("kwargs, message", [
    (dict(tolerance_s=-1), "tolerance_s must be > 0, got -1"),
    (dict(tolerance_s="0.1"), "tolerance_s must be a real number (> 0), got '0.1'"),
    (dict(tolerance_s=float("nan")), "tolerance_s must be a finite number, got nan"),
    (dict(tolerance_s=True), "tolerance_s must be a real number (> 0), got True"),
    (dict(params="x"), "params must be CellParameters, got str"),
    (dict(params=[1]), "params must be CellParameters, got list"),
    (dict(arm="x"), "arm must be an HP6 instance, got str"),
], ids=["tol-negative", "tol-str", "tol-nan", "tol-bool", "params-str", "params-list", "arm"])
def test_calibration_arguments_are_checked_before_any_trial_throw(monkeypatch, kwargs, message):
    # a bad tolerance_s ran the trial throws (and NaN or -1 ran all ~30), params="x" failed in an
    # AttributeError and params=[1] in lru_cache's "unhashable type"
    from dmpmanifold.tasks.throw.cell import sim

    def no_throw(*args, **kw):
        raise AssertionError("a trial throw ran before the arguments were checked")

    monkeypatch.setattr(sim, "simulate_cell_throw", no_throw)
    args = {"params": DEFAULT_PARAMETERS, **kwargs}
    with pytest.raises(ValidationError) as exc:
        sim.calibrated_mount_tilt_deg(args.pop("params"), **args)
    assert str(exc.value) == message


def test_calibration_is_cached_behind_its_checks(monkeypatch):
    from dmpmanifold.tasks.throw.cell import sim

    assert hasattr(sim._calibrated_mount_tilt_deg, "cache_info")  # ~10 trial throws: still once per parameter set
    calls = []
    monkeypatch.setattr(sim, "_calibrated_mount_tilt_deg", lambda *a: calls.append(a) or 140.0)
    params = DEFAULT_PARAMETERS.with_(mount_tilt_deg=None)
    assert sim.calibrated_mount_tilt_deg(params, tolerance_s=np.float64(0.001)) == 140.0
    assert calls == [(params, sim.DEFAULT_HP6, 0.001)] and type(calls[0][2]) is float  # checked values reach the cache
