"""The paper's throw as a core Task (tasks/throw/task.py): forward model against the throw's own
simulation, landmarks against its endpoint, the generic map and adapter against the throw's own
adapter, refusal outside the support, registry, typical throw, data simulator."""

import importlib.metadata

import numpy as np
import pytest

from dmpmanifold.core import Landmarks, TaskAdapter, TaskMap, available_tasks, get_task
from dmpmanifold.dmp.rollout import Rollout
from dmpmanifold.errors import OutOfManifoldError, ValidationError
from dmpmanifold.tasks.throw import ThrowTask, simulate_throw_task_dataset, throw_task_design
from dmpmanifold.tasks.throw.adaptation.adapter import Adapter
from dmpmanifold.tasks.throw.columns import META_BOX
from dmpmanifold.tasks.throw.designs import uniform
from dmpmanifold.tasks.throw.flight import ballistic_landing
from dmpmanifold.tasks.throw.map import TaskMetaMap
from dmpmanifold.tasks.throw.ranges import task_ranges
from dmpmanifold.tasks.throw.simulate import simulate_throws
from dmpmanifold.tasks.throw.throw import ThrowConfig, default_task, endpoint_position, peak_speed_state, typical_throw

# Stated tolerances, measured on 40 targets (the landings of meta points drawn in the inner 80 %
# of each meta axis, seed 7) with the kernel map of a 7^3 factorial:
# - unrefined plan: landing off the target by at most 1.98 % in r (mean 1.08 %) and 0.48 deg in
#   alpha. The generic map takes (r, alpha) only, so it averages the 1-D family of endpoints
#   (one per h) that land there; the throw's own map takes h as an input.
R_REL_TOL = 0.025
R_REL_MEAN_TOL = 0.0125
ALPHA_TOL_DEG = 0.6
# - against the throw's own Adapter (its map of the same table, asked with the generic plan's h):
#   |dR| <= 0.0287 m, |dbeta| <= 0.83 deg unrefined; both refined by 3 Newton / Gauss-Newton
#   steps land on the target to round-off (1e-15) and agree to 1e-14.
AGREE_R_M = 0.035
AGREE_BETA_DEG = 1.0
REFINED_TOL = 1e-9


@pytest.fixture(scope="module")
def task():
    return ThrowTask()


@pytest.fixture(scope="module")
def table(task):
    return simulate_throw_task_dataset("factorial", q=7, task=task)


@pytest.fixture(scope="module")
def adapter(task, table):
    return TaskAdapter(TaskMap(task, "kernel").fit(table))


@pytest.fixture(scope="module")
def own_adapter(table):
    return Adapter(TaskMetaMap("kernel").fit(table), flight="ballistic")


@pytest.fixture(scope="module")
def targets(task):
    """(40, 2) landing targets (r_m, alpha_deg) of meta points in the inner 80 % of the box."""
    rng = np.random.default_rng(7)
    lo, hi = task.meta_space.low, task.meta_space.high
    inner = lo + (hi - lo) * (0.1 + 0.8 * rng.random((40, 3)))
    return task.task_space.from_si(task.outcomes(task.meta_space.to_si(inner)))


def _random_meta_si(task, n, seed):
    rng = np.random.default_rng(seed)
    lo, hi = task.meta_space.low, task.meta_space.high
    return task.meta_space.to_si(lo + (hi - lo) * rng.random((n, 3)))  # (n, 3) SI


# ------------------------------------------------------------------------------- forward model
@pytest.mark.parametrize("flight", ["ballistic", "attenuated", "drag"])
def test_forward_equals_the_throws_simulation(flight):
    task = ThrowTask(flight)
    M = _random_meta_si(task, 200, seed=1)
    res = simulate_throws(M[:, 0], M[:, 1], M[:, 2], flight=flight)
    out = task.outcomes(M)  # (200, 2)
    np.testing.assert_allclose(out[:, 0], res.r, rtol=0, atol=1e-12)
    np.testing.assert_allclose(out[:, 1], res.alpha, rtol=0, atol=1e-12)
    for i in (0, 57, 199):  # the one-throw form the adapter calls
        np.testing.assert_allclose(task.forward(M[i]), [res.r[i], res.alpha[i]], rtol=0, atol=1e-12)


def test_forward_matches_the_planned_motion_itself(task, adapter):
    # independent of the fast model's similarity shortcut: release at the peak speed of the
    # DMP motion the adapter rolled out, then Eq. 5 (measured: 1e-13 m, 1e-11 deg apart)
    plan = adapter.plan(r_m=1.1, alpha_deg=8.0)
    m = plan.motion
    _, p, v = peak_speed_state(m.t, m.position, m.velocity, m.acceleration)
    q = ballistic_landing(p[None, :], v[None, :]).position_m[0]
    assert abs(np.hypot(q[0], q[1]) - plan.predicted["r_m"]) < 1e-9
    assert abs(np.degrees(np.arctan2(q[1], q[0])) - plan.predicted["alpha_deg"]) < 1e-9


def test_outcomes_refuse_meaningless_meta(task):
    with pytest.raises(ValidationError, match="R_m"):
        task.forward(np.array([-0.6, 0.0, 0.9]))
    with pytest.raises(ValidationError, match="meta_si"):
        task.forward(np.array([0.6, np.nan, 0.9]))
    with pytest.raises(ValidationError):
        task.forward(np.array([0.6, 0.0]))


def test_flight_is_checked():
    with pytest.raises(ValidationError, match="flight must be one of"):
        ThrowTask("mujoco")
    with pytest.raises(ValidationError, match="flight must be one of"):
        ThrowTask(3)


# ------------------------------------------------------------------------------- spaces, landmarks
def test_spaces_are_the_throws(task):
    assert task.meta_space.names == ("R_m", "beta_deg", "h_m")
    for p in task.meta_space:
        assert (p.low, p.high) == META_BOX[p.name]
    assert task.task_space.names == ("r_m", "alpha_deg")
    ranges = task_ranges(11, ("ballistic",))["ballistic"]
    for name in ("r_m", "alpha_deg"):
        lo, hi = ranges[name]
        pad = 0.005 * (hi - lo)
        assert task.task_space[name].low == pytest.approx(lo - pad, abs=1e-12)
        assert task.task_space[name].high == pytest.approx(hi + pad, abs=1e-12)
    # every throw of the box lands inside the task box (a uniform data set passes fit's bounds)
    M = _random_meta_si(task, 5000, seed=2)
    assert task.task_space.contains(task.task_space.from_si(task.outcomes(M))).all()


def test_landmarks_goal_is_the_endpoint(task):
    M = _random_meta_si(task, 25, seed=3)
    goals = endpoint_position(M[:, 0], M[:, 1], M[:, 2])  # (25, 3)
    for m, g in zip(M, goals):
        marks = task.landmarks(m)
        assert isinstance(marks, Landmarks) and marks.tau_s is None  # the typical 5 s
        np.testing.assert_allclose(marks.goal, g, rtol=0, atol=1e-15)
        np.testing.assert_array_equal(marks.start, ThrowConfig().start_m)


# ------------------------------------------------------------------------------- typical throw
def test_typical_trajectory_is_the_typical_throw(task, adapter):
    tt = default_task()
    c = tt.config
    times = np.arange(0.0, c.tau_s + 0.5 * c.dt_s, c.dt_s)
    np.testing.assert_array_equal(task.typical.times, times)
    np.testing.assert_array_equal(task.typical.positions, typical_throw(times, c))
    assert task.typical.axes == ("x_m", "y_m", "z_m")
    assert dict(task.dmp_params) == {"n_basis": c.n_basis, "K": c.K, "D": c.D, "tau": c.tau_s}
    # the core adapter's TDMP is the throw's own
    np.testing.assert_allclose(adapter.tdmp.typical_weights, tt.tdmp.typical_weights, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(adapter.tdmp.typical_start, tt.tdmp.typical_start)
    np.testing.assert_array_equal(adapter.tdmp.typical_goal, tt.tdmp.typical_goal)


# ------------------------------------------------------------------------------- map and adapter
def test_generic_plan_lands_near_the_target(adapter, targets):
    err = []
    for r, a in targets:
        plan = adapter.plan(r_m=r, alpha_deg=a)
        assert plan.feasible is True and plan.reason in ("", "inside the meta box the task checked ahead of time")
        err.append((abs(plan.predicted["r_m"] - r) / r, abs(plan.predicted["alpha_deg"] - a)))
    err = np.array(err)  # (40, 2)
    assert err[:, 0].max() < R_REL_TOL and err[:, 0].mean() < R_REL_MEAN_TOL
    assert err[:, 1].max() < ALPHA_TOL_DEG


def test_refined_plan_lands_on_the_target(adapter, targets):
    for r, a in targets[:10]:
        plan = adapter.plan(r_m=r, alpha_deg=a, refine=3)
        assert abs(plan.predicted["r_m"] - r) / r < REFINED_TOL
        assert abs(plan.predicted["alpha_deg"] - a) < REFINED_TOL


def test_generic_plan_agrees_with_the_throws_adapter(adapter, own_adapter, targets):
    dR, dbeta = [], []
    for r, a in targets:
        p = adapter.plan(r_m=r, alpha_deg=a)
        q = own_adapter.plan(r, np.deg2rad(a), p.meta["h_m"])
        dR.append(abs(q.R_m - p.meta["R_m"]))
        dbeta.append(abs(np.rad2deg(q.beta_rad) - p.meta["beta_deg"]))
    assert max(dR) < AGREE_R_M and max(dbeta) < AGREE_BETA_DEG
    for r, a in targets[:8]:
        p = adapter.plan(r_m=r, alpha_deg=a, refine=3)
        q = own_adapter.plan(r, np.deg2rad(a), p.meta["h_m"], refine=3)
        assert abs(q.R_m - p.meta["R_m"]) < REFINED_TOL
        assert abs(np.rad2deg(q.beta_rad) - p.meta["beta_deg"]) < REFINED_TOL
        # the same endpoint gives the same motion
        np.testing.assert_allclose(p.motion.position, q.trajectory.position, rtol=0, atol=1e-8)


def test_target_outside_the_support_is_refused_with_the_nearest(adapter, table):
    with pytest.raises(OutOfManifoldError) as info:
        adapter.plan(r_m=2.5, alpha_deg=0.0)
    exc = info.value
    assert "r_m" in exc.reason and set(exc.nearest) == {"r_m", "alpha_deg"}
    assert exc.nearest["r_m"] <= table["r_m"].max() + 1e-9
    plan = adapter.plan(exc.nearest)  # the nearest supported target is planned
    assert plan.feasible is True
    # inside the range but outside the hull: a short throw far to the side
    with pytest.raises(OutOfManifoldError, match="convex hull"):
        adapter.plan(r_m=table["r_m"].min() + 0.01, alpha_deg=table["alpha_deg"].max() - 0.5)


def test_feasible_refuses_a_motion_the_arm_cannot_follow(task):
    m = task.rollout(task.meta_space.to_si([0.6, 10.0, 0.9])[0])
    assert task.feasible(m) == (True, "")
    far = Rollout(m.t, 3.0 * m.position, 3.0 * m.velocity, 3.0 * m.acceleration)
    ok, reason = task.feasible(far)
    assert not ok and reason.startswith("HP6")
    with pytest.raises(ValidationError, match="one 3-D Rollout"):
        task.feasible(m.position)


# ------------------------------------------------------------------------------- registry, files
def test_registered_as_throw(tmp_path, task, adapter):
    assert "throw" in available_tasks()
    t = get_task("throw")
    assert isinstance(t, ThrowTask) and t.flight == "ballistic"
    assert isinstance(get_task("throw", flight="drag"), ThrowTask)
    eps = {ep.name: ep.value for ep in importlib.metadata.entry_points(group="dmpmanifold.tasks")}
    assert eps.get("throw") == "dmpmanifold.tasks.throw.task:ThrowTask"
    path = adapter.task_map.save(tmp_path / "m")
    again = TaskMap.load(path)
    assert isinstance(again.task, ThrowTask)
    x = np.array([[1.1, 5.0], [0.9, -12.0]])
    np.testing.assert_array_equal(again.predict(x), adapter.task_map.predict(x))


def test_a_task_with_options_comes_back_with_them(tmp_path, table):
    # the bundle records the flight model: a drag-fitted map must not reload as ballistic
    m = TaskMap(ThrowTask("drag"), "kernel").fit(table)
    again = TaskMap.load(m.save(tmp_path / "drag"))
    assert isinstance(again.task, ThrowTask) and again.task.flight == "drag"
    meta = np.array([0.6, np.deg2rad(10.0), 0.9])
    np.testing.assert_array_equal(again.task.forward(meta), ThrowTask("drag").forward(meta))
    # what a bundle cannot record is refused, and nothing is left behind
    from dmpmanifold.tasks.throw.throw import ThrowConfig

    odd = TaskMap(ThrowTask(config=ThrowConfig(tau_s=4.0)), "kernel")
    odd.estimator_, odd.train_inputs_, odd.train_outputs_ = m.estimator_, m.train_inputs_, m.train_outputs_
    odd.info_ = {}
    with pytest.raises(ValidationError, match="own config cannot be saved"):
        odd.save(tmp_path / "odd")
    assert not (tmp_path / "odd").exists()


@pytest.mark.parametrize("options, match", [
    ({"flight": "ballistic", "wind_mps": 3.0}, "cannot be rebuilt"),
    ({"flight": "mujoco"}, "flight"),
    (["drag"], "JSON scalars"),
])
def test_a_bundle_with_options_the_task_does_not_take_is_refused(tmp_path, table, options, match):
    from model_files import rewrite_bundle

    from dmpmanifold.errors import ModelFileError

    path = TaskMap(ThrowTask(), "kernel").fit(table).save(tmp_path / "m")
    rewrite_bundle(path, lambda meta: meta["task"].update(options=options))
    with pytest.raises(ModelFileError, match=match):
        TaskMap.load(path)


# ------------------------------------------------------------------------------- data simulator
def test_dataset_designs(task):
    fac = simulate_throw_task_dataset("factorial", q=(2, 3, 4), task=task)
    assert list(fac.columns) == ["R_m", "beta_deg", "h_m", "r_m", "alpha_deg"] and len(fac) == 24
    assert sorted(set(fac["beta_deg"])) == [-45.0, 0.0, 45.0]
    assert fac["R_m"].is_monotonic_increasing  # R slowest
    uni = simulate_throw_task_dataset("uniform", n=50, seed=4, task=task)
    R, beta, h = uniform(50, 4)
    np.testing.assert_array_equal(uni[["R_m", "h_m"]].to_numpy(), np.column_stack([R, h]))
    np.testing.assert_allclose(uni["beta_deg"], np.rad2deg(beta), rtol=0, atol=1e-12)
    res = simulate_throws(R, beta, h)
    np.testing.assert_allclose(uni["r_m"], res.r, rtol=0, atol=1e-12)
    np.testing.assert_allclose(uni["alpha_deg"], np.rad2deg(res.alpha), rtol=0, atol=1e-10)
    again = simulate_throw_task_dataset("uniform", n=50, seed=4, task=task)
    assert uni.equals(again)
    assert task.meta_space.contains(uni).all() and task.task_space.contains(uni).all()


@pytest.mark.parametrize("kwargs, match", [
    ({"design": "latin"}, "design must be one of"),
    ({"design": "uniform"}, "n is required"),
    ({"design": "uniform", "n": 5, "seed": -1}, "seed"),
    ({"design": "factorial", "q": 1}, "q"),
    ({"design": "factorial", "q": (3, 3)}, "triple"),
])
def test_dataset_bad_input(task, kwargs, match):
    with pytest.raises(ValidationError, match=match):
        throw_task_design(task, **kwargs)
