"""A local east/north frame around a reference point, for boat kinematics.

An equirectangular projection on the WGS84 mean radius: over a lake of tens of kilometres its
error is centimetres, far below GPS noise, and it needs no projection library in the physics loop.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from asv_agent.geodesy import EARTH_RADIUS_M


@dataclass(frozen=True)
class LocalFrame:
    """East/north metres relative to (ref_lat_deg, ref_lon_deg)."""

    ref_lat_deg: float
    ref_lon_deg: float

    def to_local(self, lat_deg: float, lon_deg: float) -> tuple[float, float]:
        """WGS84 degrees → (east_m, north_m)."""
        east_m = math.radians(lon_deg - self.ref_lon_deg) * EARTH_RADIUS_M * self._cos_ref
        north_m = math.radians(lat_deg - self.ref_lat_deg) * EARTH_RADIUS_M
        return east_m, north_m

    def to_geodetic(self, east_m: float, north_m: float) -> tuple[float, float]:
        """(east_m, north_m) → WGS84 (lat_deg, lon_deg)."""
        lat_deg = self.ref_lat_deg + math.degrees(north_m / EARTH_RADIUS_M)
        lon_deg = self.ref_lon_deg + math.degrees(east_m / (EARTH_RADIUS_M * self._cos_ref))
        return lat_deg, lon_deg

    @property
    def _cos_ref(self) -> float:
        return math.cos(math.radians(self.ref_lat_deg))


def distance_m(a: tuple[float, float], b: tuple[float, float]) -> float:
    """Distance between two local (east_m, north_m) points."""
    return math.hypot(b[0] - a[0], b[1] - a[1])
