"""Eq. 1 on hand-computed cases, the batch evaluation against the slow reference, validation."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planners import Box, CostModel, Problem, World, breakdown, path_cost
from planners.collision import CONTACT_VIOLATION
from planners.reference import evaluate_reference


class TestEq1:
    def test_flat(self):
        assert path_cost(np.array([[0, 0, 0], [3, 4, 0]])) == 5.0

    def test_climb_costs_kc(self):
        # 10 m straight up: length 10 + k_c * 10
        assert path_cost(np.array([[0, 0, 0], [0, 0, 10]])) == pytest.approx(30.0)

    def test_descent_lowers_cost(self):
        # Eq. 1, not Algorithm 2's "+ k_d V_d": 10 - 0.5 * 10
        assert path_cost(np.array([[0, 0, 10], [0, 0, 0]])) == pytest.approx(5.0)

    def test_mixed_path_and_breakdown(self):
        p = np.array([[0, 0, 0], [30, 40, 0], [30, 40, 20], [30, 40, 5]])
        cm = CostModel(k_c=2.0, k_d=0.5)
        expected = 50 + (20 + 2 * 20) + (15 - 0.5 * 15)
        assert path_cost(p, cm) == pytest.approx(expected)
        b = breakdown(p, cm)
        assert b["length"] == pytest.approx(85.0)
        assert b["climb"] == pytest.approx(20.0) and b["descent"] == pytest.approx(15.0)
        assert b["cost"] == pytest.approx(expected)

    def test_custom_gains(self):
        p = np.array([[0, 0, 0], [0, 0, 10], [0, 0, 4]])
        assert path_cost(p, CostModel(k_c=1.0, k_d=0.0)) == pytest.approx(10 + 10 + 6)

    @pytest.mark.parametrize("kw", [{"k_c": -1}, {"k_d": 1.5}, {"k_d": -0.1}, {"k_c": math.nan}, {"k_c": "2"}])
    def test_bad_gains(self, kw):
        with pytest.raises(ValueError, match="CostModel"):
            CostModel(**kw)


def _paper_like(rng, n_boxes=20):
    boxes = []
    for _ in range(n_boxes):
        x, y = rng.uniform(100, 900, size=2)
        w, l = rng.uniform(50, 150, size=2)
        boxes.append(Box.from_footprint(x, y, w, l, rng.uniform(80, 500)))
    return World(((0, 1000), (0, 1000), (0, 600)), boxes)


@pytest.mark.parametrize("clearance", [0.0, 7.5])
def test_batch_matches_reference(rng, clearance):
    world = _paper_like(rng)
    prob = Problem(world, (10, 10, 50), (990, 990, 50), n_waypoints=5, clearance=clearance)
    uniform = rng.uniform(world.lower - 50, world.upper + 50, size=(300, 7, 3))
    near = prob.straight_line()[None] + rng.normal(0, 80, size=(300, 7, 3))
    for paths in (uniform, near):
        costs, viol, raw = prob.evaluate_full(paths)
        rc, rv, rr = evaluate_reference(paths.tolist(), prob.inflated_boxes.tolist(), world.lower, world.upper, 2.0, 0.5)
        np.testing.assert_allclose(viol, rv, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(raw, rr, rtol=1e-12)
        assert np.array_equal(np.isinf(costs), np.isinf(rc))
        np.testing.assert_allclose(costs[np.isfinite(costs)], np.array(rc)[np.isfinite(rc)], rtol=1e-12)
        assert np.array_equal(np.isfinite(costs), viol == 0.0)


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(2, 9))
def test_batch_matches_reference_any_k(seed, k):
    rng = np.random.default_rng(seed)
    world = _paper_like(rng, n_boxes=int(rng.integers(0, 25)))
    paths = rng.uniform(-20, 1020, size=(20, k, 3))
    prob = Problem(World(world.bounds), (1, 1, 1), (2, 2, 2))
    from planners.collision import evaluate_batch

    c, v, r = evaluate_batch(paths, world.box_array, world.lower, world.upper, 2.0, 0.5)
    rc, rv, rr = evaluate_reference(paths.tolist(), world.box_array.tolist(), world.lower, world.upper, 2.0, 0.5)
    np.testing.assert_allclose(v, rv, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(r, rr, rtol=1e-12)
    assert prob is not None


class TestViolation:
    def test_zero_iff_feasible(self, one_box_problem):
        p = one_box_problem
        over = np.array([p.start, [300, 500, 450], [700, 500, 450], p.goal])
        through = np.array([p.start, [500, 500, 60], p.goal])
        c, v = p.evaluate(np.stack([over[[0, 1, 1, 2, 3]], through[[0, 1, 1, 1, 2]]]))
        assert v[0] == 0.0 and math.isfinite(c[0])
        assert v[1] > 0 and math.isinf(c[1])

    def test_length_inside_plus_contact(self, one_box_problem):
        p = one_box_problem
        line = p.straight_line(0)  # start -> goal at z = 60 through the 200 m box
        _, v = p.evaluate(line)
        assert v[0] == pytest.approx(200.0 + CONTACT_VIOLATION)

    def test_grazing_counts(self):
        w = World(((0, 10), (0, 10), (0, 10)), [Box(4, 4, 0, 6, 6, 5)])
        p = Problem(w, (0, 6, 1), (10, 6, 1), n_waypoints=0)  # slides along the face y = 6
        _, v = p.evaluate(p.straight_line())
        assert v[0] == pytest.approx(2.0 + CONTACT_VIOLATION)
        p2 = Problem(w, (0, 0, 5), (10, 10, 5), n_waypoints=0)  # along the top diagonal
        assert not p2.is_feasible(p2.straight_line())
        p3 = Problem(w, (0, 0, 5.001), (10, 10, 5.001), n_waypoints=0)
        assert p3.is_feasible(p3.straight_line())

    def test_out_of_bounds_distance(self, empty_world):
        p = Problem(empty_world, (10, 10, 10), (20, 20, 10), n_waypoints=1)
        _, v = p.evaluate(np.array([p.start, [15, -5, 700], p.goal]))
        assert v[0] == pytest.approx(5 + 100)

    def test_clearance_inflates(self, one_box_world):
        tight = Problem(one_box_world, (50, 500, 60), (950, 500, 60), clearance=0.0)
        wide = Problem(one_box_world, (50, 500, 60), (950, 500, 60), clearance=20.0)
        # 10 m above the roof (box 400..600 in x, 400 m tall)
        path = np.array([tight.start, [350, 500, 410], [650, 500, 410], tight.goal])
        assert tight.is_feasible(path[[0, 1, 1, 2, 2, 2, 3]])
        assert not wide.is_feasible(path[[0, 1, 1, 2, 2, 2, 3]])

    def test_nan_is_infeasible(self, one_box_problem):
        path = one_box_problem.straight_line().copy()
        path[2, 1] = np.nan
        c, v = one_box_problem.evaluate(path)
        assert math.isinf(c[0]) and v[0] > 0


class TestValidation:
    def test_bounds(self):
        with pytest.raises(ValueError, match="lower bound"):
            World(((10, 0), (0, 1), (0, 1)))
        with pytest.raises(ValueError, match="finite"):
            World(((0, math.nan), (0, 1), (0, 1)))
        with pytest.raises(ValueError, match="bounds"):
            World(((0, 1), (0, 1)))

    def test_boxes(self):
        with pytest.raises(ValueError, match="exceeds"):
            Box(1, 0, 0, 0, 1, 1)
        with pytest.raises(ValueError, match=">= 0"):
            Box.from_footprint(0, 0, -1, 1, 1)
        with pytest.raises(ValueError, match="finite"):
            Box(0, 0, 0, math.inf, 1, 1)

    def test_start_goal(self, one_box_world):
        with pytest.raises(ValueError, match="inside obstacle"):
            Problem(one_box_world, (500, 500, 100), (950, 500, 60))
        with pytest.raises(ValueError, match="outside the world"):
            Problem(one_box_world, (50, 500, 60), (1950, 500, 60))
        with pytest.raises(ValueError, match="finite"):
            Problem(one_box_world, (50, math.nan, 60), (950, 500, 60))
        with pytest.raises(ValueError, match="clearance"):
            Problem(one_box_world, (50, 500, 60), (950, 500, 60), clearance=-1)
        with pytest.raises(ValueError, match="inside obstacle"):
            Problem(one_box_world, (395, 500, 60), (950, 500, 60), clearance=10)
        with pytest.raises(ValueError, match="n_waypoints"):
            Problem(one_box_world, (50, 500, 60), (950, 500, 60), n_waypoints=-2)

    def test_arrays_are_read_only(self, one_box_problem):
        with pytest.raises(ValueError):
            one_box_problem.start[0] = 3.0
        with pytest.raises(ValueError):
            one_box_problem.world.box_array[0, 0] = 3.0
