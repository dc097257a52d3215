"""``python -m experiments.curvature_study``: the side by side of OMPL's Vana-Owen planners and the flyable model."""

from __future__ import annotations

import math

import pandas as pd
import pytest

from experiments import curvature_study as study


def test_flown_spec_builds_the_study_problems():
    base = study.study_problems([0], ["wall"], max_uavs=1)
    assert [p.problem_id for p in base] == ["paper-s0-u0", "wall-u0"]
    flown = study.FlownSpec.of(base[1], clearance=3.0, turn_radius=20.0)
    poly = study.FlownSpec.of(base[1], clearance=3.0, turn_radius=None)
    assert (flown.problem_id, poly.problem_id) == ("wall-u0-R20", "wall-u0-poly")
    p, q = flown.build(), poly.build()
    assert p.clearance == q.clearance == 3.0  # the wall scenario's own clearance is 5 m
    assert p.turn_radius == 20.0 and q.turn_radius is None and q.start_heading is None
    d = p.goal - p.start
    assert p.start_heading == pytest.approx(math.atan2(d[1], d[0]))


def test_summarize_ratios_to_the_best_reference():
    rows = [
        # reference: best polyline cost 100 on problem a (two seeds), 200 on b
        ("a-poly", "pso+nlp", 5.0, True, 100.0), ("a-poly", "pso+nlp", 5.0, True, 110.0),
        ("b-poly", "pso+nlp", 5.0, True, 200.0),
        ("a-R20", "ompl-vo:BITstar", 2.0, True, 150.0), ("b-R20", "ompl-vo:BITstar", 2.0, False, math.inf),
        ("a-R20", "pso", 2.0, True, 102.0), ("b-R20", "pso", 2.0, True, 206.0),
    ]
    frame = pd.DataFrame(rows, columns=["problem", "planner", "budget", "feasible", "cost"])
    table = study.summarize(frame, [2.0]).set_index("planner")
    bit = table.loc["ompl-vo:BITstar"]
    assert (bit.runs, bit.solved, bit.success_pct, bit.median_ratio) == (2, 1, 50.0, 1.5)
    pso = table.loc["pso"]
    assert pso.success_pct == 100.0 and pso.median_ratio == pytest.approx(1.025) and pso.max_ratio == pytest.approx(1.03)
    assert table.loc["ompl-vo:RRTstar"].runs == 0
    ref = table[table.model == "polyline (reference)"].iloc[0]
    assert ref.runs == 3 and ref.median_ratio == pytest.approx(1.0)


@pytest.mark.ompl
def test_runs_end_to_end(tmp_path, capsys):
    out = tmp_path / "study"
    code = study.main(["--paper-seeds", "0", "--scenarios", "", "--max-uavs", "1", "--seeds", "1",
                       "--budgets", "0.3", "--workers", "1", "--out", str(out)])
    assert code == 0
    table = pd.read_csv(out / "table.csv")
    assert list(table.planner) == [*study.VANA_OWEN, *study.FLYABLE, study.REFERENCE]
    assert (table.runs == 1).all()
    assert table.iloc[-1].median_ratio == pytest.approx(1.0)  # the reference against itself
    runs = pd.read_csv(out / "runs.csv")
    assert sorted(runs.problem.unique()) == ["paper-s0-u0-R20", "paper-s0-u0-poly"]
    assert len(runs) == 5 and (runs.status != "error").all()
    assert "median cost / best polyline" in (out / "table.md").read_text()
    assert "ompl-vo:BITstar" in capsys.readouterr().out
    # the report makes the same table from the store, with the command that filled it
    md = study.report_markdown(out)
    assert md.endswith((out / "table.md").read_text())
    assert "5 runs" in md and "`python -m experiments.curvature_study --paper-seeds 0" in md


def test_the_report_says_how_to_run_a_missing_study(tmp_path):
    md = study.report_markdown(tmp_path / "none")
    assert md.startswith("_Not run: `python -m experiments.curvature_study --seeds 3") and str(tmp_path / "none") in md


@pytest.mark.parametrize(
    "argv",
    [["--budgets", "-1"], ["--budgets", "x"], ["--scenarios", "nosuch"], ["--paper-seeds", "", "--scenarios", ""],
     ["--max-uavs", "0"], ["--turn-radius", "5"], ["--workers", "0"]],
)
def test_bad_input_exits_2_and_writes_nothing(tmp_path, capsys, argv):
    out = tmp_path / "bad"
    assert study.main([*argv, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("curvature_study: ")
    assert not out.exists()
