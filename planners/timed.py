"""Time-aware collision: paths flown at constant speed against boxes moving at constant velocity.

The model
---------
A path ``W_0, ..., W_{K-1}`` flown at constant speed ``V`` from time ``t_start`` is at
``W_s`` at time ``t_s = t_start + L_s / V`` (``L_s`` the path length up to ``W_s``) and
moves along each segment at constant velocity. A :class:`TimedBox` is a closed box
``box`` at time ``t0`` moving at constant velocity ``u`` and present only during the
closed window ``[t_on, t_off]`` (infinite ends allowed).

Exactness trick
---------------
In the frame of the box, the UAV flying segment ``p -> q`` during ``[ta, tb]`` moves
along the *straight* segment ``p - u (ta - t0) -> q - u (tb - t0)``: both motions are
linear in time, so their difference is too. The window is handled by clipping
``[ta, tb]`` to ``[t_on, t_off]`` first (the sub-segment flown during the window).
Each (segment, timed box) pair is therefore one exact static segment/box slab test
(:func:`planners.collision._slab`), without sampling in time.

Violation
---------
For every (segment, timed box) contact: the distance flown while inside the box plus
:data:`planners.collision.CONTACT_VIOLATION`, so that a grazing contact counts. It is
added to the static violation by :meth:`planners.problem.Problem.evaluate_full` when the
problem has moving obstacles.

Other UAVs
----------
:func:`path_tube` turns another UAV's timed path into timed boxes: one box of
half-size ``separation`` per segment, centred on the UAV and moving with it, present
only while it flies that segment. A path that stays out of those boxes keeps the two
UAVs more than ``separation`` apart (the box contains the ball of that radius).
:func:`flyable_tube` does the same for the path another UAV flies with a turn radius
(:mod:`planners.flyable`), from chords of the flown curve.

Broad phase
-----------
From :data:`planners.broadphase.GRID_MIN_TIMED_BOXES` timed boxes on, each segment is tested
only against the boxes whose extent swept over their window is near it (a uniform grid,
:mod:`planners.broadphase`; boxes moving forever are always tested), with the contacts
added in box order: the same violations, bit for bit.

Flown paths
-----------
With ``Problem(turn_radius=...)`` the planned path itself is evaluated as flown, arcs
against timed boxes by conservative chords (:mod:`planners.flyable_kernel`), with this
module's exact box-frame test for every chord and line.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Iterable, Sequence

import numba
import numpy as np

from .broadphase import GRID_MIN_TIMED_BOXES, NO_GRID, REL_MARGIN, BoxGrid, query_segment, slack, sorted_sum, timed_grid_for, worth_building
from .collision import CONTACT_VIOLATION, _slab
from .problem import Box, MovingBox, World

__all__ = [
    "TimedBox",
    "timed_box_array",
    "path_times",
    "path_tube",
    "flyable_tube",
    "timed_violations",
    "timed_contacts",
    "first_contact_time",
    "position_at",
    "TIMED_COLUMNS",
    "world_timed_boxes",
    "boxes_at",
]

#: Column layout of a timed-box array (shape (M, 12)).
TIMED_COLUMNS = ("xmin", "ymin", "zmin", "xmax", "ymax", "zmax", "vx", "vy", "vz", "t0", "t_on", "t_off")


@dataclass(frozen=True, slots=True)
class TimedBox:
    """A box moving at constant velocity, present during a time window.

    Parameters
    ----------
    box : Box
        Position at time ``t0`` (metres).
    velocity : tuple of 3 float, m/s
    t0 : float, s
        Reference time of ``box``.
    t_on, t_off : float, s
        The closed window during which the box exists (``-inf`` / ``inf`` allowed).

    Raises
    ------
    ValueError
        If a value is NaN, ``t0`` is infinite or ``t_on > t_off``.
    """

    box: Box
    velocity: tuple[float, float, float] = (0.0, 0.0, 0.0)
    t0: float = 0.0
    t_on: float = -math.inf
    t_off: float = math.inf

    def __post_init__(self) -> None:
        if not isinstance(self.box, Box):
            raise ValueError(f"TimedBox.box: expected a Box, got {type(self.box).__name__}")
        v = tuple(float(c) for c in self.velocity)
        if len(v) != 3 or not all(math.isfinite(c) for c in v):
            raise ValueError(f"TimedBox.velocity: expected 3 finite components, got {self.velocity!r}")
        object.__setattr__(self, "velocity", v)
        t0, on, off = float(self.t0), float(self.t_on), float(self.t_off)
        if not math.isfinite(t0):
            raise ValueError(f"TimedBox.t0: must be finite, got {self.t0!r}")
        if on != on or off != off:
            raise ValueError("TimedBox.t_on/t_off: must not be NaN")
        if on > off:
            raise ValueError(f"TimedBox: t_on={on} exceeds t_off={off}")
        object.__setattr__(self, "t0", t0)
        object.__setattr__(self, "t_on", on)
        object.__setattr__(self, "t_off", off)

    def at(self, t: float) -> Box | None:
        """The box occupied at time ``t`` (s), or ``None`` outside the window."""
        if not self.t_on <= t <= self.t_off:
            return None
        dt = t - self.t0
        return self.box.translated([c * dt for c in self.velocity])

    def row(self, margin: float = 0.0) -> np.ndarray:
        """This box as one row of a timed-box array (:data:`TIMED_COLUMNS`), grown by ``margin``."""
        b = self.box.inflated(margin) if margin else self.box
        return np.array([*b.as_array(), *self.velocity, self.t0, self.t_on, self.t_off], dtype=float)


def _as_timed(m: object) -> list[TimedBox]:
    if isinstance(m, TimedBox):
        return [m]
    if isinstance(m, MovingBox):
        out = []
        if m.present_before:
            out.append(TimedBox(m.box, (0.0, 0.0, 0.0), m.t0, -math.inf, m.t0))
        out.append(TimedBox(m.box, m.velocity, m.t0, m.t0, math.inf))
        return out
    raise ValueError(f"moving obstacle: expected a MovingBox or TimedBox, got {type(m).__name__}")


def timed_box_array(moving: Iterable[TimedBox | MovingBox], margin: float = 0.0) -> np.ndarray:
    """Timed boxes (or :class:`MovingBox`, converted) as an array, shape (M, 12).

    A :class:`MovingBox` with ``present_before`` becomes two rows: at rest until
    ``t0``, then moving. Every box is grown by ``margin`` metres.

    Parameters
    ----------
    moving : iterable of TimedBox or MovingBox
    margin : float, metres

    Returns
    -------
    ndarray, shape (M, 12), columns :data:`TIMED_COLUMNS`
    """
    rows = [tb.row(margin) for m in moving for tb in _as_timed(m)]
    return np.array(rows, dtype=float).reshape(-1, 12)


def world_timed_boxes(world: World, margin: float = 0.0) -> np.ndarray:
    """Every obstacle of ``world`` in time, as timed boxes, shape (M, 12): the one
    description of obstacles in time that the mission and the commands share.

    Static boxes exist always, pop-ups from their appearance time, moving boxes as
    :class:`planners.problem.MovingBox` says; all grown by ``margin`` metres.
    """
    items: list[TimedBox | MovingBox] = [TimedBox(b) for b in world.obstacles]
    items += [TimedBox(b, t_on=t) for t, b in world.popups]
    items += list(world.moving)
    return timed_box_array(items, margin)


def boxes_at(tb: np.ndarray, t: float) -> tuple[np.ndarray, np.ndarray]:
    """Timed boxes (M, 12) where they are at time ``t``.

    Returns
    -------
    boxes : ndarray, shape (M, 6)
    present : ndarray of bool, shape (M,)
        Whether each box exists at ``t`` (inside its ``[t_on, t_off]`` window).
    """
    if tb.shape[0] == 0:
        return np.zeros((0, 6)), np.zeros(0, bool)
    shift = tb[:, 6:9] * (t - tb[:, 9:10])
    boxes = tb[:, :6] + np.hstack([shift, shift])
    present = (tb[:, 10] <= t) & (t <= tb[:, 11])
    return boxes, present


def path_times(path: np.ndarray, speed: float, t_start: float = 0.0) -> np.ndarray:
    """Times (s) at which a path flown at constant ``speed`` from ``t_start`` reaches its points.

    Parameters
    ----------
    path : ndarray, shape (K, 3), metres
    speed : float, m/s
    t_start : float, s

    Returns
    -------
    ndarray, shape (K,)
    """
    p = np.asarray(path, dtype=float).reshape(-1, 3)
    seg = np.linalg.norm(np.diff(p, axis=0), axis=1)
    return t_start + np.concatenate([[0.0], np.cumsum(seg)]) / float(speed)


def position_at(path: np.ndarray, times: np.ndarray, t: float) -> np.ndarray:
    """Position (3,) on a timed path at time ``t`` (held at the ends outside its times)."""
    p = np.asarray(path, dtype=float).reshape(-1, 3)
    ts = np.asarray(times, dtype=float)
    if t <= ts[0]:
        return p[0].copy()
    if t >= ts[-1]:
        return p[-1].copy()
    k = int(np.searchsorted(ts, t, side="right")) - 1
    span = ts[k + 1] - ts[k]
    f = 0.0 if span <= 0 else (t - ts[k]) / span
    return p[k] + f * (p[k + 1] - p[k])


def path_tube(
    path: np.ndarray,
    speed: float,
    t_start: float,
    half_size: float,
    *,
    hold_end: float = 0.0,
    times: np.ndarray | None = None,
) -> list[TimedBox]:
    """Another UAV's timed path as timed boxes of half-size ``half_size`` (one per segment).

    Parameters
    ----------
    path : ndarray, shape (K, 3), metres
    speed : float, m/s
    t_start : float, s
        When the UAV is at ``path[0]``.
    half_size : float, metres
        Half the box side (e.g. the separation distance).
    hold_end : float, s
        Keep a box at rest at the last point for this long after arrival (0: the UAV
        leaves the airspace when it arrives).
    times : ndarray, shape (K,), s, optional
        When the UAV is at each point (default: :func:`path_times`, the polyline flown
        at ``speed`` from ``t_start``); :func:`flyable_tube` passes the flown times.

    Returns
    -------
    list of TimedBox
    """
    p = np.asarray(path, dtype=float).reshape(-1, 3)
    ts = path_times(p, speed, t_start) if times is None else np.asarray(times, dtype=float).reshape(-1)
    if ts.shape != (len(p),):
        raise ValueError(f"path_tube: expected {len(p)} times, got shape {ts.shape}")
    h = float(half_size)
    out = []
    for k in range(len(p) - 1):
        ta, tb = float(ts[k]), float(ts[k + 1])
        if tb <= ta:
            continue
        u = (p[k + 1] - p[k]) / (tb - ta)
        c = p[k]
        out.append(TimedBox(Box(c[0] - h, c[1] - h, c[2] - h, c[0] + h, c[1] + h, c[2] + h), tuple(u), ta, ta, tb))
    if hold_end > 0:
        c = p[-1]
        out.append(TimedBox(Box(c[0] - h, c[1] - h, c[2] - h, c[0] + h, c[1] + h, c[2] + h), (0.0, 0.0, 0.0), float(ts[-1]), float(ts[-1]), float(ts[-1]) + hold_end))
    return out


def flyable_tube(
    path: np.ndarray,
    turn_radius: float,
    speed: float,
    t_start: float,
    half_size: float,
    *,
    start_heading: float | None = None,
    hold_end: float = 0.0,
    tol: float = 0.05,
) -> list[TimedBox]:
    """Another UAV's *flown* path (:func:`planners.flyable.flyable_path`) as timed boxes.

    The flown curve is replaced by chords within ``tol`` of it
    (:meth:`planners.flyable.FlyablePath.chords`), each flown in the time of its piece of
    curve (3D arc length / ``speed``), so the chord point at any instant is within
    ``tol`` (the sagitta) of the UAV horizontally; the boxes are grown by ``2 tol`` in x
    and y on top of ``half_size``, so they contain the ball of radius ``half_size`` around
    the UAV at every instant with room for rounding.

    Parameters
    ----------
    path : ndarray, shape (K, 3), metres
        The other UAV's waypoints.
    turn_radius : float, m
    speed : float, m/s
    t_start : float, s
        When the UAV is at ``path[0]``.
    half_size : float, metres
    start_heading : float, rad, optional
    hold_end : float, s
        As :func:`path_tube`.
    tol : float, m
        Chord tolerance.

    Returns
    -------
    list of TimedBox
    """
    from .flyable import flyable_path

    pts, dist = flyable_path(path, turn_radius, start_heading).chords(tol)
    tube = path_tube(pts, speed, t_start, half_size, hold_end=hold_end, times=t_start + dist / float(speed))
    g = 2.0 * float(tol)
    return [
        TimedBox(Box(b.box.xmin - g, b.box.ymin - g, b.box.zmin, b.box.xmax + g, b.box.ymax + g, b.box.zmax),
                 b.velocity, b.t0, b.t_on, b.t_off)
        for b in tube
    ]


@numba.njit(cache=True)
def _pair(p0, p1, p2, q0, q1, q2, ta, tb, tbox):  # pragma: no cover - compiled
    """Contact of the segment p->q flown during [ta, tb] with one timed box row.

    Returns (hit, s0, s1, tc): the segment fractions inside the box and the first
    contact time (tc = inf when no contact).
    """
    on = tbox[10]
    off = tbox[11]
    t1 = ta if ta > on else on
    t2 = tb if tb < off else off
    if t1 > t2:
        return False, 1.0, 0.0, math.inf
    span = tb - ta
    if span > 0.0:
        f1 = (t1 - ta) / span
        f2 = (t2 - ta) / span
    else:
        f1 = 0.0
        f2 = 0.0
    d0 = q0 - p0
    d1 = q1 - p1
    d2 = q2 - p2
    a0 = p0 + f1 * d0
    a1 = p1 + f1 * d1
    a2 = p2 + f1 * d2
    b0 = p0 + f2 * d0
    b1 = p1 + f2 * d1
    b2 = p2 + f2 * d2
    # into the box's frame: subtract its displacement since t0
    e1 = t1 - tbox[9]
    e2 = t2 - tbox[9]
    a0 -= tbox[6] * e1
    a1 -= tbox[7] * e1
    a2 -= tbox[8] * e1
    b0 -= tbox[6] * e2
    b1 -= tbox[7] * e2
    b2 -= tbox[8] * e2
    s0, s1 = _slab(a0, a1, a2, b0, b1, b2, tbox)
    if s0 > s1:
        return False, s0, s1, math.inf
    tc = t1 + s0 * (t2 - t1)
    # fractions of the whole segment
    g0 = f1 + s0 * (f2 - f1)
    g1 = f1 + s1 * (f2 - f1)
    return True, g0, g1, tc


@numba.njit(cache=True)
def _timed(paths, tboxes, t_start, speed, grid, viol, first):  # pragma: no cover - compiled
    n = paths.shape[0]
    k = paths.shape[1]
    m = tboxes.shape[0]
    use_grid = grid[1].shape[0] > 1
    mg = m if use_grid else 0
    stamp = np.zeros(mg, dtype=np.int64)
    cand = np.empty(mg + 1, dtype=np.int64)  # query_box: one slot past the boxes
    hit_j = np.empty(mg, dtype=np.int64)
    hit_v = np.empty(mg)
    tag = 0
    for i in range(n):
        v = 0.0
        tfirst = math.inf
        ta = t_start
        for s in range(k - 1):
            p0 = paths[i, s, 0]
            p1 = paths[i, s, 1]
            p2 = paths[i, s, 2]
            q0 = paths[i, s + 1, 0]
            q1 = paths[i, s + 1, 1]
            q2 = paths[i, s + 1, 2]
            d0 = q0 - p0
            d1 = q1 - p1
            d2 = q2 - p2
            seg = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
            tb = ta + seg / speed
            if use_grid:
                # the candidates whose swept extent is near the segment (planners.broadphase),
                # the contacts added in box order as below
                tag += 1
                mu = slack(grid, p0, p1, q0, q1) + REL_MARGIN * (abs(p2) + abs(q2))
                nc = query_segment(grid, p0, p1, q0, q1, mu, min(p0, q0) - mu, max(p0, q0) + mu, min(p1, q1) - mu,
                                   max(p1, q1) + mu, min(p2, q2) - mu, max(p2, q2) + mu, stamp, tag, cand)
                nh = 0
                for a in range(nc):
                    j = grid[2][cand[a]]
                    hit, g0, g1, tc = _pair(p0, p1, p2, q0, q1, q2, ta, tb, tboxes[j])
                    if hit:
                        hit_j[nh] = j
                        hit_v[nh] = (g1 - g0) * seg + CONTACT_VIOLATION
                        nh += 1
                        if tc < tfirst:
                            tfirst = tc
                v = sorted_sum(v, hit_j, hit_v, nh)
            else:
                for j in range(m):
                    hit, g0, g1, tc = _pair(p0, p1, p2, q0, q1, q2, ta, tb, tboxes[j])
                    if hit:
                        v += (g1 - g0) * seg + CONTACT_VIOLATION
                        if tc < tfirst:
                            tfirst = tc
            ta = tb
        viol[i] += v
        first[i] = tfirst


def _prep(paths: np.ndarray, tboxes: np.ndarray, speed: float) -> tuple[np.ndarray, np.ndarray]:
    p = np.ascontiguousarray(np.asarray(paths, dtype=np.float64))
    if p.ndim == 2:
        p = p[None]
    if p.ndim != 3 or p.shape[2] != 3 or p.shape[1] < 2:
        raise ValueError(f"timed: expected paths of shape (N, K, 3) with K >= 2, got {p.shape}")
    b = np.ascontiguousarray(np.asarray(tboxes, dtype=np.float64).reshape(-1, 12))
    if not (isinstance(speed, (int, float, np.floating, np.integer)) and math.isfinite(float(speed)) and speed > 0):
        raise ValueError(f"timed: speed must be a finite number > 0, got {speed!r}")
    return p, b


def _grid(grid: BoxGrid | None, b: np.ndarray, p: np.ndarray) -> BoxGrid:
    """The grid to use: ``grid``, else one built when it pays (:mod:`planners.broadphase`)."""
    if grid is not None:
        if grid.active and grid.n_boxes != b.shape[0]:
            raise ValueError(f"timed: the grid indexes {grid.n_boxes} boxes, not {b.shape[0]}")
        return grid
    if worth_building(b.shape[0], p.shape[0] * (p.shape[1] - 1), GRID_MIN_TIMED_BOXES):
        return timed_grid_for(b)
    return NO_GRID


def timed_violations(
    paths: np.ndarray, tboxes: np.ndarray, *, speed: float, t_start: float = 0.0, grid: BoxGrid | None = None
) -> np.ndarray:
    """Violation of each path against timed boxes (0 exactly when no contact).

    Parameters
    ----------
    paths : ndarray, shape (N, K, 3) or (K, 3), metres
    tboxes : ndarray, shape (M, 12)
        Timed boxes (:func:`timed_box_array`), already grown by any clearance.
    speed : float, m/s
    t_start : float, s
        When each path is at its first point.
    grid : BoxGrid, optional
        Broad phase over ``tboxes`` (:func:`planners.broadphase.timed_grid_for`;
        :data:`planners.broadphase.NO_GRID`: test every box). Default: built when it
        pays. The result is the same either way, bit for bit.

    Returns
    -------
    ndarray, shape (N,)
        Sum over contacts of the distance flown inside the box plus
        :data:`planners.collision.CONTACT_VIOLATION`.
    """
    p, b = _prep(paths, tboxes, speed)
    viol = np.zeros(p.shape[0])
    first = np.empty(p.shape[0])
    _timed(p, b, float(t_start), float(speed), _grid(grid, b, p).arrays, viol, first)
    return viol


def first_contact_time(path: np.ndarray, tboxes: np.ndarray, *, speed: float, t_start: float = 0.0) -> float:
    """Earliest time (s) at which the timed path touches a timed box (``inf`` if never).

    Parameters
    ----------
    path : ndarray, shape (K, 3), metres
    tboxes : ndarray, shape (M, 12)
    speed : float, m/s
    t_start : float, s
    """
    p, b = _prep(path, tboxes, speed)
    viol = np.zeros(p.shape[0])
    first = np.empty(p.shape[0])
    _timed(p[:1], b, float(t_start), float(speed), _grid(None, b, p[:1]).arrays, viol, first)
    return float(first[0])


@numba.njit(cache=True)
def _contacts(p, q, ta, tb, tboxes):  # pragma: no cover - compiled
    n = p.shape[0]
    m = tboxes.shape[0]
    out = np.zeros((n, m), dtype=np.bool_)
    for i in range(n):
        for j in range(m):
            hit, g0, g1, tc = _pair(p[i, 0], p[i, 1], p[i, 2], q[i, 0], q[i, 1], q[i, 2], ta[i], tb[i], tboxes[j])
            out[i, j] = hit
    return out


def timed_contacts(
    p: np.ndarray, q: np.ndarray, ta: np.ndarray, tb: np.ndarray, tboxes: np.ndarray
) -> np.ndarray:
    """Which timed segments meet which timed boxes (exact).

    Parameters
    ----------
    p, q : ndarray, shape (S, 3), metres
        Segment end points; segment ``i`` is flown from ``p[i]`` at time ``ta[i]`` to
        ``q[i]`` at time ``tb[i]`` at constant velocity.
    ta, tb : ndarray, shape (S,), s
        ``ta <= tb``.
    tboxes : ndarray, shape (M, 12)

    Returns
    -------
    ndarray of bool, shape (S, M)
    """
    p = np.ascontiguousarray(np.asarray(p, dtype=np.float64).reshape(-1, 3))
    q = np.ascontiguousarray(np.asarray(q, dtype=np.float64).reshape(-1, 3))
    ta = np.ascontiguousarray(np.asarray(ta, dtype=np.float64).reshape(-1))
    tb = np.ascontiguousarray(np.asarray(tb, dtype=np.float64).reshape(-1))
    if not (p.shape[0] == q.shape[0] == ta.shape[0] == tb.shape[0]):
        raise ValueError("timed_contacts: p, q, ta, tb must have the same length")
    if np.any(tb < ta):
        raise ValueError("timed_contacts: every tb must be >= ta")
    b = np.ascontiguousarray(np.asarray(tboxes, dtype=np.float64).reshape(-1, 12))
    return _contacts(p, q, ta, tb, b)
