"""The held fallback's second tier: when no branch point ahead has a loiter clear of both the
obstacles and the other UAVs' plans, the UAV holds one clear of the obstacles alone (it risks
a loss of separation; a corridor entered without any fallback may not be left), and does not
fly it against another UAV."""

from __future__ import annotations

import math

import numpy as np
import pytest

import experiments.mission.contingency as contingency
from experiments.mission.obstacles import Hazard, Threat, ThreatKind
from planners import Box
from planners.timed import TimedBox

from experiments.mission import MissionSim
from experiments.scenarios import from_dict

OTHER = Threat(ThreatKind.UAV_SHARED, 9)


def _open_sim():
    """One UAV flying east along y = 500 through an empty world, on a straight path."""
    sc = from_dict({"name": "test", "bounds": [[0, 1000], [0, 1000], [0, 600]],
                    "uav": [{"start": [100, 500, 100], "goal": [950, 500, 100]}]}, "test")
    sim = MissionSim(sc, "pso", seed=0, evaluation_rate=2000.0, initial_budget_s=1.0)
    sim.step()
    u = sim.uavs[0]
    u.path = np.array([u.pos, u.goal])
    u.follower = sim.planning.new_follower(u.path, np.asarray(u.follower.state, dtype=float))
    u.held = None
    return sim


def _plans_beside_the_track(*args, **kwargs):
    """Another UAV's plan as two slabs 22 m either side of the track y = 500 (forever): every
    loiter (2 R wide on one side) meets one, the straight flight meets neither."""
    north = TimedBox(Box(0, 522, 0, 1000, 600, 600), (0.0, 0.0, 0.0), 0.0, -math.inf, math.inf)
    south = TimedBox(Box(0, 400, 0, 1000, 478, 600), (0.0, 0.0, 0.0), 0.0, -math.inf, math.inf)
    return [Hazard(OTHER, north), Hazard(OTHER, south)]


def test_without_other_plans_the_held_fallback_is_checked_against_them():
    sim = _open_sim()
    u = sim.uavs[0]
    sim.planning.hold(u, sim.uavs, sim.t)
    assert u.held is not None and u.held.path is not None and u.held.against_uavs


def test_plans_taking_every_loiter_give_one_clear_of_the_obstacles_alone(monkeypatch):
    sim = _open_sim()
    u = sim.uavs[0]
    u.held = None
    monkeypatch.setattr(contingency, "other_uavs", _plans_beside_the_track)
    before = u.no_fallback
    events = sim.planning.hold(u, sim.uavs, sim.t)
    assert u.held is not None and u.held.path is not None and not u.held.against_uavs
    assert u.no_fallback == before  # it holds one: not counted as none
    assert any("clear of the obstacles" in e.detail for e in events)
    # the next check keeps it (valid against the obstacles) without a second notice
    again = sim.planning.hold(u, sim.uavs, sim.t)
    assert u.held is not None and not u.held.against_uavs
    assert not any("clear of the obstacles" in e.detail for e in again)


@pytest.mark.parametrize("threat, flown", [(Threat(ThreatKind.POPUP, 0), True), (OTHER, False)])
def test_it_is_flown_at_t_m_0_against_an_obstacle_not_against_another_uav(monkeypatch, threat, flown):
    sim = _open_sim()
    u = sim.uavs[0]
    monkeypatch.setattr(contingency, "other_uavs", _plans_beside_the_track)
    sim.planning.hold(u, sim.uavs, sim.t)
    held = u.held
    assert held is not None and not held.against_uavs
    got = sim.planning._fly_fallback(u, sim.uavs, sim.t, threat, 1.0, 0.0)
    if flown:
        assert got is not None and got[0] == "flies its held fallback"
        assert u.pending[-1].fallback and u.pending[-1].t_apply == pytest.approx(held.t_branch)
    else:
        assert got is None or got[0] != "flies its held fallback"
