"""Small geometry of the mission: point-to-box distances, polyline clean-up, the time to maneuver."""

from __future__ import annotations

import math

import numpy as np

__all__ = ["point_box_distance", "dedupe", "time_to_maneuver"]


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
    if h > 1e-9:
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
