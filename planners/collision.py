"""Exact segment/box collision and the batch cost + violation kernel (the hot path).

Geometry
--------
Obstacles are *closed* axis-aligned boxes: touching a face, an edge or a corner is a
collision. A segment ``p + t (q - p)``, ``t in [0, 1]``, meets a box iff the slab
intervals ``{t : lo_a <= p_a + t d_a <= hi_a}`` of the three axes and ``[0, 1]``
have a common point (Kay-Kajiya slabs). Axes with ``d_a == 0`` constrain nothing
when ``lo_a <= p_a <= hi_a`` and exclude the box otherwise. No sampling.

The slab parameters are computed with IEEE division, which is correctly rounded and
therefore monotone, so two mathematically equal parameters compare equal: when the
differences ``lo - p`` and ``hi - p`` are exact (always true for coordinates on a
common binary grid, e.g. integers or multiples of 1/1024 m), the test never misses a
real contact; it can at worst report a contact across a gap below one ulp of ``t``.
The property tests check this against exact rational arithmetic.

Violation
---------
0 exactly when the path is feasible, otherwise the sum over segment/box contacts of
(length of the segment inside the box + :data:`CONTACT_VIOLATION`) plus, for every
path point, its L1 distance outside the bounds. It is continuous in the waypoints
except for the small contact step, and grows with how deep a path cuts obstacles.

Speed
-----
:func:`evaluate_batch` is compiled with numba. Per segment it first rejects boxes by
their x-extent (boxes are sorted by ``xmin`` once per problem, so the scan stops at
the first box starting beyond the segment), then by a branch-free bounding-box
overlap, and runs the slab clip only on the few remaining candidates, multiplying
by the reciprocal direction computed once per segment (see :data:`T_EPS` for why
this stays conservative). From :data:`planners.broadphase.GRID_MIN_BOXES` boxes on, the
scan is replaced by the candidates of a uniform grid near the segment
(:mod:`planners.broadphase`), with the same tests and the contacts added in the same
order: the results are bit-identical.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from .broadphase import NO_GRID, BoxGrid, grid_for, query_segment, sorted_sum, worth_building

__all__ = [
    "CONTACT_VIOLATION",
    "segment_box_interval",
    "segments_hit_boxes",
    "evaluate_batch",
    "sort_boxes",
]

#: Violation added per segment/box contact (metres), so that a grazing contact,
#: which has zero length inside the box, still counts as infeasible.
CONTACT_VIOLATION = 1e-3


@numba.njit(cache=True, inline="always")
def _slab(p0, p1, p2, q0, q1, q2, b):  # pragma: no cover - compiled
    """Clip the segment to box row ``b`` (6,). Returns (t0, t1); empty when t0 > t1."""
    t0 = 0.0
    t1 = 1.0
    for a in range(3):
        if a == 0:
            p = p0
            d = q0 - p0
        elif a == 1:
            p = p1
            d = q1 - p1
        else:
            p = p2
            d = q2 - p2
        lo = b[a]
        hi = b[a + 3]
        if d == 0.0:
            if p < lo or p > hi:
                return 1.0, 0.0
        else:
            ta = (lo - p) / d
            tb = (hi - p) / d
            if ta > tb:
                ta, tb = tb, ta
            if ta > t0:
                t0 = ta
            if tb < t1:
                t1 = tb
            if t0 > t1:
                return t0, t1
    return t0, t1


@numba.njit(cache=True)
def _segment_box_interval(p, q, b):  # pragma: no cover - compiled
    return _slab(p[0], p[1], p[2], q[0], q[1], q[2], b)


def segment_box_interval(p: np.ndarray, q: np.ndarray, box: np.ndarray) -> tuple[bool, float, float]:
    """Exact intersection of the closed segment ``p``-``q`` with a closed box.

    Parameters
    ----------
    p, q : array_like, shape (3,)
        Segment end points.
    box : array_like, shape (6,)
        ``xmin, ymin, zmin, xmax, ymax, zmax``.

    Returns
    -------
    hit : bool
        Whether the segment meets the box (touching counts).
    t0, t1 : float
        The parameter interval ``[t0, t1]`` of the segment inside the box (when hit).
    """
    t0, t1 = _segment_box_interval(
        np.ascontiguousarray(p, dtype=np.float64),
        np.ascontiguousarray(q, dtype=np.float64),
        np.ascontiguousarray(box, dtype=np.float64),
    )
    return bool(t0 <= t1), float(t0), float(t1)


@numba.njit(cache=True)
def _hits(p, q, boxes):  # pragma: no cover - compiled
    n = p.shape[0]
    m = boxes.shape[0]
    out = np.zeros((n, m), dtype=np.bool_)
    for i in range(n):
        for j in range(m):
            t0, t1 = _slab(p[i, 0], p[i, 1], p[i, 2], q[i, 0], q[i, 1], q[i, 2], boxes[j])
            out[i, j] = t0 <= t1
    return out


def segments_hit_boxes(p: np.ndarray, q: np.ndarray, boxes: np.ndarray) -> np.ndarray:
    """Which segments meet which boxes.

    Parameters
    ----------
    p, q : ndarray, shape (S, 3)
    boxes : ndarray, shape (M, 6)

    Returns
    -------
    ndarray of bool, shape (S, M)
    """
    p = np.ascontiguousarray(np.asarray(p, dtype=np.float64).reshape(-1, 3))
    q = np.ascontiguousarray(np.asarray(q, dtype=np.float64).reshape(-1, 3))
    b = np.ascontiguousarray(np.asarray(boxes, dtype=np.float64).reshape(-1, 6))
    return _hits(p, q, b)


def sort_boxes(boxes: np.ndarray) -> np.ndarray:
    """Boxes sorted by ``xmin`` (the order :func:`evaluate_batch` scans fastest)."""
    b = np.asarray(boxes, dtype=np.float64).reshape(-1, 6)
    return np.ascontiguousarray(b[np.argsort(b[:, 0], kind="stable")])


#: Widening of the slab interval in the batch kernel (8 units in the last place of 1):
#: the kernel multiplies by the reciprocal of the direction (one division per segment
#: axis instead of two per box axis), which is within 2 ulp of the divided value, so a
#: contact is never missed and a false one is reported only across a gap below 1e-15
#: of the segment.
T_EPS = 8.881784197001252e-16


@numba.njit(cache=True, inline="always")
def _clip_axis(p, r, lo, hi, t0, t1):  # pragma: no cover - compiled
    ta = (lo - p) * r
    tb = (hi - p) * r
    if ta > tb:
        ta, tb = tb, ta
    return max(t0, ta), min(t1, tb)


@numba.njit(cache=True, inline="always", error_model="numpy")
def _near(grid, stamp, tag, cand, hit_j, hit_v, v, p0, p1, p2, q0, q1, r0, r1, r2, par0, par1, par2, seg,
          xlo, xhi, ylo, yhi, zlo, zhi):  # pragma: no cover - compiled
    """``v`` plus the violation of one segment against the boxes near it: the
    grid's candidates (:mod:`planners.broadphase`) through the very tests of the scan in
    :func:`_evaluate` (with its x-extent rejection as a test), the contacts added in box
    order as the scan adds them."""
    # the query compares the stored extents with the segment's bounding box exactly as
    # the scan's overlap test does: every candidate passes that test
    nc = query_segment(grid, p0, p1, q0, q1, 0.0, xlo, xhi, ylo, yhi, zlo, zhi, stamp, tag, cand)
    items = grid[2]
    ibox = grid[3]  # the boxes' extents, as in bT, where the query just read them
    nh = 0
    for a in range(nc):
        k = cand[a]
        t0 = 0.0
        t1 = 1.0
        if not par0:
            t0, t1 = _clip_axis(p0, r0, ibox[k, 0], ibox[k, 1], t0, t1)
        if not par1:
            t0, t1 = _clip_axis(p1, r1, ibox[k, 2], ibox[k, 3], t0, t1)
        if not par2:
            t0, t1 = _clip_axis(p2, r2, ibox[k, 4], ibox[k, 5], t0, t1)
        if t0 <= t1 + T_EPS:
            hit_j[nh] = items[k]
            hit_v[nh] = max(t1 - t0, 0.0) * seg + CONTACT_VIOLATION
            nh += 1
    return sorted_sum(v, hit_j, hit_v, nh)


@numba.njit(cache=True, error_model="numpy")
def _evaluate(paths, bT, lo, hi, k_c, k_d, grid, costs, viol, raw):  # pragma: no cover - compiled
    n = paths.shape[0]
    k = paths.shape[1]
    m = bT.shape[1]
    X0 = bT[0]
    Y0 = bT[1]
    Z0 = bT[2]
    X1 = bT[3]
    Y1 = bT[4]
    Z1 = bT[5]
    lo0 = lo[0]
    lo1 = lo[1]
    lo2 = lo[2]
    hi0 = hi[0]
    hi1 = hi[1]
    hi2 = hi[2]
    use_grid = grid[1].shape[0] > 1
    mg = m if use_grid else 0
    stamp = np.zeros(mg, dtype=np.int64)
    cand = np.empty(mg + 1, dtype=np.int64)  # query_box: one slot past the boxes
    hit_j = np.empty(mg, dtype=np.int64)
    hit_v = np.empty(mg)
    tag = 0
    for i in range(n):
        c = 0.0
        v = 0.0
        bad = False
        for s in range(k):
            x = paths[i, s, 0]
            y = paths[i, s, 1]
            z = paths[i, s, 2]
            # distance outside the bounds (branch-free); NaN fails every comparison
            v += max(lo0 - x, 0.0) + max(x - hi0, 0.0) + max(lo1 - y, 0.0) + max(y - hi1, 0.0)
            v += max(lo2 - z, 0.0) + max(z - hi2, 0.0)
            if not (x == x and y == y and z == z):
                bad = True
        if bad:
            raw[i] = math.nan
            viol[i] = math.inf
            costs[i] = math.inf
            continue
        for s in range(k - 1):
            p0 = paths[i, s, 0]
            p1 = paths[i, s, 1]
            p2 = paths[i, s, 2]
            q0 = paths[i, s + 1, 0]
            q1 = paths[i, s + 1, 1]
            q2 = paths[i, s + 1, 2]
            d0 = q0 - p0
            d1 = q1 - p1
            d2 = q2 - p2
            seg = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
            if d2 > 0.0:
                c += seg + k_c * d2
            else:
                c += seg + k_d * d2
            xlo = min(p0, q0)
            xhi = max(p0, q0)
            ylo = min(p1, q1)
            yhi = max(p1, q1)
            zlo = min(p2, q2)
            zhi = max(p2, q2)
            par0 = d0 == 0.0
            par1 = d1 == 0.0
            par2 = d2 == 0.0
            r0 = 0.0 if par0 else 1.0 / d0
            r1 = 0.0 if par1 else 1.0 / d1
            r2 = 0.0 if par2 else 1.0 / d2
            if use_grid:
                tag += 1
                v = _near(grid, stamp, tag, cand, hit_j, hit_v, v, p0, p1, p2, q0, q1, r0, r1, r2,
                          par0, par1, par2, seg, xlo, xhi, ylo, yhi, zlo, zhi)
                continue
            for j in range(m):
                if X0[j] > xhi:
                    break  # sorted by xmin: no later box can overlap in x
                # branch-free bounding-box overlap (exact); it also settles the axes
                # along which the segment is parallel
                f = (X1[j] >= xlo) & (Y0[j] <= yhi) & (Y1[j] >= ylo) & (Z0[j] <= zhi) & (Z1[j] >= zlo)
                if f:
                    t0 = 0.0
                    t1 = 1.0
                    if not par0:
                        t0, t1 = _clip_axis(p0, r0, X0[j], X1[j], t0, t1)
                    if not par1:
                        t0, t1 = _clip_axis(p1, r1, Y0[j], Y1[j], t0, t1)
                    if not par2:
                        t0, t1 = _clip_axis(p2, r2, Z0[j], Z1[j], t0, t1)
                    if t0 <= t1 + T_EPS:
                        v += max(t1 - t0, 0.0) * seg + CONTACT_VIOLATION
        raw[i] = c
        viol[i] = v
        costs[i] = c if v == 0.0 else math.inf


def evaluate_batch(
    paths: np.ndarray,
    boxes: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    k_c: float,
    k_d: float,
    *,
    presorted: bool = False,
    grid: BoxGrid | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Eq. 1 cost, violation and raw cost of a batch of paths.

    Parameters
    ----------
    paths : ndarray, shape (N, K, 3), metres
    boxes : ndarray, shape (M, 6)
        Obstacles (already inflated by any clearance).
    lower, upper : ndarray, shape (3,)
        World bounds.
    k_c, k_d : float
        Eq. 1 gains.
    presorted : bool
        Whether ``boxes`` is already sorted by ``xmin`` (:func:`sort_boxes`).
    grid : BoxGrid, optional
        Broad phase over the sorted boxes (:func:`planners.broadphase.grid_for` of them;
        :data:`planners.broadphase.NO_GRID` for the brute-force scan). Default: built
        here when it pays (:func:`planners.broadphase.worth_building`; a
        :class:`planners.problem.Problem` passes the grid it keeps).
        The results are the same either way, bit for bit.

    Returns
    -------
    costs : ndarray, shape (N,)
        Eq. 1 cost, ``inf`` where infeasible.
    violations : ndarray, shape (N,)
        0 exactly where feasible (see the module notes).
    raw_costs : ndarray, shape (N,)
        Eq. 1 cost regardless of feasibility.
    """
    p = np.ascontiguousarray(paths, dtype=np.float64)
    b = np.asarray(boxes, dtype=np.float64).reshape(-1, 6) if presorted else sort_boxes(boxes)
    bT = np.ascontiguousarray(b.T)
    g = grid_for(b) if grid is None and worth_building(b.shape[0], p.shape[0] * max(p.shape[1] - 1, 0)) else grid
    g = NO_GRID if g is None else g
    if g.active and g.n_boxes != b.shape[0]:
        raise ValueError(f"evaluate_batch: the grid indexes {g.n_boxes} boxes, not {b.shape[0]}")
    n = p.shape[0]
    costs = np.empty(n)
    viol = np.empty(n)
    raw = np.empty(n)
    _evaluate(
        p,
        bT,
        np.ascontiguousarray(lower, dtype=np.float64),
        np.ascontiguousarray(upper, dtype=np.float64),
        float(k_c),
        float(k_d),
        g.arrays,
        costs,
        viol,
        raw,
    )
    return costs, viol, raw
