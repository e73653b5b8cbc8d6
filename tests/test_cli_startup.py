"""The command line's start-up: ``dmpmanifold --help`` (and a mistyped command) is answered
without importing any command's module, and a command imports its own only.

Every command's module used to be imported to build the parser, so each start-up, ``--help``
included, imported scikit-learn, pandas and SciPy (~2.3 s wall for ``--help``). The top-level
help now comes from :data:`dmpmanifold.cli.COMMAND_HELP`, which must say what the modules
register.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys

import dmpmanifold.cli as cli

# what `--help` must not import: the libraries of the commands' modules
HEAVY = ("sklearn", "pandas", "scipy", "torch", "mujoco", "cv2", "matplotlib")

_PROBE = """
import contextlib, io, json, sys
from dmpmanifold.cli import main
out = io.StringIO()
with contextlib.redirect_stdout(out), contextlib.redirect_stderr(out):
    status = main(sys.argv[1:])
print(json.dumps({"status": status, "text": out.getvalue(),
                  "loaded": sorted(m for m in sys.modules if m.split(".")[0] in %r)}))
""" % (HEAVY,)


def _probe(*argv: str) -> dict:
    proc = subprocess.run([sys.executable, "-c", _PROBE, *argv], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout.strip().splitlines()[-1])


def _full_help() -> str:
    return cli.build_parser().format_help()  # every module imported, as before


def test_the_top_level_help_names_what_each_module_registers():
    parser = cli.build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    registered = {a.dest: a.help for a in sub._choices_actions}
    assert registered == cli.COMMAND_HELP
    assert list(registered) == list(cli.COMMAND_HELP)  # the same order in --help


def test_help_imports_no_command_module_and_prints_the_same_text():
    result = _probe("--help")
    assert result["status"] == 0
    assert result["loaded"] == [], result["loaded"]
    assert result["text"] == _full_help()


def test_a_mistyped_command_is_refused_without_the_commands_imports():
    result = _probe("fitt", "--data", "x.csv")
    assert result["status"] == cli.EXIT_USER_ERROR
    assert "invalid choice: 'fitt'" in result["text"] and "'fit'" in result["text"]
    assert result["loaded"] == []


def test_a_command_imports_its_own_module_only():
    result = _probe("detect-landing", "--help")
    assert result["status"] == 0 and "--calibration" in result["text"]
    assert "sklearn" not in result["loaded"] and "torch" not in result["loaded"], result["loaded"]
    fit = _probe("fit", "--help")
    assert fit["status"] == 0 and "--method" in fit["text"]
