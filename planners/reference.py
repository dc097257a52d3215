"""Slow, obviously-correct reference implementations of the shared model.

These straightforward pure-Python loops over segments and boxes are what the fast
compiled kernel (:mod:`planners.collision`) is checked against in the tests and
measured against by ``uavplan bench``. Do not optimise them.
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
