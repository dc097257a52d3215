"""experiments.stats on synthetic runs whose answer is known."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pandas as pd
import pytest

from experiments.stats import family_of, group_tests, holm, median_ci, stats_markdown, summary_table, wilson_ci


def runs(planners: dict[str, float], *, problems: int = 6, reps: int = 5, noise: float = 0.002, seed: int = 0,
         fail: dict[str, float] | None = None, identical: bool = False) -> pd.DataFrame:
    """Runs of planners whose cost is ``base * (1 + offset + |noise|)``; ``identical``: all planners
    share the noise of each block (the same costs); ``fail``: probability of no feasible path."""
    rng = np.random.default_rng(seed)
    rows = []
    for prob in range(problems):
        base = 1000.0 + 37.0 * prob
        for rep in range(reps):
            shared = abs(rng.normal(0.0, noise))
            for name, offset in planners.items():
                e = shared if identical else abs(rng.normal(0.0, noise))
                feasible = rng.random() >= (fail or {}).get(name, 0.0)
                rows.append(dict(problem=f"fam-s{prob}-u0", planner=name, budget_kind="evaluations", budget=2000.0,
                                 repetition=rep, feasible=feasible, cost=base * (1 + offset + e) if feasible else math.inf))
    return pd.DataFrame(rows)


def prepared(frame):
    from experiments.stats import _prepare

    return _prepare(frame, None)


def test_a_clearly_better_planner_is_significant():
    df = runs({"good": 0.0, "bad": 0.03, "worse": 0.06})
    t = group_tests(prepared(df), ["good", "bad", "worse"])
    assert t.blocks == 30 and t.friedman_p < 1e-6
    assert all(p.significant for p in t.pairs)
    assert {(p.a, p.b): p.better for p in t.pairs} == {("good", "bad"): "good", ("good", "worse"): "good",
                                                      ("bad", "worse"): "bad"}
    md = stats_markdown(df, planners=["good", "bad", "worse"])
    assert "the planners differ at 0.05" in md and "| good vs bad | 30 | 30 : 0 |" in md and "yes: good better" in md


def test_identical_planners_are_not_significant():
    df = runs({"a": 0.0, "b": 0.0, "c": 0.0}, seed=3)
    t = group_tests(prepared(df), ["a", "b", "c"])
    assert t.friedman_p > 0.05 and not any(p.significant for p in t.pairs)
    assert "no significant difference between the planners" in stats_markdown(df)


def test_all_equal_results_give_no_test_and_no_nan():
    df = runs({"a": 0.0, "b": 0.0, "c": 0.0}, identical=True)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        md = stats_markdown(df)
        t = group_tests(prepared(df), ["a", "b", "c"])
    assert math.isnan(t.friedman_p) and "same result in every block" in t.friedman_note
    assert all(p.p == 1.0 and not p.significant and p.note == "identical in every block" for p in t.pairs)
    assert "not run, every planner has the same result in every block" in md
    assert "nan" not in md.lower()


def test_failures_rank_last_and_degenerate_groups_read_as_text():
    df = runs({"solid": 0.0, "flaky": 0.0}, fail={"flaky": 0.6}, seed=5)
    t = group_tests(prepared(df), ["solid", "flaky"])
    assert math.isnan(t.friedman_p) and "three or more planners" in t.friedman_note
    (pair,) = t.pairs
    assert pair.better == "solid"
    s = summary_table(df).set_index("planner")
    assert s.loc["flaky", "ratio_median"] == math.inf and s.loc["flaky", "ratio_high"] == math.inf
    one = stats_markdown(df[df["planner"] == "solid"])
    assert "One planner: nothing to compare." in one
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        few = stats_markdown(runs({"a": 0.0, "b": 0.05}, problems=1, reps=3))
    assert "too few to reach 0.05" in few and "nan" not in few.lower()
    assert "_No runs._" in stats_markdown(df.iloc[0:0])


def test_wilson_interval_of_0_and_10_out_of_10():
    lo, hi = wilson_ci(0, 10)
    assert lo == 0.0 and hi == pytest.approx(0.2775, abs=1e-4)  # z^2 / (n + z^2) with z = 1.96
    lo, hi = wilson_ci(10, 10)
    assert lo == pytest.approx(0.7225, abs=1e-4) and hi == 1.0
    assert all(math.isnan(x) for x in wilson_ci(0, 0))
    md = stats_markdown(runs({"a": 0.0}, problems=2, reps=5, fail={"a": 1.0}))
    assert "0/10 = 0% [0%, 28%]" in md


def test_bootstrap_interval_is_seeded_and_covers_the_median():
    v = np.random.default_rng(0).normal(1.01, 0.01, 40)
    a = median_ci(v, np.random.default_rng(7))
    b = median_ci(v, np.random.default_rng(7))
    assert a == b and a[1] < a[0] < a[2] and a[2] - a[1] < 0.02
    assert median_ci([1.0, 1.0, 1.0], np.random.default_rng(0)) == (1.0, 1.0, 1.0)
    med, lo, hi = median_ci([1.0, 1.1, math.inf, math.inf, math.inf], np.random.default_rng(0))
    assert med == math.inf and hi == math.inf and lo >= 1.0
    # the interval of a group does not depend on the other groups in the frame
    df = runs({"a": 0.0, "b": 0.01})
    both = summary_table(df, seed=1).set_index("planner")
    alone = summary_table(df[df["planner"] == "a"], best=prepared(df).groupby("problem")["best_known"].first(),
                          seed=1).set_index("planner")
    assert both.loc["a", ["ratio_low", "ratio_high"]].tolist() == alone.loc["a", ["ratio_low", "ratio_high"]].tolist()


def test_holm_by_hand():
    assert holm([0.01, 0.04, 0.03]).tolist() == pytest.approx([0.03, 0.06, 0.06])
    assert holm([0.5, 0.9]).tolist() == [1.0, 1.0]
    assert holm([]).size == 0


def test_family_of_problem_ids_and_a_family_column():
    assert family_of("paper-s0-u3") == "paper" and family_of("corridor-u0") == "corridor"
    assert family_of("city-grid") == "city-grid"
    df = runs({"a": 0.0, "b": 0.01}).assign(family="walls")
    assert "### walls, 2000 evaluations" in stats_markdown(df)
