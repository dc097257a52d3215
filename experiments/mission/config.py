"""The mission's options (one frozen dataclass), what they resolve to for a scenario, and the planner factory."""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from typing import TYPE_CHECKING, Any, Mapping, Protocol, runtime_checkable

import numpy as np

from guidance import Gains, UAVParams, deviation_margin
from planners import Planner, available, make

if TYPE_CHECKING:
    from ..scenarios import Scenario

__all__ = [
    "MISSION_PLANNER",
    "INITIAL_BUDGET_S",
    "MissionConfig",
    "MissionSettings",
    "PlannerFactory",
    "RegistryPlanner",
    "default_clearance",
]

#: The mission's default planner: the paper's PSO parameters (Omega = 20, c1 = c2 =
#: 0.5, lambda = 0.5, omega = 0.95) on the default PSO's machinery with Deb's
#: feasibility rules (:meth:`planners.pso.PSOConfig.paper_params`).
MISSION_PLANNER = "pso-paper-params"
#: Default budget of an initial plan at the base, simulated seconds (the paper: 60 s;
#: under the evaluation clock at 5000 per second this is 50000 evaluations).
INITIAL_BUDGET_S = 10.0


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
        gives each replan ``T_m`` seconds of wall-clock time.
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
        (measured on the 50-seed study they lowered the clean missions, 43 -> 39 of 50
        with 90 deg and 0.9, 36 with 60 deg, since more replans find no path).
    departure_s : float, s
        At the base a UAV plans around the plans of the UAVs with a lower index in
        communication range and around the departures of the others (their first
        ``departure_s`` seconds straight toward their goals, not planned yet).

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

    def __post_init__(self) -> None:
        for name in ("dt", "initial_budget_s", "check_period"):
            _positive(name, getattr(self, name))
        r = self.evaluation_rate
        if r is not None and not (math.isfinite(r) and r > 0):
            raise ValueError(f"evaluation_rate: must be a finite number > 0, got {r!r}")
        if not (math.isfinite(self.departure_s) and self.departure_s >= 0):
            raise ValueError(f"departure_s: must be a finite number >= 0, got {self.departure_s!r}")
        if self.max_turn_deg is not None and not (0 < self.max_turn_deg <= 180):
            raise ValueError(f"max_turn_deg: must be in (0, 180], got {self.max_turn_deg!r}")
        if self.slope_fraction is not None and not (0 < self.slope_fraction <= 1):
            raise ValueError(f"slope_fraction: must be in (0, 1], got {self.slope_fraction!r}")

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
    """

    config: MissionConfig
    gains: Gains
    params: UAVParams
    clearance: float
    max_replan_s: float
    time_limit: float
    max_turn: float | None
    max_slope: float | None

    @classmethod
    def resolve(cls, config: MissionConfig, scenario: "Scenario") -> "MissionSettings":
        """The settings of ``config`` for ``scenario``."""
        gains = config.gains if config.gains is not None else Gains()
        params = config.params if config.params is not None else UAVParams(V=scenario.speed)
        if abs(float(params.V) - scenario.speed) > 1e-12:
            params = params.replace(V=scenario.speed)
        clearance = config.clearance
        if clearance is None:
            clearance = default_clearance(gains, params, scenario.clearance, config.max_clearance)
        V = scenario.speed
        max_turn = None if config.max_turn_deg is None else math.radians(float(config.max_turn_deg))
        max_slope = (
            None if config.slope_fraction is None
            else math.tan(min(params.max_climb, params.max_descent)) * float(config.slope_fraction)
        )
        max_replan_s = float(config.max_replan_s) if config.max_replan_s is not None else scenario.sensor_range / V
        longest = max(float(np.linalg.norm(np.subtract(u.goal, u.start))) for u in scenario.uavs)
        time_limit = float(config.time_limit) if config.time_limit is not None else 3.0 * longest / V + 60.0
        return cls(config, gains, params, float(clearance), max_replan_s, time_limit, max_turn, max_slope)
