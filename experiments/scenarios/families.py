"""Problem families: seeded generators of hard worlds, loadable by name (``walls``, ``city``, ...).

A family is a seeded generator: instance ``i`` of family ``F`` is the scenario
``F-i{i}`` built from ``numpy.random.default_rng(SeedSequence([tag(F), i]))`` alone, so
the same instance is the same TOML text on every machine. ``uavplan compare --scenarios
walls`` runs the family's default instances (:attr:`Family.n_instances`), ``walls-i2``
one instance, ``suite`` every family; ``uavplan plan --scenario walls-i2`` plans one.
Problem ids are ``{family}-i{i}-u{uav}``.

Every instance is checked when generated (:func:`check`) and redrawn from the same
generator until it passes:

* every start and goal is inside the bounds and outside every obstacle grown by the
  clearance (``planners.Problem`` builds);
* the straight line of every UAV meets an obstacle (exact test, ``Problem.evaluate``):
  otherwise the problem is trivial;
* a collision-free route exists: on a coarse grid of the bounds, a cell is free when no
  grown obstacle meets it (closed boxes), and the start's and the goal's cells must be
  free and in one 6-connected component of free cells (``scipy.ndimage.label``). The
  polyline start -> cell centres -> goal through such cells is then collision-free, so
  the test never passes an infeasible instance (it may reject a feasible one whose
  passages are narrower than a few cells; those are redrawn).

Families and their default instance counts are :data:`FAMILIES`; the paper's family is
``paper`` (:func:`experiments.scenarios.paper`), and stays the default of ``uavplan plan``.
"""

from __future__ import annotations

import hashlib
import re
from dataclasses import dataclass, replace
from typing import Callable, Sequence

import numpy as np

from planners import Box, CostModel, Problem, World

from .model import Scenario, ScenarioError, UAVSpec

__all__ = [
    "Family",
    "FAMILIES",
    "SUITE",
    "family_names",
    "instance",
    "instances",
    "parse_instance_name",
    "check",
    "route_exists",
    "line_blocked",
]

#: ``--scenarios suite``: every family of :data:`FAMILIES`.
SUITE = "suite"

_INSTANCE = re.compile(r"^(?P<family>[a-z]+)-i(?P<index>\d+)$")
_MAX_DRAWS = 200


def _rng(family: str, index: int) -> np.random.Generator:
    tag = int.from_bytes(hashlib.sha256(family.encode("utf-8")).digest()[:4], "little")
    return np.random.default_rng(np.random.SeedSequence([tag, int(index)]))


def _r(v: float) -> float:
    """Round a generated coordinate to 0.1 m (short, exact TOML text)."""
    return round(float(v), 1)


# ----------------------------------------------------------------------------------------
# the checks


def line_blocked(problem: Problem) -> bool:
    """Whether the straight start-goal line meets an obstacle (exact test)."""
    _, viol = problem.evaluate(problem.straight_line(0)[None])
    return bool(viol[0] > 0.0)


def route_exists(problem: Problem, cell: float | tuple[float, float, float]) -> bool:
    """Whether a collision-free route from start to goal exists through a coarse grid.

    The bounds are cut into cells of ``cell`` metres (one size or (x, y, z) sizes; the
    last cell of an axis may be smaller); a cell ``[i c, (i + 1) c)`` (per axis) is free
    when no obstacle grown by the clearance (a closed box) meets it. True when the
    start's and the goal's cells are free and 6-connected through free cells: the
    polyline from the start through the cells' centres to the goal then stays inside
    the free cells (a face shared by two cells belongs to one of them), so it is
    collision-free.

    Parameters
    ----------
    problem : planners.Problem
    cell : float or (float, float, float), metres

    Returns
    -------
    bool
        True proves a route exists; False may be a feasible route narrower than the cells.
    """
    from scipy import ndimage

    lo, hi = problem.world.lower, problem.world.upper
    size = np.broadcast_to(np.asarray(cell, dtype=float), (3,))
    n = np.maximum(1, np.ceil((hi - lo) / size).astype(int))
    occ = np.zeros(tuple(n), dtype=bool)
    for b in problem.inflated_boxes:
        i0 = np.clip(np.floor((b[:3] - lo) / size).astype(int), 0, n)
        i1 = np.clip(np.floor((b[3:] - lo) / size).astype(int) + 1, 0, n)
        if np.all(i1 > i0):
            occ[i0[0]:i1[0], i0[1]:i1[1], i0[2]:i1[2]] = True
    labels, _ = ndimage.label(~occ)
    ia = tuple(np.minimum((problem.start - lo) // size, n - 1).astype(int))
    ib = tuple(np.minimum((problem.goal - lo) // size, n - 1).astype(int))
    return bool(labels[ia] != 0 and labels[ia] == labels[ib])


def check(sc: Scenario, cell: float | tuple[float, float, float]) -> str | None:
    """Why scenario ``sc`` is not a valid family instance, or None if it is.

    Every UAV's problem must build (start and goal in the bounds, outside the grown
    obstacles), its straight line must be blocked (:func:`line_blocked`) and a route
    must exist (:func:`route_exists` on cells of ``cell`` metres).
    """
    for u in range(len(sc.uavs)):
        try:
            p = sc.problem(u)
        except ValueError as exc:
            return f"uav {u}: {exc}"
        if not line_blocked(p):
            return f"uav {u}: the straight line is free"
        if not route_exists(p, cell):
            return f"uav {u}: no route found on the {cell} m grid"
    return None


# ----------------------------------------------------------------------------------------
# families


@dataclass(frozen=True)
class Family:
    """A seeded family of problem worlds.

    Attributes
    ----------
    name : str
    description : str
    n_instances : int
        Instances run by ``--scenarios NAME`` (``NAME-i{i}`` for i < n_instances).
    draw : callable (numpy.random.Generator, int) -> Scenario
        One candidate world of instance ``i`` from the generator (may be invalid).
    cell : float or (float, float, float), metres
        Grid of the route check (:func:`route_exists`).
    """

    name: str
    description: str
    n_instances: int
    draw: Callable[[np.random.Generator, int], Scenario]
    cell: float | tuple[float, float, float] = 10.0

    def instance(self, index: int) -> Scenario:
        """Instance ``index`` (>= 0): the first candidate drawn from its seed that passes :func:`check`.

        Raises
        ------
        ScenarioError
            If ``index`` is not an integer >= 0, or no valid candidate was drawn.
        """
        if isinstance(index, bool) or not isinstance(index, (int, np.integer)) or index < 0:
            raise ScenarioError(f"{self.name}: instance index must be an integer >= 0, got {index!r}")
        rng = _rng(self.name, int(index))
        why = ""
        for _ in range(_MAX_DRAWS):
            sc = self.draw(rng, int(index))
            why = check(sc, self.cell) or ""
            if not why:
                name = f"{self.name}-i{int(index)}"
                return replace(sc, name=name, seed=int(index), source=name)
        raise ScenarioError(f"{self.name}-i{index}: no valid world in {_MAX_DRAWS} draws (last: {why})")


def _scenario(bounds, boxes: Sequence[Box], uavs: Sequence[tuple], *, n_waypoints: int, clearance: float) -> Scenario:
    return Scenario(
        name="", world=World(bounds, list(boxes)), n_waypoints=n_waypoints, clearance=clearance, cost=CostModel(),
        uavs=tuple(UAVSpec(tuple(map(_r, s)), tuple(map(_r, g))) for s, g in uavs),
    )


def _box(x0, y0, z0, x1, y1, z1) -> Box:
    return Box(_r(x0), _r(y0), _r(z0), _r(x1), _r(y1), _r(z1))


def _west_east(rng: np.random.Generator, side: float, z: tuple[float, float]) -> tuple:
    """A start on the west edge and a goal on the east edge, random y and altitude."""
    ys, yg = rng.uniform(0.1, 0.9, size=2) * side
    zs, zg = rng.uniform(*z, size=2)
    return (rng.uniform(20, 50), ys, zs), (side - rng.uniform(20, 50), yg, zg)


def _walls(rng: np.random.Generator, index: int) -> Scenario:
    """One to three walls from south to north, to the ceiling, each with one to three gaps."""
    side, top = 1000.0, 400.0
    k = int(rng.integers(1, 4))
    xs = np.sort(rng.uniform(250, 750, size=k))
    while k > 1 and np.min(np.diff(xs)) < 120:
        xs = np.sort(rng.uniform(250, 750, size=k))
    boxes = []
    for x in xs:
        t = rng.uniform(20, 40)
        g = int(rng.integers(1, 4))
        widths = rng.uniform(50, 90, size=g)
        centres = np.sort(rng.uniform(80, side - 80, size=g))
        edges = [0.0]
        for c, w in zip(centres, widths):
            a, b = max(edges[-1], c - w / 2), c + w / 2
            if b - a >= 50:
                edges += [a, b]
        edges.append(side)
        for y0, y1 in zip(edges[0::2], edges[1::2]):
            if y1 > y0:
                boxes.append(_box(x - t / 2, y0, 0, x + t / 2, y1, top))
    uav = _west_east(rng, side, (40, 150))
    while _gap_distance(boxes, uav) < 60.0:  # the straight line meets every wall 60 m or more from a gap
        uav = _west_east(rng, side, (40, 150))
    return _scenario(((0, side), (0, side), (0, top)), boxes, [uav], n_waypoints=5, clearance=5.0)


def _gap_distance(boxes: Sequence[Box], uav: tuple, side: float = 1000.0) -> float:
    """Smallest distance, along y, from where the straight line crosses a wall to a gap in it."""
    (xs, ys, _), (xg, yg, _) = uav
    out = np.inf
    for x in {(b.xmin + b.xmax) / 2 for b in boxes}:
        y = ys + (yg - ys) * (x - xs) / (xg - xs)
        segs = [b for b in boxes if abs((b.xmin + b.xmax) / 2 - x) < 1e-9]
        inside = [b for b in segs if b.ymin <= y <= b.ymax]
        if not inside:
            return 0.0
        b = inside[0]
        ends = [e for e in (b.ymin, b.ymax) if 0.0 < e < side]
        out = min([out] + [abs(y - e) for e in ends])
    return float(out)


def _city(rng: np.random.Generator, index: int) -> Scenario:
    """A street-canyon grid: low blocks (over is an option) and towers (around is the way)."""
    from .catalog import packaged

    if index == 0:
        return packaged("city")
    nb = int(rng.integers(4, 7))
    block, street = rng.uniform(60, 100), rng.uniform(40, 60)
    margin = 150.0
    side = 2 * margin + nb * block + (nb - 1) * street
    cruise = rng.uniform(40, 60)
    boxes = []
    for i in range(nb):
        for j in range(nb):
            x0, y0 = margin + i * (block + street), margin + j * (block + street)
            low = rng.random() < 0.55
            h = cruise + (rng.uniform(10, 45) if low else rng.uniform(80, 180))
            boxes.append(_box(x0, y0, 0, x0 + block, y0 + block, h))
    a, b = 40.0, side - 40.0
    corners = [((a, a), (b, b)), ((a, b), (b, a)), ((b, b), (a, a)), ((b, a), (a, b))]
    (s, g) = corners[int(rng.integers(4))]
    uav = ((s[0], s[1], cruise), (g[0], g[1], cruise))
    return _scenario(((0, side), (0, side), (0, 300)), boxes, [uav], n_waypoints=6, clearance=3.0)


def _forest(rng: np.random.Generator, index: int) -> Scenario:
    """A dense forest: 300-400 pillars 15-35 m wide (about a third of the ground), most to the
    ceiling, across the middle of the world."""
    side, top = 1000.0, 250.0
    n = int(rng.integers(300, 401))
    boxes = []
    for _ in range(n):
        x, y = rng.uniform(150, 850), rng.uniform(0, side)
        w = rng.uniform(15, 35)
        h = top if rng.random() < 0.8 else rng.uniform(60, 200)
        boxes.append(_box(x - w / 2, y - w / 2, 0, x + w / 2, y + w / 2, h))
    uav = _west_east(rng, side, (30, 80))
    while _hits(boxes, uav) < 4:  # the straight line meets four pillars or more
        uav = _west_east(rng, side, (30, 80))
    return _scenario(((0, side), (0, side), (0, top)), boxes, [uav], n_waypoints=6, clearance=3.0)


def _hits(boxes: Sequence[Box], uav: tuple) -> int:
    """How many boxes the straight start-goal line meets."""
    from planners.collision import segments_hit_boxes

    arr = np.array([b.as_array() for b in boxes])
    return int(segments_hit_boxes(np.array([uav[0]], float), np.array([uav[1]], float), arr).sum())


def _maze_cells(rng: np.random.Generator, n: int, extra: int) -> set[tuple[tuple[int, int], tuple[int, int]]]:
    """Open passages of an ``n`` x ``n`` maze (randomized depth-first search) plus ``extra`` loops."""
    seen, stack, open_ = {(0, 0)}, [(0, 0)], set()
    while stack:
        c = stack[-1]
        nbrs = [(c[0] + dx, c[1] + dy) for dx, dy in ((1, 0), (-1, 0), (0, 1), (0, -1))]
        nbrs = [d for d in nbrs if 0 <= d[0] < n and 0 <= d[1] < n and d not in seen]
        if not nbrs:
            stack.pop()
            continue
        d = nbrs[int(rng.integers(len(nbrs)))]
        open_.add(tuple(sorted((c, d))))
        seen.add(d)
        stack.append(d)
    walls = [((i, j), (i + 1, j)) for i in range(n - 1) for j in range(n)] + [((i, j), (i, j + 1)) for i in range(n) for j in range(n - 1)]
    closed = [w for w in walls if w not in open_]
    for k in rng.permutation(len(closed))[:extra]:
        open_.add(closed[int(k)])
    return open_


def _maze_distance(open_: set, n: int) -> int:
    """Cells on the shortest way through the maze from cell (0, 0) to (n - 1, n - 1) (BFS), minus one."""
    dist, frontier = {(0, 0): 0}, [(0, 0)]
    while frontier:
        nxt = []
        for c in frontier:
            for d in ((c[0] + 1, c[1]), (c[0] - 1, c[1]), (c[0], c[1] + 1), (c[0], c[1] - 1)):
                if d not in dist and tuple(sorted((c, d))) in open_:
                    dist[d] = dist[c] + 1
                    nxt.append(d)
        frontier = nxt
    return dist.get((n - 1, n - 1), -1)


def _maze(rng: np.random.Generator, index: int) -> Scenario:
    """A maze of corridors under a low ceiling: many turns (the way through the cells at least 1.5 times
    the Manhattan distance), one or two loops (more than one route)."""
    n = int(rng.integers(5, 8))
    cell, t, top = rng.uniform(80, 130), 10.0, 120.0
    side = n * cell
    open_ = _maze_cells(rng, n, extra=int(rng.integers(1, 3)))
    while _maze_distance(open_, n) < 3 * (n - 1):  # a winding solution: 50 % longer than Manhattan
        open_ = _maze_cells(rng, n, extra=int(rng.integers(1, 3)))
    boxes = []
    for i in range(n):
        for j in range(n):
            if i + 1 < n and ((i, j), (i + 1, j)) not in open_:
                x = (i + 1) * cell
                boxes.append(_box(x - t / 2, j * cell - t / 2, 0, x + t / 2, (j + 1) * cell + t / 2, top))
            if j + 1 < n and ((i, j), (i, j + 1)) not in open_:
                y = (j + 1) * cell
                boxes.append(_box(i * cell - t / 2, y - t / 2, 0, (i + 1) * cell + t / 2, y + t / 2, top))
    z = rng.uniform(30, 80)
    uav = ((cell / 2, cell / 2, z), (side - cell / 2, side - cell / 2, z))
    bounds = ((0, side), (0, side), (0, top))
    return _scenario(bounds, boxes, [uav], n_waypoints=min(4 * n, 20), clearance=3.0)


def _bridges(rng: np.random.Generator, index: int) -> Scenario:
    """Bridge decks across the world and overhangs from the ceiling: under, over or around."""
    side, top = 1000.0, 300.0
    cruise = rng.uniform(50, 90)
    boxes = []
    for x in np.sort(rng.uniform(250, 750, size=int(rng.integers(1, 4)))):
        z0 = cruise - rng.uniform(5, 25)
        z1 = z0 + rng.uniform(25, 60)
        d = rng.uniform(15, 40)
        boxes.append(_box(x - d / 2, 0, z0, x + d / 2, side, z1))
    for _ in range(int(rng.integers(3, 7))):
        x, y = rng.uniform(200, 800), rng.uniform(150, 850)
        w, l = rng.uniform(100, 250, size=2)
        z0 = rng.uniform(cruise - 30, cruise - 5)
        boxes.append(_box(x - w / 2, y - l / 2, z0, x + w / 2, y + l / 2, top))
    s, g = _west_east(rng, side, (cruise - 2, cruise + 2))
    return _scenario(((0, side), (0, side), (0, top)), boxes, [(s, g)], n_waypoints=6, clearance=3.0)


def _decoy(rng: np.random.Generator, index: int) -> Scenario:
    """A world mirror-symmetric about the start-goal line, one box shifted a few metres off it:
    the routes left and right of the boxes on the line cost within a few metres of each other."""
    side, top, mid = 1000.0, 250.0, 500.0
    z = rng.uniform(40, 80)
    boxes = []
    k = int(rng.integers(2, 4))
    xs = np.linspace(250, 750, k) + rng.uniform(-40, 40, size=k)
    shifted = int(rng.integers(k))
    for i, x in enumerate(xs):
        w, half = rng.uniform(60, 120), _r(rng.uniform(60, 130))
        dy = _r(rng.uniform(2.0, 6.0) * rng.choice([-1.0, 1.0])) if i == shifted else 0.0
        boxes.append(_box(x - w / 2, mid - half + dy, 0, x + w / 2, mid + half + dy, top))
    for _ in range(int(rng.integers(1, 4))):  # mirror pairs beside the line
        x, off = rng.uniform(200, 800), rng.uniform(200, 380)
        w, l, h = rng.uniform(40, 100), rng.uniform(40, 100), rng.uniform(100, top)
        b = _box(x - w / 2, mid + off - l / 2, 0, x + w / 2, mid + off + l / 2, h)
        boxes += [b, Box(b.xmin, 2 * mid - b.ymax, b.zmin, b.xmax, 2 * mid - b.ymin, b.zmax)]
    uav = ((40, mid, z), (side - 40, mid, z))
    return _scenario(((0, side), (0, side), (0, top)), boxes, [uav], n_waypoints=6, clearance=3.0)


#: Box counts of the ``large`` family's default instances.
LARGE_SIZES = (1000, 2000, 5000, 10000)


def _large(rng: np.random.Generator, index: int) -> Scenario:
    """Paper-like boxes at the paper's density (20 per km^2): n boxes in a square of side
    1000 * sqrt(n / 20) m, n = LARGE_SIZES[index % 4] (x2 per further round)."""
    n = LARGE_SIZES[index % len(LARGE_SIZES)] * 2 ** (index // len(LARGE_SIZES))
    side = 1000.0 * float(np.sqrt(n / 20.0))
    s, g = _west_east(rng, side, (40, 100))
    keep = [np.array(s), np.array(g)]
    x = rng.uniform(0.0, side, size=(2 * n, 2))
    w = rng.uniform(50, 150, size=(2 * n, 2))
    h = rng.uniform(80, 500, size=2 * n)
    boxes = []
    for (cx, cy), (bw, bl), bh in zip(x, w, h):
        b = _box(cx - bw / 2, cy - bl / 2, 0, cx + bw / 2, cy + bl / 2, bh)
        if all(not b.inflated(30.0).contains(p) for p in keep):
            boxes.append(b)
        if len(boxes) == n:
            break
    return _scenario(((0, _r(side)), (0, _r(side)), (0, 600)), boxes, [(s, g)], n_waypoints=5, clearance=0.0)


#: Every family by name, with its default instance count.
FAMILIES: dict[str, Family] = {
    f.name: f
    for f in (
        Family("walls", "one to three walls to the ceiling, each with one to three gaps 50-90 m wide, none within 60 m of the line", 4, _walls),
        Family("city", "street-canyon grids, low blocks and towers; instance 0 is the shipped city.toml", 4, _city, 5.0),
        Family("forest", "300-400 pillars 15-35 m wide over 700 m x 1000 m, 80 % to the ceiling, 4 or more on the line", 4, _forest, 5.0),
        Family("maze", "5x5 to 7x7 mazes of 80-130 m cells under a 120 m ceiling, 1-2 loops, way >= 1.5 x Manhattan", 4, _maze),
        Family("bridges", "bridge decks across the world and overhangs from the ceiling at cruise height", 4, _bridges, 5.0),
        Family("decoy", "mirror-symmetric worlds, one box 2-6 m off the line: left and right within 2 %", 4, _decoy),
        Family("large", "1 000 to 10 000 paper-like boxes at 20 per km^2", 4, _large, (50.0, 50.0, 50.0)),
    )
}


def family_names() -> tuple[str, ...]:
    """The family names, in :data:`FAMILIES` order."""
    return tuple(FAMILIES)


def parse_instance_name(name: str) -> tuple[str, int] | None:
    """``"walls-i2"`` -> ``("walls", 2)``; None if ``name`` is not a family instance name."""
    m = _INSTANCE.match(name)
    if m is None or m["family"] not in FAMILIES:
        return None
    return m["family"], int(m["index"])


def instance(family: str, index: int) -> Scenario:
    """Instance ``index`` of ``family`` (see :meth:`Family.instance`).

    Raises
    ------
    ScenarioError
        If the family is unknown or the index invalid.
    """
    if family not in FAMILIES:
        raise ScenarioError(f"{family}: no such problem family (families: {', '.join(FAMILIES)})")
    return FAMILIES[family].instance(index)


def instances(family: str, n: int | None = None) -> list[Scenario]:
    """The first ``n`` instances of ``family`` (default: its :attr:`Family.n_instances`)."""
    if family not in FAMILIES:
        raise ScenarioError(f"{family}: no such problem family (families: {', '.join(FAMILIES)})")
    count = FAMILIES[family].n_instances if n is None else int(n)
    return [instance(family, i) for i in range(count)]
