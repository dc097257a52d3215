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

How the length is measured, exactly. Along a segment ``p(t) = a + t (b - a)``, ``t`` in
[0, 1], the circle's centre on side ``+-1`` is ``p(t) +- R n_xy`` (``n_xy`` the segment's
horizontal normal; the x axis for a vertical segment). A side is blocked where the centre
is less than ``R + c`` from the footprint of an obstacle whose height range grown by ``c``
holds ``p(t)``'s altitude (a level loiter), or less than ``R + c`` inside the horizontal
bounds. For one obstacle that set of ``t`` is an interval: the centre runs along a line,
the points within ``R + c`` of a rectangle form a convex rounded rectangle (two grown
rectangles and four corner discs), and the altitude condition is an interval too. The
length without room is the segment's length times the measure of the ``t`` where both
sides are blocked. It is judged on the waypoint polyline, also for a flown problem, whose
fillets lie within ``R (sec(a / 2) - 1)`` of it: a preference needs no more. :func:`room_lengths`
is compiled (numba, :mod:`planners.room_kernel`) and agrees with the plain loop
:func:`planners.reference.room_length_reference`, which tests a point between every two
consecutive critical values of ``t`` instead of merging intervals.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from .broadphase import BoxGrid

__all__ = ["LoiterRoom", "room_lengths", "room_grid", "ROOM_GRID_MIN_BOXES"]

#: Box count from which :func:`room_grid` builds a broad phase for :func:`room_lengths`
#: (below it the scan of every box is as fast; ``uavplan bench --scale`` measures both).
ROOM_GRID_MIN_BOXES = 100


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

    Raises
    ------
    ValueError
        If a value is not finite or out of range.
    """

    radius: float
    clearance: float
    weight: float = 1.0

    def __post_init__(self) -> None:
        for name, strict in (("radius", True), ("clearance", False), ("weight", False)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float, np.floating, np.integer)) or not math.isfinite(v):
                raise ValueError(f"LoiterRoom.{name}: expected a finite number, got {v!r}")
            if v < 0 or (strict and v == 0):
                raise ValueError(f"LoiterRoom.{name}: must be {'>' if strict else '>='} 0, got {v!r}")
            object.__setattr__(self, name, float(v))


def room_grid(boxes: np.ndarray) -> BoxGrid:
    """The broad phase of :func:`room_lengths` over ``boxes`` (M, 6) (a
    :mod:`planners.broadphase` grid, :data:`~planners.broadphase.NO_GRID` below
    :data:`ROOM_GRID_MIN_BOXES` boxes): build it once per set of boxes."""
    from .broadphase import grid_for  # the kernels' modules import base, which imports this one

    return grid_for(boxes, min_boxes=ROOM_GRID_MIN_BOXES)


def room_lengths(paths: np.ndarray, boxes: np.ndarray, lower: np.ndarray, upper: np.ndarray,
                 room: LoiterRoom, grid: BoxGrid | None = None) -> np.ndarray:
    """Length without room (metres) of each path of a batch (module notes).

    Parameters
    ----------
    paths : ndarray, shape (N, K, 3)
    boxes : ndarray, shape (M, 6)
        The obstacles ``(xmin, ymin, zmin, xmax, ymax, zmax)``, not inflated.
    lower, upper : ndarray, shape (3,)
        The world's bounds.
    room : LoiterRoom
    grid : BoxGrid, optional
        :func:`room_grid` of ``boxes``: each segment then scans only the boxes the grid
        returns near it instead of every box (the same lengths, bit for bit).

    Returns
    -------
    ndarray, shape (N,)
    """
    from .broadphase import NO_GRID
    from .room_kernel import room_lengths_into

    arr = np.ascontiguousarray(paths, dtype=float)
    if arr.ndim != 3 or arr.shape[2] != 3:
        raise ValueError(f"room_lengths: expected paths of shape (N, K, 3), got {arr.shape}")
    b = np.ascontiguousarray(boxes, dtype=float).reshape(-1, 6)
    g = NO_GRID if grid is None else grid
    if g.active and g.n_boxes != b.shape[0]:
        raise ValueError(f"room_lengths: the grid indexes {g.n_boxes} boxes, got {b.shape[0]}")
    out = np.zeros(arr.shape[0])
    m = b.shape[0]
    near, stamp, cand = np.empty(m, dtype=np.int64), np.zeros(m, dtype=np.int64), np.empty(m + 1, dtype=np.int64)
    scratch = np.empty((4, m + 2))  # the two sides' blocked intervals (starts, ends)
    room_lengths_into(arr, b, np.ascontiguousarray(lower, dtype=float), np.ascontiguousarray(upper, dtype=float),
                      room.radius, room.clearance, g.arrays, near, stamp, cand, scratch, out)
    return out
