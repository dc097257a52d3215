"""The tracker of the rounded geometry (``turn_radius=R``): the bound, the first turn, replanning."""

from __future__ import annotations

import math

import numpy as np
import pytest

from guidance import Gains, PathFollower, UAVParams, follow
from guidance.tracking import Track, geometry_distance
from guidance.tuning import default_turn_radius, evaluate_tracking, flyable_corner_set
from planners.flyable import flyable_path

P = UAVParams()
R = default_turn_radius(P)


def test_turn_radius_is_the_headroom_over_the_minimum():
    assert R == pytest.approx(1.2 * 14.68, abs=0.01)


@pytest.mark.parametrize("dt", [0.1, 0.05])
def test_worst_deviation_from_the_geometry_on_the_corner_set_is_within_2_m(dt):
    per = evaluate_tracking([Gains()], P, turn_radius=R, dt=dt)
    names = set(per["case"])
    assert {"turn 30 deg", "turn 150 deg", "first turn 180 deg", "turn 90 deg, level to descent 20 deg",
            "climb to level 20 deg"} <= names
    assert per["reached"].all()
    assert per["max_dev"].max() <= 2.0, per[["case", "max_dev"]].to_string()
    # level turns are flown on the arc itself: the curvature is fed forward at the tangent points
    level_turns = per[per["case"].str.startswith(("turn", "right turn")) & ~per["case"].str.contains(",")]
    assert level_turns["max_dev"].max() < 0.05


def test_the_polyline_law_on_the_same_corner_deviates_far_more():
    """The contrast with today's law (10 m at 120 deg): the bound is the tracker's doing."""
    case = next(c for c in flyable_corner_set(P) if c.name == "turn 120 deg")
    x0 = case.start_state
    geo = flyable_path(case.waypoints, R, float(x0[3]))
    poly = follow(case.waypoints, dt=0.1, heading=float(x0[3]), pitch=float(x0[4]))
    assert geometry_distance(geo, poly.positions, overrun=2.4).max() > 5.0


def test_first_turn_of_180_deg_from_the_start_heading():
    w = np.array([[0.0, 0.0, 200.0], [150.0, 0.0, 200.0], [150.0, 300.0, 200.0]])
    tr = follow(w, dt=0.1, heading=math.pi, turn_radius=R)
    geo = flyable_path(w, R, math.pi)
    first = geo.pieces[0]
    assert first.is_arc and abs(first.sweep) >= math.pi - 1e-9
    assert tr.reached
    assert geometry_distance(geo, tr.positions, overrun=2.4).max() <= 2.0
    # it turned around: the heading went through the reversal and ends on the last leg's course
    assert abs(math.remainder(tr.states[-1, 3] - math.pi / 2, 2 * math.pi)) < math.radians(1.0)
    assert tr.positions[:, 0].min() < -0.99 * R  # the reversal is flown behind the start, on the circle


def test_pieces_switch_at_the_tangent_points():
    w = np.array([[0.0, 0.0, 100.0], [200.0, 0.0, 100.0], [200.0, 200.0, 100.0]])
    f = PathFollower(w, Gains(), P, [0.0, 0.0, 100.0, 0.0, 0.0], turn_radius=R)
    seen = []
    while not f.done:
        before = f.track.piece
        f.step(0.1)
        if f.track.piece != before:
            seen.append((f.track.piece, f.state[:3].copy()))
    ends = [p.start for p in f.track.geometry.pieces[1:]]
    assert len(seen) == len(ends)
    for (_, pos), tangent_point in zip(seen, ends):
        assert np.linalg.norm(pos - tangent_point) <= P.V * 0.1 + 0.05  # within one step past the point


def test_set_path_mid_flight_starts_the_new_geometry_from_the_current_heading():
    w = np.array([[0.0, 0.0, 100.0], [400.0, 0.0, 100.0], [400.0, 300.0, 120.0]])
    f = PathFollower(w, Gains(), P, [0.0, 0.0, 100.0, 0.0, 0.0], turn_radius=R)
    for _ in range(150):
        f.step(0.1)
    here = f.state.copy()
    new = np.array([here[:3], here[:3] + [-100.0, 150.0, 0.0], here[:3] + [-300.0, 150.0, 10.0]])
    f.set_path(new)  # the new path starts behind-left: a turn of more than 90 deg first
    assert f.track.geometry.start_heading == pytest.approx(here[3], abs=0.0)
    assert f.track.geometry.pieces[0].is_arc and f.track.geometry.pieces[0].heading0 == pytest.approx(here[3])
    assert f.index == 1 and not f.done
    pts = [f.state[:3].copy()]
    while not f.done and f.t < 200:
        f.step(0.1)
        pts.append(f.state[:3].copy())
    assert f.done
    assert geometry_distance(f.track.geometry, np.array(pts), overrun=2.4).max() <= 2.0


def test_a_copied_follower_with_a_track_flies_on_alone():
    import copy

    w = np.array([[0.0, 0.0, 100.0], [300.0, 0.0, 100.0], [300.0, 300.0, 100.0]])
    f = PathFollower(w, turn_radius=R)
    for _ in range(200):
        f.step(0.1)
    g = copy.deepcopy(f)
    for _ in range(100):
        g.step(0.1)
    assert not np.array_equal(f.state, g.state) and f.track.piece <= g.track.piece


def test_tracker_limits_and_refusals():
    with pytest.raises(ValueError, match="minimum turn radius"):
        PathFollower([[0, 0, 0], [100, 0, 0]], turn_radius=10.0)
    from guidance.laws import PurePursuit

    with pytest.raises(ValueError, match="polylines only"):
        PathFollower([[0, 0, 0], [100, 0, 0]], law=PurePursuit(), turn_radius=R)
    tr = follow([[0, 0, 100], [200, 0, 150], [200, 200, 100], [0, 100, 120]], dt=0.1, turn_radius=R)
    assert np.abs(tr.controls[:, 0]).max() <= P.max_bank + 1e-12
    assert P.eta_min - 1e-12 <= tr.controls[:, 1].min() and tr.controls[:, 1].max() <= P.eta_max + 1e-12
    assert np.abs(tr.states[:, 4]).max() <= P.max_climb + 1e-9


def test_track_index_names_the_waypoint_flown_to():
    w = np.array([[0.0, 0.0, 100.0], [200.0, 0.0, 100.0], [200.0, 200.0, 100.0], [0.0, 200.0, 100.0]])
    t = Track(w, R, 0.0, P)
    idx = [p.index for p in t.pieces]
    assert idx == sorted(idx) and idx[0] == 1 and idx[-1] == 3


def test_the_tracker_functions_give_the_same_numbers_on_floats_and_on_arrays():
    """One implementation for one UAV (math) and a batch (numpy)."""
    from guidance import kernel
    from guidance.tracking import arc_errors, kink_terms, line_errors, track_accelerations

    rng = np.random.default_rng(3)
    n = 50
    x, y, z = rng.normal(0, 30, (3, n))
    psi, theta = rng.uniform(-3, 3, n), rng.uniform(-0.6, 0.6, n)
    turn = rng.choice([-1.0, 1.0], n)
    ks, dm, hw = rng.normal(0, 5, n), rng.normal(0, 0.3, n), rng.uniform(0, 10, n)
    batch = [
        line_errors(kernel.NP, x, y, 1.0, 2.0, 0.6, 0.8),
        arc_errors(kernel.NP, x, y, 3.0, -2.0, 17.6, turn, 0.3),
        kink_terms(kernel.NP, x, ks, dm, hw),
        track_accelerations(kernel.NP, z, psi, theta, 0.2, y, turn / 17.6, 1.0, dm, dm / 10, 10.0, 10.0, 0.5, 0.5, 1.0, 12.0),
    ]
    for i in range(n):
        one = [
            line_errors(kernel.PY, x[i], y[i], 1.0, 2.0, 0.6, 0.8),
            arc_errors(kernel.PY, x[i], y[i], 3.0, -2.0, 17.6, turn[i], 0.3),
            kink_terms(kernel.PY, x[i], ks[i], dm[i], hw[i]),
            track_accelerations(kernel.PY, z[i], psi[i], theta[i], 0.2, y[i], turn[i] / 17.6, 1.0, dm[i], dm[i] / 10,
                                10.0, 10.0, 0.5, 0.5, 1.0, 12.0),
        ]
        for b, o in zip(batch, one):
            np.testing.assert_allclose([v[i] for v in b], o, rtol=1e-12, atol=1e-12)
