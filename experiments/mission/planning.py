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
from planners import Budget, PlanResult, Problem

from .config import Clock
from .conflicts import known_moving, other_uavs
from .events import Event, EventKind
from .flight import Flight, better_candidate, better_flight, fly, flight_contact
from .fallback import FALLBACK_KINDS, FallbackKind, loiter_path
from .geometry import ARC_TOL, dedupe
from .obstacles import Threat, drop_containing, known_world, shrunk
from .state import Held, Pending, PlanBasis, UAVState
from .unavoidable import Unavoidable, mechanism_of

if TYPE_CHECKING:
    from ..scenarios import Scenario
    from .config import MissionSettings, PlannerFactory

__all__ = ["Planning", "Prediction", "initial_heading"]


def initial_heading(u: UAVState) -> float:
    """A UAV's heading at the base (rad, the guidance's ``psi``): toward its goal.

    The scenarios give no heading; a UAV launched toward its goal is the natural
    assumption, and the first turn of its flyable plan starts from it.
    """
    d = np.asarray(u.goal, dtype=float) - np.asarray(u.start, dtype=float)
    return math.atan2(float(d[1]), float(d[0]))

#: Failed attempts to leave a level fallback after which the UAV takes a climbing one.
_CLIMB_AFTER = 2
#: The fallback kinds with the climbing ones first.
_CLIMBING_FIRST = tuple(k for k in FALLBACK_KINDS if k.climb) + tuple(k for k in FALLBACK_KINDS if not k.climb)

#: ``make_problem(clearance factor, free waypoints) -> Problem``
ProblemMaker = Callable[[float, int], Problem]
#: ``follower_for(path) -> PathFollower`` positioned where the path will be flown from
FollowerMaker = Callable[[np.ndarray], PathFollower]


@dataclass(frozen=True, eq=False)
class Prediction:
    """Where a UAV will be when a planning ends (flown with a copy of its follower)."""

    t_apply: float
    tail: np.ndarray  # remaining path from there
    times: np.ndarray
    points: np.ndarray
    follower: PathFollower

    @property
    def heading(self) -> float | None:
        """The predicted heading (rad) for a flyable follower, else None (polylines ignore it)."""
        return None if self.follower.turn_radius is None else float(self.follower.state[3])


@dataclass(frozen=True, eq=False)
class _Solved:
    result: PlanResult
    problem: Problem
    wall_s: float
    note: str
    flight: Flight


@dataclass(eq=False)
class Planning:
    """The planner side of a mission: seeds, budgets, the flight check, initial plans and replans.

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
        ss = np.random.SeedSequence([self.seed, u.idx, u.n_plans])
        u.n_plans += 1
        return int(ss.generate_state(1)[0])

    def _budget(self, seconds: float) -> Budget:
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
        return Problem(
            shrunk(world, st.tracking_bound, start, u.goal), start, u.goal, n_waypoints=n, cost=sc.cost,
            clearance=clearance, moving=tuple(moving), t_start=t_start, speed=sc.speed, max_turn=st.max_turn,
            max_slope=st.max_slope, turn_radius=st.turn_radius, start_heading=heading,
        )

    def new_follower(self, path: np.ndarray, state: np.ndarray) -> PathFollower:
        """A follower of ``path`` from ``state`` (the flyable tracker with the mission's ``R``, or the polyline law)."""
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
        then launched along its plan's first segment (as in the polyline mission).
        """
        st = self.settings
        heading = initial_heading(u) if st.turn_radius is not None else None
        s, follower_for, others = self._initial_solve(u, uavs, heading)
        note = ""
        if heading is not None and not s.result.feasible:
            wall = s.wall_s
            s, follower_for, others = self._initial_solve(u, uavs, None)
            s = replace(s, wall_s=s.wall_s + wall)
            note = "; no feasible path from the heading toward the goal: launched along the first segment of its plan"
        self.planner_wall += s.wall_s
        u.flight_contact = flight_contact(s.flight, 0.0)
        u.path = np.array(s.result.path, dtype=float)
        u.follower = follower_for(u.path)
        u.basis = PlanBasis(0.0, float(s.problem.clearance))
        self.plans.append({"uav": u.idx, "t": 0.0, "kind": EventKind.PLAN.value, "path": u.path.copy()})
        detail = (f"initial plan at the base ({s.result.status.value}, {s.result.evaluations} evaluations, "
                  f"{len(others)} timed boxes of other UAVs){s.note}{note}")
        return [Event(0.0, u.idx, EventKind.PLAN, detail, budget_s=st.config.initial_budget_s, planner_s=s.wall_s,
                      cost=s.result.cost)]

    def _initial_solve(self, u: UAVState, uavs: Sequence[UAVState], heading: float | None):
        """The flight-checked plan at the base from ``heading`` (None: lined up with the first segment)."""
        sc, st = self.scenario, self.settings
        others = [h.timed for h in other_uavs(u, uavs, 0.0, sc, st, initial=True)]

        def make_problem(factor: float, n: int) -> Problem:
            return self._problem(u, u.start, n, factor * st.clearance, others, 0.0, heading)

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
        fallback if still valid (a flyable UAV always holds one), else a last-resort one
        (:meth:`_last_resort`). Returns the event note and events, or None when neither
        is feasible (a best-effort replan follows)."""
        timing = {"t_collide": t_collide, "t_maneuver": t_maneuver, "budget_s": 0.0}
        record = self._unavoidable(u, uavs, t, threat, t_collide, t_maneuver, True)
        if self._held_valid(u, uavs, t) and u.held.path is not None:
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
            why = f"sensed {seen:.1f} m away (>= 2R + clearance = {need:.1f} m), the replans since did not get clear of it"
        elif threat.is_uav:
            why = "another UAV's plan or flight came this close (deconfliction by priority did not keep it away)"
        else:
            why = "the guidance's flight of the adopted path would touch a known obstacle"
        return f"defect: {why}"

    def _unavoidable(self, u: UAVState, uavs: Sequence[UAVState], t: float, threat: Threat, t_collide: float,
                     t_maneuver: float, flies_fallback: bool) -> Unavoidable:
        """The record of an unavoidable situation: the facts that explain it (:mod:`.unavoidable`)."""
        seen = u.first_seen.get(threat)
        basis = u.basis
        other = next((o for o in uavs if o.idx == threat.index), None) if threat.is_uav else None
        other_t = other.basis.t if other is not None and other.basis is not None else math.nan
        plan_t = basis.t if basis is not None else math.nan
        clearance = basis.clearance if basis is not None else math.nan
        mech = mechanism_of(threat, forced=seen is not None and seen < self._turn_away_m, seen=seen is not None,
                            ignored=basis is not None and threat in basis.ignored, plan_t=plan_t, other_plan_t=other_t,
                            reduced=basis is not None and not basis.fallback and basis.clearance < self.settings.clearance - 1e-9,
                            fallback=basis is not None and basis.fallback)
        return Unavoidable(t, u.idx, threat, t_collide, t_maneuver, mech, flies_fallback,
                           math.nan if seen is None else float(seen), plan_t, clearance, other_t)

    def _pose(self, u: UAVState, uavs: Sequence[UAVState], t: float, pred: Prediction) -> tuple[float | None, list, list, int]:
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

    # -- contingency (flyable missions) ------------------------------------------------------
    def _fallback_budget(self, u: UAVState, uavs: Sequence[UAVState], t: float, budget_s: float) -> float:
        """The longest budget, at most ``budget_s``, at whose end ``u`` still has a feasible
        fallback (tried back in steps of ``check_period``): if the replan fails, the UAV
        can still fly it. ``budget_s`` itself when no point has one (the replan is then
        the only way out, and its result is taken as before)."""
        cfg = self.settings.config
        b = budget_s
        while b >= cfg.min_budget_s - 1e-12:
            pred = self.predict(u, t, b)
            if pred is None:
                return budget_s
            if self.fallback(u, pred, self._pose(u, uavs, t, pred)[1]) is not None:
                return b
            b -= cfg.check_period
        return budget_s

    def fallback(self, u: UAVState, pred: Prediction, moving: Sequence, kinds: Sequence[FallbackKind] = FALLBACK_KINDS,
                 ) -> tuple[np.ndarray, FallbackKind] | None:
        """:meth:`fallback_from` the predicted state ``pred``."""
        return self.fallback_from(u, pred.tail[0], float(pred.follower.state[3]), pred.t_apply, moving, kinds)

    def fallback_from(self, u: UAVState, start: np.ndarray, heading: float, t_start: float, moving: Sequence,
                      kinds: Sequence[FallbackKind] = FALLBACK_KINDS, clearance: float | None = None,
                      ) -> tuple[np.ndarray, FallbackKind] | None:
        """The fallback from ``start`` (heading ``heading``, at ``t_start``) that is feasible
        in what ``u`` knows and keeps the most room (:mod:`experiments.mission.fallback`),
        or None (none of ``kinds`` is feasible, or the mission flies polylines).

        Each candidate is checked like any plan (time-aware, against the known boxes and
        ``moving``) with ``clearance`` (default :attr:`MissionSettings.fallback_clearance`); the kinds of the first
        one's group (level or climbing) are tried first, the others only when none of those
        is feasible. Among the feasible ones of a group the one whose flown circle is
        farthest from the known boxes is taken (ties: the order of ``kinds``).
        """
        st = self.settings
        if st.turn_radius is None:
            return None
        known = known_world(self.scenario.world, u.known_popups)
        world = shrunk(known, st.tracking_bound, start)
        boxes = known.box_array
        groups = [[k for k in kinds if k.climb == c] for c in (kinds[0].climb, not kinds[0].climb)]
        for group in groups:
            best: tuple[float, np.ndarray, FallbackKind] | None = None
            for kind in group:
                path = self._fallback_path(start, heading, kind)
                try:
                    pr = Problem(world, start, path[-1], n_waypoints=len(path) - 2, cost=self.scenario.cost,
                                 clearance=st.fallback_clearance if clearance is None else clearance,
                                 moving=tuple(moving), t_start=t_start,
                                 speed=self.scenario.speed, max_slope=st.max_slope, turn_radius=st.turn_radius,
                                 start_heading=heading)
                except ValueError:
                    return None  # the maneuver point itself is within the fallback clearance of an obstacle
                if float(pr.evaluate(path[None])[1][0]) != 0.0:
                    continue
                room = self._room(path, heading, boxes)
                if best is None or room > best[0]:
                    best = (room, path, kind)
            if best is not None:
                return best[1], best[2]
        return None

    def _fallback_path(self, start: np.ndarray, heading: float, kind: FallbackKind) -> np.ndarray:
        st = self.settings
        climb = 0.5 * st.max_slope if kind.climb and st.max_slope is not None else 0.0
        return loiter_path(start, heading, st.turn_radius, kind.side, st.config.fallback_laps, climb)

    def _room(self, path: np.ndarray, heading: float, boxes: np.ndarray) -> float:
        """Smallest distance (m) of a fallback's flown geometry (first lap) to ``boxes``, capped at twice the clearance."""
        cap = 2.0 * self.settings.clearance
        if boxes.shape[0] == 0:
            return cap
        from planners.flyable import flyable_path

        pts = flyable_path(path[:6], self.settings.turn_radius, heading).densify(2.0)
        d = np.maximum(0.0, np.maximum(boxes[None, :, :3] - pts[:, None, :], pts[:, None, :] - boxes[None, :, 3:]))
        return min(cap, float(np.sqrt((d * d).sum(axis=2)).min()))

    # -- the held fallback ----------------------------------------------------------------------
    def _flight_ahead(self, u: UAVState, t: float, lead: float, follower: PathFollower | None = None,
                      ) -> tuple[np.ndarray, np.ndarray, np.ndarray, bool]:
        """``u``'s flight for ``lead`` seconds from ``t`` (its current path, the pending ones as
        they take effect), flown with a copy of its follower (or ``follower``, consumed, with
        no pending path): times (n,), positions (n, 3), headings (n,), and whether it reaches
        its goal first (the arrays then end there)."""
        dt = self.settings.config.dt
        f = copy.deepcopy(u.follower) if follower is None else follower
        pend = list(u.pending) if follower is None else []
        n_steps = max(1, int(math.ceil(lead / dt - 1e-9)))
        ts, pts, psis = [t], [np.asarray(f.state, dtype=float)[:3].copy()], [float(f.state[3])]
        tk = t
        for _ in range(n_steps):
            if f.done:
                break
            f.step(dt)
            tk += dt
            s = np.asarray(f.state, dtype=float)
            ts.append(tk)
            pts.append(s[:3].copy())
            psis.append(float(s[3]))
            while pend and pend[0].t_apply <= tk + 1e-9:
                f.set_path(pend.pop(0).path)
        return np.array(ts), np.array(pts), np.array(psis), bool(f.done)

    def _clear_prefix(self, u: UAVState, pts: np.ndarray, standoff: float | None = None) -> np.ndarray:
        """For each point of a flight, whether the flight up to it keeps the standoff (default
        :attr:`MissionSettings.good_flight`) from the boxes ``u`` knows."""
        boxes = known_world(self.scenario.world, u.known_popups).box_array
        if boxes.shape[0] == 0:
            return np.ones(len(pts), dtype=bool)
        d = np.maximum(0.0, np.maximum(boxes[None, :, :3] - pts[:, None, :], pts[:, None, :] - boxes[None, :, 3:]))
        ok = np.sqrt((d * d).sum(axis=2)).min(axis=1) >= (self.settings.good_flight if standoff is None else standoff)
        return np.logical_and.accumulate(ok)

    def _prefix_clear(self, u: UAVState, pred: Prediction) -> bool:
        """Whether the predicted flight until ``pred`` keeps the standoff from the boxes ``u`` knows."""
        return bool(self._clear_prefix(u, pred.points)[-1])

    def _moving_at(self, u: UAVState, others: list, start: np.ndarray, t_start: float) -> tuple[list, frozenset]:
        """The timed boxes a fallback from ``start`` at ``t_start`` is checked against:
        the moving obstacles ``u`` knows and ``others`` (other UAVs), without those
        already containing the start; and the threats of those dropped."""
        kept, dropped = drop_containing(known_moving(u, self.scenario) + others, start, t_start, self.settings.clearance,
                                        self.scenario.speed)
        return [h.timed for h in kept], frozenset(h.threat for h in dropped)

    @property
    def _check_steps(self) -> int:
        """Simulation steps in a check period: the spacing of the branch points tried on a flight."""
        cfg = self.settings.config
        return max(1, int(round(cfg.check_period / cfg.dt)))

    @property
    def sensed_horizon_s(self) -> float:
        """How far ahead (s) a fallback still lies inside the sensed region: a loiter
        branching this far ahead stays within ``sensor_range - fallback_clearance`` of the
        UAV, so no pop-up sensed later (farther than the sensor range) can close it."""
        st, sc = self.settings, self.scenario
        cp = st.config.check_period
        room = sc.sensor_range - 2.0 * st.turn_radius - st.fallback_clearance
        return max(cp, math.floor(room / sc.speed / cp + 1e-9) * cp)

    def _search_held(self, u: UAVState, uavs: Sequence[UAVState], t: float, floor: float,
                     follower: PathFollower | None = None) -> Held | None:
        """The branch point later than ``floor`` on ``u``'s flight ahead (or ``follower``'s
        from ``t``) with a clear flight to it and a feasible fallback: the latest within
        :attr:`sensed_horizon_s`, else the latest within ``fallback_horizon_s`` (a stretch
        with no room for one is flown through), in steps of the check period;
        ``Held(path=None)`` when the flight reaches the goal clear within the first."""
        st = self.settings
        cfg = st.config
        near = self.sensed_horizon_s
        ts, pts, psis, arrived = self._flight_ahead(u, t, max(cfg.fallback_horizon_s, near), follower)
        ok = self._clear_prefix(u, pts)
        if arrived and ok[-1] and ts[-1] <= t + near + 1e-9:
            return Held(float(ts[-1]), None)
        others = other_uavs(u, uavs, t, self.scenario, st)
        every = self._check_steps
        last = ((len(ts) - 1) // every) * every
        k_near = min(last, int(round(near / cfg.dt)) // every * every)
        h = self._branch(u, others, ts, pts, psis, ok, range(k_near, 0, -every), floor)
        if h is None and arrived and ok[-1]:
            return Held(float(ts[-1]), None)  # the goal, reached clear, ends the flight
        if h is None:
            h = self._branch(u, others, ts, pts, psis, ok, range(last, k_near, -every), floor)
        return h

    def _branch(self, u: UAVState, others: list, ts, pts, psis, ok, indices, floor: float) -> Held | None:
        """The first of ``indices`` (later than ``floor``, flight clear up to it) with a feasible fallback."""
        for i in indices:
            if ts[i] <= floor + 1e-9:
                break
            if not ok[i]:
                continue
            moving, ignored = self._moving_at(u, others, pts[i], float(ts[i]))
            found = self.fallback_from(u, pts[i], float(psis[i]), float(ts[i]), moving)
            if found is not None:
                return Held(float(ts[i]), found[0], found[1], pts[i].copy(), float(psis[i]), ts[: i + 1], pts[: i + 1],
                            ignored)
        return None

    def _held_valid(self, u: UAVState, uavs: Sequence[UAVState], t: float) -> bool:
        """Whether the held fallback is still reachable (the flight still gets to its start,
        keeping the standoff) and feasible in what ``u`` knows now."""
        h = u.held
        if h is None or h.t_branch < t + 0.5 * self.settings.config.dt:
            return False
        ts, pts, psis, arrived = self._flight_ahead(u, t, h.t_branch - t)
        if not self._clear_prefix(u, pts)[-1]:
            return False
        if h.path is None:
            return arrived
        if arrived or abs(ts[-1] - h.t_branch) > 1e-6 or not np.allclose(pts[-1], h.start, atol=1e-6):
            return False
        others = other_uavs(u, uavs, t, self.scenario, self.settings)
        moving = self._moving_at(u, others, h.start, h.t_branch)[0]
        return self.fallback_from(u, h.start, h.heading, h.t_branch, moving, (h.kind,)) is not None

    def hold(self, u: UAVState, uavs: Sequence[UAVState], t: float) -> list[Event]:
        """Keep ``u`` holding a fallback feasible in what it knows (flyable missions; called at
        every check and after every detection, after the reaction to conflicts).

        The branch point is taken as late as possible on the flight ahead (at most
        ``fallback_horizon_s``, in steps of the check period; the goal when the flight gets
        there clear); when no point later than the held one has a feasible fallback, the
        held one is kept while it stays valid, and committed (handed to the guidance at its
        branch point) when the next check would come after it. When none is feasible (a
        pop-up sensed too close), the UAV holds nothing until one is found again (counted,
        event ``fallback``). With ``give_way``, a held fallback within the sensed horizon is
        kept (and committed) rather than one beyond it when other UAVs' plans, not the
        obstacles, take the room in between (:meth:`_gives_way`).
        """
        st = self.settings
        if st.turn_radius is None or (u.pending and u.pending[-1].fallback):
            return []
        cp = st.config.check_period
        floor = u.held.t_branch if u.held is not None else -math.inf
        h = self._search_held(u, uavs, t, floor)
        why = "no fallback further ahead on its flight"
        if h is not None and self._gives_way(u, uavs, t, h, floor):
            h, why = u.held, "other UAVs' plans take the room for a fallback on its flight ahead: gives way"
        elif h is None and self._held_valid(u, uavs, t):
            h = u.held
        elif h is None and floor > -math.inf:
            h = self._search_held(u, uavs, t, -math.inf)  # the held one is gone: any point ahead
        u.held = h
        if h is None:
            u.no_fallback += 1
            return [Event(t, u.idx, EventKind.FALLBACK, "no fallback feasible in what it knows on its flight ahead")]
        if h.path is not None and h.t_branch <= t + cp + 1e-9:
            return self._commit(u, t, h, why)
        return []

    def _gives_way(self, u: UAVState, uavs: Sequence[UAVState], t: float, found: Held, floor: float) -> bool:
        """Whether ``u`` keeps its held fallback rather than ``found`` (``give_way``): ``found``
        branches beyond the sensed horizon, the held one within it and still valid, and
        without the other UAVs' plans a fallback later than the held one would be feasible
        within the horizon (the room is taken by UAVs, which pass, not by obstacles)."""
        near = t + self.sensed_horizon_s + 1e-9
        h = u.held
        if not self.settings.config.give_way or found.path is None or found.t_branch <= near:
            return False
        if h is None or h.path is None or h.t_branch > near or not self._held_valid(u, uavs, t):
            return False
        ts, pts, psis, _ = self._flight_ahead(u, t, self.sensed_horizon_s)
        every = self._check_steps
        last = ((len(ts) - 1) // every) * every
        return self._branch(u, [], ts, pts, psis, self._clear_prefix(u, pts), range(last, 0, -every), floor) is not None

    def _commit(self, u: UAVState, t: float, h: Held, why: str, timing: dict | None = None,
                clearance: float | None = None) -> list[Event]:
        """Hand the held fallback ``h`` (checked with ``clearance``, default the fallback
        clearance) to the guidance at its branch point."""
        u.fallbacks += 1
        u.fallback_kind = h.kind
        clr = self.settings.fallback_clearance if clearance is None else clearance
        u.basis = PlanBasis(t, clr, h.ignored, fallback=True)
        u.pending = [p for p in u.pending if p.t_apply < h.t_branch - 1e-9]
        from planners.flyable import flyable_path

        flown = flyable_path(h.path, self.settings.turn_radius, h.heading).densify(ARC_TOL)
        u.pending.append(Pending(h.t_branch, h.path, h.times, h.points, flown, fallback=True))
        u.flight_contact = None
        self.plans.append({"uav": u.idx, "t": t, "kind": EventKind.FALLBACK.value, "path": h.path.copy(),
                           "start": h.start.copy()})
        timing = timing or {"t_collide": math.nan, "t_maneuver": math.nan, "budget_s": math.nan}
        return [Event(t, u.idx, EventKind.FALLBACK,
                      f"{why}: flies its fallback from {np.round(h.start, 1).tolist()} at t = {h.t_branch:.2f} s "
                      f"({h.kind.label}, R = {self.settings.turn_radius:.1f} m, feasible in what it knows"
                      + ("" if clearance is None else f" with {clr:.1f} m clearance") + ") and keeps replanning",
                      **timing)]

    def _last_resort(self, u: UAVState, uavs: Sequence[UAVState], t: float, threat: Threat, why: str, timing: dict,
                     ) -> list[Event]:
        """In an unavoidable situation (with ``threat``) without a held fallback: a fallback
        from the state after the shortest planning, checked with the fallback clearance,
        else with the emergency clearance (:attr:`MissionSettings.emergency_clearance`),
        the flight to it keeping the standoff (half the emergency clearance for the
        emergency one) from the known boxes; when the threat
        is an obstacle, else the one clear of the obstacles alone that intrudes least on
        the other UAVs' plans (:meth:`_least_intrusive`: a loss of separation, not a
        collision). Committed if one is feasible; nothing otherwise (the best-effort
        replan follows). A loiter that keeps less than the standoff is still a flight
        checked clear of every obstacle the UAV knows, where a best-effort path is one it
        knows to collide. Against another UAV's plan the obstacles-only loiter is not
        tried: the best-effort replan avoids the obstacles and that plan as well as it can."""
        st = self.settings
        pred = self.predict(u, t, st.config.min_budget_s)
        if pred is None:
            return []
        heading = float(pred.follower.state[3])
        moving, ignored = self._moving_at(u, other_uavs(u, uavs, t, self.scenario, st), pred.tail[0], pred.t_apply)
        for clr in (None, st.emergency_clearance):
            if not self._clear_prefix(u, pred.points, None if clr is None else 0.5 * clr)[-1]:
                continue
            found = self.fallback_from(u, pred.tail[0], heading, pred.t_apply, moving, clearance=clr)
            if found is not None:
                u.held = Held(pred.t_apply, found[0], found[1], pred.tail[0].copy(), heading, pred.times, pred.points,
                              ignored)
                return self._commit(u, t, u.held, why, timing, clr)
        found = None if threat.is_uav else self._least_intrusive(u, uavs, t, pred, heading)
        if found is not None:
            u.held = Held(pred.t_apply, found[0], found[1], pred.tail[0].copy(), heading, pred.times, pred.points, ignored)
            return self._commit(u, t, u.held, why + "; clear of the obstacles only, the other UAVs' plans intruded on",
                                timing, st.emergency_clearance)
        return []

    def _least_intrusive(self, u: UAVState, uavs: Sequence[UAVState], t: float, pred: Prediction, heading: float,
                         ) -> tuple[np.ndarray, FallbackKind] | None:
        """The fallback feasible against the obstacles alone (emergency clearance) that
        intrudes least on the other UAVs' plans (violation of their tubes), or None."""
        st, sc = self.settings, self.scenario
        start = pred.tail[0]
        obstacles = [h.timed for h in drop_containing(known_moving(u, sc), start, pred.t_apply, st.clearance, sc.speed)[0]]
        tubes = [h.timed for h in other_uavs(u, uavs, t, sc, st)]
        world = shrunk(known_world(sc.world, u.known_popups), st.tracking_bound, start)
        best = None
        for kind in FALLBACK_KINDS:
            if self.fallback_from(u, start, heading, pred.t_apply, obstacles, (kind,), st.emergency_clearance) is None:
                continue
            path = self._fallback_path(start, heading, kind)
            pr = Problem(world, start, path[-1], n_waypoints=len(path) - 2, cost=sc.cost, moving=tuple(tubes),
                         t_start=pred.t_apply, speed=sc.speed, turn_radius=st.turn_radius, start_heading=heading)
            v = float(pr.evaluate(path[None])[1][0])
            if best is None or v < best[0]:
                best = (v, path, kind)
        return None if best is None else (best[1], best[2])

    def _take_fallback(self, u: UAVState, uavs: Sequence[UAVState], t: float, pred: Prediction, moving: Sequence,
                       ignored: frozenset, why: str, timing: dict, kinds: Sequence[FallbackKind] = FALLBACK_KINDS,
                       ) -> list[Event]:
        """Hand ``u`` a fallback at the end of this planning if one is feasible there, else
        the held one (if still valid); nothing if neither. ``moving`` and ``ignored``: the
        replan's timed boxes and the threats it dropped."""
        found = self.fallback(u, pred, moving, kinds) if self._prefix_clear(u, pred) else None  # moving: the replan's
        if found is not None:
            h = Held(pred.t_apply, found[0], found[1], pred.tail[0].copy(), float(pred.follower.state[3]), pred.times,
                     pred.points, ignored)
        elif self._held_valid(u, uavs, t) and u.held.path is not None:
            h = u.held
        else:
            return []
        u.held = h
        return self._commit(u, t, h, why, timing)

    def continue_fallback(self, u: UAVState, uavs: Sequence[UAVState], t: float) -> np.ndarray:
        """The next laps of a fallback whose laps are flown: the same kind from the current
        state if feasible (a climbing helix goes on climbing), else a level loiter, else
        the same laps again."""
        pred = Prediction(t, np.vstack([u.pos, u.pos]), np.array([t]), u.pos[None].copy(), copy.deepcopy(u.follower))
        moving = self._pose(u, uavs, t, pred)[1]
        kinds = (u.fallback_kind,) + FALLBACK_KINDS if u.fallback_kind is not None else FALLBACK_KINDS
        found = self.fallback(u, pred, moving, kinds)
        if found is None:
            return u.path
        u.fallback_kind = found[1]
        return found[0]

    def resume(self, u: UAVState, uavs: Sequence[UAVState], t: float) -> list[Event]:
        """From the fallback, try again to plan to the goal (budget ``resume_budget_s``,
        doubled after each failed attempt up to ``max_replan_s``; no warm start: the
        loiter is no route); the UAV keeps loitering unless the new path is feasible and
        flown clear."""
        budget_s = min(self.settings.config.resume_budget_s * 2.0 ** min(u.resume_failures, 10), self.settings.max_replan_s)
        u.busy_until = t + budget_s
        pred = self.predict(u, t, budget_s)
        if pred is None:
            return []
        timing = {"t_collide": math.nan, "t_maneuver": math.nan, "budget_s": budget_s}
        return self._replan_from(u, uavs, t, pred, "resume from the fallback", False, timing, resuming=True)

    def _replan_from(self, u: UAVState, uavs: Sequence[UAVState], t: float, pred: Prediction, cause: str,
                     unavoidable: bool, timing: dict, *, resuming: bool = False) -> list[Event]:
        start = pred.tail[0]
        clr0, moving, dropped, n = self._pose(u, uavs, t, pred)
        ignored = frozenset(h.threat for h in dropped)
        if clr0 is None and resuming:
            return []
        if clr0 is None:
            u.replans.append({"t": t, "budget_s": timing["budget_s"], "feasible": False, "cause": cause})
            return [Event(t, u.idx, EventKind.REPLAN_FAILED,
                          f"{cause}: the maneuver point {np.round(start, 1).tolist()} is inside an obstacle", **timing)]

        def make_problem(c: float, n_free: int) -> Problem:
            return self._problem(u, start, n_free, clr0 * c, moving, pred.t_apply, pred.heading)

        def follower_for(path: np.ndarray) -> PathFollower:
            f = copy.deepcopy(pred.follower)
            f.set_path(path)
            return f

        attempts = self._attempts(n, clr0, unavoidable)
        if resuming:
            # boxed in on the fallback (pop-ups closed the way): a last attempt with only the
            # tracking bound and one step of clearance, still never a path known to collide
            floor = self.settings.tracking_bound + self.scenario.speed * self.settings.config.dt
            attempts += ((min(1.0, floor / clr0) if clr0 > 0 else 1.0, n),)
        # warm start from the rest of the current path, when it still leads to the goal (not a loiter)
        warm = len(pred.tail) >= 2 and not resuming and np.allclose(pred.tail[-1], u.goal, atol=1e-6)
        s = self.solve_checked(u, follower_for, make_problem, timing["budget_s"],
                               initial=pred.tail if warm else None, attempts=attempts)
        self.planner_wall += s.wall_s
        res = s.result
        # flown clear: a flyable mission's flight must keep the standoff (the distance its
        # clearance was derived for), a polyline one must not touch
        need = self.settings.good_flight if self.settings.turn_radius is not None else 0.0
        clean = bool(res.feasible) and s.flight.margin > need
        if clean and self.settings.turn_radius is not None:
            # a flyable UAV never takes a path on which it could not hold a fallback
            f = follower_for(np.array(res.path, dtype=float))
            clean = self._search_held(u, uavs, pred.t_apply, -math.inf, follower=f) is not None
        if resuming and not clean:
            u.resume_failures += 1
            ev = [Event(t, u.idx, EventKind.FALLBACK, f"{cause}: no clear path yet ({res.status.value}); keeps its fallback",
                        planner_s=s.wall_s, cost=res.cost, **timing)]
            if u.resume_failures >= _CLIMB_AFTER and not getattr(u.fallback_kind, "climb", True):
                # boxed in at this altitude: climb over what surrounds it while it replans
                ev += self._take_fallback(u, uavs, t, pred, moving, ignored, f"{cause}: {u.resume_failures} attempts failed",
                                          timing, _CLIMBING_FIRST)
            # not a replan of a conflict: ``fallback`` events (the summary's replans stay those of conflicts)
            return ev
        if not clean and not resuming:
            why = f"{cause}: no replan " + ("flown clear" if res.feasible else "feasible")
            fb = self._take_fallback(u, uavs, t, pred, moving, ignored, why, timing)
            if fb:
                u.replans.append({"t": t, "budget_s": timing["budget_s"], "feasible": False, "cause": cause})
                return [Event(t, u.idx, EventKind.REPLAN_FAILED, f"{why} ({res.status.value}, {res.evaluations} evaluations)",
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
            new = np.array(res.path, dtype=float)
            # a later pending path was planned from a state this one changes: superseded
            u.pending = [p for p in u.pending if p.t_apply < pred.t_apply - 1e-9]
            flown = s.problem.flown(new)
            u.basis = PlanBasis(t, float(s.problem.clearance), ignored)
            u.pending.append(Pending(pred.t_apply, new, pred.times, pred.points,
                                     None if flown is None else flown.densify(ARC_TOL)))
            self.plans.append({"uav": u.idx, "t": t, "kind": kind.value, "path": new.copy(), "start": start.copy()})
        return [Event(t, u.idx, kind, detail + note, planner_s=s.wall_s, cost=res.cost, **timing)]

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
        return adopt, note


def _attempts_note(tried: list[str], res: PlanResult, problem: Problem, flight: Flight, good: float) -> str:
    note = ""
    if tried:
        note = "; first attempt not good enough, tried " + "; ".join(tried)
        if res.feasible:
            note += f"; kept clearance {problem.clearance:.1f} m with {problem.n_waypoints} free waypoints"
    if res.feasible and flight.margin < good:
        note += (f"; flight check: the guidance would pass {flight.margin:.1f} m from an obstacle" if flight.margin > 0
                 else f"; flight check: the guidance would touch an obstacle {flight.t_contact:.1f} s into the path")
    return note
