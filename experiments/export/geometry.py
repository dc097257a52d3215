"""Route geometry for export: the flown track simplified, rounded corners densified."""

from __future__ import annotations

import numpy as np

__all__ = ["simplify"]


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
