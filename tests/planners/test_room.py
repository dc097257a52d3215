"""The room for a loiter along a path (:mod:`planners.room`): the compiled length against
the plain loop, its geometry on a street, and ``Problem(loiter_room=...)``'s cost."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planners import Box, CostModel, LoiterRoom, Problem, World
from planners.reference import room_length_reference
from planners.room import room_lengths

LOWER, UPPER = np.array([0.0, 0.0, 0.0]), np.array([400.0, 300.0, 200.0])
#: Fractions of the bounds kept off round values: a centre exactly ``R + c`` from a face or a
#: bound is where the kernel's intervals and the reference's point tests may round apart
#: (a set of measure zero either way).
coord = st.floats(0.02, 0.98, allow_nan=False).map(lambda f: f + 1.234567e-3)


@st.composite
def boxes_st(draw):
    n = draw(st.integers(0, 8))
    out = []
    for _ in range(n):
        lo = [draw(coord) * 400, draw(coord) * 300, draw(coord) * 150]
        size = [draw(st.floats(1.3, 80.7)), draw(st.floats(1.3, 80.7)), draw(st.floats(1.3, 120.7))]
        out.append(lo + [lo[i] + size[i] for i in range(3)])
    return np.array(out, dtype=float).reshape(-1, 6)


@st.composite
def paths_st(draw):
    k = draw(st.integers(2, 6))
    pts = [[draw(coord) * 400, draw(coord) * 300, draw(coord) * 200] for _ in range(k)]
    if draw(st.booleans()):  # a vertical segment, and a repeated point
        pts.insert(1, [pts[0][0], pts[0][1], pts[0][2] + 30.0])
        pts.insert(1, list(pts[0]))
    return np.array(pts, dtype=float)


@settings(max_examples=150, deadline=None)
@given(boxes_st(), st.lists(paths_st(), min_size=1, max_size=3), st.sampled_from([10.0, 17.6, 40.0]),
       st.sampled_from([0.0, 7.8]))
def test_the_compiled_length_is_the_plain_loop(boxes, paths, radius, clearance):
    k = max(len(p) for p in paths)
    batch = np.array([np.vstack([p, np.repeat(p[-1:], k - len(p), axis=0)]) for p in paths])
    got = room_lengths(batch, boxes, LOWER, UPPER, LoiterRoom(radius, clearance))
    want = [room_length_reference(p, boxes, LOWER, UPPER, radius, clearance) for p in batch]
    # atol: a centre line tangent to a corner's circle has a discriminant rounded a few ulp
    # above 0, whose roots are sqrt(ulp) apart (1.7e-6 m on a 100 m segment, found here)
    np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-5)
    lengths = np.linalg.norm(np.diff(batch, axis=1), axis=2).sum(axis=1)
    assert np.all(got >= 0.0) and np.all(got <= lengths * (1 + 1e-12))


def _street(width: float) -> np.ndarray:
    """Two 100 m blocks along x from 150 to 250, a street of ``width`` metres between them
    around y = 150, tall to the top."""
    return np.array([[150, 0, 0, 250, 150 - width / 2, 200], [150, 150 + width / 2, 0, 250, 300, 200]], dtype=float)


def test_a_street_narrower_than_a_loiter_has_no_room_along_its_length():
    """Along the middle of a street a loiter tangent to the path reaches 2R to one side, so
    it fits when the half-width is at least 2R + c."""
    R, c = 17.6, 7.8
    path = np.array([[[40.0, 150.0, 50.0], [360.0, 150.0, 50.0]]])  # its circles inside the bounds
    need = 2 * (2 * R + c)
    # 1 m short on each side: each centre, R from the path, passes R + c - 1 from a block's
    # face, so it is within R + c of the block from sqrt(2 (R + c) - 1) before it to as far after
    reach = math.sqrt((R + c) ** 2 - (R + c - 1.0) ** 2)
    got = room_lengths(path, _street(need - 2.0), LOWER, UPPER, LoiterRoom(R, c))[0]
    assert got == pytest.approx(100.0 + 2 * reach, rel=1e-12)
    assert room_lengths(path, _street(need + 2.0), LOWER, UPPER, LoiterRoom(R, c))[0] == 0.0
    # the same street climbed through from below its blocks' tops: no room only while level with them
    climb = np.array([[[40.0, 150.0, 150.0], [360.0, 150.0, 250.0]]])
    tops = _street(need - 2.0)
    tops[:, 5] = 180.0
    t_top = (180.0 + c - 150.0) / 100.0  # the altitude leaves the grown tops
    x_top = 40.0 + 320.0 * t_top
    no_room = max(0.0, min(x_top, 250.0 + reach) - (150.0 - reach))
    assert room_lengths(climb, tops, LOWER, np.array([400.0, 300.0, 300.0]), LoiterRoom(R, c))[0] == pytest.approx(
        no_room * math.hypot(320.0, 100.0) / 320.0, rel=1e-9)


def test_a_block_lower_than_the_path_leaves_room_and_the_bounds_take_it():
    R, c = 17.6, 7.8
    low = _street(20.0)
    low[:, 5] = 30.0  # the blocks end 20 m below the path, more than c
    path = np.array([[[40.0, 150.0, 50.0], [360.0, 150.0, 50.0]]])
    assert room_lengths(path, low, LOWER, UPPER, LoiterRoom(R, c))[0] == 0.0
    low[:, 5] = 43.0  # 7 m below it, less than c: no room
    assert room_lengths(path, low, LOWER, UPPER, LoiterRoom(R, c))[0] > 100.0
    # along the bound y = 0, 20 m from it: no circle fits on the bound's side, one does inside
    edge = np.array([[[40.0, 20.0, 50.0], [360.0, 20.0, 50.0]]])
    assert room_lengths(edge, np.zeros((0, 6)), LOWER, UPPER, LoiterRoom(R, c))[0] == 0.0
    # 10 m from y = 0 in a 40 m wide world: neither side
    thin = np.array([[[20.0, 10.0, 50.0], [380.0, 10.0, 50.0]]])
    assert room_lengths(thin, np.zeros((0, 6)), LOWER, np.array([400.0, 40.0, 200.0]),
                        LoiterRoom(R, c))[0] == pytest.approx(360.0)


def test_the_problem_cost_is_eq1_plus_the_weighted_length_without_room():
    R, c = 17.6, 7.8
    world = World(((0, 400), (0, 300), (0, 200)), [Box(*b) for b in _street(40.0)])
    base = dict(n_waypoints=1, cost=CostModel(), clearance=2.0)
    plain = Problem(world, [20, 150, 50], [380, 150, 50], **base)
    room = Problem(world, [20, 150, 50], [380, 150, 50], loiter_room=LoiterRoom(R, c, weight=2.0), **base)
    paths = np.array([[[20, 150, 50], [200, 150, 50], [380, 150, 50]],  # through the street
                      [[20, 150, 50], [200, 20, 50], [380, 150, 50]],  # into the block: infeasible
                      [[20, 150, 50], [200, 150, 250], [380, 150, 50]]], dtype=float)  # above the bounds
    c0, v0 = plain.evaluate(paths)
    c1, v1 = room.evaluate(paths)
    without = room_lengths(paths, world.box_array, world.lower, world.upper, room.loiter_room)
    assert without[0] > 100.0
    assert c1[0] == c0[0] + 2.0 * without[0]
    assert np.array_equal(v0, v1) and np.isinf(c1[1]) and np.isinf(c1[2])
    _, _, raw0 = plain.evaluate_full(paths)
    _, _, raw1 = room.evaluate_full(paths)
    assert np.array_equal(raw1, raw0 + 2.0 * without)


@pytest.mark.parametrize("kw", [dict(radius=0.0, clearance=1.0), dict(radius=10.0, clearance=-1.0),
                                dict(radius=10.0, clearance=1.0, weight=math.inf),
                                dict(radius=True, clearance=1.0)])
def test_loiter_room_refuses_bad_values(kw):
    with pytest.raises(ValueError, match="LoiterRoom"):
        LoiterRoom(**kw)


def test_problem_refuses_a_loiter_room_of_another_type():
    world = World(((0, 400), (0, 300), (0, 200)), [])
    with pytest.raises(ValueError, match="loiter_room"):
        Problem(world, [20, 150, 50], [380, 150, 50], loiter_room=(17.6, 7.8))


@pytest.mark.parametrize("seed", range(4))
def test_the_broad_phase_gives_the_same_lengths_bit_for_bit(seed):
    from planners.broadphase import grid_for
    from planners.room import ROOM_GRID_MIN_BOXES, room_grid

    rng = np.random.default_rng(seed)
    n = int(rng.integers(ROOM_GRID_MIN_BOXES, 600))
    side = 1000.0 * math.sqrt(n / 20.0)  # the paper's density
    lo = rng.uniform(0.1 * side, 0.9 * side, size=(n, 2))
    size = rng.uniform(20.0, 150.0, size=(n, 2))
    b = np.column_stack([lo, np.zeros(n), lo + size, rng.uniform(30.0, 400.0, size=n)])
    lower, upper = np.zeros(3), np.array([side, side, 600.0])
    centre = rng.uniform(lower, upper, size=(300, 1, 3))
    paths = np.concatenate([rng.uniform(lower, upper, size=(300, 5, 3)),  # long segments across the world
                            centre + rng.normal(0.0, 60.0, size=(300, 5, 3))])  # short ones among the boxes
    room = LoiterRoom(float(rng.uniform(10.0, 30.0)), float(rng.uniform(0.0, 10.0)))
    grid = room_grid(b)
    assert grid.active
    scan = room_lengths(paths, b, lower, upper, room)
    assert (scan > 0).any() and (scan < np.linalg.norm(np.diff(paths, axis=1), axis=2).sum(axis=1)).any()
    assert np.array_equal(room_lengths(paths, b, lower, upper, room, grid=grid), scan)
    # a problem keeps the grid and uses it
    world = World(((0, side), (0, side), (0, 600)), [Box(*r) for r in b])
    p = Problem(world, paths[0, 0], paths[0, -1], n_waypoints=3, loiter_room=room)
    assert p._room_grid.active
    with pytest.raises(ValueError, match="grid indexes"):
        room_lengths(paths, b[:-1], lower, upper, room, grid=grid)
    assert not room_grid(b[: ROOM_GRID_MIN_BOXES - 1]).active and grid_for(b[:5]) is not None
