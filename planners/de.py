"""Differential evolution over the waypoints: a thin adapter over
:func:`scipy.optimize.differential_evolution` (``make("de")``).

The decision vector is the ``3 * n_waypoints`` coordinates of the free waypoints,
bounded by the world's box. Every generation is evaluated in **one batch call** of
the shared model (``vectorized=True``, ``updating="deferred"``): scipy hands over an
array of shape ``(N, S)``, one small shim transposes it to ``S`` candidate paths of
shape ``(n_waypoints + 2, 3)`` and passes them to :meth:`planners.base.Run.evaluate`,
which counts evaluations, cuts the last batch at an evaluation budget (the cut
candidates get ``inf``), keeps the incumbent and records the anytime trace. scipy's
``callback(intermediate_result)`` returns True when the run must stop (budget spent,
or the user's callback asked to stop). ``polish=False``: the L-BFGS-B polish would
spend evaluations outside the budget. ``rng=`` is passed a generator drawn from the
solve's generator, so the same seed and evaluation budget give the same path bit for
bit.

Constraint handling (measured choice)
-------------------------------------
``constraint="penalty"`` (default) scores a candidate ``raw Eq. 1 cost + penalty *
violation`` (violation in metres of path inside obstacles, see
:meth:`planners.problem.Problem.evaluate`). ``constraint="deb"`` scalarises Deb's
feasibility rules: a feasible candidate scores its Eq. 1 cost, an infeasible one
``U + violation`` where ``U`` (:func:`infeasible_offset`) bounds the Eq. 1 cost of any
path inside the bounds; since DE only compares scores this *is* Deb's rule set
(feasible beats infeasible, less violation beats more, then lower cost), with one
objective call per generation (scipy's own ``constraints=`` would call the model a
second time). Either way the *incumbent* is the best feasible path (kept by
:class:`~planners.base.Run`), so a penalty never makes the result infeasible.

On the 20 paper problems (``experiments.scenarios.paper(seed).problem(uav)``, seeds
0-3, UAVs 0-4, planner seed = scenario seed, 40 members, evaluation budgets so the
numbers are reproducible) every configuration finds feasible paths, and Deb's rules and
the penalty weights ``w`` = 100, 10, 1, 0.3 and 0.1 differ in median Eq. 1 cost at
2000, 10000 and 30000 evaluations (the table is measured in the README, section "The
reference planners"). Deb's rules stall (the population collapses onto the first
feasible corridor: the median no longer falls with more evaluations), a small penalty
lets the population cut corners through obstacles and slide along their faces, and too
small a penalty (0.03, 0.1) lets it settle inside them. ``penalty = 0.3`` is the
default; the structured initial population beat a uniform one.

Restarts
--------
If scipy declares convergence (``tol``/``atol``) before the budget is spent, DE is
restarted with a fresh population that keeps the best path found, so the planner
stays anytime: more budget never gives a worse result for the same seed, because a
longer run replays the shorter one and only adds generations. A restart keeps the
best member, so it intensifies rather than explores: on the 20 paper problems the
median stays the same from 30000 to 100000 evaluations despite the restarts; also
restarting after 50 or 150 generations without improvement changed nothing.

Throughput: scipy's per-generation Python overhead (trial acceptance is a Python
loop over the members) makes DE evaluate far fewer paths per second than the PSO; its
median Eq. 1 cost beside the PSO's at 0.1, 0.5 and 2 s is measured in
``results/REPORT.md``, section "Anytime quality".
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.optimize import differential_evolution

from .base import PlannerBase, PlanResult, Run
from .problem import Problem

__all__ = ["DEConfig", "DEPlanner", "infeasible_offset"]

_STRATEGIES = (
    "best1bin",
    "best1exp",
    "rand1bin",
    "rand1exp",
    "rand2bin",
    "rand2exp",
    "randtobest1bin",
    "randtobest1exp",
    "currenttobest1bin",
    "currenttobest1exp",
    "best2bin",
    "best2exp",
)


@dataclass(frozen=True)
class DEConfig:
    """Hyper-parameters of the DE planner.

    Parameters
    ----------
    population : int
        Number of population members (>= 5, scipy's minimum for an ``init`` array).
    strategy : str
        scipy's mutation strategy, e.g. ``"best1bin"``.
    mutation : float or (float, float)
        Differential weight ``F``, or a ``(min, max)`` dithering range in [0, 2].
    recombination : float
        Crossover probability ``CR`` in [0, 1].
    constraint : {"deb", "penalty"}
        Infeasible candidates are scored by Deb's rules or by a penalty (module notes).
    penalty : float
        Weight of the violation (metres) for ``constraint="penalty"``.
    init : {"structured", "uniform"}
        Initial population: the straight line and detours around the obstacles it
        crosses (:func:`planners.pso.structured_swarm`, the shared helper) or uniform
        in the bounds. The straight line is always member 0 and ``initial=`` member 1.
    tol, atol : float
        scipy's convergence tolerances; on convergence DE restarts (module notes).
    """

    population: int = 40
    strategy: str = "best1bin"
    mutation: float | tuple[float, float] = (0.5, 1.0)
    recombination: float = 0.7
    constraint: str = "penalty"
    penalty: float = 0.3
    init: str = "structured"
    tol: float = 1e-6
    atol: float = 1e-6

    def __post_init__(self) -> None:
        if isinstance(self.population, bool) or not isinstance(self.population, (int, np.integer)) or self.population < 5:
            raise ValueError(f"DEConfig.population: must be an integer >= 5, got {self.population!r}")
        if self.strategy not in _STRATEGIES:
            raise ValueError(f"DEConfig.strategy: unknown {self.strategy!r}; known: {', '.join(_STRATEGIES)}")
        m = self.mutation
        values = list(m) if isinstance(m, (tuple, list)) else [m]
        if len(values) not in (1, 2) or any(
            isinstance(v, bool) or not isinstance(v, (int, float)) or not 0.0 <= v <= 2.0 for v in values
        ):
            raise ValueError(f"DEConfig.mutation: expected a number or (min, max) in [0, 2], got {m!r}")
        if len(values) == 2 and values[0] > values[1]:
            raise ValueError(f"DEConfig.mutation: min {values[0]} exceeds max {values[1]}")
        object.__setattr__(self, "mutation", tuple(float(v) for v in values) if len(values) == 2 else float(values[0]))
        if isinstance(self.recombination, bool) or not isinstance(self.recombination, (int, float)) or not 0.0 <= self.recombination <= 1.0:
            raise ValueError(f"DEConfig.recombination: must be in [0, 1], got {self.recombination!r}")
        if self.constraint not in ("deb", "penalty"):
            raise ValueError(f"DEConfig.constraint: must be 'deb' or 'penalty', got {self.constraint!r}")
        for name in ("penalty", "tol", "atol"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0:
                raise ValueError(f"DEConfig.{name}: must be a finite number >= 0, got {v!r}")
        if self.init not in ("structured", "uniform"):
            raise ValueError(f"DEConfig.init: must be 'structured' or 'uniform', got {self.init!r}")


def infeasible_offset(problem: Problem) -> float:
    """An upper bound on the Eq. 1 cost of any path inside the world's bounds.

    Every segment is at most the bounds' diagonal long and climbs at most their
    height, so ``(n_waypoints + 1) * (diagonal + k_c * height)`` bounds the cost of a
    feasible path; an infeasible path scored above it loses to every feasible one.

    Parameters
    ----------
    problem : Problem

    Returns
    -------
    float
    """
    ext = problem.world.upper - problem.world.lower
    seg = float(np.linalg.norm(ext)) + problem.cost.k_c * float(ext[2])
    return (problem.n_waypoints + 1) * seg + 1.0


class DEPlanner(PlannerBase):
    """Differential evolution over the waypoints (``make("de")``).

    Parameters
    ----------
    seed : int, optional
        Seed of the random stream; each :meth:`solve` starts from it.
    **overrides
        Any :class:`DEConfig` field, e.g. ``population=60`` or ``constraint="penalty"``.

    Raises
    ------
    ValueError
        On an unknown parameter or an invalid value.

    Examples
    --------
    >>> from planners import Budget, make
    >>> from experiments.scenarios import paper
    >>> result = make("de", seed=0).solve(paper(0).problem(0), Budget(evaluations=2000))
    >>> result.feasible, result.evaluations
    (True, 2000)
    """

    name = "de"
    anytime = True
    stochastic = True
    accepts_initial = True
    #: Evaluation budgets are met exactly (the last batch is cut by :class:`Run`).
    counts_evaluations_exactly = True

    def __init__(self, seed: int | None = None, **overrides: Any) -> None:
        super().__init__(seed)
        self.config = self.configure("de", DEConfig(), overrides)

    def _population(self, problem: Problem, rng: np.random.Generator, keep: list[np.ndarray]) -> np.ndarray:
        """Initial population, shape (population, 3 * n_waypoints), inside the bounds."""
        from .pso import PSOConfig, structured_swarm

        n, d = self.config.population, problem.dim
        lo = np.tile(problem.world.lower, problem.n_waypoints)
        hi = np.tile(problem.world.upper, problem.n_waypoints)
        if self.config.init == "structured":
            pop = structured_swarm(problem, n, rng, PSOConfig())
        else:
            pop = rng.uniform(lo, hi, size=(n, d))
        for i, x in enumerate(keep[:n]):
            pop[i] = x
        return np.clip(pop, lo, hi)

    def search(self, run: Run, rng: np.random.Generator, initial: np.ndarray | None) -> PlanResult | None:
        """Run DE generations until ``run`` stops; the best path is ``run``'s incumbent.

        See :meth:`planners.base.PlannerBase.search`. ``initial`` is put in the first
        population next to the straight line.
        """
        problem, budget = run.problem, run.budget
        cfg = self.config
        keep = [problem.straight_line()[1:-1].reshape(-1)]
        if initial is not None:
            keep.append(initial[1:-1].reshape(-1))
        lo = np.tile(problem.world.lower, problem.n_waypoints)
        hi = np.tile(problem.world.upper, problem.n_waypoints)
        # scipy needs lo < hi per coordinate: the world's bounds guarantee it
        bounds = list(zip(lo.tolist(), hi.tolist()))
        offset = infeasible_offset(problem)
        deb = cfg.constraint == "deb"

        def objective(x: np.ndarray) -> np.ndarray:
            # scipy's (N, S) -> our candidates-first (S, n_waypoints + 2, 3)
            costs, viol, raw = run.evaluate(problem.to_path(np.ascontiguousarray(x.T)))
            if deb:
                score = np.where(viol == 0.0, raw, offset + viol)
            else:
                score = raw + cfg.penalty * viol
            return np.where(np.isfinite(viol), score, np.inf)  # cut by the budget: inf

        def de_callback(intermediate_result: Any) -> bool:
            return run.iteration_done()

        restarts = 0
        messages: list[str] = []
        nit_total = 0
        while not run.should_stop():
            if restarts > 0 and run.best_path is not None:
                keep = [run.best_path[1:-1].reshape(-1)] + keep[:1]
            pop = self._population(problem, rng, keep)
            seed = int(rng.integers(0, 2**63 - 1))
            res = differential_evolution(
                objective,
                bounds,
                strategy=cfg.strategy,
                maxiter=budget.iterations if budget.iterations is not None else 10**9,
                popsize=1,  # ignored: the population is given by init
                tol=cfg.tol,
                atol=cfg.atol,
                mutation=cfg.mutation,
                recombination=cfg.recombination,
                rng=np.random.default_rng(seed),
                callback=de_callback,
                polish=False,
                init=pop,
                updating="deferred",
                workers=1,
                vectorized=True,
            )
            nit_total += int(res.nit)
            messages.append(str(res.message))
            if run.should_stop():
                break
            restarts += 1
        run.extras.update(
            {
                "constraint": cfg.constraint,
                "population": cfg.population,
                "restarts": restarts,
                "nit": nit_total,
                "scipy_message": messages[-1] if messages else "",
            }
        )
        return None
