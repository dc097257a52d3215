"""Tracking the flown geometry of :class:`planners.Problem` with ``turn_radius=R``.

With a turn radius the planner costs and checks the path as flown
(:func:`planners.flyable.flyable_path`): corners rounded by arcs of radius ``R``, a first
turn from the start heading, altitude linear in horizontal arc length with a constant
slope on every piece. The tracker flies exactly that geometry.

Reference
---------
The UAV follows one piece at a time (a line or an arc; arcs longer than a quarter
turn are split, which leaves the geometry unchanged) and switches to the next piece
when its along-track progress passes the end of the current one (at the tangent
points); the path is done when it passes the end of the last piece. On the current
piece, from the UAV's horizontal position:

* line from ``(a_x, a_y)`` with course ``h``: progress ``s = (p - a) . d``, cross-track
  ``e_h = n . (p - a)`` (left +), tangent heading ``h``, curvature 0;
* arc of centre ``c``, radius ``r``, turn ``sigma`` (+1 left, -1 right): progress
  ``s = r sigma wrap(angle(p - c) - angle_0)``, ``e_h = sigma (r - |p - c|)``, tangent
  heading ``angle(p - c) + sigma pi / 2``, curvature ``sigma / r``.

Vertically the reference altitude is the piece's line ``z0 + m s`` (slope ``m``). Where
the slope changes (between pieces), a kink of ``dm`` would ask for an instantaneous
change of pitch, which the load-factor limits forbid; the reference replaces each kink
by the parabola that smooths it over ``+-L`` horizontal metres (the piecewise-linear
profile averaged over a window of ``2 L``: offset ``dm L / 4`` at the kink), with ``L``
set by a vertical acceleration budget: :data:`PULL_UP_G` for a pull-up,
:data:`PUSH_OVER_G` for a push-over, :data:`PUSH_OVER_TURNING_G` when the smoothing
overlaps an arc (a load factor below 1 lowers the model's turn rate
``(g / V) tan(phi) eta``, and the arc needs most of the bank).

Law
---
Feed-forward of the reference plus the law's feedback
(:func:`guidance.kernel.feedback`, the paper's gains)::

    a_h = V^2 cos^2(theta) kappa      - K1 wrap(psi - psi_t)    - LOS_h(e_h)
    a_v = V^2 cos^3(theta) z''        - K2 (theta - gamma_t)   - LOS_v(e_v)

``kappa`` the piece's horizontal curvature (so the heading rate is the arc's
``V cos(theta) / R``), ``gamma_t = atan(m')`` the reference flight-path angle, ``z''`` the
reference profile's curvature, ``e_v = cos(gamma_t) (z - z_ref)``. The inputs follow
with :func:`guidance.kernel.controls` (bank 45 deg, load factor 0.5-2.5, flight-path
angle within 40 deg), and the state with :func:`guidance.kernel.rk4`.

Accuracy
--------
The bound on the corner set of :func:`guidance.tuning.flyable_corner_set` (worst
distance from the planned geometry <= 2 m, the bound the tests check, see
:mod:`guidance.tuning`; the worst distance itself is measured in the README, section
"Guidance") holds for this kinematic model only: no wind, no roll or load-factor lag
(the bank jumps at the tangent points), a fixed step with the input held over it.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from . import kernel
from .model import UAVParams

__all__ = [
    "TrackPiece",
    "Kink",
    "Track",
    "PULL_UP_G",
    "PUSH_OVER_G",
    "PUSH_OVER_TURNING_G",
    "line_errors",
    "arc_errors",
    "kink_terms",
    "track_accelerations",
    "geometry_distance",
]

#: Vertical acceleration budget (in g) for smoothing a slope increase (pull-up).
PULL_UP_G = 0.5
#: Budget (in g) for smoothing a slope decrease (push-over) away from arcs.
PUSH_OVER_G = 0.3
#: Budget (in g) for a push-over that overlaps an arc.
PUSH_OVER_TURNING_G = 0.15

_HALF_PI = 0.5 * math.pi
#: Longest arc piece of the tracker (rad): progress on an arc is measured as a wrapped angle.
_MAX_SWEEP = 0.5 * math.pi


@dataclass(frozen=True, slots=True)
class TrackPiece:
    """One piece of the tracked geometry, in plain floats.

    Attributes
    ----------
    is_arc : bool
    ax, ay : float
        Horizontal start.
    ch, sh : float
        Cosine and sine of the start course ``heading0``.
    cx, cy, r : float
        Arc centre and radius (lines: 0, 0, inf).
    turn : int
        +1 left, -1 right, 0 line.
    ang0 : float
        Angle of the start point seen from the centre (arcs).
    heading0 : float
    length_h : float
        Horizontal length (m).
    z0, slope : float
        Start altitude and ``dz / ds`` (horizontal).
    s0 : float
        Horizontal arc length from the start of the geometry to the piece's start.
    index : int
        The waypoint being flown to on this piece (the next station of the geometry).
    """

    is_arc: bool
    ax: float
    ay: float
    ch: float
    sh: float
    cx: float
    cy: float
    r: float
    turn: int
    ang0: float
    heading0: float
    length_h: float
    z0: float
    slope: float
    s0: float
    index: int


@dataclass(frozen=True, slots=True)
class Kink:
    """A change of slope ``dm`` at horizontal arc length ``s``, smoothed over ``+-half_width`` metres."""

    s: float
    dm: float
    half_width: float


def _pieces(fp: Any) -> list[TrackPiece]:
    """The flyable pieces as :class:`TrackPiece`, arcs split to at most a quarter turn."""
    stations = [float(v) for v in fp.stations[:, 0]]
    out: list[TrackPiece] = []
    s0 = 0.0
    for p in fp.pieces:
        if not p.length_h > 0.0:
            continue  # a vertical piece (an infeasible path): nothing to track horizontally
        slope = (p.z1 - p.z0) / p.length_h
        n = max(1, math.ceil(abs(p.sweep) / _MAX_SWEEP - 1e-12)) if p.is_arc else 1
        for k in range(n):
            h0 = p.heading0 + p.sweep * k / n
            lh = p.length_h / n
            if p.is_arc:
                ang0 = h0 - p.turn * _HALF_PI
                ax, ay = p.center[0] + p.radius * math.cos(ang0), p.center[1] + p.radius * math.sin(ang0)
                cx, cy, r = float(p.center[0]), float(p.center[1]), float(p.radius)
            else:
                ang0, ax, ay, cx, cy, r = 0.0, float(p.start[0]), float(p.start[1]), 0.0, 0.0, math.inf
            idx = min(max(bisect.bisect_right(stations, s0 + 0.5 * lh), 1), len(stations) - 1)
            out.append(TrackPiece(bool(p.is_arc), float(ax), float(ay), math.cos(h0), math.sin(h0), cx, cy, r,
                                  int(p.turn), float(ang0), float(h0), float(lh), float(p.z0 + slope * p.length_h * k / n),
                                  float(slope), s0, idx))
            s0 += lh
    return out


def _kinks(pieces: list[TrackPiece], V: float, g: float) -> list[Kink]:
    """The slope changes between pieces with their smoothing half-widths (module notes)."""
    arcs = [(p.s0, p.s0 + p.length_h) for p in pieces if p.is_arc]
    out = []
    for a, b in zip(pieces[:-1], pieces[1:]):
        dm = b.slope - a.slope
        if dm == 0.0:
            continue
        s = b.s0

        def width(budget_g: float) -> float:
            return abs(dm) * V * V / (2.0 * budget_g * g)

        if dm > 0:
            w = width(PULL_UP_G)
        else:
            w = width(PUSH_OVER_G)
            if any(lo < s + w and hi > s - w for lo, hi in arcs):
                w = width(PUSH_OVER_TURNING_G)
        out.append(Kink(s, dm, w))
    return out


def line_errors(xp: Any, x, y, ax, ay, ch, sh):
    """Progress and cross-track error (left +) on a line piece: ``(s, e_h)``."""
    rx, ry = x - ax, y - ay
    return rx * ch + ry * sh, -rx * sh + ry * ch


def arc_errors(xp: Any, x, y, cx, cy, r, turn, ang0):
    """Progress, cross-track error (left +) and tangent heading on an arc piece: ``(s, e_h, psi_t)``."""
    dx, dy = x - cx, y - cy
    ang = xp.atan2(dy, dx)
    return r * (turn * xp.wrap(ang - ang0)), turn * (r - xp.hypot(dx, dy)), ang + turn * _HALF_PI


def kink_terms(xp: Any, s, ks, dm, half_width):
    """One smoothed kink's contribution at arc length ``s``: altitude, slope and curvature of the profile.

    Zero outside ``|s - ks| < half_width``; a parabola inside (module notes).
    """
    u = s - ks
    w = xp.clip(half_width - xp.abs(u), 0.0, math.inf)
    inv = xp.where(half_width > 0.0, 1.0 / xp.where(half_width > 0.0, half_width, 1.0), 0.0)
    return 0.25 * dm * w * w * inv, xp.where(u < 0.0, 0.5, -0.5) * dm * w * inv, xp.where(w > 0.0, 0.5 * dm * inv, 0.0)


def track_accelerations(xp: Any, z, psi, theta, psi_t, e_h, kappa, z_ref, slope, curv, K1, K2, R1, R2, chi, V):
    """The tracker's law (module notes): ``(a_h, a_v)`` in m/s^2."""
    gamma = xp.atan2(slope, 1.0)
    e_v = xp.cos(gamma) * (z - z_ref)
    ct = xp.cos(theta)
    vct = V * V * ct * ct
    fb_h, fb_v = kernel.feedback(xp, xp.wrap(psi - psi_t), theta - gamma, e_h, e_v, K1, K2, R1, R2, chi)
    return vct * kappa + fb_h, vct * ct * curv + fb_v


class Track:
    """The tracked geometry of one path and the UAV's place on it (one UAV, plain floats).

    Parameters
    ----------
    waypoints : ndarray (K, 3)
    turn_radius : float, m
    start_heading : float, rad
        The UAV's heading at ``waypoints[0]``: the geometry starts with a turn from it.
    params : UAVParams

    Attributes
    ----------
    geometry : planners.flyable.FlyablePath
    pieces : list of TrackPiece
    kinks : list of Kink
    piece : int
        Index of the piece being flown.
    """

    def __init__(self, waypoints: np.ndarray, turn_radius: float, start_heading: float, params: UAVParams) -> None:
        from planners.flyable import flyable_path

        self.geometry = flyable_path(waypoints, turn_radius, start_heading)
        self.pieces = _pieces(self.geometry)
        self.kinks = _kinks(self.pieces, params.V, params.g)
        self.piece = 0
        self._last = len(self.pieces) - 1

    def __deepcopy__(self, memo: dict) -> "Track":
        """A copy that shares the (immutable) geometry, pieces and kinks; only the place on it is its own."""
        other = object.__new__(Track)
        other.__dict__.update(self.__dict__)
        return other

    @property
    def index(self) -> int:
        """The waypoint being flown to."""
        return self.pieces[self.piece].index if self.pieces else 1

    def _progress(self, x: float, y: float):
        p = self.pieces[self.piece]
        if p.is_arc:
            s, e_h, psi_t = arc_errors(kernel.PY, x, y, p.cx, p.cy, p.r, p.turn, p.ang0)
            return p, s, e_h, psi_t, p.turn / p.r
        s, e_h = line_errors(kernel.PY, x, y, p.ax, p.ay, p.ch, p.sh)
        return p, s, e_h, p.heading0, 0.0

    def advance(self, x: float, y: float) -> bool:
        """Switch past the pieces whose end the UAV has passed; True when past the last one."""
        if not self.pieces:
            return True
        while True:
            p, s, _, _, _ = self._progress(x, y)
            if s < p.length_h:
                return False
            if self.piece >= self._last:
                return True
            self.piece += 1

    def accelerations(self, s: Any, gains: Any, V: float, dt: float) -> tuple[float, float]:
        """The law's ``(a_h, a_v)`` for the state ``s`` (five floats) on the current piece.

        The input is held for ``dt``: when the piece ends within the step, the curvature
        fed forward is the mean over the step's horizontal distance (so the turn starts
        and ends at the tangent points, not up to a step late).
        """
        p, prog, e_h, psi_t, kappa = self._progress(s[0], s[1])
        step = V * math.cos(s[4]) * dt
        rest = p.length_h - prog
        if rest < step and self.piece < self._last:
            q = self.pieces[self.piece + 1]
            rest = max(rest, 0.0)
            kappa = (kappa * rest + (q.turn / q.r if q.is_arc else 0.0) * (step - rest)) / step
        sg = p.s0 + prog
        z_ref, slope, curv = p.z0 + p.slope * prog, p.slope, 0.0
        for k in self.kinks:
            if k.s - k.half_width < sg < k.s + k.half_width:
                dz, dslope, dcurv = kink_terms(kernel.PY, sg, k.s, k.dm, k.half_width)
                z_ref, slope, curv = z_ref + dz, slope + dslope, curv + dcurv
        return track_accelerations(kernel.PY, s[2], s[3], s[4], psi_t, e_h, kappa, z_ref, slope, curv,
                                   gains.K1, gains.K2, gains.R1, gains.R2, gains.los_limit, V)


def geometry_distance(geometry: Any, points: Any, *, overrun: float = 0.0, tol: float = 0.005) -> np.ndarray:
    """Distance (m) of each point to a flown geometry (:class:`planners.flyable.FlyablePath`).

    Parameters
    ----------
    geometry : FlyablePath
    points : array_like (n, 3)
    overrun : float, m
        Length by which the geometry is extended straight beyond its end (along its end
        course and slope), so that the last step of a flight, which passes the end by up
        to ``V dt``, counts by its cross-track distance and not by the overrun.
    tol : float, m
        Densification tolerance of the arcs (:meth:`FlyablePath.densify`).

    Returns
    -------
    ndarray (n,)
    """
    from .following import polyline_distance

    w = geometry.densify(tol)
    if overrun > 0 and geometry.pieces:
        last = geometry.pieces[-1]
        h = last.heading0 + last.sweep
        slope = (last.z1 - last.z0) / last.length_h if last.length_h > 0 else 0.0
        d = np.array([math.cos(h), math.sin(h), slope])
        w = np.vstack([w, w[-1] + overrun * d / np.linalg.norm(d)])
    return polyline_distance(w, points)
