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

Flyable missions (``MissionConfig.flyable``)
--------------------------------------------
The polyline mission above plans sharp corners the UAV cannot fly and so inflates
every obstacle by a whole turn radius. With ``flyable=True``:

* every plan is a :class:`planners.Problem` with ``turn_radius = R`` = 1.2 x the
  minimum turn radius (17.6 m at 12 m/s) and ``start_heading``: at the base the UAV's
  initial heading (toward its goal, level), in flight the predicted state's heading;
  slopes at most ``tan(20 deg)`` (the tracker's bound holds for slope changes up to
  20 deg); inside the world's bounds shrunk by the tracking bound;
* every path is flown by ``guidance.PathFollower(turn_radius=R)`` (``set_path`` rebuilds
  the geometry from the current heading); the flight check stays;
* the clearance is :func:`~experiments.mission.config.flyable_clearance`: the standoff
  (5 m) + the measured tracking bound (1.59 m, :func:`guidance.deviation_margin` with
  ``turn_radius``) + one step ``V dt`` (1.2 m) + the sensing margin (0.5 m) = 8.3 m;
* conflicts are checked on the tracked geometry (arcs as chords within 0.25 m), and the
  time to maneuver counts ``2 R`` to turn away (the first turn of a replan starts from
  whatever heading the UAV has) and the plans' slope limit to climb;
* contingency (:mod:`~experiments.mission.fallback`, ``Planning.hold``): every UAV
  always holds a fallback (a loiter circle left or right, or a climbing helix) that is
  feasible in what it knows, branching off its flight as late as possible; it is
  re-checked at every check and after every detection and committed when no later one
  exists. The replan's budget is cut so that the UAV has a feasible fallback at its end;
  a replan that finds no feasible path, or one the guidance would fly closer than the
  standoff to a known obstacle, or ``T_m <= 0``, hands the UAV its fallback (event
  ``fallback``) and it keeps replanning toward its goal from it (climbing after two
  failed attempts);
* an unavoidable situation is *forced* when the obstacle was first sensed closer than
  ``2 R + clearance``, else a *defect*, with its reason (event detail; summary
  ``unavoidable_forced``, ``unavoidable_defects``); each is recorded with the facts
  that explain it and its mechanism (:mod:`~experiments.mission.unavoidable`,
  ``MissionLog.unavoidable``, ``unavoidable.csv``);
* a UAV that finds no feasible path at the base, from its heading or lined up with its
  plan (a base crowded by the other UAVs' departures), waits there, on the ground and
  out of the airspace (``UAVStatus.WAITING``), for the first departure time
  ``k x 2.5 s`` up to ``max_departure_delay_s`` (20 s) at which a plan made at the
  base is feasible against the other UAVs' tubes at that time; it departs then
  (event ``departure``; summary ``departure_time_s``, its arrival time counted from
  t = 0), and the UAVs of lower priority plan around its plan from its departure on.

Clocks
------
``evaluation_rate=None`` (default): a replan gets ``T_m`` seconds of real wall-clock
time (the paper's anytime setting); the simulation waits for the planner and
otherwise runs faster than real time. ``clock=Clock.CPU``: ``T_m`` CPU seconds of the
planner's process (``Budget(cpu_seconds=...)``), which the machine's load does not eat. ``evaluation_rate=R``: a replan gets
``R * T_m`` path evaluations and the initial plans ``R * initial_budget_s``: the
mission is then reproducible bit for bit from its seed.

Modules
-------
``events`` (event kinds, UAV and mission states, the log), ``config`` (the options
as one frozen :class:`MissionConfig`, their resolution for a scenario, the planner
factory), ``geometry`` (distances, the time to maneuver), ``obstacles`` (obstacles
and other UAVs in time with their identities), ``state`` (one UAV's state),
``conflicts`` (what a UAV knows, the first predicted contact), ``flight`` (the flight
check), ``fallback`` (the loiter circle), ``planning`` (initial plans, replans, fallbacks), ``unavoidable`` (why each
unavoidable situation happened, and its flown outcome), ``sim`` (the loop), ``run``
(:func:`run_mission`, :func:`check_trajectories`), ``files`` (the files of a run), ``plots`` (figures, animation).
"""

from planners.timed import world_timed_boxes

from .config import Clock, INITIAL_BUDGET_S, MISSION_PLANNER, MissionConfig, MissionSettings, PlannerFactory, RegistryPlanner, default_clearance
from .events import (
    EVENT_COLUMNS,
    EVENT_KINDS,
    TRAJECTORY_COLUMNS,
    Event,
    EventKind,
    MissionLog,
    MissionStatus,
    UAVStatus,
    uav_name,
)
from .geometry import time_to_maneuver
from .run import check_trajectories, run_mission
from .sim import MissionSim

__all__ = [
    "Clock",
    "Event",
    "EventKind",
    "UAVStatus",
    "MissionStatus",
    "MissionLog",
    "MissionSim",
    "MissionConfig",
    "MissionSettings",
    "PlannerFactory",
    "RegistryPlanner",
    "default_clearance",
    "run_mission",
    "time_to_maneuver",
    "world_timed_boxes",
    "check_trajectories",
    "uav_name",
    "TRAJECTORY_COLUMNS",
    "EVENT_COLUMNS",
    "EVENT_KINDS",
    "MISSION_PLANNER",
    "INITIAL_BUDGET_S",
]
