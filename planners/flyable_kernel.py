"""The batch cost + violation kernel of flown paths (the hot path with ``turn_radius``).

:meth:`planners.problem.Problem.evaluate` calls :func:`evaluate_flyable` when the problem
has a turn radius. Per path it builds the flown geometry of :func:`planners.flyable.flyable_path`
(the same construction, compiled with numba: fillets, the first turn, stations) and
returns the Eq. 1 cost of the flown path and its violation: room + slope + first turn
(:mod:`planners.flyable`) + bounds + static obstacles + timed obstacles.

Lines are tested exactly, with the slab test of :mod:`planners.collision`.

Arcs: conservative chords
-------------------------
Each arc (a half-fillet, or a quarter at most of the first turn) is split into chords
of angle at most ``D = 2 acos(1 - SAGITTA / r)`` (and ``pi / 2``), parametrised linearly
in angle. A chord has the arc's exact altitude at every parameter (both are linear in it)
and lies horizontally within its sagitta ``r (1 - cos(D / 2)) <= SAGITTA`` of the arc
point at the same parameter (the largest distance, reached at the chord's middle), so an
arc point inside a closed box puts the chord inside the box grown by ``SAGITTA`` in x
and y. The chords are therefore tested against the boxes grown by :data:`ARC_MARGIN` >
``SAGITTA`` in x and y (and by :data:`ROUNDING_SLACK` in every axis): a colliding flight is
never called feasible, and a reported contact means that the arc comes within
``ARC_MARGIN + SAGITTA`` (0.065 m, under the promised 0.1 m) of the box. Broad phase per
station interval: a coarse box that contains its pieces (the two waypoints and the two
fillet middles: a half-fillet lies in the triangle of its middle, its vertex and its
tangent point) against the boxes sorted by ``xmin``, then the oriented rectangle of the
same four points (along the segment and across it); the pieces are built only when a
box is near both, then each piece's exact bounding box (lines) or grown exact bounding
box and circle (arcs) before the slab test of every chord. The world bounds are checked
against the pieces' exact bounding boxes (L1 distance outside); altitude exactly from
the stations.

Time
----
A path is flown at constant ``speed`` from ``t_start``: the time at a point is the 3D arc
length flown to it divided by the speed. On a piece of constant slope the angle (arc)
or the fraction (line) is linear in time, so a chord flown with linear time is within
the sagitta of the UAV at the same time: the same chords against the timed boxes grown
by :data:`ARC_MARGIN` in x and y (the exact box-frame test of :mod:`planners.timed`) are
conservative too. Lines use that test exactly.

Speed
-----
Everything below :func:`_evaluate` (which allocates the work arrays once per batch) is
compiled with ``_nrt=False``: no reference counting of array arguments and views, which
costs an atomic increment and decrement per array per call. The cosine and sine of the
start heading are computed once per batch. ``uavplan bench`` prints the flown rate beside
the polyline one; the rates (with and without reference counting) and a profile of the
swarm row (the per-path geometry of ``_prepare``: hypot, arctangents, the first turn; the
box scan and the piece tests; building pieces; chords) are measured in the README, section
"The shared model" (paragraph "Flyable paths"). The per-path geometry alone costs more than
the whole polyline evaluation of the path, so the 40 % target of the polyline rate is out of
reach on the swarm with results kept bit for bit
(``tests/planners/test_flyable_kernel_reference.py``).

Violation
---------
Per (piece, box) contact: the length of the piece (its chords, for arcs) inside the box
plus :data:`planners.collision.CONTACT_VIOLATION`; plus the room, slope and first-turn
violations of :mod:`planners.flyable` and the L1 distance of the pieces' bounding boxes
outside the world bounds. 0 exactly when the flown path is feasible in this model.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from .broadphase import NO_GRID, REL_MARGIN, BoxGrid, grid_for, query_box, query_segment, slack, sorted_sum, timed_grid_for
from .collision import CONTACT_VIOLATION, T_EPS
from .timed import _pair

__all__ = ["evaluate_flyable", "flown_model", "FlownModel", "ARC_MARGIN", "ROUNDING_SLACK", "SAGITTA", "MAX_CHORD_ANGLE", "chord_count", "max_chord_angle", "grow_xy"]

#: Target horizontal sagitta of the chords that stand for an arc (m).
SAGITTA = 0.025
#: Growth of the boxes in x and y for the chords (m): above the chord-to-arc distance
#: (at most the sagitta) with room for rounding; a false contact needs the arc within
#: ``ARC_MARGIN + SAGITTA < 0.1`` m of a box.
ARC_MARGIN = 0.04
#: Growth of every box in every axis (m) for rounding: the kernel's tangent points and
#: altitudes agree with :func:`planners.flyable.flyable_path` to rounding, not bit for bit,
#: so a face exactly on the flown path is still a contact.
ROUNDING_SLACK = 1e-6
#: Largest chord angle (rad).
MAX_CHORD_ANGLE = math.pi / 2.0
_TWO_PI = 2.0 * math.pi
_TINY = 1e-300
#: tan(pi / 2) in double precision, the largest tan(a / 2) of planners.flyable: turns
#: closer to pi than that get the same tangent length there and here
_TAN_CAP = math.tan(math.pi / 2.0)
_SWEEP_TOL = 1e-9  # as planners.flyable

# piece columns: kind (0 line, 1 arc), ends, arc centre and radius, signed sweep
# (|sweep| <= pi / 2: the first turn is split), horizontal and 3D length, distance flown
# to the start, and the piece's exact bounding box
_KIND, _X0, _Y0, _Z0, _X1, _Y1, _Z1, _CX, _CY, _R, _SW, _LH, _L3, _S0, _BX0, _BX1, _BY0, _BY1, _BZ0, _BZ1 = range(20)
NCOL = 20
_QUARTER = math.pi / 2.0
#: Most pieces of one station interval: the first turn in up to 4 quarter arcs, the
#: second half of a fillet, a line, the first half of the next fillet.
_GROUP_MAX = 7


# Cephes' double-precision arctangent (S. L. Moshier): range reduction to |x| <= 0.66
# and a rational approximation, within about 1 ulp; several times faster than libm's
# atan2 in the compiled loop, where it is the main cost of the fillet geometry.
_ATAN_P = (-8.750608600031904122785e-1, -1.615753718733365076637e1, -7.500855792314704667340e1,
           -1.228866684490136173410e2, -6.485021904942025371773e1)
_ATAN_Q = (2.485846490142306297962e1, 1.650270098316988542046e2, 4.328810604912902668951e2,
           4.853903996359136964868e2, 1.945506571482613964425e2)
_MOREBITS = 6.123233995736765886130e-17
_T3P8 = 2.41421356237309504880


@numba.njit(cache=True, inline="always", error_model="numpy", _nrt=False)
def _atan_pos(x):  # pragma: no cover - compiled
    """arctan(x) for x >= 0 (inf gives pi / 2)."""
    if x > _T3P8:
        y = math.pi / 2.0
        extra = _MOREBITS
        x = -1.0 / x
    elif x <= 0.66:
        y = 0.0
        extra = 0.0
    else:
        y = math.pi / 4.0
        extra = 0.5 * _MOREBITS
        x = (x - 1.0) / (x + 1.0)
    z = x * x
    num = (((_ATAN_P[0] * z + _ATAN_P[1]) * z + _ATAN_P[2]) * z + _ATAN_P[3]) * z + _ATAN_P[4]
    den = ((((z + _ATAN_Q[0]) * z + _ATAN_Q[1]) * z + _ATAN_Q[2]) * z + _ATAN_Q[3]) * z + _ATAN_Q[4]
    return y + ((x * (z * num / den) + x) + extra)


@numba.njit(cache=True, inline="always", error_model="numpy", _nrt=False)
def atan_half_turn(sa, dt):  # pragma: no cover - compiled
    """The angle atan2(sa, dt) in [0, pi] for sa >= 0 (the fast arctangent)."""
    if dt > 0.0:
        return _atan_pos(sa / dt)
    if dt == 0.0:
        return math.pi / 2.0 if sa > 0.0 else 0.0
    return math.pi - _atan_pos(sa / -dt)


def grow_xy(boxes: np.ndarray, margin: float) -> np.ndarray:
    """Boxes (M, 6) or timed boxes (M, 12) grown by ``margin`` in x and y only."""
    b = np.array(boxes, dtype=np.float64, copy=True)
    b[:, [0, 1]] -= margin
    b[:, [3, 4]] += margin
    return b


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def max_chord_angle(radius):  # pragma: no cover - compiled
    """Largest chord angle (rad) of an arc of ``radius``: sagitta :data:`SAGITTA`, at most
    :data:`MAX_CHORD_ANGLE`."""
    ratio = 1.0 - SAGITTA / radius
    return MAX_CHORD_ANGLE if ratio <= math.cos(MAX_CHORD_ANGLE / 2.0) else 2.0 * math.acos(ratio)


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def chord_count(radius, sweep_abs):  # pragma: no cover - compiled
    """Number of equal chords for an arc of ``radius`` and unsigned ``sweep_abs``."""
    if sweep_abs <= 0.0:
        return 1
    return max(1, int(math.ceil(sweep_abs / max_chord_angle(radius))))


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def _start_turn(x0, y0, x1, y1, psi0, cp, sp, r):  # pragma: no cover - compiled
    """As planners.flyable._start_turn: (side, cx, cy, sweep, qx, qy, violation);
    ``cp``, ``sp`` are cos and sin of ``psi0`` (computed once per batch)."""
    best = math.inf
    b_side = 0
    b_cx = 0.0
    b_cy = 0.0
    b_sw = 0.0
    b_theta = 0.0
    gap = math.inf
    if x1 == x0 and y1 == y0:  # nothing to turn toward: no first turn
        return 1, x0, y0, 0.0, x0, y0, 0.0
    for side in (1, -1):
        cx = x0 + side * r * (-sp)
        cy = y0 + side * r * cp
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
        total = r * sweep + tl
        if total < best:
            best = total
            b_side = side
            b_cx = cx
            b_cy = cy
            b_sw = sweep
            b_theta = psi0 + side * sweep - side * (math.pi / 2.0)
    if b_side == 0:
        return 0, 0.0, 0.0, 0.0, x0, y0, gap
    return b_side, b_cx, b_cy, b_sw, b_cx + r * math.cos(b_theta), b_cy + r * math.sin(b_theta), 0.0


@numba.njit(cache=True, inline="always", error_model="numpy", _nrt=False)
def _put_line(out, n, ax, ay, bx, by, lh):  # pragma: no cover - compiled
    out[n, _KIND] = 0.0
    out[n, _X0] = ax
    out[n, _Y0] = ay
    out[n, _X1] = bx
    out[n, _Y1] = by
    out[n, _CX] = math.nan
    out[n, _CY] = math.nan
    out[n, _R] = math.inf
    out[n, _SW] = 0.0
    out[n, _LH] = lh
    out[n, _BX0] = min(ax, bx)
    out[n, _BX1] = max(ax, bx)
    out[n, _BY0] = min(ay, by)
    out[n, _BY1] = max(ay, by)
    return n + 1


@numba.njit(cache=True, inline="always", error_model="numpy", _nrt=False)
def _put_arc(out, n, ax, ay, bx, by, cx, cy, r, sw):  # pragma: no cover - compiled
    out[n, _KIND] = 1.0
    out[n, _X0] = ax
    out[n, _Y0] = ay
    out[n, _X1] = bx
    out[n, _Y1] = by
    out[n, _CX] = cx
    out[n, _CY] = cy
    out[n, _R] = r
    out[n, _SW] = sw
    out[n, _LH] = r * abs(sw)
    # exact bounding box: an axis direction lies strictly inside the arc when it is on the
    # turning side of the start radius and before the end radius (the sweep is below pi)
    xlo = min(ax, bx)
    xhi = max(ax, bx)
    ylo = min(ay, by)
    yhi = max(ay, by)
    s = 1.0 if sw >= 0.0 else -1.0
    vx = ax - cx
    vy = ay - cy
    wx = bx - cx
    wy = by - cy
    if s * -vy > 0.0 and s * wy > 0.0:  # +x
        xhi = max(xhi, cx + r)
    if s * vy > 0.0 and s * -wy > 0.0:  # -x
        xlo = min(xlo, cx - r)
    if s * vx > 0.0 and s * -wx > 0.0:  # +y
        yhi = max(yhi, cy + r)
    if s * -vx > 0.0 and s * wx > 0.0:  # -y
        ylo = min(ylo, cy - r)
    out[n, _BX0] = xlo
    out[n, _BX1] = xhi
    out[n, _BY0] = ylo
    out[n, _BY1] = yhi
    return n + 1


# columns of the per-interval coarse geometry ``gc``: bounding box (x, y, z ranges), then
# an oriented rectangle that holds the interval's pieces: reference point, direction of
# the segment, and the ranges along it and across it
_GX0, _GX1, _GY0, _GY1, _GZ0, _GZ1, _GRX, _GRY, _GUX, _GUY, _GA0, _GA1, _GO0, _GO1 = range(14)
_GC_COLS = 14
#: Relative widening of the oriented rectangle for rounding (of the pieces' points and
#: of the box centres): far above the ~1e-16 relative error of either.
_STRIP_TOL = 1e-9


@numba.njit(cache=True, inline="always", error_model="numpy", _nrt=False)
def _put_strip(gc, j, rx, ry, ux, uy, x1, y1, x2, y2, x3, y3, size):  # pragma: no cover - compiled
    """The oriented rectangle of interval ``j``: the pieces lie in the convex hull of the
    segment's start ``(rx, ry)``, its end ``(x1, y1)`` and the two fillet middles (each
    half-fillet lies in the triangle of its middle, its vertex and its tangent point), so
    in the ranges of their projections on the direction ``u`` and on its normal."""
    a1 = ux * (x1 - rx) + uy * (y1 - ry)
    a2 = ux * (x2 - rx) + uy * (y2 - ry)
    a3 = ux * (x3 - rx) + uy * (y3 - ry)
    o1 = ux * (y1 - ry) - uy * (x1 - rx)
    o2 = ux * (y2 - ry) - uy * (x2 - rx)
    o3 = ux * (y3 - ry) - uy * (x3 - rx)
    tol = 1e-6 + _STRIP_TOL * (abs(rx) + abs(ry) + size)
    gc[j, _GRX] = rx
    gc[j, _GRY] = ry
    gc[j, _GUX] = ux
    gc[j, _GUY] = uy
    gc[j, _GA0] = min(min(0.0, a1), min(a2, a3)) - tol
    gc[j, _GA1] = max(max(0.0, a1), max(a2, a3)) + tol
    gc[j, _GO0] = min(min(0.0, o1), min(o2, o3)) - tol
    gc[j, _GO1] = max(max(0.0, o1), max(o2, o3)) + tol


@numba.njit(cache=True, inline="always", error_model="numpy", _nrt=False)
def _off_strip(gc, g, bx0, by0, bx1, by1, e):  # pragma: no cover - compiled
    """Whether the box (grown by ``e`` in x and y) misses the oriented rectangle of
    interval ``g`` (then no piece of the interval can meet it)."""
    cx = 0.5 * (bx0 + bx1) - gc[g, _GRX]
    cy = 0.5 * (by0 + by1) - gc[g, _GRY]
    hx = 0.5 * (bx1 - bx0) + e
    hy = 0.5 * (by1 - by0) + e
    ux = gc[g, _GUX]
    uy = gc[g, _GUY]
    ac = ux * cx + uy * cy
    ra = abs(ux) * hx + abs(uy) * hy
    oc = ux * cy - uy * cx
    ro = abs(uy) * hx + abs(ux) * hy
    return (ac - ra > gc[g, _GA1]) | (ac + ra < gc[g, _GA0]) | (oc - ro > gc[g, _GO1]) | (oc + ro < gc[g, _GO0])


# rows of the per-vertex / per-interval work array
_L, _UX, _UY, _ANG, _SGN, _TH, _T, _FIT, _TF, _RF, _MID, _MX, _MY, _FCX, _FCY, _DS, _DZ, _S, _STR = range(19)
_WS_ROWS = 19


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def _prepare(P, r, psi0, cp, sp, has_psi, slope, k_c, k_d, ws, st, gc):  # pragma: no cover - compiled
    """Everything but the pieces: per vertex the fillet (turn, tangent length, radius,
    middle), per station interval its horizontal length, climb, 3D length, the distance
    flown to its start and a coarse bounding box ``gc`` that contains its pieces (the
    two waypoints and the two fillet middles: a half-fillet lies in the triangle of its
    middle, its vertex and its tangent point). ``st`` receives the first turn: side,
    sweep, centre, tangent point. Returns (raw cost, room, slope, start violations)."""
    k = P.shape[0]
    qx = P[0, 0]
    qy = P[0, 1]
    fx = 1.0
    fy = 0.0
    start_v = 0.0
    st[0] = 0.0
    st[1] = 0.0
    if has_psi:
        fx = cp
        fy = sp
        side, cx, cy, sw, sqx, sqy, start_v = _start_turn(P[0, 0], P[0, 1], P[1, 0], P[1, 1], psi0, cp, sp, r)
        if side != 0:
            qx = sqx
            qy = sqy
            st[0] = side
            st[1] = sw
            st[2] = cx
            st[3] = cy
    st[4] = qx
    st[5] = qy
    # segment directions; a zero-length segment inherits its neighbour's
    first = -1
    for j in range(k - 1):
        dx = P[j + 1, 0] - (qx if j == 0 else P[j, 0])
        dy = P[j + 1, 1] - (qy if j == 0 else P[j, 1])
        ws[_L, j] = math.hypot(dx, dy)  # no underflow of tiny segments (as planners.flyable)
        if ws[_L, j] > 0.0:
            ws[_UX, j] = dx / ws[_L, j]
            ws[_UY, j] = dy / ws[_L, j]
            if first < 0:
                first = j
    if first < 0:
        for j in range(k - 1):
            ws[_UX, j] = fx
            ws[_UY, j] = fy
    else:
        for j in range(first):
            ws[_UX, j] = ws[_UX, first]
            ws[_UY, j] = ws[_UY, first]
        for j in range(first + 1, k - 1):
            if not ws[_L, j] > 0.0:
                ws[_UX, j] = ws[_UX, j - 1]
                ws[_UY, j] = ws[_UY, j - 1]
    # turn angles; tan(a / 2) from the cross and dot products (stable on both sides)
    for i in (0, k - 1):
        ws[_ANG, i] = 0.0
        ws[_TH, i] = 0.0
        ws[_T, i] = 0.0
        ws[_TF, i] = 0.0
        ws[_RF, i] = 0.0
        ws[_MX, i] = P[i, 0]
        ws[_MY, i] = P[i, 1]
    for i in range(1, k - 1):
        cr = ws[_UX, i - 1] * ws[_UY, i] - ws[_UY, i - 1] * ws[_UX, i]
        dt = ws[_UX, i - 1] * ws[_UX, i] + ws[_UY, i - 1] * ws[_UY, i]
        sa = abs(cr)
        ws[_ANG, i] = atan_half_turn(sa, dt)
        ws[_SGN, i] = -1.0 if cr < 0 else 1.0
        if dt >= 0.0:
            h = sa / (1.0 + dt)
        elif sa > 0.0:
            h = (1.0 - dt) / sa
        else:
            h = _TAN_CAP  # an exact reversal
        ws[_TH, i] = min(h, _TAN_CAP)
        ws[_T, i] = r * ws[_TH, i]
    room = 0.0
    for j in range(k - 1):
        need = ws[_T, j] + ws[_T, j + 1]
        room += min(max(need - ws[_L, j], 0.0), ws[_L, j] + r)
        ws[_FIT, j] = ws[_L, j] / need if need > ws[_L, j] else 1.0
    for i in range(1, k - 1):
        # a fillet without room is scaled down: tangent length t * fit, radius r * fit
        ws[_RF, i] = r * min(ws[_FIT, i - 1], ws[_FIT, i])
        ws[_TF, i] = ws[_RF, i] * ws[_TH, i]
        if ws[_TH, i] > 0.0 and ws[_RF, i] * ws[_ANG, i] > 0.0:
            ws[_MID, i] = 1.0 / math.sqrt(1.0 + ws[_TH, i] * ws[_TH, i])  # |middle - centre| / |vertex - centre|
            s = ws[_SGN, i]
            cx = P[i, 0] - ws[_TF, i] * ws[_UX, i - 1] - s * ws[_RF, i] * ws[_UY, i - 1]
            cy = P[i, 1] - ws[_TF, i] * ws[_UY, i - 1] + s * ws[_RF, i] * ws[_UX, i - 1]
            ws[_MX, i] = cx + (P[i, 0] - cx) * ws[_MID, i]
            ws[_MY, i] = cy + (P[i, 1] - cy) * ws[_MID, i]
            ws[_FCX, i] = cx  # the fillet's centre, for _emit
            ws[_FCY, i] = cy
        else:
            ws[_ANG, i] = 0.0  # no fillet
            ws[_MX, i] = P[i, 0]
            ws[_MY, i] = P[i, 1]
    # station intervals
    cost = 0.0
    slope_v = 0.0
    flown = 0.0
    for j in range(k - 1):
        i = j + 1
        ds = max(ws[_L, j] - ws[_TF, j] - ws[_TF, i], 0.0) + 0.5 * (ws[_RF, j] * ws[_ANG, j] + ws[_RF, i] * ws[_ANG, i])
        gx0 = min(min(P[j, 0], P[i, 0]), min(ws[_MX, j], ws[_MX, i]))
        gx1 = max(max(P[j, 0], P[i, 0]), max(ws[_MX, j], ws[_MX, i]))
        gy0 = min(min(P[j, 1], P[i, 1]), min(ws[_MY, j], ws[_MY, i]))
        gy1 = max(max(P[j, 1], P[i, 1]), max(ws[_MY, j], ws[_MY, i]))
        if j == 0 and st[1] > 0.0:
            ds += r * st[1]
            gx0 = min(gx0, st[2] - r)
            gx1 = max(gx1, st[2] + r)
            gy0 = min(gy0, st[3] - r)
            gy1 = max(gy1, st[3] + r)
        gc[j, 0] = gx0
        gc[j, 1] = gx1
        gc[j, 2] = gy0
        gc[j, 3] = gy1
        gc[j, 4] = min(P[j, 2], P[i, 2])
        gc[j, 5] = max(P[j, 2], P[i, 2])
        if j == 0 and st[1] > 0.0:  # the first turn's arcs leave the segment's strip
            gc[j, _GA0] = -math.inf
            gc[j, _GA1] = math.inf
            gc[j, _GO0] = -math.inf
            gc[j, _GO1] = math.inf
        else:
            _put_strip(gc, j, st[4] if j == 0 else P[j, 0], st[5] if j == 0 else P[j, 1], ws[_UX, j], ws[_UY, j],
                       P[i, 0], P[i, 1], ws[_MX, j], ws[_MY, j], ws[_MX, i], ws[_MY, i], ws[_L, j] + r)
        dz = P[i, 2] - P[j, 2]
        seg = math.sqrt(ds * ds + dz * dz)
        ws[_DS, j] = ds
        ws[_DZ, j] = dz
        ws[_S, j] = flown
        ws[_STR, j] = seg / ds if ds > 0.0 else 0.0  # 3D length per horizontal metre
        flown += seg
        if dz > 0.0:
            cost += seg + k_c * dz
        else:
            cost += seg + k_d * dz
        slope_v += max(abs(dz) - slope * ds, 0.0)
    return cost, room, slope_v, start_v


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def _emit(P, j, r, psi0, ws, st, out):  # pragma: no cover - compiled
    """The pieces of station interval ``j`` into ``out`` (at most ``_GROUP_MAX``), with
    altitude, 3D length, distance flown to their start and exact bounding boxes;
    returns their count."""
    k = P.shape[0]
    i = j + 1
    n = 0
    qx = st[4]
    qy = st[5]
    if j == 0 and st[1] > 0.0:  # the first turn, in quarter arcs at most
        side = st[0]
        sw = st[1]
        m = int(math.ceil(sw / _QUARTER))
        sub = sw / m
        theta0 = psi0 - side * _QUARTER
        px = P[0, 0]
        py = P[0, 1]
        for c in range(1, m + 1):
            if c == m:
                ex = qx
                ey = qy
            else:
                a = theta0 + side * sub * c
                ex = st[2] + r * math.cos(a)
                ey = st[3] + r * math.sin(a)
            n = _put_arc(out, n, px, py, ex, ey, st[2], st[3], r, side * sub)
            px = ex
            py = ey
    ax = qx if j == 0 else P[j, 0] + ws[_TF, j] * ws[_UX, j]
    ay = qy if j == 0 else P[j, 1] + ws[_TF, j] * ws[_UY, j]
    bx = P[i, 0] - ws[_TF, i] * ws[_UX, j]
    by = P[i, 1] - ws[_TF, i] * ws[_UY, j]
    if ws[_ANG, j] > 0.0:  # second half of fillet j (ang is 0 at the start)
        s = ws[_SGN, j]
        n = _put_arc(out, n, ws[_MX, j], ws[_MY, j], ax, ay, ws[_FCX, j], ws[_FCY, j], ws[_RF, j], s * ws[_ANG, j] / 2.0)
    lh = max(ws[_L, j] - ws[_TF, j] - ws[_TF, i], 0.0)  # along u_j (segment 0 starts at q)
    dz = ws[_DZ, j]
    if lh > 0.0 or (n == 0 and not ws[_ANG, i] > 0.0 and dz != 0.0):
        n = _put_line(out, n, ax, ay, bx, by, lh)
    if ws[_ANG, i] > 0.0:  # first half of fillet i (ang is 0 at the goal)
        s = ws[_SGN, i]
        n = _put_arc(out, n, bx, by, ws[_MX, i], ws[_MY, i], ws[_FCX, i], ws[_FCY, i], ws[_RF, i], s * ws[_ANG, i] / 2.0)
    # altitude linear in horizontal arc length over the interval
    ds = ws[_DS, j]
    inv = 1.0 / ds if ds > 0.0 else 0.0
    stretch = ws[_STR, j]
    acc = 0.0
    flown = ws[_S, j]
    for m in range(n):
        f0 = acc * inv
        acc += out[m, _LH]
        f1 = acc * inv if ds > 0.0 else 1.0
        z0 = P[j, 2] + f0 * dz
        z1 = P[i, 2] if f1 >= 1.0 or m == n - 1 else P[j, 2] + f1 * dz
        out[m, _Z0] = z0
        out[m, _Z1] = z1
        out[m, _BZ0] = min(z0, z1)
        out[m, _BZ1] = max(z0, z1)
        l3 = out[m, _LH] * stretch if ds > 0.0 else abs(z1 - z0)
        out[m, _L3] = l3
        out[m, _S0] = flown
        flown += l3
    return n


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def _chords(pc, cv, r, d_r, cs_r, sn_r):  # pragma: no cover - compiled
    """Chord vertices of an arc piece into ``cv`` (n + 1, 4: x, y, z, fraction of the piece),
    by rotating the start radius; returns n. An arc of radius ``r`` (the common case) gets
    chords of angle ``d_r`` (cosine ``cs_r``, sine ``sn_r``) and a shorter last one; any
    other radius ``n`` equal chords."""
    w = abs(pc[_SW])
    if pc[_R] == r:
        n = max(1, int(math.ceil(w / d_r)))
        step = d_r
        cs = cs_r
        sn = sn_r if pc[_SW] >= 0.0 else -sn_r
    else:
        n = chord_count(pc[_R], w)
        step = w / n
        cs = math.cos(step)
        sn = math.sin(step) if pc[_SW] >= 0.0 else -math.sin(step)
    vx = pc[_X0] - pc[_CX]
    vy = pc[_Y0] - pc[_CY]
    dz = pc[_Z1] - pc[_Z0]
    cv[0, 0] = pc[_X0]
    cv[0, 1] = pc[_Y0]
    cv[0, 2] = pc[_Z0]
    cv[0, 3] = 0.0
    for c in range(1, n):
        vx, vy = cs * vx - sn * vy, sn * vx + cs * vy
        f = c * step / w
        cv[c, 0] = pc[_CX] + vx
        cv[c, 1] = pc[_CY] + vy
        cv[c, 2] = pc[_Z0] + f * dz
        cv[c, 3] = f
    cv[n, 0] = pc[_X1]
    cv[n, 1] = pc[_Y1]
    cv[n, 2] = pc[_Z1]
    cv[n, 3] = 1.0
    return n


@numba.njit(cache=True, inline="always", error_model="numpy", _nrt=False)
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


@numba.njit(cache=True, inline="always", error_model="numpy", _nrt=False)
def _seg_in_box(x0, y0, z0, x1, y1, z1, bx0, by0, bz0, bx1, by1, bz1):  # pragma: no cover - compiled
    """Slab clip of a segment against a closed box: (t0, t1), empty when t0 > t1."""
    t0, t1 = _clip(x0, x1 - x0, bx0, bx1, 0.0, 1.0)
    if t0 <= t1:
        t0, t1 = _clip(y0, y1 - y0, by0, by1, t0, t1)
    if t0 <= t1:
        t0, t1 = _clip(z0, z1 - z0, bz0, bz1, t0, t1)
    return t0, t1


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def _line_box(pc, bx0, by0, bz0, bx1, by1, bz1):  # pragma: no cover - compiled
    """Violation of a line piece against one closed box (the exact slab test)."""
    p0 = pc[_X0]
    p1 = pc[_Y0]
    p2 = pc[_Z0]
    d0 = pc[_X1] - p0
    d1 = pc[_Y1] - p1
    d2 = pc[_Z1] - p2
    t0 = 0.0
    t1 = 1.0
    # an axis whose reciprocal would overflow (|d| subnormal) is left to the bounding-box
    # overlap already checked, as an axis of no motion (0 * inf would be NaN)
    if abs(d0) >= _TINY:
        r0 = 1.0 / d0
        ta = (bx0 - p0) * r0
        tb = (bx1 - p0) * r0
        t0 = max(t0, min(ta, tb))
        t1 = min(t1, max(ta, tb))
    if abs(d1) >= _TINY:
        r1 = 1.0 / d1
        ta = (by0 - p1) * r1
        tb = (by1 - p1) * r1
        t0 = max(t0, min(ta, tb))
        t1 = min(t1, max(ta, tb))
    if abs(d2) >= _TINY:
        r2 = 1.0 / d2
        ta = (bz0 - p2) * r2
        tb = (bz1 - p2) * r2
        t0 = max(t0, min(ta, tb))
        t1 = min(t1, max(ta, tb))
    if t0 <= t1 + T_EPS:
        return max(t1 - t0, 0.0) * pc[_L3] + CONTACT_VIOLATION
    return 0.0


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def _arc_chords_box(cv, nc, l3, bx0, by0, bz0, bx1, by1, bz1):  # pragma: no cover - compiled
    """Violation of an arc's chords against one closed (already grown) box: chords with
    both ends inside count whole, chords whose bounding box misses it are skipped, the
    rest are clipped by the slab test."""
    inside = 0.0
    hit = False
    for c in range(nc):
        x0 = cv[c, 0]
        y0 = cv[c, 1]
        z0 = cv[c, 2]
        x1 = cv[c + 1, 0]
        y1 = cv[c + 1, 1]
        z1 = cv[c + 1, 2]
        if (min(x0, x1) > bx1) | (max(x0, x1) < bx0) | (min(y0, y1) > by1) | (max(y0, y1) < by0) | (
                min(z0, z1) > bz1) | (max(z0, z1) < bz0):
            continue
        if ((x0 >= bx0) & (x0 <= bx1) & (y0 >= by0) & (y0 <= by1) & (z0 >= bz0) & (z0 <= bz1) & (x1 >= bx0)
                & (x1 <= bx1) & (y1 >= by0) & (y1 <= by1) & (z1 >= bz0) & (z1 <= bz1)):
            t0 = 0.0
            t1 = 1.0
        else:
            t0, t1 = _seg_in_box(x0, y0, z0, x1, y1, z1, bx0, by0, bz0, bx1, by1, bz1)
        if t0 <= t1:
            hit = True
            inside += (t1 - t0) * (cv[c + 1, 3] - cv[c, 3])
    if hit:
        return inside * l3 + CONTACT_VIOLATION
    return 0.0


@numba.njit(cache=True, inline="always", error_model="numpy", _nrt=False)
def _misses_circle(pc, bx0, by0, bx1, by1):  # pragma: no cover - compiled
    """Whether the box's footprint lies wholly outside or wholly inside the arc's circle
    (with the rounding slack): then the arc cannot meet the box."""
    cx = pc[_CX]
    cy = pc[_CY]
    r = pc[_R]
    nx = min(max(cx, bx0), bx1) - cx
    ny = min(max(cy, by0), by1) - cy
    if nx * nx + ny * ny > (r + ROUNDING_SLACK) * (r + ROUNDING_SLACK):
        return True
    fx = max(abs(bx0 - cx), abs(bx1 - cx))
    fy = max(abs(by0 - cy), abs(by1 - cy))
    rin = r - ROUNDING_SLACK
    return rin > 0.0 and fx * fx + fy * fy < rin * rin


@numba.njit(cache=True, inline="always", error_model="numpy", _nrt=False)
def _box_pieces(gp, n, bx0, by0, bz0, bx1, by1, bz1, e, cv, ncv, r, d_r, cs_r, sn_r):  # pragma: no cover - compiled
    """Violation of the pieces ``gp[:n]`` against one closed box (chords of arcs against
    the box grown by ``e`` in x and y)."""
    v = 0.0
    for q in range(n):
        pc = gp[q]
        if pc[_KIND] == 0.0:
            if (bx0 <= pc[_BX1]) & (bx1 >= pc[_BX0]) & (by0 <= pc[_BY1]) & (by1 >= pc[_BY0]) & (
                    bz0 <= pc[_BZ1]) & (bz1 >= pc[_BZ0]):
                v += _line_box(pc, bx0, by0, bz0, bx1, by1, bz1)
        elif (bx0 - e <= pc[_BX1]) & (bx1 + e >= pc[_BX0]) & (by0 - e <= pc[_BY1]) & (by1 + e >= pc[_BY0]) & (
                bz0 <= pc[_BZ1]) & (bz1 >= pc[_BZ0]):
            if _misses_circle(pc, bx0, by0, bx1, by1):
                continue
            if ncv[q] < 0:
                ncv[q] = _chords(pc, cv[q], r, d_r, cs_r, sn_r)
            v += _arc_chords_box(cv[q], ncv[q], pc[_L3], bx0 - e, by0 - e, bz0, bx1 + e, by1 + e, bz1)
    return v


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def _timed_box_pieces(gp, n, row, grown, t_start, speed, cv, ncv, r, d_r, cs_r, sn_r):  # pragma: no cover - compiled
    """Violation of the pieces ``gp[:n]`` flown from ``t_start`` at ``speed`` against one
    timed box (lines exactly; arcs' chords, flown in the arc's time, against ``grown``)."""
    v = 0.0
    for q in range(n):
        pc = gp[q]
        ta = t_start + pc[_S0] / speed
        tz = ta + pc[_L3] / speed
        if pc[_KIND] == 0.0:
            hit, g0, g1, tc = _pair(pc[_X0], pc[_Y0], pc[_Z0], pc[_X1], pc[_Y1], pc[_Z1], ta, tz, row)
            if hit:
                v += (g1 - g0) * pc[_L3] + CONTACT_VIOLATION
            continue
        t1 = max(ta, grown[10])
        t2 = min(tz, grown[11])
        if t1 > t2 or not _sweeps_over(grown, t1, t2, pc[_BX0], pc[_BX1], pc[_BY0], pc[_BY1], pc[_BZ0], pc[_BZ1]):
            continue
        if ncv[q] < 0:
            ncv[q] = _chords(pc, cv[q], r, d_r, cs_r, sn_r)
        nc = ncv[q]
        inside = 0.0
        hit_any = False
        for c in range(nc):
            ca = ta + (tz - ta) * cv[q, c, 3]
            cb = tz if c == nc - 1 else ta + (tz - ta) * cv[q, c + 1, 3]
            hit, g0, g1, tc = _pair(cv[q, c, 0], cv[q, c, 1], cv[q, c, 2], cv[q, c + 1, 0], cv[q, c + 1, 1],
                                    cv[q, c + 1, 2], ca, cb, grown)
            if hit:
                hit_any = True
                inside += (g1 - g0) * (cv[q, c + 1, 3] - cv[q, c, 3])
        if hit_any:
            v += inside * pc[_L3] + CONTACT_VIOLATION
    return v


@numba.njit(cache=True, inline="always", error_model="numpy", _nrt=False)
def _sweeps_over(row, t1, t2, xlo, xhi, ylo, yhi, zlo, zhi):  # pragma: no cover - compiled
    """Whether the timed box, over ``[t1, t2]`` (it moves linearly), meets the bounding box."""
    e1 = t1 - row[9]
    e2 = t2 - row[9]
    if row[0] + min(row[6] * e1, row[6] * e2) > xhi or row[3] + max(row[6] * e1, row[6] * e2) < xlo:
        return False
    if row[1] + min(row[7] * e1, row[7] * e2) > yhi or row[4] + max(row[7] * e1, row[7] * e2) < ylo:
        return False
    return not (row[2] + min(row[8] * e1, row[8] * e2) > zhi or row[5] + max(row[8] * e1, row[8] * e2) < zlo)


@numba.njit(cache=True, inline="always", error_model="numpy", _nrt=False)
def _pieces_once(n, P, g, r, psi0, ws, st, gp, ncv):  # pragma: no cover - compiled
    """The pieces of station interval ``g`` built into ``gp`` unless already (``n >= 0``),
    their chords marked not yet built; the piece count."""
    if n < 0:
        n = _emit(P, g, r, psi0, ws, st, gp)
        for q in range(n):
            ncv[q] = -1
    return n


@numba.njit(cache=True, inline="always", error_model="numpy", _nrt=False)
def _query_interval(grid, scratch, e, gx0, gx1, gy0, gy1, gz0, gz1, P, g, ws, st):  # pragma: no cover - compiled
    """Candidates of station interval ``g`` (coarse box ``g*``) for boxes grown by ``e`` in
    x and y (and the rounding slack): its pieces lie in the hull of its two waypoints and
    their fillet middles, so within ``max |middle - waypoint|`` of the segment between the
    waypoints, which is looked up along the segment; the first turn's interval by its box."""
    stamp, cand, hit_j, hit_v, tags = scratch
    tags[0] += 1
    mu = slack(grid, gx0, gx1, gy0, gy1) + REL_MARGIN * (abs(gz0) + abs(gz1)) + ROUNDING_SLACK
    x0 = gx0 - e - mu
    x1 = gx1 + e + mu
    y0 = gy0 - e - mu
    y1 = gy1 + e + mu
    if g == 0 and st[1] > 0.0:
        return query_box(grid, x0, x1, y0, y1, gz0 - mu, gz1 + mu, stamp, tags[0], cand)
    i = g + 1
    dev = max(max(abs(ws[_MX, g] - P[g, 0]), abs(ws[_MY, g] - P[g, 1])),
              max(abs(ws[_MX, i] - P[i, 0]), abs(ws[_MY, i] - P[i, 1])))
    return query_segment(grid, P[g, 0], P[g, 1], P[i, 0], P[i, 1], dev + e + mu, x0, x1, y0, y1, gz0 - mu, gz1 + mu,
                         stamp, tags[0], cand)


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def _near_boxes(grid, scratch, bT, e, gx0, gx1, gy0, gy1, gz0, gz1, P, g, r, psi0, ws, st, gp, n, cv, ncv, d_r, cs_r,
                sn_r, v):  # pragma: no cover - compiled
    """The static box loop of :func:`_collide` over the grid's candidates near the coarse
    box (:mod:`planners.broadphase`; the grid indexes the boxes before the rounding
    slack): the same tests, the contacts added to ``v`` in box order. Returns (pieces, v)."""
    stamp, cand, hit_j, hit_v, tags = scratch
    X0 = bT[0]
    Y0 = bT[1]
    Z0 = bT[2]
    X1 = bT[3]
    Y1 = bT[4]
    Z1 = bT[5]
    nc = _query_interval(grid, scratch, e, gx0, gx1, gy0, gy1, gz0, gz1, P, g, ws, st)
    nh = 0
    for a in range(nc):
        j = grid[2][cand[a]]
        f = (X0[j] - e <= gx1) & (X1[j] + e >= gx0) & (Y0[j] - e <= gy1) & (Y1[j] + e >= gy0) & (Z0[j] <= gz1) & (
            Z1[j] >= gz0)
        if not f:
            continue
        n = _pieces_once(n, P, g, r, psi0, ws, st, gp, ncv)
        w = _box_pieces(gp, n, X0[j], Y0[j], Z0[j], X1[j], Y1[j], Z1[j], e, cv, ncv, r, d_r, cs_r, sn_r)
        if w != 0.0:
            hit_j[nh] = j
            hit_v[nh] = w
            nh += 1
    return n, sorted_sum(v, hit_j, hit_v, nh)


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def _near_timed(grid, scratch, tb, tbg, ta, tz, gx0, gx1, gy0, gy1, gz0, gz1, P, g, r, psi0, ws, st, gp, n, t_start,
                speed, cv, ncv, d_r, cs_r, sn_r, v):  # pragma: no cover - compiled
    """The timed box loop of :func:`_collide` over the grid's candidates (swept extents
    near the coarse box, grown as ``tbg``), as :func:`_near_boxes`."""
    stamp, cand, hit_j, hit_v, tags = scratch
    nc = _query_interval(grid, scratch, ARC_MARGIN, gx0, gx1, gy0, gy1, gz0, gz1, P, g, ws, st)
    nh = 0
    for a in range(nc):
        j = grid[2][cand[a]]
        row = tbg[j]
        t1 = max(ta, row[10])
        t2 = min(tz, row[11])
        if t1 > t2 or not _sweeps_over(row, t1, t2, gx0, gx1, gy0, gy1, gz0, gz1):
            continue
        n = _pieces_once(n, P, g, r, psi0, ws, st, gp, ncv)
        w = _timed_box_pieces(gp, n, tb[j], row, t_start, speed, cv, ncv, r, d_r, cs_r, sn_r)
        if w != 0.0:
            hit_j[nh] = j
            hit_v[nh] = w
            nh += 1
    return n, sorted_sum(v, hit_j, hit_v, nh)


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def _collide(P, r, psi0, ws, st, gc, bT, e, lo, hi, tb, tbg, t_start, speed, gp, cv, ncv, d_r, cs_r, sn_r,
             grid, tgrid, scratch):  # pragma: no cover - compiled
    """Bounds, static and timed violation of one prepared path. Per station interval:
    its coarse box against the bounds and the boxes (one scan of the boxes sorted by
    ``xmin``, or the candidates of a grid, :func:`_near_boxes`); the pieces are built
    only when something is near."""
    k = P.shape[0]
    m = bT.shape[1]
    mt = tb.shape[0]
    X0 = bT[0]
    Y0 = bT[1]
    Z0 = bT[2]
    X1 = bT[3]
    Y1 = bT[4]
    Z1 = bT[5]
    v = 0.0
    any_piece = False
    for g in range(k - 1):
        gx0 = gc[g, 0]
        gx1 = gc[g, 1]
        gy0 = gc[g, 2]
        gy1 = gc[g, 3]
        gz0 = gc[g, 4]
        gz1 = gc[g, 5]
        n = -1
        # bounds: the altitude range of the interval is exact (z is linear between
        # stations); x and y from the pieces' exact boxes when the coarse box leaves them
        v += max(lo[2] - gz0, 0.0) + max(gz1 - hi[2], 0.0)
        if gx0 < lo[0] or gx1 > hi[0] or gy0 < lo[1] or gy1 > hi[1]:
            n = _emit(P, g, r, psi0, ws, st, gp)
            ex0 = math.inf
            ex1 = -math.inf
            ey0 = math.inf
            ey1 = -math.inf
            for q in range(n):
                ncv[q] = -1
                ex0 = min(ex0, gp[q, _BX0])
                ex1 = max(ex1, gp[q, _BX1])
                ey0 = min(ey0, gp[q, _BY0])
                ey1 = max(ey1, gp[q, _BY1])
            if n > 0:
                v += max(lo[0] - ex0, 0.0) + max(ex1 - hi[0], 0.0) + max(lo[1] - ey0, 0.0) + max(ey1 - hi[1], 0.0)
        if grid[1].shape[0] > 1:
            n, v = _near_boxes(grid, scratch, bT, e, gx0, gx1, gy0, gy1, gz0, gz1, P, g, r, psi0, ws, st, gp, n, cv,
                               ncv, d_r, cs_r, sn_r, v)
            m_scan = 0
        else:
            m_scan = m
        for j in range(m_scan):
            if X0[j] - e > gx1:
                break  # sorted by xmin: no later box can overlap in x
            f = (X1[j] + e >= gx0) & (Y0[j] - e <= gy1) & (Y1[j] + e >= gy0) & (Z0[j] <= gz1) & (Z1[j] >= gz0)
            if not f or _off_strip(gc, g, X0[j], Y0[j], X1[j], Y1[j], e):
                continue
            n = _pieces_once(n, P, g, r, psi0, ws, st, gp, ncv)
            v += _box_pieces(gp, n, X0[j], Y0[j], Z0[j], X1[j], Y1[j], Z1[j], e, cv, ncv, r, d_r, cs_r, sn_r)
        if mt > 0:
            ta = t_start + ws[_S, g] / speed
            tz = t_start + (ws[_S, g + 1] if g + 1 < k - 1 else ws[_S, g] + ws[_DS, g] * ws[_STR, g] + abs(ws[_DZ, g]) * (ws[_DS, g] == 0.0)) / speed
            if tgrid[1].shape[0] > 1:
                n, v = _near_timed(tgrid, scratch, tb, tbg, ta, tz, gx0, gx1, gy0, gy1, gz0, gz1, P, g, r, psi0, ws, st,
                                   gp, n, t_start, speed, cv, ncv, d_r, cs_r, sn_r, v)
                mt_scan = 0
            else:
                mt_scan = mt
            for j in range(mt_scan):
                row = tbg[j]
                t1 = max(ta, row[10])
                t2 = min(tz, row[11])
                if t1 > t2 or not _sweeps_over(row, t1, t2, gx0, gx1, gy0, gy1, gz0, gz1):
                    continue
                n = _pieces_once(n, P, g, r, psi0, ws, st, gp, ncv)
                v += _timed_box_pieces(gp, n, tb[j], row, t_start, speed, cv, ncv, r, d_r, cs_r, sn_r)
        if n != 0:
            any_piece = True
    if not any_piece and (m > 0 or mt > 0):  # every point the same: the point itself
        _put_line(gp, 0, P[0, 0], P[0, 1], P[0, 0], P[0, 1], 0.0)
        gp[0, _Z0] = P[0, 2]
        gp[0, _Z1] = P[0, 2]
        gp[0, _BZ0] = P[0, 2]
        gp[0, _BZ1] = P[0, 2]
        gp[0, _L3] = 0.0
        gp[0, _S0] = 0.0
        for j in range(m):
            v += _box_pieces(gp, 1, X0[j], Y0[j], Z0[j], X1[j], Y1[j], Z1[j], e, cv, ncv, r, d_r, cs_r, sn_r)
        for j in range(mt):
            v += _timed_box_pieces(gp, 1, tb[j], tbg[j], t_start, speed, cv, ncv, r, d_r, cs_r, sn_r)
    return v


@numba.njit(cache=True, error_model="numpy")
def _evaluate(paths, bT, e, lo, hi, k_c, k_d, r, psi0, has_psi, slope, tb, tbg, t_start, speed,
              costs, viol, raw, grid, tgrid):  # pragma: no cover - compiled
    """The batch: the work arrays allocated once, then :func:`_evaluate_rows`."""
    k = paths.shape[1]
    nmax = chord_count(r, _QUARTER)
    ms = max(bT.shape[1] if grid[1].shape[0] > 1 else 0, tb.shape[0] if tgrid[1].shape[0] > 1 else 0)
    scratch = (np.zeros(ms, dtype=np.int64), np.empty(ms + 1, dtype=np.int64), np.empty(ms, dtype=np.int64), np.empty(ms),
               np.zeros(1, dtype=np.int64))
    _evaluate_rows(paths, bT, e, lo, hi, k_c, k_d, r, psi0, has_psi, slope, tb, tbg, t_start, speed,
                   costs, viol, raw, np.empty((_WS_ROWS, k)), np.zeros(6), np.empty((k, _GC_COLS)),
                   np.empty((_GROUP_MAX, NCOL)), np.empty((_GROUP_MAX, nmax + 1, 4)), np.empty(_GROUP_MAX, dtype=np.int64),
                   grid, tgrid, scratch)


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def _evaluate_rows(paths, bT, e, lo, hi, k_c, k_d, r, psi0, has_psi, slope, tb, tbg, t_start, speed,
                   costs, viol, raw, ws, st, gc, gp, cv, ncv, grid, tgrid, scratch):  # pragma: no cover - compiled
    # compiled without reference counting (``_nrt=False``, as every helper of the hot
    # path): the arrays belong to the caller, and counting the references of every view
    # and argument cost a quarter of the time
    n = paths.shape[0]
    k = paths.shape[1]
    d_r = max_chord_angle(r)
    cs_r = math.cos(d_r)
    sn_r = math.sin(d_r)
    cp = math.cos(psi0)
    sp = math.sin(psi0)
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
        c, room, slope_v, start_v = _prepare(P, r, psi0, cp, sp, has_psi, slope, k_c, k_d, ws, st, gc)
        v = room + slope_v + start_v
        v += _collide(P, r, psi0, ws, st, gc, bT, e, lo, hi, tb, tbg, t_start, speed, gp, cv, ncv, d_r, cs_r, sn_r,
                      grid, tgrid, scratch)
        raw[i] = c
        viol[i] = v
        costs[i] = c if v == 0.0 else math.inf


@dataclass(frozen=True, eq=False)
class FlownModel:
    """The flown model of one problem, prepared once (boxes grown, constants converted):
    :meth:`evaluate` is then the compiled kernel only. Built by :func:`flown_model`;
    :class:`planners.problem.Problem` keeps one when it has a turn radius."""

    boxes_t: np.ndarray
    timed: np.ndarray
    timed_grown: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    k_c: float
    k_d: float
    turn_radius: float
    start_heading: float | None
    max_slope: float
    t_start: float
    speed: float
    grid: BoxGrid = NO_GRID
    timed_grid: BoxGrid = NO_GRID

    def evaluate(self, paths: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Costs, violations and raw costs of a batch (N, K, 3), as :func:`evaluate_flyable`."""
        p = np.ascontiguousarray(paths, dtype=np.float64)
        if p.ndim != 3 or p.shape[2] != 3 or p.shape[1] < 2:
            raise ValueError(f"evaluate_flyable: expected paths of shape (N, K, 3) with K >= 2, got {p.shape}")
        n = p.shape[0]
        costs = np.empty(n)
        viol = np.empty(n)
        raw = np.empty(n)
        psi = self.start_heading
        _evaluate(
            p, self.boxes_t, ARC_MARGIN - ROUNDING_SLACK, self.lower, self.upper, self.k_c, self.k_d,
            self.turn_radius, 0.0 if psi is None else psi, psi is not None, self.max_slope,
            self.timed, self.timed_grown, self.t_start, self.speed, costs, viol, raw,
            self.grid.arrays, self.timed_grid.arrays,
        )
        return costs, viol, raw


def flown_model(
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
    grid: BoxGrid | None = None,
    timed_grid: BoxGrid | None = None,
) -> FlownModel:
    """Prepare the flown model (parameters as :func:`evaluate_flyable`; ``grid`` and
    ``timed_grid``: the broad phase over ``boxes`` and ``timed`` as given, before the
    rounding slack, built here when ``None``, :func:`planners.broadphase.grid_for`)."""
    from .flyable import DEFAULT_MAX_SLOPE

    # every box grown by the rounding slack in all axes, then (for arcs) by the rest of
    # the arc margin in x and y
    b = np.asarray(boxes, dtype=np.float64).reshape(-1, 6) + np.array([-1, -1, -1, 1, 1, 1]) * ROUNDING_SLACK
    tb = np.zeros((0, 12)) if timed is None else np.array(timed, dtype=np.float64).reshape(-1, 12)
    if tb.shape[0] and not (speed is not None and speed > 0):
        raise ValueError("evaluate_flyable: speed (m/s) is required with timed boxes")
    tb[:, :3] -= ROUNDING_SLACK
    tb[:, 3:6] += ROUNDING_SLACK
    return FlownModel(
        boxes_t=np.ascontiguousarray(b.T),
        timed=np.ascontiguousarray(tb),
        timed_grown=np.ascontiguousarray(grow_xy(tb, ARC_MARGIN - ROUNDING_SLACK)),
        lower=np.ascontiguousarray(lower, dtype=np.float64),
        upper=np.ascontiguousarray(upper, dtype=np.float64),
        k_c=float(k_c),
        k_d=float(k_d),
        turn_radius=float(turn_radius),
        start_heading=None if start_heading is None else float(start_heading),
        max_slope=DEFAULT_MAX_SLOPE if max_slope is None else float(max_slope),
        t_start=float(t_start),
        speed=1.0 if speed is None else float(speed),
        grid=grid_for(boxes) if grid is None else grid,
        timed_grid=(NO_GRID if timed is None else timed_grid_for(timed)) if timed_grid is None else timed_grid,
    )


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
    model = flown_model(boxes, lower, upper, k_c, k_d, turn_radius, start_heading, max_slope,
                        timed=timed, t_start=t_start, speed=speed)
    return model.evaluate(paths)
