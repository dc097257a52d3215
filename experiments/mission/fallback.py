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
from dataclasses import dataclass

import numpy as np

__all__ = ["loiter_path", "LOITER_SIDES", "FallbackKind", "FALLBACK_KINDS"]

#: Sides tried, in order: +1 left (counter-clockwise), -1 right.
LOITER_SIDES = (1, -1)


@dataclass(frozen=True)
class FallbackKind:
    """One fallback manoeuvre: a loiter circle on ``side`` (+1 left, -1 right), level
    (``climb = False``) or a helix climbing at half the plans' slope limit (a UAV boxed
    in at its altitude climbs over what surrounds it while it replans)."""

    side: int
    climb: bool = False

    @property
    def label(self) -> str:
        """The text of events: ``"loiter left"``, ``"climbing loiter right"``."""
        return ("climbing " if self.climb else "") + "loiter " + ("left" if self.side > 0 else "right")


#: The fallbacks tried at each branch point, in order of preference among equals.
FALLBACK_KINDS = (FallbackKind(1), FallbackKind(-1), FallbackKind(1, True), FallbackKind(-1, True))
#: The square is this much larger than the circle's (relative), so that the fillets' room is not short by rounding.
_SLACK = 1e-6


def loiter_path(pos: np.ndarray, heading: float, radius: float, side: int, laps: int, climb: float = 0.0) -> np.ndarray:
    """Waypoints whose flyable geometry (radius ``radius``, start heading ``heading``) is
    ``laps`` circles of that radius, tangent to ``heading`` at ``pos``, on ``side``
    (+1 left, -1 right), ending above (or at) ``pos``.

    ``climb`` (rise over horizontal run, >= 0) makes it a helix: the flyable model's
    altitude is linear in arc length between the middles of the fillets (its stations),
    so each waypoint is raised by ``climb`` times the arc length to its station (a
    quarter circle between corners, an eighth at both ends): a constant slope ``climb``.

    Returns
    -------
    ndarray, shape (4 laps + 2, 3)
    """
    if side not in (1, -1) or laps < 1 or not radius > 0 or not (math.isfinite(climb) and climb >= 0):
        raise ValueError(f"loiter_path: side must be +1 or -1, laps >= 1, radius > 0 and climb >= 0, "
                         f"got {side!r}, {laps!r}, {radius!r}, {climb!r}")
    p = np.asarray(pos, dtype=float)
    r = float(radius) * (1.0 + _SLACK)
    h = np.array([math.cos(heading), math.sin(heading), 0.0])
    n = side * np.array([-math.sin(heading), math.cos(heading), 0.0])
    corners = [p + r * h, p + r * h + 2 * r * n, p - r * h + 2 * r * n, p - r * h]
    out = np.vstack([p] + corners * int(laps) + [p])
    if climb > 0:
        quarter = 0.5 * math.pi * float(radius)
        s = np.concatenate([[0.0], 0.5 * quarter + quarter * np.arange(4 * int(laps)), [4 * int(laps) * quarter]])
        out[:, 2] += climb * s
    return out
