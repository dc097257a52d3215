"""``make("pso+nlp")``: anytime PSO, NLP refinement of its best distinct routes, PSO again.

The schedule (one :class:`~planners.base.Run` for the whole solve, so the evaluation
count, the incumbent and the anytime trace are shared by all phases):

1. **PSO** (:class:`planners.pso.PSOPlanner`) for ``pso_evaluations`` evaluations,
   or, with a time budget, until ``pso_fraction`` of the seconds left have passed,
   whichever comes first. While it runs, an archive keeps the ``routes`` cheapest
   *distinct* feasible paths it evaluated (distinct: after resampling both paths
   to 21 points by arc length, some pair of points is more than ``distinct`` times
   the start-goal distance apart).
2. **NLP** (:class:`planners.nlp.NLPPlanner`) refines the archived routes, best
   first, then (first cycle only, ``lifted=True``) the straight line lifted over
   the obstacles, a route over the top that the swarm rarely keeps. Refining
   several routes is what keeps the refinement from polishing the wrong way around
   an obstacle. Routes close to one refined before are skipped.
3. **PSO again**, seeded with the best path so far (``initial=``: half the swarm
   around it), for ``growth`` times the previous phase's evaluations; then NLP on
   its new routes; and so on until the budget is spent.

Phase lengths are keyed to evaluation counts (and, with a time budget, to elapsed
time), never to the size of an evaluation budget, so with evaluation budgets a
larger budget replays the smaller one's run as a prefix: more budget is never
worse (``anytime = True``). Evaluations are counted as in the phases: one per
path the PSO evaluates and one per exact check of an NLP iterate; IPOPT's own
objective evaluations are summed in ``extras["nlp_f_evals"]``.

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

from .base import Budget, Callback, PlannerBase, PlanResult, PlanStatus, Run
from .nlp import NLPPlanner, lifted_line
from .problem import Problem
from .pso import PSOPlanner, resample_path

__all__ = ["HybridConfig", "HybridPlanner", "RouteArchive"]


@dataclass(frozen=True)
class HybridConfig:
    """Schedule of the ``pso+nlp`` hybrid.

    Parameters
    ----------
    pso_evaluations : int
        Evaluations of the first PSO phase.
    growth : float
        Each later PSO phase runs ``growth`` times the previous phase's evaluations.
    pso_fraction : float
        With a time budget, a PSO phase also ends once this fraction of the seconds
        left at its start has passed.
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
    distinct : float
        Distinctness threshold of two routes, as a fraction of the start-goal distance.
    """

    pso_evaluations: int = 3000
    growth: float = 2.0
    pso_fraction: float = 0.25
    routes: int = 3
    route_slack: float = 0.05
    lifted: bool = True
    distinct: float = 0.1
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
            ("distinct", 0.0, 10.0),
            ("route_slack", 0.0, 10.0),
        ):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or not lo <= v <= hi:
                raise ValueError(f"HybridConfig.{name}: must be a number in [{lo}, {hi}], got {v!r}")
        if self.pso_fraction == 0.0 or self.nlp_fraction == 0.0:
            raise ValueError("HybridConfig.pso_fraction and HybridConfig.nlp_fraction: must be > 0")
        if not isinstance(self.lifted, bool):
            raise ValueError(f"HybridConfig.lifted: expected a bool, got {self.lifted!r}")


class RouteArchive:
    """The cheapest distinct feasible paths seen, at most ``size`` of them.

    Parameters
    ----------
    size : int
    tolerance : float, metres
        Two paths (of the same number of points) are the same route when every
        pair of corresponding points is within ``tolerance``.
    """

    def __init__(self, size: int, tolerance: float) -> None:
        self.size = int(size)
        self.tolerance = float(tolerance)
        self.paths: list[np.ndarray] = []
        self.costs: list[float] = []

    def same_route(self, a: np.ndarray, b: np.ndarray) -> bool:
        """Whether two paths are within the tolerance at every point."""
        return bool(np.max(np.sqrt(((np.asarray(a) - np.asarray(b)) ** 2).sum(-1))) <= self.tolerance)

    def matches(self, path: np.ndarray) -> np.ndarray:
        """Which archived paths are the same route as ``path`` (bool, one per entry)."""
        if not self.paths:
            return np.zeros(0, dtype=bool)
        d = np.sqrt(((np.stack(self.paths) - path[None]) ** 2).sum(-1)).max(axis=1)
        return d <= self.tolerance

    def add(self, paths: np.ndarray, costs: np.ndarray) -> None:
        """Offer evaluated paths (N, K, 3) with their costs (``inf`` = infeasible).

        Runs on every PSO batch, so it is vectorized: one distance matrix between
        the batch's feasible paths that beat the worst archived one and the archive,
        then a short greedy pass over the candidates that match no archived route.
        """
        costs = np.asarray(costs, dtype=float)
        worst = max(self.costs) if len(self.costs) >= self.size else math.inf
        idx = np.flatnonzero(np.isfinite(costs) & (costs < worst))
        if idx.size == 0:
            return
        idx = idx[np.argsort(costs[idx], kind="stable")]
        cand = np.asarray(paths[idx], dtype=float)
        cc = costs[idx]
        if self.paths:
            arch = np.stack(self.paths)
            d_ca = np.sqrt(((cand[:, None] - arch[None]) ** 2).sum(-1)).max(-1) <= self.tolerance
            for j in np.flatnonzero(d_ca.any(axis=0)):
                i = int(np.argmax(d_ca[:, j]))  # the cheapest candidate on route j
                if cc[i] < self.costs[j]:
                    self.paths[j], self.costs[j] = cand[i].copy(), float(cc[i])
            fresh = np.flatnonzero(~d_ca.any(axis=1))
            self._merge()
        else:
            fresh = np.arange(cand.shape[0])
        taken: list[int] = []
        for i in fresh:
            if taken:
                d = np.sqrt(((cand[taken] - cand[i][None]) ** 2).sum(-1)).max(-1)
                if np.any(d <= self.tolerance):
                    continue  # a cheaper candidate of this batch is the same route
            taken.append(int(i))
            if len(taken) >= self.size:
                break  # later candidates are costlier than these: they would be dropped
        for i in taken:
            self.paths.append(cand[i].copy())
            self.costs.append(float(cc[i]))
        while len(self.costs) > self.size:
            j = int(np.argmax(self.costs))
            del self.paths[j]
            del self.costs[j]

    def _merge(self) -> None:
        """Drop entries that drifted onto the same route as a cheaper entry."""
        order = np.argsort(self.costs, kind="stable")
        kept: list[int] = []
        for j in order:
            if not any(self.same_route(self.paths[j], self.paths[k]) for k in kept):
                kept.append(int(j))
        if len(kept) < len(self.costs):
            self.paths = [self.paths[j] for j in kept]
            self.costs = [self.costs[j] for j in kept]

    def best_first(self) -> list[tuple[np.ndarray, float]]:
        """The archived ``(path, cost)`` pairs, cheapest first."""
        order = np.argsort(self.costs, kind="stable")
        return [(self.paths[i], self.costs[i]) for i in order]


class _Phase:
    """A view of an outer :class:`Run` for one phase (duck-typed like ``Run``).

    Evaluations go to the outer run (counted, incumbent, trace) and are also offered
    to ``archive``; the phase stops at its own evaluation/time limit or when the
    outer run stops; ``iteration_done`` forwards to the outer run (its callback).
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
        n = paths.shape[0]
        allowed = self.remaining_evaluations()
        m = n if allowed >= n else int(allowed)
        costs = np.full(n, math.inf)
        viol = np.full(n, math.inf)
        raw = np.full(n, math.inf)
        if m > 0:
            c, v, r = self.run.evaluate(paths[:m])
            costs[:m], viol[:m], raw[:m] = c, v, r
            if self.archive is not None:
                self.archive.add(paths[:m], c)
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
        ``extras``: ``phases`` (one letter per phase, ``P`` PSO, ``N`` NLP),
        ``routes_refined``, ``nlp_improved`` (refinements that lowered the best
        cost), ``nlp_f_evals``.
        """
        rng = self.make_rng(rng)
        cfg = self.config
        run = Run(problem, budget, planner=self.name, callback=callback)
        if initial is not None:
            init = np.asarray(initial, dtype=float)
            if init.ndim != 2 or init.shape[1] != 3 or init.shape[0] < 2 or not np.all(np.isfinite(init)):
                raise ValueError(f"pso+nlp: initial must be a finite path of shape (K, 3) with K >= 2, got {init.shape}")
        if problem.n_waypoints == 0:
            run.evaluate(problem.straight_line()[None])
            run.iterations = 1
            return run.result(PlanStatus.CONVERGED, "no free waypoints: the straight line")
        dist = float(np.linalg.norm(problem.goal - problem.start)) or 1.0
        tol = cfg.distinct * dist
        refined_keys: list[np.ndarray] = []
        phases: list[str] = []
        spent: list[str] = []
        n_refined = n_improved = f_evals = 0
        seed_path = None if initial is None else initial
        phase_evals = float(cfg.pso_evaluations)
        cycle = 0
        nlp_active = True
        while not run.should_stop():
            # -- PSO phase
            archive = RouteArchive(cfg.routes, tol)
            # a PSO phase after an NLP phase that had nothing new to refine runs on
            # without a time limit of its own (restarting the swarm would only waste it)
            until = run.elapsed() + cfg.pso_fraction * run.remaining_seconds() if nlp_active else math.inf
            phase = _Phase(run, evaluations=int(phase_evals), until_s=until, archive=archive)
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
                key = np.array(path, dtype=float)
                if any(archive.same_route(key, k) for k in refined_keys):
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
                refined_keys.append(key)
                if rep.feasible:
                    refined_keys.append(np.array(rep.path))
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
