"""The compiled kernels stay inside their arrays: each kernel is run with numba's bounds
checking on (``NUMBA_BOUNDSCHECK=1``, a fresh cache) in a subprocess, on a grid where every
box is a candidate of every query and a box registered in many cells is scanned again
after all boxes were found (the case of the branch-free append in
:func:`planners.broadphase.query_box`, which once wrote one slot past its array and
corrupted the heap at random)."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]

SETUP = """
import numpy as np
from planners import Box, broadphase as bp
from planners.collision import evaluate_batch, sort_boxes
from planners.timed import TimedBox, timed_box_array
# two small boxes (cells (0, 0) and (1, 1)) and one over the whole grid (every cell)
boxes = sort_boxes(np.array([[0, 0, 0, 1, 1, 10], [49, 49, 0, 50, 50, 10], [0, 0, 0, 100, 100, 10]], float))
grid = bp.grid_for(boxes, min_boxes=0, min_cells=0)
assert grid.shape == (3, 3) and len(grid.items) > len(boxes)
rows = timed_box_array([TimedBox(Box(*b)) for b in boxes])
timed_grid = bp.timed_grid_for(rows, min_boxes=0, min_cells=0)
assert timed_grid.active
paths = np.array([[[-10, -10, 5], [110, 110, 5]], [[110, -10, 5], [-10, 110, 5]]], float)
lo, hi = np.zeros(3), np.array([100.0, 100.0, 100.0])
"""

RUNS = {
    "queries": """
every = np.array([-1e3, 1e3, -1e3, 1e3, -1, 100.0])
assert list(bp.candidates(grid, every)) == [0, 1, 2]
assert list(bp.candidates(grid, every, np.array([-1e3, -1e3, 1e3, 1e3]))) == [0, 1, 2]
""",
    "polyline": """
viol = evaluate_batch(paths, boxes, lo, hi, 2.0, 0.5, presorted=True, grid=grid)[1]
assert (viol > 0).all()
""",
    "timed": """
from planners import timed
viol, first = np.zeros(2), np.empty(2)
timed._timed(np.ascontiguousarray(paths), rows, 0.0, 12.0, timed_grid.arrays, viol, first)
assert (viol > 0).all()
""",
    "room": """
from planners import LoiterRoom
from planners.room import room_lengths
room = LoiterRoom(5.0, 1.0)
across = np.concatenate([paths, np.array([[[50, -10, 5], [50, 110, 5]], [[20, 20, 0], [20, 20, 9]]], float)])
assert (room_lengths(across, boxes, lo, hi, room, grid=grid) == room_lengths(across, boxes, lo, hi, room)).all()
assert (room_lengths(across, boxes, lo, hi, room) > 0).all()
""",
    "flyable": """
from planners.flyable_kernel import flown_model
model = flown_model(boxes, lo, hi, 2.0, 0.5, 15.0, None, None, timed=rows, t_start=0.0, speed=12.0,
                    grid=grid, timed_grid=timed_grid)
viol = model.evaluate(paths)[1]
assert (viol > 0).all()
""",
}


def _run_bounds_checked(kernel: str, cache: Path) -> subprocess.CompletedProcess:
    env = dict(os.environ, NUMBA_BOUNDSCHECK="1", NUMBA_CACHE_DIR=str(cache),
               PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]))
    code = textwrap.dedent(SETUP) + textwrap.dedent(RUNS[kernel])
    return subprocess.run([sys.executable, "-c", code], cwd=ROOT, env=env, capture_output=True, text=True,
                          timeout=600)


@pytest.mark.parametrize("kernel", [
    "queries", "polyline", "timed", "room",
    pytest.param("flyable", marks=pytest.mark.slow),  # compiling it bounds-checked takes about 40 s
])
def test_kernel_stays_inside_its_arrays(kernel, tmp_path):
    run = _run_bounds_checked(kernel, tmp_path / "numba-cache")
    assert run.returncode == 0, run.stderr[-3000:]
