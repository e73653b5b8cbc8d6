"""The strike task: the HP6 strikes a puck on a table so that it slides to a target point.

:mod:`.physics` is the task's own forward model (impact with restitution, Coulomb slide) and
:mod:`.constants` its constants; :mod:`.task` makes it a plug-in of the generic core
(:class:`StrikeTask`, registered as ``"strike"``; the package's entry point in the group
``dmpmanifold.tasks`` names it too) and :mod:`.data` simulates data sets. It imports the core,
the DMP, dmpmanifold's errors and validation, and the HP6 robot model of
``dmpmanifold.robots.hp6`` (with the task's own orientation law: the flange facing down); no
throwing package, study or vision. :mod:`.cell` is the engine version (MuJoCo:
:class:`~dmpmanifold.tasks.strike.cell.MujocoStrikeCell`, an executor); its names are
imported lazily, so ``import dmpmanifold.tasks.strike`` does not load MuJoCo.
:data:`EXECUTORS` names the executors a data set can be run by beside the analytic model
(``dmpmanifold dataset --task strike --executor cell``). See docs/strike_task.md.
"""

from __future__ import annotations

from typing import Callable

from ..._lazy import lazy_exports
from ...core.executor import Executor
from ...core.task import register_task
from ...errors import ValidationError
from .data import simulate_strike_dataset, strike_design
from .physics import (
    StrikeParams,
    StrikeResult,
    impact_velocities,
    slide,
    strike_outcome,
    strike_velocity_for_target,
    striker_centre_at_impact,
    task_parameters,
    tau_for_tool_speed,
    tool_speed_for_distance,
    tool_speed_for_tau,
)
from .task import StrikeTask, typical_strike

try:
    register_task("strike", StrikeTask)
except ValidationError:
    pass  # already registered in this process (the package re-imported, or the user's own "strike")

# the MuJoCo cell, imported on first use
_LAZY: dict[str, str] = {
    "MujocoStrikeCell": "dmpmanifold.tasks.strike.cell",
    "StrikeRun": "dmpmanifold.tasks.strike.cell",
    "strike_cell_mjcf": "dmpmanifold.tasks.strike.cell",
}
__getattr__, __dir__ = lazy_exports(__name__, _LAZY)


def _mujoco_cell() -> Executor:
    """The MuJoCo cell with its defaults (:class:`~.cell.MujocoStrikeCell`), imported when chosen."""
    from .cell import MujocoStrikeCell

    return MujocoStrikeCell()


EXECUTORS: dict[str, Callable[[], Executor]] = {"cell": _mujoco_cell}
"""The strike's executors by name, beside its forward model (the analytic physics, the default):
name -> a factory of an :class:`~dmpmanifold.core.executor.Executor` taking no arguments. The
command line finds this mapping through the task's package (``dataset --task strike --executor
cell`` is ``simulate_strike_dataset(..., executor=MujocoStrikeCell())``)."""

__all__ = [
    "EXECUTORS",
    "MujocoStrikeCell",
    "StrikeRun",
    "strike_cell_mjcf",
    "StrikeParams",
    "StrikeResult",
    "StrikeTask",
    "impact_velocities",
    "simulate_strike_dataset",
    "slide",
    "strike_design",
    "strike_outcome",
    "strike_velocity_for_target",
    "striker_centre_at_impact",
    "task_parameters",
    "tau_for_tool_speed",
    "tool_speed_for_distance",
    "tool_speed_for_tau",
    "typical_strike",
]
