"""``uavplan plan``: plan one UAV's path in a scenario and write the path, result and figures."""

from __future__ import annotations

import argparse
import math

import numpy as np
import pandas as pd

from planners import Budget, make

from ..io import ensure_out_dir, save_figure, write_csv, write_json
from ..scenarios import load
from .common import nonneg_float, nonneg_int

__all__ = ["add_parser", "run"]


def add_parser(sub) -> argparse.ArgumentParser:
    p = sub.add_parser(
        "plan",
        help="plan one UAV's path",
        description="Plan one UAV's path in a scenario with a planner and budget; write path.csv, "
        "result.json (with the anytime trace), world.png (3D world coloured by height with the path) "
        "and anytime.png (best cost against time).",
    )
    p.add_argument("--scenario", default="paper", help="'paper' or a scenario TOML file (default: paper)")
    p.add_argument("--seed", type=nonneg_int, default=0, help="scenario and planner seed (default: 0)")
    p.add_argument("--uav", type=nonneg_int, default=0, help="0-based UAV index (default: 0)")
    p.add_argument("--planner", default="pso", help="planner name (see `uavplan plan --list`; default: pso)")
    p.add_argument("--budget", type=nonneg_float, default=1.0, help="wall-clock budget in seconds (default: 1)")
    p.add_argument("--evaluations", type=nonneg_int, default=None, help="evaluation budget (ends the run first if reached first)")
    p.add_argument("--n-waypoints", type=nonneg_int, default=None, help="free waypoints (default: the scenario's, 5)")
    p.add_argument("--clearance", type=nonneg_float, default=None, help="obstacle inflation in metres (default: the scenario's)")
    p.add_argument("--list", action="store_true", help="list the available planners and exit")
    p.add_argument("--out", default="out/plan", help="output directory (default: out/plan)")
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    from planners import available

    if args.list:
        print("\n".join(available()))
        return 0
    sc = load(args.scenario, seed=args.seed)
    overrides = {}
    if args.n_waypoints is not None:
        overrides["n_waypoints"] = args.n_waypoints
    if args.clearance is not None:
        overrides["clearance"] = args.clearance
    problem = sc.problem(args.uav, **overrides)
    planner = make(args.planner, seed=args.seed)
    budget = Budget(seconds=args.budget, evaluations=args.evaluations)
    out = ensure_out_dir(args.out)
    result = planner.solve(problem, budget)

    print(f"planner      {args.planner}")
    print(f"scenario     {sc.source}, UAV {args.uav}: {problem.start.tolist()} -> {problem.goal.tolist()}")
    print(f"budget       {budget.describe()}")
    print(f"status       {result.status.value}")
    print(f"feasible     {result.feasible}")
    print(f"cost         {result.cost:.3f}" if math.isfinite(result.cost) else "cost         inf")
    print(f"evaluations  {result.evaluations}")
    print(f"wall         {result.wall_s:.3f} s")

    frame = pd.DataFrame(result.path, columns=["x", "y", "z"])
    frame.insert(0, "index", np.arange(len(frame)))
    write_csv(out / "path.csv", frame)
    info = result.to_dict()
    info.update(
        {
            "scenario": sc.source,
            "seed": args.seed,
            "uav": args.uav,
            "start": problem.start.tolist(),
            "goal": problem.goal.tolist(),
            "n_waypoints": problem.n_waypoints,
            "clearance": problem.clearance,
            "turn_radius": problem.turn_radius,
            "start_heading": problem.start_heading,
            "budget": {"seconds": budget.seconds, "evaluations": budget.evaluations},
        }
    )
    write_json(out / "result.json", info)

    from ..plots import anytime_figure, world_figure

    title = f"{args.planner}: cost {result.cost:.1f} ({result.status.value}, {budget.describe()})"
    save_figure(out / "world.png", world_figure(problem.world, [(args.planner, result.path)], start=problem.start, goal=problem.goal, title=title))
    save_figure(out / "anytime.png", anytime_figure([(args.planner, result.trace)], title=f"anytime curve, {sc.source}, UAV {args.uav}"))
    print(f"wrote        {out}/path.csv, result.json, world.png, anytime.png")
    return 0
