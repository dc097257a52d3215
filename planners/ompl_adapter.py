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
* the **path length** objective. OMPL's C++ planners cannot use a cost-to-go
  heuristic set from Python, and a Python Eq. 1 objective (an
  ``ob.OptimizationObjective`` subclass with an Eq. 1 ``motionCost``) slows OMPL
  down: measured with RRT* on ``paper(0).problem(0)`` for 0.5 s, 3.4-4.8 times fewer
  iterations (772-869 against 2433-2828) and a worse raw Eq. 1 cost (1947-1952
  against 1237), so OMPL optimises length; whatever it optimised, the **reported cost is the
  Eq. 1 cost of the returned path through the shared model** (``Problem.evaluate``),
  and the returned path is the best by Eq. 1 among OMPL's successive solutions and
  their simplification.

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
improvement of its solution (``setStopOnSolnImprovement``). After each slice the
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

Measured
--------
The 20 paper problems (``paper(seed).problem(uav)``, seeds 0-3, UAVs 0-4, planner
seed = scenario seed), wall-clock budgets, one run on a 2-core machine shared with
other jobs (load about 4): every planner below found 20/20 feasible paths; median
Eq. 1 cost at 0.1 / 0.5 / 2 s: RRT* 1066.2 / 1041.2 / 1042.6, Informed RRT*
1058.1 / 1035.3 / 1034.6, BIT* 1037.0 / 1036.1 / 1038.1, PRM* 1072.7 / 1069.9 /
1052.3 (PSO 1074.2 / 1061.2 / 1043.5 and DE 1038.8 / 1028.7 / 1028.7 in the same
run). The largest overrun of a time budget was BIT*'s, 0.16 s (under load).
"""

from __future__ import annotations

import importlib.util
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from .base import PlannerBase, PlanResult, PlanStatus, Run
from .problem import Problem

__all__ = ["OMPLConfig", "OMPLPlanner", "ALGORITHMS", "ompl_available", "MISSING_MESSAGE"]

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
        Measured on the 20 paper problems (median Eq. 1 cost, time budgets, shared
        machine): BIT* 1058.4 -> 1037.0 at 0.1 s and 1052.5 -> 1036.1 at 0.5 s; RRT*
        1066.2 -> 1070.4 and 1039.7 -> 1040.3 (no gain); PRM* 1069.8 -> 1097.9 at
        0.1 s. So it is on only in the registered ``ompl:BITstar`` (whose few, long
        slices gain most from it).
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
    def _points(path) -> np.ndarray:
        return np.array([[s[0], s[1], s[2]] for s in path.getStates()], dtype=float).reshape(-1, 3)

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
            og.PathSimplifier(si, keep["pdef"].getGoal(), keep["objective"]).simplify(path, ptc)
        finally:
            checks.ptc = None
            checks.slice_end = end
        return self._points(path)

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
            while True:
                remaining = plan_seconds - run.elapsed()
                if checks.count >= checks.limit or remaining <= 0 or run.should_stop():
                    break
                checks.slice_end = checks.count + cfg.slice_checks
                ptc = ob.timedPlannerTerminationCondition(min(remaining, 1e6))
                checks.ptc = ptc
                status = planner.solve(ptc)
                checks.ptc = None
                status_text = str(status.asString()) if hasattr(status, "asString") else str(status)
                slices += 1
                sync()
                if pdef.hasExactSolution():
                    solved = True
                    pts = self._points(pdef.getSolutionPath())
                    self._offer(run, problem, pts)
                    if cfg.simplify and cfg.simplify_each and not np.array_equal(pts, last_pts):
                        # a quick simplification of each new solution, inside the planning budget
                        # (capped in segment checks, and in seconds only under a time budget,
                        # so evaluation-budget runs stay reproducible)
                        last_pts = pts
                        quick = 1e6 if budget.seconds is None else min(cfg.simplify_each_s, plan_seconds - run.elapsed())
                        if quick > 0 and checks.count < checks.limit:
                            simple = self._simplify(ob, og, keep, checks, pts, quick, cfg.simplify_each_checks)
                            sync()
                            self._offer(run, problem, simple)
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
                    self._offer(run, problem, simple)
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
