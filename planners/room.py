"""Room for a contingency loiter along a path: a planning preference, not a constraint.

A fixed-wing UAV cannot stop. When it senses an obstacle ahead it must turn away, and its
fallback is a loiter circle of radius ``R`` beside its track, which needs ``2 R`` on one
side plus a clearance on both. Where a path runs between obstacles closer than that, the
UAV cannot turn: a pop-up that appears at the far end of such a street leaves it no way
out. The tightest paths (the shortest) are the ones that run along such streets.

:class:`LoiterRoom` makes a problem prefer paths with room: with
``Problem(..., loiter_room=LoiterRoom(R, c))`` the cost of a path is Eq. 1 plus
``weight`` times its *length without room*, the length along which no loiter circle of
radius ``R`` tangent to the path fits on either side with clearance ``c`` from the
obstacles and the bounds. Feasibility is unchanged: a street is still allowed when no way
around it is worth its length.

How the length is measured. Each segment of the waypoint polyline is cut into
``n = max(1, ceil(L / spacing))`` equal pieces; at the middle ``p`` of each piece the
circle's centre is ``p +- R n_xy`` (``n_xy`` the horizontal normal of the segment, the x
axis for a vertical one), and a side has room when the centre is at least ``R + c`` from
the footprint of every obstacle whose height range grown by ``c`` contains ``p``'s
altitude (a level loiter), and ``R + c`` inside the horizontal bounds. A piece with room on
neither side adds its length ``L / n``. It is judged on the polyline, also for a flown
problem, whose fillets lie within ``R (sec(a / 2) - 1)`` of it: a preference needs no
exactness, a constraint would. :func:`room_lengths` is compiled (numba) and agrees with
the pure-Python loop :func:`planners.reference.room_length_reference`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

__all__ = ["LoiterRoom", "room_lengths"]


@dataclass(frozen=True)
class LoiterRoom:
    """The preference for room to loiter along a path (module notes).

    Parameters
    ----------
    radius : float, metres
        Radius of the loiter circle (the turn radius the UAV flies), > 0.
    clearance : float, metres
        Distance the circle keeps from the obstacles' footprints and the bounds, >= 0.
    weight : float
        Cost added per metre of path without room (Eq. 1's cost of a metre flown is 1), >= 0.
    spacing : float, metres
        Longest piece of a segment judged by one point, > 0.

    Raises
    ------
    ValueError
        If a value is not finite or out of range.
    """

    radius: float
    clearance: float
    weight: float = 1.0
    spacing: float = 5.0

    def __post_init__(self) -> None:
        for name, low, strict in (("radius", 0.0, True), ("clearance", 0.0, False), ("weight", 0.0, False),
                                  ("spacing", 0.0, True)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float, np.floating, np.integer)) or not math.isfinite(v):
                raise ValueError(f"LoiterRoom.{name}: expected a finite number, got {v!r}")
            if v < low or (strict and v == low):
                raise ValueError(f"LoiterRoom.{name}: must be {'>' if strict else '>='} {low:g}, got {v!r}")
            object.__setattr__(self, name, float(v))


def room_lengths(paths: np.ndarray, boxes: np.ndarray, lower: np.ndarray, upper: np.ndarray,
                 room: LoiterRoom) -> np.ndarray:
    """Length without room (metres) of each path of a batch (module notes).

    Parameters
    ----------
    paths : ndarray, shape (N, K, 3)
    boxes : ndarray, shape (M, 6)
        The obstacles ``(xmin, ymin, zmin, xmax, ymax, zmax)``, not inflated.
    lower, upper : ndarray, shape (3,)
        The world's bounds.
    room : LoiterRoom

    Returns
    -------
    ndarray, shape (N,)
    """
    arr = np.ascontiguousarray(paths, dtype=float)
    if arr.ndim != 3 or arr.shape[2] != 3:
        raise ValueError(f"room_lengths: expected paths of shape (N, K, 3), got {arr.shape}")
    b = np.ascontiguousarray(boxes, dtype=float).reshape(-1, 6)
    return _room_lengths(arr, b, np.asarray(lower, dtype=float), np.asarray(upper, dtype=float),
                         room.radius, room.clearance, room.spacing)


@njit(cache=True)
def _side_free(cx: float, cy: float, z: float, boxes: np.ndarray, near: np.ndarray, n_near: int,
               lower: np.ndarray, upper: np.ndarray, reach: float, c: float) -> bool:
    """Whether a loiter centred at ``(cx, cy)`` at altitude ``z`` keeps ``reach`` = R + c
    from the bounds and from the footprints of the boxes ``near[:n_near]`` whose height
    range grown by ``c`` holds ``z``."""
    if cx - reach < lower[0] or cx + reach > upper[0] or cy - reach < lower[1] or cy + reach > upper[1]:
        return False
    for q in range(n_near):
        j = near[q]
        if z < boxes[j, 2] - c or z > boxes[j, 5] + c:
            continue
        dx = max(0.0, max(boxes[j, 0] - cx, cx - boxes[j, 3]))
        dy = max(0.0, max(boxes[j, 1] - cy, cy - boxes[j, 4]))
        if dx * dx + dy * dy < reach * reach:
            return False
    return True


@njit(cache=True)
def _room_lengths(paths: np.ndarray, boxes: np.ndarray, lower: np.ndarray, upper: np.ndarray,
                  radius: float, clearance: float, spacing: float) -> np.ndarray:
    n_paths, k = paths.shape[0], paths.shape[1]
    out = np.zeros(n_paths)
    near = np.empty(boxes.shape[0], dtype=np.int64)
    reach = radius + clearance
    for i in range(n_paths):
        total = 0.0
        for s in range(k - 1):
            ax, ay, az = paths[i, s, 0], paths[i, s, 1], paths[i, s, 2]
            ex, ey, ez = paths[i, s + 1, 0] - ax, paths[i, s + 1, 1] - ay, paths[i, s + 1, 2] - az
            length = math.sqrt(ex * ex + ey * ey + ez * ez)
            h = math.sqrt(ex * ex + ey * ey)
            nx, ny = (-ey / h, ex / h) if h > 0.0 else (1.0, 0.0)
            # the boxes that can block a circle of this segment (a superset: same result)
            grow = radius + reach
            x0, x1 = min(ax, ax + ex) - grow, max(ax, ax + ex) + grow
            y0, y1 = min(ay, ay + ey) - grow, max(ay, ay + ey) + grow
            z0, z1 = min(az, az + ez) - clearance, max(az, az + ez) + clearance
            n_near = 0
            for j in range(boxes.shape[0]):
                if boxes[j, 0] > x1 or boxes[j, 3] < x0 or boxes[j, 1] > y1 or boxes[j, 4] < y0:
                    continue
                if boxes[j, 2] > z1 or boxes[j, 5] < z0:
                    continue
                near[n_near] = j
                n_near += 1
            n = max(1, int(math.ceil(length / spacing)))
            piece = length / n
            for q in range(n):
                f = (q + 0.5) / n
                px, py, pz = ax + f * ex, ay + f * ey, az + f * ez
                free = False
                for side in (1.0, -1.0):
                    cx, cy = px + side * radius * nx, py + side * radius * ny
                    if _side_free(cx, cy, pz, boxes, near, n_near, lower, upper, reach, clearance):
                        free = True
                        break
                if not free:
                    total += piece
        out[i] = total
    return out
