"""What the README and docs/*.md point at exists: every relative link and image, every
repository path they name, every ``dmpmanifold CMD --flag`` in that command's parser, and every
``--flag`` of a ``benchmarks/`` or ``tools/`` script in that script (a renamed flag or a moved
file left in a doc is what a new user trips on first)."""

from __future__ import annotations

import argparse
import re
from pathlib import Path

import pytest

from dmpmanifold import cli

ROOT = Path(__file__).resolve().parents[1]
SCRIPT_DIRS = ("benchmarks", "tools")


def _docs(root: Path) -> list[Path]:
    return [root / "README.md", *sorted((root / "docs").glob("*.md")), *sorted(root.glob("examples/*/README.md"))]


def _split(text: str) -> tuple[str, list[str]]:
    """The prose of a markdown text and the lines of its fenced blocks (continuations joined,
    shell comments cut)."""
    prose, code, inside = [], [], False
    for line in text.splitlines():
        if line.lstrip().startswith("```"):
            inside = not inside
            continue
        (code if inside else prose).append(line)
    lines = "\n".join(code).replace("\\\n", " ").splitlines()
    return "\n".join(prose), [line.split(" #")[0] for line in lines]


def broken_links(root: Path) -> list[str]:
    """Relative links and images of the docs that name no file, and repository paths in
    backticks (``docs/...``, ``examples/...``, ``benchmarks/...``, ``tools/...``, ``tests/...``)
    that do not exist."""
    bad = []
    for doc in _docs(root):
        text = doc.read_text(encoding="utf-8")
        for target in re.findall(r"!?\[[^\]]*\]\(([^)\s]+)\)", text):
            if re.match(r"[a-z][\w+.-]*:", target) or target.startswith("#"):
                continue  # a URL or an anchor of the page itself
            if not (doc.parent / target.split("#")[0]).exists():
                bad.append(f"{doc.relative_to(root)}: link {target}")
        for span in re.findall(r"`([^`\n]+)`", text):
            for path in re.findall(r"(?<![\w/.-])((?:docs|examples|benchmarks|tools|tests)/[\w./-]*\w)", span):
                if not any(p.exists() for p in (root / path, doc.parent / path)):
                    bad.append(f"{doc.relative_to(root)}: path {path}")
    return bad


def _command_flags() -> dict[str, set[str]]:
    sub = next(a for a in cli.build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    return {name: set(p._option_string_actions) for name, p in sub.choices.items()}


def unknown_flags(root: Path) -> tuple[list[str], int]:
    """``--flag`` mentions the named command's (or script's) parser does not take, and how
    many mentions were checked. A command is ``dmpmanifold CMD`` (or ``CMD1|CMD2``) in a code
    line or a backtick span, or ``CMD --flag`` opening a span (prose says ``adapt --h-m``)."""
    flags = _command_flags()
    names = "|".join(sorted(flags, key=len, reverse=True))
    command = re.compile(rf"\s*(dmpmanifold\s+)?((?:{names})(?:\\?\|(?:{names}))*)(\s.*)?$")
    script = re.compile(r"((?:benchmarks|tools)/[\w/]+\.py|\b\w+\.py)((?:\s+[\w.,/|\[\]-]+)*)")  # [--quick] too
    bad, n = [], 0
    for doc in _docs(root):
        prose, code = _split(doc.read_text(encoding="utf-8"))
        spans = re.findall(r"`([^`\n]+)`", prose)
        for text in spans + code:
            m = command.match(text)
            if m and (m.group(1) or (m.group(3) or "").lstrip().startswith("--")):
                for flag in re.findall(r"(?<![\w-])(--[a-z][\w-]*)", m.group(3) or ""):
                    n += 1
                    for name in re.split(r"\\?\|", m.group(2)):
                        if flag not in flags[name]:
                            bad.append(f"{doc.relative_to(root)}: dmpmanifold {name} has no {flag}: {text.strip()[:100]}")
        for text in code + [prose.replace("\n", " ")]:  # a wrapped line of prose is one text
            for m in script.finditer(text):
                named = re.findall(r"(?<![\w-])(--[a-z][\w-]*)", m.group(2))
                if not named:
                    continue
                found = [root / m.group(1)] + [p for d in SCRIPT_DIRS for p in (root / d).rglob(Path(m.group(1)).name)]
                path = next((p for p in found if p.is_file()), None)
                if path is None:
                    bad.append(f"{doc.relative_to(root)}: no script {m.group(1)}")
                    continue
                source = path.read_text(encoding="utf-8")
                for flag in named:
                    n += 1
                    if f'"{flag}"' not in source and f"'{flag}'" not in source:
                        bad.append(f"{doc.relative_to(root)}: {path.relative_to(root)} has no {flag}")
    return bad, n


def test_every_link_and_path_of_the_docs_exists():
    assert broken_links(ROOT) == []


def test_every_flag_the_docs_name_is_taken_by_its_command():
    bad, n = unknown_flags(ROOT)
    assert bad == []
    assert n > 200  # the README's command table alone names over a hundred


@pytest.fixture
def fake_repo(tmp_path):
    (tmp_path / "docs" / "figures").mkdir(parents=True)
    (tmp_path / "docs" / "figures" / "a.png").write_bytes(b"")
    (tmp_path / "benchmarks").mkdir()
    (tmp_path / "benchmarks" / "bench_x.py").write_text('p.add_argument("--rounds")\n')
    return tmp_path


def test_the_checks_find_a_broken_link_a_missing_path_and_a_renamed_flag(fake_repo):
    (fake_repo / "README.md").write_text(
        "![ok](docs/figures/a.png) ![gone](docs/figures/b.png) [web](https://example.org)\n"
        "see `docs/missing.md` and `benchmarks/bench_x.py --rounds 3 [--quick]`\n"
        "```sh\ndmpmanifold fit --data d.csv \\\n    --methd kernel   # a typo\n```\n"
        "`adapt --h-m 0.9`, `adapt --height 0.9`, `dmpmanifold analyze\\|fit --task t.toml`\n",
        encoding="utf-8",
    )
    (fake_repo / "docs" / "x.md").write_text("![up](figures/a.png) ![no](figures/c.png)\n", encoding="utf-8")
    assert broken_links(fake_repo) == [
        "README.md: link docs/figures/b.png",
        "README.md: path docs/missing.md",
        "docs/x.md: link figures/c.png",
    ]
    bad, n = unknown_flags(fake_repo)
    assert sorted(b.split(":")[1].strip() for b in bad) == [
        "benchmarks/bench_x.py has no --quick",
        "dmpmanifold adapt has no --height",
        "dmpmanifold fit has no --methd",
    ]
    assert n == 7  # --data, --methd, --h-m, --height, --task (for both commands), --rounds, --quick
