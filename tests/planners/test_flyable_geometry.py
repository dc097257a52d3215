"""The flown geometry (planners.flyable): fillets, the first turn, room, slope, altitude, cost."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planners import CostModel
from planners.cost import path_cost
from planners.flyable import DEFAULT_MAX_SLOPE, check_turn_radius, flyable_path, min_turn_radius


def _wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


def _check_continuity(fp, atol=1e-9):
    """Consecutive pieces share end points, and headings when every fillet has room
    (the flown curve is then C1 horizontally; a fillet without room degenerates) and
    both pieces are longer than 1 mm (a shorter one's direction is rounding)."""
    for a, b in zip(fp.pieces[:-1], fp.pieces[1:]):
        np.testing.assert_allclose(a.end, b.start, atol=atol)
        np.testing.assert_allclose(a.point_at(1.0), b.point_at(0.0), atol=atol)
        if a.length_h > 1e-3 and b.length_h > 1e-3 and fp.room_violation == 0:
            assert abs(_wrap(a.heading0 + a.sweep - b.heading0)) < 1e-9


def test_straight_line_is_one_line_with_the_polyline_cost():
    path = np.array([[0.0, 0, 10], [300, 400, 60]])
    fp = flyable_path(path, 20.0)
    assert len(fp.pieces) == 1 and not fp.pieces[0].is_arc
    assert fp.violation == 0.0
    assert fp.length == pytest.approx(np.linalg.norm(path[1] - path[0]))
    assert fp.cost(CostModel(2.0, 0.5)) == pytest.approx(path_cost(path, CostModel(2.0, 0.5)))


def test_collinear_waypoints_add_no_arc():
    fp = flyable_path(np.array([[0.0, 0, 0], [50, 0, 0], [100, 0, 0]]), 20.0)
    assert [p.is_arc for p in fp.pieces] == [False, False]
    assert fp.length == pytest.approx(100.0)


def test_ninety_degree_corner():
    r = 20.0
    fp = flyable_path(np.array([[0.0, 0, 0], [100, 0, 0], [100, 100, 0]]), r)
    kinds = [p.is_arc for p in fp.pieces]
    assert kinds == [False, True, True, False]
    line0, arc_a, arc_b, line1 = fp.pieces
    np.testing.assert_allclose(line0.end[:2], [80, 0])
    np.testing.assert_allclose(arc_b.end[:2], [100, 20])
    np.testing.assert_allclose(arc_a.center, [80, 20])
    assert arc_a.turn == 1 and arc_a.radius == r
    assert arc_a.length_h + arc_b.length_h == pytest.approx(r * math.pi / 2)
    assert arc_a.sweep + arc_b.sweep == pytest.approx(math.pi / 2)
    assert fp.length == pytest.approx(160 + r * math.pi / 2)
    # the arc stays at distance r from its centre and the middle is on the bisector
    pts = arc_a.point_at(np.linspace(0, 1, 9))
    np.testing.assert_allclose(np.hypot(pts[:, 0] - 80, pts[:, 1] - 20), r)
    np.testing.assert_allclose(arc_a.end[:2], [80 + r * math.sqrt(0.5), 20 - r * math.sqrt(0.5)])
    assert fp.violation == 0.0
    _check_continuity(fp)


def test_right_turn_has_negative_sweep():
    fp = flyable_path(np.array([[0.0, 0, 0], [100, 0, 0], [100, -100, 0]]), 20.0)
    arcs = [p for p in fp.pieces if p.is_arc]
    assert all(p.turn == -1 and p.sweep < 0 for p in arcs)
    np.testing.assert_allclose(arcs[0].center, [80, -20])


def test_start_reversal_of_180_degrees():
    r, dist = 20.0, 100.0
    fp = flyable_path(np.array([[0.0, 0, 50], [dist, 0, 50]]), r, start_heading=math.pi)
    first, line = fp.pieces
    assert first.is_arc and not line.is_arc
    expected = math.pi + 2 * math.atan(r / dist)  # round the circle, then the tangent to p1
    assert abs(first.sweep) == pytest.approx(expected)
    assert first.heading0 == pytest.approx(math.pi)
    # the tangent line points at the goal and the arc leaves the start heading west
    d = line.end[:2] - line.start[:2]
    assert _wrap(math.atan2(d[1], d[0]) - line.heading0) == pytest.approx(0.0, abs=1e-12)
    np.testing.assert_allclose(line.end, [dist, 0, 50])
    assert fp.length_h == pytest.approx(r * expected + dist)
    assert fp.violation == 0.0
    _check_continuity(fp)


def test_start_heading_straight_ahead_adds_no_turn():
    fp = flyable_path(np.array([[0.0, 0, 0], [100, 0, 0]]), 20.0, start_heading=0.0)
    assert len(fp.pieces) == 1 and not fp.pieces[0].is_arc


def test_start_turn_chooses_the_shorter_side():
    # heading north, target to the east: a right turn (clockwise) is shorter
    fp = flyable_path(np.array([[0.0, 0, 0], [100, 10, 0]]), 20.0, start_heading=math.pi / 2)
    assert fp.pieces[0].turn == -1


def test_start_target_inside_one_circle_forces_the_other_side():
    r = 20.0
    # heading north; (-5, 5) lies inside the left circle (centre (-20, 0)), so the UAV
    # loops clockwise around the right circle (centre (20, 0)) instead
    fp = flyable_path(np.array([[0.0, 0, 0], [-5, 5, 0]]), r, start_heading=math.pi / 2)
    first = fp.pieces[0]
    assert first.turn == -1 and abs(first.sweep) > math.pi
    np.testing.assert_allclose(first.center, [20, 0], atol=1e-12)
    assert fp.violation == 0.0
    _check_continuity(fp)
    # the two circles meet only at the start, so a target there has a zero-length tangent
    same = flyable_path(np.array([[0.0, 0, 0], [0, 0, 10]]), r, start_heading=1.0)
    assert same.start_violation == 0.0


def test_room_shortfall_is_measured_in_metres():
    r = 20.0
    fp = flyable_path(np.array([[0.0, 0, 0], [100, 0, 0], [100, 15, 0], [200, 15, 0]]), r)
    # two 90 degree turns need 20 + 20 m on the 15 m segment
    assert fp.room_violation == pytest.approx(25.0)
    _check_continuity(fp, atol=1e-8)
    # with room it is flyable
    assert flyable_path(np.array([[0.0, 0, 0], [100, 0, 0], [100, 45, 0], [200, 45, 0]]), r).room_violation == 0.0


def test_interior_reversal_is_never_flyable():
    fp = flyable_path(np.array([[0.0, 0, 0], [500, 0, 0], [0, 0, 0]]), 20.0)
    assert fp.room_violation > 0
    assert np.all(np.isfinite(fp.densify(0.05)))


def test_slope_limit():
    fp = flyable_path(np.array([[0.0, 0, 0], [100, 0, 100]]), 20.0)
    assert fp.slope_violation == pytest.approx(100 - 100 * DEFAULT_MAX_SLOPE)
    assert flyable_path(np.array([[0.0, 0, 0], [100, 0, 100]]), 20.0, max_slope=1.0).slope_violation == 0.0
    # a vertical segment is all excess
    assert flyable_path(np.array([[0.0, 0, 0], [0, 0, 30], [100, 0, 30]]), 20.0).slope_violation == pytest.approx(30.0)


def test_climbing_corner_altitude_is_linear_between_stations():
    r = 20.0
    path = np.array([[0.0, 0, 0], [100, 0, 10], [100, 100, 30]])
    fp = flyable_path(path, r)
    s1 = 80 + r * math.pi / 4  # the middle of the fillet is the station of P_1
    np.testing.assert_allclose(fp.stations, [[0, 0], [s1, 10], [2 * s1, 30]])
    line0, arc_a, arc_b, line1 = fp.pieces
    assert arc_a.z1 == pytest.approx(10.0)
    assert line0.z1 == pytest.approx(10 * 80 / s1)
    assert (arc_b.z1 - arc_b.z0) / arc_b.length_h == pytest.approx(20 / s1)
    cm = CostModel(2.0, 0.5)
    assert fp.cost(cm) == pytest.approx(math.hypot(s1, 10) + math.hypot(s1, 20) + 2 * 30)
    assert fp.length == pytest.approx(math.hypot(s1, 10) + math.hypot(s1, 20))
    _check_continuity(fp)


def test_point_at_and_sample_follow_the_pieces():
    fp = flyable_path(np.array([[0.0, 0, 0], [100, 0, 10], [100, 100, 30]]), 20.0, start_heading=-1.0)
    np.testing.assert_allclose(fp.point_at(0.0), [0, 0, 0])
    np.testing.assert_allclose(fp.point_at(fp.length), [100, 100, 30])
    pts = fp.sample(1.0)
    steps = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    assert steps.max() <= 1.0 + 1e-9 and steps.sum() == pytest.approx(fp.length, rel=1e-4)


def test_validation():
    with pytest.raises(ValueError, match="turn_radius"):
        flyable_path(np.zeros((2, 3)), 0.0)
    with pytest.raises(ValueError, match="turn_radius"):
        flyable_path(np.zeros((2, 3)), math.inf)
    with pytest.raises(ValueError, match="start_heading"):
        flyable_path(np.zeros((2, 3)), 20.0, start_heading=math.nan)
    with pytest.raises(ValueError, match="headroom"):
        check_turn_radius(14.0, speed=12.0)
    assert min_turn_radius(12.0) == pytest.approx(14.68, abs=0.01)
    assert check_turn_radius(17.7, speed=12.0) == 17.7


coord = st.floats(-300, 300, allow_nan=False)


@settings(max_examples=150, deadline=None)
@given(
    st.lists(st.tuples(coord, coord, st.floats(0, 100)), min_size=2, max_size=6),
    st.floats(5, 60),
    st.one_of(st.none(), st.floats(-math.pi, math.pi)),
)
def test_any_path_is_continuous_and_densify_is_within_tolerance(pts, r, psi0):
    path = np.array(pts)
    fp = flyable_path(path, r, start_heading=psi0)
    _check_continuity(fp, atol=1e-6)
    np.testing.assert_allclose(fp.pieces[-1].end, path[-1], atol=1e-6)
    np.testing.assert_allclose(fp.pieces[0].start, path[0], atol=1e-9)
    assert fp.length >= np.linalg.norm(path[-1] - path[0]) - 1e-6
    tol = 0.05
    poly = fp.densify(tol)
    for p in fp.pieces:
        if not p.is_arc:
            continue
        dense = p.point_at(np.linspace(0, 1, 50))
        # distance of every curve point to the densified polyline (horizontal)
        a, b = poly[:-1, :2], poly[1:, :2]
        ab = b - a
        den = np.maximum((ab * ab).sum(1), 1e-300)
        for q in dense[:, :2]:
            f = np.clip(((q - a) * ab).sum(1) / den, 0, 1)
            dist = np.hypot(*(a + f[:, None] * ab - q).T).min()
            assert dist <= tol + 1e-9
