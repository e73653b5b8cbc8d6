"""The generic core of the method: it knows no task.

:mod:`~dmpmanifold.core.spaces` (unit-tagged parameters and boxes), :mod:`~.task` (the
``Task`` protocol, ``Landmarks`` and the registry), :mod:`~.landmarks` (meta parameters ->
start/goal),
:mod:`~.file_task` (a task from a TOML file and a CSV), :mod:`~.task_map` (the learned map,
saved with its task), :mod:`~.adapter` (target -> motion), :mod:`~.evaluation` (errors) and
:mod:`~.motion_io` (motion CSV) and :mod:`~.executor` (what runs meta parameters and measures
the outcome: the task's forward model, a simulated cell, a robot). Nothing here imports a task package (the throw lives in
``dmpmanifold.tasks.throw``); a test checks it.
"""

from __future__ import annotations

from .._lazy import lazy_exports

# public name -> submodule; imported on first use, so a task package that only registers
# itself (``from dmpmanifold.core.task import register_task``) does not load the map,
# scikit-learn or SciPy's signal module
_EXPORTS: dict[str, str] = {
    **dict.fromkeys(("UNITS", "Parameter", "ParameterSpace", "unit_of"), "spaces"),
    **dict.fromkeys(("Task", "Typical", "Landmarks", "OutcomeTolerance", "register_task", "get_task",
                     "available_tasks", "ENTRY_POINT_GROUP", "ORIENTATION_COLUMNS"), "task"),
    **dict.fromkeys(("LANDMARK_RULES", "GoalRule", "CylindricalRule", "make_rule"), "landmarks"),
    **dict.fromkeys(("FileTask", "read_typical_csv", "load_task"), "file_task"),
    **dict.fromkeys(("TaskMap", "is_task_model"), "task_map"),
    **dict.fromkeys(("TaskAdapter", "TaskPlan"), "adapter"),
    **dict.fromkeys(("evaluate_task_map", "parameter_errors"), "evaluation"),
    "write_motion_csv": "motion_io",
    **dict.fromkeys(("Executor", "ForwardExecutor", "execute_table"), "executor"),
    **dict.fromkeys(("TaskLibrary", "LibraryAdapter", "LibraryPlan", "is_task_library"), "library"),
}

__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)

__all__ = list(_EXPORTS)
