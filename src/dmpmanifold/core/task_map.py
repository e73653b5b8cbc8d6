"""The learned map of any task: task parameters -> meta parameters, saved with its task.

Inputs are the task parameters and outputs the meta parameters, both in their table units
(``phi_deg`` in degrees), as the estimators are fitted on tables; conversion to SI happens
at the landmark rule. The model bundle embeds the task (a file task whole, a Python task by
its registered name) and the training inputs (the support the adapter refuses outside of).
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any, Mapping

import numpy as np
import pandas as pd
from sklearn.base import clone

from .._validation import model_array
from ..errors import ModelFileError, ValidationError
from ..estimators._base import (MapEstimatorMixin, clone_regressor, estimator_class, fit_regressor,
                               split_settings, unsavable_text)
from ..estimators.kernel import DEFAULT_MAP_PARAMS, KernelEstimator
from ..estimators.methods import METHODS, estimator_for
from ..persistence import MAX_MODEL_JSON_BYTES, MODEL_JSON, json_record, load_bundle, save_bundle
from .file_task import FileTask
from .support import check_spans_region
from .task import Task, check_task, get_task

__all__ = ["TaskMap", "KIND", "is_task_model"]

KIND = "TaskMap"
_FORMAT_VERSION = 1


def is_task_model(path: str | os.PathLike) -> bool:
    """Whether ``path`` holds a :class:`TaskMap` bundle (False for a throw model or anything else)."""
    p = Path(path) / MODEL_JSON
    try:
        if p.stat().st_size > MAX_MODEL_JSON_BYTES:
            return False
        record = json.loads(p.read_text(encoding="utf-8"))
    except (OSError, ValueError, UnicodeDecodeError, RecursionError):
        return False
    return isinstance(record, dict) and record.get("kind") == KIND


def task_table_rows(task: Task, table: Any, source: str = "data") -> tuple[np.ndarray, np.ndarray]:
    """A data table of ``task`` as its rows ``(X, Y)``: task parameters (n, k) and meta
    parameters (n, m), in table units, checked as :meth:`TaskMap.fit` and
    :func:`~dmpmanifold.core.evaluation.evaluate_task_map` both read them.

    Raises
    ------
    ValidationError
        Not a DataFrame, the task's own check (:meth:`Task.check_data`: a missing column, and
        for a file task an undeclared one), booleans, NaN, or a value outside its declared
        bounds (a unit slip: millimetres in a ``_m`` column).
    """
    if not isinstance(table, pd.DataFrame):  # before the task's own check, which reads table.columns
        raise ValidationError(f"{source}: expected a pandas DataFrame, got {type(table).__name__}")
    task.check_data(table, source)
    return task.task_space.check(table, source, bounds=True), task.meta_space.check(table, source, bounds=True)


class TaskMap:
    """Task -> meta map of a :class:`~dmpmanifold.core.task.Task` (scikit-learn style).

    Parameters
    ----------
    task : Task
    estimator : str or estimator, default="kernel"
        ``"kernel"``: :class:`~dmpmanifold.estimators.kernel.KernelEstimator` with the
        default map's settings (input groups, sigmas and warps by 5-fold validation on the
        training rows); another name of ``dmpmanifold fit --method``; or an unfitted
        estimator instance: a map estimator of :mod:`dmpmanifold.estimators`, or any
        scikit-learn regressor (``fit``/``predict``, clonable by :func:`sklearn.base.clone`),
        a :class:`~sklearn.pipeline.Pipeline` included. It is fitted on the task parameters
        (n, k) against all m meta parameters at once (table units); a single-output regressor
        goes in :class:`~sklearn.multioutput.MultiOutputRegressor`. Only the maps of
        :mod:`dmpmanifold.estimators` can be saved (:meth:`save`).
    random_state : int, default=0

    Attributes
    ----------
    estimator_ : estimator
        The fitted map.
    train_inputs_ : ndarray of shape (n, k)
        Task parameters of the training rows (table units).
    info_ : dict
    """

    def __init__(self, task: Task, estimator: Any = "kernel", random_state: int = 0) -> None:
        if not isinstance(task, Task):
            raise ValidationError(f"task must be a Task, got {type(task).__name__}")
        check_task(task)
        self.task = task
        self.estimator = estimator
        self.random_state = random_state

    # ------------------------------------------------------------------ settings
    def get_params(self, deep: bool = True) -> dict[str, Any]:
        """The settings (scikit-learn's ``get_params``): ``task``, ``estimator``, ``random_state``,
        and with ``deep`` the estimator's own as ``estimator__<name>`` (for an instance)."""
        out = {"task": self.task, "estimator": self.estimator, "random_state": self.random_state}
        if deep and hasattr(self.estimator, "get_params") and not isinstance(self.estimator, type):
            out.update((f"estimator__{k}", v) for k, v in self.estimator.get_params(deep=True).items())
        return out

    def set_params(self, **params: Any) -> "TaskMap":
        """Set settings by :meth:`get_params`'s names (``estimator__<name>`` for the estimator's own);
        the map is refitted by the next :meth:`fit`.

        Raises
        ------
        ValidationError
            A name that is no setting, a task that is not a Task, or ``estimator__<name>`` on an
            estimator given by method name.
        """
        own, nested = split_settings(params, ("task", "estimator", "random_state"), "TaskMap")
        # every check before anything is set: a refused call leaves the map as it was
        if "task" in own:
            if not isinstance(own["task"], Task):
                raise ValidationError(f"task must be a Task, got {type(own['task']).__name__}")
            check_task(own["task"])
        estimator = own.get("estimator", self.estimator)
        if nested and (not hasattr(estimator, "set_params") or isinstance(estimator, type)):
            raise ValidationError(f"estimator {estimator!r} has no settings of its own to set "
                                  f"({', '.join(sorted(nested))}); pass an estimator instance")
        for name, value in own.items():
            setattr(self, name, value)
        if nested:
            self.estimator.set_params(**nested)
        return self

    def __sklearn_clone__(self) -> "TaskMap":
        """An unfitted map with the same settings (what :func:`sklearn.base.clone` returns): the
        estimator cloned, the task shared (it holds settings, never fitted state)."""
        est = self.estimator
        return type(self)(self.task, est if isinstance(est, str) else clone(est, safe=False), self.random_state)

    @property
    def inputs(self) -> tuple[str, ...]:
        return self.task.task_space.names

    @property
    def outputs(self) -> tuple[str, ...]:
        return self.task.meta_space.names

    def _make_estimator(self) -> Any:
        if isinstance(self.estimator, str):
            if self.estimator == "kernel":
                return KernelEstimator(**DEFAULT_MAP_PARAMS, random_state=self.random_state)
            if self.estimator not in METHODS:
                raise ValidationError(f"estimator must be one of {', '.join(METHODS)} or an estimator, got {self.estimator!r}")
            return estimator_for(self.estimator, random_state=self.random_state)
        if isinstance(self.estimator, MapEstimatorMixin):
            return clone(self.estimator)
        return clone_regressor(self.estimator)

    def _fit_estimator(self, est: Any, X: np.ndarray, Y: np.ndarray, source: str) -> None:
        """``est.fit(X, Y)``, and for an estimator from outside :mod:`dmpmanifold.estimators` a
        check that it predicts one finite row of the m meta parameters per input row."""
        if isinstance(est, MapEstimatorMixin):
            est.fit(X, Y)
        else:
            fit_regressor(est, X, Y, self.outputs, source)

    def fit(self, table: pd.DataFrame, info: Mapping[str, Any] | None = None, source: str = "data") -> "TaskMap":
        """Fit on a table holding every meta and task parameter (table units, within their bounds).

        Parameters
        ----------
        table : pandas.DataFrame
        info : mapping, optional
            Recorded with the model; what a model file can hold (dicts with string keys,
            lists, strings, booleans, None and finite numbers; NumPy scalars are converted).
        source : str
            Named in errors (a file name).

        Raises
        ------
        ValidationError
            A missing column, booleans, NaN, a value out of its declared bounds, too few rows,
            task parameters that span no region (a column with one value, or every row in
            one plane: :func:`~dmpmanifold.core.support.check_spans_region`), or an ``info``
            a model file cannot hold (the message names the entry).
        """
        if info is not None and not isinstance(info, Mapping):
            raise ValidationError(f"info must be a mapping or None, got {type(info).__name__}")
        # checked now rather than at save, where NaN would fail inside json with no key named
        info = json_record(dict(info or {}), "info")
        X, Y = task_table_rows(self.task, table, source)
        if len(X) < 2 * (X.shape[1] + 1):
            raise ValidationError(f"{source}: {len(X)} rows are too few to learn a map of {X.shape[1]} inputs "
                                  f"(need at least {2 * (X.shape[1] + 1)})")
        # rows can be many and still one point (the same trial repeated): the support adapt
        # plans in must be a region
        check_spans_region(X, self.task.task_space.names, source)
        est = self._make_estimator()
        self._fit_estimator(est, X, Y, source)
        self.estimator_ = est
        self.train_inputs_ = X
        self.train_outputs_ = Y
        self.info_ = dict(info or {})
        return self

    def _check_fitted(self) -> None:
        if not hasattr(self, "estimator_"):
            raise ValidationError("this TaskMap is not fitted; call fit first")

    def predict(self, X: Any) -> np.ndarray:
        """Meta parameters (table units, (n, m)) for task parameters (table, mapping or array (n, k)).

        Raises
        ------
        ValidationError
            Not fitted; no rows; a malformed table; an array that is not finite real numbers
            with one column per task parameter.
        """
        self._check_fitted()
        if isinstance(X, Mapping):
            A = self.task.task_space.values_from_mapping(X)[None, :]
        else:
            # checked here: scikit-learn's messages ("Found array with 0 sample(s)", "could not
            # convert string to float") name neither the argument nor the task's parameters
            A = self.task.task_space.rows(X, "X")  # (n, k); a DataFrame by name
            if A.size == 0:
                raise ValidationError(f"no targets: X is empty (shape {np.shape(X)})")
        Y = np.asarray(self.estimator_.predict(A), dtype=np.float64)
        return Y.reshape(len(A), -1)

    def predict_row(self, x: np.ndarray) -> np.ndarray:
        """Meta parameters (table units, (m,)) of one checked row of task parameters ((k,), table units).

        The run-time path of :class:`~dmpmanifold.core.adapter.TaskAdapter`: an estimator with
        a lean ``predict_floats`` or ``predict_one`` (the kernel map: scalar arithmetic, or
        NumPy without scikit-learn's input validation, which costs more than the prediction
        itself) uses it; the numbers are :meth:`predict`'s, to round-off.
        """
        est = self.estimator_
        if hasattr(est, "predict_floats"):
            return np.array(est.predict_floats(x.tolist()), dtype=np.float64)
        if hasattr(est, "predict_one"):
            return np.asarray(est.predict_one(x), dtype=np.float64).reshape(-1)
        return np.asarray(est.predict(x[None, :]), dtype=np.float64).reshape(-1)

    def predict_meta(self, target: Mapping[str, float] | None = None, /, **named: float) -> dict[str, float]:
        """``{meta name: value}`` (table units) for one target given by name."""
        values = dict(target or {}, **named)
        return self.task.meta_space.as_dict(self.predict(values)[0])

    # ------------------------------------------------------------------ files
    def save(self, path: str | os.PathLike) -> Path:
        """Write a model folder (JSON + npz, no pickle) holding the task and the map.

        Raises
        ------
        ValidationError
            Not fitted, or the estimator is not a map of :mod:`dmpmanifold.estimators` (a
            scikit-learn Pipeline, say): its fitted state has no file form but a pickle, which
            model files never are. Nothing is written.
        """
        self._check_fitted()
        if not isinstance(self.estimator_, MapEstimatorMixin):
            raise ValidationError(unsavable_text("TaskMap", self.estimator_))
        task_rec, task_arrays = self.task.to_record()
        est_meta, est_arrays = self.estimator_._bundle_parts()
        meta = {
            "task": task_rec,
            "estimator_kind": type(self.estimator_).__name__,
            "estimator_format_version": int(self.estimator_._format_version),
            "estimator": est_meta,
            "random_state": int(self.random_state) if isinstance(self.random_state, (int, np.integer)) else None,
            "info": json.loads(json.dumps(self.info_, default=str)),
        }
        arrays = {f"task__{k}": v for k, v in task_arrays.items()}
        arrays.update({f"est__{k}": v for k, v in est_arrays.items()})
        arrays["train_inputs"] = self.train_inputs_
        arrays["train_outputs"] = self.train_outputs_
        return save_bundle(path, KIND, _FORMAT_VERSION, meta, arrays)

    @classmethod
    def load(cls, path: str | os.PathLike) -> "TaskMap":
        """Load a folder written by :meth:`save`; anything else is a ModelFileError naming it.

        The loaded map's ``estimator`` is the saved estimator's settings, unfitted: :meth:`fit`
        refits with the saved hyper-parameters, and :func:`sklearn.base.clone` gives an unfitted
        map with them."""
        if not is_task_model(path) and (Path(path) / MODEL_JSON).is_file():
            raise ModelFileError(f"{path} is not a task model (written by `dmpmanifold fit --task`); "
                                 "a throw model takes --r-m/--alpha-deg")
        meta, arrays, _ = load_bundle(path, KIND, _FORMAT_VERSION)
        # np.asarray(..., float) below would cast what fit never writes: "1.0" strings, booleans,
        # complex numbers (their imaginary part dropped with only a ComplexWarning)
        for key in ("train_inputs", "train_outputs", *sorted(k for k in arrays if k.startswith("task__"))):
            model_array(arrays, key, path)
        try:
            task_rec = meta["task"]
            task_arrays = {k[len("task__"):]: v for k, v in arrays.items() if k.startswith("task__")}
            if task_rec.get("source") == "file":
                task = FileTask.from_record(task_rec, task_arrays, path)
            elif task_rec.get("source") == "registered":
                options = task_rec.get("options", {})
                if not isinstance(options, dict) or not all(
                        isinstance(k, str) and isinstance(v, (str, int, float, bool)) for k, v in options.items()):
                    raise ModelFileError(f"{path}: field 'task.options' must map names to JSON scalars, got {options!r}")
                try:
                    task = get_task(task_rec["name"], **options)
                except TypeError as exc:  # options the task's factory does not take
                    raise ModelFileError(f"{path}: task {task_rec['name']!r} cannot be rebuilt with {options} ({exc})") from None
                except ValidationError as exc:
                    raise ModelFileError(f"{path}: {exc}") from None
                # save records every option (Task.to_record): one left out came back as its
                # default, e.g. a library member's map rebuilt on another member's typical throw
                rebuilt = task.options()
                missing = sorted(set(rebuilt) - set(options)) if isinstance(rebuilt, dict) else []
                if missing:
                    defaults = ", ".join(f"{k}={rebuilt[k]!r}" for k in missing)
                    raise ModelFileError(f"{path}: field 'task.options' lacks {', '.join(map(repr, missing))}, which a "
                                         f"saved {task_rec['name']!r} model records; refusing to rebuild the task "
                                         f"with the default ({defaults})")
            else:
                raise ModelFileError(f"{path}: unknown task source {task_rec.get('source')!r}")
            est_cls = estimator_class(meta["estimator_kind"])
            if meta.get("estimator_format_version") != est_cls._format_version:
                raise ModelFileError(f"{path}: estimator format_version {meta.get('estimator_format_version')!r} "
                                     f"is not {est_cls._format_version}")
            est_arrays = {k[len("est__"):]: v for k, v in arrays.items() if k.startswith("est__")}
            est = est_cls._from_bundle(meta["estimator"], est_arrays, path)
            X = np.asarray(arrays["train_inputs"], dtype=np.float64)
            Y = np.asarray(arrays["train_outputs"], dtype=np.float64)
        except (KeyError, TypeError, AttributeError) as exc:
            raise ModelFileError(f"{path}: model fields malformed ({exc})") from None
        k, m = len(task.task_space), len(task.meta_space)
        if X.ndim != 2 or X.shape[1] != k or Y.shape != (X.shape[0], m) or est.n_features_in_ != k:
            raise ModelFileError(f"{path}: training arrays do not match the task's {k} task and {m} meta parameters")
        if not (np.all(np.isfinite(X)) and np.all(np.isfinite(Y))):
            raise ModelFileError(f"{path}: training arrays hold NaN or infinity")
        if X.shape[0] < 1:
            raise ModelFileError(f"{path}: array 'train_inputs' has no rows")
        # the adapter's support is the hull of train_inputs, and fit gave the estimator the same
        # rows: their ranges agree, so an edit cannot widen the support alone (a target far
        # outside the training data was planned, with meta parameters outside the task's box)
        span = est.input_max_ - est.input_min_
        slack = 1e-9 * np.where(span > 0, span, 1.0)
        if not (np.all(np.abs(X.min(axis=0) - est.input_min_) <= slack)
                and np.all(np.abs(X.max(axis=0) - est.input_max_) <= slack)):
            raise ModelFileError(f"{path}: array 'train_inputs' and the estimator's input_min/input_max disagree "
                                 "(the training range was edited)")
        rs = meta.get("random_state")
        # the estimator is the saved one's settings, unfitted (scikit-learn's convention: a loaded
        # estimator keeps its hyper-parameters), so that fit and clone refit with them
        obj = cls(task, clone(est), rs if isinstance(rs, int) else 0)
        obj.estimator_, obj.train_inputs_, obj.train_outputs_ = est, X, Y
        obj.info_ = dict(meta.get("info") or {})
        return obj
