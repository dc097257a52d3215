"""The symbolic Eq. 1 (planners.cost.path_cost_casadi) agrees with the numpy one."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from planners import CostModel, path_cost
from planners.cost import path_cost_casadi


@pytest.mark.parametrize("k_c,k_d", [(2.0, 0.5), (0.0, 0.0), (1.0, 1.0), (0.3, 0.9), (5.0, 0.0)])
def test_numeric_paths_agree_with_eq1(k_c, k_d):
    rng = np.random.default_rng(1)
    cm = CostModel(k_c, k_d)
    for _ in range(50):
        k = int(rng.integers(2, 9))
        p = rng.uniform(-500, 500, size=(k, 3))
        want = path_cost(p, cm)
        assert float(path_cost_casadi(p, cm)) == pytest.approx(want, rel=1e-12, abs=1e-9)
        # the slack form with a_k = |dz_k| is Eq. 1 exactly
        a = ca.DM(np.abs(np.diff(p[:, 2])))
        assert float(path_cost_casadi(ca.DM(p), cm, abs_dz=a)) == pytest.approx(want, rel=1e-12, abs=1e-9)
        # the smoothed form is within sqrt(eps) per segment
        got = float(path_cost_casadi(p, cm, eps=1e-8))
        assert abs(got - want) <= (k - 1) * (1 + cm.k_c + cm.k_d) * 1e-4


def test_symbolic_expression_and_slack_minimum():
    """At the NLP's optimum the slacks sit at |dz|: minimising over a >= |dz| gives Eq. 1."""
    cm = CostModel(2.0, 0.5)
    p = np.array([[0.0, 0.0, 50.0], [100.0, 20.0, 300.0], [400.0, -30.0, 120.0], [600.0, 0.0, 60.0]])
    P = ca.SX.sym("P", 4, 3)
    a = ca.SX.sym("a", 3)
    f = ca.Function("f", [P, a], [path_cost_casadi(P, cm, abs_dz=a)])
    dz = np.diff(p[:, 2])
    exact = path_cost(p, cm)
    assert float(f(p, np.abs(dz))) == pytest.approx(exact, rel=1e-13)
    # any feasible larger slack costs more (k_c > k_d), so the minimum is Eq. 1
    assert float(f(p, np.abs(dz) + 1.0)) > exact
    # the gradient of the smooth form exists at a zero-length segment
    g = ca.Function("g", [P], [ca.gradient(path_cost_casadi(P, cm, eps=1e-9), P)])
    q = p.copy()
    q[1] = q[0]
    assert np.all(np.isfinite(np.array(g(q))))


def test_bad_input():
    with pytest.raises(ValueError, match="shape"):
        path_cost_casadi(np.zeros((1, 3)))
    with pytest.raises(ValueError, match="abs_dz"):
        path_cost_casadi(ca.DM(np.zeros((3, 3))), abs_dz=ca.DM([1.0]))
    with pytest.raises(ValueError, match="eps"):
        path_cost_casadi(np.zeros((3, 3)), eps=-1.0)


def test_agrees_with_the_shared_model_on_feasible_paths():
    """On feasible paths (the NLP's results on paper problems) the symbolic cost is
    the cost problem.evaluate reports."""
    from experiments.scenarios import paper
    from planners import Budget, make

    for uav in range(3):
        p = paper(0).problem(uav)
        r = make("nlp").solve(p, Budget(evaluations=20))
        assert r.feasible
        cost, viol = p.evaluate(r.path[None])
        assert viol[0] == 0.0
        assert float(path_cost_casadi(r.path, p.cost)) == pytest.approx(float(cost[0]), rel=1e-12)
