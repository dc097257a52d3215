"""The batch cost + violation kernel of flown paths (the hot path with ``turn_radius``).

:meth:`planners.problem.Problem.evaluate` calls :func:`evaluate_flyable` when the problem
has a turn radius. Per path it builds the flown geometry of :func:`planners.flyable.flyable_path`
(the same construction, compiled with numba: fillets, the first turn, stations) and
returns the Eq. 1 cost of the flown path and its violation: room + slope + first turn
(:mod:`planners.flyable`) + bounds + static obstacles + timed obstacles.

Lines are tested exactly, with the slab test of :mod:`planners.collision`.

Arcs: conservative chords
-------------------------
Each arc (a half-fillet or the first turn) is split into ``n`` equal chords of angle
``D <= 2 acos(1 - SAGITTA / r)``, parametrised linearly in angle. A chord has the arc's
exact altitude at every parameter (both are linear in it) and lies horizontally within
``delta <= 1.01 SAGITTA`` of the arc point at the same parameter (the sagitta ``r (1 -
cos(D / 2))`` radially plus a tangential term below 1 % of it for ``D <= pi / 2``), so an
arc point inside a closed box puts the chord inside the box grown by ``delta`` in x and
y. The chords are therefore tested against the boxes grown by :data:`ARC_MARGIN` >
``delta`` (plus float slack) in x and y only: a colliding flight is never called
feasible, and a reported contact means that the arc comes within ``ARC_MARGIN + delta``
(under 0.1 m) of the box. Broad phase: the arc's exact bounding box, grown by the
margin, against the boxes (sorted by ``xmin``); chords only for the boxes it overlaps.
The world bounds are checked against the arc's exact bounding box (L1 distance outside).

Time
----
A path is flown at constant ``speed`` from ``t_start``: the time at a point is the 3D arc
length flown to it divided by the speed. On a piece of constant slope the angle (arc)
or the fraction (line) is linear in time, so a chord flown with linear time is within
``delta`` of the UAV at the same time: the same chords against the timed boxes grown by
:data:`ARC_MARGIN` in x and y (the exact box-frame test of :mod:`planners.timed`) are
conservative too. Lines use that test exactly.

Violation
---------
Per (piece, box) contact: the length of the piece (its chords, for arcs) inside the box
plus :data:`planners.collision.CONTACT_VIOLATION`; plus the room, slope and first-turn
violations of :mod:`planners.flyable` and the L1 distance of the pieces' bounding boxes
outside the world bounds. 0 exactly when the flown path is feasible in this model.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from .collision import CONTACT_VIOLATION, T_EPS
from .timed import _pair

__all__ = ["evaluate_flyable", "ARC_MARGIN", "SAGITTA", "chord_count", "grow_xy"]

#: Target horizontal sagitta of the chords that stand for an arc (m).
SAGITTA = 0.025
#: Growth of the boxes in x and y for the chords (m): above the chord-to-arc distance
#: (``<= 1.01 SAGITTA``) with slack for rounding; a false contact needs the arc within
#: ``ARC_MARGIN + 1.01 SAGITTA < 0.1`` m of a box.
ARC_MARGIN = 0.04
#: Largest chord angle (rad), which keeps the tangential term of the chord error small.
MAX_CHORD_ANGLE = math.pi / 2.0
_TWO_PI = 2.0 * math.pi
_TINY = 1e-300
_SWEEP_TOL = 1e-9  # as planners.flyable

# piece columns
_KIND, _X0, _Y0, _Z0, _X1, _Y1, _Z1, _CX, _CY, _R, _TURN, _H0, _SW, _LH, _L3, _S0, _J = range(17)
NCOL = 17


def grow_xy(boxes: np.ndarray, margin: float) -> np.ndarray:
    """Boxes (M, 6) or timed boxes (M, 12) grown by ``margin`` in x and y only."""
    b = np.array(boxes, dtype=np.float64, copy=True)
    b[:, [0, 1]] -= margin
    b[:, [3, 4]] += margin
    return b


@numba.njit(cache=True)
def chord_count(radius, sweep_abs):  # pragma: no cover - compiled
    """Number of equal chords for an arc of ``radius`` and unsigned ``sweep_abs``."""
    if sweep_abs <= 0.0:
        return 1
    ratio = 1.0 - SAGITTA / radius
    d = MAX_CHORD_ANGLE if ratio <= math.cos(MAX_CHORD_ANGLE / 2.0) else 2.0 * math.acos(ratio)
    return max(1, int(math.ceil(sweep_abs / d)))


@numba.njit(cache=True)
def _start_turn(x0, y0, x1, y1, psi0, r):  # pragma: no cover - compiled
    """As planners.flyable._start_turn: (side, cx, cy, sweep, qx, qy, violation)."""
    best = math.inf
    b_side = 0
    b_cx = 0.0
    b_cy = 0.0
    b_sw = 0.0
    b_qx = x0
    b_qy = y0
    gap = math.inf
    for side in (1, -1):
        cx = x0 + side * r * (-math.sin(psi0))
        cy = y0 + side * r * math.cos(psi0)
        wx = x1 - cx
        wy = y1 - cy
        d = math.hypot(wx, wy)
        if d < r:
            gap = min(gap, r - d)
            continue
        tl = math.sqrt(max(d * d - r * r, 0.0))
        h = math.atan2(wy, wx) + side * math.atan2(r, tl)
        sweep = ((h - psi0) * side) % _TWO_PI
        if sweep > _TWO_PI - _SWEEP_TOL:
            sweep = 0.0
        theta = psi0 + side * sweep - side * (math.pi / 2.0)
        total = r * sweep + tl
        if total < best:
            best = total
            b_side = side
            b_cx = cx
            b_cy = cy
            b_sw = sweep
            b_qx = cx + r * math.cos(theta)
            b_qy = cy + r * math.sin(theta)
    if b_side == 0:
        return 0, 0.0, 0.0, 0.0, x0, y0, gap
    return b_side, b_cx, b_cy, b_sw, b_qx, b_qy, 0.0


@numba.njit(cache=True, inline="always")
def _put(out, n, kind, x0, y0, x1, y1, cx, cy, r, turn, h0, sw, lh, j):  # pragma: no cover - compiled
    out[n, _KIND] = kind
    out[n, _X0] = x0
    out[n, _Y0] = y0
    out[n, _X1] = x1
    out[n, _Y1] = y1
    out[n, _CX] = cx
    out[n, _CY] = cy
    out[n, _R] = r
    out[n, _TURN] = turn
    out[n, _H0] = h0
    out[n, _SW] = sw
    out[n, _LH] = lh
    out[n, _J] = j
    return n + 1


@numba.njit(cache=True)
def _geometry(P, r, psi0, has_psi, slope, k_c, k_d, out, ws):  # pragma: no cover - compiled
    """The flown pieces of one path into ``out``; returns (n, raw cost, room, slope, start)."""
    k = P.shape[0]
    L = ws[0]
    ux = ws[1]
    uy = ws[2]
    ang = ws[3]
    trn = ws[4]
    th = ws[5]
    t = ws[6]
    fit = ws[7]
    ds = ws[8]
    acc = ws[9]
    n = 0
    qx = P[0, 0]
    qy = P[0, 1]
    fx = 1.0
    fy = 0.0
    start_v = 0.0
    if has_psi:
        fx = math.cos(psi0)
        fy = math.sin(psi0)
        side, cx, cy, sw, sqx, sqy, start_v = _start_turn(P[0, 0], P[0, 1], P[1, 0], P[1, 1], psi0, r)
        if side != 0:
            qx = sqx
            qy = sqy
            if sw > 0.0:
                n = _put(out, n, 1.0, P[0, 0], P[0, 1], qx, qy, cx, cy, r, side, psi0, side * sw, r * sw, 0)
    # segment directions; a zero-length segment inherits its neighbour's
    first = -1
    for j in range(k - 1):
        dx = P[j + 1, 0] - (qx if j == 0 else P[j, 0])
        dy = P[j + 1, 1] - (qy if j == 0 else P[j, 1])
        L[j] = math.hypot(dx, dy)
        if L[j] > 0.0:
            ux[j] = dx / L[j]
            uy[j] = dy / L[j]
            if first < 0:
                first = j
    if first < 0:
        for j in range(k - 1):
            ux[j] = fx
            uy[j] = fy
    else:
        for j in range(first):
            ux[j] = ux[first]
            uy[j] = uy[first]
        for j in range(first + 1, k - 1):
            if not L[j] > 0.0:
                ux[j] = ux[j - 1]
                uy[j] = uy[j - 1]
    # turn angles and tangent lengths
    ang[0] = 0.0
    ang[k - 1] = 0.0
    t[0] = 0.0
    t[k - 1] = 0.0
    th[0] = 0.0
    th[k - 1] = 0.0
    for i in range(1, k - 1):
        cr = ux[i - 1] * uy[i] - uy[i - 1] * ux[i]
        dt = ux[i - 1] * ux[i] + uy[i - 1] * uy[i]
        ang[i] = math.atan2(abs(cr), dt)
        trn[i] = -1.0 if cr < 0 else 1.0
        th[i] = math.tan(ang[i] / 2.0)
        t[i] = r * th[i]
    room = 0.0
    for j in range(k - 1):
        need = t[j] + t[j + 1]
        short = max(need - L[j], 0.0)
        room += min(short, L[j] + r)
        fit[j] = L[j] / need if need > L[j] else 1.0
    # horizontal pieces: segment j from after fillet j to before fillet j + 1
    for j in range(k - 1):
        tj = 0.0 if j == 0 else t[j] * min(fit[j - 1], fit[j])
        ax = qx if j == 0 else P[j, 0] + tj * ux[j]
        ay = qy if j == 0 else P[j, 1] + tj * uy[j]
        i = j + 1
        ti = 0.0 if i == k - 1 else t[i] * min(fit[j], fit[i])
        bx = P[i, 0] - ti * ux[j]
        by = P[i, 1] - ti * uy[j]
        hj = math.atan2(uy[j], ux[j])
        if j >= 1 and ang[j] > 0.0:  # second half of fillet j
            rj = tj / th[j]
            half = ang[j] / 2.0
            s = trn[j]
            hp = math.atan2(uy[j - 1], ux[j - 1])
            ccx = P[j, 0] - tj * ux[j - 1] + s * rj * (-uy[j - 1])
            ccy = P[j, 1] - tj * uy[j - 1] + s * rj * ux[j - 1]
            hm = hp + s * half
            theta = hm - s * (math.pi / 2.0)
            mx = ccx + rj * math.cos(theta)
            my = ccy + rj * math.sin(theta)
            n = _put(out, n, 1.0, mx, my, ax, ay, ccx, ccy, rj, s, hm, s * half, rj * half, j)
        n = _put(out, n, 0.0, ax, ay, bx, by, math.nan, math.nan, math.inf, 0.0, hj, 0.0, math.hypot(bx - ax, by - ay), j)
        if i < k - 1 and ang[i] > 0.0:  # first half of fillet i
            ri = ti / th[i]
            half = ang[i] / 2.0
            s = trn[i]
            ccx = bx + s * ri * (-uy[j])
            ccy = by + s * ri * ux[j]
            hm = hj + s * half
            theta = hm - s * (math.pi / 2.0)
            mx = ccx + ri * math.cos(theta)
            my = ccy + ri * math.sin(theta)
            n = _put(out, n, 1.0, bx, by, mx, my, ccx, ccy, ri, s, hj, s * half, ri * half, j)
    # altitude: linear in horizontal arc length between stations; drop empty pieces
    for j in range(k - 1):
        ds[j] = 0.0
        acc[j] = 0.0
    for m in range(n):
        ds[int(out[m, _J])] += out[m, _LH]
    cost = 0.0
    slope_v = 0.0
    for j in range(k - 1):
        dz = P[j + 1, 2] - P[j, 2]
        seg = math.sqrt(ds[j] * ds[j] + dz * dz)
        if dz > 0.0:
            cost += seg + k_c * dz
        else:
            cost += seg + k_d * dz
        slope_v += max(abs(dz) - slope * ds[j], 0.0)
    kept = 0
    flown = 0.0
    for m in range(n):
        j = int(out[m, _J])
        dz = P[j + 1, 2] - P[j, 2]
        lh = out[m, _LH]
        if lh == 0.0 and not (ds[j] == 0.0 and dz != 0.0 and out[m, _KIND] == 0.0):
            continue
        f0 = acc[j] / ds[j] if ds[j] > 0.0 else 0.0
        acc[j] += lh
        f1 = acc[j] / ds[j] if ds[j] > 0.0 else 1.0
        z0 = P[j, 2] + f0 * dz
        z1 = P[j + 1, 2] if f1 >= 1.0 else P[j, 2] + f1 * dz
        if kept != m:
            for c in range(NCOL):
                out[kept, c] = out[m, c]
        out[kept, _Z0] = z0
        out[kept, _Z1] = z1
        l3 = math.sqrt(lh * lh + (z1 - z0) * (z1 - z0))
        out[kept, _L3] = l3
        out[kept, _S0] = flown
        flown += l3
        kept += 1
    if kept == 0:  # every point the same
        out[0, _KIND] = 0.0
        out[0, _X0] = P[0, 0]
        out[0, _Y0] = P[0, 1]
        out[0, _X1] = P[0, 0]
        out[0, _Y1] = P[0, 1]
        out[0, _Z0] = P[0, 2]
        out[0, _Z1] = P[0, 2]
        out[0, _LH] = 0.0
        out[0, _L3] = 0.0
        out[0, _S0] = 0.0
        kept = 1
    return kept, cost, room, slope_v, start_v


@numba.njit(cache=True, inline="always")
def _covers(theta_lo, sweep_abs, alpha):  # pragma: no cover - compiled
    return (alpha - theta_lo) % _TWO_PI <= sweep_abs


@numba.njit(cache=True)
def _arc_box(pc):  # pragma: no cover - compiled
    """Exact bounding box of an arc piece: (xlo, xhi, ylo, yhi, zlo, zhi)."""
    xlo = min(pc[_X0], pc[_X1])
    xhi = max(pc[_X0], pc[_X1])
    ylo = min(pc[_Y0], pc[_Y1])
    yhi = max(pc[_Y0], pc[_Y1])
    sw = pc[_SW]
    a0 = pc[_H0] - pc[_TURN] * (math.pi / 2.0)
    lo = a0 if sw >= 0.0 else a0 + sw
    w = abs(sw)
    r = pc[_R]
    if _covers(lo, w, 0.0):
        xhi = max(xhi, pc[_CX] + r)
    if _covers(lo, w, math.pi):
        xlo = min(xlo, pc[_CX] - r)
    if _covers(lo, w, math.pi / 2.0):
        yhi = max(yhi, pc[_CY] + r)
    if _covers(lo, w, 1.5 * math.pi):
        ylo = min(ylo, pc[_CY] - r)
    return xlo, xhi, ylo, yhi, min(pc[_Z0], pc[_Z1]), max(pc[_Z0], pc[_Z1])


@numba.njit(cache=True)
def _chords(pc, cv):  # pragma: no cover - compiled
    """Chord vertices of an arc piece into ``cv`` (n + 1, 3); returns n."""
    w = abs(pc[_SW])
    n = chord_count(pc[_R], w)
    a0 = pc[_H0] - pc[_TURN] * (math.pi / 2.0)
    for c in range(n + 1):
        f = c / n
        a = a0 + pc[_SW] * f
        cv[c, 0] = pc[_CX] + pc[_R] * math.cos(a)
        cv[c, 1] = pc[_CY] + pc[_R] * math.sin(a)
        cv[c, 2] = pc[_Z0] + f * (pc[_Z1] - pc[_Z0])
    # the ends exactly at the piece's ends
    cv[0, 0] = pc[_X0]
    cv[0, 1] = pc[_Y0]
    cv[n, 0] = pc[_X1]
    cv[n, 1] = pc[_Y1]
    cv[n, 2] = pc[_Z1]
    return n


@numba.njit(cache=True, inline="always")
def _clip(p, d, lo, hi, t0, t1):  # pragma: no cover - compiled
    if d == 0.0:
        if p < lo or p > hi:
            return 1.0, 0.0
        return t0, t1
    ta = (lo - p) / d
    tb = (hi - p) / d
    if ta > tb:
        ta, tb = tb, ta
    return max(t0, ta), min(t1, tb)


@numba.njit(cache=True, inline="always")
def _seg_in_box(x0, y0, z0, x1, y1, z1, bx0, by0, bz0, bx1, by1, bz1):  # pragma: no cover - compiled
    """Slab clip of a segment against a closed box: (t0, t1), empty when t0 > t1."""
    t0, t1 = _clip(x0, x1 - x0, bx0, bx1, 0.0, 1.0)
    if t0 <= t1:
        t0, t1 = _clip(y0, y1 - y0, by0, by1, t0, t1)
    if t0 <= t1:
        t0, t1 = _clip(z0, z1 - z0, bz0, bz1, t0, t1)
    return t0, t1


@numba.njit(cache=True)
def _static(pcs, n, bT, e, lo, hi, cv):  # pragma: no cover - compiled
    """Bounds + static obstacle violation of the pieces."""
    m = bT.shape[1]
    X0 = bT[0]
    Y0 = bT[1]
    Z0 = bT[2]
    X1 = bT[3]
    Y1 = bT[4]
    Z1 = bT[5]
    v = 0.0
    for q in range(n):
        pc = pcs[q]
        if pc[_KIND] == 0.0:
            xlo = min(pc[_X0], pc[_X1])
            xhi = max(pc[_X0], pc[_X1])
            ylo = min(pc[_Y0], pc[_Y1])
            yhi = max(pc[_Y0], pc[_Y1])
            zlo = min(pc[_Z0], pc[_Z1])
            zhi = max(pc[_Z0], pc[_Z1])
        else:
            xlo, xhi, ylo, yhi, zlo, zhi = _arc_box(pc)
        v += max(lo[0] - xlo, 0.0) + max(xhi - hi[0], 0.0) + max(lo[1] - ylo, 0.0) + max(yhi - hi[1], 0.0)
        v += max(lo[2] - zlo, 0.0) + max(zhi - hi[2], 0.0)
        if pc[_KIND] == 0.0:
            p0 = pc[_X0]
            p1 = pc[_Y0]
            p2 = pc[_Z0]
            d0 = pc[_X1] - p0
            d1 = pc[_Y1] - p1
            d2 = pc[_Z1] - p2
            # an axis whose reciprocal overflows (|d| subnormal) is left to the bounding-box
            # overlap, as an axis of no motion (conservative: 0 * inf would be NaN)
            par0 = not abs(d0) >= _TINY
            par1 = not abs(d1) >= _TINY
            par2 = not abs(d2) >= _TINY
            r0 = 0.0 if par0 else 1.0 / d0
            r1 = 0.0 if par1 else 1.0 / d1
            r2 = 0.0 if par2 else 1.0 / d2
            for j in range(m):
                if X0[j] > xhi:
                    break
                f = (X1[j] >= xlo) & (Y0[j] <= yhi) & (Y1[j] >= ylo) & (Z0[j] <= zhi) & (Z1[j] >= zlo)
                if f:
                    t0 = 0.0
                    t1 = 1.0
                    if not par0:
                        ta = (X0[j] - p0) * r0
                        tb = (X1[j] - p0) * r0
                        t0 = max(t0, min(ta, tb))
                        t1 = min(t1, max(ta, tb))
                    if not par1:
                        ta = (Y0[j] - p1) * r1
                        tb = (Y1[j] - p1) * r1
                        t0 = max(t0, min(ta, tb))
                        t1 = min(t1, max(ta, tb))
                    if not par2:
                        ta = (Z0[j] - p2) * r2
                        tb = (Z1[j] - p2) * r2
                        t0 = max(t0, min(ta, tb))
                        t1 = min(t1, max(ta, tb))
                    if t0 <= t1 + T_EPS:
                        v += max(t1 - t0, 0.0) * pc[_L3] + CONTACT_VIOLATION
        else:
            nc = -1
            for j in range(m):
                if X0[j] - e > xhi:
                    break
                f = (X1[j] + e >= xlo) & (Y0[j] - e <= yhi) & (Y1[j] + e >= ylo) & (Z0[j] <= zhi) & (Z1[j] >= zlo)
                if not f:
                    continue
                if nc < 0:
                    nc = _chords(pc, cv)
                inside = 0.0
                hit = False
                for c in range(nc):
                    t0, t1 = _seg_in_box(cv[c, 0], cv[c, 1], cv[c, 2], cv[c + 1, 0], cv[c + 1, 1], cv[c + 1, 2],
                                         X0[j] - e, Y0[j] - e, Z0[j], X1[j] + e, Y1[j] + e, Z1[j])
                    if t0 <= t1:
                        hit = True
                        inside += (t1 - t0)
                if hit:
                    v += inside * pc[_L3] / nc + CONTACT_VIOLATION
    return v


@numba.njit(cache=True)
def _timed_pieces(pcs, n, tb, tbg, t_start, speed, cv):  # pragma: no cover - compiled
    """Violation of the pieces flown from ``t_start`` at ``speed`` against timed boxes
    (``tbg``: the same grown by the arc margin in x and y)."""
    m = tb.shape[0]
    v = 0.0
    for q in range(n):
        pc = pcs[q]
        ta = t_start + pc[_S0] / speed
        tz = ta + pc[_L3] / speed
        if pc[_KIND] == 0.0:
            for j in range(m):
                hit, g0, g1, tc = _pair(pc[_X0], pc[_Y0], pc[_Z0], pc[_X1], pc[_Y1], pc[_Z1], ta, tz, tb[j])
                if hit:
                    v += (g1 - g0) * pc[_L3] + CONTACT_VIOLATION
            continue
        xlo, xhi, ylo, yhi, zlo, zhi = _arc_box(pc)
        nc = -1
        for j in range(m):
            row = tbg[j]
            t1 = max(ta, row[10])
            t2 = min(tz, row[11])
            if t1 > t2:
                continue
            # the box's bounding box over [t1, t2] (it moves linearly)
            e1 = t1 - row[9]
            e2 = t2 - row[9]
            sx0 = min(row[6] * e1, row[6] * e2)
            sx1 = max(row[6] * e1, row[6] * e2)
            sy0 = min(row[7] * e1, row[7] * e2)
            sy1 = max(row[7] * e1, row[7] * e2)
            sz0 = min(row[8] * e1, row[8] * e2)
            sz1 = max(row[8] * e1, row[8] * e2)
            if row[0] + sx0 > xhi or row[3] + sx1 < xlo or row[1] + sy0 > yhi or row[4] + sy1 < ylo:
                continue
            if row[2] + sz0 > zhi or row[5] + sz1 < zlo:
                continue
            if nc < 0:
                nc = _chords(pc, cv)
            inside = 0.0
            hit_any = False
            for c in range(nc):
                ca = ta + (tz - ta) * (c / nc)
                cb = tz if c == nc - 1 else ta + (tz - ta) * ((c + 1) / nc)
                hit, g0, g1, tc = _pair(cv[c, 0], cv[c, 1], cv[c, 2], cv[c + 1, 0], cv[c + 1, 1], cv[c + 1, 2], ca, cb, row)
                if hit:
                    hit_any = True
                    inside += g1 - g0
            if hit_any:
                v += inside * pc[_L3] / nc + CONTACT_VIOLATION
    return v


@numba.njit(cache=True, error_model="numpy")
def _evaluate(paths, bT, e, lo, hi, k_c, k_d, r, psi0, has_psi, slope, tb, tbg, t_start, speed,
              costs, viol, raw):  # pragma: no cover - compiled
    n = paths.shape[0]
    k = paths.shape[1]
    pcs = np.empty((3 * k, NCOL))
    ws = np.empty((10, k))
    nmax = chord_count(r, _TWO_PI) + 1
    cv = np.empty((nmax + 1, 3))
    for i in range(n):
        P = paths[i]
        bad = False
        for s in range(k):
            if not (P[s, 0] == P[s, 0] and P[s, 1] == P[s, 1] and P[s, 2] == P[s, 2]):
                bad = True
        if bad:
            raw[i] = math.nan
            viol[i] = math.inf
            costs[i] = math.inf
            continue
        np_, c, room, slope_v, start_v = _geometry(P, r, psi0, has_psi, slope, k_c, k_d, pcs, ws)
        v = room + slope_v + start_v + _static(pcs, np_, bT, e, lo, hi, cv)
        if tb.shape[0] > 0:
            v += _timed_pieces(pcs, np_, tb, tbg, t_start, speed, cv)
        raw[i] = c
        viol[i] = v
        costs[i] = c if v == 0.0 else math.inf


def evaluate_flyable(
    paths: np.ndarray,
    boxes: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    k_c: float,
    k_d: float,
    turn_radius: float,
    start_heading: float | None = None,
    max_slope: float | None = None,
    *,
    timed: np.ndarray | None = None,
    t_start: float = 0.0,
    speed: float | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Eq. 1 cost, violation and raw cost of the flown paths of a batch (module notes).

    Parameters
    ----------
    paths : ndarray, shape (N, K, 3), metres
    boxes : ndarray, shape (M, 6)
        Static obstacles (inflated by any clearance), sorted by ``xmin``
        (:func:`planners.collision.sort_boxes`).
    lower, upper : ndarray, shape (3,)
        World bounds.
    k_c, k_d : float
        Eq. 1 gains.
    turn_radius : float, m
    start_heading : float, rad, optional
    max_slope : float, optional
        Default :data:`planners.flyable.DEFAULT_MAX_SLOPE`.
    timed : ndarray, shape (M', 12), optional
        Timed boxes (:data:`planners.timed.TIMED_COLUMNS`), inflated by any clearance.
    t_start : float, s
    speed : float, m/s
        Required with ``timed``.

    Returns
    -------
    costs, violations, raw_costs : ndarray, shape (N,)
    """
    from .flyable import DEFAULT_MAX_SLOPE

    p = np.ascontiguousarray(paths, dtype=np.float64)
    if p.ndim != 3 or p.shape[2] != 3 or p.shape[1] < 2:
        raise ValueError(f"evaluate_flyable: expected paths of shape (N, K, 3) with K >= 2, got {p.shape}")
    bT = np.ascontiguousarray(np.asarray(boxes, dtype=np.float64).reshape(-1, 6).T)
    tb = np.ascontiguousarray(np.zeros((0, 12)) if timed is None else np.asarray(timed, dtype=np.float64).reshape(-1, 12))
    if tb.shape[0] and not (speed is not None and speed > 0):
        raise ValueError("evaluate_flyable: speed (m/s) is required with timed boxes")
    tbg = np.ascontiguousarray(grow_xy(tb, ARC_MARGIN))
    n = p.shape[0]
    costs = np.empty(n)
    viol = np.empty(n)
    raw = np.empty(n)
    _evaluate(
        p, bT, ARC_MARGIN,
        np.ascontiguousarray(lower, dtype=np.float64), np.ascontiguousarray(upper, dtype=np.float64),
        float(k_c), float(k_d), float(turn_radius),
        0.0 if start_heading is None else float(start_heading), start_heading is not None,
        DEFAULT_MAX_SLOPE if max_slope is None else float(max_slope),
        tb, tbg, float(t_start), 1.0 if speed is None else float(speed),
        costs, viol, raw,
    )
    return costs, viol, raw
