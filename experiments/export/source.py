"""Reading the output folder of ``uavplan plan`` or ``uavplan mission`` for export.

A plan folder holds ``path.csv`` and ``result.json``; the scenario is the TOML text under
``result.json``'s ``"scenario_toml"`` key or, failing that, the file named by its
``"scenario"`` key. A mission folder holds ``scenario.toml`` and ``trajectories.csv`` (and,
for the initial plans, ``plans.csv``: see :func:`plans_frame`). The scenario's optional
``origin`` key is read by the scenario loader (:attr:`Scenario.origin`).
"""

from __future__ import annotations

import json
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Mapping

import numpy as np
import pandas as pd

from ..geodetic import Origin
from ..scenarios import Scenario, from_dict
from .geometry import simplify

__all__ = ["Source", "read_folder", "plans_frame", "PLANS_COLUMNS", "FLOWN_TOLERANCE_M"]

#: the flown track is exported as the fewest waypoints within this distance of it (metres)
FLOWN_TOLERANCE_M = 1.0
#: columns of a mission's ``plans.csv``: one row per waypoint of every path planned
PLANS_COLUMNS = ("uav", "t", "kind", "k", "x", "y", "z")
#: the ``kind`` of the initial plans in ``plans.csv`` (the mission's ``plan`` event)
INITIAL_KIND = "plan"


@dataclass(frozen=True, eq=False)
class Source:
    """What an output folder gives to export.

    Attributes
    ----------
    folder : Path
    scenario : Scenario
    origin : Origin or None
        The scenario's ``origin`` key, if it has one.
    routes : dict of str to ndarray (N, 3)
        World points per route name, start to goal.
    turn_radius : float or None
        Corner radius of the flyable model of the planned routes (``None``: sharp corners).
    planned : frozenset of str
        The routes that are waypoint plans (their corners get rounded); the others are flown tracks.
    start_heading : float or None
        Heading at the start (rad) of a plan made with ``start_heading`` (its first turn).
    notes : tuple of str
        What could not be exported and why (printed by the command).
    start_after_s : dict of str to float
        A mission's routes: when each starts, seconds after the mission's start (a UAV that
        waited at the base departs late, ``summary.json``'s ``departure_time_s``); empty for a plan.
    """

    folder: Path
    scenario: Scenario
    origin: Origin | None
    routes: dict[str, np.ndarray]
    turn_radius: float | None = None
    planned: frozenset[str] = frozenset()
    notes: tuple[str, ...] = field(default=())
    start_heading: float | None = None
    start_after_s: Mapping[str, float] = field(default_factory=dict)


def _scenario(text: str, source: str) -> tuple[Scenario, Origin | None]:
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"{source}: malformed TOML: {exc}") from None
    sc = from_dict(data, source)
    return sc, sc.origin


def _points(frame: pd.DataFrame, source: str) -> np.ndarray:
    try:
        p = frame[["x", "y", "z"]].to_numpy(dtype=float)
    except ValueError:
        raise ValueError(f"{source}: x, y, z must be numbers") from None
    if len(p) < 2 or not np.isfinite(p).all():
        raise ValueError(f"{source}: expected at least 2 rows of finite x, y, z, got {len(p)} rows")
    return p


def _csv(path: Path, columns: Iterable[str]) -> pd.DataFrame:
    """The CSV file, with a clear error when it is malformed or lacks one of ``columns``."""
    try:
        frame = pd.read_csv(path)
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as exc:
        raise ValueError(f"{path}: not a readable CSV file: {str(exc).splitlines()[0]}") from None
    missing = [c for c in columns if c not in frame.columns]
    if missing:
        raise ValueError(f"{path}: missing column {missing[0]!r} (expected {', '.join(columns)})")
    return frame


def _json(path: Path) -> Mapping[str, Any]:
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise ValueError(f"{path}: not a JSON file: {exc}") from None
    if not isinstance(data, dict):
        raise ValueError(f"{path}: expected a JSON object")
    return data


def _turn_radius(info: Mapping[str, Any], source: str) -> float | None:
    r = info.get("turn_radius")
    if r is None:
        return None
    if isinstance(r, bool) or not isinstance(r, (int, float)) or not math.isfinite(r) or r < 0:
        raise ValueError(f"{source}: turn_radius: expected a number >= 0 or null, got {r!r}")
    return float(r) or None


def _read_plan(folder: Path) -> Source:
    info = _json(folder / "result.json")
    if isinstance(info.get("scenario_toml"), str):
        sc, origin = _scenario(info["scenario_toml"], f"{folder / 'result.json'}: scenario_toml")
    else:
        name = info.get("scenario")
        path = Path(name) if isinstance(name, str) else None
        if path is None or not path.is_file():
            raise ValueError(f"{folder / 'result.json'}: no 'scenario_toml' key, and its 'scenario' {name!r} is not a "
                             "scenario file: the scenario (its speed, obstacles and origin) cannot be recovered")
        sc, origin = _scenario(path.read_text(encoding="utf-8"), str(path))
    path_csv = folder / "path.csv"
    routes = {"path": _points(_csv(path_csv, ("x", "y", "z")), str(path_csv))}
    heading = info.get("start_heading")
    if heading is not None and (isinstance(heading, bool) or not isinstance(heading, (int, float)) or not math.isfinite(heading)):
        raise ValueError(f"{folder / 'result.json'}: start_heading: expected a finite number (rad) or null, got {heading!r}")
    return Source(folder, sc, origin, routes, _turn_radius(info, str(folder / "result.json")), frozenset(routes),
                  start_heading=None if heading is None else float(heading))


def plans_frame(plans: Iterable[Mapping[str, Any]]) -> pd.DataFrame:
    """Every path planned in a mission as rows of :data:`PLANS_COLUMNS` (``plans.csv``).

    Parameters
    ----------
    plans : iterable of dict
        ``{"uav", "t", "kind", "path" (K, 3)}``, as ``MissionLog.plans``.
    """
    rows = [(int(p["uav"]), float(p["t"]), str(p["kind"]), k, *map(float, xyz))
            for p in plans for k, xyz in enumerate(np.asarray(p["path"], dtype=float))]
    return pd.DataFrame(rows, columns=list(PLANS_COLUMNS))


def _read_mission(folder: Path) -> Source:
    toml = folder / "scenario.toml"
    try:
        text = toml.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise ValueError(f"{toml}: not a text file") from None
    sc, origin = _scenario(text, str(toml))
    traj_csv = folder / "trajectories.csv"
    traj = _csv(traj_csv, ("t", "uav", "x", "y", "z"))
    summary = folder / "summary.json"
    data = _json(summary) if summary.is_file() else {}
    departures = _departures(data, str(summary))
    routes: dict[str, np.ndarray] = {}
    start_after: dict[str, float] = {}
    notes: list[str] = []
    plans_csv = folder / "plans.csv"
    initial = _csv(plans_csv, PLANS_COLUMNS) if plans_csv.is_file() else None
    if initial is None:
        notes.append(f"{plans_csv} is missing: the initial plans (uav{{i}}_initial) are not exported")
    flown = {int(u): g for u, g in traj.sort_values(["uav", "t"], kind="stable").groupby("uav")}
    planned_at_base = initial[initial["kind"] == INITIAL_KIND] if initial is not None else None
    # a UAV still waiting at the base when the mission ended has an initial plan but no track
    base_uavs = set() if planned_at_base is None else {int(u) for u in planned_at_base["uav"]}
    for i in sorted(flown.keys() | base_uavs):
        t_dep = departures.get(i, 0.0)
        if planned_at_base is not None:
            rows = planned_at_base[planned_at_base["uav"] == i].sort_values("k", kind="stable")
            if len(rows):
                routes[f"uav{i}_initial"] = _points(rows, f"{plans_csv} (uav {i})")
                start_after[f"uav{i}_initial"] = t_dep
        if i in flown:
            routes[f"uav{i}_flown"] = simplify(_points(flown[i], f"{traj_csv} (uav {i})"), FLOWN_TOLERANCE_M)
            start_after[f"uav{i}_flown"] = t_dep
        if t_dep > 0:
            notes.append(f"uav{i} waited at the base in the mission: start uav{i}_initial {t_dep:g} s after the others "
                         "(its plan was made for that departure; departures.csv)")
    planned = frozenset(n for n in routes if n.endswith("_initial"))
    return Source(folder, sc, origin, routes, _turn_radius(data, str(summary)), planned, tuple(notes),
                  start_after_s=start_after)


def _departures(summary: Mapping[str, Any], source: str) -> dict[int, float]:
    """Each UAV's ``departure_time_s`` (s after the mission's start; > 0 for one that waited
    at the base, whose initial plan was made for that departure), by UAV index."""
    out: dict[int, float] = {}
    uavs = summary.get("uavs", [])
    for u in uavs if isinstance(uavs, list) else []:
        t = u.get("departure_time_s") if isinstance(u, Mapping) else None
        if t is None:
            continue
        if isinstance(t, bool) or not isinstance(t, (int, float)) or not math.isfinite(t) or t < 0:
            raise ValueError(f"{source}: uav {u.get('uav')!r}: departure_time_s: expected a number >= 0, got {t!r}")
        if isinstance(u.get("uav"), int) and not isinstance(u.get("uav"), bool):
            out[u["uav"]] = float(t)
    return out


def read_folder(folder: str | Path) -> Source:
    """The scenario and routes of a ``uavplan plan`` or ``uavplan mission`` output folder.

    Raises
    ------
    ValueError
        If the folder is neither (the message names the files looked for), or a file in it
        is malformed, or the scenario cannot be recovered.
    """
    d = Path(folder)
    if not d.is_dir():
        raise ValueError(f"--from {d}: no such directory")
    if (d / "path.csv").is_file() and (d / "result.json").is_file():
        return _read_plan(d)
    if (d / "scenario.toml").is_file() and (d / "trajectories.csv").is_file():
        return _read_mission(d)
    raise ValueError(f"--from {d}: neither a 'uavplan plan' output (path.csv, result.json) "
                     "nor a 'uavplan mission' output (scenario.toml, trajectories.csv)")
