"""First-call and steady-state budget overrun of every built-in planner, from fresh processes.

For each planner, ``--runs`` times: remove the compiled caches of :mod:`planners`
(numba's ``*.nbi`` / ``*.nbc`` files in its ``__pycache__`` folders, as on a fresh
install), start a fresh Python process that imports :mod:`planners`, builds the
paper's problem (seed 0, UAV 0) and the planner with :func:`planners.make`, then
times ``solve(problem, Budget(seconds=B))`` from the caller's side (``time.perf_counter``
around the call), twice: the first call and a second one (the steady state). The
overrun is that wall time minus ``B``. The time spent in ``import planners`` and in
``make`` (where the compiled kernels are compiled or loaded, see
:func:`planners.warm_up`) is reported beside it, since the caller waits for it too:
without the caches (a fresh install: numba compiles) and, from one more fresh
process right after, with them (numba loads what the first process wrote).

Prints a markdown table (median and worst over the runs)::

    python -m experiments.first_call [--runs 5] [--budget 0.3] [--planners pso,de]

The machine's load changes the numbers: say so when quoting them.
"""

from __future__ import annotations

import json
import os
import statistics
import subprocess
import sys
from pathlib import Path
from typing import Sequence

from .script_args import ScriptParser

__all__ = ["default_planners", "remove_compiled_caches", "measure", "table", "main"]

#: What the fresh process runs: argv[1] planner name, argv[2] budget seconds.
CHILD = r"""
import json, sys, time
t0 = time.perf_counter()
import planners
t1 = time.perf_counter()
from experiments.scenarios import paper
problem = paper(0).problem(0)
t2 = time.perf_counter()
planner = planners.make(sys.argv[1], seed=0)
t3 = time.perf_counter()
budget = planners.Budget(seconds=float(sys.argv[2]))
walls, reported = [], []
for _ in range(2):
    s = time.perf_counter()
    result = planner.solve(problem, budget)
    walls.append(time.perf_counter() - s)
    reported.append(result.wall_s)
print(json.dumps({"import_s": t1 - t0, "make_s": t3 - t2, "walls": walls, "wall_s": reported,
                  "evaluations": result.evaluations}))
"""


def default_planners() -> list[str]:
    """The built-in planners measured: pso, pso-paper, de, nlp, pso+nlp and the OMPL
    adapters where the extra is installed."""
    from planners.registry import BUILTIN

    names = ["pso", "pso-paper", "de", "nlp", "pso+nlp"]
    return names + sorted(n for n in BUILTIN if n.startswith("ompl:"))


def remove_compiled_caches() -> int:
    """Delete numba's on-disk caches of :mod:`planners`; returns how many files went."""
    import planners

    root = Path(planners.__file__).resolve().parent
    gone = 0
    for pattern in ("*.nbi", "*.nbc"):
        for f in root.rglob(f"__pycache__/{pattern}"):
            f.unlink(missing_ok=True)
            gone += 1
    return gone


def measure(name: str, budget_s: float, *, cold: bool = True) -> dict:
    """One fresh process: import, make, two timed solves (see the module notes).

    Parameters
    ----------
    name : str
        Planner name.
    budget_s : float
        Seconds budget of each solve.
    cold : bool
        Remove the compiled caches first.

    Returns
    -------
    dict
        ``import_s``, ``make_s``, ``walls`` (caller-side seconds of the two solves),
        ``wall_s`` (what the results report), ``evaluations`` (of the second solve).

    Raises
    ------
    RuntimeError
        If the child process fails.
    """
    if cold:
        remove_compiled_caches()
    root = Path(__file__).resolve().parents[1]
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(root)] + ([env["PYTHONPATH"]] if env.get("PYTHONPATH") else []))
    proc = subprocess.run(
        [sys.executable, "-c", CHILD, name, repr(budget_s)], capture_output=True, text=True, env=env, timeout=600
    )
    if proc.returncode != 0:
        raise RuntimeError(f"{name}: child process failed: {proc.stderr.strip().splitlines()[-1:]}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def table(rows: dict[str, list[dict]], cached: dict[str, list[dict]], budget_s: float) -> str:
    """The markdown table per planner: overruns (milliseconds) of the cold runs ``rows``,
    import + make seconds of those and of the ``cached`` runs."""
    head = (
        "| planner | first call: overrun median / worst (ms) | steady state: overrun median / worst (ms) "
        "| import + make, median (s): no cache / cache |\n| --- | --- | --- | --- |"
    )
    lines = [head]
    for name, runs in rows.items():
        first = [1000 * (r["walls"][0] - budget_s) for r in runs]
        steady = [1000 * (r["walls"][1] - budget_s) for r in runs]
        cold = statistics.median(r["import_s"] + r["make_s"] for r in runs)
        warm = statistics.median(r["import_s"] + r["make_s"] for r in cached[name])
        lines.append(
            f"| {name} | {statistics.median(first):+.0f} / {max(first):+.0f} "
            f"| {statistics.median(steady):+.0f} / {max(steady):+.0f} | {cold:.2f} / {warm:.2f} |"
        )
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    """Command-line entry point; prints the table."""
    ap = ScriptParser(prog="python -m experiments.first_call", description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=5, help="fresh processes per planner (default 5)")
    ap.add_argument("--budget", type=float, default=0.3, help="seconds budget of each solve (default 0.3)")
    ap.add_argument("--planners", default=None, help="comma-separated names (default: every built-in)")
    args = ap.parse_args(argv)
    if args.runs < 1 or not args.budget > 0:
        ap.error("--runs must be >= 1 and --budget > 0")
    names = args.planners.split(",") if args.planners else default_planners()
    rows: dict[str, list[dict]] = {name: [] for name in names}
    cached: dict[str, list[dict]] = {name: [] for name in names}
    for name in names:
        for _ in range(args.runs):
            rows[name].append(measure(name, args.budget, cold=True))
            cached[name].append(measure(name, args.budget, cold=False))
        print(f"{name}: first {[round(r['walls'][0], 3) for r in rows[name]]} s", file=sys.stderr, flush=True)
    print(
        f"Budget(seconds={args.budget:g}), {args.runs} fresh processes per planner with the compiled caches "
        f"removed (and {args.runs} right after each, with them):\n"
    )
    print(table(rows, cached, args.budget))
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
