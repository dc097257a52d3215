"""World and problem types: axis-aligned boxes, the world, a single-UAV planning problem.

All types are frozen dataclasses. Arrays held by them are copied and made read-only
on construction, so a ``Problem`` can be shared between planners and processes
without defensive copies. Change one with :func:`dataclasses.replace`.

Units are metres throughout.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Iterable, Sequence

import numpy as np

from .cost import CostModel
from .room import LoiterRoom, room_grid, room_lengths

__all__ = ["Box", "MovingBox", "World", "Problem", "MAX_WAYPOINTS"]

#: The largest number of free waypoints a :class:`Problem` accepts. Every command and the
#: scenario loader check against it, so a typo such as ``--n-waypoints 100000000`` is a
#: clear error instead of an allocation of gigabytes.
MAX_WAYPOINTS = 1000


def _finite(name: str, *values: float) -> None:
    for v in values:
        if not isinstance(v, (int, float, np.floating, np.integer)) or isinstance(v, bool):
            raise ValueError(f"{name}: expected a number, got {v!r}")
        if not math.isfinite(float(v)):
            raise ValueError(f"{name}: must be finite, got {v!r}")


@dataclass(frozen=True, slots=True)
class Box:
    """A closed axis-aligned box ``[xmin, xmax] x [ymin, ymax] x [zmin, zmax]`` (metres).

    Parameters
    ----------
    xmin, ymin, zmin, xmax, ymax, zmax : float
        Corner coordinates; each ``min`` must not exceed its ``max``.

    Raises
    ------
    ValueError
        If a coordinate is not finite or a ``min`` exceeds its ``max``.

    Examples
    --------
    >>> Box.from_footprint(300, 420, 80, 120, 350)
    Box(xmin=260.0, ymin=360.0, zmin=0.0, xmax=340.0, ymax=480.0, zmax=350.0)
    """

    xmin: float
    ymin: float
    zmin: float
    xmax: float
    ymax: float
    zmax: float

    def __post_init__(self) -> None:
        names = ("xmin", "ymin", "zmin", "xmax", "ymax", "zmax")
        for n in names:
            v = getattr(self, n)
            _finite(f"Box.{n}", v)
            object.__setattr__(self, n, float(v))
        for a in "xyz":
            if getattr(self, a + "min") > getattr(self, a + "max"):
                raise ValueError(
                    f"Box: {a}min={getattr(self, a + 'min')} exceeds {a}max={getattr(self, a + 'max')}"
                )

    @classmethod
    def from_footprint(cls, x: float, y: float, w: float, l: float, h: float) -> "Box":
        """The paper's ground-standing obstacle: centre ``(x, y)``, sizes ``w`` (along x),
        ``l`` (along y), from ``z = 0`` up to height ``h``.

        Raises
        ------
        ValueError
            If a value is not finite or a size is negative.
        """
        _finite("Box.from_footprint", x, y, w, l, h)
        for n, v in (("w", w), ("l", l), ("h", h)):
            if v < 0:
                raise ValueError(f"Box.from_footprint: {n} must be >= 0, got {v}")
        return cls(x - w / 2.0, y - l / 2.0, 0.0, x + w / 2.0, y + l / 2.0, float(h))

    @property
    def lo(self) -> np.ndarray:
        """Lower corner, shape (3,)."""
        return np.array([self.xmin, self.ymin, self.zmin])

    @property
    def hi(self) -> np.ndarray:
        """Upper corner, shape (3,)."""
        return np.array([self.xmax, self.ymax, self.zmax])

    @property
    def height(self) -> float:
        """Top of the box (``zmax``), used to colour obstacles."""
        return self.zmax

    def as_array(self) -> np.ndarray:
        """``[xmin, ymin, zmin, xmax, ymax, zmax]``, shape (6,)."""
        return np.array([self.xmin, self.ymin, self.zmin, self.xmax, self.ymax, self.zmax])

    def inflated(self, margin: float) -> "Box":
        """This box grown by ``margin`` metres on every side."""
        m = float(margin)
        return Box(self.xmin - m, self.ymin - m, self.zmin - m, self.xmax + m, self.ymax + m, self.zmax + m)

    def contains(self, point: Sequence[float]) -> bool:
        """Whether ``point`` (3,) lies in the closed box."""
        p = [float(c) for c in point]
        return (
            self.xmin <= p[0] <= self.xmax
            and self.ymin <= p[1] <= self.ymax
            and self.zmin <= p[2] <= self.zmax
        )

    def translated(self, offset: Sequence[float]) -> "Box":
        """This box moved by ``offset`` (3,)."""
        dx, dy, dz = (float(c) for c in offset)
        return Box(self.xmin + dx, self.ymin + dy, self.zmin + dz, self.xmax + dx, self.ymax + dy, self.zmax + dz)


@dataclass(frozen=True, slots=True)
class MovingBox:
    """A box moving at constant velocity: it is ``box`` at time ``t0`` and
    ``box.translated(velocity * (t - t0))`` at time ``t >= t0``. Before ``t0`` it is
    absent (a moving pop-up) unless ``present_before`` is true.

    Parameters
    ----------
    box : Box
        Position at ``t0``.
    velocity : tuple of 3 float, m/s
    t0 : float, s
    present_before : bool
        Whether the obstacle exists (at rest at ``box``) before ``t0``.
    """

    box: Box
    velocity: tuple[float, float, float]
    t0: float = 0.0
    present_before: bool = False

    def __post_init__(self) -> None:
        v = tuple(float(c) for c in self.velocity)
        if len(v) != 3:
            raise ValueError(f"MovingBox.velocity: expected 3 components, got {len(v)}")
        _finite("MovingBox.velocity", *v)
        _finite("MovingBox.t0", self.t0)
        object.__setattr__(self, "velocity", v)
        object.__setattr__(self, "t0", float(self.t0))

    def at(self, t: float) -> Box | None:
        """The box occupied at time ``t``, or ``None`` when not present."""
        if t < self.t0:
            return self.box if self.present_before else None
        dt = t - self.t0
        return self.box.translated([c * dt for c in self.velocity])


def _as_bounds(bounds: object) -> tuple[tuple[float, float], tuple[float, float], tuple[float, float]]:
    try:
        b = [tuple(float(c) for c in axis) for axis in bounds]  # type: ignore[union-attr]
    except (TypeError, ValueError) as exc:
        raise ValueError(f"World.bounds: expected ((x0, x1), (y0, y1), (z0, z1)), got {bounds!r}") from exc
    if len(b) != 3 or any(len(axis) != 2 for axis in b):
        raise ValueError(f"World.bounds: expected ((x0, x1), (y0, y1), (z0, z1)), got {bounds!r}")
    for name, (lo, hi) in zip("xyz", b):
        _finite(f"World.bounds[{name}]", lo, hi)
        if not lo < hi:
            raise ValueError(f"World.bounds[{name}]: lower bound {lo} must be below upper bound {hi}")
    return (b[0], b[1], b[2])  # type: ignore[return-value]


@dataclass(frozen=True, eq=False)
class World:
    """The environment: bounds and obstacles.

    Parameters
    ----------
    bounds : ((x0, x1), (y0, y1), (z0, z1)), metres
        The closed flight volume; every waypoint must lie in it.
    obstacles : sequence of Box
        Static obstacles known from the start (the planner's obstacles).
    popups : sequence of (float, Box)
        Pop-up obstacles as ``(appear_time_s, box)``; they exist only from their
        appearance time and are unknown to a planner until added with
        :meth:`with_obstacles`.
    moving : sequence of MovingBox
        Obstacles moving at constant velocity.

    Raises
    ------
    ValueError
        On malformed or non-finite bounds, inverted bounds or a non-Box obstacle.
    """

    bounds: tuple[tuple[float, float], tuple[float, float], tuple[float, float]]
    obstacles: tuple[Box, ...] = ()
    popups: tuple[tuple[float, Box], ...] = ()
    moving: tuple[MovingBox, ...] = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "bounds", _as_bounds(self.bounds))
        obs = tuple(self.obstacles)
        for i, o in enumerate(obs):
            if not isinstance(o, Box):
                raise ValueError(f"World.obstacles[{i}]: expected a Box, got {type(o).__name__}")
        object.__setattr__(self, "obstacles", obs)
        pops = []
        for i, item in enumerate(self.popups):
            try:
                t, b = item
            except (TypeError, ValueError) as exc:
                raise ValueError(f"World.popups[{i}]: expected (time, Box)") from exc
            _finite(f"World.popups[{i}].t", t)
            if not isinstance(b, Box):
                raise ValueError(f"World.popups[{i}]: expected a Box, got {type(b).__name__}")
            pops.append((float(t), b))
        object.__setattr__(self, "popups", tuple(pops))
        mov = tuple(self.moving)
        for i, m in enumerate(mov):
            if not isinstance(m, MovingBox):
                raise ValueError(f"World.moving[{i}]: expected a MovingBox, got {type(m).__name__}")
        object.__setattr__(self, "moving", mov)
        arr = np.array([o.as_array() for o in obs], dtype=float).reshape(-1, 6)
        arr.setflags(write=False)
        object.__setattr__(self, "_box_array", arr)
        lo = np.array([b[0] for b in self.bounds])
        hi = np.array([b[1] for b in self.bounds])
        lo.setflags(write=False)
        hi.setflags(write=False)
        object.__setattr__(self, "_lo", lo)
        object.__setattr__(self, "_hi", hi)

    # -- array views ---------------------------------------------------------------
    @property
    def box_array(self) -> np.ndarray:
        """Static obstacles as a read-only array, shape (M, 6): ``xmin, ymin, zmin, xmax, ymax, zmax``."""
        return self._box_array  # type: ignore[attr-defined]

    @property
    def lower(self) -> np.ndarray:
        """Lower corner of the bounds, shape (3,)."""
        return self._lo  # type: ignore[attr-defined]

    @property
    def upper(self) -> np.ndarray:
        """Upper corner of the bounds, shape (3,)."""
        return self._hi  # type: ignore[attr-defined]

    def with_obstacles(self, extra: Iterable[Box]) -> "World":
        """A new world with ``extra`` static obstacles added (e.g. a sensed pop-up)."""
        return dataclasses.replace(self, obstacles=self.obstacles + tuple(extra))

    def static_only(self) -> "World":
        """This world without pop-up and moving obstacles."""
        return World(self.bounds, self.obstacles)

    def obstacles_at(self, t: float) -> tuple[Box, ...]:
        """Every obstacle present at time ``t`` (static, appeared pop-ups, moving ones where they are)."""
        out = list(self.obstacles)
        out += [b for (tp, b) in self.popups if tp <= t]
        for m in self.moving:
            b = m.at(t)
            if b is not None:
                out.append(b)
        return tuple(out)

    def contains(self, point: Sequence[float]) -> bool:
        """Whether ``point`` lies inside the closed bounds."""
        p = np.asarray(point, dtype=float)
        return bool(np.all(p >= self.lower) and np.all(p <= self.upper))

    def __repr__(self) -> str:
        return (
            f"World(bounds={self.bounds}, obstacles=<{len(self.obstacles)} boxes>, "
            f"popups=<{len(self.popups)}>, moving=<{len(self.moving)}>)"
        )


def _point(name: str, value: object) -> np.ndarray:
    try:
        arr = np.array(value, dtype=float).reshape(-1)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"Problem.{name}: expected 3 coordinates, got {value!r}") from exc
    if arr.shape != (3,):
        raise ValueError(f"Problem.{name}: expected 3 coordinates, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"Problem.{name}: coordinates must be finite, got {arr.tolist()}")
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, eq=False)
class Problem:
    """One UAV's planning problem: go from ``start`` to ``goal`` through ``world``.

    A path is ``n_waypoints + 2`` points: start, the free waypoints (the paper's
    ``Q - 1``), goal. Its cost is Eq. 1 of the paper (:class:`CostModel`); it is
    feasible when every point is inside the bounds and no segment meets an obstacle
    grown by ``clearance`` metres (closed boxes, exact test).

    Parameters
    ----------
    world : World
    start, goal : array_like, shape (3,), metres
    n_waypoints : int or None
        Number of free intermediate waypoints (>= 1 for waypoint planners; 0 allowed
        for a straight line), at most :data:`MAX_WAYPOINTS`. ``None``: the planner
        chooses the count (:mod:`planners.waypoints`; ``PlanResult.extras["n_waypoints"]``).
    cost : CostModel
        Eq. 1 gains ``k_c`` (climb) and ``k_d`` (descent).
    clearance : float, metres
        Margin added around every obstacle (e.g. the guidance law's worst deviation).
    moving : sequence of MovingBox or planners.timed.TimedBox, optional
        Obstacles moving at constant velocity (and, through
        :func:`planners.timed.path_tube`, other UAVs' timed paths). When given, a path
        is taken as flown at constant ``speed`` from ``t_start`` and each segment is
        tested exactly against where every moving box is while it is flown; the
        violation of :meth:`evaluate` includes those contacts. Grown by ``clearance``.
        Empty by default: the problem is then purely static, as before.
    t_start : float, s
        Time at which the UAV is at ``start`` (used only with ``moving``).
    speed : float, m/s, optional
        Constant flight speed; required when ``moving`` is not empty.
    max_turn : float, radians, optional
        Flight limit: largest heading change at a waypoint (see :mod:`planners.limits`).
    max_slope : float, optional
        Flight limit: largest ``|dz| / horizontal length`` of a segment; with
        ``turn_radius``, of every station interval of the flown path instead (default
        there :data:`planners.flyable.DEFAULT_MAX_SLOPE`, ``tan(40 deg)``).
    turn_radius : float, metres, optional
        With a radius ``R``, cost and feasibility are those of the path as flown
        (:mod:`planners.flyable`): corners rounded by arcs of radius ``R``, altitude
        linear in distance along the rounded path, slopes within ``max_slope``, room
        for neighbouring fillets, arcs checked conservatively (by at most 0.1 m, never
        missing a contact; :mod:`planners.flyable_kernel`). With ``speed`` given, ``R``
        below the UAV's minimum turn radius ``speed^2 / (g tan 45 deg)`` is refused.
        ``max_turn`` still limits the polyline's heading change at each waypoint.
        ``None`` (default): the polyline itself is flown, as before.
    start_heading : float, radians, optional
        Heading at ``start`` (the guidance's ``psi``: from x toward y); the flown path
        starts with a turn of radius ``turn_radius`` from it. Requires ``turn_radius``.
    loiter_room : planners.room.LoiterRoom, optional
        A preference for room to break off into a loiter circle along the path: the cost
        is Eq. 1 plus ``loiter_room.weight`` times the length along which no loiter of
        that radius and clearance fits on either side (:mod:`planners.room`; feasibility
        is unchanged). ``None`` (default): Eq. 1 alone.

    Raises
    ------
    ValueError
        If start or goal is malformed, outside the bounds or inside an (inflated)
        obstacle, if ``n_waypoints`` is negative, or ``clearance`` is negative; if
        ``moving`` holds something else than moving boxes, or is given without a
        positive finite ``speed``, or ``t_start`` is not finite; if ``turn_radius`` is
        not finite and positive or is below the minimum turn radius at ``speed``; if
        ``start_heading`` is not finite or is given without ``turn_radius``; if
        ``loiter_room`` is not a :class:`~planners.room.LoiterRoom`.
    """

    world: World
    start: np.ndarray
    goal: np.ndarray
    n_waypoints: int | None = 5
    cost: CostModel = field(default_factory=CostModel)
    clearance: float = 0.0
    moving: tuple = ()
    t_start: float = 0.0
    speed: float | None = None
    max_turn: float | None = None
    max_slope: float | None = None
    turn_radius: float | None = None
    start_heading: float | None = None
    loiter_room: LoiterRoom | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.world, World):
            raise ValueError(f"Problem.world: expected a World, got {type(self.world).__name__}")
        object.__setattr__(self, "start", _point("start", self.start))
        object.__setattr__(self, "goal", _point("goal", self.goal))
        if self.n_waypoints is not None:
            if isinstance(self.n_waypoints, bool) or not isinstance(self.n_waypoints, (int, np.integer)):
                raise ValueError(f"Problem.n_waypoints: expected an integer or None, got {self.n_waypoints!r}")
            if not 0 <= self.n_waypoints <= MAX_WAYPOINTS:
                raise ValueError(f"Problem.n_waypoints: must be in [0, {MAX_WAYPOINTS}] (MAX_WAYPOINTS), got {self.n_waypoints}")
            object.__setattr__(self, "n_waypoints", int(self.n_waypoints))
        if not isinstance(self.cost, CostModel):
            raise ValueError(f"Problem.cost: expected a CostModel, got {type(self.cost).__name__}")
        _finite("Problem.clearance", self.clearance)
        if self.clearance < 0:
            raise ValueError(f"Problem.clearance: must be >= 0, got {self.clearance}")
        object.__setattr__(self, "clearance", float(self.clearance))
        boxes = self.world.box_array.copy()
        boxes[:, :3] -= self.clearance
        boxes[:, 3:] += self.clearance
        boxes.setflags(write=False)
        object.__setattr__(self, "_inflated", boxes)
        from .collision import sort_boxes

        sorted_boxes = sort_boxes(boxes)
        sorted_boxes.setflags(write=False)
        object.__setattr__(self, "_sorted", sorted_boxes)
        from .broadphase import grid_for

        object.__setattr__(self, "_grid", grid_for(sorted_boxes))  # broad phase, once per problem
        for name, p in (("start", self.start), ("goal", self.goal)):
            if not self.world.contains(p):
                raise ValueError(f"Problem.{name} {p.tolist()} is outside the world bounds {self.world.bounds}")
            inside = np.all((p >= boxes[:, :3]) & (p <= boxes[:, 3:]), axis=1)
            if inside.any():
                j = int(np.argmax(inside))
                raise ValueError(
                    f"Problem.{name} {p.tolist()} is inside obstacle {j} "
                    f"{self.world.obstacles[j].as_array().tolist()} (clearance {self.clearance} m)"
                )
        # flight limits (optional)
        if self.max_turn is not None:
            _finite("Problem.max_turn", self.max_turn)
            if not 0 < self.max_turn <= math.pi:
                raise ValueError(f"Problem.max_turn: must be in (0, pi] radians, got {self.max_turn}")
            object.__setattr__(self, "max_turn", float(self.max_turn))
        if self.max_slope is not None:
            _finite("Problem.max_slope", self.max_slope)
            if self.max_slope <= 0:
                raise ValueError(f"Problem.max_slope: must be > 0, got {self.max_slope}")
            object.__setattr__(self, "max_slope", float(self.max_slope))
        # time-aware model (optional): moving boxes and other UAVs' timed paths
        _finite("Problem.t_start", self.t_start)
        object.__setattr__(self, "t_start", float(self.t_start))
        if self.speed is not None:
            _finite("Problem.speed", self.speed)
            if self.speed <= 0:
                raise ValueError(f"Problem.speed: must be > 0, got {self.speed}")
            object.__setattr__(self, "speed", float(self.speed))
        moving = tuple(self.moving)
        object.__setattr__(self, "moving", moving)
        if moving:
            if self.speed is None:
                raise ValueError("Problem.speed: required (m/s) when moving obstacles are given")
            from .timed import timed_box_array

            tb = timed_box_array(moving, self.clearance)
            tb.setflags(write=False)
            object.__setattr__(self, "_timed", tb)
            from .broadphase import timed_grid_for

            object.__setattr__(self, "_timed_grid", timed_grid_for(tb))
        # flown paths (optional): turn radius and start heading
        if self.turn_radius is not None:
            from .flyable import check_turn_radius

            object.__setattr__(self, "turn_radius", check_turn_radius(self.turn_radius, self.speed))
        if self.start_heading is not None:
            if self.turn_radius is None:
                raise ValueError("Problem.start_heading: requires turn_radius (a heading means nothing to a polyline)")
            _finite("Problem.start_heading", self.start_heading)
            object.__setattr__(self, "start_heading", float(self.start_heading))
        if self.loiter_room is not None and not isinstance(self.loiter_room, LoiterRoom):
            raise ValueError(f"Problem.loiter_room: expected a LoiterRoom or None, got {type(self.loiter_room).__name__}")
        if self.loiter_room is not None:  # its broad phase, once per problem
            object.__setattr__(self, "_room_grid", room_grid(self.world.box_array))
        if self.turn_radius is not None:
            from .flyable_kernel import flown_model

            fm = flown_model(
                self._sorted, self.world.lower, self.world.upper, self.cost.k_c, self.cost.k_d,
                self.turn_radius, self.start_heading, self.max_slope,
                timed=self.timed_boxes if self.moving else None, t_start=self.t_start, speed=self.speed,
                grid=self._grid, timed_grid=getattr(self, "_timed_grid", None),
            )
            object.__setattr__(self, "_flown_model", fm)

    # -- geometry ------------------------------------------------------------------
    @property
    def inflated_boxes(self) -> np.ndarray:
        """Obstacles grown by ``clearance``, read-only, shape (M, 6)."""
        return self._inflated  # type: ignore[attr-defined]

    @property
    def timed_boxes(self) -> np.ndarray:
        """Moving obstacles as timed boxes grown by ``clearance``, read-only, shape (M, 12)
        (:data:`planners.timed.TIMED_COLUMNS`); empty without ``moving``."""
        return getattr(self, "_timed", np.zeros((0, 12)))

    @property
    def dim(self) -> int:
        """Number of decision variables, ``3 * n_waypoints``.

        Raises
        ------
        ValueError
            When the count is left to the planner (``n_waypoints=None``).
        """
        if self.n_waypoints is None:
            raise ValueError("Problem.dim: n_waypoints is None (the planner chooses the count)")
        return 3 * self.n_waypoints

    def straight_line(self, n_waypoints: int | None = None) -> np.ndarray:
        """The straight path start -> goal with evenly spaced waypoints, shape (K, 3)
        (``K = 2`` when neither ``n_waypoints`` nor the problem gives a count)."""
        n = self.n_waypoints if n_waypoints is None else int(n_waypoints)
        n = 0 if n is None else n
        s = np.linspace(0.0, 1.0, n + 2)[:, None]
        return self.start[None, :] * (1.0 - s) + self.goal[None, :] * s

    def to_path(self, x: np.ndarray) -> np.ndarray:
        """Decision vectors to full paths.

        Parameters
        ----------
        x : ndarray, shape (N, 3 * n_waypoints) or (3 * n_waypoints,)
            With ``n_waypoints=None`` the count is the vectors' length over 3.

        Returns
        -------
        ndarray, shape (N, n_waypoints + 2, 3) or (n_waypoints + 2, 3)
        """
        x = np.asarray(x, dtype=float)
        single = x.ndim == 1
        q = x.shape[-1] // 3 if self.n_waypoints is None else self.n_waypoints
        xb = x.reshape(-1, q, 3)
        n = xb.shape[0]
        out = np.empty((n, q + 2, 3))
        out[:, 0] = self.start
        out[:, -1] = self.goal
        out[:, 1:-1] = xb
        return out[0] if single else out

    def evaluate(self, paths: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Eq. 1 cost and constraint violation of a batch of paths (the hot path).

        Parameters
        ----------
        paths : ndarray, shape (N, K, 3) or (K, 3), metres
            Full paths including start and goal (``K = n_waypoints + 2`` for waypoint
            planners; any ``K >= 2`` is accepted).

        Returns
        -------
        costs : ndarray, shape (N,)
            Eq. 1 cost; ``inf`` where the path is infeasible (the paper's rule).
        violations : ndarray, shape (N,)
            0 exactly when the path is feasible; otherwise the length of path inside
            inflated obstacles plus the distance of points outside the bounds, plus
            :data:`planners.collision.CONTACT_VIOLATION` per segment/box contact so
            that a segment merely grazing a box still counts.

        Notes
        -----
        Compiled with numba (:func:`planners.collision.evaluate_batch`); it agrees
        with the pure-Python loop :func:`planners.reference.evaluate_reference`.
        """
        from .collision import evaluate_batch

        arr = np.asarray(paths, dtype=float)
        single = arr.ndim == 2
        if single:
            arr = arr[None]
        if arr.ndim != 3 or arr.shape[2] != 3 or arr.shape[1] < 2:
            raise ValueError(f"Problem.evaluate: expected paths of shape (N, K, 3) with K >= 2, got {arr.shape}")
        if (self.moving or self.max_turn is not None or self.max_slope is not None or self.turn_radius is not None
                or self.loiter_room is not None):
            costs, viol, _ = self.evaluate_full(arr)
            return costs, viol
        costs, viol, _ = evaluate_batch(
            arr, self._sorted, self.world.lower, self.world.upper, self.cost.k_c, self.cost.k_d, presorted=True,
            grid=self._grid,
        )
        return costs, viol

    def evaluate_full(self, paths: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Like :meth:`evaluate` but also returns the Eq. 1 cost of infeasible paths.

        Returns
        -------
        costs, violations, raw_costs : ndarray, shape (N,)
            ``raw_costs`` is Eq. 1 whatever the feasibility (used by penalty methods).
        """
        arr = np.asarray(paths, dtype=float)
        if arr.ndim == 2:
            arr = arr[None]
        costs, viol, raw = self._evaluate_flown(arr) if self.turn_radius is not None else self._evaluate_polyline(arr)
        if self.loiter_room is None:
            return costs, viol, raw
        extra = self.loiter_room.weight * room_lengths(arr, self.world.box_array, self.world.lower, self.world.upper,
                                                       self.loiter_room, grid=self._room_grid)  # type: ignore[attr-defined]
        return costs + extra, viol, raw + extra

    def _evaluate_polyline(self, arr: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`evaluate_full` of the polylines (no ``turn_radius``), without the loiter room."""
        from .collision import evaluate_batch

        costs, viol, raw = evaluate_batch(
            arr, self._sorted, self.world.lower, self.world.upper, self.cost.k_c, self.cost.k_d, presorted=True,
            grid=self._grid,
        )
        if self.moving:
            from .timed import timed_violations

            viol = viol + timed_violations(arr, self._timed, speed=self.speed, t_start=self.t_start,
                                           grid=self._timed_grid)
            costs = np.where(viol == 0.0, raw, np.inf)
        if self.max_turn is not None or self.max_slope is not None:
            from .limits import limit_violations

            viol = viol + limit_violations(arr, max_turn=self.max_turn, max_slope=self.max_slope)
            costs = np.where(viol == 0.0, raw, np.inf)
        return costs, viol, raw

    def _evaluate_flown(self, arr: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`evaluate_full` of the flown paths (``turn_radius`` set)."""
        if arr.ndim != 3 or arr.shape[2] != 3 or arr.shape[1] < 2:
            raise ValueError(f"Problem.evaluate: expected paths of shape (N, K, 3) with K >= 2, got {arr.shape}")
        costs, viol, raw = self._flown_model.evaluate(arr)  # type: ignore[attr-defined]
        if self.max_turn is not None:
            from .limits import limit_violations

            viol = viol + limit_violations(arr, max_turn=self.max_turn)
            costs = np.where(viol == 0.0, raw, np.inf)
        return costs, viol, raw

    def flown(self, path: np.ndarray):
        """The flown geometry of one path (:class:`planners.flyable.FlyablePath`), or
        ``None`` without ``turn_radius`` (the polyline itself is flown)."""
        if self.turn_radius is None:
            return None
        from .flyable import flyable_path

        return flyable_path(path, self.turn_radius, self.start_heading, max_slope=self.max_slope)

    def describe(self) -> dict:
        """The model settings as plain JSON values (for ``result.json`` and logs)."""
        return {
            "n_waypoints": self.n_waypoints,
            "clearance": self.clearance,
            "k_c": self.cost.k_c,
            "k_d": self.cost.k_d,
            "turn_radius": self.turn_radius,
            "start_heading": self.start_heading,
            "max_turn": self.max_turn,
            "max_slope": self.max_slope,
            "speed": self.speed,
            "t_start": self.t_start,
            "moving": len(self.moving),
        }

    def is_feasible(self, path: np.ndarray) -> bool:
        """Exact feasibility of one path, shape (K, 3)."""
        _, v = self.evaluate(np.asarray(path, dtype=float)[None])
        return bool(v[0] == 0.0)

    def with_world(self, world: World) -> "Problem":
        """This problem in another world (e.g. after a pop-up appeared)."""
        return dataclasses.replace(self, world=world)

    def __repr__(self) -> str:
        return (
            f"Problem(start={self.start.tolist()}, goal={self.goal.tolist()}, n_waypoints={self.n_waypoints}, "
            f"cost={self.cost}, clearance={self.clearance}, turn_radius={self.turn_radius}, "
            f"start_heading={self.start_heading}, world={self.world!r})"
        )
