"""The contingency of a flyable mission: a loiter circle beside the track.

Why a loiter circle. A fixed-wing UAV cannot stop; of the fallbacks it can always
fly, a circle of radius ``R`` tangent to its heading at the maneuver point

* needs the least room: it stays within ``2 R`` of the maneuver point (one side of the
  track), where a return along the flown track needs the same 180 deg turn *and* the
  track behind, which pop-ups may have closed since, and a climb needs
  ``h / tan(20 deg)`` metres ahead (2.7 h), more than any turn for boxes taller than 13 m;
* starts at once: it is the first turn of a flyable path from the UAV's heading, so
  the tracker flies it within its bound from the moment it is handed over;
* can be flown for as long as replanning takes: the UAV keeps replanning toward its
  goal from points on the circle and leaves it with the first good path.

The circle is a waypoint path the flyable model rounds exactly into a circle: the
square circumscribing it, entered at the middle of a side, each 90 deg corner filleted
with radius ``R`` (tangent length ``R``: the fillets just fit). It is checked like any
plan (:meth:`planners.Problem.evaluate` with ``turn_radius`` and ``start_heading``, the
time-aware model for moving obstacles and other UAVs) against the obstacles the UAV
knows, grown by the conflict-check clearance (which covers the tracking bound), inside
the bounds shrunk by the tracking bound.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["loiter_path", "LOITER_SIDES"]

#: Sides tried, in order: +1 left (counter-clockwise), -1 right.
LOITER_SIDES = (1, -1)
#: The square is this much larger than the circle's (relative), so that the fillets' room is not short by rounding.
_SLACK = 1e-6


def loiter_path(pos: np.ndarray, heading: float, radius: float, side: int, laps: int) -> np.ndarray:
    """Waypoints whose flyable geometry (radius ``radius``, start heading ``heading``) is
    ``laps`` circles of that radius, tangent to ``heading`` at ``pos``, on ``side``
    (+1 left, -1 right), level at ``pos``'s altitude, ending back at ``pos``.

    Returns
    -------
    ndarray, shape (4 laps + 2, 3)
    """
    if side not in (1, -1) or laps < 1 or not radius > 0:
        raise ValueError(f"loiter_path: side must be +1 or -1, laps >= 1 and radius > 0, got {side!r}, {laps!r}, {radius!r}")
    p = np.asarray(pos, dtype=float)
    r = float(radius) * (1.0 + _SLACK)
    h = np.array([math.cos(heading), math.sin(heading), 0.0])
    n = side * np.array([-math.sin(heading), math.cos(heading), 0.0])
    corners = [p + r * h, p + r * h + 2 * r * n, p - r * h + 2 * r * n, p - r * h]
    return np.vstack([p] + corners * int(laps) + [p])
