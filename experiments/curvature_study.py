"""Side by side: OMPL's curvature-constrained planners and the flyable model (issue 11).

On the same problems, budgets and seeds, through the harness (:func:`experiments.harness.run_sweep`):

* ``ompl-vo:RRTstar`` and ``ompl-vo:BITstar``: OMPL's planners in the Vana-Owen state space
  (turn radius ``R``, pitch within 40 deg; :class:`planners.ompl_adapter.VanaOwenPlanner`);
* ``pso`` and ``pso+nlp`` on the flyable model, ``Problem(turn_radius=R, clearance=C)``;
* the reference: ``pso+nlp`` on the unconstrained polyline problem (same world and
  clearance, no turn radius) at the largest budget. Per problem the best (lowest) cost
  over its seeds is *the best unconstrained polyline*.

Every problem of the study has clearance ``C`` (boxes grown by ``C``), and both the
Vana-Owen and the flyable problems start with the heading from start to goal (so both
kinds of planner fly the same first turn; the flyable model's ``start_heading``, the
Vana-Owen start state's yaw). Problems: the paper's worlds (``--paper-seeds``, 5 UAVs
each) and the shipped scenarios ``--scenarios`` (by name, or TOML paths).

The study's problems are :class:`experiments.flown_spec.FlownSpec` (a harness problem with
the study's clearance and turn radius); problem ids carry the model: ``paper-s0-u3-R20``
(turn radius 20 m) and ``paper-s0-u3-poly``.

Writes into ``--out``: ``study.sqlite`` (the harness's results store: rerunning the same
command skips the runs already stored), ``runs.csv``, ``table.csv`` and ``table.md``::

    python -m experiments.curvature_study --seeds 3 --budgets 2,5 --workers 2 --out DIR

Budgets are wall-clock seconds: on a loaded machine every planner gets less of a core
than its budget says (say so when quoting the numbers).
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import Sequence

import numpy as np

from .script_args import ScriptParser
from .flown_spec import FlownSpec
from .harness import ExperimentConfig, ProblemSpec, file_problems, paper_problems

__all__ = ["FlownSpec", "VANA_OWEN", "FLYABLE", "REFERENCE", "COMMAND", "study_problems", "summarize", "markdown",
           "report_markdown", "main"]

#: OMPL's curvature-constrained planners (Vana-Owen state space).
VANA_OWEN = ("ompl-vo:RRTstar", "ompl-vo:BITstar")
#: The project's planners on the flyable model.
FLYABLE = ("pso", "pso+nlp")
#: The reference planner, on the polyline problem at the largest budget.
REFERENCE = "pso+nlp"
#: The study as the report quotes it (``--out`` appended).
COMMAND = "python -m experiments.curvature_study --seeds 3 --budgets 2,5 --workers 2"


def _scenario_path(name: str) -> str:
    from .scenarios import packaged_names, packaged_path

    return str(packaged_path(name)) if name in packaged_names() and not Path(name).exists() else name


def study_problems(paper_seeds: Sequence[int], scenarios: Sequence[str], max_uavs: int | None = None) -> list[ProblemSpec]:
    """The study's base problems: the paper's worlds at ``paper_seeds`` and the ``scenarios``.

    Raises
    ------
    ValueError
        On an unknown scenario or none at all.
    """
    out: list[ProblemSpec] = []
    groups = [paper_problems([s]) for s in paper_seeds] + [file_problems(_scenario_path(s)) for s in scenarios]
    for g in groups:
        out += g if max_uavs is None else g[:max_uavs]
    if not out:
        raise ValueError("no problems: give --paper-seeds and/or --scenarios")
    return out


def summarize(frame, budgets: Sequence[float]):
    """The table: per planner and budget, success and cost relative to the best polyline.

    Parameters
    ----------
    frame : pandas.DataFrame
        The runs (``ResultsStore.frame``): the reference runs have problem ids ending in
        ``-poly``, the others in ``-R<radius>``.
    budgets : sequence of float

    Returns
    -------
    pandas.DataFrame
        Columns ``planner, model, budget_s, runs, solved, success_pct, median_ratio,
        max_ratio``: ratios are cost / best reference cost of the problem, over the
        solved runs whose problem has a reference.
    """
    import pandas as pd

    df = frame.copy()
    df["base"] = df["problem"].str.replace(r"-(poly|R[0-9.]+)$", "", regex=True)
    is_ref = df["problem"].str.endswith("-poly")
    ref = df[is_ref & df["feasible"]].groupby("base")["cost"].min()
    df["ratio"] = df["cost"] / df["base"].map(ref)
    rows = []
    order = [(p, "Vana-Owen (OMPL)") for p in VANA_OWEN] + [(p, "flyable model") for p in FLYABLE]
    for planner, model in order:
        for b in budgets:
            g = df[~is_ref & (df["planner"] == planner) & np.isclose(df["budget"], float(b))]
            rows.append(_row(planner, model, b, g))
    g = df[is_ref]
    rows.append(_row(REFERENCE, "polyline (reference)", float(g["budget"].max()) if len(g) else max(budgets), g))
    return pd.DataFrame(rows)


def _row(planner: str, model: str, budget: float, g) -> dict:
    solved = g[g["feasible"]]
    r = solved["ratio"].to_numpy(dtype=float)
    r = r[np.isfinite(r)]
    return {
        "planner": planner,
        "model": model,
        "budget_s": float(budget),
        "runs": int(len(g)),
        "solved": int(len(solved)),
        "success_pct": 100.0 * len(solved) / len(g) if len(g) else math.nan,
        "median_ratio": float(np.median(r)) if r.size else math.nan,
        "max_ratio": float(np.max(r)) if r.size else math.nan,
    }


def markdown(table) -> str:
    """The table as markdown (ratios to the best unconstrained polyline of each problem)."""
    lines = [
        "| planner | model | budget (s) | runs | solved | success | median cost / best polyline | worst |",
        "| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: |",
    ]
    for r in table.itertuples(index=False):
        med = "-" if math.isnan(r.median_ratio) else f"{r.median_ratio:.3f}"
        worst = "-" if math.isnan(r.max_ratio) else f"{r.max_ratio:.3f}"
        lines.append(
            f"| `{r.planner}` | {r.model} | {r.budget_s:g} | {r.runs} | {r.solved} | {r.success_pct:.0f} % | {med} | {worst} |"
        )
    return "\n".join(lines) + "\n"


def report_markdown(root: str | Path) -> str:
    """The report's side-by-side table, made from the study's store ``root/study.sqlite``
    (the runs, the commands that made them, commit, machine and workers), or how to run it."""
    from .store import ResultsStore

    path = Path(root) / "study.sqlite"
    if not path.exists():
        return f"_Not run: `{COMMAND} --out {root}`._\n"
    with ResultsStore(path) as store:
        frame, sweeps = store.frame(), store.sweeps()
    budgets = sorted(set(frame.loc[~frame["problem"].str.endswith("-poly"), "budget"].astype(float)))
    last = sweeps.iloc[-1]
    cmds = "; ".join(f"`{c}`" for c in dict.fromkeys(sweeps["command"]))
    head = (f"On the same problems, budgets and seeds ({len(frame)} runs, {cmds}; last: commit "
            f"`{str(last['git_commit'])[:10]}`, {last['machine']}, {last['cores']} cores, {last['workers']} workers, "
            f"finished {last['finished_at']}): OMPL's planners in the Vana-Owen state space and the flyable model, "
            "turn radius 20 m, pitch <= 40 deg, boxes grown by 3 m, the start heading toward the goal; every cost "
            "rated against the best unconstrained polyline of its problem (`pso+nlp` without a turn radius at the "
            "largest budget, best of its seeds). The budgets are wall-clock seconds.\n\n")
    return head + markdown(summarize(frame, budgets))


def _floats(text: str, flag: str) -> list[float]:
    try:
        out = [float(t) for t in text.split(",") if t.strip()]
    except ValueError:
        raise ValueError(f"{flag}: expected comma-separated numbers, got {text!r}") from None
    if any(not math.isfinite(v) or v <= 0 for v in out):
        raise ValueError(f"{flag}: every value must be a finite number > 0, got {text!r}")
    return out


def _ints(text: str, flag: str) -> list[int]:
    try:
        out = [int(t) for t in text.split(",") if t.strip()]
    except ValueError:
        raise ValueError(f"{flag}: expected comma-separated integers, got {text!r}") from None
    if any(v < 0 for v in out):
        raise ValueError(f"{flag}: every value must be >= 0, got {text!r}")
    return out


def _parser() -> argparse.ArgumentParser:
    ap = ScriptParser(prog="python -m experiments.curvature_study", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", required=True, help="output directory")
    ap.add_argument("--seeds", type=int, default=3, help="planner seeds per problem and budget (default 3)")
    ap.add_argument("--budgets", default="2,5", help="wall-clock budgets in seconds (default 2,5)")
    ap.add_argument("--workers", type=int, default=2, help="worker processes (default 2)")
    ap.add_argument("--paper-seeds", default="0,1,2,3", help="scenario seeds of the paper's world ('' for none)")
    ap.add_argument("--scenarios", default="wall,city", help="shipped scenario names or TOML paths ('' for none)")
    ap.add_argument("--max-uavs", type=int, default=None, help="only the first N UAVs of each world")
    ap.add_argument("--turn-radius", type=float, default=20.0, help="turn radius R (m, default 20)")
    ap.add_argument("--clearance", type=float, default=3.0, help="clearance (m, default 3)")
    ap.add_argument("--root-seed", type=int, default=0)
    return ap


def _configs(args) -> tuple[ExperimentConfig, ExperimentConfig, list[float]]:
    budgets = _floats(args.budgets, "--budgets")
    if not budgets:
        raise ValueError("--budgets: give at least one budget")
    if args.max_uavs is not None and args.max_uavs < 1:
        raise ValueError(f"--max-uavs: must be >= 1, got {args.max_uavs}")
    if not (math.isfinite(args.turn_radius) and args.turn_radius > 0):
        raise ValueError(f"--turn-radius: must be a finite number > 0, got {args.turn_radius}")
    if not (math.isfinite(args.clearance) and args.clearance >= 0):
        raise ValueError(f"--clearance: must be a finite number >= 0, got {args.clearance}")
    scenarios = [s.strip() for s in args.scenarios.split(",") if s.strip()]
    base = study_problems(_ints(args.paper_seeds, "--paper-seeds"), scenarios, args.max_uavs)
    flown = [FlownSpec.of(p, clearance=args.clearance, turn_radius=args.turn_radius) for p in base]
    poly = [FlownSpec.of(p, clearance=args.clearance, turn_radius=None) for p in base]
    for spec in flown + poly:
        spec.build()  # an invalid problem (e.g. a start inside a grown box) fails here, before any run
    common = {"budget_kind": "seconds", "repetitions": args.seeds, "root_seed": args.root_seed}
    study = ExperimentConfig(tuple(flown), VANA_OWEN + FLYABLE, tuple(budgets), **common)
    reference = ExperimentConfig(tuple(poly), (REFERENCE,), (max(budgets),), **common)
    return study, reference, budgets


def main(argv: Sequence[str] | None = None) -> int:
    """Run the study; exit status 0, 1 when a run ended in an error, 2 on bad input."""
    args = _parser().parse_args(argv)
    from .harness import LocalExecutor, build_tasks, run_sweep
    from .io import write_csv, write_text
    from .scenarios import ScenarioError
    from .store import ResultsStore

    try:
        study, reference, budgets = _configs(args)
        keys = [t.key for c in (study, reference) for t in build_tasks(c)]
        executor = LocalExecutor(args.workers)
    except (ValueError, ScenarioError) as exc:
        print(f"curvature_study: {exc}", file=sys.stderr)
        return 2
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    failed = 0
    command = "python -m experiments.curvature_study " + " ".join(sys.argv[1:] if argv is None else argv)
    with ResultsStore(out / "study.sqlite") as store:
        for config, desc in ((reference, "reference"), (study, "study")):
            failed += run_sweep(config, store, executor, command=command, desc=desc).n_failed
        frame = store.frame(keys)
        store.export_csv(out / "runs.csv", keys)
    table = summarize(frame, budgets)
    write_csv(out / "table.csv", table)
    write_text(out / "table.md", markdown(table))
    print(markdown(table), end="")
    return 1 if failed else 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
