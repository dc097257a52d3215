"""Figures and reports from stored results (never from live planner objects).

:func:`write_compare_outputs` turns the runs of a sweep (read back from the results
store) into the files of the ``uavplan compare`` contract: ``runs.csv``,
``table.csv``, ``table.md`` and the figures

``anytime.png`` / ``anytime_evaluations.png``
    Median ratio of the best cost so far to the best-known cost against computation
    time (evaluations) on a log axis, with interquartile bands, one line per planner,
    rebuilt from the anytime traces of each planner's runs at its largest budget. At
    time t a run's value is its best cost so far over the best-known cost of its
    problem, ``inf`` before its first feasible path; where the median is ``inf`` the
    line is not drawn, and the band is drawn where both quartiles are finite. A
    planner whose median run never has a feasible path is named on the plot with its
    success rate (never left out silently). The right panel zooms on the last 15 %
    above the best-known cost.
``profiles.png``
    Dolan-Moré performance profiles, one panel per budget: the fraction of runs
    (problem x repetition) whose cost is within a factor tau of the problem's
    best-known cost, against tau.
``boxplots.png``
    Box plots of that ratio per planner, one panel per budget (feasible runs; the
    success rate is under each planner's name).
``gallery.png``
    The best path of each planner on a few problems, a 3D view and a top view each;
    the figure names the problems it leaves out and why, and the planners that found
    no feasible path; planners on the same route are drawn so that both show.

:func:`assemble_report` writes ``REPORT.md`` from Markdown sections.
"""

from __future__ import annotations

import math
import os
import platform
from pathlib import Path
from typing import Any, Mapping, Sequence

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from .io import save_figure, write_csv, write_text  # noqa: E402
from .plots import NO_FEASIBLE, note_not_drawn, path_styles, quiet_minor_log_labels  # noqa: E402
from .store import parse_path, parse_trace  # noqa: E402
from .tables import add_ratios, anytime_table, best_known, quantile, table_markdown  # noqa: E402

__all__ = [
    "anytime_matrix",
    "anytime_figure",
    "profile_figure",
    "boxplot_figure",
    "gallery_figure",
    "consistency_figure",
    "write_compare_outputs",
    "order_runs",
    "assemble_report",
    "FIGURES",
]

#: Figure files written by :func:`write_compare_outputs`, with captions.
FIGURES = {
    "anytime.png": "Anytime quality: median ratio of the best cost so far to the best-known cost against computation time (log), IQR bands, from the traces of each planner's runs at its largest budget.",
    "anytime_evaluations.png": "The same against path evaluations.",
    "profiles.png": "Performance profiles (Dolan-Moré): fraction of runs within a factor tau of the best-known cost.",
    "boxplots.png": "Cost ratio to the best-known cost per planner and budget (feasible runs; success rate in brackets).",
    "gallery.png": "Best path of each planner on the problems with the longest detours (best-known cost over the start-goal distance), in 3D and from above; the footer names the problems left out, a legend entry 'same route as X' marks paths drawn over one another.",
}


def _planner_colors(planners: Sequence[str]) -> dict[str, Any]:
    cmap = plt.get_cmap("tab10")
    return {p: cmap(i % 10) for i, p in enumerate(planners)}


def anytime_matrix(runs: pd.DataFrame, grid: np.ndarray, *, column: int = 0) -> np.ndarray:
    """Best-cost ratio of each run at each grid point, from the traces.

    Parameters
    ----------
    runs : DataFrame
        Runs with ``trace`` (JSON) and ``best_known`` columns.
    grid : ndarray, shape (G,)
        Times (``column=0``, seconds) or evaluation counts (``column=1``).
    column : {0, 1}
        Trace column the grid refers to.

    Returns
    -------
    ndarray, shape (n_runs, G)
        ``best cost so far / best-known``; ``inf`` before the first feasible path.
    """
    out = np.full((len(runs), grid.size), math.inf)
    for i, (text, bk) in enumerate(zip(runs["trace"], runs["best_known"])):
        tr = parse_trace(text)
        if tr.shape[0] == 0 or not math.isfinite(bk):
            continue
        idx = np.searchsorted(tr[:, column], grid, side="right") - 1
        vals = np.where(idx >= 0, tr[np.maximum(idx, 0), 2], math.inf)
        out[i] = vals / bk
    return out


def _column_quantiles(m: np.ndarray, qs: Sequence[float]) -> np.ndarray:
    return np.array([[quantile(m[:, j], q) for j in range(m.shape[1])] for q in qs])


def anytime_figure(frame: pd.DataFrame, best: pd.Series | None = None, *, by: str = "seconds", title: str = ""):
    """Anytime curves: median ratio to best-known (IQR band) against time or evaluations.

    Parameters
    ----------
    frame : DataFrame
        Runs (one budget kind).
    best : Series, optional
        Best-known cost per problem.
    by : {"seconds", "evaluations"}
        The x axis.
    title : str

    Returns
    -------
    matplotlib.figure.Figure
    """
    df = add_ratios(frame, best)
    df = df[df["status"] != "error"]
    col = 0 if by == "seconds" else 1
    fig, axes = plt.subplots(1, 2, figsize=(13, 4.8))
    planners = list(dict.fromkeys(df["planner"]))
    colors = _planner_colors(planners)
    styles = dict(zip(planners, path_styles(len(planners))))
    top = 1.1
    curves = []
    not_drawn = []
    spans = []  # (first, last) time or evaluation count of each planner's traces
    for p in planners:
        g = df[df["planner"] == p]
        g = g[g["budget"] == g["budget"].max()]
        b = _budget_label(g["budget_kind"].iloc[0], g["budget"].max())
        traces = [parse_trace(t) for t in g["trace"]]
        xs = np.concatenate([tr[:, col] for tr in traces if tr.shape[0]] or [np.zeros(0)])
        if xs.size == 0:
            not_drawn.append(f"{p}: no anytime trace ({len(g)} runs at {b})")
            continue
        pos = xs[xs > 0]
        lo = max(float(pos.min()) if pos.size else 1e-5, 1e-6 if col == 0 else 1.0)
        hi = max(float(xs.max()), lo * 10)
        spans.append((lo, hi))
        grid = np.geomspace(lo, hi, 200)
        m = anytime_matrix(g, grid, column=col)
        q25, med, q75 = _column_quantiles(m, (0.25, 0.5, 0.75))
        finite = np.isfinite(med)
        if not finite.any():
            share = g["feasible"].astype(bool).mean()
            not_drawn.append(f"{p}: {NO_FEASIBLE} in the median run ({100 * share:.0f}% of {len(g)} runs at {b} found one)")
            continue
        top = max(top, float(np.nanmax(med[finite])) * 1.08)
        curves.append((p, grid, q25, med, q75, b, len(g)))
    top = min(top, 4.0)
    zoom = 1.15
    for ax, ylim in ((axes[0], (0.98, top)), (axes[1], (0.995, zoom))):
        for p, grid, q25, med, q75, b, n in curves:
            c = colors[p]
            ok = np.isfinite(q25) & np.isfinite(q75)  # the band only where both quartiles exist
            ax.fill_between(grid[ok], q25[ok], q75[ok], color=c, alpha=0.15, lw=0)
            st = styles[p]  # curves on top of one another (e.g. all at 1.0) both show
            ax.plot(grid, np.where(np.isfinite(med), med, np.nan), color=c, ls=st["ls"], lw=0.7 * st["lw"] + 0.5,
                    label=f"{p} ({n} runs at {b})")
        ax.set_xscale("log")
        ax.set_ylim(*ylim)
        ax.axhline(1.0, color="k", lw=0.6, ls=":")
        ax.set_xlabel("computation time (s)" if col == 0 else "path evaluations")
        ax.grid(True, which="both", alpha=0.3)
    for ax in axes:
        quiet_minor_log_labels(ax)
    axes[0].set_ylabel("best cost so far / best-known cost")
    axes[0].set_title("all")
    axes[1].set_title(f"zoom: within {100 * (zoom - 1):.0f} % of best-known")
    if curves:
        axes[1].legend(fontsize=7, loc="upper right")
        note_not_drawn(axes[0], not_drawn, alone=False)
    else:  # nothing to draw: both panels say why, over the span the runs searched
        for ax in axes:
            note_not_drawn(ax, not_drawn, alone=True)
            if spans:
                ax.set_xlim(min(a for a, _ in spans), max(b for _, b in spans))
    fig.suptitle(title or "anytime quality: median over runs, interquartile band")
    fig.tight_layout()
    return fig


def _budget_label(kind: str, b: float) -> str:
    return f"{b:g} s" if kind == "seconds" else f"{int(b)} evals"


def profile_figure(frame: pd.DataFrame, best: pd.Series | None = None):
    """Dolan-Moré performance profiles, one panel per budget.

    Returns
    -------
    matplotlib.figure.Figure
    """
    df = add_ratios(frame, best)
    df = df[np.isfinite(df["best_known"])]
    budgets = sorted(df[["budget_kind", "budget"]].drop_duplicates().itertuples(index=False, name=None))
    n = max(1, len(budgets))
    fig, axes = plt.subplots(1, n, figsize=(4.2 * n, 3.8), squeeze=False, sharey=True)
    planners = list(dict.fromkeys(df["planner"]))
    colors = _planner_colors(planners)
    finite = df["ratio"][np.isfinite(df["ratio"])]
    tau_max = max(1.5, float(finite.quantile(0.98)) * 1.05) if len(finite) else 2.0
    taus = np.geomspace(1.0, tau_max, 300)
    for ax, (kind, b) in zip(axes[0], budgets):
        g = df[(df["budget_kind"] == kind) & (df["budget"] == b)]
        for p in planners:
            r = g.loc[g["planner"] == p, "ratio"].to_numpy(dtype=float)
            if r.size == 0:
                continue
            frac = (r[None, :] <= taus[:, None] * (1 + 1e-12)).mean(axis=1)
            ax.step(taus, frac, where="post", color=colors[p], lw=1.7, label=p)
        ax.set_xscale("log")
        ax.set_title(f"budget {_budget_label(kind, b)}")
        ax.set_xlabel("tau (cost / best-known)")
        ax.set_ylim(0, 1.02)
        ax.grid(True, which="both", alpha=0.3)
    axes[0][0].set_ylabel("fraction of runs with ratio <= tau")
    if budgets:
        axes[0][-1].legend(fontsize=8, loc="lower right")
    else:
        note_not_drawn(axes[0][0], [f"{NO_FEASIBLE} in any run"], alone=True)
    fig.suptitle("performance profiles")
    fig.tight_layout()
    return fig


def boxplot_figure(frame: pd.DataFrame, best: pd.Series | None = None):
    """Box plots of the cost ratio per planner, one panel (row) per budget.

    Returns
    -------
    matplotlib.figure.Figure
    """
    df = add_ratios(frame, best)
    budgets = sorted(df[["budget_kind", "budget"]].drop_duplicates().itertuples(index=False, name=None))
    n = max(1, len(budgets))
    planners = list(dict.fromkeys(df["planner"]))
    colors = _planner_colors(planners)
    fig, axes = plt.subplots(n, 1, figsize=(max(5.0, 0.9 * len(planners) + 2.0), 3.4 * n), squeeze=False, sharey=True)
    for ax, (kind, b) in zip(axes[:, 0], budgets):
        g = df[(df["budget_kind"] == kind) & (df["budget"] == b)]
        data, labels, cols = [], [], []
        for p in planners:
            gp = g[g["planner"] == p]
            if len(gp) == 0:
                continue
            r = gp["ratio"].to_numpy(dtype=float)
            r = r[np.isfinite(r)]
            data.append(r if r.size else np.array([np.nan]))
            labels.append(f"{p}\n({100 * gp['feasible'].mean():.0f}%)")
            cols.append(colors[p])
        if data:
            bp = ax.boxplot(data, patch_artist=True, showfliers=True, widths=0.6)
            for patch, c in zip(bp["boxes"], cols):
                patch.set_facecolor(c)
                patch.set_alpha(0.55)
            ax.set_xticks(range(1, len(labels) + 1), labels, rotation=30, fontsize=8)
        ax.axhline(1.0, color="k", lw=0.6, ls=":")
        ax.set_title(f"budget {_budget_label(kind, b)}")
        ax.grid(True, axis="y", alpha=0.3)
    for ax in axes[:, 0]:
        ax.set_ylabel("cost / best-known cost")
    fig.tight_layout()
    return fig


def _stored_problems(frame: pd.DataFrame, problems: pd.DataFrame) -> dict[str, Any]:
    """The :class:`planners.Problem` of each problem of ``frame`` that the store's
    ``problems`` table holds (the version whose scenario digest the runs name)."""
    from .harness import ProblemSpec

    known = set(problems["problem"])
    built = {}
    for pid in sorted(p for p in frame["problem"].unique() if p in known):
        recs = problems[problems["problem"] == pid]
        if "scenario_digest" in frame.columns:
            digest = frame.loc[frame["problem"] == pid, "scenario_digest"].iloc[0]
            recs = recs[recs["scenario_digest"] == digest] if (recs["scenario_digest"] == digest).any() else recs
        rec = recs.iloc[-1]
        seed = None if pd.isna(rec["scenario_seed"]) else int(rec["scenario_seed"])
        built[pid] = ProblemSpec(pid, rec["scenario"], seed, int(rec["uav"]), rec["scenario_toml"]).build()
    return built


def _best_paths(frame: pd.DataFrame, pid: str, planners: Sequence[str]) -> tuple[list[tuple[str, np.ndarray, float]], list[str]]:
    """(planner, path, cost) of each planner's best feasible run on ``pid``, and the
    planners that ran on it without a feasible path."""
    g = frame[frame["problem"] == pid]
    found, none = [], []
    for p in planners:
        gp = g[g["planner"] == p]
        ok = gp[gp["feasible"].astype(bool)]
        if len(ok):
            r = ok.loc[ok["cost"].astype(float).idxmin()]
            found.append((p, parse_path(r["path"]), float(r["cost"])))
        elif len(gp):
            none.append(p)
    return found, none


def _left_out_lines(left_out: Sequence[tuple[str, str]], *, width: int = 12) -> list[str]:
    """Footer lines naming the problems not drawn, grouped by reason (at most ``width`` names each)."""
    lines = []
    for why in dict.fromkeys(w for _, w in left_out):
        ids = [pid for pid, w in left_out if w == why]
        more = f" and {len(ids) - width} more" if len(ids) > width else ""
        lines.append(f"not shown ({why}): {', '.join(ids[:width])}{more}")
    return lines


def gallery_figure(frame: pd.DataFrame, problems: pd.DataFrame, *, n_problems: int = 4, same_tol: float = 0.01):
    """The best path of each planner on ``n_problems`` problems: a 3D view and a top view
    (the buildings hide paths in 3D) per problem, one row each.

    The problems shown are those whose best-known path makes the longest detour
    (best-known cost over the start-goal distance), where the planners' routes differ
    most; problems no run solved come last and are drawn with a note. Nothing is left
    out silently: the footer names the problems not drawn and why, and each top view
    names the planners that found no feasible path there. Planners' paths are drawn with
    falling widths and distinct styles and markers (:func:`experiments.plots.path_styles`);
    a path within ``same_tol`` of the largest world extent of an earlier planner's
    everywhere is labelled "same route as" that planner.

    Parameters
    ----------
    frame : DataFrame
        Runs (``problem, planner, feasible, cost, path``).
    problems : DataFrame
        The store's ``problems`` table (scenario text to rebuild the worlds).
    n_problems : int
    same_tol : float
        Fraction of the world's largest extent below which two paths are the same route.

    Returns
    -------
    matplotlib.figure.Figure
    """
    from .plots import draw_world, draw_world_top, path_styles, same_routes

    built = _stored_problems(frame, problems)
    best = best_known(frame)

    def detour(pid: str) -> float:
        prob = built[pid]
        b = best.get(pid, math.nan)
        return float(b) / float(np.linalg.norm(prob.goal - prob.start)) if math.isfinite(b) else -math.inf

    ranked = sorted(built, key=lambda pid: (-detour(pid), pid))
    ids = ranked[:n_problems]
    left_out = [(pid, "no scenario in the store") for pid in sorted(set(frame["problem"]) - set(built))]
    left_out += [(pid, "no feasible path" if detour(pid) == -math.inf else "shorter detours") for pid in ranked[n_problems:]]
    footer = [f"{len(ids)} of {len(set(frame['problem']))} problems shown, longest detours first"] + _left_out_lines(left_out)
    rows = max(1, len(ids))
    fig = plt.figure(figsize=(15.5, 5.0 * rows + 0.25 * len(footer)))
    grid = fig.add_gridspec(rows, 3, width_ratios=(1.2, 1.0, 0.45), wspace=0.12)
    planners = list(dict.fromkeys(frame["planner"]))
    colors = _planner_colors(planners)
    style = dict(zip(planners, path_styles(len(planners))))
    for k, pid in enumerate(ids):
        prob = built[pid]
        ax = fig.add_subplot(grid[k, 0], projection="3d")
        top = fig.add_subplot(grid[k, 1])
        draw_world(ax, prob.world, colorbar=False, alpha=0.35)
        draw_world_top(top, prob.world, colorbar=True)
        found, none = _best_paths(frame, pid, planners)
        extent = max(hi - lo for lo, hi in prob.world.bounds)
        same = same_routes([(p, path) for p, path, _ in found], same_tol * extent)
        for p, path, cost in found:
            label = f"{p}: {cost:.0f}" + (f" (same route as {same[p]})" if p in same else "")
            kw = dict(color=colors[p], **style[p])
            ax.plot(path[:, 0], path[:, 1], path[:, 2], **kw)
            top.plot(path[:, 0], path[:, 1], label=label, **kw)
        for a3, a2, mk, pt, s in ((ax, top, "^", prob.start, 60), (ax, top, "*", prob.goal, 110)):
            a3.scatter(*pt, marker=mk, s=s, c="k")
            a2.scatter(pt[0], pt[1], marker=mk, s=s, c="k", zorder=6)
        ax.view_init(elev=30, azim=-65)
        ratio = "no feasible path" if detour(pid) == -math.inf else f"best-known / straight line = {detour(pid):.4f}"
        ax.set_title(f"{pid} ({ratio})", fontsize=10)
        top.set_title("top view", fontsize=10)
        note_not_drawn(top, [f"{NO_FEASIBLE}: {', '.join(none)}"] if none else [], alone=not found)
        if found:
            top.legend(*top.get_legend_handles_labels(), fontsize=7.5, loc="upper left", bbox_to_anchor=(1.32, 1.0),
                       title="Eq. 1 cost", title_fontsize=8, frameon=False)
    fig.text(0.01, 0.005, "\n".join(footer), ha="left", va="bottom", fontsize=8)
    fig.suptitle("best path of each planner (3D and top view; legend: Eq. 1 cost)")
    fig.subplots_adjust(left=0.02, right=0.98, top=1 - 0.9 / fig.get_figheight(), bottom=(0.35 + 0.14 * len(footer)) / fig.get_figheight())
    return fig


def consistency_figure(frame: pd.DataFrame, boxes: np.ndarray, *, rel: float = 0.01):
    """Final costs of the repeated runs of each planner on one problem, coloured by route.

    Parameters
    ----------
    frame : DataFrame
        Runs of one problem (``planner, feasible, cost, path``).
    boxes : ndarray, shape (M, 6)
        The problem's obstacles (for :func:`experiments.consistency.route_signature`).
    rel : float
        Half-width of the band drawn around each planner's modal cost.

    Returns
    -------
    matplotlib.figure.Figure
        One column per planner: a dot per run (jittered), filled when the run takes
        the planner's most common route, hollow otherwise; the grey band is the modal
        cost +- ``rel``.
    """
    from collections import Counter

    from .consistency import modal_cost, route_signature

    planners = list(dict.fromkeys(frame["planner"]))
    colors = _planner_colors(planners)
    fig, ax = plt.subplots(figsize=(max(5.0, 1.1 * len(planners) + 2), 4.2))
    rng = np.random.default_rng(0)  # jitter only
    for i, p in enumerate(planners):
        g = frame[(frame["planner"] == p) & frame["feasible"].astype(bool)]
        if len(g) == 0:
            continue
        cost = g["cost"].to_numpy(dtype=float)
        sigs = [route_signature(parse_path(t), boxes) for t in g["path"]]
        modal_sig = Counter(sigs).most_common(1)[0][0]
        mc, _ = modal_cost(cost, rel)
        ax.fill_between([i - 0.35, i + 0.35], mc * (1 - rel), mc * (1 + rel), color="0.85", lw=0)
        x = i + rng.uniform(-0.25, 0.25, size=cost.size)
        same = np.array([s == modal_sig for s in sigs])
        ax.scatter(x[same], cost[same], s=16, color=colors[p], label=None)
        ax.scatter(x[~same], cost[~same], s=16, facecolors="none", edgecolors=colors[p])
    ax.set_xticks(range(len(planners)), planners, rotation=30, fontsize=8)
    ax.set_ylabel("final Eq. 1 cost")
    ax.set_title("repeated runs on one problem (filled: most common route; band: modal cost +- 1 %)", fontsize=9)
    ax.grid(True, axis="y", alpha=0.3)
    fig.tight_layout()
    return fig


def order_runs(frame: pd.DataFrame, planners: Sequence[str] | None = None) -> pd.DataFrame:
    """Runs sorted by planner (in the order of ``planners``, others after them
    alphabetically), then problem, budget and repetition, so that tables and figures
    do not depend on the order in which tasks finished."""
    if len(frame) == 0:
        return frame
    names = list(dict.fromkeys(list(planners or []) + sorted(set(frame["planner"]) - set(planners or []))))
    rank = frame["planner"].map({p: i for i, p in enumerate(names)})
    cols = [c for c in ("problem", "budget_kind", "budget", "repetition") if c in frame.columns]
    return frame.assign(_rank=rank).sort_values(["_rank", *cols], kind="stable").drop(columns="_rank").reset_index(drop=True)


def write_compare_outputs(
    out: str | os.PathLike[str],
    store: Any,
    keys: Sequence[str] | None = None,
    *,
    figures: bool = True,
    n_gallery: int = 4,
    planners: Sequence[str] | None = None,
) -> dict[str, Any]:
    """Write ``runs.csv``, ``table.csv``, ``table.md`` and the figures into ``out``.

    Parameters
    ----------
    out : path-like
        The sweep directory (beside the store).
    store : experiments.store.ResultsStore
    keys : sequence of str, optional
        Task keys of the sweep to tabulate and plot (default: every run in the store).
        ``runs.csv`` always exports the whole store; best-known costs are taken over
        the whole store.
    figures : bool
    n_gallery : int
        Problems in the gallery.
    planners : sequence of str, optional
        Order of the planners in tables and figures (default: alphabetical).

    Returns
    -------
    dict
        ``table`` (DataFrame), ``markdown`` (str), ``files`` (list of written names),
        ``frame`` (the runs tabulated), ``best`` (best-known per problem).
    """
    out = Path(out)
    everything = store.frame()
    best, beaten = _best_known_with_reference(everything)
    frame = everything if keys is None else everything[everything["key"].isin(set(keys))].reset_index(drop=True)
    frame = order_runs(frame, planners)
    files = []
    write_csv(out / "runs.csv", everything)
    files.append("runs.csv")
    table = anytime_table(frame, best)
    write_csv(out / "table.csv", table)
    md = table_markdown(table)
    if beaten:
        md += (f"\nRuns of this sweep beat the stored reference (`experiments/scenarios/reference/`) on "
               f"{', '.join(beaten)}: their best-known cost is the sweep's.\n")
    md += _hardness_markdown(frame)
    write_text(out / "table.md", md)
    files += ["table.csv", "table.md"]
    if figures and len(frame):
        kinds = list(dict.fromkeys(frame["budget_kind"]))
        main = frame[frame["budget_kind"] == kinds[0]]
        save_figure(out / "anytime.png", anytime_figure(main, best, by="seconds"))
        save_figure(out / "anytime_evaluations.png", anytime_figure(main, best, by="evaluations"))
        save_figure(out / "profiles.png", profile_figure(frame, best))
        save_figure(out / "boxplots.png", boxplot_figure(frame, best))
        files += ["anytime.png", "anytime_evaluations.png", "profiles.png", "boxplots.png"]
        if n_gallery > 0:
            save_figure(out / "gallery.png", gallery_figure(frame, store.problems(), n_problems=n_gallery))
            files.append("gallery.png")
    return {"table": table, "markdown": md, "files": files, "frame": frame, "best": best}


def _hardness_markdown(frame: pd.DataFrame) -> str:
    """The hardness of the sweep's problems that have a stored reference run (empty if none)."""
    from .reference_costs import stored_hardness

    h = stored_hardness(frame) if len(frame) else pd.DataFrame()
    if not len(h):
        return ""
    lines = ["", "Problem hardness (stored reference run): best known / straight line, distinct routes found, "
             "routes within 2 % of the best.", "", "| problem | best known | hardness | routes | near routes |",
             "|---|---:|---:|---:|---:|"]
    lines += [f"| {r.problem} | {r.best_known:.1f} | {r.hardness:.3f} | {r.routes} | {r.near_routes} |" for r in h.itertuples()]
    return "\n".join(lines) + "\n"


def _best_known_with_reference(runs: pd.DataFrame) -> tuple[pd.Series, list[str]]:
    """Best-known cost per problem: the stored long reference run of the problem family
    (:func:`experiments.reference_costs.best_costs`), unless a run in ``runs`` did better, so
    ratios do not depend on what else is in a sweep. Also the problems where a run beat
    the reference."""
    if not len(runs):
        return pd.Series(dtype=float), []
    from .reference_costs import best_costs

    df = best_costs(runs)
    best = df.groupby("problem")["best_known"].min()
    best = best.where(np.isfinite(best), math.nan)
    beaten = sorted(df.loc[df["sweep_beats_reference"], "problem"].unique())
    return best, beaten


def assemble_report(path: str | os.PathLike[str], title: str, sections: Sequence[tuple[str, str]]) -> Path:
    """Write a Markdown report from ``(heading, body)`` sections, atomically.

    Parameters
    ----------
    path : path-like
        ``REPORT.md``.
    title : str
    sections : sequence of (str, str)
        Level-2 heading and Markdown body; a body that already starts with a level-2
        heading is written as is.
    """
    parts = [f"# {title}", ""]
    for heading, body in sections:
        body = body.strip("\n")
        if body.startswith("## "):
            parts += [body, ""]
        else:
            parts += [f"## {heading}", "", body, ""]
    return write_text(path, "\n".join(parts).rstrip() + "\n")
