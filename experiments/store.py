"""The results store: one SQLite file that loses no finished run.

A sweep writes one row per finished task into ``runs`` (one transaction per row, as
the task finishes), so a sweep killed at any moment keeps every run that finished,
and the same sweep run again skips them (the primary key is the task key). The
``sweeps`` table records, for every invocation, the package version, git commit,
machine, cores, workers, executor and command line; ``problems`` keeps the exact
scenario text of every problem so that reports can redraw worlds from the store
alone (reports read stored results, never live objects).

SQLite is in the standard library, safe against a killed writer (a transaction is
either committed or absent) and readable by any tool; :meth:`ResultsStore.export_csv`
writes ``runs.csv`` atomically.

Non-finite numbers: SQLite stores ``inf`` as a REAL, so a cost of ``inf`` (no feasible
path) reads back as ``inf``; in the JSON columns (``path``, ``trace``, ``params``)
``inf`` is written as ``null`` and read back as ``inf`` by :func:`parse_trace`.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import sqlite3
import time
from pathlib import Path
from typing import Any, Iterable, Iterator, Mapping

import numpy as np
import pandas as pd

from .io import OutputError, write_csv

__all__ = ["ResultsStore", "RUN_COLUMNS", "parse_trace", "parse_path", "SCHEMA_VERSION"]

SCHEMA_VERSION = 1

#: Columns of the ``runs`` table (and of ``runs.csv``), in order, with their SQL types.
RUN_COLUMNS: tuple[tuple[str, str], ...] = (
    ("key", "TEXT PRIMARY KEY"),
    ("sweep_id", "INTEGER"),
    ("problem", "TEXT"),
    ("scenario", "TEXT"),
    ("scenario_seed", "INTEGER"),
    ("scenario_digest", "TEXT"),
    ("uav", "INTEGER"),
    ("planner", "TEXT"),
    ("params", "TEXT"),
    ("budget_kind", "TEXT"),
    ("budget", "REAL"),
    ("budget_index", "INTEGER"),
    ("repetition", "INTEGER"),
    ("root_seed", "INTEGER"),
    ("seed", "INTEGER"),
    ("status", "TEXT"),
    ("message", "TEXT"),
    ("feasible", "INTEGER"),
    ("cost", "REAL"),
    ("violation", "REAL"),
    ("evaluations", "INTEGER"),
    ("iterations", "INTEGER"),
    ("wall_s", "REAL"),
    ("time_to_first_feasible_s", "REAL"),
    ("evaluations_to_first_feasible", "REAL"),
    ("host", "TEXT"),
    ("finished_at", "TEXT"),
    ("path", "TEXT"),
    ("trace", "TEXT"),
)

_RUN_NAMES = tuple(c for c, _ in RUN_COLUMNS)

_SWEEP_COLUMNS: tuple[tuple[str, str], ...] = (
    ("id", "INTEGER PRIMARY KEY AUTOINCREMENT"),
    ("started_at", "TEXT"),
    ("finished_at", "TEXT"),
    ("wall_s", "REAL"),
    ("package_version", "TEXT"),
    ("git_commit", "TEXT"),
    ("machine", "TEXT"),
    ("hostname", "TEXT"),
    ("python", "TEXT"),
    ("cores", "INTEGER"),
    ("workers", "INTEGER"),
    ("executor", "TEXT"),
    ("scheduler", "TEXT"),
    ("command", "TEXT"),
    ("config", "TEXT"),
    ("n_tasks", "INTEGER"),
    ("n_skipped", "INTEGER"),
    ("n_run", "INTEGER"),
    ("n_failed", "INTEGER"),
    ("versions", "TEXT"),
)

_SWEEP_NAMES = tuple(c for c, _ in _SWEEP_COLUMNS)


def _iso_now() -> str:
    return time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())


def parse_trace(text: str | None) -> np.ndarray:
    """A stored trace (JSON rows ``[elapsed_s, evaluations, best_cost]``, ``null`` = inf).

    Parameters
    ----------
    text : str or None
        The ``trace`` column of a run.

    Returns
    -------
    ndarray, shape (T, 3)
        ``inf`` where the JSON had ``null``; an empty (0, 3) array for missing text.
    """
    if text is None or (isinstance(text, float) and math.isnan(text)) or text == "":
        return np.zeros((0, 3))
    rows = json.loads(text)
    if isinstance(rows, dict):
        rows = rows.get("rows", [])
    arr = np.array([[math.inf if v is None else float(v) for v in r] for r in rows], dtype=float).reshape(-1, 3)
    return arr


def parse_path(text: str | None) -> np.ndarray:
    """A stored path (JSON list of ``[x, y, z]``) as an array of shape (K, 3)."""
    if text is None or (isinstance(text, float) and math.isnan(text)) or text == "":
        return np.zeros((0, 3))
    return np.array(json.loads(text), dtype=float).reshape(-1, 3)


class ResultsStore:
    """The SQLite results store of a sweep directory.

    Parameters
    ----------
    path : path-like
        The database file (created with its tables if absent).

    Notes
    -----
    One connection per instance, used from one thread (the sweep's parent process);
    workers never touch the store. WAL journalling lets other processes (a test, a
    second reader) read while a sweep writes.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> with ResultsStore(d / "store.sqlite") as store:
    ...     store.count()
    0
    """

    def __init__(self, path: str | os.PathLike[str]) -> None:
        self.path = Path(path)
        if self.path.exists() and self.path.is_dir():
            raise ValueError(f"results store {self.path}: is a directory")
        self.path.parent.mkdir(parents=True, exist_ok=True)
        try:
            self._con = sqlite3.connect(str(self.path), timeout=30.0)
            self._con.execute("PRAGMA journal_mode=WAL")
            self._con.execute("PRAGMA synchronous=NORMAL")
            self._create()
        except sqlite3.OperationalError as exc:  # cannot open or write: a read-only folder, a full disk
            raise OutputError(f"cannot write {self.path}: {exc}") from exc
        except sqlite3.DatabaseError as exc:
            raise ValueError(f"results store {self.path}: not a usable SQLite database ({exc})") from exc

    @contextlib.contextmanager
    def _transaction(self) -> Iterator[sqlite3.Connection]:
        """One committed transaction; a failure to write is an :class:`experiments.io.OutputError`."""
        try:
            with self._con:
                yield self._con
        except sqlite3.OperationalError as exc:
            raise OutputError(f"cannot write {self.path}: {exc}") from exc

    # -- schema -------------------------------------------------------------------------
    def _create(self) -> None:
        with self._transaction():
            self._con.execute(
                "CREATE TABLE IF NOT EXISTS runs (" + ", ".join(f"{c} {t}" for c, t in RUN_COLUMNS) + ")"
            )
            self._con.execute(
                "CREATE TABLE IF NOT EXISTS sweeps (" + ", ".join(f"{c} {t}" for c, t in _SWEEP_COLUMNS) + ")"
            )
            self._con.execute(
                "CREATE TABLE IF NOT EXISTS problems (problem TEXT, scenario_digest TEXT, scenario TEXT, "
                "scenario_seed INTEGER, uav INTEGER, scenario_toml TEXT, PRIMARY KEY (problem, scenario_digest))"
            )
            self._con.execute("CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT)")
            self._con.execute(
                "INSERT OR IGNORE INTO meta (key, value) VALUES ('schema_version', ?)", (str(SCHEMA_VERSION),)
            )

    # -- context manager ----------------------------------------------------------------
    def close(self) -> None:
        """Close the connection (idempotent)."""
        con = getattr(self, "_con", None)
        if con is not None:
            con.close()
            self._con = None  # type: ignore[assignment]

    def __enter__(self) -> "ResultsStore":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- problems -----------------------------------------------------------------------
    def add_problems(self, problems: Iterable[Mapping[str, Any]]) -> None:
        """Record problems (``problem, scenario_digest, scenario, scenario_seed, uav, scenario_toml``)."""
        rows = [
            (p["problem"], p["scenario_digest"], p["scenario"], p.get("scenario_seed"), p["uav"], p["scenario_toml"])
            for p in problems
        ]
        with self._transaction():
            self._con.executemany("INSERT OR IGNORE INTO problems VALUES (?, ?, ?, ?, ?, ?)", rows)

    def problems(self) -> pd.DataFrame:
        """Every recorded problem, one row each."""
        return pd.read_sql_query("SELECT * FROM problems ORDER BY problem", self._con)

    # -- runs ---------------------------------------------------------------------------
    def done_keys(self) -> set[str]:
        """Task keys of every finished run in the store."""
        return {k for (k,) in self._con.execute("SELECT key FROM runs")}

    def insert(self, row: Mapping[str, Any], *, sweep_id: int | None = None) -> bool:
        """Insert one finished run in its own transaction.

        Parameters
        ----------
        row : Mapping
            A run row with (at least) the ``key`` column; other columns of
            :data:`RUN_COLUMNS` default to NULL. Unknown keys raise.
        sweep_id : int, optional
            The sweep that produced it (overrides ``row['sweep_id']``).

        Returns
        -------
        bool
            True if inserted, False if a run with that key was already stored (the
            store keeps exactly one row per task).

        Raises
        ------
        ValueError
            On a missing key or unknown columns.
        """
        if "key" not in row or not row["key"]:
            raise ValueError("ResultsStore.insert: the row has no 'key'")
        unknown = sorted(set(row) - set(_RUN_NAMES))
        if unknown:
            raise ValueError(f"ResultsStore.insert: unknown columns {unknown}")
        values = dict(row)
        if sweep_id is not None:
            values["sweep_id"] = sweep_id
        values.setdefault("finished_at", _iso_now())
        args = [_sql_value(values.get(c)) for c in _RUN_NAMES]
        with self._transaction():
            cur = self._con.execute(
                f"INSERT OR IGNORE INTO runs ({', '.join(_RUN_NAMES)}) VALUES ({', '.join('?' * len(_RUN_NAMES))})",
                args,
            )
        return cur.rowcount == 1

    def delete(self, keys: Iterable[str]) -> int:
        """Delete runs by key (e.g. to retry failed ones); returns how many were deleted."""
        keys = list(keys)
        with self._transaction():
            cur = self._con.executemany("DELETE FROM runs WHERE key = ?", [(k,) for k in keys])
        return cur.rowcount if keys else 0

    def count(self) -> int:
        """Number of stored runs."""
        return int(self._con.execute("SELECT COUNT(*) FROM runs").fetchone()[0])

    def frame(self, keys: Iterable[str] | None = None) -> pd.DataFrame:
        """The runs as a DataFrame (all of them, or those with the given keys).

        ``feasible`` is boolean, ``cost`` is ``inf`` for runs without a feasible path.
        """
        df = pd.read_sql_query(f"SELECT {', '.join(_RUN_NAMES)} FROM runs ORDER BY rowid", self._con)
        if keys is not None:
            wanted = set(keys)
            df = df[df["key"].isin(wanted)].reset_index(drop=True)
        if len(df):
            df["feasible"] = df["feasible"].fillna(0).astype(int).astype(bool)
            df["cost"] = df["cost"].astype(float).fillna(math.inf)
        else:
            df["feasible"] = df["feasible"].astype(bool)
        return df

    def export_csv(self, path: str | os.PathLike[str], keys: Iterable[str] | None = None) -> Path:
        """Write the runs to a CSV file atomically (``inf`` written as ``inf``)."""
        return write_csv(path, self.frame(keys))

    # -- sweeps -------------------------------------------------------------------------
    def start_sweep(self, info: Mapping[str, Any]) -> int:
        """Record the start of a sweep and return its id.

        Parameters
        ----------
        info : Mapping
            Any of the ``sweeps`` columns (``package_version, git_commit, machine, ...``);
            dictionaries and lists are stored as JSON.
        """
        values = {k: v for k, v in info.items() if k in _SWEEP_NAMES and k != "id"}
        unknown = sorted(set(info) - set(_SWEEP_NAMES))
        if unknown:
            raise ValueError(f"ResultsStore.start_sweep: unknown fields {unknown}")
        values.setdefault("started_at", _iso_now())
        cols = list(values)
        with self._transaction():
            cur = self._con.execute(
                f"INSERT INTO sweeps ({', '.join(cols)}) VALUES ({', '.join('?' * len(cols))})",
                [_sql_value(values[c]) for c in cols],
            )
        return int(cur.lastrowid)

    def finish_sweep(self, sweep_id: int, **fields: Any) -> None:
        """Record the end of a sweep (``finished_at`` plus any given ``sweeps`` columns)."""
        fields.setdefault("finished_at", _iso_now())
        unknown = sorted(set(fields) - set(_SWEEP_NAMES))
        if unknown:
            raise ValueError(f"ResultsStore.finish_sweep: unknown fields {unknown}")
        sets = ", ".join(f"{k} = ?" for k in fields)
        with self._transaction():
            self._con.execute(f"UPDATE sweeps SET {sets} WHERE id = ?", [*map(_sql_value, fields.values()), sweep_id])

    def sweeps(self) -> pd.DataFrame:
        """Every recorded sweep, oldest first."""
        return pd.read_sql_query("SELECT * FROM sweeps ORDER BY id", self._con)


def _sql_value(v: Any) -> Any:
    if v is None:
        return None
    if isinstance(v, (bool, np.bool_)):
        return int(v)
    if isinstance(v, (np.integer,)):
        return int(v)
    if isinstance(v, (np.floating,)):
        return float(v)
    if isinstance(v, (dict, list, tuple)):
        return json.dumps(v, sort_keys=True, default=str)
    if isinstance(v, float) and math.isnan(v):
        return None
    return v

