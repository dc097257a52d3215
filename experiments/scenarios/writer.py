"""Writing a scenario as TOML: :func:`to_toml`, the inverse of :func:`experiments.scenarios.load`."""

from __future__ import annotations

from planners import Box

from .model import MAX_DEPARTURE_DELAY_S, MISSION_SWITCHES, Scenario

__all__ = ["to_toml"]


def _fmt(v: float) -> str:
    return repr(float(v))


def to_toml(sc: Scenario) -> str:
    """The scenario as TOML text that :func:`load` reads back to the same scenario.

    Obstacles are written with ``box = [...]`` so that every box is reproduced exactly.
    """
    lines = [f"name = {sc.name!r}".replace("'", '"')]
    if sc.seed is not None:
        lines.append(f"seed = {int(sc.seed)}")
    if sc.origin is not None:
        lines.append("origin = [" + ", ".join(_fmt(c) for c in sc.origin.as_list()) + "]")
    b = sc.world.bounds
    lines.append("bounds = [" + ", ".join(f"[{_fmt(lo)}, {_fmt(hi)}]" for lo, hi in b) + "]")
    for key in ("speed", "sensor_range", "comm_range", "separation", "clearance"):
        lines.append(f"{key} = {_fmt(getattr(sc, key))}")
    lines.append(f"n_waypoints = {sc.n_waypoints}")
    lines.append(f"k_c = {_fmt(sc.cost.k_c)}")
    lines.append(f"k_d = {_fmt(sc.cost.k_d)}")

    def box(bx: Box) -> str:
        return "box = [" + ", ".join(_fmt(c) for c in bx.as_array()) + "]"

    for o in sc.world.obstacles:
        lines += ["", "[[obstacle]]", box(o)]
    for t, o in sc.world.popups:
        lines += ["", "[[popup]]", box(o), f"t = {_fmt(t)}"]
    for m in sc.world.moving:
        lines += ["", "[[moving]]", box(m.box), "velocity = [" + ", ".join(_fmt(c) for c in m.velocity) + "]", f"t = {_fmt(m.t0)}"]
    if sc.mission is not None:
        lines += ["", "[mission]", f"flyable = {'true' if sc.mission.flyable else 'false'}"]
        if sc.mission.turn_radius is not None:
            lines.append(f"turn_radius = {_fmt(sc.mission.turn_radius)}")
        if sc.mission.flyable:  # every switch: the file replays the same mission when a default changes
            lines += [f"{k} = {'true' if getattr(sc.mission, k) else 'false'}" for k in MISSION_SWITCHES]
            if sc.mission.max_departure_delay_s != MAX_DEPARTURE_DELAY_S:
                lines.append(f"max_departure_delay_s = {_fmt(sc.mission.max_departure_delay_s)}")
    for u in sc.uavs:
        lines += ["", "[[uav]]", "start = [" + ", ".join(_fmt(c) for c in u.start) + "]", "goal = [" + ", ".join(_fmt(c) for c in u.goal) + "]"]
    return "\n".join(lines) + "\n"
