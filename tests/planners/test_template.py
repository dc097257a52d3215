"""The planner template (PlannerBase.solve -> search), Run.phase, warm_up and the PlanResult repr."""

from __future__ import annotations

import json
import re
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from planners import Box, Budget, PlannerBase, PlanResult, PlanStatus, Problem, Run, World, make, register_warm_up, warm_up
from planners import base

ROOT = Path(__file__).resolve().parents[2]


class FakeClock:
    def __init__(self):
        self.t = 0.0

    def __call__(self):
        return self.t


class Recorder(PlannerBase):
    """Evaluates the straight line lifted by 10 m per iteration; records what search got."""

    name = "recorder"
    stochastic = False

    def __init__(self, seed=None):
        super().__init__(seed)
        self.calls: list[tuple[Run, np.random.Generator, np.ndarray | None]] = []

    def search(self, run, rng, initial):
        self.calls.append((run, rng, initial))
        lift = 0.0
        while not run.should_stop():
            path = run.problem.straight_line()
            path[1:-1, 2] += lift
            run.evaluate(path[None])
            lift += 10.0
            if run.iteration_done():
                break
        return None


# -- the template ------------------------------------------------------------------------------


def test_search_is_all_a_planner_implements(one_box_problem):
    planner = Recorder()
    result = planner.solve(one_box_problem, Budget(evaluations=40))
    assert isinstance(result, PlanResult) and result.feasible and result.evaluations == 40
    assert result.planner == "recorder" and result.iterations == 40
    (run, rng, initial), = planner.calls
    assert isinstance(run, Run) and run.problem is one_box_problem and initial is None
    assert isinstance(rng, np.random.Generator)
    given = np.random.default_rng(3)
    planner.solve(one_box_problem, Budget(evaluations=1), rng=given)
    assert planner.calls[-1][1] is given


def test_search_may_return_its_own_result(one_box_problem):
    class Converges(PlannerBase):
        name = "converges"

        def search(self, run, rng, initial):
            run.evaluate(run.problem.straight_line()[None])
            return run.result(PlanStatus.SOLVER_FAILED, "my message")

    r = Converges().solve(one_box_problem, Budget(evaluations=10))
    assert r.status is PlanStatus.SOLVER_FAILED and r.message == "my message" and r.evaluations == 1


def test_base_without_search_says_what_to_implement(one_box_problem):
    with pytest.raises(NotImplementedError, match="search"):
        PlannerBase().solve(one_box_problem, Budget(evaluations=1))


def test_initial_is_checked_resampled_and_pinned(one_box_problem):
    planner = Recorder()
    p = one_box_problem
    detour = np.array([p.start, [300, 300, 60], [700, 300, 60], p.goal])
    planner.solve(p, Budget(evaluations=1), initial=detour)
    got = planner.calls[-1][2]
    assert got.shape == (p.n_waypoints + 2, 3)
    np.testing.assert_array_equal(got[0], p.start)
    np.testing.assert_array_equal(got[-1], p.goal)
    near = detour.copy()
    near[0] += 1e-7  # within the tolerance: the end point is set exactly
    planner.solve(p, Budget(evaluations=1), initial=near)
    np.testing.assert_array_equal(planner.calls[-1][2][0], p.start)
    for bad, match in (
        (np.zeros((3, 2)), "shape"),
        (np.full((4, 3), np.nan), "finite"),
        (detour[:1], "K >= 2"),
        (detour + [0.0, 5.0, 0.0], "from the problem's start to its goal"),
        (np.vstack([detour[:-1], [900, 500, 60]]), "its goal is"),
    ):
        with pytest.raises(ValueError, match=match):
            planner.solve(p, Budget(evaluations=1), initial=bad)


@pytest.mark.parametrize("name", ["pso", "de", "nlp", "pso+nlp"])
def test_builtin_planners_check_initial_the_same_way(name, one_box_problem):
    wrong_start = one_box_problem.straight_line() + [0.0, 20.0, 0.0]
    with pytest.raises(ValueError, match=rf"^{re.escape(name)}: initial must run from the problem's start"):
        make(name).solve(one_box_problem, Budget(evaluations=5), initial=wrong_start)


def test_no_free_waypoints_is_the_straight_line_without_search(one_box_world):
    planner = Recorder()
    clear = Problem(one_box_world, (50, 100, 60), (950, 100, 60), n_waypoints=0)
    r = planner.solve(clear, Budget(evaluations=50))
    assert planner.calls == []
    assert r.status is PlanStatus.CONVERGED and r.feasible and r.evaluations == 1 and r.iterations == 1
    np.testing.assert_array_equal(r.path, clear.straight_line())
    blocked = Problem(one_box_world, (50, 500, 60), (950, 500, 60), n_waypoints=0)
    r = planner.solve(blocked, Budget(evaluations=50))
    assert r.status is PlanStatus.NO_FEASIBLE_FOUND and not r.feasible and math.isinf(r.cost)


def test_a_planner_of_any_number_of_points_is_searched_and_keeps_initial(one_box_world):
    class AnyK(Recorder):
        waypoint_planner = False

    planner = AnyK()
    p = Problem(one_box_world, (50, 100, 60), (950, 100, 60), n_waypoints=0)
    three = np.array([p.start, [500, 50, 60], p.goal])
    r = planner.solve(p, Budget(evaluations=3), initial=three)
    assert len(planner.calls) == 1 and r.evaluations == 3
    np.testing.assert_array_equal(planner.calls[0][2], three)


# -- Run.phase ------------------------------------------------------------------------------------


def test_phase_counts_into_its_run_and_cuts_at_its_own_limit(one_box_problem):
    clock = FakeClock()
    run = Run(one_box_problem, Budget(evaluations=100), clock=clock)
    seen = []
    phase = run.phase(evaluations=5, observe=lambda paths, costs: seen.append((paths.shape[0], costs.copy())))
    assert isinstance(phase, Run)
    paths = np.repeat(one_box_problem.straight_line()[None], 8, axis=0)
    paths[2, 1:-1, 2] = 450.0  # over the box: feasible
    costs, viol, _ = phase.evaluate(paths)
    assert run.evaluations == 5 and phase.evaluations == 5
    assert np.isinf(costs[5:]).all() and np.isinf(viol[5:]).all()
    assert seen[0][0] == 5 and np.array_equal(seen[0][1], costs[:5])
    assert phase.should_stop() and not run.should_stop()
    assert phase.remaining_evaluations() == 0 and run.remaining_evaluations() == 95
    np.testing.assert_array_equal(run.best_path, paths[2])
    np.testing.assert_array_equal(phase.best_path, run.best_path)
    assert phase.best_cost == run.best_cost and phase.trace is run.trace


def test_phase_time_limit_and_the_run_limit(one_box_problem):
    clock = FakeClock()
    run = Run(one_box_problem, Budget(seconds=10.0), clock=clock)
    clock.t = 1.0
    phase = run.phase(seconds=2.0)
    assert phase.remaining_seconds() == 2.0 and phase.remaining_evaluations() == math.inf
    clock.t = 2.5
    assert not phase.should_stop() and phase.remaining_seconds() == 0.5
    clock.t = 3.0
    assert phase.should_stop() and not run.should_stop()
    unlimited = run.phase()
    assert not unlimited.should_stop() and unlimited.remaining_seconds() == run.remaining_seconds()
    clock.t = 10.0
    assert unlimited.should_stop()


def test_phase_shares_iterations_callback_and_result_but_not_extras(one_box_problem):
    calls = []
    run = Run(one_box_problem, Budget(evaluations=100), callback=lambda partial: calls.append(partial) or len(calls) >= 2)
    phase = run.phase(evaluations=50)
    phase.extras["mine"] = 1
    assert phase.iteration_done() is False and run.iterations == 1 and phase.iterations == 1
    assert phase.iteration_done() is True and run.stopped_by_callback and phase.stopped_by_callback
    assert "mine" not in run.extras and len(calls) == 2
    phase.iterations = 7
    assert run.iterations == 7
    r = phase.result()
    assert r.status is PlanStatus.STOPPED_BY_CALLBACK and r.iterations == 7


def test_nested_phases_keep_the_tightest_limit(one_box_problem):
    run = Run(one_box_problem, Budget(evaluations=100))
    outer = run.phase(evaluations=10)
    inner = outer.phase(evaluations=30)
    inner.evaluate(np.repeat(one_box_problem.straight_line()[None], 20, axis=0))
    assert run.evaluations == 10 and inner.should_stop() and outer.should_stop() and not run.should_stop()


@pytest.mark.parametrize("kw", [{"evaluations": -1}, {"evaluations": 2.5}, {"seconds": -0.1}, {"seconds": math.nan}, {"seconds": "1"}])
def test_phase_rejects_bad_limits(kw, one_box_problem):
    with pytest.raises(ValueError, match="Run.phase"):
        Run(one_box_problem, Budget(evaluations=10)).phase(**kw)


def test_hybrid_has_no_phase_impersonation():
    from planners import hybrid, pso

    assert not hasattr(hybrid, "_PhasePSO") and not hasattr(hybrid, "_Phase")
    assert not hasattr(pso.PSOPlanner, "_make_run")
    assert "10**15" not in Path(hybrid.__file__).read_text()


# -- warm_up ----------------------------------------------------------------------------------------


def test_warm_up_runs_each_callable_once_and_again_when_registered_again():
    calls = []
    register_warm_up("test.counter", lambda: calls.append(1))
    try:
        warm_up()
        warm_up()
        assert calls == [1]
        make("pso")
        assert calls == [1]
        register_warm_up("test.counter", lambda: calls.append(2))
        assert warm_up() >= 0.0 and calls == [1, 2]
        assert warm_up() == 0.0
    finally:
        base._WARM_UPS.pop("test.counter", None)
        base._WARMED.discard("test.counter")


def test_warm_up_rejects_bad_registrations():
    with pytest.raises(ValueError, match="name"):
        register_warm_up("", lambda: None)
    with pytest.raises(ValueError, match="callable"):
        register_warm_up("x", 3)  # type: ignore[arg-type]


#: In a fresh process: make each planner, then count the numba specialisations that
#: appear during its solves (compiled, or loaded from the on-disk cache, inside solve).
FRESH = r"""
import json, sys
import numba
import planners
from planners import Box, Budget, Problem, World, make
from planners.problem import MovingBox
from experiments.scenarios import paper
import planners.collision, planners.timed

def signatures():
    out = {}
    for mod in (planners.collision, planners.timed):
        for k, v in vars(mod).items():
            if isinstance(v, numba.core.registry.CPUDispatcher):
                out[mod.__name__ + "." + k] = len(v.signatures)
    return out

world = World(((0, 1000), (0, 1000), (0, 600)), [Box.from_footprint(500, 500, 200, 200, 400)])
problems = [
    paper(0).problem(0),
    Problem(world, (50, 500, 60), (950, 500, 60)),
    Problem(World(((0, 1000), (0, 1000), (0, 600))), (50, 500, 60), (950, 500, 60)),
    Problem(world, (50, 500, 60), (950, 500, 60), moving=(MovingBox(Box(400, 100, 0, 450, 150, 200), (0, 5, 0)),),
            speed=12.0, max_turn=1.5, max_slope=1.0),
]
new = {}
for name in sys.argv[1:]:
    planner = make(name, seed=0)
    before = signatures()
    for p in problems:
        planner.solve(p, Budget(evaluations=300))
    after = signatures()
    new[name] = {k: after[k] - before.get(k, 0) for k in after if after[k] != before.get(k, 0)}
print(json.dumps(new))
"""


def test_no_kernel_is_compiled_or_loaded_inside_a_first_solve():
    names = ["pso", "pso-paper", "de", "nlp", "pso+nlp"]
    proc = subprocess.run(
        [sys.executable, "-c", FRESH, *names], capture_output=True, text=True, timeout=900, cwd=ROOT
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    new = json.loads(proc.stdout.strip().splitlines()[-1])
    assert new == {name: {} for name in names}


# -- the PlanResult repr -----------------------------------------------------------------------


def test_plan_result_repr_is_one_short_line(one_box_problem):
    r = make("pso", seed=0).solve(one_box_problem, Budget(evaluations=3000))
    assert r.trace.shape[0] > 3
    text = repr(r)
    assert text == str(r) and "\n" not in text and len(text) < 250
    for part in ("planner='pso'", "status=budget_exhausted", f"evaluations={r.evaluations}", "feasible=True",
                 "path=7 points", f"trace={r.trace.shape[0]} rows", f"cost={r.cost:.6g}"):
        assert part in text
