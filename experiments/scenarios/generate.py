"""The paper's seeded world generator (Section V): :func:`paper`, and the same mission scaled
to more UAVs at the same density (:func:`scaled_scenario`)."""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np

from planners import Box, World

from .model import Scenario, UAVSpec

__all__ = ["paper", "scaled_scenario", "clear_of_nominal", "POPUP_CLEAR"]

#: How far (m) a pop-up appears from every UAV's nominal position: the sensor range of the paper.
POPUP_CLEAR = 100.0


def paper(
    seed: int = 0, *, n_static: int = 15, n_popups: int = 5, n_uavs: int = 5, size: float = 1000.0,
    popup_clear: float = POPUP_CLEAR,
) -> Scenario:
    """The paper's scenario (Section V), generated from ``seed``.

    1000 m x 1000 m x 600 m; 15 static ground-standing boxes, 5 to 150 m wide and up
    to 500 m tall; 5 pop-up boxes appearing between 15 s and 60 s near the UAVs'
    straight routes; 5 UAVs flying west to east at 12 m/s; sensor range 100 m,
    communication range 250 m. Larger worlds for scale studies through ``size``,
    ``n_static``, ``n_uavs``.

    Parameters
    ----------
    seed : int
    n_static, n_popups, n_uavs : int
    size : float, metres
        Side of the square world.
    popup_clear : float, metres
        A pop-up never appears closer than this to a UAV's nominal position (its
        straight start-goal line flown at 12 m/s, allowing a lag of 30 %): the paper's
        pop-ups are detected at the sensor range and avoided, not dropped onto a UAV.
        An obstacle appearing too close to turn is an unavoidable situation (the
        mission reports it); the default scenarios are built to have none.

    Returns
    -------
    Scenario
    """
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed: expected an integer >= 0, got {seed!r}")
    rng = np.random.default_rng(np.random.SeedSequence([20070704, int(seed)]))
    scale = size / 1000.0
    bounds = ((0.0, size), (0.0, size), (0.0, 600.0))
    # UAVs: starts on the west edge, goals on the east edge, spread in y, low altitude
    ys = np.sort(rng.uniform(0.08, 0.92, size=n_uavs)) * size
    ys = _spread(ys, 40.0 * scale, 0.05 * size, 0.95 * size)
    yg = _spread(np.sort(rng.uniform(0.08, 0.92, size=n_uavs)) * size, 40.0 * scale, 0.05 * size, 0.95 * size)
    yg = rng.permutation(yg)
    zs = rng.uniform(40.0, 100.0, size=n_uavs)
    zg = rng.uniform(40.0, 100.0, size=n_uavs)
    starts = [(float(rng.uniform(20, 60) * scale), float(y), float(z)) for y, z in zip(ys, zs)]
    goals = [(float(size - rng.uniform(20, 60) * scale), float(y), float(z)) for y, z in zip(yg, zg)]
    keep_out = [np.array(p) for p in starts + goals]

    def clear_of_uavs(b: Box, margin: float = 30.0) -> bool:
        return all(not b.inflated(margin).contains(p) for p in keep_out)

    statics: list[Box] = []
    while len(statics) < n_static:
        x, y = rng.uniform(0.12, 0.88, size=2) * size
        w, l = rng.uniform(50.0, 150.0, size=2) * max(scale, 1.0) ** 0.0
        h = rng.uniform(80.0, 500.0)
        b = Box.from_footprint(float(x), float(y), float(w), float(l), float(h))
        if clear_of_uavs(b):
            statics.append(b)
    popups: list[tuple[float, Box]] = []
    while len(popups) < n_popups:
        i = int(rng.integers(n_uavs))
        f = rng.uniform(0.25, 0.75)
        s, g = np.array(starts[i]), np.array(goals[i])
        c = s + f * (g - s) + np.array([*rng.normal(0.0, 25.0, size=2), 0.0])
        w, l = rng.uniform(40.0, 90.0, size=2)
        h = rng.uniform(250.0, 450.0)
        b = Box.from_footprint(float(c[0]), float(c[1]), float(w), float(l), float(h))
        # appear a little before the UAV would get there on its straight line
        t_arrive = f * float(np.linalg.norm(g - s)) / 12.0
        t = float(max(5.0, t_arrive - rng.uniform(12.0, 25.0)))
        if clear_of_uavs(b) and clear_of_nominal(b, starts, goals, t, 12.0, popup_clear):
            popups.append((round(t, 2), b))
    world = World(bounds, statics, popups=sorted(popups, key=lambda p: p[0]))
    return Scenario(
        name="paper",
        world=world,
        uavs=tuple(UAVSpec(s, g) for s, g in zip(starts, goals)),
        seed=int(seed),
        source=f"paper (seed {seed})",
    )


def clear_of_nominal(b: Box, starts: Sequence, goals: Sequence, t: float, speed: float, dist: float) -> bool:
    """Whether box ``b`` is at least ``dist`` from every UAV's nominal position at time
    ``t``: anywhere on its straight start-goal line between where it would be at 70 %
    and at 100 % of the distance flown at ``speed`` (a UAV detouring around the static
    obstacles lags behind its straight-line schedule)."""
    lo = np.array(b.as_array()[:3])
    hi = np.array(b.as_array()[3:])
    s = np.asarray(starts, float).reshape(-1, 3)
    g = np.asarray(goals, float).reshape(-1, 3)
    length = np.linalg.norm(g - s, axis=1)
    moves = length != 0.0
    s, g, length = s[moves], g[moves], length[moves]
    f1 = np.minimum(1.0, speed * t / length)
    f = np.linspace(0.7 * f1, f1, 16, axis=1)  # (n, 16): 70 % to 100 % of the distance flown
    p = s[:, None, :] + f[:, :, None] * (g - s)[:, None, :]
    d = np.maximum(0.0, np.maximum(lo - p, p - hi))
    return not bool((np.sqrt((d * d).sum(axis=2)) < dist).any())


def _spread(v: np.ndarray, gap: float, lo: float, hi: float) -> np.ndarray:
    """Push sorted values apart to at least ``gap`` (keeping them within [lo, hi])."""
    v = np.clip(np.sort(v), lo, hi)
    for i in range(1, v.size):
        v[i] = max(v[i], v[i - 1] + gap)
    over = v[-1] - hi if v.size else 0.0
    if over > 0:
        v -= over
    return v


def scaled_scenario(n_uavs: int, seed: int = 0) -> Scenario:
    """The paper's mission scaled to ``n_uavs`` UAVs: the same density of UAVs, static
    and pop-up obstacles per square kilometre as the 5-UAV, 1 km^2 default.

    The world is ``1000 sqrt(n/5)`` m wide with ``3 n`` static boxes and ``n`` pop-ups;
    UAVs start evenly spread along the west edge and fly to goals spread along the east
    edge (a random permutation), pop-ups appear on their straight routes 12-25 s before
    the UAV would get there, and, as in :func:`paper`, never within
    :data:`POPUP_CLEAR` (100 m) of any UAV's nominal position
    (its straight line at 12 m/s, allowing a lag of 30 %): a pop-up is sensed and avoided,
    not dropped onto a UAV.

    Parameters
    ----------
    n_uavs : int, >= 1
    seed : int, >= 0

    Returns
    -------
    Scenario

    Raises
    ------
    ValueError
        If ``n_uavs`` < 1 or ``seed`` < 0, or the pop-ups find no room (far more UAVs than studied).
    """
    if isinstance(n_uavs, bool) or not isinstance(n_uavs, (int, np.integer)) or n_uavs < 1:
        raise ValueError(f"n_uavs: expected an integer >= 1, got {n_uavs!r}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed: expected an integer >= 0, got {seed!r}")
    rng = np.random.default_rng(np.random.SeedSequence([20260101, int(n_uavs), int(seed)]))
    f = n_uavs / 5.0
    size = 1000.0 * math.sqrt(f)
    n_static, n_popups = int(round(15 * f)), int(round(5 * f))
    bounds = ((0.0, size), (0.0, size), (0.0, 600.0))
    slots = (np.arange(n_uavs) + 0.5) / n_uavs * 0.9 * size + 0.05 * size
    jit = 0.2 * 0.9 * size / n_uavs
    ys = slots + rng.uniform(-jit, jit, n_uavs)
    yg = rng.permutation(slots + rng.uniform(-jit, jit, n_uavs))
    starts = [(float(rng.uniform(20, 60)), float(y), float(rng.uniform(40, 100))) for y in ys]
    goals = [(float(size - rng.uniform(20, 60)), float(y), float(rng.uniform(40, 100))) for y in yg]
    keep = [np.array(p) for p in starts + goals]

    def clear(b: Box) -> bool:
        return all(not b.inflated(30.0).contains(p) for p in keep)

    statics: list[Box] = []
    while len(statics) < n_static:
        x, y = rng.uniform(0.12, 0.88, size=2) * size
        w, l = rng.uniform(50.0, 150.0, size=2)
        b = Box.from_footprint(float(x), float(y), float(w), float(l), float(rng.uniform(80.0, 500.0)))
        if clear(b):
            statics.append(b)
    popups: list[tuple[float, Box]] = []
    tries = 0
    while len(popups) < n_popups:
        tries += 1
        if tries > 1000 * n_popups:  # about half the draws qualify at 100 UAVs
            raise ValueError(f"scaled_scenario({n_uavs}, {seed}): no room for {n_popups} pop-ups "
                             f"{POPUP_CLEAR:g} m from every UAV's nominal position")
        i = int(rng.integers(n_uavs))
        frac = rng.uniform(0.25, 0.75)
        s, g = np.array(starts[i]), np.array(goals[i])
        c = s + frac * (g - s) + np.array([*rng.normal(0.0, 25.0, size=2), 0.0])
        w, l = rng.uniform(40.0, 90.0, size=2)
        b = Box.from_footprint(float(c[0]), float(c[1]), float(w), float(l), float(rng.uniform(250.0, 450.0)))
        t = float(max(5.0, frac * float(np.linalg.norm(g - s)) / 12.0 - rng.uniform(12.0, 25.0)))
        if clear(b) and clear_of_nominal(b, starts, goals, t, 12.0, POPUP_CLEAR):
            popups.append((round(t, 2), b))
    world = World(bounds, statics, popups=sorted(popups, key=lambda p: p[0]))
    return Scenario(name=f"scaled-{n_uavs}", world=world, uavs=tuple(UAVSpec(s, g) for s, g in zip(starts, goals)),
                    seed=int(seed), source=f"scaled ({n_uavs} UAVs, seed {seed})")
