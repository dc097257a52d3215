"""The time-aware model: compiled timed kernel vs reference loops, exact rationals, sampling."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planners import Box, MovingBox, Problem, World, make, Budget
from planners.reference import timed_pair_exact, timed_pair_reference, timed_violations_reference
from planners.timed import (
    TimedBox,
    first_contact_time,
    path_times,
    path_tube,
    position_at,
    timed_box_array,
    timed_contacts,
    timed_violations,
)

coord = st.integers(-50, 50).map(float)
vel = st.integers(-8, 8).map(float)
times = st.integers(0, 20).map(float)


@st.composite
def timed_case(draw):
    p = [draw(coord) for _ in range(3)]
    q = [draw(coord) for _ in range(3)]
    ta = draw(times)
    tb = ta + draw(st.integers(0, 10).map(float))
    lo = [draw(coord) for _ in range(3)]
    size = [draw(st.integers(0, 30).map(float)) for _ in range(3)]
    u = [draw(vel) for _ in range(3)]
    t0 = draw(times)
    on = draw(st.one_of(st.just(-math.inf), times))
    off = draw(st.one_of(st.just(math.inf), times))
    if on > off:
        on, off = off, on
    row = [*lo, *(l + s for l, s in zip(lo, size)), *u, t0, on, off]
    return p, q, ta, tb, row


@settings(max_examples=300, deadline=None)
@given(timed_case())
def test_kernel_matches_float_reference(case):
    p, q, ta, tb, row = case
    hit = timed_contacts(np.array([p]), np.array([q]), np.array([ta]), np.array([tb]), np.array([row]))[0, 0]
    ref_hit, _, _ = timed_pair_reference(p, q, ta, tb, row)
    assert bool(hit) == ref_hit


def _grown(row, m):
    r = list(row)
    for a in range(3):
        r[a] -= m
        r[a + 3] += m
    return r


@settings(max_examples=300, deadline=None)
@given(timed_case())
def test_kernel_matches_exact_rationals_when_robust(case):
    """Where the exact answer does not change when the box grows or shrinks by 1e-6 m,
    the float kernel must give it (no sampling, no missed contact)."""
    p, q, ta, tb, row = case
    exact = timed_pair_exact(p, q, ta, tb, row)
    shrunk_ok = all(row[a] + 2e-6 <= row[a + 3] for a in range(3))
    robust = exact == timed_pair_exact(p, q, ta, tb, _grown(row, 1e-6)) and (
        not shrunk_ok or exact == timed_pair_exact(p, q, ta, tb, _grown(row, -1e-6))
    )
    if not shrunk_ok and exact:
        robust = robust and exact == timed_pair_exact(p, q, ta, tb, _grown(row, 1e-3))
    hit = timed_contacts(np.array([p]), np.array([q]), np.array([ta]), np.array([tb]), np.array([row]))[0, 0]
    if robust:
        assert bool(hit) == exact


@settings(max_examples=150, deadline=None)
@given(timed_case())
def test_sampled_contact_implies_kernel_contact(case):
    p, q, ta, tb, row = case
    tbx = TimedBox(Box(*row[:6]), tuple(row[6:9]), row[9], row[10], row[11])
    hit = timed_contacts(np.array([p]), np.array([q]), np.array([ta]), np.array([tb]), np.array([row]))[0, 0]
    P, Q = np.array(p), np.array(q)
    for t in np.linspace(ta, tb, 41):
        f = 0.0 if tb == ta else (t - ta) / (tb - ta)
        b = tbx.at(float(t))
        if b is not None and b.contains(P + f * (Q - P)):
            assert hit
            break


@settings(max_examples=100, deadline=None)
@given(
    st.lists(st.tuples(coord, coord, coord), min_size=2, max_size=5),
    st.lists(timed_case(), min_size=1, max_size=4),
    st.sampled_from([3.0, 12.0]),
    times,
)
def test_path_violation_matches_reference(pts, cases, speed, t0):
    paths = np.array([pts], dtype=float)
    rows = np.array([c[4] for c in cases])
    v = timed_violations(paths, rows, speed=speed, t_start=t0)
    ref = timed_violations_reference(paths, rows, speed, t0)
    np.testing.assert_allclose(v, ref, rtol=1e-12, atol=1e-12)
    assert (v[0] == 0.0) == (ref[0] == 0.0)


def test_crossing_box_hit_and_miss_by_timing():
    # a box moving along +y crosses the line y = 0 at x in [40, 60] during t in [4, 6]
    box = TimedBox(Box(40, -60, -5, 60, -40, 5), (0.0, 10.0, 0.0), 0.0)
    rows = timed_box_array([box])
    path = np.array([[0.0, 0.0, 0.0], [100.0, 0.0, 0.0]])
    # at 10 m/s the UAV is at x = 50 at t = 5: hit
    assert timed_violations(path, rows, speed=10.0)[0] > 0
    tc = first_contact_time(path, rows, speed=10.0)
    assert 3.0 < tc < 5.0
    # at 25 m/s it passed x = 60 at t = 2.4 before the box arrives: miss
    assert timed_violations(path, rows, speed=25.0)[0] == 0.0
    # starting late, it arrives after the box has passed (the box leaves y=0 at t=6)
    assert timed_violations(path, rows, speed=10.0, t_start=10.0)[0] == 0.0
    assert math.isinf(first_contact_time(path, rows, speed=10.0, t_start=10.0))


def test_window_and_present_before():
    mb = MovingBox(Box(40, -10, -10, 60, 10, 10), (0.0, 100.0, 0.0), t0=3.0, present_before=True)
    rows = timed_box_array([mb])
    assert rows.shape == (2, 12)
    path = np.array([[0.0, 0.0, 0.0], [100.0, 0.0, 0.0]])
    # present at rest until t = 3: the UAV at 10 m/s reaches x = 40 at t = 4 (gone by then)
    assert timed_violations(path, rows, speed=10.0)[0] == 0.0
    # at 20 m/s it reaches x = 40 at t = 2 while the box is still there
    assert timed_violations(path, rows, speed=20.0)[0] > 0
    # without present_before the box does not exist before t0
    rows2 = timed_box_array([MovingBox(mb.box, mb.velocity, 3.0, present_before=False)])
    # (at 20 m/s it is exactly at the edge x = 60 when the box appears: a grazing contact)
    assert timed_violations(path, rows2, speed=20.0)[0] > 0
    assert timed_violations(path, rows2, speed=25.0)[0] == 0.0


def test_path_tube_separates_head_on_uavs():
    a = np.array([[0.0, 0.0, 50.0], [200.0, 0.0, 50.0]])
    b = a[::-1].copy()
    tube = timed_box_array(path_tube(a, 10.0, 0.0, 20.0))
    assert timed_violations(b, tube, speed=10.0)[0] > 0
    tc = first_contact_time(b, tube, speed=10.0)
    # closing at 20 m/s from 200 m with 20 m half-size: contact when 20 m apart, t = 9 s
    assert tc == pytest.approx(9.0, abs=1e-9)
    # offset by 50 m sideways: no loss of separation
    c = b + np.array([0.0, 50.0, 0.0])
    assert timed_violations(c, tube, speed=10.0)[0] == 0.0
    # the same path later (after the other has landed) is free
    assert timed_violations(b, tube, speed=10.0, t_start=21.0)[0] == 0.0


def test_path_times_and_position():
    p = np.array([[0.0, 0, 0], [30, 40, 0], [30, 40, 12]])
    ts = path_times(p, 5.0, 2.0)
    np.testing.assert_allclose(ts, [2.0, 12.0, 14.4])
    np.testing.assert_allclose(position_at(p, ts, 7.0), [15, 20, 0])
    np.testing.assert_allclose(position_at(p, ts, 100.0), p[-1])


def test_problem_moving_is_additive_and_exact():
    world = World(((0, 200), (-100, 100), (0, 100)))
    start, goal = (0.0, 0.0, 50.0), (200.0, 0.0, 50.0)
    mb = MovingBox(Box(90, -80, 0, 110, -60, 100), (0.0, 10.0, 0.0), 0.0)
    static = Problem(world, start, goal, n_waypoints=1)
    timed = Problem(world, start, goal, n_waypoints=1, moving=(mb,), speed=10.0)
    line = static.straight_line()[None]
    c0, v0 = static.evaluate(line)
    c1, v1 = timed.evaluate(line)
    assert v0[0] == 0.0 and math.isfinite(c0[0])
    # box reaches y = 0 band at t = 6..8; UAV at x = 90..110 at t = 9..11: a miss
    assert v1[0] == 0.0
    slow = Problem(world, start, goal, n_waypoints=1, moving=(mb,), speed=12.5)
    # at 12.5 m/s the UAV is over x = 90..110 at t = 7.2..8.8 while the box is there
    c2, v2 = slow.evaluate(line)
    assert v2[0] > 0 and math.isinf(c2[0])
    full = slow.evaluate_full(line)
    assert math.isinf(full[0][0]) and full[1][0] > 0 and math.isfinite(full[2][0])
    assert slow.is_feasible(line[0]) is False
    assert static.timed_boxes.shape == (0, 12)


def test_problem_moving_validation():
    world = World(((0, 200), (-100, 100), (0, 100)))
    mb = MovingBox(Box(90, -80, 0, 110, -60, 100), (0.0, 10.0, 0.0), 0.0)
    with pytest.raises(ValueError, match="speed"):
        Problem(world, (0, 0, 50), (200, 0, 50), moving=(mb,))
    with pytest.raises(ValueError, match="speed"):
        Problem(world, (0, 0, 50), (200, 0, 50), moving=(mb,), speed=-1.0)
    with pytest.raises(ValueError, match="MovingBox or TimedBox"):
        Problem(world, (0, 0, 50), (200, 0, 50), moving=("box",), speed=10.0)
    with pytest.raises(ValueError, match="t_on"):
        TimedBox(Box(0, 0, 0, 1, 1, 1), t_on=5.0, t_off=1.0)


def test_every_planner_sees_moving_obstacles_through_evaluate():
    """The PSO (any planner using Problem.evaluate) avoids where a moving box will be."""
    world = World(((0, 400), (-200, 200), (0, 200)))
    # a wall of a box sweeping across the straight line when the UAV gets there
    mb = MovingBox(Box(180, -260, 0, 220, -140, 200), (0.0, 20.0, 0.0), 0.0)
    pb = Problem(world, (0, 0, 50), (400, 0, 50), n_waypoints=3, moving=(mb,), speed=20.0)
    assert not pb.is_feasible(pb.straight_line())
    res = make("pso", seed=1).solve(pb, Budget(evaluations=4000))
    assert res.feasible
    assert pb.is_feasible(res.path)
