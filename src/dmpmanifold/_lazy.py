"""Public names of a package imported on first use (PEP 562 module ``__getattr__``).

Why: ``import dmpmanifold`` (or ``dmpmanifold.tasks.throw.vision``) should not load PyTorch, MuJoCo or
OpenCV until something that needs them is used.
"""

from __future__ import annotations

import importlib
import sys

# `typing` (with `collections`) took ~13 ms of `python -m dmpmanifold` before its early signal
# handlers were installed, for names the annotations (strings here) need only when checked.
# Not typing.TYPE_CHECKING: that is the import avoided; type checkers know this constant
TYPE_CHECKING = False
if TYPE_CHECKING:
    from typing import Any, Callable, Mapping


def lazy_exports(package: str, exports: Mapping[str, str]) -> tuple[Callable[[str], Any], Callable[[], list[str]]]:
    """``__getattr__`` and ``__dir__`` for ``package`` whose names live in other modules.

    Parameters
    ----------
    package : str
        The package's ``__name__``.
    exports : mapping of str to str
        Public name -> module defining it; a module without a dot is a submodule of ``package``.
    """

    def __getattr__(name: str) -> Any:
        module = exports.get(name)
        if module is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(module if "." in module else f"{package}.{module}"), name)
        vars(sys.modules[package])[name] = value  # later look-ups skip __getattr__
        return value

    def __dir__() -> list[str]:
        return sorted(set(vars(sys.modules[package])) | set(exports))

    return __getattr__, __dir__
