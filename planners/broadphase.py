"""Broad phase of the collision kernels: a uniform x-y grid over a problem's boxes.

Why
---
The brute-force kernels test every segment against every box (sorted by ``xmin``, so a
scan stops at the first box beyond the segment), which is linear in the box count. At
constant obstacle density a path meets only the boxes near it, so in large worlds the
kernels ask this grid for the *candidates* near a segment (polyline and time-aware
kernels) or near a station interval's coarse box (flyable kernel) and run the unchanged
narrow phase on those only.

The grid
--------
Cells are squares over the x-y extent of the boxes (z is left to the narrow phase) of side
:data:`CELL_OVER_BOX` (2) times the mean box footprint side, at least half the mean
spacing of the boxes (``sqrt(area / M) / 2``), with at most ``4 M + 16`` cells: at the
paper's density (boxes of 50-150 m) about 200 m, about two boxes per cell. Each box is
registered, in index order, in every cell its footprint (grown by the margin below)
meets, in one CSR array (cells column-major, so the rows ``ja..jb`` of one column are one
contiguous range), with a copy of its extent beside its index. A box that cannot be
bounded (a timed box moving forever, a non-finite extent) is returned by every query.
Built once per problem (:class:`planners.problem.Problem` keeps them), and only where it
pays (:data:`GRID_MIN_BOXES`, :data:`GRID_MIN_CELLS`, :data:`GRID_MIN_TIMED_BOXES`);
otherwise :data:`NO_GRID` and the kernels' brute-force scans.

Queries
-------
:func:`query_box` returns the boxes that meet a closed query box (the extents compared
exactly, so a kernel may take the comparison as its own bounding-box test);
:func:`query_segment` those within ``pad`` of an x-y segment that meet a query box: a
segment over three or more cell columns is looked up column by column (the rows its
piece in the column spans) and each box is also tested against the strip along the
segment's line, so a long diagonal segment visits the cells along it and returns the
boxes it passes, not those of its whole bounding rectangle. Each box is returned once per
query: a stamp array holds, per box, the tag of the last query that returned it (no
sort); a query returns positions in the CSR array, whose extents the kernels then read.

Exactness
---------
A cell index is ``floor((v - origin) / cell)`` computed as one rounded subtraction and
one rounded multiplication, a monotone function of ``v``, so a box whose footprint meets
the query rectangle shares a cell with it. Every query and every registration is grown
by a margin of ``1e-9`` times the magnitude of the coordinates involved (plus the grid's
own), at least six orders of magnitude above the rounding of the column cuts (a few ulp)
and of the narrow phases' tolerance (:data:`planners.collision.T_EPS`, a few ulp of a
segment): every box a narrow phase could report is a candidate. The kernels then test
the candidates with the same arithmetic as the brute-force loop and add the non-zero
contributions in box index order (:func:`sorted_sum`), so costs and violations are
bit-identical to the brute-force kernels (``tests/planners/test_broadphase.py``).
Non-finite query coordinates make a query return every box. The flyable kernel's pieces
of a station interval lie in the hull of its two waypoints and their fillet middles, so
within ``max |middle - waypoint|`` of the segment between the waypoints, which is the
``pad`` it queries with (the first interval with a start turn queries its coarse box).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

__all__ = [
    "GRID_MIN_BOXES",
    "GRID_MIN_CELLS",
    "GRID_MIN_TIMED_BOXES",
    "GRID_MIN_TIMED_CELLS",
    "worth_building",
    "BoxGrid",
    "NO_GRID",
    "build_grid",
    "grid_for",
    "timed_extents",
    "query_box",
    "query_segment",
    "sorted_sum",
    "candidates",
    "timed_grid_for",
]

#: Box count from which the kernels use a grid (with at least :data:`GRID_MIN_CELLS`
#: cells). Measured on the polyline kernel, swarm-like batches of 6 segments: at the
#: paper's density (boxes of 50-150 m, world side 1000 sqrt(M / 20) m) the grid breaks
#: even at about 150 boxes (0.7 x the scan's rate at 100, 1.3 x at 300); 200 pillars of
#: 15-35 m in 1 km^2: 1.1 x; 200 boxes of 50-150 m in 1 km^2 (4 x 4 cells): 0.65 x.
GRID_MIN_BOXES = 200
#: Fewest cells for a grid to pay (see :data:`GRID_MIN_BOXES`).
GRID_MIN_CELLS = 100
#: The same for timed boxes: the time-aware scan has no cheap rejection, so the grid pays
#: from 20 boxes on (4 x 4 cells: 1.8 x the scan's rate; 100 boxes: 8 x).
GRID_MIN_TIMED_BOXES = 16
GRID_MIN_TIMED_CELLS = 9

#: Relative margin of queries and registrations (see the module notes).
REL_MARGIN = 1e-9

# meta columns
_OX, _OY, _INV, _CELL, _NX, _NY, _SCALE = range(7)


@dataclass(frozen=True, eq=False)
class BoxGrid:
    """A uniform x-y grid over boxes (module notes), as the kernels receive it.

    Attributes
    ----------
    meta : ndarray, shape (7,)
        Origin x and y, 1 / cell, cell, columns, rows, coordinate scale (metres).
    start : ndarray of int64, shape (nx * ny + 1,)
        CSR offsets: the boxes of cell ``(ix, iy)`` are ``items[start[c]:start[c + 1]]``,
        ``c = ix * ny + iy``; after ``start[-1]`` the boxes every query returns.
    items : ndarray of int64
        Box indices, ascending within each cell. Queries return *positions* in ``items``
        (so that a kernel reads the box's extent from ``ibox`` where the query did).
    ibox : ndarray, shape (len(items), 6)
        The extent ``xmin, xmax, ymin, ymax, zmin, zmax`` of each item's box (copied,
        so a query compares them bit for bit as the brute-force loops do).
    n_boxes : int
        Boxes the grid indexes.
    """

    meta: np.ndarray
    start: np.ndarray
    items: np.ndarray
    ibox: np.ndarray
    n_boxes: int

    @property
    def always(self) -> np.ndarray:
        """Boxes every query returns (not registered in cells: not finite, or timed boxes
        moving forever)."""
        return self.items[int(self.start[-1]):]

    @property
    def active(self) -> bool:
        """Whether the kernels use this grid (:data:`NO_GRID` is inactive)."""
        return self.start.shape[0] > 1

    @property
    def cell(self) -> float:
        """Cell side (m); 0 for :data:`NO_GRID`."""
        return float(self.meta[_CELL])

    @property
    def shape(self) -> tuple[int, int]:
        """Columns (x) and rows (y)."""
        return int(self.meta[_NX]), int(self.meta[_NY])

    @property
    def arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``(meta, start, items, ibox)``: the tuple the compiled kernels take."""
        return (self.meta, self.start, self.items, self.ibox)


def _frozen(a: np.ndarray, dtype) -> np.ndarray:
    out = np.ascontiguousarray(a, dtype=dtype)
    out.setflags(write=False)
    return out


#: The inactive grid: the kernels run their brute-force loops.
NO_GRID = BoxGrid(
    _frozen(np.zeros(7), np.float64), _frozen(np.zeros(1), np.int64), _frozen(np.zeros(0), np.int64),
    _frozen(np.zeros((0, 6)), np.float64), 0,
)


@numba.njit(cache=True, inline="always")
def _cell_lo(v, o, inv, n):  # pragma: no cover - compiled
    """First cell index that may hold values >= v (``n`` when none; 0 for NaN)."""
    f = (v - o) * inv
    if f >= n:
        return int(n)
    if f >= 0.0:
        return int(f)
    return 0


@numba.njit(cache=True, inline="always")
def _cell_hi(v, o, inv, n):  # pragma: no cover - compiled
    """Last cell index that may hold values <= v (-1 when none; ``n - 1`` for NaN)."""
    f = (v - o) * inv
    if f >= n:
        return int(n) - 1
    if f >= 0.0:
        return int(f)
    if f < 0.0:
        return -1
    return int(n) - 1


@numba.njit(cache=True)
def _fill(meta, x0, x1, y0, y1, boxed):  # pragma: no cover - compiled
    """CSR arrays of the boxes ``boxed`` over the grid ``meta`` (extents already grown)."""
    ox = meta[_OX]
    oy = meta[_OY]
    inv = meta[_INV]
    nx = meta[_NX]
    ny = meta[_NY]
    nyi = int(ny)
    count = np.zeros(int(nx) * nyi + 1, dtype=np.int64)
    m = x0.shape[0]
    for j in range(m):
        if not boxed[j]:
            continue
        ia = _cell_lo(x0[j], ox, inv, nx)
        ib = _cell_hi(x1[j], ox, inv, nx)
        ja = _cell_lo(y0[j], oy, inv, ny)
        jb = _cell_hi(y1[j], oy, inv, ny)
        for ix in range(ia, ib + 1):
            for iy in range(ja, jb + 1):
                count[ix * nyi + iy + 1] += 1
    for c in range(1, count.shape[0]):
        count[c] += count[c - 1]
    items = np.empty(count[-1], dtype=np.int64)
    fill = count[:-1].copy()
    for j in range(m):
        if not boxed[j]:
            continue
        ia = _cell_lo(x0[j], ox, inv, nx)
        ib = _cell_hi(x1[j], ox, inv, nx)
        ja = _cell_lo(y0[j], oy, inv, ny)
        jb = _cell_hi(y1[j], oy, inv, ny)
        for ix in range(ia, ib + 1):
            for iy in range(ja, jb + 1):
                c = ix * nyi + iy
                items[fill[c]] = j
                fill[c] += 1
    return count, items


def _pad(lo: np.ndarray, hi: np.ndarray, scale: float) -> np.ndarray:
    """Registration margin of each extent [lo, hi] (module notes)."""
    return REL_MARGIN * (1.0 + np.abs(lo) + np.abs(hi) + scale)


def build_grid(extents: np.ndarray, *, always: np.ndarray | None = None) -> BoxGrid:
    """A grid over box extents (module notes for the cell size).

    Parameters
    ----------
    extents : ndarray, shape (M, 6)
        ``xmin, xmax, ymin, ymax, zmin, zmax`` of each box (rows of boxes listed in
        ``always`` or not finite are not registered: every query returns them).
    always : ndarray of bool, shape (M,), optional
        Boxes to return from every query instead of registering them.

    Returns
    -------
    BoxGrid
    """
    ext = np.ascontiguousarray(np.asarray(extents, dtype=np.float64).reshape(-1, 6))
    m = ext.shape[0]
    alw = np.zeros(m, dtype=bool) if always is None else np.asarray(always, dtype=bool).reshape(m)
    boxed = ~alw & np.all(np.isfinite(ext), axis=1)
    if not boxed.any():
        meta = np.array([0.0, 0.0, 1.0, 1.0, 1.0, 1.0, 0.0])
        alw = np.flatnonzero(~boxed)
        return BoxGrid(_frozen(meta, np.float64), _frozen(np.zeros(2), np.int64), _frozen(alw, np.int64),
                       _frozen(ext[alw], np.float64), m)
    e = ext[boxed]
    ox, x_hi = float(e[:, 0].min()), float(e[:, 1].max())
    oy, y_hi = float(e[:, 2].min()), float(e[:, 3].max())
    scale = float(np.abs(e).max())
    cell = _cell_side(e, x_hi - ox, y_hi - oy, scale)
    inv = 1.0 / cell
    nx = int(math.floor((x_hi - ox) * inv)) + 2
    ny = int(math.floor((y_hi - oy) * inv)) + 2
    meta = np.array([ox, oy, inv, cell, float(nx), float(ny), scale])
    x0, x1, y0, y1 = (np.where(boxed, ext[:, a], 0.0) for a in range(4))
    gx = _pad(x0, x1, scale)
    gy = _pad(y0, y1, scale)
    start, items = _fill(meta, x0 - gx, x1 + gx, y0 - gy, y1 + gy, boxed)
    items = np.concatenate([items, np.flatnonzero(~boxed)])
    return BoxGrid(_frozen(meta, np.float64), _frozen(start, np.int64), _frozen(items, np.int64),
                   _frozen(ext[items], np.float64), m)


#: Cell side over the mean box footprint side (``uavplan bench --scale`` worlds, polyline,
#: 1000 boxes: 0.121-0.123 of the 20-box rate at 1.75-2, 0.117 at 2.5 and 3, 0.108 at 4).
CELL_OVER_BOX = 2.0


def _cell_side(e: np.ndarray, w: float, h: float, scale: float) -> float:
    """Cell side (m) for boxes of extents ``e`` over a ``w`` x ``h`` area (module notes)."""
    nb = e.shape[0]
    side = float(np.mean(0.5 * ((e[:, 1] - e[:, 0]) + (e[:, 3] - e[:, 2]))))
    w = max(w, 1e-9 * (1.0 + scale))
    h = max(h, 1e-9 * (1.0 + scale))
    cell = max(CELL_OVER_BOX * side, 0.5 * math.sqrt(w * h / nb), 1e-6 * (1.0 + scale))
    cap = 4 * nb + 16
    if (w / cell + 2.0) * (h / cell + 2.0) > cap:
        cell = max(cell, 1.5 * math.sqrt(w * h / cap), 2.0 * w / cap, 2.0 * h / cap)
    return cell


def _worth(grid: BoxGrid, min_cells: int) -> BoxGrid:
    nx, ny = grid.shape
    return grid if nx * ny >= min_cells else NO_GRID


def grid_for(boxes: np.ndarray, *, min_boxes: int | None = None, min_cells: int | None = None) -> BoxGrid:
    """The grid the kernels should use for static boxes (M, 6): :data:`NO_GRID` below
    ``min_boxes`` boxes (default :data:`GRID_MIN_BOXES`) or ``min_cells`` cells (default
    :data:`GRID_MIN_CELLS`), where the brute-force scans are faster."""
    b = np.asarray(boxes, dtype=np.float64).reshape(-1, 6)
    if b.shape[0] < (GRID_MIN_BOXES if min_boxes is None else int(min_boxes)):
        return NO_GRID
    return _worth(build_grid(b[:, [0, 3, 1, 4, 2, 5]]), GRID_MIN_CELLS if min_cells is None else int(min_cells))


def worth_building(n_boxes: int, n_segments: int, min_boxes: int = GRID_MIN_BOXES) -> bool:
    """Whether a kernel called without a grid should build one (of at least ``min_boxes``
    boxes) for a batch of ``n_segments`` segments: building costs tens of microseconds
    plus about a microsecond per box, so not for a few paths (a problem builds its grids
    once)."""
    return n_boxes >= min_boxes and n_segments >= 64 and 8 * n_segments >= n_boxes


def timed_extents(tboxes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Extents swept by timed boxes (M, 12) over their windows, and which cannot be
    bounded (moving with an infinite window end: they go to the ``always`` list).

    Returns
    -------
    extents : ndarray, shape (M, 6)
        ``xmin, xmax, ymin, ymax, zmin, zmax`` over ``[t_on, t_off]``.
    unbounded : ndarray of bool, shape (M,)
    """
    tb = np.asarray(tboxes, dtype=np.float64).reshape(-1, 12)
    ext = np.empty((tb.shape[0], 6))
    unbounded = np.zeros(tb.shape[0], dtype=bool)
    with np.errstate(invalid="ignore", over="ignore"):
        for a, (lo, hi) in enumerate(((0, 3), (1, 4), (2, 5))):
            u = tb[:, 6 + a]
            moving = u != 0.0
            e_on = np.where(moving, tb[:, 10] - tb[:, 9], 0.0)
            e_off = np.where(moving, tb[:, 11] - tb[:, 9], 0.0)
            s_on = u * e_on
            s_off = u * e_off
            ext[:, 2 * a] = tb[:, lo] + np.minimum(s_on, s_off)
            ext[:, 2 * a + 1] = tb[:, hi] + np.maximum(s_on, s_off)
            unbounded |= moving & ~(np.isfinite(e_on) & np.isfinite(e_off))
    unbounded |= ~np.all(np.isfinite(ext), axis=1)
    return ext, unbounded


def timed_grid_for(tboxes: np.ndarray, *, min_boxes: int | None = None, min_cells: int | None = None) -> BoxGrid:
    """The grid of timed boxes (M, 12) over their swept extents (:func:`timed_extents`),
    as :func:`grid_for` (defaults :data:`GRID_MIN_TIMED_BOXES`, :data:`GRID_MIN_TIMED_CELLS`)."""
    tb = np.asarray(tboxes, dtype=np.float64).reshape(-1, 12)
    if tb.shape[0] < (GRID_MIN_TIMED_BOXES if min_boxes is None else int(min_boxes)):
        return NO_GRID
    ext, unbounded = timed_extents(tb)
    return _worth(build_grid(ext, always=unbounded), GRID_MIN_TIMED_CELLS if min_cells is None else int(min_cells))


@numba.njit(cache=True, inline="always")
def _column(start, items, ibox, c, ja, jb, fx0, fx1, fy0, fy1, fz0, fz1, n0, n1, cst, tol, stamp, tag, out, n):  # pragma: no cover - compiled
    """Append the unstamped boxes of rows ``ja..jb`` of the column starting at cell ``c``
    that meet the closed box ``f`` (compared on the stored extents) and the x-y strip
    ``|n0 x + n1 y - cst| <= tol`` (``tol = inf``: no strip)."""
    if ja > jb:
        return n
    for k in range(start[c + ja], start[c + jb + 1]):
        # branch-free (the outcomes are unpredictable): append always, count if new and
        # meeting, so ``out`` needs a slot past the last box (``query_box``)
        j = items[k]
        old = stamp[j]
        bx0 = ibox[k, 0]
        bx1 = ibox[k, 1]
        by0 = ibox[k, 2]
        by1 = ibox[k, 3]
        line = abs(n0 * (bx0 + bx1) + n1 * (by0 + by1) - 2.0 * cst) <= abs(n0) * (bx1 - bx0) + abs(n1) * (by1 - by0) + tol
        ok = (bx0 <= fx1) & (bx1 >= fx0) & (by0 <= fy1) & (by1 >= fy0) & (ibox[k, 4] <= fz1) & (
            ibox[k, 5] >= fz0) & (old != tag) & line
        stamp[j] = tag if ok else old
        out[n] = k
        n += ok
    return n


@numba.njit(cache=True, inline="always")
def _always(start, items, stamp, tag, out):  # pragma: no cover - compiled
    """The boxes every query returns (after ``start[-1]``), stamped."""
    n = 0
    for k in range(start[start.shape[0] - 1], items.shape[0]):
        stamp[items[k]] = tag
        out[n] = k
        n += 1
    return n


@numba.njit(cache=True, inline="always")
def slack(grid, a, b, c, d):  # pragma: no cover - compiled
    """The relative margin (module notes) of a query with coordinates ``a, b, c, d``."""
    return REL_MARGIN * (1.0 + abs(a) + abs(b) + abs(c) + abs(d) + grid[0][_SCALE])


@numba.njit(cache=True, inline="always")
def query_box(grid, x0, x1, y0, y1, z0, z1, stamp, tag, out):  # pragma: no cover - compiled
    """Candidates of the closed query box ``[x0, x1] x [y0, y1] x [z0, z1]`` into ``out``:
    the boxes that meet it (their extents compared exactly) and the ``always`` boxes.

    Parameters
    ----------
    grid : tuple
        :attr:`BoxGrid.arrays`.
    x0, x1, y0, y1, z0, z1 : float
        Query box (m).
    stamp : ndarray of int64, shape (M,)
        Per box the tag of the last query that returned it.
    tag : int
        This query's tag (different from every earlier one on ``stamp``).
    out : ndarray of int64, shape (M + 1,)
        Candidates; one slot more than the boxes, because the append is branch-free
        (every scanned box is written at ``out[n]``, counted only when new and meeting).

    Returns
    -------
    int
        Number of candidates written to ``out``: positions ``k`` in ``items`` (box
        ``items[k]``, extent ``ibox[k]``), each box once, in no particular order.
    """
    meta, start, items, ibox = grid
    n = _always(start, items, stamp, tag, out)
    ox = meta[_OX]
    oy = meta[_OY]
    inv = meta[_INV]
    nx = meta[_NX]
    ny = meta[_NY]
    mu = slack(grid, x0, x1, y0, y1)
    ia = _cell_lo(x0 - mu, ox, inv, nx)
    ib = _cell_hi(x1 + mu, ox, inv, nx)
    ja = _cell_lo(y0 - mu, oy, inv, ny)
    jb = _cell_hi(y1 + mu, oy, inv, ny)
    nyi = int(ny)
    for ix in range(ia, ib + 1):
        n = _column(start, items, ibox, ix * nyi, ja, jb, x0, x1, y0, y1, z0, z1, 0.0, 0.0, 0.0, math.inf,
                    stamp, tag, out, n)
    return n


@numba.njit(cache=True, inline="always")
def query_segment(grid, p0, p1, q0, q1, pad, x0, x1, y0, y1, z0, z1, stamp, tag, out):  # pragma: no cover - compiled
    """Candidates within ``pad`` (m, in x and y) of the x-y segment ``(p0, p1) -> (q0, q1)``
    that meet the closed box ``[x0, x1] x [y0, y1] x [z0, z1]`` into ``out``, as
    :func:`query_box` (the box should contain the segment grown by ``pad``; a segment
    shorter than three cells is :func:`query_box` of it). A longer segment is looked up
    column by column, each column's boxes compared with the bounding box of the segment's
    piece in it and with the strip along its line (module notes)."""
    meta, start, items, ibox = grid
    xlo = min(p0, q0)
    xhi = max(p0, q0)
    cell = meta[_CELL]
    mu = slack(grid, p0, p1, q0, q1) + pad
    ox = meta[_OX]
    oy = meta[_OY]
    inv = meta[_INV]
    nx = meta[_NX]
    ny = meta[_NY]
    ia = _cell_lo(xlo - mu, ox, inv, nx)
    ib = _cell_hi(xhi + mu, ox, inv, nx)
    if ib - ia < 2 or not (xhi - xlo >= cell and mu < math.inf and xhi - xlo < math.inf and abs(q1 - p1) < math.inf):
        return query_box(grid, x0, x1, y0, y1, z0, z1, stamp, tag, out)
    n = _always(start, items, stamp, tag, out)
    # in cell units from the left end (xa, ya): y = ya + x * slope over x in [0, span];
    # the boxes of a column are compared with the query box and the strip along the line
    # (which, inside the query box, is the segment grown by mu)
    if p0 <= q0:
        xa = p0
        ya = p1
        yb = q1
    else:
        xa = q0
        ya = q1
        yb = p1
    slope = (yb - ya) / (xhi - xlo)
    span = (xhi - xlo) * inv
    u = (ox - xa) * inv
    fya = (ya - oy) * inv
    mc = mu * inv
    n0 = ya - yb
    n1 = xhi - xlo
    cst = n0 * xa + n1 * ya
    tol = 2.0 * mu * (abs(n0) + abs(n1))  # distances doubled: box centres as sums of extents
    nyi = int(ny)
    for ix in range(ia, ib + 1):
        left = max(ix + u - mc, 0.0)
        right = min(ix + 1.0 + u + mc, span)
        if left > right:
            continue
        ya_c = fya + left * slope
        yb_c = fya + right * slope
        ja = int(min(max(min(ya_c, yb_c) - mc, 0.0), ny))
        jb = int(min(max(max(ya_c, yb_c) + mc + 1.0, 0.0), ny)) - 1
        n = _column(start, items, ibox, ix * nyi, ja, jb, x0, x1, y0, y1, z0, z1, n0, n1, cst, tol, stamp, tag, out, n)
    return n


@numba.njit(cache=True, inline="always")
def sorted_sum(v, idx, val, n):  # pragma: no cover - compiled
    """``v`` plus ``val[:n]`` added in ascending order of ``idx[:n]`` (the brute-force
    kernels' order; an insertion sort: ``n`` is the handful of contacts of one segment)."""
    for a in range(1, n):
        j = idx[a]
        x = val[a]
        b = a - 1
        while b >= 0 and idx[b] > j:
            idx[b + 1] = idx[b]
            val[b + 1] = val[b]
            b -= 1
        idx[b + 1] = j
        val[b + 1] = x
    for a in range(n):
        v += val[a]
    return v


def candidates(grid: BoxGrid, box: np.ndarray, segment: np.ndarray | None = None) -> np.ndarray:
    """Sorted indices of the candidates of a query (for tests and tools).

    Parameters
    ----------
    grid : BoxGrid
    box : array_like, shape (6,)
        The query box ``xmin, xmax, ymin, ymax, zmin, zmax``.
    segment : array_like, shape (4,), optional
        ``p0, p1, q0, q1``: ask :func:`query_segment` for this x-y segment (``box`` must
        contain its bounding box) instead of :func:`query_box`.
    """
    m = grid.n_boxes
    stamp = np.zeros(m, dtype=np.int64)
    out = np.empty(m + 1, dtype=np.int64)
    f = [float(c) for c in np.asarray(box, dtype=np.float64).reshape(6)]
    if segment is None:
        n = query_box(grid.arrays, *f, stamp, 1, out)
    else:
        sg = [float(c) for c in np.asarray(segment, dtype=np.float64).reshape(4)]
        n = query_segment(grid.arrays, *sg, 0.0, *f, stamp, 1, out)
    return np.sort(grid.items[out[:n]])


def _warm_up() -> None:
    """Compile (or load) the grid builder and queries before any planner's clock starts."""
    rng = np.random.default_rng(0)
    lo = rng.uniform(0.0, 100.0, size=(GRID_MIN_BOXES, 2))
    boxes = np.hstack([lo, np.zeros((GRID_MIN_BOXES, 1)), lo + 5.0, np.ones((GRID_MIN_BOXES, 1))])
    g = grid_for(boxes, min_cells=0)
    candidates(g, np.array([0.0, 50.0, 0.0, 50.0, 0.0, 1.0]))
    candidates(g, np.array([0.0, 100.0, 0.0, 90.0, 0.0, 1.0]), np.array([0.0, 0.0, 100.0, 90.0]))
    tb = np.hstack([boxes, np.zeros((GRID_MIN_BOXES, 3)), np.zeros((GRID_MIN_BOXES, 1)),
                    np.full((GRID_MIN_BOXES, 1), -np.inf), np.full((GRID_MIN_BOXES, 1), np.inf)])
    timed_grid_for(tb, min_cells=0)
    sorted_sum(0.0, np.zeros(1, dtype=np.int64), np.zeros(1), 0)


from .base import register_warm_up  # noqa: E402  (base does not import this module)

register_warm_up("broadphase", _warm_up)
