"""Where did the ball land? The overhead camera of the paper's Section 4.1 / Fig. 3.

* :mod:`.detect` -- colour-based ball detection (green/red band-pass, elliptical dilation,
  connected components, sub-pixel centroid of the ball's silhouette).
* :mod:`.calibration` -- pixel -> floor homography from marked mat points, the ball-height
  parallax correction, landing radius/angle; versioned JSON files.
* :mod:`.camera` -- the pinhole camera model and the overhead camera's set-up (also used by
  the engine's MJCF); the mat itself is the throwing task's (:mod:`dmpmanifold.tasks.throw.mat`).
* :mod:`.synthetic` -- synthetic overhead frames (numpy ray-traced sphere on the printed mat,
  and a tiny MuJoCo scene rendered off-screen) with exact ground truth, for tests.

Typical use::

    cal = Calibration.load("cal.json")
    det = detect_ball(load_image("frame.png"))
    r_m, alpha_rad = cal.landing_from_pixel(det.pixel)

MuJoCo is imported only by the MuJoCo helpers; the submodules load on first use of a name.
"""

from __future__ import annotations

from ...._lazy import lazy_exports

# public name -> submodule that defines it. Loaded on first use, so that the engine can take
# the camera model from :mod:`.camera` without loading OpenCV and the synthetic renderer.
_EXPORTS: dict[str, str] = {
    "Calibration": "calibration",
    "CalibrationError": "calibration",
    "CalibrationFileError": "calibration",
    "camera_position_from_homography": "calibration",
    "read_points_csv": "calibration",
    "BlobCandidate": "detect",
    "Detection": "detect",
    "DetectionError": "detect",
    "ImageFileError": "detect",
    "MultipleBallsError": "detect",
    "NoBallError": "detect",
    "detect_ball": "detect",
    "load_image": "detect",
    "PinholeCamera": "camera",
    "RenderingUnavailableError": "camera",
    "camera_from_mujoco": "camera",
    "MatLayout": "dmpmanifold.tasks.throw.mat",  # the throwing cell's mat, drawn and read here
    "MujocoTestScene": "synthetic",
    "SyntheticFrame": "synthetic",
    "degrade_image": "synthetic",
    "mat_marker_pixels": "synthetic",
    "mujoco_scene_xml": "synthetic",
    "render_mujoco_test_scene": "synthetic",
    "render_overhead": "synthetic",
    "render_synthetic": "synthetic",
}


__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)


__all__ = [
    "BlobCandidate",
    "Calibration",
    "CalibrationError",
    "CalibrationFileError",
    "Detection",
    "DetectionError",
    "ImageFileError",
    "MatLayout",
    "MujocoTestScene",
    "MultipleBallsError",
    "NoBallError",
    "PinholeCamera",
    "RenderingUnavailableError",
    "SyntheticFrame",
    "camera_from_mujoco",
    "camera_position_from_homography",
    "degrade_image",
    "detect_ball",
    "load_image",
    "mat_marker_pixels",
    "mujoco_scene_xml",
    "read_points_csv",
    "render_mujoco_test_scene",
    "render_overhead",
    "render_synthetic",
]
