"""The scenario model: UAVs, the scenario, and what is known of its obstacles at a time.

:meth:`Scenario.problem` is the one builder of a UAV's planning :class:`planners.Problem`
(``uavplan plan``, the comparison harness; usable by the mission): it plans against
:meth:`Scenario.knowledge`, the obstacles known at a time.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, field, replace
from typing import Any, Iterable

from planners import Box, CostModel, MovingBox, Problem, World

from ..geodetic import Origin

__all__ = ["ScenarioError", "UAVSpec", "MissionMode", "Knowledge", "Scenario", "with_uavs"]


class ScenarioError(ValueError):
    """A scenario file or name that cannot be used; the message names file, key and reason."""


@dataclass(frozen=True)
class UAVSpec:
    """One UAV: start and goal (metres)."""

    start: tuple[float, float, float]
    goal: tuple[float, float, float]


#: The switches of a flyable mission in ``[mission]`` (the ``MissionMode`` and
#: ``MissionConfig`` fields of those names) and their defaults.
MISSION_DEFAULTS = {
    "give_way": False, "base_flown_tubes": False, "improve_flight": True, "share_sensing": True, "recheck_flight": False,
    "loiter_room": True,
}
#: Their names.
MISSION_SWITCHES = tuple(MISSION_DEFAULTS)
#: The longest wait at the base of a flyable mission's UAV without a feasible plan there,
#: seconds (``[mission] max_departure_delay_s``, ``MissionConfig.max_departure_delay_s``).
MAX_DEPARTURE_DELAY_S = 20.0


@dataclass(frozen=True)
class MissionMode:
    """How a mission flew the scenario (the ``[mission]`` table ``uavplan mission`` writes
    into ``scenario.toml``, so that replaying the file flies the same mission).

    Attributes
    ----------
    flyable : bool
        Flyable paths (True) or the polyline mission (False).
    turn_radius : float or None, metres
        The planning and tracking turn radius of a flyable mission (None for polylines).
    give_way : bool
        Whether the flyable mission gave way to other UAVs (``MissionConfig.give_way``).
    base_flown_tubes : bool
        Whether its UAVs planned at the base around the flown tubes of the others
        (``MissionConfig.base_flown_tubes``).
    improve_flight : bool
        Whether its UAVs kept replanning while a flight passed closer than the standoff
        (``MissionConfig.improve_flight``).
    share_sensing : bool
        Whether its UAVs told those within communication range of the obstacles they sensed
        (``MissionConfig.share_sensing``).
    recheck_flight : bool
        Whether its UAVs checked their adopted path's flight again on learning of an
        obstacle (``MissionConfig.recheck_flight``).
    loiter_room : bool
        Whether its UAVs' plans preferred room for a loiter along the path
        (``MissionConfig.loiter_room``).
    max_departure_delay_s : float, s
        The longest wait at the base of a UAV without a feasible plan there
        (``MissionConfig.max_departure_delay_s``).
    """

    flyable: bool
    turn_radius: float | None = None
    give_way: bool = MISSION_DEFAULTS["give_way"]
    base_flown_tubes: bool = MISSION_DEFAULTS["base_flown_tubes"]
    improve_flight: bool = MISSION_DEFAULTS["improve_flight"]
    share_sensing: bool = MISSION_DEFAULTS["share_sensing"]
    recheck_flight: bool = MISSION_DEFAULTS["recheck_flight"]
    loiter_room: bool = MISSION_DEFAULTS["loiter_room"]
    max_departure_delay_s: float = MAX_DEPARTURE_DELAY_S


def _plural(n: int, word: str) -> str:
    return f"{n} {word}" + ("" if n == 1 else "s")


@dataclass(frozen=True)
class Knowledge:
    """The obstacles of a scenario split into what a plan made at ``at_time`` knows and what it does not.

    Attributes
    ----------
    at_time : float, s
    static : tuple of Box
        The static obstacles.
    popups : tuple of (float, Box)
        Pop-ups already appeared at ``at_time`` (``t <= at_time``): static from then on.
    moving : tuple of MovingBox
        Moving boxes present at ``at_time`` (or before it, at rest): planned against in
        time, where they will be while the path is flown.
    unknown_popups : tuple of (float, Box)
        Pop-ups that appear after ``at_time``: not planned against.
    unknown_moving : tuple of MovingBox
        Moving boxes absent at ``at_time`` (``present_before`` false and ``t0 > at_time``).
    """

    at_time: float
    static: tuple[Box, ...]
    popups: tuple[tuple[float, Box], ...]
    moving: tuple[MovingBox, ...]
    unknown_popups: tuple[tuple[float, Box], ...]
    unknown_moving: tuple[MovingBox, ...]

    def obstacles(self) -> tuple[Box, ...]:
        """The known boxes that stand still: static obstacles, then the appeared pop-ups."""
        return self.static + tuple(b for _, b in self.popups)

    def describe(self) -> str:
        """One line, e.g. ``planned against 15 static, 2 moving; not known at t=0: 5 pop-ups``."""
        known = [f"{len(self.static)} static"]
        if self.popups:
            known.append(f"{_plural(len(self.popups), 'appeared pop-up')}")
        known.append(f"{len(self.moving)} moving")
        unknown = []
        if self.unknown_popups:
            unknown.append(_plural(len(self.unknown_popups), "pop-up"))
        if self.unknown_moving:
            unknown.append(f"{len(self.unknown_moving)} moving")
        tail = f"; not known at t={self.at_time:g}: {', '.join(unknown)}" if unknown else ""
        return "planned against " + ", ".join(known) + tail

    def to_dict(self) -> dict[str, Any]:
        """Counts for ``result.json``: what was planned against and what was not."""
        return {
            "at_time_s": self.at_time,
            "planned_against": {"static": len(self.static), "popups": len(self.popups), "moving": len(self.moving)},
            "not_known": {"popups": len(self.unknown_popups), "moving": len(self.unknown_moving)},
            "summary": self.describe(),
        }


@dataclass(frozen=True, eq=False)
class Scenario:
    """A complete scenario.

    Attributes
    ----------
    name : str
    world : World
        Bounds, static obstacles, pop-ups ``(t, Box)`` and moving boxes.
    uavs : tuple of UAVSpec
    speed : float, m/s
    sensor_range, comm_range, separation : float, metres
    n_waypoints : int
        Free waypoints per path (the paper's Q - 1 = 5).
    cost : CostModel
    clearance : float, metres
        Obstacle inflation used by planners.
    seed : int or None
        Seed the scenario was generated from (generated scenarios only).
    origin : experiments.geodetic.Origin or None
        WGS-84 point of the world's ``(0, 0, 0)`` (x east, y north, z up), if given.
    source : str
        ``"paper (seed S)"``, the packaged scenario's name or the file path.
    mission : MissionMode or None
        How a mission flew it (``scenario.toml`` written by ``uavplan mission``), if recorded.
    """

    name: str
    world: World
    uavs: tuple[UAVSpec, ...]
    speed: float = 12.0
    sensor_range: float = 100.0
    comm_range: float = 250.0
    separation: float = 20.0
    n_waypoints: int = 5
    cost: CostModel = field(default_factory=CostModel)
    clearance: float = 0.0
    seed: int | None = None
    source: str = ""
    origin: Origin | None = None
    mission: MissionMode | None = None

    def knowledge(self, at_time: float = 0.0, *, with_popups: bool = False) -> Knowledge:
        """What a plan made at ``at_time`` (s) knows of the obstacles.

        Parameters
        ----------
        at_time : float, s
        with_popups : bool
            Take every pop-up as known (appeared) whatever its time.

        Raises
        ------
        ValueError
            If ``at_time`` is not a finite number.
        """
        if isinstance(at_time, bool) or not isinstance(at_time, numbers.Real) or not math.isfinite(at_time):
            raise ValueError(f"at_time: expected a finite number of seconds, got {at_time!r}")
        t = float(at_time)
        w = self.world
        appeared = tuple(p for p in w.popups if with_popups or p[0] <= t)
        later = tuple(p for p in w.popups if not (with_popups or p[0] <= t))
        present = tuple(m for m in w.moving if m.present_before or m.t0 <= t)
        absent = tuple(m for m in w.moving if not (m.present_before or m.t0 <= t))
        return Knowledge(t, w.obstacles, appeared, present, later, absent)

    def problem(self, uav: int, *, at_time: float = 0.0, with_popups: bool = False, **overrides: Any) -> Problem:
        """The planning problem of UAV ``uav`` (0-based) from its start, planned at ``at_time``.

        The one builder of a UAV's :class:`planners.Problem`: it plans against
        :meth:`knowledge` at ``at_time``: the static boxes and the pop-ups appeared by then
        as the world's obstacles, and the moving boxes time-aware
        (``Problem(moving=..., t_start=at_time, speed=self.speed)``: where they will be
        while the path is flown at the scenario's speed). Pop-ups appearing later are not
        planned against. Without moving boxes the problem is purely static (the paper's
        scenarios).

        Parameters
        ----------
        uav : int
        at_time : float, s
            When the UAV is at its start.
        with_popups : bool
            Include every pop-up as if known from the start.
        **overrides
            Any other :class:`planners.Problem` keyword: ``n_waypoints``, ``cost``,
            ``clearance``, ``max_turn``, ...

        Raises
        ------
        ValueError
            If ``uav`` is out of range or the problem is invalid.
        """
        if not 0 <= uav < len(self.uavs):
            raise ValueError(f"uav {uav} out of range: scenario {self.name!r} has {len(self.uavs)} UAVs (0-{len(self.uavs) - 1})")
        known = self.knowledge(at_time, with_popups=with_popups)
        world = World(self.world.bounds, known.obstacles())
        u = self.uavs[uav]
        kw = {
            "n_waypoints": self.n_waypoints, "cost": self.cost, "clearance": self.clearance,
            "moving": known.moving, "t_start": known.at_time, "speed": self.speed, **overrides,
        }
        return Problem(world, u.start, u.goal, **kw)

    def problems(self) -> list[Problem]:
        """Every UAV's problem at t = 0."""
        return [self.problem(i) for i in range(len(self.uavs))]


def with_uavs(sc: Scenario, uavs: Iterable[UAVSpec]) -> Scenario:
    """A copy of ``sc`` with other UAVs."""
    return replace(sc, uavs=tuple(uavs))
