"""The planner template changes no result: same seed and evaluation budget, same run, bit for bit.

``tests/planners/data/template_reference.npz`` holds what the planners returned
*before* ``PlannerBase.solve`` became the one template (recorded on commit 2045c43
by running this file as a script: ``python tests/planners/test_template_reference.py
--record``). For every case the test solves again and compares the path, the cost,
the evaluations, the iterations, the status, the message, the trace (evaluation and
best-cost columns: the elapsed seconds differ run to run) and the extras that do
not hold seconds, all exactly.

The problems are stored in the fixture as arrays (bounds, boxes, start, goal), so a
change of the paper's world generator does not change what is compared; they are the
paper's scenario (``experiments.scenarios.paper``) seeds 0 and 1, UAVs 0, 2 (seed 0)
and 1, 4 (seed 1), plus one with 3 free waypoints and one with none.

Cases (for each of pso, pso-paper, pso-paper-params, de, nlp, pso+nlp): the four
paper problems at 3000 and 20000 evaluations; ``initial=`` a detour path on two
problems at 3000 evaluations and on one at 20000; a callback that stops the run at its third call
(20000 evaluations); an explicit ``rng=``; 3 free waypoints; 0 free waypoints.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

from planners import Box, Budget, Problem, World, make

DATA = Path(__file__).resolve().parent / "data" / "template_reference.npz"

PLANNERS = ("pso", "pso-paper", "pso-paper-params", "de", "nlp", "pso+nlp")

#: (scenario seed, uav, n_waypoints)
PROBLEMS = ((0, 0, 5), (0, 2, 5), (1, 1, 5), (1, 4, 5), (0, 3, 3), (1, 0, 0))

#: extras that hold seconds (set-up time, per-phase seconds), not compared
TIMED_EXTRAS = ("setup_s", "phase_log")

#: The one intended change: without free waypoints the template answers every waypoint
#: planner with the straight line (one evaluation, one iteration); the NLP used to run
#: a refinement that did nothing (no iteration, its own message and extras). Path,
#: trace, cost, evaluations and status are unchanged.
CHANGED = {
    "nlp-p5-e3000-s4": {"iterations": 1, "message": "no free waypoints: the straight line", "extras": {}},
}


def _cases() -> list[dict]:
    cases = []
    for name in PLANNERS:
        for p in range(4):
            for evals in (3000, 20000):
                cases.append({"planner": name, "problem": p, "evaluations": evals, "seed": p})
        for p, evals in ((0, 3000), (2, 3000), (0, 20000)):
            cases.append({"planner": name, "problem": p, "evaluations": evals, "seed": 5, "initial": True})
        cases.append({"planner": name, "problem": 1, "evaluations": 20000, "seed": 2, "stop_at": 3})
        cases.append({"planner": name, "problem": 3, "evaluations": 3000, "seed": None, "rng": 123})
        cases.append({"planner": name, "problem": 4, "evaluations": 3000, "seed": 4})
        cases.append({"planner": name, "problem": 5, "evaluations": 3000, "seed": 4})
    return cases


CASES = _cases()


def _case_id(case: dict) -> str:
    extra = "".join(f"-{k}{case[k]}" for k in ("initial", "stop_at", "rng") if k in case)
    return f"{case['planner']}-p{case['problem']}-e{case['evaluations']}-s{case['seed']}{extra}"


def _problem_arrays(seed: int, uav: int, n_waypoints: int) -> dict[str, np.ndarray]:
    from experiments.scenarios import paper

    pr = paper(seed).problem(uav, n_waypoints=n_waypoints)
    return {
        "bounds": np.array(pr.world.bounds, dtype=float),
        "boxes": np.array(pr.world.box_array, dtype=float).reshape(-1, 6),
        "start": pr.start.copy(),
        "goal": pr.goal.copy(),
        "n_waypoints": np.array(n_waypoints),
    }


def _problem(arrays: dict[str, np.ndarray]) -> Problem:
    world = World([tuple(b) for b in arrays["bounds"]], [Box(*row) for row in arrays["boxes"]])
    return Problem(world, arrays["start"], arrays["goal"], n_waypoints=int(arrays["n_waypoints"]))


def _initial(problem: Problem) -> np.ndarray:
    """A detour: the straight line with 7 points, its inner points moved 150 m in y, up 40 m."""
    line = problem.straight_line(7)
    line[1:-1, 1] += 150.0
    line[1:-1, 2] += 40.0
    return np.clip(line, problem.world.lower, problem.world.upper)


def _run(case: dict, problem: Problem):
    planner = make(case["planner"], seed=case["seed"])
    kwargs = {}
    if case.get("initial"):
        kwargs["initial"] = _initial(problem)
    if "stop_at" in case:
        calls = []

        def stop(partial) -> bool:
            calls.append(partial.evaluations)
            return len(calls) >= case["stop_at"]

        kwargs["callback"] = stop
    if "rng" in case:
        kwargs["rng"] = np.random.default_rng(case["rng"])
    return planner.solve(problem, Budget(evaluations=case["evaluations"]), **kwargs)


def _hex(x: float) -> str:
    return float(x).hex()


def _meta(result) -> dict:
    extras = {}
    for k, v in result.extras.items():
        if k in TIMED_EXTRAS:
            continue
        extras[k] = _hex(v) if isinstance(v, float) else v if isinstance(v, (int, str, bool)) or v is None else repr(v)
    return {
        "cost": _hex(result.cost),
        "feasible": bool(result.feasible),
        "evaluations": int(result.evaluations),
        "iterations": int(result.iterations),
        "status": result.status.value,
        "message": result.message,
        "violation": _hex(result.violation),
        "planner": result.planner,
        "extras": extras,
    }


def record(path: Path = DATA) -> None:
    """Solve every case with the code as it is and write the fixture."""
    out: dict[str, np.ndarray] = {}
    for i, (seed, uav, nw) in enumerate(PROBLEMS):
        for k, v in _problem_arrays(seed, uav, nw).items():
            out[f"problem{i}/{k}"] = v
    problems = [_problem({k: out[f"problem{i}/{k}"] for k in ("bounds", "boxes", "start", "goal", "n_waypoints")}) for i in range(len(PROBLEMS))]
    for case in CASES:
        cid = _case_id(case)
        result = _run(case, problems[case["problem"]])
        out[f"{cid}/path"] = result.path
        out[f"{cid}/trace"] = result.trace[:, 1:]
        out[f"{cid}/meta"] = np.array(json.dumps(_meta(result), sort_keys=True))
        print(cid, result.status.value, result.cost, result.evaluations, flush=True)
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(path, **out)


@pytest.fixture(scope="module")
def reference() -> dict[str, np.ndarray]:
    with np.load(DATA) as data:
        return {k: data[k] for k in data.files}


@pytest.fixture(scope="module")
def problems(reference) -> list[Problem]:
    keys = ("bounds", "boxes", "start", "goal", "n_waypoints")
    return [_problem({k: reference[f"problem{i}/{k}"] for k in keys}) for i in range(len(PROBLEMS))]


def test_fixture_holds_every_case(reference):
    ids = {k.rsplit("/", 1)[0] for k in reference if not k.startswith("problem")}
    assert ids == {_case_id(c) for c in CASES}


@pytest.mark.parametrize("case", CASES, ids=[_case_id(c) for c in CASES])
def test_same_result_as_before_the_template(case, reference, problems):
    cid = _case_id(case)
    result = _run(case, problems[case["problem"]])
    np.testing.assert_array_equal(result.path, reference[f"{cid}/path"])
    np.testing.assert_array_equal(result.trace[:, 1:], reference[f"{cid}/trace"])
    assert _meta(result) == {**json.loads(str(reference[f"{cid}/meta"])), **CHANGED.get(cid, {})}


if __name__ == "__main__":  # pragma: no cover - records the fixture
    if sys.argv[1:] != ["--record"]:
        raise SystemExit("usage: python tests/planners/test_template_reference.py --record")
    record()
