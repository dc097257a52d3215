"""Issue 11's contingency in flyable missions: every UAV always holds a fallback feasible
in what it knows (re-checked at every check and after every detection), checked so that
its flight keeps the standoff, chosen among several kinds; replans are adopted only when
flown at least the standoff from the known obstacles; the summary's bounds measure; and a
``scenario.toml`` that records the mission's mode."""

from __future__ import annotations

import json
import math
import tomllib

import numpy as np
import pytest

from experiments.cli import main
from experiments.mission import MissionConfig, MissionSettings, MissionSim, check_trajectories, run_mission
from experiments.mission.fallback import FALLBACK_KINDS, loiter_path
from experiments.mission.files import scenario_as_flown
from experiments.mission.sim import _outside
from experiments.scenarios import MissionMode, from_dict, load, paper, to_toml
from planners.flyable import flyable_path

RATE = 2000.0


def scenario(uavs, popups=(), obstacles=(), bounds=((0, 1000), (0, 1000), (0, 600))):
    return from_dict({"name": "test", "bounds": [list(b) for b in bounds],
                      "uav": [{"start": list(s), "goal": list(g)} for s, g in uavs],
                      "popup": [dict(p) for p in popups], "obstacle": [dict(o) for o in obstacles]}, "test")


def sim_of(sc, **kw):
    kw.setdefault("evaluation_rate", RATE)
    kw.setdefault("initial_budget_s", 1.0)
    return MissionSim(sc, "pso", seed=kw.pop("seed", 0), **kw)


def test_the_fallback_clearance_keeps_the_standoff_and_is_wider_than_the_check_clearance():
    sc = scenario([((50, 500, 100), (950, 500, 100))])
    st = MissionSettings.resolve(MissionConfig(), sc)
    assert st.fallback_clearance == pytest.approx(st.config.standoff_m + st.tracking_bound + sc.speed * st.config.dt)
    # seed 38 flew a loiter checked with the check clearance (4.15 m) 4.71 m from a pop-up
    assert st.check_clearance < st.config.standoff_m < st.fallback_clearance <= st.clearance


def _corridor(gap):
    """One UAV between two tall walls whose faces are ``gap`` metres beyond either loiter circle."""
    side = 2 * 17.6 * 1.000001 + gap
    walls = [{"box": [40, 500 + side, 0, 400, 500 + side + 60, 600]}, {"box": [40, 500 - side - 60, 0, 400, 500 - side, 600]}]
    return scenario([((100, 500, 100), (950, 500, 100))], obstacles=walls)


def test_no_fallback_is_taken_within_the_fallback_clearance_of_a_box():
    # 6 m beside both circles: feasible with the old 4.15 m check clearance, not with 7.8 m
    sim = sim_of(_corridor(6.0))
    st, u = sim.settings, sim.uavs[0]
    start = np.array([150.0, 500.0, 100.0])
    assert st.check_clearance < 6.0 < st.fallback_clearance
    assert sim.planning.fallback_from(u, start, 0.0, 0.0, []) is None
    # 9 m beside them: a level loiter fits, the side farthest from the walls is not preferred over the order
    wide = sim_of(_corridor(9.0))
    found = wide.planning.fallback_from(wide.uavs[0], start, 0.0, 0.0, [])
    assert found is not None and not found[1].climb


def test_the_fallback_with_the_most_room_is_chosen():
    # a wall 9 m beyond the left circle only: both sides fit, the right one keeps more room
    side = 2 * 17.6 * 1.000001 + 9.0
    sc = scenario([((100, 500, 100), (950, 500, 100))], obstacles=[{"box": [40, 500 + side, 0, 400, 500 + side + 60, 600]}])
    sim = sim_of(sc)
    path, kind = sim.planning.fallback_from(sim.uavs[0], np.array([150.0, 500.0, 100.0]), 0.0, 0.0, [])
    assert kind.side == -1 and not kind.climb
    assert np.all(path[:, 1] <= 500.0 + 1e-9)


def test_a_climbing_fallback_is_a_helix_within_the_slope_limit():
    R, slope = 17.6, 0.18
    p = np.array([100.0, 200.0, 50.0])
    path = loiter_path(p, 0.3, R, 1, 2, climb=slope)
    g = flyable_path(path, R, 0.3, max_slope=0.364)
    assert g.violation == 0.0
    pts = g.densify(0.05)
    rise = np.diff(pts[:, 2]) / np.maximum(np.linalg.norm(np.diff(pts[:, :2], axis=0), axis=1), 1e-12)
    assert np.all(rise[np.linalg.norm(np.diff(pts[:, :2], axis=0), axis=1) > 1e-6] == pytest.approx(slope, rel=1e-3))  # chords of arcs: within 0.1 %
    assert pts[-1, 2] == pytest.approx(50.0 + slope * 2 * 2 * math.pi * R, rel=1e-5)
    assert {k.label for k in FALLBACK_KINDS} == {"loiter left", "loiter right", "climbing loiter left", "climbing loiter right"}


def test_the_held_fallback_is_rechecked_when_a_popup_is_sensed():
    # a pop-up appears (t = 10 s) in the middle of the loiter circle the UAV holds then:
    # the fallback is re-checked at once and replaced by one feasible against it
    route = [((50, 500, 100), (950, 500, 100))]
    free = sim_of(scenario(route))
    while free.t < 10.0 - 1e-9:
        free.step()
    held = free.uavs[0].held
    st = free.settings
    d = held.path[1] - held.path[0]
    centre = held.start[:2] + held.kind.side * st.turn_radius * np.array([-d[1], d[0]]) / np.hypot(d[0], d[1])
    box = {"box": [centre[0] - 12, centre[1] - 12, 0.0, centre[0] + 12, centre[1] + 12, 450.0], "t": 10.0}
    sc = scenario(route, popups=[box])
    sim = sim_of(sc)
    u = sim.uavs[0]
    before = None
    while not u.known_popups and sim.t < 30:
        before = u.held
        sim.step()
    assert u.known_popups == {0} and before is not None and np.allclose(before.start, held.start)
    b = sc.world.popups[0][1].as_array()

    def room(h):
        flown = flyable_path(h.path, st.turn_radius, h.heading).densify(0.5)
        dd = np.maximum(0.0, np.maximum(b[None, :3] - flown, flown - b[None, 3:]))
        return np.sqrt((dd * dd).sum(axis=1)).min()

    assert room(before) < st.fallback_clearance  # closed by the pop-up
    h = u.held
    assert h is not None and h.path is not None and h is not before
    assert room(h) >= st.fallback_clearance - 1e-6
    assert sim.planning.fallback_from(u, h.start, h.heading, h.t_branch, [], (h.kind,)) is not None


def test_the_fallback_is_held_inside_the_sensed_region_in_the_open():
    sim = sim_of(scenario([((50, 500, 100), (950, 500, 100))]))
    assert sim.planning.sensed_horizon_s == pytest.approx(4.5)  # (100 - 2 x 17.6 - 7.8) / 12 = 4.8 s, in 0.5 s steps
    for _ in range(60):
        sim.step()
    h = sim.uavs[0].held
    assert h.path is not None and h.t_branch - sim.t == pytest.approx(4.5, abs=0.51)


def test_every_flying_uav_holds_a_fallback_at_every_check():
    wall = {"x": 420, "y": 500, "w": 40, "l": 1000, "h": 600, "t": 8.0}
    sc = scenario([((50, 500, 100), (950, 500, 100))], popups=[wall])
    sim = sim_of(sc, time_limit=60.0)
    held = 0
    while not sim.finished:
        sim.step()
        u = sim.uavs[0]
        if u.flying and not (u.pending and u.pending[-1].fallback):
            assert u.held is not None, sim.t
            held += 1
    log = sim.log()
    # the wall leaves no replan: the UAV loiters in front of it, the standoff kept
    assert log.summary["collisions"] == 0 and log.summary["fallbacks"] >= 1 and log.summary["no_fallback"] == 0
    assert log.summary["min_clearance_m"] >= sim.settings.config.standoff_m
    assert check_trajectories(sc, log.trajectories).empty and held > 100


def test_out_of_bounds_is_the_distance_outside_the_world_box():
    lo, hi = np.zeros(3), np.array([10.0, 10.0, 10.0])
    assert _outside(np.array([5.0, 5.0, 5.0]), lo, hi) == 0.0
    assert _outside(np.array([13.0, -4.0, 5.0]), lo, hi) == pytest.approx(5.0)
    log = run_mission(scenario([((50, 500, 100), (950, 500, 100))]), "pso", seed=0, evaluation_rate=RATE, initial_budget_s=1.0)
    s = log.summary
    assert s["out_of_bounds_m"] == 0.0 and s["clean"] is True and s["uavs"][0]["out_of_bounds_m"] == 0.0


def test_scenario_toml_records_the_mission_mode_and_reads_it_back():
    sc = scenario([((50, 500, 100), (950, 500, 100))])
    flyable = from_dict(tomllib.loads(scenario_as_flown(sc, 8.29, 17.616)))
    assert flyable.mission == MissionMode(True, 17.616) and flyable.clearance == 8.29
    poly = from_dict(tomllib.loads(scenario_as_flown(sc, 14.68, None)))
    assert poly.mission == MissionMode(False)
    assert "mission" not in tomllib.loads(to_toml(sc))  # a scenario without a recorded mode writes none
    with pytest.raises(ValueError, match="mission.turn_radius"):
        from_dict({**tomllib.loads(to_toml(sc)), "mission": {"flyable": False, "turn_radius": 17.6}})


@pytest.mark.parametrize("polyline", [True, False])
def test_replaying_scenario_toml_flies_the_same_mission(tmp_path, polyline):
    src = tmp_path / "s.toml"
    src.write_text(to_toml(scenario([((50, 500, 100), (950, 500, 100))],
                                     popups=[{"x": 400, "y": 500, "w": 60, "l": 80, "h": 450, "t": 10.0}])))
    args = ["--evaluation-rate", "1000", "--initial-budget", "0.5", "--frames", "0"]
    first, again = tmp_path / "first", tmp_path / "again"
    assert main(["mission", "--scenario", str(src), *args, "--out", str(first)] + (["--polyline"] if polyline else [])) == 0
    # replayed without --polyline: the file says how it was flown
    assert main(["mission", "--scenario", str(first / "scenario.toml"), *args, "--out", str(again)]) == 0
    a, b = (json.loads((d / "summary.json").read_text()) for d in (first, again))
    assert a["turn_radius_m"] == b["turn_radius_m"] and (a["turn_radius_m"] is None) == polyline
    assert a["clearance_m"] == b["clearance_m"]
    assert (first / "trajectories.csv").read_bytes() == (again / "trajectories.csv").read_bytes()
    assert load(again / "scenario.toml").mission == load(first / "scenario.toml").mission


@pytest.mark.slow
def test_seed_35_adopts_no_path_flown_closer_than_the_standoff():
    # it adopted a resume path from its fallback whose flight check passed 4.4 m (4.36 m flown at 57.2 s)
    from experiments.mission_studies import STUDY_BASE  # the mission it was found in

    log = run_mission(paper(35), "pso-paper-params", seed=35, evaluation_rate=5000.0, initial_budget_s=10.0, time_limit=60.0,
                      **STUDY_BASE)
    assert log.summary["min_clearance_m"] >= 5.0 and log.summary["collisions"] == 0


@pytest.mark.slow
def test_seed_63_climbs_out_of_a_pocket_and_gets_home():
    # a UAV loitering at 56 m among boxes of 136-409 m found no resume path for 330 s; it now climbs
    from experiments.mission_studies import STUDY_BASE  # the mission it was found in

    log = run_mission(paper(63), "pso-paper-params", seed=63, evaluation_rate=5000.0, initial_budget_s=10.0, **STUDY_BASE)
    s = log.summary
    assert s["status"] == "completed" and s["clean"] and s["min_clearance_m"] >= 5.0


def test_a_study_writes_its_rows_and_sidecar_and_the_report_reads_them(tmp_path):
    from experiments.mission_studies import COLUMNS, Study, read_study, run_study, summarise
    from experiments.report_mission import studies_section

    study = Study("tiny", (1,), rate=500.0, initial_budget_s=0.5)
    frame = run_study(study, tmp_path, argv=["tiny"])
    back, meta = read_study(tmp_path / "tiny.csv")
    assert list(back.columns) == list(COLUMNS) and len(back) == 1 and back["seed"].tolist() == [1]
    assert meta["complete"] and meta["done"] == 1 and meta["command"].endswith("mission_studies tiny") and meta["commit"]
    row = frame.iloc[0]
    assert row["n_uavs"] == 5 and row["clean"] == (row["status"] == "completed" and row["collisions"] == 0
                                                   and row["separation_losses"] == 0 and row["out_of_bounds_m"] == 0)
    assert summarise(back)["missions"].tolist() == [1]
    text = "\n".join(studies_section(tmp_path))
    assert "`tiny`" in text and "complete" in text
    assert studies_section(tmp_path / "absent") == []


def test_a_resumed_study_keeps_its_stored_missions_and_flies_the_rest(tmp_path):
    import json

    from experiments.mission_studies import Study, run_study, summarise

    # two UAVs (a scale-like study): the cheapest missions that replan
    study = Study("tiny", (1,), rate=500.0, initial_budget_s=0.5, planners=("pso",), sizes=(2,))
    first = run_study(study, tmp_path, argv=["tiny"])
    # a scale mission is flown to its end, not cut at a fixed time: its row can be clean
    assert first.iloc[0]["status"] == "completed" and first.iloc[0]["sim_s"] > 60.0 and first.iloc[0]["clean"]
    grown = Study("tiny", (1,), rate=500.0, initial_budget_s=0.5, planners=("pso", "pso-paper-params"), sizes=(2,))
    both = run_study(grown, tmp_path, argv=["tiny", "--resume"], resume=True)
    meta = json.loads((tmp_path / "tiny.json").read_text())
    assert meta["reused"]["missions"] == 1 and meta["done"] == 2 and meta["complete"]
    assert both["planner"].tolist() == ["pso", "pso-paper-params"]
    assert both.iloc[0].drop("wall_s").equals(first.iloc[0].drop("wall_s"))  # the stored row, not a new flight
    assert both.iloc[0]["wall_s"] == first.iloc[0]["wall_s"]
    assert summarise(both)["planner"].tolist() == ["pso", "pso-paper-params"]


def test_redo_flies_the_named_seeds_again_and_keeps_the_others(tmp_path):
    import json

    import pandas as pd

    from experiments.mission_studies import Study, run_study

    study = Study("tiny", (1, 2), rate=500.0, initial_budget_s=0.5, planners=("pso",), sizes=(2,))
    first = run_study(study, tmp_path, argv=["tiny"])
    # a marker in the stored row of seed 2: kept by a plain resume, replaced by a redo
    stored = pd.read_csv(tmp_path / "tiny.csv")
    stored.loc[stored["seed"] == 2, "wall_s"] = -1.0
    stored.to_csv(tmp_path / "tiny.csv", index=False)
    kept = run_study(study, tmp_path, argv=["tiny", "--resume"], resume=True)
    assert kept.iloc[1]["wall_s"] == -1.0
    again = run_study(study, tmp_path, argv=["tiny", "--resume", "--redo", "2"], resume=True, redo=[2])
    meta = json.loads((tmp_path / "tiny.json").read_text())
    assert meta["redone_seeds"] == [2] and meta["reused"]["missions"] == 1 and meta["complete"]
    assert again.iloc[0]["wall_s"] == first.iloc[0]["wall_s"]  # seed 1: the stored row
    assert again.iloc[1]["wall_s"] > 0  # seed 2: flown again ...
    assert again.iloc[1].drop(["wall_s", "wall_per_sim_s"]).equals(first.iloc[1].drop(["wall_s", "wall_per_sim_s"]))  # ... the same
    with pytest.raises(ValueError, match="resume"):
        run_study(study, tmp_path, redo=[2])


def test_a_study_names_each_planner_once():
    from experiments.mission_studies import STUDIES, Study

    with pytest.raises(ValueError, match="distinct"):
        Study("twice", (0,), planners=("pso", "pso"))
    assert len(set(STUDIES["planners"].planners)) == 4


def test_a_study_flies_its_own_switches_whatever_the_defaults(monkeypatch):
    import experiments.mission as mission
    from experiments import mission_studies as ms
    from experiments.scenarios import MISSION_DEFAULTS, MISSION_SWITCHES

    assert set(ms.STUDY_BASE) == set(MISSION_SWITCHES)
    seen = {}
    monkeypatch.setattr(mission, "run_mission", lambda sc, planner, **kw: seen.update(kw, planner=planner))
    # a default turned on later must not reach the stores of the studies flown before it
    monkeypatch.setitem(MISSION_DEFAULTS, "loiter_room", not ms.STUDY_BASE["loiter_room"])
    study = ms.STUDIES["rate5000-recheck-flight"]
    ms.fly_task(ms.study_tasks(study, seeds=[3])[0])
    assert {k: seen[k] for k in MISSION_SWITCHES} == {**ms.STUDY_BASE, "recheck_flight": True}
    assert seen["planner"] == ms.BASE_PLANNER and seen["evaluation_rate"] == 5000.0
    with pytest.raises(ValueError, match="STUDY_BASE"):
        ms.Study("on", (0,), switches=("improve_flight",))


def test_a_study_knows_which_of_its_planners_fly_the_default_mission(monkeypatch):
    from experiments import mission_studies as ms
    from experiments.scenarios import MISSION_DEFAULTS

    # the default mission is a study: the defaults turned on since STUDY_BASE, on
    on = tuple(k for k, v in MISSION_DEFAULTS.items() if v and not ms.STUDY_BASE[k])
    study = ms.Study("now", (0,), planners=(ms.MISSION_PLANNER, "pso"), switches=on)
    assert study.mission_switches == MISSION_DEFAULTS
    assert [ms.flies_default(study, p) for p in study.planners] == [True, False]
    monkeypatch.setitem(MISSION_DEFAULTS, "give_way", not MISSION_DEFAULTS["give_way"])
    assert not ms.flies_default(study, ms.MISSION_PLANNER)


def test_a_study_commit_is_dirty_for_changed_code_not_for_changed_results(tmp_path):
    import subprocess

    from experiments.mission_studies import git_commit

    def git(*a):
        subprocess.run(["git", *a], cwd=tmp_path, check=True, capture_output=True)

    (tmp_path / "results").mkdir()
    (tmp_path / "code.py").write_text("x = 1\n")
    (tmp_path / "results" / "store.csv").write_text("a\n")
    git("init", "-q")
    git("add", ".")
    git("-c", "user.name=t", "-c", "user.email=t@t", "commit", "-qm", "c")
    head = git_commit(tmp_path)
    assert len(head) == 40 and not head.endswith("-dirty")
    (tmp_path / "results" / "store.csv").write_text("b\n")
    assert git_commit(tmp_path) == head
    (tmp_path / "code.py").write_text("x = 2\n")
    assert git_commit(tmp_path) == head + "-dirty"
    git("checkout", "-q", "code.py")
    assert git_commit(tmp_path / "results") == head  # from a subdirectory: the repository's results/ still excluded


def test_the_report_reads_the_default_missions_and_finds_a_seed_that_more_computation_broke(tmp_path):
    import json

    import pandas as pd

    from experiments.mission_studies import COLUMNS, MISSION_PLANNER, STUDIES, flies_default
    from experiments.report_mission import default_mission_rows, rate_regressions, studies_section

    name = next(n for n, s in STUDIES.items() if flies_default(s, MISSION_PLANNER) and s.rate == 5000.0)
    other = next(p for p in ("pso", "pso-paper-params") if p != MISSION_PLANNER)

    def row(planner, seed, rate, clean):
        r = {c: 0 for c in COLUMNS}
        r.update(study=name, planner=planner, seed=seed, clock="evaluations", rate=rate, n_uavs=5, clean=clean,
                 min_clearance_m=6.0, mean_length_m=1000.0, mean_arrival_s=90.0)
        return r

    rows = [row(MISSION_PLANNER, 0, 5000.0, True), row(MISSION_PLANNER, 1, 5000.0, True), row(other, 2, 5000.0, False)]
    pd.DataFrame(rows, columns=list(COLUMNS)).to_csv(tmp_path / f"{name}.csv", index=False)
    (tmp_path / f"{name}.json").write_text(json.dumps({"study": name, "command": "c", "commit": "x" * 40,
                                                       "started": "s", "workers": 1, "wall_s": 1.0, "complete": True}))
    got = default_mission_rows(tmp_path)
    assert got["planner"].tolist() == [MISSION_PLANNER] * 2 and got["seed"].tolist() == [0, 1]
    assert rate_regressions(got).empty
    text = "\n".join(studies_section(tmp_path))
    assert "2 of 2 missions clean" in text and "no seed clean at a lower rate fails at a higher one" in text
    # seed 1 clean at 5000/s, not at 50 000/s: found
    worse = rate_regressions(pd.concat([got, pd.DataFrame([row(MISSION_PLANNER, 1, 50000.0, False)])]))
    assert worse.to_dict("records") == [{"seed": 1, "planner": MISSION_PLANNER, "clean_at": 5000.0, "fails_at": 50000.0}]
