"""Slow, obviously-correct reference implementations of the shared model.

These straightforward pure-Python loops over segments and boxes are what the fast
compiled kernels (:mod:`planners.collision`, :mod:`planners.timed`,
:mod:`planners.flyable_kernel`) are checked against in the tests and measured against
by ``uavplan bench``. Do not optimise them. Arcs of flown paths are intersected with
boxes exactly by angle intervals (:func:`arc_box_fractions`); timed boxes against flown
paths by dense time sampling (:func:`flown_hits_timed_box`); the room for a loiter
(:mod:`planners.room`) point by point (:func:`room_length_reference`).
"""

from __future__ import annotations

import math
from fractions import Fraction
from typing import Sequence

from .collision import CONTACT_VIOLATION

__all__ = [
    "segment_box_interval_reference",
    "segment_hits_box_exact",
    "evaluate_reference",
    "timed_pair_reference",
    "timed_pair_exact",
    "timed_violations_reference",
    "arc_box_fractions",
    "flown_hits_box",
    "flown_positions",
    "flown_hits_timed_box",
    "room_length_reference",
]


def segment_box_interval_reference(p: Sequence[float], q: Sequence[float], box: Sequence[float]):
    """Slab clipping of segment ``p``-``q`` against a closed box, in plain Python floats.

    Returns ``(hit, t0, t1)``.
    """
    t0, t1 = 0.0, 1.0
    for a in range(3):
        d = q[a] - p[a]
        lo, hi = box[a], box[a + 3]
        if d == 0.0:
            if p[a] < lo or p[a] > hi:
                return False, 1.0, 0.0
            continue
        ta = (lo - p[a]) / d
        tb = (hi - p[a]) / d
        if ta > tb:
            ta, tb = tb, ta
        t0 = max(t0, ta)
        t1 = min(t1, tb)
    return t0 <= t1, t0, t1


def segment_hits_box_exact(p: Sequence[float], q: Sequence[float], box: Sequence[float]) -> bool:
    """Whether the closed segment meets the closed box, in exact rational arithmetic.

    Every float is converted exactly to a :class:`fractions.Fraction`, so there is no
    rounding at all: this is the ground truth for the geometry tests.
    """
    P = [Fraction(float(c)) for c in p]
    Q = [Fraction(float(c)) for c in q]
    B = [Fraction(float(c)) for c in box]
    t0, t1 = Fraction(0), Fraction(1)
    for a in range(3):
        d = Q[a] - P[a]
        lo, hi = B[a], B[a + 3]
        if d == 0:
            if P[a] < lo or P[a] > hi:
                return False
            continue
        ta, tb = (lo - P[a]) / d, (hi - P[a]) / d
        if ta > tb:
            ta, tb = tb, ta
        t0, t1 = max(t0, ta), min(t1, tb)
        if t0 > t1:
            return False
    return t0 <= t1


def evaluate_reference(paths, boxes, lower, upper, k_c: float, k_d: float):
    """Eq. 1 cost, violation and raw cost of each path: loops over paths, segments, boxes.

    Parameters
    ----------
    paths : sequence of paths, each a sequence of (x, y, z)
    boxes : sequence of (xmin, ymin, zmin, xmax, ymax, zmax)
    lower, upper : (3,) bounds
    k_c, k_d : Eq. 1 gains

    Returns
    -------
    (costs, violations, raw_costs) : three lists of float
    """
    costs, viols, raws = [], [], []
    for path in paths:
        pts = [[float(c) for c in pt] for pt in path]
        cost = 0.0
        viol = 0.0
        for pt in pts:
            for a in range(3):
                if pt[a] < lower[a]:
                    viol += lower[a] - pt[a]
                elif pt[a] > upper[a]:
                    viol += pt[a] - upper[a]
        for s in range(len(pts) - 1):
            p, q = pts[s], pts[s + 1]
            dz = q[2] - p[2]
            seg = math.sqrt((q[0] - p[0]) ** 2 + (q[1] - p[1]) ** 2 + dz**2)
            cost += seg + k_c * max(dz, 0.0) - k_d * max(-dz, 0.0)
            for box in boxes:
                hit, t0, t1 = segment_box_interval_reference(p, q, box)
                if hit:
                    viol += (t1 - t0) * seg + CONTACT_VIOLATION
        raws.append(cost)
        viols.append(viol)
        costs.append(cost if viol == 0.0 else math.inf)
    return costs, viols, raws


# --------------------------------------------------------------------------------------------
# time-aware model (planners.timed)


def timed_pair_reference(p, q, ta: float, tb: float, tbox):
    """Contact of segment ``p -> q`` flown during ``[ta, tb]`` with one timed box row.

    Plain-Python floats, the same operations as :func:`planners.timed._pair`: clip the
    flight interval to the box window, move the clipped segment into the box's frame,
    slab test.

    Parameters
    ----------
    p, q : sequence of 3 float, metres
    ta, tb : float, s (``ta <= tb``)
    tbox : sequence of 12 float
        ``xmin, ymin, zmin, xmax, ymax, zmax, vx, vy, vz, t0, t_on, t_off``.

    Returns
    -------
    (hit, g0, g1) : the fractions ``[g0, g1]`` of the whole segment inside the box.
    """
    t1 = max(ta, tbox[10])
    t2 = min(tb, tbox[11])
    if t1 > t2:
        return False, 1.0, 0.0
    span = tb - ta
    f1 = (t1 - ta) / span if span > 0.0 else 0.0
    f2 = (t2 - ta) / span if span > 0.0 else 0.0
    d = [q[a] - p[a] for a in range(3)]
    e1 = t1 - tbox[9]
    e2 = t2 - tbox[9]
    a_pt = [(p[a] + f1 * d[a]) - tbox[6 + a] * e1 for a in range(3)]
    b_pt = [(p[a] + f2 * d[a]) - tbox[6 + a] * e2 for a in range(3)]
    hit, s0, s1 = segment_box_interval_reference(a_pt, b_pt, tbox[:6])
    if not hit:
        return False, s0, s1
    return True, f1 + s0 * (f2 - f1), f1 + s1 * (f2 - f1)


def timed_pair_exact(p, q, ta: float, tb: float, tbox) -> bool:
    """Whether the timed segment meets the timed box, in exact rational arithmetic.

    A different derivation from :func:`timed_pair_reference`: the UAV position
    ``p + (t - ta)/(tb - ta) (q - p)`` and the box ``[lo, hi] + u (t - t0)`` are compared
    axis by axis as linear inequalities in ``t`` (Fractions, no rounding), intersected
    with ``[ta, tb]`` and ``[t_on, t_off]``. Infinite window ends are allowed.
    """
    F = Fraction
    P = [F(float(c)) for c in p]
    Q = [F(float(c)) for c in q]
    TA, TB = F(float(ta)), F(float(tb))
    lo = [F(float(tbox[a])) for a in range(3)]
    hi = [F(float(tbox[a + 3])) for a in range(3)]
    u = [F(float(tbox[6 + a])) for a in range(3)]
    t0 = F(float(tbox[9]))
    lo_t, hi_t = TA, TB
    if math.isfinite(tbox[10]):
        lo_t = max(lo_t, F(float(tbox[10])))
    elif tbox[10] > 0:
        return False
    if math.isfinite(tbox[11]):
        hi_t = min(hi_t, F(float(tbox[11])))
    elif tbox[11] < 0:
        return False
    if lo_t > hi_t:
        return False
    span = TB - TA
    for a in range(3):
        # relative position r(t) = P + w (t - TA) - u (t - t0) = c0 + c1 t
        w = (Q[a] - P[a]) / span if span != 0 else F(0)
        c1 = w - u[a]
        c0 = P[a] - w * TA + u[a] * t0
        for bound, sign in ((lo[a], 1), (hi[a], -1)):
            # sign * (c0 + c1 t - bound) >= 0
            k1 = sign * c1
            k0 = sign * (c0 - bound)
            if k1 == 0:
                if k0 < 0:
                    return False
            elif k1 > 0:
                lo_t = max(lo_t, -k0 / k1)
            else:
                hi_t = min(hi_t, -k0 / k1)
            if lo_t > hi_t:
                return False
    return lo_t <= hi_t


def timed_violations_reference(paths, tboxes, speed: float, t_start: float = 0.0):
    """Violation of each path flown at ``speed`` from ``t_start`` against timed boxes.

    Loops over paths, segments and timed boxes with :func:`timed_pair_reference`; the
    reference for :func:`planners.timed.timed_violations`.

    Returns
    -------
    list of float
    """
    out = []
    for path in paths:
        pts = [[float(c) for c in pt] for pt in path]
        v = 0.0
        ta = float(t_start)
        for s in range(len(pts) - 1):
            p, q = pts[s], pts[s + 1]
            seg = math.sqrt(sum((q[a] - p[a]) ** 2 for a in range(3)))
            tb = ta + seg / speed
            for tbox in tboxes:
                hit, g0, g1 = timed_pair_reference(p, q, ta, tb, [float(c) for c in tbox])
                if hit:
                    v += (g1 - g0) * seg + CONTACT_VIOLATION
            ta = tb
        out.append(v)
    return out


# --------------------------------------------------------------------------------------------
# flown paths (planners.flyable, planners.flyable_kernel)


def _periodic(lo: float, hi: float, a: float, b: float) -> list[tuple[float, float]]:
    """``[a, b]`` intersected with the union over k of ``[lo + 2 pi k, hi + 2 pi k]``."""
    out = []
    two_pi = 2.0 * math.pi
    k = math.floor((a - hi) / two_pi)
    while lo + two_pi * k <= b:
        s, e = max(a, lo + two_pi * k), min(b, hi + two_pi * k)
        if s <= e:
            out.append((s, e))
        k += 1
    return out


def _intersect(u: list[tuple[float, float]], v: list[tuple[float, float]]) -> list[tuple[float, float]]:
    out = []
    for a0, a1 in u:
        for b0, b1 in v:
            s, e = max(a0, b0), min(a1, b1)
            if s <= e:
                out.append((s, e))
    return sorted(out)


def _angles_where(lo: float, hi: float, fn: str, a: float, b: float) -> list[tuple[float, float]]:
    """Angles in ``[a, b]`` where ``fn(theta)`` (``cos`` or ``sin``) lies in ``[lo, hi]``."""
    full = [(a, b)]
    # fn >= lo
    if lo <= -1.0:
        ge = full
    elif lo > 1.0:
        return []
    elif fn == "cos":
        ge = _periodic(-math.acos(lo), math.acos(lo), a, b)
    else:
        ge = _periodic(math.asin(lo), math.pi - math.asin(lo), a, b)
    # fn <= hi
    if hi >= 1.0:
        le = full
    elif hi < -1.0:
        return []
    elif fn == "cos":
        le = _periodic(math.acos(hi), 2.0 * math.pi - math.acos(hi), a, b)
    else:
        le = _periodic(-math.pi - math.asin(hi), math.asin(hi), a, b)
    return _intersect(ge, le)


def arc_box_fractions(piece, box) -> list[tuple[float, float]]:
    """The fractions ``[f0, f1]`` of an arc piece (:class:`planners.flyable.Piece`) inside a
    closed box (6,), exactly by angle intervals.

    The arc point at fraction ``f`` is ``centre + r (cos theta, sin theta)`` with
    ``theta = theta_0 + sweep f`` and ``z = z0 + f (z1 - z0)``: ``x`` in the box's x range
    is ``cos theta`` in an interval (``acos``), ``y`` likewise with ``asin``, ``z`` an
    interval of ``f``; the answer is the intersection of the three sets.
    """
    r = piece.radius
    th0 = piece.heading0 - piece.turn * (math.pi / 2.0)
    sw = piece.sweep
    a, b = (th0, th0 + sw) if sw >= 0 else (th0 + sw, th0)
    cx, cy = float(piece.center[0]), float(piece.center[1])
    ang = _angles_where((box[0] - cx) / r, (box[3] - cx) / r, "cos", a, b)
    ang = _intersect(ang, _angles_where((box[1] - cy) / r, (box[4] - cy) / r, "sin", a, b))
    if sw == 0.0:
        fr = [(0.0, 1.0)] if ang else []
    elif sw > 0:
        fr = [((s - th0) / sw, (e - th0) / sw) for s, e in ang]
    else:
        fr = [((th0 - e) / -sw, (th0 - s) / -sw) for s, e in ang]
    dz = piece.z1 - piece.z0
    if dz == 0.0:
        fz = [(0.0, 1.0)] if box[2] <= piece.z0 <= box[5] else []
    else:
        f_lo, f_hi = sorted(((box[2] - piece.z0) / dz, (box[5] - piece.z0) / dz))
        fz = [(max(f_lo, 0.0), min(f_hi, 1.0))] if max(f_lo, 0.0) <= min(f_hi, 1.0) else []
    return _intersect([(max(0.0, s), min(1.0, e)) for s, e in fr], fz)


def flown_hits_box(flown, box) -> bool:
    """Whether a flown path (:class:`planners.flyable.FlyablePath`) meets a closed box:
    lines in exact rational arithmetic, arcs by :func:`arc_box_fractions`."""
    for p in flown.pieces:
        if p.is_arc:
            if arc_box_fractions(p, box):
                return True
        elif segment_hits_box_exact(p.start, p.end, box):
            return True
    return False


def flown_positions(flown, distance):
    """Positions (n, 3) after flying ``distance`` (n,) metres along a flown path."""
    import numpy as np

    s = np.asarray(distance, dtype=float)
    out = np.empty(s.shape + (3,))
    cum = np.concatenate([[0.0], np.cumsum([p.length for p in flown.pieces])])
    idx = np.clip(np.searchsorted(cum, s, side="right") - 1, 0, len(flown.pieces) - 1)
    for k, p in enumerate(flown.pieces):
        sel = idx == k
        if sel.any():
            f = np.clip((s[sel] - cum[k]) / p.length, 0.0, 1.0) if p.length > 0 else np.zeros(sel.sum())
            out[sel] = p.point_at(f)
    return out


def flown_hits_timed_box(flown, tbox, speed: float, t_start: float = 0.0, step: float = 0.005) -> bool:
    """Whether a flown path flown at ``speed`` from ``t_start`` meets a timed box (12,), by
    dense time sampling: every ``step`` metres of relative motion (UAV plus box), the
    pieces' ends and the box's window ends. It can miss a contact shorter than a step
    (it is the ground truth for the *conservative* side of the tests only with a grown box).
    """
    import numpy as np

    total = flown.length
    t_end = t_start + total / speed
    t_on, t_off = max(t_start, tbox[10]), min(t_end, tbox[11])
    if t_on > t_off:
        return False
    rel = speed + float(np.linalg.norm(tbox[6:9]))
    n = max(2, int(math.ceil((t_off - t_on) * rel / step)) + 1)
    cum = np.cumsum([p.length for p in flown.pieces])
    t = np.concatenate([np.linspace(t_on, t_off, n), t_start + cum / speed])
    t = t[(t >= t_on) & (t <= t_off)]
    pos = flown_positions(flown, (t - t_start) * speed)
    shift = np.asarray(tbox[6:9])[None, :] * (t - tbox[9])[:, None]
    lo = np.asarray(tbox[:3])[None, :] + shift
    hi = np.asarray(tbox[3:6])[None, :] + shift
    return bool(np.any(np.all((pos >= lo) & (pos <= hi), axis=1)))


def room_length_reference(path, boxes, lower, upper, radius: float, clearance: float) -> float:
    """Length without room for a loiter of one path (:mod:`planners.room`), the plain way:
    on each segment, every value of ``t`` at which some condition can change (a centre
    meeting a grown footprint's side or a corner's circle, the altitude meeting a grown
    height range, a centre meeting the shrunk bounds) cuts [0, 1]; the point between two
    cuts is tested on both sides against every box and the bounds."""
    reach = radius + clearance
    total = 0.0
    for s in range(len(path) - 1):
        a, b = [float(v) for v in path[s]], [float(v) for v in path[s + 1]]
        e = [b[0] - a[0], b[1] - a[1], b[2] - a[2]]
        length = math.sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2])
        if length == 0.0:
            continue
        h = math.sqrt(e[0] * e[0] + e[1] * e[1])
        nx, ny = (-e[1] / h, e[0] / h) if h > 0.0 else (1.0, 0.0)
        centres = [(a[0] + side * radius * nx, a[1] + side * radius * ny) for side in (1.0, -1.0)]
        cuts = {0.0, 1.0}

        def at(c0: float, d: float, v: float) -> None:
            if d != 0.0:
                cuts.add((v - c0) / d)

        for cx, cy in centres:
            for v in (lower[0] + reach, upper[0] - reach):
                at(cx, e[0], v)
            for v in (lower[1] + reach, upper[1] - reach):
                at(cy, e[1], v)
            for box in boxes:
                for v in (box[0] - reach, box[0], box[3], box[3] + reach):
                    at(cx, e[0], v)
                for v in (box[1] - reach, box[1], box[4], box[4] + reach):
                    at(cy, e[1], v)
                for kx, ky in ((box[0], box[1]), (box[3], box[1]), (box[0], box[4]), (box[3], box[4])):
                    ux, uy = cx - kx, cy - ky
                    qa, qb = e[0] * e[0] + e[1] * e[1], 2.0 * (ux * e[0] + uy * e[1])
                    qc = ux * ux + uy * uy - reach * reach
                    disc = qb * qb - 4.0 * qa * qc
                    if qa > 0.0 and disc > 0.0:
                        cuts.update(((-qb - math.sqrt(disc)) / (2.0 * qa), (-qb + math.sqrt(disc)) / (2.0 * qa)))
        for box in boxes:
            for v in (box[2] - clearance, box[5] + clearance):
                at(a[2], e[2], v)
        ts = sorted(t for t in cuts if 0.0 <= t <= 1.0)
        for t0, t1 in zip(ts, ts[1:]):
            t = 0.5 * (t0 + t1)
            z = a[2] + t * e[2]
            blocked = 0
            for cx0, cy0 in centres:
                cx, cy = cx0 + t * e[0], cy0 + t * e[1]
                out = not (lower[0] + reach <= cx <= upper[0] - reach and lower[1] + reach <= cy <= upper[1] - reach)
                near = any(box[2] - clearance <= z <= box[5] + clearance
                           and max(0.0, box[0] - cx, cx - box[3]) ** 2 + max(0.0, box[1] - cy, cy - box[4]) ** 2
                           < reach * reach for box in boxes)
                blocked += out or near
            if blocked == 2:
                total += length * (t1 - t0)
    return total
