"""The mutable state of one UAV in a running mission, and the records it keeps."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from guidance import PathFollower

from .events import UAVStatus
from .obstacles import Threat

__all__ = ["Contact", "Conflict", "Pending", "Held", "PlanBasis", "Prediction", "UAVState"]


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
class Contact:
    """A predicted contact: absolute time (s), point, path direction and the box (6,) there."""

    t: float
    point: np.ndarray
    direction: np.ndarray
    box: np.ndarray


@dataclass(frozen=True, eq=False)
class Conflict:
    """A predicted contact of a UAV's remaining plan with a threat."""

    contact: Contact
    threat: Threat


@dataclass(frozen=True, eq=False)
class Pending:
    """A new path waiting for its planning to end.

    Attributes
    ----------
    t_apply : float, s
        When it is handed to the guidance.
    path : ndarray, shape (K, 3)
        From the maneuver point to the goal.
    times, points : ndarray
        The predicted flight until then (times (n,), positions (n, 3)).
    flown : ndarray, shape (n, 3), optional
        A flyable path's flown geometry from the maneuver point (arcs as chords), or
        None for a polyline (the path itself is flown).
    fallback : bool
        Whether the path is the UAV's fallback (a loiter, :mod:`experiments.mission.fallback`).
    basis : PlanBasis, optional
        What it was planned against; it becomes the UAV's ``basis`` when it is handed over.
    """

    t_apply: float
    path: np.ndarray
    times: np.ndarray
    points: np.ndarray
    flown: np.ndarray | None = None
    fallback: bool = False
    basis: PlanBasis | None = None


@dataclass(frozen=True)
class PlanBasis:
    """What the path a UAV flies (or will fly) was planned against: the facts that
    explain an unavoidable situation (:mod:`experiments.mission.unavoidable`).

    Attributes
    ----------
    t : float, s
        When it was planned (0 at the base).
    clearance : float, m
        The clearance it kept.
    ignored : frozenset of Threat
        The other UAVs and moving obstacles whose tubes (grown by the clearance) already
        contained its maneuver point: no path can leave them, so it was planned without them.
    fallback : bool
        Whether it is a fallback (checked with the fallback clearance).
    """

    t: float
    clearance: float
    ignored: frozenset = frozenset()
    fallback: bool = False


@dataclass(frozen=True, eq=False)
class Held:
    """The fallback a UAV of a flyable mission holds (re-checked at every check and detection).

    Attributes
    ----------
    t_branch : float, s
        When the UAV would leave its current flight for it (the flight until then is checked clear).
    path : ndarray, shape (K, 3), optional
        The fallback's waypoints (:func:`~experiments.mission.fallback.loiter_path`) from the
        branch point; None when the UAV reaches its goal before ``t_branch`` (nothing to hold).
    kind : FallbackKind, optional
    start : ndarray, shape (3,)
        The predicted position at ``t_branch`` (the hold is valid while the flight still gets there).
    heading : float, rad
    times, points : ndarray
        The predicted flight until ``t_branch``.
    ignored : frozenset of Threat
        The timed boxes its check dropped as already containing the branch point.
    against_uavs : bool
        Whether it was checked against the other UAVs' plans too; False for one checked
        against the obstacles alone, held only while no branch point ahead has a fallback
        clear of both (:meth:`~experiments.mission.contingency.Contingency.hold`).
    """

    t_branch: float
    path: np.ndarray | None
    kind: object = None
    start: np.ndarray | None = None
    heading: float = 0.0
    times: np.ndarray | None = None
    points: np.ndarray | None = None
    ignored: frozenset = frozenset()
    against_uavs: bool = True


@dataclass(eq=False)
class UAVState:
    """Mutable per-UAV state of a running mission."""

    idx: int
    start: np.ndarray
    goal: np.ndarray
    follower: PathFollower | None = None
    path: np.ndarray = field(default=None)  # type: ignore[assignment]  # waypoints handed to the follower
    status: UAVStatus = UAVStatus.FLYING
    # when it leaves the base (s): later than 0 while it waits there (UAVStatus.WAITING)
    depart_t: float = 0.0
    known_popups: set[int] = field(default_factory=set)
    known_moving: set[int] = field(default_factory=set)
    pending: list[Pending] = field(default_factory=list)  # in order of t_apply
    replans: list[dict] = field(default_factory=list)
    unavoidable: int = 0
    conflicts: int = 0
    arrival_t: float = math.nan
    length: float = 0.0
    min_clearance: float = math.inf
    min_separation: float = math.inf
    out_of_bounds: float = 0.0  # largest distance flown outside the world's bounds (m)
    n_plans: int = 0
    # where the guidance, flying the last adopted path, would touch a known obstacle
    # (a conflict until replanned), or None
    flight_contact: Contact | None = None
    # the obstacle whose clearance margin the UAV is in without a predicted contact
    margin_note: Threat | None = None
    velocity: np.ndarray = field(default_factory=lambda: np.zeros(3))
    # flying its fallback (a loiter circle) while it replans toward its goal
    on_fallback: bool = False
    # when the planning of its last resume attempt from the fallback ends (s)
    busy_until: float = -math.inf
    # distance (m) the guidance's flight of the adopted path keeps from the known obstacles
    # when it was adopted (inf for a fallback), and when ``improve_flight`` may try again (s)
    flight_margin: float = math.inf
    improve_at: float = -math.inf
    fallbacks: int = 0
    resume_failures: int = 0  # failed attempts to leave the current fallback
    # distance (m) at which each pop-up / moving obstacle was first sensed (or told of), and
    # what other UAVs told it since its last sensing (``share_sensing``: (Threat, their index))
    first_seen: dict = field(default_factory=dict)
    told: list = field(default_factory=list)
    # unavoidable situations of a flyable mission: forced ones, and defects
    forced: int = 0
    defects: int = 0
    # the fallback held (flyable missions), the kind flown when on one, and how often none was found
    held: Held | None = None
    fallback_kind: object = None
    no_fallback: int = 0
    # what the path it flies now was planned against (a pending path's from its hand-over),
    # and its unavoidable situations (flyable missions)
    basis: PlanBasis | None = None
    unavoidable_log: list = field(default_factory=list)

    def __post_init__(self) -> None:
        if self.path is None:
            self.path = np.vstack([self.start, self.goal])

    @property
    def pos(self) -> np.ndarray:
        """Current position (3,), metres."""
        return np.asarray(self.follower.state, dtype=float)[:3]

    def basis_at(self, t: float) -> PlanBasis | None:
        """What the path it flies at time ``t`` (s) was planned against: the last pending
        path handed to the guidance by then, else the path it flies now."""
        handed = [p.basis for p in self.pending if p.t_apply <= t + 1e-9 and p.basis is not None]
        return handed[-1] if handed else self.basis

    @property
    def flying(self) -> bool:
        return self.status is UAVStatus.FLYING

    @property
    def waiting(self) -> bool:
        """Whether it waits at the base (out of the airspace) for its departure at ``depart_t``."""
        return self.status is UAVStatus.WAITING
