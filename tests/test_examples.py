"""The quick-start example runs end to end and writes what it promises."""

import runpy
from pathlib import Path

EXAMPLE = Path(__file__).resolve().parent.parent / "examples" / "quickstart.py"


def test_quickstart_runs(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    runpy.run_path(str(EXAMPLE), run_name="__main__")
    out = capsys.readouterr().out
    assert "is refused" in out and "predicted landing" in out
    written = {p.name for p in (tmp_path / "quickstart_out").iterdir()}
    assert {"adapter", "throw.csv", "throw_joint_trajectory.yaml", "train.csv"} <= written
