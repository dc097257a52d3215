"""The last-resort fallback of a flyable mission: in an unavoidable situation without a held
fallback, a loiter checked with a narrower clearance (or clear of the obstacles alone,
intruding least on the other UAVs' plans) instead of a best-effort path known to collide."""

from __future__ import annotations

import numpy as np
import pytest

from experiments.mission import MissionConfig, MissionSettings, MissionSim, run_mission
from experiments.mission.obstacles import Threat, ThreatKind
from experiments.scenarios import from_dict, paper
from planners.flyable import flyable_path

R = 17.6


def scenario(uavs, popups=(), obstacles=(), bounds=((0, 1000), (0, 1000), (0, 600))):
    return from_dict({"name": "test", "bounds": [list(b) for b in bounds],
                      "uav": [{"start": list(s), "goal": list(g)} for s, g in uavs],
                      "popup": [dict(p) for p in popups], "obstacle": [dict(o) for o in obstacles]}, "test")


def corridor(gap: float, popups=(), x1: float = 400.0):
    """One UAV along y = 500 between two walls (x 40 to ``x1``, as tall as the world) whose
    faces are ``gap`` metres beyond either loiter circle of radius R."""
    side = 2 * R * 1.000001 + gap
    walls = [{"box": [40, 500 + side, 0, x1, 500 + side + 60, 600]}, {"box": [40, 500 - side - 60, 0, x1, 500 - side, 600]}]
    return scenario([((100, 500, 100), (950, 500, 100))], popups=popups, obstacles=walls)


def sim_of(sc, **kw):
    kw.setdefault("evaluation_rate", 2000.0)
    kw.setdefault("initial_budget_s", 1.0)
    return MissionSim(sc, "pso", seed=0, **kw)


def distance_to_boxes(path: np.ndarray, heading: float, boxes: np.ndarray) -> float:
    flown = flyable_path(path, R, heading).densify(0.25)
    d = np.maximum(0.0, np.maximum(boxes[None, :, :3] - flown[:, None], flown[:, None] - boxes[None, :, 3:]))
    return float(np.sqrt((d * d).sum(axis=2)).min())


def test_the_emergency_clearance_is_the_tracking_bound_and_one_step():
    sc = corridor(4.0)
    st = MissionSettings.resolve(MissionConfig(), sc)
    assert st.emergency_clearance == pytest.approx(st.tracking_bound + sc.speed * st.config.dt)
    assert 0.0 < st.emergency_clearance < st.config.standoff_m < st.fallback_clearance


def _last_resort(gap: float):
    sim = sim_of(corridor(gap))
    sim.step()
    u = sim.uavs[0]
    timing = {"t_collide": 1.0, "t_maneuver": 0.0, "budget_s": 0.0}
    threat = Threat(ThreatKind.POPUP, 0)
    return sim, u, sim.planning._last_resort(u, sim.uavs, sim.t, threat, "test", timing)


def test_a_loiter_only_the_emergency_clearance_admits_is_taken_and_flown_clear():
    # 4 m beside both circles: no fallback at 7.8 m, one at the emergency clearance (2.8 m)
    sim, u, events = _last_resort(4.0)
    st = sim.settings
    assert sim.planning.fallback_from(u, u.pos, float(u.follower.state[3]), sim.t, []) is None
    assert events and events[-1].kind.value == "fallback" and "clearance" in events[-1].detail
    p = u.pending[-1]
    assert p.fallback and p.basis.fallback and p.basis.clearance == pytest.approx(st.emergency_clearance)
    walls = sim.scenario.world.box_array
    room = distance_to_boxes(p.path, u.held.heading, walls)
    assert st.emergency_clearance - 0.1 <= room < st.fallback_clearance


def test_no_last_resort_when_not_even_the_emergency_clearance_fits():
    sim, u, events = _last_resort(1.0)
    assert events == [] and not any(p.fallback for p in u.pending)


def test_a_closed_corridor_is_loitered_in_not_flown_into():
    # the corridor (4 m beside a loiter) is closed ahead by a pop-up wall as tall as the world:
    # no replan and no fallback at the full clearances; the UAV loiters at the emergency one
    wall = {"box": [420, 0, 0, 460, 1000, 600], "t": 1.0}
    sc = corridor(4.0, popups=[wall], x1=460.0)
    # loiter_room off: with it the plan avoids the corridor before the pop-up closes it
    log = run_mission(sc, "pso", seed=0, evaluation_rate=2000.0, initial_budget_s=1.0, time_limit=60.0, loiter_room=False)
    s = log.summary
    ev = log.events
    assert s["collisions"] == 0 and s["status"] == "time_limit"
    assert ev["detail"].str.contains("last-resort").any()
    assert s["min_clearance_m"] > 0.0


@pytest.mark.slow
def test_seed_32_at_50000_per_second_loiters_instead_of_hitting_popup_3():
    # uav3, boxed in by pop-ups 1 and 3 and uav2's plan with no fallback held, flew
    # best-effort paths into pop-up 3 at 32.3 s; then a last-resort loiter saved it; now it
    # holds a loiter clear of the obstacles alone (uav2's plan takes the room) and flies it
    from experiments.mission_studies import STUDY_BASE  # the mission it was found in

    log = run_mission(paper(32), "pso-paper-params", seed=32, evaluation_rate=50000.0, initial_budget_s=10.0, **STUDY_BASE)
    s = log.summary
    assert s["clean"] and s["min_clearance_m"] >= 5.0 and s["no_fallback"] == 0
    assert log.events["detail"].str.contains("holds one clear of the obstacles").any()


def _alongside():
    """uav1 flies 40 m beside uav0 (lower index: uav1 respects its plan), a wall 1 m beyond
    uav1's right loiter circle: its left circle is taken by uav0's plan, its right one by
    the wall (closer than the emergency clearance)."""
    wall = {"box": [40, 0, 0, 600, 500 - 2 * R * 1.000001 - 1.0, 600]}
    sc = scenario([((100, 540, 100), (950, 540, 100)), ((100, 500, 100), (950, 500, 100))], obstacles=[wall])
    sim = sim_of(sc)
    sim.step()
    return sim, sim.uavs[1]


def test_against_an_obstacle_the_last_resort_may_intrude_on_another_uavs_plan():
    sim, u = _alongside()
    timing = {"t_collide": 1.0, "t_maneuver": 0.0, "budget_s": 0.0}
    st = sim.settings
    assert sim.planning.fallback_from(u, u.pos, float(u.follower.state[3]), sim.t, [], clearance=st.emergency_clearance) \
        is not None  # the left circle is free of the obstacles
    events = sim.planning._last_resort(u, sim.uavs, sim.t, Threat(ThreatKind.POPUP, 0), "test", timing)
    assert events and "other UAVs' plans intruded on" in events[-1].detail
    assert u.pending[-1].fallback and u.held.kind.side == 1  # left: away from the wall
    walls = sim.scenario.world.box_array
    assert distance_to_boxes(u.pending[-1].path, u.held.heading, walls) >= st.emergency_clearance - 0.1


def test_against_another_uavs_plan_the_last_resort_keeps_out_of_the_plans():
    sim, u = _alongside()
    timing = {"t_collide": 1.0, "t_maneuver": 0.0, "budget_s": 0.0}
    assert sim.planning._last_resort(u, sim.uavs, sim.t, Threat(ThreatKind.UAV_SHARED, 0), "test", timing) == []
