"""``uavplan export``: a plan's or a mission's routes as autopilot mission files and map layers.

For every route of an output folder (:func:`~experiments.export.source.read_folder`) it
writes ``NAME.plan`` (QGroundControl), ``NAME.waypoints`` (MAVLink ``QGC WPL 110``) and
``NAME.geojson`` (the route and the world's boxes), all in WGS-84 through the world's
geodetic origin (:mod:`experiments.geodetic`); for a mission also ``departures.csv``
(:data:`DEPARTURES_FILE`: when each route starts, seconds after the mission's start).
Everything is computed before anything is written, so bad input leaves ``--out`` untouched.

A route's start time is not a mission item: a MAVLink ``NAV_DELAY`` before the takeoff
would not hold a fixed-wing aircraft on both firmwares (ArduPlane's ``verify_nav_delay``
ends the delay at once while the aircraft is armed), so the operator launches each UAV
at its time.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..geodetic import Origin, enu_to_geodetic
from ..io import ensure_out_dir, write_text
from .geojson import box_features, feature_collection, footprint
from planners.flyable import flyable_path

from .items import FIRMWARES, Firmware, GeoRoute
from .qgc import plan_dict
from .source import Source, read_folder
from .waypoints import waypoints_text

__all__ = ["Export", "prepare", "write", "geo_route", "FIRMWARES", "read_folder", "DEPARTURES_FILE"]

#: rounded corners (``turn_radius``) are exported as chords within this distance of the arc (metres)
ARC_TOLERANCE_M = 0.5
#: a mission's route start times: columns ``route``, ``start_after_s`` (s after the mission's start)
DEPARTURES_FILE = "departures.csv"


@dataclass(frozen=True)
class Export:
    """The files of one export: ``{file name: text}``, and the origin used."""

    files: dict[str, str]
    origin: Origin
    notes: tuple[str, ...] = ()


def geo_route(name: str, points: np.ndarray, origin: Origin, speed: float) -> GeoRoute:
    """A world route in WGS-84; home is the ground (z = 0) below its start."""
    home_enu = np.array([points[0][0], points[0][1], 0.0])
    return GeoRoute(name, enu_to_geodetic(points, origin), enu_to_geodetic(home_enu, origin), speed)


def _dumps(data: object) -> str:
    return json.dumps(data, indent=2, allow_nan=False) + "\n"


def prepare(src: Source, *, origin: Origin | None = None, firmware: Firmware = FIRMWARES["ardupilot"],
            fence: bool = False) -> Export:
    """The export files of ``src``; ``origin`` (from ``--origin``) overrides the scenario's.

    Raises
    ------
    ValueError
        If neither ``origin`` nor the scenario gives an origin.
    """
    org = origin or src.origin
    if org is None:
        raise ValueError(f"--from {src.folder}: the scenario has no 'origin' key: give --origin LAT,LON,ALT")
    world = src.scenario.world
    boxes = box_features(world, org)
    polygons = [footprint(b, org)[:-1] for b in world.obstacles] if fence else []
    files: dict[str, str] = {}
    for name, pts in src.routes.items():
        if src.turn_radius and name in src.planned:
            # the planner's own flown geometry (planners.flyable): fillets and the first turn
            pts = flyable_path(pts, src.turn_radius, src.start_heading).densify(ARC_TOLERANCE_M)
        route = geo_route(name, pts, org, src.scenario.speed)
        files[f"{name}.plan"] = _dumps(plan_dict(route, firmware, polygons))
        files[f"{name}.waypoints"] = waypoints_text(route, firmware)
        files[f"{name}.geojson"] = _dumps(feature_collection(route, boxes))
    if src.start_after_s:
        rows = "".join(f"{name},{src.start_after_s[name]!r}\n" for name in src.routes)
        files[DEPARTURES_FILE] = "route,start_after_s\n" + rows
    return Export(files, org, src.notes)


def write(export: Export, out: str | Path) -> list[Path]:
    """Write the files of ``export`` into ``out`` (each atomically)."""
    d = ensure_out_dir(out)
    return [write_text(d / name, text) for name, text in export.files.items()]
