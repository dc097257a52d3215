"""The guidance modules that were split stay in small documented functions with short lines."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
MODULES = ["guidance/following.py", "guidance/linearize.py", "guidance/tuning.py"]


def _definitions(tree: ast.Module):
    """Module-level functions and methods (not closures nested in a function)."""
    for node in tree.body:
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            yield node
        elif isinstance(node, ast.ClassDef):
            yield from (n for n in node.body if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef)))


def _is_setter_or_init(node: ast.FunctionDef) -> bool:
    """``__init__`` (documented by its class) and property setters (documented by the getter)."""
    setter = any(isinstance(d, ast.Attribute) and d.attr == "setter" for d in node.decorator_list)
    return setter or node.name == "__init__"


@pytest.mark.parametrize("rel", MODULES)
def test_functions_fit_on_a_screen_and_are_documented(rel):
    tree = ast.parse((ROOT / rel).read_text())
    for node in ast.walk(tree):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            assert node.end_lineno - node.lineno + 1 <= 60, f"{rel}: {node.name} is longer than 60 lines"
    for node in _definitions(tree):
        if not _is_setter_or_init(node):
            assert ast.get_docstring(node), f"{rel}: {node.name} has no docstring"


@pytest.mark.parametrize("rel", MODULES)
def test_lines_under_120_characters(rel):
    long = [i for i, line in enumerate((ROOT / rel).read_text().splitlines(), 1) if len(line) >= 120]
    assert not long, f"{rel}: lines {long}"
