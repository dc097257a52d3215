"""The simulation loop: :class:`MissionSim`, stepped like a Gymnasium environment.

One step flies every UAV one guidance step (:meth:`MissionSim._fly`), checks the
flown segments exactly against the true world, checks separation, hands finished
replans to the guidance, senses, and acts on conflicts (:meth:`MissionSim._react`).
"""

from __future__ import annotations

import copy
import math
import time
from typing import Any

import numpy as np
import pandas as pd

from planners.timed import boxes_at, timed_contacts

from ..scenarios import Scenario
from .config import MISSION_PLANNER, MissionConfig, MissionSettings, PlannerFactory, RegistryPlanner
from .conflicts import find_conflict
from .events import EVENT_COLUMNS, TRAJECTORY_COLUMNS, Event, EventKind, MissionLog, MissionStatus, UAVStatus, uav_name
from .flight import flight_contact
from .geometry import point_box_distance, time_to_maneuver
from .obstacles import Threat, ThreatKind, WorldObstacles
from .planning import Planning
from .state import Conflict, UAVState

__all__ = ["MissionSim"]


class MissionSim:
    """The multi-UAV mission simulation (see :mod:`experiments.mission`).

    Parameters
    ----------
    scenario : Scenario
    planner : PlannerFactory or str, optional
        What plans every path: ``planner(seed)`` gives a planner (e.g.
        :class:`RegistryPlanner`); a registry name is taken as ``RegistryPlanner(name)``.
        Default: :data:`MISSION_PLANNER`.
    seed : int
        Root seed of every planner run (one independent stream per plan).
    config : MissionConfig, optional
        The options; or give them as keywords (the fields of :class:`MissionConfig`).

    Raises
    ------
    ValueError
        On an unknown planner, a bad seed, or a bad option (:class:`MissionConfig`).
    """

    def __init__(
        self, scenario: Scenario, planner: PlannerFactory | str | None = None, *, seed: int = 0,
        config: MissionConfig | None = None, **options: Any,
    ) -> None:
        if config is not None and options:
            raise ValueError("MissionSim: give either config or option keywords, not both")
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
            raise ValueError(f"seed: expected an integer >= 0, got {seed!r}")
        self.config = config if config is not None else MissionConfig(**options)
        self.planner = as_factory(planner)
        self.scenario = scenario
        self.settings = MissionSettings.resolve(self.config, scenario)
        self.seed = int(seed)
        self.obstacles = WorldObstacles.of(scenario.world)
        self._lower, self._upper = np.asarray(scenario.world.lower, float), np.asarray(scenario.world.upper, float)
        self.reset(seed=self.seed)

    # -- read-only views of the settings ---------------------------------------------------
    @property
    def planner_name(self) -> str:
        return self.planner.name

    @property
    def dt(self) -> float:
        return self.config.dt

    @property
    def clearance(self) -> float:
        """The planning clearance flown (metres)."""
        return self.settings.clearance

    @property
    def time_limit(self) -> float:
        return self.settings.time_limit

    @property
    def finished(self) -> bool:
        """Whether every UAV has arrived or collided, or the time limit is reached."""
        return self.status is not MissionStatus.RUNNING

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
        self._next_check = 0.0
        self._sep_active: set[tuple[int, int]] = set()
        self._n_steps = 0
        self._sim_wall = 0.0
        self.status = MissionStatus.RUNNING
        self.planning = Planning(self.scenario, self.settings, self.planner, self.seed)
        self.uavs = [UAVState(i, np.array(u.start, float), np.array(u.goal, float)) for i, u in enumerate(self.scenario.uavs)]
        new: list[Event] = []
        for u in self.uavs:
            new += self.planning.initial_plan(u, self.uavs)
        for u in self.uavs:
            if not u.waiting:  # one waiting at the base is recorded from its departure on
                self._record(u, np.array([0.0, 1.0]))
        self._events += new
        return new

    # -- the step ---------------------------------------------------------------------------
    def _record(self, u: UAVState, inp: np.ndarray) -> None:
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
        pw0 = self.planning.planner_wall
        t0 = self.t
        ev = self._depart(t0, dt)
        flying = [u for u in self.uavs if u.flying]
        ev += self._fly(flying, t0, dt)
        self._check_separation(flying, ev)
        flying = [u for u in self.uavs if u.flying]
        self._apply_pending(flying, ev)
        check_all = self.t + 1e-9 >= self._next_check
        if check_all:
            self._next_check = self.t + self.config.check_period
        for u in flying:
            detected = self._sense(u, ev)
            if detected and self.settings.switches["recheck_flight"]:
                self._recheck_flight(u)
            if detected or check_all:
                self._react(u, ev)
                # flyable missions: the fallback is re-checked with what was sensed and the
                # other UAVs' plans as they are now, along the flight the reaction left
                ev += self.planning.hold(u, self.uavs, self.t)
        self._sim_wall += time.perf_counter() - w0 - (self.planning.planner_wall - pw0)
        self._update_status(ev)
        self._events += ev
        return ev

    def _depart(self, t0: float, dt: float) -> list[Event]:
        """The UAVs waiting at the base whose departure time has come take off (from ``t0``)."""
        ev: list[Event] = []
        for u in self.uavs:
            if u.waiting and t0 >= u.depart_t - 0.5 * dt:
                u.status = UAVStatus.FLYING
                self._record(u, np.array([0.0, 1.0]))
                ev.append(Event(t0, u.idx, EventKind.DEPARTURE,
                                f"departs from the base (its plan there was made for t = {u.depart_t:g} s)"))
        return ev

    def _fly(self, flying: list[UAVState], t0: float, dt: float) -> list[Event]:
        """One guidance step of every flying UAV, checked exactly against the true world."""
        ev: list[Event] = []
        p0 = np.array([u.pos for u in flying]).reshape(-1, 3)
        inputs = [np.asarray(u.follower.step(dt)[1], dtype=float) for u in flying]
        t1 = self.t = t0 + dt
        self._n_steps += 1
        if not flying:
            return ev
        p1 = np.array([u.pos for u in flying]).reshape(-1, 3)
        tb = self.obstacles.timed
        hits = timed_contacts(p0, p1, np.full(len(flying), t0), np.full(len(flying), t1), tb)
        boxes_now, present = boxes_at(tb, t1)
        for k, u in enumerate(flying):
            self._record(u, inputs[k])
            seg = p1[k] - p0[k]
            u.length += float(np.linalg.norm(seg))
            u.velocity = seg / dt
            if present.any():
                u.min_clearance = min(u.min_clearance, float(point_box_distance(p1[k], boxes_now[present]).min()))
            u.out_of_bounds = max(u.out_of_bounds, _outside(p1[k], self._lower, self._upper))
            if hits[k].any():
                j = int(np.argmax(hits[k]))
                u.status = UAVStatus.COLLIDED
                ev.append(Event(t1, u.idx, EventKind.COLLISION, self._collision_detail(self.obstacles.ids[j], t0, t1)))
                continue
            if u.follower.done and u.on_fallback:
                # the laps are flown: the next ones from here (a climbing helix climbs on)
                u.path = self.planning.continue_fallback(u, self.uavs, t1)
                u.follower.set_path(u.path)
            elif u.follower.done:
                u.status = UAVStatus.ARRIVED
                u.arrival_t = t1
                ev.append(Event(t1, u.idx, EventKind.ARRIVAL, f"reached the goal, flown {u.length:.1f} m, {len(u.replans)} replans"))
        return ev

    def _collision_detail(self, threat: Threat, t0: float, t1: float) -> str:
        """The event detail of a collision with ``threat`` in the step from ``t0`` to ``t1``;
        a pop-up that appeared within that step is named as forced: it appeared on the
        UAV's flight of the step, where no plan or sensing could have seen it first."""
        text = f"hit {_obstacle_name(threat)} between t = {t0:.2f} s and {t1:.2f} s"
        if threat.kind is ThreatKind.POPUP:
            appeared = float(self.scenario.world.popups[threat.index][0])
            if appeared > t0:
                text += f": forced, it appeared at t = {appeared:.2f} s on the UAV's flight of this step"
        return text

    def _check_separation(self, flying: list[UAVState], ev: list[Event]) -> None:
        """Separation between UAV pairs at the step end: one event when a pair gets closer than the separation."""
        sep = self.scenario.separation
        pos = [u.pos for u in flying]
        for a in range(len(flying)):
            for b in range(a + 1, len(flying)):
                d = float(np.linalg.norm(pos[a] - pos[b]))
                ua, ub = flying[a], flying[b]
                ua.min_separation = min(ua.min_separation, d)
                ub.min_separation = min(ub.min_separation, d)
                key = (ua.idx, ub.idx)
                if d >= sep:
                    self._sep_active.discard(key)
                elif key not in self._sep_active:
                    self._sep_active.add(key)
                    ev.append(Event(self.t, ua.idx, EventKind.SEPARATION_LOSS,
                                    f"{uav_name(ua.idx)} and {uav_name(ub.idx)} {d:.1f} m apart (< {sep:g} m)"))

    def _apply_pending(self, flying: list[UAVState], ev: list[Event]) -> None:
        """Pending replans take effect when their planning ends."""
        for u in flying:
            while u.pending and u.pending[0].t_apply <= self.t + 1e-9:
                p = u.pending.pop(0)
                u.path = p.path
                u.basis = p.basis if p.basis is not None else u.basis
                u.on_fallback = p.fallback
                u.resume_failures = 0
                u.follower.set_path(p.path)
                ev.append(Event(self.t, u.idx, EventKind.PATH_UPDATE,
                                "the fallback is handed to the guidance" if p.fallback else "the new path is handed to the guidance"))

    def _sense(self, u: UAVState, ev: list[Event]) -> bool:
        """Pop-ups and moving obstacles ``u`` senses, or is told of (``share_sensing``), for
        the first time; whether there was one."""
        detected = False
        for threat, dist in self.obstacles.sensed(u.pos, self.t, self.scenario.sensor_range):
            if self._learn(u, threat, dist, ev):
                detected = True
                if self.settings.switches["share_sensing"]:
                    self._tell(u, threat)
        if u.told:
            told, u.told = u.told, []
            dist = dict(self.obstacles.sensed(u.pos, self.t, math.inf))
            for threat, k in told:
                if threat in dist and self._learn(u, threat, dist[threat], ev, k):
                    detected = True
        return detected

    def _learn(self, u: UAVState, threat: Threat, dist: float, ev: list[Event], told_by: int | None = None) -> bool:
        """``u`` learns of ``threat`` (``dist`` metres away; sensed, or told by UAV ``told_by``)
        if it did not know it: a ``detect`` event. Returns whether it was new."""
        known = u.known_popups if threat.kind is ThreatKind.POPUP else u.known_moving
        if threat.index in known:
            return False
        known.add(threat.index)
        u.first_seen[threat] = float(dist)
        if threat.kind is ThreatKind.POPUP:
            t_on = self.scenario.world.popups[threat.index][0]
            text = f"pop-up {threat.index} (appeared at t = {t_on:.2f} s) at {dist:.1f} m"
        else:
            text = f"moving obstacle {threat.index} at {dist:.1f} m"
        if told_by is not None:
            text += f", told by {uav_name(told_by)}"
        ev.append(Event(self.t, u.idx, EventKind.DETECT, text))
        return True

    def _tell(self, u: UAVState, threat: Threat) -> None:
        """``share_sensing``: the flying UAVs within communication range of ``u`` learn of
        ``threat`` at their next sensing (this step for those sensing after ``u``, the next
        for the others)."""
        for o in self.uavs:
            if o is not u and o.flying and float(np.linalg.norm(o.pos - u.pos)) <= self.scenario.comm_range:
                o.told.append((threat, u.idx))

    def _current_conflict(self, u: UAVState) -> Conflict | None:
        c = find_conflict(u, self.uavs, self.t, self.scenario, self.settings)
        if c is None and u.flight_contact is not None:
            if u.flight_contact.t > self.t + 1e-9:
                # the plan is clear of the inflated obstacles, but the guidance would
                # fly it into one (a corner flown wide): a conflict like any other
                return Conflict(u.flight_contact, Threat(ThreatKind.FLIGHT))
            u.flight_contact = None
        return c

    def _recheck_flight(self, u: UAVState) -> None:
        """``recheck_flight``: fly ``u``'s adopted path again against the boxes it knows now
        (it just learnt of an obstacle; :meth:`Planning.flight`): its margin (``improve_flight``
        replans a flight under the standoff) and its contact (a conflict). Not while a plan is pending
        or the UAV flies its fallback: the pending plan and the fallback are checked as they
        are made and held (:meth:`~experiments.mission.planning.Planning.hold`)."""
        if u.pending or u.on_fallback:
            return
        flight = self.planning.flight(u, copy.deepcopy(u.follower))
        u.flight_margin = flight.margin
        contact = flight_contact(flight, self.t)
        if contact is not None:
            u.flight_contact = contact

    def _react(self, u: UAVState, ev: list[Event]) -> None:
        """Check ``u``'s remaining plan for a conflict and act on it (margin event or replan)."""
        c = self._current_conflict(u)
        if c is None:
            if u.on_fallback and not u.pending and self.t >= u.busy_until - 1e-9:
                ev += self.planning.resume(u, self.uavs, self.t)
            elif self._improves(u):
                ev += self.planning.improve(u, self.uavs, self.t)
            return
        t_c = c.contact.t - self.t
        if c.threat.is_uav and t_c > self.config.uav_horizon_s:
            return  # a far predicted loss of separation: plans will change before; checked again later
        st = self.settings
        t_m, how = time_to_maneuver(
            t_c, c.contact.point, c.contact.direction, c.contact.box, speed=self.scenario.speed,
            turn_radius=st.maneuver_radius, max_climb=st.maneuver_climb, settle_s=self.config.settle_s,
            max_turn=st.maneuver_max_turn, turn_room=None if st.turn_radius is None else 2.0 * st.turn_radius,
        )
        if t_m <= 0.0 and c.threat.kind is ThreatKind.POPUP and not u.pending and self._margin_only(u, c.threat, t_c, t_m, ev):
            return
        u.margin_note = None
        u.conflicts += 1
        ev.append(Event(self.t, u.idx, EventKind.CONFLICT, f"remaining path meets {c.threat.label} in {t_c:.2f} s (avoid by {how})",
                        t_collide=t_c, t_maneuver=t_m))
        ev += self.planning.replan(u, self.uavs, self.t, t_c, t_m, c.threat)

    def _improves(self, u: UAVState) -> bool:
        """``improve_flight``: whether ``u`` replans now to fly farther from the obstacles (its
        adopted path's flight passes under the standoff, nothing pending, not on a fallback)."""
        st = self.settings
        return (st.config.improve_flight and st.turn_radius is not None and not u.on_fallback and not u.pending
                and u.flight_margin < st.good_flight and self.t >= u.improve_at - 1e-9)

    def _margin_only(self, u: UAVState, threat: Threat, t_c: float, t_m: float, ev: list[Event]) -> bool:
        """Too late to leave the clearance margin of a known pop-up: if the guidance's
        flight on the current path stays half the clearance from the known obstacles
        (a good flight, as in the flight check), only the margin is lost (a ``margin``
        event once per obstacle, no best-effort replan). Returns whether it was so."""
        cur = self.planning.flight(u, copy.deepcopy(u.follower))
        if cur.margin < self.settings.good_flight:
            return False
        if u.margin_note != threat:
            u.margin_note = threat
            ev.append(Event(self.t, u.idx, EventKind.MARGIN,
                            f"{threat.label}: inside its clearance margin (T_m = {t_m:.2f} s), but the guidance's "
                            f"flight on the current path passes {cur.margin:.1f} m from the known obstacles: "
                            "no replan", t_collide=t_c, t_maneuver=t_m))
        return True

    def _update_status(self, ev: list[Event]) -> None:
        if not any(u.flying or u.waiting for u in self.uavs):
            collided = any(u.status is UAVStatus.COLLIDED for u in self.uavs)
            self.status = MissionStatus.COLLIDED if collided else MissionStatus.COMPLETED
        elif self.t >= self.time_limit - 1e-9:
            self.status = MissionStatus.TIME_LIMIT
            for u in self.uavs:
                if u.flying or u.waiting:
                    where = "flying" if u.flying else "at the base"
                    ev.append(Event(self.t, u.idx, EventKind.TIME_LIMIT, f"still {where} at the time limit {self.time_limit:.1f} s"))

    # -- results ------------------------------------------------------------------------------
    def log(self) -> MissionLog:
        """The mission so far as a :class:`MissionLog`."""
        traj = pd.DataFrame(self._rows, columns=list(TRAJECTORY_COLUMNS))
        events = pd.DataFrame([e.as_row() for e in self._events], columns=list(EVENT_COLUMNS))
        records = sorted((r for u in self.uavs for r in u.unavoidable_log), key=lambda r: (r.t, r.uav))
        return MissionLog(traj, events, self._summary(events), list(self.planning.plans), self.scenario, tuple(records))

    def _summary(self, events: pd.DataFrame) -> dict:
        sc, cfg = self.scenario, self.config
        kinds = events["kind"].value_counts().to_dict() if len(events) else {}
        rate = cfg.evaluation_rate
        return {
            "status": self.status.value,
            "scenario": sc.source or sc.name,
            "planner": self.planner_name,
            "seed": self.seed,
            "clock": cfg.resolved_clock.value if rate is None else f"evaluations ({rate:g} per s)",
            "evaluation_rate": None if rate is None else float(rate),
            "initial_budget_s": float(cfg.initial_budget_s),
            "dt": float(cfg.dt),
            "clearance_m": self.clearance,
            "turn_radius_m": self.settings.turn_radius,
            **self.settings.switches,
            # only a flyable mission waits at the base
            "max_departure_delay_s": float(cfg.max_departure_delay_s) if self.settings.turn_radius is not None else None,
            "separation_m": sc.separation,
            "sensor_range_m": sc.sensor_range,
            "comm_range_m": sc.comm_range,
            "sim_time_s": self.t,
            "time_limit_s": self.time_limit,
            "n_uavs": len(self.uavs),
            "all_reached_goal": all(u.status is UAVStatus.ARRIVED for u in self.uavs),
            "collisions": int(kinds.get(EventKind.COLLISION.value, 0)),
            "separation_losses": int(kinds.get(EventKind.SEPARATION_LOSS.value, 0)),
            "replans": int(kinds.get(EventKind.REPLAN.value, 0)) + int(kinds.get(EventKind.REPLAN_FAILED.value, 0)),
            "unavoidable": int(kinds.get(EventKind.UNAVOIDABLE.value, 0)),
            # classified in flyable missions only (None: the polyline mission does not classify)
            "unavoidable_forced": sum(u.forced for u in self.uavs) if self.settings.turn_radius is not None else None,
            "unavoidable_defects": sum(u.defects for u in self.uavs) if self.settings.turn_radius is not None else None,
            "min_clearance_m": min((u.min_clearance for u in self.uavs), default=math.inf),
            "out_of_bounds_m": max((u.out_of_bounds for u in self.uavs), default=0.0),
            "clean": bool(all(u.status is UAVStatus.ARRIVED for u in self.uavs)
                          and int(kinds.get(EventKind.COLLISION.value, 0)) == 0
                          and int(kinds.get(EventKind.SEPARATION_LOSS.value, 0)) == 0
                          and max((u.out_of_bounds for u in self.uavs), default=0.0) == 0.0),
            "fallbacks": sum(u.fallbacks for u in self.uavs) if self.settings.turn_radius is not None else None,
            "no_fallback": sum(u.no_fallback for u in self.uavs) if self.settings.turn_radius is not None else None,
            "min_separation_m": min((u.min_separation for u in self.uavs), default=math.inf),
            "planner_wall_s": self.planning.planner_wall,
            "sim_wall_s": self._sim_wall,
            "steps": self._n_steps,
            "uavs": [_uav_summary(u) for u in self.uavs],
        }


def _uav_summary(u: UAVState) -> dict:
    return {
        "uav": u.idx,
        "status": u.status.value,
        "reached_goal": u.status is UAVStatus.ARRIVED,
        "arrival_time_s": u.arrival_t if math.isfinite(u.arrival_t) else None,
        "departure_time_s": u.depart_t,
        "path_length_m": u.length,
        "replans": len(u.replans),
        "replan_budgets_s": [r["budget_s"] for r in u.replans],
        "replan_feasible": [r["feasible"] for r in u.replans],
        "conflicts": u.conflicts,
        "unavoidable": u.unavoidable,
        "min_clearance_m": u.min_clearance if math.isfinite(u.min_clearance) else None,
        "out_of_bounds_m": u.out_of_bounds,
        "min_separation_m": u.min_separation if math.isfinite(u.min_separation) else None,
    }


def _outside(p: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> float:
    """Distance (m) of ``p`` outside the box ``[lower, upper]`` (0 inside)."""
    d = np.maximum(0.0, np.maximum(lower - p, p - upper))
    return float(math.sqrt(float((d * d).sum())))


def _obstacle_name(threat: Threat) -> str:
    return "a moving obstacle" if threat.kind is ThreatKind.MOVING else threat.label


def as_factory(planner: PlannerFactory | str | None) -> PlannerFactory:
    """``planner`` as a factory: a registry name becomes :class:`RegistryPlanner`, None the mission's default."""
    if planner is None:
        return RegistryPlanner(MISSION_PLANNER)
    if isinstance(planner, str):
        return RegistryPlanner(planner)
    if not isinstance(planner, PlannerFactory):
        raise ValueError(f"planner: expected a planner factory (a callable with a name) or a registry name, "
                         f"got {type(planner).__name__}")
    return planner
