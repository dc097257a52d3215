"""Path following: Fig. 3 per the contract, the stepping API, switching, deviations, batch engine."""

from __future__ import annotations

import math

import numpy as np
import pytest

from guidance import Gains, PathFollower, UAVParams, follow, path_deviation, polyline_distance, simulate_batch
from guidance.law import PursuitLOS
from guidance.tuning import fig3


def test_fig3_contract_and_paper_claims():
    traj = follow([[0, 0, 0], [200, 200, 200]], speed=12.0, gains=Gains(K1=10.0, K2=10.0), dt=0.02, heading=0.0, pitch=0.0)
    f = traj.to_frame()
    assert list(f.columns) == ["t", "x", "y", "z", "psi", "theta", "phi", "eta"]
    assert traj.reached
    np.testing.assert_allclose(np.diff(f["t"]), 0.02)
    dist = polyline_distance(traj.waypoints, traj.positions)
    after = f["t"].to_numpy() >= 8.0
    assert dist[after].max() < 1.0  # "settles along the path in less than 8 seconds"
    assert f["psi"].iloc[-1] == pytest.approx(math.pi / 4, abs=math.radians(0.1))
    assert f["theta"].iloc[-1] == pytest.approx(math.atan2(200, math.hypot(200, 200)), abs=math.radians(0.1))
    assert f["eta"].iloc[-1] == pytest.approx(1.0, abs=1e-3)
    # it ends at the waypoint (within the acceptance radius)
    assert np.linalg.norm(traj.positions[-1] - [200, 200, 200]) <= UAVParams().min_turn_radius + 1e-6
    _, m = fig3()
    assert m["settling_time"] < 8.0 and abs(m["final_eta"] - 1) < 1e-3


def test_inputs_respect_the_limits_along_the_way():
    p = UAVParams()
    traj = follow([[0, 0, 100], [300, 0, 100], [300, -300, 100], [0, 0, 100]], dt=0.05)
    assert traj.reached
    assert np.abs(traj.controls[:, 0]).max() <= p.max_bank + 1e-12
    assert traj.controls[:, 1].min() >= p.eta_min - 1e-12 and traj.controls[:, 1].max() <= p.eta_max + 1e-12
    assert traj.states[:, 4].max() <= p.max_climb + 1e-9


def test_path_follower_steps_switches_and_finishes():
    w = np.array([[0, 0, 100], [200, 0, 100], [200, 200, 100]], float)
    f = PathFollower(w)
    np.testing.assert_allclose(f.state, [0, 0, 100, 0, 0])  # aligned with the first segment
    assert f.index == 1 and not f.done
    seen = {1}
    for _ in range(5000):
        s, u = f.step(0.05)
        assert s.shape == (5,) and u.shape == (2,)
        seen.add(f.index)
        if f.done:
            break
    assert f.done and seen == {1, 2}
    s_done = f.state.copy()
    s2, _ = f.step(0.05)
    np.testing.assert_array_equal(s2, s_done)  # no motion once done


def test_set_path_mid_flight_continues_from_the_current_state():
    f = PathFollower([[0, 0, 100], [1000, 0, 100]])
    for _ in range(200):
        f.step(0.05)
    here = f.state.copy()
    new = np.array([here[:3], here[:3] + [0, 300, 0], here[:3] + [300, 300, 0]])
    f.set_path(new)
    np.testing.assert_array_equal(f.state, here)
    assert f.index == 1 and not f.done
    for _ in range(3000):
        f.step(0.05)
        if f.done:
            break
    assert f.done
    assert np.linalg.norm(f.state[:3] - new[-1]) < 20.0


def test_switch_by_passing_the_plane_when_the_sphere_is_missed():
    # start 60 m to the side of a short first segment with a 2 m acceptance sphere: the sphere
    # is missed, the plane rule switches anyway, and the UAV still finishes.
    w = np.array([[0, 0, 100], [30, 0, 100], [400, 0, 100]], float)
    g = Gains(switch_radius=2.0)
    f = PathFollower(w, g, UAVParams(), [0, 60, 100, 0, 0])
    idx = []
    while not f.done and f.t < 100:
        f.step(0.05)
        idx.append((f.index, np.linalg.norm(f.state[:3] - w[1])))
    first_switch = next(d for i, d in idx if i == 2)
    assert first_switch > g.switch_radius  # switched by the plane rule, outside the sphere
    assert f.done


def test_polyline_distance_and_path_deviation():
    w = [[0, 0, 0], [10, 0, 0], [10, 10, 0]]
    pts = [[5, 3, 0], [12, 5, 0], [-4, 0, 3], [10, 10, 0]]
    np.testing.assert_allclose(polyline_distance(w, pts), [3, 2, 5, 0])
    assert path_deviation(w, np.array(pts)) == pytest.approx(5.0)


def test_batch_engine_equals_path_follower():
    w = np.array([[0, 0, 100], [150, 0, 100], [150 + 150 * math.cos(1.2), 150 * math.sin(1.2), 100]])
    tr = follow(w, dt=0.05, heading=0.0, pitch=0.0, t_max=80.0)
    res = simulate_batch(w[None], PursuitLOS(Gains()), UAVParams(), np.array([[0, 0, 100, 0, 0.0]]), dt=0.05, t_max=80.0)
    bt = res.trajectory(0)
    assert len(bt.t) == len(tr.t)
    np.testing.assert_allclose(bt.states, tr.states, atol=1e-9)
    np.testing.assert_allclose(bt.controls, tr.controls, atol=1e-9)


@pytest.mark.parametrize(
    "kw, word",
    [({"waypoints": [[0, 0, 0]]}, "waypoints"), ({"waypoints": [[0, 0], [1, 1]]}, "waypoints"), ({"dt": 0.0}, "dt"),
     ({"t_max": -1.0}, "t_max"), ({"waypoints": [[0, 0, 0], [1, float("nan"), 0]]}, "finite")],
)
def test_follow_rejects_bad_input(kw, word):
    args = {"waypoints": [[0, 0, 0], [100, 0, 0]], **kw}
    with pytest.raises(ValueError, match=word):
        follow(**args)


def test_repeated_waypoints_are_skipped():
    w = [[0, 0, 100], [200, 0, 100], [200, 0, 100], [200, 0, 100], [400, 0, 100]]
    tr = follow(w, dt=0.05)
    assert tr.reached
    assert path_deviation(w, tr) < 1e-6
    f = PathFollower(w, state=[150, 0, 100, 0, 0])
    for _ in range(100):
        f.step(0.05)
    assert f.index == 4  # jumped over both copies of waypoint 1
