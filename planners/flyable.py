"""The flown geometry of a waypoint path: corners rounded with a turn radius, a first turn.

A fixed-wing UAV cannot fly a polyline's corners. With a turn radius ``R`` (metres) the
path that is planned, costed and checked for collisions is the one flown
(:class:`planners.problem.Problem` with ``turn_radius=R``); this module is its pure
numpy geometry, written to be obviously correct. The batch kernel that evaluates
thousands of such paths per second (:mod:`planners.flyable_kernel`) is checked against it.

Horizontal plane
----------------
Waypoints ``P_0 .. P_{K-1}`` (3D), horizontal projections ``p_i``, segment directions
``u_i`` and horizontal lengths ``L_i``. An interior waypoint ``i`` with turn angle
``a_i`` in ``[0, pi]`` is rounded by an arc of radius ``R`` tangent to both segments
(a *fillet*): tangent length ``t_i = R tan(a_i / 2)``, tangent points
``p_i - t_i u_{i-1}`` and ``p_i + t_i u_i``, sweep ``a_i``, centre on the inner bisector.
Neighbouring fillets need room, ``t_i + t_{i+1} <= L_i`` on every segment; the shortfall
is the *room violation* (metres, see :func:`flyable_path`), never silently approximated.
A turn near ``pi`` needs a huge tangent length and so is always a shortfall: a reversal
is possible only as the first turn.

First turn
----------
With ``start_heading`` ``psi0`` (radians, the guidance's ``psi``: x east, y north, ``psi``
measured from x toward y) the UAV leaves ``P_0`` on a circle of radius ``R`` tangent to
``psi0`` (left, counter-clockwise, or right, clockwise) until its heading points at
``p_1``, then flies the tangent line. Of the two sides, the feasible one with the
shorter arc + tangent is flown; a side is infeasible when ``p_1`` lies inside its circle,
and when both are, the *start violation* is ``R - distance(p_1, centre)`` (the smaller of
the two) and the path is drawn as if it had no start heading. The tangent point ``Q``
replaces ``P_0`` as the start of segment 0 (so the fillet at ``P_1`` needs
``t_1 <= |p_1 - Q|``). There is no heading constraint at the goal.

Altitude
--------
*Stations*: ``s_0 = 0`` at ``P_0``, ``s_i`` the horizontal arc length at the middle of
fillet ``i`` (at ``P_i`` when ``a_i = 0``), the last at the goal; ``z`` is linear in
horizontal arc length between stations, so every piece (line, half-fillet, first turn)
has a constant slope. The slope ``|dz| / ds`` of every station interval must be at most
``max_slope``; the default :data:`DEFAULT_MAX_SLOPE` is ``tan(40 deg)``, the climb and
descent limit of :class:`guidance.model.UAVParams`. The excess ``|dz| - max_slope ds``
(metres) is the *slope violation*.

Cost
----
Eq. 1 of the flown path: over station intervals, ``sqrt(ds^2 + dz^2)`` (exact for a
constant slope) ``+ k_c climb - k_d descent``.

Degenerate input
----------------
A segment of zero horizontal length takes the direction of the segment before it
(or after it, at the start); it has no room, so a turn next to it is a room shortfall,
and any altitude change along it is a slope violation. An exact reversal (turn angle
``pi``) is taken as a left turn. When a fillet has no room its tangent length is
scaled down to fit (a smaller radius) so that the geometry stays defined for the
collision test of an infeasible path; its shortfall is reported.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .cost import CostModel

__all__ = [
    "Piece",
    "FlyablePath",
    "flyable_path",
    "DEFAULT_MAX_SLOPE",
    "MAX_BANK",
    "GRAVITY",
    "min_turn_radius",
    "check_turn_radius",
]

#: Default climb/descent limit of the flown path: ``tan(40 deg)`` (horizontal slope),
#: the flight-path angle limit of :class:`guidance.model.UAVParams`.
DEFAULT_MAX_SLOPE = math.tan(math.radians(40.0))

#: Bank limit (rad) behind the minimum turn radius, as :class:`guidance.model.UAVParams`.
MAX_BANK = math.radians(45.0)

#: Gravitational acceleration (m/s^2), as :class:`guidance.model.UAVParams`.
GRAVITY = 9.81

_TWO_PI = 2.0 * math.pi
#: A first-turn sweep this close to a full circle is taken as no turn (rounding of the
#: angle arithmetic when ``p_1`` lies straight ahead).
_SWEEP_TOL = 1e-9


def min_turn_radius(speed: float, max_bank: float = MAX_BANK, g: float = GRAVITY) -> float:
    """Minimum turn radius in level flight, ``speed^2 / (g tan(max_bank))`` (m).

    >>> round(min_turn_radius(12.0), 2)
    14.68
    """
    return float(speed) ** 2 / (g * math.tan(max_bank))


def check_turn_radius(turn_radius: object, speed: float | None = None) -> float:
    """Validate a turn radius (finite, > 0, and not below the UAV's minimum at ``speed``).

    Returns
    -------
    float

    Raises
    ------
    ValueError
        With the reason; below the minimum, the message says to plan with headroom.
    """
    if isinstance(turn_radius, bool) or not isinstance(turn_radius, (int, float, np.integer, np.floating)):
        raise ValueError(f"turn_radius: expected a number (m), got {turn_radius!r}")
    r = float(turn_radius)
    if not math.isfinite(r) or r <= 0:
        raise ValueError(f"turn_radius: must be finite and > 0 (m), got {turn_radius!r}")
    if speed is not None:
        r_min = min_turn_radius(speed)
        if r < r_min:
            raise ValueError(
                f"turn_radius: {r:g} m is below the minimum turn radius {r_min:.2f} m at {float(speed):g} m/s "
                f"(bank limit 45 deg); plan with headroom, e.g. {1.2 * r_min:.1f} m (1.2 x the minimum)"
            )
    return r


@dataclass(frozen=True)
class Piece:
    """One piece of a flown path, of constant slope: a line or a circular arc.

    Attributes
    ----------
    is_arc : bool
    start, end : ndarray, shape (3,)
    center : ndarray, shape (2,)
        Arc centre (horizontal); NaN for lines.
    radius : float
        Arc radius (m); ``inf`` for lines. Equal to the turn radius except for fillets
        scaled down for lack of room (then the path has a room violation).
    turn : int
        +1 counter-clockwise (left), -1 clockwise (right), 0 line.
    heading0 : float
        Horizontal course at the start (rad, from x toward y).
    sweep : float
        Signed arc angle (rad), ``turn * |sweep|``; 0 for lines.
    length_h : float
        Horizontal length (m).
    z0, z1 : float
        Altitude at the start and end (linear in horizontal arc length in between).
    """

    is_arc: bool
    start: np.ndarray
    end: np.ndarray
    center: np.ndarray
    radius: float
    turn: int
    heading0: float
    sweep: float
    length_h: float
    z0: float
    z1: float

    @property
    def length(self) -> float:
        """3D length (m): ``sqrt(length_h^2 + (z1 - z0)^2)`` (a constant slope)."""
        return math.hypot(self.length_h, self.z1 - self.z0)

    def heading_at(self, f: np.ndarray | float) -> np.ndarray:
        """Horizontal course (rad) at fraction ``f`` in ``[0, 1]`` of the piece."""
        return self.heading0 + self.sweep * np.asarray(f, dtype=float)

    def point_at(self, f: np.ndarray | float) -> np.ndarray:
        """Points at fractions ``f`` in ``[0, 1]`` (of the horizontal and the 3D length alike).

        Returns
        -------
        ndarray, shape (3,) for a scalar ``f``, else ``f.shape + (3,)``
        """
        f = np.asarray(f, dtype=float)
        out = np.empty(f.shape + (3,))
        if self.is_arc:
            theta = self.heading_at(f) - self.turn * (math.pi / 2.0)
            out[..., 0] = self.center[0] + self.radius * np.cos(theta)
            out[..., 1] = self.center[1] + self.radius * np.sin(theta)
        else:
            out[..., 0] = self.start[0] + f * (self.end[0] - self.start[0])
            out[..., 1] = self.start[1] + f * (self.end[1] - self.start[1])
        out[..., 2] = self.z0 + f * (self.z1 - self.z0)
        return out


@dataclass(frozen=True)
class FlyablePath:
    """The flown geometry of a waypoint path (:func:`flyable_path`).

    Attributes
    ----------
    pieces : tuple of Piece
        In flight order, never empty; consecutive pieces share end points (to rounding).
        Pieces of zero length are left out (a vertical segment is kept, as a line of zero
        horizontal length).
    turn_radius : float
    start_heading : float or None
    max_slope : float
    stations : ndarray, shape (K, 2)
        ``(s, z)``: horizontal arc length and altitude at each waypoint's station.
    room_violation, slope_violation, start_violation : float
        Metres; 0 exactly when that part is flyable.
    """

    pieces: tuple[Piece, ...]
    turn_radius: float
    start_heading: float | None
    max_slope: float
    stations: np.ndarray
    room_violation: float
    slope_violation: float
    start_violation: float

    @property
    def violation(self) -> float:
        """Sum of the room, slope and start violations (m); 0 exactly when flyable."""
        return self.room_violation + self.slope_violation + self.start_violation

    @property
    def length(self) -> float:
        """3D length of the flown path (m)."""
        return float(sum(p.length for p in self.pieces))

    @property
    def length_h(self) -> float:
        """Horizontal length of the flown path (m)."""
        return float(sum(p.length_h for p in self.pieces))

    def cost(self, cost_model: CostModel | None = None) -> float:
        """Eq. 1 cost of the flown path (no collision or limit term)."""
        cm = CostModel() if cost_model is None else cost_model
        ds = np.diff(self.stations[:, 0])
        dz = np.diff(self.stations[:, 1])
        c = np.sqrt(ds * ds + dz * dz) + cm.k_c * np.maximum(dz, 0.0) - cm.k_d * np.maximum(-dz, 0.0)
        return float(c.sum())

    def _cum(self) -> np.ndarray:
        return np.concatenate([[0.0], np.cumsum([p.length for p in self.pieces])])

    def point_at(self, s: float) -> np.ndarray:
        """Position (3,) after flying ``s`` metres (3D arc length; clipped to the path)."""
        cum = self._cum()
        if not self.pieces:
            return np.full(3, np.nan)
        s = min(max(float(s), 0.0), float(cum[-1]))
        k = min(int(np.searchsorted(cum, s, side="right")) - 1, len(self.pieces) - 1)
        span = cum[k + 1] - cum[k]
        return self.pieces[k].point_at(0.0 if span <= 0 else (s - cum[k]) / span)

    def sample(self, step: float) -> np.ndarray:
        """Points every ``step`` metres of 3D arc length, and the end, shape (n, 3)."""
        if not step > 0:
            raise ValueError(f"FlyablePath.sample: step must be > 0, got {step!r}")
        total = self._cum()[-1]
        s = np.append(np.arange(0.0, total, float(step)), total)
        return np.array([self.point_at(v) for v in s])

    def chords(self, tol: float = 0.05) -> tuple[np.ndarray, np.ndarray]:
        """Vertices on the flown curve whose chords stay within ``tol`` of it, and the
        distance flown to each (3D arc length).

        Lines stay single segments; every arc is split into equal chords of angle at
        most ``min(2 acos(1 - tol / radius), pi / 2)`` (horizontal sagitta <= ``tol``).
        A chord flown in the time of its arc is within ``tol`` (horizontally, the sagitta)
        of the UAV at every instant (:mod:`planners.flyable_kernel`).

        Returns
        -------
        points : ndarray, shape (n, 3)
        distance : ndarray, shape (n,)
        """
        if not tol > 0:
            raise ValueError(f"FlyablePath.chords: tol must be > 0, got {tol!r}")
        pts = [self.pieces[0].start[None, :]]
        dist = [np.zeros(1)]
        flown = 0.0
        for p in self.pieces:
            n = 1
            if p.is_arc:
                ratio = 1.0 - tol / p.radius
                d_max = math.pi / 2 if ratio <= math.cos(math.pi / 4) else 2.0 * math.acos(ratio)
                n = max(1, math.ceil(abs(p.sweep) / d_max))
            f = np.arange(1, n + 1) / n
            pts.append(p.point_at(f))
            dist.append(flown + f * p.length)
            flown += p.length
        return np.vstack(pts), np.concatenate(dist)

    def densify(self, tol: float = 0.05) -> np.ndarray:
        """A polyline within ``tol`` metres (horizontal sagitta) of the flown curve, shape (n, 3);
        its vertices lie on the curve (:meth:`chords`)."""
        return self.chords(tol)[0]


# -- construction ---------------------------------------------------------------------------


def _arc_point(center: np.ndarray, radius: float, turn: int, heading: float) -> np.ndarray:
    theta = heading - turn * (math.pi / 2.0)
    return np.array([center[0] + radius * math.cos(theta), center[1] + radius * math.sin(theta)])


def _start_turn(p0: np.ndarray, p1: np.ndarray, psi0: float, r: float):
    """The first turn from ``p0`` at heading ``psi0`` toward ``p1``.

    Returns ``(side, center, sweep_abs, q, violation)``: ``side`` +1/-1 (0 when both sides
    are infeasible), the circle centre, the unsigned sweep, the tangent point ``q``. When
    ``p1`` is ``p0`` horizontally there is no first turn (sweep 0).
    """
    best = None
    worst_gap = math.inf
    if p1[0] == p0[0] and p1[1] == p0[1]:  # nothing to turn toward: no first turn
        return 1, None, 0.0, p0, 0.0
    for side in (1, -1):
        # centre to the left (side +1) or right (side -1) of the heading
        c = p0 + side * r * np.array([-math.sin(psi0), math.cos(psi0)])
        w = p1 - c
        d = math.hypot(w[0], w[1])
        if d < r:
            worst_gap = min(worst_gap, r - d)
            continue
        tan_len = math.sqrt(max(d * d - r * r, 0.0))
        # heading on the tangent line to p1: the direction of w turned by atan2(r, tan_len)
        # toward the turn side (right triangle centre / tangent point / p1)
        h = math.atan2(w[1], w[0]) + side * math.atan2(r, tan_len)
        sweep = ((h - psi0) * side) % _TWO_PI
        if sweep > _TWO_PI - _SWEEP_TOL:
            sweep = 0.0
        q = _arc_point(c, r, side, psi0 + side * sweep)
        total = r * sweep + tan_len
        if best is None or total < best[0]:
            best = (total, side, c, sweep, q)
    if best is None:
        return 0, None, 0.0, p0, worst_gap
    _, side, c, sweep, q = best
    return side, c, sweep, q, 0.0


def _directions(d: np.ndarray, lengths: np.ndarray, fallback: np.ndarray) -> np.ndarray:
    """Unit directions of the segments; a zero-length one inherits its neighbour's."""
    u = np.zeros_like(d)
    nz = lengths > 0
    u[nz] = d[nz] / lengths[nz, None]
    if not nz.any():
        u[:] = fallback
        return u
    first = int(np.argmax(nz))
    u[:first] = u[first]
    for i in range(first + 1, len(u)):
        if not nz[i]:
            u[i] = u[i - 1]
    return u


def _line(a: np.ndarray, b: np.ndarray, heading: float) -> dict:
    return dict(is_arc=False, start=a, end=b, center=np.full(2, np.nan), radius=math.inf, turn=0,
                heading0=heading, sweep=0.0, length_h=float(math.hypot(*(b - a))))


def _arc(a: np.ndarray, b: np.ndarray, c: np.ndarray, r: float, turn: int, heading: float, sweep_abs: float) -> dict:
    return dict(is_arc=True, start=a, end=b, center=c, radius=r, turn=turn, heading0=heading,
                sweep=turn * sweep_abs, length_h=r * sweep_abs)


def flyable_path(
    path: np.ndarray,
    turn_radius: float,
    start_heading: float | None = None,
    *,
    max_slope: float | None = None,
) -> FlyablePath:
    """The path a UAV with turn radius ``turn_radius`` flies through ``path`` (module notes).

    Parameters
    ----------
    path : array_like, shape (K, 3), metres
        Start, waypoints, goal (``K >= 2``).
    turn_radius : float, metres
    start_heading : float, radians, optional
        Heading at ``path[0]`` (the guidance's ``psi``).
    max_slope : float, optional
        Largest ``|dz| / ds`` per station interval; default :data:`DEFAULT_MAX_SLOPE`.

    Returns
    -------
    FlyablePath

    Raises
    ------
    ValueError
        On a malformed or non-finite path, radius, heading or slope.
    """
    P = np.asarray(path, dtype=float)
    if P.ndim != 2 or P.shape[1] != 3 or P.shape[0] < 2 or not np.all(np.isfinite(P)):
        raise ValueError(f"flyable_path: expected a finite path of shape (K, 3) with K >= 2, got {P.shape}")
    r = check_turn_radius(turn_radius)
    slope = DEFAULT_MAX_SLOPE if max_slope is None else float(max_slope)
    if not (math.isfinite(slope) and slope > 0):
        raise ValueError(f"flyable_path: max_slope must be finite and > 0, got {max_slope!r}")
    if start_heading is not None and not math.isfinite(float(start_heading)):
        raise ValueError(f"flyable_path: start_heading must be finite, got {start_heading!r}")
    k = P.shape[0]
    xy, z = P[:, :2], P[:, 2]
    horiz: list[tuple[int, dict]] = []  # (station interval, piece without altitude)
    start_violation = 0.0
    q = xy[0]
    fallback = np.array([1.0, 0.0])
    if start_heading is not None:
        psi0 = float(start_heading)
        fallback = np.array([math.cos(psi0), math.sin(psi0)])
        side, c, sweep, q, start_violation = _start_turn(xy[0], xy[1], psi0, r)
        if side == 0:
            q = xy[0]
        elif sweep > 0.0:
            horiz.append((0, _arc(xy[0], q, c, r, side, psi0, sweep)))
    d = np.diff(xy, axis=0)
    d[0] = xy[1] - q
    seg_len = np.hypot(d[:, 0], d[:, 1])
    u = _directions(d, seg_len, fallback)
    # turn angles and tangent lengths at the interior waypoints (0 at start and goal)
    cross = u[:-1, 0] * u[1:, 1] - u[:-1, 1] * u[1:, 0]
    dot = np.einsum("ij,ij->i", u[:-1], u[1:])
    angle = np.concatenate([[0.0], np.arctan2(np.abs(cross), dot), [0.0]])
    turn = np.concatenate([[0], np.where(cross < 0, -1, 1), [0]]).astype(int)
    tan_half = np.tan(angle / 2.0)
    t = r * tan_half
    need = t[:-1] + t[1:]
    shortfall = np.maximum(need - seg_len, 0.0)
    room_violation = float(np.minimum(shortfall, seg_len + r).sum())
    with np.errstate(divide="ignore", invalid="ignore"):
        fit = np.where(need > seg_len, seg_len / need, 1.0)
    fit_v = np.minimum(np.concatenate([[1.0], fit]), np.concatenate([fit, [1.0]]))
    t_fit = t * fit_v
    heading = np.arctan2(u[:, 1], u[:, 0])
    second_half = None  # of the fillet at the start of the current segment
    for j in range(k - 1):  # segment j: from (after fillet j) to (before fillet j + 1)
        a = q if j == 0 else xy[j] + t_fit[j] * u[j]
        b = xy[j + 1] - t_fit[j + 1] * u[j]
        if second_half is not None:
            horiz.append((j, second_half))
            second_half = None
        horiz.append((j, _line(a, b, float(heading[j]))))
        i = j + 1
        if i < k - 1 and angle[i] > 0:
            ri = t_fit[i] / tan_half[i]
            c = b + turn[i] * ri * np.array([-u[j, 1], u[j, 0]])
            half = angle[i] / 2.0
            mid_heading = float(heading[j]) + turn[i] * half
            m = _arc_point(c, ri, int(turn[i]), mid_heading)
            horiz.append((j, _arc(b, m, c, ri, int(turn[i]), float(heading[j]), half)))
            second_half = _arc(m, xy[i] + t_fit[i] * u[i], c, ri, int(turn[i]), mid_heading, half)
    return _with_altitude(horiz, z, r, start_heading, slope, room_violation, start_violation)


def _with_altitude(horiz, z, r, start_heading, slope, room_violation, start_violation) -> FlyablePath:
    """Altitude linear in horizontal arc length between stations; drop empty pieces."""
    k = len(z)
    ds = np.zeros(k - 1)
    for j, p in horiz:
        ds[j] += p["length_h"]
    dz = np.diff(z)
    pieces = []
    acc = np.zeros(k - 1)
    for j, p in horiz:
        if p["length_h"] == 0.0 and not (ds[j] == 0.0 and dz[j] != 0.0 and not p["is_arc"]):
            continue
        f0 = acc[j] / ds[j] if ds[j] > 0 else 0.0
        acc[j] += p["length_h"]
        f1 = acc[j] / ds[j] if ds[j] > 0 else 1.0
        z0 = float(z[j] + f0 * dz[j])
        z1 = float(z[j + 1]) if f1 >= 1.0 else float(z[j] + f1 * dz[j])
        pieces.append(
            Piece(
                is_arc=p["is_arc"],
                start=np.array([p["start"][0], p["start"][1], z0]),
                end=np.array([p["end"][0], p["end"][1], z1]),
                center=np.asarray(p["center"], dtype=float),
                radius=float(p["radius"]),
                turn=int(p["turn"]),
                heading0=float(p["heading0"]),
                sweep=float(p["sweep"]),
                length_h=float(p["length_h"]),
                z0=z0,
                z1=z1,
            )
        )
    if not pieces:  # every point the same: one empty line, so a path always has a piece
        p0 = np.array([*horiz[0][1]["start"], z[0]])
        pieces.append(Piece(False, p0, p0.copy(), np.full(2, np.nan), math.inf, 0, float(horiz[0][1]["heading0"]),
                            0.0, 0.0, float(z[0]), float(z[0])))
    stations = np.column_stack([np.concatenate([[0.0], np.cumsum(ds)]), z])
    slope_violation = float(np.maximum(np.abs(dz) - slope * ds, 0.0).sum())
    return FlyablePath(
        pieces=tuple(pieces),
        turn_radius=r,
        start_heading=None if start_heading is None else float(start_heading),
        max_slope=slope,
        stations=stations,
        room_violation=room_violation,
        slope_violation=slope_violation,
        start_violation=float(start_violation),
    )
