"""Standard regressors as task->meta maps, to compare the paper's kernel map against.

Every baseline is a scikit-learn regressor with the :class:`MapEstimatorMixin` interface
(``in_support``, ``predict_with_flags``, pickle-free ``save``/``load``). Inputs are
standardised inside each (mean 0, standard deviation 1 per column from the training data;
a constant column is only centred), so no Pipeline is needed around them. A fitted map is
defined by plain arrays, and ``predict`` evaluates those arrays directly, both after ``fit``
and after ``load``, so a round trip reproduces predictions exactly.

* :class:`GaussianProcessBaseline`: one GP per output, ``C * RBF(ARD) + White``.
* :class:`KernelRidgeBaseline`: RBF kernel ridge per output, ``alpha`` and ``gamma`` by
  seeded K-fold grid search.
* :class:`KNNBaseline`: distance-weighted k nearest neighbours, ``k`` by seeded K-fold CV.
* :class:`LinearExtrapolationBaseline`: the "linearise around one known throw" adaptation
  the paper's introduction warns about (first-order Taylor expansion at a training point).
* :class:`GMRBaseline`: Gaussian mixture regression (the ``gmr`` package), as
  movement_primitives maps contexts to primitive parameters; components by BIC.

Loading checks every stored field against what ``fit`` could have written (shapes, signs,
types, the hyper-parameters) and names the field it refuses.
"""

from __future__ import annotations

import warnings

from numbers import Integral
from typing import Any, Sequence

import numpy as np
from sklearn.exceptions import ConvergenceWarning
from scipy.linalg import solve_triangular
from sklearn.base import BaseEstimator, RegressorMixin
from sklearn.gaussian_process import GaussianProcessRegressor
from sklearn.gaussian_process.kernels import RBF, ConstantKernel, Kernel, WhiteKernel
from sklearn.kernel_ridge import KernelRidge
from sklearn.metrics.pairwise import rbf_kernel
from sklearn.model_selection import GridSearchCV, KFold
from sklearn.neighbors import KNeighborsRegressor
from sklearn.utils import check_random_state
from sklearn.utils.validation import check_is_fitted, validate_data
from threadpoolctl import threadpool_limits

from .._validation import check_bool, refuse_casts
from ..errors import ValidationError
from . import _fields
from ._base import MapEstimatorMixin, column_scale, refuse_overflowing_spread
from .kernel import json_safe_params

__all__ = [
    "GaussianProcessBaseline",
    "KernelRidgeBaseline",
    "KNNBaseline",
    "LinearExtrapolationBaseline",
    "GMRBaseline",
]

_EPS_SCALE = 10 * np.finfo(np.float64).eps  # below this a std is treated as 0 (as sklearn does)
_Z_CLIP = 1e100  # standardised queries are clipped here (see _ScaledMap._z)


def _positive_seq(value: Any, name: str) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValidationError(f"{name} must be a list of positive numbers, got {value!r}") from None
    if arr.ndim != 1 or arr.size == 0 or not np.all(np.isfinite(arr) & (arr > 0)):
        raise ValidationError(f"{name} must be a non-empty list of finite numbers > 0, got {value!r}")
    return arr


def _int_at_least(value: Any, name: str, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, Integral) or int(value) < minimum:
        raise ValidationError(f"{name} must be an integer >= {minimum}, got {value!r}")
    return int(value)


def _bounds(value: Any, name: str) -> tuple[float, float]:
    try:
        lo, hi = (float(v) for v in value)
    except (TypeError, ValueError):
        raise ValidationError(f"{name} must be a pair (low, high), got {value!r}") from None
    if not (np.isfinite(lo) and np.isfinite(hi) and 0 < lo < hi):
        raise ValidationError(f"{name} must satisfy 0 < low < high (finite), got {value!r}")
    return lo, hi


def _is_positive_number(v: Any) -> bool:
    return not isinstance(v, bool) and isinstance(v, (int, float)) and np.isfinite(v) and v > 0


def _rows(arrays: dict[str, np.ndarray], key: str, n_features: int) -> int:
    """Rows of a stored (n, n_features) training array, checked before its contents."""
    shape = np.shape(arrays[key])
    if len(shape) != 2 or shape[0] < 1 or shape[1] != n_features:
        raise ValueError(f"array {key!r} has shape {shape}, expected (n_samples, {n_features})")
    return int(shape[0])


def _kfold(n: int, cv: int, random_state: Any) -> KFold:
    # fewer rows than folds: leave-one-out-like, never an error
    return KFold(n_splits=max(2, min(cv, n)), shuffle=True, random_state=check_random_state(random_state).randint(2**31 - 1))


class _ScaledMap(MapEstimatorMixin, RegressorMixin, BaseEstimator):
    """Shared plumbing: validation, input standardisation, output shape, persistence.

    Subclasses implement ``_fit_z(Z, Y)``, ``_predict_z(Z) -> (n, m)``,
    ``_state() -> (meta, arrays)`` and ``_restore(meta, arrays)``.
    """

    def __sklearn_tags__(self):  # noqa: D105
        tags = super().__sklearn_tags__()
        tags.target_tags.multi_output = True
        tags.target_tags.single_output = True
        return tags

    def fit(self, X: Any, y: Any) -> "_ScaledMap":
        """Fit the map.

        Parameters
        ----------
        X : array-like of shape (n_samples, n_features)
        y : array-like of shape (n_samples,) or (n_samples, n_outputs)

        Returns
        -------
        self

        Raises
        ------
        ValidationError
            ``X`` or ``y`` holds booleans or strings (a bool array or DataFrame column, a bool
            in a list, ``"0.5"``), which scikit-learn's validation would cast to numbers.
        """
        # scikit-learn's check_array casts True to 1.0 and "0.5" to 0.5: refused first
        refuse_casts(X, "X")
        refuse_casts(y, "y")
        X, y = validate_data(self, X, y, multi_output=True, y_numeric=True, ensure_min_samples=2, dtype=np.float64)
        y = np.asarray(y, dtype=np.float64)
        self._check_params()
        x_scale = column_scale(X, "X", getattr(self, "feature_names_in_", None), floor=_EPS_SCALE)
        refuse_overflowing_spread(y, "y")  # each subclass scales its outputs its own way
        self._record_support(X)
        self.x_mean_ = X.mean(axis=0)  # (F,)
        self.x_scale_ = x_scale
        self.y_1d_ = y.ndim == 1
        Y = y.reshape(len(y), -1)  # (n, m)
        self.n_outputs_ = Y.shape[1]
        # numpy and scipy wheels each bundle an OpenBLAS; a fit that alternates between them
        # (the GP optimiser, the kernel-ridge grid) ran ~10x slower with both pools spinning
        # on 2 cores. One BLAS thread costs little at these sizes.
        with threadpool_limits(limits=1, user_api="blas"):
            self._fit_z((X - self.x_mean_) / self.x_scale_, Y)
        return self

    def predict(self, X: Any) -> np.ndarray:
        """Predict the outputs.

        Parameters
        ----------
        X : array-like of shape (n_samples, n_features_in_)

        Returns
        -------
        ndarray of shape (n_samples,) if ``y`` was 1-D at fit, else (n_samples, n_outputs_)

        Raises
        ------
        ValidationError
            ``X`` holds booleans or strings (refused, not cast).
        """
        check_is_fitted(self, "x_mean_")
        refuse_casts(X, "X")  # check_array would cast booleans and strings (as in fit)
        X = validate_data(self, X, reset=False, dtype=np.float64)
        out = self._predict_z(self._z(X))
        return out[:, 0] if self.y_1d_ else out

    def _z(self, X: np.ndarray) -> np.ndarray:
        """Standardised inputs, clipped at 1e100 standard deviations: any finite query then
        has finite squared distances (KNN's and GMR's overflowed to inf / NaN from ~1e154
        on); so far out, every map here has long reached its limiting answer."""
        with np.errstate(over="ignore"):
            Z = (X - self.x_mean_) / self.x_scale_
        return np.clip(Z, -_Z_CLIP, _Z_CLIP)

    # -- hooks ---------------------------------------------------------------------------------
    def _check_params(self) -> None:
        pass

    def _fit_z(self, Z: np.ndarray, Y: np.ndarray) -> None:
        raise NotImplementedError

    def _predict_z(self, Z: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def _state(self) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
        raise NotImplementedError

    def _restore(self, meta: dict[str, Any], arrays: dict[str, np.ndarray]) -> None:
        raise NotImplementedError

    # -- persistence -----------------------------------------------------------------------------
    def _get_state(self) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
        meta, arrays = self._state()
        meta = {
            # overrides the base's raw get_params: tuples/arrays must become JSON lists
            "params": json_safe_params(self),
            "n_outputs": int(self.n_outputs_),
            "y_1d": bool(self.y_1d_),
            "feature_names_in": [str(s) for s in self.feature_names_in_] if hasattr(self, "feature_names_in_") else None,
            **meta,
        }
        return meta, {"x_mean": self.x_mean_, "x_scale": self.x_scale_, **arrays}

    def _set_state(self, meta: dict[str, Any], arrays: dict[str, np.ndarray]) -> None:
        # every field is checked against what fit could have written (a model.json edited with
        # its checksum recomputed reaches this point); ValueError names the field
        F = _fields.support(self, meta, arrays)
        _fields.checked_params(self, self._check_params)
        self.x_mean_ = _fields.field_array(arrays, "x_mean", (F,))
        self.x_scale_ = _fields.field_array(arrays, "x_scale", (F,), positive=True)
        self.n_outputs_ = _fields.field_int(meta, "n_outputs", 1, 10_000)
        self.y_1d_ = _fields.field_bool(meta, "y_1d")
        if self.y_1d_ and self.n_outputs_ != 1:
            raise ValueError(f"field 'y_1d' is true but 'n_outputs' is {self.n_outputs_}")
        names = _fields.feature_names(meta, F)
        if names is not None:
            self.feature_names_in_ = names
        self._restore(meta, arrays)


# ------------------------------------------------------------------------------------------------
class GaussianProcessBaseline(_ScaledMap):
    r"""Gaussian-process regression, one GP per output (scikit-learn's optimiser).

    Kernel on standardised inputs: :math:`C \cdot \mathrm{RBF}(\ell_1..\ell_d) + \mathrm{White}`
    (ARD: one length scale per input), outputs normalised (``normalize_y=True``); the
    hyper-parameters maximise the log marginal likelihood from the default start plus
    ``n_restarts_optimizer`` seeded random starts. The predictive mean is
    :math:`\bar y(x) = \sigma_y\, k(x, X)\,\alpha + \mu_y`, evaluated from the stored
    ``alpha`` and kernel hyper-parameters.

    Parameters
    ----------
    n_restarts_optimizer : int, default=2
    length_scale_bounds : (float, float), default=(1e-2, 1e3)
        In standard deviations of the inputs.
    noise_level_bounds : (float, float), default=(1e-10, 1e-1)
        Of the normalised outputs. Noise-free simulation data drive it to the lower bound
        (scikit-learn then warns with a ConvergenceWarning).
    random_state : int, RandomState or None, default=0

    Attributes
    ----------
    kernels_ : list of sklearn Kernel
        Fitted kernel per output (hyper-parameters fixed).
    X_train_ : ndarray of shape (n_samples, n_features_in_)
        Standardised training inputs.
    alpha_ : ndarray of shape (n_outputs_, n_samples)
    L_ : ndarray of shape (n_outputs_, n_samples, n_samples)
        Lower Cholesky factors of the training kernel matrices (for ``return_std``).
    y_mean_, y_std_ : ndarray of shape (n_outputs_,)
    log_marginal_likelihood_ : ndarray of shape (n_outputs_,)
    """

    _format_version = 1

    def __init__(
        self,
        n_restarts_optimizer: int = 2,
        length_scale_bounds: tuple[float, float] = (1e-2, 1e3),
        noise_level_bounds: tuple[float, float] = (1e-10, 1e-1),
        random_state: int | np.random.RandomState | None = 0,
    ) -> None:
        self.n_restarts_optimizer = n_restarts_optimizer
        self.length_scale_bounds = length_scale_bounds
        self.noise_level_bounds = noise_level_bounds
        self.random_state = random_state

    def _check_params(self) -> None:
        _int_at_least(self.n_restarts_optimizer, "n_restarts_optimizer", 0)
        _bounds(self.length_scale_bounds, "length_scale_bounds")
        _bounds(self.noise_level_bounds, "noise_level_bounds")

    @staticmethod
    def _kernel(constant: float, length_scale: np.ndarray, noise: float, ls_bounds: Any = "fixed", nl_bounds: Any = "fixed", c_bounds: Any = "fixed") -> Kernel:
        return ConstantKernel(constant, c_bounds) * RBF(length_scale, ls_bounds) + WhiteKernel(noise, nl_bounds)

    def _fit_z(self, Z: np.ndarray, Y: np.ndarray) -> None:
        n, d = Z.shape
        seeds = check_random_state(self.random_state).randint(2**31 - 1, size=Y.shape[1])
        kernels, alphas, Ls, means, stds, lml = [], [], [], [], [], []
        for j in range(Y.shape[1]):
            start = self._kernel(1.0, np.ones(d), 1e-5, tuple(self.length_scale_bounds), tuple(self.noise_level_bounds), (1e-3, 1e3))
            gp = GaussianProcessRegressor(start, normalize_y=True, n_restarts_optimizer=self.n_restarts_optimizer, random_state=int(seeds[j]))
            with warnings.catch_warnings():
                # simulated throws are noise-free: the noise level sits at its lower bound and
                # L-BFGS stops on a flat likelihood; both are expected, not a user's problem
                warnings.simplefilter("ignore", ConvergenceWarning)
                gp.fit(Z, Y[:, j])
            # rebuild with the fitted values, bounds fixed: what save/load reproduces exactly
            k = gp.kernel_
            kernels.append(self._kernel(float(k.k1.k1.constant_value), np.atleast_1d(np.asarray(k.k1.k2.length_scale, dtype=np.float64)), float(k.k2.noise_level)))
            alphas.append(np.asarray(gp.alpha_, dtype=np.float64).reshape(n))
            Ls.append(np.asarray(gp.L_, dtype=np.float64))
            mu, sd = Y[:, j].mean(), Y[:, j].std()
            means.append(mu)
            stds.append(sd if sd >= _EPS_SCALE else 1.0)  # as normalize_y does
            lml.append(float(gp.log_marginal_likelihood_value_))
        self.X_train_ = Z
        self.kernels_ = kernels
        self.alpha_ = np.stack(alphas)
        self.L_ = np.stack(Ls)
        self.y_mean_ = np.asarray(means)
        self.y_std_ = np.asarray(stds)
        self.log_marginal_likelihood_ = np.asarray(lml)

    def _predict_z(self, Z: np.ndarray, return_std: bool = False) -> Any:
        mean = np.empty((len(Z), self.n_outputs_))
        std = np.empty_like(mean) if return_std else None
        for j, k in enumerate(self.kernels_):
            Kt = k(Z, self.X_train_)  # (n_query, n_train)
            mean[:, j] = self.y_std_[j] * (Kt @ self.alpha_[j]) + self.y_mean_[j]
            if return_std:
                V = solve_triangular(self.L_[j], Kt.T, lower=True, check_finite=False)
                var = np.maximum(k.diag(Z) - np.einsum("ij,ij->j", V, V), 0.0)
                std[:, j] = np.sqrt(var) * self.y_std_[j]
        return (mean, std) if return_std else mean

    def predict(self, X: Any, return_std: bool = False) -> Any:
        """Predictive mean (and standard deviation, including the fitted white noise).

        Parameters
        ----------
        X : array-like of shape (n_samples, n_features_in_)
        return_std : bool, default=False

        Returns
        -------
        mean : ndarray of shape (n_samples,) or (n_samples, n_outputs_)
        std : ndarray of the same shape, only if ``return_std``

        Raises
        ------
        ValidationError
            ``return_std`` not a bool (``"no"`` would be truthy and return a tuple); ``X``
            holding booleans or strings (refused, not cast).
        """
        if not check_bool(return_std, "return_std"):
            return super().predict(X)
        check_is_fitted(self, "x_mean_")
        refuse_casts(X, "X")  # check_array would cast booleans and strings (as in fit)
        X = validate_data(self, X, reset=False, dtype=np.float64)
        mean, std = self._predict_z(self._z(X), return_std=True)
        return (mean[:, 0], std[:, 0]) if self.y_1d_ else (mean, std)

    def _state(self) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
        hyper = [
            {"constant_value": float(k.k1.k1.constant_value), "length_scale": [float(v) for v in np.atleast_1d(k.k1.k2.length_scale)], "noise_level": float(k.k2.noise_level)}
            for k in self.kernels_
        ]
        arrays = {"X_train": self.X_train_, "alpha": self.alpha_, "L": self.L_, "y_mean": self.y_mean_, "y_std": self.y_std_, "log_marginal_likelihood": self.log_marginal_likelihood_}
        return {"kernels": hyper}, arrays

    def _restore(self, meta: dict[str, Any], arrays: dict[str, np.ndarray]) -> None:
        m, F = self.n_outputs_, int(self.n_features_in_)
        Xt = np.asarray(arrays["X_train"])
        if Xt.ndim != 2 or Xt.shape[0] < 1:
            raise ValueError(f"array 'X_train' has shape {Xt.shape}, expected (n_samples, {F})")
        n = Xt.shape[0]
        Xt = _fields.field_array(arrays, "X_train", (n, F))
        hyper = meta["kernels"]
        if not isinstance(hyper, list) or len(hyper) != m:
            raise ValueError(f"field 'kernels' must be a list of {m} kernel records")
        alpha = _fields.field_array(arrays, "alpha", (m, n))
        L = _fields.field_array(arrays, "L", (m, n, n))
        if not np.all(np.diagonal(L, axis1=1, axis2=2) > 0):
            raise ValueError("array 'L' is not a Cholesky factor (diagonal must be > 0)")
        y_mean = _fields.field_array(arrays, "y_mean", (m,))
        y_std = _fields.field_array(arrays, "y_std", (m,), positive=True)
        lml = _fields.field_array(arrays, "log_marginal_likelihood", (m,), finite=False)
        kernels = []
        for j, h in enumerate(hyper):
            if not isinstance(h, dict):
                raise ValueError(f"field 'kernels[{j}]' must be a record")
            ls = h.get("length_scale")
            if not isinstance(ls, list) or len(ls) not in (1, F) or not all(_is_positive_number(v) for v in ls):
                raise ValueError(f"field 'kernels[{j}].length_scale' must be 1 or {F} numbers > 0, got {ls!r}")
            for key in ("constant_value", "noise_level"):
                if not _is_positive_number(h.get(key)):
                    raise ValueError(f"field 'kernels[{j}].{key}' must be a number > 0, got {h.get(key)!r}")
            kernels.append(self._kernel(float(h["constant_value"]), np.asarray(ls, dtype=np.float64), float(h["noise_level"])))
        self.X_train_ = Xt
        self.kernels_ = kernels
        self.alpha_, self.L_, self.y_mean_, self.y_std_, self.log_marginal_likelihood_ = alpha, L, y_mean, y_std, lml


# ------------------------------------------------------------------------------------------------
class KernelRidgeBaseline(_ScaledMap):
    r"""RBF kernel ridge regression per output, hyper-parameters by seeded K-fold grid search.

    On standardised inputs :math:`z` and each output centred and scaled,
    :math:`\hat y(x) = \mu_y + \sigma_y \sum_i c_i \exp(-\gamma \lVert z - z_i\rVert^2)` with the
    dual coefficients :math:`c = (K + \alpha I)^{-1} (y - \mu_y)/\sigma_y`; ``alpha`` and
    ``gamma`` minimise the K-fold cross-validated squared error of that output (scikit-learn
    ``GridSearchCV``, ``KFold(shuffle=True)`` seeded by ``random_state``).

    Parameters
    ----------
    alphas : sequence of float, default=(1e-8, 1e-6, 1e-4, 1e-2, 1.0)
    gammas : sequence of float, default=(0.01, 0.03, 0.1, 0.3, 1.0, 3.0)
        In 1 / (input standard deviation)^2.
    cv : int, default=5
        Folds (fewer when there are fewer rows).
    random_state : int, RandomState or None, default=0

    Attributes
    ----------
    alpha_, gamma_ : ndarray of shape (n_outputs_,)
        Chosen hyper-parameters.
    dual_coef_ : ndarray of shape (n_outputs_, n_samples)
    X_fit_ : ndarray of shape (n_samples, n_features_in_)
        Standardised training inputs.
    y_mean_, y_std_ : ndarray of shape (n_outputs_,)
    """

    _format_version = 1

    def __init__(
        self,
        alphas: Sequence[float] = (1e-8, 1e-6, 1e-4, 1e-2, 1.0),
        gammas: Sequence[float] = (0.01, 0.03, 0.1, 0.3, 1.0, 3.0),
        cv: int = 5,
        random_state: int | np.random.RandomState | None = 0,
    ) -> None:
        self.alphas = alphas
        self.gammas = gammas
        self.cv = cv
        self.random_state = random_state

    def _check_params(self) -> None:
        _positive_seq(self.alphas, "alphas")
        _positive_seq(self.gammas, "gammas")
        _int_at_least(self.cv, "cv", 2)

    def _fit_z(self, Z: np.ndarray, Y: np.ndarray) -> None:
        grid = {"alpha": list(_positive_seq(self.alphas, "alphas")), "gamma": list(_positive_seq(self.gammas, "gammas"))}
        folds = _kfold(len(Z), self.cv, self.random_state)
        mu = Y.mean(axis=0)
        sd = Y.std(axis=0)
        sd = np.where(sd < _EPS_SCALE, 1.0, sd)
        Ys = (Y - mu) / sd
        alpha, gamma, coef = [], [], []
        for j in range(Y.shape[1]):
            search = GridSearchCV(KernelRidge(kernel="rbf"), grid, cv=folds, scoring="neg_mean_squared_error")
            search.fit(Z, Ys[:, j])
            best = search.best_estimator_
            alpha.append(float(best.alpha))
            gamma.append(float(best.gamma))
            coef.append(np.asarray(best.dual_coef_, dtype=np.float64).reshape(len(Z)))
        self.alpha_ = np.asarray(alpha)
        self.gamma_ = np.asarray(gamma)
        self.dual_coef_ = np.stack(coef)
        self.X_fit_ = Z
        self.y_mean_ = mu
        self.y_std_ = sd

    def _predict_z(self, Z: np.ndarray) -> np.ndarray:
        out = np.empty((len(Z), self.n_outputs_))
        for j in range(self.n_outputs_):
            out[:, j] = self.y_mean_[j] + self.y_std_[j] * (rbf_kernel(Z, self.X_fit_, gamma=self.gamma_[j]) @ self.dual_coef_[j])
        return out

    def _state(self) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
        return {}, {"alpha": self.alpha_, "gamma": self.gamma_, "dual_coef": self.dual_coef_, "X_fit": self.X_fit_, "y_mean": self.y_mean_, "y_std": self.y_std_}

    def _restore(self, meta: dict[str, Any], arrays: dict[str, np.ndarray]) -> None:
        m, F = self.n_outputs_, int(self.n_features_in_)
        n = _rows(arrays, "X_fit", F)
        self.X_fit_ = _fields.field_array(arrays, "X_fit", (n, F))
        self.alpha_ = _fields.field_array(arrays, "alpha", (m,), positive=True)
        self.gamma_ = _fields.field_array(arrays, "gamma", (m,), positive=True)
        self.dual_coef_ = _fields.field_array(arrays, "dual_coef", (m, n))
        self.y_mean_ = _fields.field_array(arrays, "y_mean", (m,))
        self.y_std_ = _fields.field_array(arrays, "y_std", (m,), positive=True)


# ------------------------------------------------------------------------------------------------
class KNNBaseline(_ScaledMap):
    r"""k nearest neighbours in standardised inputs, weighted by inverse distance.

    :math:`\hat y(x) = \sum_{i \in N_k(x)} y_i / d_i \big/ \sum_{i \in N_k(x)} 1 / d_i`
    (a query on a training point returns its value). With ``n_neighbors="cv"``, ``k`` is the
    value of ``neighbors_grid`` (those not above the smallest training fold) with the least
    K-fold cross-validated squared error of the standardised outputs, all outputs equally
    weighted (one neighbourhood serves every output).

    Parameters
    ----------
    n_neighbors : "cv" or int, default="cv"
    neighbors_grid : sequence of int, default=(1, 2, 3, 5, 8, 13, 21)
    cv : int, default=5
    random_state : int, RandomState or None, default=0
        Seeds the K-fold shuffle.

    Attributes
    ----------
    n_neighbors_ : int
        The ``k`` used (capped at the number of training rows).
    X_fit_ : ndarray of shape (n_samples, n_features_in_)
        Standardised training inputs.
    y_fit_ : ndarray of shape (n_samples, n_outputs_)
    """

    _format_version = 1

    def __init__(
        self,
        n_neighbors: str | int = "cv",
        neighbors_grid: Sequence[int] = (1, 2, 3, 5, 8, 13, 21),
        cv: int = 5,
        random_state: int | np.random.RandomState | None = 0,
    ) -> None:
        self.n_neighbors = n_neighbors
        self.neighbors_grid = neighbors_grid
        self.cv = cv
        self.random_state = random_state

    def _check_params(self) -> None:
        if isinstance(self.n_neighbors, str):
            if self.n_neighbors != "cv":
                raise ValidationError(f"n_neighbors must be 'cv' or an integer >= 1, got {self.n_neighbors!r}")
        else:
            _int_at_least(self.n_neighbors, "n_neighbors", 1)
        grid = list(self.neighbors_grid) if hasattr(self.neighbors_grid, "__iter__") else None
        if not grid:
            raise ValidationError(f"neighbors_grid must be a non-empty list of integers >= 1, got {self.neighbors_grid!r}")
        for v in grid:
            _int_at_least(v, "neighbors_grid entries", 1)
        _int_at_least(self.cv, "cv", 2)

    def _fit_z(self, Z: np.ndarray, Y: np.ndarray) -> None:
        n = len(Z)
        if self.n_neighbors == "cv":
            folds = _kfold(n, self.cv, self.random_state)
            smallest_train = n - -(-n // folds.get_n_splits())  # n - ceil(n / folds)
            grid = sorted({int(v) for v in self.neighbors_grid if int(v) <= smallest_train}) or [1]
            sd = Y.std(axis=0)
            Ys = (Y - Y.mean(axis=0)) / np.where(sd < _EPS_SCALE, 1.0, sd)
            search = GridSearchCV(KNeighborsRegressor(weights="distance"), {"n_neighbors": grid}, cv=folds, scoring="neg_mean_squared_error")
            search.fit(Z, Ys)
            k = int(search.best_params_["n_neighbors"])
        else:
            k = int(self.n_neighbors)
        self.n_neighbors_ = min(k, n)
        self.X_fit_ = Z
        self.y_fit_ = Y
        self._build()

    def _build(self) -> None:
        # fitting a KNN only indexes the stored rows: rebuilt identically after load
        self._knn = KNeighborsRegressor(n_neighbors=self.n_neighbors_, weights="distance").fit(self.X_fit_, self.y_fit_)

    def _predict_z(self, Z: np.ndarray) -> np.ndarray:
        return self._knn.predict(Z).reshape(len(Z), self.n_outputs_)

    def _state(self) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
        return {"n_neighbors_": int(self.n_neighbors_)}, {"X_fit": self.X_fit_, "y_fit": self.y_fit_}

    def _restore(self, meta: dict[str, Any], arrays: dict[str, np.ndarray]) -> None:
        m, F = self.n_outputs_, int(self.n_features_in_)
        n = _rows(arrays, "X_fit", F)
        self.X_fit_ = _fields.field_array(arrays, "X_fit", (n, F))
        # standardised rows: beyond the query clip (_z) the squared distances overflow (NaN)
        if not np.all(np.abs(self.X_fit_) <= _Z_CLIP):
            raise ValueError(f"array 'X_fit' holds values beyond {_Z_CLIP:g} standard deviations, which fit cannot write")
        self.y_fit_ = _fields.field_array(arrays, "y_fit", (n, m))
        self.n_neighbors_ = _fields.field_int(meta, "n_neighbors_", 1, n)
        self._build()


# ------------------------------------------------------------------------------------------------
class LinearExtrapolationBaseline(_ScaledMap):
    r"""Adapt by linearising around one known throw: the baseline the paper's introduction
    argues is valid only near the original parameters.

    ``method="taylor"`` (default): a first-order Taylor expansion at one training point,

    .. math:: \hat y(x) = y_0 + J\,(x - x_0),

    where :math:`(x_0, y_0)` is the training row nearest (in standardised inputs) to
    ``anchor`` (default: the centroid of the training inputs), i.e. the "nominal throw", and
    the Jacobian :math:`J` is the slope of an affine least-squares fit to the
    ``n_neighbors`` training rows nearest to :math:`x_0` (the anchor included;
    minimum-norm if they are fewer than ``n_features + 1``). The expansion passes exactly
    through the anchor; only the slope is estimated.

    ``method="global"``: one least-squares plane through all training rows.

    Parameters
    ----------
    method : {"taylor", "global"}, default="taylor"
    anchor : None or array-like of shape (n_features,), default=None
        Nominal point in input units; ``None`` = the training centroid.
    n_neighbors : int or None, default=None
        Rows for the local slope; ``None`` = ``2 (n_features + 1)``; capped at the rows.
    random_state : any, default=None
        Unused (the fit is deterministic); accepted so that callers can seed every map alike
        (``dmpmanifold fit --seed`` passes it to all methods).

    Attributes
    ----------
    coef_ : ndarray of shape (n_outputs_, n_features_in_)
        :math:`J` in input units.
    intercept_ : ndarray of shape (n_outputs_,)
        So that ``predict(X) = X @ coef_.T + intercept_``.
    anchor_index_ : int
        Training row of the expansion point (-1 for ``"global"``).
    anchor_, anchor_output_ : ndarray
        :math:`x_0` and :math:`y_0` (NaN for ``"global"``).
    """

    _format_version = 1

    def __init__(
        self,
        method: str = "taylor",
        anchor: Sequence[float] | None = None,
        n_neighbors: int | None = None,
        random_state: Any = None,
    ) -> None:
        self.method = method
        self.anchor = anchor
        self.n_neighbors = n_neighbors
        self.random_state = random_state

    def __sklearn_tags__(self):  # noqa: D105
        tags = super().__sklearn_tags__()
        # by design: a tangent plane at one point does not fit a nonlinear map globally
        tags.regressor_tags.poor_score = True
        return tags

    def _check_params(self) -> None:
        if self.method not in ("taylor", "global"):
            raise ValidationError(f"method must be 'taylor' or 'global', got {self.method!r}")
        if self.n_neighbors is not None:
            _int_at_least(self.n_neighbors, "n_neighbors", 2)

    def _fit_z(self, Z: np.ndarray, Y: np.ndarray) -> None:
        n, d = Z.shape
        ones = np.ones((n, 1))
        if self.method == "global":
            sol = np.linalg.lstsq(np.hstack([ones, Z]), Y, rcond=None)[0]  # (1 + d, m)
            b_z, J_z = sol[0], sol[1:]  # (m,), (d, m)
            self.anchor_index_ = -1
            self.anchor_ = np.full(d, np.nan)
            self.anchor_output_ = np.full(Y.shape[1], np.nan)
            coef = (J_z / self.x_scale_[:, None]).T  # (m, d) in input units
            self.coef_ = coef
            self.intercept_ = b_z - coef @ self.x_mean_
            return
        if self.anchor is None:
            target = np.zeros(d)  # the centroid, in standardised units
        else:
            try:
                a = np.asarray(self.anchor, dtype=np.float64)
            except (TypeError, ValueError):
                raise ValidationError(f"anchor must be None or {d} numbers, got {self.anchor!r}") from None
            if a.shape != (d,) or not np.all(np.isfinite(a)):
                raise ValidationError(f"anchor must be None or {d} finite numbers, got {self.anchor!r}")
            target = (a - self.x_mean_) / self.x_scale_
        i0 = int(np.argmin(np.sum((Z - target) ** 2, axis=1)))
        k = min(n, 2 * (d + 1) if self.n_neighbors is None else int(self.n_neighbors))
        dist = np.sum((Z - Z[i0]) ** 2, axis=1)
        nb = np.argsort(dist, kind="stable")[:k]  # the anchor is first (distance 0)
        D = np.hstack([np.ones((k, 1)), Z[nb] - Z[i0]])  # (k, 1 + d)
        J_z = np.linalg.lstsq(D, Y[nb], rcond=None)[0][1:]  # (d, m)
        coef = (J_z / self.x_scale_[:, None]).T  # (m, d)
        x0 = Z[i0] * self.x_scale_ + self.x_mean_
        self.anchor_index_ = i0
        self.anchor_ = x0
        self.anchor_output_ = Y[i0].copy()
        self.coef_ = coef
        self.intercept_ = Y[i0] - coef @ x0

    def _predict_z(self, Z: np.ndarray) -> np.ndarray:
        X = Z * self.x_scale_ + self.x_mean_
        return X @ self.coef_.T + self.intercept_

    def _state(self) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
        return {"anchor_index": int(self.anchor_index_)}, {"coef": self.coef_, "intercept": self.intercept_, "anchor": self.anchor_, "anchor_output": self.anchor_output_}

    def _restore(self, meta: dict[str, Any], arrays: dict[str, np.ndarray]) -> None:
        m, F = self.n_outputs_, int(self.n_features_in_)
        self.anchor_index_ = _fields.field_int(meta, "anchor_index", -1)
        self.coef_ = _fields.field_array(arrays, "coef", (m, F))
        self.intercept_ = _fields.field_array(arrays, "intercept", (m,))
        glob = self.anchor_index_ == -1
        if glob != (self.method == "global"):
            raise ValueError(f"field 'anchor_index' is {self.anchor_index_} for method {self.method!r}")
        # "global" has no anchor: NaN there, finite for "taylor"
        self.anchor_ = _fields.field_array(arrays, "anchor", (F,), allow_nan=glob)
        self.anchor_output_ = _fields.field_array(arrays, "anchor_output", (m,), allow_nan=glob)


# ------------------------------------------------------------------------------------------------
class GMRBaseline(_ScaledMap):
    r"""Gaussian mixture regression (GMR): the peers' way from a context to primitive parameters.

    movement_primitives maps a context (here the task: landing point and height) to the
    parameters of a primitive by conditioning a Gaussian mixture fitted to the joint samples
    (its ``contextual`` examples use the ``gmr`` package). A mixture of :math:`K` Gaussians
    :math:`\mathcal N(\mu_k, \Sigma_k)` with weights :math:`\pi_k` is fitted to the stacked,
    standardised rows :math:`[z, y]`; the prediction is the conditional mean

    .. math::

        \hat y(z) = \sum_k h_k(z)\,\big(\mu_{y,k} + \Sigma_{yz,k}\Sigma_{zz,k}^{-1}(z - \mu_{z,k})\big),
        \qquad h_k(z) = \frac{\pi_k\,\mathcal N(z; \mu_{z,k}, \Sigma_{zz,k})}
                             {\sum_l \pi_l\,\mathcal N(z; \mu_{z,l}, \Sigma_{zz,l})},

    evaluated by ``gmr.GMM.predict`` (which normalises :math:`h_k` in log space). The mixture
    is fitted by expectation-maximisation with scikit-learn's ``GaussianMixture`` (full
    covariances, ``n_init`` seeded k-means++ starts, the best likelihood kept), because
    gmr's own EM has no covariance regulariser: on a full-factorial set the heights take five
    values only, components collapse onto those planes and the likelihood (so the BIC)
    diverges. ``reg_covar`` is added to the covariance diagonals (standardised units).

    Selection, on the training rows only: for each ``reg_covars`` value, the number of
    components is the count from 1 to ``max_components`` (capped at half the rows) with the
    least Bayesian information criterion (``n_components="bic"``; an int fixes it); the
    ``reg_covar`` whose (reg, count) has the least 5-fold cross-validated squared error of
    the standardised outputs (seeded ``KFold``) is kept, and the mixture refitted on all rows.

    Parameters
    ----------
    n_components : "bic" or int, default="bic"
    max_components : int, default=20
        Largest count tried by the BIC search.
    reg_covars : sequence of float > 0, default=(1e-3, 3e-3, 1e-2)
        Candidate diagonal regularisers (one value: no cross-validation).
    n_init : int, default=1
        EM starts per count.
    cv : int, default=5
        Folds of the ``reg_covar`` choice.
    random_state : int, RandomState or None, default=0

    Attributes
    ----------
    n_components_ : int
    reg_covar_ : float
    weights_ : ndarray of shape (n_components_,)
    means_ : ndarray of shape (n_components_, n_features_in_ + n_outputs_)
    covariances_ : ndarray of shape (n_components_, n_features_in_ + n_outputs_, same)
        The mixture over standardised ``[inputs, outputs]``.
    bic_ : ndarray of shape (n_tried,)
        BIC of each count tried with the chosen ``reg_covar`` (``[nan]`` for a fixed count).
    y_mean_, y_std_ : ndarray of shape (n_outputs_,)
        Output standardisation.
    """

    _format_version = 1

    def __init__(
        self,
        n_components: str | int = "bic",
        max_components: int = 20,
        reg_covars: Sequence[float] = (1e-3, 3e-3, 1e-2),
        n_init: int = 1,
        cv: int = 5,
        random_state: int | np.random.RandomState | None = 0,
    ) -> None:
        self.n_components = n_components
        self.max_components = max_components
        self.reg_covars = reg_covars
        self.n_init = n_init
        self.cv = cv
        self.random_state = random_state

    def _check_params(self) -> None:
        if isinstance(self.n_components, str):
            if self.n_components != "bic":
                raise ValidationError(f"n_components must be 'bic' or an integer >= 1, got {self.n_components!r}")
        else:
            _int_at_least(self.n_components, "n_components", 1)
        _int_at_least(self.max_components, "max_components", 1)
        _int_at_least(self.n_init, "n_init", 1)
        _int_at_least(self.cv, "cv", 2)
        _positive_seq(self.reg_covars, "reg_covars")

    def _mixture(self, D: np.ndarray, reg: float, seed: int) -> tuple[Any, list[float]]:
        """The BIC-chosen (or fixed-count) mixture of the rows D, and the BIC of each count."""
        from sklearn.mixture import GaussianMixture

        n = len(D)
        if self.n_components == "bic":
            counts = list(range(1, max(1, min(int(self.max_components), n // 2)) + 1))
        else:
            counts = [min(int(self.n_components), n)]
        best, bics = None, []
        for c in counts:
            gm = GaussianMixture(c, covariance_type="full", reg_covar=reg, n_init=int(self.n_init),
                                 init_params="k-means++", random_state=seed)
            with warnings.catch_warnings():
                # EM that stops at max_iter on a few rows is still a valid mixture
                warnings.simplefilter("ignore", ConvergenceWarning)
                gm.fit(D)
            bic = float(gm.bic(D)) if len(counts) > 1 else float("nan")
            bics.append(bic)
            if best is None or bic < best[0]:
                best = (bic, gm)
        return best[1], bics

    @staticmethod
    def _condition(gm: Any, Z: np.ndarray) -> np.ndarray:
        from gmr import GMM

        g = GMM(gm.n_components, priors=gm.weights_, means=gm.means_, covariances=gm.covariances_, random_state=0)
        return g.predict(np.arange(Z.shape[1]), Z)

    def _fit_z(self, Z: np.ndarray, Y: np.ndarray) -> None:
        n, F = Z.shape
        mu = Y.mean(axis=0)
        sd = Y.std(axis=0)
        sd = np.where(sd < _EPS_SCALE, 1.0, sd)
        Ys = (Y - mu) / sd
        D = np.hstack([Z, Ys])  # (n, F + m)
        seed = int(check_random_state(self.random_state).randint(2**31 - 1))
        regs = [float(r) for r in dict.fromkeys(_positive_seq(self.reg_covars, "reg_covars").tolist())]
        if len(regs) > 1 and n < 3:
            # two folds of one row each: a mixture cannot be fitted to one row
            raise ValidationError(f"GMRBaseline: {n} rows are too few to cross-validate {len(regs)} reg_covars "
                                  "(each fold would train on 1 row); give at least 3 rows or one reg_covars value")
        best = None
        for reg in regs:
            gm, bics = self._mixture(D, reg, seed)
            if len(regs) == 1:
                best = (0.0, reg, gm, bics)
                break
            # the count BIC chose for this reg, scored out of fold
            folds = _kfold(n, self.cv, self.random_state)
            sse = 0.0
            for tr, va in folds.split(D):
                from sklearn.mixture import GaussianMixture

                g = GaussianMixture(min(gm.n_components, len(tr)), covariance_type="full", reg_covar=reg,
                                    n_init=int(self.n_init), init_params="k-means++", random_state=seed)
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore", ConvergenceWarning)
                    g.fit(D[tr])
                sse += float(np.sum((self._condition(g, Z[va]) - Ys[va]) ** 2))
            if best is None or sse < best[0] * (1 - 1e-12):
                best = (sse, reg, gm, bics)
        _, reg, gm, bics = best
        self.reg_covar_ = reg
        self.n_components_ = int(gm.n_components)
        self.weights_ = np.asarray(gm.weights_, dtype=np.float64)
        self.means_ = np.asarray(gm.means_, dtype=np.float64)
        self.covariances_ = np.asarray(gm.covariances_, dtype=np.float64)
        self.bic_ = np.asarray(bics)
        self.y_mean_ = mu
        self.y_std_ = sd
        self._build()

    def _build(self) -> None:
        from gmr import GMM

        # gmr's GMM takes a RandomState for sampling only; predict draws nothing
        self._gmm = GMM(self.n_components_, priors=self.weights_, means=self.means_, covariances=self.covariances_,
                        random_state=0)
        self._in_idx = np.arange(int(self.n_features_in_))

    def _predict_z(self, Z: np.ndarray) -> np.ndarray:
        out = self._gmm.predict(self._in_idx, Z)  # (n, m) standardised
        return out * self.y_std_ + self.y_mean_

    def _state(self) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
        return {"n_components_": int(self.n_components_), "reg_covar_": float(self.reg_covar_)}, {
            "weights": self.weights_, "means": self.means_, "covariances": self.covariances_, "bic": self.bic_,
            "y_mean": self.y_mean_, "y_std": self.y_std_}

    def _restore(self, meta: dict[str, Any], arrays: dict[str, np.ndarray]) -> None:
        m, F = self.n_outputs_, int(self.n_features_in_)
        c = _fields.field_int(meta, "n_components_", 1)
        if not _is_positive_number(meta["reg_covar_"]):
            raise ValueError(f"field 'reg_covar_' must be a number > 0, got {meta['reg_covar_']!r}")
        self.reg_covar_ = float(meta["reg_covar_"])
        D = F + m
        w = _fields.field_array(arrays, "weights", (c,), positive=True)
        if abs(float(w.sum()) - 1.0) > 1e-6:
            raise ValueError(f"weights sum to {float(w.sum())!r}, not 1")
        regs = _positive_seq(self.reg_covars, "reg_covars")
        if self.reg_covar_ not in regs.tolist():
            raise ValueError(f"field 'reg_covar_' is {self.reg_covar_!r}, not one of params.reg_covars {regs.tolist()}")
        # fit standardises the rows: means far beyond the query clip (_z) made every
        # component's density underflow and the prediction 0/0 (NaN)
        means = _fields.field_array(arrays, "means", (c, D))
        if not np.all(np.abs(means) <= _Z_CLIP):
            raise ValueError(f"array 'means' holds values beyond {_Z_CLIP:g} standard deviations, which fit cannot write")
        cov = _fields.field_array(arrays, "covariances", (c, D, D))
        if not np.allclose(cov, np.swapaxes(cov, 1, 2), rtol=1e-10, atol=1e-12):
            raise ValueError("covariances are not symmetric")
        try:
            np.linalg.cholesky(cov)
        except np.linalg.LinAlgError:
            raise ValueError("covariances are not positive definite") from None
        # fit adds reg_covar_ to every diagonal, so no variance is below it (NaN predictions
        # followed from covariances scaled down to 1e-300)
        if np.min(np.linalg.eigvalsh(cov)) < 0.5 * self.reg_covar_:
            raise ValueError(f"array 'covariances' has a variance below reg_covar_ = {self.reg_covar_:g}, "
                             "which fit adds to every diagonal")
        bic = np.asarray(arrays["bic"], dtype=np.float64)
        if bic.ndim != 1 or bic.size < 1:
            raise ValueError(f"bic has shape {bic.shape}, expected (n_tried,)")
        self.n_components_ = c
        self.weights_, self.means_, self.covariances_, self.bic_ = w, means, cov, bic
        self.y_mean_ = _fields.field_array(arrays, "y_mean", (m,))
        self.y_std_ = _fields.field_array(arrays, "y_std", (m,), positive=True)
        self._build()
