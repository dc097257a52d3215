"""Budget, PlanResult, registry and the Run tracker."""

from __future__ import annotations

import math

import numpy as np
import pytest

from planners import Budget, PlanStatus, Run, available, make, register
from planners.registry import spec


class TestBudget:
    @pytest.mark.parametrize(
        "kw",
        [{"seconds": -1}, {"seconds": math.nan}, {"seconds": math.inf}, {"evaluations": -5}, {"evaluations": 2.5}, {"seconds": "1"}, {}],
    )
    def test_invalid(self, kw):
        with pytest.raises(ValueError, match="Budget"):
            Budget(**kw)

    def test_valid(self):
        b = Budget(seconds=1, evaluations=10.0)
        assert b.seconds == 1.0 and b.evaluations == 10 and "10 evals" in b.describe()


class FakeClock:
    def __init__(self):
        self.t = 0.0

    def __call__(self):
        return self.t


def test_run_counts_cuts_and_traces(one_box_problem):
    clock = FakeClock()
    run = Run(one_box_problem, Budget(seconds=10, evaluations=5), clock=clock)
    paths = np.repeat(one_box_problem.straight_line()[None], 8, axis=0)
    over = np.array([one_box_problem.start, [350, 500, 450], [500, 500, 450], [650, 500, 450], [700, 500, 400], [800, 500, 200], one_box_problem.goal])
    paths[3] = over
    clock.t = 1.5
    costs, viol, _ = run.evaluate(paths)
    assert run.evaluations == 5 and np.isinf(costs[5:]).all() and np.isinf(viol[5:]).all()
    assert run.should_stop()
    r = run.result()
    assert r.feasible and r.cost == costs[3] and np.array_equal(r.path, over)
    assert r.trace[0].tolist() == [1.5, 5.0, costs[3]]
    assert r.status is PlanStatus.BUDGET_EXHAUSTED


def test_run_time_budget_with_fake_clock(one_box_problem):
    clock = FakeClock()
    run = Run(one_box_problem, Budget(seconds=2.0), clock=clock)
    assert not run.should_stop()
    clock.t = 2.0
    assert run.should_stop() and run.remaining_seconds() == 0.0


def test_result_is_frozen_and_serialisable(one_box_problem):
    r = make("pso", seed=0).solve(one_box_problem, Budget(evaluations=200))
    with pytest.raises(Exception):
        r.cost = 3.0  # type: ignore[misc]
    with pytest.raises(ValueError):
        r.path[0, 0] = 1.0
    d = r.to_dict()
    assert d["status"] == r.status.value and len(d["path"]) == 7 and d["trace"]["columns"] == ["elapsed_s", "evaluations", "best_cost"]


class TestRegistry:
    def test_available_has_builtins(self):
        names = available()
        assert {"pso", "pso-paper"} <= set(names)

    def test_unknown_planner(self):
        with pytest.raises(ValueError, match="unknown planner 'nope'"):
            make("nope")

    def test_register_and_make(self, one_box_problem):
        from planners.pso import PSOPlanner

        register("test-pso-small", PSOPlanner, defaults={"n_particles": 10}, replace=True)
        p = make("test-pso-small", seed=1)
        assert p.config.n_particles == 10 and p.name == "test-pso-small"
        assert spec("test-pso-small").source == "register"
        with pytest.raises(ValueError, match="already registered"):
            register("test-pso-small", PSOPlanner)
        with pytest.raises(ValueError, match="invalid planner name"):
            register("bad name!", PSOPlanner)

    def test_bad_seed(self):
        with pytest.raises(ValueError, match="seed"):
            make("pso", seed=-1)
