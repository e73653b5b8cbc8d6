"""Gaussian kernel estimation of the task->meta map (the paper's Eq. 3, 4 and 9).

Each output ``j`` (a meta parameter) is a normalised weighted sum of tensor-product Gaussian
kernels over the inputs that feed it (paper, Sec. 3.2.1)::

    gamma_j(x) = sum(Theta_j * Gamma_j(x)) / sum(Gamma_j(x))                       (Eq. 3)
    Gamma_j(x)[i_1, ..., i_d] = prod_a exp(-(x_a - c_{i_a})^2 / (2 sigma_{j,a}^2))   (Eq. 4)

with ``k_j`` kernels per axis whose means span the training range uniformly (``k_j^d``
kernels in all, Sec. 4.4.2). The weights ``Theta_j`` enter linearly, so they are the
(ridge-regularised) least-squares solution: analytic, so ordered (full factorial) data are fine
(Sec. 4.4). The standard deviations are chosen per axis by the least squared error on a
held-out validation split (the paper's choice, its ref. 41).

Two facts keep the implementation cheap and exact:

* The normaliser of Eq. 3 factorises: ``sum(Gamma) = prod_a sum_i psi_a,i``, so the normalised
  design row is the Kronecker product of the per-axis *normalised* kernel vectors. Each
  per-axis vector is normalised with a log-sum-exp shift, so narrow kernels far from a query
  never underflow to 0/0.
* For the dual (``k^d > n``) form, ``A A^T`` of a row-wise Kronecker product is the
  element-wise product of the per-axis Gram matrices, so many kernels cost ``n^2 d k``, not
  ``n^2 k^d``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from numbers import Integral, Real
from typing import Any, Sequence

import numpy as np
from sklearn.base import BaseEstimator, RegressorMixin
from sklearn.utils import check_random_state
from sklearn.utils.validation import check_is_fitted, validate_data
from threadpoolctl import threadpool_limits

from .._json import to_jsonable
from ..errors import ValidationError
from ._base import MapEstimatorMixin

__all__ = ["KernelEstimator", "DEFAULT_SIGMA_GRID"]

#: Candidate standard deviations, as multiples of the kernel spacing (a log grid, ratio ~sqrt 2;
#: why it starts at 0.7: see ``KernelEstimator``, parameter ``sigma_grid``).
DEFAULT_SIGMA_GRID: tuple[float, ...] = (0.7, 1.0, 1.4, 2.0, 2.8, 4.0)

# Beyond this many kernels for one output the tensor of weights alone is tens of MB:
# refuse rather than swap (the kernel grid grows as k^d; the paper's maps use 27 and 64).
_MAX_KERNELS = 2**21
# Rows per block when a (rows x kernels) design is built; bounds memory, not a loop per sample.
_BLOCK_ELEMENTS = 2**20


# --------------------------------------------------------------------------------------
# numerical core (module functions so the search and the final fit share them)
# --------------------------------------------------------------------------------------
def _axis_weights(u: np.ndarray, centers: np.ndarray, sigma: float) -> np.ndarray:
    """Per-axis Gaussian kernels normalised over the axis: (n,) -> (n, k).

    The log-sum-exp shift makes the normalisation exact even when every kernel underflows.
    """
    e = (u[:, None] - centers[None, :]) / sigma  # (n, k)
    e = -0.5 * e * e
    e -= e.max(axis=1, keepdims=True)
    w = np.exp(e)
    w /= w.sum(axis=1, keepdims=True)
    return w


def _row_kron(mats: Sequence[np.ndarray]) -> np.ndarray:
    """Row-wise Kronecker product of (n, k) matrices -> (n, k^d), first axis slowest."""
    out = mats[0]
    for m in mats[1:]:
        out = (out[:, :, None] * m[:, None, :]).reshape(out.shape[0], -1)
    return out


def _blocks(n: int, width: int) -> list[slice]:
    step = max(1, _BLOCK_ELEMENTS // max(1, width))
    return [slice(i, min(n, i + step)) for i in range(0, n, step)]


def _solve_psd(G: np.ndarray, B: np.ndarray) -> np.ndarray:
    """Solve G X = B for symmetric PSD ``G``; least squares (minimum norm) if G is singular.

    numpy's LAPACK only, on purpose: numpy and scipy wheels each bundle their own OpenBLAS,
    and alternating between the two in a loop made every call 5-20x slower here (the idle
    threads of one pool spin while the other works).
    """
    try:
        return np.linalg.solve(G, B)
    except np.linalg.LinAlgError:
        return np.linalg.lstsq(G, B, rcond=None)[0]


def _fit_primal(W: Sequence[np.ndarray], Y: np.ndarray, ridge: float) -> np.ndarray:
    """Theta minimising (1/n)||A Theta - Y||^2 + ridge ||Theta||^2 through the K x K normal
    equations, A = row_kron(W) built in row blocks. Returns (K, m)."""
    n = W[0].shape[0]
    K = math.prod(w.shape[1] for w in W)
    if ridge == 0.0:
        # plain least squares: lstsq on A itself (better conditioned than A^T A)
        return np.linalg.lstsq(_row_kron(W), Y, rcond=None)[0]
    G = np.zeros((K, K))
    B = np.zeros((K, Y.shape[1]))
    for sl in _blocks(n, K):
        A = _row_kron([w[sl] for w in W])  # (rows, K)
        G += A.T @ A
        B += A.T @ Y[sl]
    G.flat[:: K + 1] += n * ridge
    return _solve_psd(G, B)


def _gram(Wa: Sequence[np.ndarray], Wb: Sequence[np.ndarray]) -> np.ndarray:
    """A_a A_b^T for row-Kronecker designs: the element-wise product of per-axis Grams."""
    out = Wa[0] @ Wb[0].T
    for a, b in zip(Wa[1:], Wb[1:]):
        out *= a @ b.T
    return out


def _fit_dual(W: Sequence[np.ndarray], Y: np.ndarray, ridge: float) -> np.ndarray:
    """Dual coefficients alpha with Theta = A^T alpha for the same objective as _fit_primal
    (push-through identity); ridge = 0 gives the minimum-norm interpolant. Returns (n, m)."""
    n = W[0].shape[0]
    G = _gram(W, W)
    G.flat[:: n + 1] += n * ridge
    return _solve_psd(G, Y)


def _theta_from_dual(W: Sequence[np.ndarray], alpha: np.ndarray) -> np.ndarray:
    """Theta = A^T alpha without holding all of A: (K, m)."""
    n = W[0].shape[0]
    K = math.prod(w.shape[1] for w in W)
    theta = np.zeros((K, alpha.shape[1]))
    for sl in _blocks(n, K):
        theta += _row_kron([w[sl] for w in W]).T @ alpha[sl]
    return theta


def _predict_design(W: Sequence[np.ndarray], theta: np.ndarray) -> np.ndarray:
    """A Theta with A = row_kron(W) built in blocks: (n, m)."""
    n = W[0].shape[0]
    K = theta.shape[0]
    out = np.empty((n, theta.shape[1]))
    for sl in _blocks(n, K):
        out[sl] = _row_kron([w[sl] for w in W]) @ theta
    return out


def json_safe_params(est: BaseEstimator) -> dict[str, Any]:
    """``est.get_params(deep=False)`` made JSON-serialisable (used by every map's save)."""
    return to_jsonable(est.get_params(deep=False), strict=True)


@dataclass(frozen=True)
class _Group:
    """Outputs that share input columns and kernel count: predicted in one batch."""

    cols: np.ndarray  # (d,) input columns
    out_idx: np.ndarray  # (m_g,) output columns
    k: int
    inv_sigma: np.ndarray  # (m_g, d, 1) 1 / sigma in unit-scaled inputs
    centers: np.ndarray  # (k,) unit-scaled
    theta: np.ndarray  # (m_g, k^(d-1), k)


# --------------------------------------------------------------------------------------
class KernelEstimator(MapEstimatorMixin, RegressorMixin, BaseEstimator):
    r"""Gaussian kernel estimation of a multi-output map (Cohen et al. 2021, Eq. 3, 4, 9).

    For output :math:`j`, fed by the :math:`d_j` inputs ``input_groups[j]``,

    .. math::

        \gamma_j(x) = \frac{\Theta_j \cdot \Gamma_j(x)}{\sum_{i_1..i_{d_j}} \Gamma_j(x)},
        \qquad
        \Gamma_j(x)_{i_1..i_{d_j}} = \prod_{a=1}^{d_j}
            \exp\!\Big(-\frac{(x_a - c_{i_a})^2}{2\,\sigma_{j,a}^2}\Big).

    The paper's Eq. 4 prints the exponent as :math:`-(x - c)/(2\sigma^2)` (the square of the
    difference is missing); that is not a Gaussian and grows without bound, so the square is
    implemented here, as the text's "Gaussian kernels" and "standard deviations" require.

    Inputs are scaled to [0, 1] per axis with the training range; ``k`` kernel means per
    axis are ``linspace(0, 1, k)`` (spacing ``h = 1/(k-1)``; ``k = 1``: one kernel at 0.5,
    ``h = 1``). ``Theta_j`` minimises ``(1/n) ||A_j Theta_j - y_j||^2 + ridge ||Theta_j||^2``
    where the rows of ``A_j`` are the normalised kernel tensors of the training inputs; it is
    solved in closed form: the ``K x K`` normal equations when ``K = k^d <= n``, else the
    ``n x n`` dual system (same solution; ``ridge = 0`` gives ordinary / minimum-norm least
    squares).

    Standard deviations (``sigma="validate"``, the paper's choice): a seeded random
    ``validation_fraction`` of the rows is held out; for each output, the per-axis sigmas are
    chosen by coordinate descent over ``sigma_grid`` (multiples of ``h``): start every axis at
    the grid value nearest ``1 h``, then for each axis in turn try every grid value with the
    other axes fixed and keep the one with the least validation mean squared error (a change
    needs a strict improvement), for at most ``max_sweeps`` sweeps or until a sweep changes
    nothing. Each trial refits Theta in closed form on the training part. Trials are cached
    and shared by outputs with the same inputs and ``k`` (all outputs get their validation
    error from one multi-right-hand-side solve). Theta is then refitted on *all* rows with
    the chosen sigmas.

    Parameters
    ----------
    n_kernels : int or sequence of int, default=3
        Kernels per input axis ``k`` (``k^d`` in all per output); one int for every output or
        one per output. The paper uses 3 (ballistic) and 4 (attenuated).
    input_groups : None or sequence of sequences of int, default=None
        Which input columns feed each output (the paper's regression equations, Sec. 5.2).
        ``None``: every input feeds every output. Else one non-empty list of distinct column
        indices per output, e.g. ``[[0, 2], [1, 2]]``.
    sigma : "validate", float or array-like of shape (n_features_in_,), default="validate"
        ``"validate"``: search as above. A number (all axes) or one number per input column:
        fixed standard deviations, as multiples of the kernel spacing ``h`` of the axis.
    sigma_grid : sequence of float, default=DEFAULT_SIGMA_GRID
        Candidate sigmas for the search, as multiples of ``h``; the default is
        ``(0.7, 1, 1.4, 2, 2.8, 4)``. It starts at 0.7 h on purpose: narrower normalised
        kernels turn the map into nearest-centre steps, and on full-factorial data the
        validation rows lie on the same lattice as the training rows, where such steps
        happen to be exact, so the split cannot see the error between lattice points
        (measured, 125 factorial rows, k = 3: sigma = 0.25 h won the validation with a 5x
        lower MSE and had a ~50x higher MAE on random test points). Pass a wider grid for
        random (non-lattice) data if wanted.
    validation_fraction : float in (0, 1), default=0.2
        Fraction of the rows held out for the sigma search (at least one row).
    max_sweeps : int, default=3
        Maximum coordinate-descent sweeps over the axes.
    ridge : float >= 0, default=1e-8
        Ridge penalty on Theta, relative to the mean squared error (see above). The small
        default only guards against singular systems (empty kernels, ``k^d > n``).
    random_state : int, RandomState or None, default=0
        Seed of the validation split (an int is needed for ``save``).

    Attributes
    ----------
    n_features_in_ : int
    feature_names_in_ : ndarray of str
        Only when ``X`` had string column names.
    n_outputs_ : int
    input_groups_ : list of list of int
        The input columns of each output.
    n_kernels_ : list of int
        ``k`` of each output.
    centers_ : list of ndarray of shape (d_j, k_j)
        Kernel means per output and axis, in input units.
    sigmas_ : list of ndarray of shape (d_j,)
        Standard deviations per output and axis, in input units.
    sigma_factors_ : list of ndarray of shape (d_j,)
        The same as multiples of the kernel spacing.
    theta_ : list of ndarray of shape (k_j,) * d_j
        Weight tensors ``Theta_j``, axis ``a`` along ``input_groups_[j][a]``.
    validation_mse_ : ndarray of shape (n_outputs_,)
        Least validation MSE per output found by the search (NaN for fixed sigma).
    input_min_, input_max_ : ndarray of shape (n_features_in_,)
        Training range (the support reported by :meth:`in_support`).

    Notes
    -----
    Outside the training range the prediction stays bounded: Eq. 3 is a convex combination
    of the Theta, so the map saturates at the edge kernels instead of extrapolating. Use
    :meth:`in_support` / :meth:`predict_with_flags` to refuse such queries.
    """

    _format_version = 1

    def __init__(
        self,
        n_kernels: int | Sequence[int] = 3,
        input_groups: Sequence[Sequence[int]] | None = None,
        sigma: str | float | Sequence[float] = "validate",
        sigma_grid: Sequence[float] = DEFAULT_SIGMA_GRID,
        validation_fraction: float = 0.2,
        max_sweeps: int = 3,
        ridge: float = 1e-8,
        random_state: int | np.random.RandomState | None = 0,
    ) -> None:
        self.n_kernels = n_kernels
        self.input_groups = input_groups
        self.sigma = sigma
        self.sigma_grid = sigma_grid
        self.validation_fraction = validation_fraction
        self.max_sweeps = max_sweeps
        self.ridge = ridge
        self.random_state = random_state

    def __sklearn_tags__(self):  # noqa: D105
        tags = super().__sklearn_tags__()
        tags.target_tags.multi_output = True
        tags.target_tags.single_output = True
        return tags

    # -- hyper-parameter checks (in fit, never in __init__: scikit-learn convention) --------
    def _checked_groups(self, n_features: int, n_outputs: int) -> list[list[int]]:
        if self.input_groups is None:
            return [list(range(n_features)) for _ in range(n_outputs)]
        groups = self.input_groups
        if isinstance(groups, (str, bytes)) or not hasattr(groups, "__len__"):
            raise ValidationError(f"input_groups must be None or a list of lists of column indices, got {groups!r}")
        if len(groups) != n_outputs:
            raise ValidationError(f"input_groups must have one entry per output ({n_outputs}), got {len(groups)}")
        out: list[list[int]] = []
        for j, g in enumerate(groups):
            if isinstance(g, (str, bytes)) or not hasattr(g, "__len__") or len(g) == 0:
                raise ValidationError(f"input_groups[{j}] must be a non-empty list of column indices, got {g!r}")
            cols: list[int] = []
            for c in g:
                if isinstance(c, bool) or not isinstance(c, Integral):
                    raise ValidationError(f"input_groups[{j}] holds {c!r}; column indices must be integers")
                if not 0 <= int(c) < n_features:
                    raise ValidationError(
                        f"input_groups[{j}] holds column {int(c)}, but X has {n_features} column(s) (0..{n_features - 1})"
                    )
                cols.append(int(c))
            if len(set(cols)) != len(cols):
                raise ValidationError(f"input_groups[{j}] repeats a column: {cols}")
            out.append(cols)
        return out

    def _checked_kernels(self, n_outputs: int) -> list[int]:
        def one(v: Any, name: str) -> int:
            if isinstance(v, bool) or not isinstance(v, Integral) or int(v) < 1:
                raise ValidationError(f"{name} must be an integer >= 1, got {v!r}")
            return int(v)

        if isinstance(self.n_kernels, (Integral, bool)) or not hasattr(self.n_kernels, "__len__"):
            return [one(self.n_kernels, "n_kernels")] * n_outputs
        if len(self.n_kernels) != n_outputs:
            raise ValidationError(f"n_kernels must be an int or have one entry per output ({n_outputs}), got {len(self.n_kernels)}")
        return [one(v, f"n_kernels[{j}]") for j, v in enumerate(self.n_kernels)]

    def _checked_sigma(self, n_features: int) -> np.ndarray | None:
        """None for the search, else fixed sigma factors per input column."""
        s = self.sigma
        if isinstance(s, str):
            if s != "validate":
                raise ValidationError(f"sigma must be 'validate', a number or one number per input; got {s!r}")
            return None
        try:
            arr = np.asarray(s, dtype=np.float64)
        except (TypeError, ValueError):
            raise ValidationError(f"sigma must be 'validate', a number or one number per input; got {s!r}") from None
        if arr.ndim == 0:
            arr = np.full(n_features, float(arr))
        if arr.shape != (n_features,):
            raise ValidationError(f"sigma must be a number or have one entry per input ({n_features}), got shape {arr.shape}")
        if not np.all(np.isfinite(arr) & (arr > 0)):
            raise ValidationError(f"sigma must be finite and > 0, got {s!r}")
        return arr

    def _checked_search_params(self) -> tuple[np.ndarray, float, int]:
        try:
            grid = np.asarray(self.sigma_grid, dtype=np.float64)
        except (TypeError, ValueError):
            raise ValidationError(f"sigma_grid must be a list of positive numbers, got {self.sigma_grid!r}") from None
        if grid.ndim != 1 or grid.size == 0 or not np.all(np.isfinite(grid) & (grid > 0)):
            raise ValidationError(f"sigma_grid must be a non-empty list of finite numbers > 0, got {self.sigma_grid!r}")
        f = self.validation_fraction
        if isinstance(f, bool) or not isinstance(f, Real) or not 0.0 < float(f) < 1.0:
            raise ValidationError(f"validation_fraction must be a number in (0, 1), got {f!r}")
        s = self.max_sweeps
        if isinstance(s, bool) or not isinstance(s, Integral) or int(s) < 1:
            raise ValidationError(f"max_sweeps must be an integer >= 1, got {s!r}")
        return grid, float(f), int(s)

    def _checked_ridge(self) -> float:
        r = self.ridge
        if isinstance(r, bool) or not isinstance(r, Real) or not np.isfinite(r) or r < 0:
            raise ValidationError(f"ridge must be a finite number >= 0, got {r!r}")
        return float(r)

    # -- fit --------------------------------------------------------------------------------
    def fit(self, X: Any, y: Any) -> "KernelEstimator":
        """Fit the kernel map.

        Parameters
        ----------
        X : array-like of shape (n_samples, n_features)
            Task (and other meta) parameters, e.g. columns ``[r, alpha, h]``.
        y : array-like of shape (n_samples,) or (n_samples, n_outputs)
            Meta parameters, e.g. ``[R, beta]``.

        Returns
        -------
        self
        """
        X, y = validate_data(self, X, y, multi_output=True, y_numeric=True, ensure_min_samples=2, dtype=np.float64)
        y = np.asarray(y, dtype=np.float64)
        self.y_1d_ = y.ndim == 1
        Y = y.reshape(len(y), -1)  # (n, m)
        n, n_features = X.shape
        m = Y.shape[1]
        groups = self._checked_groups(n_features, m)
        ks = self._checked_kernels(m)
        fixed = self._checked_sigma(n_features)
        ridge = self._checked_ridge()
        grid, frac, sweeps = self._checked_search_params()
        for j, (g, k) in enumerate(zip(groups, ks)):
            if k ** len(g) > _MAX_KERNELS:
                raise ValidationError(
                    f"output {j}: n_kernels**len(group) = {k}**{len(g)} kernels exceeds {_MAX_KERNELS}; "
                    "use fewer kernels or smaller input_groups"
                )

        self._record_support(X)
        U = self._unit(X)  # (n, F) in [0, 1]
        spacing = [1.0 / (k - 1) if k > 1 else 1.0 for k in ks]

        # The systems are small (K or n up to ~10^3) and solved many times: one BLAS thread
        # is as fast, and on a loaded 2-core machine a spinning thread pool made each
        # 160 x 160 solve ~100x slower.
        with threadpool_limits(limits=1, user_api="blas"):
            if fixed is None:
                factors, val_mse = self._search_sigmas(U, Y, groups, ks, spacing, grid, frac, sweeps, ridge)
            else:
                factors = [fixed[g].copy() for g in groups]
                val_mse = np.full(m, np.nan)

            thetas: list[np.ndarray] = []
            for j in range(m):
                c = _unit_centers(ks[j])
                W = [_axis_weights(U[:, a], c, f * spacing[j]) for a, f in zip(groups[j], factors[j])]
                thetas.append(_solve(W, Y[:, [j]], ridge)[:, 0].reshape((ks[j],) * len(groups[j])))

        self.n_outputs_ = m
        self.input_groups_ = groups
        self.n_kernels_ = ks
        self.sigma_factors_ = factors
        self.theta_ = thetas
        self.validation_mse_ = val_mse
        self._finish()
        return self

    def _unit(self, X: np.ndarray) -> np.ndarray:
        span = self.input_max_ - self.input_min_
        return (X - self.input_min_) / np.where(span > 0, span, 1.0)

    def _search_sigmas(
        self,
        U: np.ndarray,
        Y: np.ndarray,
        groups: list[list[int]],
        ks: list[int],
        spacing: list[float],
        grid: np.ndarray,
        frac: float,
        sweeps: int,
        ridge: float,
    ) -> tuple[list[np.ndarray], np.ndarray]:
        n = len(U)
        n_val = min(n - 1, max(1, int(round(frac * n))))
        perm = check_random_state(self.random_state).permutation(n)
        val, tr = perm[:n_val], perm[n_val:]
        m = Y.shape[1]
        factors: list[np.ndarray] = [np.empty(0)] * m
        val_mse = np.full(m, np.nan)
        start = int(np.argmin(np.abs(np.log(grid))))  # grid value nearest 1 h

        # outputs with the same inputs and k share every trial
        shared: dict[tuple[tuple[int, ...], int], list[int]] = {}
        for j in range(m):
            shared.setdefault((tuple(groups[j]), ks[j]), []).append(j)

        for (cols, k), outs in shared.items():
            d = len(cols)
            c = _unit_centers(k)
            h = spacing[outs[0]]
            # per-axis, per-candidate normalised kernels, computed once: the tensor product is
            # formed per trial from these (n x k) pieces
            Wt = [[_axis_weights(U[tr, a], c, g * h) for g in grid] for a in cols]
            Wv = [[_axis_weights(U[val, a], c, g * h) for g in grid] for a in cols]
            Yt, Yv = Y[tr][:, outs], Y[val][:, outs]
            dual = k**d > len(tr)
            cache: dict[tuple[int, ...], np.ndarray] = {}

            def trial(idx: tuple[int, ...]) -> np.ndarray:
                hit = cache.get(idx)
                if hit is None:
                    wt = [Wt[a][i] for a, i in enumerate(idx)]
                    wv = [Wv[a][i] for a, i in enumerate(idx)]
                    if dual:
                        pred = _gram(wv, wt) @ _fit_dual(wt, Yt, ridge)
                    else:
                        pred = _predict_design(wv, _fit_primal(wt, Yt, ridge))
                    hit = cache[idx] = np.mean((pred - Yv) ** 2, axis=0)  # (len(outs),)
                return hit

            for pos, j in enumerate(outs):
                cur = [start] * d
                best = trial(tuple(cur))[pos]
                for _ in range(sweeps):
                    changed = False
                    for a in range(d):
                        for gi in range(len(grid)):
                            if gi == cur[a]:
                                continue
                            cand = cur.copy()
                            cand[a] = gi
                            e = trial(tuple(cand))[pos]
                            if e < best * (1.0 - 1e-9):
                                best, cur, changed = e, cand, True
                    if not changed:
                        break
                factors[j] = grid[cur].copy()
                val_mse[j] = best
        return factors, val_mse

    # -- derived state: everything predict needs, precomputed -------------------------------
    def _finish(self) -> None:
        span = self.input_max_ - self.input_min_
        span = np.where(span > 0, span, 1.0)
        self._lo = np.asarray(self.input_min_, dtype=np.float64)
        self._inv_span = 1.0 / span
        self.centers_ = []
        self.sigmas_ = []
        batches: dict[tuple[tuple[int, ...], int], list[int]] = {}
        for j in range(self.n_outputs_):
            k, cols = self.n_kernels_[j], self.input_groups_[j]
            h = 1.0 / (k - 1) if k > 1 else 1.0
            c = _unit_centers(k)
            self.centers_.append(self.input_min_[cols][:, None] + c[None, :] * span[cols][:, None])
            self.sigmas_.append(self.sigma_factors_[j] * h * span[cols])
            batches.setdefault((tuple(cols), k), []).append(j)
        plan = []
        for (cols, k), outs in batches.items():
            h = 1.0 / (k - 1) if k > 1 else 1.0
            d = len(cols)
            inv_sigma = np.stack([1.0 / (self.sigma_factors_[j] * h) for j in outs])[:, :, None]  # (m_g, d, 1)
            theta = np.stack([self.theta_[j].reshape(-1) for j in outs]).reshape(len(outs), k ** (d - 1), k)
            plan.append(_Group(np.asarray(cols, dtype=np.intp), np.asarray(outs, dtype=np.intp), k, inv_sigma, _unit_centers(k), theta))
        self._plan = plan

    def _predict_unit(self, U: np.ndarray) -> np.ndarray:
        """Eq. 3 for unit-scaled rows: (n, F) -> (n, n_outputs_)."""
        n = U.shape[0]
        out = np.empty((n, self.n_outputs_))
        for g in self._plan:
            m_g, P, k = g.theta.shape
            d = len(g.cols)
            step = max(1, _BLOCK_ELEMENTS // (m_g * P))
            for s in range(0, n, step):
                u = U[s : s + step, g.cols]  # (b, d)
                b = u.shape[0]
                e = (u[:, None, :, None] - g.centers) * g.inv_sigma  # (b, m_g, d, k)
                e = -0.5 * e * e
                e -= e.max(axis=-1, keepdims=True)
                w = np.exp(e)
                w /= w.sum(axis=-1, keepdims=True)
                # contract Theta with the per-axis vectors, last axis first:
                # (1|b, m_g, k^a, k) @ (b, m_g, k, 1) -> (b, m_g, k^a, 1)
                r = np.matmul(g.theta[None], w[:, :, d - 1, :, None])
                for a in range(d - 2, -1, -1):
                    r = np.matmul(r.reshape(b, m_g, -1, k), w[:, :, a, :, None])
                out[s : s + step, g.out_idx] = r.reshape(b, m_g)
        return out

    # -- predict ---------------------------------------------------------------------------
    def predict(self, X: Any) -> np.ndarray:
        """Evaluate Eq. 3 at the query rows.

        Parameters
        ----------
        X : array-like of shape (n_samples, n_features_in_)

        Returns
        -------
        ndarray of shape (n_samples,) if ``y`` was 1-D at fit, else (n_samples, n_outputs_)
        """
        check_is_fitted(self, "theta_")
        X = validate_data(self, X, reset=False, dtype=np.float64)
        out = self._predict_unit((X - self._lo) * self._inv_span)
        return out[:, 0] if self.y_1d_ else out

    def predict_one(self, x: Any) -> np.ndarray:
        """Lean single-query prediction for run-time use (no pandas / feature-name checks).

        Parameters
        ----------
        x : array-like of shape (n_features_in_,)

        Returns
        -------
        ndarray of shape (n_outputs_,)
        """
        try:
            plan = self._plan
        except AttributeError:
            check_is_fitted(self, "theta_")
            raise
        x = np.asarray(x, dtype=np.float64)
        if x.shape != self._lo.shape:
            raise ValidationError(f"x must have shape ({self._lo.shape[0]},), got {x.shape}")
        if not np.isfinite(x).all():
            raise ValidationError("x contains NaN or infinite value(s)")
        u = (x - self._lo) * self._inv_span
        if len(plan) == 1:  # the common case: no scatter into the output vector needed
            g = plan[0]
            return self._one_group(u, g)
        out = np.empty(self.n_outputs_)
        for g in plan:
            out[g.out_idx] = self._one_group(u, g)
        return out

    @staticmethod
    def _one_group(u: np.ndarray, g: _Group) -> np.ndarray:
        e = (u[g.cols][None, :, None] - g.centers) * g.inv_sigma  # (m_g, d, k)
        e = -0.5 * e * e
        e -= e.max(axis=-1, keepdims=True)
        w = np.exp(e)
        w /= w.sum(axis=-1, keepdims=True)
        m_g, _, k = g.theta.shape
        r = np.matmul(g.theta, w[:, -1, :, None])  # (m_g, k^(d-1), 1)
        for a in range(w.shape[1] - 2, -1, -1):
            r = np.matmul(r.reshape(m_g, -1, k), w[:, a, :, None])
        return r.reshape(m_g)

    # -- persistence -------------------------------------------------------------------------
    def _get_state(self) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
        meta = {
            # overrides the base's raw get_params: tuples/arrays must become JSON lists
            "params": json_safe_params(self),
            "n_outputs": int(self.n_outputs_),
            "y_1d": bool(self.y_1d_),
            "input_groups": [list(map(int, g)) for g in self.input_groups_],
            "n_kernels": [int(k) for k in self.n_kernels_],
            "feature_names_in": [str(s) for s in self.feature_names_in_] if hasattr(self, "feature_names_in_") else None,
        }
        arrays: dict[str, np.ndarray] = {"validation_mse": np.asarray(self.validation_mse_, dtype=np.float64)}
        for j in range(self.n_outputs_):
            arrays[f"theta_{j}"] = np.asarray(self.theta_[j], dtype=np.float64).reshape(-1)
            arrays[f"sigma_factor_{j}"] = np.asarray(self.sigma_factors_[j], dtype=np.float64)
        return meta, arrays

    def _set_state(self, meta: dict[str, Any], arrays: dict[str, np.ndarray]) -> None:
        m = int(meta["n_outputs"])
        groups = [[int(c) for c in g] for g in meta["input_groups"]]
        ks = [int(k) for k in meta["n_kernels"]]
        if len(groups) != m or len(ks) != m:
            raise ValueError("input_groups / n_kernels do not match n_outputs")
        F = int(self.n_features_in_)
        if self.input_min_.shape != (F,) or self.input_max_.shape != (F,):
            raise ValueError("input range does not match n_features_in")
        thetas, factors = [], []
        for j in range(m):
            d = len(groups[j])
            if d == 0 or any(not 0 <= c < F for c in groups[j]) or ks[j] < 1:
                raise ValueError(f"output {j}: bad group {groups[j]} or n_kernels {ks[j]}")
            th = np.asarray(arrays[f"theta_{j}"], dtype=np.float64)
            fa = np.asarray(arrays[f"sigma_factor_{j}"], dtype=np.float64)
            if th.shape != (ks[j] ** d,) or fa.shape != (d,) or not np.all(fa > 0):
                raise ValueError(f"output {j}: theta/sigma arrays have the wrong shape or sign")
            thetas.append(th.reshape((ks[j],) * d))
            factors.append(fa)
        vm = np.asarray(arrays["validation_mse"], dtype=np.float64)
        if vm.shape != (m,):
            raise ValueError("validation_mse has the wrong shape")
        names = meta.get("feature_names_in")
        if names is not None:
            if len(names) != F:
                raise ValueError("feature_names_in does not match n_features_in")
            self.feature_names_in_ = np.asarray(names, dtype=object)
        self.n_outputs_ = m
        self.y_1d_ = bool(meta["y_1d"])
        self.input_groups_ = groups
        self.n_kernels_ = ks
        self.sigma_factors_ = factors
        self.theta_ = thetas
        self.validation_mse_ = vm
        self._finish()


def _unit_centers(k: int) -> np.ndarray:
    return np.linspace(0.0, 1.0, k) if k > 1 else np.array([0.5])


def _solve(W: Sequence[np.ndarray], Y: np.ndarray, ridge: float) -> np.ndarray:
    """Theta (K, m) by the primal or the dual system, whichever is smaller."""
    K = math.prod(w.shape[1] for w in W)
    if K <= W[0].shape[0]:
        return _fit_primal(W, Y, ridge)
    return _theta_from_dual(W, _fit_dual(W, Y, ridge))
