"""A sweep killed partway by a real signal and run again finishes every task exactly once."""

from __future__ import annotations

import os
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

from experiments.harness import ExperimentConfig, build_tasks, make_problems

ROOT = Path(__file__).resolve().parents[2]
ARGS = [
    "compare",
    "--scenarios", "paper",
    "--scenario-seeds", "0",
    "--planners", "pso,pso-paper",
    "--evaluation-budgets", "5000,15000",
    "--seeds", "3",
    "--workers", "2",
    "--no-figures",
]


def expected_keys() -> set[str]:
    cfg = ExperimentConfig(
        tuple(make_problems(["paper"], [0])), ("pso", "pso-paper"), (5000, 15000), "evaluations", 3, 0
    )
    return {t.key for t in build_tasks(cfg)}


def stored(db: Path) -> int:
    if not db.exists():
        return 0
    try:
        con = sqlite3.connect(db, timeout=5)
        try:
            return int(con.execute("SELECT COUNT(*) FROM runs").fetchone()[0])
        finally:
            con.close()
    except sqlite3.OperationalError:  # tables not created yet
        return 0


def start(out: Path) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "experiments", *ARGS, "--out", str(out)],
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        start_new_session=True,  # its own process group: the test can clean up the orphaned workers
    )


def kill_when_some_rows(proc: subprocess.Popen, db: Path, sig: int, at_least: int = 8, timeout: float = 60.0) -> int:
    t_end = time.monotonic() + timeout
    while stored(db) < at_least:
        assert proc.poll() is None, proc.communicate()[1].decode()
        assert time.monotonic() < t_end, "the sweep stored no rows in time"
        time.sleep(0.02)
    proc.send_signal(sig)
    proc.wait(timeout=30)
    return proc.returncode


def cleanup(proc: subprocess.Popen) -> None:
    try:
        os.killpg(proc.pid, signal.SIGKILL)  # safety net: the workers exit by themselves (test_orphans.py)
    except ProcessLookupError:
        pass


@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGTERM], ids=["SIGKILL", "SIGTERM"])
def test_killed_sweep_resumes_exactly_once(tmp_path, sig):
    out = tmp_path / "sweep"
    db = out / "store.sqlite"
    keys = expected_keys()
    proc = start(out)
    try:
        rc = kill_when_some_rows(proc, db, sig)
    finally:
        cleanup(proc)
    if sig == signal.SIGKILL:
        assert rc == -signal.SIGKILL
    else:
        assert rc == 130  # SIGTERM handled like Ctrl-C: executor shut down, one line, no traceback
    n_before = stored(db)
    assert 0 < n_before < len(keys), f"the kill should land mid-sweep ({n_before} of {len(keys)})"
    assert not (out / "runs.csv").exists()

    again = subprocess.run(
        [sys.executable, "-m", "experiments", *ARGS, "--out", str(out)], cwd=ROOT, capture_output=True, timeout=120
    )
    assert again.returncode == 0, again.stderr.decode()
    con = sqlite3.connect(db)
    try:
        got = [k for (k,) in con.execute("SELECT key FROM runs")]
        sweeps = con.execute("SELECT n_tasks, n_skipped, n_run FROM sweeps ORDER BY id").fetchall()
        errors = con.execute("SELECT COUNT(*) FROM runs WHERE status = 'error'").fetchone()[0]
    finally:
        con.close()
    assert len(got) == len(set(got)) == len(keys)  # every task exactly once
    assert set(got) == keys
    assert errors == 0
    assert sweeps[-1] == (len(keys), n_before, len(keys) - n_before)  # the rerun did only what was missing
    runs = pd.read_csv(out / "runs.csv")
    assert len(runs) == len(keys) and runs["key"].is_unique
