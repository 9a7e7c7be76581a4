"""The layout the brief promises, kept by a test: thin scripts over a library that never imports them, no import
circle anywhere in sj_gym/, agents/ and the scripts (function-level imports included), and layers that only import
downwards: sj_gym, then agents' config and files, controllers, benchmark, learning, the command line."""

from __future__ import annotations

import ast
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SCRIPTS = ("train", "evaluate")
MAX_SCRIPT_LINES = 200
MAX_FUNCTION_LINES = 80  # issue 45: a function a reader takes in at once
MAX_KERNEL_PARAMETERS = 8  # issue 45: the compiled kernel's functions take named groups, not positional lists
# the layers, bottom first: a module may import its own layer's modules and those of the layers below
LAYERS = (
    ("sj_gym",),
    ("agents.errors", "agents.config", "agents.files", "agents.provenance"),
    ("agents.controllers",),
    ("agents.benchmark",),
    ("agents.learning",),
    ("agents.cli",),
    ("agents",),
    SCRIPTS,
)


# a string naming a project module, alone (an import_module target) or as "module:attribute" (an entry point)
ENTRY_POINT = re.compile(r"(?:agents|sj_gym)(?:\.\w+)+(?::[\w.]+)?")


def layer_of(module: str) -> int:
    """The index in :data:`LAYERS` of the longest prefix naming ``module``'s package."""
    best, rank = -1, -1
    for i, prefixes in enumerate(LAYERS):
        for p in prefixes:
            if (module == p or module.startswith(p + ".")) and len(p) > best:
                best, rank = len(p), i
    assert rank >= 0, f"{module} is in no layer"
    return rank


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
            elif isinstance(node, ast.Constant) and isinstance(node.value, str) and ENTRY_POINT.fullmatch(node.value):
                named = node.value.partition(":")[0]  # an entry point ("module:attr") or an import_module target
                targets = [named] if named in mods else []  # a module's exact name (not a data package's)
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
    assert "sj_gym.kernel" in graph and "agents.learning.tuning" in graph and graph["train"]  # the walk found the code
    assert cycles(graph) == []


def test_the_library_never_imports_a_script() -> None:
    graph = import_graph()
    arrows = sorted((m, d) for m, deps in graph.items() if m not in SCRIPTS for d in deps if d in SCRIPTS)
    assert arrows == []


def test_the_checker_sees_function_level_imports_and_circles() -> None:
    """The checker itself: a function-level import is an arrow, and a two-module loop is found."""
    graph = import_graph()
    assert "agents.controllers.external" in graph["agents.controllers.registry"]  # imported inside make_controller
    assert "agents.learning.policy" in graph["agents.learning"]  # a string entry point ("agents.learning.policy:...")
    assert "agents.controllers.adaptive_inverse" in graph["agents.controllers.registry"]  # its entries' module string
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


def long_functions(source: str, limit: int = MAX_FUNCTION_LINES) -> list[tuple[str, int]]:
    """The functions (methods and nested ones too) of ``source`` longer than ``limit`` lines, with their lengths."""
    return [
        (node.name, node.end_lineno - node.lineno + 1)
        for node in ast.walk(ast.parse(source))
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) and node.end_lineno - node.lineno + 1 > limit
    ]


def test_no_function_is_longer_than_80_lines() -> None:
    found = {str(path.relative_to(ROOT)): long_functions(path.read_text()) for path in _modules().values()}
    assert {path: fns for path, fns in found.items() if fns} == {}


def test_the_length_check_sees_a_long_function() -> None:
    body = "\n".join(f"    x{i} = {i}" for i in range(80))
    assert long_functions(f"def short():\n{body[:40]}\n\ndef long():\n{body}\n") == [("long", 81)]


def test_the_kernels_compiled_functions_take_at_most_8_parameters() -> None:
    import inspect

    import numba

    from sj_gym import kernel

    compiled = {n: f for n, f in vars(kernel).items() if isinstance(f, numba.core.registry.CPUDispatcher)}
    assert {"_block", "_jets", "step_rows", "step_restart_rows_parallel", "start_rows"} <= set(compiled)
    counts = {n: len(inspect.signature(f.py_func).parameters) for n, f in compiled.items()}
    assert {n: c for n, c in counts.items() if c > MAX_KERNEL_PARAMETERS} == {}


def test_the_scripts_are_thin() -> None:
    for script in SCRIPTS:
        lines = len((ROOT / f"{script}.py").read_text().splitlines())
        assert lines <= MAX_SCRIPT_LINES, f"{script}.py has {lines} lines"


def test_every_arrow_points_down_the_layers() -> None:
    graph = import_graph()
    up = sorted((m, d) for m, deps in graph.items() for d in deps if layer_of(d) > layer_of(m))
    assert up == []


def test_the_layer_check_sees_an_upward_arrow() -> None:
    assert layer_of("agents.learning.policy") > layer_of("agents.benchmark.runner") > layer_of("agents.controllers.base")
    assert layer_of("sj_gym.kernel") < layer_of("agents.files") and layer_of("agents") < layer_of("train")
