"""Designs over any meta box and data tables from any executor (the generic data path)."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dmpmanifold.core import Executor, ForwardExecutor, ParameterSpace, Task, Typical, execute_table
from dmpmanifold.data.designs import factorial_design, make_meta_design, uniform_design
from dmpmanifold.errors import ValidationError


class Slide(Task):
    """A toy task: the goal is the meta point; the outcome doubles it (a known forward model)."""

    name = "slide"

    def __init__(self) -> None:
        self.meta_space = ParameterSpace({"x_m": (0.0, 1.0), "a_deg": (-30.0, 30.0)})
        self.task_space = ParameterSpace({"d_m": (0.0, 2.0), "b_deg": (-60.0, 60.0)})
        t = np.linspace(0.0, 1.0, 21)
        self.typical = Typical(t, np.column_stack([t, t]))

    def landmarks(self, meta_si):
        return np.zeros(2), np.asarray(meta_si, float)

    def forward(self, meta_si):
        return 2.0 * np.asarray(meta_si, float)


class Flaky(Executor):
    """Fails every third run, adds seeded noise to the others."""

    name = "flaky"

    def execute(self, task, meta_si, *, seed=0):
        rng = np.random.default_rng(seed)
        out = 2.0 * np.asarray(meta_si) + rng.normal(0.0, 1e-3, np.shape(meta_si))
        out[::3] = np.nan
        return out


boxes = st.lists(st.tuples(st.floats(-1e3, 1e3), st.floats(1e-3, 1e3)), min_size=1, max_size=4)


@settings(max_examples=40, deadline=None)
@given(box=boxes, q=st.integers(2, 5))
def test_factorial_design_covers_the_box_edges_first_axis_slowest(box, q):
    lo = np.array([b[0] for b in box])
    hi = lo + np.array([b[1] for b in box])
    rows = factorial_design(lo, hi, q)
    assert rows.shape == (q ** len(box), len(box))
    np.testing.assert_allclose(rows.min(axis=0), lo)
    np.testing.assert_allclose(rows.max(axis=0), hi)
    # the first axis changes slowest: constant over the first q^(m-1) rows
    assert np.all(rows[: q ** (len(box) - 1), 0] == lo[0])
    assert len(np.unique(rows, axis=0)) == len(rows)


@settings(max_examples=40, deadline=None)
@given(box=boxes, n=st.integers(1, 200), seed=st.integers(0, 2**31))
def test_uniform_design_is_inside_the_box_and_seeded(box, n, seed):
    lo = np.array([b[0] for b in box])
    hi = lo + np.array([b[1] for b in box])
    a, b = uniform_design(lo, hi, n, seed), uniform_design(lo, hi, n, seed)
    assert a.shape == (n, len(box))
    np.testing.assert_array_equal(a, b)
    assert np.all(a >= lo) and np.all(a <= hi)


def test_per_axis_levels_and_refusals():
    assert factorial_design([0, 0], [1, 1], [2, 3]).shape == (6, 2)
    for bad, match in [(lambda: factorial_design([0], [0], 3), "low < high"),
                       (lambda: factorial_design([0, 0], [1], 3), "equal length"),
                       (lambda: factorial_design([0, 0], [1, 1], [2]), "one per axis"),
                       (lambda: factorial_design([0], [1], 1), "q"),
                       (lambda: uniform_design([0], [np.nan], 3, 0), "finite"),
                       (lambda: uniform_design([0], [1], 3, -1), "seed"),
                       (lambda: make_meta_design([0], [1], "sobol"), "factorial, uniform"),
                       (lambda: make_meta_design([0], [1], "uniform"), "n is required"),
                       (lambda: factorial_design(np.zeros(7), np.ones(7), 10), "exceeds")]:
        with pytest.raises(ValidationError, match=match):
            bad()


def test_execute_table_runs_the_forward_model_in_table_units():
    task = Slide()
    meta = factorial_design(task.meta_space.low, task.meta_space.high, 3)  # (9, 2) table units
    df = execute_table(task, meta)
    assert list(df.columns) == ["x_m", "a_deg", "d_m", "b_deg"]
    np.testing.assert_allclose(df[["d_m", "b_deg"]].to_numpy(), 2.0 * meta)  # degrees stay degrees
    assert df.attrs == {"n_failed": 0, "executor": "forward"}
    # a table in, the same table out
    pd.testing.assert_frame_equal(execute_table(task, df[["x_m", "a_deg"]]), df)


def test_a_users_executor_is_used_failures_dropped_and_counted():
    task = Slide()
    meta = uniform_design(task.meta_space.low, task.meta_space.high, 10, seed=4)
    a = execute_table(task, meta, Flaky(), seed=7)
    assert len(a) == 6 and a.attrs == {"n_failed": 4, "executor": "flaky"}
    pd.testing.assert_frame_equal(a, execute_table(task, meta, Flaky(), seed=7))
    assert not a.equals(execute_table(task, meta, Flaky(), seed=8))
    kept = execute_table(task, meta, Flaky(), seed=7, drop_failed=False)
    assert len(kept) == 10 and kept["d_m"].isna().sum() == 4


def test_execute_table_refuses_what_it_cannot_run():
    task = Slide()
    with pytest.raises(ValidationError, match=r"shape \(n, 2\)"):
        execute_table(task, np.zeros((3, 3)))
    with pytest.raises(ValidationError, match="NaN"):
        execute_table(task, np.array([[0.5, np.nan]]))
    with pytest.raises(ValidationError, match="must be an Executor"):
        execute_table(task, np.zeros((1, 2)), executor=object())

    class NoForward(Slide):
        forward = Task.forward

    with pytest.raises(ValidationError, match="no forward model"):
        ForwardExecutor().execute(NoForward(), np.zeros((1, 2)))


def test_a_registered_task_without_a_simulator_is_studied_by_name(tmp_path, monkeypatch):
    # `reproduce --task NAME` for a task that brings only a forward model: a design over its
    # meta box, run by ForwardExecutor (study.task_study.executor_simulator)
    import json

    from dmpmanifold.cli import main
    from dmpmanifold.core import register_task

    class Bend(Slide):
        name = "bend"

        def forward(self, meta_si):
            x, a = np.asarray(meta_si, float)
            return np.array([x * (1.5 + 0.3 * x), a * (1.0 + 0.5 * x)])

    register_task("bend", Bend, replace=True)
    monkeypatch.chdir(tmp_path)
    assert main(["reproduce", "--task", "bend", "--quick", "--out", "report", "--no-progress"]) == 0
    results = json.loads((tmp_path / "report" / "results.json").read_text())
    assert results["task"]["name"] == "bend" and results["task"]["meta"] and results["task"]["task"]
    assert results["kernels"] and results["sizes"]  # the study's steps ran on the task's own physics
    assert (tmp_path / "report" / "index.html").is_file() and (tmp_path / "report" / "report.md").is_file()


def test_a_task_verified_over_its_box_is_not_checked_per_plan_inside_it():
    # box_verified: the feasibility was checked ahead of time over the whole meta box, so
    # plan() skips the per-motion check there -- and only there
    from dmpmanifold.core import TaskAdapter, TaskMap

    calls = []

    class Checked(Slide):
        verified = False
        dmp_params = {"n_basis": 10}

        def feasible(self, motion):
            calls.append(1)
            return True, ""

        @property
        def box_verified(self):
            return self.verified

    task = Checked()
    table = execute_table(task, factorial_design(task.meta_space.low, task.meta_space.high, 5))
    adapter = TaskAdapter(TaskMap(task).fit(table))
    adapter.plan(d_m=1.0, b_deg=10.0)
    assert len(calls) == 1
    task.verified = True
    plan = adapter.plan(d_m=1.0, b_deg=10.0)
    assert len(calls) == 1 and plan.feasible and "checked ahead" in plan.reason
    # meta parameters outside the box are checked whatever the task says of its box
    adapter.task_map.predict_row = lambda x: np.array([1.05, 10.0])  # x_m = 1.05 > its bound 1.0
    plan = adapter.plan(d_m=1.0, b_deg=10.0)
    assert len(calls) == 2 and plan.meta["x_m"] == pytest.approx(1.05)
