"""The strike task as a plug-in of the generic core: map, adapter (with tau), forward model against
independent calculations, feasibility, registry and imports."""

import importlib.metadata
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from dmpmanifold.core import Landmarks, TaskAdapter, TaskMap, available_tasks, evaluate_task_map, get_task
from dmpmanifold.dmp import TDMP
from dmpmanifold.errors import OutOfManifoldError, UnreachableError, ValidationError
from dmpmanifold.tasks.strike import StrikeParams, StrikeTask, simulate_strike_dataset, strike_outcome
from dmpmanifold.tasks.strike.constants import PUCK_RADIUS_M, PUCK_START_M, STRIKER_RADIUS_M
from dmpmanifold.tasks.strike.ranges import strike_box_check

SRC = Path(__file__).resolve().parent.parent / "src"
P0 = np.array(PUCK_START_M)
R_CONTACT = PUCK_RADIUS_M + STRIKER_RADIUS_M

# Stated tolerances of an unrefined plan re-simulated through its own motion: the kernel map's
# measured errors on this box are ~0.1 % in d and ~0.06 deg in phi (benchmarks/bench_strike.py);
# allow 5x.
D_REL_TOL = 5e-3
PHI_TOL_DEG = 0.3


@pytest.fixture(scope="module")
def task():
    return StrikeTask()


@pytest.fixture(scope="module")
def strike_map(task):
    return TaskMap(task, "kernel").fit(simulate_strike_dataset("factorial", q=11, task=task))


def _contact(t, pos, vel):
    """Independent of the task's code: first crossing of the contact circle, linear interpolation."""
    gap = np.hypot(pos[:, 0] - P0[0], pos[:, 1] - P0[1]) - R_CONTACT
    i = int(np.flatnonzero(gap <= 0)[0])
    w = gap[i - 1] / (gap[i - 1] - gap[i])
    return t[i - 1] + w * (t[i] - t[i - 1]), vel[i - 1] + w * (vel[i] - vel[i - 1])


def _rest_of(vel):
    """Rest point of a central strike at tool velocity ``vel`` (3,), through the physics module."""
    return strike_outcome(P0[None, :], vel[None, :]).rest_point_m[0]


def _target_point(d_m, phi_deg):
    return d_m * np.array([math.cos(math.radians(phi_deg)), math.sin(math.radians(phi_deg))])


# ------------------------------------------------------------------------------- the plan
@pytest.mark.parametrize("d_m, phi_deg", [(1.3, 5.0), (1.1, -5.0), (1.7, 3.0), (1.25, 10.0)])
def test_plan_lands_on_the_target_when_its_motion_is_resimulated(strike_map, d_m, phi_deg):
    adapter = TaskAdapter(strike_map)
    plan = adapter.plan(d_m=d_m, phi_deg=phi_deg)
    assert set(plan.meta) == {"tau_s", "psi_deg"} and plan.feasible is True
    _, v_c = _contact(plan.motion.t, plan.motion.position, plan.motion.velocity)
    rest = _rest_of(v_c)
    d, phi = float(np.hypot(*rest)), math.degrees(math.atan2(rest[1], rest[0]))
    assert abs(d - d_m) / d_m < D_REL_TOL and abs(phi - phi_deg) < PHI_TOL_DEG
    # the prediction of the forward model agrees with the re-simulated motion (2 ms samples)
    assert plan.predicted["d_m"] == pytest.approx(d, abs=5e-4)
    assert plan.predicted["phi_deg"] == pytest.approx(phi, abs=0.02)


def test_refined_plan_lands_within_a_micrometre(task, strike_map):
    adapter = TaskAdapter(strike_map)
    d_m, phi_deg = 1.3, 5.0
    plan = adapter.plan(d_m=d_m, phi_deg=phi_deg, refine=6)
    assert plan.refine_steps >= 1
    assert np.linalg.norm(_target_point(plan.predicted["d_m"], plan.predicted["phi_deg"]) - _target_point(d_m, phi_deg)) < 1e-6
    # re-simulate the same DMP (a TDMP of the typical strike, built here) at 0.1 ms, so that the
    # contact velocity is read to ~1e-7 m/s, and land it through the physics module
    fine = TDMP(task.typical.times, task.typical.positions).rollout(plan.start, plan.goal, dt=1e-4, tau=plan.tau_s)
    step = round(plan.motion.dt / 1e-4)
    n = plan.motion.n_steps
    np.testing.assert_allclose(fine.position[::step][:n], plan.motion.position, atol=1e-9)
    _, v_c = _contact(fine.t, fine.position, fine.velocity)
    assert np.linalg.norm(_rest_of(v_c) - _target_point(d_m, phi_deg)) < 2e-6


def test_motion_ends_at_the_landmark_goal_and_lasts_tau(task, strike_map):
    plan = TaskAdapter(strike_map).plan(d_m=1.5, phi_deg=-10.0)
    tau, psi = plan.meta["tau_s"], math.radians(plan.meta["psi_deg"])
    assert plan.tau_s == pytest.approx(tau) and plan.to_dict()["tau_s"] == pytest.approx(tau)
    m = plan.motion
    assert tau - m.dt < m.t[-1] <= tau + 1e-12 and m.t[0] == 0.0
    # landmarks: the typical start and goal turned by psi about the puck's vertical
    c, s = math.cos(psi), math.sin(psi)
    for typ, got in ((task.typical.start, plan.start), (task.typical.goal, plan.goal)):
        rel = typ[:2] - P0
        np.testing.assert_allclose(got[:2], P0 + [c * rel[0] - s * rel[1], s * rel[0] + c * rel[1]], atol=1e-12)
        assert got[2] == pytest.approx(typ[2])
    np.testing.assert_allclose(m.position[0], plan.start, atol=1e-12)
    np.testing.assert_allclose(m.position[-1], plan.goal, atol=1e-4)
    assert np.linalg.norm(m.velocity[-1]) < 0.01 and np.linalg.norm(m.velocity[0]) < 1e-9
    # time scaling: the peak speed is the typical one times tau_typ / tau, at the contact
    speed = np.linalg.norm(m.velocity, axis=1)
    assert speed.max() * tau == pytest.approx(0.75 * task.tau_typ_s, rel=2e-3)
    t_c, _ = _contact(m.t, m.position, m.velocity)
    assert m.t[np.argmax(speed)] == pytest.approx(t_c, abs=m.dt)
    np.testing.assert_allclose(m.position[:, 2], task.typical.start[2], atol=1e-9)  # horizontal stroke


def test_target_outside_the_support_is_refused_with_a_nearest_target(strike_map):
    adapter = TaskAdapter(strike_map)
    with pytest.raises(OutOfManifoldError) as info:
        adapter.plan(d_m=2.3, phi_deg=0.0)
    assert "d_m" in info.value.reason and set(info.value.nearest) == {"d_m", "phi_deg"}
    near = np.array([info.value.nearest["d_m"], info.value.nearest["phi_deg"]])
    assert np.any(np.all(np.isclose(strike_map.train_inputs_, near), axis=1))
    assert adapter.plan(info.value.nearest).feasible is True
    with pytest.raises(ValidationError, match="missing parameter"):
        adapter.plan(d_m=1.3)


def test_kernel_map_errors_on_held_out_strikes(strike_map):
    rep = evaluate_task_map(strike_map, simulate_strike_dataset("uniform", n=60, seed=3))
    assert rep["task_errors"]["d_m"]["mean_relative_error"] < 3e-3
    assert rep["task_errors"]["phi_deg"]["mae"] < 0.15
    assert rep["meta_errors"]["tau_s"]["mean_relative_error"] < 5e-3


# ------------------------------------------------------------------------------- forward model
def test_forward_equals_the_physics_and_a_closed_form(task):
    rng = np.random.default_rng(7)
    meta = np.column_stack([rng.uniform(0.5, 1.1, 50), np.deg2rad(rng.uniform(-30, 30, 50))])  # (50, 2) SI
    got = np.array([task.forward(m) for m in meta])  # (50, 2)
    # the same inputs through physics.strike_outcome: the DMP's contact velocity, turned and scaled
    v_typ = task.contact_velocity_typ_mps
    vel = np.array([[math.cos(p) * v_typ[0] - math.sin(p) * v_typ[1], math.sin(p) * v_typ[0] + math.cos(p) * v_typ[1], v_typ[2]]
                    for p in meta[:, 1]]) * (task.tau_typ_s / meta[:, :1])
    rest = strike_outcome(P0[None, :], vel, StrikeParams()).rest_point_m
    np.testing.assert_allclose(got[:, 0], np.hypot(rest[:, 0], rest[:, 1]), rtol=1e-13)
    np.testing.assert_allclose(got[:, 1], np.arctan2(rest[:, 1], rest[:, 0]), atol=1e-13)
    # closed form by hand, with the minimum-jerk peak speed 1.875 L / tau instead of the DMP's:
    # v = (1 + e) V, D = v^2 / (2 mu g), rest = p0 + D (cos psi, sin psi)
    p = StrikeParams()
    V = 1.875 * 0.40 / meta[:, 0]
    D = ((1 + p.restitution) * V) ** 2 / (2 * p.mu_k * p.gravity_mps2)
    rest2 = P0 + D[:, None] * np.column_stack([np.cos(meta[:, 1]), np.sin(meta[:, 1])])
    np.testing.assert_allclose(got[:, 0], np.hypot(rest2[:, 0], rest2[:, 1]), rtol=3e-5)  # the DMP fit: 7e-6 in speed
    np.testing.assert_allclose(got[:, 1], np.arctan2(rest2[:, 1], rest2[:, 0]), atol=1e-5)
    # the DMP's contact: the typical roll-out is fastest there, at its middle, at ~0.75 m/s along +x
    assert task.contact_time_typ_s == pytest.approx(0.5, abs=1e-4)
    np.testing.assert_allclose(v_typ, [0.75, 0.0, 0.0], atol=1e-4)


def test_task_box_is_computed_from_the_forward_model(task):
    data = simulate_strike_dataset("uniform", n=400, seed=11, task=task)
    assert task.task_space.contains(data[["d_m", "phi_deg"]]).all()
    grid = simulate_strike_dataset("factorial", q=41, task=task)  # corners and edges included
    for j, name in enumerate(("d_m", "phi_deg")):
        v = grid[name]
        pad = 0.05 * (v.max() - v.min())  # the box: the grid's extremes widened by 5 % a side
        assert task.task_space.low[j] == pytest.approx(v.min() - pad, abs=1e-12)
        assert task.task_space.high[j] == pytest.approx(v.max() + pad, abs=1e-12)
    # d is largest straight ahead at the fastest strike and smallest at the slowest, widest angle
    assert grid.loc[grid["d_m"].idxmax(), ["tau_s", "psi_deg"]].tolist() == pytest.approx([0.5, 0.0])
    assert grid.loc[grid["d_m"].idxmin(), "tau_s"] == pytest.approx(1.1)
    slower = StrikeTask(tau_range_s=(0.7, 1.0), psi_range_deg=(-10.0, 20.0))
    assert slower.task_space.high[0] < task.task_space.high[0] and slower.task_space.low[1] > task.task_space.low[1]
    assert slower.task_space.contains(simulate_strike_dataset("factorial", q=4, task=slower)[["d_m", "phi_deg"]]).all()
    with pytest.raises(ValidationError, match="off the table"):
        StrikeTask(tau_range_s=(0.2, 0.4))


# the throw's and the strike's shared check (robots.hp6.check_speed_ratio) says why the range
_WHY_SPEED = " (a fraction of the HP6's rated joint speeds, 1 the full speed; twice them is beyond any drive)"


@pytest.mark.parametrize("kwargs, message", [
    ({"tau_range_s": (500, 1100)}, "tau_range_s[0] = 500 s is outside its plausible range [0.01, 30] s; is it in ms? "
                                   "500 ms is 0.5 s"),
    ({"tau_range_s": (0.5, 1100)}, "tau_range_s[1] = 1100 s is outside its plausible range [0.01, 30] s; is it in "
                                   "ms? 1100 ms is 1.1 s"),
    ({"max_speed_ratio": 90}, "max_speed_ratio = 90 is outside its plausible range (0, 2]; is it a percentage? "
                              "90 % is 0.9" + _WHY_SPEED),
    ({"max_speed_ratio": 0}, "max_speed_ratio = 0 is outside its plausible range (0, 2]" + _WHY_SPEED),
])
def test_a_meta_box_or_speed_ratio_in_another_unit_is_refused(kwargs, message):
    # tau_range_s in ms built a task whose whole box slid the puck under a micrometre
    # (d_m [0.8, 0.800001]); max_speed_ratio 90 let the HP6 run at 90 times its speeds
    with pytest.raises(ValidationError) as info:
        StrikeTask(**kwargs)
    assert str(info.value) == message


# ------------------------------------------------------------------------------- feasibility
def test_feasibility_refuses_too_fast_and_too_slow_strikes(task):
    ok, reason = task.feasible(task.rollout(np.array([0.3, 0.0])))  # 2.5 m/s at the contact
    assert not ok and "HP6" in reason and "speed" in reason and "joint L" in reason
    ok, reason = task.feasible(task.rollout(np.array([1.4, 0.0])))  # the puck stops within the follow-through
    assert not ok and "second time" in reason
    assert task.feasible(task.rollout(np.array([0.5, math.radians(30.0)]))) == (True, "")


def test_adapter_refuses_an_infeasible_strike():
    cautious = StrikeTask(max_speed_ratio=0.6)  # L needs ~90 % of its speed at tau = 0.5 s
    adapter = TaskAdapter(TaskMap(cautious).fit(simulate_strike_dataset("factorial", q=6, task=cautious)))
    with pytest.raises(UnreachableError, match="joint L speed"):
        adapter.plan(d_m=1.75, phi_deg=0.0)
    assert adapter.plan(d_m=1.1, phi_deg=0.0).feasible is True


def test_the_whole_meta_box_is_feasible(task):
    rep = strike_box_check(task, q=3)  # corners, edge midpoints and the centre
    assert rep["all_ok"] and rep["n_ok"] == 9, rep["reasons"]
    assert max(rep["max_speed_ratio"].values()) < 1.0 and min(rep["min_limit_margin_deg"].values()) > 10.0
    assert rep["min_clearance_m"]["gap_m"] > 0.005 and rep["wrist_sin_min"] > 0.5


# ------------------------------------------------------------------------------- data, core, registry
def test_dataset_designs():
    fac = simulate_strike_dataset("factorial", q=(5, 3))
    assert list(fac.columns) == ["tau_s", "psi_deg", "d_m", "phi_deg"] and len(fac) == 15
    assert sorted(set(fac["tau_s"])) == pytest.approx([0.5, 0.65, 0.8, 0.95, 1.1])
    a, b = simulate_strike_dataset("uniform", n=20, seed=4), simulate_strike_dataset("uniform", n=20, seed=4)
    pd.testing.assert_frame_equal(a, b)
    assert not a.equals(simulate_strike_dataset("uniform", n=20, seed=5))
    assert ((a["tau_s"] >= 0.5) & (a["tau_s"] <= 1.1)).all()
    for kwargs, match in [({"design": "grid"}, "design"), ({"design": "uniform"}, "n is required"),
                          ({"design": "uniform", "n": 0}, "n"), ({"design": "factorial", "q": 1}, "q"),
                          ({"design": "uniform", "n": 5, "seed": -1}, "seed")]:
        with pytest.raises(ValidationError, match=match):
            simulate_strike_dataset(**kwargs)


def test_landmarks_are_checked_and_tuples_still_work(task):
    marks = task.landmarks(np.array([0.8, 0.1]))
    assert isinstance(marks, Landmarks) and marks.tau_s == 0.8
    assert Landmarks.of((np.zeros(2), np.ones(2))).tau_s is None
    with pytest.raises(ValidationError, match="tau_s"):
        Landmarks(np.zeros(2), np.ones(2), tau_s=0.0)
    with pytest.raises(ValidationError, match="landmarks"):
        Landmarks.of([np.zeros(2), np.ones(2), 1.0])
    with pytest.raises(ValidationError, match="tau_s"):
        task.landmarks(np.array([-1.0, 0.0]))
    with pytest.raises(ValidationError, match="psi_range_deg"):
        StrikeTask(psi_range_deg=(-100.0, 0.0))


def test_registered_by_name_and_entry_point(tmp_path, strike_map):
    assert "strike" in available_tasks() and isinstance(get_task("strike"), StrikeTask)
    eps = {ep.name: ep.value for ep in importlib.metadata.entry_points(group="dmpmanifold.tasks")}
    assert eps.get("strike") == "dmpmanifold.tasks.strike.task:StrikeTask"
    strike_map.save(tmp_path / "m")
    again = TaskMap.load(tmp_path / "m")
    assert isinstance(again.task, StrikeTask)
    x = pd.DataFrame({"d_m": [1.2, 1.6], "phi_deg": [-4.0, 9.0]})
    np.testing.assert_array_equal(again.predict(x), strike_map.predict(x))


def test_import_loads_no_study_engine_or_vision():
    code = "import dmpmanifold.tasks.strike, sys; print('\\n'.join(sorted(sys.modules)))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=False,
                         env={"PYTHONPATH": str(SRC), "PATH": "/usr/bin:/bin"})
    assert out.returncode == 0, out.stderr[-2000:]
    mods = out.stdout.splitlines()
    assert [m for m in mods if m.startswith(("dmpmanifold.study", "dmpmanifold.tasks.throw.engine", "dmpmanifold.tasks.throw.vision"))] == []
    # the HP6 comes from robots/: nothing of the throwing package is loaded
    assert [m for m in mods if m == "dmpmanifold.tasks.throw" or m.startswith("dmpmanifold.tasks.throw.")] == []
    assert "dmpmanifold.robots.hp6" in mods
