"""Image-to-floor calibration of the overhead camera, and the ball's parallax correction.

A :class:`Calibration` is the plane homography ``H`` taking image pixels ``(u, v, 1)`` to floor
points ``(x, y, 1)`` [m] (z = 0), fitted with ``cv2.findHomography`` from >= 4 mat marks whose
floor coordinates are known (the printed fiducials). It is exact for an ideal pinhole camera
(remove lens distortion first, e.g. ``cv2.undistort``, if the lens has any).

Parallax of the ball
--------------------
``H`` maps the *floor*. The ball's image centroid is the image of the sphere's centre ``B =
(bx, by, rb)``, ``rb`` = 26 mm above the floor, so ``H`` sends it to the point ``P`` where the
camera ray through ``B`` meets the floor, not to the contact point ``(bx, by, 0)``. With the
camera centre ``c = (cx, cy, cz)``, ``cz`` its height above the floor, the ray is
``X(t) = c + t (B - c)``; it reaches z = 0 at ``t* = cz / (cz - rb)``, so

    P_xy = c_xy + (B_xy - c_xy) * cz / (cz - rb)
    B_xy = c_xy + (P_xy - c_xy) * (cz - rb) / cz          (the landing point)

i.e. ``P`` lies radially outward from the camera's nadir by ``|B_xy - c_xy| * rb / (cz - rb)``:
8.7 mm for a ball 1 m off the nadir of a camera 3 m up. Only the camera centre is needed;
the correction's sensitivity to it is small (an error dc in c_xy moves the result by
``dc * rb / cz``, an error dz in cz by ``|P - c| * rb * dz / cz**2``; ~3 mm per metre of
height error at 1 m off-nadir). The centre is stored in the calibration
(``camera_position_m``) or recovered from ``H`` and the intrinsics
(:func:`camera_position_from_homography`).

File format (JSON, written atomically)::

    {"format": "dmpmanifold-calibration", "format_version": 1,
     "homography": [[...], [...], [...]],            # pixel -> floor [m]
     "points": [{"u_px": ..., "v_px": ..., "x_m": ..., "y_m": ...}, ...],
     "reprojection_rms_px": ..., "floor_rms_m": ...,
     "camera_position_m": [x, y, z] | null,
     "image_size_px": [width, height] | null}

``image_size_px`` is the size of the images the marks were clicked in (absent in files of
older versions, which read as null). A homography holds only for that size: the same
camera at another resolution puts the ball at other pixels, so :meth:`Calibration.check_image`
refuses an image of another size (and, when the size is unknown, an image the marks do not
fit in).
"""

from __future__ import annotations

import csv
import json
import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from ...._validation import as_float_array, positive_float, real_float
from ....data.tables import PLAUSIBLE_MAX
from ....errors import ModelFileError, ValidationError
from ....persistence import atomic_write_text
from ..constants import BALL_RADIUS_M

__all__ = [
    "CALIBRATION_FORMAT",
    "CALIBRATION_FORMAT_VERSION",
    "Calibration",
    "CalibrationError",
    "CalibrationFileError",
    "camera_position_from_homography",
    "read_points_csv",
]

CALIBRATION_FORMAT = "dmpmanifold-calibration"
CALIBRATION_FORMAT_VERSION = 1
POINT_COLUMNS = ("u_px", "v_px", "x_m", "y_m")

MAX_CALIBRATION_BYTES: int = 10 * 2**20
"""Largest calibration file read (10 MiB). A calibration of a hundred marks is about 15 kB, so
a larger file is another file (an image, a video): it was read whole into memory first."""


class CalibrationError(ValidationError):
    """The calibration points cannot define a homography (too few, collinear, non-finite)."""


class CalibrationFileError(ModelFileError):
    """A calibration file is missing, malformed, or of another format version."""


def _apply_h(H: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """Apply a homography to points, shape (N, 2) -> (N, 2)."""
    q = np.column_stack([pts, np.ones(len(pts))]) @ H.T  # (N, 3)
    return q[:, :2] / q[:, 2:3]


def _spans_plane(pts: np.ndarray) -> bool:
    # the second singular value of the centred points is the spread off the best-fit line
    centred = pts - pts.mean(axis=0)
    s = np.linalg.svd(centred, compute_uv=False)
    return bool(s[0] > 0 and s[1] > 1e-6 * s[0])


def _as_points(value: Any, name: str) -> tuple[np.ndarray, bool]:
    arr = as_float_array(value, name, ndim=(1, 2), last_dim=2)
    return arr.reshape(-1, 2), arr.ndim == 1


def _image_size(value: Any, name: str) -> tuple[int, int]:
    """``(width, height)`` [px]: two positive integers (an integral float is taken, a bool never)."""
    try:
        pair = tuple(value)
    except TypeError:
        pair = ()
    ok = len(pair) == 2 and all(
        not isinstance(x, (bool, np.bool_)) and isinstance(x, (int, float, np.integer, np.floating))
        and math.isfinite(x) and float(x).is_integer() and x >= 1 for x in pair)
    if not ok:
        raise CalibrationError(f"{name} must be (width, height) in px, two positive integers, got {value!r}")
    return int(pair[0]), int(pair[1])


def camera_position_from_homography(
    homography: np.ndarray, camera_matrix: np.ndarray, reference_xy_m: Any = (0.0, 0.0)
) -> np.ndarray:
    """Camera centre (world, [m]) from the pixel->floor homography and the intrinsics.

    The floor->pixel homography is ``G = s K [r1 r2 t]`` (``r1, r2`` the first two columns of the
    world->camera rotation, ``t`` the translation). ``K^-1 G`` is scaled so that ``r1, r2`` have
    unit length, signed so the floor lies in front of the camera; the rotation is completed
    with ``r3 = r1 x r2`` and projected onto SO(3); the centre is ``-R^T t``.

    Parameters
    ----------
    homography : ndarray, shape (3, 3)
        Pixel -> floor homography (as in :attr:`Calibration.homography`).
    camera_matrix : ndarray, shape (3, 3)
        Intrinsics ``K`` [px] of the distortion-free image.
    reference_xy_m : array_like, shape (2,)
        A floor point the camera sees (e.g. the mat centre); fixes the sign of the scale.

    Returns
    -------
    ndarray, shape (3,)
    """
    H = as_float_array(homography, "homography", ndim=2)
    K = as_float_array(camera_matrix, "camera_matrix", ndim=2)
    if H.shape != (3, 3) or K.shape != (3, 3):
        raise ValidationError("homography and camera_matrix must be 3x3")
    try:
        M = np.linalg.solve(K, np.linalg.inv(H))  # (3, 3) = s [r1 r2 t]
    except np.linalg.LinAlgError:
        raise ValidationError("homography or camera_matrix is singular") from None
    scale = 2.0 / (np.linalg.norm(M[:, 0]) + np.linalg.norm(M[:, 1]))
    M = M * scale
    ref = as_float_array(reference_xy_m, "reference_xy_m", ndim=1, last_dim=2)
    if M[2, 0] * ref[0] + M[2, 1] * ref[1] + M[2, 2] < 0:  # camera-frame depth of the reference
        M = -M
    r1, r2, t = M[:, 0], M[:, 1], M[:, 2]
    R = np.column_stack([r1, r2, np.cross(r1, r2)])
    U, _, Vt = np.linalg.svd(R)
    R = U @ np.diag([1.0, 1.0, np.linalg.det(U @ Vt)]) @ Vt
    return -R.T @ t


@dataclass(frozen=True, eq=False)
class Calibration:
    """Pixel -> floor homography of the overhead camera, with the points it was fitted to.

    Build with :meth:`from_points` or :meth:`load`.

    Attributes
    ----------
    homography : ndarray, shape (3, 3)
        Maps ``(u, v, 1)`` [px] to ``(x, y, 1)`` [m] on the floor (z = 0); ``H[2, 2] = 1``.
    points_px : ndarray, shape (N, 2)
        The marks' pixel coordinates.
    points_m : ndarray, shape (N, 2)
        Their floor coordinates [m].
    reprojection_rms_px : float
        RMS distance between the marks' pixels and their floor points mapped into the image.
    floor_rms_m : float
        RMS distance between the marks' floor points and their pixels mapped to the floor [m].
    camera_position_m : ndarray, shape (3,), or None
        Camera centre [m], for the parallax correction; ``None`` if unknown.
    image_size_px : (int, int) or None
        ``(width, height)`` [px] of the images the marks were clicked in; ``None`` if unknown.
    """

    homography: np.ndarray
    points_px: np.ndarray
    points_m: np.ndarray
    reprojection_rms_px: float
    floor_rms_m: float
    camera_position_m: np.ndarray | None = None
    image_size_px: tuple[int, int] | None = None

    # -- fitting --------------------------------------------------------------------------------
    @classmethod
    def from_points(
        cls,
        pixels_px: Any,
        floor_m: Any,
        *,
        camera_position_m: Any = None,
        camera_matrix: Any = None,
        image_size_px: Any = None,
    ) -> "Calibration":
        """Fit the homography to >= 4 marks (least squares over all of them).

        Parameters
        ----------
        pixels_px : array_like, shape (N, 2)
            ``(u, v)`` of the marks in the image [px].
        floor_m : array_like, shape (N, 2)
            ``(x, y)`` of the same marks on the floor [m].
        camera_position_m : array_like, shape (3,), optional
            Camera centre [m], if measured.
        camera_matrix : array_like, shape (3, 3), optional
            Intrinsics [px]; if given (and ``camera_position_m`` is not), the camera centre is
            recovered from the homography (:func:`camera_position_from_homography`).
        image_size_px : (int, int), optional
            ``(width, height)`` of the images the marks were clicked in [px], checked by
            :meth:`check_image` against every image the calibration is used on.

        Raises
        ------
        CalibrationError
            Fewer than 4 points, different counts, points on a line, or a degenerate fit.
        """
        try:
            px, _ = _as_points(pixels_px, "pixels_px")
            fl, _ = _as_points(floor_m, "floor_m")
        except ValidationError as exc:
            raise CalibrationError(str(exc)) from None
        if len(px) != len(fl):
            raise CalibrationError(f"got {len(px)} pixel points but {len(fl)} floor points")
        if len(px) < 4:
            raise CalibrationError(f"a homography needs at least 4 marked points, got {len(px)}")
        if not (_spans_plane(px) and _spans_plane(fl)):
            raise CalibrationError("the calibration points lie (nearly) on one line; spread them over the mat")
        H, _ = cv2.findHomography(px, fl, 0)
        if H is None or not np.all(np.isfinite(H)) or abs(H[2, 2]) < 1e-12:
            raise CalibrationError("cv2.findHomography found no homography for these points (degenerate layout?)")
        H = H / H[2, 2]
        cond = np.linalg.cond(H)
        if not np.isfinite(cond) or cond > 1e12:
            raise CalibrationError("the fitted homography is singular (degenerate point layout?)")
        cam = None
        if camera_position_m is not None:
            cam = as_float_array(camera_position_m, "camera_position_m", ndim=1, last_dim=3)
        elif camera_matrix is not None:
            cam = camera_position_from_homography(H, camera_matrix, fl.mean(axis=0))
        size = None if image_size_px is None else _image_size(image_size_px, "image_size_px")
        return cls._build(H, px, fl, cam, size)

    @classmethod
    def _build(cls, H: np.ndarray, px: np.ndarray, fl: np.ndarray, cam: np.ndarray | None,
               size: tuple[int, int] | None = None) -> "Calibration":
        if cam is not None and not cam[2] > 0:
            raise CalibrationError(f"camera_position_m must be above the floor (z > 0), got {cam.tolist()}")
        if cam is not None and np.max(np.abs(cam)) > PLAUSIBLE_MAX["_m"]:
            # a camera over the mat is metres up: 3000 "m" is 3000 mm, and the parallax correction
            # (rb / cz of the distance from the nadir) would then vanish without a word
            far = float(np.max(np.abs(cam)))
            raise CalibrationError(
                f"camera_position_m = {cam.tolist()} m is {far:g} m out, implausible in m (millimetres? "
                f"{far:g} mm is {far / 1000:g} m); give the camera centre in metres, within {PLAUSIBLE_MAX['_m']:g} m")
        try:
            Hinv = np.linalg.inv(H)
        except np.linalg.LinAlgError:
            raise CalibrationError("the homography is singular") from None
        back_px = _apply_h(Hinv, fl)
        rms_px = float(np.sqrt(np.mean(np.sum((back_px - px) ** 2, axis=1))))
        rms_m = float(np.sqrt(np.mean(np.sum((_apply_h(H, px) - fl) ** 2, axis=1))))
        return cls(H.copy(), px.copy(), fl.copy(), rms_px, rms_m, None if cam is None else cam.copy(), size)

    @classmethod
    def from_csv(cls, path: str | os.PathLike, **kwargs: Any) -> "Calibration":
        """:meth:`from_points` on a CSV with columns ``u_px, v_px, x_m, y_m`` (:func:`read_points_csv`)."""
        px, fl = read_points_csv(path)
        return cls.from_points(px, fl, **kwargs)

    def check_image(self, width_px: int, height_px: int, what: str = "the image") -> None:
        """Refuse an image this calibration cannot map: another size than it was made for.

        With ``image_size_px`` known, any other size is refused. Without it (a file of an older
        version, or a calibration made without the size), an image that the marks' pixels do not
        fit in is refused: the marks were clicked in a larger image.

        Raises
        ------
        CalibrationError
            The message names both sizes; ``what`` names the image in it.
        """
        w, h = int(width_px), int(height_px)
        if self.image_size_px is not None:
            cw, ch = self.image_size_px
            if (cw, ch) != (w, h):
                raise CalibrationError(
                    f"{what} is {w} x {h} px but the calibration was made on {cw} x {ch} px images: a homography "
                    "holds only at its own resolution; recalibrate on an image of this size")
            return
        # half a pixel beyond the edge is still on it (pixel centres are integers)
        u_max, v_max = self.points_px.max(axis=0)
        if u_max > w - 0.5 or v_max > h - 0.5:
            raise CalibrationError(
                f"{what} is {w} x {h} px but the calibration's marks reach pixel (u, v) = ({u_max:.1f}, {v_max:.1f}), "
                "outside it: the calibration was made on larger images; recalibrate on an image of this size")

    # -- mapping --------------------------------------------------------------------------------
    def pixel_to_floor(self, uv: Any) -> np.ndarray:
        """Floor point ``(x, y)`` [m] seen at pixel(s) ``uv``: shape (2,) -> (2,), (N, 2) -> (N, 2).

        This is where the camera ray meets the floor; for the ball use :meth:`contact_point`.
        """
        pts, single = _as_points(uv, "uv")
        out = _apply_h(self.homography, pts)
        return out[0] if single else out

    def floor_to_pixel(self, xy_m: Any) -> np.ndarray:
        """Pixel(s) ``(u, v)`` of floor point(s) ``(x, y)`` [m]; shape (2,) or (N, 2)."""
        pts, single = _as_points(xy_m, "xy_m")
        out = _apply_h(np.linalg.inv(self.homography), pts)
        return out[0] if single else out

    def contact_point(self, uv: Any, *, ball_radius_m: float = BALL_RADIUS_M, parallax: bool = True) -> np.ndarray:
        """Floor contact point ``(x, y)`` [m] of a ball whose image centroid is at ``uv``.

        Parameters
        ----------
        uv : array_like, shape (2,) or (N, 2)
            Ball centroid(s) [px].
        ball_radius_m : float
            Height of the ball's centre above the floor [m].
        parallax : bool
            Apply the parallax correction (module docstring). Needs ``camera_position_m``;
            ``False`` returns :meth:`pixel_to_floor` (biased outward by ~rb/H of the distance
            from the camera's nadir).

        Raises
        ------
        ValidationError
            ``parallax=True`` but the calibration has no camera position, or the camera is
            not above the ball.
        """
        p = self.pixel_to_floor(uv)
        if not parallax:
            return p
        if self.camera_position_m is None:
            raise ValidationError(
                "the calibration has no camera_position_m, needed for the ball's parallax correction; "
                "calibrate with camera_position_m or camera_matrix, or pass parallax=False (error up to "
                f"~{1000 * BALL_RADIUS_M / 3:.0f} mm per metre off the camera's nadir for a camera 3 m up)"
            )
        rb = positive_float(ball_radius_m, "ball_radius_m")
        c = self.camera_position_m
        if not c[2] > rb:
            raise ValidationError(f"the camera (z = {c[2]:.3f} m) must be above the ball's centre ({rb:.3f} m)")
        return c[:2] + (p - c[:2]) * ((c[2] - rb) / c[2])

    def landing_from_pixel(
        self, uv: Any, *, ball_radius_m: float = BALL_RADIUS_M, parallax: bool = True
    ) -> tuple[Any, Any]:
        """Landing radius and angle ``(r_m, alpha_rad)`` of the ball seen at ``uv``.

        ``r = hypot(x, y)``, ``alpha = atan2(y, x)`` of :meth:`contact_point`. Floats for one
        pixel (shape (2,)), arrays of shape (N,) for (N, 2).
        """
        xy = self.contact_point(uv, ball_radius_m=ball_radius_m, parallax=parallax)
        r, a = np.hypot(xy[..., 0], xy[..., 1]), np.arctan2(xy[..., 1], xy[..., 0])
        if np.ndim(r) == 0:
            return float(r), float(a)
        return r, a

    # -- persistence ----------------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        """The JSON record (see the module docstring)."""
        return {
            "format": CALIBRATION_FORMAT,
            "format_version": CALIBRATION_FORMAT_VERSION,
            "homography": self.homography.tolist(),
            "points": [
                {"u_px": float(u), "v_px": float(v), "x_m": float(x), "y_m": float(y)}
                for (u, v), (x, y) in zip(self.points_px, self.points_m)
            ],
            "reprojection_rms_px": self.reprojection_rms_px,
            "floor_rms_m": self.floor_rms_m,
            "camera_position_m": None if self.camera_position_m is None else self.camera_position_m.tolist(),
            "image_size_px": None if self.image_size_px is None else list(self.image_size_px),
        }

    def save(self, path: str | os.PathLike) -> Path:
        """Write the calibration as JSON (atomically: temporary file + rename)."""
        text = json.dumps(self.to_dict(), indent=2, allow_nan=False) + "\n"
        return atomic_write_text(path, text)

    @classmethod
    def from_dict(cls, record: Any, source: str = "calibration") -> "Calibration":
        """Validate and rebuild a record written by :meth:`to_dict`.

        Raises
        ------
        CalibrationFileError
            Not a calibration record, another format version, or a malformed field.
        """
        if not isinstance(record, dict) or record.get("format") != CALIBRATION_FORMAT:
            raise CalibrationFileError(f"{source} is not a dmpmanifold calibration file (no \"format\": \"{CALIBRATION_FORMAT}\")")
        version = record.get("format_version")
        if version != CALIBRATION_FORMAT_VERSION or isinstance(version, bool):
            raise CalibrationFileError(
                f"{source} has format_version {version!r}; this dmpmanifold reads calibration "
                f"format_version {CALIBRATION_FORMAT_VERSION} only"
            )
        try:
            H = as_float_array(record.get("homography"), "homography", ndim=2)
            if H.shape != (3, 3):
                raise ValidationError(f"homography must be 3x3, got shape {H.shape}")
            pts = record.get("points")
            if not isinstance(pts, list) or len(pts) < 4:
                raise ValidationError("points must be a list of at least 4 {u_px, v_px, x_m, y_m} records")
            rows = []
            for i, p in enumerate(pts):
                if not isinstance(p, dict) or any(k not in p for k in POINT_COLUMNS):
                    raise ValidationError(f"points[{i}] must have the keys {', '.join(POINT_COLUMNS)}")
                rows.append([p[k] for k in POINT_COLUMNS])
            arr = as_float_array(rows, "points", ndim=2, last_dim=4)
            cam = record.get("camera_position_m")
            if cam is not None:
                cam = as_float_array(cam, "camera_position_m", ndim=1, last_dim=3)
            size = record.get("image_size_px")
            if size is not None:
                size = _image_size(size, "image_size_px")
            if abs(H[2, 2]) < 1e-12 or not np.isfinite(np.linalg.cond(H)) or np.linalg.cond(H) > 1e12:
                raise ValidationError("homography is singular or not normalised (H[2][2] must be non-zero)")
            calib = cls._build(H / H[2, 2], arr[:, :2], arr[:, 2:], cam, size)
            # save records how well the homography maps the marks; recomputed from an edited
            # homography (or mark) it differs, and the landings were silently off (r 1707 m)
            # reprojection_rms_px too, which was replaced without a look: a negative, NaN or
            # absurd value in the file went unnoticed
            for key, computed, unit, what in (("floor_rms_m", calib.floor_rms_m, "m", "floor rms"),
                                              ("reprojection_rms_px", calib.reprojection_rms_px, "px",
                                               "reprojection rms")):
                recorded = record.get(key)
                if recorded is None:
                    continue
                try:
                    recorded = real_float(recorded, key, minimum=0.0)
                except ValidationError:
                    raise ValidationError(f"{key} must be a finite distance >= 0 {unit}, got {recorded!r}") from None
                if not abs(computed - recorded) <= 1e-9 + 1e-6 * recorded:
                    raise ValidationError(
                        f"homography and points disagree: the homography maps the points with a {what} of "
                        f"{computed:.6g} {unit}, the file records {key} {recorded:.6g} {unit} (one was edited)")
        except ValidationError as exc:
            raise CalibrationFileError(f"{source} is malformed: {exc}") from None
        return calib

    @classmethod
    def load(cls, path: str | os.PathLike) -> "Calibration":
        """Read a calibration JSON file written by :meth:`save`.

        Raises
        ------
        CalibrationFileError
            Missing file, larger than :data:`MAX_CALIBRATION_BYTES`, invalid JSON, another
            format/version, or malformed fields.
        """
        p = Path(path)
        if not p.is_file():
            # a folder or a device (--calibration cal/, /dev/zero) was said not to exist
            what = ("is a folder, not a calibration file" if p.is_dir() else
                    "is not a regular file" if p.exists() else "does not exist")
            raise CalibrationFileError(f"calibration file {str(p)!r} {what}")
        size = p.stat().st_size
        if size > MAX_CALIBRATION_BYTES:
            raise CalibrationFileError(
                f"calibration file {str(p)!r} is {size / 2**20:.1f} MiB, more than any calibration (limit "
                f"{MAX_CALIBRATION_BYTES // 2**20} MiB; one of a hundred marks is about 15 kB): is it the right file?")
        try:
            record = json.loads(p.read_text(encoding="utf-8"))
        except (json.JSONDecodeError, UnicodeDecodeError) as exc:
            raise CalibrationFileError(f"{str(p)!r} is not valid JSON ({exc}); the file is truncated or edited") from None
        except RecursionError:  # "[[[[..." deeper than the decoder's recursion limit: a traceback
            raise CalibrationFileError(f"{str(p)!r} is nested too deeply to be a calibration record") from None
        return cls.from_dict(record, source=repr(str(p)))


def read_points_csv(path: str | os.PathLike) -> tuple[np.ndarray, np.ndarray]:
    """Read calibration marks from a CSV with a header ``u_px,v_px,x_m,y_m`` (any column order,
    extra columns ignored).

    Returns
    -------
    pixels_px : ndarray, shape (N, 2)
    floor_m : ndarray, shape (N, 2)

    Raises
    ------
    CalibrationError
        Missing file or column, or a non-numeric cell (the message names the line).
    """
    p = Path(path)
    if not p.is_file():
        raise CalibrationError(f"points file {str(p)!r} does not exist")
    with p.open(newline="", encoding="utf-8") as fh:
        reader = csv.DictReader(fh)
        header = [h.strip() for h in (reader.fieldnames or [])]
        missing = [c for c in POINT_COLUMNS if c not in header]
        if missing:
            raise CalibrationError(f"{str(p)!r} lacks column(s) {', '.join(missing)}; header must name {','.join(POINT_COLUMNS)}")
        rows = []
        for line_no, row in enumerate(reader, start=2):
            row = {(k or "").strip(): v for k, v in row.items()}
            if all((row.get(c) or "").strip() == "" for c in POINT_COLUMNS):
                continue  # blank line
            try:
                vals = [float(row[c]) for c in POINT_COLUMNS]
            except (TypeError, ValueError):
                raise CalibrationError(f"{str(p)!r} line {line_no}: non-numeric value in {[row.get(c) for c in POINT_COLUMNS]}") from None
            if not all(math.isfinite(v) for v in vals):
                raise CalibrationError(f"{str(p)!r} line {line_no}: NaN or infinite value")
            far = max(abs(vals[2]), abs(vals[3]))
            if far > PLAUSIBLE_MAX["_m"]:  # the mat lies within metres of the robot: likely mm
                raise CalibrationError(f"{str(p)!r} line {line_no}: floor point ({vals[2]:g}, {vals[3]:g}) m is "
                                       f"{far:g} m out, implausible in m (millimetres?); x_m and y_m are metres")
            rows.append(vals)
    arr = np.asarray(rows, dtype=np.float64).reshape(-1, 4)
    return arr[:, :2], arr[:, 2:]
