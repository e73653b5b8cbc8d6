"""The throw's tool orientation law: the ball holder faces out along the azimuth, tilting up with height.

The HP6 model (:mod:`dmpmanifold.robots.hp6`) has no orientation of its own; the throw passes
this law (:data:`HOLDER_ORIENTATION`) to its IK and checks.

The law
-------
The approach (tool ``z``, the cup's opening) lies in the vertical plane through the S axis and
the ball (pointing radially outward along the point's azimuth), elevated above the horizontal
by an angle that grows linearly with the ball's height: ``e(h) = e_ref + slope (h - h_ref)``
(defaults: 0 deg at 0.5 m, 100 deg/m, so horizontal at 0.5 m, 40 deg up at 0.9 m, 90 deg =
facing straight up at 1.4 m; clipped to [-90, 90] deg). The cup's roll about its axis is fixed
so that joints R and T stay at 0 (the wrist only bends, in the arm's plane).

Why it tilts
------------
A fixed elevation does not work: with R = T = 0 the wrist bend is
``q5 = e - (forearm pitch)``, and over the meta box alone the elbow-up forearm pitch spans
about 160 deg (from ~-105 deg at low, close endpoints to ~+40 deg at high ones), while the
usable band of q5 between the wrist singularity (q5 = 0, axes R and T aligned) and the B stop
(|q5| = 135 deg) is ~120 deg wide. Horizontal (e = 0) crosses the singularity in the box;
any fixed e that avoids it comes within ~1 deg of the B stop or beyond it (e = 30 deg: B margin
1 deg, ``|sin q5|`` down to 0.12; e = 45 deg: beyond the stop; test_fixed_orientations_fail_the_box).
Tilting the cup up with height makes it follow the forearm: over the box q5 stays in
[50, 83] deg (``|sin q5| >= 0.77``, B at least 52 deg from its stop), and in the start region
(radius 0.4-0.5 m, height 0.1-0.8 m) ``|sin q5| >= 0.36``. It also needs the least joint
speed of the laws we compared (fixed 0/30 deg, slopes 60-100 deg/m), and it matches a throw:
low in the swing the cup faces forward, high up it faces up and out as the ball is lifted.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ..._validation import as_float_array
from ...errors import ValidationError
from ...robots.hp6 import HP6, DEFAULT_HP6, mastering_flange_rotation, rot_y, rot_z
from .constants import MAX_TASK_MAGNITUDE

__all__ = ["HolderOrientation", "HOLDER_ORIENTATION", "approach_elevation", "throw_orientation"]


@dataclass(frozen=True)
class HolderOrientation:
    """The throw's holder orientation law (module docstring); an HP6 ``OrientationLaw``.

    Attributes
    ----------
    elevation_ref_deg, elevation_ref_height, elevation_slope_deg_per_m : float
        ``e(h) = e_ref + slope * (h - h_ref)`` of the approach axis above the horizontal
        [deg, m, deg/m].
    """

    elevation_ref_deg: float = 0.0
    elevation_ref_height: float = 0.5
    elevation_slope_deg_per_m: float = 100.0

    def __post_init__(self) -> None:
        for name in ("elevation_ref_deg", "elevation_ref_height", "elevation_slope_deg_per_m"):
            if not np.isfinite(getattr(self, name)):
                raise ValidationError(f"{name} must be finite, got {getattr(self, name)!r}")

    def elevation(self, height: Any) -> np.ndarray:
        """Elevation of the approach above the horizontal for ball heights [m] -> [rad], clipped to +-pi/2."""
        h = as_float_array(height, "height", max_abs=MAX_TASK_MAGNITUDE)
        e = np.radians(self.elevation_ref_deg + self.elevation_slope_deg_per_m * (h - self.elevation_ref_height))
        return np.clip(e, -np.pi / 2, np.pi / 2)

    def __call__(self, positions: Any, arm: HP6 | None = None) -> np.ndarray:
        """Tool orientations (..., 3, 3) for ball positions (..., 3) [m] on ``arm``.

        A point on the S axis gets azimuth 0.
        """
        arm = DEFAULT_HP6 if arm is None else arm
        p = as_float_array(positions, "position", last_dim=3, max_abs=MAX_TASK_MAGNITUDE)
        beta = np.arctan2(p[..., 1], p[..., 0])  # (...,)
        e = self.elevation(p[..., 2])
        # Flange orientation at the mastering pose (facing down); pitching it about the world y
        # axis by -(e + pi/2) turns the approach from straight down to elevation e in the x-z
        # plane, exactly what joints L, U, B do with R = T = 0; the yaw then is joint S.
        r_master = mastering_flange_rotation(arm)  # (3, 3)
        return rot_z(beta) @ rot_y(-(e + np.pi / 2)) @ r_master  # (..., 3, 3)


HOLDER_ORIENTATION = HolderOrientation()
"""The law every throw uses (the one the arm was checked over the meta box with)."""


def approach_elevation(height: Any, *, holder: HolderOrientation = HOLDER_ORIENTATION) -> np.ndarray:
    """Elevation of the throwing approach axis above the horizontal for a ball height [rad].

    Parameters
    ----------
    height : array_like, shape (...)
        Ball-centre height above the floor [m].
    holder : HolderOrientation
        The law's constants.

    Returns
    -------
    numpy.ndarray, shape (...)
        ``clip(e_ref + slope (h - h_ref), -pi/2, pi/2)``.
    """
    return _holder(holder).elevation(height)


def throw_orientation(position: Any, *, arm: HP6 | None = None,
                      holder: HolderOrientation = HOLDER_ORIENTATION) -> np.ndarray:
    """Tool orientation for throwing from a ball position: cup facing out and up.

    The approach (tool z) points radially outward along the azimuth of the point, elevated by
    :func:`approach_elevation` of its height; the roll about it is the one that keeps joints R
    and T at zero.

    Parameters
    ----------
    position : array_like, shape (..., 3)
        Ball-centre positions in the world frame [m].
    arm : HP6, optional
        Robot model (default :data:`~dmpmanifold.robots.hp6.DEFAULT_HP6`).
    holder : HolderOrientation
        The law's constants.

    Returns
    -------
    numpy.ndarray, shape (..., 3, 3)
        Rotation matrices (tool frame in the world frame). A point on the S axis gets
        azimuth 0.
    """
    if arm is not None and not isinstance(arm, HP6):
        raise ValidationError(f"arm must be an HP6 instance, got {type(arm).__name__}")
    return _holder(holder)(position, arm)


def _holder(holder: Any) -> HolderOrientation:
    if not isinstance(holder, HolderOrientation):
        raise ValidationError(f"holder must be a HolderOrientation, got {type(holder).__name__}")
    return holder
