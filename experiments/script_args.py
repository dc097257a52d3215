"""The argument parser of the ``python -m experiments.*`` scripts.

A bad argument ends a script as it ends a ``uavplan`` command: one line on stderr
(``PROG: error: MESSAGE``) and exit status 2, without argparse's usage block (``--help``
still prints it).
"""

from __future__ import annotations

import argparse
from typing import NoReturn

__all__ = ["ScriptParser"]


class ScriptParser(argparse.ArgumentParser):
    """An :class:`argparse.ArgumentParser` whose errors are one line and exit 2."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message.splitlines()[0] if message.strip() else 'bad arguments'}\n")
