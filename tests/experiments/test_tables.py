"""Table statistics on a hand-made results table, every number worked out by hand."""

from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd
import pytest

from experiments.tables import (
    anytime_table,
    best_known,
    fmt3,
    fmt_ratio,
    fmt_rate,
    quantile,
    table_markdown,
    time_to_within,
)


def run(problem, planner, cost, trace, status=None):
    feasible = math.isfinite(cost)
    tr = None if trace is None else json.dumps([[t, e, None if not math.isfinite(c) else c] for t, e, c in trace])
    first = [r for r in (trace or []) if math.isfinite(r[2])]
    return {
        "key": f"{problem}/{planner}/{cost}/{status}",
        "problem": problem,
        "planner": planner,
        "budget_kind": "seconds",
        "budget": 1.0,
        "status": status or ("budget_exhausted" if feasible else "no_feasible_found"),
        "feasible": feasible,
        "cost": cost,
        "time_to_first_feasible_s": first[0][0] if first else None,
        "evaluations_to_first_feasible": first[0][1] if first else None,
        "trace": tr,
    }


INF = math.inf


@pytest.fixture
def frame():
    rows = [
        run("P1", "A", 100.0, [(0.1, 10, 120.0), (0.3, 30, 103.0), (0.5, 50, 100.0), (1.0, 100, 100.0)]),
        run("P1", "A", 110.0, [(0.2, 20, 110.0), (1.0, 100, 110.0)]),
        run("P2", "A", 50.0, [(0.05, 5, 50.0), (1.0, 100, 50.0)]),
        run("P2", "A", 52.0, [(0.1, 10, 60.0), (0.6, 60, 52.0), (1.0, 100, 52.0)]),
        run("P1", "B", INF, [(1.0, 100, INF)]),
        run("P1", "B", 104.0, [(0.4, 40, 104.0), (1.0, 100, 104.0)]),
        run("P2", "B", 51.0, [(0.2, 20, 51.0), (1.0, 100, 51.0)]),
        run("P2", "B", INF, None, status="error"),
    ]
    return pd.DataFrame(rows)


def test_best_known(frame):
    b = best_known(frame)
    assert b.to_dict() == {"P1": 100.0, "P2": 50.0}


def test_table_by_hand(frame):
    t = anytime_table(frame).set_index("planner")
    a, b = t.loc["A"], t.loc["B"]
    # A: costs 50, 52, 100, 110
    assert a["runs"] == 4 and a["errors"] == 0 and a["success_rate"] == 1.0
    assert a["cost_median"] == pytest.approx(76.0)
    assert a["cost_q25"] == pytest.approx(51.5)
    assert a["cost_q75"] == pytest.approx(102.5)
    # ratios 1.0, 1.0, 1.04, 1.1
    assert a["ratio_median"] == pytest.approx(1.02)
    assert a["ratio_q25"] == pytest.approx(1.0)
    assert a["ratio_q75"] == pytest.approx(1.055)
    assert a["ttff_median_s"] == pytest.approx(0.1) and a["ttff_median_evals"] == pytest.approx(10)
    # within 5 %: 103 at 0.3 s (P1, target 105), 50 at 0.05 s, 52 at 0.6 s (P2, target 52.5)
    assert a["within5_rate"] == pytest.approx(0.75)
    assert a["within5_median_s"] == pytest.approx(0.3) and a["within5_median_evals"] == pytest.approx(30)
    # within 1 %: 100 at 0.5 s, 50 at 0.05 s
    assert a["within1_rate"] == pytest.approx(0.5)
    assert a["within1_median_s"] == pytest.approx(0.275) and a["within1_median_evals"] == pytest.approx(27.5)
    # B: costs 51, 104, inf, inf (one infeasible, one error)
    assert b["runs"] == 4 and b["errors"] == 1 and b["success_rate"] == 0.5
    assert b["cost_median"] == INF and b["cost_q75"] == INF
    assert b["cost_q25"] == pytest.approx(51 + 0.75 * 53)
    assert b["ratio_median"] == INF and b["ratio_q25"] == pytest.approx(1.035)
    assert b["ttff_median_s"] == pytest.approx(0.3)
    assert b["within5_rate"] == pytest.approx(0.5) and b["within5_median_s"] == pytest.approx(0.3)
    assert b["within1_rate"] == 0.0 and math.isnan(b["within1_median_s"])


def test_best_known_from_a_larger_store(frame):
    """Tabulating a subset against the best-known costs of the whole store."""
    best = pd.Series({"P1": 50.0, "P2": 50.0})
    t = anytime_table(frame[frame["planner"] == "A"], best)
    assert t.loc[0, "ratio_q25"] == pytest.approx(1.03)
    assert t.loc[0, "ratio_median"] == pytest.approx((1.04 + 2.0) / 2)


def test_markdown_is_for_people(frame):
    md = table_markdown(anytime_table(frame))
    lines = md.strip().splitlines()
    assert lines[0].startswith("| planner | budget |") and len(lines) == 4
    assert "| A | 1 s | 4 | 100% | 76.0 [51.5, 102] | 1.0200 [1.0000, 1.0550] | 0.100 | 75%, 0.300 | 50%, 0.275 |" in md
    assert "| B | 1 s | 4 (1 errors) | 50% | inf [90.8, inf] |" in md
    assert "0%, —" in md


def test_quantile_with_inf():
    assert quantile([3.0, 1.0, 2.0], 0.5) == 2.0
    assert quantile([1.0, 2.0, 3.0, INF], 0.5) == 2.5
    assert quantile([1.0, INF, INF], 0.5) == INF
    assert quantile([1.0, INF], 0.0) == 1.0
    assert quantile([INF, INF], 0.5) == INF  # numpy gives nan here
    assert math.isnan(quantile([], 0.5))
    with pytest.raises(ValueError):
        quantile([1.0], 1.5)
    x = np.random.default_rng(0).normal(size=31)
    for q in (0.1, 0.25, 0.5, 0.9):
        assert quantile(x, q) == pytest.approx(np.quantile(x, q))


def test_time_to_within():
    tr = np.array([[0.1, 10, INF], [0.2, 20, 12.0], [0.4, 40, 10.0]])
    assert time_to_within(tr, 12.0) == (0.2, 20.0)
    assert time_to_within(tr, 9.0) == (INF, INF)
    assert time_to_within(tr, math.nan) == (INF, INF)


def test_formatting():
    assert fmt3(1234.5) == "1230" and fmt3(1.0) == "1.00" and fmt3(0.012345) == "0.0123"
    assert fmt3(INF) == "inf" and fmt3(math.nan) == "—" and fmt3(2.5e6) == "2.5e+06"
    assert fmt_ratio(1.00057) == "1.0006" and fmt_ratio(1.0048) == "1.0048" and fmt_ratio(2.5) == "2.5000"
    assert fmt_ratio(INF) == "inf" and fmt_ratio(math.nan) == "—"
    assert fmt_rate(0.95) == "95%" and fmt_rate(0.05) == "5.0%" and fmt_rate(0.0) == "0%"
