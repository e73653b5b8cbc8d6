"""The overhead camera: ball detection, calibration, parallax correction, synthetic and MuJoCo frames.

Accuracy targets: the landing point within 5 mm of the truth after calibrating from the mat's
fiducials (clicked with 0.3 px noise) and correcting the ball's parallax; the centroid within
0.6 px of the projected sphere centre (1 px ~ 3.6 mm on the floor for the 3 m camera).
"""

from __future__ import annotations

import json
import math
import os

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import dmpmanifold.tasks.throw.vision.detect as detect
from dmpmanifold.errors import DmpManifoldError, ModelFileError, ValidationError
from dmpmanifold.tasks.throw.vision import (
    Calibration,
    CalibrationError,
    CalibrationFileError,
    DetectionError,
    ImageFileError,
    MatLayout,
    MultipleBallsError,
    NoBallError,
    PinholeCamera,
    RenderingUnavailableError,
    camera_position_from_homography,
    degrade_image,
    detect_ball,
    load_image,
    mat_marker_pixels,
    read_points_csv,
    render_synthetic,
)

# MuJoCo reads MUJOCO_GL once, at its first import; a head-less backend unless the user chose one
os.environ.setdefault("MUJOCO_GL", "egl")

RB = 0.026
CONDITIONS = {
    "clean": {},
    "noise8": {"noise_sigma": 8.0},
    "blur5": {"blur_px": 5},
    "gain0.7": {"gain": 0.7},
    "gain1.3": {"gain": 1.3},
    "gradient": {"gradient": 0.3, "gradient_angle_rad": 0.6},
    "combined": {"noise_sigma": 8.0, "blur_px": 5, "gain": 0.8, "gradient": 0.25, "offset": 5.0, "distractors": 8},
}


def ball_positions(n: int, seed: int) -> np.ndarray:
    """Random floor points on the mat, clear of its edges, shape (n, 2) [m]."""
    rng = np.random.default_rng(seed)
    return np.column_stack([rng.uniform(0.45, 2.05, n), rng.uniform(-1.05, 1.05, n)])


def clicked_calibration(camera: PinholeCamera, seed: int = 0, click_sigma_px: float = 0.3) -> Calibration:
    """A calibration from the mat fiducials as a person would click them (noisy), camera centre
    recovered from the homography and the intrinsics."""
    px, fl = mat_marker_pixels(camera)
    rng = np.random.default_rng(seed)
    return Calibration.from_points(px + rng.normal(0.0, click_sigma_px, px.shape), fl, camera_matrix=camera.camera_matrix)


@pytest.fixture(scope="module")
def camera() -> PinholeCamera:
    return PinholeCamera.overhead()


@pytest.fixture(scope="module")
def calibration(camera: PinholeCamera) -> Calibration:
    return clicked_calibration(camera)


# ---------------------------------------------------------------------------------------------
# accuracy on synthetic frames
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("condition", list(CONDITIONS))
def test_landing_within_5mm_on_synthetic_frames(condition: str, camera: PinholeCamera, calibration: Calibration) -> None:
    kw = CONDITIONS[condition]
    pts = ball_positions(8, seed=11)
    px_err, mm_err = [], []
    for i, p in enumerate(pts):
        frame = render_synthetic(p, camera, seed=100 + i, **kw)
        det = detect_ball(frame.image)
        px_err.append(math.dist(det.pixel, frame.ball_pixel_px))
        mm_err.append(1000 * math.dist(calibration.contact_point(det.pixel), p))
    # measured (seeded): mean 0.9-1.5 mm, max 1.7-2.6 mm; centroid 0.12-0.27 px mean
    assert max(mm_err) < 5.0, (condition, mm_err)
    assert np.mean(mm_err) < 2.5, (condition, mm_err)
    assert max(px_err) < 1.0, (condition, px_err)  # worst seen: 0.8 px, ball on a black fiducial + blur
    assert np.mean(px_err) < 0.35, (condition, px_err)


def test_landing_radius_and_angle(camera: PinholeCamera, calibration: Calibration) -> None:
    p = np.array([1.3, -0.55])
    det = detect_ball(render_synthetic(p, camera).image)
    r, alpha = calibration.landing_from_pixel(det.pixel)
    assert isinstance(r, float) and isinstance(alpha, float)
    assert r == pytest.approx(math.hypot(*p), abs=0.005)
    assert alpha == pytest.approx(math.atan2(p[1], p[0]), abs=0.005 / r)


def test_parallax_correction_is_needed_and_sufficient(camera: PinholeCamera, calibration: Calibration) -> None:
    # far from the camera's nadir (1.25, 0) the uncorrected floor point is pushed outward by
    # ~ d * rb / (H - rb): ~10 mm at 1.1 m
    p = np.array([0.5, 0.85])
    det = detect_ball(render_synthetic(p, camera).image)
    raw = calibration.contact_point(det.pixel, parallax=False)
    fixed = calibration.contact_point(det.pixel)
    assert 1000 * math.dist(raw, p) > 7.0
    assert 1000 * math.dist(fixed, p) < 2.5
    nadir = camera.position_m[:2]
    # the raw point lies outward along the ray from the nadir
    assert np.linalg.norm(raw - nadir) > np.linalg.norm(fixed - nadir)


def test_parallax_formula_is_exact_for_exact_geometry() -> None:
    # a tilted, off-centre camera: the correction must hold for any camera centre, not just overhead
    cam = PinholeCamera.look_at((0.1, 1.6, 2.6), (1.3, 0.0, 0.0), fovy_rad=math.radians(55))
    grid = np.array([[x, y] for x in (0.4, 1.0, 1.6, 2.1) for y in (-1.0, 0.0, 1.0)])
    cal = Calibration.from_points(cam.project(np.column_stack([grid, np.zeros(len(grid))])), grid,
                                  camera_position_m=cam.position_m)
    balls = ball_positions(20, seed=3)
    uv = cam.project(np.column_stack([balls, np.full(len(balls), RB)]))  # image of the centres
    np.testing.assert_allclose(cal.contact_point(uv), balls, atol=1e-8)
    r, a = cal.landing_from_pixel(uv)
    np.testing.assert_allclose(r, np.hypot(balls[:, 0], balls[:, 1]), atol=1e-8)
    np.testing.assert_allclose(a, np.arctan2(balls[:, 1], balls[:, 0]), atol=1e-8)


def test_tilted_camera_frames_within_5mm() -> None:
    cam = PinholeCamera.look_at((0.6, 1.4, 2.8), (1.25, 0.0, 0.0), fovy_rad=math.radians(55))
    cal = clicked_calibration(cam, seed=5)
    assert cal.camera_position_m == pytest.approx(cam.position_m, abs=0.05)
    for i, p in enumerate(ball_positions(6, seed=21)):
        frame = render_synthetic(p, cam, noise_sigma=6.0, seed=i)
        det = detect_ball(frame.image)
        assert 1000 * math.dist(cal.contact_point(det.pixel), p) < 5.0


def test_silhouette_centroid_beats_the_bare_band_pass_mask(camera: PinholeCamera) -> None:
    # the paper's mask keeps only the brightly lit cap, which leans towards the light
    sil, bare = [], []
    for i, p in enumerate(ball_positions(6, seed=2)):
        frame = render_synthetic(p, camera, gain=0.8, seed=i)
        sil.append(math.dist(detect_ball(frame.image).pixel, frame.ball_pixel_px))
        bare.append(math.dist(detect_ball(frame.image, centroid="mask").pixel, frame.ball_pixel_px))
    assert np.mean(sil) < 0.3 < 1.0 < np.mean(bare)


def test_detection_fields(camera: PinholeCamera) -> None:
    frame = render_synthetic((1.1, 0.2), camera)
    det = detect_ball(frame.image)
    expected_area = math.pi * (camera.focal_px * RB / 3.0) ** 2
    assert 0.8 * expected_area < det.area_px < 1.2 * expected_area
    x, y, w, h = det.bbox
    assert x <= det.u <= x + w and y <= det.v <= y + h
    assert det.mask.shape == frame.image.shape[:2] and det.mask.dtype == np.uint8
    assert det.ball_mask.sum() == det.area_px
    assert det.elongation < 1.2
    assert det.mask[int(round(det.v)), int(round(det.u))] == 255


def test_custom_mat_extent() -> None:
    # a smaller mat (the paper's room allowed r in 0.8-1.6 m, +-27 deg) seen from lower down
    mat = MatLayout(x_range_m=(0.7, 1.7), y_range_m=(-0.8, 0.8), arc_radii_m=(0.8, 1.0, 1.2, 1.4, 1.6))
    cam = PinholeCamera.overhead(2.2, mat.centre_xy_m)
    px, fl = mat_marker_pixels(cam, mat)
    assert len(px) == 13 and np.all((fl[:, 0] > 0.7) & (fl[:, 0] < 1.7) & (np.abs(fl[:, 1]) < 0.8))
    cal = Calibration.from_points(px, fl, camera_position_m=cam.position_m)
    p = np.array([1.5, -0.6])
    det = detect_ball(render_synthetic(p, cam, mat, noise_sigma=8.0, seed=2).image)
    assert 1000 * math.dist(cal.contact_point(det.pixel), p) < 5.0


def test_distractors_are_ignored(camera: PinholeCamera, calibration: Calibration) -> None:
    p = np.array([1.6, 0.4])
    frame = render_synthetic(p, camera, distractors=25, seed=7)
    det = detect_ball(frame.image)
    assert 1000 * math.dist(calibration.contact_point(det.pixel), p) < 5.0


# ---------------------------------------------------------------------------------------------
# none / several / implausible blobs
# ---------------------------------------------------------------------------------------------


def test_no_ball(camera: PinholeCamera) -> None:
    frame = render_synthetic(None, camera, distractors=10, noise_sigma=8.0, seed=1)
    with pytest.raises(NoBallError, match="no ball") as info:
        detect_ball(frame.image)
    assert isinstance(info.value, DetectionError)
    assert isinstance(info.value, DmpManifoldError) and isinstance(info.value, ValueError)


def test_a_grey_image_is_said_to_be_grey(camera: PinholeCamera) -> None:
    """A grey frame (a mono camera, a file saved grey) only said "no pixel has green in 2-100
    and red in 150-255", as for a colour frame without the ball."""
    frame = render_synthetic((1.25, 0.0), camera)
    grey = cv2.cvtColor(cv2.cvtColor(frame.image, cv2.COLOR_BGR2GRAY), cv2.COLOR_GRAY2BGR)
    with pytest.raises(NoBallError, match=r"no pixel has green .*; the image is grey .*needs a colour image"):
        detect_ball(grey)
    without_ball = render_synthetic(None, camera, noise_sigma=8.0, seed=1).image
    with pytest.raises(NoBallError) as info:
        detect_ball(without_ball)
    assert "grey" not in str(info.value)


@pytest.mark.parametrize("n", [2, 3])
def test_several_balls(n: int, camera: PinholeCamera) -> None:
    balls = np.array([[0.8, -0.5], [1.7, 0.6], [1.2, 0.9]])[:n]
    frame = render_synthetic(balls, camera)
    with pytest.raises(MultipleBallsError, match=f"found {n} balls") as info:
        detect_ball(frame.image)
    err = info.value
    assert err.count == n
    found = np.array([[c.u, c.v] for c in err.candidates])
    for truth in frame.ball_pixels_px:  # each ball reported where it is
        assert np.min(np.linalg.norm(found - truth, axis=1)) < 0.6


def test_implausible_blobs_are_rejected_with_reasons(camera: PinholeCamera) -> None:
    image = render_synthetic(None, camera).image.copy()
    cv2.circle(image, (100, 100), 1, (30, 30, 230), -1)  # a red speck: ~5 px
    cv2.circle(image, (500, 400), 60, (30, 30, 230), -1)  # a red plate: ~11000 px
    with pytest.raises(NoBallError) as info:
        detect_ball(image)
    reasons = sorted(c.reason.split()[0] for c in info.value.rejected)
    assert reasons == ["larger", "smaller"]
    assert "2 red blob(s)" in str(info.value)
    # a real ball beside them is still found
    frame = render_synthetic((1.25, 0.0), camera)
    image = frame.image.copy()
    cv2.circle(image, (100, 100), 1, (30, 30, 230), -1)
    det = detect_ball(image)
    assert math.dist(det.pixel, frame.ball_pixel_px) < 0.6


def test_touching_balls_are_not_one_ball(camera: PinholeCamera) -> None:
    frame = render_synthetic([[1.2, 0.0], [1.2, 2 * RB]], camera)
    with pytest.raises(DetectionError):
        detect_ball(frame.image)


def test_detect_ball_validates_input(camera: PinholeCamera) -> None:
    image = render_synthetic((1.0, 0.0), camera).image
    with pytest.raises(ValidationError, match="uint8"):
        detect_ball(image.astype(np.float32))
    with pytest.raises(ValidationError, match="shape"):
        detect_ball(image[..., 0])
    with pytest.raises(ValidationError, match="numpy array"):
        detect_ball(image.tolist())
    with pytest.raises(ValidationError, match="green_band"):
        detect_ball(image, green_band=(100, 2))
    with pytest.raises(ValidationError, match="min_area_px"):
        detect_ball(image, min_area_px=50, max_area_px=10)
    # the full 8-bit range is a band; the paper's red bound of 300 is written 255
    assert detect_ball(image, red_band=(150, 255)).pixel == detect_ball(image).pixel
    assert detect.check_band((0, 255), "green_band") == (0, 255) and detect.check_band([7, 7], "red_band") == (7, 7)


@pytest.mark.parametrize("band,why", [
    ((0, 300), "high 300 is outside 0 .. 255 (for no upper bound give 255)"),
    ((150, 256), "high 256 is outside 0 .. 255 (for no upper bound give 255)"),
    ((-1, 100), "low -1 is outside 0 .. 255"),
    ((100, 2), "low 100 > high 2"),
    ((300, 200), "low 300 is outside 0 .. 255; low 300 > high 200"),
])
@pytest.mark.parametrize("name", ["green_band", "red_band"])
def test_a_band_outside_the_images_values_is_refused(camera: PinholeCamera, band, why, name) -> None:
    image = render_synthetic((1.0, 0.0), camera).image
    with pytest.raises(ValidationError) as exc:
        detect_ball(image, **{name: band})
    assert str(exc.value) == (f"{name} must be (low, high) with 0 <= low <= high <= 255, the values of a uint8 image, "
                              f"got {band}: {why}")


@pytest.mark.parametrize("band,why", [
    ((2.7, 100), "low 2.7 is not an integer"),
    ((2, 99.5), "high 99.5 is not an integer"),
    ((True, 100), "low True is a bool"),
    ((2, np.True_), "high True is a bool"),
    (("2", "100"), "low '2' is not an integer"),
    ((np.float64(2.5), 100), "low 2.5 is not an integer"),
    ((float("inf"), 100), "low inf is not an integer"),  # was an OverflowError from int()
    ((float("nan"), 100), "low nan is not an integer"),
])
def test_a_band_bound_that_is_not_an_integer_is_refused_not_truncated(band, why) -> None:
    # int() made 2.7 a 2 and True a 1: the band kept other pixels than the ones asked for
    with pytest.raises(ValidationError) as exc:
        detect.check_band(band, "green_band")
    assert str(exc.value) == f"green_band must be a pair of integers (low, high), got {band!r}: {why}"


def test_an_integral_band_bound_is_taken_as_its_integer(camera: PinholeCamera) -> None:
    assert detect.check_band((2.0, np.float64(100.0)), "green_band") == (2, 100)
    assert detect.check_band(np.array([150.0, 255.0]), "red_band") == (150, 255)
    assert detect.check_band((np.uint8(2), np.int64(100)), "green_band") == (2, 100)
    assert all(type(v) is int for v in detect.check_band(np.array([2, 100]), "green_band"))
    image = render_synthetic((1.0, 0.0), camera).image
    a, b = detect_ball(image, green_band=(2.0, 100.0)), detect_ball(image, green_band=(2, 100))
    assert a.pixel == b.pixel and a.area_px == b.area_px


# ---------------------------------------------------------------------------------------------
# image files
# ---------------------------------------------------------------------------------------------


def test_load_image(tmp_path, camera: PinholeCamera) -> None:
    frame = render_synthetic((1.4, -0.3), camera)
    path = tmp_path / "frame.png"
    assert cv2.imwrite(str(path), frame.image)
    np.testing.assert_array_equal(load_image(path), frame.image)
    with pytest.raises(ImageFileError, match="does not exist"):
        load_image(tmp_path / "missing.png")
    with pytest.raises(ImageFileError, match="not a file"):
        load_image(tmp_path)
    bad = tmp_path / "bad.png"
    bad.write_bytes(b"\x89PNG\r\n\x1a\n truncated")
    with pytest.raises(ImageFileError, match="cannot decode"):
        load_image(bad)
    empty = tmp_path / "empty.jpg"
    empty.write_bytes(b"")
    with pytest.raises(ImageFileError):
        load_image(empty)


# ---------------------------------------------------------------------------------------------
# calibration
# ---------------------------------------------------------------------------------------------


def test_calibration_fit_and_mapping(camera: PinholeCamera) -> None:
    px, fl = mat_marker_pixels(camera)
    assert len(px) == 13
    cal = Calibration.from_points(px, fl)
    assert cal.reprojection_rms_px < 1e-4 and cal.floor_rms_m < 1e-6
    assert cal.camera_position_m is None
    np.testing.assert_allclose(cal.pixel_to_floor(px), fl, atol=1e-6)
    np.testing.assert_allclose(cal.floor_to_pixel(fl[0]), px[0], atol=1e-4)
    assert cal.pixel_to_floor(px[0]).shape == (2,)
    # homography = inverse of the camera's floor -> image map, up to scale
    G = np.linalg.inv(camera.floor_homography())
    np.testing.assert_allclose(cal.homography, G / G[2, 2], rtol=1e-6, atol=1e-9)


def test_camera_position_from_homography(camera: PinholeCamera) -> None:
    for cam in (camera, PinholeCamera.look_at((0.2, -1.3, 2.5), (1.2, 0.1, 0.0), fovy_rad=math.radians(60))):
        px, fl = mat_marker_pixels(cam)
        cal = Calibration.from_points(px, fl)
        c = camera_position_from_homography(cal.homography, cam.camera_matrix, fl.mean(axis=0))
        np.testing.assert_allclose(c, cam.position_m, atol=1e-6)
    # with clicking noise the centre is still good to a few cm, which moves the landing < 0.5 mm
    cal = clicked_calibration(camera, seed=9)
    assert cal.camera_position_m == pytest.approx(camera.position_m, abs=0.03)


@settings(max_examples=40, deadline=None)
@given(
    height=st.floats(1.5, 4.0),
    cx=st.floats(0.8, 1.7),
    cy=st.floats(-0.6, 0.6),
    tx=st.floats(1.0, 1.5),
    ty=st.floats(-0.2, 0.2),
    bx=st.floats(0.5, 2.0),
    by=st.floats(-1.0, 1.0),
)
def test_contact_point_property(height, cx, cy, tx, ty, bx, by) -> None:
    cam = PinholeCamera.look_at((cx, cy, height), (tx, ty, 0.0), fovy_rad=math.radians(80))
    grid = np.array([[x, y] for x in (0.5, 1.2, 2.0) for y in (-0.9, 0.0, 0.9)])
    cal = Calibration.from_points(cam.project(np.column_stack([grid, np.zeros(9)])), grid,
                                  camera_matrix=cam.camera_matrix)
    uv = cam.project([bx, by, RB])
    np.testing.assert_allclose(cal.contact_point(uv), [bx, by], atol=1e-6)


def test_calibration_refuses_bad_points() -> None:
    sq = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    with pytest.raises(CalibrationError, match="at least 4"):
        Calibration.from_points(sq[:3], sq[:3])
    with pytest.raises(CalibrationError, match="4 pixel points but 3"):
        Calibration.from_points(sq, sq[:3])
    line = np.column_stack([np.arange(5.0), 2 * np.arange(5.0)])
    with pytest.raises(CalibrationError, match="one line"):
        Calibration.from_points(line, line)
    with pytest.raises(CalibrationError, match="NaN"):
        Calibration.from_points(np.where(sq == 1, np.nan, sq), sq)
    with pytest.raises(CalibrationError, match="above the floor"):
        Calibration.from_points(sq * 100, sq, camera_position_m=(0.5, 0.5, -1.0))
    assert issubclass(CalibrationError, ValueError)


def test_contact_point_needs_camera_position(camera: PinholeCamera) -> None:
    px, fl = mat_marker_pixels(camera)
    cal = Calibration.from_points(px, fl)
    with pytest.raises(ValidationError, match="camera_position_m"):
        cal.contact_point(px[0])
    np.testing.assert_allclose(cal.contact_point(px[0], parallax=False), fl[0], atol=1e-6)


def test_calibration_json_round_trip(tmp_path, calibration: Calibration) -> None:
    path = calibration.save(tmp_path / "sub" / "cal.json")
    record = json.loads(path.read_text())
    assert record["format"] == "dmpmanifold-calibration" and record["format_version"] == 1
    assert set(record) >= {"homography", "points", "reprojection_rms_px", "camera_position_m"}
    assert set(record["points"][0]) == {"u_px", "v_px", "x_m", "y_m"}
    loaded = Calibration.load(path)
    np.testing.assert_allclose(loaded.homography, calibration.homography, rtol=1e-15)
    np.testing.assert_array_equal(loaded.points_px, calibration.points_px)
    np.testing.assert_array_equal(loaded.camera_position_m, calibration.camera_position_m)
    assert loaded.reprojection_rms_px == pytest.approx(calibration.reprojection_rms_px, rel=1e-12)
    uv = np.array([[321.5, 222.25], [600.0, 100.0]])
    np.testing.assert_allclose(loaded.contact_point(uv), calibration.contact_point(uv), rtol=1e-14)
    assert not list(tmp_path.glob("sub/.cal.json*"))  # no temporary file left behind


@pytest.mark.parametrize(
    "edit, message",
    [
        (lambda r: r.update(format_version=2), "format_version 2"),
        (lambda r: r.update(format_version="1"), "format_version '1'"),
        (lambda r: r.update(format="something-else"), "not a dmpmanifold calibration"),
        (lambda r: r.pop("homography"), "homography"),
        (lambda r: r.update(homography=[[1, 0, 0], [0, 1, 0]]), "3x3"),
        (lambda r: r.update(homography=[[1, 0, 0], [0, 1, 0], [0, 0, 0]]), "singular"),
        (lambda r: r.update(homography=[[1, 2, 0], [2, 4, 0], [0, 0, 1]]), "singular"),
        (lambda r: r.update(homography=[["a", 0, 0], [0, 1, 0], [0, 0, 1]]), "numeric|real numbers"),
        (lambda r: r.update(points=r["points"][:3]), "at least 4"),
        (lambda r: r["points"][0].pop("x_m"), "points\\[0\\]"),
        (lambda r: r.update(camera_position_m=[1.0, 2.0]), "camera_position_m"),
        (lambda r: r.update(camera_position_m=[1.0, 0.0, -3.0]), "above the floor"),
    ],
)
def test_calibration_file_errors(tmp_path, calibration: Calibration, edit, message: str) -> None:
    record = calibration.to_dict()
    edit(record)
    path = tmp_path / "cal.json"
    path.write_text(json.dumps(record))
    with pytest.raises(CalibrationFileError, match=message):
        Calibration.load(path)


def test_calibration_file_not_json_or_missing(tmp_path, calibration: Calibration) -> None:
    path = calibration.save(tmp_path / "cal.json")
    path.write_text(path.read_text()[:50])  # truncated
    with pytest.raises(CalibrationFileError, match="not valid JSON"):
        Calibration.load(path)
    path.write_text("[1, 2, 3]")
    with pytest.raises(CalibrationFileError, match="not a dmpmanifold calibration"):
        Calibration.load(path)
    with pytest.raises(CalibrationFileError, match="does not exist"):
        Calibration.load(tmp_path / "nope.json")
    assert issubclass(CalibrationFileError, ModelFileError)


def test_points_csv(tmp_path, camera: PinholeCamera) -> None:
    px, fl = mat_marker_pixels(camera)
    path = tmp_path / "marks.csv"
    rows = ["x_m,y_m,u_px,v_px,label"] + [f"{x},{y},{u},{v},m{i}" for i, ((u, v), (x, y)) in enumerate(zip(px, fl))]
    path.write_text("\n".join(rows) + "\n\n")
    got_px, got_fl = read_points_csv(path)
    np.testing.assert_allclose(got_px, px)
    np.testing.assert_allclose(got_fl, fl)
    cal = Calibration.from_csv(path, camera_position_m=camera.position_m)
    assert cal.reprojection_rms_px < 1e-4
    (tmp_path / "nocol.csv").write_text("u_px,v_px,x_m\n1,2,3\n")
    with pytest.raises(CalibrationError, match="y_m"):
        read_points_csv(tmp_path / "nocol.csv")
    (tmp_path / "text.csv").write_text("u_px,v_px,x_m,y_m\n1,2,3,abc\n")
    with pytest.raises(CalibrationError, match="line 2"):
        read_points_csv(tmp_path / "text.csv")
    # floor points in millimetres in metre columns
    (tmp_path / "mm.csv").write_text("u_px,v_px,x_m,y_m\n1,2,0.8,0.1\n3,4,2000,100\n")
    with pytest.raises(CalibrationError, match=r"line 3: floor point \(2000, 100\) m .*implausible in m"):
        read_points_csv(tmp_path / "mm.csv")


# ---------------------------------------------------------------------------------------------
# MuJoCo-rendered frames
# ---------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def mujoco_scene():
    # no pytest.importorskip("mujoco") here: importing mujoco before MUJOCO_GL is chosen would
    # select the GLFW backend, which needs a display; MujocoTestScene picks EGL/OSMesa first
    from dmpmanifold.tasks.throw.vision import MujocoTestScene

    try:
        scene = MujocoTestScene()
    except RenderingUnavailableError as exc:
        pytest.skip(f"MuJoCo off-screen rendering unavailable: {exc}")
    yield scene
    scene.close()


def test_mujoco_frames_within_5mm(mujoco_scene) -> None:
    cam = mujoco_scene.camera
    cal = clicked_calibration(cam, seed=4)
    for i, p in enumerate(ball_positions(6, seed=31)):
        image = mujoco_scene.render(p)
        assert image.shape == (600, 800, 3) and image.dtype == np.uint8
        for degraded in (image, degrade_image(image, noise_sigma=8.0, blur_px=5, gain=0.8, gradient=0.2, seed=i)):
            det = detect_ball(degraded)
            # the fovy-derived camera must reproduce MuJoCo's projection to sub-pixel
            assert math.dist(det.pixel, cam.project([p[0], p[1], RB])) < 0.6
            assert 1000 * math.dist(cal.contact_point(det.pixel), p) < 5.0


def test_mujoco_frame_without_ball(mujoco_scene) -> None:
    with pytest.raises(NoBallError):
        detect_ball(mujoco_scene.render(None))


# ---------------------------------------------------------------------------------------------
# CLI
# ---------------------------------------------------------------------------------------------


@pytest.fixture()
def cli_main(monkeypatch):
    import dmpmanifold.cli as cli

    if "detect_landing" not in cli.SUBCOMMANDS:  # until the registry lists it
        monkeypatch.setattr(cli, "SUBCOMMANDS", tuple(cli.SUBCOMMANDS) + ("detect_landing",))
    return cli.main


@pytest.fixture()
def marks_csv(tmp_path, camera: PinholeCamera):
    px, fl = mat_marker_pixels(camera)
    path = tmp_path / "marks.csv"
    path.write_text("u_px,v_px,x_m,y_m\n" + "".join(f"{u},{v},{x},{y}\n" for (u, v), (x, y) in zip(px, fl)))
    return path


def _png(tmp_path, name: str, image: np.ndarray):
    path = tmp_path / name
    assert cv2.imwrite(str(path), image)
    return path


def test_cli_calibrate_and_detect(tmp_path, capsys, cli_main, camera: PinholeCamera, marks_csv) -> None:
    cal = tmp_path / "cal.json"
    x, y, z = camera.position_m
    assert cli_main(["detect-landing", "--calibrate", str(marks_csv), "--camera-position-m",
                     str(x), str(y), str(z), "--out", str(cal)]) == 0
    assert "13 points" in capsys.readouterr().out
    assert Calibration.load(cal).camera_position_m == pytest.approx(camera.position_m)

    p = np.array([1.45, 0.62])
    image = _png(tmp_path, "ball.png", render_synthetic(p, camera, noise_sigma=5.0, seed=3).image)
    assert cli_main(["detect-landing", str(image), "--calibration", str(cal), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert len(out["pixel"]) == 2 and out["area_px"] > 50
    landing = out["landing"]
    assert 1000 * math.hypot(landing["x_m"] - p[0], landing["y_m"] - p[1]) < 5.0
    assert landing["r_m"] == pytest.approx(math.hypot(*p), abs=0.005)
    assert landing["alpha_deg"] == pytest.approx(math.degrees(math.atan2(p[1], p[0])), abs=0.3)
    assert landing["parallax_corrected"] is True

    assert cli_main(["detect-landing", str(image)]) == 0  # text, no calibration: pixel only
    text = capsys.readouterr().out
    assert text.startswith("ball at pixel") and "landing" not in text
    assert cli_main(["detect-landing", str(image), "--calibration", str(cal)]) == 0
    assert "alpha =" in capsys.readouterr().out


def test_cli_camera_from_intrinsics(tmp_path, capsys, cli_main, camera: PinholeCamera, marks_csv) -> None:
    K = camera.camera_matrix
    cal = tmp_path / "cal.json"
    args = ["detect-landing", "--calibrate", str(marks_csv), "--camera-matrix-px",
            *(str(v) for v in (K[0, 0], K[1, 1], K[0, 2], K[1, 2])), "--out", str(cal), "--json"]
    assert cli_main(args) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["camera_position_m"] == pytest.approx(camera.position_m.tolist(), abs=1e-6)


def _assert_exit_2(cli_main, capsys, args, needle: str) -> None:
    assert cli_main(args) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("dmpmanifold detect-landing: error:") and "\n" not in err
    assert needle in err, err


def test_cli_errors(tmp_path, capsys, cli_main, camera: PinholeCamera, marks_csv) -> None:
    none = _png(tmp_path, "none.png", render_synthetic(None, camera).image)
    two = _png(tmp_path, "two.png", render_synthetic([[0.9, 0.3], [1.8, -0.4]], camera).image)
    junk = tmp_path / "junk.png"
    junk.write_bytes(b"not an image at all")
    _assert_exit_2(cli_main, capsys, ["detect-landing", str(none)], "no ball")
    _assert_exit_2(cli_main, capsys, ["detect-landing", str(two), "--json"], "found 2 balls")
    _assert_exit_2(cli_main, capsys, ["detect-landing", str(junk)], "cannot decode")
    _assert_exit_2(cli_main, capsys, ["detect-landing", str(tmp_path / "missing.png")], "does not exist")
    _assert_exit_2(cli_main, capsys, ["detect-landing"], "give an IMAGE")
    _assert_exit_2(cli_main, capsys, ["detect-landing", "--calibrate", str(marks_csv)], "--out")
    bad_cal = tmp_path / "bad.json"
    bad_cal.write_text('{"format": "dmpmanifold-calibration", "format_version": 7}')
    one = _png(tmp_path, "one.png", render_synthetic((1.2, 0.1), camera).image)
    _assert_exit_2(cli_main, capsys, ["detect-landing", str(one), "--calibration", str(bad_cal)], "format_version 7")
    # a calibration without the camera centre: refuse to silently skip the parallax correction
    nocam = tmp_path / "nocam.json"
    assert cli_main(["detect-landing", "--calibrate", str(marks_csv), "--out", str(nocam)]) == 0
    out = capsys.readouterr().out
    assert "camera position unknown (no --camera-position-m or --camera-matrix-px given): detect with --no-parallax" \
        in out and "unknown m" not in out
    _assert_exit_2(cli_main, capsys, ["detect-landing", str(one), "--calibration", str(nocam)],
                   f"--calibration {nocam} has no camera position, needed for the ball's parallax correction: "
                   "recalibrate with --camera-position-m or --camera-matrix-px, or pass --no-parallax")
    assert cli_main(["detect-landing", str(one), "--calibration", str(nocam), "--no-parallax", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["landing"]["parallax_corrected"] is False


def test_cli_refuses_a_band_outside_0_255_by_its_flag(tmp_path, capsys, cli_main, camera: PinholeCamera, marks_csv,
                                                     monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)
    _png(tmp_path, "one.png", render_synthetic((1.2, 0.1), camera).image)
    _assert_exit_2(cli_main, capsys, ["detect-landing", "one.png", "--green-band", "0", "300"],
                   "--green-band must be (low, high) with 0 <= low <= high <= 255, the values of a uint8 image, "
                   "got (0, 300): high 300 is outside 0 .. 255 (for no upper bound give 255)")
    _assert_exit_2(cli_main, capsys, ["detect-landing", "one.png", "--red-band", "200", "150"],
                   "--red-band must be (low, high) with 0 <= low <= high <= 255, the values of a uint8 image, "
                   "got (200, 150): low 200 > high 150")
    # a bound is an integer on the command line too (argparse's int refuses the rest by the flag)
    _assert_exit_2(cli_main, capsys, ["detect-landing", "one.png", "--green-band", "2.7", "100"],
                   "argument --green-band: invalid int value: '2.7'")
    # refused before the calibration is fitted or written
    cal = "cal.json"
    _assert_exit_2(cli_main, capsys, ["detect-landing", "one.png", "--calibrate", "marks.csv", "--out", cal,
                                      "--no-parallax", "--red-band", "150", "300"], "--red-band")
    assert not (tmp_path / cal).exists()
    assert cli_main(["detect-landing", "one.png", "--green-band", "0", "100", "--red-band", "150", "255", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["pixel"]


def test_cli_calibrate_with_an_image_writes_the_calibration_only_if_all_worked(tmp_path, capsys, cli_main,
                                                                              camera: PinholeCamera, marks_csv) -> None:
    one = _png(tmp_path, "one.png", render_synthetic((1.2, 0.1), camera).image)
    none = _png(tmp_path, "none.png", render_synthetic(None, camera).image)
    cal = tmp_path / "c5.json"
    # no camera position and no --no-parallax: refused before anything is written
    _assert_exit_2(cli_main, capsys, ["detect-landing", str(one), "--calibrate", str(marks_csv), "--out", str(cal)],
                   "gives no camera position, needed for the ball's parallax correction: add --camera-position-m "
                   "X Y Z or --camera-matrix-px FX FY CX CY, or pass --no-parallax")
    assert not cal.exists()
    x, y, z = camera.position_m
    cam = ["--camera-position-m", str(x), str(y), str(z)]
    # an image without a ball: the command fails, and the calibration is not left behind either
    _assert_exit_2(cli_main, capsys, ["detect-landing", str(none), "--calibrate", str(marks_csv), "--out", str(cal),
                                      *cam], "no ball")
    assert not cal.exists()
    assert cli_main(["detect-landing", str(one), "--calibrate", str(marks_csv), "--out", str(cal), *cam,
                     "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["landing"]["parallax_corrected"] is True
    assert Calibration.load(cal).camera_position_m == pytest.approx(camera.position_m)
    nocam = tmp_path / "c6.json"
    assert cli_main(["detect-landing", str(one), "--calibrate", str(marks_csv), "--out", str(nocam),
                     "--no-parallax", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["landing"]["parallax_corrected"] is False
    assert Calibration.load(nocam).camera_position_m is None


@pytest.mark.parametrize("ext", [".png", ".jpg", ".bmp"])
def test_image_header_size_reads_real_encodings(ext):
    ok, buf = cv2.imencode(ext, np.zeros((23, 37, 3), np.uint8))
    assert ok and detect.image_header_size(buf.tobytes()) == (37, 23)


def test_an_image_declaring_too_many_pixels_is_refused_before_decoding(tmp_path, monkeypatch):
    ok, buf = cv2.imencode(".jpg", np.zeros((300, 400, 3), np.uint8))
    (tmp_path / "f.jpg").write_bytes(buf.tobytes())
    monkeypatch.setattr(detect, "MAX_IMAGE_PIXELS", 100_000)
    monkeypatch.setattr(detect.cv2, "imdecode", lambda *a: pytest.fail("decoded anyway"))
    with pytest.raises(detect.ImageFileError, match=r"declares 400 x 300 = 120,000 pixels"):
        detect.load_image(tmp_path / "f.jpg")


def test_cli_refuses_an_image_of_another_size_than_the_calibration(tmp_path, capsys, cli_main,
                                                                    camera: PinholeCamera, marks_csv) -> None:
    # the same camera at another resolution: a homography of 800 x 600 px put a ball at
    # (1.0, 0.2) m of a 1600 x 1200 frame at (-0.33, -1.04) m, behind the robot, with exit 0
    x, y, z = camera.position_m
    cam = ["--camera-position-m", str(x), str(y), str(z)]
    p = (1.0, 0.2)
    same = _png(tmp_path, "same.png", render_synthetic(p, camera).image)
    big = _png(tmp_path, "big.png", render_synthetic(p, PinholeCamera.overhead(width_px=1600, height_px=1200)).image)
    small = _png(tmp_path, "small.png", render_synthetic(p, PinholeCamera.overhead(width_px=400, height_px=300)).image)
    sized = tmp_path / "sized.json"
    assert cli_main(["detect-landing", "--calibrate", str(marks_csv), *cam, "--image-size-px", "800", "600",
                     "--out", str(sized)]) == 0
    assert "images of 800 x 600 px" in capsys.readouterr().out
    assert Calibration.load(sized).image_size_px == (800, 600)
    _assert_exit_2(cli_main, capsys, ["detect-landing", str(big), "--calibration", str(sized)],
                   "is 1600 x 1200 px but the calibration was made on 800 x 600 px images")
    _assert_exit_2(cli_main, capsys, ["detect-landing", str(small), "--calibration", str(sized)],
                   "is 400 x 300 px but the calibration was made on 800 x 600 px images")
    assert cli_main(["detect-landing", str(same), "--calibration", str(sized), "--json"]) == 0
    landing = json.loads(capsys.readouterr().out)["landing"]
    assert 1000 * math.hypot(landing["x_m"] - p[0], landing["y_m"] - p[1]) < 5.0
    # a calibration without the size (an older file): an image the marks do not fit in is refused
    unsized = tmp_path / "unsized.json"
    assert cli_main(["detect-landing", "--calibrate", str(marks_csv), *cam, "--out", str(unsized)]) == 0
    assert "image size unknown" in capsys.readouterr().out
    record = json.loads(unsized.read_text())
    del record["image_size_px"]
    unsized.write_text(json.dumps(record))
    assert Calibration.load(unsized).image_size_px is None
    _assert_exit_2(cli_main, capsys, ["detect-landing", str(small), "--calibration", str(unsized)],
                   "is 400 x 300 px but the calibration's marks reach pixel (u, v)")
    assert cli_main(["detect-landing", str(same), "--calibration", str(unsized)]) == 0
    capsys.readouterr()
    # --calibrate with an IMAGE stores that image's size; a disagreeing --image-size-px is refused
    from_image = tmp_path / "from_image.json"
    assert cli_main(["detect-landing", str(same), "--calibrate", str(marks_csv), *cam, "--out", str(from_image)]) == 0
    assert Calibration.load(from_image).image_size_px == (800, 600)
    capsys.readouterr()
    _assert_exit_2(cli_main, capsys, ["detect-landing", str(big), "--calibrate", str(marks_csv), *cam,
                                      "--image-size-px", "800", "600", "--out", str(tmp_path / "c.json")],
                   "is 1600 x 1200 px but the calibration was made on 800 x 600 px images")
    assert not (tmp_path / "c.json").exists()
    _assert_exit_2(cli_main, capsys, ["detect-landing", "--calibrate", str(marks_csv), *cam,
                                      "--image-size-px", "0", "600", "--out", str(tmp_path / "c.json")],
                   "--image-size-px must be two positive integers W H, got 0 600")
    _assert_exit_2(cli_main, capsys, ["detect-landing", str(same), "--image-size-px", "800", "600"],
                   "--image-size-px is only used with --calibrate")


def test_calibration_image_size_in_python(tmp_path, camera: PinholeCamera) -> None:
    px, fl = mat_marker_pixels(camera)
    cal = Calibration.from_points(px, fl, image_size_px=(800, 600))
    assert Calibration.load(cal.save(tmp_path / "cal.json")).image_size_px == (800, 600)
    cal.check_image(800, 600)
    with pytest.raises(CalibrationError, match="is 801 x 600 px but the calibration was made on 800 x 600"):
        cal.check_image(801, 600)
    for bad in ((800,), (0, 600), (800.5, 600), (True, 600), "800x600"):
        with pytest.raises(CalibrationError, match="image_size_px must be"):
            Calibration.from_points(px, fl, image_size_px=bad)


def test_a_camera_position_in_millimetres_is_refused(tmp_path, capsys, cli_main, camera: PinholeCamera,
                                                     marks_csv) -> None:
    # (1250, 0, 3000) "m" was taken: the parallax correction shrank to rb / 3000 and a ball at
    # (1.0, 0.2) m read 9 mm out, with exit 0
    px, fl = mat_marker_pixels(camera)
    with pytest.raises(CalibrationError, match=r"camera_position_m = \[1250.0, 0.0, 3000.0\] m is 3000 m out, "
                                               r"implausible in m \(millimetres\? 3000 mm is 3 m\)"):
        Calibration.from_points(px, fl, camera_position_m=(1250.0, 0.0, 3000.0))
    cal = tmp_path / "cal.json"
    _assert_exit_2(cli_main, capsys, ["detect-landing", "--calibrate", str(marks_csv), "--camera-position-m",
                                      "1250", "0", "3000", "--out", str(cal)], "implausible in m (millimetres?")
    assert not cal.exists()
    record = Calibration.from_points(px, fl, camera_position_m=camera.position_m).to_dict()
    record["camera_position_m"] = [1250.0, 0.0, 3000.0]
    cal.write_text(json.dumps(record))
    with pytest.raises(CalibrationFileError, match="is malformed: camera_position_m .* implausible in m"):
        Calibration.load(cal)
    # metres within the plausible range still work
    assert Calibration.from_points(px, fl, camera_position_m=(1.25, 0.0, 30.0)).camera_position_m[2] == 30.0


@pytest.mark.parametrize("radius, needle", [
    ("26", "--ball-radius-m = 26 m is outside its plausible range [0.005, 0.2] m; is it in mm? 26 mm is 0.026 m"),
    ("2.6", "--ball-radius-m = 2.6 m is outside its plausible range [0.005, 0.2] m"),
    ("0", "--ball-radius-m = 0 m is outside its plausible range"),
    ("nan", "--ball-radius-m must be a finite number"),
])
def test_cli_refuses_an_implausible_ball_radius_by_its_flag(tmp_path, capsys, cli_main, camera: PinholeCamera,
                                                            marks_csv, radius, needle) -> None:
    # 2.6 (cm) ran: the parallax correction for a 2.6 m ball put a ball at (1.0, 0.2) m at (1.22, 0.03) m
    x, y, z = camera.position_m
    cal = tmp_path / "cal.json"
    assert cli_main(["detect-landing", "--calibrate", str(marks_csv), "--camera-position-m", str(x), str(y), str(z),
                     "--out", str(cal)]) == 0
    capsys.readouterr()
    one = _png(tmp_path, "one.png", render_synthetic((1.0, 0.2), camera).image)
    _assert_exit_2(cli_main, capsys, ["detect-landing", str(one), "--calibration", str(cal), "--ball-radius-m", radius],
                   needle)
    assert cli_main(["detect-landing", str(one), "--calibration", str(cal), "--ball-radius-m", "0.026", "--json"]) == 0
    landing = json.loads(capsys.readouterr().out)["landing"]
    assert 1000 * math.hypot(landing["x_m"] - 1.0, landing["y_m"] - 0.2) < 5.0


@pytest.mark.parametrize("flags, shown", [
    (["--min-area-px", "-5"], "got -5 and 5000"),
    (["--min-area-px", "500", "--max-area-px", "100"], "got 500 and 100"),
    (["--max-area-px", "nan"], "got 20 and nan"),
    (["--min-area-px", "0", "--max-area-px", "0"], "got 0 and 0"),
])
def test_cli_refuses_bad_area_bounds_by_their_flags(tmp_path, capsys, cli_main, camera: PinholeCamera, flags,
                                                    shown) -> None:
    # the message named detect_ball's arguments (min_area_px, max_area_px), not the flags typed
    one = _png(tmp_path, "one.png", render_synthetic((1.2, 0.1), camera).image)
    _assert_exit_2(cli_main, capsys, ["detect-landing", str(one), *flags],
                   "--min-area-px and --max-area-px must be finite with 0 <= --min-area-px <= --max-area-px and "
                   f"--max-area-px > 0 [px], {shown}")
