"""Mission events, UAV and mission states, and the log a mission produces (the contract columns)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum
from typing import TYPE_CHECKING, Any

import pandas as pd

if TYPE_CHECKING:
    from ..scenarios import Scenario

__all__ = [
    "EventKind",
    "UAVStatus",
    "MissionStatus",
    "Event",
    "MissionLog",
    "TRAJECTORY_COLUMNS",
    "EVENT_COLUMNS",
    "EVENT_KINDS",
    "TIME_DECIMALS",
    "uav_name",
]

#: Times in ``events.csv`` are rounded to 1e-6 s (the simulation's clock accumulates
#: ``dt``: 9.099999999999984 is written 9.1); the simulation itself is not rounded.
TIME_DECIMALS = 6
#: Columns of ``trajectories.csv`` (contract).
TRAJECTORY_COLUMNS = ("t", "uav", "x", "y", "z", "psi", "theta", "phi", "eta")
#: Columns of ``events.csv`` (contract).
EVENT_COLUMNS = ("t", "uav", "kind", "detail", "t_collide", "t_maneuver", "budget_s", "planner_s", "cost")


class EventKind(Enum):
    """What happened (the ``kind`` column of ``events.csv`` holds the value)."""

    PLAN = "plan"
    DETECT = "detect"
    CONFLICT = "conflict"
    REPLAN = "replan"
    REPLAN_FAILED = "replan_failed"
    UNAVOIDABLE = "unavoidable"
    MARGIN = "margin"
    FALLBACK = "fallback"
    PATH_UPDATE = "path_update"
    DEPARTURE = "departure"
    ARRIVAL = "arrival"
    COLLISION = "collision"
    SEPARATION_LOSS = "separation_loss"
    TIME_LIMIT = "time_limit"


#: Event kinds, as written in ``events.csv``.
EVENT_KINDS = tuple(k.value for k in EventKind)


class UAVStatus(Enum):
    """Where a UAV is in its mission (``summary.json``: the value)."""

    FLYING = "flying"
    WAITING = "waiting"  # at the base, for a later departure (no feasible path at t = 0)
    ARRIVED = "arrived"
    COLLIDED = "collided"


class MissionStatus(Enum):
    """The state of the whole mission (``summary.json``: the value)."""

    RUNNING = "running"
    COMPLETED = "completed"
    COLLIDED = "collided"
    TIME_LIMIT = "time_limit"


def uav_name(index: int) -> str:
    """The one name of UAV ``index`` (0-based) in files, figures and console: ``uav0``, ``uav1``, ..."""
    return f"uav{int(index)}"


@dataclass(frozen=True)
class Event:
    """One mission event (a row of ``events.csv``).

    Attributes
    ----------
    t : float, s
        Simulated time.
    uav : int
        0-based UAV index (-1 for the whole mission).
    kind : EventKind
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
    kind: EventKind
    detail: str = ""
    t_collide: float = math.nan
    t_maneuver: float = math.nan
    budget_s: float = math.nan
    planner_s: float = math.nan
    cost: float = math.nan

    def as_row(self) -> dict[str, Any]:
        """The event as a dict keyed by :data:`EVENT_COLUMNS` (``kind`` as its string value)."""
        row = {c: getattr(self, c) for c in EVENT_COLUMNS}
        row["kind"] = self.kind.value
        return row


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
    unavoidable : tuple of Unavoidable
        Every unavoidable situation of a flyable mission with the facts that explain it
        (:mod:`experiments.mission.unavoidable`), in the order counted; empty for the
        polyline mission.
    """

    trajectories: pd.DataFrame
    events: pd.DataFrame
    summary: dict
    plans: list
    scenario: "Scenario"
    unavoidable: tuple = ()
