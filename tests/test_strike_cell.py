"""The strike's MuJoCo cell (dmpmanifold.tasks.strike.cell) against the analytic physics.

Measured with ``benchmarks/check_strike_cell.py`` (5 x 5 over the meta box, 2026-12-15): the
cell's rest distance is 1.1-5.9 % short of ``StrikeTask.forward`` (the arm's effective mass
at the contact is 1.65-1.77 kg, not infinite, and the servo is 0.2-1.5 % fast at the
contact), phi within 0.74 deg (the shorter slide, not a turned one); from the puck's state
when the contact ends, MuJoCo's slide is Coulomb's to 0.56 % (1.4 mm). The strikes below are
of the single-contact part of the box; their bounds are a little above those numbers.
"""

from __future__ import annotations

import math
import os
import subprocess
import sys

import numpy as np
import pytest

os.environ.setdefault("MUJOCO_GL", "egl")
mujoco = pytest.importorskip("mujoco")

from dmpmanifold.core.executor import execute_table  # noqa: E402
from dmpmanifold.errors import ValidationError  # noqa: E402
from dmpmanifold.robots.hp6 import forward_kinematics  # noqa: E402
from dmpmanifold.tasks.strike import StrikeTask  # noqa: E402
from dmpmanifold.tasks.strike.cell import (  # noqa: E402
    MujocoStrikeCell,
    impact_dampratio,
    measure_restitution,
)

# (tau_s, psi_deg): the fast corner, the middle, a slow oblique strike (all single-contact)
STRIKES = [(0.5, 0.0), (0.8, 15.0), (0.95, -30.0)]


@pytest.fixture(scope="module")
def task() -> StrikeTask:
    return StrikeTask()


@pytest.fixture(scope="module")
def cell() -> MujocoStrikeCell:
    return MujocoStrikeCell()


@pytest.fixture(scope="module")
def runs(task, cell):
    meta = task.meta_space.to_si(np.array(STRIKES))  # (3, 2) SI
    return meta, cell.runs(task, meta)


def test_rest_point_agrees_with_the_analytic_forward_model(task, runs) -> None:
    meta, out = runs
    for m, run in zip(meta, out):
        assert run.ok, run.reason
        d_f, phi_f = task.forward(m)
        rel = run.d_m / d_f - 1.0
        # short by the arm's finite effective mass, long by the servo's overspeed: -5.9 .. -2.7 % measured
        assert -0.065 < rel < -0.015, (m, rel)
        assert abs(math.degrees(run.phi_rad - phi_f)) < 0.85
        # the shorter slide pulls the bearing towards the puck's (on the x axis), never past it;
        # a straight strike (phi_f = 0) rests at MuJoCo's round-off of the axis, 4e-9 rad seen
        assert abs(run.phi_rad) <= abs(phi_f) + 1e-7


def test_the_puck_rests_after_one_contact_and_slides_by_coulomb(task, cell, runs) -> None:
    _, out = runs
    a = task.params.deceleration_mps2
    for run in out:
        assert run.n_contacts == 1
        assert run.contact_time_s < run.rest_time_s < run.contact_time_s + 1.2
        assert run.max_tilt_deg < 5.0  # it rocks on the impact, it does not tip
        v = run.separation_velocity_mps
        expected = run.separation_point_m + v * np.hypot(*v) / (2.0 * a)  # (2,) Coulomb from the separation state
        slide = np.hypot(*(run.rest_point_m - run.separation_point_m))
        assert abs(slide / np.hypot(*(expected - run.separation_point_m)) - 1.0) < 0.008  # 0.56 % measured
        assert np.hypot(*(run.rest_point_m - expected)) < 0.002  # 1.4 mm measured
        # the servo at the contact: sub-millimetre, the speed within 2 % of the plan
        assert run.tracking_error_m < 0.0015
        assert abs(run.tool_speed_mps / run.planned_tool_speed_mps - 1.0) < 0.02
        assert 1.0 < run.effective_mass_kg < 3.0
        assert run.wall_time_s < 1.0
    eng = cell.engine(task)  # the last run's final state: the puck at rest
    assert np.hypot(*eng.data.qvel[eng.pd:eng.pd + 2]) < cell.rest_speed_mps


def test_impact_is_calibrated_to_the_task_restitution(task) -> None:
    zeta = impact_dampratio(task.params.restitution)
    for speed in (0.75, 1.5, 2.25):
        assert measure_restitution(zeta, speed_mps=speed) == pytest.approx(task.params.restitution, abs=0.002)
    # less damping, more bounce
    assert measure_restitution(0.5 * zeta) > measure_restitution(zeta) > measure_restitution(2.0 * zeta)


def test_same_seed_same_numbers(task) -> None:
    cell = MujocoStrikeCell(puck_placement_sd_m=0.003)
    meta = task.meta_space.to_si(np.array([[0.8, 10.0], [0.65, -5.0]]))
    a = cell.execute(task, meta, seed=3)
    b = cell.execute(task, meta, seed=3)
    c = cell.execute(task, meta, seed=4)
    assert a.shape == (2, 2) and np.all(np.isfinite(a))
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
    # without placement noise the seed draws nothing
    plain = MujocoStrikeCell()
    np.testing.assert_array_equal(plain.execute(task, meta[:1], seed=1), plain.execute(task, meta[:1], seed=2))


@pytest.mark.parametrize("seed", [1.5, 1.0, -1, True, "1"])
def test_a_seed_that_is_not_a_non_negative_integer_is_refused(task, seed) -> None:
    # int() and abs() made each of these the seed 1: another seed, silently the same strikes
    cell = MujocoStrikeCell(puck_placement_sd_m=0.003)
    meta = task.meta_space.to_si(np.array([[0.8, 10.0]]))
    with pytest.raises(ValidationError, match=f"seed must be a non-negative integer, got {seed!r}"):
        cell.execute(task, meta, seed=seed)
    with pytest.raises(ValidationError, match="seed must be a non-negative integer"):
        execute_table(task, [[0.8, 10.0]], cell, seed=seed)
    assert cell.runs(task, meta, seed=np.int64(1))[0].ok  # a NumPy integer is an integer


def test_bad_input_is_refused(task, cell) -> None:
    with pytest.raises(ValidationError, match="NaN"):
        cell.execute(task, np.array([[math.nan, 0.0]]))
    with pytest.raises(ValidationError, match="shape"):
        cell.execute(task, np.zeros((2, 3)))
    with pytest.raises(ValidationError, match="StrikeTask"):
        cell.execute(object(), np.array([[0.8, 0.0]]))  # type: ignore[arg-type]
    with pytest.raises(ValidationError, match="timestep_s"):
        MujocoStrikeCell(timestep_s=0.01)


def test_execute_table_gives_an_engine_data_set_and_nan_rows_for_infeasible_strikes(task, cell) -> None:
    df = execute_table(task, np.array([[0.8, 10.0], [0.2, 0.0]]), cell)  # tau 0.2 s: beyond the HP6's joint speeds
    assert list(df.columns) == ["tau_s", "psi_deg", "d_m", "phi_deg"]
    assert len(df) == 1 and df.attrs["n_failed"] == 1 and df.attrs["executor"] == "mujoco_strike_cell"
    assert 1.0 < df["d_m"][0] < 1.3 and 0.0 < df["phi_deg"][0] < 5.0
    run = cell.strike(task, np.array([0.2, 0.0]))
    assert not run.ok and "HP6" in run.reason and math.isnan(run.d_m)


def test_cell_kinematics_equal_the_arm_model(task, cell) -> None:
    eng = cell.engine(task)
    m = eng.model
    d = mujoco.MjData(m)
    arm = task.arm
    tool = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "tool")
    flange = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "flange")
    q = np.random.default_rng(11).uniform(arm.dh_lower_limits, arm.dh_upper_limits, size=(100, 6))  # (100, 6)
    fk_tool, fk_flange = forward_kinematics(q, arm=arm), forward_kinematics(q, arm=arm, frame="flange")
    for i in range(len(q)):
        d.qpos[:6] = q[i]
        mujoco.mj_kinematics(m, d)
        np.testing.assert_allclose(d.site_xpos[tool], fk_tool[i, :3, 3], atol=1e-9, rtol=0)
        np.testing.assert_allclose(d.site_xmat[tool].reshape(3, 3), fk_tool[i, :3, :3], atol=1e-9, rtol=0)
        np.testing.assert_allclose(d.site_xpos[flange], fk_flange[i, :3, 3], atol=1e-9, rtol=0)


def test_contact_pairs_carry_the_task_constants(task, cell) -> None:
    m = cell.engine(task).model
    table = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_PAIR, "puck_table")
    hit = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_PAIR, "striker_puck")
    assert m.pair_friction[table, 0] == pytest.approx(task.params.mu_k) and m.pair_dim[table] == 3
    assert m.pair_dim[hit] == 1  # frictionless impact, as the analytic model
    assert m.opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC
    assert m.body("puck").mass[0] == pytest.approx(task.params.puck_mass_kg)
    assert m.ngeom > 0 and not np.any(m.geom_contype | m.geom_conaffinity)  # contacts only through the pairs


def test_importing_the_strike_task_does_not_load_mujoco() -> None:
    code = ("import sys, dmpmanifold.tasks.strike as s, dmpmanifold.tasks.strike.cell, dmpmanifold.robots.hp6_mjcf; "
            "assert 'mujoco' not in sys.modules; s.MujocoStrikeCell; assert 'mujoco' not in sys.modules; "
            "assert not any(n.startswith('dmpmanifold.tasks.throw') for n in sys.modules)")
    subprocess.run([sys.executable, "-c", code], check=True)
