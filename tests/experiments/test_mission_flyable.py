"""The flyable mission (MissionConfig.flyable): plans with the turn radius and the heading,
the tracker flying them, the derived clearance, and the fallback loiter."""

from __future__ import annotations

import math

import numpy as np
import pytest

from experiments.mission import MissionConfig, MissionSettings, MissionSim, check_trajectories, run_mission
from experiments.mission.config import flyable_clearance, tracking_bound
from experiments.mission.fallback import loiter_path
from experiments.mission.obstacles import Threat, ThreatKind
from experiments.scenarios import from_dict
from guidance import Gains, UAVParams
from planners.flyable import flyable_path, min_turn_radius

RATE = 2000.0


def scenario(uavs, popups=(), obstacles=()):
    return from_dict({"name": "test", "bounds": [[0, 1000], [0, 1000], [0, 600]],
                      "uav": [{"start": list(s), "goal": list(g)} for s, g in uavs],
                      "popup": [dict(p) for p in popups], "obstacle": [dict(o) for o in obstacles]}, "test")


def fly(sc, **kw):
    kw.setdefault("evaluation_rate", RATE)
    kw.setdefault("initial_budget_s", 1.0)
    kw.setdefault("flyable", True)
    return run_mission(sc, "pso", seed=kw.pop("seed", 0), **kw)


def test_flyable_settings_derive_radius_clearance_and_slope():
    sc = scenario([((50, 500, 100), (950, 500, 100))])
    st = MissionSettings.resolve(MissionConfig(flyable=True), sc)
    assert st.turn_radius == pytest.approx(1.2 * min_turn_radius(12.0))
    bound = tracking_bound(Gains(), UAVParams(V=12.0), st.turn_radius)
    assert 0 < bound < 2.0 and st.tracking_bound == bound
    # standoff 5 m + tracking bound + one step (V dt) + sensing margin 0.5 m, well under a turn radius
    assert st.clearance == pytest.approx(5.0 + bound + 12.0 * 0.1 + 0.5)
    assert st.clearance < min_turn_radius(12.0)
    assert st.max_slope == pytest.approx(math.tan(math.radians(20.0)))
    assert MissionConfig().flyable  # the default
    legacy = MissionSettings.resolve(MissionConfig(flyable=False), sc)
    assert legacy.turn_radius is None and legacy.clearance == pytest.approx(min_turn_radius(12.0))
    assert flyable_clearance(Gains(), UAVParams(V=12.0), st.turn_radius, dt=0.1, sensing_margin=0.0, standoff=0.0,
                             scenario_clearance=20.0) == 20.0
    with pytest.raises(ValueError):
        MissionConfig(turn_radius_factor=0.9)


def test_flyable_mission_plans_with_the_radius_and_flies_clear_inside_the_bounds():
    sc = scenario([((50, 500, 100), (950, 500, 100))], popups=[{"x": 400, "y": 500, "w": 60, "l": 80, "h": 450, "t": 10.0}])
    sim = MissionSim(sc, "pso", seed=0, evaluation_rate=RATE, initial_budget_s=1.0, flyable=True)
    u = sim.uavs[0]
    assert u.follower.turn_radius == sim.settings.turn_radius
    while not sim.finished:
        sim.step()
    log = sim.log()
    s = log.summary
    assert s["status"] == "completed" and s["collisions"] == 0
    assert len(log.events[log.events["kind"] == "replan"]) >= 1
    assert check_trajectories(sc, log.trajectories).empty
    # the flown clearance keeps the standoff minus nothing the derivation did not budget for
    assert s["min_clearance_m"] >= 5.0
    xyz = log.trajectories[["x", "y", "z"]].to_numpy()
    assert (xyz >= sc.world.lower).all() and (xyz <= sc.world.upper).all()


def test_a_replan_from_a_heading_pointing_away_from_the_goal_is_flown_within_the_tracking_bound():
    sc = scenario([((100, 500, 100), (900, 500, 100))])
    sim = MissionSim(sc, "pso", seed=0, evaluation_rate=RATE, initial_budget_s=1.0, flyable=True)
    sim.step()
    u = sim.uavs[0]
    s = u.follower.state.copy()
    s[3] = math.pi  # heading west, the goal is east
    u.follower.state = s
    u.follower.set_path(u.path)
    ev = sim.planning.replan(u, sim.uavs, sim.t, 20.0, 2.0, Threat(ThreatKind.FLIGHT))
    assert [e.kind.value for e in ev] == ["replan"], ev
    pend = u.pending[0]
    # the planned flown geometry starts with a reversal from the heading at the maneuver point
    assert pend.flown is not None and (pend.flown[3:, 0] > pend.flown[0, 0]).any()
    assert pend.flown[1, 0] < pend.flown[0, 0]  # it first flies on westward, turning
    while not sim.finished:
        sim.step()
    log = sim.log()
    assert log.summary["status"] == "completed"
    tr = log.trajectories
    pts = tr[(tr["t"] >= pend.t_apply - 1e-9)][["x", "y", "z"]].to_numpy()
    from guidance.following import polyline_distance

    # flown within the tracking bound (plus the chords' 0.25 m and one step) of the geometry
    assert len(pts) > 10
    assert float(polyline_distance(pend.flown, pts).max()) <= sim.settings.tracking_bound + 0.25 + 1.2


def test_a_popup_wall_that_leaves_no_replan_the_uav_flies_its_fallback_and_never_enters_it():
    # a wall across the whole world (every replan infeasible), appearing ahead of the UAV
    wall = {"x": 420, "y": 500, "w": 40, "l": 1000, "h": 600, "t": 8.0}
    sc = scenario([((50, 500, 100), (950, 500, 100))], popups=[wall])
    log = fly(sc, time_limit=90.0)
    ev = log.events
    assert (ev["kind"] == "fallback").sum() >= 1, ev.to_string()
    assert log.summary["collisions"] == 0 and log.summary["status"] == "time_limit"
    assert check_trajectories(sc, log.trajectories).empty
    assert log.summary["min_clearance_m"] > 0.0
    # it kept replanning from the fallback
    assert ev["detail"].str.contains("resume from the fallback").any()
    # without the fallback (the polyline mission) the same UAV flies into the wall
    legacy = fly(sc, time_limit=90.0, flyable=False)
    assert legacy.summary["collisions"] == 1


def test_loiter_path_is_a_circle_of_radius_r_in_the_flyable_model():
    R = 17.6
    p = np.array([100.0, 200.0, 50.0])
    path = loiter_path(p, 0.3, R, -1, 2)
    g = flyable_path(path, R, 0.3)
    assert g.violation == 0.0
    pts = g.densify(0.01)
    centre = p[:2] + R * np.array([math.sin(0.3), -math.cos(0.3)])
    assert np.allclose(np.linalg.norm(pts[:, :2] - centre, axis=1), R, atol=0.05)
    assert np.allclose(pts[:, 2], 50.0)
    assert g.length == pytest.approx(2 * 2 * math.pi * R, rel=1e-3)


def test_a_popup_appearing_closer_than_2r_plus_clearance_is_a_forced_unavoidable_situation():
    # the pop-up appears about 20 m ahead of the UAV (t = 10 s: the UAV is near x = 170)
    sc = scenario([((50, 500, 100), (950, 500, 100))], popups=[{"x": 210, "y": 500, "w": 40, "l": 120, "h": 450, "t": 10.0}])
    log = fly(sc, time_limit=30.0)
    ev = log.events
    un = ev[ev["kind"] == "unavoidable"]
    assert len(un) >= 1 and un["detail"].str.contains("forced: it appeared").all(), un["detail"].tolist()
    s = log.summary
    assert s["unavoidable_forced"] == len(un) and s["unavoidable_defects"] == 0


def test_an_unavoidable_situation_with_an_obstacle_sensed_far_away_is_a_defect_with_its_reason():
    sc = scenario([((50, 500, 100), (950, 500, 100))], popups=[{"x": 400, "y": 500, "w": 60, "l": 80, "h": 450, "t": 10.0}])
    sim = MissionSim(sc, "pso", seed=0, evaluation_rate=RATE, initial_budget_s=1.0, flyable=True)
    u = sim.uavs[0]
    threat = Threat(ThreatKind.POPUP, 0)
    u.first_seen[threat] = 99.0
    text = sim.planning._classify(u, threat)
    assert text.startswith("defect: sensed 99.0 m away") and u.defects == 1 and u.forced == 0
    assert sim.planning._classify(u, Threat(ThreatKind.FLIGHT)).startswith("defect: the guidance's flight")
    legacy = run_mission(sc, "pso", seed=0, evaluation_rate=RATE, initial_budget_s=1.0, flyable=False)
    assert legacy.summary["unavoidable_forced"] is None  # the polyline mission does not classify


def test_an_obstacle_right_in_front_of_the_base_launches_the_uav_along_its_plan():
    # 12 m from the base to the inflated face: no turn of radius R from the heading toward the goal avoids it
    wall = {"x": 90, "y": 500, "w": 40, "l": 100, "h": 450}
    sc = scenario([((50, 500, 100), (950, 500, 100))], obstacles=[wall])
    log = fly(sc, initial_budget_s=5.0)
    plan = log.events[log.events["kind"] == "plan"]["detail"].iloc[0]
    assert "launched along the first segment" in plan
    assert log.summary["status"] == "completed" and log.summary["collisions"] == 0
    assert check_trajectories(sc, log.trajectories).empty
