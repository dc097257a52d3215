"""Consistency of a stochastic planner: the paper's "48 of 50 runs gave the same result".

Two runs "give the same result" when they end within 1 % of the same cost *and* take
the same route around the obstacles. The route is summarised by a signature
(:func:`route_signature`): for every obstacle, whether the path passes over it, or to
its left or right, judged with exact geometry on the ground track:

* ``"O"`` (over): the path's ground track meets the obstacle's footprint (closed
  rectangle; exact 2D segment/rectangle test). A feasible path over a footprint is
  necessarily above the box.
* ``"L"`` / ``"R"``: otherwise the footprint lies wholly on one side of the track.
  The side is that of the footprint's centre with respect to the straight line
  start -> goal, flipped when the centre lies inside the closed loop formed by the
  track and the straight line back from goal to start (then the path went round the
  other side of it than the straight line does). ``"L"`` means the obstacle is on the
  left of the path looking from start to goal.

Obstacles far from the route always get the same letter, so signatures differ only
where the routes really differ.

:func:`consistency_table` summarises the runs of each planner on one problem: the
modal cost (the cost with most runs within 1 % of it), the share of runs within 1 %
of it, the share of the most common route signature, and the share of runs that have
both ("same result").
"""

from __future__ import annotations

import math
from collections import Counter
from typing import Sequence

import numpy as np
import pandas as pd

from .store import parse_path

__all__ = ["segment_meets_rectangle", "point_in_polygon", "route_signature", "modal_cost", "consistency_table"]


def segment_meets_rectangle(p: Sequence[float], q: Sequence[float], rect: Sequence[float]) -> bool:
    """Whether the closed segment ``p``-``q`` (2D) meets the closed rectangle.

    Parameters
    ----------
    p, q : sequence of 2 float
    rect : sequence of 4 float
        ``xmin, ymin, xmax, ymax``.

    Returns
    -------
    bool

    Notes
    -----
    Liang-Barsky clipping of the segment parameter to ``[0, 1]`` against both slabs;
    a segment parallel to a slab meets it only if it lies within it.

    Examples
    --------
    >>> segment_meets_rectangle((0, 0), (2, 2), (1, 1, 3, 3))
    True
    >>> segment_meets_rectangle((0, 0), (2, 0), (0, 1, 2, 2))
    False
    """
    t0, t1 = 0.0, 1.0
    for a in range(2):
        lo, hi = float(rect[a]), float(rect[a + 2])
        d = float(q[a]) - float(p[a])
        if d == 0.0:
            if not lo <= float(p[a]) <= hi:
                return False
            continue
        ta, tb = (lo - float(p[a])) / d, (hi - float(p[a])) / d
        if ta > tb:
            ta, tb = tb, ta
        t0, t1 = max(t0, ta), min(t1, tb)
        if t0 > t1:
            return False
    return True


def point_in_polygon(pt: Sequence[float], poly: np.ndarray) -> bool:
    """Even-odd (crossing number) test of a 2D point against a closed polygon.

    Parameters
    ----------
    pt : sequence of 2 float
    poly : ndarray, shape (N, 2)
        Vertices; the last is joined to the first.

    Returns
    -------
    bool
    """
    x, y = float(pt[0]), float(pt[1])
    inside = False
    n = len(poly)
    for i in range(n):
        x1, y1 = poly[i]
        x2, y2 = poly[(i + 1) % n]
        if (y1 > y) != (y2 > y):
            xc = x1 + (y - y1) * (x2 - x1) / (y2 - y1)
            if xc > x:
                inside = not inside
    return inside


def route_signature(path: np.ndarray, boxes: np.ndarray) -> str:
    """The route of ``path`` around ``boxes``: one letter per box (see the module notes).

    Parameters
    ----------
    path : ndarray, shape (K, 3), metres
        From start to goal.
    boxes : ndarray, shape (M, 6)
        ``xmin, ymin, zmin, xmax, ymax, zmax`` (e.g. :attr:`planners.Problem.inflated_boxes`).

    Returns
    -------
    str
        ``M`` letters from ``"O"``, ``"L"``, ``"R"``.

    Raises
    ------
    ValueError
        If ``path`` has fewer than 2 points or a wrong shape.

    Examples
    --------
    >>> box = np.array([[4.0, -1.0, 0.0, 6.0, 1.0, 10.0]])
    >>> route_signature(np.array([[0, 0, 5], [5, 3, 5], [10, 0, 5]]), box)
    'R'
    >>> route_signature(np.array([[0, 0, 5], [5, -3, 5], [10, 0, 5]]), box)
    'L'
    >>> route_signature(np.array([[0, 0, 5], [5, 0, 20], [10, 0, 5]]), box)
    'O'
    """
    p = np.asarray(path, dtype=float)
    if p.ndim != 2 or p.shape[1] != 3 or p.shape[0] < 2:
        raise ValueError(f"route_signature: expected a path of shape (K, 3) with K >= 2, got {p.shape}")
    b = np.asarray(boxes, dtype=float).reshape(-1, 6)
    track = p[:, :2]
    start, goal = track[0], track[-1]
    loop = track  # closed by the straight line goal -> start
    axis = goal - start
    normal = np.array([-axis[1], axis[0]])  # points to the left of the line
    letters = []
    for box in b:
        rect = (box[0], box[1], box[3], box[4])
        if any(segment_meets_rectangle(track[i], track[i + 1], rect) for i in range(len(track) - 1)):
            letters.append("O")
            continue
        c = np.array([(box[0] + box[3]) / 2.0, (box[1] + box[4]) / 2.0])
        cross = axis[0] * (c[1] - start[1]) - axis[1] * (c[0] - start[0])
        if cross == 0.0:  # centre exactly on the line: judge a point just to its left
            c = c + 1e-9 * normal
            cross = 1.0
        left_of_line = cross > 0
        flipped = point_in_polygon(c, loop)
        letters.append("L" if left_of_line != flipped else "R")
    return "".join(letters)


def modal_cost(costs: Sequence[float], rel: float = 0.01) -> tuple[float, int]:
    """The cost with the most runs within ``rel`` (relative) of it.

    Parameters
    ----------
    costs : sequence of float
        Final costs (``inf`` for runs without a feasible path, ignored).
    rel : float

    Returns
    -------
    (float, int)
        The modal cost (the lowest such cost on ties) and how many finite costs lie
        within ``rel * cost`` of it; ``(inf, 0)`` without finite costs.

    Examples
    --------
    >>> modal_cost([100.0, 100.5, 101.0, 120.0])
    (100.0, 3)
    """
    c = np.sort(np.asarray([x for x in costs if math.isfinite(x)], dtype=float))
    if c.size == 0:
        return math.inf, 0
    counts = np.array([int(np.sum(np.abs(c - x) <= rel * abs(x))) for x in c])
    best = int(np.max(counts))
    return float(c[int(np.argmax(counts == best))]), best


def consistency_table(frame: pd.DataFrame, boxes: np.ndarray, *, rel: float = 0.01) -> pd.DataFrame:
    """Per planner: how often its runs on one problem give the same result.

    Parameters
    ----------
    frame : DataFrame
        Runs of one problem (columns ``planner, budget_kind, budget, feasible, cost, path``).
    boxes : ndarray, shape (M, 6)
        The problem's (inflated) obstacles, for :func:`route_signature`.
    rel : float
        Relative cost tolerance (1 %).

    Returns
    -------
    DataFrame
        ``planner, budget_kind, budget, runs, feasible_rate, best_cost, modal_cost,
        within_rate`` (share within ``rel`` of the modal cost), ``route_rate`` (share of
        the most common signature among all runs), ``same_rate`` (both),
        ``n_routes`` (distinct signatures of feasible runs), ``modal_route``.
    """
    rows = []
    for (planner, kind, budget), g in frame.groupby(["planner", "budget_kind", "budget"], sort=False):
        feas = g["feasible"].astype(bool).to_numpy()
        cost = np.where(feas, pd.to_numeric(g["cost"], errors="coerce").to_numpy(dtype=float), math.inf)
        sigs = [route_signature(parse_path(t), boxes) if f else None for t, f in zip(g["path"], feas)]
        mc, n_within = modal_cost(cost, rel)
        counter = Counter(s for s in sigs if s is not None)
        modal_sig, n_sig = counter.most_common(1)[0] if counter else (None, 0)
        same = sum(
            1 for c, s in zip(cost, sigs) if s is not None and s == modal_sig and abs(c - mc) <= rel * abs(mc)
        )
        n = len(g)
        rows.append(
            {
                "planner": planner,
                "budget_kind": kind,
                "budget": float(budget),
                "runs": n,
                "feasible_rate": float(feas.mean()) if n else math.nan,
                "best_cost": float(np.min(cost)) if n else math.nan,
                "modal_cost": mc,
                "within_rate": n_within / n if n else math.nan,
                "route_rate": n_sig / n if n else math.nan,
                "same_rate": same / n if n else math.nan,
                "n_routes": len(counter),
                "modal_route": modal_sig or "",
            }
        )
    return pd.DataFrame(rows)
