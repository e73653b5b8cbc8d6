"""Why an executor's runs have no outcome: ``execute_table`` counts them by reason class
(``df.attrs["failures"]``) and ``dataset --task NAME --executor NAME`` says so in its output
line and in the file's ``failed_reasons``, as ``dataset --flight cell`` does for the throw. The
strike's MuJoCo cell gave ``StrikeRun.reason`` away: the data set said only "N failed run(s)
dropped". Executors that give no reasons (only ``execute``) still work."""

import numpy as np
import pytest

from conftest import Reach1D
from dmpmanifold.cli import main
from dmpmanifold.core import task as core_task
from dmpmanifold.core.executor import NO_REASON, Executor, ForwardExecutor, execute_table
from dmpmanifold.data.tables import read_table
from dmpmanifold.errors import ValidationError


class _Stalls(ForwardExecutor):
    """The forward model, but a reach beyond 0.65 m stalls, and says where."""

    name = "stalls_test"

    def execute_with_reasons(self, task, meta_si, *, seed=0):
        out = super().execute(task, meta_si, seed=seed).copy()
        far = meta_si[:, 0] > 0.65
        out[far] = np.nan
        return out, [f"the arm stalled: at x = {x:.2f} m" if f else "" for x, f in zip(meta_si[:, 0], far)]


class _Silent(Executor):
    """An executor of the old protocol: ``execute`` only, NaN rows without a word."""

    name = "silent_test"

    def execute(self, task, meta_si, *, seed=0):
        out = 2.0 * meta_si[:, :1]
        out[meta_si[:, 0] > 0.65] = np.nan
        return out


class _BadReasons(ForwardExecutor):
    name = "bad_reasons_test"

    def __init__(self, reasons, fail=np.inf):
        self.reasons, self.fail = reasons, fail

    def execute_with_reasons(self, task, meta_si, *, seed=0):
        out = super().execute(task, meta_si, seed=seed).copy()
        out[meta_si[:, 0] > self.fail] = np.nan
        return out, self.reasons


# the task class's module: the CLI finds the task's executors here, as in a task package
EXECUTORS = {"stalls": _Stalls, "silent": _Silent}


class ReachWithReasons(Reach1D):
    name = "reach-reasons-test"


@pytest.fixture
def reach(monkeypatch):
    monkeypatch.setitem(core_task._FACTORIES, ReachWithReasons.name, ReachWithReasons)
    return ReachWithReasons.name


def test_execute_table_counts_failed_runs_by_reason_class():
    task = Reach1D()
    df = execute_table(task, [[0.3], [0.7], [0.5], [0.9]], _Stalls())
    assert df["goal_x_m"].tolist() == [0.3, 0.5]
    assert df.attrs["n_failed"] == 2
    assert df.attrs["failures"] == {"the arm stalled": {
        "count": 2, "first_run": 1, "first_goal_x_m": 0.7, "first_reason": "the arm stalled: at x = 0.70 m"}}
    # kept rows too: the same record
    full = execute_table(task, [[0.3], [0.7], [0.5], [0.9]], _Stalls(), drop_failed=False)
    assert len(full) == 4 and full.attrs["failures"] == df.attrs["failures"]


def test_an_executor_without_reasons_still_runs_and_its_failures_are_counted_as_before():
    task = Reach1D()
    df = execute_table(task, [[0.3], [0.7]], _Silent())
    assert df["d_m"].tolist() == [0.6]
    assert df.attrs == {"n_failed": 1, "executor": "silent_test"}


def test_reasons_as_a_tuple_or_an_array_of_text_are_taken():
    for reasons in (("", "far"), np.array(["", "far"])):
        df = execute_table(Reach1D(), [[0.3], [0.7]], _BadReasons(reasons, fail=0.65))
        assert df.attrs["failures"] == {"far": {"count": 1, "first_run": 1, "first_goal_x_m": 0.7,
                                                "first_reason": "far"}}
        assert type(df.attrs["failures"]["far"]["first_reason"]) is str


def test_a_failed_run_with_an_empty_reason_has_no_reason_given():
    df = execute_table(Reach1D(), [[0.3], [0.7]], _BadReasons(["", ""], fail=0.65))
    assert df.attrs["failures"] == {NO_REASON: {"count": 1, "first_run": 1, "first_goal_x_m": 0.7,
                                                "first_reason": ""}}


@pytest.mark.parametrize("reasons, got", [(["", ""], "2 item(s)"), ("ok", "str"), ([1, 2, 3], "a int for run 0"), (["", None, ""], "a NoneType for run 1"), (5, "int")])
def test_reasons_that_are_not_one_string_per_run_are_refused(reasons, got):
    with pytest.raises(ValidationError) as err:
        execute_table(Reach1D(), [[0.3], [0.4], [0.5]], _BadReasons(reasons))
    assert str(err.value) == (f"executor 'bad_reasons_test': reasons must be None or one string per run (3), "
                              f"got {got}")


@pytest.mark.parametrize("suffix", [".csv", ".parquet"])
def test_dataset_of_a_task_names_why_its_runs_failed(tmp_path, reach, capsys, suffix):
    pytest.importorskip("pyarrow")
    out = tmp_path / f"r{suffix}"
    assert main(["dataset", "--task", reach, "--design", "factorial", "--q", "5", "--executor", "stalls",
                 "--out", str(out)]) == 0, capsys.readouterr().err
    lines = capsys.readouterr().out.splitlines()
    # goal_x_m 0.2, 0.4, 0.6, 0.8, 1.0: the last two stall
    assert lines == [
        f"wrote 3 runs of task {reach!r} (factorial, q 5, executor stalls, 2 failed run(s) dropped: 2 the arm "
        f"stalled) to {out}",
        "  the arm stalled: 2 run(s); the first, run 3 of the design (goal_x_m = 0.8): the arm stalled: at x = 0.80 m",
    ]
    df, meta = read_table(out)
    assert len(df) == 3 and meta["n_failed"] == 2 and meta["failed_reasons"] == {"the arm stalled": 2}


def test_dataset_of_an_executor_without_reasons_counts_them_as_before(tmp_path, reach, capsys):
    out = tmp_path / "s.csv"
    assert main(["dataset", "--task", reach, "--design", "factorial", "--q", "5", "--executor", "silent",
                 "--out", str(out)]) == 0, capsys.readouterr().err
    assert capsys.readouterr().out.splitlines() == [
        f"wrote 3 runs of task {reach!r} (factorial, q 5, executor silent, 2 failed run(s) dropped) to {out}"]
    meta = read_table(out)[1]
    assert meta["n_failed"] == 2 and "failed_reasons" not in meta


# ----------------------------------------------------------------------- the strike's MuJoCo cell
mujoco = pytest.importorskip("mujoco")


def test_the_strike_cell_gives_each_failed_strike_its_reason():
    from dmpmanifold.tasks.strike import MujocoStrikeCell, StrikeTask

    task = StrikeTask()
    cell = MujocoStrikeCell()
    meta = np.array([[0.8, 10.0], [0.2, 0.0]])  # tau 0.2 s: beyond the HP6's joint speeds
    out, reasons = cell.execute_with_reasons(task, task.meta_space.to_si(meta))
    assert np.all(np.isfinite(out[0])) and np.all(np.isnan(out[1]))
    assert reasons[0] == "" and reasons[1].startswith("HP6: joint ")
    df = execute_table(task, meta, cell)
    f = df.attrs["failures"]
    assert list(f) == ["the arm cannot follow the strike"]
    assert f["the arm cannot follow the strike"]["count"] == 1
    assert f["the arm cannot follow the strike"]["first_reason"] == reasons[1]
    assert (f["the arm cannot follow the strike"]["first_tau_s"], f["the arm cannot follow the strike"]["first_psi_deg"]) == (0.2, 0.0)


@pytest.mark.parametrize("reason, cls", [
    ("HP6: IK failed at 3 of 100 samples (first at t=0.1 s)", "the arm cannot follow the strike"),
    ("the puck tipped over (axis 41 deg from vertical)", "the puck tipped over"),
    ("the puck did not come to rest within 4 s", "the puck did not come to rest"),
    ("the puck left the table", "the puck left the table"),
    ("the striker never touched the puck", "the striker never touched the puck"),
    ("the simulation diverged", "the simulation diverged"),
    ("", NO_REASON),
])
def test_the_strike_cells_reason_classes_hold_no_run_numbers(reason, cls):
    from dmpmanifold.tasks.strike import MujocoStrikeCell

    assert MujocoStrikeCell().reason_class(reason) == cls


def test_dataset_task_strike_executor_cell_says_why(tmp_path, capsys, monkeypatch):
    import dmpmanifold.tasks.strike as strike
    from dmpmanifold.tasks.strike import MujocoStrikeCell

    # motion time + 0.1 s is too short for the puck to come to rest: real engine failures
    monkeypatch.setitem(strike.EXECUTORS, "cell", lambda: MujocoStrikeCell(max_time_s=0.01))
    out = tmp_path / "cell.csv"
    assert main(["dataset", "--task", "strike", "--design", "factorial", "--q", "2", "--executor", "cell",
                 "--out", str(out)]) == 0, capsys.readouterr().err
    lines = capsys.readouterr().out.splitlines()
    df, meta = read_table(out)
    n_failed = meta["n_failed"]
    assert n_failed >= 1 and len(df) + n_failed == 4
    assert meta["failed_reasons"] == {"the puck did not come to rest": n_failed}
    assert f"{n_failed} failed run(s) dropped: {n_failed} the puck did not come to rest)" in lines[0]
    assert lines[1].startswith(f"  the puck did not come to rest: {n_failed} run(s); the first, run ")
    assert "(tau_s = 0.5, psi_deg = -30): the puck did not come to rest within " in lines[1]
