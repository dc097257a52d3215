"""``MissionConfig(recheck_flight=True)``: a UAV that learns of a pop-up which leaves its
path outside the check margin but its flight inside the standoff replans at once
(``improve_flight``), instead of flying on toward it with only its fallback checked."""

from __future__ import annotations

from experiments.mission import run_mission
from experiments.scenarios import from_dict

RATE = 2000.0
BASE = {"name": "beside-a-popup", "bounds": [[0, 800], [0, 300], [0, 300]],
        "uav": [{"start": [50, 100, 100], "goal": [750, 100, 100]}]}
#: How far (m) the pop-up's face is from the flight at the pop-up: under the 5 m standoff,
#: beyond the check margin (half the 8.3 m clearance) from the path
GAP = 4.8


def _fly(sc, recheck: bool):
    # loiter_room off: the pop-up is placed beside the path planned without it
    return run_mission(sc, "pso", seed=0, evaluation_rate=RATE, initial_budget_s=1.0, recheck_flight=recheck,
                       loiter_room=False)


def _beside_a_popup():
    """A pop-up appearing at t = 1 s beside the UAV's route, its face GAP metres from where
    the UAV flies without it (the initial plan is made before it appears, so it is the same)."""
    tr = _fly(from_dict(BASE, "test"), False).trajectories
    near = tr[(tr.x > 390) & (tr.x < 410)]
    ymin = float(near.y.max()) + GAP
    return from_dict({**BASE, "popup": [{"box": [390, ymin, 0, 410, ymin + 60, 250], "t": 1.0}]}, "test")


def _after_detect(log) -> list[str]:
    ev = log.events
    first = ev.index[ev["kind"] == "detect"][0]
    return list(ev.loc[first + 1 :, "kind"])


def test_a_flight_under_the_standoff_of_a_newly_sensed_popup_is_replanned_at_once():
    sc = _beside_a_popup()
    on = _fly(sc, True)
    kinds = _after_detect(on)
    ev = on.events
    assert kinds[0] == "replan" and "fallback" not in kinds
    assert ev.loc[ev["kind"] == "replan", "detail"].iloc[0].startswith("improve: the adopted path flies")
    assert on.summary["clean"] and on.summary["min_clearance_m"] >= 5.0
    assert on.summary["recheck_flight"] is True
    # off (the default): no conflict (the path is outside the check margin), the flight is not
    # judged again; the UAV flies on toward the pop-up until its fallback check acts
    off = _fly(sc, False)
    assert "conflict" not in _after_detect(off) and _after_detect(off)[0] != "replan"
    assert off.summary["recheck_flight"] is False
