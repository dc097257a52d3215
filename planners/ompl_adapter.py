"""Adapters to OMPL's optimizing sampling-based planners (``make("ompl:RRTstar")`` etc.).

Needs the optional extra ``uavplan[ompl]`` (the ``ompl`` wheel from PyPI, 2.0.1).

What OMPL sees
--------------
* a 3D real vector state space over the world's bounds;
* a state validity checker and an exact **motion validator** (a Python subclass of
  ``ompl.base.MotionValidator``) that test points and segments through the shared
  model, :meth:`planners.problem.Problem.evaluate`, on a one-segment path (exact
  closed-box slab test against the obstacles grown by ``clearance``, and the bounds):
  no sampling at a validity-checking resolution, so every OMPL edge is exactly as
  feasible as the same segment in a PSO/DE path. (EIT*, which checks edges itself at
  the resolution, would need inflated boxes; the 2.0.1 wheel has neither EIT* nor
  AIT*, :data:`ALGORITHMS` lists what the adapter accepts where installed.);
* the **path length** objective. OMPL's C++ planners cannot use a cost-to-go heuristic
  set from Python, and a Python Eq. 1 objective (an ``ob.OptimizationObjective``
  subclass with an Eq. 1 ``motionCost``) slows OMPL down: in the same time RRT* runs
  several times fewer iterations and ends with a worse raw Eq. 1 cost (measured in the
  README, section "The reference planners"), so OMPL optimises length; whatever it
  optimised, the **reported cost is the Eq. 1 cost of the returned path through the
  shared model** (``Problem.evaluate``), and the returned path is the best by Eq. 1
  among OMPL's successive solutions and their simplification.

Budget, evaluations and trace
-----------------------------
OMPL does not evaluate paths of our model; it checks segments. One PSO/DE path
evaluation checks ``n_waypoints + 1`` segments, so the adapter counts
**evaluations = ceil(segment checks / (n_waypoints + 1))** (point-validity checks of
samples, much cheaper than a segment test, are not counted). An evaluation budget
``E`` allows ``E * (n_waypoints + 1)`` segment checks: the motion validator refuses
(answers "invalid" without testing, which can only make OMPL more cautious) every
check beyond it and terminates the planner. Seconds are kept by OMPL's C++ timed
termination condition (no Python call per planner iteration). Planning gets
``1 - simplify_share`` of the budget; OMPL's path simplifier
(``PathSimplifier.simplify``, shortcutting, vertex reduction and smoothing) then
works on the best path within the rest, so simplification is *inside* the budget
(with ``simplify_each``, as registered for BIT*, every intermediate solution is
also simplified briefly inside the planning budget). Under an evaluation budget the
simplifier is stopped by segment checks only, never by the clock, so the run stays
reproducible.

The planner runs in slices (repeated ``solve`` calls continue the same tree or
roadmap): a slice ends every ``slice_checks`` segment checks, and for BIT* at every
improvement of its solution (``setStopOnSolnImprovement``). After
:data:`IDLE_SLICES` slices in a row that the planner ended by itself without a check or
a new solution, the planning ends: BIT* returns so once no sample can improve its
solution, and an evaluation budget alone would otherwise never end. A path longer than
:data:`SIMPLIFY_MAX_VERTICES` loses its redundant vertices (OMPL's ``reduceVertices``,
counted checks) before OMPL's ``simplify``, which compares all pairs of vertices per step
without looking at the budget. After each slice the
current solution is evaluated through the shared model (not counted as an
evaluation: it only reports) and offered to the :class:`~planners.base.Run`, which
keeps the incumbent and the anytime trace, and the callback is called (one slice is
one iteration).

Seeding and determinism
-----------------------
OMPL's random generators are seeded from one **process-global** seed
(``ompl.util.RNG.setSeed``); it is the only way to seed them from Python. Each solve
draws a seed from its ``numpy.random.Generator`` and sets it, so the same seed and
an *evaluation* budget give the same path (checked by the tests) for every adapter
except PRM*: it grows its roadmap deterministically but looks for solutions in a
second thread every millisecond, so which solution it reports depends on thread
timing (the instance attribute ``reproducible`` is False for it). With a time budget
OMPL is not deterministic. ``anytime`` is False: OMPL's solutions improve in path length,
their Eq. 1 cost need not fall, so more budget can give a (slightly) worse Eq. 1
result. ``counts_evaluations_exactly`` is False: the budget is never exceeded but
simplification may leave some of it unspent.

The returned polyline has any number ``K >= 2`` of vertices (the contract of
:attr:`PlanResult.path`).

On a problem with a turn radius
-------------------------------
``ompl:*`` plan **polylines**. On ``Problem(turn_radius=R, start_heading=psi)`` their
segments are still checked as straight segments (against the same obstacles, grown by
``clearance``: :func:`polyline_problem`), but every path they return is **judged by the
flyable model**, ``problem.evaluate`` of the turn-radius problem: its reported cost is the
Eq. 1 cost of the path as flown (fillets of radius ``R``, the first turn from ``psi``) and
it is feasible only if that flown path is. A polyline whose corners have no room for
their fillets, or whose rounded corners meet a box, is infeasible, and then the result is
``NO_FEASIBLE_FOUND`` even though OMPL solved its (polyline) problem.

The curvature-constrained adapters ``ompl-vo:*`` (:class:`VanaOwenPlanner`) plan in
OMPL's ``VanaOwenStateSpace`` instead; see there.

Measured
--------
Success and median Eq. 1 cost of the OMPL planners beside the PSO, DE and the others on
the 20 paper problems at wall-clock budgets of 0.1, 0.5 and 2 s are in
``results/REPORT.md``, section "Anytime quality"; their overrun of a time budget in the
README, section "The planner interface".
"""

from __future__ import annotations

import dataclasses
import importlib.util
import math
from dataclasses import dataclass
from typing import Any

import numba
import numpy as np

from .base import PlannerBase, PlanResult, PlanStatus, Run, register_warm_up
from .problem import Problem

__all__ = [
    "OMPLConfig",
    "OMPLPlanner",
    "VanaOwenConfig",
    "VanaOwenPlanner",
    "ALGORITHMS",
    "ompl_available",
    "polyline_problem",
    "MISSING_MESSAGE",
]

#: OMPL planners the adapter accepts, where the installed OMPL has them.
ALGORITHMS = (
    "RRTstar",
    "InformedRRTstar",
    "SORRTstar",
    "BITstar",
    "ABITstar",
    "AITstar",
    "EITstar",
    "PRMstar",
    "LazyPRMstar",
    "FMT",
    "BFMT",
    "AORRTC",
)

#: The error message when the extra is missing.
MISSING_MESSAGE = "ompl extra not installed: pip install 'uavplan[ompl]'"


def ompl_available() -> bool:
    """Whether the ``ompl`` package can be imported (without importing it)."""
    return importlib.util.find_spec("ompl") is not None


def _import_ompl():
    if not ompl_available():
        raise ValueError(MISSING_MESSAGE)
    try:
        from ompl import base as ob
        from ompl import geometric as og
        from ompl import util as ou
    except ImportError as exc:  # pragma: no cover - broken installation
        raise ValueError(f"{MISSING_MESSAGE} ({exc})") from exc
    return ob, og, ou


def polyline_problem(problem: Problem) -> Problem:
    """``problem`` with its path flown as the polyline itself (no turn radius, no start heading).

    Same world, obstacles, clearance, cost model, limits and moving boxes; ``problem``
    itself when it has no turn radius.
    """
    if problem.turn_radius is None:
        return problem
    return dataclasses.replace(problem, turn_radius=None, start_heading=None)


@dataclass(frozen=True)
class OMPLConfig:
    """Settings of the OMPL adapter.

    Parameters
    ----------
    algorithm : str
        An OMPL geometric planner from :data:`ALGORITHMS` present in the installed OMPL.
    simplify : bool
        Simplify the best path with OMPL's ``PathSimplifier`` inside the budget.
    simplify_share : float
        Fraction of the budget (seconds and segment checks) kept for simplification,
        in [0, 0.9].
    slice_checks : int
        Segment checks per slice (one slice = one iteration: trace point, callback).
    range_m : float or None
        Maximum edge length for RRT-type planners (metres); OMPL's default when None.
    simplify_each : bool
        Also simplify every new intermediate solution (for at most ``simplify_each_s``
        seconds and ``simplify_each_checks`` checks, inside the planning budget), so the
        trace shows what a simplified path costs at each moment, not only at the end.
        On the 20 paper problems it lowers BIT*'s median Eq. 1 cost and not RRT*'s or
        PRM*'s (measured in the README, section "The reference planners"), so it is on
        only in the registered ``ompl:BITstar`` (whose few, long slices gain most from
        it).
    simplify_each_s : float
        Seconds allowed for each intermediate simplification under a time budget (> 0).
    simplify_each_checks : int
        Segment checks allowed for each intermediate simplification (>= 1).
    """

    algorithm: str = "RRTstar"
    simplify: bool = True
    simplify_share: float = 0.1
    slice_checks: int = 600
    range_m: float | None = None
    simplify_each: bool = False
    simplify_each_s: float = 0.01
    simplify_each_checks: int = 300

    def __post_init__(self) -> None:
        if self.algorithm not in ALGORITHMS:
            raise ValueError(f"OMPLConfig.algorithm: unknown {self.algorithm!r}; known: {', '.join(ALGORITHMS)}")
        if not isinstance(self.simplify, bool):
            raise ValueError(f"OMPLConfig.simplify: expected a bool, got {self.simplify!r}")
        s = self.simplify_share
        if isinstance(s, bool) or not isinstance(s, (int, float)) or not 0.0 <= s <= 0.9:
            raise ValueError(f"OMPLConfig.simplify_share: must be in [0, 0.9], got {s!r}")
        c = self.slice_checks
        if isinstance(c, bool) or not isinstance(c, (int, np.integer)) or c < 1:
            raise ValueError(f"OMPLConfig.slice_checks: must be an integer >= 1, got {c!r}")
        if not isinstance(self.simplify_each, bool):
            raise ValueError(f"OMPLConfig.simplify_each: expected a bool, got {self.simplify_each!r}")
        q = self.simplify_each_s
        if isinstance(q, bool) or not isinstance(q, (int, float)) or not math.isfinite(q) or q <= 0:
            raise ValueError(f"OMPLConfig.simplify_each_s: must be a number > 0, got {q!r}")
        c = self.simplify_each_checks
        if isinstance(c, bool) or not isinstance(c, (int, np.integer)) or c < 1:
            raise ValueError(f"OMPLConfig.simplify_each_checks: must be an integer >= 1, got {c!r}")
        r = self.range_m
        if r is not None and (isinstance(r, bool) or not isinstance(r, (int, float)) or not math.isfinite(r) or r <= 0):
            raise ValueError(f"OMPLConfig.range_m: must be a number > 0 or None, got {r!r}")


#: Planners that look for solutions in a second thread (timing-dependent results).
_THREADED = ("PRMstar", "LazyPRMstar")
#: Slices in a row that a planner ends by itself without a segment check or a new
#: solution, after which it has nothing left to do: BIT* returns so at once, again and
#: again, once no sample can improve its solution (a free straight line, or in the
#: Vana-Owen space the direct curve), which an evaluation budget alone would never end.
IDLE_SLICES = 10
#: The most vertices a path handed to OMPL's ``PathSimplifier.simplify`` has: its
#: ``collapseCloseVertices`` compares every pair of vertices per step without looking at
#: the termination condition, so the 1424-vertex straight path Informed RRT* grows on a
#: free line kept it busy for minutes past the budget. A longer path first loses its
#: redundant vertices (:meth:`OMPLPlanner._reduce`).
SIMPLIFY_MAX_VERTICES = 200


class _Checks:
    """Segment-check counter and limit shared by the motion validator and the solve loop."""

    def __init__(self, limit: float) -> None:
        self.count = 0
        self.limit = limit
        self.slice_end = math.inf
        self.ptc: Any = None

    def take(self) -> bool:
        """Count one check if the budget allows it; end the slice when due."""
        if self.count >= self.limit:
            if self.ptc is not None:
                self.ptc.terminate()
            return False
        self.count += 1
        if self.ptc is not None and (self.count >= self.slice_end or self.count >= self.limit):
            self.ptc.terminate()
        return True


class OMPLPlanner(PlannerBase):
    """An OMPL optimizing planner on the shared model (``make("ompl:RRTstar")`` etc.).

    Parameters
    ----------
    seed : int, optional
        Seed of the random stream; each :meth:`solve` sets OMPL's global seed from it.
    **overrides
        Any :class:`OMPLConfig` field, e.g. ``algorithm="BITstar"``, ``simplify=False``.

    Raises
    ------
    ValueError
        If the ``ompl`` extra is not installed, the algorithm is unknown or missing
        from the installed OMPL, or a parameter is invalid.

    Examples
    --------
    >>> from planners import Budget, make
    >>> from experiments.scenarios import paper
    >>> result = make("ompl:RRTstar", seed=0).solve(paper(0).problem(0), Budget(seconds=0.2))
    >>> result.feasible
    True
    """

    name = "ompl"
    anytime = False
    stochastic = True
    accepts_initial = False
    #: The evaluation budget is never exceeded, but may be left partly unspent.
    counts_evaluations_exactly = False
    #: Same seed + evaluation budget give the same path (set per instance: False for
    #: PRM*, whose solutions are found by a second thread, so depend on its timing).
    reproducible = True
    #: Any number of vertices: OMPL plans even without free waypoints.
    waypoint_planner = False

    def __init__(self, seed: int | None = None, **overrides: Any) -> None:
        super().__init__(seed)
        self.config = self.configure("ompl", OMPLConfig(), overrides)
        _, og, _ = _import_ompl()
        if not hasattr(og, self.config.algorithm):
            raise ValueError(f"ompl: the installed OMPL has no planner {self.config.algorithm!r}")
        self.name = f"ompl:{self.config.algorithm}"
        self.reproducible = self.config.algorithm not in _THREADED

    # -- construction of the OMPL problem ------------------------------------------------
    def _setup(self, problem: Problem, checks: _Checks):
        ob, og, _ = _import_ompl()
        problem = polyline_problem(problem)  # OMPL's edges are straight segments (see the module notes)
        space = ob.RealVectorStateSpace(3)
        bounds = ob.RealVectorBounds(3)
        for a in range(3):
            bounds.setLow(a, float(problem.world.lower[a]))
            bounds.setHigh(a, float(problem.world.upper[a]))
        space.setBounds(bounds)
        si = ob.SpaceInformation(space)
        seg = np.empty((1, 2, 3))

        def state_valid(s) -> bool:
            seg[0, 0] = seg[0, 1] = (s[0], s[1], s[2])
            return bool(problem.evaluate(seg)[1][0] == 0.0)

        class ExactMotionValidator(ob.MotionValidator):
            """Exact segment test through the shared model, counted against the budget."""

            def checkMotion(self, s1, s2) -> bool:  # noqa: N802 - OMPL's name
                if not checks.take():
                    return False
                seg[0, 0] = (s1[0], s1[1], s1[2])
                seg[0, 1] = (s2[0], s2[1], s2[2])
                return bool(problem.evaluate(seg)[1][0] == 0.0)

        si.setStateValidityChecker(state_valid)
        validator = ExactMotionValidator(si)
        si.setMotionValidator(validator)
        si.setup()
        pdef = ob.ProblemDefinition(si)
        start, goal = si.allocState(), si.allocState()
        for a in range(3):
            start[a] = float(problem.start[a])
            goal[a] = float(problem.goal[a])
        pdef.setStartAndGoalStates(start, goal)
        objective = ob.PathLengthOptimizationObjective(si)
        pdef.setOptimizationObjective(objective)
        planner = getattr(og, self.config.algorithm)(si)
        if self.config.range_m is not None and hasattr(planner, "setRange"):
            planner.setRange(float(self.config.range_m))
        if hasattr(planner, "setStopOnSolnImprovement"):
            planner.setStopOnSolnImprovement(True)
        planner.setProblemDefinition(pdef)
        planner.setup()
        # keep every OMPL object alive for the whole solve
        return ob, og, {"space": space, "si": si, "validator": validator, "pdef": pdef,
                        "objective": objective, "planner": planner, "states": (start, goal)}

    @staticmethod
    def _points(path, keep: dict | None = None) -> np.ndarray:
        """The vertices of an OMPL path, shape (K, 3) (``keep``: the solve's OMPL objects)."""
        return np.array([[s[0], s[1], s[2]] for s in path.getStates()], dtype=float).reshape(-1, 3)

    def _judge(self, problem: Problem) -> Problem:
        """The problem whose model gives the cost and feasibility of a returned path."""
        return problem

    def _offer(self, run: Run, problem: Problem, pts: np.ndarray) -> float:
        if pts.shape[0] < 2:
            return math.inf
        pts = pts.copy()
        pts[0], pts[-1] = problem.start, problem.goal  # OMPL copies them; make it exact
        costs, viol, raw = problem.evaluate_full(pts[None])
        run.offer(pts, float(costs[0]), float(viol[0]), float(raw[0]))
        return float(costs[0])

    def _simplify(
        self, ob, og, keep: dict, checks: _Checks, pts: np.ndarray, seconds: float, max_checks: float
    ) -> np.ndarray:
        """OMPL's ``PathSimplifier.simplify`` on a copy of ``pts`` for at most ``seconds``,
        ``max_checks`` segment checks and the checks left; returns the simplified polyline."""
        si = keep["si"]
        states = []
        for p in pts:
            s = si.allocState()
            for a in range(3):
                s[a] = float(p[a])
            states.append(s)
        keep.setdefault("path_states", []).append(states)  # alive as long as OMPL may read them
        path = og.PathGeometric(si, states)
        ptc = ob.timedPlannerTerminationCondition(min(seconds, 1e6))
        end = checks.slice_end
        checks.slice_end = checks.count + max_checks
        checks.ptc = ptc
        try:
            simplifier = og.PathSimplifier(si, keep["pdef"].getGoal(), keep["objective"])
            if path.getStateCount() > SIMPLIFY_MAX_VERTICES:
                self._reduce(simplifier, path, ptc)
            if path.getStateCount() <= SIMPLIFY_MAX_VERTICES:
                simplifier.simplify(path, ptc)
        finally:
            checks.ptc = None
            checks.slice_end = end
        return self._points(path)

    @staticmethod
    def _reduce(simplifier, path, ptc) -> None:
        """Remove redundant vertices of a long ``path`` (OMPL's ``reduceVertices``, each
        step one counted segment check between two vertices, a range of them replaced by
        the segment when it is free) until it has at most :data:`SIMPLIFY_MAX_VERTICES`
        or a round removes none; stops with ``ptc`` (the budget)."""
        while not ptc.eval() and path.getStateCount() > SIMPLIFY_MAX_VERTICES:
            before = path.getStateCount()
            simplifier.reduceVertices(path)
            if path.getStateCount() >= before:
                return

    # -- solve -----------------------------------------------------------------------------
    def search(self, run: Run, rng: np.random.Generator, initial: np.ndarray | None) -> PlanResult | None:
        """Plan with OMPL until ``run``'s budget is spent; the best path by Eq. 1 is kept.

        See :meth:`planners.base.PlannerBase.search`. ``initial`` is ignored (OMPL's
        planners take no initial path; ``accepts_initial`` is False). An iteration
        budget counts slices.
        """
        problem, budget = run.problem, run.budget
        cfg = self.config
        ob, og, ou = _import_ompl()
        judge = self._judge(problem)
        segs = problem.n_waypoints + 1
        total = math.inf if budget.evaluations is None else budget.evaluations * segs
        share = cfg.simplify_share if cfg.simplify else 0.0
        plan_limit = total if not math.isfinite(total) else math.floor(total * (1.0 - share))
        checks = _Checks(plan_limit)

        def sync() -> None:
            run.evaluations = math.ceil(checks.count / segs)

        seed = int(rng.integers(1, 2**31 - 1))
        level = ou.getLogLevel()
        ou.setLogLevel(ou.LOG_NONE)
        try:
            ou.RNG.setSeed(seed)
            ob, og, keep = self._setup(problem, checks)
            planner, pdef, si = keep["planner"], keep["pdef"], keep["si"]
            plan_seconds = math.inf if budget.seconds is None else budget.seconds * (1.0 - share)
            status_text = ""
            slices = 0
            last_pts = np.empty((0, 3))
            solved = False
            idle, solution = 0, None
            while True:
                remaining = plan_seconds - run.elapsed()
                if checks.count >= checks.limit or remaining <= 0 or run.should_stop() or idle >= IDLE_SLICES:
                    break
                checks.slice_end = checks.count + cfg.slice_checks
                ptc = ob.timedPlannerTerminationCondition(min(remaining, 1e6))
                checks.ptc = ptc
                before = checks.count
                status = planner.solve(ptc)
                checks.ptc = None
                by_itself = checks.count == before and not ptc.eval()
                status_text = str(status.asString()) if hasattr(status, "asString") else str(status)
                slices += 1
                sync()
                pts = self._points(pdef.getSolutionPath(), keep) if pdef.hasExactSolution() else None
                same = (pts is None) == (solution is None) and (pts is None or np.array_equal(pts, solution))
                idle = idle + 1 if by_itself and same else 0
                solution = pts
                if pts is not None:
                    solved = True
                    self._offer(run, judge, pts)
                    if cfg.simplify and cfg.simplify_each and not np.array_equal(pts, last_pts):
                        # a quick simplification of each new solution, inside the planning budget
                        # (capped in segment checks, and in seconds only under a time budget,
                        # so evaluation-budget runs stay reproducible)
                        last_pts = pts
                        quick = 1e6 if budget.seconds is None else min(cfg.simplify_each_s, plan_seconds - run.elapsed())
                        if quick > 0 and checks.count < checks.limit:
                            simple = self._simplify(ob, og, keep, checks, pts, quick, cfg.simplify_each_checks)
                            sync()
                            self._offer(run, judge, simple)
                elif status_text in ("Invalid start", "Invalid goal", "Unrecognized goal type", "Crash"):
                    run.extras.update({"algorithm": cfg.algorithm, "ompl_status": status_text})
                    return run.result(PlanStatus.SOLVER_FAILED, f"OMPL: {status_text}")
                if run.iteration_done():
                    break
            # simplification of the Eq. 1 incumbent, inside the rest of the budget
            simplified = False
            if cfg.simplify and run.best_path is not None and not run.stopped_by_callback:
                checks.limit = total
                checks.slice_end = math.inf
                left = math.inf if budget.seconds is None else budget.seconds - run.elapsed()
                if left > 0 and checks.count < checks.limit:
                    simple = self._simplify(ob, og, keep, checks, run.best_path, left, math.inf)
                    sync()
                    self._offer(run, judge, simple)
                    simplified = True
            sync()
        finally:
            ou.setLogLevel(level)
        run.extras.update(
            {
                "algorithm": cfg.algorithm,
                "ompl_status": status_text,
                "slices": slices,
                "segment_checks": checks.count,
                "simplified": simplified,
                "ompl_seed": seed,
                "n_vertices": int(run.best_path.shape[0]) if run.best_path is not None else 0,
            }
        )
        if not solved and run.best_path is None and not run.stopped_by_callback:
            return run.result(PlanStatus.NO_FEASIBLE_FOUND, f"OMPL found no exact solution ({status_text or 'no time'})")
        return run.result()


# ----------------------------------------------------------------------------------------------
# curvature-constrained planning: OMPL's Vana-Owen state space


@numba.njit(cache=True)
def _point_free(x: float, y: float, z: float, boxes: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> bool:
    """Whether ``(x, y, z)`` lies in the closed bounds ``[lo, hi]`` and in no closed box of ``boxes`` (M, 6)."""
    if x < lo[0] or x > hi[0] or y < lo[1] or y > hi[1] or z < lo[2] or z > hi[2]:
        return False
    for i in range(boxes.shape[0]):
        if boxes[i, 0] <= x <= boxes[i, 3] and boxes[i, 1] <= y <= boxes[i, 4] and boxes[i, 2] <= z <= boxes[i, 5]:
            return False
    return True


def _warm_up_point_free() -> None:
    lo, hi = np.zeros(3), np.ones(3)
    _point_free(0.5, 0.5, 0.5, np.zeros((1, 6)), lo, hi)


register_warm_up("ompl-vo", _warm_up_point_free)

#: Planners whose informed sampler needs a path-length objective on a real-vector-like
#: space (OMPL's ``PathLengthDirectInfSampler`` refuses the Vana-Owen space): they get
#: the same length objective written in Python, which falls back on rejection sampling.
_INFORMED = ("InformedRRTstar", "SORRTstar", "BITstar", "ABITstar", "AITstar", "EITstar")


@dataclass(frozen=True)
class VanaOwenConfig(OMPLConfig):
    """Settings of the Vana-Owen adapter: those of :class:`OMPLConfig` (without
    simplification) and the resolution of the motion checks.

    Parameters
    ----------
    resolution_m : float
        Spacing (metres of curve) of the states checked along every motion (> 0).
    chord_tol_m : float
        Largest distance (metres) of the returned polyline from the Vana-Owen curve (> 0).
    goal_yaws : int
        Goal headings: the goal is the goal position at any of ``goal_yaws`` evenly spaced
        headings (pitch 0) (>= 1).
    """

    simplify: bool = False
    resolution_m: float = 1.0
    chord_tol_m: float = 0.05
    goal_yaws: int = 16

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.simplify:
            raise ValueError(
                "VanaOwenConfig.simplify: not supported (OMPL's shortcutting in this space costs one "
                "Vana-Owen path per try, as the planner's own edges)"
            )
        for name in ("resolution_m", "chord_tol_m"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v <= 0:
                raise ValueError(f"VanaOwenConfig.{name}: must be a number > 0, got {v!r}")
        g = self.goal_yaws
        if isinstance(g, bool) or not isinstance(g, (int, np.integer)) or g < 1:
            raise ValueError(f"VanaOwenConfig.goal_yaws: must be an integer >= 1, got {g!r}")


class VanaOwenPlanner(OMPLPlanner):
    """An OMPL planner in ``VanaOwenStateSpace`` (``make("ompl-vo:RRTstar")``, ``"ompl-vo:BITstar"``).

    Curvature-constrained planning for a problem with a turn radius. OMPL's Vana-Owen
    space (states ``x, y, z, pitch, yaw``) joins two states by the shortest 3D Dubins
    curve of Vana et al. (ICRA 2020) as combined by Moll: horizontal turns and vertical
    pull-ups whose combined curvature is at most ``1 / R``, pitch within
    ``[-max_pitch, max_pitch]``. Here ``R = problem.turn_radius`` and ``max_pitch =
    atan(problem.max_slope)`` (``tan(40 deg)`` by default, as the flyable model).

    What OMPL sees
    --------------
    * the start state: the problem's start, heading ``problem.start_heading`` (the
      heading from start to goal when None), pitch 0;
    * the goal: the goal position at any of ``goal_yaws`` headings, pitch 0
      (``ob.GoalStates``; the path ends exactly at the goal);
    * state validity: the point is inside the world's bounds and in no box of the
      shared model's obstacles grown by ``clearance`` **plus a margin**
      ``m = 0.55 resolution_m + chord_tol_m``;
    * motions: OMPL's ``VanaOwenMotionValidator`` checks states every ``resolution_m``
      metres of curve (OMPL's ``validSegmentCount``: ``ceil(length / resolution)`` equal
      steps of the curve parameter, close to equal arc lengths: measured in the README,
      section "The reference planners"), counted against the budget by a Python wrapper.
      Any point of the curve lies within half a step of a checked state, and the
      returned polyline within ``chord_tol_m`` of the curve, so the margin makes the
      check **conservative by at most ``m``** (0.6 m with the defaults) and never calls
      a colliding curve free;
    * the path-length objective (the Vana-Owen curve length; for BIT* and the other
      informed planners the same objective written in Python, see :data:`_INFORMED`).

    What it returns
    ---------------
    The **dense Vana-Owen path**: the solution's curve sampled into chords of equal
    parameter steps, at most ``sqrt(8 R chord_tol_m)`` metres long (a chord of a curve of
    curvature <= 1/R is then within ``chord_tol_m`` of it), ``K >= 2`` points. The curve is
    flyable by construction (curvature <= 1/R, pitch within the limit), so its **cost and
    feasibility come from the polyline problem of the same world**
    (:func:`polyline_problem`: exact segment test against the boxes grown by
    ``clearance``, Eq. 1 of the polyline), not from the flyable model: the flyable model
    would round each chord's tiny corner again with radius ``R`` and find no room
    (``2 R tan(a/2) > 2 R sin(a/2)``). The result records ``turn_radius``,
    ``max_pitch_deg``, ``resolution_m`` and ``margin_m`` in ``extras``.

    Budget, seeding and trace are those of :class:`OMPLPlanner` with one *motion* check as
    one segment check. No simplification (``simplify`` must stay False).

    Parameters
    ----------
    seed : int, optional
    **overrides
        Any :class:`VanaOwenConfig` field.

    Raises
    ------
    ValueError
        As :class:`OMPLPlanner`; at :meth:`solve`, if the problem has no turn radius.
    """

    name = "ompl-vo"

    def __init__(self, seed: int | None = None, **overrides: Any) -> None:
        PlannerBase.__init__(self, seed)
        self.config = self.configure("ompl-vo", VanaOwenConfig(), overrides)
        _, og, _ = _import_ompl()
        if not hasattr(og, self.config.algorithm):
            raise ValueError(f"ompl-vo: the installed OMPL has no planner {self.config.algorithm!r}")
        self.name = f"ompl-vo:{self.config.algorithm}"
        self.reproducible = self.config.algorithm not in _THREADED

    def margin(self) -> float:
        """Metres added to the clearance for the state checks (see the class notes)."""
        return 0.55 * self.config.resolution_m + self.config.chord_tol_m

    @staticmethod
    def max_pitch(problem: Problem) -> float:
        """The pitch limit (radians) of ``problem``: ``atan(max_slope)``, ``tan(40 deg)`` by default."""
        from .flyable import DEFAULT_MAX_SLOPE

        return math.atan(DEFAULT_MAX_SLOPE if problem.max_slope is None else problem.max_slope)

    def _judge(self, problem: Problem) -> Problem:
        return polyline_problem(problem)

    def _setup(self, problem: Problem, checks: _Checks):
        ob, og, _ = _import_ompl()
        cfg = self.config
        space = ob.VanaOwenStateSpace(float(problem.turn_radius), self.max_pitch(problem))
        bounds = ob.RealVectorBounds(3)
        for a in range(3):
            bounds.setLow(a, float(problem.world.lower[a]))
            bounds.setHigh(a, float(problem.world.upper[a]))
        space.setBounds(bounds)
        si = ob.SpaceInformation(space)
        m = self.margin()
        boxes = np.ascontiguousarray(problem.inflated_boxes, dtype=float).copy()
        boxes[:, :3] -= m
        boxes[:, 3:] += m
        lo = np.ascontiguousarray(problem.world.lower, dtype=float).copy()
        hi = np.ascontiguousarray(problem.world.upper, dtype=float).copy()

        def state_valid(s) -> bool:
            return bool(_point_free(s[0], s[1], s[2], boxes, lo, hi))

        si.setStateValidityChecker(state_valid)
        si.setStateValidityCheckingResolution(cfg.resolution_m / space.getMaximumExtent())
        inner = ob.VanaOwenMotionValidator(si)

        class CountedMotionValidator(ob.MotionValidator):
            """OMPL's Vana-Owen motion check, counted against the budget."""

            def checkMotion(self, s1, s2) -> bool:  # noqa: N802 - OMPL's name
                return checks.take() and bool(inner.checkMotion(s1, s2))

        validator = CountedMotionValidator(si)
        si.setMotionValidator(validator)
        si.setup()
        pdef = ob.ProblemDefinition(si)
        start = si.allocState()
        for a in range(3):
            start[a] = float(problem.start[a])
        start[3] = 0.0
        d = problem.goal - problem.start
        heading = problem.start_heading
        yaw = math.atan2(d[1], d[0]) if heading is None else float(heading)
        start.setYaw((yaw + math.pi) % (2.0 * math.pi) - math.pi)  # OMPL's SO(2) bounds: [-pi, pi)
        pdef.addStartState(start)
        goal = ob.GoalStates(si)
        goal_states = []
        for k in range(cfg.goal_yaws):
            g = si.allocState()
            for a in range(3):
                g[a] = float(problem.goal[a])
            g[3] = 0.0
            g.setYaw(-math.pi + 2.0 * math.pi * k / cfg.goal_yaws)
            goal.addState(g)
            goal_states.append(g)
        pdef.setGoal(goal)
        if cfg.algorithm in _INFORMED:

            class CurveLength(ob.OptimizationObjective):
                """Path length in the Vana-Owen space (OMPL's informed sampler refuses the space)."""

                def stateCost(self, s):  # noqa: N802 - OMPL's name
                    return ob.Cost(0.0)

                def motionCost(self, s1, s2):  # noqa: N802 - OMPL's name
                    return ob.Cost(si.distance(s1, s2))

                def motionCostHeuristic(self, s1, s2):  # noqa: N802 - OMPL's name
                    # the motion's own length: admissible (OMPL's default, zero, leaves
                    # BIT*'s search uninformed)
                    return ob.Cost(si.distance(s1, s2))

            objective = CurveLength(si)
        else:
            objective = ob.PathLengthOptimizationObjective(si)
        pdef.setOptimizationObjective(objective)
        planner = getattr(og, cfg.algorithm)(si)
        if cfg.range_m is not None and hasattr(planner, "setRange"):
            planner.setRange(float(cfg.range_m))
        if hasattr(planner, "setStopOnSolnImprovement"):
            planner.setStopOnSolnImprovement(True)
        planner.setProblemDefinition(pdef)
        planner.setup()
        keep = {"space": space, "si": si, "inner": inner, "validator": validator, "pdef": pdef, "goal": goal,
                "objective": objective, "planner": planner, "states": (start, *goal_states),
                "chord": math.sqrt(8.0 * float(problem.turn_radius) * cfg.chord_tol_m), "scratch": si.allocState(),
                "last": (None, np.empty((0, 3)))}
        return ob, og, keep

    @staticmethod
    def _points(path, keep: dict | None = None) -> np.ndarray:
        """The solution's Vana-Owen curve as chords of at most ``keep["chord"]`` metres, shape (K, 3)."""
        if keep is None:
            raise ValueError("VanaOwenPlanner._points: needs the solve's OMPL objects (keep)")
        states = path.getStates()
        key = tuple(tuple(s[a] for a in range(4)) + (s.getYaw(),) for s in states)
        if key == keep["last"][0]:
            return keep["last"][1]
        space, tmp = keep["space"], keep["scratch"]
        pts = [(states[0][0], states[0][1], states[0][2])]
        for s1, s2 in zip(states[:-1], states[1:]):
            n = max(1, math.ceil(space.distance(s1, s2) / keep["chord"]))
            for k in range(1, n + 1):
                space.interpolate(s1, s2, k / n, tmp)
                pts.append((tmp[0], tmp[1], tmp[2]))
        out = np.array(pts, dtype=float).reshape(-1, 3)
        keep["last"] = (key, out)
        return out

    def search(self, run: Run, rng: np.random.Generator, initial: np.ndarray | None) -> PlanResult | None:
        """Plan in the Vana-Owen space with ``R = run.problem.turn_radius`` (see :meth:`OMPLPlanner.search`).

        Raises
        ------
        ValueError
            If the problem has no turn radius.
        """
        problem = run.problem
        if problem.turn_radius is None:
            raise ValueError(f"{self.name}: plans curves of a turn radius: give the problem a turn_radius (m)")
        run.extras.update(
            {"turn_radius": float(problem.turn_radius), "max_pitch_deg": math.degrees(self.max_pitch(problem)),
             "resolution_m": self.config.resolution_m, "margin_m": self.margin()}
        )
        return super().search(run, rng, initial)
