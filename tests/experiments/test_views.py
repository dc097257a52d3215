"""experiments.views: offline plotly pages with one shared plotly.min.js, and the message without plotly."""

import sys

import numpy as np
import pandas as pd
import pytest

from planners import Box, MovingBox, World
from experiments.views import PLOTLY_JS, VIZ_HINT, mission_figure, mission_html, world_figure, world_html

WORLD = World(((0, 1000), (0, 800), (0, 300)), [Box.from_footprint(500, 400, 100, 150, 200), Box.from_footprint(200, 600, 50, 50, 80)],
              popups=[(20.0, Box.from_footprint(700, 300, 60, 60, 150))],
              moving=[MovingBox(Box.from_footprint(300, 100, 30, 30, 60), (0.0, 5.0, 0.0), 0.0, present_before=True)])


def _mission():
    t = np.arange(0.0, 60.0, 0.5)
    rows = [pd.DataFrame({"t": t, "uav": u, "x": 50 + 15 * t, "y": 100 + 300 * u + 0 * t, "z": 60.0}) for u in range(2)]
    events = pd.DataFrame({"t": [0.0, 0.0, 21.0, 40.0], "uav": [0, 1, 1, 0], "kind": ["plan", "plan", "replan", "arrival"],
                           "detail": ["", "", "pop-up 0 ahead", ""]})
    plans = [{"uav": u, "t": 0.0, "kind": "plan", "path": np.array([[50, 100 + 300 * u, 60], [950, 100 + 300 * u, 60.0]])} for u in range(2)]
    return pd.concat(rows), events, plans


def test_pages_share_one_offline_copy_of_plotly(tmp_path):
    p = world_html(WORLD, {"pso": np.array([[50, 50, 60], [500, 700, 250], [950, 750, 60.0]])}, tmp_path / "world.html",
                   title="t", start=[50, 50, 60], goal=[950, 750, 60])
    traj, events, plans = _mission()
    q = mission_html(WORLD, traj, events, tmp_path / "mission.html", plans=plans, frames=12)
    assert p == tmp_path / "world.html" and q == tmp_path / "mission.html"
    assert sorted(f.name for f in tmp_path.iterdir()) == ["mission.html", "plotly.min.js", "world.html"]
    for page in (p, q):
        html = page.read_text()
        assert f'src="{PLOTLY_JS}"' in html and "cdn.plot.ly" not in html  # offline, the shared copy
        assert len(html) < 1_000_000  # the library is not inlined
    assert (tmp_path / PLOTLY_JS).stat().st_size > 1_000_000


def test_world_view_has_height_coloured_boxes_and_the_path():
    fig = world_figure(WORLD, {"pso": np.array([[50, 50, 60], [950, 750, 60.0]])})
    static = fig.data[0]
    assert static.type == "mesh3d" and len(static.x) == 8 * 2 and len(static.i) == 12 * 2
    assert np.array_equal(static.intensity, static.z) and max(static.z) == 200.0  # coloured by height
    assert any(d.type == "scatter3d" and d.name == "pso" for d in fig.data)


def test_mission_view_has_a_time_slider_with_popups_moving_boxes_and_replans():
    traj, events, plans = _mission()
    fig = mission_figure(WORLD, traj, events, plans=plans, frames=12)
    steps = fig.layout.sliders[0].steps
    assert len(steps) == 12 and steps[0].label == "0.0" and steps[-1].label == "59.5"
    names = [d.name for d in fig.data]
    assert {"A1 flown", "A2 flown", "A1 initial plan", "A2 initial plan", "replans"} <= set(names)
    rep = fig.data[names.index("replans")]
    assert list(rep.x) == [50 + 15 * 21.0] and list(rep.y) == [400.0] and "pop-up 0 ahead" in rep.text[0]  # A2 at t = 21 s
    assert len(fig.frames) == 12 and all(list(f.traces) == [1, 2, 3] for f in fig.frames)
    popup_first, popup_last = fig.frames[0].data[0], fig.frames[-1].data[0]
    assert len(popup_first.x) == 0 and len(popup_last.x) == 8  # the pop-up appears at t = 20 s
    moving_first, moving_last = fig.frames[0].data[1], fig.frames[-1].data[1]
    assert np.isclose(min(moving_last.y) - min(moving_first.y), 5.0 * 59.5)
    uavs_last = fig.frames[-1].data[2]
    assert list(uavs_last.x) == [50 + 15 * 59.5] * 2


def test_without_plotly_nothing_is_written_and_one_line_says_how_to_get_it(tmp_path, monkeypatch, capsys):
    for name in [m for m in sys.modules if m == "plotly" or m.startswith("plotly.")]:
        monkeypatch.delitem(sys.modules, name)
    monkeypatch.setitem(sys.modules, "plotly", None)  # import plotly raises ImportError
    traj, events, plans = _mission()
    assert world_html(WORLD, {}, tmp_path / "world.html") is None
    assert mission_html(WORLD, traj, events, tmp_path / "mission.html") is None
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and all(VIZ_HINT in line for line in err)
    assert "world.html" in err[0] and "mission.html" in err[1]
    assert list(tmp_path.iterdir()) == []
