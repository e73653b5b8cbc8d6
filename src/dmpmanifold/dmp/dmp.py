"""Dynamic movement primitive, Hoffmann et al. 2009 form (paper Eq. 1-2) with time constant tau.

    tau dv/dt = K (g - x) - D v - K (g - x0) s + K f(s)
    tau dx/dt = v
    tau ds/dt = -eps s
    f(s) = s sum_i psi_i(s) w_i / sum_i psi_i(s),     psi_i(s) = exp(-b_i (s - c_i)^2)

``v`` is the tau-scaled velocity: the physical velocity is ``v / tau`` and the physical
acceleration ``(dv/dt) / tau``; :class:`~dmpmanifold.dmp.rollout.Rollout` reports physical ones.

The numerics are pure functions (:func:`forcing_targets`, :func:`least_squares_solver`,
:func:`trajectory_solver`, ...) plus the roll-out operator of :mod:`dmpmanifold.dmp.operator`;
:class:`DMP` only holds the configuration (meta parameters K, D, eps, tau, the basis) apart
from what a fit learns (the shape parameters ``weights_`` and the demo's ``start_``, ``goal_``).

Time scaling: the equations only see ``t / tau``, so weights learned from a demo of duration
T (fitted with tau = T) replay the same path in any other tau, stretched in time.
"""

from __future__ import annotations

import math
import os
import warnings
from functools import lru_cache
from pathlib import Path
from typing import Any, Literal

import numpy as np

from .._blas import single_thread
from .._validation import (
    ModelFields,
    as_float_array,
    as_float_array_fast,
    check_size,
    distinct_numbers,
    model_array,
    nonnegative_float,
    positive_float,
    positive_float_fast,
    positive_int,
)
from ..errors import ModelFileError, TimePrecisionWarning, ValidationError
from ..persistence import load_bundle, save_bundle
from .basis import (
    DEFAULT_EPS,
    DEFAULT_OVERLAP,
    MAX_BASIS_FUNCTIONS,
    MAX_PHASE,
    basis_centres,
    basis_widths,
    forcing_features,
    phase,
)
from .operator import (
    DEFAULT_OVERSAMPLE,
    MAX_OPERATOR_ENTRIES,
    MAX_ROLLOUT_SAMPLES,
    RolloutOperator,
    _cached as _operator_cache,
    apply_operator,
    apply_operator_fields,
    apply_operator_shared_weights,
    check_dt,
    check_rollout_fields,
    rollout_operator,
    stack_parameters,
    use_matvec,
)
from .rollout import Rollout

__all__ = [
    "DMP",
    "DEFAULT_TAU",
    "PrimitiveGains",
    "FIT_METHODS",
    "MAX_COORDINATE",
    "MAX_DIMS",
    "MAX_OVERSAMPLE",
    "read_config",
    "check_times",
    "demo_derivatives",
    "demo_times_from_zero",
    "forcing_targets",
    "least_squares_solver",
    "trajectory_solver",
    "trajectory_residual",
]

#: the paper's time constant [s]; used by an unfitted DMP created without tau.
DEFAULT_TAU: float = 5.0
FIT_METHODS: tuple[str, ...] = ("trajectory", "forcing")
FitMethod = Literal["trajectory", "forcing"]
#: largest |value| of a position, start, goal or weight: squares and the products of a
#: roll-out stay finite in float64 below it (a 1e300 goal used to give NaN silently).
MAX_COORDINATE: float = 1e150
#: most position dimensions of a DMP.
MAX_DIMS: int = 1_000

_KIND = "DMP"
_FORMAT_VERSION = 1
# relative deviation of sample spacing still accepted as uniform by method="trajectory"
_UNIFORM_RTOL = 1e-6
# ... plus this many float spacings (eps of the times' dtype x max |t|): each step is the
# difference of two rounded times, so absolute timestamps (1.7e9 s in float64, spacing
# 2.4e-7 s) or float32 times (spacing 4.8e-7 s at 5 s) of a uniform demo vary by up to about
# one such spacing from step to step
_UNIFORM_EPS_STEPS = 4.0
# ... but at most this fraction of the step: times stored more coarsely than that (float32
# at 1000 s has a spacing of 6e-5 s, 6 % of a 1 ms step) cannot show that the demo was
# sampled uniformly, and would let real jitter through
_UNIFORM_MAX_ROUNDING = 1e-2
# a derivative-based fit warns when times it differentiates as they are (no grid) are stored
# more coarsely than this fraction of their smallest step (why: demo_times_from_zero)
_ROUNDING_WARN = 1e-3
_EPS64 = float(np.finfo(np.float64).eps)


# --------------------------------------------------------------------------- pure functions


def check_times(times: Any, n_samples: int | None = None, *, name: str = "times") -> np.ndarray:
    """Validate sample times: 1-D, finite, strictly increasing (and ``n_samples`` long).

    Returns
    -------
    ndarray, shape (n_samples,)
    """
    t = as_float_array(times, name, ndim=1, min_len=2, max_abs=MAX_COORDINATE)
    if n_samples is not None and t.shape[0] != n_samples:
        raise ValidationError(f"{name} has {t.shape[0]} samples, positions has {n_samples}")
    if np.any(np.diff(t) <= 0.0):
        raise ValidationError(f"{name} must be strictly increasing")
    return t


def _time_precision(times: Any, t: np.ndarray) -> float:
    """How far a step of uniformly sampled ``times`` can stray from their mean step by rounding [s].

    ``_UNIFORM_EPS_STEPS`` float spacings at the largest ``|t|``, with the machine epsilon of
    the dtype ``times`` arrived in (float64 for lists and integer arrays).

    Parameters
    ----------
    times : array_like
        The sample times as the caller gave them (only their dtype is read).
    t : ndarray, shape (n_samples,)
        The same times as float64, increasing (:func:`check_times`).
    """
    dtype = getattr(times, "dtype", None)
    # float64 (and lists, integers) without a finfo lookup: this runs on every fit
    narrow = isinstance(dtype, np.dtype) and dtype.kind == "f" and dtype.itemsize < 8
    eps = float(np.finfo(dtype).eps) if narrow else _EPS64
    return _UNIFORM_EPS_STEPS * eps * max(abs(float(t[0])), abs(float(t[-1])))


def demo_derivatives(times: np.ndarray, positions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Velocity and acceleration of a demo by second-order finite differences.

    ``np.gradient`` with ``edge_order=2`` (central inside, one-sided 2nd order at the ends),
    valid for non-uniform times; the acceleration differentiates the velocity again.

    Returns
    -------
    velocities, accelerations : ndarray, shape (n_samples, n_dims)
    """
    vel = np.gradient(positions, times, axis=0, edge_order=2)
    acc = np.gradient(vel, times, axis=0, edge_order=2)
    return vel, acc


def _uniform_step(duration: float, n: int, step_min: float, step_max: float, precision: float = 0.0) -> float:
    """The step ``duration / (n - 1)`` of uniformly sampled times, or raise if they are not.

    Accepted: every step within ``1e-6 dt + min(precision, 0.01 dt)`` of ``dt``
    (``precision`` from :func:`_time_precision`: the rounding of the stored times).

    Parameters
    ----------
    duration : float
        ``t[-1] - t[0]`` in float64 [s].
    n : int
        Number of samples.
    step_min, step_max : float
        Smallest and largest step [s].
    precision : float
        Rounding allowance [s], default 0.

    Returns
    -------
    float
        ``dt`` [s].

    Raises
    ------
    ValidationError
        Steps farther from ``dt``; the message says when the times' float precision is the
        cause.
    """
    dt = duration / (n - 1)
    # = max |step - dt| over the steps, exactly: rounding is monotonic, so the extreme
    # differences are those of the extreme steps
    deviation = max(step_max - dt, dt - step_min)
    if deviation > _UNIFORM_RTOL * dt + min(precision, _UNIFORM_MAX_ROUNDING * dt):
        hint = ""
        if precision >= _UNIFORM_RTOL * dt:  # rounding of the stored times matters at this dt
            hint = (f"; the times are stored only to about {precision / _UNIFORM_EPS_STEPS:.2g} s (float precision "
                    "at their magnitude): store them in float64 and from 0 (times - times[0])")
        raise ValidationError(
            f"times must be uniformly sampled for method='trajectory': a step differs from the mean step "
            f"{dt:.6g} s by {deviation:.3g} s{hint} (resample the demo, or use method='forcing')"
        )
    return dt


def demo_times_from_zero(times: Any, t: np.ndarray, step_min: float, step_max: float, *,
                         stacklevel: int | None = None) -> np.ndarray:
    """The demo's sample times from 0 [s], as the derivative-based fits use them.

    ``t - t[0]``, except for times that are stored more coarsely than float64 times from 0
    would be (absolute timestamps such as 1.7e9 s, float32) and uniform to that precision,
    the test of :func:`_uniform_step` that ``method="trajectory"`` makes: those stand for the
    uniform grid ``np.linspace(0, t[-1] - t[0], n)``, which is returned instead. Their
    steps differ from the true step by up to one float spacing (2.4e-7 s at 1.7e9 s, 2.4e-4
    of a 1 ms step), and the finite differences divide by the steps: the velocities and
    accelerations, hence the forcing weights, would carry that rounding (~1e-4 relative per
    sample; at 1.7e9 s and 1 kHz the weights were 8e-8 of the largest off, a small one 5e-4
    of itself) instead of the round-off of the same demo timed from 0. The grid's own
    duration is off by at most one spacing, which the fit does not feel: the forcing targets
    (``tau^2 a + D tau v``) and the phase ``s(t / tau)`` are invariant under scaling time,
    and tau is the demo's duration.

    Float64 times from 0 (and any other times at least as finely stored) are never snapped:
    ``t - t[0]`` of them is what the fits always used, to the bit.

    Times that are not snapped but stored coarsely (non-uniform ones, or ones too coarse to
    show that they are uniform, e.g. float32 at 1000 s: spacing 6e-5 s, 6 % of a 1 ms step)
    are differentiated as they are, and their rounding enters the weights. With
    ``stacklevel`` this function then warns (:class:`~dmpmanifold.errors.TimePrecisionWarning`)
    when that rounding, ``eps * max |t|`` (``eps`` of the times' dtype: the float spacing at
    their magnitude, to a factor 2), exceeds 1e-3 of the smallest step. Why that bound: a step
    is the difference of two rounded times, so it is off by up to that fraction of itself; the
    velocities carry the relative error and the accelerations its difference quotient.
    Measured on the 5 s, 1 kHz arc (:func:`~dmpmanifold.dmp.demos.minimum_jerk_arc`), with
    1e-5 s to 1e-4 s of timing jitter: below the bound (float32 from 0, 6e-4; float64 at
    1.7e9 s, 3.8e-4) the weights moved by 6e-4 to 9e-3 of the largest and the roll-out by 1e-6
    to 1e-5 m, within the fit's own reproduction error of that demo (1.8e-5 m); at 3e-3
    (float32 at 20 s) by 8e-6 to 1.4e-4 m; at 0.12 (float32 at 1000 s) by 0.75 to 5 mm. Below
    the bound are float64 epoch timestamps (1.7e9 s) up to 2.6 kHz and float32 times from 0
    up to 8 s at 1 kHz. Times stored no more coarsely than float64 from 0 never warn (they are
    as precise as times can be passed). The warning changes no number.

    Parameters
    ----------
    times : array_like
        The sample times as the caller gave them (only their dtype is read).
    t : ndarray, shape (n_samples,)
        The same times as float64, strictly increasing.
    step_min, step_max : float
        Smallest and largest of ``t[1:] - t[:-1]`` [s].
    stacklevel : int, optional
        Warn as above, attributing the warning this many frames above the caller (1: the
        caller itself, as for :func:`warnings.warn`); None (default): never warn (for callers
        that do not differentiate the times, or that have warned already).

    Returns
    -------
    ndarray, shape (n_samples,)
        Times from 0 [s], a new array.
    """
    n = t.shape[0]
    duration = float(t[-1] - t[0])
    precision = _time_precision(times, t)
    # the rounding of float64 times from 0 (t[0] = 0, so max |t| = duration): times stored no
    # more coarsely keep their own values, rounding cannot have moved them off a grid
    if precision > _UNIFORM_EPS_STEPS * _EPS64 * duration:
        dt = duration / (n - 1)
        deviation = max(step_max - dt, dt - step_min)  # as in _uniform_step
        if deviation <= _UNIFORM_RTOL * dt + min(precision, _UNIFORM_MAX_ROUNDING * dt):
            return np.linspace(0.0, duration, n)
        rounding = precision / _UNIFORM_EPS_STEPS
        if stacklevel is not None and rounding > _ROUNDING_WARN * step_min:
            dtype = getattr(times, "dtype", None)  # the dtype whose eps _time_precision used
            narrow = isinstance(dtype, np.dtype) and dtype.kind == "f" and dtype.itemsize < 8
            kind = dtype.name if narrow else "float64"
            warnings.warn(
                f"times ({kind}, {t[0]:.10g} s to {t[-1]:.10g} s) are stored only to about {rounding:.2g} s, "
                f"{rounding / step_min:.2g} of their smallest step {step_min:.3g} s (more than {_ROUNDING_WARN:g}): "
                "the finite-difference velocities and accelerations, hence the fitted weights, carry that rounding; "
                "pass the times from 0 in float64 (times - times[0], taken while they are still precise)",
                TimePrecisionWarning, stacklevel=stacklevel + 1,
            )
    return t - t[0]


def forcing_targets(
    s: np.ndarray,
    positions: np.ndarray,
    velocities: np.ndarray,
    accelerations: np.ndarray,
    start: np.ndarray,
    goal: np.ndarray,
    tau: float,
    K: float,
    D: float,
) -> np.ndarray:
    """Forcing term the demo requires, solved from Eq. 1 with ``v = tau dx/dt``:

        f = (tau^2 d2x/dt2 + D tau dx/dt) / K - (g - x) + (g - x0) s

    Parameters
    ----------
    s : ndarray, shape (n_samples,)
        Phase at the sample times.
    positions, velocities, accelerations : ndarray, shape (..., n_samples, n_dims)
        Physical (SI) demo quantities.
    start, goal : ndarray, shape (..., n_dims)

    Returns
    -------
    ndarray, shape (..., n_samples, n_dims)
    """
    start = np.asarray(start)[..., None, :]
    goal = np.asarray(goal)[..., None, :]
    return (
        (tau**2 * accelerations + D * tau * velocities) / K
        - (goal - positions)
        + (goal - start) * s[:, None]
    )


def least_squares_solver(design: np.ndarray, ridge: float = 0.0) -> np.ndarray:
    """Matrix ``L`` with ``w = L @ y`` minimising ``|design w - y|^2 + ridge |w|^2``.

    ``ridge = 0`` uses the SVD pseudo-inverse; otherwise the regularised normal equations
    ``L = (M^T M + ridge I)^-1 M^T``.

    Parameters
    ----------
    design : ndarray, shape (n_samples, n_basis)

    Returns
    -------
    ndarray, shape (n_basis, n_samples)
    """
    with single_thread():  # the same solver, to the last bit, whatever the BLAS's thread count
        if ridge == 0.0:
            return np.linalg.pinv(design)
        gram = design.T @ design + ridge * np.eye(design.shape[1])
        return np.linalg.solve(gram, design.T)


def trajectory_solver(op: RolloutOperator, ridge: float = 0.0) -> np.ndarray:
    """Solver of the ``"trajectory"`` fit: least squares of rolled-out positions.

    ``position_d = P_x0 x0_d + P_g g_d + P_w w_d`` (operator columns), so for a demo ``y_d``
    sampled on the operator's grid ``w_d = L (y_d - P_x0 x0_d - P_g g_d)``.

    Returns
    -------
    ndarray, shape (n_basis, n_steps)
        ``L`` of :func:`least_squares_solver` on ``P_w``.
    """
    return least_squares_solver(np.asarray(op.P_pos[:, 2:]), ridge)


@lru_cache(maxsize=64)
def _basis(n_basis: int, eps: float, overlap: float) -> tuple[np.ndarray, np.ndarray]:
    """Read-only centres and widths, shape (n_basis,) each, shared by DMPs of one configuration."""
    centres = basis_centres(n_basis, eps)
    widths = basis_widths(centres, overlap)
    centres.setflags(write=False)
    widths.setflags(write=False)
    return centres, widths


# (dt, tau, t_end, K, D, eps, oversample, id(centres), id(widths)) -> (centres, widths, operator):
# the operators of fits and roll-outs without re-hashing the basis (the module cache's key is
# the whole basis as a tuple: ~20 us a call); the arrays are kept in the value, so an id is
# never reused while its entry lives, and a hit is confirmed by identity. Shared by all DMPs,
# so a fresh DMP of a known configuration finds its operators at once.
_OPERATORS: dict[tuple, tuple[np.ndarray, np.ndarray, RolloutOperator]] = {}
_OPERATORS_MAX = 16
_FLOATS = (float, np.float64)
_UNCHECKED = object()  # no learned attribute is this object


def _clear_operator_caches() -> None:
    """Forget every cached operator and solver (for benchmarks of a cold start)."""
    _OPERATORS.clear()
    _cached_trajectory_solver.cache_clear()
    _operator_cache.cache_clear()


@lru_cache(maxsize=16)
def _cached_trajectory_solver(op: RolloutOperator, ridge: float) -> np.ndarray:
    # Operators come from an LRU cache and hash by identity, so they are a sound key; the
    # SVD behind the pseudo-inverse is most of a warm fit's cost otherwise.
    L = trajectory_solver(op, ridge)
    L.setflags(write=False)
    return L


def trajectory_residual(op: RolloutOperator, positions: np.ndarray, start: np.ndarray, goal: np.ndarray) -> np.ndarray:
    """``y - P_x0 x0 - P_g g``: the part of the demo the weights must produce.

    Computed as ``(y - x0) - P_g (g - x0)``, equal because ``P_x0 + P_g = 1`` at every
    sample (to ~1e-14): it never forms the large image of a constant offset, so the fit is
    translation invariant to round-off.

    Parameters
    ----------
    positions : ndarray, shape (..., n_steps, n_dims)
    start, goal : ndarray, shape (..., n_dims)

    Returns
    -------
    ndarray, shape (..., n_steps, n_dims)
    """
    x0 = np.asarray(start)[..., None, :]
    pg = op.P_pos[:, 1, None]  # (n_steps, 1)
    return (positions - x0) - pg * (np.asarray(goal)[..., None, :] - x0)


def _residual_rows(op: RolloutOperator, y: np.ndarray, x0: np.ndarray, g: np.ndarray) -> np.ndarray:
    """:func:`trajectory_residual` of one demo ``y`` (n_steps, n_dims), laid out (n_dims, n_steps).

    The same floats, element by element; every loop runs along time (the (n_steps, 3) layout
    makes numpy loop 3 values at a time, ~4x slower), and the transposing copy and the
    subtraction of ``x0`` are one pass.
    """
    r = np.empty((y.shape[1], y.shape[0]))  # a contiguous row per dimension
    np.subtract(y.T, x0[:, None], out=r)
    r -= np.multiply.outer(g - x0, op.PT[0, 1])
    return r


# --------------------------------------------------------------------------- the class


class PrimitiveGains:
    """What every primitive of this package shares: gains, phase, basis and time constant.

    The position :class:`DMP` and the :class:`~dmpmanifold.dmp.orientation.OrientationDMP`
    both take ``n_basis, K, D, tau, eps, ridge, overlap`` and derive the basis centres and
    widths from them (:mod:`.basis`); keeping one definition keeps the two in step (the pose
    DMP relies on it: one phase, one basis).
    """

    def _init_gains(self, n_basis: int, K: float, D: float, tau: float | None, eps: float | None,
                    ridge: float, overlap: float) -> None:
        # the *_fast checks skip the general checks' overhead for plain floats (same errors)
        self._n_basis = positive_int(n_basis, "n_basis", maximum=MAX_BASIS_FUNCTIONS)
        self._K = positive_float_fast(K, "K")
        self._D = positive_float_fast(D, "D")
        self._tau = None if tau is None else check_dt(tau, "tau")
        self._eps = DEFAULT_EPS if eps is None else positive_float_fast(eps, "eps")
        self._ridge = ridge if type(ridge) is float and 0.0 <= ridge < math.inf else nonnegative_float(ridge, "ridge")
        self._overlap = _check_overlap(positive_float_fast(overlap, "overlap"), "overlap")
        # shared read-only arrays per configuration: a fresh DMP costs no basis arithmetic,
        # and the operator memo below can key on their identity
        self._centres, self._widths = _basis(self._n_basis, self._eps, self._overlap)  # (n_basis,) each
        self.start_: np.ndarray | None = None
        self.goal_: np.ndarray | None = None
        self.demo_duration_: float | None = None
        # learned attribute name -> the object last found valid there (see _learned)
        self._learned_ok: dict[str, Any] = {}

    def _learned(self, value: Any, name: str) -> Any:
        """The learned attribute ``name`` (``weights_``, ``start_``, ``goal_``) holding ``value``, checked.

        They are public and assignable (weights from a map, a policy search's update): one of
        the wrong shape, a list or NaN used to surface as numpy's broadcasting ValueError, an
        AttributeError, a NaN roll-out or a misleading overflow message. Checked once per
        object assigned (a roll-out then pays one identity test); an assignment that the check
        must convert (a list, float32) is converted at every use, so later edits of it count.
        """
        if value is self._learned_ok.get(name, _UNCHECKED):
            return value
        checked = self._check_learned(value, name)
        if checked is value:
            self._learned_ok[name] = value
        return checked

    def _check_learned(self, value: Any, name: str) -> Any:  # pragma: no cover - each class has its own
        raise NotImplementedError

    n_basis = property(lambda self: self._n_basis, doc="Basis functions per dimension.")
    K = property(lambda self: self._K, doc="Stiffness K.")
    D = property(lambda self: self._D, doc="Damping D.")
    eps = property(lambda self: self._eps, doc="Phase constant eps of tau ds/dt = -eps s.")
    ridge = property(lambda self: self._ridge, doc="Ridge penalty of the fit.")
    overlap = property(lambda self: self._overlap, doc="Basis overlap at the neighbour's centre.")
    centres = property(lambda self: self._centres, doc="Basis centres c_i in phase, shape (n_basis,).")
    widths = property(lambda self: self._widths, doc="Basis widths b_i, shape (n_basis,).")

    @property
    def tau(self) -> float:
        """Time constant of the roll-out [s]: as given, else the fitted demo's duration, else
        :data:`DEFAULT_TAU`."""
        if self._tau is not None:
            return self._tau
        return self.demo_duration_ if self.demo_duration_ is not None else DEFAULT_TAU

    @tau.setter
    def tau(self, value: float | None) -> None:
        self._tau = None if value is None else check_dt(value, "tau")

    @property
    def is_fitted(self) -> bool:
        return self.start_ is not None


def _tau_in_ms_hint(tau: Any, fitted: float | None) -> str:
    """``"tau = 5000 s is 5000 times the demonstration's 1 s: is it in ms? 5000 ms is 5 s"``
    when ``tau`` read as ms lies within 10x of the fitted ``tau`` (``""`` otherwise, or without one)."""
    if fitted is None or isinstance(tau, (bool, np.bool_)) or not isinstance(tau, (int, float, np.integer, np.floating)):
        return ""
    x = float(tau)
    if not (math.isfinite(x) and x >= 100.0 * fitted and 0.1 * fitted <= x * 1e-3 <= 10.0 * fitted):
        return ""
    return f"tau = {x:g} s is {x / fitted:.4g} times the demonstration's {fitted:g} s: is it in ms? {x:g} ms is {x * 1e-3:g} s"


class DMP(PrimitiveGains):
    """A discrete DMP in the Hoffmann 2009 form (paper Eq. 1-2).

    Parameters
    ----------
    n_dims : int
        Number of position dimensions.
    n_basis : int
        Number of basis functions (shape parameters per dimension).
    K : float
        Stiffness of ``tau dv/dt = K (g - x) - D v - K (g - x0) s + K f(s)``.
    D : float
        Damping (K = 150, D = 24.9 in the paper: slightly over-damped, D > 2 sqrt(K) = 24.5).
    tau : float, optional
        Time constant (movement duration) used by :meth:`rollout` [s]. None: the duration of
        the demo given to :meth:`fit` (the paper's demos last 5 s = the paper's tau); before
        any fit, :data:`DEFAULT_TAU` = 5 s. A fit always learns at the demo's own time scale,
        so setting tau replays the demo's path faster or slower.
    eps : float, optional
        Phase constant of ``tau ds/dt = -eps s``; default ``ln 100`` so that ``s(tau) = 0.01``.
    ridge : float
        Ridge penalty on the squared weights (0: plain least squares).
    overlap : float
        Value in (0, 1) that a basis function takes at its neighbour's centre; sets the widths
        ``b_i = -ln(overlap) / (c_{i+1} - c_i)^2`` (see :mod:`dmpmanifold.dmp.basis`).
    method : {"trajectory", "forcing"}
        Default fit method. ``"trajectory"`` (default) regresses the *rolled-out positions*
        onto the demo through the exact roll-out operator, needs no derivatives, and
        reproduces the 5 s / 1 kHz test demo to ~0.002 mm RMS; it needs uniformly sampled
        times. ``"forcing"`` is the classic regression of the forcing term computed from the
        demo's position, velocity and acceleration (~0.004 mm RMS on the same demo); it
        accepts any strictly increasing times.
    oversample : int
        Fine steps per output step in the roll-out operator (1 suffices at 1 kHz).

    Attributes
    ----------
    weights_ : ndarray, shape (n_dims, n_basis)
        Shape parameters (zeros until :meth:`fit` or assignment).
    start_, goal_ : ndarray, shape (n_dims,) or None
        First and last demo sample (the default meta parameters x0, g of :meth:`rollout`).
        These three are assignable; where :meth:`rollout` or :meth:`forcing` uses an
        assigned value it is checked (shape, finite), a misfit raising ValidationError.
    demo_duration_ : float or None
        Duration of the fitted demo [s].

    Notes
    -----
    Goal convergence: with ``s(tau) = 0.01`` the forcing term still acts at ``t = tau``. At
    the demo's own goal the roll-out ends on the demo (0.02 mm), then drifts by < 0.5 % of
    the reach before settling; at other goals ``|x(tau) - g|`` was up to ~4 % of
    ``|g - x0|`` for a goal far off the demo's direction (movement_primitives behaves alike:
    it is the DMP, not the integrator), < 1e-3 after 2 tau, < 1e-5 after 3 tau. A TDMP
    arrives at new goals as closely as the demo (its motion is a similarity image of it).

    ``ridge`` is added to the normal equations of the chosen design: the roll-out operator's
    weight columns for ``"trajectory"``, the forcing features for ``"forcing"``; the two
    scales differ.
    """

    def __init__(
        self,
        n_dims: int,
        n_basis: int = 30,
        K: float = 150.0,
        D: float = 24.9,
        tau: float | None = None,
        eps: float | None = None,
        ridge: float = 0.0,
        *,
        overlap: float = DEFAULT_OVERLAP,
        method: FitMethod = "trajectory",
        oversample: int = DEFAULT_OVERSAMPLE,
    ) -> None:
        self._n_dims = positive_int(n_dims, "n_dims", maximum=MAX_DIMS)
        self._init_gains(n_basis, K, D, tau, eps, ridge, overlap)
        self._method = _check_method(method)
        self._oversample = positive_int(oversample, "oversample", maximum=MAX_OVERSAMPLE)
        self.weights_ = np.zeros((self._n_dims, self._n_basis))  # (n_dims, n_basis)
        self._learned_ok["weights_"] = self.weights_

    # ---------------------------------------------------------------- configuration

    n_dims = property(lambda self: self._n_dims, doc="Number of position dimensions.")
    method = property(lambda self: self._method, doc="Default fit method.")
    oversample = property(lambda self: self._oversample, doc="Operator oversampling factor.")

    @property
    def meta_parameters(self) -> dict[str, Any]:
        """Meta parameters: x0 (``start``), g (``goal``), tau, K, D, eps."""
        return {
            "start": None if self.start_ is None else self.start_.copy(),
            "goal": None if self.goal_ is None else self.goal_.copy(),
            "tau": self.tau,
            "K": self._K,
            "D": self._D,
            "eps": self._eps,
        }

    @property
    def shape_parameters(self) -> np.ndarray:
        """The weights w, shape (n_dims, n_basis) (a copy)."""
        return self.weights_.copy()

    def __repr__(self) -> str:
        return (
            f"DMP(n_dims={self._n_dims}, n_basis={self._n_basis}, K={self._K}, D={self._D}, "
            f"tau={self._tau}, eps={self._eps:.6g}, ridge={self._ridge}, method={self._method!r})"
        )

    # ---------------------------------------------------------------- numerics

    def phase(self, t: np.ndarray | float, tau: float | None = None) -> np.ndarray:
        """Phase ``s(t) = exp(-eps t / tau)``.

        Raises
        ------
        ValidationError
            ``t`` is not finite real numbers (NaN used to come back as NaN), or the phase
            would overflow.
        """
        return phase(t, self.tau if tau is None else check_dt(tau, "tau"), self._eps)

    def forcing(self, s: np.ndarray | float, weights: np.ndarray | None = None) -> np.ndarray:
        """Forcing term ``f(s) = phi(s) @ w`` (Eq. 2), shape (n, n_dims).

        ``s`` must be finite and in ``[0, MAX_PHASE]`` (the phase is positive; 1 at t = 0).
        """
        w = self._learned(self.weights_, "weights_") if weights is None else self._check_weights(weights, batch=False)
        s = np.atleast_1d(as_float_array(s, "s", ndim=(0, 1)))
        if s.size and not (np.all(s >= 0.0) and np.all(s <= MAX_PHASE)):
            top, lo, hi = distinct_numbers(MAX_PHASE, s.min(), s.max())  # :g, or the digits that differ
            raise ValidationError(f"s must lie in [0, {top}] (a phase), got values in [{lo}, {hi}]")
        check_size(s.size * self._n_basis, MAX_OPERATOR_ENTRIES, "forcing features (MAX_OPERATOR_ENTRIES)")
        return forcing_features(s, self._centres, self._widths) @ w.T

    def rollout_operator(self, dt: float = 0.001, tau: float | None = None, t_end: float | None = None) -> RolloutOperator:
        """The cached linear roll-out operator for this configuration.

        ``position[:, d] = P_pos @ [x0_d, g_d, w_d1 .. w_dn]`` (likewise velocity and
        acceleration); see :mod:`dmpmanifold.dmp.operator`.

        Parameters
        ----------
        dt : float
            Sample period [s].
        tau : float, optional
            Time constant [s]; default :attr:`tau`.
        t_end : float, optional
            Last sample time [s]; default tau.
        """
        given, tau = tau, self.tau if tau is None else tau
        # A memo in front of the module cache: the module cache's key hashes the whole basis,
        # which costs more than a warm roll-out's bookkeeping should.
        try:
            return self._memo_operator(dt, tau, t_end)
        except ValidationError as exc:
            # rollout(tau=5000) meaning 5 s was refused for its size with "use a coarser dt",
            # which would have run a 5000 s motion
            hint = _tau_in_ms_hint(given, self.tau)
            if hint:
                raise ValidationError(f"{exc}; {hint}") from None
            raise

    def fit(
        self,
        times: Any,
        positions: Any,
        velocities: Any = None,
        accelerations: Any = None,
        *,
        method: FitMethod | None = None,
    ) -> "DMP":
        """Learn the weights from one demonstration.

        Sets ``start_ = positions[0]``, ``goal_ = positions[-1]``, ``demo_duration_ =
        times[-1] - times[0]`` and ``weights_``, learned with tau = the demo duration and the
        time measured from ``times[0]``.

        Parameters
        ----------
        times : array_like, shape (n_samples,)
            Strictly increasing sample times [s] (uniform for ``method="trajectory"``). Times
            uniform only to their float precision (absolute timestamps such as 1.7e9 s, float32)
            stand for the uniform grid they round from, with both methods: ``"forcing"``
            differentiates that grid (:func:`demo_times_from_zero`), so the weights are those
            of the same demo timed from 0, to round-off. Times that ``"forcing"`` must
            differentiate as they are, stored more coarsely than 1e-3 of their smallest step
            (float32 at 1000 s), warn: their rounding enters the weights.
        positions : array_like, shape (n_samples, n_dims)
            Demo positions; ``n_samples >= n_basis`` (and >= 3 for ``method="forcing"``
            without both derivatives: the finite differences need three samples).
        velocities, accelerations : array_like, shape (n_samples, n_dims), optional
            Physical derivatives, used by ``method="forcing"`` only (validated, then ignored
            by ``"trajectory"``); computed by :func:`demo_derivatives` when omitted.
        method : {"trajectory", "forcing"}, optional
            Overrides the configured :attr:`method`.

        Returns
        -------
        DMP
            ``self``.

        Warns
        -----
        TimePrecisionWarning
            ``method="forcing"`` differentiates times whose rounding exceeds 1e-3 of their
            smallest step (:func:`demo_times_from_zero`); not when both derivatives are given.
        """
        return self._fit(times, positions, velocities, accelerations, method=method, stacklevel=3)

    def _fit(self, times: Any, positions: Any, velocities: Any = None, accelerations: Any = None, *,
             method: FitMethod | None = None, stacklevel: int | None) -> "DMP":
        """:meth:`fit`, whose TimePrecisionWarning goes ``stacklevel`` frames up (as for
        :func:`warnings.warn` called here; None: no warning).

        The public entry points (``fit``, ``TDMP(...)``) pass 3, their caller: the warning
        then names the user's line, not one inside the package, and a caller that has warned
        of the same times already passes None.
        """
        method = self._method if method is None else _check_method(method)
        # the value checks in one pass each when the inputs are float64 arrays already
        y = as_float_array_fast(positions, "positions", ndim=2, last_dim=self._n_dims, max_abs=MAX_COORDINATE)
        n = y.shape[0]
        check_size(n, MAX_ROLLOUT_SAMPLES, "demo samples (MAX_ROLLOUT_SAMPLES)")
        if n * (2 + self._n_basis) > MAX_OPERATOR_ENTRIES:  # the message is formatted only when needed
            check_size(n * (2 + self._n_basis), MAX_OPERATOR_ENTRIES,
                       f"fit design entries, {n:,} samples x {2 + self._n_basis} columns (MAX_OPERATOR_ENTRIES)",
                       "resample the demo or use fewer basis functions")
        if n < self._n_basis:
            raise ValidationError(
                f"positions has {n} samples, fewer than n_basis={self._n_basis}: the weights are under-determined"
            )
        t = as_float_array_fast(times, "times", ndim=1, min_len=2, max_abs=MAX_COORDINATE)
        if t.shape[0] != n:
            raise ValidationError(f"times has {t.shape[0]} samples, positions has {n}")
        steps = t[1:] - t[:-1]  # (n - 1,): np.diff's values, without its overhead
        # the smallest and largest step serve the monotonicity check and the uniformity test
        step_min, step_max = float(steps.min()), float(steps.max())
        if not step_min > 0.0:
            raise ValidationError("times must be strictly increasing")
        duration = float(t[-1] - t[0])  # the value of (t - t[0])[-1]
        vel = acc = None
        if velocities is not None:
            vel = as_float_array(velocities, "velocities", ndim=2, last_dim=self._n_dims, max_abs=MAX_COORDINATE)
            if vel.shape[0] != n:
                raise ValidationError(f"velocities has {vel.shape[0]} samples, positions has {n}")
        if accelerations is not None:
            acc = as_float_array(accelerations, "accelerations", ndim=2, last_dim=self._n_dims, max_abs=MAX_COORDINATE)
            if acc.shape[0] != n:
                raise ValidationError(f"accelerations has {acc.shape[0]} samples, positions has {n}")
        x0, g = y[0].copy(), y[-1].copy()

        if method == "trajectory":
            op = self._uniform_demo_operator(duration, n, step_min, step_max, _time_precision(times, t))
            L = self._cached_solver(op)
            r = _residual_rows(op, y, x0, g)  # (n_dims, n)
            if use_matvec(self._n_dims):
                # a matrix-vector product per dimension: ~2x faster than the skinny GEMM
                # (30 x n) @ (n x 3), whose OpenBLAS edge kernels run far below memory speed
                # (but for OpenBLAS's AVX-512 kernels, where the GEMM is the faster: use_matvec)
                weights = np.empty((self._n_dims, self._n_basis))  # (n_dims, n_basis)
                for d in range(self._n_dims):
                    np.dot(L, r[d], out=weights[d])
            else:
                weights = (L @ r.T).T  # (n_dims, n_basis)
        else:
            if n < 3 and (vel is None or acc is None):
                # np.gradient(edge_order=2) needs 3 samples; it used to fail with its own ValueError
                raise ValidationError(
                    f"positions has {n} samples: method='forcing' differentiates the demo (2nd-order finite "
                    "differences) and needs at least 3, or give both velocities and accelerations"
                )
            # t - t[0], or the uniform grid that absolute timestamps (or float32 times) round
            # from: their rounding would enter the finite differences below
            # given both derivatives, only the phase sees the times: their rounding is harmless
            t = demo_times_from_zero(times, t, step_min, step_max,
                                     stacklevel=stacklevel if vel is None or acc is None else None)
            if vel is None:
                vel = np.gradient(y, t, axis=0, edge_order=2)
            if acc is None:  # same 2nd-order differences as demo_derivatives
                acc = np.gradient(vel, t, axis=0, edge_order=2)
            s = phase(t, duration, self._eps)
            F = forcing_targets(s, y, vel, acc, x0, g, duration, self._K, self._D)  # (n, n_dims)
            design = forcing_features(s, self._centres, self._widths)  # (n, n_basis)
            weights = (least_squares_solver(design, self._ridge) @ F).T
        # one reduction: NaN propagates through max, so the comparison also refuses it
        if not float(np.abs(weights).max()) <= MAX_COORDINATE:
            raise ValidationError(
                "the fitted weights are not finite: the demo's derivatives or scale overflow "
                "(samples too close in time, or positions too large)"
            )
        self.weights_ = np.ascontiguousarray(weights)
        self.start_, self.goal_, self.demo_duration_ = x0, g, duration
        self._learned_ok.update(weights_=self.weights_, start_=x0, goal_=g)  # valid by construction
        return self

    def _demo_operator(self, t: np.ndarray, steps: np.ndarray | None = None) -> RolloutOperator:
        """Operator sampled exactly at the (uniform) demo times ``t`` (from 0), with tau = demo duration."""
        steps = np.diff(t) if steps is None else steps
        return self._uniform_demo_operator(float(t[-1]), t.shape[0], float(steps.min()), float(steps.max()))

    def _uniform_demo_operator(self, duration: float, n: int, step_min: float, step_max: float,
                               precision: float = 0.0) -> RolloutOperator:
        """:meth:`_demo_operator` from the demo's duration, sample count and extreme steps.

        ``precision`` [s] (:func:`_time_precision`) widens the uniformity tolerance by the
        rounding of the times; the operator's ``dt`` is ``duration / (n - 1)`` either way.
        """
        dt = _uniform_step(duration, n, step_min, step_max, precision)
        op = self._memo_operator(dt, duration, duration)
        if op.n_steps != n:  # pragma: no cover - guarded by time_grid's tolerance
            raise ValidationError(f"times: cannot build a {n}-sample grid from dt={dt!r}")
        return op

    def _memo_operator(self, dt: Any, tau: Any, t_end: Any) -> RolloutOperator:
        """The cached operator of this configuration, looked up by the basis arrays' identity."""
        if type(dt) not in _FLOATS:
            # np.float32(0.001) then finds the entry of 0.001 (check_dt), and a bad dt is
            # refused here, before the key is hashed
            dt = check_dt(dt)
        if type(tau) not in _FLOATS:  # the same for tau (np.float32(0.7) is 0.7, not 0.69999999)
            tau = check_dt(tau, "tau")
        # only floats are looked up: True == 1.0 would otherwise find a float's entry and skip
        # the check that refuses booleans
        plain = type(dt) in _FLOATS and type(tau) in _FLOATS and (t_end is None or type(t_end) in _FLOATS)
        key = (dt, tau, t_end, self._K, self._D, self._eps, self._oversample, id(self._centres), id(self._widths))
        if plain:
            hit = _OPERATORS.get(key)
            if hit is not None and hit[0] is self._centres and hit[1] is self._widths:
                return hit[2]
        op = rollout_operator(
            dt, check_dt(tau, "tau"), self._K, self._D, self._eps, self._centres, self._widths,
            t_end=t_end, oversample=self._oversample,
        )
        if plain:
            if len(_OPERATORS) >= _OPERATORS_MAX:
                _OPERATORS.clear()
            _OPERATORS[key] = (self._centres, self._widths, op)
        return op

    def _cached_solver(self, op: RolloutOperator) -> np.ndarray:
        return _cached_trajectory_solver(op, self._ridge)

    def rollout(
        self,
        start: Any = None,
        goal: Any = None,
        dt: float = 0.001,
        tau: float | None = None,
        weights: Any = None,
        *,
        t_end: float | None = None,
        fields: Any = None,
        dtype: Any = None,
        out: Any = None,
    ) -> Rollout:
        """Roll the DMP out, exactly (see :mod:`dmpmanifold.dmp.operator`), from rest at ``start``.

        A caller pays only for what it uses: ``fields`` computes only the quantities named,
        ``dtype=np.float32`` halves the memory written, and ``out=`` writes into the caller's
        arrays (no allocation, and no first touch of fresh memory, which is slow on virtual
        machines). Without any of the three the result is the full float64 roll-out
        (a single one computed by matrix-vector products: within a few ulps of the motion's scale
        of the batched product).

        Parameters
        ----------
        start, goal : array_like, shape (n_dims,) or (n_batch, n_dims), optional
            Meta parameters x0 and g [m]; default the fitted ``start_``/``goal_``. A single
            one broadcasts against a batch of the other.
        dt : float
            Sample period [s]; a float32 or float16 one is the decimal it prints as
            (``np.float32(0.001)`` is 0.001 s, see :func:`~dmpmanifold.dmp.operator.check_dt`).
        tau : float, optional
            Time constant [s]; default :attr:`tau`.
        weights : array_like, shape (n_dims, n_basis) or (n_batch, n_dims, n_basis), optional
            Shape parameters; default ``weights_``.
        t_end : float, optional
            Last sample time [s]; default tau (the motion settles on g afterwards).
        fields : sequence of str, optional
            Subset of ``("position", "velocity", "acceleration")`` to compute; the others are
            None in the result. Default: all three.
        dtype : numpy.float64 or numpy.float32, optional
            Type the roll-out is computed and returned in; default float64 (or that of ``out``).
        out : ndarray or sequence of ndarray, optional
            One array per field (in the order of ``fields``; a bare array when one field is
            asked for): shape of the result, ``dtype``, C-contiguous and writeable. Written in
            place; the result holds these very arrays.

        Returns
        -------
        Rollout
            ``t`` (n_steps,); ``position``, ``velocity``, ``acceleration`` of shape
            (n_steps, n_dims), or (n_batch, n_steps, n_dims) if any input is batched. With
            ``fields``, ``dtype`` or ``out`` the arrays are C-contiguous.

        Raises
        ------
        ValidationError
            Bad meta parameters or weights; unknown ``fields``; a ``dtype`` other than
            float64/float32; an ``out`` of the wrong number, shape, dtype or layout.
        """
        x0 = self._meta_point(start, self.start_, "start")
        g = self._meta_point(goal, self.goal_, "goal")
        w = self._learned(self.weights_, "weights_") if weights is None else self._check_weights(weights, batch=True)
        if fields is not None or dtype is not None or out is not None:
            idx = (0, 1, 2) if fields is None else check_rollout_fields(fields)
            try:  # the parameters are never stacked on this path: only their batch shapes matter
                np.broadcast_shapes(x0.shape[:-1], g.shape[:-1], w.shape[:-2])
            except ValueError:
                raise ValidationError(
                    f"batch sizes of start {x0.shape}, goal {g.shape} and weights {w.shape} do not broadcast"
                ) from None
            op = self.rollout_operator(dt, tau, t_end)
            _, _, arrays = apply_operator_fields(op, x0, g, w, idx, dtype, out)
            quantities: list[np.ndarray | None] = [None, None, None]
            for k, arr in zip(idx, arrays):
                quantities[k] = arr
            return Rollout(op.t, *quantities)
        try:
            theta = stack_parameters(x0, g, w)  # (..., n_dims, 2 + n_basis)
        except ValueError:
            raise ValidationError(
                f"batch sizes of start {x0.shape}, goal {g.shape} and weights {w.shape} do not broadcast"
            ) from None
        op = self.rollout_operator(dt, tau, t_end)
        if theta.ndim == 3 and w.ndim == 2:  # many start/goal pairs, one shape: share P_w w
            return apply_operator_shared_weights(op, x0, g, w)
        return apply_operator(op, theta)

    def _meta_point(self, value: Any, default: np.ndarray | None, name: str) -> np.ndarray:
        if value is None:
            if default is None:
                raise ValidationError(f"{name} is required: the DMP has not been fitted")
            return self._learned(default, name + "_")
        return as_float_array(value, name, ndim=(1, 2), last_dim=self._n_dims, max_abs=MAX_COORDINATE)

    def _check_learned(self, value: Any, name: str) -> np.ndarray:
        if name == "weights_":
            w = as_float_array(value, name, ndim=2, last_dim=self._n_basis, max_abs=MAX_COORDINATE)
            if w.shape[0] != self._n_dims:
                raise ValidationError(f"{name} must have shape ({self._n_dims}, {self._n_basis}), got {w.shape}")
            return w
        return as_float_array(value, name, ndim=1, last_dim=self._n_dims, max_abs=MAX_COORDINATE)

    def _check_weights(self, weights: Any, *, batch: bool) -> np.ndarray:
        w = as_float_array(weights, "weights", ndim=(2, 3) if batch else 2, last_dim=self._n_basis,
                           max_abs=MAX_COORDINATE)
        if w.shape[-2] != self._n_dims:
            raise ValidationError(f"weights must have shape (..., {self._n_dims}, {self._n_basis}), got {w.shape}")
        return w

    # ---------------------------------------------------------------- persistence

    def save(self, path: str | os.PathLike) -> Path:
        """Save configuration and learned parameters (kind "DMP", format_version 1).

        Raises
        ------
        ValidationError
            The learned attributes (``weights_``, ``start_``, ``goal_``,
            ``demo_duration_``, all assignable) do not fit the configuration, so that
            :meth:`load` would refuse the folder; nothing is written.
        """
        meta = {
            "n_dims": self._n_dims,
            "n_basis": self._n_basis,
            "K": self._K,
            "D": self._D,
            "tau": self._tau,
            "eps": self._eps,
            "ridge": self._ridge,
            "overlap": self._overlap,
            "method": self._method,
            "oversample": self._oversample,
            "demo_duration": self.demo_duration_,
            "fitted": self.is_fitted,
            "units": dict(UNITS),
        }
        arrays = {"weights": self.weights_, "centres": self._centres, "widths": self._widths}
        if self.is_fitted:
            arrays["start"] = self.start_
            arrays["goal"] = self.goal_
        # load's own checks, before anything is written: a folder that save wrote must load
        try:
            type(self)._from_bundle(meta, arrays, path)
        except ModelFileError as exc:
            raise ValidationError(
                f"{exc}: not saved, DMP.load would refuse it (weights_, start_, goal_ and demo_duration_ must "
                f"match n_dims={self._n_dims} and n_basis={self._n_basis})"
            ) from None
        return save_bundle(path, _KIND, _FORMAT_VERSION, meta, arrays)

    @classmethod
    def load(cls, path: str | os.PathLike) -> "DMP":
        """Load a DMP saved by :meth:`save`.

        Raises
        ------
        ModelFileError
            Missing, edited or truncated folder, another kind or format version, or
            inconsistent contents.
        """
        meta, arrays, _ = load_bundle(path, _KIND, _FORMAT_VERSION)
        return cls._from_bundle(meta, arrays, path)

    @classmethod
    def _from_bundle(cls, meta: Any, arrays: Any, path: Any) -> "DMP":
        """The DMP of a bundle's ``meta`` and ``arrays``, every field checked (ModelFileError).

        Shared by :meth:`load` and :meth:`save` (which refuses what load would refuse).
        """
        f = ModelFields(meta, path)
        n_dims = f.int("n_dims", 1, MAX_DIMS)
        config = read_config(f)
        fitted = f.bool("fitted")
        demo_duration = f.real("demo_duration", 0.0, exclusive_minimum=True, optional=not fitted)
        try:
            dmp = cls(n_dims, **config)
        except ValidationError as exc:
            raise ModelFileError(f"{path}: inconsistent DMP file ({exc})") from None
        shape = (dmp.n_dims, dmp.n_basis)
        weights = model_array(arrays, "weights", path, shape, minimum=-MAX_COORDINATE, maximum=MAX_COORDINATE)
        # the basis is a function of the configuration: stored for readers of the file only
        for key, mine in (("centres", dmp.centres), ("widths", dmp.widths)):
            if not np.array_equal(model_array(arrays, key, path, (dmp.n_basis,)), mine):
                raise ModelFileError(f"{path}: array {key!r} does not match the configuration (n_basis, eps, overlap)")
        dmp.weights_ = np.ascontiguousarray(weights)
        if fitted:
            ends = [model_array(arrays, k, path, (dmp.n_dims,), minimum=-MAX_COORDINATE, maximum=MAX_COORDINATE)
                    for k in ("start", "goal")]
            dmp.start_, dmp.goal_ = ends
            dmp.demo_duration_ = demo_duration
        elif demo_duration is not None:
            raise ModelFileError(f"{path}: field 'demo_duration' must be null for an unfitted DMP")
        return dmp


#: largest oversampling factor of the operator (its samples are bounded as well).
MAX_OVERSAMPLE: int = 1_000
#: the units a saved DMP or TDMP records.
UNITS: dict[str, str] = {"position": "m", "time": "s"}


def read_config(f: ModelFields) -> dict[str, Any]:
    """The DMP hyper-parameters of a loaded ``model.json`` record, each field checked.

    Returns
    -------
    dict
        Keyword arguments of :class:`DMP` (all but ``n_dims``).

    Raises
    ------
    ModelFileError
        Naming the first missing or malformed field.
    """
    f.equals("units", UNITS)
    return {
        "n_basis": f.int("n_basis", 1, MAX_BASIS_FUNCTIONS),
        "K": f.real("K", 0.0, exclusive_minimum=True),
        "D": f.real("D", 0.0, exclusive_minimum=True),
        "tau": f.real("tau", 0.0, exclusive_minimum=True, optional=True),
        "eps": f.real("eps", 0.0, exclusive_minimum=True),
        "ridge": f.real("ridge", 0.0),
        "overlap": f.check("overlap", lambda v, n: _check_overlap(positive_float(v, n), n)),
        "method": f.choice("method", FIT_METHODS),
        "oversample": f.int("oversample", 1, MAX_OVERSAMPLE),
    }


def _check_overlap(value: float, name: str) -> float:
    if value >= 1.0:
        raise ValidationError(f"{name} must lie in (0, 1), got {value!r}")
    return value


def _check_method(method: Any) -> str:
    if method not in FIT_METHODS:
        raise ValidationError(f"method must be one of {FIT_METHODS}, got {method!r}")
    return str(method)
