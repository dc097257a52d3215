"""The flown-path kernel (planners.flyable_kernel) against the geometry and the slow reference."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, example, given, settings
from hypothesis import strategies as st

from planners import Box, CostModel, MovingBox, Problem, World
from planners.collision import CONTACT_VIOLATION, evaluate_batch
from planners.flyable import flyable_path
from planners.flyable_kernel import ARC_MARGIN, evaluate_flyable
from planners.reference import arc_box_fractions, flown_hits_box, flown_hits_timed_box, flown_positions
from planners.timed import TimedBox, flyable_tube, timed_violations

LO = np.array([-1e4, -1e4, -1e4])
HI = np.array([1e4, 1e4, 1e4])
GROW = 0.1  # the promised bound on false contacts (m)


def _kernel(path, r, psi0, boxes=np.zeros((0, 6)), timed=None, speed=12.0, t_start=0.0, max_slope=None):
    c, v, raw = evaluate_flyable(np.asarray(path, float)[None], boxes, LO, HI, 2.0, 0.5, r, psi0, max_slope,
                                 timed=timed, t_start=t_start, speed=speed)
    return c[0], v[0], raw[0]


def _kernel_hits(path, r, psi0, box):
    """Whether the kernel reports a contact with ``box`` (the violation it adds)."""
    v0 = _kernel(path, r, psi0)[1]
    v1 = _kernel(path, r, psi0, np.asarray(box, float)[None])[1]
    return v1 - v0 > CONTACT_VIOLATION / 2


def _kernel_hits_timed(path, r, psi0, row, speed, t_start):
    v0 = _kernel(path, r, psi0, speed=speed, t_start=t_start)[1]
    v1 = _kernel(path, r, psi0, timed=np.asarray(row, float)[None], speed=speed, t_start=t_start)[1]
    return v1 - v0 > CONTACT_VIOLATION / 2


def _grown(box, g):
    b = np.asarray(box, float).copy()
    b[:3] -= g
    b[3:6] += g
    return b


# -- agreement with the geometry -------------------------------------------------------------

paths_st = st.lists(
    st.tuples(st.floats(-200, 200), st.floats(-200, 200), st.floats(20, 80)), min_size=2, max_size=6
)
heading_st = st.one_of(st.none(), st.floats(-math.pi, math.pi))


_OFF = 1.1983539538788976e-08  # a waypoint this far off a reversal line: found by hypothesis in CI


@settings(max_examples=200, deadline=None)
@given(paths_st, st.floats(15, 60), heading_st, st.one_of(st.none(), st.floats(0.2, 2.0)))
@example([(0.0, _OFF, 20.0), (2.0, 0.0, 20.0), (-1.0, 0.0, 20.0), (0.0, _OFF, 20.0)], 15.0, None, None)
@example([(1.0, _OFF, 20.0), (90.40345293712949, 0.0, 20.0), (-3.0, 0.0, 21.0), (1.0, _OFF, 20.0)], 15.0, None, None)
def test_cost_and_model_violations_equal_the_geometry(pts, r, psi0, slope):
    path = np.array(pts)
    fp = flyable_path(path, r, psi0, max_slope=slope)
    c, v, raw = _kernel(path, r, psi0, max_slope=slope)
    # Near-reversals and next waypoints on the first-turn circle are ill-conditioned: the
    # turn angle near pi and the tangent length sqrt(d^2 - r^2) lose half the digits, so
    # compiled and numpy math may differ by ~sqrt(eps) relative to the size of the problem
    # (hypothesis found 1.4e-8 m on a 21 m problem and 1.0e-5 m on a 200 m one).
    scale = r + float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum())
    tol = 1e-7 * scale
    assert raw == pytest.approx(fp.cost(CostModel(2.0, 0.5)), rel=1e-9, abs=tol)
    assert v == pytest.approx(fp.violation, rel=1e-9, abs=tol)
    # feasibility agrees, except for a room or slope shortfall at rounding level (1e-14 m)
    assert (v == 0) == (fp.violation == 0) or max(v, fp.violation) < 1e-9
    assert (c == raw) if v == 0 else c == math.inf


def test_nan_paths_are_infeasible():
    c, v, raw = _kernel([[0, 0, 0], [math.nan, 1, 1], [5, 5, 5]], 20.0, None)
    assert c == math.inf and v == math.inf and math.isnan(raw)


# -- static boxes: conservative, false contacts within 0.1 m ---------------------------------


def _box_near(fp, frac, axis, side, offset, size):
    """A box with one face ``offset`` metres beyond the flown point at ``frac`` of the path
    (negative: the point is inside), on ``axis`` (0 = x, 1 = y), facing ``side``."""
    q = fp.point_at(frac * fp.length)
    lo = q - size
    hi = q + size
    if side > 0:  # the box lies on the +axis side of the point
        lo[axis] = q[axis] + offset
        hi[axis] = lo[axis] + 2 * size
    else:
        hi[axis] = q[axis] - offset
        lo[axis] = hi[axis] - 2 * size
    return np.concatenate([lo, hi])


@settings(max_examples=300, deadline=None)
@given(
    paths_st, st.floats(15, 60), heading_st, st.floats(0, 1), st.integers(0, 1), st.sampled_from([-1, 1]),
    st.floats(-0.3, 0.3), st.floats(0.5, 30),
)
def test_static_arcs_never_miss_and_false_contacts_stay_within_a_tenth(pts, r, psi0, frac, axis, side, off, size):
    path = np.array(pts)
    fp = flyable_path(path, r, psi0)
    assume(fp.length > 1.0)
    box = _box_near(fp, frac, axis, side, off, size)
    hit = _kernel_hits(path, r, psi0, box)
    if flown_hits_box(fp, box):
        assert hit
    if hit:
        assert flown_hits_box(fp, _grown(box, GROW))


def test_arc_tangent_to_a_face_is_a_contact_and_a_tenth_away_is_not():
    # heading west at (0, 0) toward (100, 0): the first turn (left, centre (0, -20)) reaches
    # x = -20 and y = -40 in the middle of the arc
    path = np.array([[0.0, 0, 50], [100, 0, 50]])
    fp = flyable_path(path, 20.0, math.pi)
    assert fp.pieces[0].is_arc and fp.pieces[0].turn == 1
    for face, box in (
        ("x", [-60.0, -30, 0, -20, 10, 100]),
        ("y", [-30.0, -80, 0, 30, -40, 100]),
    ):
        assert flown_hits_box(fp, box), face
        assert _kernel_hits(path, 20.0, math.pi, box), face
        far = np.array(box)
        if face == "x":
            far[[0, 3]] -= GROW + 1e-3
        else:
            far[[1, 4]] -= GROW + 1e-3
        assert not flown_hits_box(fp, _grown(far, GROW - 1e-4)), face
        assert not _kernel_hits(path, 20.0, math.pi, far), face


def test_grazing_fillet_of_a_corner():
    r = 20.0
    path = np.array([[0.0, 0, 30], [100, 0, 30], [100, 100, 30]])
    fp = flyable_path(path, r)
    # the fillet's point nearest the corner: centre (80, 20) + r (1, -1) / sqrt 2
    mx, my = 80 + r / math.sqrt(2), 20 - r / math.sqrt(2)
    # a box whose corner sits just outside that point (diagonally), and just inside
    outside = [mx + 0.05, my - 30, 0, mx + 30, my - 0.05, 60]
    inside = [mx - 0.01, my - 30, 0, mx + 30, my + 0.01, 60]
    assert not flown_hits_box(fp, outside) and flown_hits_box(fp, inside)
    assert _kernel_hits(path, r, None, inside)
    assert flown_hits_box(fp, _grown(outside, GROW))  # so the kernel may call it a contact
    far = [mx + 0.1, my - 30, 0, mx + 30, my - 0.1, 60]  # 0.14 m from the arc
    assert not _kernel_hits(path, r, None, far)


def test_reference_arc_fractions_on_a_quarter_circle():
    fp = flyable_path(np.array([[0.0, 0, 0], [100, 0, 0], [100, 100, 0]]), 20.0)
    arc = fp.pieces[1]  # from (80, 0) to the middle of the fillet, centre (80, 20)
    fr = arc_box_fractions(arc, [85, -10, -1, 200, 200, 1])
    # x >= 85 on the arc x = 80 + 20 sin(phi), phi in [0, pi/4]: phi >= asin(1/4)
    assert len(fr) == 1
    assert fr[0][0] == pytest.approx(math.asin(0.25) / (math.pi / 4))
    assert fr[0][1] == pytest.approx(1.0)
    assert arc_box_fractions(arc, [0, 0, 1, 200, 200, 2]) == []


def test_bounds_use_the_arcs_extent():
    world = World(((0, 1000), (0, 1000), (0, 600)))
    # heading west 10 m from the western boundary: the turn around reaches x = -10
    pr = Problem(world, (10, 500, 100), (300, 500, 100), n_waypoints=0, turn_radius=20.0, start_heading=math.pi)
    c, v = pr.evaluate(pr.straight_line())
    assert v[0] == pytest.approx(10.0)
    pr_ok = Problem(world, (30, 500, 100), (300, 500, 100), n_waypoints=0, turn_radius=20.0, start_heading=math.pi)
    assert pr_ok.evaluate(pr_ok.straight_line())[1][0] == 0.0


# -- timed boxes -----------------------------------------------------------------------------


@settings(max_examples=150, deadline=None)
@given(
    paths_st, st.floats(15, 40), heading_st, st.floats(0, 1), st.floats(-0.3, 0.3), st.floats(0.5, 10),
    st.tuples(st.floats(-8, 8), st.floats(-8, 8), st.floats(-2, 2)), st.floats(0.2, 3.0),
)
def test_timed_boxes_never_miss_and_false_contacts_stay_within_a_tenth(pts, r, psi0, frac, off, size, vel, window):
    speed, t_start = 12.0, 5.0
    path = np.array(pts)
    fp = flyable_path(path, r, psi0)
    assume(fp.length > 1.0)
    s = frac * fp.length
    t_star = t_start + s / speed
    q = flown_positions(fp, np.array([s]))[0]
    box = np.concatenate([q - size, q + size])
    box[0] = q[0] + off  # the UAV at t_star is |off| from the box's x face (inside when off < 0)
    box[3] = box[0] + 2 * size
    row = np.concatenate([box, vel, [t_star, t_star - window, t_star + window]])
    hit = _kernel_hits_timed(path, r, psi0, row, speed, t_start)
    if flown_hits_timed_box(fp, row, speed, t_start, step=0.005):
        assert hit
    if hit:
        grown = row.copy()
        grown[:6] = _grown(row[:6], GROW)
        assert flown_hits_timed_box(fp, grown, speed, t_start, step=0.005)


def test_problem_with_moving_box_on_a_flown_arc():
    world = World(((-500, 500), (-500, 500), (0, 600)))
    start, goal = (0, 0, 50), (100, 0, 50)
    pr = Problem(world, start, goal, n_waypoints=0, turn_radius=20.0, start_heading=math.pi, speed=12.0)
    fp = pr.flown(pr.straight_line())
    t_mid = fp.pieces[0].length / 2 / 12.0
    q = fp.point_at(fp.pieces[0].length / 2)
    crossing = MovingBox(Box(q[0] - 1, q[1] - 1 - 60, 0, q[0] + 1, q[1] + 1 - 60, 100), (0.0, 10.0, 0.0), t0=t_mid - 6.0)
    moving = Problem(world, start, goal, n_waypoints=0, turn_radius=20.0, start_heading=math.pi, speed=12.0,
                     moving=(crossing,))
    assert pr.evaluate(pr.straight_line())[1][0] == 0.0
    assert moving.evaluate(moving.straight_line())[1][0] > 0.0
    late = MovingBox(crossing.box, crossing.velocity, t0=t_mid - 4.0)  # 20 m short when the UAV passes
    assert dataclass_replace(moving, moving=(late,)).evaluate(moving.straight_line())[1][0] == 0.0


def dataclass_replace(obj, **kw):
    import dataclasses

    return dataclasses.replace(obj, **kw)


def test_flyable_tube_contains_the_other_uavs_ball_at_every_instant():
    path = np.array([[0.0, 0, 50], [200, 0, 60], [200, 150, 40], [50, 150, 40]])
    r, speed, t0, half = 25.0, 12.0, 3.0, 20.0
    tube = flyable_tube(path, r, speed, t0, half, start_heading=2.0)
    fp = flyable_path(path, r, 2.0)
    for t in np.linspace(t0, t0 + fp.length / speed, 2000):
        p = flown_positions(fp, np.array([(t - t0) * speed]))[0]
        ok = False
        for b in tube:
            box = b.at(t)
            if box is not None and np.all(box.lo <= p - half + 1e-9) and np.all(p + half <= box.hi + 1e-9):
                ok = True
                break
        assert ok, t
    assert all(isinstance(b, TimedBox) for b in tube)


# -- the Problem -----------------------------------------------------------------------------


def _world():
    rng = np.random.default_rng(3)
    boxes = [Box.from_footprint(*rng.uniform(150, 850, 2), *rng.uniform(40, 120, 2), rng.uniform(100, 400)) for _ in range(12)]
    return World(((0, 1000), (0, 1000), (0, 600)), boxes)


def test_polyline_semantics_are_unchanged_bit_for_bit():
    world = _world()
    rng = np.random.default_rng(0)
    pr = Problem(world, (20, 20, 50), (980, 980, 80), n_waypoints=4, clearance=3.0)
    paths = pr.to_path(rng.uniform(0, 600, (500, 12)))
    c, v = pr.evaluate(paths)
    rc, rv, _ = evaluate_batch(paths, pr.inflated_boxes, world.lower, world.upper, 2.0, 0.5)
    assert np.array_equal(c, rc) and np.array_equal(v, rv)
    mb = MovingBox(Box(400, 400, 0, 450, 450, 300), (3.0, -2.0, 0.0))
    prm = Problem(world, (20, 20, 50), (980, 980, 80), n_waypoints=4, clearance=3.0, moving=(mb,), speed=12.0)
    cm, vm = prm.evaluate(paths)
    expected = rv + timed_violations(paths, prm.timed_boxes, speed=12.0)
    assert np.array_equal(vm, expected)
    assert pr.turn_radius is None and pr.describe()["turn_radius"] is None


def test_flown_model_through_the_problem():
    world = _world()
    rng = np.random.default_rng(1)
    pr = Problem(world, (20, 20, 50), (980, 980, 80), n_waypoints=4, clearance=3.0, turn_radius=18.0,
                 start_heading=0.3, speed=12.0)
    paths = pr.to_path(rng.uniform(0, 600, (300, 12)))
    c, v = pr.evaluate(paths)
    c2, v2, raw = pr.evaluate_full(paths)
    assert np.array_equal(c, c2) and np.array_equal(v, v2)
    assert np.all(np.isinf(c[v > 0])) and np.array_equal(c[v == 0], raw[v == 0])
    for i in range(0, 300, 10):
        fp = pr.flown(paths[i])
        assert raw[i] == pytest.approx(fp.cost(pr.cost), rel=1e-12)
        assert v[i] >= fp.violation - 1e-9
        # exact reference: a contact of the flown path with any grown box is never feasible
        if any(flown_hits_box(fp, b) for b in pr.inflated_boxes):
            assert v[i] > 0
    d = pr.describe()
    assert d["turn_radius"] == 18.0 and d["start_heading"] == 0.3


def test_polyline_feasible_paths_can_be_unflyable_and_vice_versa():
    world = World(((0, 1000), (0, 1000), (0, 600)), [Box(90, -50, 0, 95, 50, 100)])
    zig = np.array([[0.0, 0, 50], [100, 0, 50], [100, 10, 50], [0, 10, 50]])
    poly = Problem(world, zig[0], zig[-1], n_waypoints=2)
    flown = Problem(world, zig[0], zig[-1], n_waypoints=2, turn_radius=20.0)
    assert poly.evaluate(zig)[1][0] > 0  # the polyline crosses the wall
    assert flown.evaluate(zig)[1][0] > 0  # the flown path has no room for a hairpin
    corner = np.array([[0.0, 0, 50], [100, 60, 50], [200, 0, 50]])
    wall = World(((0, 1000), (-100, 1000), (0, 600)), [Box(95, 58, 0, 105, 70, 100)])  # the fillet peaks at y = 56.7
    assert Problem(wall, corner[0], corner[-1], n_waypoints=1).evaluate(corner)[1][0] > 0
    assert Problem(wall, corner[0], corner[-1], n_waypoints=1, turn_radius=20.0).evaluate(corner)[1][0] == 0.0


def test_max_turn_still_limits_the_waypoints_with_a_turn_radius():
    world = World(((0, 1000), (0, 1000), (0, 600)))
    path = np.array([[0.0, 0, 50], [300, 0, 50], [300, 300, 50]])
    base = Problem(world, path[0], path[-1], n_waypoints=1, turn_radius=20.0)
    limited = Problem(world, path[0], path[-1], n_waypoints=1, turn_radius=20.0, max_turn=math.radians(60))
    assert base.evaluate(path)[1][0] == 0.0 and limited.evaluate(path)[1][0] > 0


def test_problem_validation():
    world = World(((0, 1000), (0, 1000), (0, 600)))
    kw = dict(world=world, start=(10, 10, 10), goal=(900, 900, 10))
    with pytest.raises(ValueError, match="headroom"):
        Problem(**kw, turn_radius=14.0, speed=12.0)
    Problem(**kw, turn_radius=17.7, speed=12.0)
    Problem(**kw, turn_radius=5.0)  # no speed: no minimum to check against
    for bad in (0.0, -3.0, math.inf, math.nan, "20", True):
        with pytest.raises(ValueError, match="turn_radius"):
            Problem(**kw, turn_radius=bad)
    with pytest.raises(ValueError, match="requires turn_radius"):
        Problem(**kw, start_heading=0.5)
    with pytest.raises(ValueError, match="start_heading"):
        Problem(**kw, turn_radius=20.0, start_heading=math.inf)


def test_margin_constants_keep_false_contacts_under_a_tenth():
    from planners.flyable_kernel import ROUNDING_SLACK, SAGITTA

    assert SAGITTA < ARC_MARGIN - ROUNDING_SLACK
    assert ARC_MARGIN + SAGITTA < GROW
    # a chord is within its sagitta of the arc point at the same parameter
    for d in (0.05, 0.45, math.pi / 2):
        f = np.linspace(0, 1, 20001)
        arc = np.stack([np.cos(f * d), np.sin(f * d)], 1)
        chord = (1 - f)[:, None] * arc[0] + f[:, None] * arc[-1]
        assert np.linalg.norm(arc - chord, axis=1).max() <= (1 - math.cos(d / 2)) * (1 + 1e-9)
