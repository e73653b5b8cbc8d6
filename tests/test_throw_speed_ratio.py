"""The throw's max_speed_ratio is capped as the strike's: (0, 2] of the HP6's rated joint speeds."""

from __future__ import annotations

import shutil

import pytest

from dmpmanifold.core import TaskMap, get_task
from dmpmanifold.errors import ModelFileError, ValidationError
from dmpmanifold.tasks.throw.members import simulate_member_dataset
from dmpmanifold.tasks.throw.task import ThrowTask
from model_files import rewrite_bundle

WHY = "(a fraction of the HP6's rated joint speeds, 1 the full speed; twice them is beyond any drive)"


@pytest.mark.parametrize("value, message", [
    (1000, f"max_speed_ratio = 1000 is outside its plausible range (0, 2] {WHY}"),
    (90, f"max_speed_ratio = 90 is outside its plausible range (0, 2]; is it a percentage? 90 % is 0.9 {WHY}"),
    (0, f"max_speed_ratio = 0 is outside its plausible range (0, 2] {WHY}"),
])
def test_a_speed_ratio_beyond_any_drive_is_refused(value, message):
    # 1000 was accepted: the per-plan joint-speed check then passed a thousandfold overspeed
    with pytest.raises(ValidationError) as info:
        ThrowTask(max_speed_ratio=value)
    assert str(info.value) == message
    with pytest.raises(ValidationError) as info:
        get_task("throw_member", member="far_c0", max_speed_ratio=value)
    assert str(info.value) == message


def test_the_shipped_and_cautious_ratios_load():
    assert ThrowTask().max_speed_ratio == 1.0
    assert ThrowTask(max_speed_ratio=2).max_speed_ratio == 2.0
    assert get_task("throw_member", member="far_c0", max_speed_ratio=0.6).max_speed_ratio == 0.6
    with pytest.raises(ValidationError, match=r"^max_speed_ratio must be a real number \(finite\), got 'x'$"):
        ThrowTask(max_speed_ratio="x")


def test_a_member_file_tampered_to_a_thousandfold_speed_is_refused(tmp_path):
    task = get_task("throw_member", member="far_c0")
    folder = tmp_path / "far_c0"
    TaskMap(task, "linear").fit(simulate_member_dataset(task, q=3)).save(folder)
    work = tmp_path / "tampered"
    shutil.copytree(folder, work)
    rewrite_bundle(work, lambda meta: meta["task"]["options"].__setitem__("max_speed_ratio", 1000.0))
    with pytest.raises((ModelFileError, ValidationError), match=r"max_speed_ratio = 1000 is outside its plausible "
                                                                r"range \(0, 2\]") as info:
        TaskMap.load(work)
    assert str(work) in str(info.value)
    assert TaskMap.load(folder).task.max_speed_ratio == 1.0
