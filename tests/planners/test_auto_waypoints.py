"""Planner-chosen waypoint counts: ``Problem(n_waypoints=None)`` (planners/waypoints.py, the template)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from experiments.cli import main
from experiments.harness import ProblemSpec, Task, run_task, split_params
from experiments.scenarios import load, to_toml
from planners import MAX_WAYPOINTS, Box, Budget, Problem, World, make
from planners.nlp import planar_route
from planners.waypoints import (
    AUTO_MAX_WAYPOINTS,
    AUTO_MIN_WAYPOINTS,
    choose_waypoints,
    merge_for_turns,
    planar_polyline,
    route_path,
)

WAYPOINT_PLANNERS = ["pso", "de", "nlp", "pso+nlp"]


def _city(uav: int = 0, **kw) -> Problem:
    return load("city").problem(uav, n_waypoints=None, **kw)


def _slalom(n_walls: int = 20) -> Problem:
    """Walls alternately from the south and the north edge: about two corners per wall."""
    walls = [
        Box(100.0 * (i + 1), 0.0 if i % 2 == 0 else 100.0, 0.0, 100.0 * (i + 1) + 10.0,
            300.0 if i % 2 == 0 else 400.0, 200.0)
        for i in range(n_walls)
    ]
    world = World(((0.0, 100.0 * (n_walls + 1)), (0.0, 400.0), (0.0, 150.0)), walls)
    return Problem(world, (20.0, 200.0, 50.0), (100.0 * (n_walls + 1) - 20.0, 200.0, 50.0), n_waypoints=None)


# -- the problem ----------------------------------------------------------------------------------


def test_problem_accepts_none_and_still_refuses_bad_counts():
    p = _city()
    assert p.n_waypoints is None
    assert p.straight_line().shape == (2, 3)
    assert p.to_path(np.zeros((4, 9))).shape == (4, 5, 3)  # the count from the vectors' length
    with pytest.raises(ValueError, match="None"):
        p.dim
    for bad in ("5", 2.5, True, -1, MAX_WAYPOINTS + 1):
        with pytest.raises(ValueError, match="n_waypoints"):
            load("city").problem(0, n_waypoints=bad)


# -- the count ------------------------------------------------------------------------------------


def test_the_count_is_one_waypoint_per_corner_of_the_planar_route():
    p = _city(0)
    poly = planar_polyline(p)
    choice = choose_waypoints(p)
    assert choice.corners == poly.shape[0] - 2 > AUTO_MIN_WAYPOINTS
    assert choice.n_waypoints == choice.corners
    np.testing.assert_array_equal(choice.route, route_path(p, poly, choice.n_waypoints))
    # the NLP's default start is the same route (one route in one place)
    np.testing.assert_array_equal(planar_route(choice.problem(p)), choice.route)
    # few corners: the paper's count
    assert choose_waypoints(_city(3)).n_waypoints == AUTO_MIN_WAYPOINTS


def test_the_count_is_bounded():
    p = _slalom(40)  # about 80 corners, beyond the default maximum
    choice = choose_waypoints(p)
    assert choice.corners > AUTO_MAX_WAYPOINTS
    assert choice.n_waypoints == AUTO_MAX_WAYPOINTS <= MAX_WAYPOINTS
    assert choice.route.shape == (AUTO_MAX_WAYPOINTS + 2, 3)
    assert choose_waypoints(p, maximum=MAX_WAYPOINTS).n_waypoints == choice.corners
    assert choose_waypoints(_city(0), minimum=2, maximum=4).n_waypoints == 4
    for lo, hi in ((0, 5), (6, 5), (1, MAX_WAYPOINTS + 1)):
        with pytest.raises(ValueError, match="minimum <= maximum"):
            choose_waypoints(p, minimum=lo, maximum=hi)
    r = make("pso", seed=0).solve(p, Budget(evaluations=600))
    assert r.path.shape[0] == AUTO_MAX_WAYPOINTS + 2 and r.extras["n_waypoints"] == AUTO_MAX_WAYPOINTS


def test_no_planar_route_gives_the_minimum():
    world = World(((0, 1000), (0, 1000), (0, 600)), [Box(400, 0, 0, 450, 1000, 200)])
    p = Problem(world, (50, 500, 50), (950, 500, 50), n_waypoints=None)
    choice = choose_waypoints(p)
    assert (choice.n_waypoints, choice.corners, choice.route) == (AUTO_MIN_WAYPOINTS, -1, None)
    r = make("pso+nlp", seed=0).solve(p, Budget(evaluations=3000))
    assert r.feasible and r.path.shape == (AUTO_MIN_WAYPOINTS + 2, 3)


# -- the turn radius ------------------------------------------------------------------------------


def _room(poly: np.ndarray, radius: float) -> np.ndarray:
    d = np.diff(poly, axis=0)
    leg = np.hypot(d[:, 0], d[:, 1])
    u = d / leg[:, None]
    a = np.arccos(np.clip((u[:-1] * u[1:]).sum(axis=1), -1, 1))
    t = np.concatenate([[0.0], radius * np.tan(a / 2), [0.0]])
    return leg - t[:-1] - t[1:]


def test_merge_for_turns_leaves_room_for_every_fillet():
    zigzag = np.array([[0, 0], [100, 0], [110, 30], [120, 0], [130, 30], [300, 30], [400, 200]], float)
    assert (_room(zigzag, 20.0) < 0).any()
    merged = merge_for_turns(zigzag, 20.0)
    assert merged.shape[0] < zigzag.shape[0]
    assert (_room(merged, 20.0) >= 0).all()
    np.testing.assert_array_equal(merged[[0, -1]], zigzag[[0, -1]])
    np.testing.assert_array_equal(merge_for_turns(zigzag, 1e-3), zigzag)  # room enough: unchanged


def test_the_count_respects_the_room_of_rounded_corners():
    plain = choose_waypoints(_city(0))
    tight = choose_waypoints(_city(0, turn_radius=150.0))
    assert tight.corners < plain.corners
    assert (_room(merge_for_turns(planar_polyline(_city(0)), 150.0), 150.0) >= 0).all()


@pytest.mark.parametrize("name", ["pso+nlp", "pso"])
def test_auto_count_on_the_flown_model_is_feasible(name):
    p = _city(0, turn_radius=20.0)
    r = make(name, seed=0).solve(p, Budget(evaluations=20000))
    assert r.feasible and r.path.shape[0] > AUTO_MIN_WAYPOINTS + 2
    assert p.flown(r.path).violation == 0.0
    cost, viol = p.evaluate(r.path)
    assert viol[0] == 0.0 and cost[0] == r.cost


# -- the planners ---------------------------------------------------------------------------------


def test_auto_beats_five_waypoints_on_the_city_at_the_same_budget():
    sc = load("city")
    budget = Budget(evaluations=20000)
    fixed = make("pso+nlp", seed=0).solve(sc.problem(0, n_waypoints=5), budget)
    auto = make("pso+nlp", seed=0).solve(sc.problem(0, n_waypoints=None), budget)
    assert fixed.feasible and auto.feasible
    assert auto.cost < fixed.cost
    assert auto.path.shape[0] > 7 and auto.extras["n_waypoints"] == auto.path.shape[0] - 2
    assert auto.evaluations == fixed.evaluations == 20000


@pytest.mark.parametrize("name", WAYPOINT_PLANNERS)
def test_auto_count_is_deterministic_and_recorded(name):
    p = _city(0)
    runs = [make(name, seed=3).solve(p, Budget(evaluations=3000)) for _ in range(2)]
    a, b = runs
    np.testing.assert_array_equal(a.path, b.path)
    assert a.cost == b.cost and a.evaluations == b.evaluations
    np.testing.assert_array_equal(a.trace[:, 1:], b.trace[:, 1:])
    assert np.all(np.diff(a.trace[:, 2]) <= 0)  # the anytime trace stays monotone
    n = choose_waypoints(p).n_waypoints
    assert a.extras["n_waypoints"] == n and a.path.shape == (n + 2, 3)
    assert a.feasible
    if make(name).counts_evaluations_exactly and name != "nlp":
        assert a.evaluations == 3000


def test_waypoint_planners_start_from_the_route():
    """One PSO iteration: its first particle is the route (feasible in the city streets)."""
    p = _city(0)
    route = choose_waypoints(p).route
    assert p.is_feasible(route)
    cfg = make("pso").config
    r = make("pso", seed=0).solve(p, Budget(evaluations=cfg.n_particles))
    assert r.feasible and r.cost <= p.evaluate(route)[0][0]
    given = make("pso", seed=0).solve(p, Budget(evaluations=cfg.n_particles), initial=p.straight_line())
    assert not np.array_equal(given.path, r.path)  # an initial path is used instead


def test_an_initial_path_is_resampled_to_the_chosen_count():
    p = _city(0)
    r = make("nlp").solve(p, Budget(evaluations=20), initial=route_path(p, planar_polyline(p), 3))
    assert r.path.shape == (choose_waypoints(p).n_waypoints + 2, 3)


# -- the commands -----------------------------------------------------------------------------------


def test_plan_with_auto_waypoints_end_to_end(tmp_path, capsys):
    out = tmp_path / "o"
    argv = ["plan", "--scenario", "city", "--planner", "pso+nlp", "--n-waypoints", "auto",
            "--evaluations", "5000", "--budget", "60", "--out", str(out)]
    assert main(argv) == 0
    assert "left to the planner" in capsys.readouterr().out
    record = json.loads((out / "result.json").read_text())
    n = choose_waypoints(_city(0)).n_waypoints
    assert record["n_waypoints"] == n and record["n_waypoints_chosen_by_planner"] is True
    assert len(record["path"]) == n + 2 and record["extras"]["n_waypoints"] == n
    assert record["feasible"] and math.isfinite(record["cost"])


def test_plan_refuses_a_bad_count(tmp_path, capsys):
    assert main(["plan", "--n-waypoints", "many", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "auto" in err[0]
    assert not (tmp_path / "o").exists()


def test_harness_runs_a_planner_with_auto_counts():
    assert split_params({"n_waypoints": "auto", "n_particles": 30}) == ({"n_waypoints": None}, {"n_particles": 30})
    assert split_params({"n_particles": 30}) == ({}, {"n_particles": 30})
    with pytest.raises(ValueError, match="n_waypoints"):
        split_params({"n_waypoints": "many"})
    sc = load("city")
    spec = ProblemSpec("city-u0", "city", None, 0, to_toml(sc))
    overrides = json.dumps({"n_waypoints": "auto"})
    task = Task(spec, "pso", overrides, "evaluations", 2000.0, 0, 0, 0, 7, overrides)
    row = run_task(task)
    assert row["status"] != "error", row["message"]
    assert len(json.loads(row["path"])) == choose_waypoints(_city(0)).n_waypoints + 2


def test_an_infeasible_route_does_not_seed_the_search():
    """A slalom of 40 walls: its route has about 80 corners, more than the default maximum,
    so the route with that many waypoints is resampled and cuts corners; seeding with it
    would hold the swarm there: it is checked (one counted evaluation) and dropped."""
    p = _slalom(40)
    choice = choose_waypoints(p)
    assert choice.corners > choice.n_waypoints and not p.is_feasible(choice.route)
    r = make("pso+nlp", seed=0).solve(p, Budget(evaluations=2000))
    assert r.extras["route_feasible"] is False and r.evaluations == 2000
    city = make("pso", seed=0).solve(_city(0), Budget(evaluations=500))
    assert city.extras["route_feasible"] is True


# -- many boxes: the local visibility graph and its grid -----------------------------------------


def _forest(n: int, seed: int) -> Problem:
    rng = np.random.default_rng(seed)
    xy = rng.uniform(60, 940, size=(n, 2))
    side = rng.uniform(8, 25, size=n)
    boxes = [Box(x, y, 0.0, x + s_, y + s_, 150.0) for (x, y), s_ in zip(xy, side)]
    return Problem(World(((0, 1000), (0, 1000), (0, 200)), boxes), (10, 20, 40), (990, 980, 60), n_waypoints=None)


@pytest.mark.parametrize("seed", range(4))
def test_many_boxes_give_a_route_clear_of_every_footprint(seed):
    from planners.waypoints import _route_rects, _segments_clear_2d

    p = _forest(300, seed)
    poly = planar_polyline(p)
    assert poly is not None and np.array_equal(poly[0], p.start[:2]) and np.array_equal(poly[-1], p.goal[:2])
    rects = _route_rects(p, 1.0)
    assert rects.shape[0] > 40  # the local graph, not the full one
    assert _segments_clear_2d(poly[:-1], poly[1:], rects).all()
    choice = choose_waypoints(p)
    assert choice.n_waypoints >= choice.corners or choice.n_waypoints == AUTO_MAX_WAYPOINTS
    if choice.corners >= AUTO_MIN_WAYPOINTS:  # its corners, none resampled: feasible as a path
        assert p.is_feasible(choice.route)


def test_rect_grid_agrees_with_the_dense_test():
    from planners.route_grid import RectGrid
    from planners.waypoints import _segments_clear_2d

    rng = np.random.default_rng(7)
    lo = rng.uniform(0, 500, size=(200, 2))
    rects = np.concatenate([lo, lo + rng.uniform(1, 40, size=(200, 2))], axis=1)
    rects[:5] = np.round(rects[:5])  # integer edges, hit exactly by axis-parallel segments below
    a = rng.uniform(-50, 550, size=(3000, 2))
    b = a + rng.normal(0, 80, size=(3000, 2))
    b[:200, 1] = a[:200, 1] = np.round(a[:200, 1])  # horizontal segments along edges
    grid = RectGrid(rects)
    np.testing.assert_array_equal(grid.clear(a, b), _segments_clear_2d(a, b, rects))
    inside = np.any((a[:, None, 0] > rects[None, :, 0]) & (a[:, None, 0] < rects[None, :, 2])
                    & (a[:, None, 1] > rects[None, :, 1]) & (a[:, None, 1] < rects[None, :, 3]), axis=1)
    np.testing.assert_array_equal(grid.inside(a), inside)


def test_a_route_through_many_boxes_gives_up_at_the_deadline_and_is_not_kept():
    from planners.waypoints import route_deadline

    p = _forest(300, 11)
    with route_deadline(0.0):
        assert planar_polyline(p) is None  # given up: not "no route"
    poly = planar_polyline(p)  # found afterwards: the give-up was not kept
    assert poly is not None
    again = planar_polyline(p)
    np.testing.assert_array_equal(again, poly)  # kept for the process, a copy each time
    again[1] += 1.0
    np.testing.assert_array_equal(planar_polyline(p), poly)
    # under an evaluation budget no deadline: the same route, so runs stay reproducible
    a = make("pso", seed=3).solve(p, Budget(evaluations=300))
    b = make("pso", seed=3).solve(p, Budget(evaluations=300))
    assert a.extras["route_corners"] == b.extras["route_corners"] == poly.shape[0] - 2
    np.testing.assert_array_equal(a.path, b.path)


def test_with_a_turn_radius_the_route_keeps_room_for_its_fillets():
    """In a maze (corridors, right-angle turns around wall ends), the route at 1 m from the
    walls is cut by its fillets; kept R (sqrt 2 - 1) farther out it is flyable as it is."""
    from planners.waypoints import ROUTE_CLEARANCE

    sc = load("maze-i0")
    p = sc.problem(0, n_waypoints=None, turn_radius=17.6, start_heading=math.pi / 4)
    choice = choose_waypoints(p)
    assert p.is_feasible(choice.route)
    tight = merge_for_turns(planar_polyline(p, ROUTE_CLEARANCE), 17.6)
    assert not p.is_feasible(route_path(p, tight, tight.shape[0] - 2))
