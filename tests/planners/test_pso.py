"""The anytime PSO: feasibility on the paper problems, determinism, budgets, callback, warm start."""

from __future__ import annotations

import math

import numpy as np
import pytest

from experiments.scenarios import paper
from planners import Budget, PlanStatus, make
from planners.pso import PSOConfig, PSOPlanner, resample_path


@pytest.fixture(scope="module")
def paper_problems():
    return [paper(s).problem(u) for s in range(4) for u in range(5)]


def test_default_is_feasible_on_every_paper_problem(paper_problems):
    for i, prob in enumerate(paper_problems):
        r = make("pso", seed=i).solve(prob, Budget(evaluations=3000))
        assert r.feasible, i
        assert prob.is_feasible(r.path)
        assert r.cost == pytest.approx(prob.evaluate(r.path)[0][0])


def test_paper_variant_has_the_paper_settings():
    cfg = make("pso-paper").config
    assert (cfg.n_particles, cfg.c_cognitive, cfg.c_social, cfg.constriction) == (20, 0.5, 0.5, 0.5)
    assert cfg.inertia(0) == cfg.inertia(1000) == 0.95
    assert cfg.init == "uniform" and cfg.constraint == "infinite" and cfg.restart_after is None
    assert make("pso", variant="paper").config == cfg


def test_default_beats_paper(paper_problems):
    ratios = []
    for i, prob in enumerate(paper_problems[:6]):
        d = make("pso", seed=i).solve(prob, Budget(evaluations=4000))
        p = make("pso-paper", seed=i).solve(prob, Budget(evaluations=4000))
        ratios.append(p.cost / d.cost)
    assert np.median(ratios) > 1.2


@pytest.mark.parametrize("name", ["pso", "pso-paper"])
def test_same_seed_same_path_bit_for_bit(one_box_problem, name):
    a = make(name, seed=7).solve(one_box_problem, Budget(evaluations=2500))
    b = make(name, seed=7).solve(one_box_problem, Budget(evaluations=2500))
    c = make(name, seed=8).solve(one_box_problem, Budget(evaluations=2500))
    assert np.array_equal(a.path, b.path) and a.cost == b.cost and a.evaluations == b.evaluations
    assert not np.array_equal(a.path, c.path)
    # one planner object solving twice starts from its seed each time
    pl = make(name, seed=7)
    assert np.array_equal(pl.solve(one_box_problem, Budget(evaluations=2500)).path, pl.solve(one_box_problem, Budget(evaluations=2500)).path)


@pytest.mark.parametrize("evals", [1, 59, 60, 61, 1234])
def test_evaluation_budget_is_exact(one_box_problem, evals):
    r = make("pso", seed=0).solve(one_box_problem, Budget(evaluations=evals))
    assert r.evaluations == evals
    assert r.trace[-1, 1] == evals


def test_more_evaluations_never_worse(one_box_problem):
    costs = [make("pso", seed=3).solve(one_box_problem, Budget(evaluations=n)).cost for n in (100, 500, 2000, 8000)]
    assert all(b <= a for a, b in zip(costs, costs[1:]))


def test_time_budget_kept(one_box_problem):
    r = make("pso", seed=0).solve(one_box_problem, Budget(seconds=0.05))
    # overrun at most one iteration plus scheduling noise (a correctness check, not a speed target)
    assert r.wall_s < 0.05 + 0.2
    assert r.status is PlanStatus.BUDGET_EXHAUSTED


def test_trace_monotone(one_box_problem):
    r = make("pso", seed=1).solve(one_box_problem, Budget(evaluations=5000))
    t, e, c = r.trace.T
    assert np.all(np.diff(t) >= 0) and np.all(np.diff(e) >= 0) and np.all(np.diff(c) <= 0)
    assert c[-1] == r.cost


def test_callback_stops(one_box_problem):
    calls = []

    def cb(partial):
        calls.append(partial.iterations)
        return len(calls) >= 3

    r = make("pso", seed=0).solve(one_box_problem, Budget(evaluations=100000), callback=cb)
    assert r.status is PlanStatus.STOPPED_BY_CALLBACK
    assert len(calls) == 3 and r.iterations == 3


def test_initial_path_warm_start(one_box_problem):
    good = make("pso", seed=0).solve(one_box_problem, Budget(evaluations=20000))
    warm = make("pso", seed=1).solve(one_box_problem, Budget(evaluations=60), initial=good.path)
    assert warm.feasible and warm.cost <= good.cost + 1e-9


def test_initial_with_other_number_of_points(one_box_problem):
    p = np.array([one_box_problem.start, [300, 300, 60], [700, 300, 60], one_box_problem.goal])
    r = make("pso", seed=0).solve(one_box_problem, Budget(evaluations=500), initial=p)
    assert r.path.shape == (7, 3)
    assert resample_path(p, 5).shape == (7, 3)
    with pytest.raises(ValueError, match="initial"):
        make("pso").solve(one_box_problem, Budget(evaluations=10), initial=np.zeros((3, 2)))


def test_no_feasible_found_is_reported():
    from planners import Box, Problem, World

    # the goal is enclosed by a shell of boxes: no feasible path exists
    w = World(((0, 100), (0, 100), (0, 100)), [Box(40, 40, 0, 60, 45, 60), Box(40, 55, 0, 60, 60, 60), Box(40, 40, 0, 45, 60, 60), Box(55, 40, 0, 60, 60, 60), Box(40, 40, 55, 60, 60, 60)])
    p = Problem(w, (5, 5, 5), (50, 50, 30), n_waypoints=3)
    r = make("pso", seed=0).solve(p, Budget(evaluations=600))
    assert not r.feasible and math.isinf(r.cost) and r.status is PlanStatus.NO_FEASIBLE_FOUND and r.violation > 0


@pytest.mark.parametrize("kw", [{"n_particles": 1}, {"init": "grid"}, {"constraint": "soft"}, {"velocity_clamp": -1.0}, {"c_social": math.nan}])
def test_bad_config(kw):
    with pytest.raises(ValueError, match="PSOConfig"):
        PSOPlanner(**kw)


def test_unknown_parameter_and_variant():
    with pytest.raises(ValueError, match="unknown parameter"):
        make("pso", swarm=3)
    with pytest.raises(ValueError, match="variant"):
        make("pso", variant="fast")


def test_config_defaults_documented():
    assert PSOConfig().n_particles == 60


def test_paper_params_variant_has_the_paper_swarm_on_the_default_machinery():
    cfg = make("pso-paper-params").config
    paper_cfg = make("pso-paper").config
    for name in ("n_particles", "c_cognitive", "c_social", "constriction", "inertia_start", "inertia_end"):
        assert getattr(cfg, name) == getattr(paper_cfg, name), name
    assert (cfg.n_particles, cfg.c_cognitive, cfg.constriction, cfg.inertia_start) == (20, 0.5, 0.5, 0.95)
    assert cfg.init == "structured" and cfg.constraint == "violation" and cfg.restart_after == 10
    assert make("pso", variant="paper-params").config == cfg
    with pytest.raises(ValueError, match="unknown variant"):
        make("pso", variant="nope")
