"""Unavoidable situations explained: the mechanism of each from the facts the mission
recorded, episodes with their flown outcome, and the study explainer's check of a store."""

from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd
import pytest

from experiments import mission_explain
from experiments.commands.mission import _mechanisms
from experiments.mission import MissionSim, run_mission
from experiments.mission.files import write_mission_files
from experiments.mission.obstacles import Threat, ThreatKind
from experiments.mission.state import Pending, PlanBasis
from experiments.mission.unavoidable import EPISODE_COLUMNS, STANDOFF_M, Mechanism, Unavoidable, episodes, mechanism_of
from experiments.mission_studies import STUDIES, Study
from experiments.scenarios import from_dict

RATE = 2000.0
SHARED = Threat(ThreatKind.UAV_SHARED, 0)


def scenario(uavs, popups=()):
    return from_dict({"name": "test", "bounds": [[0, 1000], [0, 1000], [0, 600]],
                      "uav": [{"start": list(s), "goal": list(g)} for s, g in uavs],
                      "popup": [dict(p) for p in popups]}, "test")


def facts(**kw):
    base = dict(forced=False, seen=False, ignored=False, plan_t=5.0, other_plan_t=5.0, reduced=False)
    return {**base, **kw}


def test_mechanisms_follow_their_order_of_precedence():
    popup = Threat(ThreatKind.POPUP, 0)
    assert mechanism_of(popup, **facts(forced=True, seen=True)) is Mechanism.FORCED
    assert mechanism_of(popup, **facts(seen=True)) is Mechanism.NOT_CLEARED
    assert mechanism_of(popup, **facts()) is Mechanism.UNEXPLAINED
    assert mechanism_of(Threat(ThreatKind.FLIGHT), **facts()) is Mechanism.FLIGHT
    assert mechanism_of(Threat(ThreatKind.UAV_SENSED, 0), **facts(ignored=True)) is Mechanism.UNSHARED
    # a tube the plan ignored explains it before a newer plan or a reduced clearance
    assert mechanism_of(SHARED, **facts(ignored=True, other_plan_t=9.0, reduced=True)) is Mechanism.PLANNED_INSIDE
    assert mechanism_of(SHARED, **facts(other_plan_t=9.0, reduced=True)) is Mechanism.NEWER_PLAN
    assert mechanism_of(SHARED, **facts(reduced=True)) is Mechanism.REDUCED_CLEARANCE
    assert mechanism_of(SHARED, **facts(fallback=True, plan_t=0.0, other_plan_t=0.0)) is Mechanism.FALLBACK_MARGIN
    assert mechanism_of(SHARED, **facts(plan_t=0.0, other_plan_t=0.0)) is Mechanism.BASE_GEOMETRY
    assert mechanism_of(SHARED, **facts()) is Mechanism.UNEXPLAINED
    assert mechanism_of(SHARED, **facts(other_plan_t=math.nan)) is Mechanism.UNEXPLAINED


def test_the_record_reads_what_each_path_was_planned_against():
    sc = scenario([((50, 500, 100), (950, 500, 100)), ((50, 300, 100), (950, 300, 100))])
    sim = MissionSim(sc, "pso", seed=0, evaluation_rate=RATE, initial_budget_s=1.0, flyable=True)
    p, (a, b) = sim.planning, sim.uavs
    full = sim.settings.clearance
    assert a.basis == PlanBasis(0.0, a.basis.clearance) and b.basis.t == 0.0  # the base plans
    b.basis = PlanBasis(4.0, full, frozenset({SHARED}))
    r = p._unavoidable(b, sim.uavs, 5.0, SHARED, 0.5, -0.2, True)
    assert r.mechanism is Mechanism.PLANNED_INSIDE and r.flies_fallback and r.plan_t == 4.0 and r.other_plan_t == 0.0
    a.basis = PlanBasis(4.5, full)
    b.basis = PlanBasis(4.0, full)
    assert p._unavoidable(b, sim.uavs, 5.0, SHARED, 0.5, -0.2, False).mechanism is Mechanism.NEWER_PLAN
    a.basis = PlanBasis(0.0, full)
    b.basis = PlanBasis(0.0, 0.5 * full)
    assert p._unavoidable(b, sim.uavs, 0.1, SHARED, 2.0, -0.5, False).mechanism is Mechanism.REDUCED_CLEARANCE
    b.basis = PlanBasis(0.0, full)
    assert p._unavoidable(b, sim.uavs, 0.1, SHARED, 2.0, -0.5, False).mechanism is Mechanism.BASE_GEOMETRY
    b.basis = PlanBasis(3.0, sim.settings.fallback_clearance, fallback=True)  # a fallback keeps its own clearance
    assert p._unavoidable(b, sim.uavs, 9.0, SHARED, 2.0, -0.5, True).mechanism is Mechanism.FALLBACK_MARGIN
    popup = Threat(ThreatKind.POPUP, 0)
    b.first_seen[popup] = 30.0
    r = p._unavoidable(b, sim.uavs, 8.0, popup, 1.0, -1.0, False)
    assert r.mechanism is Mechanism.FORCED and r.seen_m == 30.0 and math.isnan(r.other_plan_t)


def test_a_pending_path_explains_a_conflict_only_from_its_hand_over():
    # the 100-UAV scale mission's case: the path flown was planned inside the other UAV's
    # tube, a newer plan (which ignored nothing) is pending when the check meets that tube
    sc = scenario([((50, 500, 100), (950, 500, 100)), ((50, 300, 100), (950, 300, 100))])
    sim = MissionSim(sc, "pso", seed=0, evaluation_rate=RATE, initial_budget_s=1.0, flyable=True)
    p, (a, b) = sim.planning, sim.uavs
    full = sim.settings.clearance
    flown, newer = PlanBasis(4.0, full, frozenset({SHARED})), PlanBasis(6.0, full)
    b.basis = flown
    b.pending = [Pending(9.0, b.path.copy(), np.array([7.0, 9.0]), b.path[:1].repeat(2, axis=0), basis=newer)]
    now = p._unavoidable(b, sim.uavs, 7.0, SHARED, 0.0, -0.1, False)  # on the path still flown
    assert now.mechanism is Mechanism.PLANNED_INSIDE and now.plan_t == 4.0
    later = p._unavoidable(b, sim.uavs, 7.0, SHARED, 3.0, -0.1, False)  # at 10 s: on the pending path
    assert later.plan_t == 6.0 and later.mechanism is Mechanism.UNEXPLAINED
    sim.t = 9.0
    sim._apply_pending([b], [])  # handed over: it is now what the UAV flies
    assert b.basis == newer and not b.pending and b.basis_at(20.0) == newer


def _traj(rows):
    return pd.DataFrame(rows, columns=["t", "uav", "x", "y", "z"])


def test_episodes_merge_consecutive_checks_and_measure_the_flown_distance():
    sc = scenario([((50, 500, 100), (950, 500, 100)), ((50, 300, 100), (950, 300, 100))],
                  popups=[{"x": 500, "y": 500, "w": 20, "l": 20, "h": 200, "t": 3.0}])
    rec = [Unavoidable(t, 1, SHARED, 0.5, -0.1, Mechanism.NEWER_PLAN, t > 1.0) for t in (1.0, 1.5, 2.0)]
    rec += [Unavoidable(6.0, 1, SHARED, 0.4, -0.2, Mechanism.PLANNED_INSIDE, False)]  # 4 s later: a new episode
    rec += [Unavoidable(2.0, 0, Threat(ThreatKind.POPUP, 0), 1.0, -0.5, Mechanism.NOT_CLEARED, False, seen_m=99.0)]
    ts = np.arange(0.0, 30.0, 0.5)
    # uav1 closes to 18 m of uav0 at t = 4 s, then leaves; uav0 passes the pop-up's face (x 490) at 3 m
    rows = [(t, 0, 487.0 if t >= 2.0 else 400.0, 500.0, 100.0) for t in ts]
    rows += [(t, 1, 487.0 if t >= 2.0 else 400.0, 500.0 - (18.0 if t == 4.0 else 40.0), 100.0) for t in ts]
    ep = episodes(rec, _traj(rows), sc)
    assert list(ep.columns) == list(EPISODE_COLUMNS) and len(ep) == 3
    first = ep.iloc[0]
    assert (first["uav"], first["mechanism"], first["situations"], first["t_first"], first["t_last"]) == (
        "uav1", "newer_plan", 3, 1.0, 2.0)
    assert bool(first["flies_fallback"]) and first["min_distance_m"] == pytest.approx(18.0)
    assert first["required_m"] == sc.separation and not bool(first["kept"])
    pop = ep[ep["threat_kind"] == "popup"].iloc[0]
    assert pop["min_distance_m"] == pytest.approx(3.0) and pop["required_m"] == STANDOFF_M and not bool(pop["kept"])
    assert ep.iloc[2]["mechanism"] == "planned_inside" and ep.iloc[2]["min_distance_m"] == pytest.approx(40.0)
    assert episodes([], _traj(rows), sc).empty


def test_a_forced_situation_is_recorded_and_written_with_the_mission(tmp_path):
    # the pop-up appears about 20 m ahead of the UAV (as in test_mission_flyable)
    sc = scenario([((50, 500, 100), (950, 500, 100))], popups=[{"x": 210, "y": 500, "w": 40, "l": 120, "h": 450, "t": 10.0}])
    log = run_mission(sc, "pso", seed=0, evaluation_rate=RATE, initial_budget_s=1.0, flyable=True, time_limit=30.0)
    assert len(log.unavoidable) == log.summary["unavoidable"] >= 1
    assert {r.mechanism for r in log.unavoidable} == {Mechanism.FORCED}
    names = write_mission_files(tmp_path, log, frames=0)
    written = pd.read_csv(tmp_path / "unavoidable.csv")
    assert "unavoidable.csv" in names and written["situations"].sum() == log.summary["unavoidable"]
    assert set(written["mechanism"]) == {"forced"} and (written["required_m"] == STANDOFF_M).all()
    assert _mechanisms(log) == f": forced {len(log.unavoidable)}"  # the console's summary line
    polyline = run_mission(sc, "pso", seed=0, evaluation_rate=RATE, initial_budget_s=1.0, flyable=False, time_limit=30.0)
    assert polyline.unavoidable == () and _mechanisms(polyline) == ""  # the polyline mission does not classify


def _store(tmp_path, study: Study, rows: list[dict]) -> None:
    from experiments.io import write_csv, write_json
    from experiments.mission_studies import COLUMNS

    write_csv(tmp_path / f"{study.name}.csv", pd.DataFrame(rows, columns=list(COLUMNS)))
    write_json(tmp_path / f"{study.name}.json", {"commit": "abc"})


def _row(study: Study, seed: int, **kw) -> dict:
    base = {"study": study.name, "planner": study.planners[0], "seed": seed, "run": 0, "clock": study.clock,
            "rate": study.rate, "n_uavs": 5, "status": "completed", "clean": True, "collisions": 0,
            "separation_losses": 0, "out_of_bounds_m": 0.0, "min_clearance_m": 7.5, "replans": 3, "unavoidable": 0,
            "unavoidable_forced": 0, "unavoidable_defects": 0, "fallbacks": 1, "no_fallback": 0,
            "mean_length_m": 1000.0, "mean_arrival_s": 90.0, "sim_s": 100.0, "wall_s": 5.0, "wall_per_sim_s": 0.1}
    return {**base, **kw}


def test_the_explainer_flies_only_missions_with_situations_and_checks_them_against_the_store(tmp_path, monkeypatch):
    study = Study("tiny", (0, 1, 2, 3), rate=5000.0)
    # seed 3: no unavoidable situation but checks without a held fallback: flown again too
    stored = {1: _row(study, 1, unavoidable=2, unavoidable_defects=2), 2: _row(study, 2, unavoidable=1, unavoidable_defects=1),
              3: _row(study, 3, no_fallback=4)}
    _store(tmp_path, study, [_row(study, 0)] + list(stored.values()))
    flown = []
    ep = pd.DataFrame([{c: None for c in EPISODE_COLUMNS} | {"uav": "uav1", "mechanism": "newer_plan", "situations": 2}],
                      columns=list(EPISODE_COLUMNS))

    def fake(task):  # the stored outcome, as this code would fly it
        flown.append(task[2])
        return {**stored[task[2]], "wall_s": 9.0}, ep

    monkeypatch.setattr(mission_explain, "explain_task", fake)
    out = mission_explain.explain_study(study, tmp_path)
    assert flown == [1, 2, 3] and list(out["seed"]) == [1, 2, 3]
    assert list(out.columns[:4]) == list(mission_explain.KEY_COLUMNS)
    assert (tmp_path / "tiny-unavoidable.csv").is_file() and (tmp_path / "tiny-unavoidable.json").is_file()

    def drifted(task):
        return {**stored[task[2]], "replans": 4}, ep

    monkeypatch.setattr(mission_explain, "explain_task", drifted)
    with pytest.raises(mission_explain.StoreMismatch, match="replans"):
        mission_explain.explain_study(study, tmp_path)
    # after a change that acts only in unavoidable situations: the new outcomes replace the stored ones
    mission_explain.explain_study(study, tmp_path, update=True)
    from experiments.mission_studies import read_study

    back, meta = read_study(tmp_path / "tiny.csv")
    assert back["replans"].tolist() == [3, 4, 4, 4] and back["seed"].tolist() == [0, 1, 2, 3]
    assert meta["commit"] == "abc" and meta["updated"][-1]["missions"] == 3 and meta["updated"][-1]["changed"] == 3


def test_the_explainer_refuses_clocks_it_cannot_replay_and_missing_stores(tmp_path, capsys):
    with pytest.raises(ValueError, match="wall clock"):
        mission_explain.explain_study(STUDIES["wall"], tmp_path)
    with pytest.raises(SystemExit) as exc:
        mission_explain.main(["rate5000", "--out", str(tmp_path)])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "no store" in err


def test_a_stored_study_is_flown_again_exactly_and_its_situations_explained(tmp_path):
    from experiments.mission_studies import run_study
    from experiments.report_mission import unavoidable_section

    # seed 6 at 500/s has an unavoidable situation with `pso` (with the default planner, none:
    # its uav3 waits 2.5 s at the base for a feasible plan)
    study = Study("tiny", (6,), rate=500.0, initial_budget_s=0.5, planners=("pso",))
    stored = run_study(study, tmp_path).iloc[0]
    out = mission_explain.explain_study(study, tmp_path, argv=["tiny"])
    assert stored["unavoidable"] >= 1 and out["situations"].sum() == stored["unavoidable"]
    assert set(out["mechanism"]) <= {m.value for m in Mechanism} and (out["seed"] == 6).all()
    assert pd.read_csv(tmp_path / "tiny-unavoidable.csv").shape == out.shape
    text = "\n".join(unavoidable_section(tmp_path))
    assert "Unavoidable situations explained" in text and "`tiny`" in text and "1 missions flown again, as stored" in text
    header = next(line for line in text.splitlines() if line.startswith("| study"))
    assert "| fallback_flown | kept |" in header


def test_a_study_run_with_explain_writes_the_explanation_of_its_missions_as_flown(tmp_path):
    from experiments.mission_studies import main, run_study

    # the mission of the test above, explained as the study flies it: the same episodes
    study = Study("tiny", (6,), rate=500.0, initial_budget_s=0.5, planners=("pso",))
    first = run_study(study, tmp_path / "a")
    again = mission_explain.explain_study(study, tmp_path / "a")
    run_study(study, tmp_path / "b", explain=True, argv=["tiny", "--explain"])
    once = pd.read_csv(tmp_path / "b" / "tiny-unavoidable.csv")
    assert first.iloc[0]["unavoidable"] >= 1 and len(once) == len(again) > 0
    pd.testing.assert_frame_equal(once, pd.read_csv(tmp_path / "a" / "tiny-unavoidable.csv"))
    meta = json.loads((tmp_path / "b" / "tiny-unavoidable.json").read_text())
    assert meta["with_study"] and meta["missions"] == 1 and meta["command"].endswith("mission_studies tiny --explain")
    from experiments.report_mission import unavoidable_section

    assert "1 missions explained as the study flew them" in "\n".join(unavoidable_section(tmp_path / "b"))
    with pytest.raises(ValueError, match="explain"):
        run_study(study, tmp_path / "b", resume=True, explain=True)
    with pytest.raises(SystemExit) as exc:
        main(["rate5000", "--resume", "--explain", "--out", str(tmp_path)])
    assert exc.value.code == 2


def test_a_popup_appearing_around_a_flying_uav_is_a_forced_collision():
    # a pop-up appears at 20.05 s across the straight route, where the UAV then is (~290 m)
    sc = scenario([((50, 500, 60), (950, 500, 60))],
                  popups=[{"t": 20.05, "x": 300, "y": 500, "w": 200, "l": 200, "h": 300}])
    log = run_mission(sc, "pso", seed=0, evaluation_rate=RATE, initial_budget_s=1.0, time_limit=40.0)
    hit = log.events[log.events["kind"] == "collision"]
    assert log.summary["collisions"] == 1 and len(hit) == 1 and hit["t"].iloc[0] == pytest.approx(20.1)
    assert "hit pop-up 0" in hit["detail"].iloc[0] and "forced, it appeared at t = 20.05 s" in hit["detail"].iloc[0]
