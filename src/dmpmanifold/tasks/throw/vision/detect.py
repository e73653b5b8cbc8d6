"""Find the red ball in an overhead image of the green mat (the paper's Fig. 3 pipeline).

Pipeline
--------
1. Band-pass the green plane: keep pixels with low green, ``green_band = (2, 100)``
   (the mat is bright green, so it drops out).
2. Band-pass the red plane: keep pixels with high red, ``red_band = (150, 255)``
   (the paper writes 300 as the upper bound; on 8-bit images that is 255).
3. Multiply the two masks and dilate with an elliptical element: the paper's Fig. 3(d). Only
   the ball passes both bands: white marks have high green, black fiducials low red.
4. Silhouette (default, our addition): the band-pass product only keeps the *brightly lit*
   part of the ball, whose centre leans towards the light and towards the ball's top, i.e.
   away from the projection of the sphere's centre by up to a few pixels (several mm on the
   floor). So the ball's pixels are taken as the connected red region around each seed:
   ``R - max(G, B) >= silhouette_margin``, a chromaticity test that the darker limb of the
   ball still passes and the green mat, white marks, black fiducials and grey floor fail.
   Holes (a white specular highlight) are filled. ``centroid="mask"`` uses the paper's mask
   instead (its closing), for comparison.
5. Connected components; each must have a plausible area and be roughly round. Exactly one
   such blob must remain: none -> :class:`NoBallError`, more -> :class:`MultipleBallsError`.
6. Centroid from the binary image moments of the blob (``cv2.moments``): sub-pixel, typically
   within 0.1-0.3 px of the projected sphere centre on clean-to-noisy synthetic frames.

Pixel convention: ``(u, v)`` = (column, row) of pixel centres, u right, v down.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import cv2
import numpy as np

from ...._validation import positive_float
from ....errors import DmpManifoldError, ValidationError

__all__ = [
    "BlobCandidate",
    "Detection",
    "DetectionError",
    "ImageFileError",
    "MultipleBallsError",
    "NoBallError",
    "check_band",
    "detect_ball",
    "load_image",
]


class DetectionError(DmpManifoldError, ValueError):
    """The image does not show exactly one ball."""


class NoBallError(DetectionError):
    """No blob of plausible size and shape; ``rejected`` lists the blobs that were close.

    Attributes
    ----------
    rejected : list of BlobCandidate
        Red blobs found but refused (too small, too large, too elongated).
    """

    def __init__(self, message: str, rejected: list["BlobCandidate"] | None = None):
        super().__init__(message)
        self.rejected = list(rejected or [])


class MultipleBallsError(DetectionError):
    """Two or more ball-like blobs.

    Attributes
    ----------
    count : int
        How many.
    candidates : list of BlobCandidate
        Where (pixel centroid, area), largest first.
    """

    def __init__(self, message: str, candidates: list["BlobCandidate"]):
        super().__init__(message)
        self.candidates = list(candidates)
        self.count = len(self.candidates)


class ImageFileError(DmpManifoldError, ValueError):
    """An image file is missing or cannot be decoded."""


@dataclass(frozen=True)
class BlobCandidate:
    """A red blob: pixel centroid ``(u, v)``, area [px], bbox ``(x, y, w, h)``, elongation, and
    ``reason`` (empty if accepted, else why it was refused)."""

    u: float
    v: float
    area_px: int
    bbox: tuple[int, int, int, int]
    elongation: float
    reason: str = ""

    def describe(self) -> str:
        why = f" ({self.reason})" if self.reason else ""
        return f"area {self.area_px} px at (u, v) = ({self.u:.1f}, {self.v:.1f}){why}"


@dataclass(frozen=True, eq=False)
class Detection:
    """The ball found in one image.

    Attributes
    ----------
    u, v : float
        Sub-pixel centroid of the ball's image [px] (u right, v down, pixel centres at integers).
    area_px : int
        Number of pixels of the ball's blob.
    bbox : (int, int, int, int)
        ``(x, y, w, h)`` of the blob [px].
    elongation : float
        Ratio of the blob's principal standard deviations (1 = circle).
    mask : ndarray, shape (H, W), uint8
        The paper's Fig. 3(d): product of the two band-pass masks, dilated (0/255). For debugging.
    ball_mask : ndarray, shape (H, W), bool
        The pixels the centroid was computed from.
    """

    u: float
    v: float
    area_px: int
    bbox: tuple[int, int, int, int]
    elongation: float
    mask: np.ndarray
    ball_mask: np.ndarray

    @property
    def pixel(self) -> tuple[float, float]:
        """``(u, v)`` [px]."""
        return (self.u, self.v)


MAX_IMAGE_PIXELS: int = 100_000_000
"""Largest image decoded (100 megapixels, 300 MB as BGR): a declared size above it is refused
from the file's header, before OpenCV allocates the pixels."""

MAX_IMAGE_FILE_BYTES: int = 512 * 2**20
"""Largest image file read (512 MiB)."""

MAX_DILATE_PX: int = 100
"""Largest dilation radius [px]: the ball is at most a few tens of pixels across (the default
``max_area_px`` of 5000 px is a disc of radius 40 px)."""


def image_header_size(data: bytes) -> tuple[int, int] | None:
    """``(width, height)`` declared by a PNG, JPEG or BMP header, or None for other formats.

    Reads only the header (a few bytes for PNG/BMP, the markers up to the frame header for
    JPEG), so a file declaring 50000 x 50000 pixels is measured without decoding it.
    """
    if data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) >= 24 and data[12:16] == b"IHDR":
        return int.from_bytes(data[16:20], "big"), int.from_bytes(data[20:24], "big")
    if data[:2] == b"BM" and len(data) >= 26:
        return abs(int.from_bytes(data[18:22], "little", signed=True)), abs(int.from_bytes(data[22:26], "little", signed=True))
    if data[:2] == b"\xff\xd8":
        i = 2
        while i + 4 <= len(data):
            if data[i] != 0xFF:
                return None
            marker = data[i + 1]
            if marker in (0xD8, 0x01) or 0xD0 <= marker <= 0xD7:
                i += 2
                continue
            length = int.from_bytes(data[i + 2:i + 4], "big")
            # SOF0..SOF15 except DHT (C4), JPG (C8), DAC (CC) carry the frame size
            if 0xC0 <= marker <= 0xCF and marker not in (0xC4, 0xC8, 0xCC) and i + 9 <= len(data):
                return int.from_bytes(data[i + 7:i + 9], "big"), int.from_bytes(data[i + 5:i + 7], "big")
            i += 2 + length
    return None


def load_image(path: str | os.PathLike) -> np.ndarray:
    """Read an image file as a BGR uint8 array, shape (H, W, 3).

    Files above :data:`MAX_IMAGE_FILE_BYTES`, and PNG/JPEG/BMP files whose header declares
    more than :data:`MAX_IMAGE_PIXELS`, are refused before decoding.

    Raises
    ------
    ImageFileError
        The file does not exist, is not a file, is too large, or is not an image OpenCV can decode.
    """
    p = Path(path)
    if not p.exists():
        raise ImageFileError(f"image {str(p)!r} does not exist")
    if not p.is_file():
        raise ImageFileError(f"image {str(p)!r} is not a file")
    try:
        size = p.stat().st_size
        if size > MAX_IMAGE_FILE_BYTES:
            raise ImageFileError(f"image {str(p)!r} is {size:,} bytes, above the limit of {MAX_IMAGE_FILE_BYTES:,}")
        # via bytes: cv2.imread silently returns None and cannot read non-ASCII paths on Windows
        raw = np.fromfile(p, dtype=np.uint8)
    except OSError as exc:
        raise ImageFileError(f"cannot read image {str(p)!r}: {exc.strerror or exc}") from None
    dims = image_header_size(raw[:65536].tobytes())
    if dims is not None and dims[0] * dims[1] > MAX_IMAGE_PIXELS:
        raise ImageFileError(
            f"image {str(p)!r} declares {dims[0]} x {dims[1]} = {dims[0] * dims[1]:,} pixels, "
            f"above the limit of {MAX_IMAGE_PIXELS:,}"
        )
    try:
        image = cv2.imdecode(raw, cv2.IMREAD_COLOR) if raw.size else None
    except cv2.error as exc:  # OpenCV's own pixel limit or a corrupt stream
        raise ImageFileError(f"cannot decode image {str(p)!r}: {str(exc).strip().splitlines()[-1]}") from None
    if image is None:
        raise ImageFileError(f"cannot decode image {str(p)!r}: empty, truncated, or not an image format OpenCV reads")
    return image


def check_band(value: object, name: str, dtype: np.dtype | type = np.uint8) -> tuple[int, int]:
    """``(low, high)`` of an inclusive band of channel values, checked against the image's value range.

    A bound outside ``0 .. max`` of ``dtype`` (255 for uint8) is refused rather than clipped:
    ``(0, 300)`` would silently mean ``(0, 255)``, and a band the image cannot hold is a
    mistake (the paper's red bound of 300 is written 255 here).

    Raises
    ------
    ValidationError
        Not a pair of integers (a float is taken only when integral, ``2.0``; a bool or a
        string never), ``low > high``, or a bound outside the value range; the message names
        ``name`` (``green_band``, or the flag ``--green-band``) and the range.
    """
    try:
        pair = tuple(value)  # type: ignore[arg-type]
    except TypeError:
        pair = ()
    if len(pair) != 2:
        raise ValidationError(f"{name} must be a pair of integers (low, high), got {value!r}")
    bounds = []
    for which, x in zip(("low", "high"), pair):
        # int() would make 2.7 a 2 and True a 1: only an integer, or a float equal to one, is a bound
        if isinstance(x, (int, np.integer)) and not isinstance(x, (bool, np.bool_)):
            bounds.append(int(x))
        elif isinstance(x, (float, np.floating)) and float(x).is_integer():
            bounds.append(int(x))
        else:
            what = "a bool" if isinstance(x, (bool, np.bool_)) else "not an integer"
            shown = repr(x.item() if isinstance(x, np.generic) else x)
            raise ValidationError(f"{name} must be a pair of integers (low, high), got {value!r}: "
                                  f"{which} {shown} is {what}")
    lo, hi = bounds
    top = int(np.iinfo(dtype).max)
    if not 0 <= lo <= hi <= top:
        why = [f"{which} {v} is outside 0 .. {top}" for which, v in (("low", lo), ("high", hi)) if not 0 <= v <= top]
        if lo > hi:
            why.append(f"low {lo} > high {hi}")
        hint = f" (for no upper bound give {top})" if hi > top else ""
        raise ValidationError(f"{name} must be (low, high) with 0 <= low <= high <= {top}, the values of a "
                              f"{np.dtype(dtype).name} image, got ({lo}, {hi}): {'; '.join(why)}{hint}")
    return lo, hi


def _check_image(image_bgr: object) -> np.ndarray:
    if not isinstance(image_bgr, np.ndarray):
        raise ValidationError(f"image_bgr must be a numpy array, got {type(image_bgr).__name__}")
    if image_bgr.ndim != 3 or image_bgr.shape[2] != 3:
        raise ValidationError(f"image_bgr must have shape (H, W, 3) (BGR), got {image_bgr.shape}")
    if image_bgr.dtype != np.uint8:
        raise ValidationError(f"image_bgr must be uint8 (0-255), got {image_bgr.dtype}")
    if min(image_bgr.shape[:2]) < 3:
        raise ValidationError(f"image_bgr is too small: {image_bgr.shape}")
    return np.ascontiguousarray(image_bgr)


def _fill_holes(blob: np.ndarray) -> np.ndarray:
    """Fill the interior holes of a binary uint8 blob (0/255)."""
    contours, _ = cv2.findContours(blob, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    filled = np.zeros_like(blob)
    cv2.drawContours(filled, contours, -1, 255, thickness=cv2.FILLED)
    return filled


def detect_ball(
    image_bgr: np.ndarray,
    green_band: tuple[int, int] = (2, 100),
    red_band: tuple[int, int] = (150, 255),
    dilate_px: int = 2,
    min_area_px: float = 20.0,
    max_area_px: float = 5000.0,
    *,
    max_elongation: float = 2.0,
    silhouette_margin: int = 30,
    centroid: Literal["silhouette", "mask"] = "silhouette",
) -> Detection:
    """Locate the single red ball in a BGR image.

    Parameters
    ----------
    image_bgr : ndarray, shape (H, W, 3), uint8
        OpenCV BGR image.
    green_band : (int, int)
        Inclusive range of the green channel kept (low green = not the mat):
        ``0 <= low <= high <= 255``.
    red_band : (int, int)
        Inclusive range of the red channel kept (high red), within ``0 .. 255`` as well.
    dilate_px : int
        Radius of the elliptical structuring element [px] (its size is ``2 * dilate_px + 1``);
        0 disables the dilation.
    min_area_px, max_area_px : float
        Plausible area of the ball's blob [px]. A ball of radius ``rb`` seen from distance
        ``d`` with focal length ``f`` [px] covers about ``pi * (f * rb / d)**2`` pixels
        (~160 px for 26 mm at 3 m with f = 824 px).
    max_elongation : float
        Largest ratio of the blob's principal standard deviations (a sphere's image is a
        near-circle; two touching balls give ~2.2).
    silhouette_margin : int
        ``R - max(G, B)`` a pixel needs to count as the ball's (``centroid="silhouette"``).
    centroid : {"silhouette", "mask"}
        Which pixels the centroid is taken over; see the module docstring.

    Returns
    -------
    Detection

    Raises
    ------
    NoBallError
        No blob of plausible size/shape (the message lists rejected red blobs).
    MultipleBallsError
        Two or more (the message says how many and where).
    ValidationError
        Malformed image or parameters.
    """
    img = _check_image(image_bgr)
    g_lo, g_hi = check_band(green_band, "green_band", img.dtype)
    r_lo, r_hi = check_band(red_band, "red_band", img.dtype)
    if isinstance(dilate_px, bool) or not isinstance(dilate_px, (int, np.integer)) or dilate_px < 0:
        raise ValidationError(f"dilate_px must be a non-negative integer, got {dilate_px!r}")
    if dilate_px > MAX_DILATE_PX:
        raise ValidationError(f"dilate_px = {dilate_px} is above the limit of {MAX_DILATE_PX} px (the ball is smaller)")
    min_area = float(min_area_px)
    max_area = positive_float(max_area_px, "max_area_px")
    if not 0 <= min_area <= max_area:
        raise ValidationError(f"need 0 <= min_area_px <= max_area_px, got {min_area_px!r}, {max_area_px!r}")
    max_elong = positive_float(max_elongation, "max_elongation")
    if centroid not in ("silhouette", "mask"):
        raise ValidationError(f"centroid must be 'silhouette' or 'mask', got {centroid!r}")

    blue, green, red = cv2.split(img)
    green_mask = cv2.inRange(green, g_lo, g_hi)  # (H, W) uint8 0/255
    red_mask = cv2.inRange(red, r_lo, r_hi)
    seed = cv2.bitwise_and(green_mask, red_mask)  # product of the binary masks
    if dilate_px:
        kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * int(dilate_px) + 1,) * 2)
        mask = cv2.dilate(seed, kernel)
    else:
        kernel = None
        mask = seed.copy()

    if centroid == "silhouette":
        redness = red.astype(np.int16) - np.maximum(green, blue).astype(np.int16)
        region = np.where(redness >= int(silhouette_margin), np.uint8(255), np.uint8(0))
        region = cv2.bitwise_or(region, seed)
        if kernel is not None:
            region = cv2.morphologyEx(region, cv2.MORPH_CLOSE, kernel)
    else:
        region = cv2.erode(mask, kernel) if kernel is not None else mask.copy()  # closing of seed

    n_labels, labels, stats, _ = cv2.connectedComponentsWithStats(region, connectivity=8)
    # blobs are the regions that contain at least one seed pixel (bright red + low green)
    touched = np.unique(labels[seed > 0])
    touched = touched[touched > 0]

    accepted: list[tuple[BlobCandidate, np.ndarray]] = []
    rejected: list[BlobCandidate] = []
    for lab in touched:
        x, y, w, h, _ = (int(s) for s in stats[lab])
        roi = np.where(labels[y:y + h, x:x + w] == lab, np.uint8(255), np.uint8(0))
        roi = _fill_holes(roi)
        m = cv2.moments(roi, binaryImage=True)
        area = int(round(m["m00"]))
        if area == 0:
            continue
        cu, cv_ = x + m["m10"] / m["m00"], y + m["m01"] / m["m00"]
        # principal standard deviations from the central second moments
        mu20, mu02, mu11 = m["mu20"] / m["m00"], m["mu02"] / m["m00"], m["mu11"] / m["m00"]
        spread = math.hypot(0.5 * (mu20 - mu02), mu11)
        lam1, lam2 = 0.5 * (mu20 + mu02) + spread, 0.5 * (mu20 + mu02) - spread
        elong = math.sqrt(lam1 / lam2) if lam2 > 1e-12 else math.inf
        reason = ""
        if area < min_area:
            reason = f"smaller than min_area_px={min_area:g}"
        elif area > max_area:
            reason = f"larger than max_area_px={max_area:g}"
        elif elong > max_elong:
            reason = f"elongation {elong:.2f} > max_elongation={max_elong:g}"
        cand = BlobCandidate(float(cu), float(cv_), area, (x, y, w, h), float(elong), reason)
        if reason:
            rejected.append(cand)
        else:
            accepted.append((cand, roi))

    if not accepted:
        if rejected:
            rejected.sort(key=lambda c: -c.area_px)
            listed = "; ".join(c.describe() for c in rejected[:5])
            more = f" and {len(rejected) - 5} more" if len(rejected) > 5 else ""
            raise NoBallError(
                f"no ball found: {len(rejected)} red blob(s) of implausible size or shape: {listed}{more}",
                rejected,
            )
        # a grey image (a mono camera, or a colour file saved grey) can hold no red ball at all
        grey = np.array_equal(red, green) and np.array_equal(green, blue)
        raise NoBallError(
            f"no ball found: no pixel has green in {g_lo}-{g_hi} and red in {r_lo}-{r_hi}"
            + ("; the image is grey (its red, green and blue are equal everywhere): the detector needs a colour image"
               if grey else ""), []
        )
    if len(accepted) > 1:
        cands = sorted((c for c, _ in accepted), key=lambda c: -c.area_px)
        listed = "; ".join(c.describe() for c in cands[:5])
        more = f" and {len(cands) - 5} more" if len(cands) > 5 else ""
        raise MultipleBallsError(f"found {len(cands)} balls, expected exactly one: {listed}{more}", cands)

    cand, roi = accepted[0]
    x, y, w, h = cand.bbox
    ball_mask = np.zeros(img.shape[:2], dtype=bool)
    ball_mask[y:y + h, x:x + w] = roi > 0
    return Detection(cand.u, cand.v, cand.area_px, cand.bbox, cand.elongation, mask, ball_mask)
