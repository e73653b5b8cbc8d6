"""A task file's optional keys of the wrong type are refused naming the key, not taken."""

from pathlib import Path

import pytest

from dmpmanifold.core import FileTask
from dmpmanifold.errors import ModelFileError, ValidationError

EXAMPLE = Path(__file__).resolve().parent.parent / "examples" / "reach2d"


@pytest.fixture
def task_dir(tmp_path):
    for name in ("task.toml", "typical.csv"):
        (tmp_path / name).write_text((EXAMPLE / name).read_text())
    return tmp_path


def _with(task_dir, line):
    path = task_dir / "t.toml"
    path.write_text(line + "\n" + (task_dir / "task.toml").read_text())
    return path


@pytest.mark.parametrize("line, message", [
    ('ignore_columns = "trial_nd"', 'ignore_columns must be a list of column names, e.g. ["trial_nd"]; '
                                    "got 'trial_nd' (a string)"),
    ('ignore_columns = ["trial_nd", 3]', 'ignore_columns must be a list of column names, e.g. ["trial_nd"]; '
                                         "got ['trial_nd', 3], whose 3 (an integer) is no name"),
    ("description = 5", "description must be text (a string in quotes), got 5 (an integer)"),
    ("description = true", "description must be text (a string in quotes), got True (a boolean)"),
    ('description = ["a"]', "description must be text (a string in quotes), got ['a'] (a list)"),
])
def test_a_task_file_key_of_the_wrong_type_is_refused_in_one_line(task_dir, line, message):
    path = _with(task_dir, line)
    with pytest.raises(ValidationError) as info:
        FileTask.from_toml(path)
    assert str(info.value) == f"task file {path}: {message}"


def test_the_right_types_load(task_dir):
    task = FileTask.from_toml(_with(task_dir, 'description = "reach"\nignore_columns = ["trial_nd"]'))
    assert task.description == "reach" and task.ignore_columns == ("trial_nd",)


def test_the_python_constructor_does_not_split_a_string_into_letters(task_dir):
    task = FileTask.from_toml(task_dir / "task.toml")
    args = (task.name, task.meta_space, task.task_space, task.typical)
    # was ignore_columns ('t', 'r', 'i', 'a', 'l', '_', 'n', 'd') and description '5'
    with pytest.raises(ValidationError, match=r"^ignore_columns must be a list of column names"):
        FileTask(*args, ignore_columns="trial_nd")
    with pytest.raises(ValidationError, match=r"^description must be text"):
        FileTask(*args, description=5)
    assert FileTask(*args, ignore_columns=("trial_nd",)).ignore_columns == ("trial_nd",)


def test_an_edited_bundle_record_with_a_string_is_a_model_file_error(task_dir):
    task = FileTask.from_toml(task_dir / "task.toml")
    record, arrays = task.to_record()
    record["ignore_columns"] = "trial_nd"
    with pytest.raises(ModelFileError, match=r"ignore_columns must be a list of column names"):
        FileTask.from_record(record, arrays)
    record["ignore_columns"], record["description"] = [], {"a": 1}
    with pytest.raises(ModelFileError, match=r"description must be text"):
        FileTask.from_record(record, arrays)
