"""Route geometry for export: the flown track simplified, rounded corners densified."""

from __future__ import annotations

import numpy as np

__all__ = ["simplify", "round_corners"]


def _distances_to_chord(points: np.ndarray) -> np.ndarray:
    """Distance of every point to the segment from the first to the last point."""
    a, b = points[0], points[-1]
    ab = b - a
    L2 = float(ab @ ab)
    if L2 == 0.0:
        return np.linalg.norm(points - a, axis=1)
    s = np.clip((points - a) @ ab / L2, 0.0, 1.0)
    return np.linalg.norm(points - (a + s[:, None] * ab), axis=1)


def simplify(points: np.ndarray, tolerance: float) -> np.ndarray:
    """Ramer-Douglas-Peucker in 3D: the fewest track points within ``tolerance`` of the track.

    Every dropped point lies within ``tolerance`` (metres) of the segment between the kept
    points around it; the first and last points are kept.

    Parameters
    ----------
    points : ndarray, shape (N, 3)
    tolerance : float, metres, >= 0

    Returns
    -------
    ndarray, shape (M, 3), M <= N
    """
    p = np.asarray(points, dtype=float)
    if len(p) <= 2:
        return p.copy()
    keep = np.zeros(len(p), dtype=bool)
    keep[[0, -1]] = True
    stack = [(0, len(p) - 1)]
    while stack:  # iterative: a long track would exceed the recursion limit
        i, j = stack.pop()
        if j - i < 2:
            continue
        d = _distances_to_chord(p[i : j + 1])
        k = int(np.argmax(d[1:-1])) + 1
        if d[k] > tolerance:
            keep[i + k] = True
            stack += [(i, i + k), (i + k, j)]
    return p[keep]


def round_corners(points: np.ndarray, turn_radius: float, step: float = 10.0) -> np.ndarray:
    """The path with every interior corner replaced by a circular arc of ``turn_radius``, densified.

    Each corner gets the arc tangent to both of its segments in their common plane; the
    tangent points are ``R tan(theta / 2)`` from the corner (theta the turn angle), shrunk
    (with the radius) to half of the shorter adjacent segment when the segments are too
    short. Arc points are at most ``step`` metres apart along the arc.

    Notes
    -----
    The first turn from a start heading (``Problem(start_heading=...)``) is not modelled:
    the route starts at the start point. Hook for the flyable model: this is the fillet geometry of
    ``Problem(turn_radius=R)`` as documented in ARCHITECTURE.md; once ``planners.flyable``
    is merged, its own arc construction must replace this function so that the exported
    corners are those the planner checked (one definition of the flown geometry).
    """
    p = np.asarray(points, dtype=float)
    if turn_radius <= 0 or len(p) < 3:
        return p.copy()
    out = [p[0]]
    for i in range(1, len(p) - 1):
        a, c, b = p[i - 1], p[i], p[i + 1]
        u, v = c - a, b - c
        lu, lv = np.linalg.norm(u), np.linalg.norm(v)
        if lu == 0 or lv == 0:
            continue
        u, v = u / lu, v / lv
        theta = float(np.arccos(np.clip(u @ v, -1.0, 1.0)))  # turn angle
        if theta < 1e-9 or np.pi - theta < 1e-9:
            out.append(c)
            continue
        t = turn_radius * np.tan(theta / 2)
        t = min(t, 0.5 * lu, 0.5 * lv)
        r = t / np.tan(theta / 2)
        p0, p1 = c - u * t, c + v * t  # tangent points
        # centre: from p0 perpendicular to u, towards the inside of the turn
        n = v - (v @ u) * u
        centre = p0 + r * n / np.linalg.norm(n)
        e0 = p0 - centre
        e1 = np.cross(np.cross(u, v), e0)
        e1 *= r / np.linalg.norm(e1)
        k = max(1, int(np.ceil(r * theta / step)))
        for phi in np.linspace(0.0, theta, k + 1):
            out.append(centre + np.cos(phi) * e0 + np.sin(phi) * e1)
    out.append(p[-1])
    return np.array(out)
