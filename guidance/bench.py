"""Cost of one guidance step (``python -m guidance.bench [--turn-radius R]``).

Times :meth:`guidance.PathFollower.step` at the mission's step (0.1 s) on a
multi-waypoint path: the best of ``--repeat`` runs of ``--steps`` steps, in
microseconds per step. The best run is the least disturbed by other processes;
the machine's load still shows, so compare numbers taken side by side.
"""

from __future__ import annotations

import argparse
import time
from typing import Sequence

from .following import PathFollower

PATH = [[0, 0, 100], [300, 0, 110], [320, 250, 130], [50, 300, 120], [-200, 80, 100], [0, -300, 100]]


def step_time(steps: int = 1000, repeat: int = 7, dt: float = 0.1, **kw) -> float:
    """Best time per :meth:`PathFollower.step` (seconds) over ``repeat`` runs."""
    best = float("inf")
    for _ in range(repeat):
        f = PathFollower(PATH, **kw)
        t0 = time.perf_counter()
        for _ in range(steps):
            f.step(dt)
        best = min(best, (time.perf_counter() - t0) / steps)
    return best


def main(argv: Sequence[str] | None = None) -> int:
    """Print the step time in microseconds."""
    p = argparse.ArgumentParser(prog="python -m guidance.bench", description=__doc__.splitlines()[0])
    p.add_argument("--steps", type=int, default=1000)
    p.add_argument("--repeat", type=int, default=7)
    p.add_argument("--turn-radius", type=float, default=None)
    a = p.parse_args(argv)
    kw = {} if a.turn_radius is None else {"turn_radius": a.turn_radius}
    print(f"PathFollower.step: {1e6 * step_time(a.steps, a.repeat, **kw):.1f} us per step")
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
