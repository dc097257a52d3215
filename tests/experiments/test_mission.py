"""The multi-UAV mission: pop-up replanning, head-on deconfliction, unavoidable situations,
moving obstacles, and an exact check of every trajectory step (evaluation clock: deterministic).
These pin the polyline mission (``flyable=False``); the flyable default is tested in
``test_mission_flyable.py``."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from experiments.mission import (
    EVENT_COLUMNS,
    TRAJECTORY_COLUMNS,
    EventKind,
    MissionConfig,
    MissionSim,
    MissionStatus,
    check_trajectories,
    run_mission,
    time_to_maneuver,
)
from experiments.scenarios import from_dict

RATE = 2000.0


def scenario(uavs, popups=(), moving=(), obstacles=(), **top):
    data = {
        "name": "test",
        "bounds": [[0, 1000], [0, 1000], [0, 600]],
        "uav": [{"start": list(s), "goal": list(g)} for s, g in uavs],
        "popup": [dict(p) for p in popups],
        "moving": [dict(m) for m in moving],
        "obstacle": [dict(o) for o in obstacles],
        **top,
    }
    return from_dict(data, "test")


def fly(sc, **kw):
    kw.setdefault("evaluation_rate", RATE)
    kw.setdefault("initial_budget_s", 1.0)
    kw.setdefault("flyable", False)
    return run_mission(sc, "pso", seed=kw.pop("seed", 0), **kw)


def kinds(log, kind, uav=None):
    ev = log.events
    sel = ev["kind"] == kind
    if uav is not None:
        sel &= ev["uav"] == uav
    return ev[sel]


def test_popup_on_path_triggers_exactly_one_replan_and_is_avoided():
    # a tall pop-up on the straight route, appearing when the UAV is ~200 m away
    sc = scenario([((50, 500, 100), (950, 500, 100))], popups=[{"x": 400, "y": 500, "w": 60, "l": 80, "h": 450, "t": 10.0}])
    log = fly(sc)
    det = kinds(log, "detect")
    assert len(det) == 1 and "pop-up 0" in det["detail"].iloc[0]
    rep = kinds(log, "replan")
    assert len(rep) == 1, log.events.to_string()
    r = rep.iloc[0]
    assert "pop-up 0" in r["detail"]
    # detected at the sensor range: T_c about (100 m - clearance) / V, T_m < T_c, budget = T_m
    assert 0 < r["t_maneuver"] < r["t_collide"] < 100 / 12
    assert r["budget_s"] == pytest.approx(r["t_maneuver"])
    assert math.isfinite(r["cost"]) and r["planner_s"] >= 0
    assert r["t"] >= det["t"].iloc[0]
    s = log.summary
    assert s["status"] == "completed" and s["all_reached_goal"]
    assert s["collisions"] == 0 and s["unavoidable"] == 0
    assert s["uavs"][0]["replans"] == 1
    assert s["min_clearance_m"] > 0
    assert check_trajectories(sc, log.trajectories).empty
    assert len(kinds(log, "arrival")) == 1


def test_two_uavs_head_on_resolve_their_conflict():
    sc = scenario([((100, 500, 100), (900, 500, 100)), ((900, 500, 100), (100, 500, 100))])
    log = fly(sc)
    conflicts = kinds(log, "conflict")
    assert len(conflicts) >= 1
    # priority: the lower-priority UAV (index 1) replans around UAV 0's shared plan
    assert set(conflicts["uav"]) == {1}
    assert conflicts["detail"].str.contains("uav0 plan").all()  # one UAV name: uav0, as in figures and console
    assert not log.events["detail"].str.contains("UAV [0-9]").any()
    assert len(kinds(log, "replan", uav=1)) >= 1 and len(kinds(log, "replan", uav=0)) == 0
    s = log.summary
    assert s["status"] == "completed" and s["all_reached_goal"]
    assert s["separation_losses"] == 0
    assert s["min_separation_m"] >= sc.separation
    # without coordination they would have met: the straight lines cross head-on
    pos = log.trajectories
    a = pos[pos.uav == 0].set_index("t")[["x", "y", "z"]]
    b = pos[pos.uav == 1].set_index("t")[["x", "y", "z"]]
    common = a.index.intersection(b.index)
    d = np.linalg.norm(a.loc[common].to_numpy() - b.loc[common].to_numpy(), axis=1)
    assert d.min() >= sc.separation


def test_uavs_outside_comm_range_sense_each_other_as_moving_obstacles():
    sc = scenario([((100, 500, 100), (900, 500, 100)), ((900, 500, 100), (100, 500, 100))], comm_range=0.0)
    log = fly(sc)
    conflicts = kinds(log, "conflict")
    assert len(conflicts) >= 1
    assert conflicts["detail"].str.contains("sensed").all()
    s = log.summary
    assert s["all_reached_goal"] and s["collisions"] == 0


def test_unavoidable_situation_is_reported_never_hidden():
    # a pop-up appears 10 m in front of the UAV: far too close to turn or climb away
    sc = scenario([((100, 500, 100), (900, 500, 100))], popups=[{"box": [232, 420, 0, 290, 580, 500], "t": 10.0}])
    log = fly(sc)
    un = kinds(log, "unavoidable")
    assert len(un) >= 1
    assert (un["t_maneuver"] <= 0).all()
    assert un["detail"].str.contains("too close").all()
    s = log.summary
    assert s["unavoidable"] == len(un) == s["uavs"][0]["unavoidable"]
    # the UAV still tried: a best-effort replan with the tiny budget follows
    rep = log.events[log.events["kind"].isin(["replan", "replan_failed"])]
    assert (rep["budget_s"] <= 0.05 + 1e-12).any()
    # whatever happened next is in the summary and agrees with the exact check
    hits = check_trajectories(sc, log.trajectories)
    assert (s["collisions"] > 0) == (not hits.empty)
    if s["collisions"]:
        assert s["status"] == "collided" and not s["all_reached_goal"]


def test_moving_obstacle_is_sensed_and_avoided_where_it_will_be():
    # a box crossing the route from the south, timed to meet the UAV near x = 500
    sc = scenario(
        [((50, 500, 100), (950, 500, 100))],
        moving=[{"box": [470, 280, 0, 530, 340, 400], "velocity": [0.0, 5.0, 0.0], "t": 0.0}],
    )
    # without avoidance the straight line would hit it: check with the exact timed model
    line = np.array([[50.0, 500, 100], [950.0, 500, 100]])
    from planners.timed import timed_box_array, timed_violations

    assert timed_violations(line, timed_box_array(sc.world.moving), speed=12.0)[0] > 0
    log = fly(sc)
    assert len(kinds(log, "detect")) == 1 and "moving obstacle 0" in kinds(log, "detect")["detail"].iloc[0]
    assert len(kinds(log, "replan")) >= 1
    s = log.summary
    assert s["all_reached_goal"] and s["collisions"] == 0
    assert check_trajectories(sc, log.trajectories).empty


def test_every_trajectory_step_checked_exactly_against_the_scenario():
    sc = scenario(
        [((50, 300, 80), (950, 700, 120)), ((50, 700, 90), (950, 300, 60))],
        obstacles=[{"x": 500, "y": 500, "w": 120, "l": 120, "h": 300}],
        popups=[{"x": 300, "y": 380, "w": 50, "l": 50, "h": 350, "t": 5.0}],
    )
    log = fly(sc)
    traj = log.trajectories
    assert list(traj.columns) == list(TRAJECTORY_COLUMNS)
    assert list(log.events.columns) == list(EVENT_COLUMNS)
    # the slow reference loop over every step and every obstacle present at that time
    ref = check_trajectories(sc, traj, reference=True)
    fast = check_trajectories(sc, traj)
    pd.testing.assert_frame_equal(ref.reset_index(drop=True), fast.reset_index(drop=True))
    assert ref.empty == (log.summary["collisions"] == 0)
    # each step is flown at the constant speed (a chord of an arc of length V dt)
    for _, g in traj.groupby("uav"):
        step = np.linalg.norm(np.diff(g[["x", "y", "z"]].to_numpy(), axis=0), axis=1)
        moving = step[step > 0]
        assert np.all(moving <= sc.speed * 0.1 + 1e-9)
        assert np.all(moving >= sc.speed * 0.1 * 0.95)
    # a path cut through the static obstacle is caught by the same exact check
    bad = traj.copy()
    bad.loc[bad.uav == 0, ["x", "y", "z"]] = np.linspace([50, 500, 100], [950, 500, 100], (bad.uav == 0).sum())
    assert not check_trajectories(sc, bad).empty


def test_evaluation_clock_is_bit_for_bit_reproducible():
    sc = scenario([((50, 500, 100), (950, 500, 100))], popups=[{"x": 400, "y": 500, "w": 60, "l": 80, "h": 450, "t": 10.0}])
    a, b = fly(sc, seed=3), fly(sc, seed=3)
    pd.testing.assert_frame_equal(a.trajectories, b.trajectories, check_exact=True)
    ev_a = a.events.drop(columns=["planner_s"])
    ev_b = b.events.drop(columns=["planner_s"])
    pd.testing.assert_frame_equal(ev_a, ev_b, check_exact=True)


def test_step_interface_and_time_limit():
    sc = scenario([((50, 500, 100), (950, 500, 100))])
    sim = MissionSim(sc, "pso", seed=0, evaluation_rate=RATE, initial_budget_s=0.5, time_limit=5.0, flyable=False)
    first = sim.reset(seed=0)
    assert [e.kind for e in first] == [EventKind.PLAN]
    n = 0
    while not sim.finished:
        sim.step()
        n += 1
    assert n == 50
    assert sim.status is MissionStatus.TIME_LIMIT
    log = sim.log()
    assert log.summary["status"] == "time_limit"
    assert len(kinds(log, "time_limit")) == 1
    assert not log.summary["all_reached_goal"]


def test_time_to_maneuver_formula():
    # level flight along +x toward a 60 m wide box: w = 30 m > R, gained at <= 60 deg: x_m = 30 / tan 60
    box = np.array([100.0, -30, 0, 160, 30, 400])
    tm, how = time_to_maneuver(8.0, np.array([100.0, 0, 100]), np.array([1.0, 0, 0]), box,
                               speed=12.0, turn_radius=14.68, max_climb=math.radians(40), settle_s=0.5)
    assert how == "turn"
    assert tm == pytest.approx(8.0 - 30.0 / math.tan(math.radians(60)) / 12.0 - 0.5)
    # a low box is cheaper to climb over: 10 m at 40 deg
    low = np.array([100.0, -300, 0, 160, 300, 110])
    tm2, how2 = time_to_maneuver(8.0, np.array([100.0, 0, 100]), np.array([1.0, 0, 0]), low,
                                 speed=12.0, turn_radius=14.68, max_climb=math.radians(40), settle_s=0.5)
    assert how2 == "climb"
    assert tm2 == pytest.approx(8.0 - 10.0 / math.tan(math.radians(40)) / 12.0 - 0.5)


def test_bad_options_raise_clear_errors():
    sc = scenario([((50, 500, 100), (950, 500, 100))])
    with pytest.raises(ValueError, match="unknown planner"):
        MissionSim(sc, "nope")
    with pytest.raises(ValueError, match="evaluation_rate"):
        MissionSim(sc, "pso", evaluation_rate=-1.0)
    with pytest.raises(ValueError, match="dt"):
        MissionSim(sc, "pso", dt=0.0)
    with pytest.raises(ValueError, match="planner factory"):
        MissionSim(sc, lambda seed: None)  # a factory needs a name (the summary records it)
    with pytest.raises(ValueError, match="config or option keywords"):
        MissionSim(sc, "pso", config=MissionConfig(), dt=0.2)
    with pytest.raises(TypeError):
        MissionSim(sc, "pso", no_such_option=1)


def test_report_mission_section_quick(tmp_path):
    from experiments.report_mission import write_mission_section
    from experiments.scenarios import scaled_scenario

    text = write_mission_section(tmp_path, quick=True)
    assert "mission.html" in text  # the interactive view is linked from the report
    root = tmp_path / "mission"
    for name in ("default/summary.json", "default/events.csv", "default/trajectories.csv", "default/scenario.toml",
                 "default/mission.png", "default/mission.gif", "consistency.csv", "consistency.png", "scale.csv", "scale.png"):
        assert (root / name).stat().st_size > 0, name
    assert "### Consistency over 1 seeds" in text and "](mission/default/mission.png)" in text
    scale = pd.read_csv(root / "scale.csv")
    assert list(scale["n_uavs"]) == [5] and scale["sim_s"].iloc[0] == pytest.approx(20.0)
    big = scaled_scenario(50, 0)
    assert len(big.uavs) == 50 and len(big.world.obstacles) == 150 and len(big.world.popups) == 50
    for u in big.uavs:
        assert big.world.contains(u.start) and big.world.contains(u.goal)
    # as in paper(): no pop-up is dropped onto a UAV's nominal position (100 m, a 30 % lag allowed)
    from experiments.scenarios.generate import POPUP_CLEAR, clear_of_nominal
    starts, goals = [u.start for u in big.uavs], [u.goal for u in big.uavs]
    assert all(clear_of_nominal(b, starts, goals, t, 12.0, POPUP_CLEAR) for t, b in big.world.popups)
    with pytest.raises(ValueError, match="n_uavs"):
        scaled_scenario(0)


def test_all_attempts_of_a_plan_share_its_budget():
    """Flight-check retries never give a plan more than its budget (R * T_m evaluations)."""
    from experiments.mission import RegistryPlanner
    from experiments.scenarios import paper

    calls = []
    inner = RegistryPlanner("pso-paper-params")

    class Counting:
        def __init__(self, planner, sim_t):
            self.planner, self.sim_t = planner, sim_t

        def solve(self, problem, budget, **kw):
            res = self.planner.solve(problem, budget, **kw)
            calls.append((self.sim_t[0], budget.evaluations, res.evaluations))
            return res

    class CountingFactory:
        name = "counting"

        def __call__(self, seed):
            return Counting(inner(seed), sim_t)

    sim_t = [0.0]
    sim = MissionSim(paper(0), CountingFactory(), seed=0, evaluation_rate=RATE, initial_budget_s=1.0, flyable=False)
    assert sim.log().summary["planner"] == "counting"
    while not sim.finished:
        sim_t[0] = sim.t
        sim.step()
    log = sim.log()
    rows = log.events[log.events["kind"].isin(["plan", "replan", "replan_failed"])]
    assert len(rows) > 5 and calls
    by_t = pd.DataFrame(calls, columns=["t", "given", "used"]).groupby("t").sum()
    for t, r in by_t.iterrows():
        budgets = rows.loc[np.isclose(rows["t"], t + (sim.dt if t > 0 else 0.0)), "budget_s"]
        if t == 0.0:
            budgets = rows.loc[rows["t"] == 0.0, "budget_s"]
        allowed = sum(max(1, round(RATE * b)) for b in budgets) + len(budgets) * 4  # rounding of the shares
        assert r["used"] <= allowed, (t, r.to_dict(), list(budgets))


def test_initial_plans_keep_clear_of_the_other_uavs_departures():
    sc = scenario([((50, 500, 100), (950, 500, 100)), ((60, 560, 100), (950, 900, 100))])
    with_dep = fly(sc)
    without = fly(sc, departure_s=0.0)
    plan0 = kinds(with_dep, "plan", uav=0)["detail"].iloc[0]
    assert "1 timed boxes of other UAVs" in plan0
    assert "0 timed boxes of other UAVs" in kinds(without, "plan", uav=0)["detail"].iloc[0]
    assert with_dep.summary["all_reached_goal"] and with_dep.summary["separation_losses"] == 0
    with pytest.raises(ValueError, match="departure_s"):
        MissionSim(sc, "pso", departure_s=-1.0)


def test_paper_popups_never_appear_next_to_a_uav_nominal_position():
    from experiments.scenarios import paper

    for seed in range(20):
        sc = paper(seed)
        assert len(sc.world.popups) == 5
        for t, b in sc.world.popups:
            lo, hi = np.array(b.as_array()[:3]), np.array(b.as_array()[3:])
            for u in sc.uavs:
                s, g = np.array(u.start), np.array(u.goal)
                f1 = min(1.0, 12.0 * t / np.linalg.norm(g - s))
                for f in np.linspace(0.7 * f1, f1, 7):
                    p = s + f * (g - s)
                    d = np.linalg.norm(np.maximum(0.0, np.maximum(lo - p, p - hi)))
                    assert d >= 100.0 - 1e-9, (seed, t, d)


def test_plan_attempts_are_ordered_by_feasibility_then_flight_then_cost():
    from types import SimpleNamespace as NS

    from experiments.mission.flight import Flight as _Flight
    from experiments.mission.flight import better_candidate as _better_candidate

    def cand(feasible, margin, cost, t_contact=math.inf):
        return (_Flight(margin, t_contact), NS(feasible=feasible, cost=cost), None)

    good = 7.0
    assert _better_candidate(cand(True, 0.0, 900, 5.0), cand(False, -1.0, math.inf), good)
    assert _better_candidate(cand(True, 8.0, 1200), cand(True, 3.0, 800), good)  # a good flight beats a cheaper close one
    assert _better_candidate(cand(True, 9.0, 800), cand(True, 8.0, 900), good)  # among good flights, the cheaper
    assert _better_candidate(cand(True, 2.0, 900), cand(True, 0.0, 800, 30.0), good)  # not touching beats touching
    assert _better_candidate(cand(True, 0.0, 900, 12.0), cand(True, 0.0, 800, 4.0), good)  # the later contact
    assert not _better_candidate(cand(False, -1.0, math.inf), cand(False, -1.0, math.inf), good)


def test_consistency_study_does_not_depend_on_the_workers():
    from experiments.report_mission import consistency_study

    one = consistency_study([1, 2], rate=RATE, initial_budget_s=1.0, workers=1)
    two = consistency_study([1, 2], rate=RATE, initial_budget_s=1.0, workers=2)
    cols = [c for c in one.columns if c != "wall_s"]
    pd.testing.assert_frame_equal(one[cols], two[cols], check_exact=True)
    with pytest.raises(ValueError, match="workers"):
        consistency_study([1], workers=0)


def test_inside_the_margin_without_a_predicted_contact_is_a_margin_event_not_a_replan():
    # a pop-up appears right beside the UAV, 9 m north of the track it flies: inside the
    # checked margin (0.8 x 14.7 m here), too late to leave it, but the flight keeps more
    # than half the clearance (7.3 m) from it
    route = [((50, 500, 100), (950, 500, 100))]
    free = fly(scenario(route), check_fraction=0.8).trajectories
    t_pop = 30.8
    x_now = float(free.loc[np.isclose(free["t"], t_pop), "x"].iloc[0])
    near = free[(free["x"] >= x_now - 20) & (free["x"] <= x_now + 40)]
    y0 = float(near["y"].max()) + 9.0
    sc = scenario(route, popups=[{"box": [x_now - 20, y0, 0, x_now + 40, y0 + 50, 300], "t": t_pop}])
    log = fly(sc, check_fraction=0.8)
    margin = kinds(log, "margin")
    assert len(margin) == 1, log.events.to_string()
    assert "pop-up 0" in margin["detail"].iloc[0] and (margin["t_maneuver"] <= 0).all()
    assert len(kinds(log, "unavoidable")) == 0 and len(kinds(log, "replan")) == 0
    s = log.summary
    assert s["all_reached_goal"] and s["collisions"] == 0
    assert 0.5 * s["clearance_m"] <= s["min_clearance_m"] <= 9.0 + 1e-6
    assert check_trajectories(sc, log.trajectories).empty


def test_scenario_as_flown_keeps_a_replayable_file():
    import tomllib

    from experiments.mission.files import scenario_as_flown
    from experiments.scenarios import from_dict

    near = scenario([((50, 500, 100), (950, 500, 100))], obstacles=[{"box": [60, 520, 0, 120, 560, 300]}])
    text = scenario_as_flown(near, 14.68)  # the start is 22.4 m from the box: 14.68 m is fine
    assert from_dict(tomllib.loads(text)).clearance == 14.68
    text = scenario_as_flown(near, 25.0)  # within 25 m: the reader would refuse it, so the file keeps 0.0
    assert text.startswith("# flown with clearance = 25.0 m")
    assert from_dict(tomllib.loads(text)).clearance == 0.0


def test_events_table_rounds_times_only():
    from experiments.mission.files import events_table

    log = fly(scenario([((50, 500, 100), (950, 500, 100))], popups=[{"x": 400, "y": 500, "w": 60, "l": 80, "h": 450, "t": 10.0}]))
    ev = log.events
    out = events_table(ev)
    assert (out["t"] == np.round(ev["t"], 6)).all() and (out["detail"] == ev["detail"]).all()
    assert not (ev["t"] == np.round(ev["t"], 6)).all()  # the simulated clock does accumulate dt
    assert np.allclose(out["t_collide"], ev["t_collide"], atol=5e-7, equal_nan=True)
