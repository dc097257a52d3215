"""The broad phase (planners.broadphase): grid queries, and the three kernels with a grid
bit-identical to their brute-force loops."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planners import Box, MovingBox, Problem, World
from planners import broadphase as bp
from planners import timed as timed_mod
from planners.collision import evaluate_batch, sort_boxes
from planners.flyable_kernel import flown_model
from planners.timed import TimedBox, path_tube, timed_box_array, timed_violations

FORCE = {"min_boxes": 0, "min_cells": 0}  # a grid at any size, to compare with the brute force


def _world_boxes(rng: np.random.Generator, n: int, side: float, size: float, snap: bool) -> np.ndarray:
    """``n`` random boxes (M, 6) in a ``side`` square, footprints up to ``size`` (some flat or
    zero-sized), floors and ceilings at random; on a 1 m grid when ``snap`` (exact touches)."""
    lo = np.column_stack([rng.uniform(-0.1 * side, side, size=(n, 2)), rng.uniform(-50, 300, size=n)])
    ext = rng.uniform(0.0, size, size=(n, 3)) * (rng.random((n, 3)) > 0.05)
    ext[:, 2] = rng.uniform(0.0, 400.0, size=n)
    b = np.hstack([lo, lo + ext])
    return sort_boxes(np.round(b) if snap else b)


def _paths(rng: np.random.Generator, n: int, k: int, side: float, boxes: np.ndarray, wild: bool) -> np.ndarray:
    """A swarm around a line across the world, some points leaving the bounds (``wild``:
    far out, huge, and some waypoints on box corners so that contacts are exact touches)."""
    t = np.linspace(0.0, 1.0, k)[:, None]
    a = np.array([0.0, rng.uniform(0, side), rng.uniform(0, 200)])
    b = np.array([side, rng.uniform(0, side), rng.uniform(0, 200)])
    p = (a * (1 - t) + b * t)[None] + rng.normal(0.0, 0.05 * side + 1.0, size=(n, k, 3))
    if wild:
        p[0, 1] = [-3 * side, 5 * side, -100.0]
        if n > 1:
            p[1, -1] = [1e12, -1e12, 1e9]
        if len(boxes) and n > 2:
            p[2, 1:-1] = boxes[rng.integers(len(boxes), size=k - 2)][:, [0, 1, 5]]
    return p


def _same(a, b) -> bool:
    return all(np.array_equal(x, y, equal_nan=True) for x, y in zip(a, b))


world_st = st.fixed_dictionaries({
    "seed": st.integers(0, 2**32 - 1),
    "n": st.one_of(st.integers(0, 40), st.integers(0, 3000)),
    "side": st.sampled_from([100.0, 1000.0, 5000.0]),
    "size": st.sampled_from([0.0, 5.0, 100.0, 400.0]),
    "snap": st.booleans(),
    "wild": st.booleans(),
    "k": st.integers(2, 8),
})


# -- the grid and its queries --------------------------------------------------------------------


@settings(max_examples=60, deadline=None)
@given(world_st, st.integers(0, 2**32 - 1))
def test_box_query_returns_every_overlapping_box_once(w, qseed):
    rng = np.random.default_rng(w["seed"])
    boxes = _world_boxes(rng, w["n"], w["side"], w["size"], w["snap"])
    grid = bp.grid_for(boxes, **FORCE)
    q = np.random.default_rng(qseed)
    for _ in range(20):
        x = np.sort(q.uniform(-0.3, 1.3, 2) * w["side"])
        y = np.sort(q.uniform(-0.3, 1.3, 2) * w["side"])
        z = np.sort(q.uniform(-100, 500, 2))
        query = np.array([x[0], x[1], y[0], y[1], z[0], z[1]])
        got = bp.candidates(grid, query)
        meets = ((boxes[:, 0] <= x[1]) & (boxes[:, 3] >= x[0]) & (boxes[:, 1] <= y[1]) & (boxes[:, 4] >= y[0])
                 & (boxes[:, 2] <= z[1]) & (boxes[:, 5] >= z[0]))
        assert np.array_equal(got, np.flatnonzero(meets))  # exactly those, each once


def test_segment_query_keeps_the_boxes_near_the_segment_and_drops_the_far_ones():
    rng = np.random.default_rng(3)
    boxes = _world_boxes(rng, 2000, 10000.0, 100.0, False)
    grid = bp.grid_for(boxes)
    assert grid.active
    p, q = np.array([0.0, 300.0]), np.array([9000.0, 8000.0])
    lo, hi = np.minimum(p, q), np.maximum(p, q)
    seg = bp.candidates(grid, np.array([lo[0], hi[0], lo[1], hi[1], -1e9, 1e9]), np.r_[p, q])
    rect = bp.candidates(grid, np.array([lo[0], hi[0], lo[1], hi[1], -1e9, 1e9]))
    # distance of each box (x-y) to the segment, sampled finely
    t = np.linspace(0, 1, 20001)[:, None]
    pts = p * (1 - t) + q * t
    near = []
    for j in rect:
        b = boxes[j]
        dx = np.maximum(np.maximum(b[0] - pts[:, 0], pts[:, 0] - b[3]), 0)
        dy = np.maximum(np.maximum(b[1] - pts[:, 1], pts[:, 1] - b[4]), 0)
        near.append(np.min(np.hypot(dx, dy)) < 1.0)
    near = rect[np.array(near, dtype=bool)]
    assert set(near) <= set(seg) <= set(rect)
    assert len(seg) < len(rect) / 4  # the strip along a diagonal, not its bounding rectangle


def test_small_worlds_keep_the_brute_force_and_problems_keep_their_grid():
    rng = np.random.default_rng(0)
    assert not bp.grid_for(_world_boxes(rng, bp.GRID_MIN_BOXES - 1, 1e4, 100.0, False)).active
    assert not bp.grid_for(_world_boxes(rng, 400, 300.0, 100.0, False)).active  # too few cells
    big = _world_boxes(rng, 1000, 7000.0, 100.0, False)
    world = World(((-1000, 8000), (-1000, 8000), (-100, 800)), [Box(*b) for b in big])
    start, goal = (-900.0, -900.0, 700.0), (7900.0, 7900.0, 700.0)
    problem = Problem(world, start, goal, n_waypoints=4)
    assert problem._grid.active and problem._grid.n_boxes == 1000
    assert not Problem(World(world.bounds, world.obstacles[:10]), start, goal)._grid.active


def test_timed_extents_cover_the_motion_and_unbounded_boxes_go_to_every_query():
    rows = timed_box_array([
        TimedBox(Box(0, 0, 0, 1, 1, 1), (2.0, -1.0, 0.0), t0=1.0, t_on=0.0, t_off=3.0),
        TimedBox(Box(0, 0, 0, 1, 1, 1)),
        TimedBox(Box(0, 0, 0, 1, 1, 1), (1.0, 0.0, 0.0), t0=0.0, t_on=0.0),
    ])
    ext, unbounded = bp.timed_extents(rows)
    assert np.array_equal(ext[0], [-2.0, 5.0, -2.0, 2.0, 0.0, 1.0])
    assert np.array_equal(ext[1], [0.0, 1.0, 0.0, 1.0, 0.0, 1.0])
    assert unbounded.tolist() == [False, False, True]
    grid = bp.timed_grid_for(rows, **FORCE)
    assert grid.always.tolist() == [2]
    assert 2 in bp.candidates(grid, np.array([500.0, 501.0, 500.0, 501.0, 0.0, 1.0]))


def test_sorted_sum_adds_in_index_order():
    vals = np.array([1e16, 1.0, -1e16, 1.0])
    idx = np.array([3, 0, 1, 2])
    # index order: 1.0, -1e16, 1.0, 1e16 -> ((1 - 1e16) + 1) + 1e16 = 2 in floating point? compute it
    expected = 0.0
    for j in np.argsort(idx):
        expected += vals[j]
    assert bp.sorted_sum(0.0, idx.copy(), vals.copy(), 4) == expected
    assert expected != sum(vals)  # the order matters here


# -- kernels: grid == brute force, bit for bit -----------------------------------------------------


@settings(max_examples=80, deadline=None)
@given(world_st)
def test_polyline_kernel_with_grid_is_the_brute_force(w):
    rng = np.random.default_rng(w["seed"])
    boxes = _world_boxes(rng, w["n"], w["side"], w["size"], w["snap"])
    paths = _paths(rng, 12, w["k"], w["side"], boxes, w["wild"])
    lo, hi = np.array([0.0, 0.0, 0.0]), np.array([w["side"], w["side"], 600.0])
    grid = bp.grid_for(boxes, **FORCE)
    brute = evaluate_batch(paths, boxes, lo, hi, 2.0, 0.5, presorted=True, grid=bp.NO_GRID)
    fast = evaluate_batch(paths, boxes, lo, hi, 2.0, 0.5, presorted=True, grid=grid)
    assert _same(brute, fast)


def _timed_rows(rng: np.random.Generator, boxes: np.ndarray, side: float) -> np.ndarray:
    """Static, pop-up, moving (finite and infinite windows) and tube boxes."""
    items: list = []
    for i, b in enumerate(boxes):
        kind = i % 5
        box = Box(*b)
        if kind == 0:
            items.append(TimedBox(box))
        elif kind == 1:
            items.append(TimedBox(box, t_on=float(rng.uniform(0, 50))))
        elif kind == 2:
            v = tuple(rng.normal(0, 5, 3))
            on = float(rng.uniform(0, 30))
            items.append(TimedBox(box, v, t0=float(rng.uniform(0, 30)), t_on=on, t_off=on + float(rng.uniform(0, 60))))
        elif kind == 3 and i % 50 == 3:
            items.append(MovingBox(box, tuple(rng.normal(0, 5, 3)), float(rng.uniform(0, 20)), bool(i % 2)))
        else:
            items.append(TimedBox(box, (0.0, 0.0, 0.0), t_on=-math.inf, t_off=float(rng.uniform(0, 80))))
    line = np.array([[0.0, side / 2, 100.0], [side, side / 3, 120.0], [side / 2, side, 90.0]])
    items += path_tube(line, 12.0, 0.0, 20.0, hold_end=5.0)
    return timed_box_array(items)


def _timed_both(paths, rows, grid, speed, t_start):
    p = np.ascontiguousarray(paths)
    viol = np.zeros(p.shape[0])
    first = np.empty(p.shape[0])
    timed_mod._timed(p, rows, t_start, speed, grid.arrays, viol, first)
    return viol, first


@settings(max_examples=60, deadline=None)
@given(world_st, st.sampled_from([3.0, 12.0, 40.0]), st.sampled_from([0.0, 7.5]))
def test_timed_kernel_with_grid_is_the_brute_force(w, speed, t_start):
    rng = np.random.default_rng(w["seed"])
    boxes = _world_boxes(rng, w["n"], w["side"], w["size"], w["snap"])
    rows = _timed_rows(rng, boxes, w["side"])
    paths = _paths(rng, 10, w["k"], w["side"], boxes, w["wild"])
    grid = bp.timed_grid_for(rows, **FORCE)
    brute = _timed_both(paths, rows, bp.NO_GRID, speed, t_start)
    fast = _timed_both(paths, rows, grid, speed, t_start)
    assert _same(brute, fast)
    assert np.array_equal(timed_violations(paths, rows, speed=speed, t_start=t_start, grid=grid), brute[0],
                          equal_nan=True)


def _flown_both(boxes, rows, lo, hi, r, psi0, paths):
    """The flown model's results without and with grids (static and timed)."""
    timed_grid = bp.NO_GRID if rows is None else bp.timed_grid_for(rows, **FORCE)
    return [
        flown_model(boxes, lo, hi, 2.0, 0.5, r, psi0, None, timed=rows, t_start=1.0, speed=12.0,
                    grid=g, timed_grid=tg).evaluate(paths)
        for g, tg in ((bp.NO_GRID, bp.NO_GRID), (bp.grid_for(boxes, **FORCE), timed_grid))
    ]


@settings(max_examples=40, deadline=None)
@given(world_st, st.one_of(st.none(), st.floats(-math.pi, math.pi)), st.sampled_from([15.0, 60.0]), st.booleans())
def test_flyable_kernel_with_grid_is_the_brute_force(w, psi0, r, with_timed):
    rng = np.random.default_rng(w["seed"])
    boxes = _world_boxes(rng, min(w["n"], 1500), w["side"], w["size"], w["snap"])
    rows = _timed_rows(rng, boxes[::3], w["side"]) if with_timed else None
    paths = _paths(rng, 6, w["k"], w["side"], boxes, w["wild"])
    lo, hi = np.array([0.0, 0.0, 0.0]), np.array([w["side"], w["side"], 600.0])
    brute, fast = _flown_both(boxes, rows, lo, hi, r, psi0, paths)
    assert _same(brute, fast)


# -- the scale worlds: 1000 and 5000 boxes at constant density -------------------------------------


@pytest.mark.parametrize("n", [1000, 5000])
def test_scale_worlds_all_kernels_identical(n):
    from experiments.commands.bench import scale_case

    case = scale_case(n, np.random.default_rng(n), batch=200)
    problem = case.problem
    paths = case.paths.copy()
    paths[:100, 1:-1, 2] = 520.0  # above every box (up to 500 m): some of these are feasible
    assert problem._grid.active
    b = problem._sorted
    lo, hi = problem.world.lower, problem.world.upper
    brute = evaluate_batch(paths, b, lo, hi, 2.0, 0.5, presorted=True, grid=bp.NO_GRID)
    assert _same(brute, evaluate_batch(paths, b, lo, hi, 2.0, 0.5, presorted=True, grid=problem._grid))
    assert np.array_equal(problem.evaluate(paths)[1], brute[1])
    assert 0 < np.isfinite(brute[0]).sum() < len(paths)  # some feasible, some not
    brute_f, fast_f = _flown_both(b, None, lo, hi, case.flown.turn_radius, case.flown.start_heading, paths)
    assert _same(brute_f, fast_f)
    assert np.isfinite(brute_f[0]).any()
    rows = case.timed.timed_boxes
    assert case.timed._timed_grid.active
    timed_brute = _timed_both(paths, rows, bp.NO_GRID, 12.0, 0.0)
    assert _same(timed_brute, _timed_both(paths, rows, case.timed._timed_grid, 12.0, 0.0))
    assert np.array_equal(case.timed.evaluate(paths)[1],
                          evaluate_batch(paths, np.zeros((0, 6)), lo, hi, 2.0, 0.5, grid=bp.NO_GRID)[1] + timed_brute[0])


def test_bench_scale_writes_the_table(tmp_path, capsys):
    from experiments.cli import main

    assert main(["bench", "--scale", "--seconds", "0.01", "--batch", "50", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "scale at constant density" in out and ">=0.12" in out
    import json

    import pandas as pd

    frame = pd.read_csv(tmp_path / "bench.csv")
    scale = frame[frame["table"] == "scale"]
    assert scale["boxes"].tolist() == [20, 100, 1000, 5000]
    assert scale["grid"].tolist() == [False, False, True, True]
    assert scale["timed_grid"].tolist() == [True, True, True, True]
    assert scale["room_grid"].tolist() == [False, True, True, True]
    assert scale["polyline_ratio_to_20"].iloc[0] == 1.0 and (scale["timed_paths_per_s"] > 0).all()
    assert (scale["room_paths_per_s"] > 0).all() and scale["room_ratio_to_20"].iloc[0] == 1.0
    info = json.loads((tmp_path / "bench.json").read_text())
    assert [r["boxes"] for r in info["scale"]] == [20, 100, 1000, 5000]
    assert info["scale"][2]["polyline_target"] == 0.12


def test_kernels_build_a_grid_only_for_batches_that_pay():
    assert not bp.worth_building(5000, 6)  # one path: the scan is cheaper than building
    assert bp.worth_building(5000, 6000)
    assert not bp.worth_building(bp.GRID_MIN_BOXES - 1, 10**6)
    assert bp.worth_building(bp.GRID_MIN_TIMED_BOXES, 600, bp.GRID_MIN_TIMED_BOXES)
