"""``MissionConfig(give_way=True)``: a UAV whose only room for a fallback on the flight
ahead is taken by another UAV's plan (not by the obstacles) flies its held fallback and
lets it pass, instead of flying on to a fallback beyond the sensed region."""

from __future__ import annotations

import pytest

from experiments.mission import run_mission
from experiments.scenarios import from_dict

RATE = 2000.0
GIVES_WAY = "gives way"


def _beside_a_wall(second_wall: bool = False):
    """uav1 flies east 40 m beside uav0 (which has priority) with a 170 m wall on its other
    side, tall to the top of the bounds: beside the wall neither loiter circle of uav1 fits,
    its left one only because of uav0's plan. ``second_wall``: a wall instead of uav0."""
    walls = [{"box": [250, 0, 0, 420, 35, 300]}]
    uavs = [{"start": [50, 100, 60], "goal": [950, 100, 60]}, {"start": [50, 60, 60], "goal": [950, 60, 60]}]
    if second_wall:
        walls.append({"box": [250, 85, 0, 420, 400, 300]})
        uavs = uavs[1:]
    return from_dict({"name": "beside-a-wall", "bounds": [[0, 1000], [0, 400], [0, 300]], "uav": uavs,
                      "obstacle": walls}, "test")


def _fly(sc, give_way: bool):
    # loiter_room off: the scene is built for paths along the wall, which it steers away from
    return run_mission(sc, "pso", seed=0, evaluation_rate=RATE, initial_budget_s=1.0, give_way=give_way,
                       loiter_room=False)


def _gave_way(log, uav: int) -> bool:
    ev = log.events
    return bool(((ev["uav"] == uav) & (ev["kind"] == "fallback") & ev["detail"].str.contains(GIVES_WAY)).any())


@pytest.mark.slow
def test_a_uav_gives_way_to_the_uav_that_takes_its_room_and_gets_home():
    sc = _beside_a_wall()
    log = _fly(sc, give_way=True)
    s = log.summary
    assert _gave_way(log, 1) and not _gave_way(log, 0)
    assert s["clean"] and s["collisions"] == 0 and s["min_separation_m"] >= sc.separation
    assert s["give_way"] is True
    # off (the default) the same mission flies on beside uav0
    assert not _gave_way(_fly(sc, give_way=False), 1)


@pytest.mark.slow
def test_no_uav_gives_way_to_obstacles():
    log = _fly(_beside_a_wall(second_wall=True), give_way=True)
    assert not _gave_way(log, 0)


@pytest.mark.parametrize("flown", [False, True])
def test_base_flown_tubes_plans_at_the_base_around_the_plan_the_flight_checks_see(flown):
    from experiments.mission import MissionSim
    from experiments.mission.conflicts import other_uavs

    sim = MissionSim(_beside_a_wall(), "pso", seed=0, evaluation_rate=RATE, initial_budget_s=0.2, base_flown_tubes=flown)
    u = sim.uavs[1]

    def boxes(initial):
        return [h.timed.box.as_array().round(6).tolist() for h in other_uavs(u, sim.uavs, 0.0, sim.scenario, sim.settings, initial=initial)]

    # at t = 0 the in-flight checks see uav0's flown plan; with the switch the base plan saw the same tube
    assert (boxes(True) == boxes(False)) is flown


# -- improve_flight ---------------------------------------------------------------------------


def test_improve_flight_replans_only_a_flight_under_the_standoff():
    from experiments.mission import MissionSim
    from experiments.scenarios import paper

    on = MissionSim(paper(0), "pso", seed=0, evaluation_rate=500.0, initial_budget_s=0.2)  # on by default
    off = MissionSim(paper(0), "pso", seed=0, evaluation_rate=500.0, initial_budget_s=0.2, improve_flight=False)
    on.step()
    off.step()
    u, v = on.uavs[0], off.uavs[0]
    assert u.flight_margin >= on.settings.good_flight  # adopted clear: nothing to improve
    assert not on._improves(u)
    u.flight_margin = v.flight_margin = on.settings.good_flight - 1.0
    assert on._improves(u) and not off._improves(v)
    u.on_fallback = True
    assert not on._improves(u)


@pytest.mark.slow
def test_improve_flight_takes_seed_31_at_50000_per_second_over_the_standoff():
    # its replan for pop-up 2 found only a path at half the clearance, flown 4.53 m from it (the
    # mission without shared sensing: with it, the default, uav0 is told of pop-up 2 earlier)
    from experiments.mission import run_mission
    from experiments.mission_studies import STUDY_BASE  # the mission it was found in
    from experiments.scenarios import paper

    log = run_mission(paper(31), "pso-paper-params", seed=31, evaluation_rate=50000.0, initial_budget_s=10.0,
                      **{**STUDY_BASE, "share_sensing": False})
    s = log.summary
    assert s["clean"] and s["improve_flight"] and s["min_clearance_m"] >= 5.0
    assert log.events["detail"].str.startswith("improve:").any()
