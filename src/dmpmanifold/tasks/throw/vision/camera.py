"""The camera model of the overhead camera: an ideal pinhole, and its MuJoCo equivalent.

:class:`PinholeCamera` (intrinsics, pose, projection, floor homography) and the overhead
camera's default set-up (``OVERHEAD_*``: 3 m above the mat centre, 40 deg vertical field of
view, 800 x 600 pixels), shared by the engine's MJCF camera and the vision module's synthetic
images; :func:`camera_from_mujoco` turns a MuJoCo camera into a :class:`PinholeCamera`.
Imports numpy and, only when a MuJoCo helper runs, MuJoCo.

Conventions: world floor at z = 0, z up, x forward (away from the robot), robot base at the
origin. Camera frame as in OpenCV: x right, y down, z forward (optical axis). Pixel
coordinates ``(u, v)``: u to the right, v down, the centre of pixel ``[row, col]`` is at
``(u, v) = (col, row)`` -- the same convention as ``cv2.moments``.
"""

from __future__ import annotations

import ctypes.util
import math
import os
import sys
from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np

from ...._validation import as_float_array, positive_float, positive_int
from ....errors import DmpManifoldError, ValidationError

__all__ = [
    "OVERHEAD_HEIGHT_M",
    "OVERHEAD_FOVY_DEG",
    "OVERHEAD_SIZE_PX",
    "PinholeCamera",
    "RenderingUnavailableError",
    "camera_from_mujoco",
    "check_render_size",
]

OVERHEAD_HEIGHT_M: float = 3.0
"""Height of the overhead camera above the floor [m] (straight above the mat centre)."""

OVERHEAD_FOVY_DEG: float = 40.0
"""Its vertical field of view [deg]."""

OVERHEAD_SIZE_PX: tuple[int, int] = (800, 600)
"""Its image size, (width, height) [px]."""


MAX_RENDER_SIDE_PX: int = 16384
"""Largest side of a rendered image [px]: the engine's and the test scene's MJCF set the model's
off-screen buffer (``<global offwidth offheight>``) to the image size (at least 1280 x 960), so
the limit is OpenGL's ``GL_MAX_RENDERBUFFER_SIZE``, 16384 on Mesa's EGL and OSMesa (here: a
16384 x 20 render worked, 16385 x 20 failed with "Offscreen framebuffer is not complete")."""

MIN_RENDER_SIDE_PX: int = 16
"""Smallest side of a rendered image [px]: below it the 52 mm ball seen from 3 m is a fraction
of a pixel (about 0.4 px on a 16 px high image) and the mat's fiducials merge."""

MAX_ASPECT_RATIO: float = 8.0
"""Widest (and tallest) image, width:height (height:width) [-]. MuJoCo's field of view is the
vertical one, so a wide image widens the view: the overhead camera's 40 deg span 142 deg across
at 8:1, beyond what a pinhole lens without distortion images; real sensors are 1:1 to ~4:1."""


def check_render_size(width_px: Any, height_px: Any, name: str = "image_size_px") -> tuple[int, int]:
    """``(width_px, height_px)`` as ints, if MuJoCo can render and the pipeline read such an image.

    Parameters
    ----------
    width_px, height_px : int
        Image size [px], integers >= 1.
    name : str
        What the message calls the size.

    Returns
    -------
    (int, int)

    Raises
    ------
    ValidationError
        Not integers >= 1 (named ``name[0]``, ``name[1]``), a side outside
        :data:`MIN_RENDER_SIDE_PX` .. :data:`MAX_RENDER_SIDE_PX` or an aspect ratio beyond
        :data:`MAX_ASPECT_RATIO`: refused here, before a model is compiled or a renderer made
        (a 20000 x 20 image failed in MuJoCo's renderer and was blamed on the OpenGL backend).
    """
    w, h = positive_int(width_px, f"{name}[0]"), positive_int(height_px, f"{name}[1]")
    size = f"{name} = ({w}, {h}) px"
    for side, v in (("width", w), ("height", h)):
        if v > MAX_RENDER_SIDE_PX:
            raise ValidationError(f"{size}: the {side} {v} px is above {MAX_RENDER_SIDE_PX} px, the largest off-screen "
                                  "framebuffer side OpenGL gives MuJoCo (GL_MAX_RENDERBUFFER_SIZE on Mesa's EGL/OSMesa; "
                                  "the model's offwidth/offheight follow the image size)")
        if v < MIN_RENDER_SIDE_PX:
            raise ValidationError(f"{size}: the {side} {v} px is below {MIN_RENDER_SIDE_PX} px, too small to find "
                                  "the ball or the mat's fiducials in")
    ratio = max(w / h, h / w)
    if ratio > MAX_ASPECT_RATIO:
        raise ValidationError(f"{size}: the aspect ratio {ratio:.4g}:1 is beyond {MAX_ASPECT_RATIO:g}:1 (MuJoCo's "
                              "field of view is the vertical one: a 40 deg camera spans 142 deg across at 8:1)")
    return w, h


class RenderingUnavailableError(DmpManifoldError, RuntimeError):
    """MuJoCo or an off-screen OpenGL context (EGL / OSMesa) is not available here."""


@dataclass(frozen=True, eq=False)
class PinholeCamera:
    """An ideal (distortion-free) pinhole camera.

    Parameters
    ----------
    width_px, height_px : int
        Image size.
    camera_matrix : ndarray, shape (3, 3)
        Intrinsics ``K = [[fx, 0, cx], [0, fy, cy], [0, 0, 1]]`` in pixels.
    rotation : ndarray, shape (3, 3)
        World-to-camera rotation (rows are the camera's x-right, y-down, z-forward axes
        written in world coordinates).
    position_m : ndarray, shape (3,)
        Camera centre in world coordinates [m].
    """

    width_px: int
    height_px: int
    camera_matrix: np.ndarray
    rotation: np.ndarray
    position_m: np.ndarray

    def __post_init__(self) -> None:
        positive_int(self.width_px, "width_px")
        positive_int(self.height_px, "height_px")
        K = as_float_array(self.camera_matrix, "camera_matrix", ndim=2)
        R = as_float_array(self.rotation, "rotation", ndim=2)
        c = as_float_array(self.position_m, "position_m", ndim=1, last_dim=3)
        if K.shape != (3, 3) or R.shape != (3, 3):
            raise ValidationError("camera_matrix and rotation must be 3x3")
        if not np.allclose(R @ R.T, np.eye(3), atol=1e-6) or np.linalg.det(R) < 0:
            raise ValidationError("rotation must be a proper rotation matrix")
        object.__setattr__(self, "camera_matrix", K)
        object.__setattr__(self, "rotation", R)
        object.__setattr__(self, "position_m", c)

    # -- constructors ---------------------------------------------------------------------------
    @classmethod
    def look_at(
        cls,
        position_m: Sequence[float],
        target_m: Sequence[float],
        *,
        fovy_rad: float,
        width_px: int = 800,
        height_px: int = 600,
        up_hint: Sequence[float] = (1.0, 0.0, 0.0),
    ) -> "PinholeCamera":
        """A camera at ``position_m`` aimed at ``target_m``, square pixels, centred principal point.

        ``up_hint`` is the world direction that should point up in the image (default +x, so
        the far end of the mat is at the top of the image, the robot at the bottom).
        """
        c = as_float_array(position_m, "position_m", ndim=1, last_dim=3)
        t = as_float_array(target_m, "target_m", ndim=1, last_dim=3)
        up = as_float_array(up_hint, "up_hint", ndim=1, last_dim=3)
        fovy = positive_float(fovy_rad, "fovy_rad")
        if fovy >= math.pi:
            raise ValidationError(f"fovy_rad must be < pi, got {fovy}")
        z = t - c
        if np.linalg.norm(z) == 0:
            raise ValidationError("target_m must differ from position_m")
        z = z / np.linalg.norm(z)
        x = np.cross(z, up)
        if np.linalg.norm(x) < 1e-9:
            raise ValidationError("up_hint must not be parallel to the viewing direction")
        x = x / np.linalg.norm(x)
        y = np.cross(z, x)
        rotation = np.stack([x, y, z])  # rows: camera axes in world coordinates
        w, h = positive_int(width_px, "width_px"), positive_int(height_px, "height_px")
        f = 0.5 * h / math.tan(0.5 * fovy)  # fovy is the vertical field of view
        # principal point on the optical axis: between the two middle pixel centres
        K = np.array([[f, 0.0, 0.5 * (w - 1)], [0.0, f, 0.5 * (h - 1)], [0.0, 0.0, 1.0]])
        return cls(w, h, K, rotation, c)

    @classmethod
    def overhead(
        cls,
        height_m: float = OVERHEAD_HEIGHT_M,
        target_xy_m: Sequence[float] = (1.25, 0.0),
        *,
        fovy_rad: float = math.radians(OVERHEAD_FOVY_DEG),
        width_px: int = OVERHEAD_SIZE_PX[0],
        height_px: int = OVERHEAD_SIZE_PX[1],
    ) -> "PinholeCamera":
        """A camera ``height_m`` above ``target_xy_m`` looking straight down, +x up in the image."""
        hz = positive_float(height_m, "height_m")
        txy = as_float_array(target_xy_m, "target_xy_m", ndim=1, last_dim=2)
        return cls.look_at(
            (txy[0], txy[1], hz), (txy[0], txy[1], 0.0),
            fovy_rad=fovy_rad, width_px=width_px, height_px=height_px,
        )

    # -- geometry -------------------------------------------------------------------------------
    @property
    def focal_px(self) -> float:
        """Mean focal length in pixels."""
        return 0.5 * float(self.camera_matrix[0, 0] + self.camera_matrix[1, 1])

    def project(self, points_m: np.ndarray) -> np.ndarray:
        """Pixel coordinates of world points.

        Parameters
        ----------
        points_m : array_like, shape (N, 3) or (3,)

        Returns
        -------
        ndarray, shape (N, 2) or (2,)
            ``(u, v)``; points behind the camera give NaN.
        """
        p = as_float_array(points_m, "points_m", ndim=(1, 2), last_dim=3)
        pc = (p.reshape(-1, 3) - self.position_m) @ self.rotation.T  # (N, 3) camera frame
        with np.errstate(divide="ignore", invalid="ignore"):
            uvw = pc @ self.camera_matrix.T
            uv = uvw[:, :2] / uvw[:, 2:3]
        uv[pc[:, 2] <= 0] = np.nan
        return uv.reshape(p.shape[:-1] + (2,))

    def floor_homography(self) -> np.ndarray:
        """The 3x3 homography taking floor points ``(x, y, 1)`` (z = 0) to pixels ``(u, v, 1)``."""
        t = -self.rotation @ self.position_m  # (3,) world origin in the camera frame
        M = np.column_stack([self.rotation[:, 0], self.rotation[:, 1], t])
        G = self.camera_matrix @ M
        return G / G[2, 2]

    def pixel_rays(self, uv: np.ndarray) -> np.ndarray:
        """Unit world directions of the rays through pixels ``uv`` (shape (..., 2) -> (..., 3))."""
        uv = np.asarray(uv, dtype=np.float64)
        flat = uv.reshape(-1, 2)
        homog = np.column_stack([flat, np.ones(len(flat))])  # (N, 3)
        d_cam = np.linalg.solve(self.camera_matrix, homog.T).T  # (N, 3)
        d = d_cam @ self.rotation  # camera -> world (R^T applied row-wise)
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        return d.reshape(uv.shape[:-1] + (3,))


# ----------------------------------------------------------------------------------------------
# MuJoCo
# ----------------------------------------------------------------------------------------------


_MUJOCO_GL_AT_IMPORT: str | None = None


def _import_mujoco() -> Any:
    """Import MuJoCo with a head-less OpenGL backend.

    MuJoCo picks its OpenGL backend once, when first imported, from ``MUJOCO_GL``. If the
    variable is unset we choose EGL when libEGL is present, else OSMesa when libOSMesa is.
    A user's own ``MUJOCO_GL`` is never overridden.
    """
    global _MUJOCO_GL_AT_IMPORT
    if "mujoco" not in sys.modules and not os.environ.get("MUJOCO_GL"):
        if ctypes.util.find_library("EGL"):
            os.environ["MUJOCO_GL"] = "egl"
        elif ctypes.util.find_library("OSMesa"):
            os.environ["MUJOCO_GL"] = "osmesa"
        else:
            os.environ["MUJOCO_GL"] = "egl"  # fails below with MuJoCo's own explanation
    if _MUJOCO_GL_AT_IMPORT is None:
        # the backend in force is the one set when mujoco was first imported (maybe by others)
        _MUJOCO_GL_AT_IMPORT = os.environ.get("MUJOCO_GL", "").lower().strip() if "mujoco" not in sys.modules else ""
    try:
        import mujoco
    except Exception as exc:  # ImportError, or RuntimeError for a bad MUJOCO_GL
        raise RenderingUnavailableError(f"cannot import mujoco: {exc}") from exc
    return mujoco


def camera_from_mujoco(model: Any, data: Any, camera_name: str, width_px: int, height_px: int) -> PinholeCamera:
    """The :class:`PinholeCamera` equivalent to a MuJoCo camera rendered at ``width_px x height_px``.

    Uses the camera's pose after ``mj_forward`` (``data.cam_xpos``, ``data.cam_xmat``) and its
    vertical field of view ``fovy`` (MuJoCo renders square pixels with the principal point at
    the image centre). Cameras defined by ``sensorsize``/``focal`` are not supported.
    """
    mujoco = _import_mujoco()
    cid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, camera_name)
    if cid < 0:
        raise ValidationError(f"the model has no camera named {camera_name!r}")
    sensorsize = getattr(model, "cam_sensorsize", None)
    if sensorsize is not None and np.any(np.asarray(sensorsize[cid]) > 0):
        raise ValidationError(f"camera {camera_name!r} uses sensorsize/focal; only fovy cameras are supported")
    fovy = math.radians(float(model.cam_fovy[cid]))
    xmat = np.asarray(data.cam_xmat[cid], dtype=np.float64).reshape(3, 3)  # columns: cam x, y(up), z(back)
    # MuJoCo camera: x right, y up, looks along -z; OpenCV: x right, y down, z forward
    rotation = (xmat @ np.diag([1.0, -1.0, -1.0])).T
    w, h = positive_int(width_px, "width_px"), positive_int(height_px, "height_px")
    f = 0.5 * h / math.tan(0.5 * fovy)
    K = np.array([[f, 0.0, 0.5 * (w - 1)], [0.0, f, 0.5 * (h - 1)], [0.0, 0.0, 1.0]])
    return PinholeCamera(w, h, K, rotation, np.asarray(data.cam_xpos[cid], dtype=np.float64).copy())
