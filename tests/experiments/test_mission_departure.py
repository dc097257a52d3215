"""A UAV with no feasible path at the base waits there and departs later (flyable missions).

Seed 61 of the paper's mission at 5000 evaluations per simulated second crowds the base:
uav1 and uav3 find no feasible path at t = 0, from their heading or lined up with their
plans (measured with the code before the delayed departure: they were launched along the
first segment of an infeasible plan). Each now plans at the base for a later departure.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from experiments.mission import MissionConfig, MissionSim, UAVStatus
from experiments.mission.conflicts import other_uavs
from experiments.mission.obstacles import ThreatKind
from experiments.mission.planning import DEPARTURE_STEP_S
from experiments.mission_studies import BASE_PLANNER, STUDY_BASE
from experiments.scenarios import paper

SEED = 61
# the mission of the stored studies, where seed 61 was found to crowd the base
KW = dict(evaluation_rate=5000.0, initial_budget_s=10.0, **STUDY_BASE)


@pytest.fixture(scope="module")
def crowded() -> MissionSim:
    return MissionSim(paper(SEED), BASE_PLANNER, seed=SEED, **KW)


def _waiting(sim: MissionSim) -> list[int]:
    return [u.idx for u in sim.uavs if u.waiting]


def test_a_uav_without_a_feasible_path_at_the_base_waits_for_a_later_departure(crowded):
    waiting = _waiting(crowded)
    assert waiting, "seed 61 no longer crowds the base: pick another seed"
    for k in waiting:
        u = crowded.uavs[k]
        assert u.depart_t >= DEPARTURE_STEP_S and u.depart_t % DEPARTURE_STEP_S == 0
        assert u.depart_t <= crowded.config.max_departure_delay_s
        plan = [e for e in crowded._events if e.uav == k and e.kind.value == "plan"][0]
        assert "waits at the base" in plan.detail and math.isfinite(plan.cost)  # a feasible plan


def test_lower_priority_uavs_plan_around_its_tube_from_its_departure(crowded):
    k = _waiting(crowded)[0]
    late = crowded.uavs[-1]
    at_base = [h for h in other_uavs(late, crowded.uavs, 0.0, crowded.scenario, crowded.settings, initial=True)
               if h.threat.index == k]
    assert at_base and all(h.threat.kind is ThreatKind.UAV_PLAN for h in at_base)
    assert min(h.timed.t_on for h in at_base) == pytest.approx(crowded.uavs[k].depart_t)


def test_it_is_out_of_the_airspace_until_it_departs(crowded):
    sim = MissionSim(paper(SEED), BASE_PLANNER, seed=SEED, **KW)
    k = _waiting(sim)[0]
    u = sim.uavs[k]
    departed = []
    while sim.t < u.depart_t + 1.0:
        departed += [e for e in sim.step() if e.kind.value == "departure" and e.uav == k]
        if sim.t < u.depart_t - 1e-9:
            assert u.status is UAVStatus.WAITING
            # in flight, the lower-priority UAVs in range know its plan from its departure on
            late = sim.uavs[-1]
            if np.linalg.norm(u.start - late.pos) <= sim.scenario.comm_range and late.flying:
                seen = [h for h in other_uavs(late, sim.uavs, sim.t, sim.scenario, sim.settings) if h.threat.index == k]
                assert seen and min(h.timed.t_on for h in seen) == pytest.approx(u.depart_t)
    assert len(departed) == 1 and departed[0].t == pytest.approx(u.depart_t)
    assert u.flying
    traj = sim.log().trajectories
    mine = traj[traj["uav"] == k]
    # recorded from its departure on (at the base then), nothing before: the trajectory is the flight
    assert mine["t"].min() == pytest.approx(u.depart_t)
    assert np.allclose(mine[mine["t"] == mine["t"].min()][["x", "y", "z"]].to_numpy()[0], u.start)
    assert np.linalg.norm(mine[mine["t"] > u.depart_t + 0.5][["x", "y", "z"]].to_numpy()[0] - u.start) > 1.0
    s = sim.log().summary
    assert s["uavs"][k]["departure_time_s"] == pytest.approx(u.depart_t)


def test_without_a_delay_it_is_launched_at_once_as_before():
    sim = MissionSim(paper(SEED), BASE_PLANNER, seed=SEED, max_departure_delay_s=0.0, **KW)
    assert not _waiting(sim)
    notes = [e.detail for e in sim._events if e.kind.value == "plan"]
    assert any("launched along the first segment" in d for d in notes)


@pytest.mark.parametrize("bad", [-1.0, math.inf, math.nan])
def test_a_bad_delay_is_refused(bad):
    with pytest.raises(ValueError, match="max_departure_delay_s"):
        MissionConfig(max_departure_delay_s=bad)


def _cli_mission(tmp_path, name: str, *extra: str) -> dict:
    import json

    from experiments.cli import main

    out = tmp_path / name
    # the initial plans decide the departures; one simulated second is enough to see them
    # the mission of the stored studies, where seed 61 crowds the base
    argv = ["mission", "--evaluation-rate", "5000", "--time-limit", "1", "--frames", "0", "--out", str(out),
            "--planner", BASE_PLANNER, "--no-loiter-room", *extra]
    assert main(argv) == 1  # nobody home after 1 s
    return json.loads((out / "summary.json").read_text())


def test_the_cli_sets_the_longest_wait_records_it_and_a_replay_flies_it(tmp_path):
    import tomllib

    default = _cli_mission(tmp_path, "default", "--seed", str(SEED))
    assert default["max_departure_delay_s"] == 20.0
    assert any(u["departure_time_s"] > 0 for u in default["uavs"])
    assert "max_departure_delay_s" not in (tmp_path / "default" / "scenario.toml").read_text()  # the default is not written
    none = _cli_mission(tmp_path, "none", "--seed", str(SEED), "--max-departure-delay", "0")
    assert none["max_departure_delay_s"] == 0.0 and all(u["departure_time_s"] == 0 for u in none["uavs"])
    toml = tmp_path / "none" / "scenario.toml"
    assert tomllib.loads(toml.read_text())["mission"]["max_departure_delay_s"] == 0.0
    replay = _cli_mission(tmp_path, "replay", "--scenario", str(toml), "--seed", str(SEED))
    assert replay["max_departure_delay_s"] == 0.0 and replay["uavs"] == none["uavs"]


def test_mission_key_max_departure_delay_s_is_read_and_checked():
    import tomllib

    from experiments.mission.files import scenario_as_flown
    from experiments.scenarios import ScenarioError, from_dict

    sc = paper(0)
    data = tomllib.loads(scenario_as_flown(sc, 8.3, 17.6, 7.5))
    assert data["mission"]["max_departure_delay_s"] == 7.5
    assert from_dict(data, "scenario.toml").mission.max_departure_delay_s == 7.5
    for bad in ({"flyable": True, "max_departure_delay_s": -1}, {"flyable": True, "max_departure_delay_s": "5"},
                {"flyable": True, "max_departure_delay_s": True}, {"flyable": False, "max_departure_delay_s": 5}):
        with pytest.raises(ScenarioError, match="mission.max_departure_delay_s"):
            from_dict({**data, "mission": bad}, "scenario.toml")
