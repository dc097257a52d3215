"""The flown-path kernel's speed work changes no result: costs, violations and raw costs bit for bit.

``tests/planners/data/flyable_kernel_reference.npz`` holds what
:func:`planners.flyable_kernel.evaluate_flyable` returned on commit 3879a46, before the
kernel was sped up (recorded by running this file as a script:
``python tests/planners/test_flyable_kernel_reference.py --record``). The test evaluates
the same cases again and compares the three arrays with ``np.array_equal`` (NaN raw
costs included).

The paths are generated from fixed seeds (the fixture would otherwise be ~1 MB); the
fixture stores a SHA-256 of every case's inputs, so a change of numpy's generators
shows up as "inputs changed", not as a kernel difference. Cases: the bench's world
(20 boxes) with uniform and swarm paths and a first turn; no heading with a slope
limit on paths leaving the bounds; many small boxes with short segments (fillets
scaled down for lack of room); timed boxes (moving, with time windows) beside static
ones; degenerate paths (repeated points, exact reversals, collinear points, points
only, NaN); two-point paths. ``cases(seed)`` with other seeds gives more of the same
(the speed work was also checked on seeds 0-2 against a copy of the old kernel).
"""

from __future__ import annotations

import hashlib
import math
import sys
from pathlib import Path

import numpy as np
import pytest

from planners.collision import sort_boxes
from planners.flyable_kernel import evaluate_flyable

DATA = Path(__file__).resolve().parent / "data" / "flyable_kernel_reference.npz"


def _ground_boxes(rng: np.random.Generator, n: int, lo: float, hi: float, size: tuple[float, float],
                  height: tuple[float, float]) -> np.ndarray:
    xy = rng.uniform(lo, hi, (n, 2))
    wl = rng.uniform(*size, (n, 2))
    h = rng.uniform(*height, n)
    b = np.column_stack([xy - wl / 2, np.zeros(n), xy + wl / 2, h])
    return sort_boxes(b)


def _swarm(rng: np.random.Generator, n: int, k: int, start, goal, sigma: float) -> np.ndarray:
    line = np.linspace(start, goal, k)
    p = line[None] + rng.normal(0.0, sigma, (n, k, 3))
    p[:, 0], p[:, -1] = start, goal
    return p


def _degenerate(rng: np.random.Generator, n: int) -> np.ndarray:
    """Paths of 5 points with repeated points, reversals, collinear runs and a NaN."""
    p = rng.uniform(0, 300, (n, 5, 3))
    p[0::6, 2] = p[0::6, 1]  # a repeated point
    p[1::6, 2, :2] = p[1::6, 0, :2]  # back to the start horizontally (a reversal)
    p[1::6, 3] = p[1::6, 1]
    p[2::6, 2] = (p[2::6, 1] + p[2::6, 3]) / 2  # collinear
    p[3::6] = p[3::6, :1]  # a point only
    p[4::6, 1:4, :2] = p[4::6, :1, :2]  # a vertical climb in place
    p[5::6, 1, 0] = p[5::6, 0, 0]  # a segment along y
    p[7, 2, 1] = math.nan
    return p


def cases(seed: int = 11) -> dict[str, dict]:
    """The reference cases: name -> keyword arguments of :func:`evaluate_flyable`."""
    out: dict[str, dict] = {}
    lo, hi = np.array([0.0, 0, 0]), np.array([1000.0, 1000, 600])
    r_bench = 1.2 * 12.0**2 / (9.80665 * math.tan(math.radians(40)))
    rng = np.random.default_rng(seed)
    world = _ground_boxes(rng, 20, 100, 900, (50, 150), (80, 500))
    start, goal = np.array([20.0, 100, 60]), np.array([980.0, 900, 60])
    psi = math.atan2(goal[1] - start[1], goal[0] - start[0])
    common = dict(boxes=world, lower=lo, upper=hi, k_c=2.0, k_d=0.5, turn_radius=r_bench)
    out["bench_uniform"] = dict(common, paths=rng.uniform(lo, hi, (600, 7, 3)), start_heading=psi)
    out["bench_swarm"] = dict(common, paths=_swarm(rng, 600, 7, start, goal, 60.0), start_heading=psi)
    leaving = _swarm(rng, 500, 5, start, goal, 200.0)
    leaving[:, :, 2] = 60.0 + rng.normal(0.0, 8.0, (500, 5))
    out["slope_leaving_bounds"] = dict(common, paths=leaving, max_slope=0.05)
    out["narrow_swarm"] = dict(common, paths=_swarm(rng, 600, 7, start + [0, 0, 500], goal + [0, 0, 500], 12.0),
                               start_heading=psi + 0.5)
    small = _ground_boxes(rng, 60, 0, 300, (5, 30), (10, 120))
    out["small_boxes_short_segments"] = dict(
        paths=rng.uniform(0, 300, (600, 6, 3)) * [1, 1, 0.4],
        boxes=small, lower=np.zeros(3), upper=np.array([300.0, 300, 200]), k_c=1.5, k_d=0.25, turn_radius=25.0,
        start_heading=float(rng.uniform(-math.pi, math.pi)), max_slope=1.0,
    )
    m = 10
    timed = np.zeros((m, 12))
    timed[:, :6] = _ground_boxes(rng, m, 150, 850, (20, 80), (100, 400))
    timed[:, 6:9] = rng.uniform(-8, 8, (m, 3)) * [1, 1, 0.2]
    timed[:, 9] = rng.uniform(0, 60, m)
    timed[:, 10] = np.where(np.arange(m) % 3 == 0, -math.inf, rng.uniform(0, 50, m))
    timed[:, 11] = np.where(np.arange(m) % 4 == 0, math.inf, timed[:, 10] + rng.uniform(5, 80, m))
    out["timed_boxes"] = dict(common, boxes=world[::4], paths=_swarm(rng, 600, 6, start, goal, 120.0),
                              start_heading=-2.0, timed=timed, t_start=3.0, speed=12.0)
    out["timed_only_no_heading"] = dict(common, boxes=np.zeros((0, 6)), paths=rng.uniform(lo, hi, (300, 4, 3)),
                                        timed=timed, t_start=0.0, speed=20.0, max_slope=0.5)
    deg_boxes = _ground_boxes(rng, 15, 0, 300, (20, 60), (50, 300))
    out["degenerate"] = dict(paths=_degenerate(rng, 300), boxes=deg_boxes, lower=np.zeros(3),
                             upper=np.array([300.0, 300, 300]), k_c=2.0, k_d=0.5, turn_radius=20.0, start_heading=0.7,
                             timed=np.column_stack([timed[:4, :6] * 0.3, timed[:4, 6:]]), speed=12.0)
    out["degenerate_no_heading"] = dict(out["degenerate"], start_heading=None, timed=None, speed=None)
    out["two_points"] = dict(common, paths=rng.uniform(lo, hi, (300, 2, 3)), start_heading=1.0)
    return out


def _digest(kw: dict) -> str:
    h = hashlib.sha256()
    for key in sorted(kw):
        v = kw[key]
        h.update(key.encode())
        h.update(np.asarray(np.nan if v is None else v, dtype=np.float64).tobytes())
    return h.hexdigest()


def _run(kw: dict) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    kw = dict(kw)
    paths = kw.pop("paths")
    return evaluate_flyable(paths, **kw)


def record() -> None:  # pragma: no cover - records the fixture
    data = {}
    for name, kw in cases().items():
        c, v, raw = _run(kw)
        data[f"{name}/costs"], data[f"{name}/viol"], data[f"{name}/raw"] = c, v, raw
        data[f"{name}/digest"] = np.array(_digest(kw))
    np.savez_compressed(DATA, **data)


@pytest.fixture(scope="module")
def reference() -> dict[str, np.ndarray]:
    with np.load(DATA) as data:
        return {k: data[k] for k in data.files}


CASES = cases()


def test_fixture_holds_every_case(reference):
    assert {k.split("/")[0] for k in reference} == set(CASES)


@pytest.mark.parametrize("name", sorted(CASES))
def test_same_results_as_before_the_speed_work(name, reference):
    kw = CASES[name]
    assert _digest(kw) == str(reference[f"{name}/digest"]), "inputs changed (numpy's generators?): not a kernel difference"
    c, v, raw = _run(kw)
    assert np.array_equal(c, reference[f"{name}/costs"])
    assert np.array_equal(v, reference[f"{name}/viol"])
    assert np.array_equal(raw, reference[f"{name}/raw"], equal_nan=True)


def test_cases_exercise_every_branch(reference):
    """Feasible and infeasible paths in every case with boxes; NaN and point-only paths."""
    for name in CASES:
        v = reference[f"{name}/viol"]
        assert np.any(v == 0.0) and np.any(v > 0.0), name
    assert np.isnan(reference["degenerate/raw"]).sum() == 1


if __name__ == "__main__":  # pragma: no cover - records the fixture
    if sys.argv[1:] != ["--record"]:
        raise SystemExit("usage: python tests/planners/test_flyable_kernel_reference.py --record")
    record()
