"""Executors: what runs a task's meta parameters and measures the outcome.

The method needs tuples (meta parameters, task parameters). Where they come from is not the
task's business: a task says what its parameters mean, an *executor* is given to it and runs
them. :class:`ForwardExecutor` runs the task's own forward model (its analytic physics); a
simulated cell (the throw's and the strike's MuJoCo cells) or a driver of a real robot is
another executor with the same interface. Data sets, the study and the run-time check take
an executor, never a flight model by name.

An executor returns the task parameters in SI, one row per run, and NaN where a run has no
outcome (the ball never landed, the arm stopped on a joint limit): such rows are the
executor's to report and the caller's to drop, never a silent guess.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Any

import numpy as np
import pandas as pd

from .._validation import as_float_array
from ..errors import ValidationError
from .task import Task, checked_outcomes, refuse_nonfinite_rows

__all__ = ["Executor", "ForwardExecutor", "execute_table", "meta_matrix"]


class Executor(ABC):
    """Runs meta parameters of a task and measures its task parameters.

    Subclasses set ``name`` (shown in tables' metadata) and implement :meth:`execute`.
    """

    name: str = "executor"

    @abstractmethod
    def execute(self, task: Task, meta_si: np.ndarray, *, seed: int = 0) -> np.ndarray:
        """Run each row of ``meta_si`` ((n, m), SI) on ``task``; the outcomes ((n, k), SI).

        A row whose run has no outcome is NaN. ``seed`` seeds every random draw of the
        execution (noise, jitter), so the same seed gives the same numbers.
        """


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
    reached = np.asarray(executor.execute(task, meta_si, seed=seed), dtype=np.float64)  # (n, k) SI
    if reached.shape != (meta_si.shape[0], len(ts)):
        raise ValidationError(f"executor {executor.name!r} returned shape {reached.shape}, "
                              f"expected ({meta_si.shape[0]}, {len(ts)})")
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
    return df
