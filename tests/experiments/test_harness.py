"""Tasks, seeds, problems, executors and the sweep loop of experiments.harness."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from experiments.consistency import consistency_table, modal_cost, route_signature
from experiments.harness import (
    ExperimentConfig,
    LocalExecutor,
    Task,
    build_tasks,
    default_planners,
    make_executor,
    make_problems,
    paper_problems,
    run_sweep,
    run_task,
    task_seed,
)
from experiments.scenarios import paper
from experiments.store import ResultsStore, parse_path

SCENARIO = """
name = "corridor"
bounds = [[0, 500], [0, 500], [0, 300]]
[[obstacle]]
x = 250
y = 250
w = 60
l = 200
h = 200
[[uav]]
start = [20, 250, 50]
goal = [480, 250, 50]
[[uav]]
start = [20, 100, 50]
goal = [480, 400, 50]
"""


def test_seeds_are_stable_and_distinct():
    a = task_seed(0, "paper-s0-u0", "pso", 0, 0)
    assert a == task_seed(0, "paper-s0-u0", "pso", 0, 0)
    others = {
        task_seed(1, "paper-s0-u0", "pso", 0, 0),
        task_seed(0, "paper-s0-u1", "pso", 0, 0),
        task_seed(0, "paper-s0-u0", "pso-paper", 0, 0),
        task_seed(0, "paper-s0-u0", "pso", 1, 0),
        task_seed(0, "paper-s0-u0", "pso", 0, 1),
    }
    assert a not in others and len(others) == 5
    # it is the SeedSequence child with that spawn key (the documented derivation)
    assert 0 <= a < 2**32


def test_problems_ids_and_rebuild(tmp_path):
    probs = paper_problems([0, 2])
    assert [p.problem_id for p in probs[:6]] == [f"paper-s0-u{u}" for u in range(5)] + ["paper-s2-u0"]
    p = probs[3].build()
    q = paper(0).problem(3)
    np.testing.assert_array_equal(p.inflated_boxes, q.inflated_boxes)
    np.testing.assert_array_equal(p.start, q.start)
    np.testing.assert_array_equal(p.goal, q.goal)
    f = tmp_path / "corridor.toml"
    f.write_text(SCENARIO)
    fp = make_problems([str(f)])
    assert [x.problem_id for x in fp] == ["corridor-u0", "corridor-u1"]
    assert fp[1].build().start.tolist() == [20.0, 100.0, 50.0]
    (tmp_path / "b").mkdir()
    g = tmp_path / "b" / "corridor.toml"
    g.write_text(SCENARIO)
    with pytest.raises(ValueError, match="occurs twice"):
        make_problems([str(f), str(g)])
    with pytest.raises(ValueError, match="no such scenario file"):
        make_problems([str(tmp_path / "missing.toml")])


def test_build_tasks_counts_keys_and_seeds():
    probs = paper_problems([0])[:2]
    cfg = ExperimentConfig(probs, ("pso", "pso-paper"), (100, 300), "evaluations", repetitions=3, root_seed=5)
    tasks = build_tasks(cfg)
    assert len(tasks) == 2 * 2 * 2 * 3
    assert len({t.key for t in tasks}) == len(tasks)
    assert len({t.seed for t in tasks}) == len(tasks)
    t = tasks[0]
    assert (t.problem.problem_id, t.planner, t.budget, t.repetition, t.root_seed) == ("paper-s0-u0", "pso", 100.0, 0, 5)
    assert t.seed == task_seed(5, "paper-s0-u0", "pso", 0, 0)
    assert json.loads(tasks[-1].params) == {"variant": "paper"}
    assert build_tasks(cfg) == tasks  # same arguments, same tasks


@pytest.mark.parametrize(
    "kw, match",
    [
        ({"budgets": (-1.0,)}, "--budgets"),
        ({"budgets": (0.0,)}, "--budgets"),
        ({"budgets": (1.5,), "budget_kind": "evaluations"}, "integers"),
        ({"repetitions": 0}, "--seeds"),
        ({"root_seed": -1}, "--root-seed"),
        ({"planners": ("pso", "pso")}, "twice"),
    ],
)
def test_config_validation(kw, match):
    base = dict(problems=tuple(paper_problems([0])[:1]), planners=("pso",), budgets=(1.0,))
    base.update(kw)
    with pytest.raises(ValueError, match=match):
        ExperimentConfig(**base)


def test_unknown_planner_rejected_when_building():
    cfg = ExperimentConfig(tuple(paper_problems([0])[:1]), ("no-such-planner",), (1.0,))
    with pytest.raises(ValueError, match="unknown planner"):
        build_tasks(cfg)


def test_run_task_row_and_reproducibility():
    cfg = ExperimentConfig(tuple(paper_problems([0])[:1]), ("pso",), (400,), "evaluations", 1, 0)
    (task,) = build_tasks(cfg)
    a, b = run_task(task), run_task(task)
    assert a["status"] in ("budget_exhausted", "converged") and a["feasible"] is True
    assert a["evaluations"] == 400 and math.isfinite(a["cost"])
    assert a["key"] == task.key and a["seed"] == task.seed
    assert (a["cost"], a["path"]) == (b["cost"], b["path"])  # evaluation budgets: bit for bit
    path = parse_path(a["path"])
    assert path.shape == (7, 3) and task.problem.build().is_feasible(path)


def test_failing_task_is_an_error_row_and_the_sweep_goes_on(tmp_path):
    cfg = ExperimentConfig(tuple(paper_problems([0])[:1]), ("pso",), (200,), "evaluations", 2, 0)
    good = build_tasks(cfg)
    bad = Task(good[0].problem, "no-such-planner", "{}", "evaluations", 200.0, 0, 0, 0, 1)
    ex = LocalExecutor(2)
    try:
        rows = {t.key: r for t, r in ex.map_unordered(run_task, [bad, *good])}
    finally:
        ex.close()
    assert len(rows) == 3
    assert rows[bad.key]["status"] == "error" and "unknown planner" in rows[bad.key]["message"]
    assert all(rows[t.key]["feasible"] for t in good)


def test_sweep_resumes_and_counts(tmp_path):
    cfg = ExperimentConfig(tuple(paper_problems([0])[:2]), ("pso", "pso-paper"), (150,), "evaluations", 2, 0)
    with ResultsStore(tmp_path / "s.sqlite") as st:
        ex = LocalExecutor(1)
        first = build_tasks(cfg)[:3]
        for t, r in ex.map_unordered(run_task, first):  # a partial earlier sweep
            st.insert(r)
        s = run_sweep(cfg, st, ex, progress=False, command="test")
        assert (s.n_tasks, s.n_skipped, s.n_run, s.n_failed) == (8, 3, 5, 0)
        assert st.count() == 8
        s2 = run_sweep(cfg, st, ex, progress=False)
        assert (s2.n_skipped, s2.n_run) == (8, 0)
        sw = st.sweeps()
        assert sw["n_run"].tolist() == [5, 0] and sw.loc[0, "command"] == "test"
        assert sw.loc[0, "cores"] >= 1 and sw.loc[0, "workers"] == 1 and sw.loc[0, "executor"] == "local"
        assert len(st.problems()) == 2


def test_executor_factory_and_defaults():
    assert "pso" in default_planners() and "pso-paper" in default_planners()
    assert default_planners().index("pso-paper") < default_planners().index("pso")
    with pytest.raises(ValueError, match="--scheduler"):
        make_executor("local", scheduler="tcp://127.0.0.1:1")
    with pytest.raises(ValueError, match="--executor"):
        make_executor("threads")
    with pytest.raises(ValueError, match="--workers"):
        LocalExecutor(0)


def test_route_signature_and_consistency():
    box = np.array([[40.0, -10.0, 0.0, 60.0, 12.0, 100.0]])  # centre (50, 1): left of the line
    left = np.array([[0, 0, 5], [50, -30, 5], [100, 0, 5]], float)
    right = np.array([[0, 0, 5], [50, 40, 5], [100, 0, 5]], float)
    over = np.array([[0, 0, 5], [50, 0, 150], [100, 0, 5]], float)
    assert route_signature(left, box) == "L"  # path passes to the right: obstacle on its left
    assert route_signature(right, box) == "R"
    assert route_signature(over, box) == "O"
    far = np.array([[0.0, 500.0, 0.0, 10.0, 510.0, 10.0]])
    assert route_signature(left, far) == route_signature(right, far) == "L"
    with pytest.raises(ValueError):
        route_signature(np.zeros((1, 3)), box)
    assert modal_cost([10.0, 10.05, 11.0, math.inf]) == (10.0, 2)
    import pandas as pd

    rows = [
        {"planner": "X", "budget_kind": "evaluations", "budget": 1.0, "feasible": True, "cost": c, "path": json.dumps(p.tolist())}
        for c, p in ((100.0, left), (100.5, left), (100.2, right), (130.0, left))
    ]
    t = consistency_table(pd.DataFrame(rows), box).iloc[0]
    assert t["runs"] == 4 and t["modal_cost"] == 100.0
    assert t["within_rate"] == 0.75 and t["route_rate"] == 0.75 and t["same_rate"] == 0.5 and t["n_routes"] == 2


def test_retry_errors_and_progress_bar(tmp_path, capsys):
    cfg = ExperimentConfig(tuple(paper_problems([0])[:1]), ("pso",), (150,), "evaluations", 2, 0)
    tasks = build_tasks(cfg)
    with ResultsStore(tmp_path / "s.sqlite") as st:
        failed = {**tasks[0].describe(), "status": "error", "message": "boom", "feasible": False, "cost": math.inf}
        st.insert(failed)
        ex = LocalExecutor(1)
        s = run_sweep(cfg, st, ex, progress=False)
        assert (s.n_skipped, s.n_run) == (1, 1)  # an error row counts as done...
        assert st.frame().set_index("key").loc[tasks[0].key, "status"] == "error"
        capsys.readouterr()
        s = run_sweep(cfg, st, ex, progress=True, retry_errors=True, desc="sweep")  # ...unless retried
        assert (s.n_skipped, s.n_run, s.n_failed) == (1, 1, 0)
        assert st.frame().set_index("key").loc[tasks[0].key, "status"] != "error"
        err = capsys.readouterr().err
        assert "sweep" in err and "1/1" in err and "failed=0" in err


def die_on_repetition_one(task):
    """Worker function for the test below: the worker process dies on repetition 1."""
    import os

    if task.repetition == 1:
        os._exit(3)
    return run_task(task)


def test_a_worker_that_dies_is_an_error_row_not_a_crash():
    cfg = ExperimentConfig(tuple(paper_problems([0])[:1]), ("pso",), (100,), "evaluations", 3, 0)
    tasks = build_tasks(cfg)
    ex = LocalExecutor(2)
    try:
        rows = {t.key: r for t, r in ex.map_unordered(die_on_repetition_one, tasks)}
    finally:
        ex.close()
    assert set(rows) == {t.key for t in tasks}  # every task answered exactly once
    dead = [t for t in tasks if t.repetition == 1][0]
    assert rows[dead.key]["status"] == "error" and "worker process died" in rows[dead.key]["message"]
    assert all(rows[t.key]["status"] != "error" for t in tasks if t.repetition != 1)
