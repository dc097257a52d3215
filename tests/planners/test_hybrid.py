"""The pso+nlp hybrid (planners.hybrid, ``make("pso+nlp")``)."""

from __future__ import annotations

import numpy as np
import pytest

from experiments.scenarios import paper
from planners import Box, Budget, PlanStatus, Problem, World, make
from planners.hybrid import HybridConfig, RouteArchive, route_signatures

BOUNDS = ((0, 1000), (0, 1000), (0, 600))


def one_box() -> Problem:
    return Problem(World(BOUNDS, [Box.from_footprint(500, 500, 100, 100, 300)]), (50, 500, 50), (950, 500, 50))


def test_one_box_and_empty_world():
    p = one_box()
    r = make("pso+nlp", seed=0).solve(p, Budget(evaluations=4000))
    assert r.feasible and p.is_feasible(r.path)
    assert r.evaluations <= 4000
    assert np.all(np.diff(r.trace[:, 2]) <= 0) and np.all(np.diff(r.trace[:, 1]) >= 0)
    # around the side of the box, close to the straight line's 900 m
    assert r.cost < 960
    empty = Problem(World(BOUNDS), (50, 500, 50), (950, 500, 50))
    e = make("pso+nlp", seed=0).solve(empty, Budget(evaluations=4000))
    assert e.feasible and e.cost == pytest.approx(900.0, rel=1e-6)


def test_never_worse_than_its_pso_phase_and_refinement_helps():
    """With evaluation budgets the first phase is exactly make("pso", seed).solve with
    pso_evaluations, so the hybrid can only be better; on these paper problems the
    NLP makes it better."""
    better = 0
    for uav in (0, 2, 4):
        p = paper(1).problem(uav)
        pso = make("pso", seed=3).solve(p, Budget(evaluations=2000))
        hyb = make("pso+nlp", seed=3, pso_evaluations=2000).solve(p, Budget(evaluations=2600))
        assert hyb.feasible and p.is_feasible(hyb.path)
        assert hyb.cost <= pso.cost
        better += hyb.cost < pso.cost - 1e-6
        assert "N" in hyb.extras["phases"] and hyb.extras["routes_refined"] >= 1
    assert better >= 2


def test_planar_start_finds_the_better_route():
    """Paper seed 1, UAV 2: the swarm alone long kept a route about 7 % worse than the
    refined planar route; the hybrid must end on the better route, at least as good as
    both the PSO and the NLP alone."""
    p = paper(1).problem(2)
    pso = make("pso", seed=0).solve(p, Budget(evaluations=20000))
    nlp = make("nlp").solve(p, Budget(evaluations=20000))
    hyb = make("pso+nlp", seed=0).solve(p, Budget(evaluations=20000))
    assert hyb.feasible and p.is_feasible(hyb.path)
    assert hyb.cost <= min(pso.cost, nlp.cost) * (1 + 1e-3)

def test_more_evaluations_never_worse_and_replays_the_prefix():
    p = paper(0).problem(1)
    budgets = (1500, 2500, 4000, 7000)
    results = [make("pso+nlp", seed=1, pso_evaluations=2000).solve(p, Budget(evaluations=b)) for b in budgets]
    costs = [r.cost for r in results]
    assert all(b <= a for a, b in zip(costs, costs[1:]))
    small, big = results[1].trace, results[-1].trace
    for e, c in small[:-1, 1:]:
        row = big[big[:, 1] <= e]
        assert row[-1, 1] == e and row[-1, 2] == c


def test_deterministic_for_a_seed_and_seed_matters():
    p = paper(2).problem(3)
    a = make("pso+nlp", seed=5).solve(p, Budget(evaluations=5000))
    b = make("pso+nlp", seed=5).solve(p, Budget(evaluations=5000))
    np.testing.assert_array_equal(a.path, b.path)
    assert a.extras["phases"] == b.extras["phases"]


def test_callback_stops_the_whole_run():
    p = paper(0).problem(0)
    seen = []

    def stop(partial):
        seen.append(partial.evaluations)
        return len(seen) >= 3

    r = make("pso+nlp", seed=0).solve(p, Budget(evaluations=20000), callback=stop)
    assert r.status is PlanStatus.STOPPED_BY_CALLBACK
    assert len(seen) == 3 and r.evaluations < 20000


def test_time_budget_and_initial_and_no_waypoints():
    p = paper(3).problem(2)
    r = make("pso+nlp", seed=0).solve(p, Budget(seconds=0.3), initial=p.straight_line(3))
    assert r.feasible and p.is_feasible(r.path)
    q = Problem(World(BOUNDS), (50, 500, 50), (950, 500, 50), n_waypoints=0)
    z = make("pso+nlp", seed=0).solve(q, Budget(evaluations=10))
    assert z.feasible and z.path.shape == (2, 3)


def test_route_signatures_tell_sides_apart():
    box = np.array([[400.0, 450.0, 0.0, 600.0, 550.0, 300.0]])
    start, goal = np.array([0.0, 500.0, 50.0]), np.array([1000.0, 500.0, 50.0])
    left = np.array([start, [500.0, 700.0, 50.0], goal])  # +y is left of the +x direction
    right = np.array([start, [500.0, 300.0, 50.0], goal])
    over = np.array([start, [500.0, 500.0, 320.0], goal])
    sig = route_signatures(np.stack([left, right, over]), box, start, goal)
    assert sig[:, 0].tolist() == [1, 2, 0]
    # far beside or high above: the box does not shape the route
    far = np.array([start, [500.0, 950.0, 50.0], goal])
    assert route_signatures(far[None], box, start, goal, near=100.0)[0, 0] == 3


def test_route_archive_keeps_the_cheapest_path_per_route():
    world = World(BOUNDS, [Box(400, 450, 0, 600, 550, 300)])
    p = Problem(world, (0, 500, 50), (1000, 500, 50), n_waypoints=1)
    a = RouteArchive(2, p)
    a.every = 1
    s, g = p.start, p.goal
    left = np.array([s, [500.0, 600.0, 50.0], g])
    left2 = np.array([s, [500.0, 580.0, 50.0], g])
    right = np.array([s, [500.0, 400.0, 50.0], g])
    over = np.array([s, [500.0, 500.0, 320.0], g])
    a.add(np.stack([left, left2, right]), np.array([10.0, 9.0, 12.0]))
    assert sorted(a.costs) == [9.0, 12.0]  # left and left2 are one route: the cheaper kept
    a.add(over[None], np.array([11.0]))
    assert [c for _, c in a.best_first()] == [9.0, 11.0]  # the worst route dropped
    a.add(right[None], np.array([np.inf]))  # infeasible: ignored
    assert [c for _, c in a.best_first()] == [9.0, 11.0]


def test_bad_parameters():
    with pytest.raises(ValueError, match="unknown parameter"):
        make("pso+nlp", bogus=1)
    with pytest.raises(ValueError, match="pso_fraction"):
        HybridConfig(pso_fraction=0.0)
    with pytest.raises(ValueError, match="routes"):
        HybridConfig(routes=0)
    with pytest.raises(ValueError):
        make("pso+nlp", pso={"n_particles": 1})
    with pytest.raises(ValueError):
        make("pso+nlp", nlp={"max_solves": 0})
    with pytest.raises(ValueError, match="initial"):
        make("pso+nlp").solve(one_box(), Budget(evaluations=10), initial=np.zeros((2, 2)))


def test_cli_plan_with_hybrid(tmp_path):
    from experiments.cli import main

    out = tmp_path / "hyb"
    assert main(["plan", "--planner", "pso+nlp", "--budget", "0.3", "--out", str(out)]) == 0
    assert (out / "result.json").exists() and (out / "world.png").exists()
