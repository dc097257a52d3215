"""Planning in the mission: the initial plans at the base, replans from the predicted
maneuver point, and the flight check every planned path goes through.

Every plan is a :class:`planners.Problem` on the world the UAV knows (static boxes and
sensed pop-ups, grown by the clearance), time-aware (moving obstacles and other UAVs'
tubes where they will be), solved by a planner from the mission's
:class:`~experiments.mission.config.PlannerFactory` with its own seed.
"""

from __future__ import annotations

import copy
import math
import time
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Callable, Sequence

import numpy as np

from guidance import PathFollower
from planners import Budget, LoiterRoom, PlanResult, Problem

from .config import LOITER_ROOM_WEIGHT, Clock
from .conflicts import known_moving, other_uavs
from .events import Event, EventKind, UAVStatus
from .flight import Flight, better_candidate, better_flight, fly, flight_contact
from .geometry import ARC_TOL, dedupe
from .obstacles import Threat, drop_containing, known_world, shrunk
from .contingency import CLIMB_AFTER, CLIMBING_FIRST, Contingency
from .state import Pending, PlanBasis, Prediction, UAVState
from .unavoidable import Unavoidable, mechanism_of

if TYPE_CHECKING:
    from ..scenarios import Scenario
    from .config import MissionSettings, PlannerFactory

__all__ = ["Planning", "Prediction", "initial_heading", "DEPARTURE_STEP_S"]

#: Steps (s) of the departure times tried by a UAV with no feasible path at the base
#: (:attr:`~experiments.mission.config.MissionConfig.max_departure_delay_s`): half the
#: default ``departure_s``, the time the other UAVs take to fly 30 m out of its way.
DEPARTURE_STEP_S = 2.5


def initial_heading(u: UAVState) -> float:
    """A UAV's heading at the base (rad, the guidance's ``psi``): toward its goal.

    The scenarios give no heading; a UAV launched toward its goal is the natural
    assumption, and the first turn of its flyable plan starts from it.
    """
    d = np.asarray(u.goal, dtype=float) - np.asarray(u.start, dtype=float)
    return math.atan2(float(d[1]), float(d[0]))

#: ``make_problem(clearance factor, free waypoints) -> Problem``
ProblemMaker = Callable[[float, int], Problem]
#: ``follower_for(path) -> PathFollower`` positioned where the path will be flown from
FollowerMaker = Callable[[np.ndarray], PathFollower]


@dataclass(frozen=True, eq=False)
class _Solved:
    result: PlanResult
    problem: Problem
    wall_s: float
    note: str
    flight: Flight


@dataclass(eq=False)
class Planning(Contingency):
    """The planner side of a mission: seeds, budgets, the flight check, initial plans and replans
    (the fallbacks: :class:`~experiments.mission.contingency.Contingency`).

    Attributes
    ----------
    scenario : Scenario
    settings : MissionSettings
    planner : PlannerFactory
    seed : int
        Root seed (one independent stream per plan: ``SeedSequence([seed, uav, plan])``).
    planner_wall : float, s
        Wall-clock seconds spent in the planner so far.
    plans : list of dict
        Every path adopted (for figures).
    """

    scenario: "Scenario"
    settings: "MissionSettings"
    planner: "PlannerFactory"
    seed: int
    planner_wall: float = 0.0
    plans: list = field(default_factory=list)

    # -- helpers ------------------------------------------------------------------------------
    def _rng_seed(self, u: UAVState) -> int:
        """The seed of ``u``'s next plan: an independent stream per UAV and plan."""
        ss = np.random.SeedSequence([self.seed, u.idx, u.n_plans])
        u.n_plans += 1
        return int(ss.generate_state(1)[0])

    def _budget(self, seconds: float) -> Budget:
        """A plan's budget of ``seconds`` on the mission's clock (evaluations, CPU or wall)."""
        cfg = self.settings.config
        rate = cfg.evaluation_rate
        if rate is not None:
            return Budget(evaluations=max(1, int(round(rate * seconds))))
        if cfg.resolved_clock is Clock.CPU:
            return Budget(cpu_seconds=max(seconds, 1e-3))
        return Budget(seconds=max(seconds, 1e-3))

    def flight(self, u: UAVState, f: PathFollower) -> Flight:
        """Fly ``f`` (a copy, consumed) against the obstacles ``u`` knows (not inflated)."""
        boxes = known_world(self.scenario.world, u.known_popups).box_array
        return fly(f, boxes, speed=self.scenario.speed, dt=self.settings.config.dt)

    def _problem(self, u: UAVState, start: np.ndarray, n: int, clearance: float, moving: Sequence, t_start: float,
                 heading: float | None = None) -> Problem:
        """A plan of ``u`` from ``start``; flyable (``turn_radius``, ``heading``) when the mission is."""
        sc, st = self.scenario, self.settings
        world = known_world(sc.world, u.known_popups)
        if st.turn_radius is None:
            return Problem(
                world, start, u.goal, n_waypoints=n, cost=sc.cost, clearance=clearance,
                moving=tuple(moving), t_start=t_start, speed=sc.speed, max_turn=st.max_turn, max_slope=st.max_slope,
            )
        room = (LoiterRoom(st.turn_radius, st.fallback_clearance, LOITER_ROOM_WEIGHT)
                if st.switches["loiter_room"] else None)
        return Problem(
            shrunk(world, st.tracking_bound, start, u.goal), start, u.goal, n_waypoints=n, cost=sc.cost,
            clearance=clearance, moving=tuple(moving), t_start=t_start, speed=sc.speed, max_turn=st.max_turn,
            max_slope=st.max_slope, turn_radius=st.turn_radius, start_heading=heading, loiter_room=room,
        )

    def new_follower(self, path: np.ndarray, state: np.ndarray) -> PathFollower:
        """A follower of ``path`` from ``state`` (the flyable tracker with the mission's ``R``,
        or the polyline law)."""
        st = self.settings
        return PathFollower(path, gains=st.gains, params=st.params, state=state, turn_radius=st.turn_radius)

    # -- the flight-checked solve ---------------------------------------------------------------
    def solve_checked(
        self, u: UAVState, follower_for: FollowerMaker, make_problem: ProblemMaker, budget_s: float, *,
        initial: np.ndarray | None, attempts: Sequence[tuple[float, int]],
    ) -> _Solved:
        """Plan within ``budget_s``, checking each path by flying it with the guidance.

        ``attempts`` lists (clearance factor, free waypoints); the first is the plan
        itself. When there are more, the first gets half of the budget and, if its path
        is infeasible or would be flown closer than half the clearance to an obstacle,
        the others share the rest in order, stopping at the first good path. All
        attempts together never exceed the budget. The best is kept: a good flight
        first, then one that does not touch (the larger distance), then the latest
        contact; the lower cost among equals. The flight is ``Flight(-1)`` when no
        attempt found a feasible path.
        """
        good = self.settings.good_flight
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
            res = self.planner(self._rng_seed(u)).solve(problem, self._budget(share * budget_s), initial=initial)
            wall += time.perf_counter() - w0
            flight = self.flight(u, follower_for(np.array(res.path, dtype=float))) if res.feasible else Flight(-1.0)
            cand = (flight, res, problem)
            if best is None or better_candidate(cand, best, good):
                best = cand
            if k > 0:
                tried.append(f"{factor:g}x clearance with {n} free waypoints: "
                             + (f"{flight.margin:.1f} m" if res.feasible else "no feasible path"))
            if best[0].margin >= good:
                break
        if best is None:  # no attempt could be posed: the caller checked the first one
            raise RuntimeError("no plan attempt could be set up")
        flight, res, problem = best
        return _Solved(res, problem, wall, _attempts_note(tried, res, problem, flight, good), flight)

    # -- at the base ----------------------------------------------------------------------------
    def initial_plan(self, u: UAVState, uavs: Sequence[UAVState]) -> list[Event]:
        """Plan ``u``'s path at the base and hand it to a new follower.

        A flyable mission plans from the UAV's initial heading (toward its goal); if no
        attempt finds a feasible path from it (an obstacle right in front of the base),
        it plans again, with another initial budget, without a start heading: the UAV is
        then launched along its plan's first segment (as in the polyline mission). If
        that is not feasible either (the base crowded by the other UAVs' departures),
        the UAV waits at the base and departs later (:meth:`_delayed_departure`).
        """
        st = self.settings
        s, follower_for, others, note = self._base_solve(u, uavs)
        self.planner_wall += s.wall_s
        u.flight_contact = flight_contact(s.flight, u.depart_t)
        u.flight_margin = s.flight.margin
        u.path = np.array(s.result.path, dtype=float)
        u.follower = follower_for(u.path)
        u.basis = PlanBasis(0.0, float(s.problem.clearance))
        self.plans.append({"uav": u.idx, "t": 0.0, "kind": EventKind.PLAN.value, "path": u.path.copy()})
        detail = (f"initial plan at the base ({s.result.status.value}, {s.result.evaluations} evaluations, "
                  f"{len(others)} timed boxes of other UAVs){s.note}{note}")
        return [Event(0.0, u.idx, EventKind.PLAN, detail, budget_s=st.config.initial_budget_s, planner_s=s.wall_s,
                      cost=s.result.cost)]

    def _base_solve(self, u: UAVState, uavs: Sequence[UAVState]):
        """The plan at the base as ``(solved, follower_for, others, note)``, in the order of
        :meth:`initial_plan` (a delayed departure sets ``u.depart_t`` and ``u.status``)."""
        st = self.settings
        heading = initial_heading(u) if st.turn_radius is not None else None
        s, follower_for, others = self._initial_solve(u, uavs, heading)
        if heading is None or s.result.feasible:
            return s, follower_for, others, ""
        wall = s.wall_s
        s, follower_for, others = self._initial_solve(u, uavs, None)
        s = replace(s, wall_s=s.wall_s + wall)
        note = "; no feasible path from the heading toward the goal: launched along the first segment of its plan"
        if s.result.feasible:
            return s, follower_for, others, note
        delayed, wall = self._delayed_departure(u, uavs, heading)
        wall += s.wall_s
        if delayed is not None:
            s, follower_for, others, u.depart_t = delayed
            u.status = UAVStatus.WAITING
            note = (f"; no feasible path at t = 0: waits at the base and departs at t = {u.depart_t:g} s "
                    "from its heading toward the goal")
        elif st.config.max_departure_delay_s >= DEPARTURE_STEP_S:
            note += f" (no feasible departure within {st.config.max_departure_delay_s:g} s either)"
        return replace(s, wall_s=wall), follower_for, others, note

    def _delayed_departure(self, u: UAVState, uavs: Sequence[UAVState], heading: float):
        """The first departure time ``t = k DEPARTURE_STEP_S`` (k >= 1, up to
        ``max_departure_delay_s``) with a feasible plan from ``heading`` at the base.

        Returns ``((solved, follower_for, others, t) or None, wall_s)``: None when no time
        has one, and the planner wall time of every attempt (each an initial budget, at t = 0).
        """
        wall = 0.0
        for k in range(1, int(self.settings.config.max_departure_delay_s / DEPARTURE_STEP_S + 1e-9) + 1):
            t_dep = k * DEPARTURE_STEP_S
            s, follower_for, others = self._initial_solve(u, uavs, heading, t_dep)
            wall += s.wall_s
            if s.result.feasible:
                return (s, follower_for, others, t_dep), wall
        return None, wall

    def _initial_solve(self, u: UAVState, uavs: Sequence[UAVState], heading: float | None, t_start: float = 0.0):
        """The flight-checked plan at the base from ``heading`` (None: lined up with the first
        segment), departing at ``t_start``."""
        sc, st = self.scenario, self.settings
        others = [h.timed for h in other_uavs(u, uavs, 0.0, sc, st, initial=True)]

        def make_problem(factor: float, n: int) -> Problem:
            return self._problem(u, u.start, n, factor * st.clearance, others, t_start, heading)

        def follower_for(path: np.ndarray) -> PathFollower:
            if heading is not None:  # flyable: the UAV starts level on its initial heading
                return self.new_follower(path, np.array([*path[0], heading, 0.0]))
            # at the base the UAV is lined up with the first segment of its path
            d = path[1] - path[0]
            theta = math.atan2(d[2], math.hypot(d[0], d[1]))
            theta = min(max(theta, -st.params.max_descent), st.params.max_climb)
            state = np.array([*path[0], math.atan2(d[1], d[0]), theta])
            return self.new_follower(path, state)

        N = sc.n_waypoints
        cfg = st.config
        s = self.solve_checked(u, follower_for, make_problem, cfg.initial_budget_s, initial=None,
                               attempts=((1.0, N), (1.5, N), (2.0, N), (cfg.check_fraction, N)))
        return s, follower_for, others

    # -- in flight ------------------------------------------------------------------------------
    def predict(self, u: UAVState, t: float, budget_s: float) -> Prediction | None:
        """Where ``u`` will be when a planning of ``budget_s`` started at ``t`` ends: it keeps
        flying its current path (and the pending ones as they take effect), simulated with
        a copy of its follower; None if it arrives first."""
        dt = self.settings.config.dt
        n_steps = max(1, int(math.ceil(budget_s / dt - 1e-9)))
        f = copy.deepcopy(u.follower)
        pend = list(u.pending)
        tk = t
        ts = [tk]
        pts = [np.asarray(f.state, dtype=float)[:3].copy()]
        for _ in range(n_steps):
            if f.done:
                return None
            f.step(dt)
            tk += dt
            ts.append(tk)
            pts.append(np.asarray(f.state, dtype=float)[:3].copy())
            while pend and pend[0].t_apply <= tk + 1e-9:
                f.set_path(pend.pop(0).path)
        if f.done:
            return None
        w = np.asarray(f.waypoints, dtype=float)
        idx = min(max(int(f.index), 1), len(w) - 1)
        pos = np.asarray(f.state, dtype=float)[:3]
        return Prediction(t + n_steps * dt, dedupe(np.vstack([pos[None], w[idx:]])), np.array(ts), np.array(pts), f)

    def replan(self, u: UAVState, uavs: Sequence[UAVState], t: float, t_collide: float, t_maneuver: float,
               threat: Threat) -> list[Event]:
        """Replan ``u`` for a conflict with ``threat`` detected at ``t`` (``T_c``, ``T_m``)."""
        cause = threat.label
        cfg = self.settings.config
        events: list[Event] = []
        unavoidable = t_maneuver <= 0.0
        if unavoidable:
            u.unavoidable += 1
            detail = f"{cause}: T_m = {t_maneuver:.2f} s <= 0, too close to turn or climb away; best-effort replan"
            if self.settings.turn_radius is not None:
                detail += "; " + self._classify(u, threat)
            events.append(Event(t, u.idx, EventKind.UNAVOIDABLE, detail, t_collide=t_collide, t_maneuver=t_maneuver))
            flyable = self.settings.turn_radius is not None
            flown = self._fly_fallback(u, uavs, t, threat, t_collide, t_maneuver) if flyable else None
            if flown is not None:
                events[-1] = replace(events[-1], detail=events[-1].detail.replace("best-effort replan", flown[0]))
                return events + flown[1]
        budget_s = cfg.min_budget_s if unavoidable else min(t_maneuver, self.settings.max_replan_s)
        if self.settings.turn_radius is not None and not unavoidable:
            budget_s = self._fallback_budget(u, uavs, t, budget_s)
        timing = {"t_collide": t_collide, "t_maneuver": t_maneuver, "budget_s": budget_s}
        pred = self.predict(u, t, budget_s)
        if pred is None:
            events.append(Event(t, u.idx, EventKind.REPLAN_FAILED,
                                f"{cause}: the UAV reaches its goal before a new path could be used", **timing))
            return events
        return events + self._replan_from(u, uavs, t, pred, cause, unavoidable, timing)

    def _fly_fallback(self, u: UAVState, uavs: Sequence[UAVState], t: float, threat: Threat, t_collide: float,
                      t_maneuver: float) -> tuple[str, list[Event]] | None:
        """An unavoidable situation of a flyable mission, recorded: the UAV flies its held
        fallback if still valid (a flyable UAV always holds one; one checked against the
        obstacles alone is not flown when the threat is another UAV), else a last-resort
        one (:meth:`_last_resort`). Returns the event note and events, or None when neither
        is feasible (a best-effort replan follows)."""
        timing = {"t_collide": t_collide, "t_maneuver": t_maneuver, "budget_s": 0.0}
        record = self._unavoidable(u, uavs, t, threat, t_collide, t_maneuver, True)
        held = u.held
        if self._held_valid(u, uavs, t) and held.path is not None and (held.against_uavs or not threat.is_uav):
            u.unavoidable_log.append(record)
            return "flies its held fallback", self._commit(u, t, u.held, f"{threat.label}: T_m <= 0", timing)
        last = self._last_resort(u, uavs, t, threat, f"{threat.label}: T_m <= 0, no fallback held", timing)
        u.unavoidable_log.append(replace(record, flies_fallback=bool(last)))
        return ("flies a last-resort fallback", last) if last else None

    @property
    def _turn_away_m(self) -> float:
        """The distance a UAV needs to turn away from an obstacle: ``2 R + clearance``."""
        return 2.0 * self.settings.maneuver_radius + self.settings.clearance

    def _classify(self, u: UAVState, threat: Threat) -> str:
        """An unavoidable situation of a flyable mission: *forced* when the obstacle was
        first sensed closer than the UAV needs to turn away (``2 R + clearance``), else
        a *defect* (counted, with its reason). Returns the text for the event."""
        need = self._turn_away_m
        seen = u.first_seen.get(threat)
        if seen is not None and seen < need:
            u.forced += 1
            return f"forced: it appeared {seen:.1f} m away, closer than 2R + clearance = {need:.1f} m"
        u.defects += 1
        if seen is not None:
            why = (f"sensed {seen:.1f} m away (>= 2R + clearance = {need:.1f} m), "
                   "the replans since did not get clear of it")
        elif threat.is_uav:
            why = "another UAV's plan or flight came this close (deconfliction by priority did not keep it away)"
        else:
            why = "the guidance's flight of the adopted path would touch a known obstacle"
        return f"defect: {why}"

    def _unavoidable(self, u: UAVState, uavs: Sequence[UAVState], t: float, threat: Threat, t_collide: float,
                     t_maneuver: float, flies_fallback: bool) -> Unavoidable:
        """The record of an unavoidable situation: the facts that explain it (:mod:`.unavoidable`),
        read from the paths flown where the conflict lies (at ``t + t_collide``): a pending
        path explains it only from its hand-over on."""
        seen = u.first_seen.get(threat)
        at = t + t_collide if math.isfinite(t_collide) and t_collide > 0.0 else t
        basis = u.basis_at(at)
        other = next((o for o in uavs if o.idx == threat.index), None) if threat.is_uav else None
        other_basis = other.basis_at(at) if other is not None else None
        other_t = other_basis.t if other_basis is not None else math.nan
        plan_t = basis.t if basis is not None else math.nan
        clearance = basis.clearance if basis is not None else math.nan
        mech = mechanism_of(threat, forced=seen is not None and seen < self._turn_away_m, seen=seen is not None,
                            ignored=basis is not None and threat in basis.ignored, plan_t=plan_t, other_plan_t=other_t,
                            reduced=(basis is not None and not basis.fallback
                                     and basis.clearance < self.settings.clearance - 1e-9),
                            fallback=basis is not None and basis.fallback)
        return Unavoidable(t, u.idx, threat, t_collide, t_maneuver, mech, flies_fallback,
                           math.nan if seen is None else float(seen), plan_t, clearance, other_t)

    def _pose(self, u: UAVState, uavs: Sequence[UAVState], t: float, pred: Prediction,
              ) -> tuple[float | None, list, list, int]:
        """The replan's moving boxes and clearance: the full clearance, or a narrower one
        (then none) when the maneuver point is within it of an obstacle.

        Returns (clearance or None if even 0 fails, moving boxes, the hazards dropped, free waypoints)."""
        sc, st = self.scenario, self.settings
        cfg = st.config
        start = pred.tail[0]
        n = int(min(max(len(pred.tail) - 2, cfg.min_replan_waypoints), sc.n_waypoints))
        items = known_moving(u, sc) + other_uavs(u, uavs, t, sc, st)
        kept, dropped = drop_containing(items, start, pred.t_apply, st.clearance, sc.speed)
        moving = [h.timed for h in kept]
        for clr in (st.clearance, cfg.check_fraction * st.clearance, 0.0):
            try:
                self._problem(u, start, n, clr, moving, pred.t_apply, pred.heading)
            except ValueError:
                continue
            return clr, moving, dropped, n
        return None, moving, dropped, n

    def _attempts(self, n: int, clr0: float, unavoidable: bool) -> tuple[tuple[float, int], ...]:
        """(clearance factor, free waypoints) of a replan's attempts."""
        if unavoidable or clr0 <= 0:
            return ((1.0, n),)
        # the plan, then: the full number of waypoints (too few may be left to get
        # around), a narrower clearance (a narrow passage), a wider one (corners the
        # guidance flies wide), never over the budget
        N = self.scenario.n_waypoints
        return ((1.0, n),) + (((1.0, N),) if n < N else ()) + ((self.settings.config.check_fraction, n), (1.5, n))

    def resume(self, u: UAVState, uavs: Sequence[UAVState], t: float) -> list[Event]:
        """From the fallback, try again to plan to the goal (budget ``resume_budget_s``,
        doubled after each failed attempt up to ``max_replan_s``; no warm start: the
        loiter is no route); the UAV keeps loitering unless the new path is feasible and
        flown clear."""
        budget_s = min(self.settings.config.resume_budget_s * 2.0 ** min(u.resume_failures, 10),
                       self.settings.max_replan_s)
        u.busy_until = t + budget_s
        pred = self.predict(u, t, budget_s)
        if pred is None:
            return []
        timing = {"t_collide": math.nan, "t_maneuver": math.nan, "budget_s": budget_s}
        return self._replan_from(u, uavs, t, pred, "resume from the fallback", False, timing, resuming=True)

    def _replan_from(self, u: UAVState, uavs: Sequence[UAVState], t: float, pred: Prediction, cause: str,
                     unavoidable: bool, timing: dict, *, resuming: bool = False) -> list[Event]:
        """Plan ``u`` from the predicted state ``pred`` and act on the result: adopt it, fly
        the fallback instead (no replan flown clear), or, ``resuming`` from the fallback,
        keep loitering (climbing after repeated failures)."""
        start = pred.tail[0]
        clr0, moving, dropped, n = self._pose(u, uavs, t, pred)
        ignored = frozenset(h.threat for h in dropped)
        if clr0 is None and resuming:
            return []
        if clr0 is None:
            u.replans.append({"t": t, "budget_s": timing["budget_s"], "feasible": False, "cause": cause})
            return [Event(t, u.idx, EventKind.REPLAN_FAILED,
                          f"{cause}: the maneuver point {np.round(start, 1).tolist()} is inside an obstacle",
                          **timing)]
        s = self._solve_from(u, pred, clr0, moving, n, timing["budget_s"], unavoidable, resuming)
        res = s.result
        clean = self._flown_clear(u, uavs, pred, s)
        if resuming and not clean:
            return self._resume_failed(u, uavs, t, pred, s, moving, ignored, cause, timing)
        if not clean and not resuming:
            why = f"{cause}: no replan " + ("flown clear" if res.feasible else "feasible")
            fb = self._take_fallback(u, uavs, t, pred, moving, ignored, why, timing)
            if fb:
                u.replans.append({"t": t, "budget_s": timing["budget_s"], "feasible": False, "cause": cause})
                return [Event(t, u.idx, EventKind.REPLAN_FAILED,
                              f"{why} ({res.status.value}, {res.evaluations} evaluations)",
                              planner_s=s.wall_s, cost=res.cost, **timing)] + fb
        adopt, note = self._adopt(u, s, pred, unavoidable)
        u.replans.append({"t": t, "budget_s": timing["budget_s"], "feasible": bool(res.feasible), "cause": cause,
                          "t_collide": timing["t_collide"], "t_maneuver": timing["t_maneuver"], "planner_s": s.wall_s,
                          "cost": res.cost})
        kind = EventKind.REPLAN if res.feasible and adopt else EventKind.REPLAN_FAILED
        detail = (f"{cause}; new path from {np.round(start, 1).tolist()} with {s.problem.n_waypoints} free waypoints, "
                  f"{res.status.value}, {res.evaluations} evaluations")
        if dropped:
            detail += f"; {len(dropped)} moving boxes already containing the maneuver point ignored"
        if clr0 < self.settings.clearance:
            detail += f"; the maneuver point is within the clearance of an obstacle, planned with {clr0:.1f} m"
        if adopt:
            self._hand_over(u, t, pred, s, kind, ignored)
        return [Event(t, u.idx, kind, detail + note, planner_s=s.wall_s, cost=res.cost, **timing)]

    def improve(self, u: UAVState, uavs: Sequence[UAVState], t: float) -> list[Event]:
        """``improve_flight``: replan ``u``, whose adopted path flies closer than the standoff
        to a known obstacle (``u.flight_margin``), with ``resume_budget_s``; the new path is
        adopted only when flown clear (:meth:`_flown_clear`) and farther from the obstacles
        than the current one. One attempt per budget (``u.improve_at``)."""
        budget_s = self.settings.config.resume_budget_s
        u.improve_at = t + budget_s
        pred = self.predict(u, t, budget_s)
        if pred is None:
            return []
        clr0, moving, dropped, n = self._pose(u, uavs, t, pred)
        if clr0 is None:
            return []
        s = self._solve_from(u, pred, clr0, moving, n, budget_s, False, False)
        if not (self._flown_clear(u, uavs, pred, s) and s.flight.margin > u.flight_margin):
            return []
        before = u.flight_margin
        u.flight_contact = flight_contact(s.flight, pred.t_apply)
        u.flight_margin = s.flight.margin
        self._hand_over(u, t, pred, s, EventKind.REPLAN, frozenset(h.threat for h in dropped))
        res = s.result
        timing = {"t_collide": math.nan, "t_maneuver": math.nan, "budget_s": budget_s}
        u.replans.append({"t": t, "budget_s": budget_s, "feasible": True, "cause": "improve", "planner_s": s.wall_s,
                          "cost": res.cost, **{k: timing[k] for k in ("t_collide", "t_maneuver")}})
        detail = (f"improve: the adopted path flies {before:.2f} m from a known obstacle, under the standoff: "
                  f"new path from {np.round(pred.tail[0], 1).tolist()} flown {s.flight.margin:.2f} m clear "
                  f"({res.status.value}, {res.evaluations} evaluations)")
        return [Event(t, u.idx, EventKind.REPLAN, detail, planner_s=s.wall_s, cost=res.cost, **timing)]

    @staticmethod
    def _follower_from(pred: Prediction, path: np.ndarray) -> PathFollower:
        """A copy of the predicted follower set to fly ``path`` from the predicted state."""
        f = copy.deepcopy(pred.follower)
        f.set_path(path)
        return f

    def _solve_from(self, u: UAVState, pred: Prediction, clr0: float, moving: list, n: int, budget_s: float,
                    unavoidable: bool, resuming: bool) -> _Solved:
        """The flight-checked solve of a replan from ``pred`` at clearance ``clr0`` (its attempts;
        from the fallback, a last one at the tracking bound plus one step)."""
        start = pred.tail[0]

        def make_problem(c: float, n_free: int) -> Problem:
            return self._problem(u, start, n_free, clr0 * c, moving, pred.t_apply, pred.heading)

        attempts = self._attempts(n, clr0, unavoidable)
        if resuming:
            # boxed in on the fallback (pop-ups closed the way): a last attempt with only the
            # tracking bound and one step of clearance, still never a path known to collide
            floor = self.settings.tracking_bound + self.scenario.speed * self.settings.config.dt
            attempts += ((min(1.0, floor / clr0) if clr0 > 0 else 1.0, n),)
        # warm start from the rest of the current path, when it still leads to the goal (not a loiter)
        warm = len(pred.tail) >= 2 and not resuming and np.allclose(pred.tail[-1], u.goal, atol=1e-6)
        s = self.solve_checked(u, lambda path: self._follower_from(pred, path), make_problem, budget_s,
                               initial=pred.tail if warm else None, attempts=attempts)
        self.planner_wall += s.wall_s
        return s

    def _flown_clear(self, u: UAVState, uavs: Sequence[UAVState], pred: Prediction, s: _Solved) -> bool:
        """Whether a replan is flown clear: feasible, its flight keeping the standoff (the
        distance a flyable mission's clearance was derived for; a polyline one must not
        touch), and, flyable, with a fallback the UAV can hold on it."""
        res = s.result
        need = self.settings.good_flight if self.settings.turn_radius is not None else 0.0
        clean = bool(res.feasible) and s.flight.margin > need
        if clean and self.settings.turn_radius is not None:
            # a flyable UAV never takes a path on which it could not hold a fallback
            f = self._follower_from(pred, np.array(res.path, dtype=float))
            clean = self._search_held(u, uavs, pred.t_apply, -math.inf, follower=f) is not None
        return clean

    def _resume_failed(self, u: UAVState, uavs: Sequence[UAVState], t: float, pred: Prediction, s: _Solved,
                       moving: list, ignored: frozenset, cause: str, timing: dict) -> list[Event]:
        """A resume from the fallback found no clear path: the UAV keeps loitering, and after
        :data:`CLIMB_AFTER` failures from a level loiter takes a climbing one."""
        res = s.result
        u.resume_failures += 1
        ev = [Event(t, u.idx, EventKind.FALLBACK,
                    f"{cause}: no clear path yet ({res.status.value}); keeps its fallback",
                    planner_s=s.wall_s, cost=res.cost, **timing)]
        if u.resume_failures >= CLIMB_AFTER and not getattr(u.fallback_kind, "climb", True):
            # boxed in at this altitude: climb over what surrounds it while it replans
            why = f"{cause}: {u.resume_failures} attempts failed"
            ev += self._take_fallback(u, uavs, t, pred, moving, ignored, why, timing, CLIMBING_FIRST)
        # not a replan of a conflict: ``fallback`` events (the summary's replans stay those of conflicts)
        return ev

    def _hand_over(self, u: UAVState, t: float, pred: Prediction, s: _Solved, kind: EventKind,
                   ignored: frozenset) -> None:
        """Queue an adopted replan for the guidance at the end of its planning."""
        new = np.array(s.result.path, dtype=float)
        # a later pending path was planned from a state this one changes: superseded
        u.pending = [p for p in u.pending if p.t_apply < pred.t_apply - 1e-9]
        flown = s.problem.flown(new)
        basis = PlanBasis(t, float(s.problem.clearance), ignored)
        u.pending.append(Pending(pred.t_apply, new, pred.times, pred.points,
                                 None if flown is None else flown.densify(ARC_TOL), basis=basis))
        self.plans.append({"uav": u.idx, "t": t, "kind": kind.value, "path": new.copy(), "start": pred.tail[0].copy()})

    def _adopt(self, u: UAVState, s: _Solved, pred: Prediction, unavoidable: bool) -> tuple[bool, str]:
        """Whether the new path is taken, and the note of the choice.

        A feasible path is taken (a best-effort one in an unavoidable situation too);
        when the guidance would fly it into a known obstacle, or it is best-effort, it is
        taken only if it flies better than the current path (touching later if both
        touch; the contact stays a conflict)."""
        note = s.note
        adopt = bool(s.result.feasible) or unavoidable
        flight = s.flight
        if adopt and not s.result.feasible:
            # a best-effort path was never flown by the attempts (Flight(-1)): fly it now, so
            # that it is compared as flown and a contact it would make stays a conflict
            f = copy.deepcopy(pred.follower)
            f.set_path(np.array(s.result.path, dtype=float))
            flight = self.flight(u, f)
        if adopt and (flight.margin <= 0.0 or unavoidable):
            current = self.flight(u, copy.deepcopy(pred.follower))
            if not better_flight(flight, current):
                adopt = False
                note += ("; " + ("no contact" if current.margin > 0 else f"contact {current.t_contact:.1f} s")
                         + " flying the current path: the current path is kept")
        if adopt:
            u.flight_contact = flight_contact(flight, pred.t_apply)
            u.flight_margin = flight.margin
        return adopt, note


def _attempts_note(tried: list[str], res: PlanResult, problem: Problem, flight: Flight, good: float) -> str:
    """The event note of a flight-checked solve: the attempts tried and the flight check's verdict."""
    note = ""
    if tried:
        note = "; first attempt not good enough, tried " + "; ".join(tried)
        if res.feasible:
            note += f"; kept clearance {problem.clearance:.1f} m with {problem.n_waypoints} free waypoints"
    if res.feasible and flight.margin < good:
        note += (f"; flight check: the guidance would pass {flight.margin:.1f} m from an obstacle" if flight.margin > 0
                 else f"; flight check: the guidance would touch an obstacle {flight.t_contact:.1f} s into the path")
    return note
