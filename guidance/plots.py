"""Figures of the guidance analysis (matplotlib, Agg backend; each function returns a Figure).

Saving is left to the caller (``experiments.io.save_figure`` writes atomically).
"""

from __future__ import annotations

import math
from typing import Any, Sequence

import matplotlib
import matplotlib.ticker

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

__all__ = [
    "trajectory_3d_figure",
    "states_figure",
    "step_response_figure",
    "pole_map_figure",
    "heatmap_figure",
    "corners_figure",
    "laws_figure",
    "gain_step_figure",
]


def trajectory_3d_figure(traj: Any, *, title: str = ""):
    """3D trajectory with the waypoint polyline (Fig. 3a)."""
    fig = plt.figure(figsize=(6.0, 5.0))
    ax = fig.add_subplot(111, projection="3d")
    w = np.asarray(traj.waypoints)
    p = traj.positions
    ax.plot(w[:, 0], w[:, 1], w[:, 2], "k--o", lw=1.0, ms=4, label="waypoint path")
    ax.plot(p[:, 0], p[:, 1], p[:, 2], "C0", lw=1.6, label="UAV")
    for axis in (ax.xaxis, ax.yaxis, ax.zaxis):  # few ticks: the 3D projection crowds them
        axis.set_major_locator(matplotlib.ticker.MaxNLocator(nbins=5, steps=[1, 2, 2.5, 5, 10]))
    ax.tick_params(labelsize=8, pad=1)
    ax.set_xlabel("x (m)", labelpad=4)
    ax.set_ylabel("y (m)", labelpad=4)
    ax.set_zlabel("z (m)", labelpad=4)
    ax.legend(loc="upper left")
    ax.set_title(title or "UAV 3D path")
    return fig


def states_figure(traj: Any, *, reference: tuple[float, float] | None = None, title: str = ""):
    """Heading, pitch, load factor and bank against time (Fig. 3b, plus bank)."""
    fig, axs = plt.subplots(4, 1, figsize=(6.5, 7.0), sharex=True)
    t = traj.t
    st = traj.states
    u = traj.controls
    axs[0].plot(t, np.degrees(st[:, 3]), "C0")
    axs[1].plot(t, np.degrees(st[:, 4]), "C1")
    axs[2].plot(t, u[:, 1], "C2")
    axs[3].plot(t, np.degrees(u[:, 0]), "C3")
    if reference is not None:
        axs[0].axhline(math.degrees(reference[0]), color="k", ls=":", lw=0.8)
        axs[1].axhline(math.degrees(reference[1]), color="k", ls=":", lw=0.8)
    axs[2].axhline(1.0, color="k", ls=":", lw=0.8)
    for ax, lab in zip(axs, ["heading psi (deg)", "pitch theta (deg)", "load factor eta", "bank phi (deg)"]):
        ax.set_ylabel(lab)
        ax.grid(alpha=0.3)
    axs[-1].set_xlabel("t (s)")
    axs[0].set_title(title or "heading, pitch, load factor and bank")
    fig.tight_layout()
    return fig


def step_response_figure(analysis: dict[str, Any], *, title: str = ""):
    """Linear step responses beside the nonlinear ones, per channel."""
    fig, axs = plt.subplots(1, 2, figsize=(10.0, 3.6), sharey=True)
    for ax, ch in zip(axs, ("horizontal", "vertical")):
        c = analysis["_curves"][ch]
        r = analysis[ch]
        ax.plot(c["t_lin"], c["y_lin"], "C0", label=f"linear, Ts = {r['settling_time_linear']:.2f} s")
        if "t_nl" in c:
            ax.plot(c["t_nl"], c["y_nl"], "C1--", label=f"nonlinear, Ts = {r['settling_time_nonlinear']:.2f} s")
        ax.axhspan(0.98, 1.02, color="0.85", zorder=0)
        ax.set_title(f"{ch} channel: zeta = {r['damping_ratio']:.2f}, wn = {r['natural_frequency']:.2f} rad/s")
        ax.set_xlabel("t (s)")
        ax.grid(alpha=0.3)
        ax.legend(loc="lower right", fontsize=8)
        ax.set_xlim(0, max(c["t_lin"][-1] * 0.6, 5.0))
    axs[0].set_ylabel("deviation / path offset")
    fig.suptitle(title or "response to a 1 m sideways jump of the path")
    fig.tight_layout()
    return fig


def pole_map_figure(poles: pd.DataFrame, *, title: str = ""):
    """Pole map of the horizontal channel: columns ``K1, R1, re, im``; colour = K1 (log), marker = R1."""
    fig, ax = plt.subplots(figsize=(7.0, 4.6))
    markers = "osD^v<>"
    norm = matplotlib.colors.LogNorm(vmin=poles["K1"].min(), vmax=poles["K1"].max())
    sc = None
    for i, (r, grp) in enumerate(poles.groupby("R1")):
        for sign in (1.0, -1.0):
            sc = ax.scatter(grp["re"], sign * grp["im"], c=grp["K1"], cmap="plasma", norm=norm, s=18,
                            marker=markers[i % len(markers)], label=f"R1 = {r:g}" if sign > 0 else None)
    if sc is not None:
        fig.colorbar(sc, ax=ax, label="K1 (m/s^2/rad)")
    ax.axvline(0, color="k", lw=0.6)
    ax.set_xlabel("Re (1/s)")
    ax.set_ylabel("Im (rad/s)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(title or "closed-loop poles of the horizontal channel over K1 (level flight)")
    return fig


def heatmap_figure(summary: pd.DataFrame, R: float, *, title: str = ""):
    """Heat maps of the worst corner settling time and the peak load factor over (K1, K2) at ``R1 = R2 = R``."""
    sub = summary[np.isclose(summary["R1"], R)]
    k1 = sorted(sub["K1"].unique())
    k2 = sorted(sub["K2"].unique())
    fig, axs = plt.subplots(1, 2, figsize=(10.5, 4.2))
    for ax, col, lab in zip(axs, ("settle", "peak_eta"), ("worst settling time (s)", "peak load factor asked")):
        m = np.full((len(k2), len(k1)), np.nan)
        for _, r in sub.iterrows():
            m[k2.index(r["K2"]), k1.index(r["K1"])] = r[col]
        im = ax.imshow(m, origin="lower", cmap="viridis", aspect="auto")
        for i in range(len(k2)):
            for j in range(len(k1)):
                v = m[i, j]
                ax.text(j, i, "n/s" if not np.isfinite(v) else f"{v:.1f}" if col == "settle" else f"{v:.2f}", ha="center", va="center", color="w", fontsize=8)
        ax.set_xticks(range(len(k1)), [f"{v:g}" for v in k1])
        ax.set_yticks(range(len(k2)), [f"{v:g}" for v in k2])
        ax.set_xlabel("K1 (m/s^2/rad)")
        ax.set_ylabel("K2 (m/s^2/rad)")
        ax.set_title(lab)
        fig.colorbar(im, ax=ax)
    fig.suptitle(title or f"corner set, R1 = R2 = {R:g} 1/s^2")
    fig.tight_layout()
    return fig


def corners_figure(batch: Any, cases: Sequence[Any], *, title: str = ""):
    """Top view of the horizontal corners and side view of the vertical ones for one gain set."""
    fig, axs = plt.subplots(1, 2, figsize=(11.0, 4.5))
    for i, case in enumerate(cases):
        tr = batch.trajectory(i)
        w = case.waypoints
        ax = axs[0] if case.channel == "horizontal" else axs[1]
        j, k = (0, 1) if case.channel == "horizontal" else (0, 2)
        ax.plot(w[:, j], w[:, k], "k--", lw=0.8)
        ax.plot(tr.positions[:, j], tr.positions[:, k], lw=1.3, label=case.name)
    axs[0].set_xlabel("x (m)")
    axs[0].set_ylabel("y (m)")
    axs[0].set_aspect("equal")
    axs[0].set_title("horizontal turns (top view)")
    axs[1].set_xlabel("x (m)")
    axs[1].set_ylabel("z (m)")
    axs[1].set_aspect("equal")
    axs[1].set_title("climbs and descents at the limits (side view)")
    for ax in axs:
        ax.legend(fontsize=7)
        ax.grid(alpha=0.3)
    fig.suptitle(title)
    fig.tight_layout()
    return fig


def laws_figure(trajs: Sequence[Any], waypoints: np.ndarray, *, title: str = ""):
    """Top view of several laws flying the same corner, and their deviation against time."""
    from .following import polyline_distance

    fig, axs = plt.subplots(1, 2, figsize=(11.0, 4.2))
    w = np.asarray(waypoints)
    axs[0].plot(w[:, 0], w[:, 1], "k--", lw=0.8, label="path")
    for tr in trajs:
        axs[0].plot(tr.positions[:, 0], tr.positions[:, 1], lw=1.2, label=tr.law)
        axs[1].plot(tr.t, polyline_distance(w, tr.positions), lw=1.2, label=tr.law)
    axs[0].set_aspect("equal")
    axs[0].set_xlabel("x (m)")
    axs[0].set_ylabel("y (m)")
    axs[1].set_xlabel("t (s)")
    axs[1].set_ylabel("distance to path (m)")
    axs[1].set_yscale("symlog", linthresh=1.0)
    for ax in axs:
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.suptitle(title)
    fig.tight_layout()
    return fig


def gain_step_figure(curves: Sequence[tuple[str, np.ndarray, np.ndarray]], *, title: str = ""):
    """Linear step responses (horizontal channel) for several gain sets: ``(label, t, y)``."""
    fig, ax = plt.subplots(figsize=(7.0, 4.0))
    for label, t, y in curves:
        ax.plot(t, y, lw=1.3, label=label)
    ax.axhspan(0.98, 1.02, color="0.85", zorder=0)
    ax.set_xlabel("t (s)")
    ax.set_ylabel("e_h / path offset")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(title or "step responses of the linearized horizontal channel")
    return fig
