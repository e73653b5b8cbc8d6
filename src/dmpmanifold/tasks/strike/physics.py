"""Forward model of the strike task: the HP6's striker hits a puck at rest, the puck slides to rest.

The model, for a batch of ``n`` strikes at once (every function takes ``(n, ...)`` arrays):

1. **Impact** (instantaneous, 1-D along the line of centres). The striker (effective mass
   ``M``) moves at the tool velocity ``V`` of the DMP at the impact instant; the puck (mass
   ``m``) is at rest. Only the horizontal part of ``V`` matters (the puck is held on the table
   and the striker's face is vertical, so the table takes any vertical impulse), and of it only
   the component ``V_n = V . n`` along the line of centres ``n`` (frictionless contact: no
   tangential impulse, hence no spin). By default ``n`` is the direction of the horizontal tool
   velocity: a central strike, ``V_n = |V_xy|``. Momentum ``M V_n = M V_n' + m v`` and Newton's
   restitution law ``v - V_n' = e V_n`` give::

       v   = (1 + e) M / (M + m) V_n            (puck, along n)
       V_n' = (M - e m) / (M + m) V_n           (striker, after)

   and the kinetic energy lost, ``(1 - e^2)/2 * M m / (M + m) * V_n^2 >= 0``. For
   ``M -> inf`` (a position-controlled arm, the default) ``v = (1 + e) V_n``.
2. **Sliding** with Coulomb friction: the deceleration ``mu_k g`` opposes the velocity; the
   puck does not spin (step 1), so it slides on the straight line ``p0 + s u`` (``u = n``) and
   stops at::

       d = v^2 / (2 mu_k g),    t = v / (mu_k g),    p_rest = p0 + d u.

   Air drag is neglected (at 2 m/s it shortens the slide by < 0.6 %, docs/strike_task.md).
3. **The table** (optional): a rectangle in the same frame. A puck whose centre would cross an
   edge before stopping falls off: it is flagged (``on_table = False``) and its ``rest_point_m``
   is NaN, so it cannot be used as a landing point by mistake; ``free_rest_point_m`` keeps where
   it would stop on an unbounded table.

Sources: the impact law is Newton's experimental law of restitution with conservation of
momentum (any mechanics text, e.g. Goldsmith, *Impact*, 1960, ch. 2); the sliding is Coulomb's
law of kinetic friction at constant deceleration. The constants are in
:mod:`dmpmanifold.tasks.strike.constants` and docs/strike_task.md.

Units: metres, metres per second, seconds, radians, kilograms; angles are measured
anticlockwise from the +x axis of the table frame (the robot's base frame projected on the
table).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..._validation import PlausibleRange, as_float_array, plausible_float, positive_float, real_float
from ...data.tables import PLAUSIBLE_MAX
from ...errors import ValidationError
from .constants import (
    GRAVITY_MPS2,
    KINETIC_FRICTION,
    MAX_STRIKE_MAGNITUDE,
    MIN_STRIKE_SPEED_MPS,
    PUCK_MASS_KG,
    PUCK_RADIUS_M,
    RESTITUTION,
    STRIKER_EFFECTIVE_MASS_KG,
    STRIKER_RADIUS_M,
    TABLE_X_RANGE_M,
    TABLE_Y_RANGE_M,
)

__all__ = [
    "StrikeParams",
    "StrikeResult",
    "impact_velocities",
    "slide",
    "strike_outcome",
    "task_parameters",
    "tool_speed_for_distance",
    "strike_velocity_for_target",
    "tool_speed_for_tau",
    "tau_for_tool_speed",
    "striker_centre_at_impact",
]

#: heaviest finite effective striker mass accepted [kg]; beyond it pass math.inf.
MAX_STRIKER_MASS_KG: float = 1e9

# Unchecked beyond > 0, a value in another unit ran: mu_k=25 (percent) slid the puck 1 % as
# far, puck_mass_kg=163 (g) made the impact the infinite striker's, puck_radius_m=38.1 (mm)
# moved the contact metres away, a table in mm put every rest point on it. The ranges are
# wide (any puck, table and planet of this kind); a value outside is a slip, and the message
# says in which unit it may have been typed.
PLAUSIBLE_STRIKE_RANGES: dict[str, PlausibleRange] = {
    "puck_mass_kg": PlausibleRange(0.001, 10.0, "kg", hint="g"),
    "puck_radius_m": PlausibleRange(0.005, 0.2, "m", hint="mm"),
    "mu_k": PlausibleRange(0.0, 3.0, low_open=True, hint="%"),
    "gravity_mps2": PlausibleRange(1.0, 30.0, "m/s^2"),
    "table_m": PlausibleRange(-PLAUSIBLE_MAX["_m"], PLAUSIBLE_MAX["_m"], "m", hint="mm"),
}
"""Accepted range of each :class:`StrikeParams` value (``table_m``: each bound of ``table_x_m``
and ``table_y_m``): a puck of 1 g to 10 kg and 5 mm to 0.2 m radius, dry friction below 3 (sticky
rubber), the gravity of a body between the Moon (1.6) and Jupiter (24.8), a table within 50 m of
the base."""


def _interval(value: Any, name: str) -> tuple[float, float] | None:
    """A (low, high) pair of finite floats with low < high, or None."""
    if value is None:
        return None
    if not isinstance(value, (tuple, list, np.ndarray)) or len(value) != 2:
        raise ValidationError(f"{name} must be a pair (low, high) [m] or None, got {value!r}")
    lo = plausible_float(value[0], f"{name}[0]", PLAUSIBLE_STRIKE_RANGES["table_m"])
    hi = plausible_float(value[1], f"{name}[1]", PLAUSIBLE_STRIKE_RANGES["table_m"])
    if not lo < hi:
        raise ValidationError(f"{name} must have low < high, got ({lo:g}, {hi:g})")
    return (lo, hi)


@dataclass(frozen=True)
class StrikeParams:
    """Physical parameters of one strike set-up (all SI).

    Attributes
    ----------
    puck_mass_kg : float
        Puck mass ``m`` [kg], in [0.001, 10] (regulation ice-hockey puck, 0.163 kg).
    puck_radius_m : float
        Puck radius [m], in [0.005, 0.2] (only places the striker at the impact).
    restitution : float
        Coefficient of restitution ``e`` of the striker-puck impact, in [0, 1].
    mu_k : float
        Coefficient of kinetic friction puck-table, in (0, 3].
    striker_mass_kg : float
        Effective mass ``M`` of the striker along the line of centres [kg], > 0; ``math.inf``
        (default) for a position-controlled arm whose speed the impact does not change.
    gravity_mps2 : float
        Gravity [m/s^2], in [1, 30].
    table_x_m, table_y_m : (float, float) or None
        Extent of the table top in the table frame [m], each bound within +-50 m; None for an
        unbounded table (both must be given or both None).

    A value outside its range (:data:`PLAUSIBLE_STRIKE_RANGES`) raises ``ValidationError``
    naming it, its unit, the range and, when it fits, the unit it was likely typed in
    (``puck_mass_kg = 163 kg ...; is it in g? 163 g is 0.163 kg``).
    """

    puck_mass_kg: float = PUCK_MASS_KG
    puck_radius_m: float = PUCK_RADIUS_M
    restitution: float = RESTITUTION
    mu_k: float = KINETIC_FRICTION
    striker_mass_kg: float = STRIKER_EFFECTIVE_MASS_KG
    gravity_mps2: float = GRAVITY_MPS2
    table_x_m: tuple[float, float] | None = TABLE_X_RANGE_M
    table_y_m: tuple[float, float] | None = TABLE_Y_RANGE_M

    def __post_init__(self) -> None:
        # Checked here so that parameters read from a file get the same checks as code.
        put = lambda name, value: object.__setattr__(self, name, value)  # noqa: E731 (frozen)
        for name in ("puck_mass_kg", "puck_radius_m", "mu_k", "gravity_mps2"):
            put(name, plausible_float(getattr(self, name), name, PLAUSIBLE_STRIKE_RANGES[name]))
        put("restitution", real_float(self.restitution, "restitution", minimum=0.0, maximum=1.0))
        m_eff = self.striker_mass_kg
        # inf is the physical default (rigid, position-controlled arm); real_float refuses
        # non-finite values, so accept +inf explicitly and check the rest as usual.
        if isinstance(m_eff, (float, np.floating)) and not isinstance(m_eff, bool) and m_eff == math.inf:
            put("striker_mass_kg", math.inf)
        else:
            put("striker_mass_kg", positive_float(m_eff, "striker_mass_kg", maximum=MAX_STRIKER_MASS_KG))
        tx = _interval(self.table_x_m, "table_x_m")
        ty = _interval(self.table_y_m, "table_y_m")
        if (tx is None) != (ty is None):
            raise ValidationError("table_x_m and table_y_m must both be given or both be None")
        put("table_x_m", tx)
        put("table_y_m", ty)

    @property
    def mass_ratio(self) -> float:
        """``M / (M + m)`` (1 for an infinite striker mass)."""
        return 1.0 / (1.0 + self.puck_mass_kg / self.striker_mass_kg)  # m / inf = 0

    @property
    def speed_gain(self) -> float:
        """``v / V_n = (1 + e) M / (M + m)``: puck speed per unit normal tool speed."""
        return (1.0 + self.restitution) * self.mass_ratio

    @property
    def deceleration_mps2(self) -> float:
        """Sliding deceleration ``mu_k g`` [m/s^2]."""
        return self.mu_k * self.gravity_mps2

    @property
    def has_table(self) -> bool:
        """True when the table's extent is given (pucks can fall off)."""
        return self.table_x_m is not None


def _params(params: Any) -> StrikeParams:
    if params is None:
        return StrikeParams()
    if not isinstance(params, StrikeParams):
        raise ValidationError(f"params must be a StrikeParams, got {type(params).__name__}")
    return params


@dataclass(frozen=True)
class StrikeResult:
    """Outcome of a batch of ``n`` strikes.

    Attributes
    ----------
    rest_point_m : ndarray, shape (n, 2)
        Where the puck's centre comes to rest [m]; NaN rows for pucks that leave the table.
    free_rest_point_m : ndarray, shape (n, 2)
        Where it would rest on an unbounded table [m] (equals ``rest_point_m`` on the table).
    puck_speed_mps : ndarray, shape (n,)
        Puck speed just after the impact [m/s].
    slide_distance_m : ndarray, shape (n,)
        Length of the free slide ``v^2 / (2 mu_k g)`` [m].
    slide_time_s : ndarray, shape (n,)
        Duration of the free slide ``v / (mu_k g)`` [s].
    direction_rad : ndarray, shape (n,)
        Direction of the slide (the line of centres), anticlockwise from +x [rad], in (-pi, pi].
    tool_normal_speed_mps : ndarray, shape (n,)
        Tool speed along the line of centres at the impact, ``V_n`` [m/s].
    on_table : ndarray of bool, shape (n,)
        False where the puck's centre crosses a table edge before stopping (all True without
        a table).
    """

    rest_point_m: np.ndarray
    free_rest_point_m: np.ndarray
    puck_speed_mps: np.ndarray
    slide_distance_m: np.ndarray
    slide_time_s: np.ndarray
    direction_rad: np.ndarray
    tool_normal_speed_mps: np.ndarray
    on_table: np.ndarray

    def task_parameters(self, origin_m: Any = (0.0, 0.0)) -> tuple[np.ndarray, np.ndarray]:
        """The rest point as (distance ``d_m``, bearing ``phi_rad``) from ``origin_m``; see
        :func:`task_parameters` (NaN for pucks that left the table)."""
        return task_parameters(self.rest_point_m, origin_m)


def _points(value: Any, name: str) -> np.ndarray:
    return as_float_array(value, name, ndim=2, last_dim=2, max_abs=MAX_STRIKE_MAGNITUDE)


def _first_bad(mask: np.ndarray) -> int:
    return int(np.flatnonzero(mask)[0])


def impact_velocities(tool_normal_speed_mps: Any, params: StrikeParams | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Speeds along the line of centres just after the impact, puck and striker.

    Conservation of momentum ``M V = M V' + m v`` and Newton's restitution law
    ``v - V' = e V`` (the puck at rest before) give::

        v  = (1 + e) M / (M + m) V
        V' = (M - e m) / (M + m) V        (= V for M = inf)

    Parameters
    ----------
    tool_normal_speed_mps : array_like, shape (n,)
        Striker speed ``V`` along the line of centres before the impact [m/s], >= 0.
    params : StrikeParams, optional
        ``M``, ``m``, ``e`` (default :class:`StrikeParams`).

    Returns
    -------
    puck_mps, striker_after_mps : ndarray, shape (n,)
    """
    p = _params(params)
    V = as_float_array(tool_normal_speed_mps, "tool_normal_speed_mps", ndim=1, max_abs=MAX_STRIKE_MAGNITUDE)  # (n,)
    if np.any(V < 0):
        raise ValidationError(f"tool_normal_speed_mps must be >= 0 (towards the puck), entry {_first_bad(V < 0)} is negative")
    puck = p.speed_gain * V  # (n,)
    if math.isinf(p.striker_mass_kg):
        striker = V.copy()  # the arm's servo keeps its commanded speed
    else:
        M, m = p.striker_mass_kg, p.puck_mass_kg
        striker = (M - p.restitution * m) / (M + m) * V  # (n,)
    return puck, striker


def slide(start_point_m: Any, velocity_mps: Any, params: StrikeParams | None = None
          ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Coulomb sliding from ``start_point_m`` at ``velocity_mps`` to rest (no table edges).

    The deceleration ``mu_k g`` is constant and opposes the velocity, so the puck moves on a
    straight line and stops after ``d = |v|^2 / (2 mu_k g)`` in ``t = |v| / (mu_k g)`` at
    ``p0 + d v / |v|``.

    Parameters
    ----------
    start_point_m : array_like, shape (n, 2)
        Puck centre when the slide starts [m].
    velocity_mps : array_like, shape (n, 2)
        Puck velocity then [m/s] (a zero row stays where it is).

    Returns
    -------
    rest_point_m : ndarray, shape (n, 2)
    distance_m, time_s : ndarray, shape (n,)
    """
    p = _params(params)
    p0 = _points(start_point_m, "start_point_m")  # (n, 2)
    v = _points(velocity_mps, "velocity_mps")  # (n, 2)
    if p0.shape != v.shape:
        raise ValidationError(f"start_point_m {p0.shape} and velocity_mps {v.shape} must have the same shape")
    return _slide(p0, v, p.deceleration_mps2)


def _slide(p0: np.ndarray, v: np.ndarray, a: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    speed = np.hypot(v[:, 0], v[:, 1])  # (n,)
    time = speed / a  # (n,)
    # p0 + d v/|v| with d = |v|^2/(2a) is p0 + v |v| / (2a): no division by a zero speed.
    rest = p0 + v * (speed / (2.0 * a))[:, None]  # (n, 2)
    return rest, speed * time / 2.0, time


def strike_outcome(
    impact_point_m: Any,
    tool_velocity_mps: Any,
    params: StrikeParams | None = None,
    line_of_centres: Any = None,
) -> StrikeResult:
    """Where a batch of struck pucks comes to rest (the task's forward model).

    ``V_n = V_xy . n`` (``n`` the unit line of centres, default ``V_xy / |V_xy|``);
    ``v = (1 + e) M / (M + m) V_n`` along ``n``; ``d = v^2 / (2 mu_k g)``,
    ``t = v / (mu_k g)``, ``p_rest = p0 + d n`` (module docstring for the derivation and the
    assumptions).

    Parameters
    ----------
    impact_point_m : array_like, shape (n, 2) or (1, 2)
        Puck centre at the impact (the puck at rest) [m]; one row is shared by every strike.
    tool_velocity_mps : array_like, shape (n, 2) or (n, 3)
        The striker's (the DMP's) velocity at the impact instant [m/s]; a z component is
        ignored (taken by the table).
    params : StrikeParams, optional
        Puck, table and striker (default :class:`StrikeParams`).
    line_of_centres : array_like, shape (n, 2), optional
        Direction from the striker's centre to the puck's at contact (any length > 0); for an
        off-centre strike. Default: the horizontal tool direction (a central strike). The tool
        must move towards the puck along it.

    Returns
    -------
    StrikeResult

    Raises
    ------
    ValidationError
        NaN/inf, wrong shapes, a strike without horizontal speed towards the puck, or a puck
        that starts off the table.
    """
    p = _params(params)
    p0 = _points(impact_point_m, "impact_point_m")  # (n, 2) or (1, 2)
    vt = as_float_array(tool_velocity_mps, "tool_velocity_mps", ndim=2, max_abs=MAX_STRIKE_MAGNITUDE)  # (n, 2|3)
    if vt.shape[1] not in (2, 3):
        raise ValidationError(f"tool_velocity_mps must have shape (n, 2) or (n, 3), got {vt.shape}")
    n = vt.shape[0]
    if p0.shape[0] not in (1, n):
        raise ValidationError(f"impact_point_m has {p0.shape[0]} rows, tool_velocity_mps {n}: give one row or one per strike")
    p0 = np.broadcast_to(p0, (n, 2))  # (n, 2)
    v_xy = vt[:, :2]  # (n, 2)
    if line_of_centres is None:
        speed_xy = np.hypot(v_xy[:, 0], v_xy[:, 1])  # (n,)
        still = speed_xy <= MIN_STRIKE_SPEED_MPS
        if np.any(still):
            raise ValidationError(
                f"tool_velocity_mps row {_first_bad(still)} has no horizontal speed (<= {MIN_STRIKE_SPEED_MPS:g} m/s): no strike"
            )
        u = v_xy / speed_xy[:, None]  # (n, 2)
        v_n = speed_xy  # (n,)
    else:
        lc = _points(line_of_centres, "line_of_centres")  # (n, 2)
        if lc.shape != (n, 2):
            raise ValidationError(f"line_of_centres must have shape ({n}, 2), got {lc.shape}")
        norm = np.hypot(lc[:, 0], lc[:, 1])  # (n,)
        if np.any(norm <= 0):
            raise ValidationError(f"line_of_centres row {_first_bad(norm <= 0)} is zero: no direction")
        u = lc / norm[:, None]  # (n, 2)
        v_n = np.einsum("ij,ij->i", v_xy, u)  # (n,); the tangential part is not transferred
        away = v_n <= MIN_STRIKE_SPEED_MPS
        if np.any(away):
            raise ValidationError(
                f"tool_velocity_mps row {_first_bad(away)} does not move towards the puck along line_of_centres: no impact"
            )
    if p.has_table:
        (x0, x1), (y0, y1) = p.table_x_m, p.table_y_m
        off = (p0[:, 0] < x0) | (p0[:, 0] > x1) | (p0[:, 1] < y0) | (p0[:, 1] > y1)
        if np.any(off):
            i = _first_bad(off)
            raise ValidationError(
                f"impact_point_m row {i} ({p0[i, 0]:.4g}, {p0[i, 1]:.4g}) m is off the table x {p.table_x_m}, y {p.table_y_m}"
            )
    speed = p.speed_gain * v_n  # (n,)
    free_rest, distance, time = _slide(p0, u * speed[:, None], p.deceleration_mps2)
    if p.has_table:
        (x0, x1), (y0, y1) = p.table_x_m, p.table_y_m
        # The table is convex and the start is on it, so the straight slide stays on it iff
        # its end does (edges count as on the table: the centre has not crossed them).
        on = (free_rest[:, 0] >= x0) & (free_rest[:, 0] <= x1) & (free_rest[:, 1] >= y0) & (free_rest[:, 1] <= y1)
    else:
        on = np.ones(n, dtype=bool)
    rest = np.where(on[:, None], free_rest, np.nan)  # (n, 2)
    direction = np.arctan2(u[:, 1], u[:, 0])  # (n,)
    return StrikeResult(rest, free_rest, speed, distance, time, direction, v_n.copy(), on)


def task_parameters(rest_point_m: Any, origin_m: Any = (0.0, 0.0)) -> tuple[np.ndarray, np.ndarray]:
    """The task parameters of rest points: distance and bearing from a fixed origin.

    ``d = |p - o|``, ``phi = atan2(p_y - o_y, p_x - o_x)`` (anticlockwise from +x, in (-pi, pi]).

    Parameters
    ----------
    rest_point_m : array_like, shape (n, 2)
        Rest points [m]; NaN rows (pucks off the table) give NaN.
    origin_m : array_like, shape (2,)
        The origin [m]; default the robot's base axis (0, 0).

    Returns
    -------
    d_m, phi_rad : ndarray, shape (n,)
    """
    p = as_float_array(rest_point_m, "rest_point_m", ndim=2, last_dim=2, allow_nonfinite=True)  # (n, 2)
    if np.any(np.isinf(p)) or np.any(np.abs(p[np.isfinite(p)]) > MAX_STRIKE_MAGNITUDE):
        raise ValidationError(f"rest_point_m must be finite (or NaN for a puck off the table) and |value| <= {MAX_STRIKE_MAGNITUDE:.0e}")
    o = as_float_array(origin_m, "origin_m", ndim=1, last_dim=2, max_abs=MAX_STRIKE_MAGNITUDE)  # (2,)
    rel = p - o  # (n, 2)
    return np.hypot(rel[:, 0], rel[:, 1]), np.arctan2(rel[:, 1], rel[:, 0])


def tool_speed_for_distance(slide_distance_m: Any, params: StrikeParams | None = None) -> np.ndarray:
    """The tool speed (along the line of centres) that slides the puck a distance ``d``.

    Inverse of the forward model: ``v = sqrt(2 mu_k g d)``, ``V_n = v / ((1 + e) M / (M + m))``.

    Parameters
    ----------
    slide_distance_m : array_like, shape (n,)
        Wanted slide length [m], >= 0.

    Returns
    -------
    ndarray, shape (n,)
        Tool speed [m/s].
    """
    p = _params(params)
    d = as_float_array(slide_distance_m, "slide_distance_m", ndim=1, max_abs=MAX_STRIKE_MAGNITUDE)  # (n,)
    if np.any(d < 0):
        raise ValidationError(f"slide_distance_m must be >= 0, entry {_first_bad(d < 0)} is negative")
    return np.sqrt(2.0 * p.deceleration_mps2 * d) / p.speed_gain


def strike_velocity_for_target(impact_point_m: Any, target_point_m: Any, params: StrikeParams | None = None) -> np.ndarray:
    """The horizontal tool velocity of a central strike that stops the puck at a target.

    Direction ``u = (q - p0) / |q - p0|``, speed from :func:`tool_speed_for_distance` of
    ``|q - p0|``. Table edges are not checked here (a target off the table is caught by
    :func:`strike_outcome`).

    Parameters
    ----------
    impact_point_m : array_like, shape (n, 2) or (1, 2)
        Puck centre before the strike [m].
    target_point_m : array_like, shape (n, 2)
        Wanted rest point [m], distinct from the start.

    Returns
    -------
    ndarray, shape (n, 2)
        Tool velocity at the impact [m/s].
    """
    p = _params(params)
    p0 = _points(impact_point_m, "impact_point_m")  # (n, 2) or (1, 2)
    q = _points(target_point_m, "target_point_m")  # (n, 2)
    if p0.shape[0] not in (1, q.shape[0]):
        raise ValidationError(f"impact_point_m has {p0.shape[0]} rows, target_point_m {q.shape[0]}: give one row or one per target")
    rel = q - p0  # (n, 2)
    dist = np.hypot(rel[:, 0], rel[:, 1])  # (n,)
    if np.any(dist <= 0):
        raise ValidationError(f"target_point_m row {_first_bad(dist <= 0)} is the puck's start: no direction to strike in")
    speed = np.sqrt(2.0 * p.deceleration_mps2 * dist) / p.speed_gain  # (n,)
    return rel * (speed / dist)[:, None]


def tool_speed_for_tau(tau_s: Any, v_typ_mps: float, tau_typ_s: float) -> np.ndarray:
    """The tool speed at the impact of a DMP strike replayed with time constant ``tau``.

    A DMP's roll-out with time constant ``tau`` is the one with ``tau_typ`` on the time axis
    scaled by ``tau / tau_typ`` (the phase and the transformation system of paper Eq. 1-2 see
    time only as ``t / tau``), so every velocity scales by ``tau_typ / tau``::

        V(tau) = v_typ * tau_typ / tau

    Parameters
    ----------
    tau_s : array_like, shape (n,)
        Time constants [s], > 0.
    v_typ_mps : float
        Tool speed at the impact of the typical strike [m/s], > 0.
    tau_typ_s : float
        Time constant of the typical strike [s], > 0.

    Returns
    -------
    ndarray, shape (n,)
        Tool speed [m/s].
    """
    tau = as_float_array(tau_s, "tau_s", ndim=1, max_abs=MAX_STRIKE_MAGNITUDE)  # (n,)
    if np.any(tau <= 0):
        raise ValidationError(f"tau_s must be > 0, entry {_first_bad(tau <= 0)} is not")
    v_typ = positive_float(v_typ_mps, "v_typ_mps", maximum=MAX_STRIKE_MAGNITUDE)
    tau_typ = positive_float(tau_typ_s, "tau_typ_s", maximum=MAX_STRIKE_MAGNITUDE)
    return v_typ * tau_typ / tau


def tau_for_tool_speed(tool_speed_mps: Any, v_typ_mps: float, tau_typ_s: float) -> np.ndarray:
    """Inverse of :func:`tool_speed_for_tau`: ``tau = tau_typ * v_typ / V``.

    Parameters
    ----------
    tool_speed_mps : array_like, shape (n,)
        Wanted tool speeds at the impact [m/s], > 0.

    Returns
    -------
    ndarray, shape (n,)
        Time constants [s].
    """
    V = as_float_array(tool_speed_mps, "tool_speed_mps", ndim=1, max_abs=MAX_STRIKE_MAGNITUDE)  # (n,)
    if np.any(V <= 0):
        raise ValidationError(f"tool_speed_mps must be > 0, entry {_first_bad(V <= 0)} is not")
    v_typ = positive_float(v_typ_mps, "v_typ_mps", maximum=MAX_STRIKE_MAGNITUDE)
    tau_typ = positive_float(tau_typ_s, "tau_typ_s", maximum=MAX_STRIKE_MAGNITUDE)
    return tau_typ * v_typ / V


def striker_centre_at_impact(
    impact_point_m: Any,
    direction_rad: Any,
    params: StrikeParams | None = None,
    striker_radius_m: float = STRIKER_RADIUS_M,
) -> np.ndarray:
    """Where the striker's centre must be at the impact for a central strike in a direction.

    The discs touch on the line of centres: ``c = p0 - (r_puck + r_striker) (cos psi, sin psi)``.
    This is the point the typical strike's path passes through at its peak speed.

    Parameters
    ----------
    impact_point_m : array_like, shape (n, 2) or (1, 2)
        Puck centre [m].
    direction_rad : array_like, shape (n,)
        Strike direction ``psi`` [rad].
    striker_radius_m : float
        Radius of the (cylindrical) striker [m], > 0.

    Returns
    -------
    ndarray, shape (n, 2)
    """
    p = _params(params)
    p0 = _points(impact_point_m, "impact_point_m")  # (n, 2) or (1, 2)
    psi = as_float_array(direction_rad, "direction_rad", ndim=1, max_abs=MAX_STRIKE_MAGNITUDE)  # (n,)
    if p0.shape[0] not in (1, psi.shape[0]):
        raise ValidationError(f"impact_point_m has {p0.shape[0]} rows, direction_rad {psi.shape[0]}: give one row or one per strike")
    r = p.puck_radius_m + positive_float(striker_radius_m, "striker_radius_m", maximum=MAX_STRIKE_MAGNITUDE)
    return p0 - r * np.stack([np.cos(psi), np.sin(psi)], axis=1)
