#!/usr/bin/env python3
"""The harness's shape, checked by `make lint` (and by tests/test_architecture.py):

- no Python function over 60 lines and no module over 500 lines, in the package and the
  benchmarks (a data table is a module-level assignment, not a function, so it is not limited);
- no import of a srm_cosim module inside a function of the package: the layers contract of
  pyproject.toml ([tool.importlinter]) is checked on every import, and a function-level import
  would only hide a cycle. An import inside a function is for a heavy optional dependency
  (dask, NGSolve), with a comment saying so.

    python build_scripts/lint_structure.py             # python_harness/srm_cosim and benchmarks/
    python build_scripts/lint_structure.py PATH ...    # just these files or folders
"""

from __future__ import annotations

import ast
import sys
from collections.abc import Iterable
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
CHECKED = (ROOT / "python_harness" / "srm_cosim", ROOT / "benchmarks")
MAX_FUNCTION_LINES = 60
MAX_MODULE_LINES = 500


def _display(path: Path) -> str:
    return str(path.relative_to(ROOT)) if path.is_relative_to(ROOT) else str(path)


def _imports_package(node: ast.AST) -> bool:
    if isinstance(node, ast.ImportFrom):
        return node.level > 0 or (node.module or "").split(".")[0] == "srm_cosim"
    if isinstance(node, ast.Import):
        return any(alias.name.split(".")[0] == "srm_cosim" for alias in node.names)
    return False


def problems(path: Path, in_package: bool) -> list[str]:
    """The shape faults of one Python file, each as `path:line: what`."""
    text = path.read_text(encoding="utf-8")
    name = _display(path)
    found = []
    lines = text.count("\n") + (not text.endswith("\n"))
    if lines > MAX_MODULE_LINES:
        found.append(f"{name}:1: module of {lines} lines (at most {MAX_MODULE_LINES}): split it by what it does")
    for node in ast.walk(ast.parse(text, filename=str(path))):
        if not isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            continue
        start = min([node.lineno, *(d.lineno for d in node.decorator_list)])
        length = (node.end_lineno or node.lineno) - start + 1
        if length > MAX_FUNCTION_LINES:
            found.append(f"{name}:{start}: function {node.name} of {length} lines (at most {MAX_FUNCTION_LINES})")
        if in_package:
            for inner in ast.walk(node):
                if _imports_package(inner):
                    found.append(
                        f"{name}:{inner.lineno}: {node.name} imports {ast.unparse(inner)!r} inside the function; "
                        "import it at the top of the module (the layers contract allows it or the design must change)"
                    )
    return found


def python_files(paths: Iterable[Path]) -> list[Path]:
    files: list[Path] = []
    for path in paths:
        files += sorted(path.rglob("*.py")) if path.is_dir() else [path]
    return files


def main(argv: list[str]) -> int:
    paths = [Path(a).resolve() for a in argv] or list(CHECKED)
    package = CHECKED[0]
    found = [p for f in python_files(paths) for p in problems(f, f.is_relative_to(package))]
    for line in found:
        print(line)
    if found:
        print(f"lint_structure: {len(found)} problem(s)", file=sys.stderr)
    return 1 if found else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
