"""Acceleration coupling terms for :class:`~dmpmanifold.dmp.online.OnlineDMP`: obstacle avoidance.

A coupling term is a callable ``(OnlineState) -> acceleration`` of shape (n_dims,) [m/s^2],
added to ``d2x/dt2`` of the transformation system; Hoffmann et al. (2009) add the same term
as ``p(x, v)`` to ``tau dv/dt`` (``p = tau^2 c``). Two built-ins, both batched over several
obstacles (the accelerations of the obstacles add up):

* :func:`point_obstacle_avoidance` -- the steering term of Hoffmann, Pastor, Park & Schaal
  (2009), "Biologically-inspired dynamical systems for movement generation: automatic
  real-time goal adaptation and obstacle avoidance", ICRA 2009:

      p = gamma R v phi exp(-beta phi),   phi = angle between v and o - x,

  ``R`` the rotation by +90 deg about ``r = (o - x) x v``, so ``R v = r_hat x v``: the
  velocity is turned away from the obstacle, hardest when heading at it at a small angle.
  Written here with the physical velocity ``xd``: ``c = gamma (r_hat x xd) phi exp(-beta phi)``
  with ``gamma`` [1/s]; Hoffmann's ``gamma_H = tau gamma``. The term depends on the heading
  only, not on the distance: it turns the motion but cannot promise any clearance from an
  obstacle of finite size, so it is offered for point obstacles.

* :func:`sphere_avoidance` -- the dynamic potential field of Park, Hoffmann, Pastor & Schaal
  (2008), "Movement reproduction and obstacle avoidance with dynamic movement primitives and
  potential fields", Humanoids 2008, with the distance measured to the sphere's surface
  *inflated by the clearance*:

      U(x, xd) = lambda (-cos theta)^beta |xd| / p(x)     if cos theta < 0, else 0
      p(x) = |x - o| - (r + clearance),     cos theta = <xd, n> / |xd|,  n = (x - o) / |x - o|
      c = -grad_x U = lambda |xd| [ beta (-cos theta)^(beta-1) (I - n n^T) xd / (|xd| |x - o| p)
                                    + (-cos theta)^beta n / p^2 ]

  Why this one for spheres: it grows as ``1 / p`` towards the inflated surface while the
  motion heads at it (and vanishes when moving away or tangentially), so it acts as a barrier
  at the requested clearance: the first term turns the velocity to the tangent (around the
  sphere), the second brakes the approach. It is zero away from the obstacle's side, so the
  motion returns to the DMP's path and still converges to the goal. Heading exactly at the
  centre the turning term vanishes (a saddle, as for every potential field): the motion then
  stops in front of the sphere instead of going around.

Both need ``|xd| > 0``; at rest (the start) they return zero.
"""

from __future__ import annotations

from typing import Any, Callable

import numpy as np

from .._validation import as_float_array, nonnegative_float, positive_float
from ..errors import ValidationError

__all__ = [
    "hoffmann_steering",
    "park_sphere_potential",
    "point_obstacle_avoidance",
    "sphere_avoidance",
    "sphere_clearance",
]

#: speeds below this [m/s] count as rest (the angles are undefined).
_MIN_SPEED = 1e-9
#: distance to the inflated surface [m] below which the potential is capped (inside: the
#: coupling must stay finite; a state there has already broken the clearance).
_MIN_GAP = 1e-4


def _obstacles(centres: Any, name: str = "centres") -> np.ndarray:
    c = as_float_array(centres, name, ndim=(1, 2), max_abs=1e6)
    c = np.atleast_2d(c)  # (n_obstacles, 3)
    if c.shape[-1] != 3 or c.shape[0] < 1:
        raise ValidationError(f"{name} must have shape (3,) or (n_obstacles, 3), got {np.shape(centres)}")
    return c


def _radii(radii: Any, n_obstacles: int, *, max_abs: float | None = None) -> np.ndarray:
    """One radius per obstacle, shape (n_obstacles,), from one radius or one per obstacle."""
    r = as_float_array(radii, "radii", ndim=(0, 1), max_abs=max_abs)
    if r.ndim == 1 and r.shape[0] not in (1, n_obstacles):
        raise ValidationError(
            f"radii has {r.shape[0]} values for {n_obstacles} obstacle(s): give one radius, or one per obstacle"
        )
    return np.broadcast_to(r, (n_obstacles,))


def hoffmann_steering(position: np.ndarray, velocity: np.ndarray, obstacles: np.ndarray,
                      gamma: float, beta: float) -> np.ndarray:
    """Hoffmann et al. (2009) steering acceleration, summed over point obstacles.

    ``c = sum_j gamma (r_hat_j x xd) phi_j exp(-beta phi_j)``.

    Parameters
    ----------
    position, velocity : ndarray, shape (3,)
        ``x`` [m] and the physical velocity ``xd`` [m/s].
    obstacles : ndarray, shape (n_obstacles, 3)
    gamma : float
        Gain [1/s] (Hoffmann's ``gamma_H = tau gamma``).
    beta : float
        Angular decay [1/rad].

    Returns
    -------
    ndarray, shape (3,)
    """
    speed = float(np.linalg.norm(velocity))
    if speed < _MIN_SPEED:
        return np.zeros(3)
    diff = obstacles - position  # o - x, (n_obstacles, 3)
    dist = np.linalg.norm(diff, axis=1)  # (n_obstacles,)
    axis = np.cross(diff, velocity)  # r = (o - x) x v, (n_obstacles, 3)
    norm = np.linalg.norm(axis, axis=1)
    cos_phi = np.clip(diff @ velocity / (np.maximum(dist, 1e-300) * speed), -1.0, 1.0)
    phi = np.arccos(cos_phi)  # (n_obstacles,)
    ok = norm > 1e-12 * np.maximum(dist, 1e-300) * speed  # exactly (anti)parallel: no turning axis
    r_hat = np.where(ok[:, None], axis / np.where(ok, norm, 1.0)[:, None], 0.0)
    turned = np.cross(r_hat, velocity)  # R v for a quarter turn about r_hat (r_hat _|_ v)
    return gamma * np.sum(turned * (phi * np.exp(-beta * phi))[:, None], axis=0)


def park_sphere_potential(position: np.ndarray, velocity: np.ndarray, centres: np.ndarray,
                          radii: np.ndarray, lam: float, beta: float) -> np.ndarray:
    """``-grad_x U`` of Park et al. (2008)'s dynamic potential, summed over spheres.

    ``radii`` already include the clearance (the distance ``p`` is measured to the inflated
    surface). See the module docstring for the formula.

    Parameters
    ----------
    position, velocity : ndarray, shape (3,)
    centres : ndarray, shape (n_obstacles, 3)
    radii : ndarray, shape (n_obstacles,)
        Inflated radii ``r + clearance`` [m].
    lam : float
        Gain lambda [m^2/s].
    beta : float
        Exponent (>= 1) of ``-cos theta``.

    Returns
    -------
    ndarray, shape (3,)
    """
    speed = float(np.linalg.norm(velocity))
    if speed < _MIN_SPEED:
        return np.zeros(3)
    diff = position - centres  # x - o, (n_obstacles, 3)
    dist = np.maximum(np.linalg.norm(diff, axis=1), 1e-12)  # (n_obstacles,)
    n = diff / dist[:, None]
    cos_t = n @ velocity / speed  # (n_obstacles,)
    gap = np.maximum(dist - radii, _MIN_GAP)  # p(x), capped inside the inflated sphere
    active = cos_t < 0.0  # heading towards the sphere
    if not np.any(active):
        return np.zeros(3)
    m = -cos_t[active]
    g, d, nn = gap[active], dist[active], n[active]
    tangential = velocity - (nn @ velocity)[:, None] * nn  # (I - n n^T) xd, (n_active, 3)
    turn = (beta * m ** (beta - 1.0) / (speed * d * g))[:, None] * tangential
    push = (m**beta / g**2)[:, None] * nn
    return lam * speed * np.sum(turn + push, axis=0)


def point_obstacle_avoidance(obstacles: Any, *, gamma: float = 200.0, beta: float = 20.0 / np.pi) -> Callable[[Any], np.ndarray]:
    """Coupling term steering around point obstacles (Hoffmann et al. 2009).

    Parameters
    ----------
    obstacles : array_like, shape (3,) or (n_obstacles, 3)
        Obstacle positions [m].
    gamma : float
        Gain [1/s] of ``c = gamma (r_hat x xd) phi exp(-beta phi)`` (Hoffmann's
        ``gamma_H = tau gamma``: the paper's 1000 with tau = 5 s is 200 /s).
    beta : float
        Angular decay [1/rad] (the paper's 20 / pi).

    Returns
    -------
    callable
        ``(OnlineState) -> (3,)`` [m/s^2].
    """
    obs = _obstacles(obstacles, "obstacles")
    gamma = nonnegative_float(gamma, "gamma")
    beta = positive_float(beta, "beta")

    def coupling(state: Any) -> np.ndarray:
        _check_3d(state)
        return hoffmann_steering(state.position, state.velocity, obs, gamma, beta)

    coupling.obstacles = obs  # type: ignore[attr-defined]
    return coupling


def sphere_avoidance(centres: Any, radii: Any, clearance: float = 0.0, *, strength: float = 0.02,
                     beta: float = 2.0) -> Callable[[Any], np.ndarray]:
    """Coupling term keeping ``clearance`` from spheres (Park et al. 2008 dynamic potential).

    Parameters
    ----------
    centres : array_like, shape (3,) or (n_obstacles, 3)
        Sphere centres [m].
    radii : float or array_like, shape (n_obstacles,)
        Sphere radii [m] (> 0).
    clearance : float
        Margin [m] added to every radius: the potential's barrier sits at ``r + clearance``.
    strength : float
        lambda [m^2/s] of the potential (default 0.02, tried on a 0.58 m, 5 s reach: larger
        turns earlier and wider, smaller lets the path graze the barrier).
    beta : float
        Exponent of ``-cos theta`` (>= 1; Park et al. use 2).

    Returns
    -------
    callable
        ``(OnlineState) -> (3,)`` [m/s^2].
    """
    c = _obstacles(centres)
    r = _radii(radii, c.shape[0], max_abs=1e6).astype(np.float64)
    if np.any(r <= 0.0):
        raise ValidationError("radii must be > 0")
    inflated = r + nonnegative_float(clearance, "clearance", maximum=1e6)
    lam = nonnegative_float(strength, "strength")
    beta = real_beta = positive_float(beta, "beta")
    if real_beta < 1.0:
        raise ValidationError(f"beta must be >= 1 (the turning term has (-cos theta)^(beta-1)), got {beta!r}")

    def coupling(state: Any) -> np.ndarray:
        _check_3d(state)
        return park_sphere_potential(state.position, state.velocity, c, inflated, lam, beta)

    coupling.centres, coupling.radii, coupling.clearance = c, r, inflated - r  # type: ignore[attr-defined]
    return coupling


def sphere_clearance(positions: Any, centres: Any, radii: Any) -> np.ndarray:
    """Distance from each sample to the nearest sphere surface [m] (negative inside).

    Parameters
    ----------
    positions : array_like, shape (n_samples, 3)
    centres : array_like, shape (3,) or (n_obstacles, 3)
    radii : float or array_like, shape (n_obstacles,)

    Returns
    -------
    ndarray, shape (n_samples,)
    """
    x = as_float_array(positions, "positions", ndim=2, last_dim=3)
    c = _obstacles(centres)
    r = _radii(radii, c.shape[0])
    d = np.linalg.norm(x[:, None, :] - c[None], axis=2) - r[None]  # (n_samples, n_obstacles)
    return d.min(axis=1)


def _check_3d(state: Any) -> None:
    if state.position.shape != (3,):
        raise ValidationError(f"obstacle avoidance works in 3-D positions, the DMP has shape {state.position.shape}")
