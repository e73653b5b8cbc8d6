"""The layout tells the data flow: a generic core that knows no task, then robots, then tasks.

Every import statement of the package is read from the source (module-level and inside
functions alike, so a function-level import cannot hide an upward arrow) and checked:

- the generic packages import nothing above them in the order below, and never a task
  package or the command line;
- a task package never imports another task package;
- no two modules import each other, directly or around a loop, at any depth.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

from dmpmanifold.core.task import ENTRY_POINT_GROUP

SRC = Path(__file__).resolve().parent.parent / "src"
PKG = SRC / "dmpmanifold"

# rank of each top-level part of the package: an import may only go to a lower or equal rank
# (equal: inside the same part). robots/ knows only the foundation; tasks sit above all of
# the generic parts and the command line above the tasks.
FOUNDATION = ("errors", "_interrupt", "_json", "_yaml", "_blas", "_validation", "_limits", "_lazy", "_frozen", "persistence",
              "_distributed", "_dask_preload", "_fingerprint")
RANK: dict[str, int] = {
    **{name: 0 for name in FOUNDATION},
    "dmp": 1,
    "robots": 1,
    "data": 2,
    "analysis": 3,
    "estimators": 4,
    "core": 5,
    "study": 6,
    "tasks": 7,
    "cli": 8,
    "app": 8,
}
GENERIC = tuple(name for name, rank in RANK.items() if rank < RANK["tasks"])


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(SRC).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _imports(path: Path) -> list[tuple[str, int]]:
    """``(absolute module imported, line)`` for every dmpmanifold import in ``path``."""
    module = _module_name(path)
    package = module if path.name == "__init__.py" else module.rsplit(".", 1)[0]
    out = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            # `from . import steps` imports the module steps
            targets = [target]
            if not node.module:
                targets = [f"{target}.{a.name}" for a in node.names]
        elif isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        else:
            continue
        out += [(t, node.lineno) for t in targets if t == "dmpmanifold" or t.startswith("dmpmanifold.")]
    return out


def _part(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else ""


def _task_of(module: str) -> str | None:
    parts = module.split(".")
    return parts[2] if len(parts) > 2 and parts[1] == "tasks" else None


SOURCES = sorted(PKG.rglob("*.py"))
EDGES = [(_module_name(p), target, line, p) for p in SOURCES for target, line in _imports(p)]


def test_the_ranks_cover_every_part_of_the_package():
    parts = {_part(_module_name(p)) for p in SOURCES} - {"", "__main__"}
    assert parts <= set(RANK), f"parts without a rank: {sorted(parts - set(RANK))}"


def test_no_import_goes_up():
    wrong = []
    modules = {_module_name(p) for p in SOURCES}
    for source, target, line, path in EDGES:
        a, b = _part(source), _part(_resolve(target, modules) or "")
        if a in ("", "__main__") or b == "":  # the package root: its lazy exports, __version__
            continue
        if RANK[b] > RANK[a]:
            wrong.append(f"{path.relative_to(SRC)}:{line} ({a}) imports {target} ({b})")
    assert not wrong, "upward imports:\n" + "\n".join(wrong)


def test_generic_parts_name_no_task():
    # also by string: a lazy import by module name would hide the arrow as well
    wrong = []
    for path in SOURCES:
        if _part(_module_name(path)) not in GENERIC:
            continue
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Constant) and isinstance(node.value, str):
                value = node.value
                if value == ENTRY_POINT_GROUP:  # the name third-party tasks register under, not a module
                    continue
                if value.startswith(("dmpmanifold.tasks", "dmpmanifold.cli")) or value.startswith("..tasks"):
                    wrong.append(f"{path.relative_to(SRC)}:{node.lineno} names {value!r}")
    assert not wrong, "\n".join(wrong)


def test_tasks_do_not_import_each_other():
    wrong = [f"{path.relative_to(SRC)}:{line} imports {target}"
             for source, target, line, path in EDGES
             if _task_of(source) and _task_of(target) and _task_of(source) != _task_of(target)]
    assert not wrong, "\n".join(wrong)


def _resolve(target: str, modules: set[str]) -> str | None:
    """The module a dotted import name lands in (``pkg.mod.Name`` -> ``pkg.mod``)."""
    while target and target not in modules:
        target = target.rpartition(".")[0]
    return target or None


def test_no_import_cycle_at_any_depth():
    modules = {_module_name(p) for p in SOURCES}
    graph: dict[str, set[str]] = {m: set() for m in modules}
    for source, target, _, _ in EDGES:
        resolved = _resolve(target, modules)
        # a module importing its own package's __init__ (for __version__) is not a loop of code
        if resolved and resolved != source and not source.startswith(resolved + "."):
            graph[source].add(resolved)
    # Tarjan's strongly connected components
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    cycles: list[list[str]] = []
    counter = [0]

    def visit(v: str) -> None:
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on_stack.add(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                cycles.append(sorted(comp))

    for m in sorted(modules):
        if m not in index:
            visit(m)
    assert not cycles, "modules that import each other: " + "; ".join(" <-> ".join(c) for c in cycles)


@pytest.mark.parametrize("task", ["throw", "strike"])
def test_each_task_is_a_package_under_tasks(task):
    assert (PKG / "tasks" / task / "__init__.py").is_file()
    assert not (PKG / "task").exists() and not (PKG / "engine").exists() and not (PKG / "vision").exists()
