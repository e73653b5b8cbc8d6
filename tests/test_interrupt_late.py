"""A Ctrl-C or SIGTERM that comes after the command's work is done still ends it interrupted.

The command has returned, the last check for a swallowed signal is behind it, and the process
is leaving: flushing stdout, shutting down the joblib pool (loky's exit handler, up to a second),
running the exit handlers. A signal there used to be forgotten (status 0), or to end in a
traceback, or (SIGTERM at its default again) to kill the process before its exit handlers,
leaving the pool's named semaphores to the resource tracker ("leaked semlock objects"). Now the
status is 130 (143), with the command's one line and nothing else on stderr, and the exit
handlers finish: no worker and no semaphore outlives the command.

The signal is sent by the process itself at a chosen point, not by the test after a delay: a
fake command (``late``) starts a joblib pool, prints ``done``, waits for the test to have
seen the pool, and arranges for the signal at that point.
"""

import contextlib
import os
import shutil
import signal
import subprocess
import sys
import time
import types

import pytest

import dmpmanifold.cli as cli
from conftest import at_a_terminal
from late_command import RUN_AS_LATE_COMMAND
from test_interrupt import _LINUX_SHM, _alive, _assert_nothing_outlives, _descendants, _pool_entries

# the fake command, registered as the real ones are (a module of dmpmanifold.cli that is not
# in COMMAND_HELP is always imported), run by the console script's entry point
_LATE_COMMAND = """
import atexit, os, signal, sys, threading, time, types
import dmpmanifold.cli as cli

POINT, SIG = sys.argv.pop(1), getattr(signal, sys.argv.pop(1))


def send():
    os.kill(os.getpid(), SIG)
    sum(range(10))  # bytecodes after the signal: its handler runs here


class _SendsInDel:
    def __del__(self):
        send()  # swallowed by the interpreter ("Exception ignored in ...")


class _FlushSends:
    # stdout whose next flush (the command line's own, after the command returned) gets the
    # signal inside a __del__, as when the GC runs a library's finalizer there
    def __init__(self, stream):
        self.stream, self.sent = stream, False

    def flush(self):
        if not self.sent:
            self.sent = True
            _SendsInDel()
        return self.stream.flush()

    def __getattr__(self, name):
        return getattr(self.stream, name)


def run(args):
    # registered before joblib's and multiprocessing's own (which remove the pool's semaphores),
    # so run after them: its line says the exit handlers all ran
    atexit.register(print, "exit handlers done", flush=True)
    from joblib import Parallel, delayed

    # the pool stays idle after this, as after a study's last parallel step: loky shuts it
    # down in its exit handler (threading's, run before atexit's)
    assert Parallel(n_jobs=2)(delayed(abs)(-i) for i in range(4)) == [0, 1, 2, 3]
    print("done", flush=True)
    sys.stdin.readline()  # the test has seen the pool: go on
    if POINT == "flush":
        sys.stdout = _FlushSends(sys.stdout)
    elif POINT == "pool-shutdown":
        # registered after loky's, so run just before it: the signal lands in its shutdown
        threading._register_atexit(send)
    elif POINT == "exit-handler":
        atexit.register(send)  # the first exit handler to run, before multiprocessing's
    elif POINT == "hung-exit-handler":
        def hang():  # an exit handler that does not return; the user presses Ctrl-C twice
            send()
            send()
            time.sleep(60)

        atexit.register(hang)
    return 0

""" + RUN_AS_LATE_COMMAND


@_LINUX_SHM
@pytest.mark.parametrize("point", ["flush", "pool-shutdown", "exit-handler"])
@pytest.mark.parametrize("sig,status,word", [(signal.SIGINT, 130, "interrupted"), (signal.SIGTERM, 143, "terminated")],
                         ids=["SIGINT", "SIGTERM"])
def test_a_signal_after_the_work_is_done_ends_the_command_interrupted(tmp_path, point, sig, status, word):
    proc = subprocess.Popen(
        [sys.executable, "-c", _LATE_COMMAND, point, signal.Signals(sig).name, "late"],
        cwd=tmp_path, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        preexec_fn=at_a_terminal,
    )
    try:
        assert proc.stdout.readline().strip() == "done", proc.stderr.read()
        children = _descendants(proc.pid)
        before = _pool_entries(proc.pid)
        assert len(children) >= 3 and any("sem.loky" in e for e in before), (children, before)
        try:
            out, err = proc.communicate("go\n", timeout=30)
        except subprocess.TimeoutExpired:  # orphaned workers keep its pipes open: not to outlive the test
            for pid in children:
                with contextlib.suppress(ProcessLookupError):
                    os.kill(pid, signal.SIGKILL)
            raise
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == status, err
    # one line: no traceback, no "Exception ignored", no resource tracker's leak warning
    assert err.strip() == f"dmpmanifold late: {word}", err
    assert out == "exit handlers done\n", out
    _assert_nothing_outlives(proc.pid, children, before)


@_LINUX_SHM
@pytest.mark.parametrize("sig,status,word", [(signal.SIGINT, 130, "interrupted"), (signal.SIGTERM, 143, "terminated")],
                         ids=["SIGINT", "SIGTERM"])
def test_a_second_signal_ends_a_hung_exit_at_once(tmp_path, sig, status, word):
    # held signals are only recorded while the process leaves; with an exit handler that
    # hangs, a second one must still end it (before, the first raised in the hung handler)
    proc = subprocess.Popen(
        [sys.executable, "-c", _LATE_COMMAND, "hung-exit-handler", signal.Signals(sig).name, "late"],
        cwd=tmp_path, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        preexec_fn=at_a_terminal,
    )
    try:
        assert proc.stdout.readline().strip() == "done", proc.stderr.read()
        children = _descendants(proc.pid)
        start = time.monotonic()
        out, err = proc.communicate("go\n", timeout=40)  # the handler sleeps 60 s
        took = time.monotonic() - start
    finally:
        if proc.poll() is None:
            proc.kill()
        # the forced exit skips the clean-up: the resource tracker (one of the children) does
        # it once the command is gone; only what outlives that is killed and removed, not to
        # fill /dev/shm run after run
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline and any(_alive(p) for p in children):
            time.sleep(0.2)
        for pid in children:
            with contextlib.suppress(ProcessLookupError):
                os.kill(pid, signal.SIGKILL)
        for entry in _pool_entries(proc.pid):
            if os.path.isdir(entry):
                shutil.rmtree(entry, ignore_errors=True)
            else:
                with contextlib.suppress(FileNotFoundError):
                    os.unlink(entry)
    assert proc.returncode == status, err
    assert took < 30, took
    # the line once; the resource tracker may report what the skipped clean-up left
    lines = err.splitlines()
    assert lines[0] == f"dmpmanifold late: {word}", err
    assert lines.count(f"dmpmanifold late: {word}") == 1, err
    assert out == "", out


@pytest.fixture
def signals_at_a_terminal():
    """SIGINT and SIGTERM at their defaults for the test (a suite run as a background job
    inherits SIGINT ignored, which the handlers keep), put back after it; returns them."""
    found = signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)
    signal.signal(signal.SIGINT, signal.default_int_handler)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    yield signal.default_int_handler, signal.SIG_DFL
    signal.signal(signal.SIGINT, found[0])
    signal.signal(signal.SIGTERM, found[1])


@pytest.mark.parametrize("sig,status,word", [(signal.SIGINT, 130, "interrupted"), (signal.SIGTERM, 143, "terminated")],
                         ids=["SIGINT", "SIGTERM"])
def test_in_process_a_signal_after_the_last_check_ends_main_interrupted(monkeypatch, capsys, signals_at_a_terminal, sig,
                                                                       status, word):
    # main() called by a program: the signal comes after _run's last check, held (recorded),
    # and main() still ends interrupted, then puts the caller's handlers back
    def run(args):
        print("done")
        return 0

    def register(sub):
        parser = sub.add_parser("late")
        parser.set_defaults(func=run)
        return parser

    monkeypatch.setitem(sys.modules, "dmpmanifold.cli.late", types.SimpleNamespace(register=register))
    monkeypatch.setattr(cli, "SUBCOMMANDS", cli.SUBCOMMANDS + ("late",))
    checked = cli.raise_if_interrupted

    def check_then_signal():
        checked()
        signal.raise_signal(sig)
        sum(range(10))  # bytecodes after the signal: its handler runs here

    monkeypatch.setattr(cli, "raise_if_interrupted", check_then_signal)
    assert cli.main(["late"]) == status
    captured = capsys.readouterr()
    assert captured.out == "done\n"
    assert captured.err.strip() == f"dmpmanifold late: {word}"
    assert (signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)) == signals_at_a_terminal
