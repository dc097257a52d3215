"""``make("pso+nlp")``: anytime PSO, NLP refinement of its best distinct routes, PSO again.

The schedule (one :class:`~planners.base.Run` for the whole solve, so the evaluation
count, the incumbent and the anytime trace are shared by all phases):

0. **NLP** on :func:`planners.nlp.planar_route`, the shortest way around the
   obstacles in the plane (``planar=True``): a quick solve to a feasible,
   locally optimal path that is often on the best route; it seeds the PSO. This
   phase runs first with a time budget; with an evaluation budget only, the planar
   route is instead the first candidate of the first NLP phase, so that up to
   ``pso_evaluations`` the hybrid *is* the PSO with the same seed (and is never
   worse than it at any evaluation budget).
1. **PSO** (:class:`planners.pso.PSOPlanner`): with an evaluation budget only, for
   ``pso_evaluations`` evaluations; with a time budget, until ``pso_fraction`` of
   the seconds left have passed. While it runs, an archive keeps the ``routes`` cheapest
   *distinct* feasible paths it evaluated: the cheapest path of each of the
   ``routes`` cheapest routes, a route being which side of each box the path
   passes (:func:`route_signatures`).
2. **NLP** (:class:`planners.nlp.NLPPlanner`) refines the archived routes, best
   first, then (first cycle only, ``lifted=True``) the straight line lifted over
   the obstacles, a route over the top that the swarm rarely keeps. Refining
   several routes is what keeps the refinement from polishing the wrong way around
   an obstacle. Only routes within ``route_slack`` of the best archived cost are
   refined, and routes refined before (by signature, before or after refinement)
   are skipped. With a time budget the NLP phase ends after ``nlp_fraction`` of
   the seconds left.
3. **PSO again**, seeded with the best path so far (``initial=``: half the swarm
   around it), for ``growth`` times the previous phase's evaluations (or
   ``pso_fraction`` of the seconds left; without a limit of its own when the last
   NLP phase found nothing new to refine); then NLP on its new routes; and so on
   until the budget is spent.

With evaluation budgets, phase lengths are keyed to evaluation counts, never to
the size of the budget, so a larger budget replays the smaller one's run as a
prefix: more budget is never worse (``anytime = True``). With a time budget they
are keyed to elapsed time (wall-clock runs are not reproducible anyway). Evaluations are counted as in the phases: one per
path the PSO evaluates and one per exact check of an NLP iterate; IPOPT's own
objective evaluations are summed in ``extras["nlp_f_evals"]``.

Success and cost ratio to the best cost any run found of ``pso+nlp`` beside ``pso``,
``nlp`` and OMPL's Informed RRT* on the 20 paper problems at 0.1, 0.5 and 2 s
(``uavplan compare``) are measured in ``results/REPORT.md``, section "Anytime quality".

How the phases share the run: each phase is a :meth:`planners.base.Run.phase` of
the solve's run, limited to its share of evaluations or seconds and counting into
the run (evaluations, incumbent, trace, callback). A PSO phase is
:meth:`planners.pso.PSOPlanner.search` in such a phase, whose ``observe`` hook
offers every evaluated batch to the route archive; an NLP phase is
:meth:`planners.nlp.NLPPlanner.refine` in one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, replace
from typing import Any, Mapping

import numpy as np

from .base import PlannerBase, PlanResult, Run
from .nlp import NLPPlanner, RefineReport, lifted_line, planar_route
from .problem import Problem
from .pso import PSOPlanner

__all__ = ["HybridConfig", "HybridPlanner", "RouteArchive", "route_signatures"]


@dataclass(frozen=True)
class HybridConfig:
    """Schedule of the ``pso+nlp`` hybrid.

    Parameters
    ----------
    pso_evaluations : int
        Evaluations of the first PSO phase (evaluation budgets).
    growth : float
        Each later PSO phase runs ``growth`` times the previous phase's evaluations.
    pso_fraction : float
        With a time budget, a PSO phase ends once this fraction of the seconds left
        at its start has passed.
    routes : int
        Distinct routes kept by the archive and refined after each PSO phase.
    route_slack : float
        Only archived routes within this fraction of the best archived cost are
        refined (refinement rarely gains more than a few per cent).
    nlp_fraction : float
        With a time budget, an NLP phase ends (after the refinement in progress,
        whose IPOPT solves stop at that time) once this fraction of the seconds
        left at its start has passed.
    lifted : bool
        Also refine the lifted straight line (after the first PSO phase).
    planar : bool
        Refine :func:`planners.nlp.planar_route` (the shortest way around the
        obstacles in the plane): before the first PSO phase with a time budget,
        first in the first NLP phase with an evaluation budget.
    """

    pso_evaluations: int = 3000
    growth: float = 2.0
    pso_fraction: float = 0.5
    routes: int = 3
    route_slack: float = 0.05
    lifted: bool = True
    planar: bool = True
    nlp_fraction: float = 0.5

    def __post_init__(self) -> None:
        for name in ("pso_evaluations", "routes"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 1:
                raise ValueError(f"HybridConfig.{name}: must be an integer >= 1, got {v!r}")
        for name, lo, hi in (
            ("growth", 1.0, 100.0),
            ("pso_fraction", 0.0, 1.0),
            ("nlp_fraction", 0.0, 1.0),
            ("route_slack", 0.0, 10.0),
        ):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or not lo <= v <= hi:
                raise ValueError(f"HybridConfig.{name}: must be a number in [{lo}, {hi}], got {v!r}")
        if self.pso_fraction == 0.0 or self.nlp_fraction == 0.0:
            raise ValueError("HybridConfig.pso_fraction and HybridConfig.nlp_fraction: must be > 0")
        for name in ("lifted", "planar"):
            if not isinstance(getattr(self, name), bool):
                raise ValueError(f"HybridConfig.{name}: expected a bool, got {getattr(self, name)!r}")


def route_signatures(
    paths: np.ndarray, boxes: np.ndarray, start: np.ndarray, goal: np.ndarray, near: float | None = None
) -> np.ndarray:
    """Which way each path passes each box: a cheap route label for ground-standing boxes.

    In the ground frame of the start-goal line (``u`` along it, ``v`` to its left),
    each box's footprint is reduced to its ``u``-centre and its ``v``-interval; where
    a path's ground track first crosses the box's ``u``-centre, its ``v`` is compared
    with the interval: left of it (1), right of it (2), or within it, i.e. over the
    box (0). A box whose ``u``-centre the path never crosses gets 3, and so does,
    with ``near`` given, a box the path passes more than ``near`` metres beside or
    above (it does not shape the route).

    Parameters
    ----------
    paths : ndarray, shape (N, K, 3)
    boxes : ndarray, shape (M, 6)
    start, goal : ndarray, shape (3,)
    near : float, optional, metres

    Returns
    -------
    ndarray of int8, shape (N, M)
        Two paths with equal rows pass every box the same way ("the same route").
    """
    P = np.asarray(paths, dtype=float)
    frame = _box_frame(boxes, start, goal)
    return _signatures(P, frame, near)


def _box_frame(boxes: np.ndarray, start: np.ndarray, goal: np.ndarray) -> tuple:
    """The per-problem part of :func:`route_signatures` (computed once per archive)."""
    B = np.asarray(boxes, dtype=float).reshape(-1, 6)
    start = np.asarray(start, dtype=float)
    axis = np.asarray(goal, float)[:2] - start[:2]
    length = float(np.linalg.norm(axis))
    axis = axis / length if length > 0 else np.array([1.0, 0.0])
    left = np.array([-axis[1], axis[0]])
    cx = np.stack([B[:, 0], B[:, 3], B[:, 3], B[:, 0]], axis=1) - start[0]  # footprint corners (M, 4)
    cy = np.stack([B[:, 1], B[:, 1], B[:, 4], B[:, 4]], axis=1) - start[1]
    cu = cx * axis[0] + cy * axis[1]
    cv = cx * left[0] + cy * left[1]
    uc = 0.5 * (cu.min(1) + cu.max(1))
    return start[:2], np.stack([axis, left], axis=1), uc, cv.min(1), cv.max(1), B[:, 5]


def _signatures(P: np.ndarray, frame: tuple, near: float | None) -> np.ndarray:
    start2, rot, uc, vlo, vhi, top = frame
    n, m = P.shape[0], uc.shape[0]
    if m == 0:
        return np.zeros((n, 0), dtype=np.int8)
    uv = (P[..., :2] - start2) @ rot  # (N, K, 2)
    U, V = uv[..., 0], uv[..., 1]
    s1 = U[:, :-1, None] - uc[None, None, :]  # (N, K-1, M)
    s2 = U[:, 1:, None] - uc[None, None, :]
    spans = s1 * s2 <= 0.0
    has = spans.any(axis=1)  # (N, M)
    k = np.argmax(spans, axis=1)  # first crossing segment, (N, M)
    ii = np.arange(n)[:, None]
    u0, u1 = U[ii, k], U[ii, k + 1]
    v0, v1 = V[ii, k], V[ii, k + 1]
    du = u1 - u0
    t = np.where(du != 0.0, (uc[None, :] - u0) / np.where(du != 0.0, du, 1.0), 0.0)
    v = v0 + np.clip(t, 0.0, 1.0) * (v1 - v0)
    out = np.where(v > vhi[None, :], 1, np.where(v < vlo[None, :], 2, 0)).astype(np.int8)
    if near is not None:
        # a box the path passes far from (beside or above) does not shape the route
        z = P[ii, k, 2] + np.clip(t, 0.0, 1.0) * (P[ii, k + 1, 2] - P[ii, k, 2])
        gap = np.where(out == 1, v - vhi[None, :], np.where(out == 2, vlo[None, :] - v, z - top[None, :]))
        out[gap > near] = 3
    out[~has] = 3
    return out


class RouteArchive:
    """The cheapest feasible path of each route seen, for the ``size`` cheapest routes.

    Routes are told apart by :func:`route_signatures` (which side of each box).

    Parameters
    ----------
    size : int
    problem : Problem
        Gives the (inflated) boxes and the start-goal frame of the signatures.
    """

    #: Paths labelled per offered batch (the batch's cheapest feasible ones).
    per_batch = 8
    #: Offer only every ``every``-th batch (the archive runs beside every PSO batch).
    every = 5

    def __init__(self, size: int, problem: Problem) -> None:
        self.size = int(size)
        self._frame = _box_frame(problem.inflated_boxes, problem.start, problem.goal)
        self._near = 0.05 * (float(np.linalg.norm(problem.goal - problem.start)) or 1.0)
        self._routes: dict[bytes, tuple[np.ndarray, float]] = {}
        self._batches = 0

    @property
    def costs(self) -> list[float]:
        """Costs of the archived paths (one per route)."""
        return [c for _, c in self._routes.values()]

    def signature(self, path: np.ndarray) -> bytes:
        """The route key of one path."""
        sig = _signatures(np.asarray(path, dtype=float)[None], self._frame, self._near)
        return sig[0].tobytes()

    def add(self, paths: np.ndarray, costs: np.ndarray) -> None:
        """Offer evaluated paths (N, K, 3) with their costs (``inf`` = infeasible).

        It runs beside every PSO batch, so it is throttled: every ``every``-th
        batch, its ``per_batch`` cheapest feasible paths that beat the worst
        archived route are labelled (vectorized) and kept if cheapest on their route.
        """
        self._batches += 1
        if (self._batches - 1) % self.every:
            return
        costs = np.asarray(costs, dtype=float)
        worst = max(self.costs) if len(self._routes) >= self.size else math.inf
        idx = np.flatnonzero(np.isfinite(costs) & (costs < worst))
        if idx.size == 0:
            return
        if idx.size > self.per_batch:
            idx = idx[np.argpartition(costs[idx], self.per_batch - 1)[: self.per_batch]]
        idx = idx[np.argsort(costs[idx], kind="stable")]
        sig = _signatures(np.asarray(paths, dtype=float)[idx], self._frame, self._near)
        for i in range(idx.size):
            key = sig[i].tobytes()
            c = float(costs[idx[i]])
            old = self._routes.get(key)
            if old is None or c < old[1]:
                self._routes[key] = (np.array(paths[idx[i]], dtype=float), c)
        if len(self._routes) > self.size:
            keep = sorted(self._routes.items(), key=lambda kv: kv[1][1])[: self.size]
            self._routes = dict(keep)

    def best_first(self) -> list[tuple[np.ndarray, float]]:
        """The archived ``(path, cost)`` pairs, cheapest first."""
        return sorted(self._routes.values(), key=lambda pc: pc[1])


class HybridPlanner(PlannerBase):
    """PSO + NLP refinement + PSO again (``make("pso+nlp")``); see the module notes.

    Parameters
    ----------
    seed : int, optional
        Seed of the PSO phases' random stream.
    pso : Mapping, optional
        :class:`planners.pso.PSOConfig` overrides for the PSO phases (plus ``variant``).
    nlp : Mapping, optional
        :class:`planners.nlp.NLPConfig` overrides for the refinements.
    **overrides
        Any :class:`HybridConfig` field, e.g. ``routes=2``.

    Raises
    ------
    ValueError
        On an unknown parameter or an invalid value.

    Examples
    --------
    >>> from planners import Box, Budget, Problem, World, make
    >>> world = World(((0, 1000), (0, 1000), (0, 600)), [Box.from_footprint(500, 500, 100, 100, 300)])
    >>> problem = Problem(world, (50, 500, 50), (950, 500, 50))
    >>> make("pso+nlp", seed=0).solve(problem, Budget(evaluations=5000)).feasible
    True
    """

    name = "pso+nlp"
    anytime = True
    stochastic = True
    accepts_initial = True

    def __init__(
        self,
        seed: int | None = None,
        *,
        pso: Mapping[str, Any] | None = None,
        nlp: Mapping[str, Any] | None = None,
        **overrides: Any,
    ) -> None:
        super().__init__(seed)
        known = {f.name for f in fields(HybridConfig)}
        unknown = sorted(set(overrides) - known)
        if unknown:
            raise ValueError(
                f"pso+nlp: unknown parameter(s) {', '.join(unknown)}; known: {', '.join(sorted(known))}, pso, nlp"
            )
        self.config = replace(HybridConfig(), **overrides)
        self.pso_params = dict(pso or {})
        #: the planner of the PSO phases (its search runs in a phase of the hybrid's run)
        self.pso = PSOPlanner(None, **self.pso_params)
        #: the refinement planner (holds the compiled IPOPT solvers, reused across solves)
        self.nlp = NLPPlanner(None, **dict(nlp or {}))

    def search(self, run: Run, rng: np.random.Generator, initial: np.ndarray | None) -> PlanResult | None:
        """Run the hybrid schedule until ``run`` stops; the best path is ``run``'s incumbent.

        See :meth:`planners.base.PlannerBase.search`. ``initial`` seeds the first PSO
        phase and is refined with the archived routes. ``extras``: ``phases`` (one
        letter per phase, ``P`` PSO, ``N`` one NLP refinement), ``phase_log``
        (evaluations and seconds of each), ``cycles``, ``routes_refined``,
        ``nlp_improved`` (refinements that lowered the best cost), ``nlp_f_evals``
        (IPOPT objective evaluations, not counted in ``evaluations``) and ``setup_s``
        (the NLP compilation for the problem's structure, inside the budget).
        """
        problem, cfg = run.problem, self.config
        run.extras["setup_s"] = self.nlp.prepare(problem)
        log = _Log()
        seed_path = initial
        phase_evals = float(cfg.pso_evaluations)
        cycle = 0
        nlp_active = True
        timed = run.budget.seconds is not None or run.budget.cpu_seconds is not None
        route = planar_route(problem) if cfg.planar else None
        if route is not None and timed and not run.should_stop():
            # phase 0: refine the planar route around the obstacles (cheap, often the best route)
            nphase = run.phase(seconds=cfg.nlp_fraction * run.remaining_seconds())
            rep = self._refine(run, nphase, route, RouteArchive(1, problem), log)
            if rep.feasible and seed_path is None:
                seed_path = rep.path
        while not run.should_stop():
            # -- PSO phase; one after an NLP phase that had nothing new to refine runs on
            # without a time limit of its own (restarting the swarm would only waste it)
            archive = RouteArchive(cfg.routes, problem)
            if timed:
                share = {"seconds": cfg.pso_fraction * run.remaining_seconds() if nlp_active else None}
            else:
                share = {"evaluations": int(phase_evals)}
            t_phase, e_phase = run.elapsed(), run.evaluations
            self.pso.search(run.phase(**share, observe=archive.add), rng, seed_path)
            log.phase("P", run, t_phase, e_phase)
            phase_evals *= cfg.growth
            if run.should_stop():
                break
            # -- NLP phase: the archived routes, best first (and, first cycle only, the
            # planar route without a time budget, the initial path, the lifted line)
            ranked = archive.best_first()
            candidates = [p for p, c in ranked if c <= (1.0 + cfg.route_slack) * ranked[0][1]]
            if cycle == 0:
                candidates = (
                    ([route] if route is not None and not timed else [])
                    + candidates
                    + ([initial] if initial is not None else [])
                    + ([lifted_line(problem)] if cfg.lifted else [])
                )
            nphase = run.phase(seconds=cfg.nlp_fraction * run.remaining_seconds() if timed else None)
            refined = [self._refine(run, nphase, p, archive, log) for p in self._unrefined(nphase, candidates, archive, log)]
            nlp_active = bool(refined)
            seed_path = run.best_path if run.best_path is not None else seed_path
            cycle += 1
        run.extras.update(log.extras(cycles=cycle))
        return None

    @staticmethod
    def _unrefined(phase: Run, candidates: list[np.ndarray], archive: RouteArchive, log: "_Log"):
        """The candidates whose route was not refined before, while ``phase`` lasts."""
        for path in candidates:
            if phase.should_stop():
                return
            if archive.signature(path) not in log.refined:
                yield path

    def _refine(self, run: Run, phase: Run, path: np.ndarray, archive: RouteArchive, log: "_Log") -> RefineReport:
        """One NLP refinement of ``path`` in ``phase`` (a phase of ``run``), logged; its
        route before and after the refinement is marked as refined."""
        key = archive.signature(path)
        path = np.array(path, dtype=float)
        path[0], path[-1] = run.problem.start, run.problem.goal
        cost_before = run.best_cost
        t_phase, e_phase = run.elapsed(), run.evaluations
        rep = self.nlp.refine(phase, run.problem, path)
        log.phase("N", run, t_phase, e_phase)
        log.refinements += 1
        log.f_evals += rep.nlp_f_evals
        log.improved += run.best_cost < cost_before
        log.refined.add(key)
        if rep.feasible:
            log.refined.add(archive.signature(rep.path))
        return rep


@dataclass
class _Log:
    """What the hybrid's phases did (its ``extras``) and the routes refined so far."""

    phases: list[str] = field(default_factory=list)
    spent: list[str] = field(default_factory=list)
    refined: set[bytes] = field(default_factory=set)
    refinements: int = 0
    improved: int = 0
    f_evals: int = 0

    def phase(self, letter: str, run: Run, t0: float, e0: int) -> None:
        """Log one phase that started at elapsed ``t0`` with ``e0`` evaluations."""
        self.phases.append(letter)
        self.spent.append(f"{letter}:{run.evaluations - e0}e/{run.elapsed() - t0:.4f}s")

    def extras(self, *, cycles: int) -> dict[str, Any]:
        """The hybrid's ``extras`` (see :meth:`HybridPlanner.search`)."""
        return {
            "phases": "".join(self.phases),
            "phase_log": " ".join(self.spent),
            "cycles": cycles,
            "routes_refined": self.refinements,
            "nlp_improved": self.improved,
            "nlp_f_evals": self.f_evals,
        }
