"""Every script in benchmarks/ and tools/ starts: ``--help`` prints its usage and exits, and an
argument it does not take is refused, rather than the script running for minutes (four of
them read no arguments and ran in full on ``--help``; bench_maps.py ignored ``--dmn``).

All scripts run in one subprocess (``runpy``, as ``python SCRIPT --help`` runs them): their
imports (PyTorch, MuJoCo, scikit-learn) are paid once, not 25 times (~60 s of CPU).
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SCRIPTS = sorted(str(p.relative_to(ROOT)) for d in ("benchmarks", "tools", "tools/design") for p in (ROOT / d).glob("*.py"))

_EACH_WITH_HELP = """
import contextlib, io, json, runpy, sys, traceback
results = {}
for script in sys.argv[1:]:
    out, err = io.StringIO(), io.StringIO()
    sys.argv = [script, "--help"]
    status = None
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            runpy.run_path(script, run_name="__main__")
        except SystemExit as exc:
            status = exc.code
        except BaseException:
            traceback.print_exc()
            status = "traceback"
    results[script] = {"status": status, "stdout": out.getvalue()[:300], "stderr": err.getvalue()[-2000:]}
print(json.dumps(results))
"""


def _run(*args: str, timeout_s: float = 120) -> subprocess.CompletedProcess:
    env = dict(os.environ, MPLBACKEND="Agg")
    return subprocess.run([sys.executable, *args], cwd=ROOT, env=env, capture_output=True, text=True,
                          timeout=timeout_s)


def test_every_script_is_listed():
    assert len(SCRIPTS) >= 24 and "benchmarks/bench_maps.py" in SCRIPTS and "tools/design/search_typical_throw.py" in SCRIPTS


def test_help_prints_usage_and_runs_nothing():
    # a script that ignores --help runs in full here: the timeout fails the test
    proc = _run("-c", _EACH_WITH_HELP, *SCRIPTS, timeout_s=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    results = json.loads(proc.stdout.strip().splitlines()[-1])
    bad = {s: r for s, r in results.items()
           if r["status"] not in (0, None) or not r["stdout"].startswith("usage:") or "Traceback" in r["stderr"]}
    assert not bad, bad
    assert sorted(results) == SCRIPTS


def test_an_unknown_argument_is_refused_before_any_work():
    proc = _run(str(ROOT / "benchmarks/bench_maps.py"), "--dmn")  # a typo of --dnn
    assert proc.returncode == 2
    assert "unrecognized arguments: --dmn" in proc.stderr
    assert proc.stdout == ""


def test_the_timing_flags_the_docs_name_print_their_lines():
    """The ⟨TIMING: ...⟩ commands added for docs/your_own_task.md and the README's Maps section
    run at their smallest setting and print the lines the docs will quote (no timing asserted)."""
    pour = _run(str(ROOT / "benchmarks/bench_pose_dmp.py"), "--pour3d", "--repeats", "1")
    assert pour.returncode == 0, pour.stderr[-2000:]
    assert re.search(r"^  with orientation +[\d.]+ ms$", pour.stdout, re.M), pour.stdout
    assert re.search(r"^  positions alone +[\d.]+ ms$", pour.stdout, re.M), pour.stdout
    query = _run(str(ROOT / "benchmarks/bench_maps_synthetic.py"), "--query-cost", "--q", "2", "--dnn-epochs", "2")
    assert query.returncode == 0, query.stderr[-2000:]
    assert re.search(r"^KernelEstimator\(\*\*DEFAULT_MAP_PARAMS\) on the q = 2 factorial \(8 rows\): predict_one [\d.]+ us",
                     query.stdout, re.M), query.stdout
    assert re.search(r"^DNNEstimator 8 x 64 \(2 epochs max\): predict of 1 row [\d.]+ us", query.stdout, re.M), query.stdout
