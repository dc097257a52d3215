"""The Fig. 3 trajectory figure: tick labels of the 3D axes do not overlap (issue 10)."""

from __future__ import annotations

import matplotlib.pyplot as plt

from experiments.guidance_tuning import fig3
from guidance.plots import trajectory_3d_figure


def overlaps(fig) -> list[tuple[str, str, str]]:
    """(axis, label, label) of every pair of drawn tick labels whose boxes intersect."""
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    ax = fig.axes[0]
    out = []
    for name, axis in (("x", ax.xaxis), ("y", ax.yaxis), ("z", ax.zaxis)):
        lo, hi = sorted(axis.get_view_interval())
        shown = [t.label1 for t in axis.get_major_ticks() if lo <= t.get_loc() <= hi and t.label1.get_text()]
        boxes = [(lab.get_text(), lab.get_window_extent(renderer)) for lab in shown]
        out += [(name, a, b) for i, (a, ba) in enumerate(boxes) for b, bb in boxes[i + 1:] if ba.overlaps(bb)]
    return out


def test_fig3_trajectory_tick_labels_do_not_overlap():
    traj, _ = fig3()
    fig = trajectory_3d_figure(traj, title="Fig. 3")
    try:
        ax = fig.axes[0]
        assert all(len([t for t in ticks if 0 <= t <= 200]) >= 3 for ticks in (ax.get_xticks(), ax.get_yticks(), ax.get_zticks()))
        assert overlaps(fig) == []
    finally:
        plt.close(fig)
