"""GeoJSON map layers (RFC 7946): the route with altitudes and every box of the world."""

from __future__ import annotations

from typing import Any

import numpy as np

from planners import Box, World

from ..geodetic import Origin, enu_to_geodetic
from .items import GeoRoute

__all__ = ["footprint", "box_features", "feature_collection"]


def footprint(box: Box, origin: Origin) -> np.ndarray:
    """The box's footprint at its base as a closed (lat, lon) ring, counterclockwise on the map."""
    x0, y0, z0, x1, y1, _ = box.as_array()
    corners = np.array([[x0, y0, z0], [x1, y0, z0], [x1, y1, z0], [x0, y1, z0], [x0, y0, z0]])
    return enu_to_geodetic(corners, origin)[:, :2]


def _polygon(box: Box, origin: Origin, props: dict[str, Any]) -> dict[str, Any]:
    ring = footprint(box, origin)
    base, top = enu_to_geodetic(box.as_array().reshape(2, 3), origin)[:, 2]
    zmin, zmax = float(box.as_array()[2]), float(box.as_array()[5])
    return {
        "type": "Feature",
        "geometry": {"type": "Polygon", "coordinates": [ring[:, ::-1].tolist()]},
        "properties": {**props, "zmin_m": zmin, "zmax_m": zmax, "height_m": zmax - zmin,
                       "base_alt_m": float(base), "top_alt_m": float(top)},
    }


def box_features(world: World, origin: Origin) -> list[dict[str, Any]]:
    """One Polygon Feature per box: static, pop-up (``t_s`` = appearance time) and moving
    (its position at ``t_s``, with ``velocity_mps``); heights in metres in the properties, the
    ``*_alt_m`` ones above mean sea level."""
    feats = [_polygon(b, origin, {"kind": "static", "index": i}) for i, b in enumerate(world.obstacles)]
    feats += [_polygon(b, origin, {"kind": "popup", "index": i, "t_s": float(t)}) for i, (t, b) in enumerate(world.popups)]
    feats += [
        _polygon(m.box, origin, {"kind": "moving", "index": i, "t_s": m.t0, "velocity_mps": list(m.velocity),
                                 "present_before": m.present_before})
        for i, m in enumerate(world.moving)
    ]
    return feats


def feature_collection(route: GeoRoute, boxes: list[dict[str, Any]]) -> dict[str, Any]:
    """The route as a LineString ``[lon, lat, alt]`` (alt above mean sea level) and the boxes."""
    line = {
        "type": "Feature",
        "geometry": {"type": "LineString", "coordinates": route.points[:, [1, 0, 2]].tolist()},
        "properties": {"kind": "route", "name": route.name, "speed_mps": float(route.speed),
                       "home": [float(route.home[1]), float(route.home[0]), float(route.home[2])]},
    }
    return {"type": "FeatureCollection", "features": [line, *boxes]}
