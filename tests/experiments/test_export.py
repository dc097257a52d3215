"""uavplan export: the files against QGroundControl's documented format, pymavlink's reader and
hand-written WGS-84 formulas; plan and mission folders; bad input through the CLI."""

import json

import numpy as np
import pandas as pd
import pytest
from pymavlink import mavwp

from experiments.cli import main
from experiments.export import FIRMWARES, prepare, read_folder
from experiments.export.geometry import simplify
from experiments.export.source import plans_frame
from experiments.scenarios import from_dict, to_toml
from test_geodetic import hand_geodetic_to_enu

ORIGIN = [47.397742, 8.545594, 488.0]

# QGroundControl's plan-file documentation (docs/en/qgc-dev-guide/file_formats/plan.md): the top
# level, the mission object with its one SimpleItem, and a polygon geofence entry.
QGC_DOC_PLAN = json.loads("""
{
  "fileType": "Plan",
  "geoFence": {"circles": [], "polygons": [], "version": 2},
  "groundStation": "QGroundControl",
  "mission": {
    "cruiseSpeed": 15,
    "firmwareType": 12,
    "globalPlanAltitudeMode": 1,
    "hoverSpeed": 5,
    "items": [
      {
        "AMSLAltAboveTerrain": null, "Altitude": 50, "AltitudeMode": 0, "autoContinue": true,
        "command": 22, "doJumpId": 1, "frame": 3,
        "params": [15, 0, 0, null, 47.3985099, 8.5451002, 50],
        "type": "SimpleItem"
      }
    ],
    "plannedHomePosition": [47.3977419, 8.545594, 487.989],
    "vehicleType": 2,
    "version": 2
  },
  "rallyPoints": {"points": [], "version": 2},
  "version": 1
}
""")
QGC_DOC_POLYGON = {"inclusion": True, "polygon": [[47.39807773798406, 8.543834631785785], [47.39983519888905, 8.550024648373267],
                                                  [47.39641100087146, 8.54499282423751], [47.395590322265186, 8.539435808992085]],
                   "version": 1}

SCENARIO = {
    "name": "tiny",
    "bounds": [[0, 1000], [0, 1000], [0, 300]],
    "speed": 14.0,
    "obstacle": [{"x": 500, "y": 500, "w": 100, "l": 200, "h": 150}, {"box": [100, 700, 50, 200, 800, 90]}],
    "popup": [{"x": 300, "y": 300, "w": 40, "l": 40, "h": 120, "t": 12.5}],
    "moving": [{"x": 800, "y": 200, "w": 20, "l": 20, "h": 60, "velocity": [0.0, 3.0, 0.0], "t": 4.0}],
    "uav": [{"start": [50, 60, 40], "goal": [950, 900, 80]}, {"start": [50, 900, 50], "goal": [950, 60, 50]}],
}
PATH = np.array([[50, 60, 40], [300, 150, 90], [450, 300, 170], [700, 650, 160], [950, 900, 80]], dtype=float)


def scenario_toml(origin=ORIGIN) -> str:
    text = to_toml(from_dict(SCENARIO, "tiny.toml"))
    return text if origin is None else f"origin = {origin}\n" + text


def plan_folder(tmp_path, *, origin=ORIGIN, **extra):
    d = tmp_path / "plan"
    d.mkdir()
    pd.DataFrame({"index": range(len(PATH)), "x": PATH[:, 0], "y": PATH[:, 1], "z": PATH[:, 2]}).to_csv(d / "path.csv", index=False)
    info = {"scenario": "tiny.toml", "uav": 0, "scenario_toml": scenario_toml(origin), **extra}
    (d / "result.json").write_text(json.dumps(info))
    return d


def mission_folder(tmp_path, *, with_plans=True):
    d = tmp_path / "mission"
    d.mkdir()
    (d / "scenario.toml").write_text(scenario_toml())
    t = np.linspace(0.0, 100.0, 1001)
    rows = []
    for uav, (a, b) in enumerate([(PATH[0], PATH[-1]), (np.array([50, 900, 50.0]), np.array([950, 60, 50.0]))]):
        s = t / t[-1]
        xyz = a + s[:, None] * (b - a)
        xyz[:, 2] += 30 * np.sin(np.pi * s)  # a curved climb: the simplification must keep points
        rows.append(pd.DataFrame({"t": t, "uav": uav, "x": xyz[:, 0], "y": xyz[:, 1], "z": xyz[:, 2],
                                  "psi": 0.0, "theta": 0.0, "phi": 0.0, "eta": 0.0}))
    pd.concat(rows).to_csv(d / "trajectories.csv", index=False)
    pd.DataFrame(columns=["t", "uav", "kind", "detail"]).to_csv(d / "events.csv", index=False)
    (d / "summary.json").write_text(json.dumps({"uavs": []}))
    if with_plans:
        plans = [{"uav": 0, "t": 0.0, "kind": "plan", "path": PATH},
                 {"uav": 1, "t": 0.0, "kind": "plan", "path": np.array([[50, 900, 50], [500, 450, 200], [950, 60, 50.0]])},
                 {"uav": 0, "t": 30.0, "kind": "replan", "path": PATH[2:] + 1.0}]
        plans_frame(plans).to_csv(d / "plans.csv", index=False)
    return d


def export(args, capsys):
    rc = main(["export", *map(str, args)])
    return rc, capsys.readouterr()


# --- the files -------------------------------------------------------------------------------


def test_plan_file_has_the_documented_structure(tmp_path, capsys):
    rc, _ = export(["--from", plan_folder(tmp_path), "--out", tmp_path / "out", "--firmware", "px4"], capsys)
    assert rc == 0
    plan = json.loads((tmp_path / "out" / "path.plan").read_text())
    doc = QGC_DOC_PLAN
    assert set(plan) == set(doc) and plan["fileType"] == "Plan" and plan["version"] == 1
    m = plan["mission"]
    assert set(m) == set(doc["mission"]) and m["version"] == 2
    assert m["firmwareType"] == 12 and m["vehicleType"] == 1  # PX4, MAV_TYPE_FIXED_WING
    assert m["cruiseSpeed"] == 14.0 and m["globalPlanAltitudeMode"] == 1
    assert len(m["plannedHomePosition"]) == 3
    assert plan["geoFence"] == doc["geoFence"] and plan["rallyPoints"] == doc["rallyPoints"]
    items = m["items"]
    for k, it in enumerate(items, start=1):
        assert it["type"] == "SimpleItem" and it["doJumpId"] == k and it["autoContinue"] is True
        assert len(it["params"]) == 7
        if it["frame"] == 3:
            assert set(it) == set(doc["mission"]["items"][0])
            assert it["AltitudeMode"] == 1 and it["Altitude"] == it["params"][6]
    takeoff, *wps, end = items
    assert takeoff["command"] == 22 and takeoff["params"][3] is None
    assert [w["command"] for w in wps] == [16] * (len(PATH) - 1) and all(w["frame"] == 3 for w in wps)
    assert all(w["params"][3] is None for w in wps)  # yaw unused
    assert end["command"] == 17 and end["params"][4:6] == wps[-1]["params"][4:6]  # PX4: loiter at the goal


def test_ardupilot_ends_with_rtl(tmp_path, capsys):
    rc, _ = export(["--from", plan_folder(tmp_path), "--out", tmp_path / "out"], capsys)
    assert rc == 0
    m = json.loads((tmp_path / "out" / "path.plan").read_text())["mission"]
    assert m["firmwareType"] == 3
    end = m["items"][-1]
    assert end["command"] == 20 and end["frame"] == 2 and end["params"] == [None] * 4 + [0.0] * 3 and "Altitude" not in end


def test_waypoints_load_with_pymavlink_with_the_same_count_and_coordinates(tmp_path, capsys):
    rc, _ = export(["--from", plan_folder(tmp_path), "--out", tmp_path / "out"], capsys)
    assert rc == 0
    text = (tmp_path / "out" / "path.waypoints").read_text()
    lines = text.splitlines()
    assert lines[0] == "QGC WPL 110" and all(len(r.split("\t")) == 12 for r in lines[1:])
    loader = mavwp.MAVWPLoader()
    n = loader.load(str(tmp_path / "out" / "path.waypoints"))
    items = json.loads((tmp_path / "out" / "path.plan").read_text())["mission"]["items"]
    assert n == loader.count() == 1 + len(items)  # home, then the .plan's items
    home = loader.wp(0)
    assert (home.seq, home.current, home.frame, home.command) == (0, 1, 0, 16)
    plan_home = json.loads((tmp_path / "out" / "path.plan").read_text())["mission"]["plannedHomePosition"]
    assert np.allclose([home.x, home.y], plan_home[:2], atol=1e-9, rtol=0) and abs(home.z - plan_home[2]) < 1e-4
    for k, it in enumerate(items, start=1):
        w = loader.wp(k)
        assert (w.seq, w.frame, w.command) == (k, it["frame"], it["command"])
        expected = [0.0 if v is None else v for v in it["params"]]
        got = [w.param1, w.param2, w.param3, w.param4, w.x, w.y, w.z]
        assert np.allclose(got[4:6], expected[4:6], atol=1e-9, rtol=0)  # degrees: 0.1 mm
        assert np.allclose(got[6], expected[6], atol=1e-4, rtol=0)


def test_exported_waypoints_lie_within_5_cm_of_the_planned_points(tmp_path, capsys):
    """Converted back with hand-written WGS-84 formulas, not pymap3d; altitude = home MSL + relative."""
    rc, _ = export(["--from", plan_folder(tmp_path), "--out", tmp_path / "out"], capsys)
    assert rc == 0
    loader = mavwp.MAVWPLoader()
    loader.load(str(tmp_path / "out" / "path.waypoints"))
    home_alt = loader.wp(0).z
    pts = [loader.wp(k) for k in range(1, loader.count() - 1)]  # takeoff (the start) and the waypoints
    back = np.array([hand_geodetic_to_enu(w.x, w.y, home_alt + w.z, *ORIGIN) for w in pts])
    assert back.shape == PATH.shape
    assert np.abs(back - PATH).max() < 0.05
    h = hand_geodetic_to_enu(loader.wp(0).x, loader.wp(0).y, home_alt, *ORIGIN)
    assert np.abs(h - [PATH[0, 0], PATH[0, 1], 0.0]).max() < 0.05  # home: the ground below the start
    # the relative altitudes are not simply z: the Earth curves away below the ENU plane
    assert abs(pts[-1].z - PATH[-1, 2]) > 0.05


def test_geojson_has_the_route_and_every_box(tmp_path, capsys):
    rc, _ = export(["--from", plan_folder(tmp_path), "--out", tmp_path / "out"], capsys)
    assert rc == 0
    fc = json.loads((tmp_path / "out" / "path.geojson").read_text())
    assert fc["type"] == "FeatureCollection"
    line, *boxes = fc["features"]
    assert line["geometry"]["type"] == "LineString"
    coords = np.array(line["geometry"]["coordinates"])
    back = np.array([hand_geodetic_to_enu(lat, lon, alt, *ORIGIN) for lon, lat, alt in coords])
    assert np.abs(back - PATH).max() < 0.05
    kinds = [b["properties"]["kind"] for b in boxes]
    assert kinds == ["static", "static", "popup", "moving"]
    assert all(b["geometry"]["type"] == "Polygon" for b in boxes)
    ring = np.array(boxes[0]["geometry"]["coordinates"][0])
    assert len(ring) == 5 and np.array_equal(ring[0], ring[-1])
    x, y = ring[:, 0], ring[:, 1]
    assert np.sum(x[:-1] * y[1:] - x[1:] * y[:-1]) > 0  # RFC 7946: exterior ring counterclockwise
    assert boxes[0]["properties"]["height_m"] == 150.0 and boxes[1]["properties"]["zmin_m"] == 50.0
    assert boxes[2]["properties"]["t_s"] == 12.5
    assert boxes[3]["properties"]["t_s"] == 4.0 and boxes[3]["properties"]["velocity_mps"] == [0.0, 3.0, 0.0]


def test_fence_is_opt_in_with_the_static_obstacles_as_clockwise_exclusion_polygons(tmp_path, capsys):
    rc, _ = export(["--from", plan_folder(tmp_path), "--out", tmp_path / "out", "--fence"], capsys)
    assert rc == 0
    fence = json.loads((tmp_path / "out" / "path.plan").read_text())["geoFence"]
    assert fence["version"] == 2 and fence["circles"] == []
    assert len(fence["polygons"]) == 2  # the static obstacles
    for p in fence["polygons"]:
        assert set(p) == set(QGC_DOC_POLYGON) and p["inclusion"] is False and len(p["polygon"]) == 4
        ring = np.array(p["polygon"])
        x, y = ring[:, 1], ring[:, 0]
        assert np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y) < 0  # clockwise, as QGroundControl documents
    back = np.array([hand_geodetic_to_enu(lat, lon, 0.0, *ORIGIN)[:2] for lat, lon in fence["polygons"][0]["polygon"]])
    assert np.abs(np.sort(back[:, 0]) - [450, 450, 550, 550]).max() < 0.05


def test_origin_option_overrides_the_scenario(tmp_path, capsys):
    rc, out = export(["--from", plan_folder(tmp_path), "--out", tmp_path / "out", "--origin=-33.9,151.2,3"], capsys)
    assert rc == 0 and "--origin" in out.out
    home = json.loads((tmp_path / "out" / "path.plan").read_text())["mission"]["plannedHomePosition"]
    assert np.abs(hand_geodetic_to_enu(*home, -33.9, 151.2, 3.0) - [50, 60, 0]).max() < 0.05


def test_turn_radius_densifies_the_corners_along_arcs(tmp_path, capsys):
    rc, _ = export(["--from", plan_folder(tmp_path, turn_radius=60.0), "--out", tmp_path / "out"], capsys)
    assert rc == 0
    items = json.loads((tmp_path / "out" / "path.plan").read_text())["mission"]["items"]
    assert len(items) - 2 > len(PATH) - 1  # more waypoints than the sharp path


# --- mission folders ---------------------------------------------------------------------------


def test_mission_folder_gives_initial_and_flown_routes(tmp_path, capsys):
    rc, out = export(["--from", mission_folder(tmp_path), "--out", tmp_path / "out"], capsys)
    assert rc == 0
    names = sorted(p.name for p in (tmp_path / "out").iterdir())
    stems = {"uav0_initial", "uav0_flown", "uav1_initial", "uav1_flown"}
    assert names == sorted([f"{s}.{e}" for s in stems for e in ("plan", "waypoints", "geojson")] + ["departures.csv"])
    loader = mavwp.MAVWPLoader()
    assert loader.load(str(tmp_path / "out" / "uav0_initial.waypoints")) == 1 + len(PATH) + 1  # not the replan
    src = read_folder(tmp_path / "mission")
    traj = pd.read_csv(tmp_path / "mission" / "trajectories.csv")
    track = traj[traj.uav == 0][["x", "y", "z"]].to_numpy()
    flown = src.routes["uav0_flown"]
    assert 3 <= len(flown) < len(track) / 10
    assert _max_distance_to_polyline(track, flown) <= 1.0


def test_mission_without_plans_csv_exports_the_flown_routes_and_says_so(tmp_path, capsys):
    rc, out = export(["--from", mission_folder(tmp_path, with_plans=False), "--out", tmp_path / "out"], capsys)
    assert rc == 0 and "plans.csv is missing" in out.out
    assert sorted(p.stem for p in (tmp_path / "out").glob("*.plan")) == ["uav0_flown", "uav1_flown"]


def test_a_uav_that_waited_at_the_base_is_exported_with_its_departure_time(tmp_path, capsys):
    d = mission_folder(tmp_path)
    (d / "summary.json").write_text(json.dumps({"uavs": [{"uav": 0, "departure_time_s": 0.0},
                                                         {"uav": 1, "departure_time_s": 2.5}]}))
    rc, out = export(["--from", d, "--out", tmp_path / "out"], capsys)
    assert rc == 0
    assert "uav1 waited at the base in the mission: start uav1_initial 2.5 s after the others" in out.out
    assert "uav0 waited" not in out.out
    starts = pd.read_csv(tmp_path / "out" / "departures.csv").set_index("route")["start_after_s"].to_dict()
    assert starts == {"uav0_initial": 0.0, "uav0_flown": 0.0, "uav1_initial": 2.5, "uav1_flown": 2.5}


def test_a_uav_still_waiting_when_the_mission_ended_exports_its_initial_plan(tmp_path, capsys):
    d = mission_folder(tmp_path)
    traj = pd.read_csv(d / "trajectories.csv")
    traj[traj["uav"] == 0].to_csv(d / "trajectories.csv", index=False)  # uav1 never left the base
    (d / "summary.json").write_text(json.dumps({"uavs": [{"uav": 0, "departure_time_s": 0.0},
                                                         {"uav": 1, "departure_time_s": 5.0}]}))
    rc, out = export(["--from", d, "--out", tmp_path / "out"], capsys)
    assert rc == 0
    assert sorted(p.stem for p in (tmp_path / "out").glob("*.plan")) == ["uav0_flown", "uav0_initial", "uav1_initial"]
    assert "uav1_initial,5.0" in (tmp_path / "out" / "departures.csv").read_text().splitlines()


@pytest.mark.parametrize("bad", [-1.0, "2.5", True])
def test_a_bad_departure_time_exits_2_and_writes_nothing(tmp_path, capsys, bad):
    d = mission_folder(tmp_path)
    (d / "summary.json").write_text(json.dumps({"uavs": [{"uav": 0, "departure_time_s": bad}]}))
    rc, out = export(["--from", d, "--out", tmp_path / "out"], capsys)
    assert rc == 2 and "departure_time_s" in out.err and len(out.err.strip().splitlines()) == 1
    assert not (tmp_path / "out").exists()


# --- geometry ----------------------------------------------------------------------------------


def _max_distance_to_polyline(points, line):
    best = np.full(len(points), np.inf)
    for a, b in zip(line[:-1], line[1:]):
        ab = b - a
        s = np.clip((points - a) @ ab / (ab @ ab), 0, 1)
        best = np.minimum(best, np.linalg.norm(points - (a + s[:, None] * ab), axis=1))
    return best.max()


def test_simplify_keeps_every_point_within_the_tolerance():
    rng = np.random.default_rng(3)
    track = np.cumsum(rng.normal(size=(2000, 3)), axis=0)
    for tol in (0.5, 1.0, 5.0):
        s = simplify(track, tol)
        assert np.array_equal(s[0], track[0]) and np.array_equal(s[-1], track[-1])
        assert len(s) < len(track)
        assert _max_distance_to_polyline(track, s) <= tol + 1e-9
    line = np.linspace([0, 0, 0], [100, 50, 10], 50)
    assert len(simplify(line, 0.01)) == 2


def test_a_plan_with_turn_radius_is_exported_along_its_flown_arcs(tmp_path):
    from planners.flyable import flyable_path

    out = tmp_path / "plan"
    assert main(["plan", "--turn-radius", "auto", "--start-heading", "90", "--evaluations", "2000", "--out", str(out)]) == 0
    info = json.loads((out / "result.json").read_text())
    rc = main(["export", "--from", str(out), "--origin", "47.397742,8.545594,488", "--out", str(tmp_path / "x")])
    assert rc == 0
    from experiments.export.source import read_folder

    src = read_folder(out)
    assert src.turn_radius == pytest.approx(info["turn_radius"]) and src.start_heading == pytest.approx(info["start_heading"])
    flown = flyable_path(np.array(info["path"]), info["turn_radius"], info["start_heading"])
    n_items = len(json.loads((tmp_path / "x" / "path.plan").read_text())["mission"]["items"])
    assert n_items > len(info["path"]) + 2  # densified along the arcs, the first turn included
    dense = flown.densify(0.5)
    assert len(dense) > len(info["path"])


# --- bad input ---------------------------------------------------------------------------------


def _fails(args, capsys, out_dir, *needles):
    rc, out = export(args, capsys)
    err = out.err.strip()
    assert rc == 2 and len(err.splitlines()) == 1 and "Traceback" not in err
    assert all(n in err for n in needles), err
    assert not out_dir.exists()


def test_bad_inputs_exit_2_with_one_line_and_write_nothing(tmp_path, capsys):
    out = tmp_path / "out"
    other = tmp_path / "other"
    other.mkdir()
    (other / "notes.txt").write_text("x")
    _fails(["--from", other, "--out", out], capsys, out, "neither a 'uavplan plan' output")
    _fails(["--from", tmp_path / "missing", "--out", out], capsys, out, "no such directory")
    _fails(["--from", plan_folder(tmp_path, origin=None), "--out", out], capsys, out, "no 'origin'", "--origin")
    _fails(["--from", tmp_path / "plan", "--out", out, "--origin", "47,200,0"], capsys, out, "longitude 200.0 is outside")
    _fails(["--from", tmp_path / "plan", "--out", out, "--origin", "nan,0,0"], capsys, out, "lat must be finite")
    _fails(["--from", tmp_path / "plan", "--out", out, "--firmware", "inav"], capsys, out, "invalid choice")


def test_bad_origin_in_the_scenario_or_a_malformed_folder_exit_2(tmp_path, capsys):
    out = tmp_path / "out"
    _fails(["--from", plan_folder(tmp_path, origin=[95.0, 8.0, 400.0]), "--out", out], capsys, out,
           "scenario_toml: origin: latitude 95.0 is outside")
    m = mission_folder(tmp_path)
    (m / "trajectories.csv").write_text("t,uav,x\n0,0,1\n")
    _fails(["--from", m, "--out", out], capsys, out, "missing column 'y'")
    (m / "trajectories.csv").write_text("uav,x,y,z\n0,1,2,3\n")
    _fails(["--from", m, "--out", out], capsys, out, "missing column 't'")
    (m / "trajectories.csv").write_text('t,uav,x,y,z\n0,0,1,2,"\n')
    _fails(["--from", m, "--out", out], capsys, out, "trajectories.csv")
    p = tmp_path / "plan"
    (p / "result.json").write_text(json.dumps({"scenario_toml": scenario_toml()}))
    (p / "path.csv").write_text("index,x,y,z\n0,1,2,3\n1,4,nan,6\n")
    _fails(["--from", p, "--out", out], capsys, out, "finite x, y, z")
    (p / "result.json").write_text("{not json")
    _fails(["--from", p, "--out", out], capsys, out, "not a JSON file")
    (p / "result.json").write_text(json.dumps({"scenario": "paper (seed 0)"}))
    _fails(["--from", p, "--out", out], capsys, out, "no 'scenario_toml' key")


def test_plan_output_with_a_scenario_file_and_origin_option(tmp_path, capsys):
    """End to end: `uavplan plan --scenario FILE` then export with --origin (result.json names the file)."""
    f = tmp_path / "tiny.toml"
    f.write_text(scenario_toml(origin=None))
    assert main(["plan", "--scenario", str(f), "--budget", "5", "--evaluations", "300", "--out", str(tmp_path / "p")]) == 0
    rc, _ = export(["--from", tmp_path / "p", "--origin", ",".join(map(str, ORIGIN)), "--out", tmp_path / "out"], capsys)
    assert rc == 0
    path = pd.read_csv(tmp_path / "p" / "path.csv")[["x", "y", "z"]].to_numpy()
    loader = mavwp.MAVWPLoader()
    assert loader.load(str(tmp_path / "out" / "path.waypoints")) == len(path) + 2


def test_prepare_writes_nothing_and_read_folder_is_reusable(tmp_path):
    src = read_folder(plan_folder(tmp_path))
    e = prepare(src, firmware=FIRMWARES["px4"])
    assert sorted(e.files) == ["path.geojson", "path.plan", "path.waypoints"]
    assert not (tmp_path / "out").exists()
