"""Flight of the ball from release to landing: the paper's models and an air-drag model.

Every model maps release states to landing states for a batch of throws at once.

``ballistic``
    Eq. 5: no air, constant gravity; the landing time solves the quadratic in closed form.
``attenuated``
    Eq. 6: the release velocity is scaled by ``(1 + exp(-(R_max - R)/c_w)) (1 + cos beta)``
    (the paper's correction for the real robot moving faster than planned), then ballistic.
``drag``
    Quadratic air drag ``F = -0.5 rho C_d A |v| v`` with the ball's constants; integrated
    with RK4 vectorised over throws, 24 steps per flight (each throw its own step), the floor
    crossing located on the step's cubic Hermite interpolant (< 1e-9 m from a tight
    solve_ivp, see :func:`drag_landing`). At release speeds below 2 m/s drag shortens the range
    by well under 1 % (tests show it).
``attenuated_drag``
    Eq. 6 velocities with drag flight: the stand-in for a physical robot until an engine
    is used.

Landing is where the ball's centre reaches ``z = LANDING_HEIGHT_M`` (ball touching the floor).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..._validation import as_float_array, nonnegative_float, positive_float, real_float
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

ATTENUATED_FLIGHTS: tuple[str, ...] = ("attenuated", "attenuated_drag")
"""The flight models whose release speed carries Eq. 6's factor (:func:`attenuation_factor`)."""

ENGINE_FLIGHT: str = "mujoco"
"""The physics-engine robot (:mod:`dmpmanifold.tasks.throw.engine`): the whole throw, not only the flight."""

CELL_FLIGHT: str = "cell"
"""The robot cell (:mod:`dmpmanifold.tasks.throw.cell`): controller, contact release, variation, camera."""

THROW_MODELS: tuple[str, ...] = FLIGHT_MODELS + (ENGINE_FLIGHT, CELL_FLIGHT)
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


def _ballistic_one(p: tuple[float, float, float], v: tuple[float, float, float], g: float = GRAVITY_MPS2,
                   z_land_m: float = LANDING_HEIGHT_M) -> tuple[float, float, float]:
    """Landing position of one checked release state (Python floats): :func:`_ballistic`'s
    arithmetic without NumPy, for the run-time adapter's single throw."""
    px, py, pz = p
    vx, vy, vz = v
    t = (vz + math.sqrt(vz * vz + 2.0 * g * (pz - z_land_m))) / g
    return px + vx * t, py + vy * t, z_land_m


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
    if R.size and float(np.max(R) - R_max_m) / c_w > _EQ6_MAX_EXPONENT:
        raise ValidationError(
            f"R_m = {float(np.max(R)):.4g} m lies too far beyond R_max = {R_max_m:.4g} m: Eq. 6's factor overflows"
        )
    return _eq6_factor(R, beta, R_max_m, c_w, np.exp, np.cos)


#: largest ``(R - R_max) / c_w`` Eq. 6's factor is computed for: exp overflows float64 at ~709.8
_EQ6_MAX_EXPONENT = 700.0


def eq6_defined(R_m: Any, beta_rad: Any, R_max_m: float, c_w_m: float = ATTENUATION_WIDTH_M) -> Any:
    """Where :func:`attenuation_factor` takes a throw (else it raises): ``|beta| < 90 deg`` and
    ``R`` at most ``700 c_w`` beyond ``R_max``; elementwise for arrays, a bool for floats (NaN:
    False). For a caller that refuses such throws one by one instead."""
    return (abs(beta_rad) < np.pi / 2) & ((R_m - R_max_m) / c_w_m <= _EQ6_MAX_EXPONENT)


def _eq6_factor(R_m: Any, beta_rad: Any, R_max_m: float, c_w_m: float, exp: Any, cos: Any) -> Any:
    """Eq. 6's factor on checked arguments, with ``exp``/``cos`` of NumPy (arrays) or of
    :mod:`math` (one throw's Python floats, see :func:`land_one`): the formula written once."""
    return (1.0 + exp(-(R_max_m - R_m) / c_w_m)) * (1.0 + cos(beta_rad))


def drag_constant_per_kg(
    radius_m: float = BALL_RADIUS_M,
    mass_kg: float = BALL_MASS_KG,
    air_density_kgpm3: float = AIR_DENSITY_KGPM3,
    drag_coefficient: float = SPHERE_DRAG_COEFFICIENT,
) -> float:
    """``k/m`` in ``a = -g e_z - (k/m)|v| v`` with ``k = 0.5 rho C_d pi r^2`` [1/m]."""
    area = np.pi * radius_m**2
    return 0.5 * air_density_kgpm3 * drag_coefficient * area / mass_kg


_DRAG_K_PER_KG: float = drag_constant_per_kg()  # the ball's, as drag_landing's default


#: RK4 steps per (vacuum) flight time in :func:`drag_landing`: 24 steps keep the landing
#: within 1e-9 m of solve_ivp(rtol=1e-12) over the meta box (tests and bench_throws.py).
DRAG_STEPS_PER_FLIGHT: int = 24
#: largest RK4 step of :func:`drag_landing` [s] (long flights take more steps, not longer ones).
DRAG_MAX_STEP_S: float = 0.05


def _drag_acc(vx: Any, vy: Any, vz: Any, k: float, g: float, sqrt: Any = np.sqrt) -> tuple[Any, Any, Any]:
    """``a = -g e_z - k |v| v`` for velocity components of shape (n,), or floats with
    ``sqrt=math.sqrt`` (both correctly rounded: the same floats)."""
    c = sqrt(vx * vx + vy * vy + vz * vz)
    c = c * -k
    return c * vx, c * vy, c * vz - g


def _rk4_drag_step(x: Any, y: Any, z: Any, vx: Any, vy: Any, vz: Any, h: Any, hh: Any, h6: Any, k: float, g: float,
                   sqrt: Any = np.sqrt) -> tuple[tuple[Any, ...], tuple[Any, Any, Any]]:
    """One classical RK4 step of :func:`drag_landing` for arrays (n,) or one throw's floats.

    The acceleration depends on ``v`` only, so the position update is exactly
    ``x1 = x0 + h v0 + h^2 (a1 + a2 + a3) / 6``. ``hh = h / 2``, ``h6 = h / 6``. Returns the
    new state ``(x, y, z, vx, vy, vz)`` and the first stage's acceleration.
    """
    a1x, a1y, a1z = _drag_acc(vx, vy, vz, k, g, sqrt)
    a2x, a2y, a2z = _drag_acc(vx + hh * a1x, vy + hh * a1y, vz + hh * a1z, k, g, sqrt)
    a3x, a3y, a3z = _drag_acc(vx + hh * a2x, vy + hh * a2y, vz + hh * a2z, k, g, sqrt)
    a4x, a4y, a4z = _drag_acc(vx + h * a3x, vy + h * a3y, vz + h * a3z, k, g, sqrt)
    hq = h * h6  # h^2 / 6
    state = (x + h * vx + hq * (a1x + a2x + a3x), y + h * vy + hq * (a1y + a2y + a3y),
             z + h * vz + hq * (a1z + a2z + a3z), vx + h6 * (a1x + 2.0 * (a2x + a3x) + a4x),
             vy + h6 * (a1y + 2.0 * (a2y + a3y) + a4y), vz + h6 * (a1z + 2.0 * (a2z + a3z) + a4z))
    return state, (a1x, a1y, a1z)


def _drag_step_s(vz0: Any, z0: Any, g: float, z_land_m: float, h_max: float, sqrt: Any = np.sqrt,
                 clip: Any = np.clip) -> Any:
    """Each throw's RK4 step: its vacuum flight time (Eq. 5) over DRAG_STEPS_PER_FLIGHT, in
    [1e-6 s, h_max] (a zero flight time, release on the plane moving down, still gets a step)."""
    t_vac = (vz0 + sqrt(vz0 * vz0 + 2.0 * g * (z0 - z_land_m))) / g
    return clip(t_vac / DRAG_STEPS_PER_FLIGHT, 1e-6, h_max)


def _clip_float(x: float, lo: float, hi: float) -> float:
    return min(max(x, lo), hi)  # np.clip's order: the lower bound first


def _drag_landing_one(position_m: tuple[float, float, float], velocity_mps: tuple[float, float, float],
                      k: float, g: float = GRAVITY_MPS2, z_land_m: float = LANDING_HEIGHT_M,
                      h_max: float = DRAG_MAX_STEP_S, max_time_s: float = 10.0) -> tuple[float, float, float]:
    """:func:`drag_landing`'s landing position of one checked release state on Python floats.

    The same steps, crossing root and interpolant as the batched integrator, operation for
    operation (tests compare the floats): one throw in NumPy pays ~60 array calls per step.
    """
    x, y, z = position_m
    vx, vy, vz = velocity_mps
    h = _drag_step_s(vz, z, g, z_land_m, h_max, math.sqrt, _clip_float)
    hh, h6 = 0.5 * h, h / 6.0
    t = 0.0
    while True:
        (x1, y1, z1, vx1, vy1, vz1), _ = _rk4_drag_step(x, y, z, vx, vy, vz, h, hh, h6, k, g, math.sqrt)
        if z1 <= z_land_m:
            s = _hermite_root_one(z - z_land_m, vz * h, z1 - z_land_m, vz1 * h)
            return _hermite_eval(x, vx * h, x1, vx1 * h, s), _hermite_eval(y, vy * h, y1, vy1 * h, s), z_land_m
        x, y, z, vx, vy, vz = x1, y1, z1, vx1, vy1, vz1
        t = t + h
        if t > max_time_s:
            raise ValidationError(f"1 throw(s) did not land within max_time_s = {max_time_s} s")


def drag_landing(
    position_m: np.ndarray,
    velocity_mps: np.ndarray,
    k_per_kg: float | None = None,
    gravity_mps2: float = GRAVITY_MPS2,
    z_land_m: float = LANDING_HEIGHT_M,
    dt_s: float | None = None,
    max_time_s: float = 10.0,
    in_air: str = "raise",
) -> Landing:
    """Land a batch of balls under gravity and quadratic air drag.

    ``dx/dt = v``, ``dv/dt = -g e_z - (k/m) |v| v``, integrated by classical RK4 for all
    throws at once, each throw with its own step ``h_i = T_i / DRAG_STEPS_PER_FLIGHT``
    (``T_i`` its vacuum flight time, Eq. 5), at most ``DRAG_MAX_STEP_S`` (or ``dt_s``). The
    acceleration depends on ``v`` only, so RK4's position update is exactly
    ``x1 = x0 + h v0 + h^2 (a1 + a2 + a3) / 6`` (the 6-state RK4, with 3 of its 6 rows
    closed-form). A throw stops at the step where ``z`` crosses ``z_land_m``; the crossing
    time is the root of the cubic Hermite interpolant of ``z`` over that step, and the
    landing position and velocity are the Hermite interpolants at that time.

    Accuracy: the drag acceleration is small (~0.1 m/s^2 at 3 m/s) and smooth, so RK4 and the
    Hermite interpolant (exact for the gravity parabola) err by O(h^4) of the drag part only:
    <1e-9 m on the landing over the meta box at 24 steps per flight, against
    ``solve_ivp(DOP853, rtol=1e-12)`` (tests check 1e-5 m = 0.01 mm over random throws and
    the box corners; ``benchmarks/bench_throws.py`` prints the error).

    Parameters
    ----------
    position_m, velocity_mps : ndarray, shape (n, 3)
        Release states.
    k_per_kg : float, optional
        ``k/m`` [1/m], finite and >= 0 (0: no air, the ballistic flight); default the
        ball's, :func:`drag_constant_per_kg`.
    dt_s : float, optional
        Largest step [s]; default :data:`DRAG_MAX_STEP_S`.
    max_time_s : float
        A throw still in the air after this flight time is refused.
    in_air : {"raise", "nan"}
        What a throw still in the air after ``max_time_s`` gets: a ValidationError, or NaN
        time, position and velocity (a caller that refuses such throws one by one).

    Raises
    ------
    ValidationError
        Bad release states, or (``in_air="raise"``) a throw that has not landed within
        ``max_time_s``.
    """
    if in_air not in ("raise", "nan"):
        raise ValidationError(f"in_air must be 'raise' or 'nan', got {in_air!r}")
    p, v = _release_arrays(position_m, velocity_mps, z_land_m)
    # checked: a NaN made every throw fly on to max_time_s in steps of down to 1e-6 s (minutes),
    # a negative one (thrust) was refused as a throw that did not land
    k = drag_constant_per_kg() if k_per_kg is None else nonnegative_float(k_per_kg, "k_per_kg [1/m]")
    g = positive_float(gravity_mps2, "gravity_mps2")
    h_max = DRAG_MAX_STEP_S if dt_s is None else positive_float(dt_s, "dt_s")
    max_time_s = positive_float(max_time_s, "max_time_s")
    n = p.shape[0]
    t_land = np.full(n, np.nan)
    land_p = np.zeros((n, 3))
    land_v = np.zeros((n, 3))
    # each throw's own step: its vacuum flight time over a fixed count (a zero flight time,
    # release on the plane moving down, still gets a step: it lands at once)
    h = _drag_step_s(v[:, 2], p[:, 2], g, z_land_m, h_max)  # (n,)
    idx = np.arange(n)
    # structure of arrays: each component a contiguous (n_active,) array
    x, y, z = (np.ascontiguousarray(p[:, j]) for j in range(3))
    vx, vy, vz = (np.ascontiguousarray(v[:, j]) for j in range(3))
    hh, h6 = 0.5 * h, h / 6.0
    t = np.zeros(n)
    while idx.size:
        (x1, y1, z1, vx1, vy1, vz1), (a1x, a1y, a1z) = _rk4_drag_step(x, y, z, vx, vy, vz, h, hh, h6, k, g)
        crossed = z1 <= z_land_m
        if crossed.any():
            c = np.flatnonzero(crossed)
            hc = h[c]
            e1 = _drag_acc(vx1[c], vy1[c], vz1[c], k, g)
            P0 = np.stack([x[c], y[c], z[c]])  # (3, n_c)
            P1 = np.stack([x1[c], y1[c], z1[c]])
            V0 = np.stack([vx[c], vy[c], vz[c]])
            V1 = np.stack([vx1[c], vy1[c], vz1[c]])
            A0 = np.stack([a1x[c], a1y[c], a1z[c]])
            A1 = np.stack(e1)
            s = _hermite_root(P0[2] - z_land_m, V0[2] * hc, P1[2] - z_land_m, V1[2] * hc)  # (n_c,)
            j = idx[c]
            t_land[j] = t[c] + s * hc
            land_p[j] = _hermite_eval(P0.T, (V0 * hc).T, P1.T, (V1 * hc).T, s)
            land_p[j, 2] = z_land_m
            land_v[j] = _hermite_eval(V0.T, (A0 * hc).T, V1.T, (A1 * hc).T, s)
            keep = ~crossed
            idx, h, hh, h6, t = idx[keep], h[keep], hh[keep], h6[keep], t[keep]
            x, y, z, vx, vy, vz = (q[keep] for q in (x1, y1, z1, vx1, vy1, vz1))
        else:
            x, y, z, vx, vy, vz = x1, y1, z1, vx1, vy1, vz1
        t = t + h
        if idx.size and t.min() > max_time_s:
            break
    if idx.size:
        if in_air == "raise":
            raise ValidationError(f"{int(idx.size)} throw(s) did not land within max_time_s = {max_time_s} s")
        land_p[idx] = land_v[idx] = np.nan
    return Landing(t_land, land_p, land_v)


def _hermite_eval(y0: Any, m0: Any, y1: Any, m1: Any, s: Any) -> Any:
    """Cubic Hermite interpolant on [0, 1] (slopes already multiplied by the step): arrays
    (n,) or (n, k) with ``s`` (n,), or floats."""
    s = s[:, None] if np.ndim(y0) == 2 else s
    s2, s3 = s * s, s * s * s
    return (2 * s3 - 3 * s2 + 1) * y0 + (s3 - 2 * s2 + s) * m0 + (-2 * s3 + 3 * s2) * y1 + (s3 - s2) * m1


def _hermite_slope(y0: Any, m0: Any, y1: Any, m1: Any, s: Any) -> Any:
    """d/ds of :func:`_hermite_eval` (arrays or floats)."""
    s2 = s * s
    return (6 * s2 - 6 * s) * y0 + (3 * s2 - 4 * s + 1) * m0 + (-6 * s2 + 6 * s) * y1 + (3 * s2 - 2 * s) * m1


#: Newton iterations of the crossing root, from the quadratic start (:func:`_quadratic_disc`)
_ROOT_ITERATIONS = 8


def _quadratic_disc(y0: Any, m0: Any, y1: Any, m1: Any) -> Any:
    """Discriminant ``m0^2 - 4 c y0`` of the interpolant's quadratic part ``y0 + m0 s + c s^2``
    (arrays or floats), whose smaller positive root ``2 y0 / (sqrt(disc) - m0)`` starts the
    crossing root's Newton steps.

    A ballistic crossing is a parabola, which the Hermite interpolant holds exactly, so that
    start is the root but for the drag's small cubic part: Newton needs a step or two. From
    the secant instead, a tangent crossing (a release on the plane with no vertical speed)
    converges only linearly at first: 8 steps left its time 4e-9 s off.
    """
    c = 3 * (y1 - y0) - 2 * m0 - m1
    return m0 * m0 - 4 * c * y0


def _hermite_root(y0: np.ndarray, m0: np.ndarray, y1: np.ndarray, m1: np.ndarray) -> np.ndarray:
    """Root in [0, 1] of the cubic Hermite interpolant with y0 > 0 >= y1 (Newton from the
    quadratic start, or from the secant where that has no positive finite root)."""
    disc = _quadratic_disc(y0, m0, y1, m1)
    with np.errstate(divide="ignore", invalid="ignore"):
        quad = 2 * y0 / (np.sqrt(disc) - m0)  # NaN for disc < 0
    secant = y0 / np.where(y0 - y1 > 0, y0 - y1, 1.0)
    s = np.clip(np.where(np.isfinite(quad) & (quad > 0), quad, secant), 0.0, 1.0)
    for _ in range(_ROOT_ITERATIONS):
        f, df = _hermite_eval(y0, m0, y1, m1, s), _hermite_slope(y0, m0, y1, m1, s)
        s = np.clip(s - f / np.where(np.abs(df) > 1e-300, df, 1e-300), 0.0, 1.0)
    return s


def _hermite_root_one(y0: float, m0: float, y1: float, m1: float) -> float:
    """:func:`_hermite_root` of one crossing on floats (the same operations)."""
    disc = _quadratic_disc(y0, m0, y1, m1)
    den = math.sqrt(disc) - m0 if disc >= 0 else 0.0
    quad = 2 * y0 / den if den != 0.0 else math.inf
    s = quad if math.isfinite(quad) and quad > 0 else y0 / (y0 - y1 if y0 - y1 > 0 else 1.0)
    s = _clip_float(s, 0.0, 1.0)
    for _ in range(_ROOT_ITERATIONS):
        f, df = _hermite_eval(y0, m0, y1, m1, s), _hermite_slope(y0, m0, y1, m1, s)
        s = _clip_float(s - f / (df if abs(df) > 1e-300 else 1e-300), 0.0, 1.0)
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
    if flight in ATTENUATED_FLIGHTS:
        return velocity_mps * attenuation_factor(R_m, beta_rad, R_max_m)[:, None]
    return velocity_mps


def land_one(flight: str, position_m: tuple[float, float, float], velocity_mps: tuple[float, float, float],
             R_m: float, beta_rad: float, R_max_m: float) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    """One throw's ball release velocity and landing position under ``flight``, as floats.

    :func:`release_velocity` then :func:`land` for one throw; a release under the landing
    plane has no landing (NaN), as the batched callers mask it. Every model runs on Python floats (the drag models through
    :func:`_drag_landing_one`, the batched integrator's arithmetic). What the batched functions
    refuse is refused by them, by name (ValidationError): a throw outside Eq. 6's domain
    (:func:`eq6_defined`) by :func:`attenuation_factor`, a release state beyond the supported
    magnitude by :func:`drag_landing`, as is a ball still in the air after 10 s.

    Returns
    -------
    velocity_mps, landing_m : tuple of 3 floats
    """
    vx, vy, vz = velocity_mps
    if flight in ATTENUATED_FLIGHTS:
        if not eq6_defined(R_m, beta_rad, R_max_m):
            attenuation_factor(np.array([R_m]), np.array([beta_rad]), R_max_m)  # refuses it by name
        f = _eq6_factor(R_m, beta_rad, R_max_m, ATTENUATION_WIDTH_M, math.exp, math.cos)
        vx, vy, vz = vx * f, vy * f, vz * f
    if not position_m[2] >= LANDING_HEIGHT_M:  # released under the plane: no landing (NaN), as
        return (vx, vy, vz), (math.nan, math.nan, math.nan)  # the batched callers mask it
    if flight in ("drag", "attenuated_drag"):
        if max(abs(c) for c in (*position_m, vx, vy, vz)) <= MAX_TASK_MAGNITUDE:  # also False for NaN
            return (vx, vy, vz), _drag_landing_one(position_m, (vx, vy, vz), _DRAG_K_PER_KG)
        q = drag_landing(np.array([position_m]), np.array([[vx, vy, vz]])).position_m[0]  # refuses it by name
        return (vx, vy, vz), (float(q[0]), float(q[1]), float(q[2]))
    check_flight(flight)
    return (vx, vy, vz), _ballistic_one(position_m, (vx, vy, vz))


def land(flight: str, position_m: np.ndarray, velocity_mps: np.ndarray, *, checked: bool = False,
         in_air: str = "raise") -> Landing:
    """Land release states with the flight dynamics of ``flight`` (velocity profiles applied before).

    ``checked=True`` says the caller already has finite (n, 3) float arrays above the landing
    plane (the run-time adapter), skipping the input checks of the vacuum model. ``in_air``
    is :func:`drag_landing`'s (a vacuum throw above the plane always lands).
    """
    check_flight(flight)
    if flight in ("drag", "attenuated_drag"):
        return drag_landing(position_m, velocity_mps, in_air=in_air)
    if checked:
        return _ballistic(position_m, velocity_mps)
    return ballistic_landing(position_m, velocity_mps)
