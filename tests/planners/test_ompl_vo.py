"""The OMPL adapters on a problem with a turn radius: ``ompl-vo:*`` (Vana-Owen) and ``ompl:*`` (polylines)."""

from __future__ import annotations

import importlib.util
import math

import numpy as np
import pytest

from planners import Box, Budget, PlanStatus, Problem, World, available, make
from planners.ompl_adapter import polyline_problem

VO_NAMES = ["ompl-vo:RRTstar", "ompl-vo:BITstar"]
BOUNDS = ((0, 1000), (0, 1000), (0, 400))
R = 20.0
MAX_PITCH = math.radians(40.0)
#: Vana-Owen planning is slow (an optimised 3D Dubins path per distance): 40 evaluations
#: (240 motion checks) solve the easy problem in a few seconds; 400 took 30 s.
VO_EVALUATIONS = 40
VO_BUDGET = Budget(evaluations=VO_EVALUATIONS, seconds=30.0)


def easy_problem(**kw) -> Problem:
    """One tower between start and goal; the UAV starts heading away from the goal (a U-turn)."""
    world = World(BOUNDS, [Box.from_footprint(500, 480, 80, 80, 300)])
    kw = {"clearance": 3.0, "turn_radius": R, "start_heading": math.pi, **kw}
    return Problem(world, (200, 500, 60), (800, 520, 90), **kw)


def circumradii(xy: np.ndarray) -> np.ndarray:
    """Radius of the circle through each three consecutive horizontal points (inf when collinear)."""
    a, b, c = xy[:-2], xy[1:-1], xy[2:]
    ab = np.linalg.norm(b - a, axis=1)
    bc = np.linalg.norm(c - b, axis=1)
    ca = np.linalg.norm(a - c, axis=1)
    cross = np.abs((b - a)[:, 0] * (c - a)[:, 1] - (b - a)[:, 1] * (c - a)[:, 0])
    with np.errstate(divide="ignore", invalid="ignore"):
        r = ab * bc * ca / (2.0 * cross)
    return np.where(cross > 1e-9, r, np.inf)


def test_registered_only_with_the_extra():
    present = importlib.util.find_spec("ompl") is not None
    assert all((n in available()) == present for n in VO_NAMES)


def test_polyline_problem_drops_only_the_flown_model():
    p = easy_problem()
    q = polyline_problem(p)
    assert q.turn_radius is None and q.start_heading is None
    assert q.clearance == p.clearance and q.world is p.world and q.cost == p.cost
    assert np.array_equal(q.start, p.start) and np.array_equal(q.goal, p.goal)
    plain = Problem(p.world, p.start, p.goal)
    assert polyline_problem(plain) is plain


@pytest.mark.ompl
@pytest.mark.parametrize("name", VO_NAMES)
def test_vana_owen_path_is_feasible_and_flyable(name):
    problem = easy_problem()
    result = make(name, seed=3).solve(problem, VO_BUDGET)
    assert result.feasible, result.message
    assert result.planner == name
    path = result.path
    assert path.shape[0] >= 2 and path.shape[1] == 3
    assert np.array_equal(path[0], problem.start) and np.array_equal(path[-1], problem.goal)
    # cost and feasibility come from the polyline problem of the same world (clearance 3 m)
    flat = polyline_problem(problem)
    costs, viol = flat.evaluate(path[None])
    assert viol[0] == 0.0 and result.cost == pytest.approx(float(costs[0]), rel=1e-12)
    # the curve: horizontal turn radius >= R, pitch within 40 deg
    assert circumradii(path[:, :2]).min() >= R * (1.0 - 1e-3)
    seg = np.diff(path, axis=0)
    horizontal = np.hypot(seg[:, 0], seg[:, 1])
    assert np.all(np.abs(seg[:, 2]) <= math.tan(MAX_PITCH) * horizontal + 1e-6)
    # it starts along the start heading (pi: toward -x), away from the goal
    assert seg[0, 0] < 0 and abs(seg[0, 1]) < 0.1 * horizontal[0]
    # the budget: motion checks within the evaluation budget's segment checks
    segs = problem.n_waypoints + 1
    assert result.extras["segment_checks"] <= VO_EVALUATIONS * segs
    assert result.evaluations == math.ceil(result.extras["segment_checks"] / segs) <= VO_EVALUATIONS
    assert result.extras["turn_radius"] == R and result.extras["max_pitch_deg"] == pytest.approx(40.0)
    assert result.extras["margin_m"] == pytest.approx(0.6)


@pytest.mark.ompl
def test_vana_owen_tight_evaluation_budget_is_kept():
    problem = easy_problem()
    result = make("ompl-vo:RRTstar", seed=1).solve(problem, Budget(evaluations=2, seconds=30.0))
    assert result.extras["segment_checks"] <= 2 * (problem.n_waypoints + 1)
    assert result.evaluations <= 2


@pytest.mark.ompl
def test_vana_owen_same_seed_same_path():
    problem = easy_problem()
    a = make("ompl-vo:BITstar", seed=5).solve(problem, VO_BUDGET)
    b = make("ompl-vo:BITstar", seed=5).solve(problem, VO_BUDGET)
    assert np.array_equal(a.path, b.path) and a.cost == b.cost


@pytest.mark.ompl
def test_vana_owen_pitch_follows_max_slope():
    """A steeper climb limit gives a steeper pitch limit in OMPL's space."""
    from planners.ompl_adapter import VanaOwenPlanner

    assert VanaOwenPlanner.max_pitch(easy_problem()) == pytest.approx(MAX_PITCH)
    assert VanaOwenPlanner.max_pitch(easy_problem(max_slope=0.2)) == pytest.approx(math.atan(0.2))


@pytest.mark.ompl
def test_vana_owen_refuses_a_problem_without_turn_radius():
    problem = Problem(easy_problem().world, (200, 500, 60), (800, 520, 90))
    with pytest.raises(ValueError, match="turn_radius"):
        make("ompl-vo:RRTstar", seed=0).solve(problem, Budget(evaluations=10))


@pytest.mark.ompl
@pytest.mark.parametrize("kwargs", [{"simplify": True}, {"resolution_m": 0.0}, {"chord_tol_m": -1.0}, {"goal_yaws": 0}])
def test_vana_owen_bad_parameters(kwargs):
    with pytest.raises(ValueError):
        make("ompl-vo:BITstar", **kwargs)


@pytest.mark.ompl
@pytest.mark.parametrize("name", ["ompl:RRTstar", "ompl:BITstar"])
def test_polyline_adapters_are_judged_by_the_flyable_model(name):
    problem = easy_problem()
    result = make(name, seed=2).solve(problem, Budget(evaluations=300, seconds=30.0))
    assert result.extras["ompl_status"] == "Exact solution"
    # OMPL's polyline avoids the boxes as straight segments ...
    assert polyline_problem(problem).is_feasible(result.path)
    # ... and what is reported is the flyable model's verdict on it
    costs, viol = problem.evaluate(result.path[None])
    assert result.feasible == bool(viol[0] == 0.0)
    if result.feasible:
        assert result.cost == pytest.approx(float(costs[0]), rel=1e-12)
        assert result.cost != pytest.approx(float(polyline_problem(problem).evaluate(result.path[None])[0][0]))
    else:
        assert result.status is PlanStatus.NO_FEASIBLE_FOUND and math.isinf(result.cost)


@pytest.mark.ompl
@pytest.mark.parametrize("name", VO_NAMES)
def test_vana_owen_contract(name):
    """The planner contract of tests/planners/test_contract.py, on a turn-radius problem judged by its polyline problem."""
    problem = easy_problem()
    flat = polyline_problem(problem)
    seen = []
    result = make(name, seed=0).solve(problem, VO_BUDGET, callback=seen.append)
    t, e, c = result.trace[:, 0], result.trace[:, 1], result.trace[:, 2]
    assert np.all(np.diff(t) >= 0) and np.all(np.diff(e) >= 0) and np.all(np.diff(c) <= 0)
    assert e[-1] == result.evaluations and len(seen) == result.iterations >= 1
    assert result.feasible == flat.is_feasible(result.path)
    if result.feasible:
        assert c[-1] == result.cost
    zero = make(name, seed=0).solve(problem, Budget(evaluations=0))
    assert not zero.feasible and math.isinf(zero.cost) and zero.evaluations == 0
    stopped = make(name, seed=0).solve(problem, VO_BUDGET, callback=lambda r: True)
    assert stopped.status is PlanStatus.STOPPED_BY_CALLBACK and stopped.iterations == 1


@pytest.mark.ompl
def test_the_informed_planners_objective_has_the_curve_length_as_its_motion_heuristic():
    """OMPL's default motion-cost heuristic is zero, which leaves BIT*'s search uninformed
    (before this test it solved 22 % of the curvature study's problems at 2 s, 68 % after)."""
    from planners.ompl_adapter import VanaOwenPlanner, _Checks

    planner = make("ompl-vo:BITstar", seed=0)
    assert isinstance(planner, VanaOwenPlanner)
    ob, _, keep = planner._setup(easy_problem(), _Checks(math.inf))
    objective, si = keep["objective"], keep["si"]
    a, b = keep["states"][0], keep["states"][1]  # the start and a goal state
    length = si.distance(a, b)
    assert length > 0
    assert objective.motionCostHeuristic(a, b).value() == pytest.approx(length)
    assert objective.motionCost(a, b).value() == pytest.approx(length)


@pytest.mark.ompl
def test_vana_owen_bitstar_ends_an_evaluation_budget_alone():
    """BIT* finds the direct curve at once and then has nothing to do (no motion to check):
    an evaluation budget without seconds ends (it never did before the idle rule)."""
    from planners.ompl_adapter import IDLE_SLICES

    # the seconds only guard against a regression
    result = make("ompl-vo:BITstar", seed=5).solve(easy_problem(), Budget(evaluations=VO_EVALUATIONS, seconds=60.0))
    assert result.feasible and result.extras["slices"] <= 5 + IDLE_SLICES
