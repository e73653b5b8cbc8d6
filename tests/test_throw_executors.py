"""The throw's executors: flight models, the MuJoCo cell and a user's own, given to the code that needs throws."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pandas.testing as pdt
import pytest

from dmpmanifold.core.executor import Executor, ForwardExecutor, execute_table
from dmpmanifold.core.spaces import ParameterSpace
from dmpmanifold.core.task import Task
from dmpmanifold.errors import OutOfRangeError, ValidationError
from dmpmanifold.tasks.throw.dataset import simulate_dataset
from dmpmanifold.tasks.throw.executors import (
    EXECUTOR_NAMES,
    FlightExecutor,
    MujocoThrowCell,
    ThrowExecutor,
    executor_for,
)
from dmpmanifold.tasks.throw.flight import FLIGHT_MODELS
from dmpmanifold.tasks.throw.results import ThrowResult
from dmpmanifold.tasks.throw.simulate import simulate_throws
from dmpmanifold.tasks.throw.throw import default_task

THROW_PKG = Path(__file__).resolve().parent.parent / "src" / "dmpmanifold" / "tasks" / "throw"

# three endpoints inside the box: (R [m], beta [rad], h [m]) each (3,)
META = (np.array([0.55, 0.6, 0.68]), np.deg2rad([-30.0, 0.0, 20.0]), np.array([0.5, 0.9, 1.3]))


class OffsetBallistic(FlightExecutor):
    """A user's executor: ballistic flight, every ball landing 5 cm farther out."""

    OFFSET_M = 0.05

    def __init__(self) -> None:
        super().__init__("ballistic")
        self.name = "ballistic+5cm"

    def throw_batch(self, R, beta, h, *, task, enforce_box=True, seed=None):
        res = super().throw_batch(R, beta, h, task=task, enforce_box=enforce_box, seed=seed)
        return ThrowResult(**{**res.__dict__, "r": res.r + self.OFFSET_M, "flight": self.name})


class LosesPositiveAzimuths(FlightExecutor):
    """A user's executor whose throws to beta > 0 never land (a robot that faults there)."""

    def __init__(self) -> None:
        super().__init__("ballistic")
        self.name = "faulty"

    def throw_batch(self, R, beta, h, *, task, enforce_box=True, seed=None):
        res = super().throw_batch(R, beta, h, task=task, enforce_box=enforce_box, seed=seed)
        lost = beta > 1e-12  # (n,)
        r, alpha = res.r.copy(), res.alpha.copy()
        r[lost] = np.nan
        alpha[lost] = np.nan
        return ThrowResult(**{**res.__dict__, "r": r, "alpha": alpha, "flight": self.name})


class ShuffledThrow(Task):
    """A generic task over the throw's parameters, declared in another column order."""

    name = "shuffled-throw"

    def __init__(self) -> None:
        self.meta_space = ParameterSpace({"h_m": (0.4, 1.4), "R_m": (0.5, 0.7), "beta_deg": (-45.0, 45.0)})
        self.task_space = ParameterSpace({"alpha_deg": (-90.0, 90.0), "r_m": (0.0, 5.0)})

    def landmarks(self, meta_si):
        return np.zeros(3), np.ones(3)


class NotAThrow(ShuffledThrow):
    name = "not-a-throw"

    def __init__(self) -> None:
        self.meta_space = ParameterSpace({"tau_s": (0.5, 1.0), "psi_deg": (-10.0, 10.0)})
        self.task_space = ParameterSpace({"d_m": (0.0, 1.0), "phi_deg": (-10.0, 10.0)})


# ----------------------------------------------------------------------------- flight models


@pytest.mark.parametrize("flight", FLIGHT_MODELS)
def test_flight_executor_gives_the_table_of_its_flight_name(flight):
    by_name, meta_name = simulate_dataset("factorial", flight, q=3)
    by_exec, meta_exec = simulate_dataset("factorial", q=3, executor=FlightExecutor(flight))
    pdt.assert_frame_equal(by_name, by_exec, check_exact=True)
    assert meta_name == meta_exec and meta_exec["flight"] == flight
    assert by_exec.attrs["n_failed"] == 0 and len(by_exec) == 27


@pytest.mark.parametrize("flight", FLIGHT_MODELS)
def test_flight_executor_is_what_simulate_throws_does_for_the_name(flight):
    a = simulate_throws(*META, flight=flight)
    b = FlightExecutor(flight).throws(*META)
    c = simulate_throws(*META, executor=executor_for(flight))
    for res in (b, c):
        assert res.flight == flight
        pdt.assert_frame_equal(a.to_frame(), res.to_frame(), check_exact=True)


def test_flight_executors_differ_from_each_other():
    # the names are not all mapped to one model: attenuated throws farther, drag shorter
    r = {f: FlightExecutor(f).throws(*META).r for f in FLIGHT_MODELS}
    assert np.all(r["attenuated"] > r["ballistic"] + 0.05)
    assert np.all(r["drag"] < r["ballistic"]) and np.all(r["ballistic"] - r["drag"] < 0.01)


# ----------------------------------------------------------------------------- the generic Executor


def test_execute_is_the_landing_of_simulate_throws():
    ex = FlightExecutor("drag")
    assert isinstance(ex, Executor) and isinstance(ex, ThrowExecutor)
    out = ex.execute(default_task(), np.column_stack(META))  # (3, 2) SI
    res = simulate_throws(*META, flight="drag")
    np.testing.assert_array_equal(out, np.column_stack([res.r, res.alpha]))


def test_execute_matches_columns_of_a_generic_task_by_name():
    task = ShuffledThrow()
    R, beta, h = META
    out = FlightExecutor("ballistic").execute(task, np.column_stack([h, R, beta]))  # (3, 2): alpha, r
    res = simulate_throws(R, beta, h)
    np.testing.assert_array_equal(out, np.column_stack([res.alpha, res.r]))


def test_execute_table_of_throw_task_equals_its_forward_model():
    ThrowTask = pytest.importorskip("dmpmanifold.tasks.throw.task").ThrowTask
    meta = pd.DataFrame({"R_m": META[0], "beta_deg": np.rad2deg(META[1]), "h_m": META[2]})
    for flight in ("ballistic", "drag"):
        task = ThrowTask(flight)
        thrown = execute_table(task, meta, FlightExecutor(flight))
        forward = execute_table(task, meta, ForwardExecutor())
        assert thrown.attrs["executor"] == flight and forward.attrs["executor"] == "forward"
        pdt.assert_frame_equal(thrown, forward, check_exact=True)
        assert thrown.attrs["n_failed"] == 0


def test_execute_refuses_a_task_that_is_not_a_throw():
    with pytest.raises(ValidationError, match=r"not-a-throw.*R_m.*r_m"):
        FlightExecutor().execute(NotAThrow(), np.zeros((1, 2)))
    with pytest.raises(ValidationError, match=r"Task or a ThrowingTask"):
        FlightExecutor().execute("throw", np.zeros((1, 3)))
    with pytest.raises(ValidationError, match=r"shape \(n, 3\)"):
        FlightExecutor().execute(default_task(), np.zeros((2, 2)))


def test_execute_holds_throws_to_the_box():
    with pytest.raises(OutOfRangeError, match="R_m"):
        FlightExecutor().execute(default_task(), [[0.9, 0.0, 0.9]])


# ----------------------------------------------------------------------------- names and bad input


def test_executor_for_maps_every_name():
    for flight in FLIGHT_MODELS:
        ex = executor_for(flight, n_jobs=4)  # the vectorised models have no use for workers
        assert type(ex) is FlightExecutor and ex.name == flight
    cell = executor_for("mujoco", n_jobs=2, release_jitter_s=0.001, seed=3)
    assert type(cell) is MujocoThrowCell and cell.name == "mujoco"
    assert (cell.n_jobs, cell.release_jitter_s, cell.seed) == (2, 0.001, 3)
    assert set(EXECUTOR_NAMES) == {*FLIGHT_MODELS, "mujoco", "cell"}


def test_executor_for_refuses_an_unknown_name_listing_the_choices():
    with pytest.raises(ValidationError) as err:
        executor_for("nonsense")
    msg = str(err.value)
    assert "'nonsense'" in msg and all(name in msg for name in EXECUTOR_NAMES)
    with pytest.raises(ValidationError, match="flight must be one of"):
        executor_for(None)
    with pytest.raises(ValidationError, match="flight must be one of"):
        FlightExecutor("mujoco")  # the engine is not a flight model


def test_executor_options_are_checked_when_made():
    with pytest.raises(ValidationError, match="takes no options"):
        executor_for("drag", release="peak_speed")
    with pytest.raises(ValidationError, match="n_jobs"):
        MujocoThrowCell(n_jobs=0)
    with pytest.raises(ValidationError, match="release must be one of"):
        MujocoThrowCell(release="late")
    with pytest.raises(ValidationError, match="release_jitter_s"):
        MujocoThrowCell(release_jitter_s=-1.0)
    with pytest.raises(ValidationError, match="unknown engine option"):
        MujocoThrowCell(render=True)
    # n_jobs and seed are stored as int() after their checks: no float or bool may reach the cast
    for make in (MujocoThrowCell, lambda **kw: executor_for("cell", **kw)):
        for value in (1.5, True):
            with pytest.raises(ValidationError, match=f"n_jobs must be a non-zero integer, got {value}"):
                make(n_jobs=value)
            with pytest.raises(ValidationError, match=f"seed must be a non-negative integer, got {value}"):
                make(seed=value)
    # a negative seed is refused when the executor is made, not at its first throw in NumPy's words
    for make in (lambda: MujocoThrowCell(seed=-1), lambda: executor_for("cell", seed=-1)):
        with pytest.raises(ValidationError, match="seed must be a non-negative integer, got -1"):
            make()


@pytest.mark.parametrize("options, message", [
    (dict(gains=[1.0] * 6), "gains must be a ServoGains, got list"),
    (dict(gains=0), "gains must be a ServoGains, got int"),
    (dict(contact="soft"), "contact must be a BallContact, got str"),
    (dict(contact="soft", timestep_s=0.002), "contact must be a BallContact, got str"),
    (dict(timestep_s=0.004), "contact.solref time constant must be >= 2 timestep_s = 0.008 s"),
], ids=["gains-list", "gains-falsy", "contact-str", "contact-str-timestep", "timestep-vs-default-contact"])
def test_mujoco_cell_checks_gains_and_contact_when_made(options, message):
    # they were checked only when the first throw built the engine model (a list of gains failed
    # there as "unhashable type: 'list'", after the workers had started; 0 ran as the default gains)
    from dmpmanifold.tasks.throw.engine.mjcf import DEFAULT_GAINS, BallContact

    with pytest.raises(ValidationError) as exc:
        MujocoThrowCell(**options)
    assert str(exc.value) == message
    # valid ones are kept as given (the engine gets them as before; repr shows them)
    soft = BallContact(solref=(0.01, 2.0))
    cell = MujocoThrowCell(gains=DEFAULT_GAINS, contact=soft, timestep_s=0.004)
    assert cell.engine_options == {"gains": DEFAULT_GAINS, "contact": soft, "timestep_s": 0.004}
    assert cell.engine_options["contact"] is soft


def test_a_data_set_records_what_else_made_its_throws():
    # the cell's noise seed goes into the file beside the design's seed; a flight model adds nothing
    from dmpmanifold.tasks.throw.executors import RobotCellExecutor

    assert FlightExecutor("drag").dataset_metadata() == {} and MujocoThrowCell().dataset_metadata() == {}
    assert RobotCellExecutor(seed=5).dataset_metadata() == {"cell_seed": 5}
    # the engine draws only a release-time jitter, and records its seed only then
    assert MujocoThrowCell(seed=3).dataset_metadata() == {}
    assert MujocoThrowCell(release_jitter_s=0.002, seed=3).dataset_metadata() == {"release_jitter_s": 0.002,
                                                                                 "jitter_seed": 3}
    assert executor_for("cell").dataset_metadata() == {"cell_seed": 0}  # the default seed, recorded too
    _, meta = simulate_dataset("factorial", "drag", q=2)
    assert set(meta) == {"flight", "design", "q", "n", "seed", "package_version", "task"}

    class Recorded(OffsetBallistic):
        def dataset_metadata(self):
            return {"offset_m": 0.05}

    _, meta = simulate_dataset("factorial", q=2, executor=Recorded())
    assert meta["offset_m"] == 0.05 and meta["flight"] == "ballistic+5cm"


@pytest.mark.parametrize("record", [{"seed": 3}, {"flight": "mine"}, ["cell_seed", 1]], ids=["seed", "flight", "list"])
def test_an_executor_record_that_would_overwrite_the_data_sets_is_refused_before_throwing(record):
    thrown = []

    class Clashing(OffsetBallistic):
        def throw_batch(self, *args, **kwargs):
            thrown.append(1)
            return super().throw_batch(*args, **kwargs)

        def dataset_metadata(self):
            return record

    with pytest.raises(ValidationError) as exc:
        simulate_dataset("factorial", q=2, executor=Clashing())
    assert str(exc.value) == ("Clashing.dataset_metadata() must return a dict whose keys are not the data set's own "
                              "(flight, design, q, n, seed, package_version, task, n_failed, failed_reasons), "
                              "got " + repr(record))
    assert not thrown


def test_flight_name_and_executor_together_are_refused_unless_they_agree():
    with pytest.raises(ValidationError, match="not both"):
        simulate_dataset("factorial", "drag", q=3, executor=FlightExecutor("ballistic"))
    with pytest.raises(ValidationError, match="n_jobs"):
        simulate_dataset("factorial", q=3, n_jobs=2, executor=FlightExecutor("ballistic"))
    with pytest.raises(ValidationError, match="executor must be a ThrowExecutor"):
        simulate_throws(*META, executor="drag")
    with pytest.raises(ValidationError, match="task must be a ThrowingTask"):
        simulate_dataset("factorial", q=3, task="default")
    same, _ = simulate_dataset("factorial", "drag", q=3, executor=FlightExecutor("drag"))
    assert len(same) == 27


# ----------------------------------------------------------------------------- a user's executor


def test_user_executor_is_used_and_named_in_the_metadata():
    base, _ = simulate_dataset("factorial", "ballistic", q=3)
    df, meta = simulate_dataset("factorial", q=3, executor=OffsetBallistic())
    assert meta["flight"] == "ballistic+5cm" and df.attrs["executor"] == "ballistic+5cm"
    np.testing.assert_allclose(df["r_m"], base["r_m"] + OffsetBallistic.OFFSET_M, rtol=0, atol=1e-15)
    pdt.assert_frame_equal(df.drop(columns="r_m"), base.drop(columns="r_m"), check_exact=True)
    res = simulate_throws(*META, executor=OffsetBallistic())
    assert res.flight == "ballistic+5cm"


def test_user_executor_runs_a_throw_task_table():
    ThrowTask = pytest.importorskip("dmpmanifold.tasks.throw.task").ThrowTask
    meta = pd.DataFrame({"R_m": META[0], "beta_deg": np.rad2deg(META[1]), "h_m": META[2]})
    base = execute_table(ThrowTask(), meta)
    df = execute_table(ThrowTask(), meta, OffsetBallistic())
    np.testing.assert_allclose(df["r_m"], base["r_m"] + 0.05, rtol=0, atol=1e-12)
    assert df.attrs["executor"] == "ballistic+5cm"


def test_failed_throws_come_back_as_nan_and_are_counted():
    ex = LosesPositiveAzimuths()
    out = ex.execute(default_task(), np.column_stack(META))  # (3, 2); META's third throw is at +20 deg
    assert np.all(np.isfinite(out[:2])) and np.all(np.isnan(out[2]))

    df, meta = simulate_dataset("factorial", q=3, executor=ex)  # beta in {-45, 0, 45} deg: 9 of 27 lost
    assert len(df) == 18 and meta["n"] == 18 and meta["n_failed"] == 9 and df.attrs["n_failed"] == 9
    assert np.all(df["beta_deg"] <= 0) and np.all(np.isfinite(df[["r_m", "alpha_deg"]].to_numpy()))

    table = pd.DataFrame({"R_m": META[0], "beta_deg": np.rad2deg(META[1]), "h_m": META[2]})
    kept = execute_table(ShuffledThrow(), table, ex)
    allrows = execute_table(ShuffledThrow(), table, ex, drop_failed=False)
    assert len(kept) == 2 and kept.attrs["n_failed"] == 1
    assert allrows[["r_m", "alpha_deg"]].iloc[2].isna().all() and allrows.attrs["n_failed"] == 1


def test_complete_data_sets_have_no_failure_key():
    # the metadata of a data set without failures is what it always was
    _, meta = simulate_dataset("uniform", "drag", n=5, seed=1)
    assert "n_failed" not in meta and meta["n"] == 5


# ----------------------------------------------------------------------------- the engine cell


def test_mujoco_cell_is_simulate_throws_mujoco():
    pytest.importorskip("mujoco")
    R, beta, h = (a[:2] for a in META)
    cell = MujocoThrowCell()
    by_name = simulate_throws(R, beta, h, flight="mujoco")
    by_cell = cell.throws(R, beta, h)
    assert by_cell.flight == "mujoco"
    pdt.assert_frame_equal(by_name.to_frame(), by_cell.to_frame(), check_exact=True)
    out = cell.execute(default_task(), np.column_stack([R, beta, h]))
    np.testing.assert_array_equal(out, np.column_stack([by_cell.r, by_cell.alpha]))


# ----------------------------------------------------------------------------- layering


def _string_constants(path: Path) -> set[str]:
    return {n.value for n in ast.walk(ast.parse(path.read_text(encoding="utf-8")))
            if isinstance(n, ast.Constant) and isinstance(n.value, str)}


def test_callers_know_no_executor_by_name():
    for name in ("simulate.py", "dataset.py"):
        path = THROW_PKG / name
        assert "mujoco" not in _string_constants(path), name
        assert "ENGINE_FLIGHT" not in path.read_text(encoding="utf-8"), name


def _imported_modules(path: Path) -> set[str]:
    """Every module ``path`` imports, module-level and inside functions (relative names as written)."""
    out = set()
    for n in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(n, ast.ImportFrom):
            out.add("." * n.level + (n.module or ""))
        elif isinstance(n, ast.Import):
            out.update(a.name for a in n.names)
    return out


def test_engine_imports_nothing_that_uses_it():
    for name in ("sim.py", "robot.py"):
        mods = _imported_modules(THROW_PKG / "engine" / name)
        assert not {"..simulate", "..executors", "..dataset"} & mods, (name, mods)


def test_importing_simulate_loads_neither_mujoco_nor_torch():
    code = ("import sys, dmpmanifold.tasks.throw.simulate, dmpmanifold.tasks.throw.executors;"
            "print(sorted(m for m in ('mujoco', 'torch') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"


@pytest.mark.parametrize("kwargs, message", [
    (dict(release_jitter_s=-1.0), "release_jitter_s must be >= 0, got -1.0"),
    (dict(release_jitter_s="0.01"), "release_jitter_s must be a real number (>= 0), got '0.01'"),
    (dict(release_jitter_s=float("nan")), "release_jitter_s must be a finite number, got nan"),
    (dict(timestep_s=-1), "timestep_s must be > 0, got -1"),
    (dict(timestep_s="0.001"), "timestep_s must be a real number (> 0), got '0.001'"),
    (dict(settle_s=float("nan")), "settle_s must be a finite number, got nan"),
    (dict(settle_s=True), "settle_s must be a real number (> 0), got True"),
    (dict(arm="x"), "arm must be an HP6 instance, got str"),
], ids=["jitter-negative", "jitter-str", "jitter-nan", "timestep-negative", "timestep-str", "settle-nan",
        "settle-bool", "arm"])
def test_mujoco_cell_checks_engine_options_when_made_in_the_engines_words(monkeypatch, kwargs, message):
    # release_jitter_s had its own wording ("a finite number >= 0 [s]"); timestep_s, settle_s and
    # arm were taken as given and refused only when throws ran
    from dmpmanifold.tasks.throw.engine import sim

    def no_throw(*args, **kw):
        raise AssertionError("a throw ran")

    monkeypatch.setattr(sim, "_run_chunk", no_throw)
    with pytest.raises(ValidationError) as exc:
        MujocoThrowCell(**kwargs)
    assert str(exc.value) == message
    if set(kwargs) & {"release_jitter_s", "timestep_s", "settle_s"}:  # the engine says the same
        with pytest.raises(ValidationError) as exc:
            sim.simulate_engine_throws([0.6], [0.0], [0.9], **kwargs)
        assert str(exc.value) == message


def test_mujoco_cell_keeps_valid_engine_options_as_given():
    cell = MujocoThrowCell(release_jitter_s=np.float64(0.002), seed=np.int64(3), timestep_s=0.002, settle_s=0.5)
    assert (type(cell.release_jitter_s), cell.release_jitter_s, type(cell.seed), cell.seed) == (float, 0.002, int, 3)
    assert cell.engine_options == {"timestep_s": 0.002, "settle_s": 0.5}
    assert repr(MujocoThrowCell(release_jitter_s=0.001, timestep_s=0.002)) == (
        "MujocoThrowCell(n_jobs=1, release='peak_speed', release_jitter_s=0.001, seed=0, on_unreachable='raise', "
        "timestep_s=0.002)")
