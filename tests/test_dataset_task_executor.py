"""``dataset --task NAME --executor NAME``: what runs a task's data, chosen by a name the task's
package declares (``EXECUTORS``, found beside the task's class: the CLI names no task's
executor); ``forward``, the forward model, is the default; a name the task lacks is refused
with the names it has."""

import numpy as np
import pandas as pd
import pytest

import dmpmanifold.cli as cli
from conftest import Reach1D
from dmpmanifold.cli import main
from dmpmanifold.core import task as core_task
from dmpmanifold.core.executor import ForwardExecutor, execute_table
from dmpmanifold.data.designs import factorial_design
from dmpmanifold.data.tables import read_table, write_table
from dmpmanifold.tasks.strike import MujocoStrikeCell, simulate_strike_dataset


class _Offset(ForwardExecutor):
    """The forward model 1 cm long: an executor whose rows tell it ran them."""

    name = "offset_test"

    def execute(self, task, meta_si, *, seed=0):
        return super().execute(task, meta_si, seed=seed) + 0.01


# this module is the task class's module: the CLI finds its executors here, as in a task package
EXECUTORS = {"offset": _Offset}


class ReachWithExecutors(Reach1D):
    name = "reach-executors-test"


@pytest.fixture
def reach(monkeypatch):
    monkeypatch.setitem(core_task._FACTORIES, ReachWithExecutors.name, ReachWithExecutors)
    monkeypatch.setitem(core_task._FACTORIES, "reach-1d-test", Reach1D)
    return ReachWithExecutors.name


def test_the_strikes_mujoco_cell_by_name_is_the_python_calls_table(folder, capsys):
    argv = ["dataset", "--task", "strike", "--design", "factorial", "--q", "2", "--executor", "cell"]
    assert main([*argv, "--out", "cell.csv"]) == 0, capsys.readouterr().err
    assert capsys.readouterr().out.strip() == "wrote 4 runs of task 'strike' (factorial, q 2, executor cell) to cell.csv"
    want = simulate_strike_dataset("factorial", q=2, executor=MujocoStrikeCell())  # docs/strike_task.md
    got, meta = read_table(folder / "cell.csv")
    pd.testing.assert_frame_equal(got, want, check_exact=True, check_dtype=False)
    assert meta["executor"] == "cell" and meta["n"] == 4 and "n_failed" not in meta
    write_table(want, folder / "python.csv", meta)
    assert (folder / "cell.csv").read_bytes() == (folder / "python.csv").read_bytes()
    # the engine's numbers, not the analytic model's: its puck rests 1-6 % short (docs/strike_task.md)
    forward = simulate_strike_dataset("factorial", q=2)
    # execute_table's meta comes back from SI (psi through radians): equal to round-off only
    np.testing.assert_allclose(got[["tau_s", "psi_deg"]].to_numpy(), forward[["tau_s", "psi_deg"]].to_numpy(),
                               rtol=0, atol=1e-12)
    ratio = got["d_m"].to_numpy() / forward["d_m"].to_numpy()
    assert np.all((ratio > 0.9) & (ratio < 1.0)), ratio


def test_forward_is_the_default_and_the_same_file(folder, capsys):
    base = ["dataset", "--task", "strike", "--design", "uniform", "--n", "6", "--seed", "2"]
    assert main([*base, "--out", "a.csv"]) == 0
    assert main([*base, "--executor", "forward", "--out", "b.csv"]) == 0
    assert (folder / "a.csv").read_bytes() == (folder / "b.csv").read_bytes()
    assert "executor" not in read_table(folder / "a.csv")[1]


def test_a_registered_tasks_own_executors_are_found_through_its_module(folder, reach, capsys):
    assert main(["dataset", "--task", reach, "--design", "factorial", "--q", "3", "--executor", "offset",
                 "--out", "r.csv"]) == 0, capsys.readouterr().err
    got, meta = read_table(folder / "r.csv")
    task = ReachWithExecutors()
    want = execute_table(task, factorial_design(task.meta_space.low, task.meta_space.high, 3), _Offset())
    pd.testing.assert_frame_equal(got, want, check_exact=True)
    x = got["goal_x_m"].to_numpy()
    np.testing.assert_allclose(got["d_m"], 2.0 * x + 0.1 * x**2 + 0.01, rtol=0, atol=1e-12)
    assert meta["executor"] == "offset"


def _refused(argv, folder, capsys):
    before = sorted(folder.iterdir())
    assert main(["dataset", *argv, "--out", "d.csv"]) == 2
    err = capsys.readouterr().err.strip()
    assert sorted(folder.iterdir()) == before, "something was written"
    assert len(err.splitlines()) == 1, err
    return err.removeprefix("dmpmanifold dataset: error: ")


def test_a_name_the_task_lacks_is_refused_with_the_names_it_has(folder, reach, capsys, monkeypatch):
    def no_run(*a, **k):
        raise AssertionError("a strike ran: the check came after the work started")

    monkeypatch.setattr(MujocoStrikeCell, "strike", no_run)
    design = ["--design", "factorial", "--q", "2"]
    assert _refused(["--task", "strike", *design, "--executor", "robot"], folder, capsys) == (
        "--executor robot: task 'strike' has no executor of that name; it has: forward (its forward model, the "
        "default), cell")
    assert _refused(["--task", reach, *design, "--executor", "cell"], folder, capsys) == (
        f"--executor cell: task {reach!r} has no executor of that name; it has: forward (its forward model, the "
        "default), offset")
    # a task whose package declares none has its forward model only
    assert _refused(["--task", "reach-1d-test", *design, "--executor", "cell"], folder, capsys) == (
        "--executor cell: task 'reach-1d-test' has no executor of that name; it has: forward (its forward model, the "
        "default)")


@pytest.mark.parametrize("task", [[], ["--task", "throw"]], ids=["no-task", "task-throw"])
def test_the_throw_refuses_executor_for_its_flight(folder, capsys, task):
    err = _refused([*task, "--design", "factorial", "--q", "2", "--executor", "cell"], folder, capsys)
    assert err == ("--executor cell chooses what runs a --task NAME's data; the throw's is --flight (ballistic, "
                   "attenuated, drag, attenuated_drag, mujoco, cell)")


def test_ctrl_c_during_the_cells_strikes_is_one_line_and_writes_nothing(folder, capsys, monkeypatch):
    real = MujocoStrikeCell.strike
    calls = []

    def second_interrupted(self, *a, **k):
        calls.append(1)
        if len(calls) == 2:
            raise KeyboardInterrupt  # Ctrl-C while the second strike runs
        return real(self, *a, **k)

    monkeypatch.setattr(MujocoStrikeCell, "strike", second_interrupted)
    # in-process the CLI's worker kill would take this test process's pool (tests/test_interrupt.py)
    monkeypatch.setattr(cli, "_kill_workers", lambda: None)
    before = sorted(folder.iterdir())
    rc = main(["dataset", "--task", "strike", "--design", "factorial", "--q", "2", "--executor", "cell",
               "--out", "cell.csv"])
    captured = capsys.readouterr()
    assert rc == 130
    assert captured.err.strip() == "dmpmanifold dataset: interrupted"
    assert captured.out == ""
    assert len(calls) == 2
    assert sorted(folder.iterdir()) == before
