"""Gaussian kernel estimation of the task->meta map (the paper's Eq. 3, 4 and 9).

Each output ``j`` (a meta parameter) is a normalised weighted sum of tensor-product Gaussian
kernels over the inputs that feed it (paper, Sec. 3.2.1)::

    gamma_j(x) = sum(Theta_j * Gamma_j(x)) / sum(Gamma_j(x))                       (Eq. 3)
    Gamma_j(x)[i_1, ..., i_d] = prod_a exp(-(x_a - c_{i_a})^2 / (2 sigma_{j,a}^2))   (Eq. 4)

with ``k_j`` kernels per axis whose means span the training range uniformly (``k_j^d``
kernels in all, Sec. 4.4.2). The weights ``Theta_j`` enter linearly, so they are the
(ridge-regularised) least-squares solution: analytic, so ordered (full factorial) data are fine
(Sec. 4.4). The standard deviations are chosen per axis by k-fold cross-validation on the
training rows (or, as the paper does, its ref. 41, on one held-out split); on request the
same score also chooses each output's input group (never worse than Eq. 9's on the score),
the kernel count, and a Box-Cox warp of positive input axes (kernels dense where the map is
steep). See :class:`KernelEstimator`.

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
import operator
from dataclasses import dataclass
from numbers import Integral, Real
from typing import Any, Sequence

import numpy as np
from sklearn.base import BaseEstimator, RegressorMixin
from sklearn.model_selection import KFold
from sklearn.utils import check_random_state
from sklearn.utils.validation import check_is_fitted, validate_data
from threadpoolctl import threadpool_limits

from .._json import to_jsonable
from .._validation import as_float_array, check_columns_vary, refuse_casts
from ..errors import ValidationError
from . import _fields
from ._base import MapEstimatorMixin

__all__ = ["KernelEstimator", "DEFAULT_SIGMA_GRID", "DEFAULT_MAP_PARAMS"]

#: Candidate standard deviations, as multiples of the kernel spacing (a log grid, ratio ~sqrt 2;
#: why it starts at 0.7: see ``KernelEstimator``, parameter ``sigma_grid``).
DEFAULT_SIGMA_GRID: tuple[float, ...] = (0.5, 0.7, 1.0, 1.4, 2.0, 2.8, 4.0)

#: Hyper-parameters of the default map of ``dmpmanifold fit --method kernel``: input groups
#: (Eq. 9, one input fewer, and any ``group_candidates``), sigmas and input warps chosen by
#: 5-fold cross-validated MAE on the training rows (class docstring), 3 kernels per axis.
#: (``n_kernels="validate"`` was measured too: on the 125 factorial ballistic throws the
#: 5-fold score preferred 4-5 kernels for beta, which were worse between the design's levels.)
DEFAULT_MAP_PARAMS: dict[str, Any] = {"input_groups": "auto", "warp": "validate", "output_warp": "validate"}

# Sigma factors outside this range are refused: narrower is a nearest-centre step function
# (and 1/sigma^2 overflows towards 1e-154), wider is a constant.
_SIGMA_MIN, _SIGMA_MAX = 1e-3, 1e3
# Unit-scaled inputs are clipped here: beyond, every kernel but the edge one is exactly 0 for
# any allowed sigma, and the squared distances stay far below the float64 limit.
_U_CLIP = 1e100
# scoring -> exponent of the pooled validation error
_POWER = {"mae": 1, "mse": 2}

# Beyond this many kernels for one output the tensor of weights alone is tens of MB:
# refuse rather than swap (the kernel grid grows as k^d; the paper's maps use 27 and 64).
_MAX_KERNELS = 2**21
# Rows per block when a (rows x kernels) design is built; bounds memory, not a loop per sample.
_BLOCK_ELEMENTS = 2**20
# Above this many kernels per output, predict_floats hands over to the vectorised predict_one:
# scalar arithmetic pays per kernel (measured, 2 outputs of 3 inputs: 27 = 3^3, written out,
# 3x faster than predict_one; 64 = 4^3 in the general loops 1.35x slower).
_MAX_FLOAT_KERNELS = 27
# what predict_floats refuses among a query's numbers (as_float_array refuses them on the
# other paths): float(True) is 1.0, so a bool would pass its arithmetic unnoticed
_BOOL_TYPES = frozenset((bool, np.bool_))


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
    # warped (output, axis) pairs: (output position, axis position, input column, min, max,
    # power, 1 / g(t_max)), or None when every axis of every output is linear
    warp: tuple[tuple[Any, ...], ...] | None = None


# --------------------------------------------------------------------------------------
class KernelEstimator(MapEstimatorMixin, RegressorMixin, BaseEstimator):
    r"""Gaussian kernel estimation of a multi-output map (Cohen et al. 2021, Eq. 3, 4, 9).

    For output :math:`j`, fed by the :math:`d_j` inputs ``input_groups_[j]``,

    .. math::

        \gamma_j(x) = \frac{\Theta_j \cdot \Gamma_j(x)}{\sum_{i_1..i_{d_j}} \Gamma_j(x)},
        \qquad
        \Gamma_j(x)_{i_1..i_{d_j}} = \prod_{a=1}^{d_j}
            \exp\!\Big(-\frac{(u_a(x_a) - c_{i_a})^2}{2\,\sigma_{j,a}^2}\Big).

    The paper's Eq. 4 prints the exponent as :math:`-(x - c)/(2\sigma^2)` (the square of the
    difference is missing); that is not a Gaussian and grows without bound, so the square is
    implemented here, as the text's "Gaussian kernels" and "standard deviations" require.

    :math:`u_a` scales input ``a`` to [0, 1] with the training range, ``u = (x - x_min) /
    (x_max - x_min)``, optionally through a Box-Cox power warp (``warp``, below); ``k``
    kernel means per axis are ``linspace(0, 1, k)`` in ``u`` (spacing ``h = 1/(k-1)``;
    ``k = 1``: one kernel at 0.5, ``h = 1``). ``Theta_j`` minimises
    ``(1/n) ||A_j Theta_j - y_j||^2 + ridge ||Theta_j||^2`` where the rows of ``A_j`` are
    the normalised kernel tensors of the training inputs; it is solved in closed form: the
    ``K x K`` normal equations when ``K = k^d <= n``, else the ``n x n`` dual system (same
    solution; ``ridge = 0`` gives ordinary / minimum-norm least squares).

    **Warped inputs** (``warp="validate"``). Where the map is steep in one input, evenly
    spaced kernels are too coarse there and too fine elsewhere (the attenuated throw, Eq. 6:
    the release speed grows as ``1 + exp(-(R_max - R)/c_w)``, so the endpoint radius R
    saturates as a log of the landing radius r). An axis with positive training values may
    then be scaled through the Box-Cox power :math:`g_\lambda(t) = (e^{\lambda t} - 1)/\lambda`
    (:math:`\lambda = 0`: :math:`t`) of :math:`t = \ln(x / x_{\min})`,
    :math:`u = g_\lambda(t) / g_\lambda(t_{\max})`, which places the kernels evenly in
    :math:`x^\lambda` (``log`` for 0), i.e. denser where ``x`` is small for ``lambda < 1``.
    ``lambda = 1`` is the plain linear scaling. On a warped axis the input is clipped to the
    training range before warping (the map is flat outside it, as it nearly is anyway).

    **Model selection** (all by cross-validation on the training rows only, never the test
    set; ``sigma_selection="kfold"``: scikit-learn's ``KFold(n_folds, shuffle=True)`` seeded
    by ``random_state``; ``"holdout"``: one seeded random ``validation_fraction`` split, the
    paper's choice). The score of a candidate is its pooled out-of-fold mean absolute error
    of the output (``scoring="mae"``, the paper's Eq. 7 measure; every fold refits Theta in
    closed form on the other folds) or squared error (``"mse"``). MAE is the default because
    the squared score was dominated by the few held-out rows on the edge of the data
    (extrapolations the run-time adapter refuses anyway): measured on the 125 factorial
    ballistic throws, the MSE choice of the beta sigmas had a 2.5x higher test MAE
    (0.41 deg vs 0.17 deg). On an axis where the training values sit on a few repeated levels
    (a factorial design), sigmas below the level spacing are not tried (see
    ``_lattice_floor``). For each output:

    1. candidate input groups: ``input_groups=None`` is Eq. 9 only (every input); a list
       fixes them; ``"auto"`` tries Eq. 9, every group of one input fewer, and the group of
       that output in each of ``group_candidates`` (e.g. the PCA grouping of the data);
    2. candidate kernel counts: ``n_kernels`` (an int or one per output), or every value of
       ``kernel_grid`` for ``n_kernels="validate"``;
    3. for each (group, count): per-axis sigmas (and warps) by coordinate descent over
       ``sigma_grid`` (multiples of ``h``) x the warp powers: start every axis linear at the
       grid value nearest ``1 h``, then for each axis in turn try every (warp, sigma) with
       the other axes fixed and keep the one with the least score (a change needs a strict
       improvement), for at most ``max_sweeps`` sweeps or until a sweep changes nothing;
    4. steps 1-3 are repeated for each output warp (below) of ``output_warp="validate"``;
    5. the (group, count, sigmas, warps, output warp) with the least score wins; Eq. 9 with
       the first count and no output warp is scored first and another candidate must beat
       it strictly, so the selected map is never worse than Eq. 9 on the validation score.

    **Warped outputs** (``output_warp``). Where an output saturates (the endpoint radius R
    approaching R_max as the landing radius grows, Eq. 6), Eq. 3 is fitted to
    :math:`z = \exp(\rho\,(y - y_{\min}) / (y_{\max} - y_{\min}))` instead of :math:`y`
    and the prediction is :math:`y = y_{\min} + (y_{\max} - y_{\min}) \ln(\hat z) / \rho`
    (the unit value clipped to [-0.5, 1.5], half a range beyond the training outputs;
    :math:`\rho = 0`: no warp). ``"validate"`` tries 0 and ``output_warp_rates`` per output,
    scored on :math:`y` itself; a list fixes one rate per output (the default map of
    :func:`dmpmanifold.tasks.throw.selection.select_map` chooses the radius' rate by the
    cross-validated *re-thrown* landing error instead, which sees what a score on R cannot:
    a millimetre of R near R_max moves the landing by centimetres).

    Trials are cached and shared by outputs with the same inputs and ``k`` (all outputs get
    their score from one multi-right-hand-side solve). Theta is then refitted on *all* rows
    with the chosen configuration.

    Parameters
    ----------
    n_kernels : int, sequence of int or "validate", default=3
        Kernels per input axis ``k`` (``k^d`` in all per output); one int for every output,
        one per output, or ``"validate"`` to choose among ``kernel_grid`` per output. The
        paper uses 3 (ballistic) and 4 (attenuated).
    input_groups : None, "auto" or sequence of sequences of int, default=None
        Which input columns feed each output (the paper's regression equations, Sec. 5.2).
        ``None``: every input feeds every output (Eq. 9). A list: one non-empty list of
        distinct column indices per output, e.g. ``[[0, 2], [1, 2]]``. ``"auto"``: chosen by
        validation (above).
    group_candidates : None or sequence of groupings, default=None
        Extra candidate groupings for ``input_groups="auto"``, each like a list value of
        ``input_groups``.
    sigma : "validate", float or array-like of shape (n_features_in_,), default="validate"
        ``"validate"``: search as above. A number (all axes) or one number per input column:
        fixed standard deviations, as multiples of the kernel spacing ``h`` of the axis.
    sigma_grid : sequence of float, default=DEFAULT_SIGMA_GRID
        Candidate sigmas for the search, as multiples of ``h``, each in
        [1e-3, 1e3]; the default is ``(0.5, 0.7, 1, 1.4, 2, 2.8, 4)``. Much narrower
        normalised kernels turn the map into nearest-centre steps, and on full-factorial data
        the validation rows lie on the same lattice as the training rows, where such steps
        happen to be exact, so a split cannot see the error between lattice points (measured,
        125 factorial rows, k = 3, one 20 % split: sigma = 0.25 h won the validation with a 5x
        lower MSE and had a ~50x higher MAE on random test points).
    sigma_selection : {"kfold", "holdout"}, default="kfold"
        How a candidate is scored: ``n_folds``-fold cross-validation, or one held-out split
        (a 25-row split of 125 rows was measured to be too noisy to choose sigmas).
    n_folds : int >= 2, default=5
        Folds for ``"kfold"`` (fewer when there are fewer rows).
    validation_fraction : float in (0, 1), default=0.2
        Fraction of the rows held out for ``"holdout"`` (at least one row).
    max_sweeps : int, default=3
        Maximum coordinate-descent sweeps over the axes.
    kernel_grid : sequence of int, default=(3, 4, 5)
        Candidate ``k`` for ``n_kernels="validate"``.
    warp : {"none", "validate"}, default="none"
        ``"validate"``: also try the powers ``warp_powers`` on every axis whose training
        values are all > 0 (step 3 above); ``"none"``: linear axes only.
    warp_powers : sequence of float, default=(0.5, 0.0, -0.5, -1.0, -2.0)
        Box-Cox powers tried besides the linear axis (1), each in [-3, 3]; not tried on a
        lattice axis (few repeated levels), where no split can judge them.
    scoring : {"mae", "mse"}, default="mae"
        The validation score (above).
    output_warp : "none", "validate" or sequence of float, default="none"
        Output warps (above): none, chosen per output, or one fixed rate per output.
    output_warp_rates : sequence of float, default=(1.0, 2.0, -1.0)
        Rates tried by ``"validate"`` besides 0, each in [-10, 10].
    ridge : float >= 0, default=1e-8
        Ridge penalty on Theta, relative to the mean squared error (see above). The small
        default only guards against singular systems (empty kernels, ``k^d > n``).
    random_state : int, RandomState or None, default=0
        Seed of the folds / the validation split (an int is needed for ``save``).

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
        Kernel means per output and axis, in input units (through the inverse warp).
    sigmas_ : list of ndarray of shape (d_j,)
        Standard deviations per output and axis, in input units (for a warped axis: in the
        warped coordinate times the axis' training span).
    sigma_factors_ : list of ndarray of shape (d_j,)
        The same as multiples of the kernel spacing.
    warps_ : list of ndarray of shape (d_j,)
        Box-Cox power of each axis (1 = linear).
    output_warps_ : ndarray of shape (n_outputs_,)
        Output-warp rate of each output (0 = none).
    y_min_, y_span_ : ndarray of shape (n_outputs_,)
        Training minimum and range of each output (the output warp's scale).
    theta_ : list of ndarray of shape (k_j,) * d_j
        Weight tensors ``Theta_j``, axis ``a`` along ``input_groups_[j][a]``.
    validation_mse_ : ndarray of shape (n_outputs_,)
        Least validation score per output (the cross-validated MAE or MSE, ``scoring``; NaN
        for fixed sigma).
    input_min_, input_max_ : ndarray of shape (n_features_in_,)
        Training range (the support reported by :meth:`in_support`).

    Notes
    -----
    Outside the training range the prediction stays bounded: Eq. 3 is a convex combination
    of the Theta, so the map saturates at the edge kernels instead of extrapolating. Use
    :meth:`in_support` / :meth:`predict_with_flags` to refuse such queries. Any finite input
    gives a finite prediction: unit-scaled inputs are clipped at 1e100 spans from the range,
    where every kernel but the edge one has long underflowed to zero, so the squares never
    overflow.
    """

    _format_version = 2

    def __init__(
        self,
        n_kernels: int | Sequence[int] | str = 3,
        input_groups: Sequence[Sequence[int]] | str | None = None,
        group_candidates: Sequence[Sequence[Sequence[int]]] | None = None,
        sigma: str | float | Sequence[float] = "validate",
        sigma_grid: Sequence[float] = DEFAULT_SIGMA_GRID,
        sigma_selection: str = "kfold",
        n_folds: int = 5,
        validation_fraction: float = 0.2,
        max_sweeps: int = 3,
        kernel_grid: Sequence[int] = (3, 4, 5),
        warp: str = "none",
        warp_powers: Sequence[float] = (0.5, 0.0, -0.5, -1.0, -2.0),
        scoring: str = "mae",
        output_warp: str = "none",
        output_warp_rates: Sequence[float] = (1.0, 2.0, -1.0),
        ridge: float = 1e-8,
        random_state: int | np.random.RandomState | None = 0,
    ) -> None:
        self.n_kernels = n_kernels
        self.input_groups = input_groups
        self.group_candidates = group_candidates
        self.sigma = sigma
        self.sigma_grid = sigma_grid
        self.sigma_selection = sigma_selection
        self.n_folds = n_folds
        self.validation_fraction = validation_fraction
        self.max_sweeps = max_sweeps
        self.kernel_grid = kernel_grid
        self.warp = warp
        self.warp_powers = warp_powers
        self.scoring = scoring
        self.output_warp = output_warp
        self.output_warp_rates = output_warp_rates
        self.ridge = ridge
        self.random_state = random_state

    def __sklearn_tags__(self):  # noqa: D105
        tags = super().__sklearn_tags__()
        tags.target_tags.multi_output = True
        tags.target_tags.single_output = True
        return tags

    # -- hyper-parameter checks (in fit, never in __init__: scikit-learn convention) --------
    @staticmethod
    def _one_grouping(groups: Any, n_features: int, n_outputs: int, name: str) -> list[list[int]]:
        if isinstance(groups, (str, bytes)) or not hasattr(groups, "__len__"):
            raise ValidationError(f"{name} must be a list of lists of column indices, got {groups!r}")
        if len(groups) != n_outputs:
            raise ValidationError(f"{name} must have one entry per output ({n_outputs}), got {len(groups)}")
        out: list[list[int]] = []
        for j, g in enumerate(groups):
            if isinstance(g, (str, bytes)) or not hasattr(g, "__len__") or len(g) == 0:
                raise ValidationError(f"{name}[{j}] must be a non-empty list of column indices, got {g!r}")
            cols: list[int] = []
            for c in g:
                if isinstance(c, bool) or not isinstance(c, Integral):
                    raise ValidationError(f"{name}[{j}] holds {c!r}; column indices must be integers")
                if not 0 <= int(c) < n_features:
                    raise ValidationError(
                        f"{name}[{j}] holds column {int(c)}, but X has {n_features} column(s) (0..{n_features - 1})"
                    )
                cols.append(int(c))
            if len(set(cols)) != len(cols):
                raise ValidationError(f"{name}[{j}] repeats a column: {cols}")
            out.append(cols)
        return out

    def _checked_groups(self, n_features: int, n_outputs: int) -> list[list[list[int]]]:
        """Candidate input groups per output; the first candidate of each is the default."""
        every = list(range(n_features))
        if self.input_groups is None:
            return [[every] for _ in range(n_outputs)]
        if isinstance(self.input_groups, str):
            if self.input_groups != "auto":
                raise ValidationError(f"input_groups must be None, 'auto' or a list of lists of column indices, got {self.input_groups!r}")
            cands: list[list[list[int]]] = [[every] for _ in range(n_outputs)]
            if n_features > 1:
                for c in cands:
                    c.extend([a for a in every if a != drop] for drop in every)
            extra = self.group_candidates
            if extra is not None:
                if isinstance(extra, (str, bytes)) or not hasattr(extra, "__len__"):
                    raise ValidationError(f"group_candidates must be None or a list of groupings, got {extra!r}")
                for i, grouping in enumerate(extra):
                    for j, g in enumerate(self._one_grouping(grouping, n_features, n_outputs, f"group_candidates[{i}]")):
                        cands[j].append(g)
            # distinct, order kept (Eq. 9 first); a group is a set of columns, kept sorted
            return [list({tuple(sorted(g)): sorted(g) for g in c}.values()) for c in cands]
        return [[g] for g in self._one_grouping(self.input_groups, n_features, n_outputs, "input_groups")]

    def _checked_kernels(self, n_outputs: int) -> list[list[int]]:
        """Candidate kernel counts per output."""
        def one(v: Any, name: str) -> int:
            if isinstance(v, bool) or not isinstance(v, Integral) or int(v) < 1:
                raise ValidationError(f"{name} must be an integer >= 1, got {v!r}")
            return int(v)

        nk = self.n_kernels
        if isinstance(nk, str):
            if nk != "validate":
                raise ValidationError(f"n_kernels must be an integer >= 1, one per output or 'validate', got {nk!r}")
            grid = self.kernel_grid
            if isinstance(grid, (str, bytes)) or not hasattr(grid, "__len__") or len(grid) == 0:
                raise ValidationError(f"kernel_grid must be a non-empty list of integers >= 1, got {grid!r}")
            ks = list(dict.fromkeys(one(v, "kernel_grid entries") for v in grid))
            return [ks for _ in range(n_outputs)]
        if isinstance(nk, (Integral, bool)) or not hasattr(nk, "__len__"):
            return [[one(nk, "n_kernels")]] * n_outputs
        if len(nk) != n_outputs:
            raise ValidationError(f"n_kernels must be an int or have one entry per output ({n_outputs}), got {len(nk)}")
        return [[one(v, f"n_kernels[{j}]")] for j, v in enumerate(nk)]

    def _checked_sigma(self, n_features: int) -> np.ndarray | None:
        """None for the search, else fixed sigma factors per input column."""
        s = self.sigma
        if isinstance(s, str):
            if s != "validate":
                raise ValidationError(f"sigma must be 'validate', a number or one number per input; got {s!r}")
            return None
        if isinstance(s, bool):
            raise ValidationError(f"sigma must be 'validate', a number or one number per input; got {s!r}")
        try:
            arr = np.asarray(s, dtype=np.float64)
        except (TypeError, ValueError):
            raise ValidationError(f"sigma must be 'validate', a number or one number per input; got {s!r}") from None
        if arr.ndim == 0:
            arr = np.full(n_features, float(arr))
        if arr.shape != (n_features,):
            raise ValidationError(f"sigma must be a number or have one entry per input ({n_features}), got shape {arr.shape}")
        if not np.all(np.isfinite(arr) & (arr >= _SIGMA_MIN) & (arr <= _SIGMA_MAX)):
            raise ValidationError(f"sigma must be finite, in [{_SIGMA_MIN:g}, {_SIGMA_MAX:g}] kernel spacings; got {s!r}")
        return arr

    def _checked_search_params(self) -> tuple[np.ndarray, np.ndarray, int]:
        try:
            grid = np.asarray(self.sigma_grid, dtype=np.float64)
        except (TypeError, ValueError):
            raise ValidationError(f"sigma_grid must be a list of positive numbers, got {self.sigma_grid!r}") from None
        if grid.ndim != 1 or grid.size == 0 or not np.all(np.isfinite(grid) & (grid >= _SIGMA_MIN) & (grid <= _SIGMA_MAX)):
            raise ValidationError(
                f"sigma_grid must be a non-empty list of numbers in [{_SIGMA_MIN:g}, {_SIGMA_MAX:g}], got {self.sigma_grid!r}")
        if self.sigma_selection not in ("kfold", "holdout"):
            raise ValidationError(f"sigma_selection must be 'kfold' or 'holdout', got {self.sigma_selection!r}")
        nf = self.n_folds
        if isinstance(nf, bool) or not isinstance(nf, Integral) or int(nf) < 2:
            raise ValidationError(f"n_folds must be an integer >= 2, got {nf!r}")
        f = self.validation_fraction
        if isinstance(f, bool) or not isinstance(f, Real) or not 0.0 < float(f) < 1.0:
            raise ValidationError(f"validation_fraction must be a number in (0, 1), got {f!r}")
        s = self.max_sweeps
        if isinstance(s, bool) or not isinstance(s, Integral) or int(s) < 1:
            raise ValidationError(f"max_sweeps must be an integer >= 1, got {s!r}")
        if self.scoring not in _POWER:
            raise ValidationError(f"scoring must be 'mae' or 'mse', got {self.scoring!r}")
        if self.warp not in ("none", "validate"):
            raise ValidationError(f"warp must be 'none' or 'validate', got {self.warp!r}")
        powers = _number_list(self.warp_powers, "warp_powers", 3.0)
        powers = np.array([1.0] + [p for p in dict.fromkeys(powers.tolist()) if p != 1.0]) if self.warp == "validate" else np.array([1.0])
        return grid, powers, int(s)

    def _checked_output_warp(self, m: int) -> np.ndarray:
        """Candidate output-warp rates (0 = none first), or (m,) fixed rates per output."""
        ow = self.output_warp
        if not isinstance(ow, str):
            try:
                fixed = np.asarray(ow, dtype=np.float64)
            except (TypeError, ValueError):
                fixed = np.empty(0)
            if fixed.ndim != 1 or fixed.size != m or not np.all(np.isfinite(fixed) & (np.abs(fixed) <= 10)):
                raise ValidationError(f"output_warp must be 'none', 'validate' or {m} rates in [-10, 10], got {ow!r}")
            return fixed
        if ow not in ("none", "validate"):
            raise ValidationError(f"output_warp must be 'none', 'validate' or one rate per output, got {ow!r}")
        rates = _number_list(self.output_warp_rates, "output_warp_rates", 10.0)
        if self.output_warp == "none":
            return np.zeros(1)
        return np.array([0.0] + [r for r in dict.fromkeys(rates.tolist()) if r != 0.0])

    def _checked_ridge(self) -> float:
        r = self.ridge
        if isinstance(r, bool) or not isinstance(r, Real) or not np.isfinite(r) or r < 0:
            raise ValidationError(f"ridge must be a finite number >= 0, got {r!r}")
        return float(r)

    def _splits(self, n: int) -> list[tuple[np.ndarray, np.ndarray]]:
        """(train, validation) row indices of the score: k folds or one held-out split."""
        if self.sigma_selection == "holdout":
            n_val = min(n - 1, max(1, int(round(float(self.validation_fraction) * n))))
            perm = check_random_state(self.random_state).permutation(n)
            return [(perm[n_val:], perm[:n_val])]
        seed = check_random_state(self.random_state).randint(2**31 - 1)
        folds = KFold(n_splits=max(2, min(int(self.n_folds), n)), shuffle=True, random_state=seed)
        return [(tr, va) for tr, va in folds.split(np.zeros((n, 1)))]

    # -- fit --------------------------------------------------------------------------------
    def fit(self, X: Any, y: Any) -> "KernelEstimator":
        """Fit the kernel map (model selection as in the class docstring, then Theta on all rows).

        Parameters
        ----------
        X : array-like of shape (n_samples, n_features)
            Task (and other meta) parameters, e.g. columns ``[r, alpha, h]``.
        y : array-like of shape (n_samples,) or (n_samples, n_outputs)
            Meta parameters, e.g. ``[R, beta]``.

        Returns
        -------
        self

        Raises
        ------
        ValidationError
            Besides bad hyper-parameters: an input column that feeds an output (every column,
            unless ``input_groups`` leaves it out) has the same value in every row (10 copies
            of one row): the kernels of an input are spaced and sized by its training range.
            ``X`` or ``y`` holds booleans or strings (a bool array or DataFrame column, a bool
            in a list, ``"0.5"``), which scikit-learn's validation would cast to numbers.
        """
        # scikit-learn's check_array casts True to 1.0 and "0.5" to 0.5: refused first
        refuse_casts(X, "X")
        refuse_casts(y, "y")
        X, y = validate_data(self, X, y, multi_output=True, y_numeric=True, ensure_min_samples=2, dtype=np.float64)
        y = np.asarray(y, dtype=np.float64)
        self.y_1d_ = y.ndim == 1
        Y = y.reshape(len(y), -1)  # (n, m)
        n, n_features = X.shape
        m = Y.shape[1]
        group_cands = self._checked_groups(n_features, m)
        k_cands = self._checked_kernels(m)
        fixed = self._checked_sigma(n_features)
        ridge = self._checked_ridge()
        grid, powers, sweeps = self._checked_search_params()
        for j in range(m):
            for g in group_cands[j]:
                for k in k_cands[j]:
                    if k ** len(g) > _MAX_KERNELS:
                        raise ValidationError(
                            f"output {j}: n_kernels**len(group) = {k}**{len(g)} kernels exceeds {_MAX_KERNELS}; "
                            "use fewer kernels or smaller input_groups"
                        )
        # Every input that feeds a kernel is measured in units of its training range: a column
        # with one value has none, and its kernels' width would be one unit of whatever the
        # column is in (10 identical rows: 0.3 at the row, 0.07 half a unit off, ~0 one unit off)
        used = sorted({c for cands in group_cands for g in cands for c in g})
        names = getattr(self, "feature_names_in_", None)
        names = [f"X[:, {c}]" for c in range(n_features)] if names is None else [str(v) for v in names]
        check_columns_vary(X if len(used) == n_features else X[:, used], [names[c] for c in used], "X",
                           "each input's kernels are spaced and sized by its training range, zero here, so the "
                           "map along it is undefined (off that value its predictions depend on the column's units; "
                           "a column meant to be constant belongs out of X or of input_groups)")
        with np.errstate(over="ignore"):
            span = X.max(axis=0) - X.min(axis=0)
        if not np.all(np.isfinite(span)):
            raise ValidationError("X: the range of a column overflows (max - min is infinite); rescale the inputs")

        self._record_support(X)
        U = self._unit(X)  # (n, F) in [0, 1]
        out_powers = self._checked_output_warp(m)
        self.y_min_ = Y.min(axis=0)
        with np.errstate(over="ignore"):
            span_y = Y.max(axis=0) - Y.min(axis=0)
        # an output warp needs a finite, non-zero output range
        self.y_span_ = np.where(np.isfinite(span_y), span_y, 0.0)

        # The systems are small (K or n up to ~10^3) and solved many times: one BLAS thread
        # is as fast, and on a loaded 2-core machine a spinning thread pool made each
        # 160 x 160 solve ~100x slower.
        with threadpool_limits(limits=1, user_api="blas"):
            if fixed is None:
                groups, ks, factors, warps, out_warp, val_mse = self._search(X, U, Y, group_cands, k_cands, grid, powers,
                                                                             out_powers, sweeps, ridge)
            else:
                # fixed sigma: the first candidate group and count, linear axes
                groups = [c[0] for c in group_cands]
                ks = [c[0] for c in k_cands]
                factors = [fixed[g].copy() for g in groups]
                warps = [np.ones(len(g)) for g in groups]
                out_warp = np.zeros(m) if isinstance(self.output_warp, str) else np.where(self.y_span_ > 0, out_powers, 0.0)
                val_mse = np.full(m, np.nan)

            self.n_outputs_ = m
            self.input_groups_ = groups
            self.n_kernels_ = ks
            self.sigma_factors_ = factors
            self.warps_ = warps
            self.output_warps_ = out_warp
            thetas: list[np.ndarray] = []
            for j in range(m):
                c = _unit_centers(ks[j])
                h = _spacing(ks[j])
                Uj = self._warped(X, U, groups[j], warps[j])
                W = [_axis_weights(Uj[:, a], c, f * h) for a, f in enumerate(factors[j])]
                z = _out_forward(Y[:, [j]], out_warp[j], self.y_min_[j], self.y_span_[j])
                thetas.append(_solve(W, z, ridge)[:, 0].reshape((ks[j],) * len(groups[j])))

        self.theta_ = thetas
        self.validation_mse_ = val_mse
        self._finish()
        return self

    def _unit(self, X: np.ndarray) -> np.ndarray:
        span = self.input_max_ - self.input_min_
        return (X - self.input_min_) / np.where(span > 0, span, 1.0)

    def _warped(self, X: np.ndarray, U: np.ndarray, cols: Sequence[int], lam: np.ndarray) -> np.ndarray:
        """(n, d) unit coordinates of the columns ``cols``, each through its Box-Cox power."""
        out = U[:, list(cols)].copy()
        for a, (c, p) in enumerate(zip(cols, lam)):
            if p != 1.0:
                out[:, a] = _box_cox_unit(X[:, c], self.input_min_[c], self.input_max_[c], p)
        return out

    def _search(self, X, U, Y, group_cands, k_cands, grid, powers, out_powers, sweeps, ridge):
        """Model selection of every output (class docstring, steps 1-5)."""
        n, m = Y.shape
        splits = self._splits(n)
        # a power warp needs a positive, non-constant axis (ln(x / x_min) over a real range)
        positive = (self.input_min_ > 0) & (self.input_max_ > self.input_min_)
        # one column per (output, output warp): the fit is on the warped column, the score on
        # the output itself; the unwarped column of each output comes first
        if isinstance(self.output_warp, str):
            virt = [(j, lam) for j in range(m) for lam in out_powers if lam == 0.0 or self.y_span_[j] > 0]
        else:  # fixed per output (a constant output is never warped)
            virt = [(j, float(out_powers[j]) if self.y_span_[j] > 0 else 0.0) for j in range(m)]
        vj = np.array([j for j, _ in virt])
        vlam = np.array([lam for _, lam in virt])
        Zv = np.column_stack([_out_forward(Y[:, j], lam, self.y_min_[j], self.y_span_[j]) for j, lam in virt])
        # (cols, k) -> columns that consider it: those share every trial
        configs: dict[tuple[tuple[int, ...], int], list[int]] = {}
        for v, j in enumerate(vj):
            for g in group_cands[j]:
                for k in k_cands[j]:
                    configs.setdefault((tuple(g), k), []).append(v)
        # per output: (score, cols, k, factors, warps, output warp); Eq. 9 with the first k
        # and no output warp comes first
        best: list[tuple[float, list[int], int, np.ndarray, np.ndarray, float] | None] = [None] * m
        order = sorted(configs, key=lambda ck: min((group_cands[vj[v]].index(list(ck[0])), k_cands[vj[v]].index(ck[1]))
                                                   for v in configs[ck]))
        for cols, k in order:
            outs = configs[(cols, k)]
            d = len(cols)
            c = _unit_centers(k)
            h = _spacing(k)
            # options per axis: (power, sigma) pairs; powers only on positive continuous axes,
            # sigmas on a lattice axis not below its level spacing (see _lattice_floor)
            opts = []
            for col in cols:
                floor = _lattice_floor(U[:, col], h)
                ps = powers if positive[col] and floor == 0.0 else powers[:1]
                gs = [g for g in grid if g >= floor * (1 - 1e-9)] or [float(grid.max())]
                opts.append([(p, g) for p in ps for g in gs])
            # every axis starts linear (power 1 is first) at the allowed sigma nearest 1 h
            starts = [int(np.argmin([abs(np.log(g)) if p == 1.0 else np.inf for p, g in o])) for o in opts]
            cache_w: dict[tuple[int, int], np.ndarray] = {}

            def weights(a: int, oi: int) -> np.ndarray:
                w = cache_w.get((a, oi))
                if w is None:
                    p, g = opts[a][oi]
                    col = cols[a]
                    u = U[:, col] if p == 1.0 else _box_cox_unit(X[:, col], self.input_min_[col], self.input_max_[col], p)
                    w = cache_w[(a, oi)] = _axis_weights(u, c, g * h)
                return w

            Zo = Zv[:, outs]
            inverse = (vlam[outs], self.y_min_[vj[outs]], self.y_span_[vj[outs]], Y[:, vj[outs]])
            cache: dict[tuple[int, ...], np.ndarray] = {}

            def trial(idx: tuple[int, ...]) -> np.ndarray:
                hit = cache.get(idx)
                if hit is None:
                    hit = cache[idx] = _cv_mse([weights(a, i) for a, i in enumerate(idx)], Zo, splits, ridge,
                                               _POWER[self.scoring], inverse)
                return hit

            for pos, v in enumerate(outs):
                j = int(vj[v])
                cur = list(starts)
                score = trial(tuple(cur))[pos]
                for _ in range(sweeps):
                    changed = False
                    for a in range(d):
                        for oi in range(len(opts[a])):
                            if oi == cur[a]:
                                continue
                            cand = cur.copy()
                            cand[a] = oi
                            e = trial(tuple(cand))[pos]
                            if e < score * (1.0 - 1e-9):
                                score, cur, changed = e, cand, True
                    if not changed:
                        break
                if best[j] is None or score < best[j][0] * (1.0 - 1e-9):
                    best[j] = (float(score), list(cols), k,
                               np.array([opts[a][i][1] for a, i in enumerate(cur)]),
                               np.array([opts[a][i][0] for a, i in enumerate(cur)]), float(vlam[v]))
        groups = [b[1] for b in best]
        ks = [b[2] for b in best]
        factors = [b[3] for b in best]
        warps = [b[4] for b in best]
        return groups, ks, factors, warps, np.array([b[5] for b in best]), np.array([b[0] for b in best])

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
            k, cols, lam = self.n_kernels_[j], self.input_groups_[j], self.warps_[j]
            h = _spacing(k)
            c = _unit_centers(k)
            cen = np.empty((len(cols), k))
            for a, (col, p) in enumerate(zip(cols, lam)):
                if p == 1.0:
                    cen[a] = self.input_min_[col] + c * span[col]
                else:
                    cen[a] = _box_cox_inverse(c, self.input_min_[col], self.input_max_[col], p)
            self.centers_.append(cen)
            self.sigmas_.append(self.sigma_factors_[j] * h * span[cols])
            batches.setdefault((tuple(cols), k), []).append(j)
        plan = []
        for (cols, k), outs in batches.items():
            h = _spacing(k)
            d = len(cols)
            inv_sigma = np.stack([1.0 / (self.sigma_factors_[j] * h) for j in outs])[:, :, None]  # (m_g, d, 1)
            theta = np.stack([self.theta_[j].reshape(-1) for j in outs]).reshape(len(outs), k ** (d - 1), k)
            # warped (output, axis) pairs as plain floats: predict_one evaluates them with math.*
            entries = []
            for pos, j in enumerate(outs):
                for a, (col, p) in enumerate(zip(cols, self.warps_[j])):
                    if p != 1.0:
                        lo, hi = float(self.input_min_[col]), float(self.input_max_[col])
                        entries.append((pos, a, int(col), lo, hi, float(p), float(1.0 / _box_cox(np.log(hi / lo), p))))
            warp = tuple(entries) if entries else None
            plan.append(_Group(np.asarray(cols, dtype=np.intp), np.asarray(outs, dtype=np.intp), k, inv_sigma,
                               _unit_centers(k), theta, warp))
        self._plan = plan
        ow = np.asarray(self.output_warps_, dtype=np.float64)
        idx = np.flatnonzero(ow != 0.0)
        self._out_inv = (idx, ow[idx], self.y_min_[idx], self.y_span_[idx]) if idx.size else None
        self._out_inv_one = tuple((int(i), float(ow[i]), float(self.y_min_[i]), float(self.y_span_[i])) for i in idx)
        self._float_plan = self._make_float_plan(plan)

    def _make_float_plan(self, plan: list[_Group]) -> tuple[tuple[Any, ...], ...] | None:
        """Everything :meth:`predict_floats` needs as Python floats, per output; None when a
        group has too many kernels for scalar arithmetic to be the cheaper way."""
        if any(g.theta[0].size > _MAX_FLOAT_KERNELS for g in plan):
            return None
        lo, inv_span = self._lo.tolist(), self._inv_span.tolist()
        outs = []
        for g in plan:
            cols = tuple(int(c) for c in g.cols)
            # the warp's own column is the axis's (cols[a]): not kept twice
            warps = {(pos, a): (lo_w, hi_w, lam, inv_g) for pos, a, _, lo_w, hi_w, lam, inv_g in (g.warp or ())}
            for pos, j in enumerate(g.out_idx.tolist()):
                # per axis: (input column, its offset and 1/span, 1/sigma, warp or None)
                axes = tuple((col, lo[col], inv_span[col], float(g.inv_sigma[pos, a, 0]), warps.get((pos, a)))
                             for a, col in enumerate(cols))
                outs.append((j, axes, tuple(g.centers.tolist()), g.k, tuple(g.theta[pos].ravel().tolist())))
        return tuple(outs)

    def predict_floats(self, x: Sequence[float]) -> list[float]:
        """Eq. 3 for one query given as Python floats, in scalar arithmetic (the run-time path).

        The same arithmetic as :meth:`predict_one` (equal to round-off; tests compare) without
        a NumPy call: for a query of a few inputs and a few dozen kernels, each of the dozen
        small array operations of the vectorised code costs more than its arithmetic. Maps
        with more than 27 kernels per output go through :meth:`predict_one`.

        Parameters
        ----------
        x : sequence of float, length n_features_in_
            One finite query in table units.

        Returns
        -------
        list of float, length n_outputs_

        Raises
        ------
        ValidationError
            Not a sequence of real numbers, wrong length, or a NaN / infinite value.
        """
        try:
            plan = self._float_plan
        except AttributeError:
            check_is_fitted(self, "theta_")
            raise
        try:
            n = len(x)
            finite = all(math.isfinite(v) for v in x)
        except TypeError:  # not a sequence, or an entry that is not a real number ("a", 1j)
            raise ValidationError(f"x must be a sequence of {len(self._lo)} real numbers, got {x!r}") from None
        if n != len(self._lo):
            raise ValidationError(f"x must hold {len(self._lo)} numbers, got {n}")
        if not _BOOL_TYPES.isdisjoint(map(type, x)):  # math.isfinite(True) is True: a bool is no query
            raise ValidationError(f"x must be a sequence of {len(self._lo)} real numbers, got a bool: {x!r}")
        if not finite:
            raise ValidationError("x contains NaN or infinite value(s)")
        if plan is None:
            return self.predict_one(np.asarray(x, dtype=np.float64)).tolist()
        out = [0.0] * self.n_outputs_
        exp = math.exp
        for j, axes, centers, k, theta in plan:
            ws = []
            for col, lo, inv_span, inv_sigma, warp in axes:
                xc = x[col]
                if warp is None:
                    u = (xc - lo) * inv_span
                    if not -_U_CLIP <= u <= _U_CLIP:  # rare: compared first, clipped only then
                        u = min(max(u, -_U_CLIP), _U_CLIP)
                else:  # the output's warped coordinate on this axis (see _Group.warp)
                    lo_w, hi_w, lam, inv_g = warp
                    t = math.log(min(max(xc, lo_w), hi_w) / lo_w)
                    u = (t if lam == 0.0 else math.expm1(lam * t) / lam) * inv_g
                if k == 3:  # the default map's count, written out (a third cheaper than the loops)
                    c0, c1, c2 = centers
                    d0, d1, d2 = (u - c0) * inv_sigma, (u - c1) * inv_sigma, (u - c2) * inv_sigma
                    e0, e1, e2 = -0.5 * d0 * d0, -0.5 * d1 * d1, -0.5 * d2 * d2
                    top = e0 if e0 >= e1 else e1  # max(e0, e1, e2) without the call
                    if e2 > top:
                        top = e2
                    w0, w1, w2 = exp(e0 - top), exp(e1 - top), exp(e2 - top)
                    total = w0 + w1 + w2
                    ws.append((w0 / total, w1 / total, w2 / total))
                    continue
                e = [(u - c) * inv_sigma for c in centers]
                e = [-0.5 * v * v for v in e]
                top = max(e)
                w = [exp(v - top) for v in e]
                total = 0.0
                for v in w:
                    total += v
                ws.append([v / total for v in w])
            # contract Theta with the per-axis vectors, last axis first (as _one_group does)
            if k == 3 and len(ws) == 3:  # Eq. 9 with 3 kernels, written out (the same sums)
                (a0, a1, a2), (b0, b1, b2), (c0, c1, c2) = ws
                t = theta
                out[j] = (((t[0] * c0 + t[1] * c1 + t[2] * c2) * b0 + (t[3] * c0 + t[4] * c1 + t[5] * c2) * b1
                           + (t[6] * c0 + t[7] * c1 + t[8] * c2) * b2) * a0
                          + ((t[9] * c0 + t[10] * c1 + t[11] * c2) * b0 + (t[12] * c0 + t[13] * c1 + t[14] * c2) * b1
                             + (t[15] * c0 + t[16] * c1 + t[17] * c2) * b2) * a1
                          + ((t[18] * c0 + t[19] * c1 + t[20] * c2) * b0 + (t[21] * c0 + t[22] * c1 + t[23] * c2) * b1
                             + (t[24] * c0 + t[25] * c1 + t[26] * c2) * b2) * a2)
                continue
            vals = theta
            for w in reversed(ws):
                it = iter(vals)
                if k == 3:
                    w0, w1, w2 = w
                    vals = [a * w0 + b * w1 + c * w2 for a, b, c in zip(it, it, it)]
                else:
                    vals = [sum(map(operator.mul, row, w)) for row in zip(*[it] * k)]
            out[j] = vals[0]
        for i, lam, lo, span in self._out_inv_one:  # the output warp, undone (see _out_inverse)
            out[i] = lo + span * min(max(math.log(max(out[i], 1e-300)) / lam, -0.5), 1.5)
        return out

    def _predict_unit(self, U: np.ndarray, X: np.ndarray) -> np.ndarray:
        """Eq. 3 for unit-scaled rows ``U`` of the inputs ``X``: (n, F) -> (n, n_outputs_)."""
        n = U.shape[0]
        out = np.empty((n, self.n_outputs_))
        for g in self._plan:
            m_g, P, k = g.theta.shape
            d = len(g.cols)
            step = max(1, _BLOCK_ELEMENTS // (m_g * P))
            for s in range(0, n, step):
                u = U[s : s + step, g.cols]  # (b, d)
                b = u.shape[0]
                if g.warp is None:
                    e = (u[:, None, :, None] - g.centers) * g.inv_sigma  # (b, m_g, d, k)
                else:  # per-output coordinates: an output's warped axes replace the linear ones
                    um = np.repeat(u[:, None, :], m_g, axis=1)  # (b, m_g, d)
                    for pos, a, col, lo, hi, lam, inv_g in g.warp:
                        t = np.log(np.clip(X[s : s + step, col], lo, hi) / lo)
                        um[:, pos, a] = _box_cox(t, lam) * inv_g
                    e = (um[:, :, :, None] - g.centers) * g.inv_sigma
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
        if self._out_inv is not None:
            idx, lam, lo, span = self._out_inv
            out[:, idx] = _out_inverse(out[:, idx], lam, lo, span)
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

        Raises
        ------
        ValidationError
            ``X`` holds booleans or strings (refused, not cast: :func:`refuse_casts
            <dmpmanifold._validation.refuse_casts>`).
        """
        check_is_fitted(self, "theta_")
        refuse_casts(X, "X")  # check_array would cast booleans and strings (as in fit)
        X = validate_data(self, X, reset=False, dtype=np.float64)
        # clipped far outside the range: there only the edge kernel is left (class Notes),
        # and the squares below stay finite for any finite input
        U = np.clip((X - self._lo) * self._inv_span, -_U_CLIP, _U_CLIP)
        out = self._predict_unit(U, X)
        return out[:, 0] if self.y_1d_ else out

    def predict_one(self, x: Any) -> np.ndarray:
        """Lean single-query prediction for run-time use (no pandas / feature-name checks).

        Parameters
        ----------
        x : array-like of shape (n_features_in_,)

        Returns
        -------
        ndarray of shape (n_outputs_,)

        Raises
        ------
        sklearn.exceptions.NotFittedError
            The map is not fitted.
        ValidationError
            ``x`` is not real numbers (strings, booleans, complex numbers are refused rather
            than cast), has the wrong shape, or holds NaN / infinite values.
        """
        try:
            plan = self._plan
        except AttributeError:
            check_is_fitted(self, "theta_")
            raise
        if type(x) is not np.ndarray or x.dtype != np.float64:
            # the run-time path hands over a float64 row; anything else is checked, so that
            # "a" is refused naming x rather than by np.asarray's bare ValueError
            x = as_float_array(x, "x", allow_nonfinite=True)
        if x.shape != self._lo.shape:
            raise ValidationError(f"x must have shape ({self._lo.shape[0]},), got {x.shape}")
        if not np.isfinite(x).all():
            raise ValidationError("x contains NaN or infinite value(s)")
        u = ((x - self._lo) * self._inv_span).clip(-_U_CLIP, _U_CLIP)
        if len(plan) == 1:  # the common case: no scatter into the output vector needed
            out = self._one_group(u, x, plan[0])
        else:
            out = np.empty(self.n_outputs_)
            for g in plan:
                out[g.out_idx] = self._one_group(u, x, g)
        for i, lam, lo, span in self._out_inv_one:  # the output warp, undone (see _out_inverse)
            out[i] = lo + span * min(max(math.log(max(float(out[i]), 1e-300)) / lam, -0.5), 1.5)
        return out

    @staticmethod
    def _one_group(u: np.ndarray, x: np.ndarray, g: _Group) -> np.ndarray:
        ug = u[g.cols]
        if g.warp is None:
            e = (ug[None, :, None] - g.centers) * g.inv_sigma  # (m_g, d, k)
        else:  # a few scalars: math.* is several times cheaper than numpy calls here
            um = np.empty(g.inv_sigma.shape[:2])
            um[:] = ug
            for pos, a, col, lo, hi, lam, inv_g in g.warp:
                t = math.log(min(max(float(x[col]), lo), hi) / lo)
                um[pos, a] = (t if lam == 0.0 else math.expm1(lam * t) / lam) * inv_g
            e = (um[:, :, None] - g.centers) * g.inv_sigma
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
        arrays: dict[str, np.ndarray] = {"validation_mse": np.asarray(self.validation_mse_, dtype=np.float64),
                                         "output_warp": np.asarray(self.output_warps_, dtype=np.float64),
                                         "y_min": np.asarray(self.y_min_, dtype=np.float64),
                                         "y_span": np.asarray(self.y_span_, dtype=np.float64)}
        for j in range(self.n_outputs_):
            arrays[f"theta_{j}"] = np.asarray(self.theta_[j], dtype=np.float64).reshape(-1)
            arrays[f"sigma_factor_{j}"] = np.asarray(self.sigma_factors_[j], dtype=np.float64)
            arrays[f"warp_{j}"] = np.asarray(self.warps_[j], dtype=np.float64)
        return meta, arrays

    def _set_state(self, meta: dict[str, Any], arrays: dict[str, np.ndarray]) -> None:
        # every field is checked against what fit could have written (a model.json edited with
        # its checksum recomputed reaches this point); ValueError names the field
        F = _fields.support(self, meta, arrays)
        m = _fields.field_int(meta, "n_outputs", 1, 10_000)
        y_1d = _fields.field_bool(meta, "y_1d")
        if y_1d and m != 1:
            raise ValueError(f"field 'y_1d' is true but 'n_outputs' is {m}")
        raw_groups, raw_ks = meta["input_groups"], meta["n_kernels"]
        if not isinstance(raw_ks, list) or len(raw_ks) != m:
            raise ValueError(f"field 'n_kernels' must be a list of {m} integers, got {raw_ks!r}")
        try:
            groups = self._one_grouping(raw_groups, F, m, "input_groups")
        except ValidationError as exc:
            raise ValueError(f"field {exc}") from None
        ks = [_fields.field_int({"n_kernels": v}, "n_kernels", 1) for v in raw_ks]
        _fields.checked_params(self, lambda: (self._checked_groups(F, m), self._checked_kernels(m), self._checked_sigma(F),
                                              self._checked_search_params(), self._checked_output_warp(m),
                                              self._checked_ridge()))
        thetas, factors, warps = [], [], []
        for j in range(m):
            d = len(groups[j])
            if ks[j] ** d > _MAX_KERNELS:
                raise ValueError(f"fields 'n_kernels' / 'input_groups' of output {j}: {ks[j]}**{d} kernels exceeds {_MAX_KERNELS}")
            th = _fields.field_array(arrays, f"theta_{j}", (ks[j] ** d,))
            fa = _fields.field_array(arrays, f"sigma_factor_{j}", (d,), positive=True)
            if not np.all((fa >= _SIGMA_MIN) & (fa <= _SIGMA_MAX)):
                raise ValueError(f"array 'sigma_factor_{j}' must lie in [{_SIGMA_MIN:g}, {_SIGMA_MAX:g}] kernel spacings")
            wa = _fields.field_array(arrays, f"warp_{j}", (d,))
            for a, (col, p) in enumerate(zip(groups[j], wa)):
                if p != 1.0 and (abs(p) > 3 or not self.input_max_[col] > self.input_min_[col] > 0):
                    raise ValueError(f"array 'warp_{j}' holds power {p!r} for column {col}, which fit cannot write")
            thetas.append(th.reshape((ks[j],) * d))
            factors.append(fa)
            warps.append(wa)
        vm = _fields.field_array(arrays, "validation_mse", (m,), allow_nan=True)
        if np.any(vm[~np.isnan(vm)] < 0):
            raise ValueError("array 'validation_mse' must be >= 0 or NaN")
        ow = _fields.field_array(arrays, "output_warp", (m,))
        y_min = _fields.field_array(arrays, "y_min", (m,))
        y_span = _fields.field_array(arrays, "y_span", (m,))
        if np.any(y_span < 0):
            raise ValueError("array 'y_span' must be >= 0")
        if np.any(np.abs(ow) > 10) or np.any((ow != 0) & ~(y_span > 0)):
            raise ValueError("array 'output_warp' holds a rate fit cannot write (|rate| <= 10, and 0 for a constant output)")
        names = _fields.feature_names(meta, F)
        if names is not None:
            self.feature_names_in_ = names
        self.output_warps_, self.y_min_, self.y_span_ = ow, y_min, y_span
        self.n_outputs_ = m
        self.y_1d_ = y_1d
        self.input_groups_ = groups
        self.n_kernels_ = ks
        self.sigma_factors_ = factors
        self.warps_ = warps
        self.theta_ = thetas
        self.validation_mse_ = vm
        self._finish()


def _number_list(value: Any, name: str, bound: float) -> np.ndarray:
    """``value`` as a 1-D float array of finite numbers in [-bound, bound], else ValidationError."""
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        arr = np.empty((0, 0))
    if arr.ndim != 1 or not np.all(np.isfinite(arr) & (np.abs(arr) <= bound)):
        raise ValidationError(f"{name} must be a list of numbers in [-{bound:g}, {bound:g}], got {value!r}")
    return arr


def _unit_centers(k: int) -> np.ndarray:
    return np.linspace(0.0, 1.0, k) if k > 1 else np.array([0.5])


def _solve(W: Sequence[np.ndarray], Y: np.ndarray, ridge: float) -> np.ndarray:
    """Theta (K, m) by the primal or the dual system, whichever is smaller."""
    K = math.prod(w.shape[1] for w in W)
    if K <= W[0].shape[0]:
        return _fit_primal(W, Y, ridge)
    return _theta_from_dual(W, _fit_dual(W, Y, ridge))


def _lattice_floor(u: np.ndarray, h: float) -> float:
    """Smallest sigma factor a validation score can judge on one axis (0: no limit).

    When an input takes few distinct values (a full-factorial design: each level repeats),
    every validation row lies on a level that the training rows also hold, so no split can
    see the error *between* levels, where kernels narrower than the level spacing turn the
    map into steps (measured, 125 factorial throws, k = 5: sigma 0.7 h on the height axis won
    the 5-fold score and was 5x worse between the levels than 1.4 h). On such an axis (at
    most half as many distinct values as rows) sigma is kept at least the largest level gap.
    """
    levels = np.unique(u)
    if len(levels) < 2 or len(levels) > len(u) // 2:
        return 0.0
    return float(np.max(np.diff(levels))) / h


def _spacing(k: int) -> float:
    return 1.0 / (k - 1) if k > 1 else 1.0


def _box_cox(t: np.ndarray, lam: Any) -> np.ndarray:
    """Box-Cox power of ``x / x_min`` written in ``t = ln(x / x_min)``: (e^{lam t} - 1)/lam, or t."""
    lam = np.asarray(lam, dtype=np.float64)
    zero = lam == 0
    return np.where(zero, t, np.expm1(lam * t) / np.where(zero, 1.0, lam))


def _box_cox_unit(x: np.ndarray, lo: float, hi: float, lam: float) -> np.ndarray:
    """Warped unit coordinate of a positive axis: g(ln(x/lo)) / g(ln(hi/lo)), x clipped to [lo, hi]."""
    t = np.log(np.clip(x, lo, hi) / lo)
    return _box_cox(t, lam) / _box_cox(np.log(hi / lo), lam)


def _box_cox_inverse(u: np.ndarray, lo: float, hi: float, lam: float) -> np.ndarray:
    """Input value whose warped unit coordinate is ``u`` (inverse of :func:`_box_cox_unit`)."""
    v = u * _box_cox(np.log(hi / lo), lam)
    t = v if lam == 0 else np.log1p(lam * v) / lam
    return lo * np.exp(t)


def _cv_mse(W: Sequence[np.ndarray], Y: np.ndarray, splits: Sequence[tuple[np.ndarray, np.ndarray]], ridge: float,
            power: int = 2, inverse: tuple[np.ndarray, ...] | None = None) -> np.ndarray:
    """Validation mean absolute (``power=1``) or squared (2) error per output of the kernel
    design ``row_kron(W)``, pooled over the splits (each refits Theta on its training rows).
    ``inverse = (rates, y_min, y_span, Y_orig)``: ``Y`` holds warped outputs, and the error is
    taken after unwarping, against ``Y_orig``. Returns (m,)."""
    def err(pred: np.ndarray, va: np.ndarray) -> np.ndarray:
        if inverse is None:
            return np.abs(pred - Y[va]) ** power
        lam, lo, span, Yo = inverse
        return np.abs(_out_inverse(pred, lam, lo, span) - Yo[va]) ** power

    K = math.prod(w.shape[1] for w in W)
    smallest = min(len(tr) for tr, _ in splits)
    sse = np.zeros(Y.shape[1])
    count = 0
    if K <= smallest:
        A = _row_kron(W)  # (n, K)
        if ridge > 0.0:
            # the training normal equations of each fold: the total minus the fold's part
            G, B = A.T @ A, A.T @ Y
        for tr, va in splits:
            Av = A[va]
            if ridge == 0.0:
                theta = np.linalg.lstsq(A[tr], Y[tr], rcond=None)[0]
            else:
                Gt = G - Av.T @ Av
                Gt.flat[:: K + 1] += len(tr) * ridge
                theta = _solve_psd(Gt, B - Av.T @ Y[va])
            sse += np.sum(err(Av @ theta, va), axis=0)
            count += len(va)
    else:
        Gm = _gram(W, W)  # (n, n)
        for tr, va in splits:
            Gt = Gm[np.ix_(tr, tr)]
            Gt.flat[:: len(tr) + 1] += len(tr) * ridge
            pred = Gm[np.ix_(va, tr)] @ _solve_psd(Gt, Y[tr])
            sse += np.sum(err(pred, va), axis=0)
            count += len(va)
    return sse / count


def _out_forward(y: np.ndarray, lam: float, lo: float, span: float) -> np.ndarray:
    """Output warp: ``exp(lam (y - y_min) / span)``, or ``y`` for ``lam = 0``."""
    if lam == 0.0:
        return y
    return np.exp(lam * (y - lo) / span)


def _out_inverse(z: np.ndarray, lam: Any, lo: Any, span: Any) -> np.ndarray:
    """Inverse of :func:`_out_forward` column-wise (``lam``, ``lo``, ``span`` broadcast over the
    last axis), the unit value clipped to [-0.5, 1.5]: at most half the output range beyond
    the training outputs (an unwarped map is bounded by its Theta, the warped one too)."""
    lam = np.asarray(lam, dtype=np.float64)
    plain = lam == 0.0
    u = np.log(np.maximum(z, 1e-300)) / np.where(plain, 1.0, lam)
    return np.where(plain, z, lo + span * np.clip(u, -0.5, 1.5))
