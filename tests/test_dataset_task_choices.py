"""A ``--task`` refusal lists what the command takes: a registered task without a forward model
is named apart (its data are measured), not among the tasks ``dataset``/``reproduce`` accept."""

import pytest

from conftest import Reach1D
from dmpmanifold.cli import main
from dmpmanifold.core import task as core_task


class _Measured(Reach1D):
    name = "reach-measured-test"
    forward = core_task.Task.forward  # the base class's: no forward model


@pytest.fixture
def measured(monkeypatch, tmp_path):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setitem(core_task._FACTORIES, _Measured.name, _Measured)
    assert not _Measured().has_forward
    return _Measured.name


def _error(argv, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    return err


def _lists(err):
    """``(accepted, measured)`` of a refusal's ``available: ...; registered without ...: ...``."""
    tail = err.split("available: ", 1)[1]
    accepted, _, rest = tail.partition("; registered without a forward model (their data are measured): ")
    return accepted.split(", "), rest.split(", ") if rest else []


@pytest.mark.parametrize("argv", [
    ["dataset", "--task", "nosuch", "--design", "factorial", "--q", "3", "--out", "d.csv"],
    ["reproduce", "--task", "nosuch", "--quick", "--out", "r"],
], ids=["dataset", "reproduce"])
def test_an_unknown_task_lists_only_the_tasks_the_command_accepts(measured, capsys, argv):
    err = _error(argv, capsys)
    assert "unknown task 'nosuch'" in err
    accepted, apart = _lists(err)
    # the throw first, then the registered ones sorted: which others are registered depends on
    # what the tests before this one in the same process registered (bend, flick, ...)
    assert accepted[0] == "throw" and "strike" in accepted and accepted[1:] == sorted(accepted[1:]), err
    assert measured not in accepted, err
    assert measured in apart, err


def test_the_measured_task_itself_is_refused_and_not_offered_back(measured, capsys):
    err = _error(["dataset", "--task", measured, "--design", "factorial", "--q", "3", "--out", "d.csv"], capsys)
    assert err.startswith(f"dmpmanifold dataset: error: --task: task {measured!r} has no forward model"), err
    accepted, apart = _lists(err)
    assert measured not in accepted and measured in apart, err


def test_every_task_the_list_offers_is_taken(measured, capsys, tmp_path):
    accepted, _ = _lists(_error(["dataset", "--task", "nosuch", "--design", "factorial", "--q", "2", "--out",
                                 "d.csv"], capsys))
    for name in accepted:
        assert main(["dataset", "--task", name, "--design", "factorial", "--q", "2", "--out", f"{name}.csv"]) == 0, \
            capsys.readouterr().err
        assert (tmp_path / f"{name}.csv").is_file()
