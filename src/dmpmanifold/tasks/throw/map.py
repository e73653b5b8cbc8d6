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
import math
import os
from pathlib import Path
from typing import Any, Sequence

import numpy as np
import pandas as pd
from sklearn.base import clone
from sklearn.exceptions import NotFittedError

from ..._validation import ModelFields, model_array, refuse_bools
from ...core.spaces import ParameterSpace, warn_unit_slip
from ...core.support import check_spans_region
from ...data.tables import validate_table
from ...errors import ModelFileError, ValidationError
from ...persistence import json_record, load_bundle, save_bundle
from ...estimators._base import (MapEstimatorMixin, clone_regressor, estimator_class, estimator_name,
                                fit_regressor, split_settings, unsavable_text)
from ...estimators.methods import METHODS, estimator_for, method_of
from .columns import META_BOX, POSITIVE_COLUMNS

DEFAULT_COLUMNS: dict[str, tuple[tuple[str, ...], tuple[str, ...]]] = {
    "kernel": (("r_m", "alpha_deg", "h_m"), ("R_m", "beta_deg")),
    "dnn": (("r_m", "alpha_deg"), ("R_m", "beta_deg", "h_m")),
}
FALLBACK_COLUMNS = (("r_m", "alpha_deg", "h_m"), ("R_m", "beta_deg"))

FORMAT_VERSION = 1
#: the throw's endpoint (the DMP's meta parameters): a map plans throws only when each is
#: one of its inputs or outputs
ENDPOINT_COLUMNS: tuple[str, ...] = ("R_m", "beta_deg", "h_m")
#: the smallest |alpha_rad| refused outright: the first float whose conversion to degrees
#: overflows. Below it every value converts to finite degrees, and every finite number of
#: degrees converted to radians lies below it, so a target typed in degrees (``adapt
#: --alpha-deg 1e308``) reaches the range check and is refused as out of range in the unit
#: it was typed in; only a radian value that has no degrees is refused here, naming alpha_rad.
MAX_ALPHA_RAD: float = float(np.nextafter(np.deg2rad(np.finfo(np.float64).max), np.inf))
#: most input or output columns of a map.
MAX_COLUMNS: int = 64
# ints below this magnitude convert to float64 exactly (and the same way NumPy converts them)
_EXACT_INT = 2**53
_RAD2DEG = 180.0 / math.pi  # the factor of np.rad2deg (equal results, tests check)
_DEG2RAD = math.pi / 180.0  # the factor of np.deg2rad


def _target_array(value: Any, name: str, max_abs: float = np.inf) -> np.ndarray:
    """A scalar or 1-D finite float target as a 1-D array (lean: this is the run-time path)."""
    if type(value) is float:  # the common case, one throw: skip the dtype inspection
        arr = np.asarray(value)
    else:
        try:
            arr = np.asarray(value)
        except (TypeError, ValueError):
            raise ValidationError(f"{name} must be a real number or a 1-D array of them, got {value!r}") from None
        # refuse what a cast would accept: "1.05", True, 1+0j
        if arr.dtype.kind not in "iuf":
            raise ValidationError(f"{name} must be a real number or a 1-D array of them, got {value!r}")
        refuse_bools(value, name)  # [True, 0.5] converts to float: only the list shows the bool
        arr = arr.astype(np.float64, copy=False)
    if arr.ndim > 1:
        raise ValidationError(f"{name} must be a number or a 1-D array, got shape {arr.shape}")
    if not (np.abs(arr) < max_abs).all():  # one comparison also catches NaN (and inf)
        if not np.isfinite(arr).all():
            raise ValidationError(f"{name} contains NaN or infinite values")
        raise ValidationError(f"{name} has |value| {np.max(np.abs(arr)):.4g}, at least {max_abs:.4g}: "
                              "its conversion to degrees overflows")
    return arr.reshape(-1)


def _target_float(value: Any, max_abs: float = math.inf) -> float | None:
    """``value`` as a float when it is a plain number :func:`_target_array` accepts as is (a
    float, or an int of at most 2^53, with |value| < max_abs), else None: the caller then
    takes the checked path, which names what is wrong."""
    if isinstance(value, float):  # also NumPy's float64 scalar
        v = float(value)
    elif type(value) is int and -_EXACT_INT < value < _EXACT_INT:
        v = float(value)
    else:
        return None
    return v if abs(v) < max_abs else None  # False for NaN


def _check_in_meta_box(table: pd.DataFrame, columns: Sequence[str], source: str = "table") -> None:
    """Refuse training endpoints outside :data:`META_BOX`, the box the arm was verified over.

    No throw the arm can make has them, so such rows are not this throw's data: most often a
    library data set (its members' endpoints reach beta +-117 deg in their own frames) whose
    ``member`` column was dropped, or a typing slip. The check is the one ``fit --task throw``
    makes (:meth:`ParameterSpace.check` with bounds), over the meta columns this map uses.
    """
    box = {name: META_BOX[name] for name in columns if name in META_BOX}
    if not box:
        return
    try:
        ParameterSpace(box).check(table, source, bounds=True)
    except ValidationError as exc:
        hint = ("; if these are library data, keep their member column (each member is fitted in its own box)"
                if "member" not in table else "")
        raise ValidationError(f"{exc}, the meta box the arm was verified over{hint}") from None


#: the landing azimuths of the paper's region (Section 4.2, ranges.PAPER_RANGES), against which
#: a training table's alpha_deg is read for radians: it has no declared bound (data of another
#: cell or flight may go beyond), so this only warns
_PAPER_ALPHA_DEG: tuple[float, float] = (-72.0, 72.0)


def warn_unit_slips(table: pd.DataFrame, columns: Sequence[str], *, meta_box: bool = True,
                    source: str = "table") -> None:
    """Warn (:class:`~dmpmanifold.errors.UnitSlipWarning`) for each of ``columns`` of a throw table
    that looks like another unit: ``alpha_deg`` against the paper's landing region, and (with
    ``meta_box``) the endpoint columns against :data:`META_BOX`.

    A fit's META_BOX check warns for the endpoint itself (so it passes ``meta_box=False``); a
    test table is not refused outside the box, so evaluation asks for both: a test file in
    radians scored a map in degrees as better than its own data (beta MAE 0.0065 "deg").
    ``source`` leads the warning: the data file, or ``"table"`` for one handed over in Python.
    """
    ranges = {"alpha_deg": (_PAPER_ALPHA_DEG, "the paper's landing region")}
    if meta_box:
        ranges.update({name: (META_BOX[name], "the meta box") for name in META_BOX})
    for name in dict.fromkeys(columns):
        if name in ranges and name in table:
            (low, high), what = ranges[name]
            warn_unit_slip(name, table[name].to_numpy(float), low, high, source, what)


class TaskMetaMap:
    """An estimator bound to input/output columns of task/meta tables.

    Parameters
    ----------
    estimator : str or regressor, default="kernel"
        A method name (``dmpmanifold fit --method``), a map of :mod:`dmpmanifold.estimators`
        (a :class:`~dmpmanifold.estimators._base.MapEstimatorMixin`, fitted in place), or any
        scikit-learn regressor (``fit``/``predict``, clonable by :func:`sklearn.base.clone`),
        a :class:`~sklearn.pipeline.Pipeline` included: it holds the settings only, and
        :meth:`fit` fits a clone of it on all outputs at once (table units); a single-output
        regressor goes in :class:`~sklearn.multioutput.MultiOutputRegressor`. The checks and
        words are :class:`~dmpmanifold.core.task_map.TaskMap`'s. Only the maps of
        :mod:`dmpmanifold.estimators` can be saved (:meth:`save`).
    inputs, outputs : sequence of str, optional
        Column names (with units). Defaults depend on the method (see module docstring); a
        scikit-learn regressor gets ``r_m, alpha_deg, h_m -> R_m, beta_deg``.

    Attributes
    ----------
    estimator_ : regressor
        The fitted map: ``estimator`` itself for a map of :mod:`dmpmanifold.estimators`, a
        fitted clone of any other regressor. Set by :meth:`fit` and :meth:`load`.
    method : str
        The method name (``"kernel"``); a scikit-learn regressor's name, e.g.
        ``"Pipeline(StandardScaler, KNeighborsRegressor)"``.
    training_inputs : ndarray of shape (n, n_in) or None
        The training rows' inputs (the support the adapter plans in).
    """

    def __init__(self, estimator: Any = "kernel", inputs: Sequence[str] | None = None, outputs: Sequence[str] | None = None):
        self._set_estimator(estimator)
        default_in, default_out = DEFAULT_COLUMNS.get(self.method, FALLBACK_COLUMNS)
        self.inputs = _column_names(default_in if inputs is None else inputs, "inputs")
        self.outputs = _column_names(default_out if outputs is None else outputs, "outputs")
        overlap = set(self.inputs) & set(self.outputs)
        if overlap:
            raise ValidationError(f"columns {sorted(overlap)} cannot be both inputs and outputs")
        self.training_info: dict[str, Any] = {}
        self.training_inputs: np.ndarray | None = None

    def _set_estimator(self, estimator: Any) -> None:
        if isinstance(estimator, str):
            estimator = estimator_for(estimator)
        if isinstance(estimator, MapEstimatorMixin):
            self.method = method_of(estimator)
        else:
            clone_regressor(estimator)  # refused here, by name, rather than at fit
            self.method = estimator_name(estimator)
        self.estimator = estimator

    # -- settings (scikit-learn's) ------------------------------------------------------
    def get_params(self, deep: bool = True) -> dict[str, Any]:
        """The settings: ``estimator``, ``inputs``, ``outputs``, and with ``deep`` the estimator's
        own as ``estimator__<name>``."""
        out = {"estimator": self.estimator, "inputs": self.inputs, "outputs": self.outputs}
        if deep:
            out.update((f"estimator__{k}", v) for k, v in self.estimator.get_params(deep=True).items())
        return out

    def set_params(self, **params: Any) -> "TaskMetaMap":
        """Set settings by :meth:`get_params`'s names (``estimator__<name>`` for the estimator's
        own), checked as the constructor checks them; the next :meth:`fit` refits with them.

        Raises
        ------
        ValidationError
            A name that is no setting, or a value the constructor refuses.
        """
        _, nested = split_settings(params, ("estimator", "inputs", "outputs"), "TaskMetaMap")
        # every column checked before any is set: a refused call leaves the map as it was
        columns = {k: _column_names(params[k], k) if k in params else getattr(self, k) for k in ("inputs", "outputs")}
        overlap = set(columns["inputs"]) & set(columns["outputs"])
        if overlap:
            raise ValidationError(f"columns {sorted(overlap)} cannot be both inputs and outputs")
        if "estimator" in params:
            self._set_estimator(params["estimator"])
        self.inputs, self.outputs = columns["inputs"], columns["outputs"]
        if nested:
            self.estimator.set_params(**nested)
        return self

    def __sklearn_clone__(self) -> "TaskMetaMap":
        """An unfitted map with the same settings (what :func:`sklearn.base.clone` returns); for a
        map loaded from disk, the saved estimator's hyper-parameters."""
        return type(self)(clone(self.estimator), self.inputs, self.outputs)

    # -- fitting and prediction on tables ---------------------------------------------
    def fit(self, table: pd.DataFrame, info: dict[str, Any] | None = None, source: str = "table") -> "TaskMetaMap":
        """Fit on a data-set table (must hold the input and output columns).

        The table gets the checks ``dmpmanifold fit`` gives a data file (numeric, finite,
        plausible for the unit in each column's name: millimetres in an ``_m`` column are
        refused).

        Parameters
        ----------
        table : pandas.DataFrame
        info : dict, optional
            Recorded with the model (``data_metadata``: the data set's metadata record). It
            must be what a model file can hold: dicts with string keys, lists, strings,
            booleans, None and finite numbers (NumPy scalars are stored as Python numbers).
        source : str, default="table"
            What the table is, leading the errors and warnings: the data file it was read
            from (``dmpmanifold fit`` passes it), so that they name the file.

        Raises
        ------
        ValidationError
            A missing, non-numeric, non-finite or implausible column, input rows that span
            no region (:func:`~dmpmanifold.core.support.check_spans_region`: a column with
            one value, or every row in one plane), or an ``info`` that a model file cannot
            hold (the message names the entry).
        """
        if not isinstance(table, pd.DataFrame):
            raise ValidationError(
                f"table must be a pandas DataFrame with columns {list(self.inputs + self.outputs)}, "
                f"got {type(table).__name__}"
            )
        if info is not None and not isinstance(info, dict):
            raise ValidationError(f"info must be a dict or None, got {type(info).__name__}")
        if info and info.get("data_metadata") is not None and not isinstance(info["data_metadata"], dict):
            raise ValidationError(f"info['data_metadata'] must be a dict (a JSON object), got {info['data_metadata']!r}")
        # checked here, not at save: a model that fits must also save, and the error should
        # name the entry of info rather than come out of json.dumps later
        info = json_record(info, "info")
        self.check_training_table(table, source)
        warn_unit_slips(table, self.inputs + self.outputs, meta_box=False, source=source)
        X = table[list(self.inputs)].to_numpy(float)  # (n, n_in)
        y = table[list(self.outputs)].to_numpy(float)  # (n, n_out)
        check_spans_region(X, self.inputs)  # the support adapt plans in must be a region
        if isinstance(self.estimator, MapEstimatorMixin):
            self.estimator.fit(X, y)
            self.estimator_ = self.estimator
        else:
            est = clone_regressor(self.estimator)
            fit_regressor(est, X, y, self.outputs, source)
            self.estimator_ = est
        # kept so that a run-time adapter can tell a target inside the data's hull from one
        # inside its bounding box only
        self.training_inputs = X.copy()  # (n, n_in)
        self.training_info = dict(info or {}, n_rows=int(len(table)))
        return self

    def check_training_table(self, table: pd.DataFrame, source: str = "table") -> None:
        """The checks :meth:`fit` makes of its table, without fitting.

        For a caller that fits on parts of a table (cross-validation folds): checked whole
        first, an error names the file and the row as the user counts it, not a row of a fold.
        An endpoint column that looks like another unit warns (:class:`UnitSlipWarning`), as
        in :meth:`fit`; the landing azimuth's warning is :meth:`fit`'s own.

        Raises
        ------
        ValidationError
            A missing or malformed column, or an endpoint outside :data:`META_BOX`.
        """
        self._check_columns(table, self.inputs + self.outputs)
        validate_table(table, self.inputs + self.outputs, source=source, positive=POSITIVE_COLUMNS)
        _check_in_meta_box(table, self.inputs + self.outputs, source)

    def predict_table(self, table: pd.DataFrame) -> pd.DataFrame:
        """Predicted outputs for each row of ``table``, with a boolean ``in_support`` column.

        The input columns get the checks :meth:`fit` gives them (present, numeric, finite,
        plausible for the unit in the name, positive lengths).

        Parameters
        ----------
        table : pandas.DataFrame
            At least one row, holding the map's input columns.

        Returns
        -------
        pandas.DataFrame
            The output columns and ``in_support``, on ``table``'s index.

        Raises
        ------
        ValidationError
            Not a DataFrame, no rows, or a malformed input column (named, with the row).
        """
        if not isinstance(table, pd.DataFrame):
            raise ValidationError(f"table must be a pandas DataFrame with columns {list(self.inputs)}, got {type(table).__name__}")
        self._check_columns(table, self.inputs)
        if len(table) == 0:  # else scikit-learn's "Found array with 0 sample(s)" from deep inside
            raise ValidationError("no targets: table is empty (0 rows)")
        validate_table(table, self.inputs, source="table", positive=POSITIVE_COLUMNS)
        X = table[list(self.inputs)].to_numpy(float)
        if isinstance(self.estimator, MapEstimatorMixin):
            y, inside = self.estimator.predict_with_flags(X)
        else:
            y, inside = self.predict_array(X)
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
        r, a = _target_array(r_m, "r_m"), _target_array(alpha_rad, "alpha_rad", MAX_ALPHA_RAD)
        h = None if h_m is None else _target_array(h_m, "h_m")
        if h is None and "h_m" in self.inputs:
            raise ValidationError(f"this {self.method} map takes the endpoint height as input: pass h_m")
        try:
            r, a, *hh = np.broadcast_arrays(r, a, *([] if h is None else [h]))
        except ValueError:
            raise ValidationError("r_m, alpha_rad and h_m must have the same length") from None
        if r.size == 0:  # else scikit-learn's "Found array with 0 sample(s)" from deep inside
            empty = next(name for name, v in (("r_m", r_m), ("alpha_rad", alpha_rad), ("h_m", h_m))
                         if v is not None and np.size(v) == 0)
            raise ValidationError(f"no targets: {empty} is empty")
        if np.any(r <= 0):
            bad = r[r <= 0]
            got = (f"got {float(bad[0]):g} m" if r.size == 1
                   else f"{bad.size} of {r.size} targets are not, the first {float(bad[0]):g} m")
            raise ValidationError(f"r_m must be > 0 m (a landing radius from the base axis): {got}")
        h = hh[0] if hh else None
        cols = {"r_m": r, "alpha_deg": np.rad2deg(a), "h_m": h}
        missing = [c for c in self.inputs if c not in cols]
        if missing:
            raise ValidationError(f"the map's inputs {missing} are not landing targets (r_m, alpha_deg, h_m)")
        return np.column_stack([cols[c] for c in self.inputs]), r, a, h

    def target_row(self, r_m: Any, alpha_rad: Any, h_m: Any = None) -> list[float] | None:
        """One landing target as this map's input row of Python floats (table units), for the
        run-time path of a single plan; None unless the target is plain numbers that
        :meth:`target_inputs` accepts unchanged (then its checks and messages apply).

        Parameters
        ----------
        r_m, alpha_rad, h_m : float
            Landing radius [m], azimuth [rad] and endpoint height [m] (None if not given).

        Returns
        -------
        list of float, length n_in, or None
        """
        r = _target_float(r_m)
        a = _target_float(alpha_rad, MAX_ALPHA_RAD)
        if r is None or a is None or not r > 0.0:
            return None
        h = None if h_m is None else _target_float(h_m)
        if h is None and h_m is not None:  # given but not a plain number (a missing one: below)
            return None
        cols = {"r_m": r, "alpha_deg": a * _RAD2DEG, "h_m": h}
        row = [cols.get(c) for c in self.inputs]
        return None if None in row else row

    def endpoint_one(self, x: Sequence[float]) -> tuple[float, float, float]:
        """The endpoint (R [m], beta [rad], h [m]) of one checked input row (finite floats in
        table units) as Python floats: the run-time path of one target, equal to
        :meth:`endpoint_of` of :meth:`predict_array` to round-off (tests compare)."""
        est = self.estimator
        if isinstance(est, MapEstimatorMixin) and hasattr(est, "predict_floats"):  # the kernel map: no NumPy call
            y = est.predict_floats(x)
        else:
            y = self.predict_array(np.array([x], dtype=np.float64), flags=False)[0][0].tolist()
        col = dict(zip(self.outputs, y))
        col.update(zip(self.inputs, x))
        try:  # checked only on failure: this is the run-time path of one target
            return float(col["R_m"]), float(col["beta_deg"]) * _DEG2RAD, float(col["h_m"])
        except KeyError:
            self._check_endpoint()
            raise

    @property
    def endpoint_missing(self) -> tuple[str, ...]:
        """The endpoint's columns (:data:`ENDPOINT_COLUMNS`) the map neither takes nor predicts:
        empty for a map that plans throws (``fit --outputs R_m`` makes one that does not)."""
        given = set(self.inputs) | set(self.outputs)
        return tuple(c for c in ENDPOINT_COLUMNS if c not in given)

    def endpoint_missing_text(self) -> str:
        """What a map without the whole endpoint lacks: the start of its own error and of fit's and evaluate's lines."""
        return f"the map gives no {', '.join(self.endpoint_missing)} (neither input nor output)"

    def _check_endpoint(self) -> None:
        # endpoint_of's and endpoint_one's column lookups failed with KeyError: 'beta_deg'
        if self.endpoint_missing:
            raise ValidationError(f"{self.endpoint_missing_text()}: it predicts {', '.join(self.outputs)} only, not a "
                                  f"throw's endpoint ({', '.join(ENDPOINT_COLUMNS)})")

    def endpoint_of(self, X: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The endpoint (R [m], beta [rad], h [m]) of each row from its inputs and predictions."""
        col = dict(zip(self.outputs, y.T))
        col.update(zip(self.inputs, X.T))
        if any(c not in col for c in ENDPOINT_COLUMNS):
            self._check_endpoint()
        return np.array(col["R_m"], float), np.deg2rad(col["beta_deg"]), np.array(col["h_m"], float)

    def predict_array(self, X: np.ndarray, flags: bool = True) -> tuple[np.ndarray, np.ndarray | None]:
        """Outputs (n, n_out) and in-range flags (n,) for checked inputs (n, n_in) in table units.

        One row goes through the estimator's lean ``predict_one`` when it has one: the run-time
        path, where scikit-learn's input validation would cost more than the prediction.
        ``flags=False`` skips the in-range flags (returned as None) for a caller that checked
        the range itself.
        """
        est = self.estimator
        if len(X) == 0:
            raise ValidationError("no targets: X has 0 rows")
        if isinstance(est, MapEstimatorMixin):
            lo = hi = None
        else:
            # a scikit-learn regressor is fitted as a clone, and knows no training range: the
            # range is that of the training rows fit kept (the same as the own maps' input_min_)
            est, lo, hi = self._fitted_regressor()
        if len(X) == 1 and hasattr(est, "predict_one"):
            y = np.asarray(est.predict_one(X[0]), float).reshape(1, -1)
        else:
            y = np.asarray(est.predict(X), float).reshape(len(X), -1)
        if not flags:  # the caller has checked the range itself (the run-time adapter)
            return y, None
        if lo is None:
            lo, hi = est.input_min_, est.input_max_
        span = hi - lo
        slack = 1e-6 * np.where(span > 0, span, 1.0)
        inside = np.all((X >= lo - slack) & (X <= hi + slack), axis=1)
        return y, inside

    def _fitted_regressor(self) -> tuple[Any, np.ndarray, np.ndarray]:
        """The fitted clone of a scikit-learn regressor and the training range (min, max) of its inputs."""
        est = getattr(self, "estimator_", None)
        if est is None or est is self.estimator or self.training_inputs is None:
            raise NotFittedError("this TaskMetaMap is not fitted; call fit first")
        return est, self.training_inputs.min(axis=0), self.training_inputs.max(axis=0)

    # -- files ------------------------------------------------------------------------
    def _parts(self) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
        if not isinstance(self.estimator, MapEstimatorMixin):
            # the refusal comes before anything is written (save, and an Adapter's save)
            self._fitted_regressor()
            raise ValidationError(unsavable_text("TaskMetaMap", self.estimator_))
        if not hasattr(self.estimator, "n_features_in_"):
            # NotFittedError, as the estimator itself raises (a ValueError too, as before)
            raise NotFittedError("this TaskMetaMap is not fitted; call fit before save")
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
        """Save as a versioned JSON + npz folder (kind ``TaskMetaMap``).

        Raises
        ------
        sklearn.exceptions.NotFittedError
            The map is not fitted (nothing is written).
        ValidationError
            The estimator is not a map of :mod:`dmpmanifold.estimators` (a scikit-learn
            Pipeline, say): its fitted state has no file form but a pickle, which model files
            never are. Nothing is written.
        """
        meta, arrays = self._parts()
        return save_bundle(path, "TaskMetaMap", FORMAT_VERSION, meta, arrays)

    @classmethod
    def _from_parts(cls, meta: Any, arrays: dict[str, np.ndarray], path: Any, prefix: str = "") -> "TaskMetaMap":
        """Rebuild a map from its bundle parts, checking every field (``prefix``: where the
        record sits inside an enclosing bundle, for the messages)."""
        f = ModelFields(meta, path, prefix)
        kind = f.get("estimator_kind")
        if not isinstance(kind, str):
            raise f.fail("estimator_kind", f"must be a map class name, got {kind!r}")
        version = f.int("estimator_format_version", 1, 10_000)
        inputs = f.names("inputs", max_len=MAX_COLUMNS)
        outputs = f.names("outputs", max_len=MAX_COLUMNS)
        if set(inputs) & set(outputs):
            raise f.fail("outputs", f"repeats input column(s) {sorted(set(inputs) & set(outputs))}")
        info = f.sub("training_info")
        data_meta = info.get("data_metadata", None)
        if data_meta is not None and not isinstance(data_meta, dict):
            raise info.fail("data_metadata", f"must be a record (JSON object) or null, got {data_meta!r}")
        for key in ("flight", "data"):
            if info.get(key, None) is not None and not isinstance(info.get(key), str):
                raise info.fail(key, f"must be a string, got {info.get(key)!r}")
        n_rows = info.int("n_rows", 1, 10**12) if info.has("n_rows") else None
        est_meta = f.get("estimator")
        module, _ = METHODS.get(f.get("method"), (None, None)) if isinstance(f.get("method"), str) else (None, None)
        if module:
            importlib.import_module(module)  # registers the class
        try:
            est_cls = estimator_class(kind)
        except ModelFileError as exc:
            raise f.fail("estimator_kind", str(exc)) from None
        if est_cls._format_version != version:
            raise f.fail("estimator_format_version", f"is {version}; this version reads {kind} format_version "
                                                     f"{est_cls._format_version} only")
        est_arrays = {k.split("/", 1)[1]: v for k, v in arrays.items() if k.startswith("estimator/")}
        if not isinstance(est_meta, dict):
            raise f.fail("estimator", f"must be a record (JSON object), got {type(est_meta).__name__}")
        est = est_cls._from_bundle(est_meta, est_arrays, path)
        if est.n_features_in_ != len(inputs):
            raise f.fail("inputs", f"names {len(inputs)} column(s), the estimator takes {est.n_features_in_}")
        n_out = getattr(est, "n_outputs_", None)
        if n_out is not None and n_out != len(outputs):
            raise f.fail("outputs", f"names {len(outputs)} column(s), the estimator gives {n_out}")
        try:
            m = cls(est, inputs, outputs)
        except ValidationError as exc:
            raise ModelFileError(f"{path}: inconsistent map ({exc})") from None
        if f.get("method") != m.method:
            raise f.fail("method", f"is {f.get('method')!r}, but the estimator is a {m.method!r}")
        m.training_info = dict(info.record)
        support = model_array(arrays, "support/inputs", path, (None, len(inputs)), optional=True)
        if support is not None:
            n = support.shape[0]
            if n < 1 or (n_rows is not None and n != n_rows):
                raise ModelFileError(f"{path}: array 'support/inputs' has {n} rows, training_info.n_rows says {n_rows}")
            # the support is the estimator's training inputs (both recorded by fit from the same
            # rows): their ranges agree, so neither can be widened alone
            span = est.input_max_ - est.input_min_
            slack = 1e-9 * np.where(span > 0, span, 1.0)
            if not (np.all(np.abs(support.min(axis=0) - est.input_min_) <= slack)
                    and np.all(np.abs(support.max(axis=0) - est.input_max_) <= slack)):
                raise ModelFileError(
                    f"{path}: array 'support/inputs' and the estimator's input_min/input_max disagree "
                    "(the training range was edited)")
        m.training_inputs = support
        m.estimator_ = est
        return m

    @classmethod
    def load(cls, path: str | os.PathLike) -> "TaskMetaMap":
        """Load a map saved by :meth:`save`, or the map inside an adapter bundle
        (:meth:`~dmpmanifold.tasks.throw.adaptation.adapter.Adapter.save`).

        Its ``estimator`` is the saved map, fitted; :meth:`fit` refits it with the saved
        hyper-parameters, and :func:`sklearn.base.clone` gives an unfitted map with them."""
        meta, arrays, kind = load_bundle(path, ("TaskMetaMap", "Adapter"), FORMAT_VERSION)
        if kind == "Adapter":
            # an adapter bundle holds its map under "map" (what Adapter.load reads): evaluate
            # --model on the quickstart's adapter folder said only "holds a 'Adapter', expected
            # 'TaskMetaMap'", not what to pass instead
            return cls._from_parts(ModelFields(meta, path).get("map"),
                                   {k[4:]: v for k, v in arrays.items() if k.startswith("map/")}, path, prefix="map.")
        return cls._from_parts(meta, arrays, path)

    def _check_columns(self, table: pd.DataFrame, cols: Sequence[str]) -> None:
        missing = [c for c in cols if c not in table.columns]
        if missing:
            raise ValidationError(f"table lacks column(s) {missing} needed by this map; it has {list(table.columns)}")


def _column_names(names: Any, what: str) -> tuple[str, ...]:
    """Column names as a tuple of distinct non-empty strings (a bare string is refused: it
    would be read as its characters)."""
    if isinstance(names, str) or not isinstance(names, (list, tuple)):
        raise ValidationError(f"{what} must be a list of column names, got {names!r}")
    if not 1 <= len(names) <= MAX_COLUMNS or not all(isinstance(c, str) and c for c in names):
        raise ValidationError(f"{what} must be 1..{MAX_COLUMNS} non-empty column names, got {list(names)!r}")
    if len(set(names)) != len(names):
        raise ValidationError(f"{what} repeats a column: {list(names)}")
    return tuple(names)
