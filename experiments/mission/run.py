"""The pure wrappers: fly a whole mission, and check flown trajectories exactly against a scenario."""

from __future__ import annotations

import time
from typing import Any

import numpy as np
import pandas as pd

from planners.timed import timed_contacts, world_timed_boxes

from ..scenarios import Scenario
from .config import MissionConfig, PlannerFactory
from .events import MissionLog
from .sim import MissionSim

__all__ = ["run_mission", "check_trajectories"]


def run_mission(
    scenario: Scenario, planner: PlannerFactory | str | None = None, *, seed: int = 0,
    config: MissionConfig | None = None, **options: Any,
) -> MissionLog:
    """Fly a whole mission and return its log (the pure wrapper around :class:`MissionSim`).

    Parameters
    ----------
    scenario : Scenario
    planner : PlannerFactory or str, optional
        ``planner(seed)`` gives the planner of one plan (:class:`RegistryPlanner`); a
        registry name is accepted. Default: :data:`MISSION_PLANNER`.
    seed : int
    config : MissionConfig, optional
    **options
        Or the options as keywords (the fields of :class:`MissionConfig`:
        ``evaluation_rate``, ``initial_budget_s``, ``dt``, ``time_limit``, ``clearance``, ...).

    Returns
    -------
    MissionLog
        Its summary also has ``wall_s``, the wall time of the whole call.
    """
    w0 = time.perf_counter()
    sim = MissionSim(scenario, planner, seed=seed, config=config, **options)
    while not sim.finished:
        sim.step()
    log = sim.log()
    log.summary["wall_s"] = time.perf_counter() - w0
    return log


def check_trajectories(scenario: Scenario, trajectories: pd.DataFrame, *, reference: bool = False) -> pd.DataFrame:
    """Exact check of every trajectory step against every obstacle present at that time.

    Each step of each UAV (consecutive rows ``t_k -> t_{k+1}``) is taken as the
    straight segment flown at constant velocity and tested exactly against the true
    world's timed boxes (:func:`planners.timed.world_timed_boxes`: static boxes, pop-ups
    from their appearance time, moving boxes where they are).

    Parameters
    ----------
    scenario : Scenario
    trajectories : pandas.DataFrame
        Columns at least ``t, uav, x, y, z``.
    reference : bool
        Use the slow pure-Python reference loop (:func:`planners.reference.timed_pair_reference`)
        instead of the compiled kernel.

    Returns
    -------
    pandas.DataFrame
        One row per contact: ``uav, t0, t1, obstacle`` (the row of the timed boxes;
        empty when the mission is clean).
    """
    tb = world_timed_boxes(scenario.world)
    out = []
    for uav, g in trajectories.sort_values(["uav", "t"], kind="stable").groupby("uav", sort=True):
        t = g["t"].to_numpy(float)
        p = g[["x", "y", "z"]].to_numpy(float)
        if len(t) < 2:
            continue
        if reference:
            from planners.reference import timed_pair_reference

            for k in range(len(t) - 1):
                for j in range(tb.shape[0]):
                    hit, _, _ = timed_pair_reference(p[k].tolist(), p[k + 1].tolist(), float(t[k]), float(t[k + 1]), tb[j].tolist())
                    if hit:
                        out.append((int(uav), float(t[k]), float(t[k + 1]), j))
        else:
            hits = timed_contacts(p[:-1], p[1:], t[:-1], t[1:], tb)
            for k, j in zip(*np.nonzero(hits)):
                out.append((int(uav), float(t[k]), float(t[k + 1]), int(j)))
    return pd.DataFrame(out, columns=["uav", "t0", "t1", "obstacle"])
