"""The comparison harness: problems x planners x budgets x repetitions as tasks, run on
local worker processes or a Dask cluster, each finished run stored as it arrives.

The pieces, in data-flow order:

* :class:`ProblemSpec`: one UAV's start and goal in one scenario, carried as the exact
  scenario TOML text so that any worker (a local process or a Dask worker on another
  machine) rebuilds the identical :class:`planners.Problem`.
* :class:`ExperimentConfig`: the sweep as data (problems, planners, budgets,
  repetitions, root seed); :func:`build_tasks` expands it into :class:`Task` values.
* :func:`task_seed`: each task's planner seed, from ``numpy.random.SeedSequence`` with
  the root seed as entropy and stable ids of (problem, planner, budget index,
  repetition) as spawn key, so the same arguments give the same seeds on any executor.
* :func:`run_task`: the plain function a worker runs: one planner run, returned as a row
  (an exception inside the planner becomes a row with status ``"error"``).
* :class:`LocalExecutor` (``concurrent.futures.ProcessPoolExecutor``, ``spawn``
  context, one run at a time per worker process) and :class:`DaskExecutor`
  (``distributed.Client``; a ``LocalCluster`` with one thread per worker process when
  no scheduler address is given). Scheduling, retries and worker loss are Dask's.
  The worker processes of both (a ``LocalCluster``'s, not those of a scheduler given by
  address) exit with the sweep's process, even when it is killed with SIGKILL
  (:func:`exit_with_parent`).
* :func:`run_sweep`: skip the tasks already in the store, run the others, insert each
  row in the store as it finishes (one transaction per row), show a progress bar.

A wall-clock budget is fair only when a run has a core to itself: by default there are
as many workers as cores and each worker runs one planner at a time; the sweep records
workers, cores and machine in the store.
"""

from __future__ import annotations

import concurrent.futures as cf
import ctypes
import hashlib
import json
import math
import multiprocessing
import os
import platform
import signal
import socket
import subprocess
import sys
import threading
import time
import tomllib
import traceback
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterable, Iterator, Mapping, Sequence

import numpy as np

__all__ = [
    "ProblemSpec",
    "Task",
    "ExperimentConfig",
    "SweepSummary",
    "LocalExecutor",
    "DaskExecutor",
    "DEFAULT_PLANNERS",
    "BUDGET_KINDS",
    "default_planners",
    "paper_problems",
    "file_problems",
    "make_problems",
    "task_seed",
    "build_tasks",
    "run_task",
    "run_sweep",
    "sweep_metadata",
    "git_commit",
    "make_executor",
    "exit_with_parent",
]

#: The default planner list of ``compare`` and ``report``, in this order, restricted at
#: run time to the planners that are registered.
DEFAULT_PLANNERS = (
    "pso-paper",
    "pso",
    "de",
    "nlp",
    "pso+nlp",
    "ompl:InformedRRTstar",
    "ompl:BITstar",
    "ompl:RRTstar",
    "ompl:PRMstar",
)

#: Budget kinds: wall-clock seconds or path evaluations.
BUDGET_KINDS = ("seconds", "evaluations")


def default_planners(*, skipped: list[str] | None = None) -> list[str]:
    """Every planner of :data:`DEFAULT_PLANNERS` that is registered now and whose code
    can be loaded, in that order.

    Parameters
    ----------
    skipped : list, optional
        Receives ``"name: reason"`` for each registered planner that could not be
        loaded (e.g. a module not yet installed).
    """
    from planners import available, spec

    have = set(available())
    out = []
    for p in DEFAULT_PLANNERS:
        if p not in have:
            continue
        try:
            spec(p).resolve()
        except (ValueError, ImportError) as exc:
            if skipped is not None:
                skipped.append(f"{p}: {exc}")
            continue
        out.append(p)
    return out


# ----------------------------------------------------------------------------------------
# problems


@dataclass(frozen=True)
class ProblemSpec:
    """One UAV's planning problem in one scenario, as portable data.

    Parameters
    ----------
    problem_id : str
        Such as ``"paper-s0-u3"`` or ``"corridor-u0"``.
    scenario : str
        ``"paper"`` or the scenario file path as given.
    scenario_seed : int or None
        Seed of a generated scenario.
    uav : int
        0-based UAV index.
    scenario_toml : str
        The complete scenario as TOML (:func:`experiments.scenarios.to_toml`); workers
        rebuild the problem from it, so no file needs to exist on a worker.
    """

    problem_id: str
    scenario: str
    scenario_seed: int | None
    uav: int
    scenario_toml: str

    @property
    def digest(self) -> str:
        """First 12 hex digits of the SHA-256 of the scenario text (part of the task key)."""
        return hashlib.sha256(self.scenario_toml.encode("utf-8")).hexdigest()[:12]

    def build(self, **overrides: Any):
        """The :class:`planners.Problem` (static obstacles, the scenario's waypoints, cost,
        clearance); ``overrides`` are :meth:`experiments.scenarios.Scenario.problem` keywords."""
        from .scenarios import from_dict

        sc = from_dict(tomllib.loads(self.scenario_toml), source=self.scenario)
        return sc.problem(self.uav, **overrides)

    def record(self) -> dict[str, Any]:
        """The row of the store's ``problems`` table."""
        return {
            "problem": self.problem_id,
            "scenario_digest": self.digest,
            "scenario": self.scenario,
            "scenario_seed": self.scenario_seed,
            "uav": self.uav,
            "scenario_toml": self.scenario_toml,
        }


def paper_problems(seeds: Iterable[int]) -> list[ProblemSpec]:
    """The paper scenario's problems at each scenario seed (5 UAVs each).

    Parameters
    ----------
    seeds : iterable of int
        Scenario seeds (>= 0).

    Returns
    -------
    list of ProblemSpec
        ``paper-s{seed}-u{uav}`` for every seed and UAV.
    """
    from .scenarios import paper, to_toml

    out = []
    for s in seeds:
        sc = paper(int(s))
        text = to_toml(sc)
        out += [ProblemSpec(f"paper-s{int(s)}-u{u}", "paper", int(s), u, text) for u in range(len(sc.uavs))]
    return out


def file_problems(path: str | os.PathLike[str]) -> list[ProblemSpec]:
    """One problem per ``[[uav]]`` of a scenario file (ids ``{stem}-u{uav}``).

    Raises
    ------
    ValueError
        If the file is missing or invalid (:class:`experiments.scenarios.ScenarioError`).
    """
    from .scenarios import load, to_toml

    sc = load(path)
    text = to_toml(sc)
    stem = Path(path).stem
    return [ProblemSpec(f"{stem}-u{u}", str(path), sc.seed, u, text) for u in range(len(sc.uavs))]


def make_problems(scenarios: Sequence[str], scenario_seeds: Sequence[int] = (0, 1, 2, 3)) -> list[ProblemSpec]:
    """Problems of ``scenarios`` (``"paper"`` at ``scenario_seeds``, or TOML files).

    Parameters
    ----------
    scenarios : sequence of str
        ``"paper"``, problem families (``"walls"``, ``"walls-i2"``, ``"suite"``:
        :func:`experiments.suite.family_problems`) and/or scenario file paths.
    scenario_seeds : sequence of int
        Seeds for ``"paper"``.

    Returns
    -------
    list of ProblemSpec

    Raises
    ------
    ValueError
        On an empty list, a missing or invalid file, or two problems with one id (two
        files with the same stem).
    """
    if not scenarios:
        raise ValueError("--scenarios: give at least one scenario ('paper' or a TOML file)")
    from .scenarios import BUILTIN_NAMES
    from .suite import family_problems

    out: list[ProblemSpec] = []
    for s in scenarios:
        family = None if Path(s).exists() else family_problems(s)  # 'suite', 'walls', 'walls-i2', ...
        if family is not None:
            out += family
        elif s in BUILTIN_NAMES and not Path(s).exists():
            out += paper_problems(scenario_seeds)
        else:
            out += file_problems(s)
    seen: dict[str, str] = {}
    for p in out:
        if p.problem_id in seen:
            raise ValueError(
                f"--scenarios: problem id {p.problem_id!r} occurs twice ({seen[p.problem_id]} and {p.scenario}); "
                "give scenario files distinct names"
            )
        seen[p.problem_id] = p.scenario
    return out


# ----------------------------------------------------------------------------------------
# tasks and seeds


def _word(text: str) -> int:
    """A stable 32-bit integer id of ``text`` (SHA-256; never Python's salted ``hash``)."""
    return int.from_bytes(hashlib.sha256(text.encode("utf-8")).digest()[:4], "little")


def task_seed(root_seed: int, problem_id: str, planner: str, budget_index: int, repetition: int) -> int:
    """The planner seed of one task.

    ``SeedSequence(root_seed, spawn_key=(id(problem), id(planner), budget_index,
    repetition))``, the child :meth:`numpy.random.SeedSequence.spawn` would make with
    that spawn key, hashed to one 32-bit integer. Independent of the order of tasks and
    of the executor.

    Parameters
    ----------
    root_seed : int
        ``--root-seed`` (>= 0).
    problem_id, planner : str
    budget_index, repetition : int

    Returns
    -------
    int
        In ``[0, 2**32)``.
    """
    ss = np.random.SeedSequence(
        int(root_seed), spawn_key=(_word(problem_id), _word(planner), int(budget_index), int(repetition))
    )
    return int(ss.generate_state(1, dtype=np.uint32)[0])


def _params_json(params: Mapping[str, Any]) -> str:
    return json.dumps(dict(params), sort_keys=True, default=str)


@dataclass(frozen=True)
class Task:
    """One planner run: (problem, planner, budget, repetition).

    Attributes
    ----------
    problem : ProblemSpec
    planner : str
        Registry name.
    params : str
        Planner parameters as sorted JSON (the registered defaults plus overrides).
    budget_kind : {"seconds", "evaluations"}
    budget : float
        Seconds, or an evaluation count.
    budget_index : int
        Position of the budget in the sweep's budget list.
    repetition : int
    root_seed : int
    seed : int
        The planner seed (:func:`task_seed`).
    overrides : str
        The parameters passed to ``make`` as JSON (``params`` minus registered defaults).
    """

    problem: ProblemSpec
    planner: str
    params: str
    budget_kind: str
    budget: float
    budget_index: int
    repetition: int
    root_seed: int
    seed: int
    overrides: str = "{}"

    @property
    def key(self) -> str:
        """The task key: problem (id and scenario digest), planner, parameters, budget,
        repetition and root seed as one JSON string (the store's primary key)."""
        b = int(self.budget) if self.budget_kind == "evaluations" else float(self.budget)
        return json.dumps(
            [self.problem.problem_id, self.problem.digest, self.planner, self.params, self.budget_kind, b,
             self.repetition, self.root_seed],
            separators=(",", ":"),
        )

    def make_budget(self):
        """The :class:`planners.Budget` of this task."""
        from planners import Budget

        if self.budget_kind == "seconds":
            return Budget(seconds=float(self.budget))
        return Budget(evaluations=int(self.budget))

    def describe(self) -> dict[str, Any]:
        """The identifying columns of the task's row."""
        return {
            "key": self.key,
            "problem": self.problem.problem_id,
            "scenario": self.problem.scenario,
            "scenario_seed": self.problem.scenario_seed,
            "scenario_digest": self.problem.digest,
            "uav": self.problem.uav,
            "planner": self.planner,
            "params": self.params,
            "budget_kind": self.budget_kind,
            "budget": float(self.budget),
            "budget_index": self.budget_index,
            "repetition": self.repetition,
            "root_seed": self.root_seed,
            "seed": self.seed,
        }


@dataclass(frozen=True)
class ExperimentConfig:
    """A sweep as data (after OMPL's ``Benchmark::Request``).

    Parameters
    ----------
    problems : tuple of ProblemSpec
    planners : tuple of str
    budgets : tuple of float
        Seconds or evaluation counts (all > 0).
    budget_kind : {"seconds", "evaluations"}
    repetitions : int
        Runs per (problem, planner, budget) for stochastic planners; planners that
        declare ``stochastic = False`` run once (their seed does not matter).
    root_seed : int
    params : Mapping[str, Mapping]
        Per-planner parameter overrides passed to ``planners.make``.

    Raises
    ------
    ValueError
        On an empty list, a non-positive budget, an unknown budget kind, a negative
        root seed or fewer than one repetition.
    """

    problems: tuple[ProblemSpec, ...]
    planners: tuple[str, ...]
    budgets: tuple[float, ...]
    budget_kind: str = "seconds"
    repetitions: int = 1
    root_seed: int = 0
    params: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)

    def __post_init__(self) -> None:
        object.__setattr__(self, "problems", tuple(self.problems))
        object.__setattr__(self, "planners", tuple(self.planners))
        object.__setattr__(self, "budgets", tuple(self.budgets))
        if not self.problems:
            raise ValueError("ExperimentConfig: no problems")
        if not self.planners:
            raise ValueError("ExperimentConfig: no planners")
        if len(set(self.planners)) != len(self.planners):
            raise ValueError(f"--planners: a planner is listed twice: {', '.join(self.planners)}")
        if not self.budgets:
            raise ValueError("ExperimentConfig: no budgets")
        if self.budget_kind not in BUDGET_KINDS:
            raise ValueError(f"budget kind must be one of {BUDGET_KINDS}, got {self.budget_kind!r}")
        for b in self.budgets:
            if isinstance(b, bool) or not isinstance(b, (int, float, np.integer, np.floating)) or not math.isfinite(b) or b <= 0:
                flag = "--budgets" if self.budget_kind == "seconds" else "--evaluation-budgets"
                raise ValueError(f"{flag}: every budget must be a finite number > 0, got {b!r}")
            if self.budget_kind == "evaluations" and float(b) != int(b):
                raise ValueError(f"--evaluation-budgets: budgets must be integers, got {b!r}")
        if isinstance(self.repetitions, bool) or not isinstance(self.repetitions, (int, np.integer)) or self.repetitions < 1:
            raise ValueError(f"--seeds: must be an integer >= 1, got {self.repetitions!r}")
        if isinstance(self.root_seed, bool) or not isinstance(self.root_seed, (int, np.integer)) or self.root_seed < 0:
            raise ValueError(f"--root-seed: must be an integer >= 0, got {self.root_seed!r}")

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly summary (recorded with the sweep)."""
        return {
            "problems": [p.problem_id for p in self.problems],
            "planners": list(self.planners),
            "budget_kind": self.budget_kind,
            "budgets": list(self.budgets),
            "repetitions": self.repetitions,
            "root_seed": self.root_seed,
            "params": {k: dict(v) for k, v in self.params.items()},
        }


#: The sweep parameter (``--param PLANNER:n_waypoints=auto``) read by the harness, not passed
#: to the planner: ``"auto"`` plans that planner's tasks with ``Problem(n_waypoints=None)`` (the
#: planner chooses the count), an integer with that count instead of the scenario's. It is
#: part of the task's parameters, so its runs have their own keys in the store.
WAYPOINTS_PARAM = "n_waypoints"


def split_params(overrides: Mapping[str, Any]) -> tuple[dict[str, Any], dict[str, Any]]:
    """A planner's sweep parameters as (problem keywords, planner keywords).

    Raises
    ------
    ValueError
        If ``n_waypoints`` is neither ``"auto"`` nor an integer in ``[0, MAX_WAYPOINTS]``.
    """
    from planners import MAX_WAYPOINTS

    planner_kw = dict(overrides)
    if WAYPOINTS_PARAM not in planner_kw:
        return {}, planner_kw
    v = planner_kw.pop(WAYPOINTS_PARAM)
    if v == "auto":
        return {WAYPOINTS_PARAM: None}, planner_kw
    if isinstance(v, bool) or not isinstance(v, int) or not 0 <= v <= MAX_WAYPOINTS:
        raise ValueError(f"--param ...:{WAYPOINTS_PARAM}: expected 'auto' or an integer in [0, {MAX_WAYPOINTS}], got {v!r}")
    return {WAYPOINTS_PARAM: v}, planner_kw


def _resolved_params(planner: str, overrides: Mapping[str, Any]) -> tuple[str, bool]:
    """(parameters as JSON: registered defaults plus overrides, stochastic flag)."""
    from planners import make, spec

    s = spec(planner)
    params = {**dict(s.defaults), **dict(overrides)}
    obj = make(planner, seed=0, **split_params(overrides)[1])
    return _params_json(params), bool(getattr(obj, "stochastic", True))


def build_tasks(config: ExperimentConfig) -> list[Task]:
    """Every task of ``config`` in a fixed order (problem, planner, budget, repetition).

    Raises
    ------
    ValueError
        If a planner is unknown or cannot be created with its parameters.
    """
    tasks: list[Task] = []
    info = {}
    for planner in config.planners:
        overrides = dict(config.params.get(planner, {}))
        info[planner] = (*_resolved_params(planner, overrides), _params_json(overrides))
    for prob in config.problems:
        for planner in config.planners:
            params, stochastic, overrides = info[planner]
            reps = config.repetitions if stochastic else 1
            for bi, b in enumerate(config.budgets):
                value = float(int(b)) if config.budget_kind == "evaluations" else float(b)
                for rep in range(reps):
                    seed = task_seed(config.root_seed, prob.problem_id, planner, bi, rep)
                    tasks.append(
                        Task(prob, planner, params, config.budget_kind, value, bi, rep, config.root_seed, seed, overrides)
                    )
    return tasks


def _json_float(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def _trace_row(r: Sequence[float]) -> list:
    """A trace row for JSON: elapsed seconds to 9 significant digits (far below the clock's
    noise), evaluations as an integer, the best cost exactly (``null`` for inf)."""
    t, e, c = r
    return [
        float(f"{t:.9g}") if math.isfinite(t) else None,
        int(e) if math.isfinite(e) else None,
        _json_float(c),
    ]


def run_task(task: Task) -> dict[str, Any]:
    """Run one task (in a worker) and return its row.

    Parameters
    ----------
    task : Task

    Returns
    -------
    dict
        The identifying columns of :meth:`Task.describe` plus status, message,
        feasible, cost, violation, evaluations, iterations, wall_s,
        time_to_first_feasible_s, evaluations_to_first_feasible, host, path and trace
        (JSON text). A planner that raises gives status ``"error"`` and the exception
        in ``message``, never an exception here.
    """
    row = task.describe()
    row["host"] = socket.gethostname()
    try:
        from planners import make

        problem_kw, planner_kw = split_params(json.loads(task.overrides))
        problem = task.problem.build(**problem_kw)
        planner = make(task.planner, seed=task.seed, **planner_kw)
        result = planner.solve(problem, task.make_budget())
    except Exception as exc:  # recorded as a failed run, the sweep goes on
        tb = traceback.format_exception_only(type(exc), exc)[-1].strip()
        row.update(
            status="error",
            message=tb[:2000],
            feasible=False,
            cost=math.inf,
            violation=None,
            evaluations=None,
            iterations=None,
            wall_s=None,
            time_to_first_feasible_s=None,
            evaluations_to_first_feasible=None,
            path=None,
            trace=None,
        )
        return row
    row.update(
        status=result.status.value,
        message=result.message,
        feasible=bool(result.feasible),
        cost=float(result.cost),
        violation=float(result.violation),
        evaluations=int(result.evaluations),
        iterations=int(result.iterations),
        wall_s=float(result.wall_s),
        time_to_first_feasible_s=_json_float(result.time_to_first_feasible),
        evaluations_to_first_feasible=_json_float(result.evaluations_to_first_feasible),
        path=json.dumps(np.asarray(result.path, dtype=float).tolist()),
        trace=json.dumps([_trace_row(r) for r in np.asarray(result.trace, dtype=float).tolist()]),
    )
    return row


def _error_row(task: Task, message: str) -> dict[str, Any]:
    row = task.describe()
    row.update(status="error", message=message[:2000], feasible=False, cost=math.inf, host=None)
    return row


# ----------------------------------------------------------------------------------------
# executors


#: ``PR_SET_PDEATHSIG`` of ``<linux/prctl.h>``.
_PR_SET_PDEATHSIG = 1


def _kernel_parent_death_signal() -> bool:
    """Ask Linux to SIGKILL this process when its parent dies (``prctl(PR_SET_PDEATHSIG)``).

    Returns False where that is not available (other systems, no ``prctl`` in libc).
    """
    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        return libc.prctl(_PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0) == 0
    except (OSError, AttributeError):
        return False


def _watch_parent(parent_pid: int, poll_s: float) -> None:
    while os.getppid() == parent_pid:
        time.sleep(poll_s)
    os._exit(1)


def exit_with_parent(parent_pid: int, *, kernel_signal: bool = True, poll_s: float = 1.0) -> bool:
    """Make this worker process exit as soon as ``parent_pid`` is no longer its parent.

    A process whose parent dies (even by SIGKILL, which runs no clean-up) is given to
    another parent (init or a subreaper), so :func:`os.getppid` changes. Two mechanisms:

    * on Linux, ``prctl(PR_SET_PDEATHSIG, SIGKILL)``: the kernel kills this process
      when the *thread* that started it ends, even while it is busy in native code
      that holds the GIL. Only for a process started by a thread that lives as long
      as its parent process (``kernel_signal``);
    * everywhere, a daemon thread that checks :func:`os.getppid` every ``poll_s``
      seconds and calls :func:`os._exit` when it changed.

    Parameters
    ----------
    parent_pid : int
        The pid of the process that started this one (passed by it, not read here,
        so that a parent that died before this call is noticed).
    kernel_signal : bool
        Also use ``PR_SET_PDEATHSIG`` where available.
    poll_s : float
        Seconds between the watchdog's checks (> 0).

    Returns
    -------
    bool
        Whether the kernel signal is set (False: the watchdog thread alone).
    """
    kernel = _kernel_parent_death_signal() if kernel_signal else False
    if os.getppid() != parent_pid:  # the parent died before the signal was set
        os._exit(1)
    threading.Thread(target=_watch_parent, args=(parent_pid, float(poll_s)), name="uavplan-parent-watchdog", daemon=True).start()
    return kernel


def _init_pool_worker(parent_pid: int, kernel_signal: bool) -> None:
    exit_with_parent(parent_pid, kernel_signal=kernel_signal)


class LocalExecutor:
    """Worker processes on this machine (``ProcessPoolExecutor``, ``spawn`` context).

    Parameters
    ----------
    workers : int, optional
        Worker processes (default: the number of cores). Each runs one task at a time.

    Notes
    -----
    At most ``4 * workers`` tasks are in flight, so memory does not grow with the
    sweep. Workers exit within about a second of this process's death, however it
    dies (:func:`exit_with_parent`). A worker that dies (e.g. a segfault in a native
    library) breaks the pool: the pool is restarted and the tasks that were in flight
    are run again one at a time, so the task that kills its worker when run alone is
    recorded as an error row and the others get their real results.
    """

    name = "local"

    def __init__(self, workers: int | None = None) -> None:
        n = (os.cpu_count() or 1) if workers is None else workers
        if isinstance(n, bool) or not isinstance(n, int) or n < 1:
            raise ValueError(f"--workers: must be an integer >= 1, got {workers!r}")
        self.workers = n
        self.scheduler = None
        self._pool: cf.ProcessPoolExecutor | None = None

    def _new_pool(self) -> cf.ProcessPoolExecutor:
        # The pool starts its workers from the thread that submits (this one): the kernel's
        # parent-death signal follows that thread, so it is used from the main thread only.
        main = threading.current_thread() is threading.main_thread()
        return cf.ProcessPoolExecutor(
            max_workers=self.workers,
            mp_context=multiprocessing.get_context("spawn"),
            initializer=_init_pool_worker,
            initargs=(os.getpid(), main),
        )

    def describe(self) -> dict[str, Any]:
        """``executor``, ``workers`` and ``scheduler`` for the sweep record."""
        return {"executor": self.name, "workers": self.workers, "scheduler": None}

    def map_unordered(self, fn: Callable[[Task], dict], tasks: Sequence[Task]) -> Iterator[tuple[Task, dict]]:
        """Run ``fn`` on every task, yielding ``(task, row)`` as each finishes (each task exactly once)."""
        pending = list(reversed(tasks))
        suspects: list[Task] = []  # in flight when a worker died: rerun one at a time
        window = 4 * self.workers
        while pending or suspects:
            self._pool = self._new_pool()
            inflight: dict[cf.Future, Task] = {}
            broken: list[Task] = []
            alone = False
            try:
                while (pending or suspects or inflight) and not broken:
                    if suspects:
                        if not inflight:
                            t = suspects.pop()
                            inflight[self._pool.submit(fn, t)] = t
                            alone = True
                    else:
                        alone = False
                        while pending and len(inflight) < window:
                            t = pending.pop()
                            inflight[self._pool.submit(fn, t)] = t
                    done, _ = cf.wait(inflight, return_when=cf.FIRST_COMPLETED)
                    for fut in done:
                        t = inflight.pop(fut)
                        row = self._row(fut, t, broken)
                        if row is not None:
                            yield t, row
                if broken and inflight:  # the pool is gone: collect the other tasks in flight
                    cf.wait(inflight)
                    for fut, t in list(inflight.items()):
                        row = self._row(fut, t, broken)
                        if row is not None:
                            yield t, row
                    inflight.clear()
            finally:
                self.close()
            if alone and len(broken) == 1:
                yield broken[0], _error_row(broken[0], "worker process died while running this task")
            else:
                suspects.extend(broken)

    @staticmethod
    def _row(fut: cf.Future, task: Task, broken: list[Task]) -> dict | None:
        """The row of a finished future, or None (task appended to ``broken``) if the pool broke."""
        try:
            return fut.result()
        except cf.process.BrokenProcessPool:
            broken.append(task)
            return None
        except Exception as exc:  # pickling errors and the like
            return _error_row(task, f"{type(exc).__name__}: {exc}")

    def close(self) -> None:
        """Shut the pool down, cancelling tasks not yet started."""
        if self._pool is not None:
            self._pool.shutdown(wait=False, cancel_futures=True)
            self._pool = None


class DaskExecutor:
    """Tasks on a Dask distributed cluster.

    Parameters
    ----------
    workers : int, optional
        Worker processes of the ``LocalCluster`` started when no scheduler is given
        (default: the number of cores), one thread each.
    scheduler : str, optional
        Address of an existing scheduler, ``tcp://HOST:PORT``. Its workers must have
        this package installed; for wall-clock budgets they should run one thread each
        (``dask worker --nthreads 1``).
    host : str
        Interface of the ``LocalCluster`` (loopback by default).
    connect_timeout : float
        Seconds to wait for an existing scheduler.

    Raises
    ------
    ValueError
        If ``distributed`` is not installed (extra ``uavplan[dask]``) or the scheduler
        cannot be reached.

    Notes
    -----
    Tasks are submitted as plain functions (``client.submit(run_task, task)``) with a
    key derived from the task key, at most ``4 * nthreads`` at a time, and collected with
    ``distributed.as_completed``; scheduling, retries and worker loss are Dask's. A
    task whose workers keep dying (``KilledWorker``) is recorded as an error row. The
    workers of a ``LocalCluster`` exit with this process, however it dies
    (:class:`experiments.dask_worker.ExitWithParent`); those of a scheduler given by
    address are not this process's to end.
    """

    name = "dask"

    def __init__(
        self, workers: int | None = None, scheduler: str | None = None, *, host: str = "127.0.0.1", connect_timeout: float = 20.0
    ) -> None:
        try:
            from distributed import Client, LocalCluster
        except ImportError as exc:  # pragma: no cover - depends on the environment
            raise ValueError("--executor dask: the 'distributed' package is not installed (pip install 'uavplan[dask]')") from exc
        n = (os.cpu_count() or 1) if workers is None else workers
        if isinstance(n, bool) or not isinstance(n, int) or n < 1:
            raise ValueError(f"--workers: must be an integer >= 1, got {workers!r}")
        self.cluster = None
        self.scheduler = scheduler
        try:
            if scheduler:
                self.client = Client(scheduler, timeout=f"{float(connect_timeout)}s")
            else:
                self.cluster = LocalCluster(
                    n_workers=n, threads_per_worker=1, processes=True, host=host, dashboard_address=None
                )
                self.client = Client(self.cluster)
                from .dask_worker import ExitWithParent

                self.client.register_plugin(ExitWithParent(os.getpid()))
        except (OSError, TimeoutError) as exc:
            if self.cluster is not None:
                self.cluster.close()
            raise ValueError(f"--scheduler {scheduler}: cannot connect to the Dask scheduler ({exc})") from exc
        self.scheduler = self.client.scheduler.address
        threads = self.client.nthreads()
        self.threads_per_worker = sorted(set(threads.values()))
        self.workers = int(sum(threads.values())) or n

    def describe(self) -> dict[str, Any]:
        """``executor``, ``workers`` (total worker threads) and ``scheduler`` for the sweep record."""
        return {"executor": self.name, "workers": self.workers, "scheduler": self.scheduler}

    def map_unordered(self, fn: Callable[[Task], dict], tasks: Sequence[Task]) -> Iterator[tuple[Task, dict]]:
        """Run ``fn`` on every task on the cluster, yielding ``(task, row)`` as each finishes."""
        from distributed import as_completed

        pending = list(reversed(tasks))
        window = 4 * max(1, self.workers)
        by_key: dict[str, Task] = {}

        def submit(t: Task):
            k = "uavplan-" + hashlib.sha256(t.key.encode()).hexdigest()[:24]
            by_key[k] = t
            return self.client.submit(fn, t, key=k, pure=False)

        first = [submit(pending.pop()) for _ in range(min(window, len(pending)))]
        ac = as_completed(first)
        for fut in ac:
            t = by_key.pop(fut.key)
            try:
                row = fut.result()
            except Exception as exc:  # KilledWorker and the like
                row = _error_row(t, f"{type(exc).__name__}: {exc}")
            fut.release()
            yield t, row
            if pending:
                ac.add(submit(pending.pop()))

    def close(self) -> None:
        """Close the client and the cluster started for the run."""
        try:
            self.client.close()
        finally:
            if self.cluster is not None:
                self.cluster.close()
                self.cluster = None


def make_executor(kind: str, *, workers: int | None = None, scheduler: str | None = None):
    """An executor by name: ``"local"`` or ``"dask"``.

    Raises
    ------
    ValueError
        On an unknown kind, or ``scheduler`` with the local executor.
    """
    if kind == "local":
        if scheduler:
            raise ValueError("--scheduler: only with --executor dask")
        return LocalExecutor(workers)
    if kind == "dask":
        return DaskExecutor(workers, scheduler)
    raise ValueError(f"--executor: expected 'local' or 'dask', got {kind!r}")


# ----------------------------------------------------------------------------------------
# sweeps


def git_commit(path: str | os.PathLike[str] | None = None) -> str | None:
    """``git rev-parse HEAD`` of the repository holding ``path`` (this package by default),
    with ``-dirty`` appended when tracked files under it are modified; None without git."""
    where = Path(path) if path is not None else Path(__file__).resolve().parent
    try:
        head = subprocess.run(
            ["git", "rev-parse", "HEAD"], cwd=where, capture_output=True, text=True, timeout=10, check=True
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=no"], cwd=where, capture_output=True, text=True, timeout=20
        ).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return None
    return head + ("-dirty" if dirty else "") if head else None


def _versions() -> dict[str, str]:
    import importlib.metadata as md

    out = {"python": platform.python_version()}
    for dist in ("uavplan", "numpy", "scipy", "numba", "pandas", "matplotlib", "casadi", "control", "ompl", "distributed"):
        try:
            out[dist] = md.version(dist)
        except md.PackageNotFoundError:
            continue
    return out


def sweep_metadata(executor: Any, *, command: str = "", config: ExperimentConfig | None = None) -> dict[str, Any]:
    """What the store records about a sweep: versions, git commit, machine, cores, workers,
    executor, command line, configuration."""
    versions = _versions()
    info = {
        "package_version": versions.get("uavplan", "unknown"),
        "git_commit": git_commit(),
        "machine": f"{platform.platform()}; {platform.processor() or platform.machine()}",
        "hostname": socket.gethostname(),
        "python": platform.python_version(),
        "cores": os.cpu_count(),
        "command": command,
        "versions": versions,
    }
    info.update(executor.describe())
    if config is not None:
        info["config"] = config.to_dict()
    return info


@dataclass(frozen=True)
class SweepSummary:
    """What :func:`run_sweep` did.

    Attributes
    ----------
    sweep_id : int
    n_tasks : int
        Tasks of the configuration.
    n_skipped : int
        Already in the store before this sweep.
    n_run : int
        Run (and stored) now.
    n_failed : int
        Of those, rows with status ``"error"``.
    wall_s : float
    keys : tuple of str
        Every task key of the configuration.
    """

    sweep_id: int
    n_tasks: int
    n_skipped: int
    n_run: int
    n_failed: int
    wall_s: float
    keys: tuple[str, ...]


def run_sweep(
    config: ExperimentConfig,
    store: Any,
    executor: Any,
    *,
    command: str = "",
    progress: bool | None = None,
    retry_errors: bool = False,
    desc: str = "compare",
) -> SweepSummary:
    """Run every task of ``config`` not yet in ``store`` on ``executor``.

    Parameters
    ----------
    config : ExperimentConfig
    store : experiments.store.ResultsStore
        Rows are inserted one transaction each as tasks finish.
    executor : LocalExecutor or DaskExecutor
    command : str
        Command line recorded with the sweep.
    progress : bool or None
        Show a progress bar (tasks done, failures, time left) on standard error;
        None (default) shows it only when standard error is a terminal.
    retry_errors : bool
        Run again the tasks whose stored row has status ``"error"``.
    desc : str
        Label of the progress bar.

    Returns
    -------
    SweepSummary
    """
    from tqdm import tqdm

    tasks = build_tasks(config)
    keys = tuple(t.key for t in tasks)
    store.add_problems(p.record() for p in config.problems)
    if retry_errors:
        frame = store.frame(keys)
        store.delete(frame.loc[frame["status"] == "error", "key"])
    done = store.done_keys()
    todo = [t for t in tasks if t.key not in done]
    info = sweep_metadata(executor, command=command, config=config)
    info.update(n_tasks=len(tasks), n_skipped=len(tasks) - len(todo))
    sweep_id = store.start_sweep(info)
    t0 = time.perf_counter()
    n_run = n_failed = 0
    disable = None if progress is None else not progress
    if progress is None and not sys.stderr.isatty():
        disable = True
    bar = tqdm(total=len(todo), desc=desc, unit="run", disable=disable, file=sys.stderr, dynamic_ncols=True)
    bar.set_postfix(failed=0, refresh=False)
    try:
        for _task, row in executor.map_unordered(run_task, todo):
            store.insert(row, sweep_id=sweep_id)
            n_run += 1
            if row.get("status") == "error":
                n_failed += 1
                bar.set_postfix(failed=n_failed, refresh=False)
            bar.update(1)
    finally:
        bar.close()
        store.finish_sweep(sweep_id, wall_s=time.perf_counter() - t0, n_run=n_run, n_failed=n_failed)
    return SweepSummary(sweep_id, len(tasks), len(tasks) - len(todo), n_run, n_failed, time.perf_counter() - t0, keys)
