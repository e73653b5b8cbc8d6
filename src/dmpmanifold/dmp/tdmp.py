"""Tight DMP (TDMP, the paper's ref. 38): keep a typical trajectory, refit it per start/goal.

For a new start x0' and goal g' the typical trajectory ``Y`` (start y0, goal yg) is mapped by
a linear transform ``S`` fixed by the landmarks and translated to the new start,

    Y' = x0' + (Y - y0) S^T,        with S (yg - y0) = g' - x0',

and the shape parameters are found by linear regression to ``Y'`` (the solver is fixed, so a
refit is a matrix product), then the DMP rolls out from x0' to g'.

Transforms (``transform=``):

* ``"similarity"`` (default): ``S = (|b| / |a|) R`` with ``a = yg - y0``, ``b = g' - x0'`` and
  R the minimal rotation taking a onto b (a rotation in the plane of a and b, identity on its
  orthogonal complement; exact for parallel vectors, a half turn about a fixed perpendicular
  for anti-parallel ones). In 1-D, R = sign(a b): the path is mirrored when the goal lies on
  the other side of the start. ``b = 0`` gives ``S = 0`` (the motion stays at the start).
* ``"per_axis"``: ``S = diag(b_d / a_d)``; an axis along which the typical trajectory ends
  where it started keeps scale 1 and must not be asked to move (``goal`` is refused).

Fact (exact by linearity, tested): the regression is linear in ``(Y', x0', g')`` and the
transformed targets are ``S`` times the typical ones, so the refitted weights are
``W' = S W`` and the roll-out equals ``x0' + S (typical_rollout - y0)`` -- also for velocity and
acceleration (times ``S``). :meth:`TDMP.rollout_fast` uses this for large batches.
"""

from __future__ import annotations

import math
import os
from collections import OrderedDict
from pathlib import Path
from typing import Any, Literal

import numpy as np

from .._validation import ModelFields, as_float_array, model_array
from ..errors import ModelFileError, ValidationError
from ..persistence import load_bundle, save_bundle
from .basis import DEFAULT_OVERLAP, forcing_features, phase
from .dmp import (
    DMP,
    MAX_COORDINATE,
    MAX_DIMS,
    UNITS,
    FitMethod,
    _uniform_step,
    check_times,
    demo_derivatives,
    demo_times_from_zero,
    least_squares_solver,
    read_config,
)
from .operator import (
    DEFAULT_OVERSAMPLE,
    MAX_ROLLOUT_SAMPLES,
    apply_operator,
    check_dt,
    check_rollout_fields,
    check_rollout_size,
    prepare_field_outputs,
    write_member_products,
)
from .rollout import Rollout

__all__ = ["TDMP", "TRANSFORMS", "similarity_transforms", "per_axis_transforms", "start_to_goal"]

TRANSFORMS: tuple[str, ...] = ("similarity", "per_axis")
Transform = Literal["similarity", "per_axis"]

_KIND = "TDMP"
_FORMAT_VERSION = 1
# below this |v - (u.v) u| the two directions count as parallel / anti-parallel
_PARALLEL_TOL = 1e-12
# |end - start| at or below this fraction of the path's extent counts as a closed path: the
# transform divides by it, so a round-off residue (2e-16 m of a closed circle) would scale
# the motion by ~1e15
_CLOSED_RTOL = 1e-9
#: typical roll-outs a TDMP keeps, one per (dt, tau, t_end), the least recently used dropped
#: first (the operators' caches keep 16 too)
_TYPICAL_ROLLOUTS_MAX = 16


def start_to_goal(y: np.ndarray, name: str) -> np.ndarray:
    """``y[-1] - y[0]`` of a path ``y`` (n_samples, n_dims), refused when (nearly) closed.

    Raises
    ------
    ValidationError
        ``|y[-1] - y[0]| <= 1e-9`` times the path's extent (its largest distance from
        ``y[0]``), naming ``name``: the landmark transform maps this vector onto
        ``goal - start`` and needs a direction and a length to do so.
    """
    delta = y[-1] - y[0]  # (n_dims,)
    centred = y - y[0]
    extent = math.sqrt(float(np.max(np.einsum("ij,ij->i", centred, centred))))
    reach = float(np.linalg.norm(delta))
    if not reach > _CLOSED_RTOL * extent:  # also refuses a constant path (0 > 0)
        raise ValidationError(
            f"{name} must end away from where it starts (goal == start): |end - start| = {reach:.3g} m is at most "
            f"{_CLOSED_RTOL:g} x the path's extent ({extent:.3g} m), and the landmark transform maps that "
            "start-to-goal vector onto goal - start, so it needs a non-zero one (open a closed path, "
            "or use a DMP)"
        )
    return delta


def _unit_perpendicular(u: np.ndarray) -> np.ndarray:
    """A unit vector orthogonal to each row of ``u`` (n_dims >= 2), chosen deterministically.

    Gram-Schmidt of the coordinate axis along which ``u`` is smallest, so the projection
    never cancels badly.

    Parameters
    ----------
    u : ndarray, shape (n, n_dims), unit rows

    Returns
    -------
    ndarray, shape (n, n_dims)
    """
    k = np.argmin(np.abs(u), axis=1)  # (n,)
    e = np.zeros_like(u)
    e[np.arange(u.shape[0]), k] = 1.0
    p = e - np.sum(e * u, axis=1, keepdims=True) * u
    return p / np.linalg.norm(p, axis=1, keepdims=True)


def _similarity_one_3d_floats(ax: float, ay: float, az: float, bx: float, by: float,
                              bz: float) -> tuple[float, float, float, float, float, float, float, float, float]:
    """:func:`similarity_transforms` for one 3-D pair ``a``, ``b`` given as Python floats.

    Returns the 9 entries of S row by row, as floats: the run-time adapter plans one throw at
    a time and keeps working on scalars (a 3 x 3 array would be unpacked again at once).
    Same formula, same degenerate-case handling as the batched code (tests compare).
    """
    a_norm = math.sqrt(ax * ax + ay * ay + az * az)
    return _similarity_unit_floats(ax / a_norm, ay / a_norm, az / a_norm, a_norm, bx, by, bz)


def _similarity_unit_floats(ux: float, uy: float, uz: float, a_norm: float, bx: float, by: float,
                            bz: float) -> tuple[float, float, float, float, float, float, float, float, float]:
    """:func:`_similarity_one_3d_floats` with ``a`` given as its unit vector and norm (a caller
    with a fixed ``a`` computes them once; the results are the same floats)."""
    b_norm = math.sqrt(bx * bx + by * by + bz * bz)
    if b_norm > 0.0:
        vx, vy, vz = bx / b_norm, by / b_norm, bz / b_norm
    else:
        vx = vy = vz = 0.0
    c = vx * ux + vy * uy + vz * uz
    wx, wy, wz = vx - c * ux, vy - c * uy, vz - c * uz
    d = wx * ux + wy * uy + wz * uz  # second pass: w orthogonal to u to round-off
    wx, wy, wz = wx - d * ux, wy - d * uy, wz - d * uz
    sin = math.sqrt(wx * wx + wy * wy + wz * wz)
    if sin < _PARALLEL_TOL:
        wx, wy, wz = (float(x) for x in _unit_perpendicular(np.array([[ux, uy, uz]]))[0])
        sin, c = 0.0, (1.0 if c >= 0.0 else -1.0)
    else:
        wx, wy, wz = wx / sin, wy / sin, wz / sin
    k = b_norm / a_norm
    cm1 = c - 1.0
    # S_ij = k (delta_ij + (c - 1)(u_i u_j + w_i w_j) + sin (w_i u_j - u_i w_j)): the symmetric
    # part once per pair, the antisymmetric one once with its sign (IEEE products commute and
    # x - y = -(y - x), so these are the batched code's floats; its zero diagonal adds nothing)
    xy, xz, yz = ux * uy + wx * wy, ux * uz + wx * wz, uy * uz + wy * wz
    axy, axz, ayz = sin * (wx * uy - ux * wy), sin * (wx * uz - ux * wz), sin * (wy * uz - uy * wz)
    return (k * (1.0 + cm1 * (ux * ux + wx * wx)), k * (cm1 * xy + axy), k * (cm1 * xz + axz),
            k * (cm1 * xy - axy), k * (1.0 + cm1 * (uy * uy + wy * wy)), k * (cm1 * yz + ayz),
            k * (cm1 * xz - axz), k * (cm1 * yz - ayz), k * (1.0 + cm1 * (uz * uz + wz * wz)))


def _similarity_one_3d(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """:func:`similarity_transforms` for one 3-D displacement, in scalar arithmetic.

    The run-time adapter plans one throw at a time; for a single 3-vector the vectorised
    code is all call overhead. Same formula, same degenerate-case handling (tests compare).
    """
    ax, ay, az = (float(x) for x in a)
    bx, by, bz = (float(x) for x in b)
    return np.array(_similarity_one_3d_floats(ax, ay, az, bx, by, bz)).reshape(3, 3)  # (3, 3)


def similarity_transforms(typical: np.ndarray, new: np.ndarray) -> np.ndarray:
    """``S = (|b| / |a|) R``, R the minimal rotation taking ``a = typical`` onto ``b = new``.

    With unit vectors ``u = a / |a|``, ``v = b / |b|``, ``c = u . v`` and ``w`` the unit vector
    of ``v - c u`` (so ``v = c u + sin(theta) w``, ``sin(theta) = |v - c u|``)::

        R = I + (c - 1) (u u^T + w w^T) + sin(theta) (w u^T - u w^T)

    which maps u to ``c u + sin(theta) w = v`` to round-off and is orthogonal to round-off for
    every angle (``w`` is re-orthogonalised against ``u``). When ``sin(theta) < 1e-12``
    (parallel or anti-parallel) ``w`` is any fixed perpendicular of ``u``; for anti-parallel
    vectors R is then the half turn about it. In 1-D, ``S = b / a``.

    Parameters
    ----------
    typical : ndarray, shape (n_dims,)
        ``a``, the typical displacement goal - start (non-zero).
    new : ndarray, shape (n_batch, n_dims)
        ``b``, the new displacements.

    Returns
    -------
    ndarray, shape (n_batch, n_dims, n_dims)
    """
    a = np.asarray(typical, dtype=np.float64)
    b = np.asarray(new, dtype=np.float64)
    n_batch, n_dims = b.shape
    if n_batch == 1 and n_dims == 3:
        return _similarity_one_3d(a, b[0])[None]
    a_norm = float(np.linalg.norm(a))
    if n_dims == 1:
        return (b / a[0])[:, :, None]  # (n_batch, 1, 1)
    b_norm = np.sqrt(np.einsum("bi,bi->b", b, b))  # (n_batch,)
    scale = b_norm / a_norm
    u = a / a_norm  # (n_dims,)
    v = b / np.where(b_norm > 0.0, b_norm, 1.0)[:, None]  # (n_batch, n_dims); b = 0 gives v = 0
    c = v @ u  # (n_batch,)
    w = v - c[:, None] * u
    w -= (w @ u)[:, None] * u  # second pass: w orthogonal to u to round-off
    sin = np.sqrt(np.einsum("bi,bi->b", w, w))
    degenerate = sin < _PARALLEL_TOL
    if np.any(degenerate):
        perp = _unit_perpendicular(u[None, :])[0]
        w[degenerate] = perp
        sin[degenerate] = 0.0
        c[degenerate] = np.where(c[degenerate] >= 0.0, 1.0, -1.0)  # exactly +-1
    w[~degenerate] /= sin[~degenerate, None]
    uu = np.outer(u, u)  # (n_dims, n_dims)
    ww = w[:, :, None] * w[:, None, :]  # (n_batch, n_dims, n_dims)
    wu = w[:, :, None] * u[None, None, :]
    R = np.eye(n_dims) + (c - 1.0)[:, None, None] * (uu + ww) + sin[:, None, None] * (wu - wu.transpose(0, 2, 1))
    return scale[:, None, None] * R


def _similarity_one(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """:func:`similarity_transforms` for one vector pair (n_dims >= 2), in scalar arithmetic.

    The same formula, written with Python floats: for one pair (the run-time case) the
    dozens of tiny NumPy calls of the batched version cost more than the arithmetic.
    """
    av, bv = a.tolist(), b.tolist()
    a_norm = math.sqrt(sum(x * x for x in av))
    b_norm = math.sqrt(sum(x * x for x in bv))
    if b_norm == 0.0:
        return np.zeros((len(av), len(av)))
    u = [x / a_norm for x in av]
    v = [x / b_norm for x in bv]
    c = sum(x * y for x, y in zip(u, v))
    w = [y - c * x for x, y in zip(u, v)]
    cw = sum(x * y for x, y in zip(u, w))
    w = [y - cw * x for x, y in zip(u, w)]
    sin = math.sqrt(sum(x * x for x in w))
    if sin < _PARALLEL_TOL:  # rare: reuse the batched branch
        return similarity_transforms(a, b[None])[0]
    w = [x / sin for x in w]
    k = b_norm / a_norm
    cm1 = c - 1.0
    n = len(av)
    S = [
        [k * ((i == j) + cm1 * (u[i] * u[j] + w[i] * w[j]) + sin * (w[i] * u[j] - u[i] * w[j])) for j in range(n)]
        for i in range(n)
    ]
    return np.array(S)


def per_axis_transforms(typical: np.ndarray, new: np.ndarray, *, tol: float = 1e-9) -> np.ndarray:
    """``S = diag(b_d / a_d)``; axes with ``|a_d| <= tol |a|`` keep scale 1.

    Raises
    ------
    ValidationError
        When such an axis is asked to move (``|b_d| > tol |a|``): the typical trajectory gives
        no displacement to scale there (naming ``goal``).

    Returns
    -------
    ndarray, shape (n_batch, n_dims, n_dims)
    """
    a = np.asarray(typical, dtype=np.float64)
    b = np.asarray(new, dtype=np.float64)
    ref = tol * float(np.linalg.norm(a))
    flat = np.abs(a) <= ref  # (n_dims,)
    if np.any(np.abs(b[:, flat]) > ref):
        axes = np.flatnonzero(flat).tolist()
        raise ValidationError(
            f"goal must equal start along axis/axes {axes} for transform='per_axis': "
            "the typical trajectory does not move along them (use transform='similarity')"
        )
    ratio = np.where(flat, 1.0, b / np.where(flat, 1.0, a))  # (n_batch, n_dims)
    S = np.zeros(b.shape + (b.shape[1],))
    idx = np.arange(b.shape[1])
    S[:, idx, idx] = ratio
    return S


class TDMP:
    """Tight DMP: a typical trajectory plus a fixed regression, refit for each start/goal.

    Parameters
    ----------
    times : array_like, shape (n_samples,)
        Strictly increasing sample times of the typical trajectory [s] (uniform for the
        default ``method="trajectory"``).
    typical_positions : array_like, shape (n_samples, n_dims)
        The typical trajectory [m]; its first/last samples are the typical start/goal and
        must differ by more than 1e-9 times the path's extent (a closed path is refused).
    transform : {"similarity", "per_axis"}
        How landmarks map the typical trajectory (see the module docstring).
    n_basis, K, D, tau, eps, ridge, overlap, method, oversample
        As for :class:`~dmpmanifold.dmp.dmp.DMP`. ``tau=None``: the typical duration.

    Attributes
    ----------
    dmp : DMP
        The DMP fitted to the typical trajectory (its weights are the typical ``W``).
    """

    def __init__(
        self,
        times: Any,
        typical_positions: Any,
        transform: Transform = "similarity",
        n_basis: int = 30,
        K: float = 150.0,
        D: float = 24.9,
        tau: float | None = None,
        *,
        eps: float | None = None,
        ridge: float = 0.0,
        overlap: float = DEFAULT_OVERLAP,
        method: FitMethod = "trajectory",
        oversample: int = DEFAULT_OVERSAMPLE,
    ) -> None:
        if transform not in TRANSFORMS:
            raise ValidationError(f"transform must be one of {TRANSFORMS}, got {transform!r}")
        y = as_float_array(typical_positions, "typical_positions", ndim=2, min_len=2, max_abs=MAX_COORDINATE)
        t = check_times(times, y.shape[0])
        self._transform = str(transform)
        self.dmp = DMP(
            y.shape[1], n_basis, K, D, tau, eps, ridge, overlap=overlap, method=method, oversample=oversample
        )
        if self.dmp.method == "forcing" and y.shape[0] < 3:
            # TDMP takes no derivatives: its forcing refit differentiates the typical trajectory
            raise ValidationError(
                f"typical_positions has {y.shape[0]} samples: method='forcing' differentiates them "
                "(2nd-order finite differences) and needs at least 3"
            )
        try:
            # the times as given: their dtype sets the uniformity tolerance of the fit; a
            # TimePrecisionWarning names the line that called TDMP(...)
            self.dmp._fit(times, y, stacklevel=3)
        except ValidationError as exc:
            raise ValidationError(str(exc).replace("positions", "typical_positions", 1)) from None
        if self.dmp.method == "forcing":
            # the times the forcing fit of self.dmp used (t - t[0], or the uniform grid that
            # absolute timestamps or float32 times round from): the refits then differentiate
            # the same grid, and an identity transform gives back the typical weights
            steps = t[1:] - t[:-1]
            self._times = demo_times_from_zero(times, t, float(steps.min()), float(steps.max()))
        else:
            self._times = t - t[0]  # (n_samples,)
            steps = self._times[1:] - self._times[:-1]
            try:
                _uniform_step(float(self._times[-1]), t.shape[0], float(steps.min()), float(steps.max()))
            except ValidationError:
                # uniform only to the float precision of the times given (absolute timestamps,
                # float32), which the fit accepted: keep the grid they stand for, with the
                # fit's duration as its last time, so the regression and a saved copy see
                # uniform times
                self._times = np.linspace(0.0, float(self._times[-1]), t.shape[0])
        self._typical = y.copy()  # (n_samples, n_dims)
        self._delta = start_to_goal(y, "typical_positions")  # (n_dims,)
        # relative to the start, transposed: the refit works on (n_dims, n_samples) rows,
        # which keeps every product a well-shaped GEMM.
        self._centred_T = np.ascontiguousarray((y - y[0]).T)  # (n_dims, n_samples)
        for arr in (self._times, self._typical, self._delta, self._centred_T):
            arr.setflags(write=False)
        self._prepare_regression()
        self._typical_rollouts: OrderedDict[tuple[float, float, float | None],
                                            tuple[Rollout, np.ndarray, np.ndarray, np.ndarray]] = OrderedDict()

    def _prepare_regression(self) -> None:
        """Precompute the fixed linear map from a transformed trajectory to weights."""
        dmp, t, y = self.dmp, self._times, self._typical
        duration = float(t[-1])
        if dmp.method == "trajectory":
            op = dmp._demo_operator(t)
            L = dmp._cached_solver(op)  # (n_basis, n_samples)
            self._LT = np.ascontiguousarray(L.T)  # (n_samples, n_basis)
            self._L_g = L @ np.asarray(op.P_pos[:, 1])  # (n_basis,): image of the goal column
        else:
            s = phase(t, duration, dmp.eps)
            L = least_squares_solver(forcing_features(s, dmp.centres, dmp.widths), dmp.ridge)
            vel, acc = demo_derivatives(t, y)
            # Differentiation is linear, so the transformed trajectory's derivatives are
            # S times the typical ones: keep these instead of re-differencing every refit.
            self._LT = np.ascontiguousarray(L.T)  # (n_samples, n_basis)
            self._phase = s
            self._vel_T = np.ascontiguousarray(vel.T)  # (n_dims, n_samples)
            self._acc_T = np.ascontiguousarray(acc.T)

    # ---------------------------------------------------------------- properties

    transform = property(lambda self: self._transform, doc="Landmark transform kind.")
    times = property(lambda self: self._times, doc=(
        "Typical sample times from 0 [s], (n_samples,); for times uniform only to their float precision "
        "(absolute timestamps, float32), the uniform grid they stand for."))
    typical_positions = property(lambda self: self._typical, doc="Typical trajectory, (n_samples, n_dims).")
    n_dims = property(lambda self: self.dmp.n_dims)
    tau = property(lambda self: self.dmp.tau, doc="Execution time constant [s].")

    @property
    def typical_start(self) -> np.ndarray:
        return self._typical[0].copy()

    @property
    def typical_goal(self) -> np.ndarray:
        return self._typical[-1].copy()

    @property
    def typical_weights(self) -> np.ndarray:
        """Weights fitted to the typical trajectory, (n_dims, n_basis)."""
        return self.dmp.weights_.copy()

    # ---------------------------------------------------------------- run time

    def _landmarks(self, start: Any, goal: Any) -> tuple[np.ndarray, np.ndarray, bool]:
        # Fast path for one start/goal pair (the run-time case); anything unusual goes
        # through the full checks, which name the offending argument.
        if (isinstance(start, np.ndarray) and isinstance(goal, np.ndarray) and start.shape == goal.shape == (self.n_dims,)
                and start.dtype.kind == goal.dtype.kind == "f"):
            pair = np.array((start, goal), dtype=np.float64)  # (2, n_dims)
            if (np.abs(pair) <= MAX_COORDINATE).all():  # also False for NaN
                return pair[:1], pair[1:], False
        x0 = as_float_array(start, "start", ndim=(1, 2), last_dim=self.n_dims, max_abs=MAX_COORDINATE)
        g = as_float_array(goal, "goal", ndim=(1, 2), last_dim=self.n_dims, max_abs=MAX_COORDINATE)
        batch = x0.ndim == 2 or g.ndim == 2
        try:
            x0b, gb = np.broadcast_arrays(np.atleast_2d(x0), np.atleast_2d(g))
        except ValueError:
            raise ValidationError(f"batch sizes of start {x0.shape} and goal {g.shape} do not match") from None
        return np.array(x0b), np.array(gb), batch

    def _transforms(self, x0: np.ndarray, g: np.ndarray) -> np.ndarray:
        b = g - x0  # (n_batch, n_dims)
        if self._transform == "similarity":
            if b.shape[0] == 1 and self.n_dims not in (1, 3):
                S = _similarity_one(self._delta, b[0])[None]
            else:  # one 3-D pair goes to _similarity_one_3d: the same floats in 5 us, not 12
                S = similarity_transforms(self._delta, b)
        else:
            S = per_axis_transforms(self._delta, b)
        # |goal - start| / |typical displacement| can exceed float64 even for bounded inputs
        if not (np.abs(S) <= MAX_COORDINATE).all():
            raise ValidationError(
                "goal - start is too large against the typical displacement: the transform "
                f"overflows (|goal - start| up to {float(np.max(np.abs(b))):.3g})"
            )
        return S

    def transform_matrices(self, start: Any, goal: Any) -> np.ndarray:
        """The landmark transforms S with ``S (typical_goal - typical_start) = goal - start``.

        Parameters
        ----------
        start, goal : array_like, shape (n_dims,) or (n_batch, n_dims)

        Returns
        -------
        ndarray, shape (n_dims, n_dims) or (n_batch, n_dims, n_dims)
        """
        x0, g, batch = self._landmarks(start, goal)
        S = self._transforms(x0, g)
        return S if batch else S[0]

    def transformed_trajectory(self, start: Any, goal: Any) -> np.ndarray:
        """``Y' = start + (Y - y0) S^T``, shape (n_samples, n_dims) or (n_batch, n_samples, n_dims)."""
        x0, g, batch = self._landmarks(start, goal)
        Yp = self._transformed_T(x0, self._transforms(x0, g)).transpose(0, 2, 1)
        return Yp if batch else Yp[0]

    def fit_weights(self, start: Any, goal: Any) -> np.ndarray:
        """Refit: regress the shape parameters on the transformed typical trajectory.

        Returns
        -------
        ndarray, shape (n_dims, n_basis) or (n_batch, n_dims, n_basis)
            Equal to ``S @ typical_weights`` to round-off (a property, not a shortcut taken).
        """
        x0, g, batch = self._landmarks(start, goal)
        W = self._refit(x0, g, self._transforms(x0, g))
        return W if batch else W[0]

    def _transformed_T(self, x0: np.ndarray, S: np.ndarray) -> np.ndarray:
        """``Y'^T = x0' + S (Y - y0)^T``, shape (n_batch, n_dims, n_samples)."""
        return x0[:, :, None] + S @ self._centred_T

    def _refit(self, x0: np.ndarray, g: np.ndarray, S: np.ndarray) -> np.ndarray:
        # The transformed trajectory relative to its start, Y' - x0' = (Y - y0) S^T, is
        # formed directly: the regression below is translation invariant, and skipping the
        # offset avoids cancelling the (large) image of x0' under L.
        RT = S @ self._centred_T  # (n_batch, n_dims, n_samples)
        dg = S @ self._delta  # transformed typical goal - start, = g - x0 to round-off
        if self.dmp.method == "trajectory":
            # w_d = L (y'_d - P_x0 x0'_d - P_g g'_d) = L (y'_d - x0'_d) - (L P_g)(g'_d - x0'_d)
            # because P_x0 + P_g = 1 at every sample.
            W = np.matmul(RT, self._LT)  # (n_batch, n_dims, n_basis)
            W -= dg[:, :, None] * self._L_g
            return W
        dmp = self.dmp
        tau = float(self._times[-1])
        # forcing_targets of the transformed trajectory, written in the transposed layout:
        # f = (tau^2 a' + D tau v') / K - (g' - y') + (g' - x0') s
        FT = (
            (tau**2 * (S @ self._acc_T) + dmp.D * tau * (S @ self._vel_T)) / dmp.K
            - (dg[:, :, None] - RT)
            + dg[:, :, None] * self._phase
        )  # (n_batch, n_dims, n_samples)
        return np.matmul(FT, self._LT)  # (n_batch, n_dims, n_basis)

    def rollout(
        self, start: Any, goal: Any, dt: float = 0.001, tau: float | None = None, *, t_end: float | None = None
    ) -> Rollout:
        """Refit the weights for ``start``/``goal`` and roll out exactly.

        Parameters
        ----------
        start, goal : array_like, shape (n_dims,) or (n_batch, n_dims)
        dt : float
            Sample period [s].
        tau : float, optional
            Time constant [s]; default :attr:`tau`.
        t_end : float, optional
            Last sample time [s]; default tau.

        Returns
        -------
        Rollout
            Arrays (n_steps, n_dims) or (n_batch, n_steps, n_dims).
        """
        x0, g, batch = self._landmarks(start, goal)
        W = self._refit(x0, g, self._transforms(x0, g))
        op = self.dmp.rollout_operator(dt, tau, t_end)
        theta = np.concatenate((x0[:, :, None], g[:, :, None], W), axis=2)  # (n_batch, n_dims, 2 + n_basis)
        r = apply_operator(op, theta)
        return r if batch else r[0]

    def _typical_entry(self, dt: float, tau: float | None,
                       t_end: float | None) -> tuple[Rollout, np.ndarray, np.ndarray, np.ndarray]:
        """Cached typical roll-out, its fast-path operator rows and the three side by side."""
        # the checks of DMP.rollout before the cache is consulted: float() would take "1" or
        # True and raise a bare TypeError for None (a plain float costs one type test)
        dt = check_dt(dt)
        tau = self.tau if tau is None else check_dt(tau, "tau")
        t_end = None if t_end is None else check_dt(t_end, "t_end")
        key = (dt, tau, t_end)
        entry = self._typical_rollouts.get(key)
        if entry is not None:
            # a hit becomes the most recently used: a hot (dt, tau) among 16 others stays cached
            self._typical_rollouts.move_to_end(key)
        else:
            r = self.dmp.rollout(self._typical[0], self._typical[-1], dt, tau, t_end=t_end)
            r = Rollout(r.t, np.ascontiguousarray(r.position), np.ascontiguousarray(r.velocity),
                        np.ascontiguousarray(r.acceleration))
            # rows [(x - y0)^T; 1] for the position (the 1 carries the new start) and
            # [v^T], [a^T]: a member's motion is then one small-K product, see rollout_fast
            A_pos = np.vstack([(r.position - self._typical[0]).T, np.ones((1, r.n_steps))])  # (n_dims + 1, n_steps)
            A_der = np.ascontiguousarray(np.stack([r.velocity.T, r.acceleration.T]))  # (2, n_dims, n_steps)
            # [A_pos | A_der, with a zero row against the start]: one motion is one product
            # [S | x0] @ this and one allocation (rollout_fast); x0 * 0 adds nothing
            zeros = np.zeros((1, r.n_steps))
            A_all = np.ascontiguousarray(np.hstack([A_pos, np.vstack([A_der[0], zeros]),
                                                    np.vstack([A_der[1], zeros])]))  # (n_dims + 1, 3 n_steps)
            for arr in (r.position, r.velocity, r.acceleration, A_pos, A_der, A_all):
                arr.setflags(write=False)
            entry = (r, A_pos, A_der, A_all)
            if len(self._typical_rollouts) >= _TYPICAL_ROLLOUTS_MAX:
                # a task whose tau is a meta parameter (the strike's tau_s) asks for a new tau
                # every plan: unbounded, the cache grew by ~0.1 MB a plan (1 s at 2 ms) for good
                self._typical_rollouts.popitem(last=False)  # the least recently used
            self._typical_rollouts[key] = entry
        return entry

    def typical_rollout(self, dt: float = 0.001, tau: float | None = None, *, t_end: float | None = None) -> Rollout:
        """Roll-out of the typical weights from the typical start to the typical goal (read-only; cached,
        the 16 ``(dt, tau, t_end)`` used last: a 17th drops the least recently used)."""
        return self._typical_entry(dt, tau, t_end)[0]

    def rollout_fast(
        self, start: Any, goal: Any, dt: float = 0.001, tau: float | None = None, *, t_end: float | None = None,
        fields: Any = None, dtype: Any = None, out: Any = None,
    ) -> Rollout:
        """``start + S (typical_rollout - typical_start)``: equal to :meth:`rollout` (linearity).

        Velocity and acceleration are ``S`` times the typical ones. Skips the refit and costs
        ``n_dims + 1`` products per sample and dimension (memory-bound); meant for large
        batches (the throwing data sets).

        ``fields``, ``dtype`` and ``out`` are those of :meth:`DMP.rollout`: only the named
        quantities, in float64 or float32, into C-contiguous (or the caller's) arrays of the
        result's shape; without them the result is the full float64 roll-out, as
        :meth:`DMP.rollout` gives it.
        """
        x0, g, batch = self._landmarks(start, goal)
        S = self._transforms(x0, g)  # (n_batch, n_dims, n_dims)
        typ, A_pos, A_der, A_all = self._typical_entry(dt, tau, t_end)
        n_batch, n_dims = x0.shape
        n_steps = typ.n_steps
        if fields is not None or dtype is not None or out is not None:
            idx = (0, 1, 2) if fields is None else check_rollout_fields(fields)
            shape = ((n_batch,) if batch else ()) + (n_steps, n_dims)
            arrays, _ = prepare_field_outputs(out, idx, shape, dtype, n_batch * n_dims, n_steps)
            quantities: list[np.ndarray | None] = [None, None, None]
            for k, arr in zip(idx, arrays):
                target = arr.reshape(n_batch, n_steps, n_dims)
                if k == 0:  # [S | x0] against [(x - y0)^T; 1]
                    write_member_products(np.concatenate([S, x0[:, :, None]], axis=2), A_pos, target)
                else:
                    write_member_products(S, A_der[k - 1], target)
                quantities[k] = arr
            return Rollout(typ.t, *quantities)
        if not batch:  # one motion (the run-time case): one product, one allocation
            return self._rollout_one(x0, S[0], typ, A_all)
        check_rollout_size(n_batch * n_dims, n_steps)
        M = np.concatenate([S, x0[:, :, None]], axis=2).reshape(n_batch * n_dims, n_dims + 1)
        pos = (M @ A_pos).reshape(n_batch, n_dims, n_steps).swapaxes(1, 2)  # (n_batch, n_steps, n_dims)
        der = np.matmul(S.reshape(n_batch * n_dims, n_dims)[None], A_der)  # (2, n_batch * n_dims, n_steps)
        der = der.reshape(2, n_batch, n_dims, n_steps).swapaxes(-1, -2)
        r = Rollout(typ.t, pos, der[0], der[1])
        return r if batch else r[0]

    @staticmethod
    def _rollout_one(x0: np.ndarray, S: np.ndarray, typ: Rollout, A_all: np.ndarray) -> Rollout:
        """One motion ``start + S (typical - typical_start)``: ``[S | x0] @ A_all``, one allocation.

        ``x0`` (1, n_dims), ``S`` (n_dims, n_dims); ``typ`` and ``A_all`` from ``_typical_entry``.
        """
        n_steps = typ.n_steps
        out = np.concatenate([S, x0.T], axis=1) @ A_all  # (n_dims, 3 n_steps)
        return Rollout(typ.t, out[:, :n_steps].T, out[:, n_steps : 2 * n_steps].T, out[:, 2 * n_steps :].T)

    def adapt(self, start: Any, goal: Any, dt: float = 0.001,
              tau: float | None = None) -> tuple[np.ndarray, np.ndarray, Rollout]:
        """One new start and goal: the transform, the refit weights and the motion, from one ``S``.

        ``S`` with ``S (typical_goal - typical_start) = goal - start``, ``W' = S W_typ`` (what
        :meth:`fit_weights` gives, to round-off) and ``start + S (typical_rollout -
        typical_start)`` (:meth:`rollout_fast`): the same arrays as :meth:`transform_matrices`,
        ``S @ typical_weights`` and :meth:`rollout_fast` give, for a caller that needs all
        three (a run-time adapter), computing ``S`` once rather than once per call.

        Parameters
        ----------
        start, goal : array_like, shape (n_dims,)
            One pair; batches go to :meth:`rollout_fast`.
        dt, tau : float
            As :meth:`rollout_fast`.

        Returns
        -------
        S : ndarray, shape (n_dims, n_dims)
        weights : ndarray, shape (n_dims, n_basis)
        motion : Rollout
            Position, velocity and acceleration, each (n_steps, n_dims).
        """
        x0, g, batch = self._landmarks(start, goal)
        if batch:
            raise ValidationError(f"adapt takes one start and one goal of shape ({self.n_dims},); "
                                  "rollout_fast takes batches")
        S = self._transforms(x0, g)[0]  # (n_dims, n_dims)
        typ, _, _, A_all = self._typical_entry(dt, tau, None)
        return S, S @ self.dmp.weights_, self._rollout_one(x0, S, typ, A_all)

    # ---------------------------------------------------------------- persistence

    def save(self, path: str | os.PathLike) -> Path:
        """Save the typical trajectory and configuration (kind "TDMP", format_version 1)."""
        d = self.dmp
        meta = {
            "transform": self._transform,
            "n_basis": d.n_basis,
            "K": d.K,
            "D": d.D,
            "tau": d._tau,
            "eps": d.eps,
            "ridge": d.ridge,
            "overlap": d.overlap,
            "method": d.method,
            "oversample": d.oversample,
            "units": dict(UNITS),
        }
        return save_bundle(path, _KIND, _FORMAT_VERSION, meta, {"times": self._times, "typical_positions": self._typical})

    @classmethod
    def load(cls, path: str | os.PathLike) -> "TDMP":
        """Load a TDMP saved by :meth:`save` (refits the typical weights)."""
        meta, arrays, _ = load_bundle(path, _KIND, _FORMAT_VERSION)
        f = ModelFields(meta, path)
        transform = f.choice("transform", TRANSFORMS)
        config = read_config(f)
        times = model_array(arrays, "times", path, (None,), minimum=0.0, maximum=MAX_COORDINATE)
        n = times.shape[0]
        if not 2 <= n <= MAX_ROLLOUT_SAMPLES:
            raise ModelFileError(f"{path}: array 'times' must hold 2..{MAX_ROLLOUT_SAMPLES:,} samples, got {n:,}")
        typical = model_array(arrays, "typical_positions", path, (n, None),
                              minimum=-MAX_COORDINATE, maximum=MAX_COORDINATE)
        if not 1 <= typical.shape[1] <= MAX_DIMS:
            raise ModelFileError(f"{path}: array 'typical_positions' must have 1..{MAX_DIMS} columns")
        if times[0] != 0.0:
            raise ModelFileError(f"{path}: array 'times' must start at 0 (save stores them from 0)")
        try:
            return cls(times, typical, transform, **config)
        except ValidationError as exc:
            raise ModelFileError(f"{path}: inconsistent TDMP file ({exc})") from None
