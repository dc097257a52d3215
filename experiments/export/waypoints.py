"""MAVLink's plain-text mission file ``QGC WPL 110`` (``.waypoints``)."""

from __future__ import annotations

from .items import Command, Firmware, Frame, GeoRoute, Item, mission_items

__all__ = ["waypoints_text", "HEADER"]

HEADER = "QGC WPL 110"


def _fmt(v: float | None, digits: int) -> str:
    return f"{0.0 if v is None else v:.{digits}f}"


def _row(index: int, item: Item, current: bool) -> str:
    p = item.params
    fields = [str(index), "1" if current else "0", str(int(item.frame)), str(int(item.command))]
    fields += [_fmt(v, 6) for v in p[:4]]
    fields += [_fmt(p[4], 10), _fmt(p[5], 10), _fmt(p[6], 4), "1" if item.auto_continue else "0"]
    return "\t".join(fields)


def waypoints_text(route: GeoRoute, firmware: Firmware) -> str:
    """The ``.waypoints`` text of a route.

    Item 0 is home (NAV_WAYPOINT in frame GLOBAL, altitude above mean sea level), then the
    items of :func:`~experiments.export.items.mission_items` with altitudes relative to home;
    12 tab-separated fields a row, unused parameters written as 0. Latitude and longitude
    have 10 decimals (0.01 mm), altitudes 4.
    """
    home = Item(Command.NAV_WAYPOINT, Frame.GLOBAL, (0.0, 0.0, 0.0, 0.0, *map(float, route.home)))
    rows = [_row(0, home, True)] + [_row(k, it, False) for k, it in enumerate(mission_items(route, firmware), start=1)]
    return HEADER + "\n" + "\n".join(rows) + "\n"
