"""Worker processes exit when the sweep's process dies, even by SIGKILL (issue 10, defect 6).

Real processes: a ``uavplan compare`` in a subprocess, killed with SIGKILL while its
workers run planners; every process it started must be gone within 10 s.
"""

from __future__ import annotations

import signal
import sqlite3
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

psutil = pytest.importorskip("psutil")

ROOT = Path(__file__).resolve().parents[2]
GRACE_S = 10.0


def gone(procs, timeout: float = GRACE_S) -> list:
    """The processes of ``procs`` still running (zombies count as gone) after up to ``timeout`` s."""
    t_end = time.monotonic() + timeout
    while True:
        alive = []
        for p in procs:
            try:
                if p.is_running() and p.status() != psutil.STATUS_ZOMBIE:
                    alive.append(p)
            except psutil.NoSuchProcess:
                pass
        if not alive or time.monotonic() > t_end:
            return alive
        time.sleep(0.1)


def kill_all(procs) -> None:
    for p in procs:
        try:
            p.kill()
        except psutil.NoSuchProcess:
            pass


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


# a parent that starts one child running exit_with_parent, prints the child's pid, then waits
PARENT = textwrap.dedent(
    """
    import subprocess, sys, time
    child = subprocess.Popen([sys.executable, "-c", sys.argv[1]], stdout=subprocess.PIPE, text=True)
    assert child.stdout.readline().strip() == "ready"
    print(child.pid, flush=True)
    time.sleep(600)
    """
)


def child_code(kernel_signal: bool, poll_s: float) -> str:
    return textwrap.dedent(
        f"""
        import os, time
        from experiments.harness import exit_with_parent
        kernel = exit_with_parent(os.getppid(), kernel_signal={kernel_signal}, poll_s={poll_s})
        print("ready", flush=True)
        while True:  # busy in Python, as a planner between kernel calls
            sum(range(100000))
        """
    )


def orphan_after_parent_kill(kernel_signal: bool, poll_s: float) -> list:
    parent = subprocess.Popen(
        [sys.executable, "-c", PARENT, child_code(kernel_signal, poll_s)], cwd=ROOT, stdout=subprocess.PIPE, text=True
    )
    try:
        child = psutil.Process(int(parent.stdout.readline()))
    finally:
        parent.kill()
        parent.wait(timeout=30)
    alive = gone([child])
    kill_all(alive)
    return alive


def test_watchdog_alone_ends_an_orphan():
    assert orphan_after_parent_kill(kernel_signal=False, poll_s=0.2) == []


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="PR_SET_PDEATHSIG is Linux only")
def test_kernel_signal_alone_ends_an_orphan():
    # a watchdog that would wake only after 1000 s: the kernel's signal must do it
    assert orphan_after_parent_kill(kernel_signal=True, poll_s=1000.0) == []


def test_a_parent_that_died_before_the_call_is_noticed():
    code = "from experiments.harness import exit_with_parent; import os; exit_with_parent(os.getppid() + 1000003); print('alive')"
    r = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert r.returncode == 1 and "alive" not in r.stdout


def sweep_workers_outlive_a_sigkill(tmp_path: Path, executor: str) -> list:
    """Start a sweep, SIGKILL it while its workers plan, return its processes alive 10 s later."""
    out = tmp_path / "sweep"
    cmd = [
        sys.executable, "-m", "experiments", "compare", "--scenarios", "paper", "--scenario-seeds", "0",
        "--planners", "pso", "--budgets", "1", "--seeds", "20", "--workers", "2", "--no-figures",
        "--executor", executor, "--out", str(out),
    ]
    proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, start_new_session=True)
    try:
        sweep = psutil.Process(proc.pid)
        t_end = time.monotonic() + 120
        while stored(out / "store.sqlite") < 1:  # a run finished: the workers are planning the next ones
            assert proc.poll() is None, proc.communicate()[1].decode()
            assert time.monotonic() < t_end, "the sweep stored no run in time"
            time.sleep(0.05)
        kids = sweep.children(recursive=True)
        workers = [k for k in kids if "multiprocessing.spawn" in " ".join(k.cmdline())]
        assert len(workers) == 2, [k.cmdline() for k in kids]
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(timeout=30)
    alive = gone(kids)
    described = [(p.pid, " ".join(p.cmdline())[-80:]) for p in alive]
    kill_all(alive)
    return described


def test_local_workers_exit_when_the_sweep_is_killed(tmp_path):
    assert sweep_workers_outlive_a_sigkill(tmp_path, "local") == []


@pytest.mark.dask
def test_dask_localcluster_workers_exit_when_the_sweep_is_killed(tmp_path):
    assert sweep_workers_outlive_a_sigkill(tmp_path, "dask") == []


@pytest.mark.dask
def test_dask_localcluster_workers_carry_the_plugin():
    import ctypes

    from experiments.harness import DaskExecutor

    def guards() -> tuple[list[str], int]:
        import threading

        sig = ctypes.c_int(0)
        if sys.platform.startswith("linux"):
            ctypes.CDLL(None).prctl(2, ctypes.byref(sig), 0, 0, 0)  # PR_GET_PDEATHSIG
        return sorted(t.name for t in threading.enumerate() if t.name.startswith("uavplan")), sig.value

    ex = DaskExecutor(2)
    try:
        got = ex.client.run(guards)
    finally:
        ex.close()
    want = int(signal.SIGKILL) if sys.platform.startswith("linux") else 0
    assert len(got) == 2 and all(v == (["uavplan-parent-watchdog"], want) for v in got.values()), got
