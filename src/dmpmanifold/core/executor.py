"""Executors: what runs a task's meta parameters and measures the outcome.

The method needs tuples (meta parameters, task parameters). Where they come from is not the
task's business: a task says what its parameters mean, an *executor* is given to it and runs
them. :class:`ForwardExecutor` runs the task's own forward model (its analytic physics); a
simulated cell (the throw's and the strike's MuJoCo cells) or a driver of a real robot is
another executor with the same interface. Data sets, the study and the run-time check take
an executor, never a flight model by name.

An executor returns the task parameters in SI, one row per run, and NaN where a run has no
outcome (the ball never landed, the arm stopped on a joint limit): such rows are the
executor's to report and the caller's to drop, never a silent guess. An executor that knows
why a run has no outcome says so through :meth:`Executor.execute_with_reasons` (optional: the
default gives no reasons); :func:`execute_table` counts the dropped runs by
:meth:`Executor.reason_class` in ``df.attrs["failures"]``.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence
from typing import Any

import numpy as np
import pandas as pd

from .._validation import as_float_array
from ..errors import ValidationError
from .task import Task, checked_outcomes, refuse_nonfinite_rows

__all__ = ["NO_REASON", "Executor", "ForwardExecutor", "execute_table", "meta_matrix"]

NO_REASON: str = "no reason given"
"""The class of a failed run whose reason is empty (:meth:`Executor.reason_class`)."""


class Executor(ABC):
    """Runs meta parameters of a task and measures its task parameters.

    Subclasses set ``name`` (shown in tables' metadata) and implement :meth:`execute`. One that
    knows why a run has no outcome also overrides :meth:`execute_with_reasons` (and, when its
    reasons carry per-run details, :meth:`reason_class`); the failed runs of one that does not
    are only counted, as before reasons existed.
    """

    name: str = "executor"

    @abstractmethod
    def execute(self, task: Task, meta_si: np.ndarray, *, seed: int = 0) -> np.ndarray:
        """Run each row of ``meta_si`` ((n, m), SI) on ``task``; the outcomes ((n, k), SI).

        A row whose run has no outcome is NaN. ``seed`` seeds every random draw of the
        execution (noise, jitter), so the same seed gives the same numbers.
        """

    def execute_with_reasons(self, task: Task, meta_si: np.ndarray, *,
                             seed: int = 0) -> tuple[np.ndarray, Sequence[str] | None]:
        """:meth:`execute` and why each run without an outcome has none: ``(outcomes, reasons)``.

        Parameters
        ----------
        task, meta_si, seed
            As :meth:`execute`.

        Returns
        -------
        outcomes : ndarray, shape (n, k)
            As :meth:`execute` (SI, NaN rows without an outcome).
        reasons : sequence of str, length n, or None
            Why each run has no outcome, in the executor's words (``""`` where it has one, and
            where a failed run's executor cannot say: its class is :data:`NO_REASON`); None (this
            default, :meth:`execute`'s outcomes alone) when the executor does not say.
        """
        return self.execute(task, meta_si, seed=seed), None

    def reason_class(self, reason: str) -> str:
        """The short class of a failed run's ``reason``, to count failures by.

        The reason up to its first ``": "`` (its details after it: ``"the camera found no ball:
        blob of 3 px"``); an empty one is :data:`NO_REASON`. An executor whose reasons carry
        per-run numbers in another form overrides this.
        """
        text = " ".join(str(reason).split())
        return text.split(": ", 1)[0] if text else NO_REASON


class ForwardExecutor(Executor):
    """The task's own forward model (``task.outcomes``, batched where the task has it): no noise, no seed."""

    name = "forward"

    def execute(self, task: Task, meta_si: np.ndarray, *, seed: int = 0) -> np.ndarray:
        if not task.has_forward:
            raise ValidationError(f"task {task.name!r} has no forward model: give its data an executor "
                                  "(a simulated cell or a robot) or measured tuples")
        # meta_matrix refuses NaN by name (naming the task): no second check in outcomes
        out = np.asarray(checked_outcomes(task, meta_matrix(task, meta_si)), dtype=np.float64)  # (n, k) SI
        return out


def meta_matrix(task: Task, meta_si: Any, name: str = "meta_si", *, si: bool = True) -> np.ndarray:
    """``meta_si`` as a finite float array (n, m) for ``task`` (one row may come as (m,)); an
    executor's first check of its input, refusing a wrong shape or NaN by name. ``si`` False:
    the values are a table's, in its units (the NaN message then uses the table's names).

    Strings, booleans (also one among numbers, ``[0.6, 0.1, True]``) and complex numbers are
    refused as ``name`` (the caller's argument), not cast.
    """
    # NaN is left to refuse_nonfinite_rows, whose message names the task and the row
    arr = as_float_array(meta_si, name, allow_nonfinite=True)
    if arr.ndim == 1:
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[1] != len(task.meta_space):
        raise ValidationError(f"meta parameters of {task.name!r} must have shape (n, {len(task.meta_space)}) "
                              f"({', '.join(task.meta_space.names)}), got {np.shape(meta_si)}")
    refuse_nonfinite_rows(task, arr, name, si=si)
    return arr


def execute_table(task: Task, meta: Any, executor: Executor | None = None, *, seed: int = 0,
                  drop_failed: bool = True) -> pd.DataFrame:
    """A data table from running a design: meta columns, then task columns, in table units.

    The meta columns hold the design's values as given (as floats); only the run sees them
    converted to SI. The task columns are the executor's SI outcomes in the names' units.

    Parameters
    ----------
    task : Task
    meta : DataFrame with the meta columns, or array (n, m) in table units
    executor : Executor, optional
        Default :class:`ForwardExecutor` (the task's own physics).
    seed : int
        Passed to the executor.
    drop_failed : bool
        Drop the runs with no outcome (default); their count is in ``df.attrs["n_failed"]``.

    Returns
    -------
    DataFrame
        The meta columns, then the task columns. ``attrs``: ``executor`` (its name),
        ``n_failed``, and when some run had no outcome and the executor gave reasons
        (:meth:`Executor.execute_with_reasons`) ``failures``, those runs by
        :meth:`Executor.reason_class` in the order of their first run: ``{class: {"count",
        "first_run" (its row in the design), "first_<meta name>" (its values, table units),
        "first_reason" (its full reason)}}``.

    Raises
    ------
    ValidationError
        Not an Executor; a bad design (shape, NaN, booleans or strings); an executor that
        returned another shape, or reasons that are not one string per run.
    """
    executor = ForwardExecutor() if executor is None else executor
    if not isinstance(executor, Executor):
        raise ValidationError(f"executor must be an Executor, got {type(executor).__name__}")
    ms, ts = task.meta_space, task.task_space
    values = meta
    if isinstance(meta, pd.DataFrame):
        values = meta[list(ms.names)].to_numpy()
        if values.dtype.kind not in "iuf":
            # a column of bools or of numeric strings, which to_numpy(dtype=float) would cast: named
            for c in ms.names:
                as_float_array(meta[c].to_numpy(), f"meta column {c!r}", allow_nonfinite=True)
    meta_table = meta_matrix(task, values, "meta", si=False)  # (n, m) table units
    meta_si = ms.to_si(meta_table)  # (n, m) SI
    result = executor.execute_with_reasons(task, meta_si, seed=seed)
    if not (isinstance(result, tuple) and len(result) == 2):
        raise ValidationError(f"executor {executor.name!r}: execute_with_reasons must return (outcomes, reasons), "
                              f"got {type(result).__name__}")
    reached = np.asarray(result[0], dtype=np.float64)  # (n, k) SI
    if reached.shape != (meta_si.shape[0], len(ts)):
        raise ValidationError(f"executor {executor.name!r} returned shape {reached.shape}, "
                              f"expected ({meta_si.shape[0]}, {len(ts)})")
    given = result[1] is not None
    reasons = _checked_reasons(executor, result[1], meta_si.shape[0])  # (n,) str
    ok = np.all(np.isfinite(reached), axis=1)
    # a failed run's infinity must not reach from_si: nan_to_num made it 1.8e308, whose
    # conversion to degrees warned "overflow encountered in divide" for a run already dropped
    task_values = np.where(ok[:, None], ts.from_si(np.where(ok[:, None], reached, 0.0)), np.nan)  # (n, k)
    # the design's own numbers, not from_si(meta_si): degrees through radians and back came out
    # 1 ulp off (psi_deg -29.999999999999996 for -30), so a filter or a join on the design missed
    df = pd.DataFrame(np.column_stack([meta_table, task_values]),
                      columns=[*ms.names, *ts.names])
    if drop_failed:
        df = df[ok].reset_index(drop=True)
    df.attrs["n_failed"] = int((~ok).sum())
    df.attrs["executor"] = executor.name
    if given and not ok.all():
        # only then, as the throw's: a complete table's attrs, and those of an executor that
        # gives no reasons, stay as they were (pyarrow writes attrs into a Parquet file's schema)
        df.attrs["failures"] = _failures(executor, ms.names, meta_table, ~ok, reasons)
    return df


def _checked_reasons(executor: Executor, reasons: Any, n: int) -> list[str]:
    """An executor's reasons as ``n`` strings (``""`` for each run when it gave None)."""
    if reasons is None:
        return [""] * n
    if isinstance(reasons, np.ndarray) and reasons.ndim == 1:
        reasons = reasons.tolist()  # an array of text (np.str_ is a str), as a list or a tuple
    if isinstance(reasons, (str, bytes)) or not isinstance(reasons, Sequence):
        got = type(reasons).__name__
    elif len(reasons) != n:
        got = f"{len(reasons)} item(s)"
    else:
        bad = next((k for k, r in enumerate(reasons) if not isinstance(r, str)), None)
        if bad is None:
            return list(reasons)
        got = f"a {type(reasons[bad]).__name__} for run {bad}"
    raise ValidationError(f"executor {executor.name!r}: reasons must be None or one string per run ({n}), got {got}")


def _failures(executor: Executor, names: Sequence[str], meta_table: np.ndarray, failed: np.ndarray,
              reasons: list[str]) -> dict[str, dict[str, Any]]:
    """The failed runs by :meth:`Executor.reason_class`, in the order of their first run."""
    out: dict[str, dict[str, Any]] = {}
    for i in np.flatnonzero(failed):
        cls = str(executor.reason_class(reasons[i])) or NO_REASON
        if cls in out:
            out[cls]["count"] += 1
            continue
        first = {f"first_{name}": float(v) for name, v in zip(names, meta_table[i])}
        out[cls] = {"count": 1, "first_run": int(i), **first, "first_reason": reasons[i]}
    return out
