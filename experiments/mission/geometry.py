"""Small geometry of the mission: point-to-box distances, polyline clean-up, the time to maneuver."""

from __future__ import annotations

import math

import numpy as np

from guidance import PathFollower
from guidance.kernel import PY
from guidance.tracking import Track, arc_errors, line_errors

__all__ = ["point_box_distance", "dedupe", "time_to_maneuver", "flown_remaining", "track_points"]

#: Chord tolerance (m) of the polylines that stand for flown arcs in conflict checks.
ARC_TOL = 0.25


def point_box_distance(p: np.ndarray, boxes: np.ndarray) -> np.ndarray:
    """Euclidean distance (M,) from point ``p`` (3,) to closed boxes (M, 6); 0 inside."""
    if boxes.shape[0] == 0:
        return np.zeros(0)
    d = np.maximum(0.0, np.maximum(boxes[:, :3] - p, p - boxes[:, 3:]))
    return np.sqrt((d * d).sum(axis=1))


def dedupe(path: np.ndarray, tol: float = 1e-9) -> np.ndarray:
    """``path`` without points closer than ``tol`` to the previous kept one (at least 2 points)."""
    keep = [0]
    for i in range(1, len(path)):
        if np.linalg.norm(path[i] - path[keep[-1]]) > tol:
            keep.append(i)
    out = path[keep]
    if len(out) < 2:
        out = np.vstack([path[0], path[-1]])
    return out


def time_to_maneuver(
    t_collide: float, contact: np.ndarray, direction: np.ndarray, box: np.ndarray, *, speed: float,
    turn_radius: float, max_climb: float, settle_s: float = 0.5, max_turn: float = math.radians(60.0),
    turn_room: float | None = None,
) -> tuple[float, str]:
    """Time to maneuver ``T_m`` for a contact predicted ``t_collide`` seconds ahead.

    Parameters
    ----------
    t_collide : float, s
        ``T_c``.
    contact : ndarray, shape (3,), metres
        Where the planned path first touches the (inflated) box.
    direction : ndarray, shape (3,)
        Path direction at the contact.
    box : ndarray, shape (6,), metres
        The box at the contact time.
    speed : float, m/s
    turn_radius : float, metres
        Minimum turn radius.
    max_climb : float, rad
        Maximum climb angle.
    settle_s : float, s
        Guidance reaction time.
    max_turn : float, rad
        Largest heading change a new path may ask for at the maneuver point.
    turn_room : float, metres, optional
        Along-track distance of the turn away, instead of the arc to the box's side:
        a flyable mission gives ``2 R`` (the first turn of a replan starts from whatever
        heading the UAV has at the maneuver point, possibly mid-turn toward the box, and
        any turn of radius ``R`` stays within ``2 R`` of where it starts).

    Returns
    -------
    t_maneuver : float, s
        ``T_c - min(x_turn, x_climb) / V - settle_s`` (see :mod:`experiments.mission`); may be <= 0.
    how : str
        ``"turn"`` or ``"climb"``: the cheaper avoidance (the text of the conflict event).
    """
    c = np.asarray(contact, dtype=float)
    d = np.asarray(direction, dtype=float)
    h = np.hypot(d[0], d[1])
    if turn_room is not None:
        x_turn = float(turn_room)
    elif h > 1e-9:
        n = np.array([-d[1] / h, d[0] / h])
        corners = np.array([[box[0], box[1]], [box[3], box[1]], [box[3], box[4]], [box[0], box[4]]]) - c[:2]
        proj = corners @ n
        w = max(0.0, min(float(proj.max()), float(-proj.min())))
        r = float(turn_radius)
        x_arc = math.sqrt(w * (2.0 * r - w)) if w < r else r
        x_turn = max(x_arc, w / math.tan(max_turn))
    else:
        x_turn = 0.0
    climb = max(0.0, float(box[5]) - float(c[2]))
    x_climb = climb / math.tan(max_climb)
    x_m = min(x_turn, x_climb)
    how = "turn" if x_turn <= x_climb else "climb"
    return float(t_collide) - x_m / float(speed) - float(settle_s), how


def _piece_points(p, s_from: float, tol: float) -> list[np.ndarray]:
    """Points of a track piece after horizontal progress ``s_from`` to its end (chords within ``tol``)."""
    L = p.length_h
    if p.is_arc:
        ratio = max(-1.0, 1.0 - tol / p.r)
        d_max = min(2.0 * math.acos(ratio), math.pi / 4)
        n = max(1, math.ceil((L - s_from) / p.r / d_max))
        s = np.linspace(s_from, L, n + 1)[1:]
        ang = p.ang0 + p.turn * s / p.r
        xy = np.column_stack([p.cx + p.r * np.cos(ang), p.cy + p.r * np.sin(ang)])
    else:
        s = np.array([L])
        xy = np.array([[p.ax + p.ch * L, p.ay + p.sh * L]])
    return [np.column_stack([xy, p.z0 + p.slope * s])]


def track_points(track: Track, x: float, y: float, tol: float = ARC_TOL) -> list[np.ndarray]:
    """The tracked geometry after the point of the current piece nearest to ``(x, y)``,
    as chord vertices (arcs within ``tol`` m), in flight order."""
    if not track.pieces:
        return []
    p = track.pieces[track.piece]
    if p.is_arc:
        prog = arc_errors(PY, x, y, p.cx, p.cy, p.r, p.turn, p.ang0)[0]
    else:
        prog = line_errors(PY, x, y, p.ax, p.ay, p.ch, p.sh)[0]
    out = _piece_points(p, min(max(float(prog), 0.0), p.length_h), tol)
    for q in track.pieces[track.piece + 1 :]:
        out += _piece_points(q, 0.0, tol)
    return out


def flown_remaining(f: PathFollower, tol: float = ARC_TOL) -> np.ndarray:
    """What a flyable follower (``turn_radius`` set) still flies: its position, then the
    tracked geometry (arcs as chords within ``tol`` m) to the goal, shape (n, 3).

    This is the remaining plan of conflict checks and shared plans: the polyline of the
    waypoints would put a rounded corner up to ``R (1 / cos(a / 2) - 1)`` metres away
    (7.3 m for a 90 deg turn at R = 17.6 m).
    """
    pos = np.asarray(f.state, dtype=float)[:3]
    goal = np.asarray(f.waypoints, dtype=float)[-1]
    pts = [pos[None]]
    if f.track is not None and not f.done:
        pts += track_points(f.track, float(pos[0]), float(pos[1]), tol)
    pts.append(goal[None])
    return dedupe(np.vstack(pts))
