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

The package's public names are importable from it (``from dmpmanifold.tasks.throw.cell import
CellParameters, simulate_cell_throws``), each loaded from its module on first use (PEP 562), so
importing this package loads neither MuJoCo nor OpenCV (nor the engine's code).
"""

from __future__ import annotations

from ...._lazy import lazy_exports

# public name -> module defining it: the names docs/robot_cell.md uses, where a user looks first
_EXPORTS: dict[str, str] = {
    **dict.fromkeys(("CellParameters", "DEFAULT_PARAMETERS", "PARAMETER_TABLE", "parameter_table_markdown"),
                    "parameters"),
    **dict.fromkeys(("simulate_cell_throws", "simulate_cell_throw", "CellBatchResult", "CellResult",
                     "calibrated_mount_tilt_deg"), "sim"),
    "RobotCellExecutor": "dmpmanifold.tasks.throw.executors",
}

__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)

__all__ = list(_EXPORTS)
