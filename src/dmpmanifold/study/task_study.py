"""The paper's study (Sections 4-5) for any core :class:`~dmpmanifold.core.task.Task`.

What the throw's study (:mod:`dmpmanifold.tasks.throw.study.run`) does for the throw, this does for a task
that has a forward model (meta -> task) and a data simulator:

1. **complexity**: PCA and LLE of a uniform set over the meta box (Figs. 4-6);
2. **number of kernels**: a kernel map with ``k`` kernels per axis for each ``k`` of a list,
   trained on a factorial set, tested on a uniform test set (Fig. 7);
3. **data-set size**: the kernel map on factorial sets and the network grid on uniform sets of
   the same size, the same test set (Fig. 8);
4. **statistics** of the per-test-point task errors (Section 4.6);
5. **report**: ``report.md``, ``index.html``, ``results.json``, figures and ``data/``.

Errors follow the space's kinds (paper Eq. 7-8, :func:`dmpmanifold.core.parameter_errors`):
meta errors of the predicted meta parameters; task errors of the outcome the predicted meta
parameters reach through the task's forward model, against the test target.

Statistics design
-----------------
A task study has one model (the throw's has two flight models), and every test point is scored
by every method at every size. So the primary test is a **two-way repeated-measures ANOVA**,
method x size both within subjects, the test points the subjects: the paired design the data
have (the same target for both methods), which removes the between-point variance from every
error term. The paper's layout -- a mixed ANOVA with method between and size within
(:func:`~dmpmanifold.study.statistics.mixed_anova`, test points nested in the method) -- is
reported beside it for comparison; it ignores the pairing and is the more conservative of the
two. The number-of-kernels step gets a one-way repeated-measures ANOVA over ``k``
(:func:`~dmpmanifold.study.statistics.rm_anova`).

The task and its simulator are passed in; nothing here names a task. The simulator protocol
is :class:`DataSimulator`.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Protocol

import numpy as np
import pandas as pd


from ..core.evaluation import parameter_errors
from ..core.executor import Executor, execute_table
from ..core.spaces import ParameterSpace
from ..core.task import Task
from ..core.task_map import TaskMap
from ..errors import ValidationError
from ..data.designs import make_meta_design
from ..estimators.methods import estimator_for
from ..persistence import atomic_write_text
from .cache import StepCache
from .report_folder import check_report_folder, mark_report_folder, remove_stale_data_sets
from .units import run_units
from .render import results_json
from .settings import Check, TomlSettings, boolean, int_in, ints_in, positive_floats, table

__all__ = ["DataSimulator", "executor_simulator", "TaskStudyConfig", "run_task_study", "derived_seed", "point_errors", "task_outcomes",
           "training_set", "test_set", "complexity_set", "make_map"]


class DataSimulator(Protocol):
    """A task's data simulator: a design over its meta box, each row through its forward model.

    ``simulator("factorial", q=q)`` returns ``q`` levels per meta axis (``q^m`` rows);
    ``simulator("uniform", n=n, seed=seed)`` returns ``n`` rows drawn uniformly in the meta box
    with ``numpy.random.default_rng(seed)``. Either is a DataFrame holding every meta and task
    parameter by name, in the units the names say.
    """

    def __call__(self, design: str, *, q: int | None = None, n: int | None = None, seed: int = 0) -> pd.DataFrame: ...


def executor_simulator(task: Task, executor: Executor | None = None) -> DataSimulator:
    """The data simulator of any task: a design over its meta box (:mod:`dmpmanifold.data.designs`)
    run by ``executor`` (default: the task's own forward model).

    A task package may ship a faster, batched simulator; this one needs nothing but the task.
    """

    def simulate(design: str, *, q: int | None = None, n: int | None = None, seed: int = 0) -> pd.DataFrame:
        meta = make_meta_design(task.meta_space.low, task.meta_space.high, design, q=5 if q is None else q, n=n, seed=seed)
        return execute_table(task, meta, executor, seed=seed)

    return simulate


# ------------------------------------------------------------------------------------------
# configuration
# ------------------------------------------------------------------------------------------
MAX_TEST_N = 1_000_000
MAX_COMPLEXITY_N = 100_000  # LLE is quadratic in memory beyond
MAX_KERNELS_K = 20
MAX_Q = 1000
MAX_DNN_LAYERS, MAX_DNN_NEURONS, MAX_DNN_EPOCHS = 100, 10_000, 1_000_000

_CHECKS: dict[str, Check] = {
    "seed": int_in(0, 2**32 - 1),
    "test_n": int_in(2, MAX_TEST_N),
    "complexity_n": int_in(3, MAX_COMPLEXITY_N),
    "complexity_lle_neighbors": int_in(2, 1000),
    "kernels_k": ints_in(1, MAX_KERNELS_K, unique=True),
    "kernels_train_q": int_in(2, MAX_Q),
    "sizes_q": ints_in(2, MAX_Q, unique=True),
    "sizes_n_kernels": int_in(1, MAX_KERNELS_K),
    "dnn_hidden_layers": ints_in(1, MAX_DNN_LAYERS, unique=True),
    "dnn_neurons": ints_in(1, MAX_DNN_NEURONS, unique=True),
    "dnn_learning_rates": positive_floats,
    "dnn_max_epochs": int_in(1, MAX_DNN_EPOCHS),
    "dnn_patience": int_in(1, MAX_DNN_EPOCHS),
    "quick": boolean,
    "quick_overrides": table,
}


@dataclass(frozen=True)
class TaskStudyConfig(TomlSettings):
    """Settings of a task study (``tasks/<name>/study.toml`` ships a task's; see it for their meaning).

    Sizes are given as ``q``, levels per meta axis: a factorial set has ``q^m`` rows for a task
    of ``m`` meta parameters, and the network's uniform set of that size as many.

    Raises
    ------
    ValidationError
        A setting of the wrong type or out of range, named as in the TOML file.
    """

    seed: int = 0
    test_n: int = 125
    complexity_n: int = 1000
    complexity_lle_neighbors: int = 12
    kernels_k: tuple[int, ...] = (2, 3, 4, 5, 6, 7)
    kernels_train_q: int = 5
    sizes_q: tuple[int, ...] = (3, 4, 5, 6, 7, 8, 9, 10)
    sizes_n_kernels: int = 4
    dnn_hidden_layers: tuple[int, ...] = (3, 5, 7, 8)
    dnn_neurons: tuple[int, ...] = (10, 20, 32, 64)
    dnn_learning_rates: tuple[float, ...] = (0.01, 0.001, 0.0005)
    dnn_max_epochs: int = 1000
    dnn_patience: int = 10
    quick: bool = False
    quick_overrides: dict[str, Any] = field(default_factory=dict)

    _SECTIONS = ("complexity", "kernels", "sizes", "dnn")
    _LIST_FIELDS = ("kernels_k", "sizes_q", "dnn_hidden_layers", "dnn_neurons", "dnn_learning_rates")
    _CHECKS = _CHECKS

    def __post_init__(self) -> None:
        self.check_fields()
        if self.complexity_n <= self.complexity_lle_neighbors:
            raise ValidationError(f"complexity.n ({self.complexity_n}) must exceed complexity.lle_neighbors "
                                  f"({self.complexity_lle_neighbors})")
        self.check_quick()

    def _check_complexity_rows(self, n_columns: int) -> None:
        """The complexity set must be large enough for the analysis of every meta and task column."""
        from ..analysis import minimum_rows

        need = minimum_rows(n_columns, self.complexity_lle_neighbors)
        if self.complexity_n < need:
            raise ValidationError(f"complexity.n = {self.complexity_n} is too few rows for the analysis of {n_columns} "
                                  f"columns with complexity.lle_neighbors = {self.complexity_lle_neighbors}: it needs "
                                  f"at least {need}")

    def with_quick(self) -> "TaskStudyConfig":
        """The reduced study of ``--quick``; settings without a ``[quick]`` table are refused.

        Without one nothing is reduced: the full study would run, minutes long, and its report
        would say "quick mode: reduced grids". (The throw's study is not refused: its --quick
        also shrinks the arm check and the library check, whatever the settings say.)

        Raises
        ------
        ValidationError
            No ``[quick]`` table, or one that gives invalid settings.
        """
        if not self.quick and not self.quick_overrides:
            raise ValidationError("--quick: these study settings have no [quick] table, so nothing would be reduced; "
                                  "add one (the task's shipped study.toml has an example) or leave out --quick")
        return super().with_quick()

    @classmethod
    def from_toml(cls, path: str | os.PathLike) -> "TaskStudyConfig":
        """Read a study file."""
        return cls.read_toml(path)

    def check_for(self, task: Task) -> None:
        """Refuse settings the task cannot run with, before any work.

        Raises
        ------
        ValidationError
            A training set too small to fit a map of the task's inputs, an LLE neighbourhood
            larger than the complexity set allows, or a design beyond 10^6 rows.
        """
        m, k = len(task.meta_space), len(task.task_space)
        self._check_complexity_rows(m + k)
        need = 2 * (k + 1)  # TaskMap.fit's minimum
        for name, qs in (("kernels.train_q", (self.kernels_train_q,)), ("sizes.q", self.sizes_q)):
            for q in qs:
                if q**m < need:
                    raise ValidationError(f"{name} = {q} gives {q ** m} training rows for {m} meta parameters; "
                                          f"a map of {k} inputs needs at least {need}")
                if q**m > MAX_TEST_N:
                    raise ValidationError(f"{name} = {q} gives {q ** m} rows for {m} meta parameters (limit {MAX_TEST_N})")


# ------------------------------------------------------------------------------------------
# data and models (pure functions of their arguments: joblib can run them anywhere)
# ------------------------------------------------------------------------------------------
def derived_seed(seed: int, *labels: Any) -> int:
    """A seed for one purpose (``"test", task name``), stable across runs and machines (32 bits)."""
    text = "/".join([str(seed), *map(str, labels)])
    return int.from_bytes(hashlib.sha256(text.encode()).digest()[:4], "little")


def _checked(df: Any, task: Task, what: str) -> pd.DataFrame:
    """A simulator's table with every meta and task column, finite (else one line naming it)."""
    if not isinstance(df, pd.DataFrame):
        raise ValidationError(f"the data simulator returned {type(df).__name__} for the {what}, not a DataFrame")
    task.meta_space.check(df, what)
    task.task_space.check(df, what)
    return df[list(task.meta_space.names) + list(task.task_space.names)].reset_index(drop=True)


def test_set(cfg: TaskStudyConfig, task: Task, simulator: DataSimulator) -> pd.DataFrame:
    """The uniform test set (``test_n`` rows) shared by every unit."""
    return _checked(simulator("uniform", n=cfg.test_n, seed=derived_seed(cfg.seed, "test", task.name)), task, "test set")


def complexity_set(cfg: TaskStudyConfig, task: Task, simulator: DataSimulator) -> pd.DataFrame:
    """The uniform set of the complexity analysis (``complexity_n`` rows)."""
    return _checked(simulator("uniform", n=cfg.complexity_n, seed=derived_seed(cfg.seed, "complexity", task.name)),
                    task, "complexity set")


def training_set(cfg: TaskStudyConfig, task: Task, simulator: DataSimulator, design: str, q: int) -> pd.DataFrame:
    """A training set of ``q^m`` rows: factorial, or uniform with the same count."""
    if design == "factorial":
        return _checked(simulator("factorial", q=q), task, f"factorial set q={q}")
    n = q ** len(task.meta_space)
    return _checked(simulator("uniform", n=n, seed=derived_seed(cfg.seed, "train", task.name, n)), task, f"uniform set n={n}")


def make_map(cfg: TaskStudyConfig, task: Task, method: str, n_kernels: int | None = None) -> TaskMap:
    """A fresh map of ``method`` ("kernel" or "dnn") configured as the study uses it."""
    seed = derived_seed(cfg.seed, "model", method, task.name) % 2**31  # estimators take int32 seeds
    if method == "kernel":
        est = estimator_for("kernel", n_kernels=n_kernels or cfg.sizes_n_kernels, random_state=seed)
    elif method == "dnn":
        est = estimator_for("dnn", hidden_layers=cfg.dnn_hidden_layers, neurons=cfg.dnn_neurons,
                            learning_rates=cfg.dnn_learning_rates, max_epochs=cfg.dnn_max_epochs,
                            patience=cfg.dnn_patience, random_state=seed)
    else:
        raise ValidationError(f"method must be 'kernel' or 'dnn', got {method!r}")
    return TaskMap(task, est, random_state=seed)


def task_outcomes(task: Task, meta_table: np.ndarray) -> tuple[np.ndarray, int]:
    """Task parameters (table units, (n, k)) reached by meta parameters (table units, (n, m)).

    Predictions outside the meta box are clipped to it first: that is what a robot would be
    allowed to run, and the forward model is only promised inside the box. Returns the
    outcomes and how many rows were clipped.
    """
    ms, ts = task.meta_space, task.task_space
    clipped = np.clip(meta_table, ms.low, ms.high)
    n_clipped = int(np.count_nonzero(np.any(clipped != meta_table, axis=1)))
    reached = np.asarray(task.outcomes(ms.to_si(clipped)), dtype=np.float64)  # (n, k) SI
    if reached.shape != (len(clipped), len(ts)):
        raise ValidationError(f"task {task.name!r}: outcomes returned shape {reached.shape}, expected ({len(clipped)}, {len(ts)})")
    if not np.all(np.isfinite(reached)):
        i = int(np.flatnonzero(~np.all(np.isfinite(reached), axis=1))[0])
        raise ValidationError(f"task {task.name!r}: the forward model has no outcome for {ms.as_dict(clipped[i])}")
    return ts.from_si(reached), n_clipped


def point_errors(space: ParameterSpace, y_true: np.ndarray, y_pred: np.ndarray) -> dict[str, list[float]]:
    """Per-row errors by the unit's measure: ``|e| / |y|`` for lengths, times, speeds (Eq. 8), ``|e|`` otherwise (Eq. 7).

    Their means are the ``mean_relative_error`` / ``mae`` of :func:`~dmpmanifold.core.parameter_errors`.
    """
    out = {}
    for j, p in enumerate(space.parameters):
        e = np.abs(y_true[:, j] - y_pred[:, j])
        if p.unit.metric == "relative":
            e = e / np.abs(y_true[:, j])
        out[p.name] = [float(v) for v in e]
    return out


def _score(task: Task, model: TaskMap, test: pd.DataFrame) -> dict[str, Any]:
    """Meta and task errors of ``model`` on ``test`` (summary and per point)."""
    X = task.task_space.check(test, "test set")
    Y = task.meta_space.check(test, "test set")
    P = model.predict(X)
    reached, n_clipped = task_outcomes(task, P)
    return {
        "meta_errors": parameter_errors(task.meta_space, Y, P),
        "task_errors": parameter_errors(task.task_space, X, reached),
        "task_point_errors": point_errors(task.task_space, X, reached),
        "meta_point_errors": point_errors(task.meta_space, Y, P),
        "n_clipped_to_meta_box": n_clipped,
    }


def unit_kernels(cfg_dict: dict[str, Any], task: Task, simulator: DataSimulator, k: int) -> dict[str, Any]:
    """Kernel map with ``k`` kernels per axis on the ``kernels_train_q`` factorial set (Section 5.2)."""
    cfg = TaskStudyConfig(**cfg_dict)
    train = training_set(cfg, task, simulator, "factorial", cfg.kernels_train_q)
    model = make_map(cfg, task, "kernel", n_kernels=k).fit(train)
    rec = _score(task, model, test_set(cfg, task, simulator))
    rec.update(n_train=int(len(train)), kernels=int(k) ** len(task.task_space))
    return rec


def unit_sizes(cfg_dict: dict[str, Any], task: Task, simulator: DataSimulator, method: str, q: int) -> dict[str, Any]:
    """One method on a ``q^m``-row training set: the kernel map factorial, the network uniform (Section 5.3)."""
    cfg = TaskStudyConfig(**cfg_dict)
    design = "uniform" if method == "dnn" else "factorial"
    train = training_set(cfg, task, simulator, design, q)
    t0 = time.perf_counter()
    model = make_map(cfg, task, method).fit(train)
    rec = _score(task, model, test_set(cfg, task, simulator))
    rec.update(n_train=int(len(train)), design=design, fit_time_s=round(time.perf_counter() - t0, 3))
    if method == "dnn":
        rec["best_params"] = {k: (float(v) if isinstance(v, (float, np.floating)) else int(v))
                              for k, v in model.estimator_.best_params_.items()}
    return rec


def unit_complexity(cfg_dict: dict[str, Any], task: Task, simulator: DataSimulator, out_dir: str) -> dict[str, Any]:
    """PCA/LLE of the complexity set (Section 5.1); summary and figures into ``out_dir``."""
    from ..analysis import analyze, save_analysis

    cfg = TaskStudyConfig(**cfg_dict)
    data = complexity_set(cfg, task, simulator)
    columns = list(task.meta_space.names) + list(task.task_space.names)
    try:
        result = analyze(data, columns=columns, lle_neighbors=cfg.complexity_lle_neighbors, random_state=cfg.seed,
                         outputs=list(task.meta_space.names), inputs=list(task.task_space.names))
    except ValidationError as exc:
        # what the analysis refuses only once it has the data (the LLE dimension is the number
        # of principal components it finds): say which step and which settings it was
        raise ValidationError(f"complexity step (complexity.n = {cfg.complexity_n}, complexity.lle_neighbors = "
                              f"{cfg.complexity_lle_neighbors}): {exc}") from None
    paths = save_analysis(result, out_dir, label=task.name)
    rec = result.to_dict()
    rec["files"] = {k: str(p) for k, p in paths.items()}
    return rec


# ------------------------------------------------------------------------------------------
# the runner
# ------------------------------------------------------------------------------------------
def task_fingerprint(task: Task, simulator: DataSimulator) -> str:
    """What of the task shapes every number: its spaces, typical motion, forward model and simulator.

    The forward model and the simulator are probed (the meta box's centre and corners, a
    2-level factorial set) rather than trusted by name, so a task built with other physics
    never reuses another's cached results.
    """
    ms = task.meta_space
    corners = np.array(np.meshgrid(*[(p.low, p.high) for p in ms], indexing="ij")).reshape(len(ms), -1).T
    probe = np.vstack([(ms.low + ms.high) / 2, corners])  # (1 + 2^m, m) table units
    h = hashlib.sha256()
    h.update(json.dumps({"name": task.name, "meta": ms.to_record(), "task": task.task_space.to_record(),
                         "dmp": {k: str(v) for k, v in dict(task.dmp_params).items()}}, sort_keys=True).encode())
    h.update(np.ascontiguousarray(task.typical.times, float).tobytes())
    h.update(np.ascontiguousarray(task.typical.positions, float).tobytes())
    h.update(np.round(task_outcomes(task, probe)[0], 12).tobytes())
    h.update(np.round(simulator("factorial", q=2)[list(ms.names) + list(task.task_space.names)].to_numpy(float), 12).tobytes())
    return h.hexdigest()[:16]


class _Units:
    """Run units through the cache: hits are read back, misses computed (in ``jobs`` workers) and stored."""

    def __init__(self, cache: StepCache, cfg: TaskStudyConfig, task: Task, simulator: DataSimulator, task_key: str,
                 progress: bool) -> None:
        self.cache, self.cfg, self.task, self.simulator = cache, cfg, task, simulator
        self.task_key, self.progress = task_key, progress

    def key(self, fields: tuple[str, ...], *item: Any) -> str:
        from .. import __version__

        d = self.cfg.to_dict()
        chosen = {k: d[k] for k in fields} | {"__version__": __version__, "__task__": self.task_key}
        base = hashlib.sha256(json.dumps(chosen, sort_keys=True).encode()).hexdigest()[:16]
        return f"{base}-" + "-".join(map(str, item))

    def run(self, name: str, fields: tuple[str, ...], fn: Callable[..., dict[str, Any]], items: list[tuple],
            jobs: int, desc: str) -> dict[tuple, dict[str, Any]]:
        cfg_dict = dict(self.cfg.to_dict(), quick_overrides={})
        keys = {item: self.key(fields, *item) for item in items}
        # a lone missing unit runs in this process (run_units): a kernel unit takes milliseconds
        # and would spend more on sending the task to a process
        return run_units(self.cache, name, keys, fn, (cfg_dict, self.task, self.simulator), jobs, desc,
                         self.progress)


def run_task_study(task: Task, simulator: DataSimulator, cfg: TaskStudyConfig, out: str | os.PathLike, *,
                   jobs: int = 1, fresh: bool = False, progress: bool = True) -> dict[str, Any]:
    """Run the whole study on ``task``; returns the results record (also ``out/results.json``).

    Parameters
    ----------
    task : Task
        With a forward model (``task.has_forward``).
    simulator : DataSimulator
        The task's data simulator.
    cfg : TaskStudyConfig
    out : path
        Report folder: new, empty or one a study wrote (:func:`~dmpmanifold.study.report_folder.check_report_folder`);
        the cache lives in ``out/cache``.
    jobs : int
        Workers (joblib) of the data-set-size step; -1 for all cores.
    fresh : bool
        Ignore cached results.

    Raises
    ------
    ValidationError
        A task without a forward model, settings the task cannot run with, a simulator
        that does not return the task's columns, or ``out`` a folder of other files.
    """
    if not isinstance(task, Task):
        raise ValidationError(f"task must be a Task, got {type(task).__name__}")
    if not task.has_forward:
        raise ValidationError(f"task {task.name!r} has no forward model: its errors cannot be measured by re-simulating")
    if not callable(simulator):
        raise ValidationError(f"simulator must be callable, got {type(simulator).__name__}")
    if not isinstance(cfg, TaskStudyConfig):
        raise ValidationError(f"cfg must be a TaskStudyConfig, got {type(cfg).__name__}")
    cfg.check_for(task)
    out = check_report_folder(out)
    mark_report_folder(out)  # first: a run interrupted from here on resumes in this folder
    t0 = time.perf_counter()
    cache = StepCache(out / "cache", fresh=fresh)
    units = _Units(cache, cfg, task, simulator, task_fingerprint(task, simulator), progress)
    timings: dict[str, float] = {}
    results: dict[str, Any] = {
        "task": {"name": task.name, "meta": task.meta_space.to_record(), "task": task.task_space.to_record(),
                 "meta_kinds": list(task.meta_space.kinds), "task_kinds": list(task.task_space.kinds),
                 "fingerprint": units.task_key},
        "config": cfg.to_dict(),
    }

    def lap(label: str, t: float) -> None:
        timings[label] = round(time.perf_counter() - t, 2)

    t = time.perf_counter()
    results["complexity"] = _complexity_step(out, cfg, task, simulator, units, cache)
    lap("complexity", t)

    t = time.perf_counter()
    kern = units.run("task_kernels", ("seed", "test_n", "kernels_train_q"), unit_kernels,
                     [(k,) for k in cfg.kernels_k], 1, "number of kernels")
    results["kernels"] = {str(k): kern[(k,)] for k in cfg.kernels_k}
    lap("kernels", t)

    t = time.perf_counter()
    items = [(m, q) for m in ("dnn", "kernel") for q in sorted(cfg.sizes_q, reverse=True)]  # long units first
    sizes = units.run("task_sizes", ("seed", "test_n", "sizes_n_kernels", "dnn_hidden_layers", "dnn_neurons",
                                     "dnn_learning_rates", "dnn_max_epochs", "dnn_patience"),
                      unit_sizes, items, jobs, "data-set size")
    results["sizes"] = {m: {str(q): sizes[(m, q)] for q in cfg.sizes_q} for m in ("kernel", "dnn")}
    lap("sizes", t)

    t = time.perf_counter()
    results["statistics"] = task_statistics(results, task)
    results["findings"] = task_findings(results, task)
    lap("statistics", t)

    t = time.perf_counter()
    results["data_sets"] = _write_data_sets(cfg, task, simulator, out / "data")
    lap("data", t)
    timings["total"] = round(time.perf_counter() - t0, 2)
    results["timings_s"] = timings
    results["cache"] = {"hits": cache.hits, "misses": cache.misses}
    from .task_report import write_task_report  # loads matplotlib: only when a report is written

    write_task_report(results, cfg, out)
    return results


def _complexity_step(out: Path, cfg: TaskStudyConfig, task: Task, simulator: DataSimulator, units: _Units,
                     cache: StepCache) -> dict[str, Any]:
    """The complexity unit through the cache, its figures in ``out/complexity/<task>`` those of its numbers."""
    key = units.key(("seed", "complexity_n", "complexity_lle_neighbors"), task.name)
    rec = cache.get("task_complexity", key, valid=lambda cached: _complexity_files_match(out, cached))
    if rec is None:
        rec = unit_complexity(dict(cfg.to_dict(), quick_overrides={}), task, simulator, str(out / "complexity" / task.name))
        # figure paths relative to the report folder, so report.md's links resolve wherever it is opened
        rec["files"] = {k: Path(os.path.relpath(Path(p).absolute(), out.absolute())).as_posix() for k, p in rec["files"].items()}
        cache.put("task_complexity", key, rec)
    return rec


def _complexity_files_match(out: Path, rec: dict[str, Any]) -> bool:
    """Whether the complexity folder still holds the files of the cached record ``rec``.

    The folder has one fixed name per task, so a run of other complexity settings in the same
    report folder redraws it; a cached record of the earlier settings would then be reported
    beside the other run's figures. Its summary.json (written with the figures) tells them apart.
    """
    files = rec.get("files", {})
    if not files or not all((out / p).is_file() for p in files.values()):
        return False  # figures deleted since: draw them again
    try:
        written = json.loads((out / files["summary"]).read_text(encoding="utf-8"))
    except (KeyError, OSError, ValueError):
        return False
    drop = ("files", "label")
    return isinstance(written, dict) and ({k: v for k, v in written.items() if k not in drop}
                                          == {k: v for k, v in rec.items() if k not in drop})


def _write_data_sets(cfg: TaskStudyConfig, task: Task, simulator: DataSimulator, folder: Path) -> list[str]:
    """Write every data set the run used (CSV, units in the column names); re-made from their seeds."""
    from ..data.tables import write_table

    written = []

    def put(df: pd.DataFrame, name: str, meta: dict[str, Any]) -> None:
        write_table(df, folder / name, {"task": task.name, **meta})
        written.append(name)

    put(test_set(cfg, task, simulator), "test_uniform.csv", {"design": "uniform", "purpose": "test",
                                                             "seed": derived_seed(cfg.seed, "test", task.name)})
    put(complexity_set(cfg, task, simulator), "complexity_uniform.csv", {"design": "uniform", "purpose": "complexity"})
    m = len(task.meta_space)
    for q in sorted(set(cfg.sizes_q) | {cfg.kernels_train_q}):
        put(training_set(cfg, task, simulator, "factorial", q), f"train_factorial_q{q}.csv", {"design": "factorial", "q": q})
    for q in sorted(cfg.sizes_q):
        put(training_set(cfg, task, simulator, "uniform", q), f"train_uniform_n{q ** m}.csv", {"design": "uniform", "n": q**m})
    remove_stale_data_sets(folder, written)  # an earlier run's, in a reused report folder
    return written


# ------------------------------------------------------------------------------------------
# statistics and findings
# ------------------------------------------------------------------------------------------
def _measure(task: Task, name: str) -> str:
    p = task.task_space[name]
    return "relative error" if p.unit.metric == "relative" else f"absolute error [{p.unit.suffix[1:]}]"


def sizes_long_table(results: dict[str, Any]) -> pd.DataFrame:
    """Per-test-point task errors of the data-set-size step, long form (one row per point, method, size)."""
    rows = []
    for method, by_q in results["sizes"].items():
        for q, rec in by_q.items():
            errs = rec["task_point_errors"]
            for i in range(len(next(iter(errs.values())))):
                rows.append({"method": method, "size": int(rec["n_train"]), "point": i, **{k: v[i] for k, v in errs.items()}})
    return pd.DataFrame(rows)


def _rm_two_way(long: pd.DataFrame, dv: str) -> pd.DataFrame:
    """Two-way repeated-measures ANOVA (method x size within, point the subject), pingouin."""
    import pingouin as pg

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # pingouin's deprecation chatter; the table is what counts
        tab = pg.rm_anova(data=long, dv=dv, within=["method", "size"], subject="point", detailed=True)
    return tab


def _too_few_points(n_points: int, n_levels: int, levels: str) -> str:
    """Why a repeated-measures ANOVA over ``n_levels`` levels cannot be run on ``n_points``
    subjects ("" when it can).

    Mauchly's test estimates the (levels - 1)-square covariance of the contrasts from the
    subjects: with fewer subjects than levels it is singular, and at 2 subjects and 3 levels
    pingouin divides by zero (``test_n = 2`` stopped a study with a traceback after every unit
    had run).
    """
    if n_points >= n_levels:
        return ""
    return (f"needs at least as many test points as {levels} for a repeated-measures ANOVA, "
            f"got {n_points} test points (test_n) and {n_levels} {levels}")


def task_statistics(results: dict[str, Any], task: Task) -> dict[str, Any]:
    """The ANOVAs of the per-test-point task errors (module docstring: design and why)."""
    from .statistics import anova_records, format_anova, mixed_anova, rm_anova

    out: dict[str, Any] = {}
    long = sizes_long_table(results)
    for name in task.task_space.names:
        rec: dict[str, Any] = {"dv": name, "measure": _measure(task, name)}
        if long["size"].nunique() < 2:
            rec["skipped"] = "needs two data-set sizes"
        elif (few := _too_few_points(long["point"].nunique(), long["size"].nunique(), "data-set sizes")):
            rec["skipped"] = few
        elif long[name].groupby([long["method"], long["size"]]).var().max() == 0:
            rec["skipped"] = "no variance in some cell"
        else:
            rm = _rm_two_way(long, name)
            rec["rm_method_size"] = {"table": anova_records(rm), "text": format_anova(rm, label=True)}
            # the paper's layout: the two methods' points as different subjects (method between)
            mixed_long = long.assign(subject=long["method"] + "-" + long["point"].astype(str))
            mx = mixed_anova(mixed_long, dv=name, within="size", between="method", subject="subject")
            rec["mixed_method_between"] = {"table": anova_records(mx), "text": format_anova(mx, label=True)}
        out[f"sizes_{name}"] = rec
    rows = []
    for k, rec in results["kernels"].items():
        for i, vals in enumerate(zip(*rec["task_point_errors"].values())):
            rows.append({"kernels": int(k), "point": i, **dict(zip(rec["task_point_errors"], vals))})
    kl = pd.DataFrame(rows)
    for name in task.task_space.names:
        rec = {"dv": name, "measure": _measure(task, name)}
        if kl["kernels"].nunique() < 2:
            rec["skipped"] = "needs two kernel counts"
        elif (few := _too_few_points(kl["point"].nunique(), kl["kernels"].nunique(), "kernel counts")):
            rec["skipped"] = few
        else:
            tab = rm_anova(kl, dv=name, within="kernels", subject="point")
            rec.update(table=anova_records(tab), text=format_anova(tab, label=True, corrected=True))
        out[f"kernels_{name}"] = rec
    return out


def _mean_task_error(task: Task, rec: dict[str, Any]) -> dict[str, float]:
    out = {}
    for name, e in rec["task_errors"].items():
        out[name] = e["mean_relative_error"] if task.task_space[name].unit.metric == "relative" else e["mae"]
    return out


SIZE_FINDINGS = ("kernel_better_on_small_data", "similar_on_large_data")
"""The findings that compare data-set sizes (both studies'), under ``"not_checked"`` with
:data:`NEEDS_TWO_SIZES` in a study of one size."""

NEEDS_TWO_SIZES = "needs at least two data-set sizes (sizes.q)"

NEEDS_TWO_KERNEL_COUNTS = "needs at least two kernel counts (kernels.k)"


def task_findings(results: dict[str, Any], task: Task) -> dict[str, Any]:
    """The paper's comparisons, measured here: kernel vs network on small and large sets, the kernel plateau."""
    sizes = results["sizes"]
    qs = sorted(int(q) for q in sizes["kernel"])
    small, large = qs[: max(1, min(3, len(qs) - 1))], qs[-1]
    f: dict[str, Any] = {}
    if len(qs) < 2:  # small and large would be the one size, judged twice (as in the throw's study)
        f["not_checked"] = {key: NEEDS_TWO_SIZES for key in SIZE_FINDINGS}
    else:
        _size_findings(f, task, sizes, small, large)
    ks = sorted(int(k) for k in results["kernels"])
    if len(ks) < 2:  # one count is its own best: a plateau found in it would be no measurement
        f.setdefault("not_checked", {})["kernel_plateau"] = NEEDS_TWO_KERNEL_COUNTS
    else:
        f["kernel_plateau"] = {"ours": _kernel_plateau(task, results["kernels"], ks),
                               "criterion": "fewest kernels within 10 % of the best task error"}
    return f


def _kernel_plateau(task: Task, kernels: dict[str, Any], ks: list[int]) -> dict[str, dict[str, int]]:
    """Per task parameter, the fewest kernels per axis within 10 % of the best task error.

    ``reached`` is False where that is the most kernels tested: every smaller count was more
    than 10 % worse, so the error was still falling there and no plateau was seen.
    """
    plateau = {}
    for n in task.task_space.names:
        err = [_mean_task_error(task, kernels[str(k)])[n] for k in ks]
        first = next(k for k, e in zip(ks, err) if e <= 1.1 * min(err) + 1e-12)
        plateau[n] = {"k_per_axis": first, "kernels": first ** len(task.task_space), "reached": first < ks[-1]}
    return plateau


def _size_findings(f: dict[str, Any], task: Task, sizes: dict[str, Any], small: list[int], large: int) -> None:
    """Kernel vs network on the small sets and on the largest set: ``f``'s two size findings."""
    mean_small = {m: {n: float(np.mean([_mean_task_error(task, sizes[m][str(q)])[n] for q in small]))
                      for n in task.task_space.names} for m in ("kernel", "dnn")}
    f["kernel_better_on_small_data"] = {
        "paper": True, "holds": {n: mean_small["kernel"][n] < mean_small["dnn"][n] for n in task.task_space.names},
        "sizes": [int(sizes["kernel"][str(q)]["n_train"]) for q in small], "mean_errors": mean_small}
    big = {m: _mean_task_error(task, sizes[m][str(large)]) for m in ("kernel", "dnn")}
    f["similar_on_large_data"] = {
        "paper": True, "criterion": "errors within a factor of 2", "size": int(sizes["kernel"][str(large)]["n_train"]),
        "holds": {n: abs(math.log(max(big["kernel"][n], 1e-12) / max(big["dnn"][n], 1e-12))) < math.log(2.0)
                  for n in task.task_space.names}, "errors": big}
    for rec in (f["kernel_better_on_small_data"], f["similar_on_large_data"]):
        rec["ours"] = all(rec["holds"].values())


def write_results(results: dict[str, Any], out: Path) -> Path:
    return atomic_write_text(out / "results.json", results_json(results))
