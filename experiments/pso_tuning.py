"""Measure the effect of each anytime-PSO design choice on the 20 paper problems.

Runs variants of :class:`planners.pso.PSOConfig` (the paper's settings, the default,
and the default with one choice switched off at a time) on the 20 single-UAV
problems of the paper scenario (scenario seeds 0-3, UAVs 0-4) plus a thick-wall
problem, at evaluation budgets (reproducible), and prints success rate, median and
mean ratio to the best cost any run found on each problem, the share of runs more
than 1 % above it, and the median ratio on the wall problem. Medians hide the
wrong-route runs that restarts and the penalty exist for; the mean and the share
above 1 % show them. The README's "The default PSO" table comes from::

    python -m experiments.pso_tuning --budgets 5000,60000,250000 --seeds 2

Budgets are path evaluations; on this machine the default PSO runs about 600k
evaluations per second, so 60000 is about 0.1 s and 250000 about 0.4 s.
"""

from __future__ import annotations

import argparse
import math
import sys
import time

import numpy as np
import pandas as pd

from planners import Budget
from planners.pso import PSOConfig, PSOPlanner

from .script_args import ScriptParser
from .scenarios import paper

VARIANTS: dict[str, dict] = {
    "paper": {"variant": "paper"},
    "default": {},
    "no structured init (uniform)": {"init": "uniform"},
    "infinite cost instead of the penalty": {"constraint": "infinite"},
    "Deb's rules instead of the penalty": {"constraint": "violation"},
    "penalty weight 0.3": {"penalty_weight": 0.3},
    "penalty weight 1.5": {"penalty_weight": 1.5},
    "penalty never adapted after a feasible path": {"penalty_adapt": "no-feasible"},
    "no restarts": {"restart_after": None},
    "restarts pulled back to the best path": {"independent_restarts": False},
    "no velocity clamp": {"velocity_clamp": None},
    "inertia 0.9->0.4 over 60 iterations": {"inertia_start": 0.9, "inertia_end": 0.4, "inertia_iters": 60},
    "inertia 0.8->0.6 over 60 iterations": {"inertia_start": 0.8, "inertia_end": 0.6, "inertia_iters": 60},
    "20 particles": {"n_particles": 20},
    "40 particles": {"n_particles": 40},
    "120 particles": {"n_particles": 120},
    "restart after 10": {"restart_after": 10},
    "restart after 50": {"restart_after": 50},
    "init noise 0.01": {"init_noise": 0.01},
    "init noise 0.08": {"init_noise": 0.08},
}


def wall_problem():
    """A thick wall to go around (the optimum, 837.08, hugs its far end): a case where a
    weak penalty makes the swarm cut through instead."""
    from planners import Box, Problem, World

    world = World(((0, 600), (0, 600), (0, 300)), [Box(250, 0, 0, 350, 420, 300)])
    return Problem(world, (60, 120, 100), (540, 120, 100), n_waypoints=4, clearance=10.05)


def problems():
    out = []
    for s in range(4):
        sc = paper(s)
        out += [(f"paper-s{s}-u{u}", sc.problem(u)) for u in range(len(sc.uavs))]
    out.append(("wall", wall_problem()))
    return out


def main(argv=None) -> int:
    ap = ScriptParser(prog="python -m experiments.pso_tuning", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--budgets", default="5000,60000,250000")
    ap.add_argument("--seeds", type=int, default=2)
    ap.add_argument("--variants", default=";".join(VARIANTS), help="variant names separated by ;")
    ap.add_argument("--csv", default=None, help="write the per-run rows here")
    args = ap.parse_args(argv)
    budgets = [int(b) for b in args.budgets.split(",")]
    names = [v for v in args.variants.split(";") if v]
    rows = []
    probs = problems()
    for name in names:
        kw = dict(VARIANTS[name])
        t0 = time.perf_counter()
        for pid, prob in probs:
            for seed in range(args.seeds):
                for b in budgets:
                    r = PSOPlanner(seed=seed, **kw).solve(prob, Budget(evaluations=b))
                    rows.append({"variant": name, "problem": pid, "seed": seed, "budget": b, "cost": r.cost, "feasible": r.feasible})
        print(f"{name}: {time.perf_counter() - t0:.1f} s", file=sys.stderr, flush=True)
    df = pd.DataFrame(rows)
    best = df[df.feasible].groupby("problem").cost.min()
    df["ratio"] = df.cost / df.problem.map(best)
    g = df.groupby(["variant", "budget"], sort=False)
    table = pd.DataFrame(
        {
            "success": g.feasible.mean(),
            "median_ratio": g.ratio.median(),
            "mean_ratio": g.ratio.mean(),
            "share_over_1pct": g.ratio.apply(lambda r: float((r > 1.01).mean())),
            "wall_ratio": df[df.problem == "wall"].groupby(["variant", "budget"], sort=False).ratio.median(),
        }
    ).reset_index()
    wide = table.pivot(index="variant", columns="budget", values=["success", "median_ratio", "mean_ratio", "share_over_1pct", "wall_ratio"])
    wide = wide.reindex(names)
    with pd.option_context("display.width", 200, "display.max_columns", 30):
        print(wide.to_string(float_format=lambda x: f"{x:.4f}"))
    if args.csv:
        df.to_csv(args.csv, index=False)
    return 0


if __name__ == "__main__":
    sys.exit(main())
