"""The polyline flights whose results must not change (``turn_radius=None``), and their recording.

``cases()`` flies them with the current code; ``python -m tests.guidance.polyline_reference``
(re)writes ``data/polyline_reference.npz``. The stored file was written by the code of commit
2045c43 (before the law was written once), so ``test_polyline_reference.py`` checks
that the refactored follower flies them bit for bit as the original did.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from guidance import Gains, PathFollower, UAVParams, deviation_margin, follow, simulate_batch
from guidance.law import PursuitLOS
from guidance.tuning import corner_set

DATA = Path(__file__).with_name("data") / "polyline_reference.npz"

PATHS = {
    "square": ([[0, 0, 100], [300, 0, 100], [300, -300, 100], [0, 0, 100]], 0.05, 0.0, 0.0),
    "climb_turns": ([[0, 0, 50], [200, 40, 120], [260, 250, 90], [60, 300, 200], [-100, 100, 60]], 0.05, 1.0, 0.1),
    "repeated": ([[0, 0, 100], [200, 0, 100], [200, 0, 100], [400, 0, 100], [420, 300, 250]], 0.1, -2.0, 0.0),
    "sharp": ([[0, 0, 300], [120, 0, 300], [120 + 300 * math.cos(2.2), 300 * math.sin(2.2), 300]], 0.1, 0.0, 0.0),
}


def _stepped(dt: float = 0.1) -> dict[str, np.ndarray]:
    """PathFollower stepped as the mission does: set_path twice mid-flight, then a copy continued."""
    import copy

    f = PathFollower([[0, 0, 100], [400, 0, 100], [400, 300, 140]], Gains(), UAVParams(), [0, -20, 95, 0.3, 0.0])
    rows = []
    for k in range(900):
        if k == 150:
            p = f.state[:3]
            f.set_path([p, p + [80.0, 120.0, 10.0], [600.0, 400.0, 120.0], [900.0, 100.0, 100.0]])
        if k == 400:
            p = f.state[:3]
            f.set_path([p, p + [-50.0, 60.0, -5.0], [300.0, 700.0, 150.0]])
        if k == 600:
            f = copy.deepcopy(f)
        s, u = f.step(dt)
        rows.append(np.r_[s, u, f.accelerations, f.index, f.done, f.t])
        if f.done:
            break
    return {"stepped": np.array(rows)}


def cases() -> dict[str, np.ndarray]:
    """Every reference flight as named arrays."""
    out: dict[str, np.ndarray] = {}
    tr = follow([[0, 0, 0], [200, 200, 200]], speed=12.0, gains=Gains(K1=10.0, K2=10.0), dt=0.02)
    out["fig3"] = np.column_stack([tr.t, tr.states, tr.controls, tr.accelerations, tr.index])
    for name, (w, dt, heading, pitch) in PATHS.items():
        tr = follow(w, dt=dt, heading=heading, pitch=pitch)
        out[name] = np.column_stack([tr.t, tr.states, tr.controls, tr.accelerations, tr.index])
    out.update(_stepped())
    cs = corner_set(UAVParams())
    res = simulate_batch(np.array([c.waypoints for c in cs]), PursuitLOS(Gains()), UAVParams(),
                         np.array([c.start_state for c in cs]), dt=0.05, t_max=60.0)
    out["batch_states"] = res.states
    out["batch_controls"] = res.controls
    out["margin"] = np.array([deviation_margin(Gains(), UAVParams())])
    return out


def thinned(arrays: dict[str, np.ndarray], every: int = 5) -> dict[str, np.ndarray]:
    """Every ``every``-th sample and the last one (an error anywhere carries on to later samples)."""
    return {k: np.concatenate([v[::every], v[-1:]]) if v.shape[0] > 1 else v for k, v in arrays.items()}


if __name__ == "__main__":  # pragma: no cover
    DATA.parent.mkdir(exist_ok=True)
    np.savez_compressed(DATA, **thinned(cases()))
    print(f"wrote {DATA}")
