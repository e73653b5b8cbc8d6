"""The MuJoCo engine: the HP6 cell from the DH table, servoing, release, drag flight, sticking, export.

Measured on the default task's central throw (R = 0.6 m, beta = 0, h = 0.9 m), 1 ms steps:
tool tracking error 0.68 mm max, engine landing radius 0.65 mm (0.11 %) short of the drag
model (0.69 mm of it from the servo's lag at release, +0.04 mm from the flight integration),
the ball at rest 0.03 mm from its first contact, ~0.12 s of MuJoCo per throw. The bounds
asserted below are a few times those numbers, so that a redesigned typical throw still
passes if it is sane.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys

import numpy as np
import pytest

# MuJoCo fixes its GL backend at first import: choose the head-less one before anything imports it
os.environ.setdefault("MUJOCO_GL", "egl")

import mujoco  # noqa: E402

from dmpmanifold import simulate_throws  # noqa: E402
from dmpmanifold.tasks.throw.engine import (  # noqa: E402
    DEFAULT_GAINS,
    FileExportRobot,
    MujocoRobot,
    hp6_mjcf,
    joint_trajectory_message,
    simulate_engine_throw,
    simulate_engine_throws,
)
from dmpmanifold.tasks.throw.engine.mjcf import (  # noqa: E402
    BALL_CONTACT,
    BASE_MASS_KG,
    MJCF_JOINT_NAMES,
    SERVO_FREQUENCY_HZ,
    BallContact,
)
from dmpmanifold.tasks.throw.engine.sim import EngineThrow, _engine  # noqa: E402
from dmpmanifold.errors import UnreachableError, ValidationError  # noqa: E402
from dmpmanifold.robots.hp6 import DEFAULT_HP6, HP6, forward_kinematics, inverse_kinematics, joint_trajectory  # noqa: E402
from dmpmanifold.tasks.throw.holder import HOLDER_ORIENTATION, throw_orientation  # noqa: E402
from dmpmanifold.tasks.throw.constants import AIR_DENSITY_KGPM3, BALL_RADIUS_M, SPHERE_DRAG_COEFFICIENT  # noqa: E402
from dmpmanifold.tasks.throw.flight import drag_landing  # noqa: E402
from dmpmanifold.tasks.throw.throw import ThrowConfig, ThrowingTask, default_task  # noqa: E402

CENTRAL = (0.6, 0.0, 0.9)


@pytest.fixture(scope="module")
def engine() -> EngineThrow:
    # the cached engine simulate_engine_throw uses: tests share one compiled model
    return _engine(DEFAULT_HP6, None, 0.001, BALL_CONTACT, (800, 600))


@pytest.fixture(scope="module")
def central():
    return simulate_engine_throw(*CENTRAL, record=True)


# ----------------------------------------------------------------------------- the model


def test_mjcf_compiles_with_the_expected_structure() -> None:
    model = mujoco.MjModel.from_xml_string(hp6_mjcf())
    assert (model.nq, model.nv, model.nu) == (6 + 7, 6 + 6, 12)  # six hinges + the free ball; PD pairs
    assert [model.joint(i).name for i in range(6)] == list(MJCF_JOINT_NAMES)
    assert model.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    assert model.opt.timestep == pytest.approx(0.001)
    total = float(model.body_mass.sum()) + BASE_MASS_KG
    assert 120.0 < total < 140.0  # ~130 kg HP6 incl. holder and ball
    assert model.body("ball").mass[0] == pytest.approx(0.09)
    assert model.geom("ball").size[0] == pytest.approx(BALL_RADIUS_M)
    assert mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, "overhead") >= 0
    # the joint ranges are the arm's limits, and so are the position actuators' control ranges
    np.testing.assert_allclose(model.jnt_range[:6, 0], DEFAULT_HP6.dh_lower_limits, atol=1e-9)
    np.testing.assert_allclose(model.actuator_ctrlrange[:6, 1], DEFAULT_HP6.dh_upper_limits, atol=1e-9)
    # no camera, no mat: still compiles (a lighter model for batch work)
    bare = mujoco.MjModel.from_xml_string(hp6_mjcf(with_camera=False, mat=False))
    assert bare.ncam == 0 and bare.ngeom < model.ngeom


@pytest.mark.parametrize(
    "arm",
    [DEFAULT_HP6, HP6(a1=0.16, a2=0.6, a3=0.14, d4=-0.6, d6=-0.1, base_height=0.5, tool_offset=0.08)],
    ids=["hp6", "modified"],
)
def test_tool_site_equals_arm_forward_kinematics(arm: HP6) -> None:
    model = mujoco.MjModel.from_xml_string(hp6_mjcf(arm, with_camera=False, mat=False))
    data = mujoco.MjData(model)
    tool = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, "tool")
    flange = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, "flange")
    rng = np.random.default_rng(7)
    q = rng.uniform(arm.dh_lower_limits, arm.dh_upper_limits, size=(200, 6))
    fk_tool, fk_flange = forward_kinematics(q, arm=arm), forward_kinematics(q, arm=arm, frame="flange")
    for i in range(len(q)):
        data.qpos[:6] = q[i]
        mujoco.mj_kinematics(model, data)
        np.testing.assert_allclose(data.site_xpos[tool], fk_tool[i, :3, 3], atol=1e-9, rtol=0)
        np.testing.assert_allclose(data.site_xmat[tool].reshape(3, 3), fk_tool[i, :3, :3], atol=1e-9, rtol=0)
        np.testing.assert_allclose(data.site_xpos[flange], fk_flange[i, :3, 3], atol=1e-9, rtol=0)


def test_default_gains_give_the_documented_servo_bandwidth() -> None:
    model = mujoco.MjModel.from_xml_string(hp6_mjcf(with_camera=False, mat=False))
    data = mujoco.MjData(model)
    p = np.array([0.55, 0.0, 0.7])
    q, ok = inverse_kinematics(p, throw_orientation(p))
    assert ok
    data.qpos[:6] = q
    mujoco.mj_forward(model, data)
    full = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, full)
    inertia = np.diag(full)[:6]  # armature included
    w = np.sqrt(np.asarray(DEFAULT_GAINS.kp) / inertia)
    zeta = np.asarray(DEFAULT_GAINS.kv) / (2.0 * inertia * w)
    np.testing.assert_allclose(w / (2 * math.pi), SERVO_FREQUENCY_HZ, rtol=0.03)
    np.testing.assert_allclose(zeta, 1.0, rtol=0.03)


def test_ellipsoid_drag_is_the_quadratic_law_of_the_flight_model(engine: EngineThrow) -> None:
    m, d = engine.model, engine.data
    area = math.pi * BALL_RADIUS_M**2
    for speed in (0.5, 1.0, 2.0, 4.0):
        mujoco.mj_resetData(m, d)
        d.eq_active[engine._hold] = 0
        d.qpos[engine._bq : engine._bq + 3] = (1.0, 0.0, 1.0)
        d.qvel[engine._bd : engine._bd + 3] = (speed * 0.6, 0.0, speed * 0.8)
        mujoco.mj_forward(m, d)
        force = d.qfrc_fluid[engine._bd : engine._bd + 3]
        quad = 0.5 * AIR_DENSITY_KGPM3 * SPHERE_DRAG_COEFFICIENT * area * speed**2
        stokes = 6 * math.pi * 1.8e-5 * BALL_RADIUS_M * speed  # MuJoCo's viscous term
        np.testing.assert_allclose(-force @ np.array([0.6, 0.0, 0.8]), quad + stokes, rtol=1e-6)
        assert np.linalg.norm(np.cross(force, [0.6, 0.0, 0.8])) < 1e-12  # opposite to the velocity
        assert stokes / quad < 0.03  # the extra term is small at throwing speeds


@pytest.mark.parametrize(
    "p0, v0",
    [((0.59, 0.0, 0.65), (0.02, 0.0, 0.88)), ((0.6, 0.1, 1.2), (1.0, 0.3, 0.6)), ((0.8, 0.0, 1.0), (2.0, 0.0, 1.5))],
)
def test_engine_flight_matches_the_drag_model_from_the_same_state(engine: EngineThrow, p0, v0) -> None:
    out = engine.fly(p0, v0)
    ref = drag_landing(np.array([p0]), np.array([v0]))
    # MuJoCo's 1 ms semi-implicit Euler lowers the ball by g dt t / 2 (~2 mm after 0.45 s):
    # it lands ~0.6 ms early, i.e. |v_xy| * 0.6 ms short; RK4 in the drag model is exact here.
    dt_expected = 9.80665 * 0.001 * ref.time_s[0] / 2 / abs(ref.velocity_mps[0, 2])
    assert ref.time_s[0] - out["flight_time_s"] == pytest.approx(dt_expected, rel=0.35)
    short = np.hypot(*v0[:2]) * dt_expected
    assert np.linalg.norm(out["landing_position_m"][:2] - ref.position_m[0, :2]) < short + 3e-4


# ----------------------------------------------------------------------------- the throw


def test_engine_throw_tracks_the_plan(central) -> None:
    tr = central.trajectory
    # the servo starts on the plan and lags it by well under a millimetre at ~0.9 m/s
    assert central.tracking_error_max_m < 3e-3
    assert central.tracking_error_at_release_m < 2e-3
    assert np.all(central.joint_error_max_rad < 5e-3)
    assert not central.joint_limit_hit and np.all(central.joint_limit_margin_rad > 0.1)
    assert np.all(central.speed_ratio < 1.0)
    assert central.planned_ok
    np.testing.assert_allclose(tr.tool_planned[-1], [0.6, 0.0, 0.9], atol=2e-3)  # the DMP ends near its goal
    assert np.linalg.norm(tr.tool_position[-1] - tr.tool_planned[-1]) < 1e-3
    # the release is the simulated holder's state: close to, but not exactly, the plan
    assert np.linalg.norm(central.release_position_m - central.planned_release_position_m) < 2e-3
    assert np.linalg.norm(central.release_velocity_mps - central.planned_release_velocity_mps) < 0.02
    assert central.weld_offset_m < 1e-4  # the weld held the ball in the cup


def test_engine_landing_agrees_with_the_drag_model(central) -> None:
    task = default_task()
    drag = simulate_throws([CENTRAL[0]], [CENTRAL[1]], [CENTRAL[2]], flight="drag", task=task)
    ballistic = simulate_throws([CENTRAL[0]], [CENTRAL[1]], [CENTRAL[2]], flight="ballistic", task=task)
    land = central.landing_position_m
    # measured: |dr| ~ 0.1 mm (0.02 %); allowed: 1 % of r and 5 mm
    assert abs(central.r_m - drag.r[0]) < min(0.01 * drag.r[0], 5e-3)
    assert abs(central.alpha_rad - drag.alpha[0]) < 1e-3
    assert abs(central.flight_time_s - drag.flight_time[0]) < 5e-3
    # Where the difference comes from: the drag model flown from the engine's release state
    # (tracking error) lands within the integrator's ~1 mm of the engine; ballistic vs drag
    # is the air itself (< 1 % at these speeds).
    from_engine_release = drag_landing(central.release_position_m[None], central.release_velocity_mps[None])
    assert np.linalg.norm(land[:2] - from_engine_release.position_m[0, :2]) < 1.5e-3
    assert abs(ballistic.r[0] - drag.r[0]) < 0.01 * drag.r[0]


def test_ball_sticks_where_it_lands(central, engine: EngineThrow) -> None:
    assert central.settled and central.settle_time_s < 0.5
    assert central.slide_m < 5e-3 and central.rebound_m < 1e-3
    assert abs(central.rest_r_m - central.r_m) < 5e-3
    assert central.rest_position_m[2] == pytest.approx(BALL_RADIUS_M, abs=1e-3)  # a slight sink only
    # a fast, flat arrival (2 m/s forward, 4.5 m/s down) still stops within a few mm
    out = engine.fly((0.8, 0.0, 1.0), (2.0, 0.0, -1.0))
    assert out["settled"] and out["slide_m"] < 6e-3 and out["rebound_m"] < 1e-3


def test_a_throw_again_lands_the_same_and_reports_its_compute_time(central) -> None:
    # its speed is measured in benchmarks/bench_engine.py (goal < 1 s), not here: a timed
    # assertion failed under load on a shared machine
    again = simulate_engine_throw(*CENTRAL)  # warm: the model is compiled once per process
    assert math.isfinite(again.compute_time_s) and again.compute_time_s > 0.0
    np.testing.assert_allclose(again.landing_position_m, central.landing_position_m, atol=1e-12)  # deterministic


def test_engine_peak_speed_release_is_near_the_planned_one(central) -> None:
    res = simulate_engine_throw(*CENTRAL, release="engine_peak_speed")
    assert abs(res.release_time_s - central.release_time_s) < 0.02
    assert np.linalg.norm(res.landing_position_m - central.landing_position_m) < 2e-3


def test_release_jitter_is_seeded(central) -> None:
    a = simulate_engine_throw(*CENTRAL, release_jitter_s=0.005, seed=3)
    b = simulate_engine_throw(*CENTRAL, release_jitter_s=0.005, seed=3)
    c = simulate_engine_throw(*CENTRAL, release_jitter_s=0.005, seed=4)
    assert a.release_time_s == b.release_time_s != c.release_time_s
    assert a.release_time_s != central.release_time_s


def test_unreachable_throw_raises_with_the_reason() -> None:
    # a wind-up close to the base at mid height, where the elbow cannot fold far enough
    task = ThrowingTask(ThrowConfig(start_m=(0.35, 0.0, 0.35), control1_m=(0.2, 0.0, 0.35), control2_m=(0.3, 0.0, 0.65)))
    with pytest.raises(UnreachableError, match="IK failed"):
        simulate_engine_throw(*CENTRAL, task=task)
    batch = simulate_engine_throws([0.6], [0.0], [0.9], task=task, on_unreachable="nan")
    assert not batch.ok[0] and np.isnan(batch.r[0]) and "IK failed" in batch.reason[0]


def test_joint_limit_hit_is_reported(engine: EngineThrow) -> None:
    arm = engine.arm
    t = np.arange(0.0, 1.5005, 0.001)
    q = np.tile(arm.q0, (t.size, 1))
    q[:, 4] = arm.q0[4] + (arm.dh_upper_limits[4] + 0.2 - arm.q0[4]) * np.clip(t / 1.0, 0.0, 1.0)  # B past its stop
    out = engine.run(t, q, np.gradient(q, t, axis=0), 0.5)
    assert out["joint_limit_hit"] and out["joint_limit_margin_rad"][4] <= 0.0
    assert np.all(out["joint_limit_margin_rad"][[0, 1, 2, 3, 5]] > 0.5)


def test_batch_in_parallel_equals_one_at_a_time(central) -> None:
    R, beta, h = [0.6, 0.5, 0.7], [0.0, 0.2, -0.3], [0.9, 0.6, 1.3]
    serial = simulate_engine_throws(R, beta, h)
    parallel = simulate_engine_throws(R, beta, h, n_jobs=2)
    np.testing.assert_array_equal(serial.landing_position, parallel.landing_position)
    np.testing.assert_allclose(serial.landing_position[0], central.landing_position_m, atol=1e-12)
    thr = serial.to_throw_result()
    assert thr.flight == "mujoco" and len(thr) == 3
    np.testing.assert_allclose(thr.r, np.hypot(thr.landing_position[:, 0], thr.landing_position[:, 1]))
    assert thr.to_frame().shape[0] == 3


@pytest.mark.parametrize("settle_s, message", [
    (float("nan"), "settle_s must be a finite number, got nan"),
    (-1, "settle_s must be > 0, got -1"),
    (0.0, "settle_s must be > 0, got 0.0"),
    (True, "settle_s must be a real number (> 0), got True"),
    ("1.0", "settle_s must be a real number (> 0), got '1.0'"),
], ids=["nan", "negative", "zero", "bool", "str"])
def test_batch_settle_s_is_checked_before_any_throw(monkeypatch, settle_s, message) -> None:
    # it was float()-cast (True ran as 1 s, "1.0" as 1.0) and checked by each throw's engine.run,
    # after the workers started, the engine was built and the throw was planned
    from dmpmanifold.tasks.throw.engine import sim

    def no_throw(*args, **kw):
        raise AssertionError("a throw ran before settle_s was checked")

    monkeypatch.setattr(sim, "_run_chunk", no_throw)
    with pytest.raises(ValidationError) as exc:
        sim.simulate_engine_throws([0.6, 0.5], [0.0, 0.2], [0.9, 0.6], settle_s=settle_s)
    assert str(exc.value) == message


def test_batch_settle_s_as_an_int_gives_the_same_throw(central) -> None:
    one = simulate_engine_throws([0.6], [0.0], [0.9], settle_s=1)
    np.testing.assert_array_equal(one.landing_position[0], central.landing_position_m)
    np.testing.assert_array_equal(one.rest_position, simulate_engine_throws([0.6], [0.0], [0.9]).rest_position)


_OPTION_ERRORS = [
    ("seed", 1.5, "seed must be a non-negative integer, got 1.5"),
    ("seed", True, "seed must be a non-negative integer, got True"),
    ("seed", "1", "seed must be a non-negative integer, got '1'"),
    ("seed", -1, "seed must be a non-negative integer, got -1"),
    ("timestep_s", True, "timestep_s must be a real number (> 0), got True"),
    ("timestep_s", "0.001", "timestep_s must be a real number (> 0), got '0.001'"),
    ("timestep_s", float("nan"), "timestep_s must be a finite number, got nan"),
    ("image_size_px", (640.7, 480), "image_size_px[0] must be an integer >= 1, got 640.7"),
    ("image_size_px", ("640", "480"), "image_size_px[0] must be an integer >= 1, got '640'"),
    ("image_size_px", (800, 0), "image_size_px[1] must be an integer >= 1, got 0"),
    ("image_size_px", (800, 600, 3), "image_size_px must be (width, height) in pixels, got (800, 600, 3)"),
    ("release_jitter_s", True, "release_jitter_s must be a real number (>= 0), got True"),
    ("release_jitter_s", "0.01", "release_jitter_s must be a real number (>= 0), got '0.01'"),
    ("render", "no", "render must be True or False, got 'no'"),
    ("enforce_box", 0, "enforce_box must be True or False, got 0"),
    ("release", "late", "release must be one of peak_speed, engine_peak_speed; got 'late'"),
    # gains and contact were checked only when the engine model was built: a list failed in the
    # engine cache ("unhashable type: 'list'"), 0 ran as the default gains, a string failed as
    # "'str' object has no attribute 'solref'"
    ("gains", [1.0] * 6, "gains must be a ServoGains, got list"),
    ("gains", 0, "gains must be a ServoGains, got int"),
    ("contact", "soft", "contact must be a BallContact, got str"),
    ("contact", BallContact(solref=(0.001, 2.0)), "contact.solref time constant must be >= 2 timestep_s = 0.002 s"),
    ("timestep_s", 0.004, "contact.solref time constant must be >= 2 timestep_s = 0.008 s"),
]
_OPTION_IDS = [f"{k}={v!r}" for k, v, _ in _OPTION_ERRORS]


_BAD_CONTACTS = [
    # MuJoCo took NaN, a negative damping ratio or a 3-number solref with a warning on stderr
    # ("mixed solref format, replacing with default") and threw with its default contact; a
    # list failed in the engine cache ("unhashable type: 'list'")
    ({"solref": (float("nan"), 2.0)}, "BallContact.solref contains 1 NaN or infinite value(s)"),
    ({"solref": (0.005, -2.0)}, "solref must be a time constant [s] and a damping ratio, both > 0"),
    ({"solref": (0.005,)}, "solref must hold 2 numbers, got 1"),
    ({"solref": ("0.005", 2.0)}, "BallContact.solref must be real numbers, got strings"),
    ({"solimp": (0.99, 0.95, 0.001)}, "solimp must be (dmin, dmax, width[, midpoint, power]) with 0 < dmin <= dmax < 1"),
    ({"solimp": (0.95, 0.99)}, "solimp must hold 3 or 5 numbers, got 2"),
    ({"friction": (1.5, -0.1, 0.02)}, "friction (sliding, torsional, rolling) must be >= 0"),
    ({"condim": 5}, "condim must be 1, 3, 4 or 6 (MuJoCo's contact dimensions), got 5"),
    ({"condim": True}, "condim must be 1, 3, 4 or 6"),
]


@pytest.mark.parametrize("fields, message", _BAD_CONTACTS, ids=[next(iter(f)) + "=" + repr(next(iter(f.values()))) for f, _ in _BAD_CONTACTS])
def test_a_ball_contact_is_checked_when_made(fields, message) -> None:
    with pytest.raises(ValidationError) as exc:
        BallContact(**fields)
    assert message in str(exc.value)


def test_a_ball_contact_keeps_its_numbers_as_tuples_of_floats() -> None:
    c = BallContact(solref=[0.01, 2], solimp=np.array([0.9, 0.95, 0.001, 0.5, 2]), condim=np.int64(4))
    assert c.solref == (0.01, 2.0) and c.solimp == (0.9, 0.95, 0.001, 0.5, 2.0) and c.condim == 4
    assert hash(c) == hash(BallContact(solref=(0.01, 2.0), solimp=(0.9, 0.95, 0.001, 0.5, 2.0), condim=4))
    assert BallContact() == BALL_CONTACT and BallContact().solref == (0.005, 2.0)


@pytest.mark.parametrize("key, value, message", _OPTION_ERRORS, ids=_OPTION_IDS)
def test_batch_options_are_checked_by_name_before_any_throw(monkeypatch, key, value, message) -> None:
    # they were cast (int(seed): 1.5, True and "1" ran as stream 1; float(): True as a 1 s step,
    # "0.001" as 0.001; int(): 640.7 as 640 px) or failed only at the first throw (seed -1, in
    # NumPy's words "expected non-negative integer")
    from dmpmanifold.tasks.throw.engine import sim

    def no_throw(*args, **kw):
        raise AssertionError(f"a throw ran before {key} was checked")

    monkeypatch.setattr(sim, "_run_chunk", no_throw)
    with pytest.raises(ValidationError) as exc:
        sim.simulate_engine_throws([0.6, 0.5], [0.0, 0.2], [0.9, 0.6], **{key: value})
    assert str(exc.value) == message


@pytest.mark.parametrize("key, value, message", _OPTION_ERRORS + [("record", "no", "record must be True or False, got 'no'")],
                         ids=_OPTION_IDS + ["record='no'"])
def test_single_throw_options_are_checked_by_name_before_the_engine_is_built(monkeypatch, key, value, message) -> None:
    # as in the batch: a seed of 1.5 failed after the engine and the plan, as "seed must be integer"
    from dmpmanifold.tasks.throw.engine import sim

    def no_engine(*args, **kw):
        raise AssertionError(f"the engine was built before {key} was checked")

    monkeypatch.setattr(sim, "_engine", no_engine)
    with pytest.raises(ValidationError) as exc:
        sim.simulate_engine_throw(*CENTRAL, **{key: value})
    assert str(exc.value) == message


@pytest.mark.parametrize("task, name", [("default", "str"), (5, "int"), (0, "int")], ids=["str", "int", "falsy"])
def test_a_non_task_is_refused_by_name_before_any_throw(monkeypatch, task, name) -> None:
    # ``task or default_task()`` failed in check_meta ("'str' object has no attribute 'config'")
    # and took 0 as the default task; the cell refused both by name
    from dmpmanifold.tasks.throw.engine import sim

    def no_throw(*args, **kw):
        raise AssertionError("a throw ran before task was checked")

    monkeypatch.setattr(sim, "_engine", no_throw)
    monkeypatch.setattr(sim, "_run_chunk", no_throw)
    message = f"task must be a ThrowingTask or None, got {name}"
    with pytest.raises(ValidationError) as exc:
        sim.simulate_engine_throw(*CENTRAL, task)
    assert str(exc.value) == message
    with pytest.raises(ValidationError) as exc:
        sim.simulate_engine_throws([0.6, 0.5], [0.0, 0.2], [0.9, 0.6], task)
    assert str(exc.value) == message


_SHARED_ERRORS = [
    ("n_jobs", True, "n_jobs must be a non-zero integer, got True"),
    ("n_jobs", np.bool_(True), "n_jobs must be a non-zero integer, got np.True_"),
    ("n_jobs", 2.0, "n_jobs must be a non-zero integer, got 2.0"),
    ("n_jobs", "2", "n_jobs must be a non-zero integer, got '2'"),
    ("n_jobs", 0, "n_jobs must be a non-zero integer, got 0"),
    ("on_unreachable", "skip", "on_unreachable must be 'raise' or 'nan', got 'skip'"),
    ("on_unreachable", None, "on_unreachable must be 'raise' or 'nan', got None"),
]


@pytest.mark.parametrize("key, value, message", _SHARED_ERRORS, ids=[f"{k}={v!r}" for k, v, _ in _SHARED_ERRORS])
def test_n_jobs_and_on_unreachable_have_one_check_for_engine_cell_and_executors(monkeypatch, key, value, message):
    # four copies of these checks (the engine's and the cell's batches, MujocoThrowCell,
    # RobotCellExecutor) are now the engine's check_engine_options, which the others call
    from dmpmanifold.tasks.throw.cell import sim as cell_sim
    from dmpmanifold.tasks.throw.engine import sim
    from dmpmanifold.tasks.throw.engine.sim import check_engine_options
    from dmpmanifold.tasks.throw.executors import MujocoThrowCell, RobotCellExecutor

    def no_throw(*args, **kw):
        raise AssertionError(f"a throw ran before {key} was checked")

    monkeypatch.setattr(sim, "_run_chunk", no_throw)
    monkeypatch.setattr(cell_sim, "_run_chunk", no_throw)
    for run in (lambda: check_engine_options(**{key: value}),
                lambda: sim.simulate_engine_throws([0.6, 0.5], [0.0, 0.2], [0.9, 0.6], **{key: value}),
                lambda: cell_sim.simulate_cell_throws([0.6, 0.5], [0.0, 0.2], [0.9, 0.6], **{key: value}),
                lambda: MujocoThrowCell(**{key: value}),
                lambda: RobotCellExecutor(**{key: value})):
        with pytest.raises(ValidationError) as exc:
            run()
        assert str(exc.value) == message


def test_check_engine_options_returns_the_values_the_batches_use() -> None:
    # n_jobs as the int the batch compares and splits by; the others as given
    from dmpmanifold.tasks.throw.engine.mjcf import DEFAULT_GAINS
    from dmpmanifold.tasks.throw.engine.sim import check_engine_options

    out = check_engine_options(n_jobs=np.int64(-1), release="engine_peak_speed", on_unreachable="nan",
                               gains=DEFAULT_GAINS, contact=BALL_CONTACT, timestep_s=0.001)
    assert out == {"n_jobs": -1, "release": "engine_peak_speed", "on_unreachable": "nan", "gains": DEFAULT_GAINS,
                   "contact": BALL_CONTACT, "timestep_s": 0.001}
    assert type(out["n_jobs"]) is int and out["gains"] is DEFAULT_GAINS and out["contact"] is BALL_CONTACT
    assert check_engine_options(gains=None) == {"gains": None}  # None: the default gains, left to the build
    with pytest.raises(TypeError, match="unknown option"):
        check_engine_options(arm=None)


def test_hp6_mjcf_takes_only_none_for_the_default_gains() -> None:
    # ``gains or DEFAULT_GAINS`` took 0 and "" for the default gains
    for bad, name in ((0, "int"), ("", "str")):
        with pytest.raises(ValidationError, match=f"^gains must be a ServoGains, got {name}$"):
            hp6_mjcf(gains=bad)
    assert hp6_mjcf(gains=None) == hp6_mjcf(gains=DEFAULT_GAINS) == hp6_mjcf()
    with pytest.raises(ValidationError, match="^contact must be a BallContact, got dict$"):
        hp6_mjcf(contact={"solref": (0.005, 2.0)})


def test_numpy_scalars_as_options_give_the_same_throw() -> None:
    # the checks return the plain numbers the casts did: same engine (cached), same stream
    single = simulate_engine_throw(*CENTRAL, release_jitter_s=np.float64(0.005), seed=np.int64(3),
                                   timestep_s=np.float64(0.001), image_size_px=np.array([800, 600]))
    batch = simulate_engine_throws([0.6], [0.0], [0.9], release_jitter_s=0.005, seed=3)
    assert single.release_time_s == batch.release_time[0]
    np.testing.assert_array_equal(single.rest_position_m, batch.rest_position[0])


# ----------------------------------------------------------------------------- robots


def _planned(task=None):
    task = task or default_task()
    roll = task.motion(*CENTRAL)
    return joint_trajectory(roll.t, roll.position[0], HOLDER_ORIENTATION)


def test_file_export_robot_writes_a_ros_trajectory(tmp_path) -> None:
    traj = _planned()
    res = FileExportRobot(tmp_path / "throw.json", stride=10).execute(traj)
    msg = json.loads((tmp_path / "throw.json").read_text())
    assert msg["joint_names"] == ["joint_s", "joint_l", "joint_u", "joint_r", "joint_b", "joint_t"]
    pts = msg["points"]
    assert len(pts) == res.details["n_points"] == (traj.times.size - 1) // 10 + 1
    first, last = pts[0], pts[-1]
    # controller convention: 0 at the mastering pose, so q_c = q_dh - q0 (all signs +1)
    np.testing.assert_allclose(first["positions"], traj.q[0] - DEFAULT_HP6.q0, atol=1e-12)
    np.testing.assert_allclose(last["velocities"], traj.qdot[-1], atol=1e-12)
    assert last["time_from_start"] == {"sec": 5, "nanosec": 0}
    assert pts[1]["time_from_start"] == {"sec": 0, "nanosec": 10_000_000}
    assert all(0 <= p["time_from_start"]["nanosec"] < 1_000_000_000 for p in pts)
    np.testing.assert_allclose(res.final_configuration, traj.q[-1])
    assert sorted(os.listdir(tmp_path)) == ["throw.json"]  # atomic: no temporary left behind

    import yaml

    FileExportRobot(tmp_path / "throw.yaml", stride=100).execute(traj)
    ymsg = yaml.safe_load((tmp_path / "throw.yaml").read_text())
    assert ymsg["joint_names"] == msg["joint_names"] and len(ymsg["points"]) == 51
    np.testing.assert_allclose(ymsg["points"][-1]["positions"], pts[-1]["positions"])


def test_message_refuses_bad_trajectories(tmp_path) -> None:
    traj = _planned()
    bad = type(traj)(traj.times, traj.q.copy(), traj.qdot, traj.ik_ok)
    bad.q[10] = np.nan
    with pytest.raises(ValidationError, match="NaN"):
        joint_trajectory_message(bad)
    batch = type(traj)(traj.times, traj.q[None], traj.qdot[None], traj.ik_ok[None])
    with pytest.raises(ValidationError, match="one trajectory"):
        joint_trajectory_message(batch)
    with pytest.raises(ValidationError):
        joint_trajectory_message(traj, stride=0)
    with pytest.raises(ValidationError, match=".json"):
        FileExportRobot(tmp_path / "throw.txt")
    with pytest.raises(ValidationError, match="no trajectory"):
        FileExportRobot(tmp_path / "t.json").final_configuration()


def test_mujoco_robot_reports_the_landing_and_final_configuration(central) -> None:
    robot = MujocoRobot()
    res = robot.execute(_planned())
    # the landing is the first contact, as in simulate_engine_throw (the same engine and plan)
    np.testing.assert_allclose(res.landing_position_m, central.landing_position_m, atol=1e-5)
    assert res.r_m == pytest.approx(central.r_m, abs=1e-5)
    np.testing.assert_allclose(res.details["engine"]["rest_position_m"], central.rest_position_m, atol=1e-5)
    np.testing.assert_allclose(robot.final_configuration(), central.trajectory.q_planned[-1], atol=2e-3)
    np.testing.assert_allclose(res.final_configuration_controller(), res.final_configuration - DEFAULT_HP6.q0)


def test_robot_and_simulate_throws_report_the_same_landing_where_the_ball_slides() -> None:
    # The far, high throw slides 2.4 mm after first contact, so a rest-point landing on
    # either path would differ from a first-contact one by far more than the 10 um allowed.
    meta = (0.7, 0.0, 1.4)
    sim = simulate_throws([meta[0]], [meta[1]], [meta[2]], flight="mujoco")
    roll = default_task().motion(*meta)
    res = MujocoRobot().execute(joint_trajectory(roll.t, roll.position[0], HOLDER_ORIENTATION))
    rest = res.details["engine"]["rest_position_m"]
    assert abs(math.hypot(rest[0], rest[1]) - res.r_m) > 1e-3  # the two definitions differ here
    assert res.r_m == pytest.approx(float(sim.r[0]), abs=1e-5)
    assert res.alpha_rad == pytest.approx(float(sim.alpha[0]), abs=1e-6)
    assert res.landing_position_m[2] == pytest.approx(BALL_RADIUS_M, abs=1e-6)


# ----------------------------------------------------------------------------- camera


def test_rendered_landing_is_found_by_the_vision_code_within_5mm() -> None:
    vision = pytest.importorskip("dmpmanifold.tasks.throw.vision")
    from dmpmanifold.tasks.throw.vision.camera import RenderingUnavailableError

    try:
        res = simulate_engine_throw(*CENTRAL, render=True)
    except RenderingUnavailableError as exc:
        pytest.skip(f"off-screen rendering unavailable: {exc}")
    img, cam = res.image_bgr, res.camera
    assert img.shape == (600, 800, 3) and img.dtype == np.uint8
    fx = res.camera_matrix[0, 0]
    assert fx == pytest.approx(300.0 / math.tan(math.radians(20.0)))  # from fovy = 40 deg, 600 px high
    # the camera's exact model puts the resting ball where the detector sees it ...
    det = vision.detect_ball(img)
    truth_px = cam.project(res.rest_position_m)
    assert np.hypot(det.u - truth_px[0], det.v - truth_px[1]) < 1.0
    # ... and calibrating from the mat's fiducials maps it back to the floor within 5 mm
    px, floor = vision.mat_marker_pixels(cam)
    cal = vision.Calibration.from_points(px, floor, camera_position_m=cam.position_m)
    xy = cal.contact_point(det.pixel)
    assert np.linalg.norm(xy - res.rest_position_m[:2]) < 5e-3


_RENDER_THEN_EXIT = """
import numpy as np, mujoco
class _Renderer:  # records close(); no __del__, so only an explicit close counts
    def __init__(self, model, height, width):
        self.shape = (height, width, 3)
    def update_scene(self, data, camera):
        pass
    def render(self):
        return np.zeros(self.shape, np.uint8)
    def close(self):
        print("closed", flush=True)
mujoco.Renderer = _Renderer
from dmpmanifold.tasks.throw.engine.sim import EngineThrow
engine = EngineThrow()  # never closed by its user, alive until the interpreter exits
engine.render()
print("rendered", flush=True)
"""


def test_an_engine_left_open_frees_its_renderer_at_exit() -> None:
    # left to Renderer.__del__ at interpreter shutdown, MuJoCo 3.2.3-3.3.0 printed EGL tracebacks
    proc = subprocess.run([sys.executable, "-c", _RENDER_THEN_EXIT], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.split() == ["rendered", "closed"]
