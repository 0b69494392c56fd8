"""WGS84 <-> the mission's local east-north frame, through pymap3d."""

from __future__ import annotations

from dataclasses import dataclass

import pymap3d


@dataclass(frozen=True)
class LocalFrame:
    """A local tangent plane anchored at a geodetic origin (lat, lon [deg], alt 0 m).

    Local coordinates are east, north [m] (ENU with the up component dropped).
    """

    lat0: float
    lon0: float

    def to_local(self, lat: float, lon: float) -> tuple[float, float]:
        """Geodetic (deg) -> local (east, north) [m]."""
        e, n, _ = pymap3d.geodetic2enu(lat, lon, 0.0, self.lat0, self.lon0, 0.0)
        return float(e), float(n)

    def to_geodetic(self, east: float, north: float) -> tuple[float, float]:
        """Local (east, north) [m] -> geodetic (lat, lon) [deg]."""
        lat, lon, _ = pymap3d.enu2geodetic(east, north, 0.0, self.lat0, self.lon0, 0.0)
        return float(lat), float(lon)
