"""Reading and validating a scenario given as TOML data: :func:`from_dict`.

Every problem exits through :class:`ScenarioError` (a ``ValueError``) naming the file,
the key and the reason. The keys, units and defaults are documented in
``experiments/scenarios/README.md``.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Iterable, Mapping

from planners import MAX_WAYPOINTS, Box, CostModel, MovingBox, World

from ..geodetic import parse_origin
from .model import MAX_DEPARTURE_DELAY_S, MISSION_DEFAULTS, MISSION_SWITCHES, MissionMode, Scenario, ScenarioError, UAVSpec

__all__ = ["from_dict", "TOP_KEYS", "DEFAULTS"]

#: The top-level keys of a scenario file and the TOML type of each.
TOP_KEYS: dict[str, type] = {
    "name": str,
    "description": str,
    "bounds": list,
    "speed": float,
    "sensor_range": float,
    "comm_range": float,
    "separation": float,
    "n_waypoints": int,
    "clearance": float,
    "k_c": float,
    "k_d": float,
    "seed": int,
    "origin": list,
    "obstacle": list,
    "popup": list,
    "moving": list,
    "uav": list,
    "mission": dict,
}
#: Defaults of the optional scalar keys (the paper's values).
DEFAULTS: dict[str, float | int] = {
    "speed": 12.0, "sensor_range": 100.0, "comm_range": 250.0, "separation": 20.0,
    "clearance": 0.0, "n_waypoints": 5, "k_c": 2.0, "k_d": 0.5,
}
_FOOTPRINT = ("x", "y", "w", "l", "h")


class _Reader:
    """Typed access to TOML values; every failure names ``source`` and the key."""

    def __init__(self, source: str) -> None:
        self.source = source

    def fail(self, key: str, reason: str) -> ScenarioError:
        return ScenarioError(f"{self.source}: {key}: {reason}")

    def number(self, value: Any, key: str, *, positive: bool = False, nonneg: bool = False) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.fail(key, f"expected a number, got {type(value).__name__} {value!r}")
        v = float(value)
        if not math.isfinite(v):
            raise self.fail(key, f"must be finite, got {value!r}")
        if positive and v <= 0:
            raise self.fail(key, f"must be > 0, got {value!r}")
        if nonneg and v < 0:
            raise self.fail(key, f"must be >= 0, got {value!r}")
        return v

    def vector(self, value: Any, key: str, n: int) -> tuple[float, ...]:
        if not isinstance(value, list) or len(value) != n:
            raise self.fail(key, f"expected a list of {n} numbers, got {value!r}")
        return tuple(self.number(c, f"{key}[{i}]") for i, c in enumerate(value))

    def tables(self, data: Mapping[str, Any], key: str) -> list:
        v = data.get(key, [])
        if not isinstance(v, list):
            raise self.fail(key, f"expected an array of tables ([[{key}]]), got {type(v).__name__}")
        return v

    def box(self, table: Mapping[str, Any], key: str, extra: Iterable[str]) -> Box:
        if not isinstance(table, dict):
            raise self.fail(key, f"expected a table, got {type(table).__name__}")
        allowed = set(_FOOTPRINT) | {"box"} | set(extra)
        unknown = sorted(set(table) - allowed)
        if unknown:
            raise self.fail(f"{key}.{unknown[0]}", f"unknown key (allowed: {', '.join(sorted(allowed))})")
        if "box" in table:
            both = sorted(set(_FOOTPRINT) & set(table))
            if both:
                raise self.fail(f"{key}.{both[0]}", "give either 'box' or the footprint keys x, y, w, l, h, not both")
            b = self.vector(table["box"], f"{key}.box", 6)
            for a, (lo, hi) in zip("xyz", ((b[0], b[3]), (b[1], b[4]), (b[2], b[5]))):
                if lo > hi:
                    raise self.fail(f"{key}.box", f"{a}min {lo} exceeds {a}max {hi} (negative size)")
            return Box(*b)
        missing = [k for k in _FOOTPRINT if k not in table]
        if missing:
            raise self.fail(f"{key}.{missing[0]}", "missing key (give x, y, w, l, h or box = [xmin, ymin, zmin, xmax, ymax, zmax])")
        x, y = (self.number(table[k], f"{key}.{k}") for k in ("x", "y"))
        w, l, h = (self.number(table[k], f"{key}.{k}", nonneg=True) for k in ("w", "l", "h"))
        return Box.from_footprint(x, y, w, l, h)


def _bounds(r: _Reader, b: Any) -> tuple[tuple[float, float], ...]:
    if not isinstance(b, list) or len(b) != 3:
        raise r.fail("bounds", f"expected [[x0, x1], [y0, y1], [z0, z1]], got {b!r}")
    out = []
    for i, axis in enumerate(b):
        lo, hi = r.vector(axis, f"bounds[{i}]", 2)
        if not lo < hi:
            raise r.fail(f"bounds[{i}]", f"lower bound {lo} must be below upper bound {hi}")
        out.append((lo, hi))
    return tuple(out)


def _n_waypoints(r: _Reader, data: Mapping[str, Any]) -> int:
    nw = data.get("n_waypoints", DEFAULTS["n_waypoints"])
    if isinstance(nw, bool) or not isinstance(nw, int) or not 0 <= nw <= MAX_WAYPOINTS:
        raise r.fail(
            "n_waypoints",
            f"expected an integer in [0, {MAX_WAYPOINTS}] (planners.MAX_WAYPOINTS; 0 = the straight line), got {nw!r}",
        )
    return nw


def _settings(r: _Reader, data: Mapping[str, Any]) -> dict[str, Any]:
    """The scalar keys: speed, ranges, separation, clearance, waypoints, cost, seed."""
    out: dict[str, Any] = {}
    for key in ("speed", "sensor_range", "comm_range", "separation", "clearance"):
        out[key] = r.number(data[key], key, positive=key == "speed", nonneg=True) if key in data else DEFAULTS[key]
    out["n_waypoints"] = _n_waypoints(r, data)
    gains = {k: r.number(data[k], k) if k in data else DEFAULTS[k] for k in ("k_c", "k_d")}
    try:
        out["cost"] = CostModel(**gains)
    except ValueError as exc:
        raise r.fail("k_c/k_d", str(exc)) from exc
    seed = data.get("seed")
    if seed is not None and (isinstance(seed, bool) or not isinstance(seed, int)):
        raise r.fail("seed", f"expected an integer, got {seed!r}")
    out["seed"] = seed
    return out


def _popups(r: _Reader, data: Mapping[str, Any]) -> list[tuple[float, Box]]:
    popups = []
    for i, t in enumerate(r.tables(data, "popup")):
        key = f"popup[{i}]"
        bx = r.box(t, key, ("t",))
        if "t" not in t:
            raise r.fail(f"{key}.t", "missing key (appearance time, s)")
        popups.append((r.number(t["t"], f"{key}.t", nonneg=True), bx))
    return popups


def _moving(r: _Reader, data: Mapping[str, Any]) -> list[MovingBox]:
    moving = []
    for i, t in enumerate(r.tables(data, "moving")):
        key = f"moving[{i}]"
        bx = r.box(t, key, ("t", "velocity"))
        if "velocity" not in t:
            raise r.fail(f"{key}.velocity", "missing key ([vx, vy, vz] in m/s)")
        vel = r.vector(t["velocity"], f"{key}.velocity", 3)
        t0 = r.number(t.get("t", 0.0), f"{key}.t", nonneg=True)
        moving.append(MovingBox(bx, vel, t0, present_before=True))
    return moving


def _uavs(r: _Reader, raw: list, world: World, clearance: float) -> list[UAVSpec]:
    statics = world.obstacles
    inflated = [o.inflated(clearance) for o in statics]
    bounds = [list(a) for a in world.bounds]
    uavs = []
    for i, t in enumerate(raw):
        key = f"uav[{i}]"
        if not isinstance(t, dict):
            raise r.fail(key, "expected a table")
        unknown = sorted(set(t) - {"start", "goal"})
        if unknown:
            raise r.fail(f"{key}.{unknown[0]}", "unknown key (allowed: goal, start)")
        pts = {}
        for k in ("start", "goal"):
            if k not in t:
                raise r.fail(f"{key}.{k}", "missing key")
            p = r.vector(t[k], f"{key}.{k}", 3)
            if not world.contains(p):
                raise r.fail(f"{key}.{k}", f"{list(p)} is outside the bounds {bounds}")
            for j, o in enumerate(inflated):
                if o.contains(p):
                    raise r.fail(f"{key}.{k}", f"{list(p)} is inside obstacle[{j}] {statics[j].as_array().tolist()}")
            pts[k] = p
        uavs.append(UAVSpec(pts["start"], pts["goal"]))  # type: ignore[arg-type]
    return uavs


def _mission(r: _Reader, data: Mapping[str, Any]) -> MissionMode | None:
    """The optional ``[mission]`` table: ``flyable`` (bool) and, when flyable, ``turn_radius``
    (m, > 0), the switches :data:`MISSION_SWITCHES` (bool) and ``max_departure_delay_s`` (s, >= 0)."""
    if "mission" not in data:
        return None
    t = data["mission"]
    if not isinstance(t, dict):
        raise r.fail("mission", f"expected a table, got {t!r}")
    flyable_keys = ("turn_radius", *MISSION_SWITCHES, "max_departure_delay_s")
    unknown = sorted(set(t) - {"flyable", *flyable_keys})
    if unknown:
        raise r.fail(f"mission.{unknown[0]}", "unknown key (allowed: flyable, " + ", ".join(flyable_keys) + ")")
    flyable = t.get("flyable")
    if not isinstance(flyable, bool):
        raise r.fail("mission.flyable", f"expected true or false, got {flyable!r}")
    if not flyable:
        for key in flyable_keys:
            if key in t:
                raise r.fail(f"mission.{key}", f"only a flyable mission has {key}")
        return MissionMode(False)
    radius = r.number(t["turn_radius"], "mission.turn_radius", positive=True) if "turn_radius" in t else None
    for key in MISSION_SWITCHES:
        if not isinstance(t.get(key, False), bool):
            raise r.fail(f"mission.{key}", f"expected true or false, got {t[key]!r}")
    delay = (r.number(t["max_departure_delay_s"], "mission.max_departure_delay_s", nonneg=True)
             if "max_departure_delay_s" in t else MAX_DEPARTURE_DELAY_S)
    return MissionMode(True, radius, **{k: t.get(k, MISSION_DEFAULTS[k]) for k in MISSION_SWITCHES},
                       max_departure_delay_s=delay)


def from_dict(data: Mapping[str, Any], source: str = "<dict>") -> Scenario:
    """Validate a scenario given as a dictionary (the TOML structure).

    Parameters
    ----------
    data : mapping
        The parsed TOML document.
    source : str
        The file path (or name) that messages and :attr:`Scenario.source` carry.

    Raises
    ------
    ScenarioError
        On an unknown, missing or ill-typed key, a non-finite number, a negative size,
        ``n_waypoints`` outside ``[0, planners.MAX_WAYPOINTS]``, or a start or goal
        outside the bounds or inside a (clearance-grown) static obstacle.
    """
    r = _Reader(source)
    unknown = sorted(set(data) - set(TOP_KEYS))
    if unknown:
        raise r.fail(unknown[0], f"unknown key (allowed: {', '.join(sorted(TOP_KEYS))})")
    for req in ("bounds", "uav"):
        if req not in data:
            raise r.fail(req, "missing key")
    name = data.get("name", Path(source).stem)
    if not isinstance(name, str):
        raise r.fail("name", f"expected a string, got {name!r}")
    bounds = _bounds(r, data["bounds"])
    settings = _settings(r, data)
    statics = [r.box(t, f"obstacle[{i}]", ()) for i, t in enumerate(r.tables(data, "obstacle"))]
    popups, moving = _popups(r, data), _moving(r, data)
    uavs_raw = r.tables(data, "uav")
    if not uavs_raw:
        raise r.fail("uav", "at least one [[uav]] with start and goal is needed")
    try:
        world = World(bounds, statics, popups=popups, moving=moving)
    except ValueError as exc:
        raise r.fail("bounds", str(exc)) from exc
    uavs = _uavs(r, uavs_raw, world, settings["clearance"])
    try:
        origin = parse_origin(data["origin"], f"{source}: origin") if "origin" in data else None
    except ValueError as exc:
        raise ScenarioError(str(exc)) from None
    mission = _mission(r, data)
    return Scenario(name=name, world=world, uavs=tuple(uavs), source=source, origin=origin, mission=mission, **settings)
