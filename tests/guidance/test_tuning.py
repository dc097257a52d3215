"""Corner set, sweep metrics, recommendation, deviation margin, law comparison."""

from __future__ import annotations

import math

import numpy as np
import pytest

from guidance import Gains, UAVParams, deviation_margin, follow, path_deviation
from guidance.laws import NLGL, CarrotChasing, LOSOnly, PurePursuit, comparison_laws
from guidance.law import PursuitLOS
from guidance.tuning import compare_laws, corner_set, evaluate_gains, path_margin, recommend, sweep


def test_corner_set_geometry():
    p = UAVParams()
    cases = corner_set(p)
    assert len(cases) == 8
    for case, ang in zip(cases[:4], (30, 60, 90, 120)):
        d1 = np.diff(case.waypoints, axis=0)
        cos = d1[0] @ d1[1] / (np.linalg.norm(d1[0]) * np.linalg.norm(d1[1]))
        assert math.degrees(math.acos(cos)) == pytest.approx(ang)
        assert case.channel == "horizontal" and case.recoverable
    climb = cases[4].waypoints
    slope = math.atan2(climb[2, 2] - climb[1, 2], climb[2, 0] - climb[1, 0])
    assert slope == pytest.approx(p.max_climb)
    assert not cases[4].recoverable and cases[6].recoverable


@pytest.fixture(scope="module")
def default_rows():
    return evaluate_gains([Gains()], UAVParams())


def test_metrics_are_consistent(default_rows):
    rows = default_rows.set_index("case")
    turns = rows.loc[[f"turn {a} deg" for a in (30, 60, 90, 120)], "max_dev"].to_numpy()
    assert np.all(np.diff(turns) > 0)  # sharper corners deviate more
    assert rows["reached"].all()
    assert (rows["rms_dev"] <= rows["max_dev"]).all()
    assert rows.loc["turn 30 deg", "settle"] < rows.loc["turn 120 deg", "settle"]
    assert rows.loc["turn 120 deg", "peak_bank"] > 45.0  # asks more than the limit ...
    assert rows.loc["turn 30 deg", "peak_bank"] < 45.0
    assert rows.loc["turn 120 deg", "saturated"] > 0.0  # ... so the bank saturates there
    # onto a slope at the climb limit the UAV cannot regain the line: a steady offset
    assert math.isnan(rows.loc[f"level to climb 40 deg", "settle"])
    assert rows.loc[f"level to climb 40 deg", "final_dev"] > 1.0
    assert rows["within_limits"].all()


def test_deviation_margin_is_the_worst_case_and_bounds_the_corner_flights(default_rows):
    m = deviation_margin(Gains(), UAVParams())
    assert m == pytest.approx(default_rows["max_dev"].max())
    # flying a corner case with follow() (aligned start) stays within the margin
    case = corner_set(UAVParams())[2]
    tr = follow(case.waypoints, dt=0.05, heading=0.0, pitch=0.0)
    assert path_deviation(case.waypoints, tr) <= m + 1e-9
    assert path_margin(case.waypoints) == pytest.approx(path_deviation(case.waypoints, tr), rel=1e-9)
    # lower gains deviate more
    assert deviation_margin(Gains(K1=5.0, K2=5.0)) > m


def test_sweep_and_recommend():
    summary, per = sweep([5.0, 10.0, 40.0], [10.0], [0.5], linear=True)
    assert len(summary) == 3 and len(per) == 3 * 8
    assert {"ts_h", "zeta_h", "settle", "max_dev", "meets_limits"} <= set(summary.columns)
    rec = recommend(summary)
    assert rec["meets_limits"]
    ok = summary[summary["meets_limits"]]
    assert rec["settle"] <= ok["settle"].min() * 1.05
    # K1 = 40 asks for more than 45 deg of bank on the 90 deg turn
    assert not summary.set_index("K1").loc[40.0, "meets_limits"]


def test_recommend_needs_a_settling_gain_set():
    summary, _ = sweep([10.0], [10.0], [0.5], linear=False)
    summary.loc[:, "settle"] = float("nan")
    with pytest.raises(ValueError, match="settles"):
        recommend(summary)


def test_law_comparison():
    laws = comparison_laws(Gains(), UAVParams())
    names = [law.name for law in laws]
    assert names[0].startswith("pursuit+LOS") and any("NLGL" in n for n in names)
    table, per = compare_laws(laws, UAVParams())
    t = table.set_index("law")
    paper = t.loc[names[0]]
    assert math.isfinite(paper["settle"]) and paper["settled_cases"] == "6/6"
    los = t.loc["LOS only"]
    assert math.isnan(los["settle"]) and los["rms_xtrack"] > 5 * paper["rms_xtrack"]  # no damping
    assert t.loc["pure pursuit", "rms_xtrack"] > paper["rms_xtrack"]
    assert (table["effort"] > 0).all()


def test_carrot_chasing_matches_the_paper_law_near_the_path():
    """With lookahead K1/R1 carrot chasing has the paper law's linearization: same small-offset response."""
    w = np.array([[0.0, 0.0, 100.0], [3000.0, 0.0, 100.0]])
    g = Gains()
    a = follow(w, dt=0.05, start=[0, 1.0, 100], t_max=30.0, gains=g)
    b = follow(w, dt=0.05, start=[0, 1.0, 100], t_max=30.0, gains=g, law=CarrotChasing(g.K1, g.K2, g.K1 / g.R1))
    np.testing.assert_allclose(a.states[:, 1], b.states[:, 1], atol=0.02)


def test_nlgl_l1_distance_and_laws_are_vectorized():
    p = UAVParams()
    assert float(NLGL(period=17.0, damping=0.75).l1(p)) == pytest.approx(0.75 * 17 * 12 / math.pi)
    s = np.array([[0, 5, 100, 0.1, 0.0], [0, -5, 95, -0.1, 0.05]])
    a = np.array([[0, 0, 100.0]] * 2)
    b = np.array([[500, 0, 100.0]] * 2)
    for law in (PursuitLOS(), PurePursuit(), LOSOnly(), CarrotChasing(), NLGL()):
        ah, av = law.accelerations(s, a, b, p)
        assert ah.shape == (2,) and av.shape == (2,)
        assert ah[0] < 0 < ah[1]  # every law turns back toward the line
