"""Interactive 3D views (plotly, the optional extra ``uavplan[viz]``): ``world.html`` and ``mission.html``.

The pages work offline: they load ``plotly.min.js`` from their own directory, where one copy
is written beside all the pages of that directory (not one inlined per page, 3.5 MB each).
Without plotly installed the functions write nothing and print one line saying how to get it.

Static boxes are meshes coloured by height; pop-ups (red) appear and moving boxes (purple)
move with the time slider of the mission view, which also shows every UAV's position, its
flown track, its initial plan (dashed) and its replans (crosses).
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any, Iterable, Mapping, Sequence

import numpy as np
import pandas as pd

from planners import Box, World

from .io import write_text

__all__ = ["world_html", "mission_html", "world_figure", "mission_figure", "PLOTLY_JS", "VIZ_HINT"]

#: the shared library file beside the pages
PLOTLY_JS = "plotly.min.js"
#: how to get the views (printed when plotly is missing)
VIZ_HINT = "pip install 'uavplan[viz]'"
#: the mission's event kinds marked as replans (values of experiments.mission.EVENT_KINDS)
REPLAN_KINDS = ("replan", "replan_failed")
#: one colour per UAV (cycled)
PALETTE = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22", "#17becf")

# the 12 triangles of a box whose corners are numbered bottom 0-3, top 4-7 (counterclockwise)
_TRI = np.array([[0, 1, 2], [0, 2, 3], [4, 5, 6], [4, 6, 7], [0, 1, 5], [0, 5, 4],
                 [1, 2, 6], [1, 6, 5], [2, 3, 7], [2, 7, 6], [3, 0, 4], [3, 4, 7]])


def _available(name: str) -> bool:
    """Whether plotly can be imported; otherwise print the one-line hint for ``name``."""
    try:
        import plotly  # noqa: F401
    except ImportError:
        print(f"uavplan: plotly is not installed, {name} not written ({VIZ_HINT})", file=sys.stderr)
        return False
    return True


def _mesh(boxes: Sequence[Box], **style: Any):
    """All ``boxes`` as one Mesh3d trace (empty when there are none)."""
    import plotly.graph_objects as go

    verts, faces = [], []
    for n, b in enumerate(boxes):
        x0, y0, z0, x1, y1, z1 = b.as_array()
        verts.append([[x0, y0, z0], [x1, y0, z0], [x1, y1, z0], [x0, y1, z0], [x0, y0, z1], [x1, y0, z1], [x1, y1, z1], [x0, y1, z1]])
        faces.append(_TRI + 8 * n)
    v = np.concatenate(verts) if verts else np.zeros((0, 3))
    f = np.concatenate(faces) if faces else np.zeros((0, 3), dtype=int)
    return go.Mesh3d(x=v[:, 0], y=v[:, 1], z=v[:, 2], i=f[:, 0], j=f[:, 1], k=f[:, 2], flatshading=True, **style)


def _static(world: World):
    (_, _), (_, _), (z0, z1) = world.bounds
    mesh = _mesh(world.obstacles, name="obstacles", opacity=0.85, colorscale="Viridis", cmin=z0, cmax=z1,
                 colorbar={"title": {"text": "z (m)"}, "len": 0.6}, hoverinfo="skip")
    mesh.intensity = mesh.z  # coloured by height
    return mesh


def _line(points: np.ndarray, name: str, colour: str, dash: str = "solid", **style: Any):
    import plotly.graph_objects as go

    p = np.asarray(points, dtype=float)
    return go.Scatter3d(x=p[:, 0], y=p[:, 1], z=p[:, 2], name=name, line={"color": colour, "width": 5, "dash": dash}, **style)


def _layout(world: World, title: str) -> dict[str, Any]:
    (x0, x1), (y0, y1), (z0, z1) = world.bounds
    return {
        "title": {"text": title},
        "scene": {"xaxis": {"title": {"text": "x east (m)"}, "range": [x0, x1]},
                  "yaxis": {"title": {"text": "y north (m)"}, "range": [y0, y1]},
                  "zaxis": {"title": {"text": "z up (m)"}, "range": [z0, z1]},
                  "aspectmode": "manual", "aspectratio": {"x": 1, "y": (y1 - y0) / (x1 - x0), "z": (z1 - z0) / (x1 - x0)}},
        "legend": {"itemsizing": "constant"},
        "margin": {"l": 0, "r": 0, "t": 40, "b": 0},
    }


def _write(fig, path: str | Path) -> Path:
    """The page, atomically, and the shared plotly.min.js beside it if not there yet."""
    from plotly.offline import get_plotlyjs

    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    js = target.parent / PLOTLY_JS
    if not js.exists():
        write_text(js, get_plotlyjs())
    write_text(target, fig.to_html(include_plotlyjs="directory", full_html=True))
    return target


def world_html(world: World, paths: Mapping[str, np.ndarray], path: str | Path, *, title: str = "",
               start: Iterable[float] | None = None, goal: Iterable[float] | None = None) -> Path | None:
    """Write an interactive 3D view of a world and planned paths.

    Parameters
    ----------
    world : World
        Its static obstacles are drawn coloured by height, its pop-ups (known at plan time or
        not) in red.
    paths : mapping of str to ndarray (K, 3)
        Label -> waypoints, one colour each.
    path : path-like
        The page (``world.html``); ``plotly.min.js`` is written beside it.
    title : str
    start, goal : 3 floats, optional

    Returns
    -------
    Path or None
        ``None`` (and one line on standard error) when plotly is not installed.
    """
    if not _available(Path(path).name):
        return None
    return _write(world_figure(world, paths, title=title, start=start, goal=goal), path)


def world_figure(world: World, paths: Mapping[str, np.ndarray], *, title: str = "",
                 start: Iterable[float] | None = None, goal: Iterable[float] | None = None):
    """The plotly Figure of :func:`world_html` (needs plotly)."""
    import plotly.graph_objects as go

    traces = [_static(world), _mesh([b for _, b in world.popups], name="pop-ups", color="#d62728", opacity=0.35)]
    for n, (label, p) in enumerate(paths.items()):
        traces.append(_line(p, label, PALETTE[n % len(PALETTE)], mode="lines+markers", marker={"size": 3}))
    for label, p, symbol in (("start", start, "circle"), ("goal", goal, "diamond")):
        if p is not None:
            q = np.asarray(list(p), dtype=float)
            traces.append(go.Scatter3d(x=[q[0]], y=[q[1]], z=[q[2]], mode="markers", name=label,
                                       marker={"size": 6, "color": "black", "symbol": symbol}))
    return go.Figure(data=traces, layout=_layout(world, title))


def _positions(trajectories: pd.DataFrame, t: float) -> pd.DataFrame:
    """Every UAV's last logged position at or before ``t`` (its first one before it starts)."""
    rows = []
    for uav, g in trajectories.groupby("uav", sort=True):
        k = max(int(np.searchsorted(g["t"].to_numpy(), t, side="right")) - 1, 0)
        rows.append(g.iloc[k])
    return pd.DataFrame(rows)


def _dynamic(world: World, t: float) -> list:
    """The pop-ups that have appeared and the moving boxes where they are, at time ``t``."""
    popups = [b for t0, b in world.popups if t0 <= t]
    moving = [b for b in (m.at(t) for m in world.moving) if b is not None]
    return [_mesh(popups, name="pop-ups", color="#d62728", opacity=0.6),
            _mesh(moving, name="moving", color="#9467bd", opacity=0.6)]


def _uav_markers(trajectories: pd.DataFrame, t: float):
    import plotly.graph_objects as go

    pos = _positions(trajectories, t)
    colours = [PALETTE[int(u) % len(PALETTE)] for u in pos["uav"]]
    return go.Scatter3d(x=pos["x"], y=pos["y"], z=pos["z"], mode="markers+text", name="UAVs",
                        text=[f"A{int(u) + 1}" for u in pos["uav"]], marker={"size": 6, "color": colours})


def mission_html(world: World, trajectories: pd.DataFrame, events: pd.DataFrame, path: str | Path, *,
                 plans: Iterable[Mapping[str, Any]] = (), title: str = "", frames: int = 40) -> Path | None:
    """Write an interactive 3D view of a flown mission with a time slider.

    Parameters
    ----------
    world : World
        The scenario's world (static, pop-up and moving boxes).
    trajectories : DataFrame
        Columns ``t, uav, x, y, z`` (``trajectories.csv``).
    events : DataFrame
        Columns ``t, uav, kind, detail`` (``events.csv``); the replans are marked where the
        UAV was at their time.
    path : path-like
        The page (``mission.html``); ``plotly.min.js`` is written beside it.
    plans : iterable of dict, optional
        ``{"uav", "t", "kind", "path"}`` (``MissionLog.plans``): the initial plans (kind
        ``"plan"``) are drawn dashed.
    title : str
    frames : int
        Steps of the time slider, from the first to the last logged time.

    Returns
    -------
    Path or None
        ``None`` (and one line on standard error) when plotly is not installed.
    """
    if not _available(Path(path).name):
        return None
    return _write(mission_figure(world, trajectories, events, plans=plans, title=title, frames=frames), path)


def mission_figure(world: World, trajectories: pd.DataFrame, events: pd.DataFrame, *,
                   plans: Iterable[Mapping[str, Any]] = (), title: str = "", frames: int = 40):
    """The plotly Figure of :func:`mission_html` (needs plotly)."""
    import plotly.graph_objects as go

    traj = trajectories.sort_values(["uav", "t"], kind="stable")
    times = np.linspace(float(traj["t"].min()), float(traj["t"].max()), max(int(frames), 2))
    traces = [_static(world), *_dynamic(world, times[0]), _uav_markers(traj, times[0])]
    dynamic = list(range(1, 4))  # the traces the slider changes
    for uav, g in traj.groupby("uav", sort=True):
        traces.append(_line(g[["x", "y", "z"]].to_numpy(), f"A{int(uav) + 1} flown", PALETTE[int(uav) % len(PALETTE)], mode="lines"))
    for p in plans:
        if p["kind"] == "plan":
            u = int(p["uav"])
            traces.append(_line(p["path"], f"A{u + 1} initial plan", PALETTE[u % len(PALETTE)], dash="dash",
                                mode="lines+markers", marker={"size": 2}, opacity=0.6))
    rep = events[events["kind"].isin(REPLAN_KINDS)] if len(events) else events
    if len(rep):
        at = [_positions(traj[traj["uav"] == e.uav], e.t).iloc[0] for e in rep.itertuples()]
        traces.append(go.Scatter3d(
            x=[a["x"] for a in at], y=[a["y"] for a in at], z=[a["z"] for a in at], mode="markers", name="replans",
            marker={"size": 5, "symbol": "x", "color": "black"},
            text=[f"A{int(e.uav) + 1} {e.kind} at t = {e.t:.1f} s: {e.detail}" for e in rep.itertuples()], hoverinfo="text"))
    fig = go.Figure(data=traces, layout=_layout(world, title))
    fig.frames = [go.Frame(name=str(k), traces=dynamic, data=[*_dynamic(world, t), _uav_markers(traj, t)]) for k, t in enumerate(times)]
    fig.update_layout(sliders=[{
        "currentvalue": {"prefix": "t = ", "suffix": " s"},
        "steps": [{"label": f"{t:.1f}", "method": "animate",
                   "args": [[str(k)], {"mode": "immediate", "frame": {"duration": 0, "redraw": True}}]} for k, t in enumerate(times)],
    }])
    return fig
