"""Orientation DMP on unit quaternions: Ude et al. 2014 in the Hoffmann et al. 2009 gains form.

    tau d(eta)/dt = K 2 log(g ⊗ q̄) - D eta - K 2 log(g ⊗ q̄0) s + K f(s)
    tau dq/dt     = ½ eta ⊗ q
    tau ds/dt     = -eps s,     f(s) = s sum_i psi_i(s) w_i / sum_i psi_i(s)

``q`` is the orientation (unit quaternion, ``w, x, y, z``), ``eta = tau omega`` the tau-scaled
world-frame angular velocity, ``2 log(g ⊗ q̄)`` the orientation error of
:func:`~dmpmanifold.dmp.quaternion.quaternion_error` (a rotation vector, taken the short way
round so that ``g`` and ``-g`` are the same goal). It is Ude, Nemec, Petrič, Morimoto (ICRA
2014) Eq. 16-17 with the gains written as our position DMP writes them
(:mod:`dmpmanifold.dmp.dmp`, Hoffmann et al. ICRA 2009): the forcing term is scaled by K and
the term ``- K e0 s`` (``e0`` the error at the start) removes the jump of the forcing term
when the goal moves. With the position ``x`` replaced by the rotation vector this is the
position DMP exactly; movement_primitives' ``CartesianDMP(smooth_scaling=True)`` has the same
form with ``alpha_y = D``, ``beta_y = K / D`` and a forcing term ``K f``.

Integration (:func:`integrate_orientation`). The state is kept in the chart centred on the
goal, ``q = sigma exp(u / 2) ⊗ g`` (``sigma = ±1`` keeps the output track continuous), where
the error is ``2 log(g ⊗ q̄) = -u`` while ``|u| <= pi``, and the kinematics are
``tau du/dt = J^-1(u) eta`` with the inverse left Jacobian of SO(3),

    J^-1(u) v = v - ½ u x v + (1 - (θ/2) cot(θ/2)) / θ^2  u x (u x v),     θ = |u|.

Classical RK4 integrates ``(u, eta)``; when ``|u|`` passes pi the chart is switched to the
short way, ``u <- u - 2 pi u / |u|`` (the same orientation, so ``sigma`` flips), at the
crossing located inside the step (regula falsi): no RK4 stage straddles the jump of the
short-way error. Every output
quaternion is then one exact exponential, ``exp(u / 2) ⊗ g``: unit norm to round-off, and
``q_{k+1} = exp(Ω / 2) ⊗ q_k`` with ``Ω`` the RK4 rotation increment (``≈ dt/tau eta``). The
internal step is ``dt`` split in ``ceil(dt / (tau / 1000))`` substeps; against an independent
``solve_ivp`` (DOP853, rtol 1e-11) of the quaternion ODE the track agrees to ~1e-10 rad
(tests/test_pose_dmp.py), and to ~2e-9 rad for a motion pushed past a half turn.

The fit is the classic forcing-term regression (the roll-out is nonlinear: there is no linear
roll-out operator as for the position DMP): with ``omega`` and ``d omega/dt`` from finite
differences of the sign-continuous demo,

    f_target = (tau^2 d omega/dt + D tau omega) / K - 2 log(g ⊗ q̄) + 2 log(g ⊗ q̄0) s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from .._validation import as_float_array, check_size
from ..errors import ValidationError
from .basis import DEFAULT_OVERLAP, forcing_features, phase
from .dmp import _UNCHECKED, MAX_COORDINATE, PrimitiveGains, check_times, demo_times_from_zero, least_squares_solver
from .operator import (
    MAX_OPERATOR_ENTRIES,
    MAX_ROLLOUT_SAMPLES,
    MAX_ROLLOUT_VALUES,
    check_dt,
    check_rollout_fields,
    prepare_field_outputs,
    time_grid,
)
from .quaternion import (
    angular_velocity,
    check_quaternions,
    exp,
    multiply,
    quaternion_error,
    sign_continuous,
)

__all__ = [
    "OrientationDMP",
    "OrientationRollout",
    "ORIENTATION_FIELDS",
    "STEPS_PER_TAU",
    "orientation_forcing_targets",
    "integrate_orientation",
    "inverse_left_jacobian",
]

#: internal RK4 steps per tau at least (the step is at most tau / 1000 = 5 ms at tau = 5 s;
#: the slowest rate of the system is ~3 / tau, so the RK4 error is ~1e-10 rad).
STEPS_PER_TAU: int = 1000
_TWO_PI = 2.0 * math.pi
_PI2 = math.pi * math.pi

#: the quantities an orientation roll-out can return (``fields=``), as
#: :class:`OrientationRollout` names them.
ORIENTATION_FIELDS: tuple[str, ...] = ("orientation", "angular_velocity", "angular_acceleration")
#: components per sample of each of :data:`ORIENTATION_FIELDS` (a quaternion, two 3-vectors).
_FIELD_WIDTHS: tuple[int, ...] = (4, 3, 3)


@dataclass(frozen=True, eq=False)
class OrientationRollout:
    """A sampled orientation motion, single or batched (physical units).

    A roll-out asked for some ``fields`` only (``OrientationDMP.rollout(...,
    fields=("orientation",))``) holds None for the others.

    Attributes
    ----------
    t : ndarray, shape (n_steps,)
        Sample times [s], from 0.
    orientation : ndarray, shape (n_steps, 4) or (n_batch, n_steps, 4)
        Unit quaternions ``w, x, y, z``, sign-continuous, starting on the given start.
    angular_velocity : ndarray, shape (n_steps, 3) or (n_batch, n_steps, 3)
        World-frame ``omega = eta / tau`` [rad/s].
    angular_acceleration : ndarray, same shape as ``angular_velocity``
        ``d omega / dt = (d eta / dt) / tau`` [rad/s^2] from the ODE at the samples.
        Each may be None when the roll-out was asked for other fields only.
    """

    t: np.ndarray
    orientation: np.ndarray | None
    angular_velocity: np.ndarray | None
    angular_acceleration: np.ndarray | None

    @property
    def is_batch(self) -> bool:
        """True when the arrays carry a leading batch axis."""
        for a in (self.orientation, self.angular_velocity, self.angular_acceleration):
            if a is not None:
                return a.ndim == 3
        raise ValueError("an OrientationRollout needs at least one of its three quantities")

    @property
    def n_steps(self) -> int:
        return int(self.t.shape[0])


# --------------------------------------------------------------------------- pure functions


def inverse_left_jacobian(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``J^-1(u) v``: rotation-vector rate of the rotation ``exp(u/2)`` turning at ``v``.

    If ``q = exp(u / 2) ⊗ g`` and ``dq/dt = ½ omega ⊗ q`` then ``du/dt = J^-1(u) omega`` with

        J^-1(u) v = v - ½ u x v + c(θ) u x (u x v),   c(θ) = (1 - (θ/2) cot(θ/2)) / θ^2,

    ``θ = |u| < 2 pi`` (``c -> 1/12`` as θ -> 0). Batched, shapes (..., 3).
    """
    u = np.asarray(u, dtype=np.float64)
    v = np.asarray(v, dtype=np.float64)
    th2 = np.sum(u * u, axis=-1, keepdims=True)
    th = np.sqrt(th2)
    small = th < 1e-2
    with np.errstate(divide="ignore", invalid="ignore"):
        big = (1.0 - 0.5 * th / np.tan(0.5 * th)) / th2
    c = np.where(small, 1.0 / 12.0 + th2 / 720.0 + th2 * th2 / 30240.0, big)
    uxv = np.cross(u, v)
    return v - 0.5 * uxv + c * np.cross(u, uxv)


def orientation_forcing_targets(
    s: np.ndarray,
    errors: np.ndarray,
    omega: np.ndarray,
    domega: np.ndarray,
    error0: np.ndarray,
    tau: float,
    K: float,
    D: float,
) -> np.ndarray:
    """Forcing term a demo requires, solved from the orientation DMP with ``eta = tau omega``:

        f = (tau^2 d omega/dt + D tau omega) / K - e + e0 s,     e = 2 log(g ⊗ q̄)

    Parameters
    ----------
    s : ndarray, shape (n,)
        Phase at the samples.
    errors : ndarray, shape (n, 3)
        ``e`` at the samples [rad]; ``error0`` (3,) is ``e`` at the start.
    omega, domega : ndarray, shape (n, 3)
        World-frame angular velocity [rad/s] and its time derivative [rad/s^2].

    Returns
    -------
    ndarray, shape (n, 3)
    """
    return (tau**2 * domega + D * tau * omega) / K - errors + np.asarray(error0)[None, :] * s[:, None]


def integrate_orientation(
    n_samples: int,
    dt: float,
    start: np.ndarray,
    goal: np.ndarray,
    weights: np.ndarray,
    centres: np.ndarray,
    widths: np.ndarray,
    tau: float,
    K: float,
    D: float,
    eps: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Roll the orientation DMP out from rest at ``start`` (see the module docstring).

    Parameters
    ----------
    n_samples : int
        Output samples at ``t_k = k dt``, ``k = 0 .. n_samples - 1``.
    dt : float
        Output sample period [s].
    start, goal : ndarray, shape (4,)
        Unit quaternions (not checked).
    weights : ndarray, shape (3, n_basis)
    centres, widths : ndarray, shape (n_basis,)
    tau, K, D, eps : float

    Returns
    -------
    q : ndarray, shape (n_samples, 4)
        Orientation, sign-continuous, ``q[0] = start``.
    omega, domega : ndarray, shape (n_samples, 3)
        Angular velocity [rad/s] and acceleration [rad/s^2] (world frame).
    """
    U, E, S, Gs = _integrate_chart(n_samples, dt, start, goal, weights, centres, widths, tau, K, D, eps)
    return _chart_orientation(U, S, start, goal), E / tau, _chart_angular_acceleration(U, E, Gs, tau, K, D)


def _chart_orientation(U: np.ndarray, S: np.ndarray, start: np.ndarray, goal: np.ndarray) -> np.ndarray:
    """Quaternions ``sigma exp(u / 2) ⊗ g`` of the integrated chart, shape (n_samples, 4).

    One vectorised pass; ``sigma0`` makes ``q[0]`` the given ``start`` (not ``-start``).
    """
    q = multiply(exp(0.5 * U), goal[None, :])  # (n_samples, 4)
    sigma0 = 1.0 if float(np.dot(q[0], start)) >= 0.0 else -1.0
    q *= (sigma0 * S)[:, None]
    return q


def _chart_angular_acceleration(U: np.ndarray, E: np.ndarray, Gs: np.ndarray, tau: float, K: float,
                               D: float) -> np.ndarray:
    """``d omega / dt = (G - K u - D eta) / tau^2`` at the samples [rad/s^2], shape (n_samples, 3)."""
    return (Gs - K * U - D * E) / tau**2


def _integrate_chart(
    n_samples: int,
    dt: float,
    start: np.ndarray,
    goal: np.ndarray,
    weights: np.ndarray,
    centres: np.ndarray,
    widths: np.ndarray,
    tau: float,
    K: float,
    D: float,
    eps: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The RK4 integration of :func:`integrate_orientation`, in the goal-centred chart.

    Returns
    -------
    U, E : ndarray, shape (n_samples, 3)
        ``u`` and ``eta`` at the samples.
    S : ndarray, shape (n_samples,)
        The chart sign ``sigma`` at the samples.
    Gs : ndarray, shape (n_samples, 3)
        ``G = K (u0 s + f)`` at the samples.
    """
    sub = max(1, math.ceil(dt * STEPS_PER_TAU / tau - 1e-9))
    h = dt / sub
    n_steps = (n_samples - 1) * sub
    # the forcing term at every half step is held at once (with ~5 temporaries of its size):
    # t_end = 4000 s at tau = 5 s asked for ~11 GB, where the position DMP refuses by name
    check_size((2 * n_steps + 1) * centres.shape[0], MAX_OPERATOR_ENTRIES,
               f"orientation forcing values, {2 * n_steps + 1:,} RK4 half steps x {centres.shape[0]} basis "
               "functions (MAX_OPERATOR_ENTRIES)",
               f"the internal step is at most tau / {STEPS_PER_TAU}: use a shorter t_end, a longer tau or fewer "
               "basis functions")
    # phase and forcing at every half step: RK4 evaluates at t_k, t_k + h/2, t_k + h
    t_half = 0.5 * h * np.arange(2 * n_steps + 1)  # (2 n_steps + 1,)
    s_half = phase(t_half, tau, eps)
    f_half = forcing_features(s_half, centres, widths) @ weights.T  # (2 n_steps + 1, 3)
    u0 = -quaternion_error(goal, start)  # (3,), |u0| <= pi
    # G = K (u0 s + f): the time-only part of tau d(eta)/dt = G - K u - D eta
    G = K * (u0[None, :] * s_half[:, None] + f_half)  # (2 n_steps + 1, 3)
    Gx, Gy, Gz = (G[:, i].tolist() for i in range(3))

    def jinv(ux: float, uy: float, uz: float, ex: float, ey: float, ez: float) -> tuple[float, float, float]:
        th2 = ux * ux + uy * uy + uz * uz
        if th2 < 1e-4:
            c = 1.0 / 12.0 + th2 * (1.0 / 720.0 + th2 / 30240.0)
        else:
            th = math.sqrt(th2)
            c = (1.0 - 0.5 * th / math.tan(0.5 * th)) / th2
        ax, ay, az = uy * ez - uz * ey, uz * ex - ux * ez, ux * ey - uy * ex  # u x eta
        bx, by, bz = uy * az - uz * ay, uz * ax - ux * az, ux * ay - uy * ax  # u x (u x eta)
        return ex - 0.5 * ax + c * bx, ey - 0.5 * ay + c * by, ez - 0.5 * az + c * bz

    def rk4(x: tuple[float, ...], g0: tuple[float, ...], g1: tuple[float, ...], g2: tuple[float, ...],
            hu: float) -> tuple[float, ...]:
        """One RK4 step of (u, eta) over h = hu tau, with G at its start, middle and end."""
        ux, uy, uz, ex, ey, ez = x
        hh = 0.5 * hu
        a1x, a1y, a1z = jinv(ux, uy, uz, ex, ey, ez)
        b1x, b1y, b1z = g0[0] - K * ux - D * ex, g0[1] - K * uy - D * ey, g0[2] - K * uz - D * ez
        vx, vy, vz = ux + hh * a1x, uy + hh * a1y, uz + hh * a1z
        wx, wy, wz = ex + hh * b1x, ey + hh * b1y, ez + hh * b1z
        a2x, a2y, a2z = jinv(vx, vy, vz, wx, wy, wz)
        b2x, b2y, b2z = g1[0] - K * vx - D * wx, g1[1] - K * vy - D * wy, g1[2] - K * vz - D * wz
        vx, vy, vz = ux + hh * a2x, uy + hh * a2y, uz + hh * a2z
        wx, wy, wz = ex + hh * b2x, ey + hh * b2y, ez + hh * b2z
        a3x, a3y, a3z = jinv(vx, vy, vz, wx, wy, wz)
        b3x, b3y, b3z = g1[0] - K * vx - D * wx, g1[1] - K * vy - D * wy, g1[2] - K * vz - D * wz
        vx, vy, vz = ux + hu * a3x, uy + hu * a3y, uz + hu * a3z
        wx, wy, wz = ex + hu * b3x, ey + hu * b3y, ez + hu * b3z
        a4x, a4y, a4z = jinv(vx, vy, vz, wx, wy, wz)
        b4x, b4y, b4z = g2[0] - K * vx - D * wx, g2[1] - K * vy - D * wy, g2[2] - K * vz - D * wz
        h6 = hu / 6.0
        return (
            ux + h6 * (a1x + 2.0 * (a2x + a3x) + a4x),
            uy + h6 * (a1y + 2.0 * (a2y + a3y) + a4y),
            uz + h6 * (a1z + 2.0 * (a2z + a3z) + a4z),
            ex + h6 * (b1x + 2.0 * (b2x + b3x) + b4x),
            ey + h6 * (b1y + 2.0 * (b2y + b3y) + b4y),
            ez + h6 * (b1z + 2.0 * (b2z + b3z) + b4z),
        )

    def g_at(tt: float) -> tuple[float, ...]:
        ss = phase(np.array([tt]), tau, eps)
        gg = K * (u0 * ss[0] + (forcing_features(ss, centres, widths) @ weights.T)[0])
        return tuple(gg.tolist())

    def norm_u(x: tuple[float, ...]) -> float:
        return math.sqrt(x[0] * x[0] + x[1] * x[1] + x[2] * x[2])

    def recharted(x: tuple[float, ...]) -> tuple[float, ...]:
        th = norm_u(x)
        r = (th - _TWO_PI) / th
        return (x[0] * r, x[1] * r, x[2] * r, x[3], x[4], x[5])

    # Scalar Python floats: the state is 6 numbers, for which NumPy's per-call cost would
    # dominate (measured ~8x slower).
    hu = h / tau
    G_rows = list(zip(Gx, Gy, Gz))
    x = tuple(float(v) for v in u0) + (0.0, 0.0, 0.0)
    sigma = 1.0
    U = np.empty((n_samples, 3))
    E = np.empty((n_samples, 3))
    S = np.empty(n_samples)
    U[0] = x[:3]
    E[0] = 0.0
    S[0] = sigma
    out = 1
    for k in range(n_steps):
        i0 = 2 * k
        xn = rk4(x, G_rows[i0], G_rows[i0 + 1], G_rows[i0 + 2], hu)
        if xn[0] * xn[0] + xn[1] * xn[1] + xn[2] * xn[2] > _PI2:
            # Past a half turn from the goal: the short-way error jumps to the other side.
            # Locate the crossing |u| = pi in the step (regula falsi, Illinois), integrate to
            # it, switch the chart (the same orientation, so sigma flips) and finish the
            # step: an RK4 stage must not straddle the jump (that costs O(h) accuracy).
            tk = k * h
            lo, flo, hi, fhi = 0.0, norm_u(x) - math.pi, 1.0, norm_u(xn) - math.pi
            side = 0
            for _ in range(30):
                a = hi - fhi * (hi - lo) / (fhi - flo)
                xa = rk4(x, G_rows[i0], g_at(tk + 0.5 * a * h), g_at(tk + a * h), a * hu)
                fa = norm_u(xa) - math.pi
                if abs(fa) < 1e-13 or hi - lo < 1e-14:
                    break
                if fa > 0.0:
                    hi, fhi = a, fa
                    if side == 1:
                        flo *= 0.5
                    side = 1
                else:
                    lo, flo = a, fa
                    if side == -1:
                        fhi *= 0.5
                    side = -1
            xa = recharted(xa)
            sigma = -sigma
            rest = 1.0 - a
            xn = rk4(xa, g_at(tk + a * h), g_at(tk + (a + 0.5 * rest) * h), G_rows[i0 + 2], rest * hu)
        x = xn
        if (k + 1) % sub == 0:
            U[out] = x[:3]
            E[out] = x[3:]
            S[out] = sigma
            out += 1
    # G at the output samples, copied: a view would keep every half step's G alive with the result
    return U, E, S, G[:: 2 * sub].copy()


# --------------------------------------------------------------------------- the class


class OrientationDMP(PrimitiveGains):
    """Orientation DMP on unit quaternions (Ude et al. 2014, Hoffmann 2009 gains form).

    Parameters
    ----------
    n_basis : int
        Basis functions per rotation axis.
    K, D : float
        Stiffness and damping, as in :class:`~dmpmanifold.dmp.dmp.DMP` (paper: 150, 24.9).
    tau : float, optional
        Time constant of :meth:`rollout` [s]; None: the fitted demo's duration, before any
        fit :data:`~dmpmanifold.dmp.dmp.DEFAULT_TAU`.
    eps : float, optional
        Phase constant; default ``ln 100`` (``s(tau) = 0.01``), as the position DMP.
    ridge : float
        Ridge penalty of the forcing regression.
    overlap : float
        Basis overlap at the neighbour's centre (see :mod:`dmpmanifold.dmp.basis`).

    Attributes
    ----------
    weights_ : ndarray, shape (3, n_basis)
    start_, goal_ : ndarray, shape (4,) or None
        First and last sample of the fitted (sign-continuous) demo. These and ``weights_``
        are assignable; where :meth:`rollout` uses an assigned value it is checked (shape,
        finite, unit quaternions), a misfit raising ValidationError.
    demo_duration_ : float or None

    Notes
    -----
    A demo must stay within a half turn of its own goal (``q_k . g > 0`` on the
    sign-continuous track): past it the short-way error ``2 log(g ⊗ q̄)`` jumps from one side
    to the other and the forcing term would have to jump with it; such a demo is refused.
    At run time a motion that passes a half turn from the goal goes on the short way from
    there (the attractor is the short-way error); it still reaches the goal.
    """

    def __init__(
        self,
        n_basis: int = 30,
        K: float = 150.0,
        D: float = 24.9,
        tau: float | None = None,
        eps: float | None = None,
        ridge: float = 0.0,
        *,
        overlap: float = DEFAULT_OVERLAP,
    ) -> None:
        self._init_gains(n_basis, K, D, tau, eps, ridge, overlap)
        self.weights_ = np.zeros((3, self._n_basis))  # (3, n_basis)
        self._learned_ok["weights_"] = self.weights_

    def fit(self, times: Any, quaternions: Any) -> "OrientationDMP":
        """Learn the weights from one demonstrated orientation track.

        The track is renormalised and made sign-continuous (:func:`sign_continuous`), so a
        demo whose quaternions flip sign midway (``q`` reported as ``-q``) is the same demo.
        ``omega`` and ``d omega/dt`` come from second-order finite differences, tau = the
        demo duration, and the weights from least squares on
        :func:`orientation_forcing_targets`.

        Parameters
        ----------
        times : array_like, shape (n_samples,)
            Strictly increasing sample times [s] (any spacing). Times uniform only to their
            float precision (absolute timestamps, float32) are differentiated on the uniform
            grid they stand for (:func:`~dmpmanifold.dmp.dmp.demo_times_from_zero`).
        quaternions : array_like, shape (n_samples, 4)
            Unit quaternions ``w, x, y, z``; ``n_samples >= max(n_basis, 3)``.

        Returns
        -------
        OrientationDMP
            ``self``.

        Raises
        ------
        ValidationError
            Non-unit, NaN or wrongly shaped quaternions, bad times, too few samples, or a
            demo that passes more than a half turn from its goal.

        Warns
        -----
        TimePrecisionWarning
            The times are stored more coarsely than 1e-3 of their smallest step and not
            uniform to their precision (float32 at 1000 s): their rounding enters the weights.
        """
        return self._fit(times, quaternions, stacklevel=3)

    def _fit(self, times: Any, quaternions: Any, *, stacklevel: int, checked: bool = False) -> "OrientationDMP":
        """:meth:`fit`, whose TimePrecisionWarning goes ``stacklevel`` frames up (as for
        :func:`warnings.warn` called here): 3 from ``fit`` names the user's line.

        ``checked``: ``quaternions`` is already :func:`check_quaternions`' result (float64
        (n, 4), renormalised), as :class:`~dmpmanifold.dmp.pose.PoseDMP` hands it over. Not
        checked again: a second ``q / |q|`` moves the components by an ulp, which the finite
        differences of omega and d omega/dt amplify (PoseDMP's weights differed from
        ``OrientationDMP().fit``'s on the same input by 3e-12 for a unit demo, 1.4e-9 for
        norms off 1 by 1e-9).
        """
        q = quaternions if checked else check_quaternions(quaternions, "quaternions", ndim=2)
        n = q.shape[0]
        if n > MAX_ROLLOUT_SAMPLES:
            raise ValidationError(f"quaternions has {n:,} samples, the limit is {MAX_ROLLOUT_SAMPLES:,}")
        # the design matrix and its temporaries, as DMP.fit limits them (1e7 samples: ~12 GB)
        check_size(n * self._n_basis, MAX_OPERATOR_ENTRIES,
                   f"fit design entries, {n:,} samples x {self._n_basis} basis functions (MAX_OPERATOR_ENTRIES)",
                   "resample the demo or use fewer basis functions")
        if n < max(self._n_basis, 3):
            raise ValidationError(
                f"quaternions has {n} samples, fewer than max(n_basis={self._n_basis}, 3): "
                "the weights are under-determined"
            )
        t = check_times(times, n)
        # t - t[0], or the uniform grid that absolute timestamps (or float32 times) round from:
        # their rounding would enter the finite differences of omega and d omega/dt
        steps = t[1:] - t[:-1]
        t = demo_times_from_zero(times, t, float(steps.min()), float(steps.max()), stacklevel=stacklevel)
        duration = float(t[-1])
        q = sign_continuous(q)  # (n, 4)
        q0, g = q[0].copy(), q[-1].copy()
        far = np.flatnonzero(q @ g <= 0.0)
        if far.size:
            raise ValidationError(
                f"quaternions: the demo is more than a half turn (pi rad) from its goal at t = {t[far[0]]:.4g} s; "
                "the short-way orientation error is discontinuous there (split the demo)"
            )
        omega = angular_velocity(t, q)  # (n, 3)
        domega = np.gradient(omega, t, axis=0, edge_order=2)  # (n, 3)
        e = quaternion_error(g, q)  # (n, 3)
        s = phase(t, duration, self._eps)
        F = orientation_forcing_targets(s, e, omega, domega, e[0], duration, self._K, self._D)  # (n, 3)
        design = forcing_features(s, self._centres, self._widths)  # (n, n_basis)
        if self._ridge == 0.0:
            # one LAPACK least-squares solve (gelsd): forming the pseudo-inverse first costs
            # a few times more and nothing is reused
            weights = np.linalg.lstsq(design, F, rcond=None)[0].T  # (3, n_basis)
        else:
            weights = (least_squares_solver(design, self._ridge) @ F).T
        if not (np.all(np.isfinite(weights)) and np.all(np.abs(weights) <= MAX_COORDINATE)):
            raise ValidationError("the fitted weights are not finite: samples too close in time")
        self.weights_ = np.ascontiguousarray(weights)
        self.start_, self.goal_, self.demo_duration_ = q0, g, duration
        self._learned_ok.update(weights_=self.weights_, start_=q0, goal_=g)  # valid by construction
        return self

    def __repr__(self) -> str:
        return (
            f"OrientationDMP(n_basis={self._n_basis}, K={self._K}, D={self._D}, tau={self._tau}, "
            f"eps={self._eps:.6g}, ridge={self._ridge}, fitted={self.is_fitted})"
        )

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
    ) -> OrientationRollout:
        """Roll out from rest at ``start`` towards ``goal`` (see :func:`integrate_orientation`).

        ``fields``, ``dtype`` and ``out`` are those of
        :meth:`DMP.rollout <dmpmanifold.dmp.dmp.DMP.rollout>`, for the quantities of
        :data:`ORIENTATION_FIELDS`. The orientation ODE is nonlinear and integrated step by
        step (RK4 on the goal-centred chart), and every quantity comes out of the same
        integration: naming fewer ``fields`` does not shorten it (the cost of a roll-out),
        it skips only the unused quantities' conversion (the quaternion exponential, the
        acceleration) and memory. ``dtype=np.float32`` integrates in float64 and casts once,
        member by member, into the result (the float64 roll-out rounded to float32, exactly);
        ``out=`` receives each member as it is integrated, with no temporary of the whole
        batch's size.

        Parameters
        ----------
        start, goal : array_like, shape (4,) or (n_batch, 4), optional
            Unit quaternions ``w, x, y, z``; default the fitted ``start_`` / ``goal_``. A
            single one broadcasts against a batch of the other. ``goal`` and ``-goal`` give
            the same motion.
        dt : float
            Sample period [s].
        tau : float, optional
            Time constant [s]; default :attr:`tau`.
        weights : array_like, shape (3, n_basis) or (n_batch, 3, n_basis), optional
            Default ``weights_``.
        t_end : float, optional
            Last sample time [s]; default tau.
        fields : sequence of str, optional
            Subset of ``("orientation", "angular_velocity", "angular_acceleration")`` to
            return; the others are None in the result. Default: all three.
        dtype : numpy.float64 or numpy.float32, optional
            Type the roll-out is returned in; default float64 (or that of ``out``).
        out : ndarray or sequence of ndarray, optional
            One array per field (in the order of ``fields``; a bare array when one field is
            asked for): shape of the result (4 components for ``orientation``, 3 for the
            others), ``dtype``, C-contiguous and writeable. Written in place; the result
            holds these very arrays.

        Returns
        -------
        OrientationRollout
            Arrays (n_steps, ...) or (n_batch, n_steps, ...) when any input is batched
            (C-contiguous).

        Raises
        ------
        ValidationError
            Bad quaternions, weights, dt, tau or t_end; batch sizes that differ; unknown
            ``fields``; a ``dtype`` other than float64/float32; an ``out`` of the wrong number,
            shape, dtype or layout; a roll-out above the size limits
            (``MAX_OPERATOR_ENTRIES`` forcing values per member, ``MAX_ROLLOUT_VALUES``
            outputs), refused before anything is computed.
        """
        q0 = self._meta(start, self.start_, "start")
        g = self._meta(goal, self.goal_, "goal")
        if weights is None:
            w = self._learned(self.weights_, "weights_")
        else:
            w = as_float_array(weights, "weights", ndim=(2, 3), last_dim=self._n_basis, max_abs=MAX_COORDINATE)
            if w.shape[-2] != 3:
                raise ValidationError(f"weights must have shape (..., 3, {self._n_basis}), got {w.shape}")
        options = fields is not None or dtype is not None or out is not None
        idx = (0, 1, 2) if fields is None else check_rollout_fields(fields, ORIENTATION_FIELDS)
        dt = check_dt(dt)  # the grid's step and the integrator's: np.float32(0.001) is 0.001
        tau = self.tau if tau is None else check_dt(tau, "tau")
        t = time_grid(dt, tau if t_end is None else t_end)  # (n_steps,)
        n_steps = t.shape[0]
        batch = q0.ndim == 2 or g.ndim == 2 or w.ndim == 3
        sizes = {a.shape[0] for a in (q0, g) if a.ndim == 2} | ({w.shape[0]} if w.ndim == 3 else set())
        if len(sizes) > 1:
            raise ValidationError(f"batch sizes of start {q0.shape}, goal {g.shape} and weights {w.shape} do not match")
        n_batch = sizes.pop() if sizes else 1
        if options:
            lead = (n_batch,) if batch else ()
            shapes = [lead + (n_steps, _FIELD_WIDTHS[k]) for k in idx]
            arrays, _ = prepare_field_outputs(out, idx, shapes[0], dtype, n_batch, n_steps,
                                              known=ORIENTATION_FIELDS, shapes=shapes)
        else:
            check_size(10 * n_batch * n_steps, MAX_ROLLOUT_VALUES,
                       f"orientation roll-out values, 10 x {n_batch:,} members x {n_steps:,} samples "
                       "(MAX_ROLLOUT_VALUES)", "roll out in smaller batches")
            arrays = [np.empty((n_batch, n_steps, _FIELD_WIDTHS[k])) for k in idx]
        q0b = np.broadcast_to(q0, (n_batch, 4))
        gb = np.broadcast_to(g, (n_batch, 4))
        wb = np.broadcast_to(w, (n_batch, 3, self._n_basis))
        for b in range(n_batch):  # the integrator is sequential in time; members are independent
            U, E, S, Gs = _integrate_chart(n_steps, dt, q0b[b], gb[b], wb[b], self._centres, self._widths,
                                           tau, self._K, self._D, self._eps)
            for k, arr in zip(idx, arrays):
                if k == 0:
                    value = _chart_orientation(U, S, q0b[b], gb[b])
                elif k == 1:
                    value = E / tau
                else:
                    value = _chart_angular_acceleration(U, E, Gs, tau, self._K, self._D)
                # one member's float64 values, cast once on assignment (float32: the float64
                # roll-out rounded); a single roll-out's out may be 2-D only (np.matrix)
                if options and not batch:
                    arr[...] = value
                else:
                    arr[b] = value
        quantities: list[np.ndarray | None] = [None, None, None]
        for k, arr in zip(idx, arrays):
            quantities[k] = arr if options or batch else arr[0]
        return OrientationRollout(t, *quantities)

    def _meta(self, value: Any, default: np.ndarray | None, name: str) -> np.ndarray:
        if value is None:
            if default is None:
                raise ValidationError(f"{name} is required: the OrientationDMP has not been fitted")
            return self._learned(default, name + "_")
        return check_quaternions(value, name, ndim=(1, 2))

    def _learned(self, value: Any, name: str) -> Any:
        """The learned attribute ``name`` holding ``value``, checked at every use.

        Not once per object assigned, as :meth:`PrimitiveGains._learned` does for the position
        DMP, whose roll-out is a ~0.1 ms product: an in-place edit of a checked array
        (``weights_ += update`` with a NaN in it, ``goal_`` scaled off the unit sphere) then
        rolled out NaN or non-unit quaternions silently. The check costs ~20 us against the
        ~100 ms RK4 loop. An array found valid before is used as it is (not renormalised
        again: that moves its components by an ulp), as the memo would use it.
        """
        checked = self._check_learned(value, name)
        return value if value is self._learned_ok.get(name, _UNCHECKED) else checked

    def _check_learned(self, value: Any, name: str) -> np.ndarray:
        if name == "weights_":
            w = as_float_array(value, name, ndim=2, last_dim=self._n_basis, max_abs=MAX_COORDINATE)
            if w.shape[0] != 3:
                raise ValidationError(f"{name} must have shape (3, {self._n_basis}), got {w.shape}")
            return w
        return check_quaternions(value, name, ndim=1)

