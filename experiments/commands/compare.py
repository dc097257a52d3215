"""``uavplan compare``: anytime-quality sweep of planners x problems x budgets x seeds.

Every (problem, planner, budget, repetition) is one task; a problem is one UAV's start
and goal in one scenario. Finished runs go into ``OUT/store.sqlite`` as they finish,
so a sweep killed at any moment keeps them, and the same command run again does only
what is missing and what ended in an error. Then ``runs.csv``, ``table.csv``, ``table.md`` and the figures are
written beside the store.
"""

from __future__ import annotations

import argparse
import json
import os
import shlex
import signal
import sys
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator

from ..ompl_db import export_store, ompl_db_path
from ..scenarios.families import FAMILIES
from .common import evaluations_list, name_list, pos_int, seconds_list, turn_radius_arg

__all__ = ["add_parser", "run", "seconds_list", "evaluations_list", "seed_list", "parse_params", "terminate_as_interrupt", "config_from_args", "execute", "command_line", "fairness_warnings"]


def seed_list(text: str) -> list[int]:
    """argparse type: comma-separated integers >= 0, or ranges ``A-B`` (inclusive)."""
    out: list[int] = []
    parts = [p.strip() for p in text.split(",") if p.strip()]
    if not parts:
        raise argparse.ArgumentTypeError("expected seeds such as 0,1,2 or 0-3")
    for p in parts:
        try:
            if "-" in p[1:]:
                a, b = p.split("-", 1)
                lo, hi = int(a), int(b)
                if lo < 0 or hi < lo:
                    raise ValueError
                out += list(range(lo, hi + 1))
            else:
                v = int(p)
                if v < 0:
                    raise ValueError
                out.append(v)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected seeds >= 0 such as 0,1,2 or 0-3, got {p!r}") from None
    return list(dict.fromkeys(out))


def parse_params(items: list[str] | None) -> dict[str, dict]:
    """``--param PLANNER:KEY=VALUE`` items to ``{planner: {key: value}}`` (VALUE read as JSON,
    else kept as a string); the planner part may itself contain ``:`` (``ompl:RRTstar:range=50``)."""
    out: dict[str, dict] = {}
    for item in items or []:
        head, sep, value = item.partition("=")
        planner, colon, key = head.rpartition(":")
        if not sep or not colon or not planner or not key:
            raise ValueError(f"--param {item!r}: expected PLANNER:KEY=VALUE, e.g. pso:n_particles=30")
        try:
            v = json.loads(value)
        except json.JSONDecodeError:
            v = value
        out.setdefault(planner, {})[key] = v
    return out


def add_parser(sub) -> argparse.ArgumentParser:
    """Add the ``compare`` sub-command to ``sub``."""
    p = sub.add_parser(
        "compare",
        help="anytime-quality sweep of planners x problems x budgets x seeds",
        description="Run every (problem, planner, budget, seed) as one task on worker processes or a Dask "
        "cluster, store each finished run in OUT/store.sqlite (a rerun does only what is missing), and write "
        "runs.csv, table.csv, table.md and figures (anytime curves, performance profiles, box plots, gallery).",
    )
    p.add_argument("--scenarios", "--scenario", type=name_list, default=["paper"], help=f"comma-separated: 'paper', problem families ({', '.join(FAMILIES)}; one instance as "
                   "walls-i2), 'suite' (every family), shipped scenarios or TOML files (default: paper)")
    p.add_argument("--scenario-seeds", type=seed_list, default=[0, 1, 2, 3], help="seeds of the paper scenario, e.g. 0-3 (default: 0-3, 20 problems)")
    p.add_argument("--planners", type=name_list, default=None, help="comma-separated planner names (default: every registered one of pso-paper, pso, de, nlp, pso+nlp, ompl:InformedRRTstar, ompl:BITstar, ompl:RRTstar, ompl:PRMstar)")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--budgets", type=seconds_list, default=None, help="wall-clock budgets in seconds (default: 0.1,0.5,2)")
    g.add_argument("--evaluation-budgets", type=evaluations_list, default=None, help="budgets in path evaluations instead of seconds (reproducible bit for bit)")
    p.add_argument("--turn-radius", type=turn_radius_arg, default=None, metavar="R|auto",
                   help="plan every problem as flown (the flyable model): corners rounded with radius R metres, the "
                   "first turn from the heading toward the goal ('auto': 1.2 x the minimum turn radius at the "
                   "scenario's speed); problem ids get '-R<radius>'; default: the polyline")
    p.add_argument("--seeds", type=pos_int, default=5, help="repetitions per (problem, planner, budget) (default: 5)")
    p.add_argument("--root-seed", type=int, default=0, help="root of the SeedSequence all task seeds derive from (default: 0)")
    p.add_argument("--param", action="append", metavar="PLANNER:KEY=VALUE", help="planner parameter (repeatable), e.g. pso:n_particles=30")
    p.add_argument("--executor", choices=["local", "dask"], default="local", help="local process pool (default) or a Dask cluster")
    p.add_argument("--workers", type=pos_int, default=None, help="worker processes (default: the number of cores)")
    p.add_argument("--scheduler", default=None, help="tcp://HOST:PORT of a Dask scheduler (default with --executor dask: a LocalCluster)")
    p.add_argument("--retry-errors", action=argparse.BooleanOptionalAction, default=True,
                   help="run again the tasks stored with status 'error' (a run that raised or whose worker died); "
                   "the default, --no-retry-errors keeps them")
    p.add_argument("--no-figures", action="store_true", help="write the tables only")
    p.add_argument("--progress", choices=["auto", "on", "off"], default="auto", help="progress bar (default: auto, only on a terminal)")
    p.add_argument("--out", default="out/compare", help="output directory (default: out/compare)")
    p.add_argument("--ompl-db", type=ompl_db_path, default=None, metavar="FILE", help="also write the runs of runs.csv as an OMPL benchmark database (SQLite) that Planner Arena opens")
    p.set_defaults(func=run)
    return p


class SweepTerminated(KeyboardInterrupt):
    """SIGTERM during a sweep (handled like Ctrl-C: finished runs are kept)."""


@contextmanager
def terminate_as_interrupt() -> Iterator[None]:
    """Turn SIGTERM into :class:`SweepTerminated` for the duration (main thread only), so the
    executor is shut down; every finished run is already committed to the store."""
    if not hasattr(signal, "SIGTERM") or sys.platform == "win32":
        yield
        return

    def handler(signum, frame):  # noqa: ARG001
        raise SweepTerminated()

    try:
        old = signal.signal(signal.SIGTERM, handler)
    except ValueError:  # not the main thread
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, old)


def command_line() -> str:
    """The command line of this process, as ``uavplan ...`` when run through the console script."""
    argv = list(sys.argv)
    if argv and Path(argv[0]).name in {"uavplan", "__main__.py", "cli.py"}:
        argv = ["uavplan", *argv[1:]]
    return shlex.join(argv)


def config_from_args(args: argparse.Namespace):
    """Validate the arguments and build the :class:`experiments.harness.ExperimentConfig`.

    Raises
    ------
    ValueError
        On an unknown planner, a missing or invalid scenario file, bad parameters, a
        negative root seed, or ``--scheduler`` without ``--executor dask``.
    """
    from planners import available

    from ..flown_spec import FlownSpec
    from ..harness import ExperimentConfig, build_tasks, default_planners, make_problems

    if args.root_seed < 0:
        raise ValueError(f"--root-seed: must be an integer >= 0, got {args.root_seed}")
    if args.scheduler and args.executor != "dask":
        raise ValueError("--scheduler: only with --executor dask")
    if args.planners is not None:
        planners = args.planners
    else:
        skipped: list[str] = []
        planners = default_planners(skipped=skipped)
        for msg in skipped:
            print(f"uavplan compare: skipping planner {msg}", file=sys.stderr)
    known = set(available())
    for name in planners:
        if name not in known:
            raise ValueError(f"--planners: unknown planner {name!r}; available: {', '.join(sorted(known))}")
    params = parse_params(args.param)
    for name in params:
        if name not in planners:
            raise ValueError(f"--param: planner {name!r} is not in --planners")
    if args.evaluation_budgets is not None:
        kind, budgets = "evaluations", args.evaluation_budgets
    else:
        kind, budgets = "seconds", args.budgets if args.budgets is not None else [0.1, 0.5, 2.0]
    problems = make_problems(args.scenarios, args.scenario_seeds)
    if args.turn_radius is not None:
        problems = [FlownSpec.of(p, turn_radius=args.turn_radius) for p in problems]
    for spec in problems:
        spec.build()  # a waypoint count beyond planners.MAX_WAYPOINTS or a turn radius below the minimum: bad input
    config = ExperimentConfig(
        problems=tuple(problems),
        planners=tuple(planners),
        budgets=tuple(budgets),
        budget_kind=kind,
        repetitions=args.seeds,
        root_seed=args.root_seed,
        params=params,
    )
    build_tasks(config)  # every planner can be made with its parameters
    return config


def fairness_warnings(config, executor) -> list[str]:
    """Why wall-clock budgets of ``config`` would not be fair on ``executor`` (empty if they are):
    more local workers than cores, or Dask workers running several threads."""
    if config.budget_kind != "seconds":
        return []
    out = []
    cores = os.cpu_count() or 1
    if executor.name == "local" and executor.workers > cores:
        out.append(f"{executor.workers} workers on {cores} cores: wall-clock budgets are not fair (runs share cores)")
    threads = getattr(executor, "threads_per_worker", [1])
    if executor.name == "dask" and any(t > 1 for t in threads):
        out.append(f"Dask workers run {max(threads)} threads: wall-clock budgets are fair with one thread per worker (--nthreads 1)")
    return out


def execute(config, out, *, executor: str, workers: int | None, scheduler: str | None, command: str,
            progress: bool | None, retry_errors: bool = True, figures: bool = True, desc: str = "compare",
            store_name: str = "store.sqlite", n_gallery: int = 4) -> dict:
    """Run the sweep of ``config`` into ``out`` and write the contract files.

    Runs stored with status ``"error"`` are run again unless ``retry_errors`` is False.

    Returns
    -------
    dict
        ``summary`` (:class:`experiments.harness.SweepSummary`), plus the entries of
        :func:`experiments.report.write_compare_outputs`, ``executor`` info and
        ``n_errors``, the runs of ``config`` in the store with status ``"error"`` after
        the sweep (retried or not).
    """
    from ..harness import make_executor, run_sweep
    from ..report import write_compare_outputs
    from ..store import ResultsStore

    from ..io import ensure_out_dir

    out = ensure_out_dir(out)  # writable, before the executor starts and any run
    ex = make_executor(executor, workers=workers, scheduler=scheduler)
    try:
        info = ex.describe()
        for msg in fairness_warnings(config, ex):
            print(f"uavplan: warning: {msg}", file=sys.stderr)
        with ResultsStore(out / store_name) as store:
            try:
                with terminate_as_interrupt():
                    summary = run_sweep(config, store, ex, command=command, progress=progress, retry_errors=retry_errors, desc=desc)
            finally:
                ex.close()
            res = write_compare_outputs(
                out, store, summary.keys, figures=figures, n_gallery=n_gallery, planners=config.planners
            )
            res["sweeps"] = store.sweeps()
    finally:
        ex.close()
    res["summary"] = summary
    res["executor"] = info
    res["n_errors"] = int((res["frame"]["status"] == "error").sum())
    return res


def run(args: argparse.Namespace) -> int:
    """Run ``uavplan compare``; exit status 1 when a run of the sweep ended in an error (a planner
    that raised or a worker that died; a status such as ``no_feasible_found`` is not an error)."""
    config = config_from_args(args)
    out = Path(args.out)
    progress = {"auto": None, "on": True, "off": False}[args.progress]
    command = command_line()
    res = execute(
        config,
        out,
        executor=args.executor,
        workers=args.workers,
        scheduler=args.scheduler,
        command=command,
        progress=progress,
        retry_errors=args.retry_errors,
        figures=not args.no_figures,
    )
    s = res["summary"]
    print(
        f"tasks {s.n_tasks}: {s.n_skipped} already stored, {s.n_run} run now ({s.n_failed} failed) "
        f"in {s.wall_s:.1f} s on {res['executor']['workers']} {res['executor']['executor']} workers"
    )
    print(res["markdown"], end="")
    print(f"wrote {out}/store.sqlite, " + ", ".join(res["files"]))
    if args.ompl_db is not None:
        print(f"wrote {export_store(out / 'store.sqlite', args.ompl_db)} (OMPL benchmark database)")
    n_err = res["n_errors"]
    if n_err:
        print(
            f"uavplan compare: error: {n_err} of {s.n_tasks} runs ended in an error; their messages are in the "
            f"'message' column of {out}/runs.csv (status 'error'); run the same command again to retry them",
            file=sys.stderr,
        )
        return 1
    return 0
