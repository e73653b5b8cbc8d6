"""A Task subclassed wrongly, as a new user writes one: the refusal names the task and the method."""

from __future__ import annotations

import numpy as np
import pytest

from dmpmanifold.core import Task, TaskAdapter, TaskMap, execute_table
from dmpmanifold.data.designs import factorial_design
from dmpmanifold.errors import UnreachableError, ValidationError

from conftest import Reach1D


def _adapter(task) -> TaskAdapter:
    table = execute_table(task, factorial_design(task.meta_space.low, task.meta_space.high, 9))
    return TaskAdapter(TaskMap(task).fit(table))


def _with_feasible(answer):
    class Checked(Reach1D):
        def feasible(self, motion):
            return answer

    return Checked()


@pytest.mark.parametrize("answer", [True, False, None, (True, "a", "b"), ("no", "too fast"), ([], "")],
                         ids=["bare-True", "bare-False", "None", "triple", "str-ok", "list-ok"])
def test_a_feasible_that_does_not_return_ok_and_reason_is_refused_by_name(answer):
    # a bare bool failed as "cannot unpack non-iterable bool object"; ("no", reason) was
    # cast with bool() and planned as feasible
    with pytest.raises(ValidationError, match=r"^task 'reach-1d-test': feasible\(\) must return a pair \(ok, "
                                              r"reason\), ok a bool and reason a string, got "):
        _adapter(_with_feasible(answer)).plan(d_m=1.2)


@pytest.mark.parametrize("ok", [True, np.bool_(True)], ids=["bool", "numpy-bool"])
def test_a_feasible_pair_plans(ok):
    plan = _adapter(_with_feasible((ok, "within reach"))).plan(d_m=1.2)
    assert plan.feasible is True and plan.reason == "within reach"


def test_an_infeasible_pair_is_refused_with_its_reason():
    with pytest.raises(UnreachableError, match="^the planned motion is not feasible: too fast$"):
        _adapter(_with_feasible([np.bool_(False), "too fast"])).plan(d_m=1.2)


def _reach_with(**attributes):
    task = Reach1D()
    for name, value in attributes.items():
        setattr(task, name, value)
    return task


@pytest.mark.parametrize("attributes, message", [
    ({"meta_space": {"goal_x_m": [0.2, 1.0]}},
     r"task 'reach-1d-test': meta_space must be a ParameterSpace of the DMP's meta parameters, got dict"),
    ({"task_space": {"d_m": [0.2, 2.5]}},
     r"task 'reach-1d-test': task_space must be a ParameterSpace of the task parameters, got dict"),
    ({"typical": (np.linspace(0, 1, 11), np.zeros((11, 2)))},
     r"task 'reach-1d-test': typical must be a Typical trajectory, got tuple"),
    ({"name": 3}, r"task Reach1D: name must be a non-empty string \(set it in the class\), got 3"),
    ({"dmp_params": [("n_basis", 10)]},
     r"task 'reach-1d-test': dmp_params must be a mapping of TDMP keyword arguments, got list"),
    ({"dmp_params": {"nbasis": 10}},
     r"task 'reach-1d-test': dmp_params has unknown TDMP argument\(s\) \['nbasis'\]; known: transform, n_basis, "),
], ids=["meta-dict", "task-dict", "typical-tuple", "name-int", "params-list", "params-typo"])
def test_a_task_attribute_of_the_wrong_type_is_refused_by_taskmap(attributes, message):
    # these failed at fit or plan as AttributeError ("'dict' object has no attribute 'names'",
    # "'tuple' object has no attribute 'times'") or TDMP's TypeError, or (an int name) not at all
    with pytest.raises(ValidationError, match="^" + message):
        TaskMap(_reach_with(**attributes))


def test_a_task_without_meta_space_is_refused_by_name():
    class NoMeta(Task):
        name = "no-meta"
        task_space = Reach1D.task_space
        typical = Reach1D.typical

        def landmarks(self, meta_si):
            return self.typical.start, np.array([meta_si[0], 0.0])

    with pytest.raises(ValidationError, match=r"^task 'no-meta': meta_space is not set; a Task sets meta_space to "
                                              r"a ParameterSpace of the DMP's meta parameters \(in the class or "
                                              r"in __init__\)$"):
        TaskMap(NoMeta())


def test_a_float32_table_holds_its_bounds_as_their_rounding():
    # 1.2 in float32 is 1.20000005: a table kept in float32 was refused at its design's corner
    # rows ("column goal_x_m = 1.20000005 ... is outside its bounds [0.6, 1.2]")
    import pandas as pd

    from dmpmanifold.core import ParameterSpace

    space = ParameterSpace({"goal_x_m": [0.6, 1.2], "goal_y_m": [-0.3, 0.7]})
    table = pd.DataFrame({"goal_x_m": np.array([0.6, 0.9, 1.2], dtype=np.float32),
                          "goal_y_m": np.array([0.7, -0.3, 0.1], dtype=np.float32)})
    out = space.check(table, "data", bounds=True)
    assert out[:, 0].tolist() == [0.6, float(np.float32(0.9)), 1.2]
    assert out[:, 1].tolist() == [0.7, -0.3, float(np.float32(0.1))]
    # a value beyond a bound in float32 too is refused as before
    beyond = table.assign(goal_x_m=np.array([0.6, 0.9, np.nextafter(np.float32(1.2), np.float32(2))], dtype=np.float32))
    with pytest.raises(ValidationError, match=r"^data: column goal_x_m = 1\.20000\d+ at data row 3 .* is outside "
                                              r"its bounds \[0\.6, 1\.2\]$"):
        space.check(beyond, "data", bounds=True)


@pytest.mark.parametrize("answer", [np.array([True]), [True], ["1.3"], np.array(["1.3"])],
                         ids=["bool-array", "bool-list", "string-list", "string-array"])
def test_a_forward_that_returns_booleans_or_strings_is_refused_not_cast(answer):
    # np.asarray(answer, float) made True the outcome 1.0 and "1.3" the outcome 1.3
    class Odd(Reach1D):
        def forward(self, meta_si):
            return answer

    with pytest.raises(ValidationError, match=r"^task 'reach-1d-test': forward\(\) returned .* for meta_si row 0, "
                                              r"expected 1 numbers \(d_m\) or None$"):
        Odd().outcomes(np.array([[0.5]]))


@pytest.mark.parametrize("answer", [[1.3], (1.3,), np.array([1.3], dtype=np.float32), np.array([1]), 1.3],
                         ids=["list", "tuple", "float32", "int-array", "scalar"])
def test_a_forward_of_real_numbers_gives_them(answer):
    class Plain(Reach1D):
        def forward(self, meta_si):
            return answer

    out = Plain().outcomes(np.array([[0.5], [0.7]]))
    assert out.shape == (2, 1) and out[0, 0] == float(np.asarray(answer).reshape(-1)[0]) == out[1, 0]


@pytest.mark.parametrize("marks, said", [
    (lambda m: (np.zeros(1), np.array([m[0]])), "start must have"),       # 1-D landmarks for a 2-D typical
    (lambda m: (np.zeros(2), np.array([m[0], np.nan])), "NaN"),           # a NaN coordinate
])
def test_landmarks_that_the_tdmp_refuses_are_named_as_the_tasks(marks, said):
    # the TDMP's "start must have last dimension 2" / "goal contains 1 NaN" named neither the
    # task nor its landmarks(), where the user's mistake is
    class Wrong(Reach1D):
        name = "wrong-landmarks-test"

        def landmarks(self, meta_si):
            return marks(meta_si)

    table = execute_table(Reach1D(), factorial_design(Reach1D.meta_space.low, Reach1D.meta_space.high, 9))
    adapter = TaskAdapter(TaskMap(Wrong()).fit(table))
    with pytest.raises(ValidationError) as info:
        adapter.plan(d_m=1.0)
    msg = str(info.value)
    assert msg.startswith("task 'wrong-landmarks-test': landmarks() gave start [0.0") and said in msg, msg
    assert "for meta [" in msg and "(SI)" in msg


def test_landmarks_of_two_shapes_are_named_as_the_tasks():
    # Landmarks' own "landmarks: start (2,) and goal (1,) must have the same shape" named no task
    class Uneven(Reach1D):
        name = "uneven-landmarks-test"

        def landmarks(self, meta_si):
            return self.typical.start, np.array([meta_si[0]])

    table = execute_table(Reach1D(), factorial_design(Reach1D.meta_space.low, Reach1D.meta_space.high, 9))
    with pytest.raises(ValidationError, match=r"^task 'uneven-landmarks-test': landmarks: start \(2,\) and goal \(1,\) "
                                              r"must have the same shape$"):
        TaskAdapter(TaskMap(Uneven()).fit(table)).plan(d_m=1.0)
