"""The DMP roll-out as a precomputed linear operator.

For fixed ``(tau, K, D, eps, basis, dt)`` the DMP (Hoffmann et al. 2009 form of paper Eq. 1-2)

    tau dv/dt = K (g - x) - D v - K (g - x0) s + K f(s)
    tau dx/dt = v,        tau ds/dt = -eps s,        f(s) = phi(s) @ w

is linear in ``theta_d = [x0_d, g_d, w_d1 .. w_dn]`` for every dimension ``d``: rewriting the
input terms, ``u(t) = K s(t) x0 + K (1 - s(t)) g + K phi(s(t)) @ w`` drives the 2-state LTI system
``z = [x, v]``, ``dz/dt = A z + B u`` with

    A = [[0, 1], [-K, -D]] / tau,     B = [0, 1]^T / tau,     z(0) = [x0, 0].

So a whole sampled trajectory is ``P @ theta_d`` with fixed matrices ``P_pos, P_vel, P_acc`` of
shape ``(n_steps, 2 + n_basis)``; a batch of roll-outs is one matrix product.

How the matrices are made (exactly, not by Euler steps):

1. every column's input ``u_c(t)`` and its time derivative are sampled (analytically) at the
   output times, or ``oversample`` times finer;
2. the LTI system is discretised exactly under a cubic Hermite hold on the input (the cubic
   through ``u_k, u'_k, u_{k+1}, u'_{k+1}``) with one block matrix exponential
   (``scipy.linalg.expm``): ``z_{k+1} = Ad z_k + Ga u_k + Gb h u'_k + Gc u_{k+1} + Gd h u'_{k+1}``;
3. that recursion runs for all columns at once as first-order IIR filters in the Schur basis
   of ``Ad`` (``scipy.signal.lfilter``, C speed) instead of a Python time loop;
4. the acceleration comes from the ODE right-hand side evaluated at the exact states, not
   from finite differences.

The only approximation is the hold, O(h^4) in the step h: at 1 kHz the position agrees with
solve_ivp(DOP853, rtol=1e-12) to ~3e-12 m on the 5 s case (tests state the bounds). Building
the 5 s / 1 kHz / 30-basis operator takes ~10 ms.

The x0 and g columns of ``P_pos`` sum to one at every sample (a DMP started at its goal with
zero weights stays there), up to round-off.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import numpy as np
import scipy.linalg

from .._blas import few_row_gemm_is_fast, matmul_rows_into
from .._limits import MAX_BASIS_FUNCTIONS, MAX_OPERATOR_ENTRIES, MAX_ROLLOUT_SAMPLES, MAX_ROLLOUT_VALUES
from .._validation import check_size, positive_float, positive_int
from ..errors import ValidationError
from .basis import forcing_features, phase
from .rollout import Rollout

__all__ = [
    "RolloutOperator",
    "DEFAULT_OVERSAMPLE",
    "MAX_ROLLOUT_SAMPLES",
    "MAX_OPERATOR_ENTRIES",
    "MAX_ROLLOUT_VALUES",
    "time_grid",
    "hermite_discretisation",
    "build_rollout_operator",
    "rollout_operator",
    "stack_parameters",
    "apply_operator",
    "apply_operator_shared_weights",
    "apply_operator_fields",
    "matvec_rows",
    "prepare_field_outputs",
    "write_member_products",
    "check_rollout_size",
    "check_rollout_fields",
    "ROLLOUT_FIELDS",
    "ROLLOUT_DTYPES",
]

#: the quantities a roll-out can return, in the order of :class:`~dmpmanifold.dmp.rollout.Rollout`.
ROLLOUT_FIELDS: tuple[str, ...] = ("position", "velocity", "acceleration")
#: the float types a roll-out can be computed in (float32 halves memory traffic; ~1e-7 relative).
ROLLOUT_DTYPES: tuple[type, ...] = (np.float64, np.float32)

#: fine steps per output step; the cubic hold is accurate to ~1e-12 m at 1 kHz without any.
DEFAULT_OVERSAMPLE: int = 1



@dataclass(frozen=True, eq=False)
class RolloutOperator:
    """Matrices mapping ``theta = [x0, g, w_1..w_n]`` of one dimension to a sampled motion.

    ``position[:, d] = P_pos @ theta_d`` etc. The arrays are read-only because instances are
    shared through a cache.

    Attributes
    ----------
    t : ndarray, shape (n_steps,)
        Sample times [s].
    PT : ndarray, shape (3, 2 + n_basis, n_steps)
        ``[P_pos.T, P_vel.T, P_acc.T]``, C-contiguous: a roll-out is one GEMM per quantity,
        ``theta (n_rows, n_cols) @ PT[k]``, which streams the operator (3.8 MB at 1 kHz over
        5 s, more than L2: reading it is most of a single roll-out's cost); up to three rows,
        one matrix-vector product per row (:func:`matvec_rows`).
    tau, K, D, eps, dt : float
        The configuration the operator was built for.
    max_abs : float
        ``max |PT|``: with it a roll-out's magnitude is bounded from theta alone, so the
        output need not be scanned for overflow (a second pass over memory-bound output).
    """

    t: np.ndarray
    PT: np.ndarray
    tau: float
    K: float
    D: float
    eps: float
    dt: float
    max_abs: float = float("inf")

    @property
    def P_pos(self) -> np.ndarray:
        """Position operator, shape (n_steps, 2 + n_basis) [m per unit of theta]."""
        return self.PT[0].T

    @property
    def P_vel(self) -> np.ndarray:
        """Physical velocity dx/dt (= v / tau) operator, shape (n_steps, 2 + n_basis)."""
        return self.PT[1].T

    @property
    def P_acc(self) -> np.ndarray:
        """Physical acceleration ((dv/dt) / tau, from the ODE right-hand side), (n_steps, 2 + n_basis)."""
        return self.PT[2].T

    @property
    def n_steps(self) -> int:
        return int(self.t.shape[0])

    @property
    def n_columns(self) -> int:
        """``2 + n_basis``."""
        return int(self.PT.shape[1])

    @property
    def n_basis(self) -> int:
        return self.n_columns - 2


def check_dt(value: Any, name: str = "dt") -> float:
    """Return a time step ``value`` [s] (or another time: ``t_end``, the time constant
    ``tau``) as a finite float > 0, or raise naming ``name``.

    A float32 or float16 step (``np.float32(0.001)``, a 0-d array of one) stands for the
    decimal it prints as, 0.001, not for its binary value 0.0010000000474974513: that is
    4.7e-8 off, which over 5 s drops the last sample of the grid (4.999 s, not 5 s) and puts
    every later one off the ``k * 0.001`` grid. A float64 (or wider) step is kept as it is.
    :func:`time_grid` reads its ``t_end`` the same way (``np.float32(0.7)`` is 0.69999999 and
    would end a 0.1 s grid at 0.6 s), and every DMP its ``tau`` (a float32 tau of 0.7 s ended
    the roll-out at 0.699 s, its default ``t_end``).

    Returns
    -------
    float
    """
    if type(value) is float and 0.0 < value < math.inf:  # the usual case: one type test
        return value
    x = positive_float(value, name)
    dtype = getattr(value, "dtype", None)
    if dtype is not None and dtype.kind == "f" and dtype.itemsize < 8:
        # the shortest decimal that round-trips in the value's own precision
        x = float(np.format_float_positional(value[()] if isinstance(value, np.ndarray) else value))
    return x


def time_grid(dt: float, t_end: float) -> np.ndarray:
    """Sample times ``k dt`` for ``k = 0 .. floor(t_end / dt)`` (t_end included when it is a
    multiple of dt up to 1e-9 relative; a float32 ``dt`` or ``t_end`` is the decimal it
    prints as, see :func:`check_dt`).

    Returns
    -------
    ndarray, shape (n_steps,)
    """
    dt = check_dt(dt)
    t_end = check_dt(t_end, "t_end")
    ratio = t_end / dt * (1.0 + 1e-12) + 1e-9
    if not ratio < MAX_ROLLOUT_SAMPLES:  # also catches an overflow to inf
        raise ValidationError(
            f"dt = {dt!r} s over t_end = {t_end!r} s asks for {ratio:.3g} samples; "
            f"the limit is {MAX_ROLLOUT_SAMPLES:,} (MAX_ROLLOUT_SAMPLES)"
        )
    n = int(np.floor(ratio))
    if n < 1:
        raise ValidationError(f"dt ({dt!r} s) must not exceed t_end ({t_end!r} s)")
    return dt * np.arange(n + 1, dtype=np.float64)


def hermite_discretisation(
    A: np.ndarray, B: np.ndarray, h: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Exact discretisation of ``dz/dt = A z + B u`` under a cubic Hermite hold on ``u``.

    Between samples ``u`` is the cubic matching ``u_k, u'_k, u_{k+1}, u'_{k+1}``; then exactly

        z_{k+1} = Ad z_k + Ga u_k + Gb h u'_k + Gc u_{k+1} + Gd h u'_{k+1}.

    With ``r = (t - t_k) / h`` and ``Gam_j = int_0^1 e^{A h (1 - r)} B h r^j dr``, the Hermite
    basis gives ``Ga = Gam0 - 3 Gam2 + 2 Gam3``, ``Gb = Gam1 - 2 Gam2 + Gam3``,
    ``Gc = 3 Gam2 - 2 Gam3``, ``Gd = Gam3 - Gam2``. ``Ad = e^{A h}`` and ``Gam_j / j!`` are the
    top blocks of one matrix exponential of the system augmented by a chain of integrators.

    Returns
    -------
    Ad : ndarray, shape (n, n)
    Ga, Gb, Gc, Gd : ndarray, shape (n, m)
    """
    n, m = B.shape
    M = np.zeros((n + 4 * m, n + 4 * m))
    M[:n, :n] = A * h
    M[:n, n : n + m] = B * h
    for j in range(3):  # w_j' = w_{j+1} in normalised time r
        M[n + j * m : n + (j + 1) * m, n + (j + 1) * m : n + (j + 2) * m] = np.eye(m)
    E = scipy.linalg.expm(M)
    gam = [E[:n, n + j * m : n + (j + 1) * m] * math.factorial(j) for j in range(4)]
    Ga = gam[0] - 3.0 * gam[2] + 2.0 * gam[3]
    Gb = gam[1] - 2.0 * gam[2] + gam[3]
    Gc = 3.0 * gam[2] - 2.0 * gam[3]
    Gd = gam[3] - gam[2]
    return E[:n, :n], Ga, Gb, Gc, Gd


def _schur_basis(Ad: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``Ad = Q T Q^H`` with T upper triangular (complex only for an underdamped pair)."""
    T, Q = scipy.linalg.schur(Ad, output="real")
    if T[1, 0] != 0.0:
        T, Q = scipy.linalg.rsf2csf(T, Q)
    return T, Q


def _triangular_response(T: np.ndarray, q1: np.ndarray, q2: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Solve ``y_j = T y_{j-1} + q_j`` (``y_{-1} = 0``, T 2x2 upper triangular) along axis 0.

    Two first-order ``lfilter`` passes (C loops) over all columns at once. Why not the
    2nd-order transfer function of the original ``Ad``: its denominator has two poles within
    1e-3 of 1, and the direct form then loses ~1e-9 to round-off over 2e4 steps; first-order
    filters in an orthonormal (Schur) basis lose ~1e-13, and cope with critically damped
    (defective) or underdamped (complex) gains alike.

    Parameters
    ----------
    T : ndarray, shape (2, 2)
    q1, q2 : ndarray, shape (n, n_cols)

    Returns
    -------
    y1, y2 : ndarray, shape (n, n_cols)
    """
    # imported here, by the first operator built: with SciPy 1.17 importing scipy.signal takes
    # ~1 s (its array-API layer), which every command paid at start-up, `--help` included
    from scipy.signal import lfilter

    y2 = lfilter([1.0], [1.0, -T[1, 1]], q2, axis=0)
    r1 = q1.copy() if q1.dtype == y2.dtype else q1.astype(y2.dtype)
    r1[1:] += T[0, 1] * y2[:-1]
    y1 = lfilter([1.0], [1.0, -T[0, 0]], r1, axis=0)
    return y1, y2


def build_rollout_operator(
    dt: float,
    tau: float,
    K: float,
    D: float,
    eps: float,
    centres: np.ndarray,
    widths: np.ndarray,
    *,
    t_end: float | None = None,
    oversample: int = DEFAULT_OVERSAMPLE,
) -> RolloutOperator:
    """Build the linear roll-out operator (uncached; see :func:`rollout_operator`).

    Parameters
    ----------
    dt : float
        Output sample period [s].
    tau : float
        Time constant [s] of ``tau dx/dt = v``.
    K, D : float
        Stiffness and damping of Eq. 1 (tau-scaled: ``tau dv/dt = K (g - x) - D v ...``).
    eps : float
        Phase constant of ``tau ds/dt = -eps s``.
    centres, widths : ndarray, shape (n_basis,)
        Basis of ``psi_i(s) = exp(-b_i (s - c_i)^2)``.
    t_end : float, optional
        Last sample time [s]; default ``tau``. Later times are fine: the phase keeps decaying
        and the system settles on the goal.
    oversample : int
        Fine steps per output step (1 is enough at 1 kHz; raise it for coarse ``dt``).

    Returns
    -------
    RolloutOperator
    """
    dt = check_dt(dt)
    tau = check_dt(tau, "tau")
    K = positive_float(K, "K")
    D = positive_float(D, "D")
    eps = positive_float(eps, "eps")
    oversample = positive_int(oversample, "oversample")
    t_end = tau if t_end is None else check_dt(t_end, "t_end")
    centres = np.asarray(centres, dtype=np.float64)
    widths = np.asarray(widths, dtype=np.float64)
    check_size(centres.shape[0], MAX_BASIS_FUNCTIONS, "basis functions (MAX_BASIS_FUNCTIONS)")
    # extreme but valid constants (K = 1e308) overflow somewhere in the build: the result is
    # checked for finiteness at each stage instead of warning on the way
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        return _build(dt, tau, K, D, eps, centres, widths, t_end, oversample)


def _build(dt: float, tau: float, K: float, D: float, eps: float, centres: np.ndarray, widths: np.ndarray,
           t_end: float, oversample: int) -> RolloutOperator:
    t = time_grid(dt, t_end)  # (n_steps,)
    n_steps = t.shape[0]
    h = dt / oversample
    n_fine = (n_steps - 1) * oversample + 1
    check_size(n_fine, MAX_ROLLOUT_SAMPLES, f"roll-out samples with oversample={oversample} (MAX_ROLLOUT_SAMPLES)")
    check_size(n_fine * (2 + centres.shape[0]), MAX_OPERATOR_ENTRIES,
               f"operator entries, {n_fine:,} samples x {2 + centres.shape[0]} columns (MAX_OPERATOR_ENTRIES)",
               "use a coarser dt, a shorter t_end or fewer basis functions")
    t_fine = h * np.arange(n_fine)  # (n_fine,)
    s = phase(t_fine, tau, eps)  # (n_fine,)
    ds_dt = -eps / tau * s

    # Input of each parameter column, u = sum_c u_c theta_c, and its time derivative
    # (the cubic hold needs both): x0 -> K s, g -> K (1 - s), w_i -> K phi_i(s).
    n_cols = 2 + centres.shape[0]
    U = np.empty((n_fine, n_cols))  # (n_fine, n_cols)
    dU = np.empty((n_fine, n_cols))  # d/dt, (n_fine, n_cols)
    phi, dphi_ds = forcing_features(s, centres, widths, derivative=True)
    U[:, 0] = K * s
    U[:, 1] = -K * np.expm1(-eps * t_fine / tau)  # K (1 - s), exact near t = 0
    U[:, 2:] = K * phi
    dU[:, 0] = K * ds_dt
    dU[:, 1] = -K * ds_dt
    dU[:, 2:] = K * dphi_ds * ds_dt[:, None]
    dU *= h  # the hold works in normalised time

    A = np.array([[0.0, 1.0], [-K, -D]]) / tau
    B = np.array([[0.0], [1.0]]) / tau
    if not (np.isfinite(A * h).all() and np.isfinite(U).all() and np.isfinite(dU).all()):
        raise ValidationError(
            f"K={K!r}, D={D!r}, tau={tau!r} s and dt={dt!r} s overflow the roll-out operator "
            "(the time scales are too far apart for float64)"
        )
    try:
        Ad, Ga, Gb, Gc, Gd = hermite_discretisation(A, B, h)
    except (ValueError, np.linalg.LinAlgError):  # scipy's expm refuses what overflows inside it
        Ad = np.full((2, 2), np.nan)
    if not np.isfinite(Ad).all():
        raise ValidationError(
            f"K={K!r}, D={D!r}, tau={tau!r} s and dt={dt!r} s overflow the roll-out operator "
            "(the time scales are too far apart for float64)"
        )

    # Work in the Schur basis of Ad: z = Q y, y_{k+1} = T y_k + Q^H (hold terms).
    T, Q = _schur_basis(Ad)
    G = Q.conj().T @ np.hstack([Ga, Gb, Gc, Gd])  # (2, 4): rows are Schur states
    q = []
    for i in range(2):
        # q_0 is the initial state (only the x0 column starts away from 0: x(0) = x0, v(0) = 0);
        # q_{k+1} is the hold's contribution over step k.
        qi = np.empty((n_fine, n_cols), dtype=G.dtype)  # (n_fine, n_cols)
        qi[0] = 0.0
        qi[0, 0] = Q.conj()[0, i]
        qi[1:] = G[i, 0] * U[:-1] + G[i, 1] * dU[:-1] + G[i, 2] * U[1:] + G[i, 3] * dU[1:]
        q.append(qi)
    y1, y2 = _triangular_response(T, q[0], q[1])
    y1, y2 = y1[::oversample], y2[::oversample]  # (n_steps, n_cols)
    x = Q[0, 0] * y1 + Q[0, 1] * y2
    v = Q[1, 0] * y1 + Q[1, 1] * y2  # tau-scaled velocity
    x, v = (x.real.copy(), v.real.copy()) if np.iscomplexobj(x) else (x, v)
    x[0] = 0.0  # the initial state is known exactly; do not keep the basis change's round-off
    x[0, 0] = 1.0
    v[0] = 0.0
    U_out = U[::oversample]  # (n_steps, n_cols)

    acc = (U_out - K * x - D * v) / tau**2  # ODE right-hand side at exact states
    # Stored transposed, (3, n_cols, n_steps): applying it is a well-shaped GEMM per quantity,
    # theta (n_rows, n_cols) @ PT[k], several times faster than P @ theta.T. One GEMM per
    # quantity rather than one over all three keeps a single roll-out below OpenBLAS's
    # threading threshold: on a loaded machine a threaded small GEMM can stall for ms.
    PT = np.ascontiguousarray(np.stack([x.T, (v / tau).T, acc.T]))
    if not np.isfinite(PT).all():
        raise ValidationError(
            f"the roll-out operator for tau={tau!r} s, dt={dt!r} s, K={K!r}, D={D!r}, eps={eps!r} is not finite "
            "(the time scales are too far apart for float64)"
        )
    for arr in (t, PT):
        arr.setflags(write=False)
    return RolloutOperator(t, PT, tau, K, D, eps, dt, float(np.abs(PT).max()))


@lru_cache(maxsize=16)
def _cached(
    dt: float,
    tau: float,
    K: float,
    D: float,
    eps: float,
    centres: tuple[float, ...],
    widths: tuple[float, ...],
    t_end: float,
    oversample: int,
) -> RolloutOperator:
    return build_rollout_operator(
        dt, tau, K, D, eps, np.array(centres), np.array(widths), t_end=t_end, oversample=oversample
    )


def rollout_operator(
    dt: float,
    tau: float,
    K: float,
    D: float,
    eps: float,
    centres: np.ndarray,
    widths: np.ndarray,
    *,
    t_end: float | None = None,
    oversample: int = DEFAULT_OVERSAMPLE,
) -> RolloutOperator:
    """Cached :func:`build_rollout_operator`, keyed by every argument (16 most recent kept;
    one is ~3.8 MB for 5 s at 1 kHz with 30 basis functions).

    The returned arrays are read-only and shared: copy before modifying.
    """
    dt = check_dt(dt)
    tau = check_dt(tau, "tau")
    t_end = tau if t_end is None else check_dt(t_end, "t_end")
    return _cached(
        dt,
        tau,
        positive_float(K, "K"),
        positive_float(D, "D"),
        positive_float(eps, "eps"),
        tuple(np.asarray(centres, dtype=np.float64).ravel().tolist()),
        tuple(np.asarray(widths, dtype=np.float64).ravel().tolist()),
        t_end,
        positive_int(oversample, "oversample"),
    )


def stack_parameters(start: np.ndarray, goal: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """Stack ``theta = [x0, g, w]`` per dimension, broadcasting batch axes.

    Parameters
    ----------
    start, goal : ndarray, shape (n_dims,) or (n_batch, n_dims)
    weights : ndarray, shape (n_dims, n_basis) or (n_batch, n_dims, n_basis)

    Returns
    -------
    ndarray, shape (n_dims, 2 + n_basis) or (n_batch, n_dims, 2 + n_basis)
    """
    n_dims, n_basis = weights.shape[-2:]
    if start.ndim == 1 and goal.ndim == 1 and weights.ndim == 2:
        batch: tuple[int, ...] = ()  # one roll-out: nothing to broadcast (broadcast_shapes costs ~5 us)
    else:
        batch = np.broadcast_shapes(start.shape[:-1], goal.shape[:-1], weights.shape[:-2])
    theta = np.empty(batch + (n_dims, 2 + n_basis))
    theta[..., 0] = start
    theta[..., 1] = goal
    theta[..., 2:] = weights
    return theta


def apply_operator(op: RolloutOperator, theta: np.ndarray) -> Rollout:
    """Roll out ``theta`` (from :func:`stack_parameters`) through ``op``: one batched GEMM for all three quantities.

    A single roll-out of up to three dimensions is instead one matrix-vector product per
    dimension and quantity (:func:`matvec_rows`: faster for so few rows).

    Parameters
    ----------
    op : RolloutOperator
    theta : ndarray, shape (n_dims, n_cols) or (n_batch, n_dims, n_cols)

    Returns
    -------
    Rollout
        Arrays (n_steps, n_dims) or (n_batch, n_steps, n_dims).
    """
    if theta.shape[-1] != op.n_columns:
        raise ValidationError(
            f"theta has {theta.shape[-1]} columns, the operator expects {op.n_columns} (2 + n_basis)"
        )
    lead = theta.shape[:-2]
    n_dims, n_cols = theta.shape[-2:]
    flat = theta.reshape(-1, n_cols)  # (n_batch * n_dims, n_cols)
    check_rollout_size(flat.shape[0], op.n_steps)
    if use_matvec(flat.shape[0]):
        out = matvec_rows(flat, op.PT)  # (3, n_dims, n_steps)
    else:
        out = np.matmul(flat[None], op.PT)  # (3, n_batch * n_dims, n_steps), a GEMM per quantity
    _check_finite(out, float(np.abs(flat).sum(axis=1).max(initial=0.0)) * op.max_abs, flat)
    return _split(op, out.reshape((3,) + lead + (n_dims, op.n_steps)))


#: up to this many trajectories a roll-out is one matrix-vector product per trajectory and
#: quantity rather than a GEMM per quantity (measured with OpenBLAS 0.3.31 on Haswell kernels,
#: (3 x 32) @ (32 x 5001): 3 products 140 us, one GEMM 187 us; 4 rows: the GEMM is faster, but
#: it goes multi-threaded there), unless the BLAS runs such a GEMM fast (see use_matvec).
_MATVEC_MAX_ROWS = 3


def use_matvec(n_rows: int) -> bool:
    """Whether a product of ``n_rows`` rows (trajectories, or a fit's dimensions) goes through
    :func:`matvec_rows`: up to :data:`_MATVEC_MAX_ROWS` rows, unless the BLAS's GEMM is fast
    for so few rows (:func:`dmpmanifold._blas.few_row_gemm_is_fast`: OpenBLAS's AVX-512
    kernels, where the GEMM takes about half the time; ``benchmarks/bench_dmp.py`` prints both)."""
    return n_rows <= _MATVEC_MAX_ROWS and not few_row_gemm_is_fast()


def matvec_rows(rows: np.ndarray, stack: np.ndarray) -> np.ndarray:
    """``out[k] = rows @ stack[k]`` for each matrix of ``stack``, one matrix-vector product per row.

    Why not one GEMM per matrix: for a few rows OpenBLAS's GEMM runs its edge kernels, a few
    GFLOP/s (8 GB/s of operator read), while a matrix-vector product streams the matrix near
    memory speed (padding the rows to 4 makes the GEMM fast only by threading it, and a
    threaded small product on a loaded machine can stall for milliseconds). Each product sums
    in another order than the GEMM: the result agrees with it to a few ulps, and it was the
    same on 1 and 2 OpenBLAS threads where checked (2026-12-23).

    Parameters
    ----------
    rows : ndarray, shape (n_rows, n_cols)
    stack : ndarray, shape (n_mats, n_cols, n_out), C-contiguous

    Returns
    -------
    ndarray, shape (n_mats, n_rows, n_out)
    """
    rows = np.asarray(rows, dtype=np.float64)  # np.dot into a float64 out needs float64 operands
    out = np.empty((stack.shape[0], rows.shape[0], stack.shape[2]))
    for k in range(stack.shape[0]):
        mat = stack[k]  # (n_cols, n_out), contiguous
        for i in range(rows.shape[0]):
            np.dot(rows[i], mat, out=out[k, i])
    return out


def check_rollout_size(n_rows: int, n_steps: int) -> None:
    """Refuse a roll-out of ``n_rows`` (batch x dims) trajectories of ``n_steps`` above
    :data:`MAX_ROLLOUT_VALUES`, before it is allocated."""
    check_size(3 * n_rows * n_steps, MAX_ROLLOUT_VALUES,
               f"roll-out values, 3 x {n_rows:,} trajectories x {n_steps:,} samples (MAX_ROLLOUT_VALUES)",
               "roll out in smaller batches")


def check_rollout_fields(fields: Any, known: tuple[str, ...] = ROLLOUT_FIELDS) -> tuple[int, ...]:
    """Indices into ``known`` of the requested ``fields`` (names, in the order given).

    Parameters
    ----------
    fields : str or sequence of str
    known : tuple of str
        The primitive's quantities: :data:`ROLLOUT_FIELDS` for a position DMP (the pose and
        orientation DMPs pass their own).

    Raises
    ------
    ValidationError
        Not a non-empty sequence of distinct names from ``known``.
    """
    if isinstance(fields, str):
        fields = (fields,)
    try:
        names = tuple(fields)
    except TypeError:
        raise ValidationError(f"fields must be a tuple of names from {known}, got {fields!r}") from None
    if not names:
        raise ValidationError(f"fields must name at least one of {known}")
    # "in" on a tuple of str compares with ==: an unhashable or odd name is unknown, not a crash
    unknown = [n for n in names if not (isinstance(n, str) and n in known)]
    if unknown:
        raise ValidationError(f"fields: unknown name(s) {unknown}; known: {known}")
    if len(set(names)) != len(names):
        raise ValidationError(f"fields names a quantity twice: {names}")
    return tuple(known.index(n) for n in names)


def _check_dtype(dtype: Any) -> np.dtype:
    try:
        dt = np.dtype(dtype)
    except TypeError:
        dt = None
    if dt is None or dt.type not in ROLLOUT_DTYPES:
        raise ValidationError(f"dtype must be numpy.float64 or numpy.float32, got {dtype!r}")
    return dt


#: the array types ``out=`` accepts: plain arrays, and the subclasses checked to receive the
#: plain array's numbers (a memmap writes a roll-out straight to a file; np.matrix worked
#: before this check existed and gives the same values, so it stays accepted).
_OUT_TYPES: tuple[type, ...] = (np.ndarray, np.memmap, np.matrix)


def _check_out(out: Any, fields: tuple[int, ...], shape: tuple[int, ...], dtype: Any,
               known: tuple[str, ...] = ROLLOUT_FIELDS,
               shapes: Sequence[tuple[int, ...]] | None = None) -> tuple[list[np.ndarray], np.dtype]:
    """The caller's ``out`` buffers (one per field) after the checks, and the dtype they fix.

    ``shapes``: one shape per field where they differ (a quaternion has 4 components, an
    angular velocity 3); otherwise every field has ``shape``.
    """
    names = [known[k] for k in fields]
    shapes = [shape] * len(fields) if shapes is None else list(shapes)
    bufs = list(out) if isinstance(out, (tuple, list)) else [out]
    if len(bufs) != len(fields):
        raise ValidationError(
            f"out must hold one array per requested field ({len(fields)}: {names}), got {len(bufs)}")
    want = None if dtype is None else _check_dtype(dtype)
    for name, b, shape in zip(names, bufs, shapes):
        if not isinstance(b, np.ndarray):
            raise ValidationError(f"out for {name!r} must be a numpy array, got {type(b).__name__}")
        if type(b) not in _OUT_TYPES:
            # a subclass may redefine the products written into it (a MaskedArray's matmul
            # broadcasts its mask and fails deep inside): only the layouts checked to give
            # the plain array's numbers are taken
            raise ValidationError(
                f"out for {name!r} must be a plain numpy.ndarray (or numpy.memmap), got the subclass "
                f"{type(b).__module__}.{type(b).__name__} (pass np.empty({shape}) and convert afterwards)")
        if b.shape != shape:
            raise ValidationError(f"out for {name!r} has shape {b.shape}, the roll-out needs {shape}")
        if b.dtype.type not in ROLLOUT_DTYPES:
            raise ValidationError(f"out for {name!r} has dtype {b.dtype}, expected float64 or float32")
        want = b.dtype if want is None else want
        if b.dtype != want:
            raise ValidationError(f"out for {name!r} has dtype {b.dtype}, the roll-out is computed in {want}")
        if not b.flags.c_contiguous:
            raise ValidationError(f"out for {name!r} must be C-contiguous (np.empty({shape}) or np.ascontiguousarray)")
        if not b.flags.writeable:
            raise ValidationError(f"out for {name!r} is read-only")
    for i in range(len(bufs)):
        for j in range(i):
            if np.may_share_memory(bufs[i], bufs[j]):  # exact for C-contiguous arrays
                raise ValidationError(f"out arrays for {names[j]!r} and {names[i]!r} overlap")
    return bufs, want


def apply_operator_fields(
    op: RolloutOperator,
    start: np.ndarray,
    goal: np.ndarray,
    weights: np.ndarray,
    fields: tuple[int, ...],
    dtype: Any = None,
    out: Any = None,
) -> tuple[tuple[int, ...], np.ndarray | None, list[np.ndarray]]:
    """Roll out only the requested quantities, in ``dtype``, into C-contiguous (or the caller's) arrays.

    The same linear map as :func:`apply_operator`, ``quantity[..., t, d] = P[t] @ theta_d``,
    written straight into arrays laid out as the result, ``(n_batch, n_steps, n_dims)``, so
    that nothing is allocated (or first touched) but what the caller keeps:

    * one weights for many start/goal pairs: ``out.reshape(n_batch, n_steps * n_dims) =
      [x0, g, 1] @ E`` with ``E[(d), (t, j)] = P_x0[t] delta_dj``, ``E[(n_dims + d), (t, j)] =
      P_g[t] delta_dj`` and ``E[(2 n_dims), (t, j)] = (P_w w^T)[t, j]``: one GEMM with
      ``2 n_dims + 1`` inner products per value (memory-bound);
    * per-member weights: ``out[b] = P @ theta_b^T``, a GEMM per member.

    Parameters
    ----------
    op : RolloutOperator
    start, goal : ndarray, shape (n_dims,) or (n_batch, n_dims)
    weights : ndarray, shape (n_dims, n_basis) or (n_batch, n_dims, n_basis)
    fields : tuple of int
        Indices into :data:`ROLLOUT_FIELDS` (:func:`check_rollout_fields`).
    dtype : numpy.float64 or numpy.float32, optional
        Default: the dtype of ``out``, else float64. float32 computes in float32 (the operator
        rounded to float32: ~1e-7 relative, far below a millimetre on a metre-sized motion).
    out : ndarray or sequence of ndarray, optional
        One C-contiguous, writeable array per field, of the result's shape and ``dtype``;
        written in place and returned.

    Returns
    -------
    fields : tuple of int
    batch_shape : tuple
        ``(n_batch,)`` or ``()``.
    arrays : list of ndarray
        One per field, shape (n_batch, n_steps, n_dims) or (n_steps, n_dims).
    """
    n_dims, n_basis = weights.shape[-2:]
    if n_basis + 2 != op.n_columns:
        raise ValidationError(f"weights have {n_basis} basis functions, the operator expects {op.n_basis}")
    batch = np.broadcast_shapes(start.shape[:-1], goal.shape[:-1], weights.shape[:-2])
    n_batch = int(np.prod(batch, dtype=np.int64)) if batch else 1
    n_steps = op.n_steps
    shape = batch + (n_steps, n_dims)
    arrays, dt = prepare_field_outputs(out, fields, shape, dtype, n_batch * n_dims, n_steps)
    x0 = np.broadcast_to(start, batch + (n_dims,)).reshape(n_batch, n_dims)
    g = np.broadcast_to(goal, batch + (n_dims,)).reshape(n_batch, n_dims)
    shared = weights.ndim == 2
    if shared:
        theta_bound = (np.abs(x0) + np.abs(g)).max(initial=0.0) + np.abs(weights).sum(axis=1).max(initial=0.0)
        # [x0, g, 1] per member (n_batch, 2 n_dims + 1)
        M = np.empty((n_batch, 2 * n_dims + 1), dtype=dt)
        M[:, :n_dims] = x0
        M[:, n_dims : 2 * n_dims] = g
        M[:, 2 * n_dims] = 1.0
        eye = np.eye(n_dims)
        for k, arr in zip(fields, arrays):
            E = np.empty((2 * n_dims + 1, n_steps, n_dims))  # (2 n_dims + 1, n_steps, n_dims)
            E[:n_dims] = op.PT[k, 0][None, :, None] * eye[:, None, :]
            E[n_dims : 2 * n_dims] = op.PT[k, 1][None, :, None] * eye[:, None, :]
            E[2 * n_dims] = (weights @ op.PT[k, 2:]).T  # the shared part P_w w^T (n_steps, n_dims)
            matmul_rows_into(M, E.reshape(2 * n_dims + 1, n_steps * n_dims).astype(dt, copy=False),
                             arr.reshape(n_batch, n_steps * n_dims))
    else:
        w = np.broadcast_to(weights, batch + (n_dims, n_basis)).reshape(n_batch, n_dims, n_basis)
        theta = np.empty((n_batch, 2 + n_basis, n_dims), dtype=dt)  # theta_b^T per member
        theta[:, 0] = x0
        theta[:, 1] = g
        theta[:, 2:] = w.swapaxes(1, 2)
        theta_bound = float(np.abs(theta).sum(axis=1).max(initial=0.0))
        for k, arr in zip(fields, arrays):
            P = op.PT[k].T.astype(dt)  # (n_steps, n_cols), C-contiguous copy
            np.matmul(P[None], theta, out=arr.reshape(n_batch, n_steps, n_dims))
    # float32 overflows at 3.4e38: the same bound argument, scaled to the type
    safe = _SAFE_BOUND if dt == np.float64 else 1e36
    # "not <": a NaN bound (NaN among the parameters) must not pass as small
    if not float(theta_bound) * op.max_abs < safe:
        _refuse_nonfinite_parameters(start, goal, weights)
        for arr in arrays:
            if not np.isfinite(arr).all():
                raise ValidationError("the roll-out overflows: start, goal or weights are too large for this operator"
                                      + (" in float32" if dt == np.float32 else ""))
    return fields, batch, arrays


def prepare_field_outputs(out: Any, fields: tuple[int, ...], shape: tuple[int, ...], dtype: Any,
                          n_trajectories: int, n_steps: int, *, known: tuple[str, ...] = ROLLOUT_FIELDS,
                          shapes: Sequence[tuple[int, ...]] | None = None) -> tuple[list[np.ndarray], np.dtype]:
    """The arrays a fields-only roll-out writes: the caller's ``out`` (checked) or new ones.

    Parameters
    ----------
    shape : tuple
        The result's shape per field, ``(..., n_steps, n_dims)``.
    n_trajectories, n_steps : int
        Batch x dims, and samples: for the allocation limit (ignored with ``shapes``).
    known : tuple of str
        The names ``fields`` indexes (:func:`check_rollout_fields`), used in the messages.
    shapes : sequence of tuple, optional
        One shape per field, where they differ (orientation: quaternions of 4 components,
        angular velocities of 3); the allocation limit then counts their values.

    Returns
    -------
    arrays : list of ndarray
        One C-contiguous array of ``shape`` (or its ``shapes`` entry) per field.
    dtype : numpy.dtype
    """
    if out is not None:
        return _check_out(out, fields, shape, dtype, known, shapes)
    dt = _check_dtype(np.float64 if dtype is None else dtype)
    # the limit is on what is allocated: MAX_ROLLOUT_VALUES float64 values' worth of bytes
    if shapes is None:
        check_size(len(fields) * n_trajectories * n_steps * dt.itemsize // 8, MAX_ROLLOUT_VALUES,
                   f"roll-out values ({len(fields)} field(s) x {n_trajectories:,} trajectories x {n_steps:,} "
                   f"samples, in {dt.itemsize}-byte units of 8) (MAX_ROLLOUT_VALUES)",
                   "roll out in smaller batches, fewer fields, float32, or into out= buffers")
        return [np.empty(shape, dtype=dt) for _ in fields], dt
    n_values = sum(math.prod(s) for s in shapes)
    listed = ", ".join(f"{known[k]} {tuple(s)}" for k, s in zip(fields, shapes))
    check_size(n_values * dt.itemsize // 8, MAX_ROLLOUT_VALUES,
               f"roll-out values ({listed}, in {dt.itemsize}-byte units of 8) (MAX_ROLLOUT_VALUES)",
               "roll out in smaller batches, fewer fields, float32, or into out= buffers")
    return [np.empty(s, dtype=dt) for s in shapes], dt


def write_member_products(coeff: np.ndarray, rows: np.ndarray, out: np.ndarray) -> None:
    """``out[b, t, i] = sum_j coeff[b, i, j] rows[j, t]`` as one GEMM into ``out``'s own layout.

    ``out.reshape(n_batch, n_steps * n_dims) = coeff.reshape(n_batch, n_dims * m) @ E`` with
    ``E[(i, j), (t, k)] = rows[j, t] delta_ik``: no temporary of the output's size, and the
    output is written once, in place (memory-bound for small ``m``).

    Parameters
    ----------
    coeff : ndarray, shape (n_batch, n_dims, m)
    rows : ndarray, shape (m, n_steps)
    out : ndarray, shape (n_batch, n_steps, n_dims), C-contiguous; its dtype is the compute type
    """
    n_batch, n_dims, m = coeff.shape
    n_steps = rows.shape[1]
    E = rows[None, :, :, None] * np.eye(n_dims)[:, None, None, :]  # (n_dims, m, n_steps, n_dims)
    matmul_rows_into(coeff.reshape(n_batch, n_dims * m).astype(out.dtype, copy=False),
                     E.reshape(n_dims * m, n_steps * n_dims).astype(out.dtype, copy=False),
                     out.reshape(n_batch, n_steps * n_dims))


#: a bound on |roll-out| below this proves every value finite (float64 overflows at 1.8e308)
_SAFE_BOUND = 1e300


def _refuse_nonfinite_parameters(start: np.ndarray, goal: np.ndarray, weights: np.ndarray) -> None:
    """Raise, naming them, if any of ``start``, ``goal``, ``weights`` hold NaN or infinity.

    Called only once the output bound is not below the safe limit. The callers check what
    they are given, but a DMP checks its learned ``weights_``/``start_``/``goal_`` once per
    object assigned: an in-place edit (``weights_ += update`` with a NaN in it) reaches the
    product unchecked, and used to come back as NaN (``fields=``) or as "too large".
    """
    bad = [name for name, a in (("start", start), ("goal", goal), ("weights", weights)) if not np.isfinite(a).all()]
    if bad:
        raise ValidationError(
            f"the roll-out would not be finite: {' and '.join(bad)} hold(s) NaN or infinite values (an array "
            "changed in place after it was checked, e.g. weights_ += an update holding NaN?)")


def _check_finite(out: np.ndarray, bound: float, theta: np.ndarray | None = None) -> None:
    # |out| <= (row sums of |theta|) * max|PT| = bound: scanning the output (as large as the
    # roll-out itself, and memory-bound) is needed only when that bound cannot rule overflow out
    if bound < _SAFE_BOUND:
        return
    if theta is not None and not math.isfinite(bound):  # NaN or inf among the parameters
        _refuse_nonfinite_parameters(theta[..., 0], theta[..., 1], theta[..., 2:])
    if not np.isfinite(out).all():
        raise ValidationError("the roll-out overflows: start, goal or weights are too large for this operator")


def _split(op: RolloutOperator, out: np.ndarray) -> Rollout:
    """(3, ..., n_dims, n_steps) -> Rollout of transposed views (..., n_steps, n_dims), no copy."""
    out = out.swapaxes(-1, -2)
    return Rollout(op.t, out[0], out[1], out[2])


def apply_operator_shared_weights(
    op: RolloutOperator, start: np.ndarray, goal: np.ndarray, weights: np.ndarray
) -> Rollout:
    """Roll out a batch of start/goal pairs that share one set of weights.

    Same result as :func:`apply_operator` on the stacked parameters, cheaper: the weights'
    part ``P_w w_d`` is common to every member, so it is computed once and enters as
    ``n_dims`` extra operator rows; each member then needs ``2 + n_dims`` products per sample
    instead of ``2 + n_basis`` (memory-bound rather than compute-bound).

    Parameters
    ----------
    op : RolloutOperator
    start, goal : ndarray, shape (n_batch, n_dims) (either may also be (n_dims,))
    weights : ndarray, shape (n_dims, n_basis)

    Returns
    -------
    Rollout
        Arrays (n_batch, n_steps, n_dims).
    """
    n_dims, n_basis = weights.shape
    if n_basis + 2 != op.n_columns:
        raise ValidationError(f"weights have {n_basis} basis functions, the operator expects {op.n_basis}")
    x0, g = np.broadcast_arrays(np.atleast_2d(start), np.atleast_2d(goal))  # (n_batch, n_dims)
    n_batch = x0.shape[0]
    check_rollout_size(n_batch * n_dims, op.n_steps)
    A = np.empty((3, 2 + n_dims, op.n_steps))  # (3, 2 + n_dims, n_steps)
    A[:, :2] = op.PT[:, :2]
    A[:, 2:] = np.matmul(weights[None], op.PT[:, 2:])  # the shared part P_w w_d, a row per dimension
    M = np.zeros((n_batch, n_dims, 2 + n_dims))
    M[..., 0] = x0
    M[..., 1] = g
    M[:, np.arange(n_dims), 2 + np.arange(n_dims)] = 1.0  # pick this dimension's shared row
    out = np.matmul(M.reshape(n_batch * n_dims, 2 + n_dims)[None], A)  # (3, n_batch * n_dims, n_steps)
    # |out| <= (|x0| + |g| + sum |w_d|) * max|PT|, per row
    theta_bound = (np.abs(x0) + np.abs(g)).max(initial=0.0) + np.abs(weights).sum(axis=1).max(initial=0.0)
    bound = float(theta_bound) * op.max_abs
    if not math.isfinite(bound):
        _refuse_nonfinite_parameters(start, goal, weights)
    _check_finite(out, bound)
    return _split(op, out.reshape(3, n_batch, n_dims, op.n_steps))
