"""Tests of the OMPL adapters (``make("ompl:RRTstar")`` etc.); skipped without the extra."""

from __future__ import annotations

import importlib.util
import json
import math

import numpy as np
import pytest

from experiments.scenarios import paper
from planners import Box, Budget, PlanStatus, Problem, World, available, make
from planners import ompl_adapter

NAMES = ["ompl:RRTstar", "ompl:InformedRRTstar", "ompl:BITstar", "ompl:PRMstar"]
BOUNDS = ((0, 1000), (0, 1000), (0, 600))


def test_missing_extra_gives_clear_error(monkeypatch):
    """Without the ompl package: a clear ValueError, from the registry and from the class."""
    from planners import registry

    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a, **k: None if name == "ompl" else real(name, *a, **k))
    with pytest.raises(ValueError, match=r"^ompl extra not installed: pip install 'uavplan\[ompl\]'$"):
        ompl_adapter.OMPLPlanner(algorithm="RRTstar")
    if "ompl:AITstar" not in registry.available():
        with pytest.raises(ValueError, match=r"ompl extra not installed"):
            make("ompl:AITstar")


def test_registered_only_with_the_extra():
    present = importlib.util.find_spec("ompl") is not None
    assert all((n in available()) == present for n in NAMES)



@pytest.mark.ompl
@pytest.mark.parametrize("name", NAMES)
def test_paper_problem_cost_through_shared_model(name):
    problem = paper(2).problem(3)
    result = make(name, seed=2).solve(problem, Budget(evaluations=150, seconds=5.0))
    assert result.feasible, result.message
    assert result.path.ndim == 2 and result.path.shape[1] == 3 and result.path.shape[0] >= 2
    costs, viol = problem.evaluate(result.path[None])
    assert viol[0] == 0.0
    assert result.cost == pytest.approx(float(costs[0]), rel=1e-12)
    # the evaluation rule: ceil(segment checks / (n_waypoints + 1)), never above the budget
    segs = problem.n_waypoints + 1
    assert result.extras["segment_checks"] <= 150 * segs
    assert result.evaluations == math.ceil(result.extras["segment_checks"] / segs)
    assert result.extras["algorithm"] == name.split(":")[1]
    assert result.planner == name


@pytest.mark.ompl
def test_narrow_gap_exact_validator():
    """A wall with a 12 m gap: any returned path is exactly feasible (closed boxes, no resolution)."""
    wall = [Box(480, 0, 0, 520, 494, 600), Box(480, 506, 0, 520, 1000, 600)]
    problem = Problem(World(BOUNDS, wall), (50, 500, 60), (950, 500, 60))
    result = make("ompl:RRTstar", seed=0).solve(problem, Budget(evaluations=3000, seconds=5.0))
    assert result.feasible
    assert problem.is_feasible(result.path)
    # every segment crossing x = 500 does so through the gap
    p = result.path
    for a, b in zip(p[:-1], p[1:]):
        if (a[0] - 500) * (b[0] - 500) < 0:
            t = (500 - a[0]) / (b[0] - a[0])
            y = a[1] + t * (b[1] - a[1])
            assert 494 < y < 506


@pytest.mark.ompl
def test_clearance_is_respected():
    world = World(BOUNDS, [Box.from_footprint(500, 500, 200, 200, 400)])
    problem = Problem(world, (50, 500, 60), (950, 500, 60), clearance=40.0)
    result = make("ompl:InformedRRTstar", seed=1).solve(problem, Budget(evaluations=500, seconds=5.0))
    assert result.feasible and problem.is_feasible(result.path)
    loose = Problem(world, (50, 500, 60), (950, 500, 60))
    assert loose.is_feasible(result.path)


@pytest.mark.ompl
def test_simplification_inside_budget_and_switchable():
    problem = paper(0).problem(0)
    on = make("ompl:RRTstar", seed=4).solve(problem, Budget(evaluations=400))
    off = make("ompl:RRTstar", seed=4, simplify=False).solve(problem, Budget(evaluations=400))
    assert on.extras["simplified"] is True and off.extras["simplified"] is False
    assert on.evaluations <= 400 and off.evaluations <= 400
    assert on.feasible and off.feasible


@pytest.mark.ompl
def test_time_budget_kept_with_simplification():
    problem = paper(1).problem(0)
    planner = make("ompl:PRMstar", seed=1)
    result = planner.solve(problem, Budget(seconds=0.3))
    assert result.wall_s <= 0.3 + 0.25
    assert result.status is PlanStatus.BUDGET_EXHAUSTED
    assert result.feasible


@pytest.mark.ompl
@pytest.mark.parametrize(
    "kwargs",
    [{"algorithm": "NoSuchPlanner"}, {"simplify_share": 0.95}, {"slice_checks": 0}, {"range_m": -1.0}, {"bogus": 1}],
)
def test_bad_parameters(kwargs):
    with pytest.raises(ValueError):
        make("ompl:RRTstar", **kwargs)


@pytest.mark.ompl
def test_algorithm_missing_from_installed_ompl():
    from ompl import geometric as og

    missing = [a for a in ompl_adapter.ALGORITHMS if not hasattr(og, a)]
    if not missing:  # pragma: no cover - a full OMPL build
        pytest.skip("the installed OMPL has every listed planner")
    with pytest.raises(ValueError, match="has no planner"):
        ompl_adapter.OMPLPlanner(algorithm=missing[0])


@pytest.mark.ompl
def test_plan_command_end_to_end(tmp_path):
    from experiments.cli import main

    out = tmp_path / "plan"
    code = main(["plan", "--planner", "ompl:BITstar", "--budget", "0.3", "--seed", "1", "--uav", "2", "--out", str(out)])
    assert code == 0
    info = json.loads((out / "result.json").read_text())
    assert info["planner"] == "ompl:BITstar" and info["feasible"] is True
    assert (out / "world.png").stat().st_size > 0 and (out / "anytime.png").stat().st_size > 0
    rows = (out / "path.csv").read_text().strip().splitlines()
    assert rows[0] == "index,x,y,z" and len(rows) - 1 == len(info["path"]) >= 2
    assert main(["plan", "--planner", "ompl:NoSuch", "--budget", "0.1", "--out", str(tmp_path / "bad")]) == 2


def _free_line_problem() -> Problem:
    """One box far off the straight line from start to goal: the straight line is free."""
    return Problem(World(BOUNDS, [Box.from_footprint(500, 200, 80, 80, 300)]), (200, 500, 60), (800, 520, 90))


@pytest.mark.ompl
def test_bitstar_ends_an_evaluation_budget_once_it_has_nothing_left_to_do():
    """Once no sample can improve the straight line, OMPL's BIT* returns at once from every
    solve without checking a motion: without the idle rule the adapter called it again and
    again (thousands of slices until the seconds ran out; forever under an evaluation
    budget alone)."""
    problem = _free_line_problem()
    budget = Budget(evaluations=2000, seconds=60.0)  # the seconds only guard against a regression
    a = make("ompl:BITstar", seed=5).solve(problem, budget)
    b = make("ompl:BITstar", seed=5).solve(problem, budget)
    assert a.feasible and a.evaluations < 2000
    assert a.extras["slices"] <= 5 + ompl_adapter.IDLE_SLICES
    assert np.array_equal(a.path, b.path) and a.cost == b.cost


@pytest.mark.ompl
def test_a_long_path_loses_its_redundant_vertices_before_ompls_simplifier(monkeypatch):
    """Informed RRT* grows more than a thousand vertices along a free straight line; OMPL's
    simplifier compares all pairs of them per step without looking at its termination
    condition (minutes past the budget), so it is only handed short paths."""
    from ompl import geometric as og

    real = og.PathSimplifier
    reduced, simplified = [], []

    class Spy:
        def __init__(self, *args):
            self.inner = real(*args)

        def reduceVertices(self, path):  # noqa: N802 - OMPL's name
            reduced.append(path.getStateCount())
            return self.inner.reduceVertices(path)

        def simplify(self, path, ptc):
            simplified.append(path.getStateCount())
            return self.inner.simplify(path, ptc)

    monkeypatch.setattr(og, "PathSimplifier", Spy)
    problem = _free_line_problem()
    result = make("ompl:InformedRRTstar", seed=5).solve(problem, Budget(evaluations=2000, seconds=60.0))
    assert result.feasible and result.extras["simplified"]
    assert reduced and reduced[0] > ompl_adapter.SIMPLIFY_MAX_VERTICES  # the case is exercised
    assert simplified and max(simplified) <= ompl_adapter.SIMPLIFY_MAX_VERTICES
