"""What a UAV can run into, with an identity: obstacles of the world and other UAVs, in time.

Obstacles in time are those of :mod:`planners.timed` (``world_timed_boxes``,
``boxes_at``, ``TimedBox``); this module only names them. A :class:`Threat` says
which obstacle or UAV a timed box stands for (kind and index, never a display
string or an object identity), a :class:`Hazard` pairs it with its timed box.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum
from typing import Iterable, Sequence

import numpy as np

from planners import MovingBox, World
from planners.timed import TimedBox, boxes_at, timed_box_array, timed_violations, world_timed_boxes

from .events import uav_name
from .geometry import point_box_distance

__all__ = ["ThreatKind", "Threat", "Hazard", "WorldObstacles", "drop_containing", "known_world", "shrunk"]


class ThreatKind(Enum):
    """What a timed box stands for."""

    STATIC = "static"
    POPUP = "popup"
    MOVING = "moving"
    UAV_PLAN = "uav_plan"  # another UAV's plan at the base
    UAV_DEPARTURE = "uav_departure"  # the departure of a UAV not planned yet
    UAV_SHARED = "uav_shared"  # another UAV's plan shared within communication range
    UAV_SENSED = "uav_sensed"  # another UAV sensed outside communication range
    FLIGHT = "flight"  # the guidance's own flight on the adopted path into an obstacle


_UAV_KINDS = frozenset({ThreatKind.UAV_PLAN, ThreatKind.UAV_DEPARTURE, ThreatKind.UAV_SHARED, ThreatKind.UAV_SENSED})


@dataclass(frozen=True)
class Threat:
    """An obstacle or another UAV, by kind and index.

    Attributes
    ----------
    kind : ThreatKind
    index : int
        The obstacle's index among the world's obstacles of its kind, or the other
        UAV's index; -1 for :attr:`ThreatKind.FLIGHT`.
    """

    kind: ThreatKind
    index: int = -1

    @property
    def is_uav(self) -> bool:
        """Whether the threat is another UAV."""
        return self.kind in _UAV_KINDS

    @property
    def label(self) -> str:
        """The name used in event details."""
        k = self.kind
        if k is ThreatKind.STATIC:
            return f"static obstacle {self.index}"
        if k is ThreatKind.POPUP:
            return f"pop-up {self.index}"
        if k is ThreatKind.MOVING:
            return f"moving {self.index}"
        if k is ThreatKind.FLIGHT:
            return "the guidance's flight into an obstacle"
        suffix = {ThreatKind.UAV_PLAN: "plan", ThreatKind.UAV_DEPARTURE: "departure",
                  ThreatKind.UAV_SHARED: "plan (shared)", ThreatKind.UAV_SENSED: "sensed"}[k]
        return f"{uav_name(self.index)} {suffix}"


@dataclass(frozen=True)
class Hazard:
    """A timed box with the threat it stands for."""

    threat: Threat
    timed: TimedBox | MovingBox


def hazards(threat: Threat, items: Iterable[TimedBox | MovingBox]) -> list[Hazard]:
    """``items`` as hazards of one threat."""
    return [Hazard(threat, it) for it in items]


@dataclass(frozen=True, eq=False)
class WorldObstacles:
    """Every obstacle of a world in time (:func:`planners.timed.world_timed_boxes`) with the identity of each row.

    Attributes
    ----------
    timed : ndarray, shape (M, 12)
    ids : tuple of Threat
        ``ids[j]`` is the obstacle of row ``j`` (a moving box may have two rows).
    """

    timed: np.ndarray
    ids: tuple[Threat, ...]

    @classmethod
    def of(cls, world: World) -> "WorldObstacles":
        """The obstacles of ``world``."""
        ids = [Threat(ThreatKind.STATIC, i) for i in range(len(world.obstacles))]
        ids += [Threat(ThreatKind.POPUP, k) for k in range(len(world.popups))]
        for k, m in enumerate(world.moving):
            ids += [Threat(ThreatKind.MOVING, k)] * timed_box_array([m]).shape[0]
        tb = world_timed_boxes(world)
        if tb.shape[0] != len(ids):
            raise RuntimeError(f"world_timed_boxes gave {tb.shape[0]} rows for {len(ids)} obstacle rows")
        return cls(tb, tuple(ids))

    def sensed(self, pos: np.ndarray, t: float, sensor_range: float) -> list[tuple[Threat, float]]:
        """The pop-ups and moving obstacles present at ``t`` within ``sensor_range`` of ``pos``.

        Returns
        -------
        list of (Threat, distance in metres)
            In the world's order (pop-ups, then moving obstacles), each obstacle once.
        """
        boxes, present = boxes_at(self.timed, t)
        dist = point_box_distance(pos, boxes)
        out: dict[Threat, float] = {}
        for j, threat in enumerate(self.ids):
            if threat.kind is ThreatKind.STATIC or not present[j] or dist[j] > sensor_range:
                continue
            out[threat] = min(out.get(threat, np.inf), float(dist[j]))
        return list(out.items())


def drop_containing(items: Sequence[Hazard], point: np.ndarray, t: float, margin: float, speed: float,
                    ) -> tuple[list[Hazard], list[Hazard]]:
    """The hazards whose boxes (grown by ``margin``) do not already contain ``point`` at
    time ``t``, and those that did: no path can avoid those, so planning ignores them."""
    keep, dropped = [], []
    seg = np.vstack([point, point])[None]
    for it in items:
        rows = timed_box_array([it.timed], margin)
        if rows.shape[0] and timed_violations(seg, rows, speed=speed, t_start=t)[0] > 0:
            dropped.append(it)
        else:
            keep.append(it)
    return keep, dropped


def known_world(world: World, known_popups: Iterable[int]) -> World:
    """The static world a UAV knows: the static boxes and the pop-ups it has sensed."""
    return World(world.bounds, world.obstacles + tuple(world.popups[k][1] for k in sorted(known_popups)))


def shrunk(world: World, margin: float, *inside: np.ndarray) -> World:
    """``world`` with its bounds shrunk by ``margin`` metres on every face, but never past
    the points ``inside`` (a start or goal nearer a face keeps that face where the point
    is), so that a path planned in it is flown inside the true bounds by a tracker within
    ``margin`` of its geometry."""
    if margin <= 0:
        return world
    pts = np.array([np.asarray(p, dtype=float) for p in inside]).reshape(-1, 3)
    lo = np.minimum(world.lower + margin, pts.min(axis=0)) if len(pts) else world.lower + margin
    hi = np.maximum(world.upper - margin, pts.max(axis=0)) if len(pts) else world.upper - margin
    return World(tuple(zip(lo.tolist(), hi.tolist())), world.obstacles)
