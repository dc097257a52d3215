"""The multi-UAV mission simulation (paper Sections II.B, II.C and V).

``MissionSim`` is shaped like a Gymnasium environment without the dependency::

    sim = MissionSim(scenario, seed=0, evaluation_rate=5000)
    events = sim.reset(seed=0)          # the initial plans computed at the base
    while not sim.finished:
        events = sim.step()             # one guidance step of every UAV, in simulated time
    log = sim.log()                     # MissionLog(trajectories, events, summary)

and :func:`run_mission` is the pure wrapper.

What happens in simulated time
------------------------------
* Every UAV flies its waypoint path with the pursuit + LOS guidance law
  (:class:`guidance.PathFollower`, one RK4 step of ``dt`` per step).
* The static obstacles are known from the start. A pop-up exists from its
  appearance time and a moving obstacle from its start; a UAV learns one only when
  it comes within ``sensor_range`` (point-to-box distance) -- event ``detect``.
* Conflicts: the UAV's remaining path (its current position, the waypoints still to
  fly, the goal), flown at constant speed from now, is tested exactly
  (:mod:`planners.timed`) against every obstacle it knows that the plan did not
  already account for: the sensed pop-ups and moving obstacles, inflated by the
  clearance of the guidance analysis (:func:`guidance.deviation_margin`), and other
  UAVs (below). A contact is a ``conflict`` event with its time to collide ``T_c``
  and time to maneuver ``T_m``.
* Replanning (event ``replan``): the anytime planner gets ``T_m`` (wall seconds, or
  ``evaluation_rate * T_m`` evaluations under the evaluation clock), capped at
  ``max_replan_s``. The UAV keeps flying meanwhile, so the new path starts at the
  point ``P`` where it will be when the planning ends (predicted by flying a copy of
  its guidance follower on its current path for the budget; the simulation is
  deterministic, so the prediction is exact) and goes to its goal through ``n`` free waypoints,
  ``n`` = the free waypoints remaining on the current plan, clipped to
  ``[min_replan_waypoints, scenario.n_waypoints]`` (the paper: "the number of
  way-points that the new path may consist of depends on the remaining number of
  way-points to traverse"). The problem is time-aware (``t_start`` = now + ``T_m``):
  moving obstacles and other UAVs are avoided where they will be. The new path is
  handed to the follower (``set_path``) when the planning ends, at now + ``T_m``.
* Flight check. Every planned path is flown with a copy of the guidance follower
  before it is used. If the flight comes closer than half the clearance to a known
  obstacle, other attempts follow (the full number of waypoints, half and 1.5x the
  clearance; at the base 1.5x, 2x and half the clearance): the first attempt gets
  half of the budget and the others share the rest, so a plan never gets more than
  its budget. A path the guidance would still fly into an obstacle is used only if
  it touches later than the current one, and that contact is a conflict of its own
  ("the guidance's flight into an obstacle") until a replan removes it.
* At the base each UAV also keeps clear of the departures of the UAVs not planned
  yet (their first ``departure_s`` seconds straight toward their goals).
* ``T_m <= 0`` means the obstacle is too close to turn or climb away in time: the
  event ``unavoidable`` is logged (and counted in the summary, never hidden) and the
  UAV still does its best: it replans at once from where it is, with the tiny budget
  ``min_budget_s``, and takes the new path only if the guidance flies it better than
  the current one. One exception: when the obstacle is a known pop-up and the
  guidance's flight on the current path stays at least half the clearance from the
  known obstacles, only the margin is lost; that is a ``margin`` event (once per
  obstacle) and no replan.
* Other UAVs. Within ``comm_range`` UAVs share their plans (timed paths from their
  current positions); a predicted loss of separation is resolved by priority: the
  UAV with the higher index replans around the other's timed path, modelled as
  boxes of half-size ``separation`` moving along it (:func:`planners.timed.path_tube`).
  Outside communication range, a UAV that *senses* another (within ``sensor_range``)
  treats it as a moving obstacle with its current velocity, for ``horizon_s``
  seconds, computes ``T_c`` and ``T_m`` and replans (both UAVs do, as the paper says).
* The flown trajectory is checked every step, exactly, against every obstacle
  present during that step (the step's straight segment flown at constant velocity
  against static boxes, appeared pop-ups and moving boxes where they are, not
  inflated): a contact is a ``collision`` event and the UAV stops. UAV pairs closer
  than ``separation`` at a step end give a ``separation_loss`` event. ``arrival``
  when the follower reports the goal reached.

Time to collide and time to maneuver
------------------------------------
``T_c = s_c / V`` with ``s_c`` the path distance along the remaining planned path
to the first contact with the inflated obstacle (for a moving obstacle, the
contact of the timed model). At the contact point ``c`` with path direction ``d``
the avoidance maneuver needs an along-track distance ``x_m``:

* turning away: the lateral offset ``w`` to leave the box (the smaller of the box's
  extents on either side of ``c`` across ``d``, horizontally). At the minimum turn
  radius ``R`` the arc alone needs ``sqrt(w (2R - w))`` (= ``R sin(acos(1 - w/R))``)
  when ``w < R``, else ``R`` (a quarter turn). But the new path is a polyline the
  guidance flies at the minimum radius, and a polyline that turns by more than
  ``max_turn`` (60 deg) right at the maneuver point is flown with a deviation beyond
  the planning clearance (measured with the pursuit + LOS follower: 8 m at 60 deg,
  15 m at 90 deg, 22 m at 120 deg), so the offset must be gained at no more than
  ``max_turn``: ``x_turn = max(arc, w / tan(max_turn))``;
* climbing over: the height ``h`` from ``c`` to the top of the box at the maximum
  climb angle: ``x_climb = h / tan(max_climb)``;

``x_m = min(x_turn, x_climb)`` and ``T_m = T_c - x_m / V - settle_s``, where
``settle_s`` (default 0.5 s) is the guidance law's reaction time. With V = 12 m/s,
R = 14.7 m and sensing at 100 m this gives ``T_m`` of about 4-7 s (the paper reports
6.59-7.53 s without giving its formula; ours is more conservative for wide
obstacles, which the flown trajectories showed to be necessary).

Two clocks
----------
``evaluation_rate=None`` (default): a replan gets ``T_m`` seconds of real wall-clock
time (the paper's anytime setting); the simulation waits for the planner and
otherwise runs faster than real time. ``evaluation_rate=R``: a replan gets
``R * T_m`` path evaluations and the initial plans ``R * initial_budget_s``: the
mission is then reproducible bit for bit from its seed.
"""

from __future__ import annotations

import copy
import math
import time
from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np
import pandas as pd

from planners import Box, Budget, MovingBox, Problem, World, make
from planners.collision import segments_hit_boxes
from planners.timed import (
    TimedBox,
    boxes_at,
    first_contact_time,
    path_times,
    path_tube,
    position_at,
    timed_box_array,
    timed_contacts,
    timed_violations,
    world_timed_boxes,
)

from .scenarios import Scenario

__all__ = [
    "Event",
    "MissionLog",
    "MissionSim",
    "run_mission",
    "time_to_maneuver",
    "world_timed_boxes",
    "check_trajectories",
    "TRAJECTORY_COLUMNS",
    "EVENT_COLUMNS",
    "EVENT_KINDS",
    "MISSION_PLANNER",
    "INITIAL_BUDGET_S",
]

#: The mission's default planner: the paper's PSO parameters (Omega = 20, c1 = c2 =
#: 0.5, lambda = 0.5, omega = 0.95) on the default PSO's machinery with Deb's
#: feasibility rules (:meth:`planners.pso.PSOConfig.paper_params`).
MISSION_PLANNER = "pso-paper-params"
#: Default budget of an initial plan at the base, simulated seconds (the paper: 60 s;
#: under the evaluation clock at 5000 per second this is 50000 evaluations).
INITIAL_BUDGET_S = 10.0

#: Columns of ``trajectories.csv`` (contract).
TRAJECTORY_COLUMNS = ("t", "uav", "x", "y", "z", "psi", "theta", "phi", "eta")
#: Columns of ``events.csv`` (contract).
EVENT_COLUMNS = ("t", "uav", "kind", "detail", "t_collide", "t_maneuver", "budget_s", "planner_s", "cost")
#: Event kinds.
EVENT_KINDS = (
    "plan",
    "detect",
    "conflict",
    "replan",
    "replan_failed",
    "unavoidable",
    "margin",
    "path_update",
    "arrival",
    "collision",
    "separation_loss",
    "time_limit",
)


@dataclass(frozen=True)
class Event:
    """One mission event (a row of ``events.csv``).

    Attributes
    ----------
    t : float, s
        Simulated time.
    uav : int
        0-based UAV index (-1 for the whole mission).
    kind : str
        One of :data:`EVENT_KINDS`.
    detail : str
    t_collide, t_maneuver : float, s
        ``T_c`` and ``T_m`` (NaN when not applicable).
    budget_s : float, s
        Planning budget given in simulated seconds (``T_m``, or the initial budget).
    planner_s : float, s
        Wall-clock seconds the planner took.
    cost : float
        Eq. 1 cost of the new path (``inf`` if infeasible, NaN when not applicable).
    """

    t: float
    uav: int
    kind: str
    detail: str = ""
    t_collide: float = math.nan
    t_maneuver: float = math.nan
    budget_s: float = math.nan
    planner_s: float = math.nan
    cost: float = math.nan

    def as_row(self) -> dict[str, Any]:
        """The event as a dict keyed by :data:`EVENT_COLUMNS`."""
        return {c: getattr(self, c) for c in EVENT_COLUMNS}


@dataclass(frozen=True, eq=False)
class MissionLog:
    """What a mission produced.

    Attributes
    ----------
    trajectories : pandas.DataFrame
        Columns :data:`TRAJECTORY_COLUMNS` (SI units, radians), one row per UAV per step.
    events : pandas.DataFrame
        Columns :data:`EVENT_COLUMNS`.
    summary : dict
        Mission status (``completed`` / ``collided`` / ``time_limit``), the clock, and
        per UAV: reached goal, arrival time, path length, replans (with their
        budgets), unavoidable situations, minimum clearance and separation.
    plans : list of dict
        Every path planned: ``{"uav", "t", "kind", "path" (K, 3)}`` (for figures).
    scenario : Scenario
        The scenario flown.
    """

    trajectories: pd.DataFrame
    events: pd.DataFrame
    summary: dict
    plans: list
    scenario: Scenario


def _guidance() -> Any:
    """The guidance names this module uses: ``Gains``, ``UAVParams``, ``PathFollower``,
    ``deviation_margin`` (from the package, or its modules while it is being assembled)."""
    import types

    import guidance

    ns = types.SimpleNamespace()
    for name, module in (("Gains", "law"), ("UAVParams", "model"), ("PathFollower", "follow"), ("deviation_margin", None)):
        obj = getattr(guidance, name, None)
        if obj is None and module is not None:
            import importlib

            obj = getattr(importlib.import_module(f"guidance.{module}"), name)
        if obj is None:
            for mod in ("analysis", "tuning", "follow", "law"):
                try:
                    import importlib

                    obj = getattr(importlib.import_module(f"guidance.{mod}"), name, None)
                except ImportError:
                    obj = None
                if obj is not None:
                    break
        setattr(ns, name, obj)
    return ns


def _point_box_distance(p: np.ndarray, boxes: np.ndarray) -> np.ndarray:
    """Euclidean distance (M,) from point ``p`` (3,) to closed boxes (M, 6); 0 inside."""
    if boxes.shape[0] == 0:
        return np.zeros(0)
    d = np.maximum(0.0, np.maximum(boxes[:, :3] - p, p - boxes[:, 3:]))
    return np.sqrt((d * d).sum(axis=1))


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
        ``T_c - min(x_turn, x_climb) / V - settle_s`` (see the module notes); may be <= 0.
    how : str
        ``"turn"`` or ``"climb"``: the cheaper avoidance.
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


def _truncate(path: np.ndarray, dist: float) -> tuple[np.ndarray, np.ndarray]:
    """Split a polyline at arc length ``dist``: (head up to and including the split point, tail from it)."""
    p = np.asarray(path, dtype=float)
    seg = np.linalg.norm(np.diff(p, axis=0), axis=1)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    if dist >= cum[-1]:
        return p.copy(), p[-1:].copy()
    if dist <= 0:
        return p[:1].copy(), p.copy()
    k = int(np.searchsorted(cum, dist, side="right")) - 1
    f = (dist - cum[k]) / seg[k] if seg[k] > 0 else 0.0
    x = p[k] + f * (p[k + 1] - p[k])
    head = np.vstack([p[: k + 1], x[None]])
    tail = np.vstack([x[None], p[k + 1 :]])
    return head, tail


def _drop_containing(items: list, point: np.ndarray, t: float, margin: float, speed: float) -> tuple[list, int]:
    """Moving/timed boxes that do not already contain ``point`` at time ``t`` (grown by
    ``margin``), and how many did: no path can avoid those, so planning ignores them."""
    keep, dropped = [], 0
    seg = np.vstack([point, point])[None]
    for it in items:
        rows = timed_box_array([it], margin)
        if rows.shape[0] and timed_violations(seg, rows, speed=speed, t_start=t)[0] > 0:
            dropped += 1
        else:
            keep.append(it)
    return keep, dropped


@dataclass(frozen=True)
class _Flight:
    """A path flown by the guidance against the known obstacles: the smallest distance
    (m; 0 when it touches one, -1 for no path) and, when it touches, the flight time
    to the first contact with the contact point, flight direction and box."""

    margin: float
    t_contact: float = math.inf
    point: np.ndarray | None = None
    direction: np.ndarray | None = None
    box: np.ndarray | None = None


def _better_flight(a: _Flight, b: _Flight) -> bool:
    """Whether flight ``a`` is better than ``b``: a larger distance, or, when both
    touch, a later contact."""
    if a.margin > 0.0 or b.margin > 0.0:
        return a.margin > b.margin
    return a.t_contact > b.t_contact


def _better_candidate(a: tuple, b: tuple, good: float) -> bool:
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
    return _better_flight(fa, fb)


def _contact(flight: _Flight, t0: float) -> tuple[float, np.ndarray, np.ndarray, np.ndarray] | None:
    """The contact of a flight that starts at ``t0`` as (time, point, direction, box)."""
    if flight.margin != 0.0 or flight.point is None:
        return None
    return (t0 + flight.t_contact, flight.point, flight.direction, flight.box)


def _dedupe(path: np.ndarray, tol: float = 1e-9) -> np.ndarray:
    keep = [0]
    for i in range(1, len(path)):
        if np.linalg.norm(path[i] - path[keep[-1]]) > tol:
            keep.append(i)
    out = path[keep]
    if len(out) < 2:
        out = np.vstack([path[0], path[-1]])
    return out


class _UAV:
    """Mutable per-UAV state of a running mission (lives on the MissionSim instance)."""

    def __init__(self, idx: int, start: np.ndarray, goal: np.ndarray) -> None:
        self.idx = idx
        self.start = start
        self.goal = goal
        self.follower: Any = None
        self.path = np.vstack([start, goal])  # waypoints handed to the follower
        self.status = "flying"
        self.known_popups: set[int] = set()
        self.known_moving: set[int] = set()
        # (t_apply, new path from the maneuver point, predicted times, predicted positions), in order
        self.pending: list[tuple[float, np.ndarray, np.ndarray, np.ndarray]] = []
        self.replans: list[dict] = []
        self.unavoidable = 0
        self.conflicts = 0
        self.arrival_t = math.nan
        self.length = 0.0
        self.min_clearance = math.inf
        self.min_separation = math.inf
        self.n_plans = 0
        self.last_state = np.zeros(5)
        # where the guidance, flying the last adopted path, would touch a known obstacle
        # (absolute time, point, direction, box), or None: a conflict until replanned
        self.flight_contact: tuple[float, np.ndarray, np.ndarray, np.ndarray] | None = None
        # the obstacle whose clearance margin the UAV is in without a predicted contact
        self.margin_note: str | None = None
        self.velocity = np.zeros(3)

    @property
    def pos(self) -> np.ndarray:
        return np.asarray(self.follower.state, dtype=float)[:3]


class MissionSim:
    """The multi-UAV mission simulation (see the module notes).

    Parameters
    ----------
    scenario : Scenario
    planner_name : str
        Registry name of the anytime planner (``planners.make``).
    seed : int
        Root seed of every planner run (one independent stream per plan).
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
        Obstacle inflation for planning and conflict checks; default the largest of
        the scenario's, :func:`guidance.deviation_margin` and the minimum turn radius
        (a replanned path starts with a turn from the current heading), capped at
        ``max_clearance``.
    max_clearance : float, metres
        Cap of the default clearance.
    max_replan_s : float, s, optional
        Cap of a replan's budget (default ``sensor_range / V``, the paper's "less than
        100/12 s"): a far conflict (another UAV's shared plan, say) is then resolved
        soon rather than after a long planning time.
    check_fraction : float
        Conflicts are detected against obstacles and UAV tubes grown by
        ``check_fraction * clearance`` while replans avoid them grown by the full
        clearance: this hysteresis keeps a fresh path that passes close to an
        obstacle from triggering a new conflict at the next check.
    uav_horizon_s : float, s
        A predicted loss of separation with another UAV further ahead than this is
        not acted on yet (both plans will change before; it is checked again every
        ``check_period``).
    max_turn_deg, slope_fraction : float, optional
        Flight limits given to the planner (:mod:`planners.limits`); off by default.
    departure_s : float, s
        At the base a UAV plans around the plans of the UAVs with a lower index in
        communication range and around the departures of the others (their first
        ``departure_s`` seconds straight toward their goals, not planned yet): a path
        cutting across another UAV's start would leave it no way out.

    Raises
    ------
    ValueError
        On an unknown planner or a non-positive ``dt``, budget or rate.
    """

    def __init__(
        self,
        scenario: Scenario,
        planner_name: str = MISSION_PLANNER,
        *,
        seed: int = 0,
        evaluation_rate: float | None = None,
        initial_budget_s: float = INITIAL_BUDGET_S,
        gains: Any = None,
        params: Any = None,
        dt: float = 0.1,
        time_limit: float | None = None,
        check_period: float = 0.5,
        settle_s: float = 0.5,
        min_replan_waypoints: int = 2,
        min_budget_s: float = 0.05,
        horizon_s: float = 20.0,
        clearance: float | None = None,
        max_clearance: float = 15.0,
        max_replan_s: float | None = None,
        check_fraction: float = 0.5,
        uav_horizon_s: float = 20.0,
        max_turn_deg: float | None = None,
        slope_fraction: float | None = None,
        departure_s: float = 5.0,
    ) -> None:
        from planners import available

        if planner_name not in available():
            raise ValueError(f"unknown planner {planner_name!r} (available: {', '.join(available())})")
        for name, v in (("dt", dt), ("initial_budget_s", initial_budget_s), ("check_period", check_period)):
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ValueError(f"{name}: must be a finite number > 0, got {v!r}")
        if evaluation_rate is not None and not (math.isfinite(evaluation_rate) and evaluation_rate > 0):
            raise ValueError(f"evaluation_rate: must be a finite number > 0, got {evaluation_rate!r}")
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
            raise ValueError(f"seed: expected an integer >= 0, got {seed!r}")
        guidance = _guidance()

        self.scenario = scenario
        self.planner_name = planner_name
        self.seed = int(seed)
        self.evaluation_rate = None if evaluation_rate is None else float(evaluation_rate)
        self.initial_budget_s = float(initial_budget_s)
        self.gains = gains if gains is not None else guidance.Gains()
        self.params = params if params is not None else guidance.UAVParams(V=scenario.speed)
        if abs(float(self.params.V) - scenario.speed) > 1e-12:
            self.params = self.params.replace(V=scenario.speed)
        self.dt = float(dt)
        self.check_period = float(check_period)
        self.settle_s = float(settle_s)
        self.min_replan_waypoints = int(min_replan_waypoints)
        self.min_budget_s = float(min_budget_s)
        self.horizon_s = float(horizon_s)
        if clearance is None:
            # the guidance analysis' worst deviation on the standard corners, but at least
            # one minimum turn radius: a replanned path starts with a turn from the UAV's
            # current heading (up to 180 deg), which deviates by up to about that much
            margin = float(self.params.min_turn_radius)
            if guidance.deviation_margin is not None:
                margin = max(margin, float(guidance.deviation_margin(self.gains, self.params)))
            clearance = min(max(scenario.clearance, margin), max_clearance)
        self.clearance = float(clearance)
        V = scenario.speed
        self.check_fraction = float(check_fraction)
        self.uav_horizon_s = float(uav_horizon_s)
        if not (math.isfinite(departure_s) and departure_s >= 0):
            raise ValueError(f"departure_s: must be a finite number >= 0, got {departure_s!r}")
        self.departure_s = float(departure_s)
        # optional flight limits given to the planner (planners.limits): the turn at a
        # waypoint and a fraction of the climb/descent limit as the largest slope. Off by
        # default: measured on the 50-seed study they lowered the clean missions (43 -> 39
        # of 50 with 90 deg and 0.9, 36 with 60 deg), since more replans find no path
        if max_turn_deg is not None and not (0 < max_turn_deg <= 180):
            raise ValueError(f"max_turn_deg: must be in (0, 180], got {max_turn_deg!r}")
        if slope_fraction is not None and not (0 < slope_fraction <= 1):
            raise ValueError(f"slope_fraction: must be in (0, 1], got {slope_fraction!r}")
        self.max_turn = None if max_turn_deg is None else math.radians(float(max_turn_deg))
        self.max_slope = (
            None if slope_fraction is None
            else math.tan(min(self.params.max_climb, self.params.max_descent)) * float(slope_fraction)
        )
        self.max_replan_s = float(max_replan_s) if max_replan_s is not None else scenario.sensor_range / V
        longest = max(float(np.linalg.norm(np.subtract(u.goal, u.start))) for u in scenario.uavs)
        self.time_limit = float(time_limit) if time_limit is not None else 3.0 * longest / V + 60.0
        self._true_tb = world_timed_boxes(scenario.world)
        self._popup_boxes = np.array([b.as_array() for _, b in scenario.world.popups]).reshape(-1, 6)
        self._popup_t = np.array([t for t, _ in scenario.world.popups])
        self.reset(seed=self.seed)

    # -- lifecycle ------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None) -> list[Event]:
        """Start the mission again: UAVs at their starts, initial plans computed at the base.

        Parameters
        ----------
        seed : int, optional
            New root seed (default: keep the current one).

        Returns
        -------
        list of Event
            The ``plan`` events of the initial plans.
        """
        if seed is not None:
            self.seed = int(seed)
        self.t = 0.0
        self._events: list[Event] = []
        self._rows: list[tuple] = []
        self._plans: list[dict] = []
        self._next_check = 0.0
        self._sep_active: set[tuple[int, int]] = set()
        self._n_steps = 0
        self._planner_wall = 0.0
        self._sim_wall = 0.0
        self.status = "running"
        self.uavs = [_UAV(i, np.array(u.start, float), np.array(u.goal, float)) for i, u in enumerate(self.scenario.uavs)]
        new: list[Event] = []
        for u in self.uavs:
            new += self._initial_plan(u)
        for u in self.uavs:
            self._record(u, np.array([0.0, 1.0]))
        self._events += new
        return new

    @property
    def finished(self) -> bool:
        """Whether every UAV has arrived or collided, or the time limit is reached."""
        return self.status != "running"

    # -- planning -------------------------------------------------------------------------
    def _rng_seed(self, u: _UAV) -> int:
        ss = np.random.SeedSequence([self.seed, u.idx, u.n_plans])
        u.n_plans += 1
        return int(ss.generate_state(1)[0])

    def _budget(self, seconds: float) -> Budget:
        if self.evaluation_rate is None:
            return Budget(seconds=max(seconds, 1e-3))
        return Budget(evaluations=max(1, int(round(self.evaluation_rate * seconds))))

    def _known_world(self, u: _UAV) -> World:
        w = self.scenario.world
        return World(w.bounds, w.obstacles + tuple(w.popups[k][1] for k in sorted(u.known_popups)))

    def _shared_plan(self, u: _UAV) -> np.ndarray:
        """The timed plan ``u`` shares from now: its position, then its (pending) path."""
        rem = self._remaining(u)
        if not u.pending:
            return rem
        # the predicted flight until the last new path takes effect, then that path
        _, new, ts, pts = u.pending[-1]
        ahead = pts[ts > self.t + 1e-9]
        return _dedupe(np.vstack([u.pos[None], ahead[::5], ahead[-1:], new[1:]]))

    def _remaining(self, u: _UAV) -> np.ndarray:
        """The part of the follower's current path still to fly, from the current position.

        The UAV rejoins its current segment (waypoint ``index - 1`` to ``index``) a
        turn radius ahead of its projection on it, then follows the waypoints; this
        models how the guidance converges to the segment after a waypoint switch (a
        straight line from the position to the next waypoint would cut the corner the
        UAV does not cut)."""
        idx = int(getattr(u.follower, "index", 1))
        idx = min(max(idx, 1), len(u.path) - 1)
        pos = u.pos
        a, b = u.path[idx - 1], u.path[idx]
        d = b - a
        length = float(np.linalg.norm(d))
        pts = [pos[None]]
        if length > 0:
            along = float(np.dot(pos - a, d)) / length
            s_join = min(max(along + float(self.params.min_turn_radius), 0.0), length)
            if s_join < length:
                pts.append((a + d * (s_join / length))[None])
        pts.append(u.path[idx:])
        return _dedupe(np.vstack(pts))

    def _others_moving(self, u: _UAV, t: float, *, initial: bool = False) -> tuple[list, list[str]]:
        """Timed boxes of the other UAVs that ``u`` must respect, with their labels."""
        items: list[TimedBox] = []
        labels: list[str] = []
        sc = self.scenario
        for o in self.uavs:
            if o is u or o.status != "flying":
                continue
            if initial:
                if np.linalg.norm(o.start - u.start) > sc.comm_range:
                    continue
                if o.idx < u.idx and o.n_plans > 0:
                    tubes = path_tube(o.path, sc.speed, 0.0, sc.separation)
                    items += tubes
                    labels += [f"UAV {o.idx} plan"] * len(tubes)
                elif o.idx > u.idx and self.departure_s > 0:
                    # not planned yet: keep clear of its departure (straight toward its
                    # goal for departure_s), which it could not get out of otherwise
                    d = o.goal - o.start
                    v = d / max(float(np.linalg.norm(d)), 1e-9) * sc.speed
                    h = sc.separation
                    c = o.start
                    items.append(TimedBox(Box(c[0] - h, c[1] - h, c[2] - h, c[0] + h, c[1] + h, c[2] + h),
                                          tuple(v), 0.0, 0.0, self.departure_s))
                    labels.append(f"UAV {o.idx} departure")
                continue
            dist = float(np.linalg.norm(o.pos - u.pos))
            if dist <= sc.comm_range:
                if o.idx < u.idx:
                    tubes = path_tube(self._shared_plan(o), sc.speed, t, sc.separation)
                    items += tubes
                    labels += [f"UAV {o.idx} plan (shared)"] * len(tubes)
            elif dist <= sc.sensor_range:
                h = sc.separation
                c = o.pos
                items.append(TimedBox(Box(c[0] - h, c[1] - h, c[2] - h, c[0] + h, c[1] + h, c[2] + h), tuple(o.velocity), t, t, t + self.horizon_s))
                labels.append(f"UAV {o.idx} sensed")
        return items, labels

    def _known_moving(self, u: _UAV) -> tuple[list, list[str]]:
        items, labels = [], []
        for k in sorted(u.known_moving):
            items.append(self.scenario.world.moving[k])
            labels.append(f"moving {k}")
        return items, labels

    def _flight(self, u: _UAV, f: Any) -> "_Flight":
        """Fly the follower ``f`` (a copy, consumed) to the end of its path against the
        obstacles ``u`` knows (static and sensed pop-ups, not inflated).

        A planned path is feasible with the clearance, but the guidance law flies a
        sharp corner (or the turn from the current heading into a new path) wider than
        the clearance; this check catches it before the path is used."""
        boxes = self._known_world(u).box_array
        if boxes.shape[0] == 0:
            return _Flight(math.inf)
        w = np.asarray(f.waypoints, dtype=float)
        length = float(np.linalg.norm(np.diff(w, axis=0), axis=1).sum())
        n_max = int(1.5 * length / (self.scenario.speed * self.dt)) + 200
        pts = [np.asarray(f.state, dtype=float)[:3].copy()]
        for _ in range(n_max):
            if f.done:
                break
            f.step(self.dt)
            pts.append(np.asarray(f.state, dtype=float)[:3].copy())
        p = np.array(pts)
        if len(p) >= 2:
            hit = segments_hit_boxes(p[:-1], p[1:], boxes)
            seg_hit = hit.any(axis=1)
            if seg_hit.any():
                k = int(np.argmax(seg_hit))
                j = int(np.argmax(hit[k]))
                return _Flight(0.0, float(k + 1) * self.dt, p[k].copy(), p[k + 1] - p[k], boxes[j].copy())
        d = np.maximum(0.0, np.maximum(boxes[None, :, :3] - p[:, None, :], p[:, None, :] - boxes[None, :, 3:]))
        return _Flight(float(np.sqrt((d * d).sum(axis=2)).min()))

    def _solve_checked(
        self, u: _UAV, follower_for: Any, make_problem: Any, budget_s: float, *, initial: np.ndarray | None,
        attempts: Sequence[tuple[float, int]],
    ) -> tuple[Any, Any, float, str, "_Flight"]:
        """Plan within ``budget_s``, checking each path by flying it with the guidance
        (:meth:`_flight`).

        ``make_problem(factor, n)`` poses the problem with ``factor`` times the planning
        clearance and ``n`` free waypoints; ``attempts`` lists (factor, n); the first is the plan
        itself. When there are more, the first gets half of the budget and, if its path
        is infeasible or would be flown closer than half the clearance to an obstacle,
        the others share the rest in order (a wider clearance keeps the flown corners
        off the obstacles, a narrower one or more waypoints open narrow or winding
        passages), stopping at the first good path. All attempts together never
        exceed the budget. The best is kept: a good flight first, then one that does
        not touch (the larger distance), then the latest contact; the lower cost
        among equals.

        Returns (result, problem, planner wall seconds, detail text, flight of the
        chosen path; ``_Flight(-1)`` when no attempt found a feasible path)."""
        good = 0.5 * self.clearance
        shares = [1.0] if len(attempts) == 1 else [0.5] + [0.5 / (len(attempts) - 1)] * (len(attempts) - 1)
        best: tuple | None = None
        wall = 0.0
        tried: list[str] = []
        for k, ((factor, n), share) in enumerate(zip(attempts, shares)):
            try:
                problem = make_problem(factor, n)
            except ValueError:
                continue
            w0 = time.perf_counter()
            res = make(self.planner_name, seed=self._rng_seed(u)).solve(problem, self._budget(share * budget_s), initial=initial)
            wall += time.perf_counter() - w0
            flight = self._flight(u, follower_for(np.array(res.path, dtype=float))) if res.feasible else _Flight(-1.0)
            cand = (flight, res, problem)
            if best is None or _better_candidate(cand, best, good):
                best = cand
            if k > 0:
                tried.append(f"{factor:g}x clearance with {n} free waypoints: "
                             + (f"{flight.margin:.1f} m" if res.feasible else "no feasible path"))
            if best[0].margin >= good:
                break
        if best is None:  # no attempt could be posed: the caller checked the first one
            raise RuntimeError("no plan attempt could be set up")
        flight, res, problem = best
        note = ""
        if tried:
            note = "; first attempt not good enough, tried " + "; ".join(tried)
            if res.feasible:
                note += f"; kept clearance {problem.clearance:.1f} m with {problem.n_waypoints} free waypoints"
        if res.feasible and flight.margin < good:
            note += (f"; flight check: the guidance would pass {flight.margin:.1f} m from an obstacle" if flight.margin > 0
                     else f"; flight check: the guidance would touch an obstacle {flight.t_contact:.1f} s into the path")
        return res, problem, wall, note, flight

    def _initial_plan(self, u: _UAV) -> list[Event]:
        sc = self.scenario
        others, _ = self._others_moving(u, 0.0, initial=True)
        guidance = _guidance()

        def make_problem(factor: float, n: int) -> Problem:
            return Problem(
                self._known_world(u), u.start, u.goal, n_waypoints=n, cost=sc.cost, clearance=factor * self.clearance,
                moving=tuple(others), t_start=0.0, speed=sc.speed, max_turn=self.max_turn, max_slope=self.max_slope,
            )

        def follower_for(path: np.ndarray) -> Any:
            # at the base the UAV is lined up with the first segment of its path
            d = path[1] - path[0]
            theta = math.atan2(d[2], math.hypot(d[0], d[1]))
            theta = min(max(theta, -self.params.max_descent), self.params.max_climb)
            state = np.array([*path[0], math.atan2(d[1], d[0]), theta])
            return guidance.PathFollower(path, gains=self.gains, params=self.params, state=state)

        N = sc.n_waypoints
        res, _, wall, note, flight = self._solve_checked(
            u, follower_for, make_problem, self.initial_budget_s, initial=None,
            attempts=((1.0, N), (1.5, N), (2.0, N), (self.check_fraction, N)),
        )
        self._planner_wall += wall
        u.flight_contact = _contact(flight, 0.0)
        u.path = np.array(res.path, dtype=float)
        u.follower = follower_for(u.path)
        u.last_state = np.asarray(u.follower.state, dtype=float).copy()
        self._plans.append({"uav": u.idx, "t": 0.0, "kind": "plan", "path": u.path.copy()})
        detail = (f"initial plan at the base ({res.status.value}, {res.evaluations} evaluations, "
                  f"{len(others)} timed boxes of other UAVs){note}")
        return [Event(0.0, u.idx, "plan", detail, budget_s=self.initial_budget_s, planner_s=wall, cost=res.cost)]

    def _conflict(self, u: _UAV, t: float) -> tuple[float, np.ndarray, np.ndarray, np.ndarray, str] | None:
        """First predicted contact of ``u``'s remaining plan: (t_contact, point, direction, box, label)."""
        sc = self.scenario
        items: list = []
        labels: list[str] = []
        for k in sorted(u.known_popups):
            items.append(TimedBox(sc.world.popups[k][1]))
            labels.append(f"pop-up {k}")
        mv, ml = self._known_moving(u)
        items += mv
        labels += ml
        oth, ol = self._others_moving(u, t)
        # a UAV already inside another UAV's (check-margin) tube cannot plan out of it:
        # that is a loss of separation, reported by the separation check, not a conflict
        oth_keep, _ = _drop_containing(oth, u.pos, t, self.check_fraction * self.clearance, sc.speed)
        keep_ids = {id(o) for o in oth_keep}
        for o, lab in zip(oth, ol):
            if id(o) in keep_ids:
                items.append(o)
                labels.append(lab)
        if not items:
            return None
        rows = []
        full = []
        row_label = []
        for it, lab in zip(items, labels):
            r = timed_box_array([it], self.check_fraction * self.clearance)
            rows.append(r)
            full.append(timed_box_array([it], self.clearance))
            row_label += [lab] * r.shape[0]
        tb = np.vstack(rows)
        tb_full = np.vstack(full)
        plan = self._shared_plan(u)
        ts = path_times(plan, sc.speed, t)
        hits = timed_contacts(plan[:-1], plan[1:], ts[:-1], ts[1:], tb)
        if not hits.any():
            return None
        # T_c and T_m are measured to the box grown by the full planning clearance (the
        # replan must start outside it), which the path meets no later than the check box
        hits_full = timed_contacts(plan[:-1], plan[1:], ts[:-1], ts[1:], tb_full)
        best = None
        for s, j in zip(*np.nonzero(hits_full & hits.any(axis=0)[None, :])):
            tc = first_contact_time(plan[s : s + 2], tb_full[j : j + 1], speed=sc.speed, t_start=float(ts[s]))
            if best is None or tc < best[0]:
                best = (tc, s, j)
        tc, s, j = best
        point = position_at(plan, ts, tc)
        direction = plan[s + 1] - plan[s]
        boxes, _ = boxes_at(tb_full[j : j + 1], tc)
        return tc, point, direction, boxes[0], row_label[j]

    def _predict(self, u: _UAV, budget_s: float) -> tuple[float, np.ndarray, np.ndarray, np.ndarray, Any] | None:
        """Where ``u`` will be when a planning of ``budget_s`` ends: it keeps flying its
        current path (and the pending ones as they take effect), simulated with a copy
        of its follower. Returns (time, remaining path from there, predicted times,
        predicted positions, the follower copy) or None if it arrives first."""
        n_steps = max(1, int(math.ceil(budget_s / self.dt - 1e-9)))
        f = copy.deepcopy(u.follower)
        pend = list(u.pending)
        t = self.t
        ts = [t]
        pts = [np.asarray(f.state, dtype=float)[:3].copy()]
        for _ in range(n_steps):
            if f.done:
                return None
            f.step(self.dt)
            t += self.dt
            ts.append(t)
            pts.append(np.asarray(f.state, dtype=float)[:3].copy())
            while pend and pend[0][0] <= t + 1e-9:
                f.set_path(pend.pop(0)[1])
        if f.done:
            return None
        w = np.asarray(f.waypoints, dtype=float)
        idx = min(max(int(f.index), 1), len(w) - 1)
        pos = np.asarray(f.state, dtype=float)[:3]
        return self.t + n_steps * self.dt, _dedupe(np.vstack([pos[None], w[idx:]])), np.array(ts), np.array(pts), f

    def _replan(self, u: _UAV, t: float, t_collide: float, t_maneuver: float, cause: str) -> list[Event]:
        sc = self.scenario
        events: list[Event] = []
        unavoidable = t_maneuver <= 0.0
        if unavoidable:
            u.unavoidable += 1
            events.append(
                Event(t, u.idx, "unavoidable", f"{cause}: T_m = {t_maneuver:.2f} s <= 0, too close to turn or climb away; best-effort replan",
                      t_collide=t_collide, t_maneuver=t_maneuver)
            )
        budget_s = self.min_budget_s if unavoidable else min(t_maneuver, self.max_replan_s)
        predicted = self._predict(u, budget_s)
        if predicted is None:
            events.append(Event(t, u.idx, "replan_failed", f"{cause}: the UAV reaches its goal before a new path could be used",
                                t_collide=t_collide, t_maneuver=t_maneuver, budget_s=budget_s))
            return events
        t_apply, tail, pred_t, pred_p, f_pred = predicted
        start = tail[0]
        n_free = len(tail) - 2
        n = int(min(max(n_free, self.min_replan_waypoints), sc.n_waypoints))
        mv, _ = self._known_moving(u)
        oth, _ = self._others_moving(u, t)
        moving, dropped = _drop_containing(mv + oth, start, t_apply, self.clearance, sc.speed)
        problem = None
        for clr in (self.clearance, self.check_fraction * self.clearance, 0.0):
            try:
                problem = Problem(
                    self._known_world(u), start, u.goal, n_waypoints=n, cost=sc.cost, clearance=clr,
                    moving=tuple(moving), t_start=t_apply, speed=sc.speed, max_turn=self.max_turn, max_slope=self.max_slope,
                )
                break
            except ValueError:
                continue
        if problem is None:
            events.append(Event(t, u.idx, "replan_failed", f"{cause}: the maneuver point {np.round(start, 1).tolist()} is inside an obstacle",
                                t_collide=t_collide, t_maneuver=t_maneuver, budget_s=budget_s))
            u.replans.append({"t": t, "budget_s": budget_s, "feasible": False, "cause": cause})
            return events
        clr0 = problem.clearance
        world_known = self._known_world(u)

        def make_problem(c: float, n_free: int) -> Problem:
            return Problem(world_known, start, u.goal, n_waypoints=n_free, cost=sc.cost,
                           clearance=clr0 * c, moving=tuple(moving), t_start=t_apply, speed=sc.speed,
                           max_turn=self.max_turn, max_slope=self.max_slope)

        def follower_for(path: np.ndarray) -> Any:
            f = copy.deepcopy(f_pred)
            f.set_path(path)
            return f

        N = sc.n_waypoints
        if unavoidable or clr0 <= 0:
            attempts: tuple[tuple[float, int], ...] = ((1.0, n),)
        else:
            # the plan, then: the full number of waypoints (too few may be left to get
            # around), a narrower clearance (a narrow passage), a wider one (corners the
            # guidance flies wide), never over the budget
            attempts = ((1.0, n),) + (((1.0, N),) if n < N else ()) + ((self.check_fraction, n), (1.5, n))
        res, problem, wall, note, flight = self._solve_checked(
            u, follower_for, make_problem, budget_s, initial=tail if len(tail) >= 2 else None, attempts=attempts,
        )
        n = problem.n_waypoints
        self._planner_wall += wall
        new = np.array(res.path, dtype=float)
        adopt = bool(res.feasible) or unavoidable
        if adopt and (flight.margin <= 0.0 or unavoidable):
            # the guidance would fly the new path into a known obstacle (or it is a
            # best-effort path): keep whichever of the new and the current path flies
            # better, touching later if both touch (the contact stays a conflict)
            current = self._flight(u, copy.deepcopy(f_pred))
            if not _better_flight(flight, current):
                adopt = False
                note += ("; " + ("no contact" if current.margin > 0 else f"contact {current.t_contact:.1f} s")
                         + " flying the current path: the current path is kept")
        if adopt:
            u.flight_contact = _contact(flight, t_apply)
        u.replans.append({"t": t, "budget_s": budget_s, "feasible": bool(res.feasible), "cause": cause,
                          "t_collide": t_collide, "t_maneuver": t_maneuver, "planner_s": wall, "cost": res.cost})
        kind = "replan" if res.feasible and adopt else "replan_failed"
        detail = (f"{cause}; new path from {np.round(start, 1).tolist()} with {n} free waypoints, "
                  f"{res.status.value}, {res.evaluations} evaluations")
        if dropped:
            detail += f"; {dropped} moving boxes already containing the maneuver point ignored"
        if clr0 < self.clearance:
            detail += f"; the maneuver point is within the clearance of an obstacle, planned with {clr0:.1f} m"
        detail += note
        events.append(Event(t, u.idx, kind, detail, t_collide=t_collide, t_maneuver=t_maneuver, budget_s=budget_s,
                            planner_s=wall, cost=res.cost))
        if adopt:
            # a later pending path was planned from a state this one changes: superseded
            u.pending = [pd_ for pd_ in u.pending if pd_[0] < t_apply - 1e-9]
            u.pending.append((t_apply, new, pred_t, pred_p))
            self._plans.append({"uav": u.idx, "t": t, "kind": kind, "path": new.copy(), "start": start.copy()})
        return events

    # -- the step ---------------------------------------------------------------------------
    def _record(self, u: _UAV, inp: np.ndarray) -> None:
        s = np.asarray(u.follower.state, dtype=float)
        self._rows.append((self.t, u.idx, s[0], s[1], s[2], s[3], s[4], float(inp[0]), float(inp[1])))

    def step(self, dt: float | None = None) -> list[Event]:
        """Advance the mission by one step of ``dt`` simulated seconds (default: the sim's ``dt``).

        Returns
        -------
        list of Event
            The events of this step.

        Raises
        ------
        ValueError
            If ``dt`` is not a positive finite number.
        """
        if self.finished:
            return []
        dt = self.dt if dt is None else float(dt)
        if not (math.isfinite(dt) and dt > 0):
            raise ValueError(f"step: dt must be a finite number > 0, got {dt!r}")
        w0 = time.perf_counter()
        pw0 = self._planner_wall
        sc = self.scenario
        t0, t1 = self.t, self.t + dt
        ev: list[Event] = []
        flying = [u for u in self.uavs if u.status == "flying"]
        p0 = np.array([u.pos for u in flying]).reshape(-1, 3)
        inputs = []
        for u in flying:
            _, inp = u.follower.step(dt)
            inputs.append(np.asarray(inp, dtype=float))
        self.t = t1
        self._n_steps += 1
        p1 = np.array([u.pos for u in flying]).reshape(-1, 3)
        # exact check of every step against the true world
        if flying:
            hits = timed_contacts(p0, p1, np.full(len(flying), t0), np.full(len(flying), t1), self._true_tb)
            boxes_now, present = boxes_at(self._true_tb, t1)
        for k, u in enumerate(flying):
            self._record(u, inputs[k])
            seg = p1[k] - p0[k]
            u.length += float(np.linalg.norm(seg))
            u.velocity = seg / dt
            if present.any():
                u.min_clearance = min(u.min_clearance, float(_point_box_distance(p1[k], boxes_now[present]).min()))
            if hits[k].any():
                j = int(np.argmax(hits[k]))
                u.status = "collided"
                ev.append(Event(t1, u.idx, "collision", f"hit {self._obstacle_name(j)} between t = {t0:.2f} s and {t1:.2f} s"))
                continue
            if bool(getattr(u.follower, "done", False)):
                u.status = "arrived"
                u.arrival_t = t1
                ev.append(Event(t1, u.idx, "arrival", f"reached the goal, flown {u.length:.1f} m, {len(u.replans)} replans"))
        # separation between UAVs (at step ends)
        for a in range(len(flying)):
            for b in range(a + 1, len(flying)):
                d = float(np.linalg.norm(p1[a] - p1[b]))
                ua, ub = flying[a], flying[b]
                ua.min_separation = min(ua.min_separation, d)
                ub.min_separation = min(ub.min_separation, d)
                key = (ua.idx, ub.idx)
                if d < sc.separation:
                    if key not in self._sep_active:
                        self._sep_active.add(key)
                        ev.append(Event(t1, ua.idx, "separation_loss", f"UAV {ua.idx} and UAV {ub.idx} {d:.1f} m apart (< {sc.separation:g} m)"))
                else:
                    self._sep_active.discard(key)
        flying = [u for u in self.uavs if u.status == "flying"]
        # pending replans take effect when their planning ends
        for u in flying:
            while u.pending and u.pending[0][0] <= t1 + 1e-9:
                new = u.pending.pop(0)[1]
                u.path = new
                u.follower.set_path(new)
                ev.append(Event(t1, u.idx, "path_update", "the new path is handed to the guidance"))
        # sensing
        check_all = t1 + 1e-9 >= self._next_check
        if check_all:
            self._next_check = t1 + self.check_period
        for u in flying:
            detected = False
            pos = u.pos
            if self._popup_boxes.shape[0]:
                dist = _point_box_distance(pos, self._popup_boxes)
                for k in np.nonzero((self._popup_t <= t1) & (dist <= sc.sensor_range))[0]:
                    if int(k) not in u.known_popups:
                        u.known_popups.add(int(k))
                        detected = True
                        ev.append(Event(t1, u.idx, "detect", f"pop-up {int(k)} (appeared at t = {self._popup_t[k]:.2f} s) at {dist[k]:.1f} m"))
            for k, m in enumerate(sc.world.moving):
                if k in u.known_moving:
                    continue
                b = m.at(t1)
                if b is not None and _point_box_distance(pos, b.as_array()[None])[0] <= sc.sensor_range:
                    u.known_moving.add(k)
                    detected = True
                    ev.append(Event(t1, u.idx, "detect", f"moving obstacle {k} at {_point_box_distance(pos, b.as_array()[None])[0]:.1f} m"))
            if not (detected or check_all):
                continue
            c = self._conflict(u, t1)
            if c is None and u.flight_contact is not None:
                if u.flight_contact[0] > t1 + 1e-9:
                    # the plan is clear of the inflated obstacles, but the guidance would
                    # fly it into one (a corner flown wide): a conflict like any other
                    c = (*u.flight_contact, "the guidance's flight into an obstacle")
                else:
                    u.flight_contact = None
            if c is None:
                continue
            tc_abs, point, direction, box, label = c
            t_c = tc_abs - t1
            if label.startswith("UAV") and t_c > self.uav_horizon_s:
                continue  # a far predicted loss of separation: plans will change before; checked again later
            t_m, how = time_to_maneuver(
                t_c, point, direction, box, speed=sc.speed, turn_radius=self.params.min_turn_radius,
                max_climb=self.params.max_climb, settle_s=self.settle_s,
            )
            if t_m <= 0.0 and label.startswith("pop-up") and not u.pending:
                # too late to leave the clearance margin of a known pop-up; if the
                # guidance's flight on the current path stays half the clearance from
                # the known obstacles (a good flight, as in the flight check), only the
                # margin is lost: no best-effort replan
                cur = self._flight(u, copy.deepcopy(u.follower))
                if cur.margin >= 0.5 * self.clearance:
                    if u.margin_note != label:
                        u.margin_note = label
                        ev.append(Event(t1, u.idx, "margin",
                                        f"{label}: inside its clearance margin (T_m = {t_m:.2f} s), but the guidance's "
                                        f"flight on the current path passes {cur.margin:.1f} m from the known obstacles: "
                                        "no replan", t_collide=t_c, t_maneuver=t_m))
                    continue
            u.margin_note = None
            u.conflicts += 1
            ev.append(Event(t1, u.idx, "conflict", f"remaining path meets {label} in {t_c:.2f} s (avoid by {how})",
                            t_collide=t_c, t_maneuver=t_m))
            ev += self._replan(u, t1, t_c, t_m, label)
        self._sim_wall += time.perf_counter() - w0 - (self._planner_wall - pw0)
        # mission status
        if all(u.status != "flying" for u in self.uavs):
            self.status = "collided" if any(u.status == "collided" for u in self.uavs) else "completed"
        elif t1 >= self.time_limit - 1e-9:
            self.status = "time_limit"
            for u in self.uavs:
                if u.status == "flying":
                    ev.append(Event(t1, u.idx, "time_limit", f"still flying at the time limit {self.time_limit:.1f} s"))
        self._events += ev
        return ev

    def _obstacle_name(self, j: int) -> str:
        w = self.scenario.world
        ns, npop = len(w.obstacles), len(w.popups)
        if j < ns:
            return f"static obstacle {j}"
        if j < ns + npop:
            return f"pop-up {j - ns}"
        return "a moving obstacle"

    # -- results ------------------------------------------------------------------------------
    def log(self) -> MissionLog:
        """The mission so far as a :class:`MissionLog`."""
        traj = pd.DataFrame(self._rows, columns=list(TRAJECTORY_COLUMNS))
        events = pd.DataFrame([e.as_row() for e in self._events], columns=list(EVENT_COLUMNS))
        sc = self.scenario
        per = []
        for u in self.uavs:
            per.append({
                "uav": u.idx,
                "status": u.status,
                "reached_goal": u.status == "arrived",
                "arrival_time_s": u.arrival_t if math.isfinite(u.arrival_t) else None,
                "path_length_m": u.length,
                "replans": len(u.replans),
                "replan_budgets_s": [r["budget_s"] for r in u.replans],
                "replan_feasible": [r["feasible"] for r in u.replans],
                "conflicts": u.conflicts,
                "unavoidable": u.unavoidable,
                "min_clearance_m": u.min_clearance if math.isfinite(u.min_clearance) else None,
                "min_separation_m": u.min_separation if math.isfinite(u.min_separation) else None,
            })
        kinds = events["kind"].value_counts().to_dict() if len(events) else {}
        summary = {
            "status": self.status,
            "scenario": sc.source or sc.name,
            "planner": self.planner_name,
            "seed": self.seed,
            "clock": "wall" if self.evaluation_rate is None else f"evaluations ({self.evaluation_rate:g} per s)",
            "evaluation_rate": self.evaluation_rate,
            "initial_budget_s": self.initial_budget_s,
            "dt": self.dt,
            "clearance_m": self.clearance,
            "separation_m": sc.separation,
            "sensor_range_m": sc.sensor_range,
            "comm_range_m": sc.comm_range,
            "sim_time_s": self.t,
            "time_limit_s": self.time_limit,
            "n_uavs": len(self.uavs),
            "all_reached_goal": all(u.status == "arrived" for u in self.uavs),
            "collisions": int(kinds.get("collision", 0)),
            "separation_losses": int(kinds.get("separation_loss", 0)),
            "replans": int(kinds.get("replan", 0)) + int(kinds.get("replan_failed", 0)),
            "unavoidable": int(kinds.get("unavoidable", 0)),
            "min_clearance_m": min((u.min_clearance for u in self.uavs), default=math.inf),
            "min_separation_m": min((u.min_separation for u in self.uavs), default=math.inf),
            "planner_wall_s": self._planner_wall,
            "sim_wall_s": self._sim_wall,
            "steps": self._n_steps,
            "uavs": per,
        }
        return MissionLog(traj, events, summary, list(self._plans), sc)


def run_mission(
    scenario: Scenario,
    planner: str = MISSION_PLANNER,
    *,
    seed: int = 0,
    evaluation_rate: float | None = None,
    initial_budget_s: float = INITIAL_BUDGET_S,
    dt: float = 0.1,
    time_limit: float | None = None,
    **options: Any,
) -> MissionLog:
    """Fly a whole mission and return its log (the pure wrapper around :class:`MissionSim`).

    Parameters
    ----------
    scenario : Scenario
    planner : str
        Registry name of the planner.
    seed : int
    evaluation_rate : float, optional
        Evaluations per simulated second of budget (reproducible); ``None``: wall clock.
    initial_budget_s : float, s
    dt : float, s
    time_limit : float, s, optional
    **options
        Further keyword options of :class:`MissionSim` (``check_period``,
        ``settle_s``, ``clearance``, ...).

    Returns
    -------
    MissionLog
    """
    w0 = time.perf_counter()
    sim = MissionSim(scenario, planner, seed=seed, evaluation_rate=evaluation_rate, initial_budget_s=initial_budget_s,
                     dt=dt, time_limit=time_limit, **options)
    while not sim.finished:
        sim.step()
    log = sim.log()
    log.summary["wall_s"] = time.perf_counter() - w0
    return log


def check_trajectories(scenario: Scenario, trajectories: pd.DataFrame, *, reference: bool = False) -> pd.DataFrame:
    """Exact check of every trajectory step against every obstacle present at that time.

    Each step of each UAV (consecutive rows ``t_k -> t_{k+1}``) is taken as the
    straight segment flown at constant velocity and tested exactly against the true
    world's timed boxes (:func:`world_timed_boxes`: static boxes, pop-ups from their
    appearance time, moving boxes where they are).

    Parameters
    ----------
    scenario : Scenario
    trajectories : pandas.DataFrame
        Columns at least ``t, uav, x, y, z``.
    reference : bool
        Use the slow pure-Python reference loop (:func:`planners.reference.timed_pair_reference`)
        instead of the compiled kernel.

    Returns
    -------
    pandas.DataFrame
        One row per contact: ``uav, t0, t1, obstacle`` (empty when the mission is clean).
    """
    tb = world_timed_boxes(scenario.world)
    out = []
    for uav, g in trajectories.sort_values(["uav", "t"], kind="stable").groupby("uav", sort=True):
        t = g["t"].to_numpy(float)
        p = g[["x", "y", "z"]].to_numpy(float)
        if len(t) < 2:
            continue
        if reference:
            from planners.reference import timed_pair_reference

            for k in range(len(t) - 1):
                for j in range(tb.shape[0]):
                    hit, _, _ = timed_pair_reference(p[k].tolist(), p[k + 1].tolist(), float(t[k]), float(t[k + 1]), tb[j].tolist())
                    if hit:
                        out.append((int(uav), float(t[k]), float(t[k + 1]), j))
        else:
            hits = timed_contacts(p[:-1], p[1:], t[:-1], t[1:], tb)
            for k, j in zip(*np.nonzero(hits)):
                out.append((int(uav), float(t[k]), float(t[k + 1]), int(j)))
    return pd.DataFrame(out, columns=["uav", "t0", "t1", "obstacle"])
