"""The ``dmpmanifold`` command line: one sub-command per module in this package.

Each sub-command module defines ``register(subparsers) -> argparse.ArgumentParser`` and sets
``func`` on its parser; ``func(args) -> int`` returns the exit status.

Exit statuses: 0 done; 2 an error the user can act on, printed as one line
(:class:`~dmpmanifold.errors.DmpManifoldError`, ``ValueError``, an ``OSError`` naming the
path and the system's reason, ``MemoryError``), or no command given (the help, then that
line, on stderr); 130 interrupted (Ctrl-C, SIGINT); 141 the output pipe was closed (``... |
head -1``: nothing printed, as a command killed by SIGPIPE); 143 terminated (SIGTERM). On an
interrupt the joblib worker processes are killed, not left to time out.
"""

from __future__ import annotations

import argparse
import importlib
import os
import signal
import sys
from typing import Sequence

from .. import __version__
from .._interrupt import Terminated, install as install_signal_handlers, raise_if_interrupted
from ..errors import DmpManifoldError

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
    """argparse with one-line errors (the usage block is what ``--help`` is for)."""

    def error(self, message: str):  # type: ignore[override]
        self.exit(EXIT_USER_ERROR, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="dmpmanifold",
        description="Learn the task/DMP meta-parameter manifold of a robot task (the throw, the strike, or your own from a task file) and adapt motions at run time.",
    )
    parser.add_argument("--version", action="version", version=f"dmpmanifold {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in SUBCOMMANDS:
        importlib.import_module(f"{__name__}.{name}").register(sub)
    return parser


def os_error_text(exc: OSError) -> str:
    """``OSError`` as one line: the path(s) and the system's reason, without the errno noise."""
    reason = exc.strerror or str(exc)
    paths = [str(p) for p in (exc.filename, exc.filename2) if p is not None]
    return f"{' -> '.join(paths)}: {reason}" if paths else reason


_POOL_KILLED = False
"""Set when an interrupt killed joblib's process pool (see :func:`console_main`)."""


def _kill_workers() -> None:
    """Shut down joblib's process pool (if one was started) killing its workers.

    Called only on the way out after an interrupt. Killing the pool also kills loky's
    resource tracker; the console script then leaves without the interpreter's exit handlers
    (:func:`console_main`), because those would unregister the pool's semaphores with a
    tracker that is gone, and loky would start a new one that prints a KeyError traceback for
    each over the command's one line.
    """
    global _POOL_KILLED
    loky = sys.modules.get("joblib.externals.loky.reusable_executor")
    executor = getattr(loky, "_executor", None) if loky is not None else None
    if executor is not None:
        _POOL_KILLED = True
        try:
            executor.shutdown(wait=False, kill_workers=True)
        except Exception:  # noqa: BLE001 - best effort while exiting; the exit status says what happened
            pass
        # workers busy in native code can miss the shutdown: make sure none outlives us
        _kill_children()


def _kill_children() -> None:
    """SIGKILL what is left of our own child processes (Linux /proc; elsewhere nothing)."""
    me = os.getpid()
    try:
        entries = os.listdir("/proc")
    except OSError:
        return
    for name in entries:
        if not name.isdigit():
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
    """Run the command line; returns the exit status (see the module docstring)."""
    prog = "dmpmanifold"
    # the handlers record the signal too: an interrupt raised inside a __del__ or a GC callback
    # is swallowed by the interpreter, and the recorded one still ends the command (130 / 143)
    restore_signal_handlers = install_signal_handlers()
    try:
        parser = build_parser()
        try:
            args = parser.parse_args(argv)
        except SystemExit as exc:  # --help, --version, or a usage error (already printed, one line)
            return exc.code if isinstance(exc.code, int) else EXIT_USER_ERROR
        if not getattr(args, "func", None):  # a usage error: the help (what there is to run), then one line
            parser.print_help(sys.stderr)
            print(f"{prog}: error: a command is required (see {prog} --help)", file=sys.stderr)
            return EXIT_USER_ERROR
        prog = f"dmpmanifold {args.command}"
        status = int(args.func(args) or 0)
        raise_if_interrupted()  # one swallowed on the way (a __del__, a GC callback) ends it here
        sys.stdout.flush()  # a closed pipe shows here (below), not in the interpreter's last flush
        return status
    except BrokenPipeError:  # the reader went away (`| head -1`): no message, see EXIT_BROKEN_PIPE
        _stdout_to_devnull()
        return EXIT_BROKEN_PIPE
    except (DmpManifoldError, ValueError) as exc:
        print(f"{prog}: error: {_one_line(exc)}", file=sys.stderr)
        return EXIT_USER_ERROR
    except OSError as exc:
        print(f"{prog}: error: {_one_line(os_error_text(exc))}", file=sys.stderr)
        return EXIT_USER_ERROR
    except MemoryError:
        print(f"{prog}: error: out of memory; ask for a smaller size", file=sys.stderr)
        return EXIT_USER_ERROR
    except Terminated:
        _kill_workers()
        print(f"{prog}: terminated", file=sys.stderr)
        return EXIT_TERMINATED
    except KeyboardInterrupt:
        _kill_workers()
        print(f"{prog}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    finally:
        restore_signal_handlers()


def console_main() -> None:
    """The ``dmpmanifold`` console script: :func:`main`, then exit with its status.

    After an interrupt that killed a worker pool the process ends with ``os._exit``: the
    files are written or removed, the line printed and the workers gone, and the exit
    handlers left to run would only restart loky's resource tracker (see
    :func:`_kill_workers`). Called in-process, :func:`main` returns normally.
    """
    status = main()
    if _POOL_KILLED:
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(status)
    sys.exit(status)


if __name__ == "__main__":  # pragma: no cover
    console_main()
