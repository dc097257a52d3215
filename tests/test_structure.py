"""The modules split into screen-sized functions stay so: every function at most 60 lines
with its docstring, every line under 120 characters, and, where the module is held to it,
a docstring on each function (``ALL``: every one, closures too; ``DEFINITIONS``: module-level
functions and methods but ``__init__`` and property setters)."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
ALL, DEFINITIONS, NONE = "all", "definitions", "none"
#: Module, and which of its functions must have a docstring.
MODULES = {
    "experiments/report_guidance.py": ALL,
    "experiments/commands/report.py": ALL,
    "experiments/mission/contingency.py": DEFINITIONS,
    "experiments/mission/planning.py": DEFINITIONS,
    "guidance/following.py": DEFINITIONS,
    "guidance/linearize.py": DEFINITIONS,
    "guidance/tuning.py": DEFINITIONS,
    "planners/nlp.py": NONE,
    "planners/nlp_planes.py": NONE,
}
MAX_FUNCTION_LINES = 60
MAX_LINE_CHARS = 119


def _functions(tree: ast.Module):
    return (n for n in ast.walk(tree) if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef)))


def _definitions(tree: ast.Module):
    """Module-level functions and methods (not closures), without ``__init__`` and property setters."""
    for node in tree.body:
        found = [node] if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) else (
            [n for n in node.body if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef))]
            if isinstance(node, ast.ClassDef) else [])
        for n in found:
            setter = any(isinstance(d, ast.Attribute) and d.attr == "setter" for d in n.decorator_list)
            if not setter and n.name != "__init__":
                yield n


@pytest.mark.parametrize("rel", sorted(MODULES))
def test_functions_fit_on_a_screen_and_are_documented(rel):
    tree = ast.parse((ROOT / rel).read_text())
    long = [(n.name, n.lineno) for n in _functions(tree) if n.end_lineno - n.lineno + 1 > MAX_FUNCTION_LINES]
    assert not long, f"{rel}: functions over {MAX_FUNCTION_LINES} lines (name, line): {long}"
    documented = {ALL: _functions, DEFINITIONS: _definitions, NONE: lambda t: ()}[MODULES[rel]](tree)
    missing = [n.name for n in documented if not ast.get_docstring(n)]
    assert not missing, f"{rel}: functions without a docstring: {missing}"


@pytest.mark.parametrize("rel", sorted(MODULES))
def test_lines_under_120_characters(rel):
    long = [i for i, line in enumerate((ROOT / rel).read_text().splitlines(), 1) if len(line) > MAX_LINE_CHARS]
    assert not long, f"{rel}: lines {long}"
