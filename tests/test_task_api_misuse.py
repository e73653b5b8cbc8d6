"""A Task subclassed wrongly, as a new user writes one: the refusal names the task and the method."""

from __future__ import annotations

import numpy as np
import pytest

from dmpmanifold.core import TaskAdapter, TaskMap, execute_table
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
