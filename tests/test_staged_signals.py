"""A signal in a step that must not be cut in two has a defined outcome, and never a traceback.

- Between two renames of a command's outputs into place (:class:`StagedOutputs`): the first
  ones were left in place and the others not, while the command said "interrupted". The set
  is now completed first; then the interrupt ends the command (130 / 143), its line saying
  the outputs were written.
- While the command line writes an error's one line: the Ctrl-C escaped the other ``except``
  clauses as a traceback (status -2). The error's status stands now.
- In the first milliseconds of ``python -m dmpmanifold``, while the command line is imported:
  a traceback (a SIGTERM killed the process without a line). Now ``dmpmanifold: interrupted``
  and 130 (``terminated``, 143).

The signals are real ones: sent by the test to the subprocess when it has printed a marker and
waits for the test to go on (no fixed delays), or sent by the process to itself.
"""

import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

import dmpmanifold
from dmpmanifold import _interrupt
from dmpmanifold.cli._common import StagedOutputs

from conftest import at_a_terminal
from late_command import RUN_AS_LATE_COMMAND

# the code under test, absolute: the subprocesses run in tmp_path
_SRC = str(Path(dmpmanifold.__file__).resolve().parents[1])

_SIGNALS = [(signal.SIGINT, 130, "interrupted"), (signal.SIGTERM, 143, "terminated")]


def _start(tmp_path, args, *, pythonpath=(), preexec_fn=at_a_terminal):
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([*map(str, pythonpath), _SRC]))
    return subprocess.Popen([sys.executable, *args], cwd=tmp_path, env=env, stdin=subprocess.PIPE,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, preexec_fn=preexec_fn)


def _line(err: str) -> str:
    """The process's one line on stderr (no traceback)."""
    assert "Traceback" not in err, err
    return err.strip()


def _signal_at(proc, marker, sig):
    """Wait for ``marker`` on the process's stdout, send ``sig``, let it go on; (stdout, stderr)."""
    try:
        assert proc.stdout.readline() == marker, proc.stderr.read()
        proc.send_signal(sig)
        return proc.communicate("go\n", timeout=20)
    finally:
        if proc.poll() is None:
            proc.kill()


# a fake command (a module of dmpmanifold.cli not in COMMAND_HELP is always imported) writing two
# outputs all-or-nothing, as adapt does; the test's signal comes after the first rename
_RENAMES_COMMAND = """
import os, sys, types
import dmpmanifold.cli as cli
from dmpmanifold.cli._common import StagedOutputs

_replace = os.replace
renamed = []


def replace(src, dst):
    _replace(src, dst)
    renamed.append(dst)
    if len(renamed) == 1:
        os.write(1, b"renamed\\n")
        os.read(0, 3)  # the test has sent its signal


os.replace = replace


def run(args):
    with StagedOutputs() as out:
        out.stage("plan/a.csv").write_text("x_m\\n1.0\\n")
        out.stage("plan/b.csv").write_text("x_m\\n2.0\\n")
    print("after the outputs")
    return 0

""" + RUN_AS_LATE_COMMAND


@pytest.mark.parametrize("sig,status,word", _SIGNALS, ids=["SIGINT", "SIGTERM"])
def test_a_signal_between_two_renames_leaves_the_whole_new_set(tmp_path, sig, status, word):
    plan = tmp_path / "plan"
    plan.mkdir()
    for name in ("a.csv", "b.csv"):  # an earlier run's: before, a.csv was new and b.csv this one
        (plan / name).write_text("x_m\n0.0\n")
    proc = _start(tmp_path, ["-c", _RENAMES_COMMAND, "late"])
    out, err = _signal_at(proc, "renamed\n", sig)
    assert (plan / "a.csv").read_text() == "x_m\n1.0\n"
    assert (plan / "b.csv").read_text() == "x_m\n2.0\n", err
    assert sorted(p.name for p in plan.iterdir()) == ["a.csv", "b.csv"]  # no temporary left
    # the command ends there (its status says it did not finish), and says what it left
    assert proc.returncode == status, err
    assert _line(err) == f"dmpmanifold late: {word}; its outputs were written (plan/a.csv, plan/b.csv)"
    assert out == ""


@pytest.fixture
def _default_handlers():
    """Python's own SIGINT handler (and SIGTERM's default) for the test, the old ones after it."""
    old = {sig: signal.getsignal(sig) for sig in (signal.SIGINT, signal.SIGTERM)}
    signal.signal(signal.SIGINT, signal.default_int_handler)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    try:
        yield
    finally:
        for sig, handler in old.items():
            signal.signal(sig, handler)


def _signalling_replace(monkeypatch, sig):
    """``os.replace`` that sends ``sig`` to this process after its first rename."""
    real = os.replace
    renamed = []

    def replace(src, dst):
        real(src, dst)
        renamed.append(Path(dst).name)
        if len(renamed) == 1:
            os.kill(os.getpid(), sig)  # its Python handler runs before the next rename

    monkeypatch.setattr(os, "replace", replace)
    return renamed


def _write_two(folder: Path) -> None:
    with StagedOutputs() as out:
        out.stage(folder / "a.csv").write_text("a\n")
        out.stage(folder / "b.csv").write_text("b\n")


def test_without_the_command_lines_handlers_the_interrupt_comes_after_the_whole_set(tmp_path, monkeypatch,
                                                                                   _default_handlers):
    renamed = _signalling_replace(monkeypatch, signal.SIGINT)
    with pytest.raises(KeyboardInterrupt) as info:
        _write_two(tmp_path)
    assert renamed == ["a.csv", "b.csv"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.csv", "b.csv"]
    assert getattr(info.value, _interrupt.WRITTEN) == (str(tmp_path / "a.csv"), str(tmp_path / "b.csv"))
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler  # put back


def test_with_the_command_lines_handlers_the_signal_is_recorded_and_raised_after_the_set(tmp_path, monkeypatch,
                                                                                       _default_handlers):
    restore = _interrupt.install()
    try:
        renamed = _signalling_replace(monkeypatch, signal.SIGTERM)
        with pytest.raises(_interrupt.Terminated):
            _write_two(tmp_path)
        assert renamed == ["a.csv", "b.csv"]
        assert _interrupt.interrupted() is _interrupt.Terminated
        # raised as by the handler itself: no second signal in the clean-up
        assert signal.getsignal(signal.SIGINT) == signal.SIG_IGN
    finally:
        restore()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.csv", "b.csv"]


def test_an_ignored_signal_stays_ignored_while_deferred(_default_handlers):
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    with _interrupt.deferred():
        assert signal.getsignal(signal.SIGINT) == signal.SIG_IGN
        os.kill(os.getpid(), signal.SIGINT)
    assert signal.getsignal(signal.SIGINT) == signal.SIG_IGN
    assert signal.getsignal(signal.SIGTERM) == signal.SIG_DFL


# a fake command failing with an error the user can act on, whose one line waits for the test's
# signal while it is written; HOLD=1: the signal comes as the error block begins, before its hold
_ERROR_COMMAND = """
import os, sys, types
import dmpmanifold.cli as cli
from dmpmanifold.errors import ValidationError

KIND = sys.argv.pop(1)


class _WaitsWhileWritten:
    def __init__(self, stream):
        self.stream, self.waited = stream, False

    def write(self, text):
        if not self.waited:
            self.waited = True
            os.write(1, b"writing\\n")
            os.read(0, 3)  # the test has sent its signal
        return self.stream.write(text)

    def __getattr__(self, name):
        return getattr(self.stream, name)


def run(args):
    if KIND == "before-hold":
        hold = cli.hold_signals

        def late_hold(*a, **k):
            os.write(1, b"writing\\n")
            os.read(0, 3)
            return hold(*a, **k)

        cli.hold_signals = late_hold
    else:
        sys.stderr = _WaitsWhileWritten(sys.stderr)
    if KIND == "oserror":
        raise FileNotFoundError(2, "No such file or directory", "in.csv")
    raise ValidationError("--x = 1 m is outside [2, 3] m")

""" + RUN_AS_LATE_COMMAND


@pytest.mark.parametrize("kind,line", [("validation", "dmpmanifold late: error: --x = 1 m is outside [2, 3] m"),
                                       ("oserror", "dmpmanifold late: error: in.csv: No such file or directory")])
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_a_signal_while_the_error_line_is_written_keeps_the_errors_status(tmp_path, sig, kind, line):
    proc = _start(tmp_path, ["-c", _ERROR_COMMAND, kind, "late"])
    out, err = _signal_at(proc, "writing\n", sig)
    # before: a traceback, status -2 (killed by SIGINT, as Python leaves on an uncaught Ctrl-C)
    assert proc.returncode == 2, err
    assert _line(err) == line
    assert out == ""


@pytest.mark.parametrize("sig,status,word", _SIGNALS, ids=["SIGINT", "SIGTERM"])
def test_a_signal_as_an_error_block_begins_is_the_interrupt_line(tmp_path, sig, status, word):
    proc = _start(tmp_path, ["-c", _ERROR_COMMAND, "before-hold", "late"])
    out, err = _signal_at(proc, "writing\n", sig)
    assert proc.returncode == status, err
    assert _line(err) == f"dmpmanifold late: {word}"
    assert out == ""


# imported first at start-up (site): the import of WAIT_FOR waits for the test's signal
_SITECUSTOMIZE = """
import os, sys


class _WaitAtImport:
    def find_spec(self, name, path=None, target=None):
        if name == os.environ["WAIT_FOR"]:
            sys.meta_path.remove(self)
            os.write(1, b"importing\\n")
            os.read(0, 3)  # the test has sent its signal
        return None


sys.meta_path.insert(0, _WaitAtImport())
"""


def _start_module(tmp_path, wait_for, args, **kwargs):
    hook = tmp_path / "hook"
    hook.mkdir()
    (hook / "sitecustomize.py").write_text(_SITECUSTOMIZE)
    os.environ["WAIT_FOR"] = wait_for
    try:
        return _start(tmp_path, ["-m", "dmpmanifold", *args], pythonpath=[hook], **kwargs)
    finally:
        del os.environ["WAIT_FOR"]


@pytest.mark.parametrize("sig,status,word", _SIGNALS, ids=["SIGINT", "SIGTERM"])
def test_a_signal_while_python_m_imports_the_command_line(tmp_path, sig, status, word):
    proc = _start_module(tmp_path, "dmpmanifold.cli", ["ranges", "--help"])
    out, err = _signal_at(proc, "importing\n", sig)
    # before: a traceback and -2 (SIGINT); killed, -15 and no line (SIGTERM)
    assert proc.returncode == status, err
    assert _line(err) == f"dmpmanifold: {word}"  # the command is not known yet
    assert out == ""


def test_python_m_leaves_an_inherited_ignored_sigint_ignored(tmp_path):
    def background_job():  # as a shell script's `dmpmanifold ... &`
        at_a_terminal()
        signal.signal(signal.SIGINT, signal.SIG_IGN)

    proc = _start_module(tmp_path, "dmpmanifold.cli", ["--version"], preexec_fn=background_job)
    out, err = _signal_at(proc, "importing\n", signal.SIGINT)
    assert proc.returncode == 0, err
    assert out.strip() == f"dmpmanifold {dmpmanifold.__version__}"


def test_python_m_hands_over_to_the_command_lines_handlers(tmp_path):
    # the command's module is imported after console_main installed its handlers: the line names
    # the command (the early handler would say "dmpmanifold: interrupted")
    proc = _start_module(tmp_path, "dmpmanifold.cli.ranges", ["ranges", "--help"])
    out, err = _signal_at(proc, "importing\n", signal.SIGINT)
    assert proc.returncode == 130, err
    assert _line(err) == "dmpmanifold ranges: interrupted"
    assert out == ""
