"""A user bringing their own task (docs/your_own_task.md): mistakes a new user makes, and what
they are told."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest

from dmpmanifold.cli import main
from dmpmanifold.core import TaskAdapter, TaskMap, execute_table
from dmpmanifold.data.designs import factorial_design
from dmpmanifold.errors import ValidationError

from toy_tasks import WarpedReach


class _ShortForward(WarpedReach):
    """A forward model that returns one number for a task of two (a user's slip in one branch)."""

    name = "toy_short_forward"

    def forward(self, meta_si):
        return np.array([0.5]) if meta_si[0] > 0.25 else super().forward(meta_si)


def _design(task):
    return factorial_design(task.meta_space.low, task.meta_space.high, 4)


def test_a_forward_model_of_the_wrong_length_is_named_in_execute_table():
    task = _ShortForward()
    with pytest.raises(ValidationError, match=r"task 'toy_short_forward': forward\(\) returned array\(\[0\.5\]\) "
                                              r"for meta_si row \d+, expected 2 numbers \(x_m, y_m\) or None"):
        execute_table(task, _design(task))


def test_a_forward_model_of_the_wrong_length_is_named_in_outcomes_and_refine():
    task = _ShortForward()
    with pytest.raises(ValidationError, match=r"forward\(\) returned .* for meta_si row 1, expected 2 numbers"):
        task.outcomes(np.array([[0.1, 0.2], [0.3, 0.4]]))
    good = WarpedReach()
    table = execute_table(good, _design(good))
    adapter = TaskAdapter(TaskMap(task).fit(table))
    with pytest.raises(ValidationError, match=r"task 'toy_short_forward': forward\(\) returned"):
        adapter.plan(x_m=0.5, y_m=0.5, refine=1)


def test_a_forward_model_returning_text_is_named():
    class Text(WarpedReach):
        name = "toy_text_forward"

        def forward(self, meta_si):
            return "far"

    with pytest.raises(ValidationError, match=r"task 'toy_text_forward': forward\(\) returned 'far' for meta_si row 0"):
        Text().outcomes(np.array([[0.1, 0.2]]))


def test_a_well_formed_forward_model_still_gives_its_outcomes():
    task = WarpedReach()
    out = task.outcomes(np.array([[0.2, 0.4], [1.0, 0.0]]))
    np.testing.assert_allclose(out, [[0.2 + 0.05 * 0.16, 0.4 + 0.01], [1.0, 0.05]], rtol=0, atol=1e-15)


# ------------------------------------------------------------------ the command line
REACH2D = Path(__file__).resolve().parent.parent / "examples" / "reach2d"


@pytest.fixture(scope="module")
def reach2d_model(tmp_path_factory):
    folder = tmp_path_factory.mktemp("reach2d_model")
    assert main(["fit", "--task", str(REACH2D / "task.toml"), "--data", str(REACH2D / "measured.csv"),
                 "--out", str(folder / "model")]) == 0
    return folder / "model"


@pytest.mark.parametrize("flags", [["--r-m", "1.3", "--alpha-deg", "25"], ["--r-m", "1.3"], ["--alpha-deg", "25"]])
def test_adapt_a_task_model_with_the_throws_flags_names_the_task_targets(reach2d_model, flags, capsys):
    # was "model holds a 'TaskMap', expected 'Adapter' or 'TaskMetaMap'" (or "--alpha-deg is
    # required for a throw model"): the user is told what this model takes instead
    assert main(["adapt", "--model", str(reach2d_model), *flags]) == 2
    err = capsys.readouterr().err.strip()
    assert err == (f"dmpmanifold adapt: error: {flags[0]} applies to throw models only; a task model takes "
                   "--target NAME=VALUE (task 'reach2d': --target d_m=VALUE --target phi_deg=VALUE)")


def test_execute_table_drops_an_infinite_outcome_without_an_overflow_warning():
    class Infinite(WarpedReach):
        name = "toy_infinite_forward"

        def __init__(self):
            super().__init__()
            from dmpmanifold.core import ParameterSpace

            # degrees: the conversion from SI divides, where 1.8e308 (nan_to_num's infinity) overflowed
            self.task_space = ParameterSpace({"x_m": (0.0, 1.1), "phi_deg": (0.0, 90.0)})

        def forward(self, meta_si):
            return np.array([meta_si[0], np.inf]) if meta_si[0] > 0.5 else np.array([meta_si[0], 0.25])

    task = Infinite()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        table = execute_table(task, _design(task))
    assert table.attrs["n_failed"] == 8 and len(table) == 8  # gx 2/3 and 1 of 4 levels: 2 x 4 failed
    np.testing.assert_allclose(table["phi_deg"], np.full(8, np.rad2deg(0.25)), rtol=1e-15)
    kept = execute_table(task, _design(task), drop_failed=False)
    assert kept["phi_deg"].isna().sum() == 8 and kept["x_m"].isna().sum() == 8


def test_fit_a_task_with_n_kernels_gives_that_flags_reason(tmp_path, capsys):
    assert main(["fit", "--task", str(REACH2D / "task.toml"), "--data", str(REACH2D / "measured.csv"),
                 "--n-kernels", "4", "--out", str(tmp_path / "m")]) == 2
    err = capsys.readouterr().err
    assert "--n-kernels 4 does not apply with --task: a task's kernel map has the default map's 3 kernels" in err
    assert "names the inputs and outputs" not in err
    assert not (tmp_path / "m").exists()
