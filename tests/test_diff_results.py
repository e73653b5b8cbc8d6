"""tools/diff_results.py: the before/after check of a study's numbers."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

TOOL = Path(__file__).resolve().parent.parent / "tools" / "diff_results.py"


def _run(tmp_path: Path, a: dict, b: dict) -> subprocess.CompletedProcess:
    (tmp_path / "a.json").write_text(json.dumps(a))
    (tmp_path / "b.json").write_text(json.dumps(b))
    return subprocess.run([sys.executable, str(TOOL), "a.json", "b.json"], cwd=tmp_path, capture_output=True, text=True)


def test_equal_results_apart_from_timings_pass(tmp_path):
    a = {"sizes": {"kernel": {"3": {"mae": [0.1, 0.2], "fit_time_s": 0.02}}}, "timings_s": {"total": 5}}
    b = {"sizes": {"kernel": {"3": {"mae": [0.1, 0.2], "fit_time_s": 0.09}}}, "timings_s": {"total": 7}}
    proc = _run(tmp_path, a, b)
    assert proc.returncode == 0, proc.stdout
    assert proc.stdout.startswith("0 of 2 values differ")


def test_a_changed_number_a_missing_key_and_a_shorter_list_are_named(tmp_path):
    a = {"x": {"y": 1.0, "z": 2}, "l": [1, 2, 3]}
    b = {"x": {"y": 1.0000001}, "l": [1, 2]}
    proc = _run(tmp_path, a, b)
    assert proc.returncode == 1
    assert proc.stdout.startswith("3 of 3 values differ")
    assert "/x/y: 1.0 -> 1.0000001" in proc.stdout and "/x/z" in proc.stdout and "/l: '3 items' -> '2 items'" in proc.stdout
