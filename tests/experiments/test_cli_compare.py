"""``uavplan compare`` and ``uavplan report`` from the command line: contract files, bad input."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

from experiments.cli import main

ROOT = Path(__file__).resolve().parents[2]
CONTRACT_COLUMNS = ["problem", "planner", "budget", "seed", "status", "feasible", "cost", "evaluations", "wall_s"]
TINY = ["--scenario-seeds", "0", "--planners", "pso,pso-paper", "--seeds", "2", "--workers", "2"]


def one_line_error(capsys, argv, match):
    rc = main(argv)
    err = capsys.readouterr().err
    assert rc == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith(f"uavplan {argv[0]}: error:") and match in lines[0], lines[0]
    assert "Traceback" not in err


@pytest.mark.parametrize(
    "extra, match",
    [
        (["--planners", "pso,warp-drive"], "unknown planner 'warp-drive'"),
        (["--budgets", "0.5,-1"], "--budgets: must be a finite number of seconds > 0"),
        (["--evaluation-budgets", "-200"], "--evaluation-budgets: must be an integer number of evaluations >= 1"),
        (["--budgets", "1", "--evaluation-budgets", "200"], "not allowed with argument"),
        (["--scenarios", "no/such/file.toml"], "no such scenario file"),
        (["--seeds", "0"], "must be >= 1"),
        (["--root-seed", "-3"], "--root-seed"),
        (["--scheduler", "tcp://127.0.0.1:1"], "only with --executor dask"),
        (["--param", "pso-n_particles"], "PLANNER:KEY=VALUE"),
        (["--turn-radius", "3"], "below the minimum turn radius"),
        (["--turn-radius", "fast"], "--turn-radius"),
        (["--param", "pso:no_such_option=3"], "pso"),
    ],
)
def test_bad_arguments_exit_2_with_one_line_and_no_results(tmp_path, capsys, extra, match):
    out = tmp_path / "out"
    one_line_error(capsys, ["compare", "--evaluation-budgets", "100", *TINY, *extra, "--out", str(out)]
                   if "--budgets" not in extra and "--evaluation-budgets" not in extra
                   else ["compare", *TINY, *extra, "--out", str(out)], match)
    assert not (out / "runs.csv").exists()
    assert not (out / "store.sqlite").exists()


def test_malformed_scenario_file(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text("bounds = [[0, 100], [0, 100]]\n[[uav]]\nstart = [1, 1, 1]\ngoal = [2, 2, 2]\n")
    out = tmp_path / "out"
    one_line_error(capsys, ["compare", "--scenarios", str(bad), "--planners", "pso", "--evaluation-budgets", "100",
                            "--out", str(out)], "bounds")
    assert not out.exists()


def test_out_is_a_file(tmp_path, capsys):
    f = tmp_path / "file"
    f.write_text("x")
    one_line_error(capsys, ["compare", *TINY, "--evaluation-budgets", "100", "--out", str(f)], "not a directory")


def test_end_to_end_tiny_sweep_writes_the_contract_files(tmp_path, capsys):
    scen = tmp_path / "two.toml"
    scen.write_text(
        'name = "two"\nbounds = [[0, 500], [0, 500], [0, 300]]\n'
        "[[obstacle]]\nx = 250\ny = 250\nw = 80\nl = 300\nh = 150\n"
        "[[uav]]\nstart = [20, 250, 40]\ngoal = [480, 250, 40]\n"
    )
    out = tmp_path / "cmp"
    rc = main(["compare", "--scenarios", f"paper,{scen}", "--scenario-seeds", "0", "--planners", "pso,pso-paper",
               "--evaluation-budgets", "200,500", "--seeds", "2", "--workers", "2", "--out", str(out)])
    captured = capsys.readouterr()
    assert rc == 0, captured.err
    for name in ("store.sqlite", "runs.csv", "table.csv", "table.md", "anytime.png", "anytime_evaluations.png",
                 "profiles.png", "boxplots.png", "gallery.png"):
        assert (out / name).is_file() and (out / name).stat().st_size > 0, name
    runs = pd.read_csv(out / "runs.csv")
    assert set(CONTRACT_COLUMNS) <= set(runs.columns)
    assert len(runs) == 6 * 2 * 2 * 2  # 5 paper problems + 1 file problem, 2 planners, 2 budgets, 2 seeds
    assert set(runs["problem"]) == {f"paper-s0-u{u}" for u in range(5)} | {"two-u0"}
    assert set(runs["budget"]) == {200.0, 500.0} and (runs["budget_kind"] == "evaluations").all()
    assert (runs["evaluations"] <= runs["budget"]).all()
    assert runs["root_seed"].eq(0).all() and runs["repetition"].isin([0, 1]).all()
    table = pd.read_csv(out / "table.csv")
    assert len(table) == 4 and set(table["planner"]) == {"pso", "pso-paper"}
    assert (table["runs"] == 12).all()
    assert "| pso | 500 evals | 12 |" in (out / "table.md").read_text()
    assert "tasks 48: 0 already stored, 48 run now" in captured.out

    # the same command again does nothing new and gives the same table
    rc = main(["compare", "--scenarios", f"paper,{scen}", "--scenario-seeds", "0", "--planners", "pso,pso-paper",
               "--evaluation-budgets", "200,500", "--seeds", "2", "--workers", "2", "--out", str(out), "--no-figures"])
    assert rc == 0
    assert "48 already stored, 0 run now" in capsys.readouterr().out
    assert pd.read_csv(out / "table.csv").equals(table)


def test_turn_radius_plans_every_problem_as_flown(tmp_path, capsys):
    """--turn-radius: problem ids carry the radius, and every stored cost is the flyable model's."""
    import math

    from experiments.flown_spec import FlownSpec, auto_turn_radius
    from experiments.harness import make_problems
    from experiments.store import ResultsStore, parse_path

    out = tmp_path / "flown"
    argv = ["compare", "--scenarios", "wall", "--planners", "pso", "--evaluation-budgets", "2000", "--seeds", "1",
            "--workers", "1", "--turn-radius", "auto", "--no-figures", "--progress", "off", "--out", str(out)]
    assert main(argv) == 0, capsys.readouterr().err
    frame = ResultsStore(out / "store.sqlite").frame()
    specs = {s.problem_id: s for s in (FlownSpec.of(p, turn_radius="auto") for p in make_problems(["wall"], [0]))}
    r = auto_turn_radius(12.0)
    assert sorted(frame["problem"]) == sorted(specs) and all(p.endswith(f"-R{r:g}") for p in frame["problem"])
    for _, row in frame.iterrows():
        problem = specs[row["problem"]].build()
        assert problem.turn_radius == pytest.approx(r)
        cost, viol = problem.evaluate(parse_path(row["path"])[None])
        assert bool(row["feasible"]) == (viol[0] == 0.0)
        if row["feasible"]:
            assert row["cost"] == pytest.approx(float(cost[0]), rel=1e-12)
        else:
            assert math.isinf(row["cost"])


def test_help_lists_the_options():
    r = subprocess.run([sys.executable, "-m", "experiments", "compare", "--help"], cwd=ROOT, capture_output=True, text=True)
    assert r.returncode == 0
    for opt in ("--scenarios", "--planners", "--budgets", "--evaluation-budgets", "--seeds", "--executor", "--scheduler", "--workers", "--out"):
        assert opt in r.stdout


def test_report_quick(tmp_path, capsys):
    out = tmp_path / "results"
    rc = main(["report", "--quick", "--out", str(out), "--workers", "2", "--progress", "off",
               "--planners", "pso,pso-paper", "--sections", "none"])
    captured = capsys.readouterr()
    assert rc == 0, captured.err
    text = (out / "REPORT.md").read_text()
    for heading in ("## Run", "## Anytime quality", "## Statistics", "Friedman", "## Consistency", "## Guidance", "## Mission", "## Reproduce"):
        assert heading in text
    assert "git commit" in text and "cores" in text and "workers" in text and "wall time" in text
    assert "| pso | 600 evals |" in text
    assert (out / "compare" / "runs.csv").is_file() and (out / "compare" / "anytime.png").is_file()
    cons = pd.read_csv(out / "consistency" / "consistency.csv")
    assert {"pso", "pso-paper"} <= set(cons["planner"])
    assert cons.loc[cons["planner"] == "pso", "runs"].item() == 10
    assert ((cons["same_rate"] >= 0) & (cons["same_rate"] <= cons[["within_rate", "route_rate"]].min(axis=1))).all()
    assert "Not included in this run" in text.split("## Guidance", 1)[1]


def test_a_section_that_fails_is_reported_in_it(tmp_path):
    from experiments.commands.report import section_markdown

    def good(out, *, quick=False):
        return f"section in {out.name}, quick={quick}"

    def boom(out, *, quick=False):
        raise RuntimeError("provider broke")

    assert section_markdown(good, tmp_path, quick=True) == (f"section in {tmp_path.name}, quick=True", False)
    md, failed = section_markdown(boom, tmp_path, quick=False)
    assert failed and "provider broke" in md and "failed" in md


def test_report_bad_arguments(tmp_path, capsys):
    one_line_error(capsys, ["report", "--quick", "--planners", "warp-drive", "--out", str(tmp_path / "r")], "unknown planner")
    one_line_error(capsys, ["report", "--quick", "--sections", "poetry", "--out", str(tmp_path / "r")], "unknown section")
    assert not (tmp_path / "r").exists()


def test_fairness_warnings_and_run_order():
    from experiments.commands.compare import fairness_warnings
    from experiments.harness import ExperimentConfig, LocalExecutor, paper_problems
    from experiments.report import order_runs

    probs = tuple(paper_problems([0])[:1])
    secs = ExperimentConfig(probs, ("pso",), (0.1,), "seconds")
    evals = ExperimentConfig(probs, ("pso",), (100,), "evaluations")
    import os

    many = LocalExecutor((os.cpu_count() or 1) + 1)
    assert any("not fair" in w for w in fairness_warnings(secs, many))
    assert fairness_warnings(evals, many) == []  # evaluation budgets do not depend on the machine
    assert fairness_warnings(secs, LocalExecutor(1)) == []
    frame = pd.DataFrame({"planner": ["b", "a", "c", "a"], "problem": ["p", "q", "p", "p"],
                          "budget_kind": ["seconds"] * 4, "budget": [1.0] * 4, "repetition": [0, 0, 0, 1]})
    got = order_runs(frame, ["c", "a"])
    assert got["planner"].tolist() == ["c", "a", "a", "b"] and got["problem"].tolist() == ["p", "p", "q", "p"]


def test_scenario_is_accepted_for_scenarios_as_plan_and_mission_spell_it():
    from experiments.cli import build_parser

    parser = build_parser()
    one = parser.parse_args(["compare", "--scenario", "city", "--out", "x"])
    many = parser.parse_args(["compare", "--scenarios", "city", "--out", "x"])
    assert one.scenarios == many.scenarios == ["city"]
