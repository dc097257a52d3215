"""Shared figure helpers: 3D worlds with boxes coloured by height, paths, anytime curves."""

from __future__ import annotations

from typing import Iterable, Sequence

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib import cm, colors  # noqa: E402
from mpl_toolkits.mplot3d.art3d import Poly3DCollection  # noqa: E402

from planners import Box, World  # noqa: E402

__all__ = ["box_faces", "draw_world", "draw_world_top", "world_figure", "anytime_figure", "HEIGHT_CMAP"]

HEIGHT_CMAP = "viridis"


def box_faces(b: Box) -> list[list[tuple[float, float, float]]]:
    """The six faces of a box as lists of corner points."""
    x0, y0, z0, x1, y1, z1 = b.as_array()
    c = [(x0, y0, z0), (x1, y0, z0), (x1, y1, z0), (x0, y1, z0), (x0, y0, z1), (x1, y0, z1), (x1, y1, z1), (x0, y1, z1)]
    idx = [(0, 1, 2, 3), (4, 5, 6, 7), (0, 1, 5, 4), (2, 3, 7, 6), (1, 2, 6, 5), (0, 3, 7, 4)]
    return [[c[i] for i in f] for f in idx]


def draw_world(
    ax,
    world: World,
    *,
    boxes: Iterable[Box] | None = None,
    popups: Sequence[tuple[float, Box]] = (),
    alpha: float = 0.55,
    colorbar: bool = True,
    vmax: float | None = None,
):
    """Draw obstacles on a 3D axis, coloured by height (a colour bar as the paper's Fig. 1a).

    Pop-ups ``(t, box)`` are drawn in red with their appearance time.
    """
    boxes = list(world.obstacles if boxes is None else boxes)
    top = vmax or max([b.zmax for b in boxes] + [b.zmax for _, b in popups] + [1.0])
    norm = colors.Normalize(vmin=0.0, vmax=top)
    cmap = plt.get_cmap(HEIGHT_CMAP)
    for b in boxes:
        pc = Poly3DCollection(box_faces(b), facecolor=cmap(norm(b.zmax)), edgecolor="k", linewidths=0.3, alpha=alpha)
        ax.add_collection3d(pc)
    for t, b in popups:
        pc = Poly3DCollection(box_faces(b), facecolor=(0.9, 0.2, 0.2, 0.45), edgecolor="darkred", linewidths=0.4)
        ax.add_collection3d(pc)
        ax.text(b.xmax, b.ymax, b.zmax, f"t={t:.0f}s", color="darkred", fontsize=7)
    (x0, x1), (y0, y1), (z0, z1) = world.bounds
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_zlim(z0, z1)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    if colorbar:
        sm = cm.ScalarMappable(norm=norm, cmap=cmap)
        sm.set_array([])
        plt.colorbar(sm, ax=ax, shrink=0.6, pad=0.1, label="obstacle height (m)")
    return ax


def draw_world_top(ax, world: World, *, popups: Sequence[tuple[float, Box]] = (), colorbar: bool = True):
    """Top view: footprints coloured by height, pop-ups hatched in red."""
    from matplotlib.patches import Rectangle

    top = max([b.zmax for b in world.obstacles] + [b.zmax for _, b in popups] + [1.0])
    norm = colors.Normalize(vmin=0.0, vmax=top)
    cmap = plt.get_cmap(HEIGHT_CMAP)
    for b in world.obstacles:
        ax.add_patch(Rectangle((b.xmin, b.ymin), b.xmax - b.xmin, b.ymax - b.ymin, facecolor=cmap(norm(b.zmax)), edgecolor="k", lw=0.4))
    for t, b in popups:
        ax.add_patch(
            Rectangle((b.xmin, b.ymin), b.xmax - b.xmin, b.ymax - b.ymin, facecolor=(0.9, 0.2, 0.2, 0.35), edgecolor="darkred", hatch="//", lw=0.6)
        )
        ax.annotate(f"t={t:.0f}s", (b.xmax, b.ymax), color="darkred", fontsize=7)
    (x0, x1), (y0, y1), _ = world.bounds
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    if colorbar:
        sm = cm.ScalarMappable(norm=norm, cmap=cmap)
        sm.set_array([])
        plt.colorbar(sm, ax=ax, shrink=0.8, label="obstacle height (m)")
    return ax


#: Seconds of motion shown by the velocity arrow of a moving box in :func:`world_figure`.
MOVING_ARROW_S = 10.0
_MOVING_COLOR = "darkorange"


def _moving_at_start(m) -> Box:
    """Where a moving box is at t = 0 (its position at ``t0`` if it is absent then)."""
    b = m.at(0.0)
    return m.box if b is None else b


def _moving_label(k: int, m) -> str:
    label = f"moving {k}, {float(np.linalg.norm(m.velocity)):.1f} m/s"
    return label if m.present_before or m.t0 <= 0 else label + f" from t={m.t0:g}s"


def _draw_moving(ax, ax2, moving: Sequence) -> None:
    """Moving boxes at t = 0 in the 3D view ``ax`` and the top view ``ax2``, each with an
    arrow of its velocity (:data:`MOVING_ARROW_S` seconds of motion) and a label."""
    from matplotlib.patches import Rectangle

    for k, m in enumerate(moving):
        b = _moving_at_start(m)
        c = (b.lo + b.hi) / 2.0
        d = np.asarray(m.velocity) * MOVING_ARROW_S
        ax.add_collection3d(Poly3DCollection(box_faces(b), facecolor=(1.0, 0.55, 0.0, 0.25), edgecolor=_MOVING_COLOR, linewidths=0.8))
        ax.quiver(c[0], c[1], b.zmax, d[0], d[1], d[2], color=_MOVING_COLOR, arrow_length_ratio=0.25, lw=1.5)
        ax.text(b.xmax, b.ymin, b.zmax, _moving_label(k, m), color=_MOVING_COLOR, fontsize=7)
        ax2.add_patch(Rectangle((b.xmin, b.ymin), b.xmax - b.xmin, b.ymax - b.ymin, facecolor=(1.0, 0.55, 0.0, 0.2),
                                edgecolor=_MOVING_COLOR, lw=1.2, ls="--"))
        ax2.annotate("", xy=(c[0] + d[0], c[1] + d[1]), xytext=(c[0], c[1]), arrowprops={"arrowstyle": "->", "color": _MOVING_COLOR, "lw": 1.5})
        ax2.annotate(_moving_label(k, m), (b.xmax, b.ymin), color=_MOVING_COLOR, fontsize=7)


def _time_legend(world: World) -> list:
    """Legend entries for the pop-ups and moving boxes of ``world`` (none without them)."""
    from matplotlib.patches import Patch

    out = []
    if world.popups:
        out.append(Patch(facecolor=(0.9, 0.2, 0.2, 0.35), edgecolor="darkred", hatch="//", label="pop-up (absent before its t)"))
    if world.moving:
        out.append(Patch(facecolor=(1.0, 0.55, 0.0, 0.2), edgecolor=_MOVING_COLOR, ls="--",
                         label=f"moving box at t=0 (arrow: {MOVING_ARROW_S:g} s of motion)"))
    return out


def world_figure(world: World, paths: Sequence[tuple[str, np.ndarray]], *, start=None, goal=None, title: str = ""):
    """A figure with a 3D view and a top view of the world and the given labelled paths.

    Static boxes are coloured by height; pop-ups are drawn in red (hatched in the top
    view) with their appearance time; moving boxes where they are at t = 0, dashed
    orange, with an arrow of their velocity and a label.
    """
    fig = plt.figure(figsize=(13, 5.5))
    ax = fig.add_subplot(1, 2, 1, projection="3d")
    draw_world(ax, world, popups=world.popups)
    ax2 = fig.add_subplot(1, 2, 2)
    draw_world_top(ax2, world, popups=world.popups, colorbar=False)
    _draw_moving(ax, ax2, world.moving)
    for label, p in paths:
        p = np.asarray(p)
        ax.plot(p[:, 0], p[:, 1], p[:, 2], "-o", ms=3, lw=1.8, label=label)
        ax2.plot(p[:, 0], p[:, 1], "-o", ms=3, lw=1.5, label=label)
    for pt, mk, lab in ((start, "^", "start"), (goal, "*", "goal")):
        if pt is not None:
            ax.scatter([pt[0]], [pt[1]], [pt[2]], marker=mk, s=80, c="k")
            ax2.scatter([pt[0]], [pt[1]], marker=mk, s=80, c="k", label=lab, zorder=5)
    ax.view_init(elev=28, azim=-60)
    handles, _ = ax2.get_legend_handles_labels()
    ax2.legend(handles=handles + _time_legend(world), fontsize=8, loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0)
    if title:
        fig.suptitle(title)
    return fig


def anytime_figure(traces: Sequence[tuple[str, np.ndarray]], *, title: str = "", x: str = "elapsed_s"):
    """Best cost against time (log axis) for one or more traces (rows t, evals, best)."""
    fig, ax = plt.subplots(figsize=(7, 4.2))
    col = 0 if x == "elapsed_s" else 1
    for label, tr in traces:
        tr = np.asarray(tr, dtype=float)
        ok = np.isfinite(tr[:, 2])
        if not ok.any():
            continue
        xs = np.maximum(tr[ok, col], 1e-6 if col == 0 else 1)
        ax.step(xs, tr[ok, 2], where="post", label=label, lw=1.8)
        ax.plot(xs[:1], tr[ok, 2][:1], "o", ms=4)
    ax.set_xscale("log")
    ax.set_xlabel("computation time (s)" if col == 0 else "path evaluations")
    ax.set_ylabel("best Eq. 1 cost so far")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    if title:
        ax.set_title(title)
    return fig
