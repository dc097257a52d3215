"""Flight limits as path constraints: maximum turn at a waypoint and maximum slope.

The paper's UAVs have "maximum descent and ascent rates, and maximum turn radius
constraints" (Section II.B). A polyline that turns more sharply at a waypoint than
the guidance law can follow, or climbs more steeply than the UAV can, is flown off
the planned path and may meet the obstacles it was planned around. These limits
make such paths infeasible in the shared model, for every planner: the violation
they add is 0 exactly when every waypoint turns by at most ``max_turn`` and every
segment's slope ``|dz| / horizontal length`` is at most ``max_slope``.

Violation terms (metres, added to the obstacle violation):

* turn: ``(angle - max_turn) * min(len_in, len_out) + CONTACT_VIOLATION`` for each
  interior waypoint whose 3D heading change exceeds ``max_turn`` (zero-length
  segments are skipped: they define no direction);
* slope: ``|dz| - max_slope * horizontal`` for each segment steeper than ``max_slope``.
"""

from __future__ import annotations

import math

import numpy as np

from .collision import CONTACT_VIOLATION

__all__ = ["limit_violations"]


def limit_violations(paths: np.ndarray, *, max_turn: float | None = None, max_slope: float | None = None) -> np.ndarray:
    """Violation of the flight limits for a batch of paths.

    Parameters
    ----------
    paths : ndarray, shape (N, K, 3), metres
    max_turn : float, radians, optional
        Largest heading change at an interior waypoint (angle between the incoming and
        outgoing segment directions, in 3D).
    max_slope : float, optional
        Largest ``|dz| / horizontal length`` of a segment (``tan`` of the largest
        climb or descent angle).

    Returns
    -------
    ndarray, shape (N,)
        0 where the limits hold.
    """
    p = np.asarray(paths, dtype=float)
    out = np.zeros(p.shape[0])
    if p.shape[1] < 2:
        return out
    d = np.diff(p, axis=1)  # (N, K-1, 3)
    length = np.sqrt((d * d).sum(axis=2))
    if max_slope is not None:
        horiz = np.hypot(d[..., 0], d[..., 1])
        out += np.maximum(np.abs(d[..., 2]) - max_slope * horiz, 0.0).sum(axis=1)
    if max_turn is not None and p.shape[1] >= 3:
        a, b = d[:, :-1], d[:, 1:]
        la, lb = length[:, :-1], length[:, 1:]
        ok = (la > 0) & (lb > 0)
        with np.errstate(invalid="ignore", divide="ignore"):
            cos = np.where(ok, (a * b).sum(axis=2) / (la * lb), 1.0)
        angle = np.arccos(np.clip(cos, -1.0, 1.0))
        excess = angle - max_turn
        bad = ok & (excess > 1e-12)
        out += np.where(bad, excess * np.minimum(la, lb) + CONTACT_VIOLATION, 0.0).sum(axis=1)
    return out
