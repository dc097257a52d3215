"""The contingency of a flyable mission: the fallback every flying UAV holds, and the one it
flies when nothing else is left.

A UAV holds a fallback feasible in what it knows (:mod:`.fallback`: a loiter circle, level
or climbing), re-checked at every check and after every detection, branching off its
flight as late as possible (:meth:`Contingency.hold`); it flies it when no replan is
feasible and flown clear, or when T_m <= 0 (:meth:`Contingency._commit`). When the other
UAVs' plans take the room of every loiter on its flight ahead, it holds the one clear of
the obstacles that intrudes least on those plans (a risk of a loss of separation, since a
higher-priority UAV does not plan around it, where a stretch entered without any fallback
may end in a collision); that one is not flown at T_m <= 0 against another UAV. When it holds
none in an unavoidable situation, a last-resort loiter with a narrower clearance, or clear
of the obstacles alone, is tried before a best-effort path (:meth:`Contingency._last_resort`).

:class:`Contingency` is the part of :class:`~experiments.mission.planning.Planning` that
does this; it uses the host's ``scenario``, ``settings`` and ``plans`` and its
``predict(u, t, budget_s)`` and ``_pose(u, uavs, t, pred)``.
"""

from __future__ import annotations

import copy
import math
from typing import TYPE_CHECKING, Sequence

import numpy as np

from guidance import PathFollower
from planners import Problem

from .conflicts import known_moving, other_uavs
from .events import Event, EventKind
from .fallback import FALLBACK_KINDS, FallbackKind, loiter_path
from .geometry import ARC_TOL
from .obstacles import Threat, drop_containing, known_world, shrunk
from .state import Held, Pending, PlanBasis, Prediction, UAVState

if TYPE_CHECKING:
    from ..scenarios import Scenario
    from .config import MissionSettings

__all__ = ["Contingency", "CLIMB_AFTER", "CLIMBING_FIRST"]

#: Failed attempts to leave a level fallback after which the UAV takes a climbing one.
CLIMB_AFTER = 2
#: The fallback kinds with the climbing ones first.
CLIMBING_FIRST = tuple(k for k in FALLBACK_KINDS if k.climb) + tuple(k for k in FALLBACK_KINDS if not k.climb)


class Contingency:
    """The fallbacks of a flyable mission's UAVs (module notes): held, committed, continued,
    and the last resort. A part of :class:`~experiments.mission.planning.Planning`."""

    scenario: "Scenario"
    settings: "MissionSettings"
    plans: list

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
        """The waypoints of a fallback of ``kind`` from ``start`` (climbing at half the slope limit)."""
        st = self.settings
        climb = 0.5 * st.max_slope if kind.climb and st.max_slope is not None else 0.0
        return loiter_path(start, heading, st.turn_radius, kind.side, st.config.fallback_laps, climb)

    def _room(self, path: np.ndarray, heading: float, boxes: np.ndarray) -> float:
        """Smallest distance (m) of a fallback's flown geometry (first lap) to ``boxes``,
        capped at twice the clearance."""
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
        kept, dropped = drop_containing(known_moving(u, self.scenario) + others, start, t_start,
                                        self.settings.clearance, self.scenario.speed)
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
                     follower: PathFollower | None = None, against_uavs: bool = True) -> Held | None:
        """The branch point later than ``floor`` on ``u``'s flight ahead (or ``follower``'s
        from ``t``) with a clear flight to it and a feasible fallback: the latest within
        :attr:`sensed_horizon_s`, else the latest within ``fallback_horizon_s`` (a stretch
        with no room for one is flown through), in steps of the check period;
        ``Held(path=None)`` when the flight reaches the goal clear within the first.
        Without ``against_uavs`` the fallbacks are checked against the obstacles alone (of
        those at a point, the one intruding least on the other UAVs' plans)."""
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
        h = self._branch(u, others, ts, pts, psis, ok, range(k_near, 0, -every), floor, against_uavs)
        if h is None and arrived and ok[-1]:
            return Held(float(ts[-1]), None)  # the goal, reached clear, ends the flight
        if h is None:
            h = self._branch(u, others, ts, pts, psis, ok, range(last, k_near, -every), floor, against_uavs)
        return h

    def _branch(self, u: UAVState, others: list, ts, pts, psis, ok, indices, floor: float,
                against_uavs: bool = True) -> Held | None:
        """The first of ``indices`` (later than ``floor``, flight clear up to it) with a fallback
        feasible against the known obstacles and ``others`` (the other UAVs' hazards); without
        ``against_uavs``, the one feasible against the obstacles alone that intrudes least on
        ``others``."""
        for i in indices:
            if ts[i] <= floor + 1e-9:
                break
            if not ok[i]:
                continue
            if against_uavs:
                moving, ignored = self._moving_at(u, others, pts[i], float(ts[i]))
                found = self.fallback_from(u, pts[i], float(psis[i]), float(ts[i]), moving)
            else:
                moving, ignored = self._moving_at(u, [], pts[i], float(ts[i]))
                found = self._least_intrusive(u, pts[i], float(psis[i]), float(ts[i]), moving, others,
                                              self.settings.fallback_clearance)
            if found is not None:
                return Held(float(ts[i]), found[0], found[1], pts[i].copy(), float(psis[i]), ts[: i + 1], pts[: i + 1],
                            ignored, against_uavs)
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
        others = other_uavs(u, uavs, t, self.scenario, self.settings) if h.against_uavs else []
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
        before = u.held
        h, why = self._hold_search(u, uavs, t, True)
        if h is None:
            h, why = self._hold_search(u, uavs, t, False)
        u.held = h
        if h is None:
            u.no_fallback += 1
            return [Event(t, u.idx, EventKind.FALLBACK, "no fallback feasible in what it knows on its flight ahead")]
        ev = []
        if not h.against_uavs and (before is None or before.against_uavs):
            ev.append(Event(t, u.idx, EventKind.FALLBACK, "no fallback clear of the other UAVs' plans on its flight "
                            f"ahead: holds one clear of the obstacles (at t = {h.t_branch:.2f} s)"))
        if h.path is not None and h.t_branch <= t + cp + 1e-9:
            return ev + self._commit(u, t, h, why)
        return ev

    def _hold_search(self, u: UAVState, uavs: Sequence[UAVState], t: float, against_uavs: bool,
                     ) -> tuple[Held | None, str]:
        """The fallback :meth:`hold` keeps, checked against the other UAVs' plans too or not:
        a later one than the held one of that kind, else the held one while valid, else one
        at any point ahead; and the note of its commitment."""
        held = u.held if u.held is not None and u.held.against_uavs == against_uavs else None
        floor = held.t_branch if held is not None else -math.inf
        h = self._search_held(u, uavs, t, floor, against_uavs=against_uavs)
        why = "no fallback further ahead on its flight"
        if h is not None and against_uavs and self._gives_way(u, uavs, t, h, floor):
            h, why = u.held, "other UAVs' plans take the room for a fallback on its flight ahead: gives way"
        elif h is None and held is not None and self._held_valid(u, uavs, t):
            h = held
        elif h is None and floor > -math.inf:
            h = self._search_held(u, uavs, t, -math.inf, against_uavs=against_uavs)  # the held one is gone
        if h is not None and not against_uavs:
            why += " (checked against the obstacles alone: none clear of the other UAVs' plans too)"
        return h, why

    def _gives_way(self, u: UAVState, uavs: Sequence[UAVState], t: float, found: Held, floor: float) -> bool:
        """Whether ``u`` keeps its held fallback rather than ``found`` (``give_way``): ``found``
        branches beyond the sensed horizon, the held one within it and still valid, and
        without the other UAVs' plans a fallback later than the held one would be feasible
        within the horizon (the room is taken by UAVs, which pass, not by obstacles)."""
        near = t + self.sensed_horizon_s + 1e-9
        h = u.held
        if not self.settings.config.give_way or found.path is None or found.t_branch <= near:
            return False
        if h is None or h.path is None or not h.against_uavs or h.t_branch > near or not self._held_valid(u, uavs, t):
            return False
        ts, pts, psis, _ = self._flight_ahead(u, t, self.sensed_horizon_s)
        every = self._check_steps
        last = ((len(ts) - 1) // every) * every
        ok = self._clear_prefix(u, pts)
        return self._branch(u, [], ts, pts, psis, ok, range(last, 0, -every), floor) is not None

    def _commit(self, u: UAVState, t: float, h: Held, why: str, timing: dict | None = None,
                clearance: float | None = None) -> list[Event]:
        """Hand the held fallback ``h`` (checked with ``clearance``, default the fallback
        clearance) to the guidance at its branch point."""
        u.fallbacks += 1
        u.fallback_kind = h.kind
        u.flight_margin = math.inf
        clr = self.settings.fallback_clearance if clearance is None else clearance
        basis = PlanBasis(t, clr, h.ignored, fallback=True)
        u.pending = [p for p in u.pending if p.t_apply < h.t_branch - 1e-9]
        from planners.flyable import flyable_path

        flown = flyable_path(h.path, self.settings.turn_radius, h.heading).densify(ARC_TOL)
        u.pending.append(Pending(h.t_branch, h.path, h.times, h.points, flown, fallback=True, basis=basis))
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
        emergency one) from the known boxes; else, when the threat is an obstacle, the one
        clear of the obstacles alone that intrudes least on the other UAVs' plans
        (:meth:`_least_intrusive`: a loss of separation, not a collision). Committed if one
        is feasible; nothing otherwise (the best-effort replan follows). A loiter that keeps
        less than the standoff is still a flight checked clear of every obstacle the UAV
        knows, where a best-effort path is one it knows to collide. Against another UAV's
        plan the obstacles-only loiter is not tried: the best-effort replan avoids the
        obstacles and that plan as well as it can."""
        st = self.settings
        pred = self.predict(u, t, st.config.min_budget_s)
        if pred is None:
            return []
        heading = float(pred.follower.state[3])
        moving, ignored = self._moving_at(u, other_uavs(u, uavs, t, self.scenario, st), pred.tail[0], pred.t_apply)
        found, clr, note = None, None, ""
        for clr in (None, st.emergency_clearance):
            if self._clear_prefix(u, pred.points, None if clr is None else 0.5 * clr)[-1]:
                found = self.fallback_from(u, pred.tail[0], heading, pred.t_apply, moving, clearance=clr)
            if found is not None:
                break
        if found is None and not threat.is_uav:
            kept = drop_containing(known_moving(u, self.scenario), pred.tail[0], pred.t_apply, st.clearance,
                                   self.scenario.speed)[0]
            found = self._least_intrusive(u, pred.tail[0], heading, pred.t_apply, [h.timed for h in kept],
                                          other_uavs(u, uavs, t, self.scenario, st), st.emergency_clearance)
            note = "; clear of the obstacles only, the other UAVs' plans intruded on"
        if found is None:
            return []
        u.held = _held_at(pred, found, ignored)
        return self._commit(u, t, u.held, why + note, timing, clr)

    def _least_intrusive(self, u: UAVState, start: np.ndarray, heading: float, t_start: float, obstacles: list,
                         others: list, clearance: float) -> tuple[np.ndarray, FallbackKind] | None:
        """The fallback from ``start`` feasible against the known boxes and the moving
        ``obstacles`` with ``clearance`` that intrudes least on the other UAVs' plans
        (``others``, their hazards: the violation of their tubes), or None."""
        st, sc = self.settings, self.scenario
        tubes = [h.timed for h in others]
        world = shrunk(known_world(sc.world, u.known_popups), st.tracking_bound, start)
        best = None
        for kind in FALLBACK_KINDS:
            if self.fallback_from(u, start, heading, t_start, obstacles, (kind,), clearance) is None:
                continue
            path = self._fallback_path(start, heading, kind)
            pr = Problem(world, start, path[-1], n_waypoints=len(path) - 2, cost=sc.cost, moving=tuple(tubes),
                         t_start=t_start, speed=sc.speed, turn_radius=st.turn_radius, start_heading=heading)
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
            h = _held_at(pred, found, ignored)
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


def _held_at(pred: Prediction, found: tuple[np.ndarray, FallbackKind], ignored: frozenset) -> Held:
    """The fallback ``found`` (path, kind) held from the predicted state ``pred``."""
    return Held(pred.t_apply, found[0], found[1], pred.tail[0].copy(), float(pred.follower.state[3]), pred.times,
                pred.points, ignored)
