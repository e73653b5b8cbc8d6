"""Ctrl-C and SIGTERM that cannot be lost.

Python turns SIGINT into ``KeyboardInterrupt`` wherever the main thread happens to be. When
that is a ``__del__`` method or a weakref / garbage-collector callback (torch, loky and
MuJoCo objects all have them), the interpreter prints "Exception ignored in ..." and goes
on: a long study would then run to its end and exit 0 after the user pressed Ctrl-C. So the
command line's handlers also *record* the signal (:func:`install`), long loops call
:func:`raise_if_interrupted` between their units, and the command line checks
:func:`interrupted` once more after the command returned.
"""

from __future__ import annotations

import signal
from types import FrameType
from typing import Callable


class Terminated(KeyboardInterrupt):
    """SIGTERM turned into an exception, so that it unwinds like Ctrl-C (cleanup runs)."""


_PENDING: list[type[KeyboardInterrupt]] = []
"""The signals received since :func:`install` (as the exception each raises)."""


def _on_sigint(signum: int, frame: FrameType | None) -> None:
    _PENDING.append(KeyboardInterrupt)
    raise KeyboardInterrupt()


def _on_sigterm(signum: int, frame: FrameType | None) -> None:
    _PENDING.append(Terminated)
    raise Terminated()


def install() -> Callable[[], None]:
    """Install the recording SIGINT and SIGTERM handlers; returns a function restoring the old
    ones and forgetting the recorded signals.

    Outside the main thread (``signal`` refuses there) nothing is installed and the returned
    function does nothing.
    """
    _PENDING.clear()
    try:
        old_int = signal.signal(signal.SIGINT, _on_sigint)
    except ValueError:  # not the main thread
        return lambda: None
    old_term = signal.signal(signal.SIGTERM, _on_sigterm)

    def restore() -> None:
        signal.signal(signal.SIGINT, old_int)
        signal.signal(signal.SIGTERM, old_term)
        # a later direct library call (not through the CLI) must not meet this command's signal
        _PENDING.clear()

    return restore


def interrupted() -> type[KeyboardInterrupt] | None:
    """The exception of the first signal received since :func:`install`, or ``None``."""
    return _PENDING[0] if _PENDING else None


def raise_if_interrupted() -> None:
    """Raise the recorded interrupt, if one came and its exception was swallowed on the way."""
    exc = interrupted()
    if exc is not None:
        raise exc()
