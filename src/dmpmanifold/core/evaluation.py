"""Per-parameter errors of a task map on a test table, the measure chosen by the unit.

Angles and unitless values: MAE (paper Eq. 7) in the parameter's unit. Lengths, times and
speeds: the mean relative error ``mean(|y - y_hat| / |y|)`` (Eq. 8, a fraction; None when a
true value is 0) and the MAE. With a forward model the task parameters reached by the
predicted meta parameters are scored the same way against the table's targets, over the rows
that have an outcome: a map's answer the task refuses as outside its domain, or for which its
forward model gives none, is listed in ``rows_without_outcome`` instead.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd

from ..errors import OutOfRangeError
from .spaces import ParameterSpace
from .task_map import TaskMap, task_table_rows

__all__ = ["parameter_errors", "evaluate_task_map"]


def parameter_errors(space: ParameterSpace, y_true: np.ndarray, y_pred: np.ndarray) -> dict[str, dict[str, Any]]:
    """``{name: {"kind", "unit", "mae"[, "mean_relative_error"]}}`` for (n, d) arrays in table units."""
    out: dict[str, dict[str, Any]] = {}
    for j, p in enumerate(space.parameters):
        t, e = y_true[:, j], np.abs(y_true[:, j] - y_pred[:, j])
        rec: dict[str, Any] = {"kind": p.kind, "unit": p.unit.suffix[1:], "mae": float(np.mean(e))}
        if p.unit.metric == "relative":
            rec["mean_relative_error"] = float(np.mean(e / np.abs(t))) if np.all(t != 0) else None
        out[p.name] = rec
    return out


def _outcomes(task: Any, meta_si: np.ndarray) -> np.ndarray:
    """The task's outcomes ((n, k), SI) of meta parameters ((n, m), SI), one forward call a
    row; NaN rows where the task refuses a row as outside its domain (:class:`OutOfRangeError`,
    the throw's |beta| < 90 deg) or its forward model gives no (finite) outcome."""
    out = np.full((len(meta_si), len(task.task_space)), np.nan)  # (n, k) SI
    for i, m in enumerate(meta_si):
        try:
            y = task.forward(m)
        except OutOfRangeError:
            continue
        if y is not None:
            out[i] = np.asarray(y, dtype=np.float64).reshape(len(task.task_space))
    return out


def evaluate_task_map(task_map: TaskMap, table: pd.DataFrame, source: str = "data") -> dict[str, Any]:
    """Errors of ``task_map`` on ``table`` (every meta and task column): meta, and task if forward.

    With a forward model, ``task_errors`` scores the rows whose predicted meta parameters have
    an outcome, and ``rows_without_outcome`` lists the others (0-based positions in ``table``):
    a sparse map can answer meta parameters the task cannot throw (a 2-level throw library's
    members answered h_m < 0 for most uniform test targets), which used to fail the whole
    evaluation with the task's error about values the user never gave.
    """
    task = task_map.task
    # as fit reads its training table: a test column the task does not declare (a file task
    # refuses it), or a value outside the declared bounds (a unit slip: millimetres in a _m
    # column), was scored silently, the map extrapolating into numbers that meant nothing
    X, Y = task_table_rows(task, table, source)
    P = task_map.predict(X)
    report: dict[str, Any] = {"task": task.name, "n": int(len(X)),
                              "meta_errors": parameter_errors(task.meta_space, Y, P)}
    if task.has_forward:
        ms, ts = task.meta_space, task.task_space
        reached = ts.from_si(_outcomes(task, ms.to_si(P)))  # (n, k) table units, NaN rows
        ok = np.isfinite(reached).all(axis=1)  # (n,)
        report["task_errors"] = parameter_errors(ts, X[ok], reached[ok]) if ok.any() else {}
        report["rows_without_outcome"] = np.flatnonzero(~ok).tolist()
    return report
