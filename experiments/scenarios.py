"""Scenarios: the paper's seeded world generator and TOML scenario files.

A scenario is a world (bounds, static, pop-up and moving boxes), the UAVs' starts and
goals, and the mission constants (speed, sensor and communication ranges, separation).
``load("paper", seed=S)`` generates the paper's world; ``load(path)`` reads a TOML file
in the format of ``ARCHITECTURE.md``. Every problem with a file exits through
:class:`ScenarioError` (a ``ValueError``) naming the file, the key and the reason.
"""

from __future__ import annotations

import math
import os
import tomllib
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Iterable, Mapping, Sequence

import numpy as np

from planners import Box, CostModel, MovingBox, Problem, World

__all__ = [
    "Scenario",
    "UAVSpec",
    "ScenarioError",
    "load",
    "paper",
    "to_toml",
    "BUILTIN_NAMES",
]

BUILTIN_NAMES = ("paper",)


class ScenarioError(ValueError):
    """A scenario file or name that cannot be used; the message names file, key and reason."""


@dataclass(frozen=True)
class UAVSpec:
    """One UAV: start and goal (metres)."""

    start: tuple[float, float, float]
    goal: tuple[float, float, float]


@dataclass(frozen=True, eq=False)
class Scenario:
    """A complete scenario.

    Attributes
    ----------
    name : str
    world : World
        Bounds, static obstacles, pop-ups ``(t, Box)`` and moving boxes.
    uavs : tuple of UAVSpec
    speed : float, m/s
    sensor_range, comm_range, separation : float, metres
    n_waypoints : int
        Free waypoints per path (the paper's Q - 1 = 5).
    cost : CostModel
    clearance : float, metres
        Obstacle inflation used by planners.
    seed : int or None
        Seed the scenario was generated from (generated scenarios only).
    source : str
        ``"paper (seed S)"`` or the file path.
    """

    name: str
    world: World
    uavs: tuple[UAVSpec, ...]
    speed: float = 12.0
    sensor_range: float = 100.0
    comm_range: float = 250.0
    separation: float = 20.0
    n_waypoints: int = 5
    cost: CostModel = field(default_factory=CostModel)
    clearance: float = 0.0
    seed: int | None = None
    source: str = ""

    def problem(self, uav: int, *, with_popups: bool = False, **overrides: Any) -> Problem:
        """The single-UAV planning problem of UAV ``uav`` (0-based) on the static world.

        Parameters
        ----------
        uav : int
        with_popups : bool
            Include the pop-up obstacles as if known from the start.
        **overrides
            ``n_waypoints``, ``cost`` or ``clearance``.

        Raises
        ------
        ValueError
            If ``uav`` is out of range.
        """
        if not 0 <= uav < len(self.uavs):
            raise ValueError(f"uav {uav} out of range: scenario {self.name!r} has {len(self.uavs)} UAVs (0-{len(self.uavs) - 1})")
        world = self.world.static_only()
        if with_popups:
            world = world.with_obstacles(b for _, b in self.world.popups)
        u = self.uavs[uav]
        kw = {"n_waypoints": self.n_waypoints, "cost": self.cost, "clearance": self.clearance, **overrides}
        return Problem(world, u.start, u.goal, **kw)

    def problems(self) -> list[Problem]:
        """Every UAV's single-UAV problem."""
        return [self.problem(i) for i in range(len(self.uavs))]


# --------------------------------------------------------------------------------------------
# the paper's world


def paper(
    seed: int = 0, *, n_static: int = 15, n_popups: int = 5, n_uavs: int = 5, size: float = 1000.0,
    popup_clear: float = 100.0,
) -> Scenario:
    """The paper's scenario (Section V), generated from ``seed``.

    1000 m x 1000 m x 600 m; 15 static ground-standing boxes, 5 to 150 m wide and up
    to 500 m tall; 5 pop-up boxes appearing between 15 s and 60 s near the UAVs'
    straight routes; 5 UAVs flying west to east at 12 m/s; sensor range 100 m,
    communication range 250 m. Larger worlds for scale studies through ``size``,
    ``n_static``, ``n_uavs``.

    Parameters
    ----------
    seed : int
    n_static, n_popups, n_uavs : int
    size : float, metres
        Side of the square world.
    popup_clear : float, metres
        A pop-up never appears closer than this to a UAV's nominal position (its
        straight start-goal line flown at 12 m/s, allowing a lag of 30 %): the paper's
        pop-ups are detected at the sensor range and avoided, not dropped onto a UAV.
        An obstacle appearing too close to turn is an unavoidable situation (the
        mission reports it); the default scenarios are built to have none.

    Returns
    -------
    Scenario
    """
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed: expected an integer >= 0, got {seed!r}")
    rng = np.random.default_rng(np.random.SeedSequence([20070704, int(seed)]))
    scale = size / 1000.0
    bounds = ((0.0, size), (0.0, size), (0.0, 600.0))
    # UAVs: starts on the west edge, goals on the east edge, spread in y, low altitude
    ys = np.sort(rng.uniform(0.08, 0.92, size=n_uavs)) * size
    ys = _spread(ys, 40.0 * scale, 0.05 * size, 0.95 * size)
    yg = _spread(np.sort(rng.uniform(0.08, 0.92, size=n_uavs)) * size, 40.0 * scale, 0.05 * size, 0.95 * size)
    yg = rng.permutation(yg)
    zs = rng.uniform(40.0, 100.0, size=n_uavs)
    zg = rng.uniform(40.0, 100.0, size=n_uavs)
    starts = [(float(rng.uniform(20, 60) * scale), float(y), float(z)) for y, z in zip(ys, zs)]
    goals = [(float(size - rng.uniform(20, 60) * scale), float(y), float(z)) for y, z in zip(yg, zg)]
    keep_out = [np.array(p) for p in starts + goals]

    def clear_of_uavs(b: Box, margin: float = 30.0) -> bool:
        return all(not b.inflated(margin).contains(p) for p in keep_out)

    statics: list[Box] = []
    while len(statics) < n_static:
        x, y = rng.uniform(0.12, 0.88, size=2) * size
        w, l = rng.uniform(50.0, 150.0, size=2) * max(scale, 1.0) ** 0.0
        h = rng.uniform(80.0, 500.0)
        b = Box.from_footprint(float(x), float(y), float(w), float(l), float(h))
        if clear_of_uavs(b):
            statics.append(b)
    popups: list[tuple[float, Box]] = []
    while len(popups) < n_popups:
        i = int(rng.integers(n_uavs))
        f = rng.uniform(0.25, 0.75)
        s, g = np.array(starts[i]), np.array(goals[i])
        c = s + f * (g - s) + np.array([*rng.normal(0.0, 25.0, size=2), 0.0])
        w, l = rng.uniform(40.0, 90.0, size=2)
        h = rng.uniform(250.0, 450.0)
        b = Box.from_footprint(float(c[0]), float(c[1]), float(w), float(l), float(h))
        # appear a little before the UAV would get there on its straight line
        t_arrive = f * float(np.linalg.norm(g - s)) / 12.0
        t = float(max(5.0, t_arrive - rng.uniform(12.0, 25.0)))
        if clear_of_uavs(b) and _clear_of_nominal(b, starts, goals, t, 12.0, popup_clear):
            popups.append((round(t, 2), b))
    world = World(bounds, statics, popups=sorted(popups, key=lambda p: p[0]))
    return Scenario(
        name="paper",
        world=world,
        uavs=tuple(UAVSpec(s, g) for s, g in zip(starts, goals)),
        seed=int(seed),
        source=f"paper (seed {seed})",
    )


def _clear_of_nominal(b: Box, starts: Sequence, goals: Sequence, t: float, speed: float, dist: float) -> bool:
    """Whether box ``b`` is at least ``dist`` from every UAV's nominal position at time
    ``t``: anywhere on its straight start-goal line between where it would be at 70 %
    and at 100 % of the distance flown at ``speed`` (a UAV detouring around the static
    obstacles lags behind its straight-line schedule)."""
    lo = np.array(b.as_array()[:3])
    hi = np.array(b.as_array()[3:])
    for s, g in zip(starts, goals):
        s, g = np.asarray(s, float), np.asarray(g, float)
        length = float(np.linalg.norm(g - s))
        if length == 0.0:
            continue
        f1 = min(1.0, speed * t / length)
        f0 = 0.7 * f1
        for f in np.linspace(f0, f1, 16):
            p = s + f * (g - s)
            d = np.maximum(0.0, np.maximum(lo - p, p - hi))
            if float(np.sqrt((d * d).sum())) < dist:
                return False
    return True


def _spread(v: np.ndarray, gap: float, lo: float, hi: float) -> np.ndarray:
    """Push sorted values apart to at least ``gap`` (keeping them within [lo, hi])."""
    v = np.clip(np.sort(v), lo, hi)
    for i in range(1, v.size):
        v[i] = max(v[i], v[i - 1] + gap)
    over = v[-1] - hi if v.size else 0.0
    if over > 0:
        v -= over
    return v


# --------------------------------------------------------------------------------------------
# TOML files

_TOP_KEYS = {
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
    "obstacle": list,
    "popup": list,
    "moving": list,
    "uav": list,
}
_FOOTPRINT = ("x", "y", "w", "l", "h")


class _Reader:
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


def _parse(data: Mapping[str, Any], source: str) -> Scenario:
    r = _Reader(source)
    unknown = sorted(set(data) - set(_TOP_KEYS))
    if unknown:
        raise r.fail(unknown[0], f"unknown key (allowed: {', '.join(sorted(_TOP_KEYS))})")
    for req in ("bounds", "uav"):
        if req not in data:
            raise r.fail(req, "missing key")
    name = data.get("name", Path(source).stem)
    if not isinstance(name, str):
        raise r.fail("name", f"expected a string, got {name!r}")
    b = data["bounds"]
    if not isinstance(b, list) or len(b) != 3:
        raise r.fail("bounds", f"expected [[x0, x1], [y0, y1], [z0, z1]], got {b!r}")
    bounds = []
    for i, axis in enumerate(b):
        lo, hi = r.vector(axis, f"bounds[{i}]", 2)
        if not lo < hi:
            raise r.fail(f"bounds[{i}]", f"lower bound {lo} must be below upper bound {hi}")
        bounds.append((lo, hi))
    consts = {}
    for key, default in (("speed", 12.0), ("sensor_range", 100.0), ("comm_range", 250.0), ("separation", 20.0)):
        consts[key] = r.number(data[key], key, positive=key == "speed", nonneg=True) if key in data else default
    clearance = r.number(data["clearance"], "clearance", nonneg=True) if "clearance" in data else 0.0
    nw = data.get("n_waypoints", 5)
    if isinstance(nw, bool) or not isinstance(nw, int) or nw < 1:
        raise r.fail("n_waypoints", f"expected an integer >= 1, got {nw!r}")
    try:
        cost = CostModel(
            k_c=r.number(data["k_c"], "k_c") if "k_c" in data else 2.0,
            k_d=r.number(data["k_d"], "k_d") if "k_d" in data else 0.5,
        )
    except ValueError as exc:
        raise r.fail("k_c/k_d", str(exc)) from exc
    seed = data.get("seed")
    if seed is not None and (isinstance(seed, bool) or not isinstance(seed, int)):
        raise r.fail("seed", f"expected an integer, got {seed!r}")

    def tables(key: str) -> list:
        v = data.get(key, [])
        if not isinstance(v, list):
            raise r.fail(key, f"expected an array of tables ([[{key}]]), got {type(v).__name__}")
        return v

    statics = [r.box(t, f"obstacle[{i}]", ()) for i, t in enumerate(tables("obstacle"))]
    popups = []
    for i, t in enumerate(tables("popup")):
        key = f"popup[{i}]"
        bx = r.box(t, key, ("t",))
        if "t" not in t:
            raise r.fail(f"{key}.t", "missing key (appearance time, s)")
        popups.append((r.number(t["t"], f"{key}.t", nonneg=True), bx))
    moving = []
    for i, t in enumerate(tables("moving")):
        key = f"moving[{i}]"
        bx = r.box(t, key, ("t", "velocity"))
        if "velocity" not in t:
            raise r.fail(f"{key}.velocity", "missing key ([vx, vy, vz] in m/s)")
        vel = r.vector(t["velocity"], f"{key}.velocity", 3)
        t0 = r.number(t.get("t", 0.0), f"{key}.t", nonneg=True)
        moving.append(MovingBox(bx, vel, t0, present_before=True))
    uavs_raw = tables("uav")
    if not uavs_raw:
        raise r.fail("uav", "at least one [[uav]] with start and goal is needed")
    try:
        world = World(tuple(bounds), statics, popups=popups, moving=moving)
    except ValueError as exc:
        raise r.fail("bounds", str(exc)) from exc
    uavs = []
    inflated = [o.inflated(clearance) for o in statics]
    for i, t in enumerate(uavs_raw):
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
                raise r.fail(f"{key}.{k}", f"{list(p)} is outside the bounds {[list(a) for a in bounds]}")
            for j, o in enumerate(inflated):
                if o.contains(p):
                    raise r.fail(f"{key}.{k}", f"{list(p)} is inside obstacle[{j}] {statics[j].as_array().tolist()}")
            pts[k] = p
        uavs.append(UAVSpec(pts["start"], pts["goal"]))  # type: ignore[arg-type]
    return Scenario(
        name=name,
        world=world,
        uavs=tuple(uavs),
        n_waypoints=nw,
        cost=cost,
        clearance=clearance,
        seed=seed,
        source=source,
        **consts,
    )


def load(name_or_path: str | os.PathLike[str], *, seed: int = 0) -> Scenario:
    """A built-in scenario by name (``"paper"``, generated from ``seed``) or a TOML file.

    Raises
    ------
    ScenarioError
        If the name is unknown, the file is missing, unreadable or malformed, or its
        content is invalid (the message names the file, the key and the reason).
    """
    s = str(name_or_path)
    if s in BUILTIN_NAMES and not Path(s).exists():
        return paper(seed)
    path = Path(s)
    if not path.exists():
        raise ScenarioError(f"{s}: no such scenario file (built-in scenarios: {', '.join(BUILTIN_NAMES)})")
    if path.is_dir():
        raise ScenarioError(f"{s}: is a directory, expected a scenario TOML file")
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{s}: malformed TOML: {exc}") from exc
    except (OSError, UnicodeDecodeError) as exc:
        raise ScenarioError(f"{s}: cannot read: {exc}") from exc
    return _parse(data, s)


def from_dict(data: Mapping[str, Any], source: str = "<dict>") -> Scenario:
    """Validate a scenario given as a dictionary (the TOML structure)."""
    return _parse(data, source)


def _fmt(v: float) -> str:
    return repr(float(v))


def to_toml(sc: Scenario) -> str:
    """The scenario as TOML text that :func:`load` reads back to the same scenario.

    Obstacles are written with ``box = [...]`` so that every box is reproduced exactly.
    """
    lines = [f"name = {sc.name!r}".replace("'", '"')]
    if sc.seed is not None:
        lines.append(f"seed = {int(sc.seed)}")
    b = sc.world.bounds
    lines.append("bounds = [" + ", ".join(f"[{_fmt(lo)}, {_fmt(hi)}]" for lo, hi in b) + "]")
    for key in ("speed", "sensor_range", "comm_range", "separation", "clearance"):
        lines.append(f"{key} = {_fmt(getattr(sc, key))}")
    lines.append(f"n_waypoints = {sc.n_waypoints}")
    lines.append(f"k_c = {_fmt(sc.cost.k_c)}")
    lines.append(f"k_d = {_fmt(sc.cost.k_d)}")

    def box(bx: Box) -> str:
        return "box = [" + ", ".join(_fmt(c) for c in bx.as_array()) + "]"

    for o in sc.world.obstacles:
        lines += ["", "[[obstacle]]", box(o)]
    for t, o in sc.world.popups:
        lines += ["", "[[popup]]", box(o), f"t = {_fmt(t)}"]
    for m in sc.world.moving:
        lines += ["", "[[moving]]", box(m.box), "velocity = [" + ", ".join(_fmt(c) for c in m.velocity) + "]", f"t = {_fmt(m.t0)}"]
    for u in sc.uavs:
        lines += ["", "[[uav]]", "start = [" + ", ".join(_fmt(c) for c in u.start) + "]", "goal = [" + ", ".join(_fmt(c) for c in u.goal) + "]"]
    return "\n".join(lines) + "\n"


def with_uavs(sc: Scenario, uavs: Iterable[UAVSpec]) -> Scenario:
    """A copy of ``sc`` with other UAVs."""
    return replace(sc, uavs=tuple(uavs))
