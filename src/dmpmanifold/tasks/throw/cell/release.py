"""Release by contact: the cup's orientation decides when the ball leaves.

The ball sits on a ring (a shallow cup) whose contact normals make the angle ``theta`` (the
rim angle) with the cup's axis ``m``. A ring can push on the ball only along directions within
that cone (pivoting over the ring needs no sliding, so friction does not widen it). Carrying
the ball along its path needs the specific force ``f = a + g e_z`` (``a`` the ball's
acceleration, ``g`` gravity), so in the quasi-static picture the ball stays while
``angle(f, m) < theta`` and rolls out over the rim once the angle exceeds it.

Along the throw the planned holder's acceleration is small (|a| <= 0.35 g around the peak
speed, measured on the plan), so ``f`` stays within ~20 deg of the vertical; what turns the cup
out from under the ball is the wrist pitching up as the ball rises (the holder law of
:mod:`dmpmanifold.tasks.throw.holder`, ~3 rad/s around the release). The cup's axis is tilted
from the tool axis about the wrist's pitch axis by the mounting tilt ``phi``; the paper set its
holder so that the ball leaves "when the robot is moving at its maximal velocity, before it
starts decelerating" (Section 4.1). :func:`mount_tilt_for` does that on the typical throw's
*plan*: ``phi`` puts ``angle(f, m)`` exactly at ``theta`` at the planned peak-speed instant.
In the simulated cell the ball then leaves when contact says so (the cell's arm lags its plan,
the ball has to roll over the rim, throws to other endpoints tilt the cup at other rates), and
the result reports it. A larger tilt turns the cup earlier: the ball leaves earlier.
"""

from __future__ import annotations

import math

import numpy as np

from ...._validation import as_float_array, real_float_fast
from ....errors import ValidationError
from ....robots.hp6 import DEFAULT_HP6, HP6
from ..constants import GRAVITY_MPS2
from ..holder import HOLDER_ORIENTATION
from ..throw import ThrowingTask

__all__ = ["cup_axis_tool", "mount_tilt_for", "pitch_axis_tool", "quasi_static_release_time", "rotate"]


def rotate(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rotation matrix (3, 3) about a unit ``axis`` by ``angle`` [rad] (Rodrigues)."""
    a = as_float_array(axis, "axis", ndim=1, last_dim=3, allow_nonfinite=True)
    angle = real_float_fast(angle, "angle")
    norm = np.linalg.norm(a)
    if not 0.0 < norm < math.inf:  # also NaN
        raise ValidationError(f"axis must be a finite nonzero 3-vector, got {a.tolist()}")
    a = a / norm
    k = np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])
    return np.eye(3) + math.sin(angle) * k + (1.0 - math.cos(angle)) * (k @ k)


def pitch_axis_tool(arm: HP6 = DEFAULT_HP6) -> np.ndarray:
    """The wrist's pitch axis in the tool frame (3,), oriented so a positive turn pitches the cup up.

    Joints R and T stay at 0 under the holder law, so this axis is the same in every pose; it
    is found from the law's rotation between two heights.
    """
    r_lo, r_hi = HOLDER_ORIENTATION(np.array([[0.6, 0.0, 0.4], [0.6, 0.0, 0.6]]), arm)  # (2, 3, 3)
    rel = r_lo.T @ r_hi  # tool-frame rotation from the lower to the higher pose (cup pitches up)
    axis = np.array([rel[2, 1] - rel[1, 2], rel[0, 2] - rel[2, 0], rel[1, 0] - rel[0, 1]])
    return axis / np.linalg.norm(axis)


def cup_axis_tool(mount_tilt_rad: float, arm: HP6 = DEFAULT_HP6) -> np.ndarray:
    """The cup's axis ``m`` in the tool frame (3,): the tool ``z`` turned by the tilt about the pitch axis."""
    mount_tilt_rad = real_float_fast(mount_tilt_rad, "mount_tilt_rad")
    return rotate(pitch_axis_tool(arm), mount_tilt_rad) @ np.array([0.0, 0.0, 1.0])


def _specific_force_tool(position: np.ndarray, acceleration: np.ndarray, arm: HP6) -> np.ndarray:
    """``R_tool^T (a + g e_z)`` (n, 3): the force per unit mass the cup must exert, in the tool frame."""
    rot = HOLDER_ORIENTATION(position, arm)  # (n, 3, 3)
    f = acceleration + np.array([0.0, 0.0, GRAVITY_MPS2])  # (n, 3)
    return np.einsum("nji,nj->ni", rot, f)


def mount_tilt_for(task: ThrowingTask, rim_angle_rad: float, arm: HP6 = DEFAULT_HP6) -> float:
    """The mounting tilt [rad] at which the typical throw's plan reaches the rim angle at its peak speed.

    With ``psi(t)`` the angle of ``f`` about the pitch axis in the tool frame (from the tool
    ``z``), the cup axis at tilt ``phi`` makes the in-plane angle ``phi - psi(t)`` with ``f``;
    the wrist pitching up makes ``psi`` fall, so the angle grows through the swing. The tilt
    is ``phi = psi(t_peak) + theta``, measured on the plan of the box centre's throw (the
    typical goal).
    """
    rim_angle_rad = real_float_fast(rim_angle_rad, "rim_angle_rad")
    box = task.config.box
    R = 0.5 * (box["R_m"][0] + box["R_m"][1])
    beta = math.radians(0.5 * (box["beta_deg"][0] + box["beta_deg"][1]))
    h = 0.5 * (box["h_m"][0] + box["h_m"][1])
    roll = task.motion([R], [beta], [h])
    t_peak = float(task.release([R], [beta], [h]).time_s[0])
    k = int(np.argmin(np.abs(roll.t - t_peak)))
    f = _specific_force_tool(roll.position[0, k : k + 1], roll.acceleration[0, k : k + 1], arm)[0]
    axis = pitch_axis_tool(arm)
    f_plane = f - (f @ axis) * axis
    ez = np.array([0.0, 0.0, 1.0])
    psi = math.atan2(float(np.cross(ez, f_plane) @ axis), float(ez @ f_plane))
    return psi + rim_angle_rad


def _floats(value: object, name: str, ndim: int | None = None) -> np.ndarray:
    """``as_float_array(value, name, ndim=ndim, allow_nonfinite=True)``; a float64 array as it is, at once."""
    if type(value) is np.ndarray and value.dtype == np.float64 and (ndim is None or value.ndim == ndim):
        return value
    return as_float_array(value, name, ndim=ndim, allow_nonfinite=True)


def quasi_static_release_time(times: np.ndarray, position: np.ndarray, acceleration: np.ndarray, mount_tilt_rad: float,
                              rim_angle_rad: float, arm: HP6 = DEFAULT_HP6, after_s: float = 0.5) -> float:
    """First time after ``after_s`` at which ``angle(f, m)`` exceeds the rim angle (NaN if never).

    The prediction of the quasi-static picture for one path (shape (n,) times, (n, 3) ball
    positions and accelerations), to set beside the release the contact simulation finds.
    """
    # strings and bools (also one among numbers) are refused by name (a float64 array costs a
    # type test); NaN is not checked here, as before
    t = _floats(times, "times", ndim=1)
    position = _floats(position, "position")
    acceleration = _floats(acceleration, "acceleration")
    if position.shape != (t.shape[0], 3) or acceleration.shape != (t.shape[0], 3):
        raise ValidationError(f"times ({t.shape[0]},), position and acceleration ({t.shape[0]}, 3) must match, "
                              f"got position {position.shape} and acceleration {acceleration.shape}")
    mount_tilt_rad = real_float_fast(mount_tilt_rad, "mount_tilt_rad")
    rim_angle_rad = real_float_fast(rim_angle_rad, "rim_angle_rad")
    after_s = real_float_fast(after_s, "after_s")
    f = _specific_force_tool(position, acceleration, arm)  # (n, 3)
    m = cup_axis_tool(mount_tilt_rad, arm)
    ang = np.arccos(np.clip(f @ m / np.linalg.norm(f, axis=1), -1.0, 1.0))  # (n,)
    out = np.flatnonzero((t >= after_s) & (ang > rim_angle_rad))
    if out.size == 0:
        return math.nan
    k = int(out[0])
    if k == 0:
        return float(t[0])
    s = (rim_angle_rad - ang[k - 1]) / (ang[k] - ang[k - 1])  # linear crossing between samples
    return float(t[k - 1] + s * (t[k] - t[k - 1]))
