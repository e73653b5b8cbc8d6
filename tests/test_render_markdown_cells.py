"""The report's Markdown tables keep their columns whatever a cell holds."""

import re

from dmpmanifold.study.render import render_markdown


def _columns(line: str) -> list[str]:
    # split on the pipes Markdown reads as column separators (not the escaped ones)
    return [c.strip() for c in re.split(r"(?<!\\)\|", line.strip())[1:-1]]


def test_a_pipe_or_a_newline_in_a_cell_keeps_the_rows_columns():
    # a cell "|dr|/r" split into three columns and a newline ended the row half way
    md = render_markdown([("table", (["error", "value"], [["|dr|/r", "1 %"], ["two\nlines", "2 %"]]))])
    header, rule, *rows = md.splitlines()
    assert len(_columns(header)) == 2 and rule == "|---|---|"
    assert [_columns(r) for r in rows] == [[r"\|dr\|/r", "1 %"], ["two lines", "2 %"]]


def test_plain_cells_are_written_as_they_are():
    md = render_markdown([("table", (["a", "b"], [["x", 3]]))])
    assert md == "| a | b |\n|---|---|\n| x | 3 |\n"
