"""Planner-chosen waypoint counts: the planar route around the obstacles and the count it needs.

``Problem(..., n_waypoints=None)`` lets the planner choose how many free waypoints to
use. :class:`planners.base.PlannerBase` asks :func:`choose_waypoints` once per solve,
before its clock starts the search, and runs the planner's search on the problem with
that count (the result's path has ``count + 2`` rows; ``extras["n_waypoints"]``
records the count).

The count comes from :func:`planar_polyline`, the shortest way around the obstacles in
the horizontal plane (a visibility graph over the corners of the inflated footprints
that reach the flight altitude, Dijkstra): one free waypoint per corner of that route,
at least :data:`AUTO_MIN_WAYPOINTS` (the paper's count, which also leaves room to go
over an obstacle instead of around it) and at most ``maximum``
(:data:`AUTO_MAX_WAYPOINTS` by default, never more than
:data:`planners.problem.MAX_WAYPOINTS`). With a turn radius ``R`` (the flyable model,
:mod:`planners.flyable`) neighbouring corners whose fillets lack room,
``R tan(a_i / 2) + R tan(a_(i+1) / 2) > L_i``, are merged first
(:func:`merge_for_turns`), so the count never asks for corners the UAV cannot fly.
When no planar route exists (an obstacle spanning the world) the count is the minimum:
the way is over, and :func:`planners.nlp.lifted_line` needs two waypoints.

:func:`route_path` turns a planar route into a 3D path with a given number of free
waypoints (the NLP's default start :func:`planners.nlp.planar_route` is this route
with the problem's count); the chosen route seeds the search.
"""

from __future__ import annotations

import contextlib
import contextvars
import dataclasses
import hashlib
import math
import time
from collections import OrderedDict
from dataclasses import dataclass
from typing import Iterator

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from .base import resample_path
from .problem import MAX_WAYPOINTS, Problem
from .route_grid import RectGrid

__all__ = [
    "AUTO_MIN_WAYPOINTS",
    "AUTO_MAX_WAYPOINTS",
    "WaypointChoice",
    "planar_polyline",
    "route_deadline",
    "route_path",
    "merge_for_turns",
    "choose_waypoints",
]

#: The fewest free waypoints a planner-chosen count uses (the paper's 5).
AUTO_MIN_WAYPOINTS = 5
#: Metres the planar route keeps from the inflated footprints (more with a turn radius).
ROUTE_CLEARANCE = 1.0
#: The most free waypoints a planner-chosen count uses by default (the search's
#: dimension is three times the count; a planar route rarely has more corners).
AUTO_MAX_WAYPOINTS = 64


def _hits_open(a: np.ndarray, d: np.ndarray, rects: np.ndarray) -> np.ndarray:
    """Whether the 2D segments ``a -> a + d`` properly overlap the open rectangles
    ``(xmin, ymin, xmax, ymax)``, elementwise over broadcast shapes (touching an edge
    is clear)."""
    shape = np.broadcast_shapes(a.shape[:-1], rects.shape[:-1])
    t0 = np.zeros(shape)
    t1 = np.ones(shape)
    inside_all = np.ones(shape, dtype=bool)
    for ax in range(2):
        lo = rects[..., ax] - a[..., ax]
        hi = rects[..., ax + 2] - a[..., ax]
        dd = d[..., ax]
        with np.errstate(divide="ignore", invalid="ignore"):
            ta = np.where(dd != 0, lo / dd, np.where(lo < 0, -np.inf, np.inf))
            tb = np.where(dd != 0, hi / dd, np.where(hi > 0, np.inf, -np.inf))
        inside_all &= ~((dd == 0) & ((lo >= 0) | (hi <= 0)))
        t0 = np.maximum(t0, np.minimum(ta, tb))
        t1 = np.minimum(t1, np.maximum(ta, tb))
    return inside_all & (t0 < t1)


def _segments_clear_2d(a: np.ndarray, b: np.ndarray, rects: np.ndarray) -> np.ndarray:
    """Whether each 2D segment ``a[i] -> b[i]`` misses every open rectangle (closed
    rectangles shrunk by nothing: touching an edge counts as clear). Shape (N,)."""
    return ~_hits_open(a[:, None, :], (b - a)[:, None, :], rects[None, :, :]).any(axis=1)


def _route_rects(problem: Problem, clearance: float) -> np.ndarray:
    """The footprints (xmin, ymin, xmax, ymax) a planar route goes around, shape (M, 4)."""
    s, g = problem.start, problem.goal
    boxes = problem.inflated_boxes
    low = min(s[2], g[2])
    rects = boxes[boxes[:, 5] >= low][:, [0, 1, 3, 4]].astype(float)
    return rects + np.array([-clearance, -clearance, clearance, clearance])


#: The wall-clock instant (``time.perf_counter()``) by which a planar route in a world of
#: many boxes must be found, else it is given up (None); set by :func:`route_deadline`.
_DEADLINE: contextvars.ContextVar[float] = contextvars.ContextVar("route_deadline", default=math.inf)
#: Routes already found in this process (a sweep solves the same problem many times).
_ROUTES: OrderedDict[bytes, np.ndarray | None] = OrderedDict()
_ROUTES_MAX = 64


@contextlib.contextmanager
def route_deadline(seconds: float) -> Iterator[None]:
    """Inside the block, a planar route through many boxes (the only one that can take
    long) not found within ``seconds`` of wall time is given up: :func:`planar_polyline`
    returns None, as if there were none. :meth:`planners.base.PlannerBase.solve` sets it
    to the budget's time (none under an evaluation budget, so those runs stay
    reproducible)."""
    token = _DEADLINE.set(min(_DEADLINE.get(), time.perf_counter() + float(seconds)))
    try:
        yield
    finally:
        _DEADLINE.reset(token)


def planar_polyline(problem: Problem, clearance: float = 1.0, max_boxes: int = 40) -> np.ndarray | None:
    """The shortest ground route from start to goal around the obstacles, shape (V, 2).

    The (inflated) boxes reaching above the lower of the start and goal altitudes are
    taken as 2D rectangles grown by ``clearance``; the route is the shortest path
    through their corners on the visibility graph (Dijkstra). With more than
    ``max_boxes`` such boxes the full graph (quadratic in the corners) is too large:
    the route is then found on the graph of corners near each other, every edge
    checked against the rectangles it can meet (:class:`planners.route_grid.RectGrid`),
    and pulled taut; it avoids every rectangle but may be a little longer than the
    shortest. That search gives up at the :func:`route_deadline`; the routes found are
    kept for the process (keyed by the rectangles, start, goal and bounds).

    Returns
    -------
    ndarray, shape (V, 2), or None
        Start, the route's corners, goal (horizontal coordinates); None when no planar
        route exists (or none was found by the deadline).
    """
    rects = _route_rects(problem, clearance)
    if rects.shape[0] <= max_boxes:
        return _visibility_route(problem, rects)
    key = hashlib.blake2b(b"".join(np.ascontiguousarray(a, dtype=np.float64).tobytes() for a in (
        rects, problem.start[:2], problem.goal[:2], problem.world.lower[:2], problem.world.upper[:2])), digest_size=20).digest()
    if key in _ROUTES:
        _ROUTES.move_to_end(key)
        route = _ROUTES[key]
        return None if route is None else route.copy()
    route, complete = _local_route(problem, rects, _DEADLINE.get())
    if complete:
        _ROUTES[key] = route
        if len(_ROUTES) > _ROUTES_MAX:
            _ROUTES.popitem(last=False)
    return None if route is None else route.copy()


def _corner_nodes(problem: Problem, rects: np.ndarray, inside_of) -> np.ndarray:
    """Start, goal and the rectangles' corners inside the bounds and outside every other
    rectangle (``inside_of(points)``: whether each lies strictly inside one), shape (V, 2)."""
    lo_w, hi_w = problem.world.lower[:2], problem.world.upper[:2]
    corners = np.concatenate(
        [rects[:, [0, 1]], rects[:, [2, 1]], rects[:, [2, 3]], rects[:, [0, 3]]], axis=0
    ).reshape(-1, 2)
    ok = np.all((corners >= lo_w) & (corners <= hi_w), axis=1)
    if rects.shape[0]:
        ok &= ~inside_of(corners)
    return np.concatenate([problem.start[None, :2], problem.goal[None, :2], corners[ok]], axis=0)


def _shortest(nodes: np.ndarray, ii: np.ndarray, jj: np.ndarray) -> np.ndarray | None:
    """Dijkstra from node 0 to node 1 over the undirected edges ``ii - jj``: the route's
    nodes, shape (V', 2), or None when node 1 is not reachable."""
    m = nodes.shape[0]
    w = np.linalg.norm(nodes[jj] - nodes[ii], axis=1)
    graph = csr_matrix((np.concatenate([w, w]), (np.concatenate([ii, jj]), np.concatenate([jj, ii]))), shape=(m, m))
    dist, pred = dijkstra(graph, directed=False, indices=0, return_predecessors=True)
    if not np.isfinite(dist[1]):
        return None
    order = [1]
    while order[-1] != 0:
        order.append(int(pred[order[-1]]))
    return nodes[order[::-1]]


def _visibility_route(problem: Problem, rects: np.ndarray) -> np.ndarray | None:
    """The exact shortest planar route: the full visibility graph (quadratic in the corners)."""
    def inside_of(c: np.ndarray) -> np.ndarray:
        return np.any((c[:, None, 0] > rects[None, :, 0]) & (c[:, None, 0] < rects[None, :, 2])
                      & (c[:, None, 1] > rects[None, :, 1]) & (c[:, None, 1] < rects[None, :, 3]), axis=1)

    nodes = _corner_nodes(problem, rects, inside_of)
    ii, jj = np.triu_indices(nodes.shape[0], 1)
    if rects.shape[0]:
        clear = _segments_clear_2d(nodes[ii], nodes[jj], rects)
        ii, jj = ii[clear], jj[clear]
    return _shortest(nodes, ii, jj)


#: ``_local_route``: corners kept inside the ellipse with foci start and goal whose
#: distance sum is at most this many times theirs, widened in turn (inf: every corner).
ELLIPSES = (1.25, 1.6, math.inf)


def _local_route(problem: Problem, rects: np.ndarray, deadline: float = math.inf) -> tuple[np.ndarray | None, bool]:
    """A planar route through many rectangles: the visibility graph of the corners inside
    an ellipse around start and goal (:data:`ELLIPSES`), restricted to corners within
    ``radius`` of each other (every edge checked against every rectangle by
    :class:`planners.route_grid.RectGrid`); the radius doubled, then the ellipse
    widened, until the goal is reached; then pulled taut. Clear of every rectangle;
    not always the shortest. Also whether the search ended before ``deadline``
    (``time.perf_counter()``; past it, ``(None, False)``)."""
    from scipy.spatial import cKDTree

    index = RectGrid(rects)
    nodes = _corner_nodes(problem, rects, index.inside)
    size = problem.world.upper[:2] - problem.world.lower[:2]
    span = float(np.hypot(size[0], size[1]))
    reach = 0.5 * float(np.max(np.hypot(rects[:, 2] - rects[:, 0], rects[:, 3] - rects[:, 1])))
    r0 = max(2.0 * math.sqrt(float(size[0] * size[1]) / rects.shape[0]), 4.0 * reach)
    foci = np.linalg.norm(nodes - nodes[0], axis=1) + np.linalg.norm(nodes - nodes[1], axis=1)
    for ell in ELLIPSES:
        sub = nodes[foci <= ell * max(foci[0], 1e-9)]  # start and goal always
        tree = cKDTree(sub)
        radius = r0
        while True:
            if time.perf_counter() > deadline:
                return None, False
            pairs = tree.query_pairs(min(radius, span), output_type="ndarray")
            clear = index.clear(sub[pairs[:, 0]], sub[pairs[:, 1]])
            route = _shortest(sub, pairs[clear, 0], pairs[clear, 1])
            if route is not None:
                return _pull_taut(route, index), True
            if radius >= span or (math.isfinite(ell) and radius >= 2.0 * r0):
                break
            radius *= 2.0
    return None, True


def _pull_taut(route: np.ndarray, index: RectGrid) -> np.ndarray:
    """``route`` without the corners that the previous kept point can see past (greedily,
    the farthest visible point of the route next)."""
    out = [route[0]]
    i, last = 0, route.shape[0] - 1
    while i < last:
        ahead = np.arange(last, i, -1)
        ok = index.clear(np.repeat(route[i][None], ahead.size, axis=0), route[ahead])
        i = int(ahead[np.argmax(ok)])  # ahead ends with i + 1, a graph edge: always clear
        out.append(route[i])
    return np.array(out)


def route_path(problem: Problem, poly: np.ndarray, n: int) -> np.ndarray:
    """A planar route as a 3D path with ``n`` free waypoints, shape (n + 2, 3).

    Its corners, the longest legs split when there are fewer corners than waypoints,
    or an arc-length resampling when there are more (which may cut a corner); the
    altitude goes linearly from start to goal along the route; clipped to the bounds.
    """
    s, g = problem.start, problem.goal
    leg = np.linalg.norm(np.diff(poly, axis=0), axis=1)
    arc = np.concatenate([[0.0], np.cumsum(leg)]) / max(float(leg.sum()), 1e-12)
    pts = list(zip(poly.tolist(), arc.tolist()))
    while len(pts) - 2 < n:  # split the longest leg
        k = int(np.argmax([np.hypot(pts[i + 1][0][0] - pts[i][0][0], pts[i + 1][0][1] - pts[i][0][1]) for i in range(len(pts) - 1)]))
        (a, ta), (b, tb) = pts[k], pts[k + 1]
        pts.insert(k + 1, ([(a[0] + b[0]) / 2, (a[1] + b[1]) / 2], (ta + tb) / 2))
    if len(pts) - 2 > n:
        flat = np.array([[x, y, t] for (x, y), t in pts])
        flat = resample_path(flat, n)
        pts = [([x, y], t) for x, y, t in flat]
    out = np.array([[x, y, s[2] + t * (g[2] - s[2])] for (x, y), t in pts])
    out[0], out[-1] = s, g
    return np.clip(out, problem.world.lower, problem.world.upper)


def _tangents(poly: np.ndarray, radius: float) -> tuple[np.ndarray, np.ndarray]:
    """Fillet tangent lengths ``R tan(a_i / 2)`` at every point (0 at the ends) and leg lengths."""
    d = np.diff(poly, axis=0)
    leg = np.hypot(d[:, 0], d[:, 1])
    u = d / np.maximum(leg, 1e-12)[:, None]
    cos_a = np.clip(np.sum(u[:-1] * u[1:], axis=1), -1.0, 1.0)
    half = 0.5 * np.arccos(cos_a)
    t = np.zeros(poly.shape[0])
    t[1:-1] = radius * np.tan(np.minimum(half, 0.5 * math.pi - 1e-9))
    return t, leg


def merge_for_turns(poly: np.ndarray, radius: float) -> np.ndarray:
    """Merge neighbouring corners of a planar route until every fillet of radius ``radius`` has room.

    While some leg ``i`` has ``t_i + t_(i+1) > L_i`` (``t = R tan(a / 2)``, 0 at start
    and goal), the leg with the largest shortfall is removed: its two interior end
    points become one at their midpoint, or, on the first or last leg, its interior end
    point is dropped. Each step removes a point, so the loop ends.

    Parameters
    ----------
    poly : ndarray, shape (V, 2)
        Start, corners, goal.
    radius : float
        Turn radius, metres.

    Returns
    -------
    ndarray, shape (V', 2), V' <= V
    """
    p = np.array(poly, dtype=float)
    while p.shape[0] > 2:
        t, leg = _tangents(p, radius)
        short = t[:-1] + t[1:] - leg
        i = int(np.argmax(short))
        if short[i] <= 0.0:
            break
        if i == 0:
            p = np.delete(p, 1, axis=0)
        elif i == p.shape[0] - 2:
            p = np.delete(p, i, axis=0)
        else:
            p[i] = 0.5 * (p[i] + p[i + 1])
            p = np.delete(p, i + 1, axis=0)
    return p


@dataclass(frozen=True, eq=False)
class WaypointChoice:
    """The count a planner chose for ``n_waypoints=None`` and the route behind it.

    Attributes
    ----------
    n_waypoints : int
        Free waypoints to use.
    corners : int
        Corners of the planar route (after merging for the turn radius); -1 when no
        planar route exists.
    route : ndarray, shape (n_waypoints + 2, 3), or None
        The planar route with ``n_waypoints`` free waypoints (the search's seed);
        None when no planar route exists.
    """

    n_waypoints: int
    corners: int
    route: np.ndarray | None

    def problem(self, problem: Problem) -> Problem:
        """``problem`` with this count."""
        return dataclasses.replace(problem, n_waypoints=self.n_waypoints)


def choose_waypoints(
    problem: Problem, *, minimum: int = AUTO_MIN_WAYPOINTS, maximum: int = AUTO_MAX_WAYPOINTS
) -> WaypointChoice:
    """The number of free waypoints for ``problem``: one per corner of its planar route.

    See the module notes. Deterministic (no randomness, no evaluations of the model).

    Parameters
    ----------
    problem : Problem
        Its ``n_waypoints`` is ignored (typically None).
    minimum, maximum : int
        Bounds of the count, ``1 <= minimum <= maximum <= MAX_WAYPOINTS``.

    Returns
    -------
    WaypointChoice

    Raises
    ------
    ValueError
        On bounds outside that range.
    """
    for name, v in (("minimum", minimum), ("maximum", maximum)):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)):
            raise ValueError(f"choose_waypoints: {name} must be an integer, got {v!r}")
    if not 1 <= minimum <= maximum <= MAX_WAYPOINTS:
        raise ValueError(f"choose_waypoints: need 1 <= minimum <= maximum <= {MAX_WAYPOINTS}, got {minimum}, {maximum}")
    poly = None
    if problem.turn_radius is not None:
        # a fillet of radius R cuts its corner by up to R (1 / cos(a / 2) - 1): keep the
        # corners that far out (right turns or less) where the passages leave room
        poly = planar_polyline(problem, ROUTE_CLEARANCE + problem.turn_radius * (math.sqrt(2.0) - 1.0))
    if poly is None:
        poly = planar_polyline(problem, ROUTE_CLEARANCE)
    if poly is None:
        return WaypointChoice(int(minimum), -1, None)
    if problem.turn_radius is not None:
        poly = merge_for_turns(poly, problem.turn_radius)
    corners = poly.shape[0] - 2
    n = int(min(max(corners, minimum), maximum))
    return WaypointChoice(n, corners, route_path(problem, poly, n))
