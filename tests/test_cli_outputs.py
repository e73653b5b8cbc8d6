"""Output files: a command replaces only what dmpmanifold wrote, and never what it reads.

Run from a working folder with relative paths, as a user types them.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from conftest import copy_fitted_throw_folder

from dmpmanifold.cli import main
from dmpmanifold.study.cache import StepCache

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


# ------------------------------------------------------------------ output folders (analyze, reproduce)
def _snapshot(folder: Path) -> dict[str, bytes | None]:
    return {str(p.relative_to(folder)): (p.read_bytes() if p.is_file() else None) for p in sorted(folder.rglob("*"))}


@pytest.fixture
def work(fitted_throw_folder, tmp_path, monkeypatch):
    """A fresh working folder holding a copy of the training set; the current folder."""
    (tmp_path / "train.csv").write_bytes((fitted_throw_folder / "train.csv").read_bytes())
    monkeypatch.chdir(tmp_path)
    return tmp_path


def test_a_folder_of_the_users_files_is_not_written_into(work, capsys):
    mine = Path("mine")
    mine.mkdir()
    (mine / "notes.txt").write_text("my notes\n")
    (mine / "summary.json").write_text('{"mine": true}\n')  # the name analyze writes, but the user's
    home = Path("home")
    home.mkdir()
    for name in (".bashrc", "a.txt", "b.txt", "c.txt", "d.txt"):
        (home / name).write_text("x")
    (home / "Documents").mkdir()
    before = _snapshot(work)
    cases = [
        (["analyze", "--data", "train.csv", "--out", "mine"],
         "--out mine is not an analysis folder (one holds the summary.json analyze writes) and holds other files "
         "(notes.txt, summary.json), so nothing is written into it: give a new or empty folder, or move those files out"),
        (["reproduce", "--quick", "--no-progress", "--out", "mine"],
         "--out mine is not a report folder (one holds the .dmpmanifold-report mark reproduce writes first) and holds "
         "other files (notes.txt, summary.json), so nothing is written into it"),
        (["reproduce", "--task", "strike", "--quick", "--no-progress", "--out", "mine"], "--out mine is not a report folder"),
        (["analyze", "--data", "train.csv", "--out", "home"],
         "holds other files (.bashrc, Documents, a.txt, b.txt, c.txt and 1 more)"),
        (["reproduce", "--quick", "--no-progress", "--out", "home"], "--out home is not a report folder"),
        (["analyze", "--data", "train.csv", "--out", "."], "--out . is not an analysis folder"),  # the working folder
        (["reproduce", "--quick", "--no-progress", "--out", "."], "--out . is not a report folder"),
    ]
    for argv, words in cases:
        assert main(argv) == 2, argv
        err = _err(capsys)
        assert words in err and err.count("\n") == 1, err
    assert _snapshot(work) == before  # nothing written, nothing created


def test_analyze_writes_again_into_its_own_folder_and_an_empty_one(work, capsys):
    assert main(["analyze", "--data", "train.csv", "--out", "an", "--json"]) == 0
    first = Path("an/summary.json").read_bytes()
    assert main(["analyze", "--data", "train.csv", "--out", "an", "--json"]) == 0  # its own folder: replaced
    assert Path("an/summary.json").read_bytes() == first
    Path("empty").mkdir()
    assert main(["analyze", "--data", "train.csv", "--out", "empty", "--json"]) == 0
    assert sorted(p.name for p in Path("empty").iterdir()) == sorted(p.name for p in Path("an").iterdir())
    # but an analysis folder is not a report folder, nor the reverse
    capsys.readouterr()
    assert main(["reproduce", "--quick", "--no-progress", "--out", "an"]) == 2
    assert "--out an is not a report folder" in _err(capsys)


def test_an_interrupted_reproduce_resumes_in_its_own_folder(work, capsys, monkeypatch):
    from dmpmanifold.study.report_folder import REPORT_MARK, check_report_folder
    from dmpmanifold.tasks.throw.study import steps

    reached = []

    def interrupted(*args, **kwargs):  # Ctrl-C during the first step, after the study has begun
        reached.append(Path("rep").is_dir() and sorted(p.name for p in Path("rep").iterdir()))
        raise KeyboardInterrupt

    monkeypatch.setattr(steps, "unit_complexity", interrupted)
    assert main(["reproduce", "--quick", "--no-progress", "--out", "rep"]) == 130
    # the mark was written before anything else, so the half-done folder is recognised...
    assert reached == [[REPORT_MARK, "cache"]]
    assert json.loads(Path("rep", REPORT_MARK).read_text())["format"] == "dmpmanifold-report"
    # ...and the next run starts its work in it (interrupted again at the same place), not refused
    assert main(["reproduce", "--quick", "--no-progress", "--out", "rep"]) == 130
    assert len(reached) == 2 and "interrupted" in _err(capsys)
    # a report from before the mark is recognised by its cache records
    old = Path("old")
    (old / "cache").mkdir(parents=True)
    (old / "results.json").write_text("{}")
    assert main(["reproduce", "--quick", "--no-progress", "--out", "old"]) == 2  # no mark, no cache record
    assert "--out old is not a report folder" in _err(capsys)
    StepCache(old / "cache").put("kernels", "abc-ballistic-2", {"mae": 1.0})
    assert check_report_folder("old", "--out") == Path("old")
