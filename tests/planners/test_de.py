"""Tests of the differential-evolution planner (``make("de")``)."""

from __future__ import annotations

import numpy as np
import pytest

from experiments.scenarios import paper
from planners import Budget, PlanStatus, make
from planners.de import DEConfig, DEPlanner, infeasible_offset
from planners.pso import resample_path


def test_registered_and_configured():
    planner = make("de", seed=3, population=12, constraint="deb")
    assert isinstance(planner, DEPlanner)
    assert planner.name == "de"
    assert planner.config.population == 12
    assert planner.config.constraint == "deb"


@pytest.mark.parametrize(
    "kwargs",
    [
        {"population": 3},
        {"constraint": "soft"},
        {"mutation": 2.5},
        {"mutation": (1.0, 0.5)},
        {"recombination": -0.1},
        {"penalty": float("nan")},
        {"init": "latin"},
        {"strategy": "best9bin"},
        {"bogus": 1},
    ],
)
def test_bad_parameters_raise_value_error(kwargs):
    with pytest.raises(ValueError):
        make("de", **kwargs)


def test_one_batch_call_per_generation(one_box_problem, monkeypatch):
    """Each generation is one vectorized call of the shared model with the whole population."""
    sizes = []
    original = type(one_box_problem).evaluate_full

    def spy(self, paths):
        sizes.append(np.asarray(paths).shape[0])
        return original(self, paths)

    monkeypatch.setattr(type(one_box_problem), "evaluate_full", spy)
    result = make("de", seed=0, population=10).solve(one_box_problem, Budget(evaluations=95))
    assert result.evaluations == 95
    # the initial population, then one call per generation, the last one cut to 5
    assert sizes == [10] * 9 + [5]
    assert result.iterations == 9


@pytest.mark.parametrize("constraint", ["penalty", "deb"])
def test_feasible_on_paper_problem_and_budget_exact(constraint):
    problem = paper(1).problem(2)
    result = make("de", seed=1, constraint=constraint).solve(problem, Budget(evaluations=1234))
    assert result.evaluations == 1234
    assert result.feasible and np.isfinite(result.cost)
    costs, viol = problem.evaluate(result.path[None])
    assert viol[0] == 0.0
    np.testing.assert_allclose(costs[0], result.cost, rtol=0, atol=1e-9)
    assert result.status is PlanStatus.BUDGET_EXHAUSTED
    assert result.extras["constraint"] == constraint


def test_deterministic_for_seed_and_different_across_seeds(one_box_problem):
    b = Budget(evaluations=800)
    r1 = make("de", seed=5).solve(one_box_problem, b)
    r2 = make("de", seed=5).solve(one_box_problem, b)
    r3 = make("de", seed=6).solve(one_box_problem, b)
    np.testing.assert_array_equal(r1.path, r2.path)
    assert r1.cost == r2.cost
    assert not np.array_equal(r1.path, r3.path)


def test_initial_path_is_used(one_box_problem):
    """A good warm start (here: a path over the box) is in the first population."""
    over = np.array([[50, 500, 60], [300, 500, 420], [700, 500, 420], [950, 500, 60]], float)
    cost_over = one_box_problem.evaluate(resample_path(over, 5)[None])[0][0]
    assert np.isfinite(cost_over)
    result = make("de", seed=0, population=8).solve(one_box_problem, Budget(evaluations=8), initial=over)
    assert result.feasible
    assert result.cost <= cost_over + 1e-9
    with pytest.raises(ValueError):
        make("de").solve(one_box_problem, Budget(evaluations=8), initial=np.zeros((4, 2)))


def test_restart_after_convergence_keeps_running(one_box_problem):
    """With a loose tolerance scipy converges early; DE restarts and spends the budget."""
    result = make("de", seed=2, population=6, tol=10.0, atol=1e9).solve(one_box_problem, Budget(evaluations=600))
    assert result.evaluations == 600
    assert result.extras["restarts"] >= 1
    assert result.feasible


def test_infeasible_offset_bounds_every_path(one_box_problem, rng):
    x = rng.uniform(one_box_problem.world.lower, one_box_problem.world.upper, size=(500, 5, 3))
    _, _, raw = one_box_problem.evaluate_full(one_box_problem.to_path(x.reshape(500, -1)))
    assert raw.max() < infeasible_offset(one_box_problem)


def test_config_normalises_mutation():
    assert DEConfig(mutation=[0.4, 0.9]).mutation == (0.4, 0.9)
    assert DEConfig(mutation=1).mutation == 1.0
