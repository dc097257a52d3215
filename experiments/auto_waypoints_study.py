"""Eq. 1 cost with 5 free waypoints against the planner-chosen count (``n_waypoints=None``).

``python -m experiments.auto_waypoints_study [PLANNERS]`` (default ``pso+nlp,pso,de``)
prints one Markdown row per problem, planner and evaluation budget (20 000 and
100 000): the median cost over seeds 0-2 with ``n_waypoints=5`` and with the
planner's choice, the chosen count and the relative difference. Problems: every UAV of
the ``city`` and ``wall`` scenarios, paper seed 0 UAV 0 and seed 2 UAV 3. Evaluation
budgets only, so the numbers do not depend on the machine's load.
"""

from __future__ import annotations

import statistics
import sys

from planners import Budget, make

from .scenarios import load

BUDGETS = (20_000, 100_000)
SEEDS = (0, 1, 2)


def problems() -> list[tuple[str, object, int]]:
    """``(problem id, scenario, uav)`` of the study."""
    out = []
    for name in ("city", "wall"):
        sc = load(name)
        out += [(f"{name}-u{u}", sc, u) for u in range(len(sc.uavs))]
    for s, u in ((0, 0), (2, 3)):
        out.append((f"paper-s{s}-u{u}", load("paper", seed=s), u))
    return out


def main(argv: list[str]) -> int:
    """Print the table for the planners named in ``argv[0]`` (comma-separated)."""
    planners = (argv[0] if argv else "pso+nlp,pso,de").split(",")
    print("| problem | planner | evaluations | cost, 5 waypoints | cost, auto | auto count | auto / 5 - 1 |")
    print("| --- | --- | ---: | ---: | ---: | ---: | ---: |")
    for pid, sc, u in problems():
        for name in planners:
            for evals in BUDGETS:
                cost, count = {}, 0
                for mode in (5, None):
                    p = sc.problem(u, n_waypoints=mode)
                    runs = [make(name, seed=k).solve(p, Budget(evaluations=evals)) for k in SEEDS]
                    cost[mode] = statistics.median(r.cost for r in runs)
                    count = runs[0].path.shape[0] - 2
                print(f"| {pid} | {name} | {evals} | {cost[5]:.2f} | {cost[None]:.2f} | {count} | "
                      f"{100 * (cost[None] / cost[5] - 1):+.2f} % |", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
