"""The first-use examples of the docs run as written (a doc example that fails is a bug)."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from dmpmanifold.core import task as task_module

DOCS = Path(__file__).resolve().parent.parent / "docs"


# robot_cell.md's example throws the MuJoCo cell three times (camera off, ~4 s)
@pytest.mark.parametrize("doc", ["pose_dmp.md", "online_dmp.md", "your_own_task.md", "robot_cell.md"])
def test_python_blocks_run(doc, tmp_path, monkeypatch):
    blocks = re.findall(r"```python\n(.*?)```", (DOCS / doc).read_text(encoding="utf-8"), re.S)
    assert blocks, f"{doc} has no python example"
    monkeypatch.chdir(tmp_path)  # an example that writes files writes them here
    # the registry of a fresh session (other tests register tasks of the same name), and an
    # example that registers its task leaves nothing behind for other tests
    monkeypatch.setattr(task_module, "_FACTORIES", {})
    namespace: dict = {}
    for block in blocks:  # blocks build on each other, as a reader runs them
        exec(compile(block, f"{doc}:example", "exec"), namespace)
