"""The contract every registered planner keeps (run against each name in ``available()``).

Checked for each planner: the result's types and shapes; the evaluation budget
(exactly for planners that count exactly, never exceeded for the others); the time
budget within a generous slack (a correctness check on a shared machine, not a speed
target); a monotone anytime trace; a feasible path on an empty world and a one-box
world, confirmed by the one exact feasibility test; the callback stop; the same result
for the same seed (and a different one for another seed, for stochastic planners);
more evaluation budget never worse for planners that declare ``anytime``.

Both kinds of planner are checked: the built-ins implement the template's
``search`` method (:class:`planners.PlannerBase` does the rest); run through
``tests/planners/test_plugin.py``, the example plugin adds one planner of each kind
(``straight-lift-search`` implements ``search``, ``straight-lift`` overrides ``solve``).

Capabilities are read from the planner: ``anytime``, ``stochastic`` (the
:class:`planners.base.Planner` protocol), ``reproducible`` (default True: same seed
and evaluation budget give the same path; the OMPL PRM* adapter declares False) and
``counts_evaluations_exactly`` (default True; the OMPL adapters declare False: they never exceed an evaluation
budget but may leave part of it unspent).
"""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

from experiments.scenarios import paper
from planners import Box, Budget, Planner, PlanResult, PlanStatus, Problem, World, available, make

#: ``ompl-vo:*`` plan only problems with a turn radius and are judged by the polyline problem of
#: the same world (their curve is flyable by construction): their contract is in test_ompl_vo.py.
NAMES = [n for n in available() if not n.startswith("ompl-vo:")]

#: Evaluation budget of the feasibility and determinism checks; the seconds cap only
#: keeps a slow planner from stalling the suite (it is not what is tested).
SMALL = Budget(evaluations=400, seconds=1.0)

BOUNDS = ((0, 1000), (0, 1000), (0, 600))


def _marks(name: str):
    return [pytest.mark.ompl] if name.startswith("ompl:") else []


PARAMS = [pytest.param(n, id=n, marks=_marks(n)) for n in NAMES]


@pytest.fixture(scope="module")
def empty_problem() -> Problem:
    return Problem(World(BOUNDS), (50, 500, 60), (950, 500, 60))


@pytest.fixture(scope="module")
def box_problem() -> Problem:
    return Problem(World(BOUNDS, [Box.from_footprint(500, 500, 200, 200, 400)]), (50, 500, 60), (950, 500, 60))


@pytest.fixture(scope="module")
def paper_problem() -> Problem:
    return paper(0).problem(1)


def _exact(planner) -> bool:
    return bool(getattr(planner, "counts_evaluations_exactly", True))


def _check_result(result: PlanResult, problem: Problem, name: str) -> None:
    assert isinstance(result, PlanResult)
    assert isinstance(result.path, np.ndarray) and result.path.ndim == 2 and result.path.shape[1] == 3
    assert result.path.shape[0] >= 2
    if not name.startswith("ompl:"):
        assert result.path.shape[0] == problem.n_waypoints + 2
    np.testing.assert_allclose(result.path[0], problem.start, atol=1e-9)
    np.testing.assert_allclose(result.path[-1], problem.goal, atol=1e-9)
    assert isinstance(result.status, PlanStatus)
    assert isinstance(result.feasible, bool)
    assert isinstance(result.evaluations, (int, np.integer)) and result.evaluations >= 0
    assert isinstance(result.wall_s, float) and result.wall_s >= 0
    assert result.trace.ndim == 2 and result.trace.shape[1] == 3 and result.trace.shape[0] >= 1
    # the one exact feasibility test and Eq. 1 through the shared model
    costs, viol = problem.evaluate(result.path[None])
    assert result.feasible == bool(viol[0] == 0.0)
    if result.feasible:
        np.testing.assert_allclose(result.cost, costs[0], rtol=1e-9, atol=1e-6)
        assert result.status in (PlanStatus.CONVERGED, PlanStatus.BUDGET_EXHAUSTED, PlanStatus.STOPPED_BY_CALLBACK, PlanStatus.SOLVER_FAILED)
    else:
        assert math.isinf(result.cost)


def _check_trace(result: PlanResult) -> None:
    t, e, c = result.trace[:, 0], result.trace[:, 1], result.trace[:, 2]
    assert np.all(np.diff(t) >= 0), "trace times must not decrease"
    assert np.all(np.diff(e) >= 0), "trace evaluations must not decrease"
    assert np.all(np.diff(c) <= 0), "trace best cost must not increase"
    assert e[-1] == result.evaluations
    if result.feasible:
        np.testing.assert_allclose(c[-1], result.cost, rtol=1e-12)


@pytest.mark.parametrize("name", PARAMS)
def test_protocol_and_shapes(name, paper_problem):
    planner = make(name, seed=0)
    assert isinstance(planner, Planner)
    assert planner.name == name
    for flag in ("anytime", "stochastic", "accepts_initial"):
        assert isinstance(getattr(planner, flag), bool)
    result = planner.solve(paper_problem, SMALL)
    _check_result(result, paper_problem, name)
    _check_trace(result)
    assert result.planner == name


@pytest.mark.parametrize("name", PARAMS)
def test_evaluation_budget_kept(name, paper_problem):
    planner = make(name, seed=1)
    for n in (1, 37, 250):
        result = planner.solve(paper_problem, Budget(evaluations=n, seconds=10.0))
        assert result.evaluations <= n, f"{name}: spent {result.evaluations} > {n} evaluations"
        if _exact(planner) and result.status is not PlanStatus.CONVERGED:
            # a run that ended because of the budget spent all of it (a planner that
            # converged, e.g. IPOPT, may legitimately stop earlier)
            assert result.evaluations == n, f"{name}: spent {result.evaluations} of {n} evaluations ({result.status})"
        assert np.all(result.trace[:, 1] <= n)
        _check_trace(result)


@pytest.mark.parametrize("name", PARAMS)
def test_zero_budget_returns_a_result(name, paper_problem):
    result = make(name, seed=0).solve(paper_problem, Budget(evaluations=0))
    _check_result(result, paper_problem, name)
    assert result.evaluations == 0


@pytest.mark.parametrize("name", PARAMS)
def test_time_budget_within_slack(name, paper_problem):
    planner = make(name, seed=0)
    planner.solve(paper_problem, Budget(evaluations=10))  # first-call set-up (compilation, imports)
    t0 = time.perf_counter()
    result = planner.solve(paper_problem, Budget(seconds=0.2))
    outer = time.perf_counter() - t0
    slack = 0.25  # generous: the machine is shared; this checks the stop rule, not speed
    assert result.wall_s <= 0.2 + slack, f"{name}: wall_s {result.wall_s:.3f} s for a 0.2 s budget"
    assert outer <= 0.2 + slack + 0.5, f"{name}: solve took {outer:.3f} s for a 0.2 s budget"
    _check_result(result, paper_problem, name)
    _check_trace(result)


@pytest.mark.parametrize("name", PARAMS)
def test_feasible_on_empty_and_one_box_world(name, empty_problem, box_problem):
    for problem in (empty_problem, box_problem):
        result = make(name, seed=0).solve(problem, SMALL)
        _check_result(result, problem, name)
        assert result.feasible, f"{name}: no feasible path ({result.status}, {result.message})"
        assert problem.is_feasible(result.path)


@pytest.mark.parametrize("name", PARAMS)
def test_callback_stops_after_one_iteration(name, paper_problem):
    calls = []

    def stop(partial: PlanResult) -> bool:
        calls.append(partial)
        return True

    result = make(name, seed=0).solve(paper_problem, Budget(evaluations=5000, seconds=10.0), callback=stop)
    assert result.status is PlanStatus.STOPPED_BY_CALLBACK
    assert result.iterations == 1
    assert len(calls) == 1
    assert isinstance(calls[0], PlanResult)
    _check_result(result, paper_problem, name)


@pytest.mark.parametrize("name", PARAMS)
def test_same_seed_same_result(name, paper_problem):
    # evaluation budgets only (a time budget is not reproducible); small for OMPL,
    # whose BIT* spends far more time per segment check than the others per path
    budget = Budget(evaluations=50 if name.startswith("ompl:") else 300)
    planner = make(name, seed=7)
    if not getattr(planner, "reproducible", True):
        pytest.skip(f"{name} declares itself not reproducible (reproducible = False)")
    r1 = make(name, seed=7).solve(paper_problem, budget)
    r2 = make(name, seed=7).solve(paper_problem, budget)
    np.testing.assert_array_equal(r1.path, r2.path)
    assert r1.cost == r2.cost and r1.evaluations == r2.evaluations
    r3 = planner.solve(paper_problem, budget)  # a reused planner object starts from its seed again
    np.testing.assert_array_equal(r1.path, r3.path)
    if planner.stochastic:
        results = [r1] + [make(name, seed=s).solve(paper_problem, budget) for s in (8, 9, 10)]
        found = [r.path for r in results if r.feasible]  # without a feasible path all return the straight line
        if len(found) >= 2:
            assert any(
                f.shape != found[0].shape or not np.array_equal(f, found[0]) for f in found[1:]
            ), f"{name} is declared stochastic but different seeds gave the same path"


@pytest.mark.parametrize("name", PARAMS)
def test_more_budget_never_worse_when_anytime(name, paper_problem):
    planner = make(name, seed=3)
    if not planner.anytime:
        pytest.skip(f"{name} does not declare itself anytime")
    costs = [planner.solve(paper_problem, Budget(evaluations=n)).cost for n in (100, 400, 1200)]
    assert costs[1] <= costs[0] and costs[2] <= costs[1], f"{name}: costs {costs} for 100/400/1200 evaluations"


@pytest.mark.parametrize("name", PARAMS)
def test_a_valid_initial_path_is_accepted(name, paper_problem):
    # any number of points from start to goal: used by planners that accept it, ignored by the others
    initial = paper_problem.straight_line(4)
    initial[1:-1, 2] += 50.0
    result = make(name, seed=0).solve(paper_problem, SMALL, initial=initial)
    _check_result(result, paper_problem, name)
    _check_trace(result)
