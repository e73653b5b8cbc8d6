"""The generic core of the method: it knows no task.

:mod:`~dmpmanifold.core.spaces` (unit-tagged parameters and boxes), :mod:`~.task` (the
``Task`` protocol, ``Landmarks`` and the registry), :mod:`~.landmarks` (meta parameters ->
start/goal),
:mod:`~.file_task` (a task from a TOML file and a CSV), :mod:`~.task_map` (the learned map,
saved with its task), :mod:`~.adapter` (target -> motion), :mod:`~.evaluation` (errors) and
:mod:`~.motion_io` (motion CSV). Nothing here imports a task package (the throw lives in
``dmpmanifold.tasks.throw``); a test checks it.
"""

from __future__ import annotations

from .adapter import TaskAdapter, TaskPlan
from .evaluation import evaluate_task_map, parameter_errors
from .file_task import FileTask, read_typical_csv
from .landmarks import LANDMARK_RULES, CylindricalRule, GoalRule, make_rule
from .motion_io import write_motion_csv
from .spaces import UNITS, Parameter, ParameterSpace, unit_of
from .task import ENTRY_POINT_GROUP, Landmarks, Task, Typical, available_tasks, get_task, register_task
from .task_map import TaskMap, is_task_model

__all__ = [
    "UNITS", "Parameter", "ParameterSpace", "unit_of",
    "Task", "Typical", "Landmarks", "register_task", "get_task", "available_tasks", "ENTRY_POINT_GROUP",
    "LANDMARK_RULES", "GoalRule", "CylindricalRule", "make_rule",
    "FileTask", "read_typical_csv",
    "TaskMap", "is_task_model", "TaskAdapter", "TaskPlan",
    "evaluate_task_map", "parameter_errors", "write_motion_csv",
]
