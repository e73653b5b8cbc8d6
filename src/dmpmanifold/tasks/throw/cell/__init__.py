"""The robot cell: a simulated HP6 throwing cell that errs like a real one (``--flight cell``).

Beside the ideal engine (:mod:`dmpmanifold.tasks.throw.engine`, which tracks its plan to
millimetres and releases at the planned instant), this cell's deviations come from mechanisms:

* :mod:`.controller` -- the plan as the controller receives it: sampled at the serial link's
  period, interpolated and smoothed by the controller, per-joint speed and acceleration limits,
  servo noise and delay;
* :mod:`.model` -- the MJCF: the engine's arm with joint friction and damping, a cup that holds
  the ball by contact only;
* :mod:`.release` -- release by contact: the cup's orientation decides when the ball leaves;
* :mod:`.variation` -- seeded throw-to-throw variation of ball mass and radius, holder friction;
* :mod:`.sim` -- the throw (and the landing read by the camera pipeline from rendered frames);
* :mod:`.parameters` -- every parameter with its source or its assumed range.

The executor is :class:`~dmpmanifold.tasks.throw.executors.RobotCellExecutor`
(``executor_for("cell")``). docs/robot_cell.md describes the mechanisms and the measurements.
Importing this package loads neither MuJoCo nor OpenCV.
"""
