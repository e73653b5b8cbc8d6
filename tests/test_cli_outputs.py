"""Output files: a command replaces only what dmpmanifold wrote, and never what it reads.

Run from a working folder with relative paths, as a user types them.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from conftest import copy_fitted_throw_folder

from dmpmanifold.cli import main

THROW = ["--r-m", "1.0", "--alpha-deg", "3", "--h-m", "0.9"]


@pytest.fixture(scope="module")
def folder(fitted_throw_folder, tmp_path_factory):
    """A working folder with a single-throw data set (train.csv) and its model."""
    return copy_fitted_throw_folder(fitted_throw_folder, tmp_path_factory.mktemp("outputs"))


def _err(capsys) -> str:
    return capsys.readouterr().err


def test_a_file_the_user_wrote_is_not_replaced(folder, monkeypatch, capsys):
    monkeypatch.chdir(folder)
    for flag, name in (("--trajectory", "mine.csv"), ("--joint-trajectory", "mine.yaml"), ("--plot", "mine.png")):
        Path(name).write_text("my,precious\n1,2\n")
        assert main(["adapt", "--model", "model", *THROW, flag, name]) == 2
        assert "exists and is not a" in _err(capsys) and Path(name).read_text() == "my,precious\n1,2\n"
    # the training data is not a motion CSV
    before = Path("train.csv").read_bytes()
    assert main(["adapt", "--model", "model", *THROW, "--trajectory", "train.csv"]) == 2
    assert Path("train.csv").read_bytes() == before
    Path("mine.csv").write_text("a,b\n1,2\n")
    assert main(["dataset", "--design", "factorial", "--q", "2", "--out", "mine.csv"]) == 2
    assert "not a data table dmpmanifold wrote" in _err(capsys) and Path("mine.csv").read_text() == "a,b\n1,2\n"


def test_outputs_inside_the_model_folder_are_refused(folder, monkeypatch, capsys):
    monkeypatch.chdir(folder)
    before = {p.name: p.read_bytes() for p in Path("model").iterdir() if p.is_file()}
    for flag, name in (("--joint-trajectory", "model/model.json"), ("--trajectory", "model/t.csv")):
        assert main(["adapt", "--model", "model", *THROW, flag, name]) == 2
        assert "inside --model model, which this command reads" in _err(capsys)
    assert {p.name: p.read_bytes() for p in Path("model").iterdir() if p.is_file()} == before
    assert main(["adapt", "--model", "model", *THROW]) == 0  # the model still loads


def test_its_own_outputs_and_empty_files_are_replaced(folder, monkeypatch, capsys):
    monkeypatch.chdir(folder)
    outs = ["--trajectory", "t.csv", "--joint-trajectory", "j.json", "--plot", "p.pdf"]
    assert main(["adapt", "--model", "model", *THROW, *outs]) == 0
    assert main(["adapt", "--model", "model", *THROW, *outs]) == 0  # again: dmpmanifold's own files
    assert Path("t.csv").read_text().startswith("t_s,")
    for name in ("p.png", "p.svg"):
        Path(name).touch()  # empty: nothing to lose
        assert main(["adapt", "--model", "model", *THROW, "--plot", name]) == 0
        assert main(["adapt", "--model", "model", *THROW, "--plot", name]) == 0
    assert main(["dataset", "--design", "factorial", "--q", "2", "--member", "single", "--out", "train.csv"]) == 0
    assert main(["dataset", "--design", "factorial", "--q", "2", "--member", "single", "--out", "s.parquet"]) == 0
    assert main(["dataset", "--design", "factorial", "--q", "2", "--member", "single", "--out", "s.parquet"]) == 0


def test_an_option_that_would_be_ignored_is_refused(folder, monkeypatch, capsys):
    monkeypatch.chdir(folder)
    assert main(["adapt", "--model", "model", *THROW, "--stride", "2"]) == 2
    assert "--stride thins --joint-trajectory" in _err(capsys)
    assert main(["ranges", "--member", "single", "--train-q", "5"]) == 2
    assert "--train-q applies to the library" in _err(capsys)


def test_evaluate_prints_relative_errors_in_percent_and_absolute_ones_with_their_unit(folder, monkeypatch, capsys):
    monkeypatch.chdir(folder)
    assert main(["evaluate", "--model", "model", "--data", "train.csv", "--no-rethrow"]) == 0
    out = capsys.readouterr().out
    assert "R_m        MSAE " in out and " %  MAE " in out and out.count(" m\n") >= 1 and " deg" in out
