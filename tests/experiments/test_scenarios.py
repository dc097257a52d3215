"""experiments.scenarios: the generator is unchanged, names resolve to the shipped files, the
loader checks n_waypoints, and Scenario.problem plans against what is known at a time."""

from __future__ import annotations

import hashlib
import re
import tomllib
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import experiments.scenarios as scenarios
from experiments.scenarios import (
    Knowledge,
    ScenarioError,
    from_dict,
    load,
    names,
    packaged_names,
    packaged_path,
    paper,
    to_toml,
)
from planners import MAX_WAYPOINTS, Box, Problem

SHIPPED = ("city", "paper-world", "popups", "wall")

#: SHA-256 of to_toml(paper(seed)) computed with experiments/scenarios.py before it became a
#: package (commit 2045c43): the generated worlds, and so the mission and compare, are unchanged.
PAPER_DIGESTS = {
    0: "ad606d2a48a47a33f8c577d618f310c6e79400ba313dbdca85057728aa458144",
    1: "638a11d47810c81777da212de0e56c37b4a63ee18550b3881026f891dc522769",
    2: "f547059506f33ecb1aa74e664de4f41ce4f3adb90a46897df1bfa99d26e7fd5d",
    3: "ed05074a74534a770252d035ae6b47f49f89e51deacb14ab48fb06a770c0f8d5",
}

BASE = {
    "bounds": [[0, 1000], [0, 1000], [0, 300]],
    "obstacle": [{"x": 500, "y": 800, "w": 100, "l": 100, "h": 200}],
    "popup": [{"x": 300, "y": 300, "w": 40, "l": 40, "h": 200, "t": 20.0}, {"x": 700, "y": 300, "w": 40, "l": 40, "h": 200, "t": 0.0}],
    "moving": [{"box": [480, 100, 0, 520, 140, 150], "velocity": [0.0, 10.0, 0.0], "t": 5.0}],
    "uav": [{"start": [50, 500, 60], "goal": [950, 500, 60]}],
}


@pytest.mark.parametrize("seed", sorted(PAPER_DIGESTS))
def test_paper_worlds_are_bit_identical_to_before_the_package(seed):
    assert hashlib.sha256(to_toml(paper(seed)).encode()).hexdigest() == PAPER_DIGESTS[seed]


def test_public_names_used_elsewhere_are_exported():
    for name in ("load", "paper", "Scenario", "UAVSpec", "ScenarioError", "from_dict", "to_toml", "with_uavs", "BUILTIN_NAMES"):
        assert name in scenarios.__all__ and hasattr(scenarios, name), name
    assert scenarios.BUILTIN_NAMES == ("paper",)  # the harness generates these from seeds


def test_every_shipped_name_loads_and_reloads_from_its_source():
    assert set(SHIPPED) <= set(packaged_names())
    assert names()[0] == "paper"
    for name in SHIPPED:
        sc = load(name)
        assert sc.name == name and sc.source == name
        assert packaged_path(name).is_file()
        assert to_toml(load(sc.source)) == to_toml(sc)
        for u in range(len(sc.uavs)):
            sc.problem(u)  # every start and goal is valid


def test_paper_world_file_is_the_seed_0_world():
    sc = load("paper-world")
    assert to_toml(replace(sc, name="paper")) == to_toml(paper(0))


def test_unknown_name_lists_the_names(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(ScenarioError, match="no such scenario file.*paper, city, paper-world, popups, wall"):
        load("citi")
    with pytest.raises(ScenarioError, match="no packaged scenario"):
        packaged_path("citi")


def test_a_file_of_that_name_wins_over_the_shipped_scenario(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    Path("city").write_text(to_toml(from_dict(BASE, "x")).replace('name = "x"', 'name = "mine"'))
    assert load("city").name == "mine"


@pytest.mark.parametrize("n", [0, 1, MAX_WAYPOINTS])
def test_n_waypoints_in_range_is_accepted(n):
    assert from_dict({**BASE, "n_waypoints": n}, "f.toml").problem(0).n_waypoints == n


@pytest.mark.parametrize("bad", [-1, MAX_WAYPOINTS + 1, 100_000_000, 2.5, True, "5"])
def test_n_waypoints_out_of_range_names_file_key_and_limit(bad):
    with pytest.raises(ScenarioError) as exc:
        from_dict({**BASE, "n_waypoints": bad}, "f.toml")
    msg = str(exc.value)
    assert msg.startswith("f.toml: n_waypoints: ") and f"[0, {MAX_WAYPOINTS}]" in msg and "MAX_WAYPOINTS" in msg


def test_knowledge_at_a_time():
    sc = from_dict(BASE, "f.toml")
    k0 = sc.knowledge(0.0)
    assert isinstance(k0, Knowledge)
    assert [t for t, _ in k0.popups] == [0.0] and [t for t, _ in k0.unknown_popups] == [20.0]
    assert k0.moving == sc.world.moving and k0.unknown_moving == ()  # present (at rest) before its t
    assert k0.describe() == "planned against 1 static, 1 appeared pop-up, 1 moving; not known at t=0: 1 pop-up"
    assert k0.to_dict()["not_known"] == {"popups": 1, "moving": 0}
    k30 = sc.knowledge(30.0)
    assert len(k30.popups) == 2 and k30.describe() == "planned against 1 static, 2 appeared pop-ups, 1 moving"
    assert len(sc.knowledge(0.0, with_popups=True).popups) == 2
    with pytest.raises(ValueError, match="at_time"):
        sc.knowledge(float("nan"))


def test_problem_plans_against_static_appeared_popups_and_moving_in_time():
    sc = from_dict(BASE, "f.toml")
    p = sc.problem(0)
    assert p.world.obstacles == (sc.world.obstacles[0], sc.world.popups[1][1])
    assert p.world.popups == () and p.world.moving == ()
    assert p.moving == sc.world.moving and p.t_start == 0.0 and p.speed == sc.speed
    assert p.timed_boxes.shape == (2, 12)  # at rest until t = 5, then moving
    later = sc.problem(0, at_time=25.0, clearance=2.0, n_waypoints=3)
    assert len(later.world.obstacles) == 3 and later.t_start == 25.0
    assert later.clearance == 2.0 and later.n_waypoints == 3
    with pytest.raises(ValueError, match="out of range"):
        sc.problem(1)


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_paper_problems_stay_purely_static(seed):
    """The harness builds its problems with sc.problem(u): for the paper's worlds they are the
    static problems of before (the pop-ups all appear after t = 0, there are no moving boxes)."""
    sc = paper(seed)
    rng = np.random.default_rng(seed)
    for u in range(len(sc.uavs)):
        p = sc.problem(u)
        old = Problem(sc.world.static_only(), sc.uavs[u].start, sc.uavs[u].goal, n_waypoints=5, cost=sc.cost, clearance=0.0)
        assert p.moving == () and p.world.obstacles == old.world.obstacles
        paths = p.to_path(rng.uniform(p.world.lower, p.world.upper, size=(64, p.n_waypoints, 3)).reshape(64, -1))
        for a, b in zip(p.evaluate(paths), old.evaluate(paths)):
            np.testing.assert_array_equal(a, b)


def test_format_reference_documents_every_key():
    doc = (Path(scenarios.__file__).parent / "README.md").read_text(encoding="utf-8")
    documented = set(re.findall(r"`\[?\[?([a-z_]+)\]?\]?`", doc))
    from experiments.scenarios.reader import TOP_KEYS

    missing = sorted(set(TOP_KEYS) - documented)
    assert not missing, f"keys not in experiments/scenarios/README.md: {missing}"
    assert "`x, y, w, l, h`" in doc  # the footprint keys
    for key in ("box", "t", "velocity", "start", "goal"):
        assert f"`{key}" in doc, key
    for name in SHIPPED:
        assert f"`{name}`" in doc, name


def test_shipped_files_use_only_documented_keys():
    from experiments.scenarios.reader import TOP_KEYS

    for name in SHIPPED:
        data = tomllib.loads(packaged_path(name).read_text(encoding="utf-8"))
        assert set(data) <= set(TOP_KEYS), name


def test_popups_scenario_has_moving_boxes_crossing_straight_lines():
    from planners.timed import timed_violations, world_timed_boxes
    from planners import World

    sc = load("popups")
    only_moving = world_timed_boxes(World(sc.world.bounds, (), moving=sc.world.moving))
    hits = [timed_violations(sc.problem(u).straight_line(), only_moving, speed=sc.speed)[0] > 0 for u in range(len(sc.uavs))]
    assert sum(hits) >= 2 and len(sc.world.popups) >= 3


def test_to_toml_writes_boxes_exactly():
    sc = from_dict({**BASE, "obstacle": [{"box": [0.1, 0.2, 0.3, 100.7, 200.9, 300.0]}]}, "f.toml")
    back = from_dict(tomllib.loads(to_toml(sc)), "g.toml")
    assert back.world.obstacles == (Box(0.1, 0.2, 0.3, 100.7, 200.9, 300.0),)
