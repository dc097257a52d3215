"""Problem families (experiments.scenarios.families), the suite (experiments.suite) and the
stored reference costs (experiments.reference_costs)."""

from __future__ import annotations

import json
import math
from dataclasses import replace

import numpy as np
import pandas as pd
import pytest

from experiments import reference_costs as rc
from experiments.cli import main
from experiments.harness import make_problems
from experiments.scenarios import Scenario, ScenarioError, UAVSpec, load, packaged, to_toml
from experiments.scenarios.families import FAMILIES, LARGE_SIZES, check, instance, line_blocked, route_exists
from experiments.suite import family_problems
from planners import Box, Problem, World

SMALL = [f for f in FAMILIES if f != "large"]


def _default_instances(family):
    return [instance(family, i) for i in range(FAMILIES[family].n_instances)]


@pytest.mark.parametrize("family", list(FAMILIES))
def test_same_seed_same_toml_text_and_instances_differ(family):
    a, b = to_toml(instance(family, 1)), to_toml(instance(family, 1))
    assert a == b
    assert a != to_toml(instance(family, 2))
    assert instance(family, 1).name == f"{family}-i1" and instance(family, 1).seed == 1


@pytest.mark.parametrize("family", SMALL)
def test_every_default_instance_is_valid(family):
    for sc in _default_instances(family):
        assert to_toml(load(sc.name)) == to_toml(sc)  # loadable by its name
        for u in range(len(sc.uavs)):
            p = sc.problem(u)
            assert line_blocked(p), (sc.name, u)
            assert route_exists(p, FAMILIES[family].cell), (sc.name, u)


def test_large_family_sizes_and_density():
    sc = instance("large", 0)
    n = LARGE_SIZES[0]
    assert len(sc.world.obstacles) == n
    assert sc.world.bounds[0][1] == pytest.approx(1000.0 * math.sqrt(n / 20), abs=0.1)
    assert check(sc, FAMILIES["large"].cell) is None
    assert len(instance("large", 3).world.obstacles) == LARGE_SIZES[3] == 10_000


def _wall_world(gap: float) -> Problem:
    boxes = [Box(480, 0, 0, 520, 500 - gap / 2, 200), Box(480, 500 + gap / 2, 0, 520, 1000, 200)] if gap else [Box(480, 0, 0, 520, 1000, 200)]
    return Problem(World(((0, 1000), (0, 1000), (0, 200)), boxes), (50, 300, 50), (950, 300, 50))


def test_route_check_proves_routes_and_refuses_closed_worlds():
    assert not route_exists(_wall_world(0.0), 10.0)  # a wall to the ceiling, no gap
    assert route_exists(_wall_world(60.0), 10.0)  # a 60 m gap: cells of 10 m pass it
    assert not route_exists(_wall_world(15.0), 10.0)  # a gap below two cells is not certified
    assert line_blocked(_wall_world(60.0))
    free = Problem(World(((0, 1000), (0, 1000), (0, 200)), [Box(480, 600, 0, 520, 1000, 200)]), (50, 300, 50), (950, 300, 50))
    assert not line_blocked(free)
    sc = Scenario("x", free.world, (UAVSpec((50, 300, 50), (950, 300, 50)),))
    assert check(sc, 10.0) == "uav 0: the straight line is free"


def test_decoy_worlds_are_mirror_symmetric_but_for_one_box_a_few_metres_off():
    for sc in _default_instances("decoy"):
        boxes = {tuple(np.round(b.as_array(), 6)) for b in sc.world.obstacles}
        mirrored = {tuple(np.round((b[0], 1000 - b[4], b[2], b[3], 1000 - b[1], b[5]), 6)) for b in boxes}
        off = boxes - mirrored
        assert len(off) == 1, sc.name
        b = next(iter(off))
        assert 2.0 <= abs((b[1] + b[4]) / 2 - 500.0) <= 6.0
        assert sc.uavs[0].start[1] == sc.uavs[0].goal[1] == 500.0


def test_maze_needs_many_turns():
    for sc in _default_instances("maze"):
        p = sc.problem(0)
        assert sc.n_waypoints >= 15
        assert route_exists(p, 10.0) and line_blocked(p)


def test_city_instance_0_is_the_shipped_file():
    sc = instance("city", 0)
    assert to_toml(replace(sc, name="city", seed=None)) == to_toml(packaged("city"))
    assert [p.problem_id for p in family_problems("city-i0")] == [f"city-i0-u{u}" for u in range(4)]


@pytest.mark.parametrize("family", list(FAMILIES))
def test_every_family_loads_by_name_through_make_problems(family):
    probs = make_problems([family])
    n = FAMILIES[family].n_instances
    assert {p.problem_id.rsplit("-u", 1)[0] for p in probs} == {f"{family}-i{i}" for i in range(n)}
    spec = probs[-1]
    assert to_toml(load(spec.scenario)) == spec.scenario_toml  # the scenario name reloads the instance
    prob = spec.build()
    assert prob.n_waypoints == instance(family, spec.scenario_seed).n_waypoints


def test_suite_lists_every_family_and_instances_load_one_by_one():
    ids = [p.problem_id for p in make_problems(["suite"])]
    assert ids == [p.problem_id for f in FAMILIES for p in make_problems([f])]
    assert len(ids) == len(set(ids)) == sum(FAMILIES[f].n_instances for f in FAMILIES) + 3  # city-i0 has 4 UAVs
    assert [p.problem_id for p in make_problems(["walls-i7"])] == ["walls-i7-u0"]
    with pytest.raises(ScenarioError, match="no such scenario file"):
        make_problems(["walls-ix"])
    with pytest.raises(ValueError, match="occurs twice"):
        make_problems(["walls", "walls-i0"])


def test_compare_runs_a_family_instance(tmp_path, capsys):
    out = tmp_path / "o"
    rc_ = main(["compare", "--scenarios", "walls-i0", "--planners", "nlp", "--evaluation-budgets", "30", "--seeds", "1",
                "--workers", "1", "--out", str(out)])
    assert rc_ == 0, capsys.readouterr().err
    assert set(pd.read_csv(out / "runs.csv")["problem"]) == {"walls-i0-u0"}
    # the table shows the problem's stored hardness
    spec = family_problems("walls-i0")[0]
    e = rc.reference_entry(spec.problem_id, spec.digest)
    md = (out / "table.md").read_text()
    assert "Problem hardness" in md
    assert f"| walls-i0-u0 | {e['best_known']:.1f} | {e['best_known'] / e['straight_line']:.3f} | {e['routes']} |" in md


def test_route_classes_tell_the_two_sides_of_a_box_apart():
    p = Problem(World(((0, 1000), (0, 1000), (0, 200)), [Box(400, 400, 0, 600, 600, 200)]), (50, 500, 50), (950, 500, 50))
    left = np.array([[50, 500, 50], [500, 630, 50], [950, 500, 50]], float)  # 30 m beside the box
    right = left * [1, -1, 1] + [0, 1000, 0]
    left2 = left + [[0, 0, 0], [0, 10, 0], [0, 0, 0]]
    assert len(rc.route_classes(p, [left, right, left2], [1.0, 1.01, 1.2])) == 2
    assert rc.route_classes(p, [left, left2], [1.0, math.inf]) == {next(iter(rc.route_classes(p, [left], [1.0]))): 1.0}


def test_best_known_reads_the_store_by_id_and_digest(tmp_path):
    spec = family_problems("walls-i0")[0]
    rec = {"best_known": 1234.5, "routes": 3, "near_routes": 2}
    doc = {"meta": {}, "problems": {f"{spec.problem_id}@{spec.digest}": rec}}
    (tmp_path / "walls.json").write_text(json.dumps(doc))
    assert rc.best_known(spec.problem_id, spec.digest, tmp_path) == 1234.5
    assert rc.best_known(spec.problem_id, "0" * 12, tmp_path) is None  # another scenario text: no stale value
    assert rc.best_known("walls-i9-u0", spec.digest, tmp_path) is None
    df = rc.hardness_frame([spec, family_problems("walls-i1")[0]], tmp_path)
    assert list(df["problem"]) == ["walls-i0-u0", "walls-i1-u0"] and set(df["family"]) == {"walls"}
    row = df.iloc[0]
    assert row["hardness"] == pytest.approx(1234.5 / row["straight_line"]) and row["routes"] == 3
    assert math.isnan(df.iloc[1]["hardness"]) and df.iloc[1]["routes"] == 0


def test_stored_reference_covers_the_suite_and_its_paths_are_feasible_at_that_cost():
    for spec in make_problems(["suite"]):
        e = rc.reference_entry(spec.problem_id, spec.digest)
        assert e is not None, f"{spec.problem_id}: not in the stored reference (rerun experiments.reference_costs)"
        if spec.scenario.startswith("large-i3"):
            continue  # 10 000 boxes: checked by the family test above, kept out of this loop's time
        prob = spec.build()
        cost, viol = prob.evaluate(np.asarray(e["path"], float)[None])
        assert viol[0] == 0.0 and cost[0] == pytest.approx(e["best_known"], rel=1e-9)
        assert e["best_known"] >= e["straight_line"] * (1 - 1e-12)
        assert 1 <= e["near_routes"] <= e["routes"]


def test_reference_script_refuses_bad_input_and_writes_nothing(tmp_path, capsys):
    assert rc.main(["--families", "nosuch", "--out", str(tmp_path / "r")]) == 2
    assert "nosuch" in capsys.readouterr().err
    assert not (tmp_path / "r").exists()


def test_best_costs_take_the_sweep_value_where_it_beats_the_reference(tmp_path):
    a, b, c = (family_problems(f"walls-i{i}")[0] for i in range(3))
    doc = {"meta": {}, "problems": {f"{s.problem_id}@{s.digest}": {"best_known": v} for s, v in ((a, 1000.0), (b, 900.0))}}
    (tmp_path / "walls.json").write_text(json.dumps(doc))
    runs = pd.DataFrame({
        "problem": [a.problem_id, a.problem_id, b.problem_id, c.problem_id],
        "scenario_digest": [a.digest, a.digest, b.digest, c.digest],
        "feasible": [True, False, True, True], "cost": [1010.0, math.inf, 880.0, 700.0],
    })
    df = rc.best_costs(runs, tmp_path).set_index("problem")
    assert df.loc[a.problem_id, "best_known"] == 1000.0 and not df.loc[a.problem_id, "sweep_beats_reference"]
    assert df.loc[b.problem_id, "best_known"] == 880.0 and df.loc[b.problem_id, "sweep_beats_reference"]
    assert df.loc[c.problem_id, "best_known"] == 700.0 and math.isnan(df.loc[c.problem_id, "reference_best"])
