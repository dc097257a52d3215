"""The ``uavplan`` command line.

Each sub-command lives in its own module under :mod:`experiments.commands` and
provides ``add_parser(subparsers) -> argparse.ArgumentParser`` whose parser has a
``func(args) -> int`` default. Bad input anywhere (a ``ValueError``, including
:class:`experiments.scenarios.ScenarioError`, or an argparse error) exits with status
2 and one line on standard error, never a traceback.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from typing import Sequence

__all__ = ["main", "build_parser", "COMMANDS", "UsageError"]

#: sub-command name -> module under experiments.commands
COMMANDS = {
    "plan": "plan",
    "compare": "compare",
    "guidance": "guidance",
    "mission": "mission",
    "bench": "bench",
    "report": "report",
    "export": "export",
}


class UsageError(ValueError):
    """Bad command-line input: reported in one line, exit status 2."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, status 2
        raise UsageError(f"{self.prog}: {message}")


def build_parser() -> argparse.ArgumentParser:
    """The full argument parser (sub-commands whose module is missing are skipped)."""
    parser = _Parser(
        prog="uavplan",
        description="Anytime multi-UAV path planning, guidance and planner comparison.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for name, module in COMMANDS.items():
        try:
            mod = importlib.import_module(f"experiments.commands.{module}")
        except ModuleNotFoundError as exc:
            if exc.name == f"experiments.commands.{module}":
                continue
            raise
        mod.add_parser(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``uavplan`` console script; returns the exit status."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
        if not getattr(args, "func", None):
            parser.print_help(sys.stderr)
            return 2
        return int(args.func(args) or 0)
    except (ValueError, FileNotFoundError, NotADirectoryError, PermissionError) as exc:
        msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        print(f"uavplan: error: {msg}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("uavplan: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
