"""List functions over the house limits: more than 80 lines or more than 8 parameters.

    python tools/function_sizes.py [PATH ...]    # default: pedcli/ and benchmarks/

A function is exempt when its docstring has a line starting with ``Size:`` that says why it
is long or takes many parameters, and a typer command (decorated ``@app.command``) from the
parameter limit: its parameters are the command's options, and its docstring is the help.
``self`` / ``cls``, ``*args`` and ``**kwargs`` are not counted; a function's lines run
from its ``def`` (decorators excluded) to its last line.
Exit code 1 when an offender is listed, else 0.
"""

from __future__ import annotations

import ast
import sys
from collections.abc import Iterator
from pathlib import Path

MAX_LINES = 80
MAX_PARAMS = 8
ROOT = Path(__file__).resolve().parents[1]

Function = ast.FunctionDef | ast.AsyncFunctionDef


def _params(fn: Function) -> int:
    a = fn.args
    names = [p.arg for p in (*a.posonlyargs, *a.args, *a.kwonlyargs)]
    return len([n for n in names if n not in ("self", "cls")])


def _exempt(fn: Function) -> bool:
    doc = ast.get_docstring(fn) or ""
    return any(line.strip().startswith("Size:") for line in doc.splitlines())


def _is_command(fn: Function) -> bool:
    return any(isinstance(d, ast.Call) and isinstance(d.func, ast.Attribute)
               and d.func.attr == "command" for d in fn.decorator_list)


def offenders(path: Path) -> Iterator[str]:
    """``file:line name: N lines, M parameters`` for each function of ``path`` over a limit."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    for node in ast.walk(tree):
        if not isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef) or _exempt(node):
            continue
        lines = (node.end_lineno or node.lineno) - node.lineno + 1
        params = 0 if _is_command(node) else _params(node)
        if lines > MAX_LINES or params > MAX_PARAMS:
            rel = path.resolve().relative_to(ROOT) if path.resolve().is_relative_to(ROOT) \
                else path
            yield f"{rel}:{node.lineno} {node.name}: {lines} lines, {params} parameters"


def main(argv: list[str]) -> int:
    roots = [Path(a) for a in argv] or [ROOT / "pedcli", ROOT / "benchmarks"]
    found = [o for r in roots for f in sorted(r.rglob("*.py") if r.is_dir() else [r])
             for o in offenders(f)]
    print("\n".join(found) if found else "no function over the limits")
    return 1 if found else 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
