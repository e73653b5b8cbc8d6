"""The throwing task of the paper: the HP6 throws a ball so that it lands at a target point.

:mod:`.throw` is the motion (the typical throw, the TDMP, the release), :mod:`.flight` and
:mod:`.simulate` the fast forward models, :mod:`.engine` the physics-engine robot, :mod:`.map`
and :mod:`.adaptation` the throw's own learned map and run-time adapter, :mod:`.study` the
paper's study. :mod:`.task` makes the throw a plug-in of the generic core
(:class:`~dmpmanifold.tasks.throw.task.ThrowTask`, registered here as ``"throw"``; the
package's entry point in the group ``dmpmanifold.tasks`` names it too). Nothing here imports
the strike package.
"""

from __future__ import annotations

from typing import Any

from ..._lazy import lazy_exports
from ...core.task import register_task
from ...errors import ValidationError


def _throw_task(**options: Any):
    """``ThrowTask(**options)``: the class is imported when a throw task is built, because it
    loads the DMP stack (SciPy's signal module) that registering the name does not need."""
    from .task import ThrowTask

    return ThrowTask(**options)


def _throw_member(**options: Any):
    """A member of the throw's library of typical throws (:mod:`.members`), by its options."""
    from .members import throw_member

    return throw_member(**options)


for _name, _factory in (("throw", _throw_task), ("throw_member", _throw_member)):
    try:
        register_task(_name, _factory)
    except ValidationError:
        pass  # already registered in this process (the package re-imported, or the user's own task)

_EXPORTS: dict[str, str] = dict.fromkeys(("ThrowTask", "simulate_throw_task_dataset", "throw_task_design"),
                                         "dmpmanifold.tasks.throw.task")
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)

__all__ = list(_EXPORTS)
