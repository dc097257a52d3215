"""A real Dask LocalCluster (worker processes on loopback) gives the same rows as the local executor."""

from __future__ import annotations

import pytest

pytest.importorskip("distributed")

from experiments.harness import DaskExecutor, ExperimentConfig, LocalExecutor, make_problems, run_sweep  # noqa: E402
from experiments.store import ResultsStore, parse_trace  # noqa: E402

pytestmark = pytest.mark.dask

SAME = ["key", "problem", "planner", "params", "budget_kind", "budget", "repetition", "root_seed", "seed",
        "status", "feasible", "cost", "violation", "evaluations", "iterations", "path",
        "evaluations_to_first_feasible"]


def sweep(tmp_path, name, executor):
    cfg = ExperimentConfig(
        tuple(make_problems(["paper"], [0, 1])[3:7]), ("pso", "pso-paper"), (300, 900), "evaluations", 2, 7
    )
    with ResultsStore(tmp_path / name / "store.sqlite") as st:
        try:
            s = run_sweep(cfg, st, executor, progress=False)
        finally:
            executor.close()
        frame = st.frame().sort_values("key").reset_index(drop=True)
        sweeps = st.sweeps()
    return s, frame, sweeps


def test_dask_localcluster_equals_local_executor(tmp_path):
    s_local, local, _ = sweep(tmp_path, "local", LocalExecutor(2))
    dask_ex = DaskExecutor(2)  # LocalCluster: 2 worker processes, 1 thread each, on 127.0.0.1
    assert dask_ex.scheduler.startswith("tcp://127.0.0.1:")
    assert dask_ex.workers == 2 and dask_ex.threads_per_worker == [1]
    s_dask, dask, sweeps = sweep(tmp_path, "dask", dask_ex)
    assert s_local.n_run == s_dask.n_run == 4 * 2 * 2 * 2 and s_dask.n_failed == 0
    assert sweeps.loc[0, "executor"] == "dask" and sweeps.loc[0, "scheduler"].startswith("tcp://127.0.0.1:")
    # identical runs: cost, evaluations, path and the evaluation column of the traces
    assert local[SAME].equals(dask[SAME])
    for a, b in zip(local["trace"], dask["trace"]):
        ta, tb = parse_trace(a), parse_trace(b)
        assert (ta[:, 1:] == tb[:, 1:]).all()


def test_unreachable_scheduler_is_a_clear_error():
    with pytest.raises(ValueError, match="cannot connect"):
        DaskExecutor(1, scheduler="tcp://127.0.0.1:9", connect_timeout=1.0)


def test_compare_joins_an_existing_scheduler(tmp_path, capsys):
    import pandas as pd
    from distributed import LocalCluster

    from experiments.cli import main

    args = ["compare", "--scenario-seeds", "0", "--planners", "pso,pso-paper", "--evaluation-budgets", "300",
            "--seeds", "2", "--no-figures"]
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None) as cluster:
        rc = main([*args, "--executor", "dask", "--scheduler", cluster.scheduler_address, "--out", str(tmp_path / "d")])
        assert rc == 0, capsys.readouterr().err
    assert main([*args, "--workers", "2", "--out", str(tmp_path / "l")]) == 0
    capsys.readouterr()
    d = pd.read_csv(tmp_path / "d" / "runs.csv").sort_values("key").reset_index(drop=True)
    loc = pd.read_csv(tmp_path / "l" / "runs.csv").sort_values("key").reset_index(drop=True)
    assert len(d) == 5 * 2 * 2
    assert d[SAME].equals(loc[SAME])
    with ResultsStore(tmp_path / "d" / "store.sqlite") as st:
        sw = st.sweeps()
    assert sw.loc[0, "executor"] == "dask" and sw.loc[0, "scheduler"] == cluster.scheduler_address
