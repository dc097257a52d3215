"""``uavplan mission``: fly the multi-UAV mission and write its logs and figures.

Writes into ``--out DIR`` (contract): ``scenario.toml`` (the scenario flown, replayable
with ``--scenario DIR/scenario.toml``), ``trajectories.csv``, ``events.csv``,
``summary.json``, and the figures ``mission.png`` (3D and top views),
``replan_K.png`` (the first replans, as the paper's Figs. 5-6) and ``mission.gif``.
"""

from __future__ import annotations

import argparse
import math
import time

from ..io import ensure_out_dir
from ..mission.config import LOITER_ROOM_WEIGHT, MISSION_PLANNER
from ..scenarios import MAX_DEPARTURE_DELAY_S, MISSION_DEFAULTS, MISSION_SWITCHES
from .common import budget_seconds, nonneg_float, nonneg_int, pos_float, pos_int, scenario_help

__all__ = ["add_parser", "run"]


def add_parser(sub) -> argparse.ArgumentParser:
    """Register ``uavplan mission``."""
    p = sub.add_parser(
        "mission",
        help="fly the multi-UAV mission (pop-ups, replanning, deconfliction)",
        description="Simulate the paper's multi-UAV mission: every UAV flies its path with the pursuit+LOS guidance, "
        "senses pop-ups and moving obstacles within the sensor range, shares plans within the communication range, "
        "computes the time to collide T_c and to maneuver T_m, and replans with the anytime planner for T_m. Writes "
        "scenario.toml, trajectories.csv, events.csv, summary.json, mission.png, replan_K.png and mission.gif.",
    )
    p.add_argument("--scenario", default="paper", help=scenario_help())
    p.add_argument("--seed", type=nonneg_int, default=0, help="scenario and planner seed (default: 0)")
    p.add_argument("--planner", default=MISSION_PLANNER,
                   help=f"planner name (default: {MISSION_PLANNER}, chosen from the mission's planner table)")
    p.add_argument(
        "--evaluation-rate", type=pos_float, default=None, metavar="R",
        help="reproducible clock: a replan gets R * T_m evaluations and an initial plan R * initial-budget "
        "(default: wall clock, a replan gets T_m seconds of real time)",
    )
    p.add_argument("--clock", choices=("wall", "cpu", "evaluations"), default=None,
                   help="what a budget of T seconds buys: wall (T s of real time), cpu (T CPU seconds of the planner, "
                   "independent of the machine's load) or evaluations (needs --evaluation-rate; the default with it, "
                   "wall without)")
    p.add_argument("--polyline", action="store_true",
                   help="the polyline mission (plans with sharp corners, the pursuit+LOS law, a whole turn radius of "
                   "clearance, 14.7 m) instead of the default flyable one (turn radius 1.2 x the minimum, a first turn "
                   "from the heading, the tracker, a clearance from the tracking bound, 8.3 m, a loiter fallback)")
    p.add_argument("--give-way", action="store_true",
                   help="flyable missions: when other UAVs' plans (not the obstacles) take the room for a fallback "
                   "within the sensed horizon ahead, fly the held fallback and let them pass (MissionConfig.give_way; "
                   "off by default)")
    p.add_argument("--base-flown-tubes", action="store_true",
                   help="flyable missions: at the base, plan around the other UAVs' plans as flown (first turn "
                   "included) instead of their waypoint polylines (MissionConfig.base_flown_tubes; off by default)")
    p.add_argument("--no-improve-flight", action="store_true",
                   help="flyable missions: keep an adopted path whose flight passes closer than the standoff to a known "
                   "obstacle (by default the UAV keeps replanning and takes a path that flies farther: "
                   "MissionConfig.improve_flight)")
    p.add_argument("--no-share-sensing", action="store_true",
                   help="flyable missions: each UAV knows only the pop-ups and moving obstacles it senses itself, as "
                   "in the paper (by default a UAV tells those within communication range: MissionConfig.share_sensing)")
    p.add_argument("--recheck-flight", action="store_true",
                   help="flyable missions: on learning of an obstacle, check the guidance's flight of the adopted path "
                   "again against what the UAV knows, and replan a flight that passes closer than the standoff "
                   "(MissionConfig.recheck_flight; off by default)")
    p.add_argument("--no-loiter-room", action="store_true",
                   help="flyable missions: plan for Eq. 1 alone, without the preference for room to break off into "
                   "the fallback loiter on either side of the path (by default each metre without that room costs "
                   f"{LOITER_ROOM_WEIGHT:g} more: MissionConfig.loiter_room)")
    p.add_argument("--max-departure-delay", type=nonneg_float, default=None, metavar="S",
                   help="flyable missions: the longest wait at the base of a UAV without a feasible plan there; it "
                   "departs at the first multiple of 2.5 s with one (0: launched at once along its infeasible plan; "
                   f"default: the scenario.toml's [mission] max_departure_delay_s, else {MAX_DEPARTURE_DELAY_S:g})")
    p.add_argument("--initial-budget", type=budget_seconds, default=10.0,
                   help="budget of each initial plan at the base in seconds (paper: 60; default: 10)")
    p.add_argument("--dt", type=pos_float, default=0.1, help="simulation step in seconds (default: 0.1)")
    p.add_argument("--time-limit", type=pos_float, default=None, help="simulated time limit in seconds (default: 3x the longest straight flight + 60)")
    p.add_argument("--uavs", type=pos_int, default=None, help="with --scenario paper: number of UAVs (default: 5)")
    p.add_argument("--size", type=pos_float, default=None, help="with --scenario paper: world side in metres (default: 1000)")
    p.add_argument("--static", type=nonneg_int, default=None, help="with --scenario paper: static obstacles (default: 15)")
    p.add_argument("--popups", type=nonneg_int, default=None, help="with --scenario paper: pop-up obstacles (default: 5)")
    p.add_argument("--scaled", type=pos_int, default=None, metavar="N",
                   help="the paper's mission scaled to N UAVs in a larger world at the same density of UAVs and "
                   "obstacles (experiments.scenarios.scaled_scenario; the scale study uses 10, 20, 50)")
    p.add_argument("--frames", type=nonneg_int, default=60, help="frames of mission.gif (0: no animation; default: 60)")
    p.add_argument("--out", default="out/mission", help="output directory (default: out/mission)")
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    """Run ``uavplan mission``; returns the exit status (0 when every UAV reached its goal, 1 otherwise)."""
    t0 = time.perf_counter()
    from ..mission import Clock, MissionConfig, RegistryPlanner, run_mission
    from ..mission.files import write_mission_files

    sc = _scenario(args)
    planner = RegistryPlanner(args.planner)
    # a scenario.toml written by a mission records its mode: replayed, it flies the same (--polyline overrides)
    mode = sc.mission
    flyable = not args.polyline and (mode is None or mode.flyable)
    switches = {}
    for key in MISSION_SWITCHES:
        default = MISSION_DEFAULTS[key]
        flag = ("no_" if default else "") + key  # --give-way turns one on, --no-share-sensing one off
        if getattr(args, flag) and not flyable:
            raise ValueError(f"--{flag.replace('_', '-')}: only for the flyable mission "
                             "(not with --polyline or a polyline scenario.toml)")
        recorded = getattr(mode, key) if mode is not None else default  # a scenario.toml's [mission]
        on = (recorded and not getattr(args, flag)) if default else (recorded or getattr(args, flag))
        switches[key] = flyable and on
    if args.max_departure_delay is not None and not flyable:
        raise ValueError("--max-departure-delay: only for the flyable mission (not with --polyline or a polyline scenario.toml)")
    delay = args.max_departure_delay
    if delay is None:
        delay = mode.max_departure_delay_s if mode is not None else MAX_DEPARTURE_DELAY_S
    config = MissionConfig(evaluation_rate=args.evaluation_rate, initial_budget_s=args.initial_budget, dt=args.dt,
                           time_limit=args.time_limit, clock=None if args.clock is None else Clock(args.clock),
                           flyable=flyable, turn_radius=mode.turn_radius if flyable and mode is not None else None,
                           max_departure_delay_s=delay, **switches)
    out = ensure_out_dir(args.out)  # writable, before the mission flies
    log = run_mission(sc, planner, seed=args.seed, config=config)
    files = write_mission_files(out, log, frames=args.frames)
    _print_summary(log, sc, args, files, out, wall_command=time.perf_counter() - t0)
    return 0 if log.summary["all_reached_goal"] else 1


def _scenario(args: argparse.Namespace):
    """The scenario the arguments ask for, validated (every UAV's problem can be built) before any work."""
    from planners import available

    from ..scenarios import load, paper

    if args.planner not in available():
        raise ValueError(f"unknown planner {args.planner!r} (available: {', '.join(available())})")
    gen = {k: getattr(args, a) for k, a in (("n_uavs", "uavs"), ("size", "size"), ("n_static", "static"), ("n_popups", "popups")) if getattr(args, a) is not None}
    if args.scaled is not None:
        if gen or args.scenario != "paper":
            raise ValueError("--scaled N replaces --scenario/--uavs/--size/--static/--popups: give it alone")
        from ..scenarios import scaled_scenario

        sc = scaled_scenario(args.scaled, args.seed)
    elif gen:
        if args.scenario != "paper":
            raise ValueError("--uavs/--size/--static/--popups apply to the generated scenario only (--scenario paper)")
        if gen.get("size", 1000.0) < 200.0:
            raise ValueError(f"--size: the world must be at least 200 m wide, got {gen['size']:g}")
        sc = paper(args.seed, **gen)
    else:
        sc = load(args.scenario, seed=args.seed)
    for i in range(len(sc.uavs)):
        sc.problem(i)  # a waypoint count beyond planners.MAX_WAYPOINTS, a start in an obstacle: ValueError
    return sc


def _mechanisms(log) -> str:
    """``": newer_plan 3, not_cleared 2"``: the unavoidable situations of a flyable mission by mechanism."""
    from collections import Counter

    counts = Counter(r.mechanism.value for r in log.unavoidable)
    return (": " + ", ".join(f"{m} {n}" for m, n in sorted(counts.items()))) if counts else ""


def _print_summary(log, sc, args: argparse.Namespace, files: list[str], out, *, wall_command: float) -> None:
    from ..mission import uav_name

    s = log.summary
    print(f"scenario      {sc.source or sc.name}: {len(sc.uavs)} UAVs, {len(sc.world.obstacles)} static, "
          f"{len(sc.world.popups)} pop-ups, {len(sc.world.moving)} moving")
    print(f"planner       {args.planner}, clock {s['clock']}, initial budget {args.initial_budget:g} s")
    print(f"status        {s['status']} at simulated t = {s['sim_time_s']:.1f} s")
    print(f"wall          {s['wall_s']:.2f} s planning and flying (planner {s['planner_wall_s']:.2f} s), "
          f"{wall_command:.2f} s for the whole command with files and figures")
    print(f"replans       {s['replans']} ({s['unavoidable']} unavoidable situations{_mechanisms(log)})")
    print(f"collisions    {s['collisions']}, separation losses {s['separation_losses']}")
    mc = s["min_clearance_m"]
    print(f"min clearance {mc:.2f} m" if math.isfinite(mc) else "min clearance -")
    for u in s["uavs"]:
        arr = f"{u['arrival_time_s']:.1f} s" if u["arrival_time_s"] is not None else "-"
        print(f"  {uav_name(u['uav'])}: {u['status']:9s} arrival {arr:>8s}, length {u['path_length_m']:7.1f} m, replans {u['replans']}")
    print(f"wrote         {out}/" + ", ".join(files))
