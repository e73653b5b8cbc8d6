"""A Dask worker plugin that imports the library's heavy dependencies before any task, and checks
that the worker holds the same package as the client.

Imported only where ``distributed`` is installed (:func:`dmpmanifold._distributed.connect`).
"""

from __future__ import annotations

import asyncio
import importlib
from pathlib import Path
from typing import Any

from distributed.diagnostics.plugin import WorkerPlugin

from . import __version__
from ._fingerprint import library_versions_text, package_fingerprint

PRELOAD_MODULES: tuple[str, ...] = ("torch",)
"""Imported once on every worker, before it runs (or unpickles) a task.

PyTorch is not safe to import from two threads at once: a worker deserialises the next task in
its event loop while a running task imports ``torch``, and the second import met the partly
initialised module ("partially initialized module 'torch' has no attribute 'jit'"); the worker
died and its tasks were rerun elsewhere (seen in tests/test_distributed.py on 2026-12-24)."""


OTHER_CODE = "the worker's dmpmanifold differs from the client's"
"""The start of the error a worker holding other package files raises (told apart by the client)."""

LOADED_FINGERPRINT: str = package_fingerprint()
"""The package's fingerprint when this process loaded this module: on a worker, when the first
client's plugin reached it. A running worker keeps the code it imported; comparing only the
files on disk let one started before an upgrade (or an edit of an editable install) pass the
check beside the new files and run its old code."""


class PreloadModules(WorkerPlugin):
    """Import ``modules`` when the worker starts, or at once on a running worker; with
    ``fingerprint`` (the client's :func:`~dmpmanifold._fingerprint.package_fingerprint`), refuse
    a worker whose package files differ."""

    name = "dmpmanifold-preload-modules"

    def __init__(self, modules: tuple[str, ...] = PRELOAD_MODULES, fingerprint: str | None = None) -> None:
        self.modules = tuple(modules)
        self.fingerprint = fingerprint

    def setup(self, worker: Any) -> None:
        on_disk = package_fingerprint() if self.fingerprint is not None else None
        if self.fingerprint is not None and (on_disk != self.fingerprint or LOADED_FINGERPRINT != self.fingerprint):
            where = f"{OTHER_CODE}: the worker's is {__version__} at {Path(__file__).resolve().parent}"
            if on_disk == self.fingerprint:  # the files are the client's now; the code running is not
                message = f"{where}, loaded before its files changed: restart the worker"
            else:
                message = f"{where}, with other files, or beside other versions of the libraries: {library_versions_text()}"
            # a worker joining after the plugin was registered only logs a setup error and then
            # runs tasks: it leaves instead (with its nanny, which would only start it again)
            try:
                self._closing = asyncio.get_running_loop().create_task(worker.close(nanny=True, reason=message))
            except RuntimeError:  # not in the worker's event loop (where Dask calls it): the error alone
                pass
            raise RuntimeError(message)
        for module in self.modules:
            importlib.import_module(module)
