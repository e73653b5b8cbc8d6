"""Errors of a task->meta map: meta parameters against truth, and task parameters by re-throwing.

Paper Section 4.5: radii by the mean scaled absolute error (MSAE, Eq. 8), angles by the mean
absolute error (MAE, Eq. 7). The task error needs one more execution: the planned throw (the
map's meta parameters) is simulated again and its landing compared with the target.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd

from ...data.tables import validate_table
from ...errors import ValidationError
from ...estimators.metrics import meta_errors
from .columns import POSITIVE_COLUMNS
from .map import TaskMetaMap, warn_unit_slips


def _check(model: Any, table: Any, columns: Any, source: str = "table") -> None:
    """The same checks a data file gets, for a table handed over in Python; ``source`` (the
    data file, or ``"table"``) leads the errors and warnings."""
    if not isinstance(model, TaskMetaMap):
        raise ValidationError(f"model must be a TaskMetaMap, got {type(model).__name__}")
    if not isinstance(table, pd.DataFrame):
        raise ValidationError(f"table must be a pandas DataFrame, got {type(table).__name__}")
    validate_table(table, list(dict.fromkeys(columns)), source=source, positive=POSITIVE_COLUMNS)
    warn_unit_slips(table, columns, source=source)


def map_meta_errors(model: TaskMetaMap, table: pd.DataFrame, source: str = "table") -> dict[str, dict[str, float]]:
    """Per-output errors of the predicted meta parameters against the table's true ones.

    MAE (Eq. 7) for every output, MSAE (Eq. 8) too for lengths, by :func:`metrics.meta_errors`.
    ``source`` leads the table's errors and warnings: the test file (``dmpmanifold evaluate``
    passes it), or ``"table"``.
    """
    _check(model, table, list(getattr(model, "inputs", ())) + list(getattr(model, "outputs", ())), source)
    pred = model.predict_table(table)
    cols = list(model.outputs)
    return meta_errors(table[cols].to_numpy(float), pred[cols].to_numpy(float), cols)


def beyond_bounds(v: np.ndarray, lo: float, hi: float) -> tuple[np.ndarray, np.ndarray]:
    """``(below, above)``: where ``v`` lies beyond ``[lo, hi]`` by more than round-off.

    A value within round-off of a bound is on it: a k-NN mean of training endpoints on the
    box's edge comes out an ulp beyond it, clipping it changes nothing, and counting it made the
    count depend on how the machine's BLAS rounds (5 or 6 of 125 plans, 4 or 12). NaN is neither.
    """
    tol = 8 * np.finfo(float).eps * max(abs(lo), abs(hi), hi - lo)
    v = np.asarray(v, dtype=float)
    return v < lo - tol, v > hi + tol


def pointwise_errors(model: TaskMetaMap, table: pd.DataFrame, flight: str, task: Any = None,
                     source: str = "table") -> dict[str, np.ndarray]:
    """Per test point: scaled/absolute errors of the meta parameters and of the re-thrown landing.

    ``source`` leads the table's errors and warnings: the test file, or ``"table"``.

    Returns
    -------
    dict of ndarray, shape (n,)
        ``R_se`` |R^ - R| / R, ``beta_ae_deg``, ``r_se`` |r^ - r| / r, ``alpha_ae_deg``,
        ``outside_box`` (plan outside the meta box beyond round-off: it is clipped to the box to re-throw it,
        because the arm is verified on the box only and Eq. 6 holds for R <= R_max, its
        exponential explodes past it), ``outside_support`` (target outside the training inputs).
    """
    from .simulate import simulate_throws
    from .throw import check_task

    _check(model, table, ["r_m", "alpha_deg", "R_m", "beta_deg"] + list(getattr(model, "inputs", ()))
           + list(getattr(model, "outputs", ())), source)
    task = check_task(task)
    r = table["r_m"].to_numpy(float)
    alpha = np.deg2rad(table["alpha_deg"].to_numpy(float))
    h_in = table["h_m"].to_numpy(float) if "h_m" in model.inputs else None
    R, beta, h, inside = model.predict_meta(r, alpha, h_in)
    box = task.config.box
    outside = np.zeros(len(R), bool)
    for v, col in ((R, "R_m"), (np.rad2deg(beta), "beta_deg"), (h, "h_m")):
        below, above = beyond_bounds(v, *box[col])
        outside |= below | above
    res = simulate_throws(np.clip(R, *box["R_m"]), np.clip(beta, *np.deg2rad(box["beta_deg"])), np.clip(h, *box["h_m"]),
                          flight=flight, task=task)
    out = {
        "R_se": np.abs(R - table["R_m"].to_numpy(float)) / table["R_m"].to_numpy(float),
        "beta_ae_deg": np.abs(np.rad2deg(beta) - table["beta_deg"].to_numpy(float)),
        "r_se": np.abs(res.r - r) / r,
        "alpha_ae_deg": np.abs(np.rad2deg(res.alpha - alpha)),
        "outside_box": outside,
        "outside_support": ~inside,
    }
    if "h_m" in model.outputs:
        out["h_se"] = np.abs(h - table["h_m"].to_numpy(float)) / table["h_m"].to_numpy(float)
    return out


def summarize(points: dict[str, np.ndarray]) -> dict[str, float]:
    """Means (MSAE/MAE) and SDs of :func:`pointwise_errors`, plus the counts of flagged plans."""
    out: dict[str, float] = {}
    for key, values in points.items():
        if values.dtype == bool:
            out[f"n_{key}"] = int(values.sum())
        else:
            name = key.replace("_se", "_msae").replace("_ae_deg", "_mae_deg")
            out[name] = float(np.mean(values))
            out[name + "_sd"] = float(np.std(values, ddof=1)) if len(values) > 1 else 0.0
    return out


def task_errors(model: TaskMetaMap, table: pd.DataFrame, flight: str, task: Any = None,
                source: str = "table") -> dict[str, Any]:
    """Re-throw the map's plans for the table's targets and compare the landings with them
    (``source`` as for :func:`pointwise_errors`)."""
    pts = pointwise_errors(model, table, flight, task, source)
    r = table["r_m"].to_numpy(float)
    return {
        "r_m": {"msae": float(pts["r_se"].mean()), "mae": float(np.mean(pts["r_se"] * r))},  # |r^ - r|
        "alpha_deg": {"mae": float(pts["alpha_ae_deg"].mean())},
        "n": int(len(r)),
        "n_plans_outside_box": int(pts["outside_box"].sum()),  # clipped to the box to re-throw
        "n_targets_outside_support": int(pts["outside_support"].sum()),
        "flight": flight,
    }
