"""Write a planned motion as CSV with the typical trajectory's column names.

Columns: ``t_s``; the axes as in the typical trajectory (``x_m, y_m``; values back in each
axis's unit); then velocities ``v<base>_<unit>ps`` and accelerations ``a<base>_<unit>ps2``
for an axis ``<base>_<unit>`` (``x_m`` -> ``vx_mps``, ``ax_mps2``; ``q_deg`` -> ``vq_degps``).
A pose motion (one with ``orientation``, a :class:`~dmpmanifold.dmp.pose.PoseRollout`) adds,
after those, the orientation ``qw_nd, qx_nd, qy_nd, qz_nd`` (unit quaternion, scalar first)
and the world-frame angular velocity ``wx_radps, wy_radps, wz_radps`` [rad/s]; the columns of
a motion without orientation are unchanged.
"""

from __future__ import annotations

import io
import os
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from ..persistence import atomic_write_text
from .spaces import unit_of
from .task import ORIENTATION_COLUMNS

__all__ = ["motion_columns", "write_motion_csv", "ORIENTATION_COLUMNS", "ANGULAR_VELOCITY_COLUMNS"]

#: columns of the world-frame angular velocity in a motion CSV [rad/s]
ANGULAR_VELOCITY_COLUMNS: tuple[str, str, str] = ("wx_radps", "wy_radps", "wz_radps")


def motion_columns(axes: Sequence[str]) -> tuple[list[str], list[str]]:
    """(velocity names, acceleration names) of ``axes``."""
    vel, acc = [], []
    for a in axes:
        u = unit_of(a, "axis").suffix
        base = a[: -len(u)]
        vel.append(f"v{base}{u}ps")
        acc.append(f"a{base}{u}ps2")
    return vel, acc


def write_motion_csv(motion: Any, axes: Sequence[str], path: str | os.PathLike) -> Path:
    """Write ``motion`` (SI) atomically as CSV in the axes' units (module docstring).

    Parameters
    ----------
    motion : Rollout or PoseRollout
        Single (not batched): ``t`` (T,), ``position``/``velocity``/``acceleration`` (T, D);
        a pose also ``orientation`` (T, 4) and ``angular_velocity`` (T, 3).
    axes : sequence of str
        The D axis names with unit suffixes.
    path : path-like
    """
    factors = np.array([unit_of(a, "axis").to_si_factor for a in axes])
    vel, acc = motion_columns(axes)
    columns = ["t_s", *axes, *vel, *acc]
    blocks = [motion.t, motion.position / factors, motion.velocity / factors, motion.acceleration / factors]
    orientation = getattr(motion, "orientation", None)
    if orientation is not None:
        columns += [*ORIENTATION_COLUMNS, *ANGULAR_VELOCITY_COLUMNS]
        blocks += [orientation, motion.angular_velocity]
    data = np.column_stack(blocks)  # (T, len(columns))
    buf = io.StringIO()
    buf.write(",".join(columns) + "\n")
    np.savetxt(buf, data, delimiter=",", fmt="%.10g")
    return atomic_write_text(path, buf.getvalue())
