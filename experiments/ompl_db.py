"""A sweep as OMPL's benchmark database, for Planner Arena.

:func:`write_ompl_db` writes runs (the frame of :meth:`experiments.store.ResultsStore.frame`,
the same rows as ``runs.csv``) into an SQLite file with the schema that OMPL's
``ompl_benchmark_statistics.py`` creates from benchmark logs, so Planner Arena
(plannerarena.org, ``plannerarena`` on PyPI) opens it as it opens OMPL's own results:

``experiments``
    One row per (problem, budget): ``name`` is the problem id (Planner Arena's problem
    menu), then OMPL's ``totaltime, timelimit, memorylimit, runcount, version, hostname,
    cpuinfo, date, seed, setup``, then two experiment parameters ``budget_kind`` and
    ``budget`` (Planner Arena offers them as problem parameters, as it does for
    ``Benchmark::addExperimentParameter``). ``timelimit`` is the budget in seconds for
    wall-clock budgets; for evaluation budgets, which have no time limit, it is the
    longest run time of the experiment. ``memorylimit`` is 0 (none). ``seed`` is the
    sweep's root seed, ``setup`` the problem's scenario TOML when known.
``plannerConfigs``
    ``(id, name, settings)``: OMPL planners run through the adapter (``ompl:RRTstar``)
    are named as OMPL names them, ``geometric_RRTstar``; the project's planners keep
    their names (``pso``, ``pso+nlp``). ``settings`` lists the planner parameters
    ``key = value;`` as OMPL does; one config per distinct (name, settings).
``runs``
    ``id, experimentid, plannerid`` and the run properties, under OMPL's column names
    (a log's ``best cost REAL`` becomes column ``best_cost``; Planner Arena shows it as
    "best cost"): ``time`` (s), ``solved``, ``status`` (enum), ``best_cost``,
    ``solution_length``, ``solution_segments`` (NULL without a feasible path, as OMPL
    writes ``inf``), then ours: ``violation``, ``evaluations``, ``iterations``,
    ``time_to_first_feasible``, ``evaluations_to_first_feasible``, ``seed`` and
    ``repetition``. Every column is numeric, as Planner Arena plots every column.
``progress``
    ``(runid, time)`` and ``best_cost``, ``evaluations``: the anytime trace of each run,
    one row per distinct trace time (the last row at a repeated time, the best cost
    there); ``best_cost`` is NULL before the first feasible path.
``enums``
    ``status``: OMPL's ``PlannerStatus`` values 0-9 with their descriptions. A run with
    a feasible path is "Exact solution", a run without one "Timeout" (the planner found
    none within its budget), "Abort" if the solver failed without a feasible path,
    "Crash" if the planner raised.

The file is written to a temporary file beside ``path`` and renamed into place, so a
reader never sees a half-written database; an existing file is replaced.
"""

from __future__ import annotations

import argparse
import enum
import json
import math
import os
import sqlite3
import tempfile
from pathlib import Path
from typing import Any, Iterable

import numpy as np
import pandas as pd

from .store import ResultsStore, parse_path, parse_trace

__all__ = [
    "OmplStatus",
    "STATUS_DESCRIPTIONS",
    "RUN_PROPERTIES",
    "PROGRESS_PROPERTIES",
    "ompl_planner_name",
    "ompl_status",
    "write_ompl_db",
    "export_store",
    "ompl_db_path",
    "check_db_path",
    "progress_rows",
    "table_columns",
]


class OmplStatus(enum.IntEnum):
    """OMPL's ``ompl::base::PlannerStatus::StatusType`` (the ``status`` enum of the database)."""

    UNKNOWN = 0
    INVALID_START = 1
    INVALID_GOAL = 2
    UNRECOGNIZED_GOAL_TYPE = 3
    TIMEOUT = 4
    APPROXIMATE_SOLUTION = 5
    EXACT_SOLUTION = 6
    CRASH = 7
    ABORT = 8
    INFEASIBLE = 9


#: Descriptions of :class:`OmplStatus` values, in order (``PlannerStatus::asString``).
STATUS_DESCRIPTIONS: tuple[str, ...] = (
    "Unknown status",
    "Invalid start",
    "Invalid goal",
    "Unrecognized goal type",
    "Timeout",
    "Approximate solution",
    "Exact solution",
    "Crash",
    "Abort",
    "Infeasible",
)

#: Columns of ``runs`` after ``id, experimentid, plannerid``, with their OMPL types.
RUN_PROPERTIES: tuple[tuple[str, str], ...] = (
    ("time", "REAL"),
    ("solved", "BOOLEAN"),
    ("status", "ENUM"),
    ("best_cost", "REAL"),
    ("solution_length", "REAL"),
    ("solution_segments", "INTEGER"),
    ("violation", "REAL"),
    ("evaluations", "INTEGER"),
    ("iterations", "INTEGER"),
    ("time_to_first_feasible", "REAL"),
    ("evaluations_to_first_feasible", "INTEGER"),
    ("seed", "INTEGER"),
    ("repetition", "INTEGER"),
)

#: Columns of ``progress`` after ``runid, time``.
PROGRESS_PROPERTIES: tuple[tuple[str, str], ...] = (("best_cost", "REAL"), ("evaluations", "INTEGER"))

_SCHEMA = """
CREATE TABLE experiments (id INTEGER PRIMARY KEY AUTOINCREMENT, name VARCHAR(512), totaltime REAL,
    timelimit REAL, memorylimit REAL, runcount INTEGER, version VARCHAR(128), hostname VARCHAR(1024),
    cpuinfo TEXT, date DATETIME, seed VARCHAR(24), setup TEXT, budget_kind VARCHAR(16), budget REAL);
CREATE TABLE plannerConfigs (id INTEGER PRIMARY KEY AUTOINCREMENT, name VARCHAR(512) NOT NULL, settings TEXT);
CREATE TABLE enums (name VARCHAR(512), value INTEGER, description TEXT, PRIMARY KEY (name, value));
CREATE TABLE runs (id INTEGER PRIMARY KEY AUTOINCREMENT, experimentid INTEGER, plannerid INTEGER, {runs},
    FOREIGN KEY (experimentid) REFERENCES experiments(id) ON DELETE CASCADE,
    FOREIGN KEY (plannerid) REFERENCES plannerConfigs(id) ON DELETE CASCADE);
CREATE TABLE progress (runid INTEGER, time REAL, {progress}, PRIMARY KEY (runid, time),
    FOREIGN KEY (runid) REFERENCES runs(id) ON DELETE CASCADE);
"""

# The two views ompl_benchmark_statistics.py computes after reading logs (best config
# per experiment and overall: highest success, then lowest mean time).
_VIEWS = """
CREATE VIEW bestPlannerConfigsPerExperiment AS
    SELECT plannerid, experimentid, MIN(avg_solved) AS avg_solved, avg_total_time FROM (
        SELECT plannerid, plannerName, experimentid, AVG(solved) AS avg_solved, AVG(total_time) AS avg_total_time
        FROM (SELECT plannerid, plannerConfigs.name AS plannerName, experimentid, solved, time AS total_time
              FROM plannerConfigs INNER JOIN experiments INNER JOIN runs
              ON plannerConfigs.id = runs.plannerid AND experiments.id = runs.experimentid)
        GROUP BY plannerid, experimentid)
    GROUP BY plannerName, experimentid ORDER BY avg_solved DESC, avg_total_time ASC;
CREATE VIEW bestPlannerConfigs AS
    SELECT plannerid, MIN(avg_solved) AS avg_solved, avg_total_time FROM (
        SELECT plannerid, plannerName, AVG(solved) AS avg_solved, AVG(total_time) AS avg_total_time
        FROM (SELECT plannerid, plannerConfigs.name AS plannerName, experimentid, solved, time AS total_time
              FROM plannerConfigs INNER JOIN experiments INNER JOIN runs
              ON plannerConfigs.id = runs.plannerid AND experiments.id = runs.experimentid)
        GROUP BY plannerid)
    GROUP BY plannerName ORDER BY avg_solved DESC, avg_total_time ASC;
"""


def ompl_planner_name(planner: str) -> str:
    """The ``plannerConfigs.name`` of a planner: ``ompl:RRTstar`` -> ``geometric_RRTstar``,
    the project's own planners unchanged."""
    head, sep, rest = planner.partition(":")
    return f"geometric_{rest}" if sep and head == "ompl" and rest else planner


def ompl_status(status: str | None, feasible: bool) -> OmplStatus:
    """The OMPL status of a run from its stored ``status`` and ``feasible``."""
    if feasible:
        return OmplStatus.EXACT_SOLUTION
    if status == "error":
        return OmplStatus.CRASH
    if status == "solver_failed":
        return OmplStatus.ABORT
    return OmplStatus.TIMEOUT


def _finite(v: Any) -> float | None:
    try:
        f = float(v)
    except (TypeError, ValueError):
        return None
    return f if math.isfinite(f) else None


def _int(v: Any) -> int | None:
    f = _finite(v)
    return None if f is None else int(round(f))


def _settings(params: Any) -> str:
    if params is None or (isinstance(params, float) and math.isnan(params)) or params == "":
        return ""
    values = json.loads(params) if isinstance(params, str) else dict(params)
    return "".join(f"{k} = {json.dumps(values[k]) if not isinstance(values[k], str) else values[k]};" for k in sorted(values))


def _path_length(text: Any) -> tuple[float | None, int | None]:
    path = parse_path(text if isinstance(text, str) else None)
    if path.shape[0] < 2:
        return None, None
    return float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum()), int(path.shape[0] - 1)


def _run_values(row: pd.Series) -> list[Any]:
    feasible = bool(row["feasible"])
    length, segments = _path_length(row.get("path")) if feasible else (None, None)
    return [
        _finite(row.get("wall_s")),
        int(feasible),
        int(ompl_status(row.get("status"), feasible)),
        _finite(row.get("cost")) if feasible else None,
        length,
        segments,
        _finite(row.get("violation")),
        _int(row.get("evaluations")),
        _int(row.get("iterations")),
        _finite(row.get("time_to_first_feasible_s")),
        _int(row.get("evaluations_to_first_feasible")),
        _int(row.get("seed")),
        _int(row.get("repetition")),
    ]


def progress_rows(trace_text: Any) -> list[tuple[float, float | None, int | None]]:
    """``(time, best_cost, evaluations)`` progress rows of one stored trace: one per
    distinct time (the last row at a repeated time), ``None`` for an infinite cost."""
    tr = parse_trace(trace_text if isinstance(trace_text, str) else None)
    last: dict[float, tuple[float, float | None, int | None]] = {}
    for t, e, c in tr:
        if math.isfinite(t):
            last[float(t)] = (float(t), _finite(c), _int(e))
    return [last[t] for t in sorted(last)]


def _sweep_info(sweeps: pd.DataFrame | None, sweep_id: Any) -> dict[str, Any]:
    if sweeps is None or not len(sweeps):
        return {}
    match = sweeps[sweeps["id"] == sweep_id] if sweep_id is not None else sweeps.iloc[0:0]
    return (match if len(match) else sweeps).iloc[0].to_dict()


def _version(info: dict[str, Any]) -> str:
    v = info.get("package_version")
    if not v:
        from importlib.metadata import PackageNotFoundError, version

        try:
            v = version("uavplan")
        except PackageNotFoundError:
            v = "0.0.0"
    return f"uavplan {v}"


def _experiment_values(g: pd.DataFrame, info: dict[str, Any], setup: str | None) -> list[Any]:
    first = g.iloc[0]
    wall = pd.to_numeric(g["wall_s"], errors="coerce")
    kind, budget = str(first["budget_kind"]), float(first["budget"])
    longest = float(wall.max()) if wall.notna().any() else 0.0
    cpu = ", ".join(f"{info[k]}{suffix}" for k, suffix in (("machine", ""), ("cores", " cores")) if info.get(k) is not None)
    return [
        str(first["problem"]),
        float(wall.fillna(0.0).sum()),
        budget if kind == "seconds" else longest,
        0.0,
        int(g.groupby("planner").size().max()),
        _version(info),
        info.get("hostname") or (first.get("host") if isinstance(first.get("host"), str) else None),
        cpu or None,
        info.get("started_at") or first.get("finished_at"),
        str(int(first["root_seed"])) if _finite(first.get("root_seed")) is not None else "0",
        setup if setup is not None else str(first.get("scenario", "")),
        kind,
        budget,
    ]


def _columns(props: tuple[tuple[str, str], ...]) -> str:
    return ", ".join(f"{n} {t}" for n, t in props)


def _fill(con: sqlite3.Connection, runs: pd.DataFrame, problems: pd.DataFrame | None,
          sweeps: pd.DataFrame | None) -> None:
    con.executescript(_SCHEMA.format(runs=_columns(RUN_PROPERTIES), progress=_columns(PROGRESS_PROPERTIES)))
    con.executescript(_VIEWS)
    con.executemany("INSERT INTO enums VALUES (?, ?, ?)", [("status", i, d) for i, d in enumerate(STATUS_DESCRIPTIONS)])
    setups = {} if problems is None or not len(problems) else dict(zip(problems["problem"], problems["scenario_toml"]))
    configs: dict[tuple[str, str], int] = {}
    run_sql = (f"INSERT INTO runs (experimentid, plannerid, {', '.join(n for n, _ in RUN_PROPERTIES)}) "
               f"VALUES ({', '.join('?' * (len(RUN_PROPERTIES) + 2))})")
    prog_sql = f"INSERT INTO progress VALUES ({', '.join('?' * (len(PROGRESS_PROPERTIES) + 2))})"
    for (_, _, _), g in runs.groupby(["problem", "budget_kind", "budget"], sort=True):
        info = _sweep_info(sweeps, g.iloc[0].get("sweep_id"))
        values = _experiment_values(g, info, setups.get(g.iloc[0]["problem"]))
        exp_id = con.execute(f"INSERT INTO experiments VALUES (NULL, {', '.join('?' * len(values))})", values).lastrowid
        for _, row in g.iterrows():
            cfg = (ompl_planner_name(str(row["planner"])), _settings(row.get("params")))
            if cfg not in configs:
                configs[cfg] = con.execute("INSERT INTO plannerConfigs VALUES (NULL, ?, ?)", cfg).lastrowid
            run_id = con.execute(run_sql, [exp_id, configs[cfg], *_run_values(row)]).lastrowid
            con.executemany(prog_sql, [(run_id, *p) for p in progress_rows(row.get("trace"))])


def write_ompl_db(path: str | os.PathLike[str], runs: pd.DataFrame, *, problems: pd.DataFrame | None = None,
                  sweeps: pd.DataFrame | None = None) -> Path:
    """Write runs as an OMPL benchmark database (see the module docstring), atomically.

    Parameters
    ----------
    path : path-like
        The database file; an existing file is replaced, missing directories are created.
    runs : DataFrame
        Runs with the columns of :data:`experiments.store.RUN_COLUMNS` (the store's
        frame or ``runs.csv``).
    problems : DataFrame, optional
        The store's ``problems`` table (``problem``, ``scenario_toml``): each
        experiment's ``setup``.
    sweeps : DataFrame, optional
        The store's ``sweeps`` table: version, hostname, machine, cores and date of the
        sweep that ran each experiment's first run.

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    ValueError
        If ``path`` is a directory or lies under a file.
    """
    path = check_db_path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        con = sqlite3.connect(tmp)
        try:
            with con:
                _fill(con, runs, problems, sweeps)
        finally:
            con.close()
        os.chmod(tmp, 0o644)  # mkstemp creates 0600; a database is meant to be shared
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def export_store(store_path: str | os.PathLike[str], path: str | os.PathLike[str],
                 keys: Iterable[str] | None = None) -> Path:
    """Write the runs of a results store (all, or those with ``keys``) as an OMPL database.

    This is the call of ``uavplan compare --ompl-db FILE``: the same runs as ``runs.csv``.
    """
    with ResultsStore(store_path) as store:
        return write_ompl_db(path, store.frame(keys), problems=store.problems(), sweeps=store.sweeps())


def check_db_path(path: str | os.PathLike[str]) -> Path:
    """``path`` as a Path unless it is a directory or lies under a file (ValueError, one line).
    Missing directories are created when the database is written."""
    p = Path(path)
    if p.is_dir():
        raise ValueError(f"--ompl-db {p}: is a directory")
    for parent in p.parents:
        if parent.exists():
            if not parent.is_dir():
                raise ValueError(f"--ompl-db {p}: {parent} is not a directory")
            break
    return p


def ompl_db_path(text: str) -> Path:
    """argparse type of ``--ompl-db``: a file path that is not a directory (checked before the sweep)."""
    try:
        return check_db_path(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc).split(": ", 1)[1]) from None


def table_columns(con: sqlite3.Connection, table: str) -> list[str]:
    """Column names of ``table`` in order (``PRAGMA table_info``)."""
    return [r[1] for r in con.execute(f"PRAGMA table_info({table})")]

