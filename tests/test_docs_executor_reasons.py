"""docs/your_own_task.md's executor section shows Executor.execute_with_reasons and reason_class
(added in 14f1437, undocumented there), with an example whose quoted attrs are what it gives."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from dmpmanifold.core import task as task_module

DOC = Path(__file__).resolve().parent.parent / "docs" / "your_own_task.md"


def test_the_reasons_example_gives_what_the_doc_quotes(tmp_path, monkeypatch):
    text = DOC.read_text(encoding="utf-8")
    section = text[text.index("## Where the data come from: executors"):]
    section = section[:section.index("\n## ", 4)]
    for name in ("execute_with_reasons", "reason_class", 'attrs["failures"]', "NO_REASON", "failed_reasons"):
        assert name in section, name
    blocks = re.findall(r"```python\n(.*?)```", text, re.S)
    example = next(b for b in blocks if "def execute_with_reasons" in b)
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(task_module, "_FACTORIES", {})
    ns: dict = {}
    for block in blocks[: blocks.index(example) + 1]:  # as a reader runs them, up to this one
        exec(compile(block, "your_own_task.md:example", "exec"), ns)
    table, executor = ns["table"], ns["ReachLimited"]()
    assert table.attrs["n_failed"] == 2 and len(table) == 23
    (cls, first), = table.attrs["failures"].items()
    assert cls == "the arm cannot reach the goal"
    assert first["count"] == 2 and first["first_run"] == 23
    assert first["first_goal_x_m"] == 1.2 and first["first_goal_y_m"] == pytest.approx(0.45, abs=1e-12)
    assert first["first_reason"] == "the arm cannot reach the goal: 1.282 m > 1.25 m"
    quoted = example[example.index('table.attrs["failures"]'):]
    for piece in ("'count': 2", "'first_run': 23", "'first_goal_x_m': 1.2", "'first_goal_y_m': 0.45",
                  "'first_reason': 'the arm cannot reach the goal: 1.282 m > 1.25 m'"):
        assert piece in quoted, piece
    assert executor.reason_class("the arm cannot reach the goal: 1.342 m > 1.25 m") == cls
    assert executor.reason_class("") == "no reason given"
    assert "2 failed run(s) dropped: 2 the arm cannot reach the goal" in section
