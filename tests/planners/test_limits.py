"""Flight limits (maximum turn at a waypoint, maximum slope) in the shared model."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planners import Problem, World
from planners.limits import limit_violations


def _reference(path, max_turn, max_slope):
    v = 0.0
    for a, b in zip(path[:-1], path[1:]):
        d = np.subtract(b, a)
        h = math.hypot(d[0], d[1])
        if max_slope is not None and abs(d[2]) > max_slope * h:
            v += abs(d[2]) - max_slope * h
    for i in range(1, len(path) - 1):
        u, w = np.subtract(path[i], path[i - 1]), np.subtract(path[i + 1], path[i])
        lu, lw = float(np.linalg.norm(u)), float(np.linalg.norm(w))
        if max_turn is None or lu == 0 or lw == 0:
            continue
        ang = math.acos(max(-1.0, min(1.0, float(np.dot(u, w)) / (lu * lw))))
        if ang - max_turn > 1e-12:
            v += (ang - max_turn) * min(lu, lw) + 1e-3
    return v


@settings(max_examples=100, deadline=None)
@given(st.integers(0, 2**31 - 1), st.integers(2, 8))
def test_matches_reference(seed, k):
    rng = np.random.default_rng(seed)
    paths = rng.uniform(0, 100, size=(5, k, 3))
    got = limit_violations(paths, max_turn=math.radians(70), max_slope=0.8)
    for i in range(5):
        assert got[i] == pytest.approx(_reference(paths[i], math.radians(70), 0.8), abs=1e-9)


def test_problem_uses_limits():
    w = World(((0, 100), (0, 100), (0, 100)))
    sharp = np.array([[0, 0, 10], [50, 0, 10], [0, 10, 10]], float)  # ~169 deg turn
    steep = np.array([[0, 0, 10], [10, 0, 60], [20, 0, 10]], float)
    free = Problem(w, sharp[0], sharp[-1], n_waypoints=1)
    assert free.is_feasible(sharp) and free.is_feasible(steep)
    lim = Problem(w, sharp[0], sharp[-1], n_waypoints=1, max_turn=math.radians(90), max_slope=math.tan(math.radians(40)))
    c, v = lim.evaluate(np.stack([sharp, steep]))
    assert np.isinf(c).all() and (v > 0).all()
    ok = np.array([[0, 0, 10], [50, 20, 15], [100, 10, 10]], float)
    lim2 = Problem(w, ok[0], ok[-1], n_waypoints=1, max_turn=math.radians(90), max_slope=1.0)
    assert lim2.is_feasible(ok)  # a 32 deg turn and gentle slopes


@pytest.mark.parametrize("kw", [{"max_turn": 0.0}, {"max_turn": 4.0}, {"max_slope": -1.0}, {"max_turn": math.nan}])
def test_invalid_limits(kw):
    w = World(((0, 100), (0, 100), (0, 100)))
    with pytest.raises(ValueError, match="Problem.max_"):
        Problem(w, (1, 1, 1), (2, 2, 2), **kw)


def test_pso_respects_limits():
    from planners import Box, Budget, make

    w = World(((0, 600), (0, 600), (0, 300)), [Box(250, 0, 0, 350, 420, 300)])
    p = Problem(w, (60, 120, 100), (540, 120, 100), n_waypoints=4, max_turn=math.radians(75), max_slope=0.5)
    r = make("pso", seed=0).solve(p, Budget(evaluations=20000))
    assert r.feasible and limit_violations(r.path[None], max_turn=math.radians(75), max_slope=0.5)[0] == 0.0
