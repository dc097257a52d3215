"""The SQLite results store: one row per task, atomic inserts, CSV export, sweep records."""

from __future__ import annotations

import json
import math
import sqlite3

import numpy as np
import pandas as pd
import pytest

from experiments.store import RUN_COLUMNS, ResultsStore, parse_path, parse_trace


def row(key: str, cost: float = 10.0, feasible: bool = True, **kw) -> dict:
    r = {
        "key": key,
        "problem": "p0",
        "planner": "pso",
        "budget_kind": "evaluations",
        "budget": 100.0,
        "repetition": 0,
        "root_seed": 0,
        "seed": 7,
        "status": "budget_exhausted" if feasible else "no_feasible_found",
        "feasible": feasible,
        "cost": cost,
        "evaluations": 100,
        "wall_s": 0.01,
        "trace": json.dumps([[0.0, 10, None], [0.005, 50, cost if math.isfinite(cost) else None]]),
        "path": json.dumps([[0, 0, 0], [1, 1, 1]]),
    }
    r.update(kw)
    return r


def test_insert_is_once_per_key(tmp_path):
    with ResultsStore(tmp_path / "s.sqlite") as st:
        assert st.insert(row("a")) is True
        assert st.insert(row("a", cost=5.0)) is False  # a task is stored exactly once
        assert st.insert(row("b", cost=math.inf, feasible=False)) is True
        assert st.count() == 2
        assert st.done_keys() == {"a", "b"}
        f = st.frame()
        assert list(f.columns) == [c for c, _ in RUN_COLUMNS]
        assert f.loc[f["key"] == "a", "cost"].item() == 10.0  # the first row won
        assert f.loc[f["key"] == "b", "cost"].item() == math.inf
        assert f["feasible"].dtype == bool and f["feasible"].tolist() == [True, False]


def test_rows_survive_reopening_and_csv_roundtrip(tmp_path):
    p = tmp_path / "s.sqlite"
    with ResultsStore(p) as st:
        st.insert(row("a"))
        st.insert(row("b", cost=math.inf, feasible=False))
    with ResultsStore(p) as st:
        assert st.done_keys() == {"a", "b"}
        st.export_csv(tmp_path / "runs.csv")
    back = pd.read_csv(tmp_path / "runs.csv")
    assert back["cost"].tolist() == [10.0, math.inf]
    tr = parse_trace(back.loc[1, "trace"])
    assert tr.shape == (2, 3) and np.isinf(tr[:, 2]).all()
    np.testing.assert_array_equal(parse_path(back.loc[0, "path"]), [[0, 0, 0], [1, 1, 1]])


def test_unknown_column_and_missing_key_raise(tmp_path):
    with ResultsStore(tmp_path / "s.sqlite") as st:
        with pytest.raises(ValueError, match="unknown columns"):
            st.insert({**row("a"), "colour": "red"})
        with pytest.raises(ValueError, match="no 'key'"):
            st.insert({"cost": 1.0})
        assert st.count() == 0


def test_sweeps_record_metadata(tmp_path):
    with ResultsStore(tmp_path / "s.sqlite") as st:
        sid = st.start_sweep({"package_version": "0.1.0", "git_commit": "abc", "cores": 2, "workers": 2,
                              "executor": "local", "command": "uavplan compare", "versions": {"numpy": "2"}})
        st.insert(row("a"), sweep_id=sid)
        st.finish_sweep(sid, n_run=1, n_failed=0, wall_s=0.5)
        sw = st.sweeps()
        assert sw.loc[0, "git_commit"] == "abc" and sw.loc[0, "n_run"] == 1 and sw.loc[0, "finished_at"]
        assert json.loads(sw.loc[0, "versions"]) == {"numpy": "2"}
        assert st.frame()["sweep_id"].tolist() == [sid]
        with pytest.raises(ValueError, match="unknown fields"):
            st.start_sweep({"favourite": 1})


def test_delete_for_retry(tmp_path):
    with ResultsStore(tmp_path / "s.sqlite") as st:
        st.insert(row("a"))
        st.insert(row("b", status="error"))
        assert st.delete(["b"]) == 1
        assert st.done_keys() == {"a"}


def test_not_a_database(tmp_path):
    bad = tmp_path / "s.sqlite"
    bad.write_bytes(b"this is not sqlite at all" * 100)
    with pytest.raises(ValueError, match="not a usable SQLite database"):
        ResultsStore(bad)


def test_committed_rows_visible_to_another_connection(tmp_path):
    """What the kill-and-resume test relies on: every insert is its own committed transaction."""
    p = tmp_path / "s.sqlite"
    with ResultsStore(p) as st:
        st.insert(row("a"))
        con = sqlite3.connect(p)
        assert con.execute("SELECT COUNT(*) FROM runs").fetchone()[0] == 1
        con.close()
