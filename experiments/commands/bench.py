"""``uavplan bench``: throughput of the batch cost + collision evaluation (the hot path).

Measures, in one run, the compiled kernel (``Problem.evaluate``), the same arithmetic
written as plain numpy broadcasting, and the straightforward pure-Python loop over
segments and boxes (:func:`planners.reference.evaluate_reference`), on batches of
paths with 6 segments against 20 boxes, and prints paths per second and the ratios;
beside them, the same paths evaluated as flown (``Problem(turn_radius=...)``,
:mod:`planners.flyable_kernel`) and its rate as a fraction of the polyline rate, and as
flown with the preference for room to loiter (``Problem(loiter_room=...)``,
:mod:`planners.room`) as a fraction of the flown rate.

With ``--scale``, also the scale table: at constant obstacle density (world side
``1000 sqrt(n / 20)`` m for ``n`` boxes, :data:`SCALE_BOXES`) swarm-like paths across the
world, evaluated by the polyline, flyable and time-aware kernels (the last with the boxes
as timed boxes: static, pop-ups, moving during a window) and as flown with the loiter-room
preference, each rate with its ratio to the
20-box rate of the same run (the broad phase, :mod:`planners.broadphase`, should keep them
above :data:`SCALE_TARGETS`).
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import platform
import time

import numpy as np
import pandas as pd

from planners import Box, LoiterRoom, Problem, World
from planners.timed import TimedBox
from planners.flyable import min_turn_radius
from planners.collision import CONTACT_VIOLATION
from planners.reference import evaluate_reference

from ..io import ensure_out_dir, write_csv, write_json
from .common import nonneg_int, pos_float, pos_int

__all__ = ["add_parser", "run", "bench_world", "numpy_evaluate", "measure", "FLOWN_SPEED", "FLOWN_HEADROOM", "ROOM_CLEARANCE",
           "ScaleCase", "scale_case", "scale_table", "SCALE_BOXES", "SCALE_TARGETS"]

#: Speed (m/s) and turn-radius headroom over the minimum of the flown-model measurement.
FLOWN_SPEED = 12.0
FLOWN_HEADROOM = 1.2
#: Clearance (m) of the loiter-room measurement: the flyable mission's fallback clearance.
ROOM_CLEARANCE = 7.8
#: Box counts of the scale table (the first is the reference rate).
SCALE_BOXES = (20, 100, 1000, 5000)
#: Issue 12's targets for the polyline kernel: rate over the 20-box rate, per box count.
SCALE_TARGETS = {1000: 0.12, 5000: 0.05}


def add_parser(sub) -> argparse.ArgumentParser:
    p = sub.add_parser(
        "bench",
        help="measure the evaluation throughput",
        description="Paths evaluated per second by the compiled kernel, numpy broadcasting and the "
        "pure-Python reference loop (6 segments, 20 boxes, batches of 1000), and the flown model; with --scale also "
        "the rates at 20 to 5000 boxes at constant density (the broad phase); writes bench.csv and bench.json.",
    )
    p.add_argument("--boxes", type=pos_int, default=20, help="number of boxes (default: 20)")
    p.add_argument("--segments", type=pos_int, default=6, help="segments per path (default: 6)")
    p.add_argument("--batch", type=pos_int, default=1000, help="paths per batch (default: 1000)")
    p.add_argument("--seconds", type=pos_float, default=1.0, help="time per measurement (default: 1)")
    p.add_argument("--seed", type=nonneg_int, default=0, help="seed of the random world and paths")
    p.add_argument("--scale", action="store_true",
                   help="also the scale table: polyline, flyable and time-aware rates at constant obstacle density "
                        f"for {', '.join(map(str, SCALE_BOXES))} boxes (world side 1000 sqrt(n / 20) m) and their "
                        "ratio to the 20-box rate; rows with table=scale in bench.csv, 'scale' in bench.json")
    p.add_argument("--out", default="out/bench", help="output directory (default: out/bench)")
    p.set_defaults(func=run)
    return p


def bench_world(n_boxes: int, rng: np.random.Generator, side: float = 1000.0) -> World:
    """A paper-like world: ``n_boxes`` ground-standing boxes (50-150 m, 80-500 m high)
    centred in the middle 80 % of ``side`` x ``side`` x 600 m."""
    boxes = []
    for _ in range(n_boxes):
        x, y = rng.uniform(0.1 * side, 0.9 * side, size=2)
        w, l = rng.uniform(50, 150, size=2)
        boxes.append(Box.from_footprint(x, y, w, l, rng.uniform(80, 500)))
    return World(((0, side), (0, side), (0, 600)), boxes)


def _ends(side: float) -> tuple[np.ndarray, np.ndarray]:
    """Start and goal of the bench paths, across a world of ``side`` metres."""
    f = side / 1000.0
    return np.array([20.0 * f, 100.0 * f, 60.0]), np.array([980.0 * f, 900.0 * f, 60.0])


@dataclasses.dataclass(frozen=True, eq=False)
class ScaleCase:
    """One row of the scale table: the problems and the batch of paths.

    Attributes
    ----------
    n_boxes : int
    side : float
        World side (m), ``1000 sqrt(n_boxes / 20)``.
    problem, flown, timed, roomy : Problem
        Polyline; flown (turn radius, start heading); time-aware (no static boxes, the
        boxes as timed boxes); flown with the preference for room to loiter.
    paths : ndarray, shape (batch, 7, 3)
        A swarm around the straight line (6 segments), spread 6 % of the side in x and y
        (60 m at 20 boxes, as the kernel table's swarm) and 60 m in z.
    """

    n_boxes: int
    side: float
    problem: Problem
    flown: Problem
    timed: Problem
    roomy: Problem
    paths: np.ndarray


def scale_case(n_boxes: int, rng: np.random.Generator, batch: int = 1000, segments: int = 6) -> ScaleCase:
    """The scale-table case of ``n_boxes`` boxes at the paper's density (:class:`ScaleCase`).

    In the time-aware problem 80 % of the boxes are always there, 10 % pop up at a time
    in the first minute, 10 % move at up to 5 m/s during a window of 30-90 s.
    """
    side = 1000.0 * math.sqrt(n_boxes / 20.0)
    world = bench_world(n_boxes, rng, side)
    start, goal = _ends(side)
    problem = Problem(world, start, goal, n_waypoints=segments - 1)
    flown = dataclasses.replace(
        problem, turn_radius=FLOWN_HEADROOM * min_turn_radius(FLOWN_SPEED), speed=FLOWN_SPEED,
        start_heading=math.atan2(goal[1] - start[1], goal[0] - start[0]),
    )
    moving = []
    for i, b in enumerate(world.obstacles):
        kind = i % 10
        if kind == 8:
            moving.append(TimedBox(b, t_on=float(rng.uniform(0.0, 60.0))))
        elif kind == 9:
            on = float(rng.uniform(0.0, 60.0))
            moving.append(TimedBox(b, (*rng.uniform(-5.0, 5.0, size=2), 0.0), t0=on, t_on=on,
                                   t_off=on + float(rng.uniform(30.0, 90.0))))
        else:
            moving.append(TimedBox(b))
    timed = Problem(World(world.bounds), start, goal, n_waypoints=segments - 1, moving=moving, speed=FLOWN_SPEED)
    spread = np.array([0.06 * side, 0.06 * side, 60.0])
    paths = problem.straight_line()[None] + rng.normal(0.0, 1.0, size=(batch, segments + 1, 3)) * spread
    paths[:, 0], paths[:, -1] = start, goal
    roomy = dataclasses.replace(flown, loiter_room=LoiterRoom(flown.turn_radius, ROOM_CLEARANCE))
    return ScaleCase(n_boxes, side, problem, flown, timed, roomy, paths)


def scale_kernels(case: ScaleCase) -> tuple[tuple[str, Problem], ...]:
    """The kernels of the scale table and the problem each evaluates (``room``: the flown
    model with the loiter-room preference, whose own broad phase is :func:`planners.room.room_grid`)."""
    return (("polyline", case.problem), ("flyable", case.flown), ("timed", case.timed), ("room", case.roomy))


def scale_table(seed: int, batch: int, seconds: float, boxes: tuple[int, ...] = SCALE_BOXES) -> list[dict]:
    """Rates (paths/s) of the three kernels per box count and their ratios to the first
    count's, measured in this one run (rows of the scale table)."""
    rows = []
    for n in boxes:
        case = scale_case(n, np.random.default_rng([seed, n]), batch)
        row = {"table": "scale", "boxes": n, "world_side_m": case.side,
               "grid": bool(case.problem._grid.active),  # type: ignore[attr-defined]
               "timed_grid": bool(case.timed._timed_grid.active),  # type: ignore[attr-defined]
               "room_grid": bool(case.roomy._room_grid.active)}  # type: ignore[attr-defined]
        for kernel, problem in scale_kernels(case):
            row[f"{kernel}_paths_per_s"] = measure(lambda: problem.evaluate(case.paths), batch, seconds)
        rows.append(row)
    for row in rows:
        for kernel, _ in scale_kernels(case):
            row[f"{kernel}_ratio_to_{boxes[0]}"] = row[f"{kernel}_paths_per_s"] / rows[0][f"{kernel}_paths_per_s"]
        target = SCALE_TARGETS.get(row["boxes"])
        row["polyline_target"] = math.nan if target is None else target
    return rows


def _print_scale(rows: list[dict]) -> None:
    ref = rows[0]["boxes"]
    print(f"scale at constant density (side 1000 sqrt(n / 20) m, swarm paths across, 6 segments, one core), "
          f"ratio to the {ref}-box rate; grids: static/timed/room broad phase used:")
    print(f"{'boxes':>6s} {'side m':>7s} {'grids':>10s} {'polyline/s':>11s} {'ratio':>6s} {'target':>7s} "
          f"{'flyable/s':>10s} {'ratio':>6s} {'timed/s':>10s} {'ratio':>6s} {'room/s':>9s} {'ratio':>6s}")
    for r in rows:
        target = "" if math.isnan(r["polyline_target"]) else f">={r['polyline_target']:.2f}"
        grids = "/".join("yes" if r[g] else "no" for g in ("grid", "timed_grid", "room_grid"))
        print(f"{r['boxes']:6d} {r['world_side_m']:7.0f} {grids:>10s} "
              f"{r['polyline_paths_per_s']:11,.0f} {r[f'polyline_ratio_to_{ref}']:6.3f} {target:>7s} "
              f"{r['flyable_paths_per_s']:10,.0f} {r[f'flyable_ratio_to_{ref}']:6.3f} "
              f"{r['timed_paths_per_s']:10,.0f} {r[f'timed_ratio_to_{ref}']:6.3f} "
              f"{r['room_paths_per_s']:9,.0f} {r[f'room_ratio_to_{ref}']:6.3f}")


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
    start, goal = _ends(1000.0)
    problem = Problem(world, start, goal, n_waypoints=args.segments - 1)
    # the flown model on the same paths: 1.2 x the minimum turn radius at 12 m/s, the first
    # turn from the heading toward the goal
    flown = dataclasses.replace(
        problem, turn_radius=FLOWN_HEADROOM * min_turn_radius(FLOWN_SPEED), speed=FLOWN_SPEED,
        start_heading=math.atan2(goal[1] - start[1], goal[0] - start[0]),
    )
    roomy = dataclasses.replace(flown, loiter_room=LoiterRoom(flown.turn_radius, ROOM_CLEARANCE))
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
        room = measure(lambda: roomy.evaluate(paths), args.batch, args.seconds)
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
                "room_paths_per_s": room,
                "ratio_room_to_flyable": room / fly,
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
    print(f"flown with room to loiter (radius {flown.turn_radius:.1f} m, clearance {ROOM_CLEARANCE:g} m), same paths:")
    for r in rows:
        print(f"{r['paths']:32s} {r['room_paths_per_s']:12,.0f}/s = {r['ratio_room_to_flyable']:.0%} of the flown rate")
    scale = scale_table(args.seed, args.batch, args.seconds) if args.scale else []
    if scale:
        _print_scale(scale)
        frame = pd.concat([frame.assign(table="kernels"), pd.DataFrame(scale)], ignore_index=True)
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
            "scale": scale,
        },
    )
    return 0
