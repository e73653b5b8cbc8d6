"""NaN and infinite meta parameters of the throw's and the strike's tasks and executors: one wording.

The core refuses a non-finite row of ``meta_si`` with
:func:`dmpmanifold.core.task.refuse_nonfinite_rows`, naming the task, the argument, the row and
its values (``Task.outcomes``, ``meta_matrix``). The throw's and the strike's own checks of the
same rows (their ``outcomes``/``landmarks``/``forward``, a library member's, the throw
executors' ``execute`` of a core task) said ``meta_si contains 1 NaN or infinite value(s)`` or
``beta_rad contains 1 NaN or infinite value(s)`` instead; they now call the core's check.
"""

from __future__ import annotations

import os
import re

import numpy as np
import pytest

os.environ.setdefault("MUJOCO_GL", "egl")

from dmpmanifold.core.executor import ForwardExecutor, meta_matrix  # noqa: E402
from dmpmanifold.errors import ValidationError  # noqa: E402
from dmpmanifold.tasks.strike.task import StrikeTask  # noqa: E402
from dmpmanifold.tasks.throw.executors import FlightExecutor, MujocoThrowCell, RobotCellExecutor  # noqa: E402
from dmpmanifold.tasks.throw.members import ThrowMember  # noqa: E402
from dmpmanifold.tasks.throw.task import ThrowTask  # noqa: E402
from dmpmanifold.tasks.throw.throw import default_task  # noqa: E402


def _message(task: str, row: int, values: str) -> str:
    return (f"^task '{task}': meta_si row {row} holds NaN or infinity \\({re.escape(values)}\\); "
            "meta parameters must be finite$")


THROW_ROWS = np.array([[0.6, 0.1, 0.9], [0.6, np.nan, 0.9]])  # row 1 bad
THROW_ONE = np.array([0.6, np.inf, 0.9])


@pytest.mark.parametrize("call", ["outcomes", "landmarks", "forward"])
def test_throw_task_names_the_task_the_row_and_its_values(call):
    task = ThrowTask()
    if call == "outcomes":
        args, row, values = (THROW_ROWS,), 1, "R_m=0.6, beta_rad=nan, h_m=0.9"
    else:
        args, row, values = (THROW_ONE,), 0, "R_m=0.6, beta_rad=inf, h_m=0.9"
    with pytest.raises(ValidationError, match=_message("throw", row, values)):
        getattr(task, call)(*args)
    # a list takes the same path
    with pytest.raises(ValidationError, match=_message("throw", 1, "R_m=0.6, beta_rad=nan, h_m=0.9")):
        task.outcomes(THROW_ROWS.tolist())


def test_throw_task_words_match_the_core_executors():
    # the generic path (ForwardExecutor -> meta_matrix) and the task's own check say the same
    task = ThrowTask()
    with pytest.raises(ValidationError) as core:
        meta_matrix(task, THROW_ROWS)
    with pytest.raises(ValidationError) as own:
        task.outcomes(THROW_ROWS)
    assert str(own.value) == str(core.value)
    with pytest.raises(ValidationError) as fwd:
        ForwardExecutor().execute(task, THROW_ROWS)
    assert str(fwd.value) == str(core.value)


def test_throw_task_keeps_its_other_refusals():
    task = ThrowTask()
    with pytest.raises(ValidationError, match=r"^meta_si has \|value\| up to 1e\+07, above the supported 1e\+06$"):
        task.outcomes([[1e7, 0.1, 0.9]])
    with pytest.raises(ValidationError, match="meta_si must have last dimension 3"):
        task.outcomes([[0.6, 0.1]])
    with pytest.raises(ValidationError, match="meta_si must be real numbers"):
        task.outcomes([["0.6", "0.1", "0.9"]])


def test_a_throw_library_member_names_itself():
    member = ThrowMember()
    with pytest.raises(ValidationError, match=_message(member.name, 1, "R_m=0.6, beta_rad=nan, h_m=0.9")):
        member.outcomes(THROW_ROWS)
    with pytest.raises(ValidationError, match=_message(member.name, 0, "R_m=0.6, beta_rad=inf, h_m=0.9")):
        member.landmarks(THROW_ONE)
    # to_local copies: the caller's array is not turned by the aim
    world = np.array([[0.6, 0.1, 0.9]])
    member.to_local(world)
    np.testing.assert_array_equal(world, [[0.6, 0.1, 0.9]])


@pytest.mark.parametrize("make", [lambda: FlightExecutor("drag"), MujocoThrowCell, RobotCellExecutor],
                         ids=["flight", "mujoco", "cell"])
def test_throw_executors_name_a_core_tasks_row(make, monkeypatch):
    # they said "beta_rad contains 1 NaN or infinite value(s)" (a column in rad of a task whose
    # column is beta_deg); the strike's executor (meta_matrix) named the task and the row
    from dmpmanifold.tasks.throw.cell import sim as cell_sim
    from dmpmanifold.tasks.throw.engine import sim

    def no_throw(*args, **kw):
        raise AssertionError("a throw ran before the meta parameters were checked")

    monkeypatch.setattr(sim, "_run_chunk", no_throw)
    monkeypatch.setattr(cell_sim, "_run_chunk", no_throw)
    with pytest.raises(ValidationError, match=_message("throw", 1, "R_m=0.6, beta_rad=nan, h_m=0.9")):
        make().execute(ThrowTask(), THROW_ROWS)
    # a ThrowingTask has no meta space: its NaN is still named by its column
    with pytest.raises(ValidationError, match=r"^beta_rad contains 1 NaN or infinite value\(s\)$"):
        make().execute(default_task(), THROW_ROWS)


STRIKE_ROWS = np.array([[0.5, 0.1], [np.nan, 0.1]])


@pytest.mark.parametrize("call", ["outcomes", "contact_velocity", "landmarks", "forward"])
def test_strike_task_names_the_task_the_row_and_its_values(call):
    task = StrikeTask()
    if call in ("outcomes", "contact_velocity"):
        args, row, values = (STRIKE_ROWS,), 1, "tau_s=nan, psi_rad=0.1"
    else:
        args, row, values = (np.array([0.5, -np.inf]),), 0, "tau_s=0.5, psi_rad=-inf"
    with pytest.raises(ValidationError, match=_message("strike", row, values)):
        getattr(task, call)(*args)


def test_strike_task_words_match_its_executor_and_keep_its_other_refusals():
    from dmpmanifold.tasks.strike.cell import MujocoStrikeCell

    task = StrikeTask()
    with pytest.raises(ValidationError) as cell:
        MujocoStrikeCell().execute(task, STRIKE_ROWS)
    with pytest.raises(ValidationError) as own:
        task.outcomes(STRIKE_ROWS)
    assert str(own.value) == str(cell.value)
    with pytest.raises(ValidationError, match=r"^meta_si: tau_s must be > 0 s, got -0.5$"):
        task.outcomes([[-0.5, 0.1]])
    with pytest.raises(ValidationError, match=r"^meta_si has \|value\| up to 1e\+07, above the supported 1e\+06$"):
        task.outcomes([[0.5, 1e7]])
