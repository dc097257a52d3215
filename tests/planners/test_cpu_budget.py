"""Budget(cpu_seconds=...): the planner's own CPU time, not the wall clock."""

from __future__ import annotations

import time

import pytest

from planners import Box, Budget, Problem, World, make
from planners.base import Run


def _problem():
    return Problem(World(((0, 1000), (0, 1000), (0, 300)), [Box.from_footprint(500, 500, 100, 100, 200)]),
                   (50, 500, 100), (950, 500, 100))


def test_cpu_budget_does_not_run_while_the_process_waits():
    run = Run(_problem(), Budget(cpu_seconds=0.05))
    time.sleep(0.2)  # wall time passes, CPU time of this process (almost) does not
    assert not run.should_stop()
    t0 = time.process_time()
    while time.process_time() - t0 < 0.06:
        pass
    assert run.should_stop()
    assert run.remaining_seconds() == 0.0


def test_cpu_budget_validation_and_description():
    assert Budget(cpu_seconds=2).cpu_seconds == 2.0
    assert Budget(cpu_seconds=0.5).describe() == "0.5 cpu s"
    for bad in (-1.0, float("nan"), "1", True):
        with pytest.raises(ValueError):
            Budget(cpu_seconds=bad)


@pytest.mark.parametrize("name", ["pso", "pso+nlp", "de"])
def test_planners_stop_on_a_cpu_budget(name):
    t0 = time.process_time()
    res = make(name, seed=0).solve(_problem(), Budget(cpu_seconds=0.2))
    assert res.feasible and res.evaluations > 0
    assert time.process_time() - t0 < 20.0  # it ends (generous: compilation, a loaded machine)
