"""The mission section of ``uavplan report``: default mission, consistency study, scale table.

:func:`write_mission_section` runs

1. the default mission (the paper's scenario, seed 0, 5 UAVs) with the reproducible
   evaluation clock, writing its contract files and figures, plus (unless
   ``quick``) the same mission once on the wall clock, for its timing;
2. the consistency study: the default mission over ``n_seeds`` seeds (scenario and
   planner seed together, evaluation clock): how many runs bring every UAV to its
   goal with no collision and no loss of separation, and the spread of arrival times
   and path lengths (the paper's 50 runs);
3. the scale table: the same kind of mission with 10, 20 and 50 UAVs in larger worlds
   (:func:`~experiments.scenarios.scaled_scenario`), flown for a fixed simulated time, to show how the cost
   of a simulated second grows with the number of UAVs and obstacles;

and returns the Markdown text (links relative to ``out_dir``). Everything is written
under ``out_dir / "mission"`` through :mod:`experiments.io`.
"""

from __future__ import annotations

import math
import os
import sys
import time
from collections import Counter
from pathlib import Path
from typing import Sequence

import numpy as np
import pandas as pd

from .io import ensure_out_dir, save_figure, write_csv, write_json, write_text
from .mission import INITIAL_BUDGET_S, MISSION_PLANNER
from .mission.config import LOITER_ROOM_WEIGHT
from .scenarios import MISSION_DEFAULTS, paper, scaled_scenario

__all__ = ["write_mission_section", "consistency_study", "scale_study", "studies_section", "unavoidable_section", "DEFAULT_RATE"]

#: Evaluations per simulated second of budget for the reproducible clock. The PSO
#: evaluates about 5e5 paths per second on one core of the reference machine, so 5000
#: per simulated second is a conservative one-hundredth of the wall clock's budget.
DEFAULT_RATE = 5000.0
#: Initial plan budget at the base (simulated seconds; the paper gives 60 s of wall
#: time): :data:`experiments.mission.INITIAL_BUDGET_S`, 10 s, 50000 evaluations at
#: DEFAULT_RATE, shared by the plan and its flight-check retries. Measured on the
#: 50-seed study: with 3 s (15000) a UAV starting next to another one sometimes found
#: no path around the other's plan at the base (47-49 of 50 clean, depending on the
#: planner); with 10 s all 50 are clean.
DEFAULT_INITIAL_S = INITIAL_BUDGET_S


def _clearance(flyable: bool | None = None) -> float:
    """The planning clearance MissionSim chooses for the paper's UAV (12 m/s; computed once per study),
    in the default mission or with ``flyable`` given."""
    from .mission import MissionConfig, MissionSettings

    cfg = MissionConfig() if flyable is None else MissionConfig(flyable=flyable)
    return MissionSettings.resolve(cfg, paper(0)).clearance


def _flyable(flyable: bool | None) -> dict:
    """The ``flyable`` keyword for :func:`run_mission` (none: the mission's default)."""
    return {} if flyable is None else {"flyable": bool(flyable)}


def _consistency_rows(args: tuple) -> list[dict]:
    """One mission of the consistency study (a picklable task): its per-UAV rows."""
    from .mission import EventKind, run_mission

    seed, planner, rate, initial_budget_s, clr, flyable = args
    log = run_mission(paper(int(seed)), planner, seed=int(seed), evaluation_rate=rate,
                      initial_budget_s=initial_budget_s, clearance=clr, **_flyable(flyable))
    s = log.summary
    fallbacks = Counter(p["uav"] for p in log.plans if p["kind"] == EventKind.FALLBACK.value)  # fallbacks taken
    ok = bool(s["clean"])  # every UAV home, no collision, no loss of separation, inside the bounds
    return [{
        "seed": int(seed), "uav": u["uav"], "status": u["status"], "reached_goal": u["reached_goal"],
        "arrival_time_s": u["arrival_time_s"], "path_length_m": u["path_length_m"], "replans": u["replans"],
        "unavoidable": u["unavoidable"], "min_clearance_m": u["min_clearance_m"],
        "min_separation_m": u["min_separation_m"], "mission_status": s["status"], "mission_ok": ok,
        "collisions": s["collisions"], "separation_losses": s["separation_losses"],
        "mission_replans": s["replans"], "wall_s": s["wall_s"], "fallbacks": int(fallbacks.get(u["uav"], 0)),
        "clearance_m": s["clearance_m"], "out_of_bounds_m": u["out_of_bounds_m"],
    } for u in s["uavs"]]


def consistency_study(
    seeds: Sequence[int], *, planner: str = MISSION_PLANNER, rate: float = DEFAULT_RATE,
    initial_budget_s: float = DEFAULT_INITIAL_S, clearance: float | None = None, workers: int = 1,
    progress: bool = False, flyable: bool | None = None,
) -> pd.DataFrame:
    """The default mission over several seeds (evaluation clock).

    Parameters
    ----------
    seeds : sequence of int
        Each seed generates the scenario (``paper(seed)``) and seeds the planner.
    planner : str
    rate : float
        Evaluations per simulated second of budget.
    initial_budget_s : float, s
    clearance : float, metres, optional
    workers : int
        Worker processes (``spawn``); each mission is reproducible from its seed, so
        the result does not depend on the number of workers.
    progress : bool
        Show a progress bar (tqdm, on standard error).
    flyable : bool, optional
        ``MissionConfig.flyable`` (default: the mission's default, flyable); the
        clearance is the one the mission derives for it unless ``clearance`` is given.

    Returns
    -------
    pandas.DataFrame
        One row per (seed, UAV): ``seed, uav, status, reached_goal, arrival_time_s,
        path_length_m, replans, unavoidable, min_clearance_m, min_separation_m``, plus
        the mission columns ``mission_status, mission_ok, collisions,
        separation_losses, mission_replans, wall_s``, in the order of ``seeds``.
    """
    import concurrent.futures as cf
    import multiprocessing

    from tqdm import tqdm

    if not isinstance(workers, int) or workers < 1:
        raise ValueError(f"workers: must be an integer >= 1, got {workers!r}")
    clr = _clearance(flyable) if clearance is None else clearance
    tasks = [(int(seed), planner, rate, initial_budget_s, clr, flyable) for seed in seeds]
    bar = tqdm(total=len(tasks), desc=f"missions ({planner})", unit="mission", disable=not progress, leave=False)
    rows: list[dict] = []
    try:
        if workers == 1 or len(tasks) <= 1:
            for task in tasks:
                rows += _consistency_rows(task)
                bar.update()
        else:
            ctx = multiprocessing.get_context("spawn")
            with cf.ProcessPoolExecutor(max_workers=min(workers, len(tasks)), mp_context=ctx) as pool:
                for r in pool.map(_consistency_rows, tasks):
                    rows += r
                    bar.update()
    finally:
        bar.close()
    return pd.DataFrame(rows)


def scale_study(
    sizes: Sequence[int], *, planner: str = MISSION_PLANNER, rate: float = DEFAULT_RATE, initial_budget_s: float = DEFAULT_INITIAL_S,
    sim_seconds: float = 60.0, seed: int = 0, clearance: float | None = None, flyable: bool | None = None,
) -> pd.DataFrame:
    """Cost of a simulated second against the number of UAVs (evaluation clock).

    Each mission is flown for ``sim_seconds`` of simulated time (the time limit) in
    :func:`~experiments.scenarios.scaled_scenario`; the wall time is split into the simulation itself
    (guidance steps, sensing, conflict checks, exact collision checks) and the planner.
    ``flyable`` flies the flyable mission (``MissionConfig.flyable``, derived clearance).

    Returns
    -------
    pandas.DataFrame
        One row per size: ``n_uavs, world_m, static, popups, sim_s, steps, sim_wall_s,
        planner_wall_s, wall_per_sim_s, sim_ms_per_uav_step, replans, collisions,
        separation_losses, initial_plans_wall_s``.
    """
    from .mission import run_mission

    clr = _clearance(flyable) if clearance is None else clearance
    rows = []
    for n in sizes:
        sc = scaled_scenario(int(n), seed)
        log = run_mission(sc, planner, seed=seed, evaluation_rate=rate, initial_budget_s=initial_budget_s,
                          clearance=clr, time_limit=sim_seconds, **_flyable(flyable))
        s = log.summary
        ev = log.events
        init = float(ev.loc[ev["kind"] == "plan", "planner_s"].sum())
        rows.append({
            "n_uavs": int(n), "world_m": sc.world.bounds[0][1], "static": len(sc.world.obstacles),
            "popups": len(sc.world.popups), "sim_s": s["sim_time_s"], "steps": s["steps"],
            "sim_wall_s": s["sim_wall_s"], "planner_wall_s": s["planner_wall_s"],
            "wall_per_sim_s": (s["sim_wall_s"] + s["planner_wall_s"] - init) / max(s["sim_time_s"], 1e-9),
            "sim_ms_per_uav_step": 1e3 * s["sim_wall_s"] / max(s["steps"] * int(n), 1),
            "replans": s["replans"], "collisions": s["collisions"], "separation_losses": s["separation_losses"],
            "initial_plans_wall_s": init,
        })
    return pd.DataFrame(rows)


def _study_row(planner: str, frame: pd.DataFrame, wall_s: float) -> dict:
    """One line of the planner table of the consistency study."""
    m = frame.groupby("seed").first()
    return {
        "planner": planner,
        "clean_missions": f"{int(m['mission_ok'].sum())} of {len(m)}",
        "with_collision": int((m["collisions"] > 0).sum()),
        "with_separation_loss": int((m["separation_losses"] > 0).sum()),
        "replans_per_mission": float(m["mission_replans"].mean()),
        "unavoidable_situations": int(frame["unavoidable"].sum()),
        "arrived_uavs": f"{int(frame['reached_goal'].astype(bool).sum())} of {len(frame)}",
        "study_wall_s": wall_s,
    }


def _consistency_figure(df: pd.DataFrame):
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(14, 4))
    per_uav = df.dropna(subset=["arrival_time_s"])
    uavs = sorted(df["uav"].unique())
    axes[0].boxplot([per_uav.loc[per_uav.uav == u, "arrival_time_s"] for u in uavs], tick_labels=[f"A{u + 1}" for u in uavs])
    axes[0].set_ylabel("arrival time (s)")
    axes[0].set_title("arrival times over the seeds")
    axes[1].boxplot([per_uav.loc[per_uav.uav == u, "path_length_m"] for u in uavs], tick_labels=[f"A{u + 1}" for u in uavs])
    axes[1].set_ylabel("flown path length (m)")
    axes[1].set_title("path lengths over the seeds")
    m = df.groupby("seed").agg(ok=("mission_ok", "first"), replans=("mission_replans", "first"))
    colors = ["tab:green" if ok else "tab:red" for ok in m["ok"]]
    axes[2].bar(m.index.astype(str), m["replans"], color=colors)
    axes[2].set_xlabel("seed (green: every UAV at its goal, no collision, no loss of separation)")
    axes[2].set_ylabel("replans in the mission")
    axes[2].tick_params(axis="x", labelsize=6, rotation=90)
    fig.tight_layout()
    return fig


def _scale_figure(df: pd.DataFrame):
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.5, 4))
    ax.plot(df["n_uavs"], df["wall_per_sim_s"], "o-", label="wall s per simulated s (sim + replans)")
    ax.plot(df["n_uavs"], df["sim_wall_s"] / df["sim_s"], "s--", label="simulation only")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("UAVs (world grows to keep the density)")
    ax.set_ylabel("wall-clock seconds per simulated second")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    return fig


def _md_table(df: pd.DataFrame, floatfmt: str = ".2f") -> str:
    cols = list(df.columns)
    lines = ["| " + " | ".join(cols) + " |", "| " + " | ".join("---" for _ in cols) + " |"]
    for r in df.astype(object).itertuples(index=False):
        cells = []
        for v in r:
            if v is None:
                cells.append("-")
            elif isinstance(v, (float, np.floating)):
                cells.append("-" if not math.isfinite(v) else format(v, floatfmt))
            else:
                cells.append(str(v))
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def write_mission_section(
    out_dir: Path, *, quick: bool = False, n_seeds: int | None = None, scale_sizes: Sequence[int] | None = None,
    wall_clock: bool | None = None, planner: str = MISSION_PLANNER, workers: int | None = None,
    compare_planners: Sequence[str] | None = None, progress: bool | None = None,
) -> str:
    """Run the mission studies, write their files under ``out_dir/"mission"``, return Markdown.

    Parameters
    ----------
    out_dir : pathlib.Path
        The report directory; links in the returned text are relative to it.
    quick : bool
        A short version for tests (under ~15 s): 1 seed, a 5-UAV scale point, no
        wall-clock run, a short animation.
    n_seeds : int, optional
        Seeds of the consistency study (default 20, quick 1; seeds 0-99 are stored studies
        of :mod:`experiments.mission_studies`, read by :func:`studies_section`).
    scale_sizes : sequence of int, optional
        UAV counts of the scale table (default 5, 10, 20; quick 5; 10-100 UAVs are stored
        ``scale`` studies).
    wall_clock : bool, optional
        Also fly the default mission on the wall clock (each replan gets T_m real
        seconds; about a minute); default: not quick.
    planner : str
    workers : int, optional
        Worker processes of the consistency studies (default: the machine's cores).
    compare_planners : sequence of str, optional
        Planners whose consistency over the same seeds is flown and tabulated next to
        ``planner``'s (default none: the planner tables are the stored ``planners`` studies
        of :mod:`experiments.mission_studies`, read by :func:`studies_section`).
    progress : bool, optional
        Progress bars (default: when standard error is a terminal).

    Returns
    -------
    str
        The Markdown section.
    """
    out_dir = Path(out_dir)
    root = ensure_out_dir(out_dir / "mission")
    n_seeds = (1 if quick else 20) if n_seeds is None else int(n_seeds)
    if n_seeds < 1:
        raise ValueError(f"n_seeds: must be >= 1, got {n_seeds}")
    scale_sizes = ((5,) if quick else (5, 10, 20)) if scale_sizes is None else tuple(scale_sizes)
    wall_clock = (not quick) if wall_clock is None else bool(wall_clock)
    workers = (os.cpu_count() or 1) if workers is None else int(workers)
    compare_planners = () if compare_planners is None else tuple(compare_planners)
    compare_planners = tuple(p for p in compare_planners if p != planner)
    if progress is None:
        progress = sys.stderr.isatty()
    clr = _clearance()
    rel = lambda p: Path(p).relative_to(out_dir).as_posix()  # noqa: E731
    room = (f", and every plan prefers room for it (`loiter_room`: Eq. 1 plus {LOITER_ROOM_WEIGHT:g} x the length "
            "along which no loiter fits beside the path)") if MISSION_DEFAULTS["loiter_room"] else ""

    lines = [
        "The multi-UAV mission of the paper (Sections II.B, II.C and V): 5 UAVs at 12 m/s in the 1000 m x 1000 m "
        "world with 15 static boxes and 5 pop-ups, sensor range 100 m, communication range 250 m, separation 20 m, "
        f"guidance K1 = K2 = 10, planner `{planner}`, clearance {clr:.1f} m. Flyable mission (the default, "
        "`MissionConfig.flyable`): plans with turn radius R = 1.2 x the minimum (17.6 m) from the UAV's heading, "
        "slopes within tan(20 deg), flown by the tracker; the clearance is the 5 m standoff + the tracking bound "
        f"+ V dt + 0.5 m sensing margin; a loiter circle of radius R is the fallback{room}. "
        f"Reproducible clock: {DEFAULT_RATE:g} evaluations per simulated second of budget, initial plans "
        f"{DEFAULT_INITIAL_S:g} s at the base (the paper: 60 s). Replans get T_m (capped at sensor range / V = "
        f"8.3 s); a plan's flight-check retries share its budget. `{MISSION_PLANNER}` is the mission's default "
        "planner, chosen from the stored studies in the table below (its `default` column marks the rows flown "
        "with the default mission; the README's \"Where the mission stands\" gives the comparison). UAVs are "
        "named `uav0`, `uav1`, ... in figures, event details and the console (`uav` = 0, 1, ... in the CSV files).",
        "",
    ]
    lines += _default_section(root, rel, planner, clr, quick=quick, wall_clock=wall_clock)
    lines += _consistency_section(root, rel, planner, clr, n_seeds, compare_planners, workers=workers, progress=progress)
    lines += _scale_section(root, rel, planner, clr, scale_sizes, quick=quick)
    lines += studies_section(root / "studies")
    text = "\n".join(lines)
    write_text(root / "mission.md", text)
    return text


def _default_section(root: Path, rel, planner: str, clr: float, *, quick: bool, wall_clock: bool) -> list[str]:
    """The default mission (seed 0, evaluation clock; and once on the wall clock): its files and Markdown."""
    from .mission import run_mission
    from .mission.files import events_table, write_mission_files

    sc = paper(0)
    log = run_mission(sc, planner, seed=0, evaluation_rate=DEFAULT_RATE, initial_budget_s=DEFAULT_INITIAL_S, clearance=clr)
    d = ensure_out_dir(root / "default")
    written = write_mission_files(d, log, frames=6 if quick else 60)
    replan_pngs = [d / n for n in written if n.startswith("replan_")]
    gif = d / "mission.gif"
    s = log.summary
    wall_line = ""
    if wall_clock:
        w0 = time.perf_counter()
        wlog = run_mission(sc, planner, seed=0, evaluation_rate=None, initial_budget_s=DEFAULT_INITIAL_S, clearance=clr)
        wall_summary = wlog.summary
        write_json(root / "default_wall_clock_summary.json", wall_summary)
        write_csv(root / "default_wall_clock_events.csv", events_table(wlog.events))
        wall_line = (
            f"On the wall clock (each replan given T_m real seconds) the same mission took "
            f"{time.perf_counter() - w0:.1f} s of wall time for {wall_summary['sim_time_s']:.1f} s simulated "
            f"({wall_summary['planner_wall_s']:.1f} s of it planning): status {wall_summary['status']}, "
            f"{wall_summary['replans']} replans, {wall_summary['collisions']} collisions, min clearance "
            f"{wall_summary['min_clearance_m']:.1f} m. The wall-clock run is not reproducible bit for bit (the "
            f"planner's work per replan depends on the machine's load)."
        )
    per = pd.DataFrame(s["uavs"])[["uav", "status", "arrival_time_s", "path_length_m", "replans", "unavoidable", "min_clearance_m", "min_separation_m"]]
    ev = log.events
    rep = ev[ev["kind"].isin(["replan", "replan_failed"])][["t", "uav", "kind", "t_collide", "t_maneuver", "budget_s", "planner_s", "cost"]]
    return [
        f"### Default mission (seed 0): {s['status']}",
        "",
        f"Every UAV reached its goal: **{s['all_reached_goal']}**; collisions {s['collisions']}, losses of separation "
        f"{s['separation_losses']}, minimum clearance to any obstacle {s['min_clearance_m']:.1f} m, minimum separation "
        f"{s['min_separation_m']:.1f} m, {s['replans']} replans ({s['unavoidable']} unavoidable situations), "
        f"simulated {s['sim_time_s']:.1f} s in {s['wall_s']:.1f} s of wall time ({s['planner_wall_s']:.1f} s planning).",
        "",
        f"![mission]({rel(d / 'mission.png')})",
        "",
        *[f"![replan {k}]({rel(p)})" for k, p in enumerate(replan_pngs)],
        "",
        (f"Interactive 3D view (turn it, slide the time): [{rel(d / 'mission.html')}]({rel(d / 'mission.html')}). "
         if "mission.html" in written else "Interactive 3D view: install `uavplan[viz]` for mission.html. ")
        + f"Animation: [{rel(gif)}]({rel(gif)}); files: [{rel(d / 'summary.json')}]({rel(d / 'summary.json')}), "
        f"[{rel(d / 'events.csv')}]({rel(d / 'events.csv')}), [{rel(d / 'trajectories.csv')}]({rel(d / 'trajectories.csv')}), "
        f"[{rel(d / 'scenario.toml')}]({rel(d / 'scenario.toml')}).",
        "",
        _md_table(per, ".1f"),
        "",
        "Replans (T_c = time to collide, T_m = time to maneuver = budget unless capped or unavoidable, planner_s = the "
        "planner's own wall time):",
        "",
        _md_table(rep, ".2f"),
        "",
        wall_line,
        "",
    ]


def _consistency_section(root: Path, rel, planner: str, clr: float, n_seeds: int, compare_planners: Sequence[str], *,
                         workers: int, progress: bool) -> list[str]:
    """The consistency study over ``n_seeds`` seeds, and the same seeds with other planners."""
    w0 = time.perf_counter()
    cons = consistency_study(range(n_seeds), planner=planner, clearance=clr, workers=workers, progress=progress)
    cons_wall = time.perf_counter() - w0
    studies = {planner: (cons, cons_wall)}
    for other in compare_planners:
        w1 = time.perf_counter()
        c2 = consistency_study(range(n_seeds), planner=other, clearance=clr, workers=workers, progress=progress)
        studies[other] = (c2, time.perf_counter() - w1)
        write_csv(root / f"consistency_{other.replace(':', '_')}.csv", c2)
    ptable = pd.DataFrame([_study_row(name, frame, wall) for name, (frame, wall) in studies.items()])
    write_csv(root / "consistency_planners.csv", ptable)
    write_csv(root / "consistency.csv", cons)
    save_figure(root / "consistency.png", _consistency_figure(cons))
    missions = cons.groupby("seed").first()
    n_ok = int(missions["mission_ok"].sum())
    arr = cons["arrival_time_s"].dropna()
    length = cons.loc[cons["reached_goal"].astype(bool), "path_length_m"]
    bad = missions[~missions["mission_ok"]]
    bad_txt = ", ".join(f"seed {i}: {r['mission_status']} ({r['collisions']} collisions, {r['separation_losses']} separation losses)"
                        for i, r in bad.iterrows()) or "none"
    spread = cons.groupby("uav").agg(
        arrival_mean_s=("arrival_time_s", "mean"), arrival_std_s=("arrival_time_s", "std"),
        length_mean_m=("path_length_m", "mean"), length_std_m=("path_length_m", "std"),
        replans_mean=("replans", "mean"), min_clearance_m=("min_clearance_m", "min"),
    ).reset_index()
    write_csv(root / "consistency_spread.csv", spread)

    return [
        f"### Consistency over {n_seeds} seeds",
        "",
        f"**{n_ok} of {n_seeds}** missions brought every UAV to its goal with no collision and no loss of separation "
        f"(the paper: 48 of 50 gave the same result). Failures: {bad_txt}. Arrival times {arr.min():.1f}-{arr.max():.1f} s "
        f"(mean {arr.mean():.1f}), flown path lengths of the UAVs that arrived {length.min():.0f}-{length.max():.0f} m; "
        f"{cons_wall:.0f} s of wall time for the study. Each seed is a different scenario (obstacles, pop-ups, starts "
        "and goals) and planner seed: this is a stronger test than the paper's repeated runs of one scenario.",
        "",
        f"![consistency]({rel(root / 'consistency.png')})",
        "",
        _md_table(spread, ".1f"),
        "",
        *([
            "The same seeds with other planners (the mission unchanged; `pso` is the default engineered PSO with "
            "its penalty, `pso-paper` the paper's Algorithms 1-2 exactly; study wall times on "
            f"{workers} worker processes):",
            "",
            _md_table(ptable, ".2f"),
            "",
        ] if len(ptable) > 1 else []),
    ]


def _scale_section(root: Path, rel, planner: str, clr: float, scale_sizes: Sequence[int], *, quick: bool) -> list[str]:
    """The scale table: more UAVs in larger worlds at the same density."""
    w0 = time.perf_counter()
    scale = scale_study(scale_sizes, planner=planner, clearance=clr, sim_seconds=20.0 if quick else 120.0)
    scale_wall = time.perf_counter() - w0
    write_csv(root / "scale.csv", scale)
    save_figure(root / "scale.png", _scale_figure(scale))

    return [
        "### Scale",
        "",
        "The same mission with more UAVs in a larger world at the same density of UAVs and obstacles "
        f"(`experiments.scenarios.scaled_scenario`), flown for {scale['sim_s'].max():.0f} simulated seconds each "
        f"({scale_wall:.0f} s of wall time for the table). `wall_per_sim_s` is the wall time per simulated second "
        "after the initial plans (simulation + replans); `sim_ms_per_uav_step` the simulation's own cost per UAV per "
        "0.1 s step (guidance, sensing, plan sharing and conflict checks, which are pairwise within communication "
        "range, and the exact collision check). The pop-ups appear from about 15 s on, so the replans in these "
        "first two minutes are part of the cost; a collision or loss of separation in a row is a real one. As in `paper()`, "
        "no pop-up appears within 100 m of any UAV's nominal position (its straight line at 12 m/s, allowing a lag "
        "of 30 %).",
        "",
        _md_table(scale, ".2f"),
        "",
        f"![scale]({rel(root / 'scale.png')})",
        "",
    ]


def default_mission_rows(store: Path) -> pd.DataFrame:
    """Every stored study mission flown as today's default mission
    (:func:`experiments.mission_studies.flies_default`), with its study's rows' columns."""
    from .mission_explain import SUFFIX
    from .mission_studies import COLUMNS, STUDIES, flies_default, read_study

    store = Path(store)
    frames = []
    for p in sorted(store.glob("*.csv")) if store.is_dir() else []:
        if p.stem.endswith(SUFFIX) or p.stem not in STUDIES:
            continue
        frame, _ = read_study(p)
        keep = [flies_default(STUDIES[p.stem], planner) for planner in frame["planner"]]
        frames.append(frame[keep])
    return pd.concat(frames, ignore_index=True) if frames else pd.DataFrame(columns=list(COLUMNS))


def rate_regressions(rows: pd.DataFrame) -> pd.DataFrame:
    """The paper missions (5 UAVs) of ``rows`` on the evaluation clock that are clean at one
    rate and not at a higher one, flown with the same planner and seed: a row per such pair
    (``seed``, ``planner``, ``clean_at``, ``fails_at``); empty when more computation never hurt."""
    ev = rows[(rows["clock"] == "evaluations") & (rows["n_uavs"] == 5)]
    out = []
    for (planner, seed), g in ev.groupby(["planner", "seed"], sort=True):
        by_rate = g.groupby("rate")["clean"].all().sort_index()
        rates = by_rate.index.tolist()
        for i, low in enumerate(rates):
            out += [{"seed": int(seed), "planner": planner, "clean_at": float(low), "fails_at": float(high)}
                    for high in rates[i + 1:] if by_rate[low] and not by_rate[high]]
    return pd.DataFrame(out, columns=["seed", "planner", "clean_at", "fails_at"])


def _default_lines(store: Path) -> list[str]:
    """The default mission's stored missions against issue 11's criteria: one line per
    study, and whether a seed clean at a lower rate fails at a higher one."""
    rows = default_mission_rows(store)
    if rows.empty:
        return []
    g = rows.groupby(["study", "planner", "n_uavs"], sort=True)
    table = g.agg(missions=("seed", "size"), clean=("clean", "sum"), min_clearance_m=("min_clearance_m", "min"),
                  unavoidable=("unavoidable", "sum"), forced=("unavoidable_forced", "sum"),
                  mean_length_m=("mean_length_m", "mean"), mean_arrival_s=("mean_arrival_s", "mean")).reset_index()
    worse = rate_regressions(rows)
    verdict = ("no seed clean at a lower rate fails at a higher one" if worse.empty else
               f"{len(worse)} seeds clean at a lower rate fail at a higher one: "
               + ", ".join(f"{r.seed} ({r.clean_at:g} -> {r.fails_at:g})" for r in worse.itertuples()))
    return [
        "The default mission in the stored studies (the rows marked `default` below), "
        f"{int(table['clean'].sum())} of {int(table['missions'].sum())} missions clean, minimum flown clearance "
        f"{rows['min_clearance_m'].min():.2f} m; on the evaluation clock {verdict}:",
        "",
        _md_table(table, ".2f"),
        "",
    ]


def studies_section(store: Path) -> list[str]:
    """The issue-11 studies read from their store (``experiments.mission_studies``, run
    outside the report): one line per study and size, with the command, commit and
    wall time of each; nothing when the store is absent."""
    from .mission_explain import SUFFIX
    from .mission_studies import STUDIES, flies_default, read_study, summarise

    store = Path(store)
    paths = sorted(p for p in store.glob("*.csv") if not p.stem.endswith(SUFFIX)) if store.is_dir() else []
    if not paths:
        return []
    rows, notes = [], []
    for p in paths:
        frame, meta = read_study(p)
        rows.append(summarise(frame))
        state = "complete" if meta.get("complete") else f"cut short after {meta.get('done')} of {meta.get('missions')} missions"
        if meta.get("reused"):
            state += f"; {meta['reused']['missions']} missions kept from the store at {meta['reused']['from_commit'][:10]}"
        for u in meta.get("updated", []):
            why = u.get("why", "missions with an unavoidable situation flown again")
            state += f"; {u['missions']} {why} at {u['commit'][:10]}, {u['changed']} changed"
        notes.append(f"- `{meta['study']}`: `{meta['command']}` at {meta['commit'][:10]}, {meta['started']}, "
                     f"{meta['wall_s']:.0f} s of wall time on {meta['workers']} workers ({state})")
    table = pd.concat(rows, ignore_index=True)
    table.insert(2, "default", [name in STUDIES and flies_default(STUDIES[name], planner)
                                for name, planner in zip(table["study"], table["planner"])])
    return [
        "### Studies of the flyable mission (read from the store)",
        "",
        *_default_lines(store),
        "Per study and planner: whether it flies today's default mission (the mission's planner with the "
        "default switches), missions, clean ones (every UAV home, no collision, no loss of separation, inside the bounds), "
        "collisions, losses of separation, the largest distance outside the bounds, the minimum flown clearance, "
        "replans per mission, unavoidable situations (forced, defects), fallbacks flown, checks without a fallback, "
        "mean flown length and arrival of the UAVs that arrived, wall time (missions summed) and wall time per "
        "simulated second (scale rows).",
        "",
        _md_table(table, ".2f"),
        "",
        *notes,
        "",
        *unavoidable_section(store),
    ]


def _explained_how(meta: dict) -> str:
    """How an explanation sidecar's missions were explained: as the study flew them, or
    flown again (as stored, or replacing the stored rows; older sidecars say neither)."""
    if meta.get("with_study"):
        return "explained as the study flew them"
    if "update" not in meta:
        return "flown again"
    if meta["update"]:
        return f"flown again ({meta['changed']} ended otherwise and replaced their stored rows)"
    return "flown again, as stored"


def unavoidable_section(store: Path) -> list[str]:
    """The unavoidable situations of the studies, explained (``STUDY-unavoidable.csv`` of
    :mod:`experiments.mission_explain`): per study, planner and mechanism, the episodes,
    the situations counted in them, how many kept the separation or standoff when flown
    and the smallest distance flown to the threat; nothing when none is stored."""
    import json

    from .mission_explain import SUFFIX

    paths = sorted(Path(store).glob(f"*{SUFFIX}.csv")) if Path(store).is_dir() else []
    rows, notes = [], []
    for p in paths:
        frame = pd.read_csv(p)
        meta = json.loads(p.with_suffix(".json").read_text())
        notes.append(f"- `{meta['study']}`: `{meta['command']}` at {meta['commit'][:10]} (store at "
                     f"{meta['store_commit'][:10]}), {meta['date']}: {meta['missions']} missions {_explained_how(meta)}")
        if frame.empty:
            continue
        g = frame.groupby(["planner", "mechanism"], sort=True)
        rows.append(g.agg(episodes=("uav", "size"), situations=("situations", "sum"),
                          fallback_flown=("flies_fallback", "sum"), kept=("kept", "sum"),
                          min_distance_m=("min_distance_m", "min")).reset_index().assign(study=meta["study"]))
    if not notes:
        return []
    table = pd.concat(rows, ignore_index=True)[["study", "planner", "mechanism", "episodes", "situations",
                                               "fallback_flown", "kept", "min_distance_m"]] if rows else pd.DataFrame()
    return [
        "### Unavoidable situations explained",
        "",
        "Each study mission with an unavoidable situation or a check without a held fallback flown again "
        "(`python -m experiments.mission_explain STUDY`; "
        "it must end exactly as stored, or with `--update-store` its outcome replaces the stored one; a study run with "
        "`--explain` explains its missions as it flies them), its situations merged into episodes (the same UAV and threat on consecutive "
        "checks) and each episode given the mechanism its recorded facts show (`experiments.mission.unavoidable`: "
        "`planned_inside` = the UAV's path was planned from inside the other UAV's grown tube, which that plan "
        "ignores; `newer_plan` = the other UAV's plan is newer than the one this UAV planned around; "
        "`reduced_clearance` = its path kept less than the full clearance; `fallback_margin` = it flies its fallback, "
        "checked with the fallback clearance (without the sensing margin), narrower than the checks'; "
        "`base_geometry` = both plans made at the base, in conflict at the first checks; `not_cleared` = an "
        "obstacle sensed far enough away that no replan since got clear of; `forced`, `flight`, `unshared`, `unexplained`). `fallback_flown`: episodes in which the UAV flew a fallback (its held one, or a "
        "last resort when it held none) rather than only best-effort paths; `kept`: episodes whose flight kept the separation "
        "(UAVs) or the 5 m standoff (obstacles) from the threat until 10 s after; `min_distance_m`: the closest flown "
        "approach to the threat.",
        "",
        _md_table(table, ".2f") if len(table) else "No unavoidable situation in these studies.",
        "",
        *notes,
        "",
    ]
