"""List granex's functions longer than a limit (default 80 lines, docstring excluded).

Run ``python scripts/long_functions.py [LIMIT] [PATH ...]`` (PATH defaults to src/granex):
one line per function, longest first, ``lines  path:line  qualified.name``, then the count.
A function's length runs from its ``def`` line to its last line, less its docstring's lines
(decorators not counted); a nested function counts in its parent and on its own.
"""

from __future__ import annotations

import ast
import sys
from collections.abc import Iterator
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def function_lengths(path: Path) -> Iterator[tuple[int, int, str]]:
    """(length, line, qualified name) of every function and method in one file."""
    tree = ast.parse(path.read_text(), filename=str(path))

    def walk(node: ast.AST, prefix: str) -> Iterator[tuple[int, int, str]]:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef)):
                n = child.end_lineno - child.lineno + 1
                first = child.body[0]
                if (isinstance(first, ast.Expr) and isinstance(first.value, ast.Constant)
                        and isinstance(first.value.value, str)):
                    n -= first.end_lineno - first.lineno + 1
                yield n, child.lineno, prefix + child.name
                yield from walk(child, f"{prefix}{child.name}.")
            elif isinstance(child, ast.ClassDef):
                yield from walk(child, f"{prefix}{child.name}.")

    yield from walk(tree, "")


def long_functions(limit: int = 80, paths: list[Path] | None = None
                   ) -> list[tuple[int, str, str]]:
    """``(length, "path:line", name)`` of the functions longer than ``limit``, longest first
    (``paths``: files or folders, default src/granex; tests/test_architecture.py bounds it)."""
    rows = []
    for top in paths or [ROOT / "src" / "granex"]:
        for path in sorted(top.rglob("*.py")) if top.is_dir() else [top]:
            rel = path.resolve().relative_to(ROOT) if path.resolve().is_relative_to(ROOT) \
                else path
            rows += [(n, f"{rel}:{line}", name) for n, line, name in function_lengths(path)
                     if n > limit]
    return sorted(rows, reverse=True)


def main(argv: list[str]) -> int:
    limit = int(argv[0]) if argv and argv[0].isdigit() else 80
    rows = long_functions(limit, [Path(a) for a in argv if not a.isdigit()])
    for n, where, name in rows:
        print(f"{n:5d}  {where}  {name}")
    print(f"{len(rows)} functions over {limit} lines")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
