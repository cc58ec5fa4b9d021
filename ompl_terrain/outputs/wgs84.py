"""Where on Earth a local point is: WGS84 longitude and latitude, and true azimuths, for
maps with a CRS (pyproj). GeoJSON, GPX and KML are in WGS84; a map without a CRS has no
place on Earth and gets none of them."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from ompl_terrain.terrain.map import TerrainMap

AZIMUTH_PROBE_M = 1.0
"""The step along the heading (m, map grid) whose two ends give a vertex's true azimuth."""


def lonlat(terrain: TerrainMap, x_local_m: np.ndarray, y_local_m: np.ndarray
           ) -> tuple[np.ndarray, np.ndarray]:
    """WGS84 longitude and latitude (degrees) of local points of a map with a CRS."""
    from pyproj import CRS, Transformer

    if terrain.crs is None:
        raise ValueError(f"{terrain.name}: the map has no CRS, so its points have no "
                         "longitude and latitude")
    transformer = Transformer.from_crs(CRS.from_wkt(terrain.crs.to_wkt()), "EPSG:4326",
                                       always_xy=True)
    lon, lat = transformer.transform(np.asarray(x_local_m) + terrain.origin_x_m,
                                     np.asarray(y_local_m) + terrain.origin_y_m)
    return np.asarray(lon, dtype=float), np.asarray(lat, dtype=float)


def azimuth_deg(terrain: TerrainMap, x_local_m: np.ndarray, y_local_m: np.ndarray,
                yaw_rad: np.ndarray) -> np.ndarray:
    """Heading as an azimuth (deg, clockwise from north, in [0, 360)) at local points.

    With a map CRS this is the azimuth from true north: the geodesic azimuth (pyproj's
    ``Geod`` on the WGS84 ellipsoid) from each point to the point :data:`AZIMUTH_PROBE_M`
    ahead along the grid heading, which folds in the projection's meridian convergence (about
    2° at 2.7° of longitude from a UTM zone's central meridian at 49° N). A map without a CRS
    has no true north: the grid azimuth ``90° − yaw``."""
    yaw = np.asarray(yaw_rad, dtype=np.float64)
    grid = np.mod(90.0 - np.degrees(yaw), 360.0)
    if terrain.crs is None:
        return grid
    from pyproj import Geod

    x = np.asarray(x_local_m, dtype=np.float64)
    y = np.asarray(y_local_m, dtype=np.float64)
    lon0, lat0 = lonlat(terrain, x, y)
    lon1, lat1 = lonlat(terrain, x + AZIMUTH_PROBE_M * np.cos(yaw),
                        y + AZIMUTH_PROBE_M * np.sin(yaw))
    forward, _, _ = Geod(ellps="WGS84").inv(lon0, lat0, lon1, lat1)
    return np.mod(np.asarray(forward, dtype=np.float64), 360.0)
