"""Tests of experiments.geodetic, and hand-written WGS-84 formulas independent of pymap3d
(geodetic -> ECEF closed-form and exact, ECEF -> ENU a rotation about the origin; e.g.
Hofmann-Wellenhof, Lichtenegger, Wasle, GNSS, 2008, Sec. 5.6) that test_export uses too.
"""

import math

import numpy as np
import pytest

from experiments.geodetic import Origin, enu_to_geodetic, geodetic_to_enu, parse_origin

A = 6378137.0  # semi-major axis, m
F = 1 / 298.257223563  # flattening
E2 = F * (2 - F)  # first eccentricity squared


def geodetic_to_ecef(lat_deg: float, lon_deg: float, h: float) -> np.ndarray:
    lat, lon = math.radians(lat_deg), math.radians(lon_deg)
    n = A / math.sqrt(1 - E2 * math.sin(lat) ** 2)  # prime vertical radius of curvature
    return np.array([
        (n + h) * math.cos(lat) * math.cos(lon),
        (n + h) * math.cos(lat) * math.sin(lon),
        (n * (1 - E2) + h) * math.sin(lat),
    ])


def hand_geodetic_to_enu(lat_deg: float, lon_deg: float, h: float, lat0: float, lon0: float, h0: float) -> np.ndarray:
    d = geodetic_to_ecef(lat_deg, lon_deg, h) - geodetic_to_ecef(lat0, lon0, h0)
    p, l = math.radians(lat0), math.radians(lon0)
    rot = np.array([
        [-math.sin(l), math.cos(l), 0.0],
        [-math.sin(p) * math.cos(l), -math.sin(p) * math.sin(l), math.cos(p)],
        [math.cos(p) * math.cos(l), math.cos(p) * math.sin(l), math.sin(p)],
    ])
    return rot @ d


ZURICH = Origin(47.397742, 8.545594, 488.0)


def test_enu_to_geodetic_matches_the_hand_written_wgs84_formulas():
    pts = np.array([[0.0, 0.0, 0.0], [950.0, 500.0, 60.0], [1000.0, 1000.0, 600.0], [-300.0, 1400.0, 5.0]])
    for origin in (ZURICH, Origin(-33.9, 151.2, 3.0), Origin(78.2, -15.6, 0.0)):
        llh = enu_to_geodetic(pts, origin)
        back = np.array([hand_geodetic_to_enu(*row, origin.lat, origin.lon, origin.alt) for row in llh])
        assert np.abs(back - pts).max() < 1e-4  # metres


def test_altitude_is_the_exact_conversion_not_origin_plus_z():
    # 1.4 km east at z = 0: the ground plane rises ~d^2 / (2 R) above the ellipsoid (16 cm)
    h = enu_to_geodetic([1400.0, 0.0, 0.0], ZURICH)[2]
    assert 0.14 < h - ZURICH.alt < 0.17
    assert abs(hand_geodetic_to_enu(*enu_to_geodetic([1400.0, 0.0, 0.0], ZURICH), *ZURICH.as_list())[2]) < 1e-6


def test_round_trip():
    pts = np.array([[12.5, -40.0, 33.0], [800.0, 900.0, 10.0]])
    assert np.allclose(geodetic_to_enu(enu_to_geodetic(pts, ZURICH), ZURICH), pts, atol=1e-6)


def test_parse_origin_from_toml_value_and_cli_text():
    assert parse_origin([47.397742, 8.545594, 488], "f.toml: origin") == ZURICH
    assert parse_origin(" 47.397742, 8.545594 ,488.0", "--origin") == ZURICH
    assert parse_origin([-90, 180, -10.5], "x") == Origin(-90.0, 180.0, -10.5)


@pytest.mark.parametrize(
    "value, reason",
    [
        ([91, 0, 0], "latitude 91.0 is outside [-90, 90]"),
        ([0, -180.5, 0], "longitude -180.5 is outside [-180, 180]"),
        ([0, 0, math.nan], "alt must be finite"),
        ([0, math.inf, 0], "lon must be finite"),
        ([1, 2], "3 numbers"),
        ([1, 2, "3"], "expected [lat_deg, lon_deg, alt_m]"),
        ([True, 2, 3], "expected [lat_deg, lon_deg, alt_m]"),
        ("1,2", "3 numbers"),
        ("a,b,c", "expected LAT,LON,ALT"),
        ("nan,0,0", "lat must be finite"),
        (47.0, "expected [lat_deg, lon_deg, alt_m]"),
    ],
)
def test_parse_origin_rejects(value, reason):
    with pytest.raises(ValueError) as e:
        parse_origin(value, "scen.toml: origin")
    msg = str(e.value)
    assert msg.startswith("scen.toml: origin: ") and reason in msg and "\n" not in msg
