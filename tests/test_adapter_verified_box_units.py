"""The verified-box shortcut of TaskAdapter.plan tests the box in the units it is declared in.

The test was done in SI: a value one ulp above a bound of 29 degrees converts to exactly the
bound's radians, so a plan one ulp outside the verified box skipped the feasibility check.
"""

import numpy as np

from dmpmanifold.core import ParameterSpace, Task, TaskAdapter, TaskMap, Typical, execute_table
from dmpmanifold.data.designs import factorial_design

HIGH_DEG = 29.0  # np.nextafter(29, inf) deg is 29 deg in radians (not so for 30)


class _Verified(Task):
    """The goal is the meta point, the outcome doubles it; feasibility verified over the box."""

    name = "verified-slide"
    dmp_params = {"n_basis": 10}

    def __init__(self):
        self.meta_space = ParameterSpace({"x_m": (0.0, 1.0), "a_deg": (-HIGH_DEG, HIGH_DEG)})
        self.task_space = ParameterSpace({"d_m": (0.0, 2.0), "b_deg": (-60.0, 60.0)})
        t = np.linspace(0.0, 1.0, 21)
        self.typical = Typical(t, np.column_stack([t, t]))
        self.calls = 0

    def landmarks(self, meta_si):
        return np.zeros(2), np.asarray(meta_si, float)

    def forward(self, meta_si):
        return 2.0 * np.asarray(meta_si, float)

    def feasible(self, motion):
        self.calls += 1
        return True, ""

    @property
    def box_verified(self):
        return True


def _adapter():
    task = _Verified()
    table = execute_table(task, factorial_design(task.meta_space.low, task.meta_space.high, 5))
    return task, TaskAdapter(TaskMap(task).fit(table))


def test_a_value_one_ulp_outside_whose_radians_are_the_bounds_is_checked():
    beyond = np.nextafter(HIGH_DEG, np.inf)
    factor = ParameterSpace({"a_deg": (-HIGH_DEG, HIGH_DEG)}).factors[0]
    assert beyond > HIGH_DEG and beyond * factor == HIGH_DEG * factor  # the case: same SI value
    task, adapter = _adapter()
    adapter.task_map.predict_row = lambda x: np.array([0.5, beyond])
    plan = adapter.plan(d_m=1.0, b_deg=10.0)
    assert task.calls == 1 and plan.feasible is True and plan.reason == ""


def test_the_bound_itself_and_inside_keep_the_shortcut():
    task, adapter = _adapter()
    for a in (HIGH_DEG, np.nextafter(HIGH_DEG, -np.inf), -HIGH_DEG, 0.0):
        adapter.task_map.predict_row = lambda x, a=a: np.array([0.5, a])
        plan = adapter.plan(d_m=1.0, b_deg=10.0)
        assert plan.feasible is True and "checked ahead" in plan.reason, a
    assert task.calls == 0
