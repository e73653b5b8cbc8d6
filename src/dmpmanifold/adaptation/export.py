"""Export a planned throw in the formats robot drivers take.

- :func:`write_trajectory_csv`: the Cartesian motion, one row per sample, units in the header.
- :func:`joint_trajectory_message`: a ROS ``trajectory_msgs/JointTrajectory`` as a plain dict
  (joint names, and per point positions, velocities, ``time_from_start``), in the robot
  controller's joint convention; :func:`write_joint_trajectory` saves it as JSON or YAML.

A ROS 2 node can load the file, fill a ``control_msgs/action/FollowJointTrajectory`` goal with
``trajectory`` = this message, and send it to the arm's trajectory controller (for a Motoman,
the ROS-Industrial ``motoman_driver`` exposes one; its joint names are used here).
"""

from __future__ import annotations

import io
import json
import os
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ValidationError
from ..persistence import atomic_write_text

JOINT_NAMES_ROS: tuple[str, ...] = ("joint_1_s", "joint_2_l", "joint_3_u", "joint_4_r", "joint_5_b", "joint_6_t")

TRAJECTORY_COLUMNS = ("t_s", "x_m", "y_m", "z_m", "vx_mps", "vy_mps", "vz_mps", "ax_mps2", "ay_mps2", "az_mps2")


def write_trajectory_csv(trajectory: Any, path: str | os.PathLike) -> Path:
    """Write a Cartesian rollout (``t``, ``position``, ``velocity``, ``acceleration``) as CSV."""
    t = np.asarray(trajectory.t)
    data = np.column_stack([t, trajectory.position, trajectory.velocity, trajectory.acceleration])  # (n_steps, 10)
    buf = io.StringIO()
    np.savetxt(buf, data, delimiter=",", header=",".join(TRAJECTORY_COLUMNS), comments="", fmt="%.9g")
    return atomic_write_text(path, buf.getvalue())


def joint_trajectory_message(
    times_s: np.ndarray, q_rad: np.ndarray, qdot_radps: np.ndarray, *, stride: int = 1,
    joint_names: tuple[str, ...] = JOINT_NAMES_ROS,
) -> dict[str, Any]:
    """A ``trajectory_msgs/JointTrajectory`` as a dict.

    Parameters
    ----------
    times_s : ndarray, shape (n_steps,)
    q_rad, qdot_radps : ndarray, shape (n_steps, 6)
        Joint positions [rad] and velocities [rad/s] in the controller's convention.
    stride : int
        Keep every ``stride``-th sample (the last one always).
    """
    if not isinstance(stride, int) or stride < 1:
        raise ValidationError(f"stride must be an integer >= 1, got {stride!r}")
    q, qd = np.asarray(q_rad, float), np.asarray(qdot_radps, float)
    if not (np.all(np.isfinite(q)) and np.all(np.isfinite(qd))):
        raise ValidationError("the joint trajectory has NaN samples (IK failed): it cannot be exported")
    idx = np.unique(np.append(np.arange(0, len(times_s), stride), len(times_s) - 1))
    points = []
    for i in idx:
        sec = int(np.floor(times_s[i]))
        points.append({
            "positions": [float(v) for v in q[i]],
            "velocities": [float(v) for v in qd[i]],
            "time_from_start": {"sec": sec, "nanosec": int(round((times_s[i] - sec) * 1e9))},
        })
    return {"joint_names": list(joint_names), "points": points}


def write_joint_trajectory(message: dict[str, Any], path: str | os.PathLike) -> Path:
    """Save a JointTrajectory dict as ``.json`` or ``.yaml``/``.yml`` (by extension), atomically."""
    target = Path(path)
    suffix = target.suffix.lower()
    if suffix == ".json":
        return atomic_write_text(target, json.dumps(message, indent=1) + "\n")
    if suffix in (".yaml", ".yml"):
        import yaml

        return atomic_write_text(target, yaml.safe_dump(message, sort_keys=False))
    raise ValidationError(f"{target}: a joint trajectory is written as .json or .yaml, got {suffix or 'no extension'!r}")


def plan_joint_message(plan: Any, *, stride: int = 1) -> dict[str, Any]:
    """The JointTrajectory message of a :class:`~dmpmanifold.adaptation.adapter.Plan`."""
    from ..task.arm import HP6, to_controller

    jt = plan.joint_trajectory
    arm = plan._arm or HP6()
    # the controller convention is a sign flip and offset per joint: velocities only flip
    return joint_trajectory_message(jt.times, to_controller(jt.q, arm=arm), arm.signs * jt.qdot, stride=stride)
