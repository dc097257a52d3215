"""The mission's options (one frozen dataclass), what they resolve to for a scenario, and the planner factory."""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from enum import Enum
from functools import lru_cache
from typing import TYPE_CHECKING, Any, Mapping, Protocol, runtime_checkable

import numpy as np

from guidance import Gains, UAVParams, deviation_margin
from planners import Planner, available, make
from planners.flyable import min_turn_radius

from ..scenarios.model import MAX_DEPARTURE_DELAY_S, MISSION_DEFAULTS, MISSION_SWITCHES

if TYPE_CHECKING:
    from ..scenarios import Scenario

__all__ = [
    "Clock",
    "MISSION_PLANNER",
    "INITIAL_BUDGET_S",
    "MissionConfig",
    "MissionSettings",
    "PlannerFactory",
    "RegistryPlanner",
    "default_clearance",
    "flyable_clearance",
    "tracking_bound",
    "TURN_RADIUS_FACTOR",
    "FLYABLE_MAX_SLOPE_DEG",
    "LOITER_ROOM_WEIGHT",
]

#: The mission's planning turn radius, as a multiple of the UAV's minimum turn radius
#: ``V^2 / (g tan 45 deg)`` (14.68 m at 12 m/s, so R = 17.6 m): the headroom keeps the
#: tracker's bank below its 45 deg limit while it corrects a cross-track error on an arc.
TURN_RADIUS_FACTOR = 1.2
#: Slope limit of flyable plans (degrees): the tracker keeps its 1.53 m bound for slope
#: changes up to 20 deg (40 deg slope changes give 7.5 m), so plans climb and descend at
#: most ``tan(20 deg)``.
FLYABLE_MAX_SLOPE_DEG = 20.0
#: With ``loiter_room``: the cost of a metre of path without room for the fallback loiter,
#: on top of its Eq. 1 cost (a metre flown costs 1): a way around a street is taken when it
#: is less than 4 times as long as the street. Chosen on ``pso+nlp``'s seeds 32, 35, 38, 41,
#: 69, 88 and 95 at 5000/s (the README's "Room to loiter"), then measured on seeds 0-99.
LOITER_ROOM_WEIGHT = 3.0

#: The mission's default planner: the default PSO refined by the CasADi NLP under the
#: flyable model (``pso+nlp``). Chosen from the stored studies of
#: :mod:`experiments.mission_studies` flown with ``loiter_room`` (``planners-loiter-room``,
#: ``rate5000-loiter-room`` and the other ``-loiter-room`` studies): the planner of the
#: shortest flights and, with room to loiter, of missions as safe as any; the README gives
#: the comparison.
MISSION_PLANNER = "pso+nlp"
#: Default budget of an initial plan at the base, simulated seconds (the paper: 60 s;
#: under the evaluation clock at 5000 per second this is 50000 evaluations).
INITIAL_BUDGET_S = 10.0


class Clock(Enum):
    """What a plan's budget of ``T`` simulated seconds buys (``summary.json``: ``clock``).

    ``WALL``: ``T`` seconds of real time (the paper's anytime setting; depends on the
    machine's load). ``CPU``: ``T`` CPU seconds of the planner's process
    (``Budget(cpu_seconds=T)``): the same work on a busy machine as on an idle one, up
    to the planner's own variation. ``EVALUATIONS``: ``evaluation_rate * T`` path
    evaluations, reproducible bit for bit.
    """

    WALL = "wall"
    CPU = "cpu"
    EVALUATIONS = "evaluations"


@runtime_checkable
class PlannerFactory(Protocol):
    """What the mission plans with: ``factory(seed)`` gives a fresh planner for one plan.

    ``name`` is what ``summary.json`` records as the planner.
    """

    name: str

    def __call__(self, seed: int) -> Planner: ...


@dataclass(frozen=True)
class RegistryPlanner:
    """A :class:`PlannerFactory` of a registered planner: ``make(name, seed=seed, **params)``.

    Raises
    ------
    ValueError
        If ``name`` is not registered.
    """

    name: str
    params: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.name not in available():
            raise ValueError(f"unknown planner {self.name!r} (available: {', '.join(available())})")

    def __call__(self, seed: int) -> Planner:
        return make(self.name, seed=seed, **dict(self.params))


def default_clearance(gains: Gains, params: UAVParams, scenario_clearance: float = 0.0, cap: float = 15.0) -> float:
    """The planning clearance the mission uses unless told otherwise.

    The guidance analysis' worst deviation on the standard corners
    (:func:`guidance.deviation_margin`), but at least one minimum turn radius (a
    replanned path starts with a turn from the UAV's current heading, up to 180 deg,
    which deviates by up to about that much), at least the scenario's clearance, at
    most ``cap`` metres.
    """
    margin = float(params.min_turn_radius)
    margin = max(margin, float(deviation_margin(gains, params)))
    return min(max(scenario_clearance, margin), cap)


@lru_cache(maxsize=32)
def tracking_bound(gains: Gains, params: UAVParams, turn_radius: float) -> float:
    """The tracker's measured worst cross-track deviation (m) from the flown geometry of
    radius ``turn_radius`` on the flyable corner set (:func:`guidance.deviation_margin`;
    this kinematic model: no wind, no roll lag). Computed once per (gains, params, R)."""
    return float(deviation_margin(gains, params, turn_radius=turn_radius))


def flyable_clearance(
    gains: Gains, params: UAVParams, turn_radius: float, *, dt: float, sensing_margin: float, standoff: float,
    scenario_clearance: float = 0.0,
) -> float:
    """The planning clearance of flyable missions (``MissionConfig.flyable``), in metres.

    ``clearance = standoff + e_track + e_time + e_sense``, at least the scenario's clearance:

    * ``standoff``: the distance the flown trajectory is to keep from every obstacle
      (default 5 m);
    * ``e_track`` (:func:`tracking_bound`): the tracker flies the planned geometry (the
      one :class:`planners.Problem` with ``turn_radius`` costs and checks) within this
      bound, computed on the flyable corner set (turns 30-150 deg, a 180 deg first turn,
      slope changes up to 20 deg) and measured in the README, section "Guidance";
    * ``e_time = V dt``: a new path is handed to the guidance at a step boundary and
      the flown trajectory is checked at steps of ``dt``, so the UAV can be one step
      (1.2 m) from where the constant-speed timed model has it;
    * ``e_sense``: the error of a sensed obstacle's box (``sensing_margin``; the
      simulation senses boxes exactly, so it covers an outside sensor's error).

    At 12 m/s, dt = 0.1 s and the defaults: 5 + ``e_track`` + 1.2 + 0.5 m (the sum is
    measured in the README, section "Flyable missions (the default), the fallback and
    the CPU clock"; the polyline mission uses a whole minimum turn radius, 14.68 m,
    which closes narrow passages).
    """
    e_track = tracking_bound(gains, params, float(turn_radius))
    e_time = float(params.V) * float(dt)
    return max(float(scenario_clearance), float(standoff) + e_track + e_time + float(sensing_margin))


def _positive(name: str, v: Any) -> None:
    if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
        raise ValueError(f"{name}: must be a finite number > 0, got {v!r}")


@dataclass(frozen=True)
class MissionConfig:
    """Options of a mission (every keyword of :class:`MissionSim` but the scenario, planner and seed).

    Attributes
    ----------
    evaluation_rate : float, optional
        Evaluations per simulated second of budget (the reproducible clock); ``None``
        gives each replan ``T_m`` seconds of wall-clock time (or CPU time with ``clock``).
    clock : Clock, optional
        Default: ``EVALUATIONS`` with an ``evaluation_rate``, else ``WALL``; ``CPU``
        (without a rate) gives each plan its budget in CPU seconds of the planner.
    initial_budget_s : float, s
        Budget of each initial plan at the base (the paper: 60 s).
    gains : guidance.Gains, optional
        Guidance gains (default K1 = K2 = 10).
    params : guidance.UAVParams, optional
        UAV limits; the speed is the scenario's.
    dt : float, s
        Simulation step.
    time_limit : float, s, optional
        Default: 3x the longest straight start-goal time plus 60 s.
    check_period : float, s
        How often plans are compared (conflict checks also run at once after a detection).
    settle_s : float, s
        Guidance reaction time in ``T_m``.
    min_replan_waypoints : int
        Fewest free waypoints of a replanned path (the paper: min 2).
    min_budget_s : float, s
        Budget of a best-effort replan in an unavoidable situation.
    horizon_s : float, s
        How far ahead a sensed UAV outside communication range is extrapolated.
    clearance : float, metres, optional
        Obstacle inflation for planning and conflict checks; default
        :func:`default_clearance` capped at ``max_clearance``.
    max_clearance : float, metres
        Cap of the default clearance.
    max_replan_s : float, s, optional
        Cap of a replan's budget (default ``sensor_range / V``, the paper's "less than
        100/12 s"): a far conflict is then resolved soon rather than after a long planning time.
    check_fraction : float
        Conflicts are detected against obstacles and UAV tubes grown by
        ``check_fraction * clearance`` while replans avoid them grown by the full
        clearance: this hysteresis keeps a fresh path that passes close to an
        obstacle from triggering a new conflict at the next check.
    uav_horizon_s : float, s
        A predicted loss of separation with another UAV further ahead than this is
        not acted on yet (both plans will change before; it is checked again every ``check_period``).
    max_turn_deg, slope_fraction : float, optional
        Flight limits given to the planner (:mod:`planners.limits`); off by default
        (on the 50-seed study they lowered the clean missions, since more replans find
        no path: measured in the README, section "The mission").
    departure_s : float, s
        At the base a UAV plans around the plans of the UAVs with a lower index in
        communication range and around the departures of the others (their first
        ``departure_s`` seconds straight toward their goals, not planned yet).
    max_departure_delay_s : float, s
        Flyable missions: a UAV that finds no feasible path at the base, from its heading
        or lined up with its plan, waits there (on the ground, out of the airspace) and
        departs later: its plan is made at the base for the first departure time
        ``k DEPARTURE_STEP_S`` (k = 1, 2, ...; :data:`experiments.mission.planning.DEPARTURE_STEP_S`)
        up to this delay (default :data:`experiments.scenarios.MAX_DEPARTURE_DELAY_S`, 20 s)
        with a feasible path against the other UAVs' tubes at that time. 0 (or no such
        time) launches it at once along the first segment of its infeasible plan, as the
        polyline mission does.
    flyable : bool
        Plan and fly the path as flown: every plan is a :class:`planners.Problem` with
        ``turn_radius = R`` and ``start_heading`` (the initial one at the base from the
        UAV's initial heading, toward its goal; every replan from the predicted state
        with its heading), slopes within ``tan(flyable_slope_deg)``, inside the world's
        bounds shrunk by the tracking bound, and flown by
        ``guidance.PathFollower(turn_radius=R)``; conflicts are checked on the flown
        geometry. The default clearance is then :func:`flyable_clearance` instead of
        a whole minimum turn radius. The default (measured on the 50-seed study in the
        README, section "Flyable missions (the default), the fallback and the CPU
        clock"). ``False`` keeps the polyline mission bit for bit.
    turn_radius_factor : float
        ``R`` = this times the minimum turn radius (default 1.2: R = 17.6 m at 12 m/s).
    turn_radius : float, metres, optional
        ``R`` itself instead (at least the minimum turn radius): what a replayed
        ``scenario.toml`` gives (its ``[mission]`` table records the radius flown).
    standoff_m, sensing_margin_m : float, metres
        Terms of :func:`flyable_clearance`: the distance to keep from obstacles in
        flight and the error of a sensed box.
    flyable_slope_deg : float, degrees
        Slope limit of flyable plans (the tracking bound holds for slope changes up to 20 deg).
    fallback_laps : int
        Laps of a flyable mission's fallback loiter circle (:mod:`experiments.mission.fallback`;
        flown again while no replan succeeds).
    resume_budget_s : float, s
        Budget of each attempt to plan to the goal from the fallback (one at a time).
    fallback_horizon_s : float, s
        How far ahead on its flight a UAV of a flyable mission looks for the branch point of
        the fallback it holds (:meth:`~experiments.mission.planning.Planning.hold`): the
        latest point with a feasible fallback is held, so that a stretch without room for
        one (a narrow passage shorter than this) is flown through rather than loitered before.
    give_way : bool
        Flyable missions: when the obstacles leave room for a fallback on the flight ahead
        within the sensed horizon but other UAVs' plans take it (a UAV flying alongside),
        fly the held fallback and let them pass instead of flying on to a fallback beyond
        the sensed region, which a pop-up sensed later may close
        (:meth:`~experiments.mission.planning.Planning.hold`). Off by default: a default
        changes only with the stored studies that measure it (see the README).
    base_flown_tubes : bool
        Flyable missions: at the base, a UAV plans around the tubes of the higher-priority
        UAVs' plans as flown (the flown geometry, the first turn from the heading at the
        base included, as every check in flight sees them: :func:`~experiments.mission.conflicts.shared_plan`)
        instead of their waypoint polylines, whose corners and first turn the flight leaves
        by up to several metres and whose timing differs. Off by default (see ``give_way``).
    improve_flight : bool
        Flyable missions: while the guidance's flight of the adopted path passes closer than
        the standoff to a known obstacle (a replan that found nothing better), keep
        replanning (``resume_budget_s`` each, at the checks) and adopt a path only when it
        flies farther, at least the standoff, with a fallback the UAV can hold on it
        (:meth:`~experiments.mission.planning.Planning.improve`). On by default.
    share_sensing : bool
        Flyable missions: a UAV that senses a pop-up or moving obstacle tells the flying
        UAVs within ``comm_range`` (as it shares its plan with them); they know it from
        their next sensing on and replan around it as if sensed (``detect`` event "told by").
        On by default (the paper's UAVs know only what they sense: False, and the polyline
        mission, fly that).
    recheck_flight : bool
        Flyable missions: when a UAV learns of a pop-up or moving obstacle (sensed or told),
        the guidance's flight of its adopted path is flown again against the boxes it now
        knows (the static ones and the pop-ups it knows, as when a path is adopted; moving
        obstacles stay with the conflict checks): a contact becomes a conflict, and a flight
        closer than the standoff is improved (``improve_flight``). Without it the flight is
        judged once, when the path is adopted, so a pop-up sensed later that leaves the path
        outside the check margin (``check_fraction`` x the clearance) but its flight inside
        the standoff is flown past that close. Off by default (see ``give_way``).
    loiter_room : bool
        Flyable missions: every plan (at the base, replans, improvements) prefers paths
        with room for the fallback loiter: its cost is Eq. 1 plus
        :data:`LOITER_ROOM_WEIGHT` times the length along which no loiter circle of the
        turn radius fits on either side with the fallback clearance
        (``Problem(loiter_room=...)``, :mod:`planners.room`). A UAV in a street narrower
        than that cannot turn away from a pop-up sensed at its end; the tightest paths run
        along such streets. On by default: with it ``pso+nlp``, the planner of the shortest
        paths, is also the planner of the safest missions (the README's "Room to loiter").

    Raises
    ------
    ValueError
        On a non-positive ``dt``, budget, check period or rate, or a limit out of range.
    """

    evaluation_rate: float | None = None
    initial_budget_s: float = INITIAL_BUDGET_S
    gains: Gains | None = None
    params: UAVParams | None = None
    dt: float = 0.1
    time_limit: float | None = None
    check_period: float = 0.5
    settle_s: float = 0.5
    min_replan_waypoints: int = 2
    min_budget_s: float = 0.05
    horizon_s: float = 20.0
    clearance: float | None = None
    max_clearance: float = 15.0
    max_replan_s: float | None = None
    check_fraction: float = 0.5
    uav_horizon_s: float = 20.0
    max_turn_deg: float | None = None
    slope_fraction: float | None = None
    departure_s: float = 5.0
    max_departure_delay_s: float = MAX_DEPARTURE_DELAY_S
    flyable: bool = True
    turn_radius_factor: float = TURN_RADIUS_FACTOR
    standoff_m: float = 5.0
    sensing_margin_m: float = 0.5
    flyable_slope_deg: float = FLYABLE_MAX_SLOPE_DEG
    fallback_laps: int = 4
    resume_budget_s: float = 2.0
    clock: Clock | None = None
    fallback_horizon_s: float = 20.0
    turn_radius: float | None = None
    give_way: bool = MISSION_DEFAULTS["give_way"]
    base_flown_tubes: bool = MISSION_DEFAULTS["base_flown_tubes"]
    improve_flight: bool = MISSION_DEFAULTS["improve_flight"]
    share_sensing: bool = MISSION_DEFAULTS["share_sensing"]
    recheck_flight: bool = MISSION_DEFAULTS["recheck_flight"]
    loiter_room: bool = MISSION_DEFAULTS["loiter_room"]

    def __post_init__(self) -> None:
        for name in ("dt", "initial_budget_s", "check_period"):
            _positive(name, getattr(self, name))
        r = self.evaluation_rate
        if r is not None and not (math.isfinite(r) and r > 0):
            raise ValueError(f"evaluation_rate: must be a finite number > 0, got {r!r}")
        if not (math.isfinite(self.departure_s) and self.departure_s >= 0):
            raise ValueError(f"departure_s: must be a finite number >= 0, got {self.departure_s!r}")
        if not (math.isfinite(self.max_departure_delay_s) and self.max_departure_delay_s >= 0):
            raise ValueError(f"max_departure_delay_s: must be a finite number >= 0, got {self.max_departure_delay_s!r}")
        if self.max_turn_deg is not None and not (0 < self.max_turn_deg <= 180):
            raise ValueError(f"max_turn_deg: must be in (0, 180], got {self.max_turn_deg!r}")
        if self.slope_fraction is not None and not (0 < self.slope_fraction <= 1):
            raise ValueError(f"slope_fraction: must be in (0, 1], got {self.slope_fraction!r}")
        if self.clock is not None:
            if not isinstance(self.clock, Clock):
                raise ValueError(f"clock: expected a Clock, got {self.clock!r}")
            if (self.clock is Clock.EVALUATIONS) != (r is not None):
                raise ValueError("clock: the evaluation clock needs an evaluation_rate, and only it takes one")
        for name in ("flyable", *MISSION_SWITCHES):
            if not isinstance(getattr(self, name), bool):
                raise ValueError(f"{name}: must be True or False, got {getattr(self, name)!r}")
        for name in MISSION_SWITCHES:  # one on by default never acts in a polyline mission either
            if getattr(self, name) and not MISSION_DEFAULTS[name] and not self.flyable:
                raise ValueError(f"{name}: only for the flyable mission")
        if not (isinstance(self.turn_radius_factor, (int, float)) and self.turn_radius_factor >= 1.0):
            raise ValueError(f"turn_radius_factor: must be >= 1 (R below the minimum turn radius is not flyable), "
                             f"got {self.turn_radius_factor!r}")
        for name in ("standoff_m", "sensing_margin_m"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
                raise ValueError(f"{name}: must be a finite number >= 0, got {v!r}")
        if isinstance(self.fallback_laps, bool) or not isinstance(self.fallback_laps, int) or self.fallback_laps < 1:
            raise ValueError(f"fallback_laps: must be an integer >= 1, got {self.fallback_laps!r}")
        _positive("resume_budget_s", self.resume_budget_s)
        _positive("fallback_horizon_s", self.fallback_horizon_s)
        if self.turn_radius is not None:
            _positive("turn_radius", self.turn_radius)
        if not (0 < self.flyable_slope_deg <= 40):
            raise ValueError(f"flyable_slope_deg: must be in (0, 40], got {self.flyable_slope_deg!r}")

    @property
    def resolved_clock(self) -> Clock:
        """The clock flown (``clock``, or what ``evaluation_rate`` implies)."""
        if self.clock is not None:
            return self.clock
        return Clock.WALL if self.evaluation_rate is None else Clock.EVALUATIONS

    @classmethod
    def keywords(cls) -> tuple[str, ...]:
        """The option names (the keywords :class:`MissionSim` and :func:`run_mission` accept)."""
        return tuple(f.name for f in fields(cls))


@dataclass(frozen=True)
class MissionSettings:
    """A :class:`MissionConfig` resolved for one scenario: every value the simulation uses.

    Attributes
    ----------
    config : MissionConfig
    gains : guidance.Gains
    params : guidance.UAVParams
        With the scenario's speed.
    clearance : float, metres
        The planning clearance flown.
    max_replan_s, time_limit : float, s
    max_turn : float or None, rad
    max_slope : float or None
        Largest slope (rise over run) given to the planner.
    turn_radius : float or None, metres
        The planning and tracking radius ``R`` of a flyable mission (None: polylines).
    tracking_bound : float, metres
        The tracker's measured bound at ``R`` (0 for polylines): the world's bounds are
        shrunk by it for planning.
    """

    config: MissionConfig
    gains: Gains
    params: UAVParams
    clearance: float
    max_replan_s: float
    time_limit: float
    max_turn: float | None
    max_slope: float | None
    turn_radius: float | None = None
    tracking_bound: float = 0.0

    @property
    def check_clearance(self) -> float:
        """The margin conflicts are detected with (``check_fraction`` x the clearance)."""
        return self.config.check_fraction * self.clearance

    @property
    def fallback_clearance(self) -> float:
        """The clearance a fallback is checked with (flyable missions): ``standoff + tracking
        bound + V dt`` (the planning clearance without the sensing margin: a fallback is
        checked against boxes already sensed), at most the planning clearance. Flown by the
        tracker, it keeps the standoff from every obstacle it was checked against."""
        own = float(self.config.standoff_m) + self.tracking_bound + float(self.params.V) * float(self.config.dt)
        return min(self.clearance, own)

    @property
    def emergency_clearance(self) -> float:
        """The clearance of a last-resort fallback (flyable missions): the tracking bound plus
        ``V dt``, no standoff. Tried only in an unavoidable situation when the UAV holds no
        fallback (:meth:`~experiments.mission.planning.Planning.replan`): flown by the
        tracker, it does not touch the obstacles it was checked against, where the
        best-effort path it replaces is not checked at all."""
        return min(self.fallback_clearance, self.tracking_bound + float(self.params.V) * float(self.config.dt))

    @property
    def switches(self) -> dict[str, bool]:
        """The mission switches (:data:`~experiments.scenarios.MISSION_SWITCHES`) as they act:
        each the config's value in a flyable mission, False in a polyline one (none acts there)."""
        return {k: bool(getattr(self.config, k)) and self.turn_radius is not None for k in MISSION_SWITCHES}

    @property
    def good_flight(self) -> float:
        """How far (m) a checked flight must stay from the known obstacles to be good:
        half the clearance for polylines; the standoff for a flyable mission (its flights
        keep the distance the clearance was derived for)."""
        if self.turn_radius is None:
            return 0.5 * self.clearance
        return float(self.config.standoff_m)

    @property
    def maneuver_radius(self) -> float:
        """The turn radius of the time to maneuver and of the remaining-plan model."""
        return self.params.min_turn_radius if self.turn_radius is None else self.turn_radius

    @property
    def maneuver_max_turn(self) -> float:
        """Largest heading change a new path may ask for at the maneuver point (time to
        maneuver): 60 deg for polylines (a sharper polyline corner is flown wider than the
        clearance); a flyable path turns on an arc of radius R, so the arc alone counts."""
        return math.radians(60.0) if self.turn_radius is None else math.pi / 2

    @property
    def maneuver_climb(self) -> float:
        """Climb angle (rad) of the time to maneuver: the UAV's limit, or the plans' slope limit when flyable."""
        if self.turn_radius is None or self.max_slope is None:
            return self.params.max_climb
        return min(self.params.max_climb, math.atan(self.max_slope))

    @classmethod
    def resolve(cls, config: MissionConfig, scenario: "Scenario") -> "MissionSettings":
        """The settings of ``config`` for ``scenario``."""
        gains = config.gains if config.gains is not None else Gains()
        params = config.params if config.params is not None else UAVParams(V=scenario.speed)
        if abs(float(params.V) - scenario.speed) > 1e-12:
            params = params.replace(V=scenario.speed)
        V = scenario.speed
        turn_radius, bound = None, 0.0
        if config.flyable:
            turn_radius = float(config.turn_radius_factor) * min_turn_radius(V)
            if config.turn_radius is not None:
                if float(config.turn_radius) < min_turn_radius(V):
                    raise ValueError(f"turn_radius: {config.turn_radius!r} m is below the minimum turn radius "
                                     f"{min_turn_radius(V):.2f} m at {V:g} m/s")
                turn_radius = float(config.turn_radius)
            bound = tracking_bound(gains, params, turn_radius)
        clearance = config.clearance
        if clearance is None and turn_radius is not None:
            clearance = flyable_clearance(gains, params, turn_radius, dt=config.dt, scenario_clearance=scenario.clearance,
                                          sensing_margin=config.sensing_margin_m, standoff=config.standoff_m)
        elif clearance is None:
            clearance = default_clearance(gains, params, scenario.clearance, config.max_clearance)
        max_turn = None if config.max_turn_deg is None else math.radians(float(config.max_turn_deg))
        max_slope = (
            None if config.slope_fraction is None
            else math.tan(min(params.max_climb, params.max_descent)) * float(config.slope_fraction)
        )
        if turn_radius is not None:
            flyable_slope = math.tan(math.radians(float(config.flyable_slope_deg)))
            max_slope = flyable_slope if max_slope is None else min(max_slope, flyable_slope)
        max_replan_s = float(config.max_replan_s) if config.max_replan_s is not None else scenario.sensor_range / V
        longest = max(float(np.linalg.norm(np.subtract(u.goal, u.start))) for u in scenario.uavs)
        time_limit = float(config.time_limit) if config.time_limit is not None else 3.0 * longest / V + 60.0
        return cls(config, gains, params, float(clearance), max_replan_s, time_limit, max_turn, max_slope,
                   turn_radius, bound)
