"""A signal at the very start or the very end of a command has a defined outcome.

At the end: after the last exit handler the interpreter tears itself down (modules, their
objects: up to a second for a command that loaded the engine), and it puts back the default
action of every signal with a Python handler first. A Ctrl-C there killed the process after its
work was written: status 130 to the shell and no line. Now SIGINT and SIGTERM are ignored from
the last exit handler on; the command's own status stands.

At the start: the command's module is imported before its arguments are parsed (seconds for
``reproduce``), and an interrupt then said ``dmpmanifold: interrupted`` where a later one names
the command; and one during the command line's own import (``python -m dmpmanifold``) ended in
a traceback, killed by the signal.

The signals are real ones, sent by the test to the subprocess when it has printed a marker and
waits for the test to go on: no fixed delays.
"""

import signal
import subprocess
import sys

import pytest

from conftest import at_a_terminal
from late_command import RUN_AS_LATE_COMMAND

# a fake command (a module of dmpmanifold.cli not in COMMAND_HELP is always imported), whose
# output is written before it returns; an object it leaves in a module global is collected in
# the interpreter's teardown, after the exit handlers, and waits there for the test's signal
_TEARDOWN_COMMAND = """
import os, sys, types
import dmpmanifold.cli as cli
from dmpmanifold.errors import ValidationError

STATUS = int(sys.argv.pop(1))


class _WaitsInTeardown:
    def __del__(self):
        os.write(1, b"teardown\\n")
        os.read(0, 3)  # the test has sent its signal


def run(args):
    global waiting
    with open("out.txt", "w") as fh:
        fh.write("all of it\\n")
    waiting = _WaitsInTeardown()
    print("done", flush=True)
    if STATUS == 2:
        raise ValidationError("--x = 1 m is outside [2, 3] m")
    return STATUS

""" + RUN_AS_LATE_COMMAND


@pytest.mark.parametrize("command_status,line", [(0, ""), (2, "dmpmanifold late: error: --x = 1 m is outside [2, 3] m")],
                         ids=["done", "error"])
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_a_signal_in_the_interpreters_teardown_keeps_the_commands_status(tmp_path, sig, command_status, line):
    proc = subprocess.Popen(
        [sys.executable, "-c", _TEARDOWN_COMMAND, str(command_status), "late"],
        cwd=tmp_path, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        preexec_fn=at_a_terminal,
    )
    try:
        assert proc.stdout.readline() == "done\n", proc.stderr.read()
        assert proc.stdout.readline() == "teardown\n", proc.stderr.read()
        proc.send_signal(sig)
        out, err = proc.communicate("go\n", timeout=20)
    finally:
        if proc.poll() is None:
            proc.kill()
    # before: killed by the signal (-2 / -15 here, 130 / 143 in a shell), nothing said
    assert proc.returncode == command_status, err
    assert err.strip() == line, err
    assert out == ""
    assert (tmp_path / "out.txt").read_text() == "all of it\n"


# a fake command whose registration (the import of a command's module, before the arguments are
# parsed) waits for the test's signal
_SLOW_IMPORT_COMMAND = """
import os, sys, types
import dmpmanifold.cli as cli


def register(sub):
    os.write(1, b"importing\\n")
    os.read(0, 3)  # the test has sent its signal
    raise AssertionError("not interrupted")


sys.modules["dmpmanifold.cli.late"] = types.SimpleNamespace(register=register)
cli.SUBCOMMANDS += ("late",)
sys.argv = ["dmpmanifold", *sys.argv[1:]]
cli.console_main()
"""


@pytest.mark.parametrize("sig,status,word", [(signal.SIGINT, 130, "interrupted"), (signal.SIGTERM, 143, "terminated")],
                         ids=["SIGINT", "SIGTERM"])
def test_a_signal_while_the_commands_module_is_imported_names_the_command(tmp_path, sig, status, word):
    proc = subprocess.Popen(
        [sys.executable, "-c", _SLOW_IMPORT_COMMAND, "late", "--json"],
        cwd=tmp_path, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        preexec_fn=at_a_terminal,
    )
    try:
        assert proc.stdout.readline() == "importing\n", proc.stderr.read()
        proc.send_signal(sig)
        out, err = proc.communicate("go\n", timeout=20)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == status, err
    assert err.strip() == f"dmpmanifold late: {word}", err  # was "dmpmanifold: interrupted"
    assert out == ""


# a fake command writing two outputs all-or-nothing (as adapt does), stopped between them
_STAGED_COMMAND = """
import os, sys, types
import dmpmanifold.cli as cli
from dmpmanifold.cli._common import StagedOutputs


def run(args):
    with StagedOutputs() as out:
        out.stage("plan/a.csv").write_text("x_m\\n1.0\\n")
        with open(out.stage("plan/b.csv"), "w") as fh:
            fh.write("x_m\\n")
            fh.flush()
            os.write(1, b"writing\\n")
            os.read(0, 3)  # the test has sent its signal
            fh.write("2.0\\n")
    return 0

""" + RUN_AS_LATE_COMMAND


@pytest.mark.parametrize("sig,status,word", [(signal.SIGINT, 130, "interrupted"), (signal.SIGTERM, 143, "terminated")],
                         ids=["SIGINT", "SIGTERM"])
def test_a_signal_while_outputs_are_written_leaves_none_of_them(tmp_path, sig, status, word):
    # what a cluster scheduler or `timeout` sends is handled as a Ctrl-C: the staged files and
    # the folder made for them are removed, and one line says so
    proc = subprocess.Popen(
        [sys.executable, "-c", _STAGED_COMMAND, "late"],
        cwd=tmp_path, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        preexec_fn=at_a_terminal,
    )
    try:
        assert proc.stdout.readline() == "writing\n", proc.stderr.read()
        assert any((tmp_path / "plan").iterdir())  # being written
        proc.send_signal(sig)
        out, err = proc.communicate("go\n", timeout=20)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == status, err
    assert err.strip() == f"dmpmanifold late: {word}", err
    assert out == ""
    assert list(tmp_path.iterdir()) == []
