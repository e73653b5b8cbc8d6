"""Export a planned throw in the formats robot drivers take.

- :func:`write_trajectory_csv`: the Cartesian motion, one row per sample, units in the header.
- :func:`plan_joint_message`: a ROS ``trajectory_msgs/JointTrajectory`` as a plain dict, in the
  robot controller's joint convention (built by
  :func:`dmpmanifold.tasks.throw.engine.robot.joint_trajectory_message`, whose docstring says how a ROS 2
  driver consumes it); :func:`write_joint_trajectory` saves it as JSON or YAML.
"""

from __future__ import annotations

import io
import json
import os
from pathlib import Path
from typing import Any

import numpy as np

from ...._yaml import safe_dump_text
from ....errors import ValidationError
from ....persistence import atomic_write_text

TRAJECTORY_COLUMNS = ("t_s", "x_m", "y_m", "z_m", "vx_mps", "vy_mps", "vz_mps", "ax_mps2", "ay_mps2", "az_mps2")


def write_trajectory_csv(trajectory: Any, path: str | os.PathLike) -> Path:
    """Write a Cartesian rollout (``t``, ``position``, ``velocity``, ``acceleration``) as CSV."""
    t = np.asarray(trajectory.t)
    data = np.column_stack([t, trajectory.position, trajectory.velocity, trajectory.acceleration])  # (n_steps, 10)
    buf = io.StringIO()
    np.savetxt(buf, data, delimiter=",", header=",".join(TRAJECTORY_COLUMNS), comments="", fmt="%.9g")
    return atomic_write_text(path, buf.getvalue())


def write_joint_trajectory(message: dict[str, Any], path: str | os.PathLike) -> Path:
    """Save a JointTrajectory dict as ``.json`` or ``.yaml``/``.yml`` (by extension), atomically."""
    target = Path(path)
    suffix = target.suffix.lower()
    if suffix == ".json":
        return atomic_write_text(target, json.dumps(message, indent=1) + "\n")
    if suffix in (".yaml", ".yml"):
        return atomic_write_text(target, safe_dump_text(message, sort_keys=False))
    raise ValidationError(f"{target}: a joint trajectory is written as .json or .yaml, got {suffix or 'no extension'!r}")


def plan_joint_message(plan: Any, *, stride: int = 1) -> dict[str, Any]:
    """The JointTrajectory message of a :class:`~dmpmanifold.tasks.throw.adaptation.adapter.Plan`."""
    from ..engine.robot import joint_trajectory_message

    return joint_trajectory_message(plan.joint_trajectory, stride, arm=plan._arm)


def motion_joint_message(motion: Any, *, arm: Any = None, stride: int = 1) -> dict[str, Any]:
    """The JointTrajectory message of any throw motion (``t``, ``position`` (T, 3) [m]).

    The HP6's joints along the motion with the ball holder's orientation law, as a
    :class:`~dmpmanifold.tasks.throw.adaptation.adapter.Plan` computes them: the motion of a
    plan of the throw's library (a member's turned typical throw) is exported like the single
    throw's.
    """
    from ....robots import hp6
    from ..engine.robot import joint_trajectory_message
    from ..holder import HOLDER_ORIENTATION

    traj = hp6.joint_trajectory(motion.t, motion.position, HOLDER_ORIENTATION, arm=arm)
    return joint_trajectory_message(traj, stride, arm=arm)
