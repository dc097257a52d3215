"""The first-call benchmark script (experiments.first_call): its child process and its table."""

from __future__ import annotations

import pytest

from experiments import first_call


def test_default_planners_are_the_builtins():
    names = first_call.default_planners()
    assert names[:5] == ["pso", "pso-paper", "de", "nlp", "pso+nlp"]
    assert all(n.startswith("ompl:") for n in names[5:])


def test_one_fresh_process_reports_both_solves():
    r = first_call.measure("pso", 0.05, cold=False)  # the caches stay: this only checks the plumbing
    assert len(r["walls"]) == 2 and len(r["wall_s"]) == 2 and r["evaluations"] > 0
    assert all(w >= s for w, s in zip(r["walls"], r["wall_s"]))  # the caller's time includes the run's
    assert r["import_s"] > 0 and r["make_s"] > 0


def test_table_gives_medians_and_worst_in_milliseconds():
    runs = [{"walls": [0.31, 0.30], "import_s": 0.5, "make_s": 1.0}, {"walls": [0.35, 0.302], "import_s": 0.5, "make_s": 2.0},
            {"walls": [0.32, 0.301], "import_s": 0.5, "make_s": 3.0}]
    cached = [{"walls": [0.3, 0.3], "import_s": 0.2, "make_s": 0.1}] * 3
    text = first_call.table({"pso": runs}, {"pso": cached}, 0.3)
    assert text.splitlines()[2] == "| pso | +20 / +50 | +1 / +2 | 2.50 / 0.30 |"


def test_bad_arguments_exit_2(capsys):
    with pytest.raises(SystemExit) as exc:
        first_call.main(["--runs", "0"])
    assert exc.value.code == 2
