"""The deviation margin in use: plan with clearance = margin, fly with follow, check the real obstacles.

The paper (Section IV, last paragraph): fix the gains, compute the worst deviation, and
use it in the planner so that the flown (deviated) path does not meet obstacles.
"""

from __future__ import annotations

import numpy as np
import pytest

from experiments.scenarios import paper
from guidance import Gains, UAVParams, deviation_margin, follow, path_deviation
from guidance.law import segment_errors
from planners import Box, Budget, Problem, World, make
from planners.collision import segments_hit_boxes


@pytest.fixture(scope="module")
def margin() -> float:
    return deviation_margin(Gains(), UAVParams())


def _fly(path: np.ndarray):
    e = segment_errors(np.r_[path[0], 0.0, 0.0], path[0], path[1])
    p = UAVParams()
    pitch = float(np.clip(e.theta_s, -p.max_descent, p.max_climb))
    return follow(path, speed=12.0, gains=Gains(), dt=0.05, heading=float(e.psi_s), pitch=pitch)


def _check_clear(traj, problem_real: Problem) -> None:
    pos = traj.positions
    hits = segments_hit_boxes(pos[:-1], pos[1:], problem_real.world.box_array)
    assert not hits.any(), f"flown segment {np.argwhere(hits)[0].tolist()} meets an obstacle"
    _, viol = problem_real.evaluate(pos[None])
    assert viol[0] == 0.0


@pytest.mark.parametrize("uav", [0, 1, 2, 3, 4])
def test_paper_scenario_paths_flown_clear_of_the_real_obstacles(margin, uav):
    sc = paper(0)
    inflated = sc.problem(uav, clearance=margin)
    res = make("pso", seed=uav).solve(inflated, Budget(evaluations=4000))
    assert res.feasible
    traj = _fly(res.path)
    assert traj.reached
    _check_clear(traj, sc.problem(uav))
    assert path_deviation(res.path, traj) <= margin


def test_detour_around_a_wall_needs_the_margin(margin):
    """A wall forces sharp corners close to an obstacle edge: planned with the margin the
    flown path stays clear; the margin is at least the flown deviation."""
    world = World(((0, 600), (0, 600), (0, 300)), [Box(250, 0, 0, 350, 420, 300)])
    start, goal = [60, 120, 100], [540, 120, 100]
    inflated = Problem(world, start, goal, n_waypoints=4, clearance=margin)
    real = Problem(world, start, goal, n_waypoints=4)
    res = make("pso", seed=1).solve(inflated, Budget(evaluations=20000))
    assert res.feasible
    traj = _fly(res.path)
    assert traj.reached
    _check_clear(traj, real)
    assert path_deviation(res.path, traj) <= margin
    # the flown path really comes close to the wall: the margin is doing work
    pos = traj.positions
    b = world.obstacles[0]
    gap = np.maximum.reduce([b.xmin - pos[:, 0], pos[:, 0] - b.xmax, b.ymin - pos[:, 1], pos[:, 1] - b.ymax, np.zeros(len(pos))])
    assert gap.min() < 3 * margin


def test_without_the_margin_flown_paths_cut_into_the_wall():
    """The contrast: planned with no clearance, the optimal path grazes the wall's end
    corners (the deterministic NLP finds it) and the UAV, cutting the corners, flies
    into the wall."""
    world = World(((0, 600), (0, 600), (0, 300)), [Box(250, 0, 0, 350, 420, 300)])
    real = Problem(world, [60, 120, 100], [540, 120, 100], n_waypoints=4)
    res = make("nlp").solve(real, Budget(seconds=5.0))
    assert res.feasible  # the planned polyline itself is clear ...
    pos = _fly(res.path).positions
    assert segments_hit_boxes(pos[:-1], pos[1:], world.box_array).any()  # ... the flown trajectory is not
