"""Study configs and task files handed over by someone else: a malformed one is refused in one
line naming the file (exit 2), before any work and without a traceback."""

from __future__ import annotations

from pathlib import Path

import pytest

from dmpmanifold.cli import main
from dmpmanifold.core import FileTask
from dmpmanifold.errors import ValidationError
from dmpmanifold.tasks.throw.study.config import StudyConfig

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "reach2d"
DEEP = "a = " + "[" * 100_000 + "]" * 100_000 + "\n"


def test_a_deeply_nested_study_config_is_refused(tmp_path, capsys):
    path = tmp_path / "study.toml"
    path.write_text(DEEP)
    with pytest.raises(ValidationError, match="nested too deeply to be a study config") as err:
        StudyConfig.read_toml(path)
    assert str(path) in str(err.value)
    out_dir = tmp_path / "report"
    assert main(["reproduce", "--config", str(path), "--out", str(out_dir)]) == 2
    out, errs = capsys.readouterr()
    assert "nested too deeply" in errs and "Traceback" not in errs and errs.count("\n") == 1
    assert not out_dir.exists()


def test_a_deeply_nested_task_file_is_refused(tmp_path, capsys):
    path = tmp_path / "task.toml"
    path.write_text(DEEP)
    with pytest.raises(ValidationError, match="is nested too deeply to be a task file") as err:
        FileTask.from_toml(path)
    assert str(path) in str(err.value)
    out_dir = tmp_path / "model"
    assert main(["fit", "--task", str(path), "--data", str(EXAMPLE / "measured.csv"), "--out", str(out_dir)]) == 2
    out, errs = capsys.readouterr()
    assert "nested too deeply" in errs and "Traceback" not in errs and errs.count("\n") == 1
    assert not out_dir.exists()


def test_a_study_config_saved_with_a_byte_order_mark_reads_as_without(tmp_path):
    plain = tmp_path / "plain.toml"
    plain.write_text("seed = 3\n[sizes]\nq = [3, 4]\n")
    bom = tmp_path / "bom.toml"
    bom.write_bytes(b"\xef\xbb\xbf" + plain.read_bytes())
    assert StudyConfig.read_toml(bom) == StudyConfig.read_toml(plain)
    assert StudyConfig.read_toml(bom).seed == 3
    assert StudyConfig.written_fields(bom) == StudyConfig.written_fields(plain) == {"seed", "sizes_q"}
