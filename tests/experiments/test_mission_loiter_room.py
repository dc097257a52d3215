"""``MissionConfig(loiter_room=True)``, the default: plans prefer paths with room for the
fallback loiter, so the UAV goes around a street it could fly through but not turn in."""

from __future__ import annotations

from experiments.mission import run_mission
from experiments.scenarios import from_dict

RATE = 2000.0
#: Two blocks 200 m long with a 40 m street between them on the straight line (passable at
#: the 8.3 m clearance, too narrow for a 17.6 m loiter), open lanes 100 m wide beyond them.
STREET = {"name": "street", "bounds": [[0, 800], [0, 400], [0, 200]],
          "uav": [{"start": [50, 200, 60], "goal": [750, 200, 60]}],
          "obstacle": [{"box": [300, 100, 0, 500, 180, 200]}, {"box": [300, 220, 0, 500, 300, 200]}]}


def _fly(**room):
    return run_mission(from_dict(STREET, "test"), "pso", seed=0, evaluation_rate=RATE, initial_budget_s=1.0,
                       time_limit=90.0, **room)


def test_the_plan_goes_around_a_street_without_room_to_loiter():
    on = _fly()  # the default
    tr = on.trajectories
    y = float(tr[(tr.x > 390) & (tr.x < 410)].y.mean())
    assert y < 100.0 or y > 300.0  # around a block, not through the street
    assert on.summary["status"] == "completed" and on.summary["clean"] and on.summary["fallbacks"] == 0
    assert on.summary["loiter_room"] is True and on.summary["min_clearance_m"] >= 5.0
    # off: the plan takes the street, where no fallback fits beyond the entrance,
    # so the UAV loiters before it, replans the same way, and is not home at the time limit
    off = _fly(loiter_room=False)
    ev = off.events
    starts = ev.loc[ev["kind"] == "fallback", "detail"].str.extract(r"from \[([0-9.]+),")[0].astype(float)
    assert len(starts) >= 2 and (starts < 300.0).all()
    assert off.summary["status"] == "time_limit" and off.summary["loiter_room"] is False
