"""QGroundControl's JSON ``.plan`` file, as its file-format documentation describes it."""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np

from .items import Firmware, GeoRoute, Item, mission_items

__all__ = ["plan_dict", "FIXED_WING", "ALTITUDE_MODE_RELATIVE"]

#: MAV_TYPE_FIXED_WING (QGroundControl's vehicleType)
FIXED_WING = 1
#: QGroundControl's AltMode "relative" (its enum: 0 mixed, 1 relative, 2 absolute, ...)
ALTITUDE_MODE_RELATIVE = 1


def _item(item: Item, jump_id: int) -> dict[str, Any]:
    d: dict[str, Any] = {}
    if item.has_position:
        d.update({"AMSLAltAboveTerrain": None, "Altitude": item.params[6], "AltitudeMode": ALTITUDE_MODE_RELATIVE})
    d.update({
        "autoContinue": item.auto_continue,
        "command": int(item.command),
        "doJumpId": jump_id,
        "frame": int(item.frame),
        "params": list(item.params),
        "type": "SimpleItem",
    })
    return d


def _clockwise(ring: np.ndarray) -> np.ndarray:
    """The (lat, lon) ring in clockwise order seen on a map (QGroundControl's fence winding)."""
    x, y = ring[:, 1], ring[:, 0]  # lon east, lat north
    area2 = float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))
    return ring if area2 < 0 else ring[::-1]


def plan_dict(route: GeoRoute, firmware: Firmware, fence: Sequence[np.ndarray] = ()) -> dict[str, Any]:
    """The ``.plan`` content of a route.

    Parameters
    ----------
    route : GeoRoute
    firmware : Firmware
    fence : sequence of ndarray (V, 2)
        Exclusion polygons as (lat, lon) rings (empty: no fence).

    Returns
    -------
    dict
        JSON-ready: ``fileType "Plan"``, ``version 1``, ``mission`` (version 2, firmwareType,
        fixed-wing vehicleType, cruiseSpeed, hoverSpeed, plannedHomePosition, items),
        ``geoFence`` (version 2) and ``rallyPoints`` (version 2, no points).
    """
    items = mission_items(route, firmware)
    return {
        "fileType": "Plan",
        "geoFence": {
            "circles": [],
            "polygons": [{"inclusion": False, "polygon": _clockwise(np.asarray(p, float)).tolist(), "version": 1} for p in fence],
            "version": 2,
        },
        "groundStation": "uavplan",
        "mission": {
            "cruiseSpeed": float(route.speed),
            "firmwareType": firmware.autopilot,
            "globalPlanAltitudeMode": ALTITUDE_MODE_RELATIVE,
            "hoverSpeed": float(route.speed),
            "items": [_item(it, k) for k, it in enumerate(items, start=1)],
            "plannedHomePosition": [float(v) for v in route.home],
            "vehicleType": FIXED_WING,
            "version": 2,
        },
        "rallyPoints": {"points": [], "version": 2},
        "version": 1,
    }
