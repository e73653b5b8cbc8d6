"""Column names of task/meta data sets: the unit is part of every name.

Meta parameters (the throw's endpoint): ``R_m`` radius, ``beta_deg`` azimuth, ``h_m`` height.
Task parameters (the ball's landing point): ``r_m`` radius, ``alpha_deg`` azimuth.
Angles are degrees in files and tables (people read them); the Python API takes radians.
"""

from __future__ import annotations

from typing import Mapping

from ..._frozen import FrozenMapping

META_COLUMNS: tuple[str, ...] = ("R_m", "beta_deg", "h_m")
TASK_COLUMNS: tuple[str, ...] = ("r_m", "alpha_deg")
PARAMETER_COLUMNS: tuple[str, ...] = META_COLUMNS + TASK_COLUMNS
RELEASE_COLUMNS: tuple[str, ...] = (
    "release_time_s",
    "release_x_m",
    "release_y_m",
    "release_z_m",
    "release_vx_mps",
    "release_vy_mps",
    "release_vz_mps",
    "release_speed_mps",
)
POSITIVE_COLUMNS: tuple[str, ...] = ("R_m", "h_m", "r_m")
"""Lengths that are > 0 by construction: endpoint radius and height, landing radius."""
LANDING_COLUMNS: tuple[str, ...] = ("landing_x_m", "landing_y_m", "landing_z_m")
ALL_COLUMNS: tuple[str, ...] = PARAMETER_COLUMNS + RELEASE_COLUMNS + LANDING_COLUMNS

# The roles of the paper's map (Eq. 9): task (r, alpha) plus the free meta parameter h -> (R, beta).
MAP_OUTPUTS: tuple[str, ...] = ("R_m", "beta_deg")
MAP_INPUTS: tuple[str, ...] = ("r_m", "alpha_deg", "h_m")

# The paper's meta-parameter box (Section 4.2; docs/constants.md): beta in [-45, 45] deg, R in [0.5, 0.7] m,
# h in [0.4, 1.4] m (the paper's "40-140 mm" read as 0.4-1.4 m, as used on its robot).
# Read-only: a task's box is checked against it, so widening it in place would widen what counts
# as verified.
META_BOX: Mapping[str, tuple[float, float]] = FrozenMapping({
    "R_m": (0.5, 0.7),
    "beta_deg": (-45.0, 45.0),
    "h_m": (0.4, 1.4),
})
