"""End to end through the command line: plan, bench, scenario files and bad input."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

from experiments.cli import main
from experiments.scenarios import ScenarioError, load, paper, to_toml

GOOD = """
name = "tiny"
bounds = [[0, 1000], [0, 1000], [0, 600]]
speed = 12.0
sensor_range = 100.0
comm_range = 250.0
separation = 20.0
[[obstacle]]
x = 500
y = 500
w = 200
l = 200
h = 400
[[popup]]
x = 300
y = 300
w = 60
l = 60
h = 400
t = 23.0
[[moving]]
box = [700, 200, 0, 730, 230, 120]
velocity = [0.0, 5.0, 0.0]
t = 0.0
[[uav]]
start = [50, 500, 60]
goal = [950, 500, 60]
"""


def run_cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "experiments", *args], capture_output=True, text=True, timeout=300)


def test_plan_writes_outputs(tmp_path):
    out = tmp_path / "plan"
    r = run_cli("plan", "--scenario", "paper", "--seed", "1", "--uav", "2", "--planner", "pso", "--budget", "0.3", "--out", str(out))
    assert r.returncode == 0, r.stderr
    assert "feasible     True" in r.stdout
    for f in ("path.csv", "result.json", "world.png", "anytime.png"):
        assert (out / f).stat().st_size > 0, f
    path = pd.read_csv(out / "path.csv")
    assert list(path.columns) == ["index", "x", "y", "z"] and len(path) == 7
    info = json.loads((out / "result.json").read_text())
    assert info["feasible"] and info["trace"]["columns"] == ["elapsed_s", "evaluations", "best_cost"]
    prob = paper(1).problem(2)
    assert prob.is_feasible(path[["x", "y", "z"]].to_numpy())


def test_plan_from_file_with_evaluations(tmp_path):
    f = tmp_path / "tiny.toml"
    f.write_text(GOOD)
    assert main(["plan", "--scenario", str(f), "--planner", "pso-paper", "--evaluations", "500", "--budget", "10", "--out", str(tmp_path / "o")]) == 0
    info = json.loads((tmp_path / "o" / "result.json").read_text())
    assert info["evaluations"] == 500


def test_bench_prints_ratio(tmp_path):
    r = run_cli("bench", "--seconds", "0.1", "--batch", "200", "--out", str(tmp_path))
    assert r.returncode == 0, r.stderr
    assert "x python" in r.stdout and (tmp_path / "bench.csv").exists()


BAD_FILES = {
    "unknown key": (GOOD.replace("speed = 12.0", "sped = 12.0"), "sped: unknown key"),
    "missing key": (GOOD.replace("h = 400\n[[popup]]", "[[popup]]"), "obstacle[0].h: missing key"),
    "wrong type": (GOOD.replace("speed = 12.0", 'speed = "fast"'), "speed: expected a number"),
    "nan": (GOOD.replace("w = 200", "w = nan"), "obstacle[0].w: must be finite"),
    "negative size": (GOOD.replace("w = 200", "w = -200"), "obstacle[0].w: must be >= 0"),
    "negative box": (GOOD.replace("box = [700, 200, 0, 730, 230, 120]", "box = [700, 200, 0, 690, 230, 120]"), "moving[0].box"),
    "start in obstacle": (GOOD.replace("start = [50, 500, 60]", "start = [500, 500, 60]"), "uav[0].start"),
    "goal out of bounds": (GOOD.replace("goal = [950, 500, 60]", "goal = [1950, 500, 60]"), "outside the bounds"),
    "inverted bounds": (GOOD.replace("[0, 600]]", "[600, 0]]"), "bounds[2]"),
    "malformed": ("bounds = [[0, 1", "malformed TOML"),
}


@pytest.mark.parametrize("case", sorted(BAD_FILES))
def test_bad_scenario_files(tmp_path, case, capsys):
    text, expected = BAD_FILES[case]
    f = tmp_path / "bad.toml"
    f.write_text(text)
    with pytest.raises(ScenarioError, match="bad.toml"):
        load(f)
    out = tmp_path / "out"
    assert main(["plan", "--scenario", str(f), "--evaluations", "10", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and expected in err[0] and "bad.toml" in err[0]
    assert not out.exists()


@pytest.mark.parametrize(
    "args,expected",
    [
        (["plan", "--planner", "nope"], "unknown planner 'nope'"),
        (["plan", "--budget", "-1"], "must be a finite number of seconds > 0"),
        (["plan", "--evaluations", "x"], "expected an integer"),
        (["plan", "--scenario", "missing.toml"], "no such scenario file"),
        (["plan", "--uav", "9"], "out of range"),
        (["bench", "--boxes", "0"], "must be >= 1"),
        (["frobnicate"], "invalid choice"),
    ],
)
def test_bad_arguments_exit_2_with_one_line(tmp_path, args, expected):
    r = run_cli(*args, "--out", str(tmp_path / "o")) if args[0] != "frobnicate" else run_cli(*args)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and expected in lines[0], r.stderr
    assert "Traceback" not in r.stderr
    assert not (tmp_path / "o").exists()


def test_scenario_round_trip(tmp_path):
    sc = paper(3)
    f = tmp_path / "paper3.toml"
    f.write_text(to_toml(sc))
    back = load(f)
    assert back.world.box_array.tolist() == sc.world.box_array.tolist()
    assert [u.start for u in back.uavs] == [u.start for u in sc.uavs]
    assert [t for t, _ in back.world.popups] == [t for t, _ in sc.world.popups]


def test_paper_scenario_shape():
    sc = paper(0)
    assert len(sc.world.obstacles) == 15 and len(sc.world.popups) == 5 and len(sc.uavs) == 5
    assert max(b.zmax for b in sc.world.obstacles) <= 500 and sc.speed == 12.0 and sc.sensor_range == 100.0
    assert paper(0).world.box_array.tolist() == sc.world.box_array.tolist()  # seeded
    assert paper(1).world.box_array.tolist() != sc.world.box_array.tolist()
    for i in range(5):
        sc.problem(i)  # starts and goals are valid


def test_help_of_every_command():
    for cmd in ("plan", "bench"):
        r = run_cli(cmd, "--help")
        assert r.returncode == 0 and "--out" in r.stdout


def test_plan_seeds_the_world_apart_from_the_planner(tmp_path, capsys):
    import numpy as np

    from planners import Budget, make

    a, b = tmp_path / "a", tmp_path / "b"
    common = ["plan", "--uav", "2", "--planner", "pso", "--evaluations", "300", "--budget", "60"]
    assert main([*common, "--scenario-seed", "1", "--seed", "5", "--out", str(a)]) == 0
    printed = capsys.readouterr().out
    info = json.loads((a / "result.json").read_text())
    assert (info["scenario_seed"], info["seed"]) == (1, 5)
    problem = paper(1).problem(2)
    assert info["start"] == problem.start.tolist() and info["goal"] == problem.goal.tolist()
    expected = make("pso", seed=5).solve(problem, Budget(seconds=60, evaluations=300))
    assert np.array_equal(np.array(info["path"]), expected.path)  # the planner got seed 5, the world seed 1
    assert main([*common, "--seed", "1", "--out", str(b)]) == 0  # --seed alone seeds both
    capsys.readouterr()
    info_b = json.loads((b / "result.json").read_text())
    assert (info_b["scenario_seed"], info_b["seed"]) == (1, 1) and info_b["start"] == info["start"]
    assert info_b["path"] != info["path"]
    # coordinates on the console with one decimal, not 15 digits
    x, y, z = problem.start
    assert f"UAV 2: ({x:.1f}, {y:.1f}, {z:.1f}) -> " in printed


def test_plan_with_turn_radius_plans_the_path_as_flown(tmp_path):
    import json
    import math

    from planners.flyable import min_turn_radius

    out = tmp_path / "p"
    rc = main(["plan", "--turn-radius", "auto", "--start-heading", "180", "--evaluations", "2000", "--out", str(out)])
    assert rc == 0
    info = json.loads((out / "result.json").read_text())
    assert info["turn_radius"] == pytest.approx(1.2 * min_turn_radius(12.0))
    assert info["start_heading"] == pytest.approx(math.pi)
    assert info["feasible"]
    for bad in (["--turn-radius", "5"], ["--start-heading", "10"], ["--turn-radius", "x"]):
        assert main(["plan", *bad, "--evaluations", "10", "--out", str(tmp_path / "bad")]) == 2
        assert not (tmp_path / "bad").exists()
