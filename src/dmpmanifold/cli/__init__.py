"""The ``dmpmanifold`` command line: one sub-command per module in this package.

Each sub-command module defines ``register(subparsers) -> argparse.ArgumentParser`` and sets
``func`` on its parser; ``func(args) -> int`` returns the exit status.

Exit statuses: 0 done; 2 an error the user can act on, printed as one line
(:class:`~dmpmanifold.errors.DmpManifoldError`, ``ValueError``, an ``OSError`` naming the
path and the system's reason, ``MemoryError``), or no command given (the help, then that
line, on stderr); 130 interrupted (Ctrl-C, SIGINT); 141 the output pipe was closed (``... |
head -1``: nothing printed, as a command killed by SIGPIPE); 143 terminated (SIGTERM). 130
and 143 also for a signal after the work, while the process leaves (its exit handlers still
finish: :func:`console_main`), and for one while a command's outputs are moved into place:
that is finished first, and the line says they were written (``dmpmanifold adapt: interrupted;
its outputs were written (t.csv, plot.pdf)``). A signal while an error's line is written
keeps the error's status. On an interrupt the joblib worker processes are killed, not left
to time out; further Ctrl-Cs or a SIGTERM after it change nothing (the first signal's one
line and status).
"""

from __future__ import annotations

import argparse
import atexit
import contextlib
import importlib
import os
import signal
import sys
import threading
import warnings
from functools import partial
from typing import Callable, Collection, Sequence

from .. import __version__
from .._interrupt import (WRITTEN, Terminated, hold as hold_signals, ignore_signals, install as install_signal_handlers,
                          interrupted, raise_if_interrupted)
from ..errors import DmpManifoldError, UnitSlipWarning
from ._commands import COMMAND_HELP

# order = order in --help; each is dmpmanifold.cli.<name>
SUBCOMMANDS: tuple[str, ...] = ("reproduce", "simulate", "dataset", "ranges", "analyze", "fit", "evaluate", "adapt", "detect_landing", "app")

EXIT_USER_ERROR = 2
EXIT_INTERRUPTED = 130  # 128 + SIGINT
EXIT_TERMINATED = 143  # 128 + SIGTERM
# 128 + SIGPIPE: the status a shell shows for a command that wrote into a closed pipe
# (`dmpmanifold adapt ... --json | head -1`); Python ignores SIGPIPE, so the write raises
# BrokenPipeError instead, and main() ends quietly with the status SIGPIPE would have given
EXIT_BROKEN_PIPE = 141


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors (the usage block is what ``--help`` is for), and no
    abbreviated options: argparse took ``--alpha 0.05`` for ``--alpha-deg 0.05``, so a value
    meant in radians was planned in degrees without a word; the unit is part of the name."""

    def __init__(self, *args, **kwargs):
        kwargs.setdefault("allow_abbrev", False)
        super().__init__(*args, **kwargs)

    def parse_known_args(self, args=None, namespace=None):  # type: ignore[override]
        self._argv = list(sys.argv[1:] if args is None else args)
        return super().parse_known_args(args, namespace)

    def error(self, message: str):  # type: ignore[override]
        self.exit(EXIT_USER_ERROR, f"{self.prog}: error: {message}{self._full_names(message)} (see {self.prog} --help)\n")

    def _full_names(self, message: str) -> str:
        """``; did you mean --alpha-deg? ...`` for an unrecognised option that begins known ones."""
        if not message.startswith("unrecognized arguments:"):
            return ""
        subs = [a for a in self._actions if isinstance(a, argparse._SubParsersAction)]
        chosen = subs[0].choices.get(_command_of(getattr(self, "_argv", []))) if subs else None
        known = (chosen or self)._option_string_actions
        full = sorted(o for tok in message.split(":", 1)[1].split() if tok.startswith("--")
                      for o in known if o.startswith(tok) and o != tok)
        return f"; did you mean {' or '.join(full)}? (options are not abbreviated, so the unit is always named)" if full else ""


def _command_name(module: str) -> str:
    return module.replace("_", "-")  # detect_landing registers detect-landing


def build_parser(commands: Collection[str] | None = None) -> argparse.ArgumentParser:
    """The command line's parser.

    Parameters
    ----------
    commands : collection of str, optional
        The commands (``"fit"``, ``"detect-landing"``) whose modules are imported and whose
        arguments are registered; the others get only their line of the top-level help
        (:data:`COMMAND_HELP`). Default: all of them.
    """
    parser = _Parser(
        prog="dmpmanifold",
        description="Learn the task/DMP meta-parameter manifold of a robot task (the throw, the strike, or your own from a task file) and adapt motions at run time.",
    )
    parser.add_argument("--version", action="version", version=f"dmpmanifold {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for module in SUBCOMMANDS:
        name = _command_name(module)
        if commands is None or name in commands or name not in COMMAND_HELP:
            importlib.import_module(f"{__name__}.{module}").register(sub)
        else:  # never chosen: the command named on the line is registered in full
            sub.add_parser(name, help=COMMAND_HELP[name], add_help=False)
    return parser


def _command_of(argv: Sequence[str]) -> str | None:
    """The command an argument list names: its first argument that is no option (the top
    level takes no option with a value), or None."""
    return next((a for a in argv if not a.startswith("-")), None)


def os_error_text(exc: OSError) -> str:
    """``OSError`` as one line: the path(s) and the system's reason, without the errno noise."""
    reason = exc.strerror or str(exc)
    paths = [str(p) for p in (exc.filename, exc.filename2) if p is not None]
    return f"{' -> '.join(paths)}: {reason}" if paths else reason


_POOL_STUCK = False
"""Set when an interrupt's pool shutdown missed its deadline (see :func:`console_main`)."""

_POOL_SHUTDOWN_TIMEOUT_S = 5.0
"""How long :func:`_kill_workers` waits for joblib's own pool shutdown before SIGKILLing."""


def _kill_workers() -> None:
    """Shut down joblib's process pool (if one was started) killing its workers.

    Called only on the way out after an interrupt, with SIGINT and SIGTERM already ignored (a
    second Ctrl-C must not abandon the clean-up halfway). An interrupt inside a parallel step
    has already made joblib terminate the pool; one that comes while the pool sits idle
    between two steps has not, and the pool's named semaphores (``/dev/shm/sem.loky-*``) and
    memmapping folders would outlive the command. So the pool is terminated here as joblib
    does it: the workers killed, then those entries removed. Children still running after
    that are SIGKILLed, except the loky and multiprocessing resource trackers: they exit by
    themselves once this process is gone, after removing whatever is still registered with
    them, and the exit handlers (:func:`console_main`) unregister with them what they remove.
    """
    global _POOL_STUCK
    loky = sys.modules.get("joblib.externals.loky.reusable_executor")
    executor = getattr(loky, "_executor", None) if loky is not None else None
    if executor is None:
        return
    # joblib's MemmappingExecutor.terminate also removes the memmapping folders
    stop = getattr(executor, "terminate", None) or executor.shutdown
    # in a thread with a deadline: a wedged pool must not keep the command from exiting
    stopper = threading.Thread(target=_best_effort, args=(stop,), kwargs={"kill_workers": True}, daemon=True)
    stopper.start()
    stopper.join(_POOL_SHUTDOWN_TIMEOUT_S)
    _POOL_STUCK = stopper.is_alive()
    # workers that missed the shutdown (all of them, past the deadline): none outlives us
    _kill_children(spare=_resource_trackers())


def _best_effort(func: Callable[..., object], **kwargs: object) -> None:
    try:
        func(**kwargs)
    except Exception:  # noqa: BLE001 - best effort while exiting; the exit status says what happened
        pass


def _resource_trackers() -> set[int]:
    """PIDs of the loky and multiprocessing resource trackers this process started, as the
    libraries know them (only those already imported)."""
    pids = set()
    for module in ("joblib.externals.loky.backend.resource_tracker", "multiprocessing.resource_tracker"):
        tracker = getattr(sys.modules.get(module), "_resource_tracker", None)
        pid = getattr(tracker, "_pid", None)
        if isinstance(pid, int):
            pids.add(pid)
    return pids


def _kill_children(spare: Collection[int] = ()) -> None:
    """SIGKILL what is left of our own child processes but ``spare`` (Linux /proc; elsewhere
    nothing)."""
    me = os.getpid()
    try:
        entries = os.listdir("/proc")
    except OSError:
        return
    for name in entries:
        if not name.isdigit() or int(name) in spare:
            continue
        try:
            with open(f"/proc/{name}/stat", "rb") as fh:
                fields = fh.read().rsplit(b")", 1)[1].split()
        except (OSError, IndexError):
            continue
        if len(fields) > 1 and int(fields[1]) == me:
            try:
                os.kill(int(name), signal.SIGKILL)
            except OSError:
                pass


def _one_line(text: str) -> str:
    # a library message may span lines (pandas, OpenCV): the CLI promises one
    return "; ".join(part.strip() for part in str(text).splitlines() if part.strip())


def _stdout_to_devnull() -> None:
    """Point the stdout file descriptor at /dev/null after a broken pipe (the recipe of Python's
    ``signal`` docs): what is still buffered then goes nowhere, and the interpreter's final
    flush does not raise BrokenPipeError again (an "Exception ignored" message, status 120)."""
    try:
        fd = sys.stdout.fileno()
    except (AttributeError, OSError, ValueError):  # no real stdout (in-process, captured)
        return
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, fd)
    finally:
        os.close(devnull)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit status (see the module docstring).

    The signal handlers are those of :mod:`dmpmanifold._interrupt` while it runs, the old ones
    again when it returns.
    """
    # the handlers record the signal too: an interrupt raised inside a __del__ or a GC callback
    # is swallowed by the interpreter, and the recorded one still ends the command (130 / 143)
    restore_signal_handlers = install_signal_handlers()
    try:
        return _late_interrupt(*_run(argv))
    finally:
        restore_signal_handlers()


def _leave_interrupted(exc: type[KeyboardInterrupt], prog: str, after: str = "") -> int:
    """The way out after an interrupt: the workers killed, the one line (``after`` appended to
    it), the status."""
    ignore_signals()  # no second one in the clean-up or the exit handlers (already so when our handler raised)
    _kill_workers()
    return _interrupt_line(exc, prog, after)


def _interrupt_outcome(exc: type[KeyboardInterrupt], prog: str) -> tuple[str, int]:
    """The one line (without its newline) and the exit status of interrupt ``exc``."""
    if issubclass(exc, Terminated):
        return f"{prog}: terminated", EXIT_TERMINATED
    return f"{prog}: interrupted", EXIT_INTERRUPTED


def _interrupt_line(exc: type[KeyboardInterrupt], prog: str, after: str = "") -> int:
    """Write the one line of interrupt ``exc`` (``after`` appended to it); returns its status."""
    line, status = _interrupt_outcome(exc, prog)
    print(line + after, file=sys.stderr)
    return status


def _late_interrupt(status: int, prog: str) -> int:
    """``status``, or the interrupted one when a signal came after the command's last check
    (held since, see :func:`_run`): a run that says 0 had no signal."""
    exc = interrupted()
    return _leave_interrupted(exc, prog) if status == 0 and exc is not None else status


def _run(argv: Sequence[str] | None) -> tuple[int, str]:
    """:func:`main` inside the handlers it installs; returns the status and the command's name
    for its messages. After an interrupt SIGINT and SIGTERM are left ignored; after a command
    that returned they are held (recorded, not raised: :func:`dmpmanifold._interrupt.hold`).
    The caller puts its handlers back or leaves."""
    prog = "dmpmanifold"
    try:
        try:
            argv = list(sys.argv[1:] if argv is None else argv)
            command = _command_of(argv)
            if command in {_command_name(m) for m in SUBCOMMANDS}:
                # named before its module is imported (seconds for reproduce): a Ctrl-C there is the
                # usual early one, and said "dmpmanifold: interrupted" where later ones name it
                prog = f"dmpmanifold {command}"
            parser = build_parser({command} if command is not None else ())
            try:
                args = parser.parse_args(argv)
            except SystemExit as exc:  # --help, --version, or a usage error (already printed, one line)
                return (exc.code if isinstance(exc.code, int) else EXIT_USER_ERROR), prog
            if not getattr(args, "func", None):  # a usage error: the help (what there is to run), then one line
                parser.print_help(sys.stderr)
                print(f"{prog}: error: a command is required (see {prog} --help)", file=sys.stderr)
                return EXIT_USER_ERROR, prog
            prog = f"dmpmanifold {args.command}"
            with warnings.catch_warnings():
                warnings.showwarning = _warning_line(prog, warnings.showwarning)
                status = int(args.func(args) or 0)
            sys.stdout.flush()  # a closed pipe shows here (below), not in the interpreter's last flush
            # the work is done: a signal from here on is recorded, not raised. Raised after this
            # try it escaped as a traceback (status 1 for a SIGTERM); raised in the exit handlers
            # Python printed it and exited 0; swallowed in a __del__ it was forgotten (status 0)
            hold_signals()
            raise_if_interrupted()  # one swallowed on the way (a __del__, a GC callback) ends it here
            return status, prog
        # the error blocks hold the signals (recorded, not raised) while they write their one
        # line: a Ctrl-C there escaped the other except clauses as a traceback (status -2).
        # The error's status stands, as for a signal after a command that failed
        except BrokenPipeError:  # the reader went away (`| head -1`): no message, see EXIT_BROKEN_PIPE
            hold_signals()
            _stdout_to_devnull()
            return EXIT_BROKEN_PIPE, prog
        except (DmpManifoldError, ValueError) as exc:
            hold_signals()
            print(f"{prog}: error: {_one_line(exc)}", file=sys.stderr)
            return EXIT_USER_ERROR, prog
        except OSError as exc:
            hold_signals()
            print(f"{prog}: error: {_one_line(os_error_text(exc))}", file=sys.stderr)
            return EXIT_USER_ERROR, prog
        except MemoryError:
            hold_signals()
            print(f"{prog}: error: out of memory; ask for a smaller size", file=sys.stderr)
            return EXIT_USER_ERROR, prog
    # Terminated too; a library may have raised it itself. Outside the inner try, so that one
    # raised in an error block before its hold (a signal as it begins) is this one line too
    except KeyboardInterrupt as exc:
        # once a command's outputs were all in place (StagedOutputs), the line says so
        written = getattr(exc, WRITTEN, ())
        after = f"; its outputs were written ({', '.join(written)})" if written else ""
        return _leave_interrupted(type(exc), prog, after), prog


def _warning_line(prog: str, other: Callable[..., None]) -> Callable[..., None]:
    """A ``warnings.showwarning`` that writes a :class:`~dmpmanifold.errors.UnitSlipWarning`
    as one line, ``dmpmanifold fit: warning: ...``, once per text; other warnings as ``other``.

    Python's own format named a line of the library's source and printed it below; and the
    estimators' ``catch_warnings`` blocks reset the registry that shows a warning once, so the
    same warning came twice from one ``fit``.
    """
    shown: set[str] = set()

    def show(message, category, filename, lineno, file=None, line=None):
        if not issubclass(category, UnitSlipWarning):
            return other(message, category, filename, lineno, file, line)
        text = _one_line(message)
        if text not in shown:
            shown.add(text)
            print(f"{prog}: warning: {text}", file=sys.stderr)
        return None

    return show


def _forced_exit(prog: str, exc: type[KeyboardInterrupt]) -> None:
    """End the process now, with the first signal's line and status: a second signal while
    it was leaving (an exit handler hangs, or the user will not wait for it). Written with
    ``os.write``, as a signal handler may run inside a write to ``sys.stderr``."""
    ignore_signals()
    line, status = _interrupt_outcome(exc, prog)
    with contextlib.suppress(OSError):
        os.write(2, f"{line}\n".encode())
    os._exit(status)


def console_main() -> None:
    """The ``dmpmanifold`` console script: :func:`main`, then exit with its status.

    The exit handlers run also after an interrupt: joblib leaves some of its memmapping
    folders to them, and the resource trackers are alive to hear them unregistered. Only when
    the interrupt's pool shutdown missed its deadline (:func:`_kill_workers`) does the process
    end with ``os._exit``, as those handlers would wait on that pool; the trackers then remove
    what is left. Called in-process, :func:`main` returns normally.

    After a command that returned 0 the signals stay held (recorded, not raised) through the
    exit handlers, which take up to a second with a joblib pool to shut down: a signal there
    lets them finish, then ends the process with its status and one line (``os._exit`` from
    the last exit handler, which this registers first: the console script has registered none
    before). A command that failed (status 2, 141) is held the same way, keeping its status.
    In the interpreter's teardown after that last exit handler a signal changes nothing: the
    handler ignores SIGINT and SIGTERM. A second signal while held ends the process at once
    with the first one's line and status (:func:`_forced_exit`): an exit handler that hangs
    could otherwise not be interrupted.
    """
    restore_signal_handlers = install_signal_handlers()
    leaving: list[str] = []  # the command's name once it returned 0

    def interrupted_while_exiting() -> None:
        # the last Python code before the teardown, where the interpreter puts back the default
        # action of a signal with a Python handler: a Ctrl-C there killed the process, after
        # its work was done and written, with no line and the shell's status 130. Ignored, it
        # changes nothing. A signal pending now is handled (recorded) before the ignore
        ignore_signals()
        exc = interrupted()
        if leaving and exc is not None:
            ignore_signals()  # a second one now would write the line twice (see forced_exit)
            # the pool is gone (its exit handler ran): only the line and the status are left,
            # which a closed stdout (the reader gone) must not keep from being given
            with contextlib.suppress(OSError, ValueError):
                sys.stdout.flush()
            status = _interrupt_line(exc, leaving[0])
            with contextlib.suppress(OSError, ValueError):
                sys.stderr.flush()
            os._exit(status)

    # registered before the command imports anything: atexit runs its handlers last in, first
    # out, so this one runs after all the others (multiprocessing's, which unlinks the pool's
    # semaphores; loky's pool shutdown runs even before them, in threading's exit hook)
    atexit.register(interrupted_while_exiting)
    status, prog = _run(None)
    status = _late_interrupt(status, prog)
    if status in (EXIT_INTERRUPTED, EXIT_TERMINATED):
        # SIGINT and SIGTERM stay ignored (since the first signal): leaving already, a repeated
        # Ctrl-C would only break the exit handlers' clean-up. main() would put the old
        # handlers back first, and a Ctrl-C between that and ignoring them again ended in a
        # traceback (a SIGTERM there killed the process before its exit handlers)
        restore_signal_handlers(ignore=True)
    else:
        # held (already after a command that returned, not after --help, --version or an
        # error) until the last exit handler, see above; a second signal meanwhile ends the
        # process at once. After an error the old handlers raised in the exit handlers (a
        # traceback) and left the default action to the teardown (killed, no line)
        hold_signals(force=partial(_forced_exit, prog))
        if status == 0:
            leaving.append(prog)
    if _POOL_STUCK:
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(status)
    sys.exit(status)


if __name__ == "__main__":  # pragma: no cover
    console_main()
