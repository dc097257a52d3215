"""Conflicts: what a UAV knows it may run into, and the first predicted contact of its remaining plan.

The remaining plan (the current position, the waypoints still to fly, the goal, or
the predicted flight into a pending path) flown at constant speed from now is tested
exactly (:mod:`planners.timed`) against the sensed pop-ups and moving obstacles and
the other UAVs' timed tubes, grown by ``check_fraction`` times the clearance; ``T_c``
is measured to the box grown by the full clearance.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Sequence

import numpy as np

from planners import Box
from planners.timed import (
    TimedBox,
    boxes_at,
    first_contact_time,
    path_times,
    path_tube,
    position_at,
    timed_box_array,
    timed_contacts,
)

from .geometry import dedupe, flown_remaining
from .obstacles import Hazard, Threat, ThreatKind, drop_containing, hazards
from .state import Conflict, Contact, UAVState

if TYPE_CHECKING:
    from ..scenarios import Scenario
    from .config import MissionSettings

__all__ = ["remaining", "shared_plan", "known_moving", "other_uavs", "find_conflict"]


def remaining(u: UAVState, turn_radius: float) -> np.ndarray:
    """The part of the follower's current path still to fly, from the current position.

    The UAV rejoins its current segment (waypoint ``index - 1`` to ``index``) a turn
    radius ahead of its projection on it, then follows the waypoints; this models how
    the guidance converges to the segment after a waypoint switch (a straight line
    from the position to the next waypoint would cut the corner the UAV does not cut).
    A flyable follower (``turn_radius`` set) flies its tracked geometry instead:
    :func:`~experiments.mission.geometry.flown_remaining`.
    """
    if u.follower.track is not None:
        return flown_remaining(u.follower)
    idx = int(u.follower.index)
    idx = min(max(idx, 1), len(u.path) - 1)
    pos = u.pos
    a, b = u.path[idx - 1], u.path[idx]
    d = b - a
    length = float(np.linalg.norm(d))
    pts = [pos[None]]
    if length > 0:
        along = float(np.dot(pos - a, d)) / length
        s_join = min(max(along + float(turn_radius), 0.0), length)
        if s_join < length:
            pts.append((a + d * (s_join / length))[None])
    pts.append(u.path[idx:])
    return dedupe(np.vstack(pts))


def shared_plan(u: UAVState, t: float, turn_radius: float) -> np.ndarray:
    """The timed plan ``u`` shares from ``t`` (now): its position, then its (pending) path."""
    rem = remaining(u, turn_radius)
    if not u.pending:
        return rem
    # the predicted flight until the last new path takes effect, then that path
    last = u.pending[-1]
    ahead = last.points[last.times > t + 1e-9]
    rest = last.path[1:] if last.flown is None else last.flown[1:]
    return dedupe(np.vstack([u.pos[None], ahead[::5], ahead[-1:], rest]))


def known_moving(u: UAVState, scenario: "Scenario") -> list[Hazard]:
    """The moving obstacles ``u`` has sensed."""
    return [Hazard(Threat(ThreatKind.MOVING, k), scenario.world.moving[k]) for k in sorted(u.known_moving)]


def _cube(c: np.ndarray, h: float) -> Box:
    return Box(c[0] - h, c[1] - h, c[2] - h, c[0] + h, c[1] + h, c[2] + h)


def _at_base(u: UAVState, o: UAVState, sc: "Scenario", settings: "MissionSettings") -> list[Hazard]:
    if np.linalg.norm(o.start - u.start) > sc.comm_range:
        return []
    departure_s = settings.config.departure_s
    if o.idx < u.idx and o.n_plans > 0:
        # base_flown_tubes: the plan as the in-flight checks see it (its flown geometry, the
        # first turn from the heading at the base included); else its waypoint polyline
        plan = shared_plan(o, 0.0, settings.maneuver_radius) if settings.config.base_flown_tubes else o.path
        return hazards(Threat(ThreatKind.UAV_PLAN, o.idx), path_tube(plan, sc.speed, o.depart_t, sc.separation))
    if o.idx > u.idx and departure_s > 0:
        # not planned yet: keep clear of its departure (straight toward its goal for
        # departure_s), which it could not get out of otherwise
        d = o.goal - o.start
        v = d / max(float(np.linalg.norm(d)), 1e-9) * sc.speed
        return [Hazard(Threat(ThreatKind.UAV_DEPARTURE, o.idx), TimedBox(_cube(o.start, sc.separation), tuple(v), 0.0, 0.0, departure_s))]
    return []


def other_uavs(
    u: UAVState, uavs: Sequence[UAVState], t: float, sc: "Scenario", settings: "MissionSettings", *, initial: bool = False,
) -> list[Hazard]:
    """Timed boxes of the other UAVs that ``u`` must respect at time ``t``.

    At the base (``initial``): the plans of the UAVs with a lower index and the
    departures of the others, within communication range. In flight: the shared plans
    of the UAVs with a lower index within communication range (of one waiting at the
    base, from its departure time), and the UAVs sensed outside it (their current
    velocity for ``horizon_s``).
    """
    cfg = settings.config
    out: list[Hazard] = []
    for o in uavs:
        if o is u or not (o.flying or o.waiting):
            continue
        if initial:
            out += _at_base(u, o, sc, settings)
            continue
        if o.waiting:  # on the ground: its plan from its departure on, shared from the base
            if o.idx < u.idx and float(np.linalg.norm(o.start - u.pos)) <= sc.comm_range:
                tube = path_tube(shared_plan(o, t, settings.maneuver_radius), sc.speed, max(t, o.depart_t), sc.separation)
                out += hazards(Threat(ThreatKind.UAV_SHARED, o.idx), tube)
            continue
        dist = float(np.linalg.norm(o.pos - u.pos))
        if dist <= sc.comm_range:
            if o.idx < u.idx:
                tube = path_tube(shared_plan(o, t, settings.maneuver_radius), sc.speed, t, sc.separation)
                out += hazards(Threat(ThreatKind.UAV_SHARED, o.idx), tube)
        elif dist <= sc.sensor_range:
            box = TimedBox(_cube(o.pos, sc.separation), tuple(o.velocity), t, t, t + cfg.horizon_s)
            out.append(Hazard(Threat(ThreatKind.UAV_SENSED, o.idx), box))
    return out


def _threats(u: UAVState, uavs: Sequence[UAVState], t: float, sc: "Scenario", settings: "MissionSettings") -> list[Hazard]:
    items = [Hazard(Threat(ThreatKind.POPUP, k), TimedBox(sc.world.popups[k][1])) for k in sorted(u.known_popups)]
    items += known_moving(u, sc)
    # a UAV already inside another UAV's (check-margin) tube cannot plan out of it:
    # that is a loss of separation, reported by the separation check, not a conflict
    others = other_uavs(u, uavs, t, sc, settings)
    kept, _ = drop_containing(others, u.pos, t, settings.config.check_fraction * settings.clearance, sc.speed)
    return items + kept


def find_conflict(u: UAVState, uavs: Sequence[UAVState], t: float, sc: "Scenario", settings: "MissionSettings") -> Conflict | None:
    """First predicted contact of ``u``'s remaining plan with what it knows, or None."""
    items = _threats(u, uavs, t, sc, settings)
    if not items:
        return None
    check_margin = settings.config.check_fraction * settings.clearance
    rows, full, row_threat = [], [], []
    for it in items:
        r = timed_box_array([it.timed], check_margin)
        rows.append(r)
        full.append(timed_box_array([it.timed], settings.clearance))
        row_threat += [it.threat] * r.shape[0]
    tb, tb_full = np.vstack(rows), np.vstack(full)
    plan = shared_plan(u, t, settings.maneuver_radius)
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
    boxes, _ = boxes_at(tb_full[j : j + 1], tc)
    return Conflict(Contact(tc, position_at(plan, ts, tc), plan[s + 1] - plan[s], boxes[0]), row_threat[j])
