"""The files of a mission run (contract): ``scenario.toml``, ``trajectories.csv``,
``events.csv``, ``summary.json``, the figures, ``plans.csv`` (every planned path), for a flyable
mission ``unavoidable.csv`` (its unavoidable situations, explained: :mod:`.unavoidable`) and, with
the ``viz`` extra, ``mission.html``, written the same way by
``uavplan mission`` and the report."""

from __future__ import annotations

import tomllib
from dataclasses import replace
from pathlib import Path

import numpy as np
import pandas as pd

from ..io import save_figure, write_csv, write_json, write_text
from ..scenarios import MISSION_DEFAULTS, MISSION_SWITCHES, MissionMode, Scenario, ScenarioError, from_dict, to_toml
from .events import TIME_DECIMALS, MissionLog
from .unavoidable import episodes

__all__ = ["TIME_DECIMALS", "events_table", "scenario_as_flown", "write_mission_files", "N_REPLAN_FIGURES"]

#: Replans drawn as ``replan_K.png``.
N_REPLAN_FIGURES = 3
_TIME_COLUMNS = ("t", "t_collide", "t_maneuver", "budget_s", "planner_s")


def events_table(events: pd.DataFrame) -> pd.DataFrame:
    """The events as written in ``events.csv``: the time columns rounded to :data:`TIME_DECIMALS`."""
    out = events.copy()
    for c in _TIME_COLUMNS:
        out[c] = np.round(out[c].astype(float), TIME_DECIMALS)
    return out


def scenario_as_flown(scenario: Scenario, clearance: float, turn_radius: float | None = None,
                      max_departure_delay_s: float | None = None, **switches: bool) -> str:
    """``scenario.toml`` text with the clearance the mission flew (``summary["clearance_m"]``)
    and its mode (a ``[mission]`` table: ``flyable``, the ``turn_radius`` R flown,
    ``summary["turn_radius_m"]``, None for the polyline mission, the switches set,
    ``summary[name]`` for ``name`` in :data:`experiments.scenarios.MISSION_SWITCHES`, and
    ``summary["max_departure_delay_s"]``, None for the default).

    Read back, the scenario gives the mission the same clearance and mode again. If a start or
    goal lies within that clearance of an obstacle the reader would refuse the file;
    then the scenario's own clearance is kept and a comment gives the flown one.
    """
    delay = {} if max_departure_delay_s is None or turn_radius is None else {"max_departure_delay_s": float(max_departure_delay_s)}
    mode = MissionMode(turn_radius is not None, None if turn_radius is None else float(turn_radius),
                       **{k: bool(v) for k, v in switches.items()}, **delay)
    scenario = replace(scenario, mission=mode)
    text = to_toml(replace(scenario, clearance=float(clearance)))
    try:
        from_dict(tomllib.loads(text), "scenario.toml")
    except ScenarioError:
        return (f"# flown with clearance = {float(clearance)!r} m (the mission's clearance); the file keeps the "
                "scenario's own, since a start or goal lies within the flown one of an obstacle\n" + to_toml(scenario))
    return text


def write_mission_files(out: Path, log: MissionLog, *, frames: int = 60) -> list[str]:
    """Write every file of a mission run into ``out`` (an existing directory).

    Parameters
    ----------
    out : Path
    log : MissionLog
    frames : int
        Frames of ``mission.gif`` (0: no animation).

    Returns
    -------
    list of str
        The names written, in order.
    """
    from ..export.source import plans_frame
    from ..views import mission_html
    from .plots import mission_animation, mission_figure, replan_figure

    out = Path(out)
    write_text(out / "scenario.toml", scenario_as_flown(log.scenario, log.summary["clearance_m"], log.summary["turn_radius_m"],
                                                       log.summary.get("max_departure_delay_s"),
                                                       **{k: log.summary.get(k, MISSION_DEFAULTS[k])
                                                          for k in MISSION_SWITCHES}))
    write_csv(out / "trajectories.csv", log.trajectories)
    write_csv(out / "events.csv", events_table(log.events))
    write_json(out / "summary.json", log.summary)
    save_figure(out / "mission.png", mission_figure(log))
    names = ["scenario.toml", "trajectories.csv", "events.csv", "summary.json", "mission.png"]
    n_replans = len([p for p in log.plans if p["kind"] != "plan"])
    for k in range(min(N_REPLAN_FIGURES, n_replans)):
        save_figure(out / f"replan_{k}.png", replan_figure(log, k))
        names.append(f"replan_{k}.png")
    if frames:
        mission_animation(log, out / "mission.gif", frames=frames)
        names.append("mission.gif")
    write_csv(out / "plans.csv", plans_frame(log.plans))  # every planned path: `uavplan export` reads the initial ones
    names.append("plans.csv")
    if log.summary.get("turn_radius_m") is not None:  # flyable missions classify their unavoidable situations
        write_csv(out / "unavoidable.csv", episodes(log.unavoidable, log.trajectories, log.scenario), index=False)
        names.append("unavoidable.csv")
    title = f"{log.scenario.name}: {log.summary['status']}"
    if mission_html(log.scenario.world, log.trajectories, log.events, out / "mission.html", plans=log.plans, title=title):
        names += ["mission.html", "plotly.min.js"]
    return names
