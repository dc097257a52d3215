"""``uavplan export``: the routes of a plan or mission folder as QGroundControl, MAVLink and GeoJSON files."""

from __future__ import annotations

import argparse

from ..geodetic import Origin, parse_origin

__all__ = ["add_parser", "run"]


def _origin(text: str) -> Origin:
    try:
        return parse_origin(text, "--origin")
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc).removeprefix("--origin: ")) from None


def add_parser(sub) -> argparse.ArgumentParser:
    """Register ``uavplan export``."""
    from ..export import FIRMWARES

    p = sub.add_parser(
        "export",
        help="write a plan's or mission's routes for QGroundControl and MAVLink autopilots",
        description="Read the output folder of 'uavplan plan' (route 'path') or 'uavplan mission' (routes "
        "uav{i}_initial, the initial plans, and uav{i}_flown, the flown track within 1 m) and write per route "
        "NAME.plan (QGroundControl), NAME.waypoints (MAVLink QGC WPL 110, for mavproxy 'wp load') and NAME.geojson "
        "(the route and every box). Positions are WGS-84 through the scenario's origin or --origin; altitudes of "
        "the mission items are relative to home, the ground below the start.",
    )
    p.add_argument("--from", dest="source", required=True, metavar="DIR", help="output folder of 'uavplan plan' or 'uavplan mission'")
    p.add_argument("--origin", type=_origin, default=None, metavar="LAT,LON,ALT",
                   help="WGS-84 latitude, longitude (degrees) and altitude above mean sea level (m) of the world's "
                   "(0, 0, 0), x east, y north, z up (default: the scenario's 'origin' key); a negative latitude needs "
                   "the form --origin=-33.9,151.2,3")
    p.add_argument("--firmware", choices=sorted(FIRMWARES), default="ardupilot",
                   help="autopilot: ardupilot ends with RTL, px4 loiters at the goal (default: ardupilot)")
    p.add_argument("--fence", action="store_true",
                   help="add the static obstacles as exclusion polygons to the .plan geofence (off by default: fence "
                   "polygons have no altitude, so a route over a box would breach its polygon)")
    p.add_argument("--out", required=True, metavar="DIR", help="output directory")
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    """Run ``uavplan export``; returns the exit status."""
    from ..export import FIRMWARES, prepare, read_folder, write

    src = read_folder(args.source)
    export = prepare(src, origin=args.origin, firmware=FIRMWARES[args.firmware], fence=args.fence)
    paths = write(export, args.out)
    o = export.origin
    print(f"origin    {o.lat:.7f}, {o.lon:.7f}, {o.alt:.2f} m ({'--origin' if args.origin else 'scenario'})")
    print(f"routes    {', '.join(src.routes)} ({args.firmware}{', fence' if args.fence else ''})")
    for note in export.notes:
        print(f"note      {note}")
    print(f"wrote     {len(paths)} files in {args.out}")
    return 0
