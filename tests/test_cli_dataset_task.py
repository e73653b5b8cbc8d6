"""``dmpmanifold dataset --task NAME``: another task's data set from its forward model, by the
simulator ``reproduce --task`` draws its data sets with; the throw's flags, a task file and a
task without a forward model refused in one line, exit 2."""

import json
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

from conftest import Reach1D
from dmpmanifold import __version__
from dmpmanifold.cli import main
from dmpmanifold.core import task as core_task
from dmpmanifold.core.executor import execute_table
from dmpmanifold.data.designs import uniform_design
from dmpmanifold.data.tables import CSV_MAGIC, read_table, write_table
from dmpmanifold.tasks.strike import simulate_strike_dataset

REACH = "reach-1d-test"


@pytest.fixture
def reach(monkeypatch):
    """The toy one-parameter task of conftest, registered by name for this test only."""
    monkeypatch.setitem(core_task._FACTORIES, REACH, Reach1D)
    return REACH


def _data_text(path):
    """The CSV's table, without its first (metadata) line."""
    text = path.read_text()
    assert text.startswith(CSV_MAGIC)
    return text.split("\n", 1)[1]


def test_the_strike_file_holds_the_python_simulators_table(folder, capsys):
    assert main(["dataset", "--task", "strike", "--design", "factorial", "--q", "8", "--out", "strike.csv"]) == 0
    assert capsys.readouterr().out.strip() == "wrote 64 runs of task 'strike' (factorial, q 8) to strike.csv"
    want = simulate_strike_dataset("factorial", q=8)  # the README's Python call
    assert _data_text(folder / "strike.csv") == want.to_csv(index=False)  # each float's shortest exact repr
    got, meta = read_table(folder / "strike.csv")
    pd.testing.assert_frame_equal(got, want, check_exact=True)
    assert meta == {"task": "strike", "task_options": {}, "design": "factorial", "q": 8, "n": 64, "seed": None,
                    "package_version": __version__}
    # and byte for byte what the library's writer makes of the Python call with that record
    write_table(want, folder / "python.csv", meta)
    assert (folder / "strike.csv").read_bytes() == (folder / "python.csv").read_bytes()


def test_a_uniform_strike_set_same_seed_same_bytes_and_another_seed_other_rows(folder, capsys):
    for name, seed in (("a.parquet", "3"), ("b.parquet", "3"), ("c.parquet", "4")):
        assert main(["dataset", "--task", "strike", "--design", "uniform", "--n", "20", "--seed", seed,
                     "--out", name]) == 0
    assert (folder / "a.parquet").read_bytes() == (folder / "b.parquet").read_bytes()
    got, meta = read_table(folder / "a.parquet")
    pd.testing.assert_frame_equal(got, simulate_strike_dataset("uniform", n=20, seed=3), check_exact=True)
    assert (meta["design"], meta["n"], meta["seed"], meta["q"]) == ("uniform", 20, 3, None)
    other, _ = read_table(folder / "c.parquet")
    assert not np.array_equal(got.to_numpy(), other.to_numpy())


def test_a_registered_task_is_run_by_its_forward_model(folder, reach, capsys):
    assert main(["dataset", "--task", reach, "--design", "uniform", "--n", "7", "--seed", "5", "--out",
                 "sub/reach.csv"]) == 0
    assert capsys.readouterr().out.strip() == (f"wrote 7 runs of task {REACH!r} (uniform, n 7, seed 5) to "
                                               "sub/reach.csv")
    got, meta = read_table(folder / "sub" / "reach.csv")
    task = Reach1D()
    want = execute_table(task, uniform_design(task.meta_space.low, task.meta_space.high, 7, 5), seed=5)
    pd.testing.assert_frame_equal(got, want, check_exact=True)
    assert list(got.columns) == ["goal_x_m", "d_m"]
    x = got["goal_x_m"].to_numpy()
    np.testing.assert_array_equal(got["d_m"].to_numpy(), 2.0 * x + 0.1 * x**2)  # Reach1D.forward, row by row
    assert meta["task"] == REACH and meta["design"] == "uniform" and meta["n"] == 7 and meta["seed"] == 5


def test_a_one_parameter_task_takes_q_up_to_the_row_limit_only(folder, reach, capsys):
    assert main(["dataset", "--task", reach, "--design", "factorial", "--q", "4", "--out", "r.csv"]) == 0
    got, _ = read_table(folder / "r.csv")
    np.testing.assert_allclose(got["goal_x_m"], [0.2, 0.2 + 0.8 / 3, 0.2 + 1.6 / 3, 1.0], rtol=0, atol=1e-15)
    capsys.readouterr()
    assert main(["dataset", "--task", reach, "--design", "factorial", "--q", "1000001", "--out", "big.csv"]) == 2
    assert capsys.readouterr().err.strip() == (
        "dmpmanifold dataset: error: --q must be in 2 .. 1000000 (values per axis: task 'reach-1d-test' has 1 meta "
        "parameters, q^1 runs, at most 1,000,000), got 1000001")
    assert not (folder / "big.csv").exists()


def _refused(argv, folder, capsys):
    before = sorted(folder.iterdir())
    rc = main(["dataset", *argv])
    err = capsys.readouterr().err.strip()
    assert rc == 2, err
    assert sorted(folder.iterdir()) == before, "something was written"
    assert len(err.splitlines()) == 1, err
    prefix = "dmpmanifold dataset: error: "
    assert err.startswith(prefix), err
    return err[len(prefix):]


def test_a_task_file_is_refused_saying_its_data_are_measured(folder, capsys):
    (folder / "mine.toml").write_text("name = 'mine'\n")
    err = _refused(["--task", "mine.toml", "--design", "factorial", "--q", "3", "--out", "d.csv"], folder, capsys)
    assert err == ("--task mine.toml is a task file: it has no forward model to simulate data with; its data are "
                   "measured on the robot, a table that fit, analyze and evaluate take by --data "
                   "(docs/your_own_task.md)")


class _NoForward(Reach1D):
    name = "reach-no-forward-test"
    forward = core_task.Task.forward  # the base class's: no forward model


def test_a_registered_task_without_a_forward_model_is_refused(folder, monkeypatch, capsys):
    monkeypatch.setitem(core_task._FACTORIES, _NoForward.name, _NoForward)
    assert not _NoForward().has_forward
    err = _refused(["--task", _NoForward.name, "--design", "factorial", "--q", "3", "--out", "d.csv"], folder, capsys)
    assert err.startswith(f"--task: task {_NoForward.name!r} has no forward model, so its data cannot be simulated: "
                          "they are measured on the robot (docs/your_own_task.md); available: throw, "), err
    assert "strike" in err.rsplit("available: ", 1)[1]


def test_an_unknown_task_names_the_choices(folder, capsys):
    err = _refused(["--task", "juggle", "--design", "factorial", "--q", "3", "--out", "d.csv"], folder, capsys)
    # other tests of the same process may have registered tasks of their own: the list holds them too
    assert err.startswith("--task: unknown task 'juggle'; available: throw, "), err
    assert "strike" in err.split("available: ", 1)[1].split(", "), err


THROW_ONLY = {
    "flight": (["--flight", "mujoco"], "--flight only applies"),
    "member": (["--member", "single"], "--member only applies"),
    "library": (["--library"], "--library only applies"),
    "cell-seed": (["--cell-seed", "1"], "--cell-seed only applies"),
    "scheduler": (["--scheduler", "tcp://127.0.0.1:1"], "--scheduler only applies"),
    "jobs": (["--jobs", "2"], "--jobs only applies"),
    "robot": (["--design", "robot"], "--design robot only applies"),
    "robot_test": (["--design", "robot_test"], "--design robot_test only applies"),
    "two": (["--flight", "drag", "--library", "--design", "robot"], "--flight, --library and --design robot only apply"),
}


@pytest.mark.parametrize("flags, start", list(THROW_ONLY.values()), ids=list(THROW_ONLY))
def test_a_throw_flag_with_another_task_is_refused_by_name(folder, capsys, flags, start):
    design = [] if "--design" in flags else ["--design", "factorial", "--q", "3"]
    err = _refused(["--task", "strike", *design, *flags, "--out", "d.csv"], folder, capsys)
    assert err == (f"{start} to the throw, not to --task strike (its data take --design factorial --q Q, or "
                   "--design uniform --n N --seed S)")


BAD_SIZE = {
    "q-1": (["--design", "factorial", "--q", "1"],
            "--q must be in 2 .. 1000 (values per axis: task 'strike' has 2 meta parameters, q^2 runs, at most "
            "1,000,000), got 1"),
    "q-too-big": (["--design", "factorial", "--q", "1001"],
                  "--q must be in 2 .. 1000 (values per axis: task 'strike' has 2 meta parameters, q^2 runs, at most "
                  "1,000,000), got 1001"),
    "no-q": (["--design", "factorial"], "--design factorial needs --q (values per axis)"),
    "no-n": (["--design", "uniform", "--seed", "1"], "--design uniform needs --n (number of runs)"),
    "no-seed": (["--design", "uniform", "--n", "5"], "--design uniform needs --seed (the random draw of the runs)"),
    "n-0": (["--design", "uniform", "--n", "0", "--seed", "1"], "--n must be in 1 .. 1000000 (number of runs), got 0"),
    "seed-negative": (["--design", "uniform", "--n", "5", "--seed", "-1"], "--seed must be a non-negative integer, got -1"),
    "seed-unused": (["--design", "factorial", "--q", "3", "--seed", "2"],
                    "--design factorial does not use --seed: it takes --q"),
    "n-unused": (["--design", "factorial", "--q", "3", "--n", "9"], "--design factorial does not use --n: it takes --q"),
}


@pytest.mark.parametrize("argv, message", list(BAD_SIZE.values()), ids=list(BAD_SIZE))
def test_a_bad_or_missing_size_is_refused_by_its_flag_before_any_run(folder, capsys, monkeypatch, argv, message):
    import dmpmanifold.tasks.strike as strike

    def no_run(*a, **k):
        raise AssertionError("the simulator ran: the check came after the work started")

    monkeypatch.setattr(strike, "simulate_strike_dataset", no_run)
    assert _refused(["--task", "strike", *argv, "--out", "d.csv"], folder, capsys) == message


def test_task_throw_is_the_throws_data_set(folder, capsys):
    """``--task throw`` is the throw, as everywhere else ``--task`` takes it: the same file as without it."""
    for name, task in (("with.csv", ["--task", "throw"]), ("without.csv", [])):
        assert main(["dataset", *task, "--design", "factorial", "--q", "2", "--out", name]) == 0
    assert (folder / "with.csv").read_bytes() == (folder / "without.csv").read_bytes()
    _, meta = read_table(folder / "with.csv")
    assert meta["flight"] == "ballistic"


def test_as_a_user_runs_it(folder):
    """``python -m dmpmanifold dataset --task strike`` in a fresh process: the file, the line, exit 0;
    a throw flag: exit 2, one line, nothing written."""
    base = [sys.executable, "-m", "dmpmanifold", "dataset", "--task", "strike"]
    run = subprocess.run([*base, "--design", "uniform", "--n", "12", "--seed", "1", "--out", "s.csv"], cwd=folder,
                         capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    assert run.stdout.strip() == "wrote 12 runs of task 'strike' (uniform, n 12, seed 1) to s.csv"
    got, meta = read_table(folder / "s.csv")
    pd.testing.assert_frame_equal(got, simulate_strike_dataset("uniform", n=12, seed=1), check_exact=True)
    assert json.loads((folder / "s.csv").read_text().splitlines()[0][len(CSV_MAGIC):]) == meta
    bad = subprocess.run([*base, "--design", "factorial", "--q", "3", "--flight", "drag", "--out", "t.csv"],
                         cwd=folder, capture_output=True, text=True, timeout=120)
    assert bad.returncode == 2 and bad.stdout == ""
    assert bad.stderr.strip().splitlines() == [
        "dmpmanifold dataset: error: --flight only applies to the throw, not to --task strike (its data take "
        "--design factorial --q Q, or --design uniform --n N --seed S)"]
    assert not (folder / "t.csv").exists()
