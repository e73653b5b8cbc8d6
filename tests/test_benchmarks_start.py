"""Every script in benchmarks/ and tools/ starts: ``--help`` prints its usage and exits, and an
argument it does not take is refused, rather than the script running for minutes (four of
them read no arguments and ran in full on ``--help``; bench_maps.py ignored ``--dmn``)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SCRIPTS = sorted(str(p.relative_to(ROOT)) for d in ("benchmarks", "tools", "tools/design") for p in (ROOT / d).glob("*.py"))


def _run(script: str, *args: str) -> subprocess.CompletedProcess:
    env = dict(os.environ, MPLBACKEND="Agg")
    return subprocess.run([sys.executable, str(ROOT / script), *args], cwd=ROOT, env=env,
                          capture_output=True, text=True, timeout=120)


def test_every_script_is_listed():
    assert len(SCRIPTS) >= 24 and "benchmarks/bench_maps.py" in SCRIPTS and "tools/design/search_typical_throw.py" in SCRIPTS


@pytest.mark.parametrize("script", SCRIPTS)
def test_help_prints_usage_and_runs_nothing(script):
    proc = _run(script, "--help")
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert proc.stdout.startswith("usage:"), proc.stdout[:500]
    assert "Traceback" not in proc.stderr


def test_an_unknown_argument_is_refused_before_any_work():
    proc = _run("benchmarks/bench_maps.py", "--dmn")  # a typo of --dnn
    assert proc.returncode == 2
    assert "unrecognized arguments: --dmn" in proc.stderr
    assert proc.stdout == ""
