"""Every bad input of issue 10 (and those handled before it) through the real command line.

Each case: exit status 2 (1 for a sweep whose runs failed), exactly one line on standard
error with one ``uavplan ...: error:`` prefix, no traceback, and nothing left in ``--out``
(not even an empty folder). A read-only mount is stood in for by :func:`read_only`, which
makes creating files or folders under a path fail with ``EROFS`` as the kernel would.
"""

from __future__ import annotations

import errno
import json
import os
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

from experiments import harness
from experiments.cli import main
from experiments.io import OutputError
from experiments.store import ResultsStore
from planners import MAX_WAYPOINTS, make, register

SCENARIO = """
name = "bad-inputs"
bounds = [[0, 1000], [0, 1000], [0, 600]]
[[obstacle]]
x = 500
y = 500
w = 200
l = 200
h = 400
[[popup]]
x = 300
y = 450
w = 60
l = 60
h = 400
t = 5.0
[[uav]]
start = [50, 500, 60]
goal = [950, 500, 60]
"""

#: the fastest budgets of every command (the inputs are rejected before any work anyway)
FAST = {
    "plan": ["--evaluations", "30"],
    "mission": ["--evaluation-rate", "200", "--initial-budget", "0.2", "--frames", "0"],
    "compare": ["--planners", "pso", "--evaluation-budgets", "30", "--seeds", "1", "--workers", "1", "--no-figures"],
    "guidance": ["--case", "fig3"],
    "bench": ["--seconds", "0.05", "--batch", "20"],
    "report": ["--quick", "--planners", "pso", "--sections", "none"],
}


def check_one_line(capsys, argv: list[str], match: str, *, status: int = 2) -> str:
    """Run ``uavplan argv`` in this process; check status, one stderr line, one prefix."""
    rc = main(argv)
    err = capsys.readouterr().err
    assert rc == status, err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert "Traceback" not in err
    assert lines[0].startswith(("uavplan: error: ", f"uavplan {argv[0]}: error: ")), lines[0]
    assert lines[0].count("error:") == 1 and lines[0].count("uavplan") == 1, lines[0]
    assert match in lines[0], lines[0]
    return lines[0]


def run_cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "experiments", *args], capture_output=True, text=True, timeout=300)


def empty_or_absent(out: Path) -> bool:
    return not out.exists() or not any(out.iterdir())


@pytest.fixture()
def scenario(tmp_path) -> Path:
    f = tmp_path / "scenario.toml"
    f.write_text(SCENARIO)
    return f


@pytest.fixture()
def read_only(monkeypatch):
    """``read_only(path, only=None)``: creating a file or folder under ``path`` (whose basename
    contains ``only``, if given) now fails with EROFS, as on a read-only mount."""
    roots: list[tuple[Path, str | None]] = []
    real_open, real_mkdir = os.open, os.mkdir

    def blocked(path) -> bool:
        p = Path(os.fsdecode(path)).absolute()
        return any((r == p or r in p.parents) and (only is None or only in p.name) for r, only in roots)

    def fake_open(path, flags, *args, **kwargs):
        if flags & (os.O_CREAT | os.O_WRONLY | os.O_RDWR) and blocked(path):
            raise OSError(errno.EROFS, os.strerror(errno.EROFS), os.fsdecode(path))
        return real_open(path, flags, *args, **kwargs)

    def fake_mkdir(path, *args, **kwargs):
        if blocked(path) and not os.path.exists(path):
            raise OSError(errno.EROFS, os.strerror(errno.EROFS), os.fsdecode(path))
        return real_mkdir(path, *args, **kwargs)

    monkeypatch.setattr(os, "open", fake_open)
    monkeypatch.setattr(os, "mkdir", fake_mkdir)

    def add(path: Path, only: str | None = None) -> Path:
        path.mkdir(parents=True, exist_ok=True)
        roots.append((path.absolute(), only))
        return path

    return add


# -- the waypoint maximum ---------------------------------------------------------------------


@pytest.mark.parametrize("n", [str(MAX_WAYPOINTS + 1), "100000000"])
def test_plan_n_waypoints_beyond_the_maximum(tmp_path, capsys, n):
    out = tmp_path / "o"
    check_one_line(capsys, ["plan", "--n-waypoints", n, *FAST["plan"], "--out", str(out)], f"{MAX_WAYPOINTS}")
    assert not out.exists()


def test_plan_n_waypoints_100000000_through_the_console_script(tmp_path):
    out = tmp_path / "o"
    r = run_cli("plan", "--n-waypoints", "100000000", "--budget", "0.05", "--out", str(out))
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and "--n-waypoints" in r.stderr, r.stderr
    assert r.stdout == "" and not out.exists()


def test_n_waypoints_0_is_the_straight_line(tmp_path, capsys):
    out = tmp_path / "o"
    assert main(["plan", "--n-waypoints", "0", *FAST["plan"], "--out", str(out)]) == 0
    assert len((out / "path.csv").read_text().splitlines()) == 1 + 2  # header, start, goal
    assert json.loads((out / "result.json").read_text())["n_waypoints"] == 0


@pytest.mark.parametrize("command", ["plan", "mission"])
def test_scenario_file_with_too_many_waypoints(tmp_path, capsys, command):
    f = tmp_path / "many.toml"
    f.write_text(SCENARIO.replace("[[obstacle]]", "n_waypoints = 100000000\n[[obstacle]]", 1))
    out = tmp_path / "o"
    check_one_line(capsys, [command, "--scenario", str(f), *FAST[command], "--out", str(out)], "n_waypoints")
    assert not out.exists()


# -- budgets: > 0 seconds, >= 1 evaluation, in every command ----------------------------------


@pytest.mark.parametrize(
    "argv, match",
    [
        (["plan", "--budget", "0"], "--budget: must be a finite number of seconds > 0"),
        (["plan", "--budget", "-1"], "--budget: must be a finite number of seconds > 0"),
        (["plan", "--budget", "nan"], "--budget: must be a finite number of seconds > 0"),
        (["plan", "--evaluations", "0"], "--evaluations: must be an integer number of evaluations >= 1"),
        (["plan", "--evaluations", "x"], "--evaluations: expected an integer"),
        (["mission", "--initial-budget", "0"], "--initial-budget: must be a finite number of seconds > 0"),
        (["mission", "--initial-budget", "-2"], "--initial-budget: must be a finite number of seconds > 0"),
        (["mission", "--max-departure-delay", "-1"], "--max-departure-delay: must be a finite number >= 0"),
        (["mission", "--max-departure-delay", "inf"], "--max-departure-delay: must be a finite number >= 0"),
        (["mission", "--max-departure-delay", "5", "--polyline"], "--max-departure-delay: only for the flyable mission"),
        (["compare", "--budgets", "0.5,0"], "--budgets: must be a finite number of seconds > 0"),
        (["compare", "--budgets", "-1"], "--budgets: must be a finite number of seconds > 0"),
        (["compare", "--evaluation-budgets", "0"], "--evaluation-budgets: must be an integer number of evaluations >= 1"),
    ],
)
def test_budgets(tmp_path, capsys, argv, match):
    out = tmp_path / "o"
    check_one_line(capsys, [*argv, "--out", str(out)], match)
    assert not out.exists()


def test_python_budget_of_zero_seconds_stays_valid():
    from planners import Budget

    assert Budget(seconds=0).seconds == 0


# -- the bad inputs handled before issue 10 ---------------------------------------------------


BAD_FILE_EDITS = {
    "malformed": (lambda s: "bounds = [[0, 1", "malformed TOML"),
    "start inside an obstacle": (lambda s: s.replace("start = [50, 500, 60]", "start = [500, 500, 60]"), "uav[0].start"),
    "negative size": (lambda s: s.replace("w = 200", "w = -200"), "obstacle[0].w"),
    "unknown key": (lambda s: s.replace("[[uav]]", "colour = 3\n[[uav]]"), "colour"),
}


@pytest.mark.parametrize("command", ["plan", "mission", "compare"])
@pytest.mark.parametrize("case", sorted(BAD_FILE_EDITS))
def test_bad_scenario_file(tmp_path, capsys, command, case):
    edit, match = BAD_FILE_EDITS[case]
    f = tmp_path / "bad.toml"
    f.write_text(edit(SCENARIO))
    out = tmp_path / "o"
    flag = "--scenarios" if command == "compare" else "--scenario"
    line = check_one_line(capsys, [command, flag, str(f), *FAST[command], "--out", str(out)], match)
    assert "bad.toml" in line
    assert not out.exists()


@pytest.mark.parametrize(
    "argv, match",
    [
        (["plan", "--scenario", "no/such.toml"], "no such scenario file"),
        (["mission", "--scenario", "no/such.toml"], "no such scenario file"),
        (["compare", "--scenarios", "no/such.toml"], "no such scenario file"),
        (["plan", "--planner", "warp-drive"], "unknown planner 'warp-drive'"),
        (["mission", "--planner", "warp-drive"], "unknown planner 'warp-drive'"),
        (["compare", "--planners", "warp-drive"], "unknown planner 'warp-drive'"),
        (["report", "--planners", "warp-drive"], "unknown planner 'warp-drive'"),
        (["plan", "--uav", "9"], "out of range"),
        (["plan", "--seed", "-1"], "--seed: must be >= 0"),
        (["plan", "--scenario-seed", "-1"], "--scenario-seed: must be >= 0"),
        (["plan", "--n-waypoints", "-1"], "--n-waypoints: must be >= 0"),
        (["plan", "--clearance", "-3"], "--clearance"),
        (["mission", "--dt", "0"], "--dt"),
        (["guidance"], "choose at least one of"),
        (["guidance", "--case", "fig3", "--dt", "0"], "--dt"),
        (["bench", "--seconds", "0"], "--seconds"),
        (["bench", "--boxes", "0"], "--boxes: must be >= 1"),
    ],
)
def test_bad_arguments(tmp_path, capsys, argv, match):
    out = tmp_path / "o"
    check_one_line(capsys, [*argv, "--out", str(out)], match)
    assert not out.exists()


def test_unknown_command_and_no_command(capsys):
    check_one_line(capsys, ["frobnicate"], "invalid choice")


def test_the_prefix_is_not_doubled(tmp_path, capsys):
    line = check_one_line(capsys, ["plan", "--budget", "-1", "--out", str(tmp_path / "o")], "--budget")
    assert line.startswith("uavplan plan: error: argument --budget: ")
    line = check_one_line(capsys, ["guidance", "--out", str(tmp_path / "o")], "choose")
    assert line.startswith("uavplan guidance: error: choose")


# -- unwritable --out -------------------------------------------------------------------------


@pytest.mark.parametrize("command", sorted(FAST))
def test_out_under_a_regular_file(tmp_path, capsys, command):
    blocker = tmp_path / "file"
    blocker.write_text("not a folder\n")
    out = blocker / "sub"
    line = check_one_line(capsys, [command, *FAST[command], "--out", str(out)], str(out))
    assert "Not a directory" in line or "not a directory" in line
    assert blocker.read_text() == "not a folder\n"


@pytest.mark.parametrize("command", sorted(FAST))
def test_out_is_a_regular_file(tmp_path, capsys, command):
    out = tmp_path / "file"
    out.write_text("x")
    check_one_line(capsys, [command, *FAST[command], "--out", str(out)], "not a directory")
    assert out.read_text() == "x"


@pytest.mark.parametrize("command", sorted(FAST))
def test_out_on_a_read_only_mount_fails_before_any_work(tmp_path, capsys, read_only, command):
    out = read_only(tmp_path / "ro")
    line = check_one_line(capsys, [command, *FAST[command], "--out", str(out)], str(out))
    assert os.strerror(errno.EROFS) in line
    assert not any(out.iterdir())


def test_a_new_out_folder_on_a_read_only_mount(tmp_path, capsys, read_only):
    mount = read_only(tmp_path / "ro")
    out = mount / "a" / "b"
    line = check_one_line(capsys, ["plan", *FAST["plan"], "--out", str(out)], str(out))
    assert os.strerror(errno.EROFS) in line and not any(mount.iterdir())


def test_an_oserror_while_writing_results_names_the_file_and_the_reason(tmp_path, capsys, read_only):
    out = read_only(tmp_path / "o", only="result.json")  # the probe passes, the second result file fails
    line = check_one_line(capsys, ["plan", *FAST["plan"], "--out", str(out)], str(out / "result.json"))
    assert os.strerror(errno.EROFS) in line
    assert sorted(p.name for p in out.iterdir()) == ["path.csv"]  # complete files only, no temporary left


def test_an_empty_out_folder_created_by_a_failing_command_is_removed(tmp_path, capsys, read_only):
    read_only(tmp_path, only="path.csv")  # the folders and the probe can be made, the first result file cannot
    out = tmp_path / "new" / "deeper"
    check_one_line(capsys, ["plan", *FAST["plan"], "--out", str(out)], str(out / "path.csv"))
    assert not (tmp_path / "new").exists()


def test_a_store_that_cannot_be_written_names_the_file(tmp_path):
    import sqlite3

    path = tmp_path / "store.sqlite"
    with ResultsStore(path) as store:
        store._con.close()
        store._con = sqlite3.connect(f"file:{path}?mode=ro", uri=True)  # as on a read-only mount
        with pytest.raises(OutputError, match=f"cannot write {path}: attempt to write a readonly database"):
            store.insert({"key": "k", "status": "converged"})


# -- compare: failed runs ---------------------------------------------------------------------


def _parent_only_factory(seed=None, **params):
    return make("pso", seed=seed, **params)


def die_when_flagged(task):
    """Worker function: the worker process dies on the ``pso-paper`` runs while the flag file exists."""
    if task.planner == "pso-paper" and os.path.exists(os.environ["UAVPLAN_TEST_DIE_FLAG"]):
        os._exit(3)
    return harness.run_task(task)


def test_compare_exits_1_when_a_run_raised_and_reruns_it(tmp_path, capsys, scenario):
    # registered in this process only: the worker processes cannot make it, so its runs raise
    register("parent-only-pso", _parent_only_factory, replace=True)
    out = tmp_path / "cmp"
    argv = ["compare", "--scenarios", str(scenario), "--planners", "pso,parent-only-pso", "--evaluation-budgets", "30",
            "--seeds", "1", "--workers", "1", "--no-figures", "--out", str(out)]
    line = check_one_line(capsys, argv, "1 of 2 runs ended in an error", status=1)
    assert "runs.csv" in line and "message" in line
    runs = pd.read_csv(out / "runs.csv")
    assert sorted(runs["status"] == "error") == [False, True]
    assert "unknown planner" in runs.loc[runs["status"] == "error", "message"].iloc[0]
    assert main(argv) == 1  # a plain rerun retries the error row
    assert "1 already stored, 1 run now (1 failed)" in capsys.readouterr().out
    assert main([*argv, "--no-retry-errors"]) == 1  # kept as it is, still counted
    assert "2 already stored, 0 run now" in capsys.readouterr().out


def test_compare_exits_1_when_a_worker_crashed_and_a_rerun_finishes(tmp_path, capsys, scenario, monkeypatch):
    flag = tmp_path / "die"
    flag.write_text("")
    monkeypatch.setenv("UAVPLAN_TEST_DIE_FLAG", str(flag))
    monkeypatch.setattr(harness, "run_task", die_when_flagged)
    out = tmp_path / "cmp"
    argv = ["compare", "--scenarios", str(scenario), "--planners", "pso,pso-paper", "--evaluation-budgets", "30",
            "--seeds", "1", "--workers", "1", "--no-figures", "--out", str(out)]
    check_one_line(capsys, argv, "1 of 2 runs ended in an error", status=1)
    flag.unlink()
    assert main(argv) == 0, capsys.readouterr().err
    assert "1 already stored, 1 run now (0 failed)" in capsys.readouterr().out
    assert not (pd.read_csv(out / "runs.csv")["status"] == "error").any()


def test_no_feasible_path_is_not_an_error(tmp_path, capsys):
    walled = SCENARIO.replace("x = 500\ny = 500\nw = 200\nl = 200\nh = 400", "box = [400, 0, 0, 600, 1000, 600]")
    f = tmp_path / "walled.toml"
    f.write_text(walled.split("[[popup]]")[0] + "[[uav]]\nstart = [50, 500, 60]\ngoal = [950, 500, 60]\n")
    out = tmp_path / "cmp"
    rc = main(["compare", "--scenarios", str(f), *FAST["compare"], "--out", str(out)])
    assert rc == 0, capsys.readouterr().err
    assert "0 failed" in capsys.readouterr().out
    assert list(pd.read_csv(out / "runs.csv")["status"]) == ["no_feasible_found"]
