"""The throwing cell's landing mat: its printed geometry and the colours of mat and ball.

One definition for everyone who draws or reads the mat: the engine's MJCF
(:func:`dmpmanifold.tasks.throw.engine.mjcf.hp6_mjcf`), the vision module's synthetic renderer and its
MuJoCo test scene. World frame as everywhere (floor at z = 0, x forward, robot base at the
origin).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..._validation import as_float_array, positive_float
from ...errors import ValidationError

__all__ = ["MatLayout", "MAT_BGR", "LINE_BGR", "FIDUCIAL_BGR", "FLOOR_BGR", "BALL_BGR"]

# BGR colours of the cell (uint8 scale), chosen against the detector's colour bands.
MAT_BGR = (70.0, 150.0, 45.0)  # green plastic: G well above the detector's green band
LINE_BGR = (225.0, 230.0, 225.0)  # printed white marks: high R but high G -> not a ball
FIDUCIAL_BGR = (25.0, 25.0, 25.0)  # black squares: low G but low R -> not a ball
FLOOR_BGR = (95.0, 100.0, 100.0)  # grey room floor outside the mat
BALL_BGR = (38.0, 30.0, 235.0)  # red clay ball albedo




@dataclass(frozen=True)
class MatLayout:
    """The printed landing mat: extent, radius arcs, angle rays and fiducial squares.

    Parameters
    ----------
    x_range_m, y_range_m : (float, float)
        Extent of the mat on the floor [m]; default x in [0.3, 2.2], y in [-1.2, 1.2].
    arc_radii_m : tuple of float
        Radii of the printed distance arcs about the robot base [m].
    ray_angles_rad : tuple of float
        Angles of the printed rays from the base [rad] (alpha = atan2(y, x)).
    line_width_m : float
        Width of the printed lines [m].
    fiducials_m : tuple of (float, float), optional
        Centres of the black fiducial squares, the calibration points [m]. Default: one
        0.08 m in from each corner plus a 3 x 3 grid at 1/5, 1/2, 4/5 of the extent (13
        points over the whole mat, so the homography is constrained wherever a ball lands).
    fiducial_size_m : float
        Side of a fiducial square [m].
    """

    x_range_m: tuple[float, float] = (0.3, 2.2)
    y_range_m: tuple[float, float] = (-1.2, 1.2)
    arc_radii_m: tuple[float, ...] = (0.6, 0.8, 1.0, 1.2, 1.4, 1.6, 1.8, 2.0)
    ray_angles_rad: tuple[float, ...] = tuple(math.radians(a) for a in range(-60, 61, 15))
    line_width_m: float = 0.008
    fiducials_m: tuple[tuple[float, float], ...] | None = None
    fiducial_size_m: float = 0.05

    def __post_init__(self) -> None:
        for name in ("x_range_m", "y_range_m"):
            lo, hi = as_float_array(getattr(self, name), name, ndim=1, last_dim=2)
            if not lo < hi:
                raise ValidationError(f"{name} must be (low, high) with low < high, got {(lo, hi)}")
        positive_float(self.line_width_m, "line_width_m")
        positive_float(self.fiducial_size_m, "fiducial_size_m")
        if self.fiducials_m is not None:
            as_float_array(self.fiducials_m, "fiducials_m", ndim=2, last_dim=2)

    @property
    def centre_xy_m(self) -> tuple[float, float]:
        """Centre of the mat [m]."""
        return (0.5 * sum(self.x_range_m), 0.5 * sum(self.y_range_m))

    def fiducial_array_m(self) -> np.ndarray:
        """Fiducial centres as an array, shape (N, 2) [m]."""
        if self.fiducials_m is not None:
            return np.asarray(self.fiducials_m, dtype=np.float64).reshape(-1, 2)
        (x0, x1), (y0, y1) = self.x_range_m, self.y_range_m
        inset = min(0.08, 0.1 * (x1 - x0), 0.1 * (y1 - y0))
        corners = [(x, y) for x in (x0 + inset, x1 - inset) for y in (y0 + inset, y1 - inset)]
        inner = [(x0 + fx * (x1 - x0), y0 + fy * (y1 - y0)) for fx in (0.2, 0.5, 0.8) for fy in (0.2, 0.5, 0.8)]
        return np.asarray(corners + inner, dtype=np.float64)

    def colour_at(self, xy_m: np.ndarray, footprint_m: np.ndarray) -> np.ndarray:
        """Anti-aliased BGR colour (float, 0-255) of floor points.

        Parameters
        ----------
        xy_m : ndarray, shape (..., 2)
            Floor points [m].
        footprint_m : ndarray, shape (...)
            Size of one pixel on the floor at each point [m]; sets the edge softness.
        """
        x, y = xy_m[..., 0], xy_m[..., 1]
        w = np.maximum(footprint_m, 1e-6)

        def cover(signed_dist: np.ndarray) -> np.ndarray:
            # area fraction of a pixel lying on the inside (signed_dist < 0) of an edge
            return np.clip(0.5 - signed_dist / w, 0.0, 1.0)

        (x0, x1), (y0, y1) = self.x_range_m, self.y_range_m
        # signed distance to the mat rectangle (negative inside); exact enough near edges
        d_mat = np.maximum(np.maximum(x0 - x, x - x1), np.maximum(y0 - y, y - y1))
        inside = cover(d_mat)[..., None]
        half = 0.5 * self.line_width_m
        line = np.zeros_like(x)
        rho = np.hypot(x, y)
        for r in self.arc_radii_m:
            line = np.maximum(line, cover(np.abs(rho - r) - half))
        for a in self.ray_angles_rad:
            ca, sa = math.cos(a), math.sin(a)
            along = x * ca + y * sa
            across = np.abs(-x * sa + y * ca)
            # rays start a little in front of the base and end at the mat edge (clipped below)
            line = np.maximum(line, cover(across - half) * cover(0.4 - along))
        fid = np.zeros_like(x)
        s = 0.5 * self.fiducial_size_m
        for fx, fy in self.fiducial_array_m():
            d = np.maximum(np.abs(x - fx), np.abs(y - fy)) - s
            fid = np.maximum(fid, cover(d))
        line = line * (1.0 - fid)
        mat = (
            (1.0 - line - fid)[..., None] * np.asarray(MAT_BGR)
            + line[..., None] * np.asarray(LINE_BGR)
            + fid[..., None] * np.asarray(FIDUCIAL_BGR)
        )
        return inside * mat + (1.0 - inside) * np.asarray(FLOOR_BGR)
