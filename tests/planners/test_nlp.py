"""The CasADi NLP refinement (planners.nlp, ``make("nlp")``)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from experiments.scenarios import paper
from planners import Box, Budget, PlanStatus, Problem, World, make
from planners.collision import segments_hit_boxes
from planners.nlp import NLPConfig, NLPPlanner, lifted_line, planar_route, separating_planes

BOUNDS = ((0, 1000), (0, 1000), (0, 600))


def one_box() -> Problem:
    world = World(BOUNDS, [Box.from_footprint(500, 500, 100, 100, 300)])
    return Problem(world, (50, 500, 50), (950, 500, 50))


# -- geometry ------------------------------------------------------------------------------------


def test_separating_planes_are_exact_on_random_segments():
    """sep > 0 exactly when the segment misses the box, and then both end points are
    outside the plane and the whole box inside it."""
    rng = np.random.default_rng(3)
    boxes = []
    for _ in range(12):
        lo = rng.uniform(0, 80, 3)
        boxes.append(np.concatenate([lo, lo + rng.uniform(1, 40, 3)]))
    boxes = np.array(boxes)
    corners = np.array([[i, j, k] for i in (0, 3) for j in (1, 4) for k in (2, 5)])
    n_sep = 0
    for _ in range(300):
        path = rng.uniform(-20, 140, size=(2, 3))
        normals, offsets, sep = separating_planes(path, boxes, fixed_first=False, fixed_last=False)
        hit = segments_hit_boxes(path[:1], path[1:], boxes)[0]
        for m in range(boxes.shape[0]):
            n, c, s = normals[0, m], offsets[0, m], sep[0, m]
            assert abs(np.linalg.norm(n) - 1.0) < 1e-9
            # the whole box is on the inner side
            pts = boxes[m][corners]
            assert np.all(pts @ n <= c + 1e-9)
            if s > 1e-9:
                n_sep += 1
                assert not hit[m]
                assert path[0] @ n >= c + s - 1e-9 and path[1] @ n >= c + s - 1e-9
            if not hit[m]:
                # the separating-axis candidates always find a separating plane
                assert s > -1e-9
    assert n_sep > 100


def test_closest_point_plane_is_the_distance():
    """For a segment passing a box corner diagonally, the chosen separation is the distance."""
    box = np.array([[0.0, 0.0, 0.0, 10.0, 10.0, 10.0]])
    path = np.array([[20.0, 10.0 + 5.0, 20.0], [10.0 + 5.0, 20.0, 20.0]])
    _, _, sep = separating_planes(path, box, fixed_first=False, fixed_last=False)
    # closest point of the segment to the corner (10, 10, 10)
    t = np.linspace(0, 1, 20001)[:, None]
    s = path[0] + t * (path[1] - path[0])
    d = np.min(np.linalg.norm(s - np.array([10.0, 10.0, 10.0]), axis=1))
    assert sep[0, 0] == pytest.approx(d, abs=1e-6)


def test_lifted_line_clears_the_crossed_box():
    p = one_box()
    path = lifted_line(p)
    assert path.shape == (p.n_waypoints + 2, 3)
    assert np.all(path[1:-1, 2] > 300)
    assert p.is_feasible(path)
    empty = Problem(World(BOUNDS), (50, 500, 50), (950, 500, 50))
    np.testing.assert_allclose(lifted_line(empty), empty.straight_line())


# -- the planner ----------------------------------------------------------------------------------


def test_refines_default_start_and_checks_exactly():
    p = one_box()
    r = make("nlp").solve(p, Budget(evaluations=50))
    assert r.feasible and p.is_feasible(r.path)
    assert r.status is PlanStatus.CONVERGED
    assert r.path.shape == (p.n_waypoints + 2, 3)
    assert r.cost == pytest.approx(float(p.evaluate(r.path[None])[0][0]))
    # around the side of the box (from the planar route): the exact shortest detour
    # passes the two corners at y = 550 (or 450): 2 * sqrt(400^2 + 50^2) + 100
    assert r.extras["start_from"] == "planar route"
    assert r.cost == pytest.approx(2 * np.hypot(400.0, 50.0) + 100.0, rel=1e-4)
    assert r.evaluations <= 50
    assert r.extras["nlp_solves"] >= 1 and r.extras["nlp_f_evals"] >= 1
    # the trace is monotone and ends at the result
    assert np.all(np.diff(r.trace[:, 2]) <= 0)
    assert r.trace[-1, 2] == r.cost


def test_lifted_start_goes_over_the_box():
    p = one_box()
    r = make("nlp").solve(p, Budget(evaluations=50), initial=lifted_line(p))
    assert r.feasible and r.cost < r.extras["initial_cost"]
    # over the box: at least the climb above 300 m and back down
    assert r.cost > 900 + 2.0 * 250 - 0.5 * 250


def test_planar_route_goes_around():
    p = one_box()
    route = planar_route(p)
    assert route.shape == (p.n_waypoints + 2, 3)
    assert p.is_feasible(route)
    assert np.all(np.abs(route[:, 1] - 500) <= 51 + 1e-9) and np.any(np.abs(route[:, 1] - 500) > 50)
    assert planar_route(Problem(p.world, p.start, p.goal, n_waypoints=0)) is None


def test_empty_world_gives_the_straight_line():
    p = Problem(World(BOUNDS), (50, 500, 50), (950, 400, 80))
    r = make("nlp").solve(p, Budget(evaluations=20))
    assert r.feasible
    straight = float(np.linalg.norm(p.goal - p.start)) + 2.0 * 30
    assert r.cost == pytest.approx(straight, rel=1e-6)


def test_infeasible_initial_is_repaired():
    """The straight line through the box: the planes push it out (a feasibility phase)."""
    p = one_box()
    line = p.straight_line()
    assert not p.is_feasible(line)
    r = make("nlp").solve(p, Budget(evaluations=60), initial=line)
    assert r.feasible and p.is_feasible(r.path)


def test_impossible_problem_returns_least_infeasible():
    wall = Box(400, 0, 0, 600, 1000, 600)  # fills the world from floor to ceiling
    p = Problem(World(BOUNDS, [wall]), (50, 500, 50), (950, 500, 50))
    r = make("nlp").solve(p, Budget(evaluations=30))
    assert not r.feasible and r.cost == math.inf
    assert r.status in (PlanStatus.NO_FEASIBLE_FOUND, PlanStatus.SOLVER_FAILED)
    assert r.violation > 0 and np.all(np.isfinite(r.path))


def test_solver_failure_falls_back_to_initial():
    p = one_box()
    init = lifted_line(p)
    r = NLPPlanner(ipopt_options=(("max_iter", 0),)).solve(p, Budget(evaluations=50), initial=init)
    assert r.status is PlanStatus.SOLVER_FAILED
    assert r.feasible
    np.testing.assert_array_equal(r.path, init)
    assert "IPOPT failed" in r.message


@pytest.mark.parametrize("evals", [1, 2, 3, 5])
def test_evaluation_budget_is_respected_and_more_is_never_worse(evals):
    p = paper(1).problem(0)
    r = make("nlp").solve(p, Budget(evaluations=evals))
    more = make("nlp").solve(p, Budget(evaluations=evals + 3))
    assert r.evaluations <= evals
    assert more.cost <= r.cost
    if evals == 1:  # only the first default start was evaluated
        np.testing.assert_allclose(r.path, planar_route(p))


def test_callback_stops_and_determinism():
    p = paper(0).problem(1)
    calls = []

    def stop(partial):
        calls.append(partial.evaluations)
        return True

    r = make("nlp").solve(p, Budget(evaluations=100), callback=stop)
    assert r.status is PlanStatus.STOPPED_BY_CALLBACK and len(calls) == 1
    a = make("nlp").solve(p, Budget(evaluations=100))
    b = make("nlp").solve(p, Budget(evaluations=100))
    np.testing.assert_array_equal(a.path, b.path)
    assert not make("nlp").stochastic


def test_refinement_of_pso_paths_on_paper_problems():
    """Never infeasible, never worse than the PSO path, cheaper in most cases."""
    nlp = make("nlp")
    improved = 0
    total = 0
    for seed in (0, 1):
        for uav in range(5):
            p = paper(seed).problem(uav)
            pso = make("pso", seed=0).solve(p, Budget(evaluations=2000))
            assert pso.feasible
            r = nlp.solve(p, Budget(evaluations=40), initial=pso.path)
            assert r.feasible and p.is_feasible(r.path)
            assert r.cost <= pso.cost
            improved += r.cost < pso.cost - 1e-6
            total += 1
    assert improved >= 0.7 * total


def test_time_budget_and_resampled_initial():
    p = paper(2).problem(2)
    init = p.straight_line(9)  # another number of points: resampled
    r = make("nlp").solve(p, Budget(seconds=0.5), initial=init)
    assert r.path.shape == (p.n_waypoints + 2, 3)
    assert r.feasible == p.is_feasible(r.path)


def test_bad_input():
    p = one_box()
    with pytest.raises(ValueError, match="initial"):
        make("nlp").solve(p, Budget(evaluations=5), initial=np.zeros((3, 2)))
    with pytest.raises(ValueError, match="initial"):
        make("nlp").solve(p, Budget(evaluations=5), initial=np.full((4, 3), np.nan))
    with pytest.raises(ValueError, match="unknown parameter"):
        make("nlp", bogus=1)
    with pytest.raises(ValueError, match="trust_radius"):
        NLPConfig(trust_radius=-1.0)
    with pytest.raises(ValueError, match="max_solves"):
        NLPConfig(max_solves=0)
    with pytest.raises(ValueError, match="ipopt_options"):
        NLPConfig(ipopt_options=(1, 2, 3))


def test_cli_plan_with_nlp(tmp_path):
    from experiments.cli import main

    out = tmp_path / "nlp"
    assert main(["plan", "--planner", "nlp", "--budget", "2", "--evaluations", "60", "--out", str(out)]) == 0
    assert (out / "path.csv").exists() and (out / "result.json").exists()


@pytest.mark.slow
def test_refinement_study_on_the_20_paper_problems():
    """The study of the README/report: refine the PSO path (4000 evaluations, seed 0)
    of each of the 20 paper problems; print how often and by how much it improves."""
    import time

    nlp = make("nlp")
    gains, times = [], []
    for seed in range(4):
        for uav in range(5):
            p = paper(seed).problem(uav)
            pso = make("pso", seed=0).solve(p, Budget(evaluations=4000))
            nlp.prepare(p)
            t0 = time.perf_counter()
            r = nlp.solve(p, Budget(seconds=5.0), initial=pso.path)
            times.append(time.perf_counter() - t0)
            assert r.feasible and p.is_feasible(r.path) and r.cost <= pso.cost
            gains.append((pso.cost - r.cost) / pso.cost)
    gains = np.array(gains)
    print(
        f"\nNLP refinement of PSO(4000 evals) paths, 20 paper problems: improved {int((gains > 1e-9).sum())}/20, "
        f"median {100 * np.median(gains):.3f} %, max {100 * gains.max():.3f} %, "
        f"median time {1e3 * np.median(times):.1f} ms, max {1e3 * max(times):.1f} ms"
    )
    assert (gains > 1e-9).sum() >= 16


def test_clearance_and_descent_heavy_gains():
    """Inflated boxes (clearance 20 m: the planar route needs repair there) and
    k_c < k_d (the smoothed |dz| form instead of the slack form)."""
    p = paper(2).problem(1, clearance=20.0)
    r = make("nlp").solve(p, Budget(evaluations=80))
    assert r.feasible and p.is_feasible(r.path)
    from planners import CostModel

    q = Problem(one_box().world, (50, 500, 50), (950, 500, 50), cost=CostModel(0.3, 0.9))
    s = make("nlp").solve(q, Budget(evaluations=50))
    assert s.feasible and q.is_feasible(s.path)
    assert s.cost == pytest.approx(float(q.evaluate(s.path[None])[0][0]))
