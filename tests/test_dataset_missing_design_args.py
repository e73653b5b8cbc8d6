"""``dmpmanifold dataset`` names the design argument that is missing, as the flag the user
types, and only that one (the single throw used to say ``design 'uniform' needs n (number of
tuples) and seed`` with ``--n`` given)."""

import pytest

import dmpmanifold.tasks.throw.dataset as ds
from dmpmanifold.cli import main


def _refused(argv, folder, capsys):
    rc = main(["dataset", *argv, "--out", "d.csv"])
    err = capsys.readouterr().err.strip()
    assert rc == 2, err
    assert list(folder.iterdir()) == [], "something was written"
    return err


SINGLE = {
    "uniform-no-seed": (["--design", "uniform", "--n", "2"],
                        "--design uniform needs --seed (the random draw of the throws)"),
    "uniform-no-n": (["--design", "uniform", "--seed", "1"], "--design uniform needs --n (number of throws)"),
    "uniform-neither": (["--design", "uniform"],
                        "--design uniform needs --n (number of throws) and --seed (the random draw of the throws)"),
    "factorial-no-q": (["--design", "factorial"], "--design factorial needs --q (values per axis)"),
}


@pytest.mark.parametrize("flight", [[], ["--flight", "mujoco"]], ids=["ballistic", "mujoco"])
@pytest.mark.parametrize("argv, message", list(SINGLE.values()), ids=list(SINGLE))
def test_the_single_throw_names_only_the_missing_flag_before_any_throw(folder, capsys, monkeypatch, flight,
                                                                       argv, message):
    def no_throw(*a, **k):
        raise AssertionError("simulate_dataset was called: the check came after the work started")

    monkeypatch.setattr(ds, "simulate_dataset", no_throw)
    err = _refused(["--member", "single", *flight, *argv], folder, capsys)
    assert err == f"dmpmanifold dataset: error: {message}", err


MEMBERS = {
    "uniform-no-seed": (["--design", "uniform", "--n", "2"],
                        "--design uniform needs --seed (the random draw of each member's throws)"),
    "uniform-no-n": (["--design", "uniform", "--seed", "1"], "--design uniform needs --n (number of throws per member)"),
    "uniform-neither": (["--design", "uniform"],
                        "--design uniform needs --n (number of throws per member) and --seed (the random draw of "
                        "each member's throws)"),
    "factorial-no-q": (["--design", "factorial"], "--design factorial needs --q (values per axis per member)"),
}


@pytest.mark.parametrize("argv, message", list(MEMBERS.values()), ids=list(MEMBERS))
def test_the_library_names_only_the_missing_flag(folder, capsys, argv, message):
    err = _refused(argv, folder, capsys)  # the default member for an analytic flight model: all
    assert err == f"dmpmanifold dataset: error: {message}", err


def test_robot_test_needs_no_seed_and_robot_none(folder, capsys):
    # robot_test's seed has a default (12) and robot is fixed: nothing is missing
    assert main(["dataset", "--design", "robot_test", "--out", "t.csv"]) == 0
    assert main(["dataset", "--design", "robot", "--out", "r.csv"]) == 0
    assert (folder / "t.csv").is_file() and (folder / "r.csv").is_file()
