"""The throw's executors: what turns endpoint meta parameters (R, beta, h) into thrown balls.

The throwing task says what its parameters mean; how a throw is *produced* is an executor
given to the code that needs throws (:func:`~.simulate.simulate_throws`,
:func:`~.dataset.simulate_dataset`, or the generic :func:`~dmpmanifold.core.executor.execute_table`):

* :class:`FlightExecutor` -- the planned release state flown by an analytic flight model of
  :mod:`.flight` (``"ballistic"``, ``"attenuated"``, ``"drag"``, ``"attenuated_drag"``);
  vectorised, no randomness.
* :class:`MujocoThrowCell` -- the whole throw executed by the simulated HP6 in MuJoCo
  (:func:`.engine.sim.simulate_engine_throws`: plan, servo, release, fly, land), with the
  engine's options (release mode, release-time jitter, worker processes, ...).
* :class:`RobotCellExecutor` -- the robot cell of :mod:`.cell` (``"cell"``): the plan through a
  controller model, release by contact, seeded throw-to-throw variation, landing read by the
  camera; a cell that errs like a real one.
* your own: subclass :class:`ThrowExecutor` and implement :meth:`ThrowExecutor.throw_batch`
  (a driver of the real arm and its camera, a flight model with a calibrated offset).

Every throw executor is a :class:`~dmpmanifold.core.executor.Executor`: ``execute(task,
meta_si, seed=...)`` returns the landing ``(r_m, alpha_rad)`` rows, NaN where a throw has
no outcome, and :meth:`ThrowExecutor.throws` returns the full :class:`~.results.ThrowResult`
(release and landing states) that the throw's data sets are made of.

:func:`executor_for` maps a flight name as written on the command line (``--flight mujoco``)
to an executor; it is the one place that knows which name means which executor.

Importing this module does not load MuJoCo (the engine imports it when it first runs).
"""

from __future__ import annotations

from abc import abstractmethod
from dataclasses import replace
from typing import Any, Literal

import numpy as np

from ..._validation import as_float_array, check_bool
from ...core.executor import Executor
from ...core.task import Task, refuse_nonfinite_rows
from ...errors import ValidationError
from ...robots.hp6 import check_arm
from .columns import META_COLUMNS, TASK_COLUMNS
from .cell.parameters import DEFAULT_PARAMETERS, CellParameters
from .cell.sim import CellBatchResult, check_cell_params, simulate_cell_throws
from .engine.sim import EngineBatchResult, check_engine_options, simulate_engine_throws
from .flight import CELL_FLIGHT, ENGINE_FLIGHT, FLIGHT_MODELS, THROW_MODELS, check_flight, land, release_velocity
from .results import ThrowResult
from .throw import ThrowingTask, check_meta, check_task, default_task, endpoint_position

__all__ = [
    "EXECUTOR_NAMES",
    "ThrowExecutor",
    "FlightExecutor",
    "MujocoThrowCell",
    "RobotCellExecutor",
    "executor_for",
]

EXECUTOR_NAMES: tuple[str, ...] = THROW_MODELS
"""The names :func:`executor_for` knows: the flight models of :mod:`.flight`, then the engine."""

# attributes under which a generic task may carry the throw's own model (the typical throw)
_THROWING_ATTRS: tuple[str, ...] = ("throwing_task", "throwing")


class ThrowExecutor(Executor):
    """A way of producing throws: endpoint meta parameters -> a :class:`~.results.ThrowResult`.

    Subclasses set ``name`` (it goes into data sets' metadata as their ``flight``) and
    implement :meth:`throw_batch`; :meth:`throws` checks the inputs before calling it, and
    :meth:`execute` adapts it to the generic :class:`~dmpmanifold.core.executor.Executor`.
    """

    name: str = "throw"

    @abstractmethod
    def throw_batch(self, R: np.ndarray, beta: np.ndarray, h: np.ndarray, *, task: ThrowingTask,
                    enforce_box: bool, seed: int | None) -> ThrowResult:
        """Throw checked meta parameters; the full outcome, NaN in a throw that has none.

        A throw without an outcome should say why in the result's ``reason`` (one string per
        throw, ``""`` where it has one): data sets count their dropped throws by it.

        Parameters
        ----------
        R, beta, h : ndarray, shape (n,)
            Endpoint radius [m], azimuth [rad], height [m]: finite, 1-D, same length, inside
            the task's box when ``enforce_box``.
        task : ThrowingTask
            The task whose typical throw is adapted.
        enforce_box : bool
            Whether the caller holds the meta parameters to the task's box (an engine that
            checks again needs to know).
        seed : int or None
            Seed of every random draw of the execution; None: the executor's own default.
        """

    def throws(self, R: Any, beta: Any, h: Any, task: ThrowingTask | None = None, *,
               enforce_box: bool = True, seed: int | None = None) -> ThrowResult:
        """Throw a batch: endpoint (R [m], beta [rad], h [m]), each shape (n,), -> :class:`ThrowResult`.

        Raises
        ------
        ValidationError
            ``task`` is not a :class:`ThrowingTask`, or a meta parameter is malformed.
        OutOfRangeError
            A meta parameter lies outside the task's box (with ``enforce_box``).
        """
        task = check_task(task)
        R, beta, h = check_meta(R, beta, h, task.config.box if enforce_box else None)
        return self.throw_batch(R, beta, h, task=task, enforce_box=enforce_box, seed=seed)

    def dataset_metadata(self) -> dict[str, Any]:
        """What of this executor a data set it threw must record beside its ``flight`` (JSON-safe).

        :func:`~.dataset.simulate_dataset` adds it to the data file's metadata. An executor
        whose throws depend on more than its name (a seed of throw-to-throw noise) says so
        here, so two files of the same design tell their noise apart; the default is nothing.

        Returns
        -------
        dict
            Metadata fields; keys must not clash with the data set's own (``flight``,
            ``design``, ``q``, ``n``, ``seed``, ...).
        """
        return {}

    def execute(self, task: Task | ThrowingTask, meta_si: np.ndarray, *, seed: int = 0) -> np.ndarray:
        """Throw each row of ``meta_si`` ((n, m), SI) of ``task``; landing rows ((n, k), SI), NaN if none.

        ``task`` is a generic :class:`~dmpmanifold.core.task.Task` whose meta space holds
        ``R_m, beta_deg, h_m`` and whose task space holds ``r_m, alpha_deg`` (in any order;
        the columns are matched by name), or a :class:`ThrowingTask` (columns ``(R, beta, h)``
        in, ``(r, alpha)`` out). A generic task thrown with its own :class:`ThrowingTask`
        carries it as ``throwing`` (as :class:`~.task.ThrowTask` does) or ``throwing_task``; without
        one, the default task's typical throw is used.
        """
        throwing, meta_idx, task_idx = _throw_layout(task)
        # strings and bools (also one among numbers, [0.6, 0.1, True]) are refused, not cast
        arr = as_float_array(meta_si, "meta_si", allow_nonfinite=True)
        if arr.ndim == 1:
            arr = arr[None, :]
        if arr.ndim != 2 or arr.shape[1] != len(meta_idx):
            raise ValidationError(f"meta parameters of the throw must have shape (n, {len(meta_idx)}), "
                                  f"got {np.shape(meta_si)}")
        if isinstance(task, Task):
            # NaN in a core task's meta_si in the core's words (the task, the row, its values), as
            # every other executor's meta_matrix refuses it; a ThrowingTask has no meta space,
            # and its NaN is left to the throws, which name the column (R_m, beta_rad, h_m)
            refuse_nonfinite_rows(task, arr, "meta_si")
        res = self._throws_to_execute(arr[:, meta_idx[0]], arr[:, meta_idx[1]], arr[:, meta_idx[2]], throwing, seed)
        landing = np.column_stack([res.r, res.alpha])  # (n, 2): r [m], alpha [rad]
        out = np.full((arr.shape[0], len(task_idx)), np.nan)  # (n, k) SI, in the task space's order
        for j, col in enumerate(task_idx):
            out[:, col] = landing[:, j]
        out[~np.all(np.isfinite(landing), axis=1)] = np.nan
        return out

    def _throws_to_execute(self, R: np.ndarray, beta: np.ndarray, h: np.ndarray, task: ThrowingTask,
                           seed: int) -> ThrowResult:
        """The throws behind :meth:`execute` (an executor whose :meth:`throws` may raise on a failed throw
        overrides this to report it as NaN instead)."""
        return self.throws(R, beta, h, task, seed=seed)

    def __repr__(self) -> str:
        return f"{type(self).__name__}(name={self.name!r})"


class FlightExecutor(ThrowExecutor):
    """The planned release state flown by an analytic flight model (vectorised, no randomness).

    Parameters
    ----------
    flight : {"ballistic", "attenuated", "drag", "attenuated_drag"}
        The model of :mod:`.flight`: Eq. 5 in vacuum, Eq. 6's attenuated release speeds, and
        either with quadratic air drag.
    """

    def __init__(self, flight: str = "ballistic") -> None:
        if not isinstance(flight, str):
            raise ValidationError(f"flight must be a string, one of {', '.join(FLIGHT_MODELS)}; got {flight!r}")
        self.flight = check_flight(flight, FLIGHT_MODELS)
        self.name = self.flight

    def throw_batch(self, R: np.ndarray, beta: np.ndarray, h: np.ndarray, *, task: ThrowingTask,
                    enforce_box: bool = True, seed: int | None = None) -> ThrowResult:
        rel = task.release_from_transforms(task.transforms_to(endpoint_position(R, beta, h)))
        v = release_velocity(self.flight, rel.velocity_mps, R, beta, task.R_max_m)  # (n, 3)
        landing = land(self.flight, rel.position_m, v)
        q = landing.position_m  # (n, 3)
        return ThrowResult(
            R=R, beta=beta, h=h,
            r=np.hypot(q[:, 0], q[:, 1]), alpha=np.arctan2(q[:, 1], q[:, 0]),
            release_time=rel.time_s, release_position=rel.position_m, release_velocity=v,
            landing_position=q, flight_time=landing.time_s, flight=self.flight,
        )

    def __repr__(self) -> str:
        return f"FlightExecutor({self.flight!r})"


class MujocoThrowCell(ThrowExecutor):
    """The throwing cell in MuJoCo: each throw planned, servoed by the simulated HP6, released, flown, landed.

    ~0.15 s of MuJoCo per throw (:mod:`.engine.sim`); landing = first contact, as for the
    flight models. Options left at None take the engine's defaults.

    Parameters
    ----------
    n_jobs : int
        Worker processes (joblib); results do not depend on it.
    release : {"peak_speed", "engine_peak_speed"}
        Release at the planned peak-speed time (default) or at the simulated one.
    release_jitter_s : float
        Standard deviation of a random error of the release instant [s] (0: none).
    seed : int
        Default seed of that error (throw ``i`` draws from ``default_rng([seed, i])``);
        :meth:`execute`'s ``seed`` overrides it.
    on_unreachable : {"raise", "nan"}
        What :meth:`throws` does with a throw the IK cannot follow: raise
        :class:`~dmpmanifold.errors.UnreachableError` (default) or return NaN.
        :meth:`execute` always returns NaN for it (the executor contract).
    **engine_options
        Further keywords of :func:`~.engine.sim.simulate_engine_throws` (``arm``, ``gains``,
        ``timestep_s``, ``contact``, ``settle_s``).

    Raises
    ------
    ValidationError
        When the executor is made, not at its first throw: an option the engine would refuse,
        in the engine's words (:func:`~.engine.sim.check_engine_options`), or an unknown one.
    """

    name = ENGINE_FLIGHT
    _ENGINE_OPTIONS: tuple[str, ...] = ("arm", "gains", "timestep_s", "contact", "settle_s")

    def __init__(self, *, n_jobs: int = 1, release: Literal["peak_speed", "engine_peak_speed"] = "peak_speed",
                 release_jitter_s: float = 0.0, seed: int = 0, on_unreachable: Literal["raise", "nan"] = "raise",
                 **engine_options: Any) -> None:
        # the engine's own checks, now rather than at the first throw (a negative seed or timestep_s
        # failed only once workers were up, a seed in NumPy's words; gains and contact when the
        # engine model was built), in the engine's words
        given = {k: engine_options[k] for k in ("timestep_s", "settle_s", "gains", "contact") if k in engine_options}
        checked = check_engine_options(n_jobs=n_jobs, release=release, **given, release_jitter_s=release_jitter_s,
                                       seed=seed)
        if "arm" in engine_options:
            check_arm(engine_options["arm"])
        check_engine_options(on_unreachable=on_unreachable)
        unknown = sorted(set(engine_options) - set(self._ENGINE_OPTIONS))
        if unknown:
            raise ValidationError(f"unknown engine option(s) {unknown}; MujocoThrowCell takes n_jobs, release, "
                                  f"release_jitter_s, seed, on_unreachable, {', '.join(self._ENGINE_OPTIONS)}")
        self.n_jobs = checked["n_jobs"]
        self.release = release
        self.release_jitter_s = checked["release_jitter_s"]
        self.seed = checked["seed"]
        self.on_unreachable = on_unreachable
        self.engine_options = dict(engine_options)

    def dataset_metadata(self) -> dict[str, Any]:
        """``release_jitter_s`` and its seed (``jitter_seed``) when the release instant is drawn; else nothing.

        Without jitter the engine draws nothing, so its data sets record only their ``flight``
        (as they always have).
        """
        if self.release_jitter_s == 0:
            return {}
        return {"release_jitter_s": self.release_jitter_s, "jitter_seed": self.seed}

    def engine_batch(self, R: np.ndarray, beta: np.ndarray, h: np.ndarray, *, task: ThrowingTask,
                     enforce_box: bool = True, seed: int | None = None,
                     on_unreachable: Literal["raise", "nan"] | None = None) -> EngineBatchResult:
        """The engine's own record of the throws (rest points, tracking errors, reasons), unchecked inputs."""
        return simulate_engine_throws(
            R, beta, h, task=task, n_jobs=self.n_jobs, release=self.release,
            release_jitter_s=self.release_jitter_s, seed=self.seed if seed is None else seed,
            enforce_box=enforce_box, on_unreachable=on_unreachable or self.on_unreachable, **self.engine_options,
        )

    def throw_batch(self, R: np.ndarray, beta: np.ndarray, h: np.ndarray, *, task: ThrowingTask,
                    enforce_box: bool = True, seed: int | None = None) -> ThrowResult:
        return _engine_throw_result(self.engine_batch(R, beta, h, task=task, enforce_box=enforce_box, seed=seed))

    def _throws_to_execute(self, R: np.ndarray, beta: np.ndarray, h: np.ndarray, task: ThrowingTask,
                           seed: int) -> ThrowResult:
        # the executor contract: a throw the arm cannot follow is a NaN row, not an exception
        R, beta, h = check_meta(R, beta, h, task.config.box)
        return _engine_throw_result(self.engine_batch(R, beta, h, task=task, seed=seed, on_unreachable="nan"))

    def __repr__(self) -> str:
        opts = {"n_jobs": self.n_jobs, "release": self.release, "release_jitter_s": self.release_jitter_s,
                "seed": self.seed, "on_unreachable": self.on_unreachable, **self.engine_options}
        return "MujocoThrowCell(" + ", ".join(f"{k}={v!r}" for k, v in opts.items()) + ")"


class RobotCellExecutor(ThrowExecutor):
    """The robot cell (:mod:`.cell`): controller, contact release, variation, camera; ``--flight cell``.

    Parameters
    ----------
    n_jobs : int
        Worker processes (joblib); results do not depend on it.
    seed : int
        Default seed of the throws' variation (throw ``i`` draws from ``default_rng([seed, i])``);
        :meth:`execute`'s / :meth:`throws`' ``seed`` overrides it.
    params : CellParameters
        The cell's parameters (default: docs/robot_cell.md's table).
    camera : bool
        Landing read by the camera from rendered frames (default) or the true rest point.
    on_unreachable : {"raise", "nan"}
        A throw the IK cannot follow raises in :meth:`throws` (default) or is NaN.
    """

    name = CELL_FLIGHT

    def __init__(self, *, n_jobs: int = 1, seed: int = 0, params: CellParameters = DEFAULT_PARAMETERS,
                 camera: bool = True, on_unreachable: Literal["raise", "nan"] = "raise") -> None:
        # the checks of the cell's batch (the engine's), when the executor is made: a negative seed
        # would fail only at the first throw, in NumPy's words
        checked = check_engine_options(n_jobs=n_jobs, seed=seed)
        check_cell_params(params)
        check_engine_options(on_unreachable=on_unreachable)
        self.n_jobs, self.seed, self.params = checked["n_jobs"], checked["seed"], params
        self.camera, self.on_unreachable = bool(check_bool(camera, "camera")), on_unreachable  # "no" is truthy

    def dataset_metadata(self) -> dict[str, Any]:
        """``{"cell_seed": seed}``: the seed of the throws' variation (a data set's ``seed`` is its design's)."""
        return {"cell_seed": self.seed}

    def cell_batch(self, R: np.ndarray, beta: np.ndarray, h: np.ndarray, *, task: ThrowingTask,
                   enforce_box: bool = True, seed: int | None = None,
                   on_unreachable: Literal["raise", "nan"] | None = None) -> CellBatchResult:
        """The cell's own record of the throws (release instants, holder state, camera reading)."""
        return simulate_cell_throws(R, beta, h, task, params=self.params, n_jobs=self.n_jobs,
                                    seed=self.seed if seed is None else seed, camera=self.camera,
                                    enforce_box=enforce_box, on_unreachable=on_unreachable or self.on_unreachable)

    def throw_batch(self, R: np.ndarray, beta: np.ndarray, h: np.ndarray, *, task: ThrowingTask,
                    enforce_box: bool = True, seed: int | None = None) -> ThrowResult:
        return self.cell_batch(R, beta, h, task=task, enforce_box=enforce_box, seed=seed).to_throw_result()

    def _throws_to_execute(self, R: np.ndarray, beta: np.ndarray, h: np.ndarray, task: ThrowingTask,
                           seed: int) -> ThrowResult:
        R, beta, h = check_meta(R, beta, h, task.config.box)
        return self.cell_batch(R, beta, h, task=task, seed=seed, on_unreachable="nan").to_throw_result()

    def __repr__(self) -> str:
        return (f"RobotCellExecutor(n_jobs={self.n_jobs!r}, seed={self.seed!r}, camera={self.camera!r}, "
                f"on_unreachable={self.on_unreachable!r})")


def _engine_throw_result(batch: EngineBatchResult) -> ThrowResult:
    """The engine's batch as a ThrowResult with the engine's reason for each throw it did not simulate."""
    res = batch.to_throw_result()
    # the engine's reason of a simulated throw is the arm check's finding, not why it failed
    reason = tuple("" if ok or done else str(why) for ok, done, why in zip(res.ok, batch.ok, batch.reason))
    return replace(res, reason=reason)


def executor_for(flight: str, *, n_jobs: int = 1, **options: Any) -> ThrowExecutor:
    """The executor a flight name stands for (as on the command line: ``--flight mujoco``).

    Parameters
    ----------
    flight : str
        One of :data:`EXECUTOR_NAMES`: a flight model of :mod:`.flight` gives a
        :class:`FlightExecutor`, ``"mujoco"`` a :class:`MujocoThrowCell`, ``"cell"`` a
        :class:`RobotCellExecutor`.
    n_jobs : int
        Worker processes for an executor that throws one ball at a time (the engine, the
        robot cell); the vectorised flight models have no use for it and ignore it.
    **options
        The executor's options (:class:`MujocoThrowCell`'s ``release``, ``release_jitter_s``,
        ``seed``, ...; :class:`RobotCellExecutor`'s ``seed``, ``params``, ``camera``, ...);
        a flight model takes none.

    Raises
    ------
    ValidationError
        ``flight`` names no executor (the message lists the choices), or an option does not
        belong to it.
    """
    if not isinstance(flight, str):
        raise ValidationError(f"flight must be one of {', '.join(EXECUTOR_NAMES)}; got {flight!r}")
    check_flight(flight, EXECUTOR_NAMES)
    if flight == ENGINE_FLIGHT:
        return MujocoThrowCell(n_jobs=n_jobs, **options)
    if flight == CELL_FLIGHT:
        return RobotCellExecutor(n_jobs=n_jobs, **options)
    if options:
        raise ValidationError(f"the flight model {flight!r} takes no options, got {sorted(options)}")
    return FlightExecutor(flight)


def resolve_executor(flight: str, executor: ThrowExecutor | None, *, n_jobs: int = 1) -> ThrowExecutor:
    """The executor of a call that takes either a flight name or an executor (not both).

    ``flight`` is ignored when it is the default ``"ballistic"`` or the executor's own name;
    another name beside an executor, or ``n_jobs`` beside one (it is the executor's option),
    is refused rather than silently dropped.
    """
    if executor is None:
        return executor_for(flight, n_jobs=n_jobs)
    if not isinstance(executor, ThrowExecutor):
        raise ValidationError(f"executor must be a ThrowExecutor (FlightExecutor, MujocoThrowCell or a subclass "
                              f"of ThrowExecutor), got {type(executor).__name__}")
    if flight not in ("ballistic", executor.name):
        raise ValidationError(f"give a flight name or an executor, not both: flight={flight!r} "
                              f"with executor {executor.name!r}")
    if n_jobs != 1:
        raise ValidationError(f"n_jobs={n_jobs!r} with an executor: worker processes are the executor's option "
                              "(MujocoThrowCell(n_jobs=...))")
    return executor


def _throw_layout(task: Any) -> tuple[ThrowingTask, tuple[int, int, int], tuple[int, int]]:
    """The ThrowingTask to throw with, the SI columns of (R, beta, h) and those of (r, alpha)."""
    if isinstance(task, ThrowingTask):
        return task, (0, 1, 2), (0, 1)
    if not isinstance(task, Task):
        raise ValidationError(f"task must be a Task or a ThrowingTask, got {type(task).__name__}")
    meta_names, task_names = tuple(task.meta_space.names), tuple(task.task_space.names)
    if sorted(meta_names) != sorted(META_COLUMNS) or sorted(task_names) != sorted(TASK_COLUMNS):
        raise ValidationError(
            f"task {task.name!r} is not a throw: a throw executor needs meta parameters {list(META_COLUMNS)} and "
            f"task parameters {list(TASK_COLUMNS)}, got {list(meta_names)} and {list(task_names)}"
        )
    throwing = next((v for a in _THROWING_ATTRS if isinstance(v := getattr(task, a, None), ThrowingTask)), None)
    return (throwing or default_task(),
            tuple(meta_names.index(c) for c in META_COLUMNS),  # type: ignore[return-value]
            tuple(task_names.index(c) for c in TASK_COLUMNS))
