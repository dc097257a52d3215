"""The ``uavplan`` command line.

Each sub-command lives in its own module under :mod:`experiments.commands` and
provides ``add_parser(subparsers) -> argparse.ArgumentParser`` whose parser has a
``func(args) -> int`` default. Bad input anywhere (a ``ValueError``, including
:class:`experiments.scenarios.ScenarioError`, an argparse error, or an ``OSError`` such
as :class:`experiments.io.OutputError` for an unwritable ``--out``) exits with status 2
and one line on standard error, ``uavplan COMMAND: error: ...``, never a traceback. A
folder that a failing command created for ``--out`` and left empty is removed.
Stopped by ``SIGTERM`` (``kill``, a CI timeout) a command ends as on Ctrl-C: the file
being written is removed (:func:`experiments.io.atomic_path`), one line
``uavplan COMMAND: terminated``, exit status 143 (128 + 15).
"""

from __future__ import annotations

import argparse
import contextlib
import os
import signal
import sys
import threading
from typing import Iterator, Sequence

from .commands import bench, compare, export, guidance, mission, plan, report
from .io import first_missing, remove_if_left_empty

__all__ = ["main", "build_parser", "COMMANDS", "UsageError", "Terminated", "terminate_as_exception"]

#: sub-command name -> its module under experiments.commands, in the order of ``--help``
COMMANDS = {
    "plan": plan,
    "compare": compare,
    "guidance": guidance,
    "mission": mission,
    "bench": bench,
    "report": report,
    "export": export,
}


class UsageError(ValueError):
    """Bad command-line input: reported in one line, exit status 2.

    Attributes
    ----------
    prog : str
        The (sub-)command whose arguments were wrong, ``"uavplan plan"``.
    """

    def __init__(self, message: str, prog: str = "uavplan") -> None:
        super().__init__(message)
        self.prog = prog


class Terminated(BaseException):
    """``SIGTERM`` received: raised in the main thread so that files being written are
    removed on the way out (a ``BaseException``, like ``KeyboardInterrupt``, so that no
    ``except Exception`` swallows it)."""


@contextlib.contextmanager
def terminate_as_exception() -> Iterator[None]:
    """Within the block, ``SIGTERM`` raises :class:`Terminated` in the main thread (elsewhere: unchanged)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum: int, frame: object) -> None:
        raise Terminated(signum)

    previous = signal.signal(signal.SIGTERM, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, status 2
        raise UsageError(message, self.prog)


def _one_line(exc: BaseException) -> str:
    """The message of ``exc`` in one line: ``PATH: REASON`` for an ``OSError`` from the system."""
    if isinstance(exc, OSError) and exc.strerror:
        text = f"{exc.filename}: {exc.strerror}" if exc.filename else exc.strerror
    else:
        text = str(exc)
    return text.splitlines()[0] if text.strip() else type(exc).__name__


def build_parser() -> argparse.ArgumentParser:
    """The full argument parser, one sub-command per module of :data:`COMMANDS`."""
    parser = _Parser(
        prog="uavplan",
        description="Anytime multi-UAV path planning, guidance and planner comparison.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for module in COMMANDS.values():
        module.add_parser(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``uavplan`` console script; returns the exit status."""
    parser = build_parser()
    prog = parser.prog
    try:
        args = parser.parse_args(argv)
        if not getattr(args, "func", None):
            parser.print_help(sys.stderr)
            return 2
        prog = f"{parser.prog} {args.command}"
        with terminate_as_exception():
            return _run(args)
    except UsageError as exc:
        print(f"{exc.prog}: error: {_one_line(exc)}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # `uavplan ... | head`: the reader left, nothing more to say
        _silence_stdout()
        return 1
    except (ValueError, OSError) as exc:
        print(f"{prog}: error: {_one_line(exc)}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"{prog}: interrupted", file=sys.stderr)
        return 130
    except Terminated:
        print(f"{prog}: terminated", file=sys.stderr)
        return 143


def _run(args: argparse.Namespace) -> int:
    """Run the sub-command; on an exception remove the ``--out`` folders it created and left empty."""
    out = getattr(args, "out", None)
    top = first_missing(out) if out else None
    try:
        return int(args.func(args) or 0)
    except BaseException:
        if out:
            remove_if_left_empty(out, top)
        raise


def _silence_stdout() -> None:
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError, AttributeError):  # no real file descriptor (captured output)
        pass


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
