"""The physics engine: the HP6 throwing cell in MuJoCo, and the path to real hardware.

* :mod:`.mjcf` -- the MJCF of the cell, built from the arm's DH table.
* :mod:`.sim` -- engine throws: plan, servo the arm, release, fly with drag, land and stick.
* :mod:`.robot` -- the :class:`Robot` interface, the MuJoCo robot and a ROS-style file export.

The engine is given to the code that needs throws as an executor,
:class:`dmpmanifold.tasks.throw.executors.MujocoThrowCell` (``--flight mujoco``); nothing here
imports that code.

Names are imported lazily: ``import dmpmanifold.tasks.throw.engine`` does not load MuJoCo.
"""

from __future__ import annotations

from ...._lazy import lazy_exports

_EXPORTS: dict[str, str] = {
    "hp6_mjcf": "dmpmanifold.tasks.throw.engine.mjcf",
    "ServoGains": "dmpmanifold.tasks.throw.engine.mjcf",
    "DEFAULT_GAINS": "dmpmanifold.tasks.throw.engine.mjcf",
    "BallContact": "dmpmanifold.tasks.throw.engine.mjcf",
    "EngineThrow": "dmpmanifold.tasks.throw.engine.sim",
    "EngineResult": "dmpmanifold.tasks.throw.engine.sim",
    "EngineBatchResult": "dmpmanifold.tasks.throw.engine.sim",
    "EngineError": "dmpmanifold.tasks.throw.engine.sim",
    "EngineTrajectory": "dmpmanifold.tasks.throw.engine.sim",
    "simulate_engine_throw": "dmpmanifold.tasks.throw.engine.sim",
    "simulate_engine_throws": "dmpmanifold.tasks.throw.engine.sim",
    "Robot": "dmpmanifold.tasks.throw.engine.robot",
    "RobotResult": "dmpmanifold.tasks.throw.engine.robot",
    "MujocoRobot": "dmpmanifold.tasks.throw.engine.robot",
    "FileExportRobot": "dmpmanifold.tasks.throw.engine.robot",
    "joint_trajectory_message": "dmpmanifold.tasks.throw.engine.robot",
    "release_time_of": "dmpmanifold.tasks.throw.engine.robot",
    "ROS_JOINT_NAMES": "dmpmanifold.tasks.throw.engine.robot",
}


__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)


__all__ = list(_EXPORTS)
