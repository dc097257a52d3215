"""The world's geodetic origin and exact ENU <-> WGS-84 conversions.

A scenario may place its world on the Earth with ``origin = [lat_deg, lon_deg, alt_m]``:
the world's ``(0, 0, 0)`` is that WGS-84 point, ``x`` points east, ``y`` north and ``z`` up
(a local East-North-Up frame, exact: no flat-Earth approximation), and ``alt_m`` is the
origin's altitude above mean sea level. Commands take the same as ``--origin LAT,LON,ALT``.

The conversions are :func:`pymap3d.enu2geodetic` and :func:`pymap3d.geodetic2enu` with the
origin's altitude as the ellipsoidal height ``h0``: altitudes come out in the origin's datum
(mean sea level when ``alt_m`` is), which assumes the geoid undulation constant across the
world (it changes by about a centimetre per kilometre). A point's altitude is that of the
exact conversion, not ``alt_m + z``: the Earth curves away below the ENU plane, by about
16 cm at 1.4 km from the origin.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import pymap3d

__all__ = ["Origin", "parse_origin", "enu_to_geodetic", "geodetic_to_enu"]


@dataclass(frozen=True)
class Origin:
    """The WGS-84 point of the world's ``(0, 0, 0)``.

    Attributes
    ----------
    lat, lon : float
        Latitude in [-90, 90] and longitude in [-180, 180], degrees.
    alt : float
        Altitude above mean sea level, metres.

    Raises
    ------
    ValueError
        If a value is not finite or out of range.
    """

    lat: float
    lon: float
    alt: float

    def __post_init__(self) -> None:
        for name in ("lat", "lon", "alt"):
            if not math.isfinite(getattr(self, name)):
                raise ValueError(f"{name} must be finite, got {getattr(self, name)!r}")
        if not -90.0 <= self.lat <= 90.0:
            raise ValueError(f"latitude {self.lat!r} is outside [-90, 90] degrees")
        if not -180.0 <= self.lon <= 180.0:
            raise ValueError(f"longitude {self.lon!r} is outside [-180, 180] degrees")

    def as_list(self) -> list[float]:
        """``[lat, lon, alt]``, the scenario file's form."""
        return [self.lat, self.lon, self.alt]


def parse_origin(value: Any, source: str) -> Origin:
    """An :class:`Origin` from a scenario's ``[lat, lon, alt]`` or a ``"LAT,LON,ALT"`` string.

    Parameters
    ----------
    value : list of 3 numbers or str
        The TOML value or the command-line text.
    source : str
        Where the value came from (``"FILE: origin"``, ``"--origin"``), the start of the message.

    Raises
    ------
    ValueError
        ``"{source}: {reason}"`` for a wrong shape or type, a non-finite value, or a latitude
        or longitude out of range.
    """
    shape = "expected [lat_deg, lon_deg, alt_m]" if not isinstance(value, str) else "expected LAT,LON,ALT"
    if isinstance(value, str):
        parts = [p.strip() for p in value.split(",")]
        try:
            nums = [float(p) for p in parts]
        except ValueError:
            raise ValueError(f"{source}: {shape} (numbers), got {value!r}") from None
    elif isinstance(value, (list, tuple)) and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value):
        nums = [float(v) for v in value]
    else:
        raise ValueError(f"{source}: {shape}, got {value!r}")
    if len(nums) != 3:
        raise ValueError(f"{source}: {shape} (3 numbers), got {value!r}")
    try:
        return Origin(*nums)
    except ValueError as exc:
        raise ValueError(f"{source}: {exc}") from None


def enu_to_geodetic(points: Any, origin: Origin) -> np.ndarray:
    """World points (east, north, up; metres) as WGS-84 ``(lat_deg, lon_deg, alt_m)`` rows.

    Parameters
    ----------
    points : array_like, shape (N, 3) or (3,)
    origin : Origin

    Returns
    -------
    ndarray, same shape as ``points``
    """
    p = np.asarray(points, dtype=float)
    lat, lon, alt = pymap3d.enu2geodetic(p[..., 0], p[..., 1], p[..., 2], origin.lat, origin.lon, origin.alt)
    return np.stack([np.asarray(lat), np.asarray(lon), np.asarray(alt)], axis=-1)


def geodetic_to_enu(llh: Any, origin: Origin) -> np.ndarray:
    """WGS-84 ``(lat_deg, lon_deg, alt_m)`` rows as world points (east, north, up; metres)."""
    g = np.asarray(llh, dtype=float)
    e, n, u = pymap3d.geodetic2enu(g[..., 0], g[..., 1], g[..., 2], origin.lat, origin.lon, origin.alt)
    return np.stack([np.asarray(e), np.asarray(n), np.asarray(u)], axis=-1)
