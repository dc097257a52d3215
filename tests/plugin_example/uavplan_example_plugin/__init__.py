"""An example uavplan planner plugin: the straight line lifted over the obstacles.

The same planner written the two ways uavplan accepts:

* :class:`StraightLiftSearch` (``straight-lift-search``) implements only
  :meth:`~planners.PlannerBase.search`: :class:`planners.PlannerBase` does the rest
  (the generator, the check of ``initial``, the :class:`planners.Run`, the problem
  without free waypoints);
* :class:`StraightLiftPlanner` (``straight-lift``) overrides ``solve`` itself and
  builds its own :class:`planners.Run` (full control, more to get right).

Both give the same paths. The package's ``pyproject.toml`` registers them in the
entry-point group ``uavplan.planners``, so that once the package is installed
``planners.make("straight-lift")`` works without any change to uavplan.
"""

from __future__ import annotations

import numpy as np

from planners import Budget, PlannerBase, PlanResult, Problem, Run

__all__ = ["StraightLiftPlanner", "StraightLiftSearch"]


class StraightLiftPlanner(PlannerBase):
    """Fly the straight line's ground track, lifted to one cruise altitude.

    Each iteration evaluates, in one batch through the shared model, ``batch``
    paths whose inner waypoints follow the straight line's ground track at a common
    altitude between the straight line and the top of the world (altitudes in
    van der Corput order, so more budget only adds altitudes: the planner is anytime
    and deterministic). The best feasible path is kept by :class:`planners.Run`.

    Parameters
    ----------
    seed : int, optional
        Accepted for the common interface; the planner is deterministic.
    batch : int
        Paths evaluated per iteration (>= 1).

    Raises
    ------
    ValueError
        If ``batch`` is not an integer >= 1.
    """

    name = "straight-lift"
    anytime = True
    stochastic = False
    accepts_initial = False

    def __init__(self, seed: int | None = None, *, batch: int = 8) -> None:
        super().__init__(seed)
        if isinstance(batch, bool) or not isinstance(batch, int) or batch < 1:
            raise ValueError(f"straight-lift: batch must be an integer >= 1, got {batch!r}")
        self.batch = batch

    def solve(self, problem: Problem, budget: Budget, *, initial=None, callback=None, rng=None) -> PlanResult:
        """Plan within ``budget``; see :meth:`planners.Planner.solve`."""
        run = Run(problem, budget, planner=self.name, callback=callback)
        line = problem.straight_line()  # (n_waypoints + 2, 3)
        low, top = float(line[:, 2].max()), float(problem.world.upper[2])
        k = 0
        while not run.should_stop():
            fractions = np.array([_van_der_corput(i) for i in range(k, k + self.batch)])
            k += self.batch
            paths = np.repeat(line[None], self.batch, axis=0)
            paths[:, 1:-1, 2] = (low + fractions * (top - low))[:, None]
            run.evaluate(paths)
            if run.iteration_done():
                break
        return run.result()


class StraightLiftSearch(PlannerBase):
    """:class:`StraightLiftPlanner` as a search method (the template does the rest).

    Parameters
    ----------
    seed : int, optional
        Accepted for the common interface; the planner is deterministic.
    batch : int
        Paths evaluated per iteration (>= 1).

    Raises
    ------
    ValueError
        If ``batch`` is not an integer >= 1.
    """

    name = "straight-lift-search"
    anytime = True
    stochastic = False
    accepts_initial = False

    def __init__(self, seed: int | None = None, *, batch: int = 8) -> None:
        super().__init__(seed)
        if isinstance(batch, bool) or not isinstance(batch, int) or batch < 1:
            raise ValueError(f"straight-lift-search: batch must be an integer >= 1, got {batch!r}")
        self.batch = batch

    def search(self, run: Run, rng: np.random.Generator, initial: np.ndarray | None) -> None:
        """Evaluate lifted lines until ``run`` stops; ``run`` keeps the best one."""
        line = run.problem.straight_line()
        low, top = float(line[:, 2].max()), float(run.problem.world.upper[2])
        k = 0
        while not run.should_stop():
            fractions = np.array([_van_der_corput(i) for i in range(k, k + self.batch)])
            k += self.batch
            paths = np.repeat(line[None], self.batch, axis=0)
            paths[:, 1:-1, 2] = (low + fractions * (top - low))[:, None]
            run.evaluate(paths)
            if run.iteration_done():
                break


def _van_der_corput(i: int) -> float:
    """The i-th point of the base-2 van der Corput sequence in [0, 1) (0, 1/2, 1/4, 3/4, ...)."""
    x, denom = 0.0, 1.0
    while i:
        denom *= 2.0
        i, bit = divmod(i, 2)
        x += bit / denom
    return x
