"""The compiled length without room of :func:`planners.room.room_lengths` (numba).

Per segment and side, each obstacle blocks one interval of the segment (the module notes
of :mod:`planners.room`); the intervals are merged and the part where both sides are
blocked is measured. The obstacles a segment scans are those near it: every box, or the
candidates of a :mod:`planners.broadphase` grid, filtered by the same exact tests, so the
lengths are the same either way.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .broadphase import query_segment

__all__ = ["room_lengths_into"]

# Compiled as the flyable kernel is (planners.flyable_kernel): no reference counting of the
# arrays (``_nrt=False``; the caller allocates), numpy's error model (every division is
# guarded), the obstacle passed by index rather than as a view.
_JIT = dict(cache=True, error_model="numpy", _nrt=False)


@njit(inline="always", **_JIT)
def _clip(lo: float, hi: float, c0: float, d: float, a: float, b: float) -> tuple[float, float]:
    """``[lo, hi]`` restricted to the ``t`` with ``a <= c0 + t d <= b`` (empty: ``lo >= hi``)."""
    if d == 0.0:
        return (lo, hi) if a <= c0 <= b else (1.0, 0.0)
    t0, t1 = (a - c0) / d, (b - c0) / d
    if t0 > t1:
        t0, t1 = t1, t0
    return max(lo, t0), min(hi, t1)


@njit(inline="always", **_JIT)
def _clip_open(lo: float, hi: float, c0: float, d: float, a: float, b: float) -> tuple[float, float]:
    """:func:`_clip` for ``a < c0 + t d < b``: the same interval but where ``d = 0``, when
    ``c0`` on ``a`` or ``b`` leaves it empty (a centre exactly ``R + c`` from a face is not
    within ``R + c``, as in :func:`planners.reference.room_length_reference`)."""
    if d == 0.0:
        return (lo, hi) if a < c0 < b else (1.0, 0.0)
    return _clip(lo, hi, c0, d, a, b)


@njit(inline="always", **_JIT)
def _disc_roots(ux: float, uy: float, dx: float, dy: float, r: float) -> tuple[float, float]:
    """The ``t`` with ``|u + t d| < r`` (2D), as an interval (empty: ``lo >= hi``)."""
    a = dx * dx + dy * dy
    c = ux * ux + uy * uy - r * r
    if a == 0.0:
        return (-math.inf, math.inf) if c < 0.0 else (1.0, 0.0)
    b = 2.0 * (ux * dx + uy * dy)
    disc = b * b - 4.0 * a * c
    if disc <= 0.0:
        return 1.0, 0.0
    s = math.sqrt(disc)
    return (-b - s) / (2.0 * a), (-b + s) / (2.0 * a)


@njit(**_JIT)
def _box_interval(cx: float, cy: float, dx: float, dy: float, az: float, ez: float, boxes: np.ndarray, j: int,
                  reach: float, c: float) -> tuple[float, float]:
    """The ``t`` in [0, 1] at which the centre ``(cx, cy) + t (dx, dy)`` is within ``reach``
    of box ``j``'s footprint while the altitude ``az + t ez`` is within its height range grown by ``c``."""
    x0, y0, z0, x1, y1, z1 = boxes[j, 0], boxes[j, 1], boxes[j, 2], boxes[j, 3], boxes[j, 4], boxes[j, 5]
    lo, hi = _clip(0.0, 1.0, az, ez, z0 - c, z1 + c)
    if lo >= hi:
        return 1.0, 0.0
    ulo, uhi = math.inf, -math.inf
    for gx, gy in ((reach, 0.0), (0.0, reach)):  # the footprint grown in x, then in y
        l1, h1 = _clip_open(lo, hi, cx, dx, x0 - gx, x1 + gx)
        l1, h1 = _clip_open(l1, h1, cy, dy, y0 - gy, y1 + gy)
        if l1 < h1:
            ulo, uhi = min(ulo, l1), max(uhi, h1)
    for kx, ky in ((x0, y0), (x1, y0), (x0, y1), (x1, y1)):
        l1, h1 = _disc_roots(cx - kx, cy - ky, dx, dy, reach)
        l1, h1 = max(lo, l1), min(hi, h1)
        if l1 < h1:
            ulo, uhi = min(ulo, l1), max(uhi, h1)
    return ulo, uhi


@njit(**_JIT)
def _merge(los: np.ndarray, his: np.ndarray, n: int) -> int:
    """Sort the intervals ``[los[:n], his[:n]]`` by start and merge them in place; returns their count."""
    for i in range(1, n):  # insertion sort: a handful of intervals
        lo, hi, j = los[i], his[i], i - 1
        while j >= 0 and los[j] > lo:
            los[j + 1], his[j + 1] = los[j], his[j]
            j -= 1
        los[j + 1], his[j + 1] = lo, hi
    m = 0
    for i in range(n):
        if m > 0 and los[i] <= his[m - 1]:
            his[m - 1] = max(his[m - 1], his[i])
        else:
            los[m], his[m] = los[i], his[i]
            m += 1
    return m


@njit(**_JIT)
def _overlap(alo: np.ndarray, ahi: np.ndarray, na: int, blo: np.ndarray, bhi: np.ndarray, nb: int) -> float:
    """Measure of the intersection of two sorted, merged interval lists."""
    i, j, total = 0, 0, 0.0
    while i < na and j < nb:
        lo, hi = max(alo[i], blo[j]), min(ahi[i], bhi[j])
        if lo < hi:
            total += hi - lo
        if ahi[i] < bhi[j]:
            i += 1
        else:
            j += 1
    return total


@njit(**_JIT)
def _blocked(cx: float, cy: float, dx: float, dy: float, az: float, ez: float, boxes: np.ndarray,
             near: np.ndarray, n_near: int, lower: np.ndarray, upper: np.ndarray, reach: float, c: float,
             los: np.ndarray, his: np.ndarray) -> int:
    """The ``t`` in [0, 1] at which one side's centre ``(cx, cy) + t (dx, dy)`` is blocked
    (by the bounds or a box ``near[:n_near]``), as merged intervals in ``los``, ``his``; their count."""
    bl, bh = _clip(0.0, 1.0, cx, dx, lower[0] + reach, upper[0] - reach)
    bl, bh = _clip(bl, bh, cy, dy, lower[1] + reach, upper[1] - reach)
    n = 0
    if bl >= bh:
        los[0], his[0] = 0.0, 1.0
        return 1
    if bl > 0.0:
        los[n], his[n] = 0.0, bl
        n += 1
    if bh < 1.0:
        los[n], his[n] = bh, 1.0
        n += 1
    for q in range(n_near):
        lo, hi = _box_interval(cx, cy, dx, dy, az, ez, boxes, near[q], reach, c)
        if lo < hi:
            los[n], his[n] = lo, hi
            n += 1
    return _merge(los, his, n)


@njit(**_JIT)
def _near(boxes: np.ndarray, j: int, x0: float, x1: float, y0: float, y1: float, z0: float, z1: float,
          ax: float, ay: float, nx: float, ny: float, far: float) -> bool:
    """Whether box ``j`` can block a circle of the segment: it meets the segment's box grown
    by ``grow`` (x, y) and the clearance (z), and its footprint is within ``far`` of the line."""
    if boxes[j, 0] > x1 or boxes[j, 3] < x0 or boxes[j, 1] > y1 or boxes[j, 4] < y0:
        return False
    if boxes[j, 2] > z1 or boxes[j, 5] < z0:
        return False
    u0, u1 = (boxes[j, 0] - ax) * nx, (boxes[j, 3] - ax) * nx
    v0, v1 = (boxes[j, 1] - ay) * ny, (boxes[j, 4] - ay) * ny
    return not (min(u0, u1) + min(v0, v1) > far or max(u0, u1) + max(v0, v1) < -far)


@njit(**_JIT)
def room_lengths_into(paths: np.ndarray, boxes: np.ndarray, lower: np.ndarray, upper: np.ndarray,
                      radius: float, clearance: float, grid, near: np.ndarray, stamp: np.ndarray, cand: np.ndarray,
                      scratch: np.ndarray, out: np.ndarray) -> None:
    """Length without room of each path into ``out`` (N,): ``grid`` is a
    :attr:`~planners.broadphase.BoxGrid.arrays` tuple (inactive: every box), ``near``,
    ``stamp`` (zeros), ``cand`` and ``scratch`` (4, M + 2) the caller's work arrays."""
    n_paths, k = paths.shape[0], paths.shape[1]
    alo, ahi, blo, bhi = scratch[0], scratch[1], scratch[2], scratch[3]
    reach = radius + clearance
    grow = radius + reach
    gridded = grid[1].shape[0] > 1
    tag = 0
    for i in range(n_paths):
        total = 0.0
        for s in range(k - 1):
            ax, ay, az = paths[i, s, 0], paths[i, s, 1], paths[i, s, 2]
            ex, ey, ez = paths[i, s + 1, 0] - ax, paths[i, s + 1, 1] - ay, paths[i, s + 1, 2] - az
            length = math.sqrt(ex * ex + ey * ey + ez * ez)
            if length == 0.0:
                continue
            h = math.sqrt(ex * ex + ey * ey)
            nx, ny = (-ey / h, ex / h) if h > 0.0 else (1.0, 0.0)
            # the boxes that can block a circle of this segment (a superset: the same result)
            x0, x1 = min(ax, ax + ex) - grow, max(ax, ax + ex) + grow
            y0, y1 = min(ay, ay + ey) - grow, max(ay, ay + ey) + grow
            z0, z1 = min(az, az + ez) - clearance, max(az, az + ez) + clearance
            # ... and farther than ``grow`` from the segment's line, beyond a margin far above rounding;
            # with a grid, among its candidates near the segment (a superset; the blocked set of a
            # side is a union of intervals, whatever the order of its boxes)
            far = grow + 1e-6 * (1.0 + grow + abs(ax) + abs(ay))
            n_near = 0
            if gridded:
                tag += 1
                nc = query_segment(grid, ax, ay, ax + ex, ay + ey, grow, x0, x1, y0, y1, z0, z1, stamp, tag, cand)
                for a in range(nc):
                    j = grid[2][cand[a]]
                    if _near(boxes, j, x0, x1, y0, y1, z0, z1, ax, ay, nx, ny, far):
                        near[n_near] = j
                        n_near += 1
            else:
                for j in range(boxes.shape[0]):
                    if _near(boxes, j, x0, x1, y0, y1, z0, z1, ax, ay, nx, ny, far):
                        near[n_near] = j
                        n_near += 1
            na = _blocked(ax + radius * nx, ay + radius * ny, ex, ey, az, ez, boxes, near, n_near, lower, upper,
                          reach, clearance, alo, ahi)
            if na == 0:
                continue
            nb = _blocked(ax - radius * nx, ay - radius * ny, ex, ey, az, ez, boxes, near, n_near, lower, upper,
                          reach, clearance, blo, bhi)
            total += length * _overlap(alo, ahi, na, blo, bhi, nb)
        out[i] = total
