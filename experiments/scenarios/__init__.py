"""Scenarios: the paper's seeded world generator, the packaged scenario files and TOML files.

A scenario is a world (bounds, static, pop-up and moving boxes), the UAVs' starts and
goals, and the mission constants (speed, sensor and communication ranges, separation).
``load("paper", seed=S)`` generates the paper's world; ``load("city")`` reads a scenario
file shipped here (:func:`packaged_names`); ``load(path)`` reads a TOML file in the
format of ``experiments/scenarios/README.md``. Every problem with a file exits through
:class:`ScenarioError` (a ``ValueError``) naming the file, the key and the reason.

Modules: :mod:`.model` (:class:`Scenario`, :class:`UAVSpec`, :class:`Knowledge`, and
:meth:`Scenario.problem`, the one builder of a UAV's planning problem),
:mod:`.generate` (:func:`paper`, :func:`scaled_scenario`), :mod:`.reader` (:func:`from_dict`: validation),
:mod:`.writer` (:func:`to_toml`), :mod:`.catalog` (:func:`load`: names and paths),
:mod:`.families` (the seeded problem families ``walls``, ``city``, ... and ``suite``:
:data:`FAMILIES`, :func:`instance`).
"""

from __future__ import annotations

from .catalog import BUILTIN_NAMES, load, names, packaged, packaged_names, packaged_path
from .families import FAMILIES, SUITE, Family, family_names, instance, instances
from .generate import paper, scaled_scenario
from .model import MAX_DEPARTURE_DELAY_S, MISSION_DEFAULTS, MISSION_SWITCHES, Knowledge, MissionMode, Scenario, ScenarioError, UAVSpec, with_uavs
from .reader import from_dict
from .writer import to_toml

__all__ = [
    "MISSION_DEFAULTS",
    "MISSION_SWITCHES",
    "MAX_DEPARTURE_DELAY_S",
    "MissionMode",
    "Scenario",
    "UAVSpec",
    "Knowledge",
    "ScenarioError",
    "load",
    "paper",
    "scaled_scenario",
    "from_dict",
    "to_toml",
    "with_uavs",
    "BUILTIN_NAMES",
    "names",
    "packaged_names",
    "packaged_path",
    "packaged",
    "Family",
    "FAMILIES",
    "SUITE",
    "family_names",
    "instance",
    "instances",
]
