"""The path to real hardware: a :class:`Robot` executes a joint trajectory and reports back.

The paper's station computer sent the planned trajectory to the robot controller, the robot
executed it, and the controller sent back the final configuration for verification; the
landing point came from the overhead camera. :class:`Robot` is that contract:

* :meth:`Robot.execute` takes a :class:`~dmpmanifold.robots.hp6.JointTrajectory` (DH angles,
  radians) and returns a :class:`RobotResult`: the final configuration and, when the robot
  knows it, the landing point.
* :class:`MujocoRobot` executes it in the engine (:mod:`.sim`) and knows the landing.
* :class:`FileExportRobot` writes it as a ROS ``trajectory_msgs/JointTrajectory`` message
  (JSON or YAML) for a driver to send; it cannot know the landing (the camera does).

:class:`Robot` executes one *joint trajectory*; the throw's executors
(:mod:`dmpmanifold.tasks.throw.executors`) execute *meta parameters* and are what data sets and
``simulate_throws`` are given. A robot driver becomes one by planning the throw (the task's
motion and the arm's IK) and calling :meth:`Robot.execute` in a
:class:`~dmpmanifold.tasks.throw.executors.ThrowExecutor` subclass.

The message (:func:`joint_trajectory_message`)
-------------------------------------------------
::

    {"header": {"stamp": {"sec": 0, "nanosec": 0}, "frame_id": ""},
     "joint_names": ["joint_s", "joint_l", "joint_u", "joint_r", "joint_b", "joint_t"],
     "points": [{"positions": [6 x rad], "velocities": [6 x rad/s],
                 "accelerations": [], "effort": [],
                 "time_from_start": {"sec": s, "nanosec": ns}}, ...]}

Angles are in the *controller* convention (:func:`~dmpmanifold.robots.hp6.to_controller`: 0 at
the mastering pose, ``q_c = s (q_dh - q0)``), velocities likewise (``s qdot``). A zero header
stamp means "start when received", as ROS trajectory controllers interpret it.

How a ROS 2 driver consumes it
------------------------------
Load the file, fill a ``control_msgs/action/FollowJointTrajectory`` goal with
``goal.trajectory = <this message>`` (field names and nesting map one to one onto the
``trajectory_msgs`` Python/C++ types), and send it to the action server of the arm's
trajectory controller (``ros2_control``'s ``joint_trajectory_controller``, or a vendor driver
that offers the same action, e.g. Yaskawa's MotoROS2 ``follow_joint_trajectory``). Rename the
joints to the driver's names (e.g. ``joint_1_s`` ... ``joint_6_t``) and check its sign and
zero conventions against ours first. The controller interpolates between points with the
given positions and velocities (cubic), so a stride of a few samples keeps the motion while
shortening the message; the first point must equal the robot's current configuration (move
it to the throw's start first), and drivers usually refuse goals above their joint speed
limits. Read the final configuration back from ``/joint_states`` after the goal succeeds.
"""

from __future__ import annotations

import json
import math
from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ...._yaml import safe_dump_text
from ...._validation import positive_int
from ....errors import ValidationError
from ....persistence import atomic_write_text
from ....robots.hp6 import DEFAULT_HP6, HP6, JointTrajectory, forward_kinematics, to_controller
from ..throw import peak_speed_state
from .mjcf import MJCF_JOINT_NAMES
from .sim import EngineThrow

__all__ = [
    "FileExportRobot",
    "MujocoRobot",
    "ROS_JOINT_NAMES",
    "Robot",
    "RobotResult",
    "joint_trajectory_message",
    "release_time_of",
]

ROS_JOINT_NAMES: tuple[str, ...] = MJCF_JOINT_NAMES
"""Joint names of the exported message (S, L, U, R, B, T)."""


@dataclass(frozen=True, eq=False)
class RobotResult:
    """What a robot reports after executing a trajectory.

    Attributes
    ----------
    final_configuration : ndarray, shape (6,)
        DH joint angles at the end [rad] (measured for a simulated/real robot, planned for
        an export).
    landing_position_m : ndarray, shape (3,), or None
        Where the ball first touched the floor (its centre one radius above it), if the robot
        knows it [m]. This is the landing everywhere in the package (the kinematic flight
        models, ``simulate_throws(flight="mujoco")``): the paper's clay ball stays where it
        first touches the floor. A simulated robot's rest point, where a camera would see a
        ball that slid, is in ``details`` (``details["engine"]["rest_position_m"]``).
    r_m, alpha_rad : float or None
        Landing radius and azimuth of that point.
    details : dict
        Implementation-specific extras (the engine result, the written path, ...).
    """

    final_configuration: np.ndarray
    landing_position_m: np.ndarray | None = None
    r_m: float | None = None
    alpha_rad: float | None = None
    details: dict[str, Any] = field(default_factory=dict)

    def final_configuration_controller(self, arm: HP6 | None = None) -> np.ndarray:
        """The final configuration in the controller convention [rad], shape (6,)."""
        return to_controller(self.final_configuration, arm=arm)


class Robot(ABC):
    """Something that executes joint trajectories: the engine, a file for a driver, hardware."""

    @abstractmethod
    def execute(self, joint_trajectory: JointTrajectory) -> RobotResult:
        """Execute one trajectory (DH angles, radians) and report the outcome."""

    @abstractmethod
    def final_configuration(self) -> np.ndarray:
        """DH joint angles [rad] after the last :meth:`execute`, shape (6,).

        Raises
        ------
        ValidationError
            Nothing was executed yet.
        """


def _single(traj: JointTrajectory) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    if not isinstance(traj, JointTrajectory):
        raise ValidationError(f"joint_trajectory must be a JointTrajectory, got {type(traj).__name__}")
    t, q, qd = np.asarray(traj.times, float), np.asarray(traj.q, float), np.asarray(traj.qdot, float)
    if q.ndim != 2 or q.shape != (t.shape[0], 6) or qd.shape != q.shape:
        raise ValidationError(
            f"one trajectory is needed: q and qdot of shape ({t.shape[0]}, 6), got {q.shape} and {qd.shape}"
        )
    if not (np.all(np.isfinite(q)) and np.all(np.isfinite(qd))):
        bad = int(np.count_nonzero(~np.all(np.isfinite(q), axis=1)))
        raise ValidationError(f"the trajectory has {bad} samples without a joint solution (NaN): IK failed there")
    if t.shape[0] < 2 or np.any(np.diff(t) <= 0):
        raise ValidationError("times must hold >= 2 strictly increasing samples")
    return t, q, qd


def _duration(seconds: float) -> dict[str, int]:
    # builtin_interfaces/Duration: whole seconds and nanoseconds in [0, 1e9)
    total_ns = int(round(seconds * 1e9))
    sec, nanosec = divmod(total_ns, 1_000_000_000)
    return {"sec": int(sec), "nanosec": int(nanosec)}


def joint_trajectory_message(
    traj: JointTrajectory,
    stride: int = 1,
    *,
    arm: HP6 | None = None,
    joint_names: tuple[str, ...] = ROS_JOINT_NAMES,
) -> dict[str, Any]:
    """A ROS ``trajectory_msgs/JointTrajectory`` as a plain dict (JSON/YAML-ready).

    Parameters
    ----------
    traj : JointTrajectory
        One trajectory (DH angles [rad]; no NaN).
    stride : int
        Keep every ``stride``-th sample (the last one is always kept).
    arm : HP6, optional
        Supplies the controller convention.
    joint_names : tuple of 6 str
        Names written to ``joint_names``.

    Returns
    -------
    dict
        See the module docstring. ``time_from_start`` counts from the first sample.
    """
    t, q, qd = _single(traj)
    stride = positive_int(stride, "stride")
    if len(joint_names) != 6 or not all(isinstance(n, str) and n for n in joint_names):
        raise ValidationError(f"joint_names must be 6 non-empty strings, got {joint_names!r}")
    arm = arm or DEFAULT_HP6
    idx = np.arange(0, t.shape[0], stride)
    if idx[-1] != t.shape[0] - 1:
        idx = np.append(idx, t.shape[0] - 1)
    qc = to_controller(q[idx], arm=arm)  # (m, 6)
    vc = qd[idx] * arm.signs
    points = [
        {
            "positions": [float(x) for x in qc[i]],
            "velocities": [float(x) for x in vc[i]],
            "accelerations": [],
            "effort": [],
            "time_from_start": _duration(float(t[k] - t[0])),
        }
        for i, k in enumerate(idx)
    ]
    return {
        "header": {"stamp": {"sec": 0, "nanosec": 0}, "frame_id": ""},
        "joint_names": list(joint_names),
        "points": points,
    }


def release_time_of(traj: JointTrajectory, arm: HP6 | None = None) -> float:
    """Peak-speed time of the tool along a joint trajectory [s] (the kinematic release rule).

    The tool positions come from forward kinematics; velocity and acceleration by finite
    differences; the peak is refined between samples as in the throw model.
    """
    t, q, _ = _single(traj)
    p = forward_kinematics(q, arm=arm)[:, :3, 3]  # (n, 3)
    v = np.gradient(p, t, axis=0)
    a = np.gradient(v, t, axis=0)
    return peak_speed_state(t, p, v, a)[0]


class MujocoRobot(Robot):
    """The engine as a robot: executes trajectories in MuJoCo and reports where the ball landed.

    The landing is the first contact with the floor, as in
    ``simulate_throws(flight="mujoco")``; the rest point is in ``details["engine"]``.

    Parameters
    ----------
    release_time_s : float, optional
        Release instant [s]; default: the tool's planned peak-speed time along each trajectory
        (:func:`release_time_of`).
    render : bool
        Also render the overhead camera (``details["engine"]`` holds the image).
    engine_kwargs
        Passed to :class:`~dmpmanifold.tasks.throw.engine.sim.EngineThrow` (``arm``, ``gains``,
        ``timestep_s``, ``contact``, ``image_size_px``).
    """

    def __init__(self, *, release_time_s: float | None = None, render: bool = False, **engine_kwargs: Any) -> None:
        self._engine = EngineThrow(**engine_kwargs)
        self._release = None if release_time_s is None else float(release_time_s)
        self._render = bool(render)
        self._final: np.ndarray | None = None

    def execute(self, joint_trajectory: JointTrajectory) -> RobotResult:
        t, q, qd = _single(joint_trajectory)
        t_rel = release_time_of(joint_trajectory, arm=self._engine.arm) if self._release is None else self._release
        out = self._engine.run(t, q, qd, t_rel, render=self._render)
        self._final = out["final_configuration"].copy()
        # first contact, the one landing definition of the package (not the rest point)
        land = np.asarray(out["landing_position_m"], float)
        return RobotResult(
            final_configuration=self._final.copy(),
            landing_position_m=land.copy(),
            r_m=float(math.hypot(land[0], land[1])),
            alpha_rad=float(math.atan2(land[1], land[0])),
            details={"engine": out},
        )

    def final_configuration(self) -> np.ndarray:
        if self._final is None:
            raise ValidationError("no trajectory has been executed yet")
        return self._final.copy()

    def close(self) -> None:
        """Free the engine's renderer."""
        self._engine.close()


class FileExportRobot(Robot):
    """Writes each trajectory as a ROS ``JointTrajectory`` message file for a driver to execute.

    Parameters
    ----------
    path : str or os.PathLike
        Output file; ``.json`` writes JSON, ``.yaml``/``.yml`` YAML. Written atomically
        (temporary file + rename), so a driver polling the path never reads half a file.
    stride : int
        Keep every ``stride``-th sample (see :func:`joint_trajectory_message`).
    arm : HP6, optional
        Supplies the controller convention.

    Notes
    -----
    The robot cannot observe the outcome: :meth:`execute` reports the *planned* final
    configuration and no landing. See the module docstring for the ROS 2 side.
    """

    def __init__(self, path: Any, *, stride: int = 1, arm: HP6 | None = None) -> None:
        self.path = Path(path)
        suffix = self.path.suffix.lower()
        if suffix not in (".json", ".yaml", ".yml"):
            raise ValidationError(f"path must end in .json, .yaml or .yml, got {str(path)!r}")
        self._format = "json" if suffix == ".json" else "yaml"
        self.stride = positive_int(stride, "stride")
        self.arm = arm or DEFAULT_HP6
        self._final: np.ndarray | None = None

    def execute(self, joint_trajectory: JointTrajectory) -> RobotResult:
        msg = joint_trajectory_message(joint_trajectory, self.stride, arm=self.arm)
        if self._format == "json":
            text = json.dumps(msg, indent=1) + "\n"
        else:
            text = safe_dump_text(msg, sort_keys=False, default_flow_style=None)
        atomic_write_text(self.path, text)
        self._final = np.asarray(joint_trajectory.q, float)[-1].copy()
        return RobotResult(
            final_configuration=self._final.copy(),
            details={"path": str(self.path), "n_points": len(msg["points"]), "format": self._format},
        )

    def final_configuration(self) -> np.ndarray:
        if self._final is None:
            raise ValidationError("no trajectory has been executed yet")
        return self._final.copy()
