"""The MuJoCo cell's own data set is one the strike task accepts.

``dataset --task strike --executor cell`` (docs/strike_task.md) wrote a table that ``fit``,
``analyze`` and ``evaluate --task strike`` then refused: the cell's slow strikes stop 1.1 % short
of the forward model, below the task box, which was the forward model's reach widened by only
0.5 % of its span (``column d_m = 0.979447 ... is outside its bounds [0.986292, 1.83669]``).
"""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("mujoco")

from dmpmanifold.core import TaskMap  # noqa: E402
from dmpmanifold.core.evaluation import evaluate_task_map  # noqa: E402
from dmpmanifold.tasks.strike import MujocoStrikeCell, StrikeTask, simulate_strike_dataset  # noqa: E402


@pytest.fixture(scope="module")
def cell_table():
    return simulate_strike_dataset("factorial", q=5, executor=MujocoStrikeCell())  # 25 strikes, ~3 s


def test_the_cells_data_set_lies_inside_the_task_box(cell_table):
    task = StrikeTask()
    assert len(cell_table) == 25 and cell_table.attrs["n_failed"] == 0
    assert task.task_space.contains(cell_table[["d_m", "phi_deg"]]).all()
    # the slowest strikes are the ones the old box refused: shorter than the forward model's
    forward = simulate_strike_dataset("factorial", q=5)
    slow = np.isclose(cell_table["tau_s"], 1.1)
    assert (cell_table.loc[slow, "d_m"].to_numpy() < forward.loc[slow, "d_m"].to_numpy()).all()
    assert cell_table.loc[slow, "d_m"].min() < forward["d_m"].min() - 0.005 * (forward["d_m"].max() - forward["d_m"].min())


def test_the_cells_data_set_fits_and_evaluates(cell_table):
    task = StrikeTask()
    model = TaskMap(task).fit(cell_table)  # refused before: d_m outside its bounds at data row 21
    report = evaluate_task_map(model, cell_table)
    assert report["n"] == 25
    assert report["meta_errors"]["tau_s"]["mean_relative_error"] < 0.05

