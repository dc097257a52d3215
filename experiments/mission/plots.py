"""Mission figures like the paper's Figs. 4-6, and an animation of the whole mission.

* :func:`mission_figure`: 3D and top views; obstacles coloured by height, pop-ups in
  red with their appearance times, moving obstacles where they start (with their
  velocity), each UAV's flown trajectory (solid), every replanned path (dashed),
  markers where the replans happened.
* :func:`replan_figure`: the situation at one replan (as Figs. 5(a), 5(b), 6(a)):
  trajectories flown so far, the pop-ups already appeared, the old and new paths.
* :func:`mission_animation`: a GIF with a 3D view and a top view, goals and a legend
  (matplotlib's PillowWriter).
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402
from matplotlib.patches import Patch, Rectangle  # noqa: E402
from mpl_toolkits.mplot3d.art3d import Poly3DCollection  # noqa: E402

from .events import MissionLog, uav_name  # noqa: E402
from ..plots import box_faces, draw_world, draw_world_top  # noqa: E402

__all__ = ["mission_figure", "replan_figure", "mission_animation", "uav_colors"]


def uav_colors(n: int) -> list:
    """One distinct colour per UAV."""
    cmap = plt.get_cmap("tab10" if n <= 10 else "tab20")
    return [cmap(i % cmap.N) for i in range(n)]


def _draw_moving_top(ax, log: MissionLog) -> None:
    for k, m in enumerate(log.scenario.world.moving):
        b = m.box
        ax.add_patch(Rectangle((b.xmin, b.ymin), b.xmax - b.xmin, b.ymax - b.ymin, facecolor="none", edgecolor="darkorange", lw=1.2, ls="--"))
        cx, cy = (b.xmin + b.xmax) / 2, (b.ymin + b.ymax) / 2
        ax.annotate("", xy=(cx + 10 * m.velocity[0], cy + 10 * m.velocity[1]), xytext=(cx, cy),
                    arrowprops={"arrowstyle": "->", "color": "darkorange"})
        ax.annotate(f"moving {k}", (b.xmax, b.ymin), color="darkorange", fontsize=7)


def _replan_points(log: MissionLog) -> pd.DataFrame:
    ev = log.events
    return ev[ev["kind"].isin(["replan", "replan_failed"])]


def _position(traj: pd.DataFrame, uav: int, t: float) -> np.ndarray | None:
    g = traj[traj["uav"] == uav]
    if g.empty:
        return None
    i = int(np.searchsorted(g["t"].to_numpy(), t, side="right")) - 1
    i = min(max(i, 0), len(g) - 1)
    return g[["x", "y", "z"]].to_numpy()[i]


def mission_figure(log: MissionLog, *, title: str = ""):
    """3D view and top view of the whole mission (the paper's Figs. 4(a) and 6(b)).

    Parameters
    ----------
    log : MissionLog
    title : str

    Returns
    -------
    matplotlib.figure.Figure
    """
    sc = log.scenario
    world = sc.world
    fig = plt.figure(figsize=(14, 6))
    ax = fig.add_subplot(1, 2, 1, projection="3d")
    draw_world(ax, world, popups=world.popups, alpha=0.35)
    ax2 = fig.add_subplot(1, 2, 2)
    draw_world_top(ax2, world, popups=world.popups, colorbar=False)
    _draw_moving_top(ax2, log)
    cols = uav_colors(len(sc.uavs))
    traj = log.trajectories
    for i, u in enumerate(sc.uavs):
        g = traj[traj["uav"] == i]
        ax.plot(g["x"], g["y"], g["z"], "-", color=cols[i], lw=1.6, label=uav_name(i))
        ax2.plot(g["x"], g["y"], "-", color=cols[i], lw=1.6, label=f"{uav_name(i)} flown")
        ax.scatter([u.start[0]], [u.start[1]], [u.start[2]], marker="^", color=cols[i], s=40)
        ax.scatter([u.goal[0]], [u.goal[1]], [u.goal[2]], marker="*", color=cols[i], s=70)
        ax2.scatter([u.start[0]], [u.start[1]], marker="^", color=cols[i], s=40, zorder=5)
        ax2.scatter([u.goal[0]], [u.goal[1]], marker="*", color=cols[i], s=70, zorder=5)
    for p in log.plans:
        path = np.asarray(p["path"])
        ls = ":" if p["kind"] == "plan" else "--"
        ax2.plot(path[:, 0], path[:, 1], ls, color=cols[p["uav"]], lw=0.9, alpha=0.8)
        ax.plot(path[:, 0], path[:, 1], path[:, 2], ls, color=cols[p["uav"]], lw=0.8, alpha=0.7)
    rp = _replan_points(log)
    for _, r in rp.iterrows():
        pos = _position(traj, int(r["uav"]), float(r["t"]))
        if pos is None:
            continue
        ax2.scatter([pos[0]], [pos[1]], marker="X", s=70, color="k", zorder=6)
        ax2.annotate(f"t={r['t']:.0f}s", (pos[0], pos[1]), fontsize=7, xytext=(4, 4), textcoords="offset points")
        ax.scatter([pos[0]], [pos[1]], [pos[2]], marker="X", s=50, color="k")
    ax2.scatter([], [], marker="X", color="k", label="replan")
    ax2.plot([], [], ":", color="gray", label="initial plan")
    ax2.plot([], [], "--", color="gray", label="replanned path")
    ax2.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    ax.view_init(elev=30, azim=-65)
    s = log.summary
    fig.suptitle(title or (
        f"{sc.source or sc.name}, {s['planner']}: {s['status']}, {s['replans']} replans, "
        f"{s['collisions']} collisions, min clearance {s['min_clearance_m']:.1f} m"
    ))
    return fig


def replan_figure(log: MissionLog, k: int):
    """The situation at the ``k``-th replan (0-based), as the paper's Figs. 5-6(a).

    Top view: obstacles, the pop-ups appeared by then, every UAV's trajectory flown
    so far, the replanning UAV's previous path and its new path.

    Raises
    ------
    ValueError
        If there is no ``k``-th replan.
    """
    plans = [p for p in log.plans if p["kind"] != "plan"]
    if not 0 <= k < len(plans):
        raise ValueError(f"replan_figure: no replan {k} (the mission has {len(plans)})")
    p = plans[k]
    t, i = float(p["t"]), int(p["uav"])
    sc = log.scenario
    world = sc.world
    pops = [(tp, b) for tp, b in world.popups if tp <= t]
    fig = plt.figure(figsize=(13, 5.5))
    ax = fig.add_subplot(1, 2, 1, projection="3d")
    draw_world(ax, world, popups=pops, alpha=0.35)
    ax2 = fig.add_subplot(1, 2, 2)
    draw_world_top(ax2, world, popups=pops, colorbar=False)
    cols = uav_colors(len(sc.uavs))
    traj = log.trajectories[log.trajectories["t"] <= t + 1e-9]
    for j in range(len(sc.uavs)):
        g = traj[traj["uav"] == j]
        lw = 2.2 if j == i else 1.0
        ax2.plot(g["x"], g["y"], "-", color=cols[j], lw=lw, label=uav_name(j))
        ax.plot(g["x"], g["y"], g["z"], "-", color=cols[j], lw=lw)
    before = [q for q in log.plans if q["uav"] == i and q["t"] < t - 1e-9 or (q["uav"] == i and q["kind"] == "plan")]
    if before:
        old = np.asarray(before[-1]["path"])
        ax2.plot(old[:, 0], old[:, 1], ":", color="gray", lw=1.2, label="previous path")
    new = np.asarray(p["path"])
    ax2.plot(new[:, 0], new[:, 1], "--o", color=cols[i], ms=3, lw=1.5, label="new path")
    ax.plot(new[:, 0], new[:, 1], new[:, 2], "--o", color=cols[i], ms=3, lw=1.5)
    pos = _position(log.trajectories, i, t)
    if pos is not None:
        ax2.scatter([pos[0]], [pos[1]], marker="X", s=80, color="k", zorder=6, label="replan")
        r = sc.sensor_range
        ax2.add_patch(plt.Circle((pos[0], pos[1]), r, fill=False, ls="--", color="k", lw=0.6))
    ev = log.events
    row = ev[(ev["uav"] == i) & (ev["kind"].isin(["replan", "replan_failed"])) & (np.isclose(ev["t"], t))]
    extra = ""
    if len(row):
        r0 = row.iloc[0]
        extra = f": T_c = {r0['t_collide']:.2f} s, T_m = {r0['t_maneuver']:.2f} s, budget {r0['budget_s']:.2f} s"
    ax2.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    ax.view_init(elev=30, azim=-65)
    fig.suptitle(f"{uav_name(i)} replans at t = {t:.1f} s{extra}")
    return fig


def _animation_legend(fig, n_uavs: int, cols: list) -> None:
    handles = [Line2D([], [], color=cols[i], lw=2, marker="o", ms=4, label=uav_name(i)) for i in range(n_uavs)]
    handles += [
        Line2D([], [], ls="", marker="^", color="k", label="start"),
        Line2D([], [], ls="", marker="*", ms=10, color="k", label="goal"),
        Patch(facecolor=(0.9, 0.2, 0.2, 0.4), edgecolor="darkred", hatch="//", label="pop-up (once appeared)"),
        Patch(facecolor=(1.0, 0.55, 0.0, 0.5), edgecolor="darkorange", label="moving obstacle"),
    ]
    fig.legend(handles=handles, loc="center right", fontsize=8, ncol=1 if n_uavs <= 12 else 2, frameon=True)


def _animation_axes(log: MissionLog, cols: list):
    """The animation's figure: a 3D view and a top view with the static world, starts and goals."""
    sc = log.scenario
    world = sc.world
    fig = plt.figure(figsize=(13.0, 7.5))
    ax3 = fig.add_subplot(1, 2, 1, projection="3d")
    draw_world(ax3, world, alpha=0.3, colorbar=False)
    ax3.view_init(elev=35, azim=-60)
    ax = fig.add_subplot(1, 2, 2)
    draw_world_top(ax, world, colorbar=False)
    for i, u in enumerate(sc.uavs):
        ax.scatter([u.start[0]], [u.start[1]], marker="^", color=cols[i], s=40, zorder=5)
        ax.scatter([u.goal[0]], [u.goal[1]], marker="*", color=cols[i], s=90, zorder=5, edgecolors="k", linewidths=0.4)
        ax3.scatter([u.start[0]], [u.start[1]], [u.start[2]], marker="^", color=cols[i], s=30)
        ax3.scatter([u.goal[0]], [u.goal[1]], [u.goal[2]], marker="*", color=cols[i], s=70)
    fig.subplots_adjust(left=0.0, right=0.83, bottom=0.07, top=0.93, wspace=0.22)
    _animation_legend(fig, len(sc.uavs), cols)
    return fig, ax3, ax


def mission_animation(log: MissionLog, path: str | Path, *, frames: int = 60, fps: int = 10, dpi: int = 80) -> Path:
    """Write a GIF of the mission, atomically: a 3D view and a top view side by side
    (1040 x 600 pixels at the default ``dpi``), with every UAV's start, goal and flown
    trail, the pop-ups from their appearance (3D and top), the moving obstacles where
    they are (top view) and a legend naming the UAVs ``uav0``, ``uav1``, ...

    Parameters
    ----------
    log : MissionLog
    path : path-like
        Target ``.gif`` file.
    frames : int
        Number of frames (evenly spaced in simulated time).
    fps : int
    dpi : int

    Returns
    -------
    Path
    """
    from matplotlib.animation import FuncAnimation, PillowWriter

    from ..io import atomic_path

    sc = log.scenario
    world = sc.world
    traj = log.trajectories
    t_end = float(traj["t"].max()) if len(traj) else 0.0
    times = np.linspace(0.0, t_end, max(2, int(frames)))
    cols = uav_colors(len(sc.uavs))
    fig, ax3, ax = _animation_axes(log, cols)
    pops = []
    for tp, b in world.popups:
        patch = Rectangle((b.xmin, b.ymin), b.xmax - b.xmin, b.ymax - b.ymin, facecolor=(0.9, 0.2, 0.2, 0.4),
                          edgecolor="darkred", hatch="//", visible=False)
        ax.add_patch(patch)
        solid = Poly3DCollection(box_faces(b), facecolor=(0.9, 0.2, 0.2, 0.45), edgecolor="darkred", linewidths=0.4)
        solid.set_visible(False)
        ax3.add_collection3d(solid)
        pops.append((tp, patch, solid))
    movs = []
    for m in world.moving:
        b = m.box
        patch = Rectangle((b.xmin, b.ymin), b.xmax - b.xmin, b.ymax - b.ymin, facecolor=(1.0, 0.55, 0.0, 0.5), edgecolor="darkorange")
        ax.add_patch(patch)
        movs.append((m, patch))
    groups = [traj[traj["uav"] == i] for i in range(len(sc.uavs))]
    trails = [ax.plot([], [], "-", color=cols[i], lw=1.2)[0] for i in range(len(sc.uavs))]
    dots = [ax.plot([], [], "o", color=cols[i], ms=5)[0] for i in range(len(sc.uavs))]
    trails3 = [ax3.plot([], [], [], "-", color=cols[i], lw=1.2)[0] for i in range(len(sc.uavs))]
    label = fig.suptitle("")

    def update(f: int):
        t = times[f]
        for tp, patch, solid in pops:
            patch.set_visible(tp <= t)
            solid.set_visible(tp <= t)
        for m, patch in movs:
            b = m.at(t)
            patch.set_visible(b is not None)
            if b is not None:
                patch.set_xy((b.xmin, b.ymin))
        for g, tr, dot, tr3 in zip(groups, trails, dots, trails3):
            h = g[g["t"] <= t + 1e-9]
            tr.set_data(h["x"].to_numpy(), h["y"].to_numpy())
            tr3.set_data_3d(h["x"].to_numpy(), h["y"].to_numpy(), h["z"].to_numpy())
            if len(h):
                dot.set_data([h["x"].iloc[-1]], [h["y"].iloc[-1]])
        label.set_text(f"{sc.source or sc.name}: t = {t:5.1f} s")
        return trails + dots + trails3

    anim = FuncAnimation(fig, update, frames=len(times), blit=False)
    target = Path(path)
    try:
        with atomic_path(target) as tmp:
            anim.save(tmp, writer=PillowWriter(fps=fps), dpi=dpi)
    finally:
        plt.close(fig)
    return target
