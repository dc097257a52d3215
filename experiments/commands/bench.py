"""``uavplan bench``: throughput of the batch cost + collision evaluation (the hot path).

Measures, in one run, the compiled kernel (``Problem.evaluate``), the same arithmetic
written as plain numpy broadcasting, and the straightforward pure-Python loop over
segments and boxes (:func:`planners.reference.evaluate_reference`), on batches of
paths with 6 segments against 20 boxes, and prints paths per second and the ratios;
beside them, the same paths evaluated as flown (``Problem(turn_radius=...)``,
:mod:`planners.flyable_kernel`) and its rate as a fraction of the polyline rate.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import platform
import time

import numpy as np
import pandas as pd

from planners import Box, Problem, World
from planners.flyable import min_turn_radius
from planners.collision import CONTACT_VIOLATION
from planners.reference import evaluate_reference

from ..io import ensure_out_dir, write_csv, write_json
from .common import nonneg_int, pos_float, pos_int

__all__ = ["add_parser", "run", "bench_world", "numpy_evaluate", "measure", "FLOWN_SPEED", "FLOWN_HEADROOM"]

#: Speed (m/s) and turn-radius headroom over the minimum of the flown-model measurement.
FLOWN_SPEED = 12.0
FLOWN_HEADROOM = 1.2


def add_parser(sub) -> argparse.ArgumentParser:
    p = sub.add_parser(
        "bench",
        help="measure the evaluation throughput",
        description="Paths evaluated per second by the compiled kernel, numpy broadcasting and the "
        "pure-Python reference loop (6 segments, 20 boxes, batches of 1000); writes bench.csv and bench.json.",
    )
    p.add_argument("--boxes", type=pos_int, default=20, help="number of boxes (default: 20)")
    p.add_argument("--segments", type=pos_int, default=6, help="segments per path (default: 6)")
    p.add_argument("--batch", type=pos_int, default=1000, help="paths per batch (default: 1000)")
    p.add_argument("--seconds", type=pos_float, default=1.0, help="time per measurement (default: 1)")
    p.add_argument("--seed", type=nonneg_int, default=0, help="seed of the random world and paths")
    p.add_argument("--out", default="out/bench", help="output directory (default: out/bench)")
    p.set_defaults(func=run)
    return p


def bench_world(n_boxes: int, rng: np.random.Generator) -> World:
    """A paper-like world: ``n_boxes`` ground-standing boxes in 1000 x 1000 x 600 m."""
    boxes = []
    for _ in range(n_boxes):
        x, y = rng.uniform(100, 900, size=2)
        w, l = rng.uniform(50, 150, size=2)
        boxes.append(Box.from_footprint(x, y, w, l, rng.uniform(80, 500)))
    return World(((0, 1000), (0, 1000), (0, 600)), boxes)


def numpy_evaluate(paths: np.ndarray, problem: Problem):
    """The shared model written as plain numpy broadcasting over (paths, segments, boxes)."""
    b = problem.inflated_boxes
    p, q = paths[:, :-1, None, :], paths[:, 1:, None, :]
    d = q - p
    lo, hi = b[None, None, :, :3], b[None, None, :, 3:]
    with np.errstate(divide="ignore", invalid="ignore"):
        ta, tb = (lo - p) / d, (hi - p) / d
    par = d == 0
    inside = (p >= lo) & (p <= hi)
    tmin = np.where(par, np.where(inside, -np.inf, np.inf), np.minimum(ta, tb))
    tmax = np.where(par, np.where(inside, np.inf, -np.inf), np.maximum(ta, tb))
    t0 = np.maximum(tmin.max(axis=-1), 0.0)
    t1 = np.minimum(tmax.min(axis=-1), 1.0)
    seg = np.linalg.norm(d[:, :, 0, :], axis=-1)
    hit = t0 <= t1
    viol = (np.where(hit, (t1 - t0) * seg[..., None] + CONTACT_VIOLATION, 0.0)).sum(axis=(1, 2))
    out = np.maximum(problem.world.lower - paths, 0) + np.maximum(paths - problem.world.upper, 0)
    viol = viol + out.sum(axis=(1, 2))
    dz = d[:, :, 0, 2]
    raw = (seg + problem.cost.k_c * np.maximum(dz, 0) - problem.cost.k_d * np.maximum(-dz, 0)).sum(axis=1)
    return np.where(viol == 0, raw, np.inf), viol


def measure(fn, n_paths: int, seconds: float) -> float:
    """Paths per second of ``fn()`` evaluating ``n_paths`` paths, best of repeated timing."""
    fn()  # warm-up (and JIT)
    best = 0.0
    t_end = time.perf_counter() + seconds
    while True:
        t0 = time.perf_counter()
        fn()
        dt = time.perf_counter() - t0
        best = max(best, n_paths / dt)
        if time.perf_counter() >= t_end:
            return best


def run(args: argparse.Namespace) -> int:
    out = ensure_out_dir(args.out)  # writable, before measuring
    rng = np.random.default_rng(args.seed)
    world = bench_world(args.boxes, rng)
    start, goal = np.array([20.0, 100.0, 60.0]), np.array([980.0, 900.0, 60.0])
    problem = Problem(world, start, goal, n_waypoints=args.segments - 1)
    # the flown model on the same paths: 1.2 x the minimum turn radius at 12 m/s, the first
    # turn from the heading toward the goal
    flown = dataclasses.replace(
        problem, turn_radius=FLOWN_HEADROOM * min_turn_radius(FLOWN_SPEED), speed=FLOWN_SPEED,
        start_heading=math.atan2(goal[1] - start[1], goal[0] - start[0]),
    )
    k = args.segments + 1
    uniform = rng.uniform(world.lower, world.upper, size=(args.batch, k, 3))
    swarm = problem.straight_line()[None] + rng.normal(0.0, 60.0, size=(args.batch, k, 3))
    swarm[:, 0], swarm[:, -1] = start, goal
    n_ref = max(20, args.batch // 20)
    rows = []
    ref_args = (problem.inflated_boxes.tolist(), problem.world.lower.tolist(), problem.world.upper.tolist(), problem.cost.k_c, problem.cost.k_d)
    for name, paths in (("uniform in bounds (paper init)", uniform), ("swarm around the line", swarm)):
        # agreement check on this very batch
        c, v = problem.evaluate(paths[:n_ref])
        rc, rv, _ = evaluate_reference(paths[:n_ref].tolist(), *ref_args)
        np.testing.assert_allclose(v, rv, rtol=1e-9, atol=1e-9)
        fast = measure(lambda: problem.evaluate(paths), args.batch, args.seconds)
        fly = measure(lambda: flown.evaluate(paths), args.batch, args.seconds)
        vec = measure(lambda: numpy_evaluate(paths, problem), args.batch, args.seconds)
        ref = measure(lambda: evaluate_reference(paths[:n_ref].tolist(), *ref_args), n_ref, args.seconds)
        rows.append(
            {
                "paths": name,
                "compiled_paths_per_s": fast,
                "numpy_paths_per_s": vec,
                "python_loop_paths_per_s": ref,
                "ratio_compiled_to_python": fast / ref,
                "ratio_compiled_to_numpy": fast / vec,
                "feasible_fraction": float(np.mean(np.isfinite(c))),
                "flyable_paths_per_s": fly,
                "ratio_flyable_to_compiled": fly / fast,
                "flyable_feasible_fraction": float(np.mean(np.isfinite(flown.evaluate(paths)[0]))),
            }
        )
    frame = pd.DataFrame(rows)
    print(f"batch evaluation: {args.segments} segments x {args.boxes} boxes, batches of {args.batch}, one core")
    print(f"{'paths':32s} {'compiled/s':>12s} {'numpy/s':>10s} {'python/s':>10s} {'x python':>9s} {'x numpy':>8s}")
    for r in rows:
        print(
            f"{r['paths']:32s} {r['compiled_paths_per_s']:12,.0f} {r['numpy_paths_per_s']:10,.0f} "
            f"{r['python_loop_paths_per_s']:10,.0f} {r['ratio_compiled_to_python']:9.0f} {r['ratio_compiled_to_numpy']:8.1f}"
        )
    print(f"flyable model (turn radius {flown.turn_radius:.1f} m, first turn from the heading to the goal), same paths:")
    for r in rows:
        print(f"{r['paths']:32s} {r['flyable_paths_per_s']:12,.0f}/s = {r['ratio_flyable_to_compiled']:.0%} of the polyline rate")
    write_csv(out / "bench.csv", frame)
    write_json(
        out / "bench.json",
        {
            "segments": args.segments,
            "boxes": args.boxes,
            "batch": args.batch,
            "flyable_turn_radius": flown.turn_radius,
            "machine": platform.platform(),
            "processor": platform.processor(),
            "python": platform.python_version(),
            "rows": rows,
        },
    )
    return 0
