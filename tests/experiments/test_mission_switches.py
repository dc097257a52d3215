"""The mission switches (``experiments.scenarios.MISSION_DEFAULTS``): each is a bool, one off
by default needs the flyable mission, and a ``scenario.toml`` records every one and reads it
back (one test for all, so that a new switch is checked by adding it to the defaults)."""

from __future__ import annotations

import tomllib

import pytest

from experiments.mission import MissionConfig
from experiments.mission.files import scenario_as_flown
from experiments.scenarios import MISSION_DEFAULTS, ScenarioError, from_dict

BASE = {"name": "switches", "bounds": [[0, 800], [0, 300], [0, 300]],
        "uav": [{"start": [50, 100, 100], "goal": [750, 100, 100]}]}
OFF = sorted(k for k, on in MISSION_DEFAULTS.items() if not on)


def test_the_off_switches_are_the_measured_ones():
    assert OFF == ["base_flown_tubes", "give_way", "recheck_flight"]


@pytest.mark.parametrize("switch", OFF)
def test_a_switch_needs_the_flyable_mission_and_a_bool(switch):
    assert getattr(MissionConfig(), switch) is False
    with pytest.raises(ValueError, match=switch):
        MissionConfig(**{switch: True}, flyable=False)
    with pytest.raises(ValueError, match=switch):
        MissionConfig(**{switch: 1})


@pytest.mark.parametrize("switch", sorted(MISSION_DEFAULTS))
def test_scenario_toml_records_every_switch_and_reads_it_back(switch):
    sc = from_dict(BASE, "test")
    other = not MISSION_DEFAULTS[switch]
    text = scenario_as_flown(sc, 8.3, 17.6, **{switch: other})
    # every switch is written, so that the file flies the same mission when a default changes
    assert tomllib.loads(text)["mission"] == {"flyable": True, "turn_radius": 17.6, **MISSION_DEFAULTS, switch: other}
    assert getattr(from_dict(tomllib.loads(text), "scenario.toml").mission, switch) is other
    assert tomllib.loads(scenario_as_flown(sc, 8.3, 17.6))["mission"][switch] is MISSION_DEFAULTS[switch]
    for bad in ({"flyable": False, switch: other}, {"flyable": True, switch: "yes"}):
        with pytest.raises(ScenarioError, match=switch):
            from_dict({**BASE, "mission": bad}, "test")
