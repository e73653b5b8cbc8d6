"""Synthetic overhead images of the landing mat, for testing the detector without a camera.

Two renderers:

* :func:`render_synthetic` -- pure numpy/OpenCV. A pinhole camera (:class:`PinholeCamera`)
  looks at the green mat (:class:`MatLayout`: printed radius arcs, angle rays and dark
  fiducial squares whose world coordinates are known). The red ball is ray-traced as a real
  sphere of radius 26 mm resting on the floor (anti-aliased by super-sampling, shaded, with a
  specular highlight and a soft shadow), so its image is the true perspective silhouette,
  not a disk pasted at the floor point. Options add sensor noise, optical blur, lighting
  gain/offset/gradient and non-red distractors. Ground truth: the projected sphere centre
  and the floor contact point.
* :func:`render_mujoco_test_scene` / :class:`MujocoTestScene` -- the same mat and ball built
  as a tiny MJCF and rendered off-screen by MuJoCo; :func:`camera_from_mujoco` turns any
  MuJoCo camera into a :class:`PinholeCamera` (intrinsics from ``fovy``), so the ground-truth
  projection is exact. :func:`render_overhead` renders any model's named camera as BGR.

The camera model (:class:`PinholeCamera`, :func:`camera_from_mujoco`, the overhead set-up)
lives in :mod:`.camera` and the mat (:class:`MatLayout`, the colours) in
:mod:`dmpmanifold.tasks.throw.mat`, where the engine takes them from too.

Conventions: world floor at z = 0, z up, x forward (away from the robot), robot base at the
origin. Camera frame as in OpenCV: x right, y down, z forward (optical axis). Pixel
coordinates ``(u, v)``: u to the right, v down, the centre of pixel ``[row, col]`` is at
``(u, v) = (col, row)`` -- the same convention as ``cv2.moments``.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from typing import Any, Sequence

import cv2
import numpy as np

from ...._validation import as_float_array, nonnegative_float, positive_float, positive_int
from ....errors import ValidationError
from ..constants import BALL_RADIUS_M
from ..mat import BALL_BGR, FIDUCIAL_BGR, FLOOR_BGR, LINE_BGR, MAT_BGR, MatLayout
from . import camera as _camera
from .camera import (
    OVERHEAD_FOVY_DEG,
    OVERHEAD_HEIGHT_M,
    OVERHEAD_SIZE_PX,
    PinholeCamera,
    RenderingUnavailableError,
    _import_mujoco,
    camera_from_mujoco,
)

__all__ = [
    "MujocoTestScene",
    "SyntheticFrame",
    "degrade_image",
    "mat_marker_pixels",
    "mujoco_scene_xml",
    "render_mujoco_test_scene",
    "render_overhead",
    "render_synthetic",
]

# Non-red distractor colours (BGR): each fails at least one of the detector's bands.
_DISTRACTOR_BGR = (
    (200.0, 70.0, 20.0),  # blue
    (40.0, 210.0, 230.0),  # yellow: R high, G high
    (240.0, 240.0, 240.0),  # white
    (15.0, 15.0, 15.0),  # black: G low, R low
    (128.0, 128.0, 128.0),  # grey
    (220.0, 215.0, 40.0),  # cyan
    (30.0, 85.0, 20.0),  # dark green
)


def mat_marker_pixels(
    camera: PinholeCamera, mat: MatLayout | None = None, *, margin_px: float = 10.0
) -> tuple[np.ndarray, np.ndarray]:
    """Pixel <-> world correspondences of the mat's fiducials seen by ``camera``.

    Parameters
    ----------
    camera : PinholeCamera
    mat : MatLayout, optional
        Default :class:`MatLayout`.
    margin_px : float
        Fiducials closer than this to the image border are left out.

    Returns
    -------
    pixels_px : ndarray, shape (N, 2)
        ``(u, v)`` of the fiducial centres.
    floor_m : ndarray, shape (N, 2)
        Their floor coordinates ``(x, y)`` [m].
    """
    mat = mat or MatLayout()
    world = mat.fiducial_array_m()  # (N, 2)
    uv = camera.project(np.column_stack([world, np.zeros(len(world))]))
    ok = (
        np.isfinite(uv).all(axis=1)
        & (uv[:, 0] >= margin_px) & (uv[:, 0] <= camera.width_px - 1 - margin_px)
        & (uv[:, 1] >= margin_px) & (uv[:, 1] <= camera.height_px - 1 - margin_px)
    )
    return uv[ok], world[ok]


# ----------------------------------------------------------------------------------------------
# numpy renderer
# ----------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class SyntheticFrame:
    """A rendered image with its ground truth.

    Attributes
    ----------
    image : ndarray, shape (H, W, 3), uint8
        BGR image.
    ball_pixels_px : ndarray, shape (N, 2)
        Projection of each ball's centre ``(u, v)``. For a sphere the centroid of its
        silhouette differs from this by (radius/distance)^2 of the off-axis distance in
        pixels: < 0.03 px for the default camera.
    landing_xy_m : ndarray, shape (N, 2)
        Floor contact point of each ball (= the xy of its centre) [m].
    camera : PinholeCamera
    """

    image: np.ndarray
    ball_pixels_px: np.ndarray
    landing_xy_m: np.ndarray
    camera: PinholeCamera

    @property
    def ball_pixel_px(self) -> np.ndarray:
        """The first ball's projected centre, shape (2,)."""
        return self.ball_pixels_px[0]


_BACKGROUND_CACHE: dict[tuple, tuple[np.ndarray, np.ndarray]] = {}


def _camera_key(camera: PinholeCamera, mat: MatLayout) -> tuple:
    return (
        camera.width_px, camera.height_px, camera.camera_matrix.tobytes(),
        camera.rotation.tobytes(), camera.position_m.tobytes(), repr(mat),
    )


def _background(camera: PinholeCamera, mat: MatLayout) -> tuple[np.ndarray, np.ndarray]:
    """Clean mat image (H, W, 3) float and per-pixel floor points (H, W, 2); cached per camera."""
    key = _camera_key(camera, mat)
    hit = _BACKGROUND_CACHE.get(key)
    if hit is not None:
        return hit
    h, w = camera.height_px, camera.width_px
    vv, uu = np.mgrid[0:h, 0:w].astype(np.float64)
    to_floor = np.linalg.inv(camera.floor_homography())
    pix = np.stack([uu, vv, np.ones_like(uu)], axis=-1)  # (H, W, 3)
    q = pix @ to_floor.T
    with np.errstate(divide="ignore", invalid="ignore"):
        xy = q[..., :2] / q[..., 2:3]  # (H, W, 2)
    # rays that never reach the floor (above the horizon): push them far away
    rays = camera.pixel_rays(pix[..., :2])
    xy[rays[..., 2] >= 0] = 1e6
    # floor size of one pixel, from the local Jacobian of the pixel -> floor map
    dxu = np.gradient(xy[..., 0], axis=1)
    dyu = np.gradient(xy[..., 1], axis=1)
    dxv = np.gradient(xy[..., 0], axis=0)
    dyv = np.gradient(xy[..., 1], axis=0)
    footprint = np.sqrt(np.abs(dxu * dyv - dyu * dxv))
    colour = mat.colour_at(xy, footprint)
    if len(_BACKGROUND_CACHE) > 8:
        _BACKGROUND_CACHE.clear()
    _BACKGROUND_CACHE[key] = (colour, xy)
    return colour, xy


def _shade_ball(
    camera: PinholeCamera,
    image: np.ndarray,
    centre_m: np.ndarray,
    radius_m: float,
    light_dir: np.ndarray,
    supersample: int,
) -> None:
    """Ray-trace one sphere into ``image`` (float BGR, modified in place)."""
    h, w = image.shape[:2]
    uv0 = camera.project(centre_m)
    dist = float(np.linalg.norm(centre_m - camera.position_m))
    r_px = camera.focal_px * radius_m / max(dist - radius_m, 1e-9)
    pad = int(math.ceil(1.3 * r_px + 3))
    u_lo, u_hi = max(int(uv0[0]) - pad, 0), min(int(uv0[0]) + pad + 1, w)
    v_lo, v_hi = max(int(uv0[1]) - pad, 0), min(int(uv0[1]) + pad + 1, h)
    if u_lo >= u_hi or v_lo >= v_hi:
        return
    n = supersample
    offs = (np.arange(n) + 0.5) / n - 0.5  # sub-pixel sample offsets about the pixel centre
    vs = np.arange(v_lo, v_hi)[:, None] + offs[None, :]
    us = np.arange(u_lo, u_hi)[:, None] + offs[None, :]
    V, U = np.meshgrid(vs.ravel(), us.ravel(), indexing="ij")  # (Hs, Ws) samples
    d = camera.pixel_rays(np.stack([U, V], axis=-1))  # (Hs, Ws, 3)
    oc = camera.position_m - centre_m
    b = d @ oc
    disc = b * b - (oc @ oc - radius_m * radius_m)
    hit = disc > 0
    t = -b - np.sqrt(np.where(hit, disc, 0.0))
    p = camera.position_m + t[..., None] * d
    normal = (p - centre_m) / radius_m
    lam = np.clip(normal @ light_dir, 0.0, None)
    half_vec = light_dir - d
    half_vec /= np.linalg.norm(half_vec, axis=-1, keepdims=True)
    spec = np.clip(np.sum(normal * half_vec, axis=-1), 0.0, None) ** 40
    shade = 0.30 + 0.70 * lam  # ambient + Lambert
    colour = shade[..., None] * np.asarray(BALL_BGR) + 90.0 * spec[..., None]
    colour = np.where(hit[..., None], colour, 0.0)
    # box-filter the samples back to pixels: coverage and mean colour
    hs, ws = v_hi - v_lo, u_hi - u_lo
    cov = hit.reshape(hs, n, ws, n).mean(axis=(1, 3))
    col = colour.reshape(hs, n, ws, n, 3).sum(axis=(1, 3)) / (n * n)
    patch = image[v_lo:v_hi, u_lo:u_hi]
    patch[:] = patch * (1.0 - cov[..., None]) + col


def _add_distractors(
    image: np.ndarray, rng: np.random.Generator, count: int, avoid_px: np.ndarray, avoid_r_px: float
) -> None:
    h, w = image.shape[:2]
    placed = 0
    for _ in range(50 * max(count, 1)):
        if placed >= count:
            break
        size = int(rng.integers(6, 30))
        cu, cv_ = float(rng.uniform(size, w - size)), float(rng.uniform(size, h - size))
        if len(avoid_px) and np.min(np.hypot(avoid_px[:, 0] - cu, avoid_px[:, 1] - cv_)) < avoid_r_px + 1.5 * size:
            continue
        colour = _DISTRACTOR_BGR[int(rng.integers(len(_DISTRACTOR_BGR)))]
        centre = (int(round(cu)), int(round(cv_)))
        if rng.random() < 0.5:
            cv2.circle(image, centre, size, colour, thickness=-1, lineType=cv2.LINE_AA)
        else:
            box = ((cu, cv_), (2.0 * size, float(rng.uniform(0.3, 1.0)) * 2 * size), float(rng.uniform(0, 180)))
            pts = cv2.boxPoints(box).astype(np.int32)
            cv2.fillConvexPoly(image, pts, colour, lineType=cv2.LINE_AA)
        placed += 1


def _check_effects(
    noise_sigma: float, blur_px: int, gain: float, offset: float, gradient: float, gradient_angle_rad: float
) -> dict[str, float]:
    noise_sigma = nonnegative_float(noise_sigma, "noise_sigma")
    if isinstance(blur_px, bool) or not isinstance(blur_px, (int, np.integer)) or blur_px < 0:
        raise ValidationError(f"blur_px must be a non-negative integer, got {blur_px!r}")
    if blur_px and blur_px % 2 == 0:
        raise ValidationError(f"blur_px must be odd (an OpenCV Gaussian kernel width), got {blur_px}")
    gain = positive_float(gain, "gain")
    gradient = nonnegative_float(gradient, "gradient")
    if gradient >= 1.0:
        raise ValidationError(f"gradient must be < 1, got {gradient}")
    return dict(
        noise_sigma=noise_sigma, blur_px=int(blur_px), gain=gain, offset=float(offset),
        gradient=gradient, gradient_angle_rad=float(gradient_angle_rad),
    )


def _apply_effects(
    image: np.ndarray, rng: np.random.Generator, *, noise_sigma: float, blur_px: int, gain: float,
    offset: float, gradient: float, gradient_angle_rad: float,
) -> np.ndarray:
    """Lighting, then optics (blur), then sensor noise and 8-bit quantisation: float -> uint8."""
    image = image.astype(np.float64, copy=True)
    if gain != 1.0 or gradient or offset:
        h, w = image.shape[:2]
        vv, uu = np.mgrid[0:h, 0:w].astype(np.float64)
        s = (uu - 0.5 * (w - 1)) * math.cos(gradient_angle_rad) + (vv - 0.5 * (h - 1)) * math.sin(gradient_angle_rad)
        s /= max(np.abs(s).max(), 1e-9)  # -1 .. 1 across the image
        image = image * (gain * (1.0 + gradient * s))[..., None] + offset
    if blur_px:
        image = cv2.GaussianBlur(image, (blur_px, blur_px), 0)
    if noise_sigma:
        image = image + rng.normal(0.0, noise_sigma, size=image.shape)
    return np.clip(np.rint(image), 0, 255).astype(np.uint8)


def degrade_image(
    image_bgr: np.ndarray,
    *,
    noise_sigma: float = 0.0,
    blur_px: int = 0,
    gain: float = 1.0,
    offset: float = 0.0,
    gradient: float = 0.0,
    gradient_angle_rad: float = 0.0,
    seed: int = 0,
) -> np.ndarray:
    """Apply the lighting/blur/noise options of :func:`render_synthetic` to any BGR uint8 image
    (e.g. a MuJoCo frame). Returns a new uint8 image of the same shape."""
    img = np.asarray(image_bgr)
    if img.ndim != 3 or img.shape[2] != 3:
        raise ValidationError(f"image_bgr must have shape (H, W, 3), got {img.shape}")
    effects = _check_effects(noise_sigma, blur_px, gain, offset, gradient, gradient_angle_rad)
    return _apply_effects(img, np.random.default_rng(seed), **effects)


def render_synthetic(
    ball_xy_m: Sequence[float] | np.ndarray | None,
    camera: PinholeCamera | None = None,
    mat: MatLayout | None = None,
    *,
    ball_radius_m: float = BALL_RADIUS_M,
    light_dir: Sequence[float] = (0.25, -0.15, 1.0),
    shadow: bool = True,
    noise_sigma: float = 0.0,
    blur_px: int = 0,
    gain: float = 1.0,
    offset: float = 0.0,
    gradient: float = 0.0,
    gradient_angle_rad: float = 0.0,
    distractors: int = 0,
    supersample: int = 5,
    seed: int = 0,
) -> SyntheticFrame:
    """Render an overhead image of the mat with zero, one or several balls resting on it.

    Parameters
    ----------
    ball_xy_m : array_like, shape (2,) or (N, 2), or None
        Floor contact points of the balls [m]; ``None`` or shape (0, 2) renders no ball.
    camera : PinholeCamera, optional
        Default :meth:`PinholeCamera.overhead` (3 m above the mat centre, 800 x 600, fovy 40 deg).
    mat : MatLayout, optional
    ball_radius_m : float
        Sphere radius [m]; the ball's centre is this high above the floor.
    light_dir : (3,) float
        Direction towards the (distant) light, world frame; sets shading, highlight and shadow.
    shadow : bool
        Draw the ball's soft shadow on the mat.
    noise_sigma : float
        Standard deviation of additive Gaussian sensor noise (0-255 scale).
    blur_px : int
        Gaussian optical blur kernel width in pixels (odd; 0 = none), OpenCV's sigma for that
        width (5 px -> sigma 1.1 px).
    gain, offset : float
        Global illumination change: ``I -> gain * I + offset``.
    gradient : float
        Illumination ramp: the gain varies linearly from ``gain * (1 - gradient)`` to
        ``gain * (1 + gradient)`` across the image along ``gradient_angle_rad``.
    distractors : int
        Number of non-red objects (discs, boxes) dropped on the mat away from the balls.
    supersample : int
        Ray samples per pixel side for the ball's anti-aliasing.
    seed : int
        Seed of the noise and distractor draws.

    Returns
    -------
    SyntheticFrame
    """
    camera = camera or PinholeCamera.overhead()
    mat = mat or MatLayout()
    rb = positive_float(ball_radius_m, "ball_radius_m")
    if ball_xy_m is None:
        balls = np.zeros((0, 2))
    else:
        balls = as_float_array(ball_xy_m, "ball_xy_m", ndim=(1, 2))
        balls = balls.reshape(-1, 2) if balls.size else np.zeros((0, 2))
    L = as_float_array(light_dir, "light_dir", ndim=1, last_dim=3)
    if L[2] <= 0:
        raise ValidationError("light_dir must point upwards (z > 0)")
    L = L / np.linalg.norm(L)
    effects = _check_effects(noise_sigma, blur_px, gain, offset, gradient, gradient_angle_rad)
    supersample = positive_int(supersample, "supersample")
    distractors = positive_int(distractors, "distractors", minimum=0)
    rng = np.random.default_rng(seed)

    background, floor_xy = _background(camera, mat)
    image = background.copy()  # (H, W, 3) float BGR
    centres = np.column_stack([balls, np.full(len(balls), rb)])  # (N, 3)
    if shadow and len(balls):
        # shadow of each sphere cast along -L onto z = 0: a soft disk of the ball's radius
        dark = np.zeros(image.shape[:2])
        for c in centres:
            s_xy = c[:2] - L[:2] * (c[2] / L[2])
            d = np.hypot(floor_xy[..., 0] - s_xy[0], floor_xy[..., 1] - s_xy[1])
            dark = np.maximum(dark, np.clip((1.1 * rb - d) / (0.6 * rb), 0.0, 1.0))
        image *= (1.0 - 0.45 * dark)[..., None]
    if distractors:
        ball_px = camera.project(centres) if len(balls) else np.zeros((0, 2))
        r_px = camera.focal_px * rb / max(camera.position_m[2], 1e-9)
        _add_distractors(image, rng, int(distractors), ball_px, r_px + 4)
    # farther balls first so nearer ones occlude them
    order = np.argsort(-np.linalg.norm(centres - camera.position_m, axis=1)) if len(balls) else []
    for i in order:
        _shade_ball(camera, image, centres[i], rb, L, supersample)

    out = _apply_effects(image, rng, **effects)
    truth_px = camera.project(centres) if len(balls) else np.zeros((0, 2))
    return SyntheticFrame(out, truth_px, balls.copy(), camera)


# ----------------------------------------------------------------------------------------------
# MuJoCo
# ----------------------------------------------------------------------------------------------


def _make_renderer(mujoco: Any, model: Any, width: int, height: int) -> Any:
    try:
        return mujoco.Renderer(model, height=height, width=width)
    except Exception as exc:
        backend = os.environ.get("MUJOCO_GL", "")
        hint = ""
        if _camera._MUJOCO_GL_AT_IMPORT in ("", "glfw"):
            hint = (
                " (mujoco was imported with no head-less backend: set MUJOCO_GL=egl or osmesa in the "
                "environment, or before anything first imports mujoco)"
            )
        raise RenderingUnavailableError(
            f"MuJoCo off-screen rendering failed with MUJOCO_GL={backend!r}: {type(exc).__name__}: {exc}{hint}"
        ) from exc


def render_overhead(model: Any, data: Any, camera_name: str, width: int, height: int, *, renderer: Any = None) -> np.ndarray:
    """Render ``camera_name`` of a MuJoCo model off-screen as a BGR uint8 image, shape (H, W, 3).

    Pass a ``renderer`` (``mujoco.Renderer`` of that size) to reuse its OpenGL context across
    frames; otherwise one is created and closed per call. The model's ``<visual><global
    offwidth offheight>`` must be at least the requested size.
    """
    own = renderer is None
    if own:
        width, height = _camera.check_render_size(width, height, "(width, height)")  # before MuJoCo's renderer
    mujoco = _import_mujoco()
    if own:
        renderer = _make_renderer(mujoco, model, width, height)
    try:
        renderer.update_scene(data, camera=camera_name)
        rgb = renderer.render()
    finally:
        if own:
            renderer.close()
    return np.ascontiguousarray(rgb[..., ::-1])


def _box(name: str, centre: tuple[float, float, float], half: tuple[float, float, float], yaw: float, rgba: str) -> str:
    return (
        f'<geom name="{name}" type="box" pos="{centre[0]:.6f} {centre[1]:.6f} {centre[2]:.6f}" '
        f'size="{half[0]:.6f} {half[1]:.6f} {half[2]:.6f}" euler="0 0 {yaw:.6f}" rgba="{rgba}" '
        f'contype="0" conaffinity="0"/>'
    )


def _rgba(bgr: tuple[float, float, float]) -> str:
    b, g, r = (c / 255.0 for c in bgr)
    return f"{r:.3f} {g:.3f} {b:.3f} 1"


def _clip_segment(p: np.ndarray, q: np.ndarray, x_range: tuple[float, float], y_range: tuple[float, float]) -> tuple[np.ndarray, np.ndarray] | None:
    # Liang-Barsky clip of segment p->q to the mat rectangle
    t0, t1, d = 0.0, 1.0, q - p
    for k, (lo, hi) in enumerate((x_range, y_range)):
        for num, den in ((p[k] - lo, -d[k]), (hi - p[k], d[k])):
            if den == 0:
                if num < 0:
                    return None
                continue
            t = num / den
            if den < 0:
                t0 = max(t0, t)
            else:
                t1 = min(t1, t)
    if t0 >= t1:
        return None
    return p + t0 * d, p + t1 * d


def mujoco_scene_xml(
    mat: MatLayout | None = None,
    *,
    camera_height_m: float = OVERHEAD_HEIGHT_M,
    fovy_rad: float = math.radians(OVERHEAD_FOVY_DEG),
    width_px: int = OVERHEAD_SIZE_PX[0],
    height_px: int = OVERHEAD_SIZE_PX[1],
    ball_radius_m: float = BALL_RADIUS_M,
) -> str:
    """MJCF of the test scene: grey floor, green mat with white marks and black fiducials, one
    red ball (a mocap body, moved by setting ``data.mocap_pos``), and a camera ``overhead``
    ``camera_height_m`` above the mat centre looking straight down with +x up in the image."""
    mat = mat or MatLayout()
    (x0, x1), (y0, y1) = mat.x_range_m, mat.y_range_m
    cx, cy = mat.centre_xy_m
    lw = 0.5 * mat.line_width_m
    mark_z, mark_h = 0.0004, 0.0004  # marks 0.8 mm proud of the mat so they never z-fight it
    geoms = [
        '<geom name="floor" type="plane" pos="0 0 -0.002" size="6 6 0.1" rgba="%s"/>' % _rgba(FLOOR_BGR),
        _box("mat", (cx, cy, -0.001), (0.5 * (x1 - x0), 0.5 * (y1 - y0), 0.001), 0.0, _rgba(MAT_BGR)),
    ]
    k = 0
    lines: list[tuple[np.ndarray, np.ndarray]] = []
    for r in mat.arc_radii_m:
        n_seg = max(24, int(math.ceil(r * math.pi / 0.03)))  # chords <= ~3 cm: sagitta < 0.1 mm
        ang = np.linspace(-math.pi / 2, math.pi / 2, n_seg + 1)
        pts = np.column_stack([r * np.cos(ang), r * np.sin(ang)])
        lines.extend(zip(pts[:-1], pts[1:]))
    for a in mat.ray_angles_rad:
        lines.append((0.4 * np.array([math.cos(a), math.sin(a)]), 4.0 * np.array([math.cos(a), math.sin(a)])))
    for p, q in lines:
        seg = _clip_segment(np.asarray(p), np.asarray(q), mat.x_range_m, mat.y_range_m)
        if seg is None:
            continue
        a, b = seg
        length = float(np.linalg.norm(b - a))
        if length < 1e-4:
            continue
        mid = 0.5 * (a + b)
        yaw = math.atan2(b[1] - a[1], b[0] - a[0])
        geoms.append(_box(f"line{k}", (mid[0], mid[1], mark_z), (0.5 * length, lw, mark_h), yaw, _rgba(LINE_BGR)))
        k += 1
    s = 0.5 * mat.fiducial_size_m
    for i, (fx, fy) in enumerate(mat.fiducial_array_m()):
        geoms.append(_box(f"fiducial{i}", (fx, fy, 2 * mark_z), (s, s, mark_h), 0.0, _rgba(FIDUCIAL_BGR)))
    fovy_deg = math.degrees(positive_float(fovy_rad, "fovy_rad"))
    hz = positive_float(camera_height_m, "camera_height_m")
    rb = positive_float(ball_radius_m, "ball_radius_m")
    body = "\n      ".join(geoms)
    return f"""<mujoco model="landing_mat_test">
  <compiler angle="radian"/>
  <visual>
    <global offwidth="{int(width_px)}" offheight="{int(height_px)}"/>
    <quality offsamples="8" shadowsize="2048"/>
    <headlight ambient="0.35 0.35 0.35" diffuse="0.35 0.35 0.35" specular="0.05 0.05 0.05"/>
  </visual>
  <worldbody>
      <light name="sun" pos="{cx + 1.0:.3f} {cy - 0.6:.3f} 4" dir="-0.25 0.15 -1" directional="true" diffuse="0.5 0.5 0.5" castshadow="true"/>
      {body}
      <camera name="overhead" pos="{cx:.6f} {cy:.6f} {hz:.6f}" xyaxes="0 -1 0 1 0 0" fovy="{fovy_deg:.9f}"/>
    <body name="ball" mocap="true" pos="{cx:.6f} {cy:.6f} {rb:.6f}">
      <geom name="ball" type="sphere" size="{rb:.6f}" rgba="{_rgba(BALL_BGR)}" contype="0" conaffinity="0"/>
    </body>
  </worldbody>
</mujoco>
"""


class MujocoTestScene:
    """The landing-mat test scene in MuJoCo, with a reusable off-screen renderer.

    Parameters
    ----------
    mat : MatLayout, optional
    camera_height_m, fovy_rad, width_px, height_px : camera of the scene (see
        :func:`mujoco_scene_xml`).
    ball_radius_m : float

    Raises
    ------
    RenderingUnavailableError
        MuJoCo cannot be imported or cannot open an off-screen OpenGL context.

    Examples
    --------
    >>> with MujocoTestScene() as scene:               # doctest: +SKIP
    ...     image = scene.render((1.2, 0.3))
    ...     truth_px = scene.camera.project([1.2, 0.3, 0.026])
    """

    def __init__(
        self,
        mat: MatLayout | None = None,
        *,
        camera_height_m: float = OVERHEAD_HEIGHT_M,
        fovy_rad: float = math.radians(OVERHEAD_FOVY_DEG),
        width_px: int = OVERHEAD_SIZE_PX[0],
        height_px: int = OVERHEAD_SIZE_PX[1],
        ball_radius_m: float = BALL_RADIUS_M,
    ) -> None:
        self._mujoco = mujoco = _import_mujoco()
        self.mat = mat or MatLayout()
        self.ball_radius_m = positive_float(ball_radius_m, "ball_radius_m")
        self.width_px, self.height_px = positive_int(width_px, "width_px"), positive_int(height_px, "height_px")
        # a size MuJoCo cannot render (20000 x 20) failed in its renderer, blamed on the GL backend
        _camera.check_render_size(self.width_px, self.height_px, "(width_px, height_px)")
        xml = mujoco_scene_xml(
            self.mat, camera_height_m=camera_height_m, fovy_rad=fovy_rad,
            width_px=self.width_px, height_px=self.height_px, ball_radius_m=self.ball_radius_m,
        )
        self.model = mujoco.MjModel.from_xml_string(xml)
        self.data = mujoco.MjData(self.model)
        mujoco.mj_forward(self.model, self.data)
        self.camera = camera_from_mujoco(self.model, self.data, "overhead", self.width_px, self.height_px)
        self._renderer = _make_renderer(mujoco, self.model, self.width_px, self.height_px)

    def render(self, ball_xy_m: Sequence[float] | None) -> np.ndarray:
        """BGR uint8 image (H, W, 3) with the ball resting at ``ball_xy_m`` (``None``: no ball)."""
        if ball_xy_m is None:
            pos = np.array([0.0, 0.0, -10.0])  # under the floor: hidden by the floor plane
        else:
            xy = as_float_array(ball_xy_m, "ball_xy_m", ndim=1, last_dim=2)
            pos = np.array([xy[0], xy[1], self.ball_radius_m])
        self.data.mocap_pos[0] = pos
        self._mujoco.mj_forward(self.model, self.data)
        return render_overhead(self.model, self.data, "overhead", self.width_px, self.height_px, renderer=self._renderer)

    def close(self) -> None:
        """Free the OpenGL context."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    def __enter__(self) -> "MujocoTestScene":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def render_mujoco_test_scene(ball_xy_m: Sequence[float] | None, **scene_kwargs: Any) -> tuple[np.ndarray, PinholeCamera]:
    """Render one frame of :class:`MujocoTestScene` with the ball at ``ball_xy_m``.

    Returns
    -------
    image : ndarray, shape (H, W, 3), uint8
        BGR.
    camera : PinholeCamera
        The exact equivalent of the MuJoCo camera (project ``(x, y, radius)`` for the truth).
    """
    with MujocoTestScene(**scene_kwargs) as scene:
        return scene.render(ball_xy_m), scene.camera
