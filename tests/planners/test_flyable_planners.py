"""Planners on the flown model: results agree with problem.evaluate of their path; result.json."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from planners import Box, Budget, Problem, World, make


def _problem() -> Problem:
    world = World(((0, 1000), (0, 1000), (0, 600)), [Box.from_footprint(500, 500, 200, 300, 400)])
    return Problem(world, (60, 500, 80), (940, 500, 80), n_waypoints=4, turn_radius=18.0,
                   start_heading=math.pi / 2, speed=12.0, clearance=5.0)


@pytest.mark.parametrize("name", ["nlp", "pso+nlp", "pso", "de"])
def test_results_on_the_flown_model_agree_with_problem_evaluate(name):
    problem = _problem()
    result = make(name, seed=0).solve(problem, Budget(evaluations=3000, seconds=30))
    cost, viol = problem.evaluate(result.path)
    assert result.feasible == bool(viol[0] == 0.0)
    if result.feasible:
        assert result.cost == cost[0]
        assert problem.flown(result.path).violation == 0.0
    else:
        assert result.cost == math.inf


def test_the_flown_optimum_is_not_the_polyline_one():
    """The same planner and budget on the polyline and the flown model: the polyline's best
    path is not flyable as planned (its corners need room), the flown one is."""
    problem = _problem()
    poly = Problem(problem.world, problem.start, problem.goal, n_waypoints=4, clearance=5.0)
    r_poly = make("pso", seed=0).solve(poly, Budget(evaluations=6000))
    r_fly = make("pso", seed=0).solve(problem, Budget(evaluations=6000))
    assert r_poly.feasible and r_fly.feasible
    assert r_fly.cost >= problem.flown(r_fly.path).cost(problem.cost) - 1e-9
    assert r_fly.cost > r_poly.cost  # turning from north and rounding corners costs length


def test_plan_records_turn_radius_and_start_heading(tmp_path):
    from experiments.cli import main

    assert main(["plan", "--planner", "pso", "--budget", "5", "--evaluations", "600", "--out", str(tmp_path)]) == 0
    info = json.loads((tmp_path / "result.json").read_text())
    assert "turn_radius" in info and "start_heading" in info
    assert info["turn_radius"] is None and info["start_heading"] is None


def test_ompl_reports_the_flown_model():
    pytest.importorskip("ompl")
    problem = _problem()
    result = make("ompl:RRTstar", seed=0).solve(problem, Budget(seconds=1.0))
    cost, viol = problem.evaluate(result.path)
    assert result.feasible == bool(viol[0] == 0.0)
    assert result.cost == (cost[0] if result.feasible else math.inf)
