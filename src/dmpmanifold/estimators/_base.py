"""What every task->meta map shares: the support it learned, flags, and pickle-free files.

A map is a scikit-learn regressor (``fit(X, y)``, ``predict(X)``, hyper-parameters only in
``__init__``, learned state in trailing-underscore attributes). On top of that, this mixin
records the box of the training inputs at ``fit`` so that a caller can ask whether a query
lies inside what was learned (the run-time adapter turns "no" into a refusal), and gives
``save``/``load`` through :mod:`dmpmanifold.persistence`.

Subclasses implement ``_get_state() -> (meta, arrays)`` and ``_set_state(meta, arrays)``
and set ``_format_version``.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
from sklearn.base import clone
from sklearn.exceptions import NotFittedError
from sklearn.utils import get_tags
from sklearn.utils.validation import check_is_fitted

from .._json import to_jsonable
from .._validation import ModelFields, as_float_array, model_array
from ..errors import ModelFileError, ValidationError
from ..persistence import MAX_MODEL_JSON_BYTES, MODEL_JSON, load_bundle, read_model_file, save_bundle
from .methods import METHODS

# kind name in the file -> class; filled by MapEstimatorMixin.__init_subclass__
_REGISTRY: dict[str, type] = {}
#: most input features of a map.
MAX_FEATURES: int = 10_000


class MapEstimatorMixin:
    """Support bookkeeping and persistence for task->meta regressors.

    Attributes set by ``fit`` (through :meth:`_record_support`)
    -----------------------------------------------------------
    n_features_in_ : int
    input_min_, input_max_ : ndarray of shape (n_features_in_,)
        Per-input range of the training data.
    """

    _format_version: ClassVar[int] = 1

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        if not cls.__name__.startswith("_"):  # private helpers are never files of their own
            _REGISTRY[cls.__name__] = cls

    # -- support -----------------------------------------------------------------
    def _record_support(self, X: np.ndarray) -> None:
        self.input_min_ = X.min(axis=0)  # (n_features,)
        self.input_max_ = X.max(axis=0)  # (n_features,)

    def in_support(self, X: Any, rel_tol: float = 1e-6) -> np.ndarray:
        """Whether each query row lies inside the per-input range seen at ``fit``.

        Parameters
        ----------
        X : array_like of shape (n_samples, n_features_in_)
        rel_tol : float
            Slack as a fraction of each input's range (guards round-off at the edges).

        Returns
        -------
        ndarray of bool, shape (n_samples,)

        Raises
        ------
        sklearn.exceptions.NotFittedError
            The map is not fitted (there is no support yet).
        ValidationError
            ``X`` is not a 2-D array of finite real numbers with ``n_features_in_`` columns, or
            is a DataFrame whose columns are not ``feature_names_in_`` in order.
        """
        # scikit-learn's error for an unfitted estimator, not an AttributeError on the range
        check_is_fitted(self, ("n_features_in_", "input_min_", "input_max_"))
        names, cols = getattr(self, "feature_names_in_", None), getattr(X, "columns", None)
        if names is not None and cols is not None and [str(c) for c in cols] != [str(c) for c in names]:
            # the range is per position: columns in another order were compared with the
            # wrong inputs' ranges (predict refuses such a frame, as scikit-learn does)
            raise ValidationError(f"X has columns {[str(c) for c in cols]}, but the map was fitted on "
                                  f"{[str(c) for c in names]}: the same names in the same order are needed")
        X = as_float_array(X, "X", ndim=2, last_dim=int(self.n_features_in_))
        span = self.input_max_ - self.input_min_
        slack = rel_tol * np.where(span > 0, span, 1.0)
        inside = (X >= self.input_min_ - slack) & (X <= self.input_max_ + slack)
        return inside.all(axis=1)

    def predict_with_flags(self, X: Any) -> tuple[np.ndarray, np.ndarray]:
        """``predict(X)`` and :meth:`in_support` together: ``(y_pred, inside)``."""
        return self.predict(X), self.in_support(X)  # type: ignore[attr-defined]

    # -- persistence ---------------------------------------------------------------
    def _get_state(self) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
        raise NotImplementedError

    def _set_state(self, meta: dict[str, Any], arrays: dict[str, np.ndarray]) -> None:
        raise NotImplementedError

    def _bundle_parts(self) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
        """Everything :meth:`save` writes: ``(meta, arrays)`` (also embedded by other bundles)."""
        if not hasattr(self, "n_features_in_"):
            # NotFittedError is a ValueError too: callers catching ValueError keep working
            raise NotFittedError(f"{type(self).__name__} is not fitted; call fit before save")
        meta, arrays = self._get_state()
        meta = {
            "params": to_jsonable(self.get_params(deep=False)),  # type: ignore[attr-defined]
            "n_features_in": int(self.n_features_in_),
            **meta,
        }
        arrays = {"input_min": self.input_min_, "input_max": self.input_max_, **arrays}
        return meta, arrays

    def save(self, path: str | os.PathLike) -> Path:
        """Save the fitted map as a versioned JSON + npz folder (no pickle).

        Raises
        ------
        sklearn.exceptions.NotFittedError
            The map is not fitted (nothing is written).
        """
        meta, arrays = self._bundle_parts()
        return save_bundle(path, type(self).__name__, self._format_version, meta, arrays)

    @classmethod
    def load(cls, path: str | os.PathLike) -> "MapEstimatorMixin":
        """Load a map saved by :meth:`save`; a file of another class or version is refused."""
        meta, arrays, _ = load_bundle(path, cls.__name__, cls._format_version)
        return cls._from_bundle(meta, arrays, path)

    @classmethod
    def _from_bundle(cls, meta: dict[str, Any], arrays: dict[str, np.ndarray], path: Any) -> "MapEstimatorMixin":
        """Rebuild a fitted map from its bundle parts; every field is checked.

        The fields this mixin writes (``params``, ``n_features_in``, ``input_min``,
        ``input_max``) are checked here; a subclass's ``_set_state`` checks its own and may
        raise ModelFileError, ValueError or KeyError (all reported as ModelFileError).
        """
        f = ModelFields(meta, path)
        params = f.get("params")
        if not isinstance(params, dict):
            raise f.fail("params", f"must be a record of hyper-parameters, got {type(params).__name__}")
        known = set(cls._get_param_names()) if hasattr(cls, "_get_param_names") else set(params)  # type: ignore[attr-defined]
        unknown = sorted(set(params) - known)
        if unknown:
            raise f.fail("params", f"holds unknown hyper-parameter(s) {unknown} of {cls.__name__}")
        missing = sorted(known - set(params))
        if missing:  # save writes every one of them
            raise f.fail("params", f"lacks hyper-parameter(s) {missing} of {cls.__name__}")
        try:
            est = cls(**params)  # type: ignore[call-arg]
        except (TypeError, ValueError) as exc:
            raise f.fail("params", f"is refused by {cls.__name__} ({exc})") from None
        F = f.int("n_features_in", 1, MAX_FEATURES)
        lo = model_array(arrays, "input_min", path, (F,))
        hi = model_array(arrays, "input_max", path, (F,))
        if not np.all(lo <= hi) or not np.all(np.isfinite(hi - lo)):
            raise ModelFileError(f"{path}: arrays 'input_min'/'input_max' are not a range (min > max or overflow)")
        est.n_features_in_, est.input_min_, est.input_max_ = F, lo, hi
        try:
            est._set_state(meta, arrays)
        except ModelFileError as exc:
            if str(exc).startswith(str(path)):
                raise
            raise ModelFileError(f"{path}: {exc}") from None
        except KeyError as exc:
            raise ModelFileError(f"{path}: field or array {exc} is missing") from None
        except (TypeError, ValueError, IndexError) as exc:
            raise ModelFileError(f"{path}: model fields malformed ({exc})") from None
        return est


# -- any scikit-learn regressor as a map -------------------------------------------------------
# The task map of any task (core.task_map.TaskMap) and the throw's map (TaskMetaMap) take the
# same regressors with the same checks and words: these functions are both their checks.

def estimator_name(est: Any) -> str:
    """``est`` as an error names it: a Pipeline by its steps, ``Pipeline(StandardScaler, Ridge)``."""
    if isinstance(est, type):
        return est.__name__
    steps = getattr(est, "steps", None)
    if isinstance(steps, list) and all(isinstance(s, tuple) and len(s) == 2 for s in steps):
        return f"{type(est).__name__}({', '.join(estimator_name(s[1]) for s in steps)})"
    return type(est).__name__


def regressor_tags(est: Any) -> dict[str, Any]:
    """What scikit-learn's tags say of ``est``: ``estimator_type`` and ``multi_output``; empty
    for an estimator whose tags cannot be read (one not derived from BaseEstimator)."""
    try:
        tags = get_tags(est)
    except (AttributeError, TypeError, ValueError):
        return {}
    return {"estimator_type": tags.estimator_type, "multi_output": bool(tags.target_tags.multi_output)}


def clone_regressor(est: Any) -> Any:
    """An unfitted copy (:func:`sklearn.base.clone`) of ``est``, a scikit-learn regressor that is
    not a map of :mod:`dmpmanifold.estimators` (a Pipeline, say).

    Raises
    ------
    ValidationError
        ``est`` is a class, has no ``fit``/``predict``, cannot be cloned (no
        ``get_params``/``set_params``), or is a classifier or clusterer; the message names it.
    """
    name = estimator_name(est)
    if isinstance(est, type):
        raise ValidationError(f"estimator must be an estimator instance, got the class {name}; "
                              f"pass {name}() (with its settings)")
    if not (callable(getattr(est, "fit", None)) and callable(getattr(est, "predict", None))):
        raise ValidationError(f"estimator must be a method name ({', '.join(METHODS)}) or a scikit-learn "
                              f"regressor with fit and predict, got {name}")
    try:
        # scikit-learn's convention: the instance passed holds settings only, and a refit
        # (cross-validation, a library's members) never shares fitted state with it
        fresh = clone(est)
    except (TypeError, RuntimeError) as exc:
        raise ValidationError(f"estimator {name} cannot be cloned by sklearn.base.clone ({exc}); a map "
                              "estimator needs get_params/set_params (derive it from sklearn.base.BaseEstimator)") from None
    kind = regressor_tags(fresh).get("estimator_type")
    if kind in ("classifier", "clusterer"):
        raise ValidationError(f"estimator {name} is a {kind}; the map predicts continuous meta parameters "
                              "and needs a regressor")
    return fresh


def fit_regressor(est: Any, X: np.ndarray, Y: np.ndarray, outputs: Any, source: str) -> None:
    """``est.fit(X, Y)`` for a regressor from outside :mod:`dmpmanifold.estimators`, checked to
    predict one finite row of the m meta parameters (``outputs``, named in errors) per input row.

    Raises
    ------
    ValidationError
        A single-output regressor on several meta parameters (naming MultiOutputRegressor), a
        prediction of another shape, or NaN/infinity predicted on the training rows.
    """
    name = estimator_name(est)
    m = Y.shape[1]
    try:
        est.fit(X, Y)
    except (ValueError, TypeError) as exc:
        if m > 1 and not regressor_tags(est).get("multi_output", False):
            # SVR's "y should be a 1d array, got an array of shape (30, 2)" names no remedy
            raise ValidationError(f"estimator {name} could not be fitted on the {m} meta parameters "
                                  f"{list(outputs)} ({exc}); a single-output regressor goes in "
                                  "sklearn.multioutput.MultiOutputRegressor") from exc
        raise
    # predict's numbers are taken as the meta parameters: a wrong shape (a transformer's
    # columns, a single output) would be misread later with no name on it
    Yhat = np.asarray(est.predict(X), dtype=np.float64)
    if Yhat.shape not in ((len(X), m),) + (((len(X),),) if m == 1 else ()):
        raise ValidationError(f"estimator {name} predicts an array of shape {Yhat.shape} for {len(X)} rows; "
                              f"the map needs ({len(X)}, {m}), one column per meta parameter {list(outputs)}")
    if not np.all(np.isfinite(Yhat)):
        raise ValidationError(f"{source}: estimator {name} predicts NaN or infinity on its own training rows")


def split_settings(params: dict[str, Any], names: tuple[str, ...], owner: str) -> tuple[dict[str, Any], dict[str, Any]]:
    """``set_params``' keywords as ``(own, nested)``: a map's own settings ``names`` and its
    estimator's, given as ``estimator__<name>`` (scikit-learn's spelling), the prefix removed.

    Raises
    ------
    ValidationError
        A keyword that is neither (named, with what ``owner`` has), before anything is set.
    """
    own: dict[str, Any] = {}
    nested: dict[str, Any] = {}
    for key, value in params.items():
        head, sep, sub = key.partition("__")
        if head not in names or (sep and head != "estimator"):
            raise ValidationError(f"{owner} has no setting {key!r}; it has {', '.join(names)} and estimator__<name>")
        if sep:
            nested[sub] = value
        else:
            own[head] = value
    return own, nested


def unsavable_text(owner: str, est: Any) -> str:
    """Why a map of ``owner`` (its class name) holding the foreign estimator ``est`` cannot be saved."""
    return (f"cannot save this {owner}: its estimator {estimator_name(est)} has no file form but a pickle, "
            "and model files are JSON + npz only; the maps of dmpmanifold.estimators can be saved "
            f"(estimator={', '.join(map(repr, METHODS))} or an instance of their classes)")


def refuse_overflowing_spread(A: np.ndarray, name: str, names: Any = None) -> np.ndarray:
    """The column standard deviations of the finite training array ``A``, refusing overflow.

    Values beyond ~1e154 square to infinity: the standard deviation overflows, and a map
    that standardises by it silently dropped such an input (scale inf: every row at 0) or
    predicted NaN for such an output (0 times inf).

    Raises
    ------
    ValidationError
        Naming the first such column of ``A`` (``names`` if given, else its index).
    """
    A2 = A.reshape(len(A), -1)
    with np.errstate(over="ignore", invalid="ignore"):
        std = A2.std(axis=0)
    bad = np.flatnonzero(~np.isfinite(std))
    if bad.size:
        j = int(bad[0])
        col = f"column {names[j]!s}" if names is not None else f"column {j}"
        raise ValidationError(f"{name}: {col} is too large to standardise (its standard deviation overflows "
                              "float64, values beyond ~1e154); rescale it")
    return std


def column_scale(A: np.ndarray, name: str, names: Any = None, *, floor: float = 0.0) -> np.ndarray:
    """The per-column scale a map standardises the finite training array ``A`` by: its
    standard deviation, or 1 where the column has no spread to scale by.

    No spread: one value throughout (its standard deviation is then the mean's round-off, 125
    rows of 1.1 give 2.7e-15, and dividing by it made a query 1e-7 off that value, inside the
    support, a far one), a deviation of 0, or one below ``floor * max(1, |mean|)``. A
    deviation that overflows is refused (:func:`refuse_overflowing_spread`).
    """
    A2 = A.reshape(len(A), -1)
    std = refuse_overflowing_spread(A2, name, names)
    flat = (A2.max(axis=0) == A2.min(axis=0)) | (std <= 0.0)
    if floor:
        flat |= std < floor * np.maximum(1.0, np.abs(A2.mean(axis=0)))
    return np.where(flat, 1.0, std)


def _import_known_kinds() -> None:
    """Import the modules of every known map class, so that their classes register."""
    import importlib

    for module, _ in set(METHODS.values()):
        importlib.import_module(module)


def estimator_class(kind: str) -> type:
    """The registered map class saved under ``kind`` (its class name)."""
    if kind not in _REGISTRY:
        _import_known_kinds()
    if kind not in _REGISTRY:
        raise ModelFileError(f"unknown map kind {kind!r} (known: {sorted(_REGISTRY)})")
    return _REGISTRY[kind]


def load_estimator(path: str | os.PathLike) -> MapEstimatorMixin:
    """Load any map saved by ``save``, whatever its class."""
    version = _peek_version(path)  # imports the class's module if needed
    meta, arrays, kind = load_bundle(path, tuple(_REGISTRY), version)
    return _REGISTRY[kind]._from_bundle(meta, arrays, path)  # type: ignore[attr-defined]


def _peek_version(path: str | os.PathLike) -> int:
    import json

    folder = Path(path)
    if not folder.is_dir():
        raise ModelFileError(f"{path} is not a dmpmanifold model folder (expected a folder with {MODEL_JSON})")
    # the same bounded read as load_bundle's: a plain read_text() hung on a FIFO, ran out of
    # memory on a link to /dev/zero and let UnicodeDecodeError out on a binary file
    raw = read_model_file(folder, MODEL_JSON, MAX_MODEL_JSON_BYTES)
    try:
        record = json.loads(raw)
        kind = record["kind"]
        cls = estimator_class(kind)
    except (ValueError, RecursionError, KeyError, TypeError, ModelFileError):
        raise ModelFileError(f"{path} does not hold a known map kind (known: {sorted(_REGISTRY)})") from None
    return cls._format_version  # type: ignore[attr-defined]
