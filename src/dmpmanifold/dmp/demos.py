"""Synthetic demonstrations for tests, benchmarks and examples."""

from __future__ import annotations

from typing import Literal, overload

import numpy as np

from .._validation import as_float_array, nonnegative_float, positive_float
from ..errors import ValidationError
from .operator import check_dt, time_grid

__all__ = ["minimum_jerk_arc", "DEMO_START", "DEMO_GOAL", "DEMO_ARC_HEIGHT"]

#: default demo start [m] (x, y, z)
DEMO_START: tuple[float, float, float] = (0.40, -0.20, 0.30)
#: default demo goal [m]
DEMO_GOAL: tuple[float, float, float] = (0.70, 0.20, 0.60)
#: default height of the arc above the straight reach [m]
DEMO_ARC_HEIGHT: float = 0.20


@overload
def minimum_jerk_arc(
    duration: float = ...,
    dt: float = ...,
    start: np.ndarray | tuple[float, float, float] = ...,
    goal: np.ndarray | tuple[float, float, float] = ...,
    arc_height: float = ...,
    *,
    return_derivatives: Literal[False] = ...,
) -> tuple[np.ndarray, np.ndarray]: ...


@overload
def minimum_jerk_arc(
    duration: float = ...,
    dt: float = ...,
    start: np.ndarray | tuple[float, float, float] = ...,
    goal: np.ndarray | tuple[float, float, float] = ...,
    arc_height: float = ...,
    *,
    return_derivatives: Literal[True],
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]: ...


def minimum_jerk_arc(
    duration: float = 5.0,
    dt: float = 0.001,
    start: np.ndarray | tuple[float, float, float] = DEMO_START,
    goal: np.ndarray | tuple[float, float, float] = DEMO_GOAL,
    arc_height: float = DEMO_ARC_HEIGHT,
    *,
    return_derivatives: bool = False,
):
    """A smooth 3-D reach that rises in an arc and is at rest at both ends.

    With ``r = t / duration``::

        x(t) = start + (goal - start) m(r) + arc_height * a(r) * e_z
        m(r) = 10 r^3 - 15 r^4 + 6 r^5          (minimum-jerk profile)
        a(r) = 64 r^3 (1 - r)^3                  (bump, peak 1 at r = 1/2)

    Both ``m`` and ``a`` have zero first and second derivatives at r = 0 and r = 1, so the
    velocity *and* the acceleration vanish at both ends; a DMP started at rest can then
    reproduce the demo.

    Parameters
    ----------
    duration : float
        Length of the movement [s].
    dt : float
        Sample period [s]; samples at ``k dt`` up to ``duration``.
    start, goal : array_like, shape (3,)
        End points [m].
    arc_height : float
        Height of the bump along +z above the straight minimum-jerk reach [m] (>= 0).
    return_derivatives : bool
        Also return the exact velocity and acceleration.

    Returns
    -------
    times : ndarray, shape (n_samples,)
    positions : ndarray, shape (n_samples, 3)
    velocities, accelerations : ndarray, shape (n_samples, 3)
        Only with ``return_derivatives=True``.
    """
    duration = positive_float(duration, "duration")
    dt = check_dt(dt)
    if dt >= duration:
        raise ValidationError(f"dt ({dt!r} s) must be smaller than duration ({duration!r} s)")
    x0 = as_float_array(start, "start", ndim=1, last_dim=3)
    xg = as_float_array(goal, "goal", ndim=1, last_dim=3)
    height = nonnegative_float(arc_height, "arc_height")

    t = time_grid(dt, duration)  # (n_samples,)
    r = t / duration
    m = r**3 * (10.0 - 15.0 * r + 6.0 * r**2)
    dm = 30.0 * r**2 * (1.0 - r) ** 2 / duration
    ddm = 60.0 * r * (1.0 - r) * (1.0 - 2.0 * r) / duration**2
    a = 64.0 * r**3 * (1.0 - r) ** 3
    da = 192.0 * r**2 * (1.0 - r) ** 2 * (1.0 - 2.0 * r) / duration
    dda = 192.0 * r * (1.0 - r) * (2.0 - 10.0 * r + 10.0 * r**2) / duration**2

    delta = xg - x0  # (3,)
    ez = np.array([0.0, 0.0, 1.0])
    pos = x0 + m[:, None] * delta + height * a[:, None] * ez  # (n_samples, 3)
    if not return_derivatives:
        return t, pos
    vel = dm[:, None] * delta + height * da[:, None] * ez
    acc = ddm[:, None] * delta + height * dda[:, None] * ez
    return t, pos, vel, acc
