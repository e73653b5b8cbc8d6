"""A Dask worker plugin that imports the library's heavy dependencies before any task.

Imported only where ``distributed`` is installed (:func:`dmpmanifold._distributed.connect`).
"""

from __future__ import annotations

import importlib
from typing import Any

from distributed.diagnostics.plugin import WorkerPlugin

PRELOAD_MODULES: tuple[str, ...] = ("torch",)
"""Imported once on every worker, before it runs (or unpickles) a task.

PyTorch is not safe to import from two threads at once: a worker deserialises the next task in
its event loop while a running task imports ``torch``, and the second import met the partly
initialised module ("partially initialized module 'torch' has no attribute 'jit'"); the worker
died and its tasks were rerun elsewhere (seen in tests/test_distributed.py on 2026-12-24)."""


class PreloadModules(WorkerPlugin):
    """Import ``modules`` when the worker starts, or at once on a running worker."""

    name = "dmpmanifold-preload-modules"

    def __init__(self, modules: tuple[str, ...] = PRELOAD_MODULES) -> None:
        self.modules = tuple(modules)

    def setup(self, worker: Any) -> None:
        for module in self.modules:
            importlib.import_module(module)
