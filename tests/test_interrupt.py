"""A Ctrl-C (or SIGTERM) that Python swallows still stops the command.

Python raises ``KeyboardInterrupt`` wherever the main thread is; inside a ``__del__`` or a
garbage-collector callback the interpreter prints "Exception ignored" and goes on. These
tests make exactly that happen and check that the recorded signal ends the command with 130
(143), between two study units rather than after the whole study. The last tests interrupt a
real command in a subprocess while its worker pool is idle: the pool's workers, named
semaphores and memmapping folders must all be gone after it. Further signals while the command
leaves (a second Ctrl-C, a SIGTERM after it) change nothing: one line, the first one's status.
"""

import glob
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import pandas as pd
import pytest

import dmpmanifold.cli as cli
import dmpmanifold.tasks.throw.study.steps as steps
from dmpmanifold import _interrupt
from dmpmanifold.cli import main

from conftest import at_a_terminal

# the swallowed exception is the point: should pytest report one (dmpmanifold._interrupt drops
# its own from sys.unraisablehook while installed), that is expected
pytestmark = pytest.mark.filterwarnings("ignore::pytest.PytestUnraisableExceptionWarning")


@pytest.fixture(autouse=True)
def _signals_as_at_a_terminal():
    """SIGINT and SIGTERM as a command typed at a terminal finds them, for each test, and put
    back as found after it: pytest started from a shell without job control (a background job
    of a script) inherits SIGINT ignored, which the handlers rightly keep."""
    found = signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)
    signal.signal(signal.SIGINT, signal.default_int_handler)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    yield
    signal.signal(signal.SIGINT, found[0])
    signal.signal(signal.SIGTERM, found[1])


@pytest.fixture
def handlers_before():
    """SIGINT's and SIGTERM's handlers as the test found them: what ``restore()`` must put back."""
    return signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)


@pytest.fixture
def kills(monkeypatch):
    """The CLI's worker kill, recorded instead of done: in-process, a real kill would take this
    test process's own joblib pool with it; the tests at the end of this file and
    tests/test_cli_bad_inputs.py check the kill in a subprocess."""
    calls = []
    monkeypatch.setattr(cli, "_kill_workers", lambda: calls.append(True))
    return calls


class _SignalInDel:
    """Sends ``sig`` to this process from its ``__del__``: the handler's exception is ignored."""

    def __init__(self, sig: int) -> None:
        self.sig = sig

    def __del__(self) -> None:
        signal.raise_signal(self.sig)
        sum(range(10))  # bytecodes after the signal: the handler runs here, inside __del__


@pytest.mark.parametrize("sig,exc", [(signal.SIGINT, KeyboardInterrupt), (signal.SIGTERM, _interrupt.Terminated)])
def test_a_signal_swallowed_in_a_del_is_recorded_and_raised_again(sig, exc, handlers_before):
    restore = _interrupt.install()
    try:
        assert _interrupt.interrupted() is None
        _SignalInDel(sig)  # dropped at once: __del__ runs, its exception is swallowed
        assert _interrupt.interrupted() is exc
        with pytest.raises(exc):
            _interrupt.raise_if_interrupted()
    finally:
        restore()
    assert signal.getsignal(signal.SIGINT) is handlers_before[0]
    assert _interrupt.interrupted() is None  # forgotten: a later library call runs normally
    _interrupt.raise_if_interrupted()


@pytest.mark.parametrize("sig,exc", [(signal.SIGINT, KeyboardInterrupt), (signal.SIGTERM, _interrupt.Terminated)])
def test_the_first_signal_ignores_the_next_ones_before_it_raises(sig, exc, handlers_before):
    # a second signal while the first one's exception unwinds would start a new one in a
    # finally block, an except clause or an exit handler: a traceback instead of 130 / 143
    restore = _interrupt.install()
    try:
        with pytest.raises(exc):
            signal.raise_signal(sig)
            sum(range(10))
        assert signal.getsignal(signal.SIGINT) is signal.SIG_IGN
        assert signal.getsignal(signal.SIGTERM) is signal.SIG_IGN
        for again in (signal.SIGINT, signal.SIGTERM, sig):
            signal.raise_signal(again)  # ignored: nothing raised
            sum(range(10))
        assert _interrupt.interrupted() is exc
    finally:
        restore()
    assert signal.getsignal(signal.SIGINT) is handlers_before[0]
    assert signal.getsignal(signal.SIGTERM) is handlers_before[1]


@pytest.mark.skipif(not hasattr(signal, "pthread_kill"), reason="needs pthread_sigmask and pthread_kill")
def test_a_sigterm_just_after_the_ctrl_c_is_not_reported_as_a_race(monkeypatch):
    # both come in before the first handler runs (here: both sent to the main thread while it
    # blocks them, so that no other thread takes one early); the SIGINT handler ignores
    # SIGTERM, and CPython then reports the pending one "ignored due to race condition"
    # through sys.unraisablehook: a traceback printed over the command's line
    reports = []
    monkeypatch.setattr(sys, "unraisablehook", reports.append)
    restore = _interrupt.install()
    both = {signal.SIGINT, signal.SIGTERM}
    try:
        with pytest.raises(KeyboardInterrupt) as first:
            signal.pthread_sigmask(signal.SIG_BLOCK, both)
            try:
                signal.pthread_kill(threading.main_thread().ident, signal.SIGINT)
                signal.pthread_kill(threading.main_thread().ident, signal.SIGTERM)
            finally:
                signal.pthread_sigmask(signal.SIG_UNBLOCK, both)
        # the first handler raised and left the SIGTERM pending; pthread_sigmask checks the
        # pending signals (as the interpreter does soon after): the SIGTERM is handled here
        signal.pthread_sigmask(signal.SIG_BLOCK, ())
    finally:
        restore()
    assert first.type is KeyboardInterrupt
    assert [str(r.exc_value) for r in reports] == []
    assert _interrupt.interrupted() is None


def test_after_a_swallowed_interrupt_a_further_ctrl_c_raises_again(handlers_before):
    # the swallowed one is not unwinding anything: the command goes on to the next unit, and
    # a Ctrl-C meanwhile must still stop it; raising the recorded one ignores the signals again
    restore = _interrupt.install()
    try:
        _SignalInDel(signal.SIGINT)
        assert _interrupt.interrupted() is KeyboardInterrupt
        assert signal.getsignal(signal.SIGINT) is _interrupt._on_sigint
        with pytest.raises(KeyboardInterrupt):
            signal.raise_signal(signal.SIGINT)
            sum(range(10))
        _SignalInDel(signal.SIGINT)  # ignored now: not even swallowed
        assert signal.getsignal(signal.SIGINT) is signal.SIG_IGN
        restore()
        restore = _interrupt.install()
        _SignalInDel(signal.SIGTERM)
        with pytest.raises(_interrupt.Terminated):
            _interrupt.raise_if_interrupted()
        assert signal.getsignal(signal.SIGINT) is signal.SIG_IGN
        assert signal.getsignal(signal.SIGTERM) is signal.SIG_IGN
    finally:
        restore()
    assert signal.getsignal(signal.SIGINT) is handlers_before[0]
    assert signal.getsignal(signal.SIGTERM) is handlers_before[1]


@pytest.mark.parametrize("sig,status,word", [(signal.SIGINT, 130, "interrupted"), (signal.SIGTERM, 143, "terminated")])
def test_reproduce_stops_after_the_unit_whose_interrupt_was_swallowed(tmp_path, monkeypatch, capsys, kills, handlers_before, sig, status,
                                                                     word):
    calls = []
    real = steps.unit_kernels

    def unit(*args, **kwargs):
        calls.append(args[1:])
        if len(calls) == 1:
            _SignalInDel(sig)
        return real(*args, **kwargs)

    monkeypatch.setattr(steps, "unit_kernels", unit)
    monkeypatch.chdir(tmp_path)
    code = main(["reproduce", "--quick", "--out", "r", "--jobs", "1", "--no-progress"])
    assert code == status
    assert capsys.readouterr().err.strip().endswith(f"dmpmanifold reproduce: {word}")
    assert len(calls) == 1, "the study went on after the interrupt"
    assert kills == [True]
    assert not (tmp_path / "r" / "index.html").exists()
    assert signal.getsignal(signal.SIGINT) is handlers_before[0]
    assert signal.getsignal(signal.SIGTERM) is handlers_before[1]
    assert _interrupt.interrupted() is None


def test_a_mujoco_data_set_stops_after_the_throw_whose_interrupt_was_swallowed(tmp_path, monkeypatch, capsys, kills):
    import dmpmanifold.tasks.throw.engine.sim as sim

    calls = []
    real = sim._execute

    def execute(*args, **kwargs):
        calls.append(1)
        if len(calls) == 1:
            _SignalInDel(signal.SIGINT)
        return real(*args, **kwargs)

    monkeypatch.setattr(sim, "_execute", execute)
    monkeypatch.chdir(tmp_path)
    code = main(["dataset", "--member", "single", "--flight", "mujoco", "--design", "factorial", "--q", "2",
                 "--out", "d.csv", "--jobs", "1"])
    assert code == 130
    assert capsys.readouterr().err.strip().endswith("dmpmanifold dataset: interrupted")
    assert len(calls) == 1, "the data set went on after the interrupt"
    assert not (tmp_path / "d.csv").exists()
    assert kills == [True]


# a real command run by the console script's entry point; "ready" once the data set's first
# throw runs, so that the test's SIGINT is a Ctrl-C in the middle of the work
_ANNOUNCED_COMMAND = """
import sys
import dmpmanifold.cli as cli
import dmpmanifold.tasks.throw.engine.sim as sim
execute = sim._execute
def announce(*args, **kwargs):
    print("ready", flush=True)
    return execute(*args, **kwargs)
sim._execute = announce
sys.argv = ["dmpmanifold", *sys.argv[1:]]
cli.console_main()
"""
# the same after a joblib pool left idle, as between two steps of a study (the parent busy,
# the workers waiting)
_IDLE_POOL_THEN_COMMAND = """
from joblib import Parallel, delayed
Parallel(n_jobs=2)(delayed(abs)(-i) for i in range(4))
""" + _ANNOUNCED_COMMAND


def _descendants(pid: int) -> set[int]:
    parents = {}
    for name in os.listdir("/proc"):
        if name.isdigit():
            try:
                parents[int(name)] = int(Path(f"/proc/{name}/stat").read_bytes().rsplit(b")", 1)[1].split()[1])
            except (OSError, IndexError, ValueError):
                continue
    found, todo = set(), [pid]
    while todo:
        parent = todo.pop()
        kids = {p for p, pp in parents.items() if pp == parent}
        found |= kids
        todo.extend(kids)
    return found


def _alive(pid: int) -> bool:
    try:
        return Path(f"/proc/{pid}/stat").read_bytes().rsplit(b")", 1)[1].split()[0] != b"Z"
    except (OSError, IndexError):
        return False


def _pool_entries(pid: int) -> list[str]:
    """The named semaphores and memmapping folders of process ``pid``'s joblib pool (their
    names carry the pid of the process that made them)."""
    roots = {"/dev/shm", tempfile.gettempdir(), *filter(None, [os.environ.get("JOBLIB_TEMP_FOLDER")])}
    return sorted(glob.glob(f"/dev/shm/sem.loky-{pid}-*")
                  + [e for r in roots for e in glob.glob(os.path.join(r, f"joblib_memmapping_folder_{pid}_*"))])


def _interrupt_with_an_idle_pool(folder: Path, sig: int, prelude: str = ""):
    """Run :data:`_IDLE_POOL_THEN_COMMAND` (``prelude`` first), send ``sig`` during its data set;
    returns its pid, status, stderr, seconds to exit, children and pool entries before."""
    proc = subprocess.Popen(
        [sys.executable, "-c", prelude + _IDLE_POOL_THEN_COMMAND, "dataset", "--member", "single", "--flight", "mujoco",
         "--design", "factorial", "--q", "4", "--out", "d.csv", "--jobs", "1"],
        cwd=folder, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, preexec_fn=at_a_terminal,
    )
    try:
        assert proc.stdout.readline().strip() == "ready", proc.stderr.read()
        children = _descendants(proc.pid)
        before = _pool_entries(proc.pid)
        assert len(children) >= 3 and any("sem.loky" in e for e in before), (children, before)
        proc.send_signal(sig)
        started = time.monotonic()
        _, err = proc.communicate(timeout=30)
        return proc.pid, proc.returncode, err, time.monotonic() - started, children, before
    finally:
        if proc.poll() is None:
            proc.kill()


def _assert_nothing_outlives(pid: int, children: set[int], before: list[str]) -> None:
    # the resource trackers finish their clean-up just after the command: give them a moment
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline and (any(_alive(p) for p in children) or _pool_entries(pid)):
        time.sleep(0.2)
    assert not [p for p in children if _alive(p)], "worker processes outlived the command"
    left = _pool_entries(pid)
    for entry in left:  # not to fill /dev/shm run after run while this fails
        if os.path.isdir(entry):
            shutil.rmtree(entry, ignore_errors=True)
        else:
            os.unlink(entry)
    assert left == [], f"left behind (of {before})"


_LINUX_SHM = pytest.mark.skipif(not sys.platform.startswith("linux") or not os.path.isdir("/dev/shm"),
                                reason="reads /proc and /dev/shm")


@_LINUX_SHM
@pytest.mark.parametrize("sig,status,word", [(signal.SIGINT, 130, "interrupted"), (signal.SIGTERM, 143, "terminated")],
                         ids=["SIGINT", "SIGTERM"])
def test_an_interrupt_with_an_idle_pool_leaves_no_semaphores_folders_or_workers(tmp_path, sig, status, word):
    # the interrupt never passes through joblib here, so none of joblib's own clean-up runs:
    # the console script's kill is all there is, and it must let the pool's entries be removed
    pid, code, err, took, children, before = _interrupt_with_an_idle_pool(tmp_path, sig)
    assert code == status, err
    assert err.strip() == f"dmpmanifold dataset: {word}", err
    assert took < 10, f"the command took {took:.1f} s to exit after the interrupt"
    assert not (tmp_path / "d.csv").exists()
    _assert_nothing_outlives(pid, children, before)


# joblib's pool shutdown made to hang, and the console script's deadline for it cut to 1 s
_WEDGED_POOL = """
import time, joblib.executor, dmpmanifold.cli
joblib.executor.MemmappingExecutor.terminate = lambda self, kill_workers=False: time.sleep(600)
dmpmanifold.cli._POOL_SHUTDOWN_TIMEOUT_S = 1.0
"""


@_LINUX_SHM
def test_an_interrupt_whose_pool_shutdown_hangs_still_exits_promptly_and_kills_the_workers(tmp_path):
    pid, code, err, took, children, before = _interrupt_with_an_idle_pool(tmp_path, signal.SIGINT, _WEDGED_POOL)
    assert code == 130, err
    # then the resource trackers remove the pool's entries, and say so (warnings after the line)
    assert err.strip().splitlines()[0] == "dmpmanifold dataset: interrupted", err
    assert took < 8, f"the command took {took:.1f} s to exit after the interrupt"
    _assert_nothing_outlives(pid, children, before)


# the interrupt's one line and the exit handlers made slow, each announced on stdout, so that
# the test's further signals land there: where they used to end in a traceback (the raising
# handler still installed while the line is written, when no pool was started: a Ctrl-C there
# escaped main()) or kill the process (SIGTERM back to its default once main() returned: the
# exit handlers cut short, status -15)
_SLOW_MESSAGE_AND_EXIT = """
import atexit, sys, time
class _SlowMessage:
    def __init__(self, stream):
        self.stream = stream
    def write(self, text):
        if text.startswith("dmpmanifold "):
            print("message", flush=True)
            time.sleep(0.5)
        return self.stream.write(text)
    def __getattr__(self, name):
        return getattr(self.stream, name)
sys.stderr = _SlowMessage(sys.stderr)
def _slow_exit():
    print("exiting", flush=True)
    time.sleep(0.5)
atexit.register(_slow_exit)
"""


@_LINUX_SHM
@pytest.mark.parametrize("sig,status,word", [(signal.SIGINT, 130, "interrupted"), (signal.SIGTERM, 143, "terminated")],
                         ids=["SIGINT", "SIGTERM"])
def test_further_signals_while_the_command_leaves_change_nothing(tmp_path, sig, status, word):
    # no pool (--jobs 1, none left idle): nothing but the handlers kept a second signal out
    proc = subprocess.Popen(
        [sys.executable, "-c", _SLOW_MESSAGE_AND_EXIT + _ANNOUNCED_COMMAND, "dataset", "--member", "single", "--flight",
         "mujoco", "--design", "factorial", "--q", "4", "--out", "d.csv", "--jobs", "1"],
        cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, preexec_fn=at_a_terminal,
    )
    try:
        assert proc.stdout.readline().strip() == "ready", proc.stderr.read()
        children = _descendants(proc.pid)
        proc.send_signal(sig)
        for point in ("message", "exiting"):
            line = proc.stdout.readline().strip()
            if line != point:  # the process is gone (a traceback, a kill): the asserts below say so
                break
            for again in (signal.SIGINT, signal.SIGTERM, signal.SIGINT):
                proc.send_signal(again)
                time.sleep(0.02)
        _, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == status, err
    assert err.strip() == f"dmpmanifold dataset: {word}", err
    assert not (tmp_path / "d.csv").exists()
    _assert_nothing_outlives(proc.pid, children, [])


# a Ctrl-C landing in a weakref callback (as when the GC runs WeakKeyDictionary's): Python
# swallows its KeyboardInterrupt and prints "Exception ignored in: <function ...>" with the
# traceback, which used to come before the command's own line
_CTRL_C_IN_A_WEAKREF_CALLBACK = """
import os, signal, sys, weakref
import dmpmanifold.cli as cli
import dmpmanifold.tasks.throw.engine.sim as sim
class _Key:
    pass
def _callback(ref):
    os.kill(os.getpid(), signal.SIGINT)
    sum(range(10))  # bytecodes after the signal: the handler runs here, inside the callback
_refs, _calls, execute = [], [], sim._execute
def first_interrupted(*args, **kwargs):
    _calls.append(1)
    if len(_calls) == 1:
        key = _Key()
        _refs.append(weakref.ref(key, _callback))
        del key  # the callback runs here
    print("throw", flush=True)
    return execute(*args, **kwargs)
sim._execute = first_interrupted
sys.argv = ["dmpmanifold", *sys.argv[1:]]
cli.console_main()
"""


def test_a_ctrl_c_swallowed_in_a_weakref_callback_prints_only_the_commands_line(tmp_path):
    proc = subprocess.run(
        [sys.executable, "-c", _CTRL_C_IN_A_WEAKREF_CALLBACK, "dataset", "--member", "single", "--flight", "mujoco",
         "--design", "factorial", "--q", "4", "--out", "d.csv", "--jobs", "1"],
        cwd=tmp_path, capture_output=True, text=True, timeout=120, preexec_fn=at_a_terminal,
    )
    assert proc.returncode == 130, proc.stderr
    assert proc.stderr.strip() == "dmpmanifold dataset: interrupted", proc.stderr
    assert proc.stdout.split() == ["throw"], "the data set went on after the interrupt"
    assert not (tmp_path / "d.csv").exists()


# ----------------------------------------------------------------------------- inherited ignore

def test_a_signal_inherited_ignored_stays_ignored_and_the_other_is_handled(handlers_before):
    # a shell script's background job (`dmpmanifold reproduce ... &`) starts with SIGINT
    # ignored so that the script's Ctrl-C does not reach it; Python keeps that, and so must we
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    restore = _interrupt.install()
    try:
        assert signal.getsignal(signal.SIGINT) is signal.SIG_IGN
        assert signal.getsignal(signal.SIGTERM) is _interrupt._on_sigterm
        signal.raise_signal(signal.SIGINT)
        assert _interrupt.interrupted() is None
        # a swallowed SIGTERM re-arms the handlers: still not the ignored SIGINT's
        _SignalInDel(signal.SIGTERM)
        assert _interrupt.interrupted() is _interrupt.Terminated
        assert signal.getsignal(signal.SIGINT) is signal.SIG_IGN
        assert signal.getsignal(signal.SIGTERM) is _interrupt._on_sigterm
    finally:
        restore()
    assert signal.getsignal(signal.SIGINT) is signal.SIG_IGN
    assert signal.getsignal(signal.SIGTERM) is handlers_before[1]


def _keep_sigint_ignored() -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)


def test_a_command_started_with_sigint_ignored_goes_on_after_a_ctrl_c(tmp_path):
    proc = subprocess.Popen(
        [sys.executable, "-c", _ANNOUNCED_COMMAND, "dataset", "--member", "single", "--flight", "mujoco",
         "--design", "factorial", "--q", "4", "--out", "d.csv", "--jobs", "1"],
        cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, preexec_fn=_keep_sigint_ignored,
    )
    try:
        assert proc.stdout.readline().strip() == "ready", proc.stderr.read()
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, err
    assert "interrupted" not in err
    assert len(pd.read_csv(tmp_path / "d.csv")) > 0
