"""The generic core: unit-tagged spaces, the Task protocol and registry, landmark rules, a toy
task defined only here (with a forward model and a feasibility check) through TaskMap and
TaskAdapter, and the core's imports (it must not load any task package)."""

import math
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from conftest import Reach1D
from dmpmanifold.core import (
    UNITS,
    CylindricalRule,
    GoalRule,
    Parameter,
    ParameterSpace,
    Task,
    TaskAdapter,
    TaskMap,
    Typical,
    evaluate_task_map,
    get_task,
    register_task,
)
from dmpmanifold._validation import distinct_numbers
from dmpmanifold.core.support import range_texts
from dmpmanifold.core.executor import execute_table
from dmpmanifold.core import task as task_module
from dmpmanifold.errors import ModelFileError, OutOfManifoldError, UnreachableError, ValidationError

SRC = Path(__file__).resolve().parent.parent / "src"
# no task package (the throw, the strike) and no study on the path of a user's own task
THROWING = ("dmpmanifold.tasks.", "dmpmanifold.study")


# ------------------------------------------------------------------------------- spaces
def test_parameter_units_and_conversion():
    assert set(UNITS) >= {"_m", "_deg", "_rad", "_s", "_mps", "_nd"}
    p = Parameter("phi_deg", 10, 45)
    assert p.kind == "angle" and p.unit.metric == "mae"
    assert p.to_si(180.0) == pytest.approx(math.pi)
    assert Parameter("v_mps", 0, 1).kind == "speed" and Parameter("v_mps", 0, 1).unit.metric == "relative"
    assert Parameter("tau_s", 1, 2).kind == "time" and Parameter("mu_nd", 0, 1).kind == "unitless"
    assert Parameter("q_rad", -1, 1).to_si(0.5) == 0.5


@pytest.mark.parametrize("args, match", [
    (("speed", 0, 1), "no unit suffix.*_nd"),
    (("x_mm", 0, 1), "no unit suffix"),
    (("_m", 0, 1), "must be letters"),
    (("x_m", 1, 0), "low < high"),
    (("x_m", 0, float("nan")), "finite"),
    (("x_m", 0, float("inf")), "finite"),
    (("x_m", True, 2), "number"),
])
def test_parameter_refuses(args, match):
    with pytest.raises(ValidationError, match=match):
        Parameter(*args)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(-1e6, 1e6), min_size=3, max_size=3))
def test_space_si_round_trip(row):
    space = ParameterSpace({"a_deg": [-10, 10], "b_m": [0, 1], "c_nd": [0, 1]})
    si = space.to_si(np.array(row))
    assert si[0, 0] == pytest.approx(np.deg2rad(row[0]))
    np.testing.assert_allclose(space.from_si(si)[0], row, rtol=1e-12, atol=1e-9)


def test_space_check_and_contains():
    space = ParameterSpace({"d_m": [0.9, 1.8], "phi_deg": [10, 45]})
    assert space.names == ("d_m", "phi_deg") and space.kinds == ("length", "angle")
    ok = pd.DataFrame({"d_m": [1.0, 2.0], "phi_deg": [20.0, 20.0]})
    np.testing.assert_array_equal(space.contains(ok), [True, False])
    assert space.check(ok).shape == (2, 2)
    with pytest.raises(ValidationError, match=r"missing column\(s\) \['phi_deg'\]"):
        space.check(ok[["d_m"]])
    with pytest.raises(ValidationError, match=r"phi_deg .* at data row 2 \(the 2nd after the header\)"):
        space.check(pd.DataFrame({"d_m": [1.0, 1.0], "phi_deg": [20.0, np.nan]}))
    with pytest.raises(ValidationError, match="booleans"):
        space.check(pd.DataFrame({"d_m": [True, False], "phi_deg": [20.0, 20.0]}))
    with pytest.raises(ValidationError, match=r"d_m = 2 at data row 2 \(the 2nd after the header\) is outside its bounds \[0.9, 1.8\]"):
        space.check(ok, bounds=True)
    with pytest.raises(ValidationError, match="unknown parameter"):
        space.values_from_mapping({"d_m": 1, "phi_deg": 2, "z_m": 3})
    with pytest.raises(ValidationError, match="appear more than once"):
        ParameterSpace([Parameter("d_m", 0, 1), Parameter("d_m", 0, 2)])
    assert ParameterSpace.from_record(space.to_record()) == space


# ------------------------------------------------------------------------------- landmarks
@settings(max_examples=40, deadline=None)
@given(st.floats(0.1, 2.0), st.floats(-3.0, 3.0), st.floats(0.0, 2.0))
def test_cylindrical_rule_puts_the_goal_at_radius_azimuth_height(R, az, h):
    meta = ParameterSpace({"R_m": [0.1, 2], "beta_rad": [-3.2, 3.2], "h_m": [0, 2]})
    start, goal = np.array([0.4, 0.0, 0.2]), np.array([0.6, 0.1, 0.9])
    rule = CylindricalRule(meta, ("x_m", "y_m", "z_m"), start, goal, radius="R_m", azimuth="beta_rad", height="h_m")
    s, g = rule.landmarks(np.array([R, az, h]))
    np.testing.assert_allclose(s, start)
    assert math.hypot(g[0], g[1]) == pytest.approx(R) and g[2] == pytest.approx(h)
    assert math.atan2(g[1], g[0]) == pytest.approx(az, abs=1e-9)
    rot = CylindricalRule(meta, ("x_m", "y_m", "z_m"), start, goal, radius="R_m", azimuth="beta_rad", start="rotate")
    s2, g2 = rot.landmarks(np.array([R, az, h]))
    assert np.hypot(*s2[:2]) == pytest.approx(np.hypot(*start[:2])) and g2[2] == pytest.approx(goal[2])


def test_goal_rule_keeps_unnamed_axes():
    meta = ParameterSpace({"goal_y_m": [0, 1], "speed_mps": [0, 1]})
    rule = GoalRule(meta, ("x_m", "y_m", "z_m"), np.zeros(3), np.array([1.0, 2.0, 3.0]))
    s, g = rule.landmarks(np.array([0.5, 0.7]))
    np.testing.assert_allclose(g, [1.0, 0.5, 3.0])
    np.testing.assert_allclose(s, 0.0)
    with pytest.raises(ValidationError, match="goal_w_m names axis 'w_m'"):
        GoalRule(ParameterSpace({"goal_w_m": [0, 1]}), ("x_m", "y_m"), np.zeros(2), np.ones(2))


# ------------------------------------------------------------------------------- a toy task
class Flick(Task):
    """A 2-D flick: the tool's goal (goal_x_m, goal_y_m) sends a token to distance d_m and bearing
    phi_deg, ``d = |g| (1 + 0.2 |g|)``, ``phi = atan2(g_y, g_x) + 0.1 rad * (|g| - 1)``."""

    name = "flick"

    def __init__(self, max_speed_mps: float = 10.0):
        self.meta_space = ParameterSpace({"goal_x_m": [0.6, 1.2], "goal_y_m": [0.0, 0.6]})
        self.task_space = ParameterSpace({"d_m": [0.5, 2.5], "phi_deg": [-10.0, 60.0]})
        t = np.linspace(0.0, 1.0, 101)
        s = 10 * t**3 - 15 * t**4 + 6 * t**5
        self.typical = Typical(t, np.column_stack([0.9 * s, 0.3 * s + 0.05 * np.sin(np.pi * t) ** 2]), ("x_m", "y_m"))
        self.max_speed_mps = max_speed_mps

    def landmarks(self, meta_si):
        return self.typical.start, np.asarray(meta_si, float)

    def forward(self, meta_si):
        g = np.asarray(meta_si, float)
        r = float(np.hypot(*g))
        return np.array([r * (1 + 0.2 * r), math.atan2(g[1], g[0]) + 0.1 * (r - 1)])

    def feasible(self, motion):
        peak = float(np.max(np.linalg.norm(motion.velocity, axis=1)))
        return peak <= self.max_speed_mps, f"peak speed {peak:.3f} m/s exceeds {self.max_speed_mps} m/s"


def _flick_table(task, n=80, seed=0):
    rng = np.random.default_rng(seed)
    meta = np.column_stack([rng.uniform(0.6, 1.2, n), rng.uniform(0.0, 0.6, n)])
    out = np.array([task.forward(m) for m in meta])
    return pd.DataFrame({"goal_x_m": meta[:, 0], "goal_y_m": meta[:, 1], "d_m": out[:, 0], "phi_deg": np.rad2deg(out[:, 1])})


@pytest.fixture(scope="module")
def flick_map():
    task = Flick()
    return TaskMap(task).fit(_flick_table(task))


def test_toy_task_plan_refine_and_refusal(flick_map):
    adapter = TaskAdapter(flick_map)
    target = {"d_m": 1.4, "phi_deg": 25.0}
    plan = adapter.plan(target)
    assert set(plan.meta) == {"goal_x_m", "goal_y_m"}
    assert plan.weights.shape == (2, 30) and plan.motion.position.shape == (101, 2)
    np.testing.assert_allclose(plan.motion.position[-1], [plan.meta["goal_x_m"], plan.meta["goal_y_m"]], atol=1e-4)
    np.testing.assert_allclose(plan.motion.position[0], flick_map.task.typical.start, atol=1e-12)
    assert plan.feasible is True
    assert plan.predicted["d_m"] == pytest.approx(1.4, rel=0.01) and plan.predicted["phi_deg"] == pytest.approx(25, abs=0.5)
    refined = adapter.plan(refine=4, **target)
    assert refined.refine_steps >= 1
    assert refined.predicted["d_m"] == pytest.approx(1.4, rel=1e-7)
    assert refined.predicted["phi_deg"] == pytest.approx(25.0, abs=1e-6)
    # the refined meta parameters really are where the forward model says
    d, phi = flick_map.task.forward(np.array([refined.meta["goal_x_m"], refined.meta["goal_y_m"]]))
    assert d == pytest.approx(1.4, rel=1e-7) and np.rad2deg(phi) == pytest.approx(25.0, abs=1e-6)
    with pytest.raises(OutOfManifoldError) as info:
        adapter.plan(d_m=2.4, phi_deg=25.0)
    assert "d_m" in info.value.reason and set(info.value.nearest) == {"d_m", "phi_deg"}
    X = flick_map.train_inputs_
    assert any(np.allclose(list(info.value.nearest.values()), row) for row in X)
    with pytest.raises(ValidationError, match="missing parameter"):
        adapter.plan(d_m=1.4)


def test_a_target_just_outside_the_learned_range_reads_apart_from_the_bound(flick_map):
    adapter = TaskAdapter(flick_map)
    sup = adapter.support
    hi, span = float(sup.high[0]), float(sup.high[0] - sup.low[0])
    d = hi + 3 * sup.slack * span  # refused, yet equal to the bound in :g's 6 digits
    assert f"{d:g}" == f"{hi:g}"
    with pytest.raises(OutOfManifoldError) as info:
        adapter.plan(d_m=d, phi_deg=float(sup.low[1] + sup.high[1]) / 2)
    v, lo_t, hi_t = range_texts(d, sup.low[0], hi)
    assert info.value.reason == f"d_m = {v} is outside the learned range [{lo_t}, {hi_t}]"
    assert v != hi_t and float(v) > float(hi_t)
    assert float(sup.low[0]) <= float(lo_t) <= float(hi_t) <= hi  # each printed bound lies in the range


def test_distinct_numbers_adds_digits_only_where_values_would_read_alike():
    # far apart: the requested precision, as :g or :.4g would print them
    assert distinct_numbers(2.0, 0.9, 1.8) == ("2", "0.9", "1.8")
    assert distinct_numbers(3.0, 0.61630315, 1.60057716, digits=4) == ("3", "0.6163", "1.601")
    # just outside: the fewest digits at which the value and its bound differ
    assert distinct_numbers(0.70360001, 0.7036, 0.9, digits=4) == ("0.70360001", "0.7036", "0.9")
    assert distinct_numbers(1.8 + 2e-9, 0.9, 1.8) == ("1.800000002", "0.9", "1.8")
    # equal values may read alike (a degenerate range), any two doubles that differ never do
    assert distinct_numbers(0.9, 0.9, 0.9) == ("0.9", "0.9", "0.9")
    a = 0.1 + 0.2
    texts = distinct_numbers(a, 0.3, digits=4)
    assert texts[0] != texts[1] and float(texts[0]) == a and float(texts[1]) == 0.3
    assert distinct_numbers(float("nan"), float("nan"), 1.0) == ("nan", "nan", "1")


def test_space_check_shows_a_value_just_outside_its_bounds_apart_from_them():
    space = ParameterSpace({"d_m": [0.9, 1.8], "phi_deg": [10, 45]})
    table = pd.DataFrame({"d_m": [1.0, 1.8 + 1e-7], "phi_deg": [20.0, 20.0]})
    with pytest.raises(ValidationError) as info:
        space.check(table, "t.csv", bounds=True)
    assert str(info.value) == ("t.csv: column d_m = 1.8000001 at data row 2 (the 2nd after the header) is outside its bounds "
                               "[0.9, 1.8]")


def test_toy_task_infeasible_motion_is_refused():
    task = Flick(max_speed_mps=0.5)
    adapter = TaskAdapter(TaskMap(task).fit(_flick_table(task, 40)))
    with pytest.raises(UnreachableError, match="peak speed"):
        adapter.plan(d_m=1.4, phi_deg=25.0)


def test_toy_task_evaluation_scores_meta_and_task(flick_map):
    test = _flick_table(flick_map.task, 30, seed=1)
    rep = evaluate_task_map(flick_map, test)
    assert set(rep["meta_errors"]) == {"goal_x_m", "goal_y_m"} and set(rep["task_errors"]) == {"d_m", "phi_deg"}
    assert rep["meta_errors"]["goal_x_m"]["mean_relative_error"] < 0.02
    assert "mean_relative_error" not in rep["task_errors"]["phi_deg"]  # an angle: MAE only, in degrees
    assert rep["task_errors"]["phi_deg"]["unit"] == "deg" and rep["task_errors"]["phi_deg"]["mae"] < 1.0
    pred = flick_map.predict(test)
    assert rep["meta_errors"]["goal_y_m"]["mae"] == pytest.approx(float(np.mean(np.abs(pred[:, 1] - test["goal_y_m"]))))


# ------------------------------------------------------------------------------- registry
def test_registry_and_saved_registered_task(tmp_path, monkeypatch, flick_map):
    monkeypatch.setattr(task_module, "_FACTORIES", {})
    with pytest.raises(ValidationError, match="unknown task 'flick'"):
        get_task("flick")
    register_task("flick", Flick)
    assert isinstance(get_task("flick"), Flick)
    with pytest.raises(ValidationError, match="already registered"):
        register_task("flick", Flick)
    flick_map.save(tmp_path / "m")
    again = TaskMap.load(tmp_path / "m")
    x = pd.DataFrame({"d_m": [1.2, 1.5], "phi_deg": [10.0, 30.0]})
    np.testing.assert_array_equal(again.predict(x), flick_map.predict(x))
    monkeypatch.setattr(task_module, "_FACTORIES", {})
    with pytest.raises(ModelFileError, match="unknown task 'flick'"):
        TaskMap.load(tmp_path / "m")


def test_entry_point_discovery(monkeypatch):
    class FakeEntryPoint:
        name, value = "flick_ep", "thirdparty.flick:Flick"

        def load(self):
            return Flick

    def fake_entry_points(group=None):
        return [FakeEntryPoint()] if group == "dmpmanifold.tasks" else []

    monkeypatch.setattr(task_module.importlib.metadata, "entry_points", fake_entry_points)
    assert "flick_ep" in task_module.available_tasks()
    assert isinstance(get_task("flick_ep", max_speed_mps=3.0), Flick)
    assert get_task("flick_ep", max_speed_mps=3.0).max_speed_mps == 3.0


# ------------------------------------------------------------------------------- layering
def _modules_after(code: str) -> list[str]:
    out = subprocess.run([sys.executable, "-c", code + "\nimport sys\nprint('\\n'.join(sorted(sys.modules)))"],
                         capture_output=True, text=True, check=False, cwd=str(SRC.parent),
                         env={"PYTHONPATH": str(SRC), "PATH": "/usr/bin:/bin"})
    assert out.returncode == 0, out.stderr[-2000:]
    return [m for m in out.stdout.splitlines() if m.startswith(THROWING)]


def test_core_imports_no_task_package():
    assert _modules_after("import dmpmanifold.core") == []


def test_toy_task_end_to_end_without_throwing_imports():
    # the whole path of a task defined in user code: define, fit, save, load, plan with refine
    src = Path(__file__).read_text()
    flick = src[src.index("class Flick(Task):"):src.index("def _flick_table")]
    table = src[src.index("def _flick_table"):src.index("@pytest.fixture(scope=\"module\")")]
    code = textwrap.dedent("""
        import math, tempfile
        import numpy as np, pandas as pd
        from dmpmanifold.core import Task, Typical, ParameterSpace, TaskMap, TaskAdapter, register_task
    """) + flick + table + textwrap.dedent("""
        register_task("flick", Flick)
        m = TaskMap(Flick()).fit(_flick_table(Flick(), 40))
        d = tempfile.mkdtemp()
        m.save(d + "/m")
        plan = TaskAdapter(TaskMap.load(d + "/m")).plan(d_m=1.4, phi_deg=25.0, refine=3)
        assert abs(plan.predicted["d_m"] - 1.4) < 1e-6, plan.predicted
    """)
    assert _modules_after(code) == []


@settings(max_examples=25, deadline=None)
@given(st.floats(1.0, 1.8), st.floats(5.0, 35.0))
def test_every_supported_target_ends_at_its_goal(flick_map, d, phi):
    adapter = TaskAdapter(flick_map)
    try:
        plan = adapter.plan(d_m=d, phi_deg=phi)
    except OutOfManifoldError as exc:
        # a refusal always offers a target that is itself supported
        assert adapter.plan(exc.nearest).meta
        return
    np.testing.assert_allclose(plan.motion.position[-1], plan.goal, atol=1e-4)
    np.testing.assert_allclose(plan.motion.velocity[-1], 0.0, atol=0.05)
    np.testing.assert_allclose(plan.weights, adapter.tdmp.fit_weights(plan.start, plan.goal))


def test_a_nearly_closed_typical_trajectory_is_refused():
    # its end is 2e-16 from its start: the landmark transform would blow the motion up by 1e15
    t = np.linspace(0.0, 1.0, 201)
    loop = np.column_stack([np.sin(2 * np.pi * t), np.cos(2 * np.pi * t) - 1.0])
    with pytest.raises(ValidationError, match="must end away from where it starts"):
        Typical(t, loop, ("x_m", "y_m"))
    Typical(t, loop + np.column_stack([0.01 * t, 0 * t]), ("x_m", "y_m"))  # 1 cm open is fine




def test_a_task_with_one_task_parameter_plans_and_refuses_outside_its_range():
    # the support's hull is its range in 1-D; Qhull refused such data ("Need at least 2-D data")
    task = Reach1D()
    table = execute_table(task, pd.DataFrame({"goal_x_m": np.linspace(0.2, 1.0, 9)}))
    adapter = TaskAdapter(TaskMap(task).fit(table))
    exact = (-2.0 + math.sqrt(4.0 + 0.4)) / 0.2  # 2 x + 0.1 x^2 = 1 m
    plan = adapter.plan(d_m=1.0, refine=1)
    assert plan.to_dict()["meta"]["goal_x_m"] == pytest.approx(exact, abs=1e-6)
    assert adapter.support.in_hull(np.array([[1.0], [2.2]])).tolist() == [True, False]
    with pytest.raises(OutOfManifoldError, match=r"d_m = 5 is outside the learned range \[0.404, 2.1\]") as exc:
        adapter.plan(d_m=5.0)
    assert exc.value.nearest == {"d_m": pytest.approx(2.1)}
