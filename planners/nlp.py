"""CasADi/IPOPT refinement of a path's waypoints with exact, linear obstacle constraints.

``make("nlp")`` takes a path (``initial=``, e.g. the PSO's best) and moves its free
waypoints to a local optimum of Eq. 1 while keeping every segment clear of every
(inflated) box. Without ``initial=`` it refines two default starts and keeps the
better: :func:`planar_route`, the shortest way around the obstacles in the plane (a
visibility graph over the footprints' corners), and :func:`lifted_line`, the
straight line lifted over the obstacles it crosses.

Formulation
-----------
Variables: the free waypoints ``W_1 .. W_n`` and one slack ``a_k`` per segment.

Objective: :func:`planners.cost.path_cost_casadi` in its slack form,
``sum_k sqrt(|W_{k+1} - W_k|^2 + eps) + (k_c + k_d)/2 (z_goal - z_start)
+ (k_c - k_d)/2 sum_k a_k`` with ``a_k >= dz_k`` and ``a_k >= -dz_k`` (linear).
When ``k_c > k_d`` every ``a_k`` sits at ``|dz_k|`` at the optimum, so the objective
*is* Eq. 1 there (up to ``eps``, 1e-6 m^2 by default, i.e. < 1e-6 m per segment of
a metre or more); it is convex. When ``k_c <= k_d`` the slack form is replaced by the
smoothed ``sqrt(dz^2 + eps)`` (Eq. 1 is then concave in ``dz``).

Obstacles, exactly: for every segment ``(p, q)`` and every box ``B`` near it, one
separating plane ``n . x = c`` with ``c = max_{x in B} n . x`` (so ``B`` lies
entirely on the side ``n . x <= c``) is chosen from the *current* path, and the
linear constraints ``n . p >= c + margin`` and ``n . q >= c + margin`` are imposed
on the segment's free end points. A segment whose two end points are on the outer
side of such a plane misses the box: no sampling, exact clearance. The candidate
normals are the separating axis theorem's for a segment against a box (the 3 face
normals with both signs and the cross products of the segment direction with the
3 axes, i.e. planes through box edges) plus the direction between the segment's and
the box's closest points (the maximum-margin plane, also through a vertex); the
candidate with the largest separation is used (the least penetrating one when the
current segment cuts the box, which turns the solve into a feasibility step).

With the planes fixed, each solve is a small convex program (convex objective,
linear constraints) that IPOPT solves in a few iterations. The planes are re-chosen
from the new path and the problem solved again (a sequential convex loop) until the
exact cost stops improving: re-choosing lets a segment slide around a box edge or
corner. Boxes are "near" a segment when the segment meets them grown by the trust
radius (``trust_radius=None``: every box is constrained); waypoints move at most
that radius per coordinate per solve, so every point of the moved segment stays
within it of the matching point of the old one, and a box that was not
constrained cannot be reached.

Exactness of the result: every solve's path is checked by the shared exact model
(:meth:`planners.base.Run.evaluate`) and is accepted only if it is feasible and
cheaper than the current path; the run's incumbent therefore never gets worse than
the initial path and the returned path always passes the exact check (or, if no
feasible path was seen, is the least infeasible one with ``NO_FEASIBLE_FOUND``).

Counting
--------
``evaluations`` (the shared count, which an evaluation budget limits) counts the
exact path checks: one for the initial path and one per IPOPT solve. IPOPT's own
objective and constraint evaluations of the smooth model are not path checks; they
are reported in ``extras`` (``nlp_f_evals``, ``nlp_g_evals``, ``ipopt_iterations``)
so comparisons can count them if they wish. ``iterations`` counts IPOPT solves.
With a time budget, an IPOPT iteration callback stops each solve at the budget's
end (its last iterate is then checked like any other); ``NLPConfig.max_wall_time``
caps every solve in any case.

Instance state and set-up time
------------------------------
:class:`NLPPlanner` caches the compiled ``casadi.nlpsol`` objects per structure
(number of waypoints, plane slots per segment, cost gains) in ``self._solvers``.
Compiling one costs much more than a solve with a cached one (the compile time is
measured in the README, section "The planner interface"), so the structure is fixed as
far as possible: ``min_slots`` (4) plane slots per segment, unused slots holding a
void constraint, and the trust region of a solve shrunk until its near boxes fit (a
larger structure is compiled only when even a tiny region has more near boxes). The
search compiles the structure for the problem first, inside the budget (its time is
reported as ``extras["setup_s"]``, 0 when cached); what is paid once per process
(importing CasADi, loading IPOPT, the numba kernel of
:func:`planners.collision.segments_hit_boxes`) is paid by the planner's constructor
(:func:`planners.warm_up`), before any clock. The cache changes no result (a solver is
a pure function of its structure and inputs); the only module-level state is whether
IPOPT has been loaded. The deadline of a solve is an attribute of the cached solver's
callback, so one planner object must not run two solves at once from several threads
(separate objects, or processes as the harness uses, are independent).

A refinement of a feasible path accepts only exactly feasible, cheaper iterates, so it
is never infeasible and never worse than its start; it gains least on a path the PSO has
already brought close to its route's local optimum. How often and by how much it
improves the PSO's path on the 20 paper problems (the ``slow`` study test of
``tests/planners/test_nlp.py`` prints it) is measured in the README, section "The
reference planners"; ``make("nlp")`` from the default starts is compared with the other
planners in ``results/REPORT.md``, section "Anytime quality".
"""

from __future__ import annotations

import functools
import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .base import PlannerBase, PlanResult, PlanStatus, Run, register_warm_up
from .collision import segments_hit_boxes
from .cost import CostModel, path_cost_casadi
from .nlp_planes import separating_planes
from .problem import Problem
from .waypoints import planar_polyline, route_path

__all__ = [
    "NLPConfig",
    "NLPPlanner",
    "RefineReport",
    "separating_planes",
    "lifted_line",
    "planar_route",
    "default_starts",
]


@dataclass(frozen=True)
class NLPConfig:
    """Settings of the NLP refinement.

    Parameters
    ----------
    max_solves : int
        Maximum IPOPT solves (outer sequential-convex iterations) per refinement.
    max_iter : int
        IPOPT ``max_iter`` per solve.
    repair_solves : int
        Give up an infeasible start that is still infeasible after this many solves.
    trust_radius : float or None
        Maximum move of a waypoint coordinate per solve, as a fraction of the
        start-goal distance; only boxes within that reach of a segment get a plane.
        ``None``: no trust region, every box is constrained for every segment.
    margin : float, metres
        Clearance kept between each plane and the segment end points (covers
        IPOPT's constraint tolerance; the exact check uses closed boxes).
    eps : float, m^2
        Smoothing inside the segment-length square roots.
    rtol : float
        Stop when a solve lowers the exact cost by less than ``rtol`` times the cost.
    tol : float
        IPOPT ``tol``.
    max_wall_time : float, seconds
        IPOPT wall-clock limit per solve when the budget has no seconds.
    min_slots : int
        Plane slots per segment of the smallest compiled structure (unused slots
        hold a void constraint); more near boxes use 2, 4, ... times as many.
    ipopt_options : tuple of (str, value) pairs
        Extra IPOPT options, e.g. ``(("mu_init", 1e-3),)`` (names without the
        ``ipopt.`` prefix).
    """

    max_solves: int = 25
    max_iter: int = 200
    repair_solves: int = 6
    trust_radius: float | None = 0.2
    margin: float = 1e-3
    eps: float = 1e-6
    rtol: float = 1e-7
    tol: float = 1e-8
    max_wall_time: float = 5.0
    min_slots: int = 4
    ipopt_options: tuple = ()

    def __post_init__(self) -> None:
        for name in ("max_solves", "max_iter", "min_slots", "repair_solves"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 1:
                raise ValueError(f"NLPConfig.{name}: must be an integer >= 1, got {v!r}")
        if self.trust_radius is not None:
            v = self.trust_radius
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v <= 0:
                raise ValueError(f"NLPConfig.trust_radius: must be a number > 0 or None, got {v!r}")
        for name in ("margin", "eps", "rtol", "tol", "max_wall_time"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0:
                raise ValueError(f"NLPConfig.{name}: must be a finite number >= 0, got {v!r}")
        try:
            opts = tuple((str(k), v) for k, v in dict(self.ipopt_options).items())
        except (TypeError, ValueError) as exc:
            raise ValueError(
                f"NLPConfig.ipopt_options: expected (name, value) pairs, got {self.ipopt_options!r}"
            ) from exc
        object.__setattr__(self, "ipopt_options", opts)
        if self.tol <= 0 or self.max_wall_time <= 0:
            raise ValueError("NLPConfig.tol and NLPConfig.max_wall_time must be > 0")


@dataclass(frozen=True)
class RefineReport:
    """What one refinement did (also copied into the result's ``extras``).

    Attributes
    ----------
    status : PlanStatus
        ``CONVERGED`` (the exact cost stopped improving), ``BUDGET_EXHAUSTED``,
        ``STOPPED_BY_CALLBACK``, ``SOLVER_FAILED`` (IPOPT failed and no solve
        improved the path: the initial path is kept) or ``NO_FEASIBLE_FOUND``.
    message : str
    initial_cost, final_cost : float
        Exact Eq. 1 cost of the initial and of the refined path (``inf`` if infeasible).
    path : ndarray, shape (n_waypoints + 2, 3)
        The refined path (the initial one if nothing better was found).
    feasible : bool
    solves, accepted : int
        IPOPT solves run and solves whose path was accepted.
    ipopt_iterations, nlp_f_evals, nlp_g_evals : int
        IPOPT's own counts summed over the solves.
    return_statuses : tuple of str
        IPOPT's ``return_status`` of each solve.
    """

    status: PlanStatus
    message: str
    initial_cost: float
    final_cost: float
    path: np.ndarray
    feasible: bool
    solves: int
    accepted: int
    ipopt_iterations: int
    nlp_f_evals: int
    nlp_g_evals: int
    return_statuses: tuple[str, ...]

    def as_extras(self) -> dict[str, Any]:
        """Flat, JSON-friendly summary for :attr:`PlanResult.extras`."""
        return {
            "refine_status": self.status.value,
            "initial_cost": self.initial_cost,
            "nlp_solves": self.solves,
            "nlp_accepted": self.accepted,
            "ipopt_iterations": self.ipopt_iterations,
            "nlp_f_evals": self.nlp_f_evals,
            "nlp_g_evals": self.nlp_g_evals,
            "ipopt_return_status": self.return_statuses[-1] if self.return_statuses else "",
        }


# ----------------------------------------------------------------------------------------------
# start paths


def _crossing_top(problem: Problem) -> float:
    """Top of the tallest inflated box met by the start-goal ground track widened to the
    columns above start and goal (``-inf`` if none)."""
    boxes = problem.inflated_boxes
    if boxes.shape[0] == 0:
        return -math.inf
    p, q = problem.start[:2], problem.goal[:2]
    d = q - p
    top = -math.inf
    for b in boxes:
        t0, t1 = 0.0, 1.0
        ok = True
        for a in range(2):
            if d[a] == 0.0:
                if not b[a] <= p[a] <= b[a + 3]:
                    ok = False
                    break
                continue
            ta, tb = sorted(((b[a] - p[a]) / d[a], (b[a + 3] - p[a]) / d[a]))
            t0, t1 = max(t0, ta), min(t1, tb)
        if ok and t0 <= t1:
            top = max(top, float(b[5]))
    return top


def lifted_line(problem: Problem, clearance: float = 1.0) -> np.ndarray:
    """The default start: the straight line with its free waypoints lifted over the
    obstacles its ground track crosses.

    The first and last free waypoints go straight up above start and goal (when
    there are at least two), the others are spread along the line, all at
    ``clearance`` metres above the tallest crossed (inflated) box, capped at the top
    of the bounds. The result may still be infeasible (a box over the start, a box
    taller than the bounds); the NLP then treats it as a feasibility problem.

    Returns
    -------
    ndarray, shape (n_waypoints + 2, 3)
    """
    path = problem.straight_line()
    top = _crossing_top(problem)
    n = problem.n_waypoints
    if not math.isfinite(top) or n == 0:
        return path
    h = min(top + clearance, float(problem.world.upper[2]))
    out = path.copy()
    if n >= 2:
        s = np.linspace(0.0, 1.0, n)
        out[1:-1, :2] = problem.start[None, :2] * (1 - s[:, None]) + problem.goal[None, :2] * s[:, None]
    out[1:-1, 2] = np.maximum(out[1:-1, 2], h)
    return out


def planar_route(problem: Problem, clearance: float = 1.0, max_boxes: int = 40) -> np.ndarray | None:
    """A second default start: the shortest way *around* the obstacles in the plane.

    :func:`planners.waypoints.planar_polyline` (a visibility graph over the corners of
    the footprints reaching the flight altitude, grown by ``clearance``; the
    ``max_boxes`` nearest the start-goal line in large worlds) turned into
    ``n_waypoints`` free waypoints by :func:`planners.waypoints.route_path` (its
    corners, the longest legs split when there are fewer corners than waypoints, or
    an arc-length resampling when there are more, which may cut a corner: the NLP
    then repairs it), the altitude linear from start to goal along it.

    Returns
    -------
    ndarray, shape (n_waypoints + 2, 3), or None
        None when there are no free waypoints or no planar route exists.
    """
    n = problem.n_waypoints
    if n == 0:
        return None
    poly = planar_polyline(problem, clearance, max_boxes)
    return None if poly is None else route_path(problem, poly, n)


def _near_boxes(path: np.ndarray, boxes: np.ndarray, radius: float) -> np.ndarray:
    """Which boxes each segment could reach when its end points move by at most
    ``radius`` per coordinate: exactly those the current segment meets once the box
    is grown by ``radius`` (every point of the moved segment is within ``radius``,
    per coordinate, of the matching point of the current one). Shape (K - 1, M)."""
    grown = boxes + np.array([-radius] * 3 + [radius] * 3)
    return segments_hit_boxes(path[:-1], path[1:], grown)


def _plane_slots(cur: np.ndarray, boxes: np.ndarray, near: np.ndarray, slots: int) -> tuple[np.ndarray, np.ndarray]:
    """The planes of a solve, chosen from ``cur``: normals (K - 1, slots, 3) and offsets
    (K - 1, slots) of the boxes ``near`` each segment, unused slots holding a void constraint."""
    ns = cur.shape[0] - 1
    # planes only for the boxes some segment is near (each pair's plane is independent
    # of the other boxes: the same planes as for all boxes, without the far thousands)
    cols = np.flatnonzero(near.any(axis=0)) if near.size else np.zeros(0, dtype=np.int64)
    normals, offsets, _ = separating_planes(cur, boxes[cols])
    where = np.full(boxes.shape[0], -1, dtype=np.int64)
    where[cols] = np.arange(cols.size)
    N = np.zeros((ns, slots, 3))
    C = np.full((ns, slots), -1.0)  # unused slot: 0 >= -1 + margin, always true
    for k in range(ns):
        idx = where[np.flatnonzero(near[k])]
        N[k, : idx.size] = normals[k, idx]
        C[k, : idx.size] = offsets[k, idx]
    return N, C


def default_starts(problem: Problem) -> list[tuple[str, np.ndarray]]:
    """The NLP's starts without ``initial=``: ``[("planar route", ...), ("lifted
    straight line", ...)]`` (the planar route only when one exists)."""
    starts = []
    planar = planar_route(problem)
    if planar is not None:
        starts.append(("planar route", planar))
    starts.append(("lifted straight line", lifted_line(problem)))
    return starts


def _deadline_callback(nx: int, ng: int, npar: int) -> Any:
    """A CasADi iteration callback that stops IPOPT once ``perf_counter()`` passes its
    ``deadline`` attribute (set before each solve): the budget's wall clock without
    recompiling the solver for every ``max_wall_time``."""
    import casadi as ca

    class _Deadline(ca.Callback):
        def __init__(self) -> None:
            ca.Callback.__init__(self)
            self.deadline = math.inf
            self.construct("deadline", {})

        def get_n_in(self) -> int:
            return ca.nlpsol_n_out()

        def get_n_out(self) -> int:
            return 1

        def get_name_in(self, i: int) -> str:
            return ca.nlpsol_out(i)

        def get_name_out(self, i: int) -> str:  # noqa: ARG002
            return "ret"

        def get_sparsity_in(self, i: int) -> Any:
            name = ca.nlpsol_out(i)
            if name == "f":
                return ca.Sparsity.scalar()
            if name in ("x", "lam_x"):
                return ca.Sparsity.dense(nx)
            if name in ("g", "lam_g"):
                return ca.Sparsity.dense(ng)
            if name == "lam_p":
                return ca.Sparsity.dense(npar)
            return ca.Sparsity(0, 0)

        def eval(self, arg: Any) -> list:  # noqa: ARG002
            return [1 if time.perf_counter() > self.deadline else 0]

    return _Deadline()


# ----------------------------------------------------------------------------------------------
# the planner


def _warm_up_segments() -> None:
    """The numba kernel of :func:`planners.collision.segments_hit_boxes` (planar routes, near boxes)."""
    p = np.array([[0.0, 0.0, 0.0], [1.0, 1.0, 1.0]])
    segments_hit_boxes(p[:-1], p[1:], np.array([[0.2, 0.2, 0.2, 0.5, 0.5, 0.5]]))


register_warm_up("nlp.segments", _warm_up_segments)


@functools.cache
def _warm_up_ipopt() -> None:
    """Import CasADi, load its IPOPT plugin and solve a one-variable problem (once per process,
    so that this first-time cost is not spent inside the first budget)."""
    import casadi as ca

    x = ca.SX.sym("x")
    opts = {"print_time": False, "ipopt.print_level": 0, "ipopt.sb": "yes"}
    ca.nlpsol("warm_up", "ipopt", {"x": x, "f": (x - 1.0) ** 2, "g": x}, opts)(x0=0.0, lbg=-1.0, ubg=2.0)


@dataclass
class _Refinement:
    """The mutable state of one :meth:`NLPPlanner.refine`: the current path and its exact
    check, the trust radius, IPOPT's counts and the outcome so far."""

    cur: np.ndarray
    cur_cost: float
    cur_viol: float
    feasible: bool
    initial_cost: float
    radius: float
    statuses: list[str] = field(default_factory=list)
    iters: int = 0
    fev: int = 0
    gev: int = 0
    solves: int = 0
    accepted: int = 0
    rejected: int = 0
    status: PlanStatus = PlanStatus.CONVERGED
    message: str = ""

    def finish(self, status: PlanStatus, message: str) -> None:
        """Set the outcome."""
        self.status, self.message = status, message

    def budget_reached(self, run: Run) -> None:
        """Set the outcome of a refinement stopped by ``run``'s budget or callback."""
        status = PlanStatus.STOPPED_BY_CALLBACK if run.stopped_by_callback else PlanStatus.BUDGET_EXHAUSTED
        self.finish(status, "budget reached during refinement")

    def count_solve(self, st: dict) -> None:
        """Count one IPOPT solve with its statistics ``st``."""
        self.solves += 1
        self.statuses.append(str(st.get("return_status", "")))
        self.iters += int(st.get("iter_count", 0))
        self.fev += int(st.get("n_call_nlp_f", 0))
        self.gev += int(st.get("n_call_nlp_g", 0))

    def judge(self, new: np.ndarray, new_cost: float, new_viol: float, success: bool, rtol: float) -> bool:
        """Accept or reject a solve's path ``new`` by its exact check; True when the refinement stops."""
        new_ok = new_viol == 0.0
        step = float(np.max(np.abs(new - self.cur)))
        at_edge = math.isfinite(self.radius) and step >= 0.999 * self.radius
        if self.feasible and new_ok and new_cost < self.cur_cost:
            return self.take_cheaper(new, new_cost, at_edge, rtol)
        if not self.feasible and (new_ok or new_viol < self.cur_viol):
            self.take_less_infeasible(new, new_cost, new_viol, new_ok)
            return False
        return self.reject(success)

    def take_cheaper(self, new: np.ndarray, new_cost: float, at_edge: bool, rtol: float) -> bool:
        """Accept a feasible, cheaper path (widening a trust region it reached the edge of);
        True when its gain is below ``rtol`` of the cost (converged)."""
        gain = self.cur_cost - new_cost
        self.cur, self.cur_cost = new, new_cost
        self.accepted += 1
        self.rejected = 0
        if gain <= rtol * abs(self.cur_cost) and not at_edge:
            self.message = f"converged: the last solve gained {gain:.3g}"
            return True
        if at_edge:
            self.radius *= 2.0
        return False

    def take_less_infeasible(self, new: np.ndarray, new_cost: float, new_viol: float, new_ok: bool) -> None:
        """Feasibility phase: accept a path of lower violation (widening the trust region while
        it is still infeasible)."""
        self.cur, self.cur_viol = new, new_viol
        self.accepted += 1
        self.rejected = 0
        if new_ok:
            self.cur_cost, self.feasible = new_cost, True
        elif math.isfinite(self.radius):
            self.radius *= 2.0

    def reject(self, success: bool) -> bool:
        """Reject a solve's path: after a failed solve, up to 3 times in a row, retry with a
        tighter trust region (when feasible) or a wider one (when not); else stop (True)."""
        self.rejected += 1
        if math.isfinite(self.radius) and self.rejected <= 3 and (not success or not self.feasible):
            self.radius = self.radius * 0.5 if self.feasible else self.radius * 2.0
            return False
        if self.feasible:
            status = PlanStatus.CONVERGED if self.accepted or success else PlanStatus.SOLVER_FAILED
            message = (
                "converged: the last solve did not lower the exact cost"
                if status is PlanStatus.CONVERGED
                else f"IPOPT failed ({self.statuses[-1]}); the initial path is returned"
            )
            self.finish(status, message)
        else:
            message = f"no feasible path: IPOPT {self.statuses[-1]}, the exact check rejected its last iterate"
            self.finish(PlanStatus.NO_FEASIBLE_FOUND, message)
        return True

    def report(self) -> RefineReport:
        """The outcome as a :class:`RefineReport`."""
        return RefineReport(
            self.status,
            self.message,
            self.initial_cost,
            self.cur_cost,
            self.cur,
            self.feasible,
            self.solves,
            self.accepted,
            self.iters,
            self.fev,
            self.gev,
            tuple(self.statuses),
        )


class NLPPlanner(PlannerBase):
    """CasADi/IPOPT waypoint refinement with exact separating-plane constraints (``make("nlp")``).

    See the module notes for the formulation, the counting rule and the cached state.

    Parameters
    ----------
    seed : int, optional
        Accepted for the common interface; the planner is deterministic.
    **overrides
        Any :class:`NLPConfig` field, e.g. ``trust_radius=0.2``.

    Raises
    ------
    ValueError
        On an unknown parameter or an invalid value.

    Examples
    --------
    >>> from planners import Box, Budget, Problem, World, make
    >>> world = World(((0, 1000), (0, 1000), (0, 600)), [Box.from_footprint(500, 500, 100, 100, 300)])
    >>> problem = Problem(world, (50, 500, 50), (950, 500, 50))
    >>> result = make("nlp").solve(problem, Budget(evaluations=50))
    >>> result.feasible, result.status.value
    (True, 'converged')
    """

    name = "nlp"
    anytime = True
    stochastic = False
    accepts_initial = True
    #: with ``n_waypoints=None`` the planar route is among its default starts already
    seeds_from_route = False

    def __init__(self, seed: int | None = None, **overrides: Any) -> None:
        super().__init__(seed)
        self.config = self.configure("nlp", NLPConfig(), overrides)
        _warm_up_ipopt()
        #: compiled solvers per structure (n_waypoints, slots, k_c, k_d): see the module notes
        self._solvers: dict[tuple, Any] = {}

    # -- the compiled NLP --------------------------------------------------------------------------
    def _slots(self, count: int) -> int:
        """Plane slots per segment for ``count`` near boxes: ``min_slots`` or the next power of two."""
        slots = max(1, self.config.min_slots)
        while slots < count:
            slots *= 2
        return slots

    def prepare(self, problem: Problem) -> float:
        """Compile the solver for ``problem``'s structure now (``min_slots`` plane slots).

        :meth:`search` calls it first, inside the budget: compiling an ``nlpsol``
        is paid once per planner instance and structure (measured in the README, section
        "The planner interface"). Call it before :meth:`solve` to pay it outside the
        budget. Solvers for more slots (a segment with more near boxes) are compiled
        when needed, inside the budget.

        Returns
        -------
        float
            Seconds spent compiling (0 when already cached).
        """
        t0 = time.perf_counter()
        if problem.n_waypoints > 0:
            self._solver(problem.n_waypoints, self._slots(0), problem.cost)
        return time.perf_counter() - t0

    def _solver(self, n: int, slots: int, cm: CostModel) -> tuple[Any, bool, int, Any]:
        """The compiled ``nlpsol`` of a structure (cached on the instance), with its
        ``slack`` flag, number of plane rows and wall-clock deadline callback."""
        key = (n, slots, cm.k_c, cm.k_d)
        if key in self._solvers:
            return self._solvers[key]
        import casadi as ca

        cfg = self.config
        ns = n + 1
        X = ca.SX.sym("X", 3 * n)
        slack = cm.k_c > cm.k_d
        A = ca.SX.sym("A", ns) if slack else ca.SX.sym("A", 0)
        ps = ca.SX.sym("ps", 3)
        pg = ca.SX.sym("pg", 3)
        Nrm = ca.SX.sym("N", ns * slots * 3)
        Off = ca.SX.sym("C", ns * slots)
        P = ca.vertcat(ps.T, ca.reshape(X, 3, n).T, pg.T)  # (n + 2, 3)
        f = path_cost_casadi(P, cm, abs_dz=A if slack else None, eps=cfg.eps)
        # plane rows: n_(k,s) . P_j - c_(k,s) for the free end points j of segment k
        point_of_row, plane_of_row = [], []
        for k in range(ns):
            for sl in range(slots):
                for j in (k, k + 1):
                    if 1 <= j <= n:
                        point_of_row.append(j)
                        plane_of_row.append(k * slots + sl)
        r = len(point_of_row)
        select = ca.DM(ca.Sparsity.triplet(r, n + 2, list(range(r)), point_of_row), 1.0)
        ends = ca.mtimes(select, P)  # (r, 3)
        normals = ca.reshape(Nrm, 3, ns * slots).T[plane_of_row, :]
        rows = [ca.sum2(normals * ends) - Off[plane_of_row]]
        if slack:
            dz = P[1:, 2] - P[:-1, 2]
            rows.append(A - dz)
            rows.append(A + dz)
        g = ca.vertcat(*rows)
        w = ca.vertcat(X, A)
        deadline = _deadline_callback(int(w.numel()), int(g.numel()), int(Nrm.numel() + Off.numel() + 6))
        opts = {
            "print_time": False,
            "ipopt.print_level": 0,
            "ipopt.sb": "yes",
            "ipopt.max_iter": cfg.max_iter,
            "ipopt.tol": cfg.tol,
            "ipopt.max_wall_time": cfg.max_wall_time,
            "iteration_callback": deadline,
            **{f"ipopt.{k}": v for k, v in cfg.ipopt_options},
        }
        solver = ca.nlpsol("refine", "ipopt", {"x": w, "p": ca.vertcat(ps, pg, Nrm, Off), "f": f, "g": g}, opts)
        entry = (solver, slack, r, deadline)
        self._solvers[key] = entry
        return entry

    def _near_and_radius(self, cur: np.ndarray, boxes: np.ndarray, radius: float) -> tuple[np.ndarray, int, float]:
        """The boxes near each segment of ``cur`` (shape (K - 1, M)), the largest number near one
        segment and the trust radius, halved until that number fits ``min_slots``."""
        ns = cur.shape[0] - 1
        if boxes.shape[0] and math.isfinite(radius):
            near = _near_boxes(cur, boxes, radius)
        else:
            near = np.full((ns, boxes.shape[0]), boxes.shape[0] > 0, dtype=bool)
        count = int(near.sum(axis=1).max()) if near.size else 0
        if math.isfinite(radius) and count > self.config.min_slots:
            # a smaller trust region this solve rather than compiling a larger structure
            while count > self.config.min_slots and radius > 1e-3:
                radius *= 0.5
                near = _near_boxes(cur, boxes, radius)
                count = int(near.sum(axis=1).max())
        return near, count, radius

    def _start_and_bounds(
        self, problem: Problem, cur: np.ndarray, x_cur: np.ndarray, radius: float, slack: bool, n_rows: int
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """IPOPT's start ``x0`` and bounds ``lbx``, ``ubx``, ``lbg``: the waypoints within the world
        and the trust region, the slacks ``a_k >= 0`` and the planes' ``margin``."""
        n = problem.n_waypoints
        ns = n + 1
        lo = np.tile(problem.world.lower, n)
        hi = np.tile(problem.world.upper, n)
        if math.isfinite(radius):
            lo = np.maximum(lo, x_cur - radius)
            hi = np.minimum(hi, x_cur + radius)
        x0 = np.clip(x_cur, lo, hi)
        if slack:
            dz = np.diff(cur[:, 2])
            x0 = np.concatenate([x0, np.abs(dz) + 1e-3])
            lbx = np.concatenate([lo, np.zeros(ns)])
            ubx = np.concatenate([hi, np.full(ns, np.inf)])
            lbg = np.concatenate([np.full(n_rows, self.config.margin), np.zeros(2 * ns)])
        else:
            lbx, ubx = lo, hi
            lbg = np.full(n_rows, self.config.margin)
        return x0, lbx, ubx, lbg

    def _solve_once(self, problem: Problem, cur: np.ndarray, radius: float, wall: float) -> tuple[np.ndarray, dict]:
        """One IPOPT solve with planes chosen from ``cur``; returns the new path and stats."""
        n = problem.n_waypoints
        boxes = problem.inflated_boxes
        lo_w, hi_w = problem.world.lower, problem.world.upper
        near, count, radius = self._near_and_radius(cur, boxes, radius)
        slots = self._slots(count)
        N, C = _plane_slots(cur, boxes, near, slots)
        solver, slack, n_rows, deadline = self._solver(n, slots, problem.cost)
        x_cur = cur[1:-1].reshape(-1)
        x0, lbx, ubx, lbg = self._start_and_bounds(problem, cur, x_cur, radius, slack, n_rows)
        par = np.concatenate([problem.start, problem.goal, N.reshape(-1), C.reshape(-1)])
        try:
            deadline.deadline = time.perf_counter() + wall
            sol = solver(x0=x0, p=par, lbx=lbx, ubx=ubx, lbg=lbg, ubg=np.inf)
            stats = dict(solver.stats())
            x = np.array(sol["x"]).reshape(-1)[: 3 * n]
        except RuntimeError as exc:  # CasADi raises on evaluation errors
            stats = {"return_status": f"error: {exc}".splitlines()[0][:120], "success": False}
            x = x_cur.copy()
        if not np.all(np.isfinite(x)):
            x = x_cur.copy()
            stats["success"] = False
        x = np.clip(x, np.tile(lo_w, n), np.tile(hi_w, n))
        out = cur.copy()
        out[1:-1] = x.reshape(n, 3)
        return out, stats

    # -- refinement inside a run --------------------------------------------------------------------
    def refine(self, run: Run, problem: Problem, path: np.ndarray) -> RefineReport:
        """Refine ``path`` inside ``run`` (which counts, keeps the incumbent and the trace).

        Parameters
        ----------
        run : Run
            The tracker of the solve this refinement is part of (the hybrid planner
            passes a phase of its own run); its budget bounds the refinement.
        problem : Problem
        path : ndarray, shape (n_waypoints + 2, 3)
            The path to refine; it need not be feasible.

        Returns
        -------
        RefineReport
        """
        cur = np.array(path, dtype=float)
        if cur.shape != (problem.n_waypoints + 2, 3):
            raise ValueError(f"nlp: path must have shape ({problem.n_waypoints + 2}, 3), got {cur.shape}")
        state = self._start_refinement(run, problem, cur)
        if problem.n_waypoints == 0:
            state.message = "no free waypoints: nothing to refine"
            return state.report()
        while not self._refine_step(run, problem, state):
            pass
        if not state.message:
            state.message = state.status.value.replace("_", " ")
        return state.report()

    def _start_refinement(self, run: Run, problem: Problem, cur: np.ndarray) -> _Refinement:
        """The state of a refinement of ``cur``: its exact check (one counted evaluation) and the
        initial trust radius, ``trust_radius`` times the start-goal distance."""
        c, v, _ = run.evaluate(cur[None])
        cur_cost = float(c[0])
        dist = float(np.linalg.norm(problem.goal - problem.start)) or 1.0
        radius = math.inf if self.config.trust_radius is None else self.config.trust_radius * dist
        return _Refinement(cur, cur_cost, float(v[0]), bool(v[0] == 0.0), cur_cost, radius)

    def _refine_step(self, run: Run, problem: Problem, state: _Refinement) -> bool:
        """One solve of the sequential convex loop, its exact check and its verdict; True when
        the refinement stops (``state`` then holds the outcome)."""
        wall = self._time_for_solve(run, state)
        if wall is None:
            return True
        new, st = self._solve_once(problem, state.cur, state.radius, wall)
        state.count_solve(st)
        c, v, _ = run.evaluate(new[None])
        if not math.isfinite(float(v[0])):
            # the evaluation budget cut the check (an evaluated path has a finite violation)
            state.finish(PlanStatus.BUDGET_EXHAUSTED, "evaluation budget reached during refinement")
            return True
        stop = state.judge(new, float(c[0]), float(v[0]), bool(st.get("success", False)), self.config.rtol)
        if run.iteration_done() or stop:
            if not stop:
                state.budget_reached(run)
            return True
        return False

    def _time_for_solve(self, run: Run, state: _Refinement) -> float | None:
        """The seconds the next solve may take, or None (with ``state``'s outcome set) when the
        refinement stops first: the budget, ``max_solves``, ``repair_solves`` or no time left."""
        cfg = self.config
        if run.should_stop():
            state.budget_reached(run)
            return None
        if state.solves >= cfg.max_solves:
            status = PlanStatus.CONVERGED if state.feasible else PlanStatus.NO_FEASIBLE_FOUND
            state.finish(status, f"stopped after max_solves={cfg.max_solves} solves")
            return None
        if not state.feasible and state.solves >= cfg.repair_solves:
            message = f"no feasible path after repair_solves={cfg.repair_solves} solves"
            state.finish(PlanStatus.NO_FEASIBLE_FOUND, message)
            return None
        wall = run.remaining_seconds()
        if wall < 0.005:
            state.finish(PlanStatus.BUDGET_EXHAUSTED, "no time left for a solve")
            return None
        return wall

    # -- the Planner interface ----------------------------------------------------------------------
    def search(self, run: Run, rng: np.random.Generator, initial: np.ndarray | None) -> PlanResult | None:
        """Refine ``initial`` inside ``run``; without one, refine :func:`default_starts`
        (the planar route around the obstacles, then the line lifted over them; the
        exactly feasible ones first, which costs one evaluation each) and keep the
        better.

        See :meth:`planners.base.PlannerBase.search`; ``rng`` is unused (the planner
        is deterministic). The compilation of the problem's structure
        (:meth:`prepare`, paid when the structure is new) is inside the budget. The
        result's ``status`` is the winning refinement's (``SOLVER_FAILED`` when
        IPOPT failed and the initial path is returned); ``extras`` holds its
        :meth:`RefineReport.as_extras`, ``start_from`` and ``setup_s``. An
        infeasible ``initial`` that the refinement cannot repair is followed, budget
        permitting, by refinements of the default starts.
        """
        problem = run.problem
        run.extras["setup_s"] = self.prepare(problem)
        if initial is not None:
            starts = [("initial", initial)]
        else:
            starts = default_starts(problem)
            if len(starts) > 1 and not run.should_stop():
                # feasible starts first (counted evaluations): a repair may fail and cost time
                _, viol, _ = run.evaluate(np.stack([p for _, p in starts]))
                starts = [starts[i] for i in np.argsort(viol > 0, kind="stable")]
        if run.should_stop():
            return None
        reps: list[tuple[str, RefineReport]] = []
        for source, path in starts:
            if reps and run.should_stop():
                break
            reps.append((source, self.refine(run, problem, path)))
        if initial is not None and not reps[0][1].feasible:
            # an infeasible warm start that could not be repaired: try the default starts
            for source, path in default_starts(problem):
                if run.should_stop():
                    break
                reps.append((f"{source} (the initial path could not be repaired)", self.refine(run, problem, path)))
        feasible = [sr for sr in reps if sr[1].feasible]
        source, rep = min(feasible, key=lambda sr: sr[1].final_cost) if feasible else reps[-1]
        run.extras.update(rep.as_extras())
        run.extras["start_from"] = source
        run.extras["starts_refined"] = len(reps)
        status = PlanStatus.STOPPED_BY_CALLBACK if run.stopped_by_callback else rep.status
        return run.result(status, rep.message)
