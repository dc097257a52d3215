"""The mission as MAVLink mission items: one list rendered by both the .plan and .waypoints writers."""

from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np

__all__ = ["Command", "Frame", "EndAction", "Firmware", "FIRMWARES", "Item", "GeoRoute", "mission_items"]


class Command(enum.IntEnum):
    """The MAV_CMD values used."""

    NAV_WAYPOINT = 16
    NAV_LOITER_UNLIM = 17
    NAV_RETURN_TO_LAUNCH = 20
    NAV_TAKEOFF = 22


class Frame(enum.IntEnum):
    """The MAV_FRAME values used."""

    GLOBAL = 0  # altitude above mean sea level (the home item of a .waypoints file)
    MISSION = 2  # no position (return to launch)
    GLOBAL_RELATIVE_ALT = 3  # altitude relative to home


class EndAction(enum.Enum):
    """What the aircraft does after the last waypoint."""

    LOITER = "loiter"  # circle the goal until told otherwise (NAV_LOITER_UNLIM)
    RETURN = "rtl"  # fly home (NAV_RETURN_TO_LAUNCH): a straight line that ignores the obstacles


@dataclass(frozen=True)
class Firmware:
    """An autopilot's conventions: its MAV_AUTOPILOT number and the mission's end action."""

    name: str
    autopilot: int  # MAV_AUTOPILOT (QGroundControl's firmwareType)
    end: EndAction


#: ``--firmware`` choices. ArduPlane's usual end is RTL (it then loiters over home at
#: RTL_ALTITUDE); for PX4 the mission ends loitering at the goal, since a PX4 fixed-wing RTL
#: may continue into a mission landing.
FIRMWARES = {
    "ardupilot": Firmware("ardupilot", 3, EndAction.RETURN),
    "px4": Firmware("px4", 12, EndAction.LOITER),
}

#: minimum climb pitch of the takeoff item, degrees (NAV_TAKEOFF param1, both firmwares)
TAKEOFF_PITCH_DEG = 15.0


@dataclass(frozen=True)
class Item:
    """One MISSION_ITEM: command, frame, ``params`` = (param1..param4, lat, lon, alt), ``None`` if unused."""

    command: Command
    frame: Frame
    params: tuple[float | None, ...]
    auto_continue: bool = True

    @property
    def has_position(self) -> bool:
        """Whether lat, lon and alt are a position (not unused)."""
        return self.frame != Frame.MISSION


@dataclass(frozen=True, eq=False)
class GeoRoute:
    """A route in WGS-84: ``points`` rows (lat_deg, lon_deg, alt_m above MSL) and the home position.

    Attributes
    ----------
    name : str
        The file stem (``path``, ``uav0_initial``, ...).
    points : ndarray, shape (N, 3), N >= 2
        From the start to the goal.
    home : ndarray, shape (3,)
        lat, lon, alt (MSL) of home: the ground below the start.
    speed : float, m/s
        Cruise speed.
    """

    name: str
    points: np.ndarray
    home: np.ndarray
    speed: float

    @property
    def relative_alt(self) -> np.ndarray:
        """Every point's altitude above home, metres (the exact geodetic difference)."""
        return self.points[:, 2] - self.home[2]


def mission_items(route: GeoRoute, firmware: Firmware) -> list[Item]:
    """The mission after home: takeoff to the start, the waypoints, the end action.

    A fixed-wing aircraft needs a takeoff item on both firmwares to launch in a mission; it
    climbs to the start point's altitude toward the start. Waypoints have hold 0, acceptance
    and pass radius 0 (the autopilot's defaults) and no yaw (unused by fixed-wing aircraft).
    """
    rel = route.relative_alt
    lat, lon = route.points[:, 0], route.points[:, 1]
    items = [Item(Command.NAV_TAKEOFF, Frame.GLOBAL_RELATIVE_ALT, (TAKEOFF_PITCH_DEG, None, None, None, lat[0], lon[0], rel[0]))]
    items += [
        Item(Command.NAV_WAYPOINT, Frame.GLOBAL_RELATIVE_ALT, (0.0, 0.0, 0.0, None, lat[k], lon[k], rel[k]))
        for k in range(1, len(rel))
    ]
    if firmware.end is EndAction.RETURN:
        # no position: 0 as QGroundControl writes it (null would load as NaN into the integer lat/lon)
        items.append(Item(Command.NAV_RETURN_TO_LAUNCH, Frame.MISSION, (None, None, None, None, 0.0, 0.0, 0.0)))
    else:  # loiter at the goal with the autopilot's default radius (param3 = 0)
        items.append(Item(Command.NAV_LOITER_UNLIM, Frame.GLOBAL_RELATIVE_ALT, (None, None, 0.0, None, lat[-1], lon[-1], rel[-1])))
    return [Item(i.command, i.frame, tuple(None if v is None else float(v) for v in i.params)) for i in items]
