"""``uavplan mission`` end to end and its bad-input handling (exit 2, one line)."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from experiments.cli import main
from experiments.mission import EVENT_COLUMNS, TRAJECTORY_COLUMNS, check_trajectories
from experiments.scenarios import load

SCENARIO = """
name = "cli-test"
bounds = [[0, 1000], [0, 1000], [0, 600]]
speed = 12.0
sensor_range = 100.0
comm_range = 250.0
separation = 20.0
[[obstacle]]
x = 600
y = 300
w = 80
l = 80
h = 300
[[popup]]
x = 400
y = 500
w = 60
l = 80
h = 450
t = 10.0
[[uav]]
start = [50, 500, 100]
goal = [950, 500, 100]
"""


@pytest.fixture()
def scenario_file(tmp_path):
    p = tmp_path / "s.toml"
    p.write_text(SCENARIO)
    return p


def test_mission_cli_writes_the_contract_files(tmp_path, scenario_file, capsys):
    out = tmp_path / "out"
    rc = main(["mission", "--scenario", str(scenario_file), "--evaluation-rate", "2000", "--initial-budget", "1",
               "--frames", "4", "--out", str(out)])
    assert rc == 0, capsys.readouterr()
    for name in ("scenario.toml", "trajectories.csv", "events.csv", "summary.json", "mission.png", "replan_0.png", "mission.gif"):
        assert (out / name).stat().st_size > 0, name
    traj = pd.read_csv(out / "trajectories.csv")
    ev = pd.read_csv(out / "events.csv")
    assert list(traj.columns) == list(TRAJECTORY_COLUMNS)
    assert list(ev.columns) == list(EVENT_COLUMNS)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "completed"
    u = summary["uavs"][0]
    assert u["reached_goal"] and u["replans"] == 1 and u["arrival_time_s"] > 0 and u["path_length_m"] > 900
    assert u["min_clearance_m"] > 0
    # the written scenario replays: the same scenario, and the CSV passes the exact check against it
    sc = load(out / "scenario.toml")
    assert len(sc.world.popups) == 1 and len(sc.world.obstacles) == 1
    assert check_trajectories(sc, traj).empty
    replan = ev[ev.kind == "replan"].iloc[0]
    assert 0 < replan.t_maneuver < replan.t_collide and np.isclose(replan.budget_s, replan.t_maneuver)
    printed = capsys.readouterr().out
    assert "completed" in printed and "replans" in printed
    wrote = [line for line in printed.splitlines() if line.startswith("wrote")]
    written = sorted(p.name for p in out.iterdir())
    assert len(wrote) == 1 and sorted(wrote[0].split("/", )[-1].split(", ")) == written  # every file, replan_*.png too
    wall = [line for line in printed.splitlines() if line.startswith("wall")][0]
    assert "planning and flying" in wall and "whole command with files and figures" in wall


def test_mission_cli_files_say_what_was_flown(tmp_path, scenario_file, capsys):
    """Issue 10's output hygiene: clean times in events.csv, the flown clearance in
    scenario.toml, one UAV name, every figure in the 'wrote' line, a readable GIF."""
    import re

    from PIL import Image

    out = tmp_path / "out"
    rc = main(["mission", "--scenario", str(scenario_file), "--evaluation-rate", "2000", "--initial-budget", "1",
               "--frames", "3", "--out", str(out)])
    assert rc == 0
    printed = capsys.readouterr().out
    ev = pd.read_csv(out / "events.csv", dtype=str, keep_default_na=False)
    clean = re.compile(r"-?\d+(\.\d{1,6})?|inf|-inf|")
    for col in ("t", "t_collide", "t_maneuver", "budget_s", "planner_s"):
        bad = [v for v in ev[col] if not clean.fullmatch(v)]
        assert not bad, (col, bad[:3])
    assert len(ev) > 3
    # the times are rounded, not changed: they agree with the simulated ones to 1e-6 s
    summary = json.loads((out / "summary.json").read_text())
    arrival = float(ev.loc[ev["kind"] == "arrival", "t"].iloc[0])
    assert abs(arrival - summary["uavs"][0]["arrival_time_s"]) <= 5e-7
    # scenario.toml holds the clearance flown (the flyable mission's 8.3 m, not the file's 0.0), and replays with it
    assert summary["clearance_m"] > 8 and summary["turn_radius_m"] > 17
    assert load(out / "scenario.toml").clearance == summary["clearance_m"]
    assert "uav0:" in printed and "A1" not in printed
    assert "replan_0.png" in printed.splitlines()[-1] and "mission.gif" in printed.splitlines()[-1]
    w, h = Image.open(out / "mission.gif").size
    assert w >= 800 and h >= 600


def test_mission_cli_scaled_world(tmp_path):
    out = tmp_path / "scaled"
    rc = main(["mission", "--scaled", "10", "--evaluation-rate", "500", "--initial-budget", "0.5", "--frames", "0",
               "--time-limit", "5", "--out", str(out)])
    assert rc in (0, 1)
    s = json.loads((out / "summary.json").read_text())
    assert s["n_uavs"] == 10 and s["status"] == "time_limit"
    sc = load(out / "scenario.toml")
    assert len(sc.world.obstacles) == 30 and len(sc.world.popups) == 10


def test_mission_cli_generated_world_options(tmp_path):
    out = tmp_path / "gen"
    rc = main(["mission", "--uavs", "2", "--static", "3", "--popups", "1", "--evaluation-rate", "1000",
               "--initial-budget", "0.5", "--frames", "0", "--time-limit", "20", "--out", str(out)])
    assert rc in (0, 1)
    s = json.loads((out / "summary.json").read_text())
    assert s["n_uavs"] == 2 and s["status"] == "time_limit"
    assert not (out / "mission.gif").exists()


@pytest.mark.parametrize(
    "args, message",
    [
        (["--scenario", "missing.toml"], "no such scenario file"),
        (["--planner", "nope"], "unknown planner"),
        (["--evaluation-rate", "-5"], "must be"),
        (["--initial-budget", "0"], "must be a finite number of seconds > 0"),
        (["--dt", "nan"], "must be"),
        (["--seed", "-1"], "must be >= 0"),
        (["--scenario", "SCEN", "--uavs", "3"], "generated scenario only"),
        (["--scaled", "10", "--uavs", "3"], "give it alone"),
        (["--scaled", "0"], "must be >= 1"),
        (["--clock", "evaluations"], "needs an evaluation_rate"),
        (["--clock", "cpu", "--evaluation-rate", "100"], "needs an evaluation_rate"),
        (["--clock", "sundial"], "invalid choice"),
    ],
)
def test_mission_cli_bad_input_exits_2_with_one_line(tmp_path, scenario_file, capsys, args, message):
    args = [str(scenario_file) if a == "SCEN" else a for a in args]
    rc = main(["mission", *args, "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert rc == 2
    assert len(err.strip().splitlines()) == 1 and message in err
    assert "Traceback" not in err
    assert not (tmp_path / "o" / "summary.json").exists()


def test_mission_cli_malformed_scenario_file(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text(SCENARIO.replace("h = 450", "h = -4"))
    rc = main(["mission", "--scenario", str(bad), "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert rc == 2 and "popup[0].h" in err and len(err.strip().splitlines()) == 1
