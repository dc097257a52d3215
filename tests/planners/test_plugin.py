"""Planner plugins: an outside package registers planners through the entry-point group.

The example package ``tests/plugin_example`` is pip-installed into a temporary
``--target`` directory (so the test environment itself is not changed); a fresh
Python process with that directory on its path must then find its two planners
through ``planners.available()`` and ``planners.make()`` and solve a problem with
them: ``straight-lift-search`` implements only the template's ``search`` method,
``straight-lift`` overrides ``solve``; they give the same path. The planner contract
suite must pass for both kinds. (The registry reads entry points once per process,
hence the subprocesses.)
"""

from __future__ import annotations

import importlib.metadata
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
PLUGIN = ROOT / "tests" / "plugin_example"


def _pip_install(target: Path) -> None:
    base = [sys.executable, "-m", "pip", "install", "--no-deps", "-q", "--target", str(target)]
    attempts = [base + ["--no-build-isolation", str(PLUGIN)], base + [str(PLUGIN)]]
    errors = []
    for cmd in attempts:
        # without build isolation the environment's setuptools must be able to build a
        # wheel (setuptools >= 70.1, or the wheel package); otherwise pip gets setuptools
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
        if proc.returncode == 0:
            return
        errors.append((proc.stderr or proc.stdout).strip().splitlines()[-3:])
    pytest.fail(f"could not pip-install {PLUGIN}: {errors}")


@pytest.fixture(scope="module")
def plugin_path(tmp_path_factory) -> Path:
    target = tmp_path_factory.mktemp("plugin_site")
    _pip_install(target)
    return target


def _env(path: Path) -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(path), str(ROOT)] + ([env["PYTHONPATH"]] if env.get("PYTHONPATH") else []))
    return env


def test_entry_point_is_declared(plugin_path):
    eps = [
        ep
        for dist in importlib.metadata.distributions(path=[str(plugin_path)])
        for ep in dist.entry_points
        if ep.group == "uavplan.planners"
    ]
    assert sorted((ep.name, ep.value) for ep in eps) == [
        ("straight-lift", "uavplan_example_plugin:StraightLiftPlanner"),
        ("straight-lift-search", "uavplan_example_plugin:StraightLiftSearch"),
    ]


SCRIPT = r"""
import json
from planners import Box, Budget, PlannerBase, Problem, World, available, make, spec
world = World(((0, 1000), (0, 1000), (0, 600)), [Box.from_footprint(500, 500, 200, 200, 400)])
problem = Problem(world, (50, 500, 60), (950, 500, 60))
out = {"available": available()}
for name in ("straight-lift", "straight-lift-search"):
    planner = make(name, batch=4)
    result = planner.solve(problem, Budget(evaluations=32))
    out[name] = {
        "source": spec(name).source,
        "template": type(planner).solve is PlannerBase.solve,
        "feasible": result.feasible,
        "exact": problem.is_feasible(result.path),
        "path": result.path.tolist(),
        "evaluations": result.evaluations,
        "iterations": result.iterations,
        "planner": result.planner,
    }
print(json.dumps(out))
"""


def test_found_by_available_and_make(plugin_path):
    proc = subprocess.run(
        [sys.executable, "-c", SCRIPT], capture_output=True, text=True, env=_env(plugin_path), timeout=300, cwd=ROOT
    )
    assert proc.returncode == 0, proc.stderr
    info = json.loads(proc.stdout.strip().splitlines()[-1])
    assert {"straight-lift", "straight-lift-search", "pso"} <= set(info["available"])
    for name, template in (("straight-lift", False), ("straight-lift-search", True)):
        got = info[name]
        assert got["source"] == "entry-point" and got["template"] is template
        assert got["feasible"] and got["exact"]
        assert got["evaluations"] == 32 and got["iterations"] == 8
        assert got["planner"] == name
    assert info["straight-lift"]["path"] == info["straight-lift-search"]["path"]


def test_not_available_without_the_plugin():
    """Without the plugin on the path the name is unknown (and make says so clearly)."""
    from planners import available, make

    if "straight-lift" in available():  # pragma: no cover - the plugin is installed for real
        pytest.skip("uavplan-example-plugin is installed in this environment")
    with pytest.raises(ValueError, match="unknown planner 'straight-lift'"):
        make("straight-lift")


def test_plugin_passes_the_contract_suite(plugin_path):
    proc = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", str(ROOT / "tests" / "planners" / "test_contract.py"), "-k", "straight-lift"],
        capture_output=True,
        text=True,
        env=_env(plugin_path),
        timeout=600,
        cwd=ROOT,
    )
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-2000:]
    summary = proc.stdout.strip().splitlines()[-1]
    # every contract test ran for both plugin planners, the search method and the solve
    # override ("-k straight-lift" selects both; they declare themselves anytime: nothing skipped)
    n_tests = sum(1 for line in (ROOT / "tests" / "planners" / "test_contract.py").read_text().splitlines() if line.startswith("def test_"))
    assert summary.startswith(f"{2 * n_tests} passed"), summary


def test_readme_example_planner_runs():
    """The smallest planner of README.md ("Writing a planner") works as printed."""
    from planners import available

    text = (ROOT / "README.md").read_text()
    section = text.split("## Writing a planner", 1)[1]
    code = section.split("```python", 1)[1].split("```", 1)[0]
    namespace: dict = {}
    from planners import registry

    try:
        exec(compile(code, "README.md", "exec"), namespace)
        assert "random-search" in available()
        _check_random_search(namespace["planner"])
    finally:  # leave the process registry as it was for the other tests
        registry._REGISTRY._specs.pop("random-search", None)


def _check_random_search(planner) -> None:
    import numpy as np

    from planners import Box, Budget, PlanStatus, Problem, World

    world = World(((0, 1000), (0, 1000), (0, 600)), [Box.from_footprint(500, 500, 200, 200, 400)])
    problem = Problem(world, (50, 500, 60), (950, 500, 60), n_waypoints=2)
    result = planner.solve(problem, Budget(evaluations=2000))
    assert result.evaluations == 2000 and result.feasible and problem.is_feasible(result.path)
    again = planner.solve(problem, Budget(evaluations=2000))
    np.testing.assert_array_equal(result.path, again.path)
    stopped = planner.solve(problem, Budget(evaluations=2000), callback=lambda partial: True)
    assert stopped.status is PlanStatus.STOPPED_BY_CALLBACK and stopped.iterations == 1
