"""Errors of a task->meta map: meta parameters against truth, and task parameters by re-throwing.

Paper Section 4.5: radii by the mean scaled absolute error (MSAE, Eq. 8), angles by the mean
absolute error (MAE, Eq. 7). The task error needs one more execution: the planned throw (the
map's meta parameters) is simulated again and its landing compared with the target.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd

from .map import TaskMetaMap


def _mae(y_true: np.ndarray, y_pred: np.ndarray) -> float:
    return float(np.mean(np.abs(y_true - y_pred)))


def _msae(y_true: np.ndarray, y_pred: np.ndarray) -> float:
    return float(np.mean(np.abs(y_true - y_pred) / np.abs(y_true)))


def column_errors(name: str, y_true: np.ndarray, y_pred: np.ndarray) -> dict[str, float]:
    """MAE always; MSAE too for lengths (``*_m``). Angles in the column's unit (degrees)."""
    out = {"mae": _mae(y_true, y_pred)}
    if name.endswith("_m"):
        out["msae"] = _msae(y_true, y_pred)
    return out


def meta_errors(model: TaskMetaMap, table: pd.DataFrame) -> dict[str, dict[str, float]]:
    """Per-output errors of the predicted meta parameters against the table's true ones."""
    pred = model.predict_table(table)
    return {c: column_errors(c, table[c].to_numpy(float), pred[c].to_numpy(float)) for c in model.outputs}


def task_errors(model: TaskMetaMap, table: pd.DataFrame, flight: str, task: Any = None) -> dict[str, Any]:
    """Re-throw the map's plans for the table's targets and compare the landings with them.

    Returns MSAE of r, MAE of alpha (degrees), and how many planned endpoints fell outside the
    meta box (they are still thrown: the motion model is defined there).
    """
    from ..task.simulate import simulate_throws

    r = table["r_m"].to_numpy(float)
    alpha = np.deg2rad(table["alpha_deg"].to_numpy(float))
    h = table["h_m"].to_numpy(float) if "h_m" in model.inputs else None
    R, beta, h_plan, inside = model.predict_meta(r, alpha, h)
    res = simulate_throws(R, beta, h_plan, flight=flight, task=task, enforce_box=False)
    from ..task.throw import default_task

    box = (task or default_task()).config.box
    outside = (
        (R < box["R_m"][0]) | (R > box["R_m"][1])
        | (np.rad2deg(beta) < box["beta_deg"][0]) | (np.rad2deg(beta) > box["beta_deg"][1])
        | (h_plan < box["h_m"][0]) | (h_plan > box["h_m"][1])
    )
    return {
        "r_m": {"msae": _msae(r, res.r), "mae": _mae(r, res.r)},
        "alpha_deg": {"mae": _mae(np.rad2deg(alpha), np.rad2deg(res.alpha))},
        "n": int(len(r)),
        "n_plans_outside_box": int(outside.sum()),
        "n_targets_outside_support": int((~inside).sum()),
        "flight": flight,
    }
