"""The CPU clock of the mission (MissionConfig.clock = Clock.CPU, ``uavplan mission --clock cpu``):
the same mission beside two busy processes ends as it does alone."""

from __future__ import annotations

import subprocess
import sys

import pytest

from experiments.mission import Clock, MissionConfig, run_mission
from experiments.scenarios import from_dict


def _scenario():
    return from_dict({"name": "test", "bounds": [[0, 1000], [0, 1000], [0, 600]],
                      "uav": [{"start": [50, 500, 100], "goal": [950, 500, 100]}],
                      "popup": [{"x": 400, "y": 500, "w": 60, "l": 80, "h": 450, "t": 10.0}]}, "test")


def _fly():
    cfg = MissionConfig(clock=Clock.CPU, initial_budget_s=0.5, max_replan_s=1.0)
    s = run_mission(_scenario(), "pso", seed=0, config=cfg).summary
    return s["status"], s["replans"], s["collisions"], s["clock"]


def test_cpu_clock_mission_beside_two_busy_processes_ends_as_alone():
    alone = _fly()
    busy = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(2)]
    try:
        loaded = _fly()
    finally:
        for p in busy:
            p.kill()
            p.wait()
    assert alone == loaded
    assert alone == ("completed", 1, 0, "cpu")


def test_clock_options_are_checked():
    with pytest.raises(ValueError):
        MissionConfig(clock=Clock.EVALUATIONS)
    with pytest.raises(ValueError):
        MissionConfig(clock=Clock.CPU, evaluation_rate=5000.0)
    assert MissionConfig(evaluation_rate=1.0).resolved_clock is Clock.EVALUATIONS
    assert MissionConfig().resolved_clock is Clock.WALL
