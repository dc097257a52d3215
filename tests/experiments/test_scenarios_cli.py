"""The shipped scenarios through the command line, planning against moving boxes, the figure
of pop-ups and moving boxes, and the scenario files in a non-editable install."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from experiments.cli import main
from experiments.scenarios import load, packaged_names
from planners import World
from planners.timed import timed_violations, world_timed_boxes

REPO = Path(__file__).resolve().parents[2]
SHIPPED = ("city", "paper-world", "popups", "wall")

# a box 60 m wide moving north at 8 m/s: on the straight line (y = 500, x = 470-530) when a
# UAV flying it at 12 m/s from t = 0 gets there (t = 37.5 s); a pop-up far from the route
CROSSING = """
name = "crossing"
bounds = [[0, 1000], [0, 1000], [0, 300]]
[[moving]]
x = 500
y = 200
w = 60
l = 60
h = 200
velocity = [0.0, 8.0, 0.0]
t = 0.0
[[popup]]
x = 800
y = 900
w = 50
l = 50
h = 200
t = 10.0
[[uav]]
start = [50, 500, 60]
goal = [950, 500, 60]
"""


def run_cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "experiments", *args], capture_output=True, text=True, timeout=300)


@pytest.mark.parametrize("name", SHIPPED)
def test_plan_runs_every_shipped_scenario_by_name(tmp_path, name):
    out = tmp_path / "out"
    r = run_cli("plan", "--scenario", name, "--evaluations", "200", "--out", str(out))
    assert r.returncode == 0, r.stderr
    sc = load(name)
    assert f"obstacles    {sc.knowledge(0.0).describe()}" in r.stdout
    info = json.loads((out / "result.json").read_text())
    assert info["scenario"] == name and info["evaluations"] == 200
    assert info["obstacles"]["planned_against"]["moving"] == len(sc.world.moving)
    assert (out / "world.png").stat().st_size > 0


def test_mission_flies_the_popups_scenario(tmp_path, capsys):
    out = tmp_path / "m"
    rc = main(["mission", "--scenario", "popups", "--evaluation-rate", "500", "--frames", "0", "--out", str(out)])
    assert rc == 0, capsys.readouterr()
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "completed" and s["collisions"] == 0 and s["all_reached_goal"]
    ev = pd.read_csv(out / "events.csv")
    detected = " ".join(ev.loc[ev["kind"] == "detect", "detail"])
    assert "pop-up" in detected and "moving obstacle" in detected
    assert (ev["kind"] == "replan").sum() >= 3


def test_compare_takes_a_shipped_name(tmp_path, capsys):
    out = tmp_path / "c"
    rc = main(["compare", "--scenarios", "wall", "--planners", "pso", "--evaluation-budgets", "100", "--seeds", "1",
               "--workers", "1", "--out", str(out)])
    assert rc == 0, capsys.readouterr()
    runs = pd.read_csv(out / "runs.csv")
    assert sorted(runs["problem"]) == ["wall-u0", "wall-u1", "wall-u2"]


def test_plan_avoids_a_moving_box_crossing_the_straight_line(tmp_path):
    f = tmp_path / "crossing.toml"
    f.write_text(CROSSING)
    out = tmp_path / "out"
    r = run_cli("plan", "--scenario", str(f), "--evaluations", "3000", "--out", str(out))
    assert r.returncode == 0, r.stderr
    assert "obstacles    planned against 0 static, 1 moving; not known at t=0: 1 pop-up" in r.stdout
    info = json.loads((out / "result.json").read_text())
    assert info["feasible"]
    assert info["obstacles"]["planned_against"] == {"static": 0, "popups": 0, "moving": 1}
    assert info["obstacles"]["not_known"] == {"popups": 1, "moving": 0}
    sc = load(f)
    moving = world_timed_boxes(World(sc.world.bounds, moving=sc.world.moving))  # the moving box in time
    path = pd.read_csv(out / "path.csv")[["x", "y", "z"]].to_numpy()
    straight = sc.problem(0).straight_line()
    assert timed_violations(straight, moving, speed=sc.speed)[0] > 0
    assert timed_violations(path, moving, speed=sc.speed)[0] == 0.0


def test_world_figure_draws_popups_and_moving_boxes(tmp_path):
    from experiments.plots import world_figure

    f = tmp_path / "crossing.toml"
    f.write_text(CROSSING)
    sc = load(f)
    p = sc.problem(0)
    fig = world_figure(sc.world, [("line", p.straight_line())], start=p.start, goal=p.goal)
    ax3 = fig.axes[0]
    (top,) = [a for a in fig.axes if a.name == "rectilinear" and a.get_xlabel() == "x (m)"]  # not the colour bar
    texts = [t.get_text() for t in top.texts]
    assert "t=10s" in texts and "moving 0, 8.0 m/s" in texts
    assert "moving 0, 8.0 m/s" in [t.get_text() for t in ax3.texts]
    assert any(getattr(a, "get_hatch", lambda: None)() == "//" for a in top.patches)  # the pop-up
    arrows = [a for a in top.texts if getattr(a, "arrow_patch", None) is not None]
    assert arrows, "no velocity arrow in the top view"
    xy, xytext = np.asarray(arrows[0].xy), np.asarray(arrows[0].xyann)
    np.testing.assert_allclose(xy - xytext, [0.0, 80.0])  # 10 s at 8 m/s, northward
    labels = [t.get_text() for t in top.get_legend().get_texts()]
    assert any(lab.startswith("pop-up") for lab in labels) and any(lab.startswith("moving box") for lab in labels)
    import matplotlib.pyplot as plt

    plt.close(fig)


def test_plan_rejects_too_many_waypoints_in_a_file(tmp_path, capsys):
    f = tmp_path / "big.toml"
    f.write_text(CROSSING.replace('name = "crossing"', 'name = "big"\nn_waypoints = 100000000'))
    out = tmp_path / "out"
    assert main(["plan", "--scenario", str(f), "--evaluations", "10", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "big.toml" in err[0] and "n_waypoints" in err[0] and "[0, 1000]" in err[0]
    assert not out.exists()


def test_a_non_editable_install_ships_the_scenarios_and_the_format_reference(tmp_path):
    """Build a wheel from a copy of the sources (as `pip install .` does) and load the shipped
    scenarios by name from the installed copy."""
    src = tmp_path / "src"
    src.mkdir()
    for name in ("pyproject.toml", "README.md"):
        shutil.copy(REPO / name, src / name)
    for pkg in ("planners", "guidance", "experiments"):
        shutil.copytree(REPO / pkg, src / pkg, ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
    wheels = tmp_path / "wheels"
    r = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q", "-w", str(wheels), str(src)],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    (wheel,) = wheels.glob("uavplan-*.whl")
    files = set(zipfile.ZipFile(wheel).namelist())
    for name in packaged_names():
        assert f"experiments/scenarios/{name}.toml" in files, name
    assert "experiments/scenarios/README.md" in files
    target = tmp_path / "site"
    r = subprocess.run([sys.executable, "-m", "pip", "install", "--no-deps", "-q", "--target", str(target), str(wheel)],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    code = ("import experiments.scenarios as s; from pathlib import Path; "
            "assert Path(s.__file__).resolve().is_relative_to(Path(r'%s').resolve()), s.__file__; "
            "print(','.join(s.packaged_names()), len(s.load('city').uavs), "
            "(Path(s.__file__).parent / 'README.md').is_file())" % target)
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300, cwd=tmp_path,
                       env={"PYTHONPATH": str(target), "PATH": "/usr/bin:/bin"})
    assert r.returncode == 0, r.stderr
    assert r.stdout.split() == [",".join(packaged_names()), "4", "True"]
