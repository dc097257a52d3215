"""The report modules' text helpers: their branches (their size rules: tests/test_structure.py)."""

from __future__ import annotations

import argparse
import math

import pandas as pd
import pytest

def test_grid_summary_branches():
    from experiments.report_guidance import _grid_summary

    grid = pd.DataFrame({"K": [5.0, 10.0], "R": [0.25, 1.0], "difference": [0.05, 0.2], "cause": ["", "saturation"]})
    assert _grid_summary(grid) == (
        "Largest difference 20.0 % at K = 10, R = 1 (saturation). 1 gain sets differ by 15 % or more."
    )
    grid = grid.assign(difference=[0.05, 0.1], cause=["", ""])
    assert _grid_summary(grid) == "Largest difference 10.0 % at K = 10, R = 1. Every gain set agrees within 15 %."


def test_settling_summary_branches():
    from experiments.report_guidance import _settling_summary

    summ = pd.DataFrame({"K1": [1.0, 2.0], "K2": [3.0, 4.0], "R1": [0.5, 0.25], "settle": [4.0, 6.5]})
    assert _settling_summary(summ) == (
        "0 gain sets never settle on some corner; the slowest that settles is K1 = 2, K2 = 4, R = 0.25 (6.5 s)."
    )
    many = pd.DataFrame({"K1": range(5), "K2": 1.0, "R1": 1.0, "settle": math.nan})
    text = _settling_summary(many)
    assert text.startswith("5 gain sets never settle on some corner (K1 = 0/K2 = 1/R = 1, ")
    assert text.endswith("K1 = 3/K2 = 1/R = 1, ...).")


def test_law_texts_branches():
    from experiments.report_guidance import _law_ranking, _tighter_than_paper

    laws = pd.DataFrame(
        {"law": ["paper", "nlgl", "los"], "rms_xtrack": [1.0, 0.5, 2.0], "settle": [3.0, 2.0, math.inf]}
    )
    assert _law_ranking(laws) == (
        "Ranked by RMS deviation: nlgl (0.50 m), paper (1.00 m), los (2.00 m). Never settling on some corner: los. "
    )
    assert _tighter_than_paper(laws) == "Tighter (RMS more than 5 % lower) than the paper's law here: nlgl."
    laws = laws.assign(rms_xtrack=[1.0, 0.97, 2.0], settle=[3.0, 2.0, 1.0])
    assert _law_ranking(laws) == "Ranked by RMS deviation: nlgl (0.97 m), paper (1.00 m), los (2.00 m). "
    assert _tighter_than_paper(laws) == "No other law tracks more than 5 % tighter (RMS) than the paper's here."


@pytest.mark.parametrize(
    "quick, expected",
    [
        (False, "uavplan compare --scenarios paper --scenario-seeds 0,1,2,3 --planners pso,pso-paper "
                "--budgets 0.1,0.5,2 --seeds 1 --out results/compare"),
        (True, "uavplan compare --scenarios paper --scenario-seeds 0 --planners pso,pso-paper "
               "--evaluation-budgets 200,600 --seeds 2 --out results/compare"),
    ],
)
def test_reproduce_commands(quick, expected):
    from experiments.commands.report import _make_plan, _reproduce_md

    plan = _make_plan(argparse.Namespace(quick=quick, planners=["pso", "pso-paper"]))
    md = _reproduce_md(plan, "python run.py")
    assert md.splitlines()[1] == "uavplan report --out results"
    assert expected in md.splitlines()
    assert _reproduce_md(plan, "uavplan report --quick").splitlines()[1] == "uavplan report --quick"
