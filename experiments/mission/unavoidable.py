"""Why each unavoidable situation of a flyable mission happened, and what it led to.

When a check finds a conflict with ``T_m <= 0`` (too close to turn or climb away), the
mission counts an unavoidable situation (:meth:`~experiments.mission.planning.Planning.replan`)
and records an :class:`Unavoidable`: the facts known at that moment (what the UAV's
path was planned against, :class:`~experiments.mission.state.PlanBasis`, and for
another UAV the age of that UAV's plan; both of the paths flown where the conflict lies,
a pending path's only from its hand-over to the guidance) and the :class:`Mechanism` they
show. Nothing here changes what the mission does.

A check repeats every ``check_period`` while the conflict lasts, so one episode
(the same UAV and threat on consecutive checks) counts several situations;
:func:`episodes` merges them and measures the outcome in the flown trajectories: the
smallest distance to the threat (the other UAV, the pop-up or moving box) from the
episode's start until :data:`OUTCOME_WINDOW_S` after its end, against what had to be
kept (the separation between UAVs, the 5 m standoff from obstacles).

Mechanisms
----------
In order of precedence:

``forced``
    The obstacle appeared closer than ``2 R + clearance``: no turn could avoid it.
``flight``
    The guidance's flight of the adopted path would touch a known obstacle.
``not_cleared``
    A pop-up or moving obstacle sensed at least ``2 R + clearance`` away, which the
    replans since did not get clear of (no feasible path in their budgets).
``planned_inside``
    The UAV's path was planned from a point already inside the other UAV's tube
    grown by the clearance; no path can leave such a box, so that plan ignored it,
    and the next checks meet it at once.
``newer_plan``
    The other (higher-priority) UAV adopted its plan after this UAV planned: the new
    plan crosses this UAV's flight too soon for it to turn.
``reduced_clearance``
    The UAV's path kept less than the full clearance (no path was found at it), and
    the checks use the full clearance.
``fallback_margin``
    The UAV flies its fallback, checked with the fallback clearance (the standoff and
    the tracking bound, without the sensing margin), narrower than the checks' clearance.
``base_geometry``
    Both plans were made at the base and the first checks in flight find them in
    conflict: at the base a UAV plans around the other plans' waypoint polylines (their
    flown tubes with ``base_flown_tubes``) and the departures of the UAVs not planned
    yet, from which the flights then differ.
``unshared``
    The other UAV was outside communication range: known only from its sensed
    velocity, not from its plan.
``unexplained``
    None of the above: a defect to trace by hand.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum
from typing import TYPE_CHECKING, Sequence

import numpy as np
import pandas as pd

from .events import TIME_DECIMALS, uav_name
from .geometry import point_box_distance
from .obstacles import Threat, ThreatKind

if TYPE_CHECKING:
    from ..scenarios import Scenario

__all__ = ["Mechanism", "Unavoidable", "mechanism_of", "episodes", "EPISODE_COLUMNS", "OUTCOME_WINDOW_S", "STANDOFF_M"]

#: Seconds after an episode's last situation over which its outcome is measured.
OUTCOME_WINDOW_S = 10.0
#: The standoff (m) a flyable mission keeps from obstacles (issue 11's bound on the flown clearance).
STANDOFF_M = 5.0


class Mechanism(Enum):
    """Why an unavoidable situation happened (the module docstring defines each)."""

    FORCED = "forced"
    FLIGHT = "flight"
    NOT_CLEARED = "not_cleared"
    PLANNED_INSIDE = "planned_inside"
    NEWER_PLAN = "newer_plan"
    REDUCED_CLEARANCE = "reduced_clearance"
    FALLBACK_MARGIN = "fallback_margin"
    BASE_GEOMETRY = "base_geometry"
    UNSHARED = "unshared"
    UNEXPLAINED = "unexplained"


@dataclass(frozen=True)
class Unavoidable:
    """One unavoidable situation of a flyable mission, as the mission saw it.

    Attributes
    ----------
    t : float, s
    uav : int
    threat : Threat
    t_collide, t_maneuver : float, s
    mechanism : Mechanism
    flies_fallback : bool
        Whether the UAV flew a fallback: its held one, or a last resort (else a best-effort replan).
    seen_m : float, m
        Distance at which the obstacle was first sensed (NaN for other UAVs and the flight).
    plan_t : float, s
        When the UAV's path was planned (0 at the base).
    plan_clearance : float, m
        The clearance that path kept.
    other_plan_t : float, s
        For another UAV: when its path was planned (NaN otherwise).
    """

    t: float
    uav: int
    threat: Threat
    t_collide: float
    t_maneuver: float
    mechanism: Mechanism
    flies_fallback: bool
    seen_m: float = math.nan
    plan_t: float = math.nan
    plan_clearance: float = math.nan
    other_plan_t: float = math.nan


def mechanism_of(threat: Threat, *, forced: bool, seen: bool, ignored: bool, plan_t: float, other_plan_t: float,
                 reduced: bool, fallback: bool = False) -> Mechanism:
    """The :class:`Mechanism` of a situation from its facts (in the module's order of precedence).

    Parameters
    ----------
    threat : Threat
    forced : bool
        The obstacle appeared closer than ``2 R + clearance``.
    seen : bool
        The obstacle was sensed (it has a first-seen distance).
    ignored : bool
        The UAV's path was planned ignoring the threat's tube (it contained the maneuver point).
    plan_t, other_plan_t : float, s
        When the UAV's path and the other UAV's path were planned (NaN if unknown).
    reduced : bool
        The UAV's path (not a fallback) kept less than the full clearance.
    fallback : bool
        The UAV's path is its fallback.
    """
    if forced:
        return Mechanism.FORCED
    if threat.kind is ThreatKind.FLIGHT:
        return Mechanism.FLIGHT
    if not threat.is_uav:
        return Mechanism.NOT_CLEARED if seen else Mechanism.UNEXPLAINED
    if threat.kind is ThreatKind.UAV_SENSED:
        return Mechanism.UNSHARED
    if ignored:
        return Mechanism.PLANNED_INSIDE
    if other_plan_t > plan_t:
        return Mechanism.NEWER_PLAN
    if reduced:
        return Mechanism.REDUCED_CLEARANCE
    if fallback:
        return Mechanism.FALLBACK_MARGIN
    if plan_t == 0.0 and other_plan_t == 0.0:
        return Mechanism.BASE_GEOMETRY
    return Mechanism.UNEXPLAINED


#: Columns of :func:`episodes` (and of a mission's ``unavoidable.csv``).
EPISODE_COLUMNS = ("uav", "threat", "threat_kind", "mechanism", "t_first", "t_last", "situations", "flies_fallback",
                   "t_collide_first", "seen_m", "plan_t", "plan_clearance_m", "other_plan_t", "min_distance_m",
                   "required_m", "kept")


def episodes(records: Sequence[Unavoidable], trajectories: pd.DataFrame, scenario: "Scenario", *,
             gap_s: float = 1.0, window_s: float = OUTCOME_WINDOW_S) -> pd.DataFrame:
    """The episodes of ``records``: consecutive situations of one UAV with one threat
    (at most ``gap_s`` apart) merged, with their outcome in ``trajectories``.

    Parameters
    ----------
    records : sequence of Unavoidable
        In the order the mission counted them.
    trajectories : pandas.DataFrame
        The mission's ``trajectories.csv`` (columns ``t, uav, x, y, z``).
    scenario : Scenario
        The scenario flown (its world's pop-ups and moving boxes).
    gap_s, window_s : float, s

    Returns
    -------
    pandas.DataFrame
        Columns :data:`EPISODE_COLUMNS`, one row per episode in order of its first
        situation: the first situation's facts, how many situations, whether the UAV
        flew its fallback in any, ``min_distance_m`` to the threat from ``t_first`` to
        ``t_last + window_s`` (to the nearest obstacle present for the flight), the
        distance that had to be kept (``required_m``) and whether it was (``kept``).
    """
    groups: list[list[Unavoidable]] = []
    for r in records:
        g = next((g for g in reversed(groups) if g[-1].uav == r.uav and g[-1].threat == r.threat), None)
        if g is not None and r.t - g[-1].t <= gap_s + 1e-9:
            g.append(r)
        else:
            groups.append([r])
    groups.sort(key=lambda g: (g[0].t, g[0].uav))
    by_uav = {int(k): g.sort_values("t") for k, g in trajectories.groupby("uav")}
    rows = []
    for g in groups:
        first, last = g[0], g[-1]
        dist = _min_distance(first, by_uav, scenario, first.t, last.t + window_s)
        need = scenario.separation if first.threat.is_uav else STANDOFF_M
        rows.append({
            "uav": uav_name(first.uav), "threat": first.threat.label, "threat_kind": first.threat.kind.value,
            "mechanism": first.mechanism.value, "t_first": _t(first.t), "t_last": _t(last.t), "situations": len(g),
            "flies_fallback": any(r.flies_fallback for r in g), "t_collide_first": first.t_collide, "seen_m": first.seen_m,
            "plan_t": _t(first.plan_t), "plan_clearance_m": first.plan_clearance, "other_plan_t": _t(first.other_plan_t),
            "min_distance_m": dist, "required_m": float(need), "kept": bool(dist >= need),
        })
    return pd.DataFrame(rows, columns=list(EPISODE_COLUMNS))


def _t(t: float) -> float:
    """A simulated time as the mission's files write it (the clock accumulates ``dt``)."""
    return round(float(t), TIME_DECIMALS)


def _min_distance(r: Unavoidable, by_uav: dict, scenario: "Scenario", t0: float, t1: float) -> float:
    """Smallest distance from UAV ``r.uav`` to ``r.threat`` over ``[t0, t1]`` of the flown trajectories."""
    own = by_uav.get(r.uav)
    if own is None:
        return math.nan
    own = own[(own["t"] >= t0 - 1e-9) & (own["t"] <= t1 + 1e-9)]
    if own.empty:
        return math.nan
    if r.threat.is_uav:
        other = by_uav.get(r.threat.index)
        if other is None:
            return math.nan
        both = own.merge(other, on="t", suffixes=("", "_o"))
        if both.empty:
            return math.nan
        d = both[["x", "y", "z"]].to_numpy(float) - both[["x_o", "y_o", "z_o"]].to_numpy(float)
        return float(np.sqrt((d * d).sum(axis=1)).min())
    world = scenario.world
    best = math.inf
    for t, p in zip(own["t"].to_numpy(float), own[["x", "y", "z"]].to_numpy(float)):
        boxes = _threat_boxes(r.threat, world, float(t))
        if boxes.shape[0]:
            best = min(best, float(point_box_distance(p, boxes).min()))
    return best


def _threat_boxes(threat: Threat, world, t: float) -> np.ndarray:
    """The boxes (M, 6) that stand for ``threat`` at time ``t`` (every obstacle present for the flight)."""
    if threat.kind is ThreatKind.POPUP:
        tp, box = world.popups[threat.index]
        found = [box] if tp <= t else []
    elif threat.kind is ThreatKind.MOVING:
        box = world.moving[threat.index].at(t)
        found = [box] if box is not None else []
    else:
        found = list(world.obstacles_at(t))
    return np.array([b.as_array() for b in found], dtype=float).reshape(-1, 6)
