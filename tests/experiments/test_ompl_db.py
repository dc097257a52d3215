"""``uavplan compare --ompl-db``: the sweep in OMPL's benchmark database schema, read back with sqlite3."""

from __future__ import annotations

import json
import math
import shutil
import sqlite3
import subprocess

import numpy as np
import pandas as pd
import pytest

from experiments.cli import main
from experiments.ompl_db import (
    PROGRESS_PROPERTIES,
    RUN_PROPERTIES,
    STATUS_DESCRIPTIONS,
    OmplStatus,
    ompl_planner_name,
    ompl_status,
    progress_rows,
    table_columns,
    write_ompl_db,
)
from experiments.store import parse_trace

# The columns ompl_benchmark_statistics.py creates (before the per-log properties).
OMPL_EXPERIMENT_COLUMNS = ["id", "name", "totaltime", "timelimit", "memorylimit", "runcount", "version",
                           "hostname", "cpuinfo", "date", "seed", "setup"]

SCENARIO = (
    'name = "duo"\nbounds = [[0, 500], [0, 500], [0, 300]]\n'
    "[[obstacle]]\nx = 250\ny = 250\nw = 80\nl = 300\nh = 150\n"
    "[[uav]]\nstart = [20, 250, 40]\ngoal = [480, 250, 40]\n"
    "[[uav]]\nstart = [20, 100, 60]\ngoal = [480, 400, 60]\n"
)


@pytest.fixture(scope="module")
def sweep(tmp_path_factory):
    """A tiny real sweep: 2 problems x 2 planners x 2 evaluation budgets x 2 seeds."""
    tmp = tmp_path_factory.mktemp("ompldb")
    scen = tmp / "duo.toml"
    scen.write_text(SCENARIO)
    out = tmp / "cmp"
    db = tmp / "dbdir" / "bench.db"  # its directory does not exist yet: created on writing
    rc = main(["compare", "--scenarios", str(scen), "--planners", "pso,de", "--evaluation-budgets", "150,300",
               "--seeds", "2", "--workers", "2", "--no-figures", "--progress", "off", "--out", str(out),
               "--ompl-db", str(db)])
    assert rc == 0
    return out, db


def test_tables_and_columns_are_ompls(sweep):
    _, db = sweep
    with sqlite3.connect(db) as con:
        tables = {r[0] for r in con.execute("SELECT name FROM sqlite_master WHERE type='table'")}
        assert {"experiments", "plannerConfigs", "runs", "progress", "enums"} <= tables
        assert table_columns(con, "experiments") == OMPL_EXPERIMENT_COLUMNS + ["budget_kind", "budget"]
        assert table_columns(con, "plannerConfigs") == ["id", "name", "settings"]
        assert table_columns(con, "enums") == ["name", "value", "description"]
        assert table_columns(con, "runs") == ["id", "experimentid", "plannerid", *(n for n, _ in RUN_PROPERTIES)]
        assert table_columns(con, "progress") == ["runid", "time", *(n for n, _ in PROGRESS_PROPERTIES)]
        types = {r[1]: r[2] for r in con.execute("PRAGMA table_info(runs)")}
        assert types["solved"] == "BOOLEAN" and types["status"] == "ENUM" and types["best_cost"] == "REAL"
        # Planner Arena plots every runs column after the first three: all numeric
        assert set(list(types.values())[3:]) <= {"REAL", "INTEGER", "BOOLEAN", "ENUM"}
        enums = con.execute("SELECT value, description FROM enums WHERE name = 'status' ORDER BY value").fetchall()
        assert enums == list(enumerate(STATUS_DESCRIPTIONS))


def test_counts_and_values_match_runs_csv(sweep):
    out, db = sweep
    runs = pd.read_csv(out / "runs.csv")
    assert len(runs) == 2 * 2 * 2 * 2
    with sqlite3.connect(db) as con:
        exps = pd.read_sql_query("SELECT * FROM experiments", con)
        cfgs = pd.read_sql_query("SELECT * FROM plannerConfigs", con)
        got = pd.read_sql_query(
            "SELECT experiments.name AS problem, experiments.budget AS budget, plannerConfigs.name AS planner, runs.* "
            "FROM runs INNER JOIN plannerConfigs ON plannerConfigs.id = runs.plannerid "
            "INNER JOIN experiments ON experiments.id = runs.experimentid", con)
    assert len(exps) == 2 * 2  # one experiment per (problem, budget)
    assert set(exps["name"]) == {"duo-u0", "duo-u1"} and set(exps["budget"]) == {150.0, 300.0}
    assert (exps["budget_kind"] == "evaluations").all() and (exps["runcount"] == 2).all()
    assert exps["version"].str.startswith("uavplan ").all() and exps["setup"].str.contains("[[uav]]", regex=False).all()
    assert sorted(cfgs["name"]) == ["de", "pso"]
    assert len(got) == len(runs)
    key = ["problem", "budget", "planner", "seed"]
    merged = got.merge(runs, on=key, suffixes=("_db", "_csv"), validate="one_to_one")
    assert len(merged) == len(runs)
    assert np.allclose(merged["time"], merged["wall_s"])
    assert (merged["evaluations_db"] == merged["evaluations_csv"]).all()
    assert (merged["solved"] == merged["feasible"].astype(int)).all()
    feas = merged["feasible"].astype(bool)
    assert np.allclose(merged.loc[feas, "best_cost"], merged.loc[feas, "cost"])
    assert merged.loc[~feas, "best_cost"].isna().all()
    assert (merged.loc[feas, "status_db"] == int(OmplStatus.EXACT_SOLUTION)).all()
    assert (merged["solution_length"][feas] <= merged["best_cost"][feas] + 1e-9).all()


def test_progress_rows_are_the_stored_traces(sweep):
    out, db = sweep
    runs = pd.read_csv(out / "runs.csv")
    with sqlite3.connect(db) as con:
        ids = pd.read_sql_query(
            "SELECT runs.id, experiments.name AS problem, experiments.budget, plannerConfigs.name AS planner, runs.seed "
            "FROM runs INNER JOIN plannerConfigs ON plannerConfigs.id = runs.plannerid "
            "INNER JOIN experiments ON experiments.id = runs.experimentid", con)
        total = con.execute("SELECT count(*) FROM progress").fetchone()[0]
        expected_total = 0
        for _, r in runs.iterrows():
            run_id = ids[(ids["problem"] == r["problem"]) & (ids["budget"] == r["budget"])
                         & (ids["planner"] == r["planner"]) & (ids["seed"] == r["seed"])]["id"].item()
            rows = con.execute("SELECT time, best_cost, evaluations FROM progress WHERE runid = ? ORDER BY time",
                               (run_id,)).fetchall()
            tr = parse_trace(r["trace"])
            times = sorted(set(tr[:, 0]))
            assert len(rows) == len(times) > 0
            expected_total += len(rows)
            for t, c, e in rows:
                last = tr[tr[:, 0] == t][-1]
                assert t == last[0] and e == last[1]
                assert (c is None and math.isinf(last[2])) or c == pytest.approx(last[2])
            assert rows[-1][1] == pytest.approx(r["cost"])  # the trace ends at the run's cost
    assert total == expected_total


def test_planner_arena_and_ompl_script_queries_run(sweep):
    _, db = sweep
    with sqlite3.connect(db) as con:
        con.execute("PRAGMA FOREIGN_KEYS = ON")
        assert con.execute("PRAGMA foreign_key_check").fetchall() == []
        # plotAttribute / plotProgressAttribute / the experiments page of ompl_benchmark_statistics.py
        planners = con.execute("SELECT id, name FROM plannerConfigs").fetchall()
        for pid, _ in planners:
            vals = con.execute("SELECT time FROM runs WHERE plannerid = ? AND time IS NOT NULL", (pid,)).fetchall()
            assert len(vals) == 8
            n = con.execute("SELECT count(progress.best_cost) FROM progress INNER JOIN runs "
                            "ON progress.runid = runs.id AND runs.plannerid = ? AND progress.best_cost IS NOT NULL",
                            (pid,)).fetchone()[0]
            assert n > 0
            runids = con.execute("SELECT DISTINCT progress.runid FROM progress INNER JOIN runs "
                                 "WHERE progress.runid = runs.id AND runs.plannerid = ?", (pid,)).fetchall()
            assert len(runids) == 8
        for (exp_id,) in con.execute("SELECT id FROM experiments").fetchall():
            counts = con.execute("SELECT count(*) FROM runs WHERE runs.experimentid = ? GROUP BY runs.plannerid",
                                 (exp_id,)).fetchall()
            assert counts == [(2,), (2,)]
        # computeViews' base query, and the views themselves
        rows = con.execute("SELECT plannerid, plannerConfigs.name AS plannerName, experimentid, solved, time AS total_time "
                           "FROM plannerConfigs INNER JOIN experiments INNER JOIN runs "
                           "ON plannerConfigs.id = runs.plannerid AND experiments.id = runs.experimentid").fetchall()
        assert len(rows) == 16
        assert len(con.execute("SELECT * FROM bestPlannerConfigsPerExperiment").fetchall()) == 2 * 4  # per (planner name, experiment)
        assert len(con.execute("SELECT * FROM bestPlannerConfigs").fetchall()) == 2
        # Planner Arena's enum join (status bar chart)
        joined = con.execute("SELECT description, count(*) FROM runs INNER JOIN enums "
                             "ON enums.name = 'status' AND enums.value = runs.status GROUP BY description").fetchall()
        assert sum(c for _, c in joined) == 16


@pytest.mark.skipif(shutil.which("sqlite3") is None, reason="the sqlite3 command-line tool is not installed")
def test_the_sqlite3_tool_reads_it(sweep):
    _, db = sweep
    r = subprocess.run(["sqlite3", str(db), "SELECT count(*) FROM runs; PRAGMA integrity_check;"],
                       capture_output=True, text=True, check=True)
    assert r.stdout.split() == ["16", "ok"]


def _frame(**over):
    row = dict(key="k0", sweep_id=1, problem="p-u0", scenario="p", planner="ompl:RRTstar", params=json.dumps({"range": 50}),
               budget_kind="seconds", budget=0.5, repetition=0, root_seed=3, seed=11, status="no_feasible_found",
               feasible=False, cost=math.inf, violation=2.0, evaluations=10, iterations=1, wall_s=0.5,
               time_to_first_feasible_s=None, evaluations_to_first_feasible=None, host="h", finished_at="2026-01-01",
               path=json.dumps([[0, 0, 0], [3, 4, 0]]), trace=json.dumps([[0.1, 5, None], [0.1, 8, None], [0.3, 10, None]]))
    row.update(over)
    return pd.DataFrame([row])


def test_names_statuses_limits_of_a_synthetic_run(tmp_path):
    db = write_ompl_db(tmp_path / "x.db", _frame())
    with sqlite3.connect(db) as con:
        assert con.execute("SELECT name, settings FROM plannerConfigs").fetchall() == [("geometric_RRTstar", "range = 50;")]
        assert con.execute("SELECT timelimit, memorylimit, seed FROM experiments").fetchall() == [(0.5, 0.0, "3")]
        assert con.execute("SELECT solved, status, best_cost, solution_length FROM runs").fetchall() == [
            (0, int(OmplStatus.TIMEOUT), None, None)]
        # a repeated trace time keeps its last row; an infinite cost is NULL
        assert con.execute("SELECT time, best_cost, evaluations FROM progress").fetchall() == [(0.1, None, 8), (0.3, None, 10)]
    assert ompl_planner_name("pso+nlp") == "pso+nlp" and ompl_planner_name("ompl:BITstar") == "geometric_BITstar"
    assert ompl_status("error", False) is OmplStatus.CRASH and ompl_status("solver_failed", False) is OmplStatus.ABORT
    assert ompl_status("budget_exhausted", True) is OmplStatus.EXACT_SOLUTION
    assert progress_rows(None) == []


def test_failed_write_leaves_the_old_database_and_no_temp_file(tmp_path):
    db = write_ompl_db(tmp_path / "x.db", _frame())
    before = db.read_bytes()
    bad = _frame(budget="not a number")
    with pytest.raises(ValueError):
        write_ompl_db(db, bad)
    assert db.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["x.db"]


def test_bad_ompl_db_exits_2_before_the_sweep(tmp_path, capsys):
    out = tmp_path / "out"
    rc = main(["compare", "--planners", "pso", "--evaluation-budgets", "100", "--seeds", "1", "--out", str(out),
               "--ompl-db", str(tmp_path)])
    err = capsys.readouterr().err
    assert rc == 2 and len(err.strip().splitlines()) == 1 and "--ompl-db" in err and "is a directory" in err
    assert not out.exists()
