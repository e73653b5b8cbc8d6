"""Ctrl-C and SIGTERM that cannot be lost, and that a second one cannot turn into a traceback.

Python turns SIGINT into ``KeyboardInterrupt`` wherever the main thread happens to be. When
that is a ``__del__`` method or a weakref / garbage-collector callback (torch, loky and
MuJoCo objects all have them), the interpreter prints "Exception ignored in ..." and goes
on: a long study would then run to its end and exit 0 after the user pressed Ctrl-C. So the
command line's handlers also *record* the signal (:func:`install`), long loops call
:func:`raise_if_interrupted` between their units, and the command line checks
:func:`interrupted` once more after the command returned.

A handler that raises may run again while the first exception unwinds (a user pressing
Ctrl-C twice, a SIGTERM after the Ctrl-C): that second exception would start in a
``finally`` block, an ``except`` clause or an exit handler and end in a traceback. So each
raise first sets SIGINT and SIGTERM to ignored (:func:`ignore_signals`): from the first
signal on, the command is leaving, with the first signal's status. Only when the exception
was swallowed (the interpreter hands it to :data:`sys.unraisablehook`) are the raising
handlers installed again, so that a further Ctrl-C still stops a command that went on; and
the interpreter's "Exception ignored in: <function WeakKeyDictionary...>" report of it is not
printed over the command's own one line (the recorded signal ends the command all the same).

Once the command's work is done, :func:`hold` has the handlers only record: a signal while
the process leaves (joblib's pool shutdown in the exit handlers) must not cut that clean-up
short, yet still gives the command's exit status.

A step that must not be cut in two (renaming a command's outputs into place, one by one)
runs under :func:`deferred`: a signal then is handled as soon as the step is complete, by
whichever handler was in place before.

A signal the process inherited as ignored stays ignored, as Python leaves an ignored SIGINT
alone at start-up: a shell script's background job (``dmpmanifold reproduce ... &``) is started
with SIGINT ignored so that the Ctrl-C meant for the script's foreground does not stop it.
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys
from types import FrameType
from typing import Any, Callable, Iterator


class Terminated(KeyboardInterrupt):
    """SIGTERM turned into an exception, so that it unwinds like Ctrl-C (cleanup runs)."""


_PENDING: list[type[KeyboardInterrupt]] = []
"""The signals received since :func:`install` (as the exception each raises)."""

_HANDLED: dict[signal.Signals, Callable[[int, FrameType | None], None]] = {}
"""The signals :func:`install` took over (not those it found ignored), with their handlers."""


def ignore_signals() -> None:
    """Set SIGINT and SIGTERM to ignored (outside the main thread, where ``signal`` refuses,
    nothing): called before an interrupt is raised, so that no second one lands in its
    clean-up."""
    for sig in (signal.SIGINT, signal.SIGTERM):
        try:
            signal.signal(sig, signal.SIG_IGN)
        except ValueError:  # not the main thread
            return


def _arm() -> None:
    try:
        for sig, handler in _HANDLED.items():
            signal.signal(sig, handler)
    except ValueError:  # not the main thread
        return


_OURS = "_dmpmanifold_signal"
"""Attribute marking an exception raised for a recorded signal (told apart in
:data:`sys.unraisablehook` from one a library raised itself)."""


_RACE_REPORTS = {f"Signal {int(sig)} ignored due to race condition": sig for sig in (signal.SIGINT, signal.SIGTERM)}
"""CPython's words (an OSError handed to :data:`sys.unraisablehook`) for a signal that came in
while its Python handler was still installed and was handled after that had been set to
ignored: a SIGTERM a moment after the Ctrl-C, both before the first one's handler ran."""


def _ignored_race(unraisable: Any) -> bool:
    exc = unraisable.exc_value
    sig = _RACE_REPORTS.get(str(exc)) if isinstance(exc, OSError) and unraisable.object is None else None
    return sig is not None and signal.getsignal(sig) == signal.SIG_IGN


def _raise(exc: type[KeyboardInterrupt]) -> None:
    error = exc()
    setattr(error, _OURS, True)
    raise error


def _leave(exc: type[KeyboardInterrupt]) -> None:
    # ignored first: a signal arriving before that line runs this handler nested, whose
    # exception then unwinds in place of ours; one arriving after it is dropped by the kernel
    ignore_signals()
    _PENDING.append(exc)
    _raise(exc)


def _on_sigint(signum: int, frame: FrameType | None) -> None:
    _leave(KeyboardInterrupt)


def _on_sigterm(signum: int, frame: FrameType | None) -> None:
    _leave(Terminated)


_FORCE: list[Callable[[type[KeyboardInterrupt]], None]] = []
"""What a second signal while held calls (:func:`hold`'s ``force``), if anything."""


def _on_held(signum: int, frame: FrameType | None) -> None:
    _PENDING.append(Terminated if signum == signal.SIGTERM else KeyboardInterrupt)
    if len(_PENDING) > 1 and _FORCE:
        _FORCE[0](_PENDING[0])


def hold(force: Callable[[type[KeyboardInterrupt]], None] | None = None) -> None:
    """From here on record SIGINT and SIGTERM without raising (those :func:`install` took
    over; outside the main thread nothing): for a command whose work is done and which is
    leaving. An exception there would only cut the exit handlers' clean-up short (loky's
    pool shutdown) or end in a traceback; the recorded signal still sets the exit status
    (:func:`interrupted`). The handlers stay installed, so that a signal pending while they
    are swapped is handled, not reported as "ignored due to race condition".

    With ``force``, a second signal while held calls it with the first signal's exception: it
    is to end the process at once, as an exit handler that hangs (a pool that does not shut
    down) could otherwise not be interrupted at all. Without, the call clears an earlier
    ``force``."""
    _FORCE[:] = [] if force is None else [force]
    try:
        for sig in _HANDLED:
            signal.signal(sig, _on_held)
    except ValueError:  # not the main thread
        return


WRITTEN = "_dmpmanifold_outputs_written"
"""Attribute of an interrupt raised by :func:`deferred`'s handler once a command's outputs were
all in place: the paths written (the command line's line then says so)."""


def _deliver(signum: int, handler: Any, frame: FrameType | None = None) -> None:
    """What ``handler`` (as :func:`signal.getsignal` gave it) does with signal ``signum`` now."""
    if callable(handler):
        handler(signum, frame)
    elif handler == signal.SIG_DFL:
        signal.signal(signum, signal.SIG_DFL)
        os.kill(os.getpid(), signum)  # the default action (SIGTERM: the process ends), as if it came now


@contextlib.contextmanager
def deferred() -> Iterator[None]:
    """Hold SIGINT and SIGTERM for the ``with`` block, then hand them to the handlers that were
    in place before (the raising ones of :func:`install`, those of :func:`hold`, Python's
    default): for a short step that must not be cut in two, as the renaming of several
    outputs into place, which an interrupt between two renames left half done.

    A signal found ignored (or with a handler not set from Python) is left alone; outside the
    main thread nothing is held (Python runs the handlers in the main thread only). A signal
    during the block is handled after it as if it came then: with :func:`install`'s handlers
    its exception is raised from the ``with`` statement, after the block's own exception if
    it had one.
    """
    caught: list[int] = []
    saved: dict[int, Any] = {}
    holding = [True]

    def record(signum: int, frame: FrameType | None) -> None:
        if holding[0]:
            caught.append(signum)
        else:  # came while the old handlers are being put back: theirs already
            _deliver(signum, saved[signum], frame)

    try:
        for sig in (signal.SIGINT, signal.SIGTERM):
            handler = signal.getsignal(sig)
            if handler == signal.SIG_IGN or handler is None:
                continue
            saved[sig] = handler  # before the swap: a signal right after it finds its handler
            try:
                signal.signal(sig, record)
            except ValueError:  # not the main thread
                del saved[sig]
                break
        yield
    finally:
        holding[0] = False
        for sig, handler in saved.items():
            signal.signal(sig, handler)
        for signum in caught:  # the first one that raises ends it (as for two signals in a row)
            _deliver(signum, saved[signum])


def install() -> Callable[..., None]:
    """Install the recording SIGINT and SIGTERM handlers (and a :data:`sys.unraisablehook`
    that tells a swallowed interrupt of theirs); returns ``restore(ignore=False)``, which puts
    the old handlers and hook back (with ``ignore=True``: sets both signals to ignored and
    keeps the hook, for a process that is leaving after an interrupt) and forgets the recorded
    signals.

    A signal found ignored (``SIG_IGN``, inherited from the parent) is left ignored. Outside
    the main thread (``signal`` refuses there) nothing is installed and the returned function
    does nothing.
    """
    _PENDING.clear()
    _HANDLED.clear()
    old_handlers: dict[signal.Signals, Any] = {}
    try:
        for sig, handler in ((signal.SIGINT, _on_sigint), (signal.SIGTERM, _on_sigterm)):
            old_handlers[sig] = signal.getsignal(sig)
            if old_handlers[sig] != signal.SIG_IGN:
                signal.signal(sig, handler)
                _HANDLED[sig] = handler
    except ValueError:  # not the main thread
        return lambda ignore=False: None
    old_hook = sys.unraisablehook

    def on_unraisable(unraisable: Any) -> None:
        # the interpreter swallowed an exception in a __del__ / weakref / GC callback. If it
        # was our interrupt, it is not on its way out (it is raised again at the next
        # raise_if_interrupted), so a further Ctrl-C must be able to stop the command; and its
        # "Exception ignored in ..." traceback would only precede the command's own line
        if getattr(unraisable.exc_value, _OURS, False) and _PENDING:
            _arm()
            return
        if _ignored_race(unraisable):  # ignored on purpose: no traceback for it
            return
        old_hook(unraisable)

    sys.unraisablehook = on_unraisable

    def restore(ignore: bool = False) -> None:
        if ignore:
            # the hook stays: a signal that came in just before could still be reported as
            # "ignored due to race condition" on the way out
            ignore_signals()
        else:
            for sig, handler in old_handlers.items():
                signal.signal(sig, handler)
            if sys.unraisablehook is on_unraisable:  # not if someone installed theirs since
                sys.unraisablehook = old_hook
        # a later direct library call (not through the CLI) must not meet this command's signal
        _PENDING.clear()

    return restore


def interrupted() -> type[KeyboardInterrupt] | None:
    """The exception of the first signal received since :func:`install`, or ``None``."""
    return _PENDING[0] if _PENDING else None


def raise_if_interrupted() -> None:
    """Raise the recorded interrupt, if one came and its exception was swallowed on the way
    (the signals ignored first, as by the handlers)."""
    exc = interrupted()
    if exc is not None:
        ignore_signals()
        _raise(exc)
