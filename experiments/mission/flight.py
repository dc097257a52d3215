"""The flight check: a path flown by a copy of the guidance against the known obstacles, and how flights compare."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from guidance import PathFollower
from planners.collision import segments_hit_boxes

from .state import Contact

__all__ = ["Flight", "fly", "better_flight", "better_candidate", "flight_contact"]


@dataclass(frozen=True)
class Flight:
    """A path flown by the guidance against the known obstacles: the smallest distance
    (m; 0 when it touches one, -1 for no path) and, when it touches, the flight time
    to the first contact with the contact point, flight direction and box."""

    margin: float
    t_contact: float = math.inf
    point: np.ndarray | None = None
    direction: np.ndarray | None = None
    box: np.ndarray | None = None


def fly(f: PathFollower, boxes: np.ndarray, *, speed: float, dt: float) -> Flight:
    """Fly the follower ``f`` (a copy, consumed) to the end of its path against ``boxes`` (M, 6), not inflated.

    A planned path is feasible with the clearance, but the guidance law flies a sharp
    corner (or the turn from the current heading into a new path) wider than the
    clearance; this check catches it before the path is used.
    """
    if boxes.shape[0] == 0:
        return Flight(math.inf)
    w = np.asarray(f.waypoints, dtype=float)
    length = float(np.linalg.norm(np.diff(w, axis=0), axis=1).sum())
    n_max = int(1.5 * length / (speed * dt)) + 200
    pts = [np.asarray(f.state, dtype=float)[:3].copy()]
    for _ in range(n_max):
        if f.done:
            break
        f.step(dt)
        pts.append(np.asarray(f.state, dtype=float)[:3].copy())
    p = np.array(pts)
    if len(p) >= 2:
        hit = segments_hit_boxes(p[:-1], p[1:], boxes)
        seg_hit = hit.any(axis=1)
        if seg_hit.any():
            k = int(np.argmax(seg_hit))
            j = int(np.argmax(hit[k]))
            return Flight(0.0, float(k + 1) * dt, p[k].copy(), p[k + 1] - p[k], boxes[j].copy())
    d = np.maximum(0.0, np.maximum(boxes[None, :, :3] - p[:, None, :], p[:, None, :] - boxes[None, :, 3:]))
    return Flight(float(np.sqrt((d * d).sum(axis=2)).min()))


def better_flight(a: Flight, b: Flight) -> bool:
    """Whether flight ``a`` is better than ``b``: a larger distance, or, when both
    touch, a later contact."""
    if a.margin > 0.0 or b.margin > 0.0:
        return a.margin > b.margin
    return a.t_contact > b.t_contact


def better_candidate(a: tuple, b: tuple, good: float) -> bool:
    """Order of plan attempts ``(flight, result, problem)``: a feasible path first, then
    a flight at least ``good`` metres from the obstacles, the lower cost among those,
    else the better flight."""
    fa, ra, _ = a
    fb, rb, _ = b
    if bool(ra.feasible) != bool(rb.feasible):
        return bool(ra.feasible)
    if not ra.feasible:
        return False
    ga, gb = fa.margin >= good, fb.margin >= good
    if ga != gb:
        return ga
    if ga:
        return float(ra.cost) < float(rb.cost)
    return better_flight(fa, fb)


def flight_contact(flight: Flight, t0: float) -> Contact | None:
    """The contact of a flight that starts at ``t0``, or None when it does not touch."""
    if flight.margin != 0.0 or flight.point is None:
        return None
    return Contact(t0 + flight.t_contact, flight.point, flight.direction, flight.box)
