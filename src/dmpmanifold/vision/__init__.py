"""Where did the ball land? The overhead camera of the paper's Section 4.1 / Fig. 3.

* :mod:`.detect` -- colour-based ball detection (green/red band-pass, elliptical dilation,
  connected components, sub-pixel centroid of the ball's silhouette).
* :mod:`.calibration` -- pixel -> floor homography from marked mat points, the ball-height
  parallax correction, landing radius/angle; versioned JSON files.
* :mod:`.synthetic` -- synthetic overhead frames (numpy ray-traced sphere on the printed mat,
  and a tiny MuJoCo scene rendered off-screen) with exact ground truth, for tests.

Typical use::

    cal = Calibration.load("cal.json")
    det = detect_ball(load_image("frame.png"))
    r_m, alpha_rad = cal.landing_from_pixel(det.pixel)

MuJoCo is imported only by the MuJoCo helpers.
"""

from __future__ import annotations

from .calibration import (
    Calibration,
    CalibrationError,
    CalibrationFileError,
    camera_position_from_homography,
    read_points_csv,
)
from .detect import (
    BlobCandidate,
    Detection,
    DetectionError,
    ImageFileError,
    MultipleBallsError,
    NoBallError,
    detect_ball,
    load_image,
)
from .synthetic import (
    MatLayout,
    MujocoTestScene,
    PinholeCamera,
    RenderingUnavailableError,
    SyntheticFrame,
    camera_from_mujoco,
    degrade_image,
    mat_marker_pixels,
    mujoco_scene_xml,
    render_mujoco_test_scene,
    render_overhead,
    render_synthetic,
)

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
