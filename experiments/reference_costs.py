"""Best known costs of the problem families from a stored long reference run.

``python -m experiments.reference_costs --families walls,city --out experiments/scenarios/reference``
runs every listed planner on every problem of the families (default instances) with a
generous budget and several seeds, and writes one JSON file per family,
``{family}.json``: per problem, keyed ``"{problem_id}@{scenario_digest}"``
(:attr:`experiments.harness.ProblemSpec.digest`), the best cost found, the planner and
seed that found it, its path, the straight line's Eq. 1 cost, and the route classes of
the feasible final paths (:func:`planners.hybrid.route_signatures`, as the hybrid
planner's route archive tells routes apart). After the planners, ``nlp`` polishes the
best path of every route class found and the best path's mirror image in the vertical
plane through start and goal (the other side of a symmetric world).

:func:`best_known` reads the stored cost of one problem (None when the problem or its
scenario text is not in the store: a changed generator never gives a stale value);
:func:`hardness_frame` gives the per-problem hardness figures as a DataFrame for the
tables: best known over the straight line's cost, and the number of distinct routes.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from functools import lru_cache
from importlib import resources
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from .script_args import ScriptParser

__all__ = [
    "REFERENCE_DIR", "NEAR", "best_known", "best_costs", "reference_entry", "stored_hardness", "hardness_frame", "route_classes",
    "reference_record", "run_reference", "main",
]

#: Where the stored reference runs live (package data of :mod:`experiments.scenarios`).
REFERENCE_DIR = Path(str(resources.files("experiments.scenarios") / "reference"))

#: Route classes within this fraction of the best are counted as near-equal routes.
NEAR = 0.02


def _key(problem_id: str, digest: str) -> str:
    return f"{problem_id}@{digest}"


@lru_cache(maxsize=None)
def _store(directory: str) -> dict[str, dict[str, Any]]:
    out: dict[str, dict[str, Any]] = {}
    for f in sorted(Path(directory).glob("*.json")):
        out.update(json.loads(f.read_text(encoding="utf-8"))["problems"])
    return out


def reference_entry(problem_id: str, digest: str, directory: str | Path = REFERENCE_DIR) -> dict[str, Any] | None:
    """The stored record of one problem (best cost, path, routes, ...), or None."""
    return _store(str(directory)).get(_key(problem_id, digest))


def best_known(problem_id: str, digest: str, directory: str | Path = REFERENCE_DIR) -> float | None:
    """The best cost the reference run found for problem ``problem_id`` of the scenario text
    with digest ``digest`` (:attr:`experiments.harness.ProblemSpec.digest`).

    Returns
    -------
    float or None
        None if the problem (with that scenario text) is not stored, or no reference run
        found a feasible path.
    """
    e = reference_entry(problem_id, digest, directory)
    if e is None or e["best_known"] is None:
        return None
    return float(e["best_known"])


def best_costs(runs, directory: str | Path = REFERENCE_DIR):
    """The best known cost per problem of a sweep: the stored reference's, unless the sweep did better.

    Parameters
    ----------
    runs : pandas.DataFrame
        Rows of a sweep with at least ``problem``, ``scenario_digest``, ``feasible``, ``cost``.

    Returns
    -------
    pandas.DataFrame
        One row per (problem, scenario_digest): ``reference_best`` (NaN if not stored),
        ``sweep_best`` (NaN if no feasible run), ``best_known`` (the smaller) and
        ``sweep_beats_reference`` (True where a run of the sweep is cheaper than the
        stored value, which the table should say).
    """
    import pandas as pd

    ok = runs[runs["feasible"].astype(bool)]
    sweep = ok.groupby(["problem", "scenario_digest"])["cost"].min()
    keys = runs[["problem", "scenario_digest"]].drop_duplicates()
    df = keys.assign(
        reference_best=[best_known(p, d, directory) for p, d in zip(keys["problem"], keys["scenario_digest"])],
        sweep_best=[sweep.get((p, d), math.nan) for p, d in zip(keys["problem"], keys["scenario_digest"])],
    ).astype({"reference_best": float, "sweep_best": float})
    df["best_known"] = df[["reference_best", "sweep_best"]].min(axis=1)
    df["sweep_beats_reference"] = df["sweep_best"] < df["reference_best"]
    return pd.DataFrame(df).reset_index(drop=True)


def route_classes(problem, paths: Sequence[np.ndarray], costs: Sequence[float]) -> dict[bytes, float]:
    """The cheapest cost per route class of the feasible ``paths`` (any number of points each).

    Routes are told apart by :func:`planners.hybrid.route_signatures` on the problem's
    inflated boxes, with the hybrid archive's ``near`` (5 % of the start-goal distance).
    """
    from planners.hybrid import route_signatures

    near = 0.05 * (float(np.linalg.norm(problem.goal - problem.start)) or 1.0)
    out: dict[bytes, float] = {}
    for p, c in zip(paths, costs):
        if not math.isfinite(c):
            continue
        sig = route_signatures(np.asarray(p, float)[None], problem.inflated_boxes, problem.start, problem.goal, near)[0]
        k = sig.tobytes()
        out[k] = min(c, out.get(k, math.inf))
    return out


def stored_hardness(runs, directory: str | Path = REFERENCE_DIR):
    """The stored hardness figures of the problems of a sweep (no problem is built).

    Parameters
    ----------
    runs : pandas.DataFrame
        Rows with at least ``problem`` and ``scenario_digest``.

    Returns
    -------
    pandas.DataFrame
        One row per stored problem: ``problem``, ``best_known``, ``straight_line``,
        ``hardness`` (best known / straight line), ``routes``, ``near_routes``; problems
        without a stored reference are left out.
    """
    import pandas as pd

    rows = []
    for problem, digest in runs[["problem", "scenario_digest"]].drop_duplicates().itertuples(index=False):
        e = reference_entry(str(problem), str(digest), directory)
        if e is None or e["best_known"] is None or not e.get("straight_line"):
            continue
        rows.append({"problem": problem, "best_known": float(e["best_known"]), "straight_line": float(e["straight_line"]),
                     "hardness": float(e["best_known"]) / float(e["straight_line"]), "routes": int(e["routes"]),
                     "near_routes": int(e["near_routes"])})
    return pd.DataFrame(rows, columns=["problem", "best_known", "straight_line", "hardness", "routes", "near_routes"])


def hardness_frame(problems: Sequence, directory: str | Path = REFERENCE_DIR):
    """Per-problem hardness figures for the tables.

    Parameters
    ----------
    problems : sequence of experiments.harness.ProblemSpec

    Returns
    -------
    pandas.DataFrame
        One row per problem: ``problem``, ``scenario_digest``, ``family`` (``walls``,
        ...; the scenario name for other problems), ``best_known`` (NaN if
        not stored), ``straight_line`` (Eq. 1 cost of the straight start-goal line,
        obstacles ignored), ``hardness`` (best known / straight line), ``routes``
        (distinct route classes among the reference run's feasible paths; 0 if not
        stored) and ``near_routes`` (route classes within :data:`NEAR` of the best).
    """
    import pandas as pd

    from planners.cost import path_cost

    from .scenarios.families import parse_instance_name

    rows = []
    for spec in problems:
        e = reference_entry(spec.problem_id, spec.digest, directory)
        prob = spec.build()
        straight = path_cost(prob.straight_line(0), prob.cost)
        best = math.nan if e is None or e["best_known"] is None else float(e["best_known"])
        inst = parse_instance_name(spec.scenario)
        rows.append({
            "problem": spec.problem_id, "scenario_digest": spec.digest,
            "family": spec.scenario if inst is None else inst[0], "best_known": best,
            "straight_line": straight, "hardness": best / straight,
            "routes": 0 if e is None else int(e["routes"]), "near_routes": 0 if e is None else int(e["near_routes"]),
        })
    return pd.DataFrame(rows, columns=["problem", "scenario_digest", "family", "best_known", "straight_line", "hardness", "routes", "near_routes"])


def _solve(planner: str, seed: int, problem, evaluations: int, seconds: float) -> dict[str, Any]:
    from planners import Budget, make

    t = time.perf_counter()
    r = make(planner, seed=seed).solve(problem, Budget(seconds=seconds, evaluations=evaluations))
    cost = float(r.cost) if r.feasible else math.inf
    return {"planner": planner, "seed": seed, "cost": cost, "evaluations": int(r.evaluations),
            "wall_s": round(time.perf_counter() - t, 3), "path": np.asarray(r.path, float).tolist()}


def _mirror(problem, path: np.ndarray) -> np.ndarray:
    """``path`` reflected in the vertical plane through start and goal."""
    s, g = problem.start[:2], problem.goal[:2]
    n = np.array([-(g - s)[1], (g - s)[0]]) / (float(np.linalg.norm(g - s)) or 1.0)
    out = np.array(path, dtype=float)
    out[:, :2] -= 2.0 * ((out[:, :2] - s) @ n)[:, None] * n
    return out


def _polish(problem, runs: Sequence[dict[str, Any]], evaluations: int, seconds: float) -> list[dict[str, Any]]:
    """``nlp`` runs from the best path of each route class the runs found, and from the best
    path's mirror image (the other side of a symmetric world); planner ``"nlp (polish)"``."""
    from planners import Budget, make

    feasible = sorted((r for r in runs if math.isfinite(r["cost"])), key=lambda r: r["cost"])
    starts: dict[bytes, np.ndarray] = {}
    for r in feasible:
        k = next(iter(route_classes(problem, [r["path"]], [r["cost"]])))
        starts.setdefault(k, np.asarray(r["path"], float))
    inits = list(starts.values()) + ([_mirror(problem, feasible[0]["path"])] if feasible else [])
    out = []
    for i, init in enumerate(inits):
        res = make("nlp").solve(problem, Budget(seconds=seconds, evaluations=evaluations), initial=init)
        out.append({"planner": "nlp (polish)", "seed": i, "cost": float(res.cost) if res.feasible else math.inf,
                    "evaluations": int(res.evaluations), "wall_s": round(float(res.wall_s), 3),
                    "path": np.asarray(res.path, float).tolist()})
    return out


def reference_record(spec, planners: Sequence[str], seeds: Sequence[int], evaluations: int, seconds: float) -> dict[str, Any]:
    """Run every planner and seed on one problem, then :func:`_polish` (``nlp`` from the best
    path of each route class found and from the best path's mirror image); the stored
    record of the problem."""
    from planners.cost import path_cost

    prob = spec.build()
    runs = [_solve(p, s, prob, evaluations, seconds) for p in planners for s in seeds]
    runs += _polish(prob, runs, evaluations, seconds)
    classes = route_classes(prob, [r["path"] for r in runs], [r["cost"] for r in runs])
    feasible = [r for r in runs if math.isfinite(r["cost"])]
    best = min(feasible, key=lambda r: r["cost"]) if feasible else None
    bc = None if best is None else best["cost"]
    return {
        "problem": spec.problem_id, "scenario_digest": spec.digest,
        "best_known": bc, "planner": None if best is None else best["planner"],
        "seed": None if best is None else best["seed"], "path": None if best is None else best["path"],
        "straight_line": path_cost(prob.straight_line(0), prob.cost),
        "routes": len(classes), "near_routes": sum(c <= bc * (1 + NEAR) for c in classes.values()) if bc else 0,
        "route_costs": sorted(classes.values()),
        "runs": [{k: v for k, v in r.items() if k != "path"} | {"cost": r["cost"] if math.isfinite(r["cost"]) else None} for r in runs],
    }


def run_reference(family: str, planners: Sequence[str], seeds: Sequence[int], evaluations: int, seconds: float,
                  *, log=sys.stderr) -> dict[str, Any]:
    """The reference document of one family (default instances): metadata and per-problem records."""
    from .harness import git_commit
    from .suite import family_problems

    problems = family_problems(family) or []
    out: dict[str, Any] = {}
    for spec in problems:
        t = time.perf_counter()
        rec = reference_record(spec, planners, seeds, evaluations, seconds)
        out[_key(spec.problem_id, spec.digest)] = rec
        print(f"{spec.problem_id}: best {rec['best_known']} ({rec['planner']}), straight {rec['straight_line']:.1f}, "
              f"routes {rec['routes']} ({rec['near_routes']} within 2 %), {time.perf_counter() - t:.0f} s", file=log, flush=True)
    meta = {"family": family, "planners": list(planners), "seeds": list(seeds), "evaluations": evaluations,
            "seconds": seconds, "commit": git_commit(), "note": "budget: whichever of evaluations/seconds came first"}
    return {"meta": meta, "problems": out}


def _parser() -> argparse.ArgumentParser:
    p = ScriptParser(prog="python -m experiments.reference_costs", description=__doc__.split("\n\n")[0])
    p.add_argument("--families", required=True, help="comma-separated family names (or 'suite')")
    p.add_argument("--out", required=True, type=Path, help="directory of the {family}.json files")
    p.add_argument("--planners", default="pso,pso+nlp,de,nlp,ompl:InformedRRTstar")
    p.add_argument("--seeds", default="0,1,2", help="planner seeds, comma-separated")
    p.add_argument("--evaluations", type=int, default=200_000, help="evaluation budget per run")
    p.add_argument("--seconds", type=float, default=10.0, help="wall-clock cap per run")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Command line: run the reference and write ``OUT/{family}.json`` (written whole, after the runs)."""
    from planners import available

    from .scenarios.families import FAMILIES, SUITE

    args = _parser().parse_args(argv)
    fams = list(FAMILIES) if args.families == SUITE else [f.strip() for f in args.families.split(",") if f.strip()]
    planners = [p.strip() for p in args.planners.split(",") if p.strip()]
    bad = [f for f in fams if f not in FAMILIES] + [p for p in planners if p not in available()]
    if bad or not fams or args.evaluations < 1 or not args.seconds > 0:
        print(f"reference_costs: unknown family or planner, or bad budget: {', '.join(bad) or 'budget'}", file=sys.stderr)
        return 2
    seeds = [int(s) for s in args.seeds.split(",")]
    args.out.mkdir(parents=True, exist_ok=True)
    for fam in fams:
        doc = run_reference(fam, planners, seeds, args.evaluations, args.seconds)
        tmp = args.out / f".{fam}.json.tmp"
        tmp.write_text(json.dumps(doc, indent=1, sort_keys=True) + "\n", encoding="utf-8")
        tmp.replace(args.out / f"{fam}.json")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
