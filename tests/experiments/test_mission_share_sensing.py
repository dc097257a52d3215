"""``share_sensing``: a UAV tells the UAVs within communication range of the obstacles it senses."""

from __future__ import annotations

import pytest

from experiments.mission import MissionSim
from experiments.scenarios import from_dict


def _sim(share: bool, uav1_y: float = 560.0) -> MissionSim:
    # uav0 flies east along y = 400 toward a pop-up on its route; uav1 flies along y = uav1_y,
    # never within sensor range (100 m) of the pop-up
    sc = from_dict({"name": "test", "bounds": [[0, 1000], [0, 1000], [0, 600]],
                    "uav": [{"start": [100, 400, 100], "goal": [950, 400, 100]},
                            {"start": [100, uav1_y, 100], "goal": [950, uav1_y, 100]}],
                    "popup": [{"box": [350, 370, 0, 420, 430, 300], "t": 1.0}]}, "test")
    return MissionSim(sc, "pso", seed=0, evaluation_rate=2000.0, initial_budget_s=0.5, share_sensing=share)


def _run(sim: MissionSim, until: float) -> None:
    while not sim.finished and sim.t < until:
        sim.step()


@pytest.mark.parametrize("share", [False, True])
def test_a_sensed_popup_is_told_to_the_uavs_in_communication_range(share):
    sim = _sim(share)
    _run(sim, 25.0)
    u0, u1 = sim.uavs
    assert 0 in u0.known_popups
    ev = sim.log().events
    told = ev[ev["detail"].str.contains("told by uav0", regex=False)]
    if share:
        assert 0 in u1.known_popups and list(told["uav"]) == [1]
        t_sensed = float(ev.loc[(ev["uav"] == 0) & (ev["kind"] == "detect"), "t"].min())
        assert float(told["t"].iloc[0]) == pytest.approx(t_sensed)  # uav1 senses after uav0 in the same step
        assert u1.first_seen[next(k for k in u1.first_seen)] > sim.scenario.sensor_range
        assert sim.log().summary["share_sensing"]
    else:
        assert 0 not in u1.known_popups and told.empty


def test_a_uav_out_of_communication_range_is_not_told():
    sim = _sim(True, uav1_y=900.0)  # 500 m from uav0 (range 250 m)
    _run(sim, 25.0)
    assert 0 in sim.uavs[0].known_popups and 0 not in sim.uavs[1].known_popups

def test_the_polyline_mission_never_shares():
    sim = MissionSim(_sim(True).scenario, "pso", seed=0, evaluation_rate=2000.0, initial_budget_s=0.5, flyable=False)
    _run(sim, 25.0)
    assert 0 not in sim.uavs[1].known_popups and sim.log().summary["share_sensing"] is False


def test_the_cli_turns_sharing_off_and_refuses_it_for_polylines(tmp_path, capsys):
    import json

    from experiments.cli import main
    from experiments.scenarios import to_toml

    path = tmp_path / "s.toml"
    path.write_text(to_toml(_sim(True).scenario))
    out = tmp_path / "out"
    args = ["mission", "--scenario", str(path), "--evaluation-rate", "2000", "--initial-budget", "0.5",
            "--frames", "0", "--out", str(out)]
    assert main(args + ["--no-share-sensing"]) == 0
    assert json.loads((out / "summary.json").read_text())["share_sensing"] is False
    assert "share_sensing = false" in (out / "scenario.toml").read_text()
    capsys.readouterr()
    assert main(args + ["--no-share-sensing", "--polyline", "--out", str(tmp_path / "p")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--no-share-sensing" in err[0] and not (tmp_path / "p").exists()
