"""A ``--task NAME``'s data simulator, for the commands that simulate a task's data.

``reproduce --task`` (the task study) and ``dataset --task`` (one data set) find a task and
its simulator here, the same way, so that a data set the user makes is the one the study
would draw with the same design, size and seed.

A built-in task is a package ``dmpmanifold.tasks.NAME`` that registers the task; its
simulator is the task object's ``simulate_dataset`` method, else the package's
``simulate_NAME_dataset``, else (as for any registered task with a forward model) a design
over the meta box run by the task's forward model
(:func:`~dmpmanifold.study.task_study.executor_simulator`).

What runs the runs is, by default, the task's forward model (``forward``: the simulator just
named, as it runs today); a task package may offer other executors by name (a simulated cell, a
robot's driver) in a mapping ``EXECUTORS = {name: factory}`` of factories of
:class:`~dmpmanifold.core.executor.Executor` taking no arguments, beside the task's class (its
module, else that module's package: ``dmpmanifold.tasks.strike`` declares ``"cell"``). The
command line finds them there (:func:`task_executors`) and never names a task's executor itself.
"""

from __future__ import annotations

import functools
import importlib
import inspect
import pkgutil
import sys
from collections.abc import Mapping
from typing import Any, Callable, NamedTuple

THROW = "throw"
"""``--task`` name of the paper's throw, whose commands keep their own (throw) path."""

FORWARD = "forward"
"""``--executor`` name of the task's forward model: the task's data simulator as it is, the default."""


def builtin_task_packages() -> list[str]:
    """Names of the packages under ``dmpmanifold.tasks`` (each one built-in task)."""
    from .. import tasks

    return sorted(m.name for m in pkgutil.iter_modules(tasks.__path__) if m.ispkg)


def simulator_of(name: str, module: Any, task: Any) -> Callable[..., Any] | None:
    """The task's data simulator: its ``simulate_dataset`` method, else the package's ``simulate_<name>_dataset``.

    A simulator with a ``task`` parameter is bound to ``task``, so the data come from the very
    task object the caller scores (and fingerprints).
    """
    fn = getattr(task, "simulate_dataset", None)
    if not callable(fn):
        fn = getattr(module, f"simulate_{name}_dataset", None) if module is not None else None
        if not callable(fn):
            return None
        if "task" in inspect.signature(fn).parameters:
            fn = functools.partial(fn, task=task)
    return fn


def _registered_tasks() -> list[str]:
    """The registered tasks' names (the built-in ones registered first), the throw's excepted."""
    from ..core.task import available_tasks

    for name in builtin_task_packages():
        importlib.import_module(f"..tasks.{name}", __package__)  # registers the built-in tasks
    return sorted(set(available_tasks()) - {THROW})


def _has_forward(name: str) -> bool | None:
    """Whether the registered task ``name`` has a forward model; None if it cannot be built."""
    from ..core.task import get_task

    try:
        return bool(get_task(name).has_forward)
    except Exception:  # a broken plug-in (any error of its own factory) must not hide the refusal
        return None


def simulated_tasks() -> list[str]:
    """What a simulating ``--task`` accepts: the throw, then every registered task with a forward model.

    Only these: a refusal that listed a task without one sent the user to a second refusal.
    Each task is built to be asked (the error path only: :func:`resolve_simulated_task` builds
    the one chosen).
    """
    return [THROW, *(name for name in _registered_tasks() if _has_forward(name))]


def measured_tasks() -> list[str]:
    """The registered tasks without a forward model: known, but their data are measured, not simulated."""
    return [name for name in _registered_tasks() if _has_forward(name) is False]


def _choices_text() -> str:
    """``"available: throw, strike"``, then the tasks that exist but cannot be simulated, if any.

    Built only on a refusal: listing asks each registered task whether it has a forward model.
    """
    forward = {name: _has_forward(name) for name in _registered_tasks()}  # each task built once
    simulated = [THROW, *(name for name, has in forward.items() if has)]
    measured = [name for name, has in forward.items() if has is False]
    note = f"; registered without a forward model (their data are measured): {', '.join(measured)}" if measured else ""
    return f"available: {', '.join(simulated)}{note}"


class SimulatedTask(NamedTuple):
    """A task with its data simulator ``simulator(design, *, q=, n=, seed=) -> DataFrame``."""

    task: Any
    simulator: Callable[..., Any]
    module: Any
    """The built-in task's package (its ``study.toml``), or None for another registered task."""


def resolve_simulated_task(name: str, *, no_forward: str, task_file: str) -> SimulatedTask:
    """The task named ``name`` and its data simulator; a one-line ValidationError naming the choices otherwise.

    Parameters
    ----------
    name : str
        ``--task`` as typed (not the throw: its commands have their own path).
    no_forward : str
        The refusal of a task without a forward model, after "task NAME has no forward model, "
        (``"so it cannot be studied"``).
    task_file : str
        The refusal of a task file (not a registered name), a :meth:`str.format` template with
        the fields ``name`` (as typed) and ``choices`` (the tasks it could have been).

    Raises
    ------
    ValidationError
        An unknown task, a task file, or a task without a forward model.
    """
    from ..core.file_task import is_task_file
    from ..core.task import get_task
    from ..errors import ValidationError
    from ..study.task_study import executor_simulator

    module = None
    if name in builtin_task_packages():
        module = importlib.import_module(f"..tasks.{name}", __package__)  # registers the task
    try:
        task = get_task(name)
    except ValidationError:
        # a task file (docs/your_own_task.md) is a map to fit from measured data: it has no
        # forward model to simulate data with
        if is_task_file(name):
            raise ValidationError(task_file.format(name=name, choices=", ".join(simulated_tasks()))) from None
        raise ValidationError(f"--task: unknown task {name!r}; {_choices_text()}") from None
    if not task.has_forward:
        raise ValidationError(f"--task: task {name!r} has no forward model, {no_forward}; {_choices_text()}")
    # a task package's own (batched) simulator, else a design over the meta box run by the
    # task's forward model: any registered task with a forward model is simulated
    return SimulatedTask(task, simulator_of(name, module, task) or executor_simulator(task), module)


def task_executors(task: Any) -> dict[str, Callable[[], Any]]:
    """The executors ``task``'s package declares by name (``EXECUTORS``); ``{}`` where it declares none.

    Looked up beside the task's class: its module, else that module's package (for
    :class:`~dmpmanifold.tasks.strike.StrikeTask`, ``dmpmanifold.tasks.strike.task``, then
    ``dmpmanifold.tasks.strike``), so a task installed by entry point offers its own the same way.

    Raises
    ------
    ValidationError
        ``EXECUTORS`` is not a mapping of names to callables, or it names :data:`FORWARD`
        (the forward model's, every task's default).
    """
    from ..errors import ValidationError

    module = type(task).__module__
    # a module's parent packages are imported before it: sys.modules has them
    for where in (module, module.rpartition(".")[0]):
        found = getattr(sys.modules.get(where), "EXECUTORS", None) if where else None
        if found is None:
            continue
        if not isinstance(found, Mapping) or not all(isinstance(k, str) and callable(v) for k, v in found.items()):
            raise ValidationError(f"{where}.EXECUTORS must map executor names (str) to factories of an Executor, "
                                  f"got {found!r}")
        if FORWARD in found:
            raise ValidationError(f"{where}.EXECUTORS must not name {FORWARD!r}: it is the task's forward model, "
                                  "every task's default")
        return dict(found)
    return {}


def executor_names(task: Any) -> list[str]:
    """What ``--executor`` takes for ``task``: :data:`FORWARD` (the default), then its package's, sorted."""
    return [FORWARD, *sorted(task_executors(task))]


def executor_simulator_of(simulated: SimulatedTask, name: str) -> tuple[Callable[..., Any], Any]:
    """``(simulator, executor)`` of ``--executor name``: the task's simulator run by that executor.

    :data:`FORWARD` is the simulator as it is (executor None): the same table as without
    ``--executor``. Another name builds its executor and hands it to the simulator's
    ``executor`` parameter (``simulate_strike_dataset(..., executor=MujocoStrikeCell())``),
    else runs the generic design over the meta box by it.

    Raises
    ------
    ValidationError
        A name the task does not offer (listing the ones it does), or a factory that does not
        make an Executor.
    """
    from ..core.executor import Executor
    from ..errors import ValidationError
    from ..study.task_study import executor_simulator

    task, simulator = simulated.task, simulated.simulator
    if name == FORWARD:
        return simulator, None
    offered = task_executors(task)
    if name not in offered:
        listed = ", ".join(f"{n} (its forward model, the default)" if n == FORWARD else n for n in executor_names(task))
        raise ValidationError(f"--executor {name}: task {task.name!r} has no executor of that name; it has: {listed}")
    executor = offered[name]()
    if not isinstance(executor, Executor):
        raise ValidationError(f"executor {name!r} of task {task.name!r} made a {type(executor).__name__}, "
                              "not an Executor")
    try:
        takes = "executor" in inspect.signature(simulator).parameters
    except (TypeError, ValueError):  # a callable without a signature Python can read
        takes = False
    if takes:
        return functools.partial(simulator, executor=executor), executor
    return executor_simulator(task, executor), executor
