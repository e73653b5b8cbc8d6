"""The plan as the robot receives it: serial link, the controller's interpolation and limits, servo delay.

The paper's station computer streamed the planned motion to the controller over a host link
(MotoCom). The controller does not see the 1 kHz plan; it sees points at the link period and
makes its own reference from them:

1. **Link**: the planned joint angles sampled every ``link_period_s`` (``q_k = q(k T_link)``).
2. **Interpolation**: the controller interpolates linearly between received points at its
   interpolation period ``T_ip``.
3. **Acceleration/deceleration filter**: a causal moving average over ``smoothing_s``
   (``n_s = round(smoothing_s / T_ip)`` samples), the usual way an interpolator smooths the
   corners of a piecewise-linear path: ``q_f[i] = mean(q_lin[i - n_s + 1 .. i])``; it delays the
   path by ``(n_s - 1) T_ip / 2`` and rounds its speed profile.
4. **Limits**: per joint a velocity limit ``v_max`` (datasheet speeds x ``speed_scale``) and an
   acceleration limit ``a_max = v_max / accel_time_s``, enforced by a rate limiter on the
   ``T_ip`` grid: ``v[i] = clip(clip(w[i], v[i-1] +- a_max T_ip), +- v_max)``, ``q[i] = q[i-1] + v[i] T_ip``
   with ``w[i] = (q_f[i] - q_f[i-1]) / T_ip + sign(e) min(|e| / T_ip, sqrt(2 a_max |e|))``,
   ``e = q_f[i-1] - q[i-1]`` (follow the path's velocity, catch up no faster than can be braked).
   With the limits inactive the output is the filtered path.
5. **Noise**: white noise of SD ``servo_noise_rad`` on each reference sample (encoder
   quantisation, servo jitter; seeded).
6. **Servo delay**: the reference reaches the servo ``servo_delay_s`` later.

The servo (MuJoCo position + velocity actuators, :mod:`.model`) gets the reference linearly
interpolated onto the engine's 1 ms grid and its slope as velocity feed-forward.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...._validation import as_float_array
from ....errors import ValidationError
from ....robots.hp6 import HP6
from .parameters import CellParameters

__all__ = ["ControllerReference", "controller_reference", "joint_limits"]

ENGINE_STEP_S = 0.001
"""Step of the engine grid the reference is delivered on [s]."""


@dataclass(frozen=True, eq=False)
class ControllerReference:
    """What the controller sends to the servos.

    Attributes
    ----------
    times : ndarray, shape (n,)
        Engine grid [s], from the plan's start to its end plus the controller's lag.
    q, qdot : ndarray, shape (n, 6)
        Servo reference angles [rad] and velocity feed-forward [rad/s] on that grid.
    ip_times : ndarray, shape (m,)
        The controller's interpolation grid [s] (before the servo delay).
    ip_q, ip_qdot, ip_qddot : ndarray, shape (m, 6)
        The limited reference on that grid before noise: angles, velocities, accelerations
        (what the limits act on).
    v_max, a_max : ndarray, shape (6,)
        The limits used [rad/s, rad/s^2].
    limited_fraction : float
        Fraction of interpolation samples at which a limit was active on some joint.
    """

    times: np.ndarray
    q: np.ndarray
    qdot: np.ndarray
    ip_times: np.ndarray
    ip_q: np.ndarray
    ip_qdot: np.ndarray
    ip_qddot: np.ndarray
    v_max: np.ndarray
    a_max: np.ndarray
    limited_fraction: float


def joint_limits(params: CellParameters, arm: HP6) -> tuple[np.ndarray, np.ndarray]:
    """Velocity and acceleration limits (6,) [rad/s, rad/s^2]: ``v_max = speed_scale v_rated``, ``a_max = v_max / accel_time_s``."""
    v = params.speed_scale * arm.speed_limits
    return v, v / params.accel_time_s


def controller_reference(times: np.ndarray, q: np.ndarray, params: CellParameters, arm: HP6,
                         rng: np.random.Generator | None = None) -> ControllerReference:
    """The servo reference the controller makes from a plan (module docstring).

    Parameters
    ----------
    times : array_like, shape (n,)
        Plan times [s], increasing, starting at the motion's start.
    q : array_like, shape (n, 6)
        Planned DH joint angles [rad].
    params : CellParameters
    arm : HP6
        Supplies the rated joint speeds.
    rng : numpy.random.Generator, optional
        Source of the servo noise (none drawn when ``servo_noise_rad`` is 0 or rng is None).

    Returns
    -------
    ControllerReference
    """
    t = as_float_array(times, "times", ndim=1, min_len=2)
    qq = as_float_array(q, "q", ndim=2, last_dim=6)
    if qq.shape[0] != t.shape[0]:
        raise ValidationError(f"q must have shape ({t.shape[0]}, 6), got {qq.shape}")
    t0, t_end = float(t[0]), float(t[-1])
    T_link, T_ip = params.link_period_s, params.interpolation_period_s
    # 1. the points sent over the link (the last one is the plan's end, so the robot gets there)
    t_link = np.append(np.arange(t0, t_end, T_link), t_end)  # (k,)
    q_link = np.stack([np.interp(t_link, t, qq[:, j]) for j in range(6)], axis=1)  # (k, 6)
    # 2. interpolation on the controller's grid, long enough for the filter and the limiter to settle
    n_s = max(round(params.smoothing_s / T_ip), 1)
    tail = (n_s + 1) * T_ip + 1.0
    ip_t = t0 + T_ip * np.arange(int(np.ceil((t_end - t0 + tail) / T_ip)) + 1)  # (m,)
    q_lin = np.stack([np.interp(ip_t, t_link, q_link[:, j]) for j in range(6)], axis=1)  # (m, 6), held after the end
    # 3. causal moving average (padded with the start pose: the robot stands still before the motion)
    if n_s > 1:
        c = np.cumsum(np.vstack([np.repeat(q_lin[:1], n_s, axis=0), q_lin]), axis=0)  # (m + n_s, 6)
        q_f = (c[n_s:] - c[:-n_s]) / n_s
    else:
        q_f = q_lin
    # 4. rate limiter (velocity and acceleration per joint)
    v_max, a_max = joint_limits(params, arm)
    m = ip_t.shape[0]
    out = np.empty((m, 6))
    vel = np.zeros((m, 6))
    out[0] = q_f[0]
    dv = a_max * T_ip
    limited = 0
    for i in range(1, m):
        # follow the filtered path's velocity, plus a catch-up term no faster than what can be
        # braked within the acceleration limit (sqrt(2 a e)): no overshoot after a limited stretch
        err = q_f[i - 1] - out[i - 1]
        want = (q_f[i] - q_f[i - 1]) / T_ip + np.sign(err) * np.minimum(np.abs(err) / T_ip, np.sqrt(2.0 * a_max * np.abs(err)))
        v = np.clip(np.clip(want, vel[i - 1] - dv, vel[i - 1] + dv), -v_max, v_max)
        if np.any(np.abs(v - want) > 1e-12):
            limited += 1
        vel[i] = v
        out[i] = out[i - 1] + v * T_ip
    acc = np.vstack([np.zeros((1, 6)), np.diff(vel, axis=0) / T_ip])  # (m, 6)
    # 5. servo noise on the samples the servo receives
    noisy = out
    if rng is not None and params.servo_noise_rad > 0:
        noisy = out + rng.normal(0.0, params.servo_noise_rad, out.shape)
    # 6. delay, then onto the engine grid: linear interpolation, its slope as feed-forward
    t_srv = ip_t + params.servo_delay_s
    grid = t0 + ENGINE_STEP_S * np.arange(round((ip_t[-1] - t0) / ENGINE_STEP_S) + 1)  # (n,)
    q_g = np.stack([np.interp(grid, t_srv, noisy[:, j]) for j in range(6)], axis=1)  # (n, 6); start pose held during the delay
    slope = np.diff(noisy, axis=0) / T_ip  # (m - 1, 6): velocity of each interpolation interval
    idx = np.clip(np.searchsorted(t_srv, grid, side="right") - 1, 0, m - 2)
    v_g = np.where((grid >= t_srv[0])[:, None], slope[idx], 0.0)  # (n, 6)
    return ControllerReference(grid, q_g, v_g, ip_t, out, vel, acc, v_max, a_max, limited / max(m - 1, 1))
