"""A task->meta map on named table columns: which estimator, which inputs, which outputs.

The estimators work on plain arrays. :class:`TaskMetaMap` binds one to column names with
units (``r_m, alpha_deg, h_m -> R_m, beta_deg``), fits it from a data-set table, predicts
tables, and gives the SI/radian API the run-time adapter calls:
``predict_meta(r_m, alpha_rad, h_m) -> (R_m, beta_rad, h_m)``.

Defaults follow the paper: the kernel map is Eq. 9's ``gamma_R(r, alpha, h)`` and
``gamma_beta(r, alpha, h)`` (h is given by the user, as the endpoint height is chosen on the
robot); the network maps ``(r, alpha) -> (R, beta, h)``.
"""

from __future__ import annotations

import importlib
import os
from pathlib import Path
from typing import Any, Sequence

import numpy as np
import pandas as pd

from ..errors import ModelFileError, ValidationError
from ..persistence import load_bundle, save_bundle

# method name -> (module, class)
METHODS: dict[str, tuple[str, str]] = {
    "kernel": ("dmpmanifold.estimators.kernel", "KernelEstimator"),
    "dnn": ("dmpmanifold.estimators.dnn", "DNNEstimator"),
    "gp": ("dmpmanifold.estimators.baselines", "GaussianProcessBaseline"),
    "kernel_ridge": ("dmpmanifold.estimators.baselines", "KernelRidgeBaseline"),
    "knn": ("dmpmanifold.estimators.baselines", "KNNBaseline"),
    "linear": ("dmpmanifold.estimators.baselines", "LinearExtrapolationBaseline"),
}

DEFAULT_COLUMNS: dict[str, tuple[tuple[str, ...], tuple[str, ...]]] = {
    "kernel": (("r_m", "alpha_deg", "h_m"), ("R_m", "beta_deg")),
    "dnn": (("r_m", "alpha_deg"), ("R_m", "beta_deg", "h_m")),
}
FALLBACK_COLUMNS = (("r_m", "alpha_deg", "h_m"), ("R_m", "beta_deg"))

FORMAT_VERSION = 1


def estimator_for(method: str, **params: Any):
    """A fresh estimator for ``method`` (``kernel``, ``dnn``, ``gp``, ``kernel_ridge``, ``knn``, ``linear``)."""
    if method not in METHODS:
        raise ValidationError(f"method must be one of {', '.join(METHODS)}; got {method!r}")
    module, name = METHODS[method]
    return getattr(importlib.import_module(module), name)(**params)


def _method_of(estimator: Any) -> str:
    for method, (_, name) in METHODS.items():
        if type(estimator).__name__ == name:
            return method
    return type(estimator).__name__


def _target_array(value: Any, name: str) -> np.ndarray:
    """A scalar or 1-D finite float target as a 1-D array (lean: this is the run-time path)."""
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValidationError(f"{name} must be numeric, got {value!r}") from None
    if arr.ndim > 1:
        raise ValidationError(f"{name} must be a number or a 1-D array, got shape {arr.shape}")
    if not np.isfinite(arr).all():
        raise ValidationError(f"{name} contains NaN or infinite values")
    return arr.reshape(-1)


class TaskMetaMap:
    """An estimator bound to input/output columns of task/meta tables.

    Parameters
    ----------
    estimator : regressor
        A :class:`~dmpmanifold.estimators._base.MapEstimatorMixin` regressor, or a method name.
    inputs, outputs : sequence of str, optional
        Column names (with units). Defaults depend on the method (see module docstring).
    """

    def __init__(self, estimator: Any = "kernel", inputs: Sequence[str] | None = None, outputs: Sequence[str] | None = None):
        if isinstance(estimator, str):
            estimator = estimator_for(estimator)
        self.estimator = estimator
        self.method = _method_of(estimator)
        default_in, default_out = DEFAULT_COLUMNS.get(self.method, FALLBACK_COLUMNS)
        self.inputs = tuple(inputs or default_in)
        self.outputs = tuple(outputs or default_out)
        overlap = set(self.inputs) & set(self.outputs)
        if overlap:
            raise ValidationError(f"columns {sorted(overlap)} cannot be both inputs and outputs")
        self.training_info: dict[str, Any] = {}
        self.training_inputs: np.ndarray | None = None

    # -- fitting and prediction on tables ---------------------------------------------
    def fit(self, table: pd.DataFrame, info: dict[str, Any] | None = None) -> "TaskMetaMap":
        """Fit on a data-set table (must hold the input and output columns)."""
        self._check_columns(table, self.inputs + self.outputs)
        X = table[list(self.inputs)].to_numpy(float)  # (n, n_in)
        y = table[list(self.outputs)].to_numpy(float)  # (n, n_out)
        self.estimator.fit(X, y)
        # kept so that a run-time adapter can tell a target inside the data's hull from one
        # inside its bounding box only
        self.training_inputs = X.copy()  # (n, n_in)
        self.training_info = dict(info or {}, n_rows=int(len(table)))
        return self

    def predict_table(self, table: pd.DataFrame) -> pd.DataFrame:
        """Predicted outputs for each row of ``table``, with a boolean ``in_support`` column."""
        self._check_columns(table, self.inputs)
        X = table[list(self.inputs)].to_numpy(float)
        y, inside = self.estimator.predict_with_flags(X)
        out = pd.DataFrame(np.asarray(y).reshape(len(X), -1), columns=list(self.outputs), index=table.index)
        out["in_support"] = inside
        return out

    # -- the SI API of the run-time adapter ----------------------------------------------
    def predict_meta(self, r_m: Any, alpha_rad: Any, h_m: Any = None) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Meta parameters for landing targets, in SI and radians.

        Parameters
        ----------
        r_m, alpha_rad : array_like, shape (n,)
            Target landing radius [m] and azimuth [rad].
        h_m : array_like, shape (n,), optional
            Endpoint height [m], needed when it is a map input (kernel map).

        Returns
        -------
        R_m, beta_rad, h_m : ndarray, shape (n,)
        in_support : ndarray of bool, shape (n,)
        """
        X, _, _, _ = self.target_inputs(r_m, alpha_rad, h_m)
        y, inside = self.predict_array(X)
        R, beta, h = self.endpoint_of(X, y)
        return R, beta, h, inside

    def target_inputs(self, r_m: Any, alpha_rad: Any, h_m: Any = None) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray | None]:
        """Check landing targets and lay them out as this map's input rows.

        Returns
        -------
        X : ndarray, shape (n, n_in)
            Input rows in table units (``alpha_deg`` in degrees).
        r_m, alpha_rad : ndarray, shape (n,)
            The targets, broadcast against each other.
        h_m : ndarray, shape (n,), or None
        """
        r, a = _target_array(r_m, "r_m"), _target_array(alpha_rad, "alpha_rad")
        h = None if h_m is None else _target_array(h_m, "h_m")
        if h is None and "h_m" in self.inputs:
            raise ValidationError(f"this {self.method} map takes the endpoint height as input: pass h_m")
        try:
            r, a, *hh = np.broadcast_arrays(r, a, *([] if h is None else [h]))
        except ValueError:
            raise ValidationError("r_m, alpha_rad and h_m must have the same length") from None
        if np.any(r <= 0):
            raise ValidationError("r_m must be > 0")
        h = hh[0] if hh else None
        cols = {"r_m": r, "alpha_deg": np.rad2deg(a), "h_m": h}
        missing = [c for c in self.inputs if c not in cols]
        if missing:
            raise ValidationError(f"the map's inputs {missing} are not landing targets (r_m, alpha_deg, h_m)")
        return np.column_stack([cols[c] for c in self.inputs]), r, a, h

    def endpoint_of(self, X: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The endpoint (R [m], beta [rad], h [m]) of each row from its inputs and predictions."""
        col = dict(zip(self.outputs, y.T))
        col.update(zip(self.inputs, X.T))
        if "h_m" not in col:
            raise ValidationError("the map neither takes nor predicts h_m")
        return np.array(col["R_m"], float), np.deg2rad(col["beta_deg"]), np.array(col["h_m"], float)

    def predict_array(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Outputs (n, n_out) and in-range flags (n,) for checked inputs (n, n_in) in table units.

        One row goes through the estimator's lean ``predict_one`` when it has one: the run-time
        path, where scikit-learn's input validation would cost more than the prediction.
        """
        est = self.estimator
        if len(X) == 1 and hasattr(est, "predict_one"):
            y = np.asarray(est.predict_one(X[0]), float).reshape(1, -1)
        else:
            y = np.asarray(est.predict(X), float).reshape(len(X), -1)
        span = est.input_max_ - est.input_min_
        slack = 1e-6 * np.where(span > 0, span, 1.0)
        inside = np.all((X >= est.input_min_ - slack) & (X <= est.input_max_ + slack), axis=1)
        return y, inside

    # -- files ------------------------------------------------------------------------
    def _parts(self) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
        est_meta, est_arrays = self.estimator._bundle_parts()
        meta = {
            "method": self.method,
            "estimator_kind": type(self.estimator).__name__,
            "estimator_format_version": self.estimator._format_version,
            "inputs": list(self.inputs),
            "outputs": list(self.outputs),
            "training_info": self.training_info,
            "estimator": est_meta,
        }
        arrays = {f"estimator/{k}": v for k, v in est_arrays.items()}
        if self.training_inputs is not None:
            arrays["support/inputs"] = self.training_inputs
        return meta, arrays

    def save(self, path: str | os.PathLike) -> Path:
        """Save as a versioned JSON + npz folder (kind ``TaskMetaMap``)."""
        meta, arrays = self._parts()
        return save_bundle(path, "TaskMetaMap", FORMAT_VERSION, meta, arrays)

    @classmethod
    def _from_parts(cls, meta: dict[str, Any], arrays: dict[str, np.ndarray], path: Any) -> "TaskMetaMap":
        from ._base import estimator_class

        try:
            module, _ = METHODS.get(meta["method"], (None, None))
            if module:
                importlib.import_module(module)  # registers the class
            est_cls = estimator_class(meta["estimator_kind"])
            if est_cls._format_version != meta["estimator_format_version"]:
                raise ModelFileError(
                    f"{path}: {meta['estimator_kind']} format_version {meta['estimator_format_version']} "
                    f"is not the {est_cls._format_version} this version reads"
                )
            est_arrays = {k.split("/", 1)[1]: v for k, v in arrays.items() if k.startswith("estimator/")}
            est = est_cls._from_bundle(meta["estimator"], est_arrays, path)
            m = cls(est, meta["inputs"], meta["outputs"])
            m.training_info = dict(meta.get("training_info", {}))
            m.training_inputs = arrays.get("support/inputs")
        except (KeyError, TypeError) as exc:
            raise ModelFileError(f"{path}: map fields missing or malformed ({exc!r})") from None
        return m

    @classmethod
    def load(cls, path: str | os.PathLike) -> "TaskMetaMap":
        """Load a map saved by :meth:`save`."""
        meta, arrays, _ = load_bundle(path, "TaskMetaMap", FORMAT_VERSION)
        return cls._from_parts(meta, arrays, path)

    def _check_columns(self, table: pd.DataFrame, cols: Sequence[str]) -> None:
        missing = [c for c in cols if c not in table.columns]
        if missing:
            raise ValidationError(f"table lacks column(s) {missing} needed by this map; it has {list(table.columns)}")
