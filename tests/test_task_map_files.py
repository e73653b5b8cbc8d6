"""A generic task model (``fit --task``) handed over by someone else, edited with its checksum
recomputed (:func:`model_files.rewrite_bundle`): the loader must refuse what ``fit`` could not
have written, naming the array, instead of planning with it."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from dmpmanifold.cli import main
from dmpmanifold.core import FileTask, TaskAdapter, TaskMap
from dmpmanifold.errors import ModelFileError, OutOfManifoldError
from model_files import rewrite_bundle

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "reach2d"


@pytest.fixture(scope="module")
def reach_model(tmp_path_factory) -> Path:
    task = FileTask.from_toml(EXAMPLE / "task.toml")
    folder = tmp_path_factory.mktemp("reach") / "model"
    TaskMap(task).fit(pd.read_csv(EXAMPLE / "measured.csv")).save(folder)
    return folder


def _edited(reach_model: Path, tmp_path: Path, edit_arrays) -> Path:
    work = tmp_path / "model"
    shutil.copytree(reach_model, work)
    rewrite_bundle(work, edit_arrays=edit_arrays)
    return work


def test_a_widened_support_is_refused(reach_model, tmp_path, capsys):
    """The adapter plans inside the hull of the stored training inputs: one row moved far out
    (d 5 m, phi 80 deg) let it plan d 2.5 m, phi 50 deg, outside every measured target and the
    task's own bounds, with goal meta parameters outside the task's meta box."""
    target = {"d_m": 2.5, "phi_deg": 50.0}
    with pytest.raises(OutOfManifoldError):
        TaskAdapter(TaskMap.load(reach_model)).plan(**target)

    def widen(arrays):
        X = arrays["train_inputs"].copy()
        X[0] = [5.0, 80.0]
        arrays["train_inputs"] = X

    work = _edited(reach_model, tmp_path, widen)
    with pytest.raises(ModelFileError, match=r"array 'train_inputs' and the estimator's input_min/input_max "
                                             r"disagree \(the training range was edited\)") as err:
        TaskMap.load(work)
    assert str(work) in str(err.value)
    assert main(["adapt", "--model", str(work), "--target", "d_m=2.5", "--target", "phi_deg=50", "--json"]) == 2
    out, errs = capsys.readouterr()
    assert out == "" and "train_inputs" in errs and "Traceback" not in errs and errs.count("\n") == 1


def test_train_inputs_without_rows_are_refused(reach_model, tmp_path):
    work = _edited(reach_model, tmp_path, lambda a: a.update(train_inputs=a["train_inputs"][:0],
                                                             train_outputs=a["train_outputs"][:0]))
    with pytest.raises(ModelFileError, match="train_inputs"):
        TaskMap.load(work)


def test_the_unedited_model_still_loads_and_plans(reach_model):
    plan = TaskAdapter(TaskMap.load(reach_model)).plan(d_m=1.3, phi_deg=25.0)
    assert np.all(np.isfinite(list(plan.meta.values())))


@pytest.mark.parametrize("key", ["train_inputs", "train_outputs", "task__typical_times", "task__typical_positions"])
@pytest.mark.parametrize("kind, convert", [
    ("complex", lambda a: a.astype(np.complex128)),  # the imaginary part was dropped with a warning
    ("strings", lambda a: a.astype(str)),  # "1.3" read as 1.3
    ("booleans", lambda a: a != 0),
])
def test_arrays_that_are_not_real_numbers_are_refused(reach_model, tmp_path, key, kind, convert):
    work = _edited(reach_model, tmp_path, lambda a: a.update({key: convert(a[key])}))
    with pytest.raises(ModelFileError, match=rf"array '{key}' has dtype \S+, expected real numbers") as err:
        TaskMap.load(work)
    assert str(work) in str(err.value)


@pytest.fixture(scope="module")
def member_model(tmp_path_factory) -> Path:
    from dmpmanifold.core.task import get_task
    from dmpmanifold.tasks.throw.members import simulate_member_dataset

    task = get_task("throw_member", member="far_c0")
    folder = tmp_path_factory.mktemp("member") / "far_c0"
    TaskMap(task, "linear").fit(simulate_member_dataset(task, q=3)).save(folder)
    return folder


@pytest.mark.parametrize("option", ["member", "flight", "max_speed_ratio"])
def test_a_task_option_left_out_is_refused_not_defaulted(member_model, tmp_path, option):
    """Without its 'member' option, far_c0's map came back on near_l36's typical throw (the
    factory's default), and planned (or refused) with the wrong motion."""
    assert TaskMap.load(member_model).task.options()["member"] == "far_c0"
    work = tmp_path / "model"
    shutil.copytree(member_model, work)
    rewrite_bundle(work, lambda meta: meta["task"]["options"].pop(option))
    with pytest.raises(ModelFileError, match=rf"field 'task.options' lacks '{option}', which a saved "
                                             r"'throw_member' model records; refusing to rebuild the task "
                                             rf"with the default \({option}=") as err:
        TaskMap.load(work)
    assert str(work) in str(err.value)
