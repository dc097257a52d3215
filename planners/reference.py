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

__all__ = ["segment_box_interval_reference", "segment_hits_box_exact", "evaluate_reference"]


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
