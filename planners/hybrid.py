"""``make("pso+nlp")``: anytime PSO, NLP refinement of its best distinct routes, PSO again.

The schedule (one :class:`~planners.base.Run` for the whole solve, so the evaluation
count, the incumbent and the anytime trace are shared by all phases):

0. **NLP** on :func:`planners.nlp.planar_route`, the shortest way around the
   obstacles in the plane (``planar=True``): a few milliseconds to a feasible,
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

Measured once (``uavplan compare --planners pso,pso+nlp --budgets 0.1,0.5,2
--seeds 2`` and ``--planners nlp,ompl:InformedRRTstar --seeds 1`` on the 20 paper
problems, one worker, 2 shared cores): ``pso+nlp`` was feasible in 100 % of runs
with median (and maximum) cost ratio to the best cost any run found 1.000000
(max 1.000001) at 0.1, 0.5 and 2 s; ``pso`` median 1.00006 / 1.0005 / 1.00002,
mean 1.023 / 1.021 / 1.012, max 1.15; OMPL Informed RRT* median 1.009 / 1.004 /
1.002, max 1.07 / 1.06 / 1.05.

How the PSO runs inside the hybrid's run: a private subclass of ``PSOPlanner``
overrides its :meth:`~planners.pso.PSOPlanner._make_run` hook to hand it a
:class:`_Phase`, a view of the outer run with a phase limit that forwards
evaluations (and the callback, through ``iteration_done``) to the outer run.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace
from typing import Any, Mapping

import numpy as np

from .base import Budget, Callback, PlannerBase, PlanResult, PlanStatus, Run, evaluate_within
from .nlp import NLPPlanner, lifted_line, planar_route
from .problem import Problem
from .pso import PSOPlanner, resample_path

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


class _Phase:
    """A view of an outer :class:`Run` for one phase (duck-typed like ``Run``).

    Evaluations go to the outer run (counted, incumbent, trace) and are also offered
    to ``archive``; the phase stops at its own evaluation/time limit or when the
    outer run stops; ``iteration_done`` forwards to the outer run (its callback);
    any other attribute read is the outer run's.
    """

    def __init__(self, run: Run, *, evaluations: int, until_s: float, archive: RouteArchive | None) -> None:
        self.run = run
        self.problem = run.problem
        self.budget = run.budget
        self.planner = run.planner
        self.eval_stop = run.evaluations + int(evaluations)
        self.until_s = float(until_s)
        self.archive = archive
        self.extras: dict[str, Any] = {}

    def __getattr__(self, name: str) -> Any:
        # anything else a planner reads from its run (best_path, best_cost, trace,
        # clock, ...) is the outer run's
        if name == "run":
            raise AttributeError(name)
        return getattr(self.run, name)

    @property
    def evaluations(self) -> int:
        return self.run.evaluations

    @property
    def iterations(self) -> int:
        return self.run.iterations

    @iterations.setter
    def iterations(self, value: int) -> None:
        self.run.iterations = value

    @property
    def stopped_by_callback(self) -> bool:
        return self.run.stopped_by_callback

    def elapsed(self) -> float:
        return self.run.elapsed()

    def remaining_evaluations(self) -> int | float:
        return min(self.run.remaining_evaluations(), max(0, self.eval_stop - self.run.evaluations))

    def remaining_seconds(self) -> float:
        return min(self.run.remaining_seconds(), max(0.0, self.until_s - self.run.elapsed()))

    def should_stop(self) -> bool:
        return (
            self.run.should_stop()
            or self.run.evaluations >= self.eval_stop
            or self.run.elapsed() >= self.until_s
        )

    def evaluate(self, paths: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        paths = np.asarray(paths, dtype=float)
        costs, viol, raw, m = evaluate_within(paths, self.remaining_evaluations(), self.run.evaluate)
        if m > 0 and self.archive is not None:
            self.archive.add(paths[:m], costs[:m])
        return costs, viol, raw

    def offer(self, path: np.ndarray, cost: float, violation: float, raw: float = math.inf) -> None:
        self.run.offer(path, cost, violation, raw)

    def iteration_done(self) -> bool:
        self.run.iteration_done()
        return self.should_stop()

    def result(self, status: PlanStatus | None = None, message: str = "", *, final: bool = True) -> PlanResult:
        return self.run.result(status, message, final=False)


class _PhasePSO(PSOPlanner):
    """PSOPlanner whose solve works in a given phase instead of a fresh Run."""

    def __init__(self, phase: _Phase, seed: Any = None, **overrides: Any) -> None:
        super().__init__(seed, **overrides)
        self._phase = phase

    def _make_run(self, problem: Problem, budget: Budget, callback: Callback | None) -> Run:  # noqa: ARG002
        return self._phase  # type: ignore[return-value]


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
        # validate the phase parameters now (a bad one fails at make(), not mid-solve)
        PSOPlanner(None, **self.pso_params)
        #: the refinement planner (holds the compiled IPOPT solvers, reused across solves)
        self.nlp = NLPPlanner(None, **dict(nlp or {}))

    def solve(
        self,
        problem: Problem,
        budget: Budget,
        *,
        initial: np.ndarray | None = None,
        callback: Callback | None = None,
        rng: np.random.Generator | None = None,
    ) -> PlanResult:
        """Run the hybrid schedule until the budget is spent; return the best path.

        See :meth:`planners.base.Planner.solve` for the parameters. ``initial``
        seeds the first PSO phase and is refined with the archived routes.
        ``extras``: ``phases`` (one letter per phase, ``P`` PSO, ``N`` one NLP
        refinement), ``phase_log`` (evaluations and seconds of each), ``cycles``,
        ``routes_refined``, ``nlp_improved`` (refinements that lowered the best
        cost), ``nlp_f_evals`` (IPOPT objective evaluations, not counted in
        ``evaluations``) and ``setup_s`` (NLP compilation before the clock).

        Raises
        ------
        ValueError
            If ``initial`` is not a finite path of shape (K, 3) with K >= 2.
        """
        rng = self.make_rng(rng)
        cfg = self.config
        # compile the NLP structure before the clock starts (see NLPPlanner.prepare)
        setup_s = self.nlp.prepare(problem)
        run = Run(problem, budget, planner=self.name, callback=callback)
        run.extras["setup_s"] = setup_s
        if initial is not None:
            init = np.asarray(initial, dtype=float)
            if init.ndim != 2 or init.shape[1] != 3 or init.shape[0] < 2 or not np.all(np.isfinite(init)):
                raise ValueError(f"pso+nlp: initial must be a finite path of shape (K, 3) with K >= 2, got {init.shape}")
        if problem.n_waypoints == 0:
            run.evaluate(problem.straight_line()[None])
            run.iterations = 1
            return run.result(PlanStatus.CONVERGED, "no free waypoints: the straight line")
        refined: set[bytes] = set()
        phases: list[str] = []
        spent: list[str] = []
        n_refined = n_improved = f_evals = 0
        seed_path = None if initial is None else initial
        phase_evals = float(cfg.pso_evaluations)
        cycle = 0
        nlp_active = True
        timed = budget.seconds is not None or budget.cpu_seconds is not None
        route = planar_route(problem) if cfg.planar else None
        if route is not None and timed and not run.should_stop():
            # phase 0: refine the planar route around the obstacles (cheap, often the best route)
            nphase = _Phase(run, evaluations=10**15, until_s=run.elapsed() + cfg.nlp_fraction * run.remaining_seconds(), archive=None)
            t_phase, e_phase = run.elapsed(), run.evaluations
            rep = self.nlp.refine(nphase, problem, route)
            spent.append(f"N:{run.evaluations - e_phase}e/{run.elapsed() - t_phase:.4f}s")
            phases.append("N")
            n_refined += 1
            f_evals += rep.nlp_f_evals
            signer = RouteArchive(1, problem)
            refined.add(signer.signature(route))
            if rep.feasible:
                refined.add(signer.signature(rep.path))
                n_improved += 1
                if seed_path is None:
                    seed_path = rep.path
        while not run.should_stop():
            # -- PSO phase
            archive = RouteArchive(cfg.routes, problem)
            # a PSO phase after an NLP phase that had nothing new to refine runs on
            # without a time limit of its own (restarting the swarm would only waste it)
            if timed:
                until = run.elapsed() + cfg.pso_fraction * run.remaining_seconds() if nlp_active else math.inf
                limit = 10**15
            else:
                until, limit = math.inf, int(phase_evals)
            phase = _Phase(run, evaluations=limit, until_s=until, archive=archive)
            pso = _PhasePSO(phase, None, **self.pso_params)
            t_phase, e_phase = run.elapsed(), run.evaluations
            pso.solve(problem, budget, initial=seed_path, rng=rng)
            phases.append("P")
            spent.append(f"P:{run.evaluations - e_phase}e/{run.elapsed() - t_phase:.4f}s")
            phase_evals *= cfg.growth
            if run.should_stop():
                break
            # -- NLP phase: the archived routes, best first (and the lifted line once)
            ranked = archive.best_first()
            candidates = [p for p, c in ranked if c <= (1.0 + cfg.route_slack) * ranked[0][1]]
            if cycle == 0 and route is not None and not timed:
                candidates.insert(0, route)
            if cycle == 0 and initial is not None:
                candidates.append(resample_path(np.asarray(initial, dtype=float), problem.n_waypoints))
            if cycle == 0 and cfg.lifted:
                candidates.append(lifted_line(problem))
            nlp_active = False
            nlp_until = run.elapsed() + cfg.nlp_fraction * run.remaining_seconds()
            nphase = _Phase(run, evaluations=10**15, until_s=nlp_until, archive=None)
            for path in candidates:
                if nphase.should_stop():
                    break
                key = archive.signature(path)
                if key in refined:
                    continue
                path = np.array(path, dtype=float)
                path[0], path[-1] = problem.start, problem.goal
                cost_before = run.best_cost
                t_phase, e_phase = run.elapsed(), run.evaluations
                rep = self.nlp.refine(nphase, problem, path)
                spent.append(f"N:{run.evaluations - e_phase}e/{run.elapsed() - t_phase:.4f}s")
                n_refined += 1
                f_evals += rep.nlp_f_evals
                n_improved += run.best_cost < cost_before
                refined.add(key)
                if rep.feasible:
                    refined.add(archive.signature(rep.path))
                phases.append("N")
                nlp_active = True
            seed_path = run.best_path if run.best_path is not None else seed_path
            cycle += 1
        run.extras.update(
            {
                "phases": "".join(phases),
                "phase_log": " ".join(spent),
                "cycles": cycle,
                "routes_refined": n_refined,
                "nlp_improved": n_improved,
                "nlp_f_evals": f_evals,
            }
        )
        return run.result()
