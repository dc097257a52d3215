"""Shared figure helpers: 3D worlds with boxes coloured by height, paths, anytime curves."""

from __future__ import annotations

import textwrap
from typing import Iterable, Sequence

import matplotlib
import matplotlib.ticker

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib import cm, colors  # noqa: E402
from mpl_toolkits.mplot3d.art3d import Poly3DCollection  # noqa: E402

from planners import Box, World  # noqa: E402

__all__ = [
    "box_faces",
    "draw_world",
    "draw_world_top",
    "world_figure",
    "anytime_figure",
    "note_not_drawn",
    "quiet_minor_log_labels",
    "path_gap",
    "same_routes",
    "path_styles",
    "NO_FEASIBLE",
    "HEIGHT_CMAP",
]

HEIGHT_CMAP = "viridis"

#: The words a figure shows where a run found no feasible path.
NO_FEASIBLE = "no feasible path"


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


def _along(path: np.ndarray, n: int) -> np.ndarray:
    """The vertices of a polyline and ``n`` points evenly spaced along it."""
    p = np.asarray(path, dtype=float).reshape(-1, 3)
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))])
    if s[-1] == 0.0:
        return p
    u = np.linspace(0.0, s[-1], n)
    return np.vstack([p, np.column_stack([np.interp(u, s, p[:, k]) for k in range(3)])])


def path_gap(a: np.ndarray, b: np.ndarray, *, samples: int = 200) -> float:
    """The largest distance (m) from a point of either polyline to the other one
    (symmetric Hausdorff distance, on the vertices and ``samples`` points along each).

    Examples
    --------
    >>> a = np.array([[0.0, 0, 0], [10, 0, 0]])
    >>> path_gap(a, a + [0, 3, 0]), round(path_gap(a, np.array([[0.0, 0, 0], [5, 0, 0], [10, 0, 0]])), 9)
    (3.0, 0.0)
    """
    from guidance.following import polyline_distance

    return float(max(polyline_distance(b, _along(a, samples)).max(), polyline_distance(a, _along(b, samples)).max()))


def same_routes(paths: Sequence[tuple[str, np.ndarray]], tol: float) -> dict[str, str]:
    """Paths that would hide one another in a figure.

    Parameters
    ----------
    paths : sequence of (label, ndarray (K, 3))
        In drawing order.
    tol : float
        Metres: two paths closer than this everywhere (:func:`path_gap`) are the same route.

    Returns
    -------
    dict
        For each label whose path is the same route as an earlier one, the first such label.
    """
    out: dict[str, str] = {}
    for i, (label, p) in enumerate(paths):
        for other, q in paths[:i]:
            if other not in out and path_gap(p, q) <= tol:
                out[label] = other
                break
    return out


def path_styles(n: int) -> list[dict]:
    """Line style, marker and width of ``n`` paths drawn over one another: widths fall
    from the first to the last and styles and markers differ, so a path drawn over
    another one leaves it visible."""
    styles, markers = ("-", "--", "-.", ":"), ("o", "s", "^", "D", "v", "P", "X", "h", "<", ">")
    widths = np.linspace(3.6, 1.0, n) if n > 1 else [1.8]
    return [
        {"ls": styles[i % len(styles)], "marker": markers[i % len(markers)], "lw": float(widths[i]), "ms": 3.5}
        for i in range(n)
    ]


def note_not_drawn(ax, lines: Sequence[str], *, alone: bool) -> None:
    """Say on ``ax`` what is not drawn and why, so that nothing is left out silently.

    Parameters
    ----------
    ax : matplotlib Axes
    lines : sequence of str
        One line per thing left out (e.g. ``"pso-paper: no feasible path in 200
        evaluations"``); nothing is written when empty.
    alone : bool
        Nothing else is drawn on ``ax``: the note goes large in the middle, otherwise
        small in the upper right corner (where anytime curves, falling to the right,
        seldom are).
    """
    if not lines:
        return
    kw = dict(transform=ax.transAxes, color="darkred", zorder=10, bbox=dict(facecolor="white", edgecolor="darkred", alpha=0.85))
    width = 48 if alone else 90
    text = "\n".join(textwrap.fill(line, width, subsequent_indent="  ") for line in lines)
    if alone:
        ax.text(0.5, 0.5, text, ha="center", va="center", fontsize=10, **kw)
    else:
        ax.text(0.98, 0.97, text, ha="right", va="top", fontsize=7, **kw)


def quiet_minor_log_labels(ax) -> None:
    """No labels on the minor ticks of a log x axis that spans a decade or more (its
    major ticks are labelled then); matplotlib labels them below about two decades,
    where they run into one another."""
    lo, hi = ax.get_xlim()
    if lo > 0 and hi >= 10 * lo:
        ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())


def _tried(tr: np.ndarray) -> str:
    """``"200 evaluations, 0.001 s"``: how long a trace searched."""
    if tr.shape[0] == 0:
        return "no evaluation"
    t, e = tr[-1, 0], tr[-1, 1]
    return f"{int(e)} evaluations, {t:.3g} s" if np.isfinite(e) and np.isfinite(t) else "no evaluation"


def anytime_figure(traces: Sequence[tuple[str, np.ndarray]], *, title: str = "", x: str = "elapsed_s"):
    """Best cost against time (log axis) for one or more traces (rows t, evals, best).

    A trace without a finite cost is not drawn: the plot says :data:`NO_FEASIBLE` for it
    (:func:`note_not_drawn`), and has no legend when nothing is drawn.
    """
    fig, ax = plt.subplots(figsize=(7, 4.2))
    col = 0 if x == "elapsed_s" else 1
    missing = []
    for label, tr in traces:
        tr = np.asarray(tr, dtype=float).reshape(-1, 3)
        ok = np.isfinite(tr[:, 2])
        if not ok.any():
            missing.append(f"{label}: {NO_FEASIBLE} ({_tried(tr)})")
            continue
        xs = np.maximum(tr[ok, col], 1e-6 if col == 0 else 1)
        ax.step(xs, tr[ok, 2], where="post", label=label, lw=1.8)
        ax.plot(xs[:1], tr[ok, 2][:1], "o", ms=4)
    drawn = len(missing) < len(traces)
    ax.set_xscale("log")
    ax.set_xlabel("computation time (s)" if col == 0 else "path evaluations")
    ax.set_ylabel("best Eq. 1 cost so far")
    ax.grid(True, which="both", alpha=0.3)
    if drawn:
        ax.legend()
    else:  # the axis still spans the time (evaluations) the runs searched
        xs = np.concatenate([np.asarray(tr, dtype=float).reshape(-1, 3)[:, col] for _, tr in traces] or [np.zeros(0)])
        xs = xs[np.isfinite(xs) & (xs > 0)]
        if xs.size:
            ax.set_xlim(xs.min(), max(xs.max(), 10 * xs.min()))
        ax.set_yticks([])
    note_not_drawn(ax, missing, alone=not drawn)
    quiet_minor_log_labels(ax)
    if title:
        ax.set_title(title)
    return fig
