"""The layout holds: no import cycle, no private name imported across modules, no long function.

Read from the package's own source (lazy imports inside functions included), so that a
stage cannot quietly reach into another's helpers (issue 25).
"""

from __future__ import annotations

import ast
from collections import defaultdict
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "src" / "mvfactor"
MAX_FUNCTION_LINES = 150


def _modules() -> dict[str, Path]:
    modules = {}
    for path in PACKAGE.rglob("*.py"):
        parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        modules[".".join(parts)] = path
    return modules


MODULES = _modules()


def _target(name: str, node: ast.ImportFrom) -> str:
    if not node.level:
        return node.module or ""
    base = name.split(".")
    if MODULES[name].name != "__init__.py":
        base = base[:-1]
    base = base[: len(base) - node.level + 1]
    return ".".join([*base, *([node.module] if node.module else [])])


def _imports() -> tuple[dict[str, set[str]], list[str]]:
    """Each module's mvfactor imports (module -> modules), and the private names imported."""
    edges: dict[str, set[str]] = defaultdict(set)
    private = []
    for name, path in MODULES.items():
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ImportFrom):
                target = _target(name, node)
                if not target.startswith("mvfactor"):
                    continue
                for alias in node.names:
                    full = f"{target}.{alias.name}"
                    imported = full if full in MODULES else target
                    if imported in MODULES and imported != name:
                        edges[name].add(imported)
                    if alias.name.startswith("_") and not alias.name.startswith("__"):
                        private.append(f"{name} imports {target}.{alias.name}")
            elif isinstance(node, ast.Import):
                for alias in node.names:
                    if alias.name in MODULES and alias.name != name:
                        edges[name].add(alias.name)
    return edges, private


def _cycles(edges: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components of more than one module (Tarjan), packages' own
    ``__init__`` re-exports left out (a package importing its submodules is no cycle)."""

    def is_package(name: str) -> bool:
        return MODULES[name].name == "__init__.py"

    graph = {
        m: sorted(d for d in edges[m] if not is_package(d) and not is_package(m)) for m in MODULES
    }
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def test_the_checker_sees_a_planted_cycle():
    # the check itself can fail: a cycle tracks -> errors -> tracks is found
    planted: dict[str, set[str]] = defaultdict(set)
    planted["mvfactor.tracks"].add("mvfactor.errors")
    planted["mvfactor.errors"].add("mvfactor.tracks")
    assert _cycles(planted) == [["mvfactor.errors", "mvfactor.tracks"]]
    assert len(MODULES) > 50 and "mvfactor.pipeline" in MODULES


def test_no_import_cycle():
    assert _cycles(_imports()[0]) == []


def test_no_private_name_is_imported_from_another_module():
    assert _imports()[1] == []


@pytest.mark.parametrize("name", sorted(MODULES))
def test_no_function_is_over_150_lines(name):
    tree = ast.parse(MODULES[name].read_text(encoding="utf-8"))
    long = [
        f"{node.name}: {node.end_lineno - node.lineno + 1} lines"
        for node in ast.walk(tree)
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef)
        and node.end_lineno - node.lineno + 1 > MAX_FUNCTION_LINES
    ]
    assert long == []
