"""``uavplan plan``: plan one UAV's path in a scenario and write the path, result and figures."""

from __future__ import annotations

import argparse
import math

import numpy as np
import pandas as pd

from planners import Budget, make

from ..flown_spec import auto_turn_radius
from ..io import ensure_out_dir, save_figure, write_csv, write_json
from ..scenarios import load, to_toml
from .common import (
    budget_seconds, evaluation_count, finite_float, fmt_point, nonneg_float, nonneg_int, scenario_help, turn_radius_arg,
    waypoint_count_or_auto,
)

__all__ = ["add_parser", "run"]

#: ``--n-waypoints`` not given: the scenario's count (None would mean "the planner chooses").
_SCENARIO_COUNT = object()


def add_parser(sub) -> argparse.ArgumentParser:
    p = sub.add_parser(
        "plan",
        help="plan one UAV's path",
        description="Plan one UAV's path in a scenario with a planner and budget; write path.csv, "
        "result.json (with the anytime trace), world.png (3D world coloured by height with the path) "
        "and anytime.png (best cost against time).",
    )
    p.add_argument("--scenario", default="paper", help=scenario_help())
    p.add_argument("--seed", type=nonneg_int, default=0, help="planner seed, and the scenario's unless --scenario-seed is given (default: 0)")
    p.add_argument("--scenario-seed", type=nonneg_int, default=None, metavar="S",
                   help="seed of the generated world, apart from the planner's (default: --seed)")
    p.add_argument("--uav", type=nonneg_int, default=0, help="0-based UAV index (default: 0)")
    p.add_argument("--planner", default="pso", help="planner name (see `uavplan plan --list`; default: pso)")
    p.add_argument("--budget", type=budget_seconds, default=1.0, help="wall-clock budget in seconds, > 0 (default: 1)")
    p.add_argument("--evaluations", type=evaluation_count, default=None, help="evaluation budget, >= 1 (ends the run first if reached first)")
    p.add_argument("--n-waypoints", type=waypoint_count_or_auto, default=_SCENARIO_COUNT,
                   help="free waypoints, 0 (the straight line) to planners.MAX_WAYPOINTS, or 'auto' (the planner "
                   "chooses, from the route around the obstacles) (default: the scenario's, 5)")
    p.add_argument("--clearance", type=nonneg_float, default=None, help="obstacle inflation in metres (default: the scenario's)")
    p.add_argument("--turn-radius", type=turn_radius_arg, default=None, metavar="R|auto",
                   help="plan the path as flown: corners rounded with radius R metres ('auto': 1.2 x the minimum turn "
                   "radius at the scenario's speed; refused below the minimum); default: the polyline")
    p.add_argument("--start-heading", type=finite_float, default=None, metavar="DEG",
                   help="with --turn-radius: the UAV's heading at the start in degrees from +x toward +y; the path "
                   "begins with a turn from it (default: none)")
    p.add_argument("--list", action="store_true", help="list the available planners and exit")
    p.add_argument("--out", default="out/plan", help="output directory (default: out/plan)")
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    """Run ``uavplan plan``: validate, check --out, solve, write the files, then print the summary."""
    from planners import available

    if args.list:
        print("\n".join(available()))
        return 0
    scenario_seed = args.seed if args.scenario_seed is None else args.scenario_seed
    sc = load(args.scenario, seed=scenario_seed)
    overrides = {}
    if args.n_waypoints is not _SCENARIO_COUNT:
        overrides["n_waypoints"] = args.n_waypoints  # None: the planner chooses
    if args.clearance is not None:
        overrides["clearance"] = args.clearance
    if args.start_heading is not None and args.turn_radius is None:
        raise ValueError("--start-heading needs --turn-radius (a heading matters only for the path as flown)")
    if args.turn_radius is not None:
        overrides["turn_radius"] = (
            auto_turn_radius(sc.speed) if args.turn_radius == "auto" else args.turn_radius
        )
        if args.start_heading is not None:
            overrides["start_heading"] = math.radians(args.start_heading)
    problem = sc.problem(args.uav, at_time=0.0, **overrides)
    known = sc.knowledge(0.0)  # what the problem plans against: static, appeared pop-ups, moving boxes in time
    planner = make(args.planner, seed=args.seed)
    budget = Budget(seconds=args.budget, evaluations=args.evaluations)
    out = ensure_out_dir(args.out)  # writable, before the planner runs
    result = planner.solve(problem, budget)
    info = {"scenario": sc.source, "scenario_seed": scenario_seed, "seed": args.seed, "uav": args.uav}
    written = _write(out, args.planner, sc, problem, known, budget, result, info)

    print(f"planner      {args.planner}")
    print(f"scenario     {sc.source}, UAV {args.uav}: {fmt_point(problem.start)} -> {fmt_point(problem.goal)}")
    print(f"obstacles    {known.describe()}")
    print(f"budget       {budget.describe()}")
    print(f"status       {result.status.value}")
    print(f"feasible     {result.feasible}")
    print(f"cost         {result.cost:.3f}" if math.isfinite(result.cost) else "cost         inf")
    print(f"evaluations  {result.evaluations}")
    if problem.n_waypoints is None:
        print(f"waypoints    {result.path.shape[0] - 2} free (the count left to the planner)")
    print(f"wall         {result.wall_s:.3f} s")
    print(f"wrote        {out}/{', '.join(written)}")
    return 0


def _write(out, name: str, sc, problem, known, budget: Budget, result, info: dict) -> list[str]:
    """Write path.csv, result.json (``info``, the problem's settings and the scenario beside the result),
    world.png, anytime.png and, with the ``viz`` extra, world.html."""
    from ..plots import anytime_figure, world_figure
    from ..views import world_html

    frame = pd.DataFrame(result.path, columns=["x", "y", "z"])
    frame.insert(0, "index", np.arange(len(frame)))
    write_csv(out / "path.csv", frame)
    record = result.to_dict()
    record.update(info)
    record.update(
        {
            "start": problem.start.tolist(),
            "goal": problem.goal.tolist(),
            "n_waypoints": problem.n_waypoints if problem.n_waypoints is not None else result.path.shape[0] - 2,
            "n_waypoints_chosen_by_planner": problem.n_waypoints is None,
            "clearance": problem.clearance,
            "obstacles": known.to_dict(),
            "scenario_toml": to_toml(sc),  # what `uavplan export` reads back (speed, world, origin)
            "turn_radius": problem.turn_radius,
            "start_heading": problem.start_heading,
            "budget": {"seconds": budget.seconds, "evaluations": budget.evaluations},
        }
    )
    write_json(out / "result.json", record)
    title = f"{name}: cost {result.cost:.1f} ({result.status.value}, {budget.describe()})"
    flown = problem.flown(result.path)  # None for the polyline model
    drawn = [(name, result.path)] if flown is None else [(f"{name} as flown (R {problem.turn_radius:.1f} m)", flown.densify(0.5)), (f"{name} waypoints", result.path)]
    save_figure(out / "world.png", world_figure(sc.world, drawn, start=problem.start, goal=problem.goal, title=title))
    where = f"{info['scenario']}, UAV {info['uav']}"
    save_figure(out / "anytime.png", anytime_figure([(name, result.trace)], title=f"anytime curve, {where}"))
    page = world_html(sc.world, dict(drawn), out / "world.html", title=title, start=problem.start, goal=problem.goal)
    return ["path.csv", "result.json", "world.png", "anytime.png"] + (["world.html", "plotly.min.js"] if page else [])
