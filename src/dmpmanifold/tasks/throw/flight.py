"""Flight of the ball from release to landing: the paper's models and an air-drag model.

Every model maps release states to landing states for a batch of throws at once.

``ballistic``
    Eq. 5: no air, constant gravity; the landing time solves the quadratic in closed form.
``attenuated``
    Eq. 6: the release velocity is scaled by ``(1 + exp(-(R_max - R)/c_w)) (1 + cos beta)``
    (the paper's correction for the real robot moving faster than planned), then ballistic.
``drag``
    Quadratic air drag ``F = -0.5 rho C_d A |v| v`` with the ball's constants; integrated
    with fixed-step RK4 (1 ms) vectorised over throws, the floor crossing located on the
    step's cubic Hermite interpolant. At release speeds below 2 m/s drag shortens the range
    by well under 1 % (tests show it).
``attenuated_drag``
    Eq. 6 velocities with drag flight: the stand-in for a physical robot until an engine
    is used.

Landing is where the ball's centre reaches ``z = LANDING_HEIGHT_M`` (ball touching the floor).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..._validation import as_float_array, positive_float, real_float
from ...errors import ValidationError
from .constants import (
    AIR_DENSITY_KGPM3,
    ATTENUATION_WIDTH_M,
    BALL_MASS_KG,
    BALL_RADIUS_M,
    GRAVITY_MPS2,
    LANDING_HEIGHT_M,
    MAX_TASK_MAGNITUDE,
    SPHERE_DRAG_COEFFICIENT,
)

FLIGHT_MODELS: tuple[str, ...] = ("ballistic", "attenuated", "drag", "attenuated_drag")
"""Flight models of release states (this module)."""

ENGINE_FLIGHT: str = "mujoco"
"""The physics-engine robot (:mod:`dmpmanifold.tasks.throw.engine`): the whole throw, not only the flight."""

THROW_MODELS: tuple[str, ...] = FLIGHT_MODELS + (ENGINE_FLIGHT,)
"""Names accepted wherever a throw is simulated (``simulate_throws``, the CLI, the study)."""


@dataclass(frozen=True)
class Landing:
    """Where and when a batch of balls lands.

    Attributes
    ----------
    time_s : ndarray, shape (n,)
        Flight time from release [s].
    position_m : ndarray, shape (n, 3)
        Ball centre at landing [m] (z = landing height).
    velocity_mps : ndarray, shape (n, 3)
        Ball velocity at landing [m/s].
    """

    time_s: np.ndarray
    position_m: np.ndarray
    velocity_mps: np.ndarray


def check_flight(flight: str, allowed: tuple[str, ...] = FLIGHT_MODELS) -> str:
    """Return ``flight`` if it names a known model, else raise naming the choices."""
    if flight not in allowed:
        raise ValidationError(f"flight must be one of {', '.join(allowed)}; got {flight!r}")
    return flight


def _release_arrays(position_m: np.ndarray, velocity_mps: np.ndarray, z_land_m: float) -> tuple[np.ndarray, np.ndarray]:
    p = as_float_array(position_m, "release position", ndim=2, last_dim=3, max_abs=MAX_TASK_MAGNITUDE)
    v = as_float_array(velocity_mps, "release velocity", ndim=2, last_dim=3, max_abs=MAX_TASK_MAGNITUDE)
    if p.shape != v.shape:
        raise ValidationError(f"release position {p.shape} and velocity {v.shape} must have the same shape")
    if np.any(p[:, 2] < z_land_m):
        bad = int(np.argmax(p[:, 2] < z_land_m))
        raise ValidationError(
            f"release height {p[bad, 2]:.4f} m of throw {bad} is below the landing plane z = {z_land_m} m"
        )
    return p, v


def ballistic_landing(
    position_m: np.ndarray,
    velocity_mps: np.ndarray,
    gravity_mps2: float = GRAVITY_MPS2,
    z_land_m: float = LANDING_HEIGHT_M,
) -> Landing:
    """Land a batch of balls in vacuum (Eq. 5).

    ``z(t) = z0 + vz t - g t^2 / 2 = z_land`` gives
    ``t = (vz + sqrt(vz^2 + 2 g (z0 - z_land))) / g``; x and y move at constant speed.

    Parameters
    ----------
    position_m, velocity_mps : ndarray, shape (n, 3)
        Release states.
    """
    p, v = _release_arrays(position_m, velocity_mps, z_land_m)
    return _ballistic(p, v, positive_float(gravity_mps2, "gravity_mps2"), z_land_m)


def _ballistic(p: np.ndarray, v: np.ndarray, g: float = GRAVITY_MPS2, z_land_m: float = LANDING_HEIGHT_M) -> Landing:
    """Eq. 5 for checked release states (n, 3): the arithmetic of :func:`ballistic_landing`."""
    vz = v[:, 2]
    t = (vz + np.sqrt(vz * vz + 2.0 * g * (p[:, 2] - z_land_m))) / g  # (n,)
    land = p + v * t[:, None]
    land[:, 2] = z_land_m
    vel = v.copy()
    vel[:, 2] = vz - g * t
    return Landing(t, land, vel)


def attenuation_factor(
    R_m: np.ndarray, beta_rad: np.ndarray, R_max_m: float, c_w_m: float = ATTENUATION_WIDTH_M
) -> np.ndarray:
    """The speed factor of Eq. 6, ``(1 + exp(-(R_max - R)/c_w)) (1 + cos beta)``.

    Parameters
    ----------
    R_m : ndarray, shape (n,)
        Endpoint radius [m].
    beta_rad : ndarray, shape (n,)
        Endpoint azimuth [rad]; Eq. 6 holds for -90 deg < beta < 90 deg.
    R_max_m : float
        The endpoint radius that gives the highest release speed over the meta box [m].
    c_w_m : float
        Width of the exponential [m]; the paper's 20 mm.
    """
    R = as_float_array(R_m, "R_m", ndim=1, max_abs=MAX_TASK_MAGNITUDE)
    beta = as_float_array(beta_rad, "beta_rad", ndim=1)
    c_w = positive_float(c_w_m, "c_w_m")
    R_max_m = real_float(R_max_m, "R_max_m", minimum=-MAX_TASK_MAGNITUDE, maximum=MAX_TASK_MAGNITUDE)
    if np.any(np.abs(beta) >= np.pi / 2):
        raise ValidationError("Eq. 6 needs -90 deg < beta < 90 deg")
    if R.size and float(np.max(R) - R_max_m) / c_w > 700.0:  # exp overflows at ~709.8
        raise ValidationError(
            f"R_m = {float(np.max(R)):.4g} m lies too far beyond R_max = {R_max_m:.4g} m: Eq. 6's factor overflows"
        )
    return (1.0 + np.exp(-(R_max_m - R) / c_w)) * (1.0 + np.cos(beta))


def drag_constant_per_kg(
    radius_m: float = BALL_RADIUS_M,
    mass_kg: float = BALL_MASS_KG,
    air_density_kgpm3: float = AIR_DENSITY_KGPM3,
    drag_coefficient: float = SPHERE_DRAG_COEFFICIENT,
) -> float:
    """``k/m`` in ``a = -g e_z - (k/m)|v| v`` with ``k = 0.5 rho C_d pi r^2`` [1/m]."""
    area = np.pi * radius_m**2
    return 0.5 * air_density_kgpm3 * drag_coefficient * area / mass_kg


def _drag_derivative(state: np.ndarray, k_per_kg: float, g: float) -> np.ndarray:
    # state: (n, 6) = position, velocity
    v = state[:, 3:]
    speed = np.linalg.norm(v, axis=1, keepdims=True)
    acc = -k_per_kg * speed * v
    acc[:, 2] -= g
    return np.concatenate([v, acc], axis=1)


def drag_landing(
    position_m: np.ndarray,
    velocity_mps: np.ndarray,
    k_per_kg: float | None = None,
    gravity_mps2: float = GRAVITY_MPS2,
    z_land_m: float = LANDING_HEIGHT_M,
    dt_s: float = 1e-3,
    max_time_s: float = 10.0,
) -> Landing:
    """Land a batch of balls under gravity and quadratic air drag.

    ``dv/dt = -g e_z - (k/m) |v| v``, integrated by classical RK4 with step ``dt_s`` for all
    throws at once; a throw stops at the step where ``z`` crosses ``z_land_m``, and the
    crossing time is the root of the cubic Hermite interpolant of ``z`` over that step
    (local error O(dt^4), far below a millimetre at 1 ms).
    """
    p, v = _release_arrays(position_m, velocity_mps, z_land_m)
    k = drag_constant_per_kg() if k_per_kg is None else float(k_per_kg)
    g = positive_float(gravity_mps2, "gravity_mps2")
    h = positive_float(dt_s, "dt_s")
    n = p.shape[0]
    state = np.concatenate([p, v], axis=1)  # (n, 6)
    t_land = np.full(n, np.nan)
    land_state = np.zeros((n, 6))
    active = np.ones(n, dtype=bool)
    t = 0.0
    n_steps = int(np.ceil(max_time_s / h))
    for _ in range(n_steps):
        if not active.any():
            break
        act = np.flatnonzero(active)  # (n_active,)
        s0 = state[act]
        d0 = _drag_derivative(s0, k, g)
        k2 = _drag_derivative(s0 + 0.5 * h * d0, k, g)
        k3 = _drag_derivative(s0 + 0.5 * h * k2, k, g)
        k4 = _drag_derivative(s0 + h * k3, k, g)
        s1 = s0 + (h / 6.0) * (d0 + 2.0 * k2 + 2.0 * k3 + k4)
        crossed = s1[:, 2] <= z_land_m
        if crossed.any():
            d1 = _drag_derivative(s1[crossed], k, g)
            tau = _hermite_root(s0[crossed, 2] - z_land_m, d0[crossed, 2] * h, s1[crossed, 2] - z_land_m, d1[:, 2] * h)
            idx = act[crossed]
            t_land[idx] = t + tau * h
            land_state[idx] = _hermite_eval(s0[crossed], d0[crossed] * h, s1[crossed], d1 * h, tau)
            land_state[idx, 2] = z_land_m
        state[act] = s1
        active[act[crossed]] = False
        t += h
    if active.any():
        raise ValidationError(f"{int(active.sum())} throw(s) did not land within max_time_s = {max_time_s} s")
    return Landing(t_land, land_state[:, :3], land_state[:, 3:])


def _hermite_eval(y0: np.ndarray, m0: np.ndarray, y1: np.ndarray, m1: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Cubic Hermite interpolant on [0, 1] (slopes already multiplied by the step)."""
    s = s[:, None] if y0.ndim == 2 else s
    s2, s3 = s * s, s * s * s
    return (2 * s3 - 3 * s2 + 1) * y0 + (s3 - 2 * s2 + s) * m0 + (-2 * s3 + 3 * s2) * y1 + (s3 - s2) * m1


def _hermite_root(y0: np.ndarray, m0: np.ndarray, y1: np.ndarray, m1: np.ndarray) -> np.ndarray:
    """Root in [0, 1] of the cubic Hermite interpolant with y0 > 0 >= y1 (Newton from the secant)."""
    s = np.clip(y0 / np.where(y0 - y1 > 0, y0 - y1, 1.0), 0.0, 1.0)
    for _ in range(8):
        f = _hermite_eval(y0, m0, y1, m1, s)
        s2 = s * s
        df = (6 * s2 - 6 * s) * y0 + (3 * s2 - 4 * s + 1) * m0 + (-6 * s2 + 6 * s) * y1 + (3 * s2 - 2 * s) * m1
        s = np.clip(s - f / np.where(np.abs(df) > 1e-300, df, 1e-300), 0.0, 1.0)
    return s


def release_velocity(flight: str, velocity_mps: np.ndarray, R_m: np.ndarray, beta_rad: np.ndarray,
                     R_max_m: float) -> np.ndarray:
    """The ball's release velocity under ``flight``'s velocity profile (Eq. 6 for attenuated models).

    Parameters
    ----------
    velocity_mps : ndarray, shape (n, 3)
        The holder's velocity at release (the kinematic, ballistic one).
    R_m, beta_rad : ndarray, shape (n,)
        Endpoint radius and azimuth of each throw.
    """
    if flight in ("attenuated", "attenuated_drag"):
        return velocity_mps * attenuation_factor(R_m, beta_rad, R_max_m)[:, None]
    return velocity_mps


def land(flight: str, position_m: np.ndarray, velocity_mps: np.ndarray, *, checked: bool = False) -> Landing:
    """Land release states with the flight dynamics of ``flight`` (velocity profiles applied before).

    ``checked=True`` says the caller already has finite (n, 3) float arrays above the landing
    plane (the run-time adapter), skipping the input checks of the vacuum model.
    """
    check_flight(flight)
    if flight in ("drag", "attenuated_drag"):
        return drag_landing(position_m, velocity_mps)
    if checked:
        return _ballistic(position_m, velocity_mps)
    return ballistic_landing(position_m, velocity_mps)
