"""The layout the brief promises, kept by a test: thin scripts over a library that never imports them, and no import
circle anywhere in sj_gym/, agents/ and the scripts (function-level imports included)."""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SCRIPTS = ("train", "evaluate")
MAX_SCRIPT_LINES = 200


def _modules() -> dict[str, Path]:
    mods = {s: ROOT / f"{s}.py" for s in SCRIPTS}
    for pkg in ("sj_gym", "agents"):
        for path in (ROOT / pkg).rglob("*.py"):
            parts = path.relative_to(ROOT).with_suffix("").parts
            mods[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path
    return mods


def import_graph() -> dict[str, set[str]]:
    """module -> the project modules it imports anywhere in its file (an explicit import statement each)."""
    mods = _modules()
    graph: dict[str, set[str]] = {m: set() for m in mods}

    def resolve(name: str) -> str | None:  # the longest project module that ``name`` names
        parts = name.split(".")
        for i in range(len(parts), 0, -1):
            if ".".join(parts[:i]) in mods:
                return ".".join(parts[:i])
        return None

    for mod, path in mods.items():
        package = mod if path.name == "__init__.py" else mod.rpartition(".")[0]
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            targets: list[str] = []
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    anchor = package.split(".")[: len(package.split(".")) - (node.level - 1)]
                    base = ".".join([*anchor, base] if base else anchor)
                targets = [f"{base}.{a.name}" if f"{base}.{a.name}" in mods else base for a in node.names]
            for t in targets:
                dep = resolve(t)
                if dep is not None and dep != mod:
                    graph[mod].add(dep)
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components with more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def test_the_import_graph_has_no_circle() -> None:
    graph = import_graph()
    assert "sj_gym.kernel" in graph and "agents.sweep" in graph and graph["train"]  # the walk found the code
    assert cycles(graph) == []


def test_the_library_never_imports_a_script() -> None:
    graph = import_graph()
    arrows = sorted((m, d) for m, deps in graph.items() if m not in SCRIPTS for d in deps if d in SCRIPTS)
    assert arrows == []


def test_the_checker_sees_function_level_imports_and_circles() -> None:
    """The checker itself: a function-level import is an arrow, and a two-module loop is found."""
    graph = import_graph()
    assert "agents.policy" in graph["agents"]  # agents.make_controller imports it inside the function
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


def test_the_scripts_are_thin() -> None:
    for script in SCRIPTS:
        lines = len((ROOT / f"{script}.py").read_text().splitlines())
        assert lines <= MAX_SCRIPT_LINES, f"{script}.py has {lines} lines"
