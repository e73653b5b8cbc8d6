"""Online (one control cycle at a time) execution of a fitted DMP, with a moving goal and coupling terms.

The equations are those of :mod:`dmpmanifold.dmp.dmp` (Hoffmann et al. 2009 form), with the
goal ``g`` replaced by a *filtered* goal ``g_f`` and an acceleration coupling term ``c``:

    tau dv/dt   = K (g_f - x) - D v - K (g_f - x0) s + K f(s) + tau^2 c(state)
    tau dx/dt   = v,            tau ds/dt = -eps s,          f(s) = phi(s) @ w
    tau dg_f/dt = alpha_g (g - g_f)                                  (goal system)

``v`` is the tau-scaled velocity (``dx/dt = v / tau``). ``c`` is a *physical* acceleration
[m/s^2] added to ``d2x/dt2``; Hoffmann et al. 2009 write the same term as ``p(x, v)`` added
to ``tau dv/dt``, i.e. ``p = tau^2 c`` (see :mod:`dmpmanifold.dmp.coupling`).

Goal filter. A goal that jumps by ``Delta`` mid-motion makes the term ``K (1 - s) g`` jump,
hence the acceleration jumps by ``K (1 - s) Delta / tau^2`` in one control cycle. The
first-order goal system of Ijspeert, Nakanishi, Hoffmann, Pastor & Schaal (2013), "Dynamical
Movement Primitives: Learning Attractor Models for Motor Behaviors", Neural Computation 25(2)
328-373, ``tau dg_f/dt = alpha_g (g - g_f)``, makes the goal the transformation system sees
continuous, so the acceleration is continuous. With ``1 - s <= 1``, the added acceleration is
bounded by (derivation in ``docs/online_dmp.md``)

    |Delta a| <= |Delta| (alpha_g / tau) max_t h(t),    h = impulse response of K / (tau^2 p^2 + D tau p + K)

which for the paper's K = 150, D = 24.9 is ``max h = 4.456 / tau`` [1/s]. Default
``alpha_g = 10`` (about the slow pole of the transformation system, 10.2 in ``t / tau``: a
faster filter adds acceleration, a slower one delays the arrival; ``g_f`` is within 1e-4 of
the target ``0.92 tau`` after a change). ``alpha_g = inf`` disables the filter (the goal jumps).

Integrators (``integrator=``):

* ``"exact"`` (default): the transformation system is linear, ``dz/dt = A z + B u`` with
  ``z = [x, v]``, so a step is the exact discretisation of
  :func:`~dmpmanifold.dmp.operator.hermite_discretisation` -- the very recursion of the
  roll-out operator -- under a cubic Hermite hold of the known input (phase, forcing term,
  filtered goal and their analytic derivatives) and a zero-order hold of the coupling term.
  With a fixed goal and no coupling, a roll-out at ``dt`` reproduces
  :meth:`DMP.rollout(dt=dt) <dmpmanifold.dmp.dmp.DMP.rollout>` to round-off (~1e-13 m measured
  over 5 s at 1 kHz) and converges to the exact solution as O(dt^4); it is stable for any dt.
  The coupling's zero-order hold makes a coupled step first order in dt.
* ``"euler"``: semi-implicit (symplectic) Euler at the control rate, ``xd += dt a(x, xd)``
  then ``x += dt xd``, what pydmps, dmpbbo's and movement_primitives' Euler steppers do; O(dt)
  (6.2e-5 m max deviation from the exact roll-out at 1 kHz over 5 s on the 0.58 m test demo,
  halving with dt), offered for comparison with peers.

The phase is advanced exactly (``s_{k+1} = s_k exp(-eps dt / tau)``) and the goal system
exactly for a target held over the step (``g_f += (g - g_f)(1 - exp(-alpha_g dt / tau))``).

Pure functions (:func:`online_parameters`, :func:`initial_state`, :func:`online_step`,
:func:`retarget`, :func:`filter_goal`) do the numerics; :class:`OnlineDMP` holds one
parameter set and the current state.

References
----------
Hoffmann, Pastor, Park, Schaal (2009), "Biologically-inspired dynamical systems for movement
generation: automatic real-time goal adaptation and obstacle avoidance", ICRA 2009.
Ijspeert, Nakanishi, Hoffmann, Pastor, Schaal (2013), Neural Computation 25(2), 328-373.
"""

from __future__ import annotations

import dataclasses
import math
import sys
import warnings
from dataclasses import dataclass
from functools import lru_cache
from typing import Any, Callable, Iterable, Literal, Mapping, Sequence

import numpy as np

from .._validation import _describe, as_float_array, positive_float, positive_int, real_float, refuse_bools
from ..errors import CoarseStepWarning, ValidationError
from .basis import forcing_features
from .operator import MAX_ROLLOUT_SAMPLES, check_dt, check_rollout_size, hermite_discretisation
from .rollout import Rollout

__all__ = [
    "DEFAULT_ALPHA_G",
    "INTEGRATORS",
    "OnlineParameters",
    "OnlineState",
    "Coupling",
    "OnlineDMP",
    "online_parameters",
    "initial_state",
    "online_step",
    "retarget",
    "filter_goal",
    "goal_filter_acceleration_bound",
]

#: default rate of the goal system tau dg_f/dt = alpha_g (g - g_f) (dimensionless, in t / tau).
DEFAULT_ALPHA_G: float = 10.0
INTEGRATORS: tuple[str, ...] = ("exact", "euler")
Integrator = Literal["exact", "euler"]
#: largest |position| the stepper accepts [m]; matches dmp.MAX_COORDINATE.
_MAX_COORDINATE = 1e150
#: a coupling acceleration above this [m/s^2] is refused (it would overflow the state soon).
_MAX_COUPLING = 1e100
#: an unstable Euler step whose position strays from the start by more than this many times
#: the motion's reach (weights plus goal distance) has diverged: it grows geometrically, and
#: would otherwise run on to 1e200 before the non-finite check saw it.
_MAX_GROWTH = 1e6
#: what online_parameters reads of a DMP.
_DMP_ATTRIBUTES: tuple[str, ...] = ("n_dims", "K", "D", "eps", "tau", "centres", "widths", "weights_")


@dataclass(frozen=True, eq=False)
class OnlineParameters:
    """What one online execution needs of a fitted DMP (read-only arrays).

    Attributes
    ----------
    K, D, eps, tau : float
        Gains, phase constant and time constant [s] of the DMP equations.
    centres, widths : ndarray, shape (n_basis,)
        Basis of the forcing term.
    weights : ndarray, shape (n_dims, n_basis)
        Shape parameters ``w``.
    alpha_g : float
        Rate of the goal system; ``inf``: no filter.
    integrator : {"exact", "euler"}
    """

    K: float
    D: float
    eps: float
    tau: float
    centres: np.ndarray
    widths: np.ndarray
    weights: np.ndarray
    alpha_g: float
    integrator: str

    @property
    def n_dims(self) -> int:
        return int(self.weights.shape[0])


@dataclass(frozen=True, eq=False)
class OnlineState:
    """The state of an online DMP at one control cycle (all physical, SI).

    Attributes
    ----------
    t : float
        Time since the start [s].
    phase : float
        ``s = exp(-eps t / tau)``.
    position, velocity, acceleration : ndarray, shape (n_dims,)
        ``x`` [m], ``dx/dt = v / tau`` [m/s], ``d2x/dt2`` [m/s^2] (the ODE right-hand side at
        this state, coupling included).
    start : ndarray, shape (n_dims,)
        ``x0`` of the term ``-K (g_f - x0) s``.
    goal : ndarray, shape (n_dims,)
        The target ``g`` last set.
    goal_filtered : ndarray, shape (n_dims,)
        ``g_f``, the goal the transformation system sees.
    coupling : ndarray, shape (n_dims,)
        Sum of the coupling accelerations at this state [m/s^2] (held over the next step).

    Notes
    -----
    The arrays are read-only (writing one raises ``ValueError``): the state an
    :class:`OnlineDMP` returns is the one it steps from next, and later states share its
    ``start`` and ``goal``. A writeable array given to the constructor is held through a
    read-only view (no copy; the caller's array keeps its flags).
    """

    t: float
    phase: float
    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    start: np.ndarray
    goal: np.ndarray
    goal_filtered: np.ndarray
    coupling: np.ndarray

    def __post_init__(self) -> None:
        for name in _STATE_ARRAYS:
            a = getattr(self, name)
            if isinstance(a, np.ndarray) and a.flags.writeable:
                view = a.view()
                view.flags.writeable = False
                object.__setattr__(self, name, view)  # frozen dataclass: the one way to set a field

    @property
    def n_dims(self) -> int:
        return int(self.position.shape[0])


#: the array fields of OnlineState (all but the scalars t and phase), made read-only on construction.
_STATE_ARRAYS: tuple[str, ...] = tuple(f.name for f in dataclasses.fields(OnlineState) if f.name not in ("t", "phase"))


def _state(t: float, phase: float, position: np.ndarray, velocity: np.ndarray, acceleration: np.ndarray,
           start: np.ndarray, goal: np.ndarray, goal_filtered: np.ndarray, coupling: np.ndarray) -> OnlineState:
    """An :class:`OnlineState` of arrays already read-only, without ``__post_init__``'s checks.

    The stepping path's own constructor: its arrays are fresh and frozen in place, or come
    frozen from the previous state. Checking seven arrays' flags and taking views in
    ``__post_init__`` added ~4 us to a 24 us Euler step (3-D, 30 basis functions); freezing
    the fresh ones in place adds well under 1 us.
    """
    state = object.__new__(OnlineState)
    state.__dict__.update(t=t, phase=phase, position=position, velocity=velocity, acceleration=acceleration,
                          start=start, goal=goal, goal_filtered=goal_filtered, coupling=coupling)
    return state


#: a coupling term: the state -> an acceleration [m/s^2], shape (n_dims,).
Coupling = Callable[[OnlineState], Any]


# --------------------------------------------------------------------------- pure functions


def online_parameters(
    dmp: Any,
    *,
    tau: float | None = None,
    alpha_g: float = DEFAULT_ALPHA_G,
    integrator: Integrator = "exact",
    weights: Any = None,
) -> OnlineParameters:
    """The parameters of an online execution of ``dmp`` (a :class:`~dmpmanifold.dmp.dmp.DMP`).

    Only the DMP's public attributes are read (K, D, eps, tau, centres, widths, weights_).

    Parameters
    ----------
    tau : float, optional
        Time constant [s]; default ``dmp.tau``.
    alpha_g : float
        Goal-system rate (> 0; ``math.inf`` for no filter).
    integrator : {"exact", "euler"}
    weights : array_like, shape (n_dims, n_basis), optional
        Default ``dmp.weights_``.
    """
    missing = [a for a in _DMP_ATTRIBUTES if not hasattr(dmp, a)]
    if missing:
        raise ValidationError(
            f"dmp must be a fitted dmpmanifold.DMP, got {type(dmp).__name__} (it has no {', '.join(missing)})"
        )
    if integrator not in INTEGRATORS:
        raise ValidationError(f"integrator must be one of {INTEGRATORS}, got {integrator!r}")
    a_g = real_float(alpha_g, "alpha_g", minimum=0.0, exclusive_minimum=True) if not _is_inf(alpha_g) else math.inf
    n_basis = int(np.asarray(dmp.centres).shape[0])
    w = as_float_array(dmp.weights_ if weights is None else weights, "weights", ndim=2, last_dim=n_basis,
                       max_abs=_MAX_COORDINATE)
    if w.shape[0] != dmp.n_dims:
        raise ValidationError(f"weights must have shape ({dmp.n_dims}, {n_basis}), got {w.shape}")
    w = np.array(w, dtype=np.float64)  # own copy: a later refit of the DMP does not change a running motion
    w.setflags(write=False)
    return OnlineParameters(
        K=float(dmp.K), D=float(dmp.D), eps=float(dmp.eps),
        tau=float(dmp.tau) if tau is None else check_dt(tau, "tau"),
        centres=np.asarray(dmp.centres), widths=np.asarray(dmp.widths), weights=w,
        alpha_g=a_g, integrator=str(integrator),
    )


def _is_inf(value: Any) -> bool:
    return isinstance(value, (float, np.floating)) and math.isinf(value) and value > 0


def _point(value: Any, name: str, n_dims: int) -> np.ndarray:
    # (n_dims,), a fresh float64 copy
    return np.array(as_float_array(value, name, ndim=1, last_dim=n_dims, max_abs=_MAX_COORDINATE), dtype=np.float64)


def _input(p: OnlineParameters, s: float, phi: np.ndarray, x0: np.ndarray, g_f: np.ndarray,
           c: np.ndarray) -> np.ndarray:
    """``u = K s x0 + K (1 - s) g_f + K phi @ w + tau^2 c``, shape (n_dims,)."""
    return p.K * (s * x0 + (1.0 - s) * g_f + p.weights @ phi) + p.tau**2 * c


def _acceleration(p: OnlineParameters, u: np.ndarray, x: np.ndarray, xd: np.ndarray) -> np.ndarray:
    """Physical acceleration ``(u - K x - D v) / tau^2`` with ``v = tau xd``."""
    return (u - p.K * x - p.D * p.tau * xd) / p.tau**2


def _coupling_sum(couplings: Sequence[Coupling], state: OnlineState) -> np.ndarray:
    total = np.zeros(state.n_dims)  # (n_dims,)
    for i, fn in enumerate(couplings):
        try:
            raw = fn(state)
        except ValidationError:
            raise
        c = np.asarray(raw)
        if type(raw) is not np.ndarray and c.dtype.kind in "iuf":
            refuse_bools(raw, f"coupling {i}'s acceleration")  # [True, 0.0, 0.0] converts to floats
        if c.shape != (state.n_dims,) or c.dtype.kind not in "iuf":
            raise ValidationError(
                f"coupling {i} must return a real acceleration of shape ({state.n_dims},), got "
                f"{'dtype ' + str(c.dtype) if c.dtype.kind not in 'iuf' else 'shape ' + str(c.shape)}"
            )
        c = c.astype(np.float64, copy=False)
        if not (np.all(np.isfinite(c)) and np.all(np.abs(c) <= _MAX_COUPLING)):
            raise ValidationError(f"coupling {i} returned a non-finite or huge acceleration {c!r} at t = {state.t:g} s")
        total += c
    return total


def _with_coupling(p: OnlineParameters, state: OnlineState, couplings: Sequence[Coupling],
                   u_free: np.ndarray | None = None) -> OnlineState:
    """``state`` with its coupling and acceleration evaluated (a coupling sees the state with
    the acceleration *without* coupling, and ``coupling`` zero).

    ``u_free`` is the input without coupling at ``state`` when the caller already has it.
    """
    if u_free is None:
        phi = forcing_features(np.array([state.phase]), p.centres, p.widths)[0]  # (n_basis,)
        u_free = p.K * (state.phase * state.start + (1.0 - state.phase) * state.goal_filtered + p.weights @ phi)
    a0 = _acceleration(p, u_free, state.position, state.velocity)
    zero = np.zeros(state.n_dims)
    a0.setflags(write=False)
    zero.setflags(write=False)
    provisional = _state(state.t, state.phase, state.position, state.velocity, a0, state.start,
                         state.goal, state.goal_filtered, zero)
    if not couplings:
        return provisional
    c = _coupling_sum(couplings, provisional)
    a = a0 + c
    a.setflags(write=False)
    c.setflags(write=False)
    return _state(state.t, state.phase, state.position, state.velocity, a, state.start,
                  state.goal, state.goal_filtered, c)


def initial_state(
    p: OnlineParameters,
    start: Any,
    goal: Any,
    couplings: Sequence[Coupling] = (),
    *,
    velocity: Any = None,
) -> OnlineState:
    """State at ``t = 0``: at ``start``, at rest unless ``velocity`` is given, ``g_f = goal``.

    Parameters
    ----------
    start, goal : array_like, shape (n_dims,)
        ``x0`` and the first target [m].
    couplings : sequence of callables
        Evaluated at this state (see :func:`online_step`).
    velocity : array_like, shape (n_dims,), optional
        Initial physical velocity [m/s] (default 0, as :meth:`DMP.rollout`).
    """
    x0 = _point(start, "start", p.n_dims)
    g = _point(goal, "goal", p.n_dims)
    xd = np.zeros(p.n_dims) if velocity is None else _point(velocity, "velocity", p.n_dims)
    zero = np.zeros(p.n_dims)
    state = OnlineState(0.0, 1.0, x0, xd, zero, x0.copy(), g, g.copy(), zero)
    return _with_coupling(p, state, couplings)


def filter_goal(goal_filtered: np.ndarray, goal: np.ndarray, dt: float, tau: float, alpha_g: float) -> np.ndarray:
    """One step of ``tau dg_f/dt = alpha_g (g - g_f)``, exact for ``g`` held over ``dt``.

    ``g_f + (g - g_f) (1 - exp(-alpha_g dt / tau))``; ``alpha_g = inf`` returns ``g``.

    Returns
    -------
    ndarray, shape (n_dims,)
    """
    if math.isinf(alpha_g):
        return goal.copy()
    return goal_filtered + (goal - goal_filtered) * (-math.expm1(-alpha_g * dt / tau))


@lru_cache(maxsize=64)
def _euler_unstable(dt: float, tau: float, K: float, D: float) -> bool:
    """Whether a semi-implicit Euler step of ``dt`` amplifies the free motion (spectral radius > 1)."""
    return _spectral_radius(dt, tau, K, D) > 1.0


def _spectral_radius(dt: float, tau: float, K: float, D: float) -> float:
    """How much a semi-implicit Euler step of ``dt`` amplifies the free motion (inf on overflow).

    The step maps ``(x, xd)`` by ``[[1 - dt^2 k, dt (1 - dt c)], [-dt k, 1 - dt c]]`` with
    ``k = K / tau^2``, ``c = D / tau`` (the inputs only add a bounded forcing).
    """
    k, c = K / tau**2, D / tau
    with np.errstate(over="ignore", invalid="ignore"):
        M = np.array([[1.0 - dt * dt * k, dt * (1.0 - dt * c)], [-dt * k, 1.0 - dt * c]])
    if not np.isfinite(M).all():
        return math.inf
    return float(np.max(np.abs(np.linalg.eigvals(M))))


@lru_cache(maxsize=64)
def _unstable_euler_message(dt: float, tau: float, K: float, D: float) -> str:
    """What :class:`CoarseStepWarning` says of an unstable Euler step, with the longest stable period."""
    # bisection on the period, stable at 0 and unstable at dt; uncached, so that its 40 periods
    # do not push the control loop's own dt out of _euler_unstable's cache
    stable, unstable = 0.0, dt
    for _ in range(40):
        mid = 0.5 * (stable + unstable)
        stable, unstable = (stable, mid) if _spectral_radius(mid, tau, K, D) > 1.0 else (mid, unstable)
    return (f"dt = {dt:g} s makes the semi-implicit Euler step unstable for K = {K:g}, D = {D:g}, tau = {tau:g} s: "
            f"it amplifies the free motion {_spectral_radius(dt, tau, K, D):.3g}-fold a step, so the motion "
            "oscillates with a growing amplitude (refused only once it diverges far beyond the motion's reach); "
            f"use integrator='exact' (stable for any dt) or dt < {stable:.3g} s")


def _caller_level() -> int:
    """The ``stacklevel`` of the first frame outside this module (online_step called directly,
    or through OnlineDMP.step or run): the warning names the user's line."""
    frame, level = sys._getframe(1), 1
    while frame is not None and frame.f_code.co_filename == __file__:
        frame, level = frame.f_back, level + 1
    return level


def _diverged(p: OnlineParameters, state: OnlineState, x1: np.ndarray, g1: np.ndarray) -> bool:
    """Whether ``x1`` strays from the start by more than ``_MAX_GROWTH`` times the motion's reach.

    The reach: ``max_d sum_i |w_di|`` (a bound on the forcing term's displacement, the demo's
    shape) plus the distances from the start to the target and to the filtered goals.
    """
    x0 = state.start
    reach = (float(np.abs(p.weights).sum(axis=1).max(initial=0.0)) + float(np.abs(state.goal - x0).max())
             + float(np.abs(state.goal_filtered - x0).max()) + float(np.abs(g1 - x0).max()))
    return not float(np.abs(x1 - x0).max()) <= _MAX_GROWTH * reach


@lru_cache(maxsize=64)
def _hold_matrices(dt: float, tau: float, K: float, D: float) -> tuple[np.ndarray, ...]:
    # The same discretisation as the roll-out operator (oversample = 1); cached because a
    # control loop steps with one dt (a 6x6 expm costs ~50 us, more than the step itself).
    A = np.array([[0.0, 1.0], [-K, -D]]) / tau
    B = np.array([[0.0], [1.0]]) / tau
    Ad, Ga, Gb, Gc, Gd = hermite_discretisation(A, B, dt)
    G = np.stack([Ga[:, 0], Gb[:, 0] * dt, Gc[:, 0], Gd[:, 0] * dt], axis=1)  # (2, 4)
    if not (np.isfinite(Ad).all() and np.isfinite(G).all()):
        raise ValidationError(f"dt = {dt!r} s overflows the discretisation for tau = {tau!r} s, K = {K!r}, D = {D!r}")
    Ad.setflags(write=False)
    G.setflags(write=False)
    return Ad, G


def online_step(
    p: OnlineParameters,
    state: OnlineState,
    dt: float,
    couplings: Sequence[Coupling] = (),
) -> OnlineState:
    """Advance ``state`` by one control cycle ``dt`` [s].

    ``state.coupling`` (the coupling at ``state``) is held over the step; the new state's
    coupling is evaluated with ``couplings`` (each ``(state) -> (n_dims,)`` acceleration
    [m/s^2], summed) and enters its acceleration.

    Returns
    -------
    OnlineState
        At ``t + dt``.

    Raises
    ------
    ValidationError
        ``dt`` not a positive finite number, a coupling returning a wrong shape or a
        non-finite value, or a diverged step: non-finite, or (an unstable Euler step) a
        position more than 1e6 times the motion's reach from the start.

    Warns
    -----
    CoarseStepWarning
        An Euler step of ``dt`` that amplifies the free motion (spectral radius of the step
        above 1): the motion grows each step long before it diverges.
    """
    if not (type(dt) is float and 0.0 < dt < math.inf):  # fast path for the usual float
        dt = check_dt(dt)
    tau, K = p.tau, p.K
    s0 = state.phase
    s1 = s0 * math.exp(-p.eps * dt / tau)
    g = state.goal
    g0 = state.goal_filtered
    g1 = filter_goal(g0, g, dt, tau, p.alpha_g)
    c = state.coupling
    x, xd = state.position, state.velocity
    if p.integrator == "euler":
        if _euler_unstable(dt, tau, K, p.D):
            warnings.warn(_unstable_euler_message(dt, tau, K, p.D), CoarseStepWarning, stacklevel=_caller_level())
        phi1 = forcing_features(np.array([s1]), p.centres, p.widths)[0]  # (n_basis,)
        xd1 = xd + dt * state.acceleration
        x1 = x + dt * xd1
        xd1.setflags(write=False)
        x1.setflags(write=False)
        u1_free = K * (s1 * state.start + (1.0 - s1) * g1 + p.weights @ phi1)
    else:
        Ad, G = _hold_matrices(dt, tau, K, p.D)
        phi, dphi = forcing_features(np.array([s0, s1]), p.centres, p.widths, derivative=True)  # (2, n_basis)
        ds0, ds1 = -p.eps / tau * s0, -p.eps / tau * s1
        r = 0.0 if math.isinf(p.alpha_g) else p.alpha_g / tau  # dg_f/dt = r (g - g_f)
        # Rows: u_k, du/dt_k, u_{k+1}, du/dt_{k+1} of the known input
        # u = K (s x0 + (1 - s) g_f + phi @ w), in the columns x0, g_f(t_k), g_f(t_k+1), g.
        C = K * np.array([
            [s0, 1.0 - s0, 0.0, 0.0],
            [ds0, -ds0 - (1.0 - s0) * r, 0.0, (1.0 - s0) * r],
            [s1, 0.0, 1.0 - s1, 0.0],
            [ds1, 0.0, -ds1 - (1.0 - s1) * r, (1.0 - s1) * r],
        ])  # (4, 4)
        F = np.stack([phi[0], dphi[0] * ds0, phi[1], dphi[1] * ds1])  # (4, n_basis)
        U = C @ np.stack([state.start, g0, g1, g]) + K * (F @ p.weights.T)  # (4, n_dims)
        u1_free = U[2]
        # z_{k+1} = Ad z_k + Ga u_k + Gb h u'_k + Gc u_{k+1} + Gd h u'_{k+1}; the coupling is
        # held constant over the step (its derivative is unknown): it enters through Ga + Gc.
        Z = Ad @ np.stack([x, tau * xd]) + G @ U + np.outer(G[:, 0] + G[:, 2], tau**2 * c)  # (2, n_dims)
        Z[1] /= tau
        Z.setflags(write=False)  # x1 and xd1 are views of Z: one flag freezes both
        x1 = Z[0]
        xd1 = Z[1]
    # an unstable Euler step (dt too large) grows geometrically: refused once far beyond
    # anything the motion can reach, not only once it overflows (stable steps never are)
    if not (np.all(np.isfinite(x1)) and np.all(np.isfinite(xd1))) or (
            p.integrator == "euler" and _euler_unstable(dt, tau, K, p.D) and _diverged(p, state, x1, g1)):
        raise ValidationError(f"the online step diverged at t = {state.t + dt:g} s (dt = {dt:g} s too large for euler?)")
    g1.setflags(write=False)
    new = _state(state.t + dt, s1, x1, xd1, state.acceleration, state.start, g, g1, c)
    return _with_coupling(p, new, couplings, u1_free)


def retarget(p: OnlineParameters, state: OnlineState, goal: Any) -> OnlineState:
    """``state`` with a new target goal ``g`` (the filtered goal follows in later steps).

    With ``alpha_g = inf`` the filtered goal jumps too and the acceleration is re-evaluated
    (keeping the coupling of ``state``).
    """
    g = _point(goal, "goal", p.n_dims)
    if not math.isinf(p.alpha_g):
        return dataclasses.replace(state, goal=g)
    phi = forcing_features(np.array([state.phase]), p.centres, p.widths)[0]
    a = _acceleration(p, _input(p, state.phase, phi, state.start, g, state.coupling), state.position, state.velocity)
    return dataclasses.replace(state, goal=g, goal_filtered=g.copy(), acceleration=a)


def goal_filter_acceleration_bound(delta: float, tau: float, K: float, D: float, alpha_g: float) -> float:
    """Bound on the acceleration a goal change of size ``|delta|`` [m] adds, with the goal filter.

    The change enters as the input ``K (1 - s) Delta (1 - exp(-alpha_g t' / tau))`` of the
    linear system ``x = H g_f``, ``H(p) = K / (tau^2 p^2 + D tau p + K)``. Ignoring the slow
    factor ``1 - s <= 1``, the added acceleration is ``Delta (h * g_f'')`` with ``h >= 0`` the
    impulse response of ``H`` (over-damped or critically damped gains) and
    ``g_f'' = c delta(t') - c^2 exp(-c t')``, ``c = alpha_g / tau``: a difference of two
    non-negative terms each at most ``c max h``, so ``|Delta a| <= |Delta| c max_t h(t)``.

    Returns
    -------
    float
        The bound [m/s^2]. Unfiltered, the acceleration jumps by ``K (1 - s) |Delta| / tau^2``.

    Raises
    ------
    ValidationError
        Under-damped gains (``D < 2 sqrt(K)``: ``h`` changes sign and the argument fails).
    """
    tau = check_dt(tau, "tau")
    K, D = positive_float(K, "K"), positive_float(D, "D")
    alpha_g = positive_float(alpha_g, "alpha_g")
    disc = D * D - 4.0 * K
    if disc < 0.0:
        raise ValidationError(f"the bound needs D >= 2 sqrt(K) (no overshoot), got K = {K!r}, D = {D!r}")
    # poles of H in t: p = (-D +- sqrt(D^2 - 4K)) / (2 tau)
    p1 = (-D + math.sqrt(disc)) / (2.0 * tau)
    p2 = (-D - math.sqrt(disc)) / (2.0 * tau)
    gain = K / tau**2
    if p1 - p2 < 1e-12 * abs(p1):  # critically damped: h = gain t exp(p1 t), peak at -1/p1
        h_max = gain / (-p1) * math.exp(-1.0)
    else:
        t_star = math.log(p2 / p1) / (p1 - p2)
        h_max = gain * (math.exp(p1 * t_star) - math.exp(p2 * t_star)) / (p1 - p2)
    return abs(real_float(delta, "delta")) * alpha_g / tau * h_max


# --------------------------------------------------------------------------- the class


class OnlineDMP:
    """A fitted DMP stepped one control cycle at a time, with a goal that may move.

    Parameters
    ----------
    dmp : DMP
        A fitted (or weight-assigned) :class:`~dmpmanifold.dmp.dmp.DMP`; its weights are
        copied at construction.
    start, goal : array_like, shape (n_dims,), optional
        Default the DMP's fitted ``start_`` / ``goal_``.
    tau : float, optional
        Time constant [s]; default ``dmp.tau``.
    alpha_g : float
        Goal-system rate (default :data:`DEFAULT_ALPHA_G`; ``math.inf``: the goal jumps).
    integrator : {"exact", "euler"}
        See the module docstring.
    couplings : callable or iterable of callables, optional
        Acceleration coupling terms ``(OnlineState) -> (n_dims,)`` [m/s^2], summed into
        ``d2x/dt2`` (e.g. :func:`dmpmanifold.dmp.coupling.sphere_avoidance`); a single
        callable is one term.

    Examples
    --------
    >>> online = OnlineDMP(dmp)                       # doctest: +SKIP
    >>> for k in range(5000):
    ...     if k == 2000:
    ...         online.set_goal(new_goal)             # filtered: bounded acceleration
    ...     state = online.step(0.001)                # state.position -> the controller
    >>> rollout = OnlineDMP(dmp).run(0.001, until=5.0)  # a Rollout, like dmp.rollout()
    """

    def __init__(
        self,
        dmp: Any,
        start: Any = None,
        goal: Any = None,
        *,
        tau: float | None = None,
        alpha_g: float = DEFAULT_ALPHA_G,
        integrator: Integrator = "exact",
        couplings: Coupling | Iterable[Coupling] | None = None,
    ) -> None:
        self._params = online_parameters(dmp, tau=tau, alpha_g=alpha_g, integrator=integrator)
        self._couplings = self._check_couplings(couplings)
        self._default_start = None if getattr(dmp, "start_", None) is None else np.array(dmp.start_)
        self._default_goal = None if getattr(dmp, "goal_", None) is None else np.array(dmp.goal_)
        self._state: OnlineState | None = None
        if start is not None or self._default_start is not None:
            self.reset(start, goal)

    @staticmethod
    def _check_couplings(couplings: Coupling | Iterable[Coupling] | None) -> tuple[Coupling, ...]:
        if couplings is None:
            return ()
        if callable(couplings):  # one term, as sphere_avoidance(...) returns it
            return (couplings,)
        try:
            out = tuple(couplings)
        except TypeError:
            raise ValidationError(
                f"couplings must be a callable (state) -> acceleration or an iterable of them, got {_describe(couplings)}"
            ) from None
        for i, fn in enumerate(out):
            if not callable(fn):
                raise ValidationError(f"coupling {i} must be callable (state) -> acceleration, got {fn!r}")
        return out

    params = property(lambda self: self._params, doc="The :class:`OnlineParameters`.")
    couplings = property(lambda self: self._couplings, doc="The coupling terms (tuple).")

    @property
    def state(self) -> OnlineState:
        """The current state."""
        if self._state is None:
            raise ValidationError("the online DMP has no state: call reset(start, goal) first")
        return self._state

    def reset(self, start: Any = None, goal: Any = None, *, velocity: Any = None) -> OnlineState:
        """Restart at ``t = 0`` at ``start`` (at rest unless ``velocity``), aiming at ``goal``."""
        start = self._default_start if start is None else start
        goal = self._default_goal if goal is None else goal
        if start is None or goal is None:
            raise ValidationError("start and goal are required: the DMP has not been fitted")
        self._state = initial_state(self._params, start, goal, self._couplings, velocity=velocity)
        return self._state

    def set_goal(self, goal: Any) -> OnlineState:
        """Move the target goal; the transformation system follows it through the goal filter."""
        self._state = retarget(self._params, self.state, goal)
        return self._state

    def set_couplings(self, couplings: Coupling | Iterable[Coupling] | None) -> OnlineState:
        """Replace the coupling terms (a callable or an iterable of them; re-evaluated at the current state)."""
        self._couplings = self._check_couplings(couplings)
        self._state = _with_coupling(self._params, self.state, self._couplings)
        return self._state

    def step(self, dt: float) -> OnlineState:
        """Advance one control cycle of ``dt`` [s] and return the new state."""
        self._state = online_step(self._params, self.state, dt, self._couplings)
        return self._state

    def run(
        self,
        dt: float,
        n_steps: int | None = None,
        *,
        until: float | None = None,
        goals: dict[int, Any] | None = None,
    ) -> Rollout:
        """Step from the current state and record a :class:`~dmpmanifold.dmp.rollout.Rollout`.

        Parameters
        ----------
        dt : float
            Control period [s].
        n_steps : int, optional
            Steps to take (the result has ``n_steps + 1`` samples, the current state first).
        until : float, optional
            Instead of ``n_steps``: step until ``t >= until - dt / 2`` [s] (absolute time).
        goals : dict of int to array_like, optional
            ``{k: goal}``: :meth:`set_goal` before step ``k`` (0-based, ``k < n_steps``); the
            goals are checked before the first step.

        Returns
        -------
        Rollout
            ``t`` (n_steps + 1,) from the current time; position, velocity, acceleration
            (n_steps + 1, n_dims).

        Raises
        ------
        ValidationError
            Bad ``dt``, ``n_steps``, ``until`` or ``goals``, or a record of more than
            ``MAX_ROLLOUT_VALUES`` values (3 x (n_steps + 1) x n_dims), before any step.
        """
        dt = check_dt(dt)
        if (n_steps is None) == (until is None):
            raise ValidationError("give exactly one of n_steps and until")
        if n_steps is None:
            until = real_float(until, "until")
            ratio = (until - self.state.t) / dt
            if not ratio < MAX_ROLLOUT_SAMPLES:
                raise ValidationError(f"until = {until!r} s at dt = {dt!r} s asks for more than {MAX_ROLLOUT_SAMPLES:,} steps")
            n_steps = max(0, int(math.floor(ratio + 0.5)))
        n = positive_int(n_steps, "n_steps", minimum=0, maximum=MAX_ROLLOUT_SAMPLES)
        goals = self._check_goals(goals, n)
        d = self._params.n_dims
        # the record is allocated up front, as DMP.rollout's: refuse it as DMP.rollout would
        check_rollout_size(d, n + 1)
        t = np.empty(n + 1)  # (n_steps + 1,)
        out = np.empty((3, n + 1, d))  # position, velocity, acceleration
        st = self.state
        t[0], out[0, 0], out[1, 0], out[2, 0] = st.t, st.position, st.velocity, st.acceleration
        for k in range(n):
            if k in goals:
                self.set_goal(goals.pop(k))
            st = self.step(dt)
            t[k + 1], out[0, k + 1], out[1, k + 1], out[2, k + 1] = st.t, st.position, st.velocity, st.acceleration
        return Rollout(t, out[0], out[1], out[2])

    def _check_goals(self, goals: Any, n: int) -> dict[int, np.ndarray]:
        """``{step: goal}`` checked against a run of ``n`` steps (nothing is stepped on a bad one)."""
        if goals is None:
            return {}
        d = self._params.n_dims
        if not isinstance(goals, Mapping):
            raise ValidationError(
                f"goals must be a dict {{step: goal}} of 0-based step indices to goals of shape ({d},), "
                f"got {type(goals).__name__}"
            )
        checked: dict[int, np.ndarray] = {}
        for k, goal in goals.items():
            if isinstance(k, (bool, np.bool_)) or not isinstance(k, (int, np.integer)):
                raise ValidationError(f"goals: key {_describe(k)} must be an integer step index (0-based)")
            if not 0 <= k < n:
                # set before step k: a goal at k >= n_steps (or k < 0) would never be set
                steps = f"steps 0..{n - 1}" if n else "no steps"
                raise ValidationError(f"goals: step {int(k)} is outside this run of n_steps = {n} ({steps})")
            checked[int(k)] = _point(goal, f"goals[{int(k)}]", d)
        return checked

    def __repr__(self) -> str:
        p = self._params
        return (f"OnlineDMP(n_dims={p.n_dims}, tau={p.tau}, alpha_g={p.alpha_g}, integrator={p.integrator!r}, "
                f"couplings={len(self._couplings)})")
