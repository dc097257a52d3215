"""Scenarios by name or path: :func:`load`.

A name is ``"paper"`` (generated from a seed, :func:`experiments.scenarios.paper`) or
the stem of a scenario file shipped in this package (``city`` is
``experiments/scenarios/city.toml``), or an instance of a problem family such as
``walls-i2`` (:mod:`experiments.scenarios.families`); anything else is a path to a TOML
file. A file that exists under the given name wins over a packaged scenario of that name.
"""

from __future__ import annotations

import os
import tomllib
from importlib import resources
from pathlib import Path
from typing import Any

from .generate import paper
from .model import Scenario, ScenarioError
from .reader import from_dict

__all__ = ["BUILTIN_NAMES", "packaged_names", "packaged_path", "packaged", "names", "load"]

#: Generated scenarios (from a seed). The packaged files are :func:`packaged_names`.
BUILTIN_NAMES = ("paper",)


def packaged_names() -> tuple[str, ...]:
    """Names of the scenario files shipped in this package, sorted (``city``, ``paper-world``, ...)."""
    root = resources.files(__package__)
    return tuple(sorted(p.name[: -len(".toml")] for p in root.iterdir() if p.name.endswith(".toml")))


def packaged_path(name: str) -> Path:
    """The file of the packaged scenario ``name``.

    Raises
    ------
    ScenarioError
        If no packaged scenario has that name.
    """
    if name not in packaged_names():
        raise ScenarioError(f"{name}: no packaged scenario of that name (packaged: {', '.join(packaged_names())})")
    return Path(str(resources.files(__package__) / f"{name}.toml"))


def packaged(name: str) -> Scenario:
    """The packaged scenario ``name`` (whatever files exist in the working directory).

    Raises
    ------
    ScenarioError
        If no packaged scenario has that name.
    """
    return from_dict(_read(packaged_path(name), name), name)


def names() -> tuple[str, ...]:
    """Every name :func:`load` accepts besides a path and a family instance (``walls-i2``):
    ``paper``, then the packaged files."""
    return BUILTIN_NAMES + packaged_names()


def _read(path: Path, source: str) -> dict[str, Any]:
    if path.is_dir():
        raise ScenarioError(f"{source}: is a directory, expected a scenario TOML file")
    try:
        return tomllib.loads(path.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{source}: malformed TOML: {exc}") from exc
    except (OSError, UnicodeDecodeError) as exc:
        raise ScenarioError(f"{source}: cannot read: {exc}") from exc


def load(name_or_path: str | os.PathLike[str], *, seed: int = 0) -> Scenario:
    """A scenario by name (``"paper"``, generated from ``seed``; a packaged file such as
    ``"city"``; a family instance such as ``"walls-i2"``) or a TOML file path.

    A packaged scenario's :attr:`Scenario.source` is its name, so ``load(sc.source)``
    reads it again; a file's is the path as given.

    Raises
    ------
    ScenarioError
        If the name is unknown, the file is missing, unreadable or malformed, or its
        content is invalid (the message names the file, the key and the reason).
    """
    s = str(name_or_path)
    path = Path(s)
    if not path.exists():
        if s in BUILTIN_NAMES:
            return paper(seed)
        if s in packaged_names():
            return packaged(s)
        from .families import instance, parse_instance_name

        inst = parse_instance_name(s)
        if inst is not None:
            return instance(*inst)
        raise ScenarioError(f"{s}: no such scenario file (scenario names: {', '.join(names())}, or a family instance such as walls-i0)")
    return from_dict(_read(path, s), s)
