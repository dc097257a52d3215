"""The project's size rules hold in planners/nlp.py: every function fits on a screen
(at most 60 lines with its docstring) and every line is shorter than 120 characters."""

from __future__ import annotations

import ast
from pathlib import Path

import planners.nlp

SOURCE = Path(planners.nlp.__file__)
MAX_FUNCTION_LINES = 60
MAX_LINE_CHARS = 119


def test_every_function_fits_on_a_screen():
    tree = ast.parse(SOURCE.read_text())
    long = [
        (node.name, node.lineno, node.end_lineno - node.lineno + 1)
        for node in ast.walk(tree)
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef))
        and node.end_lineno - node.lineno + 1 > MAX_FUNCTION_LINES
    ]
    assert not long, f"functions over {MAX_FUNCTION_LINES} lines (name, line, length): {long}"


def test_every_line_is_short():
    long = [i for i, line in enumerate(SOURCE.read_text().splitlines(), 1) if len(line) > MAX_LINE_CHARS]
    assert not long, f"lines over {MAX_LINE_CHARS} characters: {long}"
