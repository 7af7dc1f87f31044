"""The import graph of granex, read statically from the source (DESIGN.md's architecture).

Every ``import`` counts: at module level, inside functions and under ``TYPE_CHECKING`` (a
type-only circle is still a circle for a reader and for a tool). The graph is built with
:mod:`ast` from the files, so nothing is imported and the test sees what a reader sees.
"""

from __future__ import annotations

import ast
import importlib.util
from collections import defaultdict
from functools import cache
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src"

# DESIGN.md: cli -> (sweep, workflows) -> (io, plots) -> core; inside the core
# evt < (laws, analysis, simulate) < (model, instrument) < fit < dem; units, errors (and the
# package's own helpers and __version__) at the bottom. An arrow may point to a lower rank or
# across one rank, never up.
RANK = {
    "": 0, "units": 0, "errors": 0, "_repr": 0, "_validation": 0,
    "evt": 1,
    "laws": 2, "analysis": 2, "simulate": 2,
    "model": 3, "instrument": 3,
    "fit": 4,
    "dem": 5,
    "io": 6, "plots": 6,
    "sweep": 7, "workflows": 7, "explore": 7,
    "cli": 8,
}

# Issue 24's bound: at most 20 `_`-names imported between sibling modules (103 at 18ebbd0; 5 once
# its structure work landed, all the cli's option helpers).
MAX_PRIVATE_IMPORTS = 20
# Issue 24's bound: at most 12 functions over 80 lines, docstring excluded (34 at 18ebbd0, 18 at
# 9cb37cc), counted by scripts/long_functions.py.
MAX_LONG_FUNCTIONS = 12


def _modules() -> dict[str, tuple[Path, bool]]:
    out = {}
    for path in sorted((SRC / "granex").rglob("*.py")):
        parts = list(path.relative_to(SRC).with_suffix("").parts)
        is_package = parts[-1] == "__init__"
        out[".".join(parts[:-1] if is_package else parts)] = (path, is_package)
    return out


MODULES = _modules()
TREES = {name: ast.parse(path.read_text(), str(path)) for name, (path, _) in MODULES.items()}


def _owner(name: str) -> str | None:
    """The granex module that defines ``name`` (a module, or a name inside one)."""
    while name and name not in MODULES:
        name = name.rpartition(".")[0]
    return name or None


def _imports(module: str):
    """Yield (target module, imported name or None, line) for each granex import of ``module``."""
    package = module if MODULES[module][1] else module.rpartition(".")[0]
    for node in ast.walk(TREES[module]):
        if isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name.split(".")[0] == "granex":
                    yield _owner(alias.name), None, node.lineno
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                source = ".".join(base + ([node.module] if node.module else []))
            else:
                source = node.module or ""
            if source.split(".")[0] != "granex":
                continue
            for alias in node.names:
                full = f"{source}.{alias.name}"
                if full in MODULES:
                    yield full, None, node.lineno
                else:
                    yield _owner(source), alias.name, node.lineno


@cache
def _graph() -> dict[str, set[str]]:
    graph: dict[str, set[str]] = defaultdict(set)
    for module in MODULES:
        for target, _, _ in _imports(module):
            if target and target != module:
                graph[module].add(target)
    return graph


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan, iterative)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found = []
    for root in sorted(set(graph) | {t for ts in graph.values() for t in ts}):
        if root in index:
            continue
        work = [(root, iter(sorted(graph.get(root, ()))))]
        index[root] = low[root] = len(index)
        stack.append(root)
        on_stack.add(root)
        while work:
            node, children = work[-1]
            child = next(children, None)
            if child is not None:
                if child not in index:
                    index[child] = low[child] = len(index)
                    stack.append(child)
                    on_stack.add(child)
                    work.append((child, iter(sorted(graph.get(child, ())))))
                elif child in on_stack:
                    low[node] = min(low[node], index[child])
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[node])
            if low[node] == index[node]:
                component = []
                while True:
                    member = stack.pop()
                    on_stack.discard(member)
                    component.append(member)
                    if member == node:
                        break
                if len(component) > 1:
                    found.append(sorted(component))
    return found


def _layer(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else ""


def test_the_graph_is_read():
    # The reader itself, on arrows known to exist and on a made-up graph with one circle.
    graph = _graph()
    assert any(_layer(t) == "laws" for t in graph["granex.fit._law_fit"])
    assert any(_layer(t) == "model" for t in graph["granex.workflows.materials"])
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a", "d"}, "d": set()}) == [["a", "b", "c"]]
    assert set(RANK) >= {_layer(m) for m in MODULES}, "a new subpackage needs a rank in RANK"


def test_no_import_cycles():
    cycles = _cycles(_graph())
    assert not cycles, "import circles (type-only ones count):\n" + "\n".join(
        " <-> ".join(c) for c in cycles)


def test_imports_point_down():
    upward = sorted(
        f"{module} -> {target}"
        for module, targets in _graph().items() for target in targets
        if RANK[_layer(module)] < RANK[_layer(target)])
    assert not upward, "imports pointing up the layers of DESIGN.md:\n" + "\n".join(upward)


def _private_imports() -> list[str]:
    """`_name`s (not dunders) taken from another granex module by import or module attribute."""
    found = []
    for module in MODULES:
        bound = {}
        for target, name, line in _imports(module):
            if target is None or target == module:
                continue
            if name is not None and name.startswith("_") and not name.startswith("__"):
                found.append(f"{module}:{line} {target}.{name}")
        for node in ast.walk(TREES[module]):
            if isinstance(node, (ast.Import, ast.ImportFrom)):
                for alias in node.names:
                    source = alias.name if isinstance(node, ast.Import) else (
                        f"{node.module}.{alias.name}" if node.module else None)
                    if source in MODULES and source != module:
                        bound[alias.asname or alias.name.split(".")[0]] = source
        for node in ast.walk(TREES[module]):
            if (isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name)
                    and node.value.id in bound and node.attr.startswith("_")
                    and not node.attr.startswith("__")):
                found.append(f"{module}:{node.lineno} {bound[node.value.id]}.{node.attr}")
    return found


def test_few_private_names_between_sibling_modules():
    found = _private_imports()
    assert len(found) <= MAX_PRIVATE_IMPORTS, (
        f"{len(found)} `_`-names imported between sibling modules (at most "
        f"{MAX_PRIVATE_IMPORTS}): make the module private and the name plain, or keep the code "
        "in one module:\n" + "\n".join(found))


def _model_class() -> ast.ClassDef:
    tree = TREES["granex.model.extreme_event"]
    return next(n for n in tree.body if isinstance(n, ast.ClassDef)
                and n.name == "ExtremeEventModel")


def test_the_model_class_is_whole():
    # STYLE 17: the class's private hooks are called only inside it.
    cls = _model_class()
    private = {n.name for n in cls.body if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef))
               and n.name.startswith("_") and not n.name.startswith("__")}
    assert private, "the reader found no private methods of ExtremeEventModel"
    inside = {id(n) for n in ast.walk(cls)}
    outside = sorted(
        f"{module}:{node.lineno} .{node.attr}"
        for module, tree in TREES.items() for node in ast.walk(tree)
        if isinstance(node, ast.Attribute) and node.attr in private and id(node) not in inside
        and not (isinstance(node.value, ast.Name) and node.value.id == "self"))
    assert not outside, "ExtremeEventModel's privates used outside the class:\n" + "\n".join(
        outside)


@pytest.mark.parametrize("name", ["model", "m"])
def test_the_model_is_never_typed_any(name):
    typed_any = sorted(
        f"{module}:{node.lineno} {fn.name}({name}: Any)"
        for module, tree in TREES.items() for fn in ast.walk(tree)
        if isinstance(fn, (ast.FunctionDef, ast.AsyncFunctionDef))
        for node in [*fn.args.posonlyargs, *fn.args.args, *fn.args.kwonlyargs]
        if node.arg == name and isinstance(node.annotation, ast.Name)
        and node.annotation.id == "Any")
    assert not typed_any, "the model typed Any:\n" + "\n".join(typed_any)


def test_few_long_functions():
    path = SRC.parent / "scripts" / "long_functions.py"
    spec = importlib.util.spec_from_file_location("long_functions", path)
    script = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(script)
    rows = script.long_functions(80)
    assert len(rows) <= MAX_LONG_FUNCTIONS, "\n".join(f"{n:5d}  {w}  {name}"
                                                        for n, w, name in rows)
