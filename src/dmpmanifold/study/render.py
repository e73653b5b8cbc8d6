"""A report as a list of blocks (headings, paragraphs, lists, tables, figures), rendered to
Markdown and to one self-contained HTML page, so the two formats never disagree.

A block is ``(kind, value)``: ``("h1"|"h2"|"h3", text)``, ``("p", text)``, ``("list", [text])``,
``("table", (header, rows))`` or ``("figure", (relative_png_path, caption))``.
"""

from __future__ import annotations

import base64
import html
import json
from pathlib import Path
from typing import Any

from .._json import to_jsonable

Block = tuple[str, Any]


def _md_cell(value: object) -> str:
    # a '|' in a cell (|dr|/r) split it into two columns and a newline ended the row
    return str(value).replace("|", r"\|").replace("\n", " ")


def _md_table(header: list[str], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(map(_md_cell, header)) + " |", "|" + "|".join("---" for _ in header) + "|"]
    lines += ["| " + " | ".join(map(_md_cell, r)) + " |" for r in rows]
    return "\n".join(lines)


def render_markdown(blocks: list[Block]) -> str:
    out = []
    for kind, val in blocks:
        if kind in ("h1", "h2", "h3"):
            out.append("#" * int(kind[1]) + " " + val)
        elif kind == "p":
            out.append(val)
        elif kind == "list":
            out.append("\n".join(f"- {x}" for x in val))
        elif kind == "table":
            out.append(_md_table(*val))
        elif kind == "figure":
            out.append(f"![{val[1]}]({val[0]})\n\n*{val[1]}*")
    return "\n\n".join(out) + "\n"


_CSS = """body{font-family:system-ui,-apple-system,Segoe UI,Roboto,sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;color:#222;line-height:1.45}
table{border-collapse:collapse;margin:1em 0;font-size:0.92em}th,td{border:1px solid #ccc;padding:4px 8px;text-align:left}
th{background:#f0f3f7}tr:nth-child(even) td{background:#fafafa}figure{margin:1.2em 0}img{max-width:100%;border:1px solid #ddd}
figcaption{color:#555;font-size:0.9em}h2{border-bottom:2px solid #e3e8ef;padding-bottom:4px;margin-top:2em}"""


def render_html(blocks: list[Block], out: Path) -> str:
    parts = ["<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'><title>dmpmanifold study report</title>",
             f"<style>{_CSS}</style></head><body>"]
    for kind, val in blocks:
        if kind in ("h1", "h2", "h3"):
            parts.append(f"<{kind}>{html.escape(val)}</{kind}>")
        elif kind == "p":
            parts.append(f"<p>{html.escape(val)}</p>")
        elif kind == "list":
            parts.append("<ul>" + "".join(f"<li>{html.escape(x)}</li>" for x in val) + "</ul>")
        elif kind == "table":
            header, rows = val
            parts.append("<table><thead><tr>" + "".join(f"<th>{html.escape(h)}</th>" for h in header) + "</tr></thead><tbody>"
                         + "".join("<tr>" + "".join(f"<td>{html.escape(str(c))}</td>" for c in r) + "</tr>" for r in rows)
                         + "</tbody></table>")
        elif kind == "figure":
            data = base64.b64encode((out / val[0]).read_bytes()).decode()
            parts.append(f"<figure><img alt='{html.escape(val[1])}' src='data:image/png;base64,{data}'>"
                         f"<figcaption>{html.escape(val[1])}</figcaption></figure>")
    parts.append("</body></html>")
    return "\n".join(parts)


def results_json(results: dict[str, Any]) -> str:
    """``results.json``'s text (NaN as null)."""
    return json.dumps(to_jsonable(results, nonfinite_to_none=True), indent=1, allow_nan=False)
