"""A uniform grid of 2D rectangles: the clearance tests of the planar route in large worlds.

:func:`planners.waypoints.planar_polyline` finds the ground route around the obstacles
on a visibility graph. With many obstacles (forests, cities of thousands of blocks) the
graph is restricted to corners near each other, and its edges are tested here: each
rectangle is listed in every grid cell its footprint overlaps, and a segment is tested
(compiled, stopping at the first hit) only against the rectangles of the cells its
bounding box overlaps. The test is the one of :func:`planners.waypoints._hits_open`:
a proper overlap with the open rectangle, touching an edge is clear.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from .base import register_warm_up

__all__ = ["RectGrid"]


@numba.njit(cache=True)
def _hits(ax, ay, dx, dy, r):  # pragma: no cover - compiled
    """Whether the segment ``(ax, ay) + t (dx, dy)``, t in [0, 1], properly overlaps the
    open rectangle ``r = (xmin, ymin, xmax, ymax)``."""
    t0 = 0.0
    t1 = 1.0
    for a, d, lo_e, hi_e in ((ax, dx, r[0], r[2]), (ay, dy, r[1], r[3])):
        lo = lo_e - a
        hi = hi_e - a
        if d == 0.0:
            if lo >= 0.0 or hi <= 0.0:
                return False
            continue
        ta = lo / d
        tb = hi / d
        t0 = max(t0, min(ta, tb))
        t1 = min(t1, max(ta, tb))
    return t0 < t1


@numba.njit(cache=True)
def _cell_range(v0, v1, origin, cell, n):  # pragma: no cover - compiled
    i0 = int(math.floor((v0 - origin) / cell))
    i1 = int(math.floor((v1 - origin) / cell))
    return max(i0, 0), min(i1, n - 1)


@numba.njit(cache=True)
def _clear(a, b, rects, origin, cell, shape, start, items, stamp):  # pragma: no cover - compiled
    n = a.shape[0]
    out = np.ones(n, dtype=np.bool_)
    for s in range(n):
        ax, ay = a[s, 0], a[s, 1]
        dx, dy = b[s, 0] - ax, b[s, 1] - ay
        i0, i1 = _cell_range(min(ax, b[s, 0]), max(ax, b[s, 0]), origin[0], cell, shape[0])
        j0, j1 = _cell_range(min(ay, b[s, 1]), max(ay, b[s, 1]), origin[1], cell, shape[1])
        hit = False
        for i in range(i0, i1 + 1):
            for j in range(j0, j1 + 1):
                c = i * shape[1] + j
                for q in range(start[c], start[c + 1]):
                    k = items[q]
                    if stamp[k] == s + 1:
                        continue
                    stamp[k] = s + 1
                    if _hits(ax, ay, dx, dy, rects[k]):
                        hit = True
                        break
                if hit:
                    break
            if hit:
                break
        out[s] = not hit
    return out


@numba.njit(cache=True)
def _inside(pts, rects, origin, cell, shape, start, items):  # pragma: no cover - compiled
    out = np.zeros(pts.shape[0], dtype=np.bool_)
    for s in range(pts.shape[0]):
        x, y = pts[s, 0], pts[s, 1]
        i = int(math.floor((x - origin[0]) / cell))
        j = int(math.floor((y - origin[1]) / cell))
        if i < 0 or j < 0 or i >= shape[0] or j >= shape[1]:
            continue
        c = i * shape[1] + j
        for q in range(start[c], start[c + 1]):
            r = rects[items[q]]
            if r[0] < x < r[2] and r[1] < y < r[3]:
                out[s] = True
                break
    return out


class RectGrid:
    """Rectangles ``(xmin, ymin, xmax, ymax)`` listed in the cells of a uniform grid.

    Parameters
    ----------
    rects : ndarray, shape (M, 4), M >= 1
    cell : float, optional
        Cell side in metres (default: twice the median rectangle side, so a rectangle
        spans few cells).
    """

    def __init__(self, rects: np.ndarray, cell: float | None = None) -> None:
        self.rects = np.ascontiguousarray(rects, dtype=np.float64)
        sides = np.concatenate([self.rects[:, 2] - self.rects[:, 0], self.rects[:, 3] - self.rects[:, 1]])
        self.cell = float(cell if cell is not None else max(2.0 * float(np.median(sides)), 1e-6))
        self.origin = self.rects[:, :2].min(axis=0)
        top = self.rects[:, 2:].max(axis=0)
        self.shape = np.maximum(np.ceil((top - self.origin) / self.cell).astype(np.int64), 1)
        lo = np.clip(np.floor((self.rects[:, :2] - self.origin) / self.cell).astype(np.int64), 0, self.shape - 1)
        hi = np.clip(np.floor((self.rects[:, 2:] - self.origin) / self.cell).astype(np.int64), 0, self.shape - 1)
        span = hi - lo + 1
        counts = span[:, 0] * span[:, 1]
        owner = np.repeat(np.arange(len(self.rects)), counts)
        offs = np.arange(int(counts.sum())) - np.repeat(np.cumsum(counts) - counts, counts)
        ci = lo[owner, 0] + offs // span[owner, 1]
        cj = lo[owner, 1] + offs % span[owner, 1]
        cid = ci * self.shape[1] + cj
        order = np.argsort(cid, kind="stable")
        self.items = owner[order].astype(np.int64)
        self.start = np.searchsorted(cid[order], np.arange(int(self.shape.prod()) + 1)).astype(np.int64)

    def clear(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Whether each segment ``a[i] -> b[i]`` (shape (N, 2)) misses every open rectangle."""
        a = np.ascontiguousarray(a, dtype=np.float64)
        b = np.ascontiguousarray(b, dtype=np.float64)
        stamp = np.zeros(len(self.rects), dtype=np.int64)
        return _clear(a, b, self.rects, self.origin, self.cell, self.shape, self.start, self.items, stamp)

    def inside(self, pts: np.ndarray) -> np.ndarray:
        """Whether each point (shape (N, 2)) lies strictly inside a rectangle."""
        pts = np.ascontiguousarray(pts, dtype=np.float64)
        return _inside(pts, self.rects, self.origin, self.cell, self.shape, self.start, self.items)


def _warm() -> None:
    g = RectGrid(np.array([[0.0, 0.0, 1.0, 1.0], [2.0, 2.0, 3.0, 4.0]]))
    g.clear(np.zeros((1, 2)), np.ones((1, 2)) * 5.0)
    g.inside(np.full((1, 2), 0.5))


register_warm_up("route_grid", _warm)
