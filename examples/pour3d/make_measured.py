"""Write this folder's typical.csv, measured.csv and test.csv (seeded, deterministic; synthetic).

A pouring station (``task.toml``): a cup is held at (0, 0, 0.30) m, over the centre of a round
table (the world z axis passes through it), carried at that height to a glass standing on a
ring around the centre -- radius ``R_m``, azimuth ``beta_deg`` -- and tilted as it arrives so
that its lip points outward and it pours. The typical pour goes to R = 0.45 m along +x:

* position: minimum-jerk 0 -> 0.45 m along x, lifted by up to 6 cm half-way (over the rim
  of whatever stands between), back to z = 0.30 m; at rest at both ends;
* orientation (unit quaternions w, x, y, z, world frame) ``q(t) = q_z(psi(t)) ⊗ q_y(theta(t))``:
  the tilt theta about +y (which turns the cup's opening, its +z axis, towards +x, the way
  it travels) rises by minimum jerk from 0 to 110 deg over the last 60 % of the motion; a
  yaw psi about z of up to 12 deg half-way (the wrist swings the handle clear) returns to 0.

The ground truth of "what the robot measured" (no physics, made up to be smooth and mildly
nonlinear): the stream lands beyond the glass's centre, further the further out it is,
``r = R + 0.04 m + 0.3 (R - 0.35 m)^2 / m``, and drifts sideways by
``alpha = beta + 1.5 deg (R - 0.45 m) / 0.1 m``; measurement noise 2 mm on r and 0.3 deg on
alpha (normal, seeded). Glasses are uniform over the meta box of ``task.toml``. Run
``python make_measured.py`` here to rewrite the files.

Because the start is on the z axis and the goal at the start's height, the TDMP's similarity
transform is ``S = (R / 0.45 m) R_z(beta)``: the landmark rotation turns the whole pour,
orientation included, about the vertical by the glass's azimuth.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

HERE = Path(__file__).resolve().parent
START_M = np.array([0.0, 0.0, 0.30])
TYPICAL_GOAL_M = np.array([0.45, 0.0, 0.30])
DURATION_S, RATE_HZ = 2.5, 100
TILT_RAD = np.deg2rad(110.0)
YAW_RAD = np.deg2rad(12.0)


def _min_jerk(s: np.ndarray) -> np.ndarray:
    """0 -> 1 with zero velocity and acceleration at both ends, for s in [0, 1]."""
    s = np.clip(s, 0.0, 1.0)
    return 10 * s**3 - 15 * s**4 + 6 * s**5


def typical() -> pd.DataFrame:
    """The typical pour: t_s, x_m, y_m, z_m, qw_nd, qx_nd, qy_nd, qz_nd."""
    t = np.linspace(0.0, DURATION_S, int(DURATION_S * RATE_HZ) + 1)  # (T,)
    s = t / DURATION_S
    bump = 16 * s**2 * (1 - s) ** 2  # 0 -> 1 -> 0, flat at both ends
    xyz = START_M + _min_jerk(s)[:, None] * (TYPICAL_GOAL_M - START_M)  # (T, 3)
    xyz[:, 2] += 0.06 * bump
    theta = TILT_RAD * _min_jerk((s - 0.4) / 0.6)  # tilt about +y
    psi = YAW_RAD * bump  # yaw about z
    cy, sy, cz, sz = np.cos(theta / 2), np.sin(theta / 2), np.cos(psi / 2), np.sin(psi / 2)
    q = np.column_stack([cz * cy, -sz * sy, cz * sy, sz * cy]) + 0.0  # q_z(psi) ⊗ q_y(theta), (T, 4); + 0: no "-0"
    return pd.DataFrame({"t_s": t, "x_m": xyz[:, 0], "y_m": xyz[:, 1], "z_m": xyz[:, 2],
                         "qw_nd": q[:, 0], "qx_nd": q[:, 1], "qy_nd": q[:, 2], "qz_nd": q[:, 3]})


def outcome(R_m: np.ndarray, beta_deg: np.ndarray, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """(r_m, alpha_deg) of the ground truth above."""
    r = R_m + 0.04 + 0.3 * (R_m - 0.35) ** 2 + rng.normal(0.0, 0.002, len(R_m))
    alpha = beta_deg + 1.5 * (R_m - 0.45) / 0.1 + rng.normal(0.0, 0.3, len(R_m))
    return r, alpha


def measured(n: int, seed: int) -> pd.DataFrame:
    rng = np.random.default_rng(seed)
    R, beta = rng.uniform(0.35, 0.55, n), rng.uniform(-60.0, 60.0, n)
    r, alpha = outcome(R, beta, rng)
    return pd.DataFrame({"R_m": R, "beta_deg": beta, "r_m": r, "alpha_deg": alpha})


def main() -> None:
    typical().to_csv(HERE / "typical.csv", index=False, float_format="%.9g")
    measured(100, seed=2031).to_csv(HERE / "measured.csv", index=False, float_format="%.6f")
    measured(30, seed=2032).to_csv(HERE / "test.csv", index=False, float_format="%.6f")


if __name__ == "__main__":
    main()
